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
    steady_start_joint(&[(v, 0.0)]).map(|(k, tol)| (k, tol[0]))
}

/// The rule on several per-cycle series at once (each `(values, floor)`, all of one length):
/// the first index from which every series lies within `max(5 % of max(|mean|, floor), 3σ)` of
/// its mean from there on. The floor is the scale below which a series counts as zero (the
/// yaw rate of straight swimming), so that a mean near zero does not demand a zero tolerance.
pub(super) fn steady_start_joint(series: &[(&[f64], f64)]) -> Option<(usize, Vec<f64>)> {
    let n = series.first()?.0.len();
    if n < MIN_STEADY_CYCLES || series.iter().any(|(v, _)| v.len() != n) {
        return None;
    }
    let sigma: Vec<f64> = series
        .iter()
        .map(|(v, _)| {
            let tail = &v[n - (n / 2).max(3)..];
            let s2: f64 = tail
                .windows(3)
                .map(|w| (w[2] - 2.0 * w[1] + w[0]).powi(2))
                .sum();
            (s2 / (6.0 * (tail.len() - 2) as f64)).sqrt()
        })
        .collect();
    (0..=n - MIN_STEADY_CYCLES).find_map(|k0| {
        let mut tols = Vec::with_capacity(series.len());
        for ((v, floor), sg) in series.iter().zip(&sigma) {
            let w = &v[k0..];
            let m = mean(w);
            let tol = (STEADY_REL_TOL * m.abs().max(*floor)).max(STEADY_NOISE_K * sg);
            if !w.iter().all(|x| (x - m).abs() <= tol) {
                return None;
            }
            tols.push(tol);
        }
        Some((k0, tols))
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

    #[test]
    fn joint_rule_waits_for_every_series() {
        // Speed steady from the start, the second series (a yaw rate) settling later.
        let speed = vec![1.0; 30];
        let yaw: Vec<f64> = (0..30).map(|k| 0.1 * (1.0 - (-(k as f64)).exp())).collect();
        let (k_yaw, _) = steady_start(&yaw).unwrap();
        let (k, tol) = steady_start_joint(&[(&speed, 0.0), (&yaw, 0.0)]).unwrap();
        assert_eq!(k, k_yaw);
        assert!(k > 0 && tol.len() == 2);
        // A series near zero (straight swimming) is steady within 5 % of its floor.
        let wobble: Vec<f64> = (0..30).map(|k| 1e-9 * (k as f64).sin()).collect();
        assert!(steady_start(&wobble).is_none_or(|s| s.0 > 0));
        assert_eq!(steady_start_joint(&[(&wobble, 1e-3)]).map(|s| s.0), Some(0));
    }
}
