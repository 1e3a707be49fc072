//! Regression (issue 13, item 3): speed has a sign. Carried backwards by a 1 m/s current, the
//! tadpole used to report +0.735 m/s and a CoT; `speed_m_s` is now the speed along the
//! heading, negative here, and CoT and stride are null with a warning.

use caudal_core::MetricValue;
use caudal_study::{run_robot, Case};
use std::path::Path;

#[test]
fn a_robot_carried_backwards_has_a_negative_speed_and_no_cot() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let robot = caudal_robots::load_robot(&path).expect("robot");
    let mut case = Case::with_gait(robot.gait().clone());
    case.duration_s = Some(6.0);
    case.current_m_s = Some(-1.0);
    let out = run_robot(&robot, &case).expect("run");
    let s = &out.summary;
    assert!(s.speed < -0.1, "speed {} against a 1 m/s current", s.speed);
    // The time series agrees: the head goes backwards along its heading.
    let tr = &out.trajectory;
    let n = tr.t.len() - 1;
    let along =
        (tr.x[n] - tr.x[n / 2]) * tr.yaw[n].cos() + (tr.y[n] - tr.y[n / 2]) * tr.yaw[n].sin();
    assert!(along < 0.0);
    assert_eq!(s.cot, None);
    let e = s.entries();
    for key in [
        "cot",
        "cot_j_per_m_kg",
        "stride_length_m",
        "stride_length_bl",
    ] {
        let v = e.iter().find(|(k, _)| *k == key).map(|(_, v)| *v);
        assert_eq!(v, Some(MetricValue::Missing), "{key}");
    }
    assert!(
        out.warnings.iter().any(|w| w.contains("not positive")),
        "{:?}",
        out.warnings
    );
}

#[test]
fn a_robot_swimming_forward_keeps_its_speed_and_cot() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let robot = caudal_robots::load_robot(&path).expect("robot");
    let mut case = Case::with_gait(robot.gait().clone());
    case.duration_s = Some(6.0);
    let out = run_robot(&robot, &case).expect("run");
    assert!(out.summary.speed > 0.1);
    assert!(out.summary.cot.is_some_and(|c| c > 0.0));
    assert!(out.warnings.iter().all(|w| !w.contains("not positive")));
}
