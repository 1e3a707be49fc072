//! The uncertainty rule of every estimate (module docs of [`crate::analysis`], "Uncertainty"):
//! `u = max(half-spread, t₉₅ s/√n)` over cycles or runs, first-order propagation in quadrature,
//! and the merge of repeated runs.

use crate::data::Estimate;

/// Two-sided 95 % Student-t quantile for `dof` degrees of freedom (table to 30, then
/// `1.96 + 2.4/dof`, within 0.002 of the exact value).
pub(super) fn t95(dof: usize) -> f64 {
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

/// The uncertainty rule: `max(half-spread, t₉₅ s/√n)`; `None` for fewer than 2 values or a
/// non-finite one.
pub fn estimate(values: &[f64]) -> Option<Estimate> {
    if values.len() < 2 {
        return None;
    }
    let mut e = Estimate::from_samples(values)?;
    let n = values.len() as f64;
    let var = values.iter().map(|v| (v - e.value).powi(2)).sum::<f64>() / (n - 1.0);
    e.uncertainty = e.uncertainty.max(t95(values.len() - 1) * (var / n).sqrt());
    Some(e)
}

/// `k · e` (value and uncertainty scaled).
pub(super) fn scaled(e: Estimate, k: f64) -> Estimate {
    Estimate {
        value: e.value * k,
        uncertainty: e.uncertainty * k.abs(),
        samples: e.samples,
    }
}

/// `k · a / b` with relative uncertainties in quadrature.
pub(super) fn ratio(a: Estimate, b: Estimate, k: f64) -> Option<Estimate> {
    let value = k * a.value / b.value;
    let rel = ((a.uncertainty / a.value).powi(2) + (b.uncertainty / b.value).powi(2)).sqrt();
    let u = (value * rel).abs();
    (value.is_finite() && u.is_finite()).then_some(Estimate {
        value,
        uncertainty: u,
        samples: a.samples.min(b.samples),
    })
}

/// One metric over repeated runs ([`crate::analysis::combine_runs`]): the rule above over the
/// runs' values, never below the RMS of the runs' own uncertainties.
pub(super) fn combine(vals: &[Estimate]) -> Option<Estimate> {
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
    }
}
