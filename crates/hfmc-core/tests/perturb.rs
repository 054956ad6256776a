//! Model perturbation (model error for a plant): exact factors for given amounts, seeded
//! random amounts within their bounds, every inertia physical (the loader's check), the
//! principal axes kept, reproducible seeds, typed errors.

use crate::common;

use common::random_tree;
use hfmc_core::model::{Joint, JointKind, ModelBuilder, check_inertia};
use hfmc_core::perturb::{
    RelativeAmounts, perturb, perturb_each, perturb_random, perturb_random_each,
};
use hfmc_core::spatial::{Inertia, Se3};
use hfmc_core::{Error, Model};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

fn models() -> Vec<Model> {
    let mut v = vec![hfmc_core::robots::paper_arm()];
    v.extend((0..6).map(|s| random_tree(100 + s, 7)));
    v
}

/// Σ_j = ½ tr(I) − I_j along `axes` (columns), the second moments of the mass distribution.
fn second_moments(i: &Matrix3<f64>, axes: &Matrix3<f64>) -> Vector3<f64> {
    let d = axes.transpose() * i * axes;
    let half = 0.5 * (d[(0, 0)] + d[(1, 1)] + d[(2, 2)]);
    Vector3::new(half - d[(0, 0)], half - d[(1, 1)], half - d[(2, 2)])
}

#[test]
fn given_amounts_change_each_body_by_exactly_that_factor() {
    let a = RelativeAmounts {
        mass: 0.2,
        com: -0.1,
        inertia: 0.35,
    };
    for model in models() {
        let p = perturb(&model, &a).unwrap();
        for (j0, j1) in model.joints().iter().zip(p.joints()) {
            assert_eq!(j1.inertia.mass, j0.inertia.mass * 1.2);
            assert_eq!(j1.inertia.com, j0.inertia.com * 0.9);
            assert_eq!(j1.inertia.inertia, j0.inertia.inertia * 1.35);
            check_inertia(&j1.inertia, &j1.body_name).unwrap();
            // nothing but the inertias changes
            assert_eq!(j1.parent_from_joint, j0.parent_from_joint);
            assert_eq!(j1.axis, j0.axis);
        }
        assert_eq!(p.frames(), model.frames());
        // round-off of a sum of products
        assert!((p.total_mass() - 1.2 * model.total_mass()).abs() < 1e-12 * model.total_mass());
    }
    // one amount per body
    let arm = hfmc_core::robots::paper_arm();
    let each: Vec<RelativeAmounts> = (0..arm.dof())
        .map(|i| RelativeAmounts::mass(0.1 * i as f64))
        .collect();
    let p = perturb_each(&arm, &each).unwrap();
    for (i, (j0, j1)) in arm.joints().iter().zip(p.joints()).enumerate() {
        assert_eq!(j1.inertia.mass, j0.inertia.mass * (1.0 + 0.1 * i as f64));
        assert_eq!(j1.inertia.inertia, j0.inertia.inertia);
    }
}

#[test]
fn random_amounts_stay_in_bounds_keep_axes_and_stay_physical() {
    let a = RelativeAmounts {
        mass: 0.3,
        com: 0.5,
        inertia: 0.9,
    };
    let mut moved = 0;
    for model in models() {
        for seed in 0..20 {
            let p = perturb_random(&model, &a, seed).unwrap();
            for (j0, j1) in model.joints().iter().zip(p.joints()) {
                let (i0, i1) = (&j0.inertia, &j1.inertia);
                check_inertia(i1, &j1.body_name).unwrap();
                if i0.mass == 0.0 {
                    // a massless body (the paper arm has some) stays massless
                    assert_eq!(i1.mass, 0.0);
                    continue;
                }
                let r = i1.mass / i0.mass;
                assert!((0.7 - 1e-15..=1.3 + 1e-15).contains(&r), "mass ratio {r}");
                for k in 0..3 {
                    if i0.com[k] != 0.0 {
                        let r = i1.com[k] / i0.com[k];
                        assert!((0.5 - 1e-15..=1.5 + 1e-15).contains(&r), "com ratio {r}");
                    }
                }
                // same principal axes, each second moment scaled within [0.1, 1.9]
                let eig = SymmetricEigen::new(i0.inertia);
                let s0 = second_moments(&i0.inertia, &eig.eigenvectors);
                let s1 = second_moments(&i1.inertia, &eig.eigenvectors);
                let off = eig.eigenvectors.transpose() * i1.inertia * eig.eigenvectors;
                let scale = i1.inertia.abs().max();
                for (r0, c0) in [(0, 1), (0, 2), (1, 2)] {
                    // rotation round-off relative to the inertia's size
                    assert!(off[(r0, c0)].abs() < 1e-12 * scale, "axes moved: {off}");
                }
                for k in 0..3 {
                    if s0[k] <= 1e-9 * scale {
                        continue; // a flat or massless body: no ratio to speak of
                    }
                    let r = s1[k] / s0[k];
                    assert!((0.1 - 1e-9..=1.9 + 1e-9).contains(&r), "Σ ratio {r}");
                }
                if i1.inertia != i0.inertia {
                    moved += 1;
                }
            }
        }
    }
    assert!(
        moved > 100,
        "the random amounts did move the inertias ({moved})"
    );
}

#[test]
fn a_body_on_the_edge_of_the_triangle_inequality_stays_physical() {
    // a thin rod along z: principal moments (1, 1, 0), Σ = (0, 0, 1). Scaling the moments
    // independently (1.1, 0.9, 1) would give 1.1 > 0.9 + 0: not a body. Scaling Σ keeps it.
    let rod = Inertia::new(
        2.0,
        Vector3::new(0.0, 0.0, 0.3),
        Matrix3::from_diagonal(&Vector3::new(0.06, 0.06, 0.0)),
    );
    let mut b = ModelBuilder::new("rod");
    b.add_joint(Joint {
        name: "j".into(),
        body_name: "rod".into(),
        parent: None,
        parent_from_joint: Se3::identity(),
        kind: JointKind::Revolute,
        axis: Vector3::x(),
        inertia: rod,
        limits: None,
    })
    .unwrap();
    let model = b.build().unwrap();
    let a = RelativeAmounts {
        mass: 0.0,
        com: 0.0,
        inertia: 0.5,
    };
    for seed in 0..200 {
        let p = perturb_random(&model, &a, seed).unwrap();
        check_inertia(&p.joints()[0].inertia, "rod").unwrap();
    }
}

#[test]
fn seeds_are_reproducible() {
    let arm = hfmc_core::robots::paper_arm();
    let a = RelativeAmounts {
        mass: 0.2,
        com: 0.2,
        inertia: 0.2,
    };
    let p1 = perturb_random(&arm, &a, 7).unwrap();
    let p2 = perturb_random(&arm, &a, 7).unwrap();
    let p3 = perturb_random(&arm, &a, 8).unwrap();
    assert_eq!(p1, p2);
    assert_ne!(p1, p3);
    assert_ne!(p1, arm);
    for (j1, j3) in p1.joints().iter().zip(p3.joints()) {
        if j1.inertia.mass > 0.0 {
            assert_ne!(j1.inertia.mass, j3.inertia.mass);
        }
    }
    // a zero half-width leaves that part alone
    let only_mass = perturb_random(&arm, &RelativeAmounts::mass(0.2), 7).unwrap();
    for (j0, j1) in arm.joints().iter().zip(only_mass.joints()) {
        assert_eq!(j1.inertia.com, j0.inertia.com);
        assert_eq!(j1.inertia.inertia, j0.inertia.inertia);
    }
}

#[test]
fn bad_amounts_are_typed_errors() {
    let arm = hfmc_core::robots::paper_arm();
    let given = [
        RelativeAmounts::mass(-1.0),
        RelativeAmounts::mass(-1.5),
        RelativeAmounts::mass(f64::NAN),
        RelativeAmounts {
            com: f64::INFINITY,
            ..Default::default()
        },
        RelativeAmounts {
            inertia: -1.0,
            ..Default::default()
        },
    ];
    for a in given {
        let err = perturb(&arm, &a).unwrap_err();
        assert!(
            matches!(err, Error::InvalidParameter { .. }),
            "{a:?}: {err}"
        );
    }
    let amplitudes = [
        RelativeAmounts::mass(1.0),
        RelativeAmounts::mass(-0.1),
        RelativeAmounts {
            inertia: 1.0,
            ..Default::default()
        },
        RelativeAmounts {
            com: f64::NAN,
            ..Default::default()
        },
    ];
    for a in amplitudes {
        let err = perturb_random(&arm, &a, 0).unwrap_err();
        assert!(
            matches!(err, Error::InvalidParameter { .. }),
            "{a:?}: {err}"
        );
    }
    // a large com amplitude is fine (any finite change of an offset is a body)
    perturb_random(
        &arm,
        &RelativeAmounts {
            com: 3.0,
            ..Default::default()
        },
        0,
    )
    .unwrap();
    let err = perturb_each(&arm, &[RelativeAmounts::default(); 2]).unwrap_err();
    assert!(matches!(err, Error::InvalidParameter { .. }), "{err}");
    let mut each = vec![RelativeAmounts::default(); arm.dof()];
    each[3].mass = -2.0;
    let err = perturb_each(&arm, &each).unwrap_err();
    assert!(err.to_string().contains("amounts[3].mass"), "{err}");
}

#[test]
fn random_each_matches_random_and_leaves_zeroed_bodies_alone() {
    let arm = hfmc_core::robots::paper_arm();
    let a = RelativeAmounts {
        mass: 0.2,
        com: 0.1,
        inertia: 0.3,
    };
    let uniform = perturb_random_each(&arm, &vec![a; arm.dof()], 11).unwrap();
    assert_eq!(uniform, perturb_random(&arm, &a, 11).unwrap());
    // only the first and the last body with mass perturbed: the others keep their inertia
    // bit for bit
    let massive: Vec<usize> = (0..arm.dof())
        .filter(|&i| arm.joints()[i].inertia.mass > 0.0)
        .collect();
    let (first, last) = (massive[0], massive[massive.len() - 1]);
    assert_ne!(first, last);
    let mut each = vec![RelativeAmounts::default(); arm.dof()];
    each[first] = a;
    each[last] = a;
    let p = perturb_random_each(&arm, &each, 11).unwrap();
    for (i, (j0, j1)) in arm.joints().iter().zip(p.joints()).enumerate() {
        if i == first || i == last {
            assert_ne!(j1.inertia.mass, j0.inertia.mass, "body {i}");
        } else {
            assert_eq!(j1.inertia, j0.inertia, "body {i}");
        }
    }
    assert!(perturb_random_each(&arm, &each[..3], 11).is_err());
    let mut bad = each.clone();
    bad[first].mass = 1.0;
    assert!(perturb_random_each(&arm, &bad, 11).is_err());
}
