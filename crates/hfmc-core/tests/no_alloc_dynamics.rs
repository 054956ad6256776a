//! After `Data::new`, no algorithm allocates: a counting global allocator proves it.

use crate::common;

use hfmc_core::algorithms::*;
use hfmc_core::robots::paper_arm;
use hfmc_core::{Data, Model};

use crate::counting_alloc;

use counting_alloc::allocations;

fn run_all(model: &Model, frame: hfmc_core::FrameId) {
    let n = model.dof();
    let mut d = Data::new(model);
    let q: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.5).collect();
    let v: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 + 0.2).collect();
    let a: Vec<f64> = (0..n).map(|i| -0.2 * i as f64 + 0.1).collect();
    let count = allocations(|| {
        for _ in 0..10 {
            rnea(model, &mut d, &q, &v, &a).unwrap();
            mass_matrix(model, &mut d, &q).unwrap();
            coriolis_matrix(model, &mut d, &q, &v).unwrap();
            gravity(model, &mut d, &q).unwrap();
            nonlinear_effects(model, &mut d, &q, &v).unwrap();
            forward_dynamics(model, &mut d, &q, &v, &a).unwrap();
            forward_kinematics(model, &mut d, &q).unwrap();
            frame_pose(model, &mut d, &q, frame).unwrap();
            frame_jacobian(model, &mut d, &q, frame).unwrap();
            frame_jdot_qdot(model, &mut d, &q, &v, frame).unwrap();
            frame_velocity(model, &mut d, &q, &v, frame).unwrap();
        }
    });
    assert_eq!(
        count,
        0,
        "{}: the algorithms allocated {count} times",
        model.name()
    );
}

#[test]
fn algorithms_do_not_allocate() {
    let arm = paper_arm();
    let ee = arm.frame_id("ee").unwrap();
    run_all(&arm, ee);
    let tree = common::random_tree(7, 9);
    let tool = tree.frame_id("tool").unwrap();
    run_all(&tree, tool);
}

#[test]
fn counting_allocator_sees_allocations() {
    // the test above could not fail if the counter were broken
    let n = allocations(|| {
        let v: Vec<u8> = Vec::with_capacity(10);
        std::hint::black_box(v);
    });
    assert_eq!(n, 1);
}
