//! Laws the stiffness fish of chapter 4 must obey on the engine (issue 4, item 7): the PRBM tail
//! under a static load at the fin's mass centre has the stiffness of the cantilever formula
//! (eq. 4.6); a fixed-L_s tail is a passive spring whose tip lags more as L_s grows; the
//! mechanism power of eq. (4.46) is at least the joint power it transmits; mirror symmetry.

use caudal_core::beam::Strip;
use caudal_core::{summarize, Coord, MetricInputs, PointLoad, SimOptions, Simulator, Stroke};
use caudal_robots::{load_robot, BuildOptions, FishFile, GaitKind, GaitSpec};
use std::f64::consts::TAU;
use std::path::Path;

fn fish() -> FishFile {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/stiffness-fish.toml");
    match load_robot(&p)
        .expect("bundled robot file loads")
        .into_kind::<FishFile>()
    {
        Ok(f) => f,
        Err(other) => panic!("not a stiffness fish: {}", other.name()),
    }
}

fn gait(a: f64, f: f64, b: f64) -> GaitSpec {
    GaitSpec {
        kind: GaitKind::Stroke,
        amplitude_deg: a,
        frequency_hz: f,
        bias_deg: b,
        ..GaitSpec::default()
    }
}

fn opts(g: GaitSpec, clamp: bool) -> BuildOptions {
    BuildOptions {
        gait: g,
        thrust_test: clamp,
        current_m_s: None,
        joint_model: None,
    }
}

#[test]
fn prbm_tail_under_a_static_load_has_the_stiffness_of_eq_4_6() {
    for ls_mm in [5.0, 15.0, 25.0, 45.0] {
        let mut f = fish();
        f.spring.free_length_m = ls_mm * 1e-3;
        f.spring.damping_s = 0.05; // settle; damping does not change the static answer
        f.fluid.density_kg_m3 = 0.0;
        let mut m = f.build(&opts(gait(0.0, 1.0, 0.0), true)).expect("builds");
        let arm = 0.5 * f.spring.free_length_m + f.fin.load_arm_m;
        let force = 0.02; // N, small: linear range (tip angle < 1°)
        let mut model = m.dynamics.model().clone();
        model.point_loads.push(PointLoad {
            body: 2,
            point: [-arm, 0.0],
            force: [0.0, force],
        });
        m.dynamics = caudal_core::Dynamics::new(model).expect("model");
        let coord = m.dynamics.body_coord(2).expect("spring is a coordinate");
        assert!(matches!(m.dynamics.coords()[coord], Coord::Joint(2)));
        let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
        let opt = SimOptions {
            duration: 6.0,
            rtol: 1e-8,
            atol: 1e-12,
            ..SimOptions::default()
        };
        sim.run(&m.q0, &m.v0, &opt).expect("runs");
        let th = sim.final_state().0[coord];
        // A +y load on a link pointing aft turns it clockwise.
        assert!(th < 0.0, "the tail bends away from the load");
        let w = -arm * th.sin();
        let k_sim = force / w;
        let k_beam = Strip {
            youngs_modulus: f.spring.youngs_modulus_pa,
            width: f.spring.width_m,
            thickness: f.spring.thickness_m,
        }
        .tail_stiffness(f.spring.free_length_m, f.fin.load_arm_m);
        let rel = (k_sim - k_beam) / k_beam;
        assert!(
            rel.abs() < 0.02,
            "L_s = {ls_mm} mm: engine {k_sim:.2} N/m vs eq. (4.6) {k_beam:.2} N/m ({:.2}%)",
            100.0 * rel
        );
    }
}

/// First-harmonic phase of `x` at frequency `f` over whole periods at the end of the run.
fn phase(t: &[f64], x: &[f64], f: f64, periods: f64) -> f64 {
    let t_end = *t.last().expect("samples");
    let (mut c, mut s) = (0.0, 0.0);
    for (ti, xi) in t.iter().zip(x) {
        if *ti > t_end - periods / f {
            c += xi * (TAU * f * ti).cos();
            s += xi * (TAU * f * ti).sin();
        }
    }
    c.atan2(s)
}

#[test]
fn fixed_free_length_tail_is_a_passive_spring_that_lags_more_as_it_softens() {
    let f0 = 2.5;
    let mut lags = Vec::new();
    for ls_mm in [5.0, 15.0, 25.0, 35.0, 45.0] {
        let mut f = fish();
        f.spring.free_length_m = ls_mm * 1e-3;
        let m = f.build(&opts(gait(30.0, f0, 0.0), false)).expect("builds");
        let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
        let opt = SimOptions {
            duration: 8.0,
            samples_per_cycle: 80,
            ..SimOptions::default()
        };
        let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
        // Fin direction relative to the head (θ1 + θ2) against the driven plate angle θ1.
        let fin: Vec<f64> = tr.joint_angle[1]
            .iter()
            .zip(&tr.joint_angle[2])
            .map(|(a, b)| a + b)
            .collect();
        let lag = phase(&tr.t, &tr.joint_angle[1], f0, 4.0) - phase(&tr.t, &fin, f0, 4.0);
        let lag = lag.rem_euclid(TAU);
        lags.push((ls_mm, lag.to_degrees()));
    }
    for w in lags.windows(2) {
        assert!(
            w[1].1 > w[0].1,
            "tip lag must grow with L_s: {lags:?} (degrees)"
        );
    }
    assert!(
        lags[0].1 > 0.0 && lags[lags.len() - 1].1 < 180.0,
        "{lags:?}"
    );
}

#[test]
fn mirrored_bias_mirrors_the_turn_and_servo_power_covers_joint_power() {
    let f = fish();
    // The mirror image of θ₁ = A sin(2πft) + B is A sin(2πft + π) − B: half a cycle later.
    let run = |b: f64| {
        let m = f.build(&opts(gait(30.0, 2.0, b), false)).expect("builds");
        let stroke = Stroke {
            phase0: if b < 0.0 { 0.5 } else { 0.0 },
            ..FishFile::stroke(&gait(30.0, 2.0, b))
        };
        let inp = MetricInputs {
            mass: m.mass,
            gravity: m.gravity,
            body_length: m.body_length,
            clamped: false,
        };
        let mut sim = Simulator::new(m.dynamics, stroke, m.actuators).expect("sim");
        let opt = SimOptions {
            duration: 8.0,
            ..SimOptions::default()
        };
        let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
        (summarize(&tr, &inp).expect("metrics"), tr)
    };
    let (p, tp) = run(10.0);
    let (n, tn) = run(-10.0);
    assert!(p.yaw_rate.abs() > 1e-3, "a bias turns the fish");
    assert!(
        (p.yaw_rate + n.yaw_rate).abs() < 1e-6 * p.yaw_rate.abs().max(1.0),
        "{} vs {}",
        p.yaw_rate,
        n.yaw_rate
    );
    for k in 0..tp.y.len() {
        assert!((tp.y[k] + tn.y[k]).abs() < 1e-9 + 1e-6 * tp.y[k].abs());
    }
    // Σ|τᵢ φ̇ᵢ| over the two servos ≥ |τ θ̇| of the joint they drive (triangle inequality
    // on virtual work), so the mechanism can only add to the joint power.
    let (s, tr) = run(0.0);
    let joint: f64 = tr
        .joint_torque
        .get(1)
        .map(|tq| {
            let w = &tr.joint_angle[1];
            let mut e = 0.0;
            for k in 1..tq.len() {
                let dt = tr.t[k] - tr.t[k - 1];
                let rate = (w[k] - w[k - 1]) / dt;
                e += (0.5 * (tq[k] + tq[k - 1]) * rate).abs() * dt;
            }
            e / (tr.t[tr.t.len() - 1] - tr.t[0])
        })
        .unwrap_or(0.0);
    assert!(s.mean_power > 0.0);
    assert!(
        s.mean_power >= 0.95 * joint,
        "servo power {} W below joint power {} W",
        s.mean_power,
        joint
    );
}
