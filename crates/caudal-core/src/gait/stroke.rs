//! The single-angle stroke of chapter 4: `θ₁ = A sin(2π f t) + B` (eq. 4.9), optionally with a
//! push stroke faster than the return (the turning gait of Fig. 4.22: push twice as fast).
//!
//! With speed ratio `r` (push : return), the phase is warped piecewise linearly so that the
//! rising half of the sine (−A → +A, the push) takes `1/(1+r)` of the period and the falling
//! half the rest; `r = 1` is exactly eq. (4.9). Angle and rate stay continuous; the
//! acceleration jumps at the stroke ends when `r ≠ 1`.

use super::{Command, Gait, SteerError};
use crate::multibody::JointCommand;
use std::f64::consts::TAU;

/// One-channel stroke gait.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stroke {
    /// Amplitude `A`, rad.
    pub amplitude: f64,
    /// Frequency `f`, Hz.
    pub frequency: f64,
    /// Bias `B`, rad.
    pub bias: f64,
    /// Push-to-return speed ratio `r` (1: the plain sine of eq. 4.9).
    pub speed_ratio: f64,
    /// Phase at `t = 0`, cycles (continues a previous stroke after a change of frequency).
    pub phase0: f64,
}

impl Stroke {
    /// Angle, rate and acceleration at time `t`.
    pub fn at(&self, t: f64) -> JointCommand {
        let (a, f) = (self.amplitude, self.frequency);
        let p = self.phase0 + f * t;
        if self.speed_ratio == 1.0 {
            let (s, c) = (TAU * p).sin_cos();
            let w = TAU * f;
            return JointCommand {
                angle: a * s + self.bias,
                rate: a * w * c,
                accel: -a * w * w * s,
            };
        }
        let p1 = 1.0 / (1.0 + self.speed_ratio);
        let pp = (p + 0.5 * p1).rem_euclid(1.0);
        let (s, dsdp) = if pp < p1 {
            (-0.25 + 0.5 * pp / p1, 0.5 / p1)
        } else {
            (0.25 + 0.5 * (pp - p1) / (1.0 - p1), 0.5 / (1.0 - p1))
        };
        let (sn, cs) = (TAU * s).sin_cos();
        let w = TAU * f * dsdp;
        JointCommand {
            angle: a * sn + self.bias,
            rate: a * w * cs,
            accel: -a * w * w * sn,
        }
    }
}

impl Gait for Stroke {
    fn channels(&self) -> usize {
        1
    }
    fn states(&self) -> usize {
        0
    }
    fn init(&self, _state: &mut [f64]) {}
    fn derivative(&self, _t: f64, _state: &[f64], _d: &mut [f64]) {}
    fn commands(&self, t: f64, _state: &[f64], out: &mut [JointCommand]) {
        out[0] = self.at(t);
    }
    fn period(&self) -> f64 {
        1.0 / self.frequency
    }
    /// Only the frequency can change, with the phase carried on (`phase0` absorbs the
    /// change); a new amplitude or bias would jump the prescribed joint.
    fn steer(&mut self, t: f64, c: &Command) -> Result<(), SteerError> {
        match c {
            Command::Frequency(f) => {
                if !(f.is_finite() && *f > 0.0) {
                    return Err(SteerError::OutOfRange {
                        field: "frequency_hz".into(),
                        value: *f,
                        allowed: "> 0".into(),
                    });
                }
                self.phase0 += (self.frequency - f) * t;
                self.frequency = *f;
                Ok(())
            }
            _ => Err(SteerError::Unsupported {
                gait: "the stroke gait (its angle would jump)",
                command: c.name(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(r: f64) -> Stroke {
        Stroke {
            amplitude: 0.5,
            frequency: 2.0,
            bias: 0.1,
            speed_ratio: r,
            phase0: 0.0,
        }
    }

    #[test]
    fn a_new_frequency_keeps_the_angle_continuous() {
        let mut g = stroke(2.0);
        let t = 0.37;
        let before = g.at(t);
        g.steer(t, &Command::Frequency(3.1)).unwrap();
        let after = g.at(t);
        assert!((before.angle - after.angle).abs() < 1e-12);
        assert!(g.steer(t, &Command::Bias(0.2)).is_err());
        assert_eq!(g.frequency, 3.1);
    }

    #[test]
    fn unit_ratio_is_eq_4_9() {
        let g = stroke(1.0);
        for k in 0..50 {
            let t = k as f64 * 0.013;
            let c = g.at(t);
            assert!((c.angle - (0.5 * (TAU * 2.0 * t).sin() + 0.1)).abs() < 1e-12);
        }
    }

    #[test]
    fn push_takes_a_third_of_the_period_at_ratio_two_and_rates_integrate_to_angles() {
        let g = stroke(2.0);
        let (n, period) = (30_000, 0.5);
        let dt = period / n as f64;
        let mut rising = 0;
        let mut angle = g.at(0.0).angle;
        for k in 0..n {
            let t = k as f64 * dt;
            let c = g.at(t + 0.5 * dt);
            if c.rate > 0.0 {
                rising += 1;
            }
            angle += c.rate * dt; // midpoint rule
            assert!((angle - g.at(t + dt).angle).abs() < 1e-6, "t = {t}");
        }
        let frac = rising as f64 / n as f64;
        assert!((frac - 1.0 / 3.0).abs() < 1e-3, "push fraction {frac}");
        // Same extremes as the sine.
        let mx = (0..1000)
            .map(|k| g.at(k as f64 * 5e-4).angle)
            .fold(f64::MIN, f64::max);
        assert!((mx - 0.6).abs() < 1e-5);
    }
}
