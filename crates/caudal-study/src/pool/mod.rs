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
//! Gaussian ([`caudal_core::rng`]: ChaCha8 and Box–Muller, as [`crate::identify::synthesize`]),
//! one stream of the seed per signal, so a seed gives the same files on any machine. Position noise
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

mod conditions;
mod error;
mod options;
mod recordings;
mod signal;
mod synth;
mod truth;
mod write;

pub use conditions::{gait_kind_name, RunConditions, RunFiles, RunGait};
pub use error::PoolError;
pub use options::{PoolNoise, PoolOptions, Resolution, RESOLUTION};
pub use recordings::fin_tip_lateral;
pub use synth::synthesize_run;
pub use truth::{PoolRun, PoolTruth};
pub use write::write_run;
