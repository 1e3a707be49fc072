//! Regression: with the servo joint model the tadpole ran at its file's tolerance (rtol 0.05,
//! tuned for prescribed joints) and the stiff position loops went unresolved — tail N3 at 40°,
//! 2 Hz, ξ = 30° "swam" 0.714 m/s against 0.577 m/s converged, and 0.17 m/s in vacuum. The
//! servo model now caps the tolerance (`SERVO_RTOL`); at the bundled settings the run agrees
//! with a tight one.

use caudal_core::{summarize, MetricInputs, SimOptions, Simulator};
use caudal_robots::chain::SERVO_RTOL;
use caudal_robots::spec::JointModel;
use caudal_robots::{build, load, BuildOptions, GaitKind, GaitSpec, RobotFile};
use std::path::Path;

fn n3() -> RobotFile {
    load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml"))
        .expect("bundled robot file loads")
}

/// Speed of a servo-model run with the model's own options, or with `rtol` when given.
fn speed(f: &RobotFile, duration: f64, rtol: Option<f64>) -> f64 {
    let m = build(
        f,
        &BuildOptions {
            gait: GaitSpec {
                kind: GaitKind::Cpg,
                amplitude_deg: 40.0,
                frequency_hz: 2.0,
                phase_lag_deg: 30.0,
                bias_deg: 0.0,
                ..GaitSpec::default()
            },
            thrust_test: false,
            current_m_s: None,
            joint_model: Some(JointModel::Servo),
        },
    )
    .expect("builds");
    assert!(m.sim.rtol <= SERVO_RTOL, "tolerance capped: {}", m.sim.rtol);
    let opt = SimOptions {
        duration,
        rtol: rtol.unwrap_or(m.sim.rtol),
        atol: rtol.map_or(m.sim.atol, |r| r * 1e-2),
        ..m.sim.clone()
    };
    let inputs = MetricInputs {
        mass: m.mass,
        gravity: m.gravity,
        body_length: m.body_length,
        clamped: false,
    };
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
    summarize(&tr, &inputs).expect("summary").speed
}

#[test]
fn servo_model_at_the_bundled_settings_agrees_with_a_tight_run() {
    let f = n3();
    let bundled = speed(&f, 4.0, None);
    let tight = speed(&f, 4.0, Some(1e-6));
    assert!(
        (bundled - tight).abs() < 2e-3 * tight,
        "bundled {bundled} vs tight {tight} m/s"
    );
}

#[test]
fn servo_model_does_not_swim_in_vacuum_at_the_bundled_settings() {
    let mut f = n3();
    f.fluid.density_kg_m3 = 0.0;
    let v = speed(&f, 4.0, None);
    assert!(v.abs() < 0.01, "{v} m/s in vacuum");
}
