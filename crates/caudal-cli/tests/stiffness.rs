//! `caudal stiffness`: the table follows eqs. (4.6) and (4.16) for the strip it is given.

use std::process::Command;

#[test]
fn stiffness_rows_follow_the_beam_formulas() {
    let out = Command::new(env!("CARGO_BIN_EXE_caudal"))
        .args([
            "stiffness",
            "--json",
            "--ls-min-mm",
            "5",
            "--ls-max-mm",
            "45",
            "--step-mm",
            "10",
        ])
        .output()
        .expect("run");
    assert!(out.status.success());
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(rows.len(), 5);
    let ei = 200e9 * 0.03 * 0.3e-3f64.powi(3) / 12.0;
    let mut last = f64::INFINITY;
    for r in &rows {
        let ls = r["ls_mm"].as_f64().expect("ls") * 1e-3;
        let ks = r["k_s_n_m_per_rad"].as_f64().expect("ks");
        let kt = r["k_t_n_per_m"].as_f64().expect("kt");
        assert!((ks - ei / ls).abs() < 1e-12 * ks);
        // Stiffness falls as the free length grows; the PRBM stays within 2 % of the beam.
        assert!(kt < last);
        last = kt;
        let kp = r["prbm_k_t_n_per_m"].as_f64().expect("prbm");
        assert!((kp - kt).abs() < 0.02 * kt);
    }
}

#[test]
fn bad_strip_is_refused_naming_the_option() {
    let out = Command::new(env!("CARGO_BIN_EXE_caudal"))
        .args(["stiffness", "--thickness-m", "0"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--thickness-m"));
}
