//! Wrench cones: validation, margin, and the Clarabel projection checked against the closed-form
//! projection onto a second-order cone.

use hfmc_core::Error;
use hfmc_core::cone::{
    ConeBlock, ProjectionStatus, ProjectorOptions, WrenchCone, WrenchProjector, cone_margin,
    project_wrench,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The paper's disc on a sphere: sin α = 0.02 / 0.4.
const TAN_ALPHA: f64 = 0.050063;

fn sphere() -> WrenchCone {
    WrenchCone::disc_on_sphere(TAN_ALPHA).unwrap()
}

/// Default options but a generous time limit: unoptimised test builds running tests in
/// parallel on two cores can exceed the default 1 ms, and a timed-out solve comes back
/// `AlmostSolved` (reduced accuracy), which the accuracy tests do not want.
fn options() -> ProjectorOptions {
    ProjectorOptions {
        time_limit: 10.0,
        ..Default::default()
    }
}

fn projector(cone: WrenchCone) -> WrenchProjector {
    WrenchProjector::new(cone, options()).unwrap()
}

/// Closed-form projection of (a, t) onto {(a, t): ‖t‖ ≤ μ a}, written independently of the
/// library: in the plane spanned by the axis and t, the cone is the wedge r ≤ μ a; points of the
/// polar cone (μ r ≤ −a) go to the apex, the others to the ray (1, μ)/√(1+μ²).
fn soc_projection(mu: f64, a: f64, t: &[f64]) -> (f64, Vec<f64>) {
    let r = t.iter().map(|x| x * x).sum::<f64>().sqrt();
    if r <= mu * a {
        return (a, t.to_vec());
    }
    if mu * r <= -a {
        return (0.0, vec![0.0; t.len()]);
    }
    let c = (a + mu * r) / (1.0 + mu * mu);
    (c, t.iter().map(|x| c * mu * x / r).collect())
}

/// Closed-form projection onto a product cone, block by block.
fn analytic_projection(cone: &WrenchCone, ld: &[f64]) -> Vec<f64> {
    let mut out = ld.to_vec();
    for b in cone.blocks() {
        match b {
            ConeBlock::Free { .. } => {}
            ConeBlock::NonNegative { row } => out[*row] = ld[*row].max(0.0),
            ConeBlock::SecondOrder {
                axis,
                tangential,
                slope,
            } => {
                let t: Vec<f64> = tangential.iter().map(|&r| ld[r]).collect();
                let (a, tp) = soc_projection(*slope, ld[*axis], &t);
                out[*axis] = a;
                for (&r, v) in tangential.iter().zip(tp) {
                    out[r] = v;
                }
            }
        }
    }
    out
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn dist(x: &[f64], y: &[f64]) -> f64 {
    x.iter()
        .zip(y)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt()
}

/// A random vector with entries of random sign and magnitude spread over 1e-3 .. 1e3.
fn random_lambda(rng: &mut StdRng, m: usize) -> Vec<f64> {
    let scale = 10f64.powf(rng.random_range(-3.0..3.0));
    (0..m)
        .map(|_| scale * rng.random_range(-1.0..1.0))
        .collect()
}

/// Seven rows mixing every kind of block, with rows deliberately out of order.
fn mixed() -> WrenchCone {
    WrenchCone::new(
        7,
        vec![
            ConeBlock::SecondOrder {
                axis: 2,
                tangential: vec![0, 5],
                slope: 0.7,
            },
            ConeBlock::NonNegative { row: 1 },
            ConeBlock::Free { row: 3 },
            ConeBlock::SecondOrder {
                axis: 6,
                tangential: vec![4],
                slope: TAN_ALPHA,
            },
        ],
    )
    .unwrap()
}

#[test]
fn inside_comes_back_bitwise_unchanged() {
    let mut p = projector(sphere());
    let cases: [[f64; 3]; 5] = [
        [10.0, 0.1, -0.2],
        [1.0, 0.03, 0.04], // ‖t‖ = 0.05 < 0.050063
        [0.0, 0.0, 0.0],   // the apex itself
        [1e-300, 0.0, 0.0],
        [0.1 + 0.2, 1e-3 / 3.0, -1e-3 / 7.0], // awkward bit patterns
    ];
    for ld in cases {
        let r = p.project(&ld).unwrap();
        for (a, b) in r.lambda.iter().zip(&ld) {
            assert_eq!(a.to_bits(), b.to_bits(), "{ld:?} -> {:?}", r.lambda);
        }
        assert!(!r.moved);
        assert_eq!(r.status, ProjectionStatus::Inside);
        assert_eq!(r.iterations, 0);
        assert_eq!(r.distance, 0.0);
        assert!(!r.lifts_off);
    }
    // the apex is flagged even when it is the desired force
    assert!(p.project(&[0.0, 0.0, 0.0]).unwrap().on_apex);
    assert!(!p.project(&[1.0, 0.0, 0.0]).unwrap().on_apex);

    // mixed cone: free rows take any value
    let mut p = projector(mixed());
    let ld = [0.1, 2.0, 1.0, -1e6, 0.0, 0.3, 0.5];
    assert!(cone_margin(p.cone(), &ld).unwrap() > 0.0);
    let r = p.project(&ld).unwrap();
    assert!(
        r.lambda
            .iter()
            .zip(&ld)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    assert!(!r.moved);
}

#[test]
fn outside_matches_closed_form_on_the_sphere_cone() {
    let cone = sphere();
    let mut p = projector(cone.clone());
    let mut rng = StdRng::seed_from_u64(7);
    let (mut outside, mut apex, mut worst) = (0, 0, 0.0f64);
    for _ in 0..600 {
        let ld = random_lambda(&mut rng, 3);
        if cone_margin(&cone, &ld).unwrap() >= 0.0 {
            continue;
        }
        outside += 1;
        let r = p.project(&ld).unwrap();
        let exact = analytic_projection(&cone, &ld);
        let scale = norm(&ld).max(1.0);
        let err = dist(&r.lambda, &exact) / scale;
        worst = worst.max(err);
        assert!(err <= 1e-7, "λ_d = {ld:?}: {:?} vs {exact:?}", r.lambda);
        assert!(r.moved);
        assert_eq!(r.status, ProjectionStatus::Solved);
        assert!(
            cone_margin(&cone, &r.lambda).unwrap() >= 0.0,
            "{:?}",
            r.lambda
        );
        assert!((r.distance - dist(&ld, &exact)).abs() <= 1e-7 * scale);
        assert!(r.iterations >= 1 && r.iterations <= 50);
        assert_eq!(r.lifts_off, ld[0] < 0.0);
        let exact_apex = exact.iter().all(|v| *v == 0.0);
        assert_eq!(r.on_apex, exact_apex, "λ_d = {ld:?}");
        apex += exact_apex as usize;
    }
    // the sample exercises both regions outside the cone
    assert!(
        outside > 400 && apex > 100 && outside - apex > 100,
        "{outside} {apex}"
    );
    eprintln!(
        "sphere cone: {outside} outside ({apex} to the apex), worst relative error {worst:e}"
    );
}

#[test]
fn outside_matches_closed_form_with_mixed_blocks() {
    let cone = mixed();
    let mut p = projector(cone.clone());
    let mut rng = StdRng::seed_from_u64(2000);
    let mut worst = 0.0f64;
    let mut n = 0;
    for _ in 0..600 {
        let ld = random_lambda(&mut rng, 7);
        if cone_margin(&cone, &ld).unwrap() >= 0.0 {
            continue;
        }
        n += 1;
        let r = p.project(&ld).unwrap();
        let exact = analytic_projection(&cone, &ld);
        let scale = norm(&ld).max(1.0);
        let err = dist(&r.lambda, &exact) / scale;
        worst = worst.max(err);
        assert!(err <= 1e-7, "λ_d = {ld:?}: {:?} vs {exact:?}", r.lambda);
        assert_eq!(r.status, ProjectionStatus::Solved);
        assert!(cone_margin(&cone, &r.lambda).unwrap() >= 0.0);
        // the free row is never touched; a violated non-negative row is exactly 0
        assert_eq!(r.lambda[3].to_bits(), ld[3].to_bits());
        if ld[1] < 0.0 {
            assert_eq!(r.lambda[1], 0.0);
            assert!(r.on_apex && r.lifts_off);
        } else {
            assert_eq!(r.lambda[1].to_bits(), ld[1].to_bits());
        }
    }
    assert!(n > 500, "{n}");
    eprintln!("mixed cone: {n} outside, worst relative error {worst:e}");
}

#[test]
fn one_violated_block_leaves_the_others_bitwise_unchanged() {
    let cone = mixed();
    let mut p = projector(cone.clone());
    // only the second second-order block (rows 6, 4) is violated
    let ld = [0.1, 2.0, 1.0, 7.0, 3.0, 0.3, 0.5];
    let r = p.project(&ld).unwrap();
    for row in [0, 1, 2, 3, 5] {
        assert_eq!(r.lambda[row].to_bits(), ld[row].to_bits(), "row {row}");
    }
    let exact = analytic_projection(&cone, &ld);
    assert!(
        dist(&r.lambda, &exact) < 1e-8,
        "{:?} vs {exact:?}",
        r.lambda
    );
}

#[test]
fn pulling_normal_force_lands_on_the_apex_and_is_flagged() {
    let mut p = projector(sphere());
    let ld = [-5.0, 0.1, 0.0];
    let r = p.project(&ld).unwrap();
    assert_eq!(r.lambda, vec![0.0, 0.0, 0.0]);
    assert!(r.on_apex && r.lifts_off && r.moved);
    assert_eq!(r.status, ProjectionStatus::Solved);
    assert!((r.distance - norm(&ld)).abs() < 1e-12);

    // a slightly negative normal force with a large tangential part is not the apex
    let ld = [-0.001, 1.0, 0.0];
    let r = p.project(&ld).unwrap();
    assert!(r.lifts_off && !r.on_apex && r.moved);
    assert!(r.lambda[0] > 0.0);
    let exact = analytic_projection(p.cone(), &ld);
    assert!(dist(&r.lambda, &exact) < 1e-8);

    // a pushing force with too much friction is neither
    let r = p.project(&[10.0, 1.0, 0.0]).unwrap();
    assert!(!r.lifts_off && !r.on_apex && r.moved);

    // a point on a surface: pulling gives exactly zero
    let mut p = projector(WrenchCone::point_on_surface());
    let r = p.project(&[-3.0]).unwrap();
    assert_eq!(r.lambda, vec![0.0]);
    assert!(r.on_apex && r.lifts_off && r.moved);
    assert_eq!(r.distance, 3.0);
}

#[test]
fn starving_the_solver_gives_a_typed_error_not_a_number() {
    let ld = [1.0, 3.0, -2.0];
    let cases = [
        (
            ProjectorOptions {
                max_iter: 1,
                ..Default::default()
            },
            "MaxIterations",
        ),
        (
            ProjectorOptions {
                time_limit: 1e-12,
                ..Default::default()
            },
            "MaxTime",
        ),
    ];
    for (opts, want) in cases {
        let mut p = WrenchProjector::new(sphere(), opts).unwrap();
        match p.project(&ld) {
            Err(Error::ConeSolverFailed { status, iterations }) => {
                assert_eq!(status, want);
                assert!(iterations <= 1);
            }
            other => panic!("expected ConeSolverFailed({want}), got {other:?}"),
        }
        // project_into leaves no force behind
        let mut out = [1.0; 3];
        assert!(p.project_into(&ld, &mut out).is_err());
        assert!(out.iter().all(|v| v.is_nan()));
        // and an inside λ_d still needs no solver
        assert!(!p.project(&[1.0, 0.0, 0.0]).unwrap().moved);
    }
}

#[test]
fn a_projector_is_reusable_and_agrees_with_the_one_shot_function() {
    let cone = mixed();
    let mut p = projector(cone.clone());
    let mut rng = StdRng::seed_from_u64(3);
    for _ in 0..50 {
        let ld = random_lambda(&mut rng, 7);
        let a = p.project(&ld).unwrap();
        let b = project_wrench(&cone, &ld, &options()).unwrap();
        assert!(dist(&a.lambda, &b.lambda) <= 1e-9 * norm(&ld).max(1.0));
        assert_eq!(a.moved, b.moved);
        assert_eq!(a.on_apex, b.on_apex);
        let mut out = vec![0.0; 7];
        let rep = p.project_into(&ld, &mut out).unwrap();
        let mut a_rep = a.report();
        a_rep.solve_time = rep.solve_time; // wall time differs between calls
        assert_eq!(rep, a_rep);
        assert_eq!(out, a.lambda);
    }
}

#[test]
fn paper_disc_on_sphere() {
    // sin α = 0.02 / 0.4
    let sin_a: f64 = 0.02 / 0.4;
    let tan_a = sin_a / (1.0 - sin_a * sin_a).sqrt();
    assert!((tan_a - TAN_ALPHA).abs() < 1e-6);
    let cone = WrenchCone::disc_on_sphere(tan_a).unwrap();
    assert_eq!(cone.dim(), 3);
    // 10 N normal force, 1 N·m moment: limit is 0.50063 N·m
    let r = project_wrench(&cone, &[10.0, 1.0, 0.0], &options()).unwrap();
    let exact = analytic_projection(&cone, &[10.0, 1.0, 0.0]);
    assert!(
        dist(&r.lambda, &exact) < 1e-7,
        "{:?} vs {exact:?}",
        r.lambda
    );
    // on the rim of the cone (to the interior-point tolerance), inside in floating point
    assert!((r.lambda[1] - tan_a * r.lambda[0]).abs() < 1e-7);
    assert!(cone.contains(&r.lambda));
    let plane = WrenchCone::disc_on_plane(0.02).unwrap();
    assert_eq!(plane.dim(), 3);
    assert!(plane.contains(&[1.0, 0.01, 0.01]));
    assert!(!plane.contains(&[1.0, 0.02, 0.01]));
}

#[test]
fn margin_on_simple_cases() {
    let mu = TAN_ALPHA;
    let k = (1.0 + mu * mu).sqrt();
    let c = sphere();
    assert!((cone_margin(&c, &[1.0, 0.0, 0.0]).unwrap() - mu / k).abs() < 1e-15);
    assert_eq!(cone_margin(&c, &[0.0, 0.0, 0.0]).unwrap(), 0.0);
    assert!((cone_margin(&c, &[-1.0, 0.0, 0.0]).unwrap() + mu / k).abs() < 1e-15);
    assert!((cone_margin(&c, &[2.0, 0.0, 3.0 * mu]).unwrap() + mu / k).abs() < 1e-15);
    assert!(cone_margin(&c, &[1.0, 0.6 * mu, 0.8 * mu]).unwrap().abs() < 1e-15);
    assert!(matches!(
        cone_margin(&c, &[f64::NAN, 0.0, 0.0]),
        Err(hfmc_core::Error::NonFiniteInput { index: 0, .. })
    ));
    assert!(cone_margin(&c, &[1.0, f64::NAN, 0.0]).is_err());
    assert!(matches!(
        cone_margin(&c, &[1.0, 0.0]),
        Err(hfmc_core::Error::DimensionMismatch {
            what: "lambda",
            expected: 3,
            got: 2
        })
    ));

    let p = WrenchCone::point_on_surface();
    assert_eq!(cone_margin(&p, &[2.5]).unwrap(), 2.5);
    assert_eq!(cone_margin(&p, &[-0.5]).unwrap(), -0.5);

    assert_eq!(
        cone_margin(&WrenchCone::free(4), &[1.0, -1e9, 0.0, 3.0]).unwrap(),
        f64::INFINITY
    );
    assert_eq!(
        cone_margin(&WrenchCone::free(0), &[]).unwrap(),
        f64::INFINITY
    );

    // the minimum over blocks; a NaN even in a free row is refused (a force is finite)
    let m = mixed();
    let ld = [0.0, 0.25, 1.0, f64::NAN, 0.0, 0.0, 10.0];
    assert!(cone_margin(&m, &ld).is_err());
    let ld = [0.0, 0.25, 1.0, -7.0, 0.0, 0.0, 10.0];
    assert!((cone_margin(&m, &ld).unwrap() - 0.25).abs() < 1e-15);
    let ld = [0.0, 5.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    assert!((cone_margin(&m, &ld).unwrap() - mu / k).abs() < 1e-15);
}

#[test]
fn margin_is_the_distance_to_the_boundary_inside() {
    let cone = WrenchCone::new(
        4,
        vec![ConeBlock::SecondOrder {
            axis: 1,
            tangential: vec![0, 2, 3],
            slope: 0.4,
        }],
    )
    .unwrap();
    let mu = 0.4f64;
    let k = (1.0 + mu * mu).sqrt();
    let mut rng = StdRng::seed_from_u64(11);
    let mut n = 0;
    while n < 300 {
        let l = random_lambda(&mut rng, 4);
        let margin = cone_margin(&cone, &l).unwrap();
        if margin <= 0.0 {
            continue;
        }
        n += 1;
        // the outward normal of the lateral surface through the point
        let t = [l[0], l[2], l[3]];
        let r = norm(&t);
        let mut nu = [0.0, -mu / k, 0.0, 0.0];
        for (j, &row) in [0usize, 2, 3].iter().enumerate() {
            nu[row] = if r > 0.0 {
                t[j] / r / k
            } else {
                [1.0, 0.0, 0.0][j] / k
            };
        }
        // stepping `margin` along it lands on the boundary ...
        let on: Vec<f64> = (0..4).map(|i| l[i] + margin * nu[i]).collect();
        assert!(cone_margin(&cone, &on).unwrap().abs() <= 1e-12 * norm(&l).max(1.0));
        // ... and the ball of radius `margin` is inside
        for _ in 0..10 {
            let d: Vec<f64> = (0..4).map(|_| rng.random_range(-1.0..1.0)).collect();
            let dn = norm(&d);
            let q: Vec<f64> = (0..4).map(|i| l[i] + 0.999 * margin * d[i] / dn).collect();
            assert!(cone_margin(&cone, &q).unwrap() >= 0.0);
        }
    }
}

#[test]
fn minus_margin_bounds_the_distance_outside_and_is_exact_off_the_apex_region() {
    let cone = sphere();
    let mu = TAN_ALPHA;
    let mut p = projector(cone.clone());
    let mut rng = StdRng::seed_from_u64(5);
    let (mut exact_region, mut apex_region) = (0, 0);
    for _ in 0..500 {
        let l = random_lambda(&mut rng, 3);
        let margin = cone_margin(&cone, &l).unwrap();
        if margin >= 0.0 {
            continue;
        }
        let d = p.project(&l).unwrap().distance;
        let scale = norm(&l).max(1.0);
        assert!(-margin <= d + 1e-8 * scale);
        let r = (l[1] * l[1] + l[2] * l[2]).sqrt();
        if l[0] + mu * r >= 0.0 {
            exact_region += 1;
            assert!(
                (-margin - d).abs() <= 1e-7 * scale,
                "{l:?}: {margin} vs {d}"
            );
        } else {
            // projects to the apex: the distance is the norm, strictly more than −margin
            apex_region += 1;
            assert!((d - norm(&l)).abs() <= 1e-9 * scale);
            assert!(d > -margin);
        }
    }
    assert!(exact_region > 50 && apex_region > 50);

    // with two violated blocks −margin is only the largest block violation
    let m = mixed();
    let ld = [0.0, -1.0, 1.0, 0.0, 0.0, 0.0, -2.0]; // row 1 and the block (6, 4) violated
    let d = projector(m.clone()).project(&ld).unwrap().distance;
    assert!((d - (1.0f64 + 4.0).sqrt()).abs() < 1e-9);
    assert!(-cone_margin(&m, &ld).unwrap() < d);
}

#[test]
fn invalid_cone_descriptions_are_typed_errors() {
    let soc = |axis, tangential: Vec<usize>, slope| ConeBlock::SecondOrder {
        axis,
        tangential,
        slope,
    };
    assert_eq!(
        WrenchCone::new(3, vec![soc(0, vec![1, 3], 0.5)]),
        Err(Error::ConeRowOutOfRange {
            block: 0,
            row: 3,
            dim: 3
        })
    );
    assert_eq!(
        WrenchCone::new(
            2,
            vec![
                ConeBlock::Free { row: 0 },
                ConeBlock::NonNegative { row: 5 }
            ]
        ),
        Err(Error::ConeRowOutOfRange {
            block: 1,
            row: 5,
            dim: 2
        })
    );
    assert_eq!(
        WrenchCone::new(3, vec![soc(0, vec![1, 2], 0.5), ConeBlock::Free { row: 2 }]),
        Err(Error::ConeRowReused {
            row: 2,
            first_block: 0,
            second_block: 1
        })
    );
    assert_eq!(
        WrenchCone::new(3, vec![soc(0, vec![1, 0], 0.5), ConeBlock::Free { row: 2 }]),
        Err(Error::ConeRowReused {
            row: 0,
            first_block: 0,
            second_block: 0
        })
    );
    assert_eq!(
        WrenchCone::new(3, vec![soc(0, vec![2], 0.5)]),
        Err(Error::ConeRowUncovered { row: 1 })
    );
    for slope in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        match WrenchCone::new(2, vec![soc(0, vec![1], slope)]) {
            Err(Error::InvalidConeSlope { block: 0, slope: s }) => {
                assert!(s.to_bits() == slope.to_bits())
            }
            other => panic!("slope {slope}: {other:?}"),
        }
    }
    assert!(matches!(
        WrenchCone::disc_on_sphere(-0.05),
        Err(Error::InvalidConeSlope { .. })
    ));
    assert_eq!(
        WrenchCone::new(2, vec![soc(0, vec![], 0.5), ConeBlock::Free { row: 1 }]),
        Err(Error::EmptyConeBlock { block: 0 })
    );
    // an empty cone is fine
    assert_eq!(WrenchCone::new(0, vec![]).unwrap().dim(), 0);
}

#[test]
fn bad_desired_forces_and_options_are_typed_errors() {
    let mut p = projector(sphere());
    assert_eq!(
        p.project(&[1.0, 2.0]),
        Err(Error::DimensionMismatch {
            what: "lambda_d",
            expected: 3,
            got: 2
        })
    );
    assert!(matches!(
        p.project(&[1.0, f64::NAN, 0.0]),
        Err(Error::NonFiniteInput {
            what: "lambda_d",
            index: 1,
            ..
        })
    ));
    assert!(matches!(
        p.project(&[f64::NEG_INFINITY, 0.0, 0.0]),
        Err(Error::NonFiniteInput { index: 0, .. })
    ));
    let mut out = [0.0; 4];
    assert!(matches!(
        p.project_into(&[1.0, 0.0, 0.0], &mut out),
        Err(Error::DimensionMismatch { what: "out", .. })
    ));
    // NaN in a free row is refused too: a force must be finite everywhere
    assert!(matches!(
        projector(mixed()).project(&[0.0, 0.0, 1.0, f64::NAN, 0.0, 0.0, 1.0]),
        Err(Error::NonFiniteInput { index: 3, .. })
    ));
    let bad = [
        ProjectorOptions {
            max_iter: 0,
            ..Default::default()
        },
        ProjectorOptions {
            time_limit: 0.0,
            ..Default::default()
        },
        ProjectorOptions {
            time_limit: f64::NAN,
            ..Default::default()
        },
        ProjectorOptions {
            tol_feas: -1e-9,
            ..Default::default()
        },
        ProjectorOptions {
            tol_gap_abs: f64::INFINITY,
            ..Default::default()
        },
    ];
    for o in bad {
        assert!(
            matches!(
                WrenchProjector::new(sphere(), o.clone()),
                Err(Error::InvalidOption { .. })
            ),
            "{o:?}"
        );
    }
}

#[test]
fn an_all_free_cone_never_moves_anything() {
    let mut p = projector(WrenchCone::free(2));
    let r = p.project(&[-1e9, 3.0]).unwrap();
    assert_eq!(r.lambda, vec![-1e9, 3.0]);
    assert!(!r.moved && !r.on_apex && !r.lifts_off);
    let mut p = projector(WrenchCone::new(0, vec![]).unwrap());
    assert!(p.project(&[]).unwrap().lambda.is_empty());
}

/// Interior-point accuracy degrades where strict complementarity is lost: λ_d just outside the
/// cone (the multiplier vanishes) or just outside the polar cone (the apex is only weakly
/// active). There the error grows towards √tol · ‖λ_d‖ (the strong-convexity bound
/// ‖λ − λ*‖² ≤ 2 · gap); the result stays in the cone and `Solved`, and the apex decision stays
/// exact (it is the polar-cone test on λ_d). This test pins the
/// documented bound (1e-4 · ‖λ_d‖ at the default 1e-9 tolerances) and that generic points are far
/// more accurate.
#[test]
fn accuracy_near_degenerate_points_is_bounded() {
    let mu = TAN_ALPHA;
    let cone = sphere();
    let mut p = projector(cone.clone());
    let mut worst = 0.0f64;
    for eps in [1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
        let near_cone = [1.0, mu * (1.0 + eps), 0.0];
        let near_polar_inside = [-mu * (1.0 - eps), 0.6, 0.8];
        let near_polar_outside = [-mu * (1.0 + eps), 0.6, 0.8];
        for ld in [near_cone, near_polar_inside, near_polar_outside] {
            for s in [1e-3, 1.0, 1e3] {
                let ld: Vec<f64> = ld.iter().map(|v| v * s).collect();
                let r = p.project(&ld).unwrap();
                assert_eq!(r.status, ProjectionStatus::Solved);
                assert!(cone.contains(&r.lambda));
                let exact = analytic_projection(&cone, &ld);
                // the apex decision is exact even here
                assert_eq!(r.on_apex, exact.iter().all(|v| *v == 0.0), "λ_d = {ld:?}");
                if r.on_apex {
                    assert_eq!(r.lambda, vec![0.0; 3]);
                }
                let err = dist(&r.lambda, &exact) / norm(&ld);
                assert!(err <= 1e-4, "λ_d = {ld:?}: relative error {err:e}");
                worst = worst.max(err);
            }
        }
    }
    eprintln!("near-degenerate points: worst relative error {worst:e}");
    // a generic outside point is accurate to ~1e-9
    let ld = [1.0, 0.3, -0.4];
    let r = p.project(&ld).unwrap();
    assert!(dist(&r.lambda, &analytic_projection(&cone, &ld)) <= 1e-8);
}

/// Clarabel never resets its "post-process" timer between solves, and counts it (and its setup
/// time) into `time_limit`; the projector resets both, so a long-lived projector's solve times
/// do not creep up until every solve ends in `MaxTime`.
#[test]
fn solve_time_does_not_accumulate_over_many_solves() {
    let mut p = projector(sphere());
    let mut out = [0.0; 3];
    let mut times = Vec::new();
    for i in 0..3000 {
        let ld = [1.0 + (i % 7) as f64, 1.0, -0.5];
        let r = p.project_into(&ld, &mut out).unwrap();
        assert_eq!(r.status, ProjectionStatus::Solved);
        assert!(r.solve_time > 0.0);
        times.push(r.solve_time);
    }
    let median = |v: &mut [f64]| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let first = median(&mut times[..200].to_vec());
    let last = median(&mut times[2800..].to_vec());
    assert!(
        last < 3.0 * first,
        "solve time crept from {first:e} s to {last:e} s"
    );
    assert_eq!(p.project(&[1.0, 0.0, 0.0]).unwrap().solve_time, 0.0);
}

#[test]
fn huge_finite_forces_do_not_overflow() {
    let mu = TAN_ALPHA;
    let cone = sphere();
    let big = 1e200;
    // inside (‖t‖² overflows, the norm does not)
    let ld = [big, 0.6 * 0.04 * big, 0.8 * 0.04 * big];
    assert!(cone_margin(&cone, &ld).unwrap() > 0.0);
    let mut p = projector(cone.clone());
    assert!(!p.project(&ld).unwrap().moved);
    // outside, onto the surface
    let r = p.project(&[big, big, 0.0]).unwrap();
    let c = big * (1.0 + mu) / (1.0 + mu * mu);
    assert!((r.lambda[0] / c - 1.0).abs() < 1e-8, "{:?}", r.lambda);
    assert!(
        (r.lambda[1] / (mu * c) - 1.0).abs() < 1e-7,
        "{:?}",
        r.lambda
    );
    assert_eq!(r.lambda[2], 0.0);
    // pulling: the apex
    let r = p.project(&[-big, big, big]).unwrap();
    assert_eq!(r.lambda, vec![0.0; 3]);
    assert!(r.on_apex);
}
