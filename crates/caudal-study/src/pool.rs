//! Synthetic pool experiments: the files a pool test of the thesis (Secs. 3.3, 3.4, 4.3, 5.3)
//! would give, made from a simulation with known noise, so that the importers and metrics of
//! `caudal-lab` can be tried end to end and checked against a known ground truth.
//!
//! [`synthesize_run`] simulates one [`Case`] of a robot and turns it into
//! - a motion-capture take ([`MotionTake`], written as an OptiTrack Motive CSV export): the rigid
//!   body `"head"` (position of the head mass centre and yaw) and two markers, `"head_marker"`
//!   (fixed on the head at [`PoolOptions::head_marker_offset_m`] in the head frame) and
//!   `"fin_tip"`, sampled at [`PoolOptions::tracking_rate_hz`];
//! - a power log ([`PowerLog`]): supply voltage and current of each motor (one per actuated
//!   joint; two per five-bar joint), at [`PoolOptions::power_rate_hz`] from
//!   [`PoolOptions::power_start_offset_s`] on, a different time base from the tracking;
//! - optionally a load-cell log ([`ForceLog`]) of the thrust rig at
//!   [`PoolOptions::loadcell_rate_hz`]: the force at the cell, `thrust / lever_ratio`;
//! - the ground truth ([`PoolTruth`]): the simulator's own metrics of the run (its `Summary`).
//!
//! All time stamps share one clock, with `t = 0` the start of the simulation (robot at rest and
//! straight, the CPG starting).
//!
//! # How each signal is made
//! - **Head.** The simulation runs with [`PoolOptions::samples_per_cycle`] samples per period
//!   (120 by default, finer than the tracker) and is interpolated at the tracker's frame times
//!   by cubic Hermite interpolation with the simulated velocities (`u`, `v` turned to the
//!   world, and the yaw rate), then placed in the pool by [`PoolOptions::origin`]. Yaw is
//!   recorded wrapped into (−π, π].
//! - **Fin tip.** The trajectory holds the fin tip's lateral offset in the head frame
//!   (`tip_lateral`) but not its axial one: the marker is put at a constant axial offset
//!   `−(body length − head length / 2)` from the head mass centre (the straight body's tip; the
//!   head mass centre sits half a head length behind the nose) and at the simulated lateral
//!   offset. Only the lateral component in the head frame is meant to be analysed.
//! - **Power.** Motor `i`'s electrical power is the servo model's
//!   ([`caudal_core::Servo::electrical_power`]) for that joint's torque and rate, the rate by
//!   central differences of the sampled joint angle (the same quantity as the trajectory's
//!   `electrical_power`, whose per-motor sum it matches to the differencing error). The
//!   channel's voltage is the servo's supply voltage `U`, its current `I = P / U`; both are
//!   then noised independently, so `U·I` stays unbiased. Robots with tether-driven five-bars
//!   (the bistable fish) give one channel `"total"` carrying the trajectory's electrical power,
//!   since the motor split needs the gait commands.
//! - **Load cell.** For a swimming run, a second run of the same case with the head clamped
//!   (`thrust_test = true`) gives the rig reaction along the head axis; for a rig run, the run
//!   itself. Force at the cell = `thrust / lever_ratio` + noise, linearly interpolated.
//!
//! # Noise ([`PoolNoise`])
//! Gaussian (SplitMix64 and Box–Muller, as [`crate::identify::synthesize`]), one stream per
//! signal derived from the seed, so a seed gives the same files on any machine. Position noise
//! is independent in `x` and `y` of the rigid body and of each marker; yaw noise is added
//! before wrapping. Each track (the rigid body, each marker) drops single frames independently
//! with probability `dropout_fraction`; every track is dropped over each gap
//! `(start_s, length_s)` (`start_s ≤ t < start_s + length_s`). A dropped frame keeps its time
//! and holds `NaN` in every coordinate of that track. Noise is drawn for every frame, dropped or
//! not, so changing the dropouts leaves the noise of the other frames as it was.
//!
//! With [`PoolOptions::quantize`] (the default) the recorded values are then rounded to an
//! instrument's resolution ([`RESOLUTION`]: 0.01 mm, 10 µrad, 1 mV, 0.1 mA, 0.1 mN) and time
//! stamps to 1 ns, which also keeps the files short. Truth is never rounded.
//!
//! # Files of a run folder ([`write_run`])
//! | file | content |
//! |---|---|
//! | `take.csv` | the take, Motive CSV export (options of [`PoolOptions::motive`]) |
//! | `power.csv` | the power log ([`caudal_lab::power`]) |
//! | `loadcell.csv` | the load-cell log ([`caudal_lab::loadcell`]), when there is one |
//! | `fin_tip_lateral.csv` | rig runs only: `t_s, fin_tip_lateral_m`, the fin tip's lateral offset in the head frame computed from the take ([`fin_tip_lateral`]: rigid-body pose and `fin_tip` marker, dropped frames left out; rounded to 1 µm when quantizing): what `caudal identify` reads today |
//! | `truth.json` | [`PoolTruth`]: the simulator's metrics, the gait, the coefficients, the generator's settings |
//! | `run.toml` | [`RunConditions`]: the conditions of the run, what `caudal compare` simulates |
//!
//! # `run.toml`
//! TOML, SI units, degrees only in keys ending `_deg`; unknown keys are errors. Paths are
//! relative to the folder of `run.toml`.
//!
//! ```toml
//! robot = "../../../../robots/tadpole-n3.toml"  # the robot file (required)
//! description = "straight swimming"           # optional, free text
//! duration_s = 10.0            # length of the recording from t = 0 (the gait's start), s
//! thrust_test = false          # true: head clamped on the thrust rig
//! mass_kg = 4.806              # robot mass (for the CoT), kg
//! body_length_m = 0.765        # body length (for BL/s and stride length), m
//! lever_ratio = 0.6            # thrust rig l_cell / l_thrust; required with files.loadcell
//!
//! [gait]                       # all required; the rest of the gait (CPG gains) is the robot file's
//! kind = "cpg"                 # cpg, wave, stroke, monostable, bistable
//! amplitude_deg = 30.0         # A
//! frequency_hz = 1.5           # f
//! phase_lag_deg = 30.0         # ξ
//! bias_deg = 0.0               # B
//!
//! [files]
//! take = "take.csv"            # motion capture (required)
//! power = "power.csv"          # optional
//! loadcell = "loadcell.csv"    # optional; its thrust run is the same gait with the head clamped
//! ```
//!
//! | key | allowed |
//! |---|---|
//! | `robot` | a non-empty path |
//! | `duration_s` | 0 < duration_s ≤ 3600 |
//! | `mass_kg`, `body_length_m` | > 0 |
//! | `lever_ratio` | > 0; required when `files.loadcell` is given |
//! | `gait.amplitude_deg` | 0 … 90 |
//! | `gait.frequency_hz` | 0 < f ≤ 50 |
//! | `gait.phase_lag_deg` | −360 … 360 |
//! | `gait.bias_deg` | −180 … 180 |

use crate::case::{run_robot, Case, StudyError};
use crate::identify::{self, normalize, Coefficient, Quantity, Series, SplitMix64};
use caudal_core::{Actuator, Trajectory, Transmission};
use caudal_lab::data::PowerLog;
use caudal_lab::motive::{write_motive, MotiveWriteOptions};
use caudal_lab::{ForceLog, MotionTake, MotorChannel, PointTrack, PoseTrack};
use caudal_robots::{BuildOptions, GaitKind, GaitSpec, Robot, RobotError, RobotFile};
use serde::Deserialize;
use std::f64::consts::{PI, TAU};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Errors of the pool-data generator and of reading `run.toml`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PoolError {
    /// The simulation failed or its case is invalid.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The robot is invalid.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// An option of the generator is out of range.
    #[error("{field} = {value} is out of range: {allowed}")]
    Option {
        /// The option (field of [`PoolOptions`] / [`PoolNoise`]).
        field: String,
        /// Its value.
        value: f64,
        /// The allowed range.
        allowed: String,
    },
    /// A file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// `run.toml` is malformed: TOML syntax, an unknown key, a wrong type or a value out of
    /// range.
    #[error("run conditions {}: {message}", path.display())]
    Conditions {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A measurement CSV could not be written.
    #[error(transparent)]
    Identify(#[from] identify::IdentifyError),
}

fn check(field: &str, v: f64, ok: bool, allowed: &str) -> Result<(), PoolError> {
    if ok && v.is_finite() {
        Ok(())
    } else {
        Err(PoolError::Option {
            field: field.to_string(),
            value: v,
            allowed: allowed.to_string(),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Options
// ---------------------------------------------------------------------------------------------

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
fn quantize(v: f64, step: f64, on: bool) -> f64 {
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

// ---------------------------------------------------------------------------------------------
// Results
// ---------------------------------------------------------------------------------------------

/// The ground truth of a run: the simulator's own values (its `Summary`), what an analysis of
/// the files should recover.
#[derive(Clone, Debug)]
pub struct PoolTruth {
    /// Robot name.
    pub robot: String,
    /// Whether the head was clamped (thrust rig).
    pub thrust_test: bool,
    /// Mean swimming speed over the simulator's window, m/s (0 on the rig).
    pub speed_m_s: f64,
    /// Mean yaw rate, degrees/s (positive: counter-clockwise seen from above).
    pub yaw_rate_deg_s: f64,
    /// Turning radius U/|ω|, m (`None` when straight or on the rig).
    pub turning_radius_m: Option<f64>,
    /// Mean electrical power of the run, W (the power log's quantity).
    pub mean_power_w: f64,
    /// Mean actuator (shaft) power Σ|Mᵢ θ̇ᵢ| (eq. 3.26), W.
    pub mechanical_power_w: f64,
    /// Mean rig thrust, N (of the rig run; `None` without a load cell).
    pub thrust_n: Option<f64>,
    /// Fin-tip lateral amplitude in the head frame (half peak-to-peak), m.
    pub fin_tip_amplitude_m: f64,
    /// CoT from electrical power, P/(m g U) (`None` on the rig).
    pub cot_electrical: Option<f64>,
    /// Stride length U/f, m.
    pub stride_length_m: f64,
    /// Beat frequency, Hz.
    pub frequency_hz: f64,
    /// Robot mass, kg.
    pub mass_kg: f64,
    /// Body length, m.
    pub body_length_m: f64,
    /// Whether the simulator's window met its steady rule.
    pub steady: bool,
    /// The simulator's averaging window (start, end), s.
    pub window_s: (f64, f64),
    /// The rig run's averaging window (start, end), s, when there is a thrust value.
    pub thrust_window_s: Option<(f64, f64)>,
    /// Gait simulated.
    pub gait: RunGait,
    /// Hydrodynamic coefficients of the robot simulated (dotted names; chain robots).
    pub coefficients: Vec<(String, f64)>,
    /// Fin-tip marker's constant axial offset from the head mass centre, m.
    pub fin_tip_axial_m: f64,
    /// Largest relative difference between the power log's noise-free total and the
    /// simulator's electrical power over the run (the rate-differencing error).
    pub power_split_error: f64,
    /// Generator settings (rates, noise, seed).
    pub options: PoolOptions,
}

/// One synthetic run: the recordings and the ground truth.
#[derive(Clone, Debug)]
pub struct PoolRun {
    /// Motion capture: rigid body `"head"`, markers `"head_marker"` and `"fin_tip"`.
    pub take: MotionTake,
    /// Load-cell log (the rig run's), when asked for.
    pub force: Option<ForceLog>,
    /// Power log, one channel per motor.
    pub power: PowerLog,
    /// The simulator's values.
    pub truth: PoolTruth,
    /// The conditions of the run (`robot` empty until [`write_run`] sets it).
    pub conditions: RunConditions,
    /// Warnings from building the model (e.g. a commanded joint rate above the servo's).
    pub warnings: Vec<String>,
}

// ---------------------------------------------------------------------------------------------
// run.toml
// ---------------------------------------------------------------------------------------------

/// The gait of a run (`[gait]` of `run.toml`); the rest of the gait is the robot file's.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunGait {
    /// Gait source.
    pub kind: GaitKind,
    /// Joint amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Beat frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase lag ξ, degrees.
    pub phase_lag_deg: f64,
    /// Tail bias B, degrees.
    pub bias_deg: f64,
}

impl RunGait {
    /// The gait of `spec` as a run gait.
    pub fn of(spec: &GaitSpec) -> Self {
        Self {
            kind: spec.kind,
            amplitude_deg: spec.amplitude_deg,
            frequency_hz: spec.frequency_hz,
            phase_lag_deg: spec.phase_lag_deg,
            bias_deg: spec.bias_deg,
        }
    }
    /// `base` (the robot file's gait) with this run's values.
    pub fn apply(&self, base: &GaitSpec) -> GaitSpec {
        GaitSpec {
            kind: self.kind,
            amplitude_deg: self.amplitude_deg,
            frequency_hz: self.frequency_hz,
            phase_lag_deg: self.phase_lag_deg,
            bias_deg: self.bias_deg,
            ..base.clone()
        }
    }
}

/// The files of a run (`[files]` of `run.toml`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunFiles {
    /// Motion-capture take.
    pub take: PathBuf,
    /// Power log.
    #[serde(default)]
    pub power: Option<PathBuf>,
    /// Load-cell log.
    #[serde(default)]
    pub loadcell: Option<PathBuf>,
}

/// The conditions of a pool run (`run.toml`, see the module docs): what to simulate to compare
/// with the recording.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunConditions {
    /// Robot file.
    pub robot: PathBuf,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// Length of the recording from the gait's start, s.
    pub duration_s: f64,
    /// Head clamped on the thrust rig.
    pub thrust_test: bool,
    /// Robot mass, kg.
    pub mass_kg: f64,
    /// Body length, m.
    pub body_length_m: f64,
    /// Lever ratio of the thrust rig (with a load-cell file).
    #[serde(default)]
    pub lever_ratio: Option<f64>,
    /// Gait.
    pub gait: RunGait,
    /// Files.
    pub files: RunFiles,
}

impl RunConditions {
    /// Parse `run.toml` text (`path` labels errors); paths stay as written.
    pub fn parse(text: &str, path: &Path) -> Result<Self, PoolError> {
        let err = |message: String| PoolError::Conditions {
            path: path.to_path_buf(),
            message,
        };
        let c: RunConditions =
            toml::from_str(text).map_err(|e| err(e.to_string().trim_end().replace('\n', " ")))?;
        c.validate().map_err(err)?;
        Ok(c)
    }

    /// Read `run.toml`; relative paths are resolved against its folder.
    pub fn load(path: &Path) -> Result<Self, PoolError> {
        let text = std::fs::read_to_string(path).map_err(|source| PoolError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut c = Self::parse(&text, path)?;
        let base = path.parent().unwrap_or(Path::new(""));
        let join = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                normalize(&base.join(p))
            }
        };
        c.robot = join(&c.robot);
        c.files.take = join(&c.files.take);
        c.files.power = c.files.power.as_deref().map(join);
        c.files.loadcell = c.files.loadcell.as_deref().map(join);
        Ok(c)
    }

    fn validate(&self) -> Result<(), String> {
        let range = |name: &str, v: f64, lo: f64, hi: f64, lo_open: bool| {
            let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                let op = if lo_open { "<" } else { "≤" };
                Err(format!(
                    "{name} = {v} is out of range: {lo} {op} {name} ≤ {hi}"
                ))
            }
        };
        if self.robot.as_os_str().is_empty() {
            return Err("robot must name the robot file".into());
        }
        if self.files.take.as_os_str().is_empty() {
            return Err("files.take must name the take".into());
        }
        range("duration_s", self.duration_s, 0.0, 3600.0, true)?;
        range("mass_kg", self.mass_kg, 0.0, 1e4, true)?;
        range("body_length_m", self.body_length_m, 0.0, 100.0, true)?;
        if let Some(r) = self.lever_ratio {
            range("lever_ratio", r, 0.0, 1e3, true)?;
        } else if self.files.loadcell.is_some() {
            return Err("lever_ratio is required with files.loadcell".into());
        }
        let g = &self.gait;
        range("gait.amplitude_deg", g.amplitude_deg, 0.0, 90.0, false)?;
        range("gait.frequency_hz", g.frequency_hz, 0.0, 50.0, true)?;
        range("gait.phase_lag_deg", g.phase_lag_deg, -360.0, 360.0, false)?;
        range("gait.bias_deg", g.bias_deg, -180.0, 180.0, false)?;
        Ok(())
    }

    /// The simulation case of these conditions on `robot` (its gait with this run's values;
    /// integrator settings from the robot file).
    pub fn case(&self, robot: &Robot) -> Case {
        Case {
            gait: self.gait.apply(robot.gait()),
            thrust_test: self.thrust_test,
            current_m_s: None,
            joint_model: None,
            duration_s: Some(self.duration_s),
            rtol: None,
            samples_per_cycle: None,
        }
    }

    /// The file's text (paths as held).
    pub fn to_toml(&self) -> String {
        let mut s = String::new();
        let path = |p: &Path| toml_string(&p.to_string_lossy().replace('\\', "/"));
        let _ = writeln!(
            s,
            "# Conditions of a pool run (keys: caudal_study::pool module docs)."
        );
        let _ = writeln!(s, "robot = {}", path(&self.robot));
        if let Some(d) = &self.description {
            let _ = writeln!(s, "description = {}", toml_string(d));
        }
        let _ = writeln!(s, "duration_s = {}", toml_f64(self.duration_s));
        let _ = writeln!(s, "thrust_test = {}", self.thrust_test);
        let _ = writeln!(s, "mass_kg = {}", toml_f64(self.mass_kg));
        let _ = writeln!(s, "body_length_m = {}", toml_f64(self.body_length_m));
        if let Some(r) = self.lever_ratio {
            let _ = writeln!(s, "lever_ratio = {}", toml_f64(r));
        }
        let g = &self.gait;
        let _ = writeln!(s, "\n[gait]");
        let _ = writeln!(s, "kind = \"{}\"", gait_kind_name(g.kind));
        let _ = writeln!(s, "amplitude_deg = {}", toml_f64(g.amplitude_deg));
        let _ = writeln!(s, "frequency_hz = {}", toml_f64(g.frequency_hz));
        let _ = writeln!(s, "phase_lag_deg = {}", toml_f64(g.phase_lag_deg));
        let _ = writeln!(s, "bias_deg = {}", toml_f64(g.bias_deg));
        let _ = writeln!(s, "\n[files]");
        let _ = writeln!(s, "take = {}", path(&self.files.take));
        if let Some(p) = &self.files.power {
            let _ = writeln!(s, "power = {}", path(p));
        }
        if let Some(p) = &self.files.loadcell {
            let _ = writeln!(s, "loadcell = {}", path(p));
        }
        s
    }
}

/// The snake-case name of a gait kind, as in robot files.
pub fn gait_kind_name(k: GaitKind) -> &'static str {
    match k {
        GaitKind::Cpg => "cpg",
        GaitKind::Wave => "wave",
        GaitKind::Stroke => "stroke",
        GaitKind::Monostable => "monostable",
        GaitKind::Bistable => "bistable",
        GaitKind::Direct => "direct",
    }
}

fn toml_f64(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

fn toml_string(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            c if (c as u32) < 0x20 => {
                let _ = write!(o, "\\u{:04X}", c as u32);
            }
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

// ---------------------------------------------------------------------------------------------
// Synthesis
// ---------------------------------------------------------------------------------------------

/// Noise streams, one per signal.
#[derive(Clone, Copy)]
enum Stream {
    Dropouts = 1,
    Head = 2,
    HeadMarker = 3,
    FinTip = 4,
    Power = 5,
    Force = 6,
}

fn rng(seed: u64, s: Stream) -> SplitMix64 {
    SplitMix64::new(seed ^ (s as u64).wrapping_mul(0x9E6C_63D0_676A_9A99))
}

/// Simulate `case` on `robot` and make the recordings of a pool run (see the module docs).
///
/// The case's `samples_per_cycle` is replaced by [`PoolOptions::samples_per_cycle`]; its
/// `duration_s` (or the robot file's) is the recording's length.
pub fn synthesize_run(
    robot: &Robot,
    case: &Case,
    opts: &PoolOptions,
) -> Result<PoolRun, PoolError> {
    opts.validate()?;
    let mut case = case.clone();
    case.samples_per_cycle = Some(opts.samples_per_cycle);
    let model = robot.build(&BuildOptions {
        gait: case.gait.clone(),
        thrust_test: case.thrust_test,
        current_m_s: case.current_m_s,
        joint_model: case.joint_model,
    })?;
    let actuators = model.actuators.clone();
    let out = run_robot(robot, &case)?;
    let rig = match opts.loadcell_rate_hz {
        Some(_) if !case.thrust_test => Some(run_robot(
            robot,
            &Case {
                thrust_test: true,
                ..case.clone()
            },
        )?),
        _ => None,
    };
    let tr = &out.trajectory;
    let axial = -(out.body_length - out.head_half_length);
    let take = make_take(tr, axial, opts);
    let (power, power_split_error) = make_power(tr, &actuators, opts);
    let thrust_run = if case.thrust_test {
        Some(&out)
    } else {
        rig.as_ref()
    };
    let force = match (opts.loadcell_rate_hz, thrust_run) {
        (Some(rate), Some(r)) => Some(make_force(&r.trajectory, rate, opts)),
        _ => None,
    };
    let s = &out.summary;
    let truth = PoolTruth {
        robot: robot.name().to_string(),
        thrust_test: case.thrust_test,
        speed_m_s: s.speed,
        yaw_rate_deg_s: s.yaw_rate.to_degrees(),
        turning_radius_m: s.turning_radius,
        mean_power_w: s.electrical_power,
        mechanical_power_w: s.mean_power,
        thrust_n: if force.is_some() {
            thrust_run.and_then(|r| r.summary.thrust)
        } else {
            None
        },
        fin_tip_amplitude_m: s.fin_tip_amplitude,
        cot_electrical: s.cot_electrical,
        stride_length_m: s.stride_length,
        frequency_hz: case.gait.frequency_hz,
        mass_kg: out.mass,
        body_length_m: out.body_length,
        steady: s.steady,
        window_s: s.window,
        thrust_window_s: if force.is_some() {
            thrust_run.map(|r| r.summary.window)
        } else {
            None
        },
        gait: RunGait::of(&case.gait),
        coefficients: coefficients_of(robot),
        fin_tip_axial_m: axial,
        power_split_error,
        options: opts.clone(),
    };
    let duration = tr.t.last().copied().unwrap_or(0.0);
    let conditions = RunConditions {
        robot: PathBuf::new(),
        description: None,
        duration_s: round_clean(
            case.duration_s
                .unwrap_or(robot.simulation().duration_s)
                .min(duration.max(0.0) + 1e-9),
        ),
        thrust_test: case.thrust_test,
        mass_kg: round_clean(out.mass),
        body_length_m: round_clean(out.body_length),
        lever_ratio: force.as_ref().map(|f| f.lever_ratio),
        gait: RunGait::of(&case.gait),
        files: RunFiles {
            take: "take.csv".into(),
            power: Some("power.csv".into()),
            loadcell: force.as_ref().map(|_| "loadcell.csv".into()),
        },
    };
    let mut warnings = out.warnings.clone();
    for w in rig.iter().flat_map(|r| &r.warnings) {
        if !warnings.contains(w) {
            warnings.push(w.clone());
        }
    }
    Ok(PoolRun {
        take,
        force,
        power,
        truth,
        conditions,
        warnings,
    })
}

/// Round to 1e-9 so that durations like 9.999999999999998 print as 10.0.
fn round_clean(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

fn coefficients_of(robot: &Robot) -> Vec<(String, f64)> {
    match robot.get::<RobotFile>() {
        Some(f) => Coefficient::ALL
            .iter()
            .map(|c| (c.name().to_string(), c.get(f)))
            .collect(),
        None => Vec::new(),
    }
}

/// Uniform sample times `start + k / rate` up to `end` (rounded to 1 ns).
fn sample_times(start: f64, rate: f64, end: f64) -> Vec<f64> {
    let n = ((end - start) * rate + 1e-6).floor();
    if n < 0.0 {
        return Vec::new();
    }
    (0..=n as usize)
        .map(|k| round_clean(start + k as f64 / rate))
        .filter(|&t| t <= end + 1e-9)
        .collect()
}

/// Interval of the increasing series `t` holding `tq`: index `k` with `t[k] ≤ tq ≤ t[k+1]`
/// and the fraction `w` (clamped to the ends).
fn locate(t: &[f64], tq: f64) -> (usize, f64) {
    let n = t.len();
    if n < 2 {
        return (0, 0.0);
    }
    let k = t.partition_point(|&x| x <= tq).clamp(1, n - 1) - 1;
    let h = t[k + 1] - t[k];
    let w = if h > 0.0 {
        ((tq - t[k]) / h).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (k, w)
}

/// Linear interpolation.
fn linear(t: &[f64], y: &[f64], tq: f64) -> f64 {
    if y.len() < 2 {
        return y.first().copied().unwrap_or(f64::NAN);
    }
    let (k, w) = locate(t, tq);
    y[k] + w * (y[k + 1] - y[k])
}

/// Finite-difference slope of `y` at sample `k` (central inside, one-sided at the ends).
fn slope(t: &[f64], y: &[f64], k: usize) -> f64 {
    let n = y.len();
    let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
    if b > a {
        (y[b] - y[a]) / (t[b] - t[a])
    } else {
        0.0
    }
}

/// Cubic Hermite interpolation with slopes `dy` (or finite-difference slopes).
fn hermite(t: &[f64], y: &[f64], dy: Option<&[f64]>, tq: f64) -> f64 {
    if y.len() < 2 {
        return y.first().copied().unwrap_or(f64::NAN);
    }
    let (k, w) = locate(t, tq);
    let h = t[k + 1] - t[k];
    let (m0, m1) = match dy {
        Some(d) => (d[k], d[k + 1]),
        None => (slope(t, y, k), slope(t, y, k + 1)),
    };
    let (w2, w3) = (w * w, w * w * w);
    let h00 = 2.0 * w3 - 3.0 * w2 + 1.0;
    let h10 = w3 - 2.0 * w2 + w;
    let h01 = -2.0 * w3 + 3.0 * w2;
    let h11 = w3 - w2;
    h00 * y[k] + h10 * h * m0 + h01 * y[k + 1] + h11 * h * m1
}

/// Angle wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

fn make_take(tr: &Trajectory, axial: f64, opts: &PoolOptions) -> MotionTake {
    let end = tr.t.last().copied().unwrap_or(0.0);
    let times = sample_times(0.0, opts.tracking_rate_hz, end);
    let n = times.len();
    // World velocities of the head mass centre for the Hermite interpolation.
    let vx: Vec<f64> = (0..tr.t.len())
        .map(|k| tr.yaw[k].cos() * tr.u[k] - tr.yaw[k].sin() * tr.v[k])
        .collect();
    let vy: Vec<f64> = (0..tr.t.len())
        .map(|k| tr.yaw[k].sin() * tr.u[k] + tr.yaw[k].cos() * tr.v[k])
        .collect();
    let [ox, oy, oyaw] = opts.origin;
    let (so, co) = oyaw.to_radians().sin_cos();
    let noise = &opts.noise;
    let mut r_head = rng(noise.seed, Stream::Head);
    let mut r_mark = rng(noise.seed, Stream::HeadMarker);
    let mut r_tip = rng(noise.seed, Stream::FinTip);
    let mut r_drop = rng(noise.seed, Stream::Dropouts);
    let sd = noise.position_sd_m;
    let sd_yaw = noise.yaw_sd_deg.to_radians();
    let mut head = PoseTrack {
        name: "head".into(),
        t: times.clone(),
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        yaw: Vec::with_capacity(n),
    };
    let mut mark = PointTrack {
        name: "head_marker".into(),
        t: times.clone(),
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
    };
    let mut tip = PointTrack {
        name: "fin_tip".into(),
        t: times.clone(),
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
    };
    let [mx, my] = opts.head_marker_offset_m;
    for &tq in &times {
        // Simulation frame.
        let sx = hermite(&tr.t, &tr.x, Some(&vx), tq);
        let sy = hermite(&tr.t, &tr.y, Some(&vy), tq);
        let syaw = hermite(&tr.t, &tr.yaw, Some(&tr.yaw_rate), tq);
        let lat = hermite(&tr.t, &tr.tip_lateral, None, tq);
        // Pool frame.
        let px = ox + co * sx - so * sy;
        let py = oy + so * sx + co * sy;
        let yaw = syaw + oyaw.to_radians();
        let (s, c) = yaw.sin_cos();
        let marker = [px + c * mx - s * my, py + s * mx + c * my];
        let fin = [px + c * axial - s * lat, py + s * axial + c * lat];
        let q = |v: f64| quantize(v, RESOLUTION.position_m, opts.quantize);
        head.x.push(q(px + sd * r_head.normal()));
        head.y.push(q(py + sd * r_head.normal()));
        head.yaw.push(wrap(quantize(
            wrap(yaw + sd_yaw * r_head.normal()),
            RESOLUTION.yaw_rad,
            opts.quantize,
        )));
        mark.x.push(q(marker[0] + sd * r_mark.normal()));
        mark.y.push(q(marker[1] + sd * r_mark.normal()));
        tip.x.push(q(fin[0] + sd * r_tip.normal()));
        tip.y.push(q(fin[1] + sd * r_tip.normal()));
    }
    // Dropouts: single frames per track, then the gaps in every track.
    let p = noise.dropout_fraction;
    for k in 0..n {
        let in_gap = noise
            .gaps
            .iter()
            .any(|&(s, l)| times[k] >= s && times[k] < s + l);
        let drop = [r_drop.uniform(), r_drop.uniform(), r_drop.uniform()].map(|u| in_gap || u < p);
        if drop[0] {
            head.x[k] = f64::NAN;
            head.y[k] = f64::NAN;
            head.yaw[k] = f64::NAN;
        }
        for (track, d) in [(&mut mark, drop[1]), (&mut tip, drop[2])] {
            if d {
                track.x[k] = f64::NAN;
                track.y[k] = f64::NAN;
            }
        }
    }
    MotionTake {
        frame_rate_hz: opts.tracking_rate_hz,
        bodies: vec![head],
        markers: vec![mark, tip],
    }
}

/// Electrical power of each motor at the simulation's samples: `(name, supply V, power W)`;
/// `None` when a transmission's motors cannot be told from the trajectory (tethers).
fn motor_powers(tr: &Trajectory, actuators: &[Actuator]) -> Option<Vec<(f64, Vec<f64>)>> {
    let n = tr.t.len();
    let mut out = Vec::new();
    for a in actuators {
        let theta = tr.joint_angle.get(a.body)?;
        let tau = tr.joint_torque.get(a.body)?;
        let rate: Vec<f64> = (0..n).map(|k| slope(&tr.t, theta, k)).collect();
        match a.transmission {
            Transmission::Direct => out.push((
                a.servo.supply_voltage,
                (0..n)
                    .map(|k| a.servo.electrical_power(tau[k], rate[k]))
                    .collect(),
            )),
            Transmission::Slider { .. } => {
                let mut p = [Vec::with_capacity(n), Vec::with_capacity(n)];
                for k in 0..n {
                    for (m, (t, w)) in a
                        .transmission
                        .motors(theta[k], rate[k], tau[k])
                        .into_iter()
                        .enumerate()
                    {
                        p[m].push(a.servo.electrical_power(t, w));
                    }
                }
                let [p0, p1] = p;
                out.push((a.servo.supply_voltage, p0));
                out.push((a.servo.supply_voltage, p1));
            }
            Transmission::Tether { .. } => return None,
        }
    }
    Some(out)
}

fn make_power(tr: &Trajectory, actuators: &[Actuator], opts: &PoolOptions) -> (PowerLog, f64) {
    let end = tr.t.last().copied().unwrap_or(0.0);
    let times = sample_times(opts.power_start_offset_s, opts.power_rate_hz, end);
    let supply = actuators
        .first()
        .map(|a| a.servo.supply_voltage)
        .unwrap_or(12.0);
    let per_motor = motor_powers(tr, actuators).filter(|c| !c.is_empty());
    let single_total = per_motor.is_none();
    let (channels, split_error) = match per_motor {
        Some(ch) => {
            let mut worst = 0.0f64;
            let scale = tr
                .electrical_power
                .iter()
                .fold(0.0f64, |m, p| m.max(p.abs()))
                .max(1e-12);
            for k in 0..tr.t.len() {
                let sum: f64 = ch.iter().map(|(_, p)| p[k]).sum();
                worst = worst.max((sum - tr.electrical_power[k]).abs() / scale);
            }
            (ch, worst)
        }
        None => (vec![(supply, tr.electrical_power.clone())], 0.0),
    };
    let noise = &opts.noise;
    let mut r = rng(noise.seed, Stream::Power);
    let mut motors: Vec<MotorChannel> = channels
        .iter()
        .enumerate()
        .map(|(i, _)| MotorChannel {
            name: if single_total {
                "total".into()
            } else {
                format!("{}", i + 1)
            },
            voltage_v: Vec::with_capacity(times.len()),
            current_a: Vec::with_capacity(times.len()),
        })
        .collect();
    for &tq in &times {
        for (m, (u, p)) in motors.iter_mut().zip(&channels) {
            let pw = linear(&tr.t, p, tq);
            m.voltage_v.push(quantize(
                u + noise.voltage_sd_v * r.normal(),
                RESOLUTION.voltage_v,
                opts.quantize,
            ));
            m.current_a.push(quantize(
                pw / u + noise.current_sd_a * r.normal(),
                RESOLUTION.current_a,
                opts.quantize,
            ));
        }
    }
    (PowerLog { t: times, motors }, split_error)
}

fn make_force(tr: &Trajectory, rate: f64, opts: &PoolOptions) -> ForceLog {
    let end = tr.t.last().copied().unwrap_or(0.0);
    let t = sample_times(0.0, rate, end);
    let mut r = rng(opts.noise.seed, Stream::Force);
    let force_n = t
        .iter()
        .map(|&tq| {
            quantize(
                linear(&tr.t, &tr.thrust, tq) / opts.lever_ratio
                    + opts.noise.force_sd_n * r.normal(),
                RESOLUTION.force_n,
                opts.quantize,
            )
        })
        .collect();
    ForceLog {
        t,
        force_n,
        lever_ratio: opts.lever_ratio,
    }
}

/// The fin tip's lateral offset in the head frame from a take: rigid body `"head"` (or the
/// first body) and marker `"fin_tip"`, frames where either is missing left out. This is what
/// the fin-tip identification (eq. 3.22) compares with the simulated `tip_lateral`.
pub fn fin_tip_lateral(take: &MotionTake) -> Option<Series> {
    let head = take
        .bodies
        .iter()
        .find(|b| b.name == "head")
        .or(take.bodies.first())?;
    let tip = take.markers.iter().find(|m| m.name == "fin_tip")?;
    let mut s = Series::default();
    for k in 0..head.t.len().min(tip.t.len()) {
        let (dx, dy) = (tip.x[k] - head.x[k], tip.y[k] - head.y[k]);
        let (sn, cs) = head.yaw[k].sin_cos();
        let lat = -sn * dx + cs * dy;
        if lat.is_finite() {
            s.t.push(head.t[k]);
            s.y.push(lat);
        }
    }
    Some(s)
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

/// Write a run folder (see the module docs): `take.csv`, `power.csv`, `loadcell.csv` (with a
/// load cell), `fin_tip_lateral.csv` (rig runs), `truth.json` and `run.toml`, whose `robot`
/// is `robot_file` expressed relative to `dir`. Creates `dir`.
pub fn write_run(run: &PoolRun, robot_file: &Path, dir: &Path) -> Result<(), PoolError> {
    std::fs::create_dir_all(dir).map_err(|source| PoolError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let put = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| PoolError::Write { path, source })
    };
    put(
        "take.csv",
        &write_motive(&run.take, &run.truth.options.motive),
    )?;
    put("power.csv", &caudal_lab::power::write_power(&run.power))?;
    if let Some(f) = &run.force {
        put("loadcell.csv", &caudal_lab::loadcell::write_loadcell(f))?;
    }
    if run.conditions.thrust_test {
        if let Some(mut s) = fin_tip_lateral(&run.take) {
            if run.truth.options.quantize {
                // 1 µm: finer than the tracker, and short numbers in the file.
                s.y.iter_mut().for_each(|v| *v = quantize(*v, 1e-6, true));
            }
            identify::write_measurement(
                &dir.join("fin_tip_lateral.csv"),
                Quantity::FinTipDisplacement,
                &s,
            )?;
        }
    }
    put("truth.json", &run.truth.to_json())?;
    let mut c = run.conditions.clone();
    c.robot = relative_to(dir, robot_file);
    put("run.toml", &c.to_toml())?;
    Ok(())
}

/// `target` relative to the folder `dir` (both made absolute first; the absolute target when
/// they share no root).
fn relative_to(dir: &Path, target: &Path) -> PathBuf {
    let abs = |p: &Path| {
        std::fs::canonicalize(p).unwrap_or_else(|_| {
            if p.is_absolute() {
                normalize(p)
            } else {
                normalize(&std::env::current_dir().unwrap_or_default().join(p))
            }
        })
    };
    let (d, t) = (abs(dir), abs(target));
    let dc: Vec<_> = d.components().collect();
    let tc: Vec<_> = t.components().collect();
    let common = dc.iter().zip(&tc).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return t;
    }
    let mut out = PathBuf::new();
    for _ in common..dc.len() {
        out.push("..");
    }
    for c in &tc[common..] {
        out.push(c.as_os_str());
    }
    out
}

// ---------------------------------------------------------------------------------------------
// truth.json
// ---------------------------------------------------------------------------------------------

fn json_f64(v: f64) -> String {
    if v.is_finite() {
        let s = format!("{v}");
        if s.contains(['.', 'e', 'E']) {
            s
        } else {
            format!("{s}.0")
        }
    } else {
        "null".into()
    }
}

fn json_opt(v: Option<f64>) -> String {
    v.map_or("null".into(), json_f64)
}

fn json_str(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(o, "\\u{:04x}", c as u32);
            }
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

impl PoolTruth {
    /// The truth as a JSON object (keys in a fixed order, one per line).
    pub fn to_json(&self) -> String {
        let o = &self.options;
        let nz = &o.noise;
        let g = &self.gait;
        let pair = |p: Option<(f64, f64)>| {
            p.map_or("null".into(), |(a, b)| {
                format!(
                    "[{}, {}]",
                    json_f64(round_clean(a)),
                    json_f64(round_clean(b))
                )
            })
        };
        let mut lines: Vec<String> = vec![
            format!("\"synthetic\": true"),
            format!("\"robot\": {}", json_str(&self.robot)),
            format!("\"thrust_test\": {}", self.thrust_test),
            format!("\"speed_m_s\": {}", json_f64(self.speed_m_s)),
            format!("\"yaw_rate_deg_s\": {}", json_f64(self.yaw_rate_deg_s)),
            format!("\"turning_radius_m\": {}", json_opt(self.turning_radius_m)),
            format!("\"mean_power_w\": {}", json_f64(self.mean_power_w)),
            format!(
                "\"mechanical_power_w\": {}",
                json_f64(self.mechanical_power_w)
            ),
            format!("\"thrust_n\": {}", json_opt(self.thrust_n)),
            format!(
                "\"fin_tip_amplitude_m\": {}",
                json_f64(self.fin_tip_amplitude_m)
            ),
            format!("\"cot_electrical\": {}", json_opt(self.cot_electrical)),
            format!("\"stride_length_m\": {}", json_f64(self.stride_length_m)),
            format!("\"frequency_hz\": {}", json_f64(self.frequency_hz)),
            format!("\"mass_kg\": {}", json_f64(self.mass_kg)),
            format!("\"body_length_m\": {}", json_f64(self.body_length_m)),
            format!("\"steady\": {}", self.steady),
            format!("\"window_s\": {}", pair(Some(self.window_s))),
            format!("\"thrust_window_s\": {}", pair(self.thrust_window_s)),
            format!(
                "\"gait\": {{\"kind\": \"{}\", \"amplitude_deg\": {}, \"frequency_hz\": {}, \"phase_lag_deg\": {}, \"bias_deg\": {}}}",
                gait_kind_name(g.kind),
                json_f64(g.amplitude_deg),
                json_f64(g.frequency_hz),
                json_f64(g.phase_lag_deg),
                json_f64(g.bias_deg)
            ),
            format!(
                "\"coefficients\": {{{}}}",
                self.coefficients
                    .iter()
                    .map(|(k, v)| format!("{}: {}", json_str(k), json_f64(*v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            format!("\"fin_tip_axial_m\": {}", json_f64(self.fin_tip_axial_m)),
            format!(
                "\"head_marker_offset_m\": [{}, {}]",
                json_f64(o.head_marker_offset_m[0]),
                json_f64(o.head_marker_offset_m[1])
            ),
            format!(
                "\"origin\": {{\"x_m\": {}, \"y_m\": {}, \"yaw_deg\": {}}}",
                json_f64(o.origin[0]),
                json_f64(o.origin[1]),
                json_f64(o.origin[2])
            ),
            format!("\"power_split_error\": {}", json_f64(self.power_split_error)),
            format!("\"tracking_rate_hz\": {}", json_f64(o.tracking_rate_hz)),
            format!("\"power_rate_hz\": {}", json_f64(o.power_rate_hz)),
            format!(
                "\"power_start_offset_s\": {}",
                json_f64(o.power_start_offset_s)
            ),
            format!("\"loadcell_rate_hz\": {}", json_opt(o.loadcell_rate_hz)),
            format!("\"lever_ratio\": {}", json_f64(o.lever_ratio)),
            format!("\"samples_per_cycle\": {}", o.samples_per_cycle),
            format!("\"quantized\": {}", o.quantize),
        ];
        lines.push(format!(
            "\"noise\": {{\"position_sd_m\": {}, \"yaw_sd_deg\": {}, \"dropout_fraction\": {}, \"gaps\": [{}], \"force_sd_n\": {}, \"current_sd_a\": {}, \"voltage_sd_v\": {}, \"seed\": {}}}",
            json_f64(nz.position_sd_m),
            json_f64(nz.yaw_sd_deg),
            json_f64(nz.dropout_fraction),
            nz.gaps
                .iter()
                .map(|&(s, l)| format!("[{}, {}]", json_f64(s), json_f64(l)))
                .collect::<Vec<_>>()
                .join(", "),
            json_f64(nz.force_sd_n),
            json_f64(nz.current_sd_a),
            json_f64(nz.voltage_sd_v),
            nz.seed
        ));
        format!("{{\n  {}\n}}\n", lines.join(",\n  "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_half_open() {
        assert_eq!(wrap(PI), PI);
        assert!((wrap(-PI) - PI).abs() < 1e-15);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap(0.1) - 0.1).abs() < 1e-15);
    }

    #[test]
    fn hermite_is_exact_for_cubics() {
        let t: Vec<f64> = (0..6).map(|k| k as f64 * 0.5).collect();
        let f = |x: f64| 1.0 + x - 2.0 * x * x + 0.5 * x * x * x;
        let df = |x: f64| 1.0 - 4.0 * x + 1.5 * x * x;
        let y: Vec<f64> = t.iter().map(|&x| f(x)).collect();
        let d: Vec<f64> = t.iter().map(|&x| df(x)).collect();
        for q in [0.1, 0.77, 1.3, 2.49] {
            assert!((hermite(&t, &y, Some(&d), q) - f(q)).abs() < 1e-12);
        }
    }

    #[test]
    fn relative_paths() {
        let r = relative_to(Path::new("/a/b/c"), Path::new("/a/x/y.toml"));
        assert_eq!(r, PathBuf::from("../../x/y.toml"));
    }

    #[test]
    fn sample_times_stop_at_the_end() {
        let t = sample_times(0.0137, 50.0, 1.0);
        assert_eq!(t.len(), 50);
        assert_eq!(t[0], 0.0137);
        assert!(*t.last().unwrap() <= 1.0);
    }

    #[test]
    fn conditions_round_trip_and_reject_unknown_keys() {
        let c = RunConditions {
            robot: "../robots/tadpole-n3.toml".into(),
            description: Some("a \"test\"".into()),
            duration_s: 10.0,
            thrust_test: false,
            mass_kg: 4.8,
            body_length_m: 0.765,
            lever_ratio: Some(0.6),
            gait: RunGait {
                kind: GaitKind::Cpg,
                amplitude_deg: 30.0,
                frequency_hz: 1.5,
                phase_lag_deg: 30.0,
                bias_deg: -12.5,
            },
            files: RunFiles {
                take: "take.csv".into(),
                power: Some("power.csv".into()),
                loadcell: Some("loadcell.csv".into()),
            },
        };
        let text = c.to_toml();
        let back = RunConditions::parse(&text, Path::new("run.toml")).expect("parse");
        assert_eq!(back, c);
        let bad = format!("{text}\n[extra]\nkey = 1\n");
        assert!(RunConditions::parse(&bad, Path::new("run.toml")).is_err());
        let bad = text.replace("bias_deg = -12.5", "bias_deg = -12.5\nbais = 1.0");
        let e = RunConditions::parse(&bad, Path::new("run.toml")).unwrap_err();
        assert!(e.to_string().contains("bais"), "{e}");
        let bad = text.replace("lever_ratio = 0.6\n", "");
        let e = RunConditions::parse(&bad, Path::new("run.toml")).unwrap_err();
        assert!(e.to_string().contains("lever_ratio"), "{e}");
        let bad = text.replace("frequency_hz = 1.5", "frequency_hz = 0.0");
        let e = RunConditions::parse(&bad, Path::new("run.toml")).unwrap_err();
        assert!(e.to_string().contains("gait.frequency_hz"), "{e}");
    }
}
