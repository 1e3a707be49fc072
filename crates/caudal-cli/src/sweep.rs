//! `caudal sweep` and `caudal optimize`: run a study file's grid in parallel, with a progress
//! bar, appending each finished case to `results.csv` (resumable) and writing the columnar twin.

use crate::{classify, UserError};
use anyhow::Result;
use caudal_study::optimize::optimize;
use caudal_study::study::{sweep_with, Study, SweepOptions, DEFAULT_MAX_CASES, METRICS};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Map, Value};
use std::path::PathBuf;

/// Options of `caudal sweep`.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Study file (TOML).
    study: PathBuf,
    /// Folder for results.csv and results.parquet; an existing results.csv of the same study
    /// is resumed, one of another study refused (see --fresh).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Remove the results of another study in --out and start over.
    #[arg(long)]
    fresh: bool,
    /// Refuse studies of more cases than this.
    #[arg(long, default_value_t = DEFAULT_MAX_CASES)]
    max_cases: usize,
    /// Print the rows as a JSON list.
    #[arg(long)]
    json: bool,
    /// Run only the cases k with k mod N = K (`K/N`), e.g. one job of a cluster array; the
    /// shards' results.csv rows concatenate into the whole study.
    #[arg(long)]
    shard: Option<String>,
}

/// Options of `caudal optimize`.
#[derive(clap::Args)]
pub struct OptimizeArgs {
    /// Study file with an [optimize] table.
    study: PathBuf,
    /// Folder for the grid's results (resumable) and pareto.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn bar(n: usize) -> ProgressBar {
    let b = ProgressBar::new(n as u64);
    b.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {per_sec}, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b
}

fn load(p: &std::path::Path) -> Result<Study> {
    Study::load(p).map_err(classify)
}

/// Run `caudal sweep`.
pub fn run_sweep(a: SweepArgs) -> Result<()> {
    let study = load(&a.study)?;
    let shard = match &a.shard {
        None => (0, 1),
        Some(s) => {
            let parse = |s: &str| -> Option<(usize, usize)> {
                let (k, n) = s.split_once('/')?;
                Some((k.trim().parse().ok()?, n.trim().parse().ok()?))
            };
            match parse(s) {
                Some((k, n)) if n > 0 && k < n => (k, n),
                _ => {
                    return Err(UserError(format!(
                        "--shard = {s} is out of range: K/N with 0 ≤ K < N"
                    ))
                    .into())
                }
            }
        }
    };
    let pb = bar(0);
    let progress = |done: usize, n: usize| {
        pb.set_length(n as u64);
        pb.set_position(done as u64);
    };
    let opts = SweepOptions {
        shard,
        max_cases: a.max_cases,
        fresh: a.fresh,
    };
    let report = sweep_with(&study, a.out.as_deref(), &opts, &progress).map_err(classify)?;
    pb.finish_and_clear();
    for note in &report.notes {
        eprintln!("note: {note}");
    }
    let rows = report.rows;
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    let limit = caudal_core::metrics::ENERGY_RESIDUAL_LIMIT;
    let inaccurate: Vec<usize> = rows
        .iter()
        .filter(|r| r.metric("energy_residual") > limit)
        .map(|r| r.case)
        .collect();
    if !inaccurate.is_empty() {
        let first: Vec<String> = inaccurate.iter().take(10).map(|k| k.to_string()).collect();
        eprintln!(
            "warning: {} case(s) miss their power balance by more than {:.0} % (energy_residual column): their figures may be wrong; lower rtol. Cases: {}{}",
            inaccurate.len(),
            100.0 * limit,
            first.join(", "),
            if inaccurate.len() > 10 { ", …" } else { "" }
        );
    }
    if a.json {
        let list: Vec<Value> = rows
            .iter()
            .map(|r| {
                let mut m = Map::new();
                m.insert("case".into(), json!(r.case));
                for ((name, _), v) in study.params.iter().zip(&r.values) {
                    m.insert(name.clone(), num(*v));
                }
                for (k, v) in METRICS.iter().zip(&r.metrics) {
                    m.insert((*k).into(), num(*v));
                }
                m.insert("wall_time_s".into(), json!(r.wall_time_s));
                m.insert("error".into(), json!(r.error));
                Value::Object(m)
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&list)?);
    } else {
        println!(
            "{}: {} cases, {} failed",
            study.spec.name,
            rows.len(),
            failed
        );
        if let Some(best) = rows
            .iter()
            // The fastest of the cases whose power balance holds.
            .filter(|r| r.metric("speed_m_s").is_finite() && !inaccurate.contains(&r.case))
            .max_by(|a, b| a.metric("speed_m_s").total_cmp(&b.metric("speed_m_s")))
        {
            let at: Vec<String> = study
                .params
                .iter()
                .zip(&best.values)
                .map(|((n, _), v)| format!("{n} = {v}"))
                .collect();
            println!(
                "fastest: {:.4} m/s at {}",
                best.metric("speed_m_s"),
                at.join(", ")
            );
        }
        if let Some(dir) = &a.out {
            println!(
                "results in {}/: results.csv, results.parquet",
                dir.display()
            );
        }
    }
    if failed > 0 && failed == rows.len() {
        let first = rows
            .iter()
            .find_map(|r| r.error.clone())
            .unwrap_or_default();
        return Err(UserError(format!("every case failed; the first: {first}")).into());
    }
    Ok(())
}

/// A JSON number, or null when not finite.
pub(crate) fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// Run `caudal optimize`.
pub fn run_optimize(a: OptimizeArgs) -> Result<()> {
    let study = load(&a.study)?;
    if study.spec.optimize.is_none() {
        return Err(UserError(format!(
            "{}: no [optimize] table (index, c1, c2)",
            a.study.display()
        ))
        .into());
    }
    let pb = bar(study.n_cases());
    let progress = |done: usize, _n: usize| pb.set_position(done as u64);
    let o = optimize(&study, a.out.as_deref(), &progress).map_err(classify)?;
    pb.finish_and_clear();
    if let Some(dir) = &a.out {
        caudal_study::optimize::write_pareto(dir, &study, &o)?;
    }
    let spec = study
        .spec
        .optimize
        .clone()
        .unwrap_or_else(|| unreachable!("checked above"));
    let out = caudal_study::optimize::optimum_json(&study, &spec, &o);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: best index δ = {:.4} ({} simulations)",
            study.spec.name, o.index, o.evaluations
        );
        for (k, v) in &o.best {
            println!("  {k:<24} {v:.4}");
        }
        println!(
            "  speed {:.4} m/s, mean actuator power {:.3} W",
            o.speed, o.power
        );
        println!(
            "  grid best: {}",
            o.grid_best
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!("  Pareto front (speed vs power): {} points", o.pareto.len());
        if let Some(per) = &spec.per {
            println!("  optimum per {per} (normalised within each group):");
            for g in &o.groups {
                let best = study
                    .params
                    .iter()
                    .zip(&g.best.values)
                    .filter(|((n, _), _)| n != per)
                    .map(|((n, _), v)| format!("{n} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                println!(
                    "    {per} = {:<8} δ = {:.4}  {best}  ({:.3} m/s, CoT {:.2} J/(m·kg))",
                    g.value,
                    g.index,
                    g.best.metric("speed_m_s"),
                    g.best.metric("cot_j_per_m_kg")
                );
            }
        }
    }
    Ok(())
}
