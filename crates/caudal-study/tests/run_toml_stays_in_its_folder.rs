//! Regression (issue 13, item 8): a `run.toml` naming a file outside its run folder
//! (`power = "/etc/passwd"`) used to be read, and its content printed in the error. It is now
//! refused unread, naming the key.

use caudal_study::experiment::{discover, ExperimentError};
use std::path::Path;

#[test]
fn a_run_file_outside_the_run_folder_is_refused_unread() {
    let src =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/examples/pool/identify/A40_f2.0");
    let t = tempfile::tempdir().expect("tmp");
    let run = t.path().join("run");
    std::fs::create_dir_all(&run).expect("dir");
    for f in ["take.csv", "power.csv"] {
        std::fs::copy(src.join(f), run.join(f)).expect("copy");
    }
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let text = std::fs::read_to_string(src.join("run.toml"))
        .expect("run.toml")
        .replace(
            "../../../../../robots/tadpole-n3.toml",
            &robot.display().to_string(),
        );
    // The unchanged run is found.
    std::fs::write(run.join("run.toml"), &text).expect("write");
    discover(&run, None).expect("the example run");
    // A secret beside the run folder, named by a relative path that leaves it.
    std::fs::write(t.path().join("secret.csv"), "t_s,voltage_v\nSECRET,1\n").expect("secret");
    for target in ["../secret.csv", "/etc/passwd"] {
        let bad = text.replace("power = \"power.csv\"", &format!("power = {target:?}"));
        std::fs::write(run.join("run.toml"), bad).expect("write");
        match discover(&run, None) {
            Err(e @ ExperimentError::OutsideRun { .. }) => {
                let m = e.to_string();
                assert!(m.contains("files.power"), "{m}");
                assert!(!m.contains("SECRET") && !m.contains("root:"), "{m}");
            }
            other => panic!("{target} accepted: {other:?}"),
        }
    }
}
