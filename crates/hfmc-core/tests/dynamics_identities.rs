//! Identities between the algorithms and finite-difference checks, on the paper arm and on
//! random trees (fixed seeds).

use crate::common;

use common::*;
use hfmc_core::algorithms::*;
use hfmc_core::robots::paper_arm;
use hfmc_core::spatial::Se3;
use hfmc_core::{Data, Model};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Finite-difference step: central differences have error O(h²) ≈ 1e-10 relative and
/// round-off ≈ eps/h ≈ 1e-11 of the scale. Measured: every check passes at 1e-8 and some
/// fail at 1e-9 (the random trees' conditioning); the limit leaves a factor ≥ 10.
const H: f64 = 1e-5;
const FD_TOL: f64 = 1e-7;
/// Identities between algorithms hold to round-off: measured below 1e-12 relative (all
/// pass at 1e-12); the limit leaves a factor ≥ 10.
const ID_TOL: f64 = 1e-11;

fn models() -> Vec<Model> {
    let mut v = vec![paper_arm()];
    for seed in 0..12u64 {
        v.push(random_tree(seed, 1 + (seed as usize % 9)));
    }
    // joints about and along ±e_x, ±e_y, ±e_z (the algorithms' axis-picking shortcuts)
    for seed in 100..106u64 {
        v.push(random_tree_axes(seed, 4 + (seed as usize % 5), true));
    }
    v
}

fn tool(model: &Model) -> hfmc_core::FrameId {
    model
        .frame_id("tool")
        .or_else(|_| model.frame_id("ee"))
        .unwrap()
}

fn offset(q: &[f64], dir: &[f64], h: f64) -> Vec<f64> {
    q.iter().zip(dir).map(|(a, b)| a + h * b).collect()
}

fn scale_of(x: &[f64]) -> f64 {
    x.iter().map(|v| v.abs()).fold(1.0, f64::max)
}

fn check_identities(model: &Model, seed: u64) {
    let mut r = rng(seed);
    let mut d = Data::new(model);
    let n = model.dof();
    for _ in 0..5 {
        let s = random_state(&mut r, model);
        let g = gravity(model, &mut d, &s.q).unwrap().clone();
        let zero = vec![0.0; n];
        // gravity = rnea(q, 0, 0)
        let g2 = rnea(model, &mut d, &s.q, &zero, &zero).unwrap().clone();
        assert!(max_abs_diff(g.as_slice(), g2.as_slice()) < ID_TOL * scale_of(g.as_slice()));
        // nle = rnea(q, v, 0)
        let nle = nonlinear_effects(model, &mut d, &s.q, &s.v)
            .unwrap()
            .clone();
        let nle2 = rnea(model, &mut d, &s.q, &s.v, &zero).unwrap().clone();
        assert!(max_abs_diff(nle.as_slice(), nle2.as_slice()) < ID_TOL * scale_of(nle.as_slice()));
        // CRBA columns = rnea(q, 0, e_i) - N
        let m = mass_matrix(model, &mut d, &s.q).unwrap().clone();
        assert!((&m - m.transpose()).norm() == 0.0, "M is filled symmetric");
        for i in 0..n {
            let mut e = vec![0.0; n];
            e[i] = 1.0;
            let col = rnea(model, &mut d, &s.q, &zero, &e).unwrap() - &g;
            let diff = (m.column(i) - col).amax();
            assert!(diff < ID_TOL * m.amax().max(1.0), "CRBA column {i}: {diff}");
        }
        // M positive definite
        assert!(m.clone().cholesky().is_some());
        // C(q, 0) = 0 and C v = nle - N
        let c0 = coriolis_matrix(model, &mut d, &s.q, &zero).unwrap().clone();
        assert_eq!(c0.amax(), 0.0);
        let c = coriolis_matrix(model, &mut d, &s.q, &s.v).unwrap().clone();
        let cv = &c * DVector::from_column_slice(&s.v);
        let diff = (cv - (&nle - &g)).amax();
        assert!(diff < ID_TOL * scale_of(nle.as_slice()), "C v: {diff}");
        // Mdot = C + C^T (central differences along v)
        let mp = mass_matrix(model, &mut d, &offset(&s.q, &s.v, H))
            .unwrap()
            .clone();
        let mm = mass_matrix(model, &mut d, &offset(&s.q, &s.v, -H))
            .unwrap()
            .clone();
        let mdot = (mp - mm) / (2.0 * H);
        let diff = (&mdot - (&c + c.transpose())).amax();
        assert!(
            diff < FD_TOL * mdot.amax().max(1.0),
            "Mdot = C + C^T: {diff}"
        );
        // Mdot - 2C skew
        let sk = &mdot - &c * 2.0;
        assert!((&sk + sk.transpose()).amax() < FD_TOL * mdot.amax().max(1.0));
        // forward dynamics inverts rnea
        let tau = rnea(model, &mut d, &s.q, &s.v, &s.a).unwrap().clone();
        let qdd = forward_dynamics(model, &mut d, &s.q, &s.v, tau.as_slice())
            .unwrap()
            .clone();
        let diff = max_abs_diff(qdd.as_slice(), &s.a);
        assert!(diff < 1e-8, "forward dynamics: {diff}");
    }
}

/// The twist (v, ω) = (Rᵀȧ, (RᵀṘ)^∨) from central differences of two poses.
fn twist_fd(p: &Se3, m: &Se3, x: &Se3, h: f64) -> Vector6<f64> {
    let adot = (p.trans - m.trans) / (2.0 * h);
    let rdot: Matrix3<f64> = (p.rot - m.rot) / (2.0 * h);
    let w = x.rot.transpose() * rdot;
    let v = x.rot.transpose() * adot;
    Vector6::new(v.x, v.y, v.z, w[(2, 1)], w[(0, 2)], w[(1, 0)])
}

fn check_jacobians(model: &Model, seed: u64) {
    let mut r = rng(seed + 1000);
    let mut d = Data::new(model);
    let f = tool(model);
    for _ in 0..5 {
        let s = random_state(&mut r, model);
        let j = frame_jacobian(model, &mut d, &s.q, f).unwrap().clone();
        let x = frame_pose(model, &mut d, &s.q, f).unwrap();
        let p = frame_pose(model, &mut d, &offset(&s.q, &s.v, H), f).unwrap();
        let m = frame_pose(model, &mut d, &offset(&s.q, &s.v, -H), f).unwrap();
        let fd = twist_fd(&p, &m, &x, H);
        let jv = &j * DVector::from_column_slice(&s.v);
        assert!((jv - fd).amax() < FD_TOL * jv.amax().max(1.0), "J q̇ vs FD");
        // frame_velocity agrees with J q̇
        let vel = frame_velocity(model, &mut d, &s.q, &s.v, f)
            .unwrap()
            .to_vector();
        assert!((vel - jv).amax() < ID_TOL * jv.amax().max(1.0));
        // J̇ q̇ = d/dt (J(q + t v)) v
        let jp = frame_jacobian(model, &mut d, &offset(&s.q, &s.v, H), f)
            .unwrap()
            .clone();
        let jm = frame_jacobian(model, &mut d, &offset(&s.q, &s.v, -H), f)
            .unwrap()
            .clone();
        let jdot_fd = (jp - jm) / (2.0 * H);
        let jdot = frame_jacobian_dot(model, &mut d, &s.q, &s.v, f)
            .unwrap()
            .clone();
        let diff = (&jdot - &jdot_fd).amax();
        assert!(diff < FD_TOL * jdot_fd.amax().max(1.0), "J̇ vs FD: {diff}");
        // frame_jacobian walks back from the frame over the placements; frame_jacobian_dot
        // builds J from the world poses of forward kinematics: the same J to rounding
        let mut d2 = Data::new(model);
        frame_jacobian_dot(model, &mut d2, &s.q, &s.v, f).unwrap();
        let diff = (&d2.jacobian - &j).amax();
        assert!(
            diff < 1e-13 * j.amax().max(1.0),
            "J backward vs forward: {diff}"
        );
        // with the pose from the same walk
        let (j2, pose) = frame_jacobian_and_pose(model, &mut d2, &s.q, f).unwrap();
        assert_eq!(j2, &j, "frame_jacobian_and_pose's J is frame_jacobian's");
        let diff = (pose.rot - x.rot)
            .amax()
            .max((pose.trans - x.trans).amax() / x.trans.amax().max(1.0));
        assert!(
            diff < 1e-13,
            "frame_jacobian_and_pose's pose vs frame_pose: {diff}"
        );
        let jdot_v = jdot_fd * DVector::from_column_slice(&s.v);
        let diff = (&jdot * DVector::from_column_slice(&s.v) - jdot_v).amax();
        assert!(
            diff < FD_TOL * jdot_v.amax().max(1.0),
            "J̇ q̇ from the matrix: {diff}"
        );
        let jdqd = frame_jdot_qdot(model, &mut d, &s.q, &s.v, f).unwrap();
        let diff = (DVector::from_column_slice(jdqd.as_slice()) - jdot_v).amax();
        assert!(diff < FD_TOL * jdot_v.amax().max(1.0), "J̇q̇ vs FD: {diff}");
    }
}

/// d/dt (T + U) = q̇ᵀ τ along the motion that τ produces.
fn check_energy(model: &Model, seed: u64) {
    let mut r = rng(seed + 2000);
    let mut d = Data::new(model);
    for _ in 0..5 {
        let s = random_state(&mut r, model);
        // the torque that produces a moderate acceleration (a large q̈ would swamp the
        // finite difference with its O(h²·q̈³) error on the light wrist of the paper arm)
        let tau: Vec<f64> = rnea(model, &mut d, &s.q, &s.v, &s.a)
            .unwrap()
            .iter()
            .copied()
            .collect();
        let qdd = forward_dynamics(model, &mut d, &s.q, &s.v, &tau)
            .unwrap()
            .clone();
        let at = |t: f64, d: &mut Data| {
            let q: Vec<f64> = (0..model.dof())
                .map(|i| s.q[i] + s.v[i] * t + 0.5 * qdd[i] * t * t)
                .collect();
            let v: Vec<f64> = (0..model.dof()).map(|i| s.v[i] + qdd[i] * t).collect();
            energy(model, d, &q, &v)
        };
        let de = (at(H, &mut d) - at(-H, &mut d)) / (2.0 * H);
        let power: f64 = s.v.iter().zip(&tau).map(|(a, b)| a * b).sum();
        assert!(
            (de - power).abs() < FD_TOL * power.abs().max(1.0) * 10.0,
            "energy balance of {}: dE/dt = {de}, power = {power}",
            model.name()
        );
    }
}

#[test]
fn identities_on_paper_arm_and_random_trees() {
    for (k, m) in models().iter().enumerate() {
        check_identities(m, k as u64);
    }
}

#[test]
fn jacobians_match_finite_differences() {
    for (k, m) in models().iter().enumerate() {
        check_jacobians(m, k as u64);
    }
}

#[test]
fn energy_balance() {
    for (k, m) in models().iter().enumerate() {
        check_energy(m, k as u64);
    }
}

#[test]
fn property_random_trees() {
    let config = Config {
        cases: 48,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    runner
        .run(&(any::<u64>(), 1usize..12), |(seed, n)| {
            let m = random_tree(seed, n);
            check_identities(&m, seed);
            check_jacobians(&m, seed);
            check_energy(&m, seed);
            Ok(())
        })
        .unwrap();
}

#[test]
fn paper_arm_gravity_at_zero_is_known() {
    // At q = 0 the arm points along +x (links 2, 3) from the shoulder at height 0.2.
    // Joint 2 (axis y) carries link 2 (com 0.2363), link 3 (com 0.4726 + 0.3819) and the disc
    // at 1.2364. Gravity turns the arm about +y; holding it takes N2 = −g Σ m x.
    let arm = paper_arm();
    let mut d = Data::new(&arm);
    let g = gravity(&arm, &mut d, &[0.0; 6]).unwrap().clone();
    let m = [0.779476, 1.259763, 2.0];
    let (l2, l3) = (0.4726, 0.7638);
    let moment = m[0] * l2 / 2.0 + m[1] * (l2 + l3 / 2.0) + m[2] * (l2 + l3);
    assert!((g[1] + 9.81 * moment).abs() < 1e-4, "N2 = {}", g[1]);
    assert!((g[2] + 9.81 * (m[1] * l3 / 2.0 + m[2] * l3)).abs() < 1e-4);
    assert!(g[0].abs() < 1e-12);
    let _ = (DMatrix::<f64>::zeros(1, 1), Vector3::<f64>::zeros());
}

#[test]
fn bad_inputs_are_typed_errors() {
    let arm = paper_arm();
    let mut d = Data::new(&arm);
    let ok = [0.0; 6];
    let e = rnea(&arm, &mut d, &[0.0; 5], &ok, &ok).unwrap_err();
    assert!(matches!(
        e,
        hfmc_core::Error::DimensionMismatch {
            what: "q",
            expected: 6,
            got: 5
        }
    ));
    let mut bad = ok;
    bad[3] = f64::NAN;
    let e = mass_matrix(&arm, &mut d, &bad).unwrap_err();
    assert!(matches!(
        e,
        hfmc_core::Error::NonFiniteInput {
            what: "q",
            index: 3,
            ..
        }
    ));
    bad[3] = f64::INFINITY;
    let e = forward_dynamics(&arm, &mut d, &ok, &ok, &bad).unwrap_err();
    assert!(matches!(
        e,
        hfmc_core::Error::NonFiniteInput {
            what: "tau",
            index: 3,
            ..
        }
    ));
    let e = coriolis_matrix(&arm, &mut d, &ok, &bad).unwrap_err();
    assert!(matches!(
        e,
        hfmc_core::Error::NonFiniteInput {
            what: "v",
            index: 3,
            ..
        }
    ));
    assert!(arm.frame_id("nope").is_err());
}
