//! Swimming metrics from a [`Trajectory`], the same for simulated and measured data.
//!
//! **Steady rule.** Cycle speeds `U_k = |P(kT) − P((k−1)T)| / T` are taken over complete
//! periods. The averaging window is the last quarter of the complete periods (at least one,
//! and never the first period). The run counts as steady when the cycle speeds of the window
//! and of the period just before it spread by less than 2 % of their mean (or by less than
//! 1 mm/s); a run with a single complete period is never steady.

use crate::sim::Trajectory;

/// Summary of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Mean swimming speed over the window, m/s.
    pub speed: f64,
    /// Mean actuator power (eq. 3.26), W.
    pub mean_power: f64,
    /// Mean electrical power through the servo model, W.
    pub electrical_power: f64,
    /// CoT from actuator power, P/(m g U) (eq. 3.24), dimensionless.
    pub cot: Option<f64>,
    /// CoT from actuator power, P/(m U) (eq. 4.35), J/(m·kg).
    pub cot_specific: Option<f64>,
    /// CoT from electrical power, P/(m g U).
    pub cot_electrical: Option<f64>,
    /// CoT from electrical power, P/(m U), J/(m·kg).
    pub cot_electrical_specific: Option<f64>,
    /// Stride length V/f, m.
    pub stride_length: f64,
    /// Stride length in body lengths per cycle.
    pub stride_length_bl: f64,
    /// Speed in body lengths per second.
    pub speed_bl_s: f64,
    /// Mean yaw rate, rad/s (positive: turning left, counter-clockwise).
    pub yaw_rate: f64,
    /// Turning radius U/|ω|, m (`None` when swimming straight).
    pub turning_radius: Option<f64>,
    /// Fin-tip lateral amplitude in the head frame (half peak-to-peak), m.
    pub fin_tip_amplitude: f64,
    /// Mean thrust on the rig (clamped mode), N.
    pub thrust: Option<f64>,
    /// Whether the window met the steady rule.
    pub steady: bool,
    /// Periods averaged.
    pub cycles_averaged: usize,
    /// Window start and end, s.
    pub window: (f64, f64),
}

/// Robot constants the metrics need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricInputs {
    /// Robot mass, kg.
    pub mass: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Body length, m.
    pub body_length: f64,
    /// Whether thrust (clamped mode) is meaningful.
    pub clamped: bool,
}

/// Turning below this yaw rate counts as straight, rad/s.
pub const STRAIGHT_YAW_RATE: f64 = 1e-4;

/// Compute the summary; `None` when the run is shorter than one period.
pub fn summarize(tr: &Trajectory, inp: &MetricInputs) -> Option<Summary> {
    let spc = tr.samples_per_cycle;
    let n = tr.t.len();
    if spc == 0 || n < spc + 1 {
        return None;
    }
    let cycles = (n - 1) / spc;
    let win = (cycles / 4).max(1).min(cycles.saturating_sub(1).max(1));
    let k0 = (cycles - win) * spc;
    let k1 = cycles * spc;
    let dur = tr.t[k1] - tr.t[k0];
    let mut speeds = Vec::with_capacity(win);
    for c in (cycles - win)..cycles {
        let (a, b) = (c * spc, (c + 1) * spc);
        let d = ((tr.x[b] - tr.x[a]).powi(2) + (tr.y[b] - tr.y[a]).powi(2)).sqrt();
        speeds.push(d / tr.period);
    }
    let speed = speeds.iter().sum::<f64>() / win as f64;
    let (lo, hi) = speeds
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &s| {
            (l.min(s), h.max(s))
        });
    let steady = hi - lo <= (0.02 * speed).max(1e-3);
    let qd = |i: usize| (tr.quad[k1][i] - tr.quad[k0][i]) / dur;
    let mean_power = qd(0);
    let electrical_power = qd(1);
    let thrust = if inp.clamped { Some(qd(2)) } else { None };
    let yaw_rate = (tr.yaw[k1] - tr.yaw[k0]) / dur;
    let turning_radius = if yaw_rate.abs() > STRAIGHT_YAW_RATE && !inp.clamped {
        Some(speed / yaw_rate.abs())
    } else {
        None
    };
    let (tl, th) = tr.tip_lateral[k0..=k1]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &s| {
            (l.min(s), h.max(s))
        });
    let f = 1.0 / tr.period;
    let cot_of = |p: f64, g: f64| {
        if speed > 1e-9 && !inp.clamped {
            Some(p / (inp.mass * g * speed))
        } else {
            None
        }
    };
    Some(Summary {
        speed,
        mean_power,
        electrical_power,
        cot: cot_of(mean_power, inp.gravity),  // eq. (3.24)
        cot_specific: cot_of(mean_power, 1.0), // eq. (4.35)
        cot_electrical: cot_of(electrical_power, inp.gravity),
        cot_electrical_specific: cot_of(electrical_power, 1.0),
        stride_length: speed / f,
        stride_length_bl: speed / f / inp.body_length,
        speed_bl_s: speed / inp.body_length,
        yaw_rate,
        turning_radius,
        fin_tip_amplitude: 0.5 * (th - tl),
        thrust,
        steady,
        cycles_averaged: win,
        window: (tr.t[k0], tr.t[k1]),
    })
}
