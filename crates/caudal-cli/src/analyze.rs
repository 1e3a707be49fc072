//! `caudal analyze PATH`: swimming metrics of pool recordings (a file, a run folder or a folder
//! of runs), each with its uncertainty; repeated runs are combined with their spread.

use crate::UserError;
use anyhow::Result;
use caudal_lab::analysis::{AnalysisSettings, Metrics};
use caudal_lab::Estimate;
use caudal_study::experiment::{self, Discovery, ExperimentError, Run};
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
    let analysis = experiment::analyze_all(d, &settings).map_err(classify)?;
    if a.json {
        println!("{}", analysis.json(&a.path.display().to_string()));
        return Ok(());
    }
    let d = &analysis.discovery;
    let per_run: Vec<(&Run, &Metrics)> = d.runs.iter().zip(&analysis.runs).collect();
    let combined = analysis.combined.as_ref();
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
