//! Force and power logs: exact time averages over whole beat cycles and their steady window
//! (module docs of [`crate::analysis`], "Thrust and power"). [`estimate_log`] is the same rule
//! for a simulator's quadratures.

use super::cycles::detect_cycles;
use super::insufficient;
use super::signal::{fill, finite_runs, median_step, segments, Channel};
use super::uncertainty::estimate;
use super::window::steady_start;
use super::AnalysisSettings;
use crate::data::Estimate;
use crate::error::LabError;

/// Logs bridge at least this many median sample intervals.
const LOG_MIN_GAP_STEPS: f64 = 2.5;

/// The values of a log: samples of the quantity, or its running integral (a simulator's
/// quadrature, whose differences are exact cycle integrals).
#[derive(Clone, Copy, Debug)]
pub enum LogValues<'a> {
    /// The quantity at each time stamp (interpolated linearly between them).
    Samples(&'a [f64]),
    /// `∫₀ᵗ` of the quantity at each time stamp.
    RunningIntegral(&'a [f64]),
}

/// A log's mean over whole beat cycles of its steady window.
#[derive(Clone, Debug, PartialEq)]
pub struct LogEstimate {
    /// The mean and its uncertainty over the cycles of the window.
    pub value: Estimate,
    /// Whether the steady rule found a window (else all cycles are used).
    pub steady: bool,
    /// The window averaged, s.
    pub window_s: (f64, f64),
    /// Beat cycles in the window.
    pub cycles: usize,
    /// What was assumed.
    pub notes: Vec<String>,
}

/// The per-cycle means of a log with cycles tiled at `1 / frequency_hz` from its first sample,
/// and their steady window and estimate (the rule of the force and power logs). `NaN` values
/// split the log; no cycle spans a split.
///
/// Errors: [`LabError::Invalid`] for a frequency that is not finite and positive;
/// [`LabError::Insufficient`] (`log`) with fewer than 2 whole cycles.
pub fn estimate_log(
    t: &[f64],
    values: LogValues,
    frequency_hz: f64,
) -> Result<LogEstimate, LabError> {
    if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
        return Err(LabError::Invalid {
            field: "frequency_hz".into(),
            value: frequency_hz,
            allowed: "finite and > 0".into(),
        });
    }
    let v = match values {
        LogValues::Samples(v) | LogValues::RunningIntegral(v) => v,
    };
    let n = t.len().min(v.len());
    let (t, v) = (&t[..n], &v[..n]);
    let runs = finite_runs(t, v);
    let chans: Vec<Channel> = runs
        .iter()
        .filter_map(|r| match values {
            LogValues::Samples(_) => Channel::new(t, v, r.clone()),
            LogValues::RunningIntegral(_) => Channel::from_integral(t, v, r.clone()),
        })
        .collect();
    let cycles = detect_cycles(t, v, Some(frequency_hz));
    let per = per_cycle(&chans, &cycles);
    if per.len() < 2 {
        return Err(insufficient(
            "log",
            format!(
                "{} whole beat cycle(s) of {} s; at least 2 are needed",
                per.len(),
                1.0 / frequency_hz
            ),
        ));
    }
    let mut notes = Vec::new();
    steady_mean(&per, "log", &mut notes).map(|mut e| {
        e.notes = notes;
        e
    })
}

/// `(start, end, mean)` of each cycle that lies inside one channel.
fn per_cycle(chans: &[Channel], cycles: &[(f64, f64)]) -> Vec<(f64, f64, f64)> {
    cycles
        .iter()
        .filter_map(|&(a, b)| {
            chans
                .iter()
                .find(|c| c.start() <= a + 1e-12 && b - 1e-12 <= c.end())
                .and_then(|c| c.mean(a, b))
                .map(|m| (a, b, m))
        })
        .collect()
}

/// The steady rule on per-cycle means, then their estimate.
fn steady_mean(
    per: &[(f64, f64, f64)],
    what: &str,
    notes: &mut Vec<String>,
) -> Result<LogEstimate, LabError> {
    let vals: Vec<f64> = per.iter().map(|p| p.2).collect();
    let (k0, steady) = match steady_start(&vals) {
        Some((k0, _)) => {
            notes.push(format!(
                "{what} log steady from {:.3} s to {:.3} s ({} beat cycles)",
                per[k0].0,
                per[per.len() - 1].1,
                per.len() - k0
            ));
            (k0, true)
        }
        None => {
            notes.push(format!(
                "{what} log never steady (per-cycle means vary beyond max(5 %, 3σ)): mean over all {} cycles",
                per.len()
            ));
            (0, false)
        }
    };
    let value =
        estimate(&vals[k0..]).ok_or_else(|| insufficient(what, "non-finite per-cycle means"))?;
    Ok(LogEstimate {
        value,
        steady,
        window_s: (per[k0].0, per[per.len() - 1].1),
        cycles: per.len() - k0,
        notes: Vec::new(),
    })
}

/// A measured log's per-beat-cycle means over its steady part: dropouts bridged, cycles tiled at
/// the beat (or pairs of the log's own ripple cycles without one).
pub(super) fn analyze_log(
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
    let per = per_cycle(&chans, &cycles);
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
    steady_mean(&per, what, notes)
        .map(|e| e.value)
        .map_err(|_| insufficient(quantity, "non-finite per-cycle means"))
}
