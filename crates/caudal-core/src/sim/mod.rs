//! The simulator: a [`Dynamics`] driven by a [`Gait`], integrated with an adaptive
//! linearly-implicit Rosenbrock-W method, sampled on a uniform grid; built once, then reset,
//! stepped, steered between steps, observed and stopped early.
//!
//! # Stepping
//! [`Simulator::reset`] puts the model at `t = 0`; [`Simulator::step`] returns after each
//! accepted step or sample ([`StepOutcome`]); [`Simulator::advance_to`] steps until a time,
//! landing on it exactly; [`Simulator::advance_until`] until a predicate holds. Between calls
//! the gait can be steered ([`Simulator::steer`], [`Simulator::gait_mut`]), the current
//! changed ([`Simulator::set_current`]) and the state read back
//! ([`Simulator::observation`]). Observers ([`Observer`]) are called at every sample;
//! [`Simulator::run`] is reset plus `advance_to(duration)` with a [`Recorder`], the observer
//! that fills a [`Trajectory`]. Chaining `advance_to(a)` then `advance_to(b)` gives the same
//! trajectory, bit for bit, as `advance_to(b)` when `a` is a sample time.
//!
//! # Integrator
//! The fin's torsional springs with stiffness-proportional damping (eqs. 3.19–3.20) give a
//! fast, heavily damped mode (rate ≈ c k / I of a light segment, 10⁴–10⁵ s⁻¹) next to the
//! 1–2 Hz swimming motion: explicit methods would need steps of ~10 µs. The default method is
//! ROS34PW2 (Rang & Angermann 2005), a four-stage, third-order, L-stable Rosenbrock-W method
//! with an embedded second-order solution for step-size control; ROS2 (Verwer et al. 1999,
//! two stages, second order) and the explicit Bogacki–Shampine 3(2) pair are the others
//! ([`method`]). A W-method keeps its order for any approximation `W` of the Jacobian, so `W`
//! holds only the stiff part — spring and servo stiffness `K`, their damping, the drag damping
//! and gyroscopic terms `C` — and each step costs one LU factorisation of
//! `M + γh C + γ²h² K`. Steps are clipped to hit every sample time.
//!
//! State vector: `[q, q̇, gait state, quadratures]`, where the quadratures integrate actuator
//! work `∫ Σ |Mᵢ θ̇ᵢ| dt` (eq. 3.26), electrical energy, the rig's reaction impulse and the
//! work of every load relative to the water (the power balance: its difference from the
//! change of kinetic energy is the integration error, [`crate::metrics`]).

pub mod method;
pub mod observe;

pub use method::{BogackiShampine, Method, MethodKind, Rosenbrock, StageSystem, Tolerance};
pub use observe::{Flow, NoObserver, Observation, Observer, Recorder, RECORD_LIMIT};

use crate::actuator::Servo;
use crate::gait::Gait;
use crate::gait::{Command, SteerError};
use crate::linalg::{rot_t, V2};
use crate::mechanism::FiveBar;
use crate::multibody::{BaseMode, Dynamics, JointCommand};

/// Quadrature slots.
pub(crate) const Q_MECH: usize = 0;
const Q_ELEC: usize = 1;
const Q_FX: usize = 2;
const Q_FY: usize = 3;
/// ∫ of [`Dynamics::balance_power`]: the power balance's work.
pub(crate) const Q_BAL: usize = 4;
const N_QUAD: usize = 5;

/// Options of one simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// Simulated time, s.
    pub duration: f64,
    /// Relative tolerance of the local error.
    pub rtol: f64,
    /// Absolute tolerance (rad, m, rad/s, m/s alike).
    pub atol: f64,
    /// Samples recorded per gait period.
    pub samples_per_cycle: usize,
    /// Largest step, s (`None`: one sample interval; a tenth of the gait period with
    /// [`Sampling::Interpolate`]).
    pub max_step: Option<f64>,
    /// Keep body-shape snapshots for the last this-many periods.
    pub shape_cycles: f64,
    /// Integration method.
    pub method: MethodKind,
    /// Fixed step, s: every step has this size (clipped to the samples) and is accepted
    /// whatever its error estimate (convergence studies). `None`: adaptive.
    pub fixed_step: Option<f64>,
    /// How samples are taken: on steps that land on them, or interpolated.
    pub sampling: Sampling,
}

/// How the simulator takes its samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sampling {
    /// Every sample time ends a step: samples carry the integrator's own accuracy, and a
    /// command given at a sample acts from that instant. Costs about half a step per sample
    /// where samples are denser than the steps the tolerance needs.
    #[default]
    Step,
    /// Steps ignore the sample grid; each sample is the cubic Hermite interpolant of the step
    /// that covers it (from the states and their derivatives at both ends, which the method
    /// evaluates anyway), and the model is evaluated there for the observers. A command given
    /// at a sample acts from the end of that step.
    Interpolate,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            duration: 20.0,
            rtol: 1e-4,
            atol: 1e-6,
            samples_per_cycle: 40,
            max_step: None,
            shape_cycles: 1.0,
            method: MethodKind::Ros34pw2,
            fixed_step: None,
            sampling: Sampling::Step,
        }
    }
}

/// An actuated joint and the servo that drives it (for electrical power).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuator {
    /// Body whose joint is driven.
    pub body: usize,
    /// Servo (its electrical model; its gains matter only for servo joints).
    pub servo: Servo,
    /// How the servo(s) reach the joint.
    pub transmission: Transmission,
}

/// How servos drive an actuated joint: directly, or through the five-bar mechanism whose end
/// point rides a slider on the driven link (chapter 4: two servos, power of eq. 4.46).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Transmission {
    /// One servo on the joint axis.
    Direct,
    /// Two servos of a five-bar whose end point `C` pushes the link at radius `d₀` from the
    /// pivot; the mechanism frame is the parent's frame turned by 180° (its `x` axis points
    /// aft), so `C = pivot + d₀ (cos θ, sin θ)` (eq. 4.8). The slider carries no force along
    /// the link (eq. 4.45).
    Slider {
        /// The mechanism.
        mechanism: FiveBar,
        /// Pivot of the link in the mechanism frame, `(δ, 0)`, m.
        pivot: V2,
        /// Radius `d₀` of the end point from the pivot, m.
        radius: f64,
    },
    /// Two servos of a five-bar whose end point is tether `tether` (chapter 5): the mechanism
    /// frame has its origin at `origin` in the head frame, turned by 180°; the force the end
    /// point exerts is the tether's force, its velocity the target's (gait channels).
    Tether {
        /// Tether index in the model.
        tether: usize,
        /// The mechanism.
        mechanism: FiveBar,
        /// Mechanism origin in the head frame, m.
        origin: V2,
    },
}

impl Transmission {
    /// Motor torques and speeds `[(τ, ω); 2]` for joint angle `theta`, rate `theta_d` and
    /// joint torque `tau` (the second entry is zero for a direct drive). NaN when the
    /// mechanism cannot reach the point.
    pub fn motors(&self, theta: f64, theta_d: f64, tau: f64) -> [(f64, f64); 2] {
        match self {
            Transmission::Direct => [(tau, theta_d), (0.0, 0.0)],
            Transmission::Slider {
                mechanism,
                pivot,
                radius,
            } => {
                let (s, c) = theta.sin_cos();
                let p = [pivot[0] + radius * c, pivot[1] + radius * s];
                let v = [-radius * s * theta_d, radius * c * theta_d];
                let f = [-s * tau / radius, c * tau / radius];
                match mechanism.statics(p, v, f) {
                    Ok((t, w)) => [(t[0], w[0]), (t[1], w[1])],
                    Err(_) => [(f64::NAN, f64::NAN); 2],
                }
            }
            Transmission::Tether { .. } => [(0.0, 0.0); 2],
        }
    }

    /// Motor torques and speeds for a tethered end point at `target` (head frame) moving at
    /// `rate`, pushing its body with `force` (head frame).
    pub fn tether_motors(&self, target: V2, rate: V2, force: V2) -> [(f64, f64); 2] {
        match self {
            Transmission::Tether {
                mechanism, origin, ..
            } => {
                let p = [origin[0] - target[0], origin[1] - target[1]];
                let v = [-rate[0], -rate[1]];
                let f = [-force[0], -force[1]];
                match mechanism.statics(p, v, f) {
                    Ok((t, w)) => [(t[0], w[0]), (t[1], w[1])],
                    Err(_) => [(f64::NAN, f64::NAN); 2],
                }
            }
            _ => [(0.0, 0.0); 2],
        }
    }
}

/// Errors of a simulation run.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// The mass matrix or the stage matrix lost positive definiteness.
    #[error("singular mass matrix at t = {time} s")]
    Singular {
        /// Time.
        time: f64,
    },
    /// Step size fell below the floor.
    #[error("step size too small ({step:e} s) at t = {time} s")]
    StepSizeTooSmall {
        /// Time.
        time: f64,
        /// Step.
        step: f64,
    },
    /// The state became non-finite.
    #[error("state became non-finite at t = {time} s")]
    NonFinite {
        /// Time.
        time: f64,
    },
    /// Initial state has the wrong length.
    #[error("initial state has {got} coordinates, the model has {expected}")]
    BadInitialState {
        /// Expected.
        expected: usize,
        /// Got.
        got: usize,
    },
    /// Stepped before [`Simulator::reset`] (or a checkpoint of another model restored).
    #[error("the simulator was not reset before stepping (call reset first)")]
    NotStarted,
    /// The vortex model of a fin failed (a panel of zero length, a non-finite state).
    #[error("vortex fin at t = {time} s: {message}")]
    Fluid {
        /// Time.
        time: f64,
        /// What failed.
        message: String,
    },
    /// Bad option.
    #[error("option {field} = {value} is out of range ({allowed})")]
    BadOption {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
        /// Allowed range.
        allowed: &'static str,
    },
}

/// Solver statistics of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolverStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
    /// Factorisations of the stage matrix.
    pub factorizations: usize,
}

/// Body shape at one instant: joint origins from head to fin tip, world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Time, s.
    pub t: f64,
    /// Points, m.
    pub points: Vec<V2>,
}

/// Uniformly sampled results of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// Gait period, s.
    pub period: f64,
    /// Samples per period.
    pub samples_per_cycle: usize,
    /// Time, s.
    pub t: Vec<f64>,
    /// Head mass-centre x, m.
    pub x: Vec<f64>,
    /// Head mass-centre y, m.
    pub y: Vec<f64>,
    /// Head yaw, rad.
    pub yaw: Vec<f64>,
    /// Head velocity along its own axis (forward), m/s.
    pub u: Vec<f64>,
    /// Head velocity across its axis, m/s.
    pub v: Vec<f64>,
    /// Head yaw rate, rad/s.
    pub yaw_rate: Vec<f64>,
    /// Instantaneous actuator power Σ|Mᵢ θ̇ᵢ|, W.
    pub power: Vec<f64>,
    /// Instantaneous electrical power, W.
    pub electrical_power: Vec<f64>,
    /// Rig reaction force along the head axis (thrust, clamped mode), N.
    pub thrust: Vec<f64>,
    /// Fin-tip lateral offset in the head frame, m.
    pub tip_lateral: Vec<f64>,
    /// Joint angle per body (body 0 unused), rad: `joint_angle[b][k]`.
    pub joint_angle: Vec<Vec<f64>>,
    /// Joint torque per body, N·m.
    pub joint_torque: Vec<Vec<f64>>,
    /// Kinetic energy relative to the water (rigid and added mass), J.
    pub kinetic_energy: Vec<f64>,
    /// Quadratures at each sample: actuator work, electrical energy, reaction impulse x, y,
    /// and the power balance's work (∫ of every load's power relative to the water).
    pub quad: Vec<[f64; N_QUAD]>,
    /// Body shapes over the last period(s): head mass centre, joints, fin tip.
    pub shapes: Vec<Shape>,
    /// Samples dropped from the start to bound memory ([`RECORD_LIMIT`]): the series begin
    /// at sample `dropped` (time `t[0]`), not at 0.
    pub dropped: usize,
    /// Solver statistics.
    pub stats: SolverStats,
}

/// The model side of the simulator: dynamics, gait and actuators evaluated as one right-hand
/// side `F(t, y)`, with the stage solve of the Rosenbrock-W methods.
struct System<G: Gait> {
    dynamics: Dynamics,
    gait: G,
    actuators: Vec<Actuator>,
    /// Body whose tip is the fin tip.
    tip_body: usize,
    nd: usize,
    ng: usize,
    cmd: Vec<JointCommand>,
    f: Vec<f64>,
    m_n: Vec<f64>,
    tmp: Vec<f64>,
    qdd: Vec<f64>,
    rhs_evals: usize,
    factorizations: usize,
}

impl<G: Gait> System<G> {
    /// The velocities that make the start consistent with the gait's joint rates at `t`: the
    /// prescribed joints start at their commanded rate, so the free coordinates (head, fin
    /// springs) take the impulsive response that keeps the total (generalised) momentum at its
    /// value before the start, `Δv = M⁻¹ (g(a = θ̇) − g(a = 0))` — the accelerations due to a
    /// unit-time "acceleration" of the prescribed joints equal to their rate, all else equal.
    /// Added to `v` in place; nothing changes when every commanded rate is zero.
    fn consistent_start(&mut self, t: f64, y: &mut [f64]) -> Result<(), SimError> {
        let nd = self.nd;
        let ng = self.ng;
        let (qv, rest) = y.split_at_mut(2 * nd);
        let (q, v) = qv.split_at_mut(nd);
        let gs = &rest[..ng];
        let mut d = vec![0.0; ng];
        self.gait.evaluate(t, gs, &mut self.cmd, &mut d);
        if self.dynamics.has_constraints() {
            // Exact tethers: their points start with their targets' velocities.
            self.dynamics.assemble(q, v, &self.cmd, false);
            if !self.dynamics.accelerations(&mut self.qdd) || !self.dynamics.project_velocity(v) {
                return Err(SimError::Singular { time: t });
            }
        }
        if self.cmd.iter().all(|c| c.rate == 0.0) {
            return Ok(());
        }
        let rates: Vec<f64> = self.cmd.iter().map(|c| c.rate).collect();
        let mut response = [vec![0.0; nd], vec![0.0; nd]];
        for (k, out) in response.iter_mut().enumerate() {
            for (c, &r) in self.cmd.iter_mut().zip(&rates) {
                c.rate = 0.0;
                c.accel = if k == 0 { r } else { 0.0 };
            }
            self.dynamics.assemble(q, v, &self.cmd, false);
            if !self.dynamics.accelerations(out) {
                return Err(SimError::Singular { time: t });
            }
        }
        for i in 0..nd {
            v[i] += response[0][i] - response[1][i];
        }
        Ok(())
    }
}

impl<G: Gait> System<G> {
    /// Step the vortex fins to `(t, y)` (an accepted step's end) and hold their new loads.
    fn advance_vortex(&mut self, t: f64, y: &[f64]) -> Result<(), SimError> {
        let nd = self.nd;
        let (q, rest) = y.split_at(nd);
        let (v, rest) = rest.split_at(nd);
        self.gait.commands(t, &rest[..self.ng], &mut self.cmd);
        self.dynamics.kinematics(q, v, None, &self.cmd);
        self.dynamics
            .advance_vortex(t)
            .map_err(|e| SimError::Fluid {
                time: t,
                message: e.to_string(),
            })
    }
}

impl<G: Gait> StageSystem for System<G> {
    fn len(&self) -> usize {
        self.f.len()
    }
    fn err_len(&self) -> usize {
        2 * self.nd + self.ng
    }
    fn f(&self) -> &[f64] {
        &self.f
    }
    /// Right-hand side at `(t, y)`; with `prepare = Some(γh)` also factorises the stage
    /// matrix at this state and keeps `M` for the stage solves.
    fn eval(&mut self, t: f64, y: &[f64], prepare: Option<f64>) -> Result<(), SimError> {
        let nd = self.nd;
        let (q, rest) = y.split_at(nd);
        let (v, rest) = rest.split_at(nd);
        let gs = &rest[..self.ng];
        self.gait
            .evaluate(t, gs, &mut self.cmd, &mut self.f[2 * nd..2 * nd + self.ng]);
        self.dynamics
            .assemble_lean(q, v, &self.cmd, prepare.is_some());
        if !self.dynamics.accelerations(&mut self.qdd) {
            return Err(SimError::Singular { time: t });
        }
        if let Some(gh) = prepare {
            self.m_n.copy_from_slice(self.dynamics.mass_matrix());
            if !self.dynamics.factor_implicit(gh, gh * gh, v, &self.qdd) {
                return Err(SimError::Singular { time: t });
            }
            self.factorizations += 1;
        }
        self.dynamics.joint_loads(q, v, &self.qdd, &self.cmd);
        self.rhs_evals += 1;
        let f = &mut self.f;
        f[..nd].copy_from_slice(v);
        f[nd..2 * nd].copy_from_slice(&self.qdd);
        let (pm, pe) = powers(&self.dynamics, &self.actuators, &self.cmd);
        let fc = self.dynamics.clamp_force();
        let o = 2 * nd + self.ng;
        let f = &mut self.f;
        f[o + Q_MECH] = pm;
        f[o + Q_ELEC] = pe;
        f[o + Q_FX] = -fc[0];
        f[o + Q_FY] = -fc[1];
        f[o + Q_BAL] = self.dynamics.balance_power();
        Ok(())
    }
    /// Solve `(I − γh W) k = r` in place (`r` in `kk`), with the stage matrix of this step.
    fn stage_solve(&mut self, kk: &mut [f64], gh: f64) {
        let nd = self.nd;
        let (m_n, tmp, dynamics) = (
            &self.m_n[..nd * nd],
            &mut self.tmp[..nd],
            &mut self.dynamics,
        );
        let (kq, kv) = kk[..2 * nd].split_at(nd);
        let k_diag = &dynamics.k_diag[..nd];
        // rhs_v = M_n r_v − γh K r_q.
        for (i, (t, row)) in tmp.iter_mut().zip(m_n.chunks_exact(nd.max(1))).enumerate() {
            let s: f64 = row.iter().zip(kv).map(|(m, x)| m * x).sum();
            *t = s - gh * k_diag[i] * kq[i];
        }
        if dynamics.model().base == BaseMode::Floating {
            for i in 0..nd {
                tmp[i] -= gh * dynamics.k_yaw[i] * kk[2];
            }
        }
        if dynamics.has_tethers() {
            for (t, row) in tmp
                .iter_mut()
                .zip(dynamics.k_tether.chunks_exact(nd.max(1)))
            {
                let s: f64 = row.iter().zip(kq).map(|(k, x)| k * x).sum();
                *t -= gh * s;
            }
        }
        dynamics.solve_factored(tmp);
        if dynamics.has_constraints() {
            dynamics.constrain_stage(tmp, kq, kv, gh);
        }
        kk[nd..2 * nd].copy_from_slice(&tmp[..nd]);
        for i in 0..nd {
            kk[i] += gh * tmp[i];
        }
    }
}

/// Actuator power Σ|Mᵢ θ̇ᵢ| (eq. 3.26) and electrical power at the last evaluation.
pub(crate) fn powers(
    dynamics: &Dynamics,
    actuators: &[Actuator],
    cmd: &[JointCommand],
) -> (f64, f64) {
    let st = dynamics.body_states();
    let tq = dynamics.joint_torques();
    let mut pm = 0.0;
    let mut pe = 0.0;
    for a in actuators {
        let (tau, w) = (tq[a.body], st[a.body].theta_d);
        match a.transmission {
            Transmission::Direct => {
                pm += (tau * w).abs();
                pe += a.servo.electrical_power(tau, w);
            }
            tr @ Transmission::Tether { tether, .. } => {
                let tt = dynamics.model().tethers[tether];
                let (cx, cy) = (cmd[tt.channels[0]], cmd[tt.channels[1]]);
                let fw = dynamics.tether_force(tether);
                let h = &st[0];
                let fh = rot_t(h.c, h.s, fw);
                for (t, om) in tr.tether_motors([cx.angle, cy.angle], [cx.rate, cy.rate], fh) {
                    pm += (t * om).abs(); // eq. (4.46)
                    pe += a.servo.electrical_power(t, om);
                }
            }
            tr => {
                for (t, om) in tr.motors(st[a.body].theta, w, tau) {
                    pm += (t * om).abs(); // eq. (4.46)
                    pe += a.servo.electrical_power(t, om);
                }
            }
        }
    }
    (pm, pe)
}

/// What one call of [`Simulator::step`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepOutcome {
    /// An accepted step ended at this time, between samples.
    Stepped(f64),
    /// A sample was taken at this time (observers were called), after a step or at the start.
    Sampled(f64),
    /// The stop time was reached: nothing was done.
    Reached(f64),
    /// An observer asked to stop after the sample at this time.
    Stopped(f64),
}

/// Why [`Simulator::advance_to`] returned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stop {
    /// The requested time was reached.
    Reached(f64),
    /// An observer (or the predicate) stopped the run after the sample at this time.
    Observer(f64),
}

impl Stop {
    /// Time at which the simulation stands.
    pub fn time(self) -> f64 {
        match self {
            Stop::Reached(t) | Stop::Observer(t) => t,
        }
    }
}

/// Saved integrator state (see [`Simulator::checkpoint`]): time, state vector, step size,
/// sample index and statistics. Gait parameters and model settings are not part of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    t: f64,
    h: f64,
    k_out: usize,
    y: Vec<f64>,
    stats: SolverStats,
    /// With [`Sampling::Interpolate`]: the last step's start time, size, state and derivative,
    /// for the samples still to be taken inside it.
    dense: Option<(f64, f64, Vec<f64>, Vec<f64>)>,
    /// The vortex fins' wakes and held loads.
    vortex: Vec<crate::multibody::VortexSnapshot>,
}

impl Checkpoint {
    /// Time of the checkpoint, s.
    pub fn time(&self) -> f64 {
        self.t
    }
}

/// A model, a gait and their integrator: built once, then reset, stepped, steered, observed
/// and stopped as often as needed.
///
/// ```no_run
/// # use caudal_core::{Simulator, SimOptions, Dynamics, Gait, Actuator};
/// # use caudal_core::gait::Command;
/// # fn demo<G: Gait>(mut sim: Simulator<G>, q0: &[f64], v0: &[f64]) -> Result<(), Box<dyn std::error::Error>> {
/// sim.reset(q0, v0, &SimOptions::default())?;
/// sim.advance_to(20.0)?;                      // swim 20 s
/// sim.steer(&Command::Bias(10f64.to_radians()))?; // turn, without rebuilding anything
/// sim.advance_to(40.0)?;
/// let yaw = sim.observation()?.head_pose()[2];
/// # let _ = yaw; Ok(()) }
/// ```
pub struct Simulator<G: Gait> {
    sys: System<G>,
    method: Box<dyn Method>,
    /// The kind `method` was built from, unless [`Simulator::set_method`] set it.
    method_kind: MethodKind,
    custom_method: bool,
    y: Vec<f64>,
    y1: Vec<f64>,
    tol: Tolerance,
    fixed_step: Option<f64>,
    /// Time, s.
    t: f64,
    /// Proposed step, s.
    h: f64,
    h_max: f64,
    /// Sample interval, s.
    dt_out: f64,
    /// Index of the next sample to take.
    k_out: usize,
    /// Steps are clipped to land on this time.
    stop: f64,
    /// `(t, h)` of a first-stage evaluation held by the system, valid until steered.
    stage0: Option<(f64, f64)>,
    started: bool,
    steps: usize,
    rejected: usize,
    observers: Vec<Box<dyn Observer + Send>>,
    /// Interpolated sampling's state (`None`: samples end steps).
    dense: Option<Box<Dense>>,
    /// Whether the last attempt was rejected.
    just_rejected: bool,
}

/// What [`Sampling::Interpolate`] keeps: the last step's start (its state is the simulator's
/// `y1` after the swap), the derivatives at both ends, and a copy of the model to evaluate
/// samples without disturbing the stepping one.
struct Dense {
    t0: f64,
    h: f64,
    f0: Vec<f64>,
    f1: Vec<f64>,
    /// Whether `t0`, `h`, `f0` describe a step whose samples are still to be taken.
    pending: bool,
    /// Whether `f1` is the derivative at that step's end (taken once per step).
    f1_ready: bool,
    y: Vec<f64>,
    dynamics: Dynamics,
    cmd: Vec<JointCommand>,
    qdd: Vec<f64>,
    gd: Vec<f64>,
}

impl<G: Gait> Simulator<G> {
    /// Combine dynamics and gait. `actuators` lists the driven joints whose power counts.
    pub fn new(
        dynamics: Dynamics,
        gait: G,
        actuators: Vec<Actuator>,
    ) -> Result<Self, crate::multibody::ModelError> {
        let used = dynamics.channels_used();
        if used > gait.channels() {
            return Err(crate::multibody::ModelError::MissingChannel {
                channel: used - 1,
                available: gait.channels(),
            });
        }
        let nd = dynamics.ndof();
        let ng = gait.states();
        let n = 2 * nd + ng + N_QUAD;
        let tip_body = dynamics.model().bodies.len() - 1;
        let mut method = MethodKind::default().build();
        method.resize(n);
        Ok(Self {
            sys: System {
                cmd: vec![JointCommand::default(); gait.channels()],
                tip_body,
                dynamics,
                gait,
                actuators,
                nd,
                ng,
                f: vec![0.0; n],
                m_n: vec![0.0; nd * nd],
                tmp: vec![0.0; nd],
                qdd: vec![0.0; nd],
                rhs_evals: 0,
                factorizations: 0,
            },
            method,
            method_kind: MethodKind::default(),
            custom_method: false,
            y: vec![0.0; n],
            y1: vec![0.0; n],
            tol: Tolerance {
                atol: 1e-6,
                rtol: 1e-4,
            },
            fixed_step: None,
            t: 0.0,
            h: 1e-3,
            h_max: f64::INFINITY,
            dt_out: 1.0,
            k_out: 0,
            stop: f64::INFINITY,
            stage0: None,
            started: false,
            steps: 0,
            rejected: 0,
            observers: Vec::new(),
            dense: None,
            just_rejected: false,
        })
    }

    /// Use another integration method (any implementation of [`Method`]); the default is
    /// the one [`SimOptions::method`] names, applied by [`Simulator::reset`].
    pub fn set_method(&mut self, mut method: Box<dyn Method>) {
        method.resize(self.y.len());
        self.method = method;
        self.custom_method = true;
        self.stage0 = None;
    }

    /// The integration method.
    pub fn method(&self) -> &dyn Method {
        self.method.as_ref()
    }

    /// The dynamics (model, last kinematics).
    pub fn dynamics(&self) -> &Dynamics {
        &self.sys.dynamics
    }
    /// Mutable dynamics (e.g. to change the current between steps).
    pub fn dynamics_mut(&mut self) -> &mut Dynamics {
        self.stage0 = None;
        &mut self.sys.dynamics
    }
    /// The gait.
    pub fn gait(&self) -> &G {
        &self.sys.gait
    }
    /// Mutable gait: its parameters may change between steps (the state carries on).
    pub fn gait_mut(&mut self) -> &mut G {
        self.stage0 = None;
        &mut self.sys.gait
    }
    /// The actuators whose power counts.
    pub fn actuators(&self) -> &[Actuator] {
        &self.sys.actuators
    }

    /// Change a gait command between steps (amplitude, frequency, phase lag, bias through
    /// the CPG's own filters of eq. 3.1; joint targets of a direct gait). Refused commands
    /// change nothing.
    pub fn steer(&mut self, command: &Command) -> Result<(), SteerError> {
        let t = self.t;
        self.sys.gait.steer(t, command)?;
        self.stage0 = None;
        Ok(())
    }

    /// Set the uniform water current (world frame), m/s, from now on.
    pub fn set_current(&mut self, current: V2) {
        self.dynamics_mut().set_current(current);
    }

    /// Register an observer, called at every sample of every later step.
    pub fn add_observer(&mut self, observer: Box<dyn Observer + Send>) {
        self.observers.push(observer);
    }
    /// Remove every registered observer.
    pub fn clear_observers(&mut self) {
        self.observers.clear();
    }

    /// Start again at `t = 0` from coordinates `q0` and velocities `v0`, with the gait at its
    /// initial state and the quadratures at zero. `opt` gives tolerances, sample interval
    /// (`period / samples_per_cycle` of the gait as it is now), largest step and method;
    /// `opt.duration` is not used here (see [`Simulator::run`]).
    /// From rest (`v0` all zero), the free coordinates start with the impulsive response to the
    /// gait's initial joint rates, so a gait that starts moving gives the body no net momentum.
    pub fn reset(&mut self, q0: &[f64], v0: &[f64], opt: &SimOptions) -> Result<(), SimError> {
        let nd = self.sys.nd;
        if q0.len() != nd || v0.len() != nd {
            return Err(SimError::BadInitialState {
                expected: nd,
                got: q0.len().min(v0.len()),
            });
        }
        check_opt(
            "rtol",
            opt.rtol,
            opt.rtol > 1e-14 && opt.rtol < 1.0,
            "1e-14 < rtol < 1",
        )?;
        check_opt("atol", opt.atol, opt.atol > 0.0, "> 0")?;
        check_opt(
            "samples_per_cycle",
            opt.samples_per_cycle as f64,
            opt.samples_per_cycle >= 4,
            ">= 4",
        )?;
        if let Some(h) = opt.fixed_step {
            check_opt("fixed_step", h, h > 0.0 && h.is_finite(), "> 0")?;
        }
        if !self.custom_method && self.method_kind != opt.method {
            let mut m = opt.method.build();
            m.resize(self.y.len());
            self.method = m;
            self.method_kind = opt.method;
        }
        self.y[..nd].copy_from_slice(q0);
        self.y[nd..2 * nd].copy_from_slice(v0);
        self.sys.dynamics.reset_vortex();
        let ng = self.sys.ng;
        self.sys.gait.init(&mut self.y[2 * nd..2 * nd + ng]);
        for e in &mut self.y[2 * nd + ng..] {
            *e = 0.0;
        }
        // A start from rest with a gait whose joints already move: the free coordinates take
        // the impulsive response, so the body has no net momentum (issue 13, item 6). A start
        // from a moving state (a chained run) is taken as given.
        if v0.iter().all(|&v| v == 0.0) {
            self.sys.consistent_start(0.0, &mut self.y)?;
        }
        self.tol = Tolerance {
            atol: opt.atol,
            rtol: opt.rtol,
        };
        self.fixed_step = opt.fixed_step;
        self.dt_out = self.sys.gait.period() / opt.samples_per_cycle as f64;
        check_opt(
            "samples_per_cycle",
            opt.samples_per_cycle as f64,
            self.dt_out.is_finite() && self.dt_out > 0.0,
            "a finite gait period",
        )?;
        // With vortex fins samples end steps: the fins' hold already caps the step below the
        // sample interval, and interpolated samples of their held, stepwise loads showed
        // spurious constraint-force spikes (docs/assumptions.md).
        let sampling = if self.sys.dynamics.has_vortex_fins() {
            Sampling::Step
        } else {
            opt.sampling
        };
        self.h_max = match sampling {
            Sampling::Step => opt.max_step.unwrap_or(self.dt_out).min(self.dt_out),
            // Samples do not bound interpolating steps; a tenth of a period does by default.
            Sampling::Interpolate => opt
                .max_step
                .unwrap_or(0.1 * self.sys.gait.period())
                .min(0.1 * self.sys.gait.period()),
        };
        // A vortex fin's loads are held between its steps, which end engine steps: no engine
        // step may be longer than the hold.
        if let Some(hold) = self.sys.dynamics.vortex_interval() {
            self.h_max = self.h_max.min(hold);
        }
        self.h = match self.fixed_step {
            Some(h) => h.min(self.h_max),
            None => (1e-3f64).min(self.h_max),
        };
        self.dense = match sampling {
            Sampling::Step => None,
            Sampling::Interpolate => {
                let n = self.y.len();
                let nd = self.sys.nd;
                Some(Box::new(Dense {
                    t0: 0.0,
                    h: 0.0,
                    f0: vec![0.0; n],
                    f1: vec![0.0; n],
                    pending: false,
                    f1_ready: false,
                    y: vec![0.0; n],
                    dynamics: self.sys.dynamics.clone(),
                    cmd: self.sys.cmd.clone(),
                    qdd: vec![0.0; nd],
                    gd: vec![0.0; self.sys.ng],
                }))
            }
        };
        self.t = 0.0;
        self.k_out = 0;
        self.stop = f64::INFINITY;
        self.stage0 = None;
        self.steps = 0;
        self.rejected = 0;
        self.just_rejected = false;
        self.sys.rhs_evals = 0;
        self.sys.factorizations = 0;
        self.started = true;
        Ok(())
    }

    /// Time, s.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Sample interval, s.
    pub fn sample_interval(&self) -> f64 {
        self.dt_out
    }
    /// Solver statistics since the last reset.
    pub fn stats(&self) -> SolverStats {
        SolverStats {
            steps: self.steps,
            rejected: self.rejected,
            rhs_evals: self.sys.rhs_evals,
            factorizations: self.sys.factorizations,
        }
    }
    /// The state vector `[q, q̇, gait state, quadratures]`.
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// Coordinates and velocities now (e.g. to continue in another model, as the phases of
    /// the online stiffness-modulation test do).
    pub fn final_state(&self) -> (&[f64], &[f64]) {
        let nd = self.sys.nd;
        (&self.y[..nd], &self.y[nd..2 * nd])
    }

    /// Save the integrator state, to [`Simulator::restore`] it later (episode resets,
    /// what-if branches). Restoring gives bit-identical continuations.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            t: self.t,
            h: self.h,
            k_out: self.k_out,
            y: self.y.clone(),
            stats: self.stats(),
            dense: self
                .dense
                .as_deref()
                .filter(|d| d.pending)
                .map(|d| (d.t0, d.h, self.y1.clone(), d.f0.clone())),
            vortex: self.sys.dynamics.save_vortex(),
        }
    }
    /// Go back to a checkpoint of this simulator.
    pub fn restore(&mut self, c: &Checkpoint) -> Result<(), SimError> {
        if c.y.len() != self.y.len() || !self.started {
            return Err(SimError::BadInitialState {
                expected: self.y.len(),
                got: c.y.len(),
            });
        }
        self.t = c.t;
        self.h = c.h;
        self.k_out = c.k_out;
        self.y.copy_from_slice(&c.y);
        self.sys.dynamics.load_vortex(&c.vortex);
        self.steps = c.stats.steps;
        self.rejected = c.stats.rejected;
        self.just_rejected = false;
        self.sys.rhs_evals = c.stats.rhs_evals;
        self.sys.factorizations = c.stats.factorizations;
        self.stage0 = None;
        if let Some(d) = &mut self.dense {
            // The samples still due inside the checkpoint's last step come from that step.
            d.pending = false;
            d.f1_ready = false;
            if let Some((t0, h, y0, f0)) = &c.dense {
                d.t0 = *t0;
                d.h = *h;
                self.y1.copy_from_slice(y0);
                d.f0.copy_from_slice(f0);
                d.pending = true;
            }
        }
        Ok(())
    }

    /// The state now, evaluated at the current time: head pose and velocity, joint angles,
    /// rates and torques, fin shape, power and work so far. Costs at most one evaluation,
    /// which the next step reuses.
    pub fn observation(&mut self) -> Result<Observation<'_>, SimError> {
        self.require_started()?;
        self.ensure_stage0()?;
        Ok(self.view())
    }

    fn view(&self) -> Observation<'_> {
        let s = &self.sys;
        Observation {
            t: self.t,
            y: &self.y,
            nd: s.nd,
            ng: s.ng,
            dynamics: &s.dynamics,
            actuators: &s.actuators,
            cmd: &s.cmd,
            tip_body: s.tip_body,
        }
    }

    fn require_started(&self) -> Result<(), SimError> {
        if self.started {
            Ok(())
        } else {
            Err(SimError::NotStarted)
        }
    }

    /// Whether the sample `k_out` falls on the current time.
    fn sample_due(&self) -> bool {
        let t_next = (self.k_out as f64) * self.dt_out;
        (self.t - t_next).abs() <= 1e-9 * self.dt_out.max(1.0)
    }

    /// Step to try from the current time: towards the next sample, or the stop time when it
    /// comes first.
    fn plan(&self) -> f64 {
        self.h.min(self.plan_target() - self.t)
    }

    /// Make sure the system holds the first-stage evaluation at `(t, y)` for the planned step.
    fn ensure_stage0(&mut self) -> Result<f64, SimError> {
        let h_try = self.plan();
        if self.stage0 != Some((self.t, h_try)) {
            let prepare = self.method.stage_gamma().map(|g| g * h_try);
            self.stage0 = None;
            self.sys.eval(self.t, &self.y, prepare)?;
            self.stage0 = Some((self.t, h_try));
        }
        Ok(h_try)
    }

    /// With [`Sampling::Interpolate`]: the next sample inside the last step (before its end),
    /// interpolated and evaluated on the sampling copy of the model, observers called;
    /// `None` when no sample falls there.
    fn take_interpolated(
        &mut self,
        extra: &mut dyn Observer,
    ) -> Result<Option<StepOutcome>, SimError> {
        let Some(d) = self.dense.as_deref() else {
            return Ok(None);
        };
        let eps = 1e-9 * self.dt_out.max(1.0);
        let ts = (self.k_out as f64) * self.dt_out;
        if ts >= self.t - eps {
            return Ok(None);
        }
        if !d.pending {
            // No step to interpolate in (a checkpoint of a stepped run): those samples are
            // skipped, the next is the first at or after now.
            while (self.k_out as f64) * self.dt_out < self.t - eps {
                self.k_out += 1;
            }
            return Ok(None);
        }
        // f at the step's end is the next step's first stage: evaluated once, kept for it.
        if !d.f1_ready {
            self.ensure_stage0()?;
        }
        let Some(d) = self.dense.as_deref_mut() else {
            return Ok(None);
        };
        if !d.f1_ready {
            d.f1.copy_from_slice(&self.sys.f);
            d.f1_ready = true;
        }
        let (y0, y1) = (&self.y1, &self.y);
        let th = ((ts - d.t0) / d.h).clamp(0.0, 1.0);
        let (t2, t3) = (th * th, th * th * th);
        let (h00, h10, h01, h11) = (
            2.0 * t3 - 3.0 * t2 + 1.0,
            (t3 - 2.0 * t2 + th) * d.h,
            -2.0 * t3 + 3.0 * t2,
            (t3 - t2) * d.h,
        );
        for i in 0..d.y.len() {
            d.y[i] = h00 * y0[i] + h10 * d.f0[i] + h01 * y1[i] + h11 * d.f1[i];
        }
        // The sampling copy follows the stepping model's settings (the only ones that change).
        let model = self.sys.dynamics.model();
        d.dynamics.set_current(model.current);
        d.dynamics.set_head_force(model.head_force);
        let (nd, ng) = (self.sys.nd, self.sys.ng);
        let (q, rest) = d.y.split_at(nd);
        let (v, rest) = rest.split_at(nd);
        self.sys
            .gait
            .evaluate(ts, &rest[..ng], &mut d.cmd, &mut d.gd);
        d.dynamics.assemble_lean(q, v, &d.cmd, false);
        if !d.dynamics.accelerations(&mut d.qdd) {
            return Err(SimError::Singular { time: ts });
        }
        d.dynamics.joint_loads(q, v, &d.qdd, &d.cmd);
        self.k_out += 1;
        let view = Observation {
            t: ts,
            y: &d.y,
            nd,
            ng,
            dynamics: &d.dynamics,
            actuators: &self.sys.actuators,
            cmd: &d.cmd,
            tip_body: self.sys.tip_body,
        };
        Ok(Some(notify(extra, &mut self.observers, &view)))
    }

    /// Take the sample due now and call the observers.
    fn take_sample(&mut self, extra: &mut dyn Observer) -> Result<StepOutcome, SimError> {
        self.k_out += 1;
        self.ensure_stage0()?;
        let view = Observation {
            t: self.t,
            y: &self.y,
            nd: self.sys.nd,
            ng: self.sys.ng,
            dynamics: &self.sys.dynamics,
            actuators: &self.sys.actuators,
            cmd: &self.sys.cmd,
            tip_body: self.sys.tip_body,
        };
        Ok(notify(extra, &mut self.observers, &view))
    }

    /// One accepted step (retrying rejected ones) or one sample, whichever comes first; the
    /// registered observers see every sample. Steps on without end unless a stop time is set
    /// ([`Simulator::set_stop_time`]).
    pub fn step(&mut self) -> Result<StepOutcome, SimError> {
        self.step_with(&mut NoObserver)
    }

    /// As [`Simulator::step`], with `observer` called at a sample before the registered ones.
    pub fn step_with(&mut self, observer: &mut dyn Observer) -> Result<StepOutcome, SimError> {
        self.require_started()?;
        if let Some(outcome) = self.take_interpolated(observer)? {
            return Ok(outcome);
        }
        if self.sample_due() {
            return self.take_sample(observer);
        }
        if self.t >= self.stop - 1e-12 {
            return Ok(StepOutcome::Reached(self.t));
        }
        let expo = -1.0 / self.method.error_order() as f64;
        loop {
            let h_try = self.ensure_stage0()?;
            if let Some(d) = &mut self.dense {
                d.f0.copy_from_slice(&self.sys.f);
            }
            let err = self.method.attempt(
                &mut self.sys,
                self.t,
                h_try,
                &self.y,
                &mut self.y1,
                self.tol,
            );
            self.stage0 = None;
            let err = err?;
            if !err.is_finite() {
                return Err(SimError::NonFinite { time: self.t });
            }
            let mut fac = (0.9 * err.max(1e-10).powf(expo)).clamp(0.2, 4.0);
            // A step accepted right after a rejection does not grow (Hairer & Wanner, IV.8):
            // where the error changes fast along the solution (the snap-through) the
            // controller otherwise alternates between growing and being rejected.
            if err <= 1.0 && self.just_rejected {
                fac = fac.min(1.0);
            }
            self.just_rejected = err > 1.0;

            if err <= 1.0 || self.fixed_step.is_some() {
                std::mem::swap(&mut self.y, &mut self.y1);
                let end = self.plan_target();
                let t0 = self.t;
                self.t += h_try;
                if (end - self.t).abs() < 1e-12 * end.max(1.0) {
                    self.t = end;
                }
                self.steps += 1;
                if let Some(hf) = self.fixed_step {
                    self.h = hf.min(self.h_max);
                } else {
                    // A step clipped to a sample time does not shrink the controller's step.
                    let proposed = h_try * fac;
                    self.h = if h_try < self.h && fac >= 1.0 {
                        self.h.max(proposed)
                    } else {
                        proposed
                    }
                    .min(self.h_max);
                }
                if let Some(d) = &mut self.dense {
                    d.t0 = t0;
                    d.h = self.t - t0;
                    d.pending = true;
                    d.f1_ready = false;
                }
                if self.sys.dynamics.has_vortex_fins() {
                    self.sys.advance_vortex(self.t, &self.y)?;
                }
                break;
            } else {
                self.rejected += 1;
                self.h = h_try * fac.min(0.9);
                if self.h < 1e-10 {
                    return Err(SimError::StepSizeTooSmall {
                        time: self.t,
                        step: self.h,
                    });
                }
            }
        }
        if let Some(outcome) = self.take_interpolated(observer)? {
            return Ok(outcome);
        }
        if self.sample_due() {
            self.take_sample(observer)
        } else {
            Ok(StepOutcome::Stepped(self.t))
        }
    }

    /// The time the planned step aims at (next sample or stop time).
    fn plan_target(&self) -> f64 {
        let mut target = if self.dense.is_some() {
            f64::INFINITY
        } else {
            (self.k_out as f64) * self.dt_out
        };
        if self.stop > self.t && self.stop < target {
            target = self.stop;
        }
        target
    }

    /// Step until time `t_end` (landing on it exactly, taking every sample up to and
    /// including it), or until an observer stops.
    pub fn advance_to(&mut self, t_end: f64) -> Result<Stop, SimError> {
        self.advance_with(t_end, &mut NoObserver)
    }

    /// Step until the predicate, checked at every sample, returns `true`, or `t_end`.
    pub fn advance_until(
        &mut self,
        t_end: f64,
        mut stop_when: impl FnMut(&Observation<'_>) -> bool,
    ) -> Result<Stop, SimError> {
        let mut obs = |o: &Observation<'_>| {
            if stop_when(o) {
                Flow::Stop
            } else {
                Flow::Continue
            }
        };
        self.advance_with(t_end, &mut obs)
    }

    /// As [`Simulator::advance_to`], with `observer` called at every sample.
    pub fn advance_with(
        &mut self,
        t_end: f64,
        observer: &mut dyn Observer,
    ) -> Result<Stop, SimError> {
        self.require_started()?;
        if !t_end.is_finite() {
            return Err(SimError::BadOption {
                field: "t_end",
                value: t_end,
                allowed: "finite",
            });
        }
        let saved = self.stop;
        self.stop = t_end.max(self.t);
        let out = loop {
            match self.step_with(observer) {
                Ok(StepOutcome::Reached(t)) => break Ok(Stop::Reached(t)),
                Ok(StepOutcome::Stopped(t)) => break Ok(Stop::Observer(t)),
                Ok(StepOutcome::Stepped(_) | StepOutcome::Sampled(_)) => {}
                Err(e) => break Err(e),
            }
        };
        self.stop = saved;
        out
    }

    /// Make [`Simulator::step`] land on `t` and report [`StepOutcome::Reached`] there
    /// (`None`: step on without end, the state after a reset).
    pub fn set_stop_time(&mut self, t: Option<f64>) {
        self.stop = t.unwrap_or(f64::INFINITY);
    }

    /// Run from the initial coordinates `q0` and velocities `v0` for `opt.duration`,
    /// recording every sample: [`Simulator::reset`], then [`Simulator::advance_with`] a
    /// [`Recorder`]. The last sample is the last grid point not after the duration.
    /// At most [`RECORD_LIMIT`] samples are kept: a longer run keeps its latest ones
    /// ([`Trajectory::dropped`] counts the others), so its memory is bounded.
    pub fn run(
        &mut self,
        q0: &[f64],
        v0: &[f64],
        opt: &SimOptions,
    ) -> Result<Trajectory, SimError> {
        check_opt(
            "duration_s",
            opt.duration,
            opt.duration > 0.0 && opt.duration.is_finite(),
            "> 0",
        )?;
        self.reset(q0, v0, opt)?;
        let period = self.sys.gait.period();
        let dt_out = self.dt_out;
        let n_out = (opt.duration / dt_out + 1e-9).floor() as usize;
        if n_out == 0 {
            return Err(SimError::BadOption {
                field: "duration_s",
                value: opt.duration,
                allowed: "at least one sample interval (period / samples_per_cycle)",
            });
        }
        let mut rec = Recorder::new(
            period,
            opt.samples_per_cycle,
            self.sys.dynamics.model().bodies.len(),
            (n_out + 1).min(RECORD_LIMIT),
            opt.duration - opt.shape_cycles * period - 1e-9,
        )
        .with_limit(RECORD_LIMIT);
        self.advance_with((n_out as f64) * dt_out, &mut rec)?;
        Ok(rec.finish(self.stats()))
    }

    /// Body outline for drawing at the last evaluation: head mass centre, joint origins, fin
    /// tip.
    pub fn shape_points(&self) -> Vec<V2> {
        self.view().shape_points()
    }

    /// Whether the head is clamped.
    pub fn clamped(&self) -> bool {
        self.sys.dynamics.model().base == BaseMode::Clamped
    }
}

/// Call `extra`, then every registered observer, at a sample: `Sampled` at its time, or
/// `Stopped` when any of them asks to stop.
fn notify(
    extra: &mut dyn Observer,
    observers: &mut [Box<dyn Observer + Send>],
    view: &Observation<'_>,
) -> StepOutcome {
    let mut flow = extra.observe(view);
    for o in observers {
        if o.observe(view) == Flow::Stop {
            flow = Flow::Stop;
        }
    }
    match flow {
        Flow::Continue => StepOutcome::Sampled(view.t),
        Flow::Stop => StepOutcome::Stopped(view.t),
    }
}

fn check_opt(
    field: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), SimError> {
    if ok {
        Ok(())
    } else {
        Err(SimError::BadOption {
            field,
            value,
            allowed,
        })
    }
}

impl Gait for Box<dyn Gait> {
    fn channels(&self) -> usize {
        (**self).channels()
    }
    fn states(&self) -> usize {
        (**self).states()
    }
    fn init(&self, s: &mut [f64]) {
        (**self).init(s)
    }
    fn derivative(&self, t: f64, s: &[f64], d: &mut [f64]) {
        (**self).derivative(t, s, d)
    }
    fn commands(&self, t: f64, s: &[f64], out: &mut [JointCommand]) {
        (**self).commands(t, s, out)
    }
    fn period(&self) -> f64 {
        (**self).period()
    }
    fn evaluate(&self, t: f64, s: &[f64], out: &mut [JointCommand], d: &mut [f64]) {
        (**self).evaluate(t, s, out, d)
    }
    fn steer(&mut self, t: f64, c: &Command) -> Result<(), SteerError> {
        (**self).steer(t, c)
    }
}
