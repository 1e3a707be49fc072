//! Regression (issue 13, item 2): one sweep per folder at a time. Two sweeps on the same
//! folder used to write duplicated case rows, which the resume then kept.

use caudal_study::folder::FolderLock;
use caudal_study::study::{sweep_with, Study, SweepOptions};
use caudal_study::StudyError;
use std::path::Path;

fn study(dir: &Path) -> Study {
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let p = dir.join("a.toml");
    std::fs::write(
        &p,
        format!(
            "robot = {:?}\n[set]\nduration_s = 2.0\nfrequency_hz = 2.0\n[[parameter]]\nname = \"amplitude_deg\"\nvalues = [20.0, 25.0, 30.0]\n",
            robot.display().to_string()
        ),
    )
    .expect("write study");
    Study::load(&p).expect("study")
}

#[test]
fn a_second_sweep_on_a_busy_folder_is_refused_naming_the_holder() {
    let t = tempfile::tempdir().expect("tmp");
    let out = t.path().join("s");
    let s = study(t.path());
    let held = FolderLock::take(&out).expect("lock");
    match sweep_with(&s, Some(&out), &SweepOptions::default(), &|_, _| {}) {
        Err(e @ StudyError::Busy { .. }) => {
            let StudyError::Busy { pid, .. } = &e else {
                unreachable!()
            };
            assert_eq!(*pid, Some(std::process::id()));
            assert!(e.to_string().contains(&std::process::id().to_string()));
            assert!(e.is_input_error());
        }
        other => panic!("a busy folder accepted: {other:?}"),
    }
    assert!(
        !out.join("results.csv").exists(),
        "the refused sweep wrote rows"
    );
    drop(held);
    sweep_with(&s, Some(&out), &SweepOptions::default(), &|_, _| {}).expect("after release");
}

#[test]
fn a_resume_removes_duplicated_rows_and_says_so() {
    let t = tempfile::tempdir().expect("tmp");
    let out = t.path().join("s");
    let s = study(t.path());
    let first = sweep_with(&s, Some(&out), &SweepOptions::default(), &|_, _| {}).expect("sweep");
    assert!(first.notes.is_empty());
    // What two concurrent sweeps left behind: every case row twice.
    let path = out.join("results.csv");
    let text = std::fs::read_to_string(&path).expect("results");
    let rows: Vec<&str> = text.lines().skip(1).collect();
    let doubled = format!("{text}{}\n", rows.join("\n"));
    std::fs::write(&path, doubled).expect("write");
    let again = sweep_with(&s, Some(&out), &SweepOptions::default(), &|_, _| {}).expect("resume");
    assert_eq!(again.rows.len(), 3);
    // Rows hold NaN metrics (no turning radius), so compare them as text.
    assert_eq!(format!("{:?}", again.rows), format!("{:?}", first.rows));
    assert!(
        again
            .notes
            .iter()
            .any(|n| n.contains("removed 3 duplicated")),
        "{:?}",
        again.notes
    );
    let after = std::fs::read_to_string(&path).expect("results");
    assert_eq!(after.lines().count(), 4, "{after}");
}
