//! Fluid loads on one body in its own axes: quadratic (Morison) drag along and across the body
//! (eqs. 3.12, 3.14, 3.17) and added mass as a diagonal tensor in body axes (Kirchhoff head,
//! eqs. 3.9–3.10; links, eq. 3.15; fin strips, eq. 3.17). The acceleration part of added mass
//! goes into the mass matrix (see [`crate::multibody`]); this module gives the rest: drag, the
//! gyroscopic part of the added-mass force and the Munk moment. Velocities are relative to the
//! water, so a uniform current (Sec. 3.7) enters here.

use crate::linalg::V2;

/// Fluid model of a body, in its own axes (`x` along the body, `y` across).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyFluid {
    /// Drag factor along `x`: `½ ρ C_x S_x`, kg/m.
    pub drag_x: f64,
    /// Drag factor across: `½ ρ C_y S_y`, kg/m.
    pub drag_y: f64,
    /// Added mass along `x`, kg.
    pub added_x: f64,
    /// Added mass across, kg.
    pub added_y: f64,
    /// Added yaw inertia, kg·m².
    pub added_yaw: f64,
}

impl BodyFluid {
    /// No fluid at all.
    pub const NONE: BodyFluid = BodyFluid {
        drag_x: 0.0,
        drag_y: 0.0,
        added_x: 0.0,
        added_y: 0.0,
        added_yaw: 0.0,
    };

    /// Loads at relative velocity `u` (body axes) and yaw rate `omega`: the body-axes force
    /// (drag plus the velocity-dependent part of the added-mass force), the Munk moment, and
    /// the damping `−∂F/∂u` (symmetric `[xx, xy, yy]`, body axes) used by the implicit solver.
    ///
    /// With fluid impulse `p = D u` the added-mass force is `−(D u̇ + ω×(D u) − D(ω×u))`; the
    /// first term lives in the mass matrix. The Munk moment is `(a_x − a_y) u_x u_y` (eq. 3.9).
    #[inline]
    pub fn loads(&self, u: V2, omega: f64) -> (V2, f64, [f64; 3]) {
        let drag = [
            -self.drag_x * u[0] * u[0].abs(),
            -self.drag_y * u[1] * u[1].abs(),
        ];
        let k = omega * (self.added_y - self.added_x);
        let f = [drag[0] + k * u[1], drag[1] + k * u[0]];
        let munk = (self.added_x - self.added_y) * u[0] * u[1];
        let damp = [
            2.0 * self.drag_x * u[0].abs(),
            -k,
            2.0 * self.drag_y * u[1].abs(),
        ];
        (f, munk, damp)
    }

    /// Scale every fluid term (0 removes the fluid; used for vacuum tests).
    pub fn scaled(&self, s: f64) -> BodyFluid {
        BodyFluid {
            drag_x: self.drag_x * s,
            drag_y: self.drag_y * s,
            added_x: self.added_x * s,
            added_y: self.added_y * s,
            added_yaw: self.added_yaw * s,
        }
    }
}

/// Quadratic drag factor `½ ρ C S` (eqs. 3.12, 3.14, 3.17), kg/m.
pub fn drag_factor(density: f64, coefficient: f64, area: f64) -> f64 {
    0.5 * density * coefficient * area
}

/// Strip added mass `¼ ρ π h² l C_m` of a section of depth `h` and length `l` (eqs. 3.15, 3.17).
pub fn strip_added_mass(density: f64, depth: f64, length: f64, coefficient: f64) -> f64 {
    0.25 * density * std::f64::consts::PI * depth * depth * length * coefficient
}

/// Lamb's k-factors `(k₁, k₂)` for translation along the two equal semi-axes `a` of an oblate
/// spheroid with polar semi-axis `c < a` (the tadpole head; see docs/assumptions.md). Computed
/// from the ellipsoid integrals `α₀ = abc ∫ dλ / ((a²+λ) Δ)`, `k = α₀ / (2 − α₀)`.
pub fn lamb_k_oblate(a: f64, c: f64) -> f64 {
    // α₀ for an oblate spheroid (a = b > c), closed form.
    if (a - c).abs() < 1e-12 * a {
        return 0.5; // sphere
    }
    if c < a {
        let e = (1.0 - (c * c) / (a * a)).sqrt();
        let alpha0 = (1.0 - e * e).sqrt() / (e * e * e) * (e.asin() - e * (1.0 - e * e).sqrt());
        alpha0 / (2.0 - alpha0)
    } else {
        // Prolate along the polar axis; translation across it.
        let e = (1.0 - (a * a) / (c * c)).sqrt();
        let beta0 =
            1.0 / (e * e) - (1.0 - e * e) / (2.0 * e * e * e) * ((1.0 + e) / (1.0 - e)).ln();
        beta0 / (2.0 - beta0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_added_mass_is_half() {
        assert!((lamb_k_oblate(1.0, 1.0) - 0.5).abs() < 1e-12);
        // Continuity near the sphere from both sides.
        assert!((lamb_k_oblate(1.0, 0.999) - 0.5).abs() < 2e-3);
        assert!((lamb_k_oblate(1.0, 1.001) - 0.5).abs() < 2e-3);
    }

    #[test]
    fn thin_disc_limit_edgewise_vanishes() {
        // Edgewise translation of a thin disc displaces little fluid relative to its volume…
        // but k grows like a/c; the limit c → 0 of k·(4/3 π a² c) is 0 (edgewise disc has no added mass).
        let a = 1.0;
        let c = 1e-4;
        let added = lamb_k_oblate(a, c) * 4.0 / 3.0 * std::f64::consts::PI * a * a * c;
        assert!(added < 1e-3);
    }

    #[test]
    fn drag_opposes_motion_and_damping_is_its_slope() {
        let f = BodyFluid {
            drag_x: 0.3,
            drag_y: 2.0,
            ..BodyFluid::NONE
        };
        let (fb, _, d) = f.loads([0.5, -0.2], 0.0);
        assert!(fb[0] < 0.0 && fb[1] > 0.0);
        let h = 1e-6;
        let (fp, _, _) = f.loads([0.5 + h, -0.2], 0.0);
        assert!(((fb[0] - fp[0]) / h - d[0]).abs() < 1e-5);
    }
}
