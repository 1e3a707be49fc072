//! Study files and sweeps.
//!
//! A study names a robot file, fixed overrides and a grid of parameters. Every parameter is a
//! dotted path into the robot file (`fin.length_m`, `tail.drag_coefficient`, `gait.bias_deg`)
//! or one of the aliases `amplitude_deg`, `frequency_hz`, `phase_lag_deg`, `bias_deg`
//! (`gait.*`), `current_m_s` (`fluid.current_m_s`) and `duration_s` (`simulation.duration_s`),
//! plus derived keys: `fin.area_m2` (keeps the fin's area: `L2 = 2S/L − L1`, Sec. 3.6),
//! `undulating_joints` (rebuilds the tail with that many undulating joints at the same tail
//! length, Sec. 3.5), `bistable` (the bistable fish's mode, 0 or 1) and `fin_vortex` (the fin's
//! fluid model: 0 = `fin.fluid = "strip"`, 1 = `"vortex"`). `duration_cycles` (in `[set]` or as a parameter) runs each case for that
//! many beat periods of its own frequency instead of fixed seconds (`duration_s = cycles / f`),
//! so that low and high frequencies get the same number of beats to settle; it excludes
//! `duration_s`. Case `k` is a pure function of the study and `k` (row-major over the
//! parameters, the first slowest), so sweeps are deterministic, resumable and shardable.
//! Top-level `thrust_test = true` clamps the head in every case; `joint_model = "servo"`
//! puts speed-limited servos between the commands and the joints (or the mechanism).
//!
//! ```toml
//! robot = "../robots/tadpole-n3.toml"
//! [set]
//! duration_s = 20.0
//! [[parameter]]
//! name = "frequency_hz"
//! values = [1.1, 1.4, 1.7, 2.0]
//! [[parameter]]
//! name = "amplitude_deg"
//! range = [20.0, 40.0, 5.0]   # start, stop (inclusive), step
//! ```

use crate::case::{cycles_duration, run_robot, Case, StudyError};
use caudal_io::{Cell, CsvReader, CsvRecord, CsvSyntaxKind, CsvWriter};
use caudal_robots::spec::JointModel;
use caudal_robots::{robot_from_table, Robot, RobotError, RobotFile};
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::{BTreeMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// A study file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// Name.
    #[serde(default)]
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Robot file, relative to the study file.
    pub robot: PathBuf,
    /// Fixed overrides applied to every case.
    #[serde(default)]
    pub set: BTreeMap<String, f64>,
    /// Swept parameters.
    #[serde(default)]
    pub parameter: Vec<ParameterSpec>,
    /// Optimisation settings (`caudal optimize`).
    #[serde(default)]
    pub optimize: Option<OptimizeSpec>,
    /// Clamp the head on the thrust rig in every case (thrust studies, Figs. 3.6, 5.20).
    #[serde(default)]
    pub thrust_test: bool,
    /// How joints (or the mechanism's servos) follow their commands in every case: `"ideal"`
    /// or `"servo"` (speed-limited servos); the robot file's `simulation.joint_model` if absent.
    #[serde(default)]
    pub joint_model: Option<JointModel>,
}

/// One swept parameter: explicit values or an inclusive range with a step.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// Parameter key.
    pub name: String,
    /// Explicit values.
    #[serde(default)]
    pub values: Option<Vec<f64>>,
    /// `[start, stop, step]`, stop included.
    #[serde(default)]
    pub range: Option<[f64; 3]>,
}

/// Which performance index to maximise.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum IndexKind {
    /// δ = c1 v/v_max + c2 P_min/P (eq. 3.25).
    #[default]
    SpeedPower,
    /// δ = c1 v/v_max + c2 CoT_min/CoT (eq. 4.47).
    SpeedCot,
}

/// Which power a power index or CoT uses (`power` in `[optimize]`, `rule_power` in a
/// modulation study).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum PowerModel {
    /// The mechanical servo power Σ|τᵢ φ̇ᵢ| (eqs. 3.26, 4.46), what the thesis's equations say.
    #[default]
    Mechanical,
    /// The servos' electrical power (their DC model with idle current), what the thesis's
    /// experiments measure; it keeps a part that does not vanish at low frequency.
    Electrical,
}

impl PowerModel {
    /// The results column of the mean power, W.
    pub fn power_key(self) -> &'static str {
        match self {
            PowerModel::Mechanical => "mean_power_w",
            PowerModel::Electrical => "electrical_power_w",
        }
    }
    /// The results column of the (dimensionless, eq. 3.24) CoT.
    pub fn cot_key(self) -> &'static str {
        match self {
            PowerModel::Mechanical => "cot",
            PowerModel::Electrical => "cot_electrical",
        }
    }
}

/// Settings of `caudal optimize`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OptimizeSpec {
    /// Index.
    #[serde(default)]
    pub index: IndexKind,
    /// Weight of speed.
    pub c1: f64,
    /// Weight of power (or CoT).
    pub c2: f64,
    /// Which power the index uses: `"mechanical"` (default, eqs. 3.26, 4.46) or
    /// `"electrical"` (the servo model's).
    #[serde(default)]
    pub power: PowerModel,
    /// Refine the grid optimum with Nelder–Mead over the `range` parameters.
    #[serde(default = "yes")]
    pub refine: bool,
    /// Nelder–Mead iteration limit.
    #[serde(default = "default_iters")]
    pub max_iterations: u64,
    /// Other study files (relative to this one) whose grids join the normalisation of
    /// `v_max` and `P_min`, so that indices compare across designs (e.g. the four tails of
    /// Table 3.5, ambiguity A09).
    #[serde(default)]
    pub normalise_with: Vec<PathBuf>,
    /// Optimise separately for each value of this parameter, normalising within each group
    /// (e.g. `frequency_hz` for the regulation rule L_ss(f) of eq. 4.48, normalised per
    /// (A, f) as in Fig. 4.17).
    #[serde(default)]
    pub per: Option<String>,
}

fn yes() -> bool {
    true
}
fn default_iters() -> u64 {
    60
}

/// Most values one parameter may take.
pub const MAX_VALUES: usize = 1_000_000;

/// Most cases a sweep runs unless told otherwise ([`SweepOptions::max_cases`]): 10⁶, about a
/// day of 20-s tadpole cases on two cores, and 10⁶ rows of results.
pub const DEFAULT_MAX_CASES: usize = 1_000_000;

/// How a sweep runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SweepOptions {
    /// Run only the cases `k` with `k mod N = K` for `(K, N)`.
    pub shard: (usize, usize),
    /// Refuse a study of more cases than this (counted before anything is allocated).
    pub max_cases: usize,
    /// Remove the results of another study found in the output folder instead of refusing.
    pub fresh: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            shard: (0, 1),
            max_cases: DEFAULT_MAX_CASES,
            fresh: false,
        }
    }
}

/// A finished sweep: its rows (sorted by case) and what it found and repaired on the way.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepReport {
    /// All rows of the shard, sorted by case.
    pub rows: Vec<Row>,
    /// Notes for the user (e.g. duplicated rows removed on resume).
    pub notes: Vec<String>,
}

/// A loaded study.
#[derive(Clone, Debug)]
pub struct Study {
    /// The file's contents.
    pub spec: StudySpec,
    /// Path of the robot file.
    pub robot_path: PathBuf,
    pub(crate) robot: toml::Table,
    /// Parameter names and their values.
    pub params: Vec<(String, Vec<f64>)>,
    /// The study file's folder.
    pub dir: PathBuf,
}

/// Metric columns of a results file, in order: the keys of a summary
/// (`caudal_core::Summary::entries`, where the mapping is written once) without the window.
pub const METRICS: [&str; 20] = caudal_core::metrics::COLUMN_KEYS;

/// One finished case.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Case index.
    pub case: usize,
    /// Parameter values.
    pub values: Vec<f64>,
    /// Metrics in [`METRICS`] order (NaN where undefined or failed).
    pub metrics: Vec<f64>,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Error text if the case could not run.
    pub error: Option<String>,
}

impl Row {
    /// A metric by name.
    pub fn metric(&self, name: &str) -> f64 {
        METRICS
            .iter()
            .position(|m| *m == name)
            .map_or(f64::NAN, |i| self.metrics[i])
    }
}

fn alias(name: &str) -> &str {
    match name {
        "amplitude_deg" | "frequency_hz" | "phase_lag_deg" | "bias_deg" => match name {
            "amplitude_deg" => "gait.amplitude_deg",
            "frequency_hz" => "gait.frequency_hz",
            "phase_lag_deg" => "gait.phase_lag_deg",
            _ => "gait.bias_deg",
        },
        "current_m_s" => "fluid.current_m_s",
        "stroke_ratio" => "gait.stroke_ratio",
        "gamma_m" => "gait.gamma_m",
        "delta_l_m" => "gait.delta_l_m",
        "duration_s" => "simulation.duration_s",
        other => other,
    }
}

/// The study key that runs each case for a number of beat cycles (see the module docs).
pub const DURATION_CYCLES: &str = "duration_cycles";

fn bad(field: &str, msg: impl Into<String>) -> StudyError {
    StudyError::field(field, "", msg)
}

/// A derived 0/1 key: set `table.key` of the robot file to `names[v]`.
fn set_choice(
    t: &mut toml::Table,
    field: &str,
    v: f64,
    (table, key): (&str, &str),
    names: [&str; 2],
) -> Result<(), StudyError> {
    let name = if v == 0.0 {
        names[0]
    } else if v == 1.0 {
        names[1]
    } else {
        return Err(bad(field, format!("0 ({}) or 1 ({})", names[0], names[1])));
    };
    match t.get_mut(table) {
        Some(toml::Value::Table(tt)) => {
            tt.insert(key.into(), toml::Value::String(name.into()));
            Ok(())
        }
        _ => Err(bad(field, format!("a robot file with a [{table}] table"))),
    }
}

/// Set a dotted path in a TOML table; integers keep integer type.
fn set_path(t: &mut toml::Table, path: &str, v: f64) -> Result<(), StudyError> {
    let mut parts = path.split('.').peekable();
    let mut cur = t;
    while let Some(p) = parts.next() {
        if parts.peek().is_none() {
            let is_int = matches!(cur.get(p), Some(toml::Value::Integer(_)));
            let val = if is_int {
                if v.fract() != 0.0 {
                    return Err(StudyError::field(path, v, "an integer"));
                }
                toml::Value::Integer(v as i64)
            } else {
                toml::Value::Float(v)
            };
            cur.insert(p.to_string(), val);
            return Ok(());
        }
        let next = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match next {
            toml::Value::Table(t) => t,
            _ => return Err(bad(path, format!("'{p}' is not a table in the robot file"))),
        };
    }
    Ok(())
}

impl Study {
    /// Read and check a study file.
    pub fn load(path: &Path) -> Result<Self, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|source| StudyError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Check the text of a study file as if read from `path` (which anchors its robot file
    /// and labels errors).
    pub fn parse(text: &str, path: &Path) -> Result<Self, StudyError> {
        let spec: StudySpec =
            toml::from_str(text).map_err(|e| StudyError::parse(path, text, &e))?;
        Self::from_spec(spec, path).map_err(|e| e.in_file(path, text))
    }

    /// Check a parsed study file (`path` anchors the robot file and labels errors).
    fn from_spec(spec: StudySpec, path: &Path) -> Result<Self, StudyError> {
        let robot_path = path.parent().unwrap_or(Path::new(".")).join(&spec.robot);
        let rtext = std::fs::read_to_string(&robot_path).map_err(|e| {
            StudyError::Robot(caudal_robots::RobotError::Read {
                path: robot_path.clone(),
                source: e,
            })
        })?;
        let robot: toml::Table = toml::from_str(&rtext).map_err(|e| {
            StudyError::Robot(caudal_robots::RobotError::Parse {
                path: robot_path.clone(),
                message: e.to_string().trim_end().replace('\n', " "),
            })
        })?;
        let mut params = Vec::new();
        for (i, p) in spec.parameter.iter().enumerate() {
            let field = format!("parameter[{i}] ({})", p.name);
            let values = match (&p.values, &p.range) {
                (Some(v), None) if !v.is_empty() => {
                    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                        return Err(StudyError::field(
                            format!("parameter[{i}].values ({})", p.name),
                            x,
                            "finite numbers",
                        ));
                    }
                    v.clone()
                }
                (None, Some(r @ [a, b, s])) => {
                    let field = format!("parameter[{i}].range ({})", p.name);
                    let shown = format!("[{a}, {b}, {s}]");
                    if !(r.iter().all(|x| x.is_finite()) && *s > 0.0 && b >= a) {
                        return Err(StudyError::field(
                            field,
                            shown,
                            "[start, stop, step] of finite numbers with step > 0 and stop ≥ start",
                        ));
                    }
                    // Counted before anything is allocated.
                    let n = ((b - a) / s + 1e-9).floor() + 1.0;
                    if n > MAX_VALUES as f64 {
                        return Err(StudyError::field(
                            field,
                            shown,
                            format!("at most {MAX_VALUES} values (this range has {n:.3e})"),
                        ));
                    }
                    let vals: Vec<f64> = (0..n as usize).map(|k| a + k as f64 * s).collect();
                    // A step below the resolution of the numbers gives repeated values.
                    if vals.windows(2).any(|w| w[1] <= w[0]) {
                        return Err(StudyError::field(
                            field,
                            shown,
                            "a step the numbers can resolve (each value larger than the last)",
                        ));
                    }
                    vals
                }
                _ => {
                    return Err(bad(
                        &field,
                        "exactly one of values = [...] or range = [start, stop, step]",
                    ))
                }
            };
            if params
                .iter()
                .any(|(n, _): &(String, Vec<f64>)| n == &p.name)
            {
                return Err(bad(&field, "each parameter once"));
            }
            params.push((p.name.clone(), values));
        }
        if let Some(o) = &spec.optimize {
            if !(o.c1 >= 0.0 && o.c2 >= 0.0 && (o.c1 + o.c2 - 1.0).abs() < 1e-9) {
                return Err(bad(
                    "optimize.c1, optimize.c2",
                    "c1, c2 in [0, 1] with c1 + c2 = 1",
                ));
            }
        }
        let has = |k: &str| spec.set.contains_key(k) || params.iter().any(|(n, _)| n == k);
        if has(DURATION_CYCLES) && (has("duration_s") || has("simulation.duration_s")) {
            return Err(bad(
                DURATION_CYCLES,
                "either duration_cycles (beat periods) or duration_s (seconds), not both",
            ));
        }
        let cycle_values = spec.set.get(DURATION_CYCLES).into_iter().chain(
            params
                .iter()
                .filter(|(n, _)| n == DURATION_CYCLES)
                .flat_map(|(_, v)| v.iter()),
        );
        for &c in cycle_values {
            cycles_duration(DURATION_CYCLES, c, 1.0)?;
        }
        let s = Self {
            spec,
            robot_path,
            robot,
            params,
            dir: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        };
        // Fail early on a bad parameter: build the first case.
        if s.n_cases() > 0 {
            s.case_robot(0)?;
        }
        Ok(s)
    }

    /// Number of cases (saturating at `usize::MAX`).
    pub fn n_cases(&self) -> usize {
        self.params
            .iter()
            .try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()))
            .unwrap_or(usize::MAX)
    }

    /// Parameter values of case `k` (row-major, first parameter slowest).
    pub fn case_values(&self, k: usize) -> Vec<f64> {
        let mut rem = k;
        let mut out = vec![0.0; self.params.len()];
        for (i, (_, v)) in self.params.iter().enumerate().rev() {
            out[i] = v[rem % v.len()];
            rem /= v.len();
        }
        out
    }

    /// The robot file with fixed overrides and the given parameter values applied.
    pub fn robot_with(&self, values: &[(String, f64)]) -> Result<Robot, StudyError> {
        let mut t = self.robot.clone();
        let mut all: Vec<(String, f64)> =
            self.spec.set.iter().map(|(k, v)| (k.clone(), *v)).collect();
        all.extend(values.iter().cloned());
        let mut area = None;
        let mut undulating = None;
        for (k, v) in &all {
            match k.as_str() {
                "fin.area_m2" => area = Some(*v),
                // A run length in beats, not a robot key: turned into seconds per case.
                DURATION_CYCLES => {}
                "undulating_joints" => undulating = Some(*v),
                // The stiffness fish's free spring length in mm (Figs. 4.11, 4.14 axes).
                "free_length_mm" => set_path(&mut t, "spring.free_length_m", *v * 1e-3)?,
                // The bistable fish's mode: 0 = monostable arc, 1 = bistable path (Sec. 5.2).
                "bistable" => {
                    set_choice(&mut t, k, *v, ("gait", "kind"), ["monostable", "bistable"])?
                }
                // The fin's fluid model: 0 = quasi-steady strips, 1 = the unsteady vortex fin.
                "fin_vortex" => set_choice(&mut t, k, *v, ("fin", "fluid"), ["strip", "vortex"])?,
                _ => set_path(&mut t, alias(k), *v)?,
            }
        }
        if (undulating.is_some() || area.is_some())
            && matches!(t.get("kind"), Some(toml::Value::String(k)) if k != "chain")
        {
            return Err(bad(
                if area.is_some() {
                    "fin.area_m2"
                } else {
                    "undulating_joints"
                },
                "a chain robot (this derived parameter reshapes the tadpole's tail)",
            ));
        }
        if let Some(n) = undulating {
            set_undulating(&mut t, n)?;
        }
        let with_params = |e: RobotError| match e {
            RobotError::Parse { path, message } => RobotError::Parse {
                path,
                message: format!("with the study's parameters: {message}"),
            },
            other => other,
        };
        let mut robot = robot_from_table(t, &self.robot_path).map_err(with_params)?;
        if let (Some(s), Some(file)) = (area, robot.get_mut::<RobotFile>()) {
            file.fin.trailing_edge_m = 2.0 * s / file.fin.length_m - file.fin.leading_edge_m; // Sec. 3.6
            if file.fin.trailing_edge_m < 0.0 {
                return Err(bad(
                    "fin.area_m2",
                    format!(
                        "an area that keeps L2 = 2S/L − L1 ≥ 0 (S ≥ {:.5} m² for L = {} m, L1 = {} m)",
                        0.5 * file.fin.length_m * file.fin.leading_edge_m,
                        file.fin.length_m,
                        file.fin.leading_edge_m
                    ),
                ));
            }
        }
        robot.validate()?;
        Ok(robot)
    }

    /// Parameter names with their values in case `k`.
    pub fn case_named(&self, k: usize) -> Vec<(String, f64)> {
        let vals = self.case_values(k);
        self.params
            .iter()
            .map(|(n, _)| n.clone())
            .zip(vals)
            .collect()
    }

    /// The robot file of case `k`.
    pub fn case_robot(&self, k: usize) -> Result<Robot, StudyError> {
        self.robot_with(&self.case_named(k))
    }

    /// Run one parameter set into a row (errors become rows with NaN metrics).
    pub fn run_values(&self, case: usize, named: &[(String, f64)]) -> Row {
        let t0 = Instant::now();
        let values = named.iter().map(|(_, v)| *v).collect();
        let res = self.robot_with(named).and_then(|robot| {
            let mut c = Case::with_gait(robot.gait().clone());
            c.thrust_test = self.spec.thrust_test;
            c.joint_model = self.spec.joint_model;
            c.duration_s = self.case_duration(named, c.gait.frequency_hz)?;
            run_robot(&robot, &c)
        });
        let wall_time_s = t0.elapsed().as_secs_f64();
        match res {
            Ok(out) => Row {
                case,
                values,
                metrics: out.summary.entries()[..METRICS.len()]
                    .iter()
                    .map(|(_, v)| v.as_f64())
                    .collect(),
                wall_time_s,
                error: None,
            },
            Err(e) => Row {
                case,
                values,
                metrics: vec![f64::NAN; METRICS.len()],
                wall_time_s,
                error: Some(e.to_string()),
            },
        }
    }

    /// The duration of a case with parameter values `named` at beat frequency `frequency_hz`
    /// when the study sets `duration_cycles` (a parameter's value before `[set]`'s): `cycles /
    /// f`, s; `None` (the robot file's `simulation.duration_s`, or the study's `duration_s`)
    /// otherwise.
    pub fn case_duration(
        &self,
        named: &[(String, f64)],
        frequency_hz: f64,
    ) -> Result<Option<f64>, StudyError> {
        let cycles = named
            .iter()
            .find(|(n, _)| n == DURATION_CYCLES)
            .map(|(_, v)| *v)
            .or_else(|| self.spec.set.get(DURATION_CYCLES).copied());
        cycles
            .map(|c| cycles_duration(DURATION_CYCLES, c, frequency_hz))
            .transpose()
    }

    /// Run case `k`.
    pub fn run(&self, k: usize) -> Row {
        self.run_values(k, &self.case_named(k))
    }

    /// Header of the results file.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["case".to_string()];
        h.extend(self.params.iter().map(|(n, _)| n.clone()));
        h.extend(METRICS.iter().map(|m| m.to_string()));
        h.push("wall_time_s".into());
        h.push("error".into());
        h
    }
}

/// Rebuild the links with `n` undulating joints, keeping the tail length from the first
/// undulating joint to the fin tip (Sec. 3.5, "subject to the same tail length").
fn set_undulating(t: &mut toml::Table, n: f64) -> Result<(), StudyError> {
    if !((1.0..=20.0).contains(&n) && n.fract() == 0.0) {
        return Err(bad("undulating_joints", "an integer from 1 to 20"));
    }
    let n = n as usize;
    let links = match t.get("links") {
        Some(toml::Value::Array(a)) => a.clone(),
        _ => return Err(bad("undulating_joints", "a robot file with [[links]]")),
    };
    let role = |l: &toml::Value| {
        l.get("role")
            .and_then(|r| r.as_str())
            .unwrap_or("")
            .to_string()
    };
    let len = |l: &toml::Value| l.get("length_m").and_then(|r| r.as_float()).unwrap_or(0.0);
    let bias: Vec<toml::Value> = links
        .iter()
        .filter(|l| role(l) == "bias")
        .cloned()
        .collect();
    let und: Vec<toml::Value> = links
        .iter()
        .filter(|l| role(l) == "undulate")
        .cloned()
        .collect();
    if und.is_empty() {
        return Err(bad(
            "undulating_joints",
            "a robot file with at least one undulating link",
        ));
    }
    let old_len: f64 = und.iter().map(len).sum();
    let last = und[und.len() - 1].clone();
    let mid = und[0].clone();
    let mut new: Vec<toml::Value> = bias;
    for _ in 0..n - 1 {
        new.push(mid.clone());
    }
    new.push(last.clone());
    let new_len = len(&mid) * (n - 1) as f64 + len(&last);
    let fin_len = t
        .get("fin")
        .and_then(|f| f.get("length_m"))
        .and_then(|v| v.as_float())
        .ok_or_else(|| bad("undulating_joints", "a robot file with fin.length_m"))?;
    let fin_new = old_len + fin_len - new_len;
    if fin_new <= 0.0 {
        return Err(bad(
            "undulating_joints",
            format!(
                "at most a tail as long as the current one ({:.3} m)",
                old_len + fin_len
            ),
        ));
    }
    t.insert("links".into(), toml::Value::Array(new));
    set_path(t, "fin.length_m", fin_new)
}

/// Writes one row of `results.csv` (case, parameter values, metrics, wall time, error) and
/// flushes it, so that a killed run loses at most the row being written.
fn write_result_row<W: Write>(w: &mut CsvWriter<W>, row: &Row) -> std::io::Result<()> {
    let case = i64::try_from(row.case).unwrap_or(i64::MAX);
    let cells = std::iter::once(Cell::Int(case))
        .chain(row.values.iter().chain(&row.metrics).map(|v| Cell::Num(*v)))
        .chain([
            Cell::Num(row.wall_time_s),
            Cell::Text(row.error.as_deref().unwrap_or("")),
        ]);
    w.write_row(cells)?;
    w.flush()
}

/// A row of `results.csv` back from its fields; `None` if it is not one of this study's.
fn parse_result_row(rec: &CsvRecord<'_>, width: usize) -> Option<Row> {
    if rec.len() != width || width < 3 {
        return None;
    }
    let case: usize = rec.get(0)?.trim().parse().ok()?;
    let nums: Vec<f64> = (1..width - 1)
        .map(|i| rec.get(i)?.trim().parse::<f64>().ok())
        .collect::<Option<_>>()?;
    let err = rec.get(width - 1)?;
    let nm = METRICS.len();
    let np = nums.len().checked_sub(nm + 1)?;
    Some(Row {
        case,
        values: nums[..np].to_vec(),
        metrics: nums[np..np + nm].to_vec(),
        wall_time_s: nums[np + nm],
        error: (!err.is_empty()).then(|| err.to_string()),
    })
}

/// Read the finished rows of a results file. A torn last row (a killed run: no line break
/// after it, a quoted error message cut short, a character cut in half) is cut off the file,
/// so that appended rows start on a line of their own.
pub fn read_results(path: &Path, header: &[String]) -> Result<Vec<Row>, StudyError> {
    let read = |source| StudyError::Read {
        path: path.to_path_buf(),
        source,
    };
    let write = |source| StudyError::Write {
        path: path.to_path_buf(),
        source,
    };
    let malformed = |reason: String| {
        StudyError::Io(caudal_io::IoError::Format {
            path: path.to_path_buf(),
            reason,
        })
    };
    let bytes = std::fs::read(path).map_err(read)?;
    let text = match std::str::from_utf8(&bytes) {
        Ok(t) => t,
        // A multi-byte character cut short at the very end is a torn row too.
        Err(e) if e.error_len().is_none() => {
            std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or_default()
        }
        Err(e) => return Err(malformed(format!("not UTF-8 (byte {})", e.valid_up_to()))),
    };
    let mut end = 0;
    let mut rows = Vec::new();
    let mut header_seen = false;
    for rec in CsvReader::new(text).records() {
        let rec = match rec {
            Ok(rec) if rec.is_terminated() => rec,
            // Not ended by a line break: cut off while it was written.
            Ok(_) => break,
            // An open quote runs to the end of the file: the row was cut inside its error.
            Err(e) if e.kind == CsvSyntaxKind::UnclosedQuote => break,
            Err(e) => return Err(malformed(e.to_string())),
        };
        end = rec.span().end;
        if !header_seen {
            if !rec.iter().eq(header.iter().map(String::as_str)) {
                return Err(StudyError::ForeignResults {
                    path: path.to_path_buf(),
                });
            }
            header_seen = true;
            continue;
        }
        rows.extend(parse_result_row(&rec, header.len()));
    }
    if end < bytes.len() {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(write)?;
        f.set_len(end as u64).map_err(write)?;
    }
    Ok(rows)
}

/// Run the study's cases; with `out`, append each finished row to `out/results.csv` as it
/// finishes, skip cases already there (resume), and write `out/results.parquet` at the end.
/// Returns all rows sorted by case. [`sweep_with`] with the default [`SweepOptions`].
pub fn sweep(
    study: &Study,
    out: Option<&Path>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Row>, StudyError> {
    sweep_with(study, out, &SweepOptions::default(), progress).map(|r| r.rows)
}

/// [`sweep_with`] restricted to the cases `k` with `k mod N = K` for `shard = (K, N)`.
pub fn sweep_shard(
    study: &Study,
    out: Option<&Path>,
    shard: (usize, usize),
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Row>, StudyError> {
    let opts = SweepOptions {
        shard,
        ..SweepOptions::default()
    };
    sweep_with(study, out, &opts, progress).map(|r| r.rows)
}

/// Run a study. The cases are counted first and a study of more than `opts.max_cases` is
/// refused before anything is allocated. With `out`, the folder is locked for this sweep
/// (a second sweep on it fails at once, [`StudyError::Busy`]), must hold this study's results
/// or none ([`crate::folder`]: `study.json`; [`StudyError::OtherStudy`] unless `opts.fresh`),
/// and is resumed: cases already in `results.csv` are skipped, duplicated rows are removed
/// (and said so in the report's notes), each finished row is appended as it finishes, and
/// `results.parquet` is written at the end. Shards (`opts.shard = (K, N)`: the cases
/// `k mod N = K`) run anywhere, and their rows, which carry their case index, concatenate.
pub fn sweep_with(
    study: &Study,
    out: Option<&Path>,
    opts: &SweepOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SweepReport, StudyError> {
    let (k_shard, n_shard) = opts.shard;
    if n_shard == 0 || k_shard >= n_shard {
        return Err(StudyError::field(
            "--shard",
            format!("{k_shard}/{n_shard}"),
            "K/N with 0 ≤ K < N",
        ));
    }
    let all = study.n_cases();
    if all > opts.max_cases {
        return Err(StudyError::TooManyCases {
            cases: study.params.iter().map(|(_, v)| v.len() as f64).product(),
            limit: opts.max_cases,
        });
    }
    let n = (0..all).filter(|k| k % n_shard == k_shard).count();
    let folder = out
        .map(|dir| SweepFolder::open(study, dir, opts.fresh))
        .transpose()?;
    let todo: Vec<usize> = match &folder {
        Some(f) => f.todo(study, opts.shard),
        None => (0..all).filter(|k| k % n_shard == k_shard).collect(),
    };
    let count = std::sync::atomic::AtomicUsize::new(n - todo.len());
    progress(n - todo.len(), n);
    let folder = folder.map(Mutex::new);
    let write_err = Mutex::new(None);
    let new_rows: Vec<Row> = todo
        .par_iter()
        .map(|&k| {
            let row = study.run(k);
            if let Some(f) = &folder {
                if let Ok(mut f) = f.lock() {
                    if let Err(e) = f.write(&row) {
                        if let Ok(mut we) = write_err.lock() {
                            we.get_or_insert(e);
                        }
                    }
                }
            }
            let c = count.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(c, n);
            row
        })
        .collect();
    if let Ok(Some(e)) = write_err.into_inner() {
        return Err(e);
    }
    match folder {
        Some(f) => {
            let mut f = f.into_inner().map_err(|_| {
                StudyError::field("--out", "", "a results folder no thread left half-written")
            })?;
            for r in &new_rows {
                f.seen.insert(r.case);
            }
            f.done.extend(new_rows);
            f.finish(study)
        }
        None => {
            let mut rows = new_rows;
            rows.sort_by_key(|r| r.case);
            Ok(SweepReport {
                rows,
                notes: Vec::new(),
            })
        }
    }
}

/// A sweep's results folder, held for one sweep: locked, claimed for its study
/// ([`crate::folder`]), its finished rows read back (duplicates removed, a torn last row cut
/// off), and `results.csv` open for appending. [`sweep_with`] runs on it; an executor of its
/// own (the Python package's Ray executor, issue 16) runs the cases of [`SweepFolder::todo`]
/// anywhere and hands each row to [`SweepFolder::append`], then [`SweepFolder::finish`]
/// writes `results.parquet`: the same files as a local sweep, resumable the same way.
pub struct SweepFolder {
    _lock: crate::folder::FolderLock,
    dir: PathBuf,
    writer: CsvWriter<std::fs::File>,
    done: Vec<Row>,
    /// The cases of `done`.
    seen: HashSet<usize>,
    notes: Vec<String>,
}

impl std::fmt::Debug for SweepFolder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SweepFolder")
            .field("dir", &self.dir)
            .field("done", &self.done.len())
            .finish()
    }
}

impl SweepFolder {
    /// Lock and claim `dir` for `study` (`fresh`: remove another study's results instead of
    /// refusing) and read back the rows already finished there.
    pub fn open(study: &Study, dir: &Path, fresh: bool) -> Result<Self, StudyError> {
        let lock = crate::folder::FolderLock::take(dir)?;
        crate::folder::claim(&lock, study, fresh)?;
        let header = study.header();
        let path = dir.join("results.csv");
        let ioe = |source| StudyError::Write {
            path: path.clone(),
            source,
        };
        let mut done = Vec::new();
        let mut notes = Vec::new();
        if path.exists() {
            done = read_results(&path, &header)?;
            let before = done.len();
            let mut seen = HashSet::new();
            done.retain(|r: &Row| seen.insert(r.case));
            if done.len() < before {
                rewrite_results(&path, &header, &done)?;
                notes.push(format!(
                    "{}: removed {} duplicated case rows (kept the first of each case)",
                    path.display(),
                    before - done.len()
                ));
            }
        }
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(ioe)?;
        let empty = f.metadata().map_err(ioe)?.len() == 0;
        let mut writer = CsvWriter::new(f);
        if empty {
            writer
                .write_texts(header.iter().map(String::as_str))
                .and_then(|()| writer.flush())
                .map_err(ioe)?;
        }
        Ok(Self {
            _lock: lock,
            dir: dir.to_path_buf(),
            writer,
            seen: done.iter().map(|r| r.case).collect(),
            done,
            notes,
        })
    }

    /// The rows already finished, in file order.
    pub fn done(&self) -> &[Row] {
        &self.done
    }

    /// The cases of shard `(K, N)` still to run, in case order.
    pub fn todo(&self, study: &Study, (k_shard, n_shard): (usize, usize)) -> Vec<usize> {
        (0..study.n_cases())
            .filter(|k| k % n_shard.max(1) == k_shard && !self.seen.contains(k))
            .collect()
    }

    fn write(&mut self, row: &Row) -> Result<(), StudyError> {
        write_result_row(&mut self.writer, row).map_err(|source| StudyError::Write {
            path: self.dir.join("results.csv"),
            source,
        })
    }

    /// Append a finished row to `results.csv` (flushed at once) unless its case is already
    /// there; returns whether it was written.
    pub fn append(&mut self, row: Row) -> Result<bool, StudyError> {
        if self.seen.contains(&row.case) {
            return Ok(false);
        }
        self.write(&row)?;
        self.seen.insert(row.case);
        self.done.push(row);
        Ok(true)
    }

    /// Write `results.parquet` and return every row, sorted by case, with the notes.
    pub fn finish(mut self, study: &Study) -> Result<SweepReport, StudyError> {
        self.done.sort_by_key(|r| r.case);
        write_parquet(&self.dir.join("results.parquet"), study, &self.done)?;
        Ok(SweepReport {
            rows: std::mem::take(&mut self.done),
            notes: std::mem::take(&mut self.notes),
        })
    }
}

/// Replace a results file by the header and `rows`, atomically.
fn rewrite_results(path: &Path, header: &[String], rows: &[Row]) -> Result<(), StudyError> {
    let err = |source| StudyError::Write {
        path: path.to_path_buf(),
        source,
    };
    let mut buf = Vec::new();
    {
        let mut w = CsvWriter::new(&mut buf);
        w.write_texts(header.iter().map(String::as_str))
            .map_err(err)?;
        for r in rows {
            write_result_row(&mut w, r).map_err(err)?;
        }
    }
    caudal_io::write_bytes_atomic(path, &buf)?;
    Ok(())
}

/// Write rows as a numeric Parquet table (the `error` column is left out).
pub fn write_parquet(path: &Path, study: &Study, rows: &[Row]) -> Result<(), StudyError> {
    let mut t = caudal_io::Table::new();
    t.push("case", rows.iter().map(|r| r.case as f64).collect());
    for (i, (name, _)) in study.params.iter().enumerate() {
        t.push(name.clone(), rows.iter().map(|r| r.values[i]).collect());
    }
    for (i, m) in METRICS.iter().enumerate() {
        t.push(*m, rows.iter().map(|r| r.metrics[i]).collect());
    }
    t.push("wall_time_s", rows.iter().map(|r| r.wall_time_s).collect());
    Ok(caudal_io::write_parquet(path, &t)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(np: usize) -> Vec<String> {
        let mut h = vec!["case".to_string()];
        h.extend((0..np).map(|i| format!("p{i}")));
        h.extend(METRICS.iter().map(|m| m.to_string()));
        h.push("wall_time_s".into());
        h.push("error".into());
        h
    }

    fn row(case: usize, error: Option<&str>) -> Row {
        Row {
            case,
            values: vec![0.1 * case as f64, 1e-300],
            metrics: (0..METRICS.len())
                .map(|i| if i == 3 { f64::NAN } else { i as f64 / 7.0 })
                .collect(),
            wall_time_s: 1.25,
            error: error.map(str::to_string),
        }
    }

    fn same(a: &Row, b: &Row) {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(a.case, b.case);
        assert_eq!(bits(&a.values), bits(&b.values));
        assert_eq!(bits(&a.metrics), bits(&b.metrics));
        assert_eq!(a.wall_time_s, b.wall_time_s);
        assert_eq!(a.error, b.error);
    }

    /// A results file in a fresh folder, written with the sweep's own writer.
    fn results_file(name: &str, rows: &[Row]) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("caudal-results-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("results.csv");
        let mut w = CsvWriter::new(std::fs::File::create(&path).expect("create"));
        w.write_texts(header(2).iter().map(String::as_str))
            .expect("header");
        for r in rows {
            write_result_row(&mut w, r).expect("row");
        }
        path
    }

    /// Regression: the row writer replaced `"` with `'` and line breaks with spaces in an
    /// error message; a message now reads back exactly as it was.
    #[test]
    fn error_messages_with_quotes_and_newlines_round_trip() {
        let msg = "servo \"2\" cannot reach 3 Hz,\nmax 1.8 Hz; 'quoted' too\r\nend";
        let rows = [row(0, None), row(1, Some(msg)), row(2, Some("plain"))];
        let path = results_file("quotes", &rows);
        let back = read_results(&path, &header(2)).expect("read");
        assert_eq!(back.len(), rows.len());
        for (a, b) in rows.iter().zip(&back) {
            same(a, b);
        }
    }

    /// A run killed mid-row leaves a torn last row; resuming drops it and cuts it off the file,
    /// wherever the cut fell (in a number, inside a quoted multi-line message, in a character).
    #[test]
    fn torn_last_rows_are_cut_off() {
        let rows = [row(0, None), row(1, Some("a \"b\"\nc, é"))];
        let whole = std::fs::read(results_file("whole", &rows)).expect("bytes");
        let text = String::from_utf8(whole.clone()).expect("utf8");
        let last_row_start = text.find("\n1,").expect("row 1") + 1;
        for cut in last_row_start + 1..whole.len() {
            let path = results_file("torn", &rows);
            std::fs::write(&path, &whole[..cut]).expect("cut");
            let back = read_results(&path, &header(2)).expect("read");
            assert_eq!(back.len(), 1, "cut at {cut}");
            same(&back[0], &rows[0]);
            assert_eq!(
                std::fs::read(&path).expect("bytes"),
                &whole[..last_row_start],
                "cut at {cut}"
            );
        }
        // The whole file reads whole and is left as it is.
        let path = results_file("whole", &rows);
        assert_eq!(read_results(&path, &header(2)).expect("read").len(), 2);
        assert_eq!(std::fs::read(&path).expect("bytes"), whole);
    }

    #[test]
    fn another_study_s_results_are_refused() {
        let path = results_file("other", &[row(0, None)]);
        assert!(read_results(&path, &header(3)).is_err());
    }
}
