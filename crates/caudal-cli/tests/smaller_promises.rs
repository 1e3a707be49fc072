//! Regression (issue 13, item 8): smaller promises kept. Conflicting flags used to be ignored
//! (`--gait wave --phase-lag-deg` was even echoed in `inputs`), `--out` errors ended with
//! exit 1, and `--amplitude-deg -5` got "unexpected argument" instead of the range message.
//! Each is now a bad input: one message naming the flag, exit code 2, before any simulation.

use std::process::{Command, Output};

const ROBOTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");

fn caudal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_caudal"))
        .args(args)
        .output()
        .expect("run caudal")
}

fn refused(args: &[&str], names: &str) {
    let out = caudal(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(names),
        "{args:?}: the message does not name {names}: {err}"
    );
    assert!(out.stdout.is_empty(), "{args:?}: printed results");
}

#[test]
fn conflicting_flags_are_refused() {
    let bistable = format!("{ROBOTS}/bistable-fish.toml");
    let tadpole = format!("{ROBOTS}/tadpole-n3.toml");
    refused(
        &[
            "simulate",
            &bistable,
            "--mode",
            "monostable",
            "--delta-l-m",
            "0.02",
        ],
        "--delta-l-m",
    );
    refused(
        &[
            "simulate",
            &bistable,
            "--mode",
            "bistable",
            "--gamma-m",
            "0.04",
        ],
        "--gamma-m",
    );
    refused(
        &[
            "simulate",
            &tadpole,
            "--gait",
            "wave",
            "--phase-lag-deg",
            "30",
        ],
        "--phase-lag-deg",
    );
}

#[test]
fn a_negative_amplitude_gets_the_range_message() {
    let tadpole = format!("{ROBOTS}/tadpole-n3.toml");
    refused(
        &["simulate", &tadpole, "--amplitude-deg", "-5"],
        "amplitude_deg",
    );
}

#[test]
fn an_unusable_out_is_a_bad_input() {
    let t = tempfile::tempdir().expect("tmp");
    let file = t.path().join("a-file");
    std::fs::write(&file, "x").expect("file");
    let tadpole = format!("{ROBOTS}/tadpole-n3.toml");
    let f = file.display().to_string();
    refused(
        &["simulate", &tadpole, "--duration-s", "2", "--out", &f],
        "--out",
    );
    let study = format!(
        "{}/../../studies/tadpole-n3-sweep.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    refused(&["sweep", &study, "--out", &f], &f);
}

#[test]
fn rtol_and_atol_are_separate_and_share_the_file_s_range() {
    let tadpole = format!("{ROBOTS}/tadpole-n3.toml");
    // The file allows rtol up to 0.1; so does the flag.
    refused(&["simulate", &tadpole, "--rtol", "0.2"], "--rtol");
    refused(&["simulate", &tadpole, "--atol", "-1"], "--atol");
}

#[test]
fn a_short_run_reports_not_steady_and_no_radius() {
    // 2 s at 1.7 Hz hold 3.4 periods: the run reports what it averaged, flagged not steady,
    // with no turning radius (it used to be refused, and before that printed 66.6 m).
    let tadpole = format!("{ROBOTS}/tadpole-n3.toml");
    let out = caudal(&[
        "simulate",
        &tadpole,
        "--duration-s",
        "2",
        "--frequency-hz",
        "1.7",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["steady"], serde_json::Value::Bool(false), "{v}");
    assert!(v["turning_radius_m"].is_null(), "{}", v["turning_radius_m"]);
    assert!(err.contains("steady = false"), "no warning: {err}");
}
