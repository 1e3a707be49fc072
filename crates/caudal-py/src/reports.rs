//! `caudal.optimize`, `caudal.identify` and `caudal.analyze`: the CLI's commands as
//! functions. Each returns the object the command prints with `--json` (built by the same
//! caudal-study function, so the keys and values are the CLI's), as JSON text, beside the
//! tables the Python layer turns into DataFrames.

use crate::stepping::py_err;
use crate::InputError;
use caudal_lab::analysis::AnalysisSettings;
use caudal_study::experiment::{self, ExperimentError};
use caudal_study::identify::{
    self as ident, Evaluation, Identification, IdentifyError, Method, Problem,
};
use caudal_study::study::Study;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

/// Named columns of floats.
type Columns = Vec<(String, Vec<f64>)>;

fn json_text(v: &serde_json::Value) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

fn identify_err(e: IdentifyError) -> PyErr {
    match e {
        IdentifyError::Simulation { source, .. } => py_err(*source),
        IdentifyError::Optimizer { .. } | IdentifyError::NoOptimum { .. } => {
            PyRuntimeError::new_err(e.to_string())
        }
        other => InputError::new_err(other.to_string()),
    }
}

/// `caudal optimize STUDY [--out DIR] --json`: the result object, as JSON text.
#[pyfunction]
#[pyo3(signature = (path, out=None))]
pub fn optimize(py: Python<'_>, path: PathBuf, out: Option<PathBuf>) -> PyResult<String> {
    let v = py.detach(|| -> Result<serde_json::Value, caudal_study::StudyError> {
        let study = Study::load(&path)?;
        let spec = study.spec.optimize.clone().ok_or_else(|| {
            caudal_study::StudyError::field(
                "optimize",
                "missing",
                format!("{}: an [optimize] table (index, c1, c2)", path.display()),
            )
        })?;
        let o = caudal_study::optimize::optimize(&study, out.as_deref(), &|_, _| {})?;
        if let Some(dir) = &out {
            caudal_study::optimize::write_pareto(dir, &study, &o)?;
        }
        Ok(caudal_study::optimize::optimum_json(&study, &spec, &o))
    });
    json_text(&v.map_err(py_err)?)
}

fn columns_of(names: &[&str], rmse_col: &str, evals: &[Evaluation]) -> Columns {
    let mut c: Columns = names
        .iter()
        .enumerate()
        .map(|(j, n)| (n.to_string(), evals.iter().map(|e| e.values[j]).collect()))
        .collect();
    c.push((rmse_col.to_string(), evals.iter().map(|e| e.rmse).collect()));
    c
}

/// `caudal identify FILE [--method M] [--out DIR] --json`: (result as JSON text, the RMSE
/// surface's columns, the evaluations' columns, one (t, measured, simulated) table per case).
#[pyfunction]
#[pyo3(signature = (path, method="grid", out=None))]
pub fn identify(
    py: Python<'_>,
    path: PathBuf,
    method: &str,
    out: Option<PathBuf>,
) -> PyResult<(String, Columns, Columns, Vec<Columns>)> {
    let method: Method = method.parse().map_err(identify_err)?;
    let r = py.detach(|| -> Result<_, IdentifyError> {
        let id = Identification::load(&path)?;
        let data = id.load_measurements()?;
        let problem = Problem::new(id, data)?;
        let t0 = Instant::now();
        let fit = ident::identify(&problem, method, None)?;
        let wall = t0.elapsed().as_secs_f64();
        let result = ident::identify_json(&path, &problem, &fit, wall);
        if let Some(dir) = &out {
            ident::write_identify_outputs(dir, &problem, &fit, &result)?;
        }
        let rmse_col = ident::rmse_column(&problem);
        let names: Vec<&str> = fit.coefficients.iter().map(|c| c.name()).collect();
        let surface = fit
            .surface
            .as_ref()
            .map(|s| columns_of(&names, &rmse_col, &s.points))
            .unwrap_or_default();
        let history = columns_of(&names, &rmse_col, &fit.history);
        let col = problem.id.quantity.column();
        let mut fits = Vec::new();
        for i in 0..problem.id.cases.len() {
            let sim = problem.fitted(&fit.best.values, i)?;
            fits.push(vec![
                ("t_s".to_string(), sim.t),
                (format!("measured_{col}"), problem.data[i].y.clone()),
                (format!("simulated_{col}"), sim.y),
            ]);
        }
        Ok((result, surface, history, fits))
    });
    let (result, surface, history, fits) = r.map_err(identify_err)?;
    Ok((json_text(&result)?, surface, history, fits))
}

fn experiment_err(e: ExperimentError) -> PyErr {
    match e {
        ExperimentError::Study(s) => py_err(s),
        other => InputError::new_err(other.to_string()),
    }
}

/// `caudal analyze PATH [options] --json`: the object the CLI prints, as JSON text.
#[pyfunction]
#[pyo3(signature = (path, *, mass_kg=None, body_length_m=None, frequency_hz=None,
    lever_ratio=None, body=None, fin_marker=None, max_gap_s=None))]
#[allow(clippy::too_many_arguments)]
pub fn analyze(
    py: Python<'_>,
    path: PathBuf,
    mass_kg: Option<f64>,
    body_length_m: Option<f64>,
    frequency_hz: Option<f64>,
    lever_ratio: Option<f64>,
    body: Option<String>,
    fin_marker: Option<String>,
    max_gap_s: Option<f64>,
) -> PyResult<String> {
    for (name, v) in [
        ("mass_kg", mass_kg),
        ("body_length_m", body_length_m),
        ("frequency_hz", frequency_hz),
        ("lever_ratio", lever_ratio),
        ("max_gap_s", max_gap_s),
    ] {
        if let Some(x) = v {
            if !(x.is_finite() && x > 0.0) {
                return Err(InputError::new_err(format!(
                    "{name} = {x} is out of range: {name} > 0"
                )));
            }
        }
    }
    if !path.exists() {
        return Err(InputError::new_err(format!(
            "{}: no such file or folder",
            path.display()
        )));
    }
    let mut settings = AnalysisSettings {
        body,
        fin_marker,
        frequency_hz,
        mass_kg,
        body_length_m,
        ..AnalysisSettings::default()
    };
    if let Some(g) = max_gap_s {
        settings.max_gap_s = g;
    }
    let label = path.display().to_string();
    let v = py.detach(|| {
        let d = experiment::discover(&path, lever_ratio)?;
        experiment::analyze_all(d, &settings).map(|a| a.json(&label))
    });
    json_text(&v.map_err(experiment_err)?)
}
