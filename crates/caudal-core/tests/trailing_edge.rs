//! Lighthill's reactive force at a trailing edge against its closed form: a rigid plate pitched
//! about a pin on a clamped head, with no other fluid load, pushes the rig forward by the mean
//! of `½ m w² cos θ` (the edge moves normal to the plate, so `u = 0` and `w = θ̇ ℓ`), whatever
//! the side it starts to. The model has no free coordinate at all (head clamped, joint
//! prescribed), which the integrator once refused at t = 0 (its error norm divided by zero).

mod pitch_gait;
use caudal_core::{
    BaseMode, Body, BodyFluid, Dynamics, Joint, Model, SimOptions, Simulator, TrailingEdge,
};
use pitch_gait::Pitch;
use std::f64::consts::TAU;

const L: f64 = 0.1;
const M_TE: f64 = 2.0;

fn rig_thrust(amplitude: f64, frequency: f64, edge: bool) -> f64 {
    let model = Model {
        bodies: vec![
            Body {
                name: "head".into(),
                mass: 1.0,
                inertia: 0.01,
                parent: 0,
                joint_in_parent: [0.0; 2],
                cm: [0.0; 2],
                tip: [0.1, 0.0],
                joint: Joint::Base,
                fluid: BodyFluid::NONE,
            },
            Body {
                name: "plate".into(),
                mass: 0.01,
                inertia: 0.01 * L * L / 12.0,
                parent: 0,
                joint_in_parent: [-0.1, 0.0],
                cm: [-0.5 * L, 0.0],
                tip: [-L, 0.0],
                joint: Joint::Prescribed { channel: 0 },
                fluid: BodyFluid::NONE,
            },
        ],
        base: BaseMode::Clamped,
        current: [0.0; 2],
        head_force: [0.0; 2],
        point_loads: Vec::new(),
        tethers: Vec::new(),
        trailing_edges: if edge {
            vec![TrailingEdge {
                body: 1,
                point: [-L, 0.0],
                added_mass_per_length: M_TE,
            }]
        } else {
            Vec::new()
        },
        vortex_fins: Vec::new(),
    };
    let gait = Pitch {
        amplitude,
        frequency,
    };
    let mut sim = Simulator::new(Dynamics::new(model).expect("model"), gait, vec![]).expect("sim");
    let opt = SimOptions {
        duration: 3.0 / frequency,
        rtol: 1e-9,
        atol: 1e-12,
        samples_per_cycle: 400,
        ..SimOptions::default()
    };
    let tr = sim.run(&[], &[], &opt).expect("runs");
    // Mean over the last two whole periods (trapezoid rule on the uniform samples).
    let n = tr.t.len();
    let k = 800;
    let s = &tr.thrust[n - 1 - k..];
    (s.iter().sum::<f64>() - 0.5 * (s[0] + s[k])) / k as f64
}

/// `½ m ℓ² ⟨θ̇² cos θ⟩` for `θ = A sin ωt`, by the midpoint rule.
fn closed_form(amplitude: f64, frequency: f64) -> f64 {
    let w = TAU * frequency;
    let n = 20_000;
    (0..n)
        .map(|i| {
            let phase = TAU * (i as f64 + 0.5) / n as f64;
            let rate = amplitude * w * phase.cos();
            0.5 * M_TE * L * L * rate * rate * (amplitude * phase.sin()).cos()
        })
        .sum::<f64>()
        / n as f64
}

#[test]
fn pitching_plate_pushes_the_rig_by_half_m_w_squared() {
    for (a, f) in [(0.3, 1.0), (0.8, 2.0), (-0.8, 2.0)] {
        let with = rig_thrust(a, f, true);
        let without = rig_thrust(a, f, false);
        let exact = closed_form(a, f);
        assert!(
            without.abs() < 1e-6 * exact,
            "no edge, no mean force: {without}"
        );
        assert!(
            (with - exact).abs() < 1e-3 * exact,
            "A = {a}, f = {f}: {with} vs {exact} N"
        );
    }
}
