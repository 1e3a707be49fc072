//! `caudal run` and `caudal virtual-bus` (issue 15, first part): the robot runtime's
//! real-time loop. The "laptop" side runs the robot file's gait (the CPG of eq. 3.1) at a
//! fixed rate, clips every joint goal to the robot file's joint range and the servos' no-load
//! speed before anything is sent (a clipped goal is counted, never sent as asked), and sends
//! one goal per joint per cycle to a robot:
//!
//! - `twin` (default): the engine with the servo joint model, its joints fed the goals through
//!   a direct gait and stepped in lock-step with the loop (the digital twin);
//! - `dynamixel`: servos on a Dynamixel Protocol 2.0 bus (`--port`), ids 1…n in joint order
//!   (`caudal_runtime::dynamixel::DynamixelBus`; `caudal virtual-bus` gives a simulated bus).
//!
//! Deadline misses and loop jitter are counted. A watchdog turns the torque off when no goal
//! went out for `--watchdog-s`. Telemetry goes into `--out` (docs/experiments.md): `run.toml`,
//! `pose.csv` (the head's pose: the twin's; a real robot has none without motion capture),
//! `power.csv` (voltage and current per servo), `joints.csv` (commanded and measured angles)
//! and `loop.csv` (timing), flushed every second so a killed run keeps its data; on the twin
//! also `imu.csv` and the servos' temperatures (`crate::run_sensors`). Chain robots (the
//! tadpole) here; the five-bar fish in `crate::run_fish`.

use crate::run_sensors::{imu_row, Head, ImuSample, TwinSensors, IMU_HEADER};
use crate::UserError;
use anyhow::{Context, Result};
use caudal_core::{Command, Gait, JointCommand, Simulator};
use caudal_robots::spec::JointModel;
use caudal_robots::{load_robot, BuildOptions, GaitKind, ServoJoints};
use caudal_runtime::bus::{ServoBus, ServoFeedback};
use caudal_runtime::dynamixel::DynamixelBus;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Which robot the loop drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotArg {
    /// The digital twin: the engine stepped in real time.
    Twin,
    /// Servos on a Dynamixel Protocol 2.0 bus (`--port`).
    Dynamixel,
    /// Servos behind an on-board agent (`caudal agent`) over UDP (`--agent`).
    Udp,
}

/// Options of `caudal run`.
#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML); its `[gait]` is what the loop runs.
    pub(crate) robot: PathBuf,
    /// Which robot to drive.
    #[arg(long = "robot", value_enum, default_value = "twin")]
    pub(crate) target: RobotArg,
    /// Serial port of the servo bus (`--robot dynamixel`), e.g. /dev/ttyUSB0 or the path
    /// `caudal virtual-bus` prints.
    #[arg(long)]
    pub(crate) port: Option<String>,
    /// Baud rate of the servo bus.
    #[arg(long, default_value_t = 1_000_000)]
    pub(crate) baud: u32,
    /// How long a servo may take to answer before the bus run stops, ms (a real bus answers
    /// within one; a loaded machine running a virtual bus may need more).
    #[arg(long, default_value_t = 20)]
    pub(crate) bus_timeout_ms: u64,
    /// The on-board agent's ADDR:PORT (`--robot udp`), as `caudal agent` prints it.
    #[arg(long)]
    pub(crate) agent: Option<String>,
    /// Shared token of the agent (`--robot udp`).
    #[arg(long, conflicts_with = "token_file")]
    pub(crate) token: Option<String>,
    /// File holding the agent's shared token (`--robot udp`).
    #[arg(long)]
    pub(crate) token_file: Option<PathBuf>,
    /// Loop rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub(crate) rate_hz: f64,
    /// How long to run, s.
    #[arg(long, default_value_t = 10.0)]
    pub(crate) duration_s: f64,
    /// Torque off when no goal went out for this long, s.
    #[arg(long, default_value_t = 0.1)]
    pub(crate) watchdog_s: f64,
    /// Folder for the telemetry (created).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Print one JSON object with the loop's statistics.
    #[arg(long)]
    pub(crate) json: bool,
    #[command(flatten)]
    pub(crate) operator: crate::operator::OperatorArgs,
    /// The fish's online changes (slider, mode, bias).
    #[command(flatten)]
    pub(crate) fish: crate::run_fish::FishArgs,
}

impl Args {
    /// The servo bus's reply timeout, `--bus-timeout-ms` checked.
    pub(crate) fn bus_timeout(&self) -> Result<Duration> {
        if !(1..=5000).contains(&self.bus_timeout_ms) {
            return Err(UserError(format!(
                "--bus-timeout-ms = {} is out of range: 1 … 5000",
                self.bus_timeout_ms
            ))
            .into());
        }
        Ok(Duration::from_millis(self.bus_timeout_ms))
    }
}

/// Options of `caudal virtual-bus`.
#[derive(clap::Args)]
pub struct VirtualArgs {
    /// Robot file: one simulated X-series servo per joint, ids 1…n.
    robot: PathBuf,
}

/// Joint limits of a chain robot: range (rad) and speed (rad/s) per joint.
struct Limits {
    range: Vec<f64>,
    speed: f64,
}

fn chain_file(path: &Path) -> Result<(caudal_robots::Robot, ServoJoints)> {
    let robot = load_robot(path).map_err(|e| UserError(e.to_string()))?;
    let file = ServoJoints::of(&robot).ok_or_else(|| {
        UserError(format!(
            "{}: caudal run drives robots with servo joints (the tadpole, the rigid-tail fish) and the five-bar fish; '{}' is another kind",
            path.display(),
            robot.name()
        ))
    })?;
    Ok((robot, file))
}

/// The digital twin: the servo joint model following direct joint targets.
struct Twin {
    sim: Simulator<Box<dyn Gait>>,
    bodies: Vec<usize>,
    supply_v: f64,
    idle_a: f64,
}

impl Twin {
    fn new(robot: &caudal_robots::Robot) -> Result<Self> {
        let mut gait = robot.gait().clone();
        gait.kind = GaitKind::Direct;
        gait.bias_deg = 0.0;
        // The twin's targets pass a fast filter only (the servo's own loop does the rest).
        gait.lambda_bias_per_s = gait.lambda_bias_per_s.max(200.0);
        let m = robot
            .build(&BuildOptions {
                gait,
                thrust_test: false,
                current_m_s: None,
                joint_model: Some(JointModel::Servo),
            })
            .map_err(|e| UserError(e.to_string()))?;
        let bodies = m.actuators.iter().map(|a| a.body).collect();
        let file = ServoJoints::of(robot).context("a robot with servo joints")?;
        let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators)?;
        sim.reset(&m.q0, &m.v0, &m.sim)?;
        sim.set_stop_time(None);
        Ok(Self {
            sim,
            bodies,
            supply_v: file.servo.supply_voltage_v,
            idle_a: file.servo.idle_current_a,
        })
    }
}

/// What the loop talks to.
enum Link {
    Twin(Box<Twin>),
    Bus(Box<dyn ServoBus>),
}

impl Link {
    fn send(&mut self, goals: &[f64]) -> Result<()> {
        match self {
            Link::Twin(t) => t
                .sim
                .steer(&Command::JointTargets(goals.to_vec()))
                .map_err(|e| anyhow::anyhow!("twin: {e}")),
            Link::Bus(b) => Ok(b.write_goals(goals)?),
        }
    }
    /// Advance the twin to `t` and read the servos.
    fn read(&mut self, t: f64, out: &mut [ServoFeedback]) -> Result<Option<Head>> {
        match self {
            Link::Twin(tw) => {
                tw.sim.advance_to(t)?;
                let o = tw.sim.observation()?;
                let torques = o.joint_torques();
                let n = tw.bodies.len() as f64;
                let mech: Vec<f64> = tw
                    .bodies
                    .iter()
                    .map(|&b| (torques[b] * o.joint_rate(b)).abs())
                    .collect();
                let total: f64 = mech.iter().sum();
                // Electrical power split by each servo's share of the mechanical power.
                let extra = (o.electrical_power() - n * tw.supply_v * tw.idle_a).max(0.0);
                for (k, &b) in tw.bodies.iter().enumerate() {
                    let share = if total > 0.0 {
                        mech[k] / total
                    } else {
                        1.0 / n
                    };
                    out[k] = ServoFeedback {
                        position_rad: o.joint_angle(b),
                        velocity_rad_s: o.joint_rate(b),
                        current_a: tw.idle_a + share * extra / tw.supply_v,
                        voltage_v: tw.supply_v,
                        temperature_c: 30.0,
                        error_status: 0,
                    };
                }
                Ok(Some(Head::of(&o)))
            }
            Link::Bus(b) => {
                b.read_feedback(out)?;
                Ok(None)
            }
        }
    }
    fn torque(&mut self, on: bool) -> Result<()> {
        match self {
            Link::Twin(_) => Ok(()),
            Link::Bus(b) => Ok(b.set_torque(on)?),
        }
    }
}

/// Telemetry files of a run, flushed every second.
pub(crate) struct Telemetry {
    joints: std::io::BufWriter<std::fs::File>,
    power: std::io::BufWriter<std::fs::File>,
    /// `pose.csv` (the twin only).
    pub(crate) pose: Option<std::io::BufWriter<std::fs::File>>,
    /// `imu.csv` (the twin only).
    pub(crate) imu: Option<std::io::BufWriter<std::fs::File>>,
    timing: std::io::BufWriter<std::fs::File>,
    last_flush: Instant,
}

impl Telemetry {
    /// The files of a run with `n` servos in `dir` (created); pose and IMU with the twin.
    pub(crate) fn create(dir: &Path, n: usize, with_pose: bool) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let file = |name: &str| -> Result<std::io::BufWriter<std::fs::File>> {
            let p = dir.join(name);
            Ok(std::io::BufWriter::new(
                std::fs::File::create(&p).with_context(|| format!("creating {}", p.display()))?,
            ))
        };
        let mut joints = file("joints.csv")?;
        let mut power = file("power.csv")?;
        let mut timing = file("loop.csv")?;
        let mut head = String::from("t_s");
        let mut phead = String::from("t_s");
        for k in 1..=n {
            head.push_str(&format!(
                ",command_{k}_deg,clipped_{k},measured_{k}_deg,rate_{k}_deg_s"
            ));
            phead.push_str(&format!(",voltage_{k}_v,current_{k}_a"));
        }
        // Temperatures after the joints' columns (those keep four columns per joint).
        for k in 1..=n {
            head.push_str(&format!(",temperature_{k}_c"));
        }
        writeln!(joints, "{head}")?;
        writeln!(power, "{phead}")?;
        writeln!(timing, "t_s,jitter_ms,work_ms,missed")?;
        let (pose, imu) = if with_pose {
            let mut p = file("pose.csv")?;
            writeln!(p, "t_s,x_m,y_m,yaw_deg")?;
            let mut i = file("imu.csv")?;
            writeln!(i, "{IMU_HEADER}")?;
            (Some(p), Some(i))
        } else {
            (None, None)
        };
        Ok(Self {
            joints,
            power,
            pose,
            imu,
            timing,
            last_flush: Instant::now(),
        })
    }

    /// One cycle's rows in every file: `row`'s, the twin's pose and IMU; flushed each second.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn cycle(
        &mut self,
        t: f64,
        dt: f64,
        goals: &[f64],
        clipped: &[bool],
        fb: &[ServoFeedback],
        (late, work, missed): (f64, f64, bool),
        head: Option<&Head>,
        imu: Option<&ImuSample>,
    ) -> Result<()> {
        self.row(t, goals, clipped, fb, late, work, missed)?;
        if let (Some(p), Some(h)) = (&mut self.pose, head) {
            let [x, y, yaw] = h.pose;
            writeln!(p, "{:.4},{x:.6},{y:.6},{:.4}", t + dt, yaw.to_degrees())?;
        }
        if let (Some(f), Some(s)) = (&mut self.imu, imu) {
            writeln!(f, "{}", imu_row(s))?;
        }
        self.maybe_flush()
    }

    /// One cycle's rows of `joints.csv`, `power.csv` and `loop.csv`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn row(
        &mut self,
        t: f64,
        goals: &[f64],
        clipped: &[bool],
        fb: &[ServoFeedback],
        late: f64,
        work: f64,
        missed: bool,
    ) -> Result<()> {
        let mut line = format!("{t:.4}");
        let mut pline = format!("{t:.4}");
        for j in 0..goals.len() {
            line.push_str(&format!(
                ",{:.4},{},{:.4},{:.3}",
                goals[j].to_degrees(),
                u8::from(clipped[j]),
                fb[j].position_rad.to_degrees(),
                fb[j].velocity_rad_s.to_degrees()
            ));
            pline.push_str(&format!(",{:.3},{:.4}", fb[j].voltage_v, fb[j].current_a));
        }
        for f in fb.iter().take(goals.len()) {
            line.push_str(&format!(",{:.3}", f.temperature_c));
        }
        writeln!(self.joints, "{line}")?;
        writeln!(self.power, "{pline}")?;
        writeln!(
            self.timing,
            "{t:.4},{:.4},{:.4},{}",
            late * 1e3,
            work * 1e3,
            u8::from(missed)
        )?;
        Ok(())
    }

    /// Write everything out now.
    pub(crate) fn flush_now(&mut self) -> Result<()> {
        self.joints.flush()?;
        self.power.flush()?;
        self.timing.flush()?;
        for p in [&mut self.pose, &mut self.imu].into_iter().flatten() {
            p.flush()?;
        }
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Write out when the last flush is a second old.
    pub(crate) fn maybe_flush(&mut self) -> Result<()> {
        if self.last_flush.elapsed() >= Duration::from_secs(1) {
            self.flush_now()?;
        }
        Ok(())
    }
}

/// `run.toml` of the telemetry folder: the conditions `caudal analyze` reads.
pub(crate) fn write_run_toml(
    dir: &Path,
    robot_path: &Path,
    robot: &caudal_robots::Robot,
    duration: f64,
) -> Result<()> {
    let g = robot.gait();
    // Mass and length only: a small stroke builds whatever the gait asks of a mechanism.
    let m = robot
        .build(&BuildOptions {
            gait: caudal_robots::GaitSpec {
                amplitude_deg: g.amplitude_deg.min(1.0),
                ..g.clone()
            },
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .map_err(|e| UserError(e.to_string()))?;
    let abs = std::fs::canonicalize(robot_path).unwrap_or_else(|_| robot_path.to_path_buf());
    let mut t = toml::Table::new();
    t.insert("robot".into(), abs.display().to_string().into());
    t.insert(
        "description".into(),
        "caudal run: telemetry of the runtime's loop".into(),
    );
    t.insert("duration_s".into(), duration.into());
    t.insert("thrust_test".into(), false.into());
    t.insert("mass_kg".into(), m.mass.into());
    t.insert("body_length_m".into(), m.body_length.into());
    let mut gt = toml::Table::new();
    gt.insert("kind".into(), format!("{:?}", g.kind).to_lowercase().into());
    gt.insert("amplitude_deg".into(), g.amplitude_deg.into());
    gt.insert("frequency_hz".into(), g.frequency_hz.into());
    gt.insert("phase_lag_deg".into(), g.phase_lag_deg.into());
    gt.insert("bias_deg".into(), g.bias_deg.into());
    t.insert("gait".into(), gt.into());
    let mut ft = toml::Table::new();
    ft.insert("take".into(), "pose.csv".into());
    ft.insert("power".into(), "power.csv".into());
    t.insert("files".into(), ft.into());
    std::fs::write(
        dir.join("run.toml"),
        format!(
            "# Conditions of a caudal run (keys: caudal_study::pool module docs).\n{}",
            toml::to_string(&t)?
        ),
    )?;
    Ok(())
}

/// The loop's clock, shared by the chain and the fish loops: absolute deadlines, how late each
/// cycle woke (jitter) and how long its work took.
pub(crate) struct Pacer {
    start: Instant,
    dt: f64,
    woke: Instant,
    jitter_ms: Vec<f64>,
    work_s: Vec<f64>,
    misses: usize,
}

/// What [`Pacer::summary`] reports.
pub(crate) struct PaceSummary {
    pub wall_s: f64,
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
    /// Simulated seconds per second of the loop's work.
    pub realtime_factor: f64,
    /// The period over the 99th percentile of one cycle's work.
    pub margin_p99: f64,
}

impl Pacer {
    /// A clock of period `dt` starting now, with room for `cycles` cycles.
    pub(crate) fn new(dt: f64, cycles: usize) -> Self {
        let start = Instant::now();
        Self {
            start,
            dt,
            woke: start,
            jitter_ms: Vec::with_capacity(cycles),
            work_s: Vec::with_capacity(cycles),
            misses: 0,
        }
    }

    /// When the clock started.
    pub(crate) fn start(&self) -> Instant {
        self.start
    }

    /// Sleep to cycle `c`'s deadline; its time and how late it woke, s.
    pub(crate) fn wait(&mut self, c: usize) -> (f64, f64) {
        let deadline = self.start + Duration::from_secs_f64(c as f64 * self.dt);
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
        }
        self.woke = Instant::now();
        let late = self.woke.saturating_duration_since(deadline).as_secs_f64();
        self.jitter_ms.push(late * 1e3);
        (c as f64 * self.dt, late)
    }

    /// When the current cycle woke.
    pub(crate) fn woke(&self) -> Instant {
        self.woke
    }

    /// End cycle `c`: its work, s, and whether it ran past the next deadline (counted).
    pub(crate) fn done(&mut self, c: usize) -> (f64, bool) {
        let work = self.woke.elapsed().as_secs_f64();
        self.work_s.push(work);
        let missed =
            Instant::now() > self.start + Duration::from_secs_f64((c + 1) as f64 * self.dt);
        if missed {
            self.misses += 1;
        }
        (work, missed)
    }

    /// Cycles that ran past their next deadline so far.
    pub(crate) fn misses(&self) -> usize {
        self.misses
    }

    /// Wall time and the statistics of the cycles so far (`sent` of them sent goals).
    pub(crate) fn summary(&self, sent: usize) -> PaceSummary {
        let busy: f64 = self.work_s.iter().sum();
        let work_p99 = percentile(&mut self.work_s.clone(), 0.99);
        PaceSummary {
            wall_s: self.start.elapsed().as_secs_f64(),
            p50_ms: percentile(&mut self.jitter_ms.clone(), 0.5),
            p99_ms: percentile(&mut self.jitter_ms.clone(), 0.99),
            max_ms: self.jitter_ms.iter().copied().fold(0.0, f64::max),
            realtime_factor: if busy > 0.0 {
                sent as f64 * self.dt / busy
            } else {
                f64::INFINITY
            },
            margin_p99: if work_p99 > 0.0 {
                self.dt / work_p99
            } else {
                f64::INFINITY
            },
        }
    }
}

/// A flag that SIGINT and SIGTERM set: the loop ends at its next cycle, through the normal stop.
pub(crate) fn interrupt_flag() -> Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let f = flag.clone();
    ctrlc::set_handler(move || f.store(true, std::sync::atomic::Ordering::SeqCst))
        .context("installing the SIGINT/SIGTERM handler")?;
    Ok(flag)
}

/// Percentile `p` (0–1) of `v` (sorted in place).
pub(crate) fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    if !(a.rate_hz.is_finite() && (1.0..=2000.0).contains(&a.rate_hz)) {
        return Err(UserError(format!(
            "--rate-hz = {} is out of range: 1 … 2000",
            a.rate_hz
        ))
        .into());
    }
    if !(a.duration_s.is_finite() && a.duration_s > 0.0 && a.duration_s <= 86_400.0) {
        return Err(UserError(format!(
            "--duration-s = {} is out of range: 0 < duration ≤ 86400",
            a.duration_s
        ))
        .into());
    }
    if !(a.watchdog_s.is_finite() && a.watchdog_s > 0.0) {
        return Err(UserError(format!("--watchdog-s = {} must be > 0", a.watchdog_s)).into());
    }
    let any = load_robot(&a.robot).map_err(|e| UserError(e.to_string()))?;
    if let Some(drive) = crate::run_fish::FishDrive::of(&any) {
        return crate::run_fish::run(&a, &any, drive?);
    }
    if a.fish.any() {
        return Err(UserError(
            "--slider-m, --mode and --bias-deg are for the five-bar fish".into(),
        )
        .into());
    }
    let sensors_spec =
        caudal_robots::load_sensors(&a.robot).map_err(|e| UserError(e.to_string()))?;
    let (robot, file) = chain_file(&a.robot)?;
    let limits = Limits {
        range: file.ranges(),
        speed: file.servo.no_load_speed_rpm * std::f64::consts::TAU / 60.0,
    };
    let n = limits.range.len();
    let mut sensors = TwinSensors::new(&sensors_spec, n);
    // The "laptop": the file's gait, integrated by the loop (RK4 at the loop's step).
    let built = robot
        .build(&BuildOptions {
            gait: robot.gait().clone(),
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .map_err(|e| UserError(e.to_string()))?;
    let mut gait = built.gait;
    let mut gs = vec![0.0; gait.states()];
    gait.init(&mut gs);
    let mut cmd = vec![JointCommand::default(); gait.channels()];
    let ids: Vec<u8> = (1..=n as u8).collect();
    let mut link = match a.target {
        RobotArg::Twin => Link::Twin(Box::new(Twin::new(&robot)?)),
        RobotArg::Dynamixel => {
            let port = a.port.clone().ok_or_else(|| {
                UserError("--robot dynamixel needs --port (the servo bus's serial port)".into())
            })?;
            let bus = DynamixelBus::open(&port, a.baud, ids.clone(), a.bus_timeout()?)
                .with_context(|| format!("opening the servo bus on {port}"))?;
            Link::Bus(Box::new(bus))
        }
        RobotArg::Udp => Link::Bus(crate::agent::udp_bus(
            a.agent.as_deref(),
            a.token.as_deref(),
            a.token_file.as_deref(),
            ids.clone(),
        )?),
    };
    let with_pose = a.target == RobotArg::Twin;
    let mut tel = match &a.out {
        Some(d) => {
            let tel = Telemetry::create(d, n, with_pose)?;
            // A run folder needs a pose track; without one the logs stand alone.
            if with_pose {
                write_run_toml(d, &a.robot, &robot, a.duration_s)?;
            }
            Some(tel)
        }
        None => None,
    };
    let target = format!("{:?}", a.target).to_lowercase();
    let mut op = crate::operator::Session::for_chain(
        &a.operator,
        &file,
        &robot,
        &target,
        a.duration_s,
        a.rate_hz,
        a.out.as_deref(),
    )?;
    link.torque(true)?;
    let dt = 1.0 / a.rate_hz;
    let cycles = (a.duration_s * a.rate_hz).round() as usize;
    let mut fb = vec![ServoFeedback::default(); n];
    let mut clipped_now = vec![false; n];
    let mut goals = vec![0.0; n];
    let mut last = vec![0.0; n];
    let (mut sent, mut clipped, mut trips) = (0usize, 0usize, 0usize);
    let mut k1 = vec![0.0; gs.len()];
    let (mut k2, mut k3, mut k4, mut tmp) =
        (k1.clone(), k1.clone(), k1.clone(), vec![0.0; gs.len()]);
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
        // Operator actions (console, script) steer the gait before its goals.
        match op.poll(t, gait.as_mut()) {
            Ok(p) if p.quit => break,
            Ok(_) => {}
            Err(e) => {
                result = Err(e);
                break;
            }
        }
        // Goals from the gait, clipped to range and speed.
        gait.commands(t, &gs, &mut cmd);
        for j in 0..n {
            let want = cmd.get(j).map_or(0.0, |x| x.angle);
            let mut g = want.clamp(-limits.range[j], limits.range[j]);
            if c > 0 {
                let step = limits.speed * dt;
                g = g.clamp(last[j] - step, last[j] + step);
            }
            clipped_now[j] = (g - want).abs() > 1e-12;
            if clipped_now[j] {
                clipped += 1;
            }
            goals[j] = g;
        }
        if woke.duration_since(last_sent).as_secs_f64() > a.watchdog_s && c > 0 {
            trips += 1;
            if let Err(e) = link.torque(false) {
                result = Err(e);
                break;
            }
        }
        if let Err(e) = link.send(&goals) {
            result = Err(e);
            break;
        }
        sent += 1;
        last_sent = Instant::now();
        last.copy_from_slice(&goals);
        let head = match link.read(t + dt, &mut fb) {
            Ok(p) => p,
            Err(e) => {
                result = Err(e);
                break;
            }
        };
        // The twin's sensors: servo temperatures (I² R) and the IMU.
        let imu = if let Some(h) = &head {
            let currents: Vec<f64> = fb.iter().map(|f| f.current_a).collect();
            for (f, &tc) in fb.iter_mut().zip(sensors.heat(dt, &currents)) {
                f.temperature_c = tc;
            }
            sensors.imu(t + dt, h)
        } else {
            None
        };
        // Advance the gait to the next cycle (RK4).
        if !gs.is_empty() {
            gait.derivative(t, &gs, &mut k1);
            for i in 0..gs.len() {
                tmp[i] = gs[i] + 0.5 * dt * k1[i];
            }
            gait.derivative(t + 0.5 * dt, &tmp, &mut k2);
            for i in 0..gs.len() {
                tmp[i] = gs[i] + 0.5 * dt * k2[i];
            }
            gait.derivative(t + 0.5 * dt, &tmp, &mut k3);
            for i in 0..gs.len() {
                tmp[i] = gs[i] + dt * k3[i];
            }
            gait.derivative(t + dt, &tmp, &mut k4);
            for i in 0..gs.len() {
                gs[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        let (work, missed) = pace.done(c);
        let misses = pace.misses();
        let stats = crate::operator::LoopStats {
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
    }
    // Whatever happened, the servos stop and the data are kept.
    let stopped = link.torque(false);
    let operator_actions = op.actions();
    let closed = op.finish();
    if let Some(tl) = &mut tel {
        tl.flush_now()?;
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
    let out = serde_json::json!({
        "robot": robot.name(),
        "target": target,
        "rate_hz": a.rate_hz,
        "duration_s": a.duration_s,
        "wall_time_s": wall,
        "commands_sent": sent,
        "commands_clipped": clipped,
        "deadline_misses": misses,
        "watchdog_trips": trips,
        "interrupted": interrupted,
        "operator_actions": operator_actions,
        "loop_jitter_p50_ms": p50,
        "loop_jitter_p99_ms": p99,
        "loop_jitter_max_ms": max,
        // Simulated seconds per second of the loop's work, and the period over the p99 work.
        "realtime_factor": pace_sum.realtime_factor,
        "twin_margin_p99": pace_sum.margin_p99,
        "out": a.out.as_ref().map(|p| p.display().to_string()),
    });
    if a.json {
        println!("{out}");
    } else {
        println!(
            "{sent} goals to {n} joints at {} Hz over {:.2} s: {clipped} clipped, {misses} deadlines missed, jitter p50 {p50:.3} ms, p99 {p99:.3} ms, max {max:.3} ms, {trips} watchdog trips",
            a.rate_hz, wall
        );
    }
    Ok(())
}

/// Run `caudal virtual-bus`: print the pseudo-terminal's path, answer until stopped.
pub fn virtual_bus(a: VirtualArgs) -> Result<()> {
    let any = load_robot(&a.robot).map_err(|e| UserError(e.to_string()))?;
    let n = if crate::run_fish::FishDrive::of(&any).is_some() {
        2 // the five-bar's servos A and B
    } else {
        chain_file(&a.robot)?.1.len()
    };
    let ids: Vec<u8> = (1..=n as u8).collect();
    let handle = caudal_runtime::virtual_bus::VirtualBus::spawn(ids, Default::default())
        .context("starting the virtual servo bus")?;
    println!("{}", handle.path());
    std::io::stdout().flush()?;
    loop {
        std::thread::sleep(Duration::from_secs(1));
    }
}
