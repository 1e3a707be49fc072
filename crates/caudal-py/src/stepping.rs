//! `caudal._caudal.Simulator`: issue 7's stepping in Python over
//! [`caudal_study::stepper::Stepper`] — `set(...)` between steps, `advance(dt)` with the GIL
//! released, `state()` as a dict of the sensors' readings (units in the keys).

use crate::InputError;
use caudal_core::Command;
use caudal_study::stepper::Stepper;
use caudal_study::StudyError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard};

/// A bad input names its field; a failing engine is a runtime error.
pub(crate) fn py_err(e: StudyError) -> PyErr {
    if e.is_input_error() {
        InputError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

/// A robot's engine, built once, stepped and steered from Python.
#[pyclass(module = "caudal._caudal")]
pub struct Simulator {
    /// The engine (a mutex: a Python object may be shared by threads).
    pub(crate) inner: Mutex<Stepper>,
}

impl Simulator {
    fn lock(&self) -> PyResult<MutexGuard<'_, Stepper>> {
        self.inner
            .lock()
            .map_err(|_| PyRuntimeError::new_err("the simulator failed in another thread"))
    }
}

fn radians(name: &str, v: &[f64]) -> PyResult<Vec<f64>> {
    v.iter()
        .map(|d| {
            if d.is_finite() {
                Ok(d.to_radians())
            } else {
                Err(InputError::new_err(format!(
                    "{name} = {d} is out of range: a finite angle in degrees"
                )))
            }
        })
        .collect()
}

#[pymethods]
impl Simulator {
    /// Steer between steps; every argument left at None is unchanged.
    #[pyo3(signature = (*, amplitude_deg=None, frequency_hz=None, phase_lag_deg=None,
        bias_deg=None, amplitudes_deg=None, biases_deg=None, joint_targets_deg=None,
        free_length_m=None))]
    #[allow(clippy::too_many_arguments)]
    fn set(
        &self,
        amplitude_deg: Option<f64>,
        frequency_hz: Option<f64>,
        phase_lag_deg: Option<f64>,
        bias_deg: Option<f64>,
        amplitudes_deg: Option<Vec<f64>>,
        biases_deg: Option<Vec<f64>>,
        joint_targets_deg: Option<Vec<f64>>,
        free_length_m: Option<f64>,
    ) -> PyResult<()> {
        let mut cmds = Vec::new();
        for (name, v) in [
            ("amplitude_deg", amplitude_deg),
            ("phase_lag_deg", phase_lag_deg),
            ("bias_deg", bias_deg),
        ] {
            if let Some(v) = v {
                let r = radians(name, &[v])?[0];
                cmds.push(match name {
                    "amplitude_deg" => Command::Amplitude(r),
                    "phase_lag_deg" => Command::PhaseLag(r),
                    _ => Command::Bias(r),
                });
            }
        }
        if let Some(f) = frequency_hz {
            cmds.push(Command::Frequency(f));
        }
        if let Some(v) = amplitudes_deg {
            cmds.push(Command::Amplitudes(radians("amplitudes_deg", &v)?));
        }
        if let Some(v) = biases_deg {
            cmds.push(Command::Biases(radians("biases_deg", &v)?));
        }
        if let Some(v) = joint_targets_deg {
            cmds.push(Command::JointTargets(radians("joint_targets_deg", &v)?));
        }
        for c in &cmds {
            self.lock()?.steer(c).map_err(py_err)?;
        }
        if let Some(ls) = free_length_m {
            self.lock()?.set_free_length(ls).map_err(py_err)?;
        }
        Ok(())
    }

    /// Advance by `dt` seconds (the GIL is released).
    fn advance(&self, py: Python<'_>, dt: f64) -> PyResult<()> {
        // The lock is taken with the GIL released, never held across a release.
        py.detach(|| {
            let mut s = self.lock()?;
            s.advance(dt).map_err(py_err)
        })
    }

    /// Back to the start state (the robot file's gait and free length).
    fn reset(&self, py: Python<'_>) -> PyResult<()> {
        py.detach(|| {
            let mut s = self.lock()?;
            s.reset().map_err(py_err)
        })
    }

    /// The sensors' readings now, as a dict (units in the keys).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.lock()?.state().map_err(py_err)?;
        let d = PyDict::new(py);
        d.set_item("t_s", s.t_s)?;
        d.set_item("x_m", s.x_m)?;
        d.set_item("y_m", s.y_m)?;
        d.set_item("yaw_rad", s.yaw_rad)?;
        d.set_item("yaw_rate_rad_s", s.yaw_rate_rad_s)?;
        d.set_item("forward_speed_m_s", s.forward_speed_m_s)?;
        d.set_item("lateral_speed_m_s", s.lateral_speed_m_s)?;
        d.set_item("joint_angle_rad", s.joint_angle_rad)?;
        d.set_item("joint_rate_rad_s", s.joint_rate_rad_s)?;
        d.set_item("joint_torque_n_m", s.joint_torque_n_m)?;
        d.set_item("servo_current_a", s.servo_current_a)?;
        d.set_item("power_w", s.power_w)?;
        d.set_item("work_j", s.work_j)?;
        d.set_item("electrical_energy_j", s.electrical_energy_j)?;
        d.set_item("free_length_m", s.free_length_m)?;
        Ok(d)
    }

    /// Time since the start, s.
    #[getter]
    fn time_s(&self) -> PyResult<f64> {
        self.lock().map(|s| s.time())
    }

    /// Beat period of the gait now, s.
    #[getter]
    fn period_s(&self) -> PyResult<f64> {
        self.lock().map(|s| s.period())
    }

    /// Names of the actuated joints, in the order of the state's joint lists.
    #[getter]
    fn joints(&self) -> PyResult<Vec<String>> {
        self.lock().map(|s| s.joints().to_vec())
    }

    /// Robot mass, kg.
    #[getter]
    fn mass_kg(&self) -> PyResult<f64> {
        self.lock().map(|s| s.mass())
    }

    /// Body length, m.
    #[getter]
    fn body_length_m(&self) -> PyResult<f64> {
        self.lock().map(|s| s.body_length())
    }

    /// The stiffness fish's slider range `(min, max)`, m; None for other robots.
    #[getter]
    fn free_length_range_m(&self) -> PyResult<Option<(f64, f64)>> {
        self.lock().map(|s| s.free_length_range())
    }
}
