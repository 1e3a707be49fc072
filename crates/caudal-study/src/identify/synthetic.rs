//! Synthetic measurements: the test cases simulated with known coefficients plus Gaussian noise
//! ([`caudal_core::rng`]), so the tool can be tried and tested end to end.

use super::data::interpolate;
use super::spec::round_to_step;
use super::{
    with_coefficients, write_measurement, Coefficient, Identification, IdentifyError, Series,
};
use caudal_core::rng::SeededRng;
use caudal_robots::error::check_range;
use rayon::prelude::*;
use std::path::PathBuf;

/// Options of [`synthesize`].
#[derive(Clone, Debug, PartialEq)]
pub struct SynthOptions {
    /// Standard deviation of the added Gaussian noise, in the quantity's unit.
    pub noise_std: f64,
    /// Seed of the noise (case `i` draws from stream `i + 1` of it).
    pub seed: u64,
    /// Sample rate of the written series, Hz (None: the simulation's samples).
    pub sample_rate_hz: Option<f64>,
}

/// Simulate every case with the coefficients `values` set on the robot, sample and add noise.
pub fn synthesize(
    id: &Identification,
    values: &[(Coefficient, f64)],
    opts: &SynthOptions,
) -> Result<Vec<Series>, IdentifyError> {
    check_range("--noise-std", opts.noise_std, 0.0, 1e6)?;
    if let Some(r) = opts.sample_rate_hz {
        check_range("--sample-rate-hz", r, 1e-3, 1e6)?;
    }
    let robot = with_coefficients(&id.robot, values)?;
    (0..id.cases.len())
        .into_par_iter()
        .map(|i| {
            let sim = id.simulate_with(&robot, i)?;
            let t: Vec<f64> = match opts.sample_rate_hz {
                None => sim.t.clone(),
                Some(r) => {
                    let end = sim.t.last().copied().unwrap_or(0.0);
                    let n = (end * r + 1e-9).floor() as usize;
                    (0..=n)
                        .map(|k| round_to_step(k as f64 / r, 1e-9))
                        .filter(|&t| t <= end)
                        .collect()
                }
            };
            // Case i draws from stream i + 1 of the seed, whatever thread runs it.
            let mut rng = SeededRng::stream(opts.seed, i as u64 + 1);
            let y = t
                .iter()
                .map(|&tq| interpolate(&sim.t, &sim.y, tq) + opts.noise_std * rng.normal())
                .collect();
            Ok(Series { t, y })
        })
        .collect()
}

/// Write synthesized series to the case files named in the identification; returns the paths.
pub fn write_measurements(
    id: &Identification,
    data: &[Series],
) -> Result<Vec<PathBuf>, IdentifyError> {
    id.cases
        .iter()
        .zip(data)
        .map(|(c, s)| write_measurement(&c.file, id.quantity, s).map(|()| c.file.clone()))
        .collect()
}
