//! Limits of the engine against closed forms: a lone head under a step force.

use caudal_core::{
    BaseMode, Body, BodyFluid, Cpg, CpgParams, Dynamics, Joint, Model, SimOptions, Simulator,
};

fn head(fluid: BodyFluid, force: [f64; 2]) -> Simulator<Cpg> {
    let model = Model {
        bodies: vec![Body {
            name: "head".into(),
            mass: 3.635,
            inertia: 0.031,
            parent: 0,
            joint_in_parent: [0.0; 2],
            cm: [0.0; 2],
            tip: [0.13, 0.0],
            joint: Joint::Base,
            fluid,
        }],
        base: BaseMode::Floating,
        current: [0.0; 2],
        head_force: force,
        point_loads: Vec::new(),
        tethers: Vec::new(),
        trailing_edges: Vec::new(),
        vortex_fins: Vec::new(),
    };
    let gait = Cpg::new(CpgParams {
        frequency: 1.0,
        amplitude: vec![],
        bias: vec![],
        phase_lag: 0.0,
        coupling: 0.0,
        lambda_amplitude: 1.0,
        lambda_bias: 1.0,
    });
    Simulator::new(Dynamics::new(model).expect("model"), gait, vec![]).expect("sim")
}

fn opts() -> SimOptions {
    SimOptions {
        duration: 3.0,
        rtol: 1e-8,
        atol: 1e-10,
        samples_per_cycle: 100,
        ..SimOptions::default()
    }
}

#[test]
fn step_force_with_added_mass_and_drag_follows_tanh() {
    // (m + a) u̇ = F − k u|u|  ⇒  u = V tanh(F t / ((m + a) V)), V = √(F/k)  (eqs. 3.9, 3.12).
    let (m, a, k, f) = (3.635, 0.345 * 3.635, 0.5 * 1000.0 * 0.12 * 0.1606, 2.0);
    let fl = BodyFluid {
        drag_x: k,
        added_x: a,
        added_y: a,
        ..BodyFluid::NONE
    };
    let mut sim = head(fl, [f, 0.0]);
    let tr = sim.run(&[0.0; 3], &[0.0; 3], &opts()).expect("run");
    let v_inf = (f / k).sqrt();
    for (t, u) in tr.t.iter().zip(&tr.u) {
        let exact = v_inf * (f * t / ((m + a) * v_inf)).tanh();
        assert!((u - exact).abs() < 1e-6 * v_inf, "t={t}: {u} vs {exact}");
    }
    // Position: x = (m+a)/k · ln cosh(F t / ((m+a) V)).
    let t_end = *tr.t.last().unwrap();
    let x_exact = (m + a) / k * (f * t_end / ((m + a) * v_inf)).cosh().ln();
    assert!((tr.x.last().unwrap() - x_exact).abs() < 1e-6);
}

#[test]
fn sideways_step_force_sees_sway_added_mass() {
    // No drag across: u̇_y = F / (m + a_y) exactly; yaw stays zero (no Munk moment when u_x = 0).
    let (m, ay, f) = (3.635, 2.0, 1.5);
    let fl = BodyFluid {
        added_x: 0.5,
        added_y: ay,
        ..BodyFluid::NONE
    };
    let mut sim = head(fl, [0.0, f]);
    let tr = sim.run(&[0.0; 3], &[0.0; 3], &opts()).expect("run");
    for (t, v) in tr.t.iter().zip(&tr.v) {
        assert!((v - f * t / (m + ay)).abs() < 1e-9);
    }
    assert!(tr.yaw.iter().all(|y| y.abs() < 1e-12));
}

#[test]
fn munk_moment_turns_a_body_with_unequal_added_masses() {
    // A body gliding obliquely with a_x < a_y feels the Munk moment (a_x − a_y) u_x u_y (eq. 3.9),
    // which turns it broadside: its sign is fixed by the sign of u_x u_y.
    let fl = BodyFluid {
        added_x: 0.5,
        added_y: 3.0,
        ..BodyFluid::NONE
    };
    let mut sim = head(fl, [0.0, 0.0]);
    let opt = SimOptions {
        duration: 0.2,
        ..opts()
    };
    let tr = sim.run(&[0.0; 3], &[0.3, 0.1, 0.0], &opt).expect("run");
    let yaw_rate = *tr.yaw_rate.last().unwrap();
    assert!(
        yaw_rate < 0.0,
        "Munk moment should turn the body clockwise, got {yaw_rate}"
    );
}
