//! The objective: mean over the test cases of the RMSE between measured and simulated series
//! (eqs. 3.22, 3.23, 4.34).

use super::data::interpolate;
use super::{Identification, IdentifyError, Series};
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A progress report: evaluations done and, if known, the total.
pub type Progress<'a> = &'a (dyn Fn(usize, Option<usize>) + Sync);

/// The objective of one coefficient set.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Coefficient values, in parameter order.
    pub values: Vec<f64>,
    /// RMSE of each test case, in the quantity's unit.
    pub case_rmse: Vec<f64>,
    /// Mean of the case RMSEs (eqs. 3.22, 3.23, 4.34).
    pub rmse: f64,
}

/// An identification with its measurements: the objective function.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The identification.
    pub id: Identification,
    /// Measured series, one per case.
    pub data: Vec<Series>,
    /// Index of the first compared sample of each case.
    first: Vec<usize>,
}

impl Problem {
    /// Check the measurements against the identification.
    pub fn new(id: Identification, data: Vec<Series>) -> Result<Self, IdentifyError> {
        if data.len() != id.cases.len() {
            return Err(IdentifyError::field(
                "cases",
                data.len(),
                format!("one measured series per case ({} cases)", id.cases.len()),
            ));
        }
        let mut first = Vec::with_capacity(data.len());
        for (c, s) in id.cases.iter().zip(&data) {
            let bad = |reason: String| IdentifyError::Measurement {
                path: c.file.clone(),
                reason,
            };
            if s.t.len() != s.y.len() {
                return Err(bad(format!("{} times but {} values", s.t.len(), s.y.len())));
            }
            if let Some(i) = s.t.iter().chain(&s.y).position(|v| !v.is_finite()) {
                let row = i % s.t.len().max(1);
                return Err(bad(format!(
                    "row {} has a value that is not a finite number",
                    row + 1
                )));
            }
            if let Some(i) = s.t.windows(2).position(|w| w[1] <= w[0]) {
                return Err(bad(format!(
                    "t_s must increase: row {} has t_s = {} after {}",
                    i + 2,
                    s.t[i + 1],
                    s.t[i]
                )));
            }
            if let Some(&t) = s.t.iter().find(|&&t| t < 0.0 || t > id.duration_s + 1e-9) {
                return Err(bad(format!(
                    "t_s = {t} is outside the simulated span 0 ≤ t_s ≤ duration_s = {}",
                    id.duration_s
                )));
            }
            let k = s.t.partition_point(|&t| t < id.compare_from_s);
            if s.t.len() - k < 2 {
                return Err(bad(format!(
                    "fewer than two samples at t_s ≥ compare_from_s = {}",
                    id.compare_from_s
                )));
            }
            first.push(k);
        }
        Ok(Self { id, data, first })
    }

    /// Load an identification file and its measurement files.
    pub fn load(path: &Path) -> Result<Self, IdentifyError> {
        let id = Identification::load(path)?;
        let data = id.load_measurements()?;
        Self::new(id, data)
    }

    /// RMSE of case `i` between the measurement and the simulated series `sim`.
    pub fn rmse(&self, i: usize, sim: &Series) -> f64 {
        let m = &self.data[i];
        let k = self.first[i];
        let n = m.t.len() - k;
        let sum: f64 = (k..m.t.len())
            .map(|j| {
                let e = m.y[j] - interpolate(&sim.t, &sim.y, m.t[j]);
                e * e
            })
            .sum();
        (sum / n as f64).sqrt()
    }

    /// The simulated series of case `i` at `values`, interpolated at the measured times.
    pub fn fitted(&self, values: &[f64], i: usize) -> Result<Series, IdentifyError> {
        let robot = self.id.robot_with(values)?;
        let sim = self.id.simulate_with(&robot, i)?;
        let m = &self.data[i];
        Ok(Series {
            t: m.t.clone(),
            y: m.t
                .iter()
                .map(|&t| interpolate(&sim.t, &sim.y, t))
                .collect(),
        })
    }

    /// The objective at `values` (in parameter order); cases run in parallel if `parallel`.
    pub fn evaluate(&self, values: &[f64], parallel: bool) -> Result<Evaluation, IdentifyError> {
        let robot = self.id.robot_with(values)?;
        let one = |i: usize| -> Result<f64, IdentifyError> {
            let sim = self.id.simulate_with(&robot, i)?;
            Ok(self.rmse(i, &sim))
        };
        let n = self.id.cases.len();
        let case_rmse: Vec<f64> = if parallel {
            (0..n).into_par_iter().map(one).collect::<Result<_, _>>()?
        } else {
            (0..n).map(one).collect::<Result<_, _>>()?
        };
        let rmse = case_rmse.iter().sum::<f64>() / n as f64;
        Ok(Evaluation {
            values: values.to_vec(),
            case_rmse,
            rmse,
        })
    }

    /// Evaluate many points in parallel (cases sequential within a point), in order.
    pub(super) fn evaluate_many(
        &self,
        points: &[Vec<f64>],
        done: &AtomicUsize,
        total: Option<usize>,
        progress: Option<Progress<'_>>,
    ) -> Result<Vec<Evaluation>, IdentifyError> {
        points
            .par_iter()
            .map(|p| {
                let e = self.evaluate(p, false);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(f) = progress {
                    f(d, total);
                }
                e
            })
            .collect()
    }
}
