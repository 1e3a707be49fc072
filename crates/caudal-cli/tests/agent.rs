//! `caudal agent` and `caudal run --robot udp` as processes: the host's loop drives simulated
//! servos through the on-board agent over loopback UDP, with and without a shared token.
#![cfg(unix)]

use std::io::{BufRead, BufReader, Read};
use std::process::{Child, ChildStdout, Command, Stdio};

fn caudal() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_caudal"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    c
}

/// A running `caudal agent` and the address it printed.
struct AgentProc {
    child: Child,
    stdout: BufReader<ChildStdout>,
    addr: String,
}

impl AgentProc {
    fn start(extra: &[&str]) -> AgentProc {
        let mut child = caudal()
            .args([
                "agent",
                "--virtual",
                "--robot",
                "robots/tadpole-n3.toml",
                "--listen",
                "127.0.0.1:0",
                "--json",
            ])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starts");
        let mut stdout = BufReader::new(child.stdout.take().expect("piped"));
        let mut addr = String::new();
        stdout.read_line(&mut addr).expect("first line");
        let addr = addr.trim().to_owned();
        assert!(
            addr.starts_with("127.0.0.1:") && !addr.ends_with(":0"),
            "first line is the address: {addr:?}"
        );
        AgentProc {
            child,
            stdout,
            addr,
        }
    }

    /// Sends `signal`, waits for the exit, returns the summary.
    fn stop(mut self, signal: &str) -> serde_json::Value {
        let pid = self.child.id().to_string();
        let killed = Command::new("kill")
            .args([signal, pid.as_str()])
            .status()
            .expect("kill runs");
        assert!(killed.success());
        let status = self.child.wait().expect("exits");
        let mut rest = String::new();
        self.stdout.read_to_string(&mut rest).expect("reads");
        let mut err = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            e.read_to_string(&mut err).expect("reads");
        }
        assert!(status.success(), "agent exit {status:?}: {err}");
        serde_json::from_str(rest.trim()).unwrap_or_else(|e| panic!("{e}: {rest:?} {err}"))
    }
}

impl Drop for AgentProc {
    fn drop(&mut self) {
        // A test that failed half-way leaves no agent behind.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn run_udp(addr: &str, duration_s: &str, extra: &[&str]) -> std::process::Output {
    caudal()
        .args([
            "run",
            "robots/tadpole-n3.toml",
            "--robot",
            "udp",
            "--agent",
            addr,
            "--rate-hz",
            "100",
            "--duration-s",
            duration_s,
            "--json",
        ])
        .args(extra)
        .output()
        .expect("runs")
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn caudal_run_drives_the_virtual_agent_over_udp() {
    let agent = AgentProc::start(&[]);
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("udp");
    let mut args = vec!["--out"];
    let out_s = out.to_str().expect("utf-8 path");
    args.push(out_s);
    let j = json(&run_udp(&agent.addr, "2", &args));
    // One goal per cycle: rate × duration.
    assert_eq!(j["commands_sent"], 200, "{j}");
    assert_eq!(j["target"], "udp", "{j}");
    assert_eq!(j["watchdog_trips"], 0, "{j}");
    // The telemetry came back through the agent: servo 2 (joint 1 is the head's, still)
    // moved with the gait.
    let joints = std::fs::read_to_string(out.join("joints.csv")).expect("joints.csv");
    assert_eq!(joints.lines().count(), 201);
    let measured: Vec<f64> = joints
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(7).expect("measured_2_deg"))
        .map(|v| v.parse().expect("a number"))
        .collect();
    let spread = measured.iter().copied().fold(f64::MIN, f64::max)
        - measured.iter().copied().fold(f64::MAX, f64::min);
    assert!(spread > 5.0, "servo 2 moved {spread} deg");
    let power = std::fs::read_to_string(out.join("power.csv")).expect("power.csv");
    let volts: f64 = power
        .lines()
        .nth(50)
        .expect("a row")
        .split(',')
        .nth(1)
        .expect("v")
        .parse()
        .expect("a number");
    assert!((volts - 12.0).abs() < 1e-3, "{volts}");
    let s = agent.stop("-INT");
    // Torque on, one packet per cycle, torque off at the end.
    assert_eq!(s["packets_ok"], 202, "{s}");
    for key in [
        "dropped_malformed",
        "dropped_auth",
        "dropped_replay",
        "bus_errors",
    ] {
        assert_eq!(s[key], 0, "{key}: {s}");
    }
    // The run ended with the torque off; the watchdog had nothing left to do.
    assert_eq!(s["watchdog_trips"], 0, "{s}");
}

#[test]
fn with_a_token_only_the_right_token_drives_the_agent() {
    let dir = tempfile::tempdir().expect("tmp");
    let file = dir.path().join("token");
    std::fs::write(&file, "a token of more than sixteen bytes\n").expect("writes");
    let file_s = file.to_str().expect("utf-8 path");
    let agent = AgentProc::start(&["--token-file", file_s]);
    let j = json(&run_udp(&agent.addr, "0.5", &["--token-file", file_s]));
    assert_eq!(j["commands_sent"], 50, "{j}");
    // Another token, and none: the agent drops the packets, the host times out.
    for extra in [&["--token", "another token of sixteen bytes"][..], &[]] {
        let out = run_udp(&agent.addr, "0.5", extra);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("no telemetry from the agent"), "{err}");
    }
    let s = agent.stop("-TERM");
    assert_eq!(s["packets_ok"], 52, "{s}");
    // Each refused run sent its torque-on and, on its way out, the torque-off a dropped bus
    // sends when torque may be on: two packets each, all dropped.
    assert_eq!(s["dropped_auth"], 4, "{s}");
    assert_eq!(s["authenticated"], true, "{s}");
}

#[test]
fn a_non_loopback_agent_without_a_token_is_refused() {
    let out = caudal()
        .args([
            "agent",
            "--virtual",
            "--ids",
            "1,2",
            "--listen",
            "0.0.0.0:0",
        ])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not loopback") && err.contains("token"),
        "{err}"
    );
    assert!(out.stdout.is_empty(), "it never listened");
    // A short token is refused, naming the range.
    let out = caudal()
        .args(["agent", "--virtual", "--ids", "1", "--token", "short"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("16..=1024"), "{err}");
    // --robot udp without --agent.
    let out = caudal()
        .args(["run", "robots/tadpole-n3.toml", "--robot", "udp"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--agent"));
}
