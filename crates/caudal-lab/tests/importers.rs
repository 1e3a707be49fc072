//! Importers and writers of caudal-lab: real-layout samples, round trips, format detection,
//! malformed input (line and column of the error), and regressions found by fuzzing.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use caudal_lab::detect::{parse_recording, read_recording, sniff, Format};
use caudal_lab::loadcell::{parse_loadcell, read_loadcell, write_loadcell, STANDARD_GRAVITY};
use caudal_lab::motive::{
    parse_motive, parse_motive_with, read_motive, write_motive, EulerOrder, LengthUnit,
    MotiveWriteOptions, RotationType, UpAxis,
};
use caudal_lab::power::{parse_power, read_power, write_power};
use caudal_lab::track::{parse_track, read_track, write_track};
use caudal_lab::{ForceLog, LabError, MotionTake, MotorChannel, PointTrack, PoseTrack, Recording};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("data")
        .join(name)
}

/// The (line, column) of a format error; panics on any other result.
#[track_caller]
fn at<T: std::fmt::Debug>(r: Result<T, LabError>) -> (usize, usize) {
    match r {
        Err(LabError::Format { line, column, .. }) => (line, column),
        other => panic!("expected a format error, got {other:?}"),
    }
}

/// The message of a format error.
#[track_caller]
fn message<T: std::fmt::Debug>(r: Result<T, LabError>) -> String {
    match r {
        Err(LabError::Format { message, .. }) => message,
        other => panic!("expected a format error, got {other:?}"),
    }
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

/// Same length, NaN in the same places, finite values within `tol` (absolute).
#[track_caller]
fn same(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.is_nan(), y.is_nan(), "{what}[{k}]: {x} vs {y}");
        if !x.is_nan() {
            assert!((x - y).abs() <= tol, "{what}[{k}]: {x} vs {y}");
        }
    }
}

#[track_caller]
fn same_angles(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.is_nan(), y.is_nan(), "{what}[{k}]: {x} vs {y}");
        if !x.is_nan() {
            assert!(angle_diff(*x, *y) <= tol, "{what}[{k}]: {x} vs {y}");
            assert!(*y > -PI && *y <= PI, "{what}[{k}] = {y} outside (−π, π]");
        }
    }
}

// ---------------------------------------------------------------------------------------
// Motive: real-layout samples
// ---------------------------------------------------------------------------------------

#[test]
fn motive_v123_quaternion_sample_gives_si_planar_values() {
    let take = read_motive(&data("motive_v123_quaternion_mm.csv")).unwrap();
    assert_eq!(take.frame_rate_hz, 120.0);
    assert_eq!(take.bodies.len(), 1);
    let head = &take.bodies[0];
    assert_eq!(head.name, "head");
    assert_eq!(head.t, vec![0.0, 0.008333, 0.016667, 0.025]);
    // X = 1000 mm, Z = −500 mm, Y up: x = X, y = −Z.
    assert!((head.x[0] - 1.0).abs() < 1e-12);
    assert!((head.y[0] - 0.5).abs() < 1e-12);
    // 30° about +Y (quaternion to 6 decimals).
    assert!(
        (head.yaw[0] - 30f64.to_radians()).abs() < 1e-5,
        "{}",
        head.yaw[0]
    );
    // Frame 602 is dropped: NaN everywhere, time kept.
    assert!(head.x[2].is_nan() && head.y[2].is_nan() && head.yaw[2].is_nan());
    assert!((head.x[3] - 1.025980762).abs() < 1e-12);

    let names: Vec<&str> = take.markers.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(
        names,
        ["head:Marker1 (constraint)", "head:Marker1", "fin_tip"]
    );
    let fin = &take.markers[2];
    assert!((fin.x[0] + 0.25).abs() < 1e-12 && (fin.y[0] + 0.32).abs() < 1e-12);
    assert!(fin.x[3].is_nan() && fin.y[3].is_nan());
    assert_eq!(fin.t, head.t);
    let physical = &take.markers[1];
    assert!(physical.x[2].is_nan());
    // The solved constraint is never dropped.
    assert!(take.markers[0].x.iter().all(|x| x.is_finite()));
}

#[test]
fn yaw_is_the_heading_of_motion_along_the_body_x_axis() {
    // In the sample the head moves 10 mm per frame along its own local x axis (Y up).
    let take = read_motive(&data("motive_v123_quaternion_mm.csv")).unwrap();
    let b = &take.bodies[0];
    let (dx, dy) = (b.x[1] - b.x[0], b.y[1] - b.y[0]);
    assert!((dy.atan2(dx) - b.yaw[0]).abs() < 1e-5);

    // And for every heading, with quaternion and Euler exports, in a Y-up frame written by
    // hand: position advances along R·e_x.
    for deg in [-170.0, -90.0, -30.0, 0.0, 45.0, 120.0, 179.0] {
        let h: f64 = f64::to_radians(deg) / 2.0;
        let dir = (f64::to_radians(deg).cos(), -f64::to_radians(deg).sin()); // (X, Z)
        let mut text = String::from(
            "Format Version,1.23,Export Frame Rate,100,Rotation Type,Quaternion,Length Units,Meters\n\n\
             ,Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body\n\
             ,Name,b,b,b,b,b,b,b\n\
             ,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position\n\
             Frame,Time (Seconds),X,Y,Z,W,X,Y,Z\n",
        );
        for k in 0..2 {
            let s = 0.1 * k as f64;
            text.push_str(&format!(
                "{k},{},0,{},0,{},{},0.2,{}\n",
                k as f64 * 0.01,
                h.sin(),
                h.cos(),
                1.0 + s * dir.0,
                -2.0 + s * dir.1
            ));
        }
        let b = &parse_motive(&text).unwrap().bodies[0];
        let heading = (b.y[1] - b.y[0]).atan2(b.x[1] - b.x[0]);
        assert!(
            angle_diff(heading, b.yaw[0]) < 1e-9,
            "{deg}: {heading} vs {}",
            b.yaw[0]
        );
        assert!(angle_diff(b.yaw[0], f64::to_radians(deg)) < 1e-9);
    }
}

#[test]
fn motive_v124_euler_sample_with_timecode_and_parent_rows() {
    let take = read_motive(&data("motive_v124_euler_cm.csv")).unwrap();
    assert_eq!(take.frame_rate_hz, 100.0);
    let robot = &take.bodies[0];
    assert_eq!(robot.name, "robot");
    assert!((robot.x[0] - 1.5).abs() < 1e-12 && (robot.y[0] - 0.75).abs() < 1e-12);
    // Rx(2°)·Ry(−45°)·Rz(3°): the heading of the local x axis, worked out independently.
    assert!(
        (robot.yaw[0] - -0.7863859019165099).abs() < 1e-12,
        "{}",
        robot.yaw[0]
    );
    // Small pitch and roll barely move it from −45°.
    assert!((robot.yaw[0].to_degrees() + 45.0).abs() < 0.1);
    assert!(robot.x[1].is_nan() && robot.yaw[1].is_nan());
    let m = &take.markers[0];
    assert_eq!(m.name, "Unlabeled 1042");
    assert!((m.x[0] - 0.125).abs() < 1e-12 && (m.y[0] - 0.2).abs() < 1e-12);
    assert!(m.x[2].is_nan());
}

#[test]
fn motive_z_up_can_be_forced() {
    let text = std::fs::read_to_string(data("motive_v124_euler_cm.csv")).unwrap();
    let take = parse_motive_with(&text, Some(UpAxis::Z)).unwrap();
    // x = X, y = Y.
    assert!((take.bodies[0].y[0] - 0.04).abs() < 1e-12);
    assert!((take.markers[0].y[0] - 0.031).abs() < 1e-12);
}

// ---------------------------------------------------------------------------------------
// Round trips
// ---------------------------------------------------------------------------------------

fn synthetic_take() -> MotionTake {
    let n = 60;
    let t: Vec<f64> = (0..n).map(|k| k as f64 / 120.0).collect();
    let mut a = PoseTrack {
        name: "head".into(),
        t: t.clone(),
        ..Default::default()
    };
    let mut b = PoseTrack {
        name: "tail, \"rear\" body".into(),
        t: t.clone(),
        ..Default::default()
    };
    let mut fin = PointTrack {
        name: "fin_tip".into(),
        t: t.clone(),
        ..Default::default()
    };
    let mut loose = PointTrack {
        name: "Unlabeled 1000".into(),
        t: t.clone(),
        ..Default::default()
    };
    for k in 0..n {
        let s = k as f64;
        a.x.push(0.3 + 0.01 * s);
        a.y.push(-1.2 + 0.004 * s);
        // Sweeps through the whole range, including near ±π.
        a.yaw
            .push(-PI + 0.001 + (2.0 * PI - 0.002) * s / (n - 1) as f64);
        b.x.push(-0.5 * (0.1 * s).sin());
        b.y.push(2.0 + (0.1 * s).cos());
        b.yaw.push(if k == 7 { PI } else { (0.3 * s).sin() * 2.5 });
        fin.x.push(0.31 + 0.01 * s + 0.02 * (s).sin());
        fin.y.push(-1.25 + 0.004 * s);
        loose.x.push(1e-4 * s);
        loose.y.push(-3.0);
    }
    // Gaps: whole samples, and single coordinates.
    for k in [3, 4, 5, 40] {
        a.x[k] = f64::NAN;
        a.y[k] = f64::NAN;
        a.yaw[k] = f64::NAN;
    }
    b.yaw[10] = f64::NAN;
    b.x[11] = f64::NAN;
    b.y[12] = f64::NAN;
    fin.x[20] = f64::NAN;
    fin.y[20] = f64::NAN;
    loose.y[0] = f64::NAN;
    MotionTake {
        frame_rate_hz: 120.0,
        bodies: vec![a, b],
        markers: vec![fin, loose],
    }
}

fn assert_takes_match(a: &MotionTake, b: &MotionTake, tol: f64) {
    assert_eq!(a.frame_rate_hz, b.frame_rate_hz);
    assert_eq!(a.bodies.len(), b.bodies.len());
    assert_eq!(a.markers.len(), b.markers.len());
    for (x, y) in a.bodies.iter().zip(&b.bodies) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.t, y.t);
        same(&x.x, &y.x, tol, &format!("{} x", x.name));
        same(&x.y, &y.y, tol, &format!("{} y", x.name));
        same_angles(&x.yaw, &y.yaw, 1e-12, &format!("{} yaw", x.name));
    }
    for (x, y) in a.markers.iter().zip(&b.markers) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.t, y.t);
        same(&x.x, &y.x, tol, &format!("{} x", x.name));
        same(&x.y, &y.y, tol, &format!("{} y", x.name));
    }
}

#[test]
fn motive_round_trips_for_every_option() {
    let take = synthetic_take();
    let mut rotations = vec![RotationType::Quaternion];
    rotations.extend(EulerOrder::ALL.map(RotationType::Euler));
    for rotation in rotations {
        for length_unit in LengthUnit::ALL {
            for up_axis in [UpAxis::Y, UpAxis::Z] {
                let opts = MotiveWriteOptions {
                    rotation,
                    length_unit,
                    up_axis,
                    take_name: "round, trip".into(),
                    height_m: 0.25,
                };
                let text = write_motive(&take, &opts);
                let back = parse_motive(&text)
                    .unwrap_or_else(|e| panic!("{opts:?}: {e}\n{}", &text[..400]));
                assert_takes_match(&take, &back, 1e-12);
                assert_eq!(sniff(&text), Some(Format::Motive));
            }
        }
    }
}

#[test]
fn motive_writer_uses_the_real_layout() {
    let take = synthetic_take();
    let opts = MotiveWriteOptions {
        height_m: 0.25,
        ..MotiveWriteOptions::default()
    };
    let text = write_motive(&take, &opts);
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("Format Version,1.23,Take Name,synthetic,"));
    for key in [
        "Capture Frame Rate,120.000000",
        "Export Frame Rate,120.000000",
        "Total Exported Frames,60",
        "Rotation Type,Quaternion",
        "Length Units,Millimeters",
        "Coordinate Space,Global",
    ] {
        assert!(lines[0].contains(key), "{key}");
    }
    assert_eq!(lines[1], "");
    assert!(lines[2].starts_with(",Type,Rigid Body,"));
    assert!(lines[3].starts_with(",Name,head,"));
    assert!(lines[4].starts_with(",ID,1,"));
    assert!(
        lines[5].starts_with(",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,")
    );
    assert!(lines[6].starts_with("Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,"));
    let width = lines[6].split(',').count();
    // 2 + 2 bodies × 7 + 2 markers × 3.
    assert_eq!(width, 22);
    for l in &lines[2..6] {
        // The quoted body name holds a comma: count fields after unquoting.
        let unquoted = l.replace("\"tail, \"\"rear\"\" body\"", "tail");
        assert_eq!(unquoted.split(',').count(), width, "{l}");
    }
    assert_eq!(lines.len(), 7 + 60);
    // Row 0: quaternion of the head, then X, Y (height in mm), Z = −y.
    let row: Vec<&str> = lines[7].split(',').collect();
    assert_eq!(row[0], "0");
    assert_eq!(row[1], "0");
    assert_eq!((row[2], row[4]), ("0", "0"));
    let (qy, qw): (f64, f64) = (row[3].parse().unwrap(), row[5].parse().unwrap());
    assert!((2.0 * qy.atan2(qw) - take.bodies[0].yaw[0]).abs() < 1e-12);
    assert_eq!(row[6], "300");
    assert_eq!(row[7], "250");
    assert_eq!(row[8], "1200");
    // A dropped sample: empty cells.
    let row: Vec<&str> = lines[7 + 3].split(',').collect();
    assert!(row[2..9].iter().all(|c| c.is_empty()));
}

#[test]
fn motive_round_trip_of_an_empty_take_and_shorter_tracks() {
    let empty = MotionTake {
        frame_rate_hz: 240.0,
        ..Default::default()
    };
    let back = parse_motive(&write_motive(&empty, &MotiveWriteOptions::default())).unwrap();
    assert_eq!(back, empty);

    // A track shorter than the time base is padded with gaps.
    let mut take = synthetic_take();
    take.markers[1].t.truncate(10);
    take.markers[1].x.truncate(10);
    take.markers[1].y.truncate(5);
    let back = parse_motive(&write_motive(&take, &MotiveWriteOptions::default())).unwrap();
    let m = &back.markers[1];
    assert_eq!(m.t.len(), 60);
    assert!(m.x[9].is_finite() && m.x[10].is_nan());
    assert!(m.y[4].is_nan() || m.y[4].is_finite());
    assert!(m.y[5].is_nan());
}

#[test]
fn track_round_trip() {
    let track = &synthetic_take().bodies[1];
    let text = write_track(track);
    assert!(text.starts_with("# name = tail, \"rear\" body\nt_s,x_m,y_m,yaw_deg\n"));
    let back = parse_track(&text).unwrap();
    assert_eq!(back.name, track.name);
    assert_eq!(back.t, track.t);
    same(&back.x, &track.x, 0.0, "x");
    same(&back.y, &track.y, 0.0, "y");
    same_angles(&back.yaw, &track.yaw, 1e-14, "yaw");
    assert_eq!(sniff(&text), Some(Format::Track));
}

#[test]
fn track_sample_in_mm_and_degrees() {
    let t = read_track(&data("track_mm_deg.csv")).unwrap();
    assert_eq!(t.name, "head");
    assert_eq!(t.t, vec![0.0, 0.01, 0.02, 0.03]);
    assert!((t.x[0] - 1.0).abs() < 1e-15 && (t.y[0] - 0.5).abs() < 1e-15);
    assert!((t.yaw[0] - PI / 6.0).abs() < 1e-15);
    assert!(t.x[2].is_nan() && t.y[2].is_nan() && t.yaw[2].is_nan());
}

#[test]
fn track_accepts_the_documented_names() {
    for (h, scale, yaw_scale) in [
        ("t_s,x_m,y_m,yaw_deg", 1.0, PI / 180.0),
        ("time_s,x_mm,y_mm,yaw_rad", 1e-3, 1.0),
        ("T , Y_M , X_M , YAW_DEG", 1.0, PI / 180.0),
    ] {
        let t = parse_track(&format!("{h}\n1,2,3,4\n")).unwrap();
        assert_eq!(t.name, "robot");
        assert_eq!(t.t, vec![1.0]);
        if h.starts_with("T ,") {
            assert_eq!((t.x[0], t.y[0]), (3.0, 2.0));
        } else {
            assert!((t.x[0] - 2.0 * scale).abs() < 1e-15);
        }
        assert!((t.yaw[0] - 4.0 * yaw_scale).abs() < 1e-15 || yaw_scale == 1.0);
    }
    // Yaw outside (−π, π] is wrapped.
    let t = parse_track("t_s,x_m,y_m,yaw_deg\n0,0,0,270\n1,0,0,-180\n").unwrap();
    assert!((t.yaw[0] + PI / 2.0).abs() < 1e-12);
    assert!((t.yaw[1] - PI).abs() < 1e-12);
}

#[test]
fn loadcell_round_trip_and_sample() {
    let log = ForceLog {
        t: (0..100).map(|k| k as f64 * 1e-3).collect(),
        force_n: (0..100)
            .map(|k| {
                if k % 17 == 3 {
                    f64::NAN
                } else {
                    (k as f64 * 0.1).sin() * 0.4
                }
            })
            .collect(),
        lever_ratio: 2.5,
    };
    let text = write_loadcell(&log);
    assert!(text.starts_with("# lever_ratio = 2.5\nt_s,force_n\n"));
    let back = parse_loadcell(&text, None).unwrap();
    assert_eq!(back.t, log.t);
    same(&back.force_n, &log.force_n, 0.0, "force");
    assert_eq!(back.lever_ratio, 2.5);
    assert_eq!(sniff(&text), Some(Format::LoadCell));

    let s = read_loadcell(&data("loadcell_kgf.csv"), None).unwrap();
    assert_eq!(s.lever_ratio, 2.5);
    assert!((s.force_n[0] - 0.01 * STANDARD_GRAVITY).abs() < 1e-15);
    assert!(s.force_n[2].is_nan());
    assert!((s.thrust_n()[0] - 2.5 * 0.01 * STANDARD_GRAVITY).abs() < 1e-15);
    // The argument overrides the file.
    let s = read_loadcell(&data("loadcell_kgf.csv"), Some(4.0)).unwrap();
    assert_eq!(s.lever_ratio, 4.0);
}

#[test]
fn power_round_trip_and_shared_supply_sample() {
    let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.02).collect();
    let motor = |name: &str, v0: f64| MotorChannel {
        name: name.into(),
        voltage_v: t.iter().map(|t| v0 - 0.1 * t).collect(),
        current_a: t
            .iter()
            .enumerate()
            .map(|(k, t)| {
                if k == 9 {
                    f64::NAN
                } else {
                    0.5 + 0.3 * (4.0 * t).sin()
                }
            })
            .collect(),
    };
    let log = caudal_lab::data::PowerLog {
        t: t.clone(),
        motors: vec![motor("1", 7.4), motor("2", 7.3), motor("tail", 5.0)],
    };
    let text = write_power(&log);
    assert!(text.starts_with(
        "t_s,voltage_1_v,current_1_a,voltage_2_v,current_2_a,voltage_tail_v,current_tail_a\n"
    ));
    let back = parse_power(&text).unwrap();
    assert_eq!(back.t, log.t);
    assert_eq!(back.motors.len(), 3);
    for (a, b) in back.motors.iter().zip(&log.motors) {
        assert_eq!(a.name, b.name);
        same(&a.voltage_v, &b.voltage_v, 0.0, "voltage");
        same(&a.current_a, &b.current_a, 0.0, "current");
    }
    assert_eq!(sniff(&text), Some(Format::Power));

    let s = read_power(&data("power_shared.csv")).unwrap();
    let names: Vec<&str> = s.motors.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["1", "2"]);
    assert_eq!(s.motors[0].voltage_v, vec![7.40, 7.38, 7.39]);
    assert_eq!(s.motors[1].voltage_v, s.motors[0].voltage_v);
    assert!(s.motors[1].current_a[1].is_nan());
    let p = s.total_power_w();
    assert!((p[0] - 7.4 * 1.4).abs() < 1e-12);
    assert!(p[1].is_nan());
}

// ---------------------------------------------------------------------------------------
// Detection
// ---------------------------------------------------------------------------------------

#[test]
fn sniff_recognises_each_sample_and_refuses_junk() {
    for (file, format) in [
        ("motive_v123_quaternion_mm.csv", Format::Motive),
        ("motive_v124_euler_cm.csv", Format::Motive),
        ("track_mm_deg.csv", Format::Track),
        ("loadcell_kgf.csv", Format::LoadCell),
        ("power_shared.csv", Format::Power),
    ] {
        let text = std::fs::read_to_string(data(file)).unwrap();
        assert_eq!(sniff(&text), Some(format), "{file}");
        let (f, rec) = read_recording(&data(file), None).unwrap();
        assert_eq!(f, format);
        assert_eq!(f.name(), format.to_string());
        match (format, rec) {
            (Format::Motive, Recording::Motion(m)) => assert!(!m.bodies.is_empty()),
            (Format::Track, Recording::Motion(m)) => {
                assert_eq!(m.bodies.len(), 1);
                assert!((m.frame_rate_hz - 100.0).abs() < 1e-9);
            }
            (Format::LoadCell, Recording::Force(f)) => assert_eq!(f.lever_ratio, 2.5),
            (Format::Power, Recording::Power(p)) => assert_eq!(p.motors.len(), 2),
            (f, r) => panic!("{f:?} gave {r:?}"),
        }
    }
    for junk in [
        "",
        "\n\n",
        "hello, world\n",
        "{\"t_s\": [0, 1]}",
        "a,b,c\n1,2,3\n",
        "t_s,x,y\n",
        "# only a comment\n",
        "\u{0}\u{1}\u{2}binary",
        "x_m,y_m\n1,2\n",
        "Format Versio,1.23\n",
    ] {
        assert_eq!(sniff(junk), None, "{junk:?}");
        match parse_recording(junk, None) {
            Err(LabError::Unrecognised { message, .. }) => {
                for name in ["motive", "track", "loadcell", "power"] {
                    assert!(message.contains(name), "{message}");
                }
            }
            other => panic!("{junk:?}: {other:?}"),
        }
    }
}

#[test]
fn read_recording_names_the_file() {
    let dir = std::env::temp_dir().join(format!("caudal-lab-importers-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let junk = dir.join("junk.csv");
    std::fs::write(&junk, "nothing to see\n").unwrap();
    match read_recording(&junk, None) {
        Err(e @ LabError::Unrecognised { .. }) => {
            assert!(e.to_string().contains("junk.csv"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    let bad = dir.join("bad_track.csv");
    std::fs::write(&bad, "t_s,x_m,y_m,yaw_deg\n0,1,2,x\n").unwrap();
    match read_recording(&bad, None) {
        Err(e @ LabError::Format { .. }) => {
            assert!(
                e.to_string().contains("bad_track.csv: line 2, column 4"),
                "{e}"
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        read_track(&dir.join("missing.csv")),
        Err(LabError::Read { .. })
    ));
    // Bytes that are not UTF-8 in a name do not stop the numbers being read.
    let latin = dir.join("latin1.csv");
    std::fs::write(
        &latin,
        b"# name = K\xf6rper\nt_s,x_m,y_m,yaw_deg\n0,1,2,3\n",
    )
    .unwrap();
    let t = read_track(&latin).unwrap();
    assert_eq!(t.name, "K\u{fffd}rper");
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------
// Malformed input: the line and column at fault
// ---------------------------------------------------------------------------------------

/// A small valid Motive export (line 8 is the first data row).
fn small_motive() -> String {
    let take = MotionTake {
        frame_rate_hz: 100.0,
        bodies: vec![PoseTrack {
            name: "b".into(),
            t: vec![0.0, 0.01, 0.02],
            x: vec![1.0, 1.1, 1.2],
            y: vec![0.0, 0.1, 0.2],
            yaw: vec![0.0, 0.1, 0.2],
        }],
        markers: vec![PointTrack {
            name: "m".into(),
            t: vec![0.0, 0.01, 0.02],
            x: vec![0.0; 3],
            y: vec![0.0; 3],
        }],
    };
    let text = write_motive(&take, &MotiveWriteOptions::default());
    assert!(parse_motive(&text).is_ok());
    text
}

fn replace_line(text: &str, line: usize, new: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(k, l)| {
            if k + 1 == line {
                new.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn line_of(text: &str, line: usize) -> String {
    text.lines().nth(line - 1).unwrap().to_string()
}

#[test]
fn motive_malformed_inputs_name_line_and_column() {
    let good = small_motive();
    let row = line_of(&good, 8); // 0,0,q0,q1,q2,q3,X,Y,Z,mX,mY,mZ
    let cells: Vec<&str> = row.split(',').collect();
    assert_eq!(cells.len(), 12);

    // Wrong column count: a field missing at the end.
    let short = cells[..11].join(",");
    assert_eq!(at(parse_motive(&replace_line(&good, 8, &short))), (8, 12));
    // An extra non-empty field.
    let long = format!("{row},5");
    assert_eq!(at(parse_motive(&replace_line(&good, 9, &long))), (9, 13));
    // ... but extra empty fields (spreadsheet padding) are fine.
    assert!(parse_motive(&replace_line(&good, 8, &format!("{row},,"))).is_ok());

    // Text in a numeric cell (Position X of the body, column 7).
    let mut c = cells.clone();
    c[6] = "12.5mm";
    let e = parse_motive(&replace_line(&good, 8, &c.join(",")));
    assert!(message(parse_motive(&replace_line(&good, 8, &c.join(",")))).contains("12.5mm"));
    assert_eq!(at(e), (8, 7));
    // Infinite values are refused too; in an ignored-but-typed column as well.
    c[6] = "inf";
    assert_eq!(
        at(parse_motive(&replace_line(&good, 8, &c.join(",")))),
        (8, 7)
    );
    // Empty time.
    let mut c = cells.clone();
    c[1] = "";
    assert_eq!(
        at(parse_motive(&replace_line(&good, 8, &c.join(",")))),
        (8, 2)
    );
    // Time going backwards.
    let mut c: Vec<String> = line_of(&good, 10).split(',').map(String::from).collect();
    c[1] = "0.005".into();
    assert_eq!(
        at(parse_motive(&replace_line(&good, 10, &c.join(",")))),
        (10, 2)
    );

    // Truncated header: the file ends after the Name row.
    let truncated: String = good.lines().take(4).map(|l| format!("{l}\n")).collect();
    let r = parse_motive(&truncated);
    assert!(message(parse_motive(&truncated)).contains("Frame,Time"));
    assert_eq!(at(r), (5, 0));
    // Only line 1.
    assert_eq!(
        at(parse_motive(&format!("{}\n", line_of(&good, 1)))),
        (2, 0)
    );

    // A header row shorter than the column row.
    let type_row = line_of(&good, 3);
    let cut = type_row.rsplit_once(',').unwrap().0;
    assert_eq!(at(parse_motive(&replace_line(&good, 3, cut))), (3, 12));

    // No Length Units; a bad Rotation Type (value in field 22).
    let meta = line_of(&good, 1);
    let no_units = meta.replace("Length Units,Millimeters,", "");
    assert_eq!(at(parse_motive(&replace_line(&good, 1, &no_units))), (1, 0));
    let fields: Vec<&str> = meta.split(',').collect();
    let rot = fields.iter().position(|f| *f == "Quaternion").unwrap();
    let bad_rot = meta.replace("Quaternion", "Matrix");
    assert_eq!(
        at(parse_motive(&replace_line(&good, 1, &bad_rot))),
        (1, rot + 1)
    );
    // Euler type with quaternion columns: the W column (field 6) is refused.
    let euler = meta.replace("Quaternion", "XYZ");
    assert_eq!(at(parse_motive(&replace_line(&good, 1, &euler))), (7, 6));

    // A rigid body without a Position Z column (reported at its first column).
    let kinds =
        ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Size,Position,Position,Position";
    assert_eq!(
        line_of(&good, 6).split(',').count(),
        kinds.split(',').count()
    );
    assert_eq!(at(parse_motive(&replace_line(&good, 6, kinds))), (7, 3));
    // A Position column whose axis is not X, Y or Z (the marker's last).
    let axes = line_of(&good, 7).replacen(",X,Y,Z,X,Y,Z", ",X,Y,Z,X,Y,Q", 1);
    assert_eq!(at(parse_motive(&replace_line(&good, 7, &axes))), (7, 12));

    // A line that is neither a header row nor the column row.
    assert_eq!(
        at(parse_motive(&replace_line(&good, 5, "Type,oops"))),
        (5, 1)
    );
    // A second Type row.
    let doubled = replace_line(&good, 2, &line_of(&good, 3));
    assert_eq!(at(parse_motive(&doubled)), (3, 2));
    // An unclosed quote.
    assert_eq!(
        at(parse_motive(&replace_line(&good, 4, ",Name,\"b,b,b"))),
        (4, 3)
    );
    // A zero quaternion.
    let mut c = cells.clone();
    c[2..6].copy_from_slice(&["0", "0", "0", "0"]);
    assert_eq!(
        at(parse_motive(&replace_line(&good, 8, &c.join(",")))),
        (8, 3)
    );
    // Not a Motive file at all.
    assert_eq!(at(parse_motive("t_s,x_m\n")), (1, 1));
    assert_eq!(at(parse_motive("")), (1, 0));
}

#[test]
fn csv_malformed_inputs_name_line_and_column() {
    // Track: text in a numeric cell, wrong column count, missing header.
    let t = "# c\nt_s,x_m,y_m,yaw_deg\n0,1,2,3\n1,1,abc,3\n";
    assert_eq!(at(parse_track(t)), (4, 3));
    assert!(message(parse_track(t)).contains("abc"));
    assert_eq!(at(parse_track("t_s,x_m,y_m,yaw_deg\n0,1,2\n")), (2, 4));
    assert_eq!(at(parse_track("t_s,x_m,y_m,yaw_deg\n0,1,2,3,4\n")), (2, 5));
    assert_eq!(at(parse_track("")), (1, 0));
    assert_eq!(
        at(parse_track("t_s,x_m,y_m,yaw_deg\n1,0,0,0\n1,0,0,0\n")),
        (3, 1)
    );
    assert_eq!(at(parse_track("t_s,x_m,y_m,yaw_deg\n,0,0,0\n")), (2, 1));
    assert_eq!(at(parse_track("t_s,x_m,y_m,yaw_deg\n0,NaNa,0,0\n")), (2, 2));
    // "NaN" text is a dropped sample.
    let ok = parse_track("t_s,x_m,y_m,yaw_deg\n0,NaN,nan,-NAN\n").unwrap();
    assert!(ok.x[0].is_nan() && ok.y[0].is_nan() && ok.yaw[0].is_nan());

    // Load cell: missing lever ratio names lever_ratio at the header line.
    let r = parse_loadcell("# rig B\n\nt_s,force_n\n0,1\n", None);
    assert!(message(parse_loadcell("# rig B\n\nt_s,force_n\n0,1\n", None)).contains("lever_ratio"));
    assert_eq!(at(r), (3, 0));
    assert_eq!(
        at(parse_loadcell("# lever_ratio = two\nt_s,force_n\n", None)),
        (1, 0)
    );
    assert_eq!(
        at(parse_loadcell(
            "# lever_ratio = 2\n# lever_ratio = 2\nt_s,force_n\n",
            None
        )),
        (2, 0)
    );
    assert_eq!(
        at(parse_loadcell("t_s,force_n,temp_c\n", Some(1.0))),
        (1, 3)
    );
    assert_eq!(
        at(parse_loadcell("t_s,force_n\n0,1\n1,1;2\n", Some(1.0))),
        (3, 2)
    );
    assert!(matches!(
        parse_loadcell("t_s,force_n\n", Some(f64::NAN)),
        Err(LabError::Invalid { .. })
    ));

    // Power.
    assert_eq!(
        at(parse_power(
            "t_s,voltage_1_v,current_1_a\n0,7.4,0.5\n1,7.4,lots\n"
        )),
        (3, 3)
    );
    assert_eq!(
        at(parse_power("t_s,voltage_1_v,current_1_a\n0,7.4\n")),
        (2, 3)
    );
    assert_eq!(at(parse_power("t_s,voltage_1_v,current_1_a,rpm\n")), (1, 4));
    assert_eq!(
        at(parse_power("t_s,current_1_a,current_1_a,voltage_v\n")),
        (1, 3)
    );
}

/// Hazards designed out (docs/fuzzing.md): huge numbers, near-coincident time stamps and
/// huge angles are read without overflow, and what is read writes back readably.
#[test]
fn extreme_values_stay_finite_and_round_trip() {
    let text = "Format Version,1.23,Export Frame Rate,0,Rotation Type,XYZ,Length Units,Meters\n\n\
                ,Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body\n\
                ,Name,b,b,b,b,b,b\n\
                ,,Rotation,Rotation,Rotation,Position,Position,Position\n\
                Frame,Time (Seconds),X,Y,Z,X,Y,Z\n\
                0,0,1e300,-1e300,1e-300,999.5,0,-999.5\n\
                1,1e-320,0,0,0,0,0,0\n";
    // Positions beyond the physical range (1 km) are refused with line and column.
    let far = text.replace("999.5,0,-999.5", "1e308,0,-1e308");
    assert!(matches!(
        parse_motive(&far),
        Err(caudal_lab::LabError::Format {
            line: 7,
            column: 6,
            ..
        })
    ));
    let take = parse_motive(text).unwrap();
    // Two stamps 1e-320 s apart would give an infinite rate: unknown instead.
    assert_eq!(take.frame_rate_hz, 0.0);
    let b = &take.bodies[0];
    assert_eq!((b.x[0], b.y[0]), (999.5, 999.5));
    assert!(b.yaw[0].is_nan() || (b.yaw[0] > -PI && b.yaw[0] <= PI));
    let opts = MotiveWriteOptions {
        length_unit: LengthUnit::Meters,
        ..MotiveWriteOptions::default()
    };
    let back = parse_motive(&write_motive(&take, &opts)).unwrap();
    assert_eq!(back.bodies[0].x, b.x);
    // A quaternion with huge components is still a rotation.
    let q = "Format Version,1.23,Rotation Type,Quaternion,Length Units,Meters\n\n\
             ,Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body\n\
             ,Name,b,b,b,b,b,b,b\n\
             ,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position\n\
             Frame,Time (Seconds),X,Y,Z,W,X,Y,Z\n\
             0,0,0,1e300,0,1e300,0,0,0\n";
    let yaw = parse_motive(q).unwrap().bodies[0].yaw[0];
    assert!((yaw - PI / 2.0).abs() < 1e-12, "{yaw}");
    // kgf overflowing once in newtons is refused; a huge yaw is wrapped.
    assert_eq!(
        at(parse_loadcell("t_s,force_kgf\n0,1e308\n", Some(1.0))),
        (2, 2)
    );
    let t = parse_track("t_s,x_m,y_m,yaw_rad\n0,0,0,1e300\n").unwrap();
    assert!(t.yaw[0] > -PI && t.yaw[0] <= PI);
}

// ---------------------------------------------------------------------------------------
// Regressions found by fuzzing (fuzz/, see docs/fuzzing.md)
// ---------------------------------------------------------------------------------------

/// fuzz/track, crash-2ffd7c0d…: a track name holding a carriage return (`\r` inside the
/// `# name = …` line) came back from write_track → parse_track with the `\r` turned into a
/// space. The writer now replaces only `\n`, the one character that breaks the line.
#[test]
fn fuzz_track_name_with_carriage_return_round_trips() {
    let text = "# name = 7, /e]\r\u{c}\u{c}ted0from tcking notebook\n\
                t_s,x_mm,y_mm,yaw_deg\n0.00,1100.0,500.0,30.5\n0.02,,,\n";
    let track = parse_track(text).unwrap();
    assert_eq!(track.name, "7, /e]\r\u{c}\u{c}ted0from tcking notebook");
    let back = parse_track(&write_track(&track)).unwrap();
    assert_eq!(back.name, track.name);
}
