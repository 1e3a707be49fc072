//! The engine's mass matrix and loads against the kinetic energy summed body by body: `M` is
//! symmetric positive-definite, `½ q̇ᵀ M q̇ = T`, `M = ∂²T/∂q̇²`, and the loads are Lagrange's
//! equations of `T` (which checks the bias inertia and the added-mass gyroscopic forces and
//! Munk moments of a whole tree at once).

mod engine_common;

use caudal_core::{JointCommand, Model};
use engine_common::*;

const SEEDS: u64 = 25;

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_added_mass_only_adds_inertia() {
    let model = tree_model(1.0);
    let mut full = dynamics(model.clone());
    let mut rigid = dynamics(tree_model(0.0));
    let nd = full.ndof();
    let mut rng = Rng::new(1);
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let cmd = random_commands(&mut rng, CHANNELS);
        full.assemble(&q, &v, &cmd, false);
        rigid.assemble(&q, &v, &cmd, false);
        let m = full.mass_matrix().to_vec();
        let scale = max_abs(&m);
        for i in 0..nd {
            for j in 0..nd {
                assert!(
                    (m[i * nd + j] - m[j * nd + i]).abs() <= 1e-15 * scale,
                    "M not symmetric at ({i}, {j})"
                );
            }
        }
        let e = sym_eigenvalues(&m, nd);
        let trace: f64 = (0..nd).map(|i| m[i * nd + i]).sum();
        assert!((e.iter().sum::<f64>() - trace).abs() < 1e-12 * trace);
        assert!(e[0] > 0.0, "M not positive-definite: eigenvalues {e:?}");
        // Added mass is a positive semi-definite addition: M − M_rigid ⪰ 0, M_rigid ≻ 0.
        let mr = rigid.mass_matrix();
        assert!(sym_eigenvalues(mr, nd)[0] > 0.0);
        let added: Vec<f64> = m.iter().zip(mr).map(|(a, b)| a - b).collect();
        let ea = sym_eigenvalues(&added, nd);
        assert!(ea[0] > -1e-14 * scale, "added inertia not PSD: {ea:?}");
    }
}

#[test]
fn half_qdot_m_qdot_is_the_kinetic_energy_summed_over_bodies() {
    // With the prescribed joints at rest and still water, T is the quadratic form of M alone.
    let model = tree_model(1.0);
    let mut dy = dynamics(model.clone());
    let nd = dy.ndof();
    let mut rng = Rng::new(2);
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let mut cmd = random_commands(&mut rng, CHANNELS);
        for c in &mut cmd {
            c.rate = 0.0;
        }
        dy.assemble(&q, &v, &cmd, false);
        let m = dy.mass_matrix();
        let mut quad = 0.0;
        for i in 0..nd {
            for j in 0..nd {
                quad += 0.5 * v[i] * m[i * nd + j] * v[j];
            }
        }
        let t = kinetic_energy(&model, &q, &v, &cmd);
        assert!(
            (quad - t).abs() <= 1e-13 * t,
            "½ q̇ᵀMq̇ = {quad} but Σ bodies T = {t}"
        );
    }
}

#[test]
fn engine_kinetic_energy_is_the_sum_over_bodies_in_a_current() {
    let mut model = tree_model(1.0);
    model.current = [0.21, -0.13];
    let mut dy = dynamics(model.clone());
    let nd = dy.ndof();
    let mut rng = Rng::new(3);
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let cmd = random_commands(&mut rng, CHANNELS);
        dy.assemble(&q, &v, &cmd, false);
        let t = kinetic_energy(&model, &q, &v, &cmd);
        assert!((dy.kinetic_energy() - t).abs() <= 1e-13 * t);
    }
}

#[test]
fn mass_matrix_is_the_hessian_of_the_kinetic_energy() {
    // T is quadratic in q̇ (with prescribed rates and a current it has linear and constant parts
    // too), so the central second difference is exact up to rounding for any step.
    let mut model = tree_model(1.0);
    model.current = [-0.17, 0.08];
    let mut dy = dynamics(model.clone());
    let nd = dy.ndof();
    let mut rng = Rng::new(4);
    let h = 0.25;
    for _ in 0..SEEDS {
        let (q, v) = random_state(&mut rng, nd);
        let cmd = random_commands(&mut rng, CHANNELS);
        dy.assemble(&q, &v, &cmd, false);
        let m = dy.mass_matrix().to_vec();
        let t = |di: usize, si: f64, dj: usize, sj: f64| {
            let mut w = v.clone();
            w[di] += si * h;
            w[dj] += sj * h;
            kinetic_energy(&model, &q, &w, &cmd)
        };
        let scale = max_abs(&m);
        for i in 0..nd {
            for j in 0..nd {
                let hess = (t(i, 1.0, j, 1.0) - t(i, 1.0, j, -1.0) - t(i, -1.0, j, 1.0)
                    + t(i, -1.0, j, -1.0))
                    / (4.0 * h * h);
                assert!(
                    (hess - m[i * nd + j]).abs() <= 1e-11 * scale,
                    "∂²T/∂q̇{i}∂q̇{j} = {hess}, M = {}",
                    m[i * nd + j]
                );
            }
        }
    }
}

/// `∂T/∂q̇_i` (exact: T is quadratic in q̇).
fn dt_dv(model: &Model, q: &[f64], v: &[f64], cmd: &[JointCommand], i: usize) -> f64 {
    let mut a = v.to_vec();
    let mut b = v.to_vec();
    a[i] += 1.0;
    b[i] -= 1.0;
    (kinetic_energy(model, q, &a, cmd) - kinetic_energy(model, q, &b, cmd)) / 2.0
}

#[test]
fn loads_are_lagranges_equations_of_the_kinetic_energy() {
    // Without drag, in still water, the engine's g is what Lagrange's equations leave besides
    // M q̈: g_i = Q_i + ∂T/∂q_i − Σ_j ∂²T/∂q̇_i∂q_j q̇_j − Σ_p (∂²T/∂q̇_i∂θ_p θ̇_p + ∂²T/∂q̇_i∂θ̇_p θ̈_p)
    // over the free coordinates q and the prescribed angles θ_p, with Q the joint torques.
    // This holds the bias inertia of the tree and every body's added-mass force and Munk
    // moment to one energy.
    for fluid in [0.0, 1.0] {
        let mut model = tree_model(fluid);
        for b in &mut model.bodies {
            b.fluid.drag_x = 0.0;
            b.fluid.drag_y = 0.0;
        }
        let mut dy = dynamics(model.clone());
        let nd = dy.ndof();
        let mut qdd = vec![0.0; nd];
        let mut rng = Rng::new(5);
        let h = 1e-5;
        for _ in 0..SEEDS {
            let (q, v) = random_state(&mut rng, nd);
            let cmd = random_commands(&mut rng, CHANNELS);
            dy.assemble(&q, &v, &cmd, false);
            let g = dy.generalized_force().to_vec();
            assert!(dy.accelerations(&mut qdd));
            dy.joint_loads(&q, &v, &qdd, &cmd);
            let torques = dy.joint_torques().to_vec();
            let scale = max_abs(&g);
            for i in 0..nd {
                let mut expect = 0.0;
                if let caudal_core::Coord::Joint(b) = dy.coords()[i] {
                    expect += torques[b];
                }
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                expect += (kinetic_energy(&model, &qp, &v, &cmd)
                    - kinetic_energy(&model, &qm, &v, &cmd))
                    / (2.0 * h);
                for j in 0..nd {
                    let mut qp = q.clone();
                    let mut qm = q.clone();
                    qp[j] += h;
                    qm[j] -= h;
                    let mixed = (dt_dv(&model, &qp, &v, &cmd, i) - dt_dv(&model, &qm, &v, &cmd, i))
                        / (2.0 * h);
                    expect -= mixed * v[j];
                }
                for p in 0..CHANNELS {
                    let mut cp = cmd.clone();
                    let mut cm = cmd.clone();
                    cp[p].angle += h;
                    cm[p].angle -= h;
                    let by_angle =
                        (dt_dv(&model, &q, &v, &cp, i) - dt_dv(&model, &q, &v, &cm, i)) / (2.0 * h);
                    let mut cp = cmd.clone();
                    let mut cm = cmd.clone();
                    cp[p].rate += 1.0;
                    cm[p].rate -= 1.0;
                    let by_rate =
                        (dt_dv(&model, &q, &v, &cp, i) - dt_dv(&model, &q, &v, &cm, i)) / 2.0;
                    expect -= by_angle * cmd[p].rate + by_rate * cmd[p].accel;
                }
                assert!(
                    (g[i] - expect).abs() <= 1e-7 * scale,
                    "fluid {fluid}: g[{i}] = {} but Lagrange gives {expect} (scale {scale})",
                    g[i]
                );
            }
        }
    }
}

/// `x = A⁻¹ b` by Gaussian elimination with partial pivoting (the test's own dense solve).
fn dense_solve(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut m = a.to_vec();
    let mut x = b.to_vec();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| m[i * n + k].abs().total_cmp(&m[j * n + k].abs()))
            .expect("a row");
        for j in 0..n {
            m.swap(k * n + j, p * n + j);
        }
        x.swap(k, p);
        for i in k + 1..n {
            let f = m[i * n + k] / m[k * n + k];
            for j in k..n {
                m[i * n + j] -= f * m[k * n + j];
            }
            x[i] -= f * x[k];
        }
    }
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| m[k * n + j] * x[j]).sum();
        x[k] = (x[k] - s) / m[k * n + k];
    }
    x
}

#[test]
fn articulated_accelerations_solve_the_dense_mass_matrix() {
    // The O(n) recursion against the composite-sum M: floating and clamped, branches and
    // prescribed (locked) joints, with and without added mass.
    for (fluid, base) in [
        (1.0, caudal_core::BaseMode::Floating),
        (0.0, caudal_core::BaseMode::Floating),
        (1.0, caudal_core::BaseMode::Clamped),
    ] {
        let mut model = tree_model(fluid);
        model.base = base;
        let mut dy = if base == caudal_core::BaseMode::Floating {
            dynamics(model)
        } else {
            caudal_core::Dynamics::new(model).expect("valid model")
        };
        let nd = dy.ndof();
        let mut rng = Rng::new(7);
        for _ in 0..SEEDS {
            let (q, v) = random_state(&mut rng, nd);
            let cmd = random_commands(&mut rng, CHANNELS);
            dy.assemble(&q, &v, &cmd, false);
            let mut qdd = vec![0.0; nd];
            assert!(dy.accelerations(&mut qdd));
            let want = dense_solve(dy.mass_matrix(), dy.generalized_force(), nd);
            let scale = max_abs(&want).max(1e-300);
            for c in 0..nd {
                assert!(
                    (qdd[c] - want[c]).abs() <= 1e-10 * scale,
                    "{base:?}, fluid {fluid}: q̈[{c}] = {} against {} from the dense M",
                    qdd[c],
                    want[c]
                );
            }
        }
    }
}
