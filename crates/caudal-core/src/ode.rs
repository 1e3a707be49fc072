//! Classical fourth-order Runge–Kutta, shared by everything in the crate that integrates a
//! smooth, non-stiff problem at a fixed step (the gait on its own, the elastica and buckled
//! beams' shooting, the servo follower's tests). The swimming robots themselves go through
//! [`crate::sim`]'s stiff methods.

/// One RK4 step of `u' = f(t, u)` for a state of fixed size: `u ← u + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`.
#[inline]
pub fn rk4_step<const N: usize>(
    mut f: impl FnMut(f64, &[f64; N]) -> [f64; N],
    t: f64,
    u: &mut [f64; N],
    h: f64,
) {
    let k1 = f(t, u);
    let mut s = *u;
    for j in 0..N {
        s[j] = u[j] + 0.5 * h * k1[j];
    }
    let k2 = f(t + 0.5 * h, &s);
    for j in 0..N {
        s[j] = u[j] + 0.5 * h * k2[j];
    }
    let k3 = f(t + 0.5 * h, &s);
    for j in 0..N {
        s[j] = u[j] + h * k3[j];
    }
    let k4 = f(t + h, &s);
    for j in 0..N {
        u[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
}

/// Workspace of [`rk4_step_slice`] for a state of length `n` (allocated once).
#[derive(Clone, Debug)]
pub struct Rk4Work {
    k: [Vec<f64>; 4],
    s: Vec<f64>,
}

impl Rk4Work {
    /// Workspace for `n` states.
    pub fn new(n: usize) -> Self {
        Self {
            k: std::array::from_fn(|_| vec![0.0; n]),
            s: vec![0.0; n],
        }
    }
}

/// One RK4 step of `u' = f(t, u)` (`f(t, u, du)` writes the derivative) for a state whose size
/// is known at run time, without allocating.
pub fn rk4_step_slice(
    mut f: impl FnMut(f64, &[f64], &mut [f64]),
    t: f64,
    u: &mut [f64],
    h: f64,
    w: &mut Rk4Work,
) {
    let n = u.len();
    let [k1, k2, k3, k4] = &mut w.k;
    let s = &mut w.s;
    f(t, u, k1);
    for i in 0..n {
        s[i] = u[i] + 0.5 * h * k1[i];
    }
    f(t + 0.5 * h, s, k2);
    for i in 0..n {
        s[i] = u[i] + 0.5 * h * k2[i];
    }
    f(t + 0.5 * h, s, k3);
    for i in 0..n {
        s[i] = u[i] + h * k3[i];
    }
    f(t + h, s, k4);
    for i in 0..n {
        u[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Halving the step divides the error of `u' = −u` over [0, 1] by 2⁴.
    #[test]
    fn rk4_is_fourth_order() {
        let err = |n: usize| {
            let h = 1.0 / n as f64;
            let mut u = [1.0];
            let mut v = vec![1.0];
            let mut w = Rk4Work::new(1);
            for k in 0..n {
                rk4_step(|_, u| [-u[0]], k as f64 * h, &mut u, h);
                rk4_step_slice(|_, u, d| d[0] = -u[0], k as f64 * h, &mut v, h, &mut w);
            }
            assert_eq!(u[0], v[0], "array and slice forms agree bit for bit");
            (u[0] - (-1.0f64).exp()).abs()
        };
        let p = (err(20) / err(40)).log2();
        assert!((p - 4.0).abs() < 0.1, "observed order {p}");
    }

    /// A time-dependent right-hand side sees the stage times t, t + h/2, t + h/2, t + h.
    #[test]
    fn rk4_integrates_a_polynomial_in_time_exactly() {
        // u' = 4t³ from 0 to 1 in one step: Simpson's rule is exact for cubics.
        let mut u = [0.0];
        rk4_step(|t, _| [4.0 * t * t * t], 0.0, &mut u, 1.0);
        assert!((u[0] - 1.0).abs() < 1e-15);
    }
}
