//! `caudal simulate`: one robot, one gait; a summary table or JSON, and with `--out` the time
//! series (CSV, Parquet), plots of speed and power, and a strip of body shapes over one beat.
//! The file's gait can be overridden flag by flag; for the bistable fish `--mode`, `--gamma-m`
//! and `--delta-l-m` pick the spine path.

use crate::{classify, UserError};
use anyhow::{Context, Result};
use caudal_core::Trajectory;
use caudal_io::{Panel, Series, Snapshot};
use caudal_study::simulate::{self, SimulateOptions};
use caudal_study::CaseOutput;
use serde_json::Value;
use std::path::{Path, PathBuf};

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
    let label = a.robot.display().to_string();
    let opts = SimulateOptions {
        amplitude_deg: a.amplitude_deg,
        frequency_hz: a.frequency_hz,
        phase_lag_deg: a.phase_lag_deg,
        bias_deg: a.bias_deg,
        duration_s: a.duration_s,
        current_m_s: a.current_m_s,
        thrust_test: a.thrust_test,
        servo_model: a.servo_model,
        gait: a.gait.clone(),
        mode: a.mode.clone(),
        gamma_m: a.gamma_m,
        delta_l_m: a.delta_l_m,
        rtol: a.rtol,
        atol: a.atol,
        samples_per_cycle: a.samples_per_cycle,
    };
    // The checks and the summary live in caudal-study, shared with the Python package.
    let case = simulate::prepare(&file, &label, &opts).map_err(|e| UserError(e.0))?;
    if let Some(dir) = &a.out {
        crate::prepare_out(dir)?;
    }
    let sim = simulate::simulate(&file, &label, &case).map_err(classify)?;
    let (out, summary) = (sim.output, sim.summary);
    for w in &out.warnings {
        eprintln!("warning: {w}");
    }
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

fn write_outputs(dir: &Path, out: &CaseOutput, summary: &Value) -> Result<()> {
    crate::prepare_out(dir)?;
    let t = simulate::table(out);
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
