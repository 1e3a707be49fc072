//! A robot file from arbitrary bytes: parse, validate, build, and a short simulation of what
//! builds. Never panics and never hangs: a bad file is a `RobotError`, a model the engine
//! cannot integrate a `SimError`, and the simulation is bounded by a step count.
#![no_main]

use caudal_core::Simulator;
use caudal_robots::{robot_from_table, BuildOptions};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let Ok(table) = toml::from_str::<toml::Table>(&text) else {
        return;
    };
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/fuzz.toml"));
    let Ok(robot) = robot_from_table(table, path) else {
        return;
    };
    // Every error message names something and is one line.
    if let Err(e) = robot.validate() {
        let m = e.to_string();
        assert!(!m.is_empty() && !m.contains('\n'), "message: {m:?}");
        return;
    }
    let Ok(model) = robot.build(&BuildOptions {
        gait: robot.gait().clone(),
        thrust_test: false,
        current_m_s: None,
        joint_model: None,
    }) else {
        return;
    };
    let Ok(mut sim) = Simulator::new(model.dynamics, model.gait, model.actuators) else {
        return;
    };
    if sim.reset(&model.q0, &model.v0, &model.sim).is_err() {
        return;
    }
    for _ in 0..200 {
        match sim.step() {
            Ok(_) => {
                let [x, y, yaw] = sim.observation().map(|o| o.head_pose()).unwrap_or([0.0; 3]);
                assert!(!x.is_infinite() && !y.is_infinite() && !yaw.is_infinite());
            }
            Err(_) => return,
        }
    }
});
