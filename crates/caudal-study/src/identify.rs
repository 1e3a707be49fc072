//! Identification of hydrodynamic coefficients from measurements (Sec. 3.4 of the thesis).
//!
//! The thesis fits the fin's drag and added-mass coefficients C_df, C_mf to the measured
//! fin-tip displacement (eq. 3.22), the links' C_d1, C_f1, C_m1 to the measured rig thrust
//! (eq. 3.23) and, in chapter 4, coefficients to the measured swimming speed (eq. 4.34). In
//! each case the objective is the mean over the χ test cases of the root-mean-square error
//! between measurement and simulation:
//!
//! ```text
//! Δ = (1/χ) Σ_cases sqrt( (1/N) Σ_i (y_e(i) − y_s(i))² )
//! ```
//!
//! An [`Identification`] is read from a TOML file (see `docs/identification.md`): the robot
//! file, the measured [`Quantity`], the [`Coefficient`]s with their ranges and grid steps, and
//! the test cases, each a gait (A, f, ξ) and a CSV file of the measured time series. Simulated
//! series are linearly interpolated at the measured times; samples before `compare_from_s`
//! (the start-up transient) are left out of the RMSE.
//!
//! Two methods minimise the objective over the box of coefficient ranges:
//! - [`grid_search`]: the thesis's brute force over every grid point, in parallel on rayon,
//!   deterministic (the best point is the first minimum in grid order);
//! - [`nelder_mead`]: argmin's Nelder–Mead simplex on the coefficients scaled to [0, 1], box
//!   constraints by clamping plus a quadratic penalty outside the box, started from the centre
//!   of the box or from the best point of a coarse grid.
//!
//! [`synthesize`] makes measurements from known coefficients plus Gaussian noise (a small
//! deterministic PRNG and Box–Muller), so the tool can be tried and tested end to end.

use crate::case::{run_case, Case, StudyError};
use caudal_core::Trajectory;
use caudal_io::{IoError, Table};
use caudal_robots::error::check_range;
use caudal_robots::{GaitSpec, RobotError, RobotFile};
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Most grid points a grid search accepts.
pub const MAX_GRID_POINTS: usize = 10_000_000;

/// Errors of an identification.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IdentifyError {
    /// The identification file could not be read.
    #[error("cannot read identification file {}: {source}", path.display())]
    Read {
        /// Path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a wrong type in the identification file.
    #[error("identification file {}: {message}", path.display())]
    Parse {
        /// Path.
        path: PathBuf,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// A value of the identification file (or an option) outside what is allowed.
    #[error("{field} = {value} is out of range: {allowed}")]
    Field {
        /// Dotted field name, e.g. `cases[2].frequency_hz`.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A required table or key is missing.
    #[error("{field} is missing: {expected}")]
    Missing {
        /// Dotted field name.
        field: String,
        /// What to give.
        expected: String,
    },
    /// The robot file, or a coefficient set on it, is invalid.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// A measurement file could not be read or written.
    #[error(transparent)]
    Io(#[from] IoError),
    /// A measurement file lacks a column.
    #[error("{}: no column {column:?} (found: {found})", path.display())]
    MissingColumn {
        /// Path.
        path: PathBuf,
        /// The column needed.
        column: String,
        /// The columns present.
        found: String,
    },
    /// A pool recording (Motive take, load-cell log, …) is malformed.
    #[error(transparent)]
    Lab(#[from] caudal_lab::LabError),
    /// A measurement file's values are unusable.
    #[error("{}: {reason}", path.display())]
    Measurement {
        /// Path.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A simulation failed.
    #[error("test case {case} (A = {amplitude_deg}°, f = {frequency_hz} Hz) with {coefficients}: {source}")]
    Simulation {
        /// Index of the test case (0-based).
        case: usize,
        /// Amplitude of the case, degrees.
        amplitude_deg: f64,
        /// Frequency of the case, Hz.
        frequency_hz: f64,
        /// The coefficients simulated, e.g. `fin.drag_coefficient = 2`.
        coefficients: String,
        /// Cause.
        source: StudyError,
    },
    /// The optimiser failed.
    #[error("optimiser: {0}")]
    Optimizer(String),
}

impl IdentifyError {
    fn field(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        IdentifyError::Field {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// The measured quantity, i.e. which of eqs. 3.22, 3.23, 4.34 is minimised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Fin-tip lateral displacement in the head frame, m, on the thrust rig (eq. 3.22).
    FinTipDisplacement,
    /// Rig reaction along the head axis, N, on the thrust rig (eq. 3.23).
    Thrust,
    /// Forward swimming speed, m/s, free swimming (eq. 4.34).
    Speed,
}

impl Quantity {
    /// The name used in identification files.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::FinTipDisplacement => "fin_tip_displacement",
            Quantity::Thrust => "thrust",
            Quantity::Speed => "speed",
        }
    }
    /// The column of the measurement CSV file.
    pub fn column(self) -> &'static str {
        match self {
            Quantity::FinTipDisplacement => "fin_tip_lateral_m",
            Quantity::Thrust => "thrust_n",
            Quantity::Speed => "forward_speed_m_s",
        }
    }
    /// Unit of the quantity (and of its RMSE).
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::FinTipDisplacement => "m",
            Quantity::Thrust => "N",
            Quantity::Speed => "m/s",
        }
    }
    /// The thesis's equation for this objective.
    pub fn equation(self) -> &'static str {
        match self {
            Quantity::FinTipDisplacement => "3.22",
            Quantity::Thrust => "3.23",
            Quantity::Speed => "4.34",
        }
    }
    /// Whether the head is clamped on the thrust rig (Fig. 3.6) for this quantity.
    pub fn thrust_test(self) -> bool {
        !matches!(self, Quantity::Speed)
    }
    /// The simulated series of this quantity.
    pub fn series(self, t: &Trajectory) -> &[f64] {
        match self {
            Quantity::FinTipDisplacement => &t.tip_lateral,
            Quantity::Thrust => &t.thrust,
            Quantity::Speed => &t.u,
        }
    }
}

/// A hydrodynamic coefficient of the robot file that can be identified.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Coefficient {
    /// `fin.drag_coefficient`, C_df.
    FinDrag,
    /// `fin.added_mass_coefficient`, C_mf.
    FinAddedMass,
    /// `tail.drag_coefficient`, C_d1.
    TailDrag,
    /// `tail.friction_coefficient`, C_f1.
    TailFriction,
    /// `tail.added_mass_coefficient`, C_m1.
    TailAddedMass,
}

impl Coefficient {
    /// Every coefficient, in file order.
    pub const ALL: [Coefficient; 5] = [
        Coefficient::FinDrag,
        Coefficient::FinAddedMass,
        Coefficient::TailDrag,
        Coefficient::TailFriction,
        Coefficient::TailAddedMass,
    ];
    /// Dotted key in the robot file, e.g. `fin.drag_coefficient`.
    pub fn name(self) -> &'static str {
        match self {
            Coefficient::FinDrag => "fin.drag_coefficient",
            Coefficient::FinAddedMass => "fin.added_mass_coefficient",
            Coefficient::TailDrag => "tail.drag_coefficient",
            Coefficient::TailFriction => "tail.friction_coefficient",
            Coefficient::TailAddedMass => "tail.added_mass_coefficient",
        }
    }
    /// The thesis's symbol, e.g. `C_df`.
    pub fn symbol(self) -> &'static str {
        match self {
            Coefficient::FinDrag => "C_df",
            Coefficient::FinAddedMass => "C_mf",
            Coefficient::TailDrag => "C_d1",
            Coefficient::TailFriction => "C_f1",
            Coefficient::TailAddedMass => "C_m1",
        }
    }
    /// The coefficient with this dotted name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name.trim())
    }
    /// Range the robot file allows.
    pub fn allowed(self) -> (f64, f64) {
        (0.0, 10.0)
    }
    /// Its value in `robot`.
    pub fn get(self, robot: &RobotFile) -> f64 {
        match self {
            Coefficient::FinDrag => robot.fin.drag_coefficient,
            Coefficient::FinAddedMass => robot.fin.added_mass_coefficient,
            Coefficient::TailDrag => robot.tail.drag_coefficient,
            Coefficient::TailFriction => robot.tail.friction_coefficient,
            Coefficient::TailAddedMass => robot.tail.added_mass_coefficient,
        }
    }
    /// Set it in `robot` after checking its range (the error names the field).
    pub fn set(self, robot: &mut RobotFile, v: f64) -> Result<(), RobotError> {
        let (lo, hi) = self.allowed();
        check_range(self.name(), v, lo, hi)?;
        match self {
            Coefficient::FinDrag => robot.fin.drag_coefficient = v,
            Coefficient::FinAddedMass => robot.fin.added_mass_coefficient = v,
            Coefficient::TailDrag => robot.tail.drag_coefficient = v,
            Coefficient::TailFriction => robot.tail.friction_coefficient = v,
            Coefficient::TailAddedMass => robot.tail.added_mass_coefficient = v,
        }
        Ok(())
    }
}

impl std::fmt::Display for Coefficient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A copy of `robot` with the given coefficients set (each range-checked).
pub fn with_coefficients(
    robot: &RobotFile,
    values: &[(Coefficient, f64)],
) -> Result<RobotFile, RobotError> {
    let mut r = robot.clone();
    for &(c, v) in values {
        c.set(&mut r, v)?;
    }
    Ok(r)
}

/// Parse `C1=V1,C2=V2` (dotted names) into coefficient values.
pub fn parse_assignments(text: &str) -> Result<Vec<(Coefficient, f64)>, IdentifyError> {
    let mut out: Vec<(Coefficient, f64)> = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = part.split_once('=').ok_or_else(|| {
            IdentifyError::field(
                "--synthesize",
                part,
                "a list NAME=VALUE,NAME=VALUE, e.g. fin.drag_coefficient=2.0,fin.added_mass_coefficient=0.1",
            )
        })?;
        let c = Coefficient::from_name(name).ok_or_else(|| {
            IdentifyError::field(
                "--synthesize",
                name.trim(),
                format!("one of {}", names_list()),
            )
        })?;
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| IdentifyError::field(c.name(), value.trim(), "a number"))?;
        let (lo, hi) = c.allowed();
        check_range(c.name(), v, lo, hi)?;
        if out.iter().any(|(o, _)| *o == c) {
            return Err(IdentifyError::field(
                "--synthesize",
                c.name(),
                "each coefficient once",
            ));
        }
        out.push((c, v));
    }
    if out.is_empty() {
        return Err(IdentifyError::field(
            "--synthesize",
            text,
            "at least one NAME=VALUE",
        ));
    }
    Ok(out)
}

fn names_list() -> String {
    Coefficient::ALL.map(|c| c.name()).join(", ")
}

// ---------------------------------------------------------------------------------------------
// The file
// ---------------------------------------------------------------------------------------------

/// Range and grid step of one coefficient (`[coefficient."fin.drag_coefficient"]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    /// Lowest value.
    pub min: f64,
    /// Highest value.
    pub max: f64,
    /// Grid step of the brute-force search.
    pub step: f64,
}

/// One test case of the file (`[[cases]]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// Joint amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Beat frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase lag ξ, degrees.
    pub phase_lag_deg: f64,
    /// Measurement CSV, relative to the identification file.
    pub file: PathBuf,
}

/// How Nelder–Mead starts.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// The centre of the box.
    Centre,
    /// The best point of a coarse grid (`coarse_points` cell centres per coefficient).
    #[default]
    CoarseGrid,
}

/// Settings of the Nelder–Mead method (`[nelder_mead]`, all optional).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NelderMeadSpec {
    /// Start point.
    pub start: Start,
    /// Points per coefficient of the coarse start grid.
    pub coarse_points: usize,
    /// Size of the initial simplex, as a fraction of each range (default: the coarse spacing,
    /// or 0.25 from the centre).
    pub initial_step: Option<f64>,
    /// Most simplex iterations.
    pub max_iters: u64,
    /// Stop when the standard deviation of the simplex's objective values, relative to the
    /// objective at the start point, falls below this.
    pub sd_tolerance: f64,
}

impl Default for NelderMeadSpec {
    fn default() -> Self {
        Self {
            start: Start::CoarseGrid,
            coarse_points: 5,
            initial_step: None,
            max_iters: 200,
            sd_tolerance: 1e-7,
        }
    }
}

/// The identification file as written (TOML, unknown keys rejected).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IdentificationFile {
    /// Robot file, relative to the identification file.
    pub robot: PathBuf,
    /// Measured quantity.
    pub quantity: Quantity,
    /// Coefficients to identify (dotted names).
    pub coefficients: Vec<String>,
    /// Range and step of each coefficient.
    #[serde(default)]
    pub coefficient: BTreeMap<String, RangeSpec>,
    /// Simulated time per case, s.
    pub duration_s: f64,
    /// Samples before this time are not compared, s.
    #[serde(default)]
    pub compare_from_s: f64,
    /// Integrator tolerance (default: the robot file's).
    #[serde(default)]
    pub rtol: Option<f64>,
    /// Samples per beat period (default: the robot file's).
    #[serde(default)]
    pub samples_per_cycle: Option<usize>,
    /// Nelder–Mead settings.
    #[serde(default)]
    pub nelder_mead: NelderMeadSpec,
    /// Test cases.
    pub cases: Vec<CaseSpec>,
}

/// One coefficient to identify, with its box and grid step.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Which coefficient.
    pub coefficient: Coefficient,
    /// Lowest value.
    pub min: f64,
    /// Highest value.
    pub max: f64,
    /// Grid step.
    pub step: f64,
}

impl Parameter {
    /// The grid values min, min + step, …, up to max (rounded to the step's decimals).
    pub fn grid_values(&self) -> Vec<f64> {
        let n = ((self.max - self.min) / self.step + 1e-9).floor() as usize;
        (0..=n)
            .map(|i| round_to_step(self.min + i as f64 * self.step, self.step))
            .collect()
    }
    /// Physical value of the scaled coordinate `x ∈ [0, 1]`.
    pub fn from_unit(&self, x: f64) -> f64 {
        self.min + x.clamp(0.0, 1.0) * (self.max - self.min)
    }
    /// Scaled coordinate of the value `v`.
    pub fn to_unit(&self, v: f64) -> f64 {
        if self.max > self.min {
            (v - self.min) / (self.max - self.min)
        } else {
            0.5
        }
    }
}

/// Remove `.` and `name/..` components lexically (`studies/../data/x.csv` → `data/x.csv`).
pub(crate) fn normalize(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component<'_>> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

/// Round `v` to three more decimals than `step` has, so that grid values print cleanly.
fn round_to_step(v: f64, step: f64) -> f64 {
    let d = (-step.log10()).ceil().max(0.0) as i32 + 3;
    let d = d.min(15);
    let s = 10f64.powi(d);
    (v * s).round() / s
}

/// One test case, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct TestCase {
    /// Joint amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Beat frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase lag ξ, degrees.
    pub phase_lag_deg: f64,
    /// Measurement CSV (resolved against the identification file's folder).
    pub file: PathBuf,
}

/// A loaded and checked identification problem.
#[derive(Clone, Debug)]
pub struct Identification {
    /// The identification file.
    pub path: PathBuf,
    /// The robot file (resolved).
    pub robot_path: PathBuf,
    /// The robot.
    pub robot: RobotFile,
    /// Measured quantity.
    pub quantity: Quantity,
    /// Coefficients to identify, in the file's order.
    pub parameters: Vec<Parameter>,
    /// Simulated time per case, s.
    pub duration_s: f64,
    /// Samples before this time are not compared, s.
    pub compare_from_s: f64,
    /// Integrator tolerance override.
    pub rtol: Option<f64>,
    /// Samples per period override.
    pub samples_per_cycle: Option<usize>,
    /// Nelder–Mead settings.
    pub nelder_mead: NelderMeadSpec,
    /// Test cases.
    pub cases: Vec<TestCase>,
}

impl Identification {
    /// Read and check an identification file and the robot file it names.
    pub fn load(path: &Path) -> Result<Self, IdentifyError> {
        let text = std::fs::read_to_string(path).map_err(|source| IdentifyError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parse an identification file from text; `path` labels errors and anchors relative paths.
    pub fn parse(text: &str, path: &Path) -> Result<Self, IdentifyError> {
        let f: IdentificationFile = toml::from_str(text).map_err(|e| IdentifyError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let robot_path = normalize(&base.join(&f.robot));
        let robot = caudal_robots::load(&robot_path)?;
        Self::from_file(f, path, robot_path, robot)
    }

    /// Check a parsed file against an already loaded robot.
    pub fn from_file(
        f: IdentificationFile,
        path: &Path,
        robot_path: PathBuf,
        robot: RobotFile,
    ) -> Result<Self, IdentifyError> {
        let base = path.parent().unwrap_or(Path::new("."));
        if f.coefficients.is_empty() {
            return Err(IdentifyError::field(
                "coefficients",
                "[]",
                format!("one or more of {}", names_list()),
            ));
        }
        let mut parameters: Vec<Parameter> = Vec::new();
        for name in &f.coefficients {
            let c = Coefficient::from_name(name).ok_or_else(|| {
                IdentifyError::field(
                    "coefficients",
                    format!("{name:?}"),
                    format!("one of {}", names_list()),
                )
            })?;
            if parameters.iter().any(|p| p.coefficient == c) {
                return Err(IdentifyError::field(
                    "coefficients",
                    format!("{name:?}"),
                    "each coefficient once",
                ));
            }
            let r = f
                .coefficient
                .get(c.name())
                .ok_or_else(|| IdentifyError::Missing {
                    field: format!("coefficient.\"{}\"", c.name()),
                    expected: "give its range as a table with min, max and step".into(),
                })?;
            let key = |k: &str| format!("coefficient.\"{}\".{k}", c.name());
            let (lo, hi) = c.allowed();
            check_range(&key("min"), r.min, lo, hi)?;
            check_range(&key("max"), r.max, r.min, hi)?;
            if !(r.step.is_finite() && r.step > 0.0) {
                return Err(IdentifyError::field(
                    key("step"),
                    r.step,
                    format!("0 < {}", key("step")),
                ));
            }
            parameters.push(Parameter {
                coefficient: c,
                min: r.min,
                max: r.max,
                step: r.step,
            });
        }
        if let Some(extra) = f
            .coefficient
            .keys()
            .find(|k| !f.coefficients.iter().any(|c| c.trim() == k.as_str()))
        {
            return Err(IdentifyError::field(
                format!("coefficient.\"{extra}\""),
                "given",
                "a range only for a coefficient listed in `coefficients`",
            ));
        }
        check_range("duration_s", f.duration_s, 1e-3, 1e5)?;
        check_range("compare_from_s", f.compare_from_s, 0.0, f.duration_s)?;
        if let Some(r) = f.rtol {
            check_range("rtol", r, 1e-12, 0.1)?;
        }
        if let Some(s) = f.samples_per_cycle {
            if !(4..=10_000).contains(&s) {
                return Err(IdentifyError::field(
                    "samples_per_cycle",
                    s,
                    "4 ≤ samples_per_cycle ≤ 10000",
                ));
            }
        }
        let nm = &f.nelder_mead;
        if !(2..=100).contains(&nm.coarse_points) {
            return Err(IdentifyError::field(
                "nelder_mead.coarse_points",
                nm.coarse_points,
                "2 ≤ nelder_mead.coarse_points ≤ 100",
            ));
        }
        if let Some(s) = nm.initial_step {
            check_range("nelder_mead.initial_step", s, 1e-6, 0.5)?;
        }
        if !(1..=1_000_000).contains(&nm.max_iters) {
            return Err(IdentifyError::field(
                "nelder_mead.max_iters",
                nm.max_iters,
                "1 ≤ nelder_mead.max_iters ≤ 1000000",
            ));
        }
        check_range("nelder_mead.sd_tolerance", nm.sd_tolerance, 0.0, 1.0)?;
        if f.cases.is_empty() {
            return Err(IdentifyError::field(
                "cases",
                "[]",
                "at least one [[cases]]",
            ));
        }
        let mut cases = Vec::with_capacity(f.cases.len());
        for (i, c) in f.cases.iter().enumerate() {
            let mut g = robot.gait.clone();
            g.amplitude_deg = c.amplitude_deg;
            g.frequency_hz = c.frequency_hz;
            g.phase_lag_deg = c.phase_lag_deg;
            g.validate(&format!("cases[{i}]"))?;
            if 2.0 / c.frequency_hz > f.duration_s {
                return Err(IdentifyError::field(
                    "duration_s",
                    f.duration_s,
                    format!(
                        "at least two beat periods of every case (cases[{i}]: duration_s ≥ {} s)",
                        2.0 / c.frequency_hz
                    ),
                ));
            }
            cases.push(TestCase {
                amplitude_deg: c.amplitude_deg,
                frequency_hz: c.frequency_hz,
                phase_lag_deg: c.phase_lag_deg,
                file: normalize(&base.join(&c.file)),
            });
        }
        Ok(Self {
            path: path.to_path_buf(),
            robot_path,
            robot,
            quantity: f.quantity,
            parameters,
            duration_s: f.duration_s,
            compare_from_s: f.compare_from_s,
            rtol: f.rtol,
            samples_per_cycle: f.samples_per_cycle,
            nelder_mead: f.nelder_mead,
            cases,
        })
    }

    /// The identified coefficients, in order.
    pub fn coefficients(&self) -> Vec<Coefficient> {
        self.parameters.iter().map(|p| p.coefficient).collect()
    }

    /// Number of points of the full grid.
    pub fn grid_points(&self) -> usize {
        self.parameters
            .iter()
            .map(|p| p.grid_values().len())
            .fold(1usize, |a, n| a.saturating_mul(n))
    }

    /// The simulation case of test case `i`.
    pub fn case(&self, i: usize) -> Case {
        let c = &self.cases[i];
        let gait = GaitSpec {
            amplitude_deg: c.amplitude_deg,
            frequency_hz: c.frequency_hz,
            phase_lag_deg: c.phase_lag_deg,
            ..self.robot.gait.clone()
        };
        Case {
            gait,
            thrust_test: self.quantity.thrust_test(),
            current_m_s: None,
            joint_model: None,
            duration_s: Some(self.duration_s),
            rtol: self.rtol,
            samples_per_cycle: self.samples_per_cycle,
        }
    }

    /// Simulate test case `i` on `robot`: sample times and the quantity.
    pub fn simulate_with(&self, robot: &RobotFile, i: usize) -> Result<Series, IdentifyError> {
        let out = run_case(robot, &self.case(i)).map_err(|source| {
            let c = &self.cases[i];
            IdentifyError::Simulation {
                case: i,
                amplitude_deg: c.amplitude_deg,
                frequency_hz: c.frequency_hz,
                coefficients: Coefficient::ALL
                    .iter()
                    .map(|k| format!("{} = {}", k.name(), k.get(robot)))
                    .collect::<Vec<_>>()
                    .join(", "),
                source,
            }
        })?;
        let y = self.quantity.series(&out.trajectory).to_vec();
        Ok(Series {
            t: out.trajectory.t,
            y,
        })
    }

    /// The robot with the identified coefficients set to `values` (in parameter order).
    pub fn robot_with(&self, values: &[f64]) -> Result<RobotFile, RobotError> {
        let pairs: Vec<(Coefficient, f64)> = self
            .parameters
            .iter()
            .zip(values)
            .map(|(p, &v)| (p.coefficient, v))
            .collect();
        with_coefficients(&self.robot, &pairs)
    }

    /// Read the measurement files of every case.
    pub fn load_measurements(&self) -> Result<Vec<Series>, IdentifyError> {
        self.cases
            .iter()
            .map(|c| read_measurement(&c.file, self.quantity))
            .collect()
    }
}

/// A time series: times (s) and values of the quantity.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Series {
    /// Times, s.
    pub t: Vec<f64>,
    /// Values, in the quantity's unit.
    pub y: Vec<f64>,
}

/// Read one measurement: a CSV with column `t_s` and the quantity's column, or a pool
/// recording reduced to the quantity (see [`read_recording_as`]).
pub fn read_measurement(path: &Path, quantity: Quantity) -> Result<Series, IdentifyError> {
    if let Some(s) = read_recording_as(path, quantity)? {
        return Ok(s);
    }
    let table = caudal_io::read_csv(path)?;
    let col = |name: &str| {
        table
            .column(name)
            .map(<[f64]>::to_vec)
            .ok_or_else(|| IdentifyError::MissingColumn {
                path: path.to_path_buf(),
                column: name.to_string(),
                found: table.names().collect::<Vec<_>>().join(", "),
            })
    };
    let t = col("t_s")?;
    let y = col(quantity.column())?;
    Ok(Series { t, y })
}

/// A pool recording as a measured series, or `None` if the file is not one
/// ([`caudal_lab::detect`] recognises it from its content):
/// - fin-tip displacement from a motion-capture take: the `fin_tip` marker's (else the last
///   marker's) offset across the first rigid body's axis in its own frame
///   ([`caudal_lab::analysis::fin_tip_lateral`]);
/// - thrust from a load-cell log: lever ratio × force;
/// - speed from a take or pose track: the filtered speed of the first rigid body
///   ([`caudal_lab::analysis::filtered_velocity`]).
///
/// Missing samples (dropped frames) are left out.
pub fn read_recording_as(path: &Path, quantity: Quantity) -> Result<Option<Series>, IdentifyError> {
    use caudal_lab::analysis::{filtered_velocity, fin_tip_lateral, AnalysisSettings};
    use caudal_lab::{detect, Recording};
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(None); // the CSV reader reports it
    };
    let Some(format) = detect::sniff(&text) else {
        return Ok(None);
    };
    let (_, rec) = detect::parse_recording(&text, None).map_err(|e| e.in_file(path))?;
    let bad = |reason: String| IdentifyError::Measurement {
        path: path.to_path_buf(),
        reason,
    };
    let (t, y) = match (quantity, rec) {
        (Quantity::FinTipDisplacement, Recording::Motion(m)) => {
            let body = m
                .bodies
                .first()
                .ok_or_else(|| bad("the take has no rigid body (the head)".into()))?;
            let tip = m
                .markers
                .iter()
                .find(|p| p.name == "fin_tip")
                .or(m.markers.last())
                .ok_or_else(|| bad("the take has no marker for the fin tip".into()))?;
            (tip.t.clone(), fin_tip_lateral(body, tip))
        }
        (Quantity::Thrust, Recording::Force(f)) => (f.t.clone(), f.thrust_n()),
        (Quantity::Speed, Recording::Motion(m)) => {
            let body = m
                .bodies
                .first()
                .ok_or_else(|| bad("the take has no rigid body".into()))?;
            let v = filtered_velocity(body, &AnalysisSettings::default())
                .map_err(|e| bad(e.to_string()))?;
            (v.t, v.speed_m_s)
        }
        (q, _) => {
            return Err(bad(format!(
                "a {} recording does not give the {} this identification fits",
                format.name(),
                q.name()
            )))
        }
    };
    let (t, y): (Vec<f64>, Vec<f64>) = t
        .into_iter()
        .zip(y)
        .filter(|(t, y)| t.is_finite() && y.is_finite())
        .unzip();
    if t.len() < 2 {
        return Err(bad("fewer than two usable samples".into()));
    }
    Ok(Some(Series { t, y }))
}

/// Write one measurement CSV (creating its folder).
pub fn write_measurement(path: &Path, quantity: Quantity, s: &Series) -> Result<(), IdentifyError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| IoError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let table = Table::new()
        .with("t_s", s.t.clone())
        .with(quantity.column(), s.y.clone());
    caudal_io::write_csv(path, &table)?;
    Ok(())
}

/// Linear interpolation of the uniform-or-not increasing series `(t, y)` at `tq`, clamped
/// to the end values outside the span.
fn interpolate(t: &[f64], y: &[f64], tq: f64) -> f64 {
    let n = t.len();
    if n == 0 {
        return f64::NAN;
    }
    if tq <= t[0] {
        return y[0];
    }
    if tq >= t[n - 1] {
        return y[n - 1];
    }
    let k = t.partition_point(|&x| x <= tq).clamp(1, n - 1);
    let (t0, t1) = (t[k - 1], t[k]);
    let w = if t1 > t0 { (tq - t0) / (t1 - t0) } else { 0.0 };
    y[k - 1] + w * (y[k] - y[k - 1])
}

// ---------------------------------------------------------------------------------------------
// The objective
// ---------------------------------------------------------------------------------------------

/// A progress report: evaluations done and, if known, the total.
pub type Progress<'a> = &'a (dyn Fn(usize, Option<usize>) + Sync);

/// The objective of one coefficient set.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Coefficient values, in parameter order.
    pub values: Vec<f64>,
    /// RMSE of each test case, in the quantity's unit.
    pub case_rmse: Vec<f64>,
    /// Mean of the case RMSEs (eqs. 3.22, 3.23, 4.34).
    pub rmse: f64,
}

/// An identification with its measurements: the objective function.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The identification.
    pub id: Identification,
    /// Measured series, one per case.
    pub data: Vec<Series>,
    /// Index of the first compared sample of each case.
    first: Vec<usize>,
}

impl Problem {
    /// Check the measurements against the identification.
    pub fn new(id: Identification, data: Vec<Series>) -> Result<Self, IdentifyError> {
        if data.len() != id.cases.len() {
            return Err(IdentifyError::field(
                "cases",
                data.len(),
                format!("one measured series per case ({} cases)", id.cases.len()),
            ));
        }
        let mut first = Vec::with_capacity(data.len());
        for (c, s) in id.cases.iter().zip(&data) {
            let bad = |reason: String| IdentifyError::Measurement {
                path: c.file.clone(),
                reason,
            };
            if s.t.len() != s.y.len() {
                return Err(bad(format!("{} times but {} values", s.t.len(), s.y.len())));
            }
            if let Some(i) = s.t.iter().chain(&s.y).position(|v| !v.is_finite()) {
                let row = i % s.t.len().max(1);
                return Err(bad(format!(
                    "row {} has a value that is not a finite number",
                    row + 1
                )));
            }
            if let Some(i) = s.t.windows(2).position(|w| w[1] <= w[0]) {
                return Err(bad(format!(
                    "t_s must increase: row {} has t_s = {} after {}",
                    i + 2,
                    s.t[i + 1],
                    s.t[i]
                )));
            }
            if let Some(&t) = s.t.iter().find(|&&t| t < 0.0 || t > id.duration_s + 1e-9) {
                return Err(bad(format!(
                    "t_s = {t} is outside the simulated span 0 ≤ t_s ≤ duration_s = {}",
                    id.duration_s
                )));
            }
            let k = s.t.partition_point(|&t| t < id.compare_from_s);
            if s.t.len() - k < 2 {
                return Err(bad(format!(
                    "fewer than two samples at t_s ≥ compare_from_s = {}",
                    id.compare_from_s
                )));
            }
            first.push(k);
        }
        Ok(Self { id, data, first })
    }

    /// Load an identification file and its measurement files.
    pub fn load(path: &Path) -> Result<Self, IdentifyError> {
        let id = Identification::load(path)?;
        let data = id.load_measurements()?;
        Self::new(id, data)
    }

    /// RMSE of case `i` between the measurement and the simulated series `sim`.
    pub fn rmse(&self, i: usize, sim: &Series) -> f64 {
        let m = &self.data[i];
        let k = self.first[i];
        let n = m.t.len() - k;
        let sum: f64 = (k..m.t.len())
            .map(|j| {
                let e = m.y[j] - interpolate(&sim.t, &sim.y, m.t[j]);
                e * e
            })
            .sum();
        (sum / n as f64).sqrt()
    }

    /// The simulated series of case `i` at `values`, interpolated at the measured times.
    pub fn fitted(&self, values: &[f64], i: usize) -> Result<Series, IdentifyError> {
        let robot = self.id.robot_with(values)?;
        let sim = self.id.simulate_with(&robot, i)?;
        let m = &self.data[i];
        Ok(Series {
            t: m.t.clone(),
            y: m.t
                .iter()
                .map(|&t| interpolate(&sim.t, &sim.y, t))
                .collect(),
        })
    }

    /// The objective at `values` (in parameter order); cases run in parallel if `parallel`.
    pub fn evaluate(&self, values: &[f64], parallel: bool) -> Result<Evaluation, IdentifyError> {
        let robot = self.id.robot_with(values)?;
        let one = |i: usize| -> Result<f64, IdentifyError> {
            let sim = self.id.simulate_with(&robot, i)?;
            Ok(self.rmse(i, &sim))
        };
        let n = self.id.cases.len();
        let case_rmse: Vec<f64> = if parallel {
            (0..n).into_par_iter().map(one).collect::<Result<_, _>>()?
        } else {
            (0..n).map(one).collect::<Result<_, _>>()?
        };
        let rmse = case_rmse.iter().sum::<f64>() / n as f64;
        Ok(Evaluation {
            values: values.to_vec(),
            case_rmse,
            rmse,
        })
    }

    /// Evaluate many points in parallel (cases sequential within a point), in order.
    fn evaluate_many(
        &self,
        points: &[Vec<f64>],
        done: &AtomicUsize,
        total: Option<usize>,
        progress: Option<Progress<'_>>,
    ) -> Result<Vec<Evaluation>, IdentifyError> {
        points
            .par_iter()
            .map(|p| {
                let e = self.evaluate(p, false);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(f) = progress {
                    f(d, total);
                }
                e
            })
            .collect()
    }
}

// ---------------------------------------------------------------------------------------------
// Methods
// ---------------------------------------------------------------------------------------------

/// Minimisation method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Brute force over the whole grid (the thesis's method).
    Grid,
    /// Nelder–Mead simplex (argmin).
    NelderMead,
}

impl Method {
    /// Name on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Grid => "grid",
            Method::NelderMead => "nelder-mead",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = IdentifyError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "grid" => Ok(Method::Grid),
            "nelder-mead" | "nelder_mead" => Ok(Method::NelderMead),
            _ => Err(IdentifyError::field("--method", s, "grid or nelder-mead")),
        }
    }
}

/// The evaluated grid: axes and one evaluation per point (last coefficient fastest).
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Grid values of each coefficient.
    pub axes: Vec<Vec<f64>>,
    /// Evaluations in row-major order.
    pub points: Vec<Evaluation>,
}

/// Result of an identification.
#[derive(Clone, Debug)]
pub struct Fit {
    /// Method used.
    pub method: Method,
    /// Coefficients identified.
    pub coefficients: Vec<Coefficient>,
    /// The best point.
    pub best: Evaluation,
    /// Objective evaluations (each simulates every test case once).
    pub evaluations: usize,
    /// Simulations run (evaluations × cases).
    pub simulations: usize,
    /// The grid (grid search) or the coarse start grid (Nelder–Mead), if any.
    pub surface: Option<Surface>,
    /// Every evaluation in order (Nelder–Mead only).
    pub history: Vec<Evaluation>,
    /// Simplex iterations (Nelder–Mead only).
    pub iterations: u64,
    /// Whether Nelder–Mead met its tolerance (always true for the grid).
    pub converged: bool,
}

impl Fit {
    /// The best values as (coefficient, value) pairs.
    pub fn best_pairs(&self) -> Vec<(Coefficient, f64)> {
        self.coefficients
            .iter()
            .copied()
            .zip(self.best.values.iter().copied())
            .collect()
    }
}

/// Index of the smallest objective (NaN last, ties to the first).
fn argmin_eval(points: &[Evaluation]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, e) in points.iter().enumerate() {
        if e.rmse.is_nan() {
            continue;
        }
        if best.is_none_or(|b| e.rmse < points[b].rmse) {
            best = Some(i);
        }
    }
    best.or(if points.is_empty() { None } else { Some(0) })
}

/// Every point of the product of `axes`, last axis fastest.
fn product(axes: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = vec![Vec::new()];
    for ax in axes {
        out = out
            .into_iter()
            .flat_map(|p| {
                ax.iter().map(move |&v| {
                    let mut q = p.clone();
                    q.push(v);
                    q
                })
            })
            .collect();
    }
    out
}

/// Run the chosen method.
pub fn identify(
    problem: &Problem,
    method: Method,
    progress: Option<Progress<'_>>,
) -> Result<Fit, IdentifyError> {
    match method {
        Method::Grid => grid_search(problem, progress),
        Method::NelderMead => nelder_mead(problem, progress),
    }
}

/// Brute force: evaluate every grid point (in parallel) and keep the best.
///
/// Deterministic: the points are evaluated independently and the best is the first minimum in
/// grid order, whatever the thread count. `progress` is called after each point with the
/// number done and the total.
pub fn grid_search(
    problem: &Problem,
    progress: Option<Progress<'_>>,
) -> Result<Fit, IdentifyError> {
    let axes: Vec<Vec<f64>> = problem
        .id
        .parameters
        .iter()
        .map(Parameter::grid_values)
        .collect();
    let total = problem.id.grid_points();
    if total > MAX_GRID_POINTS {
        return Err(IdentifyError::field(
            "coefficient steps",
            format!("{total} grid points"),
            format!("at most {MAX_GRID_POINTS} grid points; use larger steps or nelder-mead"),
        ));
    }
    let points = product(&axes);
    let done = AtomicUsize::new(0);
    let evals = problem.evaluate_many(&points, &done, Some(total), progress)?;
    let b = argmin_eval(&evals).ok_or_else(|| IdentifyError::Optimizer("empty grid".into()))?;
    let n = evals.len();
    Ok(Fit {
        method: Method::Grid,
        coefficients: problem.id.coefficients(),
        best: evals[b].clone(),
        evaluations: n,
        simulations: n * problem.id.cases.len(),
        surface: Some(Surface {
            axes,
            points: evals,
        }),
        history: Vec::new(),
        iterations: 0,
        converged: true,
    })
}

/// The Nelder–Mead cost on scaled coordinates, with a cache of evaluated points.
struct NmCost<'a> {
    problem: &'a Problem,
    scale: f64,
    cache: Mutex<HashMap<Vec<u64>, f64>>,
    history: Mutex<Vec<Evaluation>>,
    error: Mutex<Option<IdentifyError>>,
    done: AtomicUsize,
    progress: Option<Progress<'a>>,
}

impl NmCost<'_> {
    fn physical(&self, x: &[f64]) -> Vec<f64> {
        self.problem
            .id
            .parameters
            .iter()
            .zip(x)
            .map(|(p, &u)| p.from_unit(u))
            .collect()
    }
    fn key(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.clamp(0.0, 1.0).to_bits()).collect()
    }
    fn record(&self, x: &[f64], e: Evaluation) -> f64 {
        let c = e.rmse;
        lock(&self.cache).insert(Self::key(x), c);
        lock(&self.history).push(e);
        let d = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(f) = self.progress {
            f(d, None);
        }
        c
    }
    /// Evaluate several scaled points in parallel and cache them.
    fn prefill(&self, xs: &[Vec<f64>]) -> Result<Vec<Evaluation>, IdentifyError> {
        let phys: Vec<Vec<f64>> = xs.iter().map(|x| self.physical(x)).collect();
        let zero = AtomicUsize::new(0);
        let evals = self.problem.evaluate_many(&phys, &zero, None, None)?;
        for (x, e) in xs.iter().zip(&evals) {
            self.record(x, e.clone());
        }
        Ok(evals)
    }
    fn penalty(x: &[f64]) -> f64 {
        x.iter()
            .map(|&u| {
                let d = if u < 0.0 {
                    -u
                } else if u > 1.0 {
                    u - 1.0
                } else {
                    0.0
                };
                d * d
            })
            .sum::<f64>()
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A shared handle on [`NmCost`] for argmin's executor (which takes the problem by value).
struct NmRef<'a, 'b>(&'a NmCost<'b>);

impl argmin::core::CostFunction for NmRef<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        self.0.cost(x)
    }
}

impl NmCost<'_> {
    fn cost(&self, x: &[f64]) -> Result<f64, argmin::core::Error> {
        let cached = lock(&self.cache).get(&Self::key(x)).copied();
        let raw = match cached {
            Some(c) => c,
            None => match self.problem.evaluate(&self.physical(x), true) {
                Ok(e) => self.record(x, e),
                Err(e) => {
                    let msg = e.to_string();
                    lock(&self.error).get_or_insert(e);
                    return Err(argmin::core::Error::msg(msg));
                }
            },
        };
        let raw = if raw.is_nan() { f64::MAX / 4.0 } else { raw };
        Ok(raw / self.scale + 1e3 * Self::penalty(x))
    }
}

/// Nelder–Mead on the coefficients scaled to [0, 1] (argmin), from the box centre or a coarse
/// grid's best point. Points outside the box are clamped onto it and penalised quadratically.
/// `progress` is called after each evaluation (total unknown).
pub fn nelder_mead(
    problem: &Problem,
    progress: Option<Progress<'_>>,
) -> Result<Fit, IdentifyError> {
    use argmin::core::{Executor, State, TerminationReason, TerminationStatus};
    use argmin::solver::neldermead::NelderMead;

    let spec = &problem.id.nelder_mead;
    let n = problem.id.parameters.len();
    let mut cost = NmCost {
        problem,
        scale: 1.0,
        cache: Mutex::new(HashMap::new()),
        history: Mutex::new(Vec::new()),
        error: Mutex::new(None),
        done: AtomicUsize::new(0),
        progress,
    };
    // Start point.
    let (x0, surface, default_step) = match spec.start {
        Start::Centre => (vec![0.5; n], None, 0.25),
        Start::CoarseGrid => {
            let k = spec.coarse_points;
            let cells: Vec<f64> = (0..k).map(|i| (i as f64 + 0.5) / k as f64).collect();
            let xs = product(&vec![cells.clone(); n]);
            let evals = cost.prefill(&xs)?;
            let b = argmin_eval(&evals)
                .ok_or_else(|| IdentifyError::Optimizer("empty coarse grid".into()))?;
            let axes = problem
                .id
                .parameters
                .iter()
                .map(|p| cells.iter().map(|&u| p.from_unit(u)).collect())
                .collect();
            (
                xs[b].clone(),
                Some(Surface {
                    axes,
                    points: evals,
                }),
                1.0 / k as f64,
            )
        }
    };
    let step = spec.initial_step.unwrap_or(default_step);
    let mut simplex = vec![x0.clone()];
    for j in 0..n {
        let mut x = x0.clone();
        x[j] = if x[j] + step <= 1.0 {
            x[j] + step
        } else {
            x[j] - step
        };
        simplex.push(x);
    }
    let todo: Vec<Vec<f64>> = simplex
        .iter()
        .filter(|x| !lock(&cost.cache).contains_key(&NmCost::key(x)))
        .cloned()
        .collect();
    cost.prefill(&todo)?;
    let start_cost = lock(&cost.cache)
        .get(&NmCost::key(&x0))
        .copied()
        .unwrap_or(1.0);
    cost.scale = if start_cost.is_finite() && start_cost > 0.0 {
        start_cost
    } else {
        1.0
    };

    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(spec.sd_tolerance)
        .map_err(|e| IdentifyError::Optimizer(e.to_string()))?;
    let res = Executor::new(NmRef(&cost), solver)
        .configure(|s| s.max_iters(spec.max_iters))
        .run();
    if let Some(e) = lock(&cost.error).take() {
        return Err(e);
    }
    let res = res.map_err(|e| IdentifyError::Optimizer(e.to_string()))?;
    let state = res.state();
    let iterations = state.get_iter();
    let converged = matches!(
        state.get_termination_status(),
        TerminationStatus::Terminated(TerminationReason::SolverConverged)
    );
    let best_x = state
        .get_best_param()
        .cloned()
        .ok_or_else(|| IdentifyError::Optimizer("no best point".into()))?;
    let best_values = cost.physical(&best_x);
    let history = std::mem::take(&mut *lock(&cost.history));
    let best = match history.iter().find(|e| e.values == best_values) {
        Some(e) => e.clone(),
        None => problem.evaluate(&best_values, true)?,
    };
    let evaluations = cost.done.load(Ordering::Relaxed);
    Ok(Fit {
        method: Method::NelderMead,
        coefficients: problem.id.coefficients(),
        best,
        evaluations,
        simulations: evaluations * problem.id.cases.len(),
        surface,
        history,
        iterations,
        converged,
    })
}

// ---------------------------------------------------------------------------------------------
// Synthetic measurements
// ---------------------------------------------------------------------------------------------

/// SplitMix64: a small, fast, deterministic generator (Steele, Lea & Flood 2014).
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator with this seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1].
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal by the Box–Muller transform (one of the pair).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Options of [`synthesize`].
#[derive(Clone, Debug, PartialEq)]
pub struct SynthOptions {
    /// Standard deviation of the added Gaussian noise, in the quantity's unit.
    pub noise_std: f64,
    /// Seed of the noise (case `i` uses its own stream derived from it).
    pub seed: u64,
    /// Sample rate of the written series, Hz (None: the simulation's samples).
    pub sample_rate_hz: Option<f64>,
}

/// Simulate every case with the coefficients `values` set on the robot, sample and add noise.
pub fn synthesize(
    id: &Identification,
    values: &[(Coefficient, f64)],
    opts: &SynthOptions,
) -> Result<Vec<Series>, IdentifyError> {
    check_range("--noise-std", opts.noise_std, 0.0, 1e6)?;
    if let Some(r) = opts.sample_rate_hz {
        check_range("--sample-rate-hz", r, 1e-3, 1e6)?;
    }
    let robot = with_coefficients(&id.robot, values)?;
    (0..id.cases.len())
        .into_par_iter()
        .map(|i| {
            let sim = id.simulate_with(&robot, i)?;
            let t: Vec<f64> = match opts.sample_rate_hz {
                None => sim.t.clone(),
                Some(r) => {
                    let end = sim.t.last().copied().unwrap_or(0.0);
                    let n = (end * r + 1e-9).floor() as usize;
                    (0..=n)
                        .map(|k| round_to_step(k as f64 / r, 1e-9))
                        .filter(|&t| t <= end)
                        .collect()
                }
            };
            let mut rng =
                SplitMix64::new(opts.seed ^ (i as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03));
            let y = t
                .iter()
                .map(|&tq| interpolate(&sim.t, &sim.y, tq) + opts.noise_std * rng.normal())
                .collect();
            Ok(Series { t, y })
        })
        .collect()
}

/// Write synthesized series to the case files named in the identification; returns the paths.
pub fn write_measurements(
    id: &Identification,
    data: &[Series],
) -> Result<Vec<PathBuf>, IdentifyError> {
    id.cases
        .iter()
        .zip(data)
        .map(|(c, s)| write_measurement(&c.file, id.quantity, s).map(|()| c.file.clone()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_values_are_clean() {
        let p = Parameter {
            coefficient: Coefficient::FinDrag,
            min: 0.01,
            max: 3.0,
            step: 0.01,
        };
        let v = p.grid_values();
        assert_eq!(v.len(), 300);
        assert_eq!(v[199], 2.0);
        assert_eq!(*v.last().unwrap(), 3.0);
    }

    #[test]
    fn normal_has_unit_variance() {
        let mut r = SplitMix64::new(7);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let m = xs.iter().sum::<f64>() / n as f64;
        let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64;
        assert!(m.abs() < 0.02 && (v - 1.0).abs() < 0.02, "{m} {v}");
    }

    #[test]
    fn interpolation() {
        let t = [0.0, 1.0, 2.0];
        let y = [0.0, 10.0, 0.0];
        assert_eq!(interpolate(&t, &y, 0.5), 5.0);
        assert_eq!(interpolate(&t, &y, 1.5), 5.0);
        assert_eq!(interpolate(&t, &y, 2.0), 0.0);
    }

    #[test]
    fn assignments() {
        let a =
            parse_assignments("fin.drag_coefficient=2, fin.added_mass_coefficient = 0.1").unwrap();
        assert_eq!(
            a,
            vec![
                (Coefficient::FinDrag, 2.0),
                (Coefficient::FinAddedMass, 0.1)
            ]
        );
        assert!(parse_assignments("fin.drag=2").is_err());
        let e = parse_assignments("fin.drag_coefficient=-1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fin.drag_coefficient"), "{e}");
    }
}
