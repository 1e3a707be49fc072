//! Regression (issue 13, item 5): accuracy is checked, not assumed. A very soft fin (E = 1 kPa,
//! 64 segments, no damping) at `rtol = 0.1` reported 0.899 m/s and 8.9 W, steady, without a
//! word, where at rtol 1e-6 it swims 0.0094 m/s. Every summary now carries the residual of
//! its power balance over the window, and warns above `ENERGY_RESIDUAL_LIMIT`.

use caudal_core::metrics::ENERGY_RESIDUAL_LIMIT;
use caudal_robots::robot_from_table;
use caudal_study::{run_robot, Case};
use std::path::Path;

fn robots() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

#[test]
fn the_soft_fin_at_a_loose_tolerance_is_flagged() {
    let path = robots().join("tadpole-n3.toml");
    let mut t: toml::Table =
        toml::from_str(&std::fs::read_to_string(&path).expect("robot")).expect("toml");
    let fin = t
        .get_mut("fin")
        .and_then(|f| f.as_table_mut())
        .expect("[fin]");
    fin.insert("youngs_modulus_pa".into(), toml::Value::Float(1e3));
    fin.insert("segments".into(), toml::Value::Integer(64));
    fin.insert("damping_s".into(), toml::Value::Float(0.0));
    let robot = robot_from_table(t, &path).expect("soft fin");
    let mut case = Case::with_gait(robot.gait().clone());
    case.duration_s = Some(6.0);
    case.rtol = Some(0.1);
    let loose = run_robot(&robot, &case).expect("loose run");
    let r = loose.summary.energy_residual.expect("a residual");
    assert!(r > ENERGY_RESIDUAL_LIMIT, "residual {r} at rtol 0.1");
    assert!(
        loose.warnings.iter().any(|w| w.contains("energy_residual")),
        "{:?}",
        loose.warnings
    );
}

#[test]
fn the_bundled_robots_balance_their_power() {
    for (file, rig) in [
        ("tadpole-n3.toml", false),
        ("tadpole-n3.toml", true),
        ("stiffness-fish.toml", false),
        ("bistable-fish.toml", false),
        ("rigid-tail-fish.toml", false),
    ] {
        let robot = caudal_robots::load_robot(&robots().join(file)).expect("robot");
        let mut case = Case::with_gait(robot.gait().clone());
        case.thrust_test = rig;
        let period = 1.0 / robot.gait().frequency_hz;
        case.duration_s = Some(8.0 * period);
        let out = run_robot(&robot, &case).expect("run");
        let r = out.summary.energy_residual.expect("a residual");
        assert!(
            r < ENERGY_RESIDUAL_LIMIT,
            "{file} (rig {rig}): residual {r}"
        );
        assert!(out.warnings.iter().all(|w| !w.contains("energy_residual")));
    }
}

/// Regression (issue 14): the gyroscopic added-mass force and the Munk moment used to count as
/// loads' work in the balance, which left a floor of 0.5–4.5 % that no tolerance removed. Their
/// work only trades energy with the water's share of the kinetic energy, so without it the
/// residual is an integration error and shrinks with rtol.
#[test]
fn the_power_balance_closes_as_the_tolerance_shrinks() {
    for file in [
        "tadpole-n3.toml",
        "stiffness-fish.toml",
        "bistable-fish.toml",
    ] {
        let robot = caudal_robots::load_robot(&robots().join(file)).expect("robot");
        let residual = |rtol: f64| {
            let mut case = Case::with_gait(robot.gait().clone());
            case.duration_s = Some(6.0 / robot.gait().frequency_hz);
            case.rtol = Some(rtol);
            case.atol = Some(rtol * 1e-2);
            let out = run_robot(&robot, &case).expect("run");
            out.summary.energy_residual.expect("a residual")
        };
        let (loose, tight) = (residual(1e-3), residual(1e-6));
        assert!(
            tight < 1e-3 && tight < 0.2 * loose,
            "{file}: residual {loose} at rtol 1e-3, {tight} at 1e-6"
        );
    }
}
