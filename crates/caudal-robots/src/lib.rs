//! # caudal-robots
//!
//! Robot files (TOML, serde, unknown keys rejected, SI units, degrees only in keys ending
//! `_deg`) and their assembly into engine models of `caudal-core`.
//!
//! - [`spec`]: the file format and its validation (errors name the field and its range);
//! - [`model`]: what every layout builds ([`RobotModel`]) and the options of a build;
//! - [`builder`]: the shared pieces every layout is assembled from (head, body chain,
//!   segmented fin and trailing edge, five-bar, servos, the engine model);
//! - [`robot`]: any robot file, its `kind` choosing the layout from the registry
//!   [`robot::KINDS`]; each layout implements [`RobotKind`];
//! - [`chain`]: a head, a chain of servo links and a segmented flexible fin (the robotic
//!   tadpole of chapter 3 and any robot of that layout);
//! - [`fish`]: the robotic fish with online stiffness modulation of chapter 4 (five-bar,
//!   slider, PRBM leaf spring);
//! - [`bistable`]: the fish with tunable bistability of chapter 5 (spine chain pinned to
//!   the five-bar by a tether);
//! - [`rigid_tail`]: a one-joint rigid-tail fish, the worked example of adding a layout;
//! - [`gait`]: gait settings and the CLI overrides;
//! - [`sensors`]: the optional `[sensors]` table (the twin's IMU and servo temperatures).

pub mod bistable;
pub mod builder;
pub mod chain;
pub mod error;
pub mod fish;
pub mod gait;
pub mod model;
pub mod rigid_tail;
pub mod robot;
pub mod sensors;
pub mod servo_joints;
pub mod spec;

pub use bistable::BistableFile;
pub use chain::build;
pub use error::RobotError;
pub use fish::{FishFile, FishPower, StaticPowerProbe, TorqueAngleSpec};
pub use gait::{GaitKind, GaitSpec};
pub use model::{BuildOptions, RobotModel};
pub use rigid_tail::RigidTailFile;
pub use robot::{load_robot, robot_from_table, KindFile, Robot, RobotKind};
pub use sensors::{load_sensors, SensorsSpec};
pub use servo_joints::{ServoJoint, ServoJoints};
pub use spec::{load, parse, RobotFile};
