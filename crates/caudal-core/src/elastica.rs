//! The exact planar elastica of an inextensible cantilever, the reference for the
//! chained-beam-constraint model of [`crate::cbcm`] (thesis Sec. 5.2.2, eqs. 5.7–5.18).
//!
//! The beam has length `L` and flexural rigidity `EI`, is clamped at the origin along `+x`, and
//! carries dead loads at its free end: a force `(F_x, F_y)` (fixed in direction and size) and a
//! moment `M₀` (counter-clockwise positive). With arc length `s`, tangent angle `θ(s)` and
//! `r(s) = (x, y)`, moment equilibrium of the part of the beam from `s` to `L` gives the bending
//! moment
//!
//! `EI θ'(s) = M₀ + (x_L − x) F_y − (y_L − y) F_x`,
//!
//! and, differentiated with `x' = cos θ`, `y' = sin θ`,
//!
//! `EI θ'' = F_x sin θ − F_y cos θ`,  `θ(0) = 0`,  `EI θ'(L) = M₀`.
//!
//! The boundary-value problem is solved by shooting on the root curvature `θ'(0)`: RK4 with
//! fine, fixed steps integrates `θ, θ', x, y`, the strain energy `∫ EI θ'²/2 ds` and the
//! variational equation of `θ'(L)` with respect to `θ'(0)`, so each Newton step on the shooting
//! residual `EI θ'(L) − M₀` is exact. Newton runs inside a continuation on the load fraction
//! `λ` (loads `λ (F_x, F_y, M₀)`, `λ = 0 → 1`) from the straight beam, with secant
//! predictors and step halving, so the solution is the one on the branch connected to the
//! straight beam; a sign change of the shooting derivative (a fold or bifurcation of that
//! branch) or a step that cannot be continued is reported as an error, never jumped over.
//!
//! For a vertical tip load (`F_x = M₀ = 0`) [`tip_load_closed_form`] gives the classical
//! closed form in elliptic integrals of the first and second kind (Bisshopp & Drucker 1945),
//! evaluated with Carlson's symmetric integrals `R_F`, `R_D`.

use std::f64::consts::FRAC_PI_2;

/// Dead loads at the free end of a cantilever clamped at the origin along `+x`: fixed in the
/// world frame while the beam deforms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EndLoads {
    /// Force along `x`, N (positive: tension of the straight beam).
    pub force_x: f64,
    /// Force along `y`, N.
    pub force_y: f64,
    /// Moment, counter-clockwise positive, N·m.
    pub moment: f64,
}

impl EndLoads {
    /// Loads `(F_x, F_y, M)`.
    pub fn new(force_x: f64, force_y: f64, moment: f64) -> Self {
        Self {
            force_x,
            force_y,
            moment,
        }
    }
    /// All three loads times `s`.
    pub fn scaled(self, s: f64) -> Self {
        Self::new(self.force_x * s, self.force_y * s, self.moment * s)
    }
    /// `true` when all three are finite.
    pub fn is_finite(&self) -> bool {
        self.force_x.is_finite() && self.force_y.is_finite() && self.moment.is_finite()
    }
}

/// Why the elastica could not be solved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ElasticaError {
    /// A length, rigidity, step count or load out of range.
    #[error("{0}")]
    InvalidInput(String),
    /// The continuation from the straight beam cannot pass this fraction of the loads: a limit
    /// point (or bifurcation) of the branch, or a loss of convergence.
    #[error(
        "the elastica's continuation from the straight beam stops at {:.2} % of the end loads \
         (limit point or bifurcation of the branch, or no convergence)",
        100.0 * load_fraction
    )]
    NoConvergence {
        /// Fraction of the requested loads reached, 0…1.
        load_fraction: f64,
    },
}

/// An inextensible elastic cantilever, clamped at the origin along `+x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Elastica {
    /// Length `L`, m.
    pub length: f64,
    /// Flexural rigidity `EI`, N·m².
    pub rigidity: f64,
    /// RK4 steps over the length (default 2000: the tip position is then exact to ~1e-12 L for
    /// loads `F L²/EI ≲ 20`).
    pub steps: usize,
    /// Points of the returned shape, including both ends (default 101).
    pub shape_points: usize,
}

/// The deformed cantilever.
#[derive(Clone, Debug, PartialEq)]
pub struct ElasticaSolution {
    /// Tip position `(x_L, y_L)`, m.
    pub tip: [f64; 2],
    /// Tip tangent angle `θ(L)`, rad.
    pub tip_angle: f64,
    /// Root curvature `θ'(0)`, 1/m (the root moment is `EI θ'(0)`).
    pub root_curvature: f64,
    /// Strain energy `∫ EI θ'²/2 ds`, J.
    pub strain_energy: f64,
    /// Points `(x, y)` along the beam at equal arc-length spacing, m.
    pub shape: Vec<[f64; 2]>,
    /// Accepted continuation steps.
    pub continuation_steps: usize,
    /// Newton iterations (shots) in all.
    pub newton_iterations: usize,
}

/// End state of one shot, normalised (`s/L`, loads `F L²/EI`, `M L/EI`).
#[derive(Clone, Copy, Debug)]
struct Shot {
    theta: f64,
    kappa: f64,
    x: f64,
    y: f64,
    energy: f64,
    dkappa: f64,
}

impl Elastica {
    /// A beam of length `L` (m) and rigidity `EI` (N·m²) with the default resolution.
    pub fn new(length: f64, rigidity: f64) -> Self {
        Self {
            length,
            rigidity,
            steps: 2000,
            shape_points: 101,
        }
    }

    /// Solve under dead end loads on the branch connected to the straight beam.
    ///
    /// # Errors
    /// [`ElasticaError::InvalidInput`] for a non-positive length or rigidity, fewer than 10
    /// steps or non-finite loads; [`ElasticaError::NoConvergence`] when the continuation
    /// cannot reach the full loads (limit point, bifurcation or divergence).
    pub fn solve(&self, loads: EndLoads) -> Result<ElasticaSolution, ElasticaError> {
        if !(self.length.is_finite() && self.length > 0.0) {
            return Err(ElasticaError::InvalidInput(format!(
                "length = {} m: must be positive and finite",
                self.length
            )));
        }
        if !(self.rigidity.is_finite() && self.rigidity > 0.0) {
            return Err(ElasticaError::InvalidInput(format!(
                "rigidity = {} N·m²: must be positive and finite",
                self.rigidity
            )));
        }
        if self.steps < 10 {
            return Err(ElasticaError::InvalidInput(format!(
                "steps = {}: at least 10",
                self.steps
            )));
        }
        if !loads.is_finite() {
            return Err(ElasticaError::InvalidInput(format!(
                "end loads {loads:?} must be finite"
            )));
        }
        let (l, ei) = (self.length, self.rigidity);
        let f = [loads.force_x * l * l / ei, loads.force_y * l * l / ei];
        let m = loads.moment * l / ei;
        let size = f[0].hypot(f[1]) + m.abs();
        let n = self.steps;

        // Continuation on λ with a secant predictor on k0 = θ'(0) L.
        let mut lam = 0.0;
        let mut k0 = 0.0;
        let (mut lam_prev, mut k0_prev) = (0.0, 0.0);
        let mut have_prev = false;
        let mut dl = if size > 0.0 {
            (0.5 / size).min(1.0)
        } else {
            1.0
        };
        let (mut steps, mut iters) = (0usize, 0usize);
        let mut rejected = 0usize;
        let mut tip_angle = 0.0;
        while lam < 1.0 {
            if steps + rejected > 10_000 {
                return Err(ElasticaError::NoConvergence { load_fraction: lam });
            }
            let lt = (lam + dl).min(1.0);
            let guess = if have_prev {
                k0 + (k0 - k0_prev) * (lt - lam) / (lam - lam_prev)
            } else {
                k0
            };
            let fl = [f[0] * lt, f[1] * lt];
            let ml = m * lt;
            // Accept only a small corrector and a small change of the tip angle: a bigger one
            // is a jump to another branch (past a fold), and the step is halved instead.
            match newton_shoot(n, fl, ml, guess, &mut iters) {
                Some((k, tip))
                    if (k - guess).abs() <= 0.25 + 0.1 * guess.abs()
                        && (tip - tip_angle).abs() <= 0.25 =>
                {
                    (lam_prev, k0_prev) = (lam, k0);
                    have_prev = true;
                    lam = lt;
                    k0 = k;
                    tip_angle = tip;
                    steps += 1;
                    dl = (dl * 1.5).min(1.0);
                }
                _ => {
                    rejected += 1;
                    dl *= 0.5;
                    if dl < 1e-6 {
                        return Err(ElasticaError::NoConvergence { load_fraction: lam });
                    }
                }
            }
        }
        let mut shape = Vec::with_capacity(self.shape_points.max(2));
        let s = shoot(n, f, k0, Some((&mut shape, self.shape_points.max(2))));
        for p in &mut shape {
            p[0] *= l;
            p[1] *= l;
        }
        Ok(ElasticaSolution {
            tip: [s.x * l, s.y * l],
            tip_angle: s.theta,
            root_curvature: k0 / l,
            strain_energy: s.energy * ei / l,
            shape,
            continuation_steps: steps,
            newton_iterations: iters,
        })
    }
}

/// Newton on the shooting residual `k(1) − m` from `guess`: the root curvature and the tip
/// angle; `None` when it does not converge or the shooting derivative is not positive (past a
/// fold or bifurcation of the branch from the straight beam, where it starts at 1).
fn newton_shoot(
    n: usize,
    f: [f64; 2],
    m: f64,
    guess: f64,
    iters: &mut usize,
) -> Option<(f64, f64)> {
    let mut k0 = guess;
    for _ in 0..30 {
        *iters += 1;
        let s = shoot(n, f, k0, None);
        let g = s.kappa - m;
        if !(g.is_finite() && s.dkappa.is_finite()) || s.dkappa <= 0.0 {
            return None;
        }
        if g.abs() <= 1e-13 * (1.0 + m.abs() + k0.abs()) {
            return Some((k0, s.theta));
        }
        let step = g / s.dkappa;
        k0 -= step;
        if step.abs() > 10.0 * (1.0 + guess.abs()) {
            return None;
        }
    }
    None
}

/// Integrate from the clamp with root curvature `k0` (normalised), RK4 with `n` steps; when
/// `shape` is given, push `points` equally spaced positions (normalised).
fn shoot(n: usize, f: [f64; 2], k0: f64, mut shape: Option<(&mut Vec<[f64; 2]>, usize)>) -> Shot {
    // State: θ, κ, x, y, energy, ∂θ/∂k0, ∂κ/∂k0.
    let rhs = |u: &[f64; 7]| -> [f64; 7] {
        let (s, c) = u[0].sin_cos();
        [
            u[1],
            f[0] * s - f[1] * c,
            c,
            s,
            0.5 * u[1] * u[1],
            u[6],
            (f[0] * c + f[1] * s) * u[5],
        ]
    };
    let h = 1.0 / n as f64;
    let mut u = [0.0, k0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let mut next_sample = 0usize;
    let sample_at = |j: usize, pts: usize| -> usize { (j * n + (pts - 1) / 2) / (pts - 1) };
    let mut push = |step: usize, u: &[f64; 7], next: &mut usize| {
        if let Some((v, pts)) = shape.as_mut() {
            while *next < *pts && sample_at(*next, *pts) == step {
                v.push([u[2], u[3]]);
                *next += 1;
            }
        }
    };
    push(0, &u, &mut next_sample);
    for i in 0..n {
        crate::ode::rk4_step(|_, u| rhs(u), 0.0, &mut u, h);
        push(i + 1, &u, &mut next_sample);
    }
    Shot {
        theta: u[0],
        kappa: u[1],
        x: u[2],
        y: u[3],
        energy: u[4],
        dkappa: u[6],
    }
}

/// Tip of a cantilever under a vertical dead tip load `P` (`F_x = M₀ = 0`) in closed form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipLoadClosedForm {
    /// `x_L / L`.
    pub x_over_l: f64,
    /// `y_L / L`.
    pub y_over_l: f64,
    /// Tip angle `θ₀`, rad.
    pub tip_angle: f64,
}

/// The classical elliptic-integral solution (Bisshopp & Drucker 1945) for a cantilever with a
/// vertical tip load, `α = P L²/EI > 0`. With `k² = (1 + sin θ₀)/2` and
/// `sin φ₁ = 1/(k √2)`, the tip angle `θ₀` solves `√α = K(k) − F(φ₁, k)`, and
/// `x_L/L = √(2 sin θ₀ / α)`, `y_L/L = 1 − (2/√α) (E(k) − E(φ₁, k))`.
/// `None` for `α` not positive and finite.
pub fn tip_load_closed_form(alpha: f64) -> Option<TipLoadClosedForm> {
    if !(alpha.is_finite() && alpha > 0.0) {
        return None;
    }
    let sa = alpha.sqrt();
    let parts = |t0: f64| {
        let k = ((1.0 + t0.sin()) / 2.0).sqrt();
        let phi1 = (1.0 / (k * std::f64::consts::SQRT_2)).min(1.0).asin();
        (k, phi1)
    };
    let h = |t0: f64| {
        let (k, phi1) = parts(t0);
        elliptic_f(FRAC_PI_2, k) - elliptic_f(phi1, k) - sa
    };
    let (mut lo, mut hi) = (0.0, FRAC_PI_2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if h(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t0 = 0.5 * (lo + hi);
    let (k, phi1) = parts(t0);
    Some(TipLoadClosedForm {
        x_over_l: (2.0 * t0.sin() / alpha).sqrt(),
        y_over_l: 1.0 - 2.0 / sa * (elliptic_e(FRAC_PI_2, k) - elliptic_e(phi1, k)),
        tip_angle: t0,
    })
}

/// Incomplete elliptic integral of the first kind `F(φ, k) = ∫₀^φ dt/√(1 − k² sin² t)`,
/// `0 ≤ φ ≤ π/2`, `0 ≤ k ≤ 1` (Carlson: `sin φ R_F(cos² φ, 1 − k² sin² φ, 1)`).
pub fn elliptic_f(phi: f64, k: f64) -> f64 {
    let (s, c) = phi.sin_cos();
    s * carlson_rf(c * c, 1.0 - k * k * s * s, 1.0)
}

/// Incomplete elliptic integral of the second kind `E(φ, k) = ∫₀^φ √(1 − k² sin² t) dt`,
/// `0 ≤ φ ≤ π/2`, `0 ≤ k ≤ 1`.
pub fn elliptic_e(phi: f64, k: f64) -> f64 {
    let (s, c) = phi.sin_cos();
    let (x, y) = (c * c, 1.0 - k * k * s * s);
    s * carlson_rf(x, y, 1.0) - k * k * s * s * s / 3.0 * carlson_rd(x, y, 1.0)
}

/// Carlson's `R_F(x, y, z)` by duplication (at most one argument zero).
fn carlson_rf(mut x: f64, mut y: f64, mut z: f64) -> f64 {
    for _ in 0..100 {
        let mu = (x + y + z) / 3.0;
        let (dx, dy, dz) = (1.0 - x / mu, 1.0 - y / mu, 1.0 - z / mu);
        if dx.abs().max(dy.abs()).max(dz.abs()) < 1e-4 {
            let e2 = dx * dy - dz * dz;
            let e3 = dx * dy * dz;
            return (1.0 - e2 / 10.0 + e3 / 14.0 + e2 * e2 / 24.0 - 3.0 * e2 * e3 / 44.0)
                / mu.sqrt();
        }
        let (sx, sy, sz) = (x.sqrt(), y.sqrt(), z.sqrt());
        let lam = sx * sy + sy * sz + sz * sx;
        x = 0.25 * (x + lam);
        y = 0.25 * (y + lam);
        z = 0.25 * (z + lam);
    }
    f64::NAN
}

/// Carlson's `R_D(x, y, z)` by duplication (`z > 0`, at most one of `x`, `y` zero).
fn carlson_rd(mut x: f64, mut y: f64, mut z: f64) -> f64 {
    let (mut sum, mut fac) = (0.0, 1.0);
    for _ in 0..100 {
        let mu = 0.2 * (x + y + 3.0 * z);
        let (dx, dy, dz) = ((mu - x) / mu, (mu - y) / mu, (mu - z) / mu);
        if dx.abs().max(dy.abs()).max(dz.abs()) < 1e-4 {
            let (c1, c2, c3, c4) = (3.0 / 14.0, 1.0 / 6.0, 9.0 / 22.0, 3.0 / 26.0);
            let (c5, c6) = (0.25 * c3, 1.5 * c4);
            let ea = dx * dy;
            let eb = dz * dz;
            let ec = ea - eb;
            let ed = ea - 6.0 * eb;
            let ee = ed + ec + ec;
            return 3.0 * sum
                + fac
                    * (1.0
                        + ed * (-c1 + c5 * ed - c6 * dz * ee)
                        + dz * (c2 * ee + dz * (-c3 * ec + dz * c4 * ea)))
                    / (mu * mu.sqrt());
        }
        let (sx, sy, sz) = (x.sqrt(), y.sqrt(), z.sqrt());
        let lam = sx * sy + sy * sz + sz * sx;
        sum += fac / (sz * (z + lam));
        fac *= 0.25;
        x = 0.25 * (x + lam);
        y = 0.25 * (y + lam);
        z = 0.25 * (z + lam);
    }
    f64::NAN
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complete_integrals() {
        // K(1/√2) = 1.854074677301372, E(1/√2) = 1.350643881047675 (A&S Table 17.1).
        let k = std::f64::consts::FRAC_1_SQRT_2;
        assert!((elliptic_f(FRAC_PI_2, k) - 1.854_074_677_301_372).abs() < 1e-13);
        assert!((elliptic_e(FRAC_PI_2, k) - 1.350_643_881_047_675).abs() < 1e-13);
        assert!((elliptic_f(FRAC_PI_2, 0.0) - FRAC_PI_2).abs() < 1e-14);
    }

    #[test]
    fn small_load_is_linear() {
        let b = Elastica::new(1.0, 1.0);
        let s = b.solve(EndLoads::new(0.0, 1e-4, 0.0)).expect("solves");
        assert!((s.tip[1] - 1e-4 / 3.0).abs() < 1e-11);
        let s = b.solve(EndLoads::new(0.0, 0.0, 0.5)).expect("solves");
        // Pure moment: a circular arc of curvature M/EI.
        assert!((s.tip_angle - 0.5).abs() < 1e-12);
        assert!((s.tip[0] - 0.5f64.sin() / 0.5).abs() < 1e-12);
        assert!((s.strain_energy - 0.125).abs() < 1e-12);
    }
}
