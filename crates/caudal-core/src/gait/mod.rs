//! Gaits: sources of joint commands (angle, rate, acceleration) for the prescribed joints. A
//! gait may carry its own state (the CPG's oscillators), integrated together with the body.

pub mod cpg;
pub mod spine;
pub mod stroke;
pub mod wave;

pub use cpg::{Cpg, CpgParams};
pub use spine::{ServoSpine, SpineDrive, SpineMode};
pub use stroke::Stroke;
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
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut tmp = vec![0.0; n];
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
        g.derivative(t, &s, &mut k1);
        for i in 0..n {
            tmp[i] = s[i] + 0.5 * dt * k1[i];
        }
        g.derivative(t + 0.5 * dt, &tmp, &mut k2);
        for i in 0..n {
            tmp[i] = s[i] + 0.5 * dt * k2[i];
        }
        g.derivative(t + 0.5 * dt, &tmp, &mut k3);
        for i in 0..n {
            tmp[i] = s[i] + dt * k3[i];
        }
        g.derivative(t + dt, &tmp, &mut k4);
        for i in 0..n {
            s[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    out
}
