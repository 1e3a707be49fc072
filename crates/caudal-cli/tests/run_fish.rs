//! `caudal run` on the five-bar fish (issue 15, items 1, 2 and 7): the stiffness fish's
//! slider moves online, the bistable fish switches mode on a beat boundary, unreachable points
//! are counted and never sent, and the twin's IMU and temperatures are logged.

use std::path::Path;
use std::process::Command;

fn caudal() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_caudal"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    c
}

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// A CSV file as its header and rows of numbers (text cells as NaN).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).expect("reads");
    let mut lines = text.lines();
    let head = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (head, rows)
}

fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {head:?}"))
}

/// A copy of a bundled robot file with `edit` applied to its text, in `dir`.
fn robot_copy(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join("robots").join(name)).expect("robot");
    let p = dir.join(name);
    std::fs::write(&p, edit(text)).expect("writes");
    p
}

#[test]
fn the_stiffness_fish_moves_its_slider_online_within_the_servo_limits() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("fish");
    let j = json(
        &caudal()
            .args([
                "run",
                "robots/stiffness-fish.toml",
                "--duration-s",
                "3",
                "--slider-m",
                "1:0.012",
                "--slider-m",
                "0.5:0.9",
                "--json",
                "--out",
            ])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert_eq!(j["commands_sent"], 300, "{j}");
    assert!(j["commands_clipped"].is_number(), "{j}");
    // The request beyond the slider's range is refused, the run goes on.
    let refused = j["requests_refused"].as_array().expect("list");
    assert_eq!(refused.len(), 1, "{j}");
    assert!(refused[0].as_str().expect("text").contains("0.9"), "{j}");
    // The twin's model follows the slider to its target.
    assert!(
        (j["twin_slider_m"].as_f64().expect("slider") - 0.012).abs() < 1e-12,
        "{j}"
    );
    assert!(j["twin_rebuilds"].as_u64().expect("count") > 1, "{j}");
    assert!(j["realtime_factor"].as_f64().expect("margin") > 0.0, "{j}");

    // Goals stay inside the servos' limits and speed, and the clipped flags are honest.
    let lim = &j["servo_limits_deg"];
    let (head, rows) = csv(&out.join("joints.csv"));
    assert_eq!(rows.len(), 300);
    let step_max = 200.0 * 360.0 / 60.0 * 0.01 + 1e-3; // no-load 200 rpm over one cycle, deg
    for k in 1..=2 {
        let g = col(&head, &format!("command_{k}_deg"));
        let temp = col(&head, &format!("temperature_{k}_c"));
        let lo = lim[k - 1][0].as_f64().unwrap_or(f64::NEG_INFINITY);
        let hi = lim[k - 1][1].as_f64().unwrap_or(f64::INFINITY);
        for w in rows.windows(2) {
            let (a, b) = (w[0][g], w[1][g]);
            assert!(
                b >= lo - 1e-3 && b <= hi + 1e-3,
                "servo {k}: {b}° outside {lo}…{hi}"
            );
            assert!((b - a).abs() <= step_max, "servo {k}: {a}° → {b}°");
            assert!(
                w[1][temp] >= w[0][temp] - 1e-3,
                "servo {k} cools while working"
            );
        }
    }

    // The slider's law: the end point rides the arc d₀ = (d₀ + L_s) − L_s about the pivot,
    // and the twin's spring is K_s = E I / L_s.
    let (head, rows) = csv(&out.join("mechanism.csv"));
    let (x, y) = (col(&head, "end_x_m"), col(&head, "end_y_m"));
    let (ls, tls, ks) = (
        col(&head, "slider_m"),
        col(&head, "twin_slider_m"),
        col(&head, "twin_spring_n_m_rad"),
    );
    let reach = 0.163; // radius_plus_free_length_m of robots/stiffness-fish.toml
    let pivot = 0.02; // mechanism.pivot_offset_m
    let radius = |r: &Vec<f64>| (r[x] - pivot).hypot(r[y]);
    let early = &rows[50];
    let late = rows.last().expect("rows");
    assert!((early[ls] - 0.025).abs() < 1e-9 && (late[ls] - 0.012).abs() < 1e-9);
    for r in [early, late] {
        assert!(
            (radius(r) - (reach - r[ls])).abs() < 2e-3,
            "radius {} at L_s = {}",
            radius(r),
            r[ls]
        );
    }
    let ei = early[ks] * early[tls];
    assert!((late[ks] * late[tls] - ei).abs() < 1e-9 * ei.abs().max(1.0));
    assert!(late[ks] > early[ks], "a shorter spring is stiffer");
    // The slider moves smoothly: its value never jumps.
    for w in rows.windows(2) {
        assert!((w[1][ls] - w[0][ls]).abs() <= 0.02 * 1.5 * 0.01 + 1e-9);
    }

    // The run folder is one caudal analyze reads.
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
fn the_bistable_fish_switches_mode_on_a_beat_boundary() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("bistable");
    let asked = 1.23;
    let j = json(
        &caudal()
            .args([
                "run",
                "robots/bistable-fish.toml",
                "--duration-s",
                "3",
                "--mode",
                &format!("{asked}:monostable"),
                "--bias-deg",
                "2.1:10",
                "--json",
                "--out",
            ])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert_eq!(j["commands_sent"], 300, "{j}");
    assert_eq!(j["mode"], "monostable", "{j}");
    let f = 2.0; // gait.frequency_hz of robots/bistable-fish.toml
                 // The mode switch, then the turning bias, each on the first beat boundary after it.
    let switches = j["switch_times_s"].as_array().expect("list");
    assert_eq!(switches.len(), 2, "{j}");
    for (s, asked) in switches.iter().zip([asked, 2.1]) {
        let ts = s.as_f64().expect("time");
        assert!(
            ts >= asked - 1e-9,
            "switched at {ts} before the request {asked}"
        );
        assert!(
            ts - asked <= 1.0 / f + 0.01,
            "waited longer than a beat: {ts}"
        );
        let beats = ts * f;
        assert!(
            (beats - beats.round()).abs() <= 0.5 * 0.01 * f + 1e-9,
            "{ts} s is not on a beat boundary"
        );
    }
    let ts = switches[0].as_f64().expect("time");
    // The log agrees: bistable before the switch, monostable from it.
    let text = std::fs::read_to_string(out.join("mechanism.csv")).expect("reads");
    for l in text.lines().skip(1) {
        let cells: Vec<&str> = l.split(',').collect();
        let t: f64 = cells[0].parse().expect("time");
        let mode = cells.last().expect("mode");
        let want = if t + 1e-9 < ts {
            "bistable"
        } else {
            "monostable"
        };
        assert_eq!(*mode, want, "t = {t}");
    }
    // The IMU runs at the sensors' default 100 Hz.
    let (head, rows) = csv(&out.join("imu.csv"));
    assert_eq!(head[..3], ["t_s", "yaw_deg", "yaw_rate_deg_s"]);
    assert!(
        (rows.len() as f64 - 300.0).abs() <= 1.0,
        "{} rows",
        rows.len()
    );
    let a = json(
        &caudal()
            .arg("analyze")
            .arg(&out)
            .arg("--json")
            .output()
            .expect("runs"),
    );
    assert!(a["mean_power_w"].is_number(), "{a}");
}

#[test]
fn an_unreachable_point_is_counted_and_never_sent() {
    let dir = tempfile::tempdir().expect("tmp");
    // A slider reaching farther than crank plus coupler near θ₁ = ±27° (d₀ = 188 mm).
    let robot = robot_copy(dir.path(), "stiffness-fish.toml", |t| {
        t.replace(
            "radius_plus_free_length_m = 0.163",
            "radius_plus_free_length_m = 0.213",
        )
    });
    let out = dir.path().join("far");
    let j = json(
        &caudal()
            .arg("run")
            .arg(&robot)
            .args(["--duration-s", "2", "--json", "--out"])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert_eq!(j["commands_sent"], 200, "{j}");
    let unreachable = j["commands_unreachable"].as_u64().expect("count");
    assert!(unreachable > 0, "{j}");
    assert!(
        j["commands_clipped"].as_u64().expect("count") >= 2 * unreachable,
        "{j}"
    );
    // What went out is always a point of the workspace: the log's end point exists.
    let (head, rows) = csv(&out.join("mechanism.csv"));
    let (x, ok) = (col(&head, "end_x_m"), col(&head, "reachable"));
    assert_eq!(
        rows.iter().filter(|r| r[ok] == 0.0).count() as u64,
        unreachable
    );
    assert!(
        rows.iter().all(|r| r[x].is_finite()),
        "a sent goal off the workspace"
    );
}

#[test]
fn the_sensors_table_sets_the_imu_rate_and_refuses_unknown_keys() {
    let dir = tempfile::tempdir().expect("tmp");
    let robot = robot_copy(dir.path(), "tadpole-n3.toml", |t| {
        format!("{t}\n[sensors]\nimu_rate_hz = 25.0\nimu_yaw_noise_deg = 0.0\n")
    });
    let out = dir.path().join("tadpole");
    let j = json(
        &caudal()
            .arg("run")
            .arg(&robot)
            .args(["--duration-s", "2", "--json", "--out"])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert!(j["realtime_factor"].as_f64().expect("margin") > 0.0, "{j}");
    let (head, rows) = csv(&out.join("imu.csv"));
    assert!(
        (rows.len() as f64 - 50.0).abs() <= 1.0,
        "{} rows",
        rows.len()
    );
    let t = col(&head, "t_s");
    for w in rows.windows(2) {
        assert!((w[1][t] - w[0][t] - 0.04).abs() < 1e-3, "IMU interval");
    }
    // Without yaw noise the IMU's yaw is the pose's.
    let (ph, pose) = csv(&out.join("pose.csv"));
    let yaw = col(&head, "yaw_deg");
    let (pt, pyaw) = (col(&ph, "t_s"), col(&ph, "yaw_deg"));
    for r in &rows {
        let p = pose
            .iter()
            .find(|p| (p[pt] - r[t]).abs() < 1e-6)
            .expect("a pose at the IMU's time");
        assert!((p[pyaw] - r[yaw]).abs() < 1e-3);
    }
    let bad = robot_copy(dir.path(), "tadpole-n3.toml", |t| {
        format!("{t}\n[sensors]\nimu_hz = 25.0\n")
    });
    let o = caudal()
        .arg("run")
        .arg(&bad)
        .args(["--duration-s", "1"])
        .output()
        .expect("runs");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("imu_hz"));
}

/// `operator.csv` as its header and text rows (the note, quoted, is the last cell).
fn operator_log(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).expect("reads");
    let mut lines = text.lines();
    let head = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (head, rows)
}

#[test]
fn a_script_stiffens_the_stiffness_fish_and_its_stroke_never_jumps() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("stiffer");
    let script = dir.path().join("actions.txt");
    std::fs::write(
        &script,
        "0.5 stiffness-up\n0.5 stiffness-up\n0.5 stiffness-up\n0.5 stiffness-up\n\
         1.5 frequency-up\n1.5 frequency-up\n1.5 amplitude-up\n1.5 toggle-mode\n",
    )
    .expect("writes");
    let j = json(
        &caudal()
            .args(["run", "robots/stiffness-fish.toml", "--duration-s", "4"])
            .arg("--script")
            .arg(&script)
            .args(["--json", "--out"])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert_eq!(j["operator_actions"], 8, "{j}");
    // A jump of the stroke would need more than the servos' speed: nothing is clipped.
    assert_eq!(j["commands_clipped"], 0, "{j}");

    let (head, ops) = operator_log(&out.join("operator.csv"));
    let (outcome, ls_mm) = (col(&head, "outcome"), col(&head, "free_length_mm"));
    assert_eq!(ops.len(), 8);
    let mut prev = f64::INFINITY;
    for r in &ops[..4] {
        assert_eq!(r[outcome], "applied", "{r:?}");
        let v: f64 = r[ls_mm].parse().expect("L_s");
        assert!(v < prev, "stiffer is a shorter L_s: {v} mm after {prev} mm");
        prev = v;
    }
    assert_eq!(ops[4][outcome], "applied");
    assert_eq!(ops[6][outcome], "applied");
    assert_eq!(ops[7][outcome], "not_applicable", "no spine on this fish");
    let target = prev * 1e-3;

    let (head, rows) = csv(&out.join("mechanism.csv"));
    let (t, ls, ks) = (
        col(&head, "t_s"),
        col(&head, "slider_m"),
        col(&head, "twin_spring_n_m_rad"),
    );
    let (x, y) = (col(&head, "end_x_m"), col(&head, "end_y_m"));
    let first = &rows[0];
    let last = rows.last().expect("rows");
    assert!(target < first[ls], "the script asked for a shorter L_s");
    // The slider only ever shortens, and arrives where the script sent it.
    for w in rows.windows(2) {
        assert!(
            w[1][ls] <= w[0][ls] + 1e-12,
            "slider lengthens at {}",
            w[1][t]
        );
    }
    assert!((last[ls] - target).abs() < 1e-9, "{} m", last[ls]);
    assert!(last[ks] > first[ks], "a shorter spring is stiffer");

    // The end point moves no more per cycle after the changes than the faster, larger
    // stroke on the longer radius explains (a phase jump would be many times that).
    let step = |r: &[Vec<f64>]| {
        r.windows(2)
            .map(|w| (w[1][x] - w[0][x]).hypot(w[1][y] - w[0][y]))
            .fold(0.0, f64::max)
    };
    let split = rows.iter().position(|r| r[t] >= 1.5).expect("1.5 s");
    let before = step(&rows[..split]);
    let after = step(&rows[split - 1..]);
    assert!(after <= 1.6 * before, "steps {before} m then {after} m");
    // The stroke beats at the new frequency: end_y crosses zero every half period.
    let f = ops[5][col(&head_of(&out), "frequency_hz")]
        .parse::<f64>()
        .expect("f");
    let ts: Vec<f64> = rows.iter().map(|r| r[t]).collect();
    let ys: Vec<f64> = rows.iter().map(|r| r[y]).collect();
    let mut cross = Vec::new();
    for k in 1..ts.len() {
        if ts[k] >= 2.5 && ys[k - 1].signum() != ys[k].signum() && ys[k] != 0.0 {
            cross.push(ts[k - 1] + (ts[k] - ts[k - 1]) * ys[k - 1] / (ys[k - 1] - ys[k]));
        }
    }
    assert!(cross.len() >= 4, "{cross:?}");
    let half = (cross[cross.len() - 1] - cross[0]) / (cross.len() - 1) as f64;
    assert!(
        (half * 2.0 * f - 1.0).abs() < 0.03,
        "half period {half} s at {f} Hz"
    );
}

/// The header of a run's `operator.csv`.
fn head_of(out: &Path) -> Vec<String> {
    operator_log(&out.join("operator.csv")).0
}

#[test]
fn a_script_toggles_the_bistable_fish_on_a_beat_boundary() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("toggle");
    let script = dir.path().join("actions.txt");
    let asked = 1.23;
    std::fs::write(
        &script,
        format!("0.2 amplitude-up\n{asked} toggle-mode\n2.9 stiffness-up\n"),
    )
    .expect("writes");
    let j = json(
        &caudal()
            .args(["run", "robots/bistable-fish.toml", "--duration-s", "3"])
            .arg("--script")
            .arg(&script)
            .args(["--json", "--out"])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert_eq!(j["operator_actions"], 3, "{j}");
    assert_eq!(j["mode"], "monostable", "{j}");
    let switches = j["switch_times_s"].as_array().expect("list");
    assert_eq!(switches.len(), 1, "only the toggle changes the path: {j}");
    let ts = switches[0].as_f64().expect("time");
    let f = 2.0; // gait.frequency_hz of robots/bistable-fish.toml
    assert!(ts >= asked - 1e-9 && ts - asked <= 1.0 / f + 0.01, "{ts}");
    let beats = ts * f;
    assert!(
        (beats - beats.round()).abs() <= 0.01 * f,
        "{ts} s off a beat"
    );

    let (head, ops) = operator_log(&out.join("operator.csv"));
    let (outcome, mode) = (col(&head, "outcome"), col(&head, "mode"));
    // The bistable stroke's swing is the snap angle's: amplitude is not the operator's there.
    assert_eq!(ops[0][outcome], "not_applicable", "{:?}", ops[0]);
    assert_eq!(ops[0][mode], "bistable");
    assert_eq!(ops[1][outcome], "applied");
    assert_eq!(ops[1][mode], "monostable");
    assert_eq!(ops[2][outcome], "not_applicable", "no slider on this fish");

    let text = std::fs::read_to_string(out.join("mechanism.csv")).expect("reads");
    for l in text.lines().skip(1) {
        let cells: Vec<&str> = l.split(',').collect();
        let t: f64 = cells[0].parse().expect("time");
        let want = if t + 1e-9 < ts {
            "bistable"
        } else {
            "monostable"
        };
        assert_eq!(*cells.last().expect("mode"), want, "t = {t}");
    }
}

/// The stiffness fish on a virtual Dynamixel bus: its two five-bar servos get one goal each
/// per cycle in one sync write, answer every sync read, and their measured angles follow
/// the goals (the virtual servo's first-order lag).
#[test]
fn the_stiffness_fish_drives_its_two_servos_on_a_virtual_bus() {
    let bus = caudal_runtime::virtual_bus::VirtualBus::spawn(vec![1, 2], Default::default())
        .expect("virtual bus");
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("fish-bus");
    let j = json(
        &caudal()
            .args([
                "run",
                "robots/stiffness-fish.toml",
                "--robot",
                "dynamixel",
                "--port",
            ])
            .arg(bus.path())
            .args([
                "--duration-s",
                "2",
                "--bus-timeout-ms",
                "500",
                "--json",
                "--out",
            ])
            .arg(&out)
            .output()
            .expect("runs"),
    );
    assert_eq!(j["commands_sent"], 200, "{j}");
    assert_eq!(j["commands_unreachable"], 0, "{j}");
    let stats = bus.stop();
    assert!(stats.packets_received >= 400, "{stats:?}");
    assert!(stats.packets_answered >= 400, "{stats:?}");
    assert_eq!(stats.bad_packets, 0, "{stats:?}");
    let (head, rows) = csv(&out.join("joints.csv"));
    for k in [1, 2] {
        let (c, m) = (
            col(&head, &format!("command_{k}_deg")),
            col(&head, &format!("measured_{k}_deg")),
        );
        // After the first half second the servo tracks its goal within the lag of a
        // 2 Hz stroke.
        let worst = rows[50..]
            .iter()
            .map(|r| (r[c] - r[m]).abs())
            .fold(0.0, f64::max);
        let swing = rows.iter().map(|r| r[c]).fold(f64::MIN, f64::max)
            - rows.iter().map(|r| r[c]).fold(f64::MAX, f64::min);
        assert!(swing > 10.0, "servo {k} swings: {swing}°");
        assert!(
            worst < 0.5 * swing,
            "servo {k} follows: worst {worst}° of {swing}°"
        );
    }
}
