//! Every robot kind can carry Lighthill's reactive force at its fin's trailing edge
//! (`fin.trailing_edge_coefficient`): off by default, on its last fin body with the added mass
//! per length of its edge span, refused out of range with the field named.

use caudal_robots::{load_robot, robot_from_table, BuildOptions, Robot};
use std::f64::consts::PI;
use std::path::Path;

fn robot_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name)
}

fn table(name: &str) -> toml::Table {
    let text = std::fs::read_to_string(robot_path(name)).expect("reads");
    toml::from_str(&text).expect("parses")
}

fn with_coefficient(name: &str, c: f64) -> Result<Robot, caudal_robots::RobotError> {
    let mut t = table(name);
    let fin = t
        .get_mut("fin")
        .and_then(|f| f.as_table_mut())
        .expect("[fin]");
    fin.insert("trailing_edge_coefficient".into(), toml::Value::Float(c));
    let r = robot_from_table(t, &robot_path(name))?;
    r.validate()?;
    Ok(r)
}

/// The model's trailing edges and its number of bodies.
fn edges(r: &Robot) -> (Vec<caudal_core::TrailingEdge>, usize) {
    let m = r
        .build(&BuildOptions {
            gait: r.gait().clone(),
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("builds");
    let model = m.dynamics.model();
    (model.trailing_edges.clone(), model.bodies.len())
}

#[test]
fn off_by_default_and_on_the_last_fin_body_when_asked() {
    for (name, span_key) in [
        ("tadpole-n3.toml", "trailing_edge_m"),
        ("stiffness-fish.toml", "span_m"),
        ("bistable-fish.toml", "tip_span_m"),
    ] {
        let plain = load_robot(&robot_path(name)).expect("loads");
        assert!(edges(&plain).0.is_empty(), "{name}: on by default");
        let r = with_coefficient(name, 1.0).expect("valid");
        let (e, bodies) = edges(&r);
        assert_eq!(e.len(), 1, "{name}");
        assert_eq!(e[0].body, bodies - 1, "{name}");
        let s = table(name)["fin"][span_key].as_float().expect("span");
        let expected = 0.25 * PI * 1000.0 * s * s;
        assert!(
            (e[0].added_mass_per_length - expected).abs() < 1e-9 * expected,
            "{name}: {} vs {expected}",
            e[0].added_mass_per_length
        );
    }
}

#[test]
fn out_of_range_coefficients_name_the_field() {
    for name in [
        "tadpole-n3.toml",
        "stiffness-fish.toml",
        "bistable-fish.toml",
    ] {
        let err = with_coefficient(name, -0.5).expect_err("negative refused");
        let msg = err.to_string();
        assert!(
            msg.contains("fin.trailing_edge_coefficient"),
            "{name}: {msg}"
        );
    }
}
