//! `caudal analyze`, `compare`, `report` and `identify` on the shipped synthetic pool data
//! (data/examples/pool): the metrics recover the generator's truth within their stated
//! uncertainty, the comparison with the same simulation agrees, the report is one
//! self-contained file, and a malformed file is refused with its line and column.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn caudal(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_caudal"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("run caudal")
}

fn json_of(out: &std::process::Output) -> Value {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON document on stdout")
}

fn truth(run: &str) -> Value {
    let p = root()
        .join("data/examples/pool")
        .join(run)
        .join("truth.json");
    serde_json::from_str(&std::fs::read_to_string(p).expect("truth.json")).expect("json")
}

fn within(m: &Value, key: &str, truth: f64) {
    let v = m[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {m}"));
    let u = m[format!("{key}_uncertainty")]
        .as_f64()
        .expect("uncertainty");
    assert!(
        (v - truth).abs() <= u,
        "{key}: {v} ± {u} does not cover the truth {truth}"
    );
    assert!(
        u < 0.2 * truth.abs(),
        "{key}: uncertainty {u} is not useful"
    );
}

#[test]
fn analyze_recovers_the_generators_speed_radius_and_power() {
    let turn = json_of(&caudal(&["analyze", "data/examples/pool/turn", "--json"]));
    let t = truth("turn");
    within(&turn, "speed_m_s", t["speed_m_s"].as_f64().expect("v"));
    within(
        &turn,
        "yaw_rate_deg_s",
        t["yaw_rate_deg_s"].as_f64().expect("w"),
    );
    within(
        &turn,
        "turning_radius_m",
        t["turning_radius_m"].as_f64().expect("r"),
    );
    within(
        &turn,
        "mean_power_w",
        t["mean_power_w"].as_f64().expect("p"),
    );
    within(&turn, "thrust_n", t["thrust_n"].as_f64().expect("f"));
    assert!(turn["cot"].is_number() && turn["cot_j_per_m_kg"].is_number());

    let straight = json_of(&caudal(&[
        "analyze",
        "data/examples/pool/straight",
        "--json",
    ]));
    let s = truth("straight");
    within(&straight, "speed_m_s", s["speed_m_s"].as_f64().expect("v"));
    within(
        &straight,
        "mean_power_w",
        s["mean_power_w"].as_f64().expect("p"),
    );
    assert!(
        straight["turning_radius_m"].is_null(),
        "straight has no radius"
    );
}

#[test]
fn a_folder_of_repeats_gives_each_run_and_their_combination() {
    let r = json_of(&caudal(&[
        "analyze",
        "data/examples/pool/repeats",
        "--json",
    ]));
    let runs = r["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 3);
    let speeds: Vec<f64> = runs
        .iter()
        .map(|x| x["speed_m_s"].as_f64().expect("speed"))
        .collect();
    let mean = speeds.iter().sum::<f64>() / 3.0;
    let v = r["speed_m_s"].as_f64().expect("combined");
    assert!(
        (v - mean).abs() < 1e-12,
        "combined speed is the mean of the runs"
    );
    let spread = speeds.iter().cloned().fold(f64::MIN, f64::max)
        - speeds.iter().cloned().fold(f64::MAX, f64::min);
    assert!(r["speed_m_s_uncertainty"].as_f64().expect("u") >= 0.5 * spread);
    within(
        &r,
        "speed_m_s",
        truth("repeats/run-1")["speed_m_s"].as_f64().expect("v"),
    );
}

#[test]
fn compare_with_the_generating_robot_agrees_within_the_uncertainty() {
    let dir = tempdir("compare");
    let out = caudal(&[
        "compare",
        "data/examples/pool/turn",
        "--json",
        "--out",
        dir.to_str().expect("utf8"),
    ]);
    let c = json_of(&out);
    let q = c["runs"][0]["quantities"].as_array().expect("quantities");
    for key in ["speed_m_s", "turning_radius_m", "mean_power_w", "thrust_n"] {
        let row = q
            .iter()
            .find(|r| r["quantity"] == key)
            .unwrap_or_else(|| panic!("{key} not compared"));
        let e = row["experiment"].as_f64().expect("e");
        let u = row["experiment_uncertainty"].as_f64().expect("u");
        let s = row["simulation"].as_f64().expect("s");
        // The generator sampled its simulation at 120 points per cycle, compare at the robot
        // file's rate: the two simulations differ by their integration tolerance (< 1 %).
        assert!(
            (s - e).abs() <= u + 0.01 * e.abs(),
            "{key}: simulation {s} vs {e} ± {u}"
        );
        let pct = row["error_pct"].as_f64().expect("pct");
        assert!((pct - 100.0 * (s - e) / e.abs()).abs() < 1e-9);
    }
    assert!(dir.join("comparison.csv").is_file());
    assert!(dir.join("comparison.parquet").is_file());
    let svgs = std::fs::read_dir(&dir)
        .expect("dir")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "svg"))
        })
        .count();
    assert!(svgs >= 3, "overlay plots of speed, fin tip, thrust, power");
}

#[test]
fn report_is_one_self_contained_html_file() {
    let dir = tempdir("report");
    let html = dir.join("report.html");
    let out = caudal(&[
        "report",
        "robots/tadpole-n3.toml",
        "--runs",
        "data/examples/pool/straight",
        "--identify",
        "studies/identify-pool.toml",
        "--out",
        html.to_str().expect("utf8"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let h = std::fs::read_to_string(&html).expect("html");
    for part in [
        "<h2>Parameters</h2>",
        "<h2>Simulation</h2>",
        "<h2>Identified coefficients</h2>",
        "<h2>Pool runs against simulation</h2>",
        "fin.drag_coefficient",
        "<svg",
    ] {
        assert!(h.contains(part), "report lacks {part}");
    }
    assert!(!h.contains("<script") && !h.contains("src=\"http"));
}

#[test]
fn identify_reads_motive_takes_and_recovers_the_generators_coefficients() {
    let r = json_of(&caudal(&[
        "identify",
        "studies/identify-pool.toml",
        "--json",
    ]));
    let cdf = r["best"]["fin.drag_coefficient"].as_f64().expect("cdf");
    let cmf = r["best"]["fin.added_mass_coefficient"]
        .as_f64()
        .expect("cmf");
    // Generated with C_df = 1.6, C_mf = 0.12 (data/examples/pool/README.md); the grid steps
    // are 0.1 and 0.02.
    assert!((cdf - 1.6).abs() < 0.1 + 1e-9, "C_df = {cdf}");
    assert!((cmf - 0.12).abs() < 0.02 + 1e-9, "C_mf = {cmf}");
}

#[test]
fn malformed_recording_is_refused_with_line_and_column() {
    let dir = tempdir("bad");
    let f = dir.join("bad.csv");
    std::fs::write(&f, "t_s,force_n\n# lever_ratio = 2\n0.0,1.0\n0.1,abc\n").expect("write");
    let out = caudal(&["analyze", f.to_str().expect("utf8")]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 4") && err.contains("column 2"), "{err}");
    let missing = caudal(&["analyze", "no/such/run"]);
    assert_eq!(missing.status.code(), Some(2));
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("caudal-lab-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("tempdir");
    d
}
