//! Online stiffness modulation (thesis Sec. 4.4.4, Figs. 4.17–4.21): the protocol chains
//! one-period simulations exactly, θ₁ stays continuous across a change of frequency, and the
//! rule of eqs. (4.47)–(4.48) picks the maximum of a δ that never exceeds one.

use caudal_core::{Simulator, Stroke};
use caudal_robots::{load_robot, BuildOptions, FishFile, GaitKind, GaitSpec};
use caudal_study::modulation::{
    run_protocol, stiffness_rule, Phase, ProtocolOptions, ProtocolResult,
};
use std::f64::consts::TAU;
use std::path::Path;

fn fish() -> FishFile {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/stiffness-fish.toml");
    match load_robot(&p).expect("robot file").into_kind::<FishFile>() {
        Ok(f) => f,
        Err(_) => panic!("stiffness-fish.toml is not a stiffness fish"),
    }
}

fn gait(f: &FishFile, amplitude_deg: f64, frequency_hz: f64) -> GaitSpec {
    GaitSpec {
        kind: GaitKind::Stroke,
        amplitude_deg,
        frequency_hz,
        ..f.gait.clone()
    }
}

/// Tolerances of the chaining test. Both runs integrate the same ODE on the same sample grid
/// with the same local error control (rtol = 1e-7, atol = 1e-9); the protocol restarts the
/// step-size controller at every period boundary (first step 1 ms, then a different sequence
/// of accepted steps) and rebuilds the model at the phase switch, so the two may differ only by
/// the integrators' global errors: each is at most about rtol × the state's scale (x ≤ 1 m,
/// energy ~1 J, speed ~0.3 m/s), hence the bounds 2 rtol × 1 m on x, that over the speed on
/// the finish time, and 10 rtol relative on energy. (Observed: ~2e-12 m and ~1e-11 s; at
/// rtol = 1e-5 ~2e-8 m.) A hand-over that lost or changed anything (a coordinate, a rate, the
/// stroke's phase) shows at the 1e-3 level.
const RTOL: f64 = 1e-7;
const X_TOL_M: f64 = 2.0 * RTOL;
const T_TOL_S: f64 = X_TOL_M / 0.3;
const E_REL_TOL: f64 = 10.0 * RTOL;

#[test]
fn chained_periods_match_one_uninterrupted_run() {
    let f = fish();
    let (amp, freq, ls) = (30.0, 2.0, 0.025);
    let phases = [
        Phase {
            distance_m: 0.25,
            frequency_hz: freq,
        },
        Phase {
            distance_m: 0.2,
            frequency_hz: freq,
        },
    ];
    let opts = ProtocolOptions {
        rtol: Some(RTOL),
        ..ProtocolOptions::default()
    };
    let p: ProtocolResult = run_protocol(&f, amp, &phases, &[ls, ls], &opts).expect("protocol");
    let periods: usize = p.phases.iter().map(|ph| ph.periods).sum();
    assert!(periods >= 4, "the test needs several chunks ({periods})");
    assert!(p.phases[1].periods >= 1, "the second phase must run");

    // One uninterrupted run over the same number of periods, the same model and options.
    let mut file = f.clone();
    file.spring.free_length_m = ls;
    let g = gait(&f, amp, freq);
    let m = file
        .build(&BuildOptions {
            gait: g.clone(),
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("model");
    let mut opt = m.sim.clone();
    opt.duration = periods as f64 / freq;
    opt.rtol = RTOL;
    opt.atol = opt.atol.min(RTOL * 1e-2);
    let mut sim = Simulator::new(m.dynamics, FishFile::stroke(&g), m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("run");
    let x0 = tr.x[0];

    // Sample by sample (the protocol's last entry is the interpolated finish).
    let n = p.series.t_s.len() - 1;
    assert!(tr.t.len() > n);
    let mut worst = 0.0f64;
    for j in 0..n {
        assert!((p.series.t_s[j] - tr.t[j]).abs() < 1e-9, "sample grid {j}");
        worst = worst.max((p.series.x_m[j] - (tr.x[j] - x0)).abs());
        assert!(
            (p.series.energy_j[j] - tr.quad[j][0]).abs() <= E_REL_TOL * tr.quad[j][0].max(1e-3),
            "energy at sample {j}: {} vs {}",
            p.series.energy_j[j],
            tr.quad[j][0]
        );
    }
    assert!(worst < X_TOL_M, "x differs by {worst} m");

    // The finish: the same crossing rule on the uninterrupted samples.
    let d = p.distance_m;
    let i = (1..tr.t.len())
        .find(|&i| tr.x[i] - x0 >= d)
        .expect("the long run crosses the finish");
    let (xa, xb) = (tr.x[i - 1] - x0, tr.x[i] - x0);
    let s = (d - xa) / (xb - xa);
    let t_end = tr.t[i - 1] + s * (tr.t[i] - tr.t[i - 1]);
    let e_end = tr.quad[i - 1][0] + s * (tr.quad[i][0] - tr.quad[i - 1][0]);
    let ee_end = tr.quad[i - 1][1] + s * (tr.quad[i][1] - tr.quad[i - 1][1]);
    assert!(
        (p.total_time_s - t_end).abs() < T_TOL_S,
        "time {} vs {t_end}",
        p.total_time_s
    );
    assert!((p.energy_j - e_end).abs() < E_REL_TOL * e_end, "energy");
    assert!(
        (p.electrical_energy_j - ee_end).abs() < E_REL_TOL * ee_end,
        "electrical energy"
    );
    // The phases add up.
    let sum_e: f64 = p.phases.iter().map(|ph| ph.energy_j).sum();
    let sum_d: f64 = p.phases.iter().map(|ph| ph.distance_m).sum();
    assert!((sum_e - p.energy_j).abs() < 1e-9 * p.energy_j);
    assert!((sum_d - d).abs() < 1e-9);
    assert_eq!(p.phases[0].end_time_s, p.phases[1].start_time_s);
    assert!(p.phases[0].distance_m >= phases[0].distance_m);
}

#[test]
fn theta1_is_continuous_across_a_change_of_frequency() {
    let f = fish();
    let amp = 30.0;
    let (f0, f1) = (1.5, 3.0);
    let phases = [
        Phase {
            distance_m: 0.2,
            frequency_hz: f0,
        },
        Phase {
            distance_m: 0.3,
            frequency_hz: f1,
        },
    ];
    let p = run_protocol(
        &f,
        amp,
        &phases,
        &[0.02, 0.035],
        &ProtocolOptions::default(),
    )
    .expect("protocol");
    let ts = p.phases[0].end_time_s;
    let n0 = p.phases[0].periods;
    assert!(
        (ts - n0 as f64 / f0).abs() < 1e-9,
        "switch at a period boundary"
    );
    let a = amp.to_radians();

    // The gait commands on either side of the switch: the stroke of phase 0's last chunk at
    // its end and the stroke of phase 1's first chunk at its start (phase0 = cycles so far).
    let base = |fr: f64| FishFile::stroke(&gait(&f, amp, fr));
    let left = Stroke {
        phase0: (n0 - 1) as f64,
        ..base(f0)
    }
    .at(1.0 / f0);
    let right = Stroke {
        phase0: n0 as f64,
        ..base(f1)
    }
    .at(0.0);
    assert!(
        (left.angle - right.angle).abs() < 1e-12,
        "{left:?} {right:?}"
    );
    // Just around the switch, on a fine grid.
    for k in 1..=20 {
        let h = k as f64 * 1e-5;
        let before = Stroke {
            phase0: (n0 - 1) as f64,
            ..base(f0)
        }
        .at(1.0 / f0 - h)
        .angle;
        let after = Stroke {
            phase0: n0 as f64,
            ..base(f1)
        }
        .at(h)
        .angle;
        assert!((after - before).abs() <= a * TAU * f1 * 2.0 * h * 1.0001);
    }

    // The simulated θ₁ follows A sin(2π φ(t)) with φ continuous and piecewise linear.
    let spc = 60.0;
    let mut jumps = 0.0f64;
    let n = p.series.t_s.len();
    for j in 0..n - 1 {
        let t = p.series.t_s[j];
        let phi = if t <= ts + 1e-12 {
            f0 * t
        } else {
            n0 as f64 + f1 * (t - ts)
        };
        let want = a * (TAU * phi).sin();
        assert!(
            (p.series.theta1_rad[j] - want).abs() < 1e-9,
            "θ1 at t = {t}: {} vs {want}",
            p.series.theta1_rad[j]
        );
        if j > 0 && (p.series.t_s[j] - ts).abs() < 0.2 {
            jumps = jumps.max((p.series.theta1_rad[j] - p.series.theta1_rad[j - 1]).abs());
        }
    }
    // No sample-to-sample step near the switch exceeds the larger stroke rate × the larger
    // sample interval.
    assert!(
        jumps <= a * TAU * f1 / (spc * f0.min(f1)) * 1.0001,
        "{jumps}"
    );
    // The free length switches with the phase.
    let j = p
        .series
        .t_s
        .iter()
        .position(|&t| t > ts + 1e-9)
        .expect("samples after the switch");
    assert_eq!(p.series.free_length_m[j - 1], 0.02);
    assert_eq!(p.series.free_length_m[j], 0.035);
}

#[test]
fn rule_picks_the_maximum_of_a_delta_bounded_by_one() {
    let f = fish();
    let grid: Vec<f64> = (0..5).map(|k| 0.005 + 0.01 * k as f64).collect();
    for freq in [1.5, 3.5] {
        let r = stiffness_rule(&f, 30.0, freq, &grid, 0.5, 8.0).expect("rule");
        assert_eq!(r.rows.len(), grid.len());
        assert!(
            grid.contains(&r.l_ss_m),
            "L_ss {} not on the grid",
            r.l_ss_m
        );
        assert_eq!(r.rows[r.best].ls_m, r.l_ss_m);
        let ok: Vec<_> = r.rows.iter().filter(|x| x.error.is_none()).collect();
        assert!(!ok.is_empty());
        let dmax = ok.iter().map(|x| x.delta).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(r.best_row().delta, dmax);
        let vmax = ok.iter().map(|x| x.speed_m_s).fold(0.0, f64::max);
        let cmin = ok
            .iter()
            .map(|x| x.cot_j_per_m_kg)
            .fold(f64::INFINITY, f64::min);
        assert_eq!((r.v_max_m_s, r.cot_min_j_per_m_kg), (vmax, cmin));
        for x in &ok {
            assert!(x.delta <= 1.0 + 1e-12, "δ = {} at {}", x.delta, x.ls_m);
            // Eq. (4.47) by hand.
            let d = 0.5 * x.speed_m_s / vmax + 0.5 * cmin / x.cot_j_per_m_kg;
            assert!((x.delta - d).abs() < 1e-12);
            let both = x.speed_m_s == vmax && x.cot_j_per_m_kg == cmin;
            assert_eq!(
                (x.delta - 1.0).abs() < 1e-12,
                both,
                "δ = 1 exactly when the same L_s is fastest and cheapest (f = {freq}, L_s = {})",
                x.ls_m
            );
        }
    }
    // Bad weight and off-range free lengths name the field.
    let e = stiffness_rule(&f, 30.0, 2.0, &grid, 1.5, 8.0).expect_err("c1 > 1");
    assert!(e.to_string().contains("c1"), "{e}");
    let e = stiffness_rule(&f, 30.0, 2.0, &[0.06], 0.5, 8.0).expect_err("L_s > max");
    assert!(e.to_string().contains("ls_grid_m[0]"), "{e}");
}

#[test]
fn rule_does_not_depend_on_the_thread_count() {
    let f = fish();
    let grid: Vec<f64> = (0..4).map(|k| 0.01 + 0.01 * k as f64).collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| stiffness_rule(&f, 30.0, 2.5, &grid, 0.5, 4.0).expect("rule"))
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.best, b.best);
    for (x, y) in a.rows.iter().zip(&b.rows) {
        assert_eq!(x.speed_m_s.to_bits(), y.speed_m_s.to_bits());
        assert_eq!(x.cot_j_per_m_kg.to_bits(), y.cot_j_per_m_kg.to_bits());
        assert_eq!(x.delta.to_bits(), y.delta.to_bits());
    }
}

#[test]
fn a_phase_that_cannot_reach_its_distance_stops_with_an_error() {
    let f = fish();
    let phases = [Phase {
        distance_m: 5.0,
        frequency_hz: 2.0,
    }];
    let opts = ProtocolOptions {
        time_limit_s: 2.0,
        ..ProtocolOptions::default()
    };
    let e = run_protocol(&f, 30.0, &phases, &[0.025], &opts).expect_err("time limit");
    let msg = e.to_string();
    assert!(
        msg.contains("phase[0].distance_m") && msg.contains("2 s"),
        "{msg}"
    );
    let e = run_protocol(
        &f,
        30.0,
        &phases,
        &[0.025, 0.03],
        &ProtocolOptions::default(),
    )
    .expect_err("lengths");
    assert!(e.to_string().contains("free_length_per_phase_m"), "{e}");
}
