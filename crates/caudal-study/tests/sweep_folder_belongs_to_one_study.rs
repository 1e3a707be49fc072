//! Regression (issue 13, item 1): a sweep folder belongs to one study. Rerunning a sweep into
//! the same folder after changing the study's values, its fixed overrides or the robot file's
//! content used to keep the old rows and report them as the new study's.

use caudal_study::study::{sweep_with, Study, SweepOptions};
use caudal_study::StudyError;
use std::path::{Path, PathBuf};

fn robot() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml")
}

fn study(dir: &Path, name: &str, robot: &Path, duration: f64, values: &str) -> Study {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "robot = {:?}\n[set]\nduration_s = {duration}\nfrequency_hz = 2.0\n[[parameter]]\nname = \"amplitude_deg\"\nvalues = {values}\n",
            robot.display().to_string()
        ),
    )
    .expect("write study");
    Study::load(&p).expect("study")
}

fn amplitudes(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("results.csv")).expect("results");
    let mut v: Vec<String> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap_or("").to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn a_changed_study_is_refused_and_fresh_starts_over() {
    let t = tempfile::tempdir().expect("tmp");
    let out = t.path().join("s");
    let opts = SweepOptions::default();
    let a = study(t.path(), "a.toml", &robot(), 2.0, "[20.0, 30.0]");
    sweep_with(&a, Some(&out), &opts, &|_, _| {}).expect("first sweep");
    // Resuming the same study is fine, and runs nothing new.
    let again = sweep_with(&a, Some(&out), &opts, &|_, _| {}).expect("resume");
    assert_eq!(again.rows.len(), 2);

    let b = study(t.path(), "b.toml", &robot(), 2.0, "[22.0, 36.0]");
    match sweep_with(&b, Some(&out), &opts, &|_, _| {}) {
        Err(StudyError::OtherStudy { changes, .. }) => {
            assert!(changes.contains("swept parameters"), "{changes}")
        }
        other => panic!("another study's folder accepted: {other:?}"),
    }
    assert_eq!(amplitudes(&out), ["20", "30"], "the old rows were touched");

    let c = study(t.path(), "c.toml", &robot(), 2.5, "[20.0, 30.0]");
    match sweep_with(&c, Some(&out), &opts, &|_, _| {}) {
        Err(StudyError::OtherStudy { changes, .. }) => {
            assert!(changes.contains("[set]"), "{changes}")
        }
        other => panic!("another [set] accepted: {other:?}"),
    }

    let fresh = SweepOptions {
        fresh: true,
        ..opts
    };
    let rows = sweep_with(&b, Some(&out), &fresh, &|_, _| {}).expect("fresh");
    assert_eq!(rows.rows.len(), 2);
    assert_eq!(amplitudes(&out), ["22", "36"]);
}

#[test]
fn a_changed_robot_file_is_refused() {
    let t = tempfile::tempdir().expect("tmp");
    let out = t.path().join("s");
    let copy = t.path().join("robot.toml");
    let text = std::fs::read_to_string(robot()).expect("robot");
    std::fs::write(&copy, &text).expect("copy");
    let a = study(t.path(), "a.toml", &copy, 2.0, "[20.0]");
    sweep_with(&a, Some(&out), &SweepOptions::default(), &|_, _| {}).expect("first sweep");
    // A comment does not change the results; a value does.
    std::fs::write(&copy, format!("# a comment\n{text}")).expect("comment");
    let same = study(t.path(), "a.toml", &copy, 2.0, "[20.0]");
    sweep_with(&same, Some(&out), &SweepOptions::default(), &|_, _| {}).expect("comment only");
    std::fs::write(&copy, text.replace("bias_deg = 0.0", "bias_deg = 5.0")).expect("edit");
    let edited = study(t.path(), "a.toml", &copy, 2.0, "[20.0]");
    match sweep_with(&edited, Some(&out), &SweepOptions::default(), &|_, _| {}) {
        Err(StudyError::OtherStudy { changes, .. }) => {
            assert!(changes.contains("robot file content"), "{changes}")
        }
        other => panic!("an edited robot file accepted: {other:?}"),
    }
}

#[test]
fn results_without_a_record_are_refused() {
    let t = tempfile::tempdir().expect("tmp");
    let out = t.path().join("s");
    let a = study(t.path(), "a.toml", &robot(), 2.0, "[20.0]");
    sweep_with(&a, Some(&out), &SweepOptions::default(), &|_, _| {}).expect("first sweep");
    std::fs::remove_file(out.join(caudal_study::folder::RECORD)).expect("remove record");
    assert!(matches!(
        sweep_with(&a, Some(&out), &SweepOptions::default(), &|_, _| {}),
        Err(StudyError::OtherStudy { .. })
    ));
}
