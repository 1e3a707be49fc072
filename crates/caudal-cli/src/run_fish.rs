//! `caudal run` for the two five-bar fish (issue 15, item 1): the stiffness fish of chapter 4
//! and the bistable fish of chapter 5. Their gaits are end-point paths of the five-bar; the
//! loop turns each cycle's point into the two servo angles `(φ₁, φ₂)` = `(θ_A, θ_B)` by the
//! mechanism's inverse kinematics (eqs. 4.10–4.13, 5.4), clips them to the servos' limits
//! (`[mechanism]` `phi*_deg`) and no-load speed (counted in `commands_clipped`), and refuses a
//! point the mechanism cannot reach (counted in `commands_unreachable`; the servos hold their
//! last goal, the point is never sent).
//!
//! - Stiffness fish: `θ₁ = A sin 2πft + B` (eq. 4.9, [`caudal_core::Stroke`], push-to-return
//!   ratio for turning, Fig. 4.22) on the arc `C = (δ + d₀ cos θ₁, d₀ sin θ₁)` (eq. 4.8) with
//!   `d₀ = (d₀ + L_s) − L_s`. The slider's free length `L_s` changes online
//!   ([`FishDrive::set_slider`], Fig. 4.21) by a smooth (smoothstep) move at
//!   [`SLIDER_SPEED_M_S`], within `[spring] min_free_length_m … max_free_length_m`.
//! - Bistable fish: the monostable arc (eqs. 5.5–5.6) or the bistable stroke (eqs.
//!   5.19–5.20) of [`caudal_core::SpineDrive`]; a change of mode or of the turning bias
//!   ([`FishDrive::set_mode`], [`FishDrive::set_bias`]) waits for the next beat boundary
//!   (`t f` an integer: the spine straight and the stroke starting) and then blends the old
//!   path into the new one over one ramp (`gait.ramp_s`, at least one beat), so the spine is
//!   never snapped mid-stroke.
//!
//! The operator (`--console`, `--script`) steers the same drive ([`setpoint`] gives the
//! bounds): stiffness moves the slider, the mode toggle and turns go to the calls above, and
//! frequency and amplitude changes are smooth and phase-continuous (the stiffness fish's
//! frequency follows a smoothstep whose integral is the phase; the bistable fish's new path
//! starts its phase on the beat boundary); stop and forward ramp the stroke's swing to zero
//! and back over one beat.
//!
//! The twin ([`FishTwin`]) is the fish's engine model with its prescribed drive (the plate's
//! angle θ₁, or the spine end E on its pin) replaced by a gait that follows the loop's servo
//! goals ([`ServoGoals`]: each servo a critically damped second-order position loop, then the
//! mechanism's forward kinematics); see docs/assumptions.md ("The fish twins of caudal run").
//! A slider move rebuilds the stiffness fish's model (its PRBM lengths and spring
//! `K_s = E I / L_s`, eqs. 4.14–4.16) with the state carried over, each time the slider has
//! moved [`SLIDER_REBUILD_M`] or reached its target.

use crate::operator::{self, Action, FishChange, Refusal};
use crate::run::{write_run_toml, Args, Pacer, RobotArg, Telemetry};
use crate::run_sensors::{Head, TwinSensors};
use crate::UserError;
use anyhow::{Context, Result};
use caudal_core::mechanism::FiveBar;
use caudal_core::{Command, Gait, JointCommand, Servo, Simulator, SpineDrive, Stroke};
use caudal_robots::{BistableFile, BuildOptions, FishFile, GaitKind, GaitSpec, Robot};
use caudal_runtime::bus::{ServoBus, ServoFeedback};
use caudal_runtime::dynamixel::DynamixelBus;
use std::io::Write;
use std::time::Instant;

/// Speed of the stiffness fish's slider, m/s (assumed: Fig. 4.21 moves it between strokes).
pub const SLIDER_SPEED_M_S: f64 = 0.02;
/// The twin's model is rebuilt each time the slider has moved this far, m.
pub const SLIDER_REBUILD_M: f64 = 0.0005;
/// Natural frequency of the twin's servo position loops, rad/s.
const SERVO_LOOP_RAD_S: f64 = 60.0;

/// Operator schedules of `caudal run` for the fish (each `T:VALUE`, repeatable).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct FishArgs {
    /// Stiffness fish: move the slider to free length L_s (m) at time T (s), e.g. `2:0.012`.
    #[arg(long = "slider-m", value_name = "T:L_S")]
    slider: Vec<String>,
    /// Bistable fish: switch to `monostable` or `bistable` at the first beat boundary after
    /// T (s), e.g. `3:monostable`.
    #[arg(long = "mode", value_name = "T:MODE")]
    mode: Vec<String>,
    /// Turning bias (degrees) from time T (s), e.g. `4:10`.
    #[arg(long = "bias-deg", value_name = "T:DEG")]
    bias: Vec<String>,
}

impl FishArgs {
    /// Whether any schedule was given.
    pub fn any(&self) -> bool {
        !(self.slider.is_empty() && self.mode.is_empty() && self.bias.is_empty())
    }
}

/// One scheduled operator request.
#[derive(Clone, Debug, PartialEq)]
enum Request {
    Slider(f64),
    Mode(GaitKind),
    Bias(f64),
}

fn schedule(f: &FishArgs) -> Result<Vec<(f64, Request)>> {
    let mut out = Vec::new();
    let split = |flag: &str, s: &str| -> Result<(f64, String)> {
        let (t, v) = s
            .split_once(':')
            .ok_or_else(|| UserError(format!("{flag} {s}: expected T:VALUE")))?;
        let t: f64 = t
            .trim()
            .parse()
            .map_err(|_| UserError(format!("{flag} {s}: T must be a number of seconds")))?;
        if !(t.is_finite() && t >= 0.0) {
            return Err(UserError(format!("{flag} {s}: T must be ≥ 0")).into());
        }
        Ok((t, v.trim().to_string()))
    };
    let number = |flag: &str, s: &str, v: &str| -> Result<f64> {
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| UserError(format!("{flag} {s}: VALUE must be a number")).into())
    };
    for s in &f.slider {
        let (t, v) = split("--slider-m", s)?;
        out.push((t, Request::Slider(number("--slider-m", s, &v)?)));
    }
    for s in &f.bias {
        let (t, v) = split("--bias-deg", s)?;
        out.push((t, Request::Bias(number("--bias-deg", s, &v)?.to_radians())));
    }
    for s in &f.mode {
        let (t, v) = split("--mode", s)?;
        let kind = match v.as_str() {
            "monostable" => GaitKind::Monostable,
            "bistable" => GaitKind::Bistable,
            _ => {
                return Err(
                    UserError(format!("--mode {s}: MODE must be monostable or bistable")).into(),
                )
            }
        };
        out.push((t, Request::Mode(kind)));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

/// Smoothstep `3s² − 2s³` of `s` clipped to [0, 1].
fn smooth(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// A value moving smoothly from one setting to the next.
#[derive(Clone, Copy, Debug)]
struct Ramp {
    from: f64,
    to: f64,
    t0: f64,
    duration: f64,
}

impl Ramp {
    fn at(&self, t: f64) -> f64 {
        if self.duration <= 0.0 {
            return self.to;
        }
        self.from + (self.to - self.from) * smooth((t - self.t0) / self.duration)
    }
    fn done(&self, t: f64) -> bool {
        t >= self.t0 + self.duration
    }
    fn set(&mut self, t: f64, to: f64, duration: f64) {
        self.from = self.at(t);
        self.to = to;
        self.t0 = t;
        self.duration = duration;
    }
}

/// A frequency moving smoothly (smoothstep) from one setting to the next, and the phase it
/// carries: the phase (cycles) is the frequency's integral, so it never jumps.
#[derive(Clone, Copy, Debug)]
struct Beat {
    /// Phase at `t0`, cycles.
    phase0: f64,
    from: f64,
    to: f64,
    t0: f64,
    duration: f64,
}

impl Beat {
    fn steady(f: f64) -> Self {
        Self {
            phase0: 0.0,
            from: f,
            to: f,
            t0: 0.0,
            duration: 0.0,
        }
    }
    /// Frequency at `t`, Hz.
    fn frequency(&self, t: f64) -> f64 {
        if self.duration <= 0.0 {
            return self.to;
        }
        self.from + (self.to - self.from) * smooth((t - self.t0) / self.duration)
    }
    /// Phase at `t`, cycles: ∫ f dt, with ∫₀ᵘ smoothstep = u³ − u⁴/2.
    fn phase(&self, t: f64) -> f64 {
        let d = self.duration;
        let tau = t - self.t0;
        if d <= 0.0 || tau >= d {
            let ramp = if d > 0.0 {
                d * (self.from + 0.5 * (self.to - self.from))
            } else {
                0.0
            };
            return self.phase0 + ramp + self.to * (tau - d.max(0.0));
        }
        let u = (tau / d).max(0.0);
        self.phase0 + d * (self.from * u + (self.to - self.from) * (u.powi(3) - 0.5 * u.powi(4)))
    }
    /// Move to `f` from `t` over `duration`, the phase carried on.
    fn set(&mut self, t: f64, f: f64, duration: f64) {
        *self = Self {
            phase0: self.phase(t),
            from: self.frequency(t),
            to: f,
            t0: t,
            duration,
        };
    }
}

/// The stiffness fish's gait on the laptop: θ₁ stroke on the slider's arc.
struct StiffnessGait {
    file: FishFile,
    /// The stroke's shape (amplitude, frequency and phase come from the ramps below).
    stroke: Stroke,
    beat: Beat,
    amplitude: Ramp,
    bias: Ramp,
    slider: Ramp,
}

/// The bistable fish's gait on the laptop: the spine-end path, its changes on beat
/// boundaries.
struct BistableGait {
    file: BistableFile,
    spec: GaitSpec,
    drive: SpineDrive,
    /// Start of `drive`'s time (its phase is 0 there: a beat boundary).
    t0: f64,
    /// The path being blended out (and its start of time), the blend's start and length.
    blend: Option<(SpineDrive, f64, f64, f64)>,
    /// A requested spec waiting for the next beat boundary.
    pending: Option<GaitSpec>,
    switches: Vec<f64>,
}

impl BistableGait {
    fn period(&self) -> f64 {
        1.0 / self.spec.frequency_hz
    }

    /// The spec after the pending change.
    fn ahead(&self) -> &GaitSpec {
        self.pending.as_ref().unwrap_or(&self.spec)
    }

    fn point(&mut self, t: f64, dt: f64, scale: f64) -> Result<[f64; 2]> {
        if let Some(spec) = &self.pending {
            // The cycle nearest the next beat boundary ((t − t0) f an integer) takes the change.
            let f = self.spec.frequency_hz;
            let boundary = self.t0 + ((t - self.t0 - 0.5 * dt) * f).ceil() / f;
            if boundary < t + 0.5 * dt {
                let mut next = self
                    .file
                    .drive(spec)
                    .map_err(|e| UserError(e.to_string()))?;
                next.ramp = 0.0; // the blend below is the ramp
                let len = self.spec.ramp_s.max(self.period());
                self.blend = Some((self.drive, self.t0, t, len));
                self.drive = next;
                // The new path starts its phase here, so a new frequency continues the stroke.
                self.t0 = t;
                self.spec = spec.clone();
                self.pending = None;
                self.switches.push(t);
            }
        }
        // Stopped and restarted strokes: the swing scaled (the path's shape kept).
        let scaled = |d: &SpineDrive| SpineDrive {
            amplitude: d.amplitude * scale,
            ..*d
        };
        let p = scaled(&self.drive).point(t - self.t0).0;
        Ok(match self.blend {
            Some((old, old_t0, t0, len)) if t < t0 + len => {
                let s = smooth((t - t0) / len);
                let q = scaled(&old).point(t - old_t0).0;
                [q[0] + s * (p[0] - q[0]), q[1] + s * (p[1] - q[1])]
            }
            _ => {
                self.blend = None;
                p
            }
        })
    }
}

/// The laptop's side of a fish run: its gait, the mechanism, the servos' limits, and the
/// operator's online changes.
pub struct FishDrive {
    gait: FishGait,
    /// Stroke scale: 1 swimming, 0 stopped (`set_running`), reached over one beat.
    scale: Ramp,
    /// The mechanism with unbounded servo angles (the limits clip, they do not refuse).
    mechanism: FiveBar,
    /// `[lo, hi]` of φ₁ and φ₂, rad.
    limits: [[f64; 2]; 2],
    /// No-load speed, rad/s.
    speed: f64,
}

enum FishGait {
    Stiffness(Box<StiffnessGait>),
    Bistable(Box<BistableGait>),
}

impl FishDrive {
    /// The drive of a five-bar fish, `None` for other layouts.
    pub fn of(robot: &Robot) -> Option<Result<Self>> {
        if let Some(f) = robot.get::<FishFile>() {
            return Some(Self::stiffness(f));
        }
        robot.get::<BistableFile>().map(Self::bistable)
    }

    fn with_limits(mech: FiveBar, rpm: f64, gait: FishGait) -> Self {
        let limits = [
            [mech.phi1_min, mech.phi1_max],
            [mech.phi2_min, mech.phi2_max],
        ];
        let mechanism = FiveBar {
            phi1_min: f64::NEG_INFINITY,
            phi1_max: f64::INFINITY,
            phi2_min: f64::NEG_INFINITY,
            phi2_max: f64::INFINITY,
            ..mech
        };
        Self {
            gait,
            scale: Ramp {
                from: 1.0,
                to: 1.0,
                t0: 0.0,
                duration: 0.0,
            },
            mechanism,
            limits,
            speed: rpm * std::f64::consts::TAU / 60.0,
        }
    }

    fn stiffness(f: &FishFile) -> Result<Self> {
        let g = &f.gait;
        let stroke = Stroke {
            bias: 0.0,
            ..FishFile::stroke(g)
        };
        let bias = g.bias_deg.to_radians();
        let ls = f.spring.free_length_m;
        Ok(Self::with_limits(
            f.five_bar(),
            f.servo.no_load_speed_rpm,
            FishGait::Stiffness(Box::new(StiffnessGait {
                file: f.clone(),
                stroke,
                beat: Beat::steady(g.frequency_hz),
                amplitude: Ramp {
                    from: stroke.amplitude,
                    to: stroke.amplitude,
                    t0: 0.0,
                    duration: 0.0,
                },
                bias: Ramp {
                    from: bias,
                    to: bias,
                    t0: 0.0,
                    duration: 0.0,
                },
                slider: Ramp {
                    from: ls,
                    to: ls,
                    t0: 0.0,
                    duration: 0.0,
                },
            })),
        ))
    }

    fn bistable(f: &BistableFile) -> Result<Self> {
        let drive = f.drive(&f.gait).map_err(|e| UserError(e.to_string()))?;
        Ok(Self::with_limits(
            f.five_bar(),
            f.servo.no_load_speed_rpm,
            FishGait::Bistable(Box::new(BistableGait {
                file: f.clone(),
                spec: f.gait.clone(),
                drive,
                t0: 0.0,
                blend: None,
                pending: None,
                switches: Vec::new(),
            })),
        ))
    }

    /// Move the stiffness fish's slider to free length `ls` (m) from time `t`: a smooth move
    /// at [`SLIDER_SPEED_M_S`]; refused outside `[spring] min_free_length_m …
    /// max_free_length_m` or on another robot.
    pub fn set_slider(&mut self, t: f64, ls: f64) -> Result<()> {
        let FishGait::Stiffness(g) = &mut self.gait else {
            return Err(UserError("the slider is the stiffness fish's".into()).into());
        };
        let s = &g.file.spring;
        if !(ls.is_finite() && ls >= s.min_free_length_m && ls <= s.max_free_length_m) {
            return Err(UserError(format!(
                "slider L_s = {ls} m is out of range: {} … {} m (spring.min_free_length_m … spring.max_free_length_m)",
                s.min_free_length_m, s.max_free_length_m
            ))
            .into());
        }
        let from = g.slider.at(t);
        // Smoothstep's peak rate is 1.5 times its mean.
        let duration = 1.5 * (ls - from).abs() / SLIDER_SPEED_M_S;
        g.slider.set(t, ls, duration);
        Ok(())
    }

    /// The slider's free length at `t` (m), `None` for the bistable fish.
    pub fn slider(&self, t: f64) -> Option<f64> {
        match &self.gait {
            FishGait::Stiffness(g) => Some(g.slider.at(t)),
            FishGait::Bistable(_) => None,
        }
    }

    /// Whether the slider has reached its target by `t`.
    pub fn slider_arrived(&self, t: f64) -> bool {
        match &self.gait {
            FishGait::Stiffness(g) => g.slider.done(t),
            FishGait::Bistable(_) => true,
        }
    }

    /// Switch the bistable fish to `kind` (monostable or bistable) at the next beat boundary.
    pub fn set_mode(&mut self, kind: GaitKind) -> Result<()> {
        let FishGait::Bistable(g) = &mut self.gait else {
            return Err(UserError("modes are the bistable fish's".into()).into());
        };
        if g.ahead().kind == kind {
            return Ok(());
        }
        let mut spec = g.ahead().clone();
        spec.kind = kind;
        // Refuse a path the five-bar does not reach before anything changes.
        g.file.drive(&spec).map_err(|e| UserError(e.to_string()))?;
        g.pending = Some(spec);
        Ok(())
    }

    /// Turning bias (rad) from `t`: the stiffness fish's θ₁ moves to it smoothly over one
    /// beat; the bistable fish's path changes at the next beat boundary.
    pub fn set_bias(&mut self, t: f64, bias: f64) -> Result<()> {
        match &mut self.gait {
            FishGait::Stiffness(g) => {
                let beat = 1.0 / g.beat.frequency(t);
                g.bias.set(t, bias, beat);
            }
            FishGait::Bistable(g) => {
                if (g.ahead().bias_deg - bias.to_degrees()).abs() < 1e-9 {
                    return Ok(());
                }
                let mut spec = g.ahead().clone();
                spec.bias_deg = bias.to_degrees();
                g.file.drive(&spec).map_err(|e| UserError(e.to_string()))?;
                g.pending = Some(spec);
            }
        }
        Ok(())
    }

    /// Beat frequency `f` (Hz) from `t`: the stiffness fish's stroke moves to it smoothly over
    /// one beat with its phase carried on; the bistable fish's path changes at the next beat
    /// boundary and starts its phase there. Refused unless `0 < f ≤ max_hz`.
    pub fn set_frequency(&mut self, t: f64, f: f64, max_hz: f64) -> Result<()> {
        if !(f.is_finite() && f > 0.0 && f <= max_hz) {
            return Err(UserError(format!(
                "frequency {f} Hz is out of range: 0 < f ≤ {max_hz} Hz (servo.max_frequency_hz)"
            ))
            .into());
        }
        match &mut self.gait {
            FishGait::Stiffness(g) => {
                let beat = 1.0 / g.beat.frequency(t);
                g.beat.set(t, f, beat);
            }
            FishGait::Bistable(g) => {
                let mut spec = g.ahead().clone();
                spec.frequency_hz = f;
                g.file.drive(&spec).map_err(|e| UserError(e.to_string()))?;
                g.pending = Some(spec);
            }
        }
        Ok(())
    }

    /// Stroke amplitude `a` (rad) from `t`: the stiffness fish's θ₁ amplitude, reached
    /// smoothly over one beat; the bistable fish's monostable arc (eq. 5.6), at the next beat
    /// boundary. Refused for a path the five-bar does not reach.
    pub fn set_amplitude(&mut self, t: f64, a: f64) -> Result<()> {
        if !(a.is_finite() && a >= 0.0) {
            return Err(UserError(format!("amplitude {a} rad must be ≥ 0")).into());
        }
        match &mut self.gait {
            FishGait::Stiffness(g) => {
                let beat = 1.0 / g.beat.frequency(t);
                g.amplitude.set(t, a, beat);
            }
            FishGait::Bistable(g) => {
                let mut spec = g.ahead().clone();
                spec.amplitude_deg = a.to_degrees();
                let d = g.file.drive(&spec).map_err(|e| UserError(e.to_string()))?;
                g.file
                    .check_reach(&d)
                    .map_err(|e| UserError(e.to_string()))?;
                g.pending = Some(spec);
            }
        }
        Ok(())
    }

    /// Swim (`true`) or stop: the stroke's swing ramps to its setting or to zero over one
    /// beat (the bias is the caller's).
    pub fn set_running(&mut self, t: f64, on: bool) {
        let beat = match &self.gait {
            FishGait::Stiffness(g) => 1.0 / g.beat.frequency(t),
            FishGait::Bistable(g) => g.period(),
        };
        self.scale.set(t, if on { 1.0 } else { 0.0 }, beat);
    }

    /// The bistable fish's mode once its pending change has landed.
    fn mode_ahead(&self) -> Option<GaitKind> {
        match &self.gait {
            FishGait::Bistable(g) => Some(g.ahead().kind),
            FishGait::Stiffness(_) => None,
        }
    }

    /// Times (s) at which a mode or bias change of the bistable fish took effect.
    pub fn switches(&self) -> &[f64] {
        match &self.gait {
            FishGait::Bistable(g) => &g.switches,
            FishGait::Stiffness(_) => &[],
        }
    }

    /// The bistable fish's mode now.
    fn mode(&self) -> Option<GaitKind> {
        match &self.gait {
            FishGait::Bistable(g) => Some(g.spec.kind),
            FishGait::Stiffness(_) => None,
        }
    }

    /// The end point the gait asks for at `t` (mechanism frame), m.
    fn point(&mut self, t: f64, dt: f64) -> Result<[f64; 2]> {
        let scale = self.scale.at(t);
        match &mut self.gait {
            FishGait::Stiffness(g) => {
                let stroke = Stroke {
                    amplitude: scale * g.amplitude.at(t),
                    frequency: g.beat.frequency(t),
                    phase0: g.beat.phase(t),
                    ..g.stroke
                };
                let th = stroke.at(0.0).angle + g.bias.at(t); // eq. (4.9), at the carried phase
                let d0 = g.file.slider().d0(g.slider.at(t));
                let delta = g.file.mechanism.pivot_offset_m;
                Ok([delta + d0 * th.cos(), d0 * th.sin()]) // eq. (4.8)
            }
            FishGait::Bistable(g) => g.point(t, dt, scale),
        }
    }

    /// Servo goals for cycle `c` at `t`: the inverse kinematics of the gait's point, clipped
    /// to the servos' limits and (after the first cycle) to the no-load speed from `last`.
    /// Returns whether the point was reachable; an unreachable one leaves the goals at `last`.
    pub fn goals(
        &mut self,
        c: usize,
        t: f64,
        dt: f64,
        last: &[f64],
        goals: &mut [f64],
        clipped: &mut [bool],
    ) -> Result<bool> {
        let p = self.point(t, dt)?;
        let Ok((a, b)) = self.mechanism.inverse(p) else {
            goals.copy_from_slice(last);
            clipped.iter_mut().for_each(|x| *x = true);
            return Ok(false);
        };
        for (j, want) in [a, b].into_iter().enumerate() {
            let [lo, hi] = self.limits[j];
            let mut g = want.clamp(lo, hi);
            if c > 0 {
                let step = self.speed * dt;
                g = g.clamp(last[j] - step, last[j] + step);
            }
            clipped[j] = (g - want).abs() > 1e-12;
            goals[j] = g;
        }
        Ok(true)
    }

    /// The servo angles at the gait's start (the straight tail), rad.
    fn start(&mut self) -> [f64; 2] {
        let p = self.point(0.0, 0.0).unwrap_or([0.0; 2]);
        self.mechanism
            .inverse(p)
            .map(|(a, b)| [a, b])
            .unwrap_or([0.0; 2])
    }
}

/// Largest amplitude or bias the operator's bounds scan, degrees.
const SCAN_MAX_DEG: f64 = 90.0;

/// The largest value of `0, 1, 2, … max_deg` degrees (as rad) for which `ok` holds on every
/// step up to it (0 when even 1° fails).
fn largest(max_deg: f64, ok: impl Fn(f64) -> bool) -> f64 {
    let mut best = 0.0;
    let mut d = 1.0;
    while d <= max_deg + 1e-9 {
        if !ok(d.to_radians()) {
            break;
        }
        best = d;
        d += 1.0;
    }
    best.to_radians()
}

/// The operator's setpoints of a fish and their bounds (docs/runtime.md): frequency up to
/// `servo.max_frequency_hz`; amplitude up to the largest whose path the five-bar reaches
/// within the servos' limits (the stiffness fish at zero bias at L_s = min, file and max;
/// the bistable fish's monostable arc); bias up to ± [`operator::TURN_BIAS_DEG`] (or the
/// file's |bias|), less where the file's stroke with that bias leaves the workspace.
pub fn setpoint(robot: &Robot) -> Option<operator::GaitSetpoint> {
    let turn = |g: &GaitSpec| operator::TURN_BIAS_DEG.max(g.bias_deg.abs());
    if let Some(f) = robot.get::<FishFile>() {
        let g = &f.gait;
        let at = |ls: f64| {
            let mut c = f.clone();
            c.spring.free_length_m = ls;
            c
        };
        let s = &f.spring;
        let files = [at(s.min_free_length_m), f.clone(), at(s.max_free_length_m)];
        let reach = |a: f64, b: f64| {
            let spec = GaitSpec {
                amplitude_deg: a.to_degrees(),
                bias_deg: b.to_degrees(),
                ..g.clone()
            };
            files.iter().all(|c| c.check_reach(&spec).is_ok())
        };
        let amplitude_max = largest(SCAN_MAX_DEG, |a| reach(a, 0.0));
        let a = g.amplitude_deg.to_radians();
        let bias_max = largest(turn(g), |b| reach(a, b) && reach(a, -b));
        return Some(
            operator::GaitSetpoint::for_fish(g, f.servo.max_frequency_hz, amplitude_max, bias_max)
                .with_free_length(operator::FreeLength {
                    value_m: s.free_length_m,
                    min_m: s.min_free_length_m,
                    max_m: s.max_free_length_m,
                }),
        );
    }
    let f = robot.get::<BistableFile>()?;
    let g = &f.gait;
    let reach = |spec: GaitSpec| {
        f.drive(&spec)
            .map(|d| f.check_reach(&d).is_ok())
            .unwrap_or(false)
    };
    let amplitude_max = largest(SCAN_MAX_DEG, |a| {
        reach(GaitSpec {
            kind: GaitKind::Monostable,
            amplitude_deg: a.to_degrees(),
            bias_deg: 0.0,
            ..g.clone()
        })
    });
    let bias_max = largest(turn(g), |b| {
        [GaitKind::Monostable, GaitKind::Bistable]
            .into_iter()
            .all(|kind| {
                [b, -b].into_iter().all(|b| {
                    reach(GaitSpec {
                        kind,
                        bias_deg: b.to_degrees(),
                        ..g.clone()
                    })
                })
            })
    });
    let mode = if g.kind == GaitKind::Monostable {
        operator::Mode::Monostable
    } else {
        operator::Mode::Bistable
    };
    Some(
        operator::GaitSetpoint::for_fish(g, f.servo.max_frequency_hz, amplitude_max, bias_max)
            .with_mode(mode),
    )
}

/// The operator steers the fish's drive: each applied action becomes a [`FishDrive`] call.
struct OperatorSteer<'a> {
    drive: &'a mut FishDrive,
    max_hz: f64,
}

impl operator::Steer for OperatorSteer<'_> {
    fn take(
        &mut self,
        t: f64,
        a: Action,
        e: &operator::Effect,
        sp: &operator::GaitSetpoint,
    ) -> Result<(), Refusal> {
        let refused = |e: anyhow::Error| Refusal::Refused(e.to_string());
        let d = &mut *self.drive;
        match a {
            Action::Forward | Action::Stop => {
                d.set_bias(t, if sp.running { sp.bias } else { 0.0 })
                    .map_err(refused)?;
                d.set_running(t, sp.running);
                Ok(())
            }
            // Stopped: the bias is kept for the restart.
            Action::TurnLeft | Action::TurnRight | Action::Straight if !sp.running => Ok(()),
            Action::TurnLeft | Action::TurnRight | Action::Straight => {
                d.set_bias(t, sp.bias).map_err(refused)
            }
            Action::FrequencyUp | Action::FrequencyDown => d
                .set_frequency(t, sp.frequency, self.max_hz)
                .map_err(refused),
            Action::AmplitudeUp | Action::AmplitudeDown => {
                if d.mode_ahead() == Some(GaitKind::Bistable) {
                    return Err(Refusal::NotApplicable(
                        "the bistable stroke swings past the spine's snap angle (gait.delta_l_m); the amplitude is the monostable arc's".into(),
                    ));
                }
                d.set_amplitude(t, sp.amplitude).map_err(refused)
            }
            Action::StiffnessUp | Action::StiffnessDown => match e.fish {
                Some(FishChange::FreeLength(ls)) => d.set_slider(t, ls).map_err(refused),
                _ => Ok(()),
            },
            Action::ToggleMode => match e.fish {
                Some(FishChange::Mode(m)) => d
                    .set_mode(match m {
                        operator::Mode::Monostable => GaitKind::Monostable,
                        operator::Mode::Bistable => GaitKind::Bistable,
                    })
                    .map_err(refused),
                _ => Ok(()),
            },
            Action::Quit => Ok(()),
        }
    }

    /// Nothing to undo: every drive call refuses before it changes anything.
    fn restore(&mut self, _t: f64, _sp: &operator::GaitSetpoint) {}
}

/// Where the twin's servo goals go after the forward kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Output {
    /// The stiffness fish: θ₁ of the plate about its pivot (mechanism frame).
    Plate { pivot: [f64; 2] },
    /// The bistable fish: E on the spine's pin, in the head frame (mechanism origin there).
    Spine { origin: [f64; 2] },
}

/// The twin's gait: two servos following the loop's goals, each a critically damped
/// second-order position loop `φ̈ = ω² (φ_goal − φ) − 2 ω φ̇`, then the five-bar's forward
/// kinematics to the fish's drive (θ₁ of the plate, or E of the spine). States `[φ₁, φ₂, φ̇₁,
/// φ̇₂]`; goals come by [`Command::JointTargets`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoGoals {
    mechanism: FiveBar,
    output: Output,
    goals: [f64; 2],
    init: [f64; 4],
    omega: f64,
    period: f64,
}

impl ServoGoals {
    fn point(&self, phi: [f64; 2]) -> [f64; 2] {
        self.mechanism.forward(phi[0], phi[1]).unwrap_or_else(|| {
            // Couplers apart (never for goals the loop sends): the crank tips' middle.
            let (a, b) = self.mechanism.elbows(phi[0], phi[1]);
            [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
        })
    }

    /// End-point velocity for servo angles `phi` at rates `w`.
    fn velocity(&self, phi: [f64; 2], w: [f64; 2]) -> [f64; 2] {
        let h = 1e-6;
        let a = self.point([phi[0] - h * w[0], phi[1] - h * w[1]]);
        let b = self.point([phi[0] + h * w[0], phi[1] + h * w[1]]);
        [(b[0] - a[0]) / (2.0 * h), (b[1] - a[1]) / (2.0 * h)]
    }

    fn accel_of(&self, s: &[f64]) -> [f64; 2] {
        let w2 = self.omega * self.omega;
        [
            w2 * (self.goals[0] - s[0]) - 2.0 * self.omega * s[2],
            w2 * (self.goals[1] - s[1]) - 2.0 * self.omega * s[3],
        ]
    }
}

impl Gait for ServoGoals {
    fn channels(&self) -> usize {
        match self.output {
            Output::Plate { .. } => 1,
            Output::Spine { .. } => 2,
        }
    }
    fn states(&self) -> usize {
        4
    }
    fn init(&self, state: &mut [f64]) {
        state[..4].copy_from_slice(&self.init);
    }
    fn derivative(&self, _t: f64, s: &[f64], d: &mut [f64]) {
        let a = self.accel_of(s);
        d[..4].copy_from_slice(&[s[2], s[3], a[0], a[1]]);
    }
    fn commands(&self, _t: f64, s: &[f64], out: &mut [JointCommand]) {
        let phi = [s[0], s[1]];
        let w = [s[2], s[3]];
        let acc = self.accel_of(s);
        let p = self.point(phi);
        let v = self.velocity(phi, w);
        // Acceleration by a central difference along the servos' motion.
        let h = 1e-4;
        let va = self.velocity(
            [phi[0] - h * w[0], phi[1] - h * w[1]],
            [w[0] - h * acc[0], w[1] - h * acc[1]],
        );
        let vb = self.velocity(
            [phi[0] + h * w[0], phi[1] + h * w[1]],
            [w[0] + h * acc[0], w[1] + h * acc[1]],
        );
        let a = [(vb[0] - va[0]) / (2.0 * h), (vb[1] - va[1]) / (2.0 * h)];
        match self.output {
            Output::Plate { pivot } => {
                // θ₁ = atan2 of C about the pivot (eq. 4.8 inverted), its rate and acceleration.
                let d = [p[0] - pivot[0], p[1] - pivot[1]];
                let r2 = d[0] * d[0] + d[1] * d[1];
                let th = d[1].atan2(d[0]);
                let thd = (d[0] * v[1] - d[1] * v[0]) / r2;
                let thdd =
                    (d[0] * a[1] - d[1] * a[0]) / r2 - 2.0 * thd * (d[0] * v[0] + d[1] * v[1]) / r2;
                out[0] = JointCommand {
                    angle: th,
                    rate: thd,
                    accel: thdd,
                };
            }
            Output::Spine { origin } => {
                // Mechanism frame → head frame (turned by 180°).
                let e = [origin[0] - p[0], origin[1] - p[1]];
                for i in 0..2 {
                    out[i] = JointCommand {
                        angle: e[i],
                        rate: -v[i],
                        accel: -a[i],
                    };
                }
            }
        }
    }
    fn period(&self) -> f64 {
        self.period
    }
    fn steer(&mut self, _t: f64, c: &Command) -> Result<(), caudal_core::SteerError> {
        match c {
            Command::JointTargets(v) if v.len() == 2 => {
                self.goals = [v[0], v[1]];
                Ok(())
            }
            Command::JointTargets(v) => Err(caudal_core::SteerError::WrongLength {
                field: "joint targets",
                expected: 2,
                got: v.len(),
            }),
            _ => Err(caudal_core::SteerError::Unsupported {
                gait: "the fish twin's servo goals",
                command: c.name(),
            }),
        }
    }
}

/// The twin of a five-bar fish (see the module docs).
pub struct FishTwin {
    sim: Simulator<Box<dyn Gait>>,
    /// The stiffness fish's file and the slider its model was built at.
    stiffness: Option<(FishFile, f64)>,
    /// Engine time = loop time − offset (a rebuilt model starts again at 0).
    offset: f64,
    mechanism: FiveBar,
    last_goals: Option<[f64; 2]>,
    servo: Servo,
    supply_v: f64,
    idle_a: f64,
    rebuilds: usize,
}

impl FishTwin {
    fn new(robot: &Robot, drive: &mut FishDrive) -> Result<Self> {
        let start = drive.start();
        if let Some(f) = robot.get::<FishFile>() {
            let ls = f.spring.free_length_m;
            let mut t = Self {
                sim: Self::stiffness_sim(
                    f,
                    ls,
                    drive.mechanism,
                    [start[0], start[1], 0.0, 0.0],
                    None,
                )?,
                stiffness: Some((f.clone(), ls)),
                offset: 0.0,
                mechanism: drive.mechanism,
                last_goals: None,
                servo: f.servo(),
                supply_v: f.servo.supply_voltage_v,
                idle_a: f.servo.idle_current_a,
                rebuilds: 0,
            };
            t.sim.set_stop_time(None);
            return Ok(t);
        }
        let f = robot.get::<BistableFile>().context("a five-bar fish")?;
        let m = f
            .build(&BuildOptions {
                gait: f.gait.clone(),
                thrust_test: false,
                current_m_s: None,
                joint_model: None,
            })
            .map_err(|e| UserError(e.to_string()))?;
        let gait = ServoGoals {
            mechanism: drive.mechanism,
            output: Output::Spine {
                origin: [-f.head.cm_to_mechanism_m, 0.0],
            },
            goals: start,
            init: [start[0], start[1], 0.0, 0.0],
            omega: SERVO_LOOP_RAD_S,
            period: 1.0 / f.gait.frequency_hz,
        };
        let servo = m.actuators[0].servo;
        let mut sim = Simulator::new(m.dynamics, Box::new(gait) as Box<dyn Gait>, m.actuators)?;
        sim.reset(&m.q0, &m.v0, &m.sim)?;
        sim.set_stop_time(None);
        Ok(Self {
            sim,
            stiffness: None,
            offset: 0.0,
            mechanism: drive.mechanism,
            last_goals: None,
            servo,
            supply_v: f.servo.supply_voltage_v,
            idle_a: f.servo.idle_current_a,
            rebuilds: 0,
        })
    }

    /// The stiffness fish's engine at slider `ls`, its servos at `state`, from coordinates
    /// `qv` (the model's own start when `None`).
    fn stiffness_sim(
        f: &FishFile,
        ls: f64,
        mechanism: FiveBar,
        state: [f64; 4],
        qv: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Result<Simulator<Box<dyn Gait>>> {
        let mut file = f.clone();
        file.spring.free_length_m = ls;
        // A small stroke for the build's checks only: the twin's drive is the servo goals.
        let spec = GaitSpec {
            amplitude_deg: 1.0,
            bias_deg: 0.0,
            ..f.gait.clone()
        };
        let m = file
            .build(&BuildOptions {
                gait: spec,
                thrust_test: false,
                current_m_s: None,
                joint_model: None,
            })
            .map_err(|e| UserError(e.to_string()))?;
        let gait = ServoGoals {
            mechanism,
            output: Output::Plate {
                pivot: f.mechanism.pivot(),
            },
            goals: [state[0], state[1]],
            init: state,
            omega: SERVO_LOOP_RAD_S,
            period: 1.0 / f.gait.frequency_hz,
        };
        let mut sim = Simulator::new(m.dynamics, Box::new(gait) as Box<dyn Gait>, m.actuators)?;
        let (q, v) = qv.unwrap_or((m.q0, m.v0));
        sim.reset(&q, &v, &m.sim)?;
        sim.set_stop_time(None);
        Ok(sim)
    }

    /// The slider the twin's model stands at, m, and its spring `K_s = E I / L_s`, N·m/rad.
    pub fn slider(&self) -> Option<(f64, f64)> {
        self.stiffness
            .as_ref()
            .map(|(f, ls)| (*ls, f.strip().prbm_spring(*ls))) // eq. (4.16)
    }

    /// Follow the laptop's slider: rebuild the model when it moved far enough or arrived.
    fn follow_slider(&mut self, ls: f64, arrived: bool) -> Result<()> {
        let Some((f, built)) = &self.stiffness else {
            return Ok(());
        };
        let moved = (ls - *built).abs();
        if moved < 1e-12 || (moved < SLIDER_REBUILD_M && !arrived) {
            return Ok(());
        }
        let f = f.clone();
        let (q, v, s, now) = {
            let o = self.sim.observation()?;
            let g = o.gait_state();
            (
                o.q().to_vec(),
                o.v().to_vec(),
                [g[0], g[1], g[2], g[3]],
                self.offset + o.time(),
            )
        };
        let mut sim = Self::stiffness_sim(&f, ls, self.mechanism, s, Some((q, v)))?;
        // The servos keep chasing the goal they had.
        let goal = self.last_goals.unwrap_or([s[0], s[1]]);
        sim.steer(&Command::JointTargets(goal.to_vec()))?;
        self.sim = sim;
        self.offset = now;
        self.stiffness = Some((f, ls));
        self.rebuilds += 1;
        Ok(())
    }

    fn send(&mut self, goals: &[f64]) -> Result<()> {
        self.last_goals = Some([goals[0], goals[1]]);
        self.sim
            .steer(&Command::JointTargets(goals.to_vec()))
            .map_err(|e| anyhow::anyhow!("twin: {e}"))
    }

    /// Advance to loop time `t` and read the servos: angles and rates of the twin's servo
    /// loops, currents from the servo's electrical model at each servo's torque and speed
    /// (the engine's power split between the two servos by the mechanism's statics).
    fn read(&mut self, t: f64, out: &mut [ServoFeedback]) -> Result<Head> {
        self.sim.advance_to(t - self.offset)?;
        let a = *self
            .sim
            .actuators()
            .first()
            .context("the twin's actuator")?;
        let o = self.sim.observation()?;
        let g = o.gait_state();
        let motors = if self.stiffness.is_some() {
            let st = &o.bodies()[a.body];
            a.transmission
                .motors(st.theta, st.theta_d, o.joint_torques()[a.body])
        } else {
            let cmd = o.commands();
            let fw = o.dynamics().tether_force(0);
            let h = &o.bodies()[0];
            // World → head frame.
            let fh = [h.c * fw[0] + h.s * fw[1], -h.s * fw[0] + h.c * fw[1]];
            a.transmission.tether_motors(
                [cmd[0].angle, cmd[1].angle],
                [cmd[0].rate, cmd[1].rate],
                fh,
            )
        };
        for (k, (tau, w)) in motors.into_iter().enumerate() {
            let pe = self.servo.electrical_power(tau, w);
            let current = if pe.is_finite() {
                pe / self.supply_v
            } else {
                self.idle_a
            };
            out[k] = ServoFeedback {
                position_rad: g[k],
                velocity_rad_s: g[k + 2],
                current_a: current,
                voltage_v: self.supply_v,
                temperature_c: 0.0,
                error_status: 0,
            };
        }
        Ok(Head::of(&o))
    }
}

/// What a fish run talks to.
enum FishLink {
    Twin(Box<FishTwin>),
    Bus(Box<dyn ServoBus>),
}

/// Run `caudal run` on a five-bar fish (called by [`crate::run::run`]).
pub fn run(a: &Args, robot: &Robot, mut drive: FishDrive) -> Result<()> {
    let requests = schedule(&a.fish)?;
    let sensors_spec =
        caudal_robots::load_sensors(&a.robot).map_err(|e| UserError(e.to_string()))?;
    let n = 2;
    let mut link = match a.target {
        RobotArg::Twin => FishLink::Twin(Box::new(FishTwin::new(robot, &mut drive)?)),
        RobotArg::Dynamixel => {
            let port = a.port.clone().ok_or_else(|| {
                UserError("--robot dynamixel needs --port (the servo bus's serial port)".into())
            })?;
            let bus = DynamixelBus::open(&port, a.baud, vec![1, 2], a.bus_timeout()?)
                .with_context(|| format!("opening the servo bus on {port}"))?;
            let mut bus: Box<dyn ServoBus> = Box::new(bus);
            bus.set_torque(true)?;
            FishLink::Bus(bus)
        }
        RobotArg::Udp => {
            let mut bus = crate::agent::udp_bus(
                a.agent.as_deref(),
                a.token.as_deref(),
                a.token_file.as_deref(),
                vec![1, 2],
            )?;
            bus.set_torque(true)?;
            FishLink::Bus(bus)
        }
    };
    let twin = matches!(link, FishLink::Twin(_));
    let mut sensors = TwinSensors::new(&sensors_spec, n);
    let mut tel = match &a.out {
        Some(d) => {
            let tel = Telemetry::create(d, n, twin)?;
            if twin {
                write_run_toml(d, &a.robot, robot, a.duration_s)?;
            }
            Some(tel)
        }
        None => None,
    };
    let mut mech_log = match &a.out {
        Some(d) => {
            let p = d.join("mechanism.csv");
            let mut w = std::io::BufWriter::new(
                std::fs::File::create(&p).with_context(|| format!("creating {}", p.display()))?,
            );
            writeln!(
                w,
                "t_s,end_x_m,end_y_m,reachable,slider_m,twin_slider_m,twin_spring_n_m_rad,mode"
            )?;
            Some(w)
        }
        None => None,
    };
    let target = format!("{:?}", a.target).to_lowercase();
    let sp = setpoint(robot).context("a five-bar fish")?;
    let max_hz = sp.bounds.frequency.1;
    let mut op = operator::Session::for_fish(
        &a.operator,
        robot.name(),
        &target,
        a.duration_s,
        a.rate_hz,
        sp,
        a.out.as_deref(),
    )?;
    let dt = 1.0 / a.rate_hz;
    let cycles = (a.duration_s * a.rate_hz).round() as usize;
    let mut fb = vec![ServoFeedback::default(); n];
    let mut clipped_now = vec![false; n];
    let mut goals = vec![0.0; n];
    let mut last = drive.start().to_vec();
    let (mut sent, mut clipped, mut unreachable, mut trips) = (0usize, 0usize, 0usize, 0usize);
    let mut refused = Vec::new();
    let mut next_request = 0;
    let mut pace = Pacer::new(dt, cycles);
    let mut last_sent = pace.start();
    let mut result = Ok(());
    let interrupt = crate::run::interrupt_flag()?;
    let mut interrupted = false;
    for c in 0..cycles {
        // Ctrl-C or SIGTERM: out through the normal stop (torque off, data flushed).
        if interrupt.load(std::sync::atomic::Ordering::SeqCst) {
            interrupted = true;
            break;
        }
        let (t, late) = pace.wait(c);
        let woke = pace.woke();
        // The operator's requests due by this cycle (refusals are reported, not fatal).
        while next_request < requests.len() && requests[next_request].0 <= t + 1e-9 {
            let r = match &requests[next_request].1 {
                Request::Slider(ls) => drive.set_slider(t, *ls),
                Request::Mode(k) => drive.set_mode(*k),
                Request::Bias(b) => drive.set_bias(t, *b),
            };
            if let Err(e) = r {
                refused.push(format!("t = {t:.3} s: {e}"));
            }
            next_request += 1;
        }
        // Operator actions (console, script) steer the drive before its goals.
        let steer = &mut OperatorSteer {
            drive: &mut drive,
            max_hz,
        };
        match op.poll_with(t, steer) {
            Ok(p) if p.quit => break,
            Ok(_) => {}
            Err(e) => {
                result = Err(e);
                break;
            }
        }
        let reachable = drive.goals(c, t, dt, &last, &mut goals, &mut clipped_now)?;
        if !reachable {
            unreachable += 1;
        }
        clipped += clipped_now.iter().filter(|x| **x).count();
        if woke.duration_since(last_sent).as_secs_f64() > a.watchdog_s && c > 0 {
            trips += 1;
            if let FishLink::Bus(b) = &mut link {
                if let Err(e) = b.set_torque(false) {
                    result = Err(e.into());
                    break;
                }
            }
        }
        let sent_ok = match &mut link {
            FishLink::Twin(tw) => tw.send(&goals),
            FishLink::Bus(b) => b.write_goals(&goals).map_err(Into::into),
        };
        if let Err(e) = sent_ok {
            result = Err(e);
            break;
        }
        sent += 1;
        last_sent = Instant::now();
        last.copy_from_slice(&goals);
        let ls = drive.slider(t + dt);
        let head = match &mut link {
            FishLink::Twin(tw) => {
                let r = match ls {
                    Some(ls) => tw.follow_slider(ls, drive.slider_arrived(t + dt)),
                    None => Ok(()),
                };
                match r.and_then(|()| tw.read(t + dt, &mut fb)) {
                    Ok(h) => Some(h),
                    Err(e) => {
                        result = Err(e);
                        break;
                    }
                }
            }
            FishLink::Bus(b) => {
                if let Err(e) = b.read_feedback(&mut fb) {
                    result = Err(e.into());
                    break;
                }
                None
            }
        };
        let imu = if let Some(h) = &head {
            let currents: Vec<f64> = fb.iter().map(|f| f.current_a).collect();
            let temps = sensors.heat(dt, &currents);
            for (f, &tc) in fb.iter_mut().zip(temps) {
                f.temperature_c = tc;
            }
            sensors.imu(t + dt, h)
        } else {
            None
        };
        let (work, missed) = pace.done(c);
        let misses = pace.misses();
        let stats = operator::LoopStats {
            cycles: c + 1,
            misses,
            clipped,
            watchdog_trips: trips,
            jitter_ms: late * 1e3,
        };
        op.publish(t + dt, stats, &fb, head.as_ref().map(|h| h.pose));
        if let Some(tl) = &mut tel {
            tl.cycle(
                t,
                dt,
                &goals,
                &clipped_now,
                &fb,
                (late, work, missed),
                head.as_ref(),
                imu.as_ref(),
            )?;
        }
        if let Some(w) = &mut mech_log {
            let p = drive
                .mechanism
                .forward(goals[0], goals[1])
                .unwrap_or([f64::NAN; 2]);
            let (tls, tk) = match &link {
                FishLink::Twin(tw) => tw.slider().unwrap_or((f64::NAN, f64::NAN)),
                FishLink::Bus(_) => (f64::NAN, f64::NAN),
            };
            let mode = match drive.mode() {
                Some(GaitKind::Monostable) => "monostable",
                Some(GaitKind::Bistable) => "bistable",
                _ => "stroke",
            };
            writeln!(
                w,
                "{t:.4},{:.6},{:.6},{},{:.6},{:.6},{:.5},{mode}",
                p[0],
                p[1],
                u8::from(reachable),
                drive.slider(t).unwrap_or(f64::NAN),
                tls,
                tk
            )?;
        }
    }
    // Whatever happened, the servos stop and the data are kept.
    let stopped: Result<()> = match &mut link {
        FishLink::Bus(b) => b.set_torque(false).map_err(Into::into),
        FishLink::Twin(_) => Ok(()),
    };
    let operator_actions = op.actions();
    let closed = op.finish();
    if let Some(tl) = &mut tel {
        tl.flush_now()?;
    }
    if let Some(w) = &mut mech_log {
        w.flush()?;
    }
    result?;
    stopped?;
    closed?;
    let pace_sum = pace.summary(sent);
    let misses = pace.misses();
    let (wall, p50, p99, max) = (
        pace_sum.wall_s,
        pace_sum.p50_ms,
        pace_sum.p99_ms,
        pace_sum.max_ms,
    );
    let (twin_slider, twin_spring, rebuilds) = match &link {
        FishLink::Twin(tw) => {
            let s = tw.slider();
            (s.map(|x| x.0), s.map(|x| x.1), tw.rebuilds)
        }
        FishLink::Bus(_) => (None, None, 0),
    };
    let out = serde_json::json!({
        "robot": robot.name(),
        "target": target,
        "rate_hz": a.rate_hz,
        "duration_s": a.duration_s,
        "wall_time_s": wall,
        "commands_sent": sent,
        "commands_clipped": clipped,
        "commands_unreachable": unreachable,
        "deadline_misses": misses,
        "watchdog_trips": trips,
        "interrupted": interrupted,
        "operator_actions": operator_actions,
        "loop_jitter_p50_ms": p50,
        "loop_jitter_p99_ms": p99,
        "loop_jitter_max_ms": max,
        "realtime_factor": pace_sum.realtime_factor,
        "twin_margin_p99": pace_sum.margin_p99,
        "servo_limits_deg": drive.limits.iter().map(|l| [l[0].to_degrees(), l[1].to_degrees()]).collect::<Vec<_>>(),
        "slider_m": drive.slider(cycles as f64 * dt),
        "twin_slider_m": twin_slider,
        "twin_spring_n_m_rad": twin_spring,
        "twin_rebuilds": rebuilds,
        "mode": drive.mode().map(|k| format!("{k:?}").to_lowercase()),
        "switch_times_s": drive.switches(),
        "requests_refused": refused,
        "out": a.out.as_ref().map(|p| p.display().to_string()),
    });
    if a.json {
        println!("{out}");
    } else {
        println!(
            "{sent} goals to the 2 servos at {} Hz over {wall:.2} s: {clipped} clipped, {unreachable} unreachable, {misses} deadlines missed, jitter p50 {p50:.3} ms, p99 {p99:.3} ms, max {max:.3} ms, {trips} watchdog trips",
            a.rate_hz
        );
        for r in &refused {
            println!("refused: {r}");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fish(name: &str) -> Robot {
        let p = format!("{}/../../robots/{name}", env!("CARGO_MANIFEST_DIR"));
        caudal_robots::load_robot(std::path::Path::new(&p)).expect("loads")
    }

    #[test]
    fn a_frequency_ramp_carries_the_phase_on() {
        let mut b = Beat::steady(2.0);
        let t = 0.37;
        let before = b.phase(t);
        b.set(t, 3.0, 0.5);
        assert!((b.phase(t) - before).abs() < 1e-12);
        // Mean of the ramp's frequency over its length, then the new one.
        let end = before + 0.5 * 2.5;
        assert!((b.phase(t + 0.5) - end).abs() < 1e-12);
        assert!((b.phase(t + 1.5) - (end + 3.0)).abs() < 1e-12);
        // Its rate is the frequency (a finite difference).
        for s in [0.1, 0.3, 0.45] {
            let h = 1e-6;
            let d = (b.phase(t + s + h) - b.phase(t + s - h)) / (2.0 * h);
            assert!((d - b.frequency(t + s)).abs() < 1e-6);
        }
    }

    #[test]
    fn the_stiffness_fishs_stroke_stays_continuous_through_changes_and_stops() {
        let robot = fish("stiffness-fish.toml");
        let mut d = FishDrive::of(&robot).expect("a fish").expect("builds");
        let dt = 0.001;
        let mut prev = d.point(0.0, dt).expect("point");
        let mut biggest = 0.0_f64;
        for k in 1..4000 {
            let t = k as f64 * dt;
            if k == 700 {
                d.set_frequency(t, 3.0, 4.0).expect("in range");
                d.set_amplitude(t, 0.6).expect("reachable");
            }
            if k == 2000 {
                d.set_running(t, false);
            }
            let p = d.point(t, dt).expect("point");
            biggest = biggest.max((p[0] - prev[0]).hypot(p[1] - prev[1]));
            prev = p;
        }
        // The tip moves under 2 mm per ms: no jump (a phase jump would be centimetres).
        assert!(biggest < 2e-3, "{biggest} m in one step");
        // Stopped: the stroke has ramped to the middle of the arc.
        let end = d.point(4.0, dt).expect("point");
        assert!(end[1].abs() < 1e-9, "{end:?}");
        assert!(d.set_frequency(4.0, 5.0, 4.0).is_err());
    }

    #[test]
    fn what_the_drive_cannot_take_is_refused_or_not_applicable() {
        use operator::Steer;
        let robot = fish("stiffness-fish.toml");
        let mut drive = FishDrive::of(&robot).expect("a fish").expect("builds");
        let mut sp = setpoint(&robot).expect("a fish");
        let e = sp.apply(Action::FrequencyUp);
        // Past the servos' frequency (what the bounds keep the operator from).
        sp.frequency = 5.0;
        let mut steer = OperatorSteer {
            drive: &mut drive,
            max_hz: 4.0,
        };
        let r = steer.take(0.0, Action::FrequencyUp, &e, &sp);
        assert!(
            matches!(&r, Err(Refusal::Refused(why)) if why.contains("max_frequency_hz")),
            "{r:?}"
        );
        let robot = fish("bistable-fish.toml");
        let mut drive = FishDrive::of(&robot).expect("a fish").expect("builds");
        let mut sp = setpoint(&robot).expect("a fish");
        let e = sp.apply(Action::AmplitudeUp);
        let mut steer = OperatorSteer {
            drive: &mut drive,
            max_hz: 4.0,
        };
        let r = steer.take(0.0, Action::AmplitudeUp, &e, &sp);
        assert!(matches!(r, Err(Refusal::NotApplicable(_))), "{r:?}");
    }

    #[test]
    fn the_fishs_operator_bounds_come_from_their_files() {
        let s = setpoint(&fish("stiffness-fish.toml")).expect("a fish");
        let l = s.free_length.expect("a slider");
        assert_eq!((l.min_m, l.max_m), (0.005, 0.045));
        assert_eq!(s.bounds.frequency.1, 4.0);
        assert!(s.bounds.amplitude_max >= s.amplitude && s.bounds.bias_max > 0.0);
        assert!(s.mode.is_none());
        let b = setpoint(&fish("bistable-fish.toml")).expect("a fish");
        assert_eq!(b.mode, Some(operator::Mode::Bistable));
        assert!(b.free_length.is_none());
        assert!(b.bounds.bias_max <= operator::TURN_BIAS_DEG.to_radians() + 1e-12);
    }
}
