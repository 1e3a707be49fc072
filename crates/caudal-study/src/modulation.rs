//! Online stiffness modulation of the chapter-4 robotic fish (thesis Sec. 4.4.4).
//!
//! - [`stiffness_rule`]: the stiffness regulation rule. For one tail-beat amplitude `A` and
//!   frequency `f`, every free spring length `L_s` of a grid is swum; the speed `V` and the cost
//!   of transport `CoT = P / (m V)` (eq. 4.35, J/(m·kg), `P` the mean mechanical power of the two
//!   servos, eq. 4.46) give the performance indicator
//!   `δ_IND = c₁ V/V_max + (1 − c₁) CoT_min/CoT` (eq. 4.47, `c₂ = 1 − c₁`, normalised over this
//!   `(A, f)`'s grid, as Fig. 4.17 is), and `L_ss = argmax δ_IND` (eq. 4.48, Fig. 4.18).
//!   [`stiffness_rule_with`] takes the power model of the CoT (`rule_power` in a study file:
//!   the servos' electrical power instead of eq. 4.46) and is what a study runs.
//! - [`run_protocol`]: the online-modulation test of Fig. 4.20(a): the fish starts at rest and
//!   swims a sequence of phases, each a distance at its own frequency and free length; total
//!   time and energy are the two bars of Fig. 4.21.
//! - [`ModulationStudy`]: the protocol file (`caudal modulate`): phases, and cases that either
//!   fix `L_s` or follow the rule (`rule = true`: `L_s = L_ss(f)` in every phase, the "online
//!   stiffness modulation" of Case 1); [`run_study`] runs it.
//!
//! The slider's travel between phases (Fig. 4.20(b)) is taken as instantaneous: at a phase
//! switch the model is rebuilt with the new `L_s` and the state `[x, y, ψ₀, θ₂]` carries over
//! unchanged. Every simulation is a pure function of its inputs and the sweeps run on rayon,
//! so the results do not depend on the thread count.

use crate::case::{cycles_duration, run_robot, Case, StudyError};
use crate::study::PowerModel;
use caudal_core::{SimOptions, Simulator, Stroke};
use caudal_robots::{BuildOptions, FishFile, GaitKind, GaitSpec, Robot, RobotError};
use rayon::prelude::*;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// One L_s of a [`stiffness_rule`] sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct RuleRow {
    /// Free spring length L_s, m.
    pub ls_m: f64,
    /// Mean swimming speed V, m/s (NaN when infeasible).
    pub speed_m_s: f64,
    /// CoT = P/(m V) (eq. 4.35), J/(m·kg) (NaN when infeasible or when the fish does not move).
    pub cot_j_per_m_kg: f64,
    /// δ_IND (eq. 4.47); NaN when infeasible.
    pub delta: f64,
    /// Why this L_s cannot be used (e.g. the five-bar cannot reach the stroke's arc), if so.
    pub error: Option<String>,
}

/// The result of the stiffness regulation rule at one amplitude and frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct RuleResult {
    /// Tail-beat amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Tail-beat frequency f, Hz.
    pub frequency_hz: f64,
    /// Weight of speed c₁ (c₂ = 1 − c₁).
    pub c1: f64,
    /// One row per L_s of the grid, in grid order.
    pub rows: Vec<RuleRow>,
    /// Index into `rows` of the best L_s.
    pub best: usize,
    /// L_ss (eq. 4.48), m.
    pub l_ss_m: f64,
    /// V_max over the feasible rows, m/s.
    pub v_max_m_s: f64,
    /// CoT_min over the feasible rows, J/(m·kg).
    pub cot_min_j_per_m_kg: f64,
}

impl RuleResult {
    /// The row of L_ss.
    pub fn best_row(&self) -> &RuleRow {
        &self.rows[self.best]
    }
}

/// One phase of the protocol of Fig. 4.20(a).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    /// Distance swum in this phase, m.
    pub distance_m: f64,
    /// Tail-beat frequency, Hz.
    pub frequency_hz: f64,
}

/// Options of [`run_protocol`].
#[derive(Clone, Debug, PartialEq)]
pub struct ProtocolOptions {
    /// A phase that has not covered its distance after this long is an error, s.
    pub time_limit_s: f64,
    /// Relative tolerance (None: the robot file's).
    pub rtol: Option<f64>,
    /// Samples per beat period (None: the robot file's).
    pub samples_per_cycle: Option<usize>,
}

impl Default for ProtocolOptions {
    fn default() -> Self {
        Self {
            time_limit_s: 120.0,
            rtol: None,
            samples_per_cycle: None,
        }
    }
}

/// One phase of a finished protocol.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseResult {
    /// Tail-beat frequency, Hz.
    pub frequency_hz: f64,
    /// Free spring length, m.
    pub free_length_m: f64,
    /// Start, s.
    pub start_time_s: f64,
    /// End (a beat-period boundary, or the crossing of the total distance for the phase in
    /// which it falls), s.
    pub end_time_s: f64,
    /// Distance swum along world x in this phase, m.
    pub distance_m: f64,
    /// Mechanical energy ∫ Σ|τ φ̇| dt (eq. 4.46) in this phase, J.
    pub energy_j: f64,
    /// Electrical energy of the servo model in this phase, J.
    pub electrical_energy_j: f64,
    /// Beat periods simulated in this phase (the last may be cut at the finish).
    pub periods: usize,
}

/// Sampled time series of a protocol run (for plotting): one entry per sample, from the start
/// to the crossing of the total distance (the last entry is that interpolated crossing).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ProtocolSeries {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Head mass-centre x from its start, m.
    pub x_m: Vec<f64>,
    /// Head forward speed u, m/s.
    pub speed_m_s: Vec<f64>,
    /// Free spring length in force, m.
    pub free_length_m: Vec<f64>,
    /// Driven plate angle θ₁ (eq. 4.9), rad.
    pub theta1_rad: Vec<f64>,
    /// Cumulative mechanical energy, J.
    pub energy_j: Vec<f64>,
}

/// The result of [`run_protocol`].
#[derive(Clone, Debug, PartialEq)]
pub struct ProtocolResult {
    /// Total distance (sum of the phases' distances), m.
    pub distance_m: f64,
    /// Time to cover the total distance, s.
    pub total_time_s: f64,
    /// Mechanical energy to cover it (eq. 4.46 integrated), J.
    pub energy_j: f64,
    /// Electrical energy to cover it, J.
    pub electrical_energy_j: f64,
    /// Per phase.
    pub phases: Vec<PhaseResult>,
    /// Time series.
    pub series: ProtocolSeries,
    /// Warnings from building the models (each once).
    pub warnings: Vec<String>,
}

fn field_err(field: impl Into<String>, value: f64, allowed: impl Into<String>) -> StudyError {
    StudyError::field(field, value, allowed)
}

fn stroke_spec(fish: &FishFile, amplitude_deg: f64, frequency_hz: f64) -> GaitSpec {
    GaitSpec {
        kind: GaitKind::Stroke,
        amplitude_deg,
        frequency_hz,
        ..fish.gait.clone()
    }
}

fn with_free_length(fish: &FishFile, ls: f64) -> FishFile {
    let mut f = fish.clone();
    f.spring.free_length_m = ls;
    f
}

fn check_free_length(fish: &FishFile, field: &str, ls: f64) -> Result<(), StudyError> {
    let (lo, hi) = (fish.spring.min_free_length_m, fish.spring.max_free_length_m);
    if ls.is_finite() && ls >= lo && ls <= hi {
        Ok(())
    } else {
        Err(field_err(
            field,
            ls,
            format!("spring.min_free_length_m = {lo} ≤ L_s ≤ spring.max_free_length_m = {hi} (m)"),
        ))
    }
}

/// The stiffness regulation rule (eqs. 4.47, 4.48) at amplitude `amplitude_deg` and frequency
/// `frequency_hz`: every L_s of `ls_grid_m` is swum for `duration_s` from rest (the steady
/// window of `caudal_core::summarize` gives V and P), δ_IND is normalised over this grid, and
/// L_ss is the L_s of the largest δ (the first on ties). An L_s the robot cannot realise (the
/// five-bar does not reach the stroke's arc) is kept as a row with its `error` and skipped.
pub fn stiffness_rule(
    fish: &FishFile,
    amplitude_deg: f64,
    frequency_hz: f64,
    ls_grid_m: &[f64],
    c1: f64,
    duration_s: f64,
) -> Result<RuleResult, StudyError> {
    stiffness_rule_with(
        fish,
        amplitude_deg,
        frequency_hz,
        ls_grid_m,
        c1,
        duration_s,
        PowerModel::Mechanical,
    )
}

/// [`stiffness_rule`] with the CoT of power model `power` (mechanical, eq. 4.46, or the servos'
/// electrical power).
pub fn stiffness_rule_with(
    fish: &FishFile,
    amplitude_deg: f64,
    frequency_hz: f64,
    ls_grid_m: &[f64],
    c1: f64,
    duration_s: f64,
    power: PowerModel,
) -> Result<RuleResult, StudyError> {
    rule_with_progress(
        fish,
        amplitude_deg,
        frequency_hz,
        ls_grid_m,
        c1,
        duration_s,
        power,
        &|| {},
    )
}

#[allow(clippy::too_many_arguments)] // the rule's inputs and a progress tick
fn rule_with_progress(
    fish: &FishFile,
    amplitude_deg: f64,
    frequency_hz: f64,
    ls_grid_m: &[f64],
    c1: f64,
    duration_s: f64,
    power: PowerModel,
    tick: &(dyn Fn() + Sync),
) -> Result<RuleResult, StudyError> {
    if !(0.0..=1.0).contains(&c1) {
        return Err(field_err("c1", c1, "0 ≤ c1 ≤ 1 (c2 = 1 − c1, eq. 4.47)"));
    }
    if ls_grid_m.is_empty() {
        return Err(field_err(
            "ls_grid_m",
            0.0,
            "at least one free length in the grid",
        ));
    }
    for (i, &ls) in ls_grid_m.iter().enumerate() {
        check_free_length(fish, &format!("ls_grid_m[{i}]"), ls)?;
    }
    let gait = stroke_spec(fish, amplitude_deg, frequency_hz);
    let case = Case {
        duration_s: Some(duration_s),
        ..Case::with_gait(gait)
    };
    let runs: Vec<Result<(f64, f64), StudyError>> = ls_grid_m
        .par_iter()
        .map(|&ls| {
            let robot = Robot::new(with_free_length(fish, ls));
            let r = run_robot(&robot, &case).map(|o| {
                let s = &o.summary;
                let cot = match power {
                    PowerModel::Mechanical => s.cot_specific,
                    PowerModel::Electrical => s.cot_electrical_specific,
                };
                (s.speed, cot.unwrap_or(f64::INFINITY))
            });
            tick();
            r
        })
        .collect();
    let mut rows = Vec::with_capacity(ls_grid_m.len());
    let mut first_err = None;
    for (&ls, r) in ls_grid_m.iter().zip(runs) {
        match r {
            Ok((v, cot)) => rows.push(RuleRow {
                ls_m: ls,
                speed_m_s: v,
                cot_j_per_m_kg: if cot.is_finite() { cot } else { f64::NAN },
                delta: f64::NAN,
                error: None,
            }),
            // A free length the robot cannot realise at this gait is infeasible, not fatal.
            Err(StudyError::Robot(e)) => {
                let msg = e.to_string();
                if first_err.is_none() {
                    first_err = Some(e);
                }
                rows.push(RuleRow {
                    ls_m: ls,
                    speed_m_s: f64::NAN,
                    cot_j_per_m_kg: f64::NAN,
                    delta: f64::NAN,
                    error: Some(msg),
                });
            }
            Err(e) => return Err(e),
        }
    }
    let ok = |r: &RuleRow| r.error.is_none();
    let v_max = rows
        .iter()
        .filter(|r| ok(r) && r.speed_m_s.is_finite())
        .map(|r| r.speed_m_s)
        .fold(f64::NEG_INFINITY, f64::max);
    let cot_min = rows
        .iter()
        .filter(|r| ok(r) && r.cot_j_per_m_kg.is_finite() && r.cot_j_per_m_kg > 0.0)
        .map(|r| r.cot_j_per_m_kg)
        .fold(f64::INFINITY, f64::min);
    if !(v_max > 0.0 && cot_min.is_finite()) {
        return Err(match first_err {
            Some(e) => StudyError::Robot(e),
            None => StudyError::NoOptimum {
                reason: format!(
                    "no free length of the grid swims forward at A = {amplitude_deg}°, f = {frequency_hz} Hz"
                ),
            },
        });
    }
    let c2 = 1.0 - c1;
    let mut best: Option<usize> = None;
    for r in rows.iter_mut() {
        if !ok(r) {
            continue;
        }
        let speed_term = (r.speed_m_s / v_max).abs();
        let cot_term = if r.cot_j_per_m_kg.is_finite() && r.cot_j_per_m_kg > 0.0 {
            (cot_min / r.cot_j_per_m_kg).abs()
        } else {
            0.0 // no forward motion: infinite CoT
        };
        r.delta = c1 * speed_term + c2 * cot_term; // eq. (4.47)
    }
    for (i, r) in rows.iter().enumerate() {
        if r.delta.is_finite() && best.is_none_or(|b| r.delta > rows[b].delta) {
            best = Some(i); // eq. (4.48); strict: the first L_s wins a tie
        }
    }
    let best = best.ok_or_else(|| StudyError::NoOptimum {
        reason: "δ_IND is undefined".into(),
    })?;
    Ok(RuleResult {
        amplitude_deg,
        frequency_hz,
        c1,
        l_ss_m: rows[best].ls_m,
        rows,
        best,
        v_max_m_s: v_max,
        cot_min_j_per_m_kg: cot_min,
    })
}

/// The online-modulation test of Fig. 4.20(a).
///
/// The fish starts at rest (`q = v = 0`). Phase `k` beats at `phases[k].frequency_hz` with
/// `L_s = free_length_per_phase_m[k]` until the head's mass centre has travelled (world x
/// from its start) the cumulative distance `D_k = Σ_{j ≤ k} phases[j].distance_m`.
///
/// The simulation advances one beat period at a time: each chunk is a fresh
/// [`Simulator`] started from the previous chunk's final state, with a stroke whose `phase0`
/// is the accumulated number of cycles, so `θ₁` is continuous across a change of frequency
/// (the chunks start at whole cycles, where `θ₁ = B`; its rate changes with `f`). A new phase
/// rebuilds the model with its `L_s`; the coordinates `[x, y, ψ₀, θ₂]` and their rates carry
/// over unchanged (the slider is taken to move instantly).
///
/// **Switching rule.** A phase ends at the first beat-period boundary after a sample of it
/// has reached `D_k` (so it overshoots by less than one period; a phase whose `D_k` was
/// already reached when it begins beats no period). The run ends at the first sample at or
/// beyond the total distance `D`, whichever phase is beating then: total time and energies are
/// interpolated linearly in x between that sample and the one before it (both of the last
/// chunk), and later phases, if any, get zero duration.
///
/// A phase that has not reached `D_k` after `opts.time_limit_s` ends the run with an error
/// naming the phase.
pub fn run_protocol(
    fish: &FishFile,
    amplitude_deg: f64,
    phases: &[Phase],
    free_length_per_phase_m: &[f64],
    opts: &ProtocolOptions,
) -> Result<ProtocolResult, StudyError> {
    if phases.is_empty() {
        return Err(field_err("phase", 0.0, "at least one [[phase]]"));
    }
    if free_length_per_phase_m.len() != phases.len() {
        return Err(field_err(
            "free_length_per_phase_m",
            free_length_per_phase_m.len() as f64,
            format!("one free length per phase ({})", phases.len()),
        ));
    }
    if !(opts.time_limit_s.is_finite() && opts.time_limit_s > 0.0) {
        return Err(field_err(
            "time_limit_s",
            opts.time_limit_s,
            "time_limit_s > 0",
        ));
    }
    let mut targets = Vec::with_capacity(phases.len());
    let mut total = 0.0;
    for (k, p) in phases.iter().enumerate() {
        if !(p.distance_m.is_finite() && p.distance_m > 0.0) {
            return Err(field_err(
                format!("phase[{k}].distance_m"),
                p.distance_m,
                "distance_m > 0",
            ));
        }
        if !(p.frequency_hz.is_finite() && p.frequency_hz > 0.0) {
            return Err(field_err(
                format!("phase[{k}].frequency_hz"),
                p.frequency_hz,
                "frequency_hz > 0",
            ));
        }
        check_free_length(
            fish,
            &format!("free_length_per_phase_m[{k}]"),
            free_length_per_phase_m[k],
        )?;
        total += p.distance_m;
        targets.push(total);
    }

    let mut warnings: Vec<String> = Vec::new();
    let mut series = ProtocolSeries::default();
    let mut results: Vec<PhaseResult> = Vec::with_capacity(phases.len());
    let mut q: Vec<f64> = Vec::new();
    let mut v: Vec<f64> = Vec::new();
    let mut x0 = f64::NAN; // head x at the start
    let mut x_now = 0.0; // head x − x0 at the current period boundary
    let mut t_now = 0.0;
    let mut e_now = [0.0; 2]; // mechanical, electrical energy so far
    let mut cycles = 0.0; // accumulated stroke cycles
    let mut finish: Option<(f64, [f64; 2])> = None;

    for (k, p) in phases.iter().enumerate() {
        let ls = free_length_per_phase_m[k];
        let mut res = PhaseResult {
            frequency_hz: p.frequency_hz,
            free_length_m: ls,
            start_time_s: t_now,
            end_time_s: t_now,
            distance_m: 0.0,
            energy_j: 0.0,
            electrical_energy_j: 0.0,
            periods: 0,
        };
        if finish.is_some() {
            results.push(res);
            continue;
        }
        let (x_start, e_start) = (x_now, e_now);
        let gait = stroke_spec(fish, amplitude_deg, p.frequency_hz);
        let model = with_free_length(fish, ls).build(&BuildOptions {
            gait: gait.clone(),
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })?;
        for w in &model.warnings {
            let w = format!(
                "phase {k} (f = {} Hz, L_s = {} mm): {w}",
                p.frequency_hz,
                ls * 1e3
            );
            if !warnings.contains(&w) {
                warnings.push(w);
            }
        }
        if q.is_empty() {
            q = model.q0.clone();
            v = model.v0.clone();
        }
        let period = 1.0 / p.frequency_hz;
        let sim_opts = SimOptions {
            duration: period,
            rtol: opts.rtol.unwrap_or(model.sim.rtol),
            atol: match opts.rtol {
                Some(r) => model.sim.atol.min(r * 1e-2),
                None => model.sim.atol,
            },
            samples_per_cycle: opts
                .samples_per_cycle
                .unwrap_or(model.sim.samples_per_cycle),
            max_step: model.sim.max_step,
            shape_cycles: 0.0,
            ..model.sim.clone()
        };
        let base = FishFile::stroke(&gait);
        let mut reached = x_now >= targets[k];
        while !reached {
            if t_now - res.start_time_s >= opts.time_limit_s {
                return Err(StudyError::field(format!("phase[{k}].distance_m"), format!("{}", p.distance_m), format!(
                        "a distance the fish covers within {} s at f = {} Hz, L_s = {} mm (it swam {:.3} m)",
                        opts.time_limit_s,
                        p.frequency_hz,
                        ls * 1e3,
                        x_now - x_start
                    )));
            }
            let stroke = Stroke {
                phase0: cycles,
                ..base
            };
            let mut sim = Simulator::new(model.dynamics.clone(), stroke, model.actuators.clone())
                .map_err(RobotError::from)?;
            let probe = fish.power_probe(&model);
            if let Some(p) = &probe {
                sim.add_observer(p.observer());
            }
            let mut tr = sim.run(&q, &v, &sim_opts)?;
            if let Some(p) = &probe {
                p.apply(&mut tr);
            }
            let n = tr.t.len();
            if x0.is_nan() {
                x0 = tr.x[0];
            }
            let first = if series.t_s.is_empty() { 0 } else { 1 };
            let th1 = tr.joint_angle.get(1);
            let mut end: Option<usize> = None;
            for i in first..n {
                let xi = tr.x[i] - x0;
                if i > 0 && xi >= total {
                    end = Some(i);
                    break;
                }
                series.t_s.push(t_now + tr.t[i]);
                series.x_m.push(xi);
                series.speed_m_s.push(tr.u[i]);
                series.free_length_m.push(ls);
                series.theta1_rad.push(th1.map_or(f64::NAN, |a| a[i]));
                series.energy_j.push(e_now[0] + tr.quad[i][0]);
                if i > 0 && xi >= targets[k] {
                    reached = true;
                }
            }
            res.periods += 1;
            if let Some(i) = end {
                // Interpolate the crossing of the total distance between samples i−1 and i.
                let (xa, xb) = (tr.x[i - 1] - x0, tr.x[i] - x0);
                let s = if xb > xa {
                    (total - xa) / (xb - xa)
                } else {
                    1.0
                };
                let lerp = |a: f64, b: f64| a + s * (b - a);
                let t_end = t_now + lerp(tr.t[i - 1], tr.t[i]);
                let e_end = [
                    e_now[0] + lerp(tr.quad[i - 1][0], tr.quad[i][0]),
                    e_now[1] + lerp(tr.quad[i - 1][1], tr.quad[i][1]),
                ];
                series.t_s.push(t_end);
                series.x_m.push(total);
                series.speed_m_s.push(lerp(tr.u[i - 1], tr.u[i]));
                series.free_length_m.push(ls);
                series
                    .theta1_rad
                    .push(th1.map_or(f64::NAN, |a| lerp(a[i - 1], a[i])));
                series.energy_j.push(e_end[0]);
                finish = Some((t_end, e_end));
                t_now = t_end;
                x_now = total;
                e_now = e_end;
                break;
            }
            let last = tr.quad[n - 1];
            t_now += tr.t[n - 1];
            x_now = tr.x[n - 1] - x0;
            e_now = [e_now[0] + last[0], e_now[1] + last[1]];
            cycles += 1.0;
            let (qf, vf) = sim.final_state();
            q.copy_from_slice(qf);
            v.copy_from_slice(vf);
        }
        res.end_time_s = t_now;
        res.distance_m = x_now - x_start;
        res.energy_j = e_now[0] - e_start[0];
        res.electrical_energy_j = e_now[1] - e_start[1];
        results.push(res);
    }
    let (total_time_s, e) = finish.unwrap_or((t_now, e_now));
    Ok(ProtocolResult {
        distance_m: total,
        total_time_s,
        energy_j: e[0],
        electrical_energy_j: e[1],
        phases: results,
        series,
        warnings,
    })
}

fn default_step_mm() -> f64 {
    1.0
}
fn default_c1() -> f64 {
    0.5
}
/// Duration of a rule simulation when a study sets neither `duration_s` nor
/// `duration_cycles`, s.
pub const DEFAULT_RULE_DURATION_S: f64 = 12.0;
fn default_time_limit() -> f64 {
    120.0
}

/// One case of a [`ModulationStudy`]: a fixed free length, or the rule.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// Label, e.g. `"fixed-10mm"`.
    pub name: String,
    /// Fixed free length L_s in every phase, mm.
    #[serde(default)]
    pub free_length_mm: Option<f64>,
    /// Online modulation: L_s = L_ss(f) of [`stiffness_rule`] in every phase.
    #[serde(default)]
    pub rule: bool,
}

/// A protocol file of `caudal modulate` (TOML; unknown keys are errors).
///
/// ```toml
/// name = "stiffness-fish-online"
/// robot = "../robots/stiffness-fish.toml"
/// amplitude_deg = 30.0
/// rule_step_mm = 1.0     # grid of the rule: min..max free length of the robot file
/// c1 = 0.5               # eq. (4.47), c2 = 1 - c1
/// duration_cycles = 40.0 # each rule simulation, in beats (or duration_s in seconds)
/// rule_power = "mechanical"  # CoT of the rule: eq. (4.46), or "electrical"
/// [[phase]]
/// distance_m = 1.0
/// frequency_hz = 1.5
/// [[case]]
/// name = "online"
/// rule = true
/// [[case]]
/// name = "fixed-10mm"
/// free_length_mm = 10.0
/// ```
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModulationStudy {
    /// Name (default: the file's stem).
    #[serde(default)]
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Stiffness-fish robot file, relative to the study file.
    pub robot: PathBuf,
    /// Tail-beat amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Step of the rule's L_s grid, mm.
    #[serde(default = "default_step_mm")]
    pub rule_step_mm: f64,
    /// Weight of speed in eq. (4.47).
    #[serde(default = "default_c1")]
    pub c1: f64,
    /// Duration of each rule simulation, s (12 s if neither this nor `duration_cycles` is set).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Duration of each rule simulation in beat cycles of its frequency (`cycles / f` s);
    /// excludes `duration_s`.
    #[serde(default)]
    pub duration_cycles: Option<f64>,
    /// Which power the rule's CoT uses: `"mechanical"` (eq. 4.46, default) or `"electrical"`.
    #[serde(default)]
    pub rule_power: PowerModel,
    /// Time limit per phase, s.
    #[serde(default = "default_time_limit")]
    pub time_limit_s: f64,
    /// The phases, in order.
    #[serde(default)]
    pub phase: Vec<Phase>,
    /// The cases.
    #[serde(default)]
    pub case: Vec<CaseSpec>,
}

/// A loaded, checked [`ModulationStudy`] with its robot.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedModulation {
    /// The file's contents.
    pub spec: ModulationStudy,
    /// The robot.
    pub fish: FishFile,
    /// Path of the robot file.
    pub robot_path: PathBuf,
}

impl ModulationStudy {
    /// Read, parse and check a protocol file and its robot.
    pub fn load(path: &Path) -> Result<LoadedModulation, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|source| StudyError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut spec: ModulationStudy =
            toml::from_str(&text).map_err(|e| StudyError::parse(path, &text, &e))?;
        if spec.name.is_empty() {
            spec.name = path
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let robot_path = dir.join(&spec.robot);
        let fish = match caudal_robots::load_robot(&robot_path)?.into_kind::<FishFile>() {
            Ok(f) => f,
            Err(_) => {
                return Err(StudyError::field(
                    "robot",
                    spec.robot.display().to_string(),
                    "a stiffness-fish robot file (kind = \"stiffness-fish\")",
                ))
            }
        };
        spec.validate(&fish).map_err(|e| e.in_file(path, &text))?;
        Ok(LoadedModulation {
            spec,
            fish,
            robot_path,
        })
    }

    /// Check every value against its allowed range for this robot.
    pub fn validate(&self, fish: &FishFile) -> Result<(), StudyError> {
        let a = self.amplitude_deg;
        if !(a.is_finite() && a > 0.0 && a <= 90.0) {
            return Err(field_err("amplitude_deg", a, "0 < amplitude_deg ≤ 90"));
        }
        if !(0.0..=1.0).contains(&self.c1) {
            return Err(field_err(
                "c1",
                self.c1,
                "0 ≤ c1 ≤ 1 (the weight of speed in eq. 4.47; c2 = 1 − c1)",
            ));
        }
        let (lo_mm, hi_mm) = (
            fish.spring.min_free_length_m * 1e3,
            fish.spring.max_free_length_m * 1e3,
        );
        let s = self.rule_step_mm;
        if !(s.is_finite() && s > 0.0 && (hi_mm - lo_mm) / s <= 1e4) {
            return Err(field_err(
                "rule_step_mm",
                s,
                format!("0 < rule_step_mm, at most 10000 steps over {lo_mm}–{hi_mm} mm"),
            ));
        }
        let tl = self.time_limit_s;
        if !(tl.is_finite() && tl > 0.0 && tl <= 3600.0) {
            return Err(field_err("time_limit_s", tl, "0 < time_limit_s ≤ 3600"));
        }
        if self.phase.is_empty() || self.phase.len() > 100 {
            return Err(field_err(
                "phase",
                self.phase.len() as f64,
                "1 to 100 [[phase]] tables (distance_m, frequency_hz)",
            ));
        }
        let fmax = fish.servo.max_frequency_hz;
        for (k, p) in self.phase.iter().enumerate() {
            let d = p.distance_m;
            if !(d.is_finite() && d > 0.0 && d <= 1000.0) {
                return Err(field_err(
                    format!("phase[{k}].distance_m"),
                    d,
                    format!("0 < phase[{k}].distance_m ≤ 1000"),
                ));
            }
            let f = p.frequency_hz;
            if !(f.is_finite() && f > 0.0 && f <= fmax) {
                return Err(field_err(
                    format!("phase[{k}].frequency_hz"),
                    f,
                    format!("0 < phase[{k}].frequency_hz ≤ {fmax} (servo.max_frequency_hz)"),
                ));
            }
        }
        let uses_rule = self.case.iter().any(|c| c.rule);
        if uses_rule {
            let f_min = self
                .phase
                .iter()
                .map(|p| p.frequency_hz)
                .fold(f64::INFINITY, f64::min);
            if self.duration_s.is_some() && self.duration_cycles.is_some() {
                return Err(StudyError::field(
                    "duration_cycles",
                    self.duration_cycles.unwrap_or(f64::NAN),
                    "either duration_cycles (beat periods) or duration_s (seconds), not both",
                ));
            }
            if let Some(c) = self.duration_cycles {
                let longest = cycles_duration("duration_cycles", c, f_min)?;
                if longest > 3600.0 {
                    return Err(StudyError::field(
                        "duration_cycles",
                        c,
                        format!(
                            "at most {} cycles (3600 s at the lowest phase frequency)",
                            3600.0 * f_min
                        ),
                    ));
                }
            }
            let d = self.duration_s.unwrap_or(DEFAULT_RULE_DURATION_S);
            if !(d.is_finite() && d >= 2.0 / f_min && d <= 3600.0) {
                return Err(field_err(
                    "duration_s",
                    d,
                    format!(
                        "{} ≤ duration_s ≤ 3600 (two beat periods at the lowest phase frequency)",
                        2.0 / f_min
                    ),
                ));
            }
        }
        if self.case.is_empty() {
            return Err(field_err(
                "case",
                0.0,
                "at least one [[case]] (free_length_mm = ... or rule = true)",
            ));
        }
        for (i, c) in self.case.iter().enumerate() {
            if c.name.trim().is_empty() {
                return Err(StudyError::field(
                    format!("case[{i}].name"),
                    format!("{:?}", c.name),
                    "a non-empty name",
                ));
            }
            if self.case[..i].iter().any(|o| o.name == c.name) {
                return Err(StudyError::field(
                    format!("case[{i}].name"),
                    c.name.clone(),
                    "a name no other case has",
                ));
            }
            match (c.free_length_mm, c.rule) {
                (Some(l), false) => {
                    if !(l.is_finite() && l >= lo_mm - 1e-9 && l <= hi_mm + 1e-9) {
                        return Err(field_err(
                            format!("case[{i}].free_length_mm"),
                            l,
                            format!(
                                "{lo_mm} ≤ case[{i}].free_length_mm ≤ {hi_mm} (the robot's slider range)"
                            ),
                        ));
                    }
                    // The five-bar must reach the stroke's arc at this L_s in every phase.
                    let f = with_free_length(fish, l * 1e-3);
                    for p in &self.phase {
                        f.check_reach(&stroke_spec(fish, a, p.frequency_hz))
                            .map_err(|e| match e {
                                RobotError::Field {
                                    field,
                                    value,
                                    allowed,
                                } => StudyError::field(
                                    format!("case[{i}] ({}): {field}", c.name),
                                    value,
                                    allowed,
                                ),
                                other => other.into(),
                            })?;
                    }
                }
                (None, true) => {}
                _ => {
                    return Err(StudyError::field(
                        format!("case[{i}] ({})", c.name),
                        match c.free_length_mm {
                            Some(l) => format!("free_length_mm = {l}, rule = {}", c.rule),
                            None => format!("rule = {}", c.rule),
                        },
                        "exactly one of free_length_mm = <mm> or rule = true",
                    ))
                }
            }
        }
        Ok(())
    }
}

impl ModulationStudy {
    /// Duration of a rule simulation at `frequency_hz`, s: `duration_cycles / f` if set, else
    /// `duration_s`, else [`DEFAULT_RULE_DURATION_S`].
    pub fn rule_duration_s(&self, frequency_hz: f64) -> Result<f64, StudyError> {
        match self.duration_cycles {
            Some(c) => cycles_duration("duration_cycles", c, frequency_hz),
            None => Ok(self.duration_s.unwrap_or(DEFAULT_RULE_DURATION_S)),
        }
    }
}

impl LoadedModulation {
    /// The rule's grid of free lengths, m: from the robot's smallest to its largest free
    /// length in steps of `rule_step_mm`.
    pub fn rule_grid_m(&self) -> Vec<f64> {
        let (lo, hi) = (
            self.fish.spring.min_free_length_m,
            self.fish.spring.max_free_length_m,
        );
        let step = self.spec.rule_step_mm * 1e-3;
        let n = ((hi - lo) / step + 1e-9).floor() as usize + 1;
        (0..n).map(|k| lo + k as f64 * step).collect()
    }

    /// The distinct phase frequencies, in order of first appearance, Hz.
    pub fn frequencies(&self) -> Vec<f64> {
        let mut f: Vec<f64> = Vec::new();
        for p in &self.spec.phase {
            if !f.iter().any(|g| (g - p.frequency_hz).abs() <= 1e-12) {
                f.push(p.frequency_hz);
            }
        }
        f
    }

    /// Simulations [`run_study`] makes (rule runs plus one per case), for progress bars.
    pub fn work(&self) -> usize {
        let rule = if self.spec.case.iter().any(|c| c.rule) {
            self.frequencies().len() * self.rule_grid_m().len()
        } else {
            0
        };
        rule + self.spec.case.len()
    }
}

/// One finished case of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseRun {
    /// The case's name.
    pub name: String,
    /// Whether the case follows the rule.
    pub rule: bool,
    /// L_s per phase, m.
    pub free_length_m: Vec<f64>,
    /// The protocol's result.
    pub result: ProtocolResult,
}

/// The results of [`run_study`].
#[derive(Clone, Debug, PartialEq)]
pub struct ModulationResults {
    /// The rule at each distinct phase frequency (empty when no case uses it).
    pub rules: Vec<RuleResult>,
    /// The cases, in file order.
    pub cases: Vec<CaseRun>,
}

impl ModulationResults {
    /// The case with the shortest total time (the first on ties).
    pub fn fastest(&self) -> Option<&CaseRun> {
        self.cases.iter().reduce(|a, b| {
            if b.result.total_time_s < a.result.total_time_s {
                b
            } else {
                a
            }
        })
    }
    /// The case with the least mechanical energy (the first on ties).
    pub fn cheapest(&self) -> Option<&CaseRun> {
        self.cases.iter().reduce(|a, b| {
            if b.result.energy_j < a.result.energy_j {
                b
            } else {
                a
            }
        })
    }
    /// L_ss at frequency `f`, m.
    pub fn l_ss(&self, f: f64) -> Option<f64> {
        self.rules
            .iter()
            .find(|r| (r.frequency_hz - f).abs() <= 1e-12)
            .map(|r| r.l_ss_m)
    }
}

/// Run a study: the rule at every distinct phase frequency (if a case uses it), then every
/// case in parallel. `progress(done, total)` is called after each simulation (from worker
/// threads).
pub fn run_study(
    study: &LoadedModulation,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ModulationResults, StudyError> {
    let s = &study.spec;
    let total = study.work();
    let done = AtomicUsize::new(0);
    let tick = || {
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(d, total);
    };
    progress(0, total);
    let rules: Vec<RuleResult> = if s.case.iter().any(|c| c.rule) {
        let grid = study.rule_grid_m();
        study
            .frequencies()
            .par_iter()
            .map(|&f| {
                rule_with_progress(
                    &study.fish,
                    s.amplitude_deg,
                    f,
                    &grid,
                    s.c1,
                    s.rule_duration_s(f)?,
                    s.rule_power,
                    &tick,
                )
            })
            .collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    let opts = ProtocolOptions {
        time_limit_s: s.time_limit_s,
        ..ProtocolOptions::default()
    };
    let partial = ModulationResults {
        rules,
        cases: Vec::new(),
    };
    let cases: Vec<CaseRun> = s
        .case
        .par_iter()
        .map(|c| {
            let ls: Vec<f64> = s
                .phase
                .iter()
                .map(|p| match c.free_length_mm {
                    Some(l) if !c.rule => l * 1e-3,
                    _ => partial.l_ss(p.frequency_hz).unwrap_or(f64::NAN),
                })
                .collect();
            let r = run_protocol(&study.fish, s.amplitude_deg, &s.phase, &ls, &opts)
                .map_err(|e| name_case(&c.name, e));
            tick();
            r.map(|result| CaseRun {
                name: c.name.clone(),
                rule: c.rule,
                free_length_m: ls,
                result,
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(ModulationResults {
        rules: partial.rules,
        cases,
    })
}

/// A case's error, named.
fn name_case(name: &str, e: StudyError) -> StudyError {
    StudyError::Case {
        name: name.to_string(),
        source: Box::new(e),
    }
}
