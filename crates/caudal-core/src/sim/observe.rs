//! What a simulation shows of itself: an [`Observation`] of the state at a sample (or at any
//! time between steps through [`super::Simulator::observation`]), the [`Observer`] trait
//! called at every sample, and the [`Recorder`] that fills a [`Trajectory`] — what
//! [`super::Simulator::run`] returns.

use super::{powers, Actuator, Shape, SolverStats, Trajectory, N_QUAD, Q_ELEC, Q_FX, Q_FY, Q_MECH};
use crate::linalg::{rot_t, sub, V2};
use crate::multibody::{BodyState, Dynamics, JointCommand};

/// Whether to go on after a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Continue.
    Continue,
    /// Stop after this sample (early stop).
    Stop,
}

/// Called at every sample.
pub trait Observer {
    /// Look at the state at a sample; return [`Flow::Stop`] to stop the run there.
    fn observe(&mut self, o: &Observation<'_>) -> Flow;
}

impl<F: FnMut(&Observation<'_>) -> Flow> Observer for F {
    fn observe(&mut self, o: &Observation<'_>) -> Flow {
        self(o)
    }
}

/// An observer that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _: &Observation<'_>) -> Flow {
        Flow::Continue
    }
}

/// The state of a simulation at one instant, with the model evaluated there (SI units,
/// angles in radians, world frame unless said otherwise).
pub struct Observation<'a> {
    pub(super) t: f64,
    pub(super) y: &'a [f64],
    pub(super) nd: usize,
    pub(super) ng: usize,
    pub(super) dynamics: &'a Dynamics,
    pub(super) actuators: &'a [Actuator],
    pub(super) cmd: &'a [JointCommand],
    pub(super) tip_body: usize,
}

impl Observation<'_> {
    /// Time, s.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Head mass-centre position and yaw `[x, y, ψ]` (m, m, rad).
    pub fn head_pose(&self) -> [f64; 3] {
        let h = &self.dynamics.body_states()[0];
        [h.r[0], h.r[1], h.angle]
    }
    /// Head velocity in its own axes `[u, v, r]`: forward, lateral (m/s) and yaw rate (rad/s).
    pub fn head_velocity(&self) -> [f64; 3] {
        let h = &self.dynamics.body_states()[0];
        let rel = rot_t(h.c, h.s, h.rd);
        [rel[0], rel[1], h.omega]
    }
    /// Head mass-centre velocity in the world frame, m/s.
    pub fn head_velocity_world(&self) -> V2 {
        self.dynamics.body_states()[0].rd
    }
    /// Kinematic state of every body (head first); `theta`, `theta_d` are joint angle and rate.
    pub fn bodies(&self) -> &[BodyState] {
        self.dynamics.body_states()
    }
    /// Joint angle of body `b` relative to its parent, rad (0 for the head).
    pub fn joint_angle(&self, b: usize) -> f64 {
        self.dynamics.body_states()[b].theta
    }
    /// Joint rate of body `b`, rad/s.
    pub fn joint_rate(&self, b: usize) -> f64 {
        self.dynamics.body_states()[b].theta_d
    }
    /// Torque the joint of body `b` applies to it, N·m (per body; the head's is 0).
    pub fn joint_torques(&self) -> &[f64] {
        self.dynamics.joint_torques()
    }
    /// Commands of the gait's channels now (angle, rate, acceleration).
    pub fn commands(&self) -> &[JointCommand] {
        self.cmd
    }
    /// Generalised coordinates `q`.
    pub fn q(&self) -> &[f64] {
        &self.y[..self.nd]
    }
    /// Generalised velocities `q̇`.
    pub fn v(&self) -> &[f64] {
        &self.y[self.nd..2 * self.nd]
    }
    /// The gait's internal state.
    pub fn gait_state(&self) -> &[f64] {
        &self.y[2 * self.nd..2 * self.nd + self.ng]
    }
    fn quad(&self, k: usize) -> f64 {
        self.y[2 * self.nd + self.ng + k]
    }
    /// Instantaneous actuator power Σ|Mᵢ θ̇ᵢ| (eq. 3.26), W.
    pub fn power(&self) -> f64 {
        powers(self.dynamics, self.actuators, self.cmd).0
    }
    /// Instantaneous electrical power of the servos, W.
    pub fn electrical_power(&self) -> f64 {
        powers(self.dynamics, self.actuators, self.cmd).1
    }
    /// Actuator work since the reset, J (∫ of [`Observation::power`]).
    pub fn work(&self) -> f64 {
        self.quad(Q_MECH)
    }
    /// Electrical energy since the reset, J.
    pub fn electrical_energy(&self) -> f64 {
        self.quad(Q_ELEC)
    }
    /// Mean actuator power since the reset, W (0 at the start).
    pub fn mean_power(&self) -> f64 {
        if self.t > 0.0 {
            self.work() / self.t
        } else {
            0.0
        }
    }
    /// Impulse of the rig's reaction on the head since the reset (world), N·s.
    pub fn reaction_impulse(&self) -> V2 {
        [self.quad(Q_FX), self.quad(Q_FY)]
    }
    /// Rig reaction along the head axis (thrust; zero when the head floats), N.
    pub fn thrust(&self) -> f64 {
        let h = &self.dynamics.body_states()[0];
        let fc = self.dynamics.clamp_force();
        -(h.c * fc[0] + h.s * fc[1])
    }
    /// Fin-tip lateral offset in the head frame, m.
    pub fn tip_lateral(&self) -> f64 {
        let d = self.dynamics;
        let h = &d.body_states()[0];
        let tip = d.point(self.tip_body, d.model().bodies[self.tip_body].tip);
        rot_t(h.c, h.s, sub(tip, h.r))[1]
    }
    /// Body outline: head mass centre, joint origins from head to fin, fin tip (world), m.
    pub fn shape_points(&self) -> Vec<V2> {
        let mut pts = Vec::with_capacity(self.dynamics.body_states().len() + 1);
        self.shape_into(&mut pts);
        pts
    }
    /// [`Observation::shape_points`] into a buffer the caller keeps (no allocation once it
    /// has grown).
    pub fn shape_into(&self, pts: &mut Vec<V2>) {
        let d = self.dynamics;
        let st = d.body_states();
        pts.clear();
        pts.push(st[0].r);
        for s in st.iter().skip(1) {
            pts.push(s.p);
        }
        let tb = self.tip_body;
        pts.push(d.point(tb, d.model().bodies[tb].tip));
    }
    /// Kinetic energy (rigid and added mass), J.
    pub fn kinetic_energy(&self) -> f64 {
        self.dynamics.kinetic_energy()
    }
    /// The dynamics, evaluated at this instant.
    pub fn dynamics(&self) -> &Dynamics {
        self.dynamics
    }
}

/// The observer that records every sample into a [`Trajectory`] (and body shapes from a
/// given time on).
#[derive(Clone, Debug)]
pub struct Recorder {
    traj: Trajectory,
    shapes_from: f64,
    limit: usize,
}

/// Most samples a [`Recorder`] made by [`Simulator::run`](super::Simulator::run) keeps: 2¹⁸
/// (about 100 MB for a tadpole, 6,500 beat cycles at 40 samples a cycle). A longer run keeps
/// its latest samples (at least half the limit), which are what the summary's steady window
/// needs, so memory stays bounded whatever the duration.
pub const RECORD_LIMIT: usize = 1 << 18;

impl Recorder {
    /// A recorder for a gait of `period` sampled `samples_per_cycle` times a period, for a
    /// model of `bodies` bodies, with room for `capacity` samples; shapes are kept from time
    /// `shapes_from` on.
    pub fn new(
        period: f64,
        samples_per_cycle: usize,
        bodies: usize,
        capacity: usize,
        shapes_from: f64,
    ) -> Self {
        Self {
            traj: Trajectory {
                period,
                samples_per_cycle,
                joint_angle: vec![Vec::with_capacity(capacity); bodies],
                joint_torque: vec![Vec::with_capacity(capacity); bodies],
                ..Default::default()
            },
            shapes_from,
            limit: usize::MAX,
        }
    }

    /// Keep at most `limit` samples (at least 2): when full, the older half is dropped and
    /// counted in [`Trajectory::dropped`].
    pub fn with_limit(mut self, limit: usize) -> Self {
        self.limit = limit.max(2);
        self
    }

    fn drop_oldest(&mut self, n: usize) {
        let tr = &mut self.traj;
        for c in [
            &mut tr.t,
            &mut tr.x,
            &mut tr.y,
            &mut tr.yaw,
            &mut tr.u,
            &mut tr.v,
            &mut tr.yaw_rate,
            &mut tr.power,
            &mut tr.electrical_power,
            &mut tr.thrust,
            &mut tr.tip_lateral,
            &mut tr.kinetic_energy,
        ] {
            c.drain(..n);
        }
        for c in tr.joint_angle.iter_mut().chain(tr.joint_torque.iter_mut()) {
            c.drain(..n);
        }
        tr.quad.drain(..n);
        tr.dropped += n;
    }
    /// The samples so far.
    pub fn trajectory(&self) -> &Trajectory {
        &self.traj
    }
    /// The trajectory, with the solver statistics of the run.
    pub fn finish(mut self, stats: SolverStats) -> Trajectory {
        self.traj.stats = stats;
        self.traj
    }
}

impl Observer for Recorder {
    fn observe(&mut self, o: &Observation<'_>) -> Flow {
        let traj = &mut self.traj;
        let t = o.t;
        let st = o.dynamics.body_states();
        let head = st[0];
        let rel = rot_t(head.c, head.s, head.rd);
        traj.t.push(t);
        traj.x.push(head.r[0]);
        traj.y.push(head.r[1]);
        traj.yaw.push(head.angle);
        traj.u.push(rel[0]);
        traj.v.push(rel[1]);
        traj.yaw_rate.push(head.omega);
        let (pm, pe) = powers(o.dynamics, o.actuators, o.cmd);
        traj.power.push(pm);
        traj.electrical_power.push(pe);
        traj.thrust.push(o.thrust());
        traj.tip_lateral.push(o.tip_lateral());
        traj.kinetic_energy
            .push(o.dynamics.relative_kinetic_energy());
        let tq = o.dynamics.joint_torques();
        for (b, s) in st.iter().enumerate() {
            traj.joint_angle[b].push(s.theta);
            traj.joint_torque[b].push(tq[b]);
        }
        let mut qd = [0.0; N_QUAD];
        let base = 2 * o.nd + o.ng;
        qd.copy_from_slice(&o.y[base..base + N_QUAD]);
        traj.quad.push(qd);
        if t >= self.shapes_from {
            traj.shapes.push(Shape {
                t,
                points: o.shape_points(),
            });
        }
        if self.traj.t.len() >= self.limit {
            self.drop_oldest(self.limit / 2);
        }
        Flow::Continue
    }
}
