//! The swim estimator: speed, yaw rate, turning radius and fin-tip amplitude over the steady
//! window of a planar track cut into beat cycles. One implementation for both sides:
//! [`crate::analysis::analyze`] calls it on a bridged motion-capture take with detected (or
//! tiled) cycles, and the simulator's summary (`caudal_core::metrics::summarize`) calls
//! [`estimate_swim`] on its own uniformly sampled trajectory with cycles tiled at the gait's
//! period. The methods are in the module docs of [`crate::analysis`].

use std::f64::consts::PI;
use std::ops::Range;

use super::circle::circle_fit;
use super::cycles::detect_cycles;
use super::fit::cycle_amplitude;
use super::insufficient;
use super::signal::Channel;
use super::uncertainty::estimate;
use super::window::{steady_start_joint, MIN_STEADY_CYCLES};
use crate::data::Estimate;
use crate::error::LabError;

/// Straight swimming: |yaw rate| below this many uncertainties.
const STRAIGHT_SIGMA: f64 = 3.0;
/// Straight swimming: radius beyond this many body lengths.
const STRAIGHT_BODY_LENGTHS: f64 = 100.0;
/// Body length assumed for the straight rule when none is given, m.
const DEFAULT_BODY_LENGTH_M: f64 = 0.3;
/// Arc the steady window must cover for the circle fit, rad.
const MIN_FIT_ARC_RAD: f64 = 0.5 * PI;
/// Points of the cycle-averaged path given to the circle fit, at most.
const MAX_FIT_POINTS: usize = 4000;

/// A planar swim as plain series on one time base, uniformly sampled or not (no simulator
/// types): what [`estimate_swim`] reads. `NaN` samples split the series; no cycle spans a split.
#[derive(Clone, Copy, Debug)]
pub struct SwimSeries<'a> {
    /// Time, s, increasing.
    pub t: &'a [f64],
    /// Position of the tracked point (head) in the plane, m.
    pub x: &'a [f64],
    /// Position of the tracked point (head) in the plane, m.
    pub y: &'a [f64],
    /// Heading, rad, counter-clockwise, continuous (unwrapped).
    pub heading: &'a [f64],
    /// Fin-tip lateral offset in the body frame, m, when known.
    pub tip_lateral: Option<&'a [f64]>,
}

/// What [`estimate_swim`] gives: each estimate over the cycles of the steady window.
#[derive(Clone, Debug, PartialEq)]
pub struct SwimEstimate {
    /// Speed of the cycle-averaged path, m/s.
    pub speed_m_s: Estimate,
    /// Yaw rate, rad/s, counter-clockwise positive.
    pub yaw_rate_rad_s: Option<Estimate>,
    /// Turning radius, m (`None` for straight swimming).
    pub turning_radius_m: Option<Estimate>,
    /// Fin-tip lateral amplitude (half peak-to-peak), m (`None` without a fin-tip signal).
    pub fin_tip_amplitude_m: Option<Estimate>,
    /// Whether the steady rule found a window (else the whole record is used).
    pub steady: bool,
    /// The window averaged, s.
    pub window_s: (f64, f64),
    /// Beat cycles in the window.
    pub cycles: usize,
    /// Their periods, s.
    pub periods_s: Vec<f64>,
    /// What was assumed or skipped.
    pub notes: Vec<String>,
}

/// The swim metrics of `series` with beat cycles tiled at `1 / frequency_hz` from its first
/// sample (module docs of [`crate::analysis`]: speed per cycle on the path averaged over one
/// period, steady window, yaw rate, turning radius, fin-tip amplitude, uncertainties).
/// `body_length_m` sets the straight-swimming rule (100 body lengths; 0.3 m when `None`).
///
/// Errors: [`LabError::Invalid`] for a frequency that is not finite and positive or series of
/// different lengths; [`LabError::Insufficient`] (`speed_m_s`) with fewer than 2 cycles that lie
/// a half period clear of the ends.
pub fn estimate_swim(
    series: &SwimSeries,
    frequency_hz: f64,
    body_length_m: Option<f64>,
) -> Result<SwimEstimate, LabError> {
    estimate_swim_with(series, frequency_hz, body_length_m, 2)
}

/// [`estimate_swim`] that settles for `min_cycles` (at least 1) clear cycles: a simulation's
/// single cycle is a figure without a spread (its estimates then hold 1 sample, uncertainty 0),
/// reported `steady = false`.
pub fn estimate_swim_with(
    series: &SwimSeries,
    frequency_hz: f64,
    body_length_m: Option<f64>,
    min_cycles: usize,
) -> Result<SwimEstimate, LabError> {
    if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
        return Err(LabError::Invalid {
            field: "frequency_hz".into(),
            value: frequency_hz,
            allowed: "finite and > 0".into(),
        });
    }
    let n = series.t.len();
    let lengths = [
        series.x.len(),
        series.y.len(),
        series.heading.len(),
        series.tip_lateral.map_or(n, <[f64]>::len),
    ];
    if let Some(&bad) = lengths.iter().find(|&&l| l != n) {
        return Err(LabError::Invalid {
            field: "series length".into(),
            value: bad as f64,
            allowed: format!("the length of t ({n})"),
        });
    }
    let valid: Vec<f64> = (0..n)
        .map(|i| {
            if series.x[i].is_finite() && series.y[i].is_finite() && series.heading[i].is_finite() {
                0.0
            } else {
                f64::NAN
            }
        })
        .collect();
    let segs = super::signal::finite_runs(series.t, &valid);
    let cycles = detect_cycles(series.t, &valid, Some(frequency_hz));
    let track = Track {
        t: series.t,
        x: series.x,
        y: series.y,
        heading: series.heading,
        segs: &segs,
        lateral: series.tip_lateral,
    };
    swim_cycles(
        &track,
        &cycles,
        1.0 / frequency_hz,
        body_length_m,
        min_cycles.max(1),
    )
}

/// A bridged track split into segments without gaps.
pub(super) struct Track<'a> {
    pub t: &'a [f64],
    pub x: &'a [f64],
    pub y: &'a [f64],
    /// Unwrapped heading, rad.
    pub heading: &'a [f64],
    /// Ranges of samples without long gaps.
    pub segs: &'a [Range<usize>],
    /// Fin-tip lateral offset (bridged), m.
    pub lateral: Option<&'a [f64]>,
}

struct CycleData {
    t0: f64,
    t1: f64,
    speed: Option<f64>,
    /// rad/s
    yaw_rate: Option<f64>,
}

/// Cycle-averaged path and heading of one segment.
struct SegCh {
    x: Channel,
    y: Channel,
    psi: Channel,
}

/// [`estimate`], or a lone value (1 sample, no spread) where one cycle is allowed.
fn estimate_or_single(values: &[f64], min_cycles: usize) -> Option<Estimate> {
    match values {
        [v] if min_cycles <= 1 && v.is_finite() => Some(Estimate {
            value: *v,
            uncertainty: 0.0,
            samples: 1,
        }),
        _ => estimate(values),
    }
}

pub(super) fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        x.sin() / x
    }
}

/// The estimator proper: per-cycle speed and yaw rate, the steady window, then the estimates.
pub(super) fn swim_cycles(
    tr: &Track,
    found: &[(f64, f64)],
    period: f64,
    body_length_m: Option<f64>,
    min_cycles: usize,
) -> Result<SwimEstimate, LabError> {
    let mut notes = Vec::new();
    let chans: Vec<SegCh> = tr
        .segs
        .iter()
        .filter_map(|r| {
            Some(SegCh {
                x: Channel::new(tr.t, tr.x, r.clone())?,
                y: Channel::new(tr.t, tr.y, r.clone())?,
                psi: Channel::new(tr.t, tr.heading, r.clone())?,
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
                // Each step of the cycle-averaged path counts forward (+) or backward (−) by
                // its projection on the cycle-averaged heading: a robot carried backwards has
                // a negative speed.
                let path: Option<f64> = pts
                    .iter()
                    .map(|&tau| Some((pbar(c, tau)?, c.psi.centred_mean(tau, period)?)))
                    .collect::<Option<Vec<_>>>()
                    .map(|p| {
                        p.windows(2)
                            .map(|w| {
                                let ((x0, y0), h0) = w[0];
                                let ((x1, y1), h1) = w[1];
                                let (dx, dy) = (x1 - x0, y1 - y0);
                                let h = 0.5 * (h0 + h1);
                                let along = dx * h.cos() + dy * h.sin();
                                dx.hypot(dy).copysign(if along < 0.0 { -1.0 } else { 1.0 })
                            })
                            .sum()
                    });
                if let (Some(path), Some(w)) = (path, w) {
                    // The one-period average shrinks an arc by sinc(ωT/2).
                    cd.speed = Some(path / (t1 - t0) / sinc(0.5 * w * period));
                    cd.yaw_rate = Some(w);
                }
            }
            cd
        })
        .collect();
    let with_speed: Vec<&CycleData> = cycles.iter().filter(|c| c.speed.is_some()).collect();
    if with_speed.len() < min_cycles {
        return Err(insufficient(
            "speed_m_s",
            format!(
                "{} of {} beat cycles lie a half period clear of the tracking's ends and gaps; at least {min_cycles} are needed",
                with_speed.len(),
                cycles.len()
            ),
        ));
    }

    // Steady window: speed and yaw rate both steady (module docs).
    let speeds: Vec<f64> = with_speed.iter().filter_map(|c| c.speed).collect();
    let yaws: Vec<f64> = with_speed.iter().filter_map(|c| c.yaw_rate).collect();
    let l_ref = body_length_m.unwrap_or(DEFAULT_BODY_LENGTH_M);
    let r_max = STRAIGHT_BODY_LENGTHS * l_ref;
    let tail = &speeds[speeds.len() / 2..];
    let w_straight = (tail.iter().sum::<f64>() / tail.len() as f64).abs() / r_max;
    let (from, to, steady_found) = match steady_start_joint(&[(&speeds, 0.0), (&yaws, w_straight)])
    {
        Some((k0, tol)) => {
            let (a, b) = (with_speed[k0].t0, with_speed[with_speed.len() - 1].t1);
            notes.push(format!(
                "steady from {a:.3} s to {b:.3} s: the cycle speeds stay within ±{:.4} m/s (max of 5 % and 3σ) of their mean, the yaw rates within ±{:.4} °/s",
                tol[0],
                tol[1].to_degrees()
            ));
            (a, b, true)
        }
        None => {
            notes.push(format!(
                "never steady: no run of {MIN_STEADY_CYCLES} or more cycles to the end whose speeds and yaw rates stay within max(5 %, 3σ) of their means; metrics are over all {} cycles",
                cycles.len()
            ));
            (cycles[0].t0, cycles[cycles.len() - 1].t1, false)
        }
    };
    let eps = 1e-9 * (1.0 + to.abs());
    let steady: Vec<&CycleData> = cycles
        .iter()
        .filter(|c| c.t0 >= from - eps && c.t1 <= to + eps)
        .collect();

    // Speed and yaw rate.
    let steady_speed: Vec<f64> = steady.iter().filter_map(|c| c.speed).collect();
    let steady_w: Vec<f64> = steady.iter().filter_map(|c| c.yaw_rate).collect();
    let speed = estimate_or_single(&steady_speed, min_cycles).ok_or_else(|| {
        insufficient(
            "speed_m_s",
            "fewer than 2 cycles with a finite speed in the steady window",
        )
    })?;
    let w_est = estimate_or_single(&steady_w, min_cycles);

    // Turning radius.
    let mut turning_radius = None;
    if let Some(w) = w_est {
        if w.value.abs() < STRAIGHT_SIGMA * w.uncertainty || w.value == 0.0 {
            notes.push(format!(
                "straight swimming: yaw rate {:.3} ± {:.3} °/s is within {STRAIGHT_SIGMA} × its uncertainty: no turning_radius_m",
                w.value.to_degrees(),
                w.uncertainty.to_degrees()
            ));
        } else {
            let per_cycle: Vec<f64> = steady
                .iter()
                .filter_map(|c| Some(c.speed?.abs() / c.yaw_rate?.abs()))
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
                let stride = px.len().div_ceil(MAX_FIT_POINTS).max(1);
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
                    notes.push(format!(
                        "the steady window covers {:.0}° of arc (< 90°): turning_radius_m is the kinematic mean of U/|ω| per cycle, not a circle fit",
                        arc.to_degrees()
                    ));
                    Some(k)
                }
                _ => None,
            };
            match radius {
                Some(r) if r.value > r_max => notes.push(format!(
                    "straight swimming: radius {:.1} m exceeds {STRAIGHT_BODY_LENGTHS} body lengths ({r_max:.1} m): no turning_radius_m",
                    r.value
                )),
                other => turning_radius = other,
            }
        }
    }

    // Fin-tip amplitude.
    let mut amplitude = None;
    if let Some(lat) = tr.lateral {
        let amps: Vec<f64> = steady
            .iter()
            .filter_map(|c| cycle_amplitude(tr.t, lat, c.t0, c.t1))
            .collect();
        amplitude = estimate(&amps);
        if amplitude.is_none() {
            notes.push(
                "fewer than 2 steady cycles with a complete fin-tip signal: no fin_tip_amplitude_m"
                    .into(),
            );
        }
    }
    Ok(SwimEstimate {
        speed_m_s: speed,
        yaw_rate_rad_s: w_est,
        turning_radius_m: turning_radius,
        fin_tip_amplitude_m: amplitude,
        steady: steady_found,
        window_s: (from, to),
        cycles: steady.len(),
        periods_s: steady.iter().map(|c| c.t1 - c.t0).collect(),
        notes,
    })
}
