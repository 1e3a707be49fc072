//! Recovery tests of `caudal_lab::analysis` on synthetic pool recordings: a robot swimming a
//! known circle (or a straight line) with yaw wobble, lateral head oscillation and a beating
//! fin tip, tracked at 120 Hz with millimetre noise, dropped frames and gaps; a load-cell log
//! with a 2f ripple; a 50 Hz power log on its own clock. Every check is a law or a recovery
//! within the stated uncertainty, never a number copied from a run.

use std::f64::consts::PI;

use caudal_lab::analysis::{
    analyze, circle_fit, combine_runs, detect_cycles, filtered_velocity, fin_tip_lateral,
    AnalysisSettings, Metrics,
};
use caudal_lab::data::PowerLog;
use caudal_lab::{Estimate, ForceLog, LabError, MotionTake, MotorChannel, PointTrack, PoseTrack};

// The workspace's seeded generator (uniform and Box–Muller normals).
use caudal_core::rng::SeededRng as Rng;

fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w - 2.0 * PI
    } else {
        w
    }
}

// ---------------------------------------------------------------------------------------------
// The synthetic swimmer.

#[derive(Clone)]
struct Swim {
    seed: u64,
    duration_s: f64,
    rate_hz: f64,
    beat_hz: f64,
    speed_m_s: f64,
    /// Time constant of the start from rest, s.
    ramp_s: f64,
    /// Turning radius (counter-clockwise), m; `None` for straight.
    radius_m: Option<f64>,
    yaw_wobble_rad: f64,
    head_lateral_m: f64,
    surge_m: f64,
    fin_length_m: f64,
    fin_amplitude_m: f64,
    pos_noise_m: f64,
    yaw_noise_rad: f64,
    drop_prob: f64,
    /// (start, length) of dropouts in both the body and the fin tip, s.
    gaps: Vec<(f64, f64)>,
    with_fin: bool,
}

impl Swim {
    fn circle(seed: u64) -> Self {
        Swim {
            seed,
            duration_s: 30.0,
            rate_hz: 120.0,
            beat_hz: 1.3,
            speed_m_s: 0.3,
            ramp_s: 0.8,
            radius_m: Some(1.5),
            yaw_wobble_rad: 10f64.to_radians(),
            head_lateral_m: 0.01,
            surge_m: 0.002,
            fin_length_m: 0.3,
            fin_amplitude_m: 0.05,
            pos_noise_m: 0.002,
            yaw_noise_rad: 0.5f64.to_radians(),
            drop_prob: 0.02,
            gaps: vec![(5.0, 0.05), (12.0, 0.5)],
            with_fin: true,
        }
    }

    fn yaw_rate_deg_s(&self) -> f64 {
        self.radius_m
            .map_or(0.0, |r| (self.speed_m_s / r).to_degrees())
    }

    /// Arc length along the mean path at time t.
    fn arc(&self, t: f64) -> f64 {
        let tau = self.ramp_s;
        let ramp = if tau > 0.0 {
            t - tau * (1.0 - (-t / tau).exp())
        } else {
            t
        };
        self.speed_m_s * ramp + self.surge_m * (2.0 * PI * 2.0 * self.beat_hz * t).sin()
    }

    /// Mean-path position and heading.
    fn mean_pose(&self, t: f64) -> (f64, f64, f64) {
        let (x0, y0) = (-1.0, -0.5);
        let s = self.arc(t);
        match self.radius_m {
            Some(r) => {
                let th = s / r;
                (x0 + r * th.sin(), y0 + r * (1.0 - th.cos()), th)
            }
            None => (x0 + s, y0, 0.0),
        }
    }

    fn take(&self) -> MotionTake {
        let mut rng = Rng::new(self.seed);
        let n = (self.duration_s * self.rate_hz).round() as usize;
        let w = 2.0 * PI * self.beat_hz;
        let mut body = PoseTrack {
            name: "Robot".into(),
            ..Default::default()
        };
        let mut tip = PointTrack {
            name: "Tail:Tip".into(),
            ..Default::default()
        };
        let mut nose = PointTrack {
            name: "Robot:Marker1".into(),
            ..Default::default()
        };
        for k in 0..n {
            let t = k as f64 / self.rate_hz;
            let (cx, cy, psi0) = self.mean_pose(t);
            let lat = self.head_lateral_m * (w * t + 0.7).sin();
            let hx = cx - psi0.sin() * lat;
            let hy = cy + psi0.cos() * lat;
            let yaw = psi0 + self.yaw_wobble_rad * (w * t).sin();
            let eta = self.fin_amplitude_m * (w * t - 1.0).sin();
            let (s, c) = yaw.sin_cos();
            let tx = hx - self.fin_length_m * c - eta * s;
            let ty = hy - self.fin_length_m * s + eta * c;
            let in_gap = self.gaps.iter().any(|&(a, l)| t >= a && t < a + l);
            let body_drop = in_gap || rng.uniform() < self.drop_prob;
            let tip_drop = in_gap || rng.uniform() < self.drop_prob;
            let (nx, ny) = (rng.normal(), rng.normal());
            let ny_yaw = rng.normal();
            let (tnx, tny) = (rng.normal(), rng.normal());
            body.t.push(t);
            tip.t.push(t);
            nose.t.push(t);
            if body_drop {
                body.x.push(f64::NAN);
                body.y.push(f64::NAN);
                body.yaw.push(f64::NAN);
                nose.x.push(f64::NAN);
                nose.y.push(f64::NAN);
            } else {
                body.x.push(hx + self.pos_noise_m * nx);
                body.y.push(hy + self.pos_noise_m * ny);
                body.yaw.push(wrap(yaw + self.yaw_noise_rad * ny_yaw));
                nose.x.push(hx + 0.05 * c + self.pos_noise_m * nx);
                nose.y.push(hy + 0.05 * s + self.pos_noise_m * ny);
            }
            if tip_drop {
                tip.x.push(f64::NAN);
                tip.y.push(f64::NAN);
            } else {
                tip.x.push(tx + self.pos_noise_m * tnx);
                tip.y.push(ty + self.pos_noise_m * tny);
            }
        }
        let mut markers = vec![nose];
        if self.with_fin {
            markers.push(tip);
        }
        MotionTake {
            frame_rate_hz: self.rate_hz,
            bodies: vec![body],
            markers,
        }
    }
}

fn mirrored(take: &MotionTake) -> MotionTake {
    let mut m = take.clone();
    for b in &mut m.bodies {
        b.y.iter_mut().for_each(|y| *y = -*y);
        b.yaw.iter_mut().for_each(|a| *a = -*a);
    }
    for p in &mut m.markers {
        p.y.iter_mut().for_each(|y| *y = -*y);
    }
    m
}

const THRUST_N: f64 = 0.6;
const LEVER: f64 = 2.5;

/// Load-cell log at 200 Hz: thrust rising to `THRUST_N` with a 2f ripple, noise, dropouts.
fn force_log(seed: u64, duration_s: f64, beat_hz: f64) -> ForceLog {
    let mut rng = Rng::new(seed.wrapping_add(1000));
    let n = (duration_s * 200.0) as usize;
    let mut log = ForceLog {
        lever_ratio: LEVER,
        ..Default::default()
    };
    for k in 0..n {
        let t = 0.013 + k as f64 / 200.0;
        let thrust = THRUST_N * (1.0 - (-t / 0.5).exp())
            + 0.3 * (2.0 * PI * 2.0 * beat_hz * t + 0.4).sin()
            + 0.03 * rng.normal();
        log.t.push(t);
        log.force_n.push(if rng.uniform() < 0.01 {
            f64::NAN
        } else {
            thrust / LEVER
        });
    }
    log
}

const POWER_W: f64 = 3.5;

/// Two-motor power log at 50 Hz on its own clock (starting at `t0`), start-up transient, 2f
/// ripple, noise on voltage and current, a few dropped samples.
fn power_log(seed: u64, t0: f64, duration_s: f64, beat_hz: f64) -> PowerLog {
    let mut rng = Rng::new(seed.wrapping_add(2000));
    let n = (duration_s * 50.0) as usize;
    let mut log = PowerLog {
        t: Vec::new(),
        motors: vec![
            MotorChannel {
                name: "1".into(),
                ..Default::default()
            },
            MotorChannel {
                name: "2".into(),
                ..Default::default()
            },
        ],
    };
    let w2 = 2.0 * PI * 2.0 * beat_hz;
    for k in 0..n {
        let tl = k as f64 / 50.0;
        let on = 1.0 - (-tl / 0.4).exp();
        let p = [
            on * (2.0 + 0.8 * (w2 * tl + 0.3).sin()),
            on * (1.5 + 0.5 * (w2 * tl + 1.1).sin()),
        ];
        log.t.push(t0 + tl);
        let drop = rng.uniform() < 0.01;
        for (ch, pm) in log.motors.iter_mut().zip(p) {
            let u = 11.1 + 0.02 * rng.normal();
            let i = pm / 11.1 + 0.01 * rng.normal();
            ch.voltage_v.push(if drop { f64::NAN } else { u });
            ch.current_a.push(i);
        }
    }
    log
}

/// `est` covers `truth` and is informative (`0 < u < max_rel × |truth|`).
fn check(name: &str, est: Option<Estimate>, truth: f64, max_rel: f64) -> Estimate {
    let e = est.unwrap_or_else(|| panic!("{name}: no estimate"));
    let err = e.value - truth;
    eprintln!(
        "{name:>22}: truth {truth:>10.5}  est {:>10.5} ± {:<9.5} (n = {:>2})  error {:>+9.5} = {:>5.2} u, u = {:.2} % of truth",
        e.value,
        e.uncertainty,
        e.samples,
        err,
        err.abs() / e.uncertainty,
        100.0 * e.uncertainty / truth.abs()
    );
    assert!(
        err.abs() <= e.uncertainty,
        "{name}: {} ± {} misses {truth}",
        e.value,
        e.uncertainty
    );
    assert!(e.uncertainty > 0.0, "{name}: zero uncertainty");
    assert!(
        e.uncertainty < max_rel * truth.abs(),
        "{name}: uncertainty {} is more than {} of {truth}",
        e.uncertainty,
        max_rel
    );
    e
}

fn settings() -> AnalysisSettings {
    AnalysisSettings {
        mass_kg: Some(1.8),
        body_length_m: Some(0.45),
        ..Default::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Recovery.

#[test]
fn circle_swim_recovers_every_metric_within_its_uncertainty() {
    for seed in 0..4u64 {
        eprintln!("seed {seed}");
        let swim = Swim::circle(seed);
        let take = swim.take();
        let force = force_log(seed, 20.0, swim.beat_hz);
        let power = power_log(seed, 3.37, 25.0, swim.beat_hz);
        let s = settings();
        let m = analyze(Some(&take), Some(&force), Some(&power), &s).unwrap();
        for n in &m.notes {
            eprintln!("    note: {n}");
        }
        let f = check("frequency_hz", m.frequency_hz, swim.beat_hz, 0.1);
        let u = check("speed_m_s", m.speed_m_s, swim.speed_m_s, 0.1);
        check(
            "speed_bl_s",
            m.speed_bl_s,
            swim.speed_m_s / s.body_length_m.unwrap(),
            0.1,
        );
        check(
            "yaw_rate_deg_s",
            m.yaw_rate_deg_s,
            swim.yaw_rate_deg_s(),
            0.1,
        );
        check(
            "turning_radius_m",
            m.turning_radius_m,
            swim.radius_m.unwrap(),
            0.1,
        );
        check(
            "fin_tip_amplitude_m",
            m.fin_tip_amplitude_m,
            swim.fin_amplitude_m,
            0.1,
        );
        let thrust = check("thrust_n", m.thrust_n, THRUST_N, 0.1);
        let p = check("mean_power_w", m.mean_power_w, POWER_W, 0.1);
        let mass = s.mass_kg.unwrap();
        check(
            "cot",
            m.cot,
            POWER_W / (mass * s.gravity_m_s2 * swim.speed_m_s),
            0.2,
        );
        check(
            "cot_j_per_m_kg",
            m.cot_j_per_m_kg,
            POWER_W / (mass * swim.speed_m_s),
            0.2,
        );
        check(
            "stride_length_m",
            m.stride_length_m,
            swim.speed_m_s / swim.beat_hz,
            0.1,
        );
        assert!(thrust.samples >= 10 && p.samples >= 10);

        // Derived metrics follow their definitions and first-order propagation.
        let cot = m.cot.unwrap();
        let expect = p.value / (mass * s.gravity_m_s2 * u.value);
        assert!((cot.value - expect).abs() < 1e-12 * expect);
        let rel = ((p.uncertainty / p.value).powi(2) + (u.uncertainty / u.value).powi(2)).sqrt();
        assert!((cot.uncertainty - expect * rel).abs() < 1e-9 * expect);
        let cj = m.cot_j_per_m_kg.unwrap();
        assert!((cj.value - cot.value * s.gravity_m_s2).abs() < 1e-12 * cj.value);
        let stride = m.stride_length_m.unwrap();
        assert!((stride.value - u.value / f.value).abs() < 1e-12);

        // Steady window: after the start from rest (speed deficit e^(−t/τ) below ~10 %), to
        // the end; the cycle count matches the window and the beat.
        let (a, b) = (m.steady_from_s.unwrap(), m.steady_to_s.unwrap());
        assert!(
            a >= swim.ramp_s * 10f64.ln() && a <= 6.0,
            "steady from {a} s"
        );
        assert!(b > swim.duration_s - 1.5 && b <= swim.duration_s);
        let expected = (b - a) * swim.beat_hz;
        assert!(
            (m.cycles as f64) <= expected + 0.5 && (m.cycles as f64) >= expected - 3.0,
            "{} cycles in {a}–{b} s at {} Hz (the 0.5 s gap drops up to 2)",
            m.cycles,
            swim.beat_hz
        );
        assert!(
            m.notes.iter().any(|n| n.contains("Tail:Tip")),
            "{:?}",
            m.notes
        );
        assert!(m.notes.iter().any(|n| n.contains("excluded")));
    }
}

#[test]
fn straight_swimming_has_no_turning_radius() {
    let mut swim = Swim::circle(11);
    swim.radius_m = None;
    let m = analyze(Some(&swim.take()), None, None, &settings()).unwrap();
    assert!(m.turning_radius_m.is_none());
    assert!(
        m.notes.iter().any(|n| n.contains("straight swimming")),
        "{:?}",
        m.notes
    );
    let w = m.yaw_rate_deg_s.unwrap();
    assert!(w.value.abs() <= w.uncertainty, "{w:?}");
    check("speed_m_s (straight)", m.speed_m_s, swim.speed_m_s, 0.1);
    check("frequency_hz (straight)", m.frequency_hz, swim.beat_hz, 0.1);
}

#[test]
fn mirroring_flips_yaw_rate_and_keeps_radius_speed_amplitude() {
    let take = Swim::circle(5).take();
    let mirror = mirrored(&take);
    // Tiled cycles do not depend on the sign of the signal: the mirror image is exact.
    let tiled = AnalysisSettings {
        frequency_hz: Some(1.3),
        ..settings()
    };
    let a = analyze(Some(&take), None, None, &tiled).unwrap();
    let b = analyze(Some(&mirror), None, None, &tiled).unwrap();
    let (wa, wb) = (a.yaw_rate_deg_s.unwrap(), b.yaw_rate_deg_s.unwrap());
    assert!(wa.value > 0.0 && wb.value < 0.0);
    assert!((wa.value + wb.value).abs() < 1e-9 * wa.value.abs());
    assert!((wa.uncertainty - wb.uncertainty).abs() < 1e-9 * wa.uncertainty);
    for (name, x, y) in [
        ("radius", a.turning_radius_m, b.turning_radius_m),
        ("speed", a.speed_m_s, b.speed_m_s),
        ("amplitude", a.fin_tip_amplitude_m, b.fin_tip_amplitude_m),
    ] {
        let (x, y) = (x.unwrap(), y.unwrap());
        assert!(
            (x.value - y.value).abs() < 1e-9 * x.value.abs()
                && (x.uncertainty - y.uncertainty).abs() < 1e-9 * x.uncertainty,
            "{name}: {x:?} vs {y:?}"
        );
    }
    assert_eq!(a.cycles, b.cycles);
    // Detected cycles start at up-crossings, which the mirror turns into down-crossings: the
    // cycles shift by half a beat, and the results agree within their uncertainties.
    let s = settings();
    let a = analyze(Some(&take), None, None, &s).unwrap();
    let b = analyze(Some(&mirror), None, None, &s).unwrap();
    let (wa, wb) = (a.yaw_rate_deg_s.unwrap(), b.yaw_rate_deg_s.unwrap());
    assert!(wa.value > 0.0 && wb.value < 0.0);
    assert!((wa.value + wb.value).abs() <= wa.uncertainty.min(wb.uncertainty));
    for (name, x, y) in [
        ("radius", a.turning_radius_m, b.turning_radius_m),
        ("speed", a.speed_m_s, b.speed_m_s),
        ("amplitude", a.fin_tip_amplitude_m, b.fin_tip_amplitude_m),
        ("frequency", a.frequency_hz, b.frequency_hz),
    ] {
        let (x, y) = (x.unwrap(), y.unwrap());
        assert!(
            (x.value - y.value).abs() <= x.uncertainty.min(y.uncertainty),
            "{name}: {x:?} vs {y:?}"
        );
    }
}

#[test]
fn without_a_fin_marker_cycles_come_from_the_yaw_wobble() {
    let mut swim = Swim::circle(3);
    swim.with_fin = false;
    let m = analyze(Some(&swim.take()), None, None, &settings()).unwrap();
    assert!(m.fin_tip_amplitude_m.is_none());
    assert!(
        m.notes
            .iter()
            .any(|n| n.contains("fin-tip marker not found")),
        "{:?}",
        m.notes
    );
    assert!(m.notes.iter().any(|n| n.contains("yaw wobble")));
    check("frequency_hz (yaw)", m.frequency_hz, swim.beat_hz, 0.1);
    check("speed_m_s (yaw)", m.speed_m_s, swim.speed_m_s, 0.1);
    check("turning_radius_m (yaw)", m.turning_radius_m, 1.5, 0.1);
}

#[test]
fn given_frequency_tiles_cycles_and_is_reported_exactly() {
    let swim = Swim::circle(4);
    let s = AnalysisSettings {
        frequency_hz: Some(swim.beat_hz),
        fin_marker: Some("tail:tip".into()),
        ..settings()
    };
    let m = analyze(Some(&swim.take()), None, None, &s).unwrap();
    let f = m.frequency_hz.unwrap();
    assert_eq!(f.value, swim.beat_hz);
    assert_eq!(f.uncertainty, 0.0);
    check("speed_m_s (given f)", m.speed_m_s, swim.speed_m_s, 0.1);
    check(
        "fin_tip_amplitude_m (given f)",
        m.fin_tip_amplitude_m,
        swim.fin_amplitude_m,
        0.1,
    );
    assert!(!m.notes.iter().any(|n| n.contains("differs")));
    // A wrong frequency is flagged.
    let wrong = AnalysisSettings {
        frequency_hz: Some(1.0),
        ..settings()
    };
    let m = analyze(Some(&swim.take()), None, None, &wrong).unwrap();
    assert!(
        m.notes.iter().any(|n| n.contains("differs")),
        "{:?}",
        m.notes
    );
}

#[test]
fn logs_keep_their_own_time_base() {
    // The same power log on a clock 1000 s later gives the same power: nothing is aligned to
    // the tracking's times.
    let swim = Swim::circle(6);
    let take = swim.take();
    let s = settings();
    let a = analyze(
        Some(&take),
        None,
        Some(&power_log(6, 0.0, 25.0, swim.beat_hz)),
        &s,
    )
    .unwrap();
    let b = analyze(
        Some(&take),
        None,
        Some(&power_log(6, 1000.0, 25.0, swim.beat_hz)),
        &s,
    )
    .unwrap();
    let (pa, pb) = (a.mean_power_w.unwrap(), b.mean_power_w.unwrap());
    assert!(
        (pa.value - pb.value).abs() < 1e-6 * pa.value,
        "{pa:?} {pb:?}"
    );
    check("mean_power_w (offset clock)", Some(pb), POWER_W, 0.1);
}

#[test]
fn force_only_without_frequency_averages_pairs_of_ripple_cycles() {
    let log = force_log(8, 20.0, 1.3);
    let m = analyze(None, Some(&log), None, &AnalysisSettings::default()).unwrap();
    check("thrust_n (force only)", m.thrust_n, THRUST_N, 0.1);
    assert!(m.frequency_hz.is_none() && m.speed_m_s.is_none());
    assert!(m.notes.iter().any(|n| n.contains("ripple")));
    // With the beat frequency known, the same log gives a consistent thrust.
    let s = AnalysisSettings {
        frequency_hz: Some(1.3),
        ..Default::default()
    };
    let k = analyze(None, Some(&log), None, &s).unwrap();
    let (a, b) = (m.thrust_n.unwrap(), k.thrust_n.unwrap());
    assert!((a.value - b.value).abs() <= a.uncertainty.max(b.uncertainty));
}

#[test]
fn a_run_that_never_settles_says_so() {
    let mut swim = Swim::circle(9);
    swim.ramp_s = 20.0; // still accelerating by ~6 % per beat at the end of the 10 s take
    swim.duration_s = 10.0;
    swim.gaps.clear();
    let m = analyze(Some(&swim.take()), None, None, &settings()).unwrap();
    assert!(m.steady_from_s.is_none() && m.steady_to_s.is_none());
    assert!(
        m.notes.iter().any(|n| n.contains("never steady")),
        "{:?}",
        m.notes
    );
}

// ---------------------------------------------------------------------------------------------
// Helpers.

#[test]
fn filtered_velocity_follows_the_swimmer_and_leaves_long_gaps_empty() {
    let swim = Swim::circle(2);
    let take = swim.take();
    let v = filtered_velocity(&take.bodies[0], &AnalysisSettings::default()).unwrap();
    assert_eq!(v.t.len(), take.bodies[0].t.len());
    assert_eq!(v.speed_m_s.len(), v.t.len());
    // Default cutoff = 3 × the detected beat.
    assert!(
        (v.cutoff_hz - 3.0 * swim.beat_hz).abs() < 0.1,
        "{}",
        v.cutoff_hz
    );
    // NaN inside the 0.5 s gap, finite in the bridged 0.05 s one.
    let at = |t: f64| (t * swim.rate_hz).round() as usize;
    assert!(v.speed_m_s[at(12.25)].is_nan());
    assert!(v.speed_m_s[at(5.02)].is_finite());
    // The mean over whole beats in the steady part recovers speed and yaw rate. The head's
    // lateral oscillation adds to the instantaneous speed, so allow its share.
    let (a, b) = (at(15.0), at(15.0 + 10.0 / swim.beat_hz));
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let sp = mean(&v.speed_m_s[a..b]);
    let w = mean(&v.yaw_rate_rad_s[a..b]).to_degrees();
    assert!((sp - swim.speed_m_s).abs() < 0.05 * swim.speed_m_s, "{sp}");
    assert!(
        (w - swim.yaw_rate_deg_s()).abs() < 0.03 * swim.yaw_rate_deg_s(),
        "{w}"
    );
}

#[test]
fn fin_tip_lateral_is_the_offset_across_the_body_axis() {
    let body = PoseTrack {
        name: "b".into(),
        t: vec![0.0, 1.0, 2.0],
        x: vec![1.0, 1.0, f64::NAN],
        y: vec![2.0, 2.0, 2.0],
        yaw: vec![0.0, PI / 2.0, 0.0],
    };
    let tip = PointTrack {
        name: "tip".into(),
        t: vec![0.0, 1.0, 2.0],
        x: vec![0.7, 1.05, 0.7],
        y: vec![2.04, 1.7, 2.0],
    };
    let eta = fin_tip_lateral(&body, &tip);
    assert!((eta[0] - 0.04).abs() < 1e-12); // heading +x: left is +y
    assert!((eta[1] + 0.05).abs() < 1e-12); // heading +y: left is −x
    assert!(eta[2].is_nan());
    // On a different time base the tip is interpolated onto the body's stamps.
    let tip2 = PointTrack {
        name: "tip".into(),
        t: vec![-0.5, 0.5, 1.5],
        x: vec![0.7, 0.7, 0.7],
        y: vec![2.0, 2.08, 2.16],
    };
    let eta = fin_tip_lateral(&body, &tip2);
    assert!((eta[0] - 0.04).abs() < 1e-12);
    assert!(fin_tip_lateral(&PoseTrack::default(), &tip).is_empty());
}

#[test]
fn circle_fit_is_exact_on_noiseless_points() {
    for &(cx, cy, r, arc) in &[
        (0.0, 0.0, 1.0, 2.0 * PI),
        (3.5, -2.0, 1.5, PI / 3.0),
        (100.0, 250.0, 0.2, PI / 2.0),
        (-1.0, 0.4, 40.0, 0.2),
    ] {
        let n = 37;
        let (x, y): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|k| {
                let a = 0.3 + arc * k as f64 / (n - 1) as f64;
                (cx + r * a.cos(), cy + r * a.sin())
            })
            .unzip();
        let (fx, fy, fr) = circle_fit(&x, &y).unwrap();
        let tol = 1e-8 * r.max(1.0);
        assert!(
            (fx - cx).abs() < tol && (fy - cy).abs() < tol && (fr - r).abs() < tol,
            "{cx} {cy} {r}: {fx} {fy} {fr}"
        );
    }
    // Noisy points on a short arc: the geometric refinement beats the algebraic bias.
    let mut rng = Rng::new(1);
    let (x, y): (Vec<f64>, Vec<f64>) = (0..400)
        .map(|k| {
            let a = PI * k as f64 / 399.0 / 2.0;
            (
                2.0 * a.cos() + 0.003 * rng.normal(),
                2.0 * a.sin() + 0.003 * rng.normal(),
            )
        })
        .unzip();
    let (_, _, r) = circle_fit(&x, &y).unwrap();
    assert!((r - 2.0).abs() < 0.005, "{r}");
    // Degenerate input.
    assert!(circle_fit(&[], &[]).is_none());
    assert!(circle_fit(&[0.0, 1.0], &[0.0, 1.0]).is_none());
    assert!(circle_fit(&[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 2.0, 3.0]).is_none());
    assert!(circle_fit(&[f64::NAN; 5], &[1.0; 5]).is_none());
}

#[test]
fn cycles_are_found_with_the_right_count_and_period() {
    let f = 1.7;
    let rate = 100.0;
    let mut rng = Rng::new(3);
    let n = (10.6 / f * rate) as usize;
    let t: Vec<f64> = (0..n).map(|k| k as f64 / rate).collect();
    // A trough at t = 0, up-crossings at (k + ¼)/f, a drift and noise.
    let sig: Vec<f64> = t
        .iter()
        .map(|&t| -(2.0 * PI * f * t).cos() + 0.4 * t + 0.05 * rng.normal())
        .collect();
    let c = detect_cycles(&t, &sig, None);
    assert_eq!(c.len(), 10, "{c:?}");
    for (k, &(a, b)) in c.iter().enumerate() {
        assert!(((b - a) * f - 1.0).abs() < 0.02, "period {}", b - a);
        assert!((a * f - (k as f64 + 0.25)).abs() < 0.02, "start {a}");
    }
    // A fixed period tiles whole windows.
    let c = detect_cycles(&t, &sig, Some(f));
    assert_eq!(c.len(), 10);
    assert!(c.iter().all(|&(a, b)| ((b - a) * f - 1.0).abs() < 1e-12));
    // A gap splits the signal: no cycle spans it.
    let mut gappy = sig.clone();
    let (g0, g1) = (3.1 / f, 3.9 / f);
    for (v, &ti) in gappy.iter_mut().zip(&t) {
        if ti > g0 && ti < g1 {
            *v = f64::NAN;
        }
    }
    let c = detect_cycles(&t, &gappy, None);
    assert!(c.iter().all(|&(a, b)| b <= g0 || a >= g1), "{c:?}");
    assert!(c.len() >= 7);
    // Pure noise of small data or nothing at all gives no cycles, and no panic.
    assert!(detect_cycles(&[], &[], None).is_empty());
    assert!(detect_cycles(&[0.0], &[1.0], None).is_empty());
    assert!(detect_cycles(&t, &vec![f64::NAN; t.len()], None).is_empty());
    assert!(detect_cycles(&t, &sig, Some(0.0)).is_empty());
    assert!(detect_cycles(&t, &vec![1.0; t.len()], None).is_empty());
}

// ---------------------------------------------------------------------------------------------
// Runs and the uncertainty rule.

fn run_with(speed: Estimate) -> Metrics {
    Metrics {
        speed_m_s: Some(speed),
        cycles: 10,
        notes: vec!["a note".into()],
        ..Default::default()
    }
}

#[test]
fn combining_identical_runs_adds_no_spread() {
    let m = analyze(Some(&Swim::circle(7).take()), None, None, &settings()).unwrap();
    let c = combine_runs(&[m.clone(), m.clone(), m.clone()]);
    for ((key, a), (_, b)) in m.entries().into_iter().zip(c.entries()) {
        match (a, b) {
            (Some(a), Some(b)) => {
                assert!((a.value - b.value).abs() <= 1e-12 * a.value.abs(), "{key}");
                assert!(
                    (a.uncertainty - b.uncertainty).abs() <= 1e-12 * a.uncertainty,
                    "{key}: spread added"
                );
                assert_eq!(b.samples, 3);
            }
            (None, None) => {}
            _ => panic!("{key}: presence changed"),
        }
    }
    assert_eq!(c.cycles, 3 * m.cycles);
    assert!(c.notes.iter().any(|n| n.starts_with("run 3: ")));
}

#[test]
fn combining_different_runs_takes_the_larger_of_spread_and_own_uncertainty() {
    let e = |v: f64, u: f64| Estimate {
        value: v,
        uncertainty: u,
        samples: 10,
    };
    // Spread dominates: 1.0, 1.2, 1.1, 1.15, 1.05, 1.12, 1.08 with tiny own uncertainty.
    let vals = [1.0, 1.2, 1.1, 1.15, 1.05, 1.12, 1.08];
    let runs: Vec<Metrics> = vals.iter().map(|&v| run_with(e(v, 0.001))).collect();
    let c = combine_runs(&runs).speed_m_s.unwrap();
    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
    assert!((c.value - mean).abs() < 1e-12);
    assert!(c.uncertainty >= 0.1 - 1e-12 && c.samples == 7);
    // Own uncertainty dominates when the runs agree better than each one is known.
    let c = combine_runs(&[run_with(e(1.0, 0.3)), run_with(e(1.02, 0.3))])
        .speed_m_s
        .unwrap();
    assert!(c.uncertainty >= 0.3);
    // Two runs: the half-spread (0.5) is one standard error only; the t-based figure
    // (12.706 × s/√2 = 12.706 × 0.5) is reported instead.
    let c = combine_runs(&[run_with(e(1.0, 0.0)), run_with(e(2.0, 0.0))])
        .speed_m_s
        .unwrap();
    assert!((c.value - 1.5).abs() < 1e-12);
    assert!((c.uncertainty - 12.706 * 0.5).abs() < 1e-9, "{c:?}");
    // A metric in only some runs is noted; one run passes through.
    let mut partial = run_with(e(1.0, 0.1));
    partial.thrust_n = Some(e(0.5, 0.05));
    let c = combine_runs(&[partial, run_with(e(1.0, 0.1))]);
    assert_eq!(c.thrust_n.unwrap().samples, 1);
    assert!(c
        .notes
        .iter()
        .any(|n| n.contains("thrust_n: in 1 of 2 runs")));
    let c = combine_runs(&[]);
    assert!(c.speed_m_s.is_none() && !c.notes.is_empty());
}

#[test]
fn the_uncertainty_rule_covers_the_mean_where_half_spread_does_not() {
    // Monte Carlo over few repeats: how often does the stated interval hold the true mean?
    let mut rng = Rng::new(42);
    let e = |v: f64| Estimate {
        value: v,
        uncertainty: 0.0,
        samples: 1,
    };
    for n in [2usize, 3, 4, 8] {
        let trials = 4000;
        let (mut rule, mut half) = (0usize, 0usize);
        for _ in 0..trials {
            let vals: Vec<f64> = (0..n).map(|_| 5.0 + rng.normal()).collect();
            let c = combine_runs(&vals.iter().map(|&v| run_with(e(v))).collect::<Vec<_>>())
                .speed_m_s
                .unwrap();
            let hi = vals.iter().copied().fold(f64::MIN, f64::max);
            let lo = vals.iter().copied().fold(f64::MAX, f64::min);
            rule += usize::from((c.value - 5.0).abs() <= c.uncertainty);
            half += usize::from((c.value - 5.0).abs() <= 0.5 * (hi - lo));
        }
        let (rule, half) = (rule as f64 / trials as f64, half as f64 / trials as f64);
        eprintln!("n = {n}: coverage of the rule {rule:.3}, of the half-spread alone {half:.3}");
        assert!(rule >= 0.93, "n = {n}: rule covers {rule}");
        if n <= 3 {
            assert!(half < 0.8, "n = {n}: half-spread covers {half}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Errors, and no panics on degenerate input.

fn insufficient_quantity(r: Result<Metrics, LabError>) -> String {
    match r {
        Err(LabError::Insufficient { quantity, message }) => {
            assert!(!message.is_empty());
            quantity
        }
        other => panic!("expected Insufficient, got {other:?}"),
    }
}

#[test]
fn too_short_data_names_the_quantity() {
    let mut swim = Swim::circle(1);
    swim.duration_s = 1.0;
    swim.gaps.clear();
    let s = settings();
    assert_eq!(
        insufficient_quantity(analyze(Some(&swim.take()), None, None, &s)),
        "frequency_hz"
    );
    // Cycles tiled at a given frequency but too close to the ends for a window average.
    let given = AnalysisSettings {
        frequency_hz: Some(1.3),
        ..settings()
    };
    swim.duration_s = 2.0;
    assert_eq!(
        insufficient_quantity(analyze(Some(&swim.take()), None, None, &given)),
        "speed_m_s"
    );
    assert_eq!(
        insufficient_quantity(analyze(None, Some(&force_log(1, 0.5, 1.3)), None, &given)),
        "thrust_n"
    );
    assert_eq!(
        insufficient_quantity(analyze(
            None,
            None,
            Some(&power_log(1, 0.0, 0.5, 1.3)),
            &given
        )),
        "mean_power_w"
    );
    let msg = analyze(None, Some(&force_log(1, 0.5, 1.3)), None, &given)
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("thrust_n: "), "{msg}");
}

#[test]
fn degenerate_input_errs_without_panicking() {
    let s = AnalysisSettings::default();
    assert_eq!(
        insufficient_quantity(analyze(None, None, None, &s)),
        "recording"
    );
    let empty = MotionTake::default();
    assert_eq!(
        insufficient_quantity(analyze(Some(&empty), None, None, &s)),
        "speed_m_s"
    );
    let blank = MotionTake {
        bodies: vec![PoseTrack::default()],
        ..Default::default()
    };
    assert_eq!(
        insufficient_quantity(analyze(Some(&blank), None, None, &s)),
        "speed_m_s"
    );
    let nan = PoseTrack {
        name: "r".into(),
        t: (0..500).map(|k| k as f64 / 120.0).collect(),
        x: vec![f64::NAN; 500],
        y: vec![f64::NAN; 500],
        yaw: vec![f64::NAN; 500],
    };
    let nan_take = MotionTake {
        bodies: vec![nan.clone()],
        ..Default::default()
    };
    assert!(analyze(Some(&nan_take), None, None, &s).is_err());
    let one = PoseTrack {
        name: "r".into(),
        t: vec![0.0],
        x: vec![0.0],
        y: vec![0.0],
        yaw: vec![0.0],
    };
    let one_take = MotionTake {
        bodies: vec![one.clone()],
        markers: vec![PointTrack {
            name: "m".into(),
            t: vec![0.0],
            x: vec![-0.3],
            y: vec![0.0],
        }],
        ..Default::default()
    };
    assert!(analyze(Some(&one_take), None, None, &s).is_err());
    // Ragged vectors are cut to the shortest, not indexed past.
    let ragged = PoseTrack {
        name: "r".into(),
        t: vec![0.0, 0.1, 0.2],
        x: vec![0.0],
        y: vec![0.0, 0.0],
        yaw: vec![],
    };
    assert!(analyze(
        Some(&MotionTake {
            bodies: vec![ragged.clone()],
            ..Default::default()
        }),
        None,
        None,
        &s
    )
    .is_err());
    // Static robot: constant pose, no oscillation.
    let still = PoseTrack {
        name: "r".into(),
        t: (0..500).map(|k| k as f64 / 120.0).collect(),
        x: vec![0.5; 500],
        y: vec![0.5; 500],
        yaw: vec![0.1; 500],
    };
    let still_take = MotionTake {
        bodies: vec![still.clone()],
        ..Default::default()
    };
    assert!(analyze(Some(&still_take), None, None, &s).is_err());

    for track in [&PoseTrack::default(), &nan, &one, &ragged] {
        assert!(filtered_velocity(track, &s).is_err());
        assert!(fin_tip_lateral(track, &PointTrack::default())
            .iter()
            .all(|v| v.is_nan()));
    }
    let empty_force = ForceLog {
        lever_ratio: 2.0,
        ..Default::default()
    };
    assert_eq!(
        insufficient_quantity(analyze(None, Some(&empty_force), None, &s)),
        "thrust_n"
    );
    let nan_force = ForceLog {
        t: (0..400).map(|k| k as f64 / 200.0).collect(),
        force_n: vec![f64::NAN; 400],
        lever_ratio: 2.0,
    };
    assert_eq!(
        insufficient_quantity(analyze(None, Some(&nan_force), None, &s)),
        "thrust_n"
    );
    // A power log whose channels are shorter than its time base.
    let short = PowerLog {
        t: vec![0.0, 0.02, 0.04],
        motors: vec![MotorChannel {
            name: "1".into(),
            voltage_v: vec![11.0],
            current_a: vec![],
        }],
    };
    assert_eq!(
        insufficient_quantity(analyze(None, None, Some(&short), &s)),
        "mean_power_w"
    );
    assert_eq!(
        insufficient_quantity(analyze(None, None, Some(&PowerLog::default()), &s)),
        "mean_power_w"
    );
    assert!(combine_runs(&[Metrics::default()])
        .entries()
        .iter()
        .all(|e| e.1.is_none()));
}

#[test]
fn named_body_and_marker_must_exist_and_settings_are_checked() {
    let take = Swim::circle(0).take();
    let s = AnalysisSettings {
        body: Some("Fish".into()),
        ..Default::default()
    };
    assert_eq!(
        insufficient_quantity(analyze(Some(&take), None, None, &s)),
        "body"
    );
    let s = AnalysisSettings {
        fin_marker: Some("Nope".into()),
        ..Default::default()
    };
    assert_eq!(
        insufficient_quantity(analyze(Some(&take), None, None, &s)),
        "fin_tip_amplitude_m"
    );
    for s in [
        AnalysisSettings {
            max_gap_s: -1.0,
            ..Default::default()
        },
        AnalysisSettings {
            frequency_hz: Some(0.0),
            ..Default::default()
        },
        AnalysisSettings {
            mass_kg: Some(f64::NAN),
            ..Default::default()
        },
        AnalysisSettings {
            gravity_m_s2: 0.0,
            ..Default::default()
        },
    ] {
        assert!(matches!(
            analyze(Some(&take), None, None, &s),
            Err(LabError::Invalid { .. })
        ));
    }
    let bad_lever = ForceLog {
        lever_ratio: f64::INFINITY,
        ..force_log(0, 5.0, 1.3)
    };
    assert!(matches!(
        analyze(None, Some(&bad_lever), None, &AnalysisSettings::default()),
        Err(LabError::Invalid { .. })
    ));
}

#[test]
fn mass_is_needed_for_cot() {
    let swim = Swim::circle(10);
    let s = AnalysisSettings::default();
    let m = analyze(
        Some(&swim.take()),
        None,
        Some(&power_log(10, 2.0, 20.0, swim.beat_hz)),
        &s,
    )
    .unwrap();
    assert!(m.cot.is_none() && m.cot_j_per_m_kg.is_none() && m.speed_bl_s.is_none());
    assert!(m.mean_power_w.is_some() && m.stride_length_m.is_some());
    assert!(m.notes.iter().any(|n| n.contains("no mass_kg")));
    let keys: Vec<&str> = m.entries().iter().map(|e| e.0).collect();
    assert_eq!(
        keys,
        [
            "frequency_hz",
            "speed_m_s",
            "speed_bl_s",
            "yaw_rate_deg_s",
            "turning_radius_m",
            "fin_tip_amplitude_m",
            "thrust_n",
            "mean_power_w",
            "cot",
            "cot_j_per_m_kg",
            "stride_length_m"
        ]
    );
}
