//! Errors of robot files: reading, parsing (unknown keys, wrong types) and validation, each
//! naming the field and what it allows.

use std::path::PathBuf;

/// An error in a robot file or in the options applied to it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// The file could not be read.
    #[error("cannot read robot file {path}: {source}")]
    Read {
        /// Path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a wrong type.
    #[error("robot file {path}: {message}")]
    Parse {
        /// Path.
        path: PathBuf,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// A value outside its allowed range.
    #[error("{field} = {value} is out of range: {allowed}")]
    Field {
        /// Dotted field name, e.g. `links[2].mass_kg`.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The engine rejected the assembled model.
    #[error("model: {0}")]
    Model(#[from] caudal_core::ModelError),
}

impl RobotError {
    /// A range error for a numeric field.
    pub fn field(field: impl Into<String>, value: f64, allowed: impl Into<String>) -> Self {
        RobotError::Field {
            field: field.into(),
            value: format!("{value}"),
            allowed: allowed.into(),
        }
    }
}

/// Check `lo <= v <= hi` (and finite), naming the field otherwise.
pub fn check_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, RobotError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(RobotError::field(
            field,
            v,
            format!("{lo} ≤ {field} ≤ {hi}"),
        ))
    }
}

/// Check `v > 0` and finite (upper bound `hi`).
pub fn check_positive(field: &str, v: f64, hi: f64) -> Result<f64, RobotError> {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(v)
    } else {
        Err(RobotError::field(field, v, format!("0 < {field} ≤ {hi}")))
    }
}
