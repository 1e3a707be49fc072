//! The central pattern generator of eq. (3.1): a chain of phase oscillators with nearest-
//! neighbour coupling, and critically damped second-order filters for amplitude and bias:
//!
//! γ̇ᵢ = 2π fᵢ + Σⱼ Cᵢⱼ aⱼ sin(γⱼ − γᵢ − Γᵢⱼ),
//! äᵢ = λ₁(λ₁/4 (Aᵢ − aᵢ) − ȧᵢ),  b̈ᵢ = λ₂(λ₂/4 (Bᵢ − bᵢ) − ḃᵢ),  θᵢ = bᵢ + aᵢ sin γᵢ.
//!
//! Phase biases follow a posterior lag: Γᵢ,ᵢ₊₁ = −ξ, Γᵢ₊₁,ᵢ = +ξ, so joint i+1 lags joint i by ξ.
//! Amplitudes are in radians, so the coupling term `Cᵢⱼ aⱼ` is in rad/s per rad.

use super::{Command, Gait, SteerError};
use crate::multibody::JointCommand;
use std::f64::consts::TAU;

/// Targets and gains of one CPG.
#[derive(Clone, Debug, PartialEq)]
pub struct CpgParams {
    /// Target frequency of every oscillator, Hz.
    pub frequency: f64,
    /// Target amplitude per oscillator, rad.
    pub amplitude: Vec<f64>,
    /// Target bias per oscillator, rad.
    pub bias: Vec<f64>,
    /// Phase lag between neighbours ξ, rad.
    pub phase_lag: f64,
    /// Coupling weight Cᵢⱼ between neighbours, 1/s.
    pub coupling: f64,
    /// Amplitude filter gain λ₁, 1/s.
    pub lambda_amplitude: f64,
    /// Bias filter gain λ₂, 1/s.
    pub lambda_bias: f64,
}

/// The CPG of eq. (3.1). State per oscillator: `[γ, a, ȧ, b, ḃ]`.
#[derive(Clone, Debug)]
pub struct Cpg {
    p: CpgParams,
    /// Initial phases; default: already at the locked pattern.
    initial_phase: Vec<f64>,
    /// Initial amplitudes and biases; default zero (a smooth start).
    initial_ab: Vec<(f64, f64)>,
    /// Which oscillators a [`Command::Amplitude`] / [`Command::Bias`] sets.
    amplitude_role: Vec<bool>,
    bias_role: Vec<bool>,
    /// Largest |bias| + amplitude per oscillator (its joint's range), rad.
    reach: Vec<f64>,
    /// Highest frequency a command may set, Hz.
    max_frequency: f64,
}

impl Cpg {
    /// A CPG starting at rest (zero amplitude and bias) with phases on the locked pattern.
    pub fn new(p: CpgParams) -> Self {
        let n = p.amplitude.len();
        let initial_phase = (0..n).map(|i| -(i as f64) * p.phase_lag).collect();
        Self {
            initial_ab: vec![(0.0, 0.0); n],
            initial_phase,
            amplitude_role: vec![true; n],
            bias_role: vec![true; n],
            reach: vec![f64::INFINITY; n],
            max_frequency: f64::INFINITY,
            p,
        }
    }
    /// Which oscillators undulate (take [`Command::Amplitude`]) and which hold the bias (take
    /// [`Command::Bias`]); default: all of both.
    pub fn with_roles(mut self, amplitude: Vec<bool>, bias: Vec<bool>) -> Self {
        let n = self.n();
        if amplitude.len() == n && bias.len() == n {
            self.amplitude_role = amplitude;
            self.bias_role = bias;
        }
        self
    }
    /// Limits a command must respect: `|bias| + amplitude ≤ reach[i]` per joint (rad) and
    /// `frequency ≤ max_frequency` (Hz); default: none.
    pub fn with_limits(mut self, reach: Vec<f64>, max_frequency: f64) -> Self {
        if reach.len() == self.n() {
            self.reach = reach;
        }
        self.max_frequency = max_frequency;
        self
    }
    /// Start from the given phases (e.g. random, to test locking).
    pub fn with_initial_phases(mut self, phases: Vec<f64>) -> Self {
        self.initial_phase = phases;
        self
    }
    /// Start with the filters already at their targets (no ramp-up).
    pub fn started(mut self) -> Self {
        self.initial_ab = self
            .p
            .amplitude
            .iter()
            .zip(&self.p.bias)
            .map(|(&a, &b)| (a, b))
            .collect();
        self
    }
    /// Parameters.
    pub fn params(&self) -> &CpgParams {
        &self.p
    }
    fn n(&self) -> usize {
        self.p.amplitude.len()
    }
    /// Phase bias Γᵢⱼ for neighbours.
    fn gamma_bias(&self, i: usize, j: usize) -> f64 {
        if j == i + 1 {
            -self.p.phase_lag
        } else {
            self.p.phase_lag
        }
    }
    /// Phase rates γ̇ and their derivatives γ̈ into the given buffers.
    fn phase_rates(&self, s: &[f64], rate: &mut [f64], rate_d: Option<&mut [f64]>) {
        let n = self.n();
        let w = TAU * self.p.frequency;
        for i in 0..n {
            let gi = s[5 * i];
            let mut r = w;
            for j in [i.wrapping_sub(1), i + 1] {
                if j < n {
                    let d = s[5 * j] - gi - self.gamma_bias(i, j);
                    r += self.p.coupling * s[5 * j + 1] * d.sin();
                }
            }
            rate[i] = r;
        }
        if let Some(rd) = rate_d {
            for i in 0..n {
                let gi = s[5 * i];
                let mut r = 0.0;
                for j in [i.wrapping_sub(1), i + 1] {
                    if j < n {
                        let d = s[5 * j] - gi - self.gamma_bias(i, j);
                        r += self.p.coupling
                            * (s[5 * j + 2] * d.sin()
                                + s[5 * j + 1] * d.cos() * (rate[j] - rate[i]));
                    }
                }
                rd[i] = r;
            }
        }
    }
}

/// Most oscillators a CPG may have (stack buffers).
pub const MAX_OSCILLATORS: usize = 32;

impl Gait for Cpg {
    fn channels(&self) -> usize {
        self.n()
    }
    fn states(&self) -> usize {
        5 * self.n()
    }
    fn init(&self, s: &mut [f64]) {
        for i in 0..self.n() {
            let (a, b) = self.initial_ab[i];
            s[5 * i..5 * i + 5].copy_from_slice(&[self.initial_phase[i], a, 0.0, b, 0.0]);
        }
    }
    fn derivative(&self, t: f64, s: &[f64], d: &mut [f64]) {
        let mut out = [JointCommand::default(); MAX_OSCILLATORS];
        self.evaluate(t, s, &mut out[..self.n()], d);
    }
    fn commands(&self, t: f64, s: &[f64], out: &mut [JointCommand]) {
        let mut d = [0.0; 5 * MAX_OSCILLATORS];
        self.evaluate(t, s, out, &mut d[..5 * self.n()]);
    }
    fn period(&self) -> f64 {
        1.0 / self.p.frequency
    }
    fn steer(&mut self, _t: f64, c: &Command) -> Result<(), SteerError> {
        let n = self.n();
        let mut amplitude = self.p.amplitude.clone();
        let mut bias = self.p.bias.clone();
        let mut p = self.p.clone();
        let per_joint = |field: &'static str, v: &[f64]| {
            if v.len() == n {
                Ok(())
            } else {
                Err(SteerError::WrongLength {
                    field,
                    expected: n,
                    got: v.len(),
                })
            }
        };
        match c {
            Command::Amplitude(a) => {
                for i in 0..n {
                    if self.amplitude_role[i] {
                        amplitude[i] = *a;
                    }
                }
            }
            Command::Bias(b) => {
                for i in 0..n {
                    if self.bias_role[i] {
                        bias[i] = *b;
                    }
                }
            }
            Command::Amplitudes(v) => {
                per_joint("amplitudes", v)?;
                amplitude.copy_from_slice(v);
            }
            Command::Biases(v) => {
                per_joint("biases", v)?;
                bias.copy_from_slice(v);
            }
            Command::Frequency(f) => {
                if !(f.is_finite() && *f > 0.0 && *f <= self.max_frequency) {
                    return Err(SteerError::OutOfRange {
                        field: "frequency_hz".into(),
                        value: *f,
                        allowed: format!("0 < f ≤ {} Hz", self.max_frequency),
                    });
                }
                p.frequency = *f;
            }
            Command::PhaseLag(x) => {
                if !(x.is_finite() && x.abs() <= TAU) {
                    return Err(SteerError::OutOfRange {
                        field: "phase_lag_deg".into(),
                        value: x.to_degrees(),
                        allowed: "−360° … 360°".into(),
                    });
                }
                p.phase_lag = *x;
            }
            Command::JointTargets(_) => {
                return Err(SteerError::Unsupported {
                    gait: "the CPG",
                    command: c.name(),
                })
            }
        }
        for i in 0..n {
            let (a, b) = (amplitude[i], bias[i]);
            if !(a.is_finite() && a >= 0.0) {
                return Err(SteerError::OutOfRange {
                    field: format!("amplitude_deg of joint {}", i + 1),
                    value: a.to_degrees(),
                    allowed: "≥ 0".into(),
                });
            }
            if !b.is_finite() || a + b.abs() > self.reach[i] + 1e-12 {
                return Err(SteerError::OutOfRange {
                    field: format!("|bias| + amplitude of joint {}, degrees", i + 1),
                    value: (a + b.abs()).to_degrees(),
                    allowed: format!("≤ {:.1}° (the joint's range)", self.reach[i].to_degrees()),
                });
            }
        }
        p.amplitude = amplitude;
        p.bias = bias;
        self.p = p;
        Ok(())
    }
    fn evaluate(&self, _t: f64, s: &[f64], out: &mut [JointCommand], d: &mut [f64]) {
        let n = self.n();
        let mut rate = [0.0; MAX_OSCILLATORS];
        let mut rate_d = [0.0; MAX_OSCILLATORS];
        self.phase_rates(s, &mut rate[..n], Some(&mut rate_d[..n]));
        let (l1, l2) = (self.p.lambda_amplitude, self.p.lambda_bias);
        for i in 0..n {
            let (g, a, ad, b, bd) = (
                s[5 * i],
                s[5 * i + 1],
                s[5 * i + 2],
                s[5 * i + 3],
                s[5 * i + 4],
            );
            let add = l1 * (l1 / 4.0 * (self.p.amplitude[i] - a) - ad);
            let bdd = l2 * (l2 / 4.0 * (self.p.bias[i] - b) - bd);
            d[5 * i..5 * i + 5].copy_from_slice(&[rate[i], ad, add, bd, bdd]);
            let (sg, cg) = g.sin_cos();
            let (gd, gdd) = (rate[i], rate_d[i]);
            out[i] = JointCommand {
                angle: b + a * sg,
                rate: bd + ad * sg + a * cg * gd,
                accel: bdd + add * sg + 2.0 * ad * cg * gd - a * sg * gd * gd + a * cg * gdd,
            };
        }
    }
}
