//! The steppable robot of `caudal_study::stepper` (issue 16): stepping in control steps gives
//! the run of one go, turns mirror, and the stiffness fish's slider moves between strokes
//! with the swim carried on.

use caudal_core::Command;
use caudal_robots::load_robot;
use caudal_study::stepper::Stepper;
use caudal_study::{run_robot, Case};
use std::path::Path;

fn robot(name: &str) -> caudal_robots::Robot {
    load_robot(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../robots")
            .join(name),
    )
    .expect("bundled robot")
}

/// Stepped at a 20 Hz control rate without steering, the head ends where one run of the
/// same duration puts it (the steps only add landing points, within the tolerance).
#[test]
fn stepping_in_control_steps_ends_where_one_run_does() {
    let r = robot("tadpole-n3.toml");
    let mut case = Case::with_gait(r.gait().clone());
    case.duration_s = Some(6.0);
    let one = run_robot(&r, &case).expect("run");
    let x_end = *one.trajectory.x.last().expect("samples");
    let mut s = Stepper::new(&r, &case).expect("stepper");
    for _ in 0..120 {
        s.advance(0.05).expect("advance");
    }
    let st = s.state().expect("state");
    assert!((st.t_s - 6.0).abs() < 1e-12, "t = {}", st.t_s);
    let travel = x_end - one.trajectory.x[0];
    assert!(travel.abs() > 0.05, "the tadpole swims: {travel} m");
    assert!(
        (st.x_m - x_end).abs() < 2e-3 * travel.abs(),
        "stepped x = {} m, one run x = {x_end} m",
        st.x_m
    );
    assert_eq!(st.joint_angle_rad.len(), s.joints().len());
    assert_eq!(st.servo_current_a.len(), s.joints().len());
    assert!(st.work_j > 0.0 && st.electrical_energy_j > 0.0);
}

/// A bias of +B and one of −B, set between steps, turn the tadpole by opposite yaws (to
/// first order: the unbiased swim itself starts on one side, so the mirror is not exact).
#[test]
fn opposite_biases_set_between_steps_turn_opposite_ways() {
    let r = robot("tadpole-n3.toml");
    let case = Case::with_gait(r.gait().clone());
    let yaw = |b: f64| {
        let mut s = Stepper::new(&r, &case).expect("stepper");
        s.advance(2.0).expect("advance");
        s.steer(&Command::Bias(b.to_radians())).expect("bias");
        s.advance(4.0).expect("advance");
        s.state().expect("state").yaw_rad
    };
    let (p, m, z) = (yaw(15.0), yaw(-15.0), yaw(0.0));
    assert!(
        (p - z).abs() > 0.05,
        "a 15° bias turns the robot: {p} vs {z} rad"
    );
    assert!(
        ((p - z) + (m - z)).abs() < 0.02 * (p - z).abs(),
        "mirror: {p} and {m} about {z} rad"
    );
}

/// The stiffness fish's slider moves only at a stroke boundary; time, position and work run
/// on across the rebuild, and a reset returns to the file's free length.
#[test]
fn the_slider_moves_between_strokes_and_the_swim_carries_on() {
    let r = robot("stiffness-fish.toml");
    let case = Case::with_gait(r.gait().clone());
    let mut s = Stepper::new(&r, &case).expect("stepper");
    let (lo, hi) = s.free_length_range().expect("a slider");
    let start = s.state().expect("state").free_length_m.expect("ls");
    let period = s.period();
    s.advance(1.3 * period).expect("advance");
    let before = s.state().expect("state");
    let target = if (start - lo) > (hi - start) { lo } else { hi };
    s.set_free_length(target).expect("in range");
    s.advance(0.5 * period).expect("advance");
    let mid = s.state().expect("state");
    assert_eq!(mid.free_length_m, Some(start), "not before the stroke ends");
    s.advance(0.5 * period).expect("advance");
    let after = s.state().expect("state");
    assert_eq!(after.free_length_m, Some(target), "moved at t = 2 periods");
    assert!((after.t_s - 2.3 * period).abs() < 1e-9);
    assert!(after.work_j > before.work_j, "work runs on");
    let dx = (after.x_m - before.x_m).abs();
    assert!(dx < 0.05, "no jump in position across the rebuild: {dx} m");
    assert!(s.set_free_length(hi + 1.0).is_err());
    let e = s
        .set_free_length(f64::NAN)
        .expect_err("NaN refused")
        .to_string();
    assert!(e.contains("free_length_m"), "{e}");
    s.reset().expect("reset");
    assert_eq!(s.state().expect("state").free_length_m, Some(start));
    assert_eq!(s.time(), 0.0);
}

/// A robot without a slider refuses a free length, naming the field.
#[test]
fn a_free_length_needs_a_stiffness_fish() {
    let r = robot("tadpole-n3.toml");
    let mut s = Stepper::new(&r, &Case::with_gait(r.gait().clone())).expect("stepper");
    let e = s.set_free_length(0.01).expect_err("no slider").to_string();
    assert!(
        e.contains("free_length_m") && e.contains("stiffness-fish"),
        "{e}"
    );
}

/// The driven joint's angle is prescribed by the stroke alone: after a frequency change and a
/// slider move (a rebuild at the next stroke boundary), it is the angle of a fish whose slider
/// never moved.
#[test]
fn a_rebuild_after_a_frequency_change_continues_the_stroke() {
    let r = robot("stiffness-fish.toml");
    let case = Case::with_gait(r.gait().clone());
    let (mut a, mut b) = (
        Stepper::new(&r, &case).expect("stepper"),
        Stepper::new(&r, &case).expect("stepper"),
    );
    let (lo, hi) = a.free_length_range().expect("a slider");
    for s in [&mut a, &mut b] {
        s.advance(0.3).expect("advance");
        s.steer(&Command::Frequency(2.7)).expect("frequency");
        s.advance(0.1).expect("advance");
    }
    a.set_free_length(0.5 * (lo + hi)).expect("in range");
    for k in 0..20 {
        a.advance(0.05).expect("advance");
        b.advance(0.05).expect("advance");
        let (sa, sb) = (a.state().expect("a"), b.state().expect("b"));
        assert!((sa.t_s - sb.t_s).abs() < 1e-12);
        assert!(
            (sa.joint_angle_rad[0] - sb.joint_angle_rad[0]).abs() < 1e-9,
            "step {k}: θ₁ {} vs {}",
            sa.joint_angle_rad[0],
            sb.joint_angle_rad[0]
        );
    }
    assert_eq!(a.state().expect("a").free_length_m, Some(0.5 * (lo + hi)));
}
