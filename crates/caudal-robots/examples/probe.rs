//! Development probe: run a robot file with gait overrides and print metrics and solver stats.
//! `cargo run --release -p caudal-robots --example probe -- FILE A F XI [RTOL] [DUR]`
use caudal_core::{summarize, MetricInputs, Simulator};
use caudal_robots::{build, load, BuildOptions};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let file = load(std::path::Path::new(&a[1])).expect("robot file");
    let mut g = file.gait.clone();
    g.amplitude_deg = a[2].parse().expect("A");
    g.frequency_hz = a[3].parse().expect("f");
    g.phase_lag_deg = a[4].parse().expect("xi");
    if let Some(b) = a.get(7) {
        g.bias_deg = b.parse().expect("bias");
    }
    let m = build(
        &file,
        &BuildOptions {
            gait: g,
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        },
    )
    .expect("build");
    let mut opt = m.sim.clone();
    if let Some(r) = a.get(5) {
        opt.rtol = r.parse().expect("rtol");
    }
    if let Some(d) = a.get(6) {
        opt.duration = d.parse().expect("dur");
    }
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let t0 = std::time::Instant::now();
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("run");
    let wall = t0.elapsed().as_secs_f64();
    let s = summarize(
        &tr,
        &MetricInputs {
            mass: m.mass,
            gravity: m.gravity,
            body_length: m.body_length,
            clamped: false,
        },
    )
    .expect("summary");
    println!("U={:.4} P={:.3} Pel={:.2} cot={:?} cotel={:?} tip={:.4} yaw={:.3}deg/s steady={} | steps={} rej={} wall={:.4}s rtf={:.0}",
        s.speed, s.mean_power, s.electrical_power, s.cot, s.cot_electrical, s.fin_tip_amplitude, s.yaw_rate.to_degrees(), s.steady, tr.stats.steps, tr.stats.rejected, wall, opt.duration / wall);
}
