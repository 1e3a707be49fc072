//! The error of studies: cases, sweeps, optimisations and modulation protocols. Each variant
//! carries what a user needs to fix the input (the file, the key and its line, the value and
//! what is allowed) or the cause it wraps (robot file, simulation, file layer, optimiser).
//!
//! Identification ([`crate::identify::IdentifyError`]) and the pool-data generator
//! ([`crate::pool::PoolError`]) have errors of their own, which wrap this one where they run
//! cases.

use caudal_core::SimError;
use caudal_io::IoError;
use caudal_robots::RobotError;
use std::path::{Path, PathBuf};

/// The cause of an optimiser failure (argmin reports its errors as boxed errors).
pub type OptimizerSource = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Errors of a study.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// The robot or its options are invalid.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The simulation failed.
    #[error("simulation failed: {0}")]
    Sim(#[from] SimError),
    /// A study file (or a results file) could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A file or folder could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a wrong type in a study file.
    #[error("study file {}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// Line of the error, from 1, when the parser gives it.
        line: Option<usize>,
        /// The parser's message (names the key, line and column).
        message: String,
    },
    /// A value of a study file, or an option, outside what is allowed.
    #[error("{}{field}{} is out of range: {allowed}", location(path.as_deref(), *line), equals(value))]
    Field {
        /// The study file, when the value came from one.
        path: Option<PathBuf>,
        /// Line of the key in that file, from 1, where known.
        line: Option<usize>,
        /// Dotted key, e.g. `phase[1].distance_m`, or the option, e.g. `--shard`.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A results file under `--out` holds another study's columns.
    #[error("{}: a results file of another study (its columns differ: use another --out)", path.display())]
    ForeignResults {
        /// The results file.
        path: PathBuf,
    },
    /// An output folder holds the results of another study.
    #[error("{}: holds the results of another study ({changes}); use another --out, or --fresh to remove them and start over", dir.display())]
    OtherStudy {
        /// The folder.
        dir: PathBuf,
        /// What changed, in words.
        changes: String,
    },
    /// Another sweep is writing the output folder.
    #[error("{}: another sweep is writing this folder{}; wait for it, or use another --out", dir.display(), pid.map_or(String::new(), |p| format!(" (process {p})")))]
    Busy {
        /// The folder.
        dir: PathBuf,
        /// The holder's process id, when it has written it.
        pid: Option<u32>,
    },
    /// A study of more cases than the limit.
    #[error(
        "the study has {cases:.4e} cases, more than the limit of {limit} (--max-cases raises it)"
    )]
    TooManyCases {
        /// The number of cases (a float: it may exceed any integer type).
        cases: f64,
        /// The limit.
        limit: usize,
    },
    /// The file layer (CSV, Parquet) failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The optimiser could not be set up or failed.
    #[error("optimiser ({stage}): {source}")]
    Optimizer {
        /// What it was doing, e.g. `Nelder–Mead refinement`.
        stage: String,
        /// Its error.
        source: OptimizerSource,
    },
    /// Nothing to take an optimum over (no cases, or none with a defined index).
    #[error("no optimum: {reason}")]
    NoOptimum {
        /// Why.
        reason: String,
    },
    /// A named case of a study failed.
    #[error("case {name:?}: {source}")]
    Case {
        /// The case's name.
        name: String,
        /// Its error.
        source: Box<StudyError>,
    },
    /// The run was too short for any metric.
    #[error("duration_s = {duration} is out of range: metrics need at least {periods} beat periods (duration_s ≥ {min:.3} s at this frequency)", min = periods * period)]
    TooShort {
        /// Duration, s.
        duration: f64,
        /// Period, s.
        period: f64,
        /// Beat periods the run needs.
        periods: f64,
    },
}

/// ` = value`, or nothing when no single value is at fault.
fn equals(value: &str) -> String {
    if value.is_empty() {
        String::new()
    } else {
        format!(" = {value}")
    }
}

fn location(path: Option<&Path>, line: Option<usize>) -> String {
    match (path, line) {
        (Some(p), Some(l)) => format!("{}, line {l}: ", p.display()),
        (Some(p), None) => format!("{}: ", p.display()),
        (None, Some(l)) => format!("line {l}: "),
        (None, None) => String::new(),
    }
}

impl StudyError {
    /// A value outside what is allowed (no file yet: [`StudyError::in_file`] adds it).
    pub fn field(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        StudyError::Field {
            path: None,
            line: None,
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// An optimiser error at `stage`.
    pub fn optimizer(stage: impl Into<String>, source: impl Into<OptimizerSource>) -> Self {
        StudyError::Optimizer {
            stage: stage.into(),
            source: source.into(),
        }
    }

    /// A TOML error of the study file `path` whose text is `text`.
    pub fn parse(path: &Path, text: &str, e: &toml::de::Error) -> Self {
        StudyError::Parse {
            path: path.to_path_buf(),
            line: e.span().map(|s| line_of(text, s.start)),
            message: e.to_string().trim_end().replace('\n', " "),
        }
    }

    /// Attach the study file to a field error (and the key's line, found in `text`); other
    /// errors are returned as they are.
    pub fn in_file(self, path: &Path, text: &str) -> Self {
        match self {
            StudyError::Field {
                path: None,
                line,
                field,
                value,
                allowed,
            } => StudyError::Field {
                path: Some(path.to_path_buf()),
                line: line.or_else(|| locate_key(text, &field)),
                field,
                value,
                allowed,
            },
            other => other,
        }
    }

    /// Whether the user can fix it by changing the input (a file, an option), rather than a
    /// failure of the simulation.
    pub fn is_input_error(&self) -> bool {
        match self {
            StudyError::Sim(_) => false,
            StudyError::Case { source, .. } => source.is_input_error(),
            _ => true,
        }
    }
}

/// Line (from 1) of byte offset `at` in `text`.
pub(crate) fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// One step of a dotted key: a name and, for arrays of tables, an index (`phase[1]`).
#[derive(Debug, PartialEq)]
struct Step {
    name: String,
    index: Option<usize>,
}

/// Split `a."b.c"[2].d` into steps (quotes keep dots); `None` if it is not a key.
fn steps(key: &str) -> Option<Vec<Step>> {
    let mut out = Vec::new();
    let mut name = String::new();
    let mut chars = key.trim().chars().peekable();
    let mut index = None;
    while let Some(c) = chars.next() {
        match c {
            '"' => {
                for q in chars.by_ref() {
                    if q == '"' {
                        break;
                    }
                    name.push(q);
                }
            }
            '[' => {
                let digits: String = chars.by_ref().take_while(|&d| d != ']').collect();
                index = Some(digits.trim().parse().ok()?);
            }
            '.' => {
                out.push(Step {
                    name: std::mem::take(&mut name),
                    index: index.take(),
                });
            }
            c if c.is_whitespace() => {}
            c => name.push(c),
        }
    }
    out.push(Step { name, index });
    out.iter().all(|s| !s.name.is_empty()).then_some(out)
}

/// Line (from 1) of the key `field` in the TOML `text`: the line assigning it, or the header
/// of the table it names. Only the key's leading part is used (`case[0] (fast): x` → `case[0]`).
/// A lexical search over tables and arrays of tables; `None` when not found.
pub fn locate_key(text: &str, field: &str) -> Option<usize> {
    let head = field.split([' ', ',', ':', '(']).find(|s| !s.is_empty())?;
    let target = steps(head)?;
    let mut table: Vec<Step> = Vec::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('#') || line.is_empty() {
            continue;
        }
        if let Some(inner) = line.strip_prefix("[[") {
            let name = inner.split("]]").next()?.trim().to_string();
            let n = counts.entry(name.clone()).or_insert(0);
            let mut t = steps(&name)?;
            if let Some(last) = t.last_mut() {
                last.index = Some(*n);
            }
            *n += 1;
            table = t;
            if table == target {
                return Some(i + 1);
            }
        } else if let Some(inner) = line.strip_prefix('[') {
            table = steps(inner.split(']').next()?)?;
            if table == target {
                return Some(i + 1);
            }
        } else if let Some((key, _)) = line.split_once('=') {
            let Some(k) = steps(key) else { continue };
            let full: Vec<&Step> = table.iter().chain(k.iter()).collect();
            let matches = full.len() == target.len()
                && full
                    .iter()
                    .zip(&target)
                    .all(|(a, b)| a.name == b.name && a.index == b.index);
            if matches {
                return Some(i + 1);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\nrobot = \"r.toml\"\n\n[optimize]\nc1 = 0.5\n\n[[phase]]\ndistance_m = 1.0\n\n[[phase]]\n# second\ndistance_m = 2.0\n\n[coefficient.\"fin.drag\"]\nmin = 1\n";

    #[test]
    fn keys_are_located_in_tables_and_arrays_of_tables() {
        assert_eq!(locate_key(TEXT, "robot"), Some(2));
        assert_eq!(locate_key(TEXT, "optimize.c1"), Some(5));
        assert_eq!(locate_key(TEXT, "optimize"), Some(4));
        assert_eq!(locate_key(TEXT, "phase[0].distance_m"), Some(8));
        assert_eq!(locate_key(TEXT, "phase[1].distance_m"), Some(12));
        assert_eq!(locate_key(TEXT, "phase[1]"), Some(10));
        assert_eq!(locate_key(TEXT, "coefficient.\"fin.drag\".min"), Some(15));
        assert_eq!(locate_key(TEXT, "phase[2].distance_m"), None);
        assert_eq!(locate_key(TEXT, "optimize.c1, optimize.c2"), Some(5));
    }

    #[test]
    fn a_field_error_in_a_file_names_the_file_key_and_line() {
        let e = StudyError::field("phase[1].distance_m", 2.0, "0 < distance_m ≤ 1")
            .in_file(Path::new("s.toml"), TEXT);
        let msg = e.to_string();
        assert!(
            msg.starts_with("s.toml, line 12: phase[1].distance_m = 2"),
            "{msg}"
        );
        assert!(msg.contains("0 < distance_m ≤ 1"), "{msg}");
    }

    #[test]
    fn a_field_without_a_value_prints_no_empty_equals() {
        let msg = StudyError::field("undulating_joints", "", "an integer from 1 to 20").to_string();
        assert_eq!(
            msg,
            "undulating_joints is out of range: an integer from 1 to 20"
        );
        let msg = StudyError::field("--shard", "3/2", "i/n with 1 ≤ i ≤ n").to_string();
        assert!(msg.starts_with("--shard = 3/2 is out of range"), "{msg}");
    }
}
