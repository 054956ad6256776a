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
