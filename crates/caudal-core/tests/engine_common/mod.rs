//! Shared fixtures of the engine tests: a floating tree of bodies with every kind of joint,
//! random states, and an independent forward kinematics (written here from the definitions,
//! not taken from the engine) to sum energies and loads body by body.

#![allow(dead_code)]

use caudal_core::rng::SeededRng;
use caudal_core::{
    BaseMode, Body, BodyFluid, Coord, Dynamics, Hold, Joint, JointCommand, Model, Servo, Tether,
};

/// Reproducible random states from the workspace's seeded generator ([`caudal_core::rng`]).
pub struct Rng(SeededRng);

impl Rng {
    /// Generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(SeededRng::new(seed))
    }
    /// Uniform on `[0, 1)`.
    pub fn next(&mut self) -> f64 {
        self.0.uniform_in(0.0, 1.0)
    }
    /// Uniform on `[a, b)`.
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        self.0.uniform_in(a, b)
    }
}

/// The servo of the fixture: strong and fast enough to stay off its torque–speed limit for
/// the states drawn here (|angle error| < 2 rad, |rate error| < 10 rad/s).
pub fn servo() -> Servo {
    Servo {
        stall_torque: 20.0,
        no_load_speed: 30.0,
        supply_voltage: 12.0,
        idle_current: 0.0,
        kp: 2.0,
        kd: 0.05,
    }
}

/// Number of gait channels the fixture uses.
pub const CHANNELS: usize = 3;

fn body(
    name: &str,
    parent: usize,
    jip: [f64; 2],
    len: f64,
    mass: f64,
    joint: Joint,
    fluid: BodyFluid,
) -> Body {
    Body {
        name: name.into(),
        mass,
        inertia: mass * len * len / 12.0,
        parent,
        joint_in_parent: jip,
        // Off the body axis, so that no term vanishes by symmetry.
        cm: [-0.5 * len, 0.1 * len],
        tip: [-len, 0.0],
        joint,
        fluid,
    }
}

/// A floating tree: head; a prescribed link (channel 0) carrying a chain spring → servo
/// (channel 1) → prescribed (channel 2) → spring, and a branch with a second spring. Every body
/// has its own anisotropic added mass and drag; `fluid` scales them all (0 = vacuum).
pub fn tree_model(fluid: f64) -> Model {
    let fl = |ax: f64, ay: f64, ayaw: f64, dx: f64, dy: f64| {
        BodyFluid {
            drag_x: dx,
            drag_y: dy,
            added_x: ax,
            added_y: ay,
            added_yaw: ayaw,
        }
        .scaled(fluid)
    };
    let spring = |k: f64, c: f64, rest: f64| Joint::Spring {
        stiffness: k,
        damping: c,
        rest,
    };
    let bodies = vec![
        Body {
            name: "head".into(),
            mass: 3.6,
            inertia: 0.031,
            parent: 0,
            joint_in_parent: [0.0; 2],
            cm: [0.0; 2],
            tip: [0.13, 0.0],
            joint: Joint::Base,
            fluid: fl(1.2, 3.1, 0.011, 0.9, 6.0),
        },
        body(
            "link",
            0,
            [-0.12, 0.01],
            0.08,
            0.4,
            Joint::Prescribed { channel: 0 },
            fl(0.05, 0.6, 0.0009, 0.2, 1.5),
        ),
        body(
            "fin1",
            1,
            [-0.08, 0.0],
            0.06,
            0.12,
            spring(0.8, 0.01, 0.05),
            fl(0.01, 0.35, 0.0004, 0.05, 0.9),
        ),
        body(
            "servo",
            2,
            [-0.06, -0.004],
            0.07,
            0.2,
            Joint::Servo {
                channel: 1,
                servo: servo(),
            },
            fl(0.02, 0.4, 0.0005, 0.08, 1.1),
        ),
        body(
            "plate",
            3,
            [-0.07, 0.0],
            0.05,
            0.08,
            Joint::Prescribed { channel: 2 },
            fl(0.008, 0.3, 0.0002, 0.04, 0.7),
        ),
        body(
            "fin2",
            4,
            [-0.05, 0.002],
            0.04,
            0.05,
            spring(0.3, 0.004, -0.1),
            fl(0.004, 0.2, 0.0001, 0.02, 0.5),
        ),
        body(
            "pectoral",
            1,
            [-0.03, 0.03],
            0.04,
            0.06,
            spring(0.5, 0.006, 0.2),
            fl(0.006, 0.25, 0.0002, 0.03, 0.6),
        ),
    ];
    Model {
        bodies,
        base: BaseMode::Floating,
        current: [0.0; 2],
        head_force: [0.0; 2],
        point_loads: Vec::new(),
        tethers: Vec::new(),
        trailing_edges: Vec::new(),
        vortex_fins: Vec::new(),
    }
}

/// The tree with a tether holding the last fin's tip on a target carried by the head
/// (channels 3 and 4 give the target).
pub fn tethered_model(fluid: f64) -> Model {
    let mut m = tree_model(fluid);
    m.tethers.push(Tether {
        body: 5,
        point: [-0.04, 0.0],
        channels: [3, 4],
        hold: Hold::Penalty {
            stiffness: 2.0e3,
            damping: 3.0,
        },
    });
    m
}

/// Coordinates as the engine documents them: head pose, then the free joints in body order.
pub fn expected_coords(model: &Model) -> Vec<Coord> {
    let mut c = vec![Coord::X, Coord::Y, Coord::Yaw];
    for (i, b) in model.bodies.iter().enumerate().skip(1) {
        if b.joint.is_free() {
            c.push(Coord::Joint(i));
        }
    }
    c
}

/// A random state: pose anywhere, joints within ±1 rad of straight, velocities of a swimmer.
pub fn random_state(rng: &mut Rng, nd: usize) -> (Vec<f64>, Vec<f64>) {
    let mut q = vec![0.0; nd];
    let mut v = vec![0.0; nd];
    q[0] = rng.range(-2.0, 2.0);
    q[1] = rng.range(-2.0, 2.0);
    q[2] = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
    v[0] = rng.range(-0.6, 0.6);
    v[1] = rng.range(-0.6, 0.6);
    v[2] = rng.range(-2.0, 2.0);
    for i in 3..nd {
        q[i] = rng.range(-1.0, 1.0);
        v[i] = rng.range(-5.0, 5.0);
    }
    (q, v)
}

/// Random commands for `n` channels (angle, rate, acceleration).
pub fn random_commands(rng: &mut Rng, n: usize) -> Vec<JointCommand> {
    (0..n)
        .map(|_| JointCommand {
            angle: rng.range(-0.8, 0.8),
            rate: rng.range(-4.0, 4.0),
            accel: rng.range(-30.0, 30.0),
        })
        .collect()
}

/// One body's kinematics, world frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct Kin {
    /// Absolute angle.
    pub angle: f64,
    /// Angular velocity.
    pub omega: f64,
    /// Joint origin and its velocity.
    pub p: [f64; 2],
    /// Joint origin velocity.
    pub pd: [f64; 2],
    /// Mass centre.
    pub r: [f64; 2],
    /// Mass centre velocity.
    pub rd: [f64; 2],
}

fn rot(a: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Vector in the frame at angle `a` of a world vector.
pub fn to_body(a: f64, v: [f64; 2]) -> [f64; 2] {
    rot(-a, v)
}

/// World vector of one given in the frame at angle `a`.
pub fn to_world(a: f64, v: [f64; 2]) -> [f64; 2] {
    rot(a, v)
}

/// Forward kinematics of a floating model from its definition: each joint sits at
/// `joint_in_parent` in the parent's frame, each body turns by its joint angle, the head's
/// origin is its mass centre.
pub fn kinematics(model: &Model, q: &[f64], v: &[f64], cmd: &[JointCommand]) -> Vec<Kin> {
    let coords = expected_coords(model);
    let mut k = vec![Kin::default(); model.bodies.len()];
    k[0] = Kin {
        angle: q[2],
        omega: v[2],
        p: [q[0], q[1]],
        pd: [v[0], v[1]],
        r: [q[0], q[1]],
        rd: [v[0], v[1]],
    };
    for (i, b) in model.bodies.iter().enumerate().skip(1) {
        let (th, thd) = match &b.joint {
            Joint::Prescribed { channel } => (cmd[*channel].angle, cmd[*channel].rate),
            _ => {
                let c = coords
                    .iter()
                    .position(|c| *c == Coord::Joint(i))
                    .expect("free joint has a coordinate");
                (q[c], v[c])
            }
        };
        let par = k[b.parent];
        let d = rot(par.angle, b.joint_in_parent);
        let p = [par.p[0] + d[0], par.p[1] + d[1]];
        let pd = [par.pd[0] - par.omega * d[1], par.pd[1] + par.omega * d[0]];
        let angle = par.angle + th;
        let omega = par.omega + thd;
        let e = rot(angle, b.cm);
        k[i] = Kin {
            angle,
            omega,
            p,
            pd,
            r: [p[0] + e[0], p[1] + e[1]],
            rd: [pd[0] - omega * e[1], pd[1] + omega * e[0]],
        };
    }
    k
}

/// Kinetic energy summed over bodies: rigid `½ m |v_cm|² + ½ I ω²` plus the added-mass energy
/// `½ (a_x u² + a_y v² + a_yaw ω²)` of the mass centre's velocity through the water `(u, v)`
/// in the body's axes.
pub fn kinetic_energy(model: &Model, q: &[f64], v: &[f64], cmd: &[JointCommand]) -> f64 {
    let k = kinematics(model, q, v, cmd);
    model
        .bodies
        .iter()
        .zip(&k)
        .map(|(b, s)| {
            let rel = [s.rd[0] - model.current[0], s.rd[1] - model.current[1]];
            let u = to_body(s.angle, rel);
            let f = &b.fluid;
            0.5 * b.mass * (s.rd[0] * s.rd[0] + s.rd[1] * s.rd[1])
                + 0.5 * b.inertia * s.omega * s.omega
                + 0.5 * (f.added_x * u[0] * u[0] + f.added_y * u[1] * u[1])
                + 0.5 * f.added_yaw * s.omega * s.omega
        })
        .sum()
}

/// Jacobians `∂ṙ_b/∂q̇` (mass centre) and `∂ω_b/∂q̇` of every body: the velocity map is linear,
/// so column `i` is the kinematics at `q̇ = e_i` with the prescribed joints at rest.
pub fn jacobians(model: &Model, q: &[f64], cmd: &[JointCommand]) -> Vec<Vec<([f64; 2], f64)>> {
    let nd = q.len();
    let still: Vec<JointCommand> = cmd
        .iter()
        .map(|c| JointCommand { rate: 0.0, ..*c })
        .collect();
    let mut jac = vec![vec![([0.0; 2], 0.0); nd]; model.bodies.len()];
    for i in 0..nd {
        let mut e = vec![0.0; nd];
        e[i] = 1.0;
        let k = kinematics(model, q, &e, &still);
        for (b, s) in k.iter().enumerate() {
            jac[b][i] = (s.rd, s.omega);
        }
    }
    jac
}

/// Generalised fluid loads `Σ_b J_bᵀ (F_b, N_b)`, with each body's force and moment taken from
/// [`BodyFluid::loads`] at its velocity through the water.
pub fn fluid_loads(model: &Model, q: &[f64], v: &[f64], cmd: &[JointCommand]) -> Vec<f64> {
    let k = kinematics(model, q, v, cmd);
    let jac = jacobians(model, q, cmd);
    let mut g = vec![0.0; q.len()];
    for (b, body) in model.bodies.iter().enumerate() {
        let s = &k[b];
        let rel = [s.rd[0] - model.current[0], s.rd[1] - model.current[1]];
        let (fb, n, _) = body.fluid.loads(to_body(s.angle, rel), s.omega);
        let f = to_world(s.angle, fb);
        for (i, gi) in g.iter_mut().enumerate() {
            let (jt, jr) = jac[b][i];
            *gi += jt[0] * f[0] + jt[1] * f[1] + jr * n;
        }
    }
    g
}

/// Row-major `n × n` matrix product `a b`.
pub fn matmul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            for j in 0..n {
                c[i * n + j] += a[i * n + k] * b[k * n + j];
            }
        }
    }
    c
}

/// Eigenvalues of a symmetric row-major matrix (cyclic Jacobi), ascending.
pub fn sym_eigenvalues(a: &[f64], n: usize) -> Vec<f64> {
    let mut m = a.to_vec();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i * n + j] * m[i * n + j])
            .sum();
        let diag: f64 = (0..n).map(|i| m[i * n + i] * m[i * n + i]).sum();
        if off <= 1e-30 * diag {
            break;
        }
        for p in 0..n {
            for r in p + 1..n {
                let apr = m[p * n + r];
                if apr == 0.0 {
                    continue;
                }
                let theta = (m[r * n + r] - m[p * n + p]) / (2.0 * apr);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akr) = (m[k * n + p], m[k * n + r]);
                    m[k * n + p] = c * akp - s * akr;
                    m[k * n + r] = s * akp + c * akr;
                }
                for k in 0..n {
                    let (apk, ark) = (m[p * n + k], m[r * n + k]);
                    m[p * n + k] = c * apk - s * ark;
                    m[r * n + k] = s * apk + c * ark;
                }
            }
        }
    }
    let mut e: Vec<f64> = (0..n).map(|i| m[i * n + i]).collect();
    e.sort_by(f64::total_cmp);
    e
}

/// Largest absolute entry.
pub fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Build the dynamics, checking the coordinate layout the fixtures assume.
pub fn dynamics(model: Model) -> Dynamics {
    let want = expected_coords(&model);
    let d = Dynamics::new(model).expect("valid model");
    assert_eq!(d.coords(), &want[..], "coordinate layout");
    d
}
