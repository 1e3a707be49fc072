//! Sampling and interpolation of the simulated series at an instrument's times: uniform
//! sample times, linear and cubic Hermite interpolation, angle wrapping.

use std::f64::consts::{PI, TAU};

/// Round to 1e-9 so that durations like 9.999999999999998 print as 10.0.
pub(super) fn round_clean(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

/// Uniform sample times `start + k / rate` up to `end` (rounded to 1 ns).
pub(super) fn sample_times(start: f64, rate: f64, end: f64) -> Vec<f64> {
    let n = ((end - start) * rate + 1e-6).floor();
    if n < 0.0 {
        return Vec::new();
    }
    (0..=n as usize)
        .map(|k| round_clean(start + k as f64 / rate))
        .filter(|&t| t <= end + 1e-9)
        .collect()
}

/// Interval of the increasing series `t` holding `tq`: index `k` with `t[k] ≤ tq ≤ t[k+1]`
/// and the fraction `w` (clamped to the ends).
pub(super) fn locate(t: &[f64], tq: f64) -> (usize, f64) {
    let n = t.len();
    if n < 2 {
        return (0, 0.0);
    }
    let k = t.partition_point(|&x| x <= tq).clamp(1, n - 1) - 1;
    let h = t[k + 1] - t[k];
    let w = if h > 0.0 {
        ((tq - t[k]) / h).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (k, w)
}

/// Linear interpolation.
pub(super) fn linear(t: &[f64], y: &[f64], tq: f64) -> f64 {
    if y.len() < 2 {
        return y.first().copied().unwrap_or(f64::NAN);
    }
    let (k, w) = locate(t, tq);
    y[k] + w * (y[k + 1] - y[k])
}

/// Finite-difference slope of `y` at sample `k` (central inside, one-sided at the ends).
pub(super) fn slope(t: &[f64], y: &[f64], k: usize) -> f64 {
    let n = y.len();
    let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
    if b > a {
        (y[b] - y[a]) / (t[b] - t[a])
    } else {
        0.0
    }
}

/// Cubic Hermite interpolation with slopes `dy` (or finite-difference slopes).
pub(super) fn hermite(t: &[f64], y: &[f64], dy: Option<&[f64]>, tq: f64) -> f64 {
    if y.len() < 2 {
        return y.first().copied().unwrap_or(f64::NAN);
    }
    let (k, w) = locate(t, tq);
    let h = t[k + 1] - t[k];
    let (m0, m1) = match dy {
        Some(d) => (d[k], d[k + 1]),
        None => (slope(t, y, k), slope(t, y, k + 1)),
    };
    let (w2, w3) = (w * w, w * w * w);
    let h00 = 2.0 * w3 - 3.0 * w2 + 1.0;
    let h10 = w3 - 2.0 * w2 + w;
    let h01 = -2.0 * w3 + 3.0 * w2;
    let h11 = w3 - w2;
    h00 * y[k] + h10 * h * m0 + h01 * y[k + 1] + h11 * h * m1
}

/// Angle wrapped into (−π, π].
pub(super) fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_half_open() {
        assert_eq!(wrap(PI), PI);
        assert!((wrap(-PI) - PI).abs() < 1e-15);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap(0.1) - 0.1).abs() < 1e-15);
    }

    #[test]
    fn hermite_is_exact_for_cubics() {
        let t: Vec<f64> = (0..6).map(|k| k as f64 * 0.5).collect();
        let f = |x: f64| 1.0 + x - 2.0 * x * x + 0.5 * x * x * x;
        let df = |x: f64| 1.0 - 4.0 * x + 1.5 * x * x;
        let y: Vec<f64> = t.iter().map(|&x| f(x)).collect();
        let d: Vec<f64> = t.iter().map(|&x| df(x)).collect();
        for q in [0.1, 0.77, 1.3, 2.49] {
            assert!((hermite(&t, &y, Some(&d), q) - f(q)).abs() < 1e-12);
        }
    }

    #[test]
    fn sample_times_stop_at_the_end() {
        let t = sample_times(0.0137, 50.0, 1.0);
        assert_eq!(t.len(), 50);
        assert_eq!(t[0], 0.0137);
        assert!(*t.last().unwrap() <= 1.0);
    }
}
