//! Pool experiments for caudal: from the files a test rig writes to swimming metrics.
//!
//! The thesis checks every model against a pool (Secs. 3.3, 3.4, 4.3, 5.3): motion capture
//! tracks the head and the fin tip, a lever rig with a load cell measures thrust, and current
//! sensors give the electrical power. This crate reads those files and reduces them to the
//! metrics the simulator also computes, each with an uncertainty. It knows nothing of the
//! simulator: it sits beside the physics layer and below the studies.
//!
//! - [`data`]: the in-memory recordings ([`MotionTake`], [`ForceLog`], [`PowerLog`]) in SI
//!   units and the planar pool frame.
//! - Importers, each stating the format it reads: [`motive`] (OptiTrack Motive CSV exports),
//!   [`track`] (plain CSV of time, x, y, yaw), [`loadcell`] (time, force and the rig's lever
//!   ratio), [`power`] (time, voltage and current per motor); [`detect`] recognises a file's
//!   format from its content and reads it.
//! - [`analysis`]: filtered velocity, steady window, cycles, yaw rate, turning radius, fin-tip
//!   amplitude, thrust, power, both CoT forms and stride length, with uncertainties.
//!
//! The importers need the cargo feature `files` (on by default); without it the crate is the
//! estimator alone, which is how caudal-core uses it.
//!
//! A malformed file is refused with a [`LabError`] naming the file, line and column at fault.

pub mod analysis;
pub mod data;
#[cfg(feature = "files")]
pub mod detect;
pub mod error;
#[cfg(feature = "files")]
pub mod loadcell;
#[cfg(feature = "files")]
pub mod motive;
#[cfg(feature = "files")]
pub mod power;
#[cfg(feature = "files")]
pub mod track;

pub use data::{
    Estimate, ForceLog, MotionTake, MotorChannel, PointTrack, PoseTrack, PowerLog, Recording,
};
pub use error::LabError;
