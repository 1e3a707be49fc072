//! The Munk moment and the added-mass gyroscopic force of one floating body against their
//! closed forms, in magnitude and sign.
//!
//! A body with added masses `a_x`, `a_y` along and across its axis, moving through the water
//! at `(u, v)` in its axes, has kinetic energy `T = ½ (m + a_x) u² + ½ (m + a_y) v² + ½ (I +
//! a_yaw) ω²` with `(u, v) = Rᵀ(ψ) (ẋ − c, ẏ − c)`. As `∂u/∂ψ = v`, `∂v/∂ψ = −u`, Lagrange's
//! yaw equation reads `(I + a_yaw) ψ̈ = ∂T/∂ψ = (a_x − a_y) u v` (eq. 3.9): for a slender body
//! (`a_y > a_x`) at incidence `β = atan2(v, u)` the moment has the sign of `−β` and turns the
//! body broadside. The translational equations `d/dt (R D Rᵀ ẋ) = 0`, `D = diag(m + a)`, leave
//! besides `M ẍ` the force `ω (a_y − a_x) R (v, u)`.

mod engine_common;

use caudal_core::{BaseMode, Body, BodyFluid, Dynamics, Joint, Model};
use engine_common::{kinetic_energy, to_world, Rng};

fn body(fluid: BodyFluid, current: [f64; 2]) -> Model {
    Model {
        bodies: vec![Body {
            name: "head".into(),
            mass: 3.635,
            inertia: 0.031,
            parent: 0,
            joint_in_parent: [0.0; 2],
            cm: [0.0; 2],
            tip: [0.13, 0.0],
            joint: Joint::Base,
            fluid,
        }],
        base: BaseMode::Floating,
        current,
        head_force: [0.0; 2],
        point_loads: Vec::new(),
        tethers: Vec::new(),
        trailing_edges: Vec::new(),
        vortex_fins: Vec::new(),
    }
}

/// A random glide: heading, velocity through the water `(u, v)` in body axes with neither
/// component near zero, yaw rate, and a current.
struct Glide {
    psi: f64,
    u: f64,
    v: f64,
    omega: f64,
    current: [f64; 2],
}

impl Glide {
    fn random(rng: &mut Rng) -> Self {
        let signed = |rng: &mut Rng, a: f64, b: f64| {
            let x = rng.range(a, b);
            if rng.next() < 0.5 {
                -x
            } else {
                x
            }
        };
        Glide {
            psi: rng.range(-std::f64::consts::PI, std::f64::consts::PI),
            u: signed(rng, 0.05, 1.0),
            v: signed(rng, 0.05, 1.0),
            omega: rng.range(-3.0, 3.0),
            current: [rng.range(-0.3, 0.3), rng.range(-0.3, 0.3)],
        }
    }
    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let w = to_world(self.psi, [self.u, self.v]);
        let q = vec![0.7, -1.3, self.psi];
        let v = vec![self.current[0] + w[0], self.current[1] + w[1], self.omega];
        (q, v)
    }
}

fn fluid(rng: &mut Rng) -> BodyFluid {
    BodyFluid {
        added_x: rng.range(0.1, 2.0),
        added_y: rng.range(0.1, 5.0),
        added_yaw: rng.range(0.0, 0.02),
        ..BodyFluid::NONE
    }
}

#[test]
fn munk_moment_is_ax_minus_ay_times_u_v() {
    let mut rng = Rng::new(31);
    for _ in 0..200 {
        let fl = fluid(&mut rng);
        let g = Glide::random(&mut rng);
        let mut dy = Dynamics::new(body(fl, g.current)).expect("model");
        let (q, v) = g.state();
        dy.assemble(&q, &v, &[], false);
        let n = dy.generalized_force()[2];
        let exact = (fl.added_x - fl.added_y) * g.u * g.v;
        assert!(
            (n - exact).abs() <= 1e-12 * exact.abs(),
            "yaw load {n}, closed form {exact}"
        );
        // And it alone turns the body: ψ̈ = N / (I + a_yaw).
        let mut qdd = [0.0; 3];
        assert!(dy.accelerations(&mut qdd));
        let i = 0.031 + fl.added_yaw;
        assert!((qdd[2] - exact / i).abs() <= 1e-12 * (exact / i).abs());
    }
}

#[test]
fn gyroscopic_added_mass_force_is_omega_ay_minus_ax_times_v_u() {
    let mut rng = Rng::new(32);
    for _ in 0..200 {
        let fl = fluid(&mut rng);
        let g = Glide::random(&mut rng);
        let mut dy = Dynamics::new(body(fl, g.current)).expect("model");
        let (q, v) = g.state();
        dy.assemble(&q, &v, &[], false);
        let f = &dy.generalized_force()[..2];
        let k = g.omega * (fl.added_y - fl.added_x);
        let exact = to_world(g.psi, [k * g.v, k * g.u]);
        let scale = k.abs() * (g.u.abs() + g.v.abs());
        for a in 0..2 {
            assert!(
                (f[a] - exact[a]).abs() <= 1e-12 * scale,
                "force {f:?}, closed form {exact:?}"
            );
        }
    }
}

#[test]
fn munk_moment_is_the_yaw_derivative_of_the_kinetic_energy() {
    // The same law without the closed form: N = ∂T/∂ψ at fixed world velocities.
    let mut rng = Rng::new(33);
    let h = 1e-5;
    for _ in 0..50 {
        let fl = fluid(&mut rng);
        let g = Glide::random(&mut rng);
        let model = body(fl, g.current);
        let mut dy = Dynamics::new(model.clone()).expect("model");
        let (q, v) = g.state();
        dy.assemble(&q, &v, &[], false);
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[2] += h;
        qm[2] -= h;
        let dt = (kinetic_energy(&model, &qp, &v, &[]) - kinetic_energy(&model, &qm, &v, &[]))
            / (2.0 * h);
        let n = dy.generalized_force()[2];
        assert!((n - dt).abs() <= 1e-7 * n.abs(), "N = {n}, ∂T/∂ψ = {dt}");
    }
}

#[test]
fn munk_moment_turns_a_slender_body_broadside_and_vanishes_when_it_should() {
    let slender = BodyFluid {
        added_x: 0.4,
        added_y: 3.0,
        added_yaw: 0.01,
        ..BodyFluid::NONE
    };
    let mut dy = Dynamics::new(body(slender, [0.0; 2])).expect("model");
    for beta in [-1.2, -0.3, -0.01, 0.01, 0.3, 1.2_f64] {
        // Heading +x, velocity at incidence β: a turn of the body by δψ changes β by −δψ, so
        // the moment turns it broadside when it has the sign of −β.
        let (q, v) = (vec![0.0; 3], vec![0.5 * beta.cos(), 0.5 * beta.sin(), 0.0]);
        dy.assemble(&q, &v, &[], false);
        let n = dy.generalized_force()[2];
        assert!(n * beta < 0.0, "β = {beta}: N = {n}");
    }
    // Along or across the axis, or with equal added masses (a circle), there is no moment.
    for v in [[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0]] {
        dy.assemble(&[0.0, 0.0, 0.3], &to_world_v(0.3, v), &[], false);
        assert!(dy.generalized_force()[2].abs() < 1e-15);
    }
    let round = BodyFluid {
        added_x: 1.5,
        added_y: 1.5,
        ..slender
    };
    let mut dy = Dynamics::new(body(round, [0.0; 2])).expect("model");
    dy.assemble(&[0.0, 0.0, 0.3], &[0.4, -0.2, 1.0], &[], false);
    assert!(dy.generalized_force()[2].abs() < 1e-15);
}

fn to_world_v(psi: f64, v: [f64; 2]) -> Vec<f64> {
    let w = to_world(psi, v);
    vec![w[0], w[1], 0.0]
}
