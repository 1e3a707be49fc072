//! Benchmark of issue 2: tail N3 for 20 s at A = 30°, f = 2 Hz, ξ = 30°, with the bundled
//! settings and with a tight tolerance (the accuracy reference). Before timing, it prints the
//! real-time factor of one run of each and the relative difference of their mean speeds.
//!
//! `cargo bench -p caudal-robots --bench tadpole`

use caudal_core::{summarize, MetricInputs, SimOptions, Simulator};
use caudal_robots::{build, load, BuildOptions, RobotFile};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

fn robot() -> RobotFile {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    load(&p).expect("bundled robot file")
}

/// One run; returns the mean speed.
fn run(file: &RobotFile, tight: bool) -> f64 {
    let mut gait = file.gait.clone();
    gait.amplitude_deg = 30.0;
    gait.frequency_hz = 2.0;
    gait.phase_lag_deg = 30.0;
    let m = build(
        file,
        &BuildOptions {
            gait,
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        },
    )
    .expect("build");
    let mut opt: SimOptions = m.sim.clone();
    opt.duration = 20.0;
    if tight {
        opt.rtol = 1e-7;
        opt.atol = 1e-9;
        opt.samples_per_cycle = 400;
    }
    let inputs = MetricInputs {
        mass: m.mass,
        gravity: m.gravity,
        body_length: m.body_length,
        clamped: false,
    };
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("run");
    summarize(&tr, &inputs).expect("summary").speed
}

fn report(file: &RobotFile) {
    let t0 = Instant::now();
    let v = run(file, false);
    let wall = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let v_ref = run(file, true);
    let wall_ref = t1.elapsed().as_secs_f64();
    println!(
        "tadpole N3, 20 s: bundled settings {:.4} s wall = {:.0}x real time, speed {v:.5} m/s; \
         tight (rtol 1e-7, T/400) {:.2} s = {:.1}x, speed {v_ref:.5} m/s; \
         speed difference {:+.3} %",
        wall,
        20.0 / wall,
        wall_ref,
        20.0 / wall_ref,
        100.0 * (v - v_ref) / v_ref
    );
}

fn bench(c: &mut Criterion) {
    let file = robot();
    report(&file);
    let mut g = c.benchmark_group("tadpole_n3_20s");
    g.sample_size(20).measurement_time(Duration::from_secs(10));
    g.bench_function("bundled_settings", |b| {
        b.iter(|| black_box(run(&file, false)))
    });
    g.sample_size(10).measurement_time(Duration::from_secs(60));
    g.bench_function("tight_tolerance", |b| {
        b.iter(|| black_box(run(&file, true)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
