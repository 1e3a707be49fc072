//! The recordings of a run made from its trajectory: the motion-capture take, the power log and
//! the load-cell log, with their noise and dropouts; and the fin tip's lateral offset read back
//! from a take.

use super::options::quantize;
use super::signal::{hermite, linear, sample_times, slope, wrap};
use super::synth::{rng, Stream};
use super::{PoolOptions, RESOLUTION};
use crate::identify::Series;
use caudal_core::{Actuator, Trajectory, Transmission};
use caudal_lab::data::PowerLog;
use caudal_lab::{ForceLog, MotionTake, MotorChannel, PointTrack, PoseTrack};

pub(super) fn make_take(tr: &Trajectory, axial: f64, opts: &PoolOptions) -> MotionTake {
    let end = tr.t.last().copied().unwrap_or(0.0);
    let times = sample_times(0.0, opts.tracking_rate_hz, end);
    let n = times.len();
    // World velocities of the head mass centre for the Hermite interpolation.
    let vx: Vec<f64> = (0..tr.t.len())
        .map(|k| tr.yaw[k].cos() * tr.u[k] - tr.yaw[k].sin() * tr.v[k])
        .collect();
    let vy: Vec<f64> = (0..tr.t.len())
        .map(|k| tr.yaw[k].sin() * tr.u[k] + tr.yaw[k].cos() * tr.v[k])
        .collect();
    let [ox, oy, oyaw] = opts.origin;
    let (so, co) = oyaw.to_radians().sin_cos();
    let noise = &opts.noise;
    let mut r_head = rng(noise.seed, Stream::Head);
    let mut r_mark = rng(noise.seed, Stream::HeadMarker);
    let mut r_tip = rng(noise.seed, Stream::FinTip);
    let mut r_drop = rng(noise.seed, Stream::Dropouts);
    let sd = noise.position_sd_m;
    let sd_yaw = noise.yaw_sd_deg.to_radians();
    let mut head = PoseTrack {
        name: "head".into(),
        t: times.clone(),
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        yaw: Vec::with_capacity(n),
    };
    let mut mark = PointTrack {
        name: "head_marker".into(),
        t: times.clone(),
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
    };
    let mut tip = PointTrack {
        name: "fin_tip".into(),
        t: times.clone(),
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
    };
    let [mx, my] = opts.head_marker_offset_m;
    for &tq in &times {
        // Simulation frame.
        let sx = hermite(&tr.t, &tr.x, Some(&vx), tq);
        let sy = hermite(&tr.t, &tr.y, Some(&vy), tq);
        let syaw = hermite(&tr.t, &tr.yaw, Some(&tr.yaw_rate), tq);
        let lat = hermite(&tr.t, &tr.tip_lateral, None, tq);
        // Pool frame.
        let px = ox + co * sx - so * sy;
        let py = oy + so * sx + co * sy;
        let yaw = syaw + oyaw.to_radians();
        let (s, c) = yaw.sin_cos();
        let marker = [px + c * mx - s * my, py + s * mx + c * my];
        let fin = [px + c * axial - s * lat, py + s * axial + c * lat];
        let q = |v: f64| quantize(v, RESOLUTION.position_m, opts.quantize);
        head.x.push(q(px + sd * r_head.normal()));
        head.y.push(q(py + sd * r_head.normal()));
        head.yaw.push(wrap(quantize(
            wrap(yaw + sd_yaw * r_head.normal()),
            RESOLUTION.yaw_rad,
            opts.quantize,
        )));
        mark.x.push(q(marker[0] + sd * r_mark.normal()));
        mark.y.push(q(marker[1] + sd * r_mark.normal()));
        tip.x.push(q(fin[0] + sd * r_tip.normal()));
        tip.y.push(q(fin[1] + sd * r_tip.normal()));
    }
    // Dropouts: single frames per track, then the gaps in every track.
    let p = noise.dropout_fraction;
    for k in 0..n {
        let in_gap = noise
            .gaps
            .iter()
            .any(|&(s, l)| times[k] >= s && times[k] < s + l);
        let drop = [r_drop.uniform(), r_drop.uniform(), r_drop.uniform()].map(|u| in_gap || u < p);
        if drop[0] {
            head.x[k] = f64::NAN;
            head.y[k] = f64::NAN;
            head.yaw[k] = f64::NAN;
        }
        for (track, d) in [(&mut mark, drop[1]), (&mut tip, drop[2])] {
            if d {
                track.x[k] = f64::NAN;
                track.y[k] = f64::NAN;
            }
        }
    }
    MotionTake {
        frame_rate_hz: opts.tracking_rate_hz,
        bodies: vec![head],
        markers: vec![mark, tip],
    }
}

/// Electrical power of each motor at the simulation's samples: `(name, supply V, power W)`;
/// `None` when a transmission's motors cannot be told from the trajectory (tethers).
fn motor_powers(tr: &Trajectory, actuators: &[Actuator]) -> Option<Vec<(f64, Vec<f64>)>> {
    let n = tr.t.len();
    let mut out = Vec::new();
    for a in actuators {
        let theta = tr.joint_angle.get(a.body)?;
        let tau = tr.joint_torque.get(a.body)?;
        let rate: Vec<f64> = (0..n).map(|k| slope(&tr.t, theta, k)).collect();
        match a.transmission {
            Transmission::Direct => out.push((
                a.servo.supply_voltage,
                (0..n)
                    .map(|k| a.servo.electrical_power(tau[k], rate[k]))
                    .collect(),
            )),
            Transmission::Slider { .. } => {
                let mut p = [Vec::with_capacity(n), Vec::with_capacity(n)];
                for k in 0..n {
                    for (m, (t, w)) in a
                        .transmission
                        .motors(theta[k], rate[k], tau[k])
                        .into_iter()
                        .enumerate()
                    {
                        p[m].push(a.servo.electrical_power(t, w));
                    }
                }
                let [p0, p1] = p;
                out.push((a.servo.supply_voltage, p0));
                out.push((a.servo.supply_voltage, p1));
            }
            Transmission::Tether { .. } => return None,
        }
    }
    Some(out)
}

pub(super) fn make_power(
    tr: &Trajectory,
    actuators: &[Actuator],
    opts: &PoolOptions,
) -> (PowerLog, f64) {
    let end = tr.t.last().copied().unwrap_or(0.0);
    let times = sample_times(opts.power_start_offset_s, opts.power_rate_hz, end);
    let supply = actuators
        .first()
        .map(|a| a.servo.supply_voltage)
        .unwrap_or(12.0);
    let per_motor = motor_powers(tr, actuators).filter(|c| !c.is_empty());
    let single_total = per_motor.is_none();
    let (channels, split_error) = match per_motor {
        Some(ch) => {
            let mut worst = 0.0f64;
            let scale = tr
                .electrical_power
                .iter()
                .fold(0.0f64, |m, p| m.max(p.abs()))
                .max(1e-12);
            for k in 0..tr.t.len() {
                let sum: f64 = ch.iter().map(|(_, p)| p[k]).sum();
                worst = worst.max((sum - tr.electrical_power[k]).abs() / scale);
            }
            (ch, worst)
        }
        None => (vec![(supply, tr.electrical_power.clone())], 0.0),
    };
    let noise = &opts.noise;
    let mut r = rng(noise.seed, Stream::Power);
    let mut motors: Vec<MotorChannel> = channels
        .iter()
        .enumerate()
        .map(|(i, _)| MotorChannel {
            name: if single_total {
                "total".into()
            } else {
                format!("{}", i + 1)
            },
            voltage_v: Vec::with_capacity(times.len()),
            current_a: Vec::with_capacity(times.len()),
        })
        .collect();
    for &tq in &times {
        for (m, (u, p)) in motors.iter_mut().zip(&channels) {
            let pw = linear(&tr.t, p, tq);
            m.voltage_v.push(quantize(
                u + noise.voltage_sd_v * r.normal(),
                RESOLUTION.voltage_v,
                opts.quantize,
            ));
            m.current_a.push(quantize(
                pw / u + noise.current_sd_a * r.normal(),
                RESOLUTION.current_a,
                opts.quantize,
            ));
        }
    }
    (PowerLog { t: times, motors }, split_error)
}

pub(super) fn make_force(tr: &Trajectory, rate: f64, opts: &PoolOptions) -> ForceLog {
    let end = tr.t.last().copied().unwrap_or(0.0);
    let t = sample_times(0.0, rate, end);
    let mut r = rng(opts.noise.seed, Stream::Force);
    let force_n = t
        .iter()
        .map(|&tq| {
            quantize(
                linear(&tr.t, &tr.thrust, tq) / opts.lever_ratio
                    + opts.noise.force_sd_n * r.normal(),
                RESOLUTION.force_n,
                opts.quantize,
            )
        })
        .collect();
    ForceLog {
        t,
        force_n,
        lever_ratio: opts.lever_ratio,
    }
}

/// The fin tip's lateral offset in the head frame from a take: rigid body `"head"` (or the
/// first body) and marker `"fin_tip"`, frames where either is missing left out. This is what
/// the fin-tip identification (eq. 3.22) compares with the simulated `tip_lateral`.
pub fn fin_tip_lateral(take: &MotionTake) -> Option<Series> {
    let head = take
        .bodies
        .iter()
        .find(|b| b.name == "head")
        .or(take.bodies.first())?;
    let tip = take.markers.iter().find(|m| m.name == "fin_tip")?;
    let mut s = Series::default();
    for k in 0..head.t.len().min(tip.t.len()) {
        let (dx, dy) = (tip.x[k] - head.x[k], tip.y[k] - head.y[k]);
        let (sn, cs) = head.yaw[k].sin_cos();
        let lat = -sn * dx + cs * dy;
        if lat.is_finite() {
            s.t.push(head.t[k]);
            s.y.push(lat);
        }
    }
    Some(s)
}
