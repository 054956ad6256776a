//! The constrained robot (paper §3–§7, §9.1) on random states of the paper arm and of the
//! UR5 touching a sphere and a plane, and the constraints' own geometry.

use crate::common;

use std::sync::Arc;

use common::*;
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::{
    Constraint, DiscOnPlane, DiscOnSphere, PointOnSurface, Sphere, TwistMatrix,
};
use hfmc_core::partition::{Partition, PartitionData};
use hfmc_core::spatial::{Motion, Se3, axis_angle};
use hfmc_core::{Data, Model, algorithms};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use rand::Rng;

/// Identities that hold to round-off; scaled by the size of the quantities compared.
/// Measured: all pass at 1e-12, two fail at 1e-13 (those through M⁻¹ and M_λ on the UR5);
/// the limit leaves a factor ≥ 10.
const TOL: f64 = 1e-11;
/// Finite differences (central, h = 1e-6: truncation ≈ 1e-12, round-off ≈ ε/h ≈ 2e-10;
/// measured: all pass at 1e-8, Ṁ_u fails at 1e-9); the limit leaves a factor ≥ 10.
const H: f64 = 1e-6;
const FD_TOL: f64 = 1e-7;

fn robots() -> Vec<(Model, &'static str)> {
    let mut v = vec![(hfmc_core::robots::paper_arm(), "ee")];
    if let Some(ur5) = example_robot("ur_description/urdf/ur5_robot.urdf") {
        v.push((ur5, "tool0"));
    }
    v
}

/// The three contacts, each placed so that the tool frame at `pose` lies on it.
fn contacts_through(pose: &Se3) -> Vec<Box<dyn Constraint>> {
    let n = pose.rot.column(2).into_owned();
    let r = 0.4;
    vec![
        Box::new(DiscOnSphere::new(pose.trans - n * r, r, 0.02).unwrap()),
        Box::new(DiscOnPlane::new(pose.trans, n, 0.05).unwrap()),
        Box::new(PointOnSurface::new(Arc::new(Sphere {
            center: pose.trans - n * 0.3,
            radius: 0.3,
        }))),
    ]
}

struct Case {
    sys: ConstrainedRobot<Box<dyn Constraint>>,
    cd: ConstrainedData,
    q: Vec<f64>,
    v: Vec<f64>,
}

/// Random states on Σ (q̇ in σ_q) for every robot and contact.
fn cases(seed: u64, per_robot: usize) -> Vec<Case> {
    let mut r = rng(seed);
    let mut out = Vec::new();
    for (model, frame) in robots() {
        for _ in 0..per_robot {
            let q = random_regular_q(&mut r, &model, frame);
            let mut d = Data::new(&model);
            let f = model.frame_id(frame).unwrap();
            let pose = algorithms::frame_pose(&model, &mut d, &q, f).unwrap();
            for c in contacts_through(&pose) {
                let sys = ConstrainedRobot::with_frame_name(model.clone(), c, frame).unwrap();
                let mut cd = ConstrainedData::new(&sys);
                sys.update_position(&mut cd, &q).unwrap();
                // q̇ = (I − E⁺E) w lies in σ_q
                let v = in_null_space(cd.e_q().unwrap(), &random_vec(&mut r, model.dof(), 1.5));
                out.push(Case {
                    sys,
                    cd,
                    q: q.clone(),
                    v,
                });
            }
        }
    }
    out
}

fn amax(x: &DVector<f64>) -> f64 {
    x.amax().max(1.0)
}

#[test]
fn residual_vanishes_on_sigma_and_v_in_sigma() {
    for mut c in cases(1, 4) {
        c.sys.update(&mut c.cd, &c.q, &c.v, false).unwrap();
        assert!(
            c.cd.residual().unwrap().amax() < 1e-12,
            "{}: Ψ = {}",
            c.sys.constraint().name(),
            c.cd.residual().unwrap()
        );
        let ev = c.cd.e_q().unwrap() * DVector::from_column_slice(&c.v);
        assert!(ev.amax() < 1e-12);
    }
}

#[test]
fn note_6_1_force_space_torques_leave_accelerations_unchanged() {
    let mut r = rng(2);
    for mut c in cases(2, 4) {
        let n = c.sys.dof();
        let tau0 = DVector::from_vec(random_vec(&mut r, n, 5.0));
        c.sys.update(&mut c.cd, &c.q, &c.v, false).unwrap();
        c.sys.dynamics(&mut c.cd, tau0.as_slice()).unwrap();
        let qdd0 = c.cd.qdd().unwrap().clone();
        let lambda0 = c.cd.lambda().unwrap().clone();
        let l = DVector::from_vec(random_vec(&mut r, c.sys.dim(), 20.0));
        let tau = &tau0 + c.cd.e_q().unwrap().transpose() * &l;
        c.sys.dynamics(&mut c.cd, tau.as_slice()).unwrap();
        let diff = (c.cd.qdd().unwrap() - &qdd0).amax();
        assert!(
            diff < TOL * amax(&qdd0),
            "{}: q̈ changed by {diff}",
            c.sys.constraint().name()
        );
        // the contact force takes the added torque up (λ decreases by l)
        assert!((c.cd.lambda().unwrap() - (&lambda0 - &l)).amax() < TOL * amax(&lambda0));
    }
}

#[test]
fn note_6_2_complement_torques_leave_contact_force_unchanged() {
    let mut r = rng(3);
    for mut c in cases(3, 4) {
        let n = c.sys.dof();
        let tau0 = DVector::from_vec(random_vec(&mut r, n, 5.0));
        let extra = random_vec(&mut r, n, 5.0);
        // the part of `extra` in the mass-orthogonal complement
        let (tm, tf) = c.sys.split_torque(&mut c.cd, &c.q, &extra).unwrap();
        let (tm, tf) = (tm.clone(), tf.clone());
        assert!((&tm + &tf - DVector::from_vec(extra.clone())).amax() < 1e-12 * 5.0);
        c.sys.update(&mut c.cd, &c.q, &c.v, false).unwrap();
        c.sys.dynamics(&mut c.cd, tau0.as_slice()).unwrap();
        let lambda0 = c.cd.lambda().unwrap().clone();
        c.sys.dynamics(&mut c.cd, (&tau0 + &tm).as_slice()).unwrap();
        let diff = (c.cd.lambda().unwrap() - &lambda0).amax();
        assert!(
            diff < TOL * amax(&lambda0),
            "{}: λ changed by {diff}",
            c.sys.constraint().name()
        );
        // E_q M⁻¹ τ_motion = 0, and τ_force ∈ range(E_qᵀ)
        let minv = c.cd.mass().unwrap().clone().try_inverse().unwrap();
        assert!((c.cd.e_q().unwrap() * &minv * &tm).amax() < TOL * amax(&tm));
        let e = c.cd.e_q().unwrap().clone();
        let coeff = (&e * e.transpose()).try_inverse().unwrap() * (&e * &tf);
        assert!((e.transpose() * coeff - &tf).amax() < TOL * amax(&tf));
    }
}

#[test]
fn projectors_beta_alpha() {
    for mut c in cases(4, 3) {
        let n = c.sys.dof();
        c.sys.update_position(&mut c.cd, &c.q).unwrap();
        let mut beta = DMatrix::zeros(n, n);
        c.sys.beta_t(&c.cd, &mut beta).unwrap();
        assert!(
            (&beta * &beta - &beta).amax() < TOL * beta.amax().max(1.0),
            "β² = β"
        );
        let alpha = DMatrix::identity(n, n) - &beta;
        assert!((&alpha * &alpha - &alpha).amax() < TOL * alpha.amax().max(1.0));
        assert!((&alpha + &beta - DMatrix::identity(n, n)).amax() < 1e-14 * beta.amax().max(1.0));
        // α_qᵀ E_qᵀ = 0 (Note 6.1's proof) and β_qᵀ from (15) directly
        assert!((&alpha * c.cd.e_q().unwrap().transpose()).amax() < TOL);
        let minv = c.cd.mass().unwrap().clone().try_inverse().unwrap();
        let ml = (c.cd.e_q().unwrap() * &minv * c.cd.e_q().unwrap().transpose())
            .try_inverse()
            .unwrap();
        let beta15 = c.cd.e_q().unwrap().transpose() * ml * c.cd.e_q().unwrap() * minv;
        assert!((&beta15 - &beta).amax() < TOL * beta.amax().max(1.0));
    }
}

#[test]
fn forward_dynamics_agrees_with_kkt() {
    let mut r = rng(5);
    for mut c in cases(5, 4) {
        let (n, m) = (c.sys.dof(), c.sys.dim());
        let tau = random_vec(&mut r, n, 5.0);
        // random velocity off σ too: (18) must still agree with the KKT system
        let v = random_vec(&mut r, n, 1.0);
        let (qdd, lambda) = c.sys.forward_dynamics(&mut c.cd, &c.q, &v, &tau).unwrap();
        let (qdd, lambda) = (qdd.clone(), lambda.clone());
        let mut kkt = DMatrix::zeros(n + m, n + m);
        kkt.view_mut((0, 0), (n, n)).copy_from(c.cd.mass().unwrap());
        kkt.view_mut((0, n), (n, m))
            .copy_from(&c.cd.e_q().unwrap().transpose());
        kkt.view_mut((n, 0), (m, n)).copy_from(c.cd.e_q().unwrap());
        let mut rhs = DVector::zeros(n + m);
        for i in 0..n {
            rhs[i] = tau[i] - c.cd.nle().unwrap()[i];
        }
        for i in 0..m {
            rhs[n + i] = -c.cd.e_q_dot_qdot().unwrap()[i];
        }
        let sol = kkt.lu().solve(&rhs).unwrap();
        // [M Eᵀ; E 0] [q̈; −λ] = [τ − C q̇ − N; −Ė q̇]
        assert!((sol.rows(0, n) - &qdd).amax() < TOL * amax(&qdd));
        assert!((sol.rows(n, m) + &lambda).amax() < TOL * amax(&lambda));
        // (16): D_q = E_qᵀ λ
        let mut dq = DVector::zeros(n);
        c.sys.contact_torques(&c.cd, &lambda, &mut dq).unwrap();
        let mq = c.cd.mass().unwrap() * &qdd + c.cd.nle().unwrap() - DVector::from_vec(tau.clone());
        assert!((mq - dq).amax() < TOL * amax(&lambda) * 10.0);
    }
}

fn partition_for(c: &mut Case) -> (Partition, PartitionData) {
    c.sys.update_position(&mut c.cd, &c.q).unwrap();
    let p = Partition::from_constraint_jacobian(c.cd.e_q().unwrap()).unwrap();
    let pd = PartitionData::new(c.sys.dof(), c.sys.free_dof());
    (p, pd)
}

#[test]
fn decoupled_loops_35_36_with_torques_34() {
    let mut r = rng(6);
    for mut c in cases(6, 4) {
        let (n, m, f) = (c.sys.dof(), c.sys.dim(), c.sys.free_dof());
        let (p, mut pd) = partition_for(&mut c);
        c.sys.update(&mut c.cd, &c.q, &c.v, true).unwrap();
        pd.update(&p, &c.cd).unwrap();
        // E_q B_u = 0 (28), A B_u = I
        assert!((c.cd.e_q().unwrap() * &pd.b_u).amax() < TOL);
        assert!((p.matrix() * &pd.b_u - DMatrix::identity(f, f)).amax() < TOL);
        let tau_u = DVector::from_vec(random_vec(&mut r, f, 3.0));
        let tau_l = DVector::from_vec(random_vec(&mut r, m, 10.0));
        // (34)
        let mu_inv = pd.m_u.clone().try_inverse().unwrap();
        let tau = c.cd.mass().unwrap() * &pd.b_u * &mu_inv * &tau_u
            + c.cd.e_q().unwrap().transpose() * &tau_l;
        c.sys.dynamics(&mut c.cd, tau.as_slice()).unwrap();
        let udd = p.matrix() * c.cd.qdd().unwrap();
        // (35): M_u ü + C_u u̇ + N_u = τ_u, with C_u u̇ both from the vector and the matrix
        let lhs = &pd.m_u * &udd + &pd.c_u_u_dot_plus_n_u;
        assert!(
            (&lhs - &tau_u).amax() < TOL * amax(&tau_u),
            "(35): {}",
            (&lhs - &tau_u).amax()
        );
        let lhs2 = &pd.m_u * &udd + &pd.c_u * &pd.u_dot + &pd.n_u;
        assert!(
            (&lhs2 - &tau_u).amax() < TOL * amax(&tau_u),
            "(35) with C_u"
        );
        // (36): −λ + C_λ q̇ + N_λ = τ_λ
        let mut cl = DVector::zeros(m);
        c.sys
            .c_lambda_qdot_plus_n_lambda(&mut c.cd, &mut cl)
            .unwrap();
        let lhs = -c.cd.lambda().unwrap() + cl;
        assert!((&lhs - &tau_l).amax() < TOL * amax(&tau_l), "(36)");
        // an `out` of the wrong length is a typed error naming it, not a panic
        let mut wrong = DVector::zeros(m + 1);
        match c.sys.c_lambda_qdot_plus_n_lambda(&mut c.cd, &mut wrong) {
            Err(hfmc_core::Error::DimensionMismatch {
                what,
                expected,
                got,
            }) => {
                assert!(what.contains("out"), "{what}");
                assert_eq!((expected, got), (m, m + 1));
            }
            other => panic!("a wrong-sized out gave {other:?}"),
        }
        // q̈ = B_u ü + Ḃ_u u̇
        let rec = &pd.b_u * &udd + &pd.b_u_dot_u_dot;
        assert!((rec - c.cd.qdd().unwrap()).amax() < TOL * amax(c.cd.qdd().unwrap()));
        let _ = n;
    }
}

#[test]
fn mdot_u_minus_2c_u_is_skew() {
    for mut c in cases(7, 3) {
        let f = c.sys.free_dof();
        let (p, mut pd) = partition_for(&mut c);
        let mu_at = |c: &mut Case, pd: &mut PartitionData, q: &[f64]| {
            c.sys.update(&mut c.cd, q, &c.v.clone(), false).unwrap();
            pd.update(&p, &c.cd).unwrap();
            pd.m_u.clone()
        };
        let qp: Vec<f64> = c.q.iter().zip(&c.v).map(|(a, b)| a + H * b).collect();
        let qm: Vec<f64> = c.q.iter().zip(&c.v).map(|(a, b)| a - H * b).collect();
        let mdot = (mu_at(&mut c, &mut pd, &qp) - mu_at(&mut c, &mut pd, &qm)) / (2.0 * H);
        c.sys.update(&mut c.cd, &c.q, &c.v, true).unwrap();
        pd.update(&p, &c.cd).unwrap();
        let s = &mdot - &pd.c_u * 2.0;
        let scale = mdot.amax().max(1.0);
        assert!(
            (&s + s.transpose()).amax() < FD_TOL * scale,
            "{}: Ṁ_u − 2C_u not skew",
            c.sys.constraint().name()
        );
        assert!((&mdot - &pd.c_u - pd.c_u.transpose()).amax() < FD_TOL * scale);
        // Ḃ_u matrix against finite differences of B_u, and Ḃ_u u̇
        let bu_at = |c: &mut Case, pd: &mut PartitionData, q: &[f64]| {
            c.sys.update(&mut c.cd, q, &c.v.clone(), false).unwrap();
            pd.update(&p, &c.cd).unwrap();
            pd.b_u.clone()
        };
        let bdot = (bu_at(&mut c, &mut pd, &qp) - bu_at(&mut c, &mut pd, &qm)) / (2.0 * H);
        c.sys.update(&mut c.cd, &c.q, &c.v, true).unwrap();
        pd.update(&p, &c.cd).unwrap();
        assert!((&bdot - &pd.b_u_dot).amax() < FD_TOL * bdot.amax().max(1.0));
        assert!((&pd.b_u_dot * &pd.u_dot - &pd.b_u_dot_u_dot).amax() < TOL * 10.0);
        let _ = f;
    }
}

#[test]
fn lambda_desired_reproduces_the_reference_wrench() {
    for mut c in cases(8, 3) {
        let m = c.sys.dim();
        let (wrench, expect): (Vector6<f64>, Vec<f64>) = match m {
            1 => {
                // the point-on-surface normal force: ∇ψ has unit length on this sphere
                (Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0), vec![20.0])
            }
            _ => (
                Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0),
                vec![20.0, 0.0, 0.0],
            ),
        };
        let ld = c
            .sys
            .lambda_desired(&mut c.cd, &c.q, &wrench)
            .unwrap()
            .clone();
        assert!(
            max_abs_diff(ld.as_slice(), &expect) < TOL * 20.0,
            "{}: λ_d = {ld}",
            c.sys.constraint().name()
        );
        let d = c.sys.contact_wrench(&c.cd, &ld).unwrap();
        assert!((d - wrench).amax() < TOL * 20.0);
    }
}

/// dΨ/dt = E_g V on Σ and Ė_g against finite differences, along g(t) = g · exp(t V̂).
#[test]
fn constraint_geometry_matches_finite_differences() {
    let mut r = rng(9);
    for _ in 0..20 {
        let rot = axis_angle(&unit(&mut r), r.random_range(-3.0..3.0));
        let pose = Se3::new(rot, Vector3::new(0.3, -0.2, 0.5));
        let tw = Motion::new(
            Vector3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            ),
            Vector3::new(
                r.random_range(-2.0..2.0),
                r.random_range(-2.0..2.0),
                r.random_range(-2.0..2.0),
            ),
        );
        let exp = |t: f64| -> Se3 {
            // exp of a constant body twist, by many small Euler–Rodrigues steps (exact enough
            // for a central difference at h = 1e-6: use the closed form for SE(3))
            se3_exp(&(tw * t))
        };
        for c in contacts_through(&pose) {
            let m = c.dim();
            let mut psi_p = vec![0.0; m];
            let mut psi_m = vec![0.0; m];
            c.residual(&pose.compose(&exp(H)), &mut psi_p).unwrap();
            c.residual(&pose.compose(&exp(-H)), &mut psi_m).unwrap();
            let mut e = TwistMatrix::zeros(m);
            c.jacobian(&pose, &mut e).unwrap();
            let ev = &e * tw.to_vector();
            for i in 0..m {
                let fd = (psi_p[i] - psi_m[i]) / (2.0 * H);
                assert!(
                    (fd - ev[i]).abs() < FD_TOL,
                    "{} row {i}: dΨ/dt {fd} vs E_g V {}",
                    c.name(),
                    ev[i]
                );
            }
            // Ė_g: d/dt E_g(g(t)) along the motion
            let mut ep = TwistMatrix::zeros(m);
            let mut em = TwistMatrix::zeros(m);
            c.jacobian(&pose.compose(&exp(H)), &mut ep).unwrap();
            c.jacobian(&pose.compose(&exp(-H)), &mut em).unwrap();
            let fd = (ep - em) / (2.0 * H);
            let mut edot = TwistMatrix::zeros(m);
            c.jacobian_dot(&pose, &tw, &mut edot).unwrap();
            assert!((fd - edot).amax() < FD_TOL, "{}: Ė_g", c.name());
        }
    }
}

/// `exp` of a body twist as an SE(3) element (closed form).
fn se3_exp(x: &Motion) -> Se3 {
    let w = x.ang;
    let th = w.norm();
    let rot = if th < 1e-12 {
        Matrix3::identity()
    } else {
        axis_angle(&(w / th), th)
    };
    let wx = hfmc_core::spatial::skew(&w);
    let v = if th < 1e-12 {
        Matrix3::identity() + wx * 0.5
    } else {
        Matrix3::identity()
            + wx * ((1.0 - th.cos()) / (th * th))
            + wx * wx * ((th - th.sin()) / (th * th * th))
    };
    Se3::new(rot, v * x.lin)
}

#[test]
fn bad_inputs_are_typed_errors() {
    let arm = hfmc_core::robots::paper_arm();
    let sys = ConstrainedRobot::with_frame_name(arm.clone(), DiscOnSphere::paper(), "ee").unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let e = sys
        .forward_dynamics(&mut cd, &[0.0; 5], &[0.0; 6], &[0.0; 6])
        .unwrap_err();
    assert!(matches!(
        e,
        hfmc_core::Error::DimensionMismatch { what: "q", .. }
    ));
    let e = sys
        .forward_dynamics(&mut cd, &[0.0; 6], &[f64::NAN; 6], &[0.0; 6])
        .unwrap_err();
    assert!(matches!(
        e,
        hfmc_core::Error::NonFiniteInput { what: "v", .. }
    ));
    assert!(ConstrainedRobot::with_frame_name(arm.clone(), DiscOnSphere::paper(), "nope").is_err());
    assert!(ConstrainedRobot::with_frame_name(arm, DiscOnSphere::paper(), "base_link").is_err());
    assert!(DiscOnSphere::new(Vector3::new(f64::NAN, 0.0, 0.0), 0.4, 0.02).is_err());
    assert!(DiscOnSphere::new(Vector3::zeros(), -1.0, 0.02).is_err());
    assert!(DiscOnSphere::new(Vector3::zeros(), 0.4, 0.5).is_err());
    assert!(DiscOnPlane::new(Vector3::zeros(), Vector3::zeros(), 0.05).is_err());
    // velocity update before position update
    let sys2 = ConstrainedRobot::with_frame_name(
        hfmc_core::robots::paper_arm(),
        DiscOnSphere::paper(),
        "ee",
    )
    .unwrap();
    let mut cd2 = ConstrainedData::new(&sys2);
    assert!(sys2.update_velocity(&mut cd2, &[0.0; 6], false).is_err());
    assert!(sys2.dynamics(&mut cd2, &[0.0; 6]).is_err());
}

/// A contact defined outside the crate: the tool point held (bilaterally) on a plane,
/// m = 1, `Ψ = nᵀ(a − p)`, `E_g = (nᵀR, 0)` exact everywhere, `Ė_g = ((−ω × Rᵀn)ᵀ, 0)`.
struct PointOnPlaneBilateral {
    point: Vector3<f64>,
    normal: Vector3<f64>,
    cone: hfmc_core::cone::WrenchCone,
}

impl Constraint for PointOnPlaneBilateral {
    fn name(&self) -> &str {
        "user_point_on_plane"
    }
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, pose: &Se3, out: &mut [f64]) -> hfmc_core::Result<()> {
        out[0] = self.normal.dot(&(pose.trans - self.point));
        Ok(())
    }
    fn jacobian(&self, pose: &Se3, out: &mut TwistMatrix) -> hfmc_core::Result<()> {
        let row = pose.rot.transpose() * self.normal;
        out.fill(0.0);
        for k in 0..3 {
            out[(0, k)] = row[k];
        }
        Ok(())
    }
    fn jacobian_dot(
        &self,
        pose: &Se3,
        twist: &Motion,
        out: &mut TwistMatrix,
    ) -> hfmc_core::Result<()> {
        let row = -twist.ang.cross(&(pose.rot.transpose() * self.normal));
        out.fill(0.0);
        for k in 0..3 {
            out[(0, k)] = row[k];
        }
        Ok(())
    }
    fn cone(&self) -> &hfmc_core::cone::WrenchCone {
        &self.cone
    }
}

#[test]
fn a_user_defined_constraint_plugs_in() {
    let mut r = rng(10);
    let arm = hfmc_core::robots::paper_arm();
    let q = random_regular_q(&mut r, &arm, "ee");
    let mut d = Data::new(&arm);
    let pose = algorithms::frame_pose(&arm, &mut d, &q, arm.frame_id("ee").unwrap()).unwrap();
    let c = PointOnPlaneBilateral {
        point: pose.trans,
        normal: Vector3::new(0.3, -0.2, 1.0).normalize(),
        cone: hfmc_core::cone::WrenchCone::free(1),
    };
    // its own geometry against finite differences
    let tw = Motion::new(Vector3::new(0.3, -0.5, 0.2), Vector3::new(1.0, 0.4, -0.7));
    let (mut pp, mut pm) = ([0.0], [0.0]);
    c.residual(&pose.compose(&se3_exp(&(tw * H))), &mut pp)
        .unwrap();
    c.residual(&pose.compose(&se3_exp(&(tw * -H))), &mut pm)
        .unwrap();
    let mut e = TwistMatrix::zeros(1);
    c.jacobian(&pose, &mut e).unwrap();
    assert!(((pp[0] - pm[0]) / (2.0 * H) - (&e * tw.to_vector())[0]).abs() < FD_TOL);
    // and the constrained dynamics with it agree with the KKT system
    let sys = ConstrainedRobot::with_frame_name(arm, c, "ee").unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let v = random_vec(&mut r, 6, 1.0);
    let tau = random_vec(&mut r, 6, 3.0);
    let (qdd, lambda) = sys.forward_dynamics(&mut cd, &q, &v, &tau).unwrap();
    let (qdd, lambda) = (qdd.clone(), lambda.clone());
    let e_q = cd.e_q().unwrap().clone();
    // E_q q̈ + Ė_q q̇ = 0 and M q̈ + C q̇ + N − E_qᵀ λ = τ
    assert!(((&e_q * &qdd)[0] + cd.e_q_dot_qdot().unwrap()[0]).abs() < TOL * amax(&qdd));
    let resid = cd.mass().unwrap() * &qdd + cd.nle().unwrap()
        - e_q.transpose() * &lambda
        - DVector::from_vec(tau);
    assert!(resid.amax() < TOL * amax(&lambda) * 10.0);
}

#[test]
fn eet_factor_is_the_cholesky_factor_of_e_q_e_q_t() {
    for mut c in cases(11, 2) {
        let stale = ConstrainedData::new(&c.sys);
        assert!(matches!(
            stale.eet_factor(),
            Err(hfmc_core::Error::StaleData { .. })
        ));
        c.sys.update_position(&mut c.cd, &c.q).unwrap();
        let l = c.cd.eet_factor().unwrap();
        let e = c.cd.e_q().unwrap();
        let eet = e * e.transpose();
        let err = (l * l.transpose() - &eet).amax();
        assert!(err < 1e-13 * eet.amax().max(1.0), "L Lᵀ − E Eᵀ = {err}");
        for i in 0..l.nrows() {
            assert!(l[(i, i)] > 0.0);
            for j in i + 1..l.ncols() {
                assert_eq!(l[(i, j)], 0.0);
            }
        }
    }
}

/// `B_u`, `Ḃ_u u̇` and `Ḃ_u` as `PartitionData::update` solves them (through `A⁺` and a
/// null-space basis of `A`: an m×m factorisation) against `K⁻¹` of `K = [A; E_q]` from
/// nalgebra's inverse, at a state away from the one `A` was made at (as along a run, between
/// partition switches), for the SVD's orthonormal `A` and for a non-orthonormal one with the
/// same rows mixed and scaled; and an `A` without full row rank is reported singular.
#[test]
fn partition_solves_match_the_inverse_of_k() {
    let mut compared = 0;
    for mut c in cases(7, 3) {
        let (n, m, f) = (c.sys.dof(), c.sys.dim(), c.sys.free_dof());
        let (p0, mut pd) = partition_for(&mut c);
        let t = DMatrix::from_fn(f, f, |i, j| {
            if i == j {
                2.0 + i as f64
            } else {
                0.3 * (i + 2 * j) as f64
            }
        });
        let p1 = Partition::new(&t * p0.matrix()).unwrap();
        let q2: Vec<f64> = (c.q.iter().enumerate())
            .map(|(i, x)| x + 0.05 * ((i % 3) as f64 - 1.0))
            .collect();
        if c.sys.update(&mut c.cd, &q2, &c.v, true).is_err() {
            continue;
        }
        for p in [&p0, &p1] {
            pd.update(p, &c.cd).unwrap();
            let e_q = c.cd.e_q().unwrap();
            let mut k = DMatrix::zeros(n, n);
            k.rows_mut(0, f).copy_from(p.matrix());
            k.rows_mut(f, m).copy_from(e_q);
            let kinv = k.try_inverse().unwrap();
            let b_u = kinv.columns(0, f).into_owned();
            let scale = kinv.amax();
            assert!((&pd.b_u - &b_u).amax() < 1e-11 * scale, "B_u");
            let mut r = DVector::zeros(n);
            r.rows_mut(f, m).copy_from(&(-c.cd.e_q_dot_qdot().unwrap()));
            let bdu = &kinv * r;
            let tol = 1e-11 * scale * c.cd.e_q_dot_qdot().unwrap().amax();
            assert!((&pd.b_u_dot_u_dot - &bdu).amax() <= tol, "Ḃ_u u̇");
            let ebu = c.cd.e_q_dot().unwrap() * &b_u;
            let mut rr = DMatrix::zeros(n, f);
            rr.rows_mut(f, m).copy_from(&(-&ebu));
            let bd = &kinv * rr;
            let tol = 1e-11 * scale * ebu.amax();
            assert!((&pd.b_u_dot - &bd).amax() <= tol, "Ḃ_u");
            compared += 1;
        }
        // the first row twice: [A; E_q] is singular whatever E_q
        let mut bad = p0.matrix().clone();
        let row = bad.row(0).into_owned();
        bad.row_mut(f - 1).copy_from(&row);
        if f > 1 {
            let pb = Partition::new(bad).unwrap();
            assert!(matches!(
                pd.update(&pb, &c.cd),
                Err(hfmc_core::Error::Singular { .. })
            ));
        }
    }
    assert!(compared >= 20, "compared {compared}");
}

/// Buffers made for more free coordinates than joints are refused by the update with a
/// typed error naming `A`, not a panic at construction.
#[test]
fn partition_data_for_too_many_free_coordinates_is_a_typed_error() {
    let mut c = cases(8, 1).remove(0);
    let (p, _) = partition_for(&mut c);
    c.sys.update(&mut c.cd, &c.q, &c.v, false).unwrap();
    let n = c.sys.dof();
    let mut pd = PartitionData::new(n, n + 1);
    assert!(matches!(
        pd.update(&p, &c.cd),
        Err(hfmc_core::Error::InvalidParameter { .. })
    ));
}
