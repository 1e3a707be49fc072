//! Beam models of the leaf-spring tail (chapter 4): the Euler–Bernoulli cantilever under a
//! tip force and moment (eqs. 4.1–4.5), the tail stiffness seen at the caudal fin's mass
//! centre (eq. 4.6), and the pseudo-rigid-body spring `K_s = E I / L_s` (eq. 4.16).

/// A rectangular strip clamped at one end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strip {
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
    /// Width, m.
    pub width: f64,
    /// Thickness, m.
    pub thickness: f64,
}

impl Strip {
    /// Second moment of area `w t³ / 12`, m⁴.
    pub fn second_moment(&self) -> f64 {
        self.width * self.thickness.powi(3) / 12.0
    }
    /// Flexural rigidity `E I`, N·m².
    pub fn rigidity(&self) -> f64 {
        self.youngs_modulus * self.second_moment()
    }

    /// Deflection `w(x)` of a cantilever of free length `l` under a tip moment `m` and tip
    /// force `f` (eq. 4.2), m.
    pub fn deflection(&self, l: f64, m: f64, f: f64, x: f64) -> f64 {
        let ei = self.rigidity();
        m * x * x / (2.0 * ei) + f * x * x * (3.0 * l - x) / (6.0 * ei)
    }

    /// Slope `β(x)` (eq. 4.3), rad.
    pub fn slope(&self, l: f64, m: f64, f: f64, x: f64) -> f64 {
        let ei = self.rigidity();
        m * x / ei + f * x * (3.0 * l - x) / (3.0 * ei) - f * x * x / (6.0 * ei)
    }

    /// Tail stiffness at a load point `d_c` beyond the free end (eq. 4.6, small slopes):
    /// `K_T = 3 E I / (L_s³ + 3 d_c L_s² + 3 d_c² L_s)`, N/m.
    pub fn tail_stiffness(&self, ls: f64, dc: f64) -> f64 {
        3.0 * self.rigidity() / (ls.powi(3) + 3.0 * dc * ls * ls + 3.0 * dc * dc * ls)
    }

    /// Pseudo-rigid-body torsional spring `K_s = E I / L_s` (eq. 4.16), N·m/rad.
    pub fn prbm_spring(&self, ls: f64) -> f64 {
        self.rigidity() / ls
    }

    /// Stiffness at the load point of the PRBM: the spring at the middle of the free length,
    /// a rigid lever `L_s/2 + d_c` to the load, `K_s / (L_s/2 + d_c)²`, N/m.
    pub fn prbm_tail_stiffness(&self, ls: f64, dc: f64) -> f64 {
        self.prbm_spring(ls) / (0.5 * ls + dc).powi(2)
    }
}

/// The slider on the leaf spring (Sec. 4.2): the end point of the mechanism sits at radius `d₀`
/// from the spine pivot and the spring's free length is `L_s`; one slider position sets both,
/// `d₀ + L_s = reach` (Table 4.1: 158 mm ↔ 5 mm, 118 mm ↔ 45 mm, reach 163 mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliderTail {
    /// `d₀ + L_s`, m.
    pub reach: f64,
    /// Distance between the slider's bearing centres on one side `d_R`, m.
    pub bearing_spacing: f64,
    /// Caudal fin length `L_f`, m.
    pub fin_length: f64,
}

impl SliderTail {
    /// End-point radius `d₀` for a free length `L_s`, m.
    pub fn d0(&self, ls: f64) -> f64 {
        self.reach - ls
    }
    /// PRBM link lengths `(L₁, L₂)`: `L₁ = d₀ + d_R/2 + L_s/2` (eq. 4.14), `L₂ = L_s/2 + L_f`
    /// (eq. 4.15), m.
    pub fn prbm_lengths(&self, ls: f64) -> (f64, f64) {
        (
            self.d0(ls) + 0.5 * self.bearing_spacing + 0.5 * ls,
            0.5 * ls + self.fin_length,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strip() -> Strip {
        Strip {
            youngs_modulus: 200e9,
            width: 0.03,
            thickness: 0.3e-3,
        }
    }

    #[test]
    fn slope_is_the_derivative_of_deflection() {
        let s = strip();
        let (l, m, f) = (0.03, 0.01, 0.2);
        for k in 1..10 {
            let x = l * k as f64 / 10.0;
            let h = 1e-7;
            let d = (s.deflection(l, m, f, x + h) - s.deflection(l, m, f, x - h)) / (2.0 * h);
            assert!((d - s.slope(l, m, f, x)).abs() < 1e-6 * s.slope(l, m, f, x).abs().max(1e-9));
        }
    }

    #[test]
    fn tail_stiffness_is_load_over_deflection_at_the_load_point() {
        // eq. (4.4)–(4.6): tip force F with moment F d_c; deflection at the load point is
        // w(L) + d_c β(L) for small slopes.
        let s = strip();
        let (dc, f) = (0.08, 0.01);
        for ls in [0.005, 0.015, 0.045] {
            let w = s.deflection(ls, f * dc, f, ls) + dc * s.slope(ls, f * dc, f, ls);
            let k = f / w;
            assert!((k - s.tail_stiffness(ls, dc)).abs() < 1e-9 * k);
        }
    }

    #[test]
    fn moving_the_slider_keeps_the_tail_length() {
        // d₀ + L_s is fixed, so L₁ + L₂ = reach + d_R/2 + L_f for every slider position.
        let t = SliderTail {
            reach: 0.163,
            bearing_spacing: 0.0082,
            fin_length: 0.08,
        };
        for mm in 5..=45 {
            let ls = mm as f64 * 1e-3;
            let (l1, l2) = t.prbm_lengths(ls);
            assert!((l1 + l2 - (0.163 + 0.0041 + 0.08)).abs() < 1e-12);
            assert!(l1 > 0.0 && l2 > 0.0);
        }
        assert!((t.d0(0.005) - 0.158).abs() < 1e-12 && (t.d0(0.045) - 0.118).abs() < 1e-12);
    }

    #[test]
    fn prbm_follows_the_beam_within_two_percent() {
        let s = strip();
        for mm in 5..=45 {
            let ls = mm as f64 * 1e-3;
            let (a, b) = (s.tail_stiffness(ls, 0.08), s.prbm_tail_stiffness(ls, 0.08));
            assert!(
                (a - b).abs() < 0.02 * a,
                "L_s = {mm} mm: beam {a}, PRBM {b}"
            );
        }
    }
}
