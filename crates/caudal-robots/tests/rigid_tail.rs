//! The rigid-tail fish, the worked example of adding a layout (docs/architecture.md): its
//! file loads through the registry, it swims forward in water, and in vacuum its tail's
//! internal forces cannot move its centre of mass.

use caudal_core::{Gait, JointCommand, SimOptions, Simulator};
use caudal_robots::{load_robot, BuildOptions, RigidTailFile, Robot, RobotModel};
use std::path::Path;

fn robot() -> Robot {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/rigid-tail-fish.toml");
    load_robot(&p).expect("bundled robot file loads")
}

fn built(r: &Robot) -> RobotModel {
    r.build(&BuildOptions {
        gait: r.gait().clone(),
        thrust_test: false,
        current_m_s: None,
        joint_model: None,
    })
    .expect("builds")
}

/// Mass centre of the bodies in their last evaluated state.
fn mass_centre(d: &caudal_core::Dynamics) -> [f64; 2] {
    let (mut m, mut c) = (0.0, [0.0, 0.0]);
    for (b, s) in d.model().bodies.iter().zip(d.body_states()) {
        m += b.mass;
        c[0] += b.mass * s.r[0];
        c[1] += b.mass * s.r[1];
    }
    [c[0] / m, c[1] / m]
}

#[test]
fn the_kind_key_picks_the_rigid_tail_layout() {
    let r = robot();
    assert_eq!(r.kind(), "rigid-tail-fish");
    assert!(r.get::<RigidTailFile>().is_some());
    let m = built(&r);
    // Head, one tail link, the fin's strips.
    let f = r.get::<RigidTailFile>().expect("rigid tail");
    assert_eq!(m.dynamics.model().bodies.len(), 2 + f.fin.segments);
    assert_eq!(m.fin_first_body, 2);
}

#[test]
fn rigid_tail_fish_swims_forward_in_water() {
    let r = robot();
    let m = built(&r);
    let body_length = m.body_length;
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let opt = SimOptions {
        duration: 6.0,
        ..m.sim
    };
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
    let (x0, x1) = (tr.x[0], tr.x[tr.x.len() - 1]);
    // The head points along +x and stays on course with zero bias: forward is +x.
    assert!(
        x1 - x0 > 0.1 * body_length,
        "advanced {} m in 6 s (body length {body_length} m)",
        x1 - x0
    );
    let late = &tr.u[tr.u.len() / 2..];
    assert!(
        late.iter().sum::<f64>() / late.len() as f64 > 0.0,
        "mean surge speed ≤ 0"
    );
}

#[test]
fn rigid_tail_fish_in_vacuum_keeps_its_mass_centre() {
    let mut r = robot();
    r.get_mut::<RigidTailFile>()
        .expect("rigid tail")
        .fluid
        .density_kg_m3 = 0.0;
    let m = built(&r);
    // The mass centre at rest, before the first step.
    let mut start = built(&r);
    let mut state = vec![0.0; start.gait.states()];
    start.gait.init(&mut state);
    let mut cmd = vec![
        JointCommand {
            angle: 0.0,
            rate: 0.0,
            accel: 0.0
        };
        start.gait.channels()
    ];
    start.gait.commands(0.0, &state, &mut cmd);
    start.dynamics.kinematics(&start.q0, &start.v0, None, &cmd);
    let c0 = mass_centre(&start.dynamics);

    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let opt = SimOptions {
        duration: 3.0,
        rtol: 1e-8,
        atol: 1e-10,
        ..m.sim
    };
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
    // The head recoils from the beating tail (the test is not vacuous) …
    let recoil = tr.y.iter().fold(0.0f64, |a, &y| a.max(y.abs()));
    assert!(recoil > 1e-4, "head sway {recoil} m");
    // … but the mass centre stays where it was.
    let c1 = mass_centre(sim.dynamics());
    let drift = (c1[0] - c0[0]).hypot(c1[1] - c0[1]);
    assert!(
        drift < 1e-3 * recoil,
        "mass centre moved {drift} m while the head swayed {recoil} m"
    );
    let p = sim.dynamics().linear_momentum();
    assert!(p[0].abs().max(p[1].abs()) < 1e-6, "momentum {p:?}");
}

/// Built with the direct gait (the runtime's twin), the tail joint settles on a target set
/// between steps, and a target past the joint's range is refused, naming the range.
#[test]
fn the_direct_gait_holds_the_tail_on_its_target_within_the_range() {
    let r = robot();
    let mut g = r.gait().clone();
    g.kind = caudal_robots::GaitKind::Direct;
    let m = r
        .build(&BuildOptions {
            gait: g,
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("builds with a direct gait");
    let body = m.actuators[0].body;
    let range = r
        .get::<RigidTailFile>()
        .expect("rigid tail")
        .tail
        .range_deg
        .to_radians();
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    sim.reset(&m.q0, &m.v0, &m.sim).expect("reset");
    sim.steer(&caudal_core::Command::JointTargets(vec![0.3]))
        .expect("targets");
    sim.advance_to(3.0).expect("advance");
    let th = sim.observation().expect("obs").joint_angle(body);
    assert!((th - 0.3).abs() < 0.02, "θ = {th} rad, expected 0.3");
    let e = sim
        .steer(&caudal_core::Command::JointTargets(vec![2.0 * range]))
        .expect_err("past the range")
        .to_string();
    assert!(e.contains("60"), "{e}");
}
