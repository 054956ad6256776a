//! The articulated-body forward dynamics against `M⁻¹ (τ − C v − N)` from CRBA, RNEA and a
//! dense solve, on the paper arm and random trees (revolute, continuous and prismatic
//! joints, arbitrary axes, branches), and its error for a singular mass matrix.

use crate::common;

use common::*;
use hfmc_core::algorithms::*;
use hfmc_core::model::{Joint, JointKind, ModelBuilder};
use hfmc_core::robots::paper_arm;
use hfmc_core::spatial::{Inertia, Se3};
use hfmc_core::{Data, Error, Model};
use nalgebra::{DVector, Vector3};

/// Measured: the largest difference over these models and states is below 1e-13 of the
/// scale of q̈; the limit leaves a factor ≥ 10.
const TOL: f64 = 1e-12;

fn models() -> Vec<Model> {
    let mut v = vec![paper_arm()];
    for seed in 0..16u64 {
        v.push(random_tree(100 + seed, 1 + (seed as usize % 9)));
    }
    v
}

#[test]
fn aba_equals_the_mass_matrix_solve() {
    let mut worst: f64 = 0.0;
    for (k, model) in models().iter().enumerate() {
        let mut r = rng(7 + k as u64);
        let mut d = Data::new(model);
        let n = model.dof();
        for _ in 0..5 {
            let s = random_state(&mut r, model);
            let tau = random_vec(&mut r, n, 5.0);
            let m = mass_matrix(model, &mut d, &s.q).unwrap().clone();
            let nle = nonlinear_effects(model, &mut d, &s.q, &s.v)
                .unwrap()
                .clone();
            let rhs = DVector::from_column_slice(&tau) - nle;
            let expected = m.cholesky().expect("M is positive definite").solve(&rhs);
            let qdd = forward_dynamics(model, &mut d, &s.q, &s.v, &tau)
                .unwrap()
                .clone();
            let scale = expected.amax().max(1.0);
            let diff = (&qdd - &expected).amax() / scale;
            worst = worst.max(diff);
            assert!(diff < TOL, "{}: ABA vs M⁻¹(τ − nle): {diff}", model.name());
            // the body accelerations it leaves are those of rnea at q̈ (gravity included)
            let a = d.a.clone();
            rnea(model, &mut d, &s.q, &s.v, qdd.as_slice()).unwrap();
            for (x, y) in a.iter().zip(&d.a) {
                let e = (x.to_vector() - y.to_vector()).amax();
                assert!(
                    e < 1e-10 * scale,
                    "{}: body accelerations: {e}",
                    model.name()
                );
            }
        }
    }
    eprintln!("worst relative difference {worst:e}");
}

/// A leaf that would leave `M` singular (no mass, or only a point mass on its revolute axis)
/// is refused when the model is built (`MasslessSubtree`, naming the joint), so
/// `forward_dynamics` never sees a singular `M` from a built model; its
/// `NotPositiveDefinite` check stays as the defence for round-off.
#[test]
fn singular_leaf_is_refused_when_the_model_is_built() {
    let body = Inertia::new(
        1.0,
        Vector3::new(0.1, 0.0, 0.0),
        nalgebra::Matrix3::identity() * 0.01,
    );
    let point_on_axis = Inertia::new(1.0, Vector3::zeros(), nalgebra::Matrix3::zeros());
    for leaf in [Inertia::zero(), point_on_axis] {
        let mut b = ModelBuilder::new("singular_leaf");
        for (i, inertia) in [body, leaf].into_iter().enumerate() {
            b.add_joint(Joint {
                name: format!("j{i}"),
                body_name: format!("b{i}"),
                parent: i.checked_sub(1),
                parent_from_joint: Se3::new(
                    nalgebra::Matrix3::identity(),
                    Vector3::new(0.3, 0.0, 0.0),
                ),
                kind: JointKind::Revolute,
                axis: Vector3::z(),
                inertia,
                limits: None,
            })
            .unwrap();
        }
        let e = b.build().unwrap_err();
        assert!(
            matches!(&e, Error::MasslessSubtree { joint } if joint == "j1"),
            "{e:?}"
        );
    }
}
