//! `caudal reach` (Fig. 4.8): one JSON object with a row per free length whose amplitudes the
//! five-bar really reaches (rechecked with `caudal_core::mechanism::FiveBar`), the `--out`
//! files, and exit code 2 with a message naming the problem for a wrong robot or a bad flag.

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

/// The stiffness-fish robot file.
const FISH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../robots/stiffness-fish.toml"
);
/// A chain robot (no five-bar).
const TADPOLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/tadpole-n3.toml");
/// The command's default θ1 step and scan limit, degrees.
const THETA_STEP_DEG: f64 = 0.5;
const THETA_MAX_DEG: f64 = 90.0;

fn caudal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_caudal"))
        .args(args)
        .output()
        .expect("the caudal binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Parse stdout as exactly one JSON object and nothing else.
fn one_json_object(stdout: &[u8]) -> Value {
    let s = text(stdout);
    let values: Vec<Value> = serde_json::Deserializer::from_str(&s)
        .into_iter::<Value>()
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("stdout is not pure JSON ({e}):\n{s}"));
    assert_eq!(values.len(), 1, "expected one JSON value on stdout:\n{s}");
    let v = values.into_iter().next().unwrap_or_default();
    assert!(v.is_object(), "not an object: {v}");
    v
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is not a number in {v}"))
}

#[test]
fn json_rows_cover_every_free_length_and_their_amplitudes_are_reachable() {
    let out = caudal(&["reach", FISH, "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v = one_json_object(&out.stdout);
    assert_eq!(v["robot"], "stiffness-fish");
    let rows = v["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 41, "L_s = 5..45 mm every 1 mm");
    let mut min_amp = f64::INFINITY;
    for (i, r) in rows.iter().enumerate() {
        assert!((num(r, "ls_mm") - (5.0 + i as f64)).abs() < 1e-9, "{r}");
        let amp = num(r, "max_amplitude_deg");
        assert!(amp > 0.0 && amp <= THETA_MAX_DEG, "{r}");
        min_amp = min_amp.min(amp);
    }
    assert_eq!(num(&v, "full_range_max_amplitude_deg"), min_amp);

    // Recheck three rows with the library.
    let f = match caudal_robots::load_robot(std::path::Path::new(FISH))
        .expect("robot loads")
        .into_kind::<caudal_robots::FishFile>()
    {
        Ok(f) => f,
        Err(_) => panic!("{FISH} is not a stiffness fish"),
    };
    let mech = f.five_bar();
    let delta = f.mechanism.pivot_offset_m;
    for r in [&rows[0], &rows[20], &rows[40]] {
        let ls = num(r, "ls_mm") * 1e-3;
        let d0 = f.slider().d0(ls);
        assert!((num(r, "d0_mm") - d0 * 1e3).abs() < 1e-6, "{r}");
        let reachable = |theta_deg: f64| {
            let th = theta_deg.to_radians();
            mech.inverse([delta + d0 * th.cos(), d0 * th.sin()]).is_ok()
        };
        let amp = num(r, "max_amplitude_deg");
        // Every grid angle within ±amp is reachable, the ends included.
        assert!(reachable(amp) && reachable(-amp), "{r}");
        let k = (amp / THETA_STEP_DEG).round() as i64;
        for j in -k..=k {
            assert!(reachable(j as f64 * THETA_STEP_DEG), "{r}: θ1 = {j}·step");
        }
        if amp + THETA_STEP_DEG <= THETA_MAX_DEG {
            let beyond = [1.0, 2.0]
                .iter()
                .flat_map(|m| [amp + m * THETA_STEP_DEG, -(amp + m * THETA_STEP_DEG)]);
            assert!(
                beyond.clone().any(|t| !reachable(t)),
                "{r}: every angle up to ±(max + 2·step) is reachable"
            );
            let limit = num(r, "limit_theta_deg");
            assert!(!reachable(limit), "{r}: the limit angle is reachable");
            assert!(
                (limit.abs() - (amp + THETA_STEP_DEG)).abs() < 1e-9,
                "{r}: the limit is not the next grid angle"
            );
            assert!(!r["limit"].as_str().unwrap_or_default().is_empty(), "{r}");
        }
    }
}

/// A fresh empty folder, removed at the end of the test.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or_default();
        let dir = std::env::temp_dir().join(format!(
            "caudal-reach-test-{tag}-{}-{nanos}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).expect("create temp dir");
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn out_writes_the_grid_and_the_plots() {
    let tmp = TempDir::new("out");
    let dir = tmp.0.join("reach");
    let dir_s = dir.to_str().expect("utf-8 temp path");
    let out = caudal(&["reach", FISH, "--ls-step-mm", "10", "--out", dir_s]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for name in [
        "reach.csv",
        "reach_max_amplitude.svg",
        "reach_max_amplitude.png",
        "reach_phi1.svg",
        "reach_phi1.png",
        "reach_phi2.svg",
        "reach_phi2.png",
    ] {
        let p = dir.join(name);
        let len = std::fs::metadata(&p)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            .len();
        assert!(len > 0, "{} is empty", p.display());
    }
    let csv = std::fs::read_to_string(dir.join("reach.csv")).expect("read csv");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("theta1_deg,ls_mm,phi1_deg,phi2_deg,reachable")
    );
    // 5 free lengths × 361 angles; unreachable rows carry NaN angles.
    let body: Vec<&str> = lines.collect();
    assert_eq!(body.len(), 5 * 361);
    assert!(body.iter().any(|l| l.ends_with(",1")));
    assert!(body
        .iter()
        .filter(|l| l.ends_with(",0"))
        .all(|l| l.contains("NaN,NaN")));
    let png = std::fs::read(dir.join("reach_phi1.png")).expect("read png");
    assert!(png.starts_with(b"\x89PNG"));
}

#[test]
fn a_chain_robot_is_refused_with_exit_code_2() {
    let out = caudal(&["reach", TADPOLE]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("stiffness-fish"), "{err}");
}

#[test]
fn bad_flags_are_refused_naming_the_flag() {
    for (flag, value) in [
        ("--ls-step-mm", "0"),
        ("--ls-step-mm", "41"),
        ("--theta-step-deg", "0"),
        ("--theta-max-deg", "200"),
        ("--bias-deg", "nan"),
    ] {
        let out = caudal(&["reach", FISH, flag, value]);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let err = text(&out.stderr);
        assert!(
            err.contains(flag) && err.contains("out of range"),
            "{flag} {value}: {err}"
        );
        assert!(out.stdout.is_empty(), "{flag} {value}");
    }
}

/// The bistable fish (chapter 5): both modes' reach, and the servo angles of eq. (5.4) for the
/// straight spine (reference check AC06: θ1 = −θ2 = 46.23° with Table 5.1's geometry).
#[test]
fn bistable_fish_reach_covers_both_modes_and_writes_servo_paths() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = std::env::temp_dir().join(format!("caudal-reach-bi-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_caudal"))
        .current_dir(&root)
        .args(["reach", "robots/bistable-fish.toml", "--json", "--out"])
        .arg(&dir)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let mono = v["monostable"].as_array().expect("monostable rows");
    let bi = v["bistable"].as_array().expect("bistable rows");
    assert!(!mono.is_empty() && !bi.is_empty());
    // Table 5.1's geometry cannot swing gamma = 2 cm to the thesis's 60 deg (A07).
    let g2 = mono
        .iter()
        .find(|r| (r["gamma_m"].as_f64().unwrap_or(0.0) - 0.02).abs() < 1e-9)
        .expect("gamma = 2 cm");
    assert!(g2["max_amplitude_deg"].as_f64().expect("a") < 60.0);
    let csv = std::fs::read_to_string(dir.join("paths.csv")).expect("paths.csv");
    let first = csv.lines().nth(1).expect("a row");
    let cols: Vec<f64> = first
        .split(',')
        .map(|x| x.parse().expect("number"))
        .collect();
    // bistable, gamma, dL, amplitude, t, E_x, E_y, theta1, theta2: the straight spine at t = 0.
    assert!((cols[5] - 0.166).abs() < 1e-12 && cols[6].abs() < 1e-12);
    assert!((cols[7] - 46.23).abs() < 0.05, "theta1 = {}", cols[7]);
    assert!((cols[8] + 46.23).abs() < 0.05, "theta2 = {}", cols[8]);
    let _ = std::fs::remove_dir_all(&dir);
}
