//! `DynamixelBus` against a `VirtualBus` on a pseudo-terminal: the host side and the
//! simulated servos through a real serial device path.
#![cfg(unix)]

use std::time::{Duration, Instant};

use caudal_runtime::protocol::{self, status_error};
use caudal_runtime::{
    BusError, DynamixelBus, ServoBus, ServoFeedback, VirtualBus, VirtualBusHandle, VirtualConfig,
};

const IDS: [u8; 3] = [1, 2, 3];
const TIMEOUT: Duration = Duration::from_millis(50);
/// Two position ticks.
const TOL: f64 = 2.0 * std::f64::consts::TAU / protocol::TICKS_PER_REV;

fn setup() -> (VirtualBusHandle, DynamixelBus) {
    let handle = VirtualBus::spawn(IDS.to_vec(), VirtualConfig::default()).expect("virtual bus");
    let bus = DynamixelBus::open(handle.path(), 1_000_000, IDS.to_vec(), TIMEOUT)
        .expect("host opens the pseudo-terminal");
    (handle, bus)
}

fn feedback(bus: &mut DynamixelBus) -> [ServoFeedback; 3] {
    let mut out = [ServoFeedback::default(); 3];
    bus.read_feedback(&mut out).expect("feedback");
    out
}

/// Reads feedback at about 200 Hz for `duration`; returns the last sample.
fn run_for(bus: &mut DynamixelBus, duration: Duration) -> [ServoFeedback; 3] {
    let end = Instant::now() + duration;
    let mut last = feedback(bus);
    while Instant::now() < end {
        std::thread::sleep(Duration::from_millis(5));
        last = feedback(bus);
    }
    last
}

#[test]
fn ping_and_torque_on() {
    let (handle, mut bus) = setup();
    assert!(handle.path().starts_with("/dev/"), "{}", handle.path());
    for id in IDS {
        let info = bus.ping(id).expect("ping");
        assert_eq!(info.model_number, 1020);
        assert_eq!(info.firmware, 48);
    }
    // Plain Read of a register, and an access error for a read-only one.
    assert_eq!(
        bus.read(2, 0, 2).expect("model number"),
        1020u16.to_le_bytes()
    );
    assert!(matches!(
        bus.write(2, protocol::x_series::PRESENT_POSITION, &[0; 4]),
        Err(BusError::Servo {
            id: 2,
            status: status_error::ACCESS
        })
    ));
    bus.set_torque(true).expect("torque on");
    for id in IDS {
        assert!(handle.servo(id).expect("servo exists").torque_on);
    }
    // Feedback at rest: centre, 12 V, 30 °C, idle current, no error.
    for fb in feedback(&mut bus) {
        assert!(fb.position_rad.abs() < 1e-12);
        assert_eq!(fb.velocity_rad_s, 0.0);
        assert!((fb.voltage_v - 12.0).abs() < 1e-9);
        assert_eq!(fb.temperature_c, 30.0);
        assert!((fb.current_a - 0.05).abs() < 0.003);
        assert_eq!(fb.error_status, 0);
    }
    // The host may close the port and open it again.
    drop(bus);
    let mut bus =
        DynamixelBus::open(handle.path(), 1_000_000, IDS.to_vec(), TIMEOUT).expect("reopen");
    bus.set_torque(false).expect("torque off");
    assert!(!handle.servo(2).expect("servo exists").torque_on);
    let stats = handle.stop();
    assert!(stats.packets_answered >= 3 + 2 + 3 + 3 + 3);
    assert_eq!(stats.bad_packets, 0);
}

#[test]
fn feedback_converges_to_the_goals_within_the_lag() {
    let (handle, mut bus) = setup();
    bus.set_torque(true).expect("torque on");
    let goals = [0.5, -0.3, 1.0];
    bus.write_goals(&goals).expect("goals");
    let start = Instant::now();
    // Part of the way after a few milliseconds, moving towards the goals.
    std::thread::sleep(Duration::from_millis(5));
    let early = feedback(&mut bus);
    let t_early = start.elapsed().as_secs_f64();
    for (fb, goal) in early.iter().zip(goals) {
        let progress = fb.position_rad / goal;
        assert!(progress > 0.0 && progress < 1.0, "{progress}");
        assert!(fb.velocity_rad_s * goal > 0.0, "moves towards the goal");
        assert!(fb.current_a > 0.05, "current grows with the position error");
        // A first-order lag with τ = 30 ms, give or take a tick and the scheduler.
        let expected = 1.0 - (-t_early / 0.03).exp();
        assert!(progress <= expected + 0.05, "{progress} vs {expected}");
    }
    // Eight time constants later: there.
    let last = run_for(&mut bus, Duration::from_millis(240));
    for (fb, goal) in last.iter().zip(goals) {
        assert!(
            (fb.position_rad - goal).abs() <= TOL,
            "{} vs {goal}",
            fb.position_rad
        );
        assert!(fb.velocity_rad_s.abs() < 0.05);
        assert!((fb.current_a - 0.05).abs() < 0.01);
    }
    // The goals the servos hold are the ones written, to a tick.
    for (id, goal) in IDS.iter().zip(goals) {
        let state = handle.servo(*id).expect("servo exists");
        assert!((state.goal_rad - goal).abs() <= TOL / 2.0);
    }
}

#[test]
fn torque_off_holds_the_position() {
    let (handle, mut bus) = setup();
    bus.set_torque(true).expect("torque on");
    bus.write_goals(&[0.8, 0.8, 0.8]).expect("goals");
    std::thread::sleep(Duration::from_millis(20));
    bus.set_torque(false).expect("torque off");
    let held = feedback(&mut bus);
    assert!(held[0].position_rad > 0.1 && held[0].position_rad < 0.8);
    bus.write_goals(&[-0.5, -0.5, -0.5]).expect("goals");
    let later = run_for(&mut bus, Duration::from_millis(100));
    for (a, b) in held.iter().zip(&later) {
        assert_eq!(a.position_rad, b.position_rad, "position holds");
        assert_eq!(b.velocity_rad_s, 0.0);
        assert_eq!(b.current_a, 0.0);
    }
    // Torque on again: now it goes to the last goal.
    bus.set_torque(true).expect("torque on");
    let last = run_for(&mut bus, Duration::from_millis(250));
    assert!((last[1].position_rad + 0.5).abs() <= TOL);
    assert!(!handle.servo(9).is_some_and(|s| s.torque_on));
}

#[test]
fn a_silent_servo_times_out_within_the_timeout() {
    let (handle, mut bus) = setup();
    bus.set_torque(true).expect("torque on");
    assert!(handle.drop_replies_from(2));
    let mut out = [ServoFeedback::default(); 3];
    let start = Instant::now();
    let result = bus.read_feedback(&mut out);
    let elapsed = start.elapsed();
    assert!(
        matches!(result, Err(BusError::Timeout { id: 2 })),
        "{result:?}"
    );
    assert!(elapsed >= TIMEOUT, "{elapsed:?}");
    assert!(
        elapsed < TIMEOUT + Duration::from_millis(100),
        "{elapsed:?}"
    );
    assert!(matches!(bus.ping(2), Err(BusError::Timeout { id: 2 })));
    assert!(matches!(
        bus.set_torque(false),
        Err(BusError::Timeout { id: 2 })
    ));
    // Servos 1 and 3 still answer, and 2 does again once it is back.
    assert!(bus.ping(3).is_ok());
    assert!(handle.resume_replies_from(2));
    bus.read_feedback(&mut out).expect("all answer again");
    assert!(bus.stats().missing_replies >= 3);
    assert!(!handle.drop_replies_from(42), "no servo 42");
}

#[test]
fn an_injected_error_is_reported() {
    let (handle, mut bus) = setup();
    // Hardware error (overload): the servo keeps answering with the alert bit, and the
    // feedback carries its Hardware Error Status.
    assert!(handle.set_error(3, 0x20));
    let fb = feedback(&mut bus);
    assert_eq!(fb.map(|f| f.error_status), [0, 0, 0x20]);
    assert!((fb[2].voltage_v - 12.0).abs() < 1e-9, "data still valid");
    assert!(handle.set_error(3, 0));
    assert_eq!(feedback(&mut bus).map(|f| f.error_status), [0, 0, 0]);
    // An instruction the servo refuses: the error number comes back as BusError::Servo.
    assert!(handle.set_instruction_error(1, status_error::RESULT_FAIL));
    let mut out = [ServoFeedback::default(); 3];
    let result = bus.read_feedback(&mut out);
    assert!(
        matches!(
            result,
            Err(BusError::Servo {
                id: 1,
                status: 0x01
            })
        ),
        "{result:?}"
    );
    assert!(matches!(
        bus.set_torque(true),
        Err(BusError::Servo {
            id: 1,
            status: 0x01
        })
    ));
    // Wrong slice lengths and bad goals are refused before anything is sent.
    assert!(matches!(
        bus.write_goals(&[0.0]),
        Err(BusError::WrongCount {
            expected: 3,
            got: 1
        })
    ));
    assert!(matches!(
        bus.write_goals(&[0.0, f64::NAN, 0.0]),
        Err(BusError::NonFiniteGoal { index: 1, .. })
    ));
    assert!(matches!(
        bus.read_feedback(&mut out[..2]),
        Err(BusError::WrongCount {
            expected: 3,
            got: 2
        })
    ));
}

#[test]
fn garbage_on_the_line_is_survived() {
    let (handle, mut bus) = setup();
    // Towards the host: noise, a header with an impossible length, a false status packet
    // with a bad CRC, and a partial header right before the true replies.
    let garbage = [
        0x00, 0x55, 0x13, //
        0xFF, 0xFF, 0xFD, 0x00, 0x02, 0xFF, 0xFF, //
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x04, 0x00, 0x55, 0x00, 0x12, 0x34, //
        0xFF, 0xFF, 0xFD,
    ];
    handle.inject_garbage(&garbage);
    let fb = feedback(&mut bus);
    assert!(fb.iter().all(|f| f.position_rad.abs() < 1e-12));
    let stats = bus.stats();
    assert!(stats.bad_packets >= 2, "{stats:?}");
    assert!(stats.dropped_bytes >= garbage.len() as u64 - 3, "{stats:?}");

    // Towards the servos: a second writer on the same line sends noise and a truncated
    // packet; the servos resynchronise and answer the next request.
    let noise = serial2::SerialPort::open(handle.path(), 1_000_000).expect("second opener");
    let mut junk = vec![0xFF, 0x00, 0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x09];
    let truncated = protocol::Packet::write(1, 116, &[0, 0, 0, 0])
        .encode()
        .expect("short");
    junk.extend(&truncated[..truncated.len() - 3]);
    noise.write_all(&junk).expect("noise written");
    std::thread::sleep(Duration::from_millis(30));
    bus.set_torque(true).expect("servos answer after the noise");
    bus.write_goals(&[0.2, 0.2, 0.2]).expect("goals");
    let last = run_for(&mut bus, Duration::from_millis(200));
    assert!((last[0].position_rad - 0.2).abs() <= TOL);
    let vstats = handle.stop();
    assert!(vstats.dropped_bytes >= junk.len() as u64, "{vstats:?}");
}
