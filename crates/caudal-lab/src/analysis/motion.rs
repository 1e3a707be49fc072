//! The motion-capture side: the body track bridged over dropouts (yaw unwrapped, or the course
//! in its place), the fin-tip marker and its lateral offset in the body frame, the filtered
//! velocity, and the take's cycles handed to the swim estimator ([`super::swim`]).

use std::f64::consts::PI;
use std::ops::Range;

use super::cycles::detect_cycles;
use super::signal::{self, derivative, fill, lowpass, mean, median_step, segments, unwrap};
use super::swim::{swim_cycles, Track};
use super::uncertainty::{estimate, scaled};
use super::{insufficient, positive, validate, AnalysisSettings, Metrics, VelocitySeries};
use crate::data::{Estimate, MotionTake, PointTrack, PoseTrack};
use crate::error::LabError;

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

fn find_by_name<'a, T>(items: &'a [T], name: &str, get: impl Fn(&T) -> &str) -> Option<&'a T> {
    items
        .iter()
        .find(|i| get(i) == name)
        .or_else(|| items.iter().find(|i| get(i).eq_ignore_ascii_case(name)))
}

/// Motion metrics into `m`; returns the beat frequency used (given or detected), Hz.
pub(super) fn analyze_motion(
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

    let track = Track {
        t: &prep.t,
        x: &prep.x,
        y: &prep.y,
        heading: &prep.psi,
        segs: &prep.segs,
        lateral: lateral.as_deref(),
    };
    let sw = swim_cycles(&track, &found, period, s.body_length_m, 2)?;
    m.notes.extend(sw.notes);
    if sw.steady {
        m.steady_from_s = Some(sw.window_s.0);
        m.steady_to_s = Some(sw.window_s.1);
    }
    m.cycles = sw.cycles;

    // Frequency.
    let beat_hz = match s.frequency_hz {
        Some(f) => {
            m.frequency_hz = Some(Estimate {
                value: f,
                uncertainty: 0.0,
                samples: sw.cycles,
            });
            m.notes.push(format!(
                "beat frequency given ({f} Hz): cycles tiled at its period"
            ));
            f
        }
        None => {
            if let Some(tp) = estimate(&sw.periods_s) {
                m.frequency_hz = Some(Estimate {
                    value: 1.0 / tp.value,
                    uncertainty: tp.uncertainty / (tp.value * tp.value),
                    samples: tp.samples,
                });
            }
            1.0 / period
        }
    };
    m.speed_m_s = Some(sw.speed_m_s);
    if prep.has_yaw {
        m.yaw_rate_deg_s = sw.yaw_rate_rad_s.map(|e| scaled(e, 180.0 / PI));
    } else {
        m.notes
            .push("no yaw: no yaw_rate_deg_s (the course rate sets the radius only)".into());
    }
    m.turning_radius_m = sw.turning_radius_m;
    m.fin_tip_amplitude_m = sw.fin_tip_amplitude_m;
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
