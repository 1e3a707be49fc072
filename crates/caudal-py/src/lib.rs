//! The native module `caudal._caudal` of the Python package `caudal` (issue 16).
//!
//! It is a thin layer over caudal-study: [`Robot::simulate`] calls the same functions as
//! `caudal simulate --json` ([`caudal_study::simulate`]), so the summary has exactly the
//! CLI's keys and values. The summary crosses as a JSON string (floats round-trip exactly),
//! the time series as named columns of floats; the pure-Python layer turns them into a dict
//! and a DataFrame. The GIL is released while the engine runs.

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

/// Columns of the time series: (name with unit, values).
type Columns = Vec<(String, Vec<f64>)>;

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

    /// Simulate one gait; returns (summary as JSON text, time-series columns).
    #[pyo3(signature = (*, amplitude_deg=None, frequency_hz=None, phase_lag_deg=None, bias_deg=None,
        duration_s=None, current_m_s=None, thrust_test=false, servo_model=false, gait=None,
        mode=None, gamma_m=None, delta_l_m=None, rtol=None, atol=None, samples_per_cycle=None))]
    #[allow(clippy::too_many_arguments)]
    fn simulate(
        &self,
        py: Python<'_>,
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
    ) -> PyResult<(String, Columns)> {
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
            .map(|c| (c.name, c.values))
            .collect();
        Ok((json, cols))
    }
}

/// The native module.
#[pymodule]
fn _caudal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Robot>()?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    Ok(())
}
