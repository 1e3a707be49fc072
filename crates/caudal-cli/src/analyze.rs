//! `caudal analyze PATH`: swimming metrics of pool recordings (a file, a run folder or a folder
//! of runs), each with its uncertainty; repeated runs are combined with their spread.

use crate::UserError;
use anyhow::Result;
use caudal_lab::analysis::{AnalysisSettings, Metrics};
use caudal_lab::Estimate;
use caudal_study::experiment::{self, Discovery, ExperimentError, Run};
use serde_json::{json, Map, Value};
use std::path::PathBuf;

/// Options shared by `analyze` and `compare`: what the recordings do not say.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct LabOptions {
    /// Robot mass for the CoT, kg (default: the run's run.toml).
    #[arg(long)]
    pub mass_kg: Option<f64>,
    /// Body length for BL-normalised speed, m (default: the run's run.toml).
    #[arg(long)]
    pub body_length_m: Option<f64>,
    /// Beat frequency, Hz (default: run.toml, else detected from the recording).
    #[arg(long)]
    pub frequency_hz: Option<f64>,
    /// Lever ratio of the thrust rig (overrides the load-cell log's and run.toml's).
    #[arg(long)]
    pub lever_ratio: Option<f64>,
    /// Rigid body to analyse (default: the first in the take).
    #[arg(long)]
    pub body: Option<String>,
    /// Fin-tip marker (default: see `caudal_lab::analysis`).
    #[arg(long)]
    pub fin_marker: Option<String>,
    /// Longest tracking dropout bridged by interpolation, s.
    #[arg(long)]
    pub max_gap_s: Option<f64>,
}

impl LabOptions {
    /// The analysis settings, checked.
    pub fn settings(&self) -> Result<AnalysisSettings> {
        let positive = |name: &str, v: Option<f64>| -> Result<()> {
            match v {
                Some(x) if !(x.is_finite() && x > 0.0) => {
                    Err(UserError(format!("{name} = {x} is out of range: {name} > 0")).into())
                }
                _ => Ok(()),
            }
        };
        positive("--mass-kg", self.mass_kg)?;
        positive("--body-length-m", self.body_length_m)?;
        positive("--frequency-hz", self.frequency_hz)?;
        positive("--lever-ratio", self.lever_ratio)?;
        positive("--max-gap-s", self.max_gap_s)?;
        let mut s = AnalysisSettings {
            body: self.body.clone(),
            fin_marker: self.fin_marker.clone(),
            frequency_hz: self.frequency_hz,
            mass_kg: self.mass_kg,
            body_length_m: self.body_length_m,
            ..AnalysisSettings::default()
        };
        if let Some(g) = self.max_gap_s {
            s.max_gap_s = g;
        }
        Ok(s)
    }
}

/// Options of `caudal analyze`.
#[derive(clap::Args)]
pub struct Args {
    /// A recording (Motive export, pose, load-cell or power CSV), a run folder or a folder of
    /// runs; formats are recognised from the content.
    path: PathBuf,
    #[command(flatten)]
    lab: LabOptions,
    /// Print one JSON object: the metrics (combined over the runs when there are several),
    /// each with an `_uncertainty` twin, and `runs`, the metrics of each run.
    #[arg(long)]
    json: bool,
}

/// Map an experiment error to a user error where the user can fix it.
pub fn classify(e: ExperimentError) -> anyhow::Error {
    match e {
        ExperimentError::Study(s) => crate::classify(s),
        other => UserError(other.to_string()).into(),
    }
}

/// Find the runs under a path.
pub fn discover(path: &std::path::Path, lab: &LabOptions) -> Result<Discovery> {
    if !path.exists() {
        return Err(UserError(format!("{}: no such file or folder", path.display())).into());
    }
    experiment::discover(path, lab.lever_ratio).map_err(classify)
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let settings = a.lab.settings()?;
    let d = discover(&a.path, &a.lab)?;
    let mut per_run: Vec<(&Run, Metrics)> = Vec::new();
    for r in &d.runs {
        let m = experiment::analyze_run(r, &settings).map_err(classify)?;
        per_run.push((r, m));
    }
    let combined = if per_run.len() > 1 {
        let ms: Vec<Metrics> = per_run.iter().map(|(_, m)| m.clone()).collect();
        Some(experiment::combine(&ms))
    } else {
        None
    };
    if a.json {
        let mut top = match &combined {
            Some(c) => metrics_json(c),
            None => metrics_json(&per_run[0].1),
        };
        top.insert("path".into(), json!(a.path.display().to_string()));
        let runs: Vec<Value> = per_run
            .iter()
            .map(|(r, m)| {
                let mut o = metrics_json(m);
                o.insert("run".into(), json!(r.label));
                o.insert(
                    "files".into(),
                    json!(r
                        .files
                        .iter()
                        .map(|(p, f)| json!({"path": p.display().to_string(), "format": f.name()}))
                        .collect::<Vec<_>>()),
                );
                Value::Object(o)
            })
            .collect();
        top.insert("runs".into(), Value::Array(runs));
        top.insert(
            "skipped".into(),
            json!(d
                .skipped
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()),
        );
        println!("{}", Value::Object(top));
        return Ok(());
    }
    for (r, m) in &per_run {
        let files: Vec<String> = r
            .files
            .iter()
            .map(|(p, f)| format!("{} ({})", p.display(), f.name()))
            .collect();
        println!("run {}: {}", r.label, files.join(", "));
        print_metrics(m);
        println!();
    }
    if let Some(c) = &combined {
        println!(
            "all {} runs together (mean; ± half the spread across runs or their own uncertainty):",
            per_run.len()
        );
        print_metrics(c);
    }
    if !d.skipped.is_empty() {
        eprintln!("skipped {} file(s) no importer recognises", d.skipped.len());
    }
    Ok(())
}

/// The metrics as JSON keys (`speed_m_s`, `speed_m_s_uncertainty`, …).
pub fn metrics_json(m: &Metrics) -> Map<String, Value> {
    let mut o = Map::new();
    for (k, e) in m.entries() {
        match e {
            Some(e) => {
                o.insert(k.to_string(), json!(e.value));
                o.insert(format!("{k}_uncertainty"), json!(e.uncertainty));
            }
            None => {
                o.insert(k.to_string(), Value::Null);
            }
        }
    }
    o.insert("cycles".into(), json!(m.cycles));
    o.insert("steady_from_s".into(), json!(m.steady_from_s));
    o.insert("steady_to_s".into(), json!(m.steady_to_s));
    o.insert("notes".into(), json!(m.notes));
    o
}

fn print_metrics(m: &Metrics) {
    for (k, e) in m.entries() {
        if let Some(Estimate {
            value,
            uncertainty,
            samples,
        }) = e
        {
            println!("  {k:<22} {value:>12.5} ± {uncertainty:<10.5} ({samples} samples)");
        }
    }
    if let (Some(a), Some(b)) = (m.steady_from_s, m.steady_to_s) {
        println!(
            "  steady window          {a:.2} … {b:.2} s, {} cycles",
            m.cycles
        );
    }
    for n in &m.notes {
        println!("  note: {n}");
    }
}
