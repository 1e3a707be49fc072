//! The spine of the bistable fish driven hard on a short-radius monostable arc (γ = 6 cm,
//! a = 60°, 3.5 Hz) has two periodic states, and the start-up selects one: a 1 s ramp ends in
//! the S-shaped second mode (the spine's root swings widely, the fin tip hardly), a 3 s ramp in
//! the first mode that swims. Found as the "collapse" of the γ = 6 cm study at 3.5–4 Hz; the
//! study now ramps over 3 s (studies/bistable-fish-monostable.toml).

use caudal_robots::{load_robot, BistableFile, GaitKind};
use caudal_study::{run_robot, Case};
use std::path::Path;

/// Swing (max − min over the last second) of the fin tip's lateral offset and of the second
/// spine joint's angle, and the mean forward speed over that second.
fn last_second(ramp_s: f64) -> (f64, f64, f64) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/bistable-fish-wide.toml");
    let robot = load_robot(&p).expect("bundled robot");
    let Some(_) = robot.get::<BistableFile>() else {
        panic!("not a bistable fish")
    };
    let mut g = robot.gait().clone();
    g.kind = GaitKind::Monostable;
    g.amplitude_deg = 60.0;
    g.frequency_hz = 3.5;
    g.gamma_m = 0.06;
    g.ramp_s = ramp_s;
    let mut case = Case::with_gait(g);
    case.duration_s = Some(ramp_s + 2.0);
    let out = run_robot(&robot, &case).expect("runs");
    let t = &out.trajectory;
    let spine2 = out
        .body_names
        .iter()
        .position(|n| n == "spine2")
        .expect("a body named spine2");
    let t_end = t.t[t.t.len() - 1];
    let idx: Vec<usize> = (0..t.t.len()).filter(|&k| t.t[k] >= t_end - 1.0).collect();
    let swing = |y: &[f64]| {
        let v = idx.iter().map(|&k| y[k]);
        v.clone().fold(f64::MIN, f64::max) - v.fold(f64::MAX, f64::min)
    };
    let u = idx.iter().map(|&k| t.u[k]).sum::<f64>() / idx.len() as f64;
    (swing(&t.tip_lateral), swing(&t.joint_angle[spine2]), u)
}

#[test]
fn short_start_up_locks_the_spine_in_its_second_mode_a_slow_one_swims() {
    let (tip_fast, root_fast, u_fast) = last_second(1.0);
    let (tip_slow, root_slow, u_slow) = last_second(3.0);
    assert!(
        root_fast > 3.0 * root_slow,
        "S-mode: spine root swings {root_fast} vs {root_slow} rad"
    );
    assert!(
        tip_fast < 0.5 * tip_slow,
        "fin tip swings {tip_fast} vs {tip_slow} m"
    );
    assert!(u_slow > 3.0 * u_fast, "speed {u_slow} vs {u_fast} m/s");
}
