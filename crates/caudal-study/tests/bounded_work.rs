//! Regression (issue 13, item 4): bounded work. A study of 10⁹ or 10¹² cases used to allocate
//! until it aborted, and a range with an infinite stop or a 1e-300 step gave zero cases and
//! success. The cases are now counted before anything is allocated and degenerate ranges are
//! refused, each naming the parameter.

use caudal_study::study::{sweep_with, Study, SweepOptions};
use caudal_study::StudyError;
use std::path::Path;

fn load(dir: &Path, params: &str) -> Result<Study, StudyError> {
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let p = dir.join("h.toml");
    std::fs::write(
        &p,
        format!(
            "robot = {:?}\n[set]\nduration_s = 2.0\n{params}",
            robot.display().to_string()
        ),
    )
    .expect("write study");
    Study::load(&p)
}

#[test]
fn a_huge_study_is_refused_before_it_runs() {
    let t = tempfile::tempdir().expect("tmp");
    let s = load(
        t.path(),
        "[[parameter]]\nname = \"amplitude_deg\"\nrange = [0.0, 90.0, 1e-4]\n[[parameter]]\nname = \"phase_lag_deg\"\nrange = [0.0, 90.0, 1e-4]\n",
    )
    .expect("each range is within the per-parameter limit");
    let out = t.path().join("out");
    match sweep_with(&s, Some(&out), &SweepOptions::default(), &|_, _| {}) {
        Err(e @ StudyError::TooManyCases { .. }) => {
            assert!(e.to_string().contains("--max-cases"), "{e}");
            assert!(e.is_input_error());
        }
        other => panic!("8.1e11 cases accepted: {other:?}"),
    }
    assert!(!out.exists(), "a refused study created its folder");
    // The limit is the caller's to raise (not run here: only that the count is not refused).
    let few = SweepOptions {
        max_cases: 10,
        ..SweepOptions::default()
    };
    let small = load(
        t.path(),
        "[[parameter]]\nname = \"amplitude_deg\"\nvalues = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 95.0, 99.0]\n",
    )
    .expect("study");
    assert!(matches!(
        sweep_with(&small, None, &few, &|_, _| {}),
        Err(StudyError::TooManyCases { limit: 10, .. })
    ));
}

#[test]
fn degenerate_ranges_are_refused_naming_the_parameter() {
    let t = tempfile::tempdir().expect("tmp");
    for (range, why) in [
        ("[20.0, inf, 2.0]", "infinite stop"),
        ("[20.0, 40.0, 1e-300]", "a step giving 2e301 values"),
        ("[20.0, 40.0, 0.0]", "a zero step"),
        ("[nan, 40.0, 1.0]", "a NaN start"),
        (
            "[1e16, 1.0000000000000004e16, 0.5]",
            "a step the numbers cannot resolve",
        ),
    ] {
        let r = load(
            t.path(),
            &format!("[[parameter]]\nname = \"amplitude_deg\"\nrange = {range}\n"),
        );
        match r {
            Err(e @ StudyError::Field { .. }) => {
                let m = e.to_string();
                assert!(
                    m.contains("amplitude_deg") && m.contains("range"),
                    "{why}: {m}"
                );
            }
            other => panic!("{why} accepted: {other:?}"),
        }
    }
    let r = load(
        t.path(),
        "[[parameter]]\nname = \"amplitude_deg\"\nvalues = [20.0, nan]\n",
    );
    assert!(matches!(r, Err(StudyError::Field { .. })), "{r:?}");
}
