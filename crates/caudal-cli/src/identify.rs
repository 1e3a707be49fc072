//! `caudal identify`: fit hydrodynamic coefficients to measured time series by minimising the
//! mean RMSE over test cases (eqs. 3.22, 3.23, 4.34), by brute force over a grid or by
//! Nelder–Mead; with `--synthesize`, write synthetic measurements instead.

use crate::{classify, UserError};
use anyhow::{Context, Result};
use caudal_study::identify::{
    self, Fit, Identification, IdentifyError, Method, Problem, SynthOptions,
};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `caudal identify`.
#[derive(clap::Args)]
pub struct Args {
    /// Identification file (TOML): robot, quantity, coefficients, test cases.
    file: PathBuf,
    /// Minimisation method.
    #[arg(long, default_value = "grid", value_parser = ["grid", "nelder-mead"])]
    method: String,
    /// Print the result as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write result.json, the objective surface (surface.csv, heatmap.svg for two
    /// coefficients) and the fitted series of each case into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Instead of identifying, simulate every case with these coefficients
    /// (e.g. fin.drag_coefficient=2.0,fin.added_mass_coefficient=0.1) and write the case CSV
    /// files named in FILE.
    #[arg(long, value_name = "C1=V1,C2=V2")]
    synthesize: Option<String>,
    /// Standard deviation of the Gaussian noise added by --synthesize, in the quantity's unit.
    #[arg(long, default_value_t = 0.0)]
    noise_std: f64,
    /// Seed of the noise of --synthesize.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sample rate of the series written by --synthesize, Hz (0: the simulation's samples).
    #[arg(long, default_value_t = 100.0)]
    sample_rate_hz: f64,
}

/// Map an identification error to a user error where the user can fix it.
fn user(e: IdentifyError) -> anyhow::Error {
    match e {
        IdentifyError::Simulation { source, .. }
            if !matches!(
                *source,
                caudal_study::StudyError::Robot(_) | caudal_study::StudyError::TooShort { .. }
            ) =>
        {
            classify(*source)
        }
        IdentifyError::Optimizer { .. } | IdentifyError::NoOptimum { .. } => anyhow::Error::new(e),
        other => UserError(other.to_string()).into(),
    }
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let id = Identification::load(&a.file).map_err(user)?;
    if let Some(spec) = &a.synthesize {
        return synthesize(&a, &id, spec);
    }
    let method: Method = a.method.parse().map_err(user)?;
    let data = id.load_measurements().map_err(user)?;
    let problem = Problem::new(id, data).map_err(user)?;

    let bar = if a.json {
        indicatif::ProgressBar::hidden()
    } else {
        match method {
            Method::Grid => indicatif::ProgressBar::new(problem.id.grid_points() as u64),
            Method::NelderMead => indicatif::ProgressBar::new_spinner(),
        }
    };
    let progress = |done: usize, _total: Option<usize>| {
        bar.set_position(done as u64);
    };
    let t0 = Instant::now();
    let fit = identify::identify(&problem, method, Some(&progress)).map_err(user)?;
    let wall = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let result = identify::identify_json(&a.file, &problem, &fit, wall);
    if let Some(dir) = &a.out {
        write_outputs(dir, &problem, &fit, &result)
            .with_context(|| format!("writing outputs into {}", dir.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
    } else {
        print_result(&problem, &fit, wall);
        if let Some(dir) = &a.out {
            println!("\noutputs in {}/", dir.display());
        }
    }
    Ok(())
}

fn synthesize(a: &Args, id: &Identification, spec: &str) -> Result<()> {
    let values = identify::parse_assignments(spec).map_err(user)?;
    let opts = SynthOptions {
        noise_std: a.noise_std,
        seed: a.seed,
        sample_rate_hz: (a.sample_rate_hz > 0.0).then_some(a.sample_rate_hz),
    };
    if !(a.sample_rate_hz.is_finite() && a.sample_rate_hz >= 0.0) {
        return Err(UserError(format!(
            "--sample-rate-hz = {} is out of range: 0 ≤ --sample-rate-hz",
            a.sample_rate_hz
        ))
        .into());
    }
    let t0 = Instant::now();
    let data = identify::synthesize(id, &values, &opts).map_err(user)?;
    let paths = identify::write_measurements(id, &data).map_err(user)?;
    let wall = t0.elapsed().as_secs_f64();
    if a.json {
        let v = json!({
            "synthesized": values.iter().map(|(c, v)| (c.name().to_string(), json!(v))).collect::<Map<_, _>>(),
            "quantity": id.quantity.name(),
            "noise_std": a.noise_std,
            "seed": a.seed,
            "files": paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "wall_time_s": wall,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let set: Vec<String> = values
            .iter()
            .map(|(c, v)| format!("{} = {v}", c.symbol()))
            .collect();
        println!(
            "synthesized {} ({}) with {}, noise σ = {} {}, seed {}, in {:.2} s:",
            id.quantity.name(),
            id.quantity.column(),
            set.join(", "),
            a.noise_std,
            id.quantity.unit(),
            a.seed,
            wall
        );
        for p in &paths {
            println!("  {}", p.display());
        }
    }
    Ok(())
}

fn print_result(p: &Problem, fit: &Fit, wall: f64) {
    let q = p.id.quantity;
    println!(
        "identification of {} from {} ({} cases), method {}",
        p.id.coefficients()
            .iter()
            .map(|c| c.symbol())
            .collect::<Vec<_>>()
            .join(", "),
        q.name(),
        p.id.cases.len(),
        fit.method.name()
    );
    for (c, v) in fit.best_pairs() {
        println!("  {:<28} {:<5} = {v}", c.name(), c.symbol());
    }
    println!(
        "  mean RMSE (eq. {})        = {:.6e} {}",
        q.equation(),
        fit.best.rmse,
        q.unit()
    );
    println!(
        "  evaluations {} ({} simulations){}, wall time {:.2} s",
        fit.evaluations,
        fit.simulations,
        if fit.method == Method::NelderMead {
            format!(
                ", {} iterations{}",
                fit.iterations,
                if fit.converged {
                    ""
                } else {
                    ", tolerance not reached"
                }
            )
        } else {
            String::new()
        },
        wall
    );
}

/// Write `--out DIR`'s files, after checking the folder is usable.
fn write_outputs(dir: &Path, p: &Problem, fit: &Fit, result: &Value) -> Result<()> {
    crate::prepare_out(dir)?;
    identify::write_identify_outputs(dir, p, fit, result).map_err(user)
}
