//! The steppable engine (issue 12): stepping, chaining, observing, checkpoints, steering and
//! early stops give what one run gives, and steering obeys the laws it should (mirror
//! symmetry of the turn, Galilean shift of a current).

use caudal_core::{
    Command, Flow, Gait, Observation, Recorder, SimOptions, Simulator, SteerError, StepOutcome,
    Stop, Trajectory,
};
use caudal_robots::{load_robot, BuildOptions, GaitKind, GaitSpec, Robot, RobotModel};

use std::path::Path;

fn robot(name: &str) -> Robot {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}"));
    load_robot(&p).expect("bundled robot file")
}

fn model(r: &Robot, gait: GaitSpec) -> RobotModel {
    r.build(&BuildOptions {
        gait,
        thrust_test: false,
        current_m_s: None,
        joint_model: None,
    })
    .expect("builds")
}

/// Where a run starts: coordinates, velocities and the file's settings.
struct Start {
    q0: Vec<f64>,
    v0: Vec<f64>,
    sim: SimOptions,
}

fn n3() -> (Simulator<Box<dyn Gait>>, Start) {
    let r = robot("tadpole-n3.toml");
    let m = model(&r, r.gait().clone());
    let start = Start {
        q0: m.q0,
        v0: m.v0,
        sim: m.sim,
    };
    let sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    (sim, start)
}

fn recorder(sim: &Simulator<Box<dyn Gait>>, opt: &SimOptions, n: usize) -> Recorder {
    let period = sim.gait().period();
    Recorder::new(
        period,
        opt.samples_per_cycle,
        sim.dynamics().model().bodies.len(),
        n,
        opt.duration - opt.shape_cycles * period - 1e-9,
    )
}

fn same(a: &Trajectory, b: &Trajectory) {
    assert_eq!(a.t.len(), b.t.len());
    for (sa, sb, name) in [
        (&a.x, &b.x, "x"),
        (&a.y, &b.y, "y"),
        (&a.yaw, &b.yaw, "yaw"),
        (&a.power, &b.power, "power"),
        (&a.tip_lateral, &b.tip_lateral, "tip"),
    ] {
        for (k, (p, q)) in sa.iter().zip(sb).enumerate() {
            assert_eq!(p.to_bits(), q.to_bits(), "{name}[{k}]: {p} vs {q}");
        }
    }
    assert_eq!(a.quad, b.quad);
    assert_eq!(a.joint_angle, b.joint_angle);
}

#[test]
fn chained_advances_equal_one_run_bit_for_bit() {
    let (mut sim, m) = n3();
    let mut opt = m.sim.clone();
    opt.duration = 3.0;
    let one = sim.run(&m.q0, &m.v0, &opt).expect("run");
    sim.reset(&m.q0, &m.v0, &opt).expect("reset");
    let mut rec = recorder(&sim, &opt, one.t.len());
    // 1.0 and 2.0 s are sample times; 1.2345 s is not, yet stopping there and going on
    // changes the step sequence only between 1.2 and 1.25 s.
    for t in [1.0, 2.0, 3.0] {
        assert_eq!(
            sim.advance_with(t, &mut rec).expect("advance"),
            Stop::Reached(t)
        );
        assert_eq!(sim.time(), t);
    }
    let chained = rec.finish(sim.stats());
    same(&one, &chained);
    assert_eq!(one.stats, chained.stats);
}

#[test]
fn reading_the_state_between_steps_changes_nothing() {
    let (mut sim, m) = n3();
    let mut opt = m.sim.clone();
    opt.duration = 2.0;
    let one = sim.run(&m.q0, &m.v0, &opt).expect("run");
    sim.reset(&m.q0, &m.v0, &opt).expect("reset");
    let mut rec = recorder(&sim, &opt, one.t.len());
    let t_end = *one.t.last().unwrap();
    // Drive it by hand with `step`, reading the state after every call.
    sim.set_stop_time(Some(t_end));
    let mut last_x;
    loop {
        let out = sim.step_with(&mut rec).expect("step");
        let o = sim.observation().expect("observe");
        last_x = o.head_pose()[0];
        assert!(o.work() >= 0.0);
        match out {
            StepOutcome::Stepped(t) | StepOutcome::Sampled(t) => assert_eq!(t, o.time()),
            StepOutcome::Reached(_) => break,
            StepOutcome::Stopped(_) => unreachable!("no observer stops"),
        }
    }
    let stepped = rec.finish(sim.stats());
    same(&one, &stepped);
    assert_eq!(last_x.to_bits(), one.x.last().unwrap().to_bits());
}

#[test]
fn a_checkpoint_restored_continues_bit_for_bit() {
    let (mut sim, m) = n3();
    sim.reset(&m.q0, &m.v0, &m.sim).expect("reset");
    sim.advance_to(1.0).expect("advance");
    let cp = sim.checkpoint();
    sim.advance_to(2.0).expect("advance");
    let first = sim.final_state().0.to_vec();
    sim.restore(&cp).expect("restore");
    assert_eq!(sim.time(), 1.0);
    sim.advance_to(2.0).expect("advance again");
    assert_eq!(sim.final_state().0, &first[..]);
}

/// Mean yaw rate over the last `cycles` cycles before `t`, from the samples' yaw.
fn yaw_rate(samples: &[(f64, f64)], t: f64, span: f64) -> f64 {
    let at = |t: f64| {
        samples
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .unwrap()
            .1
    };
    (at(t) - at(t - span)) / span
}

#[test]
fn steering_the_bias_turns_the_robot_and_the_mirror_bias_turns_it_back() {
    let mut rates = Vec::new();
    for b in [10.0f64, -10.0] {
        let (mut sim, m) = n3();
        sim.reset(&m.q0, &m.v0, &m.sim).expect("reset");
        let period = sim.gait().period();
        let mut yaw = Vec::new();
        let mut log = |o: &Observation<'_>| {
            yaw.push((o.time(), o.head_pose()[2]));
            Flow::Continue
        };
        sim.advance_with(8.0, &mut log).expect("straight");
        sim.steer(&Command::Bias(b.to_radians())).expect("steer");
        sim.advance_with(20.0, &mut log).expect("turning");
        let before = yaw_rate(&yaw, 8.0, 4.0 * period);
        let after = yaw_rate(&yaw, 20.0, 4.0 * period);
        assert!(
            after.abs() > 20.0 * before.abs(),
            "before {before}, after {after}"
        );
        rates.push(after);
    }
    // Mirror symmetry: the CPG starts on the same phase pattern for both, so the two turns
    // mirror each other up to the straight run's own slight asymmetry.
    assert!(rates[0] * rates[1] < 0.0);
    assert!(
        (rates[0] + rates[1]).abs() < 0.05 * rates[0].abs(),
        "{} vs {}",
        rates[0],
        rates[1]
    );
}

#[test]
fn a_refused_command_changes_nothing() {
    let (mut sim, m) = n3();
    let mut opt = m.sim.clone();
    opt.duration = 2.0;
    let one = sim.run(&m.q0, &m.v0, &opt).expect("run");
    sim.reset(&m.q0, &m.v0, &opt).expect("reset");
    let mut rec = recorder(&sim, &opt, one.t.len());
    sim.advance_with(1.0, &mut rec).expect("advance");
    // The bias joint allows ±120°; N3's undulating joints ±80° with 30° of bias and more.
    let e = sim.steer(&Command::Bias(130f64.to_radians())).unwrap_err();
    assert!(matches!(e, SteerError::OutOfRange { .. }), "{e}");
    assert!(sim.steer(&Command::Amplitude(85f64.to_radians())).is_err());
    assert!(
        sim.steer(&Command::Frequency(50.0)).is_err(),
        "beyond the servos"
    );
    assert!(sim.steer(&Command::JointTargets(vec![0.0; 4])).is_err());
    sim.advance_with(2.0, &mut rec).expect("advance");
    same(&one, &rec.finish(sim.stats()));
}

#[test]
fn an_observer_stops_the_run_at_the_first_sample_past_a_line() {
    let (mut sim, m) = n3();
    sim.reset(&m.q0, &m.v0, &m.sim).expect("reset");
    let mut xs = Vec::new();
    let mut log = |o: &Observation<'_>| {
        xs.push(o.head_pose()[0]);
        Flow::Continue
    };
    let stop = sim
        .advance_until(30.0, |o| {
            log(o);
            o.head_pose()[0] > 0.5
        })
        .expect("advance");
    let Stop::Observer(t) = stop else {
        panic!("did not stop: {stop:?}")
    };
    assert!(t < 30.0);
    let n = xs.len();
    assert!(xs[n - 1] > 0.5 && xs[n - 2] <= 0.5);
    assert_eq!(sim.time(), t);
}

#[test]
fn a_current_set_between_steps_shifts_the_ground_speed_by_itself() {
    // Fluid loads see only the velocity relative to the water (eqs. 3.9-3.17): in steady
    // swimming a uniform current of c m/s adds c to the ground speed.
    let (mut sim, m) = n3();
    sim.reset(&m.q0, &m.v0, &m.sim).expect("reset");
    let period = sim.gait().period();
    let mut xs = Vec::new();
    let mut log = |o: &Observation<'_>| {
        xs.push((o.time(), o.head_pose()[0]));
        Flow::Continue
    };
    sim.advance_with(16.0, &mut log).expect("still water");
    sim.set_current([-0.1, 0.0]);
    sim.advance_with(40.0, &mut log)
        .expect("against the current");
    let before = yaw_rate(&xs, 16.0, 8.0 * period);
    let after = yaw_rate(&xs, 40.0, 8.0 * period);
    assert!(
        ((after - before) + 0.1).abs() < 0.005,
        "ground speed {before} -> {after}"
    );
}

#[test]
fn a_direct_gait_follows_the_joint_targets_it_is_given() {
    let r = robot("tadpole-n3.toml");
    let mut g = r.gait().clone();
    g.kind = GaitKind::Direct;
    let m = model(&r, g);
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    sim.reset(&m.q0, &m.v0, &m.sim).expect("reset");
    sim.advance_to(0.5).expect("advance");
    let n = sim.gait().channels();
    let targets: Vec<f64> = (0..n)
        .map(|i| (5.0 + 5.0 * i as f64).to_radians())
        .collect();
    sim.steer(&Command::JointTargets(targets.clone()))
        .expect("steer");
    sim.advance_to(3.0).expect("advance");
    let o = sim.observation().expect("observe");
    for (i, t) in targets.iter().enumerate() {
        // Critically damped at λ/2 = 5 /s: after 2.5 s within e⁻¹²·⁵ (1 + 12.5) of the step.
        let err = (o.joint_angle(i + 1) - t).abs();
        assert!(err < 1e-4 * t.abs(), "joint {}: {err}", i + 1);
    }
    assert!(
        sim.steer(&Command::Bias(0.1)).is_err(),
        "a direct gait takes targets only"
    );
}

/// Largest differences between two runs' samples on the same grid, relative to each series'
/// range: of the state (head x, yaw, fin tip) and of the power (from the torques the model
/// gives at the sampled state).
fn sample_gap(a: &Trajectory, b: &Trajectory) -> (f64, f64) {
    assert_eq!(a.t, b.t, "the same sample grid");
    let gap = |sa: &[f64], sb: &[f64]| {
        let lo = sa.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = sa.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        sa.iter()
            .zip(sb)
            .map(|(p, q)| (p - q).abs() / (hi - lo))
            .fold(0.0, f64::max)
    };
    let state = gap(&a.x, &b.x)
        .max(gap(&a.yaw, &b.yaw))
        .max(gap(&a.tip_lateral, &b.tip_lateral));
    (state, gap(&a.power, &b.power))
}

fn sampled(sampling: caudal_core::Sampling, rtol: f64, per_cycle: usize) -> Trajectory {
    let (mut sim, m) = n3();
    let mut opt = m.sim.clone();
    opt.duration = 2.0;
    opt.rtol = rtol;
    opt.atol = rtol * 1e-2;
    opt.samples_per_cycle = per_cycle;
    opt.sampling = sampling;
    sim.run(&m.q0, &m.v0, &opt).expect("run")
}

#[test]
fn interpolated_samples_converge_to_the_stepped_ones_as_the_tolerance_shrinks() {
    use caudal_core::Sampling;
    let gap = |rtol: f64| {
        sample_gap(
            &sampled(Sampling::Step, rtol, 200),
            &sampled(Sampling::Interpolate, rtol, 200),
        )
    };
    let ((state, power), (state_fine, power_fine)) = (gap(1e-4), gap(1e-7));
    assert!(
        state < 1e-3,
        "interpolated states {state:e} of the range off"
    );
    // The servo torques amplify the state's interpolation error by the position loop's gain:
    // the power is the series that converges last.
    assert!(
        state_fine < 0.1 * state && power_fine < 0.1 * power && power_fine < 1e-4,
        "the gaps do not shrink with the tolerance: state {state:e} → {state_fine:e}, power \
         {power:e} → {power_fine:e}"
    );
}

#[test]
fn interpolated_sampling_saves_the_steps_that_landed_on_samples() {
    use caudal_core::Sampling;
    // 2000 samples per cycle: a step at most 0.5 ms when steps must land on them.
    let stepped = sampled(Sampling::Step, 1e-4, 2000);
    let interpolated = sampled(Sampling::Interpolate, 1e-4, 2000);
    assert!(
        3 * interpolated.stats.steps < 2 * stepped.stats.steps,
        "{:?} against {:?}",
        interpolated.stats,
        stepped.stats
    );
}

#[test]
fn an_interpolating_checkpoint_restored_continues_bit_for_bit() {
    let (mut sim, m) = n3();
    let mut opt = m.sim.clone();
    opt.samples_per_cycle = 400;
    opt.sampling = caudal_core::Sampling::Interpolate;
    sim.reset(&m.q0, &m.v0, &opt).expect("reset");
    sim.set_stop_time(Some(2.0));
    // Stop at a sample taken inside a step (others are still due inside it).
    let mut tries = 0;
    loop {
        match sim.step().expect("step") {
            StepOutcome::Sampled(t) if t > 1.0 && t < sim.time() => break,
            _ => tries += 1,
        }
        assert!(tries < 100_000, "no sample inside a step");
    }
    let cp = sim.checkpoint();
    let mut first = Vec::new();
    sim.advance_with(2.0, &mut |o: &Observation<'_>| {
        first.push((o.time(), o.head_pose()[0].to_bits(), o.power().to_bits()));
        Flow::Continue
    })
    .expect("advance");
    sim.restore(&cp).expect("restore");
    let mut again = Vec::new();
    sim.advance_with(2.0, &mut |o: &Observation<'_>| {
        again.push((o.time(), o.head_pose()[0].to_bits(), o.power().to_bits()));
        Flow::Continue
    })
    .expect("advance again");
    assert!(first.len() > 100);
    assert_eq!(first, again);
}
