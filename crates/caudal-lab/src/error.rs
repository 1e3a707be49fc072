//! The error type of the importers and the analysis.

use std::path::PathBuf;

/// Everything that can go wrong reading or analysing experiment data.
///
/// Parse errors carry the line and column (both counting from 1) of the field at fault, so a
/// user can open the file there; `path` is empty when the text did not come from a file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LabError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The content is not the format the importer reads.
    #[error("{}: line {line}, column {column}: {message}", path.display())]
    Format {
        /// The file (empty for text not read from a file).
        path: PathBuf,
        /// Line, counting from 1.
        line: usize,
        /// Column (field), counting from 1; 0 when the whole line is at fault.
        column: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// No importer recognises the file.
    #[error("{}: not a format caudal reads ({message})", path.display())]
    Unrecognised {
        /// The file.
        path: PathBuf,
        /// What the first lines looked like and which formats were tried.
        message: String,
    },
    /// The data read fine but cannot give the metric asked for (too short, too few cycles…).
    #[error("{quantity}: {message}")]
    Insufficient {
        /// The metric, named as in the JSON output (`speed_m_s`, …).
        quantity: String,
        /// Why.
        message: String,
    },
    /// A setting passed to the analysis is out of range.
    #[error("{field} = {value} is out of range: {allowed}")]
    Invalid {
        /// The setting.
        field: String,
        /// Its value.
        value: f64,
        /// The allowed range.
        allowed: String,
    },
}

impl LabError {
    /// A [`LabError::Format`] for text not tied to a file yet; importers reading a file set the
    /// path with [`LabError::in_file`].
    pub fn format(line: usize, column: usize, message: impl Into<String>) -> Self {
        LabError::Format {
            path: PathBuf::new(),
            line,
            column,
            message: message.into(),
        }
    }

    /// The same error, naming `path` as the file at fault.
    pub fn in_file(self, path: &std::path::Path) -> Self {
        match self {
            LabError::Format {
                line,
                column,
                message,
                ..
            } => LabError::Format {
                path: path.to_path_buf(),
                line,
                column,
                message,
            },
            LabError::Unrecognised { message, .. } => LabError::Unrecognised {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        }
    }
}
