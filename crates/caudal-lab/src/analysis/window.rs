//! The steady-window rule on per-cycle values (module docs of [`crate::analysis`], "Steady
//! window"), the same for a simulated and a measured swim and for force and power logs.

use super::signal::mean;

/// Relative tolerance of the steady-window rule.
const STEADY_REL_TOL: f64 = 0.05;
/// Noise multiple of the steady-window rule.
const STEADY_NOISE_K: f64 = 3.0;
/// Cycles a steady window must hold.
pub(super) const MIN_STEADY_CYCLES: usize = 3;

/// The first index from which every value (per-cycle values in time order) lies within
/// `max(5 % of the mean, 3σ)` of the mean of the values from there on, with at least 3 values
/// left; also returns the tolerance. σ is the cycle-to-cycle noise of the last half (at least
/// 3) of the values from second differences, which a linear drift does not inflate.
pub(super) fn steady_start(v: &[f64]) -> Option<(usize, f64)> {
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
}
