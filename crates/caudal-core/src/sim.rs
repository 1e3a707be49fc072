//! The simulator: a [`Dynamics`] driven by a [`Gait`], integrated with an adaptive
//! linearly-implicit Rosenbrock-W method, sampled on a uniform grid into a [`Trajectory`].
//!
//! # Integrator
//! The fin's torsional springs with stiffness-proportional damping (eqs. 3.19–3.20) give a
//! fast, heavily damped mode (rate ≈ c k / I of a light segment, 10⁴–10⁵ s⁻¹) next to the
//! 1–2 Hz swimming motion: explicit methods would need steps of ~10 µs. We use ROS2 (Verwer et
//! al. 1999), a two-stage, second-order, L-stable Rosenbrock-W method: order 2 holds for any
//! approximation `W` of the Jacobian, so `W` keeps only the stiff part — spring and servo
//! stiffness `K`, damping `C` and the drag damping — and each stage costs one factorisation
//! of the SPD matrix `M + γh C + γ²h² K`. An embedded first-order solution gives the error
//! estimate for step-size control; steps are clipped to hit every sample time.
//!
//! State vector: `[q, q̇, gait state, quadratures]`, where the quadratures integrate actuator
//! work `∫ Σ |Mᵢ θ̇ᵢ| dt` (eq. 3.26), electrical energy and the rig's reaction impulse.

use crate::actuator::Servo;
use crate::gait::Gait;
use crate::linalg::{rot_t, sub, V2};
use crate::mechanism::FiveBar;
use crate::multibody::{BaseMode, Dynamics, JointCommand};

/// Quadrature slots.
const Q_MECH: usize = 0;
const Q_ELEC: usize = 1;
const Q_FX: usize = 2;
const Q_FY: usize = 3;
const N_QUAD: usize = 4;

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
    /// Largest step, s (`None`: one sample interval).
    pub max_step: Option<f64>,
    /// Keep body-shape snapshots for the last this-many periods.
    pub shape_cycles: f64,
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
    /// Quadratures at each sample: actuator work, electrical energy, reaction impulse x, y.
    pub quad: Vec<[f64; N_QUAD]>,
    /// Body shapes over the last period(s): head mass centre, joints, fin tip.
    pub shapes: Vec<Shape>,
    /// Solver statistics.
    pub stats: SolverStats,
}

/// A model, a gait and their integrator workspace; built once, run many times.
pub struct Simulator<G: Gait> {
    dynamics: Dynamics,
    gait: G,
    actuators: Vec<Actuator>,
    /// Body whose tip is the fin tip.
    tip_body: usize,
    nd: usize,
    ng: usize,
    cmd: Vec<JointCommand>,
    // Integrator workspace.
    y: Vec<f64>,
    y2: Vec<f64>,
    /// Stage increments (transformed variables), one per stage.
    u: Vec<Vec<f64>>,
    /// Scratch for a stage solve / the error estimate.
    w: Vec<f64>,
    f: Vec<f64>,
    tab: Tableau,

    m_n: Vec<f64>,
    tmp: Vec<f64>,
    qdd: Vec<f64>,
    stats: SolverStats,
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
        Ok(Self {
            cmd: vec![JointCommand::default(); gait.channels()],
            tip_body,
            dynamics,
            gait,
            actuators,
            nd,
            ng,
            y: vec![0.0; n],
            y2: vec![0.0; n],
            u: vec![vec![0.0; n]; Tableau::ros34pw2().stages],
            w: vec![0.0; n],
            f: vec![0.0; n],
            tab: Tableau::ros34pw2(),

            m_n: vec![0.0; nd * nd],
            tmp: vec![0.0; nd],
            qdd: vec![0.0; nd],
            stats: SolverStats::default(),
        })
    }

    /// The dynamics (model, last kinematics).
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }
    /// Mutable dynamics (e.g. to change the current between runs).
    pub fn dynamics_mut(&mut self) -> &mut Dynamics {
        &mut self.dynamics
    }
    /// The gait.
    pub fn gait(&self) -> &G {
        &self.gait
    }

    /// Right-hand side at `(t, y)` into `self.f`; with `prepare = Some(γh)` also factorises
    /// the stage matrix at this state and keeps `M` for the stage solves.
    fn rhs(&mut self, t: f64, which: Which, prepare: Option<f64>) -> Result<(), SimError> {
        let nd = self.nd;
        let y = match which {
            Which::Y => &self.y,
            Which::Y2 => &self.y2,
        };
        let (q, rest) = y.split_at(nd);
        let (v, rest) = rest.split_at(nd);
        let gs = &rest[..self.ng];
        self.gait
            .evaluate(t, gs, &mut self.cmd, &mut self.f[2 * nd..2 * nd + self.ng]);
        self.dynamics.assemble(q, v, &self.cmd, prepare.is_some());
        if !self.dynamics.accelerations(&mut self.qdd) {
            return Err(SimError::Singular { time: t });
        }
        if let Some(gh) = prepare {
            self.m_n.copy_from_slice(self.dynamics.mass_matrix());
            if !self.dynamics.factor_implicit(gh, gh * gh, v, &self.qdd) {
                return Err(SimError::Singular { time: t });
            }
            self.stats.factorizations += 1;
        }
        self.dynamics.joint_loads(q, v, &self.qdd, &self.cmd);
        self.stats.rhs_evals += 1;
        let f = &mut self.f;
        f[..nd].copy_from_slice(v);
        f[nd..2 * nd].copy_from_slice(&self.qdd);
        let (pm, pe) = self.powers();
        let fc = self.dynamics.clamp_force();
        let o = 2 * nd + self.ng;
        let f = &mut self.f;
        f[o + Q_MECH] = pm;
        f[o + Q_ELEC] = pe;
        f[o + Q_FX] = -fc[0];
        f[o + Q_FY] = -fc[1];
        Ok(())
    }

    /// Actuator power Σ|Mᵢ θ̇ᵢ| (eq. 3.26) and electrical power at the last evaluation.
    fn powers(&self) -> (f64, f64) {
        let st = self.dynamics.body_states();
        let tq = self.dynamics.joint_torques();
        let mut pm = 0.0;
        let mut pe = 0.0;
        for a in &self.actuators {
            let (tau, w) = (tq[a.body], st[a.body].theta_d);
            match a.transmission {
                Transmission::Direct => {
                    pm += (tau * w).abs();
                    pe += a.servo.electrical_power(tau, w);
                }
                tr @ Transmission::Tether { tether, .. } => {
                    let tt = self.dynamics.model().tethers[tether];
                    let (cx, cy) = (self.cmd[tt.channels[0]], self.cmd[tt.channels[1]]);
                    let fw = self.dynamics.tether_force(tether);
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

    /// Solve `(I − γh W) k = r` in place (`r` in `kk`), with the stage matrix of this step.
    fn stage_solve(
        kk: &mut [f64],
        gh: f64,
        nd: usize,
        m_n: &[f64],
        tmp: &mut [f64],
        dynamics: &Dynamics,
    ) {
        // rhs_v = M_n r_v − γh K r_q.
        for i in 0..nd {
            let mut s = 0.0;
            for j in 0..nd {
                s += m_n[i * nd + j] * kk[nd + j];
            }
            tmp[i] = s - gh * dynamics.k_diag[i] * kk[i];
        }
        if dynamics.model().base == crate::multibody::BaseMode::Floating {
            for i in 0..nd {
                tmp[i] -= gh * dynamics.k_yaw[i] * kk[2];
            }
        }
        if dynamics.has_tethers() {
            for i in 0..nd {
                let mut s = 0.0;
                for j in 0..nd {
                    s += dynamics.k_tether[i * nd + j] * kk[j];
                }
                tmp[i] -= gh * s;
            }
        }
        dynamics.solve_factored(tmp);
        kk[nd..2 * nd].copy_from_slice(&tmp[..nd]);
        for i in 0..nd {
            kk[i] += gh * tmp[i];
        }
    }

    /// Coordinates and velocities at the end of the last run (to continue a run with other
    /// settings, e.g. the phases of the online stiffness-modulation test).
    pub fn final_state(&self) -> (&[f64], &[f64]) {
        let nd = self.nd;
        (&self.y[..nd], &self.y[nd..2 * nd])
    }

    /// Run from the initial coordinates `q0` and velocities `v0`.
    pub fn run(
        &mut self,
        q0: &[f64],
        v0: &[f64],
        opt: &SimOptions,
    ) -> Result<Trajectory, SimError> {
        let nd = self.nd;
        if q0.len() != nd || v0.len() != nd {
            return Err(SimError::BadInitialState {
                expected: nd,
                got: q0.len().min(v0.len()),
            });
        }
        check_opt(
            "duration_s",
            opt.duration,
            opt.duration > 0.0 && opt.duration.is_finite(),
            "> 0",
        )?;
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
        self.stats = SolverStats::default();
        self.y[..nd].copy_from_slice(q0);
        self.y[nd..2 * nd].copy_from_slice(v0);
        let ng = self.ng;
        self.gait.init(&mut self.y[2 * nd..2 * nd + ng]);
        for e in &mut self.y[2 * nd + ng..] {
            *e = 0.0;
        }
        let period = self.gait.period();
        let dt_out = period / opt.samples_per_cycle as f64;
        let n_out = (opt.duration / dt_out + 1e-9).floor() as usize;
        if n_out == 0 {
            return Err(SimError::BadOption {
                field: "duration_s",
                value: opt.duration,
                allowed: "at least one sample interval (period / samples_per_cycle)",
            });
        }
        let mut traj = Trajectory {
            period,
            samples_per_cycle: opt.samples_per_cycle,
            joint_angle: vec![Vec::with_capacity(n_out + 1); self.dynamics.model().bodies.len()],
            joint_torque: vec![Vec::with_capacity(n_out + 1); self.dynamics.model().bodies.len()],
            ..Default::default()
        };
        let shapes_from = opt.duration - opt.shape_cycles * period - 1e-9;
        let h_max = opt.max_step.unwrap_or(dt_out).min(dt_out);
        let mut h = (1e-3f64).min(h_max);
        let mut t = 0.0;
        let mut k_out = 0usize;
        let err_len = 2 * nd + ng;
        'outer: loop {
            let t_next = (k_out as f64) * dt_out;
            let at_sample = (t - t_next).abs() <= 1e-9 * dt_out.max(1.0) && k_out <= n_out;
            if t >= opt.duration - 1e-12 && !at_sample {
                break;
            }
            // Limit step to the next sample time.
            let target = if at_sample {
                ((k_out + 1) as f64) * dt_out
            } else {
                t_next
            };
            let h_try = h.min(target - t);
            let gh = self.tab.gamma * h_try;
            for st in 0..self.tab.stages {
                if st == 0 {
                    self.rhs(t, Which::Y, Some(gh))?;
                    if at_sample {
                        self.record(t, &mut traj, t >= shapes_from);
                        k_out += 1;
                        if k_out > n_out {
                            break 'outer;
                        }
                    }
                } else {
                    self.y2.copy_from_slice(&self.y);
                    for j in 0..st {
                        axpy(self.tab.a[st][j], &self.u[j], &mut self.y2);
                    }
                    self.rhs(t + self.tab.c[st] * h_try, Which::Y2, None)?;
                }
                // r = F + Σ (c_ij / h) u_j, then u_i = γh (I − γhW)⁻¹ r.
                let (done, rest) = self.u.split_at_mut(st);
                let ui = &mut rest[0];
                for (u, f) in ui.iter_mut().zip(&self.f) {
                    *u = gh * f;
                }
                for (j, uj) in done.iter().enumerate() {
                    axpy(gh * self.tab.cm[st][j] / h_try, uj, ui);
                }
                Self::stage_solve(ui, gh, nd, &self.m_n, &mut self.tmp, &self.dynamics);
            }
            // New state and embedded error estimate. A raw estimate within tolerance is
            // accepted as it is; otherwise it is filtered through the stage matrix
            // (Shampine), so that stiff, strongly damped fin modes do not dominate it.
            self.y2.copy_from_slice(&self.y);
            self.w.fill(0.0);
            for j in 0..self.tab.stages {
                axpy(self.tab.m[j], &self.u[j], &mut self.y2);
                axpy(self.tab.e[j], &self.u[j], &mut self.w);
            }
            let norm = |w: &[f64], y: &[f64], y2: &[f64]| {
                let mut e = 0.0;
                for i in 0..err_len {
                    let sc = opt.atol + opt.rtol * y2[i].abs().max(y[i].abs());
                    e += (w[i] / sc).powi(2);
                }
                // A model with nothing to integrate (every joint prescribed, head clamped) has
                // no error to estimate.
                (e / err_len.max(1) as f64).sqrt()
            };
            let mut err = norm(&self.w, &self.y, &self.y2);
            if err > 1.0 {
                Self::stage_solve(
                    &mut self.w,
                    gh,
                    nd,
                    &self.m_n,
                    &mut self.tmp,
                    &self.dynamics,
                );
                err = norm(&self.w, &self.y, &self.y2);
            }
            if !err.is_finite() {
                return Err(SimError::NonFinite { time: t });
            }
            let fac = (0.9 * err.max(1e-10).powf(-1.0 / 3.0)).clamp(0.2, 4.0);
            if err <= 1.0 {
                std::mem::swap(&mut self.y, &mut self.y2);
                t += h_try;
                if (target - t).abs() < 1e-12 * target.max(1.0) {
                    t = target;
                }
                self.stats.steps += 1;
                // A step clipped to a sample time does not shrink the controller's step.
                let proposed = h_try * fac;
                h = if h_try < h && fac >= 1.0 {
                    h.max(proposed)
                } else {
                    proposed
                }
                .min(h_max);
            } else {
                self.stats.rejected += 1;
                h = h_try * fac.min(0.9);
                if h < 1e-10 {
                    return Err(SimError::StepSizeTooSmall { time: t, step: h });
                }
            }
        }
        traj.stats = self.stats;
        Ok(traj)
    }

    /// Record one sample from the evaluation just made at `self.y`.
    fn record(&self, t: f64, traj: &mut Trajectory, shape: bool) {
        let nd = self.nd;
        let d = &self.dynamics;
        let st = d.body_states();
        let head = st[0];
        let rel = rot_t(head.c, head.s, head.rd);
        traj.t.push(t);
        traj.x.push(head.r[0]);
        traj.y.push(head.r[1]);
        traj.yaw.push(head.angle);
        traj.u.push(rel[0]);
        traj.v.push(rel[1]);
        traj.yaw_rate.push(head.omega);
        let (pm, pe) = self.powers();
        traj.power.push(pm);
        traj.electrical_power.push(pe);
        let fc = d.clamp_force();
        traj.thrust.push(-(head.c * fc[0] + head.s * fc[1]));
        let tipb = &d.model().bodies[self.tip_body];
        let tip = d.point(self.tip_body, tipb.tip);
        traj.tip_lateral
            .push(rot_t(head.c, head.s, sub(tip, head.r))[1]);
        let tq = d.joint_torques();
        for (b, s) in st.iter().enumerate() {
            traj.joint_angle[b].push(s.theta);
            traj.joint_torque[b].push(tq[b]);
        }
        let o = 2 * nd + self.ng;
        let mut qd = [0.0; N_QUAD];
        qd.copy_from_slice(&self.y[o..o + N_QUAD]);
        traj.quad.push(qd);
        if shape {
            traj.shapes.push(Shape {
                t,
                points: self.shape_points(),
            });
        }
    }

    /// Body outline for drawing: head mass centre, joint origins, fin tip.
    pub fn shape_points(&self) -> Vec<V2> {
        let d = &self.dynamics;
        let st = d.body_states();
        let mut pts = Vec::with_capacity(st.len() + 1);
        pts.push(st[0].r);
        for s in st.iter().skip(1) {
            pts.push(s.p);
        }
        let tb = self.tip_body;
        pts.push(d.point(tb, d.model().bodies[tb].tip));
        pts
    }

    /// Whether the head is clamped.
    pub fn clamped(&self) -> bool {
        self.dynamics.model().base == BaseMode::Clamped
    }
}

#[derive(Clone, Copy)]
enum Which {
    Y,
    Y2,
}
/// A Rosenbrock-W tableau in the transformed form of Hairer & Wanner (IV.7.25):
/// `(1/(γh) − W) uᵢ = F(t + cᵢh, y + Σ aᵢⱼ uⱼ) + Σ (cᵢⱼ/h) uⱼ`, `y₁ = y + Σ mᵢ uᵢ`.
#[derive(Clone, Debug)]
struct Tableau {
    stages: usize,
    gamma: f64,
    a: [[f64; 4]; 4],
    cm: [[f64; 4]; 4],
    c: [f64; 4],
    m: [f64; 4],
    /// Error weights `m − m̂`.
    e: [f64; 4],
}

impl Tableau {
    /// ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 for any W, embedded order 2,
    /// L-stable and stiffly accurate.
    fn ros34pw2() -> Self {
        let g = 4.358_665_215_084_59e-1;
        let alpha = [
            [0.0, 0.0, 0.0, 0.0],
            [8.717_330_430_169_18e-1, 0.0, 0.0, 0.0],
            [
                8.445_706_001_536_942e-1,
                -1.129_906_423_648_418_5e-1,
                0.0,
                0.0,
            ],
            [0.0, 0.0, 1.0, 0.0],
        ];
        let gam = [
            [g, 0.0, 0.0, 0.0],
            [-8.717_330_430_169_18e-1, g, 0.0, 0.0],
            [-9.033_805_701_304_408e-1, 5.418_067_238_809_533e-2, g, 0.0],
            [
                2.421_238_070_609_535e-1,
                -1.223_250_583_904_514_7,
                5.452_602_553_351_021e-1,
                g,
            ],
        ];
        let b = [
            2.421_238_070_609_535e-1,
            -1.223_250_583_904_514_7,
            1.545_260_255_335_102,
            4.358_665_215_084_59e-1,
        ];
        let bhat = [
            3.781_090_314_581_937e-1,
            -9.604_229_221_242_318e-2,
            0.5,
            2.179_332_607_542_295e-1,
        ];
        Self::from_standard(4, g, alpha, gam, b, bhat)
    }

    /// Transform `(α, Γ, b, b̂)` into `(a, c, m, m − m̂)`.
    fn from_standard(
        s: usize,
        gamma: f64,
        alpha: [[f64; 4]; 4],
        gam: [[f64; 4]; 4],
        b: [f64; 4],
        bhat: [f64; 4],
    ) -> Self {
        // Inverse of the lower-triangular Γ by forward substitution.
        let mut gi = [[0.0; 4]; 4];
        for col in 0..s {
            for i in 0..s {
                let mut v = if i == col { 1.0 } else { 0.0 };
                for k in 0..i {
                    v -= gam[i][k] * gi[k][col];
                }
                gi[i][col] = v / gam[i][i];
            }
        }
        let mut a = [[0.0; 4]; 4];
        let mut cm = [[0.0; 4]; 4];
        let mut c = [0.0; 4];
        for i in 0..s {
            c[i] = alpha[i].iter().sum();
            for j in 0..s {
                a[i][j] = (0..s).map(|k| alpha[i][k] * gi[k][j]).sum();
                cm[i][j] = if i == j { 1.0 / gamma } else { 0.0 } - gi[i][j];
            }
        }
        let mut m = [0.0; 4];
        let mut e = [0.0; 4];
        for j in 0..s {
            m[j] = (0..s).map(|i| b[i] * gi[i][j]).sum();
            e[j] = m[j] - (0..s).map(|i| bhat[i] * gi[i][j]).sum::<f64>();
        }
        Self {
            stages: s,
            gamma,
            a,
            cm,
            c,
            m,
            e,
        }
    }
}

/// `y += a x`.
#[inline]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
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
}
