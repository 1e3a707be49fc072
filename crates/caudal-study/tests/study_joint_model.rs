//! A study's top-level `joint_model` reaches every case: at a beat that asks more than the
//! servos' no-load speed the tadpole swims differently from ideal control (but not wildly), and
//! an unknown model is refused naming the allowed ones.

use caudal_study::study::Study;
use std::path::{Path, PathBuf};

fn study_file(name: &str, joint_model: Option<&str>) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caudal-jm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let line = joint_model.map_or(String::new(), |m| format!("joint_model = \"{m}\"\n"));
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "robot = \"{}\"\n{line}[set]\nduration_s = 4.0\nfrequency_hz = 2.0\nphase_lag_deg = 30.0\n[[parameter]]\nname = \"amplitude_deg\"\nvalues = [40.0]\n",
            robot.display()
        ),
    )
    .expect("write");
    p
}

#[test]
fn the_study_joint_model_reaches_the_cases() {
    let speed = |file: &Path| {
        let s = Study::load(file).expect("study");
        let row = s.run(0);
        assert!(row.error.is_none(), "{:?}", row.error);
        row.metric("speed_m_s")
    };
    let ideal = speed(&study_file("ideal.toml", None));
    let servo = speed(&study_file("servo.toml", Some("servo")));
    // A = 40° at 2 Hz asks 503°/s of 390°/s servos (A12): the servos lag and give a little.
    assert!(
        (servo - ideal).abs() > 1e-4 * ideal,
        "servo {servo} vs ideal {ideal}"
    );
    assert!(
        (servo - ideal).abs() < 0.2 * ideal,
        "servo {servo} vs ideal {ideal}"
    );
}

#[test]
fn an_unknown_joint_model_is_refused() {
    let err = Study::load(&study_file("bad.toml", Some("magic"))).expect_err("refused");
    let msg = err.to_string();
    assert!(msg.contains("magic") && msg.contains("servo"), "{msg}");
}
