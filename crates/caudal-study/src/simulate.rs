//! What `caudal simulate` computes, shared by the command line and the Python package
//! (issue 16): the flags checked and applied to the robot file's gait ([`prepare`]), and the
//! summary as one JSON object ([`summary_json`]) with exactly the keys of `simulate --json`.

use crate::{run_robot, Case, CaseOutput, StudyError};
use caudal_core::MetricValue;
use caudal_io::Table;
use caudal_robots::spec::JointModel;
use caudal_robots::{GaitKind, Robot};
use serde_json::{json, Value};
use std::time::Instant;

/// The overrides of one simulation, as the flags of `caudal simulate` (all optional: `None`
/// keeps the robot file's value).
#[derive(Clone, Debug, Default)]
pub struct SimulateOptions {
    /// Joint amplitude A, degrees.
    pub amplitude_deg: Option<f64>,
    /// Beat frequency f, Hz.
    pub frequency_hz: Option<f64>,
    /// Phase lag ξ between neighbouring joints, degrees.
    pub phase_lag_deg: Option<f64>,
    /// Tail bias B, degrees.
    pub bias_deg: Option<f64>,
    /// Simulated time, s.
    pub duration_s: Option<f64>,
    /// Uniform water current along the initial heading, m/s.
    pub current_m_s: Option<f64>,
    /// Clamp the head on the thrust rig.
    pub thrust_test: bool,
    /// Joints follow the servo model.
    pub servo_model: bool,
    /// Gait source: `cpg` or `wave`.
    pub gait: Option<String>,
    /// Bistable fish: `monostable` or `bistable`.
    pub mode: Option<String>,
    /// Bistable fish: γ of the monostable arc, m.
    pub gamma_m: Option<f64>,
    /// Bistable fish: precompression ΔL of the bistable path, m.
    pub delta_l_m: Option<f64>,
    /// Relative tolerance of the integrator.
    pub rtol: Option<f64>,
    /// Absolute tolerance of the integrator.
    pub atol: Option<f64>,
    /// Samples recorded per beat period.
    pub samples_per_cycle: Option<usize>,
}

/// A bad input to a simulation: the message names the flag and its allowed range.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SimulateInputError(pub String);

/// Check the options against the robot (`label` names it in messages, e.g. its path) and
/// build the case: the file's gait with the overrides applied.
pub fn prepare(file: &Robot, label: &str, a: &SimulateOptions) -> Result<Case, SimulateInputError> {
    let err = |s: String| Err(SimulateInputError(s));
    let mut gait = file.gait().clone();
    if gait.kind != GaitKind::Cpg
        && gait.kind != GaitKind::Wave
        && (a.phase_lag_deg.is_some() || a.gait.is_some())
    {
        return err(format!(
            "{label} is not driven by joint waves (gait.kind = {:?}): --phase-lag-deg and --gait do not apply",
            gait.kind
        ));
    }
    let spine_driven = matches!(gait.kind, GaitKind::Monostable | GaitKind::Bistable);
    if !spine_driven && (a.mode.is_some() || a.gamma_m.is_some() || a.delta_l_m.is_some()) {
        return err(format!(
            "{label} is not a bistable-fish robot (gait.kind = {:?}): --mode, --gamma-m and --delta-l-m do not apply",
            gait.kind
        ));
    }
    for (name, v, allowed) in [
        ("--gait", &a.gait, ["cpg", "wave"]),
        ("--mode", &a.mode, ["monostable", "bistable"]),
    ] {
        if let Some(v) = v {
            if !allowed.contains(&v.as_str()) {
                return err(format!("{name} = {v} is not one of {}", allowed.join(", ")));
            }
        }
    }
    // Flags that would be ignored are refused (issue 13, item 8).
    let final_kind = match a.mode.as_deref() {
        Some("bistable") => GaitKind::Bistable,
        Some(_) => GaitKind::Monostable,
        None => gait.kind,
    };
    if final_kind == GaitKind::Monostable && a.delta_l_m.is_some() {
        return err(
            "--delta-l-m sets the bistable path's precompression: it does not apply to the monostable mode (use --mode bistable, or drop it)".into(),
        );
    }
    if final_kind == GaitKind::Bistable && a.gamma_m.is_some() {
        return err(
            "--gamma-m sets the monostable arc: it does not apply to the bistable mode (use --mode monostable, or drop it)".into(),
        );
    }
    let final_wave = match a.gait.as_deref() {
        Some(g) => g == "wave",
        None => gait.kind == GaitKind::Wave,
    };
    if final_wave && a.phase_lag_deg.is_some() {
        return err(
            "--phase-lag-deg is the CPG's phase lag: the wave gait (eqs. 2.1–2.3) takes its body wave from the robot file, so it does not apply (use --gait cpg, or drop it)".into(),
        );
    }
    if let Some(m) = &a.mode {
        gait.kind = if m == "bistable" {
            GaitKind::Bistable
        } else {
            GaitKind::Monostable
        };
    }
    if let Some(v) = a.gamma_m {
        gait.gamma_m = v;
    }
    if let Some(v) = a.delta_l_m {
        gait.delta_l_m = v;
    }
    if let Some(v) = a.amplitude_deg {
        gait.amplitude_deg = v;
    }
    if let Some(v) = a.frequency_hz {
        gait.frequency_hz = v;
    }
    if let Some(v) = a.phase_lag_deg {
        gait.phase_lag_deg = v;
    }
    if let Some(v) = a.bias_deg {
        gait.bias_deg = v;
    }
    if let Some(g) = &a.gait {
        gait.kind = if g == "wave" {
            GaitKind::Wave
        } else {
            GaitKind::Cpg
        };
    }
    for (name, v, lo, hi) in [
        ("--duration-s", a.duration_s, 1e-3, 1e6),
        ("--current-m-s", a.current_m_s, -5.0, 5.0),
        ("--rtol", a.rtol, 1e-12, 0.1),
        ("--atol", a.atol, 1e-15, 1.0),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return err(format!(
                    "{name} = {v} is out of range: {lo} ≤ {name} ≤ {hi}"
                ));
            }
        }
    }
    if let Some(s) = a.samples_per_cycle {
        if !(4..=10_000).contains(&s) {
            return err(format!(
                "--samples-per-cycle = {s} is out of range: 4 ≤ --samples-per-cycle ≤ 10000"
            ));
        }
    }
    Ok(Case {
        gait,
        thrust_test: a.thrust_test,
        current_m_s: a.current_m_s,
        joint_model: a.servo_model.then_some(JointModel::Servo),
        duration_s: a.duration_s,
        rtol: a.rtol,
        atol: a.atol,
        samples_per_cycle: a.samples_per_cycle,
    })
}

/// A finished simulation: the case's output, its summary as JSON and the wall time.
pub struct Simulation {
    /// The engine's output (trajectory, metrics, warnings).
    pub output: CaseOutput,
    /// The summary, exactly the object `caudal simulate --json` prints.
    pub summary: Value,
}

/// Run the case built by [`prepare`] and build the summary (`robot_file` is shown as
/// `inputs.robot_file`).
pub fn simulate(file: &Robot, robot_file: &str, case: &Case) -> Result<Simulation, StudyError> {
    let t0 = Instant::now();
    let output = run_robot(file, case)?;
    let wall = t0.elapsed().as_secs_f64();
    let inputs = inputs_json(file, robot_file, case, &output);
    let summary = summary_json(&output, wall, inputs);
    Ok(Simulation { output, summary })
}

/// The `inputs` object of the summary: what was simulated.
pub fn inputs_json(file: &Robot, robot_file: &str, case: &Case, out: &CaseOutput) -> Value {
    let gait = &case.gait;
    json!({
        "robot": file.name(),
        "robot_file": robot_file,
        "gait": match gait.kind {
            GaitKind::Wave => "wave",
            GaitKind::Cpg => "cpg",
            GaitKind::Stroke => "stroke",
            GaitKind::Monostable => "monostable",
            GaitKind::Bistable => "bistable",
            GaitKind::Direct => "direct",
        },
        "amplitude_deg": gait.amplitude_deg,
        "frequency_hz": gait.frequency_hz,
        "phase_lag_deg": if !matches!(gait.kind, GaitKind::Cpg | GaitKind::Wave) { Value::Null } else { json!(gait.phase_lag_deg) },
        "stroke_ratio": gait.stroke_ratio,
        "gamma_m": if gait.kind == GaitKind::Monostable { json!(gait.gamma_m) } else { Value::Null },
        "delta_l_m": if gait.kind == GaitKind::Bistable { json!(gait.delta_l_m) } else { Value::Null },
        "bias_deg": gait.bias_deg,
        "duration_s": out.trajectory.t.last().copied().unwrap_or(0.0),
        "current_m_s": case.current_m_s.unwrap_or(file.fluid().current_m_s),
        "thrust_test": case.thrust_test,
        "joint_model": if case.joint_model.is_some() { "servo" } else { "ideal" },
    })
}

/// The summary of `caudal simulate --json`: the metrics of [`caudal_core::Summary::entries`],
/// the wall time (s), the solver's counters, `inputs` and `warnings`.
pub fn summary_json(out: &CaseOutput, wall: f64, inputs: Value) -> Value {
    let st = out.trajectory.stats;
    // The summary's keys (`speed_m_s`, …) come from `Summary::entries`, written once.
    let mut o = serde_json::Map::new();
    for (key, v) in out.summary.entries() {
        o.insert(key.to_string(), metric_json(v));
    }
    o.insert("wall_time_s".into(), json!(wall));
    o.insert(
        "solver".into(),
        json!({
            "method": "ROS34PW2",
            "steps": st.steps,
            "rejected": st.rejected,
            "rhs_evals": st.rhs_evals,
            "factorizations": st.factorizations,
        }),
    );
    o.insert("inputs".into(), inputs);
    o.insert("warnings".into(), json!(out.warnings));
    Value::Object(o)
}

/// A summary figure as JSON: `null` where missing or not finite.
pub fn metric_json(v: MetricValue) -> Value {
    match v {
        MetricValue::Number(x) => json!(x),
        MetricValue::Missing => Value::Null,
        MetricValue::Flag(b) => json!(b),
        MetricValue::Count(n) => json!(n),
    }
}

/// The time series of `caudal simulate --out` (`timeseries.csv`), with unit-named columns.
pub fn table(out: &CaseOutput) -> Table {
    let tr = &out.trajectory;
    let mut t = Table::new();
    t.push("t_s", tr.t.clone());
    t.push("head_x_m", tr.x.clone());
    t.push("head_y_m", tr.y.clone());
    t.push(
        "head_yaw_deg",
        tr.yaw.iter().map(|v| v.to_degrees()).collect(),
    );
    t.push("forward_speed_m_s", tr.u.clone());
    t.push("lateral_speed_m_s", tr.v.clone());
    t.push(
        "yaw_rate_deg_s",
        tr.yaw_rate.iter().map(|v| v.to_degrees()).collect(),
    );
    t.push("power_w", tr.power.clone());
    t.push("electrical_power_w", tr.electrical_power.clone());
    t.push("thrust_n", tr.thrust.clone());
    t.push("fin_tip_lateral_m", tr.tip_lateral.clone());
    t.push("work_j", tr.quad.iter().map(|q| q[0]).collect());
    t.push(
        "electrical_energy_j",
        tr.quad.iter().map(|q| q[1]).collect(),
    );
    for (b, name) in out.body_names.iter().enumerate().skip(1) {
        t.push(
            format!("{name}_angle_deg"),
            tr.joint_angle[b].iter().map(|v| v.to_degrees()).collect(),
        );
    }
    for (b, name) in out.body_names.iter().enumerate().skip(1) {
        if name.starts_with("link") {
            t.push(format!("{name}_torque_n_m"), tr.joint_torque[b].clone());
        }
    }
    t
}
