//! The turning-circle fit (re-exported as [`crate::analysis::circle_fit`]).

use super::fit::solve3;

/// Least-squares circle through points: centre x, centre y, radius.
///
/// The points (pairs with a non-finite coordinate are skipped) are centred on their centroid and
/// scaled by their RMS distance from it. The algebraic (Kåsa) fit — linear least squares of
/// `x² + y² + D x + E y + F = 0` — gives the start, and a Levenberg–Marquardt-damped
/// Gauss–Newton iteration then minimises the geometric residuals `|p − c| − r` (up to 200
/// steps, until the step is below 1e-13 of the scale). Exact on noiseless points of any arc;
/// `None` for fewer than 3 points, collinear points, or a non-finite result.
pub fn circle_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64, f64)> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sc = (pts
        .iter()
        .map(|p| (p.0 - mx).powi(2) + (p.1 - my).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    if !(sc.is_finite() && sc > 0.0) {
        return None;
    }
    let q: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| ((p.0 - mx) / sc, (p.1 - my) / sc))
        .collect();

    // Kåsa: rows [x, y, 1], right-hand side −(x² + y²).
    let mut ata = [[0.0; 3]; 3];
    let mut atb = [0.0; 3];
    for &(u, v) in &q {
        let row = [u, v, 1.0];
        let rhs = -(u * u + v * v);
        for i in 0..3 {
            for j in 0..3 {
                ata[i][j] += row[i] * row[j];
            }
            atb[i] += row[i] * rhs;
        }
    }
    let [d, e, f] = solve3(ata, atb)?;
    let (mut a, mut b) = (-0.5 * d, -0.5 * e);
    let r2 = a * a + b * b - f;
    if !(r2.is_finite() && r2 > 0.0) {
        return None;
    }
    let mut r = r2.sqrt();

    let cost = |a: f64, b: f64, r: f64| -> f64 {
        q.iter()
            .map(|&(u, v)| ((u - a).hypot(v - b) - r).powi(2))
            .sum()
    };
    let mut c0 = cost(a, b, r);
    let mut lambda = 1e-3;
    for _ in 0..200 {
        let mut jtj = [[0.0; 3]; 3];
        let mut jtr = [0.0; 3];
        for &(u, v) in &q {
            let dist = (u - a).hypot(v - b);
            let g = if dist > 0.0 {
                [-(u - a) / dist, -(v - b) / dist, -1.0]
            } else {
                [0.0, 0.0, -1.0]
            };
            let res = dist - r;
            for i in 0..3 {
                for j in 0..3 {
                    jtj[i][j] += g[i] * g[j];
                }
                jtr[i] += g[i] * res;
            }
        }
        let mut accepted = None;
        while lambda < 1e12 {
            let mut m = jtj;
            for (i, row) in m.iter_mut().enumerate() {
                row[i] += lambda * jtj[i][i].max(1e-12);
            }
            if let Some(step) = solve3(m, [-jtr[0], -jtr[1], -jtr[2]]) {
                let (na, nb, nr) = (a + step[0], b + step[1], r + step[2]);
                let c1 = cost(na, nb, nr);
                if c1 <= c0 {
                    accepted = Some((na, nb, nr, c1, step));
                    lambda = (lambda * 0.1).max(1e-12);
                    break;
                }
            }
            lambda *= 10.0;
        }
        let Some((na, nb, nr, c1, step)) = accepted else {
            break;
        };
        a = na;
        b = nb;
        r = nr;
        c0 = c1;
        let size = step.iter().map(|s| s * s).sum::<f64>().sqrt();
        if size < 1e-13 * (1.0 + r.abs()) || c0 == 0.0 {
            break;
        }
    }
    let out = (mx + a * sc, my + b * sc, r.abs() * sc);
    (out.0.is_finite() && out.1.is_finite() && out.2.is_finite() && out.2 > 0.0).then_some(out)
}
