//! `M q̈ = g` solved in O(bodies) by the articulated-body recursion (Featherstone), in place of
//! the dense mass matrix and its Cholesky factor (O(n³)) at every evaluation of the model.
//!
//! All vectors are planar spatial vectors in world axes about one point `O` (the head's
//! reference point, as the composite sums use): motions `(ω, v_Ox, v_Oy)`, forces
//! `(n_O, f_x, f_y)`. One frame for every body means no transforms between bodies. The
//! recursion solves with a mass matrix only, at zero velocity (the velocity terms are in `g`
//! already), so spatial and classical accelerations coincide:
//!
//! - body inertia about `O` for a translational tensor `T` (rigid plus added mass, world) at
//!   the mass centre `c` and yaw inertia `I_z`: `[[I_z + c×(T ĵc), (c×T)], [T ĵc, T]]` with
//!   `ĵc = ẑ × c`;
//! - a revolute joint with its pivot at `P` moves as `s = (1, P_y, −P_x)`;
//! - leaf to root: `U = Iᴬ s`, `D = sᵀU`, the parent gains `Iᴬ − U Uᵀ/D` (a prescribed joint
//!   is locked here: the parent gains `Iᴬ` whole);
//! - root: the floating head's acceleration `a₀ = (I₀ᴬ)⁻¹ (f₀ − p₀ᴬ)` with `f₀ = (g_ψ, g_x,
//!   g_y)`, or zero when clamped; then root to leaf `q̈ᵢ = (uᵢ − Uᵢᵀ a_parent)/Dᵢ`.

use crate::linalg::{S2, V2};

/// A symmetric 3×3 matrix `[m00, m01, m02, m11, m12, m22]`.
type Sym3 = [f64; 6];

#[inline]
fn sym_mul(m: &Sym3, x: [f64; 3]) -> [f64; 3] {
    [
        m[0] * x[0] + m[1] * x[1] + m[2] * x[2],
        m[1] * x[0] + m[3] * x[1] + m[4] * x[2],
        m[2] * x[0] + m[4] * x[1] + m[5] * x[2],
    ]
}

#[inline]
fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Factored articulated inertias of one configuration, and the scratch of the solves.
#[derive(Clone, Debug, Default)]
pub(super) struct Articulated {
    /// Parent of each body (`parent[i] < i`).
    parent: Vec<usize>,
    /// Coordinate of each body's joint, if free.
    coord: Vec<Option<usize>>,
    /// The floating head's coordinates `[X, Y, Yaw]` (`None`: clamped).
    base: Option<[usize; 3]>,
    /// Articulated inertia of each body's subtree.
    ia: Vec<Sym3>,
    /// Per body with a free joint: its motion `s`, `U = Iᴬ s` and `1/D`.
    s: Vec<[f64; 3]>,
    u: Vec<[f64; 3]>,
    d_inv: Vec<f64>,
    /// Cholesky factor of the head's articulated inertia (lower, row-major 3×3; the
    /// diagonal holds reciprocals), floating base only.
    root: [f64; 9],
    /// Bias forces and accelerations (solve scratch).
    p: Vec<[f64; 3]>,
    a: Vec<[f64; 3]>,
    /// Joint force terms `u = τ − sᵀ pᴬ` per body (solve scratch).
    uj: Vec<f64>,
}

/// Per-body inputs of [`Articulated::factor`].
pub(super) struct BodyInertia {
    /// Translational tensor (rigid plus added), world, `[xx, xy, yy]`.
    pub mt: S2,
    /// Yaw inertia (rigid plus added).
    pub iz: f64,
    /// Mass centre relative to `O`.
    pub c: V2,
    /// Joint pivot relative to `O`.
    pub pivot: V2,
}

impl Articulated {
    /// The recursion of a tree: each body's parent and free joint's coordinate, and the
    /// floating head's coordinates.
    pub(super) fn new(
        parent: Vec<usize>,
        coord: Vec<Option<usize>>,
        base: Option<[usize; 3]>,
    ) -> Self {
        let nb = parent.len();
        Self {
            parent,
            coord,
            base,
            ia: vec![[0.0; 6]; nb],
            s: vec![[0.0; 3]; nb],
            u: vec![[0.0; 3]; nb],
            d_inv: vec![0.0; nb],
            root: [0.0; 9],
            p: vec![[0.0; 3]; 3 * nb],
            a: vec![[0.0; 3]; 3 * nb],
            uj: vec![0.0; 3 * nb],
        }
    }

    /// Factor the articulated inertias of the bodies `body(i)`. `false` when a joint or the
    /// floating head has no inertia left.
    pub(super) fn factor(&mut self, body: impl Fn(usize) -> BodyInertia) -> bool {
        let nb = self.ia.len();
        for i in 0..nb {
            let b = body(i);
            let t = b.mt;
            let c = b.c;
            // T ĵc with ĵc = (−c_y, c_x).
            let tj = [-t[0] * c[1] + t[1] * c[0], -t[1] * c[1] + t[2] * c[0]];
            self.ia[i] = [
                b.iz + c[0] * tj[1] - c[1] * tj[0],
                tj[0],
                tj[1],
                t[0],
                t[1],
                t[2],
            ];
            self.s[i] = [1.0, b.pivot[1], -b.pivot[0]];
        }
        for i in (1..nb).rev() {
            let mut ia = self.ia[i];
            if self.coord[i].is_some() {
                let u = sym_mul(&ia, self.s[i]);
                let d = dot3(self.s[i], u);
                if !(d > 0.0 && d.is_finite()) {
                    return false;
                }
                let di = 1.0 / d;
                ia[0] -= u[0] * u[0] * di;
                ia[1] -= u[0] * u[1] * di;
                ia[2] -= u[0] * u[2] * di;
                ia[3] -= u[1] * u[1] * di;
                ia[4] -= u[1] * u[2] * di;
                ia[5] -= u[2] * u[2] * di;
                self.u[i] = u;
                self.d_inv[i] = di;
            }
            let pa = &mut self.ia[self.parent[i]];
            for k in 0..6 {
                pa[k] += ia[k];
            }
        }
        if self.base.is_some() {
            let m = self.ia[0];
            let full = [m[0], m[1], m[2], m[1], m[3], m[4], m[2], m[4], m[5]];
            self.root = full;
            if !crate::linalg::cholesky(&mut self.root, 3) {
                return false;
            }
        }
        true
    }

    /// Overwrite the generalised force `x` with `M⁻¹ x`.
    pub(super) fn solve(&mut self, x: &mut [f64]) {
        let n = x.len();
        self.solve_many(x, n);
    }

    /// Overwrite each of the generalised forces laid end to end in `x` (each `n` long) with
    /// `M⁻¹` of it. The right-hand sides go through the recursion together: the passes are
    /// chains of dependent operations from body to body, and independent chains overlap.
    pub(super) fn solve_many(&mut self, x: &mut [f64], n: usize) {
        let m = x.len() / n.max(1);
        match m {
            0 => {}
            1 => self.solve_k::<1>(x, n),
            2 => self.solve_k::<2>(x, n),
            3 => self.solve_k::<3>(x, n),
            _ => {
                let (head, rest) = x.split_at_mut(3 * n);
                self.solve_k::<3>(head, n);
                self.solve_many(rest, n);
            }
        }
    }

    fn solve_k<const K: usize>(&mut self, x: &mut [f64], n: usize) {
        let nb = self.ia.len();
        let (p, a, ujs) = (
            &mut self.p[..K * nb],
            &mut self.a[..K * nb],
            &mut self.uj[..K * nb],
        );
        p.fill([0.0; 3]);
        for i in (1..nb).rev() {
            let par = self.parent[i];
            let coord = self.coord[i];
            for k in 0..K {
                let mut pi = p[i * K + k];
                if let Some(c) = coord {
                    let uj = x[k * n + c] - dot3(self.s[i], pi);
                    ujs[i * K + k] = uj;
                    let f = uj * self.d_inv[i];
                    for r in 0..3 {
                        pi[r] += self.u[i][r] * f;
                    }
                }
                let pp = &mut p[par * K + k];
                for r in 0..3 {
                    pp[r] += pi[r];
                }
            }
        }
        for k in 0..K {
            a[k] = match self.base {
                Some([cx, cy, cw]) => {
                    let p0 = p[k];
                    let xk = &mut x[k * n..(k + 1) * n];
                    let mut acc = [xk[cw] - p0[0], xk[cx] - p0[1], xk[cy] - p0[2]];
                    crate::linalg::cholesky_solve(&self.root, 3, &mut acc);
                    xk[cw] = acc[0];
                    xk[cx] = acc[1];
                    xk[cy] = acc[2];
                    acc
                }
                None => [0.0; 3],
            };
        }
        for i in 1..nb {
            let par = self.parent[i];
            let coord = self.coord[i];
            for k in 0..K {
                let mut ai = a[par * K + k];
                if let Some(c) = coord {
                    let qdd = (ujs[i * K + k] - dot3(self.u[i], ai)) * self.d_inv[i];
                    x[k * n + c] = qdd;
                    for r in 0..3 {
                        ai[r] += self.s[i][r] * qdd;
                    }
                }
                a[i * K + k] = ai;
            }
        }
    }
}
