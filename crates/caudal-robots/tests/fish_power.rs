//! The `[power]` options of the stiffness fish (issue 14, item 2): the statics eqs.
//! (4.38)–(4.44) leave open whether the plate's inertia loads the servos and which angle the
//! crank torque uses. Laws: the probe that recomputes the power reproduces the engine's power
//! when it subtracts nothing; with a massless plate the two inertia options agree; the option
//! names are checked; the printed angle changes the power only through servo A.

use caudal_core::{SimOptions, Simulator};
use caudal_robots::{
    load_robot, robot_from_table, BuildOptions, FishFile, GaitKind, GaitSpec, RobotModel,
    StaticPowerProbe, TorqueAngleSpec,
};
use std::path::{Path, PathBuf};

fn path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/stiffness-fish.toml")
}

fn fish() -> FishFile {
    match load_robot(&path())
        .expect("bundled robot file loads")
        .into_kind::<FishFile>()
    {
        Ok(f) => f,
        Err(other) => panic!("not a stiffness fish: {}", other.name()),
    }
}

fn model(f: &FishFile) -> RobotModel {
    f.build(&BuildOptions {
        gait: GaitSpec {
            kind: GaitKind::Stroke,
            amplitude_deg: 30.0,
            frequency_hz: 2.5,
            ..GaitSpec::default()
        },
        thrust_test: false,
        current_m_s: None,
        joint_model: None,
    })
    .expect("builds")
}

/// Run 2 s with `probe` observing; the trajectory before and after applying it.
fn run(
    m: RobotModel,
    probe: &StaticPowerProbe,
) -> (caudal_core::Trajectory, caudal_core::Trajectory) {
    let opt = SimOptions {
        duration: 2.0,
        ..m.sim.clone()
    };
    let mut sim = Simulator::new(m.dynamics, m.gait, m.actuators).expect("sim");
    sim.add_observer(probe.observer());
    let tr = sim.run(&m.q0, &m.v0, &opt).expect("runs");
    let mut patched = tr.clone();
    probe.apply(&mut patched);
    (tr, patched)
}

#[test]
fn probe_that_subtracts_nothing_reproduces_the_engine_power_at_every_sample() {
    let m = model(&fish());
    let probe = StaticPowerProbe::new(&m, 0.0).expect("actuated");
    let (tr, patched) = run(m, &probe);
    for k in 0..tr.t.len() {
        let (a, b) = (tr.power[k], patched.power[k]);
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
            "sample {k}: {a} vs {b}"
        );
        let (a, b) = (tr.electrical_power[k], patched.electrical_power[k]);
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
            "sample {k}: {a} vs {b}"
        );
    }
    // The trapezoid over the samples stays close to the engine's own quadrature of the work.
    let n = tr.t.len() - 1;
    let (exact, trap) = (tr.quad[n][0], patched.quad[n][0]);
    assert!((exact - trap).abs() < 0.01 * exact, "{exact} vs {trap}");
}

#[test]
fn plate_inertia_option_is_immaterial_for_a_massless_plate() {
    let mut f = fish();
    f.plate.mass_kg = 1e-12;
    f.power.plate_inertia_in_torque = false;
    let m = model(&f);
    let probe = f.power_probe(&m).expect("the option asks for the probe");
    let (tr, patched) = run(m, &probe);
    for k in 0..tr.t.len() {
        let (a, b) = (tr.power[k], patched.power[k]);
        assert!(
            (a - b).abs() <= 1e-6 * (1.0 + a.abs()),
            "sample {k}: {a} vs {b}"
        );
    }
    // With the default no probe is made: the engine's power is the file's.
    f.power.plate_inertia_in_torque = true;
    assert!(f.power_probe(&model(&f)).is_none());
}

#[test]
fn plate_inertia_changes_the_power_of_a_heavy_plate() {
    let mut f = fish();
    f.plate.mass_kg = 2.0;
    f.power.plate_inertia_in_torque = false;
    let m = model(&f);
    let probe = f.power_probe(&m).expect("probe");
    let (tr, patched) = run(m, &probe);
    let n = tr.t.len() - 1;
    assert!(
        (tr.quad[n][0] - patched.quad[n][0]).abs() > 0.05 * tr.quad[n][0],
        "a 2-kg plate's inertia is a visible part of the servo work"
    );
}

#[test]
fn printed_torque_angle_changes_the_power() {
    let mut f = fish();
    let w = |f: &FishFile| {
        let m = model(f);
        let probe = StaticPowerProbe::new(&m, 0.0).expect("actuated");
        let (tr, _) = run(m, &probe);
        tr.quad[tr.t.len() - 1][0]
    };
    let vw = w(&f);
    f.power.torque_angle = TorqueAngleSpec::Printed;
    let pr = w(&f);
    assert!(vw > 0.0 && pr > 0.0);
    assert!((vw - pr).abs() > 1e-3 * vw, "{vw} vs {pr}");
}

fn with_power(extra: &str) -> Result<caudal_robots::Robot, caudal_robots::RobotError> {
    let text = std::fs::read_to_string(path()).expect("read");
    let mut t: toml::Table = toml::from_str(&text).expect("toml");
    let power: toml::Table = toml::from_str(extra).expect("toml");
    t.insert("power".into(), toml::Value::Table(power));
    robot_from_table(t, &path())
}

#[test]
fn power_option_names_are_validated() {
    let ok = with_power("plate_inertia_in_torque = false\ntorque_angle = \"printed\"")
        .expect("known options");
    let f = ok.get::<FishFile>().expect("fish");
    assert!(!f.power.plate_inertia_in_torque);
    assert_eq!(f.power.torque_angle, TorqueAngleSpec::Printed);
    let e = with_power("torque_angle = \"sideways\"").expect_err("unknown value");
    assert!(e.to_string().contains("virtual-work"), "{e}");
    let e = with_power("plate_inertia = false").expect_err("unknown key");
    assert!(e.to_string().contains("plate_inertia"), "{e}");
}

#[test]
fn without_water_and_fin_the_static_torque_is_the_plates_inertia_alone() {
    // Nothing but its own inertia loads the plate: the dynamics' joint torque is all inertia,
    // so the statics without it (eq. 4.44 with no fluid and no cantilever load) need no power.
    let mut f = fish();
    f.fluid.density_kg_m3 = 0.0;
    f.fin.mass_kg = 1e-9;
    f.power.plate_inertia_in_torque = false;
    let m = model(&f);
    let probe = f.power_probe(&m).expect("probe");
    let (tr, patched) = run(m, &probe);
    let n = tr.t.len() - 1;
    let (with, without) = (tr.quad[n][0], patched.quad[n][0]);
    assert!(with > 0.0);
    assert!(without < 1e-3 * with, "{without} J left of {with} J");
}
