//! Validation of the robotic tadpole against chapter 3 of the thesis: Table 3.4 (maximum
//! steady speed of each tail at 1.1–2.0 Hz over A ∈ [20°, 40°], ξ ∈ [30°, 90°]), the N3
//! optimum of Sec. 3.5 (A = 32°, f = 2 Hz, ξ = 30°: 0.54 m/s, CoT 0.85 from electrical
//! power) and the trends of Sec. 3.5.
//!
//! The thesis values below are the reference to compare with; nothing computed here is
//! taken from them.

use crate::case::{run_case, Case, StudyError};
use caudal_core::Summary;
use caudal_robots::{GaitSpec, RobotFile};
use rayon::prelude::*;

/// Tails of Fig. 3.8.
pub const TAILS: [&str; 4] = ["N2", "N3", "N4", "N5"];
/// Frequencies of Table 3.4, Hz.
pub const FREQUENCIES_HZ: [f64; 4] = [1.1, 1.4, 1.7, 2.0];
/// Table 3.4 of the thesis: simulated maximum steady speed, m/s, `[tail][frequency]`.
pub const TABLE_3_4_M_S: [[f64; 4]; 4] = [
    [0.41, 0.46, 0.50, 0.53],
    [0.42, 0.48, 0.53, 0.57],
    [0.39, 0.46, 0.51, 0.56],
    [0.31, 0.38, 0.45, 0.51],
];
/// Sec. 3.5: speed and CoT (eq. 3.24, electrical power) of N3 at its optimum.
pub const N3_OPTIMUM: (f64, f64) = (0.54, 0.85);
/// The N3 optimum's controls (Table 3.5): A, f, ξ.
pub const N3_OPTIMUM_CONTROLS: (f64, f64, f64) = (32.0, 2.0, 30.0);

/// Sweep grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Amplitudes, degrees.
    pub amplitude_deg: Vec<f64>,
    /// Phase lags, degrees.
    pub phase_lag_deg: Vec<f64>,
    /// Simulated time per case, s.
    pub duration_s: f64,
}

impl Grid {
    /// The default grid: 5 × 5 points on the thesis's box.
    pub fn standard() -> Self {
        Self {
            amplitude_deg: vec![20.0, 25.0, 30.0, 35.0, 40.0],
            phase_lag_deg: vec![30.0, 45.0, 60.0, 75.0, 90.0],
            duration_s: 20.0,
        }
    }
    /// A coarse grid for quick checks.
    pub fn quick() -> Self {
        Self {
            amplitude_deg: vec![30.0, 40.0],
            phase_lag_deg: vec![30.0, 90.0],
            duration_s: 12.0,
        }
    }
}

/// One simulated grid point.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Tail index into [`TAILS`].
    pub tail: usize,
    /// Frequency index into [`FREQUENCIES_HZ`].
    pub freq: usize,
    /// Amplitude, degrees.
    pub amplitude_deg: f64,
    /// Phase lag, degrees.
    pub phase_lag_deg: f64,
    /// Metrics.
    pub summary: Summary,
}

/// Result of the validation.
#[derive(Clone, Debug)]
pub struct Validation {
    /// Every grid point.
    pub points: Vec<Point>,
    /// Maximum speed per tail and frequency, with its (A, ξ): `[tail][freq]`.
    pub max_speed: [[(f64, f64, f64); 4]; 4],
    /// N3 at its optimum.
    pub n3_optimum: Summary,
    /// Grid used.
    pub grid: Grid,
}

impl Validation {
    /// Relative error of each Table 3.4 entry.
    pub fn table_errors(&self) -> [[f64; 4]; 4] {
        let mut e = [[0.0; 4]; 4];
        for (t, row) in e.iter_mut().enumerate() {
            for (f, v) in row.iter_mut().enumerate() {
                *v = (self.max_speed[t][f].0 - TABLE_3_4_M_S[t][f]) / TABLE_3_4_M_S[t][f];
            }
        }
        e
    }
    /// Whether N3 is the fastest tail at every frequency (Sec. 3.5).
    pub fn n3_fastest(&self) -> [bool; 4] {
        let mut out = [false; 4];
        for (f, o) in out.iter_mut().enumerate() {
            let v3 = self.max_speed[1][f].0;
            *o = (0..4).all(|t| t == 1 || self.max_speed[t][f].0 <= v3);
        }
        out
    }
    /// Speed at the largest phase lag (max over amplitude) per tail and frequency.
    pub fn speed_at_max_lag(&self) -> [[f64; 4]; 4] {
        let lag = self
            .grid
            .phase_lag_deg
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        let mut out = [[0.0f64; 4]; 4];
        for p in &self.points {
            if p.phase_lag_deg == lag {
                let v = &mut out[p.tail][p.freq];
                *v = (*v).max(p.summary.speed);
            }
        }
        out
    }
}

/// Run the validation on the four tail files (N2..N5, in that order). `progress` is called
/// once per finished case.
pub fn validate(
    tails: &[RobotFile; 4],
    grid: &Grid,
    progress: &(dyn Fn() + Sync),
) -> Result<Validation, StudyError> {
    let mut jobs = Vec::new();
    for t in 0..4 {
        for f in 0..4 {
            for &a in &grid.amplitude_deg {
                for &x in &grid.phase_lag_deg {
                    jobs.push((t, f, a, x));
                }
            }
        }
    }
    let run = |t: usize, a: f64, f: f64, x: f64| -> Result<Summary, StudyError> {
        let file = &tails[t];
        let gait = GaitSpec {
            amplitude_deg: a,
            frequency_hz: f,
            phase_lag_deg: x,
            bias_deg: 0.0,
            ..file.gait.clone()
        };
        let mut case = Case::with_gait(gait);
        case.duration_s = Some(grid.duration_s);
        let out = run_case(file, &case)?;
        progress();
        Ok(out.summary)
    };
    let points: Result<Vec<Point>, StudyError> = jobs
        .par_iter()
        .map(|&(t, f, a, x)| {
            run(t, a, FREQUENCIES_HZ[f], x).map(|summary| Point {
                tail: t,
                freq: f,
                amplitude_deg: a,
                phase_lag_deg: x,
                summary,
            })
        })
        .collect();
    let points = points?;
    let mut max_speed = [[(0.0, 0.0, 0.0); 4]; 4];
    for p in &points {
        let m = &mut max_speed[p.tail][p.freq];
        if p.summary.speed > m.0 {
            *m = (p.summary.speed, p.amplitude_deg, p.phase_lag_deg);
        }
    }
    let (a, f, x) = N3_OPTIMUM_CONTROLS;
    let n3_optimum = run(1, a, f, x)?;
    Ok(Validation {
        points,
        max_speed,
        n3_optimum,
        grid: grid.clone(),
    })
}
