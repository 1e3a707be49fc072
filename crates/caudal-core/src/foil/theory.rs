//! Closed forms the vortex solver is validated against: Theodorsen's function
//! `C(k) = H₁⁽²⁾(k) / (H₁⁽²⁾(k) + i H₀⁽²⁾(k))` (Theodorsen 1935, NACA Report 496), his lift and
//! pitching moment of a heaving and pitching flat plate, Garrick's leading-edge suction, mean
//! thrust and propulsive efficiency (Garrick 1936, NACA Report 567), and the Wagner indicial
//! lift in R. T. Jones's two-exponential fit (NACA Report 681, 1940).
//!
//! Conventions here (they differ from the aeroelastic texts, which take `h` positive down):
//! heave `h(t) = h₀ sin ωt` positive **up**; pitch `θ(t) = θ₀ sin(ωt + φ)` positive **nose up**
//! about a pivot at `x_p` from the leading edge; lift positive up; moment positive nose up.
//! With `b = c/2`, `a = 2 x_p / c − 1` (the pivot in half-chords from mid-chord) and the
//! downward heave `h_d = −h`, Theodorsen's lift and moment (Bisplinghoff, Ashley & Halfman,
//! *Aeroelasticity*, eqs. 5-308, 5-309) are
//!
//! ```text
//! L = π ρ b² (ḧ_d + U θ̇ − b a θ̈) + 2π ρ U b C(k) Q,       Q = U θ + ḣ_d + b (½ − a) θ̇
//! M = π ρ b² (b a ḧ_d − U b (½ − a) θ̇ − b² (⅛ + a²) θ̈) + 2π ρ U b² (a + ½) C(k) Q
//! ```
//!
//! `Q` is the downwash at the three-quarter chord. The leading-edge suction (Garrick 1936) is
//! `S = 2π ρ b (C Q − b θ̇ / 2)²` taken of the instantaneous (real) value: it reduces to the
//! steady `π ρ c U² α²` and, for `C = 1`, to the quasi-steady suction of the mid-chord
//! downwash. The thrust is `T = S − L θ` to second order in the amplitudes (the normal force
//! tilted by the pitch), the input power `P = −(L ḣ + M θ̇)`, and `η = T̄ U / P̄`. For pure heave
//! these give `C_T = 4π k² (F² + G²)(h₀/c)²` and `η = (F² + G²)/F` (→ 1 as k → 0, ½ as k → ∞).

use std::f64::consts::PI;

/// A complex number, just enough for Theodorsen's function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Complex {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl Complex {
    /// `re + i im`.
    pub const fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }
    /// `|z|`.
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    /// `arg z`, rad.
    pub fn arg(self) -> f64 {
        self.im.atan2(self.re)
    }
    fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, self.im + o.im)
    }
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn scale(self, s: f64) -> Self {
        Self::new(self.re * s, self.im * s)
    }
    fn div(self, o: Self) -> Self {
        let d = o.re * o.re + o.im * o.im;
        Self::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    fn conj(self) -> Self {
        Self::new(self.re, -self.im)
    }
}

/// Euler–Mascheroni constant γ.
const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;
/// Below this argument the ascending series are summed (cancellation costs ~e^x ε there);
/// above it, Hankel's asymptotic expansions (Abramowitz & Stegun 9.2.5–9.2.10), summed to
/// their smallest term, are accurate to ~1e-10.
const SERIES_LIMIT: f64 = 12.0;

/// Bessel functions `[J₀(x), J₁(x), Y₀(x), Y₁(x)]` for `x > 0`: the ascending series
/// (Abramowitz & Stegun 9.1.10, 9.1.11, 9.1.13) for `x ≤ 20`, Hankel's asymptotic expansion
/// (A&S 9.2.5–9.2.10) beyond. Relative accuracy ~1e-10 or better over `0 < x < ∞` away from
/// the zeros.
pub fn bessel_j0_j1_y0_y1(x: f64) -> [f64; 4] {
    if x > SERIES_LIMIT {
        return hankel_asymptotic(x);
    }
    let q = 0.25 * x * x;
    let (mut j0, mut j1s, mut y0s, mut y1s) = (0.0, 0.0, 0.0, 0.0);
    // term_m = (−q)^m / (m!)², term1_m = (−q)^m / (m! (m+1)!).
    let mut t0 = 1.0;
    let mut t1 = 1.0;
    let mut h = 0.0; // harmonic number H_m
    for m in 0..200 {
        let mf = m as f64;
        let h_next = h + 1.0 / (mf + 1.0);
        j0 += t0;
        j1s += t1;
        y0s -= h * t0; // A&S 9.1.13: Σ (−1)^{m+1} H_m q^m/(m!)² = −Σ H_m t0
        y1s += (h + h_next) * t1;
        t0 *= -q / ((mf + 1.0) * (mf + 1.0));
        t1 *= -q / ((mf + 1.0) * (mf + 2.0));
        h = h_next;
        if mf > q && t0.abs() < 1e-20 && t1.abs() < 1e-20 {
            break;
        }
    }
    let j1 = 0.5 * x * j1s;
    let lg = (0.5 * x).ln() + EULER_GAMMA;
    let y0 = 2.0 / PI * (lg * j0 + y0s);
    let y1 = 2.0 / PI * lg * j1 - 2.0 / (PI * x) - 0.5 * x / PI * y1s;
    [j0, j1, y0, y1]
}

/// Hankel's expansions `J_ν = √(2/πx)(P cos χ − Q sin χ)`, `Y_ν = √(2/πx)(P sin χ + Q cos χ)`,
/// `χ = x − (ν/2 + ¼)π` (A&S 9.2.5–9.2.10).
fn hankel_asymptotic(x: f64) -> [f64; 4] {
    let pq = |nu: f64| {
        let mu = 4.0 * nu * nu;
        let (mut p, mut q) = (1.0, 0.0);
        let mut term: f64 = 1.0;
        for k in 1..60 {
            let kf = k as f64;
            let next = term * (mu - (2.0 * kf - 1.0).powi(2)) / (kf * 8.0 * x);
            // An asymptotic series: stop at its smallest term.
            if next.abs() >= term.abs() || next.abs() < 1e-17 {
                break;
            }
            term = next;
            if k % 2 == 1 {
                q += if (k / 2) % 2 == 0 { term } else { -term };
            } else {
                p += if (k / 2) % 2 == 1 { -term } else { term };
            }
        }
        (p, q)
    };
    let amp = (2.0 / (PI * x)).sqrt();
    let mut out = [0.0; 4];
    for (i, nu) in [0.0, 1.0].into_iter().enumerate() {
        let (p, q) = pq(nu);
        let chi = x - (0.5 * nu + 0.25) * PI;
        let (s, c) = chi.sin_cos();
        out[i] = amp * (p * c - q * s);
        out[2 + i] = amp * (p * s + q * c);
    }
    out
}

/// Theodorsen's function `C(k) = F + iG = H₁⁽²⁾/(H₁⁽²⁾ + i H₀⁽²⁾)` with `H⁽²⁾ = J − iY`
/// (Theodorsen 1935, eq. (VIII)); `C(0) = 1`, `C(∞) = ½`. `k = ω b / U` must be ≥ 0.
pub fn theodorsen(k: f64) -> Complex {
    if k <= 0.0 {
        return Complex::new(1.0, 0.0);
    }
    let [j0, j1, y0, y1] = bessel_j0_j1_y0_y1(k);
    let h0 = Complex::new(j0, -y0);
    let h1 = Complex::new(j1, -y1);
    let ih0 = Complex::new(-h0.im, h0.re);
    h1.div(h1.add(ih0))
}

/// A rigid flat plate heaving and pitching in a uniform stream: the inputs of the closed forms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeavePitch {
    /// Chord `c`, m.
    pub chord: f64,
    /// Stream speed `U`, m/s.
    pub speed: f64,
    /// Fluid density `ρ`, kg/m³.
    pub density: f64,
    /// Frequency `f`, Hz.
    pub frequency: f64,
    /// Heave amplitude `h₀`, m (heave `h₀ sin ωt`, positive up).
    pub heave: f64,
    /// Pitch amplitude `θ₀`, rad (pitch `θ₀ sin(ωt + φ)`, positive nose up).
    pub pitch: f64,
    /// Phase `φ` by which the pitch leads the heave, rad.
    pub phase: f64,
    /// Pivot as a fraction of the chord from the leading edge.
    pub pivot: f64,
}

/// What Theodorsen and Garrick predict for a [`HeavePitch`] motion (small amplitudes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// `k = π f c / U = ω b / U`.
    pub reduced_frequency: f64,
    /// `C(k)`.
    pub theodorsen: Complex,
    /// Amplitude of the lift coefficient `L / (½ρU²c)`.
    pub lift_coefficient_amplitude: f64,
    /// Phase of the lift relative to `sin ωt` (the heave), rad: `C_L = A sin(ωt + ψ)`.
    pub lift_phase: f64,
    /// Mean thrust over `½ρU²c`.
    pub mean_thrust_coefficient: f64,
    /// Mean leading-edge suction over `½ρU²c`.
    pub mean_suction_coefficient: f64,
    /// Mean input power over `½ρU³c`.
    pub mean_power_coefficient: f64,
    /// `C_T / C_P`.
    pub propulsive_efficiency: f64,
}

impl HeavePitch {
    /// Theodorsen's lift and moment, Garrick's suction, thrust, power and efficiency, evaluated
    /// on complex amplitudes (a signal `x(t) = Im(x̂ e^{iωt})`; mean of a product
    /// `½ Re(x̂ ŷ*)`).
    pub fn predict(&self) -> Prediction {
        let b = 0.5 * self.chord;
        let u = self.speed;
        let rho = self.density;
        let w = 2.0 * PI * self.frequency;
        let k = w * b / u;
        let a = 2.0 * self.pivot - 1.0;
        let c = theodorsen(k);
        let iw = Complex::new(0.0, w);
        // Complex amplitudes: h (up), h_d = −h, θ.
        let h = Complex::new(self.heave, 0.0);
        let hd = h.scale(-1.0);
        let th = Complex::new(self.pitch * self.phase.cos(), self.pitch * self.phase.sin());
        let hd_dot = iw.mul(hd);
        let hd_ddot = iw.mul(hd_dot);
        let th_dot = iw.mul(th);
        let th_ddot = iw.mul(th_dot);
        let q = th.scale(u).add(hd_dot).add(th_dot.scale(b * (0.5 - a)));
        let cq = c.mul(q);
        let lift = hd_ddot
            .add(th_dot.scale(u))
            .add(th_ddot.scale(-b * a))
            .scale(PI * rho * b * b)
            .add(cq.scale(2.0 * PI * rho * u * b));
        let moment = hd_ddot
            .scale(b * a)
            .add(th_dot.scale(-u * b * (0.5 - a)))
            .add(th_ddot.scale(-b * b * (0.125 + a * a)))
            .scale(PI * rho * b * b)
            .add(cq.scale(2.0 * PI * rho * u * b * b * (a + 0.5)));
        let s_amp = cq.add(th_dot.scale(-0.5 * b));
        let mean = |x: Complex, y: Complex| 0.5 * x.mul(y.conj()).re;
        let suction = 2.0 * PI * rho * b * mean(s_amp, s_amp);
        let thrust = suction - mean(lift, th);
        let h_dot = iw.mul(h);
        let power = -(mean(lift, h_dot) + mean(moment, th_dot));
        let qf = 0.5 * rho * u * u * self.chord;
        Prediction {
            reduced_frequency: k,
            theodorsen: c,
            lift_coefficient_amplitude: lift.abs() / qf,
            lift_phase: lift.arg(),
            mean_thrust_coefficient: thrust / qf,
            mean_suction_coefficient: suction / qf,
            mean_power_coefficient: power / (qf * u),
            propulsive_efficiency: thrust * u / power,
        }
    }
}

/// Wagner's indicial lift ratio `Φ(s)` after an impulsive start, `s = 2 U t / c` chords
/// travelled in half-chords, in R. T. Jones's approximation
/// `Φ ≈ 1 − 0.165 e^{−0.0455 s} − 0.335 e^{−0.3 s}` (NACA Report 681; within ~1 % of Wagner's
/// exact function).
pub fn wagner(s: f64) -> f64 {
    1.0 - 0.165 * (-0.0455 * s).exp() - 0.335 * (-0.3 * s).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bessel_values_and_wronskian() {
        // A&S Table 9.1 at x = 1.
        let [j0, j1, y0, y1] = bessel_j0_j1_y0_y1(1.0);
        assert!((j0 - 0.765_197_686_6).abs() < 1e-9);
        assert!((j1 - 0.440_050_585_7).abs() < 1e-9);
        assert!((y0 - 0.088_256_964_2).abs() < 1e-9);
        assert!((y1 + 0.781_212_821_3).abs() < 1e-9);
        // Wronskian J₁Y₀ − J₀Y₁ = 2/(πx) on both sides of the switch to the asymptotics.
        for x in [0.05, 0.3, 2.0, 7.5, 11.9, 12.1, 15.0, 35.0, 100.0] {
            let [j0, j1, y0, y1] = bessel_j0_j1_y0_y1(x);
            let w = j1 * y0 - j0 * y1;
            assert!((w * PI * x / 2.0 - 1.0).abs() < 1e-9, "x = {x}: W = {w}");
        }
        // Continuity across the switch.
        let a = bessel_j0_j1_y0_y1(SERIES_LIMIT);
        let b = hankel_asymptotic(SERIES_LIMIT);
        for i in 0..4 {
            assert!((a[i] - b[i]).abs() < 1e-9, "{i}: {} vs {}", a[i], b[i]);
        }
    }

    #[test]
    fn theodorsen_limits() {
        let c = theodorsen(1e-6);
        assert!((c.re - 1.0).abs() < 1e-4 && c.im.abs() < 1e-4);
        let c = theodorsen(200.0);
        assert!((c.re - 0.5).abs() < 1e-3 && c.im.abs() < 1e-2);
        // Tabulated (Bisplinghoff et al., Table 5-1): C(1) = 0.5394 − 0.1003 i.
        let c = theodorsen(1.0);
        assert!((c.re - 0.5394).abs() < 1e-4 && (c.im + 0.1003).abs() < 1e-4);
    }

    #[test]
    fn garrick_pure_heave_closed_form() {
        let case = HeavePitch {
            chord: 0.1,
            speed: 1.0,
            density: 1000.0,
            frequency: 3.0,
            heave: 0.002,
            pitch: 0.0,
            phase: 0.0,
            pivot: 0.25,
        };
        let p = case.predict();
        let (f, g) = (p.theodorsen.re, p.theodorsen.im);
        let k = p.reduced_frequency;
        let ct = 4.0 * PI * k * k * (f * f + g * g) * (0.002f64 / 0.1).powi(2);
        assert!((p.mean_thrust_coefficient / ct - 1.0).abs() < 1e-12);
        assert!((p.propulsive_efficiency / ((f * f + g * g) / f) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn steady_suction_limit() {
        // k → 0 with a pitch held: suction → π ρ c U² α², i.e. C_S = 2π α².
        let case = HeavePitch {
            chord: 1.0,
            speed: 1.0,
            density: 1.0,
            frequency: 1e-7,
            heave: 0.0,
            pitch: 0.01,
            phase: 0.5 * PI,
            pivot: 0.25,
        };
        let p = case.predict();
        // Mean of α² over a cycle is α₀²/2.
        assert!((p.mean_suction_coefficient / (PI * 0.01 * 0.01) - 1.0).abs() < 1e-6);
        assert!((p.lift_coefficient_amplitude / (2.0 * PI * 0.01) - 1.0).abs() < 1e-6);
    }
}
