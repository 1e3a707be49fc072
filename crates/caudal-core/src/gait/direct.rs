//! A direct-command gait: each channel follows a joint target set between steps (a
//! controller, a joystick, a learning agent) through a critically damped second-order filter,
//! the same as the CPG's bias filter of eq. (3.1): `θ̈ = λ(λ/4 (θ* − θ) − θ̇)`, so angle and
//! rate stay continuous whatever the targets do.

use super::{Command, Gait, SteerError};
use crate::multibody::JointCommand;

/// Joint targets through a critically damped filter. State per channel: `[θ, θ̇]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Direct {
    targets: Vec<f64>,
    initial: Vec<f64>,
    lambda: f64,
    period: f64,
    reach: Vec<f64>,
}

impl Direct {
    /// Channels starting at rest at `initial` (rad) with those as targets, filter gain
    /// `lambda` (1/s; the step response settles in about 8/λ), and the nominal `period` (s)
    /// that sets the sample grid and cycle averages.
    pub fn new(initial: Vec<f64>, lambda: f64, period: f64) -> Self {
        let n = initial.len();
        Self {
            targets: initial.clone(),
            initial,
            lambda,
            period,
            reach: vec![f64::INFINITY; n],
        }
    }
    /// Largest |target| per channel (the joints' ranges), rad.
    pub fn with_limits(mut self, reach: Vec<f64>) -> Self {
        if reach.len() == self.targets.len() {
            self.reach = reach;
        }
        self
    }
    /// Targets now, rad.
    pub fn targets(&self) -> &[f64] {
        &self.targets
    }
}

impl Gait for Direct {
    fn channels(&self) -> usize {
        self.targets.len()
    }
    fn states(&self) -> usize {
        2 * self.targets.len()
    }
    fn init(&self, s: &mut [f64]) {
        for (i, &a) in self.initial.iter().enumerate() {
            s[2 * i] = a;
            s[2 * i + 1] = 0.0;
        }
    }
    fn derivative(&self, t: f64, s: &[f64], d: &mut [f64]) {
        let mut out = [JointCommand::default(); super::cpg::MAX_OSCILLATORS];
        let n = self.targets.len().min(out.len());
        self.evaluate(t, s, &mut out[..n], d);
    }
    fn commands(&self, t: f64, s: &[f64], out: &mut [JointCommand]) {
        let mut d = [0.0; 2 * super::cpg::MAX_OSCILLATORS];
        let n = self.targets.len().min(super::cpg::MAX_OSCILLATORS);
        self.evaluate(t, s, out, &mut d[..2 * n]);
    }
    fn period(&self) -> f64 {
        self.period
    }
    fn evaluate(&self, _t: f64, s: &[f64], out: &mut [JointCommand], d: &mut [f64]) {
        let l = self.lambda;
        for (i, o) in out.iter_mut().enumerate() {
            let (th, thd) = (s[2 * i], s[2 * i + 1]);
            let thdd = l * (l / 4.0 * (self.targets[i] - th) - thd);
            d[2 * i] = thd;
            d[2 * i + 1] = thdd;
            *o = JointCommand {
                angle: th,
                rate: thd,
                accel: thdd,
            };
        }
    }
    fn steer(&mut self, _t: f64, c: &Command) -> Result<(), SteerError> {
        let Command::JointTargets(v) = c else {
            return Err(SteerError::Unsupported {
                gait: "the direct gait",
                command: c.name(),
            });
        };
        if v.len() != self.targets.len() {
            return Err(SteerError::WrongLength {
                field: "joint targets",
                expected: self.targets.len(),
                got: v.len(),
            });
        }
        for (i, (&x, &r)) in v.iter().zip(&self.reach).enumerate() {
            if !x.is_finite() || x.abs() > r + 1e-12 {
                return Err(SteerError::OutOfRange {
                    field: format!("target of joint {}, degrees", i + 1),
                    value: x.to_degrees(),
                    allowed: format!("within ±{:.1}° (the joint's range)", r.to_degrees()),
                });
            }
        }
        self.targets.copy_from_slice(v);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::sample;

    /// The filter settles on a new target without overshoot (critically damped), with
    /// continuous angle and rate, and the rate integrates to the angle.
    #[test]
    fn a_target_is_reached_without_overshoot() {
        let mut g = Direct::new(vec![0.0, 0.1], 20.0, 0.5);
        g.steer(0.0, &Command::JointTargets(vec![0.5, -0.2]))
            .unwrap();
        let s = sample(&g, 2.0, 1e-3);
        let mut peak: f64 = 0.0;
        for w in s.windows(2) {
            peak = peak.max(w[1].commands[0].angle);
            let mid = 0.5 * (w[0].commands[0].rate + w[1].commands[0].rate);
            let da = w[1].commands[0].angle - w[0].commands[0].angle;
            assert!((da - mid * 1e-3).abs() < 1e-6);
        }
        let last = &s.last().unwrap().commands;
        assert!((last[0].angle - 0.5).abs() < 1e-6 && (last[1].angle + 0.2).abs() < 1e-6);
        assert!(peak <= 0.5 + 1e-12, "overshoot to {peak}");
    }

    #[test]
    fn targets_out_of_range_or_of_the_wrong_length_change_nothing() {
        let mut g = Direct::new(vec![0.0], 20.0, 0.5).with_limits(vec![1.0]);
        assert!(matches!(
            g.steer(0.0, &Command::JointTargets(vec![1.5])),
            Err(SteerError::OutOfRange { .. })
        ));
        assert!(matches!(
            g.steer(0.0, &Command::JointTargets(vec![0.1, 0.2])),
            Err(SteerError::WrongLength { .. })
        ));
        assert!(g.steer(0.0, &Command::Amplitude(0.1)).is_err());
        assert_eq!(g.targets(), &[0.0]);
    }
}
