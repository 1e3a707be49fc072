//! The unsteady lumped-vortex solver: a polyline body, its bound vortices, the Kutta condition
//! and Kelvin's theorem at every step, a shed wake, and loads from the unsteady Bernoulli
//! equation plus the leading-edge suction. See the [module docs](super) for the theory.

use super::FoilError;
use crate::linalg::{lu_factor, lu_solve, V2};
use std::f64::consts::PI;

/// Regularisation of the velocity a wake vortex induces, at the body and in the wake, and of
/// the velocity induced at a wake vortex (`radius` in m). The bound vortices and the newest
/// wake vortex act on the body's collocation points through the exact point-vortex kernel, as
/// the lumped-vortex rule and the Kutta condition assume; older wake vortices through the core,
/// so that a vortex the fin sweeps back through (a fin beating in still water) does not induce
/// an unbounded velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum VortexCore {
    /// Singular point vortices, `u = Γ / (2π r)`.
    Point,
    /// Kaufmann–Scully core (Vatistas `n = 1`): `u = Γ r / (2π (r² + r_c²))`, no
    /// transcendental functions, the default.
    Scully {
        /// Core radius `r_c`, m.
        radius: f64,
    },
    /// Lamb–Oseen core: `u = Γ (1 − e^{−r²/r_c²}) / (2π r)`, the viscous vortex.
    LambOseen {
        /// Core radius `r_c`, m.
        radius: f64,
    },
}

impl VortexCore {
    fn radius(self) -> f64 {
        match self {
            Self::Point => 0.0,
            Self::Scully { radius } | Self::LambOseen { radius } => radius,
        }
    }
}

/// How the shed wake moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum WakeModel {
    /// Every wake vortex is convected with the local flow: the stream plus the velocity the
    /// body and the whole wake induce (force-free wake, Katz & Plotkin sec. 13.8); the default.
    Free,
    /// The wake moves with the stream only (a frozen, "flat" wake as in Theodorsen's linear
    /// theory); cheaper, for checking the small-amplitude limit.
    Prescribed,
}

/// Settings of a [`VortexFoil`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoilConfig {
    /// Number of panels `N` of the polyline body (`N + 1` nodes, leading edge first).
    pub panels: usize,
    /// Fluid density `ρ`, kg/m³.
    pub density: f64,
    /// Velocity of the fluid far from the body in the world frame, m/s: `[U, 0]` for a foil
    /// in a stream, `[0, 0]` for a body swimming through still water.
    pub stream: V2,
    /// Wake model.
    pub wake: WakeModel,
    /// Vortex core of the wake.
    pub core: VortexCore,
    /// Where the newest wake vortex is put: this fraction of the trailing edge's displacement
    /// relative to the fluid over the last step, behind the trailing edge (Katz & Plotkin
    /// sec. 13.8 recommend 0.2–0.3).
    pub shed_fraction: f64,
    /// Steps planned: wake storage for this many is allocated up front (more steps grow it
    /// geometrically).
    pub planned_steps: usize,
}

impl FoilConfig {
    /// `panels` panels in density `density` and stream `stream`, with a free wake, a
    /// Scully core of 0.1 % of `chord`, shedding at 0.25 of the last trailing-edge step, and
    /// storage for 1000 steps.
    pub fn new(panels: usize, density: f64, stream: V2, chord: f64) -> Self {
        Self {
            panels,
            density,
            stream,
            wake: WakeModel::Free,
            core: VortexCore::Scully {
                radius: 1e-3 * chord,
            },
            shed_fraction: 0.25,
            planned_steps: 1000,
        }
    }

    fn validate(&self) -> Result<(), FoilError> {
        let bad = |what: String| Err(FoilError::InvalidInput(what));
        if !(1..=MAX_PANELS).contains(&self.panels) {
            return bad(format!(
                "panels = {} is out of range: 1 ≤ panels ≤ {MAX_PANELS}",
                self.panels
            ));
        }
        if !(self.density.is_finite() && self.density > 0.0) {
            return bad(format!("density = {} must be finite and > 0", self.density));
        }
        if !(self.stream[0].is_finite() && self.stream[1].is_finite()) {
            return bad(format!("stream = {:?} must be finite", self.stream));
        }
        let r = self.core.radius();
        if !(r.is_finite() && r >= 0.0) {
            return bad(format!("core radius = {r} must be finite and ≥ 0"));
        }
        if !(self.shed_fraction.is_finite() && (0.0..=1.0).contains(&self.shed_fraction)) {
            return bad(format!(
                "shed_fraction = {} is out of range: 0 ≤ shed_fraction ≤ 1",
                self.shed_fraction
            ));
        }
        Ok(())
    }
}

/// Most panels a body may have (the dense `(N+1)²` system is refactored every step).
pub const MAX_PANELS: usize = 1000;

/// Where the body is at the end of a step: node positions and velocities in the world frame,
/// leading edge first, `panels + 1` of each.
#[derive(Clone, Copy, Debug)]
pub struct BodyState<'a> {
    /// Node positions, m.
    pub positions: &'a [V2],
    /// Node velocities, m/s.
    pub velocities: &'a [V2],
}

/// Load on one panel, per unit span: the normal force (pressure difference × panel length)
/// split into the part of the unsteady Bernoulli equation's convective term (the
/// Kutta–Joukowski force of the panel's vortex, acting at its vortex point) and of its
/// `∂Φ/∂t` term (acting at the panel midpoint, where the panel's mean potential jump sits).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PanelLoad {
    /// Bound circulation of the panel, m²/s (counter-clockwise positive).
    pub circulation: f64,
    /// Unit normal, `k × τ` with `τ` the unit tangent from leading to trailing edge.
    pub normal: V2,
    /// Vortex point (quarter panel), m.
    pub vortex_point: V2,
    /// Panel midpoint, m.
    pub midpoint: V2,
    /// Normal force from the convective term, `−ρ Γ (w·τ)`, N/m, along `normal`, at
    /// `vortex_point`.
    pub kutta_joukowski: f64,
    /// Normal force from the unsteady term, `−ρ Δs dΦ̄/dt`, N/m, along `normal`, at
    /// `midpoint` (the added-mass and wake-lag part).
    pub unsteady: f64,
}

impl PanelLoad {
    /// Total normal force of the panel, N/m, along [`PanelLoad::normal`].
    pub fn normal_force(&self) -> f64 {
        self.kutta_joukowski + self.unsteady
    }
}

/// Loads of one step, per unit span.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Loads {
    /// Time since the first step, s.
    pub time: f64,
    /// One entry per panel, leading edge first.
    pub panels: Vec<PanelLoad>,
    /// Leading-edge suction force, N/m, acting at [`Loads::leading_edge`] (the sum of the
    /// tangential Kutta–Joukowski forces of the bound vortices, which in the lumped-vortex
    /// discretisation carry the leading-edge singularity).
    pub suction: V2,
    /// Leading-edge node, m.
    pub leading_edge: V2,
    /// Total force on the body, N/m: the panels' normal forces plus the suction.
    pub force: V2,
    /// Moment of all loads about the world origin, N·m/m, counter-clockwise positive.
    pub moment: f64,
    /// Rate of work of the fluid on the body, W/m (negative when the body drives the fluid).
    pub power_to_body: f64,
    /// Sum of the bound circulations, m²/s.
    pub bound_circulation: f64,
    /// Sum of the wake circulations, dropped vortices included, m²/s (Kelvin:
    /// `−bound_circulation`).
    pub wake_circulation: f64,
}

impl Loads {
    /// Moment of all loads about `p`, N·m/m, counter-clockwise positive.
    pub fn moment_about(&self, p: V2) -> f64 {
        self.moment - (p[0] * self.force[1] - p[1] * self.force[0])
    }
}

/// Velocity induced at `p` by a unit counter-clockwise point vortex at `q`.
#[inline]
fn kernel_point(p: V2, q: V2) -> V2 {
    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
    let r2 = dx * dx + dy * dy;
    if r2 == 0.0 {
        return [0.0, 0.0];
    }
    let f = 1.0 / (2.0 * PI * r2);
    [-dy * f, dx * f]
}

/// The same through the wake's core model (`rc2 = r_c²`).
#[inline]
fn kernel_core(core: VortexCore, rc2: f64, dx: f64, dy: f64) -> V2 {
    let r2 = dx * dx + dy * dy;
    let f = match core {
        VortexCore::Point => {
            if r2 == 0.0 {
                return [0.0, 0.0];
            }
            1.0 / (2.0 * PI * r2)
        }
        VortexCore::Scully { .. } => {
            if r2 + rc2 == 0.0 {
                return [0.0, 0.0];
            }
            1.0 / (2.0 * PI * (r2 + rc2))
        }
        VortexCore::LambOseen { .. } => {
            if r2 == 0.0 {
                return [0.0, 0.0];
            }
            if rc2 == 0.0 {
                1.0 / (2.0 * PI * r2)
            } else {
                -(-r2 / rc2).exp_m1() / (2.0 * PI * r2)
            }
        }
    };
    [-dy * f, dx * f]
}

#[inline]
fn dot(a: V2, b: V2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// A 2-D unsteady lumped-vortex model of a thin body (a flat plate or a flexible camber
/// line) with a shed wake. Built once, stepped many times; after construction a step
/// allocates nothing until the wake outgrows [`FoilConfig::planned_steps`].
#[derive(Clone, Debug, PartialEq)]
pub struct VortexFoil {
    config: FoilConfig,
    /// Vortex (¼) points, collocation (¾) points, midpoints, unit tangents and normals, panel
    /// lengths; body velocities at the vortex, collocation and mid points.
    vortex: Vec<V2>,
    colloc: Vec<V2>,
    mid: Vec<V2>,
    tangent: Vec<V2>,
    normal: Vec<V2>,
    length: Vec<f64>,
    vel_vortex: Vec<V2>,
    vel_colloc: Vec<V2>,
    vel_mid: Vec<V2>,
    leading_edge: V2,
    leading_edge_vel: V2,
    /// Bound circulations of the current step.
    gamma: Vec<f64>,
    /// Mean potential jump `Φ̄_j = Σ_{k<j} Γ_k + ½ Γ_j` now and at the two previous steps.
    phi: Vec<f64>,
    phi_1: Vec<f64>,
    phi_2: Vec<f64>,
    /// Previous two step sizes, s.
    dt_1: f64,
    dt_2: f64,
    /// Wake vortex positions and circulations, oldest first; velocities scratch.
    wake_pos: Vec<V2>,
    wake_gamma: Vec<f64>,
    wake_vel: Vec<V2>,
    /// The `(N+1)²` system, its pivots and right-hand side.
    matrix: Vec<f64>,
    pivots: Vec<usize>,
    rhs: Vec<f64>,
    trailing_edge_prev: Option<V2>,
    /// Circulation of the wake vortices dropped by [`VortexFoil::truncate_wake`], m²/s (still
    /// counted in Kelvin's theorem: it left the body).
    wake_dropped: f64,
    /// Weights of the last step's backward difference `ẋ ≈ c₀ x + c₁ x₋₁ + c₂ x₋₂`.
    difference: [f64; 3],
    steps: usize,
    time: f64,
    loads: Loads,
}

impl VortexFoil {
    /// A solver for a body of `config.panels` panels, at rest with no wake.
    pub fn new(config: FoilConfig) -> Result<Self, FoilError> {
        config.validate()?;
        let n = config.panels;
        let m = n + 1;
        let cap = config.planned_steps.min(1 << 22);
        Ok(Self {
            config,
            vortex: vec![[0.0; 2]; n],
            colloc: vec![[0.0; 2]; n],
            mid: vec![[0.0; 2]; n],
            tangent: vec![[0.0; 2]; n],
            normal: vec![[0.0; 2]; n],
            length: vec![0.0; n],
            vel_vortex: vec![[0.0; 2]; n],
            vel_colloc: vec![[0.0; 2]; n],
            vel_mid: vec![[0.0; 2]; n],
            leading_edge: [0.0; 2],
            leading_edge_vel: [0.0; 2],
            gamma: vec![0.0; n],
            phi: vec![0.0; n],
            phi_1: vec![0.0; n],
            phi_2: vec![0.0; n],
            dt_1: 0.0,
            dt_2: 0.0,
            wake_pos: Vec::with_capacity(cap),
            wake_gamma: Vec::with_capacity(cap),
            wake_vel: Vec::with_capacity(cap),
            matrix: vec![0.0; m * m],
            pivots: vec![0; m],
            rhs: vec![0.0; m],
            trailing_edge_prev: None,
            wake_dropped: 0.0,
            difference: [0.0; 3],
            steps: 0,
            time: 0.0,
            loads: Loads {
                panels: vec![PanelLoad::default(); n],
                ..Loads::default()
            },
        })
    }

    /// The settings.
    pub fn config(&self) -> &FoilConfig {
        &self.config
    }

    /// Back to rest: no wake, no circulation, no history.
    pub fn reset(&mut self) {
        self.wake_pos.clear();
        self.wake_gamma.clear();
        self.wake_vel.clear();
        for v in [
            &mut self.gamma,
            &mut self.phi,
            &mut self.phi_1,
            &mut self.phi_2,
        ] {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        self.dt_1 = 0.0;
        self.dt_2 = 0.0;
        self.trailing_edge_prev = None;
        self.wake_dropped = 0.0;
        self.steps = 0;
        self.time = 0.0;
    }

    /// Set the velocity of the fluid far from the body (world frame), m/s.
    pub fn set_stream(&mut self, stream: V2) {
        self.config.stream = stream;
    }

    /// Drop the oldest wake vortices so that at most `keep` remain. Their circulation still
    /// counts in Kelvin's theorem (it has left the body); only their induced velocity is lost,
    /// which at the body falls as one over their distance.
    pub fn truncate_wake(&mut self, keep: usize) {
        let m = self.wake_pos.len();
        if m > keep {
            let k = m - keep;
            self.wake_dropped += self.wake_gamma[..k].iter().sum::<f64>();
            self.wake_pos.drain(..k);
            self.wake_gamma.drain(..k);
        }
    }

    /// The weights `[c₀, c₁, c₂]` of the backward difference the last step took `dΦ/dt` with
    /// (`ẋ ≈ c₀ x + c₁ x₋₁ + c₂ x₋₂` over the last three steps, from rest before the first), so a
    /// coupled solver can difference its own quantities the same way.
    pub fn difference_weights(&self) -> [f64; 3] {
        self.difference
    }

    /// Steps taken since construction or [`VortexFoil::reset`].
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Wake vortex positions (m) and circulations (m²/s), oldest first.
    pub fn wake(&self) -> (&[V2], &[f64]) {
        (&self.wake_pos, &self.wake_gamma)
    }

    /// Bound circulations of the last step, m²/s, leading edge first.
    pub fn bound_circulation(&self) -> &[f64] {
        &self.gamma
    }

    /// The loads of the last step.
    pub fn loads(&self) -> &Loads {
        &self.loads
    }

    /// Advance by `dt` (s) to the body state `body` (the state at the end of the step): convect
    /// the wake through the old flow for `dt` (explicit Euler, Katz & Plotkin sec. 13.8), move
    /// the body, shed one wake vortex behind the trailing edge, solve the `N` no-penetration
    /// conditions at the ¾-panel points together with Kelvin's theorem for the `N` bound
    /// circulations and the shed one (the ¼–¾ rule puts the Kutta condition at the trailing
    /// edge), and return the loads. The first step starts from rest (an impulsive start).
    pub fn step(&mut self, dt: f64, body: &BodyState<'_>) -> Result<&Loads, FoilError> {
        self.check_input(dt, body)?;
        if self.steps > 0 {
            self.convect_wake(dt);
        }
        self.set_geometry(body);
        self.shed(dt, body);
        self.solve()?;
        self.compute_loads(dt);
        self.trailing_edge_prev = Some(body.positions[self.config.panels]);
        self.steps += 1;
        Ok(&self.loads)
    }

    fn check_input(&self, dt: f64, body: &BodyState<'_>) -> Result<(), FoilError> {
        let n = self.config.panels;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(FoilError::InvalidInput(format!(
                "time step = {dt} s must be finite and > 0"
            )));
        }
        if body.positions.len() != n + 1 || body.velocities.len() != n + 1 {
            return Err(FoilError::InvalidInput(format!(
                "the body has {} panels, so it needs {} node positions and velocities, got {} \
                 and {}",
                n,
                n + 1,
                body.positions.len(),
                body.velocities.len()
            )));
        }
        for (i, (p, v)) in body.positions.iter().zip(body.velocities).enumerate() {
            if !(p.iter().chain(v).all(|x| x.is_finite())) {
                return Err(FoilError::InvalidInput(format!(
                    "node {i}: position {p:?} m or velocity {v:?} m/s is not finite"
                )));
            }
        }
        for j in 0..n {
            let (a, b) = (body.positions[j], body.positions[j + 1]);
            if a == b {
                return Err(FoilError::InvalidInput(format!(
                    "panel {j} has zero length (nodes {j} and {} coincide at {a:?})",
                    j + 1
                )));
            }
        }
        Ok(())
    }

    /// Move every wake vortex with its velocity in the flow of the last step.
    fn convect_wake(&mut self, dt: f64) {
        let s = self.config.stream;
        let m = self.wake_pos.len();
        self.wake_vel.clear();
        self.wake_vel.resize(m, s);
        if self.config.wake == WakeModel::Free {
            let core = self.config.core;
            let rc2 = core.radius().powi(2);
            for i in 0..m {
                let p = self.wake_pos[i];
                let mut u = [0.0, 0.0];
                for (q, g) in self.vortex.iter().zip(&self.gamma) {
                    let k = kernel_core(core, rc2, p[0] - q[0], p[1] - q[1]);
                    u[0] += k[0] * g;
                    u[1] += k[1] * g;
                }
                // Each pair once: the kernel is odd in the separation.
                let gi = self.wake_gamma[i];
                for l in i + 1..m {
                    let q = self.wake_pos[l];
                    let k = kernel_core(core, rc2, p[0] - q[0], p[1] - q[1]);
                    let gl = self.wake_gamma[l];
                    u[0] += k[0] * gl;
                    u[1] += k[1] * gl;
                    self.wake_vel[l][0] -= k[0] * gi;
                    self.wake_vel[l][1] -= k[1] * gi;
                }
                self.wake_vel[i][0] += u[0];
                self.wake_vel[i][1] += u[1];
            }
        }
        for (p, u) in self.wake_pos.iter_mut().zip(&self.wake_vel) {
            p[0] += u[0] * dt;
            p[1] += u[1] * dt;
        }
    }

    fn set_geometry(&mut self, body: &BodyState<'_>) {
        let (x, v) = (body.positions, body.velocities);
        let lerp = |a: V2, b: V2, t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        for j in 0..self.config.panels {
            let d = [x[j + 1][0] - x[j][0], x[j + 1][1] - x[j][1]];
            let len = d[0].hypot(d[1]);
            let t = [d[0] / len, d[1] / len];
            self.length[j] = len;
            self.tangent[j] = t;
            self.normal[j] = [-t[1], t[0]];
            self.vortex[j] = lerp(x[j], x[j + 1], 0.25);
            self.colloc[j] = lerp(x[j], x[j + 1], 0.75);
            self.mid[j] = lerp(x[j], x[j + 1], 0.5);
            self.vel_vortex[j] = lerp(v[j], v[j + 1], 0.25);
            self.vel_colloc[j] = lerp(v[j], v[j + 1], 0.75);
            self.vel_mid[j] = lerp(v[j], v[j + 1], 0.5);
        }
        self.leading_edge = x[0];
        self.leading_edge_vel = v[0];
    }

    /// Put the new wake vortex (strength found by [`VortexFoil::solve`]) behind the trailing
    /// edge along its path relative to the fluid.
    fn shed(&mut self, dt: f64, body: &BodyState<'_>) {
        let n = self.config.panels;
        let te = body.positions[n];
        let s = self.config.stream;
        let prev = self.trailing_edge_prev.unwrap_or([
            te[0] - body.velocities[n][0] * dt,
            te[1] - body.velocities[n][1] * dt,
        ]);
        let d = [te[0] - prev[0] - s[0] * dt, te[1] - prev[1] - s[1] * dt];
        let f = self.config.shed_fraction;
        self.wake_pos.push([te[0] - f * d[0], te[1] - f * d[1]]);
        self.wake_gamma.push(0.0);
    }

    /// Solve for the bound circulations and the newest wake vortex.
    fn solve(&mut self) -> Result<(), FoilError> {
        let n = self.config.panels;
        let m = n + 1;
        let s = self.config.stream;
        let newest = self.wake_pos.len() - 1;
        let x_new = self.wake_pos[newest];
        let core = self.config.core;
        let rc2 = core.radius().powi(2);
        let mut old_total = self.wake_dropped;
        for g in &self.wake_gamma[..newest] {
            old_total += g;
        }
        for i in 0..n {
            let c = self.colloc[i];
            let nr = self.normal[i];
            let row = &mut self.matrix[i * m..(i + 1) * m];
            for j in 0..n {
                row[j] = dot(kernel_point(c, self.vortex[j]), nr);
            }
            row[n] = dot(kernel_point(c, x_new), nr);
            // Known normal velocity at the collocation point: stream + old wake − body.
            let mut u = [s[0] - self.vel_colloc[i][0], s[1] - self.vel_colloc[i][1]];
            for (q, g) in self.wake_pos[..newest].iter().zip(&self.wake_gamma) {
                let k = kernel_core(core, rc2, c[0] - q[0], c[1] - q[1]);
                u[0] += k[0] * g;
                u[1] += k[1] * g;
            }
            self.rhs[i] = -dot(u, nr);
        }
        // Kelvin: the total circulation stays zero.
        self.matrix[n * m..].iter_mut().for_each(|a| *a = 1.0);
        self.rhs[n] = -old_total;
        if !lu_factor(&mut self.matrix, &mut self.pivots, m) {
            return Err(FoilError::Singular { step: self.steps });
        }
        lu_solve(&self.matrix, &self.pivots, m, &mut self.rhs);
        if !self.rhs.iter().all(|x| x.is_finite()) {
            return Err(FoilError::Singular { step: self.steps });
        }
        self.gamma.copy_from_slice(&self.rhs[..n]);
        self.wake_gamma[newest] = self.rhs[n];
        Ok(())
    }

    /// Pressure loads (unsteady Bernoulli) and leading-edge suction.
    fn compute_loads(&mut self, dt: f64) {
        let n = self.config.panels;
        let rho = self.config.density;
        let s = self.config.stream;
        let core = self.config.core;
        let rc2 = core.radius().powi(2);
        // Φ̄_j and its time derivative: second-order backward difference on (possibly
        // unequal) steps, first order on the second step; from rest on the first.
        std::mem::swap(&mut self.phi_2, &mut self.phi_1);
        std::mem::swap(&mut self.phi_1, &mut self.phi);
        let mut cum = 0.0;
        for j in 0..n {
            self.phi[j] = cum + 0.5 * self.gamma[j];
            cum += self.gamma[j];
        }
        self.dt_2 = self.dt_1;
        self.dt_1 = dt;
        let (h1, h2) = (self.dt_1, self.dt_2);
        let (c0, c1, c2) = if self.steps >= 2 {
            (
                (2.0 * h1 + h2) / (h1 * (h1 + h2)),
                -(h1 + h2) / (h1 * h2),
                h1 / (h2 * (h1 + h2)),
            )
        } else {
            (1.0 / h1, -1.0 / h1, 0.0)
        };
        self.difference = [c0, c1, c2];
        let mut force = [0.0, 0.0];
        let mut moment = 0.0;
        let mut power = 0.0;
        let mut suction = [0.0, 0.0];
        let mut bound = 0.0;
        for j in 0..n {
            let p = self.vortex[j];
            // Fluid velocity at the vortex point without its own vortex, relative to the body.
            let mut w = [s[0] - self.vel_vortex[j][0], s[1] - self.vel_vortex[j][1]];
            for k in 0..n {
                if k != j {
                    let kk = kernel_point(p, self.vortex[k]);
                    w[0] += kk[0] * self.gamma[k];
                    w[1] += kk[1] * self.gamma[k];
                }
            }
            for (q, g) in self.wake_pos.iter().zip(&self.wake_gamma) {
                let kk = kernel_core(core, rc2, p[0] - q[0], p[1] - q[1]);
                w[0] += kk[0] * g;
                w[1] += kk[1] * g;
            }
            let g = self.gamma[j];
            let (t, nr) = (self.tangent[j], self.normal[j]);
            let dphi = c0 * self.phi[j] + c1 * self.phi_1[j] + c2 * self.phi_2[j];
            let kj = -rho * g * dot(w, t);
            let un = -rho * self.length[j] * dphi;
            let tang = rho * g * dot(w, nr);
            suction[0] += tang * t[0];
            suction[1] += tang * t[1];
            let f_kj = [kj * nr[0], kj * nr[1]];
            let f_un = [un * nr[0], un * nr[1]];
            let mp = self.mid[j];
            force[0] += f_kj[0] + f_un[0];
            force[1] += f_kj[1] + f_un[1];
            moment += p[0] * f_kj[1] - p[1] * f_kj[0] + mp[0] * f_un[1] - mp[1] * f_un[0];
            power += dot(f_kj, self.vel_vortex[j]) + dot(f_un, self.vel_mid[j]);
            bound += g;
            self.loads.panels[j] = PanelLoad {
                circulation: g,
                normal: nr,
                vortex_point: p,
                midpoint: mp,
                kutta_joukowski: kj,
                unsteady: un,
            };
        }
        let le = self.leading_edge;
        force[0] += suction[0];
        force[1] += suction[1];
        moment += le[0] * suction[1] - le[1] * suction[0];
        power += dot(suction, self.leading_edge_vel);
        self.time += dt;
        let l = &mut self.loads;
        l.time = self.time;
        l.suction = suction;
        l.leading_edge = le;
        l.force = force;
        l.moment = moment;
        l.power_to_body = power;
        l.bound_circulation = bound;
        l.wake_circulation = self.wake_dropped + self.wake_gamma.iter().sum::<f64>();
    }
}
