//! Atomic file writes: write `<path>.tmp`, flush it to disk, then rename it over `<path>`.
//!
//! A reader therefore sees either the old file or the complete new one, never a half-written
//! file. Two processes writing the same path at once share the temporary name, so do not do that.

use std::ffi::OsString;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::IoError;

/// The temporary sibling of `path`: the same name with `.tmp` appended (`a/b.csv` → `a/b.csv.tmp`).
#[must_use]
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name: OsString = path.as_os_str().to_owned();
    name.push(".tmp");
    PathBuf::from(name)
}

/// Writes `path` atomically: `fill` writes the content into a buffered writer on `<path>.tmp`,
/// which is then flushed, synced and renamed to `path`. On any error the temporary file is
/// removed and `path` is left untouched.
///
/// `fill` reports its own errors as [`IoError`]; an [`std::io::Error`] it gets from the writer
/// can be wrapped with [`write_err`].
pub(crate) fn write_atomic<F>(path: &Path, fill: F) -> Result<(), IoError>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<(), IoError>,
{
    let tmp = tmp_path(path);
    let result = (|| {
        let file = File::create(&tmp).map_err(write_err(path))?;
        let mut w = BufWriter::new(file);
        fill(&mut w)?;
        finish(path, w)?;
        std::fs::rename(&tmp, path).map_err(write_err(path))
    })();
    if result.is_err() {
        // Best effort: the original error is the one worth reporting.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Flushes a buffered writer and syncs its file to disk.
fn finish(path: &Path, w: BufWriter<File>) -> Result<(), IoError> {
    let file = w
        .into_inner()
        .map_err(|e| write_err(path)(e.into_error()))?;
    file.sync_all().map_err(write_err(path))
}

/// A closure turning an [`std::io::Error`] into [`IoError::Write`] for `path`.
pub(crate) fn write_err(path: &Path) -> impl Fn(std::io::Error) -> IoError + '_ {
    move |source| IoError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// A closure turning an [`std::io::Error`] into [`IoError::Read`] for `path`.
pub(crate) fn read_err(path: &Path) -> impl Fn(std::io::Error) -> IoError + '_ {
    move |source| IoError::Read {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically (via `<path>.tmp` and a rename).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic(path, |w| w.write_all(bytes).map_err(write_err(path)))
}

/// Writes `value` to `path` as pretty-printed JSON with a final newline, atomically.
pub fn write_json_atomic(path: &Path, value: &serde_json::Value) -> Result<(), IoError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|source| IoError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    text.push('\n');
    write_bytes_atomic(path, text.as_bytes())
}
