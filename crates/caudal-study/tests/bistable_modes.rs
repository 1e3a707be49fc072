//! The spine of the bistable fish driven hard on a short-radius monostable arc (γ = 6 cm,
//! a = 60°, 3.5 Hz). With the penalty pin it had two periodic states and the start-up selected
//! one (a 1 s ramp ended in the S-shaped second mode, a 3 s ramp swam: the "collapse" of the
//! γ = 6 cm study at 3.5–4 Hz, which then ramped over 3 s). Since issue 14 the pin is a
//! compliant constraint and both start-ups end in the S-mode, which hardly swims.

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
fn the_start_up_no_longer_selects_the_state() {
    // With the penalty pin (before issue 14) a 1 s ramp locked the spine in its S-shaped second
    // mode and a 3 s ramp swam; with the pin as a compliant constraint both start-ups end in
    // the same state, the S-mode that hardly swims (about −0.05 m/s): the 3-s escape came from
    // the penalty spring's own dynamics.
    let (tip_fast, root_fast, u_fast) = last_second(1.0);
    let (tip_slow, root_slow, u_slow) = last_second(3.0);
    let close = |a: f64, b: f64| (a - b).abs() < 0.05 * a.abs().max(b.abs());
    assert!(
        close(root_fast, root_slow),
        "spine root swings {root_fast} vs {root_slow} rad"
    );
    assert!(
        close(tip_fast, tip_slow),
        "fin tip swings {tip_fast} vs {tip_slow} m"
    );
    assert!(
        (u_fast - u_slow).abs() < 0.02 && u_slow.abs() < 0.1,
        "speed {u_fast} vs {u_slow} m/s"
    );
}
