//! `caudal run` (issue 15, first part): the loop sends one goal per cycle to the twin and to a
//! virtual Dynamixel bus, counts its timing, and leaves telemetry `caudal analyze` reads.

use std::process::Command;

fn caudal() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_caudal"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    c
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
fn the_twin_gets_one_goal_per_cycle_and_its_telemetry_is_analysed() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("twin");
    let j = json(
        &caudal()
            .args([
                "run",
                "robots/tadpole-n3.toml",
                "--duration-s",
                "3",
                "--json",
                "--out",
            ])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert_eq!(j["commands_sent"], 300, "{j}");
    assert_eq!(j["watchdog_trips"], 0, "{j}");
    for key in ["deadline_misses", "loop_jitter_p99_ms", "commands_clipped"] {
        assert!(j[key].is_number(), "{key}: {j}");
    }
    for f in [
        "run.toml",
        "pose.csv",
        "power.csv",
        "joints.csv",
        "loop.csv",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let lines = std::fs::read_to_string(out.join("joints.csv")).expect("reads");
    assert_eq!(lines.lines().count(), 301, "a header and one row per cycle");
    let a = json(
        &caudal()
            .arg("analyze")
            .arg(&out)
            .arg("--json")
            .output()
            .expect("runs"),
    );
    assert!(a["mean_power_w"].as_f64().expect("power") > 0.0, "{a}");
}

#[test]
fn a_virtual_dynamixel_bus_is_driven_over_its_pseudo_terminal() {
    let bus = caudal_runtime::virtual_bus::VirtualBus::spawn(vec![1, 2, 3, 4], Default::default())
        .expect("virtual bus");
    let j = json(
        &caudal()
            .args([
                "run",
                "robots/tadpole-n3.toml",
                "--robot",
                "dynamixel",
                "--port",
            ])
            .arg(bus.path())
            // Generous: the test machine may be loaded; a silent servo is a timeout.
            .args(["--duration-s", "1", "--bus-timeout-ms", "500", "--json"])
            .output()
            .expect("runs"),
    );
    assert_eq!(j["commands_sent"], 100, "{j}");
    let stats = bus.stop();
    // One sync write (no reply) and one sync read (four status packets) per cycle.
    assert!(stats.packets_received >= 200, "{stats:?}");
    assert!(stats.packets_answered >= 400, "{stats:?}");
    assert_eq!(stats.bad_packets, 0, "{stats:?}");
}

#[test]
fn a_bus_run_without_a_port_is_a_user_error() {
    let out = caudal()
        .args([
            "run",
            "robots/tadpole-n3.toml",
            "--robot",
            "dynamixel",
            "--duration-s",
            "1",
        ])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--port"));
}

#[test]
fn goals_faster_than_the_servos_are_clipped_and_counted() {
    // The tadpole's servos slowed to 10 rpm: the CPG's goals move faster than that, so the
    // loop must clip them to 10 rpm per cycle, count them, and mark them in joints.csv.
    let dir = tempfile::tempdir().expect("tmp");
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let text = std::fs::read_to_string(format!("{root}/robots/tadpole-n3.toml")).expect("reads");
    let mut t: toml::Table = toml::from_str(&text).expect("parses");
    t["servo"]
        .as_table_mut()
        .expect("[servo]")
        .insert("no_load_speed_rpm".into(), toml::Value::Float(10.0));
    let robot = dir.path().join("slow.toml");
    std::fs::write(&robot, toml::to_string(&t).expect("toml")).expect("writes");
    let out = dir.path().join("slow");
    let j = json(
        &caudal()
            .arg("run")
            .arg(&robot)
            .args(["--duration-s", "1", "--json", "--out"])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    let clipped = j["commands_clipped"].as_u64().expect("count");
    assert!(clipped > 0, "{j}");
    let joints = std::fs::read_to_string(out.join("joints.csv")).expect("reads");
    let rows: Vec<Vec<f64>> = joints
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().expect("number")).collect())
        .collect();
    let marked: usize = rows
        .iter()
        .map(|r| (0..4).filter(|k| r[2 + 4 * k] == 1.0).count())
        .sum();
    assert_eq!(marked as u64, clipped, "every clipped goal is marked");
    // No goal sent moves faster than the servo: 10 rpm = 60°/s, 0.6° per 10-ms cycle.
    for w in rows.windows(2) {
        for k in 0..4 {
            let step = (w[1][1 + 4 * k] - w[0][1 + 4 * k]).abs();
            assert!(step <= 0.6 + 1e-3, "joint {}: {step}° in one cycle", k + 1);
        }
    }
}

#[test]
#[cfg(unix)]
fn ctrl_c_stops_a_bus_run_with_the_torque_off_and_the_data_kept() {
    let bus = caudal_runtime::virtual_bus::VirtualBus::spawn(vec![1, 2, 3, 4], Default::default())
        .expect("virtual bus");
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let child = caudal()
        .args([
            "run",
            "robots/tadpole-n3.toml",
            "--robot",
            "dynamixel",
            "--port",
        ])
        .arg(bus.path())
        .args([
            "--duration-s",
            "60",
            "--bus-timeout-ms",
            "500",
            "--json",
            "--out",
        ])
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    // Wait until the servos are on and moving, then interrupt.
    let on = (0..200).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(20));
        bus.servo(1).is_some_and(|s| s.torque_on)
    });
    assert!(on, "the run never turned the torque on");
    std::thread::sleep(std::time::Duration::from_millis(500));
    let pid = child.id().to_string();
    let killed = Command::new("kill")
        .args(["-INT", pid.as_str()])
        .status()
        .expect("kill runs");
    assert!(killed.success());
    let done = child.wait_with_output().expect("exits");
    let j = json(&done);
    assert_eq!(j["interrupted"], true, "{j}");
    let sent = j["commands_sent"].as_u64().expect("count");
    assert!(sent > 10 && sent < 6000, "{j}");
    for id in 1..=4 {
        let s = bus.servo(id).expect("servo");
        assert!(!s.torque_on, "servo {id} still has torque after Ctrl-C");
    }
    // Every cycle's goals are in the telemetry.
    let rows = std::fs::read_to_string(out.join("joints.csv"))
        .expect("joints.csv")
        .lines()
        .count();
    assert_eq!(rows as u64, sent + 1, "header plus one row per cycle");
}

/// The rigid-tail fish (one servo joint that undulates and holds the bias) runs like the
/// tadpole: one goal per cycle to its twin, telemetry `caudal analyze` reads, a forward swim.
#[test]
fn the_rigid_tail_fish_runs_on_its_twin() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("rigid");
    let j = json(
        &caudal()
            .args([
                "run",
                "robots/rigid-tail-fish.toml",
                "--duration-s",
                "4",
                "--json",
                "--out",
            ])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert_eq!(j["commands_sent"], 400, "{j}");
    let header = std::fs::read_to_string(out.join("joints.csv")).expect("reads");
    let first = header.lines().next().unwrap_or_default().to_string();
    assert!(
        first.contains("_1") && !first.contains("_2"),
        "one joint: {first}"
    );
    let a = json(
        &caudal()
            .arg("analyze")
            .arg(&out)
            .arg("--json")
            .output()
            .expect("analyzes"),
    );
    let v = a["speed_m_s"].as_f64().expect("a speed");
    assert!(v > 0.0, "it swims forward: {a}");
}
