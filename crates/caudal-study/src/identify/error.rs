//! Errors of an identification: the file, its measurements, the simulations and the optimiser.

use crate::error::{OptimizerSource, StudyError};
use caudal_io::IoError;
use caudal_robots::RobotError;
use std::path::PathBuf;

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
        source: Box<StudyError>,
    },
    /// The optimiser failed.
    #[error("optimiser ({stage}): {source}")]
    Optimizer {
        /// What it was doing, e.g. `Nelder–Mead`.
        stage: String,
        /// Its error.
        source: OptimizerSource,
    },
    /// The search had no point to take the best of.
    #[error("no optimum: {reason}")]
    NoOptimum {
        /// Why.
        reason: String,
    },
}

impl IdentifyError {
    /// A value outside what is allowed.
    pub(crate) fn field(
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
