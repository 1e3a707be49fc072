//! Benchmark of issue 12 (no regression from the steppable engine): tail N3 for 100 s and
//! the stiffness fish for 12 s, each with its robot file's own gait and settings, through
//! `Simulator::run`. Written against the API that existed before the change, so the same
//! file runs on the old and the new code one after the other (docs/benchmarks.md).
//!
//! `cargo bench -p caudal-robots --bench engine`

use caudal_core::Simulator;
use caudal_robots::{load_robot, BuildOptions, Robot};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn robot(name: &str) -> Robot {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}"));
    load_robot(&p).expect("bundled robot file")
}

/// One run of `duration` s; returns the final head x and the accepted steps.
fn run(r: &Robot, duration: f64) -> (f64, usize) {
    let m = r
        .build(&BuildOptions {
            gait: r.gait().clone(),
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("build");
    let mut opt = m.sim.clone();
    opt.duration = duration;
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("run");
    (*tr.x.last().expect("samples"), tr.stats.steps)
}

fn bench(c: &mut Criterion) {
    let n3 = robot("tadpole-n3.toml");
    let fish = robot("stiffness-fish.toml");
    for (name, r, d) in [("tadpole N3", &n3, 100.0), ("stiffness fish", &fish, 12.0)] {
        let t0 = std::time::Instant::now();
        let (x, steps) = run(r, d);
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "{name}, {d} s: x = {x:.6} m, {steps} steps, {:.1} µs per step, {:.0}x real time",
            1e6 * wall / steps as f64,
            d / wall
        );
    }
    let mut g = c.benchmark_group("engine");
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    g.bench_function("tadpole_n3_100s", |b| b.iter(|| black_box(run(&n3, 100.0))));
    g.bench_function("stiffness_fish_12s", |b| {
        b.iter(|| black_box(run(&fish, 12.0)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
