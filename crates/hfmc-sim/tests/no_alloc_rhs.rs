//! The closed loop's right-hand side (joint reference, controller, plant dynamics (18) and
//! the stabilisation) allocates nothing: counting global allocator.

use hfmc_sim::scenarios::{ControllerKind, PolishSphere};

use crate::counting_alloc;

use counting_alloc::allocations;

#[test]
fn the_right_hand_side_does_not_allocate() {
    for cfg in [
        PolishSphere::default(),
        PolishSphere {
            controller: ControllerKind::AugmentedPd,
            ..Default::default()
        },
        // a plant that differs from the controller's model: the plant evaluates on its own
        PolishSphere {
            plant_disc_mass: 2.5,
            ..Default::default()
        },
    ] {
        let mut run = cfg.prepare().unwrap();
        let z = run.initial_state().to_vec();
        let mut dz = vec![0.0; z.len()];
        run.rhs(0.0, &z, &mut dz).unwrap(); // warm-up
        let n = allocations(|| {
            for k in 0..200 {
                let t = 0.0149 * k as f64; // across arcs, corners and partition switches
                run.rhs(t, &z, &mut dz).unwrap();
            }
        });
        assert_eq!(
            n, 0,
            "{:?}: {n} allocations in 200 right-hand-side evaluations",
            cfg.controller
        );
        assert!(dz.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn the_counter_counts() {
    let n = allocations(|| {
        std::hint::black_box(vec![1u8; 3]);
    });
    assert_eq!(n, 1);
}
