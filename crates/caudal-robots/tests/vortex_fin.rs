//! The tadpole's and the bistable fish's fins can take their loads from the unsteady vortex
//! model (`fin.fluid = "vortex"`, `[fin.vortex]`): off by default, on the fin's bodies with
//! the plate's added mass and no lateral drag when asked, refused with the field named when a
//! setting is out of range or the trailing-edge term would count the wake twice.

use caudal_robots::{load_robot, robot_from_table, BuildOptions, Robot, RobotError};
use std::path::Path;

fn robot_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name)
}

/// The robot file `name` with `keys` set in its `[fin]` table (TOML snippets).
fn with_fin(name: &str, keys: &str) -> Result<Robot, RobotError> {
    let text = std::fs::read_to_string(robot_path(name)).expect("reads");
    let mut t: toml::Table = toml::from_str(&text).expect("parses");
    let extra: toml::Table = toml::from_str(keys).expect("snippet parses");
    let fin = t
        .get_mut("fin")
        .and_then(|f| f.as_table_mut())
        .expect("[fin]");
    for (k, v) in extra {
        fin.insert(k, v);
    }
    let r = robot_from_table(t, &robot_path(name))?;
    r.validate()?;
    Ok(r)
}

fn build(r: &Robot) -> caudal_robots::RobotModel {
    r.build(&BuildOptions {
        gait: r.gait().clone(),
        thrust_test: false,
        current_m_s: None,
        joint_model: None,
    })
    .expect("builds")
}

#[test]
fn off_by_default_and_on_the_fin_bodies_when_asked() {
    for name in ["tadpole-n3.toml", "bistable-fish.toml"] {
        let plain = build(&load_robot(&robot_path(name)).expect("loads"));
        assert!(plain.dynamics.model().vortex_fins.is_empty(), "{name}");
        let m = build(&with_fin(name, "fluid = \"vortex\"").expect("valid"));
        let model = m.dynamics.model();
        assert_eq!(model.vortex_fins.len(), 1, "{name}");
        let fin = &model.vortex_fins[0];
        let nb = model.bodies.len();
        assert_eq!(
            *fin.bodies.last().expect("bodies"),
            nb - 1,
            "{name}: ends at the tip"
        );
        assert_eq!(
            fin.bodies[0], m.fin_first_body,
            "{name}: starts at the fin's root"
        );
        assert_eq!(fin.config.panels, 2 * fin.bodies.len(), "{name}");
        for &b in &fin.bodies {
            let fl = &model.bodies[b].fluid;
            assert_eq!(fl.drag_y, 0.0, "{name}: no lateral Morison drag");
            assert!(fl.added_y > 0.0, "{name}: implicit added mass");
        }
        // Added mass: the plate's ρπc²/4 per span, between its value at the fin's smallest
        // and largest span, times the finite-span factor AR/(AR+2).
        let total: f64 = fin
            .bodies
            .iter()
            .map(|&b| model.bodies[b].fluid.added_y)
            .sum();
        let (c, spans) = if name == "tadpole-n3.toml" {
            let f = &r_file(name)["fin"];
            (
                f["length_m"].as_float().expect("L"),
                [
                    f["leading_edge_m"].as_float().expect("L1"),
                    f["trailing_edge_m"].as_float().expect("L2"),
                ],
            )
        } else {
            let f = &r_file(name)["fin"];
            (
                f["length_m"].as_float().expect("L"),
                [
                    f["root_span_m"].as_float().expect("root"),
                    f["tip_span_m"].as_float().expect("tip"),
                ],
            )
        };
        let (lo, hi) = (spans[0].min(spans[1]), spans[0].max(spans[1]));
        let ar = hi * hi / (0.5 * (lo + hi) * c);
        let plate = 1000.0 * std::f64::consts::PI * c * c / 4.0 * ar / (ar + 2.0);
        assert!(
            plate * lo <= total && total <= plate * hi,
            "{name}: {total} kg outside [{}, {}]",
            plate * lo,
            plate * hi
        );
    }
}

fn r_file(name: &str) -> toml::Table {
    toml::from_str(&std::fs::read_to_string(robot_path(name)).expect("reads")).expect("parses")
}

#[test]
fn bad_vortex_settings_name_their_field() {
    for (keys, field) in [
        (
            "fluid = \"vortex\"\ntrailing_edge_coefficient = 1.0",
            "fin.trailing_edge_coefficient",
        ),
        (
            "fluid = \"vortex\"\nvortex = { steps_per_cycle = 5 }",
            "fin.vortex.steps_per_cycle",
        ),
        (
            "vortex = { panels_per_segment = 0 }",
            "fin.vortex.panels_per_segment",
        ),
        ("vortex = { load_factor = 2.0 }", "fin.vortex.load_factor"),
    ] {
        let Err(e) = with_fin("bistable-fish.toml", keys) else {
            panic!("{keys}: accepted")
        };
        assert!(e.to_string().contains(field), "{keys}: {e}");
    }
    let Err(e) = with_fin("tadpole-n3.toml", "vortex = { panel = 2 }") else {
        panic!("unknown key accepted")
    };
    assert!(e.to_string().contains("panel"), "{e}");
}

#[test]
fn the_bistable_fish_swims_with_a_vortex_fin() {
    let r = with_fin("bistable-fish.toml", "fluid = \"vortex\"").expect("valid");
    let m = build(&r);
    let mut sim = caudal_core::Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let opt = caudal_core::SimOptions {
        duration: 1.0,
        ..m.sim
    };
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
    let x = tr.x.last().copied().expect("samples");
    assert!(x.is_finite() && x > 0.0, "swims forward: x = {x} m");
}
