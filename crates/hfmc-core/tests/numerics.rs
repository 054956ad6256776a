//! Numbers that must not come back silently (issue 7): scale-invariant cone margins,
//! non-finite results from finite inputs, singular configurations and stale constrained data.

use hfmc_core::cone::{WrenchCone, cone_margin, project_exact};
use hfmc_core::constraints::{Constraint, DiscOnPlane, DiscOnSphere, PointOnSurface};
use nalgebra::Vector3;

// ---------------------------------------------------------------------------------------
// cone_margin at tiny and huge scales
// ---------------------------------------------------------------------------------------

/// Every cone hfmc ships: the three `WrenchCone` constructors and the cones of the three
/// shipped constraints (paper disc on sphere, disc on plane, point on surface).
fn shipped_cones() -> Vec<(String, WrenchCone)> {
    let mut cones = vec![
        (
            "point_on_surface".to_string(),
            WrenchCone::point_on_surface(),
        ),
        (
            "disc_on_sphere(0.050063)".to_string(),
            WrenchCone::disc_on_sphere(0.050063).unwrap(),
        ),
        (
            "disc_on_plane(0.03)".to_string(),
            WrenchCone::disc_on_plane(0.03).unwrap(),
        ),
        (
            "disc_on_sphere(7.5)".to_string(),
            WrenchCone::disc_on_sphere(7.5).unwrap(),
        ),
    ];
    let sphere = DiscOnSphere::paper();
    cones.push(("DiscOnSphere::paper".into(), sphere.cone().clone()));
    let plane = DiscOnPlane::new(Vector3::zeros(), Vector3::z(), 0.02).unwrap();
    cones.push(("DiscOnPlane".into(), plane.cone().clone()));
    let point = PointOnSurface::sphere(Vector3::new(1.0, 0.0, 0.2), 0.4).unwrap();
    cones.push(("PointOnSurface::sphere".into(), point.cone().clone()));
    cones
}

/// The analytic margin of a product of the shipped blocks, at unit scale: for a second-order
/// block `(μ a − ‖t‖)/√(1 + μ²)`, for a non-negative row the row itself.
fn analytic_margin(cone: &WrenchCone, x: &[f64]) -> f64 {
    use hfmc_core::cone::ConeBlock;
    let mut m = f64::INFINITY;
    for b in cone.blocks() {
        let mb = match b {
            ConeBlock::Free { .. } => f64::INFINITY,
            ConeBlock::NonNegative { row } => x[*row],
            ConeBlock::SecondOrder {
                axis,
                tangential,
                slope,
            } => {
                // unit-scale entries: the plain formula does not under- or overflow here
                let t = tangential.iter().map(|&r| x[r] * x[r]).sum::<f64>().sqrt();
                (slope * x[*axis] - t) / (1.0 + slope * slope).sqrt()
            }
        };
        m = m.min(mb);
    }
    m
}

/// `2^k` for `-1074 ≤ k ≤ 1023`, exactly (`powi` underflows to 0 below `2^-1023`).
fn pow2(k: i32) -> f64 {
    if k >= -1022 {
        f64::from_bits(((k + 1023) as u64) << 52)
    } else {
        f64::from_bits(1u64 << (k + 1074))
    }
}

/// Unit-scale test points (dyadic entries, so that a power-of-two scaling is exact even into
/// the subnormals): outside by friction (the issue's `[1, 1, 0]`), inside, pulling, and
/// inside the polar cone; for m = 1 the first entry alone.
const POINTS: [[f64; 3]; 6] = [
    [1.0, 1.0, 0.0],
    [1.0, 0.0078125, 0.00390625],
    [-1.0, 0.0, 0.0],
    [-0.5, 0.25, 0.5],
    [0.5, 0.25, 0.5],
    [1.0, 0.0, 0.0],
];

#[test]
fn cone_margin_is_scale_invariant_for_every_shipped_cone() {
    // the case first: a force outside the paper's cone, at 1e-200 N
    let paper = WrenchCone::disc_on_sphere(0.050063).unwrap();
    let m = cone_margin(&paper, &[1e-200, 1e-200, 0.0]).unwrap();
    assert!(
        m < 0.0,
        "[1e-200, 1e-200, 0] is outside the cone, margin {m:e}"
    );
    assert!(!paper.contains(&[1e-200, 1e-200, 0.0]));

    // exact powers of two (2^-1040 and 2^-1074 are subnormal), then decimal scales
    let pow2 = [
        pow2(-700),
        pow2(-1000),
        pow2(-1040),
        f64::from_bits(1), // 2^-1074, the smallest subnormal
        pow2(700),
        pow2(1000),
    ];
    let decimal = [1e-200, 1e-300, 1e-310, 1e200, 1e300];
    for (name, cone) in shipped_cones() {
        let m = cone.dim();
        for x in POINTS {
            let x = &x[..m];
            let unit = analytic_margin(&cone, x);
            for &c in pow2.iter().chain(&decimal) {
                let lam: Vec<f64> = x.iter().map(|v| v * c).collect();
                if lam.iter().zip(x).any(|(l, v)| *l == 0.0 && *v != 0.0) {
                    // the input itself underflowed (0.5 · 2^-1074): not this point's scale
                    continue;
                }
                let got = cone_margin(&cone, &lam).unwrap();
                // the sign (inside or outside) must not depend on the scale
                assert_eq!(
                    got >= 0.0,
                    unit >= 0.0,
                    "{name}: λ = {lam:?}: margin {got:e}, at unit scale {unit:e}"
                );
                assert_eq!(cone.contains(&lam), unit >= 0.0, "{name}: λ = {lam:?}");
                let exact_scale = pow2.contains(&c);
                let expected = c * unit;
                if c == f64::from_bits(1) {
                    // the margin itself is below the smallest subnormal: only its sign is
                    // representable, and it must be right (checked above, and not zero)
                    assert!(got != 0.0 || unit == 0.0, "{name}: λ = {lam:?}: {got:e}");
                    continue;
                }
                // tolerance: at unit scale the formula is accurate to a few ulps (1e-15
                // relative); a decimal scaling rounds each input entry by half an ulp
                // (1e-16 relative, amplified by ‖λ‖/|margin| ≤ 4 for these points), and in
                // the subnormals the representable precision itself drops (1e-310 keeps
                // ~44 bits: 1e-13 relative) — plus two subnormal ulps of absolute rounding
                let rel = if exact_scale && c.is_normal() {
                    4e-16
                } else if c.is_normal() && c > 1e-300 {
                    2e-15
                } else {
                    1e-12
                };
                let tol = rel * expected.abs() + 2.0 * f64::from_bits(1);
                assert!(
                    (got - expected).abs() <= tol,
                    "{name}: scale {c:e}, x = {x:?}: margin {got:e}, analytic {expected:e}"
                );
            }
        }
    }
}

#[test]
fn closed_form_projection_is_scale_equivariant() {
    // Π(cλ) = cΠ(λ): at 1e-200 the friction-violating point must move as it does at 1
    for (name, cone) in shipped_cones() {
        let m = cone.dim();
        for x in POINTS {
            let x = &x[..m];
            let mut unit = vec![0.0; m];
            let r1 = project_exact(&cone, x, &mut unit).unwrap();
            for c in [1e-200, 1e-300, pow2(-1040), 1e200, 1e300] {
                let lam: Vec<f64> = x.iter().map(|v| v * c).collect();
                let mut out = vec![0.0; m];
                let r = project_exact(&cone, &lam, &mut out).unwrap();
                assert_eq!(r.moved, r1.moved, "{name}: scale {c:e}, x = {x:?}");
                assert_eq!(r.on_apex, r1.on_apex, "{name}: scale {c:e}, x = {x:?}");
                // tolerance as in the margin test: rounding of the scaled inputs, and the
                // reduced precision of subnormal results
                let rel = if c.is_normal() && c > 1e-300 {
                    2e-15
                } else {
                    1e-11
                };
                for (o, u) in out.iter().zip(&unit) {
                    let e = u * c;
                    assert!(
                        (o - e).abs() <= rel * e.abs() + 2.0 * f64::from_bits(1),
                        "{name}: scale {c:e}, x = {x:?}: {out:?} vs {unit:?}·c"
                    );
                }
                let d = r1.distance * c;
                assert!(
                    (r.distance - d).abs() <= rel * d + 2.0 * f64::from_bits(1),
                    "{name}: scale {c:e}: distance {} vs {d:e}",
                    r.distance
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// non-finite results from finite inputs
// ---------------------------------------------------------------------------------------

use hfmc_core::constrained::{ConditioningLimits, ConstrainedData, ConstrainedRobot};
use hfmc_core::{Data, Error, algorithms, robots::paper_arm};

/// `(input, output)` named by a `NonFiniteResult`, or a panic naming what came back instead.
fn overflow_names<T: std::fmt::Debug>(r: hfmc_core::Result<T>) -> (&'static str, &'static str) {
    match r {
        Err(Error::NonFiniteResult { input, output, .. }) => (input, output),
        other => panic!("expected NonFiniteResult, got {other:?}"),
    }
}

#[test]
fn huge_finite_inputs_give_a_typed_error_naming_the_input() {
    let model = paper_arm();
    let mut data = Data::new(&model);
    let q = [0.3, -0.4, 0.5, 0.2, -0.1, 0.7];
    let zero = [0.0; 6];
    let big_v = [1e200; 6];
    // the cases: v = 1e200 in rnea (v² overflows), τ = 1e308 in forward dynamics
    let r = algorithms::rnea(&model, &mut data, &q, &big_v, &zero).cloned();
    assert_eq!(overflow_names(r), ("v", "tau"));
    let tau = [1e308; 6];
    let r = algorithms::forward_dynamics(&model, &mut data, &q, &zero, &tau).cloned();
    assert_eq!(overflow_names(r).0, "tau");
    // a huge acceleration, not the (larger but bounded-effect) velocity, in rnea
    let r = algorithms::rnea(&model, &mut data, &q, &[1e100; 6], &[1e308; 6]).cloned();
    assert_eq!(overflow_names(r).0, "a");
    let r = algorithms::nonlinear_effects(&model, &mut data, &q, &big_v).cloned();
    assert_eq!(overflow_names(r), ("v", "nle"));
    let r = algorithms::coriolis_matrix(&model, &mut data, &q, &[1e308; 6]).cloned();
    assert_eq!(overflow_names(r), ("v", "C"));
    let ee = model.frame_id("ee").unwrap();
    let r = algorithms::frame_jdot_qdot(&model, &mut data, &q, &big_v, ee);
    assert_eq!(overflow_names(r).0, "v");
    let r = algorithms::frame_velocity(&model, &mut data, &q, &[1e308; 6], ee);
    assert_eq!(overflow_names(r).0, "v");
    // ordinary inputs still work, and the error message names the input
    assert!(algorithms::rnea(&model, &mut data, &q, &[1.0; 6], &zero).is_ok());
    let e = algorithms::rnea(&model, &mut data, &q, &big_v, &zero).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("rnea") && msg.contains("v[") && msg.contains("1e200"),
        "{msg}"
    );
}

fn paper_point_on_sphere() -> ConstrainedRobot<PointOnSurface> {
    let c = PointOnSurface::sphere(Vector3::new(1.0, 0.0, 0.2), 0.4).unwrap();
    ConstrainedRobot::with_frame_name(paper_arm(), c, "ee").unwrap()
}

#[test]
fn constrained_dynamics_with_huge_velocity_is_a_typed_error() {
    let sys = ConstrainedRobot::with_frame_name(paper_arm(), DiscOnSphere::paper(), "ee").unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let q = [0.3, -0.4, 0.5, 0.2, -0.1, 0.7];
    let r = sys.forward_dynamics(&mut cd, &q, &[1e200; 6], &[0.0; 6]);
    assert_eq!(
        overflow_names(r.map(|(a, b)| (a.clone(), b.clone()))).0,
        "v"
    );
    // nothing velocity-level reads as current after the failure
    assert!(matches!(cd.nle(), Err(Error::StaleData { .. })));
    assert!(matches!(cd.lambda(), Err(Error::StaleData { .. })));
    // τ = 1e308 at a regular state: the contact force overflows, named "tau"
    let r = sys.forward_dynamics(&mut cd, &q, &[0.0; 6], &[1e308; 6]);
    assert_eq!(
        overflow_names(r.map(|(a, b)| (a.clone(), b.clone()))).0,
        "tau"
    );
    // and a normal state still works with the same workspace
    let (qdd, lam) = sys
        .forward_dynamics(&mut cd, &q, &[0.1; 6], &[1.0; 6])
        .unwrap();
    assert!(qdd.iter().chain(lam.iter()).all(|v| v.is_finite()));
}

// ---------------------------------------------------------------------------------------
// singular configurations
// ---------------------------------------------------------------------------------------

#[test]
fn near_singular_configuration_is_refused_with_its_condition() {
    let sys = paper_point_on_sphere();
    let mut cd = ConstrainedData::new(&sys);
    let mut q = [0.0; 6];
    q[2] = 1e-7;
    // was λ = −1.85e8 N, returned silently
    let e = sys
        .forward_dynamics(&mut cd, &q, &[0.0; 6], &[0.0; 6])
        .map(|(a, b)| (a.clone(), b.clone()))
        .unwrap_err();
    let Error::SingularConfiguration {
        what,
        condition,
        limit,
    } = e
    else {
        panic!("expected SingularConfiguration, got {e:?}");
    };
    assert_eq!(what, "E_q relative to ‖E_g‖‖J‖");
    assert_eq!(limit, ConditioningLimits::default().rank);
    // ‖E_g‖_F ‖J‖_F / |E_q| = 0.591 · 3.105 / 2.157e-7 (measured: 8.5e6)
    assert!(
        (condition / 8.507e6 - 1.0).abs() < 1e-3,
        "condition {condition:e}"
    );
    // q = 0 exactly: E_q = 0 to round-off, the same error (was an InvalidParameter)
    let e = sys.update_position(&mut cd, &[0.0; 6]).unwrap_err();
    assert!(matches!(e, Error::SingularConfiguration { .. }), "{e:?}");
    // raising the limit gives the (huge but exact-model) force back: the limit decides
    let loose = paper_point_on_sphere()
        .with_limits(ConditioningLimits {
            rank: 1e8,
            ..ConditioningLimits::default()
        })
        .unwrap();
    let mut cd2 = ConstrainedData::new(&loose);
    let (_, lam) = loose
        .forward_dynamics(&mut cd2, &q, &[0.0; 6], &[0.0; 6])
        .unwrap();
    assert!(lam[0] < -1e8, "λ = {lam}");
    // a regular configuration nearby passes with the defaults
    q[2] = 0.1;
    sys.forward_dynamics(&mut cd, &q, &[0.0; 6], &[0.0; 6])
        .unwrap();
}

#[test]
fn each_conditioning_limit_can_trip_and_bad_limits_are_refused() {
    let q = [0.3, -0.4, 0.5, 0.2, -0.1, 0.7];
    for (limits, what) in [
        (
            ConditioningLimits {
                mass: 10.0,
                ..ConditioningLimits::default()
            },
            "M",
        ),
        (
            ConditioningLimits {
                constraint: 1.0,
                ..ConditioningLimits::default()
            },
            "E_q M⁻¹ E_qᵀ",
        ),
        (
            ConditioningLimits {
                rank: 1.0,
                ..ConditioningLimits::default()
            },
            "E_q relative to ‖E_g‖‖J‖",
        ),
    ] {
        let sys = ConstrainedRobot::with_frame_name(paper_arm(), DiscOnSphere::paper(), "ee")
            .unwrap()
            .with_limits(limits)
            .unwrap();
        let mut cd = ConstrainedData::new(&sys);
        match sys.update_position(&mut cd, &q) {
            Err(Error::SingularConfiguration {
                what: w,
                condition,
                limit,
            }) => {
                assert_eq!(w, what);
                assert!(condition > limit && condition.is_finite());
            }
            other => panic!("{what}: expected SingularConfiguration, got {other:?}"),
        }
    }
    for bad in [0.5, f64::NAN, -1.0] {
        let r = ConstrainedRobot::with_frame_name(paper_arm(), DiscOnSphere::paper(), "ee")
            .unwrap()
            .with_limits(ConditioningLimits {
                mass: bad,
                ..ConditioningLimits::default()
            });
        assert!(matches!(r, Err(Error::InvalidOption { .. })), "{bad}");
    }
}

// ---------------------------------------------------------------------------------------
// stale constrained data
// ---------------------------------------------------------------------------------------

#[test]
fn reads_after_a_failed_or_missing_update_are_errors() {
    let sys = paper_point_on_sphere();
    let mut cd = ConstrainedData::new(&sys);
    // nothing computed yet
    assert!(matches!(
        cd.mass(),
        Err(Error::StaleData { what: "mass", .. })
    ));
    assert!(matches!(cd.lambda(), Err(Error::StaleData { .. })));
    // a good update, then one that fails at the singular q = 0: the old M must not read
    // as the M of q = 0
    let mut q = [0.0; 6];
    q[2] = 0.1;
    sys.update(&mut cd, &q, &[0.1; 6], false).unwrap();
    assert!(cd.mass().is_ok() && cd.nle().is_ok());
    assert!(sys.update(&mut cd, &[0.0; 6], &[0.1; 6], false).is_err());
    for r in [cd.mass(), cd.e_q(), cd.m_lambda(), cd.minv_eqt()] {
        assert!(matches!(r, Err(Error::StaleData { .. })), "{r:?}");
    }
    assert!(matches!(cd.gravity(), Err(Error::StaleData { .. })));
    assert!(matches!(cd.pose(), Err(Error::StaleData { .. })));
    assert!(matches!(cd.nle(), Err(Error::StaleData { .. })));
    assert!(matches!(
        sys.dynamics(&mut cd, &[0.0; 6]),
        Err(Error::StaleData { .. })
    ));
    // a position-only update: position quantities (N among them: CRBA forms it) yes,
    // velocity quantities no
    sys.update_position(&mut cd, &q).unwrap();
    assert!(cd.mass().is_ok() && cd.e_q().is_ok() && cd.gravity().is_ok());
    for r in [cd.nle(), cd.e_q_dot_qdot(), cd.qd()] {
        assert!(
            matches!(
                r,
                Err(Error::StaleData {
                    needs: "the velocity update",
                    ..
                })
            ),
            "{r:?}"
        );
    }
    assert!(matches!(cd.twist(), Err(Error::StaleData { .. })));
    // a velocity update without full = true: no C, J̇, Ė_q
    sys.update_velocity(&mut cd, &[0.1; 6], false).unwrap();
    assert!(cd.nle().is_ok());
    assert!(matches!(cd.coriolis(), Err(Error::StaleData { .. })));
    // λ and q̈ only after dynamics, and not after the next position update
    sys.dynamics(&mut cd, &[0.0; 6]).unwrap();
    assert!(cd.lambda().is_ok() && cd.qdd().is_ok());
    sys.update_position(&mut cd, &q).unwrap();
    assert!(matches!(cd.lambda(), Err(Error::StaleData { .. })));
    // the scratch workspace invalidates everything
    sys.update(&mut cd, &q, &[0.1; 6], true).unwrap();
    assert!(cd.coriolis().is_ok());
    let _ = cd.scratch_data();
    assert!(matches!(cd.mass(), Err(Error::StaleData { .. })));
}
