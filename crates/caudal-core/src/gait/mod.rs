//! Gaits: sources of joint commands (angle, rate, acceleration) for the prescribed joints. A
//! gait may carry its own state (the CPG's oscillators), integrated together with the body.

pub mod cpg;
pub mod wave;

pub use cpg::{Cpg, CpgParams};
pub use wave::TravellingWave;

use crate::multibody::JointCommand;

/// A source of joint commands.
pub trait Gait: Send + Sync {
    /// Number of output channels.
    fn channels(&self) -> usize;
    /// Number of internal states.
    fn states(&self) -> usize;
    /// Initial internal state.
    fn init(&self, state: &mut [f64]);
    /// Time derivative of the internal state.
    fn derivative(&self, t: f64, state: &[f64], d: &mut [f64]);
    /// Joint commands at time `t`.
    fn commands(&self, t: f64, state: &[f64], out: &mut [JointCommand]);
    /// Beat period, s (used for cycle averages).
    fn period(&self) -> f64;
    /// Commands and state derivative together (gaits may share work between them).
    fn evaluate(&self, t: f64, state: &[f64], out: &mut [JointCommand], d: &mut [f64]) {
        self.commands(t, state, out);
        self.derivative(t, state, d);
    }
}
