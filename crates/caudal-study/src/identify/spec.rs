//! The identification file (TOML schema, `docs/identification.md`), checked and resolved into
//! an [`Identification`]: coefficient boxes and grids, test cases and their simulation.

use super::quantity::names_list;
use super::{with_coefficients, Coefficient, IdentifyError, Quantity, Series};
use crate::case::{run_case, Case};
use caudal_robots::error::check_range;
use caudal_robots::{GaitSpec, RobotError, RobotFile};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
pub(super) fn round_to_step(v: f64, step: f64) -> f64 {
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
            // An identification's rtol tightens atol with it (atol ≤ rtol/100), said here
            // rather than done silently by every case.
            atol: self
                .rtol
                .map(|r| (r * 1e-2).min(self.robot.simulation.atol)),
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
                source: Box::new(source),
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
            .map(|c| super::read_measurement(&c.file, self.quantity))
            .collect()
    }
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
}
