//! Gaits: sources of joint commands (angle, rate, acceleration) for the prescribed joints. A
//! gait may carry its own state (the CPG's oscillators), integrated together with the body.

pub mod cpg;
pub mod direct;
pub mod spine;
pub mod stroke;
pub mod wave;

pub use cpg::{Cpg, CpgParams};
pub use direct::Direct;
pub use spine::{ServoSpine, SpineDrive, SpineMode};
pub use stroke::Stroke;
pub use wave::TravellingWave;

use crate::multibody::JointCommand;
use crate::ode::{rk4_step_slice, Rk4Work};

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
    /// Change a command at time `t` between steps; the internal state carries on, so a gait
    /// with filters (the CPG of eq. 3.1) moves smoothly to the new targets. A refused command
    /// changes nothing. Default: nothing can be steered.
    fn steer(&mut self, t: f64, command: &Command) -> Result<(), SteerError> {
        let _ = t;
        Err(SteerError::Unsupported {
            gait: "this gait",
            command: command.name(),
        })
    }
}

/// A change of gait command between steps (radians and hertz, like the gaits themselves).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Command {
    /// Amplitude of every undulating oscillator, rad.
    Amplitude(f64),
    /// Beat frequency, Hz.
    Frequency(f64),
    /// Phase lag ξ between neighbouring oscillators, rad.
    PhaseLag(f64),
    /// Bias of every oscillator that holds the bias, rad.
    Bias(f64),
    /// Amplitude per oscillator, rad.
    Amplitudes(Vec<f64>),
    /// Bias per oscillator, rad.
    Biases(Vec<f64>),
    /// Joint target angle per channel of a direct gait, rad.
    JointTargets(Vec<f64>),
}

impl Command {
    /// Name of the command, as in messages.
    pub fn name(&self) -> &'static str {
        match self {
            Command::Amplitude(_) => "amplitude",
            Command::Frequency(_) => "frequency",
            Command::PhaseLag(_) => "phase lag",
            Command::Bias(_) => "bias",
            Command::Amplitudes(_) => "amplitudes",
            Command::Biases(_) => "biases",
            Command::JointTargets(_) => "joint targets",
        }
    }
}

/// Why a command was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SteerError {
    /// The gait has no such command.
    #[error("{gait} cannot be steered by {command}")]
    Unsupported {
        /// Gait.
        gait: &'static str,
        /// Command.
        command: &'static str,
    },
    /// A value outside its range.
    #[error("{field} = {value} is out of range ({allowed})")]
    OutOfRange {
        /// What was set (with its unit).
        field: String,
        /// The value refused.
        value: f64,
        /// Allowed range.
        allowed: String,
    },
    /// A vector of the wrong length.
    #[error("{field} has {got} entries, the gait has {expected} channels")]
    WrongLength {
        /// What was set.
        field: &'static str,
        /// Channels.
        expected: usize,
        /// Entries given.
        got: usize,
    },
}

/// One sample of a gait run on its own.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitSample {
    /// Time, s.
    pub t: f64,
    /// Commands per channel.
    pub commands: Vec<JointCommand>,
    /// Internal state.
    pub state: Vec<f64>,
}

/// Run a gait on its own (no body) with classical RK4 at step `dt` (its dynamics are smooth
/// and non-stiff), sampling every step from 0 to `duration`.
pub fn sample(g: &dyn Gait, duration: f64, dt: f64) -> Vec<GaitSample> {
    let n = g.states();
    let mut s = vec![0.0; n];
    g.init(&mut s);
    let steps = (duration / dt).round().max(1.0) as usize;
    let mut out = Vec::with_capacity(steps + 1);
    let mut work = Rk4Work::new(n);
    let mut cmd = vec![JointCommand::default(); g.channels()];
    for k in 0..=steps {
        let t = k as f64 * dt;
        g.commands(t, &s, &mut cmd);
        out.push(GaitSample {
            t,
            commands: cmd.clone(),
            state: s.clone(),
        });
        if k == steps {
            break;
        }
        rk4_step_slice(|t, s, d| g.derivative(t, s, d), t, &mut s, dt, &mut work);
    }
    out
}
