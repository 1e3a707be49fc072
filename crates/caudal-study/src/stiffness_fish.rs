//! Validation of the stiffness fish against chapter 4 of the thesis: the L_s = 25 mm speeds
//! (Fig. 4.10), the speed maxima (Fig. 4.11), the CoT minima (Fig. 4.14), the regulation
//! rule L_ss(f) and its speeds and CoT (eqs. 4.47–4.48, Figs. 4.18–4.19), and the trends the
//! text states. The thesis values below are the reference; nothing computed here is taken
//! from them.

use crate::case::{run_robot, Case, StudyError};
use crate::optimize::index_of;
use crate::study::IndexKind;
use caudal_core::Summary;
use caudal_robots::{FishFile, Robot};
use rayon::prelude::*;

/// Frequencies of Figs. 4.11 and 4.14, Hz.
pub const FREQUENCIES_HZ: [f64; 7] = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0];
/// Amplitudes of Sec. 4.4, degrees.
pub const AMPLITUDES_DEG: [f64; 2] = [30.0, 40.0];

/// One simulated point of the grid.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    /// Amplitude, degrees.
    pub amplitude_deg: f64,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Free spring length, mm.
    pub ls_mm: f64,
    /// Steady speed, m/s.
    pub speed: f64,
    /// CoT = P/(m V) (eq. 4.35), J/(m·kg).
    pub cot: f64,
    /// Mean servo power (eq. 4.46), W.
    pub power: f64,
    /// CoT from the servos' electrical power (their DC model), J/(m·kg).
    pub cot_electrical: f64,
}

/// One row of the regulation rule: `(f Hz, L_ss mm, speed m/s, CoT J/(m·kg))`.
pub type RuleRow = (f64, f64, f64, f64);

/// One comparison with the thesis.
#[derive(Clone, Debug)]
pub struct Check {
    /// What is compared.
    pub quantity: String,
    /// Thesis value (as printed).
    pub thesis: String,
    /// caudal's value.
    pub caudal: String,
    /// Relative difference of the main number, if numeric.
    pub relative: Option<f64>,
}

/// The whole comparison.
#[derive(Clone, Debug)]
pub struct FishValidation {
    /// Grid points, `[amplitude][frequency][L_s]`.
    pub grid: Vec<Point>,
    /// L_s values, mm.
    pub ls_mm: Vec<f64>,
    /// Fig. 4.10: speeds at L_s = 25 mm, A = 30°, by frequency.
    pub fig_4_10: Vec<(f64, f64)>,
    /// Comparisons.
    pub checks: Vec<Check>,
    /// L_ss(f) per amplitude: `(A, rows)`.
    pub rule: Vec<(f64, Vec<RuleRow>)>,
}

fn run(fish: &FishFile, a: f64, f: f64, ls_mm: f64, duration: f64) -> Result<Summary, StudyError> {
    let mut fish = fish.clone();
    fish.spring.free_length_m = ls_mm * 1e-3;
    let mut g = fish.gait.clone();
    g.amplitude_deg = a;
    g.frequency_hz = f;
    g.bias_deg = 0.0;
    let mut c = Case::with_gait(g);
    c.duration_s = Some(duration);
    Ok(run_robot(&Robot::new(fish), &c)?.summary)
}

fn rel(c: f64, t: f64) -> Option<f64> {
    Some((c - t) / t)
}

/// Run the grid (`ls_step_mm` apart over the spring's range) and compare.
pub fn validate(
    fish: &FishFile,
    ls_step_mm: f64,
    duration: f64,
    progress: &(dyn Fn() + Sync),
) -> Result<FishValidation, StudyError> {
    let lo = fish.spring.min_free_length_m * 1e3;
    let hi = fish.spring.max_free_length_m * 1e3;
    let n = ((hi - lo) / ls_step_mm).round() as usize;
    let ls_mm: Vec<f64> = (0..=n).map(|k| lo + k as f64 * ls_step_mm).collect();
    let mut jobs = Vec::new();
    for a in AMPLITUDES_DEG {
        for f in FREQUENCIES_HZ {
            for &l in &ls_mm {
                jobs.push((a, f, l));
            }
        }
    }
    let grid: Vec<Point> = jobs
        .par_iter()
        .map(|&(a, f, l)| {
            let s = run(fish, a, f, l, duration);
            progress();
            s.map(|s| Point {
                amplitude_deg: a,
                frequency_hz: f,
                ls_mm: l,
                speed: s.speed,
                cot: s.cot_specific.unwrap_or(f64::NAN),
                power: s.mean_power,
                cot_electrical: s.cot_electrical_specific.unwrap_or(f64::NAN),
            })
        })
        .collect::<Result<_, _>>()?;
    let fig_4_10: Vec<(f64, f64)> = FREQUENCIES_HZ
        .par_iter()
        .map(|&f| run(fish, 30.0, f, 25.0, duration).map(|s| (f, s.speed)))
        .collect::<Result<_, _>>()?;
    let mut checks = Vec::new();
    let at2 = fig_4_10
        .iter()
        .find(|(f, _)| *f == 2.0)
        .map_or(f64::NAN, |p| p.1);
    checks.push(Check {
        quantity: "Fig. 4.10: speed at L_s = 25 mm, 2 Hz (A = 30°, assumed), m/s".into(),
        thesis: "≈ 0.32".into(),
        caudal: format!("{at2:.3} (calibrated: head frontal area)"),
        relative: rel(at2, 0.32),
    });
    let sel = |a: f64| grid.iter().filter(move |p| p.amplitude_deg == a);
    let mut rule = Vec::new();
    for (a, vmax_t, f_t, ls_t, cot_t, fc_t, lsc_t, vss_t, cotss_t, soft_to) in [
        (30.0, 0.58, 4.0, 15.0, 7.5, 2.5, 38.0, 0.56, 8.33, 2.0),
        (40.0, 0.74, 4.0, 12.0, 8.49, 2.5, 36.0, 0.67, 9.53, 1.5),
    ] {
        let best = sel(a)
            .max_by(|x, y| x.speed.total_cmp(&y.speed))
            .copied()
            .ok_or_else(|| StudyError::NoOptimum {
                reason: "the grid is empty".into(),
            })?;
        checks.push(Check {
            quantity: format!("Fig. 4.11: maximum speed at A = {a}°, m/s (f, L_s)"),
            thesis: format!("{vmax_t} ({f_t} Hz, {ls_t} mm)"),
            caudal: format!(
                "{:.3} ({} Hz, {} mm)",
                best.speed, best.frequency_hz, best.ls_mm
            ),
            relative: rel(best.speed, vmax_t),
        });
        let cmin = sel(a)
            .filter(|p| p.cot.is_finite())
            .min_by(|x, y| x.cot.total_cmp(&y.cot))
            .copied()
            .ok_or_else(|| StudyError::NoOptimum {
                reason: "the grid is empty".into(),
            })?;
        checks.push(Check {
            quantity: format!("Fig. 4.14: minimum CoT at A = {a}°, J/(m·kg) (f, L_s)"),
            thesis: format!("{cot_t} ({fc_t} Hz, {lsc_t} mm)"),
            caudal: format!(
                "{:.2} ({} Hz, {} mm)",
                cmin.cot, cmin.frequency_hz, cmin.ls_mm
            ),
            relative: rel(cmin.cot, cot_t),
        });
        let emin = sel(a)
            .filter(|p| p.cot_electrical.is_finite())
            .min_by(|x, y| x.cot_electrical.total_cmp(&y.cot_electrical))
            .copied()
            .ok_or_else(|| StudyError::NoOptimum {
                reason: "the grid is empty".into(),
            })?;
        checks.push(Check {
            quantity: format!(
                "Fig. 4.14 against electrical power (servo DC model): minimum CoT at A = {a}°, J/(m·kg) (f, L_s)"
            ),
            thesis: format!("{cot_t} ({fc_t} Hz, {lsc_t} mm)"),
            caudal: format!(
                "{:.2} ({} Hz, {} mm)",
                emin.cot_electrical, emin.frequency_hz, emin.ls_mm
            ),
            relative: rel(emin.cot_electrical, cot_t),
        });
        // Speed-optimal L_s per frequency, and L_ss(f) by eq. (4.47)–(4.48) normalised per f.
        let mut soft_upto = None;
        let mut per_f = Vec::new();
        for f in FREQUENCIES_HZ {
            let pts: Vec<Point> = sel(a).filter(|p| p.frequency_hz == f).copied().collect();
            let fastest = pts
                .iter()
                .max_by(|x, y| x.speed.total_cmp(&y.speed))
                .copied()
                .ok_or_else(|| StudyError::NoOptimum {
                    reason: "the grid is empty".into(),
                })?;
            if fastest.ls_mm == hi && soft_upto.is_none_or(|u: f64| u == f - 0.5) {
                soft_upto = Some(f);
            }
            let vmax = pts.iter().map(|p| p.speed).fold(0.0, f64::max);
            let cmin = pts
                .iter()
                .map(|p| p.cot)
                .filter(|c| c.is_finite() && *c > 0.0)
                .fold(f64::INFINITY, f64::min);
            let d = |p: &Point| {
                index_of(
                    IndexKind::SpeedCot,
                    0.5,
                    0.5,
                    (vmax, cmin),
                    p.speed,
                    p.power,
                    p.cot,
                )
            };
            let b = pts
                .iter()
                .max_by(|x, y| d(x).total_cmp(&d(y)))
                .copied()
                .ok_or_else(|| StudyError::NoOptimum {
                    reason: "the grid is empty".into(),
                })?;
            per_f.push((f, b.ls_mm, b.speed, b.cot));
        }
        checks.push(Check {
            quantity: format!(
                "Fig. 4.11: speed-optimal L_s = {hi} mm (softest) up to, at A = {a}°"
            ),
            thesis: format!("{soft_to} Hz"),
            caudal: soft_upto.map_or("never".into(), |u| format!("{u} Hz")),
            relative: None,
        });
        let vss = per_f.iter().map(|r| r.2).fold(0.0, f64::max);
        let css = per_f
            .iter()
            .map(|r| r.3)
            .filter(|c| c.is_finite())
            .fold(f64::INFINITY, f64::min);
        checks.push(Check {
            quantity: format!("Fig. 4.19: maximum speed with L_ss(f) at A = {a}°, m/s"),
            thesis: format!("{vss_t}"),
            caudal: format!("{vss:.3}"),
            relative: rel(vss, vss_t),
        });
        checks.push(Check {
            quantity: format!("Fig. 4.19: minimum CoT with L_ss(f) at A = {a}°, J/(m·kg)"),
            thesis: format!("{cotss_t}"),
            caudal: format!("{css:.2}"),
            relative: rel(css, cotss_t),
        });
        rule.push((a, per_f));
    }
    Ok(FishValidation {
        grid,
        ls_mm,
        fig_4_10,
        checks,
        rule,
    })
}
