//! Atomic file writes on `tempfile`: the content goes to a temporary file with a unique name in
//! the same folder, which is flushed and synced to disk, renamed over the target
//! (`persist`), and the folder is synced so that the rename itself survives a crash.
//!
//! A reader therefore sees either the old file or the complete new one, never a half-written
//! file, and two processes writing the same path at once do not share a temporary file (the
//! last rename wins). On any error the temporary file is removed and the target is untouched.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::IoError;

/// Writes `path` atomically: `fill` writes the content into a buffered writer on a temporary
/// file beside `path`, which is then flushed, synced and renamed to `path`; then the folder
/// is synced. On any error the temporary file is removed and `path` is left untouched.
///
/// `fill` reports its own errors as [`IoError`]; an [`std::io::Error`] it gets from the writer
/// can be wrapped with [`write_err`].
pub(crate) fn write_atomic<F>(path: &Path, fill: F) -> Result<(), IoError>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<(), IoError>,
{
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy());
    let mut builder = tempfile::Builder::new();
    let prefix = format!(".{name}.");
    builder.prefix(&prefix).suffix(".tmp");
    // tempfile creates its files readable by the owner only; an output file gets the usual
    // mode (0o666 less the umask), as a plain `File::create` would give it.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder.tempfile_in(dir).map_err(write_err(path))?;
    // The temporary path removes its file when dropped, i.e. on every error below.
    let (file, tmp_path) = tmp.into_parts();
    let mut w = BufWriter::new(file);
    fill(&mut w)?;
    finish(path, w)?;
    tmp_path
        .persist(path)
        .map_err(|e| write_err(path)(e.error))?;
    sync_dir(dir).map_err(write_err(path))
}

/// Syncs a folder, so that a rename into it is on disk (a no-op where folders cannot be opened
/// as files).
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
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

/// Writes `bytes` to `path` atomically (through a synced temporary file and a rename).
///
/// # Errors
/// [`IoError::Write`] if the file cannot be written.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic(path, |w| w.write_all(bytes).map_err(write_err(path)))
}

/// Writes `value` (anything serde serialises: a `serde_json::Value`, a struct deriving
/// `Serialize`) to `path` as pretty-printed JSON with a final newline, atomically.
///
/// # Errors
/// [`IoError::Json`] if the value cannot be serialised (a map with non-string keys, ...),
/// [`IoError::Write`] if the file cannot be written.
pub fn write_json_atomic<T: serde::Serialize + ?Sized>(
    path: &Path,
    value: &T,
) -> Result<(), IoError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|source| IoError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    text.push('\n');
    write_bytes_atomic(path, text.as_bytes())
}
