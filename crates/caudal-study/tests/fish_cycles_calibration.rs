//! Issue 14, item 1: the stiffness fish's cases run for a number of beat cycles, and its one
//! calibrated value (the head's axial drag area) is solved, not typed in. Laws: a cycles-based
//! duration is cycles / f wherever it is set; it excludes a duration in seconds; the
//! calibration reproduces its target speed within its tolerance; a larger drag area swims
//! slower (what the bisection relies on).

use caudal_robots::{load_robot, FishFile};
use caudal_study::case::cycles_duration;
use caudal_study::modulation::ModulationStudy;
use caudal_study::stiffness_fish::{calibrate_head_area, run_point, READINGS};
use caudal_study::study::Study;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fish() -> FishFile {
    match load_robot(&root().join("robots/stiffness-fish.toml"))
        .expect("bundled robot")
        .into_kind::<FishFile>()
    {
        Ok(f) => f,
        Err(o) => panic!("not a stiffness fish: {}", o.name()),
    }
}

#[test]
fn cycles_based_duration_equals_cycles_over_frequency() {
    for (c, f) in [
        (2.0, 1.0),
        (40.0, 1.0),
        (40.0, 2.5),
        (12.5, 4.0),
        (100.0, 0.3),
    ] {
        let d = cycles_duration("duration_cycles", c, f).expect("valid");
        assert!((d - c / f).abs() <= 1e-15 * d, "{c} cycles at {f} Hz");
    }
    for (c, f) in [
        (1.0, 1.0),
        (f64::NAN, 1.0),
        (1e9, 1.0),
        (40.0, 0.0),
        (40.0, -1.0),
    ] {
        assert!(
            cycles_duration("duration_cycles", c, f).is_err(),
            "{c} cycles at {f} Hz"
        );
    }
}

fn study(text: &str) -> Result<Study, caudal_study::StudyError> {
    let body = format!("robot = \"../robots/stiffness-fish.toml\"\n{text}");
    Study::parse(&body, &root().join("studies/test-cycles.toml"))
}

#[test]
fn study_duration_cycles_gives_each_case_cycles_over_its_frequency() {
    let s = study(
        "[set]\nduration_cycles = 30.0\n[[parameter]]\nname = \"frequency_hz\"\nvalues = [1.0, 2.5, 4.0]\n",
    )
    .expect("study");
    for k in 0..s.n_cases() {
        let named = s.case_named(k);
        let f = named[0].1;
        let d = s.case_duration(&named, f).expect("duration");
        assert_eq!(d, Some(30.0 / f));
    }
    // As a swept parameter, each case's own value counts.
    let s = study(
        "[[parameter]]\nname = \"duration_cycles\"\nvalues = [10.0, 20.0]\n[set]\nfrequency_hz = 2.0\n",
    )
    .expect("study");
    let named = s.case_named(1);
    assert_eq!(s.case_duration(&named, 2.0).expect("d"), Some(10.0));
    // Without it, the file's duration stands.
    let s = study("[set]\nduration_s = 5.0\n").expect("study");
    assert_eq!(s.case_duration(&s.case_named(0), 2.0).expect("d"), None);
}

#[test]
fn study_duration_cycles_is_validated_and_excludes_seconds() {
    let e = study("[set]\nduration_cycles = 40.0\nduration_s = 12.0\n").expect_err("both");
    assert!(e.to_string().contains("not both"), "{e}");
    let e = study("[set]\nduration_cycles = 1.0\n").expect_err("too few");
    assert!(e.to_string().contains("duration_cycles"), "{e}");
    let e = study(
        "[set]\nduration_cycles = 40.0\n[[parameter]]\nname = \"duration_s\"\nvalues = [3.0]\n",
    )
    .expect_err("both");
    assert!(e.to_string().contains("not both"), "{e}");
}

#[test]
fn modulation_rule_duration_is_cycles_over_frequency() {
    let dir = std::env::temp_dir().join(format!("caudal-cycles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let robot = root().join("robots/stiffness-fish.toml");
    let write = |extra: &str| {
        let p = dir.join("m.toml");
        std::fs::write(
            &p,
            format!(
                "robot = {:?}\namplitude_deg = 30.0\n{extra}\n[[phase]]\ndistance_m = 0.5\nfrequency_hz = 2.0\n[[case]]\nname = \"online\"\nrule = true\n",
                robot.display().to_string()
            ),
        )
        .expect("write");
        ModulationStudy::load(&p)
    };
    let m = write("duration_cycles = 24.0").expect("loads");
    for f in [1.5, 2.0, 3.5] {
        assert_eq!(m.spec.rule_duration_s(f).expect("d"), 24.0 / f);
    }
    let m = write("duration_s = 7.0").expect("loads");
    assert_eq!(m.spec.rule_duration_s(3.0).expect("d"), 7.0);
    let e = write("duration_s = 7.0\nduration_cycles = 24.0").expect_err("both");
    assert!(e.to_string().contains("not both"), "{e}");
    let e = write("rule_power = \"nuclear\"").expect_err("unknown power model");
    assert!(e.to_string().contains("electrical"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn head_area_calibration_reproduces_its_target_speed_within_the_tolerance() {
    let f = fish();
    let cycles = 12.0; // short runs keep the test quick; the law does not depend on it
    let tol = 2e-4;
    for r in [&READINGS[0], &READINGS[1]] {
        let c = calibrate_head_area(&f, r, cycles, tol).expect("calibrates");
        assert!((c.speed_m_s - r.speed_m_s).abs() <= tol, "{c:?}");
        let mut g = f.clone();
        g.head.area_x_m2 = c.area_x_m2;
        let v = run_point(&g, r.amplitude_deg, r.frequency_hz, r.ls_mm, cycles)
            .expect("runs")
            .speed;
        assert!((v - r.speed_m_s).abs() <= tol, "{} m/s", v);
    }
    // The bisection's premise: more drag area, slower fish.
    let mut g = f.clone();
    let speeds: Vec<f64> = [0.005, 0.02, 0.08]
        .iter()
        .map(|&a| {
            g.head.area_x_m2 = a;
            run_point(&g, 30.0, 2.0, 25.0, cycles).expect("runs").speed
        })
        .collect();
    assert!(speeds.windows(2).all(|w| w[1] < w[0]), "{speeds:?}");
    // An unreachable target says so instead of returning a bracket end.
    let mut r = READINGS[0];
    r.speed_m_s = 50.0;
    assert!(calibrate_head_area(&f, &r, cycles, tol).is_err());
}
