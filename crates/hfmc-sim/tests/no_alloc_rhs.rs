//! The closed loop's right-hand side (joint reference, controller, plant dynamics (18) and
//! the stabilisation) allocates nothing: counting global allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use hfmc_sim::scenarios::{ControllerKind, PolishSphere};

struct Counting;

thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        COUNT.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        COUNT.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
        let before = COUNT.with(|c| c.get());
        for k in 0..200 {
            let t = 0.0149 * k as f64; // across arcs, corners and partition switches
            run.rhs(t, &z, &mut dz).unwrap();
        }
        let n = COUNT.with(|c| c.get()) - before;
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
    let before = COUNT.with(|c| c.get());
    std::hint::black_box(vec![1u8; 3]);
    assert_eq!(COUNT.with(|c| c.get()) - before, 1);
}
