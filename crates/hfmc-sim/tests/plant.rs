//! The stabilised constrained plant on its own: with τ = 0 the contact forces do no work,
//! so the total energy stays constant to the integration tolerance, and the stabilisation
//! keeps the drift-off bounded over 10 s.

use std::ops::ControlFlow;

use hfmc_core::constrained::ConstrainedRobot;
use hfmc_core::constraints::DiscOnSphere;
use hfmc_core::control::*;
use hfmc_core::partition::{Partition, PartitionSchedule};
use hfmc_core::{Data, algorithms};
use hfmc_sim::integrators::{Adams, Options};
use hfmc_sim::simulation::{ClosedLoop, ConstantJointReference};
use nalgebra::DVector;

/// τ_u = 0 and τ_λ = 0, so τ = M B_u M_u⁻¹ 0 + E_qᵀ 0 = 0 exactly.
struct Zero;

impl MotionLaw for Zero {
    fn name(&self) -> &str {
        "zero"
    }
    fn compute(
        &mut self,
        _: &MotionContext<'_>,
        tau_u: &mut DVector<f64>,
    ) -> hfmc_core::Result<()> {
        tau_u.fill(0.0);
        Ok(())
    }
}

impl ForceLaw for Zero {
    fn name(&self) -> &str {
        "zero"
    }
    fn compute(&mut self, _: &ForceContext<'_>, tau_l: &mut DVector<f64>) -> hfmc_core::Result<()> {
        tau_l.fill(0.0);
        Ok(())
    }
}

fn energy(model: &hfmc_core::Model, d: &mut Data, q: &[f64], v: &[f64]) -> f64 {
    let m = algorithms::mass_matrix(model, d, q).unwrap().clone();
    let vv = DVector::from_column_slice(v);
    let g = model.gravity();
    let mut u = 0.0;
    for (i, j) in model.joints().iter().enumerate() {
        u -= j.inertia.mass * g.dot(&d.world_from_body[i].act_point(&j.inertia.com));
    }
    0.5 * vv.dot(&(&m * &vv)) + u
}

#[test]
fn energy_is_conserved_and_drift_bounded_with_zero_torque() {
    let arm = hfmc_core::robots::paper_arm();
    // the paper's initial configuration, at rest, with the disc spinning
    let q0 = hfmc_sim::paper_arm_ik::paper_arm_ik(
        &hfmc_sim::reference::PoseReference::eval(
            &hfmc_sim::reference::PolishSphereReference::paper(),
            0.0,
        )
        .unwrap()
        .pose,
    )
    .unwrap();
    let sys = ConstrainedRobot::with_frame_name(arm.clone(), DiscOnSphere::paper(), "ee").unwrap();
    let mut cd = hfmc_core::constrained::ConstrainedData::new(&sys);
    let p = Partition::at(&sys, &mut cd, &q0).unwrap();
    let ctl = HybridController::new(
        &sys,
        Zero,
        Zero,
        PartitionSchedule::constant(p),
        Box::new(ConstantWrench::normal_force(0.0)),
        ConePolicy::Report,
    )
    .unwrap();
    let mut plant =
        ClosedLoop::new(sys, None, ctl, ConstantJointReference(q0.to_vec()), 5.0).unwrap();
    let mut z0 = q0.to_vec();
    z0.extend([0.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
    let mut d = Data::new(&arm);
    let e0 = energy(&arm, &mut d, &z0[..6], &z0[6..]);
    let outputs: Vec<f64> = (0..=200).map(|i| i as f64 * 0.05).collect();
    let mut adams = Adams::new(12, Options::new(1e-9, 1e-9)).unwrap();
    let sphere = DiscOnSphere::paper();
    let ee = arm.frame_id("ee").unwrap();
    let (mut worst_e, mut worst_gap, mut moved) = (0.0f64, 0.0f64, 0.0f64);
    adams
        .solve(&mut plant, 0.0, &z0, &outputs, &[], |_, y, _| {
            let e = energy(&arm, &mut d, &y[..6], &y[6..]);
            worst_e = worst_e.max((e - e0).abs());
            moved = moved.max((0..5).map(|j| (y[j] - z0[j]).abs()).fold(0.0, f64::max));
            let pose = algorithms::frame_pose(&arm, &mut d, &y[..6], ee).unwrap();
            worst_gap =
                worst_gap.max(((pose.trans - sphere.center()).norm() - sphere.radius()).abs());
            ControlFlow::Continue(())
        })
        .unwrap();
    println!(
        "over 10 s: max |E − E0| = {worst_e:e} J (E0 = {e0}), max gap {worst_gap:e} m, joints 1–5 moved up to {moved} rad"
    );
    assert!(
        moved > 0.5,
        "the arm should slide along the sphere under gravity"
    );
    // the arm falls along the sphere under gravity: energy moves between potential and
    // kinetic (E0 = 22.7 J), the total stays to the accumulated integration error of
    // rtol = atol = 1e-9 over 10 s (measured 7.6e-8 J; the stabilisation only removes
    // drift, which is of that order too)
    assert!(worst_e < 1e-6, "energy drift {worst_e:e} J");
    // ten times the tolerance (measured 3.9e-10 m)
    assert!(worst_gap < 1e-8, "drift-off {worst_gap:e}");
}

#[test]
fn bad_states_are_typed_errors() {
    let mut run = hfmc_sim::scenarios::PolishSphere::default()
        .prepare()
        .unwrap();
    let z = run.initial_state().to_vec();
    let mut dz = vec![0.0; 12];
    assert!(run.rhs(0.0, &z[..11], &mut dz).is_err());
    assert!(run.rhs(0.0, &z, &mut dz[..5]).is_err());
    assert!(run.rhs(f64::NAN, &z, &mut dz).is_err());
    let mut bad = z.clone();
    bad[3] = f64::INFINITY;
    assert!(run.rhs(0.0, &bad, &mut dz).is_err());
    assert!(run.rhs(0.0, &z, &mut dz).is_ok());
}
