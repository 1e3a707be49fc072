//! The native module `caudal._caudal` of the Python package `caudal` (issue 16).
//!
//! It is a thin layer over caudal-study: [`Robot::simulate`] calls the same functions as
//! `caudal simulate --json` ([`caudal_study::simulate`]), so the summary has exactly the
//! CLI's keys and values. The summary crosses as a JSON string (floats round-trip exactly),
//! the time series as named columns of floats; the pure-Python layer turns them into a dict
//! and a DataFrame. The GIL is released while the engine runs. [`stepping`] steps a robot
//! from Python (`Robot.simulator`), [`sweep`] runs studies (locally or in chunks anywhere).

mod reports;
mod stepping;
mod sweep;

use caudal_robots::GaitKind;
use caudal_study::simulate::{self, SimulateOptions};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    _caudal,
    InputError,
    PyValueError,
    "A bad input (a robot file, a parameter out of range): the message names the field and its allowed range, as the CLI's does."
);

/// A robot loaded from its TOML file.
#[pyclass(module = "caudal._caudal", frozen)]
struct Robot {
    robot: caudal_robots::Robot,
    path: String,
}

/// The robot files of the repository's `robots/`, embedded in the wheel.
const BUNDLED: [(&str, &str); 8] = [
    (
        "tadpole-n2",
        include_str!("../../../robots/tadpole-n2.toml"),
    ),
    (
        "tadpole-n3",
        include_str!("../../../robots/tadpole-n3.toml"),
    ),
    (
        "tadpole-n4",
        include_str!("../../../robots/tadpole-n4.toml"),
    ),
    (
        "tadpole-n5",
        include_str!("../../../robots/tadpole-n5.toml"),
    ),
    (
        "stiffness-fish",
        include_str!("../../../robots/stiffness-fish.toml"),
    ),
    (
        "bistable-fish",
        include_str!("../../../robots/bistable-fish.toml"),
    ),
    (
        "bistable-fish-wide",
        include_str!("../../../robots/bistable-fish-wide.toml"),
    ),
    (
        "rigid-tail-fish",
        include_str!("../../../robots/rigid-tail-fish.toml"),
    ),
];

/// Columns of the time series: (name with unit, values as a numpy array that owns the
/// engine's buffer: handed over, not copied).
type Columns<'py> = Vec<(String, Bound<'py, numpy::PyArray1<f64>>)>;

#[pymethods]
impl Robot {
    /// Load a robot file (TOML). Raises `InputError` if it is missing or invalid.
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        let robot = py
            .detach(|| caudal_robots::load_robot(&path))
            .map_err(|e| InputError::new_err(e.to_string()))?;
        Ok(Self {
            robot,
            path: path.display().to_string(),
        })
    }

    /// A robot bundled with the package (`robots/NAME.toml` of the repository, embedded at
    /// build time), e.g. `tadpole-n3`.
    #[staticmethod]
    fn bundled(name: &str) -> PyResult<Self> {
        let Some((_, text)) = BUNDLED.iter().find(|(n, _)| *n == name) else {
            let names: Vec<&str> = BUNDLED.iter().map(|(n, _)| *n).collect();
            return Err(InputError::new_err(format!(
                "robot = {name} is out of range: one of {}",
                names.join(", ")
            )));
        };
        let path = format!("robots/{name}.toml");
        let t: toml::Table =
            toml::from_str(text).map_err(|e| PyRuntimeError::new_err(format!("{path}: {e}")))?;
        let robot = caudal_robots::robot_from_table(t, std::path::Path::new(&path))
            .map_err(|e| InputError::new_err(e.to_string()))?;
        Ok(Self { robot, path })
    }

    /// The robot's name (the file's `name`).
    #[getter]
    fn name(&self) -> String {
        self.robot.name().to_string()
    }

    /// The path the robot was loaded from.
    #[getter]
    fn path(&self) -> String {
        self.path.clone()
    }

    /// A steppable engine for the gait with these overrides (checked as `simulate`'s are;
    /// a duration is not taken: the caller advances as far as it likes).
    #[pyo3(signature = (*, amplitude_deg=None, frequency_hz=None, phase_lag_deg=None, bias_deg=None,
        current_m_s=None, servo_model=false, gait=None, mode=None, gamma_m=None, delta_l_m=None,
        rtol=None, atol=None))]
    #[allow(clippy::too_many_arguments)]
    fn simulator(
        &self,
        py: Python<'_>,
        amplitude_deg: Option<f64>,
        frequency_hz: Option<f64>,
        phase_lag_deg: Option<f64>,
        bias_deg: Option<f64>,
        current_m_s: Option<f64>,
        servo_model: bool,
        gait: Option<String>,
        mode: Option<String>,
        gamma_m: Option<f64>,
        delta_l_m: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
    ) -> PyResult<stepping::Simulator> {
        // `gait = "direct"`: joint targets set between steps (`set(joint_targets_deg=...)`).
        let direct = gait.as_deref() == Some("direct");
        let opts = SimulateOptions {
            amplitude_deg,
            frequency_hz,
            phase_lag_deg,
            bias_deg,
            current_m_s,
            servo_model,
            gait: if direct { None } else { gait },
            mode,
            gamma_m,
            delta_l_m,
            rtol,
            atol,
            ..SimulateOptions::default()
        };
        let mut case = simulate::prepare(&self.robot, &self.path, &opts)
            .map_err(|e| InputError::new_err(e.0))?;
        if direct {
            if !matches!(case.gait.kind, GaitKind::Cpg | GaitKind::Wave) {
                return Err(InputError::new_err(format!(
                    "gait = direct is out of range: joint targets drive chain robots (gait.kind cpg or wave), not {} (gait.kind = {:?})",
                    self.path, case.gait.kind
                )));
            }
            case.gait.kind = GaitKind::Direct;
        }
        let inner = py
            .detach(|| caudal_study::stepper::Stepper::new(&self.robot, &case))
            .map_err(stepping::py_err)?;
        Ok(stepping::Simulator {
            inner: std::sync::Mutex::new(inner),
        })
    }

    /// Simulate one gait; returns (summary as JSON text, time-series columns).
    #[pyo3(signature = (*, amplitude_deg=None, frequency_hz=None, phase_lag_deg=None, bias_deg=None,
        duration_s=None, current_m_s=None, thrust_test=false, servo_model=false, gait=None,
        mode=None, gamma_m=None, delta_l_m=None, rtol=None, atol=None, samples_per_cycle=None))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        amplitude_deg: Option<f64>,
        frequency_hz: Option<f64>,
        phase_lag_deg: Option<f64>,
        bias_deg: Option<f64>,
        duration_s: Option<f64>,
        current_m_s: Option<f64>,
        thrust_test: bool,
        servo_model: bool,
        gait: Option<String>,
        mode: Option<String>,
        gamma_m: Option<f64>,
        delta_l_m: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
        samples_per_cycle: Option<usize>,
    ) -> PyResult<(String, Columns<'py>)> {
        let opts = SimulateOptions {
            amplitude_deg,
            frequency_hz,
            phase_lag_deg,
            bias_deg,
            duration_s,
            current_m_s,
            thrust_test,
            servo_model,
            gait,
            mode,
            gamma_m,
            delta_l_m,
            rtol,
            atol,
            samples_per_cycle,
        };
        let case = simulate::prepare(&self.robot, &self.path, &opts)
            .map_err(|e| InputError::new_err(e.0))?;
        let sim = py
            .detach(|| simulate::simulate(&self.robot, &self.path, &case))
            .map_err(|e| {
                if e.is_input_error() {
                    InputError::new_err(e.to_string())
                } else {
                    PyRuntimeError::new_err(e.to_string())
                }
            })?;
        let json = serde_json::to_string(&sim.summary)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let cols = simulate::table(&sim.output)
            .columns
            .into_iter()
            .map(|c| (c.name, numpy::PyArray1::from_vec(py, c.values)))
            .collect();
        Ok((json, cols))
    }
}

/// The native module.
#[pymodule]
fn _caudal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Robot>()?;
    m.add_class::<stepping::Simulator>()?;
    m.add_class::<sweep::Study>()?;
    m.add_class::<sweep::SweepFolder>()?;
    m.add_function(wrap_pyfunction!(reports::optimize, m)?)?;
    m.add_function(wrap_pyfunction!(reports::identify, m)?)?;
    m.add_function(wrap_pyfunction!(reports::analyze, m)?)?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    Ok(())
}
