//! Determinism as a contract: a sweep gives bit-identical results whatever the thread count.

use caudal_robots::load;
use caudal_study::tadpole::{validate, Grid};
use std::path::Path;

#[test]
fn validation_sweep_is_identical_on_one_and_two_threads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let files = ["n2", "n3", "n4", "n5"]
        .map(|t| load(&dir.join(format!("tadpole-{t}.toml"))).expect("robot"));
    let grid = Grid {
        amplitude_deg: vec![30.0],
        phase_lag_deg: vec![30.0, 90.0],
        duration_s: 3.0,
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| validate(&files, &grid, &|| {}).expect("validate"))
    };
    let a = run(1);
    let b = run(2);
    assert_eq!(a.points.len(), b.points.len());
    for (p, q) in a.points.iter().zip(&b.points) {
        assert_eq!((p.tail, p.freq), (q.tail, q.freq));
        assert_eq!(p.summary.speed.to_bits(), q.summary.speed.to_bits());
        assert_eq!(
            p.summary.mean_power.to_bits(),
            q.summary.mean_power.to_bits()
        );
        assert_eq!(p.summary.yaw_rate.to_bits(), q.summary.yaw_rate.to_bits());
    }
}
