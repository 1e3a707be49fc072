//! The vortex fin coupled to the multibody ([`caudal_core::VortexFin`]):
//! - a rigid plate pitched about its leading edge on a clamped head, in a stream, pushes the
//!   rig by the standalone foil's mean thrust (the loads reach the bodies with their signs,
//!   points and spans, and the engine's own added-mass load cancels over a cycle);
//! - a light flexible fin (added mass 20× its own, damped springs) driven at its root converges
//!   as the foil's step shrinks (the partitioned coupling is stable and consistent);
//! - a checkpoint restores the wake, so the continuation is bit-identical.

mod pitch_gait;
use caudal_core::foil::{run_plate, FoilConfig, HeavePitch, PlateNumerics, VortexCore, WakeModel};
use caudal_core::multibody::plate_added_mass;
use caudal_core::{
    BaseMode, Body, BodyFluid, Dynamics, Joint, Model, SimOptions, Simulator, VortexFin,
};
use pitch_gait::Pitch;
use std::f64::consts::PI;

const CHORD: f64 = 0.1;
const SPEED: f64 = 0.5;
const RHO: f64 = 1000.0;
const SPAN: f64 = 0.2;
const CORE: f64 = 1e-3;
/// Stiffness-proportional damping of the fin springs, s (the tadpole's and the bistable fish's
/// `c_k`).
const DAMPING_S: f64 = 0.02;

fn head() -> Body {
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
    }
}

/// A clamped head with a fin of `segments` equal bodies behind it (the first on a prescribed
/// joint, the others on springs of stiffness `k`), of plate mass `mass`, in a stream `SPEED`
/// from head to tail, its loads from a vortex fin of `panels` panels per body stepped
/// `steps_per_cycle` times per cycle of `frequency`.
fn model(segments: usize, mass: f64, k: f64, panels: usize, steps: usize, f: f64) -> Model {
    let ck = DAMPING_S;
    let ell = CHORD / segments as f64;
    let mut bodies = vec![head()];
    for i in 0..segments {
        let m = mass / segments as f64;
        bodies.push(Body {
            name: format!("fin{}", i + 1),
            mass: m,
            inertia: m * ell * ell / 12.0,
            parent: i,
            joint_in_parent: if i == 0 { [-0.1, 0.0] } else { [-ell, 0.0] },
            cm: [-0.5 * ell, 0.0],
            tip: [-ell, 0.0],
            joint: if i == 0 {
                Joint::Prescribed { channel: 0 }
            } else {
                Joint::Spring {
                    stiffness: k,
                    damping: ck * k, // eq. (3.20)
                    rest: 0.0,
                }
            },
            fluid: BodyFluid {
                added_y: SPAN * plate_added_mass(RHO, CHORD, i as f64 * ell, (i + 1) as f64 * ell),
                ..BodyFluid::NONE
            },
        });
    }
    let n = segments * panels;
    let mut config = FoilConfig::new(n, RHO, [0.0, 0.0], CHORD);
    config.core = VortexCore::Scully {
        radius: CORE * CHORD,
    };
    config.planned_steps = 10 * steps;
    Model {
        bodies,
        base: BaseMode::Clamped,
        current: [-SPEED, 0.0],
        head_force: [0.0; 2],
        point_loads: Vec::new(),
        tethers: Vec::new(),
        trailing_edges: Vec::new(),
        vortex_fins: vec![VortexFin {
            bodies: (1..=segments).collect(),
            panels_per_body: panels,
            spans: vec![SPAN; n],
            interval: 1.0 / (f * steps as f64),
            wake_vortices: 10 * steps,
            config,
        }],
    }
}

/// Mean rig thrust over the last two of five cycles, N.
fn rig_thrust(model: Model, amplitude: f64, f: f64) -> f64 {
    let gait = Pitch {
        amplitude,
        frequency: f,
    };
    let mut sim = Simulator::new(Dynamics::new(model).expect("model"), gait, vec![]).expect("sim");
    let per = 200;
    let opt = SimOptions {
        duration: 5.0 / f,
        rtol: 1e-6,
        atol: 1e-9,
        samples_per_cycle: per,
        ..SimOptions::default()
    };
    let z = vec![0.0; sim.dynamics().ndof()];
    let tr = sim.run(&z, &z, &opt).expect("runs");
    let n = tr.t.len();
    let k = 2 * per;
    let s = &tr.thrust[n - 1 - k..];
    (s.iter().sum::<f64>() - 0.5 * (s[0] + s[k])) / k as f64
}

#[test]
fn a_pitching_plate_pushes_the_rig_by_the_foils_mean_thrust() {
    // k = π f c / U = 1.
    let f = SPEED / (PI * CHORD);
    let (amp, panels, steps) = (5f64.to_radians(), 20, 100);
    let coupled = rig_thrust(model(1, 0.01, 0.0, panels, steps, f), amp, f);
    let standalone = run_plate(
        &HeavePitch {
            chord: CHORD,
            speed: SPEED,
            density: RHO,
            frequency: f,
            heave: 0.0,
            pitch: amp,
            phase: 0.0,
            pivot: 0.0,
        },
        &PlateNumerics {
            panels,
            steps_per_cycle: steps,
            cycles: 5,
            average_cycles: 2,
            ramp_cycles: 0.0,
            wake: WakeModel::Free,
            core_radius_chords: CORE,
            shed_fraction: 0.25,
        },
    )
    .expect("plate")
    .mean_thrust
        * SPAN;
    assert!(standalone > 0.0, "a pitching plate at k = 1 gives thrust");
    eprintln!("rig {coupled} N, foil {standalone} N");
    assert!(
        (coupled - standalone).abs() < 0.03 * standalone,
        "rig {coupled} N against the foil's {standalone} N"
    );
}

#[test]
fn a_light_flexible_fin_converges_as_the_foil_step_shrinks() {
    let f = 2.0;
    // The plate weighs 1/20 of its added mass ρπc²/4 · span (the bistable fish's fin: 1/40).
    let mass = 0.05 * SPAN * RHO * PI * CHORD * CHORD / 4.0;
    let thrust: Vec<f64> = [100, 200, 400]
        .iter()
        .map(|&s| rig_thrust(model(4, mass, 5.0, 2, s, f), 0.3, f))
        .collect();
    eprintln!("thrust at 100, 200, 400 steps per cycle: {thrust:?}");
    for t in &thrust {
        assert!(t.is_finite() && t.abs() < 100.0, "bounded: {thrust:?}");
    }
    let (d1, d2) = ((thrust[1] - thrust[0]).abs(), (thrust[2] - thrust[1]).abs());
    assert!(
        d2 < 0.7 * d1 && d2 < 0.05 * thrust[2].abs(),
        "thrust at 100, 200, 400 foil steps per cycle: {thrust:?}"
    );
}

#[test]
fn a_checkpoint_restores_the_wake_bit_for_bit() {
    let f = 2.0;
    let mut sim = Simulator::new(
        Dynamics::new(model(4, 0.01, 0.05, 2, 100, f)).expect("model"),
        Pitch {
            amplitude: 0.3,
            frequency: f,
        },
        vec![],
    )
    .expect("sim");
    let opt = SimOptions {
        duration: 2.0,
        rtol: 1e-4,
        samples_per_cycle: 50,
        ..SimOptions::default()
    };
    let z = vec![0.0; sim.dynamics().ndof()];
    sim.reset(&z, &z, &opt).expect("reset");
    sim.advance_to(0.6).expect("runs");
    let saved = sim.checkpoint();
    sim.advance_to(1.1).expect("runs");
    let first = sim.state().to_vec();
    sim.restore(&saved).expect("restores");
    sim.advance_to(1.1).expect("runs");
    let second = sim.state().to_vec();
    assert_eq!(
        first.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        second.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    assert!(sim.dynamics().has_vortex_fins());
}

#[test]
fn kelvins_theorem_holds_after_the_wake_is_truncated() {
    use caudal_core::foil::{plate_nodes, BodyState, VortexFoil};
    let motion = HeavePitch {
        chord: CHORD,
        speed: SPEED,
        density: RHO,
        frequency: 2.0,
        heave: 0.01,
        pitch: 0.1,
        phase: 0.5,
        pivot: 0.25,
    };
    let n = 10;
    let mut foil = VortexFoil::new(FoilConfig::new(n, RHO, [SPEED, 0.0], CHORD)).expect("foil");
    let (mut pos, mut vel) = (vec![[0.0; 2]; n + 1], vec![[0.0; 2]; n + 1]);
    let dt = 0.5 / 100.0;
    let mut worst: f64 = 0.0;
    let mut largest: f64 = 0.0;
    for i in 1..=400 {
        plate_nodes(&motion, 0.0, i as f64 * dt, &mut pos, &mut vel);
        let l = foil
            .step(
                dt,
                &BodyState {
                    positions: &pos,
                    velocities: &vel,
                },
            )
            .expect("steps");
        worst = worst.max((l.bound_circulation + l.wake_circulation).abs());
        largest = largest.max(l.bound_circulation.abs());
        foil.truncate_wake(50);
        assert!(foil.wake().0.len() <= 50);
    }
    assert!(largest > 0.0);
    assert!(worst < 1e-12 * largest.max(1e-3), "Kelvin residual {worst}");
}
