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
        duration_s: 3.5,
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

#[test]
fn study_sweep_is_identical_on_one_and_two_threads() {
    use caudal_study::study::{sweep, Study};
    let dir = std::env::temp_dir().join(format!("caudal-det-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml");
    let p = dir.join("s.toml");
    std::fs::write(
        &p,
        format!(
            "robot = \"{}\"\n[set]\nduration_s = 3.0\n[[parameter]]\nname = \"amplitude_deg\"\nvalues = [20.0, 30.0, 40.0]\n[[parameter]]\nname = \"fin.thickness_m\"\nvalues = [0.0003, 0.0004]\n",
            robot.display()
        ),
    )
    .expect("write");
    let study = Study::load(&p).expect("study");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| sweep(&study, None, &|_, _| {}).expect("sweep"))
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.len(), 6);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.case, y.case);
        let bits = |r: &caudal_study::study::Row| {
            r.metrics.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(bits(x), bits(y));
    }
}
