//! One controller step allocates nothing (counting global allocator), for every shipped law
//! and with the Clarabel projection enabled and exercised.

use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::DiscOnSphere;
use hfmc_core::control::*;
use hfmc_core::partition::{Partition, PartitionSchedule};
use nalgebra::Vector6;

use crate::counting_alloc;

use counting_alloc::allocations;

fn check<ML: MotionLaw, FL: ForceLaw>(
    sys: &ConstrainedRobot<DiscOnSphere>,
    ctl: &mut HybridController<ML, FL>,
    q: &[f64],
) {
    check_count(sys, ctl, q, 0);
}

fn check_count<ML: MotionLaw, FL: ForceLaw>(
    sys: &ConstrainedRobot<DiscOnSphere>,
    ctl: &mut HybridController<ML, FL>,
    q: &[f64],
    expected: usize,
) {
    let v = [0.1, -0.2, 0.3, 0.4, -0.1, 2.0];
    let a = [0.2, 0.1, -0.1, 0.0, 0.3, 0.5];
    let reference = JointReference { q, qd: &v, qdd: &a };
    ctl.step(sys, 0.0, q, &v, &reference).unwrap(); // warm-up
    let n = allocations(|| {
        for k in 0..20 {
            ctl.step(sys, 0.01 * k as f64, q, &v, &reference).unwrap();
        }
    });
    assert_eq!(n, expected, "{:?}: {n} allocations in 20 steps", ctl);
}

struct Tilted;

impl WrenchField for Tilted {
    fn wrench(
        &self,
        _pose: &hfmc_core::spatial::Se3,
        out: &mut Vector6<f64>,
    ) -> hfmc_core::Result<()> {
        *out = Vector6::new(3.0, 0.0, 20.0, 0.0, -1.2, 0.0);
        Ok(())
    }
}

#[test]
fn controller_step_does_not_allocate() {
    let arm = hfmc_core::robots::paper_arm();
    let q = [0.1, 0.5, -1.0, 0.3, 0.2, 0.0];
    let mut d = hfmc_core::Data::new(&arm);
    let pose =
        hfmc_core::algorithms::frame_pose(&arm, &mut d, &q, arm.frame_id("ee").unwrap()).unwrap();
    let sphere = DiscOnSphere::new(pose.trans - pose.rot.column(2) * 0.4, 0.4, 0.02).unwrap();
    let sys = ConstrainedRobot::with_frame_name(arm, sphere, "ee").unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let p = Partition::at(&sys, &mut cd, &q).unwrap();
    let schedule = PartitionSchedule::new(vec![(0.0, p.clone()), (0.1, p)]).unwrap();
    let gains = Gains::paper(3);
    let field = || Box::new(ConstantWrench::normal_force(20.0)) as Box<dyn WrenchField>;
    let mut ct = HybridController::new(
        &sys,
        ComputedTorque::new(gains.clone()),
        ForceComputedTorque,
        schedule.clone(),
        field(),
        ConePolicy::Report,
    )
    .unwrap();
    check(&sys, &mut ct, &q);
    let mut apd = HybridController::new(
        &sys,
        AugmentedPd::new(gains.clone()),
        ForceComputedTorque,
        schedule.clone(),
        field(),
        ConePolicy::Report,
    )
    .unwrap();
    check(&sys, &mut apd, &q);
    let mut pnp = HybridController::new(
        &sys,
        PickAndPlace::new(gains.clone()),
        ForceComputedTorque,
        schedule.clone(),
        field(),
        ConePolicy::Report,
    )
    .unwrap();
    check(&sys, &mut pnp, &q);
    // the closed-form projection is exercised (λ_d outside the cone) and does not allocate
    let v = [0.0; 6];
    let reference = JointReference {
        q: &q,
        qd: &v,
        qdd: &v,
    };
    let mut exact = HybridController::new(
        &sys,
        ComputedTorque::new(gains.clone()),
        ForceComputedTorque,
        schedule.clone(),
        Box::new(Tilted),
        ConePolicy::ProjectExact,
    )
    .unwrap();
    assert!(exact.step(&sys, 0.0, &q, &v, &reference).unwrap().projected);
    check(&sys, &mut exact, &q);
    // Clarabel allocates once per solve (a timer table inside its solve), and only when
    // λ_d leaves the cone: 20 solves, 20 allocations; none with λ_d inside
    let opts = hfmc_core::cone::ProjectorOptions {
        time_limit: 10.0,
        ..Default::default()
    };
    let mut proj = HybridController::new(
        &sys,
        ComputedTorque::new(gains.clone()),
        ForceComputedTorque,
        schedule.clone(),
        Box::new(Tilted),
        ConePolicy::Project(opts.clone()),
    )
    .unwrap();
    assert!(proj.step(&sys, 0.0, &q, &v, &reference).unwrap().projected);
    check_count(&sys, &mut proj, &q, 20);
    let mut inside = HybridController::new(
        &sys,
        ComputedTorque::new(gains),
        ForceComputedTorque,
        schedule,
        field(),
        ConePolicy::Project(opts),
    )
    .unwrap();
    check(&sys, &mut inside, &q);
    // the PI force loop with a measured wrench (lambda_from_wrench in the step, the
    // integral advanced by the law) and without one
    let pi = || {
        HybridController::new(
            &sys,
            ComputedTorque::new(Gains::paper(3)),
            ForcePi::diagonal(3, 0.5, 40.0, 1.0).unwrap(),
            PartitionSchedule::constant(schedule_entry(&sys, &q)),
            field(),
            ConePolicy::Report,
        )
        .unwrap()
    };
    let mut pi_unmeasured = pi();
    check(&sys, &mut pi_unmeasured, &q);
    let mut pi = pi();
    pi.set_measured_wrench(Some(Vector6::new(0.4, -0.2, 19.0, 0.01, 0.0, 0.02)));
    check(&sys, &mut pi, &q);
    assert!(
        pi.force_law().integral().norm() > 0.0,
        "the integral was exercised"
    );
    // contact loss (approach mode), the friction feedforward, the motion integral and the
    // motion observer
    let mut lost = HybridController::new(
        &sys,
        ComputedTorque::new(Gains::paper(3)),
        ForcePi::diagonal(3, 0.2, 50.0, 1.0)
            .unwrap()
            .with_contact_loss(ContactLoss {
                dwell: 0.0,
                ..ContactLoss::default()
            })
            .unwrap(),
        PartitionSchedule::constant(schedule_entry(&sys, &q)),
        field(),
        ConePolicy::Report,
    )
    .unwrap();
    lost.set_friction_compensation(Some(FrictionCompensation::coulomb(0.3)))
        .unwrap();
    lost.set_motion_integral(Some(MotionIntegral::new(100.0)))
        .unwrap();
    lost.set_motion_observer(Some(MotionObserver::new(250.0, 1)))
        .unwrap();
    lost.set_measured_wrench(Some(Vector6::zeros()));
    check(&sys, &mut lost, &q);
    assert!(
        lost.motion_observer_estimate().unwrap().norm() > 0.0,
        "the observer was exercised"
    );
    assert_eq!(lost.output().force_mode, ForceMode::Approach);
    assert!(
        lost.output().tau_friction.norm() > 0.0,
        "the feedforward was exercised"
    );
}

fn schedule_entry(
    sys: &ConstrainedRobot<DiscOnSphere>,
    q: &[f64],
) -> hfmc_core::partition::Partition {
    let mut cd = ConstrainedData::new(sys);
    Partition::at(sys, &mut cd, q).unwrap()
}
