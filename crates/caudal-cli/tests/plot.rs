//! `caudal plot` on a small synthetic results file: 3 frequencies × 4 amplitudes × 5 phase lags
//! with speed = f·A + ξ (so every maximum is known), an `error` column with one failed case,
//! in CSV and in Parquet.

use std::path::{Path, PathBuf};
use std::process::Command;

use caudal_io::{write_csv_frame, write_parquet_frame, Frame, Table, TextColumn};

const FREQ: [f64; 3] = [1.0, 2.0, 3.0];
const AMP: [f64; 4] = [10.0, 20.0, 30.0, 40.0];
const LAG: [f64; 5] = [0.0, 15.0, 30.0, 45.0, 60.0];

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("plot-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create test dir");
    d
}

/// The synthetic results, rows in a shuffled order. The case at f = 1, A = 10, ξ = 0 failed
/// (NaN metrics, an error message with a comma and quotes).
fn frame() -> Frame {
    let mut rows = Vec::new();
    for &f in &FREQ {
        for &a in &AMP {
            for &p in &LAG {
                rows.push((f, a, p));
            }
        }
    }
    // A fixed shuffle: rows may come in any order.
    let n = rows.len();
    let order: Vec<usize> = (0..n).map(|i| (i * 37 + 11) % n).collect();
    let rows: Vec<(f64, f64, f64)> = order.iter().map(|&i| rows[i]).collect();
    let failed = |r: &(f64, f64, f64)| *r == (1.0, 10.0, 0.0);
    let speed: Vec<f64> = rows
        .iter()
        .map(|r| if failed(r) { f64::NAN } else { r.0 * r.1 + r.2 })
        .collect();
    let table = Table::new()
        .with("case", order.iter().map(|&i| i as f64).collect())
        .with("frequency_hz", rows.iter().map(|r| r.0).collect())
        .with("amplitude_deg", rows.iter().map(|r| r.1).collect())
        .with("phase_lag_deg", rows.iter().map(|r| r.2).collect())
        .with("speed_m_s", speed.clone())
        .with(
            "mean_power_w",
            rows.iter().map(|r| r.0 * r.1 * 0.01).collect(),
        )
        .with("cot", speed.iter().map(|s| 1.0 / s).collect())
        .with("wall_time_s", vec![0.1; n]);
    let errors = rows
        .iter()
        .map(|r| {
            if failed(r) {
                "servo limit: \"f\" too high, at 1 Hz".to_string()
            } else {
                String::new()
            }
        })
        .collect();
    Frame {
        table,
        text: vec![TextColumn {
            name: "error".into(),
            values: errors,
        }],
    }
}

fn write_results(d: &Path, parquet: bool) -> PathBuf {
    let f = frame();
    if parquet {
        let p = d.join("results.parquet");
        write_parquet_frame(&p, &f).expect("write parquet");
        p
    } else {
        let p = d.join("results.csv");
        write_csv_frame(&p, &f).expect("write csv");
        p
    }
}

/// Runs `caudal plot RESULTS ARGS...`: exit code, stdout, stderr.
fn plot(results: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_caudal"))
        .arg("plot")
        .arg(results)
        .args(args)
        .output()
        .expect("run caudal");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The SVG looks well formed: one root, balanced elements (roughly), escaped text.
fn check_svg(svg: &str) {
    assert!(svg.starts_with("<svg "), "{}", &svg[..svg.len().min(80)]);
    assert!(svg.trim_end().ends_with("</svg>"));
    let opens = svg.matches("<g ").count() + svg.matches("<g>").count();
    assert_eq!(opens, svg.matches("</g>").count(), "unbalanced <g>");
    assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
    for line in svg.lines() {
        assert_eq!(line.matches('"').count() % 2, 0, "odd quotes in {line}");
    }
}

/// The text of the element with `class="<class>"`.
fn class_text<'a>(svg: &'a str, class: &str) -> &'a str {
    let key = format!("class=\"{class}\">");
    let start = svg
        .find(&key)
        .unwrap_or_else(|| panic!("no {class} in svg"))
        + key.len();
    let end = svg[start..].find('<').expect("end of text");
    &svg[start..start + end]
}

#[test]
fn heatmap_with_reduce_max() {
    let d = dir("reduce");
    let results = write_results(&d, false);
    let (code, stdout, stderr) = plot(
        &results,
        &[
            "heatmap",
            "--x",
            "frequency_hz",
            "--y",
            "amplitude_deg",
            "--z",
            "speed_m_s",
            "--reduce",
            "max",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    let out = d.join("speed_m_s_vs_frequency_hz_amplitude_deg.svg");
    assert_eq!(stdout.trim(), out.display().to_string());
    let svg = std::fs::read_to_string(&out).expect("svg written");
    check_svg(&svg);
    assert!(svg.contains(">frequency (Hz)</text>"), "x label");
    assert!(svg.contains(">amplitude (°)</text>"), "y label");
    assert!(svg.contains(">speed (m/s)</text>"), "z label");
    assert!(svg.contains("max over phase lag"), "reducer in the title");
    // max over ξ of f·A + ξ is f·A + 60; the largest is 3·40 + 60.
    assert_eq!(class_text(&svg, "zmax"), "180");
    // The failed case does not count: the cell (1, 10) is 1·10 + 60 = 70 still, the minimum.
    assert_eq!(class_text(&svg, "zmin"), "70");
    // 3 × 4 cells.
    let cells = svg.split("<g class=\"cells\"").nth(1).expect("cells");
    let cells = &cells[..cells.find("</g>").expect("end of cells")];
    assert_eq!(cells.matches("<rect").count(), 12);
}

#[test]
fn heatmap_with_where_and_min() {
    let d = dir("where");
    let results = write_results(&d, false);
    let out = d.join("fixed.svg");
    let (code, stdout, stderr) = plot(
        &results,
        &[
            "heatmap",
            "--x",
            "amplitude_deg",
            "--y",
            "frequency_hz",
            "--z",
            "speed_m_s",
            "--where",
            "phase_lag_deg=30.0000000001",
            "--reduce",
            "min",
            "--out",
            out.to_str().expect("utf-8 path"),
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(stdout.trim(), out.display().to_string());
    let svg = std::fs::read_to_string(&out).expect("svg written");
    check_svg(&svg);
    assert!(svg.contains("phase lag = 30°"), "the --where in the title");
    assert!(!svg.contains("min over"), "nothing left to reduce over");
    assert_eq!(class_text(&svg, "zmax"), "150");
    assert_eq!(class_text(&svg, "zmin"), "40");
}

#[test]
fn line_with_series() {
    let d = dir("line");
    let results = write_results(&d, false);
    let (code, stdout, stderr) = plot(
        &results,
        &[
            "line",
            "--x",
            "frequency_hz",
            "--z",
            "speed_m_s",
            "--series",
            "amplitude_deg",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    let out = d.join("speed_m_s_vs_frequency_hz.svg");
    assert_eq!(stdout.trim(), out.display().to_string());
    let svg = std::fs::read_to_string(&out).expect("svg written");
    check_svg(&svg);
    assert!(svg.contains(">frequency (Hz)</text>"));
    assert!(svg.contains(">speed (m/s)</text>"));
    assert!(svg.contains("max over phase lag"));
    assert_eq!(svg.matches("<g class=\"series\"").count(), 4);
    assert_eq!(svg.matches("class=\"marker\"").count(), 12);
    assert!(svg.contains("data-label=\"amplitude = 40°\""));
    assert_eq!(svg.matches("<polyline").count(), 4);
}

#[test]
fn parquet_input_and_png_output() {
    let d = dir("png");
    let results = write_results(&d, true);
    let out = d.join("speed.png");
    let (code, stdout, stderr) = plot(
        &results,
        &[
            "heatmap",
            "--x",
            "frequency_hz",
            "--y",
            "phase_lag_deg",
            "--z",
            "speed_m_s",
            "--reduce",
            "mean",
            "--out",
            out.to_str().expect("utf-8 path"),
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(stdout.trim(), out.display().to_string());
    let png = std::fs::read(&out).expect("png written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: twice the SVG's 900 × 570.
    assert_eq!(&png[16..24], &[0, 0, 0x07, 0x08, 0, 0, 0x04, 0x74]);

    // A line plot without --series from the Parquet file: one series, no legend.
    let (code, stdout, stderr) = plot(&results, &["line", "--x", "amplitude_deg", "--z", "cot"]);
    assert_eq!(code, 0, "{stderr}");
    let out = d.join("cot_vs_amplitude_deg.svg");
    assert_eq!(stdout.trim(), out.display().to_string());
    let svg = std::fs::read_to_string(&out).expect("svg written");
    check_svg(&svg);
    assert_eq!(svg.matches("<g class=\"series\"").count(), 1);
    assert_eq!(svg.matches("class=\"marker\"").count(), 4);
    assert!(svg.contains(">amplitude (°)</text>") && svg.contains(">cot</text>"));
}

#[test]
fn user_errors_exit_2() {
    let d = dir("errors");
    let results = write_results(&d, false);
    let base = ["--x", "frequency_hz", "--y", "amplitude_deg"];

    let mut args = vec!["heatmap"];
    args.extend(base);
    args.extend(["--z", "sped_m_s"]);
    let (code, _, stderr) = plot(&results, &args);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("\"sped_m_s\""), "{stderr}");
    assert!(stderr.contains("speed_m_s"), "lists the columns: {stderr}");

    let (code, _, stderr) = plot(
        &results,
        &[
            "line",
            "--x",
            "frequency_hz",
            "--z",
            "speed_m_s",
            "--where",
            "bias_deg=0",
        ],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("\"bias_deg\""), "{stderr}");

    let mut args = vec!["heatmap"];
    args.extend(base);
    args.extend(["--z", "speed_m_s", "--where", "phase_lag_deg=31"]);
    let (code, _, stderr) = plot(&results, &args);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("no row"), "{stderr}");
    assert!(stderr.contains("0, 15, 30, 45, 60"), "{stderr}");

    let mut args = vec!["heatmap"];
    args.extend(base);
    args.extend(["--z", "error"]);
    let (code, _, stderr) = plot(&results, &args);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("text"), "{stderr}");

    let mut args = vec!["heatmap"];
    args.extend(base);
    args.extend(["--z", "speed_m_s", "--out", "x.pdf"]);
    let (code, _, stderr) = plot(&results, &args);
    assert_eq!(code, 2, "{stderr}");

    let (code, _, stderr) = plot(&d.join("missing.csv"), &["line", "--x", "a", "--z", "b"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("missing.csv"), "{stderr}");
}

#[test]
fn ragged_grid_is_refused() {
    let d = dir("ragged");
    let mut f = frame();
    // Drop every row at f = 3, A = 40: the 3 × 4 grid has a hole.
    let keep: Vec<usize> = (0..f.len())
        .filter(|&r| {
            let t = &f.table;
            !(t.column("frequency_hz").expect("f")[r] == 3.0
                && t.column("amplitude_deg").expect("A")[r] == 40.0)
        })
        .collect();
    for c in &mut f.table.columns {
        c.values = keep.iter().map(|&r| c.values[r]).collect();
    }
    for c in &mut f.text {
        c.values = keep.iter().map(|&r| c.values[r].clone()).collect();
    }
    let results = d.join("results.csv");
    write_csv_frame(&results, &f).expect("write");
    let (code, _, stderr) = plot(
        &results,
        &[
            "heatmap",
            "--x",
            "frequency_hz",
            "--y",
            "amplitude_deg",
            "--z",
            "speed_m_s",
        ],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("rectangular"), "{stderr}");
    assert!(stderr.contains("(3, 40)"), "{stderr}");
}
