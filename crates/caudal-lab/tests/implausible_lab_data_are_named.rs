//! Regression (issue 13, item 7): implausible lab data are named. 300 load-cell samples of
//! 1e308 used to give `thrust_n` 0.0 ± 0.0, and a Motive take with 1e308 positions a fin-tip
//! amplitude of 2e303. Values outside a physical range (docs/experiments.md) are refused with
//! their line and column.

use caudal_lab::loadcell::{parse_loadcell, write_loadcell};
use caudal_lab::motive::{parse_motive, write_motive, MotiveWriteOptions};
use caudal_lab::track::{parse_track, write_track};
use caudal_lab::{ForceLog, LabError, MotionTake, PoseTrack};

fn pose(n: usize, x: f64) -> PoseTrack {
    PoseTrack {
        name: "head".into(),
        t: (0..n).map(|k| k as f64 * 0.01).collect(),
        x: vec![x; n],
        y: vec![0.0; n],
        yaw: vec![0.0; n],
    }
}

fn refused(r: Result<impl std::fmt::Debug, LabError>, what: &str) {
    match r {
        Err(e @ LabError::Format { line, column, .. }) => {
            assert!(line > 0 && column > 0, "{what}: no line and column: {e}");
            assert!(e.to_string().contains("physical range"), "{what}: {e}");
            assert!(
                e.to_string().chars().count() < 300,
                "{what}: a long message: {e}"
            );
        }
        other => panic!("{what} accepted: {other:?}"),
    }
}

#[test]
fn a_load_cell_of_1e308_is_refused_naming_line_and_column() {
    let log = ForceLog {
        t: (0..300).map(|k| k as f64 * 0.01).collect(),
        force_n: vec![1e308; 300],
        lever_ratio: 1.0,
    };
    refused(parse_loadcell(&write_loadcell(&log), None), "1e308 N");
    let ok = ForceLog {
        force_n: vec![2.5; 300],
        ..log
    };
    parse_loadcell(&write_loadcell(&ok), None).expect("2.5 N is a force");
}

#[test]
fn a_motive_take_with_1e308_positions_is_refused() {
    let take = MotionTake {
        frame_rate_hz: 100.0,
        // 1e300 m: written in millimetres it is still a finite number.
        bodies: vec![pose(50, 1e300)],
        markers: Vec::new(),
    };
    refused(
        parse_motive(&write_motive(&take, &MotiveWriteOptions::default())),
        "1e300 m (Motive)",
    );
    let ok = MotionTake {
        bodies: vec![pose(50, 3.0)],
        ..take
    };
    parse_motive(&write_motive(&ok, &MotiveWriteOptions::default())).expect("3 m is a position");
}

#[test]
fn a_pose_track_with_1e308_positions_or_times_is_refused() {
    refused(
        parse_track(&write_track(&pose(20, 1e308))),
        "1e308 m (track)",
    );
    let mut late = pose(20, 1.0);
    late.t = (0..20).map(|k| 1e300 + k as f64 * 1e290).collect();
    refused(parse_track(&write_track(&late)), "a time of 1e300 s");
}
