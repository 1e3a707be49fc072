//! Pool runs beside simulations: find the runs under a path, analyse each with
//! [`caudal_lab::analysis`], and simulate the same conditions to compare (percentage errors
//! like Table 3.3, overlaid time series like Fig. 4.10a).
//!
//! # Runs
//! [`discover`] turns a path into runs:
//! - a file is one run of that file alone;
//! - a folder with a `run.toml` ([`RunConditions`]) is one run of the files it names;
//! - any other folder: its files are recognised by content ([`caudal_lab::detect`]); with at
//!   most one file of each kind (motion, load cell, power) they form one run, otherwise each
//!   file is a run of its own. Files that no importer recognises are skipped and listed;
//!   a recognised file that is malformed is an error (with its line and column).
//!
//! Sub-folders are searched in name order, so a folder of repeats
//! (`repeats/run-1`, `repeats/run-2`, …) gives one run each, and [`combine`] sets their
//! metrics together (the spread of the repeats, as Sec. 5.3.4 does).
//!
//! # Comparison
//! [`compare_run`] simulates the run's conditions (its `run.toml`, or a robot file and the gait
//! given), and pairs each measured metric with the simulated one. The measured power is
//! electrical, so it is paired with the simulation's electrical power (and CoT forms). A
//! swimming run with a load-cell log is compared with a second simulation on the thrust rig.
//! The error is `(simulation − experiment) / experiment` in percent (Table 3.3 reports its
//! magnitude).

use crate::case::{run_robot, Case, CaseOutput, StudyError};
use crate::pool::{PoolError, RunConditions};
use caudal_lab::analysis::{self, AnalysisSettings, Metrics};
use caudal_lab::detect::{parse_recording, read_recording, sniff, Format};
use caudal_lab::{Estimate, ForceLog, LabError, MotionTake, PowerLog, Recording};
use caudal_robots::{load_robot, Robot, RobotError};
use std::path::{Path, PathBuf};

/// Errors of finding, analysing and comparing runs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A recording is malformed or cannot give a metric.
    #[error(transparent)]
    Lab(#[from] LabError),
    /// `run.toml` is malformed.
    #[error(transparent)]
    Conditions(#[from] PoolError),
    /// The robot file is invalid.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The simulation failed.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A `run.toml` names a file outside its run folder.
    #[error("{}: {key} = {} is out of range: a file inside the run folder {}", run_toml.display(), path.display(), run_toml.parent().unwrap_or(Path::new(".")).display())]
    OutsideRun {
        /// The run.toml.
        run_toml: PathBuf,
        /// The key, e.g. `files.power`.
        key: String,
        /// The path it gives (resolved against the run folder).
        path: PathBuf,
    },
    /// A folder could not be listed.
    #[error("cannot list {}: {source}", path.display())]
    List {
        /// The folder.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// Nothing to analyse under the path.
    #[error("{}: no recording found (looked for Motive exports, pose, load-cell and power CSV files)", path.display())]
    Empty {
        /// The path.
        path: PathBuf,
    },
    /// A run cannot be simulated: no conditions.
    #[error("{run}: no run.toml beside the recording, so its conditions (gait, duration, mass) are unknown: write one (keys: caudal_study::pool, docs/experiments.md)")]
    NoConditions {
        /// The run.
        run: String,
    },
}

/// One run: its recordings and, if known, its conditions.
#[derive(Clone, Debug)]
pub struct Run {
    /// The run's name: its path relative to the path searched (or the file name).
    pub label: String,
    /// The files read and their formats.
    pub files: Vec<(PathBuf, Format)>,
    /// Motion capture.
    pub motion: Option<MotionTake>,
    /// Load-cell log.
    pub force: Option<ForceLog>,
    /// Power log.
    pub power: Option<PowerLog>,
    /// The conditions (`run.toml`).
    pub conditions: Option<RunConditions>,
}

/// Runs found under a path, and files skipped.
#[derive(Clone, Debug, Default)]
pub struct Discovery {
    /// Runs, in path order.
    pub runs: Vec<Run>,
    /// Files that no importer recognised.
    pub skipped: Vec<PathBuf>,
}

/// Find the runs under `path` (see the module docs). `lever_ratio` overrides the load-cell
/// logs' and `run.toml`'s.
pub fn discover(path: &Path, lever_ratio: Option<f64>) -> Result<Discovery, ExperimentError> {
    let mut d = Discovery::default();
    if path.is_dir() {
        walk(path, path, lever_ratio, &mut d)?;
    } else {
        let conditions = conditions_beside(path)?;
        let lr = lever_ratio.or(conditions.as_ref().and_then(|c| c.lever_ratio));
        let mut run = empty_run(file_label(path), conditions);
        add_file(&mut run, path, lr)?;
        d.runs.push(run);
    }
    if d.runs.is_empty() {
        return Err(ExperimentError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(d)
}

fn file_label(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

fn empty_run(label: String, conditions: Option<RunConditions>) -> Run {
    Run {
        label,
        files: Vec::new(),
        motion: None,
        force: None,
        power: None,
        conditions,
    }
}

fn conditions_beside(file: &Path) -> Result<Option<RunConditions>, ExperimentError> {
    let p = file.parent().unwrap_or(Path::new(".")).join("run.toml");
    Ok(if p.is_file() {
        Some(RunConditions::load(&p)?)
    } else {
        None
    })
}

fn add_file(run: &mut Run, path: &Path, lever_ratio: Option<f64>) -> Result<(), ExperimentError> {
    let (format, rec) = read_recording(path, lever_ratio)?;
    add(run, path, format, rec);
    Ok(())
}

/// Add a file already read (the folder walk reads each file once, to recognise it).
fn add_text(
    run: &mut Run,
    path: &Path,
    text: &str,
    lever_ratio: Option<f64>,
) -> Result<(), ExperimentError> {
    let (format, rec) = parse_recording(text, lever_ratio).map_err(|e| e.in_file(path))?;
    add(run, path, format, rec);
    Ok(())
}

fn add(run: &mut Run, path: &Path, format: Format, rec: Recording) {
    run.files.push((path.to_path_buf(), format));
    match rec {
        Recording::Motion(m) => run.motion = Some(m),
        Recording::Force(f) => run.force = Some(f),
        Recording::Power(p) => run.power = Some(p),
    }
}

fn relative(root: &Path, p: &Path) -> String {
    let r = p.strip_prefix(root).unwrap_or(p);
    let s = r.to_string_lossy().replace('\\', "/");
    if s.is_empty() {
        file_label(p)
    } else {
        s
    }
}

fn walk(
    root: &Path,
    dir: &Path,
    lever_ratio: Option<f64>,
    d: &mut Discovery,
) -> Result<(), ExperimentError> {
    let list = |e| ExperimentError::List {
        path: dir.to_path_buf(),
        source: e,
    };
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(list)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    let label = relative(root, dir);
    let run_toml = dir.join("run.toml");
    if run_toml.is_file() {
        let c = RunConditions::load(&run_toml)?;
        let lr = lever_ratio.or(c.lever_ratio);
        let named = std::iter::once(("take", Some(&c.files.take)))
            .chain([
                ("loadcell", c.files.loadcell.as_ref()),
                ("power", c.files.power.as_ref()),
            ])
            .filter_map(|(k, p)| Some((k, p?)));
        let inside = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        let mut files = Vec::new();
        for (key, f) in named {
            // A run names its own files: a path leaving the run folder is refused unread.
            let at = f.canonicalize().unwrap_or_else(|_| f.clone());
            if !at.starts_with(&inside) {
                return Err(ExperimentError::OutsideRun {
                    run_toml,
                    key: format!("files.{key}"),
                    path: f.clone(),
                });
            }
            files.push(f.clone());
        }
        let mut run = empty_run(label, Some(c));
        for f in &files {
            add_file(&mut run, f, lr)?;
        }
        d.runs.push(run);
    } else {
        // Recognise the files by content; unreadable or unrecognised ones are skipped.
        let mut found: Vec<(PathBuf, Format, String)> = Vec::new();
        for p in entries.iter().filter(|p| p.is_file()) {
            let Ok(text) = std::fs::read_to_string(p) else {
                d.skipped.push(p.clone());
                continue;
            };
            match sniff(&text) {
                Some(f) => found.push((p.clone(), f, text)),
                None => d.skipped.push(p.clone()),
            }
        }
        let kind = |f: Format| match f {
            Format::Motive | Format::Track => 0,
            Format::LoadCell => 1,
            Format::Power => 2,
        };
        let one_each = (0..3).all(|k| found.iter().filter(|(_, f, _)| kind(*f) == k).count() <= 1);
        if one_each && !found.is_empty() {
            let mut run = empty_run(label, None);
            for (p, _, text) in &found {
                add_text(&mut run, p, text, lever_ratio)?;
            }
            d.runs.push(run);
        } else {
            for (p, _, text) in &found {
                let mut run = empty_run(relative(root, p), None);
                add_text(&mut run, p, text, lever_ratio)?;
                d.runs.push(run);
            }
        }
    }
    for sub in entries.iter().filter(|p| p.is_dir()) {
        walk(root, sub, lever_ratio, d)?;
    }
    Ok(())
}

/// The analysis settings of a run: `base`, with the mass, body length and beat frequency of
/// its conditions where `base` leaves them open.
pub fn settings_for(run: &Run, base: &AnalysisSettings) -> AnalysisSettings {
    let mut s = base.clone();
    if let Some(c) = &run.conditions {
        s.mass_kg = s.mass_kg.or(Some(c.mass_kg));
        s.body_length_m = s.body_length_m.or(Some(c.body_length_m));
        s.frequency_hz = s.frequency_hz.or(Some(c.gait.frequency_hz));
    }
    s
}

/// Analyse one run.
pub fn analyze_run(run: &Run, base: &AnalysisSettings) -> Result<Metrics, ExperimentError> {
    let s = settings_for(run, base);
    Ok(analysis::analyze(
        run.motion.as_ref(),
        run.force.as_ref(),
        run.power.as_ref(),
        &s,
    )?)
}

/// The metrics of repeated runs together (mean of the runs, spread across them).
pub fn combine(metrics: &[Metrics]) -> Metrics {
    analysis::combine_runs(metrics)
}

/// One quantity measured and simulated.
#[derive(Clone, Debug, PartialEq)]
pub struct ComparedQuantity {
    /// Key, named by quantity and unit (`speed_m_s`).
    pub quantity: &'static str,
    /// Measured value and uncertainty.
    pub experiment: Estimate,
    /// Simulated value.
    pub simulation: f64,
    /// `(simulation − experiment) / experiment`, %.
    pub error_pct: f64,
}

/// A measured and a simulated time series of one quantity, for overlaid plots.
#[derive(Clone, Debug, PartialEq)]
pub struct Overlay {
    /// Axis label with unit (`"speed (m/s)"`).
    pub label: String,
    /// Measured times, s.
    pub t_experiment: Vec<f64>,
    /// Measured values (`NaN` where missing).
    pub experiment: Vec<f64>,
    /// Simulated times, s.
    pub t_simulation: Vec<f64>,
    /// Simulated values.
    pub simulation: Vec<f64>,
}

/// A run set beside its simulation.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// The run's label.
    pub label: String,
    /// The measured metrics.
    pub measured: Metrics,
    /// Quantity by quantity (those both sides have).
    pub rows: Vec<ComparedQuantity>,
    /// Overlaid time series.
    pub overlays: Vec<Overlay>,
    /// The robot file simulated.
    pub robot: PathBuf,
}

/// Simulate the conditions of `run` and compare. `robot` overrides the robot file of its
/// conditions.
pub fn compare_run(
    run: &Run,
    robot: Option<&Path>,
    base: &AnalysisSettings,
) -> Result<Comparison, ExperimentError> {
    let c = run
        .conditions
        .as_ref()
        .ok_or_else(|| ExperimentError::NoConditions {
            run: run.label.clone(),
        })?;
    let robot_path = robot
        .map(Path::to_path_buf)
        .unwrap_or_else(|| c.robot.clone());
    let model: Robot = load_robot(&robot_path)?;
    let case: Case = c.case(&model);
    let sim = run_robot(&model, &case)?;
    // Thrust: the rig run itself, or a second run on the rig for a swimming run.
    let rig = if run.force.is_some() && !case.thrust_test {
        let mut k = case.clone();
        k.thrust_test = true;
        Some(run_robot(&model, &k)?)
    } else {
        None
    };
    let measured = analyze_run(run, base)?;
    let rows = pair(&measured, &sim, rig.as_ref(), case.thrust_test);
    let overlays = overlays(run, &sim, rig.as_ref(), &settings_for(run, base));
    Ok(Comparison {
        label: run.label.clone(),
        measured,
        rows,
        overlays,
        robot: robot_path,
    })
}

fn pair(
    m: &Metrics,
    sim: &CaseOutput,
    rig: Option<&CaseOutput>,
    thrust_test: bool,
) -> Vec<ComparedQuantity> {
    // The simulation keyed as a measurement (`Summary::measured`): electrical power and CoT,
    // thrust from the rig run when there is one.
    let mut view = sim.summary.measured();
    if let Some(r) = rig.filter(|_| !thrust_test) {
        view.thrust_n = r.summary.measured().thrust_n;
    }
    let simulated: Vec<(&'static str, Option<f64>)> = view
        .entries()
        .into_iter()
        .map(|(k, e)| (k, e.map(|e| e.value)))
        .collect();
    let measured = m.entries();
    let mut rows = Vec::new();
    for (key, sv) in simulated {
        let Some(sv) = sv.filter(|v| v.is_finite()) else {
            continue;
        };
        let Some(e) = measured
            .iter()
            .find(|(k, _)| *k == key)
            .and_then(|(_, e)| *e)
        else {
            continue;
        };
        let error_pct = if e.value != 0.0 {
            100.0 * (sv - e.value) / e.value.abs()
        } else {
            f64::NAN
        };
        rows.push(ComparedQuantity {
            quantity: key,
            experiment: e,
            simulation: sv,
            error_pct,
        });
    }
    rows
}

fn overlays(
    run: &Run,
    sim: &CaseOutput,
    rig: Option<&CaseOutput>,
    s: &AnalysisSettings,
) -> Vec<Overlay> {
    let tr = &sim.trajectory;
    let mut out = Vec::new();
    if let Some(m) = &run.motion {
        let body = s
            .body
            .as_ref()
            .and_then(|n| m.bodies.iter().find(|b| &b.name == n))
            .or(m.bodies.first());
        if let Some(b) = body {
            if let Ok(v) = analysis::filtered_velocity(b, s) {
                let speed: Vec<f64> = tr.u.iter().zip(&tr.v).map(|(u, v)| u.hypot(*v)).collect();
                out.push(Overlay {
                    label: "speed (m/s)".into(),
                    t_experiment: v.t.clone(),
                    experiment: v.speed_m_s.clone(),
                    t_simulation: tr.t.clone(),
                    simulation: speed,
                });
            }
            let tip = s
                .fin_marker
                .as_ref()
                .and_then(|n| m.markers.iter().find(|p| &p.name == n))
                .or_else(|| m.markers.iter().find(|p| p.name == "fin_tip"));
            if let Some(tip) = tip {
                out.push(Overlay {
                    label: "fin-tip lateral offset (m)".into(),
                    t_experiment: tip.t.clone(),
                    experiment: analysis::fin_tip_lateral(b, tip),
                    t_simulation: tr.t.clone(),
                    simulation: tr.tip_lateral.clone(),
                });
            }
        }
    }
    if let Some(f) = &run.force {
        let r = rig.map_or(tr, |r| &r.trajectory);
        out.push(Overlay {
            label: "thrust (N)".into(),
            t_experiment: f.t.clone(),
            experiment: f.thrust_n(),
            t_simulation: r.t.clone(),
            simulation: r.thrust.clone(),
        });
    }
    if let Some(p) = &run.power {
        out.push(Overlay {
            label: "electrical power (W)".into(),
            t_experiment: p.t.clone(),
            experiment: p.total_power_w(),
            t_simulation: tr.t.clone(),
            simulation: tr.electrical_power.clone(),
        });
    }
    out
}

/// Every run found under a path, analysed: per-run metrics and, for several runs, their
/// combination (what `caudal analyze` reports).
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The runs found and the files skipped.
    pub discovery: Discovery,
    /// The metrics of each run, in the order of `discovery.runs`.
    pub runs: Vec<Metrics>,
    /// The runs combined (mean, spread) when there are several.
    pub combined: Option<Metrics>,
}

/// Analyse every run of a discovery with `settings` (each run's `run.toml` adds its own).
pub fn analyze_all(
    discovery: Discovery,
    settings: &AnalysisSettings,
) -> Result<Analysis, ExperimentError> {
    let runs = discovery
        .runs
        .iter()
        .map(|r| analyze_run(r, settings))
        .collect::<Result<Vec<_>, _>>()?;
    let combined = (runs.len() > 1).then(|| combine(&runs));
    Ok(Analysis {
        discovery,
        runs,
        combined,
    })
}

impl Analysis {
    /// The object `caudal analyze --json` prints: the metrics (combined over the runs when
    /// there are several), each with an `_uncertainty` twin, `path` (as given), `runs` (each
    /// run's metrics, label and files) and `skipped` (files no importer recognises).
    pub fn json(&self, path: &str) -> serde_json::Value {
        use serde_json::{json, Value};
        let mut top = match (&self.combined, self.runs.first()) {
            (Some(c), _) => metrics_json(c),
            (None, Some(m)) => metrics_json(m),
            (None, None) => serde_json::Map::new(),
        };
        top.insert("path".into(), json!(path));
        let runs: Vec<Value> = self
            .discovery
            .runs
            .iter()
            .zip(&self.runs)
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
            json!(self
                .discovery
                .skipped
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()),
        );
        Value::Object(top)
    }
}

/// The metrics as JSON keys (`speed_m_s`, `speed_m_s_uncertainty`, …, `cycles`, the steady
/// window and the notes).
pub fn metrics_json(m: &Metrics) -> serde_json::Map<String, serde_json::Value> {
    use serde_json::{json, Value};
    let mut o = serde_json::Map::new();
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
