//! Issue 14, item 3: the bistable fish's spine end is held on the mechanism's path by a
//! constraint (a Lagrange multiplier with Baumgarte stabilisation) instead of a stiff penalty
//! spring, which took 30–40 µs steps. Guarded here: the pin holds (the end stays on the path to
//! a micrometre), the penalty model converges to the constraint as its stiffness grows (the
//! law that makes the constraint the penalty's limit), and the constraint takes far fewer steps.

use caudal_core::{Flow, Observation, Simulator, SolverStats, SpineDrive};
use caudal_robots::bistable::BistableFile;
use caudal_robots::gait::GaitKind;
use caudal_robots::{BuildOptions, RobotModel};
use std::path::Path;

fn fish(hold: &str) -> BistableFile {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/bistable-fish-wide.toml");
    let text = std::fs::read_to_string(path).expect("robot file");
    let text = text
        .replace("hold = \"constraint\"", hold)
        .replace("stiffness_n_m = 2.0e5", "");
    let mut t: toml::Table = toml::from_str(&text).expect("toml");
    t.remove("kind");
    t.try_into().expect("bistable fish")
}

/// The fish in the bistable mode, ΔL = 2 cm, and its spine-end drive.
fn bistable_model(f: &BistableFile) -> (RobotModel, SpineDrive) {
    let mut gait = f.gait.clone();
    gait.kind = GaitKind::Bistable;
    gait.delta_l_m = 0.02;
    let drive = f.drive(&gait).expect("drive");
    let m = f
        .build(&BuildOptions {
            gait,
            thrust_test: false,
            current_m_s: None,
            joint_model: None,
        })
        .expect("build");
    (m, drive)
}

/// Forward distance of the head over `[duration − 2, duration]` s, the largest offset of the
/// spine end from its target after the 1-s ramp (at the start the spine is straight, where an
/// inextensible chain cannot move its end along itself and the pin's axial row is lost), and
/// the solver statistics, for ΔL = 2 cm at 2 Hz.
fn run(f: &BistableFile, duration: f64) -> (f64, f64, SolverStats) {
    let (m, drive) = bistable_model(f);
    let end = m.fin_first_body - 1;
    let ell = f.spine.length_m / f.spine.segments as f64;
    let mut opt = m.sim.clone();
    opt.rtol = 1e-5;
    opt.atol = 1e-8;
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    sim.reset(&m.q0, &m.v0, &opt).expect("reset");
    let (mut x1, mut x0, mut off) = (0.0, f64::NAN, 0.0f64);
    sim.advance_with(duration, &mut |o: &Observation<'_>| {
        let d = o.dynamics();
        let p = d.point(end, [-ell, 0.0]);
        let h = &o.bodies()[0];
        let e = drive.to_head(drive.point(o.time()).0);
        let q = [
            h.p[0] + h.c * e[0] - h.s * e[1],
            h.p[1] + h.s * e[0] + h.c * e[1],
        ];
        if o.time() >= 1.0 {
            off = off.max((p[0] - q[0]).hypot(p[1] - q[1]));
        }
        if o.time() >= duration - 2.0 && x0.is_nan() {
            x0 = h.p[0];
        }
        x1 = h.p[0];
        Flow::Continue
    })
    .expect("run");
    (x1 - x0, off, sim.stats())
}

#[test]
fn the_constraint_holds_the_spine_end_on_the_path() {
    let (dist, off, _) = run(&fish("hold = \"constraint\""), 3.0);
    assert!(dist > 0.05, "the fish does not swim: {dist} m");
    // The 2e5-N/m penalty pin stretches by its 70-N axial load over 2e5 N/m = 0.35 mm.
    assert!(off < 2e-5, "the spine end left its path by {off} m");
}

#[test]
fn the_penalty_pin_converges_to_the_constraint() {
    let (d_con, _, s_con) = run(&fish("hold = \"constraint\""), 5.0);
    let pen = |k: f64| {
        run(
            &fish(&format!(
                "hold = \"penalty\"\nstiffness_n_m = {k:e}\ndamping_n_s_m = 50.0"
            )),
            5.0,
        )
    };
    let (d_soft, off_soft, s_stiff) = pen(2e5);
    let (d_stiff, off_stiff, _) = pen(2e6);
    let (e_soft, e_stiff) = ((d_soft - d_con).abs(), (d_stiff - d_con).abs());
    assert!(
        off_stiff < off_soft,
        "a stiffer pin strays more: {off_stiff} m against {off_soft} m"
    );
    assert!(
        e_stiff < e_soft && e_stiff < 0.01 * d_con,
        "distance {d_con} m (constraint), {d_stiff} m (2e6 N/m), {d_soft} m (2e5 N/m)"
    );
    assert!(
        3 * s_con.steps < s_stiff.steps,
        "the constraint takes {} steps, the 2e5-N/m pin {}",
        s_con.steps,
        s_stiff.steps
    );
}

#[test]
fn a_constraint_refuses_penalty_keys() {
    let f = fish("hold = \"constraint\"\ndamping_n_s_m = 50.0");
    let err = f.validate().expect_err("refused").to_string();
    assert!(err.contains("tether.damping_n_s_m"), "{err}");
    let f = fish("hold = \"penalty\"");
    let err = f.validate().expect_err("refused").to_string();
    assert!(err.contains("tether.stiffness_n_m"), "{err}");
}

/// A compliant constraint (the mechanism's stiffness at E as the pin's compliance) gives like
/// the penalty spring of the same stiffness, without the spring's fast mode.
#[test]
fn a_compliant_pin_gives_like_the_spring_of_its_stiffness() {
    let (d_con, off_con, s_con) = run(&fish("hold = \"constraint\"\nstiffness_n_m = 2e5"), 5.0);
    let (d_pen, off_pen, s_pen) = run(
        &fish("hold = \"penalty\"\nstiffness_n_m = 2e5\ndamping_n_s_m = 50.0"),
        5.0,
    );
    assert!(
        (d_con - d_pen).abs() < 5e-3 * d_pen,
        "distance {d_con} m (compliant constraint) against {d_pen} m (spring)"
    );
    // Both stretch by the axial load over the stiffness, a third of a millimetre.
    assert!(
        (off_con - off_pen).abs() < 0.2 * off_pen,
        "stretch {off_con} m against {off_pen} m"
    );
    assert!(3 * s_con.steps < s_pen.steps, "{s_con:?} against {s_pen:?}");
}

/// A probe in place of the integrator: at every step it solves one right-hand side with the
/// prepared stage matrix (a linearly implicit Euler step), evaluates the model at the step's
/// end as a Rosenbrock stage does, and solves the same right-hand side again.
struct StageProbe {
    worst: std::sync::Arc<std::sync::Mutex<f64>>,
    k: Vec<f64>,
    ys: Vec<f64>,
}

impl caudal_core::sim::method::Method for StageProbe {
    fn name(&self) -> &'static str {
        "stage-probe"
    }
    fn order(&self) -> u32 {
        1
    }
    fn error_order(&self) -> u32 {
        2
    }
    fn stage_gamma(&self) -> Option<f64> {
        Some(0.4)
    }
    fn resize(&mut self, n: usize) {
        self.k = vec![0.0; n];
        self.ys = vec![0.0; n];
    }
    fn attempt(
        &mut self,
        sys: &mut dyn caudal_core::sim::method::StageSystem,
        t: f64,
        h: f64,
        y: &[f64],
        y1: &mut [f64],
        _tol: caudal_core::sim::method::Tolerance,
    ) -> Result<f64, caudal_core::SimError> {
        let gh = 0.4 * h;
        let r: Vec<f64> = sys.f().iter().map(|f| gh * f).collect();
        self.k.copy_from_slice(&r);
        sys.stage_solve(&mut self.k, gh);
        let first = self.k.clone();
        for ((s, a), k) in self.ys.iter_mut().zip(y).zip(&first) {
            *s = a + k / 0.4;
        }
        let ys = self.ys.clone();
        sys.eval(t + h, &ys, None)?;
        self.k.copy_from_slice(&r);
        sys.stage_solve(&mut self.k, gh);
        let mut worst = self.worst.lock().expect("probe record");
        for (a, b) in first.iter().zip(&self.k) {
            *worst = worst.max((a - b).abs() / a.abs().max(1e-12));
        }
        y1.copy_from_slice(&ys);
        Ok(0.0)
    }
}

/// Regression: the stage solve read the constraint rows `J` of the latest evaluation, so each
/// stage of a Rosenbrock-W step had its own matrix (the method assumes one W per step), and
/// the bistable fish took a third more steps for less accuracy.
#[test]
fn the_stage_matrix_is_the_same_for_every_stage_of_a_step() {
    let (m, _) = bistable_model(&fish("hold = \"constraint\"\nstiffness_n_m = 2e5"));
    let mut opt = m.sim.clone();
    opt.fixed_step = Some(1e-4);
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let worst = std::sync::Arc::new(std::sync::Mutex::new(0.0));
    sim.set_method(Box::new(StageProbe {
        worst: worst.clone(),
        k: Vec::new(),
        ys: Vec::new(),
    }));
    sim.reset(&m.q0, &m.v0, &opt).expect("reset");
    for _ in 0..50 {
        sim.step().expect("step");
    }
    assert_eq!(sim.method().name(), "stage-probe");
    let worst = *worst.lock().expect("probe record");
    assert!(
        worst == 0.0,
        "the stage solve changed by {worst:e} after a stage evaluation"
    );
}
