//! A task's closed-loop right-hand side allocates nothing: the IK joint reference along a
//! path (quintic Hermite of its knots), a time-dependent wrench (a ramp), the controller
//! and the plant. The paper arm on the paper's sphere with waypoints and the generic IK
//! (no closed form): counting global allocator.

use std::sync::Arc;

use hfmc_core::constraints::DiscOnSphere;
use hfmc_sim::paths::{TaskConstraint, WaypointOptions, waypoints};
use hfmc_sim::simulate::{SimOptions, prepare};
use hfmc_sim::task::{Task, TaskWrench};
use nalgebra::{Vector3, Vector6};

use crate::counting_alloc;

use counting_alloc::allocations;

#[test]
fn a_task_right_hand_side_does_not_allocate() {
    let c = TaskConstraint::disc_on_sphere(DiscOnSphere::paper());
    let a0 = Vector3::new(1.0, 0.0, 0.2);
    let pts = [
        a0 + Vector3::new(0.0, 0.0, 0.4),
        a0 + Vector3::new(-0.15, 0.1, 0.35),
        a0 + Vector3::new(-0.2, -0.1, 0.3),
    ];
    let path = waypoints(
        &c,
        &pts,
        &WaypointOptions {
            speed: 0.2,
            spin_rate: 5.0,
            ..Default::default()
        },
    )
    .unwrap();
    let mut task = Task::new(
        hfmc_core::robots::paper_arm(),
        c,
        Arc::new(path),
        "ee",
        TaskWrench::ramp(Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0), 0.0, 0.3).unwrap(),
    );
    task.q_seed = Some(
        hfmc_sim::ik::paper_arm_initial_guess()
            .unwrap()
            .as_slice()
            .to_vec(),
    );
    let duration = task.path.duration();
    let mut run = prepare(&task, &SimOptions::default(), None).unwrap();
    let z = run.initial_state().to_vec();
    let mut dz = vec![0.0; z.len()];
    run.rhs(0.0, &z, &mut dz).unwrap(); // warm-up
    let n = allocations(|| {
        for k in 0..200 {
            let t = duration * k as f64 / 199.0; // across segments and partition switches
            run.rhs(t, &z, &mut dz).unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations in 200 right-hand-side evaluations");
    assert!(dz.iter().all(|v| v.is_finite()));
    // the realistic plant (issue 9): unilateral contact, Coulomb and viscous friction,
    // joint friction, torque limits; under continuous control (the controller in the
    // right-hand side) and under sampled control (the held torque), in contact and in flight
    for rate in [None, Some(1000.0)] {
        let options = SimOptions {
            plant: Some(hfmc_sim::plant::Plant {
                contact: hfmc_sim::plant::ContactModel::Unilateral,
                friction: 0.3,
                viscous_friction: 2.0,
                joint_friction: true,
                torque_limits: true,
                ..Default::default()
            }),
            control_rate: rate,
            ..SimOptions::default()
        };
        let mut run = prepare(&task, &options, None).unwrap();
        let z = run.initial_state().to_vec();
        let mut z_moving = z.clone();
        for v in &mut z_moving[6..] {
            *v = 0.3; // the disc slides: the Coulomb branch is taken
        }
        run.rhs(0.0, &z_moving, &mut dz).unwrap(); // warm-up
        let n = allocations(|| {
            for phase in [
                hfmc_sim::plant::Phase::Contact,
                hfmc_sim::plant::Phase::Free,
            ] {
                for k in 0..100 {
                    let t = duration * k as f64 / 99.0;
                    let lp = run.plant_loop_mut().unwrap();
                    lp.set_phase(phase);
                    run.rhs(t, &z_moving, &mut dz).unwrap();
                }
            }
        });
        assert_eq!(
            n, 0,
            "{n} allocations in 200 plant right-hand sides ({rate:?})"
        );
        assert!(dz.iter().all(|v| v.is_finite()));
    }
}
