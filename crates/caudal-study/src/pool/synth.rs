//! [`synthesize_run`]: simulate a case and make its recordings, truth and conditions.

use super::recordings::{make_force, make_power, make_take};
use super::signal::round_clean;
use super::{PoolError, PoolOptions, PoolRun, PoolTruth, RunConditions, RunFiles, RunGait};
use crate::case::{run_robot, Case};
use crate::identify::Coefficient;
use caudal_core::rng::SeededRng;
use caudal_robots::{BuildOptions, Robot, RobotFile};
use std::path::PathBuf;

/// Noise streams, one per signal.
#[derive(Clone, Copy)]
pub(super) enum Stream {
    Dropouts = 1,
    Head = 2,
    HeadMarker = 3,
    FinTip = 4,
    Power = 5,
    Force = 6,
}

/// The generator of signal `s`: stream `s` of the seed.
pub(super) fn rng(seed: u64, s: Stream) -> SeededRng {
    SeededRng::stream(seed, s as u64)
}

/// Simulate `case` on `robot` and make the recordings of a pool run (see the module docs).
///
/// The case's `samples_per_cycle` is replaced by [`PoolOptions::samples_per_cycle`]; its
/// `duration_s` (or the robot file's) is the recording's length.
pub fn synthesize_run(
    robot: &Robot,
    case: &Case,
    opts: &PoolOptions,
) -> Result<PoolRun, PoolError> {
    opts.validate()?;
    let mut case = case.clone();
    case.samples_per_cycle = Some(opts.samples_per_cycle);
    let model = robot.build(&BuildOptions {
        gait: case.gait.clone(),
        thrust_test: case.thrust_test,
        current_m_s: case.current_m_s,
        joint_model: case.joint_model,
    })?;
    let actuators = model.actuators.clone();
    let out = run_robot(robot, &case)?;
    let rig = match opts.loadcell_rate_hz {
        Some(_) if !case.thrust_test => Some(run_robot(
            robot,
            &Case {
                thrust_test: true,
                ..case.clone()
            },
        )?),
        _ => None,
    };
    let tr = &out.trajectory;
    let axial = -(out.body_length - out.head_half_length);
    let take = make_take(tr, axial, opts);
    let (power, power_split_error) = make_power(tr, &actuators, opts);
    let thrust_run = if case.thrust_test {
        Some(&out)
    } else {
        rig.as_ref()
    };
    let force = match (opts.loadcell_rate_hz, thrust_run) {
        (Some(rate), Some(r)) => Some(make_force(&r.trajectory, rate, opts)),
        _ => None,
    };
    let s = &out.summary;
    let truth = PoolTruth {
        robot: robot.name().to_string(),
        thrust_test: case.thrust_test,
        speed_m_s: s.speed,
        yaw_rate_deg_s: s.yaw_rate.to_degrees(),
        turning_radius_m: s.turning_radius,
        mean_power_w: s.electrical_power,
        mechanical_power_w: s.mean_power,
        thrust_n: if force.is_some() {
            thrust_run.and_then(|r| r.summary.thrust)
        } else {
            None
        },
        fin_tip_amplitude_m: s.fin_tip_amplitude,
        cot_electrical: s.cot_electrical,
        stride_length_m: s.stride_length,
        frequency_hz: case.gait.frequency_hz,
        mass_kg: out.mass,
        body_length_m: out.body_length,
        steady: s.steady,
        window_s: s.window,
        thrust_window_s: if force.is_some() {
            thrust_run.map(|r| r.summary.window)
        } else {
            None
        },
        gait: RunGait::of(&case.gait),
        coefficients: coefficients_of(robot),
        fin_tip_axial_m: axial,
        power_split_error,
        options: opts.clone(),
    };
    let duration = tr.t.last().copied().unwrap_or(0.0);
    let conditions = RunConditions {
        robot: PathBuf::new(),
        description: None,
        duration_s: round_clean(
            case.duration_s
                .unwrap_or(robot.simulation().duration_s)
                .min(duration.max(0.0) + 1e-9),
        ),
        thrust_test: case.thrust_test,
        mass_kg: round_clean(out.mass),
        body_length_m: round_clean(out.body_length),
        lever_ratio: force.as_ref().map(|f| f.lever_ratio),
        gait: RunGait::of(&case.gait),
        files: RunFiles {
            take: "take.csv".into(),
            power: Some("power.csv".into()),
            loadcell: force.as_ref().map(|_| "loadcell.csv".into()),
        },
    };
    let mut warnings = out.warnings.clone();
    for w in rig.iter().flat_map(|r| &r.warnings) {
        if !warnings.contains(w) {
            warnings.push(w.clone());
        }
    }
    Ok(PoolRun {
        take,
        force,
        power,
        truth,
        conditions,
        warnings,
    })
}

/// The hydrodynamic coefficients of a chain robot (dotted names); none for the others.
fn coefficients_of(robot: &Robot) -> Vec<(String, f64)> {
    match robot.get::<RobotFile>() {
        Some(f) => Coefficient::ALL
            .iter()
            .map(|c| (c.name().to_string(), c.get(f)))
            .collect(),
        None => Vec::new(),
    }
}
