//! Regression (issue 13, item 4): bounded memory. `simulate --duration-s 1e6` used to grow to
//! 500 MB and on, since every sample of the run was kept (and room for all of them reserved at
//! the start). The recorder now keeps at most a fixed number of samples — the latest, which
//! the summary's steady window uses — so memory is bounded whatever the duration.

use caudal_core::metrics::{summarize, MetricInputs};
use caudal_core::{Recorder, Simulator, RECORD_LIMIT};
use caudal_robots::{load_robot, BuildOptions};
use std::path::Path;

#[test]
fn a_long_run_keeps_a_bounded_tail_and_the_same_summary() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let robot = load_robot(&path).expect("robot");
    let m = robot
        .build(&BuildOptions {
            gait: robot.gait().clone(),
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("build");
    let inputs = MetricInputs {
        mass: m.mass,
        gravity: m.gravity,
        body_length: m.body_length,
        clamped: false,
    };
    let period = 1.0 / robot.gait().frequency_hz;
    let spc = m.sim.samples_per_cycle;
    let duration = 60.0;
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let bodies = sim.dynamics().model().bodies.len();
    // The cap: 20 beat cycles' samples, a tenth of the run.
    let limit = 20 * spc;
    let run = |sim: &mut Simulator<_>, limit: usize| {
        sim.reset(&m.q0, &m.v0, &m.sim).expect("reset");
        let mut rec =
            Recorder::new(period, spc, bodies, limit.min(4096), f64::INFINITY).with_limit(limit);
        let mut peak = 0;
        sim.advance_with(duration, &mut |o: &caudal_core::Observation<'_>| {
            let f = caudal_core::Observer::observe(&mut rec, o);
            peak = peak.max(rec.trajectory().t.len());
            f
        })
        .expect("run");
        (rec.finish(sim.stats()), peak)
    };
    let (full, _) = run(&mut sim, usize::MAX);
    let (tail, peak) = run(&mut sim, limit);
    assert!(
        peak <= limit,
        "kept {peak} samples, more than the cap {limit}"
    );
    assert_eq!(tail.dropped + tail.t.len(), full.t.len());
    // The kept samples are the run's latest, bit for bit.
    assert_eq!(tail.t.last(), full.t.last());
    assert_eq!(
        tail.x[tail.x.len() - 1].to_bits(),
        full.x[full.x.len() - 1].to_bits()
    );
    let a = summarize(&full, &inputs).expect("summary");
    let b = summarize(&tail, &inputs).expect("summary of the tail");
    let tol = a.estimates.speed.uncertainty + b.estimates.speed.uncertainty + 1e-9;
    assert!(
        (a.speed - b.speed).abs() <= tol,
        "{} vs {}",
        a.speed,
        b.speed
    );
    let tol = a.estimates.mean_power.uncertainty + b.estimates.mean_power.uncertainty + 1e-9;
    assert!((a.mean_power - b.mean_power).abs() <= tol);
    // The run's own recorder is capped too (and reserves no more than the cap).
    const { assert!(RECORD_LIMIT <= 1 << 20) };
}
