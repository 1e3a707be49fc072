//! The on-board agent and the host's `UdpBus` over loopback: goals reach the servos, telemetry
//! comes back, the watchdog turns the torque off in time, bad packets are dropped and counted.
#![cfg(unix)]

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use caudal_runtime::agent::{AgentError, AgentHandle};
use caudal_runtime::link::{self, Goals, WatchdogState};
use caudal_runtime::{
    Agent, AgentConfig, BusError, DynamixelBus, ServoBus, ServoFeedback, Token, UdpBus, VirtualBus,
    VirtualConfig,
};

const IDS: [u8; 3] = [1, 2, 3];
const TIMEOUT: Duration = Duration::from_millis(200);
const SECRET: &[u8] = b"sixteen or more bytes of secret";

#[derive(Debug, Clone, PartialEq)]
enum Event {
    Torque(bool),
    Goals(Vec<f64>),
    Read,
}

/// A servo bus that records what it is told, with the time, and fails reads on request.
#[derive(Clone, Default)]
struct Recorder {
    log: Arc<Mutex<Vec<(Instant, Event)>>>,
    fail_reads: Arc<AtomicUsize>,
}

impl Recorder {
    fn events(&self) -> Vec<(Instant, Event)> {
        self.log.lock().expect("log").clone()
    }
    fn push(&self, e: Event) {
        self.log.lock().expect("log").push((Instant::now(), e));
    }
}

struct FakeBus {
    ids: Vec<u8>,
    rec: Recorder,
}

impl ServoBus for FakeBus {
    fn ids(&self) -> &[u8] {
        &self.ids
    }
    fn set_torque(&mut self, on: bool) -> Result<(), BusError> {
        self.rec.push(Event::Torque(on));
        Ok(())
    }
    fn write_goals(&mut self, goals_rad: &[f64]) -> Result<(), BusError> {
        self.rec.push(Event::Goals(goals_rad.to_vec()));
        Ok(())
    }
    fn read_feedback(&mut self, out: &mut [ServoFeedback]) -> Result<(), BusError> {
        self.rec.push(Event::Read);
        let fail = self.rec.fail_reads.load(Ordering::Acquire);
        if fail > 0 {
            self.rec.fail_reads.store(fail - 1, Ordering::Release);
            return Err(BusError::Timeout { id: self.ids[0] });
        }
        for (k, f) in out.iter_mut().enumerate() {
            *f = ServoFeedback {
                position_rad: 0.1 * k as f64,
                voltage_v: 12.0,
                temperature_c: 30.0,
                ..Default::default()
            };
        }
        Ok(())
    }
}

/// The tests here measure time: one at a time, so they do not load each other's threads.
static SERIAL: Mutex<()> = Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn loopback() -> SocketAddr {
    "127.0.0.1:0".parse().expect("an address")
}

fn fake_agent(token: Option<Token>) -> (Recorder, AgentHandle) {
    let rec = Recorder::default();
    let bus = FakeBus {
        ids: IDS.to_vec(),
        rec: rec.clone(),
    };
    let config = AgentConfig {
        listen: loopback(),
        token,
        ..AgentConfig::default()
    };
    let agent = Agent::bind(Box::new(bus), config).expect("binds loopback");
    (rec, agent.spawn().expect("spawns"))
}

fn token() -> Token {
    Token::new(SECRET).expect("long enough")
}

#[test]
fn goals_reach_a_virtual_bus_through_the_agent_and_telemetry_comes_back() {
    let _serial = one_at_a_time();
    let servos = VirtualBus::spawn(IDS.to_vec(), VirtualConfig::default()).expect("virtual bus");
    let serial = DynamixelBus::open(
        servos.path(),
        1_000_000,
        IDS.to_vec(),
        Duration::from_millis(50),
    )
    .expect("opens the pseudo-terminal");
    let config = AgentConfig {
        listen: loopback(),
        token: Some(token()),
        ..AgentConfig::default()
    };
    let agent = Agent::bind(Box::new(serial), config)
        .expect("binds")
        .spawn()
        .expect("spawns");
    assert!(!servos.servo(1).expect("servo 1").torque_on, "starts off");
    let mut host =
        UdpBus::connect(agent.addr(), IDS.to_vec(), Some(token()), TIMEOUT).expect("host socket");
    host.set_torque(true).expect("torque on");
    for id in IDS {
        assert!(servos.servo(id).expect("servo").torque_on);
    }
    let goals = [0.4, -0.2, 0.1];
    let mut fb = [ServoFeedback::default(); 3];
    let cycles = 40;
    for _ in 0..cycles {
        host.write_goals(&goals).expect("goals");
        host.read_feedback(&mut fb).expect("telemetry");
        std::thread::sleep(Duration::from_millis(5));
    }
    // 40 cycles of 5+ ms: more than six time constants, the servos are there.
    for (k, id) in IDS.iter().enumerate() {
        let s = servos.servo(*id).expect("servo");
        assert!((s.goal_rad - goals[k]).abs() < 0.002, "{s:?}");
        assert!((fb[k].position_rad - goals[k]).abs() < 0.01, "{:?}", fb[k]);
        assert!((fb[k].voltage_v - 12.0).abs() < 1e-6);
        assert_eq!(fb[k].temperature_c, 30.0);
    }
    let status = host.agent_status().expect("telemetry seen");
    assert_eq!(status.watchdog, WatchdogState::Active);
    assert!(status.torque_on);
    // One packet for the torque, one per cycle; none dropped on either side.
    assert_eq!(status.counters.packets_ok, 1 + cycles);
    assert_eq!(
        status.counters.dropped_malformed + status.counters.dropped_auth,
        0
    );
    let stats = host.stats();
    assert_eq!(
        (stats.sent, stats.received, stats.stale),
        (1 + cycles, 1 + cycles, 0)
    );
    // Stopping the agent turns the torque off.
    let end = agent.stop().expect("stops cleanly");
    assert!(!end.torque_on);
    for id in IDS {
        assert!(!servos.servo(id).expect("servo").torque_on);
    }
}

/// Sends goals at 100 Hz for `cycles`, then stops; returns the instant before the last send.
fn burst(host: &mut UdpBus, cycles: usize) -> Instant {
    let mut fb = [ServoFeedback::default(); 3];
    let mut last = Instant::now();
    for c in 0..cycles {
        last = Instant::now();
        host.write_goals(&[0.01 * c as f64, 0.0, 0.0])
            .expect("goals");
        host.read_feedback(&mut fb).expect("telemetry");
        std::thread::sleep(Duration::from_millis(10));
    }
    last
}

#[test]
fn the_watchdog_turns_the_torque_off_within_100_ms_of_the_last_goal() {
    let _serial = one_at_a_time();
    let (rec, agent) = fake_agent(None);
    let mut host = UdpBus::connect(agent.addr(), IDS.to_vec(), None, TIMEOUT).expect("socket");
    host.set_torque(true).expect("torque on");
    let trials = 5u64;
    let mut latencies = Vec::new();
    for trial in 0..trials {
        let start = rec.events().len();
        burst(&mut host, 20);
        // Goals every 10 ms: no trip while they come.
        assert_eq!(
            agent.stats().counters.watchdog_trips,
            trial,
            "tripped while goals were arriving"
        );
        std::thread::sleep(Duration::from_millis(250));
        let events = &rec.events()[start..];
        let last_goal = events
            .iter()
            .rposition(|(_, e)| matches!(e, Event::Goals(_)))
            .expect("goals reached the bus");
        let off = events[last_goal..]
            .iter()
            .find(|(_, e)| *e == Event::Torque(false))
            .expect("the watchdog turned the torque off");
        let latency = off.0 - events[last_goal].0;
        latencies.push(latency);
        let stats = agent.stats();
        assert_eq!(stats.counters.watchdog_trips, trial + 1);
        assert_eq!(stats.watchdog, WatchdogState::TorqueOff);
        assert!(!stats.torque_on);
        // The next burst's goals carry the torque flag: the torque comes back on.
        host.set_torque(true).expect("torque on again");
        assert!(agent.stats().torque_on);
    }
    let max = latencies.iter().max().copied().unwrap_or_default();
    let min = latencies.iter().min().copied().unwrap_or_default();
    eprintln!(
        "watchdog: last goal → torque off, as the bus saw it, over {trials} trials: min {:.1} ms, max {:.1} ms",
        min.as_secs_f64() * 1e3,
        max.as_secs_f64() * 1e3
    );
    assert!(max < Duration::from_millis(100), "{latencies:?}");
    // Not early either: the torque stays on through the hold (50 ms) and until the torque-off
    // time less the agent's 10 ms margin.
    assert!(min > Duration::from_millis(85), "{latencies:?}");
}

#[test]
fn the_watchdog_switches_a_virtual_servo_off_within_100_ms() {
    let _serial = one_at_a_time();
    let servos = VirtualBus::spawn(IDS.to_vec(), VirtualConfig::default()).expect("virtual bus");
    let serial = DynamixelBus::open(
        servos.path(),
        1_000_000,
        IDS.to_vec(),
        Duration::from_millis(50),
    )
    .expect("opens");
    let config = AgentConfig {
        listen: loopback(),
        ..AgentConfig::default()
    };
    let agent = Agent::bind(Box::new(serial), config)
        .expect("binds")
        .spawn()
        .expect("spawns");
    let mut host = UdpBus::connect(agent.addr(), IDS.to_vec(), None, TIMEOUT).expect("socket");
    host.set_torque(true).expect("torque on");
    let last_send = burst(&mut host, 10);
    assert!(servos.servo(1).expect("servo").torque_on);
    // Watch servo 1 (the first the agent switches off) every half millisecond.
    let off = loop {
        let now = Instant::now();
        if !servos.servo(1).expect("servo").torque_on {
            break now;
        }
        assert!(now - last_send < Duration::from_millis(500), "never off");
        std::thread::sleep(Duration::from_micros(500));
    };
    let latency = off - last_send;
    eprintln!(
        "watchdog on the virtual bus: last goal sent → servo 1 torque off: {:.1} ms",
        latency.as_secs_f64() * 1e3
    );
    assert!(latency < Duration::from_millis(100), "{latency:?}");
    let stats = agent.stop().expect("stops");
    assert_eq!(stats.counters.watchdog_trips, 1);
    let trip = stats.last_trip_latency.expect("tripped once");
    assert!(trip < Duration::from_millis(100), "{trip:?}");
}

/// Sends `bytes` from `socket` to the agent.
fn send(socket: &UdpSocket, agent: SocketAddr, bytes: &[u8]) {
    socket.send_to(bytes, agent).expect("send");
}

/// Sends a valid signed goals packet with `seq` and returns the telemetry answering it.
fn exchange(socket: &UdpSocket, agent: SocketAddr, seq: u64) -> link::Telemetry {
    let mut wire = Vec::new();
    let goals = Goals::new(seq, true, &[0.0, 0.1, 0.2]).expect("valid");
    link::encode_goals(&goals, Some(&token()), &mut wire);
    send(socket, agent, &wire);
    let mut buf = [0u8; link::MAX_PACKET];
    let n = socket.recv(&mut buf).expect("telemetry in time");
    let t = link::decode_telemetry(&buf[..n], Some(&token())).expect("valid telemetry");
    assert_eq!(t.seq, seq);
    t
}

#[test]
fn replayed_malformed_and_wrongly_signed_packets_are_dropped_and_counted() {
    let _serial = one_at_a_time();
    let (rec, agent) = fake_agent(Some(token()));
    let socket = UdpSocket::bind(loopback()).expect("socket");
    socket
        .set_read_timeout(Some(Duration::from_secs(2)))
        .expect("timeout");
    let to = agent.addr();
    let first = exchange(&socket, to, 100);
    assert_eq!(first.counters.packets_ok, 1);
    let mut wire = Vec::new();
    let goals = |seq| Goals::new(seq, true, &[1.0, 1.0, 1.0]).expect("valid");
    // Replays: the same sequence number again, and an older one.
    link::encode_goals(&goals(100), Some(&token()), &mut wire);
    send(&socket, to, &wire);
    link::encode_goals(&goals(99), Some(&token()), &mut wire);
    send(&socket, to, &wire);
    // Wrongly signed: another token, no tag, a changed byte.
    let other = Token::new(b"another secret of enough bytes").expect("long enough");
    link::encode_goals(&goals(200), Some(&other), &mut wire);
    send(&socket, to, &wire);
    link::encode_goals(&goals(201), None, &mut wire);
    send(&socket, to, &wire);
    link::encode_goals(&goals(202), Some(&token()), &mut wire);
    let mut changed = wire.clone();
    changed[20] ^= 0x40;
    send(&socket, to, &changed);
    // Malformed: truncated, garbage, another version, the wrong servo count.
    send(&socket, to, &wire[..wire.len() - 1]);
    send(&socket, to, b"not a packet at all");
    let mut v2 = wire.clone();
    v2[2] = 2;
    send(&socket, to, &v2);
    let two = Goals::new(203, true, &[0.0, 0.0]).expect("valid");
    link::encode_goals(&two, Some(&token()), &mut wire);
    send(&socket, to, &wire);
    // None of them was answered: the next datagram is the answer to the next valid packet,
    // which also carries the counters (datagrams on loopback from one socket keep order).
    let t = exchange(&socket, to, 101);
    let c = t.counters;
    assert_eq!(c.packets_ok, 2, "{c:?}");
    assert_eq!(c.dropped_replay, 2, "{c:?}");
    assert_eq!(c.dropped_auth, 3, "{c:?}");
    assert_eq!(c.dropped_malformed, 4, "{c:?}");
    assert_eq!(c.watchdog_trips + c.bus_errors, 0, "{c:?}");
    // Only the two valid packets' goals reached the bus.
    let goals_seen: Vec<Vec<f64>> = rec
        .events()
        .into_iter()
        .filter_map(|(_, e)| match e {
            Event::Goals(g) => Some(g),
            _ => None,
        })
        .collect();
    assert_eq!(goals_seen.len(), 2);
    assert!(goals_seen.iter().all(|g| g[0] == 0.0));
    let end = agent.stop().expect("stops").counters;
    let drops = |c: link::AgentCounters| {
        (
            c.packets_ok,
            c.dropped_replay,
            c.dropped_auth,
            c.dropped_malformed,
        )
    };
    assert_eq!(drops(end), drops(c));
}

#[test]
fn a_non_loopback_bind_without_a_token_is_refused() {
    let _serial = one_at_a_time();
    for addr in ["0.0.0.0:0", "192.0.2.1:7450", "[::]:0"] {
        let config = AgentConfig {
            listen: addr.parse().expect("an address"),
            ..AgentConfig::default()
        };
        let rec = Recorder::default();
        let bus = FakeBus {
            ids: IDS.to_vec(),
            rec: rec.clone(),
        };
        let e = Agent::bind(Box::new(bus), config).expect_err("refused");
        assert!(matches!(e, AgentError::NoToken { .. }), "{e}");
        assert!(e.to_string().contains("without a token"), "{e}");
        assert!(rec.events().is_empty(), "the bus was not touched");
    }
    // With a token the same address binds.
    let config = AgentConfig {
        listen: "0.0.0.0:0".parse().expect("an address"),
        token: Some(token()),
        ..AgentConfig::default()
    };
    let bus = FakeBus {
        ids: IDS.to_vec(),
        rec: Recorder::default(),
    };
    let agent = Agent::bind(Box::new(bus), config).expect("binds with a token");
    assert!(agent.local_addr().expect("bound").ip().is_unspecified());
}

#[test]
fn a_bus_error_turns_the_torque_off_and_reaches_the_host() {
    let _serial = one_at_a_time();
    let (rec, agent) = fake_agent(None);
    let mut host = UdpBus::connect(agent.addr(), IDS.to_vec(), None, TIMEOUT).expect("socket");
    host.set_torque(true).expect("torque on");
    let mut fb = [ServoFeedback::default(); 3];
    host.write_goals(&[0.0; 3]).expect("goals");
    host.read_feedback(&mut fb).expect("telemetry");
    assert!((fb[2].position_rad - 0.2).abs() < 1e-6);
    rec.fail_reads.store(1, Ordering::Release);
    host.write_goals(&[0.0; 3]).expect("goals");
    let e = host
        .read_feedback(&mut fb)
        .expect_err("the agent's bus failed");
    assert!(matches!(e, BusError::AgentBus { .. }), "{e}");
    let events = rec.events();
    let n = events.len();
    assert_eq!(events[n - 2].1, Event::Read);
    assert_eq!(
        events[n - 1].1,
        Event::Torque(false),
        "torque off after the error"
    );
    let stats = agent.stats();
    assert_eq!(stats.counters.bus_errors, 1);
    assert!(!stats.torque_on);
    assert!(stats
        .last_bus_error
        .as_deref()
        .is_some_and(|m| m.contains("servo 1")));
    // Wrong goals never leave the host.
    assert!(matches!(
        host.write_goals(&[f64::NAN, 0.0, 0.0]),
        Err(BusError::NonFiniteGoal { index: 0, .. })
    ));
    assert!(matches!(
        host.write_goals(&[0.0]),
        Err(BusError::WrongCount {
            expected: 3,
            got: 1
        })
    ));
}

#[test]
fn a_silent_agent_is_a_timeout_and_another_token_too() {
    let _serial = one_at_a_time();
    // A socket that never answers.
    let silent = UdpSocket::bind(loopback()).expect("socket");
    let mut host = UdpBus::connect(
        silent.local_addr().expect("bound"),
        IDS.to_vec(),
        None,
        Duration::from_millis(30),
    )
    .expect("socket");
    let t0 = Instant::now();
    let e = host.set_torque(true).expect_err("no answer");
    assert!(
        matches!(e, BusError::AgentTimeout { waited_ms: 30, .. }),
        "{e}"
    );
    assert!(t0.elapsed() < Duration::from_secs(1));
    // An agent with another token drops the host's packets: the host times out.
    let (_rec, agent) = fake_agent(Some(token()));
    let other = Token::new(b"another secret of enough bytes").expect("long enough");
    let mut host = UdpBus::connect(
        agent.addr(),
        IDS.to_vec(),
        Some(other),
        Duration::from_millis(50),
    )
    .expect("socket");
    assert!(matches!(
        host.set_torque(true),
        Err(BusError::AgentTimeout { .. })
    ));
    assert_eq!(agent.stats().counters.dropped_auth, 1);
    // A host with other servos than the agent's: dropped as malformed.
    let mut host = UdpBus::connect(
        agent.addr(),
        vec![1, 2],
        Some(token()),
        Duration::from_millis(50),
    )
    .expect("socket");
    assert!(host.set_torque(true).is_err());
    assert_eq!(agent.stats().counters.dropped_malformed, 1);
}
