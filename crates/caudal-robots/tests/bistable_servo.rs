//! The bistable fish with its servos in the loop (`simulation.joint_model = "servo"`): servos
//! far faster than the path needs change nothing, and servos slower than the path needs cut the
//! swing of the tail.

use caudal_core::metrics::{summarize, MetricInputs, Summary};
use caudal_core::{SimOptions, Simulator};
use caudal_robots::spec::JointModel;
use caudal_robots::{load_robot, BistableFile, BuildOptions, GaitKind};
use std::path::Path;

fn wide_fish() -> BistableFile {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/bistable-fish-wide.toml");
    match load_robot(&p)
        .expect("bundled robot file loads")
        .into_kind::<BistableFile>()
    {
        Ok(f) => f,
        Err(other) => panic!("not a bistable fish: {}", other.name()),
    }
}

fn run(f: &BistableFile, kind: GaitKind, joint_model: JointModel) -> Summary {
    let mut g = f.gait.clone();
    g.kind = kind;
    g.frequency_hz = 4.0;
    g.amplitude_deg = 60.0;
    g.gamma_m = 0.02;
    g.delta_l_m = 0.02;
    g.ramp_s = 1.0;
    let m = f
        .build(&BuildOptions {
            gait: g,
            thrust_test: false,
            current_m_s: None,
            joint_model: Some(joint_model),
        })
        .expect("builds");
    let inputs = MetricInputs {
        mass: m.mass,
        gravity: m.gravity,
        body_length: m.body_length,
        clamped: false,
    };
    // Tighter than the robot file's rtol 0.02 (speeds within 0.7 %): the test compares two
    // drives, not two integration errors.
    let opt = SimOptions {
        duration: 3.0,
        rtol: 1e-4,
        atol: 1e-6,
        ..m.sim.clone()
    };
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
    summarize(&tr, &inputs).expect("summary")
}

#[test]
fn servos_faster_than_the_path_change_nothing() {
    let mut f = wide_fish();
    f.servo.no_load_speed_rpm = 10_000.0;
    for kind in [GaitKind::Monostable, GaitKind::Bistable] {
        let ideal = run(&f, kind, JointModel::Ideal);
        let servo = run(&f, kind, JointModel::Servo);
        let rel = (servo.speed - ideal.speed).abs() / ideal.speed;
        assert!(rel < 5e-3, "{kind:?}: {} vs {}", servo.speed, ideal.speed);
        let rel_p = (servo.mean_power - ideal.mean_power).abs() / ideal.mean_power;
        assert!(
            rel_p < 2e-2,
            "{kind:?}: {} vs {} W",
            servo.mean_power,
            ideal.mean_power
        );
    }
}

#[test]
fn servos_slower_than_the_path_cut_the_swing() {
    // Both 4 Hz paths need about 55 rpm at the cranks.
    let mut f = wide_fish();
    f.servo.no_load_speed_rpm = 30.0;
    for kind in [GaitKind::Monostable, GaitKind::Bistable] {
        let ideal = run(&f, kind, JointModel::Ideal);
        let servo = run(&f, kind, JointModel::Servo);
        assert!(
            servo.fin_tip_amplitude < 0.95 * ideal.fin_tip_amplitude,
            "{kind:?}: tip {} vs {} m",
            servo.fin_tip_amplitude,
            ideal.fin_tip_amplitude
        );
        assert!(servo.speed < ideal.speed, "{kind:?}");
    }
}
