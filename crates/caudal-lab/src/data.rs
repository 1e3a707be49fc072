//! Recordings in memory: SI units, the planar pool frame, `NaN` for a missing sample.
//!
//! The pool frame is right-handed and planar: `x`, `y` in the water plane, yaw counter-clockwise
//! about the vertical `z` (seen from above). Importers convert to it (Motive's default frame is
//! Y-up with the pool in X–Z; see [`crate::motive`]). A dropped motion-capture frame keeps its
//! time stamp and holds `NaN` in every coordinate, so that rates stay uniform and gaps show.

/// A rigid body's planar pose over time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoseTrack {
    /// Name (the rigid body's name in the export, or `"robot"`).
    pub name: String,
    /// Time, s.
    pub t: Vec<f64>,
    /// Position in the pool plane, m (`NaN` where dropped).
    pub x: Vec<f64>,
    /// Position in the pool plane, m (`NaN` where dropped).
    pub y: Vec<f64>,
    /// Yaw about the vertical, rad, in (−π, π] as recorded (not unwrapped; `NaN` where dropped).
    pub yaw: Vec<f64>,
}

/// A single marker's planar position over time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointTrack {
    /// Name (e.g. `"fin_tip"`, or Motive's `"Head:Marker1"`).
    pub name: String,
    /// Time, s.
    pub t: Vec<f64>,
    /// Position in the pool plane, m (`NaN` where dropped).
    pub x: Vec<f64>,
    /// Position in the pool plane, m (`NaN` where dropped).
    pub y: Vec<f64>,
}

/// A motion-capture take: rigid bodies and loose markers on one time base.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotionTake {
    /// Frame rate, Hz (from the header, or from the time stamps).
    pub frame_rate_hz: f64,
    /// Rigid bodies.
    pub bodies: Vec<PoseTrack>,
    /// Markers (unlabelled or labelled), including rigid-body member markers.
    pub markers: Vec<PointTrack>,
}

/// A load-cell log of the thrust rig.
///
/// The cell sits on a lever: `thrust = lever_ratio × force` at the cell, with
/// `lever_ratio = l_cell / l_thrust` (arm of the cell over arm of the thrust line about the
/// lever's pivot).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForceLog {
    /// Time, s.
    pub t: Vec<f64>,
    /// Force measured at the cell, N (`NaN` where missing).
    pub force_n: Vec<f64>,
    /// Lever ratio of the rig, dimensionless.
    pub lever_ratio: f64,
}

impl ForceLog {
    /// Thrust on the robot at each sample, N.
    pub fn thrust_n(&self) -> Vec<f64> {
        self.force_n.iter().map(|f| f * self.lever_ratio).collect()
    }
}

/// One motor's supply channel in a power log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotorChannel {
    /// Name (`"1"`, `"2"`, … or the column's label).
    pub name: String,
    /// Supply voltage, V.
    pub voltage_v: Vec<f64>,
    /// Current, A.
    pub current_a: Vec<f64>,
}

/// A power log: voltage and current per motor, on its own time base (usually a different rate
/// from the tracking).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PowerLog {
    /// Time, s.
    pub t: Vec<f64>,
    /// One channel per motor.
    pub motors: Vec<MotorChannel>,
}

impl PowerLog {
    /// Total electrical power Σ U·I at each sample, W (`NaN` where any channel is missing).
    pub fn total_power_w(&self) -> Vec<f64> {
        (0..self.t.len())
            .map(|k| {
                self.motors
                    .iter()
                    .map(|m| m.voltage_v[k] * m.current_a[k])
                    .sum()
            })
            .collect()
    }
}

/// Whatever one file held.
#[derive(Clone, Debug, PartialEq)]
pub enum Recording {
    /// Motion capture (Motive export or plain pose CSV).
    Motion(MotionTake),
    /// Load-cell log.
    Force(ForceLog),
    /// Power log.
    Power(PowerLog),
}

/// A value with its uncertainty (half the spread, see [`crate::analysis`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Best value (mean over cycles or runs).
    pub value: f64,
    /// Uncertainty, same unit (half of max − min over cycles or runs); 0 when only one sample.
    pub uncertainty: f64,
    /// How many cycles or runs it came from.
    pub samples: usize,
}

impl Estimate {
    /// The mean of `values` with half their spread as the uncertainty; `None` if empty or
    /// non-finite.
    pub fn from_samples(values: &[f64]) -> Option<Self> {
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        Some(Estimate {
            value: mean,
            uncertainty: 0.5 * (hi - lo),
            samples: values.len(),
        })
    }
}
