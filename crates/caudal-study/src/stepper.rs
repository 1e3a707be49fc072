//! A robot's engine stepped and steered from outside (issue 16: `robot.simulator()` in
//! Python and the Gymnasium environments): built once from a robot file and a [`Case`],
//! advanced by any time step, steered between steps with the gait's [`Command`]s, and read
//! as a [`SensorState`] — what the robot's own sensors could give (IMU yaw and rate, the
//! actuated joints' angles, rates and servo currents) beside the twin's true velocity.
//!
//! The stiffness fish's free spring length `L_s` (chapter 4) is a property of its model
//! (`K_s = E I / L_s`, eqs. 4.14–4.16), not of its gait: [`Stepper::set_free_length`] asks for
//! a new one, and the model is rebuilt at the next beat-period boundary (the slider moves
//! between strokes, Fig. 4.21; at the boundary the stroke is at phase 0, so the rebuilt gait
//! continues it exactly) with the state `[x, y, ψ₀, θ₂]` and its rates carried over, as
//! [`crate::modulation::run_protocol`] does between phases. Time, work and electrical energy
//! run on across rebuilds.

use crate::case::{options, sim_options, Case};
use crate::error::StudyError;
use caudal_core::{Actuator, Command, Gait, Observation, Simulator, Transmission};
use caudal_robots::{FishFile, GaitSpec, Robot, RobotError};

/// What the sensors (and the twin) read at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorState {
    /// Time since the start, s.
    pub t_s: f64,
    /// Head mass-centre position, m (the twin's truth; a pool robot has no such sensor).
    pub x_m: f64,
    /// Head mass-centre position, m.
    pub y_m: f64,
    /// Head yaw ψ, rad (IMU).
    pub yaw_rad: f64,
    /// Yaw rate, rad/s (IMU gyro).
    pub yaw_rate_rad_s: f64,
    /// Forward speed in the head's axes, m/s (the twin's truth).
    pub forward_speed_m_s: f64,
    /// Lateral speed in the head's axes, m/s (the twin's truth).
    pub lateral_speed_m_s: f64,
    /// Angle of each actuated joint, rad (servo encoders).
    pub joint_angle_rad: Vec<f64>,
    /// Rate of each actuated joint, rad/s.
    pub joint_rate_rad_s: Vec<f64>,
    /// Torque on each actuated joint, N·m.
    pub joint_torque_n_m: Vec<f64>,
    /// Current of each servo, A (`τ_motor / k_t`; two per five-bar joint; NaN where the
    /// mechanism cannot reach, or for a tether drive).
    pub servo_current_a: Vec<f64>,
    /// Instantaneous actuator power (eq. 3.26), W.
    pub power_w: f64,
    /// Actuator work since the start, J.
    pub work_j: f64,
    /// Electrical energy of the servos since the start, J.
    pub electrical_energy_j: f64,
    /// The stiffness fish's free spring length now, m (`None` for other robots).
    pub free_length_m: Option<f64>,
}

/// A steppable robot: see the module docs.
pub struct Stepper {
    robot: Robot,
    case: Case,
    sim: Simulator<Box<dyn Gait>>,
    /// Names of the actuated joints' bodies.
    joints: Vec<String>,
    /// The actuated joints (the engine's, kept to read the sensors).
    actuators: Vec<Actuator>,
    mass: f64,
    body_length: f64,
    /// Time, work and electrical energy of the models before the current one.
    base: [f64; 3],
    /// The stiffness fish's free length now and the one asked for.
    free_length: Option<f64>,
    pending_free_length: Option<f64>,
    /// The gait as steered (a rebuild starts from it).
    gait_now: GaitSpec,
    /// Stroke phase (in cycles) `p_ref` at local time `t_ref`: `p(t) = p_ref + f (t − t_ref)`.
    phase_ref: (f64, f64),
}

impl std::fmt::Debug for Stepper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stepper")
            .field("robot", &self.robot.name())
            .field("t_s", &self.time())
            .finish()
    }
}

impl Stepper {
    /// Build the robot's engine for `case` (its gait, current, joint model and tolerances;
    /// `duration_s` is not used: the caller advances as far as it likes) at the start state.
    pub fn new(robot: &Robot, case: &Case) -> Result<Self, StudyError> {
        let free_length = robot.get::<FishFile>().map(|f| f.spring.free_length_m);
        let m = robot.build(&options(case))?;
        let opt = sim_options(&m.sim, case);
        let joints = m
            .actuators
            .iter()
            .map(|a| m.dynamics.model().bodies[a.body].name.clone())
            .collect();
        let actuators = m.actuators.clone();
        let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).map_err(RobotError::from)?;
        sim.reset(&m.q0, &m.v0, &opt)?;
        Ok(Self {
            actuators,
            robot: robot.clone(),
            case: case.clone(),
            sim,
            joints,
            mass: m.mass,
            body_length: m.body_length,
            base: [0.0; 3],
            free_length,
            pending_free_length: None,
            gait_now: case.gait.clone(),
            phase_ref: (0.0, 0.0),
        })
    }

    /// Back to the start state, with the case's gait and the robot file's free length.
    pub fn reset(&mut self) -> Result<(), StudyError> {
        *self = Self::new(&self.robot, &self.case)?;
        Ok(())
    }

    /// Time since the start, s.
    pub fn time(&self) -> f64 {
        self.base[0] + self.sim.time()
    }

    /// Robot mass, kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Body length, m.
    pub fn body_length(&self) -> f64 {
        self.body_length
    }

    /// Names of the actuated joints (their bodies), in the order of [`SensorState`]'s joints.
    pub fn joints(&self) -> &[String] {
        &self.joints
    }

    /// The beat period of the gait now, s.
    pub fn period(&self) -> f64 {
        self.sim.gait().period()
    }

    /// The free-length range of the stiffness fish's slider `(min, max)`, m.
    pub fn free_length_range(&self) -> Option<(f64, f64)> {
        self.robot
            .get::<FishFile>()
            .map(|f| (f.spring.min_free_length_m, f.spring.max_free_length_m))
    }

    /// Steer the gait (amplitude, frequency, phase lag, bias, joint targets), smoothly where
    /// the gait filters its inputs (the CPG of eq. 3.1). The message of a refused command
    /// names its field and range.
    pub fn steer(&mut self, command: &Command) -> Result<(), StudyError> {
        let t = self.sim.time();
        let phase = self.phase(t);
        self.sim
            .steer(command)
            .map_err(|e| StudyError::field(command.name(), "", e.to_string()))?;
        if let Command::Frequency(f) = command {
            // The gait carries its phase on (e.g. `Stroke::steer`); so does the record here.
            self.phase_ref = (t, phase);
            self.gait_now.frequency_hz = *f;
        }
        Ok(())
    }

    /// Stroke phase in cycles at local time `t`.
    fn phase(&self, t: f64) -> f64 {
        let (t_ref, p_ref) = self.phase_ref;
        p_ref + self.gait_now.frequency_hz * (t - t_ref)
    }

    /// The stiffness fish: move the slider to free length `ls` (m) at the next beat-period
    /// boundary (see the module docs).
    pub fn set_free_length(&mut self, ls: f64) -> Result<(), StudyError> {
        let Some((lo, hi)) = self.free_length_range() else {
            return Err(StudyError::field(
                "free_length_m",
                ls,
                "a stiffness-fish robot (kind = \"stiffness-fish\"): this robot has no slider",
            ));
        };
        if !(ls.is_finite() && (lo..=hi).contains(&ls)) {
            return Err(StudyError::field(
                "free_length_m",
                ls,
                format!("spring.min_free_length_m = {lo} ≤ free_length_m ≤ spring.max_free_length_m = {hi} (m)"),
            ));
        }
        self.pending_free_length = (Some(ls) != self.free_length).then_some(ls);
        Ok(())
    }

    /// Advance by `dt` seconds (landing on `time() + dt` exactly).
    pub fn advance(&mut self, dt: f64) -> Result<(), StudyError> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(StudyError::field("dt", dt, "a finite time step ≥ 0 s"));
        }
        let end = self.time() + dt;
        while let Some(ls) = self.pending_free_length {
            // The next stroke boundary: the first time at or after now of a whole phase.
            let now = self.sim.time();
            let (t_ref, p_ref) = self.phase_ref;
            let next = (self.phase(now) - 1e-9).floor() + 1.0;
            let boundary = (t_ref + (next - p_ref) / self.gait_now.frequency_hz).max(now);
            if self.base[0] + boundary > end + 1e-12 {
                break;
            }
            self.sim.advance_to(boundary)?;
            self.rebuild(ls)?;
        }
        self.sim
            .advance_to((end - self.base[0]).max(self.sim.time()))?;
        Ok(())
    }

    /// Rebuild the stiffness fish at free length `ls`, carrying the state over.
    fn rebuild(&mut self, ls: f64) -> Result<(), StudyError> {
        let Some(fish) = self.robot.get::<FishFile>() else {
            return Ok(());
        };
        let mut fish = fish.clone();
        fish.spring.free_length_m = ls;
        let robot = Robot::new(fish);
        let case = Case {
            gait: self.gait_now.clone(),
            ..self.case.clone()
        };
        let m = robot.build(&options(&case))?;
        let (q, v) = {
            let (q, v) = self.sim.final_state();
            (q.to_vec(), v.to_vec())
        };
        let obs = self.sim.observation()?;
        let carried = [obs.time(), obs.work(), obs.electrical_energy()];
        let opt = sim_options(&m.sim, &self.case);
        self.actuators = m.actuators.clone();
        let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).map_err(RobotError::from)?;
        sim.reset(&q, &v, &opt)?;
        for (b, c) in self.base.iter_mut().zip(carried) {
            *b += c;
        }
        self.sim = sim;
        self.free_length = Some(ls);
        self.pending_free_length = None;
        self.phase_ref = (0.0, 0.0);
        Ok(())
    }

    /// What the sensors and the twin read now.
    pub fn state(&mut self) -> Result<SensorState, StudyError> {
        let base = self.base;
        let free_length = self.free_length;
        let o = self.sim.observation()?;
        Ok(read(&o, &self.actuators, base, free_length))
    }

    /// The engine's solver statistics since the last rebuild.
    pub fn stats(&self) -> caudal_core::SolverStats {
        self.sim.stats()
    }
}

fn read(
    o: &Observation<'_>,
    actuators: &[Actuator],
    base: [f64; 3],
    free_length: Option<f64>,
) -> SensorState {
    let [x, y, yaw] = o.head_pose();
    let [u, v, r] = o.head_velocity();
    let tau = o.joint_torques();
    let mut s = SensorState {
        t_s: base[0] + o.time(),
        x_m: x,
        y_m: y,
        yaw_rad: yaw,
        yaw_rate_rad_s: r,
        forward_speed_m_s: u,
        lateral_speed_m_s: v,
        power_w: o.power(),
        work_j: base[1] + o.work(),
        electrical_energy_j: base[2] + o.electrical_energy(),
        free_length_m: free_length,
        ..SensorState::default()
    };
    for a in actuators {
        let (th, thd, t) = (o.joint_angle(a.body), o.joint_rate(a.body), tau[a.body]);
        s.joint_angle_rad.push(th);
        s.joint_rate_rad_s.push(thd);
        s.joint_torque_n_m.push(t);
        let kt = a.servo.torque_constant();
        match a.transmission {
            Transmission::Tether { .. } => s.servo_current_a.extend([f64::NAN; 2]),
            Transmission::Direct => s.servo_current_a.push(t / kt),
            Transmission::Slider { .. } => {
                let m = a.transmission.motors(th, thd, t);
                s.servo_current_a.extend(m.iter().map(|(tm, _)| tm / kt));
            }
        }
    }
    s
}
