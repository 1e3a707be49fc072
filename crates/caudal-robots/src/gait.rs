//! Gait settings as they appear in robot files and on the command line (degrees at the edge,
//! radians inside).

use crate::error::{check_positive, check_range, RobotError};
use serde::Deserialize;

/// Which gait source drives the joints.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum GaitKind {
    /// The CPG of eq. (3.1).
    #[default]
    Cpg,
    /// The travelling wave of eqs. (2.1)–(2.3).
    Wave,
    /// One driven angle `θ₁ = A sin(2π f t) + B` (eq. 4.9), optionally with a push stroke
    /// faster than the return (`stroke_ratio`, Fig. 4.22).
    Stroke,
    /// Spine end on the monostable arc of eqs. (5.5)–(5.6) (`gamma_m`).
    Monostable,
    /// Spine end on the bistable path of eqs. (5.19)–(5.20) (`delta_l_m`).
    Bistable,
    /// Joint targets set between steps by a controller (the steppable engine's
    /// `Command::JointTargets`), followed through a critically damped filter of gain
    /// `lambda_bias_per_s`; the bias joint starts at `bias_deg`, the others at 0;
    /// `frequency_hz` sets the sample grid (chain robots).
    Direct,
}

/// Gait parameters.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GaitSpec {
    /// Gait source.
    pub kind: GaitKind,
    /// Joint amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Beat frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase lag between neighbouring joints ξ, degrees.
    pub phase_lag_deg: f64,
    /// Tail bias B (held by the bias joint), degrees.
    pub bias_deg: f64,
    /// CPG coupling weight Cᵢⱼ, 1/s.
    pub coupling_per_s: f64,
    /// CPG amplitude filter gain λ₁, 1/s.
    pub lambda_amplitude_per_s: f64,
    /// CPG bias filter gain λ₂, 1/s.
    pub lambda_bias_per_s: f64,
    /// Travelling wave: linear envelope c₁.
    pub wave_c1: f64,
    /// Travelling wave: quadratic envelope c₂, 1/m.
    pub wave_c2_per_m: f64,
    /// Travelling wave: wave number k, rad/m.
    pub wave_number_rad_m: f64,
    /// Travelling wave: ramp-up time, s.
    pub wave_ramp_s: f64,
    /// Stroke gait: push-to-return speed ratio (1: plain sine; 2: push twice as fast).
    pub stroke_ratio: f64,
    /// Monostable arc: distance γ from the spine start to the arc centre, m (eq. 5.5).
    pub gamma_m: f64,
    /// Bistable mode: precompression ΔL of the spine, m (eq. 5.25).
    pub delta_l_m: f64,
    /// Spine gaits: time over which the precompression and the amplitude ramp up, s.
    pub ramp_s: f64,
    /// Bistable mode: how far the chord swings past the snap angle of the buckled spine
    /// (fraction; 0.05 = 5 % beyond the fold of the small-slope model).
    pub snap_overshoot: f64,
}

impl Default for GaitSpec {
    fn default() -> Self {
        Self {
            kind: GaitKind::Cpg,
            amplitude_deg: 30.0,
            frequency_hz: 1.7,
            phase_lag_deg: 90.0,
            bias_deg: 0.0,
            coupling_per_s: 10.0,
            lambda_amplitude_per_s: 10.0,
            lambda_bias_per_s: 10.0,
            wave_c1: 0.1,
            wave_c2_per_m: 1.0,
            wave_number_rad_m: 10.0,
            wave_ramp_s: 0.5,
            stroke_ratio: 1.0,
            gamma_m: 0.02,
            delta_l_m: 0.01,
            ramp_s: 1.0,
            snap_overshoot: 0.05,
        }
    }
}

impl GaitSpec {
    /// Check ranges; `prefix` names the table in messages.
    pub fn validate(&self, prefix: &str) -> Result<(), RobotError> {
        let f = |n: &str| format!("{prefix}.{n}");
        check_range(&f("amplitude_deg"), self.amplitude_deg, 0.0, 90.0)?;
        check_positive(&f("frequency_hz"), self.frequency_hz, 50.0)?;
        check_range(&f("phase_lag_deg"), self.phase_lag_deg, -360.0, 360.0)?;
        check_range(&f("bias_deg"), self.bias_deg, -180.0, 180.0)?;
        check_range(&f("coupling_per_s"), self.coupling_per_s, 0.0, 1e4)?;
        check_positive(
            &f("lambda_amplitude_per_s"),
            self.lambda_amplitude_per_s,
            1e4,
        )?;
        check_positive(&f("lambda_bias_per_s"), self.lambda_bias_per_s, 1e4)?;
        check_range(&f("wave_c1"), self.wave_c1, -10.0, 10.0)?;
        check_range(&f("wave_c2_per_m"), self.wave_c2_per_m, -100.0, 100.0)?;
        check_range(&f("wave_number_rad_m"), self.wave_number_rad_m, -1e3, 1e3)?;
        check_range(&f("wave_ramp_s"), self.wave_ramp_s, 0.0, 100.0)?;
        check_range(&f("stroke_ratio"), self.stroke_ratio, 0.1, 10.0)?;
        check_range(&f("gamma_m"), self.gamma_m, 0.0, 10.0)?;
        check_range(&f("delta_l_m"), self.delta_l_m, 0.0, 10.0)?;
        check_range(&f("ramp_s"), self.ramp_s, 0.0, 100.0)?;
        check_range(&f("snap_overshoot"), self.snap_overshoot, -0.5, 1.0)?;
        Ok(())
    }
}
