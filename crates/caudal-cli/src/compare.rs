//! `caudal compare PATH`: each pool run beside a simulation of its conditions: measured ±
//! uncertainty, simulated, error in percent (like Table 3.3), and overlaid time series (like
//! Fig. 4.10a) with `--out`.

use crate::analyze::{classify, discover, LabOptions};
use crate::UserError;
use anyhow::Result;
use caudal_io::{Frame, Panel, Series, Table, TextColumn};
use caudal_study::experiment::{compare_run, Comparison, Overlay};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Options of `caudal compare`.
#[derive(clap::Args)]
pub struct Args {
    /// A recording, a run folder or a folder of runs (each with its run.toml, or use --robot).
    path: PathBuf,
    /// Robot file to simulate instead of the runs' own.
    #[arg(long)]
    robot: Option<PathBuf>,
    #[command(flatten)]
    lab: LabOptions,
    /// Write comparison.csv and, per run, overlaid measured/simulated series (SVG and PNG).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object: `runs`, each with its `quantities`.
    #[arg(long)]
    json: bool,
}

/// Compare every run under `path`.
pub fn comparisons(path: &Path, robot: Option<&Path>, lab: &LabOptions) -> Result<Vec<Comparison>> {
    if let Some(r) = robot.filter(|r| !r.is_file()) {
        return Err(UserError(format!("--robot {}: no such file", r.display())).into());
    }
    let settings = lab.settings()?;
    let d = discover(path, lab)?;
    d.runs
        .iter()
        .map(|r| compare_run(r, robot, &settings).map_err(classify))
        .collect()
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let cs = comparisons(&a.path, a.robot.as_deref(), &a.lab)?;
    if let Some(dir) = &a.out {
        write_outputs(dir, &cs)?;
    }
    if a.json {
        let runs: Vec<Value> = cs.iter().map(comparison_json).collect();
        println!("{}", json!({ "runs": runs }));
        return Ok(());
    }
    for c in &cs {
        println!("run {} (simulated with {})", c.label, c.robot.display());
        println!(
            "  {:<22} {:>24} {:>12} {:>9}",
            "quantity", "experiment", "simulation", "error %"
        );
        for q in &c.rows {
            println!(
                "  {:<22} {:>12.5} ± {:<9.5} {:>12.5} {:>+9.1}",
                q.quantity, q.experiment.value, q.experiment.uncertainty, q.simulation, q.error_pct
            );
        }
        println!();
    }
    if let Some(dir) = &a.out {
        println!("wrote {}", dir.display());
    }
    Ok(())
}

/// One comparison as JSON.
pub fn comparison_json(c: &Comparison) -> Value {
    let q: Vec<Value> = c
        .rows
        .iter()
        .map(|q| {
            json!({
                "quantity": q.quantity,
                "experiment": q.experiment.value,
                "experiment_uncertainty": q.experiment.uncertainty,
                "simulation": q.simulation,
                "error_pct": q.error_pct,
            })
        })
        .collect();
    json!({"run": c.label, "robot": c.robot.display().to_string(), "quantities": q})
}

/// A file-name-safe form of a run label.
pub fn slug(label: &str) -> String {
    let s: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "run".into()
    } else {
        s
    }
}

/// The SVG of one overlay: measured and simulated against time, the simulation
/// interpolated at the measured times so that both are lines on one time axis.
pub fn overlay_svg(run: &str, o: &Overlay) -> Result<String> {
    Ok(caudal_io::svg_panels(
        &format!("{run}: {}", o.label),
        "time (s)",
        &o.t_experiment,
        &overlay_panel(o),
    )?)
}

fn overlay_panel(o: &Overlay) -> [Panel; 1] {
    [Panel {
        y_label: o.label.clone(),
        series: vec![
            Series {
                label: "experiment".into(),
                values: o.experiment.clone(),
            },
            Series {
                label: "simulation".into(),
                values: resample(&o.t_simulation, &o.simulation, &o.t_experiment),
            },
        ],
    }]
}

/// Linear interpolation of `(t, y)` (increasing `t`) at `at`; `NaN` outside its span.
fn resample(t: &[f64], y: &[f64], at: &[f64]) -> Vec<f64> {
    let mut k = 0;
    at.iter()
        .map(|&q| {
            if t.len() < 2 || !(q >= t[0] && q <= t[t.len() - 1]) {
                return f64::NAN;
            }
            while k + 2 < t.len() && t[k + 1] < q {
                k += 1;
            }
            while k > 0 && t[k] > q {
                k -= 1;
            }
            let (t0, t1) = (t[k], t[k + 1]);
            let w = if t1 > t0 { (q - t0) / (t1 - t0) } else { 0.0 };
            y[k] + w * (y[k + 1] - y[k])
        })
        .collect()
}

fn write_outputs(dir: &Path, cs: &[Comparison]) -> Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| UserError(format!("cannot create {}: {e}", dir.display())))?;
    let mut run = Vec::new();
    let mut quantity = Vec::new();
    let (mut e, mut u, mut s, mut p) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for c in cs {
        for q in &c.rows {
            run.push(c.label.clone());
            quantity.push(q.quantity.to_string());
            e.push(q.experiment.value);
            u.push(q.experiment.uncertainty);
            s.push(q.simulation);
            p.push(q.error_pct);
        }
        for o in &c.overlays {
            let name = format!("{}_{}", slug(&c.label), slug(&o.label));
            let panel = overlay_panel(o);
            for ext in ["svg", "png"] {
                caudal_io::plot_panels(
                    &dir.join(format!("{name}.{ext}")),
                    &format!("{}: {}", c.label, o.label),
                    "time (s)",
                    &o.t_experiment,
                    &panel,
                )?;
            }
        }
    }
    let frame = Frame {
        table: Table::new()
            .with("experiment", e)
            .with("experiment_uncertainty", u)
            .with("simulation", s)
            .with("error_pct", p),
        text: vec![
            TextColumn {
                name: "run".into(),
                values: run,
            },
            TextColumn {
                name: "quantity".into(),
                values: quantity,
            },
        ],
    };
    caudal_io::write_csv_frame(&dir.join("comparison.csv"), &frame)?;
    caudal_io::write_parquet_frame(&dir.join("comparison.parquet"), &frame)?;
    Ok(())
}
