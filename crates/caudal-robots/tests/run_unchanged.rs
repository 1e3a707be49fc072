//! `Simulator::run` became a loop over the steppable engine in issue 12; it must give the
//! trajectories it gave before, bit for bit, for every bundled robot (1 s with each file's own
//! gait and settings, and tail N3 on the rig and with servo joints). The fixture holds, per
//! series, the bit patterns of the sum and of the last sample, and the solver statistics, as
//! the engine before issue 12 produced them (same code as `digest` below) — except the
//! stiffness fish's line, regenerated in issue 13 (item 6), whose consistent start changed it on
//! purpose: its gait starts with the joints moving, and the head now takes the impulsive
//! response instead of starting at rest (the other robots start from rest and are unchanged);
//! and again in issue 14 (item 1), whose recalibrated head drag area (0.0150 → 0.0393 m², the
//! reading that fits chapter 4 best) changes that robot on purpose; and the two bistable fish's
//! lines, regenerated in issue 14 (item 3), whose spine end is now held by a constraint
//! instead of a penalty spring (and integrated at rtol 0.02), and again when the stage solve
//! kept the constraint rows of the step's first stage for all its stages (one W per step), and
//! when the Coriolis damping entered their stage matrix, and when their samples became
//! interpolated (`sampling = "interpolate"`); and the lines of the stiffness fish, the servo N3
//! and the bistable fish once more when a step accepted right after a rejection stopped growing
//! (issue 14), the only change to their step sequences; and every line when `M q̈ = g` came
//! to be solved by the articulated-body recursion instead of a Cholesky factor of the dense
//! `M` (the same steps, rejections and evaluations for every robot: only the last bits of
//! the sums moved; `articulated_accelerations_solve_the_dense_mass_matrix` checks the solve).
//! `CAUDAL_PRINT_DIGESTS=1 cargo test --release -p caudal-robots --test run_unchanged --
//! --nocapture` prints the digests of the code as it is.

use caudal_core::Simulator;
use caudal_robots::spec::JointModel;
use caudal_robots::{load_robot, BuildOptions};
use std::path::Path;

fn digest(name: &str, rig: bool, jm: Option<JointModel>) -> String {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let r = load_robot(&dir.join(name)).expect("bundled robot");
    let m = r
        .build(&BuildOptions {
            gait: r.gait().clone(),
            thrust_test: rig,
            current_m_s: None,
            joint_model: jm,
        })
        .expect("build");
    let mut opt = m.sim.clone();
    opt.duration = 1.0;
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("run");
    let mut line = format!(
        "{name} rig={rig} servo={} n={} steps={} rejected={} rhs={} fact={}",
        jm.is_some(),
        tr.t.len(),
        tr.stats.steps,
        tr.stats.rejected,
        tr.stats.rhs_evals,
        tr.stats.factorizations
    );
    let series: [(&str, &Vec<f64>); 11] = [
        ("t", &tr.t),
        ("x", &tr.x),
        ("y", &tr.y),
        ("yaw", &tr.yaw),
        ("u", &tr.u),
        ("v", &tr.v),
        ("r", &tr.yaw_rate),
        ("p", &tr.power),
        ("pe", &tr.electrical_power),
        ("thrust", &tr.thrust),
        ("tip", &tr.tip_lateral),
    ];
    for (k, s) in series {
        let sum: f64 = s.iter().sum();
        let last = s.last().expect("samples");
        line += &format!(" {k}={:016x}/{:016x}", sum.to_bits(), last.to_bits());
    }
    let ja: f64 = tr.joint_angle.iter().flatten().sum();
    let jt: f64 = tr.joint_torque.iter().flatten().sum();
    // The four quadratures of before issue 13 (the power balance's came after).
    let q: f64 = tr.quad.iter().flat_map(|q| q[..4].iter()).sum();
    line += &format!(
        " ja={:016x} jt={:016x} quad={:016x} shapes={}",
        ja.to_bits(),
        jt.to_bits(),
        q.to_bits(),
        tr.shapes.len()
    );
    line
}

#[test]
fn run_gives_the_trajectories_of_before_the_steppable_engine_bit_for_bit() {
    let fixture = include_str!("fixtures/trajectories_before_issue12.txt");
    let mut checked = 0;
    for want in fixture.lines().filter(|l| !l.trim().is_empty()) {
        let mut words = want.split_whitespace();
        let name = words.next().expect("robot");
        let rig = words.next() == Some("rig=true");
        let servo = words.next() == Some("servo=true");
        let got = digest(name, rig, servo.then_some(JointModel::Servo));
        if std::env::var_os("CAUDAL_PRINT_DIGESTS").is_some() {
            println!("{got}");
            continue;
        }
        assert_eq!(got, want, "{name} rig={rig} servo={servo}");
        checked += 1;
    }
    assert_eq!(checked, 9, "every bundled robot and the two N3 variants");
}
