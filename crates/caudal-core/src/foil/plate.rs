//! The validation case: a rigid flat plate heaving and pitching in a uniform stream, driven
//! through [`VortexFoil`] and reduced to cycle means and the first harmonic of the lift — the
//! quantities of Theodorsen's and Garrick's theories ([`super::theory`]).

use super::solver::{BodyState, FoilConfig, VortexCore, VortexFoil, WakeModel};
use super::theory::HeavePitch;
use super::FoilError;
use crate::linalg::V2;
use std::f64::consts::PI;

/// Numerical settings of a plate run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlateNumerics {
    /// Panels along the chord (uniform).
    pub panels: usize,
    /// Time steps per motion cycle.
    pub steps_per_cycle: usize,
    /// Cycles simulated.
    pub cycles: usize,
    /// The last this many cycles are averaged.
    pub average_cycles: usize,
    /// The amplitudes are ramped in over this many cycles by `sin²` (0: impulsive start), so the
    /// starting vortex is weak.
    pub ramp_cycles: f64,
    /// Wake model.
    pub wake: WakeModel,
    /// Wake core radius over the chord (Scully core); 0 for point vortices.
    pub core_radius_chords: f64,
    /// Shed-vortex placement fraction of the trailing edge's last step.
    pub shed_fraction: f64,
}

/// Fewest and most steps per cycle [`auto_steps_per_cycle`] picks.
pub const AUTO_STEPS_PER_CYCLE: (usize, usize) = (40, 300);

/// Steps per cycle that make the wake-vortex spacing `U Δt` equal the panel length `c/N`
/// (`π N / k`), so the shed vortices continue the bound lattice across the trailing edge —
/// the ratio at which the method converges cleanly (docs/validation.md) — clamped to
/// [`AUTO_STEPS_PER_CYCLE`]: at least 40 to resolve the cycle, at most 300 to bound the cost of
/// the free wake at low `k` (where the wake spacing then exceeds the panel length).
pub fn auto_steps_per_cycle(panels: usize, reduced_frequency: f64) -> usize {
    let (lo, hi) = AUTO_STEPS_PER_CYCLE;
    let n = (PI * panels as f64 / reduced_frequency).round();
    if n.is_finite() {
        (n.max(lo as f64).min(hi as f64)) as usize
    } else {
        hi
    }
}

impl PlateNumerics {
    /// The defaults with the steps per cycle of [`auto_steps_per_cycle`] for `motion`.
    pub fn for_motion(motion: &HeavePitch) -> Self {
        let d = Self::default();
        let k = PI * motion.frequency * motion.chord / motion.speed;
        Self {
            steps_per_cycle: auto_steps_per_cycle(d.panels, k),
            ..d
        }
    }
}

impl Default for PlateNumerics {
    /// 60 panels, 150 steps per cycle (see [`PlateNumerics::for_motion`]), 5 cycles with the last 2 averaged, a one-cycle ramp,
    /// free wake, Scully core of 0.1 % chord, shedding at 0.25.
    fn default() -> Self {
        Self {
            panels: 60,
            steps_per_cycle: 150,
            cycles: 5,
            average_cycles: 2,
            ramp_cycles: 1.0,
            wake: WakeModel::Free,
            core_radius_chords: 1e-3,
            shed_fraction: 0.25,
        }
    }
}

/// Cycle means and first harmonics of a plate run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlateResult {
    /// `k = π f c / U`.
    pub reduced_frequency: f64,
    /// `St = 2 f A / U` with `A = |h₀ − (c − x_p) θ₀ e^{iφ}|` the trailing edge's amplitude
    /// (peak-to-peak excursion `2A`, small angles).
    pub strouhal_number: f64,
    /// Mean thrust per span, N/m (thrust = −x-force).
    pub mean_thrust: f64,
    /// `mean_thrust / (½ρU²c)`.
    pub mean_thrust_coefficient: f64,
    /// Mean leading-edge suction (its upstream component) over `½ρU²c`.
    pub mean_suction_coefficient: f64,
    /// Mean lift (y-force) over `½ρU²c`.
    pub mean_lift_coefficient: f64,
    /// Amplitude of the lift coefficient's first harmonic.
    pub lift_coefficient_amplitude: f64,
    /// Its phase relative to `sin ωt` (the heave), rad.
    pub lift_phase: f64,
    /// Mean input power (work rate of the plate on the fluid), W/m.
    pub mean_power: f64,
    /// `mean_power / (½ρU³c)`.
    pub mean_power_coefficient: f64,
    /// `mean_thrust U / mean_power`.
    pub propulsive_efficiency: f64,
    /// Steps taken.
    pub time_steps: usize,
    /// Largest `|Σ bound + Σ wake|` over the run relative to the largest `|Σ bound|`
    /// (Kelvin's theorem, round-off only).
    pub kelvin_residual: f64,
}

/// The plate's node positions and velocities at time `t` for `motion` with a ramp of `ramp`
/// s: leading edge at `x = 0` before pitching, pivot at `x_p = pivot · c`; heave
/// `e(t) h₀ sin ωt` up, pitch `e(t) θ₀ sin(ωt + φ)` nose up, `e` the `sin²` ramp.
pub fn plate_nodes(motion: &HeavePitch, ramp: f64, t: f64, pos: &mut [V2], vel: &mut [V2]) {
    let w = 2.0 * PI * motion.frequency;
    let (e, de) = if ramp > 0.0 && t < ramp {
        let a = 0.5 * PI / ramp;
        ((a * t).sin().powi(2), a * (2.0 * a * t).sin())
    } else {
        (1.0, 0.0)
    };
    let (sh, ch) = (w * t).sin_cos();
    let (sp, cp) = (w * t + motion.phase).sin_cos();
    let h = e * motion.heave * sh;
    let hd = de * motion.heave * sh + e * motion.heave * w * ch;
    let th = e * motion.pitch * sp;
    let thd = de * motion.pitch * sp + e * motion.pitch * w * cp;
    let (st, ct) = th.sin_cos();
    let n = pos.len() - 1;
    let xp = motion.pivot * motion.chord;
    for i in 0..=n {
        let r = motion.chord * i as f64 / n as f64 - xp;
        pos[i] = [xp + r * ct, h - r * st];
        vel[i] = [-r * st * thd, hd - r * ct * thd];
    }
}

/// Validate a motion: positive finite chord, speed, density, frequency; finite amplitudes
/// and phase; pivot finite.
pub fn check_motion(m: &HeavePitch) -> Result<(), FoilError> {
    for (name, v) in [
        ("chord", m.chord),
        ("speed", m.speed),
        ("density", m.density),
        ("frequency", m.frequency),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(FoilError::InvalidInput(format!(
                "{name} = {v} must be finite and > 0"
            )));
        }
    }
    for (name, v) in [
        ("heave", m.heave),
        ("pitch", m.pitch),
        ("phase", m.phase),
        ("pivot", m.pivot),
    ] {
        if !v.is_finite() {
            return Err(FoilError::InvalidInput(format!(
                "{name} = {v} must be finite"
            )));
        }
    }
    Ok(())
}

/// Simulate `motion` with `num` and reduce the last cycles: the heaving and pitching plate of
/// `caudal foil`, in a stream `[U, 0]` with the plate's leading edge starting at the origin.
pub fn run_plate(motion: &HeavePitch, num: &PlateNumerics) -> Result<PlateResult, FoilError> {
    check_motion(motion)?;
    if num.steps_per_cycle < 4 || num.cycles == 0 || num.average_cycles == 0 {
        return Err(FoilError::InvalidInput(format!(
            "steps_per_cycle = {} (≥ 4), cycles = {} (≥ 1) and average_cycles = {} (≥ 1) are \
             out of range",
            num.steps_per_cycle, num.cycles, num.average_cycles
        )));
    }
    if num.average_cycles > num.cycles {
        return Err(FoilError::InvalidInput(format!(
            "average_cycles = {} exceeds cycles = {}",
            num.average_cycles, num.cycles
        )));
    }
    if !(num.ramp_cycles.is_finite() && num.ramp_cycles >= 0.0) {
        return Err(FoilError::InvalidInput(format!(
            "ramp_cycles = {} must be finite and ≥ 0",
            num.ramp_cycles
        )));
    }
    if !(num.core_radius_chords.is_finite() && num.core_radius_chords >= 0.0) {
        return Err(FoilError::InvalidInput(format!(
            "core_radius_chords = {} must be finite and ≥ 0",
            num.core_radius_chords
        )));
    }
    let total = num.steps_per_cycle * num.cycles;
    let mut cfg = FoilConfig::new(
        num.panels,
        motion.density,
        [motion.speed, 0.0],
        motion.chord,
    );
    cfg.wake = num.wake;
    cfg.core = VortexCore::Scully {
        radius: num.core_radius_chords * motion.chord,
    };
    cfg.shed_fraction = num.shed_fraction;
    cfg.planned_steps = total + 1;
    let mut foil = VortexFoil::new(cfg)?;
    let period = 1.0 / motion.frequency;
    let dt = period / num.steps_per_cycle as f64;
    let ramp = num.ramp_cycles * period;
    let mut pos = vec![[0.0; 2]; num.panels + 1];
    let mut vel = vec![[0.0; 2]; num.panels + 1];
    let first_avg = total - num.average_cycles * num.steps_per_cycle + 1;
    let w = 2.0 * PI * motion.frequency;
    let (mut thrust, mut suction, mut lift, mut power, mut ls, mut lc) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut kelvin, mut bound_max) = (0.0f64, 0.0f64);
    for step in 1..=total {
        let t = step as f64 * dt;
        plate_nodes(motion, ramp, t, &mut pos, &mut vel);
        let loads = foil.step(
            dt,
            &BodyState {
                positions: &pos,
                velocities: &vel,
            },
        )?;
        kelvin = kelvin.max((loads.bound_circulation + loads.wake_circulation).abs());
        bound_max = bound_max.max(loads.bound_circulation.abs());
        if step >= first_avg {
            thrust -= loads.force[0];
            suction -= loads.suction[0];
            lift += loads.force[1];
            ls += loads.force[1] * (w * t).sin();
            lc += loads.force[1] * (w * t).cos();
            power -= loads.power_to_body;
        }
    }
    let count = (total + 1 - first_avg) as f64;
    let q = 0.5 * motion.density * motion.speed.powi(2) * motion.chord;
    let (a, b) = (2.0 * ls / count / q, 2.0 * lc / count / q);
    let thrust = thrust / count;
    let power = power / count;
    // Trailing-edge excursion amplitude: |h₀ − (c − x_p) θ₀ e^{iφ}| (small angles).
    let arm = motion.chord * (1.0 - motion.pivot);
    let te = (motion.heave - arm * motion.pitch * motion.phase.cos())
        .hypot(arm * motion.pitch * motion.phase.sin());
    Ok(PlateResult {
        reduced_frequency: PI * motion.frequency * motion.chord / motion.speed,
        strouhal_number: 2.0 * motion.frequency * te / motion.speed,
        mean_thrust: thrust,
        mean_thrust_coefficient: thrust / q,
        mean_suction_coefficient: suction / count / q,
        mean_lift_coefficient: lift / count / q,
        lift_coefficient_amplitude: a.hypot(b),
        lift_phase: b.atan2(a),
        mean_power: power,
        mean_power_coefficient: power / (q * motion.speed),
        propulsive_efficiency: thrust * motion.speed / power,
        time_steps: total,
        kelvin_residual: if bound_max > 0.0 {
            kelvin / bound_max
        } else {
            0.0
        },
    })
}
