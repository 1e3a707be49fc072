//! Any robot file: the `kind` key picks the layout from the registry [`KINDS`] (absent: a
//! chain robot such as the tadpole of chapter 3; `"stiffness-fish"`: the robot of chapter 4;
//! `"bistable-fish"`: chapter 5; `"rigid-tail-fish"`: the minimal example of
//! docs/architecture.md). Each layout is a file type implementing [`RobotKind`]; a [`Robot`]
//! holds one and dispatches to it, so that a new layout is one module and one registry entry.

use crate::bistable::BistableFile;
use crate::error::RobotError;
use crate::fish::FishFile;
use crate::gait::GaitSpec;
use crate::model::{BuildOptions, RobotModel};
use crate::rigid_tail::RigidTailFile;
use crate::spec::{FluidSpec, RobotFile, SimulationSpec};
use serde::de::DeserializeOwned;
use std::any::Any;
use std::fmt::Debug;
use std::path::Path;

/// What a robot layout offers: its file's shared sections, validation and assembly into an
/// engine model.
pub trait RobotKind: Debug + Send + Sync + Any + DynKind {
    /// Short name (the file's `name`).
    fn name(&self) -> &str;
    /// Default gait of the file.
    fn gait(&self) -> &GaitSpec;
    /// Water.
    fn fluid(&self) -> &FluidSpec;
    /// Default simulation settings.
    fn simulation(&self) -> &SimulationSpec;
    /// Head length (drawing), m.
    fn head_length(&self) -> f64;
    /// Check every value against its allowed range.
    fn validate(&self) -> Result<(), RobotError>;
    /// Build the engine model.
    fn build(&self, opt: &BuildOptions) -> Result<RobotModel, RobotError>;
}

/// A robot layout read from a file: the value of its `kind` key.
pub trait KindFile: RobotKind + DeserializeOwned + Clone + PartialEq {
    /// The `kind` key that selects this layout.
    const KIND: &'static str;
}

/// Object plumbing every [`KindFile`] gets for free: copy, compare, downcast.
pub trait DynKind {
    /// The `kind` key of the layout.
    fn kind(&self) -> &'static str;
    /// A boxed copy.
    fn clone_kind(&self) -> Box<dyn RobotKind>;
    /// Equal to `other` (same layout and same values).
    fn eq_kind(&self, other: &dyn RobotKind) -> bool;
    /// As `Any`, for downcasting.
    fn as_any(&self) -> &dyn Any;
    /// As `Any`, mutable.
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

impl<T: KindFile> DynKind for T {
    fn kind(&self) -> &'static str {
        T::KIND
    }
    fn clone_kind(&self) -> Box<dyn RobotKind> {
        Box::new(self.clone())
    }
    fn eq_kind(&self, other: &dyn RobotKind) -> bool {
        other.as_any().downcast_ref::<T>() == Some(self)
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// One entry of the registry: a `kind` key and how to read its file.
#[derive(Clone, Copy)]
pub struct Kind {
    /// The `kind` key.
    pub key: &'static str,
    parse: fn(toml::Value) -> Result<Robot, toml::de::Error>,
}

impl Kind {
    /// The entry of layout `T`.
    pub const fn of<T: KindFile>() -> Self {
        Self {
            key: T::KIND,
            parse: parse_as::<T>,
        }
    }
}

fn parse_as<T: KindFile>(v: toml::Value) -> Result<Robot, toml::de::Error> {
    v.try_into::<T>().map(Robot::new)
}

/// Every robot layout, the first the default when a file has no `kind`.
pub const KINDS: &[Kind] = &[
    Kind::of::<RobotFile>(),
    Kind::of::<FishFile>(),
    Kind::of::<BistableFile>(),
    Kind::of::<RigidTailFile>(),
];

/// A robot of any registered layout.
#[derive(Debug)]
pub struct Robot(Box<dyn RobotKind>);

impl Clone for Robot {
    fn clone(&self) -> Self {
        Robot(self.0.clone_kind())
    }
}

impl PartialEq for Robot {
    fn eq(&self, other: &Self) -> bool {
        self.0.eq_kind(other.0.as_ref())
    }
}

impl std::ops::Deref for Robot {
    type Target = dyn RobotKind;
    fn deref(&self) -> &Self::Target {
        self.0.as_ref()
    }
}

impl std::ops::DerefMut for Robot {
    fn deref_mut(&mut self) -> &mut Self::Target {
        self.0.as_mut()
    }
}

impl Robot {
    /// A robot of layout `T` (not validated: see [`RobotKind::validate`]).
    pub fn new<T: KindFile>(file: T) -> Self {
        Robot(Box::new(file))
    }

    /// The file if the robot has layout `T`.
    pub fn get<T: KindFile>(&self) -> Option<&T> {
        self.0.as_any().downcast_ref::<T>()
    }

    /// The file if the robot has layout `T`, to change in place.
    pub fn get_mut<T: KindFile>(&mut self) -> Option<&mut T> {
        self.0.as_any_mut().downcast_mut::<T>()
    }

    /// The file of layout `T`, or the robot back when it has another.
    pub fn into_kind<T: KindFile>(self) -> Result<T, Robot> {
        match self.get::<T>() {
            Some(f) => Ok(f.clone()),
            None => Err(self),
        }
    }
}

/// The `kind` values the registry knows, for messages.
fn allowed_kinds() -> String {
    let keys: Vec<String> = KINDS.iter().map(|k| format!("\"{}\"", k.key)).collect();
    format!("one of {}", keys.join(", "))
}

/// Parse a robot from a TOML table (`path` only labels errors).
/// The optional `[sensors]` table (any layout) is checked and set aside
/// ([`crate::sensors::load_sensors`] reads it).
pub fn robot_from_table(mut t: toml::Table, path: &Path) -> Result<Robot, RobotError> {
    crate::sensors::take_sensors(&mut t, path)?;
    let key = match t.remove("kind") {
        None => KINDS[0].key.to_string(),
        Some(toml::Value::String(s)) => s,
        Some(v) => {
            return Err(RobotError::Field {
                field: "kind".into(),
                value: v.to_string(),
                allowed: allowed_kinds(),
            })
        }
    };
    let Some(kind) = KINDS.iter().find(|k| k.key == key) else {
        return Err(RobotError::Field {
            field: "kind".into(),
            value: key,
            allowed: allowed_kinds(),
        });
    };
    let r = (kind.parse)(toml::Value::Table(t)).map_err(|e| RobotError::Parse {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().replace('\n', " "),
    })?;
    r.validate()?;
    Ok(r)
}

/// Read any robot file.
pub fn load_robot(path: &Path) -> Result<Robot, RobotError> {
    let text = std::fs::read_to_string(path).map_err(|source| RobotError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let t: toml::Table = toml::from_str(&text).map_err(|e| RobotError::Parse {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().replace('\n', " "),
    })?;
    robot_from_table(t, path)
}

crate::robot_kind!(RobotFile, "chain");

/// The [`RobotKind`] accessors of a file type with `name`, `gait`, `fluid`, `simulation`
/// and `head.length_m`, and inherent `validate` and `build`.
#[macro_export]
macro_rules! robot_kind {
    ($file:ty, $key:literal) => {
        impl $crate::robot::RobotKind for $file {
            fn name(&self) -> &str {
                &self.name
            }
            fn gait(&self) -> &$crate::GaitSpec {
                &self.gait
            }
            fn fluid(&self) -> &$crate::spec::FluidSpec {
                &self.fluid
            }
            fn simulation(&self) -> &$crate::spec::SimulationSpec {
                &self.simulation
            }
            fn head_length(&self) -> f64 {
                self.head.length_m
            }
            fn validate(&self) -> Result<(), $crate::RobotError> {
                <$file>::validate(self)
            }
            fn build(
                &self,
                opt: &$crate::BuildOptions,
            ) -> Result<$crate::RobotModel, $crate::RobotError> {
                <$file>::build(self, opt)
            }
        }
        impl $crate::robot::KindFile for $file {
            const KIND: &'static str = $key;
        }
    };
}
