//! Options of the generator: sample rates, the rig, placement in the pool, noise and
//! dropouts ([`PoolNoise`]) and the instruments' resolution ([`RESOLUTION`]).

use super::error::check;
use super::PoolError;
use caudal_lab::motive::MotiveWriteOptions;

/// Measurement noise and dropouts of a synthetic run.
#[derive(Clone, Debug, PartialEq)]
pub struct PoolNoise {
    /// Standard deviation of each tracked position coordinate, m.
    pub position_sd_m: f64,
    /// Standard deviation of the tracked yaw, degrees.
    pub yaw_sd_deg: f64,
    /// Probability that a track drops a single frame (0 ≤ p < 0.5).
    pub dropout_fraction: f64,
    /// Longer dropouts of every track: `(start_s, length_s)`.
    pub gaps: Vec<(f64, f64)>,
    /// Standard deviation of the load-cell force, N.
    pub force_sd_n: f64,
    /// Standard deviation of each motor current, A.
    pub current_sd_a: f64,
    /// Standard deviation of each motor voltage, V.
    pub voltage_sd_v: f64,
    /// Seed of every noise stream.
    pub seed: u64,
}

impl Default for PoolNoise {
    /// A pool tracker's 2 mm and 0.5°, 2 % single dropped frames, no gaps, 0.05 N on the load
    /// cell, 10 mA and 20 mV on the power log, seed 1.
    fn default() -> Self {
        Self {
            position_sd_m: 0.002,
            yaw_sd_deg: 0.5,
            dropout_fraction: 0.02,
            gaps: Vec::new(),
            force_sd_n: 0.05,
            current_sd_a: 0.01,
            voltage_sd_v: 0.02,
            seed: 1,
        }
    }
}

impl PoolNoise {
    /// No noise and no dropouts (the simulator's values, sampled).
    pub fn none() -> Self {
        Self {
            position_sd_m: 0.0,
            yaw_sd_deg: 0.0,
            dropout_fraction: 0.0,
            gaps: Vec::new(),
            force_sd_n: 0.0,
            current_sd_a: 0.0,
            voltage_sd_v: 0.0,
            seed: 0,
        }
    }

    /// Check every value against its range.
    pub fn validate(&self) -> Result<(), PoolError> {
        let sd = |name: &str, v: f64| check(name, v, (0.0..=1e3).contains(&v), "0 ≤ sd ≤ 1000");
        sd("position_sd_m", self.position_sd_m)?;
        sd("yaw_sd_deg", self.yaw_sd_deg)?;
        sd("force_sd_n", self.force_sd_n)?;
        sd("current_sd_a", self.current_sd_a)?;
        sd("voltage_sd_v", self.voltage_sd_v)?;
        check(
            "dropout_fraction",
            self.dropout_fraction,
            (0.0..0.5).contains(&self.dropout_fraction),
            "0 ≤ dropout_fraction < 0.5",
        )?;
        for &(s, l) in &self.gaps {
            check("gap start_s", s, s >= 0.0, "start_s ≥ 0")?;
            check("gap length_s", l, l > 0.0, "length_s > 0")?;
        }
        Ok(())
    }
}

/// Options of [`synthesize_run`].
#[derive(Clone, Debug)]
pub struct PoolOptions {
    /// Motion-capture frame rate, Hz.
    pub tracking_rate_hz: f64,
    /// Power-log sample rate, Hz.
    pub power_rate_hz: f64,
    /// Time of the power log's first sample, s (the logger starts after the tracker).
    pub power_start_offset_s: f64,
    /// Load-cell sample rate, Hz (`None`: no load-cell log and, for a swimming run, no rig run).
    pub loadcell_rate_hz: Option<f64>,
    /// Lever ratio of the thrust rig, `l_cell / l_thrust` (thrust = ratio × force at the cell).
    pub lever_ratio: f64,
    /// Simulation samples per beat period (the sim is interpolated at the tracker's times).
    pub samples_per_cycle: usize,
    /// Position of the `head_marker` marker in the head frame (forward, left), m.
    pub head_marker_offset_m: [f64; 2],
    /// Placement of the simulation frame in the pool frame: `[x_m, y_m, yaw_deg]` (the robot
    /// starts there, heading along `yaw_deg`).
    pub origin: [f64; 3],
    /// How the take is written.
    pub motive: MotiveWriteOptions,
    /// Noise and dropouts.
    pub noise: PoolNoise,
    /// Round the recorded values to an instrument's resolution (see [`RESOLUTION`]), which
    /// also keeps the files small; `false` keeps every bit of the simulation.
    pub quantize: bool,
}

/// Resolution of the recorded values when [`PoolOptions::quantize`] is set: positions
/// 0.01 mm, yaw 10 µrad, voltage 1 mV, current 0.1 mA, force 0.1 mN.
pub const RESOLUTION: Resolution = Resolution {
    position_m: 1e-5,
    yaw_rad: 1e-5,
    voltage_v: 1e-3,
    current_a: 1e-4,
    force_n: 1e-4,
};

/// Resolutions of the recorded quantities (see [`RESOLUTION`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolution {
    /// Position, m.
    pub position_m: f64,
    /// Yaw, rad.
    pub yaw_rad: f64,
    /// Voltage, V.
    pub voltage_v: f64,
    /// Current, A.
    pub current_a: f64,
    /// Force, N.
    pub force_n: f64,
}

/// `v` rounded to a multiple of `step` when `on` (printed without binary noise: the multiple
/// is divided, not multiplied, back).
pub(super) fn quantize(v: f64, step: f64, on: bool) -> f64 {
    if on && v.is_finite() {
        (v / step).round() / (1.0 / step).round()
    } else {
        v
    }
}

impl Default for PoolOptions {
    /// 120 Hz tracking, 50 Hz power from 13.7 ms, 200 Hz load cell with lever ratio 0.6, 120
    /// simulation samples per period, marker 6 cm ahead and 4 cm left of the head mass centre,
    /// the robot starting at the pool origin heading along `x`, Motive's default export
    /// (quaternions, mm, Y up) and [`PoolNoise::default`].
    fn default() -> Self {
        Self {
            tracking_rate_hz: 120.0,
            power_rate_hz: 50.0,
            power_start_offset_s: 0.0137,
            loadcell_rate_hz: Some(200.0),
            lever_ratio: 0.6,
            samples_per_cycle: 120,
            head_marker_offset_m: [0.06, 0.04],
            origin: [0.0, 0.0, 0.0],
            motive: MotiveWriteOptions::default(),
            noise: PoolNoise::default(),
            quantize: true,
        }
    }
}

impl PoolOptions {
    /// Check every value against its range.
    pub fn validate(&self) -> Result<(), PoolError> {
        let rate = |name: &str, v: f64| check(name, v, v > 0.0 && v <= 1e5, "0 < rate ≤ 100000 Hz");
        rate("tracking_rate_hz", self.tracking_rate_hz)?;
        rate("power_rate_hz", self.power_rate_hz)?;
        if let Some(r) = self.loadcell_rate_hz {
            rate("loadcell_rate_hz", r)?;
        }
        check(
            "power_start_offset_s",
            self.power_start_offset_s,
            (0.0..=60.0).contains(&self.power_start_offset_s),
            "0 ≤ power_start_offset_s ≤ 60",
        )?;
        check(
            "lever_ratio",
            self.lever_ratio,
            self.lever_ratio > 0.0 && self.lever_ratio <= 1e3,
            "0 < lever_ratio ≤ 1000",
        )?;
        check(
            "samples_per_cycle",
            self.samples_per_cycle as f64,
            (8..=100_000).contains(&self.samples_per_cycle),
            "8 ≤ samples_per_cycle ≤ 100000",
        )?;
        for (name, v) in [
            ("head_marker_offset_m[0]", self.head_marker_offset_m[0]),
            ("head_marker_offset_m[1]", self.head_marker_offset_m[1]),
            ("origin[0] (x_m)", self.origin[0]),
            ("origin[1] (y_m)", self.origin[1]),
        ] {
            check(name, v, v.abs() <= 1e3, "|value| ≤ 1000 m")?;
        }
        check(
            "origin[2] (yaw_deg)",
            self.origin[2],
            self.origin[2].abs() <= 360.0,
            "−360 ≤ yaw_deg ≤ 360",
        )?;
        self.noise.validate()
    }
}
