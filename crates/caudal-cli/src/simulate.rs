//! `caudal simulate`: one robot, one gait; a summary table or JSON, and with `--out` the time
//! series (CSV, Parquet), plots of speed and power, and a strip of body shapes over one beat.
//! The file's gait can be overridden flag by flag; for the bistable fish `--mode`, `--gamma-m`
//! and `--delta-l-m` pick the spine path.

use crate::{classify, UserError};
use anyhow::{Context, Result};
use caudal_core::{MetricValue, Trajectory};
use caudal_io::{Panel, Series, Snapshot, Table};
use caudal_robots::spec::JointModel;
use caudal_robots::GaitKind;
use caudal_study::{run_robot, Case, CaseOutput};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `caudal simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML).
    robot: PathBuf,
    /// Joint amplitude A, degrees (default: the file's [gait]).
    #[arg(long, allow_negative_numbers = true)]
    amplitude_deg: Option<f64>,
    /// Beat frequency f, Hz.
    #[arg(long, allow_negative_numbers = true)]
    frequency_hz: Option<f64>,
    /// Phase lag ξ between neighbouring joints, degrees.
    #[arg(long, allow_negative_numbers = true)]
    phase_lag_deg: Option<f64>,
    /// Tail bias B held by the bias joint, degrees (non-zero: the robot turns).
    #[arg(long, allow_negative_numbers = true)]
    bias_deg: Option<f64>,
    /// Simulated time, s.
    #[arg(long, allow_negative_numbers = true)]
    duration_s: Option<f64>,
    /// Uniform water current along the robot's initial heading, m/s (negative: against it).
    #[arg(long, allow_negative_numbers = true)]
    current_m_s: Option<f64>,
    /// Clamp the head on the thrust rig (Fig. 3.6) and report the mean thrust.
    #[arg(long)]
    thrust_test: bool,
    /// Joints follow a servo model with speed and torque limits instead of ideal commands.
    #[arg(long)]
    servo_model: bool,
    /// Gait source: cpg (eq. 3.1) or wave (eqs. 2.1–2.3).
    #[arg(long, value_parser = ["cpg", "wave"])]
    gait: Option<String>,
    /// Bistable fish: monostable arc (eq. 5.5) or bistable path (eqs. 5.19–5.20).
    #[arg(long, value_parser = ["monostable", "bistable"])]
    mode: Option<String>,
    /// Bistable fish: γ of the monostable arc, m.
    #[arg(long, allow_negative_numbers = true)]
    gamma_m: Option<f64>,
    /// Bistable fish: precompression ΔL of the bistable path, m.
    #[arg(long, allow_negative_numbers = true)]
    delta_l_m: Option<f64>,
    /// Relative tolerance of the integrator.
    #[arg(long, allow_negative_numbers = true)]
    rtol: Option<f64>,
    /// Absolute tolerance of the integrator (default: the file's `simulation.atol`).
    #[arg(long, allow_negative_numbers = true)]
    atol: Option<f64>,
    /// Samples recorded per beat period.
    #[arg(long)]
    samples_per_cycle: Option<usize>,
    /// Write time series, plots and the summary into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let file = caudal_robots::load_robot(&a.robot).map_err(|e| UserError(e.to_string()))?;
    let mut gait = file.gait().clone();
    if gait.kind != GaitKind::Cpg
        && gait.kind != GaitKind::Wave
        && (a.phase_lag_deg.is_some() || a.gait.is_some())
    {
        return Err(UserError(format!(
            "{} is not driven by joint waves (gait.kind = {:?}): --phase-lag-deg and --gait do not apply",
            a.robot.display(),
            gait.kind
        ))
        .into());
    }
    let spine_driven = matches!(gait.kind, GaitKind::Monostable | GaitKind::Bistable);
    if !spine_driven && (a.mode.is_some() || a.gamma_m.is_some() || a.delta_l_m.is_some()) {
        return Err(UserError(format!(
            "{} is not a bistable-fish robot (gait.kind = {:?}): --mode, --gamma-m and --delta-l-m do not apply",
            a.robot.display(),
            gait.kind
        ))
        .into());
    }
    // Flags that would be ignored are refused (issue 13, item 8).
    let final_kind = match a.mode.as_deref() {
        Some("bistable") => GaitKind::Bistable,
        Some(_) => GaitKind::Monostable,
        None => gait.kind,
    };
    if final_kind == GaitKind::Monostable && a.delta_l_m.is_some() {
        return Err(UserError(
            "--delta-l-m sets the bistable path's precompression: it does not apply to the monostable mode (use --mode bistable, or drop it)".into(),
        )
        .into());
    }
    if final_kind == GaitKind::Bistable && a.gamma_m.is_some() {
        return Err(UserError(
            "--gamma-m sets the monostable arc: it does not apply to the bistable mode (use --mode monostable, or drop it)".into(),
        )
        .into());
    }
    let final_wave = match a.gait.as_deref() {
        Some(g) => g == "wave",
        None => gait.kind == GaitKind::Wave,
    };
    if final_wave && a.phase_lag_deg.is_some() {
        return Err(UserError(
            "--phase-lag-deg is the CPG's phase lag: the wave gait (eqs. 2.1–2.3) takes its body wave from the robot file, so it does not apply (use --gait cpg, or drop it)".into(),
        )
        .into());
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
                return Err(UserError(format!(
                    "{name} = {v} is out of range: {lo} ≤ {name} ≤ {hi}"
                ))
                .into());
            }
        }
    }
    if let Some(s) = a.samples_per_cycle {
        if !(4..=10_000).contains(&s) {
            return Err(UserError(format!(
                "--samples-per-cycle = {s} is out of range: 4 ≤ --samples-per-cycle ≤ 10000"
            ))
            .into());
        }
    }
    let case = Case {
        gait: gait.clone(),
        thrust_test: a.thrust_test,
        current_m_s: a.current_m_s,
        joint_model: a.servo_model.then_some(JointModel::Servo),
        duration_s: a.duration_s,
        rtol: a.rtol,
        atol: a.atol,
        samples_per_cycle: a.samples_per_cycle,
    };
    if let Some(dir) = &a.out {
        crate::prepare_out(dir)?;
    }
    let t0 = Instant::now();
    let out = run_robot(&file, &case).map_err(classify)?;
    let wall = t0.elapsed().as_secs_f64();
    for w in &out.warnings {
        eprintln!("warning: {w}");
    }
    let inputs = json!({
        "robot": file.name(),
        "robot_file": a.robot.display().to_string(),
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
        "phase_lag_deg": if !matches!(gait.kind, GaitKind::Cpg | GaitKind::Wave) { serde_json::Value::Null } else { json!(gait.phase_lag_deg) },
        "stroke_ratio": gait.stroke_ratio,
        "gamma_m": if gait.kind == GaitKind::Monostable { json!(gait.gamma_m) } else { serde_json::Value::Null },
        "delta_l_m": if gait.kind == GaitKind::Bistable { json!(gait.delta_l_m) } else { serde_json::Value::Null },
        "bias_deg": gait.bias_deg,
        "duration_s": out.trajectory.t.last().copied().unwrap_or(0.0),
        "current_m_s": a.current_m_s.unwrap_or(file.fluid().current_m_s),
        "thrust_test": a.thrust_test,
        "joint_model": if a.servo_model { "servo" } else { "ideal" },
    });
    let summary = summary_json(&out, wall, inputs);
    if let Some(dir) = &a.out {
        write_outputs(dir, &out, &summary)
            .with_context(|| format!("writing outputs into {}", dir.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_table(&summary);
        if let Some(dir) = &a.out {
            println!("\noutputs in {}/: timeseries.csv, timeseries.parquet, summary.json, speed_power.svg, snapshots.svg", dir.display());
        }
    }
    Ok(())
}

fn summary_json(out: &CaseOutput, wall: f64, inputs: Value) -> Value {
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
fn metric_json(v: MetricValue) -> Value {
    match v {
        MetricValue::Number(x) => json!(x),
        MetricValue::Missing => Value::Null,
        MetricValue::Flag(b) => json!(b),
        MetricValue::Count(n) => json!(n),
    }
}

fn print_table(s: &Value) {
    let rows: [(&str, &str, &str); 16] = [
        ("speed", "speed_m_s", "m/s"),
        ("speed", "speed_bl_s", "BL/s"),
        ("mean actuator power (3.26)", "mean_power_w", "W"),
        ("electrical power (servo model)", "electrical_power_w", "W"),
        ("CoT P/(m g U) (3.24)", "cot", "-"),
        ("CoT P/(m U) (4.35)", "cot_j_per_m_kg", "J/(m kg)"),
        ("CoT electrical P/(m g U)", "cot_electrical", "-"),
        (
            "CoT electrical P/(m U)",
            "cot_electrical_j_per_m_kg",
            "J/(m kg)",
        ),
        ("stride length", "stride_length_m", "m"),
        ("stride length", "stride_length_bl", "BL/cycle"),
        ("yaw rate", "yaw_rate_deg_s", "deg/s"),
        ("turning radius", "turning_radius_m", "m"),
        ("fin-tip amplitude", "fin_tip_amplitude_m", "m"),
        ("mean thrust (rig)", "thrust_n", "N"),
        ("steady", "steady", ""),
        ("wall time", "wall_time_s", "s"),
    ];
    let i = &s["inputs"];
    println!(
        "{}  A = {}°, f = {} Hz, ξ = {}°, B = {}°, {} s{}",
        i["robot"].as_str().unwrap_or("?"),
        i["amplitude_deg"],
        i["frequency_hz"],
        i["phase_lag_deg"],
        i["bias_deg"],
        i["duration_s"],
        if i["thrust_test"].as_bool() == Some(true) {
            ", thrust test"
        } else {
            ""
        }
    );
    for (label, key, unit) in rows {
        let v = &s[key];
        let text = match v {
            Value::Number(n) => n
                .as_f64()
                .map_or_else(|| n.to_string(), |x| format!("{x:.4}")),
            Value::Null => "—".to_string(),
            other => other.to_string(),
        };
        println!("  {label:<32} {text:>12} {unit}");
    }
    println!(
        "  (averaged over the last {} cycles, {:.2}–{:.2} s)",
        s["cycles_averaged"],
        s["window_start_s"].as_f64().unwrap_or(0.0),
        s["window_end_s"].as_f64().unwrap_or(0.0)
    );
}

/// Time-series table with unit-named columns.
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

fn write_outputs(dir: &Path, out: &CaseOutput, summary: &Value) -> Result<()> {
    crate::prepare_out(dir)?;
    let t = table(out);
    caudal_io::write_csv(&dir.join("timeseries.csv"), &t)?;
    caudal_io::write_parquet(&dir.join("timeseries.parquet"), &t)?;
    caudal_io::write_json_atomic(&dir.join("summary.json"), summary)?;
    let tr = &out.trajectory;
    let mut panels = vec![
        Panel {
            y_label: "speed (m/s)".into(),
            series: vec![Series {
                label: "forward speed".into(),
                values: tr.u.clone(),
            }],
        },
        Panel {
            y_label: "power (W)".into(),
            series: vec![
                Series {
                    label: "actuator Σ|Mθ̇| (3.26)".into(),
                    values: tr.power.clone(),
                },
                Series {
                    label: "electrical".into(),
                    values: tr.electrical_power.clone(),
                },
            ],
        },
    ];
    if out.summary.thrust.is_some() {
        panels.push(Panel {
            y_label: "thrust (N)".into(),
            series: vec![Series {
                label: "rig reaction".into(),
                values: tr.thrust.clone(),
            }],
        });
    }
    caudal_io::plot_panels(
        &dir.join("speed_power.svg"),
        "Speed and power over time",
        "time (s)",
        &tr.t,
        &panels,
    )?;
    caudal_io::plot_snapshots(
        &dir.join("snapshots.svg"),
        "Body shape over one beat (head frame)",
        &snapshots(tr, 8),
        out.head_half_length,
    )?;
    Ok(())
}

/// Up to `n` body shapes spread over the last beat, in the frame of the head at each instant
/// rotated to the mean heading of the beat.
fn snapshots(tr: &Trajectory, n: usize) -> Vec<Snapshot> {
    let shapes = &tr.shapes;
    if shapes.is_empty() {
        return Vec::new();
    }
    let per = shapes.len().saturating_sub(1).max(1);
    let step = (per / n).max(1);
    let t0 = shapes[0].t;
    let mean_heading = {
        let k0 = tr.t.len() - shapes.len();
        let ys = &tr.yaw[k0..];
        ys.iter().sum::<f64>() / ys.len() as f64
    };
    let (s, c) = mean_heading.sin_cos();
    shapes
        .iter()
        .step_by(step)
        .take(n)
        .map(|sh| {
            let base = sh.points[0];
            Snapshot {
                caption: format!("t = {:.2} T", (sh.t - t0) / tr.period),
                points: sh
                    .points
                    .iter()
                    .map(|p| {
                        let d = [p[0] - base[0], p[1] - base[1]];
                        [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
                    })
                    .collect(),
            }
        })
        .collect()
}
