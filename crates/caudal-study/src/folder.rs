//! A sweep's output folder: what it was made from, who is writing it, and its rows kept one per
//! case.
//!
//! - `study.json` records what decides the folder's results: the swept parameters and their
//!   values, the fixed overrides, the rig and joint-model switches, the robot file's content
//!   (parsed, so comments and layout do not count) and caudal's version. A sweep into a folder
//!   made from anything else is refused with what changed ([`StudyError::OtherStudy`]), or, with
//!   `fresh`, the old results are removed first. A folder with a results file but no record (an
//!   older caudal's) is refused the same way, since what made it cannot be told.
//! - `.lock` holds an exclusive advisory lock (`flock`) for as long as a sweep writes the
//!   folder, and the holder's process id for the message of a second sweep
//!   ([`StudyError::Busy`]). The operating system releases it when the holder exits, however it
//!   exits, so a killed sweep leaves no stale lock.

use crate::error::StudyError;
use crate::study::Study;
use serde_json::{json, Value};
use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The record of what a folder's results were made from.
pub const RECORD: &str = "study.json";
/// The lock file.
pub const LOCK: &str = ".lock";

/// caudal's version, as far as it decides results.
const VERSION: &str = env!("CARGO_PKG_VERSION");

/// An output folder held by this process: dropping it releases the lock.
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
    dir: PathBuf,
}

impl FolderLock {
    /// Take the folder (created if missing) for this process, or fail at once naming the
    /// holder.
    pub fn take(dir: &Path) -> Result<Self, StudyError> {
        let write = |path: &Path| {
            let path = path.to_path_buf();
            move |source| StudyError::Write { path, source }
        };
        std::fs::create_dir_all(dir).map_err(write(dir))?;
        let path = dir.join(LOCK);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(write(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                // The holder's pid, if it has written it yet.
                let _ = file.read_to_string(&mut text);
                return Err(StudyError::Busy {
                    dir: dir.to_path_buf(),
                    pid: text.trim().parse().ok(),
                });
            }
            Err(std::fs::TryLockError::Error(source)) => {
                return Err(StudyError::Write { path, source })
            }
        }
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| writeln!(file, "{}", std::process::id()))
            .and_then(|()| file.flush())
            .map_err(write(&path))?;
        Ok(Self {
            _file: file,
            dir: dir.to_path_buf(),
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// What decides a study's results, as recorded in `study.json`.
pub fn record(study: &Study) -> Value {
    let params: Vec<Value> = study
        .params
        .iter()
        .map(|(n, v)| json!({"name": n, "values": v}))
        .collect();
    json!({
        "caudal_version": VERSION,
        "robot_file": study.robot_path.display().to_string(),
        "robot": serde_json::to_value(&study.robot).unwrap_or(Value::Null),
        "parameters": params,
        "set": study.spec.set,
        "thrust_test": study.spec.thrust_test,
        "joint_model": serde_json::to_value(study.spec.joint_model).unwrap_or(Value::Null),
    })
}

/// The parts of a record that decide results, with the words a message uses for them.
const PARTS: [(&str, &str); 6] = [
    ("caudal_version", "caudal version"),
    ("robot", "robot file content"),
    ("parameters", "swept parameters"),
    ("set", "[set] overrides"),
    ("thrust_test", "thrust_test"),
    ("joint_model", "joint_model"),
];

/// What differs between two records, in words (empty: the same study).
pub fn changes(old: &Value, new: &Value) -> Vec<String> {
    let short = |v: Option<&Value>| {
        let s = v.map_or("(none)".to_string(), Value::to_string);
        if s.chars().count() > 80 {
            format!("{}…", s.chars().take(80).collect::<String>())
        } else {
            s
        }
    };
    PARTS
        .iter()
        .filter(|(k, _)| old.get(k) != new.get(k))
        .map(|(k, words)| match *k {
            "robot" => format!(
                "{words} ({} then, {} now)",
                short(old.get("robot_file")),
                short(new.get("robot_file"))
            ),
            _ => format!(
                "{words}: {} then, {} now",
                short(old.get(k)),
                short(new.get(k))
            ),
        })
        .collect()
}

/// Check that the folder holds results of this study (or none), and record it. With `fresh`,
/// results of another study are removed instead. Call with the folder's lock held.
pub fn claim(lock: &FolderLock, study: &Study, fresh: bool) -> Result<(), StudyError> {
    let dir = lock.dir();
    let rec_path = dir.join(RECORD);
    let now = record(study);
    let results: Vec<PathBuf> = ["results.csv", "results.parquet"]
        .iter()
        .map(|f| dir.join(f))
        .collect();
    let has_results = results.iter().any(|p| p.exists());
    let old = match std::fs::read_to_string(&rec_path) {
        Ok(text) => Some(serde_json::from_str::<Value>(&text).unwrap_or(Value::Null)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(source) => {
            return Err(StudyError::Read {
                path: rec_path,
                source,
            })
        }
    };
    let differs = match &old {
        Some(old) => {
            let c = changes(old, &now);
            (!c.is_empty()).then_some(c)
        }
        None if has_results => Some(vec![format!(
            "the folder has results but no {RECORD}, so what made them is unknown"
        )]),
        None => None,
    };
    if let Some(changed) = differs {
        if !fresh {
            return Err(StudyError::OtherStudy {
                dir: dir.to_path_buf(),
                changes: changed.join("; "),
            });
        }
        for p in &results {
            match std::fs::remove_file(p) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(source) => {
                    return Err(StudyError::Write {
                        path: p.clone(),
                        source,
                    })
                }
            }
        }
    }
    caudal_io::write_json_atomic(&rec_path, &now)?;
    Ok(())
}
