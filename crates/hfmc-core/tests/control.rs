//! The hybrid controller (34) with each law: the closed loops (39), (40), (43) hold
//! exactly against the constrained plant (18), for the paper arm and the UR5.

use crate::common;

use common::*;
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::{DiscOnSphere, PointOnSurface};
use hfmc_core::control::*;
use hfmc_core::partition::{Partition, PartitionSchedule};
use hfmc_core::{Data, Error, Model, algorithms};
use nalgebra::{DMatrix, DVector, Vector6};

/// Closed-loop identities hold to round-off (relative to the torques' size): measured, all
/// pass at 1e-13; the limit leaves a factor ≥ 10.
const TOL: f64 = 1e-12;

struct Setup {
    sys: ConstrainedRobot<DiscOnSphere>,
    q: Vec<f64>,
    v: Vec<f64>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    schedule: PartitionSchedule,
}

fn setups(seed: u64) -> Vec<Setup> {
    let mut r = rng(seed);
    let mut robots: Vec<(Model, &str)> = vec![(hfmc_core::robots::paper_arm(), "ee")];
    if let Some(ur5) = example_robot("ur_description/urdf/ur5_robot.urdf") {
        robots.push((ur5, "tool0"));
    }
    let mut out = Vec::new();
    for (model, frame) in robots {
        for _ in 0..4 {
            let f = model.frame_id(frame).unwrap();
            let mut d = Data::new(&model);
            let q = random_regular_q(&mut r, &model, frame);
            let pose = algorithms::frame_pose(&model, &mut d, &q, f).unwrap();
            let n_out = pose.rot.column(2).into_owned();
            let sphere = DiscOnSphere::new(pose.trans - n_out * 0.4, 0.4, 0.02).unwrap();
            let sys = ConstrainedRobot::with_frame_name(model.clone(), sphere, frame).unwrap();
            let mut cd = ConstrainedData::new(&sys);
            sys.update_position(&mut cd, &q).unwrap();
            let v = in_null_space(cd.e_q().unwrap(), &random_vec(&mut r, model.dof(), 1.0));
            // the partition from a nearby configuration, as the paper's schedule does
            let q_near: Vec<f64> = q.iter().map(|x| x + 0.01).collect();
            let p = Partition::at(&sys, &mut cd, &q_near).unwrap();
            out.push(Setup {
                sys,
                q: q.clone(),
                v,
                q_ref: q.iter().map(|x| x + r_small(&mut r)).collect(),
                qd_ref: random_vec(&mut r, model.dof(), 1.0),
                qdd_ref: random_vec(&mut r, model.dof(), 1.0),
                schedule: PartitionSchedule::constant(p),
            });
        }
    }
    out
}

fn r_small(r: &mut rand::rngs::StdRng) -> f64 {
    use rand::Rng;
    r.random_range(-0.1..0.1)
}

fn run<ML: MotionLaw, FL: ForceLaw>(
    s: &Setup,
    ctl: &mut HybridController<ML, FL>,
) -> (ControlOutput, DVector<f64>, DVector<f64>) {
    let reference = JointReference {
        q: &s.q_ref,
        qd: &s.qd_ref,
        qdd: &s.qdd_ref,
    };
    let out = ctl
        .step(&s.sys, 0.5, &s.q, &s.v, &reference)
        .unwrap()
        .clone();
    let mut cd = ConstrainedData::new(&s.sys);
    let (qdd, lambda) = s
        .sys
        .forward_dynamics(&mut cd, &s.q, &s.v, out.tau.as_slice())
        .unwrap();
    (out, qdd.clone(), lambda.clone())
}

fn wrench() -> Box<dyn WrenchField> {
    Box::new(ConstantWrench::normal_force(20.0))
}

#[test]
fn computed_torque_closes_39_and_40_exactly() {
    for s in setups(1) {
        let f = s.sys.free_dof();
        let gains = Gains::paper(f);
        let mut ctl = HybridController::new(
            &s.sys,
            ComputedTorque::new(gains.clone()),
            ForceComputedTorque,
            s.schedule.clone(),
            wrench(),
            ConePolicy::Report,
        )
        .unwrap();
        let (out, qdd, lambda) = run(&s, &mut ctl);
        let a = s.schedule.at(0.5).1.matrix().clone();
        let e_ddot = &a * &qdd - &out.u_ddot_ref;
        let resid = &e_ddot + &gains.kd * &out.e_u_dot + &gains.kp * &out.e_u;
        let scale = e_ddot.amax().max(1.0);
        assert!(resid.amax() < TOL * scale, "(39): {}", resid.amax());
        // (40): λ = λ_d, and λ_d = (20, 0, 0) for D_d = (20 e3, 0)
        assert!(
            (&lambda - &out.lambda_ref).amax() < TOL * 20.0,
            "(40): λ = {lambda}, λ_d = {}",
            out.lambda_ref
        );
        assert!((&out.lambda_ref - DVector::from_vec(vec![20.0, 0.0, 0.0])).amax() < TOL * 20.0);
        // (31)–(33): each part in its subspace, from E_q and M (τ is built as their sum, so
        // the sum itself proves nothing): τ_force ∈ σ° = range(E_qᵀ), and τ_motion
        // M⁻¹-orthogonal to every σ° vector E_qᵀμ, i.e. E_q M⁻¹ τ_motion = 0
        let mut cd = ConstrainedData::new(&s.sys);
        s.sys.update_position(&mut cd, &s.q).unwrap();
        let e = cd.e_q().unwrap().clone();
        let minv = algorithms::mass_matrix(s.sys.model(), &mut Data::new(s.sys.model()), &s.q)
            .unwrap()
            .clone()
            .try_inverse()
            .unwrap();
        let proj = e.transpose() * (&e * e.transpose()).try_inverse().unwrap() * &e;
        let scale = out.tau.amax().max(1.0);
        assert!((&proj * &out.tau_force - &out.tau_force).amax() < TOL * scale);
        assert!((&e * &minv * &out.tau_motion).amax() < TOL * e.amax() * minv.amax() * scale);
        // … and the projection (25) of the total gives the same parts
        let (tm, tf) = s
            .sys
            .split_torque(&mut cd, &s.q, out.tau.as_slice())
            .unwrap();
        assert!((tm - &out.tau_motion).amax() < TOL * out.tau.amax().max(1.0));
        assert!((tf - &out.tau_force).amax() < TOL * out.tau.amax().max(1.0));
        assert!(out.cone_margin > 0.0 && !out.projected && !out.lifts_off);
    }
}

#[test]
fn augmented_pd_closes_43() {
    for s in setups(2) {
        let f = s.sys.free_dof();
        let gains = Gains::paper(f);
        let mut ctl = HybridController::new(
            &s.sys,
            AugmentedPd::new(gains.clone()),
            ForceComputedTorque,
            s.schedule.clone(),
            wrench(),
            ConePolicy::Report,
        )
        .unwrap();
        let (out, qdd, lambda) = run(&s, &mut ctl);
        let pd = ctl.partition_data();
        let a = s.schedule.at(0.5).1.matrix().clone();
        let e_ddot = &a * &qdd - &out.u_ddot_ref;
        let resid = &pd.m_u * &e_ddot
            + &pd.c_u * &out.e_u_dot
            + &gains.kd * &out.e_u_dot
            + &gains.kp * &out.e_u;
        let scale = (&pd.m_u * &e_ddot).amax().max(1.0);
        assert!(resid.amax() < TOL * scale, "(43): {}", resid.amax());
        assert!((&lambda - &out.lambda_ref).amax() < TOL * 20.0);
    }
}

#[test]
fn pick_and_place_is_45() {
    for s in setups(3) {
        let f = s.sys.free_dof();
        let gains = Gains::paper(f);
        let mut ctl = HybridController::new(
            &s.sys,
            PickAndPlace::new(gains.clone()),
            ForceComputedTorque,
            s.schedule.clone(),
            wrench(),
            ConePolicy::Report,
        )
        .unwrap();
        let (out, _, _) = run(&s, &mut ctl);
        let pd = ctl.partition_data();
        let expect = &pd.n_u - &gains.kd * &out.e_u_dot - &gains.kp * &out.e_u;
        assert!((&out.tau_u - expect).amax() < 1e-12 * out.tau_u.amax().max(1.0));
    }
}

/// A law from outside the crate: gravity compensation in u plus a spring.
struct UserLaw {
    k: f64,
}

impl MotionLaw for UserLaw {
    fn name(&self) -> &str {
        "user"
    }
    fn compute(
        &mut self,
        ctx: &MotionContext<'_>,
        tau_u: &mut DVector<f64>,
    ) -> hfmc_core::Result<()> {
        tau_u.copy_from(ctx.n_u);
        tau_u.axpy(-self.k, ctx.e_u, 1.0);
        Ok(())
    }
}

struct UserForce;

impl ForceLaw for UserForce {
    fn name(&self) -> &str {
        "user_force"
    }
    fn compute(
        &mut self,
        ctx: &ForceContext<'_>,
        tau_lambda: &mut DVector<f64>,
    ) -> hfmc_core::Result<()> {
        // (38) with twice the reference force
        tau_lambda.copy_from(ctx.c_lambda_q_dot_plus_n_lambda);
        tau_lambda.axpy(-2.0, ctx.lambda_ref, 1.0);
        Ok(())
    }
}

#[test]
fn user_laws_plug_in() {
    for s in setups(4) {
        let mut ctl = HybridController::new(
            &s.sys,
            Box::new(UserLaw { k: 3.0 }) as Box<dyn MotionLaw>,
            Box::new(UserForce) as Box<dyn ForceLaw>,
            s.schedule.clone(),
            wrench(),
            ConePolicy::Report,
        )
        .unwrap();
        let (out, _, lambda) = run(&s, &mut ctl);
        let pd = ctl.partition_data();
        assert!((&out.tau_u - (&pd.n_u - &out.e_u * 3.0)).amax() < 1e-12);
        assert!((&lambda - &out.lambda_ref * 2.0).amax() < TOL * 40.0);
    }
}

struct Pull;

impl WrenchField for Pull {
    fn wrench(
        &self,
        _pose: &hfmc_core::spatial::Se3,
        out: &mut Vector6<f64>,
    ) -> hfmc_core::Result<()> {
        *out = Vector6::new(0.0, 0.1, -5.0, 0.0, 0.0, 0.0);
        Ok(())
    }
}

struct Tip;

impl WrenchField for Tip {
    fn wrench(
        &self,
        _pose: &hfmc_core::spatial::Se3,
        out: &mut Vector6<f64>,
    ) -> hfmc_core::Result<()> {
        // a tangential force through the rim cone's boundary: ‖(λ2, λ3)‖ = 3 > tan α · 20
        *out = Vector6::new(3.0, 0.0, 20.0, 0.0, -0.4 * 3.0, 0.0);
        Ok(())
    }
}

/// Clarabel options with a time limit no loaded test machine reaches.
fn generous() -> hfmc_core::cone::ProjectorOptions {
    hfmc_core::cone::ProjectorOptions {
        time_limit: 10.0,
        ..Default::default()
    }
}

fn controller_with(
    s: &Setup,
    field: Box<dyn WrenchField>,
    policy: ConePolicy,
) -> HybridController<ComputedTorque, ForceComputedTorque> {
    HybridController::new(
        &s.sys,
        ComputedTorque::new(Gains::paper(s.sys.free_dof())),
        ForceComputedTorque,
        s.schedule.clone(),
        field,
        policy,
    )
    .unwrap()
}

#[test]
fn a_pulling_reference_is_caught() {
    let s = &setups(5)[0];
    let reference = JointReference {
        q: &s.q_ref,
        qd: &s.qd_ref,
        qdd: &s.qdd_ref,
    };
    // Report: margin < 0, λ_d used as is, lift-off flagged
    let mut ctl = controller_with(s, Box::new(Pull), ConePolicy::Report);
    let out = ctl.step(&s.sys, 0.0, &s.q, &s.v, &reference).unwrap();
    assert!(out.cone_margin < 0.0 && out.lifts_off && !out.projected);
    assert_eq!(out.lambda_ref, out.lambda_ref_raw);
    // Project: onto the apex (no force at all)
    let mut ctl = controller_with(s, Box::new(Pull), ConePolicy::Project(generous()));
    let out = ctl.step(&s.sys, 0.0, &s.q, &s.v, &reference).unwrap();
    assert!(out.projected && out.lifts_off);
    assert!(out.lambda_ref.amax() < 1e-7, "apex: {}", out.lambda_ref);
    let mut ctl = controller_with(s, Box::new(Pull), ConePolicy::ProjectExact);
    let out = ctl.step(&s.sys, 0.0, &s.q, &s.v, &reference).unwrap();
    assert!(out.projected && out.lifts_off);
    assert_eq!(out.lambda_ref.amax(), 0.0, "exactly the apex");
    // Refuse: a typed error
    let mut ctl = controller_with(s, Box::new(Pull), ConePolicy::Refuse);
    let e = ctl.step(&s.sys, 0.25, &s.q, &s.v, &reference).unwrap_err();
    assert!(matches!(e, Error::OutsideWrenchCone { t, margin } if t == 0.25 && margin < 0.0));
}

#[test]
fn a_tipping_reference_is_projected_onto_the_cone() {
    let s = &setups(6)[0];
    let reference = JointReference {
        q: &s.q_ref,
        qd: &s.qd_ref,
        qdd: &s.qdd_ref,
    };
    let mut ctl = controller_with(s, Box::new(Tip), ConePolicy::Project(generous()));
    let out = ctl
        .step(&s.sys, 0.0, &s.q, &s.v, &reference)
        .unwrap()
        .clone();
    assert!(out.projected && !out.lifts_off && out.cone_margin < 0.0);
    let tan_a = s.sys.constraint().tan_alpha();
    let l = &out.lambda_ref;
    let t = (l[1] * l[1] + l[2] * l[2]).sqrt();
    assert!((t - tan_a * l[0]).abs() < 1e-7, "on the cone's boundary");
    // the closed-form projection agrees with Clarabel's
    let mut exact = controller_with(s, Box::new(Tip), ConePolicy::ProjectExact);
    let out_exact = exact.step(&s.sys, 0.0, &s.q, &s.v, &reference).unwrap();
    assert!(out_exact.projected);
    assert!(
        (&out_exact.lambda_ref - l).amax() < 1e-7 * 20.0,
        "exact {} vs Clarabel {l}",
        out_exact.lambda_ref
    );
    // and the plant then really holds the projected force
    let mut cd = ConstrainedData::new(&s.sys);
    let (_, lambda) = s
        .sys
        .forward_dynamics(&mut cd, &s.q, &s.v, out.tau.as_slice())
        .unwrap();
    assert!((lambda - l).amax() < TOL * 20.0);
}

#[test]
fn bad_inputs_and_mismatched_setups_are_typed_errors() {
    let s = &setups(7)[0];
    let mut ctl = controller_with(s, wrench(), ConePolicy::Report);
    let short = vec![0.0; 5];
    let bad = JointReference {
        q: &short,
        qd: &s.qd_ref,
        qdd: &s.qdd_ref,
    };
    assert!(matches!(
        ctl.step(&s.sys, 0.0, &s.q, &s.v, &bad).unwrap_err(),
        Error::DimensionMismatch { what: "q_ref", .. }
    ));
    let reference = JointReference {
        q: &s.q_ref,
        qd: &s.qd_ref,
        qdd: &s.qdd_ref,
    };
    assert!(ctl.step(&s.sys, f64::NAN, &s.q, &s.v, &reference).is_err());
    let mut nan_q = s.q.clone();
    nan_q[2] = f64::INFINITY;
    assert!(matches!(
        ctl.step(&s.sys, 0.0, &nan_q, &s.v, &reference).unwrap_err(),
        Error::NonFiniteInput {
            what: "q",
            index: 2,
            ..
        }
    ));
    // gains of the wrong size
    let mut wrong = HybridController::new(
        &s.sys,
        ComputedTorque::new(Gains::paper(2)),
        ForceComputedTorque,
        s.schedule.clone(),
        wrench(),
        ConePolicy::Report,
    )
    .unwrap();
    assert!(matches!(
        wrong.step(&s.sys, 0.0, &s.q, &s.v, &reference).unwrap_err(),
        Error::Law { .. }
    ));
    // a partition of the wrong shape
    let p = Partition::new(DMatrix::identity(2, 6)).unwrap();
    assert!(
        HybridController::new(
            &s.sys,
            ComputedTorque::new(Gains::paper(3)),
            ForceComputedTorque,
            PartitionSchedule::constant(p),
            wrench(),
            ConePolicy::Report,
        )
        .is_err()
    );
    assert!(Gains::diagonal(3, f64::NAN, 1.0).is_err());
    // a point-on-surface contact (m = 1) works with f = n − 1
    let arm = hfmc_core::robots::paper_arm();
    let mut d = Data::new(&arm);
    let q = [0.1, 0.4, -0.8, 0.2, 0.3, 0.0];
    let pose = algorithms::frame_pose(&arm, &mut d, &q, arm.frame_id("ee").unwrap()).unwrap();
    let c = PointOnSurface::sphere(pose.trans - pose.rot.column(2) * 0.3, 0.3).unwrap();
    let sys = ConstrainedRobot::with_frame_name(arm, c, "ee").unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let p = Partition::at(&sys, &mut cd, &q).unwrap();
    let mut ctl = HybridController::new(
        &sys,
        ComputedTorque::new(Gains::paper(5)),
        ForceComputedTorque,
        PartitionSchedule::constant(p),
        wrench(),
        ConePolicy::Report,
    )
    .unwrap();
    let z = [0.0; 6];
    let reference = JointReference {
        q: &q,
        qd: &z,
        qdd: &z,
    };
    let out = ctl.step(&sys, 0.0, &q, &z, &reference).unwrap();
    assert!((out.lambda_ref[0] - 20.0).abs() < 1e-9);
}
