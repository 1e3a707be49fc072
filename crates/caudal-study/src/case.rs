//! One simulation case: a robot file, gait settings and run options in; summary and
//! trajectory out.

use caudal_core::{summarize, MetricInputs, Simulator, Summary, Trajectory};
use caudal_robots::spec::JointModel;
use caudal_robots::{
    build, BuildOptions, FishFile, GaitSpec, Robot, RobotError, RobotFile, RobotModel,
    StaticPowerProbe,
};

pub use crate::error::StudyError;

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Gait.
    pub gait: GaitSpec,
    /// Clamp the head (thrust test).
    pub thrust_test: bool,
    /// Current, m/s (None: the file's).
    pub current_m_s: Option<f64>,
    /// Joint model (None: the file's).
    pub joint_model: Option<JointModel>,
    /// Duration, s (None: the file's).
    pub duration_s: Option<f64>,
    /// Relative tolerance (None: the file's).
    pub rtol: Option<f64>,
    /// Absolute tolerance (None: the file's); not changed by `rtol`.
    pub atol: Option<f64>,
    /// Samples per period (None: the file's).
    pub samples_per_cycle: Option<usize>,
}

impl Case {
    /// A case with the given gait and everything else from the file.
    pub fn with_gait(gait: GaitSpec) -> Self {
        Self {
            gait,
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
            duration_s: None,
            rtol: None,
            atol: None,
            samples_per_cycle: None,
        }
    }
}

/// Most beat cycles a case may be asked to swim (`duration_cycles`).
pub const MAX_CYCLES: f64 = 100_000.0;

/// The duration of `cycles` beat periods at `frequency_hz`: `cycles / f`, s. A fixed number of
/// cycles instead of fixed seconds gives every frequency the same number of beats to reach its
/// steady swim (12 s hold 12 beats at 1 Hz but 48 at 4 Hz). `field` names the setting in errors;
/// `cycles` must lie in `[2, MAX_CYCLES]` (a steady summary needs whole beats) and `f` be
/// positive and finite.
pub fn cycles_duration(field: &str, cycles: f64, frequency_hz: f64) -> Result<f64, StudyError> {
    if !(cycles.is_finite() && (2.0..=MAX_CYCLES).contains(&cycles)) {
        return Err(StudyError::field(
            field,
            cycles,
            format!("2 ≤ {field} ≤ {MAX_CYCLES} beat cycles"),
        ));
    }
    if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
        return Err(StudyError::field(
            "frequency_hz",
            frequency_hz,
            format!("a positive beat frequency (needed to turn {field} into seconds)"),
        ));
    }
    Ok(cycles / frequency_hz)
}

/// Results of one case.
#[derive(Clone, Debug)]
pub struct CaseOutput {
    /// Metrics.
    pub summary: Summary,
    /// Sampled trajectory.
    pub trajectory: Trajectory,
    /// Warnings from building the model and from its summary ([`caudal_core::Summary::warnings`]).
    pub warnings: Vec<String>,
    /// Robot mass, kg.
    pub mass: f64,
    /// Body length, m.
    pub body_length: f64,
    /// Names of the bodies (columns of joint angles).
    pub body_names: Vec<String>,
    /// Half the head's length (drawing), m.
    pub head_half_length: f64,
}

/// Run one case of a chain robot (the tadpole).
pub fn run_case(file: &RobotFile, case: &Case) -> Result<CaseOutput, StudyError> {
    let m = build(file, &options(case))?;
    run_model(m, case, 0.5 * file.head.length_m, None)
}

/// Run one case of any robot; the case's gait replaces the file's.
pub fn run_robot(robot: &Robot, case: &Case) -> Result<CaseOutput, StudyError> {
    let m = robot.build(&options(case))?;
    // The stiffness fish's `[power]` may take the plate's inertia out of the servo power.
    let probe = robot.get::<FishFile>().and_then(|f| f.power_probe(&m));
    run_model(m, case, 0.5 * robot.head_length(), probe)
}

/// The build options of a case.
pub(crate) fn options(case: &Case) -> BuildOptions {
    BuildOptions {
        gait: case.gait.clone(),
        thrust_test: case.thrust_test,
        current_m_s: case.current_m_s,
        joint_model: case.joint_model,
    }
}

/// The model's simulation settings with the case's tolerances and sampling.
pub(crate) fn sim_options(
    model_sim: &caudal_core::SimOptions,
    case: &Case,
) -> caudal_core::SimOptions {
    let mut opt = model_sim.clone();
    if let Some(r) = case.rtol {
        opt.rtol = r;
    }
    if let Some(a) = case.atol {
        opt.atol = a;
    }
    if let Some(s) = case.samples_per_cycle {
        opt.samples_per_cycle = s;
    }
    opt
}

fn run_model(
    m: RobotModel,
    case: &Case,
    head_half_length: f64,
    probe: Option<StaticPowerProbe>,
) -> Result<CaseOutput, StudyError> {
    let mut opt = sim_options(&m.sim, case);
    if let Some(d) = case.duration_s {
        opt.duration = d;
    }
    let period = 1.0 / case.gait.frequency_hz;
    // A run shorter than the periods a steady summary needs still reports what it averaged,
    // flagged not steady; only one without two whole cycles is refused (below).
    let periods = caudal_core::metrics::min_periods(case.thrust_test);
    let inputs = MetricInputs {
        mass: m.mass,
        gravity: m.gravity,
        body_length: m.body_length,
        clamped: case.thrust_test,
    };
    let body_names = m
        .dynamics
        .model()
        .bodies
        .iter()
        .map(|b| b.name.clone())
        .collect();
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).map_err(RobotError::from)?;
    if let Some(p) = &probe {
        sim.add_observer(p.observer());
    }
    let mut trajectory = sim.run(&m.q0, &m.v0, &opt)?;
    if let Some(p) = &probe {
        p.apply(&mut trajectory);
    }
    let summary = summarize(&trajectory, &inputs).ok_or(StudyError::TooShort {
        duration: opt.duration,
        period,
        periods,
    })?;
    let mut warnings = m.warnings;
    warnings.extend(summary.warnings());
    if trajectory.dropped > 0 {
        warnings.push(format!(
            "a long run: to bound memory only its last {:.1} s ({} samples) are kept, in the time series and for the summary",
            trajectory.t.last().copied().unwrap_or(0.0) - trajectory.t.first().copied().unwrap_or(0.0),
            trajectory.t.len()
        ));
    }
    Ok(CaseOutput {
        summary,
        trajectory,
        warnings,
        mass: m.mass,
        body_length: m.body_length,
        body_names,
        head_half_length,
    })
}
