//! Robust swimming metrics from noisy, gappy pool recordings (thesis Secs. 3.3, 4.3, 5.3).
//!
//! [`analyze`] reduces a motion-capture take, a load-cell log and a power log (any subset) to
//! [`Metrics`]: beat frequency, speed, yaw rate, turning radius, fin-tip amplitude, thrust,
//! electrical power, both cost-of-transport forms and stride length, each an [`Estimate`] with
//! an uncertainty. [`combine_runs`] merges repeated runs of one condition. The time-series
//! helpers ([`filtered_velocity`], [`fin_tip_lateral`], [`circle_fit`], [`detect_cycles`]) are
//! public so that measured and simulated series can be overlaid.
//!
//! **One estimator for simulated and measured swims.** The steady window, the cycle averages,
//! the turning-circle fit and the uncertainty rule below are the only ones in caudal: the
//! simulator's summary (`caudal_core::metrics::summarize`, behind `caudal simulate` and
//! `caudal sweep`) calls [`estimate_swim`] and [`estimate_log`] on its trajectory (plain series:
//! uniformly sampled, without gaps, cycles tiled at the gait's period from `t = 0`, power and
//! thrust from the integrator's exact quadratures), and [`analyze`] calls the same code on a
//! bridged recording with detected or tiled cycles. A simulation and a synthetic take of it
//! therefore give the same metrics within their uncertainty, and `caudal compare` shows model
//! error only.
//!
//! # Modules
//!
//! `settings` ([`AnalysisSettings`]), `metrics` ([`Metrics`], derived quantities), `window`
//! (the steady rule), `uncertainty` (the estimate rule, propagation, run merging), `cycles`
//! ([`detect_cycles`]), `circle` ([`circle_fit`]), `fit` (the harmonic fit of the fin-tip
//! amplitude), `signal` (gaps, unwrapping, low-pass, exact window averages), `swim` (the swim
//! estimator), `logs` (force and power logs), `motion` (the motion-capture side), `runs`
//! ([`combine_runs`]).//!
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
//! v_{k−1})² / 6(n−2)`, which a linear drift does not inflate; *and* every later cycle yaw rate
//! (below) lies within `max(5 % of max(|mean|, ω_s), 3 σ_ω)` of theirs, `ω_s = U / (100 body
//! lengths)` being the yaw rate the straight-swimming rule below ignores (a turn settles more
//! slowly than the speed: a window on the speed alone would average the yaw transient); and at
//! least 3 cycles remain; it runs to the end of the last cycle with a speed. All motion metrics
//! use the cycles inside it ([`Metrics::cycles`] counts them). If no such cycle exists the whole
//! record is used, `steady_from_s`/`steady_to_s` stay `None` and a note says so. A simulated
//! run (`caudal_core::metrics::summarize`) gets its window by the same rule.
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

mod circle;
mod cycles;
mod fit;
mod logs;
mod metrics;
mod motion;
mod runs;
mod settings;
mod signal;
mod swim;
mod uncertainty;
mod window;

pub use circle::circle_fit;
pub use cycles::detect_cycles;
pub use logs::{estimate_log, LogEstimate, LogValues};
pub use metrics::{Metrics, VelocitySeries};
pub use motion::{filtered_velocity, fin_tip_lateral};
pub use runs::combine_runs;
pub use settings::AnalysisSettings;
pub use swim::{estimate_swim, estimate_swim_with, SwimEstimate, SwimSeries};
pub use uncertainty::estimate;

use crate::data::{ForceLog, MotionTake, PowerLog};
use crate::error::LabError;
use logs::analyze_log;
use metrics::derive;
use motion::analyze_motion;
use settings::{positive, validate};

fn insufficient(quantity: &str, message: impl Into<String>) -> LabError {
    LabError::Insufficient {
        quantity: quantity.to_string(),
        message: message.into(),
    }
}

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
