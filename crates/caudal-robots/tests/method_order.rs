//! Order of convergence of each integration method on a robot (issue 12): at fixed steps h,
//! h/2, h/4 the differences of the final state fall by 2^p, p the method's order.

use caudal_core::{MethodKind, Simulator};
use caudal_robots::BuildOptions;
use std::path::Path;

/// Final `[q, q̇]` of a robot file run for `duration` s at the fixed step `h` (robot file
/// edited by `edit`).
fn final_state(
    file: &str,
    edit: &dyn Fn(&mut toml::Table),
    method: MethodKind,
    h: f64,
    duration: f64,
) -> Vec<f64> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{file}"));
    let mut t: toml::Table =
        toml::from_str(&std::fs::read_to_string(&p).expect("file")).expect("toml");
    edit(&mut t);
    let r = caudal_robots::robot_from_table(t, &p).expect("robot");
    let m = r
        .build(&BuildOptions {
            gait: r.gait().clone(),
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("build");
    let mut opt = m.sim.clone();
    opt.duration = duration;
    opt.method = method;
    opt.fixed_step = Some(h);
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    sim.run(&m.q0, &m.v0, &opt).expect("run");
    let (q, v) = sim.final_state();
    q.iter().chain(v).copied().collect()
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Observed order from the runs at h, h/2, h/4 (Richardson).
fn observed_order(
    file: &str,
    edit: &dyn Fn(&mut toml::Table),
    method: MethodKind,
    h: f64,
    duration: f64,
) -> f64 {
    let y: Vec<Vec<f64>> = (0..3)
        .map(|k| final_state(file, edit, method, h / f64::from(1 << k), duration))
        .collect();
    (dist(&y[0], &y[1]) / dist(&y[1], &y[2])).log2()
}

fn unchanged(_: &mut toml::Table) {}

#[test]
fn ros34pw2_converges_at_third_order_on_a_soft_finned_tadpole() {
    let p = observed_order(
        "tadpole-n3.toml",
        &soft_fin,
        MethodKind::Ros34pw2,
        2e-3,
        0.5,
    );
    assert!((p - 3.0).abs() < 0.35, "observed order {p}");
}

#[test]
fn ros2_converges_at_second_order_on_a_soft_finned_tadpole() {
    let p = observed_order("tadpole-n3.toml", &soft_fin, MethodKind::Ros2, 2e-3, 0.5);
    assert!((p - 2.0).abs() < 0.25, "observed order {p}");
}

/// On the stiff fin of the bundled tail (hλ ≫ 1 for the fin modes at these steps) a W-method
/// loses part of its order, as expected of an inexact Jacobian in the stiff regime; ROS34PW2
/// keeps more than 2.5 (2.63 at h = 2 ms, 2.76 at 0.25 ms and 30 µs when measured) and stays
/// ahead of ROS2 (1.27 and 1.66).
#[test]
fn on_the_stiff_fin_ros34pw2_keeps_most_of_its_order_and_beats_ros2() {
    let p3 = observed_order(
        "tadpole-n3.toml",
        &unchanged,
        MethodKind::Ros34pw2,
        2e-3,
        0.5,
    );
    let p2 = observed_order("tadpole-n3.toml", &unchanged, MethodKind::Ros2, 2e-3, 0.5);
    assert!(p3 > 2.5 && p3 < 3.3, "ROS34PW2 observed order {p3}");
    assert!(p2 > 1.0 && p2 < p3, "ROS2 observed order {p2}");
}

/// The explicit pair needs a non-stiff robot: tail N3 with a soft, undamped two-segment fin.
fn soft_fin(t: &mut toml::Table) {
    let fin = t
        .get_mut("fin")
        .and_then(|f| f.as_table_mut())
        .expect("[fin]");
    fin.insert("segments".into(), toml::Value::Integer(2));
    fin.insert("damping_s".into(), toml::Value::Float(0.0));
    fin.insert("youngs_modulus_pa".into(), toml::Value::Float(2e8));
}

#[test]
fn bogacki_shampine_converges_at_third_order_on_a_soft_finned_tadpole() {
    let p = observed_order(
        "tadpole-n3.toml",
        &soft_fin,
        MethodKind::BogackiShampine,
        1e-3,
        0.5,
    );
    assert!((p - 3.0).abs() < 0.35, "observed order {p}");
}
