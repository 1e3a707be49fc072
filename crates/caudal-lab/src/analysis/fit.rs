//! Least squares: a small dense solver and the per-cycle harmonic fit of the fin-tip amplitude
//! (private to [`crate::analysis`]).

/// Solves the square system `a · x = b` by Gaussian elimination with partial pivoting; `None`
/// when a pivot is negligible against the matrix's largest entry (singular or nearly so).
pub(super) fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    if a.len() != n || a.iter().any(|r| r.len() != n) {
        return None;
    }
    let scale = a
        .iter()
        .flat_map(|r| r.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    for col in 0..n {
        let p = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        if a[p][col].abs() <= 1e-13 * scale {
            return None;
        }
        a.swap(col, p);
        b.swap(col, p);
        for r in col + 1..n {
            let f = a[r][col] / a[col][col];
            for c in col..n {
                a[r][c] -= f * a[col][c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let mut s = b[r];
        for c in r + 1..n {
            s -= a[r][c] * x[c];
        }
        x[r] = s / a[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}
pub(super) fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let x = solve(a.iter().map(|r| r.to_vec()).collect(), b.to_vec())?;
    Some([x[0], x[1], x[2]])
}
/// Harmonics of the per-cycle fit of [`cycle_amplitude`].
const HARMONICS: usize = 3;

/// Half the peak-to-peak, over one cycle `[t0, t1]`, of the periodic part of the least-squares fit
/// `c₀ + c₁ τ + Σₖ₌₁..H (aₖ cos kθ + bₖ sin kθ)`, `θ = 2π (t − t0)/(t1 − t0)`, to the samples
/// inside the cycle (`H = 3`, fewer when the cycle holds fewer than `4 (H + 1)` samples; the linear
/// drift `c₁ τ` is fitted but left out of the peak-to-peak). The periodic part is evaluated at 512
/// phases and its extremes refined by parabolic interpolation. `None` with a non-finite sample in
/// the cycle or fewer than 8.
pub(super) fn cycle_amplitude(t: &[f64], v: &[f64], t0: f64, t1: f64) -> Option<f64> {
    let period = t1 - t0;
    if !(period.is_finite() && period > 0.0) {
        return None;
    }
    let idx: Vec<usize> = (0..t.len().min(v.len()))
        .filter(|&i| t[i] >= t0 && t[i] <= t1)
        .collect();
    if idx.len() < 8 || idx.iter().any(|&i| !v[i].is_finite()) {
        return None;
    }
    let h = HARMONICS.min(idx.len() / 4 - 1);
    let np = 2 + 2 * h;
    let basis = |ti: f64| -> Vec<f64> {
        let th = 2.0 * std::f64::consts::PI * (ti - t0) / period;
        let mut row = vec![1.0, (ti - t0) / period - 0.5];
        for k in 1..=h {
            let (s, c) = (k as f64 * th).sin_cos();
            row.push(c);
            row.push(s);
        }
        row
    };
    let mut ata = vec![vec![0.0; np]; np];
    let mut atb = vec![0.0; np];
    for &i in &idx {
        let row = basis(t[i]);
        for a in 0..np {
            for b in 0..np {
                ata[a][b] += row[a] * row[b];
            }
            atb[a] += row[a] * v[i];
        }
    }
    let c = solve(ata, atb)?;
    let periodic = |th: f64| -> f64 {
        (1..=h)
            .map(|k| {
                let (s, co) = (k as f64 * th).sin_cos();
                c[2 * k] * co + c[2 * k + 1] * s
            })
            .sum()
    };
    const PHASES: usize = 512;
    let step = 2.0 * std::f64::consts::PI / PHASES as f64;
    let y: Vec<f64> = (0..PHASES).map(|j| periodic(j as f64 * step)).collect();
    // The extreme on the grid, refined by the parabola through it and its neighbours.
    let refine = |j: usize| -> f64 {
        let (a, b, c) = (y[(j + PHASES - 1) % PHASES], y[j], y[(j + 1) % PHASES]);
        let den = a - 2.0 * b + c;
        if den.abs() < 1e-300 {
            return b;
        }
        let d = (0.5 * (a - c) / den).clamp(-1.0, 1.0);
        b - 0.25 * (a - c) * d
    };
    let jmax = (0..PHASES)
        .max_by(|&i, &j| y[i].total_cmp(&y[j]))
        .unwrap_or(0);
    let jmin = (0..PHASES)
        .min_by(|&i, &j| y[i].total_cmp(&y[j]))
        .unwrap_or(0);
    let (hi, lo) = (refine(jmax), refine(jmin));
    let a = 0.5 * (hi - lo);
    a.is_finite().then_some(a)
}
#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn solve_inverts_and_refuses_singular() {
        let x = solve(
            vec![
                vec![4.0, 1.0, 0.0],
                vec![1.0, 3.0, 1.0],
                vec![0.0, 1.0, 2.0],
            ],
            vec![1.0, 2.0, 3.0],
        )
        .unwrap();
        let r = [
            4.0 * x[0] + x[1] - 1.0,
            x[0] + 3.0 * x[1] + x[2] - 2.0,
            x[1] + 2.0 * x[2] - 3.0,
        ];
        assert!(r.iter().all(|v| v.abs() < 1e-12));
        assert!(solve3(
            [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]],
            [1.0; 3]
        )
        .is_none());
        assert!(solve(vec![], vec![1.0]).is_none());
    }

    #[test]
    fn cycle_amplitude_is_exact_for_harmonics_and_ignores_drift() {
        let (t0, t1) = (0.3, 1.1);
        let t: Vec<f64> = (0..200).map(|k| k as f64 / 120.0).collect();
        let w = 2.0 * PI / (t1 - t0);
        // Pure sinusoid of amplitude 0.05 on a drift: 0.05.
        let v: Vec<f64> = t
            .iter()
            .map(|&t| 0.05 * (w * t + 0.4).sin() + 0.2 * t - 0.1)
            .collect();
        let a = cycle_amplitude(&t, &v, t0, t1).unwrap();
        assert!((a - 0.05).abs() < 1e-9, "{a}");
        // With a third harmonic the peak-to-peak of the waveform is kept: sin θ + (1/3) sin 3θ
        // has its extremes at θ = π/4, 5π/4, where it is ±2√2/3.
        let v: Vec<f64> = t
            .iter()
            .map(|&t| {
                let th = w * (t - t0);
                th.sin() + (3.0 * th).sin() / 3.0
            })
            .collect();
        let a = cycle_amplitude(&t, &v, t0, t1).unwrap();
        assert!((a - 2.0 * 2f64.sqrt() / 3.0).abs() < 1e-7, "{a}");
        assert!(cycle_amplitude(&t, &v, 0.0, 0.03).is_none());
        assert!(cycle_amplitude(&t, &v, 1.0, 0.5).is_none());
    }
}
