//! `caudal agent` (issue 15): the on-board agent that owns the servo bus on the robot (the
//! Raspberry Pi in the head) and serves the host's goals over UDP
//! (`caudal_runtime::agent`), and the host side `caudal run --robot udp` uses
//! (`caudal_runtime::udp::UdpBus`).
//!
//! The agent prints the address it listens on as its first stdout line, serves until
//! SIGINT or SIGTERM, turns the torque off and prints a summary of its counters (`--json`:
//! one object). `--virtual` puts it on simulated servos in-process, for trying it without a
//! robot.

use crate::UserError;
use anyhow::{Context, Result};
use caudal_robots::{load_robot, RobotFile};
use caudal_runtime::agent::{Agent, AgentConfig, AgentStats};
use caudal_runtime::bus::ServoBus;
use caudal_runtime::dynamixel::DynamixelBus;
use caudal_runtime::link::{Token, DEFAULT_PORT};
use caudal_runtime::udp::UdpBus;
use std::io::Write;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How long `caudal run` waits for the agent's telemetry in one cycle.
const TELEMETRY_TIMEOUT: Duration = Duration::from_millis(100);
/// How long the agent waits for the servos' replies.
const BUS_TIMEOUT: Duration = Duration::from_millis(20);

/// Options of `caudal agent`.
#[derive(clap::Args)]
pub struct Args {
    /// Serial port of the servo bus, e.g. /dev/ttyUSB0 or /dev/serial0 (not with --virtual).
    #[arg(
        long,
        required_unless_present = "virtual_bus",
        conflicts_with = "virtual_bus"
    )]
    bus: Option<String>,
    /// Baud rate of the servo bus.
    #[arg(long, default_value_t = 1_000_000)]
    baud: u32,
    /// Servo ids in joint order, e.g. 1,2,3.
    #[arg(
        long,
        value_delimiter = ',',
        required_unless_present = "robot",
        conflicts_with = "robot"
    )]
    ids: Vec<u8>,
    /// Robot file: ids 1…n, one per joint.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Address to listen on [default: 127.0.0.1:7450]; anything but loopback needs a token.
    #[arg(long)]
    listen: Option<SocketAddr>,
    /// Shared token (16 bytes or more); visible to other users in the process list, prefer
    /// --token-file.
    #[arg(long, conflicts_with = "token_file")]
    token: Option<String>,
    /// File holding the shared token (trailing newline ignored).
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// No valid goal for this long: report holding (the servos hold the last goal), s.
    #[arg(long, default_value_t = 0.05)]
    hold_s: f64,
    /// No valid goal for this long: torque off, s.
    #[arg(long, default_value_t = 0.1)]
    torque_off_s: f64,
    /// Serve simulated X-series servos in this process instead of a serial bus.
    #[arg(long = "virtual")]
    virtual_bus: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

/// The shared token of `--token` or `--token-file`, if either is given.
pub fn token(inline: Option<&str>, file: Option<&Path>) -> Result<Option<Token>> {
    let bytes = match (inline, file) {
        (Some(t), _) => t.as_bytes().to_vec(),
        (None, Some(f)) => {
            let mut b = std::fs::read(f)
                .map_err(|e| UserError(format!("--token-file {}: {e}", f.display())))?;
            while b.last().is_some_and(|c| c.is_ascii_whitespace()) {
                b.pop();
            }
            b
        }
        (None, None) => return Ok(None),
    };
    Token::new(&bytes)
        .map(Some)
        .map_err(|e| UserError(format!("--token: {e}")).into())
}

/// The bus `caudal run --robot udp` drives: the agent at `agent` (ADDR:PORT or HOST:PORT).
pub fn udp_bus(
    agent: Option<&str>,
    inline_token: Option<&str>,
    token_file: Option<&Path>,
    ids: Vec<u8>,
) -> Result<Box<dyn ServoBus>> {
    let agent = agent.ok_or_else(|| {
        UserError("--robot udp needs --agent ADDR:PORT (what caudal agent prints)".into())
    })?;
    let addr = agent
        .to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| UserError(format!("--agent {agent}: not an ADDR:PORT or HOST:PORT")))?;
    let token = token(inline_token, token_file)?;
    if token.is_none() && !addr.ip().is_loopback() {
        eprintln!("warning: no token for the agent at {addr}; it will refuse unsigned packets unless it listens on loopback");
    }
    let bus = UdpBus::connect(addr, ids, token, TELEMETRY_TIMEOUT)
        .with_context(|| format!("opening the UDP link to the agent at {addr}"))?;
    Ok(Box::new(bus))
}

fn secs(name: &str, v: f64) -> Result<Duration> {
    if v.is_finite() && v > 0.0 && v <= 60.0 {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(UserError(format!("--{name} = {v} is out of range: 0 < s ≤ 60")).into())
    }
}

/// Run `caudal agent`.
pub fn run(a: Args) -> Result<()> {
    let hold = secs("hold-s", a.hold_s)?;
    let torque_off = secs("torque-off-s", a.torque_off_s)?;
    if torque_off < hold {
        return Err(UserError(format!(
            "--torque-off-s = {} is below --hold-s = {}: the torque goes off after the hold",
            a.torque_off_s, a.hold_s
        ))
        .into());
    }
    let ids = match &a.robot {
        Some(path) => {
            let robot = load_robot(path).map_err(|e| UserError(e.to_string()))?;
            let file = robot.get::<RobotFile>().ok_or_else(|| {
                UserError(format!(
                    "{}: --robot takes chain robots (the tadpole) for now; give --ids",
                    path.display()
                ))
            })?;
            (1..=file.links.len() as u8).collect()
        }
        None => a.ids.clone(),
    };
    caudal_runtime::bus::check_ids(&ids).map_err(|e| UserError(format!("--ids: {e}")))?;
    let token = token(a.token.as_deref(), a.token_file.as_deref())?;
    let listen = a
        .listen
        .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], DEFAULT_PORT)));
    if token.is_none() && !listen.ip().is_loopback() {
        return Err(UserError(format!(
            "--listen {listen} is not loopback: give --token-file (or --token) so only the host can drive the servos"
        ))
        .into());
    }
    // The simulated servos live as long as the agent.
    let (_servos, port) = if a.virtual_bus {
        let servos =
            caudal_runtime::virtual_bus::VirtualBus::spawn(ids.clone(), Default::default())
                .context("starting the virtual servo bus")?;
        let path = servos.path().to_owned();
        (Some(servos), path)
    } else {
        // clap makes --bus required without --virtual.
        let port = a.bus.clone().context("--bus PORT")?;
        (None, port)
    };
    let bus = DynamixelBus::open(&port, a.baud, ids.clone(), BUS_TIMEOUT)
        .with_context(|| format!("opening the servo bus on {port}"))?;
    let config = AgentConfig {
        listen,
        token,
        hold,
        torque_off,
    };
    let agent = Agent::bind(Box::new(bus), config).map_err(|e| match e {
        caudal_runtime::AgentError::Bind { .. } | caudal_runtime::AgentError::NoToken { .. } => {
            anyhow::Error::new(UserError(e.to_string()))
        }
        other => anyhow::Error::new(other),
    })?;
    let addr = agent.local_addr()?;
    let handle = agent.spawn()?;
    let stop = handle.stop_handle();
    ctrlc::set_handler(move || stop.stop()).context("installing the SIGINT/SIGTERM handler")?;
    println!("{addr}");
    std::io::stdout().flush()?;
    // Report trips and bus errors as they happen.
    let mut seen = AgentStats::default();
    while !handle.is_finished() {
        std::thread::sleep(Duration::from_millis(50));
        let now = handle.stats();
        if now.counters.watchdog_trips > seen.counters.watchdog_trips {
            let ms = now.last_trip_latency.map_or(0.0, |d| d.as_secs_f64() * 1e3);
            eprintln!("watchdog: no goal for {ms:.1} ms, torque off");
        }
        if now.counters.bus_errors > seen.counters.bus_errors {
            eprintln!(
                "servo bus error, torque off: {}",
                now.last_bus_error.as_deref().unwrap_or("?")
            );
        }
        seen = now;
    }
    let stats = handle.stop().context("the agent stopped with an error")?;
    let c = stats.counters;
    let trip_ms = stats.last_trip_latency.map(|d| d.as_secs_f64() * 1e3);
    if a.json {
        let out = serde_json::json!({
            "listen": addr.to_string(),
            "ids": ids,
            "authenticated": a.token.is_some() || a.token_file.is_some(),
            "packets_ok": c.packets_ok,
            "dropped_malformed": c.dropped_malformed,
            "dropped_auth": c.dropped_auth,
            "dropped_replay": c.dropped_replay,
            "watchdog_trips": c.watchdog_trips,
            "bus_errors": c.bus_errors,
            "last_trip_ms": trip_ms,
            "last_bus_error": stats.last_bus_error,
        });
        println!("{out}");
    } else {
        println!(
            "{} goal packets served; dropped {} malformed, {} failing auth, {} replayed; {} watchdog trips{}; {} bus errors",
            c.packets_ok,
            c.dropped_malformed,
            c.dropped_auth,
            c.dropped_replay,
            c.watchdog_trips,
            trip_ms.map_or(String::new(), |ms| format!(" (last {ms:.1} ms after the last goal)")),
            c.bus_errors
        );
    }
    Ok(())
}
