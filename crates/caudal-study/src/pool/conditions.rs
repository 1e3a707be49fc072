//! `run.toml`: the conditions of a pool run ([`RunConditions`]), read and written through
//! serde (keys: the module docs of [`crate::pool`]).

use super::PoolError;
use crate::case::Case;
use crate::error::{line_of, StudyError};
use crate::identify::normalize;
use caudal_robots::{GaitKind, GaitSpec, Robot};
use serde::{Deserialize, Serialize, Serializer};
use std::path::{Path, PathBuf};

/// The gait of a run (`[gait]` of `run.toml`); the rest of the gait is the robot file's.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunGait {
    /// Gait source.
    #[serde(serialize_with = "kind_name")]
    pub kind: GaitKind,
    /// Joint amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Beat frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase lag ξ, degrees.
    pub phase_lag_deg: f64,
    /// Tail bias B, degrees.
    pub bias_deg: f64,
}

impl RunGait {
    /// The gait of `spec` as a run gait.
    pub fn of(spec: &GaitSpec) -> Self {
        Self {
            kind: spec.kind,
            amplitude_deg: spec.amplitude_deg,
            frequency_hz: spec.frequency_hz,
            phase_lag_deg: spec.phase_lag_deg,
            bias_deg: spec.bias_deg,
        }
    }
    /// `base` (the robot file's gait) with this run's values.
    pub fn apply(&self, base: &GaitSpec) -> GaitSpec {
        GaitSpec {
            kind: self.kind,
            amplitude_deg: self.amplitude_deg,
            frequency_hz: self.frequency_hz,
            phase_lag_deg: self.phase_lag_deg,
            bias_deg: self.bias_deg,
            ..base.clone()
        }
    }
}

/// The files of a run (`[files]` of `run.toml`).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunFiles {
    /// Motion-capture take.
    #[serde(serialize_with = "path_text")]
    pub take: PathBuf,
    /// Power log.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "opt_path_text"
    )]
    pub power: Option<PathBuf>,
    /// Load-cell log.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "opt_path_text"
    )]
    pub loadcell: Option<PathBuf>,
}

/// The conditions of a pool run (`run.toml`, see the module docs): what to simulate to compare
/// with the recording.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunConditions {
    /// Robot file.
    #[serde(serialize_with = "path_text")]
    pub robot: PathBuf,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Length of the recording from the gait's start, s.
    pub duration_s: f64,
    /// Head clamped on the thrust rig.
    pub thrust_test: bool,
    /// Robot mass, kg.
    pub mass_kg: f64,
    /// Body length, m.
    pub body_length_m: f64,
    /// Lever ratio of the thrust rig (with a load-cell file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lever_ratio: Option<f64>,
    /// Gait.
    pub gait: RunGait,
    /// Files.
    pub files: RunFiles,
}

impl RunConditions {
    /// Parse `run.toml` text (`path` labels errors); paths stay as written.
    pub fn parse(text: &str, path: &Path) -> Result<Self, PoolError> {
        let c: RunConditions = toml::from_str(text).map_err(|e| PoolError::Conditions {
            path: path.to_path_buf(),
            line: e.span().map(|s| line_of(text, s.start)),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        c.validate().map_err(|e| e.in_file(path, text))?;
        Ok(c)
    }

    /// Read `run.toml`; relative paths are resolved against its folder.
    pub fn load(path: &Path) -> Result<Self, PoolError> {
        let text = std::fs::read_to_string(path).map_err(|source| PoolError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut c = Self::parse(&text, path)?;
        let base = path.parent().unwrap_or(Path::new(""));
        let join = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                normalize(&base.join(p))
            }
        };
        c.robot = join(&c.robot);
        c.files.take = join(&c.files.take);
        c.files.power = c.files.power.as_deref().map(join);
        c.files.loadcell = c.files.loadcell.as_deref().map(join);
        Ok(c)
    }

    /// Check every value against its range (see the module docs).
    fn validate(&self) -> Result<(), StudyError> {
        let range = |name: &str, v: f64, lo: f64, hi: f64, lo_open: bool| {
            let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                let op = if lo_open { "<" } else { "≤" };
                Err(StudyError::field(
                    name,
                    v,
                    format!("{lo} {op} {name} ≤ {hi}"),
                ))
            }
        };
        if self.robot.as_os_str().is_empty() {
            return Err(StudyError::field(
                "robot",
                "\"\"",
                "the path of the robot file",
            ));
        }
        if self.files.take.as_os_str().is_empty() {
            return Err(StudyError::field(
                "files.take",
                "\"\"",
                "the path of the take",
            ));
        }
        range("duration_s", self.duration_s, 0.0, 3600.0, true)?;
        range("mass_kg", self.mass_kg, 0.0, 1e4, true)?;
        range("body_length_m", self.body_length_m, 0.0, 100.0, true)?;
        if let Some(r) = self.lever_ratio {
            range("lever_ratio", r, 0.0, 1e3, true)?;
        } else if self.files.loadcell.is_some() {
            return Err(StudyError::field(
                "lever_ratio",
                "missing",
                "0 < lever_ratio ≤ 1000, required with files.loadcell",
            ));
        }
        let g = &self.gait;
        range("gait.amplitude_deg", g.amplitude_deg, 0.0, 90.0, false)?;
        range("gait.frequency_hz", g.frequency_hz, 0.0, 50.0, true)?;
        range("gait.phase_lag_deg", g.phase_lag_deg, -360.0, 360.0, false)?;
        range("gait.bias_deg", g.bias_deg, -180.0, 180.0, false)?;
        Ok(())
    }

    /// The simulation case of these conditions on `robot` (its gait with this run's values;
    /// integrator settings from the robot file).
    pub fn case(&self, robot: &Robot) -> Case {
        Case {
            gait: self.gait.apply(robot.gait()),
            thrust_test: self.thrust_test,
            current_m_s: None,
            joint_model: None,
            duration_s: Some(self.duration_s),
            rtol: None,
            atol: None,
            samples_per_cycle: None,
        }
    }

    /// The file's text (paths as held, with `/` separators), through serde.
    pub fn to_toml(&self) -> String {
        // Plain values, strings and tables of them always serialise.
        let body = toml::to_string(self).unwrap_or_default();
        format!("# Conditions of a pool run (keys: caudal_study::pool module docs).\n{body}")
    }
}

/// The snake-case name of a gait kind, as in robot files.
pub fn gait_kind_name(k: GaitKind) -> &'static str {
    match k {
        GaitKind::Cpg => "cpg",
        GaitKind::Wave => "wave",
        GaitKind::Stroke => "stroke",
        GaitKind::Monostable => "monostable",
        GaitKind::Bistable => "bistable",
        GaitKind::Direct => "direct",
    }
}

fn kind_name<S: Serializer>(k: &GaitKind, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(gait_kind_name(*k))
}

/// A path as text with `/` separators on every platform.
fn path_text<S: Serializer>(p: &Path, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&p.to_string_lossy().replace('\\', "/"))
}

fn opt_path_text<S: Serializer>(p: &Option<PathBuf>, s: S) -> Result<S::Ok, S::Error> {
    match p {
        Some(p) => path_text(p, s),
        None => s.serialize_none(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_round_trip_and_reject_unknown_keys() {
        let c = RunConditions {
            robot: "../robots/tadpole-n3.toml".into(),
            description: Some("a \"test\"".into()),
            duration_s: 10.0,
            thrust_test: false,
            mass_kg: 4.8,
            body_length_m: 0.765,
            lever_ratio: Some(0.6),
            gait: RunGait {
                kind: GaitKind::Cpg,
                amplitude_deg: 30.0,
                frequency_hz: 1.5,
                phase_lag_deg: 30.0,
                bias_deg: -12.5,
            },
            files: RunFiles {
                take: "take.csv".into(),
                power: Some("power.csv".into()),
                loadcell: Some("loadcell.csv".into()),
            },
        };
        let text = c.to_toml();
        let back = RunConditions::parse(&text, Path::new("run.toml")).expect("parse");
        assert_eq!(back, c);
        let bad = format!("{text}\n[extra]\nkey = 1\n");
        assert!(RunConditions::parse(&bad, Path::new("run.toml")).is_err());
        let bad = text.replace("bias_deg = -12.5", "bias_deg = -12.5\nbais = 1.0");
        let e = RunConditions::parse(&bad, Path::new("run.toml")).unwrap_err();
        assert!(e.to_string().contains("bais"), "{e}");
        let bad = text.replace("lever_ratio = 0.6\n", "");
        let e = RunConditions::parse(&bad, Path::new("run.toml")).unwrap_err();
        assert!(e.to_string().contains("lever_ratio"), "{e}");
        let bad = text.replace("frequency_hz = 1.5", "frequency_hz = 0.0");
        let e = RunConditions::parse(&bad, Path::new("run.toml")).unwrap_err();
        assert!(e.to_string().contains("gait.frequency_hz"), "{e}");
    }
}
