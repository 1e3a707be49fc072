//! Sampled series: gap bridging, angle unwrapping, the zero-phase low-pass, derivatives and
//! exact-window averages (private to [`crate::analysis`]).

use std::f64::consts::{PI, SQRT_2};
use std::ops::Range;

/// Ranges `[start, end)` of samples that belong together. A sample counts when `valid[i]` and
/// its time is finite. A run of invalid samples between two valid ones is bridged (stays inside
/// the range) when the time between those two valid samples is at most `max_gap`; a longer
/// dropout, or time that does not increase, starts a new range. Ranges start and end on valid
/// samples.
pub(super) fn segments(t: &[f64], valid: &[bool], max_gap: f64) -> Vec<Range<usize>> {
    let n = t.len().min(valid.len());
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    let mut prev = 0usize;
    for i in 0..n {
        if !(valid[i] && t[i].is_finite()) {
            continue;
        }
        if let Some(s0) = start {
            let dt = t[i] - t[prev];
            let split = dt.is_nan() || dt <= 0.0 || (i > prev + 1 && dt > max_gap * (1.0 + 1e-9));
            if split {
                out.push(s0..prev + 1);
                start = Some(i);
            }
        } else {
            start = Some(i);
        }
        prev = i;
    }
    if let Some(s0) = start {
        out.push(s0..prev + 1);
    }
    out
}

/// `v` with its invalid samples inside `segs` filled by linear interpolation in time between
/// the neighbouring valid samples; `NaN` outside the segments. Also returns how many dropouts
/// (runs of invalid samples) were bridged.
pub(super) fn fill(
    t: &[f64],
    v: &[f64],
    valid: &[bool],
    segs: &[Range<usize>],
    len: usize,
) -> (Vec<f64>, usize) {
    let mut out = vec![f64::NAN; len];
    let mut bridged = 0;
    for r in segs {
        let mut last = r.start;
        for i in r.clone() {
            if !valid[i] {
                continue;
            }
            out[i] = v[i];
            if i > last + 1 {
                bridged += 1;
                let (ta, tb) = (t[last], t[i]);
                for j in last + 1..i {
                    let f = ((t[j] - ta) / (tb - ta)).clamp(0.0, 1.0);
                    out[j] = if t[j].is_finite() {
                        v[last] + f * (v[i] - v[last])
                    } else {
                        f64::NAN
                    };
                }
            }
            last = i;
        }
    }
    (out, bridged)
}

/// Angles unwrapped over their finite samples (each step chosen within ±π); `NaN` kept.
pub(super) fn unwrap(v: &[f64]) -> Vec<f64> {
    let mut out = vec![f64::NAN; v.len()];
    let mut prev: Option<f64> = None;
    for (o, &a) in out.iter_mut().zip(v) {
        if !a.is_finite() {
            continue;
        }
        let u = match prev {
            None => a,
            Some(p) => a - 2.0 * PI * ((a - p) / (2.0 * PI)).round(),
        };
        *o = u;
        prev = Some(u);
    }
    out
}

/// Maximal runs where both `t` and `v` are finite and `t` increases; runs of at least 2.
pub(super) fn finite_runs(t: &[f64], v: &[f64]) -> Vec<Range<usize>> {
    let n = t.len().min(v.len());
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for i in 0..n {
        let ok = t[i].is_finite() && v[i].is_finite();
        let cont = ok && i > 0 && start.is_some() && t[i] > t[i - 1];
        if cont {
            continue;
        }
        if let Some(s0) = start.take() {
            if i - s0 >= 2 {
                out.push(s0..i);
            }
        }
        if ok {
            start = Some(i);
        }
    }
    if let Some(s0) = start {
        if n - s0 >= 2 {
            out.push(s0..n);
        }
    }
    out
}

/// Mean sample rate of a run, Hz (`NaN` for fewer than 2 samples).
pub(super) fn sample_rate(t: &[f64]) -> f64 {
    if t.len() < 2 {
        return f64::NAN;
    }
    (t.len() - 1) as f64 / (t[t.len() - 1] - t[0])
}

/// Median of the positive steps of `t` (`NaN` if none).
pub(super) fn median_step(t: &[f64]) -> f64 {
    let d: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    median(&d)
}

/// Median (`NaN` if empty).
pub(super) fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Mean (`NaN` if empty).
pub(super) fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// Zero-phase low-pass of a finite, uniformly sampled series: a second-order Butterworth
/// (bilinear transform, pre-warped) run forward then backward, so the response is
/// `1 / (1 + (f/fc)^4)` with no phase shift. `ratio` = cutoff / sample rate (clamped to 0.45).
/// The ends are padded by odd reflection over `3 / ratio` samples (three cutoff periods) and
/// the filter starts in its steady state, so edges do not ring.
pub(super) fn lowpass(x: &[f64], ratio: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 || !(ratio.is_finite() && ratio > 0.0) {
        return x.to_vec();
    }
    let ratio = ratio.min(0.45);
    let k = (PI * ratio).tan();
    let norm = 1.0 / (1.0 + SQRT_2 * k + k * k);
    let b0 = k * k * norm;
    let b1 = 2.0 * b0;
    let b2 = b0;
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - SQRT_2 * k + k * k) * norm;
    let pad = ((3.0 / ratio).ceil() as usize).min(n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    for j in (1..=pad).rev() {
        ext.push(2.0 * x[0] - x[j]);
    }
    ext.extend_from_slice(x);
    for j in 1..=pad {
        ext.push(2.0 * x[n - 1] - x[n - 1 - j]);
    }
    let run = |v: &mut Vec<f64>| {
        let x0 = v[0];
        let mut z2 = (b2 - a2) * x0;
        let mut z1 = (b1 - a1) * x0 + z2;
        for s in v.iter_mut() {
            let xi = *s;
            let y = b0 * xi + z1;
            z1 = b1 * xi - a1 * y + z2;
            z2 = b2 * xi - a2 * y;
            *s = y;
        }
    };
    run(&mut ext);
    ext.reverse();
    run(&mut ext);
    ext.reverse();
    ext[pad..pad + n].to_vec()
}

/// Derivative by central differences on the actual time stamps (one-sided at the ends).
pub(super) fn derivative(t: &[f64], v: &[f64]) -> Vec<f64> {
    let n = t.len().min(v.len());
    if n < 2 {
        return vec![f64::NAN; n];
    }
    (0..n)
        .map(|i| {
            let (a, b) = if i == 0 {
                (0, 1)
            } else if i == n - 1 {
                (n - 2, n - 1)
            } else {
                (i - 1, i + 1)
            };
            (v[b] - v[a]) / (t[b] - t[a])
        })
        .collect()
}

/// Least-squares straight line through `(t, v)`: `(intercept at t = 0, slope)`.
pub(super) fn line_fit(t: &[f64], v: &[f64]) -> (f64, f64) {
    let n = t.len().min(v.len()) as f64;
    let tm = t.iter().sum::<f64>() / n;
    let vm = v.iter().sum::<f64>() / n;
    let mut stt = 0.0;
    let mut stv = 0.0;
    for (&ti, &vi) in t.iter().zip(v) {
        stt += (ti - tm) * (ti - tm);
        stv += (ti - tm) * (vi - vm);
    }
    let slope = if stt > 0.0 { stv / stt } else { 0.0 };
    (vm - slope * tm, slope)
}

/// A finite, time-increasing series treated as piecewise linear, with its running integral, so
/// that values and averages over any window inside it are exact for that interpolant.
pub(super) struct Channel {
    t: Vec<f64>,
    v: Vec<f64>,
    c: Vec<f64>,
    /// Built from a running integral: `c` is interpolated linearly between samples (`v` unused).
    from_integral: bool,
}

impl Channel {
    /// From the samples of `t`, `v` in `range` that are finite and increase in time; `None`
    /// when fewer than 2 remain.
    pub(super) fn new(t: &[f64], v: &[f64], range: Range<usize>) -> Option<Self> {
        let mut tt = Vec::with_capacity(range.len());
        let mut vv = Vec::with_capacity(range.len());
        for i in range {
            if t[i].is_finite() && v[i].is_finite() && tt.last().is_none_or(|&l| t[i] > l) {
                tt.push(t[i]);
                vv.push(v[i]);
            }
        }
        if tt.len() < 2 {
            return None;
        }
        let mut c = Vec::with_capacity(tt.len());
        c.push(0.0);
        for k in 1..tt.len() {
            let prev = c[k - 1];
            c.push(prev + 0.5 * (tt[k] - tt[k - 1]) * (vv[k] + vv[k - 1]));
        }
        Some(Channel {
            t: tt,
            v: vv,
            c,
            from_integral: false,
        })
    }

    /// From a running integral `c` of the quantity (a simulator's quadrature, exact at the
    /// samples), over the samples of `range` that are finite and increase in time; averages
    /// are then exact between samples and linear within a step. `None` when fewer than 2 remain.
    pub(super) fn from_integral(t: &[f64], c: &[f64], range: Range<usize>) -> Option<Self> {
        let mut tt = Vec::with_capacity(range.len());
        let mut cc = Vec::with_capacity(range.len());
        for i in range {
            if t[i].is_finite() && c[i].is_finite() && tt.last().is_none_or(|&l| t[i] > l) {
                tt.push(t[i]);
                cc.push(c[i]);
            }
        }
        (tt.len() >= 2).then_some(Channel {
            t: tt,
            v: Vec::new(),
            c: cc,
            from_integral: true,
        })
    }

    /// First time.
    pub(super) fn start(&self) -> f64 {
        self.t[0]
    }

    /// Last time.
    pub(super) fn end(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// The sample times.
    pub(super) fn times(&self) -> &[f64] {
        &self.t
    }

    fn locate(&self, tau: f64) -> Option<usize> {
        let eps = 1e-9 * (1.0 + tau.abs());
        if !tau.is_finite() || tau < self.start() - eps || tau > self.end() + eps {
            return None;
        }
        let k = self.t.partition_point(|&x| x <= tau).saturating_sub(1);
        Some(k.min(self.t.len() - 2))
    }

    fn integral(&self, tau: f64) -> Option<f64> {
        let k = self.locate(tau)?;
        let h = tau - self.t[k];
        if self.from_integral {
            return Some(self.c[k] + (self.c[k + 1] - self.c[k]) * h / (self.t[k + 1] - self.t[k]));
        }
        let vt = self.v[k] + (self.v[k + 1] - self.v[k]) * h / (self.t[k + 1] - self.t[k]);
        Some(self.c[k] + 0.5 * h * (self.v[k] + vt))
    }

    /// Time average over `[a, b]` (`None` unless the window lies inside and `b > a`).
    pub(super) fn mean(&self, a: f64, b: f64) -> Option<f64> {
        if b <= a {
            return None;
        }
        Some((self.integral(b)? - self.integral(a)?) / (b - a))
    }

    /// Average over the window of length `w` centred on `tau`.
    pub(super) fn centred_mean(&self, tau: f64, w: f64) -> Option<f64> {
        self.mean(tau - 0.5 * w, tau + 0.5 * w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_bridge_short_dropouts_and_split_long_ones() {
        let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.01).collect();
        let mut valid = vec![true; 20];
        valid[3] = false; // 0.02 s between neighbours: bridged
        for v in &mut valid[8..14] {
            *v = false; // 0.07 s: split
        }
        valid[19] = false;
        let segs = segments(&t, &valid, 0.05);
        assert_eq!(segs, vec![0..8, 14..19]);
        let v: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        let (f, bridged) = fill(&t, &v, &valid, &segs, 20);
        assert_eq!(bridged, 1);
        assert!((f[3] - 0.06).abs() < 1e-12);
        assert!(f[10].is_nan() && f[19].is_nan());
        // With max_gap 0 nothing is bridged, but consecutive samples stay together.
        assert_eq!(segments(&t, &valid, 0.0), vec![0..3, 4..8, 14..19]);
        assert!(segments(&[], &[], 0.1).is_empty());
    }

    #[test]
    fn unwrap_removes_two_pi_jumps() {
        let raw: Vec<f64> = (0..50)
            .map(|k| {
                let a = 0.3 * k as f64;
                (a + PI).rem_euclid(2.0 * PI) - PI
            })
            .collect();
        let mut raw = raw;
        raw[7] = f64::NAN;
        let u = unwrap(&raw);
        for (k, v) in u.iter().enumerate() {
            if k != 7 {
                assert!((v - 0.3 * k as f64).abs() < 1e-9, "{k}: {v}");
            }
        }
        assert!(u[7].is_nan());
    }

    #[test]
    fn lowpass_keeps_dc_halves_power_at_cutoff_and_has_no_phase() {
        let n = 4000;
        let fs = 100.0;
        let fc = 2.0;
        assert!(lowpass(&vec![3.5; 100], fc / fs)
            .iter()
            .all(|v| (v - 3.5).abs() < 1e-9));
        let x: Vec<f64> = (0..n)
            .map(|k| (2.0 * PI * fc * k as f64 / fs).sin())
            .collect();
        let y = lowpass(&x, fc / fs);
        // Forward–backward second order: |H|² = 1/(1 + (f/fc)⁴) = 1/2 at fc, zero phase.
        let mid = &y[1000..3000];
        let xm = &x[1000..3000];
        let gain = mid.iter().zip(xm).map(|(a, b)| a * b).sum::<f64>()
            / xm.iter().map(|b| b * b).sum::<f64>();
        assert!((gain - 0.5).abs() < 0.01, "{gain}");
        let quad = mid
            .iter()
            .enumerate()
            .map(|(k, a)| a * (2.0 * PI * fc * (k + 1000) as f64 / fs).cos())
            .sum::<f64>();
        assert!(quad.abs() < 0.01 * mid.len() as f64, "phase {quad}");
        // A straight line passes unchanged, ends included (odd reflection).
        let line: Vec<f64> = (0..300).map(|k| 0.1 * k as f64 - 2.0).collect();
        let yl = lowpass(&line, 0.05);
        assert!(line.iter().zip(&yl).all(|(a, b)| (a - b).abs() < 1e-6));
        assert!(lowpass(&[], 0.1).is_empty());
        assert_eq!(lowpass(&[1.0, 2.0], 0.1), vec![1.0, 2.0]);
    }

    #[test]
    fn channel_averages_are_exact_for_the_interpolant() {
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.1).collect();
        let v: Vec<f64> = t.iter().map(|t| 3.0 * t + 1.0).collect();
        let ch = Channel::new(&t, &v, 0..11).unwrap();
        let m = ch.mean(0.25, 0.75).unwrap();
        assert!((m - (3.0 * 0.5 + 1.0)).abs() < 1e-12);
        assert!((ch.centred_mean(0.5, 0.4).unwrap() - 2.5).abs() < 1e-12);
        assert!(ch.mean(-0.1, 0.5).is_none() && ch.mean(0.5, 0.5).is_none());
        assert!(Channel::new(&t, &[f64::NAN; 11], 0..11).is_none());
        // The same averages from the running integral 1.5 t² + t.
        let c: Vec<f64> = t.iter().map(|t| 1.5 * t * t + t).collect();
        let ci = Channel::from_integral(&t, &c, 0..11).unwrap();
        assert!((ci.mean(0.2, 0.8).unwrap() - ch.mean(0.2, 0.8).unwrap()).abs() < 1e-12);
        assert!(ci.mean(-0.1, 0.5).is_none());
        assert!(derivative(&t, &v).iter().all(|d| (d - 3.0).abs() < 1e-9));
        assert!((median(&[3.0, 1.0, 2.0, 10.0]) - 2.5).abs() < 1e-12);
        assert!(median(&[]).is_nan());
    }
}
