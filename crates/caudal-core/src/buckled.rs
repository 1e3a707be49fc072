//! The precompressed spine of the bistable mode (thesis Sec. 5.2.3, eqs. 5.21–5.28, Figs. 5.8
//! and 5.21): a pinned–pinned buckled beam whose chord is shortened by `ΔL`, one pivot driven
//! in rotation, the other free.
//!
//! # Geometry and sign conventions
//!
//! The arclength `ε` runs from the passive rotational joint E (`ε = 0`, moment-free:
//! `Y₁''(0) = 0` of eq. 5.23) to the driven pivot at the head (`ε = L_s`). `Y₁(ε)` is the
//! deflection from the chord, `φ₂ = Y₁'(0)` the angle of the passive joint and `φ₁ = Y₁'(L_s)`
//! the angle of the driven pivot, both measured from the chord (eq. 5.27). Which physical end
//! is `ε = 0` is not stated in the thesis (ambiguity A06); `Y₁''(0) = 0` makes `ε = 0` the free
//! pin, so it is the passive joint and the actuated rotation is `φ₁`.
//!
//! # Small-slope model (eqs. 5.22–5.28)
//!
//! With `X₁ ≅ (L_c/L_s) ε` (5.22) the moment balance (5.21) gives `Y₁'' + a² Y₁ = c ε` with
//! `a² = F_X1/(E I)`; the boundary conditions (5.23) leave the shape of eq. (5.24),
//! `Y₁ = Q (sin(aε) − ε sin(aL_s)/L_s)`. The chord shortening (5.25) fixes `|Q|` (5.26), and the
//! pivot angles (5.27) and the strain energy (5.28) follow. Writing `x = aL_s`:
//!
//! - `Q = 2 √(L_s ΔL / B(x))`, `B(x) = x² + x sin(2x)/2 + cos(2x) − 1` — eq. (5.26) as printed;
//! - `φ₁ = (Q/L_s)(x cos x − sin x)`, `φ₂ = (Q/L_s)(x − sin x)` — eq. (5.27) as printed;
//! - `V = (E I/2) ∫ (Y₁'')² dε = (E I/4L_s)(Q/L_s)² x³ (x − sin(2x)/2)` — eq. (5.28) with the
//!   square that the printed integrand lacks (ambiguity A18): the printed `(E I/2) ∫ Y₁'' dε`
//!   equals `E I (φ₁ − φ₂)/2`, has units of N·m² and is negative at the stable state;
//! - the moment that holds the driven pivot, `M = E I Y₁''(L_s) = −F_X1 Q sin x`, which is
//!   also `dV/dφ₁` along the equilibrium path (ΔL fixed, virtual work).
//!
//! [`ClosedFormCheck`] re-derives each of these by Simpson integration and finite differences of
//! the shape (5.24) itself.
//!
//! # One cycle, the snap and the energy barrier (Fig. 5.8)
//!
//! `x = aL_s` parametrises the equilibria: `x = π` is the symmetric first mode (the two stable
//! states `±Y`, `|φ₁| = |φ₂| = 2√(ΔL/L_s)`, `V = π² E I ΔL/L_s² = P_cr ΔL`, no moment). Rotating
//! the driven pivot moves the state along `x`; `φ₁(x)` rises monotonically on `0 < x < x_f` and
//! turns back at the fold `x_f = 6.0176` (independent of `ΔL`, `L_s` and `E I`). Past the fold
//! there is no nearby equilibrium with a larger `φ₁`: the stable branch ends and the spine
//! snaps, quasi-statically, to the mirror branch at the same input angle (shape II → III of
//! Fig. 5.8a). The snap angle is `φ₁(x_f) = 1.0324 · 2√(ΔL/L_s)`; since `dV/dx = M dφ₁/dx`,
//! the strain energy is largest on the stable branch exactly at the fold, and the energy
//! barrier is `ΔE = V(x_f) − V(π) = 29.68 E I ΔL/L_s²`. At the fold the moment does not vanish;
//! the moment–angle curve `M(φ₁)` gets a vertical tangent there (the stiffness `dM/dφ₁`
//! changes sign through infinity) and `M` jumps at the snap (Fig. 5.21).
//! [`BuckledBeam::is_stable`] checks the stability of each equilibrium independently, from the
//! second variation of the energy with the driven pivot held.
//!
//! # Exact reference: the inextensible elastica ([`PinnedElastica`])
//!
//! With `θ(s)` the tangent angle from the chord, `(x, y)(s)` the centre line from the passive
//! joint and `P (cos ψ, sin ψ)` the force the pin exerts on that end (`ψ = 0`: pure
//! compression along the chord; `ψ ≠ 0` carries the transverse reaction `F_Y1`), the moment
//! balance of the part `[0, s]` (the pin carries no moment) is `E I θ'(s) = P (x sin ψ −
//! y cos ψ)`; with `x' = cos θ`, `y' = sin θ` its derivative is
//! `θ'' = −(P/E I) sin(θ − ψ)`, `θ'(0) = 0`. For small slopes this is `Y₁''' + a² Y₁' = a² ψ`,
//! the derivative of eq. (5.21), with `ψ = −Q sin(aL_s)/L_s` for the shape (5.24). Shooting on `θ(0) = φ₂` and `ψ` to meet `y(L_s) = 0` and `x(L_s) = L_s − ΔL`
//! gives the same one-parameter family of equilibria, parametrised by `aL_s = L_s √(P/E I)`;
//! for `ψ = 0` it is the symmetric first mode, `ΔL/L_s = 2(1 − E(k)/K(k))`, pivot angle
//! `2 arcsin k`, `P L_s²/E I = 4 K(k)²`, energy `8 E I K (E − (1 − k²) K)/L_s`
//! ([`PinnedElastica::symmetric`]).

use crate::linalg::cholesky;
use std::f64::consts::PI;

/// Why a buckled-beam quantity could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuckledError {
    /// A parameter outside its range.
    #[error("{name} = {value} is out of range: {range}")]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        range: String,
    },
    /// The elastica's shooting did not converge.
    #[error("the elastica did not converge at aL_s = {load_parameter}: {reason}")]
    NoConvergence {
        /// The load parameter `aL_s` at which it failed.
        load_parameter: f64,
        /// What went wrong.
        reason: String,
    },
}

/// Which of the two mirror-image families of equilibria (`Y₁` and `−Y₁`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// `Q > 0`: the passive joint at `φ₂ > 0` in the symmetric state, the driven pivot at
    /// `φ₁ < 0` (state I of Fig. 5.8a).
    Positive,
    /// `Q < 0`: the mirror image.
    Negative,
}

impl Branch {
    /// `+1` or `−1`.
    pub fn sign(self) -> f64 {
        match self {
            Branch::Positive => 1.0,
            Branch::Negative => -1.0,
        }
    }
    /// The other branch.
    pub fn mirror(self) -> Self {
        match self {
            Branch::Positive => Branch::Negative,
            Branch::Negative => Branch::Positive,
        }
    }
}

/// Direction of the input rotation in a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrokeDirection {
    /// The driven angle `φ₁` rises from `−φ_snap` to `+φ_snap` on the positive branch.
    Forward,
    /// It falls back from `+φ_snap` to `−φ_snap` on the negative branch.
    Return,
}

fn out_of_range(name: &'static str, value: f64, range: &str) -> BuckledError {
    BuckledError::OutOfRange {
        name,
        value,
        range: range.to_string(),
    }
}

fn check_geometry(length: f64, rigidity: f64, shortening: f64) -> Result<(), BuckledError> {
    if !(length.is_finite() && length > 0.0) {
        return Err(out_of_range("length", length, "length > 0"));
    }
    if !(rigidity.is_finite() && rigidity > 0.0) {
        return Err(out_of_range("rigidity", rigidity, "rigidity > 0"));
    }
    if !(shortening.is_finite() && shortening > 0.0 && shortening < length) {
        return Err(out_of_range(
            "shortening",
            shortening,
            &format!("0 < shortening < length = {length}"),
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The functions of x = aL_s in eqs. (5.26)–(5.28), with series where they cancel for small x.

/// Below this `x` the closed forms are summed as series (they cancel to `O(x⁶)`).
const SERIES_BELOW: f64 = 1.0;

/// Sum `Σ_{n ≥ n0} term(n)` until the terms fall below `1e-18` of the sum.
fn series(n0: u32, mut term: impl FnMut(u32) -> f64) -> f64 {
    let mut s = 0.0;
    for n in n0..n0 + 60 {
        let t = term(n);
        s += t;
        if t.abs() <= 1e-18 * s.abs() {
            break;
        }
    }
    s
}

/// `x^p / q!` computed as a running product (no overflow for the small `x` used).
fn pow_over_factorial(x: f64, p: u32, q: u32) -> f64 {
    let mut r = x.powi(p as i32);
    for i in 2..=q {
        r /= i as f64;
    }
    r
}

/// `B(x) = x² + x sin(2x)/2 + cos(2x) − 1`, the bracket of eq. (5.26): `∫₀^{L_s} (Y₁')² dε =
/// (Q²/2L_s) B(x)`. Positive for `x > 0`; `B(π) = π²`, `B(2π) = 4π²`, `B ≈ 2x⁶/45` for small `x`.
pub fn shape_factor(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        // Σ_{m≥3} (−1)^m 4^{m−1} (4 − 2m) x^{2m} / (2m)!
        series(3, |m| {
            let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
            sign * 4f64.powi(m as i32 - 1)
                * (4.0 - 2.0 * m as f64)
                * pow_over_factorial(x, 2 * m, 2 * m)
        })
    } else {
        x * x + x * (2.0 * x).sin() / 2.0 + (2.0 * x).cos() - 1.0
    }
}

/// `x cos x − sin x` (eq. 5.27, driven pivot): `φ₁ = (Q/L_s)(x cos x − sin x)`.
fn g_driven(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        // Σ_{n≥1} (−1)^n 2n x^{2n+1} / (2n+1)!
        series(1, |n| {
            let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
            sign * 2.0 * n as f64 * pow_over_factorial(x, 2 * n + 1, 2 * n + 1)
        })
    } else {
        x * x.cos() - x.sin()
    }
}

/// `x − sin x` (eq. 5.27, passive joint): `φ₂ = (Q/L_s)(x − sin x)`.
fn g_passive(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        series(1, |n| {
            let sign = if n % 2 == 0 { -1.0 } else { 1.0 };
            sign * pow_over_factorial(x, 2 * n + 1, 2 * n + 1)
        })
    } else {
        x - x.sin()
    }
}

/// `x − sin(2x)/2` (eq. 5.28): `2 a ∫₀^{L_s} sin²(aε) dε`.
fn g_energy(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        // Σ_{n≥1} (−1)^{n+1} 4^n x^{2n+1} / (2n+1)!
        series(1, |n| {
            let sign = if n % 2 == 0 { -1.0 } else { 1.0 };
            sign * 4f64.powi(n as i32) * pow_over_factorial(x, 2 * n + 1, 2 * n + 1)
        })
    } else {
        x - (2.0 * x).sin() / 2.0
    }
}

/// The fold of the small-slope path: the `x = aL_s` in `(π, 2π)` where `φ₁(x) ∝ (x cos x −
/// sin x)/√B(x)` is largest (`6.0176`). It depends on nothing else: `φ₁`, `φ₂` scale with
/// `√(ΔL/L_s)` and `V` with `E I ΔL/L_s²` at every `x`.
pub fn fold_load_parameter() -> f64 {
    // d/dx [g/√B] = 0  ⇔  g' B − g B'/2 = 0, with g' = −x sin x and
    // B' = 2x + x cos 2x − (3/2) sin 2x. Positive at φ₁ = 0 (x = 4.4934), negative at 2π.
    let f = |x: f64| {
        let b = shape_factor(x);
        let db = 2.0 * x + x * (2.0 * x).cos() - 1.5 * (2.0 * x).sin();
        -x * x.sin() * b - 0.5 * g_driven(x) * db
    };
    bisect(f, 5.0, 2.0 * PI, 200)
}

/// Root of `f` in `[lo, hi]` by bisection (`f(lo)` and `f(hi)` of opposite signs).
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, iterations: usize) -> f64 {
    let flo = f(lo);
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let fm = f(mid);
        if (fm < 0.0) == (flo < 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Composite Simpson rule for `∫_a^b f` on `n` (rounded up to even) intervals.
pub fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let n = n.max(2).div_ceil(2) * 2;
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(a + i as f64 * h);
    }
    s * h / 3.0
}

// ---------------------------------------------------------------------------------------------
// The small-slope model

/// The precompressed spine in the small-slope model of eqs. (5.22)–(5.28).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuckledBeam {
    /// Spine length `L_s`, m.
    pub length: f64,
    /// Flexural rigidity `E I`, N·m².
    pub rigidity: f64,
    /// Precompression `ΔL = L_s − L_c` (eq. 5.25), m.
    pub shortening: f64,
}

/// One equilibrium of the small-slope model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Axial-load parameter `x = aL_s = L_s √(F_X1/E I)`.
    pub load_parameter: f64,
    /// Which mirror-image family.
    pub branch: Branch,
    /// Signed amplitude `Q` of eq. (5.24) (eq. 5.26 with the branch's sign), m.
    pub amplitude: f64,
    /// Driven pivot angle `φ₁ = Y₁'(L_s)` (eq. 5.27), rad.
    pub driven_angle: f64,
    /// Passive joint angle `φ₂ = Y₁'(0)` (eq. 5.27), rad.
    pub passive_angle: f64,
    /// Strain energy `V_s` (eq. 5.28 with the squared integrand), J.
    pub energy: f64,
    /// Moment holding the driven pivot, `E I Y₁''(L_s) = dV/dφ₁`, N·m.
    pub moment: f64,
    /// Axial force `F_X1 = E I a²`, N.
    pub axial_force: f64,
}

/// Eqs. (5.26)–(5.28) against direct numerical integration of the shape (5.24) at one `aL_s`:
/// slopes and curvatures by central differences of `Y₁(ε)`, integrals by Simpson's rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedFormCheck {
    /// `x = aL_s`.
    pub load_parameter: f64,
    /// `|Q|` of eq. (5.26), m.
    pub amplitude: f64,
    /// `|Q|` from `½ ∫ (Y₁')² dε = ΔL` (5.25) integrated numerically, m.
    pub amplitude_numeric: f64,
    /// `½ ∫ (Y₁')² dε` with `Q` of eq. (5.26), m (should be `ΔL`).
    pub shortening_numeric: f64,
    /// `φ₁` of eq. (5.27), rad.
    pub driven_angle: f64,
    /// `Y₁'(L_s)` by differences of the shape, rad.
    pub driven_angle_numeric: f64,
    /// `φ₂` of eq. (5.27), rad.
    pub passive_angle: f64,
    /// `Y₁'(0)` by differences of the shape, rad.
    pub passive_angle_numeric: f64,
    /// `V` of eq. (5.28)'s closed form, J.
    pub energy: f64,
    /// `(E I/2) ∫ (Y₁'')² dε` by Simpson, J.
    pub energy_numeric: f64,
    /// The printed integrand without its square, `(E I/2) ∫ Y₁'' dε`, N·m² (not an energy).
    pub energy_printed_integrand: f64,
    /// `Y₁''(0)` by differences (boundary condition 5.23: zero), 1/m.
    pub passive_curvature_numeric: f64,
    /// `Y₁(L_s)` (boundary condition 5.23: zero), m.
    pub end_deflection: f64,
    /// `E I Y₁''(L_s)` closed form `−F_X1 Q sin x`, N·m.
    pub moment: f64,
    /// `E I Y₁''(L_s)` by differences of the shape, N·m.
    pub moment_numeric: f64,
    /// `dV/dφ₁` by central differences along the path (`ΔV/Δφ₁` over `x ± 10⁻⁵ x`), N·m;
    /// ill-conditioned within about `10⁻³` of the fold, where both differences vanish.
    pub moment_from_energy: f64,
}

/// The snap of the small-slope model (shapes I–III of Fig. 5.8a).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snap {
    /// State I: the stable state at `aL_s = π` (least energy).
    pub minimum: State,
    /// State II: the fold, where the stable branch ends (largest `φ₁`, largest `V`).
    pub fold: State,
    /// State III: the stable state on the mirror branch at the same driven angle.
    pub landing: State,
    /// `V(fold) − V(minimum)`, J (Fig. 5.8b, d).
    pub energy_barrier: f64,
    /// `V(fold) − V(landing)`, J: what the snap releases.
    pub released_energy: f64,
}

impl Snap {
    /// The snap angle `φ₁` at the fold (positive), rad.
    pub fn snap_angle(&self) -> f64 {
        self.fold.driven_angle
    }
}

/// One point of a cycle of the driven pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CyclePoint {
    /// Forward (φ₁ rising) or return stroke.
    pub stroke: StrokeDirection,
    /// The equilibrium.
    pub state: State,
}

impl BuckledBeam {
    /// A spine of length `L_s` (m), rigidity `E I` (N·m²) and precompression `0 < ΔL < L_s` (m).
    ///
    /// # Errors
    /// [`BuckledError::OutOfRange`] for a non-positive or non-finite parameter or `ΔL ≥ L_s`.
    pub fn new(length: f64, rigidity: f64, shortening: f64) -> Result<Self, BuckledError> {
        check_geometry(length, rigidity, shortening)?;
        Ok(Self {
            length,
            rigidity,
            shortening,
        })
    }

    /// `2√(ΔL/L_s)`: `|φ₁| = |φ₂|` at the symmetric stable state, rad.
    pub fn symmetric_angle(&self) -> f64 {
        2.0 * (self.shortening / self.length).sqrt()
    }

    /// `|Q|` of eq. (5.26) at `x = aL_s > 0`, m.
    pub fn amplitude(&self, x: f64) -> f64 {
        2.0 * (self.length * self.shortening / shape_factor(x)).sqrt()
    }

    /// The equilibrium at `x = aL_s > 0` on a branch (eqs. 5.26–5.28 and the pivot moment).
    pub fn state(&self, x: f64, branch: Branch) -> State {
        let l = self.length;
        let ei = self.rigidity;
        let q = branch.sign() * self.amplitude(x);
        let axial_force = ei * x * x / (l * l);
        State {
            load_parameter: x,
            branch,
            amplitude: q,
            driven_angle: q / l * g_driven(x),
            passive_angle: q / l * g_passive(x),
            energy: 0.25 * ei / l * (q / l).powi(2) * x.powi(3) * g_energy(x),
            moment: -axial_force * q * x.sin(),
            axial_force,
        }
    }

    /// Deflection `Y₁(ε)` of eq. (5.24), m.
    pub fn deflection(&self, x: f64, branch: Branch, eps: f64) -> f64 {
        let l = self.length;
        let q = branch.sign() * self.amplitude(x);
        q * ((x * eps / l).sin() - eps * x.sin() / l)
    }

    /// `n + 1` points `(X₁, Y₁)` of the shape in the chord frame, `X₁ = (L_c/L_s) ε` (eq. 5.22),
    /// from the passive joint (`ε = 0`) to the driven pivot, m.
    pub fn shape(&self, x: f64, branch: Branch, n: usize) -> Vec<[f64; 2]> {
        let n = n.max(1);
        let lc = self.length - self.shortening;
        (0..=n)
            .map(|i| {
                let eps = self.length * i as f64 / n as f64;
                [lc / self.length * eps, self.deflection(x, branch, eps)]
            })
            .collect()
    }

    /// Re-derive eqs. (5.26)–(5.28) and the pivot moment at `x = aL_s` from the shape (5.24)
    /// alone, with `intervals` Simpson intervals (e.g. 20 000).
    pub fn check_closed_forms(&self, x: f64, intervals: usize) -> ClosedFormCheck {
        let l = self.length;
        let ei = self.rigidity;
        let st = self.state(x, Branch::Positive);
        // The shape of eq. (5.24) for a given Q, extended smoothly past the ends.
        let shape = |q: f64, e: f64| q * ((x * e / l).sin() - e * x.sin() / l);
        let h = 1e-3 * l;
        let d1 = |q: f64, e: f64| {
            (-shape(q, e + 2.0 * h) + 8.0 * shape(q, e + h) - 8.0 * shape(q, e - h)
                + shape(q, e - 2.0 * h))
                / (12.0 * h)
        };
        let d2 = |q: f64, e: f64| {
            (-shape(q, e + 2.0 * h) + 16.0 * shape(q, e + h) - 30.0 * shape(q, e)
                + 16.0 * shape(q, e - h)
                - shape(q, e - 2.0 * h))
                / (12.0 * h * h)
        };
        let unit = simpson(|e| d1(1.0, e).powi(2), 0.0, l, intervals);
        let q = st.amplitude;
        let energy_of = |xx: f64| self.state(xx, Branch::Positive);
        let dx = 1e-5 * x.max(1.0);
        let (p, m) = (energy_of(x + dx), energy_of(x - dx));
        ClosedFormCheck {
            load_parameter: x,
            amplitude: q,
            amplitude_numeric: (2.0 * self.shortening / unit).sqrt(),
            shortening_numeric: 0.5 * simpson(|e| d1(q, e).powi(2), 0.0, l, intervals),
            driven_angle: st.driven_angle,
            driven_angle_numeric: d1(q, l),
            passive_angle: st.passive_angle,
            passive_angle_numeric: d1(q, 0.0),
            energy: st.energy,
            energy_numeric: 0.5 * ei * simpson(|e| d2(q, e).powi(2), 0.0, l, intervals),
            energy_printed_integrand: 0.5 * ei * simpson(|e| d2(q, e), 0.0, l, intervals),
            passive_curvature_numeric: d2(q, 0.0),
            end_deflection: shape(q, l),
            moment: st.moment,
            moment_numeric: ei * d2(q, l),
            moment_from_energy: (p.energy - m.energy) / (p.driven_angle - m.driven_angle),
        }
    }

    /// The two mirror-image stable states at `aL_s = π` (eq. 5.24 with `Q = ±(2/π)√(L_s ΔL)`):
    /// `[positive, negative]`.
    pub fn stable_states(&self) -> [State; 2] {
        [
            self.state(PI, Branch::Positive),
            self.state(PI, Branch::Negative),
        ]
    }

    /// The `x ∈ (0, x_f]` on the positive branch with `φ₁(x) = target` (`φ₁` rises
    /// monotonically there), or `None` when `target` is outside the branch's range.
    fn load_parameter_at(&self, target: f64, lo: f64, hi: f64) -> Option<f64> {
        let phi = |x: f64| self.state(x, Branch::Positive).driven_angle;
        let (a, b) = (phi(lo), phi(hi));
        if !(target >= a.min(b) && target <= a.max(b)) {
            return None;
        }
        Some(bisect(|x| phi(x) - target, lo, hi, 200))
    }

    /// The stable equilibrium on `branch` with the driven pivot at `φ₁ = driven_angle` (rad),
    /// or `None` when no stable equilibrium of that branch has this angle (`aL_s` from `0.05`
    /// to the fold).
    pub fn stable_equilibrium(&self, driven_angle: f64, branch: Branch) -> Option<State> {
        let x =
            self.load_parameter_at(branch.sign() * driven_angle, 0.05, fold_load_parameter())?;
        Some(self.state(x, branch))
    }

    /// The snap: the fold of the positive branch (end of the stable branch, largest `V`), the
    /// landing state on the mirror branch at the same input angle, the energy barrier and the
    /// energy released.
    pub fn snap(&self) -> Snap {
        let minimum = self.state(PI, Branch::Positive);
        let xf = fold_load_parameter();
        let fold = self.state(xf, Branch::Positive);
        // The mirror branch at φ₁ = +φ_f is the positive branch at φ₁ = −φ_f, below π.
        let xs = self
            .load_parameter_at(-fold.driven_angle, 0.05, PI)
            .unwrap_or(PI);
        let landing = self.state(xs, Branch::Negative);
        Snap {
            minimum,
            fold,
            landing,
            energy_barrier: fold.energy - minimum.energy,
            released_energy: fold.energy - landing.energy,
        }
    }

    /// The energy barrier `ΔE = V_max − V_min` along the stable branch (Fig. 5.8b, d), J.
    pub fn energy_barrier(&self) -> f64 {
        self.snap().energy_barrier
    }

    /// The snap angle: the driven angle `φ₁` at which the stable branch ends, rad.
    pub fn snap_angle(&self) -> f64 {
        self.state(fold_load_parameter(), Branch::Positive)
            .driven_angle
    }

    /// One quasi-static cycle of the driven pivot between `∓φ_snap`, `points_per_stroke + 1`
    /// equally spaced input angles per stroke: the forward stroke on the positive branch (from
    /// the landing state to the fold), then the return stroke on the negative branch. The snap
    /// lies between the last forward point and the first return point (same input angle).
    pub fn cycle(&self, points_per_stroke: usize) -> Vec<CyclePoint> {
        let n = points_per_stroke.max(1);
        let snap = self.snap();
        let xs = snap.landing.load_parameter;
        let xf = snap.fold.load_parameter;
        let phi_f = snap.fold.driven_angle;
        let mut out = Vec::with_capacity(2 * n + 2);
        for (stroke, branch) in [
            (StrokeDirection::Forward, Branch::Positive),
            (StrokeDirection::Return, Branch::Negative),
        ] {
            for i in 0..=n {
                // Along the branch from its landing end to its fold.
                let target = -phi_f + 2.0 * phi_f * i as f64 / n as f64;
                let x = if i == 0 {
                    xs
                } else if i == n {
                    xf
                } else {
                    self.load_parameter_at(target, xs, xf).unwrap_or(xf)
                };
                out.push(CyclePoint {
                    stroke,
                    state: self.state(x, branch),
                });
            }
        }
        out
    }

    /// Whether the equilibrium at `x = aL_s` is stable with the driven pivot held and `ΔL`
    /// fixed: the second variation `∫ (E I η''² − F_X1 η'²) dε` is positive for every
    /// admissible `η` (`η(0) = η(L_s) = 0`, `η'(L_s) = 0`, `∫ Y₁' η' dε = 0`). Evaluated with
    /// `elements` Hermite-cubic beam elements (e.g. 40). The same for both branches.
    pub fn is_stable(&self, x: f64, elements: usize) -> bool {
        let ne = elements.max(2);
        let l = self.length;
        let h = l / ne as f64;
        let nd = 2 * (ne + 1);
        // Stiffness (EI = 1) and geometric stiffness of one element, dofs (w_i, w'_i, w_j, w'_j).
        let ke = [
            [12.0, 6.0 * h, -12.0, 6.0 * h],
            [6.0 * h, 4.0 * h * h, -6.0 * h, 2.0 * h * h],
            [-12.0, -6.0 * h, 12.0, -6.0 * h],
            [6.0 * h, 2.0 * h * h, -6.0 * h, 4.0 * h * h],
        ];
        let kg = [
            [36.0, 3.0 * h, -36.0, 3.0 * h],
            [3.0 * h, 4.0 * h * h, -3.0 * h, -h * h],
            [-36.0, -3.0 * h, 36.0, -3.0 * h],
            [3.0 * h, -h * h, -3.0 * h, 4.0 * h * h],
        ];
        let a2 = (x / l).powi(2);
        let mut hm = vec![0.0; nd * nd];
        let mut gm = vec![0.0; nd * nd];
        for e in 0..ne {
            for r in 0..4 {
                for c in 0..4 {
                    let (i, j) = (2 * e + r, 2 * e + c);
                    hm[i * nd + j] += ke[r][c] / h.powi(3) - a2 * kg[r][c] / (30.0 * h);
                    gm[i * nd + j] += kg[r][c] / (30.0 * h);
                }
            }
        }
        // The constraint's gradient ∫ Y₁' N_i' dε ≈ K_G y with the nodal values of the shape.
        let st = self.state(x, Branch::Positive);
        let q = st.amplitude;
        let mut y = vec![0.0; nd];
        for i in 0..=ne {
            let e = i as f64 * h;
            y[2 * i] = q * ((x * e / l).sin() - e * x.sin() / l);
            y[2 * i + 1] = q * (x / l * (x * e / l).cos() - x.sin() / l);
        }
        // Free dofs: all but w(0), w(L_s), w'(L_s).
        let free: Vec<usize> = (1..nd - 2).collect();
        let m = free.len();
        let mut hf = vec![0.0; m * m];
        let mut g = vec![0.0; m];
        for (a, &i) in free.iter().enumerate() {
            for (b, &j) in free.iter().enumerate() {
                hf[a * m + b] = hm[i * nd + j];
            }
            g[a] = (0..nd).map(|j| gm[i * nd + j] * y[j]).sum();
        }
        // Householder reflector P = I − β v vᵀ with P g ∝ e₀; the null space of gᵀ is spanned
        // by P e₁ … P e_{m−1}, so the projected Hessian is (P H P)[1.., 1..].
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return false;
        }
        let mut v = g.clone();
        v[0] += if g[0] >= 0.0 { norm } else { -norm };
        let vv: f64 = v.iter().map(|t| t * t).sum();
        let beta = 2.0 / vv;
        let p: Vec<f64> = (0..m)
            .map(|i| (0..m).map(|j| hf[i * m + j] * v[j]).sum())
            .collect();
        let vp: f64 = v.iter().zip(&p).map(|(a, b)| a * b).sum();
        let k = m - 1;
        let mut proj = vec![0.0; k * k];
        for i in 0..k {
            for j in 0..k {
                let (a, b) = (i + 1, j + 1);
                proj[i * k + j] = hf[a * m + b] - beta * v[a] * p[b] - beta * p[a] * v[b]
                    + beta * beta * vp * v[a] * v[b];
            }
        }
        cholesky(&mut proj, k)
    }
}

// ---------------------------------------------------------------------------------------------
// Complete elliptic integrals

/// Complete elliptic integrals of the first and second kind `(K(k), E(k))` of modulus
/// `0 ≤ k < 1`, by the arithmetic–geometric mean.
pub fn elliptic_ke(k: f64) -> (f64, f64) {
    let mut a = 1.0;
    let mut b = (1.0 - k * k).sqrt();
    let mut c = k;
    let mut pow2 = 0.5;
    let mut sum = 0.5 * c * c;
    for _ in 0..60 {
        if c.abs() < 1e-17 {
            break;
        }
        let an = 0.5 * (a + b);
        let bn = (a * b).sqrt();
        c = 0.5 * (a - b);
        pow2 *= 2.0;
        sum += pow2 * c * c;
        a = an;
        b = bn;
    }
    let kk = PI / (2.0 * a);
    (kk, kk * (1.0 - sum))
}

// ---------------------------------------------------------------------------------------------
// The elastica

/// The same spine as an inextensible elastica (exact large deflections): `θ'' = −(P/E I)
/// sin(θ − ψ)` on `0 ≤ s ≤ L_s`, `θ'(0) = 0`, ends on the chord `L_c = L_s − ΔL` apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinnedElastica {
    /// Spine length `L_s`, m.
    pub length: f64,
    /// Flexural rigidity `E I`, N·m².
    pub rigidity: f64,
    /// Chord shortening `ΔL`, m.
    pub shortening: f64,
    /// Runge–Kutta steps along the spine per shot (e.g. 800).
    pub steps: usize,
}

/// One equilibrium of the elastica.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticaState {
    /// `aL_s = L_s √(P/E I)` with `P` the magnitude of the end force.
    pub load_parameter: f64,
    /// Direction `ψ` of the end force from the chord, rad.
    pub force_angle: f64,
    /// Driven pivot angle `φ₁ = θ(L_s)`, rad.
    pub driven_angle: f64,
    /// Passive joint angle `φ₂ = θ(0)`, rad.
    pub passive_angle: f64,
    /// Strain energy `(E I/2) ∫ θ'² ds`, J.
    pub energy: f64,
    /// Moment holding the driven pivot, `E I θ'(L_s)`, N·m.
    pub moment: f64,
    /// Magnitude of the end force `P`, N.
    pub force: f64,
}

impl ElasticaState {
    /// The mirror image (`θ → −θ`).
    pub fn mirror(&self) -> Self {
        Self {
            force_angle: -self.force_angle,
            driven_angle: -self.driven_angle,
            passive_angle: -self.passive_angle,
            moment: -self.moment,
            ..*self
        }
    }
}

/// The snap of the elastica (as [`Snap`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticaSnap {
    /// The symmetric stable state (least energy).
    pub minimum: ElasticaState,
    /// The fold of `φ₁` along the path: the end of the stable branch.
    pub fold: ElasticaState,
    /// The stable state on the mirror branch at the fold's driven angle.
    pub landing: ElasticaState,
    /// `V(fold) − V(minimum)`, J.
    pub energy_barrier: f64,
    /// `V(fold) − V(landing)`, J.
    pub released_energy: f64,
}

/// The end of one shot and its sensitivities to `θ(0)` and `ψ`.
struct Shot {
    theta: f64,
    kappa: f64,
    x: f64,
    y: f64,
    bending: f64,
    dx: [f64; 2],
    dy: [f64; 2],
}

/// Continuation step in `aL_s`.
const CONTINUATION_STEP: f64 = 0.02;

impl PinnedElastica {
    /// An elastica of length `L_s` (m), rigidity `E I` (N·m²) and shortening `0 < ΔL < L_s`
    /// (m), 800 integration steps.
    ///
    /// # Errors
    /// [`BuckledError::OutOfRange`] as [`BuckledBeam::new`].
    pub fn new(length: f64, rigidity: f64, shortening: f64) -> Result<Self, BuckledError> {
        check_geometry(length, rigidity, shortening)?;
        Ok(Self {
            length,
            rigidity,
            shortening,
            steps: 800,
        })
    }

    /// The modulus `k` of the symmetric first mode: `ΔL/L_s = 2 (1 − E(k)/K(k))`.
    pub fn modulus(&self) -> f64 {
        let r = self.shortening / self.length;
        bisect(
            |k| {
                let (kk, ee) = elliptic_ke(k);
                2.0 * (1.0 - ee / kk) - r
            },
            0.0,
            1.0 - 1e-15,
            200,
        )
    }

    /// The symmetric stable state (first mode, positive branch: `φ₂ = +2 arcsin k`,
    /// `φ₁ = −φ₂`) from the elliptic-integral solution.
    pub fn symmetric(&self) -> ElasticaState {
        let k = self.modulus();
        let (kk, ee) = elliptic_ke(k);
        let l = self.length;
        let ei = self.rigidity;
        let angle = 2.0 * k.asin();
        ElasticaState {
            load_parameter: 2.0 * kk,
            force_angle: 0.0,
            driven_angle: -angle,
            passive_angle: angle,
            energy: 8.0 * ei * kk * (ee - (1.0 - k * k) * kk) / l,
            moment: 0.0,
            force: 4.0 * kk * kk * ei / (l * l),
        }
    }

    /// Mid-span deflection of the symmetric state, `k L_s / K(k)`, m.
    pub fn symmetric_deflection(&self) -> f64 {
        let k = self.modulus();
        k * self.length / elliptic_ke(k).0
    }

    /// Integrate from the passive joint with `θ(0) = theta0`, end force along `psi`, load
    /// parameter `x`; with the sensitivities of `(x, y)(L_s)` to `θ(0)` and `ψ`.
    fn shoot(&self, x: f64, theta0: f64, psi: f64) -> Shot {
        let n = self.steps.max(10);
        let l = self.length;
        let h = l / n as f64;
        let c = (x / l).powi(2);
        // u = [θ, κ, x, y, ∫κ², θ_a, κ_a, x_a, y_a, θ_b, κ_b, x_b, y_b] (a: ∂/∂θ₀, b: ∂/∂ψ)
        let f = |u: &[f64; 13]| -> [f64; 13] {
            let (s, co) = u[0].sin_cos();
            let (sd, cd) = (u[0] - psi).sin_cos();
            [
                u[1],
                -c * sd,
                co,
                s,
                u[1] * u[1],
                u[6],
                -c * cd * u[5],
                -s * u[5],
                co * u[5],
                u[10],
                -c * cd * (u[9] - 1.0),
                -s * u[9],
                co * u[9],
            ]
        };
        let mut u = [0.0; 13];
        u[0] = theta0;
        u[5] = 1.0;
        for _ in 0..n {
            crate::ode::rk4_step(|_, u| f(u), 0.0, &mut u, h);
        }
        Shot {
            theta: u[0],
            kappa: u[1],
            x: u[2],
            y: u[3],
            bending: u[4],
            dx: [u[7], u[11]],
            dy: [u[8], u[12]],
        }
    }

    /// The equilibrium at load parameter `x = aL_s`, by Newton from the guess `(θ(0), ψ)`.
    ///
    /// # Errors
    /// [`BuckledError::NoConvergence`] when Newton fails (a bad guess, or no equilibrium).
    pub fn solve(&self, x: f64, guess: (f64, f64)) -> Result<ElasticaState, BuckledError> {
        let l = self.length;
        let lc = l - self.shortening;
        let (mut th, mut psi) = guess;
        let fail = |reason: String| BuckledError::NoConvergence {
            load_parameter: x,
            reason,
        };
        for _ in 0..60 {
            let s = self.shoot(x, th, psi);
            let r = [s.y / l, (s.x - lc) / l];
            if !(r[0].is_finite() && r[1].is_finite()) {
                return Err(fail("non-finite residual".into()));
            }
            if r[0].abs() + r[1].abs() < 1e-13 {
                let ei = self.rigidity;
                return Ok(ElasticaState {
                    load_parameter: x,
                    force_angle: psi,
                    driven_angle: s.theta,
                    passive_angle: th,
                    energy: 0.5 * ei * s.bending,
                    moment: ei * s.kappa,
                    force: ei * (x / l).powi(2),
                });
            }
            let j = [[s.dy[0] / l, s.dy[1] / l], [s.dx[0] / l, s.dx[1] / l]];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det.abs() <= 1e-300 || !det.is_finite() {
                return Err(fail("singular Jacobian".into()));
            }
            let mut d0 = (j[1][1] * r[0] - j[0][1] * r[1]) / det;
            let mut d1 = (-j[1][0] * r[0] + j[0][0] * r[1]) / det;
            let big = d0.abs().max(d1.abs());
            if big > 0.2 {
                d0 *= 0.2 / big;
                d1 *= 0.2 / big;
            }
            th -= d0;
            psi -= d1;
        }
        Err(fail("no convergence in 60 Newton steps".into()))
    }

    /// A guess for [`PinnedElastica::solve`] at `x` from the small-slope state (positive branch).
    fn small_slope_guess(&self, x: f64) -> (f64, f64) {
        let b = BuckledBeam {
            length: self.length,
            rigidity: self.rigidity,
            shortening: self.shortening,
        };
        let st = b.state(x, Branch::Positive);
        (st.passive_angle, -st.amplitude * x.sin() / self.length)
    }

    /// Continue the positive branch from the symmetric state in steps of `±step` in `aL_s`
    /// while `keep(previous, current)` holds; returns the solved states in order.
    fn continue_branch(
        &self,
        step: f64,
        max_steps: usize,
        keep: impl Fn(&ElasticaState, &ElasticaState) -> bool,
    ) -> Result<Vec<ElasticaState>, BuckledError> {
        let s0 = self.symmetric();
        let s0 = self.solve(s0.load_parameter, (s0.passive_angle, 0.0))?;
        let mut out = vec![s0];
        for _ in 0..max_steps {
            let n = out.len();
            let last = out[n - 1];
            let guess = if n >= 2 {
                let prev = out[n - 2];
                (
                    2.0 * last.passive_angle - prev.passive_angle,
                    2.0 * last.force_angle - prev.force_angle,
                )
            } else {
                (last.passive_angle, last.force_angle)
            };
            let x = last.load_parameter + step;
            if x <= 1e-3 {
                break;
            }
            let next = self.solve(x, guess)?;
            let go_on = keep(&last, &next);
            out.push(next);
            if !go_on {
                break;
            }
        }
        Ok(out)
    }

    /// The snap of the elastica: the fold of `φ₁` along the positive branch (refined by golden
    /// section), the landing state on the mirror branch and the energy barrier.
    ///
    /// # Errors
    /// [`BuckledError::NoConvergence`] when the continuation fails.
    pub fn snap(&self) -> Result<ElasticaSnap, BuckledError> {
        let up = self.continue_branch(CONTINUATION_STEP, 2000, |a, b| {
            b.driven_angle > a.driven_angle
        })?;
        let n = up.len();
        if n < 3 {
            return Err(BuckledError::NoConvergence {
                load_parameter: up[n - 1].load_parameter,
                reason: "no fold found".into(),
            });
        }
        // Golden section for the largest φ₁ on [x_{n−3}, x_{n−1}], warm-started from x_{n−2}.
        let mid = up[n - 2];
        let mut guess = (mid.passive_angle, mid.force_angle);
        let (mut a, mut b) = (up[n - 3].load_parameter, up[n - 1].load_parameter);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let eval = |x: f64, guess: &mut (f64, f64)| -> Result<ElasticaState, BuckledError> {
            let s = self.solve(x, *guess)?;
            *guess = (s.passive_angle, s.force_angle);
            Ok(s)
        };
        let mut c = b - g * (b - a);
        let mut d = a + g * (b - a);
        let mut fc = eval(c, &mut guess)?;
        let mut fd = eval(d, &mut guess)?;
        for _ in 0..60 {
            if (b - a).abs() < 1e-9 {
                break;
            }
            if fc.driven_angle > fd.driven_angle {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = eval(c, &mut guess)?;
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = eval(d, &mut guess)?;
            }
        }
        let fold = if fc.driven_angle > fd.driven_angle {
            fc
        } else {
            fd
        };
        let minimum = up[0];
        // Landing: the positive branch below the symmetric state where φ₁ = −φ_f.
        let target = -fold.driven_angle;
        let down =
            self.continue_branch(-CONTINUATION_STEP, 2000, |_, b| b.driven_angle > target)?;
        let m = down.len();
        let (lo, hi) = (down[m - 1], down[m.saturating_sub(2)]);
        if lo.driven_angle > target {
            return Err(BuckledError::NoConvergence {
                load_parameter: lo.load_parameter,
                reason: "no landing state found on the mirror branch".into(),
            });
        }
        let mut guess = (hi.passive_angle, hi.force_angle);
        let (mut xa, mut xb) = (lo.load_parameter, hi.load_parameter);
        let mut landing = hi;
        for _ in 0..60 {
            let xm = 0.5 * (xa + xb);
            let s = self.solve(xm, guess)?;
            guess = (s.passive_angle, s.force_angle);
            landing = s;
            if s.driven_angle > target {
                xb = xm;
            } else {
                xa = xm;
            }
            if (xb - xa).abs() < 1e-12 {
                break;
            }
        }
        let landing = landing.mirror();
        Ok(ElasticaSnap {
            minimum,
            fold,
            landing,
            energy_barrier: fold.energy - minimum.energy,
            released_energy: fold.energy - landing.energy,
        })
    }

    /// One quasi-static cycle (as [`BuckledBeam::cycle`]): the positive branch from the landing
    /// state to the fold at `points_per_stroke + 1` equally spaced load parameters, then its
    /// mirror image for the return stroke.
    ///
    /// # Errors
    /// [`BuckledError::NoConvergence`] when the continuation fails.
    pub fn cycle(
        &self,
        points_per_stroke: usize,
    ) -> Result<Vec<(StrokeDirection, ElasticaState)>, BuckledError> {
        let snap = self.snap()?;
        let n = points_per_stroke.max(1);
        let start = snap.landing.mirror();
        let (xs, xf) = (start.load_parameter, snap.fold.load_parameter);
        let mut guess = (start.passive_angle, start.force_angle);
        let mut forward = Vec::with_capacity(n + 1);
        for i in 0..=n {
            let s = if i == 0 {
                start
            } else if i == n {
                snap.fold
            } else {
                let x = xs + (xf - xs) * i as f64 / n as f64;
                // March in small steps so that Newton always starts close.
                let s = self.solve(x, guess)?;
                guess = (s.passive_angle, s.force_angle);
                s
            };
            forward.push(s);
        }
        let mut out: Vec<(StrokeDirection, ElasticaState)> = forward
            .iter()
            .map(|s| (StrokeDirection::Forward, *s))
            .collect();
        out.extend(
            forward
                .iter()
                .map(|s| (StrokeDirection::Return, s.mirror())),
        );
        Ok(out)
    }

    /// The equilibrium at `x` continued from the small-slope guess (good for small `ΔL/L_s`).
    ///
    /// # Errors
    /// [`BuckledError::NoConvergence`] when Newton fails from that guess.
    pub fn solve_from_small_slope(&self, x: f64) -> Result<ElasticaState, BuckledError> {
        self.solve(x, self.small_slope_guess(x))
    }

    /// `n + 1` points `(x, y)` of the shape of a state in the chord frame, from the passive
    /// joint to the driven pivot, m.
    pub fn shape(&self, state: &ElasticaState, n: usize) -> Vec<[f64; 2]> {
        let n = n.max(1);
        let sub = (self.steps.max(10) / n).max(1);
        let h = self.length / (n * sub) as f64;
        let c = (state.load_parameter / self.length).powi(2);
        let psi = state.force_angle;
        let f =
            |u: [f64; 4]| -> [f64; 4] { [u[1], -c * (u[0] - psi).sin(), u[0].cos(), u[0].sin()] };
        let mut u = [state.passive_angle, 0.0, 0.0, 0.0];
        let mut pts = vec![[0.0, 0.0]];
        for _ in 0..n {
            for _ in 0..sub {
                crate::ode::rk4_step(|_, u| f(*u), 0.0, &mut u, h);
            }
            pts.push([u[2], u[3]]);
        }
        pts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_and_direct_forms_agree_at_the_switch() {
        type F = fn(f64) -> f64;
        let pairs: [(F, F); 4] = [
            (shape_factor, |x| {
                x * x + x * (2.0 * x).sin() / 2.0 + (2.0 * x).cos() - 1.0
            }),
            (g_driven, |x| x * x.cos() - x.sin()),
            (g_passive, |x| x - x.sin()),
            (g_energy, |x| x - (2.0 * x).sin() / 2.0),
        ];
        for (f, direct) in pairs {
            for x in [0.5, 0.9, 0.999_999] {
                let (a, b) = (f(x), direct(x));
                assert!((a - b).abs() < 1e-11 * b.abs(), "x = {x}: {a} vs {b}");
            }
        }
        assert!((shape_factor(0.01) / (2.0 / 45.0 * 0.01f64.powi(6)) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn elliptic_integrals_at_known_points() {
        let (k0, e0) = elliptic_ke(0.0);
        assert!((k0 - PI / 2.0).abs() < 1e-15 && (e0 - PI / 2.0).abs() < 1e-15);
        // K(1/√2) = 1.854074677301372, E(1/√2) = 1.350643881047675.
        let (k, e) = elliptic_ke(0.5f64.sqrt());
        assert!((k - 1.854_074_677_301_372).abs() < 1e-13);
        assert!((e - 1.350_643_881_047_675).abs() < 1e-13);
    }
}
