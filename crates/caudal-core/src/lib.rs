//! # caudal-core
//!
//! Physics and control for body-and-caudal-fin swimming robots, with no I/O:
//!
//! - [`hydro`]: drag and added mass per body (eqs. 3.9–3.17);
//! - [`multibody`]: the planar tree of bodies with prescribed, spring and servo joints, its
//!   mass matrix (rigid plus added inertia) and loads;
//! - [`actuator`]: servo torque–speed limits and electrical power;
//! - [`mechanism`]: the five-bar parallel mechanism (eqs. 4.8–4.13);
//! - [`foil`]: the 2-D unsteady lumped-vortex model of a thin fin with a free wake
//!   (Theodorsen, Garrick, Wagner as validated limits);
//! - [`beam`]: cantilever and pseudo-rigid-body models of a leaf-spring tail (eqs. 4.1–4.16);
//! - [`gait`]: the CPG of eq. (3.1) and the travelling wave of eqs. (2.1)–(2.3);
//! - [`sim`]: the steppable simulator: stiff (Rosenbrock-W) methods behind a trait, uniform
//!   sampling, observers, steering between steps;
//! - [`ode`]: the classical RK4 step shared by the non-stiff integrations;
//! - [`metrics`]: steady speed, power (3.26), CoT (3.24, 4.35), stride, turning, thrust, by
//!   the estimator `caudal_lab::analysis` also applies to measured swims;
//! - [`rng`]: the seeded random-number generator (noise, random starts).
//!
//! Robots are assembled from files by the `caudal-robots` crate; this crate only knows bodies.

pub mod actuator;
pub mod beam;
pub mod buckled;
pub mod cbcm;
pub mod elastica;
pub mod foil;
pub mod gait;
pub mod hydro;
pub mod linalg;
pub mod mechanism;
pub mod metrics;
pub mod multibody;
pub mod ode;
pub mod rng;
pub mod sim;

pub use actuator::Servo;
pub use gait::{
    Command, Cpg, CpgParams, Direct, Gait, ServoSpine, SpineDrive, SpineMode, SteerError, Stroke,
    TravellingWave,
};
pub use hydro::BodyFluid;
pub use metrics::{summarize, MetricInputs, MetricValue, Summary, SummaryEstimates};
pub use multibody::{
    BaseMode, Body, Coord, Dynamics, Hold, Joint, JointCommand, Model, ModelError, PointLoad,
    Tether, TrailingEdge, VortexFin,
};
pub use sim::{
    Actuator, Checkpoint, Flow, Method, MethodKind, Observation, Observer, Recorder, Sampling,
    SimError, SimOptions, Simulator, SolverStats, StepOutcome, Stop, Trajectory, Transmission,
    RECORD_LIMIT,
};
