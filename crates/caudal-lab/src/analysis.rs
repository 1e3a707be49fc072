//! Robust swimming metrics from noisy, gappy pool recordings (thesis Secs. 3.3, 4.3, 5.3).
//!
//! [`analyze`] reduces a motion-capture take, a load-cell log and a power log (any subset) to
//! [`Metrics`]: beat frequency, speed, yaw rate, turning radius, fin-tip amplitude, thrust,
//! electrical power, both cost-of-transport forms and stride length, each an [`Estimate`] with
//! an uncertainty. [`combine_runs`] merges repeated runs of one condition. The time-series
//! helpers ([`filtered_velocity`], [`fin_tip_lateral`], [`circle_fit`], [`detect_cycles`]) are
//! public so that measured and simulated series can be overlaid.
//!
//! # Method
//!
//! **Gaps.** A pose sample counts when its time, `x`, `y` and (if the body has any yaw at all)
//! yaw are finite. Yaw is unwrapped over the valid samples first. A dropout is bridged by linear
//! interpolation when the time between the valid samples on either side is at most
//! [`AnalysisSettings::max_gap_s`] (default 0.1 s); a longer dropout splits the data into
//! segments, and nothing that needs samples inside it (a cycle, a window average) is computed
//! across it: the cycles it touches are dropped. Force and power logs are bridged the same way,
//! with the limit raised to 2.5 of their median sample interval so that one lost sample of a
//! slow log is not a split. A body without yaw uses its course (direction of the filtered
//! velocity) wherever the heading is needed.
//!
//! **Filtered velocity** ([`filtered_velocity`]): per segment, `x`, `y` and unwrapped yaw are
//! low-passed by a second-order Butterworth filter run forward and backward (zero phase,
//! magnitude `1/(1+(f/f_c)⁴)`, ends padded by odd reflection over three cutoff periods), then
//! differentiated by central differences on the time stamps. The cutoff is
//! [`AnalysisSettings::cutoff_hz`], else 3 × the beat frequency (given, or detected from the
//! yaw wobble), else 5 Hz; never above 0.4 of the sample rate. Three times the beat keeps the
//! surge at 2f and the wobble, and removes most of the millimetre noise.
//!
//! **Cycles** ([`detect_cycles`]): from the fin tip's lateral offset in the body frame
//! ([`fin_tip_lateral`]) when a fin-tip marker exists, else from the head's heading (yaw, or
//! course), whose wobble oscillates at the beat frequency. Without a given frequency a cycle
//! runs from one up-crossing of the detrended, smoothed signal to the next (hysteresis against
//! noise; see [`detect_cycles`] for the thresholds); with
//! [`AnalysisSettings::frequency_hz`] the data are tiled with windows of exactly `1/f`. At
//! least 2 cycles are needed, else [`LabError::Insufficient`] for `frequency_hz`.
//!
//! **Frequency** = 1 / mean period over the steady cycles; the uncertainty of the mean period
//! (rule below) is propagated, `u_f = u_T / T̄²`. A given frequency is reported as given, with
//! zero uncertainty (and a note if the detected one disagrees by more than 5 %).
//!
//! **Speed per cycle** is measured on the cycle-averaged path `p̄(t)`, the average of the head
//! position over the window of exactly one beat period centred on `t` (an exact integral of the
//! linearly interpolated track, so the yaw wobble, the lateral head oscillation and the surge at
//! 2f cancel). The speed of a cycle is the path length of `p̄` over the cycle (sampled at the
//! track's time stamps) divided by the period. On a curve, averaging over the arc `φ = ωT`
//! shrinks the path by `sinc(φ/2) = sin(φ/2)/(φ/2)`, so the speed is divided by it (ω the
//! cycle's yaw rate). Fewer than 2 cycles with a speed give [`LabError::Insufficient`] for
//! `speed_m_s`.
//!
//! **Steady window.** The steady part starts at the first cycle from which *every* later cycle
//! speed lies within `max(5 % of their mean, 3 σ)` of their mean, σ being the cycle-to-cycle noise
//! of the last half of the cycles (at least 3) from second differences, `σ² = Σ (v_{k+1} − 2v_k +
//! v_{k−1})² / 6(n−2)`, which a linear drift does not inflate; and at least 3 cycles remain; it
//! runs to the end of the last cycle with a speed. All motion metrics use the cycles inside it
//! ([`Metrics::cycles`] counts them). If no such cycle exists the whole record is used,
//! `steady_from_s`/`steady_to_s` stay `None` and a note says so.
//!
//! **Yaw rate per cycle** = change of the cycle-averaged (one-period window) unwrapped yaw over
//! the cycle / period, which removes the wobble (a line fit over one cycle would not).
//!
//! **Turning radius.** The swimming counts as *straight* — `turning_radius_m = None`, with a
//! note — when `|yaw rate| < 3 ×` its uncertainty, or when the radius exceeds 100 body lengths
//! ([`AnalysisSettings::body_length_m`], else 0.3 m, i.e. 30 m). Otherwise [`circle_fit`] is
//! fitted to `p̄` over the steady window and divided by the same `sinc(ωT/2)`; if the steady
//! window covers less than 90° of arc the fit is ill-posed and the kinematic radius
//! `mean(U_k/|ω_k|)` is reported instead (with a note). The uncertainty is the larger of the
//! uncertainty of the per-cycle `U_k/|ω_k|` (rule below) and the difference between the fitted
//! and the kinematic radius.
//!
//! **Fin-tip amplitude** per cycle = half the peak-to-peak of [`fin_tip_lateral`] over the cycle,
//! taken on its least-squares fit by a 3-harmonic Fourier series at the cycle's period plus a
//! linear drift (the drift left out of the peak-to-peak). The raw samples' peak-to-peak would be
//! biased upward by about two noise σ, and a low-pass would attenuate the beat (by 1.2 % at a
//! cutoff of 3f); the fit does neither, and keeps the odd harmonics of a symmetric beat. The
//! fin-tip marker is [`AnalysisSettings::fin_marker`], or else the marker whose mean position along
//! the body axis lies farthest behind the body, provided it is at least `max(2 cm, 0.1 body
//! length)` behind and present in at least 20 % of the body's frames; with none, there is no
//! amplitude and the cycles come from the heading (a note says so).
//!
//! **Thrust and power** are analysed on their own logs and time bases (never assumed to share
//! the tracking's clock). Thrust is `lever_ratio × force`; power is `Σ U·I` over the motors. The
//! per-cycle value is the exact time average (trapezoid of the interpolated log) over one beat
//! cycle: windows of `1/f` with the given or tracked beat frequency, so that a ripple at f or 2f
//! averages out. Without any beat frequency the ripple's own cycles are detected on the log and
//! consecutive pairs are merged: for a symmetric beat the ripple is at 2f, so a pair is one beat;
//! if it were at f, a pair is two beats — a whole number of beats either way. Then the steady
//! rule above picks the window on the per-cycle means (tolerance `max(5 %, 3σ)`).
//!
//! **Derived.** `speed_bl_s = U/L`; `stride_length_m = U/f`; `cot = P/(m g U)` (eq. 3.24) and
//! `cot_j_per_m_kg = P/(m U)` (eq. 4.35). Uncertainties are propagated to first order, in
//! quadrature of relative uncertainties (the inputs come from different instruments and are
//! treated as independent); `m`, `g`, `L` are exact. CoT is omitted (with a note) unless the
//! speed exceeds twice its uncertainty.
//!
//! # Uncertainty
//!
//! The thesis (Sec. 5.3.4) reports half the spread (max − min)/2 of repeated values. That is kept
//! as the floor, but it understates the error of the mean when there are few values: with 2
//! values it equals one standard error (it covers the true mean only half the time when σ is
//! estimated from those two), and with 1 it is zero. Every estimate from `n ≥ 2` values
//! (cycles, or runs in [`combine_runs`]) therefore uses
//!
//! `u = max((max − min)/2, t₀.₉₇₅,ₙ₋₁ · s/√n)`,   `s` the sample standard deviation,
//!
//! the Student-t 95 % expanded standard error (t = 12.7, 4.30, 3.18, 2.78 for n = 2…5, → 1.96).
//! With 2–4 values the t term is the larger — the honest price of few values (tested by Monte
//! Carlo: the half-spread alone covers the mean ≈ 50 % of the time at n = 2); from about 6
//! values on the half-spread usually is, and it is then conservative, since it describes the
//! scatter of the cycles rather than the error of their mean and also covers slow drifts that
//! a standard error would treat as noise. A single value gives no estimate. Systematic effects
//! are in neither figure except where stated (the turning radius adds the fit/kinematic
//! discrepancy). [`combine_runs`] never reports less than the runs' own uncertainties (their
//! RMS).

mod cycles;
mod fit;
mod signal;

use std::f64::consts::PI;
use std::ops::Range;

pub use cycles::detect_cycles;
pub use fit::circle_fit;

use crate::data::{Estimate, ForceLog, MotionTake, PointTrack, PoseTrack, PowerLog};
use crate::error::LabError;
use signal::{
    derivative, fill, finite_runs, lowpass, mean, median_step, segments, unwrap, Channel,
};

/// Relative tolerance of the steady-window rule.
const STEADY_REL_TOL: f64 = 0.05;
/// Noise multiple of the steady-window rule.
const STEADY_NOISE_K: f64 = 3.0;
/// Cycles a steady window must hold.
const MIN_STEADY_CYCLES: usize = 3;
/// Straight swimming: |yaw rate| below this many uncertainties.
const STRAIGHT_SIGMA: f64 = 3.0;
/// Straight swimming: radius beyond this many body lengths.
const STRAIGHT_BODY_LENGTHS: f64 = 100.0;
/// Body length assumed for the straight rule when none is given, m.
const DEFAULT_BODY_LENGTH_M: f64 = 0.3;
/// Arc the steady window must cover for the circle fit, rad.
const MIN_FIT_ARC_RAD: f64 = 0.5 * PI;
/// Velocity (and course) cutoff as a multiple of the beat frequency.
const VELOCITY_CUTOFF_PER_BEAT: f64 = 3.0;
/// Velocity cutoff when no beat frequency is known, Hz.
const FALLBACK_CUTOFF_HZ: f64 = 5.0;
/// Highest cutoff as a fraction of the sample rate.
const MAX_CUTOFF_RATIO: f64 = 0.4;
/// A default fin-tip marker lies at least this far behind the body, m …
const FIN_MIN_BEHIND_M: f64 = 0.02;
/// … and at least this fraction of a body length …
const FIN_MIN_BEHIND_BL: f64 = 0.1;
/// … and is present in at least this fraction of the body's frames.
const FIN_MIN_COVERAGE: f64 = 0.2;
/// Logs bridge at least this many median sample intervals.
const LOG_MIN_GAP_STEPS: f64 = 2.5;

/// What [`analyze`] is told about the recording.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisSettings {
    /// Rigid body to use (default: the first of the take); an exact, else case-insensitive,
    /// name match.
    pub body: Option<String>,
    /// Fin-tip marker (default: the marker farthest behind the body on average, if any lies at
    /// least `max(2 cm, 0.1 body length)` behind; see the module docs).
    pub fin_marker: Option<String>,
    /// Beat frequency, Hz, if known (cycles are then tiled at its period); else detected.
    pub frequency_hz: Option<f64>,
    /// Robot mass, kg, for the cost of transport (CoT metrics are absent without it).
    pub mass_kg: Option<f64>,
    /// Body length, m, for `speed_bl_s` and the straight-swimming rule (optional).
    pub body_length_m: Option<f64>,
    /// Gravitational acceleration, m/s² (9.81).
    pub gravity_m_s2: f64,
    /// Longest dropout bridged by interpolation, s (0.1); longer gaps split the data.
    pub max_gap_s: f64,
    /// Low-pass cutoff of [`filtered_velocity`], Hz (default: 3 × the beat frequency, else 5 Hz).
    pub cutoff_hz: Option<f64>,
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        AnalysisSettings {
            body: None,
            fin_marker: None,
            frequency_hz: None,
            mass_kg: None,
            body_length_m: None,
            gravity_m_s2: 9.81,
            max_gap_s: 0.1,
            cutoff_hz: None,
        }
    }
}

/// Swimming metrics of one run; every estimate is `None` when the recording cannot give it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Beat frequency, Hz.
    pub frequency_hz: Option<Estimate>,
    /// Steady swimming speed, m/s.
    pub speed_m_s: Option<Estimate>,
    /// Steady swimming speed, body lengths per second (needs `body_length_m`).
    pub speed_bl_s: Option<Estimate>,
    /// Yaw rate, °/s, counter-clockwise positive (seen from above).
    pub yaw_rate_deg_s: Option<Estimate>,
    /// Turning radius, m (`None` for straight swimming).
    pub turning_radius_m: Option<Estimate>,
    /// Fin-tip lateral amplitude in the body frame (half peak-to-peak), m.
    pub fin_tip_amplitude_m: Option<Estimate>,
    /// Mean thrust, N.
    pub thrust_n: Option<Estimate>,
    /// Mean electrical power, W.
    pub mean_power_w: Option<Estimate>,
    /// Cost of transport `P/(m g U)`, dimensionless (eq. 3.24).
    pub cot: Option<Estimate>,
    /// Cost of transport `P/(m U)`, J/(m·kg) (eq. 4.35).
    pub cot_j_per_m_kg: Option<Estimate>,
    /// Stride length `U/f`, m per beat.
    pub stride_length_m: Option<Estimate>,
    /// Start of the steady window of the tracking, s (`None` if never steady or no tracking).
    pub steady_from_s: Option<f64>,
    /// End of the steady window of the tracking, s.
    pub steady_to_s: Option<f64>,
    /// Beat cycles of the tracking the motion metrics came from (0 without tracking; summed by
    /// [`combine_runs`]).
    pub cycles: usize,
    /// What was assumed, detected or skipped.
    pub notes: Vec<String>,
}

impl Metrics {
    /// The estimates keyed by quantity and unit, in a fixed order: `frequency_hz`,
    /// `speed_m_s`, `speed_bl_s`, `yaw_rate_deg_s`, `turning_radius_m`, `fin_tip_amplitude_m`,
    /// `thrust_n`, `mean_power_w`, `cot`, `cot_j_per_m_kg`, `stride_length_m`.
    pub fn entries(&self) -> Vec<(&'static str, Option<Estimate>)> {
        vec![
            ("frequency_hz", self.frequency_hz),
            ("speed_m_s", self.speed_m_s),
            ("speed_bl_s", self.speed_bl_s),
            ("yaw_rate_deg_s", self.yaw_rate_deg_s),
            ("turning_radius_m", self.turning_radius_m),
            ("fin_tip_amplitude_m", self.fin_tip_amplitude_m),
            ("thrust_n", self.thrust_n),
            ("mean_power_w", self.mean_power_w),
            ("cot", self.cot),
            ("cot_j_per_m_kg", self.cot_j_per_m_kg),
            ("stride_length_m", self.stride_length_m),
        ]
    }

    fn fields_mut(&mut self) -> [&mut Option<Estimate>; 11] {
        [
            &mut self.frequency_hz,
            &mut self.speed_m_s,
            &mut self.speed_bl_s,
            &mut self.yaw_rate_deg_s,
            &mut self.turning_radius_m,
            &mut self.fin_tip_amplitude_m,
            &mut self.thrust_n,
            &mut self.mean_power_w,
            &mut self.cot,
            &mut self.cot_j_per_m_kg,
            &mut self.stride_length_m,
        ]
    }
}

/// Speed and yaw rate of the filtered track, on the track's own time stamps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VelocitySeries {
    /// Time, s (the track's, every sample).
    pub t: Vec<f64>,
    /// Speed `|d(x, y)/dt|` of the head, m/s (`NaN` in excluded gaps).
    pub speed_m_s: Vec<f64>,
    /// Yaw rate, rad/s, counter-clockwise positive (`NaN` in excluded gaps or without yaw).
    pub yaw_rate_rad_s: Vec<f64>,
    /// The low-pass cutoff used, Hz.
    pub cutoff_hz: f64,
}

// ---------------------------------------------------------------------------------------------
// Estimates.

/// Two-sided 95 % Student-t quantile for `dof` degrees of freedom (table to 30, then
/// `1.96 + 2.4/dof`, within 0.002 of the exact value).
fn t95(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::INFINITY,
        1..=30 => T[dof - 1],
        _ => 1.96 + 2.4 / dof as f64,
    }
}

/// The module's uncertainty rule: `max(half-spread, t₉₅ s/√n)`; `None` for fewer than 2 values
/// or a non-finite one.
fn estimate(values: &[f64]) -> Option<Estimate> {
    if values.len() < 2 {
        return None;
    }
    let mut e = Estimate::from_samples(values)?;
    let n = values.len() as f64;
    let var = values.iter().map(|v| (v - e.value).powi(2)).sum::<f64>() / (n - 1.0);
    e.uncertainty = e.uncertainty.max(t95(values.len() - 1) * (var / n).sqrt());
    Some(e)
}

fn scaled(e: Estimate, k: f64) -> Estimate {
    Estimate {
        value: e.value * k,
        uncertainty: e.uncertainty * k.abs(),
        samples: e.samples,
    }
}

/// `k · a / b` with relative uncertainties in quadrature.
fn ratio(a: Estimate, b: Estimate, k: f64) -> Option<Estimate> {
    let value = k * a.value / b.value;
    let rel = ((a.uncertainty / a.value).powi(2) + (b.uncertainty / b.value).powi(2)).sqrt();
    let u = (value * rel).abs();
    (value.is_finite() && u.is_finite()).then_some(Estimate {
        value,
        uncertainty: u,
        samples: a.samples.min(b.samples),
    })
}

fn insufficient(quantity: &str, message: impl Into<String>) -> LabError {
    LabError::Insufficient {
        quantity: quantity.to_string(),
        message: message.into(),
    }
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn validate(s: &AnalysisSettings) -> Result<(), LabError> {
    let bad = |field: &str, value: f64, allowed: &str| LabError::Invalid {
        field: field.to_string(),
        value,
        allowed: allowed.to_string(),
    };
    let opt = [
        ("frequency_hz", s.frequency_hz),
        ("mass_kg", s.mass_kg),
        ("body_length_m", s.body_length_m),
        ("cutoff_hz", s.cutoff_hz),
    ];
    for (field, v) in opt {
        if let Some(v) = v {
            if !positive(v) {
                return Err(bad(field, v, "finite and > 0"));
            }
        }
    }
    if !positive(s.gravity_m_s2) {
        return Err(bad("gravity_m_s2", s.gravity_m_s2, "finite and > 0"));
    }
    if !(s.max_gap_s.is_finite() && s.max_gap_s >= 0.0) {
        return Err(bad("max_gap_s", s.max_gap_s, "finite and ≥ 0"));
    }
    Ok(())
}

/// The steady-window rule on per-cycle values in time order: the first index from which every
/// value lies within `max(5 % of the mean, 3σ)` of the mean of the values from there on, with
/// at least 3 values left; also returns the tolerance.
fn steady_start(v: &[f64]) -> Option<(usize, f64)> {
    let n = v.len();
    if n < MIN_STEADY_CYCLES {
        return None;
    }
    let tail = &v[n - (n / 2).max(3)..];
    let s2: f64 = tail
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).powi(2))
        .sum();
    let sigma = (s2 / (6.0 * (tail.len() - 2) as f64)).sqrt();
    (0..=n - MIN_STEADY_CYCLES).find_map(|k0| {
        let w = &v[k0..];
        let m = mean(w);
        let tol = (STEADY_REL_TOL * m.abs()).max(STEADY_NOISE_K * sigma);
        w.iter().all(|x| (x - m).abs() <= tol).then_some((k0, tol))
    })
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        x.sin() / x
    }
}

// ---------------------------------------------------------------------------------------------
// The body track, bridged.

struct BodyPrep {
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Unwrapped heading: yaw, or the course when the body has no yaw.
    psi: Vec<f64>,
    segs: Vec<Range<usize>>,
    has_yaw: bool,
    bridged: usize,
    ragged: bool,
}

impl BodyPrep {
    fn new(track: &PoseTrack, max_gap: f64, course_cutoff_hz: f64) -> Self {
        let n = track.t.len().min(track.x.len()).min(track.y.len());
        let ragged = track.x.len() != track.t.len()
            || track.y.len() != track.t.len()
            || track.yaw.len() != track.t.len();
        let t: Vec<f64> = track.t[..n].to_vec();
        let yaw: Vec<f64> = (0..n)
            .map(|i| track.yaw.get(i).copied().unwrap_or(f64::NAN))
            .collect();
        let pos_ok = |i: usize| track.x[i].is_finite() && track.y[i].is_finite();
        let has_yaw = (0..n).any(|i| pos_ok(i) && yaw[i].is_finite());
        let valid: Vec<bool> = (0..n)
            .map(|i| t[i].is_finite() && pos_ok(i) && (!has_yaw || yaw[i].is_finite()))
            .collect();
        let segs = segments(&t, &valid, max_gap);
        let (x, bridged) = fill(&t, &track.x[..n], &valid, &segs, n);
        let (y, _) = fill(&t, &track.y[..n], &valid, &segs, n);
        let psi = if has_yaw {
            let masked: Vec<f64> = (0..n)
                .map(|i| if valid[i] { yaw[i] } else { f64::NAN })
                .collect();
            fill(&t, &unwrap(&masked), &valid, &segs, n).0
        } else {
            let mut course = vec![f64::NAN; n];
            for r in &segs {
                if r.len() < 3 {
                    continue;
                }
                let tt = &t[r.clone()];
                let ratio = (course_cutoff_hz / signal::sample_rate(tt)).min(MAX_CUTOFF_RATIO);
                let vx = derivative(tt, &lowpass(&x[r.clone()], ratio));
                let vy = derivative(tt, &lowpass(&y[r.clone()], ratio));
                for (k, i) in r.clone().enumerate() {
                    course[i] = vy[k].atan2(vx[k]);
                }
            }
            unwrap(&course)
        };
        BodyPrep {
            t,
            x,
            y,
            psi,
            segs,
            has_yaw,
            bridged,
            ragged,
        }
    }

    fn usable(&self) -> bool {
        self.segs.iter().any(|r| r.len() >= 2)
    }

    /// The bridged track with the heading as yaw.
    fn as_track(&self, name: &str) -> PoseTrack {
        PoseTrack {
            name: name.to_string(),
            t: self.t.clone(),
            x: self.x.clone(),
            y: self.y.clone(),
            yaw: self.psi.clone(),
        }
    }

    fn long_gaps(&self) -> Vec<(f64, f64)> {
        self.segs
            .windows(2)
            .map(|w| (self.t[w[0].end - 1], self.t[w[1].start]))
            .collect()
    }
}

/// The tip in the body frame on the body's time stamps: (along the axis, across it).
fn body_frame(body: &PoseTrack, tip: &PointTrack) -> (Vec<f64>, Vec<f64>) {
    let n = body.t.len();
    let nt = tip.t.len().min(tip.x.len()).min(tip.y.len());
    let same =
        nt == n
            && body.t.iter().zip(&tip.t).all(|(a, b)| {
                (a - b).abs() <= 1e-9 * (1.0 + a.abs()) || (a.is_nan() && b.is_nan())
            });
    let step = median_step(&tip.t[..nt]);
    let sorted = tip.t[..nt].windows(2).all(|w| w[1] > w[0]);
    let tip_at = |i: usize| -> (f64, f64) {
        if same {
            return (tip.x[i], tip.y[i]);
        }
        let tau = body.t[i];
        if !sorted || !tau.is_finite() || nt < 2 {
            return (f64::NAN, f64::NAN);
        }
        let k = tip.t[..nt].partition_point(|&x| x <= tau);
        if k == 0 || k > nt {
            return (f64::NAN, f64::NAN);
        }
        if k == nt {
            return if (tau - tip.t[nt - 1]).abs() <= 1e-9 * (1.0 + tau.abs()) {
                (tip.x[nt - 1], tip.y[nt - 1])
            } else {
                (f64::NAN, f64::NAN)
            };
        }
        let (a, b) = (k - 1, k);
        if tip.t[b] - tip.t[a] > 1.5 * step {
            return (f64::NAN, f64::NAN);
        }
        let f = (tau - tip.t[a]) / (tip.t[b] - tip.t[a]);
        (
            tip.x[a] + f * (tip.x[b] - tip.x[a]),
            tip.y[a] + f * (tip.y[b] - tip.y[a]),
        )
    };
    let mut along = vec![f64::NAN; n];
    let mut across = vec![f64::NAN; n];
    for i in 0..n {
        let (bx, by, yaw) = (
            body.x.get(i).copied().unwrap_or(f64::NAN),
            body.y.get(i).copied().unwrap_or(f64::NAN),
            body.yaw.get(i).copied().unwrap_or(f64::NAN),
        );
        let (px, py) = tip_at(i);
        let (dx, dy) = (px - bx, py - by);
        let (s, c) = yaw.sin_cos();
        let xi = dx * c + dy * s;
        let eta = -dx * s + dy * c;
        if xi.is_finite() && eta.is_finite() {
            along[i] = xi;
            across[i] = eta;
        }
    }
    (along, across)
}

/// The fin tip's offset across the body axis in the body frame, m, on the body's time stamps:
/// `η = −(x_tip − x) sin ψ + (y_tip − y) cos ψ` (positive to the body's left). `NaN` where the
/// body's pose or the tip is missing. A tip on other time stamps is interpolated linearly onto
/// the body's, between neighbouring tip samples only (not across the tip's own dropouts).
pub fn fin_tip_lateral(body: &PoseTrack, tip: &PointTrack) -> Vec<f64> {
    body_frame(body, tip).1
}

/// The beat frequency of `signal` from its up-crossings (1 / mean period), Hz.
fn detected_frequency(t: &[f64], signal: &[f64]) -> Option<f64> {
    let c = detect_cycles(t, signal, None);
    let f = 1.0 / mean(&c.iter().map(|c| c.1 - c.0).collect::<Vec<_>>());
    positive(f).then_some(f)
}

/// Speed and yaw rate of a track, low-passed (module docs: zero-phase second-order Butterworth
/// at [`AnalysisSettings::cutoff_hz`], else 3 × the beat frequency — given, or detected from the
/// yaw wobble — else 5 Hz; at most 0.4 of the sample rate), on the track's own time stamps with
/// `NaN` in gaps longer than [`AnalysisSettings::max_gap_s`]. Shorter dropouts are bridged.
///
/// Errors: [`LabError::Invalid`] for bad settings, [`LabError::Insufficient`] (`speed_m_s`)
/// when no segment holds at least 4 samples.
pub fn filtered_velocity(
    track: &PoseTrack,
    s: &AnalysisSettings,
) -> Result<VelocitySeries, LabError> {
    validate(s)?;
    let course_cutoff = s
        .cutoff_hz
        .or(s.frequency_hz.map(|f| VELOCITY_CUTOFF_PER_BEAT * f))
        .unwrap_or(FALLBACK_CUTOFF_HZ);
    let prep = BodyPrep::new(track, s.max_gap_s, course_cutoff);
    let cutoff = s.cutoff_hz.unwrap_or_else(|| {
        s.frequency_hz
            .or_else(|| {
                if prep.has_yaw {
                    detected_frequency(&prep.t, &prep.psi)
                } else {
                    None
                }
            })
            .map_or(FALLBACK_CUTOFF_HZ, |f| VELOCITY_CUTOFF_PER_BEAT * f)
    });
    let n = track.t.len();
    let mut out = VelocitySeries {
        t: track.t.clone(),
        speed_m_s: vec![f64::NAN; n],
        yaw_rate_rad_s: vec![f64::NAN; n],
        cutoff_hz: cutoff,
    };
    let mut any = false;
    for r in &prep.segs {
        if r.len() < 4 {
            continue;
        }
        let tt = &prep.t[r.clone()];
        let ratio = (cutoff / signal::sample_rate(tt)).min(MAX_CUTOFF_RATIO);
        let vx = derivative(tt, &lowpass(&prep.x[r.clone()], ratio));
        let vy = derivative(tt, &lowpass(&prep.y[r.clone()], ratio));
        let w = derivative(tt, &lowpass(&prep.psi[r.clone()], ratio));
        for (k, i) in r.clone().enumerate() {
            out.speed_m_s[i] = vx[k].hypot(vy[k]);
            if prep.has_yaw {
                out.yaw_rate_rad_s[i] = w[k];
            }
        }
        any = true;
    }
    if !any {
        return Err(insufficient(
            "speed_m_s",
            format!(
                "track '{}' has no stretch of 4 or more valid samples ({} samples)",
                track.name, n
            ),
        ));
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// The analysis.

/// Reduces one run's recordings (any subset) to [`Metrics`]; see the module docs for each
/// method.
///
/// Each recording that is given must yield its primary metric, else the error names it:
/// [`LabError::Insufficient`] for `frequency_hz` (fewer than 2 beat cycles found in the
/// tracking), `speed_m_s` (no rigid body, no usable samples, fewer than 2 cycles with a speed),
/// `body` / `fin_tip_amplitude_m` (a named body / marker that the take lacks), `thrust_n` and
/// `mean_power_w` (logs holding fewer than 2 whole beat cycles), or `recording` (nothing given);
/// [`LabError::Invalid`] for settings out of range or a non-finite or zero lever ratio. Metrics
/// a recording cannot give (radius of straight swimming, amplitude without a fin marker, CoT
/// without mass or power) are `None`, with a note.
pub fn analyze(
    motion: Option<&MotionTake>,
    force: Option<&ForceLog>,
    power: Option<&PowerLog>,
    s: &AnalysisSettings,
) -> Result<Metrics, LabError> {
    validate(s)?;
    if motion.is_none() && force.is_none() && power.is_none() {
        return Err(insufficient(
            "recording",
            "no motion, force or power data given",
        ));
    }
    let mut m = Metrics::default();
    let mut beat = s.frequency_hz;
    if let Some(take) = motion {
        let f = analyze_motion(take, s, &mut m)?;
        beat = beat.or(Some(f));
    }
    if let Some(log) = force {
        if !(log.lever_ratio.is_finite() && log.lever_ratio != 0.0) {
            return Err(LabError::Invalid {
                field: "lever_ratio".into(),
                value: log.lever_ratio,
                allowed: "finite and non-zero".into(),
            });
        }
        let n = log.t.len().min(log.force_n.len());
        let thrust: Vec<f64> = log.force_n[..n]
            .iter()
            .map(|f| f * log.lever_ratio)
            .collect();
        m.thrust_n = Some(analyze_log(
            &log.t[..n],
            &thrust,
            beat,
            s,
            "thrust_n",
            "force",
            &mut m.notes,
        )?);
    }
    if let Some(log) = power {
        if log.motors.is_empty() {
            return Err(insufficient(
                "mean_power_w",
                "power log has no motor channel",
            ));
        }
        let p: Vec<f64> = (0..log.t.len())
            .map(|k| {
                log.motors
                    .iter()
                    .map(|ch| match (ch.voltage_v.get(k), ch.current_a.get(k)) {
                        (Some(u), Some(i)) => u * i,
                        _ => f64::NAN,
                    })
                    .sum()
            })
            .collect();
        m.mean_power_w = Some(analyze_log(
            &log.t,
            &p,
            beat,
            s,
            "mean_power_w",
            "power",
            &mut m.notes,
        )?);
    }
    derive(&mut m, s);
    Ok(m)
}

/// Speed in BL/s, stride length and both CoT forms.
fn derive(m: &mut Metrics, s: &AnalysisSettings) {
    if let (Some(u), Some(l)) = (m.speed_m_s, s.body_length_m) {
        m.speed_bl_s = Some(scaled(u, 1.0 / l));
    }
    if let (Some(u), Some(f)) = (m.speed_m_s, m.frequency_hz) {
        m.stride_length_m = ratio(u, f, 1.0);
    }
    if let (Some(p), Some(u)) = (m.mean_power_w, m.speed_m_s) {
        match s.mass_kg {
            None => m
                .notes
                .push("no mass_kg given: no cot / cot_j_per_m_kg".into()),
            Some(_) if u.value <= 2.0 * u.uncertainty => m.notes.push(format!(
                "speed {:.4} ± {:.4} m/s is not significantly above zero: no cot / cot_j_per_m_kg",
                u.value, u.uncertainty
            )),
            Some(mass) => {
                m.cot = ratio(p, u, 1.0 / (mass * s.gravity_m_s2));
                m.cot_j_per_m_kg = ratio(p, u, 1.0 / mass);
            }
        }
    }
}

fn find_by_name<'a, T>(items: &'a [T], name: &str, get: impl Fn(&T) -> &str) -> Option<&'a T> {
    items
        .iter()
        .find(|i| get(i) == name)
        .or_else(|| items.iter().find(|i| get(i).eq_ignore_ascii_case(name)))
}

struct CycleData {
    t0: f64,
    t1: f64,
    speed: Option<f64>,
    /// rad/s
    yaw_rate: Option<f64>,
}

/// Motion metrics into `m`; returns the beat frequency used (given or detected), Hz.
fn analyze_motion(
    take: &MotionTake,
    s: &AnalysisSettings,
    m: &mut Metrics,
) -> Result<f64, LabError> {
    let body = match &s.body {
        Some(name) => find_by_name(&take.bodies, name, |b| &b.name).ok_or_else(|| {
            insufficient(
                "body",
                format!(
                    "no rigid body named '{name}' (the take has: {})",
                    names(take.bodies.iter().map(|b| b.name.as_str()))
                ),
            )
        })?,
        None => take
            .bodies
            .first()
            .ok_or_else(|| insufficient("speed_m_s", "the motion take has no rigid body"))?,
    };
    if s.body.is_none() && take.bodies.len() > 1 {
        m.notes.push(format!(
            "rigid body '{}' used (first of {})",
            body.name,
            take.bodies.len()
        ));
    }
    let course_cutoff = s
        .cutoff_hz
        .or(s.frequency_hz.map(|f| VELOCITY_CUTOFF_PER_BEAT * f))
        .unwrap_or(FALLBACK_CUTOFF_HZ);
    let prep = BodyPrep::new(body, s.max_gap_s, course_cutoff);
    if !prep.usable() {
        return Err(insufficient(
            "speed_m_s",
            format!(
                "rigid body '{}' has no two consecutive valid samples ({} samples)",
                body.name,
                body.t.len()
            ),
        ));
    }
    if prep.ragged {
        m.notes.push(format!(
            "rigid body '{}': t, x, y, yaw differ in length; the shortest of t, x, y is used",
            body.name
        ));
    }
    if !prep.has_yaw {
        m.notes.push(format!(
            "rigid body '{}' has no yaw: the course (direction of the filtered velocity at {course_cutoff:.2} Hz) stands in for the heading",
            body.name
        ));
    }
    if prep.bridged > 0 {
        m.notes.push(format!(
            "{} tracking dropout(s) of at most {} s bridged by linear interpolation",
            prep.bridged, s.max_gap_s
        ));
    }
    let gaps = prep.long_gaps();
    if !gaps.is_empty() {
        let list: Vec<String> = gaps
            .iter()
            .take(5)
            .map(|(a, b)| format!("{a:.3}–{b:.3} s"))
            .collect();
        m.notes.push(format!(
            "{} tracking gap(s) longer than {} s excluded (cycles touching them dropped): {}{}",
            gaps.len(),
            s.max_gap_s,
            list.join(", "),
            if gaps.len() > 5 { ", …" } else { "" }
        ));
    }

    // Fin-tip marker.
    let axis = prep.as_track(&body.name);
    let fin = select_fin(take, &axis, s, &mut m.notes)?;
    let lateral = fin.map(|tip| {
        let eta = fin_tip_lateral(&axis, tip);
        let valid: Vec<bool> = eta.iter().map(|v| v.is_finite()).collect();
        let segs = segments(&prep.t, &valid, s.max_gap_s);
        fill(&prep.t, &eta, &valid, &segs, eta.len()).0
    });
    let (signal, source) = match &lateral {
        Some(l) => (l, "the fin tip's lateral offset"),
        None => (
            &prep.psi,
            if prep.has_yaw {
                "the head's yaw wobble"
            } else {
                "the head's course wobble"
            },
        ),
    };

    // Cycles.
    let found = detect_cycles(&prep.t, signal, s.frequency_hz);
    let duration = {
        let tf: Vec<f64> = prep.t.iter().copied().filter(|t| t.is_finite()).collect();
        tf.last().zip(tf.first()).map_or(0.0, |(b, a)| b - a)
    };
    if found.len() < 2 {
        return Err(insufficient(
            "frequency_hz",
            format!(
                "{} complete beat cycle(s) found in {duration:.2} s of tracking (from {source}); at least 2 are needed",
                found.len()
            ),
        ));
    }
    m.notes.push(format!("beat cycles from {source}"));
    let period = match s.frequency_hz {
        Some(f) => {
            if let Some(fd) = detected_frequency(&prep.t, signal) {
                if (fd - f).abs() > 0.05 * f {
                    m.notes.push(format!(
                        "the given beat frequency {f} Hz differs from the detected {fd:.3} Hz"
                    ));
                }
            }
            1.0 / f
        }
        None => mean(&found.iter().map(|c| c.1 - c.0).collect::<Vec<_>>()),
    };

    // Cycle-averaged path and heading per segment.
    struct SegCh {
        x: Channel,
        y: Channel,
        psi: Channel,
    }
    let chans: Vec<SegCh> = prep
        .segs
        .iter()
        .filter_map(|r| {
            Some(SegCh {
                x: Channel::new(&prep.t, &prep.x, r.clone())?,
                y: Channel::new(&prep.t, &prep.y, r.clone())?,
                psi: Channel::new(&prep.t, &prep.psi, r.clone())?,
            })
        })
        .collect();
    let seg_for = |a: f64, b: f64| {
        chans
            .iter()
            .find(|c| c.x.start() <= a - 0.5 * period && b + 0.5 * period <= c.x.end())
    };
    let pbar = |c: &SegCh, tau: f64| -> Option<(f64, f64)> {
        Some((
            c.x.centred_mean(tau, period)?,
            c.y.centred_mean(tau, period)?,
        ))
    };
    let cycles: Vec<CycleData> = found
        .iter()
        .map(|&(t0, t1)| {
            let mut cd = CycleData {
                t0,
                t1,
                speed: None,
                yaw_rate: None,
            };
            if let Some(c) = seg_for(t0, t1) {
                let w = (|| {
                    Some(
                        (c.psi.centred_mean(t1, period)? - c.psi.centred_mean(t0, period)?)
                            / (t1 - t0),
                    )
                })();
                let mut pts = vec![t0];
                let times = c.x.times();
                let k0 = times.partition_point(|&x| x <= t0);
                let k1 = times.partition_point(|&x| x < t1);
                pts.extend_from_slice(&times[k0..k1]);
                pts.push(t1);
                let path: Option<f64> = pts
                    .iter()
                    .map(|&tau| pbar(c, tau))
                    .collect::<Option<Vec<_>>>()
                    .map(|p| {
                        p.windows(2)
                            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
                            .sum()
                    });
                if let (Some(path), Some(w)) = (path, w) {
                    cd.speed = Some(path / (t1 - t0) / sinc(0.5 * w * period));
                    cd.yaw_rate = Some(w);
                }
            }
            cd
        })
        .collect();
    let with_speed: Vec<&CycleData> = cycles.iter().filter(|c| c.speed.is_some()).collect();
    if with_speed.len() < 2 {
        return Err(insufficient(
            "speed_m_s",
            format!(
                "{} of {} beat cycles lie a half period clear of the tracking's ends and gaps; at least 2 are needed",
                with_speed.len(),
                cycles.len()
            ),
        ));
    }

    // Steady window.
    let speeds: Vec<f64> = with_speed.iter().filter_map(|c| c.speed).collect();
    let (from, to) = match steady_start(&speeds) {
        Some((k0, tol)) => {
            let (a, b) = (with_speed[k0].t0, with_speed[with_speed.len() - 1].t1);
            m.steady_from_s = Some(a);
            m.steady_to_s = Some(b);
            m.notes.push(format!(
                "steady from {a:.3} s to {b:.3} s: the cycle speeds stay within ±{tol:.4} m/s (max of 5 % and 3σ) of their mean"
            ));
            (a, b)
        }
        None => {
            m.notes.push(format!(
                "never steady: no run of {MIN_STEADY_CYCLES} or more cycles to the end whose speeds stay within max(5 %, 3σ) of their mean; metrics are over all {} cycles",
                cycles.len()
            ));
            (cycles[0].t0, cycles[cycles.len() - 1].t1)
        }
    };
    let eps = 1e-9 * (1.0 + to.abs());
    let steady: Vec<&CycleData> = cycles
        .iter()
        .filter(|c| c.t0 >= from - eps && c.t1 <= to + eps)
        .collect();
    m.cycles = steady.len();

    // Frequency.
    let beat_hz = match s.frequency_hz {
        Some(f) => {
            m.frequency_hz = Some(Estimate {
                value: f,
                uncertainty: 0.0,
                samples: steady.len(),
            });
            m.notes.push(format!(
                "beat frequency given ({f} Hz): cycles tiled at its period"
            ));
            f
        }
        None => {
            let periods: Vec<f64> = steady.iter().map(|c| c.t1 - c.t0).collect();
            if let Some(tp) = estimate(&periods) {
                m.frequency_hz = Some(Estimate {
                    value: 1.0 / tp.value,
                    uncertainty: tp.uncertainty / (tp.value * tp.value),
                    samples: tp.samples,
                });
            }
            1.0 / period
        }
    };

    // Speed and yaw rate.
    let steady_speed: Vec<f64> = steady.iter().filter_map(|c| c.speed).collect();
    let steady_w: Vec<f64> = steady.iter().filter_map(|c| c.yaw_rate).collect();
    m.speed_m_s = estimate(&steady_speed);
    let w_est = estimate(&steady_w);
    if prep.has_yaw {
        m.yaw_rate_deg_s = w_est.map(|e| scaled(e, 180.0 / PI));
    } else {
        m.notes
            .push("no yaw: no yaw_rate_deg_s (the course rate sets the radius only)".into());
    }

    // Turning radius.
    if let (Some(w), Some(_)) = (w_est, m.speed_m_s) {
        let l_ref = s.body_length_m.unwrap_or(DEFAULT_BODY_LENGTH_M);
        let r_max = STRAIGHT_BODY_LENGTHS * l_ref;
        if w.value.abs() < STRAIGHT_SIGMA * w.uncertainty {
            m.notes.push(format!(
                "straight swimming: yaw rate {:.3} ± {:.3} °/s is within {STRAIGHT_SIGMA} × its uncertainty: no turning_radius_m",
                w.value.to_degrees(),
                w.uncertainty.to_degrees()
            ));
        } else {
            let per_cycle: Vec<f64> = steady
                .iter()
                .filter_map(|c| Some(c.speed? / c.yaw_rate?.abs()))
                .collect();
            let kin = estimate(&per_cycle);
            let arc = w.value.abs() * (to - from);
            let shrink = sinc(0.5 * w.value * period);
            let fitted = if arc >= MIN_FIT_ARC_RAD {
                let (mut px, mut py) = (Vec::new(), Vec::new());
                for c in &chans {
                    for &tau in c.x.times() {
                        if tau >= from - eps && tau <= to + eps {
                            if let Some((a, b)) = pbar(c, tau) {
                                px.push(a);
                                py.push(b);
                            }
                        }
                    }
                }
                let stride = px.len().div_ceil(4000).max(1);
                let px: Vec<f64> = px.into_iter().step_by(stride).collect();
                let py: Vec<f64> = py.into_iter().step_by(stride).collect();
                circle_fit(&px, &py).map(|(_, _, r)| r / shrink)
            } else {
                None
            };
            let radius = match (fitted, kin) {
                (Some(r), Some(k)) => Some(Estimate {
                    value: r,
                    uncertainty: k.uncertainty.max((r - k.value).abs()),
                    samples: k.samples,
                }),
                (None, Some(k)) => {
                    m.notes.push(format!(
                        "the steady window covers {:.0}° of arc (< 90°): turning_radius_m is the kinematic mean of U/|ω| per cycle, not a circle fit",
                        arc.to_degrees()
                    ));
                    Some(k)
                }
                _ => None,
            };
            match radius {
                Some(r) if r.value > r_max => m.notes.push(format!(
                    "straight swimming: radius {:.1} m exceeds {STRAIGHT_BODY_LENGTHS} body lengths ({r_max:.1} m): no turning_radius_m",
                    r.value
                )),
                other => m.turning_radius_m = other,
            }
        }
    }

    // Fin-tip amplitude.
    if let Some(lat) = &lateral {
        let amps: Vec<f64> = steady
            .iter()
            .filter_map(|c| fit::cycle_amplitude(&prep.t, lat, c.t0, c.t1))
            .collect();
        m.fin_tip_amplitude_m = estimate(&amps);
        if m.fin_tip_amplitude_m.is_none() {
            m.notes.push(
                "fewer than 2 steady cycles with a complete fin-tip signal: no fin_tip_amplitude_m"
                    .into(),
            );
        }
    }
    Ok(beat_hz)
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<&str> = it.collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// The fin-tip marker: named, or the one farthest behind the body (module docs).
fn select_fin<'a>(
    take: &'a MotionTake,
    axis: &PoseTrack,
    s: &AnalysisSettings,
    notes: &mut Vec<String>,
) -> Result<Option<&'a PointTrack>, LabError> {
    if let Some(name) = &s.fin_marker {
        return find_by_name(&take.markers, name, |p| &p.name)
            .map(Some)
            .ok_or_else(|| {
                insufficient(
                    "fin_tip_amplitude_m",
                    format!(
                        "no marker named '{name}' (the take has: {})",
                        names(take.markers.iter().map(|p| p.name.as_str()))
                    ),
                )
            });
    }
    let body_frames = axis.x.iter().filter(|v| v.is_finite()).count().max(1);
    let min_behind = FIN_MIN_BEHIND_M.max(FIN_MIN_BEHIND_BL * s.body_length_m.unwrap_or(0.0));
    let mut best: Option<(&PointTrack, f64)> = None;
    for mk in &take.markers {
        let (along, _) = body_frame(axis, mk);
        let v: Vec<f64> = along.into_iter().filter(|v| v.is_finite()).collect();
        if (v.len() as f64) < FIN_MIN_COVERAGE * body_frames as f64 || v.is_empty() {
            continue;
        }
        let behind = -mean(&v);
        if behind >= min_behind && best.is_none_or(|(_, b)| behind > b) {
            best = Some((mk, behind));
        }
    }
    match best {
        Some((mk, behind)) => {
            notes.push(format!(
                "fin-tip marker '{}' (farthest behind the body: {behind:.3} m on average)",
                mk.name
            ));
            Ok(Some(mk))
        }
        None => {
            notes.push(format!(
                "fin-tip marker not found (no marker lies at least {min_behind:.3} m behind the body in {:.0} % of the frames): no fin_tip_amplitude_m",
                100.0 * FIN_MIN_COVERAGE
            ));
            Ok(None)
        }
    }
}

/// A log's per-beat-cycle means over its steady part.
fn analyze_log(
    t: &[f64],
    v: &[f64],
    beat: Option<f64>,
    s: &AnalysisSettings,
    quantity: &str,
    what: &str,
    notes: &mut Vec<String>,
) -> Result<Estimate, LabError> {
    let n = t.len().min(v.len());
    let (t, v) = (&t[..n], &v[..n]);
    let valid: Vec<bool> = v.iter().map(|x| x.is_finite()).collect();
    let step = median_step(t);
    let max_gap = if step.is_finite() {
        s.max_gap_s.max(LOG_MIN_GAP_STEPS * step)
    } else {
        s.max_gap_s
    };
    let segs = segments(t, &valid, max_gap);
    let (filled, bridged) = fill(t, v, &valid, &segs, n);
    let cycles = match beat {
        Some(f) => detect_cycles(t, &filled, Some(f)),
        None => {
            let ripple = detect_cycles(t, &filled, None);
            let mut out = Vec::new();
            let mut i = 0;
            while i + 1 < ripple.len() {
                let (a, b) = (ripple[i], ripple[i + 1]);
                if (a.1 - b.0).abs() <= 1e-9 * (1.0 + a.1.abs()) {
                    out.push((a.0, b.1));
                    i += 2;
                } else {
                    i += 1;
                }
            }
            notes.push(format!(
                "{what} log: no beat frequency known; pairs of its own ripple cycles taken as whole beats (ripple at 2f for a symmetric beat)"
            ));
            out
        }
    };
    let chans: Vec<Channel> = finite_runs(t, &filled)
        .into_iter()
        .filter_map(|r| Channel::new(t, &filled, r))
        .collect();
    let per: Vec<(f64, f64, f64)> = cycles
        .iter()
        .filter_map(|&(a, b)| {
            chans
                .iter()
                .find(|c| c.start() <= a + 1e-12 && b - 1e-12 <= c.end())
                .and_then(|c| c.mean(a, b))
                .map(|m| (a, b, m))
        })
        .collect();
    let duration = {
        let tf: Vec<f64> = t.iter().copied().filter(|t| t.is_finite()).collect();
        tf.last().zip(tf.first()).map_or(0.0, |(b, a)| b - a)
    };
    if per.len() < 2 {
        return Err(insufficient(
            quantity,
            format!(
                "the {what} log ({n} samples, {duration:.2} s) holds {} whole beat cycle(s); at least 2 are needed",
                per.len()
            ),
        ));
    }
    if bridged > 0 {
        notes.push(format!(
            "{what} log: {bridged} dropout(s) of at most {max_gap:.3} s bridged"
        ));
    }
    if segs.len() > 1 {
        notes.push(format!(
            "{what} log: {} gap(s) longer than {max_gap:.3} s excluded",
            segs.len() - 1
        ));
    }
    let vals: Vec<f64> = per.iter().map(|p| p.2).collect();
    let window = match steady_start(&vals) {
        Some((k0, _)) => {
            notes.push(format!(
                "{what} log steady from {:.3} s to {:.3} s ({} beat cycles)",
                per[k0].0,
                per[per.len() - 1].1,
                per.len() - k0
            ));
            &vals[k0..]
        }
        None => {
            notes.push(format!(
                "{what} log never steady (per-cycle means vary beyond max(5 %, 3σ)): mean over all {} cycles",
                per.len()
            ));
            &vals[..]
        }
    };
    estimate(window).ok_or_else(|| insufficient(quantity, "non-finite per-cycle means"))
}

// ---------------------------------------------------------------------------------------------
// Runs.

/// Merges repeated runs of one condition.
///
/// For each metric, over the runs that have it: value = mean of the runs' values; uncertainty = the
/// largest of half the spread across runs (thesis Sec. 5.3.4), the Student-t 95 % expanded standard
/// error of the mean across runs (the module's rule), and the root-mean-square of the runs' own
/// uncertainties — repeating a run does not shrink the error each run carries, part of which is
/// systematic. `samples` = the number of runs with the metric (a single run passes through with
/// `samples = 1`). `cycles` is summed; the steady window is per run and left `None`; the runs'
/// notes are kept, prefixed with the run number, with a note for metrics only some runs have.
pub fn combine_runs(runs: &[Metrics]) -> Metrics {
    let mut out = Metrics::default();
    if runs.is_empty() {
        out.notes.push("no runs to combine".into());
        return out;
    }
    let keys: Vec<&'static str> = runs[0].entries().iter().map(|e| e.0).collect();
    let mut combined: Vec<Option<Estimate>> = Vec::with_capacity(keys.len());
    for (k, key) in keys.iter().enumerate() {
        let vals: Vec<Estimate> = runs.iter().filter_map(|r| r.entries()[k].1).collect();
        if !vals.is_empty() && vals.len() < runs.len() {
            out.notes
                .push(format!("{key}: in {} of {} runs", vals.len(), runs.len()));
        }
        combined.push(combine(&vals));
    }
    for (slot, c) in out.fields_mut().into_iter().zip(combined) {
        *slot = c;
    }
    out.cycles = runs.iter().map(|r| r.cycles).sum();
    for (i, r) in runs.iter().enumerate() {
        for n in &r.notes {
            out.notes.push(format!("run {}: {n}", i + 1));
        }
    }
    out
}

fn combine(vals: &[Estimate]) -> Option<Estimate> {
    match vals {
        [] => None,
        [one] => Some(Estimate { samples: 1, ..*one }),
        _ => {
            let v: Vec<f64> = vals.iter().map(|e| e.value).collect();
            let mut e = estimate(&v)?;
            let own = (vals.iter().map(|e| e.uncertainty.powi(2)).sum::<f64>() / vals.len() as f64)
                .sqrt();
            e.uncertainty = e.uncertainty.max(own);
            Some(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_rule_skips_a_transient_and_rejects_a_ramp() {
        let settle: Vec<f64> = (0..30)
            .map(|k| 0.3 * (1.0 - (-(k as f64) / 2.0).exp()))
            .collect();
        let (k0, tol) = steady_start(&settle).unwrap();
        // From k0 on, every value is within 5 % of the mean, and k0 − 1 was not admissible.
        let m = mean(&settle[k0..]);
        assert!((tol - 0.05 * m).abs() < 1e-12);
        assert!(settle[k0..].iter().all(|v| (v - m).abs() <= tol));
        assert!((4..=8).contains(&k0), "{k0}");
        let ramp: Vec<f64> = (0..20).map(|k| 0.1 * 1.1f64.powi(k)).collect();
        assert!(steady_start(&ramp).is_none());
        assert!(steady_start(&[1.0, 1.0]).is_none());
        assert_eq!(steady_start(&[1.0; 5]).map(|s| s.0), Some(0));
    }

    #[test]
    fn estimate_rule_takes_the_larger_figure() {
        // Many values: the half-spread dominates.
        let v: Vec<f64> = (0..20).map(|k| (k as f64 * 1.7).sin()).collect();
        let e = estimate(&v).unwrap();
        let half = Estimate::from_samples(&v).unwrap().uncertainty;
        assert_eq!(e.uncertainty, half);
        // Two values: t(1) s/√2 = 12.706 × half-spread.
        let e = estimate(&[1.0, 2.0]).unwrap();
        assert!((e.uncertainty - 12.706 * 0.5).abs() < 1e-9);
        assert!(estimate(&[1.0]).is_none() && estimate(&[1.0, f64::NAN]).is_none());
        assert!(t95(0).is_infinite());
        assert!((1..200).all(|d| t95(d + 1) <= t95(d) && t95(d) > 1.96));
    }

    #[test]
    fn propagation_is_first_order_in_quadrature() {
        let a = Estimate {
            value: 4.0,
            uncertainty: 0.4,
            samples: 10,
        };
        let b = Estimate {
            value: 2.0,
            uncertainty: 0.1,
            samples: 7,
        };
        let r = ratio(a, b, 0.5).unwrap();
        assert!((r.value - 1.0).abs() < 1e-12);
        assert!((r.uncertainty - (0.1f64.powi(2) + 0.05f64.powi(2)).sqrt()).abs() < 1e-12);
        assert_eq!(r.samples, 7);
        assert!((sinc(0.0) - 1.0).abs() < 1e-15 && (sinc(PI) - 0.0).abs() < 1e-15);
    }
}
