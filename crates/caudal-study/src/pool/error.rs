//! Errors of the pool-data generator and of reading `run.toml`.

use crate::error::StudyError;
use crate::identify;
use caudal_robots::RobotError;
use std::path::PathBuf;

/// Errors of the pool-data generator and of reading `run.toml`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PoolError {
    /// The simulation failed, its case is invalid, or a value of `run.toml` is out of range
    /// (a [`StudyError::Field`] naming the file, key and line).
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The robot is invalid.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// An option of the generator is out of range.
    #[error("{field} = {value} is out of range: {allowed}")]
    Option {
        /// The option (field of [`super::PoolOptions`] / [`super::PoolNoise`]).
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
    /// `run.toml` is malformed: TOML syntax, an unknown key or a wrong type.
    #[error("run conditions {}: {message}", path.display())]
    Conditions {
        /// The file.
        path: PathBuf,
        /// Line of the error, from 1, when the parser gives it.
        line: Option<usize>,
        /// The parser's message (names the key, line and column).
        message: String,
    },
    /// A measurement CSV could not be written.
    #[error(transparent)]
    Identify(#[from] identify::IdentifyError),
}

/// `Ok` when `ok` and `v` is finite, else the option's range error.
pub(super) fn check(field: &str, v: f64, ok: bool, allowed: &str) -> Result<(), PoolError> {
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
