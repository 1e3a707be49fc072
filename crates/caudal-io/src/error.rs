//! The error type of this crate: every variant names the file it concerns.

use std::path::PathBuf;

/// Everything that can go wrong while reading or writing a file with this crate.
///
/// Every variant carries the path of the file concerned, so that the message alone tells the
/// user which file to look at.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The file could not be opened or read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file that could not be read.
        path: PathBuf,
        /// The underlying operating-system error.
        source: std::io::Error,
    },

    /// The file (or the temporary file beside it that becomes it) could not be written, synced
    /// or renamed.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file that could not be written.
        path: PathBuf,
        /// The underlying operating-system error.
        source: std::io::Error,
    },

    /// The Parquet library reported an error while encoding or decoding the file.
    #[error("{}: parquet error: {source}", path.display())]
    Parquet {
        /// The Parquet file concerned.
        path: PathBuf,
        /// The error reported by the `parquet` crate.
        source: parquet::errors::ParquetError,
    },

    /// A value in a CSV file is not a number.
    #[error(
        "{}: line {line}, column {column} ({name:?}): {text:?} is not a number",
        path.display()
    )]
    BadNumber {
        /// The CSV file concerned.
        path: PathBuf,
        /// The line number, counting from 1 (the header is line 1).
        line: usize,
        /// The column number, counting from 1.
        column: usize,
        /// The column's name from the header.
        name: String,
        /// The text that could not be parsed.
        text: String,
    },

    /// The file's structure is not what this crate reads: a CSV row with the wrong number of
    /// fields, a Parquet column that is not a flat DOUBLE column, and so on.
    #[error("{}: {reason}", path.display())]
    Format {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, including the line or column where that helps.
        reason: String,
    },

    /// A table's columns are not all equally long; nothing was written.
    #[error(
        "{}: column {column:?} has {len} rows but column {first:?} has {expected}; nothing was written",
        path.display()
    )]
    ColumnLength {
        /// The file that was to be written.
        path: PathBuf,
        /// The first column (in table order) whose length differs from the first column's.
        column: String,
        /// That column's length.
        len: usize,
        /// The table's first column.
        first: String,
        /// The first column's length.
        expected: usize,
    },

    /// A table cannot be written as it is (an empty or duplicated column name, a name the file
    /// format cannot hold, ...); nothing was written.
    #[error("{}: invalid table: {reason}; nothing was written", path.display())]
    InvalidTable {
        /// The file that was to be written.
        path: PathBuf,
        /// What is wrong with the table.
        reason: String,
    },

    /// A plot's input data are inconsistent (series of the wrong length, a ragged heat map, ...);
    /// nothing was written.
    #[error("{}: invalid plot input: {reason}; nothing was written", path.display())]
    InvalidPlot {
        /// The SVG file that was to be written.
        path: PathBuf,
        /// What is wrong with the input.
        reason: String,
    },

    /// A JSON value could not be serialized.
    #[error("{}: cannot serialize JSON: {source}", path.display())]
    Json {
        /// The file that was to be written.
        path: PathBuf,
        /// The error reported by `serde_json`.
        source: serde_json::Error,
    },
}

impl IoError {
    /// The path of the file this error concerns.
    #[must_use]
    pub fn path(&self) -> &std::path::Path {
        match self {
            Self::Read { path, .. }
            | Self::Write { path, .. }
            | Self::Parquet { path, .. }
            | Self::BadNumber { path, .. }
            | Self::Format { path, .. }
            | Self::ColumnLength { path, .. }
            | Self::InvalidTable { path, .. }
            | Self::InvalidPlot { path, .. }
            | Self::Json { path, .. } => path,
        }
    }
}
