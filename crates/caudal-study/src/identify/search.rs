//! The two minimisation methods over the box of coefficient ranges: the thesis's grid search
//! and argmin's Nelder–Mead on coordinates scaled to [0, 1].

use super::{Coefficient, Evaluation, IdentifyError, Parameter, Problem, Progress, Start};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Most grid points a grid search accepts.
pub const MAX_GRID_POINTS: usize = 10_000_000;

/// Minimisation method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Brute force over the whole grid (the thesis's method).
    Grid,
    /// Nelder–Mead simplex (argmin).
    NelderMead,
}

impl Method {
    /// Name on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Grid => "grid",
            Method::NelderMead => "nelder-mead",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = IdentifyError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "grid" => Ok(Method::Grid),
            "nelder-mead" | "nelder_mead" => Ok(Method::NelderMead),
            _ => Err(IdentifyError::field("--method", s, "grid or nelder-mead")),
        }
    }
}

/// The evaluated grid: axes and one evaluation per point (last coefficient fastest).
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Grid values of each coefficient.
    pub axes: Vec<Vec<f64>>,
    /// Evaluations in row-major order.
    pub points: Vec<Evaluation>,
}

/// Result of an identification.
#[derive(Clone, Debug)]
pub struct Fit {
    /// Method used.
    pub method: Method,
    /// Coefficients identified.
    pub coefficients: Vec<Coefficient>,
    /// The best point.
    pub best: Evaluation,
    /// Objective evaluations (each simulates every test case once).
    pub evaluations: usize,
    /// Simulations run (evaluations × cases).
    pub simulations: usize,
    /// The grid (grid search) or the coarse start grid (Nelder–Mead), if any.
    pub surface: Option<Surface>,
    /// Every evaluation in order (Nelder–Mead only).
    pub history: Vec<Evaluation>,
    /// Simplex iterations (Nelder–Mead only).
    pub iterations: u64,
    /// Whether Nelder–Mead met its tolerance (always true for the grid).
    pub converged: bool,
}

impl Fit {
    /// The best values as (coefficient, value) pairs.
    pub fn best_pairs(&self) -> Vec<(Coefficient, f64)> {
        self.coefficients
            .iter()
            .copied()
            .zip(self.best.values.iter().copied())
            .collect()
    }
}

/// Index of the smallest objective (NaN last, ties to the first).
fn argmin_eval(points: &[Evaluation]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, e) in points.iter().enumerate() {
        if e.rmse.is_nan() {
            continue;
        }
        if best.is_none_or(|b| e.rmse < points[b].rmse) {
            best = Some(i);
        }
    }
    best.or(if points.is_empty() { None } else { Some(0) })
}

/// Every point of the product of `axes`, last axis fastest.
fn product(axes: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = vec![Vec::new()];
    for ax in axes {
        out = out
            .into_iter()
            .flat_map(|p| {
                ax.iter().map(move |&v| {
                    let mut q = p.clone();
                    q.push(v);
                    q
                })
            })
            .collect();
    }
    out
}

/// Run the chosen method.
pub fn identify(
    problem: &Problem,
    method: Method,
    progress: Option<Progress<'_>>,
) -> Result<Fit, IdentifyError> {
    match method {
        Method::Grid => grid_search(problem, progress),
        Method::NelderMead => nelder_mead(problem, progress),
    }
}

/// Brute force: evaluate every grid point (in parallel) and keep the best.
///
/// Deterministic: the points are evaluated independently and the best is the first minimum in
/// grid order, whatever the thread count. `progress` is called after each point with the
/// number done and the total.
pub fn grid_search(
    problem: &Problem,
    progress: Option<Progress<'_>>,
) -> Result<Fit, IdentifyError> {
    let axes: Vec<Vec<f64>> = problem
        .id
        .parameters
        .iter()
        .map(Parameter::grid_values)
        .collect();
    let total = problem.id.grid_points();
    if total > MAX_GRID_POINTS {
        return Err(IdentifyError::field(
            "coefficient steps",
            format!("{total} grid points"),
            format!("at most {MAX_GRID_POINTS} grid points; use larger steps or nelder-mead"),
        ));
    }
    let points = product(&axes);
    let done = AtomicUsize::new(0);
    let evals = problem.evaluate_many(&points, &done, Some(total), progress)?;
    let b = argmin_eval(&evals).ok_or_else(|| IdentifyError::NoOptimum {
        reason: "the grid is empty".into(),
    })?;
    let n = evals.len();
    Ok(Fit {
        method: Method::Grid,
        coefficients: problem.id.coefficients(),
        best: evals[b].clone(),
        evaluations: n,
        simulations: n * problem.id.cases.len(),
        surface: Some(Surface {
            axes,
            points: evals,
        }),
        history: Vec::new(),
        iterations: 0,
        converged: true,
    })
}

/// The Nelder–Mead cost on scaled coordinates, with a cache of evaluated points.
struct NmCost<'a> {
    problem: &'a Problem,
    scale: f64,
    cache: Mutex<HashMap<Vec<u64>, f64>>,
    history: Mutex<Vec<Evaluation>>,
    error: Mutex<Option<IdentifyError>>,
    done: AtomicUsize,
    progress: Option<Progress<'a>>,
}

impl NmCost<'_> {
    fn physical(&self, x: &[f64]) -> Vec<f64> {
        self.problem
            .id
            .parameters
            .iter()
            .zip(x)
            .map(|(p, &u)| p.from_unit(u))
            .collect()
    }
    fn key(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.clamp(0.0, 1.0).to_bits()).collect()
    }
    fn record(&self, x: &[f64], e: Evaluation) -> f64 {
        let c = e.rmse;
        lock(&self.cache).insert(Self::key(x), c);
        lock(&self.history).push(e);
        let d = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(f) = self.progress {
            f(d, None);
        }
        c
    }
    /// Evaluate several scaled points in parallel and cache them.
    fn prefill(&self, xs: &[Vec<f64>]) -> Result<Vec<Evaluation>, IdentifyError> {
        let phys: Vec<Vec<f64>> = xs.iter().map(|x| self.physical(x)).collect();
        let zero = AtomicUsize::new(0);
        let evals = self.problem.evaluate_many(&phys, &zero, None, None)?;
        for (x, e) in xs.iter().zip(&evals) {
            self.record(x, e.clone());
        }
        Ok(evals)
    }
    fn penalty(x: &[f64]) -> f64 {
        x.iter()
            .map(|&u| {
                let d = if u < 0.0 {
                    -u
                } else if u > 1.0 {
                    u - 1.0
                } else {
                    0.0
                };
                d * d
            })
            .sum::<f64>()
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A shared handle on [`NmCost`] for argmin's executor (which takes the problem by value).
struct NmRef<'a, 'b>(&'a NmCost<'b>);

impl argmin::core::CostFunction for NmRef<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        self.0.cost(x)
    }
}

impl NmCost<'_> {
    fn cost(&self, x: &[f64]) -> Result<f64, argmin::core::Error> {
        let cached = lock(&self.cache).get(&Self::key(x)).copied();
        let raw = match cached {
            Some(c) => c,
            None => match self.problem.evaluate(&self.physical(x), true) {
                Ok(e) => self.record(x, e),
                Err(e) => {
                    let msg = e.to_string();
                    lock(&self.error).get_or_insert(e);
                    return Err(argmin::core::Error::msg(msg));
                }
            },
        };
        let raw = if raw.is_nan() { f64::MAX / 4.0 } else { raw };
        Ok(raw / self.scale + 1e3 * Self::penalty(x))
    }
}

/// Nelder–Mead on the coefficients scaled to [0, 1] (argmin), from the box centre or a coarse
/// grid's best point. Points outside the box are clamped onto it and penalised quadratically.
/// `progress` is called after each evaluation (total unknown).
pub fn nelder_mead(
    problem: &Problem,
    progress: Option<Progress<'_>>,
) -> Result<Fit, IdentifyError> {
    use argmin::core::{Executor, State, TerminationReason, TerminationStatus};
    use argmin::solver::neldermead::NelderMead;

    let spec = &problem.id.nelder_mead;
    let n = problem.id.parameters.len();
    let mut cost = NmCost {
        problem,
        scale: 1.0,
        cache: Mutex::new(HashMap::new()),
        history: Mutex::new(Vec::new()),
        error: Mutex::new(None),
        done: AtomicUsize::new(0),
        progress,
    };
    // Start point.
    let (x0, surface, default_step) = match spec.start {
        Start::Centre => (vec![0.5; n], None, 0.25),
        Start::CoarseGrid => {
            let k = spec.coarse_points;
            let cells: Vec<f64> = (0..k).map(|i| (i as f64 + 0.5) / k as f64).collect();
            let xs = product(&vec![cells.clone(); n]);
            let evals = cost.prefill(&xs)?;
            let b = argmin_eval(&evals).ok_or_else(|| IdentifyError::NoOptimum {
                reason: "the coarse start grid is empty".into(),
            })?;
            let axes = problem
                .id
                .parameters
                .iter()
                .map(|p| cells.iter().map(|&u| p.from_unit(u)).collect())
                .collect();
            (
                xs[b].clone(),
                Some(Surface {
                    axes,
                    points: evals,
                }),
                1.0 / k as f64,
            )
        }
    };
    let step = spec.initial_step.unwrap_or(default_step);
    let mut simplex = vec![x0.clone()];
    for j in 0..n {
        let mut x = x0.clone();
        x[j] = if x[j] + step <= 1.0 {
            x[j] + step
        } else {
            x[j] - step
        };
        simplex.push(x);
    }
    let todo: Vec<Vec<f64>> = simplex
        .iter()
        .filter(|x| !lock(&cost.cache).contains_key(&NmCost::key(x)))
        .cloned()
        .collect();
    cost.prefill(&todo)?;
    let start_cost = lock(&cost.cache)
        .get(&NmCost::key(&x0))
        .copied()
        .unwrap_or(1.0);
    cost.scale = if start_cost.is_finite() && start_cost > 0.0 {
        start_cost
    } else {
        1.0
    };

    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(spec.sd_tolerance)
        .map_err(|e| IdentifyError::Optimizer {
            stage: "Nelder–Mead set-up".into(),
            source: e.into(),
        })?;
    let res = Executor::new(NmRef(&cost), solver)
        .configure(|s| s.max_iters(spec.max_iters))
        .run();
    if let Some(e) = lock(&cost.error).take() {
        return Err(e);
    }
    let res = res.map_err(|e| IdentifyError::Optimizer {
        stage: "Nelder–Mead".into(),
        source: e.into(),
    })?;
    let state = res.state();
    let iterations = state.get_iter();
    let converged = matches!(
        state.get_termination_status(),
        TerminationStatus::Terminated(TerminationReason::SolverConverged)
    );
    let best_x = state
        .get_best_param()
        .cloned()
        .ok_or_else(|| IdentifyError::NoOptimum {
            reason: "Nelder–Mead returned no best point".into(),
        })?;
    let best_values = cost.physical(&best_x);
    let history = std::mem::take(&mut *lock(&cost.history));
    let best = match history.iter().find(|e| e.values == best_values) {
        Some(e) => e.clone(),
        None => problem.evaluate(&best_values, true)?,
    };
    let evaluations = cost.done.load(Ordering::Relaxed);
    Ok(Fit {
        method: Method::NelderMead,
        coefficients: problem.id.coefficients(),
        best,
        evaluations,
        simulations: evaluations * problem.id.cases.len(),
        surface,
        history,
        iterations,
        converged,
    })
}
