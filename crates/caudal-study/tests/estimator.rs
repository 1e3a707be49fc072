//! One estimator for simulated and measured swims: a simulated run summarised directly (the
//! `caudal simulate` path) and the same run written as a synthetic Motive take and power log and
//! analysed from the files (the `caudal analyze` path) give the same metrics within their
//! uncertainty, so that `caudal compare` sees model error only.

use caudal_lab::analysis::{AnalysisSettings, Metrics};
use caudal_robots::{load_robot, GaitSpec, Robot};
use caudal_study::experiment::{analyze_run, discover};
use caudal_study::pool::{synthesize_run, write_run, PoolNoise, PoolOptions};
use caudal_study::{run_robot, Case};
use std::path::{Path, PathBuf};

fn robot_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml")
}

fn robot() -> Robot {
    load_robot(&robot_path()).expect("robot")
}

fn case(robot: &Robot, bias_deg: f64, samples_per_cycle: usize) -> Case {
    Case {
        gait: GaitSpec {
            amplitude_deg: 30.0,
            frequency_hz: 1.5,
            phase_lag_deg: 30.0,
            bias_deg,
            ..robot.gait().clone()
        },
        thrust_test: false,
        current_m_s: None,
        joint_model: None,
        duration_s: Some(16.0),
        rtol: None,
        samples_per_cycle: Some(samples_per_cycle),
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "caudal-estimator-test-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// Simulated (directly) and measured (from the files) metrics of one run.
fn both_paths(bias_deg: f64, noise: PoolNoise, name: &str) -> (Metrics, Metrics) {
    let robot = robot();
    let opts = PoolOptions {
        noise,
        loadcell_rate_hz: None,
        ..PoolOptions::default()
    };
    let c = case(&robot, bias_deg, opts.samples_per_cycle);
    let direct = run_robot(&robot, &c)
        .expect("simulation")
        .summary
        .measured();
    let run = synthesize_run(&robot, &c, &opts).expect("synthetic run");
    let dir = scratch(name);
    write_run(&run, &robot_path(), &dir).expect("run files");
    let found = discover(&dir, None).expect("the run's files");
    assert_eq!(found.runs.len(), 1);
    let measured = analyze_run(&found.runs[0], &AnalysisSettings::default()).expect("analysis");
    let _ = std::fs::remove_dir_all(&dir);
    (direct, measured)
}

/// Every quantity both sides have agrees within the sum of their uncertainties; returns the
/// quantities compared.
fn assert_agree(direct: &Metrics, measured: &Metrics, what: &str) -> Vec<&'static str> {
    let mut compared = Vec::new();
    for ((key, d), (_, m)) in direct.entries().into_iter().zip(measured.entries()) {
        let (Some(d), Some(m)) = (d, m) else {
            continue;
        };
        let tol = d.uncertainty + m.uncertainty;
        assert!(
            (d.value - m.value).abs() <= tol,
            "{what}: {key}: simulated {} ± {} vs measured {} ± {}",
            d.value,
            d.uncertainty,
            m.value,
            m.uncertainty
        );
        compared.push(key);
    }
    compared
}

#[test]
fn a_simulation_and_its_synthetic_take_give_the_same_metrics() {
    // A 30° bias turns at ~4 °/s, well clear of the noisy take's yaw-rate uncertainty (the
    // model's yaw rate is not monotonic in the bias: ~0.8 °/s at 10°, −0.5 °/s at 20°; the
    // deflected tail's quadratic cross-flow drag outgrows the sideways part of its thrust).
    for (bias, name) in [(0.0, "straight"), (30.0, "turning")] {
        for (noise, label) in [
            (PoolNoise::none(), "noise-free"),
            (PoolNoise::default(), "noisy"),
        ] {
            let what = format!("{name}, {label}");
            let (direct, measured) = both_paths(bias, noise, &format!("{name}-{label}"));
            let compared = assert_agree(&direct, &measured, &what);
            for key in [
                "frequency_hz",
                "speed_m_s",
                "yaw_rate_deg_s",
                "fin_tip_amplitude_m",
                "mean_power_w",
                "cot",
                "stride_length_m",
            ] {
                assert!(compared.contains(&key), "{what}: {key} not on both sides");
            }
            // A turn has a radius on both sides; straight swimming on neither.
            assert_eq!(
                direct.turning_radius_m.is_some(),
                bias != 0.0,
                "{what}: simulated radius {:?}",
                direct.turning_radius_m
            );
            assert_eq!(
                measured.turning_radius_m.is_some(),
                bias != 0.0,
                "{what}: measured radius {:?} ({:?})",
                measured.turning_radius_m,
                measured.notes
            );
        }
    }
}

#[test]
fn the_simulated_summary_has_the_estimators_window_and_uncertainties() {
    let robot = robot();
    let out = run_robot(&robot, &case(&robot, 10.0, 40)).expect("simulation");
    let s = &out.summary;
    let e = &s.estimates;
    // The window is a whole number of gait periods inside the run, at least 3 cycles.
    let cycles = (s.window.1 - s.window.0) * s.frequency;
    assert!((cycles - cycles.round()).abs() < 1e-6, "{cycles}");
    assert_eq!(cycles.round() as usize, s.cycles_averaged);
    assert!(s.cycles_averaged >= 3 && s.window.1 <= 16.0 + 1e-9);
    // Each figure is the estimate's value; uncertainties are finite and small for a
    // noise-free simulation in its steady window.
    assert_eq!(s.speed, e.speed.value);
    assert!(e.speed.uncertainty.is_finite() && e.speed.uncertainty < 0.05 * s.speed);
    let r = e.turning_radius.expect("a radius with 10° of bias");
    assert_eq!(Some(r.value), s.turning_radius);
    assert!(r.uncertainty < 0.1 * r.value, "{r:?}");
    // The named keys are the summary's figures.
    let entries = s.entries();
    let get = |k: &str| entries.iter().find(|(n, _)| *n == k).expect(k).1.as_f64();
    assert_eq!(get("speed_m_s"), s.speed);
    assert_eq!(get("yaw_rate_deg_s"), s.yaw_rate.to_degrees());
    assert_eq!(get("cycles_averaged"), s.cycles_averaged as f64);
    assert_eq!(get("turning_radius_bl"), r.value / s.body_length);
}
