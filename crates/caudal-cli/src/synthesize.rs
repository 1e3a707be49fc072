//! `caudal synthesize-pool`: one synthetic pool run — a Motive take of the head and fin tip,
//! a power log, a load-cell log, the ground truth and the run's conditions — simulated from a
//! robot file with known noise (`caudal_study::pool`).

use crate::{classify, UserError};
use anyhow::{Context, Result};
use caudal_lab::motive::{EulerOrder, LengthUnit, MotiveWriteOptions, RotationType, UpAxis};
use caudal_robots::{GaitKind, RobotFile};
use caudal_study::identify::parse_assignments;
use caudal_study::pool::{self, PoolError, PoolNoise, PoolOptions};
use caudal_study::Case;
use std::path::PathBuf;

/// Options of `caudal synthesize-pool` (boxed: they are many, and `Command` stays small).
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    opts: Box<Opts>,
}

/// The options themselves.
#[derive(clap::Args)]
struct Opts {
    /// Robot file (TOML).
    robot: PathBuf,
    /// Run folder to write (take.csv, power.csv, loadcell.csv, truth.json, run.toml).
    #[arg(long)]
    out: PathBuf,
    /// Joint amplitude A, degrees (default: the file's [gait]).
    #[arg(long)]
    amplitude_deg: Option<f64>,
    /// Beat frequency f, Hz.
    #[arg(long)]
    frequency_hz: Option<f64>,
    /// Phase lag ξ between neighbouring joints, degrees.
    #[arg(long, allow_negative_numbers = true)]
    phase_lag_deg: Option<f64>,
    /// Tail bias B held by the bias joint, degrees (non-zero: the robot turns).
    #[arg(long, allow_negative_numbers = true)]
    bias_deg: Option<f64>,
    /// Length of the run, s (default: the file's [simulation] duration).
    #[arg(long)]
    duration_s: Option<f64>,
    /// Clamp the head on the thrust rig (Fig. 3.6): the take shows the fin beating behind a
    /// still head, the load cell is of this run, and fin_tip_lateral.csv is written.
    #[arg(long)]
    thrust_rig: bool,
    /// Set hydrodynamic coefficients of a chain robot before simulating, e.g.
    /// fin.drag_coefficient=1.6,fin.added_mass_coefficient=0.12 (the truth an identification
    /// should find).
    #[arg(long, value_name = "C1=V1,C2=V2")]
    set: Option<String>,
    /// Free-text description written into run.toml.
    #[arg(long)]
    description: Option<String>,
    /// Seed of every noise stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// No noise, dropouts or gaps at all (overrides the noise options).
    #[arg(long)]
    no_noise: bool,
    /// Keep every bit of the simulation instead of rounding to the instruments' resolution.
    #[arg(long)]
    no_quantize: bool,
    /// Standard deviation of each tracked coordinate, m.
    #[arg(long, default_value_t = 0.002)]
    position_sd_m: f64,
    /// Standard deviation of the tracked yaw, degrees.
    #[arg(long, default_value_t = 0.5)]
    yaw_sd_deg: f64,
    /// Probability that a track drops a single frame.
    #[arg(long, default_value_t = 0.02)]
    dropout_fraction: f64,
    /// A longer dropout of every track, START_S:LENGTH_S (repeat for more).
    #[arg(long, value_name = "START_S:LENGTH_S")]
    gap: Vec<String>,
    /// Standard deviation of the load-cell force, N.
    #[arg(long, default_value_t = 0.05)]
    force_sd_n: f64,
    /// Standard deviation of each motor current, A.
    #[arg(long, default_value_t = 0.01)]
    current_sd_a: f64,
    /// Standard deviation of each motor voltage, V.
    #[arg(long, default_value_t = 0.02)]
    voltage_sd_v: f64,
    /// Motion-capture frame rate, Hz.
    #[arg(long, default_value_t = 120.0)]
    tracking_rate_hz: f64,
    /// Power-log sample rate, Hz.
    #[arg(long, default_value_t = 50.0)]
    power_rate_hz: f64,
    /// Time of the power log's first sample, s.
    #[arg(long, default_value_t = 0.0137)]
    power_offset_s: f64,
    /// Load-cell sample rate, Hz (0: no load-cell log).
    #[arg(long, default_value_t = 200.0)]
    loadcell_rate_hz: f64,
    /// Lever ratio of the thrust rig, l_cell / l_thrust (thrust = ratio × force at the cell).
    #[arg(long, default_value_t = 0.6)]
    lever_ratio: f64,
    /// Simulation samples per beat period (interpolated at the tracker's frame times).
    #[arg(long, default_value_t = 120)]
    samples_per_cycle: usize,
    /// Where the robot starts in the pool frame: X_M,Y_M,YAW_DEG.
    #[arg(long, value_name = "X_M,Y_M,YAW_DEG", allow_hyphen_values = true)]
    origin: Option<String>,
    /// Position of the head_marker marker in the head frame: FORWARD_M,LEFT_M.
    #[arg(long, value_name = "FORWARD_M,LEFT_M", allow_hyphen_values = true)]
    marker_offset: Option<String>,
    /// Rotation columns of the take: quaternion (Motive's default) or Euler angles in degrees.
    #[arg(long, default_value = "quaternion", value_parser = ["quaternion", "euler-xyz", "euler-xzy", "euler-yxz", "euler-yzx", "euler-zxy", "euler-zyx"])]
    rotation: String,
    /// Length unit of the take.
    #[arg(long, default_value = "mm", value_parser = ["mm", "cm", "m"])]
    units: String,
    /// Vertical axis of the take (Motive's default: y).
    #[arg(long, default_value = "y", value_parser = ["y", "z"])]
    up: String,
    /// Height of the tracked points above the take's origin, m.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    height_m: f64,
    /// Take name in the Motive header (default: the run folder's name).
    #[arg(long)]
    take_name: Option<String>,
}

fn user(e: PoolError) -> anyhow::Error {
    match e {
        PoolError::Study(s) => classify(s),
        PoolError::Write { .. } => anyhow::Error::new(e),
        other => UserError(other.to_string()).into(),
    }
}

fn out_of_range(flag: &str, value: impl std::fmt::Display, allowed: &str) -> anyhow::Error {
    UserError(format!("{flag} = {value} is out of range: {allowed}")).into()
}

fn check(flag: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<f64> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(v)
    } else {
        let op = if lo_open { "<" } else { "≤" };
        Err(out_of_range(flag, v, &format!("{lo} {op} {flag} ≤ {hi}")))
    }
}

fn numbers<const N: usize>(flag: &str, text: &str, shape: &str) -> Result<[f64; N]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || UserError(format!("{flag} = {text:?}: expected {shape}"));
    if parts.len() != N {
        return Err(bad().into());
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p.parse::<f64>().map_err(|_| bad())?;
        if !o.is_finite() {
            return Err(bad().into());
        }
    }
    Ok(out)
}

fn rotation(name: &str) -> RotationType {
    match name {
        "euler-xyz" => RotationType::Euler(EulerOrder::XYZ),
        "euler-xzy" => RotationType::Euler(EulerOrder::XZY),
        "euler-yxz" => RotationType::Euler(EulerOrder::YXZ),
        "euler-yzx" => RotationType::Euler(EulerOrder::YZX),
        "euler-zxy" => RotationType::Euler(EulerOrder::ZXY),
        "euler-zyx" => RotationType::Euler(EulerOrder::ZYX),
        _ => RotationType::Quaternion,
    }
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let a = *args.opts;
    let mut robot = caudal_robots::load_robot(&a.robot).map_err(|e| UserError(e.to_string()))?;
    if let Some(spec) = &a.set {
        let values = parse_assignments(spec).map_err(|e| UserError(format!("--set: {e}")))?;
        let Some(f) = robot.get_mut::<RobotFile>() else {
            return Err(UserError(format!(
                "--set: {} is not a chain robot; its coefficients cannot be set here",
                a.robot.display()
            ))
            .into());
        };
        for (c, v) in values {
            c.set(f, v).map_err(|e| UserError(format!("--set: {e}")))?;
        }
    }
    let mut gait = robot.gait().clone();
    if let Some(v) = a.amplitude_deg {
        gait.amplitude_deg = check("--amplitude-deg", v, 0.0, 90.0, false)?;
    }
    if let Some(v) = a.frequency_hz {
        gait.frequency_hz = check("--frequency-hz", v, 0.0, 50.0, true)?;
    }
    if let Some(v) = a.phase_lag_deg {
        if gait.kind != GaitKind::Cpg && gait.kind != GaitKind::Wave {
            return Err(UserError(format!(
                "{} is not driven by joint waves: --phase-lag-deg does not apply",
                a.robot.display()
            ))
            .into());
        }
        gait.phase_lag_deg = check("--phase-lag-deg", v, -360.0, 360.0, false)?;
    }
    if let Some(v) = a.bias_deg {
        gait.bias_deg = check("--bias-deg", v, -180.0, 180.0, false)?;
    }
    let duration = match a.duration_s {
        Some(v) => Some(check("--duration-s", v, 0.0, 3600.0, true)?),
        None => None,
    };
    let mut gaps = Vec::new();
    for g in &a.gap {
        let parts: Vec<&str> = g.split(':').map(str::trim).collect();
        let bad = || {
            UserError(format!(
                "--gap = {g:?}: expected START_S:LENGTH_S, e.g. 4.0:0.5"
            ))
        };
        if parts.len() != 2 {
            return Err(bad().into());
        }
        let s: f64 = parts[0].parse().map_err(|_| bad())?;
        let l: f64 = parts[1].parse().map_err(|_| bad())?;
        check("--gap START_S", s, 0.0, 3600.0, false)?;
        check("--gap LENGTH_S", l, 0.0, 3600.0, true)?;
        gaps.push((s, l));
    }
    let noise = if a.no_noise {
        PoolNoise::none()
    } else {
        PoolNoise {
            position_sd_m: check("--position-sd-m", a.position_sd_m, 0.0, 1.0, false)?,
            yaw_sd_deg: check("--yaw-sd-deg", a.yaw_sd_deg, 0.0, 90.0, false)?,
            dropout_fraction: {
                let v = a.dropout_fraction;
                if !(v.is_finite() && (0.0..0.5).contains(&v)) {
                    return Err(out_of_range(
                        "--dropout-fraction",
                        v,
                        "0 ≤ --dropout-fraction < 0.5",
                    ));
                }
                v
            },
            gaps,
            force_sd_n: check("--force-sd-n", a.force_sd_n, 0.0, 1e3, false)?,
            current_sd_a: check("--current-sd-a", a.current_sd_a, 0.0, 1e3, false)?,
            voltage_sd_v: check("--voltage-sd-v", a.voltage_sd_v, 0.0, 1e3, false)?,
            seed: a.seed,
        }
    };
    let loadcell = check("--loadcell-rate-hz", a.loadcell_rate_hz, 0.0, 1e5, false)?;
    let spc = a.samples_per_cycle;
    if !(8..=100_000).contains(&spc) {
        return Err(out_of_range(
            "--samples-per-cycle",
            spc,
            "8 ≤ --samples-per-cycle ≤ 100000",
        ));
    }
    let origin = match &a.origin {
        Some(t) => {
            let o = numbers::<3>("--origin", t, "X_M,Y_M,YAW_DEG, e.g. -2,0.5,15")?;
            check("--origin X_M", o[0], -1e3, 1e3, false)?;
            check("--origin Y_M", o[1], -1e3, 1e3, false)?;
            check("--origin YAW_DEG", o[2], -360.0, 360.0, false)?;
            o
        }
        None => [0.0; 3],
    };
    let marker = match &a.marker_offset {
        Some(t) => {
            let m = numbers::<2>("--marker-offset", t, "FORWARD_M,LEFT_M, e.g. 0.06,0.04")?;
            check("--marker-offset FORWARD_M", m[0], -10.0, 10.0, false)?;
            check("--marker-offset LEFT_M", m[1], -10.0, 10.0, false)?;
            m
        }
        None => PoolOptions::default().head_marker_offset_m,
    };
    let take_name = a.take_name.clone().unwrap_or_else(|| {
        a.out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "take".into())
    });
    let opts = PoolOptions {
        tracking_rate_hz: check("--tracking-rate-hz", a.tracking_rate_hz, 0.0, 1e4, true)?,
        power_rate_hz: check("--power-rate-hz", a.power_rate_hz, 0.0, 1e5, true)?,
        power_start_offset_s: check("--power-offset-s", a.power_offset_s, 0.0, 60.0, false)?,
        loadcell_rate_hz: (loadcell > 0.0).then_some(loadcell),
        lever_ratio: check("--lever-ratio", a.lever_ratio, 0.0, 1e3, true)?,
        samples_per_cycle: spc,
        head_marker_offset_m: marker,
        origin,
        motive: MotiveWriteOptions {
            rotation: rotation(&a.rotation),
            length_unit: match a.units.as_str() {
                "m" => LengthUnit::Meters,
                "cm" => LengthUnit::Centimeters,
                _ => LengthUnit::Millimeters,
            },
            up_axis: if a.up == "z" { UpAxis::Z } else { UpAxis::Y },
            take_name,
            height_m: check("--height-m", a.height_m, -100.0, 100.0, false)?,
        },
        noise,
        quantize: !a.no_quantize,
    };
    let case = Case {
        gait,
        thrust_test: a.thrust_rig,
        current_m_s: None,
        joint_model: None,
        duration_s: duration,
        rtol: None,
        atol: None,
        samples_per_cycle: None,
    };
    let mut run = pool::synthesize_run(&robot, &case, &opts).map_err(user)?;
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    run.conditions.description = a.description.clone();
    pool::write_run(&run, &a.robot, &a.out)
        .map_err(user)
        .with_context(|| format!("writing the run into {}", a.out.display()))?;

    let t = &run.truth;
    println!(
        "synthetic pool run of {} ({}), A = {}°, f = {} Hz, ξ = {}°, B = {}°, {} s, seed {}",
        t.robot,
        if t.thrust_test {
            "thrust rig"
        } else {
            "swimming"
        },
        t.gait.amplitude_deg,
        t.gait.frequency_hz,
        t.gait.phase_lag_deg,
        t.gait.bias_deg,
        run.conditions.duration_s,
        opts.noise.seed
    );
    if !t.thrust_test {
        println!("  speed            {:.4} m/s", t.speed_m_s);
        println!("  yaw rate         {:.3} °/s", t.yaw_rate_deg_s);
        match t.turning_radius_m {
            Some(r) => println!("  turning radius   {r:.3} m"),
            None => println!("  turning radius   - (straight)"),
        }
    }
    println!("  electrical power {:.3} W", t.mean_power_w);
    if let Some(f) = t.thrust_n {
        println!("  rig thrust       {f:.4} N");
    }
    println!("  fin-tip amplitude {:.4} m", t.fin_tip_amplitude_m);
    println!("files in {}/", a.out.display());
    Ok(())
}
