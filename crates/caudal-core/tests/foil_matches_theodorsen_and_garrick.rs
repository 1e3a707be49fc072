//! The unsteady lumped-vortex fin (`caudal_core::foil`) against the closed forms of a rigid
//! flat plate in a uniform stream: Theodorsen's lift (NACA Report 496) in amplitude and phase,
//! Garrick's thrust and propulsive efficiency (NACA Report 567), the steady `C_L = 2πα`,
//! Wagner's indicial lift (Jones's fit); and the laws every step must keep: Kelvin's theorem,
//! mirror symmetry, Galilean invariance (a stream past a plate = the plate moving through
//! still water), convergence as panels and time steps are refined.
//!
//! Tolerances are per reduced frequency and were set from the model's known errors, not from
//! a run's digits: the lumped-vortex discretisation converges like `1/N` in the added mass
//! and the leading-edge suction, and at high `k` the mean power is the small in-phase
//! remainder of a large added-mass power, so a fraction of a degree of phase shows as several
//! per cent of power (docs/validation.md, "Unsteady vortex fin").

use caudal_core::foil::theory::{theodorsen, wagner};
use caudal_core::foil::{
    auto_steps_per_cycle, run_plate, BodyState, FoilConfig, FoilError, HeavePitch, PlateNumerics,
    VortexFoil, WakeModel,
};
use std::f64::consts::PI;

const CHORD: f64 = 0.1;
const SPEED: f64 = 1.0;
const RHO: f64 = 1000.0;

/// A motion at reduced frequency `k` (k = π f c / U).
fn motion(k: f64, heave_chords: f64, pitch_deg: f64, pivot: f64) -> HeavePitch {
    HeavePitch {
        chord: CHORD,
        speed: SPEED,
        density: RHO,
        frequency: k * SPEED / (PI * CHORD),
        heave: heave_chords * CHORD,
        pitch: pitch_deg.to_radians(),
        phase: 0.5 * PI,
        pivot,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    a / b - 1.0
}

/// Difference of two phases, rad, wrapped to (−π, π].
fn dphase(a: f64, b: f64) -> f64 {
    let d = (a - b) % (2.0 * PI);
    if d > PI {
        d - 2.0 * PI
    } else if d <= -PI {
        d + 2.0 * PI
    } else {
        d
    }
}

/// Pure heave, h₀ = 0.01 c, at the default numerics (60 panels, wake spacing equal
/// to the panel length within 40–300 steps per cycle): lift amplitude and phase (Theodorsen), mean thrust `4πk²(F²+G²)(h₀/c)²` and
/// efficiency `(F²+G²)/F` (Garrick), which the closed-form module states and its unit tests
/// check.
#[test]
fn pure_heave_matches_theodorsen_and_garrick_over_k() {
    // (k, lift amplitude, lift phase in degrees, thrust, efficiency) tolerances.
    let cases = [
        (0.1, 0.02, 1.0, 0.02, 0.01),
        (0.25, 0.02, 1.0, 0.02, 0.01),
        (0.5, 0.02, 1.0, 0.02, 0.01),
        (1.0, 0.02, 1.0, 0.02, 0.01),
        (2.0, 0.02, 1.0, 0.025, 0.03),
        (5.0, 0.02, 1.0, 0.05, 0.08),
    ];
    for (k, tol_l, tol_ph, tol_t, tol_eta) in cases {
        let m = motion(k, 0.01, 0.0, 0.25);
        // Below k = 1 the wake is tens of chords long and the free wake's cost (steps³) is
        // spent on vortices that no longer roll up at this amplitude: the frozen wake gives
        // the same numbers to 0.01 % (docs/validation.md) in a fraction of the time.
        let wake = if k < 1.0 {
            WakeModel::Prescribed
        } else {
            WakeModel::Free
        };
        let num = PlateNumerics {
            wake,
            ..PlateNumerics::for_motion(&m)
        };
        let r = run_plate(&m, &num).expect("plate runs");
        let p = m.predict();
        assert!((r.reduced_frequency - k).abs() < 1e-12);
        let (f, g) = (p.theodorsen.re, p.theodorsen.im);
        let ct = 4.0 * PI * k * k * (f * f + g * g) * 0.01f64.powi(2);
        assert!((p.mean_thrust_coefficient / ct - 1.0).abs() < 1e-12);
        let e = [
            rel(r.lift_coefficient_amplitude, p.lift_coefficient_amplitude),
            dphase(r.lift_phase, p.lift_phase).to_degrees(),
            rel(r.mean_thrust_coefficient, ct),
            rel(r.propulsive_efficiency, (f * f + g * g) / f),
        ];
        let msg = format!("k = {k}: errors (lift, phase °, thrust, efficiency) = {e:?}");
        assert!(e[0].abs() < tol_l, "{msg}");
        assert!(e[1].abs() < tol_ph, "{msg}");
        assert!(e[2].abs() < tol_t, "{msg}");
        assert!(e[3].abs() < tol_eta, "{msg}");
        assert!(r.mean_thrust_coefficient > 0.0, "{msg}");
        assert!(
            r.kelvin_residual < 1e-12,
            "{msg}: Kelvin {}",
            r.kelvin_residual
        );
    }
}

/// At k = 5 the efficiency error of the default numerics shrinks when the panels are refined
/// (the added-mass phase converges like 1/N): 160 panels bring it within 5 %.
#[test]
fn high_frequency_efficiency_converges_with_panels() {
    let m = motion(5.0, 0.01, 0.0, 0.25);
    let p = m.predict();
    let err = |panels| {
        let num = PlateNumerics {
            panels,
            steps_per_cycle: auto_steps_per_cycle(panels, 5.0),
            ..PlateNumerics::default()
        };
        let r = run_plate(&m, &num).expect("plate runs");
        rel(r.propulsive_efficiency, p.propulsive_efficiency).abs()
    };
    let (e40, e160) = (err(40), err(160));
    assert!(e160 < 0.05, "160 panels: {e160}");
    assert!(e160 < 0.5 * e40, "40 panels {e40}, 160 panels {e160}");
}

/// Pure pitch of 1° about the leading edge, quarter chord, mid-chord and trailing edge: the
/// lift (Theodorsen) and Garrick's thrust — suction minus the tilted normal force, which
/// changes sign with k and pivot, so its error is measured against the mean suction.
#[test]
fn pure_pitch_matches_theodorsen_and_garrick_for_any_pivot() {
    for pivot in [0.0, 0.25, 0.5, 1.0] {
        for k in [0.5, 2.0] {
            let m = motion(k, 0.0, 1.0, pivot);
            let num = PlateNumerics {
                wake: WakeModel::Prescribed,
                ..PlateNumerics::for_motion(&m)
            };
            let r = run_plate(&m, &num).expect("plate runs");
            let p = m.predict();
            let e = [
                rel(r.lift_coefficient_amplitude, p.lift_coefficient_amplitude),
                dphase(r.lift_phase, p.lift_phase).to_degrees(),
                (r.mean_thrust_coefficient - p.mean_thrust_coefficient)
                    / p.mean_suction_coefficient,
                rel(r.mean_power_coefficient, p.mean_power_coefficient),
            ];
            let msg =
                format!("pivot {pivot}, k = {k}: (lift, phase °, thrust/suction, power) = {e:?}");
            assert!(e[0].abs() < 0.02, "{msg}");
            assert!(e[1].abs() < 1.0, "{msg}");
            assert!(e[2].abs() < 0.06, "{msg}");
            // At k = 2 the mean power is a few per cent of the reactive power.
            assert!(e[3].abs() < if k < 1.0 { 0.03 } else { 0.08 }, "{msg}");
        }
    }
}

/// Heave with pitch leading by 90° (feathering), h₀ = 0.01 c, θ₀ = 1°, pivot ¼ chord, free
/// wake: Garrick's thrust, power and efficiency.
#[test]
fn heave_with_pitch_matches_garrick() {
    for (k, tol_eta) in [(1.0, 0.03), (2.0, 0.04)] {
        let m = motion(k, 0.01, 1.0, 0.25);
        let r = run_plate(&m, &PlateNumerics::for_motion(&m)).expect("plate runs");
        let p = m.predict();
        let e = [
            rel(r.lift_coefficient_amplitude, p.lift_coefficient_amplitude),
            dphase(r.lift_phase, p.lift_phase).to_degrees(),
            rel(r.mean_thrust_coefficient, p.mean_thrust_coefficient),
            rel(r.propulsive_efficiency, p.propulsive_efficiency),
        ];
        let msg = format!("k = {k}: (lift, phase °, thrust, efficiency) = {e:?}");
        assert!(e[0].abs() < 0.02, "{msg}");
        assert!(e[1].abs() < 1.0, "{msg}");
        assert!(e[2].abs() < 0.03, "{msg}");
        assert!(e[3].abs() < tol_eta, "{msg}");
    }
}

/// Build a plate of `n` panels at angle of attack `alpha` (nose up) in a stream, step it from
/// an impulsive start and return (chords travelled, lift coefficient) after every step.
fn impulsive_start(
    n: usize,
    alpha: f64,
    dt_chords: f64,
    steps: usize,
    wake: WakeModel,
) -> Vec<(f64, f64)> {
    let mut cfg = FoilConfig::new(n, RHO, [SPEED, 0.0], CHORD);
    cfg.wake = wake;
    cfg.planned_steps = steps;
    let mut foil = VortexFoil::new(cfg).expect("valid");
    let pos: Vec<[f64; 2]> = (0..=n)
        .map(|i| {
            let s = CHORD * i as f64 / n as f64;
            [s * alpha.cos(), -s * alpha.sin()]
        })
        .collect();
    let vel = vec![[0.0, 0.0]; n + 1];
    let dt = dt_chords * CHORD / SPEED;
    let q = 0.5 * RHO * SPEED * SPEED * CHORD;
    (1..=steps)
        .map(|i| {
            let l = foil
                .step(
                    dt,
                    &BodyState {
                        positions: &pos,
                        velocities: &vel,
                    },
                )
                .expect("step");
            // Lift is the force across the stream.
            (i as f64 * dt_chords, l.force[1] / q)
        })
        .collect()
}

/// A plate held at α = 2° after an impulsive start: the lift follows Wagner's function
/// (Jones's fit, within 3 % over the first 10 chords) and tends to the steady `2πα`. Far
/// downstream the starting vortex (−Γ at `d` chords) still lowers the incidence by about
/// `c / (2d)` — Wagner's algebraic tail, which Jones's exponentials leave out — so the
/// deficit is checked to halve when the distance doubles.
#[test]
fn impulsive_start_follows_wagner_to_two_pi_alpha() {
    let alpha = 2f64.to_radians();
    let hist = impulsive_start(20, alpha, 0.05, 1200, WakeModel::Prescribed);
    let steady = 2.0 * PI * alpha;
    for chords in [2.0, 5.0, 10.0] {
        let i = (chords / 0.05) as usize - 1;
        let (s, cl) = hist[i];
        let w = wagner(2.0 * s);
        assert!(
            rel(cl / steady, w).abs() < 0.03,
            "at {s} chords: {} vs Wagner {w}",
            cl / steady
        );
    }
    let deficit = |chords: f64| 1.0 - hist[(chords / 0.05) as usize - 1].1 / steady;
    let (d30, d60) = (deficit(30.0), deficit(60.0));
    assert!(d60 > 0.0 && d60 < 1.0 / 60.0, "deficit at 60 chords {d60}");
    assert!(
        (d30 / d60 - 2.0).abs() < 0.3,
        "deficits {d30} at 30, {d60} at 60 chords"
    );
}

#[test]
fn steady_plate_force_is_lift_only() {
    let alpha = 3f64.to_radians();
    let n = 16;
    let mut cfg = FoilConfig::new(n, RHO, [SPEED, 0.0], CHORD);
    cfg.wake = WakeModel::Free;
    let mut foil = VortexFoil::new(cfg).expect("valid");
    let pos: Vec<[f64; 2]> = (0..=n)
        .map(|i| {
            let s = CHORD * i as f64 / n as f64;
            [s * alpha.cos(), -s * alpha.sin()]
        })
        .collect();
    let vel = vec![[0.0, 0.0]; n + 1];
    let dt = 0.25 * CHORD / SPEED;
    let mut last = None;
    for _ in 0..400 {
        last = Some(
            foil.step(
                dt,
                &BodyState {
                    positions: &pos,
                    velocities: &vel,
                },
            )
            .expect("step")
            .clone(),
        );
    }
    let l = last.expect("stepped");
    let q = 0.5 * RHO * SPEED * SPEED * CHORD;
    let cl = l.force[1] / q;
    let cd = l.force[0] / q;
    assert!(rel(cl, 2.0 * PI * alpha).abs() < 0.01, "C_L = {cl}");
    // The suction is the normal force's drag component: the net drag is small against it.
    let cs = -l.suction[0] / q;
    assert!(
        (cs / (cl * alpha) - 1.0).abs() < 0.02,
        "suction {cs} vs C_L α {}",
        cl * alpha
    );
    assert!(cd.abs() < 0.02 * cs, "C_D = {cd}, suction {cs}");
}

/// Kelvin's theorem holds at every step (bound + wake = 0 to round-off) for a flexible body
/// moving through still water.
#[test]
fn kelvin_circulation_is_zero_every_step() {
    let n = 12;
    let cfg = FoilConfig::new(n, RHO, [0.0, 0.0], CHORD);
    let mut foil = VortexFoil::new(cfg).expect("valid");
    let mut pos = vec![[0.0; 2]; n + 1];
    let mut vel = vec![[0.0; 2]; n + 1];
    let dt = 0.002;
    for step in 1..=400 {
        let t = step as f64 * dt;
        // A travelling wave along a body swimming at 0.5 m/s in −x.
        for i in 0..=n {
            let s = CHORD * i as f64 / n as f64;
            let ph = 2.0 * PI * (3.0 * t - s / CHORD);
            let amp = 0.1 * s;
            pos[i] = [s - 0.5 * t, amp * ph.sin()];
            vel[i] = [-0.5, amp * 2.0 * PI * 3.0 * ph.cos()];
        }
        let l = foil
            .step(
                dt,
                &BodyState {
                    positions: &pos,
                    velocities: &vel,
                },
            )
            .expect("step")
            .clone();
        let scale = foil
            .bound_circulation()
            .iter()
            .map(|g| g.abs())
            .sum::<f64>();
        assert!(
            (l.bound_circulation + l.wake_circulation).abs() <= 1e-12 * scale.max(1e-30),
            "step {step}: {} + {}",
            l.bound_circulation,
            l.wake_circulation
        );
    }
    assert_eq!(foil.wake().0.len(), 400);
}

/// Reversing the heave mirrors the flow: the lift flips (phase + 180°), thrust, power and
/// efficiency stay.
#[test]
fn mirror_symmetry_flips_lift_keeps_thrust() {
    let up = motion(1.0, 0.02, 0.0, 0.25);
    let down = HeavePitch {
        heave: -up.heave,
        ..up
    };
    let num = PlateNumerics::for_motion(&up);
    let a = run_plate(&up, &num).expect("runs");
    let b = run_plate(&down, &num).expect("runs");
    assert!(rel(a.lift_coefficient_amplitude, b.lift_coefficient_amplitude).abs() < 1e-9);
    assert!((dphase(a.lift_phase, b.lift_phase).abs() - PI).abs() < 1e-9);
    assert!(rel(a.mean_thrust_coefficient, b.mean_thrust_coefficient).abs() < 1e-9);
    assert!(rel(a.mean_power_coefficient, b.mean_power_coefficient).abs() < 1e-9);
    assert!((a.mean_lift_coefficient + b.mean_lift_coefficient).abs() < 1e-9);
}

/// A stream past a plate is the same flow as the plate moving through still water
/// (Galilean invariance): the loads agree to round-off.
#[test]
fn stream_past_plate_equals_plate_through_still_water() {
    let n = 20;
    let f = 3.0;
    let h0 = 0.003;
    let mk = |stream: [f64; 2]| {
        let mut cfg = FoilConfig::new(n, RHO, stream, CHORD);
        cfg.planned_steps = 300;
        VortexFoil::new(cfg).expect("valid")
    };
    let mut a = mk([SPEED, 0.0]);
    let mut b = mk([0.0, 0.0]);
    let dt = 1.0 / (f * 100.0);
    let mut pa = vec![[0.0; 2]; n + 1];
    let mut va = vec![[0.0; 2]; n + 1];
    let mut pb = pa.clone();
    let mut vb = va.clone();
    for step in 1..=300 {
        let t = step as f64 * dt;
        let (h, hd) = (
            h0 * (2.0 * PI * f * t).sin(),
            h0 * 2.0 * PI * f * (2.0 * PI * f * t).cos(),
        );
        for i in 0..=n {
            let s = CHORD * i as f64 / n as f64;
            pa[i] = [s, h];
            va[i] = [0.0, hd];
            pb[i] = [s - SPEED * t, h];
            vb[i] = [-SPEED, hd];
        }
        let la = a
            .step(
                dt,
                &BodyState {
                    positions: &pa,
                    velocities: &va,
                },
            )
            .expect("a")
            .clone();
        let lb = b
            .step(
                dt,
                &BodyState {
                    positions: &pb,
                    velocities: &vb,
                },
            )
            .expect("b");
        let scale = la.force[0].hypot(la.force[1]).max(1e-9);
        for c in 0..2 {
            assert!(
                (la.force[c] - lb.force[c]).abs() < 1e-6 * scale,
                "step {step}: {:?} vs {:?}",
                la.force,
                lb.force
            );
        }
        // Moments about the moving leading edge agree too.
        let ma = la.moment_about(pa[0]);
        let mb = lb.moment_about(pb[0]);
        assert!(
            (ma - mb).abs() < 1e-6 * scale * CHORD,
            "step {step}: {ma} vs {mb}"
        );
    }
}

/// Refining panels and time step together at a wake spacing equal to the panel length
/// (`U Δt = c/N`: (N, steps per cycle) = (20, 63), (40, 126), (80, 251) at k = 1): the lift
/// error shrinks and the thrust and efficiency errors fall like `1/N` (each doubling cuts them
/// by at least 30 %), all within 2 %.
#[test]
fn converges_as_panels_and_time_step_refine() {
    let m = motion(1.0, 0.01, 0.0, 0.25);
    let p = m.predict();
    let mut last = [f64::INFINITY; 3];
    for panels in [20, 40, 80] {
        let num = PlateNumerics {
            panels,
            steps_per_cycle: auto_steps_per_cycle(panels, 1.0),
            wake: WakeModel::Prescribed,
            ..PlateNumerics::default()
        };
        let r = run_plate(&m, &num).expect("runs");
        let e = [
            rel(r.lift_coefficient_amplitude, p.lift_coefficient_amplitude).abs(),
            rel(r.mean_thrust_coefficient, p.mean_thrust_coefficient).abs(),
            rel(r.propulsive_efficiency, p.propulsive_efficiency).abs(),
        ];
        assert!(
            e[0] < last[0],
            "N = {panels}: lift error {} did not shrink from {}",
            e[0],
            last[0]
        );
        for i in 1..3 {
            assert!(
                e[i] < 0.7 * last[i],
                "N = {panels}: error {i} {} vs {}",
                e[i],
                last[i]
            );
        }
        assert!(e.iter().all(|x| *x < 0.02), "N = {panels}: {e:?}");
        last = e;
    }
}

#[test]
fn bad_inputs_are_refused() {
    assert!(matches!(
        VortexFoil::new(FoilConfig::new(0, RHO, [1.0, 0.0], CHORD)),
        Err(FoilError::InvalidInput(_))
    ));
    assert!(VortexFoil::new(FoilConfig::new(4, -1.0, [1.0, 0.0], CHORD)).is_err());
    assert!(VortexFoil::new(FoilConfig::new(4, RHO, [f64::NAN, 0.0], CHORD)).is_err());
    let mut foil = VortexFoil::new(FoilConfig::new(2, RHO, [1.0, 0.0], CHORD)).expect("valid");
    let pos = [[0.0, 0.0], [0.05, 0.0], [0.1, 0.0]];
    let vel = [[0.0, 0.0]; 3];
    let body = BodyState {
        positions: &pos,
        velocities: &vel,
    };
    assert!(foil.step(0.0, &body).is_err());
    assert!(foil.step(f64::INFINITY, &body).is_err());
    let short = BodyState {
        positions: &pos[..2],
        velocities: &vel[..2],
    };
    assert!(foil.step(0.01, &short).is_err());
    let degenerate = [[0.0, 0.0], [0.0, 0.0], [0.1, 0.0]];
    assert!(foil
        .step(
            0.01,
            &BodyState {
                positions: &degenerate,
                velocities: &vel
            }
        )
        .is_err());
    let mut m = motion(1.0, 0.01, 0.0, 0.25);
    m.speed = 0.0;
    assert!(run_plate(&m, &PlateNumerics::for_motion(&m)).is_err());
    // The closed forms' own limits: C(0) = 1.
    assert_eq!(theodorsen(0.0).re, 1.0);
}

/// The mean thrust from the pressure loads and the leading-edge suction equals the rate of
/// change of the fluid's impulse, `T̄ = ρ Δ(Σ Γ_k y_k) / Δt` over whole cycles (the force on
/// the body is `−dP/dt`, `P = ρ Σ Γ_k (y_k, −x_k)` over bound and wake vortices; Saffman,
/// *Vortex Dynamics*, sec. 3.2). This checks the suction — the whole thrust of a heaving
/// plate — by a route that never looks at the leading edge.
#[test]
fn mean_thrust_equals_the_rate_of_change_of_vortex_impulse() {
    use caudal_core::foil::plate_nodes;
    for (k, pitch_deg) in [(1.0, 0.0), (2.0, 1.0)] {
        let m = motion(k, 0.02, pitch_deg, 0.25);
        let n = 40;
        let spc = auto_steps_per_cycle(n, k);
        let mut cfg = FoilConfig::new(n, RHO, [SPEED, 0.0], CHORD);
        cfg.wake = WakeModel::Free;
        cfg.planned_steps = 5 * spc;
        let mut foil = VortexFoil::new(cfg).expect("valid");
        let period = 1.0 / m.frequency;
        let dt = period / spc as f64;
        let mut pos = vec![[0.0; 2]; n + 1];
        let mut vel = vec![[0.0; 2]; n + 1];
        let impulse_y = |foil: &VortexFoil| {
            let (wp, wg) = foil.wake();
            let wake: f64 = wp.iter().zip(wg).map(|(p, g)| g * p[1]).sum();
            let bound: f64 = foil
                .loads()
                .panels
                .iter()
                .map(|p| p.circulation * p.vortex_point[1])
                .sum();
            RHO * (wake + bound)
        };
        let (mut p0, mut thrust, mut count) = (0.0, 0.0, 0);
        for step in 1..=5 * spc {
            plate_nodes(&m, period, step as f64 * dt, &mut pos, &mut vel);
            let l = foil
                .step(
                    dt,
                    &BodyState {
                        positions: &pos,
                        velocities: &vel,
                    },
                )
                .expect("step")
                .clone();
            if step == 3 * spc {
                p0 = impulse_y(&foil);
            } else if step > 3 * spc {
                thrust -= l.force[0];
                count += 1;
            }
        }
        let from_loads = thrust / count as f64;
        let from_impulse = (impulse_y(&foil) - p0) / (2.0 * period);
        assert!(
            rel(from_loads, from_impulse).abs() < 0.03,
            "k = {k}: thrust {from_loads} N/m from the loads, {from_impulse} from the impulse"
        );
    }
}
