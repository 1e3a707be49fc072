//! Steering the engine between steps, as a controller embedding caudal would: tail N3 of the
//! robotic tadpole (robots/tadpole-n3.toml) swims 20 s straight; then, without rebuilding
//! anything, its bias is set to 10° (the CPG's bias filter of eq. 3.1 carries the tail there
//! smoothly) and it swims 20 s more. Prints one JSON line: the mean yaw rate over the last 8
//! cycles of each half (`yaw_rate_before_deg_s`, `yaw_rate_after_deg_s`) and the mean speed
//! over the same windows.
//!
//! `cargo run --release -p caudal-robots --example steer`

use caudal_core::{Command, Flow, Observation, Simulator};
use caudal_robots::{load_robot, BuildOptions};
use std::error::Error;
use std::path::Path;

/// Mean yaw rate (deg/s) and mean speed along the path (m/s) over `[t0, t1]` of the samples
/// `(t, x, y, yaw)`.
fn window(samples: &[(f64, f64, f64, f64)], t0: f64, t1: f64) -> (f64, f64) {
    let near = |t: f64| {
        samples
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .copied()
            .unwrap_or_default()
    };
    let (a, b) = (near(t0), near(t1));
    let dt = b.0 - a.0;
    let dist = ((b.1 - a.1).powi(2) + (b.2 - a.2).powi(2)).sqrt();
    ((b.3 - a.3).to_degrees() / dt, dist / dt)
}

fn main() -> Result<(), Box<dyn Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let robot = load_robot(&path)?;
    let model = robot.build(&BuildOptions {
        gait: robot.gait().clone(),
        thrust_test: false,
        current_m_s: None,
        joint_model: None,
    })?;
    // Built once.
    let mut sim = Simulator::new(model.dynamics, model.gait, model.actuators)?;
    sim.reset(&model.q0, &model.v0, &model.sim)?;
    let period = 1.0 / robot.gait().frequency_hz;
    let half = 20.0;
    let mut samples = Vec::new();
    let mut log = |o: &Observation<'_>| {
        let [x, y, yaw] = o.head_pose();
        samples.push((o.time(), x, y, yaw));
        Flow::Continue
    };
    let wall = std::time::Instant::now();
    sim.advance_with(half, &mut log)?;
    // Steered between two steps: the same simulator, model and state carry on.
    sim.steer(&Command::Bias(10f64.to_radians()))?;
    sim.advance_with(2.0 * half, &mut log)?;
    let wall_s = wall.elapsed().as_secs_f64();
    let (yaw_before, speed_before) = window(&samples, half - 8.0 * period, half);
    let (yaw_after, speed_after) = window(&samples, 2.0 * half - 8.0 * period, 2.0 * half);
    let stats = sim.stats();
    let out = serde_json::json!({
        "robot": robot.name(),
        "bias_after_deg": 10.0,
        "yaw_rate_before_deg_s": yaw_before,
        "yaw_rate_after_deg_s": yaw_after,
        "speed_before_m_s": speed_before,
        "speed_after_m_s": speed_after,
        "t_end_s": sim.time(),
        "steps": stats.steps,
        "wall_time_s": wall_s,
    });
    println!("{out}");
    Ok(())
}
