//! Vortex fins: a chain of bodies whose fluid loads come from the unsteady lumped-vortex model
//! of [`crate::foil`] instead of the strip (Morison) loads, coupled to the multibody by a
//! partitioned, loosely coupled scheme.
//!
//! - The fin's camber line is the polyline through its bodies' joints and the last body's
//!   tip, each body cut into `panels_per_body` equal panels, the leading edge at the root.
//! - The foil is stepped at the end of an accepted engine step once at least `interval`
//!   seconds have passed since its last step (so the wake's spacing does not follow the
//!   engine's step size); its loads, times the local span and `load_factor`, are held on the
//!   bodies until the next foil step (a zero-order hold, lag ≤ `interval` plus one step).
//! - Added mass is stiff when explicit: a light fin in water carries many times its own mass
//!   in added mass, and a lagged added-mass force is unstable (the added-mass instability of
//!   partitioned fluid–structure solvers). So the bodies keep an added mass in the mass
//!   matrix (implicit; the builder sets it to the flat plate's, lumped per body, see
//!   [`plate_added_mass`]) and the held load is the foil's minus the engine's own added-mass
//!   load at the foil step, `F_foil − F_am`, differenced alike: what stays explicit is only
//!   their difference, which vanishes in heave. What remains — the plate's coupling between
//!   bodies, which the lumped diagonal lacks — limits the scheme to fins that are not both
//!   light and soft (docs/assumptions.md has the measured bound); the remedy is the foil's full
//!   added-mass matrix in the mass matrix.
//! - Only the newest `wake_vortices` wake vortices are kept (a vortex's velocity at the fin
//!   falls as one over its distance; Kelvin's theorem then holds for the kept wake only).

use super::{BodyState, Dynamics, Model, ModelError};
use crate::foil::{BodyState as FoilBody, FoilConfig, FoilError, VortexFoil};
use crate::linalg::{add, cross, perp, rot, rot_t, scale, sub, V2};

/// A fin whose fluid loads come from a [`VortexFoil`] (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct VortexFin {
    /// The fin's bodies from root to tip, each the parent of the next; the polyline runs
    /// from the first body's joint through the joints to the last body's tip.
    pub bodies: Vec<usize>,
    /// Panels per body.
    pub panels_per_body: usize,
    /// Span times load factor of each panel, m (the foil's loads are per unit span).
    pub spans: Vec<f64>,
    /// Least time between two foil steps, s.
    pub interval: f64,
    /// Most wake vortices kept: the oldest beyond are dropped.
    pub wake_vortices: usize,
    /// The foil's settings (panels = bodies × panels per body; the stream is set from the
    /// model's current).
    pub config: FoilConfig,
}

/// Added mass per unit span of the part `[s0, s1]` (from the leading edge) of a flat plate of
/// chord `c` heaving in 2-D potential flow: the plate's `π ρ c²/4` distributed over the chord
/// as its pressure is, `2ρ √(a² − x²)` at `x` from mid-chord (`a = c/2`). Summed over the
/// plate it is exact in heave; in pitch about mid-chord the lumped strips give `πρa⁴/4`, twice
/// the plate's `πρa⁴/8`, so the explicit remainder there is negative and half the implicit
/// part (stable).
pub fn plate_added_mass(density: f64, chord: f64, s0: f64, s1: f64) -> f64 {
    let a = 0.5 * chord;
    // ∫ 2√(a² − x²) dx = x√(a² − x²) + a² asin(x/a).
    let g = |s: f64| {
        let x = (s - a).clamp(-a, a);
        x * (a * a - x * x).max(0.0).sqrt() + a * a * (x / a).clamp(-1.0, 1.0).asin()
    };
    density * (g(s1) - g(s0))
}

/// Run-time state of one vortex fin (its foil with the wake, the held loads); what a
/// [`crate::Checkpoint`] keeps of it.
#[derive(Clone, Debug, PartialEq)]
pub struct VortexSnapshot(pub(crate) VortexState);

/// Run-time state of one vortex fin.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct VortexState {
    foil: VortexFoil,
    pos: Vec<V2>,
    vel: Vec<V2>,
    /// Held load per fin body: force (world, N) and moment about its mass centre (N·m).
    force: Vec<V2>,
    moment: Vec<f64>,
    /// Per fin body at the last two foil steps: lateral velocity through the water (body
    /// axes).
    uy_1: Vec<f64>,
    uy_2: Vec<f64>,
    /// Time of the last foil step, s (`None` before the first).
    t_prev: Option<f64>,
}

impl VortexState {
    pub(crate) fn new(fin: &VortexFin) -> Result<Self, FoilError> {
        let n = fin.config.panels;
        let nb = fin.bodies.len();
        Ok(Self {
            foil: VortexFoil::new(fin.config)?,
            pos: vec![[0.0; 2]; n + 1],
            vel: vec![[0.0; 2]; n + 1],
            force: vec![[0.0; 2]; nb],
            moment: vec![0.0; nb],
            uy_1: vec![0.0; nb],
            uy_2: vec![0.0; nb],
            t_prev: None,
        })
    }

    pub(crate) fn reset(&mut self) {
        self.foil.reset();
        self.force.iter_mut().for_each(|f| *f = [0.0; 2]);
        self.moment.iter_mut().for_each(|m| *m = 0.0);
        self.uy_1.iter_mut().for_each(|u| *u = 0.0);
        self.uy_2.iter_mut().for_each(|u| *u = 0.0);
        self.t_prev = None;
    }
}

/// The run-time states of `model`'s vortex fins, after checking each is a chain of its bodies
/// with matching panels and spans.
pub(crate) fn states(model: &Model) -> Result<Vec<VortexState>, ModelError> {
    let nb = model.bodies.len();
    let mut out = Vec::with_capacity(model.vortex_fins.len());
    for (i, fin) in model.vortex_fins.iter().enumerate() {
        let bad = |reason: String| ModelError::BadVortexFin { fin: i, reason };
        if fin.bodies.is_empty() || fin.panels_per_body == 0 {
            return Err(bad(
                "it needs at least one body and one panel per body".into()
            ));
        }
        for (k, &b) in fin.bodies.iter().enumerate() {
            if b == 0 || b >= nb {
                return Err(bad(format!("body {b} is not a tail body of the model")));
            }
            if k > 0 && model.bodies[b].parent != fin.bodies[k - 1] {
                return Err(bad(format!(
                    "body {b} is not the child of body {}",
                    fin.bodies[k - 1]
                )));
            }
        }
        let n = fin.bodies.len() * fin.panels_per_body;
        if fin.config.panels != n || fin.spans.len() != n {
            return Err(bad(format!(
                "{} bodies × {} panels make {n} panels, but the foil has {} and {} spans",
                fin.bodies.len(),
                fin.panels_per_body,
                fin.config.panels,
                fin.spans.len()
            )));
        }
        if !(fin.interval.is_finite() && fin.interval >= 0.0) {
            return Err(bad(format!("interval = {} s must be ≥ 0", fin.interval)));
        }
        out.push(VortexState::new(fin).map_err(|e| bad(e.to_string()))?);
    }
    Ok(out)
}

impl Dynamics {
    /// Whether the model has vortex fins.
    pub fn has_vortex_fins(&self) -> bool {
        !self.vortex.is_empty()
    }

    /// A copy of the vortex fins' state.
    pub(crate) fn save_vortex(&self) -> Vec<VortexSnapshot> {
        self.vortex.iter().cloned().map(VortexSnapshot).collect()
    }

    /// Back to a saved vortex state (of this model).
    pub(crate) fn load_vortex(&mut self, saved: &[VortexSnapshot]) {
        for (a, b) in self.vortex.iter_mut().zip(saved) {
            a.clone_from(&b.0);
        }
    }

    /// The shortest foil interval of the vortex fins, s (`None` without vortex fins or when
    /// every interval is 0).
    pub fn vortex_interval(&self) -> Option<f64> {
        self.model
            .vortex_fins
            .iter()
            .map(|f| f.interval)
            .filter(|&i| i > 0.0)
            .min_by(f64::total_cmp)
    }

    /// Back to rest: no wake, no held loads.
    pub(crate) fn reset_vortex(&mut self) {
        self.vortex.iter_mut().for_each(VortexState::reset);
    }

    /// Add the held vortex loads to the bodies' external loads.
    pub(crate) fn add_vortex_loads(&mut self) {
        for (fin, vs) in self.model.vortex_fins.iter().zip(&self.vortex) {
            for (k, &b) in fin.bodies.iter().enumerate() {
                let l = &mut self.loads[b];
                l.f_ext = add(l.f_ext, vs.force[k]);
                l.tau_ext += vs.moment[k];
            }
        }
    }

    /// Step every vortex fin whose interval has passed to time `t`, at the kinematics of the
    /// last [`Dynamics::kinematics`] call, and hold its new loads.
    pub(crate) fn advance_vortex(&mut self, t: f64) -> Result<(), FoilError> {
        let current = self.model.current;
        for (fin, vs) in self.model.vortex_fins.iter().zip(self.vortex.iter_mut()) {
            let dt = match vs.t_prev {
                Some(tp) => t - tp,
                None => t,
            };
            if dt.is_nan() || dt <= 0.0 || dt < fin.interval {
                continue;
            }
            let n = fin.config.panels;
            for k in 0..=n {
                let (p, v) = node_of(fin, &self.state, &self.model.bodies, k);
                vs.pos[k] = p;
                vs.vel[k] = v;
            }
            vs.foil.set_stream(current);
            vs.foil.step(
                dt,
                &FoilBody {
                    positions: &vs.pos,
                    velocities: &vs.vel,
                },
            )?;
            let loads = vs.foil.loads();
            // Panel loads times span onto the bodies, about their mass centres.
            vs.force.iter_mut().for_each(|f| *f = [0.0; 2]);
            vs.moment.iter_mut().for_each(|m| *m = 0.0);
            let ppb = fin.panels_per_body;
            for (j, pl) in loads.panels.iter().enumerate() {
                let bi = j / ppb;
                let r = self.state[fin.bodies[bi]].r;
                let s = fin.spans[j];
                for (mag, at) in [
                    (pl.kutta_joukowski, pl.vortex_point),
                    (pl.unsteady, pl.midpoint),
                ] {
                    let f = scale(pl.normal, mag * s);
                    vs.force[bi] = add(vs.force[bi], f);
                    vs.moment[bi] += cross(sub(at, r), f);
                }
            }
            let f = scale(loads.suction, fin.spans[0]);
            let r0 = self.state[fin.bodies[0]].r;
            vs.force[0] = add(vs.force[0], f);
            vs.moment[0] += cross(sub(loads.leading_edge, r0), f);
            // Minus the engine's own added-mass load of each body (see the module docs),
            // differenced as the foil differences its potential, so that in heave the two
            // cancel step by step.
            let c = vs.foil.difference_weights();
            for (k, &b) in fin.bodies.iter().enumerate() {
                let st = &self.state[b];
                let m = self.model.bodies[b].fluid.added_y;
                let u = rot_t(st.c, st.s, sub(st.rd, current));
                let uy_dot = c[0] * u[1] + c[1] * vs.uy_1[k] + c[2] * vs.uy_2[k];
                vs.uy_2[k] = vs.uy_1[k];
                vs.uy_1[k] = u[1];
                // Body axes: F_am = (ω m u_y, −m u̇_y), Munk moment −m u_x u_y.
                let f_am = rot(st.c, st.s, [st.omega * m * u[1], -m * uy_dot]);
                vs.force[k] = sub(vs.force[k], f_am);
                vs.moment[k] += m * u[0] * u[1];
            }
            vs.t_prev = Some(t);
            vs.foil.truncate_wake(fin.wake_vortices);
        }
        Ok(())
    }
}

/// Node `k` of the fin's polyline from the bodies' kinematics.
fn node_of(fin: &VortexFin, st: &[BodyState], bodies: &[super::Body], k: usize) -> (V2, V2) {
    let ppb = fin.panels_per_body;
    let nb = fin.bodies.len();
    let (bi, frac) = if k >= nb * ppb {
        (nb - 1, 1.0)
    } else {
        (k / ppb, (k % ppb) as f64 / ppb as f64)
    };
    let b = fin.bodies[bi];
    let s = &st[b];
    let arm = rot(s.c, s.s, scale(bodies[b].tip, frac));
    (add(s.p, arm), add(s.pd, scale(perp(arm), s.omega)))
}
