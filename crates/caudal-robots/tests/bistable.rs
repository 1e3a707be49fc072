//! The dynamic model of the bistable fish (issue 5, item 7): at vanishing frequency the spine
//! driven at its end passes through the quasi-static shapes of the beam models — the CBCM
//! with a prescribed pinned end (monostable) and the buckled beam (bistable) — and mirrored
//! paths give mirrored motion.

use caudal_core::cbcm::{Cbcm, CbcmSolver};
use caudal_core::{Gait, JointCommand, SimOptions, Simulator};
use caudal_robots::{load_robot, BistableFile, BuildOptions, GaitKind, GaitSpec};
use std::path::Path;

fn fish() -> BistableFile {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/bistable-fish.toml");
    match load_robot(&p)
        .expect("bundled robot file loads")
        .into_kind::<BistableFile>()
    {
        Ok(f) => f,
        Err(other) => panic!("not a bistable fish: {}", other.name()),
    }
}

/// First time after the ramp at which the path is at its extreme (sin 2πft = 1).
fn extreme(g: &GaitSpec) -> f64 {
    let period = 1.0 / g.frequency_hz;
    let k = ((g.ramp_s - 0.25 * period) / period).ceil().max(0.0);
    (k + 0.25) * period
}

/// Spine node positions (mechanism-frame coordinates from the spine start) after a slow run
/// that ends at the path's first extreme after the ramp.
fn slow_shape(f: &BistableFile, g: GaitSpec) -> Vec<[f64; 2]> {
    let mut f = f.clone();
    f.fluid.density_kg_m3 = 0.0; // quasi-static: no fluid, slow drive, heavy joint damping
    f.spine.damping_s = 0.02;
    f.fin.damping_s = 0.02;
    let m = f
        .build(&BuildOptions {
            gait: g.clone(),
            thrust_test: true,
            current_m_s: None,
            joint_model: None,
        })
        .expect("builds");
    let gait = f.drive(&g).expect("drive");
    let t_end = extreme(&g);
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let opt = SimOptions {
        duration: t_end,
        rtol: 1e-6,
        atol: 1e-9,
        samples_per_cycle: 40,
        ..SimOptions::default()
    };
    sim.run(&m.q0, &m.v0, &opt).expect("runs");
    let (q, v) = sim.final_state();
    let (q, v) = (q.to_vec(), v.to_vec());
    let mut cmd = [JointCommand::default(); 2];
    gait.commands(t_end, &[], &mut cmd);
    let d = sim.dynamics_mut();
    d.kinematics(&q, &v, None, &cmd);
    let o = [-f.head.cm_to_mechanism_m - f.mechanism.pivot_offset_m, 0.0];
    (1..=f.spine.segments + 1)
        .map(|b| {
            // Node b−1 is the joint of body b; the last node is the spine's end.
            let p = if b <= f.spine.segments {
                d.point(b, [0.0, 0.0])
            } else {
                d.point(
                    f.spine.segments,
                    [-f.spine.length_m / f.spine.segments as f64, 0.0],
                )
            };
            // Engine head frame → mechanism frame from the spine start (turned by 180°).
            [o[0] - p[0], o[1] - p[1]]
        })
        .collect()
}

#[test]
fn slow_monostable_drive_passes_through_the_cbcm_shape() {
    let f = fish();
    let g = GaitSpec {
        kind: GaitKind::Monostable,
        amplitude_deg: 30.0,
        frequency_hz: 0.05,
        gamma_m: 0.02,
        ramp_s: 2.0,
        ..GaitSpec::default()
    };
    let nodes = slow_shape(&f, g.clone());
    let drive = f.drive(&g).expect("drive");
    let (e, _) = drive.point(extreme(&g));
    let end = [e[0] - f.mechanism.pivot_offset_m, e[1]];
    let beam = Cbcm::new(f.spine.length_m, f.spine_ei(), f.spine.segments).expect("beam");
    let sol = CbcmSolver::new(beam)
        .solve_end_point(end)
        .expect("cbcm solves");
    let shape = sol.shape(1);
    assert_eq!(shape.len(), nodes.len());
    let tip = nodes[nodes.len() - 1];
    assert!(
        (tip[0] - end[0]).hypot(tip[1] - end[1]) < 2e-4,
        "the pin holds E: {tip:?} vs {end:?}"
    );
    let defl = end[1].abs();
    for (a, b) in nodes.iter().zip(&shape) {
        let err = (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!(
            err < 0.02 * defl,
            "node {a:?} vs CBCM {b:?}: {err:.2e} m (deflection {defl:.3} m)"
        );
    }
}

#[test]
fn slow_bistable_drive_reaches_the_buckled_first_mode() {
    let f = fish();
    let dl = 0.01;
    let run = |bias: f64| {
        slow_shape(
            &f,
            GaitSpec {
                kind: GaitKind::Bistable,
                frequency_hz: 0.05,
                delta_l_m: dl,
                ramp_s: 2.0,
                bias_deg: bias,
                ..GaitSpec::default()
            },
        )
    };
    let nodes = run(0.0);
    // At the path's extreme the chord is at +φ_s and the spine is the symmetric first mode:
    // its deflection from the chord peaks mid-span at Q = 2 L_s √(ΔL/L_s)/π (eqs. 5.24–5.26
    // at aL = π), small-slope theory; allow 8 % for the large-deflection departure.
    let end = nodes[nodes.len() - 1];
    let chord = end[1].atan2(end[0]);
    let swing = 1.05 * f.snap_angle(dl).expect("snap angle");
    assert!((chord - swing).abs() < 1e-3, "chord at {chord} vs {swing}");
    let (s, c) = chord.sin_cos();
    let dev: Vec<f64> = nodes.iter().map(|p| -s * p[0] + c * p[1]).collect();
    let peak = dev
        .iter()
        .cloned()
        .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
    let q = 2.0 * f.spine.length_m * (dl / f.spine.length_m).sqrt() / std::f64::consts::PI;
    assert!(
        ((peak.abs() - q) / q).abs() < 0.08,
        "mid-span deflection {peak} vs small-slope Q = {q}"
    );
    let mid = dev.len() / 2;
    assert!(
        dev[mid].abs() > 0.9 * peak.abs(),
        "first mode: the peak is mid-span ({dev:?})"
    );
}

/// Snap-through comes out of the dynamics: driven slowly in vacuum, the precompressed spine
/// keeps its side while the chord turns and then jumps to the mirror shape within a small
/// fraction of the stroke, near the fold angle of the buckled-beam model (eq. 5.27 branch end).
#[test]
fn slow_bistable_stroke_snaps_near_the_predicted_angle() {
    let mut f = fish();
    f.fluid.density_kg_m3 = 0.0;
    f.spine.damping_s = 0.02;
    f.fin.damping_s = 0.02;
    // The pin is the default constraint: the snap is a property of the spine.
    let dl = 0.01;
    let g = GaitSpec {
        kind: GaitKind::Bistable,
        frequency_hz: 0.1,
        delta_l_m: dl,
        ramp_s: 1.0,
        ..GaitSpec::default()
    };
    let m = f
        .build(&BuildOptions {
            gait: g.clone(),
            thrust_test: true,
            current_m_s: None,
            joint_model: None,
        })
        .expect("builds");
    let drive = f.drive(&g).expect("drive");
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let opt = SimOptions {
        duration: 8.0, // ramp, then most of a stroke from −swing to +swing
        rtol: 1e-5,
        atol: 1e-9,
        samples_per_cycle: 1500,
        ..SimOptions::default()
    };
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
    let n = f.spine.segments;
    let ell = f.spine.length_m / n as f64;
    // Mid-span deflection from the chord (sign = side of the buckle), per sample.
    let side: Vec<f64> = (0..tr.t.len())
        .map(|k| {
            let (mut x, mut y, mut ang) = (0.0, 0.0, 0.0);
            let mut nodes = vec![[0.0, 0.0]];
            for b in 1..=n {
                ang += tr.joint_angle[b][k];
                x -= ell * ang.cos();
                y -= ell * ang.sin();
                nodes.push([x, y]);
            }
            let e = nodes[n];
            let mid = nodes[n / 2];
            (e[0] * mid[1] - e[1] * mid[0]) / e[0].hypot(e[1])
        })
        .collect();
    // The stroke after the ramp: find sign changes of the buckle side.
    let flips: Vec<usize> = (1..side.len())
        .filter(|&k| tr.t[k] > g.ramp_s && side[k - 1].signum() != side[k].signum())
        .collect();
    assert!(!flips.is_empty(), "the spine never snapped");
    let k = flips[0];
    let (e, _) = drive.point(tr.t[k]);
    let chord = (e[1]).atan2(e[0] - f.mechanism.pivot_offset_m).abs();
    let snap = f.snap_angle(dl).expect("snap");
    assert!(
        chord > 0.85 * snap && chord < 1.06 * snap,
        "snapped at chord {:.2}° vs predicted {:.2}°",
        chord.to_degrees(),
        snap.to_degrees()
    );
    // Fast: at the snap the buckle moves far faster than anywhere else on the stroke.
    let rate: Vec<f64> = (1..side.len())
        .map(|i| ((side[i] - side[i - 1]) / (tr.t[i] - tr.t[i - 1])).abs())
        .collect();
    let on_stroke: Vec<f64> = (1..side.len())
        .filter(|&i| tr.t[i] > g.ramp_s)
        .map(|i| rate[i - 1])
        .collect();
    let mut sorted = on_stroke.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let peak = rate[k.saturating_sub(20)..(k + 20).min(rate.len())]
        .iter()
        .fold(0.0f64, |m, x| m.max(*x));
    assert!(
        peak > 50.0 * median,
        "snap rate {peak:.3e} m/s against the stroke's median {median:.3e} m/s"
    );
}
