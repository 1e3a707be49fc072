//! Tethers held exactly ([`Hold::Constraint`]): each adds two rows `d = p − target = 0` to the
//! equations of motion, held by a Lagrange multiplier λ (the pin's force on the body, its
//! reaction on the head):
//!
//! `M q̈ = g + Jᵀ λ`, `J q̈ = γ`, with `J = ∂d/∂q` and `γ = a_target − a_point − 2ω ḋ − ω² d`
//! (the bias accelerations of the target and of the point at `q̈ = 0`; Baumgarte's
//! stabilisation, critically damped at ω, so the drift of the integrated state decays).
//!
//! The accelerations come from the Schur complement `S = J M⁻¹ Jᵀ` (2 rows per tether, so a
//! tiny dense solve): `λ = S⁻¹ (γ − J M⁻¹ g)`, `q̈ = M⁻¹ (g + Jᵀ λ)`. The stage solve of the
//! Rosenbrock-W methods is projected the same way: with `A = M + γh C + γ²h² K`, the stage's
//! velocity `x` solves `A x = b + Jᵀ μ`, `J x (1 + 2ωγh + ω²γ²h²) = J r_v − γh ω² J r_q`
//! (the linearised constraint rows), so the stiffness of the pin is exact and no fast mode is
//! left for the step-size control to resolve.

use super::{Coord, Dynamics, Hold, JointCommand};
use crate::linalg::{add, lu_factor, lu_solve, perp, rot, sub, V2};

/// Storage of the constraint rows, sized once at build.
#[derive(Clone, Debug, Default)]
pub(crate) struct Constraints {
    /// Tethers held exactly, in model order.
    pub(crate) tethers: Vec<usize>,
    /// Their stabilisation rates ω, rad/s.
    rate: Vec<f64>,
    /// Their constraint-force mixing `ε = ω² c` for the compliance `c`, m/(N·s²); and its
    /// share in the stage solve, `ε / (1 + 2ωγh + ω²γ²h²)`.
    eps: Vec<f64>,
    weps: Vec<f64>,
    /// `J` (rows × nd, row-major).
    j: Vec<f64>,
    /// `J̇` (rows × nd): the bias accelerations' `∂(J̇q̇)/∂q̇ = 2J̇` enters the stage rows.
    jd: Vec<f64>,
    /// The stage solve's rows `J + 2γh J̇ / (1 + 2ωγh + ω²γ²h²)` (rows × nd).
    b: Vec<f64>,
    /// `J` and `J̇` at the step's first stage: one stage matrix for all stages.
    wj: Vec<f64>,
    wjd: Vec<f64>,
    /// `γ` per row.
    gamma: Vec<f64>,
    /// `ḋ` per row.
    ddot: Vec<f64>,
    /// `d` per row.
    offset: Vec<f64>,
    /// `M⁻¹ Jᵀ` (rows × nd: row r holds column r).
    y: Vec<f64>,
    /// `[g, Jᵀ rows]` end to end: the right-hand sides of one solve with `M`.
    rhs: Vec<f64>,
    /// `S = J M⁻¹ Jᵀ` factored, and its pivots.
    s: Vec<f64>,
    piv: Vec<usize>,
    /// Multipliers, then a scratch of the same length.
    lambda: Vec<f64>,
    /// `A⁻¹ Jᵀ` and `J A⁻¹ Jᵀ` (factored) of the stage matrix.
    wy: Vec<f64>,
    ws: Vec<f64>,
    wpiv: Vec<usize>,
    /// Each exact tether's target (world) at the last assembly.
    target: Vec<V2>,
    /// Whether the multipliers' forces are already in the body loads of this assembly.
    applied: bool,
}

impl Constraints {
    /// Rows for the exact tethers of `holds` in a model of `nd` coordinates.
    pub(crate) fn new(holds: &[Hold], nd: usize) -> Self {
        let mut c = Constraints::default();
        for (k, h) in holds.iter().enumerate() {
            if let Hold::Constraint {
                stabilization,
                compliance,
            } = *h
            {
                c.tethers.push(k);
                c.rate.push(stabilization);
                // J q̈ + ε λ = γ with ε = ω² c: at rest ω² d = −ε λ, so d = −c λ.
                c.eps.push(stabilization * stabilization * compliance);
            }
        }
        let n = c.rows();
        c.j = vec![0.0; n * nd];
        c.jd = vec![0.0; n * nd];
        c.b = vec![0.0; n * nd];
        c.wj = vec![0.0; n * nd];
        c.wjd = vec![0.0; n * nd];
        c.gamma = vec![0.0; n];
        c.ddot = vec![0.0; n];
        c.offset = vec![0.0; n];
        c.y = vec![0.0; n * nd];
        c.rhs = vec![0.0; (n + 1) * nd];
        c.s = vec![0.0; n * n];
        c.piv = vec![0; n];
        c.lambda = vec![0.0; 2 * n];
        c.wy = vec![0.0; n * nd];
        c.ws = vec![0.0; n * n];
        c.wpiv = vec![0; n];
        c.target = vec![[0.0; 2]; c.tethers.len()];
        c.weps = c.eps.clone();
        c
    }

    /// Number of constraint rows.
    pub(crate) fn rows(&self) -> usize {
        2 * self.tethers.len()
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `x += Σ_r w_r Y_r` for the rows `Y_r` (length `nd`) of `y`.
fn add_rows(x: &mut [f64], y: &[f64], w: &[f64], nd: usize) {
    for (r, &wr) in w.iter().enumerate() {
        for (a, yr) in x.iter_mut().zip(&y[r * nd..(r + 1) * nd]) {
            *a += wr * yr;
        }
    }
}

/// Relative regularisation of the Schur complement: where a pin loses its hold (a straight
/// chain clamped at one end cannot move its other end along itself, so `J`'s axial row
/// vanishes), `S + ε I` with `ε = REGULARIZATION · max diag S` keeps the multiplier finite, as
/// a compliance that only matters in the lost direction.
pub const REGULARIZATION: f64 = 1e-6;

/// `s ← J Y` (`s[r·n + c] = J_r · Y_c`) regularised, plus each pin's mixing `eps` on its rows'
/// diagonal, then LU in place.
fn schur(j: &[f64], y: &[f64], nd: usize, eps: &[f64], s: &mut [f64], piv: &mut [usize]) -> bool {
    let n = 2 * eps.len();
    let mut big: f64 = 0.0;
    for r in 0..n {
        for c in 0..n {
            s[r * n + c] = dot(&j[r * nd..(r + 1) * nd], &y[c * nd..(c + 1) * nd]);
        }
        big = big.max(s[r * n + r].abs());
    }
    for r in 0..n {
        s[r * n + r] += REGULARIZATION * big + eps[r / 2];
    }
    lu_factor(s, piv, n)
}

impl Dynamics {
    /// Whether any tether is held exactly.
    pub fn has_constraints(&self) -> bool {
        !self.con.tethers.is_empty()
    }

    /// The constraint rows `J`, `γ`, `ḋ` at the current (bias) kinematics; clears the
    /// multipliers' loads for this assembly.
    pub(super) fn constraint_rows(&mut self, cmd: &[JointCommand]) {
        let nd = self.coords.len();
        self.con.applied = false;
        for i in 0..self.con.tethers.len() {
            let k = self.con.tethers[i];
            let t = self.model.tethers[k];
            let w = self.con.rate[i];
            self.pin_jacobian(k, cmd);
            let (p, q, vp, vt) = self.tether_points(&t, cmd);
            // Bias accelerations (q̈ = 0): the point's, and the target's in the turning head.
            let st = &self.state[t.body];
            let rp = rot(st.c, st.s, t.point);
            let ap = add(
                add(st.pdd, perp(rp).map(|x| x * st.alpha)),
                rp.map(|x| -x * st.omega * st.omega),
            );
            let h = &self.state[0];
            let (cx, cy) = (cmd[t.channels[0]], cmd[t.channels[1]]);
            let rc = rot(h.c, h.s, [cx.angle, cy.angle]);
            let rcd = rot(h.c, h.s, [cx.rate, cy.rate]);
            let rcdd = rot(h.c, h.s, [cx.accel, cy.accel]);
            let at = add(
                add(add(h.pdd, perp(rc).map(|x| x * h.alpha)), rcdd),
                add(
                    perp(rcd).map(|x| 2.0 * h.omega * x),
                    rc.map(|x| -x * h.omega * h.omega),
                ),
            );
            let d = sub(p, q);
            let dd = sub(vp, vt);
            self.con.target[i] = q;
            for a in 0..2 {
                let r = 2 * i + a;
                for c in 0..nd {
                    self.con.j[r * nd + c] = self.tether_j[c][a];
                    self.con.jd[r * nd + c] = self.tether_jd[c][a];
                }
                self.con.gamma[r] = at[a] - ap[a] - 2.0 * w * dd[a] - w * w * d[a];
                self.con.ddot[r] = dd[a];
                self.con.offset[r] = d[a];
            }
        }
    }

    /// `q̈` of the last assembly with the exact tethers' multipliers, `M` factored: `g` and the
    /// constraint rows `Jᵀ` go through one solve together (`M⁻¹ g`, `Y = M⁻¹ Jᵀ`).
    pub(super) fn solve_constrained(&mut self, qdd: &mut [f64]) -> bool {
        let nd = self.coords.len();
        let c = &mut self.con;
        c.rhs[..nd].copy_from_slice(&self.force);
        c.rhs[nd..].copy_from_slice(&c.j);
        self.tree.solve_many(&mut c.rhs, nd);
        qdd.copy_from_slice(&c.rhs[..nd]);
        c.y.copy_from_slice(&c.rhs[nd..]);
        self.apply_constraints(qdd)
    }

    /// Add the multipliers to `qdd` (the unconstrained `M⁻¹ g`, with `self.tree` holding the
    /// factor of `M`) and their forces to the body loads. `false` when `S` is
    /// singular (the pins fight each other or the point cannot move).
    fn apply_constraints(&mut self, qdd: &mut [f64]) -> bool {
        let nd = self.coords.len();
        let n = self.con.rows();
        if !self.factor_schur(true) {
            return false;
        }
        let c = &mut self.con;
        for r in 0..n {
            c.lambda[r] = c.gamma[r] - dot(&c.j[r * nd..(r + 1) * nd], qdd);
        }
        lu_solve(&c.s, &c.piv, n, &mut c.lambda[..n]);
        add_rows(qdd, &c.y, &c.lambda[..n], nd);
        if !self.con.applied {
            self.con.applied = true;
            for i in 0..self.con.tethers.len() {
                let k = self.con.tethers[i];
                let f: V2 = [self.con.lambda[2 * i], self.con.lambda[2 * i + 1]];
                let t = self.model.tethers[k];
                let st = &self.state[t.body];
                let p = add(st.p, rot(st.c, st.s, t.point));
                let q = self.con.target[i];
                self.tether_force[k] = f;
                self.pin_force(&t, p, q, f);
            }
        }
        true
    }

    /// `Y = M⁻¹ Jᵀ` (unless `y_known`: [`Dynamics::accelerations`] solved it with `g`) and the
    /// factored `S = J Y` (with `self.tree` the factor of M).
    fn factor_schur(&mut self, y_known: bool) -> bool {
        let nd = self.coords.len();
        let c = &mut self.con;
        if !y_known {
            c.y.copy_from_slice(&c.j);
            self.tree.solve_many(&mut c.y, nd);
        }
        schur(&c.j, &c.y, nd, &c.eps, &mut c.s, &mut c.piv)
    }

    /// The geometric stiffness of the pins' forces into the tether stiffness: a force `f` at
    /// `p` has the generalised load `Q_i = f · J_i` with `J_i = ẑ × (p − P_i)` (`P_i` the pivot of
    /// coordinate `i`, the target for the head's yaw), so `K_ij = −∂Q_i/∂q_j = f · (p − P)`
    /// with `P` the pivot of the more distal of the two (compression softens the chain).
    pub(super) fn add_geometric_stiffness(&mut self) {
        for i in 0..self.con.tethers.len() {
            let k = self.con.tethers[i];
            let t = self.model.tethers[k];
            let st = &self.state[t.body];
            let p = add(st.p, rot(st.c, st.s, t.point));
            let (q, f) = (self.con.target[i], self.tether_force[k]);
            self.add_pin_geometric(k, p, q, f);
        }
    }

    /// The geometric stiffness of force `f` held by tether `k` at `p` (target `q`) into the
    /// tether stiffness (see [`Dynamics::add_geometric_stiffness`]).
    pub(super) fn add_pin_geometric(&mut self, k: usize, p: V2, q: V2, f: V2) {
        let nd = self.coords.len();
        let path = &self.tether_path[k];
        for (a, &ca) in path.iter().enumerate() {
            for (b, &cb) in path.iter().enumerate() {
                // The path runs from the body to the root, yaw last: the lower index is the
                // more distal.
                let deeper = path[a.min(b)];
                let pivot = match self.coords[deeper] {
                    Coord::Joint(body) => self.state[body].p,
                    _ => q,
                };
                let r = sub(p, pivot);
                self.k_tether[ca * nd + cb] += f[0] * r[0] + f[1] * r[1];
            }
        }
    }

    /// After [`Dynamics::factor_implicit`] factored `A`: `A⁻¹ Jᵀ` and `J A⁻¹ Jᵀ`.
    pub(super) fn factor_stage_constraints(&mut self, gh: f64) -> bool {
        let nd = self.coords.len();
        let n = self.con.rows();
        let c = &mut self.con;
        c.wj.copy_from_slice(&c.j);
        c.wjd.copy_from_slice(&c.jd);
        c.wy.copy_from_slice(&c.j);
        for r in 0..n {
            lu_solve(
                &self.wfactor,
                &self.wpiv,
                nd,
                &mut c.wy[r * nd..(r + 1) * nd],
            );
        }
        for (i, w) in c.rate.iter().enumerate() {
            let s = 1.0 + 2.0 * w * gh + w * w * gh * gh;
            c.weps[i] = c.eps[i] / s;
            for r in 2 * i..2 * i + 2 {
                for k in r * nd..(r + 1) * nd {
                    c.b[k] = c.j[k] + 2.0 * gh * (1.0 + w * gh) * c.jd[k] / s;
                }
            }
        }
        schur(&c.b, &c.wy, nd, &c.weps, &mut c.ws, &mut c.wpiv)
    }

    /// Project a stage solution: `x` (on entry `A⁻¹ b`) gains `A⁻¹ Jᵀ μ` so that its
    /// constraint rows hold, `J x (1 + 2ωγh + ω²γ²h²) = J r_v − γh ω² J r_q`.
    pub(crate) fn constrain_stage(&mut self, x: &mut [f64], rq: &[f64], rv: &[f64], gh: f64) {
        let nd = self.coords.len();
        let n = self.con.rows();
        let c = &mut self.con;
        for r in 0..n {
            let w = c.rate[r / 2];
            let row = &c.wj[r * nd..(r + 1) * nd];
            let jd = &c.wjd[r * nd..(r + 1) * nd];
            let target = (dot(row, rv) - gh * w * w * dot(row, rq) - 2.0 * w * gh * dot(jd, rq))
                / (1.0 + 2.0 * w * gh + w * w * gh * gh);
            c.lambda[n + r] = target - dot(&c.b[r * nd..(r + 1) * nd], x);
        }
        let (_, mu) = c.lambda.split_at_mut(n);
        lu_solve(&c.ws, &c.wpiv, n, mu);
        add_rows(x, &c.wy, mu, nd);
    }

    /// The velocity change that makes `ḋ = 0` for every exact tether with the least kinetic
    /// energy, `Δv = −M⁻¹ Jᵀ S⁻¹ ḋ`, added to `v` after an assembly at `(q, v)` and a solve
    /// of the accelerations there. `false` when `S` is singular.
    pub(crate) fn project_velocity(&mut self, v: &mut [f64]) -> bool {
        let nd = self.coords.len();
        let n = self.con.rows();
        if !self.factor_schur(false) {
            return false;
        }
        let c = &mut self.con;
        for r in 0..n {
            c.lambda[n + r] = -c.ddot[r];
        }
        let (_, mu) = c.lambda.split_at_mut(n);
        lu_solve(&c.s, &c.piv, n, mu);
        add_rows(v, &c.y, mu, nd);
        true
    }
}
