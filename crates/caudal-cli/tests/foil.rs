//! `caudal foil`: the JSON keys of the acceptance case and their values against
//! `caudal_core::foil`, the table, and bad flags exiting with code 2 and a message naming the
//! flag and its range.

use caudal_core::foil::{auto_steps_per_cycle, run_plate, HeavePitch, PlateNumerics};
use serde_json::Value;
use std::f64::consts::PI;
use std::process::{Command, Output};

fn caudal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_caudal"))
        .args(args)
        .output()
        .expect("the caudal binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is not a number in {v}"))
}

/// The acceptance case (with 20 panels, so a debug build stays quick).
const CASE: [&str; 12] = [
    "foil",
    "--chord-m",
    "0.1",
    "--speed-m-s",
    "1.0",
    "--heave-m",
    "0.005",
    "--frequency-hz",
    "3.1831",
    "--panels",
    "20",
    "--json",
];

#[test]
fn json_has_the_keys_and_agrees_with_the_library() {
    let out = caudal(&CASE);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: Value = serde_json::from_str(&text(&out.stdout)).expect("one JSON object");
    for key in [
        "reduced_frequency",
        "mean_thrust_coefficient",
        "lift_coefficient_amplitude",
        "lift_phase_deg",
        "mean_power_coefficient",
        "propulsive_efficiency",
        "mean_thrust_n_per_m",
        "strouhal_number",
        "panels",
        "time_steps",
    ] {
        assert!(v.get(key).is_some(), "missing `{key}` in {v}");
    }
    assert!((num(&v, "reduced_frequency") - 1.0).abs() <= 1e-3);
    assert!(num(&v, "mean_thrust_coefficient") > 0.0);
    assert_eq!(num(&v["inputs"], "pivot"), 0.25);
    assert_eq!(num(&v["inputs"], "phase_deg"), 90.0);
    assert_eq!(num(&v["inputs"], "density_kg_m3"), 1000.0);
    // The same numbers as the library's plate run.
    let m = HeavePitch {
        chord: 0.1,
        speed: 1.0,
        density: 1000.0,
        frequency: 3.1831,
        heave: 0.005,
        pitch: 0.0,
        phase: 0.5 * PI,
        pivot: 0.25,
    };
    let k = PI * 3.1831 * 0.1;
    let num_lib = PlateNumerics {
        panels: 20,
        steps_per_cycle: auto_steps_per_cycle(20, k),
        ..PlateNumerics::default()
    };
    let r = run_plate(&m, &num_lib).expect("runs");
    assert_eq!(
        num(&v, "mean_thrust_coefficient"),
        r.mean_thrust_coefficient
    );
    assert_eq!(num(&v, "time_steps") as usize, r.time_steps);
    // Thrust per span is the coefficient times ½ρU²c.
    let t = num(&v, "mean_thrust_n_per_m");
    assert!((t / (0.5 * 1000.0 * 0.1 * num(&v, "mean_thrust_coefficient")) - 1.0).abs() < 1e-12);
}

#[test]
fn table_without_json() {
    let out = caudal(&CASE[..11]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    for word in [
        "C_T",
        "C_L amplitude",
        "efficiency",
        "Theodorsen/Garrick",
        "k = 1.0000",
    ] {
        assert!(s.contains(word), "`{word}` missing from\n{s}");
    }
}

#[test]
fn bad_flags_exit_2_naming_the_flag() {
    for (flag, value) in [
        ("--chord-m", "0"),
        ("--speed-m-s", "-1"),
        ("--frequency-hz", "nan"),
        ("--density-kg-m3", "inf"),
        ("--heave-m", "-0.01"),
        ("--pitch-deg", "90"),
        ("--pivot", "1.5"),
        ("--panels", "1"),
        ("--steps-per-cycle", "2"),
        ("--cycles", "0"),
        ("--ramp-cycles", "4"),
        ("--core-radius-chords", "-1"),
        ("--shed-fraction", "2"),
    ] {
        let out = caudal(&["foil", flag, value]);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{flag} {value}: {}",
            text(&out.stderr)
        );
        let err = text(&out.stderr);
        assert!(
            err.contains(flag) && err.contains("out of range"),
            "{flag}: {err}"
        );
    }
}
