//! The planar multibody engine: a tree of rigid bodies rooted at a floating (or clamped) head,
//! joints that are prescribed by a gait, passive torsional springs with dampers (the fin
//! segments, eqs. 3.19–3.20) or torque-driven servos. Fluid loads act on every body (drag and
//! added mass in body axes, see [`crate::hydro`]); added mass enters the mass matrix. A fin's
//! trailing edge may also shed momentum into the wake ([`TrailingEdge`], off unless asked).
//!
//! Generalised coordinates are the head pose `(x, y, ψ₀)` (when floating) and the angles of the
//! non-prescribed joints. With body velocities `ṙ_b = J_b q̇ + (prescribed part)`, the equations
//! of motion are `M(q) q̈ = g(q, q̇, t)` with `M = Σ J_bᵀ M_b J_b` (rigid plus added inertia) and
//! `g` the projected loads minus bias inertia. This projected Newton–Euler form is equivalent
//! to eqs. (3.9)–(3.21) solved together; `g` is assembled in O(bodies) with composite sums and
//! `M q̈ = g` solved in O(bodies) by the articulated-body recursion (`articulated`); the dense
//! `M` is built only for the integrator's stage matrix. The inner loop does no allocation.

mod articulated;
mod constraint;
mod vortex;

pub use vortex::{plate_added_mass, VortexFin, VortexSnapshot};

use crate::actuator::Servo;
use crate::hydro::BodyFluid;
use crate::linalg::{
    add, cross, lu_factor, lu_solve, perp, rot, rot_t, rotate_diag, rotate_sym, smul, sub, S2, V2,
};

/// How a body is attached to its parent.
#[derive(Clone, Debug, PartialEq)]
pub enum Joint {
    /// The head (root body); has no joint.
    Base,
    /// Angle follows gait channel `channel` exactly (ideal position control).
    Prescribed {
        /// Gait channel index.
        channel: usize,
    },
    /// Passive torsional spring and damper: `τ = −k (θ − θ₀) − c θ̇` (eqs. 3.19, 3.20).
    Spring {
        /// Stiffness `k`, N·m/rad.
        stiffness: f64,
        /// Damping `c`, N·m·s/rad.
        damping: f64,
        /// Rest angle `θ₀`, rad.
        rest: f64,
    },
    /// Servo tracking gait channel `channel` with limited torque and speed.
    Servo {
        /// Gait channel index.
        channel: usize,
        /// The servo.
        servo: Servo,
    },
}

impl Joint {
    /// Whether the joint angle is a generalised coordinate (not prescribed).
    pub fn is_free(&self) -> bool {
        matches!(self, Joint::Spring { .. } | Joint::Servo { .. })
    }
    /// Gait channel that drives the joint, if any.
    pub fn channel(&self) -> Option<usize> {
        match self {
            Joint::Prescribed { channel } | Joint::Servo { channel, .. } => Some(*channel),
            _ => None,
        }
    }
}

/// One rigid body in its own frame: origin at its joint (the head: at its mass centre), `x`
/// axis pointing forward, towards the head.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Name, for output columns.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Yaw inertia about the mass centre, kg·m².
    pub inertia: f64,
    /// Parent body index (bodies are ordered parents first); ignored for the head.
    pub parent: usize,
    /// Joint position in the parent frame, m.
    pub joint_in_parent: V2,
    /// Mass centre in the body frame, m.
    pub cm: V2,
    /// Distal end in the body frame (drawing, tip metrics), m.
    pub tip: V2,
    /// Joint to the parent.
    pub joint: Joint,
    /// Fluid loads on the body.
    pub fluid: BodyFluid,
}

/// Whether the head moves or is held by the thrust rig (Fig. 3.6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseMode {
    /// Free swimming: the head pose is a coordinate.
    Floating,
    /// Head clamped at the origin, heading +x; the rig's reaction force is reported.
    Clamped,
}

/// A planar multibody model with its environment.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Bodies, head first, parents before children.
    pub bodies: Vec<Body>,
    /// Floating or clamped head.
    pub base: BaseMode,
    /// Uniform water current (fluid velocity in the world frame), m/s.
    pub current: V2,
    /// External force on the head's mass centre in the world frame (tests, tow), N.
    pub head_force: V2,
    /// Constant external point loads (static load tests, e.g. a weight on the fin).
    pub point_loads: Vec<PointLoad>,
    /// Points of bodies held on a path that moves with the head (the end of a spine driven by
    /// a mechanism on the head, chapter 5).
    pub tethers: Vec<Tether>,
    /// Trailing edges that shed lateral momentum into the wake (Lighthill's reactive term).
    pub trailing_edges: Vec<TrailingEdge>,
    /// Fins whose fluid loads come from the unsteady vortex model ([`VortexFin`]).
    pub vortex_fins: Vec<VortexFin>,
}

/// The trailing edge of a slender body chain, where the fluid's lateral momentum leaves the
/// body for the wake. Strip added mass alone (each strip's `−d/dt(m w n)`) averages to zero
/// over a periodic stroke; Lighthill's large-amplitude elongated-body theory adds at the edge
/// the force `−m (½ w² τ − u w n)`, with `m` the added mass per length there, `τ` the unit
/// tangent pointing aft, `n` the normal, and `u = V·τ`, `w = V·n` the edge's velocity through
/// the water. Its mean is the classical `½ m (⟨ḣ²⟩ − U²⟨h′²⟩)` thrust.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrailingEdge {
    /// Body whose distal end is the edge (its `−x` axis points aft).
    pub body: usize,
    /// The edge's point in the body frame, m.
    pub point: V2,
    /// Added mass per unit length at the edge (`C π ρ s²/4` for span `s`), kg/m.
    pub added_mass_per_length: f64,
}

/// A pin that ties a point of a body to a target moving in the head frame: the force on the
/// body at the point has its reaction on the head at the target, so momentum is conserved. The
/// target's head-frame coordinates, their rates and accelerations come from two gait channels
/// (`angle` = coordinate, m). How the pin is held is [`Hold`]: exactly (a constraint) or by a
/// stiff spring (a penalty).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tether {
    /// Body holding the point.
    pub body: usize,
    /// The point in the body frame, m.
    pub point: V2,
    /// Gait channels giving the target's x and y in the head frame.
    pub channels: [usize; 2],
    /// How the pin is held.
    pub hold: Hold,
}

/// How a [`Tether`] holds its point on the target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hold {
    /// A stiff spring and damper: the force `−k d − c ḋ` for the offset `d = p − target`. The
    /// stiffness enters the implicit solver's matrix, so `k` may be large, but the pin's own
    /// fast mode limits the step.
    Penalty {
        /// Stiffness, N/m.
        stiffness: f64,
        /// Damping, N·s/m.
        damping: f64,
    },
    /// The constraint `d = 0`, or `d = −c λ` for a compliance `c`, held by a Lagrange
    /// multiplier λ (the pin's force) at the acceleration level, `d̈ + 2ω ḋ + ω² d = −ω² c λ`
    /// (Baumgarte stabilisation, critically damped at `stabilization` rad/s, so the drift of
    /// the integrated state decays instead of growing; the compliance as constraint-force
    /// mixing, so at rest the pin gives `1/c` N/m like a spring). The multiplier enters the
    /// stage solve of the implicit methods, so no fast mode remains: a compliant pin behaves
    /// as a stiff spring quasi-statically without the spring's own vibration.
    Constraint {
        /// Rate ω of the drift stabilisation, rad/s.
        stabilization: f64,
        /// Compliance `c` of the pin, m/N (0: rigid).
        compliance: f64,
    },
}

impl Hold {
    /// The penalty's stiffness and damping, `None` for a constraint.
    pub fn penalty(&self) -> Option<(f64, f64)> {
        match *self {
            Hold::Penalty { stiffness, damping } => Some((stiffness, damping)),
            Hold::Constraint { .. } => None,
        }
    }
}

/// A constant external force applied at a point of a body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLoad {
    /// Body index.
    pub body: usize,
    /// Point of application in the body frame, m.
    pub point: V2,
    /// Force in the world frame, N.
    pub force: V2,
}

/// Errors from building the dynamics of a model.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// Model has no bodies or the first body is not the base.
    #[error("the first body must be the head with a Base joint")]
    NoBase,
    /// A body's parent does not come before it.
    #[error("body {body} ('{name}') has parent {parent}, which does not come before it")]
    BadParent {
        /// Body index.
        body: usize,
        /// Body name.
        name: String,
        /// Parent index.
        parent: usize,
    },
    /// A second Base joint.
    #[error("body {0} has a Base joint; only the head may")]
    ExtraBase(usize),
    /// A non-positive or non-finite mass or inertia.
    #[error("body '{name}': {field} must be positive and finite, got {value}")]
    BadInertia {
        /// Body name.
        name: String,
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
    },
    /// A tether on a body that does not exist.
    #[error("a tether holds body {body}, which the model does not have")]
    BadTether {
        /// Body index.
        body: usize,
    },
    /// A vortex fin that is not a chain of existing bodies or whose panels do not add up.
    #[error("vortex fin {fin}: {reason}")]
    BadVortexFin {
        /// Index of the fin.
        fin: usize,
        /// What is wrong.
        reason: String,
    },
    /// A trailing edge on a body that does not exist.
    #[error("a trailing edge is on body {body}, which the model does not have")]
    BadTrailingEdge {
        /// Body index.
        body: usize,
    },
    /// Gait has fewer channels than the model uses.
    #[error("the model drives gait channel {channel} but the gait has {available} channels")]
    MissingChannel {
        /// Channel.
        channel: usize,
        /// Channels available.
        available: usize,
    },
}

/// A generalised coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coord {
    /// Head x.
    X,
    /// Head y.
    Y,
    /// Head yaw ψ₀ (rotation about the head's mass centre).
    Yaw,
    /// Angle of the joint of this body.
    Joint(usize),
}

/// A commanded joint motion: angle, rate, acceleration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointCommand {
    /// Angle, rad.
    pub angle: f64,
    /// Rate, rad/s.
    pub rate: f64,
    /// Acceleration, rad/s².
    pub accel: f64,
}

/// Kinematic state of one body (world frame).
#[derive(Clone, Copy, Debug, Default)]
pub struct BodyState {
    /// Absolute angle ψ, rad.
    pub angle: f64,
    /// cos ψ.
    pub c: f64,
    /// sin ψ.
    pub s: f64,
    /// Angular velocity, rad/s.
    pub omega: f64,
    /// Angular acceleration (bias or full), rad/s².
    pub alpha: f64,
    /// Joint origin.
    pub p: V2,
    /// Joint origin velocity.
    pub pd: V2,
    /// Joint origin acceleration (bias or full).
    pub pdd: V2,
    /// Mass centre.
    pub r: V2,
    /// Mass centre velocity.
    pub rd: V2,
    /// Mass centre acceleration (bias or full).
    pub rdd: V2,
    /// Joint angle relative to the parent, rad.
    pub theta: f64,
    /// Joint rate, rad/s.
    pub theta_d: f64,
}

/// Per-body loads and inertia, scratch of the assembly.
#[derive(Clone, Copy, Debug, Default)]
struct BodyLoad {
    /// Translational inertia (rigid + added) in world axes.
    mt: S2,
    /// Yaw inertia (rigid + added).
    iz: f64,
    /// Fluid and external force, world.
    f_ext: V2,
    /// Fluid moment (Munk), N·m.
    tau_ext: f64,
    /// Damping tensor −∂F/∂v (drag and gyroscopic added-mass terms), world.
    dt: S2,
    /// Gyroscopic coupling `w = (a_y − a_x) R [u_y, u_x]`: ∂F/∂ω = w, ∂τ/∂v = −wᵀ.
    gyro: V2,
}

/// Composite sums over a subtree (see [`Dynamics::assemble_mass`]).
#[derive(Clone, Copy, Debug, Default)]
struct Composite {
    a: S2,
    b: V2,
    q: S2,
    qr: V2,
    rqr: f64,
    iz: f64,
    f: V2,
    m: f64,
}

/// Subtree sums behind the Coriolis damping besides the mass composite's `Σ T`, `Σ Q`, `Σ Q r`:
/// `Σ T ẑ×ṙ`, `Σ Q ṙ`, `Σ rᵀ Q ṙ` over the bodies of a subtree (`T` the translational mass
/// tensor, `Q` its turn by 90°, `r` relative to the head).
#[derive(Clone, Copy, Debug, Default)]
struct CoriolisSums {
    av: V2,
    qv: V2,
    rqv: f64,
}

/// The dynamics of a [`Model`], built once and evaluated many times without allocation.
#[derive(Clone, Debug)]
pub struct Dynamics {
    model: Model,
    coords: Vec<Coord>,
    /// Coordinate of each body's joint, if free.
    body_coord: Vec<Option<usize>>,
    /// For each pair of rotational coordinates (c1, c2): c1's body is an ancestor of (or is) c2's.
    nested: Vec<bool>,
    /// Body of each coordinate (head for X/Y/Yaw).
    coord_body: Vec<usize>,
    /// Bodies' kinematic state.
    pub(crate) state: Vec<BodyState>,
    loads: Vec<BodyLoad>,
    comp: Vec<Composite>,
    /// Subtree sums of the Coriolis damping (see [`Dynamics::add_coriolis`]), and per
    /// coordinate its terms `α, β, γ, δ`.
    coriolis: Vec<CoriolisSums>,
    col_cor: Vec<[f64; 8]>,
    /// Whether the damping matrix carries the Coriolis derivative (see
    /// [`Dynamics::set_coriolis_damping`]).
    coriolis_damping: bool,
    /// Mass matrix (row-major nd×nd).
    pub(crate) mass: Vec<f64>,
    /// Generalised force vector.
    pub(crate) force: Vec<f64>,
    /// The articulated-body factor of `M` (O(bodies) solves of `M x = y`).
    tree: articulated::Articulated,
    /// Generalised drag-damping matrix scratch.
    damping: Vec<f64>,
    /// LU factor of the implicit stage matrix and its pivots.
    wfactor: Vec<f64>,
    wpiv: Vec<usize>,
    col_l: Vec<V2>,
    col_h: Vec<f64>,
    col_p: Vec<V2>,
    /// Joint torques per body (torque the joint applies to the child), N·m.
    pub(crate) joint_torque: Vec<f64>,
    /// Reaction force of the clamp on the head (world), N.
    pub(crate) clamp_force: V2,
    /// Diagonal spring stiffness and damping of each coordinate (for the implicit solve).
    pub(crate) k_diag: Vec<f64>,
    pub(crate) c_diag: Vec<f64>,
    /// Head-yaw column of the stiffness (implicit solve only).
    pub(crate) k_yaw: Vec<f64>,
    /// Dense stiffness and damping of the tethers, `k Jᵀ J` and `c Jᵀ J` (implicit solve).
    pub(crate) k_tether: Vec<f64>,
    c_tether: Vec<f64>,
    /// Per tether: the coordinates whose motion moves the point relative to the target.
    tether_path: Vec<Vec<usize>>,
    tether_j: Vec<V2>,
    /// Time derivative of `tether_j`'s columns, `d/dt ∂(p − target)/∂q`.
    tether_jd: Vec<V2>,
    /// Force of each tether on its body at the last assembly, world frame, N.
    tether_force: Vec<V2>,
    /// Whether any tether is a penalty spring (its `k JᵀJ`, `c JᵀJ` enter the stage matrix).
    penalized: bool,
    /// Rows of the tethers held exactly.
    con: constraint::Constraints,
    /// Run-time state of the vortex fins.
    vortex: Vec<vortex::VortexState>,
}

impl Dynamics {
    /// Build the dynamics of a model.
    pub fn new(model: Model) -> Result<Self, ModelError> {
        let nb = model.bodies.len();
        if nb == 0 || model.bodies[0].joint != Joint::Base {
            return Err(ModelError::NoBase);
        }
        for (i, b) in model.bodies.iter().enumerate() {
            if i > 0 {
                if b.parent >= i {
                    return Err(ModelError::BadParent {
                        body: i,
                        name: b.name.clone(),
                        parent: b.parent,
                    });
                }
                if b.joint == Joint::Base {
                    return Err(ModelError::ExtraBase(i));
                }
            }
            for (field, value) in [("mass", b.mass), ("inertia", b.inertia)] {
                if !(value > 0.0 && value.is_finite()) {
                    return Err(ModelError::BadInertia {
                        name: b.name.clone(),
                        field,
                        value,
                    });
                }
            }
        }
        let mut coords = Vec::new();
        let mut coord_body = Vec::new();
        if model.base == BaseMode::Floating {
            coords.extend([Coord::X, Coord::Y, Coord::Yaw]);
            coord_body.extend([0, 0, 0]);
        }
        let mut body_coord = vec![None; nb];
        for (i, b) in model.bodies.iter().enumerate().skip(1) {
            if b.joint.is_free() {
                body_coord[i] = Some(coords.len());
                coords.push(Coord::Joint(i));
                coord_body.push(i);
            }
        }
        let nd = coords.len();
        let is_ancestor = |a: usize, mut b: usize| -> bool {
            loop {
                if a == b {
                    return true;
                }
                if b == 0 {
                    return false;
                }
                b = model.bodies[b].parent;
            }
        };
        let mut nested = vec![false; nd * nd];
        for c1 in 0..nd {
            for c2 in 0..nd {
                nested[c1 * nd + c2] = is_ancestor(coord_body[c1], coord_body[c2]);
            }
        }
        let mut k_diag = vec![0.0; nd];
        let mut c_diag = vec![0.0; nd];
        for (c, &b) in coord_body.iter().enumerate() {
            if let Coord::Joint(_) = coords[c] {
                match &model.bodies[b].joint {
                    Joint::Spring {
                        stiffness, damping, ..
                    } => {
                        k_diag[c] = *stiffness;
                        c_diag[c] = *damping;
                    }
                    Joint::Servo { servo, .. } => {
                        k_diag[c] = servo.kp;
                        c_diag[c] = servo.kd;
                    }
                    _ => {}
                }
            }
        }
        if let Some(te) = model.trailing_edges.iter().find(|e| e.body >= nb) {
            return Err(ModelError::BadTrailingEdge { body: te.body });
        }
        let vortex = vortex::states(&model)?;
        let tethered = model.tethers.iter().any(|t| t.hold.penalty().is_some());
        let holds: Vec<Hold> = model.tethers.iter().map(|t| t.hold).collect();
        let mut tether_path = Vec::new();
        for t in &model.tethers {
            if t.body >= nb {
                return Err(ModelError::BadTether { body: t.body });
            }
            let mut path = Vec::new();
            let mut b = t.body;
            while b != 0 {
                if let Some(c) = body_coord[b] {
                    path.push(c);
                }
                b = model.bodies[b].parent;
            }
            if let Some(c) = coords.iter().position(|c| *c == Coord::Yaw) {
                path.push(c);
            }
            tether_path.push(path);
        }
        let tree = articulated::Articulated::new(
            model.bodies.iter().map(|b| b.parent).collect(),
            body_coord.clone(),
            (model.base == BaseMode::Floating).then_some([0, 1, 2]),
        );
        Ok(Self {
            coords,
            body_coord,
            nested,
            coord_body,
            state: vec![BodyState::default(); nb],
            loads: vec![BodyLoad::default(); nb],
            comp: vec![Composite::default(); nb],
            coriolis: vec![CoriolisSums::default(); nb],
            col_cor: vec![[0.0; 8]; nd],
            coriolis_damping: holds.iter().any(|h| matches!(h, Hold::Constraint { .. })),
            mass: vec![0.0; nd * nd],
            force: vec![0.0; nd],
            tree,
            damping: vec![0.0; nd * nd],
            wfactor: vec![0.0; nd * nd],
            wpiv: vec![0; nd],
            col_l: vec![[0.0; 2]; nd],
            col_h: vec![0.0; nd],
            col_p: vec![[0.0; 2]; nd],
            joint_torque: vec![0.0; nb],
            clamp_force: [0.0; 2],
            k_diag,
            c_diag,
            k_yaw: vec![0.0; nd],
            k_tether: vec![0.0; if model.tethers.is_empty() { 0 } else { nd * nd }],
            c_tether: vec![0.0; if model.tethers.is_empty() { 0 } else { nd * nd }],
            tether_path,
            tether_j: vec![[0.0; 2]; nd],
            tether_jd: vec![[0.0; 2]; nd],
            tether_force: vec![[0.0; 2]; model.tethers.len()],
            penalized: tethered,
            con: constraint::Constraints::new(&holds, nd),
            vortex,
            model,
        })
    }

    /// Force of tether `k` on its body at the last assembly, world frame, N.
    pub fn tether_force(&self, k: usize) -> V2 {
        self.tether_force.get(k).copied().unwrap_or([0.0; 2])
    }

    /// Whether the model has tethers.
    pub fn has_tethers(&self) -> bool {
        !self.model.tethers.is_empty()
    }

    /// Whether any tether is a penalty spring ([`Hold::Penalty`]).
    pub fn has_penalty_tethers(&self) -> bool {
        self.penalized
    }

    /// World position of a tether's point and of its target, and their velocities.
    fn tether_points(&self, t: &Tether, cmd: &[JointCommand]) -> (V2, V2, V2, V2) {
        let st = &self.state[t.body];
        let rp = rot(st.c, st.s, t.point);
        let p = add(st.p, rp);
        let vp = add(st.pd, [-st.omega * rp[1], st.omega * rp[0]]);
        let h = &self.state[0];
        let (cx, cy) = (cmd[t.channels[0]], cmd[t.channels[1]]);
        let rt = rot(h.c, h.s, [cx.angle, cy.angle]);
        let q = add(h.p, rt);
        let vt = add(
            add(h.pd, [-h.omega * rt[1], h.omega * rt[0]]),
            rot(h.c, h.s, [cx.rate, cy.rate]),
        );
        (p, q, vp, vt)
    }

    /// Tether forces into the body loads.
    fn tether_loads(&mut self, cmd: &[JointCommand]) {
        for k in 0..self.model.tethers.len() {
            let t = self.model.tethers[k];
            let Some((stiffness, damping)) = t.hold.penalty() else {
                continue;
            };
            let (p, q, vp, vt) = self.tether_points(&t, cmd);
            let d = sub(p, q);
            let dd = sub(vp, vt);
            let f = [
                -stiffness * d[0] - damping * dd[0],
                -stiffness * d[1] - damping * dd[1],
            ];
            // The spring part: the damper's share is the penalty's own high-frequency noise.
            self.tether_force[k] = [-stiffness * d[0], -stiffness * d[1]];
            self.pin_force(&t, p, q, f);
        }
    }

    /// Force `f` (world) on a tether's body at `p`, its reaction on the head at the target `q`.
    fn pin_force(&mut self, t: &Tether, p: V2, q: V2, f: V2) {
        let rb = self.state[t.body].r;
        let lb = &mut self.loads[t.body];
        lb.f_ext = add(lb.f_ext, f);
        lb.tau_ext += cross(sub(p, rb), f);
        let r0 = self.state[0].r;
        let l0 = &mut self.loads[0];
        l0.f_ext = sub(l0.f_ext, f);
        l0.tau_ext -= cross(sub(q, r0), f);
    }

    /// `k Jᵀ J`, `c Jᵀ J` of the tethers at the current kinematics (`J = ∂(p − target)/∂q`).
    fn tether_matrices(&mut self, cmd: &[JointCommand]) {
        let nd = self.coords.len();
        self.k_tether.iter_mut().for_each(|x| *x = 0.0);
        self.c_tether.iter_mut().for_each(|x| *x = 0.0);
        for k in 0..self.model.tethers.len() {
            let t = self.model.tethers[k];
            let Some((stiffness, damping)) = t.hold.penalty() else {
                continue;
            };
            self.pin_jacobian(k, cmd);
            let (p, q, _, _) = self.tether_points(&t, cmd);
            let d = sub(p, q);
            self.add_pin_geometric(k, p, q, [-stiffness * d[0], -stiffness * d[1]]);
            for i in 0..nd {
                let ji = self.tether_j[i];
                if ji == [0.0; 2] {
                    continue;
                }
                for j in 0..nd {
                    let jj = self.tether_j[j];
                    let g = ji[0] * jj[0] + ji[1] * jj[1];
                    self.k_tether[i * nd + j] += stiffness * g;
                    self.c_tether[i * nd + j] += damping * g;
                }
            }
        }
    }

    /// `tether_j` ← the columns `∂(p − target)/∂q` of tether `k` (zero off its path), and
    /// `tether_jd` ← their time derivatives.
    fn pin_jacobian(&mut self, k: usize, cmd: &[JointCommand]) {
        let t = self.model.tethers[k];
        let (p, q, vp, vt) = self.tether_points(&t, cmd);
        self.tether_j.iter_mut().for_each(|j| *j = [0.0; 2]);
        self.tether_jd.iter_mut().for_each(|j| *j = [0.0; 2]);
        for &c in &self.tether_path[k] {
            // Head x, y move point and target alike; yaw turns both about the head.
            let (about, rate) = match self.coords[c] {
                Coord::Yaw => (sub(p, q), sub(vp, vt)),
                Coord::Joint(b) => (sub(p, self.state[b].p), sub(vp, self.state[b].pd)),
                _ => continue,
            };
            self.tether_j[c] = perp(about);
            self.tether_jd[c] = perp(rate);
        }
    }

    /// Potential energy of the tethers' penalty springs at the current kinematics, J (a
    /// constraint stores none).
    pub fn tether_energy(&self, cmd: &[JointCommand]) -> f64 {
        self.model
            .tethers
            .iter()
            .filter_map(|t| {
                let (k, _) = t.hold.penalty()?;
                let (p, q, _, _) = self.tether_points(t, cmd);
                let d = sub(p, q);
                Some(0.5 * k * (d[0] * d[0] + d[1] * d[1]))
            })
            .sum()
    }

    /// Put the velocity derivative of the Coriolis and centripetal forces into the damping of
    /// the stage matrix (on by default for models with exact tethers). The stage matrix only
    /// approximates the Jacobian, so this changes the steps, not what they converge to:
    /// measured over 20 s, it cuts the bistable fish's steps by 10 % and raises the tadpole's
    /// by 10 % (docs/benchmarks.md).
    pub fn set_coriolis_damping(&mut self, on: bool) {
        self.coriolis_damping = on;
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Mutable access to the environment fields that do not change the structure.
    pub fn set_current(&mut self, current: V2) {
        self.model.current = current;
    }
    /// Set the external force on the head.
    pub fn set_head_force(&mut self, f: V2) {
        self.model.head_force = f;
    }
    /// Generalised coordinates.
    pub fn coords(&self) -> &[Coord] {
        &self.coords
    }
    /// Number of generalised coordinates.
    pub fn ndof(&self) -> usize {
        self.coords.len()
    }
    /// Coordinate index of a body's free joint.
    pub fn body_coord(&self, body: usize) -> Option<usize> {
        self.body_coord[body]
    }
    /// Kinematic state of the bodies after the last evaluation.
    pub fn body_states(&self) -> &[BodyState] {
        &self.state
    }
    /// Torque each joint applied to its child body at the last evaluation, N·m.
    pub fn joint_torques(&self) -> &[f64] {
        &self.joint_torque
    }
    /// The clamp's reaction force on the head at the last evaluation (clamped mode), N.
    pub fn clamp_force(&self) -> V2 {
        self.clamp_force
    }
    /// Highest gait channel used plus one.
    pub fn channels_used(&self) -> usize {
        self.model
            .bodies
            .iter()
            .filter_map(|b| b.joint.channel())
            .chain(self.model.tethers.iter().flat_map(|t| t.channels))
            .map(|c| c + 1)
            .max()
            .unwrap_or(0)
    }

    /// Forward kinematics: positions, velocities and accelerations of every body. With
    /// `qdd = None` the accelerations are the bias part (free coordinates' accelerations zero).
    pub fn kinematics(&mut self, q: &[f64], v: &[f64], qdd: Option<&[f64]>, cmd: &[JointCommand]) {
        let floating = self.model.base == BaseMode::Floating;
        let (x, y, psi, xd, yd, w) = if floating {
            (q[0], q[1], q[2], v[0], v[1], v[2])
        } else {
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        };
        let (xdd, ydd, wd) = match (floating, qdd) {
            (true, Some(a)) => (a[0], a[1], a[2]),
            _ => (0.0, 0.0, 0.0),
        };
        let (s0, c0) = psi.sin_cos();
        self.state[0] = BodyState {
            angle: psi,
            c: c0,
            s: s0,
            omega: w,
            alpha: wd,
            p: [x, y],
            pd: [xd, yd],
            pdd: [xdd, ydd],
            r: [x, y],
            rd: [xd, yd],
            rdd: [xdd, ydd],
            theta: 0.0,
            theta_d: 0.0,
        };
        for i in 1..self.model.bodies.len() {
            let b = &self.model.bodies[i];
            let par = self.state[b.parent];
            let (th, thd, thdd) = match (&b.joint, self.body_coord[i]) {
                (_, Some(c)) => (q[c], v[c], qdd.map_or(0.0, |a| a[c])),
                (Joint::Prescribed { channel }, None) => {
                    let j = cmd[*channel];
                    (j.angle, j.rate, j.accel)
                }
                _ => (0.0, 0.0, 0.0),
            };
            // Joint origin on the parent (eq. 3.2).
            let d = rot(par.c, par.s, b.joint_in_parent);
            let p = add(par.p, d);
            let pd = add(par.pd, perp(d).map(|e| e * par.omega));
            let pdd = [
                par.pdd[0] - par.alpha * d[1] - par.omega * par.omega * d[0],
                par.pdd[1] + par.alpha * d[0] - par.omega * par.omega * d[1],
            ];
            let angle = par.angle + th;
            // Rotate the parent's frame by the joint angle (angle addition).
            let (sj, cj) = crate::linalg::sin_cos(th);
            let (c, s) = (par.c * cj - par.s * sj, par.s * cj + par.c * sj);
            let omega = par.omega + thd;
            let alpha = par.alpha + thdd;
            // Mass centre (eqs. 3.4, 3.5).
            let e = rot(c, s, b.cm);
            let r = add(p, e);
            let rd = add(pd, perp(e).map(|x| x * omega));
            let rdd = [
                pdd[0] - alpha * e[1] - omega * omega * e[0],
                pdd[1] + alpha * e[0] - omega * omega * e[1],
            ];
            self.state[i] = BodyState {
                angle,
                c,
                s,
                omega,
                alpha,
                p,
                pd,
                pdd,
                r,
                rd,
                rdd,
                theta: th,
                theta_d: thd,
            };
        }
    }

    /// Fluid and external loads and inertia tensors of every body at the current kinematics.
    fn body_loads(&mut self) {
        let current = self.model.current;
        for (i, b) in self.model.bodies.iter().enumerate() {
            let st = &self.state[i];
            let fl = &b.fluid;
            let u = rot_t(st.c, st.s, sub(st.rd, current));
            let (fb, tau, damp) = fl.loads(u, st.omega);
            let gw = fl.added_y - fl.added_x;
            let gyro = rot(st.c, st.s, [gw * u[1], gw * u[0]]);
            let mut f = rot(st.c, st.s, fb);
            if i == 0 {
                f = add(f, self.model.head_force);
            }
            self.loads[i] = BodyLoad {
                mt: {
                    let a = rotate_diag(st.c, st.s, fl.added_x, fl.added_y);
                    [a[0] + b.mass, a[1], a[2] + b.mass]
                },
                iz: b.inertia + fl.added_yaw,
                f_ext: f,
                tau_ext: tau,
                dt: rotate_sym(st.c, st.s, damp),
                gyro,
            };
        }
        for pl in &self.model.point_loads {
            let st = &self.state[pl.body];
            let at = add(st.p, rot(st.c, st.s, pl.point));
            let l = &mut self.loads[pl.body];
            l.f_ext = add(l.f_ext, pl.force);
            l.tau_ext += cross(sub(at, st.r), pl.force);
        }
        for te in &self.model.trailing_edges {
            let st = &self.state[te.body];
            let arm = rot(st.c, st.s, te.point);
            let at = add(st.p, arm);
            let v = sub(add(st.pd, perp(arm).map(|x| x * st.omega)), current);
            // Body axes: τ = −x, n = y, so −m(½w²τ − u w n) = m(½ w², −v_x w).
            let vb = rot_t(st.c, st.s, v);
            let m = te.added_mass_per_length;
            let f = rot(st.c, st.s, [0.5 * m * vb[1] * vb[1], -m * vb[0] * vb[1]]);
            let l = &mut self.loads[te.body];
            l.f_ext = add(l.f_ext, f);
            l.tau_ext += cross(sub(at, st.r), f);
        }
        if !self.vortex.is_empty() {
            self.add_vortex_loads();
        }
    }

    /// Composite sums of a per-body tensor over each subtree, accumulated leaf to root.
    /// `tensor` gives each body's translational tensor, yaw term and gyroscopic vector; the
    /// gyroscopic sums go to the `f` (Σ w) and `m` (Σ w·perp(r)) slots.
    fn composite(&mut self, tensor: impl Fn(&BodyLoad) -> (S2, f64, V2)) {
        for i in 0..self.model.bodies.len() {
            let (t, iz, w) = tensor(&self.loads[i]);
            // Positions relative to the head keep the composite sums free of cancellation
            // however far the robot swims.
            let r = sub(self.state[i].r, self.state[0].r);
            // Q = Jᵀ T J for J = ẑ×: cross(w, T (ẑ×w)) = wᵀ Q w.
            let q = [t[2], -t[1], t[0]];
            let qr = smul(q, r);
            self.comp[i] = Composite {
                a: t,
                b: smul(t, perp(r)),
                q,
                qr,
                rqr: r[0] * qr[0] + r[1] * qr[1],
                iz,
                f: w,
                m: w[0] * -r[1] + w[1] * r[0],
            };
        }
        for i in (1..self.model.bodies.len()).rev() {
            let p = self.model.bodies[i].parent;
            let c = self.comp[i];
            let pc = &mut self.comp[p];
            pc.f = add(pc.f, c.f);
            pc.m += c.m;
            for k in 0..3 {
                pc.a[k] += c.a[k];
                pc.q[k] += c.q[k];
            }
            for k in 0..2 {
                pc.b[k] += c.b[k];
                pc.qr[k] += c.qr[k];
            }
            pc.rqr += c.rqr;
            pc.iz += c.iz;
        }
    }

    /// Fill `out` (nd×nd) with `Σ J_bᵀ T_b J_b` from the composite sums.
    fn fill_from_composite(&mut self, out: &mut [f64]) {
        let nd = self.coords.len();
        // Per column: pivot, L = Σ T perp(r − P) = B − A perp(P), H = Σ (r−P)ᵀQ(r−P) + Iz.
        for c in 0..nd {
            let cp = &self.comp[self.coord_body[c]];
            let p = sub(self.state[self.coord_body[c]].p, self.state[0].r);
            let l = sub(cp.b, smul(cp.a, perp(p)));
            let qp = smul(cp.q, p);
            let h = cp.rqr - 2.0 * (p[0] * cp.qr[0] + p[1] * cp.qr[1])
                + p[0] * qp[0]
                + p[1] * qp[1]
                + cp.iz;
            self.col_l[c] = l;
            self.col_h[c] = h;
            self.col_p[c] = p;
        }
        let t = self.comp[0].a;
        let start = if self.model.base == BaseMode::Floating {
            out[0] = t[0];
            out[1] = t[1];
            out[nd] = t[1];
            out[nd + 1] = t[2];
            for c in 2..nd {
                let l = self.col_l[c];
                out[c] = l[0];
                out[c * nd] = l[0];
                out[nd + c] = l[1];
                out[c * nd + 1] = l[1];
            }
            2
        } else {
            0
        };
        for c2 in start..nd {
            let (l, h, p2) = (self.col_l[c2], self.col_h[c2], self.col_p[c2]);
            for c1 in start..=c2 {
                let v = if self.nested[c1 * nd + c2] {
                    h + cross(sub(p2, self.col_p[c1]), l)
                } else {
                    0.0
                };
                out[c1 * nd + c2] = v;
                out[c2 * nd + c1] = v;
            }
        }
    }

    /// Add the antisymmetric gyroscopic part `B − Bᵀ` of the damping, where
    /// `B_ij = Σ_b J_r,b,i (w_b · J_t,b,j)` (Munk moment and added-mass force derivatives).
    fn add_gyroscopic(&self, out: &mut [f64]) {
        let nd = self.coords.len();
        for i in 0..nd {
            for j in 0..i {
                let v = self.gyro_entry(i, j, nd) - self.gyro_entry(j, i, nd);
                out[i * nd + j] += v;
                out[j * nd + i] -= v;
            }
        }
    }

    /// `B_ij` of [`Dynamics::add_gyroscopic`].
    #[inline(always)]
    fn gyro_entry(&self, i: usize, j: usize, nd: usize) -> f64 {
        // Only rotational rows see the Munk moment.
        if matches!(self.coords[i], Coord::X | Coord::Y) {
            return 0.0;
        }
        match self.coords[j] {
            Coord::X => self.comp[self.coord_body[i]].f[0],
            Coord::Y => self.comp[self.coord_body[i]].f[1],
            _ => {
                let deeper = if self.nested[i * nd + j] {
                    self.coord_body[j]
                } else if self.nested[j * nd + i] {
                    self.coord_body[i]
                } else {
                    return 0.0;
                };
                let c = &self.comp[deeper];
                let pj = self.col_p[j];
                c.m - (c.f[0] * -pj[1] + c.f[1] * pj[0])
            }
        }
    }

    /// The per-coordinate terms of the Coriolis damping (see [`Dynamics::add_coriolis`]), with
    /// `self.comp` holding the mass composite (`Σ T`, `Σ Q`, `Σ Q r`) and `col_p` its pivots.
    fn coriolis_terms(&mut self) {
        let nd = self.coords.len();
        let r0 = self.state[0].r;
        for i in 0..self.model.bodies.len() {
            let t = self.loads[i].mt;
            let q = [t[2], -t[1], t[0]];
            let r = sub(self.state[i].r, r0);
            let rd = self.state[i].rd;
            let qv = smul(q, rd);
            self.coriolis[i] = CoriolisSums {
                av: smul(t, perp(rd)),
                qv,
                rqv: r[0] * qv[0] + r[1] * qv[1],
            };
        }
        for i in (1..self.model.bodies.len()).rev() {
            let p = self.model.bodies[i].parent;
            let c = self.coriolis[i];
            let pc = &mut self.coriolis[p];
            for k in 0..2 {
                pc.av[k] += c.av[k];
                pc.qv[k] += c.qv[k];
            }
            pc.rqv += c.rqv;
        }
        // Per coordinate c (subtree sums S of its body, pivot P, pivot velocity Ṗ): the pair
        // (i, j) with j's body the deeper gives α_j − P_i·β_j, with i's the deeper γ_i − Ṗ_j·δ_i;
        // the head's translation rows Σ T ẑ×(ṙ − Ṗ).
        for c in self.rotation_start()..nd {
            let (m, s) = (
                &self.comp[self.coord_body[c]],
                &self.coriolis[self.coord_body[c]],
            );
            let (p, pd) = (self.col_p[c], self.state[self.coord_body[c]].pd);
            let (qpd, qp) = (smul(m.q, pd), smul(m.q, p));
            let v = sub(s.av, smul(m.a, perp(pd)));
            self.col_cor[c] = [
                s.rqv - (m.qr[0] * pd[0] + m.qr[1] * pd[1]),
                s.qv[0] - qpd[0],
                s.qv[1] - qpd[1],
                s.rqv - (p[0] * s.qv[0] + p[1] * s.qv[1]),
                m.qr[0] - qp[0],
                m.qr[1] - qp[1],
                v[0],
                v[1],
            ];
        }
    }

    /// Add the velocity derivative of the bias (Coriolis and centripetal) forces to the
    /// damping: `g ∋ −Σ_b J_bᵀ T_b J̇_b q̇`, quadratic in `q̇`, so `−∂g/∂q̇ = 2 Σ_b J_bᵀ T_b J̇_b`
    /// with `J_b,j = ẑ × (r_b − P_j)` and `J̇_b,j = ẑ × (ṙ_b − Ṗ_j)` (`P_j` coordinate `j`'s
    /// pivot). Only the stage matrix uses it; the terms come from [`Dynamics::coriolis_terms`].
    fn add_coriolis(&self, out: &mut [f64]) {
        let nd = self.coords.len();
        let start = self.rotation_start();
        if start == 2 {
            for c in start..nd {
                out[c] += 2.0 * self.col_cor[c][6];
                out[nd + c] += 2.0 * self.col_cor[c][7];
            }
        }
        for i in start..nd {
            let pi = self.col_p[i];
            let ci = self.col_cor[i];
            for j in start..nd {
                let v = if self.nested[i * nd + j] {
                    let cj = &self.col_cor[j];
                    cj[0] - (pi[0] * cj[1] + pi[1] * cj[2])
                } else if self.nested[j * nd + i] {
                    let pdj = self.state[self.coord_body[j]].pd;
                    ci[3] - (pdj[0] * ci[4] + pdj[1] * ci[5])
                } else {
                    continue;
                };
                out[i * nd + j] += 2.0 * v;
            }
        }
    }

    /// The first rotational coordinate (after the head's x, y when it floats).
    fn rotation_start(&self) -> usize {
        if self.model.base == BaseMode::Floating {
            2
        } else {
            0
        }
    }

    /// Loads on each subtree (force and moment about the origin), leaf to root.
    fn accumulate_loads(&mut self, eff: impl Fn(&BodyLoad, &BodyState) -> (V2, f64)) {
        for i in 0..self.model.bodies.len() {
            let (f, tau) = eff(&self.loads[i], &self.state[i]);
            let c = &mut self.comp[i];
            c.f = f;
            c.m = cross(sub(self.state[i].r, self.state[0].r), f) + tau;
        }
        for i in (1..self.model.bodies.len()).rev() {
            let p = self.model.bodies[i].parent;
            let (f, m) = (self.comp[i].f, self.comp[i].m);
            self.comp[p].f = add(self.comp[p].f, f);
            self.comp[p].m += m;
        }
    }

    /// Moment of subtree loads about body `b`'s pivot.
    fn subtree_moment(&self, b: usize) -> f64 {
        let c = &self.comp[b];
        c.m - cross(sub(self.state[b].p, self.state[0].r), c.f)
    }

    /// Assemble `M(q)` and `g(q, q̇, t)` at a state; leaves body loads for later passes.
    /// With `damping = true` also assembles the generalised drag-damping matrix.
    pub fn assemble(&mut self, q: &[f64], v: &[f64], cmd: &[JointCommand], damping: bool) {
        self.assemble_with(q, v, cmd, damping, true);
    }

    /// As [`Dynamics::assemble`], but the dense `M` only with `damping` (the stage matrix
    /// needs it); [`Dynamics::accelerations`] does not.
    pub(crate) fn assemble_lean(
        &mut self,
        q: &[f64],
        v: &[f64],
        cmd: &[JointCommand],
        damping: bool,
    ) {
        self.assemble_with(q, v, cmd, damping, damping);
    }

    fn assemble_with(
        &mut self,
        q: &[f64],
        v: &[f64],
        cmd: &[JointCommand],
        damping: bool,
        fill_mass: bool,
    ) {
        self.kinematics(q, v, None, cmd);
        self.body_loads();
        if self.penalized {
            self.tether_loads(cmd);
        }
        if damping && self.has_tethers() {
            self.tether_matrices(cmd);
        }
        if self.has_constraints() {
            self.constraint_rows(cmd);
        }
        let nd = self.coords.len();
        if fill_mass {
            let mut mass = std::mem::take(&mut self.mass);
            self.composite(|l| (l.mt, l.iz, [0.0; 2]));
            self.fill_from_composite(&mut mass);
            self.mass = mass;
        }
        let coriolis = damping && self.coriolis_damping;
        if coriolis {
            self.coriolis_terms();
        }
        if damping {
            let mut d = std::mem::take(&mut self.damping);
            self.composite(|l| (l.dt, 0.0, l.gyro));
            self.fill_from_composite(&mut d);
            self.add_gyroscopic(&mut d);
            if coriolis {
                self.add_coriolis(&mut d);
            }
            self.damping = d;
        }
        // g = Σ Jᵀ (F_ext − M_b a_bias) + joint torques.
        self.accumulate_loads(|l, s| {
            let ma = smul(l.mt, s.rdd);
            (sub(l.f_ext, ma), l.tau_ext - l.iz * s.alpha)
        });
        for c in 0..nd {
            let b = self.coord_body[c];
            self.force[c] = match self.coords[c] {
                Coord::X => self.comp[0].f[0],
                Coord::Y => self.comp[0].f[1],
                Coord::Yaw | Coord::Joint(_) => self.subtree_moment(b),
            };
            if let Coord::Joint(_) = self.coords[c] {
                self.force[c] += self.free_joint_torque(b, q[c], v[c], cmd);
            }
        }
    }

    /// Torque a free joint applies to its child.
    fn free_joint_torque(&self, b: usize, th: f64, thd: f64, cmd: &[JointCommand]) -> f64 {
        match &self.model.bodies[b].joint {
            Joint::Spring {
                stiffness,
                damping,
                rest,
            } => -stiffness * (th - rest) - damping * thd,
            Joint::Servo { channel, servo } => {
                let c = cmd[*channel];
                servo.torque(c.angle, c.rate, th, thd)
            }
            _ => 0.0,
        }
    }

    /// Solve `M q̈ = g` after [`Dynamics::assemble`] (with the multipliers of the exact tethers,
    /// whose forces then join the body loads). Returns `false` if `M` is singular.
    pub fn accelerations(&mut self, qdd: &mut [f64]) -> bool {
        if !self.factor_mass() {
            return false;
        }
        if !self.has_constraints() {
            qdd.copy_from_slice(&self.force);
            self.solve_mass(qdd);
            return true;
        }
        self.solve_constrained(qdd)
    }

    /// Factor `M` of the last assembly by the articulated-body recursion (needs the body
    /// loads' inertias and the kinematics only, not the dense `M`). `false` when singular.
    fn factor_mass(&mut self) -> bool {
        let (loads, state) = (&self.loads, &self.state);
        let o = state[0].r;
        self.tree.factor(|i| articulated::BodyInertia {
            mt: loads[i].mt,
            iz: loads[i].iz,
            c: sub(state[i].r, o),
            pivot: sub(state[i].p, o),
        })
    }

    /// `x ← M⁻¹ x` with the factor of [`Dynamics::factor_mass`].
    fn solve_mass(&mut self, x: &mut [f64]) {
        self.tree.solve(x);
    }

    /// Full accelerations of every body for known `q̈`, reusing the positions, angles and
    /// velocities of the last [`Dynamics::kinematics`] call.
    fn full_accelerations(&mut self, qdd: &[f64], cmd: &[JointCommand]) {
        let floating = self.model.base == BaseMode::Floating;
        if floating {
            let h = &mut self.state[0];
            h.pdd = [qdd[0], qdd[1]];
            h.rdd = h.pdd;
            h.alpha = qdd[2];
        }
        for i in 1..self.model.bodies.len() {
            let b = &self.model.bodies[i];
            let par = self.state[b.parent];
            let thdd = match (&b.joint, self.body_coord[i]) {
                (_, Some(c)) => qdd[c],
                (Joint::Prescribed { channel }, None) => cmd[*channel].accel,
                _ => 0.0,
            };
            let st = &mut self.state[i];
            let d = sub(st.p, par.p);
            st.pdd = [
                par.pdd[0] - par.alpha * d[1] - par.omega * par.omega * d[0],
                par.pdd[1] + par.alpha * d[0] - par.omega * par.omega * d[1],
            ];
            st.alpha = par.alpha + thdd;
            let e = sub(st.r, st.p);
            let w2 = st.omega * st.omega;
            st.rdd = [
                st.pdd[0] - st.alpha * e[1] - w2 * e[0],
                st.pdd[1] + st.alpha * e[0] - w2 * e[1],
            ];
        }
    }

    /// With the accelerations known, compute the torque at every joint (the actuator torque of
    /// prescribed joints, Newton–Euler eq. 3.13 from tip to root) and the clamp reaction.
    /// Must follow [`Dynamics::assemble`] at the same state.
    pub fn joint_loads(&mut self, q: &[f64], v: &[f64], qdd: &[f64], cmd: &[JointCommand]) {
        self.full_accelerations(qdd, cmd);
        self.accumulate_loads(|l, s| {
            let ma = smul(l.mt, s.rdd);
            (sub(ma, l.f_ext), l.iz * s.alpha - l.tau_ext)
        });
        for b in 1..self.model.bodies.len() {
            self.joint_torque[b] = match self.body_coord[b] {
                Some(c) => self.free_joint_torque(b, q[c], v[c], cmd),
                None => self.subtree_moment(b),
            };
        }
        self.clamp_force = self.comp[0].f;
    }

    /// Assemble the matrix `M + a C + b K` of the implicit stage solve and factorise it (LU:
    /// the gyroscopic part of `C` is antisymmetric); `C` is spring/servo damping plus fluid
    /// damping, `K` the stiffness.
    pub(crate) fn factor_implicit(&mut self, a: f64, b: f64, v: &[f64], qdd: &[f64]) -> bool {
        let nd = self.coords.len();
        self.yaw_stiffness(v, qdd);
        for i in 0..nd * nd {
            self.wfactor[i] = self.mass[i] + a * self.damping[i];
        }
        for i in 0..nd {
            self.wfactor[i * nd + i] += a * self.c_diag[i] + b * self.k_diag[i];
        }
        if self.model.base == BaseMode::Floating {
            for i in 0..nd {
                self.wfactor[i * nd + 2] += b * self.k_yaw[i];
            }
        }
        if self.has_constraints() {
            self.add_geometric_stiffness();
        }
        if self.has_tethers() {
            for i in 0..nd * nd {
                self.wfactor[i] += a * self.c_tether[i] + b * self.k_tether[i];
            }
        }
        lu_factor(&mut self.wfactor, &mut self.wpiv, nd)
            && (!self.has_constraints() || self.factor_stage_constraints(a))
    }

    /// The head-yaw column of the stiffness `K = −M ∂q̈/∂q`: turning the whole robot at fixed
    /// velocities turns the water's velocity relative to it (the drag "weathervane" term) and
    /// turns the translational accelerations with it.
    fn yaw_stiffness(&mut self, v: &[f64], qdd: &[f64]) {
        let nd = self.coords.len();
        if self.model.base != BaseMode::Floating {
            return;
        }
        let rel = sub([v[0], v[1]], self.model.current);
        for i in 0..nd {
            self.k_yaw[i] = self.damping[i * nd] * rel[1] - self.damping[i * nd + 1] * rel[0]
                + qdd[1] * self.mass[i * nd]
                - qdd[0] * self.mass[i * nd + 1];
        }
    }

    /// Solve with the factor from [`Dynamics::factor_implicit`].
    pub(crate) fn solve_factored(&self, x: &mut [f64]) {
        lu_solve(&self.wfactor, &self.wpiv, self.coords.len(), x);
    }

    /// Generalised drag-damping matrix of the last assembly with damping (row-major).
    pub fn damping_matrix(&self) -> &[f64] {
        &self.damping
    }

    /// Mass matrix of the last assembly (row-major).
    pub fn mass_matrix(&self) -> &[f64] {
        &self.mass
    }

    /// Generalised load vector `g(q, q̇, t)` of the last assembly (`M q̈ = g`): projected fluid,
    /// external, tether and joint loads minus the bias inertia.
    pub fn generalized_force(&self) -> &[f64] {
        &self.force
    }

    /// Diagonal stiffness of each coordinate in the stage matrix: a spring's `k`, a servo's
    /// `kp`, zero for the head pose (per coordinate, in [`Dynamics::coords`] order).
    pub fn joint_stiffness(&self) -> &[f64] {
        &self.k_diag
    }

    /// Diagonal damping of each coordinate in the stage matrix: a spring's `c`, a servo's
    /// `kd`, zero for the head pose.
    pub fn joint_damping(&self) -> &[f64] {
        &self.c_diag
    }

    /// Tethers' stiffness of the last assembly with damping: `k Jᵀ J` of the penalty pins, and
    /// once the stage matrix is factored the geometric stiffness of the exact pins' forces
    /// (row-major nd×nd; empty without tethers).
    pub fn tether_stiffness(&self) -> &[f64] {
        &self.k_tether
    }

    /// Tethers' damping `c Jᵀ J` of the last assembly with damping (row-major nd×nd; empty
    /// without tethers).
    pub fn tether_damping(&self) -> &[f64] {
        &self.c_tether
    }

    /// The head-yaw column of the stiffness that the stage matrix uses, computed as the
    /// integrator does from the last assembly with damping and the accelerations `qdd` solved
    /// there (all zeros for a clamped head).
    pub fn yaw_stiffness_column(&mut self, v: &[f64], qdd: &[f64]) -> &[f64] {
        self.yaw_stiffness(v, qdd);
        &self.k_yaw
    }

    /// Kinetic energy relative to the water (rigid body and added mass, velocities less the
    /// current) at the current kinematics, J: the energy of the power balance
    /// ([`Dynamics::balance_power`]).
    pub fn relative_kinetic_energy(&self) -> f64 {
        self.kinetic_energy_in(self.model.current)
    }

    /// Kinetic energy with the rigid-body velocities taken relative to `frame` (the added mass
    /// always moves relative to the water).
    fn kinetic_energy_in(&self, frame: V2) -> f64 {
        let cur = self.model.current;
        self.model
            .bodies
            .iter()
            .zip(&self.state)
            .map(|(b, s)| {
                let v = sub(s.rd, frame);
                let u = rot_t(s.c, s.s, sub(s.rd, cur));
                0.5 * b.mass * (v[0] * v[0] + v[1] * v[1])
                    + 0.5 * (b.inertia + b.fluid.added_yaw) * s.omega * s.omega
                    + 0.5 * (b.fluid.added_x * u[0] * u[0] + b.fluid.added_y * u[1] * u[1])
            })
            .sum()
    }

    /// Power of every load on the bodies relative to the water at the last evaluation, W: the
    /// joint torques on their relative rotation (actuators, springs, dampers, servos), the
    /// external loads (fluid, point loads, trailing edges, tethers) on the body velocities less
    /// the current, and the clamp's reaction, less the work of the gyroscopic added-mass loads
    /// (which only trade energy with the water's share of the kinetic energy). By Newton–Euler
    /// and Kirchhoff it equals the rate of [`Dynamics::relative_kinetic_energy`], so its
    /// integral against the change of that energy measures the integration error (the power
    /// balance of issue 13).
    pub fn balance_power(&self) -> f64 {
        let cur = self.model.current;
        let mut p = 0.0;
        for (i, (l, s)) in self.loads.iter().zip(&self.state).enumerate() {
            let v = sub(s.rd, cur);
            p += l.f_ext[0] * v[0] + l.f_ext[1] * v[1] + l.tau_ext * s.omega;
            if i > 0 {
                p += self.joint_torque[i] * s.theta_d;
            }
            // The gyroscopic added-mass force and the Munk moment work on the body at
            // ω u_x u_y (a_y − a_x): what the turning body axes feed the water's kinetic energy
            // ½ uᵀ A u (Kirchhoff: body and water together lose nothing), so not a load's work.
            let fl = &self.model.bodies[i].fluid;
            let u = rot_t(s.c, s.s, v);
            p -= s.omega * u[0] * u[1] * (fl.added_y - fl.added_x);
        }
        if self.model.base == BaseMode::Clamped {
            let h = &self.state[0];
            let v = sub(h.rd, cur);
            p += self.clamp_force[0] * v[0] + self.clamp_force[1] * v[1];
        }
        p
    }

    /// Total kinetic energy (rigid and added mass) at the current kinematics, J.
    pub fn kinetic_energy(&self) -> f64 {
        self.kinetic_energy_in([0.0; 2])
    }

    /// Elastic energy stored in the springs, J.
    pub fn spring_energy(&self) -> f64 {
        self.model
            .bodies
            .iter()
            .zip(&self.state)
            .map(|(b, s)| match b.joint {
                Joint::Spring {
                    stiffness, rest, ..
                } => 0.5 * stiffness * (s.theta - rest).powi(2),
                _ => 0.0,
            })
            .sum()
    }

    /// Linear momentum (rigid plus fluid impulse) of the whole system, world frame.
    pub fn linear_momentum(&self) -> V2 {
        let mut p = [0.0; 2];
        for (b, s) in self.model.bodies.iter().zip(&self.state) {
            let t = rotate_diag(s.c, s.s, b.fluid.added_x, b.fluid.added_y);
            let mt = [t[0] + b.mass, t[1], t[2] + b.mass];
            p = add(p, smul(mt, s.rd));
        }
        p
    }

    /// Angular momentum about the world origin.
    pub fn angular_momentum(&self) -> f64 {
        let mut h = 0.0;
        for (b, s) in self.model.bodies.iter().zip(&self.state) {
            let t = rotate_diag(s.c, s.s, b.fluid.added_x, b.fluid.added_y);
            let mt = [t[0] + b.mass, t[1], t[2] + b.mass];
            h += cross(s.r, smul(mt, s.rd)) + (b.inertia + b.fluid.added_yaw) * s.omega;
        }
        h
    }

    /// World position of a point given in a body's frame.
    pub fn point(&self, body: usize, local: V2) -> V2 {
        let s = &self.state[body];
        add(s.p, rot(s.c, s.s, local))
    }
}
