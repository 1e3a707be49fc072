//! The travelling-wave body curve of eqs. (2.1)–(2.3), fitted by a chain of rigid links.
//!
//! The body midline is `y(x, t) = (c₁ x + c₂ x²) sin(k x − ω t)`, with `x` measured backwards
//! from the first undulating joint (so the wave runs towards the tail; the thesis writes
//! `+ω t` with its own axis direction). Joint points lie on the curve with chord lengths equal
//! to the link lengths (eq. 2.3); joint angles are differences of successive chord angles.
//! Rates and accelerations come from central differences in time (step `T/2000`), which is
//! well inside the integrator's tolerance for smooth gaits.

use super::Gait;
use crate::multibody::JointCommand;
use std::f64::consts::TAU;

/// Travelling-wave gait.
#[derive(Clone, Debug, PartialEq)]
pub struct TravellingWave {
    /// Linear envelope coefficient `c₁` (dimensionless).
    pub c1: f64,
    /// Quadratic envelope coefficient `c₂`, 1/m.
    pub c2: f64,
    /// Body wave number `k`, rad/m.
    pub k: f64,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Chord (link) lengths from the first undulating joint backwards, m.
    pub links: Vec<f64>,
    /// Ramp-up time (amplitude grows smoothly from 0), s.
    pub ramp: f64,
}

impl TravellingWave {
    fn curve(&self, x: f64, t: f64, env: f64) -> f64 {
        env * (self.c1 * x + self.c2 * x * x) * (self.k * x - TAU * self.frequency * t).sin()
    }

    /// Joint angles at time `t` (eq. 2.3).
    pub fn angles(&self, t: f64, out: &mut [f64]) {
        let env = if self.ramp > 0.0 && t < self.ramp {
            let s = t / self.ramp;
            s * s * (3.0 - 2.0 * s)
        } else {
            1.0
        };
        let (mut x0, mut y0) = (0.0, 0.0);
        let mut prev = 0.0;
        for (j, &l) in self.links.iter().enumerate() {
            // Find x1 > x0 with |(x1, y(x1)) − (x0, y0)| = l by bisection on [x0, x0 + l].
            let f = |x: f64| {
                let dy = self.curve(x, t, env) - y0;
                (x - x0).powi(2) + dy * dy - l * l
            };
            let (mut lo, mut hi) = (x0, x0 + l);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if f(mid) > 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let x1 = 0.5 * (lo + hi);
            let y1 = self.curve(x1, t, env);
            // Chord angle measured so that positive y bends to the left of a fish swimming +x.
            let phi = (-(y1 - y0)).atan2(x1 - x0);
            out[j] = phi - prev;
            prev = phi;
            x0 = x1;
            y0 = y1;
        }
    }
}

const MAX_LINKS: usize = 32;

impl Gait for TravellingWave {
    fn channels(&self) -> usize {
        self.links.len()
    }
    fn states(&self) -> usize {
        0
    }
    fn init(&self, _s: &mut [f64]) {}
    fn derivative(&self, _t: f64, _s: &[f64], _d: &mut [f64]) {}
    fn commands(&self, t: f64, _s: &[f64], out: &mut [JointCommand]) {
        let n = self.links.len();
        let h = self.period() / 2000.0;
        let (mut a, mut b, mut c) = ([0.0; MAX_LINKS], [0.0; MAX_LINKS], [0.0; MAX_LINKS]);
        self.angles(t - h, &mut a[..n]);
        self.angles(t, &mut b[..n]);
        self.angles(t + h, &mut c[..n]);
        for i in 0..n {
            out[i] = JointCommand {
                angle: b[i],
                rate: (c[i] - a[i]) / (2.0 * h),
                accel: (c[i] - 2.0 * b[i] + a[i]) / (h * h),
            };
        }
    }
    fn period(&self) -> f64 {
        1.0 / self.frequency
    }
}
