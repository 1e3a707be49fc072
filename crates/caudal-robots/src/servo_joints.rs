//! The servo joints of a robot whose servos sit on its joints (the tadpole's chain, the
//! rigid-tail fish): what the runtime needs to drive it (`caudal run`, issue 15) without
//! knowing its layout — each joint's range and whether it undulates or holds the bias, and
//! the servo's data. The five-bar fish drive their joints through a mechanism and have their
//! own drive instead.

use crate::rigid_tail::RigidTailFile;
use crate::robot::Robot;
use crate::spec::{LinkRole, RobotFile, ServoSpec};

/// One servo joint, in the order of the gait's channels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoJoint {
    /// Range ± of the joint angle, rad.
    pub range_rad: f64,
    /// The joint oscillates with the gait.
    pub undulates: bool,
    /// The joint holds the tail's bias.
    pub holds_bias: bool,
}

/// A robot's servo joints and their servo.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoJoints {
    /// The joints, in channel order.
    pub joints: Vec<ServoJoint>,
    /// The servo on every joint.
    pub servo: ServoSpec,
}

impl ServoJoints {
    /// The servo joints of `robot`, if its servos sit on its joints: a chain robot (each
    /// link's joint, its role) or the rigid-tail fish (one joint that undulates and holds
    /// the bias).
    pub fn of(robot: &Robot) -> Option<Self> {
        if let Some(f) = robot.get::<RobotFile>() {
            return Some(Self {
                joints: f
                    .links
                    .iter()
                    .map(|l| ServoJoint {
                        range_rad: l.range_deg.to_radians(),
                        undulates: l.role == LinkRole::Undulate,
                        holds_bias: l.role == LinkRole::Bias,
                    })
                    .collect(),
                servo: f.servo.clone(),
            });
        }
        robot.get::<RigidTailFile>().map(|f| Self {
            joints: vec![ServoJoint {
                range_rad: f.tail.range_deg.to_radians(),
                undulates: true,
                holds_bias: true,
            }],
            servo: f.servo.clone(),
        })
    }

    /// Number of joints (servos).
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// The ranges ±, rad, in channel order.
    pub fn ranges(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.range_rad).collect()
    }
}
