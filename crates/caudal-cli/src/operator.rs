//! Operator input of `caudal run` (issue 15): what an operator asks for (an [`Action`], from
//! the console's keys, a game controller or a `--script` file), the gait's setpoints those
//! actions move within the robot file's bounds ([`GaitSetpoint`]), the
//! [`caudal_core::Command`]s that carry them to the running gait (the CPG of eq. 3.1 makes the
//! transitions smooth itself), and the hook the loop calls once per cycle ([`Session`]): it
//! drains the actions, steers the gait, logs every action in `operator.csv` and publishes a
//! [`Status`] snapshot for the console.
//!
//! Bounds (docs/runtime.md): amplitude 0 … the smallest range of the undulating joints,
//! frequency [`MIN_FREQUENCY_HZ`] … `servo.max_frequency_hz`, bias ± [`TURN_BIAS_DEG`] (or the
//! file's |bias_deg| if larger) and never past the bias joint's range. "Stop" ramps the
//! amplitude and the bias to zero through the CPG and keeps the setpoints; "Forward" ramps them
//! back. Stiffness (the slider's free length L_s) and the spine's mode are setpoints of the
//! fish robots only: they are handed on as a [`FishChange`] for the fish gaits, and on a robot
//! without them the action is logged as not applicable. What carries an action to the gait is
//! a [`Steer`]: the CPG's commands for the chain robots, the fish's drive for the five-bar
//! fish (`crate::run_fish`, with its own bounds); what it refuses is logged, never dropped.

use crate::UserError;
use anyhow::{Context, Result};
use caudal_core::{Command, Gait};
use caudal_robots::{GaitSpec, ServoJoint, ServoJoints};
use caudal_runtime::bus::ServoFeedback;
use std::collections::VecDeque;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::{Arc, Mutex};

/// Amplitude step of one action, degrees.
pub const AMPLITUDE_STEP_DEG: f64 = 5.0;
/// Frequency step of one action, Hz.
pub const FREQUENCY_STEP_HZ: f64 = 0.1;
/// Lowest frequency the actions set, Hz (the CPG needs f > 0).
pub const MIN_FREQUENCY_HZ: f64 = 0.1;
/// Bias step of one turn action, degrees.
pub const BIAS_STEP_DEG: f64 = 10.0;
/// Largest turning bias, degrees: the model's yaw rate peaks near 20° and reverses beyond 45°
/// (docs/studies.md, "Turning with the tail bias"), so the operator stays below that.
pub const TURN_BIAS_DEG: f64 = 30.0;
/// Step of the free length L_s of one stiffness action, m (a stiffer tail is a shorter L_s).
pub const FREE_LENGTH_STEP_M: f64 = 0.002;

/// What an operator asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Swim: ramp the amplitude (and bias) back to their setpoints.
    Forward,
    /// Stop swimming: ramp the amplitude and bias to zero (setpoints kept).
    Stop,
    /// Turn left: one bias step to the left (positive bias, docs/assumptions.md).
    TurnLeft,
    /// Turn right: one bias step to the right.
    TurnRight,
    /// Swim straight: bias zero.
    Straight,
    /// Beat faster by one step.
    FrequencyUp,
    /// Beat slower by one step.
    FrequencyDown,
    /// Larger amplitude by one step.
    AmplitudeUp,
    /// Smaller amplitude by one step.
    AmplitudeDown,
    /// Stiffer tail: a shorter free length L_s (stiffness fish).
    StiffnessUp,
    /// Softer tail: a longer free length L_s.
    StiffnessDown,
    /// Switch the spine between monostable and bistable (bistable fish).
    ToggleMode,
    /// End the run.
    Quit,
}

impl Action {
    /// Every action, in the order of the docs' table.
    pub const ALL: [Action; 13] = [
        Action::Forward,
        Action::Stop,
        Action::TurnLeft,
        Action::TurnRight,
        Action::Straight,
        Action::FrequencyUp,
        Action::FrequencyDown,
        Action::AmplitudeUp,
        Action::AmplitudeDown,
        Action::StiffnessUp,
        Action::StiffnessDown,
        Action::ToggleMode,
        Action::Quit,
    ];

    /// Name in scripts and in `operator.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Action::Forward => "forward",
            Action::Stop => "stop",
            Action::TurnLeft => "turn-left",
            Action::TurnRight => "turn-right",
            Action::Straight => "straight",
            Action::FrequencyUp => "frequency-up",
            Action::FrequencyDown => "frequency-down",
            Action::AmplitudeUp => "amplitude-up",
            Action::AmplitudeDown => "amplitude-down",
            Action::StiffnessUp => "stiffness-up",
            Action::StiffnessDown => "stiffness-down",
            Action::ToggleMode => "toggle-mode",
            Action::Quit => "quit",
        }
    }
}

impl std::str::FromStr for Action {
    type Err = String;
    /// An action by its name (case and `_`/`-` do not matter).
    fn from_str(s: &str) -> Result<Self, String> {
        let want = s.trim().to_ascii_lowercase().replace('_', "-");
        Action::ALL
            .into_iter()
            .find(|a| a.name() == want)
            .ok_or_else(|| {
                let names: Vec<&str> = Action::ALL.iter().map(|a| a.name()).collect();
                format!("'{s}' is not an action (one of: {})", names.join(", "))
            })
    }
}

/// Mode of the bistable fish's spine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// One stable shape (arc, eq. 5.5).
    Monostable,
    /// Precompressed, snapping between two stable shapes (eqs. 5.19–5.20).
    Bistable,
}

impl Mode {
    /// Name, as in the robot files' `gait.kind`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Monostable => "monostable",
            Mode::Bistable => "bistable",
        }
    }
}

/// A setpoint of the fish robots, handed on to their gaits (not a [`Command`] of the CPG).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FishChange {
    /// New free length L_s of the leaf spring, m.
    FreeLength(f64),
    /// New spine mode.
    Mode(Mode),
}

/// The slider's free length L_s: value and reach, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeLength {
    /// Setpoint, m.
    pub value_m: f64,
    /// Shortest (stiffest), m.
    pub min_m: f64,
    /// Longest (softest), m.
    pub max_m: f64,
}

/// Bounds of the setpoints, from the robot file.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// Largest amplitude, rad.
    pub amplitude_max: f64,
    /// Frequency range, Hz.
    pub frequency: (f64, f64),
    /// Largest |bias|, rad (0: the robot has no bias joint).
    pub bias_max: f64,
}

/// The gait's setpoints as the operator has set them.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitSetpoint {
    /// Amplitude of the undulating joints, rad (kept while stopped).
    pub amplitude: f64,
    /// Beat frequency, Hz.
    pub frequency: f64,
    /// Phase lag ξ, rad (the file's; no action changes it).
    pub phase_lag: f64,
    /// Bias of the bias joint, rad (kept while stopped); positive turns left.
    pub bias: f64,
    /// Free length L_s (the stiffness fish's slider); `None`: the robot has none.
    pub free_length: Option<FreeLength>,
    /// Spine mode (the bistable fish); `None`: the robot has none.
    pub mode: Option<Mode>,
    /// Swimming (true) or stopped.
    pub running: bool,
    /// Bounds.
    pub bounds: Bounds,
}

/// What applying an action did.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Setpoints changed.
    Applied,
    /// Already at its bound: nothing changed.
    AtLimit,
    /// The robot has no such setpoint (e.g. stiffness on the tadpole).
    NotApplicable,
    /// The gait refused the command (message); the setpoints are as before.
    Refused(String),
    /// The run ends.
    Quit,
}

impl Outcome {
    /// Name in `operator.csv`.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Applied => "applied",
            Outcome::AtLimit => "at_limit",
            Outcome::NotApplicable => "not_applicable",
            Outcome::Refused(_) => "refused",
            Outcome::Quit => "quit",
        }
    }
}

/// The effect of one action on the setpoints.
#[derive(Clone, Debug, PartialEq)]
pub struct Effect {
    /// What happened.
    pub outcome: Outcome,
    /// Commands for the gait, in order.
    pub commands: Vec<Command>,
    /// A fish setpoint for the fish gaits.
    pub fish: Option<FishChange>,
    /// One line for the operator.
    pub note: String,
}

/// Move `v` by `step` within `lo … hi`: the new value, or `None` when already at the bound.
fn stepped(v: f64, step: f64, lo: f64, hi: f64) -> Option<f64> {
    let n = (v + step).clamp(lo, hi);
    ((n - v).abs() > 1e-9).then_some(n)
}

impl GaitSetpoint {
    /// The setpoints of a robot with servo joints (the tadpole's chain, the rigid-tail
    /// fish) running `gait`, within the file's bounds.
    pub fn for_chain(file: &ServoJoints, gait: &GaitSpec) -> Self {
        let range = |keep: fn(&ServoJoint) -> bool| {
            file.joints
                .iter()
                .filter(|j| keep(j))
                .map(|j| j.range_rad)
                .fold(f64::INFINITY, f64::min)
        };
        let amp_range = range(|j| j.undulates);
        let bias_range = range(|j| j.holds_bias);
        let amplitude = gait.amplitude_deg.to_radians();
        let bias = gait.bias_deg.to_radians();
        let bias_max = if bias_range.is_finite() {
            TURN_BIAS_DEG.to_radians().max(bias.abs()).min(bias_range)
        } else {
            0.0
        };
        Self {
            amplitude,
            frequency: gait.frequency_hz,
            phase_lag: gait.phase_lag_deg.to_radians(),
            bias,
            free_length: None,
            mode: None,
            running: true,
            bounds: Bounds {
                amplitude_max: if amp_range.is_finite() {
                    amp_range.max(amplitude)
                } else {
                    amplitude
                },
                frequency: (
                    MIN_FREQUENCY_HZ.min(gait.frequency_hz),
                    file.servo.max_frequency_hz.max(gait.frequency_hz),
                ),
                bias_max,
            },
        }
    }

    /// The setpoints of a five-bar fish running `gait`: frequency [`MIN_FREQUENCY_HZ`] …
    /// `max_frequency_hz`, amplitude 0 … `amplitude_max`, bias ± `bias_max` (rad; the fish's
    /// drive works these out from its mechanism, `crate::run_fish`).
    pub fn for_fish(
        gait: &GaitSpec,
        max_frequency_hz: f64,
        amplitude_max: f64,
        bias_max: f64,
    ) -> Self {
        let amplitude = gait.amplitude_deg.to_radians();
        Self {
            amplitude,
            frequency: gait.frequency_hz,
            phase_lag: 0.0,
            bias: gait.bias_deg.to_radians(),
            free_length: None,
            mode: None,
            running: true,
            bounds: Bounds {
                amplitude_max: amplitude_max.max(amplitude),
                frequency: (
                    MIN_FREQUENCY_HZ.min(gait.frequency_hz),
                    max_frequency_hz.max(gait.frequency_hz),
                ),
                bias_max,
            },
        }
    }

    /// With a free length L_s the stiffness actions move (the stiffness fish).
    pub fn with_free_length(mut self, l: FreeLength) -> Self {
        self.free_length = Some(l);
        self
    }

    /// With a spine mode the toggle switches (the bistable fish).
    pub fn with_mode(mut self, m: Mode) -> Self {
        self.mode = Some(m);
        self
    }

    /// The commands that put the gait at these setpoints (what is running: zero amplitude and
    /// bias when stopped).
    pub fn commands(&self) -> Vec<Command> {
        let (a, b) = if self.running {
            (self.amplitude, self.bias)
        } else {
            (0.0, 0.0)
        };
        let mut c = vec![Command::Amplitude(a), Command::Frequency(self.frequency)];
        if self.bounds.bias_max > 0.0 {
            c.push(Command::Bias(b));
        }
        c
    }

    /// Apply an action: new setpoints, and the commands and fish change that carry them.
    pub fn apply(&mut self, action: Action) -> Effect {
        let effect = |outcome, commands, note: String| Effect {
            outcome,
            commands,
            fish: None,
            note,
        };
        let limit = |what: &str| effect(Outcome::AtLimit, vec![], format!("{what} at its bound"));
        let deg = f64::to_degrees;
        let (flo, fhi) = self.bounds.frequency;
        match action {
            Action::Quit => effect(Outcome::Quit, vec![], "run ends".into()),
            Action::Forward | Action::Stop => {
                let run = action == Action::Forward;
                if self.running == run {
                    return effect(
                        Outcome::AtLimit,
                        vec![],
                        format!("already {}", if run { "swimming" } else { "stopped" }),
                    );
                }
                self.running = run;
                let note = if run {
                    format!(
                        "swim: amplitude {:.1}°, bias {:+.1}°",
                        deg(self.amplitude),
                        deg(self.bias)
                    )
                } else {
                    "stop: amplitude and bias ramp to 0".into()
                };
                effect(Outcome::Applied, self.commands(), note)
            }
            Action::TurnLeft | Action::TurnRight | Action::Straight => {
                let m = self.bounds.bias_max;
                if m <= 0.0 {
                    return effect(
                        Outcome::NotApplicable,
                        vec![],
                        "no bias joint to turn with".into(),
                    );
                }
                let new = match action {
                    Action::TurnLeft => stepped(self.bias, BIAS_STEP_DEG.to_radians(), -m, m),
                    Action::TurnRight => stepped(self.bias, -BIAS_STEP_DEG.to_radians(), -m, m),
                    _ => (self.bias != 0.0).then_some(0.0),
                };
                let Some(b) = new else {
                    return limit("bias");
                };
                self.bias = b;
                let note = format!("bias {:+.1}° (±{:.0}°)", deg(b), deg(m));
                let c = if self.running {
                    vec![Command::Bias(b)]
                } else {
                    vec![]
                };
                effect(Outcome::Applied, c, note)
            }
            Action::FrequencyUp | Action::FrequencyDown => {
                let s = if action == Action::FrequencyUp {
                    FREQUENCY_STEP_HZ
                } else {
                    -FREQUENCY_STEP_HZ
                };
                let Some(f) = stepped(self.frequency, s, flo, fhi) else {
                    return limit("frequency");
                };
                self.frequency = f;
                let note = format!("frequency {f:.2} Hz ({flo:.2} … {fhi:.2})");
                effect(Outcome::Applied, vec![Command::Frequency(f)], note)
            }
            Action::AmplitudeUp | Action::AmplitudeDown => {
                let s = if action == Action::AmplitudeUp {
                    AMPLITUDE_STEP_DEG.to_radians()
                } else {
                    -AMPLITUDE_STEP_DEG.to_radians()
                };
                let m = self.bounds.amplitude_max;
                let Some(a) = stepped(self.amplitude, s, 0.0, m) else {
                    return limit("amplitude");
                };
                self.amplitude = a;
                let note = format!("amplitude {:.1}° (0 … {:.0}°)", deg(a), deg(m));
                let c = if self.running {
                    vec![Command::Amplitude(a)]
                } else {
                    vec![]
                };
                effect(Outcome::Applied, c, note)
            }
            Action::StiffnessUp | Action::StiffnessDown => {
                let Some(l) = &mut self.free_length else {
                    return effect(
                        Outcome::NotApplicable,
                        vec![],
                        "no stiffness slider (L_s) on this robot".into(),
                    );
                };
                // Stiffer = shorter free length (K_s = E I / L_s).
                let s = if action == Action::StiffnessUp {
                    -FREE_LENGTH_STEP_M
                } else {
                    FREE_LENGTH_STEP_M
                };
                let Some(v) = stepped(l.value_m, s, l.min_m, l.max_m) else {
                    return limit("free length L_s");
                };
                l.value_m = v;
                Effect {
                    outcome: Outcome::Applied,
                    commands: vec![],
                    fish: Some(FishChange::FreeLength(v)),
                    note: format!(
                        "L_s {:.1} mm ({:.0} … {:.0} mm)",
                        v * 1e3,
                        l.min_m * 1e3,
                        l.max_m * 1e3
                    ),
                }
            }
            Action::ToggleMode => {
                let Some(m) = &mut self.mode else {
                    return effect(
                        Outcome::NotApplicable,
                        vec![],
                        "no monostable/bistable spine on this robot".into(),
                    );
                };
                *m = match m {
                    Mode::Monostable => Mode::Bistable,
                    Mode::Bistable => Mode::Monostable,
                };
                Effect {
                    outcome: Outcome::Applied,
                    commands: vec![],
                    fish: Some(FishChange::Mode(*m)),
                    note: format!("mode {}", m.name()),
                }
            }
        }
    }
}

/// A timed list of actions (`--script`): one `t_s action` per line, `#` starts a comment.
pub fn parse_script(text: &str) -> Result<Vec<(f64, Action)>, String> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_whitespace();
        let (Some(ts), Some(name), None) = (it.next(), it.next(), it.next()) else {
            return Err(format!(
                "line {}: '{line}' is not 't_s action' (e.g. '1.5 turn-left')",
                i + 1
            ));
        };
        let t: f64 = ts
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite() && *t >= 0.0)
            .ok_or_else(|| format!("line {}: t_s = '{ts}' is not a time ≥ 0 s", i + 1))?;
        let a = name.parse().map_err(|e| format!("line {}: {e}", i + 1))?;
        out.push((t, a));
    }
    // Stable: actions at the same time keep their order.
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

/// Options of `caudal run` for operator input.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct OperatorArgs {
    /// Interactive console in the terminal (needs a TTY): keys steer the gait
    /// (docs/runtime.md).
    #[arg(long)]
    pub console: bool,
    /// Timed actions, one "t_s action" per line (docs/runtime.md), applied at the first cycle
    /// at or after t_s.
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,
}

/// One servo in the status.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ServoStatus {
    /// Measured angle, degrees.
    pub angle_deg: f64,
    /// Current, A.
    pub current_a: f64,
    /// Temperature, °C.
    pub temperature_c: f64,
}

/// What the console shows: a snapshot the loop publishes every cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// Robot name.
    pub robot: String,
    /// Which robot the loop drives (`twin`, `dynamixel`).
    pub target: String,
    /// Loop time, s.
    pub t_s: f64,
    /// Planned duration, s.
    pub duration_s: f64,
    /// Loop rate, Hz.
    pub rate_hz: f64,
    /// Setpoints.
    pub setpoint: GaitSetpoint,
    /// Cycles so far.
    pub cycles: usize,
    /// Deadline misses so far.
    pub misses: usize,
    /// Clipped goals so far.
    pub clipped: usize,
    /// Watchdog trips so far.
    pub watchdog_trips: usize,
    /// Jitter of the last cycle, ms.
    pub jitter_ms: f64,
    /// Largest jitter so far, ms.
    pub jitter_max_ms: f64,
    /// Mean jitter so far, ms.
    pub jitter_mean_ms: f64,
    /// Per servo.
    pub servos: Vec<ServoStatus>,
    /// Speed of the head over the last second, m/s (the twin only).
    pub speed_m_s: Option<f64>,
    /// Heading (yaw) of the head, degrees (the twin only).
    pub heading_deg: Option<f64>,
    /// Actions applied so far.
    pub actions: usize,
    /// The last action and what it did.
    pub last_action: Option<String>,
    /// A game controller is connected (name).
    pub gamepad: Option<String>,
    /// The loop has ended: the console closes.
    pub finished: bool,
}

impl Status {
    /// A status before the first cycle.
    pub fn new(robot: &str, target: &str, duration_s: f64, rate_hz: f64, sp: GaitSetpoint) -> Self {
        Self {
            robot: robot.into(),
            target: target.into(),
            t_s: 0.0,
            duration_s,
            rate_hz,
            setpoint: sp,
            cycles: 0,
            misses: 0,
            clipped: 0,
            watchdog_trips: 0,
            jitter_ms: 0.0,
            jitter_max_ms: 0.0,
            jitter_mean_ms: 0.0,
            servos: Vec::new(),
            speed_m_s: None,
            heading_deg: None,
            actions: 0,
            last_action: None,
            gamepad: None,
            finished: false,
        }
    }
}

/// The loop's counters after a cycle, for the status.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoopStats {
    /// Cycles done.
    pub cycles: usize,
    /// Deadline misses.
    pub misses: usize,
    /// Clipped goals.
    pub clipped: usize,
    /// Watchdog trips.
    pub watchdog_trips: usize,
    /// This cycle's jitter, ms.
    pub jitter_ms: f64,
}

/// What a poll asks of the loop.
#[derive(Debug, Default)]
pub struct Poll {
    /// End the run.
    pub quit: bool,
}

/// Why a gait did not take an applied action.
#[derive(Clone, Debug, PartialEq)]
pub enum Refusal {
    /// The robot's drive has no such change (the reason).
    NotApplicable(String),
    /// The drive refused the change (the reason).
    Refused(String),
}

/// What the operator steers: the chain robots' CPG or a fish's drive.
pub trait Steer {
    /// Carry the applied action `a` (its effect `e`, the setpoints after it `sp`) to the gait
    /// at `t`; on a refusal nothing may have changed.
    fn take(&mut self, t: f64, a: Action, e: &Effect, sp: &GaitSetpoint) -> Result<(), Refusal>;
    /// Put the gait back at the setpoints `sp` after a refusal.
    fn restore(&mut self, t: f64, sp: &GaitSetpoint);
}

/// The CPG of a chain robot: the effect's commands, in order.
struct CpgSteer<'a>(&'a mut dyn Gait);

impl Steer for CpgSteer<'_> {
    fn take(&mut self, t: f64, _a: Action, e: &Effect, _sp: &GaitSetpoint) -> Result<(), Refusal> {
        for c in &e.commands {
            self.0
                .steer(t, c)
                .map_err(|err| Refusal::Refused(format!("refused by the gait: {err}")))?;
        }
        Ok(())
    }
    fn restore(&mut self, t: f64, sp: &GaitSetpoint) {
        for c in sp.commands() {
            let _ = self.0.steer(t, &c);
        }
    }
}

/// The operator hook of the loop: sources of actions, setpoints, `operator.csv`, status.
pub struct Session {
    setpoint: GaitSetpoint,
    script: Vec<(f64, Action)>,
    next: usize,
    input: Option<Receiver<Action>>,
    log: Option<std::io::BufWriter<std::fs::File>>,
    status: Arc<Mutex<Status>>,
    console: Option<crate::console::Console>,
    actions: usize,
    track: VecDeque<(f64, f64, f64)>,
}

impl Session {
    /// Set up the operator input of a run: the script (read and checked), the console (needs a
    /// TTY), `operator.csv` in `out`.
    pub fn start(
        a: &OperatorArgs,
        setpoint: GaitSetpoint,
        status: Status,
        out: Option<&Path>,
    ) -> Result<Self> {
        let script = match &a.script {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .map_err(|e| UserError(format!("--script = {}: {e}", p.display())))?;
                parse_script(&text)
                    .map_err(|e| UserError(format!("--script = {}: {e}", p.display())))?
            }
            None => Vec::new(),
        };
        let log = match out {
            Some(d) => {
                let p = d.join("operator.csv");
                let mut w = std::io::BufWriter::new(
                    std::fs::File::create(&p)
                        .with_context(|| format!("creating {}", p.display()))?,
                );
                writeln!(w, "t_s,action,outcome,amplitude_deg,frequency_hz,phase_lag_deg,bias_deg,free_length_mm,mode,running,note")?;
                Some(w)
            }
            None => None,
        };
        let status = Arc::new(Mutex::new(status));
        let (input, console) = if a.console {
            let (tx, rx) = std::sync::mpsc::channel();
            let c = crate::console::Console::spawn(status.clone(), tx)?;
            (Some(rx), Some(c))
        } else {
            (None, None)
        };
        Ok(Self {
            setpoint,
            script,
            next: 0,
            input,
            log,
            status,
            console,
            actions: 0,
            track: VecDeque::new(),
        })
    }

    /// The session of a robot with servo joints running the file's gait.
    pub fn for_chain(
        a: &OperatorArgs,
        file: &ServoJoints,
        robot: &caudal_robots::Robot,
        target: &str,
        duration_s: f64,
        rate_hz: f64,
        out: Option<&Path>,
    ) -> Result<Self> {
        let sp = GaitSetpoint::for_chain(file, robot.gait());
        let status = Status::new(robot.name(), target, duration_s, rate_hz, sp.clone());
        Self::start(a, sp, status, out)
    }

    /// The session of a five-bar fish with setpoints `sp` (`GaitSetpoint::for_fish`).
    pub fn for_fish(
        a: &OperatorArgs,
        robot: &str,
        target: &str,
        duration_s: f64,
        rate_hz: f64,
        sp: GaitSetpoint,
        out: Option<&Path>,
    ) -> Result<Self> {
        let status = Status::new(robot, target, duration_s, rate_hz, sp.clone());
        Self::start(a, sp, status, out)
    }

    /// Actions applied so far.
    pub fn actions(&self) -> usize {
        self.actions
    }

    /// Once per cycle at loop time `t`, before the goals: take the script's due actions and
    /// whatever the console sent (without blocking), and steer the gait (the CPG).
    pub fn poll(&mut self, t: f64, gait: &mut dyn Gait) -> Result<Poll> {
        self.poll_with(t, &mut CpgSteer(gait))
    }

    /// [`Session::poll`] for any [`Steer`] (a fish's drive).
    pub fn poll_with(&mut self, t: f64, steer: &mut dyn Steer) -> Result<Poll> {
        let mut due = Vec::new();
        while let Some(&(ts, a)) = self.script.get(self.next) {
            if ts > t + 1e-9 {
                break;
            }
            due.push(a);
            self.next += 1;
        }
        if let Some(rx) = &self.input {
            loop {
                match rx.try_recv() {
                    Ok(a) => due.push(a),
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => {
                        self.input = None;
                        break;
                    }
                }
            }
        }
        let mut poll = Poll::default();
        for a in due {
            let before = self.setpoint.clone();
            let mut e = self.setpoint.apply(a);
            if e.outcome == Outcome::Applied {
                if let Err(r) = steer.take(t, a, &e, &self.setpoint) {
                    // Back to the setpoints the gait had.
                    self.setpoint = before;
                    steer.restore(t, &self.setpoint);
                    (e.outcome, e.note) = match r {
                        Refusal::NotApplicable(why) => (Outcome::NotApplicable, why),
                        Refusal::Refused(why) => (Outcome::Refused(why.clone()), why),
                    };
                    e.fish = None;
                }
            }
            self.actions += 1;
            self.record(t, a, &e)?;
            poll.quit |= e.outcome == Outcome::Quit;
        }
        Ok(poll)
    }

    fn record(&mut self, t: f64, a: Action, e: &Effect) -> Result<()> {
        let s = &self.setpoint;
        if let Some(w) = &mut self.log {
            writeln!(
                w,
                "{t:.4},{},{},{:.3},{:.3},{:.3},{:.3},{},{},{},\"{}\"",
                a.name(),
                e.outcome.name(),
                s.amplitude.to_degrees(),
                s.frequency,
                s.phase_lag.to_degrees(),
                s.bias.to_degrees(),
                s.free_length
                    .map_or(String::new(), |l| format!("{:.2}", l.value_m * 1e3)),
                s.mode.map_or("", Mode::name),
                u8::from(s.running),
                e.note.replace('"', "'")
            )?;
            w.flush()?;
        }
        if let Ok(mut st) = self.status.lock() {
            st.setpoint = s.clone();
            st.actions = self.actions;
            let how = match e.outcome {
                Outcome::Applied | Outcome::Quit => String::new(),
                ref o => format!(" ({})", o.name().replace('_', " ")),
            };
            st.last_action = Some(format!("t {t:.2} s {}{how}: {}", a.name(), e.note));
        }
        Ok(())
    }

    /// After a cycle: publish the loop's counters, the servos and (twin) the pose at `t`.
    pub fn publish(
        &mut self,
        t: f64,
        stats: LoopStats,
        fb: &[ServoFeedback],
        pose: Option<[f64; 3]>,
    ) {
        let mut speed = None;
        if let Some([x, y, _]) = pose {
            self.track.push_back((t, x, y));
            while self.track.len() > 2 && t - self.track[1].0 >= 1.0 {
                self.track.pop_front();
            }
            if let (Some(&(t0, x0, y0)), true) = (self.track.front(), self.track.len() > 1) {
                if t - t0 > 1e-9 {
                    speed = Some(((x - x0).powi(2) + (y - y0).powi(2)).sqrt() / (t - t0));
                }
            }
        }
        let Ok(mut st) = self.status.lock() else {
            return;
        };
        st.t_s = t;
        let n = stats.cycles.max(1) as f64;
        st.jitter_mean_ms += (stats.jitter_ms - st.jitter_mean_ms) / n;
        st.jitter_ms = stats.jitter_ms;
        st.jitter_max_ms = st.jitter_max_ms.max(stats.jitter_ms);
        st.cycles = stats.cycles;
        st.misses = stats.misses;
        st.clipped = stats.clipped;
        st.watchdog_trips = stats.watchdog_trips;
        st.servos.resize(fb.len(), ServoStatus::default());
        for (s, f) in st.servos.iter_mut().zip(fb) {
            *s = ServoStatus {
                angle_deg: f.position_rad.to_degrees(),
                current_a: f.current_a,
                temperature_c: f.temperature_c,
            };
        }
        if let Some([_, _, yaw]) = pose {
            st.speed_m_s = speed;
            st.heading_deg = Some(yaw.to_degrees());
        }
    }

    /// The loop has ended: close the console (restoring the terminal) and flush the log.
    pub fn finish(mut self) -> Result<()> {
        self.close()
    }

    fn close(&mut self) -> Result<()> {
        if let Ok(mut st) = self.status.lock() {
            st.finished = true;
        }
        let console = self.console.take().map(|c| c.join());
        if let Some(w) = &mut self.log {
            w.flush()?;
        }
        console.transpose()?;
        Ok(())
    }
}

impl Drop for Session {
    /// A loop left early by an error still gets its terminal back.
    fn drop(&mut self) {
        let _ = self.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tadpole() -> GaitSetpoint {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/tadpole-n3.toml");
        let robot = caudal_robots::load_robot(Path::new(root)).expect("loads");
        let file = caudal_robots::ServoJoints::of(&robot).expect("chain");
        GaitSetpoint::for_chain(&file, robot.gait())
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn bounds_come_from_the_robot_file() {
        let s = tadpole();
        assert!(close(s.amplitude.to_degrees(), 30.0));
        assert!(close(s.frequency, 1.7));
        assert!(close(s.phase_lag.to_degrees(), 90.0));
        assert!(close(s.bias, 0.0));
        assert!(s.running);
        // Undulating joints ±80°, servo.max_frequency_hz = 2, turning bias ±30° (< 120°).
        assert!(close(s.bounds.amplitude_max.to_degrees(), 80.0));
        assert_eq!(s.bounds.frequency, (MIN_FREQUENCY_HZ, 2.0));
        assert!(close(s.bounds.bias_max.to_degrees(), TURN_BIAS_DEG));
    }

    #[test]
    fn frequency_steps_stop_at_the_servos_limit() {
        let mut s = tadpole();
        for want in [1.8, 1.9, 2.0] {
            let e = s.apply(Action::FrequencyUp);
            assert_eq!(e.outcome, Outcome::Applied);
            assert!(close(s.frequency, want), "{}", s.frequency);
            assert_eq!(e.commands.len(), 1);
            assert!(matches!(e.commands[0], Command::Frequency(f) if close(f, want)));
        }
        let e = s.apply(Action::FrequencyUp);
        assert_eq!(e.outcome, Outcome::AtLimit);
        assert!(e.commands.is_empty());
        assert!(close(s.frequency, 2.0));
        for _ in 0..40 {
            s.apply(Action::FrequencyDown);
        }
        assert!(close(s.frequency, MIN_FREQUENCY_HZ));
        assert_eq!(s.apply(Action::FrequencyDown).outcome, Outcome::AtLimit);
    }

    #[test]
    fn turning_steps_the_bias_within_the_turning_bound() {
        let mut s = tadpole();
        let e = s.apply(Action::TurnLeft);
        assert_eq!(e.outcome, Outcome::Applied);
        assert!(matches!(e.commands[..], [Command::Bias(b)] if close(b.to_degrees(), 10.0)));
        s.apply(Action::TurnLeft);
        s.apply(Action::TurnLeft);
        assert!(close(s.bias.to_degrees(), 30.0));
        assert_eq!(s.apply(Action::TurnLeft).outcome, Outcome::AtLimit);
        s.apply(Action::TurnRight);
        assert!(close(s.bias.to_degrees(), 20.0));
        assert_eq!(s.apply(Action::Straight).outcome, Outcome::Applied);
        assert!(close(s.bias, 0.0));
        assert_eq!(s.apply(Action::Straight).outcome, Outcome::AtLimit);
        for _ in 0..5 {
            s.apply(Action::TurnRight);
        }
        assert!(close(s.bias.to_degrees(), -30.0));
    }

    #[test]
    fn amplitude_stays_within_the_joints_range() {
        let mut s = tadpole();
        for _ in 0..20 {
            s.apply(Action::AmplitudeUp);
        }
        assert!(close(s.amplitude.to_degrees(), 80.0));
        assert_eq!(s.apply(Action::AmplitudeUp).outcome, Outcome::AtLimit);
        for _ in 0..20 {
            s.apply(Action::AmplitudeDown);
        }
        assert!(close(s.amplitude, 0.0));
        assert_eq!(s.apply(Action::AmplitudeDown).outcome, Outcome::AtLimit);
    }

    #[test]
    fn stop_ramps_to_zero_and_forward_restores_the_setpoints() {
        let mut s = tadpole();
        s.apply(Action::TurnLeft);
        let e = s.apply(Action::Stop);
        assert_eq!(e.outcome, Outcome::Applied);
        assert!(!s.running);
        assert!(e.commands.contains(&Command::Amplitude(0.0)));
        assert!(e.commands.contains(&Command::Bias(0.0)));
        // Stopped: changes are kept, nothing is sent that would move the tail.
        let e = s.apply(Action::AmplitudeUp);
        assert_eq!(e.outcome, Outcome::Applied);
        assert!(e.commands.is_empty());
        assert!(s.apply(Action::TurnLeft).commands.is_empty());
        assert_eq!(s.apply(Action::Stop).outcome, Outcome::AtLimit);
        let e = s.apply(Action::Forward);
        assert!(s.running);
        assert!(e
            .commands
            .iter()
            .any(|c| matches!(c, Command::Amplitude(a) if close(a.to_degrees(), 35.0))));
        assert!(e
            .commands
            .iter()
            .any(|c| matches!(c, Command::Bias(b) if close(b.to_degrees(), 20.0))));
        assert_eq!(s.apply(Action::Forward).outcome, Outcome::AtLimit);
    }

    #[test]
    fn stiffness_and_mode_are_not_applicable_on_the_tadpole_and_forwarded_on_a_fish() {
        let mut s = tadpole();
        for a in [
            Action::StiffnessUp,
            Action::StiffnessDown,
            Action::ToggleMode,
        ] {
            let e = s.apply(a);
            assert_eq!(e.outcome, Outcome::NotApplicable, "{a:?}");
            assert!(e.fish.is_none() && e.commands.is_empty());
        }
        let mut f = tadpole()
            .with_free_length(FreeLength {
                value_m: 0.025,
                min_m: 0.005,
                max_m: 0.045,
            })
            .with_mode(Mode::Monostable);
        let e = f.apply(Action::StiffnessUp);
        assert!(matches!(e.fish, Some(FishChange::FreeLength(l)) if close(l, 0.023)));
        for _ in 0..20 {
            f.apply(Action::StiffnessUp);
        }
        assert!(close(f.free_length.expect("L_s").value_m, 0.005));
        assert_eq!(f.apply(Action::StiffnessUp).outcome, Outcome::AtLimit);
        let e = f.apply(Action::ToggleMode);
        assert_eq!(e.fish, Some(FishChange::Mode(Mode::Bistable)));
        assert_eq!(f.mode, Some(Mode::Bistable));
    }

    #[test]
    fn the_cpg_takes_every_command_the_setpoints_give() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/tadpole-n3.toml");
        let robot = caudal_robots::load_robot(Path::new(root)).expect("loads");
        let mut gait = robot
            .build(&caudal_robots::BuildOptions {
                gait: robot.gait().clone(),
                thrust_test: false,
                current_m_s: None,
                joint_model: None,
            })
            .expect("builds")
            .gait;
        let mut s = tadpole();
        for a in Action::ALL {
            for _ in 0..20 {
                for c in s.apply(a).commands {
                    gait.steer(0.0, &c).expect("within the gait's limits");
                }
            }
        }
    }

    #[test]
    fn scripts_parse_with_comments_and_name_their_bad_lines() {
        let s = parse_script("# t_s action\n1.0 turn-left\n\n0.5 FREQUENCY_UP # faster\n")
            .expect("parses");
        assert_eq!(s, vec![(0.5, Action::FrequencyUp), (1.0, Action::TurnLeft)]);
        let e = parse_script("0.5 jump").expect_err("bad action");
        assert!(
            e.contains("line 1") && e.contains("jump") && e.contains("turn-left"),
            "{e}"
        );
        let e = parse_script("\n-1 stop").expect_err("bad time");
        assert!(e.contains("line 2") && e.contains("-1"), "{e}");
        let e = parse_script("1 stop now").expect_err("extra word");
        assert!(e.contains("t_s action"), "{e}");
        for a in Action::ALL {
            assert_eq!(a.name().parse::<Action>(), Ok(a));
        }
    }
}
