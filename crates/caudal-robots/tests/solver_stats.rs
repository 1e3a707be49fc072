//! Solver statistics of a reference run, pinned so that a change in the integrator's cost or
//! step control shows in review (as diffsol pins its solver statistics). After an intended
//! change, regenerate with `CAUDAL_UPDATE_SNAPSHOTS=1 cargo test --release -p caudal-robots
//! --test solver_stats` and commit the new file.

use caudal_core::Simulator;
use caudal_robots::{build, load, BuildOptions};
use std::path::Path;

#[test]
fn n3_reference_run_statistics() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let file = load(&root.join("../../robots/tadpole-n3.toml")).expect("robot");
    let mut gait = file.gait.clone();
    gait.amplitude_deg = 30.0;
    gait.frequency_hz = 2.0;
    gait.phase_lag_deg = 30.0;
    let m = build(
        &file,
        &BuildOptions {
            gait,
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        },
    )
    .expect("build");
    let mut opt = m.sim.clone();
    opt.duration = 4.0;
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("run");
    let s = tr.stats;
    let text = format!(
        "method = ROS34PW2\nsteps = {}\nrejected = {}\nrhs_evals = {}\nfactorizations = {}\n",
        s.steps, s.rejected, s.rhs_evals, s.factorizations
    );
    let path = root.join("tests/snapshots/solver_stats_n3.txt");
    if std::env::var_os("CAUDAL_UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&path, &text).expect("write snapshot");
    }
    let pinned = std::fs::read_to_string(&path)
        .expect("snapshot file (set CAUDAL_UPDATE_SNAPSHOTS=1 to create)");
    assert_eq!(
        text, pinned,
        "solver statistics changed; see the file's doc comment"
    );
}
