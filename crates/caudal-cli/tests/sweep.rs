//! `caudal sweep` and `caudal optimize` end to end: a sweep killed mid-run and resumed ends
//! with exactly the rows of an uninterrupted run; optimisation reports its optimum as JSON.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_caudal");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("caudal-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("tmp dir");
    d
}

fn study(dir: &Path) -> PathBuf {
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let text = format!(
        r#"name = "resume-test"
robot = "{}"
[set]
duration_s = 6.0
[[parameter]]
name = "frequency_hz"
values = [1.4, 2.0]
[[parameter]]
name = "amplitude_deg"
range = [20.0, 40.0, 5.0]
[[parameter]]
name = "phase_lag_deg"
range = [30.0, 90.0, 15.0]
[optimize]
c1 = 0.5
c2 = 0.5
max_iterations = 10
"#,
        robot.display()
    );
    let p = dir.join("study.toml");
    std::fs::write(&p, text).expect("write study");
    p
}

/// Rows by case, without wall-clock columns.
fn rows(path: &Path) -> (Vec<String>, BTreeMap<String, Vec<String>>, usize) {
    let text = std::fs::read_to_string(path).expect("results.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !header[i].starts_with("wall"))
        .collect();
    let mut map = BTreeMap::new();
    let mut n = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        map.insert(
            f[0].to_string(),
            keep.iter().map(|&i| f[i].to_string()).collect(),
        );
        n += 1;
    }
    (header, map, n)
}

#[test]
fn killed_sweep_resumes_without_loss_or_duplicates() {
    let dir = tmp("resume");
    let s = study(&dir);
    let a = dir.join("a");
    let b = dir.join("b");
    let st = Command::new(BIN)
        .args(["sweep"])
        .arg(&s)
        .arg("--out")
        .arg(&a)
        .output()
        .expect("run");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    // Start again into b and kill it once some, not all, rows are written.
    let mut child = Command::new(BIN)
        .args(["sweep"])
        .arg(&s)
        .arg("--out")
        .arg(&b)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let t0 = Instant::now();
    let csv = b.join("results.csv");
    loop {
        let n = std::fs::read_to_string(&csv)
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if n >= 4 || t0.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    let (_, partial, _) = rows(&csv);
    assert!(
        !partial.is_empty() && partial.len() < 50,
        "killed after {} rows",
        partial.len()
    );
    let st = Command::new(BIN)
        .args(["sweep"])
        .arg(&s)
        .arg("--out")
        .arg(&b)
        .output()
        .expect("resume");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let (ha, ra, na) = rows(&a.join("results.csv"));
    let (hb, rb, nb) = rows(&csv);
    assert_eq!(ha, hb);
    assert_eq!(na, 50);
    assert_eq!(nb, 50, "no duplicated rows after the resume");
    assert_eq!(ra, rb, "resumed rows equal the uninterrupted run's");
    assert!(b.join("results.parquet").exists());
    // A third run has nothing left to do and changes nothing.
    let st = Command::new(BIN)
        .args(["sweep"])
        .arg(&s)
        .arg("--out")
        .arg(&b)
        .output()
        .expect("rerun");
    assert!(st.status.success());
    assert_eq!(rows(&csv).1, rb);
}

#[test]
fn optimize_prints_the_optimum() {
    let dir = tmp("opt");
    let s = study(&dir);
    let out = Command::new(BIN)
        .args(["optimize"])
        .arg(&s)
        .arg("--json")
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let best = &v["best"];
    for k in ["frequency_hz", "amplitude_deg", "phase_lag_deg"] {
        assert!(best[k].is_number(), "best.{k}");
    }
    let a = best["amplitude_deg"].as_f64().unwrap_or(0.0);
    assert!((20.0..=40.0).contains(&a), "inside the box");
    assert!(v["index"].as_f64().unwrap_or(0.0) >= v["grid_index"].as_f64().unwrap_or(1.0));
    assert!(v["speed_m_s"].as_f64().unwrap_or(0.0) > 0.0);
    assert!(v["mean_power_w"].as_f64().unwrap_or(0.0) > 0.0);
    // The Pareto front is sorted by power with speed rising.
    let p = v["pareto"].as_array().expect("pareto");
    assert!(!p.is_empty());
    for w in p.windows(2) {
        assert!(w[1]["mean_power_w"].as_f64() >= w[0]["mean_power_w"].as_f64());
        assert!(w[1]["speed_m_s"].as_f64() > w[0]["speed_m_s"].as_f64());
    }
}

#[test]
fn study_with_unknown_parameter_names_it() {
    let dir = tmp("bad");
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let p = dir.join("bad.toml");
    std::fs::write(
        &p,
        format!(
            "robot = \"{}\"\n[[parameter]]\nname = \"fin.colour\"\nvalues = [1.0]\n",
            robot.display()
        ),
    )
    .expect("write");
    let out = Command::new(BIN)
        .args(["sweep"])
        .arg(&p)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("colour"), "{err}");
}

#[test]
fn shards_concatenate_into_the_whole_study() {
    let dir = tmp("shards");
    let s = study(&dir);
    let run = |args: &[&str], out: &Path| {
        let st = Command::new(BIN)
            .arg("sweep")
            .arg(&s)
            .arg("--out")
            .arg(out)
            .args(args)
            .output()
            .expect("run");
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
    };
    run(&[], &dir.join("all"));
    run(&["--shard", "0/3"], &dir.join("s0"));
    run(&["--shard", "1/3"], &dir.join("s1"));
    run(&["--shard", "2/3"], &dir.join("s2"));
    let mut merged = BTreeMap::new();
    let mut total = 0;
    for k in 0..3 {
        let (_, r, n) = rows(&dir.join(format!("s{k}/results.csv")));
        total += n;
        merged.extend(r);
    }
    let (_, all, n) = rows(&dir.join("all/results.csv"));
    assert_eq!(total, n, "each case in exactly one shard");
    assert_eq!(merged, all);
}
