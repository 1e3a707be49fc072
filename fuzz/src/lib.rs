//! Checks shared by the fuzz targets: what every successfully read recording must satisfy,
//! and the comparison of a recording with its write→read round trip.

use caudal_lab::{ForceLog, MotionTake, PointTrack, PoseTrack, PowerLog, Recording};
use std::f64::consts::PI;

/// Text from fuzz bytes: UTF-8 as is, anything else the way `read_*` would see it.
pub fn text(data: &[u8]) -> String {
    String::from_utf8_lossy(data).into_owned()
}

fn times_ok(t: &[f64]) {
    assert!(t.iter().all(|t| t.is_finite()), "non-finite time");
    assert!(t.windows(2).all(|w| w[0] < w[1]), "time not increasing");
}

fn values_ok(v: &[f64], n: usize, what: &str) {
    assert_eq!(v.len(), n, "{what}: length");
    assert!(v.iter().all(|x| !x.is_infinite()), "{what}: infinite value");
}

fn yaw_ok(v: &[f64]) {
    assert!(
        v.iter().all(|y| y.is_nan() || (*y > -PI && *y <= PI)),
        "yaw outside (−π, π]"
    );
}

/// Invariants of a pose track.
pub fn pose_ok(p: &PoseTrack) {
    times_ok(&p.t);
    values_ok(&p.x, p.t.len(), "x");
    values_ok(&p.y, p.t.len(), "y");
    values_ok(&p.yaw, p.t.len(), "yaw");
    yaw_ok(&p.yaw);
}

fn point_ok(p: &PointTrack) {
    times_ok(&p.t);
    values_ok(&p.x, p.t.len(), "x");
    values_ok(&p.y, p.t.len(), "y");
}

/// Invariants of a motion take.
pub fn take_ok(m: &MotionTake) {
    assert!(
        m.frame_rate_hz.is_finite() && m.frame_rate_hz >= 0.0,
        "frame rate"
    );
    m.bodies.iter().for_each(pose_ok);
    m.markers.iter().for_each(point_ok);
}

/// Invariants of a force log.
pub fn force_ok(f: &ForceLog) {
    times_ok(&f.t);
    values_ok(&f.force_n, f.t.len(), "force");
    assert!(
        f.lever_ratio.is_finite() && f.lever_ratio > 0.0,
        "lever ratio"
    );
    let _ = f.thrust_n();
}

/// Invariants of a power log.
pub fn power_ok(p: &PowerLog) {
    times_ok(&p.t);
    assert!(!p.motors.is_empty(), "no motors");
    for m in &p.motors {
        values_ok(&m.voltage_v, p.t.len(), "voltage");
        values_ok(&m.current_a, p.t.len(), "current");
    }
    let _ = p.total_power_w();
}

/// Invariants of any recording.
pub fn recording_ok(r: &Recording) {
    match r {
        Recording::Motion(m) => take_ok(m),
        Recording::Force(f) => force_ok(f),
        Recording::Power(p) => power_ok(p),
    }
}

fn angle_close(a: f64, b: f64) -> bool {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d) <= 1e-9
}

/// Same length, NaN in the same places, the rest equal (or, with `angles`, equal angles).
pub fn same(a: &[f64], b: &[f64], angles: bool, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.is_nan(), y.is_nan(), "{what}[{k}]: {x} vs {y}");
        if !x.is_nan() {
            let ok = if angles { angle_close(*x, *y) } else { x == y };
            assert!(ok, "{what}[{k}]: {x} vs {y}");
        }
    }
}

/// A pose track and its round trip agree.
pub fn same_pose(a: &PoseTrack, b: &PoseTrack) {
    assert_eq!(a.name, b.name, "name");
    same(&a.t, &b.t, false, "t");
    same(&a.x, &b.x, false, "x");
    same(&a.y, &b.y, false, "y");
    same(&a.yaw, &b.yaw, true, "yaw");
}

/// A take and its round trip agree.
pub fn same_take(a: &MotionTake, b: &MotionTake) {
    assert_eq!(a.frame_rate_hz, b.frame_rate_hz, "frame rate");
    assert_eq!(a.bodies.len(), b.bodies.len(), "bodies");
    assert_eq!(a.markers.len(), b.markers.len(), "markers");
    a.bodies
        .iter()
        .zip(&b.bodies)
        .for_each(|(x, y)| same_pose(x, y));
    for (x, y) in a.markers.iter().zip(&b.markers) {
        assert_eq!(x.name, y.name, "marker name");
        same(&x.t, &y.t, false, "t");
        same(&x.x, &y.x, false, "x");
        same(&x.y, &y.y, false, "y");
    }
}
