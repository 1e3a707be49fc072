//! `caudal foil`: the unsteady vortex model of a fin (issue 14, item 4) on its validation case —
//! a rigid flat plate of chord `c` in a uniform stream `U`, heaving `h₀ sin 2πft` and pitching
//! `θ₀ sin(2πft + φ)` (nose up) about a pivot at a fraction of the chord from the leading edge.
//! It reports the cycle-mean thrust, power and efficiency and the lift's first harmonic from
//! the lumped-vortex solver with a free wake, beside Theodorsen's and Garrick's small-amplitude
//! closed forms. The physics lives in `caudal_core::foil`.

use crate::UserError;
use anyhow::Result;
use caudal_core::foil::{
    auto_steps_per_cycle, run_plate, HeavePitch, PlateNumerics, WakeModel, MAX_PANELS,
};
use serde_json::{json, Value};
use std::f64::consts::PI;

/// Most time steps of one run (the free wake costs `steps²`).
const MAX_STEPS: usize = 100_000;

/// Wake model of `--wake`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Wake {
    /// Force-free wake, convected by the local flow.
    Free,
    /// Wake moved by the stream only (Theodorsen's frozen wake).
    Prescribed,
}

/// Options of `caudal foil`.
#[derive(clap::Args)]
pub struct Args {
    /// Chord c, m.
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    chord_m: f64,
    /// Stream speed U, m/s.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    speed_m_s: f64,
    /// Heave amplitude h₀, m (heave h₀ sin 2πft, positive up).
    #[arg(long, default_value_t = 0.005, allow_negative_numbers = true)]
    heave_m: f64,
    /// Frequency f, Hz (reduced frequency k = π f c / U).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    frequency_hz: f64,
    /// Pitch amplitude θ₀, degrees (pitch θ₀ sin(2πft + φ), positive nose up).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pitch_deg: f64,
    /// Phase φ by which the pitch leads the heave, degrees (90: feathering, the propulsive case).
    #[arg(long, default_value_t = 90.0, allow_negative_numbers = true)]
    phase_deg: f64,
    /// Pitch axis as a fraction of the chord from the leading edge.
    #[arg(long, default_value_t = 0.25, allow_negative_numbers = true)]
    pivot: f64,
    /// Fluid density ρ, kg/m³.
    #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
    density_kg_m3: f64,
    /// Panels along the chord.
    #[arg(long, default_value_t = 60)]
    panels: usize,
    /// Time steps per motion cycle (default: π × panels / k, so the wake-vortex spacing U Δt
    /// equals the panel length, clamped to 40–300).
    #[arg(long)]
    steps_per_cycle: Option<usize>,
    /// Motion cycles simulated.
    #[arg(long, default_value_t = 5)]
    cycles: usize,
    /// The last this many cycles are averaged.
    #[arg(long, default_value_t = 2)]
    average_cycles: usize,
    /// The amplitudes ramp in (sin²) over this many cycles, so the starting vortex is weak.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    ramp_cycles: f64,
    /// Wake model.
    #[arg(long, value_enum, default_value_t = Wake::Free)]
    wake: Wake,
    /// Core radius of the wake vortices (Kaufmann–Scully core), in chords; 0 = point vortices.
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    core_radius_chords: f64,
    /// Where the newest wake vortex sits: this fraction of the trailing edge's last step
    /// behind it (Katz & Plotkin: 0.2-0.3).
    #[arg(long, default_value_t = 0.25, allow_negative_numbers = true)]
    shed_fraction: f64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn out_of_range(flag: &str, v: impl std::fmt::Display, allowed: &str) -> anyhow::Error {
    UserError(format!("{flag} = {v} is out of range: {allowed}")).into()
}

fn check(flag: &str, v: f64, lo: f64, hi: f64, open_lo: bool, allowed: &str) -> Result<()> {
    let above = if open_lo { v > lo } else { v >= lo };
    if v.is_finite() && above && v <= hi {
        Ok(())
    } else {
        Err(out_of_range(flag, v, allowed))
    }
}

fn check_count(flag: &str, v: usize, lo: usize, hi: usize) -> Result<()> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(out_of_range(flag, v, &format!("{lo} ≤ {flag} ≤ {hi}")))
    }
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let inf = f64::INFINITY;
    for (flag, v) in [
        ("--chord-m", a.chord_m),
        ("--speed-m-s", a.speed_m_s),
        ("--frequency-hz", a.frequency_hz),
        ("--density-kg-m3", a.density_kg_m3),
    ] {
        check(flag, v, 0.0, inf, true, &format!("{flag} > 0, finite"))?;
    }
    let max_heave = 5.0 * a.chord_m;
    check(
        "--heave-m",
        a.heave_m,
        0.0,
        max_heave,
        false,
        &format!("0 ≤ --heave-m ≤ 5 × --chord-m = {max_heave} m"),
    )?;
    check(
        "--pitch-deg",
        a.pitch_deg,
        0.0,
        60.0,
        false,
        "0 ≤ --pitch-deg ≤ 60",
    )?;
    check(
        "--phase-deg",
        a.phase_deg,
        -360.0,
        360.0,
        false,
        "−360 ≤ --phase-deg ≤ 360",
    )?;
    check("--pivot", a.pivot, 0.0, 1.0, false, "0 ≤ --pivot ≤ 1")?;
    check_count("--panels", a.panels, 2, MAX_PANELS.min(400))?;
    if let Some(n) = a.steps_per_cycle {
        check_count("--steps-per-cycle", n, 8, MAX_STEPS)?;
    }
    check_count("--cycles", a.cycles, 1, MAX_STEPS)?;
    check_count("--average-cycles", a.average_cycles, 1, a.cycles)?;
    let k = PI * a.frequency_hz * a.chord_m / a.speed_m_s;
    let steps_per_cycle = a
        .steps_per_cycle
        .unwrap_or_else(|| auto_steps_per_cycle(a.panels, k));
    let steps = steps_per_cycle.saturating_mul(a.cycles);
    if steps > MAX_STEPS {
        return Err(out_of_range(
            "--steps-per-cycle × --cycles",
            steps,
            &format!("≤ {MAX_STEPS} time steps"),
        ));
    }
    let free = (a.cycles - a.average_cycles) as f64;
    check(
        "--ramp-cycles",
        a.ramp_cycles,
        0.0,
        free,
        false,
        &format!("0 ≤ --ramp-cycles ≤ --cycles − --average-cycles = {free} (the ramp ends before the averaged cycles)"),
    )?;
    check(
        "--core-radius-chords",
        a.core_radius_chords,
        0.0,
        0.1,
        false,
        "0 ≤ --core-radius-chords ≤ 0.1",
    )?;
    check(
        "--shed-fraction",
        a.shed_fraction,
        0.0,
        1.0,
        false,
        "0 ≤ --shed-fraction ≤ 1",
    )?;

    let motion = HeavePitch {
        chord: a.chord_m,
        speed: a.speed_m_s,
        density: a.density_kg_m3,
        frequency: a.frequency_hz,
        heave: a.heave_m,
        pitch: a.pitch_deg.to_radians(),
        phase: a.phase_deg.to_radians(),
        pivot: a.pivot,
    };
    let num = PlateNumerics {
        panels: a.panels,
        steps_per_cycle,
        cycles: a.cycles,
        average_cycles: a.average_cycles,
        ramp_cycles: a.ramp_cycles,
        wake: match a.wake {
            Wake::Free => WakeModel::Free,
            Wake::Prescribed => WakeModel::Prescribed,
        },
        core_radius_chords: a.core_radius_chords,
        shed_fraction: a.shed_fraction,
    };
    let r = run_plate(&motion, &num).map_err(|e| UserError(e.to_string()))?;
    let th = motion.predict();
    // Efficiency is undefined without power (a plate at rest).
    let finite = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
    let wake = match a.wake {
        Wake::Free => "free",
        Wake::Prescribed => "prescribed",
    };
    if a.json {
        let v = json!({
            "reduced_frequency": r.reduced_frequency,
            "strouhal_number": r.strouhal_number,
            "mean_thrust_coefficient": r.mean_thrust_coefficient,
            "mean_thrust_n_per_m": r.mean_thrust,
            "mean_suction_coefficient": r.mean_suction_coefficient,
            "lift_coefficient_amplitude": r.lift_coefficient_amplitude,
            "lift_phase_deg": r.lift_phase.to_degrees(),
            "mean_lift_coefficient": r.mean_lift_coefficient,
            "mean_power_coefficient": r.mean_power_coefficient,
            "mean_power_w_per_m": r.mean_power,
            "propulsive_efficiency": finite(r.propulsive_efficiency),
            "panels": a.panels,
            "time_steps": r.time_steps,
            "steps_per_cycle": steps_per_cycle,
            "cycles": a.cycles,
            "average_cycles": a.average_cycles,
            "wake": wake,
            "kelvin_residual": r.kelvin_residual,
            "theory": {
                "source": "Theodorsen 1935 (lift), Garrick 1936 (suction, thrust, power): small amplitudes",
                "theodorsen_f": th.theodorsen.re,
                "theodorsen_g": th.theodorsen.im,
                "lift_coefficient_amplitude": th.lift_coefficient_amplitude,
                "lift_phase_deg": th.lift_phase.to_degrees(),
                "mean_thrust_coefficient": th.mean_thrust_coefficient,
                "mean_power_coefficient": th.mean_power_coefficient,
                "propulsive_efficiency": finite(th.propulsive_efficiency),
            },
            "inputs": {
                "chord_m": a.chord_m,
                "speed_m_s": a.speed_m_s,
                "heave_m": a.heave_m,
                "frequency_hz": a.frequency_hz,
                "pitch_deg": a.pitch_deg,
                "phase_deg": a.phase_deg,
                "pivot": a.pivot,
                "density_kg_m3": a.density_kg_m3,
                "ramp_cycles": a.ramp_cycles,
                "core_radius_chords": a.core_radius_chords,
                "shed_fraction": a.shed_fraction,
            },
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "Unsteady lumped-vortex plate: c = {} m, U = {} m/s, f = {} Hz, h₀ = {} m, θ₀ = {}°, \
             φ = {}°, pivot {} c",
            a.chord_m, a.speed_m_s, a.frequency_hz, a.heave_m, a.pitch_deg, a.phase_deg, a.pivot
        );
        println!(
            "k = {:.4}, St = {:.4}; {} panels, {} steps ({} per cycle, last {} of {} cycles \
             averaged), {wake} wake",
            r.reduced_frequency,
            r.strouhal_number,
            a.panels,
            r.time_steps,
            steps_per_cycle,
            a.average_cycles,
            a.cycles
        );
        println!(
            "{:<28} {:>14} {:>14}",
            "", "vortex model", "Theodorsen/Garrick"
        );
        let row = |name: &str, x: f64, t: f64| println!("{name:<28} {x:>14.6} {t:>14.6}");
        row(
            "C_T (mean thrust)",
            r.mean_thrust_coefficient,
            th.mean_thrust_coefficient,
        );
        row(
            "C_L amplitude",
            r.lift_coefficient_amplitude,
            th.lift_coefficient_amplitude,
        );
        row(
            "C_L phase to heave, °",
            r.lift_phase.to_degrees(),
            th.lift_phase.to_degrees(),
        );
        row(
            "C_P (mean power)",
            r.mean_power_coefficient,
            th.mean_power_coefficient,
        );
        row(
            "efficiency",
            r.propulsive_efficiency,
            th.propulsive_efficiency,
        );
        println!(
            "mean thrust {:.6} N/m, mean power {:.6} W/m (per unit span)",
            r.mean_thrust, r.mean_power
        );
    }
    Ok(())
}
