//! Regression (issue 13, item 6): consistent starts. The stiffness fish in vacuum used to drift
//! 1.38 m in 20 s and spin 2379°: its gait starts with the joints already moving against a head
//! at rest, which gave the whole body a net momentum. The simulator now starts the free
//! coordinates with the impulsive response to the gait's initial joint rates, so in vacuum the
//! momentum starts at zero and the centre of mass stays where it is — for every bundled robot.

use caudal_core::{Flow, Observation, Simulator};
use caudal_robots::{robot_from_table, BuildOptions};
use std::path::Path;

/// Largest distance of the centre of mass from where it started, and largest |linear momentum|,
/// over `duration` seconds in vacuum.
fn vacuum_drift(file: &str, duration: f64) -> (f64, f64, f64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(file);
    let text = std::fs::read_to_string(&path).expect("robot file");
    let mut t: toml::Table = toml::from_str(&text).expect("toml");
    let fluid = t
        .get_mut("fluid")
        .and_then(|f| f.as_table_mut())
        .expect("[fluid]");
    fluid.insert("density_kg_m3".into(), toml::Value::Float(0.0));
    let robot = robot_from_table(t, &path).expect("robot");
    let m = robot
        .build(&BuildOptions {
            gait: robot.gait().clone(),
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("build");
    let mut opt = m.sim.clone();
    opt.rtol = 1e-8;
    opt.atol = 1e-10;
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    sim.reset(&m.q0, &m.v0, &opt).expect("reset");
    let com = |o: &Observation<'_>| {
        let d = o.dynamics();
        let (mut mx, mut my, mut mm) = (0.0, 0.0, 0.0);
        for (b, s) in d.model().bodies.iter().zip(o.bodies()) {
            mx += b.mass * s.r[0];
            my += b.mass * s.r[1];
            mm += b.mass;
        }
        [mx / mm, my / mm]
    };
    let c0 = com(&sim.observation().expect("observation"));
    let (mut drift, mut p_max, mut joint_max) = (0.0f64, 0.0f64, 0.0f64);
    sim.advance_with(duration, &mut |o: &Observation<'_>| {
        let c = com(o);
        drift = drift.max((c[0] - c0[0]).hypot(c[1] - c0[1]));
        let p = o.dynamics().linear_momentum();
        p_max = p_max.max(p[0].hypot(p[1]));
        joint_max = o
            .bodies()
            .iter()
            .skip(1)
            .fold(joint_max, |a, s| a.max(s.theta_d.abs()));
        Flow::Continue
    })
    .expect("run");
    (drift, p_max, joint_max)
}

#[test]
fn in_vacuum_the_centre_of_mass_stays_put_for_every_robot() {
    for file in [
        "tadpole-n3.toml",
        "stiffness-fish.toml",
        "bistable-fish.toml",
        "rigid-tail-fish.toml",
    ] {
        let (drift, p, joints) = vacuum_drift(file, 3.0);
        // Not vacuous: the joints move.
        assert!(
            joints > 0.1,
            "{file}: joints still (max rate {joints} rad/s)"
        );
        assert!(
            drift < 1e-5,
            "{file}: centre of mass moved {drift} m in vacuum"
        );
        assert!(p < 1e-6, "{file}: linear momentum {p} kg m/s in vacuum");
    }
}
