//! Physical laws the engine must obey on the bundled tadpole (issue 2, item 7): conservation
//! in vacuum, mirror symmetry, zero amplitude, step refinement. No remembered numbers.

use caudal_core::{summarize, Cpg, Gait, MetricInputs, SimOptions, Simulator, Summary};
use caudal_robots::spec::JointModel;
use caudal_robots::{build, load, BuildOptions, GaitSpec, RobotFile, RobotModel};
use std::path::Path;

fn robot(n: u32) -> RobotFile {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/tadpole-n{n}.toml"));
    load(&p).expect("bundled robot file loads")
}

fn gait(a: f64, f: f64, xi: f64, b: f64) -> GaitSpec {
    GaitSpec {
        amplitude_deg: a,
        frequency_hz: f,
        phase_lag_deg: xi,
        bias_deg: b,
        ..GaitSpec::default()
    }
}

fn built(file: &RobotFile, g: GaitSpec) -> RobotModel {
    build(
        file,
        &BuildOptions {
            gait: g,
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        },
    )
    .expect("builds")
}

fn run(
    m: RobotModel,
    opt: &SimOptions,
) -> (
    Option<Summary>,
    Simulator<Box<dyn Gait>>,
    caudal_core::Trajectory,
) {
    let inp = MetricInputs {
        mass: m.mass,
        gravity: m.gravity,
        body_length: m.body_length,
        clamped: false,
    };
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, opt).expect("runs");
    // No summary for runs shorter than the estimator needs (the momentum tests use 2 s).
    (summarize(&tr, &inp), sim, tr)
}

fn opts(duration: f64, rtol: f64) -> SimOptions {
    SimOptions {
        duration,
        rtol,
        atol: rtol * 1e-2,
        ..SimOptions::default()
    }
}

#[test]
fn vacuum_beating_tail_keeps_total_momentum() {
    let mut f = robot(3);
    f.fluid.density_kg_m3 = 0.0;
    let mut errs = Vec::new();
    for rtol in [1e-5, 1e-8] {
        let m = built(&f, gait(30.0, 1.7, 60.0, 10.0));
        let (_, sim, tr) = run(m, &opts(2.0, rtol));
        let d = sim.dynamics();
        let p = d.linear_momentum();
        let h = d.angular_momentum();
        // The robot moved and wiggled (the test is not vacuous) …
        let moved = tr.yaw.iter().fold(0.0f64, |a, &y| a.max(y.abs()));
        assert!(
            moved > 1e-3,
            "head yaw should respond to the tail, max {moved}"
        );
        // … but total momentum started at zero and stays there.
        errs.push(p[0].abs().max(p[1].abs()).max(h.abs()));
    }
    // Momentum scale: the tail's links move at ~1 m/s with ~1 kg.
    assert!(errs[1] < 1e-6, "momentum drift {errs:?}");
    assert!(
        errs[1] < 0.1 * errs[0],
        "drift must shrink with the tolerance: {errs:?}"
    );
}

#[test]
fn vacuum_servo_driven_tail_keeps_total_momentum() {
    // The servo joints are torque-driven coordinates: their torques are internal too.
    let mut f = robot(3);
    f.fluid.density_kg_m3 = 0.0;
    let m = build(
        &f,
        &BuildOptions {
            gait: gait(40.0, 2.0, 30.0, 0.0),
            thrust_test: false,
            current_m_s: None,
            joint_model: Some(JointModel::Servo),
        },
    )
    .expect("builds");
    let (_, sim, tr) = run(m, &opts(2.0, 1e-8));
    let moved = tr.yaw.iter().fold(0.0f64, |a, &y| a.max(y.abs()));
    assert!(
        moved > 1e-3,
        "head yaw should respond to the tail, max {moved}"
    );
    let d = sim.dynamics();
    let (p, h) = (d.linear_momentum(), d.angular_momentum());
    let err = p[0].abs().max(p[1].abs()).max(h.abs());
    assert!(err < 1e-6, "momentum drift {p:?} {h}");
}

#[test]
fn vacuum_plucked_fin_conserves_energy_without_damping() {
    let mut f = robot(3);
    f.fluid.density_kg_m3 = 0.0;
    f.fin.damping_s = 0.0;
    let m = built(&f, gait(0.0, 1.0, 0.0, 0.0));
    // Pluck: bend every fin joint by 0.05 rad, release from rest.
    let mut q0 = m.q0.clone();
    for c in 3..q0.len() {
        q0[c] = 0.05;
    }
    let nd = q0.len();
    let inp_v0 = vec![0.0; nd];
    // Energy at release (all in the springs), from the model itself.
    let e_init = {
        let mut d = m.dynamics.clone();
        let cmd = vec![caudal_core::JointCommand::default(); 8];
        d.kinematics(&q0, &inp_v0, None, &cmd);
        d.spring_energy() + d.kinetic_energy()
    };
    assert!(e_init > 0.0);
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let mut drift = Vec::new();
    for rtol in [1e-5, 1e-8] {
        let _ = sim.run(&q0, &inp_v0, &opts(0.2, rtol)).expect("runs");
        let d = sim.dynamics();
        let e_end = d.kinetic_energy() + d.spring_energy();
        let ke = d.kinetic_energy();
        let e0 = e_init;
        assert!(ke > 0.05 * e0, "the fin must be moving (ke {ke}, e0 {e0})");
        drift.push(((e_end - e0) / e0).abs());
    }
    assert!(drift[1] < 1e-5, "energy drift {drift:?}");
    assert!(
        drift[1] < drift[0],
        "drift must shrink with the tolerance {drift:?}"
    );
}

#[test]
fn zero_amplitude_gives_zero_speed() {
    let f = robot(3);
    let s = run(built(&f, gait(0.0, 2.0, 30.0, 0.0)), &opts(4.0, 1e-4))
        .0
        .expect("summary");
    assert!(s.speed.abs() < 1e-12, "speed {}", s.speed);
}

#[test]
fn zero_bias_swims_straight() {
    let f = robot(3);
    let (s, _, tr) = run(built(&f, gait(30.0, 2.0, 30.0, 0.0)), &opts(8.0, 1e-4));
    let s = s.expect("summary");
    assert!(s.speed > 0.1);
    // The start-up beat may set a heading, after which the path is a straight line: the
    // heading over the second half of the run does not change.
    let n = tr.yaw.len();
    let dpsi = (tr.yaw[n - 1] - tr.yaw[n / 2]).abs();
    assert!(
        dpsi < 1e-3,
        "heading changed by {dpsi} rad while swimming 'straight'"
    );
    assert!(
        s.yaw_rate.abs().to_degrees() < 0.5,
        "yaw rate {} deg/s",
        s.yaw_rate.to_degrees()
    );
}

#[test]
fn mirrored_bias_gives_exactly_mirrored_motion() {
    // The mirror image of a gait with bias B and phases γ is bias −B with phases γ + π.
    let f = robot(3);
    let make = |b: f64, shift: f64| {
        let m = built(&f, gait(30.0, 2.0, 30.0, b));
        let cpg = caudal_core::Cpg::new(caudal_core::CpgParams {
            frequency: 2.0,
            amplitude: vec![
                0.0,
                30f64.to_radians(),
                30f64.to_radians(),
                30f64.to_radians(),
            ],
            bias: vec![b.to_radians(), 0.0, 0.0, 0.0],
            phase_lag: 30f64.to_radians(),
            coupling: 10.0,
            lambda_amplitude: 10.0,
            lambda_bias: 10.0,
        });
        let phases: Vec<f64> = (0..4)
            .map(|i| -(i as f64) * 30f64.to_radians() + shift)
            .collect();
        let g: Box<dyn Gait> = Box::new(cpg.with_initial_phases(phases));
        let mut sim = Simulator::new(m.dynamics, g, m.actuators).expect("sim");
        sim.run(&m.q0, &m.v0, &opts(4.0, 1e-6)).expect("runs")
    };
    let l = make(10.0, 0.0);
    let r = make(-10.0, std::f64::consts::PI);
    let scale = l.x.last().unwrap().abs();
    for k in 0..l.t.len() {
        assert!((l.x[k] - r.x[k]).abs() < 1e-6 * scale);
        assert!((l.y[k] + r.y[k]).abs() < 1e-6 * scale);
        assert!((l.yaw[k] + r.yaw[k]).abs() < 1e-6);
    }
    let turned = l.yaw.last().unwrap().abs();
    assert!(
        turned > 0.02,
        "a 10° bias must turn the robot (turned {turned} rad)"
    );
}

#[test]
fn mirrored_bias_gives_mirrored_turn_rates() {
    let f = robot(3);
    let a = run(built(&f, gait(30.0, 2.0, 30.0, 10.0)), &opts(10.0, 1e-4))
        .0
        .expect("summary");
    let b = run(built(&f, gait(30.0, 2.0, 30.0, -10.0)), &opts(10.0, 1e-4))
        .0
        .expect("summary");
    assert!(a.yaw_rate * b.yaw_rate < 0.0);
    assert!((a.yaw_rate + b.yaw_rate).abs() < 0.02 * a.yaw_rate.abs());
    assert!(a.turning_radius.is_some());
}

#[test]
fn refining_tolerance_and_step_tenfold_changes_speed_little() {
    let f = robot(3);
    let base = opts(10.0, 1e-3);
    let s0 = run(built(&f, gait(30.0, 2.0, 30.0, 0.0)), &base)
        .0
        .expect("summary");
    let fine = SimOptions {
        rtol: 1e-4,
        atol: 1e-6,
        max_step: Some(0.1 * 0.5 / base.samples_per_cycle as f64),
        ..base.clone()
    };
    let s1 = run(built(&f, gait(30.0, 2.0, 30.0, 0.0)), &fine)
        .0
        .expect("summary");
    let rel = (s0.speed - s1.speed).abs() / s1.speed;
    assert!(rel < 0.005, "speed {} vs {} ({rel})", s0.speed, s1.speed);
}

#[test]
fn cpg_locks_to_commanded_lags_from_random_phases() {
    // Deterministic pseudo-random initial phases.
    let mut rng = caudal_core::rng::SeededRng::new(12345);
    let mut rnd = || rng.uniform_in(0.0, std::f64::consts::TAU);
    for trial in 0..5 {
        let n = 3 + trial % 3;
        let lag = (30.0 + 20.0 * trial as f64).to_radians();
        let cpg = Cpg::new(caudal_core::CpgParams {
            frequency: 1.7,
            amplitude: vec![30f64.to_radians(); n],
            bias: vec![0.0; n],
            phase_lag: lag,
            coupling: 10.0,
            lambda_amplitude: 10.0,
            lambda_bias: 10.0,
        })
        .with_initial_phases((0..n).map(|_| rnd()).collect());
        let mut s = vec![0.0; cpg.states()];
        cpg.init(&mut s);
        let mut d = vec![0.0; s.len()];
        let h = 1e-3;
        for _ in 0..20_000 {
            // RK2 is plenty for this smooth system.
            cpg.derivative(0.0, &s, &mut d);
            let mid: Vec<f64> = s.iter().zip(&d).map(|(a, b)| a + 0.5 * h * b).collect();
            cpg.derivative(0.0, &mid, &mut d);
            for (a, b) in s.iter_mut().zip(&d) {
                *a += h * b;
            }
        }
        for i in 0..n - 1 {
            let diff = (s[5 * i] - s[5 * (i + 1)] - lag).rem_euclid(std::f64::consts::TAU);
            let err = diff.min(std::f64::consts::TAU - diff);
            assert!(err < 1e-6, "trial {trial}: joint {i} lag error {err}");
        }
    }
}

fn run_with(
    file: &RobotFile,
    g: GaitSpec,
    thrust: bool,
    current: Option<f64>,
    opt: &SimOptions,
) -> (Summary, caudal_core::Trajectory) {
    let m = build(
        file,
        &BuildOptions {
            gait: g,
            thrust_test: thrust,
            current_m_s: current,
            joint_model: None,
        },
    )
    .expect("builds");
    let inp = MetricInputs {
        mass: m.mass,
        gravity: m.gravity,
        body_length: m.body_length,
        clamped: thrust,
    };
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, opt).expect("runs");
    (summarize(&tr, &inp).expect("summary"), tr)
}

/// Mean velocity over the summary window (vector), m/s.
fn window_velocity(s: &Summary, tr: &caudal_core::Trajectory) -> [f64; 2] {
    let k0 =
        tr.t.iter()
            .position(|&t| (t - s.window.0).abs() < 1e-9)
            .expect("window start");
    let k1 =
        tr.t.iter()
            .position(|&t| (t - s.window.1).abs() < 1e-9)
            .expect("window end");
    let d = s.window.1 - s.window.0;
    [(tr.x[k1] - tr.x[k0]) / d, (tr.y[k1] - tr.y[k0]) / d]
}

#[test]
fn uniform_current_is_galilean() {
    // Drag and added mass see only velocities relative to the water, so in steady swimming
    // the velocity through the water does not depend on the current.
    let f = robot(3);
    let g = gait(30.0, 2.0, 30.0, 0.0);
    let opt = opts(20.0, 1e-4);
    let (s0, t0) = run_with(&f, g.clone(), false, Some(0.0), &opt);
    let v0 = window_velocity(&s0, &t0);
    for c in [-0.1, 0.15] {
        let (s1, t1) = run_with(&f, g.clone(), false, Some(c), &opt);
        let v1 = window_velocity(&s1, &t1);
        let through_water = ((v1[0] - c).powi(2) + v1[1].powi(2)).sqrt();
        let u0 = (v0[0].powi(2) + v0[1].powi(2)).sqrt();
        assert!(
            (through_water - u0).abs() < 2e-3 * u0,
            "current {c}: {through_water} through the water vs {u0} in still water"
        );
    }
}

#[test]
fn rig_force_averages_to_zero_in_vacuum_and_thrust_is_positive_in_water() {
    // In vacuum the clamp only balances the tail's periodic momentum: no mean force.
    let mut vac = robot(3);
    vac.fluid.density_kg_m3 = 0.0;
    let opt = opts(6.0, 1e-6);
    let (sv, _) = run_with(&vac, gait(30.0, 2.0, 30.0, 0.0), true, None, &opt);
    let (sw, _) = run_with(&robot(3), gait(30.0, 2.0, 30.0, 0.0), true, None, &opt);
    let tv = sv.thrust.expect("thrust in rig mode");
    let tw = sw.thrust.expect("thrust in rig mode");
    assert!(tw > 0.5, "water thrust {tw} N");
    assert!(tv.abs() < 1e-4 * tw, "vacuum mean rig force {tv} N");
    // Zero amplitude: no thrust at all.
    let (s0, _) = run_with(&robot(3), gait(0.0, 2.0, 30.0, 0.0), true, None, &opt);
    assert!(s0.thrust.expect("thrust").abs() < 1e-12);
}

#[test]
fn servo_model_tracks_slow_commands_and_respects_its_speed_limit() {
    use caudal_robots::spec::JointModel;
    let f = robot(3);
    let run_servo = |a: f64, hz: f64| {
        let m = build(
            &f,
            &BuildOptions {
                gait: gait(a, hz, 30.0, 0.0),
                thrust_test: false,
                current_m_s: None,
                joint_model: Some(JointModel::Servo),
            },
        )
        .expect("builds");
        let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
        sim.run(&m.q0, &m.v0, &opts(6.0, 1e-4)).expect("runs")
    };
    let w0 = 65.0 * std::f64::consts::TAU / 60.0;
    // Fast: 40° at 2 Hz asks for 503°/s; the servo joints never exceed 390°/s (no-load speed).
    let tr = run_servo(40.0, 2.0);
    let dt = tr.t[1] - tr.t[0];
    for b in 2..=4 {
        let th = &tr.joint_angle[b];
        let peak = th
            .windows(2)
            .map(|w| ((w[1] - w[0]) / dt).abs())
            .fold(0.0, f64::max);
        assert!(
            peak <= w0 * 1.02,
            "joint {b}: {peak} rad/s above no-load {w0}"
        );
        assert!(
            peak > 0.8 * w0,
            "joint {b} should run near its limit, got {peak}"
        );
    }
    // Slow: 10° at 1 Hz is tracked to a few per cent of the amplitude once started.
    let tr = run_servo(10.0, 1.0);
    let amp = tr.joint_angle[3][tr.t.len() / 2..]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        (amp - 10f64.to_radians()).abs() < 0.05 * 10f64.to_radians(),
        "amplitude {amp}"
    );
}
