//! The synthetic pool-data generator: files read back to what it held, noise-free data equal
//! the simulation, separate time bases, determinism.

use caudal_lab::detect::{read_recording, Format};
use caudal_lab::motive::{LengthUnit, MotiveWriteOptions, RotationType, UpAxis};
use caudal_lab::{MotionTake, Recording};
use caudal_robots::{load_robot, GaitSpec, Robot};
use caudal_study::pool::{
    fin_tip_lateral, synthesize_run, write_run, PoolNoise, PoolOptions, PoolRun, RunConditions,
};
use caudal_study::{run_robot, Case};
use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

fn robot_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml")
}

fn robot() -> Robot {
    load_robot(&robot_path()).expect("robot")
}

fn case(robot: &Robot, bias_deg: f64, duration_s: f64, thrust_test: bool) -> Case {
    Case {
        gait: GaitSpec {
            amplitude_deg: 30.0,
            frequency_hz: 1.5,
            phase_lag_deg: 30.0,
            bias_deg,
            ..robot.gait().clone()
        },
        thrust_test,
        current_m_s: None,
        joint_model: None,
        duration_s: Some(duration_s),
        rtol: None,
        atol: None,
        samples_per_cycle: None,
    }
}

/// A fresh folder under the system's temporary folder.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("caudal-pool-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

/// Same NaN pattern, values within `tol` (angles compared on the circle when `angle`).
fn assert_series(what: &str, got: &[f64], want: &[f64], tol: f64, angle: bool) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.is_nan(), w.is_nan(), "{what}[{k}]: dropout {g} vs {w}");
        if w.is_finite() {
            let d = if angle {
                angle_diff(*g, *w)
            } else {
                (g - w).abs()
            };
            assert!(d <= tol, "{what}[{k}]: {g} vs {w}");
        }
    }
}

fn read_take(path: &Path) -> MotionTake {
    match read_recording(path, None).expect("take reads") {
        (Format::Motive, Recording::Motion(m)) => m,
        (f, _) => panic!("{}: read as {f:?}, not a Motive take", path.display()),
    }
}

fn assert_take(got: &MotionTake, want: &MotionTake, tol_m: f64) {
    for w in &want.bodies {
        let g = got
            .bodies
            .iter()
            .find(|b| b.name == w.name)
            .unwrap_or_else(|| panic!("rigid body {} missing", w.name));
        assert_series("body t", &g.t, &w.t, 1e-6, false);
        assert_series(&format!("{} x", w.name), &g.x, &w.x, tol_m, false);
        assert_series(&format!("{} y", w.name), &g.y, &w.y, tol_m, false);
        assert_series(&format!("{} yaw", w.name), &g.yaw, &w.yaw, 1e-6, true);
    }
    for w in &want.markers {
        let g = got
            .markers
            .iter()
            .find(|m| m.name == w.name)
            .unwrap_or_else(|| {
                panic!(
                    "marker {} missing (have {:?})",
                    w.name,
                    got.markers.iter().map(|m| &m.name).collect::<Vec<_>>()
                )
            });
        assert_series("marker t", &g.t, &w.t, 1e-6, false);
        assert_series(&format!("{} x", w.name), &g.x, &w.x, tol_m, false);
        assert_series(&format!("{} y", w.name), &g.y, &w.y, tol_m, false);
    }
}

fn noisy_options() -> PoolOptions {
    PoolOptions {
        origin: [-1.5, 0.4, 20.0],
        noise: PoolNoise {
            gaps: vec![(1.0, 0.25)],
            dropout_fraction: 0.05,
            seed: 7,
            ..PoolNoise::default()
        },
        ..PoolOptions::default()
    }
}

#[test]
fn written_files_read_back_to_what_the_generator_held() {
    let robot = robot();
    let c = case(&robot, 0.0, 3.0, false);
    let variants = [
        ("default", MotiveWriteOptions::default()),
        (
            "euler-m",
            MotiveWriteOptions {
                rotation: RotationType::Euler(caudal_lab::motive::EulerOrder::XYZ),
                length_unit: LengthUnit::Meters,
                up_axis: UpAxis::Y,
                take_name: "euler".into(),
                height_m: 0.1,
            },
        ),
        (
            "z-up-cm",
            MotiveWriteOptions {
                up_axis: UpAxis::Z,
                length_unit: LengthUnit::Centimeters,
                ..MotiveWriteOptions::default()
            },
        ),
    ];
    for (name, motive) in variants {
        let opts = PoolOptions {
            motive,
            ..noisy_options()
        };
        let run = synthesize_run(&robot, &c, &opts).expect("synthesize");
        let dir = scratch(name);
        write_run(&run, &robot_path(), &dir).expect("write");

        // Dropouts: single frames and the gap, in every track during the gap.
        let head = &run.take.bodies[0];
        let dropped = head.x.iter().filter(|v| v.is_nan()).count();
        let in_gap = head.t.iter().filter(|&&t| (1.0..1.25).contains(&t)).count();
        assert!(
            in_gap >= 29 && dropped > in_gap,
            "{dropped} dropped, {in_gap} in the gap"
        );
        for m in &run.take.markers {
            for (t, x) in m.t.iter().zip(&m.x) {
                if (1.0..1.25).contains(t) {
                    assert!(x.is_nan());
                }
            }
        }

        let take = read_take(&dir.join("take.csv"));
        assert!((take.frame_rate_hz - 120.0).abs() < 1e-9);
        assert_take(&take, &run.take, 2e-6);

        match read_recording(&dir.join("power.csv"), None).expect("power reads") {
            (Format::Power, Recording::Power(p)) => {
                assert_series("power t", &p.t, &run.power.t, 1e-12, false);
                assert_eq!(p.motors.len(), run.power.motors.len());
                for (g, w) in p.motors.iter().zip(&run.power.motors) {
                    assert_eq!(g.name, w.name);
                    assert_series("voltage", &g.voltage_v, &w.voltage_v, 1e-12, false);
                    assert_series("current", &g.current_a, &w.current_a, 1e-12, false);
                }
            }
            (f, _) => panic!("power.csv read as {f:?}"),
        }
        let force = run.force.as_ref().expect("load cell");
        match read_recording(&dir.join("loadcell.csv"), None).expect("load cell reads") {
            (Format::LoadCell, Recording::Force(f)) => {
                assert_eq!(f.lever_ratio, force.lever_ratio);
                assert_series("force t", &f.t, &force.t, 1e-12, false);
                assert_series("force", &f.force_n, &force.force_n, 1e-12, false);
            }
            (f, _) => panic!("loadcell.csv read as {f:?}"),
        }

        let cond = RunConditions::load(&dir.join("run.toml")).expect("run.toml");
        assert_eq!(
            std::fs::canonicalize(&cond.robot).expect("robot path resolves"),
            std::fs::canonicalize(robot_path()).unwrap()
        );
        let mut want = run.conditions.clone();
        want.robot = cond.robot.clone();
        want.files.take = dir.join("take.csv");
        want.files.power = Some(dir.join("power.csv"));
        want.files.loadcell = Some(dir.join("loadcell.csv"));
        assert_eq!(cond, want);
        assert_eq!(cond.case(&robot).gait, c.gait);
        let truth = std::fs::read_to_string(dir.join("truth.json")).expect("truth.json");
        assert!(truth.contains("\"synthetic\": true") && truth.contains("\"speed_m_s\": "));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

fn clean_options() -> PoolOptions {
    PoolOptions {
        // 80 samples per 1/1.5 Hz period: the 120 Hz frames fall on simulation samples.
        samples_per_cycle: 80,
        noise: PoolNoise::none(),
        quantize: false,
        ..PoolOptions::default()
    }
}

#[test]
fn noise_free_take_is_the_simulated_trajectory() {
    let robot = robot();
    for bias in [0.0, 45.0] {
        let c = case(&robot, bias, 3.0, false);
        let opts = clean_options();
        let run = synthesize_run(&robot, &c, &opts).expect("synthesize");
        let sim = run_robot(
            &robot,
            &Case {
                samples_per_cycle: Some(80),
                ..c.clone()
            },
        )
        .expect("simulate");
        let tr = &sim.trajectory;
        let head = &run.take.bodies[0];
        assert_eq!(head.name, "head");
        assert_eq!(head.t.len(), tr.t.len());
        // Frame times are k / 120 Hz rounded to 1 ns, so values may differ from the samples by
        // up to (rate × 0.5 ns).
        for k in 0..tr.t.len() {
            assert!((head.t[k] - tr.t[k]).abs() < 1e-9);
            assert!((head.x[k] - tr.x[k]).abs() < 1e-8, "x[{k}]");
            assert!((head.y[k] - tr.y[k]).abs() < 1e-8, "y[{k}]");
            assert!(angle_diff(head.yaw[k], tr.yaw[k]) < 1e-8, "yaw[{k}]");
            assert!(head.yaw[k] > -PI && head.yaw[k] <= PI);
        }
        let lat = fin_tip_lateral(&run.take).expect("fin tip");
        assert_eq!(lat.y.len(), tr.t.len());
        for k in 0..tr.t.len() {
            assert!((lat.y[k] - tr.tip_lateral[k]).abs() < 1e-8, "tip[{k}]");
        }
        // Truth is the simulator's summary.
        assert_eq!(run.truth.speed_m_s, sim.summary.speed);
        assert_eq!(run.truth.yaw_rate_deg_s, sim.summary.yaw_rate.to_degrees());
        assert_eq!(run.truth.mean_power_w, sim.summary.electrical_power);
        assert!(run.truth.thrust_n.is_some_and(|f| f > 0.0));
        // The per-motor split adds up to the simulator's electrical power.
        assert!(
            run.truth.power_split_error < 0.02,
            "{}",
            run.truth.power_split_error
        );
        let total = run.power.total_power_w();
        let n = total.len();
        let mean = total[n / 2..].iter().sum::<f64>() / (n - n / 2) as f64;
        assert!(
            (mean / run.truth.mean_power_w - 1.0).abs() < 0.05,
            "power log mean {mean} vs {}",
            run.truth.mean_power_w
        );
    }
}

#[test]
fn thrust_rig_take_has_a_still_head_and_the_rig_force() {
    let robot = robot();
    let c = case(&robot, 0.0, 3.0, true);
    let run = synthesize_run(&robot, &c, &clean_options()).expect("synthesize");
    let head = &run.take.bodies[0];
    assert!(head.x.iter().chain(&head.y).all(|v| v.abs() < 1e-9));
    let f = run.force.as_ref().expect("force");
    let thrust = run.truth.thrust_n.expect("thrust");
    let tail: Vec<f64> = f.thrust_n()[f.t.len() / 2..].to_vec();
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!((mean / thrust - 1.0).abs() < 0.05, "{mean} vs {thrust}");
    assert!(run.truth.turning_radius_m.is_none());
    let dir = scratch("rig");
    write_run(&run, &robot_path(), &dir).expect("write");
    assert!(dir.join("fin_tip_lateral.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn power_log_has_its_own_time_base() {
    let robot = robot();
    let c = case(&robot, 0.0, 3.0, false);
    let opts = PoolOptions::default();
    let run = synthesize_run(&robot, &c, &opts).expect("synthesize");
    let (pt, tt) = (&run.power.t, &run.take.bodies[0].t);
    assert_eq!(pt[0], opts.power_start_offset_s);
    assert_eq!(tt[0], 0.0);
    assert!((pt[1] - pt[0] - 1.0 / opts.power_rate_hz).abs() < 1e-9);
    assert!((tt[1] - tt[0] - 1.0 / opts.tracking_rate_hz).abs() < 1e-9);
    assert_ne!(pt.len(), tt.len());
    // One channel per actuated joint of the tadpole (bias + 3 undulating).
    assert_eq!(run.power.motors.len(), 4);
    let f = run.force.as_ref().expect("force");
    assert!((f.t[1] - f.t[0] - 1.0 / 200.0).abs() < 1e-9);
}

fn files(run: &PoolRun, name: &str) -> Vec<(String, Vec<u8>)> {
    let dir = scratch(name);
    write_run(run, &robot_path(), &dir).expect("write");
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| {
            let e = e.expect("entry");
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).expect("read"),
            )
        })
        .collect();
    out.sort();
    let _ = std::fs::remove_dir_all(&dir);
    out
}

#[test]
fn same_seed_same_files_other_seed_other_noise() {
    let robot = robot();
    let c = case(&robot, 0.0, 3.0, false);
    let opts = noisy_options();
    let a = synthesize_run(&robot, &c, &opts).expect("a");
    let b = synthesize_run(&robot, &c, &opts).expect("b");
    // (Debug text, since NaN dropouts are not equal to themselves.)
    assert_eq!(format!("{:?}", a.take), format!("{:?}", b.take));
    assert_eq!(format!("{:?}", a.power), format!("{:?}", b.power));
    assert_eq!(format!("{:?}", a.force), format!("{:?}", b.force));
    assert_eq!(files(&a, "det-a"), files(&b, "det-b"));
    let mut other = opts.clone();
    other.noise.seed = 8;
    let o = synthesize_run(&robot, &c, &other).expect("other");
    assert_ne!(a.take.bodies[0].x, o.take.bodies[0].x);
    assert_ne!(a.power.motors[0].current_a, o.power.motors[0].current_a);
    // The truth does not depend on the noise.
    assert_eq!(a.truth.speed_m_s, o.truth.speed_m_s);
}

/// The analysis of `caudal-lab` recovers the simulator's values from the written files.
#[test]
fn analysis_recovers_the_truth() {
    use caudal_lab::analysis::{analyze, AnalysisSettings};
    use caudal_lab::Estimate;
    let robot = robot();
    let runs = [
        ("straight", 0.0, 10.0, 1, MotiveWriteOptions::default()),
        (
            "turn",
            45.0,
            16.0,
            2,
            MotiveWriteOptions {
                rotation: RotationType::Euler(caudal_lab::motive::EulerOrder::XYZ),
                length_unit: LengthUnit::Meters,
                ..MotiveWriteOptions::default()
            },
        ),
    ];
    for (name, bias, duration, seed, motive) in runs {
        let opts = PoolOptions {
            motive,
            origin: [-2.0, 0.5, 10.0],
            noise: PoolNoise {
                seed,
                gaps: vec![(6.0, 0.4)],
                ..PoolNoise::default()
            },
            ..PoolOptions::default()
        };
        let run = synthesize_run(&robot, &case(&robot, bias, duration, false), &opts)
            .expect("synthesize");
        let dir = scratch(&format!("analysis-{name}"));
        write_run(&run, &robot_path(), &dir).expect("write");
        let take = read_take(&dir.join("take.csv"));
        let force = match read_recording(&dir.join("loadcell.csv"), None).expect("force") {
            (_, Recording::Force(f)) => f,
            _ => panic!("loadcell.csv"),
        };
        let power = match read_recording(&dir.join("power.csv"), None).expect("power") {
            (_, Recording::Power(p)) => p,
            _ => panic!("power.csv"),
        };
        let _ = std::fs::remove_dir_all(&dir);
        let settings = AnalysisSettings {
            body: Some("head".into()),
            fin_marker: Some("fin_tip".into()),
            mass_kg: Some(run.conditions.mass_kg),
            body_length_m: Some(run.conditions.body_length_m),
            ..AnalysisSettings::default()
        };
        let m = analyze(Some(&take), Some(&force), Some(&power), &settings).expect("analyze");
        let t = &run.truth;
        let show = |q: &str, e: Option<Estimate>, truth: f64| {
            let e = e.unwrap_or_else(|| panic!("{name}: no {q}"));
            println!(
                "{name:8} {q:20} {:>12.5} ± {:<10.5} truth {:>12.5}  (|diff| {:.5}, {} samples)",
                e.value,
                e.uncertainty,
                truth,
                (e.value - truth).abs(),
                e.samples
            );
            e
        };
        let within = |q: &str, e: Estimate, truth: f64| {
            assert!(
                (e.value - truth).abs() <= e.uncertainty,
                "{name}: {q} = {} ± {} misses the truth {truth}",
                e.value,
                e.uncertainty
            );
        };
        let f = show("frequency_hz", m.frequency_hz, t.frequency_hz);
        let u = show("speed_m_s", m.speed_m_s, t.speed_m_s);
        let w = show("yaw_rate_deg_s", m.yaw_rate_deg_s, t.yaw_rate_deg_s);
        let p = show("mean_power_w", m.mean_power_w, t.mean_power_w);
        let a = show(
            "fin_tip_amplitude_m",
            m.fin_tip_amplitude_m,
            t.fin_tip_amplitude_m,
        );
        let th = show("thrust_n", m.thrust_n, t.thrust_n.expect("thrust"));
        within("frequency_hz", f, t.frequency_hz);
        within("speed_m_s", u, t.speed_m_s);
        within("yaw_rate_deg_s", w, t.yaw_rate_deg_s);
        within("mean_power_w", p, t.mean_power_w);
        within("thrust_n", th, t.thrust_n.expect("thrust"));
        // The simulator's amplitude is half the peak-to-peak of the raw series over its whole
        // window, the analysis's the mean of per-cycle Fourier fits: close, not identical.
        assert!(
            (a.value / t.fin_tip_amplitude_m - 1.0).abs() < 0.03,
            "{name}: fin-tip amplitude {} vs {}",
            a.value,
            t.fin_tip_amplitude_m
        );
        match t.turning_radius_m {
            Some(r) => {
                let e = show("turning_radius_m", m.turning_radius_m, r);
                within("turning_radius_m", e, r);
            }
            None => assert!(
                m.turning_radius_m.is_none(),
                "{name}: straight has a radius"
            ),
        }
        for n in &m.notes {
            println!("{name:8} note: {n}");
        }
    }
}
