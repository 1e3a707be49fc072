//! Beat-cycle detection (private to [`crate::analysis`]; [`detect_cycles`] is re-exported).

use super::signal::{finite_runs, line_fit, lowpass, median, sample_rate, Channel};

/// Hysteresis threshold as a fraction of the signal's RMS.
const HYST_RMS: f64 = 0.3;
/// Hysteresis threshold in units of the sample-to-sample noise σ.
const HYST_NOISE: f64 = 2.0;
/// The threshold never exceeds this fraction of the RMS (≈ 0.57 of a sinusoid's amplitude).
const HYST_CAP_RMS: f64 = 0.8;
/// Detected periods outside `[LO, HI] × median` are dropped as glitches.
const PERIOD_LO: f64 = 0.7;
const PERIOD_HI: f64 = 1.4;

/// Beat cycles as `(start, end)` times, s, in time order.
///
/// `NaN` samples (and time that does not increase) split the signal into stretches; no cycle
/// spans two stretches. Bridge short dropouts before calling (the analysis does).
///
/// - `frequency_hz = Some(f)`: each stretch is tiled with consecutive windows of length `1/f`
///   starting at its first sample; a partial window at the end is dropped.
/// - `None`: cycles run from one up-crossing to the next. Pass 1 removes a least-squares line
///   per stretch and finds up-crossings with hysteresis (the signal must go below `−h` and then
///   above `+h`; `h = max(0.3 RMS, 2σ)` capped at `0.8 RMS`, σ the sample-to-sample noise from
///   first differences); the crossing time is the mean of the first and last zero up-crossings
///   (linearly interpolated) in that transit. The median period `T₀` of pass 1 then sets pass 2:
///   the trend is the centred moving average over exactly `T₀` (linearly extrapolated over the
///   half-window at each end; a stretch shorter than 1.5 `T₀` keeps the straight-line
///   detrend), the residual is low-passed at `2/T₀` (zero-phase Butterworth), and up-crossings
///   are found again the same way. Cycles whose period lies outside 0.7–1.4 × the median are
///   dropped.
///
/// Returns no cycles (never panics) for empty, all-`NaN` or too-short input.
pub fn detect_cycles(t: &[f64], signal: &[f64], frequency_hz: Option<f64>) -> Vec<(f64, f64)> {
    let n = t.len().min(signal.len());
    let (t, signal) = (&t[..n], &signal[..n]);
    let runs = finite_runs(t, signal);
    if let Some(f) = frequency_hz {
        if !(f.is_finite() && f > 0.0) {
            return Vec::new();
        }
        let period = 1.0 / f;
        let mut out = Vec::new();
        for r in &runs {
            let (t0, t1) = (t[r.start], t[r.end - 1]);
            let mut k = 0usize;
            loop {
                let a = t0 + k as f64 * period;
                let b = a + period;
                if b > t1 + 1e-9 * period {
                    break;
                }
                out.push((a, b));
                k += 1;
            }
        }
        return out;
    }

    // Pass 1: straight-line detrend per stretch.
    let residual1: Vec<(usize, Vec<f64>)> = runs
        .iter()
        .filter(|r| r.len() >= 4)
        .map(|r| {
            let tt = &t[r.clone()];
            let vv = &signal[r.clone()];
            let (c, m) = line_fit(tt, vv);
            (
                r.start,
                tt.iter()
                    .zip(vv)
                    .map(|(ti, vi)| vi - (c + m * ti))
                    .collect(),
            )
        })
        .collect();
    let cross1 = crossings_all(t, &residual1);
    let periods1: Vec<f64> = cross1
        .iter()
        .flat_map(|c| c.windows(2).map(|w| w[1] - w[0]))
        .collect();
    let t0 = median(&periods1);
    if !(t0.is_finite() && t0 > 0.0) {
        return Vec::new();
    }

    // Pass 2: moving-average detrend over one period, low-pass at 2/T₀.
    let residual2: Vec<(usize, Vec<f64>)> = runs
        .iter()
        .filter(|r| r.len() >= 4)
        .map(|r| {
            let tt = &t[r.clone()];
            let vv = &signal[r.clone()];
            let trend = period_trend(tt, vv, r.clone(), t, signal, t0);
            let res: Vec<f64> = vv.iter().zip(&trend).map(|(v, m)| v - m).collect();
            let ratio = 2.0 / t0 / sample_rate(tt);
            let res = if ratio.is_finite() && ratio < 0.45 {
                lowpass(&res, ratio)
            } else {
                res
            };
            (r.start, res)
        })
        .collect();
    let cross2 = crossings_all(t, &residual2);
    let mut cycles: Vec<(f64, f64)> = cross2
        .iter()
        .flat_map(|c| c.windows(2).map(|w| (w[0], w[1])))
        .collect();
    let med = median(&cycles.iter().map(|c| c.1 - c.0).collect::<Vec<_>>());
    cycles.retain(|c| {
        let p = c.1 - c.0;
        p >= PERIOD_LO * med && p <= PERIOD_HI * med
    });
    cycles
}

/// The trend of one stretch: centred mean over exactly `period`, extrapolated linearly within
/// half a period of either end; a straight line when the stretch is shorter than 1.5 periods.
fn period_trend(
    tt: &[f64],
    vv: &[f64],
    range: std::ops::Range<usize>,
    t: &[f64],
    signal: &[f64],
    period: f64,
) -> Vec<f64> {
    let line = || {
        let (c, m) = line_fit(tt, vv);
        tt.iter().map(|ti| c + m * ti).collect::<Vec<_>>()
    };
    let (ts, te) = (tt[0], tt[tt.len() - 1]);
    if te - ts < 1.5 * period {
        return line();
    }
    let Some(ch) = Channel::new(t, signal, range) else {
        return line();
    };
    let h = 0.5 * period;
    let (lo, hi) = (ts + h, te - h);
    let (Some(m_lo), Some(m_lo2), Some(m_hi), Some(m_hi2)) = (
        ch.centred_mean(lo, period),
        ch.centred_mean(lo + 0.5 * h, period),
        ch.centred_mean(hi, period),
        ch.centred_mean(hi - 0.5 * h, period),
    ) else {
        return line();
    };
    let slope_lo = (m_lo2 - m_lo) / (0.5 * h);
    let slope_hi = (m_hi - m_hi2) / (0.5 * h);
    tt.iter()
        .map(|&ti| {
            if ti < lo {
                m_lo + slope_lo * (ti - lo)
            } else if ti > hi {
                m_hi + slope_hi * (ti - hi)
            } else {
                ch.centred_mean(ti, period).unwrap_or(f64::NAN)
            }
        })
        .collect()
}

/// Up-crossing times per stretch, with one hysteresis threshold for all stretches.
fn crossings_all(t: &[f64], residuals: &[(usize, Vec<f64>)]) -> Vec<Vec<f64>> {
    let all: Vec<f64> = residuals
        .iter()
        .flat_map(|(_, r)| r.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    if all.is_empty() {
        return Vec::new();
    }
    let rms = (all.iter().map(|v| v * v).sum::<f64>() / all.len() as f64).sqrt();
    let (mut sd, mut nd) = (0.0, 0usize);
    for (_, r) in residuals {
        for w in r.windows(2) {
            let d = w[1] - w[0];
            if d.is_finite() {
                sd += d * d;
                nd += 1;
            }
        }
    }
    let sigma = if nd > 0 {
        (sd / (2.0 * nd as f64)).sqrt()
    } else {
        0.0
    };
    let h = (HYST_RMS * rms)
        .max(HYST_NOISE * sigma)
        .min(HYST_CAP_RMS * rms);
    if !(h.is_finite() && h > 0.0) {
        return Vec::new();
    }
    residuals
        .iter()
        .map(|(start, r)| crossings(&t[*start..*start + r.len()], r, h))
        .collect()
}

/// Hysteresis up-crossings of one stretch.
fn crossings(t: &[f64], v: &[f64], h: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut armed = false;
    let mut first: Option<f64> = None;
    let mut last: Option<f64> = None;
    for i in 0..v.len() {
        let vi = v[i];
        if !vi.is_finite() {
            armed = false;
            continue;
        }
        if vi < -h {
            armed = true;
            first = None;
            last = None;
            continue;
        }
        if !armed {
            continue;
        }
        if i > 0 && v[i - 1] < 0.0 && vi >= 0.0 {
            let z = t[i - 1] + (t[i] - t[i - 1]) * (-v[i - 1]) / (vi - v[i - 1]);
            first.get_or_insert(z);
            last = Some(z);
        }
        if vi > h {
            if let (Some(a), Some(b)) = (first, last) {
                out.push(0.5 * (a + b));
            }
            armed = false;
            first = None;
            last = None;
        }
    }
    out
}
