//! The five-bar parallel mechanism of chapters 4 and 5: two servos at `A₁`, `B₁` turn cranks
//! `A₁A₂`, `B₁B₂` of length `d₁`; couplers `A₂C`, `B₂C` of length `d₂` meet at the end point
//! `C`. Inverse kinematics (eqs. 4.10–4.13), forward kinematics, and the check that a
//! trajectory of `C` stays inside the workspace, reporting the first time it leaves it.

use crate::linalg::{sub, V2};

/// Why a point cannot be reached.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Unreachable {
    /// Farther from a servo axis than crank plus coupler (`d₃, d₄ < d₁ + d₂`, eq. 4.13).
    #[error("{servo}: the end point is {distance:.4} m from the servo axis, more than d1 + d2 = {limit:.4} m")]
    TooFar {
        /// `"servo A"` or `"servo B"`.
        servo: &'static str,
        /// Distance, m.
        distance: f64,
        /// `d₁ + d₂`, m.
        limit: f64,
    },
    /// Closer to a servo axis than `|d₁ − d₂|`.
    #[error("{servo}: the end point is {distance:.4} m from the servo axis, less than |d1 - d2| = {limit:.4} m")]
    TooClose {
        /// Servo.
        servo: &'static str,
        /// Distance, m.
        distance: f64,
        /// `|d₁ − d₂|`, m.
        limit: f64,
    },
    /// The couplers would fold back: `C` on the servos' side of the line `A₂B₂` (the other
    /// assembly mode, which the working mechanism cannot reach without a singularity).
    #[error("the end point would fold the couplers back towards the servos")]
    Folded,
    /// A servo angle beyond its limit (chapter 4: φ₁ ≥ −86°, φ₂ ≤ 86°, eq. 4.13; chapter 5:
    /// θ₁ < 77°, θ₂ > −77°).
    #[error("{servo}: angle {angle_deg:.2}° is beyond its limit {limit_deg:.2}°")]
    ServoLimit {
        /// Servo.
        servo: &'static str,
        /// Angle, degrees.
        angle_deg: f64,
        /// Limit, degrees.
        limit_deg: f64,
    },
}

/// How the servo torques follow from the coupler forces (eqs. 4.38, 4.41; ambiguity A11).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TorqueAngle {
    /// `τᵢ = F_ri d₁ sin(φ_coupler − φ_crank)`, the moment `r × F` of the coupler force about
    /// the servo axis with every angle counter-clockwise: what virtual work gives, so that
    /// `τ·φ̇ = F·v_C` exactly.
    #[default]
    VirtualWork,
    /// The printed equations: `τ₁ = F_r1 d₁ sin(φ₁ + φ₃)` (eq. 4.38) with `F_r1` along
    /// `(cos φ₃, sin φ₃)` (eqs. 4.36–4.37), and `τ₂ = F_r2 d₁ sin(φ₂ + φ₄)` (eq. 4.41) with
    /// `F_r2` along `(−cos φ₄, sin φ₄)` (eqs. 4.39–4.40). The second equals the virtual-work
    /// torque (its φ₄ is measured from the mirrored axis); the first does only where
    /// `sin(φ₁ + φ₃) = sin(φ₃ − φ₁)`, i.e. `φ₁ = 0` or `φ₃ = ±90°` (mod 180°).
    Printed,
}

/// The torque of a crank of length `crank` at angle `phi_crank` driven through a coupler at
/// angle `phi_coupler` (counter-clockwise, from the crank's elbow towards the end point) that
/// carries force `force` (positive pulling the elbow towards the end point), under
/// convention `angle`; `mirrored` is servo B's branch, whose printed angle is measured from
/// the mirrored axis (`φ₄ = 180° − φ_coupler`, eqs. 4.39–4.41).
pub fn crank_torque(
    angle: TorqueAngle,
    force: f64,
    crank: f64,
    phi_crank: f64,
    phi_coupler: f64,
    mirrored: bool,
) -> f64 {
    match (angle, mirrored) {
        (TorqueAngle::VirtualWork, _) => force * crank * (phi_coupler - phi_crank).sin(),
        // eq. (4.38)
        (TorqueAngle::Printed, false) => force * crank * (phi_crank + phi_coupler).sin(),
        // eq. (4.41) with φ₄ = π − φ_coupler
        (TorqueAngle::Printed, true) => {
            force * crank * (phi_crank + (std::f64::consts::PI - phi_coupler)).sin()
        }
    }
}

/// A five-bar mechanism in its own frame `O_p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FiveBar {
    /// Axis of servo A, m.
    pub a1: V2,
    /// Axis of servo B, m.
    pub b1: V2,
    /// Crank length `d₁ = |A₁A₂| = |B₁B₂|`, m.
    pub crank: f64,
    /// Coupler length `d₂ = |A₂C| = |B₂C|`, m.
    pub coupler: f64,
    /// Lower limit of φ₁, rad (−86° in chapter 4).
    pub phi1_min: f64,
    /// Upper limit of φ₁, rad (77° in chapter 5).
    pub phi1_max: f64,
    /// Lower limit of φ₂, rad (−77° in chapter 5).
    pub phi2_min: f64,
    /// Upper limit of φ₂, rad (86° in chapter 4).
    pub phi2_max: f64,
    /// Crossed cranks (the "X" linkage of chapter 5, eq. 5.4: φ₁ = +acos(…) + θ₅,
    /// φ₂ = −acos(…) + θ₆); `false` is the open five-bar of chapter 4 (eq. 4.13).
    pub crossed: bool,
    /// How [`FiveBar::statics`] turns coupler forces into servo torques.
    pub torque_angle: TorqueAngle,
}

impl FiveBar {
    /// Distance and direction (φ₅ or φ₆, eq. 4.11) from a servo axis to `c`.
    fn polar(&self, axis: V2, c: V2, servo: &'static str) -> Result<(f64, f64), Unreachable> {
        let d = sub(c, axis);
        let r = d[0].hypot(d[1]);
        let (d1, d2) = (self.crank, self.coupler);
        if r >= d1 + d2 {
            return Err(Unreachable::TooFar {
                servo,
                distance: r,
                limit: d1 + d2,
            });
        }
        if r <= (d1 - d2).abs() {
            return Err(Unreachable::TooClose {
                servo,
                distance: r,
                limit: (d1 - d2).abs(),
            });
        }
        Ok((r, d[1].atan2(d[0])))
    }

    /// Servo angles `(φ₁, φ₂)` that put the end point at `c` (eq. 4.13).
    pub fn inverse(&self, c: V2) -> Result<(f64, f64), Unreachable> {
        let (d1, d2) = (self.crank, self.coupler);
        let (d3, phi5) = self.polar(self.a1, c, "servo A")?;
        let (d4, phi6) = self.polar(self.b1, c, "servo B")?;
        let g = |d: f64| {
            ((d * d + d1 * d1 - d2 * d2) / (2.0 * d1 * d))
                .clamp(-1.0, 1.0)
                .acos()
        };
        let sign = if self.crossed { -1.0 } else { 1.0 };
        let phi1 = -sign * g(d3) + phi5; // eq. (4.13) / (5.4)
        let phi2 = sign * g(d4) + phi6;
        if !self.working_mode(phi1, phi2, c) {
            return Err(Unreachable::Folded);
        }
        for (servo, angle, lo, hi) in [
            ("servo A", phi1, self.phi1_min, self.phi1_max),
            ("servo B", phi2, self.phi2_min, self.phi2_max),
        ] {
            if angle < lo || angle > hi {
                return Err(Unreachable::ServoLimit {
                    servo,
                    angle_deg: angle.to_degrees(),
                    limit_deg: if angle < lo { lo } else { hi }.to_degrees(),
                });
            }
        }
        Ok((phi1, phi2))
    }

    /// Whether `c` lies on the far side of the line `A₂B₂` from the servo axes.
    fn working_mode(&self, phi1: f64, phi2: f64, c: V2) -> bool {
        let (a2, b2) = self.elbows(phi1, phi2);
        let d = sub(b2, a2);
        let mid = [
            0.5 * (self.a1[0] + self.b1[0]),
            0.5 * (self.a1[1] + self.b1[1]),
        ];
        let side = |p: V2| d[0] * (p[1] - a2[1]) - d[1] * (p[0] - a2[0]);
        side(c) * side(mid) < 0.0
    }

    /// Crank tips `A₂`, `B₂` for servo angles.
    pub fn elbows(&self, phi1: f64, phi2: f64) -> (V2, V2) {
        let a2 = [
            self.a1[0] + self.crank * phi1.cos(),
            self.a1[1] + self.crank * phi1.sin(),
        ];
        let b2 = [
            self.b1[0] + self.crank * phi2.cos(),
            self.b1[1] + self.crank * phi2.sin(),
        ];
        (a2, b2)
    }

    /// End point for servo angles: the intersection of the coupler circles about `A₂` and
    /// `B₂` in the working mode (on the far side of `A₂B₂` from the servos); `None` when the
    /// couplers cannot meet.
    pub fn forward(&self, phi1: f64, phi2: f64) -> Option<V2> {
        let (a2, b2) = self.elbows(phi1, phi2);
        let d = sub(b2, a2);
        let l = d[0].hypot(d[1]);
        let r = self.coupler;
        if l >= 2.0 * r || l == 0.0 {
            return None;
        }
        let h = (r * r - 0.25 * l * l).sqrt();
        let m = [a2[0] + 0.5 * d[0], a2[1] + 0.5 * d[1]];
        let n = [-d[1] / l, d[0] / l];
        let cands = [
            [m[0] + h * n[0], m[1] + h * n[1]],
            [m[0] - h * n[0], m[1] - h * n[1]],
        ];
        cands
            .into_iter()
            .find(|c| self.working_mode(phi1, phi2, *c))
    }

    /// Servo rates and torques (statics, eqs. 4.36–4.45 re-derived by virtual work, A11) when
    /// the end point at `c` moves with velocity `v_c` and pushes on its load with force `f_c`.
    ///
    /// Each coupler keeps its length: `u·(Ċ − Ȧ₂) = 0` with `u = C − A₂`, so
    /// `φ̇₁ = (u_a·Ċ)/(u_a·A₂')` and likewise for B. The load splits into the two coupler
    /// forces `F = g_a u_a + g_b u_b` (`Uᵀ g = F`, rows of `U` are `u_a`, `u_b`); with
    /// [`TorqueAngle::VirtualWork`] the torques are `τ = D g` (`D = diag(u_a·A₂', u_b·B₂')`,
    /// `u_a·A₂' = d₁ d₂ sin(φ₃ − φ₁)`), so that `τ·φ̇ = F·Ċ` exactly; with
    /// [`TorqueAngle::Printed`] they are eqs. (4.38), (4.41) as printed ([`crank_torque`]).
    /// Returns `([τ₁, τ₂], [φ̇₁, φ̇₂])`.
    pub fn statics(&self, c: V2, v_c: V2, f_c: V2) -> Result<([f64; 2], [f64; 2]), Unreachable> {
        let (phi1, phi2) = self.inverse(c)?;
        let (a2, b2) = self.elbows(phi1, phi2);
        let (ua, ub) = (sub(c, a2), sub(c, b2));
        let da = [-self.crank * phi1.sin(), self.crank * phi1.cos()];
        let db = [-self.crank * phi2.sin(), self.crank * phi2.cos()];
        let d1 = ua[0] * da[0] + ua[1] * da[1];
        let d2 = ub[0] * db[0] + ub[1] * db[1];
        let rates = [
            (ua[0] * v_c[0] + ua[1] * v_c[1]) / d1,
            (ub[0] * v_c[0] + ub[1] * v_c[1]) / d2,
        ];
        // Solve Uᵀ g = F.
        let det = ua[0] * ub[1] - ua[1] * ub[0];
        let g = [
            (ub[1] * f_c[0] - ub[0] * f_c[1]) / det,
            (-ua[1] * f_c[0] + ua[0] * f_c[1]) / det,
        ];
        let torques = match self.torque_angle {
            TorqueAngle::VirtualWork => [d1 * g[0], d2 * g[1]],
            TorqueAngle::Printed => {
                let la = ua[0].hypot(ua[1]);
                let lb = ub[0].hypot(ub[1]);
                [
                    crank_torque(
                        TorqueAngle::Printed,
                        g[0] * la,
                        self.crank,
                        phi1,
                        ua[1].atan2(ua[0]),
                        false,
                    ),
                    crank_torque(
                        TorqueAngle::Printed,
                        g[1] * lb,
                        self.crank,
                        phi2,
                        ub[1].atan2(ub[0]),
                        true,
                    ),
                ]
            }
        };
        Ok((torques, rates))
    }

    /// Check a trajectory `c(t)` at `n + 1` evenly spaced times on `[t0, t1]`; on failure
    /// return the first time, its point and the reason.
    pub fn check_trajectory(
        &self,
        c: impl Fn(f64) -> V2,
        t0: f64,
        t1: f64,
        n: usize,
    ) -> Result<(), (f64, V2, Unreachable)> {
        for k in 0..=n {
            let t = t0 + (t1 - t0) * k as f64 / n.max(1) as f64;
            let p = c(t);
            if let Err(e) = self.inverse(p) {
                return Err((t, p, e));
            }
        }
        Ok(())
    }
}

/// The circular end-point trajectory of eqs. (4.8)–(4.9): `C = (δ + d₀ cos θ₁, d₀ sin θ₁)` with
/// `θ₁ = A sin(2π f t) + B`.
pub fn arc_point(delta: f64, d0: f64, amplitude: f64, frequency: f64, bias: f64, t: f64) -> V2 {
    let th = amplitude * (std::f64::consts::TAU * frequency * t).sin() + bias;
    [delta + d0 * th.cos(), d0 * th.sin()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mech() -> FiveBar {
        FiveBar {
            a1: [0.0, -0.04],
            b1: [0.0, 0.04],
            crank: 0.115,
            coupler: 0.095,
            phi1_min: (-86f64).to_radians(),
            phi1_max: f64::INFINITY,
            phi2_min: f64::NEG_INFINITY,
            phi2_max: 86f64.to_radians(),
            crossed: false,
            torque_angle: TorqueAngle::VirtualWork,
        }
    }

    #[test]
    fn inverse_then_forward_returns_the_point() {
        let m = mech();
        let mut checked = 0;
        for i in 0..40 {
            for j in 0..40 {
                let c = [0.02 + 0.16 * i as f64 / 39.0, -0.1 + 0.2 * j as f64 / 39.0];
                if let Ok((p1, p2)) = m.inverse(c) {
                    let back = m.forward(p1, p2).expect("assembles");
                    assert!(
                        (back[0] - c[0]).abs() < 1e-12 && (back[1] - c[1]).abs() < 1e-12,
                        "{c:?} -> {back:?}"
                    );
                    // The couplers really have length d₂.
                    let (a2, b2) = m.elbows(p1, p2);
                    assert!((sub(c, a2)[0].hypot(sub(c, a2)[1]) - m.coupler).abs() < 1e-12);
                    assert!((sub(c, b2)[0].hypot(sub(c, b2)[1]) - m.coupler).abs() < 1e-12);
                    checked += 1;
                }
            }
        }
        assert!(checked > 200, "only {checked} reachable points");
    }

    #[test]
    fn static_torques_do_the_virtual_work_of_the_load() {
        // Servo rates from finite differences of the inverse kinematics along an arc, torques
        // from the statics: τ·φ̇ must equal F·v for any load F.
        let m = mech();
        let (delta, d0) = (0.02, 0.138);
        let c_of = |th: f64| [delta + d0 * th.cos(), d0 * th.sin()];
        for k in -8..=8 {
            let th = k as f64 * 0.05;
            let (thd, h) = (7.0, 1e-6);
            let c = c_of(th);
            let v = [-d0 * th.sin() * thd, d0 * th.cos() * thd];
            let f = [0.3 - 0.1 * k as f64, 1.7 + 0.05 * k as f64];
            let (tau, rates) = m.statics(c, v, f).expect("reachable");
            let (p1a, p2a) = m.inverse(c_of(th - h)).expect("reachable");
            let (p1b, p2b) = m.inverse(c_of(th + h)).expect("reachable");
            let fd = [(p1b - p1a) / (2.0 * h) * thd, (p2b - p2a) / (2.0 * h) * thd];
            for i in 0..2 {
                assert!(
                    (rates[i] - fd[i]).abs() < 1e-6 * (1.0 + fd[i].abs()),
                    "{rates:?} vs {fd:?}"
                );
            }
            let work_servos = tau[0] * fd[0] + tau[1] * fd[1];
            let work_load = f[0] * v[0] + f[1] * v[1];
            assert!(
                (work_servos - work_load).abs() < 1e-6 * (1.0 + work_load.abs()),
                "{work_servos} vs {work_load}"
            );
        }
    }

    #[test]
    fn printed_and_virtual_work_torque_angles_agree_where_the_angles_make_them_equal() {
        let (f, d1) = (3.0, 0.115);
        for k in -10..=10 {
            let phi3 = 0.3 * k as f64;
            // φ₁ = 0: sin(φ₁ + φ₃) = sin(φ₃ − φ₁).
            let vw = crank_torque(TorqueAngle::VirtualWork, f, d1, 0.0, phi3, false);
            let pr = crank_torque(TorqueAngle::Printed, f, d1, 0.0, phi3, false);
            assert!((vw - pr).abs() < 1e-12, "φ₁ = 0, φ₃ = {phi3}");
            // φ₃ = 90°: both are cos φ₁.
            let phi1 = 0.2 * k as f64;
            let half = std::f64::consts::FRAC_PI_2;
            let vw = crank_torque(TorqueAngle::VirtualWork, f, d1, phi1, half, false);
            let pr = crank_torque(TorqueAngle::Printed, f, d1, phi1, half, false);
            assert!((vw - pr).abs() < 1e-12, "φ₃ = 90°, φ₁ = {phi1}");
            // Servo B's printed angle is mirrored: always the virtual-work torque.
            let vw = crank_torque(TorqueAngle::VirtualWork, f, d1, phi1, phi3, true);
            let pr = crank_torque(TorqueAngle::Printed, f, d1, phi1, phi3, true);
            assert!((vw - pr).abs() < 1e-12, "servo B, φ₂ = {phi1}, φ₄ = {phi3}");
        }
        // Elsewhere servo A's differ.
        let vw = crank_torque(TorqueAngle::VirtualWork, f, d1, 0.5, 1.0, false);
        let pr = crank_torque(TorqueAngle::Printed, f, d1, 0.5, 1.0, false);
        assert!((vw - pr).abs() > 0.1 * vw.abs());
    }

    #[test]
    fn printed_statics_changes_only_servo_a_and_not_the_rates() {
        let vw = mech();
        let pr = FiveBar {
            torque_angle: TorqueAngle::Printed,
            ..vw
        };
        let (delta, d0) = (0.02, 0.138);
        for k in -8..=8 {
            let th = k as f64 * 0.05;
            let c = [delta + d0 * th.cos(), d0 * th.sin()];
            let v = [-d0 * th.sin() * 5.0, d0 * th.cos() * 5.0];
            let f = [0.2, 1.1 - 0.1 * k as f64];
            let (ta, ra) = vw.statics(c, v, f).expect("reachable");
            let (tb, rb) = pr.statics(c, v, f).expect("reachable");
            assert_eq!(ra, rb);
            assert!((ta[1] - tb[1]).abs() < 1e-12 * (1.0 + ta[1].abs()));
        }
    }

    #[test]
    fn arc_trajectory_keeps_its_radius_and_swings_its_amplitude() {
        let (delta, d0, a, f, b) = (0.02, 0.13, 30f64.to_radians(), 2.0, 5f64.to_radians());
        let mut th_max = f64::NEG_INFINITY;
        for k in 0..=1000 {
            let t = k as f64 / 1000.0 / f;
            let c = arc_point(delta, d0, a, f, b, t);
            assert!(((c[0] - delta).hypot(c[1]) - d0).abs() < 1e-12);
            th_max = th_max.max(c[1].atan2(c[0] - delta));
        }
        assert!((th_max - (a + b)).abs() < 1e-5);
    }

    #[test]
    fn unreachable_points_say_why_and_trajectory_reports_first_exit() {
        let m = mech();
        assert!(matches!(
            m.inverse([0.3, 0.0]),
            Err(Unreachable::TooFar { .. })
        ));
        // An arc that grows beyond reach: the first failing time is reported.
        let r = m.check_trajectory(|t| [0.12 + 0.2 * t, 0.0], 0.0, 1.0, 1000);
        let (t, p, _) = r.expect_err("leaves the workspace");
        assert!(t > 0.0 && t < 1.0);
        assert!(m.inverse(p).is_err());
        let before = [0.12 + 0.2 * (t - 1e-3), 0.0];
        assert!(m.inverse(before).is_ok());
    }
}
