//! The damping and stiffness the engine puts into the implicit stage matrix `M + aC + bK`
//! against central finite differences of the loads they linearise: the damping against the
//! generalised force (fluid and Coriolis), the joints' `k`, `c` against their torques, the tethers' `k JᵀJ`,
//! `c JᵀJ` against the tether loads, and the head-yaw column of `K` against `−M ∂q̈/∂ψ`.

mod engine_common;

use caudal_core::{Coord, Dynamics, JointCommand, Model};
use engine_common::*;

const SEEDS: u64 = 20;

fn in_current(mut m: Model) -> Model {
    m.current = [0.23, -0.11];
    m
}

/// Central difference of a vector function along one coordinate, as columns `∂f_i/∂x_j`.
fn jacobian_fd(n_out: usize, x: &[f64], h: f64, mut f: impl FnMut(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let n = x.len();
    let mut jac = vec![0.0; n_out * n];
    for j in 0..n {
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for i in 0..n_out {
            jac[i * n + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

fn assert_close(what: &str, got: &[f64], want: &[f64], rel: f64, floor: f64) {
    let scale = max_abs(want).max(floor);
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= rel * scale,
            "{what}[{k}]: engine {g}, finite differences {w} (scale {scale})"
        );
    }
}

#[test]
fn projected_fluid_loads_of_the_fixture_are_the_engines() {
    // The drag part of the engine's g (g with drag minus g without) is the drag summed over
    // bodies and projected by the fixture's own Jacobians: the loads differentiated below are
    // the engine's.
    let with = in_current(tree_model(1.0));
    let mut without = with.clone();
    for b in &mut without.bodies {
        b.fluid.drag_x = 0.0;
        b.fluid.drag_y = 0.0;
    }
    let (mut dw, mut dn) = (dynamics(with.clone()), dynamics(without.clone()));
    let nd = dw.ndof();
    let mut rng = Rng::new(11);
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let cmd = random_commands(&mut rng, CHANNELS);
        dw.assemble(&q, &v, &cmd, false);
        dn.assemble(&q, &v, &cmd, false);
        let engine: Vec<f64> = dw
            .generalized_force()
            .iter()
            .zip(dn.generalized_force())
            .map(|(a, b)| a - b)
            .collect();
        let fixture: Vec<f64> = fluid_loads(&with, &q, &v, &cmd)
            .iter()
            .zip(fluid_loads(&without, &q, &v, &cmd))
            .map(|(a, b)| a - b)
            .collect();
        assert_close("drag load", &engine, &fixture, 1e-12, 0.0);
    }
}

/// The engine's generalised force `g(q, q̇)` (coordinate order).
fn generalised_force(dy: &mut Dynamics, q: &[f64], v: &[f64], cmd: &[JointCommand]) -> Vec<f64> {
    dy.assemble(q, v, cmd, false);
    dy.generalized_force().to_vec()
}

#[test]
fn damping_is_minus_the_velocity_derivative_of_the_generalised_force() {
    // D + diag(c) = −∂g/∂q̇: drag (2 c |u| per axis), the added-mass gyroscopic force and
    // Munk moment, and the Coriolis and centripetal forces `−Σ J_bᵀ T_b J̇_b q̇` (quadratic in
    // q̇: 2 Σ J_bᵀ T_b J̇_b), in a current; in a vacuum only the last remain.
    for fluid in [1.0, 0.0] {
        let model = in_current(tree_model(fluid));
        let mut dy = dynamics(model.clone());
        dy.set_coriolis_damping(true);
        let nd = dy.ndof();
        let c = dy.joint_damping().to_vec();
        let mut rng = Rng::new(12);
        for _ in 0..SEEDS {
            let (q, v) = random_state(&mut rng, nd);
            let cmd = random_commands(&mut rng, CHANNELS);
            dy.assemble(&q, &v, &cmd, true);
            let mut d = dy.damping_matrix().to_vec();
            for i in 0..nd {
                d[i * nd + i] += c[i];
            }
            let fd = jacobian_fd(nd, &v, 1e-6, |w| {
                generalised_force(&mut dy, &q, w, &cmd)
                    .into_iter()
                    .map(|x| -x)
                    .collect()
            });
            assert_close(&format!("D (fluid {fluid})"), &d, &fd, 1e-7, 0.0);
        }
    }
}

/// Free-joint torques of the engine at a state (coordinate order).
fn joint_torques(dy: &mut Dynamics, q: &[f64], v: &[f64], cmd: &[JointCommand]) -> Vec<f64> {
    let nd = dy.ndof();
    let mut qdd = vec![0.0; nd];
    dy.assemble(q, v, cmd, false);
    assert!(dy.accelerations(&mut qdd));
    dy.joint_loads(q, v, &qdd, cmd);
    let tq = dy.joint_torques();
    dy.coords()
        .iter()
        .map(|c| match c {
            Coord::Joint(b) => tq[*b],
            _ => 0.0,
        })
        .collect()
}

#[test]
fn joint_stiffness_and_damping_are_the_torque_derivatives() {
    // Springs τ = −k(θ−θ₀) − cθ̇ and servos off their torque limit τ = kp(θ_c−θ) + kd(θ̇_c−θ̇):
    // −∂τ/∂q = diag(k), −∂τ/∂q̇ = diag(c), nothing off the diagonal.
    let model = tree_model(1.0);
    let mut dy = dynamics(model.clone());
    let nd = dy.ndof();
    let (k, c) = (dy.joint_stiffness().to_vec(), dy.joint_damping().to_vec());
    let diag = |x: &[f64]| {
        let mut m = vec![0.0; nd * nd];
        for i in 0..nd {
            m[i * nd + i] = x[i];
        }
        m
    };
    let mut rng = Rng::new(13);
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let cmd = random_commands(&mut rng, CHANNELS);
        let s = servo();
        for (i, co) in dy.coords().iter().enumerate() {
            if let Coord::Joint(3) = co {
                let demand = s.kp * (cmd[1].angle - q[i]) + s.kd * (cmd[1].rate - v[i]);
                assert!(demand.abs() / s.stall_torque + v[i].abs() / s.no_load_speed < 1.0);
            }
        }
        let neg = |t: Vec<f64>| t.into_iter().map(|x| -x).collect::<Vec<_>>();
        let kq = jacobian_fd(nd, &q, 1e-6, |x| neg(joint_torques(&mut dy, x, &v, &cmd)));
        let cv = jacobian_fd(nd, &v, 1e-6, |x| neg(joint_torques(&mut dy, &q, x, &cmd)));
        assert_close("K_joint", &diag(&k), &kq, 1e-8, 0.0);
        assert_close("C_joint", &diag(&c), &cv, 1e-8, 0.0);
    }
}

/// The tether's point, target and their velocities from the fixture's kinematics.
fn tether_ends(
    model: &Model,
    q: &[f64],
    v: &[f64],
    cmd: &[JointCommand],
) -> ([f64; 2], [f64; 2], [f64; 2], [f64; 2]) {
    let t = model.tethers[0];
    let k = kinematics(model, q, v, cmd);
    let s = k[t.body];
    let arm = to_world(s.angle, t.point);
    let p = [s.p[0] + arm[0], s.p[1] + arm[1]];
    let vp = [s.pd[0] - s.omega * arm[1], s.pd[1] + s.omega * arm[0]];
    let h = k[0];
    let (cx, cy) = (cmd[t.channels[0]], cmd[t.channels[1]]);
    let rt = to_world(h.angle, [cx.angle, cy.angle]);
    let target = [h.p[0] + rt[0], h.p[1] + rt[1]];
    let rr = to_world(h.angle, [cx.rate, cy.rate]);
    let vt = [
        h.pd[0] - h.omega * rt[1] + rr[0],
        h.pd[1] + h.omega * rt[0] + rr[1],
    ];
    (p, target, vp, vt)
}

/// Generalised tether load `J_dᵀ f` with `d = p − target`, `f = −k d − c ḋ`, `J_d = ∂ḋ/∂q̇`.
fn tether_load(model: &Model, q: &[f64], v: &[f64], cmd: &[JointCommand]) -> Vec<f64> {
    let t = model.tethers[0];
    let (stiffness, damping) = t.hold.penalty().expect("a penalty tether");
    let (p, target, vp, vt) = tether_ends(model, q, v, cmd);
    let f = [
        -stiffness * (p[0] - target[0]) - damping * (vp[0] - vt[0]),
        -stiffness * (p[1] - target[1]) - damping * (vp[1] - vt[1]),
    ];
    let still: Vec<JointCommand> = cmd
        .iter()
        .map(|c| JointCommand { rate: 0.0, ..*c })
        .collect();
    (0..q.len())
        .map(|i| {
            let mut e = vec![0.0; q.len()];
            e[i] = 1.0;
            let (_, _, a, b) = tether_ends(model, q, &e, &still);
            (a[0] - b[0]) * f[0] + (a[1] - b[1]) * f[1]
        })
        .collect()
}

const TETHER_CHANNELS: usize = 5;

#[test]
fn tether_load_of_the_fixture_is_the_engines() {
    let with = tethered_model(1.0);
    let (mut dw, mut dn) = (dynamics(with.clone()), dynamics(tree_model(1.0)));
    let nd = dw.ndof();
    let mut rng = Rng::new(14);
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let mut cmd = random_commands(&mut rng, TETHER_CHANNELS);
        cmd[3].angle = -0.3;
        dw.assemble(&q, &v, &cmd, false);
        dn.assemble(&q, &v, &cmd, false);
        let engine: Vec<f64> = dw
            .generalized_force()
            .iter()
            .zip(dn.generalized_force())
            .map(|(a, b)| a - b)
            .collect();
        assert_close(
            "tether load",
            &engine,
            &tether_load(&with, &q, &v, &cmd),
            1e-11,
            0.0,
        );
    }
}

#[test]
fn tether_damping_is_minus_the_velocity_derivative_of_the_tether_load() {
    // ḋ is linear in q̇, so c JᵀJ is exact at any state, stretched or not.
    let model = tethered_model(1.0);
    let mut dy = dynamics(model.clone());
    let nd = dy.ndof();
    let mut rng = Rng::new(15);
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let mut cmd = random_commands(&mut rng, TETHER_CHANNELS);
        cmd[3].angle = -0.3;
        dy.assemble(&q, &v, &cmd, true);
        // Linear in q̇: any step is exact, and a long one keeps the rounding of the stiff
        // spring's large force out of the difference.
        let fd = jacobian_fd(nd, &v, 0.5, |w| {
            tether_load(&model, &q, w, &cmd)
                .into_iter()
                .map(|x| -x)
                .collect()
        });
        assert_close("C_tether", dy.tether_damping(), &fd, 1e-10, 0.0);
    }
}

#[test]
fn tether_stiffness_is_minus_the_position_derivative_of_the_tether_load_at_rest() {
    // k JᵀJ is the whole stiffness when the pin carries no force (d = 0, ḋ ≡ 0: at rest with
    // the target on the point); a loaded pin adds the geometric term −(∂J/∂q)ᵀ f, which the
    // stage matrix leaves out (it is symmetric positive semi-definite by construction).
    let model = tethered_model(1.0);
    let mut dy = dynamics(model.clone());
    let nd = dy.ndof();
    let mut rng = Rng::new(16);
    for _ in 0..SEEDS {
        let (q, _) = random_state(&mut rng, nd);
        let v = vec![0.0; nd];
        let mut cmd = random_commands(&mut rng, TETHER_CHANNELS);
        for c in &mut cmd {
            c.rate = 0.0;
        }
        // Put the target on the point, in head coordinates.
        let (p, _, _, _) = tether_ends(&model, &q, &v, &cmd);
        let local = to_body(q[2], [p[0] - q[0], p[1] - q[1]]);
        cmd[3].angle = local[0];
        cmd[4].angle = local[1];
        dy.assemble(&q, &v, &cmd, true);
        assert!(max_abs(&tether_load(&model, &q, &v, &cmd)) < 1e-9);
        let fd = jacobian_fd(nd, &q, 1e-6, |x| {
            tether_load(&model, x, &v, &cmd)
                .into_iter()
                .map(|x| -x)
                .collect()
        });
        let k = dy.tether_stiffness().to_vec();
        assert_close("K_tether", &k, &fd, 1e-7, 0.0);
        assert!(sym_eigenvalues(&k, nd)[0] > -1e-9 * max_abs(&k));
    }
}

/// `q̈` of the engine at a state.
fn accelerations(dy: &mut Dynamics, q: &[f64], v: &[f64], cmd: &[JointCommand]) -> Vec<f64> {
    let mut qdd = vec![0.0; dy.ndof()];
    dy.assemble(q, v, cmd, false);
    assert!(dy.accelerations(&mut qdd));
    qdd
}

fn check_yaw_stiffness(model: Model, channels: usize, seed: u64) {
    let mut dy = dynamics(model);
    let nd = dy.ndof();
    let mut rng = Rng::new(seed);
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let mut cmd = random_commands(&mut rng, channels);
        if channels > CHANNELS {
            cmd[3].angle = -0.3;
        }
        let qdd = accelerations(&mut dy, &q, &v, &cmd);
        dy.assemble(&q, &v, &cmd, true);
        let m = dy.mass_matrix().to_vec();
        let k = dy.yaw_stiffness_column(&v, &qdd).to_vec();
        // −M ∂q̈/∂ψ, by central differences of the engine's own accelerations.
        let h = 1e-5;
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[2] += h;
        qm[2] -= h;
        let (ap, am) = (
            accelerations(&mut dy, &qp, &v, &cmd),
            accelerations(&mut dy, &qm, &v, &cmd),
        );
        let fd: Vec<f64> = (0..nd)
            .map(|i| {
                -(0..nd)
                    .map(|j| m[i * nd + j] * (ap[j] - am[j]) / (2.0 * h))
                    .sum::<f64>()
            })
            .collect();
        assert_close("K_yaw", &k, &fd, 1e-6, 0.0);
    }
}

#[test]
fn yaw_stiffness_is_minus_m_times_the_yaw_derivative_of_the_accelerations() {
    // Turning the whole robot at fixed world velocities turns its velocity through the water
    // and its translational accelerations: K_{·ψ} = q̈_y M_{·x} − q̈_x M_{·y} + D_{·x} w_y − D_{·y} w_x
    // (w the head's velocity through the water) is exact, since every load is unchanged by a
    // rotation of the whole and depends on the head's velocity only through the water's.
    check_yaw_stiffness(in_current(tree_model(1.0)), CHANNELS, 17);
    check_yaw_stiffness(in_current(tethered_model(1.0)), TETHER_CHANNELS, 18);
}

#[test]
fn clamped_head_has_no_yaw_stiffness() {
    let mut model = tree_model(1.0);
    model.base = caudal_core::BaseMode::Clamped;
    let mut dy = Dynamics::new(model).expect("model");
    let nd = dy.ndof();
    let mut rng = Rng::new(19);
    let q: Vec<f64> = (0..nd).map(|_| rng.range(-1.0, 1.0)).collect();
    let v: Vec<f64> = (0..nd).map(|_| rng.range(-3.0, 3.0)).collect();
    let cmd = random_commands(&mut rng, CHANNELS);
    let mut qdd = vec![0.0; nd];
    dy.assemble(&q, &v, &cmd, true);
    assert!(dy.accelerations(&mut qdd));
    assert!(dy.yaw_stiffness_column(&v, &qdd).iter().all(|&x| x == 0.0));
}
