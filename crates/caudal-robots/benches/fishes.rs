//! Benchmarks of the chapter-4 and chapter-5 robots: the stiffness fish for 12 s at A = 30°,
//! 2 Hz, L_s = 25 mm, and the bistable fish for 2 s in each mode (ΔL = 2 cm; γ = 2 cm, 60°) on
//! the widened geometry, and for 20 s in the bistable mode (issue 14's check). Since issue 14
//! the bistable fish's spine end is held by an exact constraint (before: a penalty pin whose
//! fast mode took steps of ≈ 30 µs).
//!
//! `cargo bench -p caudal-robots --bench fishes`

use caudal_core::Simulator;
use caudal_robots::{load_robot, BuildOptions, GaitKind, Robot};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn robot(name: &str) -> Robot {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}"));
    load_robot(&p).expect("bundled robot file")
}

/// `duration` s of `r` with its own gait, or `kind` at ΔL = 2 cm (γ from the file) and an
/// amplitude of 60° unless the file's is kept.
fn run(r: &Robot, kind: Option<GaitKind>, duration: f64) -> f64 {
    run_with(r, kind, duration, Some(60.0))
}

fn run_with(r: &Robot, kind: Option<GaitKind>, duration: f64, amplitude_deg: Option<f64>) -> f64 {
    let mut gait = r.gait().clone();
    if let Some(k) = kind {
        gait.kind = k;
        if let Some(a) = amplitude_deg {
            gait.amplitude_deg = a;
        }
        gait.delta_l_m = 0.02;
    }
    let m = r
        .build(&BuildOptions {
            gait,
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("build");
    let mut opt = m.sim.clone();
    opt.duration = duration;
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("run");
    *tr.x.last().unwrap_or(&0.0)
}

fn bench(c: &mut Criterion) {
    let fish = robot("stiffness-fish.toml");
    let bi = robot("bistable-fish-wide.toml");
    let mut g = c.benchmark_group("fishes");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("stiffness_fish_12s", |b| {
        b.iter(|| black_box(run(&fish, None, 12.0)))
    });
    g.bench_function("bistable_fish_monostable_2s", |b| {
        b.iter(|| black_box(run(&bi, Some(GaitKind::Monostable), 2.0)))
    });
    g.bench_function("bistable_fish_bistable_2s", |b| {
        b.iter(|| black_box(run(&bi, Some(GaitKind::Bistable), 2.0)))
    });
    // The run of issue 14's acceptance check (20 s at ΔL = 2 cm, 2 Hz, the file's amplitude).
    g.bench_function("bistable_fish_bistable_20s", |b| {
        b.iter(|| black_box(run_with(&bi, Some(GaitKind::Bistable), 20.0, None)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
