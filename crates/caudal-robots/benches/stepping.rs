//! The cost of driving the engine from outside (issue 12): tail N3 for 20 s as one `run`,
//! and as a controller at 50 Hz would drive it — `advance_to` every 20 ms, reading the state
//! and steering the bias each time.
//!
//! `cargo bench -p caudal-robots --bench stepping`

use caudal_core::{Command, Gait, SimOptions, Simulator};
use caudal_robots::{load_robot, BuildOptions, RobotModel};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn model() -> RobotModel {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let r = load_robot(&p).expect("bundled robot file");
    r.build(&BuildOptions {
        gait: r.gait().clone(),
        thrust_test: false,
        current_m_s: None,
        joint_model: None,
    })
    .expect("build")
}

fn bench(c: &mut Criterion) {
    let m = model();
    let mut opt: SimOptions = m.sim.clone();
    opt.duration = 20.0;
    let mut sim: Simulator<Box<dyn Gait>> =
        Simulator::new(m.dynamics.clone(), model().gait, m.actuators.clone()).expect("sim");
    let mut g = c.benchmark_group("stepping_n3_20s");
    g.sample_size(20).measurement_time(Duration::from_secs(10));
    g.bench_function("run", |b| {
        b.iter(|| black_box(sim.run(&m.q0, &m.v0, &opt).expect("run").x.len()))
    });
    g.bench_function("controller_50hz", |b| {
        b.iter(|| {
            sim.reset(&m.q0, &m.v0, &opt).expect("reset");
            let mut yaw = 0.0;
            for k in 1..=1000 {
                sim.advance_to(k as f64 * 0.02).expect("advance");
                yaw = sim.observation().expect("observe").head_pose()[2];
                // A proportional heading controller on the bias.
                let bias = (-0.5 * yaw).clamp(-0.3, 0.3);
                sim.steer(&Command::Bias(bias)).expect("steer");
            }
            black_box(yaw)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
