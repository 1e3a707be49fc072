//! Identification end to end: synthetic fin-tip measurements from known coefficients plus
//! noise, recovered by the grid search (within one step) and by Nelder–Mead (within 3 %);
//! and the errors of bad identification and measurement files.

use caudal_study::identify::{
    self, grid_search, nelder_mead, Coefficient, Identification, IdentifyError, Problem,
    SynthOptions,
};
use std::path::{Path, PathBuf};

const TRUE_CDF: f64 = 1.6;
const TRUE_CMF: f64 = 0.12;

/// A fresh temporary folder for one test.
fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let d = std::env::temp_dir().join(format!(
        "caudal-identify-{tag}-{}-{nanos}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

fn robot_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/tadpole-n3.toml")
}

/// An identification file of three short thesis cases on a small grid around the truth.
fn identification_text(extra: &str) -> String {
    format!(
        r#"
robot = {robot:?}
quantity = "fin_tip_displacement"
coefficients = ["fin.drag_coefficient", "fin.added_mass_coefficient"]
duration_s = 3.0
compare_from_s = 1.5
{extra}

[coefficient."fin.drag_coefficient"]
min = 1.0
max = 2.2
step = 0.1

[coefficient."fin.added_mass_coefficient"]
min = 0.05
max = 0.2
step = 0.01

[nelder_mead]
coarse_points = 4

[[cases]]
amplitude_deg = 20.0
frequency_hz = 0.8
phase_lag_deg = 90.0
file = "data/A20_f0.8.csv"

[[cases]]
amplitude_deg = 30.0
frequency_hz = 1.4
phase_lag_deg = 90.0
file = "data/A30_f1.4.csv"

[[cases]]
amplitude_deg = 40.0
frequency_hz = 2.0
phase_lag_deg = 90.0
file = "data/A40_f2.0.csv"
"#,
        robot = robot_path().display().to_string(),
    )
}

/// Write the identification file into `dir` and synthesize its measurements.
fn setup(dir: &Path, noise_std: f64) -> PathBuf {
    let path = dir.join("identify.toml");
    std::fs::write(&path, identification_text("")).expect("write identification file");
    let id = Identification::load(&path).expect("load identification");
    let truth = [
        (Coefficient::FinDrag, TRUE_CDF),
        (Coefficient::FinAddedMass, TRUE_CMF),
    ];
    let data = identify::synthesize(
        &id,
        &truth,
        &SynthOptions {
            noise_std,
            seed: 42,
            sample_rate_hz: Some(100.0),
        },
    )
    .expect("synthesize");
    let files = identify::write_measurements(&id, &data).expect("write measurements");
    assert_eq!(files.len(), 3);
    assert!(files.iter().all(|f| f.exists()));
    path
}

#[test]
fn grid_and_nelder_mead_recover_known_coefficients() {
    let dir = temp_dir("recover");
    let path = setup(&dir, 1e-3);
    let problem = Problem::load(&path).expect("load problem");

    let calls = std::sync::atomic::AtomicUsize::new(0);
    let progress = |_done: usize, total: Option<usize>| {
        assert_eq!(total, Some(13 * 16));
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    };
    let grid = grid_search(&problem, Some(&progress)).expect("grid search");
    assert_eq!(grid.evaluations, 13 * 16);
    assert_eq!(grid.simulations, 13 * 16 * 3);
    assert_eq!(calls.into_inner(), 13 * 16);
    let (cdf, cmf) = (grid.best.values[0], grid.best.values[1]);
    eprintln!(
        "grid: C_df = {cdf}, C_mf = {cmf}, RMSE = {:.3e} m",
        grid.best.rmse
    );
    assert!(
        (cdf - TRUE_CDF).abs() <= 0.1 + 1e-9 && (cmf - TRUE_CMF).abs() <= 0.01 + 1e-9,
        "grid found C_df = {cdf}, C_mf = {cmf}"
    );
    // With 1 mm of noise the best RMSE is about the noise.
    assert!(
        grid.best.rmse > 0.5e-3 && grid.best.rmse < 2e-3,
        "{}",
        grid.best.rmse
    );

    let nm = nelder_mead(&problem, None).expect("nelder-mead");
    let (cdf, cmf) = (nm.best.values[0], nm.best.values[1]);
    eprintln!(
        "nelder-mead: C_df = {cdf}, C_mf = {cmf}, RMSE = {:.3e} m, {} evaluations",
        nm.best.rmse, nm.evaluations
    );
    assert!(
        (cdf / TRUE_CDF - 1.0).abs() < 0.03 && (cmf / TRUE_CMF - 1.0).abs() < 0.03,
        "nelder-mead found C_df = {cdf}, C_mf = {cmf} after {} evaluations",
        nm.evaluations
    );
    assert!(nm.best.rmse <= grid.best.rmse * 1.001);
    assert!(
        nm.evaluations < grid.evaluations,
        "nelder-mead used {} evaluations",
        nm.evaluations
    );
    assert_eq!(nm.history.len(), nm.evaluations);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn grid_search_is_deterministic_across_thread_counts() {
    let dir = temp_dir("determinism");
    let path = setup(&dir, 1e-3);
    let text = std::fs::read_to_string(&path)
        .expect("read")
        .replace("step = 0.1\n", "step = 0.4\n")
        .replace("step = 0.01\n", "step = 0.05\n");
    std::fs::write(&path, text).expect("write");
    let problem = Problem::load(&path).expect("load problem");
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| grid_search(&problem, None).expect("grid"))
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.best, b.best);
    assert_eq!(a.surface, b.surface);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn noise_free_data_gives_zero_objective_at_the_truth() {
    let dir = temp_dir("exact");
    let path = setup(&dir, 0.0);
    let problem = Problem::load(&path).expect("load problem");
    let e = problem
        .evaluate(&[TRUE_CDF, TRUE_CMF], true)
        .expect("evaluate");
    assert!(e.rmse < 1e-12, "{}", e.rmse);
    let off = problem.evaluate(&[1.2, 0.08], false).expect("evaluate");
    assert!(off.rmse > 1e-4, "{}", off.rmse);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_files_name_the_field() {
    let dir = temp_dir("errors");
    let path = dir.join("identify.toml");
    let check = |text: String, needle: &str| {
        std::fs::write(&path, text).expect("write");
        let e = Identification::load(&path)
            .and_then(|id| {
                let data = id.load_measurements()?;
                Problem::new(id, data).map(|_| ())
            })
            .expect_err("should fail");
        let msg = e.to_string();
        assert!(msg.contains(needle), "{msg:?} should mention {needle:?}");
    };
    check(identification_text("colour = 3"), "colour");
    check(
        identification_text("").replace("fin_tip_displacement", "pressure"),
        "pressure",
    );
    check(
        identification_text("").replace("max = 2.2", "max = 12.0"),
        "coefficient.\"fin.drag_coefficient\".max",
    );
    check(
        identification_text("").replace(
            r#"coefficients = ["fin.drag_coefficient", "fin.added_mass_coefficient"]"#,
            r#"coefficients = ["fin.drag", "fin.added_mass_coefficient"]"#,
        ),
        "fin.drag",
    );
    check(
        identification_text("").replace("compare_from_s = 1.5", "compare_from_s = 5.0"),
        "compare_from_s",
    );
    // The measurement files do not exist yet.
    check(identification_text(""), "A20_f0.8.csv");
    // A file without the quantity's column.
    std::fs::create_dir_all(dir.join("data")).expect("mkdir");
    for f in ["A20_f0.8.csv", "A30_f1.4.csv", "A40_f2.0.csv"] {
        std::fs::write(dir.join("data").join(f), "t_s,thrust_n\n0,1\n1,2\n2,3\n").expect("write");
    }
    check(identification_text(""), "fin_tip_lateral_m");
    // Times that run past the simulated span.
    for f in ["A20_f0.8.csv", "A30_f1.4.csv", "A40_f2.0.csv"] {
        std::fs::write(
            dir.join("data").join(f),
            "t_s,fin_tip_lateral_m\n1.6,0\n2.0,0\n9.0,0\n",
        )
        .expect("write");
    }
    check(identification_text(""), "outside the simulated span");

    // Coefficients set on the robot are range-checked by name.
    let robot = caudal_robots::load(&robot_path()).expect("robot");
    let e =
        identify::with_coefficients(&robot, &[(Coefficient::TailDrag, -1.0)]).expect_err("range");
    assert!(e.to_string().contains("tail.drag_coefficient"), "{e}");
    assert!(matches!(
        identify::parse_assignments("fin.drag_coefficient"),
        Err(IdentifyError::Field { .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}
