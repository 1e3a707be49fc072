//! `caudal modulate`: the online stiffness-modulation test of the chapter-4 fish (thesis Sec.
//! 4.4.4). A protocol file names the robot, the tail-beat amplitude, the phases of Fig. 4.20(a)
//! (distance and frequency) and the cases (a fixed free length `L_s`, or `rule = true`: the
//! `L_ss(f)` of eqs. 4.47–4.48 in every phase). Every case is swum from rest; the table (or
//! `--json`) gives each case's time and energy to cover the whole distance, as Fig. 4.21 does,
//! and `--out DIR` writes `modulation.csv`, `timeseries.csv` and the bar chart
//! `modulation.svg` / `modulation.png`.

use crate::sweep::num;
use crate::{classify, UserError};
use anyhow::Result;
use caudal_io::{BarCategory, BarPanel, Cell};
use caudal_study::modulation::{run_study, CaseRun, LoadedModulation, ModulationResults};
use caudal_study::ModulationStudy;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Options of `caudal modulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Protocol file (TOML): robot, amplitude_deg, [[phase]] and [[case]] tables.
    study: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Folder for modulation.csv, timeseries.csv and the bar chart (SVG and PNG).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let study = ModulationStudy::load(&a.study).map_err(classify)?;
    let pb = ProgressBar::new(study.work() as u64);
    pb.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} simulations, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let progress = |done: usize, _n: usize| pb.set_position(done as u64);
    let res = run_study(&study, &progress).map_err(classify)?;
    pb.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    if let Some(dir) = &a.out {
        write_outputs(dir, &study, &res)?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&to_json(&study, &res, wall))?
        );
    } else {
        print_table(&study, &res, wall);
        if let Some(dir) = &a.out {
            println!(
                "results in {}/: modulation.csv, timeseries.csv, modulation.svg, modulation.png",
                dir.display()
            );
        }
    }
    Ok(())
}

fn mm(v: f64) -> f64 {
    // Millimetres without binary noise (0.025 m → 25, not 25.000000000000004).
    (v * 1e3 * 1e9).round() / 1e9
}

fn to_json(study: &LoadedModulation, res: &ModulationResults, wall: f64) -> Value {
    let s = &study.spec;
    let cases: Vec<Value> = res
        .cases
        .iter()
        .map(|c| {
            let r = &c.result;
            let phases: Vec<Value> = r
                .phases
                .iter()
                .map(|p| {
                    json!({
                        "frequency_hz": p.frequency_hz,
                        "free_length_mm": mm(p.free_length_m),
                        "start_time_s": p.start_time_s,
                        "end_time_s": p.end_time_s,
                        "distance_m": p.distance_m,
                        "energy_j": p.energy_j,
                        "electrical_energy_j": p.electrical_energy_j,
                        "periods": p.periods,
                    })
                })
                .collect();
            json!({
                "case": c.name,
                "rule": c.rule,
                "free_length_mm": c.free_length_m.iter().map(|l| num(mm(*l))).collect::<Vec<_>>(),
                "time_s": r.total_time_s,
                "energy_j": r.energy_j,
                "electrical_energy_j": r.electrical_energy_j,
                "distance_m": r.distance_m,
                "phases": phases,
                "warnings": r.warnings,
            })
        })
        .collect();
    let rule: Vec<Value> = res
        .rules
        .iter()
        .map(|r| {
            let b = r.best_row();
            json!({
                "frequency_hz": r.frequency_hz,
                "l_ss_mm": mm(r.l_ss_m),
                "delta": num(b.delta),
                "speed_m_s": num(b.speed_m_s),
                "cot_j_per_m_kg": num(b.cot_j_per_m_kg),
                "v_max_m_s": num(r.v_max_m_s),
                "cot_min_j_per_m_kg": num(r.cot_min_j_per_m_kg),
                "infeasible_mm": r.rows.iter().filter(|x| x.error.is_some()).map(|x| mm(x.ls_m)).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "study": s.name,
        "robot": study.robot_path.display().to_string(),
        "amplitude_deg": s.amplitude_deg,
        "c1": s.c1,
        "phases": s.phase.iter().map(|p| json!({"distance_m": p.distance_m, "frequency_hz": p.frequency_hz})).collect::<Vec<_>>(),
        "cases": cases,
        "fastest": res.fastest().map(|c| c.name.clone()),
        "cheapest": res.cheapest().map(|c| c.name.clone()),
        "rule": rule,
        "wall_time_s": wall,
    })
}

fn ls_list(c: &CaseRun) -> String {
    c.free_length_m
        .iter()
        .map(|l| format!("{}", mm(*l)))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn print_table(study: &LoadedModulation, res: &ModulationResults, wall: f64) {
    let s = &study.spec;
    let total: f64 = s.phase.iter().map(|p| p.distance_m).sum();
    let phases: Vec<String> = s
        .phase
        .iter()
        .map(|p| format!("{} m @ {} Hz", p.distance_m, p.frequency_hz))
        .collect();
    println!(
        "{}: A = {}°, {} phases ({}), {} m in all",
        s.name,
        s.amplitude_deg,
        s.phase.len(),
        phases.join(", "),
        total
    );
    if !res.rules.is_empty() {
        let g = study.rule_grid_m();
        println!(
            "rule (eqs. 4.47–4.48, c1 = {}, {:?} power): L_s {}–{} mm in {} mm steps, {} per run",
            s.c1,
            s.rule_power,
            mm(g[0]),
            mm(g[g.len() - 1]),
            s.rule_step_mm,
            match (s.duration_cycles, s.duration_s) {
                (Some(c), _) => format!("{c} beat cycles"),
                (None, d) => format!(
                    "{} s",
                    d.unwrap_or(caudal_study::modulation::DEFAULT_RULE_DURATION_S)
                ),
            }
        );
        println!("  f (Hz)  L_ss (mm)  V (m/s)  CoT (J/(m·kg))      δ");
        for r in &res.rules {
            let b = r.best_row();
            println!(
                "  {:6.2}  {:9.1}  {:7.4}  {:14.3}  {:6.4}",
                r.frequency_hz,
                mm(r.l_ss_m),
                b.speed_m_s,
                b.cot_j_per_m_kg,
                b.delta
            );
            let bad = r.rows.iter().filter(|x| x.error.is_some()).count();
            if bad > 0 {
                println!("          ({bad} free lengths out of the five-bar's reach, skipped)");
            }
        }
    }
    let w = res
        .cases
        .iter()
        .map(|c| c.name.chars().count())
        .max()
        .unwrap_or(4)
        .max(4);
    let lw = res
        .cases
        .iter()
        .map(|c| ls_list(c).len())
        .max()
        .unwrap_or(0)
        .max("L_s per phase (mm)".len());
    println!(
        "  {:<w$}  {:<lw$}  {:>8}  {:>10}  {:>14}",
        "case", "L_s per phase (mm)", "time (s)", "energy (J)", "electrical (J)"
    );
    for c in &res.cases {
        println!(
            "  {:<w$}  {:<lw$}  {:8.2}  {:10.2}  {:14.2}",
            c.name,
            ls_list(c),
            c.result.total_time_s,
            c.result.energy_j,
            c.result.electrical_energy_j
        );
    }
    println!(
        "  (energy: mechanical ∫Σ|τφ̇| dt of the two servos, eq. 4.46; electrical: servo model)"
    );
    if let (Some(f), Some(c)) = (res.fastest(), res.cheapest()) {
        println!(
            "fastest: {} ({:.2} s); cheapest: {} ({:.2} J); {:.1} s wall",
            f.name, f.result.total_time_s, c.name, c.result.energy_j, wall
        );
    }
    let mut warned: Vec<&str> = Vec::new();
    for c in &res.cases {
        for wmsg in &c.result.warnings {
            if !warned.contains(&wmsg.as_str()) {
                warned.push(wmsg);
            }
        }
    }
    for wmsg in warned {
        println!("warning: {wmsg}");
    }
}

fn io_err(e: caudal_io::IoError) -> anyhow::Error {
    UserError(format!("--out: {e}")).into()
}

fn write_outputs(dir: &Path, study: &LoadedModulation, res: &ModulationResults) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        UserError(format!(
            "--out = {} is not a writable folder: {e}",
            dir.display()
        ))
    })?;
    let np = study.spec.phase.len();
    // One row per case.
    let mut header: Vec<String> = ["case", "rule", "time_s", "energy_j", "electrical_energy_j"]
        .map(String::from)
        .to_vec();
    for k in 1..=np {
        for q in [
            "frequency_hz",
            "free_length_mm",
            "time_s",
            "distance_m",
            "energy_j",
        ] {
            header.push(format!("phase{k}_{q}"));
        }
    }
    caudal_io::write_csv_with(&dir.join("modulation.csv"), |w| {
        w.write_texts(header.iter().map(String::as_str))?;
        for c in &res.cases {
            let r = &c.result;
            let mut row = vec![
                Cell::Text(&c.name),
                Cell::Int(i64::from(u8::from(c.rule))),
                Cell::Num(r.total_time_s),
                Cell::Num(r.energy_j),
                Cell::Num(r.electrical_energy_j),
            ];
            for p in &r.phases {
                row.extend([
                    Cell::Num(p.frequency_hz),
                    Cell::Num(mm(p.free_length_m)),
                    Cell::Num(p.end_time_s - p.start_time_s),
                    Cell::Num(p.distance_m),
                    Cell::Num(p.energy_j),
                ]);
            }
            w.write_row(row)?;
        }
        Ok(())
    })
    .map_err(io_err)?;
    // The time series of every case.
    caudal_io::write_csv_with(&dir.join("timeseries.csv"), |w| {
        w.write_texts(["case", "t_s", "x_m", "speed_m_s", "free_length_mm"])?;
        for c in &res.cases {
            let s = &c.result.series;
            for i in 0..s.t_s.len() {
                w.write_row([
                    Cell::Text(&c.name),
                    Cell::Num(s.t_s[i]),
                    Cell::Num(s.x_m[i]),
                    Cell::Num(s.speed_m_s[i]),
                    Cell::Num(mm(s.free_length_m[i])),
                ])?;
            }
        }
        Ok(())
    })
    .map_err(io_err)?;
    let (title, categories, panels) = bar_chart(study, res);
    let note = "bars: cases; grey: L_s per phase (mm)";
    for name in ["modulation.svg", "modulation.png"] {
        caudal_io::plot_bars(&dir.join(name), &title, &categories, &panels, note)
            .map_err(io_err)?;
    }
    Ok(())
}

/// The bar chart of Fig. 4.21: three panels (time, mechanical energy, electrical energy), one
/// bar per case, labelled with the case's free lengths per phase.
fn bar_chart(
    study: &LoadedModulation,
    res: &ModulationResults,
) -> (String, Vec<BarCategory>, Vec<BarPanel>) {
    let title = format!(
        "{}: time and energy of each case (Fig. 4.21), A = {}°",
        study.spec.name, study.spec.amplitude_deg
    );
    let categories = res
        .cases
        .iter()
        .map(|c| BarCategory::new(c.name.clone(), ls_list(c).replace(" / ", "/")))
        .collect();
    let panel = |label: &str, f: fn(&CaseRun) -> f64| {
        BarPanel::new(label, res.cases.iter().map(f).collect())
    };
    let panels = vec![
        panel("total time (s)", |c| c.result.total_time_s),
        panel("mechanical energy (J), eq. 4.46", |c| c.result.energy_j),
        panel("electrical energy (J)", |c| c.result.electrical_energy_j),
    ];
    (title, categories, panels)
}
