//! The constrained update's `N(q)` (from the composite inertias of its CRBA) and
//! `C q̇ + N` against the plain algorithms (RNEA's gravity pass and `nonlinear_effects`) on
//! random trees (revolute, continuous and prismatic joints about arbitrary axes, branches),
//! the paper arm and, when example-robot-data is there, the UR5 and the Panda.

use crate::common;

use hfmc_core::algorithms::{gravity, nonlinear_effects};
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::PointOnSurface;
use hfmc_core::{Data, Model};
use nalgebra::Vector3;

fn compare(model: &Model, frame: &str, seed: u64) -> usize {
    let mut r = common::rng(seed);
    let sys = ConstrainedRobot::with_frame_name(
        model.clone(),
        PointOnSurface::sphere(Vector3::new(0.3, -0.2, 0.4), 0.5).unwrap(),
        frame,
    )
    .unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let mut d = Data::new(model);
    let mut checked = 0;
    for _ in 0..10 {
        let s = common::random_state(&mut r, model);
        // a random state may be singular for the contact: that is another test's business
        if sys.update(&mut cd, &s.q, &s.v, false).is_err() {
            continue;
        }
        let n_ref = gravity(model, &mut d, &s.q).unwrap().clone();
        let n = cd.gravity().unwrap();
        let scale = n_ref.amax().max(1.0);
        assert!(
            (n - &n_ref).amax() <= 1e-13 * scale,
            "{}: N {n} vs {n_ref}",
            model.name()
        );
        let nle_ref = nonlinear_effects(model, &mut d, &s.q, &s.v)
            .unwrap()
            .clone();
        let nle = cd.nle().unwrap();
        let scale = nle_ref.amax().max(1.0);
        assert!((nle - &nle_ref).amax() <= 1e-13 * scale, "{}", model.name());
        checked += 1;
    }
    checked
}

#[test]
fn gravity_of_the_constrained_update_is_rneas() {
    let mut checked = 0;
    for seed in 0..30 {
        for n in [1, 2, 4, 7, 9, 12] {
            checked += compare(&common::random_tree(seed, n), "tool", seed);
        }
    }
    // the contact must not have refused most states: the comparison really ran
    assert!(checked > 1000, "only {checked} states compared");
    assert!(compare(&hfmc_core::robots::paper_arm(), "ee", 1) > 5);
    for (urdf, frame) in [
        ("ur_description/urdf/ur5_robot.urdf", "tool0"),
        ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    ] {
        if let Some(m) = common::example_robot(urdf) {
            assert!(compare(&m, frame, 2) > 5, "{urdf}");
        }
    }
}
