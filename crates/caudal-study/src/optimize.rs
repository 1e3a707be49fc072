//! Control and design optimisation over a study's box: the weighted index of eq. (3.25)
//! (speed and actuator power) or eq. (4.47) (speed and CoT), a grid search, a Nelder–Mead
//! refinement (argmin) of the parameters given as ranges, and the speed/power Pareto front
//! that a single weighted index hides.
//!
//! Normalisation (A09): `v_max` and `P_min` (or `CoT_min`) are taken over the study's whole
//! grid, joined by the grids of the studies in `normalise_with` (to compare designs, as
//! Table 3.5 compares tails), and kept fixed during the refinement.

use crate::case::StudyError;
use crate::study::{sweep, IndexKind, OptimizeSpec, Row, Study};
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use serde_json::{json, Map, Value};
use std::path::Path;

/// Result of an optimisation.
#[derive(Clone, Debug)]
pub struct Optimum {
    /// Best parameter values.
    pub best: Vec<(String, f64)>,
    /// Index at the best point.
    pub index: f64,
    /// Speed at the best point, m/s.
    pub speed: f64,
    /// Mean power at the best point (of the `[optimize]` power model), W.
    pub power: f64,
    /// CoT (eq. 3.24) at the best point (of the same power model).
    pub cot: f64,
    /// The grid's best.
    pub grid_best: Vec<(String, f64)>,
    /// Index at the grid's best.
    pub grid_index: f64,
    /// Simulations run (grid plus refinement).
    pub evaluations: usize,
    /// Rows on the speed/power Pareto front (fastest for their power), by increasing power.
    pub pareto: Vec<Row>,
    /// Normalisation `(v_max, P_min or CoT_min)`.
    pub norm: (f64, f64),
    /// All grid rows.
    pub rows: Vec<Row>,
    /// With `per`: the grid optimum of each group, by increasing group value.
    pub groups: Vec<GroupOptimum>,
}

/// The grid optimum within one group of a `per` optimisation.
#[derive(Clone, Debug)]
pub struct GroupOptimum {
    /// Value of the grouping parameter.
    pub value: f64,
    /// Best row of the group.
    pub best: Row,
    /// Its index, normalised within the group.
    pub index: f64,
    /// The group's normalisation.
    pub norm: (f64, f64),
}

/// Grid optima per value of parameter `k` (normalised within each group).
pub fn group_optima(spec: &OptimizeSpec, rows: &[Row], k: usize) -> Vec<GroupOptimum> {
    let mut values: Vec<f64> = rows.iter().map(|r| r.values[k]).collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    values
        .into_iter()
        .filter_map(|v| {
            let group: Vec<Row> = rows.iter().filter(|r| r.values[k] == v).cloned().collect();
            let norm = normalisation(spec, &group);
            let idx = |r: &Row| row_index(spec, norm, r);
            let best = group
                .iter()
                .max_by(|a, b| idx(a).total_cmp(&idx(b)))?
                .clone();
            Some(GroupOptimum {
                value: v,
                index: idx(&best),
                best,
                norm,
            })
        })
        .collect()
}

/// Index of one row given the normalisation.
pub fn index_of(
    kind: IndexKind,
    c1: f64,
    c2: f64,
    norm: (f64, f64),
    speed: f64,
    power: f64,
    cot: f64,
) -> f64 {
    let e = match kind {
        IndexKind::SpeedPower => power,
        IndexKind::SpeedCot => cot,
    };
    if !(speed.is_finite() && e.is_finite() && e > 0.0) {
        return f64::NEG_INFINITY;
    }
    c1 * (speed / norm.0).abs() + c2 * (norm.1 / e).abs() // eqs. (3.25), (4.47)
}

/// Index of a results row under `spec` and normalisation `norm`.
pub fn row_index(spec: &OptimizeSpec, norm: (f64, f64), r: &Row) -> f64 {
    index_of(
        spec.index,
        spec.c1,
        spec.c2,
        norm,
        r.metric("speed_m_s"),
        r.metric(spec.power.power_key()),
        r.metric(spec.power.cot_key()),
    )
}

/// Normalisation over rows: the largest speed and the smallest power (or CoT) of `spec`'s
/// power model.
pub fn normalisation(spec: &OptimizeSpec, rows: &[Row]) -> (f64, f64) {
    let vmax = rows
        .iter()
        .map(|r| r.metric("speed_m_s"))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let key = match spec.index {
        IndexKind::SpeedPower => spec.power.power_key(),
        IndexKind::SpeedCot => spec.power.cot_key(),
    };
    let emin = rows
        .iter()
        .map(|r| r.metric(key))
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    (vmax, emin)
}

/// Rows on the Pareto front of (max speed, min power).
pub fn pareto_front(rows: &[Row]) -> Vec<Row> {
    let mut ok: Vec<&Row> = rows
        .iter()
        .filter(|r| r.metric("speed_m_s").is_finite() && r.metric("mean_power_w").is_finite())
        .collect();
    ok.sort_by(|a, b| {
        a.metric("mean_power_w")
            .total_cmp(&b.metric("mean_power_w"))
            .then(b.metric("speed_m_s").total_cmp(&a.metric("speed_m_s")))
    });
    let mut front = Vec::new();
    let mut best = f64::NEG_INFINITY;
    for r in ok {
        if r.metric("speed_m_s") > best {
            best = r.metric("speed_m_s");
            front.push(r.clone());
        }
    }
    front
}

struct Problem<'a> {
    study: &'a Study,
    fixed: Vec<(String, f64)>,
    names: Vec<String>,
    bounds: Vec<(f64, f64)>,
    spec: OptimizeSpec,
    norm: (f64, f64),
    evals: std::sync::atomic::AtomicUsize,
}

impl Problem<'_> {
    fn named(&self, p: &[f64]) -> Vec<(String, f64)> {
        let mut v = self.fixed.clone();
        for ((n, x), (lo, hi)) in self.names.iter().zip(p).zip(&self.bounds) {
            v.push((n.clone(), x.clamp(*lo, *hi)));
        }
        v
    }
    fn eval(&self, p: &[f64]) -> Row {
        self.evals
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.study.run_values(usize::MAX, &self.named(p))
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        let r = self.eval(p);
        let d = index_of(
            self.spec.index,
            self.spec.c1,
            self.spec.c2,
            self.norm,
            r.metric("speed_m_s"),
            r.metric(self.spec.power.power_key()),
            r.metric(self.spec.power.cot_key()),
        );
        // Outside the box costs more the farther out it is.
        let mut pen = 0.0;
        for (x, (lo, hi)) in p.iter().zip(&self.bounds) {
            pen += (lo - x).max(0.0) + (x - hi).max(0.0);
        }
        Ok(if d.is_finite() { -d + pen } else { 1e3 + pen })
    }
}

/// Grid search over the study (resumable with `out`), then Nelder–Mead over the `range`
/// parameters from the grid's best.
pub fn optimize(
    study: &Study,
    out: Option<&Path>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Optimum, StudyError> {
    let spec = study.spec.optimize.clone().ok_or_else(|| {
        StudyError::field("optimize", "missing", "an [optimize] table with c1 and c2")
    })?;
    let rows = sweep(study, out, progress)?;
    // Normalise over this grid and the grids of the studies named in `normalise_with`.
    let mut pool = rows.clone();
    for other in &spec.normalise_with {
        let o = Study::load(&study.dir.join(other))?;
        let sub = out.map(|d| d.join(format!("normalise-{}", o.spec.name)));
        pool.extend(sweep(&o, sub.as_deref(), &|_, _| {})?);
    }
    let norm = normalisation(&spec, &pool);
    let idx = |r: &Row| row_index(&spec, norm, r);
    let best_row = rows
        .iter()
        .max_by(|a, b| idx(a).total_cmp(&idx(b)))
        .ok_or_else(|| StudyError::NoOptimum {
            reason: "the study has no cases".into(),
        })?
        .clone();
    let names: Vec<String> = study.params.iter().map(|(n, _)| n.clone()).collect();
    let grid_best: Vec<(String, f64)> = names
        .iter()
        .cloned()
        .zip(best_row.values.iter().cloned())
        .collect();
    let grid_index = idx(&best_row);
    let mut result = Optimum {
        best: grid_best.clone(),
        index: grid_index,
        speed: best_row.metric("speed_m_s"),
        power: best_row.metric(spec.power.power_key()),
        cot: best_row.metric(spec.power.cot_key()),
        grid_best: grid_best.clone(),
        grid_index,
        evaluations: rows.len(),
        pareto: pareto_front(&rows),
        norm,
        rows: rows.clone(),
        groups: Vec::new(),
    };
    if let Some(per) = &spec.per {
        let k = study
            .params
            .iter()
            .position(|(n, _)| n == per)
            .ok_or_else(|| {
                StudyError::field(
                    "optimize.per",
                    per,
                    format!(
                        "one of the study's parameters: {}",
                        study
                            .params
                            .iter()
                            .map(|(n, _)| n.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?;
        result.groups = group_optima(&spec, &rows, k);
    }
    // Continuous parameters: those given as ranges.
    let cont: Vec<usize> = study
        .spec
        .parameter
        .iter()
        .enumerate()
        .filter(|(_, p)| p.range.is_some())
        .map(|(i, _)| i)
        .collect();
    if spec.refine && !cont.is_empty() {
        let fixed: Vec<(String, f64)> = (0..names.len())
            .filter(|i| !cont.contains(i))
            .map(|i| (names[i].clone(), best_row.values[i]))
            .collect();
        let bounds: Vec<(f64, f64)> = cont
            .iter()
            .map(|&i| {
                let r = study.spec.parameter[i].range.unwrap_or([0.0, 0.0, 0.0]);
                (r[0], r[1])
            })
            .collect();
        let steps: Vec<f64> = cont
            .iter()
            .map(|&i| study.spec.parameter[i].range.map_or(1.0, |r| r[2]))
            .collect();
        let x0: Vec<f64> = cont.iter().map(|&i| best_row.values[i]).collect();
        let mut simplex = vec![x0.clone()];
        for (j, s) in steps.iter().enumerate() {
            let mut x = x0.clone();
            // Step inwards from the box edge.
            x[j] = if x[j] + s <= bounds[j].1 {
                x[j] + s
            } else {
                x[j] - s
            };
            simplex.push(x);
        }
        let problem = Problem {
            study,
            fixed: fixed.clone(),
            names: cont.iter().map(|&i| names[i].clone()).collect(),
            bounds: bounds.clone(),
            spec: spec.clone(),
            norm,
            evals: std::sync::atomic::AtomicUsize::new(0),
        };
        let (prob, p) = refine(problem, simplex, spec.max_iterations)?;
        let r = prob.eval(&p);
        let d = idx(&r);
        result.evaluations += prob.evals.load(std::sync::atomic::Ordering::Relaxed);
        if d > result.index {
            let named = prob.named(&p);
            // Keep the study's parameter order.
            result.best = names
                .iter()
                .map(|n| {
                    let v = named
                        .iter()
                        .find(|(m, _)| m == n)
                        .map_or(f64::NAN, |(_, v)| *v);
                    (n.clone(), v)
                })
                .collect();
            result.index = d;
            result.speed = r.metric("speed_m_s");
            result.power = r.metric(spec.power.power_key());
            result.cot = r.metric(spec.power.cot_key());
        }
    }
    Ok(result)
}

/// Nelder–Mead (argmin) from `simplex` for at most `max_iters` iterations: the problem back
/// and the best point. An optimiser failure is an error, not a silently kept grid optimum.
fn refine<P>(
    problem: P,
    simplex: Vec<Vec<f64>>,
    max_iters: u64,
) -> Result<(P, Vec<f64>), StudyError>
where
    P: CostFunction<Param = Vec<f64>, Output = f64>,
{
    const STAGE: &str = "Nelder–Mead refinement";
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-6)
        .map_err(|e| StudyError::optimizer(STAGE, e))?;
    let res = Executor::new(problem, solver)
        .configure(|s| s.max_iters(max_iters))
        .run()
        .map_err(|e| StudyError::optimizer(STAGE, e))?;
    let best = res.state().get_best_param().cloned();
    match (res.problem.problem, best) {
        (Some(p), Some(x)) => Ok((p, x)),
        _ => Err(StudyError::NoOptimum {
            reason: format!("{STAGE} returned no best point"),
        }),
    }
}

/// A JSON number, or null when not finite.
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// The result object of `caudal optimize --json`: the best parameters and index, the grid's
/// best, the normalisation, the Pareto front of speed against power and the optimum per group.
pub fn optimum_json(study: &Study, spec: &OptimizeSpec, o: &Optimum) -> Value {
    let to_map = |v: &[(String, f64)]| {
        let mut m = Map::new();
        for (k, x) in v {
            m.insert(k.clone(), num(*x));
        }
        Value::Object(m)
    };
    let pareto: Vec<Value> = o
        .pareto
        .iter()
        .map(|r| {
            let mut m = Map::new();
            for ((n, _), v) in study.params.iter().zip(&r.values) {
                m.insert(n.clone(), num(*v));
            }
            m.insert("speed_m_s".into(), num(r.metric("speed_m_s")));
            m.insert("mean_power_w".into(), num(r.metric("mean_power_w")));
            Value::Object(m)
        })
        .collect();
    json!({
        "best": to_map(&o.best),
        "index": o.index,
        "speed_m_s": o.speed,
        "mean_power_w": o.power,
        "cot": num(o.cot),
        "grid_best": to_map(&o.grid_best),
        "grid_index": o.grid_index,
        "evaluations": o.evaluations,
        "index_kind": format!("{:?}", spec.index),
        "c1": spec.c1,
        "c2": spec.c2,
        "v_max_m_s": o.norm.0,
        "p_min": o.norm.1,
        "pareto": pareto,
        "per": o.groups.iter().map(|g| {
            let mut best = Map::new();
            for ((n, _), v) in study.params.iter().zip(&g.best.values) {
                best.insert(n.clone(), num(*v));
            }
            json!({
                "value": g.value,
                "best": Value::Object(best),
                "index": num(g.index),
                "speed_m_s": num(g.best.metric("speed_m_s")),
                "mean_power_w": num(g.best.metric("mean_power_w")),
                "cot_j_per_m_kg": num(g.best.metric("cot_j_per_m_kg")),
            })
        }).collect::<Vec<_>>(),
    })
}

/// Write the Pareto front as `dir/pareto.csv` (the parameters, `speed_m_s`, `mean_power_w`).
pub fn write_pareto(dir: &Path, study: &Study, o: &Optimum) -> Result<(), StudyError> {
    let mut t = caudal_io::Table::new();
    for (i, (n, _)) in study.params.iter().enumerate() {
        t.push(n.clone(), o.pareto.iter().map(|r| r.values[i]).collect());
    }
    t.push(
        "speed_m_s",
        o.pareto.iter().map(|r| r.metric("speed_m_s")).collect(),
    );
    t.push(
        "mean_power_w",
        o.pareto.iter().map(|r| r.metric("mean_power_w")).collect(),
    );
    caudal_io::write_csv(&dir.join("pareto.csv"), &t)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bowl around the origin whose cost fails near its bottom (after the start simplex,
    /// which argmin requires to evaluate), as an error inside the optimiser would.
    struct FailsNearTheBottom;

    impl CostFunction for FailsNearTheBottom {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
            if p.iter().any(|x| *x < 0.5) {
                Err(argmin::core::Error::msg("cost failed at the probe point"))
            } else {
                Ok(p.iter().map(|x| x * x).sum())
            }
        }
    }

    /// A bowl: the refinement converges to its bottom.
    struct Bowl;

    impl CostFunction for Bowl {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
            Ok(p.iter().map(|x| (x - 0.3) * (x - 0.3)).sum())
        }
    }

    #[test]
    fn optimizer_error_is_propagated_not_dropped() {
        let simplex = vec![vec![1.0, 1.0], vec![2.0, 1.0], vec![1.0, 2.0]];
        let e = refine(FailsNearTheBottom, simplex, 50)
            .err()
            .expect("the optimiser's error reaches the caller");
        assert!(matches!(e, StudyError::Optimizer { .. }), "{e:?}");
        let msg = e.to_string();
        assert!(
            msg.contains("Nelder–Mead refinement")
                && msg.contains("cost failed at the probe point"),
            "{msg}"
        );
    }

    #[test]
    fn refinement_finds_the_bottom_of_a_bowl() {
        let simplex = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.0, 1.0]];
        let (_, x) = refine(Bowl, simplex, 500).expect("refine");
        assert!(x.iter().all(|v| (v - 0.3).abs() < 1e-2), "{x:?}");
    }
}
