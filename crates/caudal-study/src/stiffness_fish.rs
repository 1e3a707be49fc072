//! Validation of the stiffness fish against chapter 4 of the thesis: the L_s = 25 mm speeds
//! (Fig. 4.10), the speed maxima (Fig. 4.11), the CoT minima (Fig. 4.14), the regulation
//! rule L_ss(f) and its speeds and CoT (eqs. 4.47–4.48, Figs. 4.18–4.19), and the trends the
//! text states. The thesis values below are the reference; nothing computed here is taken
//! from them.
//!
//! Every case swims a fixed number of beat cycles ([`DEFAULT_CYCLES`]) rather than fixed
//! seconds, so that 1 Hz is as settled as 4 Hz. The one calibrated value of the robot file,
//! the head's axial drag area, is reproducible here: [`calibrate_head_area`] solves for it by
//! bisection on the speed at a calibration point, and [`READINGS`] lists the readings of the
//! thesis that pick that point (Fig. 4.10 at A = 30° or 40°, or a Fig. 4.11 maximum);
//! [`score`] rates a validation against every speed reference at once.

use crate::case::{cycles_duration, run_robot, Case, StudyError};
use crate::optimize::index_of;
use crate::study::{IndexKind, PowerModel};
use caudal_core::Summary;
use caudal_robots::{FishFile, Robot};
use rayon::prelude::*;

/// Frequencies of Figs. 4.11 and 4.14, Hz.
pub const FREQUENCIES_HZ: [f64; 7] = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0];
/// Amplitudes of Sec. 4.4, degrees.
pub const AMPLITUDES_DEG: [f64; 2] = [30.0, 40.0];
/// Beat cycles each case swims: the slowest case (1 Hz, L_s = 5 mm) is then within 1 % of its
/// 100-cycle speed, where 12 s left 1-Hz speeds 7–11 % short.
pub const DEFAULT_CYCLES: f64 = 40.0;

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
    /// CoT = P/(m V) (eq. 4.35) with the mechanical power of eq. (4.46), J/(m·kg).
    pub cot: f64,
    /// Mean servo power (eq. 4.46), W.
    pub power: f64,
    /// CoT from the servos' electrical power (their DC model), J/(m·kg).
    pub cot_electrical: f64,
    /// Mean electrical power of the servos, W.
    pub power_electrical: f64,
}

impl Point {
    /// CoT (J/(m·kg)) and mean power (W) under power model `m`.
    pub fn cot_power(&self, m: PowerModel) -> (f64, f64) {
        match m {
            PowerModel::Mechanical => (self.cot, self.power),
            PowerModel::Electrical => (self.cot_electrical, self.power_electrical),
        }
    }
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

/// How a validation runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// L_s grid step, mm.
    pub ls_step_mm: f64,
    /// Beat cycles per case.
    pub cycles: f64,
    /// The power of the CoT that the regulation rule (eq. 4.47) and Fig. 4.19 use.
    pub rule_power: PowerModel,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            ls_step_mm: 1.0,
            cycles: DEFAULT_CYCLES,
            rule_power: PowerModel::Mechanical,
        }
    }
}

/// What one amplitude's grid gives.
#[derive(Clone, Debug)]
pub struct AmplitudeResult {
    /// Amplitude, degrees.
    pub amplitude_deg: f64,
    /// The fastest point (Fig. 4.11's maximum).
    pub fastest: Point,
    /// The point of least mechanical CoT (Fig. 4.14).
    pub cheapest: Point,
    /// The point of least electrical CoT.
    pub cheapest_electrical: Point,
    /// The highest frequency up to which the softest spring is the fastest (from 1 Hz on).
    pub soft_up_to_hz: Option<f64>,
    /// L_ss(f) (eq. 4.48) under the settings' power model.
    pub rule: Vec<RuleRow>,
    /// Largest speed along L_ss(f) (Fig. 4.19(a)), m/s.
    pub rule_speed_max: f64,
    /// Least CoT along L_ss(f) (Fig. 4.19(b)) under the settings' power model, J/(m·kg).
    pub rule_cot_min: f64,
}

/// The whole comparison.
#[derive(Clone, Debug)]
pub struct FishValidation {
    /// How it ran.
    pub settings: Settings,
    /// The head's axial area of the robot that ran, m².
    pub head_area_x_m2: f64,
    /// Grid points, `[amplitude][frequency][L_s]`.
    pub grid: Vec<Point>,
    /// L_s values, mm.
    pub ls_mm: Vec<f64>,
    /// Fig. 4.10: speeds at L_s = 25 mm by frequency, `(f, speed at 30°, speed at 40°)`.
    pub fig_4_10: Vec<(f64, f64, f64)>,
    /// Per amplitude, in [`AMPLITUDES_DEG`] order.
    pub amplitudes: Vec<AmplitudeResult>,
    /// Comparisons.
    pub checks: Vec<Check>,
    /// L_ss(f) per amplitude: `(A, rows)`.
    pub rule: Vec<(f64, Vec<RuleRow>)>,
}

fn fish_at(fish: &FishFile, ls_mm: f64) -> FishFile {
    let mut fish = fish.clone();
    fish.spring.free_length_m = ls_mm * 1e-3;
    fish
}

/// Swim `fish` at amplitude `a` (°), frequency `f` (Hz) and free length `ls_mm` for `cycles`
/// beats from rest; its summary.
pub fn run_point(
    fish: &FishFile,
    a: f64,
    f: f64,
    ls_mm: f64,
    cycles: f64,
) -> Result<Summary, StudyError> {
    let fish = fish_at(fish, ls_mm);
    let mut g = fish.gait.clone();
    g.amplitude_deg = a;
    g.frequency_hz = f;
    g.bias_deg = 0.0;
    let mut c = Case::with_gait(g);
    c.duration_s = Some(cycles_duration("cycles", cycles, f)?);
    Ok(run_robot(&Robot::new(fish), &c)?.summary)
}

fn rel(c: f64, t: f64) -> Option<f64> {
    Some((c - t) / t)
}

fn empty() -> StudyError {
    StudyError::NoOptimum {
        reason: "the grid is empty".into(),
    }
}

/// The L_s grid of `fish`, mm.
pub fn ls_grid_mm(fish: &FishFile, step_mm: f64) -> Vec<f64> {
    let lo = fish.spring.min_free_length_m * 1e3;
    let hi = fish.spring.max_free_length_m * 1e3;
    let n = ((hi - lo) / step_mm + 1e-9).floor() as usize;
    (0..=n).map(|k| lo + k as f64 * step_mm).collect()
}

/// Analyse amplitude `a` of a grid whose largest free length is `hi` mm, with the regulation
/// rule's CoT under power model `power`.
pub fn analyse(
    grid: &[Point],
    a: f64,
    hi: f64,
    power: PowerModel,
) -> Result<AmplitudeResult, StudyError> {
    let sel = || grid.iter().filter(move |p| p.amplitude_deg == a);
    let fastest = sel()
        .max_by(|x, y| x.speed.total_cmp(&y.speed))
        .copied()
        .ok_or_else(empty)?;
    let least = |m: PowerModel| {
        sel()
            .filter(|p| p.cot_power(m).0.is_finite())
            .min_by(|x, y| x.cot_power(m).0.total_cmp(&y.cot_power(m).0))
            .copied()
            .ok_or_else(empty)
    };
    let cheapest = least(PowerModel::Mechanical)?;
    let cheapest_electrical = least(PowerModel::Electrical)?;
    let mut soft_up_to_hz = None;
    let mut rule = Vec::new();
    for f in FREQUENCIES_HZ {
        let pts: Vec<Point> = sel().filter(|p| p.frequency_hz == f).copied().collect();
        let best = pts
            .iter()
            .max_by(|x, y| x.speed.total_cmp(&y.speed))
            .copied()
            .ok_or_else(empty)?;
        if best.ls_mm == hi && soft_up_to_hz.is_none_or(|u: f64| u == f - 0.5) {
            soft_up_to_hz = Some(f);
        }
        // L_ss(f) by eqs. (4.47)–(4.48), normalised per (A, f) (A09).
        let vmax = pts.iter().map(|p| p.speed).fold(0.0, f64::max);
        let cmin = pts
            .iter()
            .map(|p| p.cot_power(power).0)
            .filter(|c| c.is_finite() && *c > 0.0)
            .fold(f64::INFINITY, f64::min);
        let d = |p: &Point| {
            let (c, w) = p.cot_power(power);
            index_of(IndexKind::SpeedCot, 0.5, 0.5, (vmax, cmin), p.speed, w, c)
        };
        let b = pts
            .iter()
            .max_by(|x, y| d(x).total_cmp(&d(y)))
            .copied()
            .ok_or_else(empty)?;
        rule.push((f, b.ls_mm, b.speed, b.cot_power(power).0));
    }
    let rule_speed_max = rule.iter().map(|r| r.2).fold(0.0, f64::max);
    let rule_cot_min = rule
        .iter()
        .map(|r| r.3)
        .filter(|c| c.is_finite())
        .fold(f64::INFINITY, f64::min);
    Ok(AmplitudeResult {
        amplitude_deg: a,
        fastest,
        cheapest,
        cheapest_electrical,
        soft_up_to_hz,
        rule,
        rule_speed_max,
        rule_cot_min,
    })
}

/// The thesis's chapter-4 numbers for one amplitude.
struct Thesis {
    a: f64,
    vmax: f64,
    f_vmax: f64,
    ls_vmax: f64,
    cot: f64,
    f_cot: f64,
    ls_cot: f64,
    v_rule: f64,
    cot_rule: f64,
    soft_to: f64,
}

/// Figs. 4.11, 4.14, 4.19 (Sec. 4.4.1, 4.4.2, 4.4.4).
const THESIS: [Thesis; 2] = [
    Thesis {
        a: 30.0,
        vmax: 0.58,
        f_vmax: 4.0,
        ls_vmax: 15.0,
        cot: 7.5,
        f_cot: 2.5,
        ls_cot: 38.0,
        v_rule: 0.56,
        cot_rule: 8.33,
        soft_to: 2.0,
    },
    Thesis {
        a: 40.0,
        vmax: 0.74,
        f_vmax: 4.0,
        ls_vmax: 12.0,
        cot: 8.49,
        f_cot: 2.5,
        ls_cot: 36.0,
        v_rule: 0.67,
        cot_rule: 9.53,
        soft_to: 1.5,
    },
];

/// Fig. 4.10: the simulated mean speed at L_s = 25 mm, 2 Hz, m/s (Sec. 4.3).
pub const FIG_4_10_SPEED: f64 = 0.32;

/// Run the grid and compare.
pub fn validate(
    fish: &FishFile,
    settings: Settings,
    progress: &(dyn Fn() + Sync),
) -> Result<FishValidation, StudyError> {
    let ls_mm = ls_grid_mm(fish, settings.ls_step_mm);
    let hi = *ls_mm.last().ok_or_else(empty)?;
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
            let s = run_point(fish, a, f, l, settings.cycles);
            progress();
            s.map(|s| Point {
                amplitude_deg: a,
                frequency_hz: f,
                ls_mm: l,
                speed: s.speed,
                cot: s.cot_specific.unwrap_or(f64::NAN),
                power: s.mean_power,
                cot_electrical: s.cot_electrical_specific.unwrap_or(f64::NAN),
                power_electrical: s.electrical_power,
            })
        })
        .collect::<Result<_, _>>()?;
    let fig_4_10: Vec<(f64, f64, f64)> = FREQUENCIES_HZ
        .par_iter()
        .map(|&f| {
            let v30 = run_point(fish, 30.0, f, 25.0, settings.cycles)?.speed;
            let v40 = run_point(fish, 40.0, f, 25.0, settings.cycles)?.speed;
            Ok((f, v30, v40))
        })
        .collect::<Result<_, StudyError>>()?;
    let mut checks = Vec::new();
    let at2 = fig_4_10
        .iter()
        .find(|(f, _, _)| *f == 2.0)
        .map_or((f64::NAN, f64::NAN), |p| (p.1, p.2));
    for (a, v) in [(30.0, at2.0), (40.0, at2.1)] {
        checks.push(Check {
            quantity: format!(
                "Fig. 4.10: speed at L_s = 25 mm, 2 Hz (amplitude not stated; A = {a}°), m/s"
            ),
            thesis: format!("≈ {FIG_4_10_SPEED}"),
            caudal: format!("{v:.3}"),
            relative: rel(v, FIG_4_10_SPEED),
        });
    }
    let mut amplitudes = Vec::new();
    let mut rule = Vec::new();
    let pw = match settings.rule_power {
        PowerModel::Mechanical => "mechanical",
        PowerModel::Electrical => "electrical",
    };
    for t in &THESIS {
        let r = analyse(&grid, t.a, hi, settings.rule_power)?;
        let a = t.a;
        checks.push(Check {
            quantity: format!("Fig. 4.11: maximum speed at A = {a}°, m/s (f, L_s)"),
            thesis: format!("{} ({} Hz, {} mm)", t.vmax, t.f_vmax, t.ls_vmax),
            caudal: format!(
                "{:.3} ({} Hz, {} mm)",
                r.fastest.speed, r.fastest.frequency_hz, r.fastest.ls_mm
            ),
            relative: rel(r.fastest.speed, t.vmax),
        });
        checks.push(Check {
            quantity: format!("Fig. 4.14: minimum CoT at A = {a}°, J/(m·kg) (f, L_s)"),
            thesis: format!("{} ({} Hz, {} mm)", t.cot, t.f_cot, t.ls_cot),
            caudal: format!(
                "{:.2} ({} Hz, {} mm)",
                r.cheapest.cot, r.cheapest.frequency_hz, r.cheapest.ls_mm
            ),
            relative: rel(r.cheapest.cot, t.cot),
        });
        let e = r.cheapest_electrical;
        checks.push(Check {
            quantity: format!(
                "Fig. 4.14 against electrical power (servo DC model): minimum CoT at A = {a}°, J/(m·kg) (f, L_s)"
            ),
            thesis: format!("{} ({} Hz, {} mm)", t.cot, t.f_cot, t.ls_cot),
            caudal: format!(
                "{:.2} ({} Hz, {} mm)",
                e.cot_electrical, e.frequency_hz, e.ls_mm
            ),
            relative: rel(e.cot_electrical, t.cot),
        });
        checks.push(Check {
            quantity: format!(
                "Fig. 4.11: speed-optimal L_s = {hi} mm (softest) up to, at A = {a}°"
            ),
            thesis: format!("{} Hz", t.soft_to),
            caudal: r
                .soft_up_to_hz
                .map_or("never".into(), |u| format!("{u} Hz")),
            relative: None,
        });
        checks.push(Check {
            quantity: format!("Fig. 4.19: maximum speed with L_ss(f) ({pw} CoT) at A = {a}°, m/s"),
            thesis: format!("{}", t.v_rule),
            caudal: format!("{:.3}", r.rule_speed_max),
            relative: rel(r.rule_speed_max, t.v_rule),
        });
        checks.push(Check {
            quantity: format!(
                "Fig. 4.19: minimum CoT with L_ss(f) ({pw} CoT) at A = {a}°, J/(m·kg)"
            ),
            thesis: format!("{}", t.cot_rule),
            caudal: format!("{:.2}", r.rule_cot_min),
            relative: rel(r.rule_cot_min, t.cot_rule),
        });
        rule.push((a, r.rule.clone()));
        amplitudes.push(r);
    }
    Ok(FishValidation {
        settings,
        head_area_x_m2: fish.head.area_x_m2,
        grid,
        ls_mm,
        fig_4_10,
        amplitudes,
        checks,
        rule,
    })
}

/// A point that fixes the one calibrated value: the robot swims `speed_m_s` at amplitude
/// `amplitude_deg`, frequency `frequency_hz` and free length `ls_mm`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// Short name.
    pub name: &'static str,
    /// Where the thesis gives the speed.
    pub source: &'static str,
    /// Amplitude, degrees.
    pub amplitude_deg: f64,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Free spring length, mm.
    pub ls_mm: f64,
    /// Target speed, m/s.
    pub speed_m_s: f64,
}

/// The readings of chapter 4 that can fix the head's drag area: Fig. 4.10's 0.32 m/s at
/// L_s = 25 mm, 2 Hz at either amplitude of Sec. 4.4 (the thesis does not say which), or one
/// of Fig. 4.11's maxima (then Fig. 4.10 is a prediction).
pub const READINGS: [Reading; 4] = [
    Reading {
        name: "fig-4.10-a30",
        source: "Fig. 4.10, A = 30°",
        amplitude_deg: 30.0,
        frequency_hz: 2.0,
        ls_mm: 25.0,
        speed_m_s: FIG_4_10_SPEED,
    },
    Reading {
        name: "fig-4.10-a40",
        source: "Fig. 4.10, A = 40°",
        amplitude_deg: 40.0,
        frequency_hz: 2.0,
        ls_mm: 25.0,
        speed_m_s: FIG_4_10_SPEED,
    },
    Reading {
        name: "fig-4.11-a30-max",
        source: "Fig. 4.11(a) maximum, 4 Hz, 15 mm",
        amplitude_deg: 30.0,
        frequency_hz: 4.0,
        ls_mm: 15.0,
        speed_m_s: 0.58,
    },
    Reading {
        name: "fig-4.11-a40-max",
        source: "Fig. 4.11(b) maximum, 4 Hz, 12 mm",
        amplitude_deg: 40.0,
        frequency_hz: 4.0,
        ls_mm: 12.0,
        speed_m_s: 0.74,
    },
];

/// The outcome of [`calibrate_head_area`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// The reading calibrated to.
    pub reading: Reading,
    /// The head's axial drag area, m².
    pub area_x_m2: f64,
    /// The speed at the reading's point with that area, m/s.
    pub speed_m_s: f64,
    /// Bisection steps taken.
    pub iterations: usize,
}

/// Bracket of the head's axial drag area searched by [`calibrate_head_area`], m²: from a
/// hundredth of the frontal ellipse to seven times the wetted surface.
pub const AREA_BRACKET_M2: (f64, f64) = (1e-4, 0.5);

/// Solve for the head's axial drag area (`head.area_x_m2`, the reference area of C_f0) that
/// makes `fish` swim `reading.speed_m_s` at the reading's point, by bisection on the
/// logarithm of the area (the speed falls monotonically as the area grows) until the speed is
/// within `tolerance_m_s` of the target. Each evaluation swims `cycles` beats from rest.
pub fn calibrate_head_area(
    fish: &FishFile,
    reading: &Reading,
    cycles: f64,
    tolerance_m_s: f64,
) -> Result<Calibration, StudyError> {
    if !(tolerance_m_s.is_finite() && tolerance_m_s > 0.0) {
        return Err(StudyError::field(
            "tolerance_m_s",
            tolerance_m_s,
            "a positive speed tolerance",
        ));
    }
    let speed = |area: f64| {
        let mut f = fish.clone();
        f.head.area_x_m2 = area;
        run_point(
            &f,
            reading.amplitude_deg,
            reading.frequency_hz,
            reading.ls_mm,
            cycles,
        )
        .map(|s| s.speed)
    };
    let (mut lo, mut hi) = (AREA_BRACKET_M2.0.ln(), AREA_BRACKET_M2.1.ln());
    let (v_lo, v_hi) = (speed(lo.exp())?, speed(hi.exp())?);
    let target = reading.speed_m_s;
    if !(v_lo >= target && target >= v_hi) {
        return Err(StudyError::NoOptimum {
            reason: format!(
                "{}: {target} m/s is not between the speeds at the bracket's ends ({v_lo:.4} m/s at {} m², {v_hi:.4} m/s at {} m²)",
                reading.name, AREA_BRACKET_M2.0, AREA_BRACKET_M2.1
            ),
        });
    }
    for k in 1..=200 {
        let mid = 0.5 * (lo + hi);
        let v = speed(mid.exp())?;
        if (v - target).abs() <= tolerance_m_s {
            return Ok(Calibration {
                reading: *reading,
                area_x_m2: mid.exp(),
                speed_m_s: v,
                iterations: k,
            });
        }
        if v > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Err(StudyError::NoOptimum {
        reason: format!(
            "{}: the bisection did not reach {tolerance_m_s} m/s of the target",
            reading.name
        ),
    })
}

/// How well one validation fits chapter 4's speed references.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    /// Relative speed errors `(what, error)`: Fig. 4.10 at the reading's amplitude (the
    /// closer of the two when the reading does not fix it), Fig. 4.11's maxima and Fig. 4.19's
    /// largest speeds along L_ss(f).
    pub speed_errors: Vec<(String, f64)>,
    /// Errors of the speed-optimal L_s at Fig. 4.11's maxima, `(A, caudal − thesis mm)`.
    pub ls_errors_mm: Vec<(f64, f64)>,
    /// Errors of the frequency up to which the softest spring is fastest, `(A, Hz)`.
    pub soft_errors_hz: Vec<(f64, f64)>,
    /// Root mean square of `speed_errors`.
    pub rms: f64,
}

/// Score a validation against every speed reference of chapter 4 (Figs. 4.10, 4.11, 4.19);
/// `fig_4_10_amplitude` is the amplitude Fig. 4.10 is read at, if the reading says.
pub fn score(v: &FishValidation, fig_4_10_amplitude: Option<f64>) -> Score {
    let mut speed_errors = Vec::new();
    let at2 = v.fig_4_10.iter().find(|p| p.0 == 2.0);
    if let Some(&(_, v30, v40)) = at2 {
        let e30 = (v30 - FIG_4_10_SPEED) / FIG_4_10_SPEED;
        let e40 = (v40 - FIG_4_10_SPEED) / FIG_4_10_SPEED;
        let (a, e) = match fig_4_10_amplitude {
            Some(a) => {
                if a == 30.0 {
                    (30.0, e30)
                } else {
                    (40.0, e40)
                }
            }
            None if e30.abs() <= e40.abs() => (30.0, e30),
            None => (40.0, e40),
        };
        speed_errors.push((format!("Fig. 4.10 (A = {a}°)"), e));
    }
    let mut ls_errors_mm = Vec::new();
    let mut soft_errors_hz = Vec::new();
    for (t, r) in THESIS.iter().zip(&v.amplitudes) {
        speed_errors.push((
            format!("Fig. 4.11 max (A = {}°)", t.a),
            (r.fastest.speed - t.vmax) / t.vmax,
        ));
        speed_errors.push((
            format!("Fig. 4.19 max (A = {}°)", t.a),
            (r.rule_speed_max - t.v_rule) / t.v_rule,
        ));
        ls_errors_mm.push((t.a, r.fastest.ls_mm - t.ls_vmax));
        soft_errors_hz.push((t.a, r.soft_up_to_hz.unwrap_or(0.5) - t.soft_to));
    }
    let rms = (speed_errors.iter().map(|(_, e)| e * e).sum::<f64>()
        / speed_errors.len().max(1) as f64)
        .sqrt();
    Score {
        speed_errors,
        ls_errors_mm,
        soft_errors_hz,
        rms,
    }
}
