//! `caudal report ROBOT.toml --out report.html`: one self-contained HTML file for a robot —
//! its parameters, a simulation at its gait, coefficients identified from measurements
//! (`--identify`), and its pool runs beside simulations of the same conditions (`--runs`), with
//! tables and inline plots — to hand to a colleague (print it to PDF from a browser).

use crate::analyze::LabOptions;
use crate::compare::{comparisons, overlay_svg};
use crate::UserError;
use anyhow::{Context, Result};
use caudal_io::{Block, Panel, Report, Section, Series};
use caudal_study::identify::{self, Identification, Method, Problem};
use caudal_study::{run_robot, Case};
use std::path::PathBuf;

/// Options of `caudal report`.
#[derive(clap::Args)]
pub struct Args {
    /// Robot file.
    robot: PathBuf,
    /// The HTML file to write.
    #[arg(long)]
    out: PathBuf,
    /// Pool recordings (a file, a run folder or a folder of runs) to compare with simulations.
    #[arg(long)]
    runs: Option<PathBuf>,
    /// An identification file (`caudal identify`) to run (Nelder–Mead) and report.
    #[arg(long)]
    identify: Option<PathBuf>,
    #[command(flatten)]
    lab: LabOptions,
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let robot = caudal_robots::load_robot(&a.robot).map_err(|e| UserError(e.to_string()))?;
    let text = std::fs::read_to_string(&a.robot)
        .with_context(|| format!("reading {}", a.robot.display()))?;
    let name = a
        .robot
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "robot".into());
    let mut r = Report::new(format!("caudal report: {name}"));
    r.subtitle = format!(
        "robot file {} · caudal {}",
        a.robot.display(),
        env!("CARGO_PKG_VERSION")
    );
    r.sections.push(parameters(&text)?);
    r.sections.push(simulation(&robot)?);
    if let Some(id) = &a.identify {
        r.sections.push(identification(id)?);
    }
    if let Some(runs) = &a.runs {
        r.sections.push(experiments(runs, &a.robot, &a.lab)?);
    }
    caudal_io::write_bytes_atomic(&a.out, r.to_html().as_bytes())?;
    println!("wrote {}", a.out.display());
    Ok(())
}

fn parameters(text: &str) -> Result<Section> {
    let table: toml::Table = text.parse().map_err(|e| UserError(format!("{e}")))?;
    let mut kv = Vec::new();
    flatten("", &toml::Value::Table(table), &mut kv);
    Ok(Section::new("Parameters")
        .with(Block::Text(
            "Every key of the robot file (SI units; degrees where the key says so).".into(),
        ))
        .with(Block::KeyValues(kv))
        .with(Block::Code(text.to_string())))
}

fn flatten(prefix: &str, v: &toml::Value, out: &mut Vec<(String, String)>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        toml::Value::Array(a) if a.iter().any(|x| x.is_table()) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&format!("{prefix}[{i}]"), x, out);
            }
        }
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

fn fmt(v: f64) -> String {
    format!("{v:.4}")
}

fn simulation(robot: &caudal_robots::Robot) -> Result<Section> {
    let case = Case::with_gait(robot.gait().clone());
    let out = run_robot(robot, &case).map_err(crate::classify)?;
    let s = &out.summary;
    let opt = |v: Option<f64>| v.map_or("—".to_string(), fmt);
    let rows = vec![
        vec!["speed".into(), fmt(s.speed), "m/s".into()],
        vec!["speed".into(), fmt(s.speed_bl_s), "BL/s".into()],
        vec![
            "mean actuator power (eq. 3.26)".into(),
            fmt(s.mean_power),
            "W".into(),
        ],
        vec![
            "electrical power".into(),
            fmt(s.electrical_power),
            "W".into(),
        ],
        vec!["CoT P/(m g U) (eq. 3.24)".into(), opt(s.cot), "—".into()],
        vec![
            "CoT P/(m U) (eq. 4.35)".into(),
            opt(s.cot_specific),
            "J/(m·kg)".into(),
        ],
        vec!["stride length".into(), fmt(s.stride_length), "m".into()],
        vec![
            "yaw rate".into(),
            fmt(s.yaw_rate.to_degrees()),
            "°/s".into(),
        ],
        vec!["turning radius".into(), opt(s.turning_radius), "m".into()],
        vec![
            "fin-tip amplitude".into(),
            fmt(s.fin_tip_amplitude),
            "m".into(),
        ],
        vec!["steady".into(), s.steady.to_string(), "".into()],
    ];
    let t = &out.trajectory;
    let speed: Vec<f64> = t.u.iter().zip(&t.v).map(|(u, v)| u.hypot(*v)).collect();
    let svg = caudal_io::svg_panels(
        "simulation at the robot file's gait",
        "time (s)",
        &t.t,
        &[
            Panel {
                y_label: "speed (m/s)".into(),
                series: vec![Series {
                    label: "speed".into(),
                    values: speed,
                }],
            },
            Panel {
                y_label: "power (W)".into(),
                series: vec![
                    Series {
                        label: "actuator".into(),
                        values: t.power.clone(),
                    },
                    Series {
                        label: "electrical".into(),
                        values: t.electrical_power.clone(),
                    },
                ],
            },
        ],
    )?;
    let g = robot.gait();
    Ok(Section::new("Simulation")
        .with(Block::Text(format!(
            "Gait of the robot file: A = {} °, f = {} Hz, ξ = {} °, bias {} °; metrics over the \
             steady window {:.2}–{:.2} s ({} cycles).",
            g.amplitude_deg,
            g.frequency_hz,
            g.phase_lag_deg,
            g.bias_deg,
            s.window.0,
            s.window.1,
            s.cycles_averaged
        )))
        .with(Block::Table {
            caption: "Metrics".into(),
            header: vec!["quantity".into(), "value".into(), "unit".into()],
            rows,
        })
        .with(Block::Figure {
            caption: "Speed and power over time.".into(),
            svg,
        }))
}

fn identification(path: &std::path::Path) -> Result<Section> {
    let user = |e: identify::IdentifyError| anyhow::Error::from(UserError(e.to_string()));
    let id = Identification::load(path).map_err(user)?;
    let data = id.load_measurements().map_err(user)?;
    let problem = Problem::new(id, data).map_err(user)?;
    let fit = identify::identify(&problem, Method::NelderMead, None).map_err(user)?;
    let q = problem.id.quantity;
    let mut rows: Vec<Vec<String>> = fit
        .best_pairs()
        .into_iter()
        .map(|(c, v)| vec![c.name().to_string(), format!("{v:.4}")])
        .collect();
    rows.push(vec![
        format!("mean RMSE (eq. {})", q.equation()),
        format!("{:.5} {}", fit.best.rmse, q.unit()),
    ]);
    let mut sec = Section::new("Identified coefficients")
        .with(Block::Text(format!(
            "{}: {} test cases fitted by Nelder–Mead ({} evaluations) on {}.",
            path.display(),
            problem.id.cases.len(),
            fit.evaluations,
            q.name()
        )))
        .with(Block::Table {
            caption: "Coefficients".into(),
            header: vec!["coefficient".into(), "value".into()],
            rows,
        });
    if let Some(case0) = problem.id.cases.first() {
        let sim = problem.fitted(&fit.best.values, 0).map_err(user)?;
        let meas = &problem.data[0];
        let svg = caudal_io::svg_xy(
            &format!(
                "case 1: A = {} °, f = {} Hz",
                case0.amplitude_deg, case0.frequency_hz
            ),
            "time (s)",
            &format!("{} ({})", q.name(), q.unit()),
            &[
                caudal_io::XySeries {
                    label: "measured".into(),
                    x: meas.t.clone(),
                    y: meas.y.clone(),
                },
                caudal_io::XySeries {
                    label: "fitted".into(),
                    x: sim.t,
                    y: sim.y,
                },
            ],
        )?;
        sec = sec.with(Block::Figure {
            caption: "Measured and fitted series of the first test case.".into(),
            svg,
        });
    }
    Ok(sec)
}

fn experiments(
    runs: &std::path::Path,
    robot: &std::path::Path,
    lab: &LabOptions,
) -> Result<Section> {
    let cs = comparisons(runs, Some(robot), lab)?;
    let mut sec = Section::new("Pool runs against simulation").with(Block::Text(format!(
        "{}: {} run(s), each simulated at its own conditions (run.toml) with this robot file. \
         Error = (simulation − experiment) / experiment; uncertainty = half the spread over \
         cycles.",
        runs.display(),
        cs.len()
    )));
    for c in &cs {
        let rows = c
            .rows
            .iter()
            .map(|q| {
                vec![
                    q.quantity.to_string(),
                    format!(
                        "{:.4} ± {:.4}",
                        q.experiment.value, q.experiment.uncertainty
                    ),
                    format!("{:.4}", q.simulation),
                    format!("{:+.1}", q.error_pct),
                ]
            })
            .collect();
        sec = sec.with(Block::Table {
            caption: format!("run {}", c.label),
            header: vec![
                "quantity".into(),
                "experiment".into(),
                "simulation".into(),
                "error %".into(),
            ],
            rows,
        });
        for o in &c.overlays {
            sec = sec.with(Block::Figure {
                caption: format!("run {}: {}, measured and simulated.", c.label, o.label),
                svg: overlay_svg(&c.label, o)?,
            });
        }
    }
    Ok(sec)
}
