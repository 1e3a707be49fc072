//! Regression: `caudal plot` of a time series (`simulate --out`'s timeseries.csv) titled its
//! line plot "max over" every other column — dozens of joint angles, past the image's edge —
//! although one row per time reduces over nothing. The title now names only columns that
//! vary among rows sharing the plotted coordinates, and so long a series carries no markers.

use caudal_io::{write_csv_frame, Frame, Table};
use std::path::Path;
use std::process::Command;

#[test]
fn a_time_series_is_not_reduced_over_its_other_columns() {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("plot-timeseries");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("dir");
    let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
    let mut table = Table::new()
        .with("t_s", t.clone())
        .with("thrust_n", t.iter().map(|x| (6.0 * x).sin()).collect());
    for k in 1..=12 {
        table = table.with(
            format!("spine{k}_angle_deg"),
            t.iter().map(|x| (x * k as f64).cos()).collect(),
        );
    }
    let csv = d.join("timeseries.csv");
    let frame = Frame {
        table,
        text: Vec::new(),
    };
    write_csv_frame(&csv, &frame).expect("write");
    let svg = d.join("thrust.svg");
    let out = Command::new(env!("CARGO_BIN_EXE_caudal"))
        .args(["plot"])
        .arg(&csv)
        .args(["line", "--x", "t_s", "--z", "thrust_n", "--out"])
        .arg(&svg)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).expect("svg");
    assert!(!text.contains(" over "), "nothing is reduced over");
    assert!(
        !text.contains("spine1 angle"),
        "no column list in the title"
    );
}
