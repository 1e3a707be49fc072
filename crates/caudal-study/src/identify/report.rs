//! The results of `caudal identify` as data, shared by the command line and the Python
//! package (issue 16): the result object `identify --json` prints ([`identify_json`]) and
//! the files `--out` writes ([`write_identify_outputs`]: `result.json`, the RMSE surface and
//! its heat map, the evaluations, one measured-vs-simulated table per case).

use super::{Evaluation, Fit, IdentifyError, Method, Problem};
use caudal_io::Table;
use serde_json::{json, Map, Value};
use std::path::Path;

/// The result object of `caudal identify --json`: the best coefficients, the mean RMSE
/// (with its unit and equation), the search's counts, the files, and the RMSE per case.
pub fn identify_json(file: &Path, p: &Problem, fit: &Fit, wall: f64) -> Value {
    let best: Map<String, Value> = fit
        .best_pairs()
        .into_iter()
        .map(|(c, v)| (c.name().to_string(), json!(v)))
        .collect();
    let cases: Vec<Value> =
        p.id.cases
            .iter()
            .zip(&fit.best.case_rmse)
            .map(|(c, r)| {
                json!({
                    "amplitude_deg": c.amplitude_deg,
                    "frequency_hz": c.frequency_hz,
                    "phase_lag_deg": c.phase_lag_deg,
                    "file": c.file.display().to_string(),
                    "rmse": r,
                })
            })
            .collect();
    json!({
        "best": best,
        "rmse": fit.best.rmse,
        "rmse_unit": p.id.quantity.unit(),
        "quantity": p.id.quantity.name(),
        "equation": p.id.quantity.equation(),
        "evaluations": fit.evaluations,
        "simulations": fit.simulations,
        "iterations": fit.iterations,
        "converged": fit.converged,
        "method": fit.method.name(),
        "wall_time_s": wall,
        "identification_file": file.display().to_string(),
        "robot_file": p.id.robot_path.display().to_string(),
        "cases": cases,
    })
}

/// The name of the mean-RMSE column of the surface and evaluation tables (`mean_rmse_m`, …).
pub fn rmse_column(p: &Problem) -> String {
    let unit = match p.id.quantity.unit() {
        "m/s" => "m_s",
        u => u,
    };
    format!("mean_rmse_{unit}")
}

/// Write `identify --out DIR`'s files (the folder is created if needed).
pub fn write_identify_outputs(
    dir: &Path,
    p: &Problem,
    fit: &Fit,
    result: &Value,
) -> Result<(), IdentifyError> {
    std::fs::create_dir_all(dir).map_err(|source| {
        IdentifyError::Io(caudal_io::IoError::Write {
            path: dir.to_path_buf(),
            source,
        })
    })?;
    caudal_io::write_json_atomic(&dir.join("result.json"), result)?;
    let rmse_col = rmse_column(p);
    let names: Vec<&str> = fit.coefficients.iter().map(|c| c.name()).collect();
    let table_of = |evals: &[Evaluation]| {
        let mut t = Table::new();
        for (j, n) in names.iter().enumerate() {
            t.push(*n, evals.iter().map(|e| e.values[j]).collect());
        }
        t.push(rmse_col.clone(), evals.iter().map(|e| e.rmse).collect());
        t
    };
    if let Some(s) = &fit.surface {
        let file = if fit.method == Method::Grid {
            "surface.csv"
        } else {
            "coarse_surface.csv"
        };
        caudal_io::write_csv(&dir.join(file), &table_of(&s.points))?;
        if s.axes.len() == 2 {
            let (x, y) = (&s.axes[0], &s.axes[1]);
            // Points are row-major with the second coefficient fastest: z[i][j] at (x[j], y[i])
            // needs y = second coefficient's rows, so transpose.
            let z: Vec<Vec<f64>> = (0..y.len())
                .map(|i| {
                    (0..x.len())
                        .map(|j| s.points[j * y.len() + i].rmse)
                        .collect()
                })
                .collect();
            let svg = if fit.method == Method::Grid {
                "heatmap.svg"
            } else {
                "coarse_heatmap.svg"
            };
            caudal_io::plot_heatmap(
                &dir.join(svg),
                &format!(
                    "mean RMSE of {} (eq. {})",
                    p.id.quantity.name(),
                    p.id.quantity.equation()
                ),
                &format!(
                    "{} {}",
                    fit.coefficients[0].symbol(),
                    fit.coefficients[0].name()
                ),
                x,
                &format!(
                    "{} {}",
                    fit.coefficients[1].symbol(),
                    fit.coefficients[1].name()
                ),
                y,
                &z,
                &format!("RMSE, {}", p.id.quantity.unit()),
            )?;
        }
    }
    if !fit.history.is_empty() {
        caudal_io::write_csv(&dir.join("evaluations.csv"), &table_of(&fit.history))?;
    }
    for i in 0..p.id.cases.len() {
        let sim = p.fitted(&fit.best.values, i)?;
        let col = p.id.quantity.column();
        let t = Table::new()
            .with("t_s", sim.t)
            .with(format!("measured_{col}"), p.data[i].y.clone())
            .with(format!("simulated_{col}"), sim.y);
        caudal_io::write_csv(&dir.join(format!("fit_case_{:02}.csv", i + 1)), &t)?;
    }
    Ok(())
}
