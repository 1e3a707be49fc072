//! What every robot kind builds: the [`RobotModel`] (dynamics, gait, actuators and the
//! constants of the metrics), the [`BuildOptions`] applied when building, and the
//! trailing-edge helper shared by the fins of all kinds.

use crate::error::RobotError;
use crate::gait::GaitSpec;
use crate::spec::JointModel;
use caudal_core::hydro::strip_added_mass;
use caudal_core::{Actuator, Dynamics, Gait, SimOptions, TrailingEdge};

/// Options applied when building.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// Gait (file defaults merged with overrides).
    pub gait: GaitSpec,
    /// Clamp the head (thrust test, Fig. 3.6).
    pub thrust_test: bool,
    /// Current along world x, m/s (overrides the file).
    pub current_m_s: Option<f64>,
    /// Joint model (overrides the file).
    pub joint_model: Option<JointModel>,
}

/// A built robot: dynamics, gait, actuators and constants for the metrics.
pub struct RobotModel {
    /// Engine model.
    pub dynamics: Dynamics,
    /// Joint command source.
    pub gait: Box<dyn Gait>,
    /// Driven joints.
    pub actuators: Vec<Actuator>,
    /// Robot mass, kg.
    pub mass: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Body length, m.
    pub body_length: f64,
    /// Initial coordinates.
    pub q0: Vec<f64>,
    /// Initial velocities.
    pub v0: Vec<f64>,
    /// Simulation options from the file.
    pub sim: SimOptions,
    /// Warnings (e.g. commanded joint speed above the servo's no-load speed).
    pub warnings: Vec<String>,
    /// Index of the first fin body.
    pub fin_first_body: usize,
}

/// Lighthill's trailing edge at `point` of `body` (the last fin body) with edge span `span`,
/// when `coefficient > 0` and there is water; the fin key is `fin.trailing_edge_coefficient`.
pub fn fin_trailing_edge(
    body: usize,
    point: [f64; 2],
    density: f64,
    span: f64,
    coefficient: f64,
) -> Vec<TrailingEdge> {
    if coefficient > 0.0 && density > 0.0 {
        vec![TrailingEdge {
            body,
            point,
            added_mass_per_length: strip_added_mass(density, span, 1.0, coefficient),
        }]
    } else {
        Vec::new()
    }
}

/// Check `fin.trailing_edge_coefficient` (0 = off, 1 = slender-body theory).
pub fn check_trailing_edge(coefficient: f64) -> Result<(), RobotError> {
    crate::error::check_range("fin.trailing_edge_coefficient", coefficient, 0.0, 10.0).map(|_| ())
}
