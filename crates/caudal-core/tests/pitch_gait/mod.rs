//! A joint pitched sinusoidally on gait channel 0, `θ = A sin 2πft`: the prescribed motion of
//! the rig tests of a pitching plate (trailing edge, vortex fin).

use caudal_core::{Gait, JointCommand};
use std::f64::consts::TAU;

/// Pitch of amplitude `amplitude` (rad) at `frequency` (Hz).
pub struct Pitch {
    pub amplitude: f64,
    pub frequency: f64,
}

impl Gait for Pitch {
    fn channels(&self) -> usize {
        1
    }
    fn states(&self) -> usize {
        0
    }
    fn init(&self, _s: &mut [f64]) {}
    fn derivative(&self, _t: f64, _s: &[f64], _d: &mut [f64]) {}
    fn commands(&self, t: f64, _s: &[f64], out: &mut [JointCommand]) {
        let w = TAU * self.frequency;
        let (s, c) = (w * t).sin_cos();
        out[0] = JointCommand {
            angle: self.amplitude * s,
            rate: self.amplitude * w * c,
            accel: -self.amplitude * w * w * s,
        };
    }
    fn period(&self) -> f64 {
        1.0 / self.frequency
    }
}
