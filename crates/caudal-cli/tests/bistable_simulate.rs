//! `caudal simulate` on the bistable fish: the mode and its parameter come from the command line
//! (`--mode`, `--gamma-m`, `--delta-l-m`), show in the JSON inputs, and are refused with the
//! flag or field named where they do not apply or are out of range.

use serde_json::Value;
use std::process::{Command, Output};

const WIDE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../robots/bistable-fish-wide.toml"
);
const TADPOLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/tadpole-n3.toml");

fn caudal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_caudal"))
        .args(args)
        .output()
        .expect("runs")
}

fn json(args: &[&str]) -> Value {
    let out = caudal(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn both_modes_run_from_the_command_line() {
    let mono = json(&[
        "simulate",
        WIDE,
        "--mode",
        "monostable",
        "--gamma-m",
        "0.04",
        "--amplitude-deg",
        "40",
        "--frequency-hz",
        "2",
        "--duration-s",
        "3",
        "--json",
    ]);
    assert_eq!(mono["inputs"]["gait"], "monostable");
    assert_eq!(mono["inputs"]["gamma_m"], 0.04);
    assert!(mono["inputs"]["delta_l_m"].is_null());
    let bi = json(&[
        "simulate",
        WIDE,
        "--mode",
        "bistable",
        "--delta-l-m",
        "0.015",
        "--frequency-hz",
        "2",
        "--duration-s",
        "3",
        "--json",
    ]);
    assert_eq!(bi["inputs"]["gait"], "bistable");
    assert_eq!(bi["inputs"]["delta_l_m"], 0.015);
    for v in [&mono, &bi] {
        let speed = v["speed_m_s"].as_f64().expect("speed");
        assert!(speed > 0.05, "swims forward: {speed}");
    }
}

#[test]
fn mode_flags_are_refused_where_they_do_not_apply() {
    let out = caudal(&["simulate", TADPOLE, "--mode", "bistable"]);
    assert_eq!(out.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains("--mode") && msg.contains("bistable-fish"),
        "{msg}"
    );
    let out = caudal(&["simulate", WIDE, "--mode", "bistable", "--delta-l-m", "0.2"]);
    assert_eq!(out.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains("gait.delta_l_m") && msg.contains("0.07"),
        "{msg}"
    );
}
