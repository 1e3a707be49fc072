//! Small dense linear algebra for the engine: an in-place Cholesky factorisation and solve on
//! row-major `n × n` slices, and planar vector helpers. Sized for ~10–40 unknowns; no allocation.

/// 2-D vector.
pub type V2 = [f64; 2];

/// `a + b`.
#[inline]
pub fn add(a: V2, b: V2) -> V2 {
    [a[0] + b[0], a[1] + b[1]]
}
/// `a - b`.
#[inline]
pub fn sub(a: V2, b: V2) -> V2 {
    [a[0] - b[0], a[1] - b[1]]
}
/// `s a`.
#[inline]
pub fn scale(a: V2, s: f64) -> V2 {
    [a[0] * s, a[1] * s]
}
/// Planar cross product `a × b` (z component).
#[inline]
pub fn cross(a: V2, b: V2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
/// `ẑ × a`.
#[inline]
pub fn perp(a: V2) -> V2 {
    [-a[1], a[0]]
}
/// Rotate `a` by the angle whose cosine and sine are `c`, `s`.
#[inline]
pub fn rot(c: f64, s: f64, a: V2) -> V2 {
    [c * a[0] - s * a[1], s * a[0] + c * a[1]]
}
/// Rotate `a` by minus the angle whose cosine and sine are `c`, `s` (world → body).
#[inline]
pub fn rot_t(c: f64, s: f64, a: V2) -> V2 {
    [c * a[0] + s * a[1], -s * a[0] + c * a[1]]
}

/// `(sin x, cos x)`: Taylor series to 1e-16 for |x| < 0.8 (joint angles are mostly small),
/// the library's `sin_cos` otherwise.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= 0.8 {
        return x.sin_cos();
    }
    let x2 = x * x;
    // sin: x Σ (−x²)^k/(2k+1)!, k ≤ 8; cos: Σ (−x²)^k/(2k)!, k ≤ 9.
    let s = x
        * (1.0
            + x2 * (-1.0 / 6.0
                + x2 * (1.0 / 120.0
                    + x2 * (-1.0 / 5040.0
                        + x2 * (1.0 / 362_880.0
                            + x2 * (-1.0 / 39_916_800.0
                                + x2 * (1.0 / 6_227_020_800.0
                                    + x2 * (-1.0 / 1_307_674_368_000.0
                                        + x2 * (1.0 / 355_687_428_096_000.0)))))))));
    let c = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0
                + x2 * (-1.0 / 720.0
                    + x2 * (1.0 / 40_320.0
                        + x2 * (-1.0 / 3_628_800.0
                            + x2 * (1.0 / 479_001_600.0
                                + x2 * (-1.0 / 87_178_291_200.0
                                    + x2 * (1.0 / 20_922_789_888_000.0
                                        + x2 * (-1.0 / 6_402_373_705_728_000.0)))))))));
    (s, c)
}

/// Symmetric 2×2 tensor `[xx, xy, yy]`.
pub type S2 = [f64; 3];

/// `T a` for a symmetric tensor.
#[inline]
pub fn smul(t: S2, a: V2) -> V2 {
    [t[0] * a[0] + t[1] * a[1], t[1] * a[0] + t[2] * a[1]]
}

/// World-frame tensor `R diag(dx, dy) Rᵀ` of a body-frame diagonal tensor.
#[inline]
pub fn rotate_diag(c: f64, s: f64, dx: f64, dy: f64) -> S2 {
    [
        dx * c * c + dy * s * s,
        (dx - dy) * c * s,
        dx * s * s + dy * c * c,
    ]
}

/// Dot product of equally long slices.
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// World-frame tensor `R T Rᵀ` of a body-frame symmetric tensor `T = [xx, xy, yy]`.
#[inline]
pub fn rotate_sym(c: f64, s: f64, t: S2) -> S2 {
    let (cc, ss, cs) = (c * c, s * s, c * s);
    [
        t[0] * cc - 2.0 * t[1] * cs + t[2] * ss,
        (t[0] - t[2]) * cs + t[1] * (cc - ss),
        t[0] * ss + 2.0 * t[1] * cs + t[2] * cc,
    ]
}

/// In-place Cholesky factorisation `A = L Lᵀ` of a row-major `n × n` matrix (only the lower
/// triangle is read). The strict lower triangle receives `L`; the diagonal receives `1/Lᵢᵢ`,
/// so that [`cholesky_solve`] needs no divisions. Returns `false` when `A` is not
/// (numerically) positive definite.
pub fn cholesky(a: &mut [f64], n: usize) -> bool {
    let a = &mut a[..n * n];
    for i in 0..n {
        let (done, rest) = a.split_at_mut(i * n);
        let row_i = &mut rest[..n];
        for j in 0..i {
            let row_j = &done[j * n..j * n + j + 1];
            let s = row_i[j] - dot(&row_i[..j], &row_j[..j]);
            row_i[j] = s * row_j[j];
        }
        let d = row_i[i] - dot(&row_i[..i], &row_i[..i]);
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        row_i[i] = 1.0 / d.sqrt();
    }
    true
}

/// Solve `L Lᵀ x = b` in place with a factor from [`cholesky`].
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    let l = &l[..n * n];
    let b = &mut b[..n];
    for i in 0..n {
        let row = &l[i * n..i * n + i + 1];
        b[i] = (b[i] - dot(&row[..i], &b[..i])) * row[i];
    }
    // Back substitution with Lᵀ, walking the rows of L (contiguous).
    for i in (0..n).rev() {
        let row = &l[i * n..i * n + i + 1];
        let bi = b[i] * row[i];
        b[i] = bi;
        for (bk, lk) in b[..i].iter_mut().zip(&row[..i]) {
            *bk -= lk * bi;
        }
    }
}

/// In-place LU factorisation with partial pivoting of a row-major `n × n` matrix; `false`
/// when singular.
pub fn lu_factor(a: &mut [f64], piv: &mut [usize], n: usize) -> bool {
    let a = &mut a[..n * n];
    let piv = &mut piv[..n];
    for k in 0..n {
        let mut p = k;
        for i in k + 1..n {
            if a[i * n + k].abs() > a[p * n + k].abs() {
                p = i;
            }
        }
        piv[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let d = a[k * n + k];
        if d == 0.0 || !d.is_finite() {
            return false;
        }
        let inv = 1.0 / d;
        // Rows below k against row k, as contiguous slices (same operations, no index checks).
        let (upper, lower) = a.split_at_mut((k + 1) * n);
        let row_k = &upper[k * n + k + 1..(k + 1) * n];
        for row_i in lower.chunks_exact_mut(n) {
            let f = row_i[k] * inv;
            row_i[k] = f;
            for (x, &r) in row_i[k + 1..].iter_mut().zip(row_k) {
                *x -= f * r;
            }
        }
    }
    true
}

/// Solve `A x = b` in place with the factor and pivots of [`lu_factor`].
pub fn lu_solve(a: &[f64], piv: &[usize], n: usize, b: &mut [f64]) {
    let a = &a[..n * n];
    let b = &mut b[..n];
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for i in 1..n {
        let row = &a[i * n..i * n + i];
        let mut s = b[i];
        for (&l, &x) in row.iter().zip(&b[..i]) {
            s -= l * x;
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let row = &a[i * n..(i + 1) * n];
        let mut s = b[i];
        for (&u, &x) in row[i + 1..].iter().zip(&b[i + 1..]) {
            s -= u * x;
        }
        b[i] = s / row[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_spd_system() {
        // A = B Bᵀ + I is SPD for any B.
        let n = 5;
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let mut s = if i == j { 1.0 } else { 0.0 };
                for k in 0..n {
                    s += ((i * 7 + k * 3) % 5) as f64 * ((j * 7 + k * 3) % 5) as f64 * 0.1;
                }
                a[i * n + j] = s;
            }
        }
        let x_true: Vec<f64> = (0..n).map(|i| i as f64 - 1.5).collect();
        let mut b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * x_true[j]).sum())
            .collect();
        let mut l = a.clone();
        assert!(cholesky(&mut l, n));
        cholesky_solve(&l, n, &mut b);
        for i in 0..n {
            assert!((b[i] - x_true[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn fast_sin_cos_matches_library() {
        for i in -2000..=2000 {
            let x = i as f64 * 1e-3;
            let (s, c) = sin_cos(x);
            assert!((s - x.sin()).abs() < 2e-16, "sin {x}");
            assert!((c - x.cos()).abs() < 2e-16, "cos {x}");
        }
    }

    #[test]
    fn rotation_round_trip() {
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let a = [1.2, -0.7];
        let b = rot_t(c, s, rot(c, s, a));
        assert!((a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15);
    }
}
