//! `caudal validate tadpole`: the chapter-3 results of the thesis beside what caudal computes.

use crate::{classify, UserError};
use anyhow::Result;
use caudal_study::tadpole::{
    self, Grid, Validation, FREQUENCIES_HZ, N3_OPTIMUM, TABLE_3_4_M_S, TAILS,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::PathBuf;

/// Options of `caudal validate`.
#[derive(clap::Args)]
pub struct Args {
    /// Which robot: `tadpole` (chapter 3).
    robot: String,
    /// Folder with the robot files (tadpole-n2.toml … tadpole-n5.toml).
    #[arg(long, default_value = "robots")]
    robots: PathBuf,
    /// A coarse 2 × 2 grid (quick look; the full grid is 5 × 5 per tail and frequency).
    #[arg(long)]
    quick: bool,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
    /// Also write the comparison as Markdown to this file (e.g. docs/validation.md).
    #[arg(long)]
    markdown: Option<PathBuf>,
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    if a.robot != "tadpole" {
        return Err(UserError(format!(
            "unknown robot '{}' for validate: allowed values are: tadpole",
            a.robot
        ))
        .into());
    }
    let mut files = Vec::new();
    for t in ["n2", "n3", "n4", "n5"] {
        let p = a.robots.join(format!("tadpole-{t}.toml"));
        files.push(caudal_robots::load(&p).map_err(|e| UserError(e.to_string()))?);
    }
    let files: [caudal_robots::RobotFile; 4] = match files.try_into() {
        Ok(f) => f,
        Err(_) => unreachable!("four files were pushed"),
    };
    let grid = if a.quick {
        Grid::quick()
    } else {
        Grid::standard()
    };
    let total = 16 * grid.amplitude_deg.len() * grid.phase_lag_deg.len() + 1;
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let inc = || bar.inc(1);
    let v = tadpole::validate(&files, &grid, &inc).map_err(classify)?;
    bar.finish_and_clear();
    let md = markdown(&v);
    if let Some(p) = &a.markdown {
        caudal_io::write_bytes_atomic(p, md.as_bytes())?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&to_json(&v))?);
    } else {
        print!("{md}");
    }
    Ok(())
}

fn to_json(v: &Validation) -> serde_json::Value {
    let err = v.table_errors();
    let mut rows = Vec::new();
    for (t, tail) in TAILS.iter().enumerate() {
        for (f, hz) in FREQUENCIES_HZ.iter().enumerate() {
            let (s, a, x) = v.max_speed[t][f];
            rows.push(json!({
                "tail": tail, "frequency_hz": hz, "speed_m_s": s, "thesis_speed_m_s": TABLE_3_4_M_S[t][f],
                "relative_error": err[t][f], "at_amplitude_deg": a, "at_phase_lag_deg": x,
            }));
        }
    }
    let o = &v.n3_optimum;
    json!({
        "table_3_4": rows,
        "max_abs_relative_error": err.iter().flatten().fold(0.0f64, |m, e| m.max(e.abs())),
        "n3_optimum": {
            "speed_m_s": o.speed, "thesis_speed_m_s": N3_OPTIMUM.0,
            "cot_electrical": o.cot_electrical, "cot": o.cot, "thesis_cot": N3_OPTIMUM.1,
            "electrical_power_w": o.electrical_power, "mean_power_w": o.mean_power,
        },
        "n3_fastest_at_each_frequency": v.n3_fastest(),
        "speed_at_largest_phase_lag_m_s": v.speed_at_max_lag(),
        "grid": {"amplitude_deg": v.grid.amplitude_deg, "phase_lag_deg": v.grid.phase_lag_deg, "duration_s": v.grid.duration_s},
    })
}

/// The comparison as Markdown.
pub fn markdown(v: &Validation) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let err = v.table_errors();
    let _ = writeln!(
        s,
        "## Table 3.4: maximum steady speed (m/s), caudal vs thesis\n"
    );
    let _ = writeln!(
        s,
        "Grid: A ∈ {:?}°, ξ ∈ {:?}°, {} s per case; the maximum over the grid at each frequency.\n",
        v.grid.amplitude_deg, v.grid.phase_lag_deg, v.grid.duration_s
    );
    let _ = writeln!(
        s,
        "| f (Hz) | tail | caudal | thesis | error | at A, ξ (°) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for (f, hz) in FREQUENCIES_HZ.iter().enumerate() {
        for (t, tail) in TAILS.iter().enumerate() {
            let (sp, a, x) = v.max_speed[t][f];
            let _ = writeln!(
                s,
                "| {hz} | {tail} | {sp:.3} | {:.2} | {:+.1} % | {a:.0}, {x:.0} |",
                TABLE_3_4_M_S[t][f],
                100.0 * err[t][f]
            );
        }
    }
    let worst = err.iter().flatten().fold(0.0f64, |m, e| m.max(e.abs()));
    let within = err.iter().flatten().filter(|e| e.abs() <= 0.15).count();
    let _ = writeln!(
        s,
        "\n{within} of 16 entries within 15 %; largest error {:.1} %.\n",
        100.0 * worst
    );
    let o = &v.n3_optimum;
    let _ = writeln!(
        s,
        "## Tail N3 at its optimum (A = 32°, f = 2 Hz, ξ = 30°)\n"
    );
    let _ = writeln!(s, "| quantity | caudal | thesis |");
    let _ = writeln!(s, "|---|---|---|");
    let _ = writeln!(s, "| speed (m/s) | {:.3} | {:.2} |", o.speed, N3_OPTIMUM.0);
    let _ = writeln!(
        s,
        "| CoT, electrical power, P/(m g U) | {:.2} | {:.2} (measured electrical power) |",
        o.cot_electrical.unwrap_or(f64::NAN),
        N3_OPTIMUM.1
    );
    let _ = writeln!(
        s,
        "| CoT, actuator power (3.26), P/(m g U) | {:.2} | — |",
        o.cot.unwrap_or(f64::NAN)
    );
    let _ = writeln!(
        s,
        "| electrical / actuator power (W) | {:.1} / {:.1} | ≈ 20.2 implied (D3.6) / — |\n",
        o.electrical_power, o.mean_power
    );
    let _ = writeln!(s, "## Trends of Sec. 3.5\n");
    let fastest = v.n3_fastest();
    let _ = writeln!(
        s,
        "- N3 fastest at each frequency (thesis: yes): {}",
        FREQUENCIES_HZ
            .iter()
            .zip(fastest)
            .map(|(f, b)| format!("{f} Hz {}", if b { "yes" } else { "no" }))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let lag = v.speed_at_max_lag();
    let _ = writeln!(s, "- Speed at the largest phase lag (max over A), m/s — thesis: N4 and N5 much slower than N2 and N3:\n");
    let _ = writeln!(s, "| f (Hz) | N2 | N3 | N4 | N5 |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for (f, hz) in FREQUENCIES_HZ.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {hz} | {:.3} | {:.3} | {:.3} | {:.3} |",
            lag[0][f], lag[1][f], lag[2][f], lag[3][f]
        );
    }
    s
}
