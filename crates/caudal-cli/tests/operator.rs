//! Operator input of `caudal run` (issue 15): a `--script` steers the twin's gait online
//! (frequency, turning bias), every action lands in `operator.csv` and the goals follow; and
//! the `--console` is driven by keys in a tmux session when tmux is there.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn caudal() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_caudal"));
    c.current_dir(ROOT);
    c
}

/// Columns of a CSV file by header name.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).expect("reads");
    let mut lines = text.lines();
    let head = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (head, rows)
}

fn column(head: &[String], rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let k = head.iter().position(|h| h == name).expect(name);
    rows.iter()
        .map(|r| r[k].parse().expect("a number"))
        .collect()
}

/// Times where `v` crosses zero (linear interpolation), within `t0 ≤ t < t1`. Samples that
/// are exactly zero (a crossing on a sample: 2 Hz at 100 Hz) are stepped over.
fn crossings(t: &[f64], v: &[f64], t0: f64, t1: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for (&ti, &vi) in t.iter().zip(v) {
        if ti < t0 || ti >= t1 || vi == 0.0 {
            continue;
        }
        if let Some((tp, vp)) = prev {
            if vp.signum() != vi.signum() {
                out.push(tp + (ti - tp) * vp / (vp - vi));
            }
        }
        prev = Some((ti, vi));
    }
    out
}

fn mean_interval(c: &[f64]) -> f64 {
    assert!(c.len() >= 3, "too few crossings: {c:?}");
    (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64
}

fn mean(t: &[f64], v: &[f64], t0: f64, t1: f64) -> f64 {
    let sel: Vec<f64> = t
        .iter()
        .zip(v)
        .filter(|(t, _)| **t >= t0 && **t < t1)
        .map(|(_, v)| *v)
        .collect();
    sel.iter().sum::<f64>() / sel.len() as f64
}

#[test]
fn a_script_raises_the_frequency_and_turns_the_twin_left() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let script = dir.path().join("actions.txt");
    std::fs::write(
        &script,
        "# t_s action: turn left twice at 0.5 s, then beat faster at 1 s\n\
         0.5 turn-left\n0.5 turn-left\n\
         1.0 frequency-up\n1.0 frequency-up\n1.0 frequency-up\n",
    )
    .expect("writes");
    let o = caudal()
        .args([
            "run",
            "robots/tadpole-n3.toml",
            "--duration-s",
            "2",
            "--json",
        ])
        .arg("--script")
        .arg(&script)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(j["operator_actions"], 5, "{j}");
    assert_eq!(j["commands_sent"], 200, "{j}");

    // operator.csv: one row per action with its time and the setpoints after it.
    let (head, rows) = csv(&out.join("operator.csv"));
    assert_eq!(rows.len(), 5, "{rows:?}");
    let ts = column(&head, &rows, "t_s");
    assert_eq!(ts, vec![0.5, 0.5, 1.0, 1.0, 1.0]);
    let k = head.iter().position(|h| h == "action").expect("action");
    let o_k = head.iter().position(|h| h == "outcome").expect("outcome");
    assert_eq!(rows[0][k], "turn-left");
    assert_eq!(rows[4][k], "frequency-up");
    assert!(rows.iter().all(|r| r[o_k] == "applied"), "{rows:?}");
    assert_eq!(column(&head, &rows, "bias_deg")[1], 20.0);
    let f = column(&head, &rows, "frequency_hz");
    assert!((f[4] - 2.0).abs() < 1e-9, "{f:?}");

    // The goals: the bias joint's mean moves to the left (positive) side after the turn...
    let (head, rows) = csv(&out.join("joints.csv"));
    let t = column(&head, &rows, "t_s");
    let bias = column(&head, &rows, "command_1_deg");
    let before = mean(&t, &bias, 0.0, 0.5);
    let after = mean(&t, &bias, 1.2, 2.0);
    assert!(before.abs() < 0.5, "bias goal before the turn: {before}°");
    assert!(
        after > 15.0,
        "bias goal after two turn-left steps (20°): {after}°"
    );
    // ...and the undulating joint's zero crossings come faster after the frequency rises.
    let tail = column(&head, &rows, "command_3_deg");
    let slow = mean_interval(&crossings(&t, &tail, 0.05, 1.0));
    let fast = mean_interval(&crossings(&t, &tail, 1.0, 2.0));
    assert!(
        (slow - 0.5 / 1.7).abs() < 0.02,
        "half period at 1.7 Hz: {slow} s"
    );
    assert!(
        (fast - 0.5 / 2.0).abs() < 0.02,
        "half period at 2.0 Hz: {fast} s"
    );
}

#[test]
fn a_bad_script_is_a_user_error_naming_its_line() {
    let dir = tempfile::tempdir().expect("tmp");
    let script = dir.path().join("bad.txt");
    std::fs::write(&script, "0.5 turn-left\n1.0 backflip\n").expect("writes");
    let o = caudal()
        .args(["run", "robots/tadpole-n3.toml", "--duration-s", "1"])
        .arg("--script")
        .arg(&script)
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("line 2") && e.contains("backflip"), "{e}");
}

#[test]
fn the_console_without_a_terminal_is_a_user_error() {
    let o = caudal()
        .args([
            "run",
            "robots/tadpole-n3.toml",
            "--duration-s",
            "1",
            "--console",
        ])
        .stdin(std::process::Stdio::null())
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("TTY"));
}

/// A private tmux server, killed when dropped.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn cmd(&self) -> Command {
        let mut c = Command::new("/usr/bin/tmux");
        c.args(["-L", &self.socket]).env("TERM", "xterm-256color");
        c
    }
    fn capture(&self) -> String {
        let o = self
            .cmd()
            .args(["capture-pane", "-p", "-t", "console"])
            .output()
            .expect("capture-pane");
        String::from_utf8_lossy(&o.stdout).into_owned()
    }
    fn alive(&self) -> bool {
        self.cmd()
            .args(["has-session", "-t", "console"])
            .output()
            .is_ok_and(|o| o.status.success())
    }
    /// Wait until the pane shows `want`.
    fn wait_for(&self, want: &str, timeout: Duration) -> String {
        let start = Instant::now();
        loop {
            let screen = self.capture();
            if screen.contains(want) {
                return screen;
            }
            assert!(
                start.elapsed() < timeout,
                "no '{want}' on the console after {timeout:?}:\n{screen}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.cmd().arg("kill-server").output();
    }
}

#[test]
fn the_console_in_tmux_shows_the_gait_and_a_key_changes_the_frequency() {
    if !Path::new("/usr/bin/tmux").exists() {
        eprintln!("skipped: /usr/bin/tmux is not installed (apt-get install tmux)");
        return;
    }
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let exit = dir.path().join("exit");
    let tmux = Tmux {
        socket: format!("caudal-console-test-{}", std::process::id()),
    };
    let run = format!(
        "'{}' run robots/tadpole-n3.toml --duration-s 60 --console --out '{}'; echo $? > '{}'",
        env!("CARGO_BIN_EXE_caudal"),
        out.display(),
        exit.display()
    );
    let ok = tmux
        .cmd()
        .args([
            "new-session",
            "-d",
            "-s",
            "console",
            "-x",
            "110",
            "-y",
            "40",
            "-c",
            ROOT,
        ])
        .arg(run)
        .status()
        .expect("tmux new-session");
    assert!(ok.success());
    let screen = tmux.wait_for("1.70 Hz", Duration::from_secs(20));
    for want in [
        "caudal run",
        "tadpole-n3",
        "Gait",
        "Loop",
        "Servos",
        "Keys",
        "swimming",
    ] {
        assert!(screen.contains(want), "no '{want}' in\n{screen}");
    }
    let ok = tmux
        .cmd()
        .args(["send-keys", "-t", "console", "+"])
        .status()
        .expect("send-keys");
    assert!(ok.success());
    let screen = tmux.wait_for("1.80 Hz", Duration::from_secs(10));
    assert!(screen.contains("frequency-up"), "{screen}");
    tmux.cmd()
        .args(["send-keys", "-t", "console", "q"])
        .status()
        .expect("send-keys");
    let start = Instant::now();
    while tmux.alive() {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "q did not end the run:\n{}",
            tmux.capture()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let code = std::fs::read_to_string(&exit).expect("exit code written");
    assert_eq!(code.trim(), "0", "caudal run's exit code");
    let log = std::fs::read_to_string(out.join("operator.csv")).expect("operator.csv");
    let actions: Vec<&str> = log
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap_or(""))
        .collect();
    assert_eq!(actions, vec!["frequency-up", "quit"], "{log}");
}

#[test]
fn the_tadpole_logs_stiffness_and_mode_as_not_applicable() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let script = dir.path().join("actions.txt");
    std::fs::write(
        &script,
        "0.2 stiffness-up\n0.3 toggle-mode\n0.4 stiffness-down\n0.5 frequency-up\n",
    )
    .expect("writes");
    let o = caudal()
        .args(["run", "robots/tadpole-n3.toml", "--duration-s", "1"])
        .arg("--script")
        .arg(&script)
        .args(["--json", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(j["operator_actions"], 4, "{j}");
    let (head, rows) = csv(&out.join("operator.csv"));
    let k = |n: &str| head.iter().position(|h| h == n).expect(n);
    let outcomes: Vec<&str> = rows.iter().map(|r| r[k("outcome")].as_str()).collect();
    assert_eq!(
        outcomes,
        [
            "not_applicable",
            "not_applicable",
            "not_applicable",
            "applied"
        ]
    );
    for r in &rows {
        assert!(r[k("free_length_mm")].is_empty() && r[k("mode")].is_empty());
    }
}
