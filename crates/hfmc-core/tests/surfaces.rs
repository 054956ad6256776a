//! The ready-made implicit surfaces (sphere, cylinder, torus): value, gradient and Hessian
//! against finite differences and against their geometry (ψ = 0 and |∇ψ| = 1 on the
//! surface, ψ = t + t²/(2r) along the normal), `PointOnSurface` on them (dΨ/dt = E_g V, Ė_g
//! by finite differences, Ψ = 0 and E_q q̇ = 0 on Σ, the constrained dynamics keeping
//! E_q q̈ + Ė_q q̇ = 0) on the paper arm and the UR5, and their typed errors.

use crate::common;

use common::*;
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::{
    Constraint, Cylinder, ImplicitSurface, PointOnSurface, Sphere, Torus, TwistMatrix,
};
use hfmc_core::spatial::{Motion, Se3, axis_angle, skew};
use hfmc_core::{Data, Error, Model, algorithms};
use nalgebra::{DVector, Matrix3, Vector3};
use rand::Rng;
use rand::rngs::StdRng;

/// Central differences with h = 1e-6 on O(1) functions: truncation ~h² · ψ''' ≈ 1e-12,
/// round-off ~ε/h ≈ 1e-10 times the function's size; 1e-6 leaves room for the curvature
/// terms (1/r up to 1/0.1) without hiding a wrong term (which is O(1)).
const H: f64 = 1e-6;
const FD_TOL: f64 = 1e-6;
/// Identities evaluated in float64 on O(1) numbers.
const TOL: f64 = 1e-12;

fn random_point(r: &mut StdRng, scale: f64) -> Vector3<f64> {
    Vector3::new(
        r.random_range(-scale..scale),
        r.random_range(-scale..scale),
        r.random_range(-scale..scale),
    )
}

/// A unit vector orthogonal to `u`.
fn orthogonal(u: &Vector3<f64>) -> Vector3<f64> {
    let e = if u.x.abs() < 0.6 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    u.cross(&e).normalize()
}

/// A random surface of each kind, and a random point on it with its outward unit normal
/// and its radius of curvature along the normal section used for ψ (sphere: r, cylinder:
/// r, torus: the tube's r).
enum Kind {
    Sphere,
    Cylinder,
    Torus,
}

struct OnSurface {
    surface: Box<dyn ImplicitSurface>,
    constraint: PointOnSurface,
    point: Vector3<f64>,
    normal: Vector3<f64>,
    radius: f64,
    /// How far out along the normal the point keeps its nearest point of the core set
    /// (torus: less than R − r, so the normal line does not reach the axis).
    reach: f64,
}

fn random_on(kind: &Kind, r: &mut StdRng) -> OnSurface {
    let c = random_point(r, 0.5);
    let u = unit(r);
    let w = orthogonal(&u);
    let phi = r.random_range(-3.0..3.0);
    let radial = axis_angle(&u, phi) * w; // unit, orthogonal to u
    match kind {
        Kind::Sphere => {
            let rad = r.random_range(0.1..0.8);
            let n = unit(r);
            OnSurface {
                surface: Box::new(Sphere {
                    center: c,
                    radius: rad,
                }),
                constraint: PointOnSurface::sphere(c, rad).unwrap(),
                point: c + n * rad,
                normal: n,
                radius: rad,
                reach: f64::INFINITY,
            }
        }
        Kind::Cylinder => {
            let rad = r.random_range(0.1..0.8);
            let along = r.random_range(-1.0..1.0);
            // the axis given unnormalised: the constructor normalises it
            let axis = u * r.random_range(0.5..3.0);
            OnSurface {
                surface: Box::new(Cylinder::new(c, axis, rad).unwrap()),
                constraint: PointOnSurface::cylinder(c, axis, rad).unwrap(),
                point: c + u * along + radial * rad,
                normal: radial,
                radius: rad,
                reach: f64::INFINITY,
            }
        }
        Kind::Torus => {
            let major = r.random_range(0.3..0.8);
            let minor = r.random_range(0.05..0.9) * major;
            let theta: f64 = r.random_range(-3.1..3.1);
            let n = radial * theta.cos() + u * theta.sin();
            OnSurface {
                surface: Box::new(Torus::new(c, u * 2.0, major, minor).unwrap()),
                constraint: PointOnSurface::torus(c, u * 2.0, major, minor).unwrap(),
                point: c + radial * major + n * minor,
                normal: n,
                radius: minor,
                reach: 0.5 * (major - minor),
            }
        }
    }
}

const KINDS: [Kind; 3] = [Kind::Sphere, Kind::Cylinder, Kind::Torus];

#[test]
fn on_the_surface_psi_vanishes_with_unit_gradient_along_the_normal() {
    let mut r = rng(31);
    for kind in &KINDS {
        for _ in 0..50 {
            let s = random_on(kind, &mut r);
            let psi = s.surface.value(&s.point).unwrap();
            assert!(psi.abs() < TOL, "ψ = {psi:e} on the surface");
            let g = s.surface.gradient(&s.point).unwrap();
            assert!(
                (g - s.normal).amax() < TOL,
                "∇ψ = {g} vs the normal {}",
                s.normal
            );
            // ψ(a₀ + t n) = t + t²/(2r): ψ is the signed distance to first order
            for t in [-0.5 * s.radius, -1e-3, 1e-3, 0.3, 1.5 * s.radius] {
                let t = t.min(s.reach);
                let v = s.surface.value(&(s.point + s.normal * t)).unwrap();
                let expected = t + t * t / (2.0 * s.radius);
                assert!(
                    (v - expected).abs() < TOL * 10.0,
                    "ψ(a₀ + {t} n) = {v}, expected {expected}"
                );
            }
            // the curvature along the normal section: nᵀ H n = 1/r
            let h = s.surface.hessian(&s.point).unwrap();
            let curvature = s.normal.dot(&(h * s.normal));
            assert!((curvature - 1.0 / s.radius).abs() < TOL / s.radius);
        }
    }
}

#[test]
fn gradient_and_hessian_match_finite_differences() {
    let mut r = rng(32);
    for kind in &KINDS {
        for _ in 0..50 {
            let s = random_on(kind, &mut r);
            // anywhere near the surface, off it too
            let a = s.point + random_point(&mut r, 0.5 * s.radius);
            let g = s.surface.gradient(&a).unwrap();
            let h = s.surface.hessian(&a).unwrap();
            assert!(
                (h - h.transpose()).amax() < TOL / s.radius,
                "H is symmetric"
            );
            for k in 0..3 {
                let e = Vector3::ith(k, H);
                let fd = (s.surface.value(&(a + e)).unwrap() - s.surface.value(&(a - e)).unwrap())
                    / (2.0 * H);
                assert!((fd - g[k]).abs() < FD_TOL, "∂ψ/∂a{k}: {fd} vs {}", g[k]);
                let fd = (s.surface.gradient(&(a + e)).unwrap()
                    - s.surface.gradient(&(a - e)).unwrap())
                    / (2.0 * H);
                assert!(
                    (fd - h.column(k)).amax() < FD_TOL / s.radius,
                    "∂∇ψ/∂a{k}: {fd} vs {}",
                    h.column(k)
                );
            }
        }
    }
}

#[test]
fn explicit_values() {
    // cylinder about z through (1, 0, 0), r = 0.5: distance 2 from the axis
    let c = Cylinder::new(
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 3.0),
        0.5,
    )
    .unwrap();
    let a = Vector3::new(1.0, 2.0, 7.0);
    assert_eq!(c.value(&a).unwrap(), (4.0 - 0.25) / 1.0);
    assert_eq!(c.gradient(&a).unwrap(), Vector3::new(0.0, 4.0, 0.0));
    assert_eq!(
        c.hessian(&a).unwrap(),
        Matrix3::from_diagonal(&Vector3::new(2.0, 2.0, 0.0))
    );
    assert_eq!(c.axis(), Vector3::z());
    // torus about z, R = 2, r = 0.5: (3, 0, 0) is 1 from the core circle
    let t = Torus::new(Vector3::zeros(), Vector3::z(), 2.0, 0.5).unwrap();
    let a = Vector3::new(3.0, 0.0, 0.0);
    assert_eq!(t.value(&a).unwrap(), (1.0 - 0.25) / 1.0);
    assert_eq!(t.gradient(&a).unwrap(), Vector3::new(2.0, 0.0, 0.0));
    // along x: 1/r; along y (the core circle's direction): (1 − R/ρ)/r; along z: 1/r
    let h = t.hessian(&a).unwrap();
    let expected = Matrix3::from_diagonal(&Vector3::new(2.0, (1.0 - 2.0 / 3.0) * 2.0, 2.0));
    assert!((h - expected).amax() < TOL);
    // inside the hole on the axis the value is defined, the derivatives are not
    let centre = Vector3::new(0.0, 0.0, 0.3);
    assert_eq!(t.value(&centre).unwrap(), (4.0 + 0.09 - 0.25) / 1.0);
    assert!(matches!(t.gradient(&centre), Err(Error::Constraint { .. })));
    assert!(matches!(t.hessian(&centre), Err(Error::Constraint { .. })));
    // parameters for logs
    let p = PointOnSurface::torus(Vector3::zeros(), Vector3::z(), 2.0, 0.5).unwrap();
    let params = p.parameters();
    assert_eq!(params[0], ("surface".to_string(), "torus".to_string()));
    assert!(params.contains(&("major".to_string(), "2".to_string())));
    let p = PointOnSurface::cylinder(Vector3::zeros(), Vector3::x(), 0.25).unwrap();
    assert_eq!(p.parameters()[0].1, "cylinder");
    assert_eq!(
        PointOnSurface::sphere(Vector3::zeros(), 1.0)
            .unwrap()
            .parameters()[0]
            .1,
        "sphere"
    );
}

/// `exp` of a body twist as an SE(3) element (closed form).
fn se3_exp(x: &Motion) -> Se3 {
    let w = x.ang;
    let th = w.norm();
    let rot = if th < 1e-12 {
        Matrix3::identity()
    } else {
        axis_angle(&(w / th), th)
    };
    let wx = skew(&w);
    let v = if th < 1e-12 {
        Matrix3::identity() + wx * 0.5
    } else {
        Matrix3::identity()
            + wx * ((1.0 - th.cos()) / (th * th))
            + wx * wx * ((th - th.sin()) / (th * th * th))
    };
    Se3::new(rot, v * x.lin)
}

/// dΨ/dt = E_g V and Ė_g against finite differences along g(t) = g · exp(t V̂), at poses on
/// the surface and off it.
#[test]
fn point_on_surface_geometry_matches_finite_differences() {
    let mut r = rng(33);
    for kind in &KINDS {
        for i in 0..30 {
            let s = random_on(kind, &mut r);
            let c = &s.constraint;
            let off = if i % 2 == 0 { 0.0 } else { 0.2 * s.radius };
            let rot = axis_angle(&unit(&mut r), r.random_range(-3.0..3.0));
            let pose = Se3::new(rot, s.point + s.normal * off);
            let tw = Motion::new(random_point(&mut r, 1.0), random_point(&mut r, 2.0));
            let mut psi = [0.0];
            c.residual(&pose, &mut psi).unwrap();
            assert!((psi[0] - off - off * off / (2.0 * s.radius)).abs() < TOL);
            let (gp, gm) = (
                pose.compose(&se3_exp(&(tw * H))),
                pose.compose(&se3_exp(&(tw * -H))),
            );
            let (mut pp, mut pm) = ([0.0], [0.0]);
            c.residual(&gp, &mut pp).unwrap();
            c.residual(&gm, &mut pm).unwrap();
            let mut e = TwistMatrix::zeros(1);
            c.jacobian(&pose, &mut e).unwrap();
            let ev = (&e * tw.to_vector())[0];
            let fd = (pp[0] - pm[0]) / (2.0 * H);
            assert!((fd - ev).abs() < FD_TOL, "dΨ/dt {fd} vs E_g V {ev}");
            let (mut ep, mut em) = (TwistMatrix::zeros(1), TwistMatrix::zeros(1));
            c.jacobian(&gp, &mut ep).unwrap();
            c.jacobian(&gm, &mut em).unwrap();
            let fd = (ep - em) / (2.0 * H);
            let mut edot = TwistMatrix::zeros(1);
            c.jacobian_dot(&pose, &tw, &mut edot).unwrap();
            assert!(
                (&fd - &edot).amax() < FD_TOL / s.radius,
                "Ė_g {fd} vs {edot}"
            );
        }
    }
}

fn robots() -> Vec<(Model, &'static str)> {
    let mut v = vec![(hfmc_core::robots::paper_arm(), "ee")];
    if let Some(ur5) = example_robot("ur_description/urdf/ur5_robot.urdf") {
        v.push((ur5, "tool0"));
    }
    v
}

/// A cylinder and a torus through the tool origin at `pose`, the tool's z axis as normal.
fn surfaces_through(pose: &Se3, r: &mut StdRng) -> Vec<PointOnSurface> {
    let n = pose.rot.column(2).into_owned();
    let u = orthogonal(&n);
    let (rc, major, minor) = (0.3, 0.5, 0.2);
    // torus: the tool at latitude θ on the tube, n = radial cos θ + axis sin θ
    let theta: f64 = r.random_range(-1.2..1.2);
    let axis = n * theta.sin() + u * theta.cos();
    let radial = (n - axis * theta.sin()) / theta.cos();
    let centre = pose.trans - n * minor - radial * major;
    vec![
        PointOnSurface::cylinder(pose.trans - n * rc, u, rc).unwrap(),
        PointOnSurface::torus(centre, axis, major, minor).unwrap(),
    ]
}

/// On Σ (q̇ in σ_q): Ψ = 0, E_q q̇ = 0, and the constrained dynamics keep the contact,
/// E_q q̈ + Ė_q q̇ = 0, with M q̈ + C q̇ + N = τ + E_qᵀ λ.
#[test]
fn constrained_robot_on_cylinder_and_torus() {
    let mut r = rng(34);
    for (model, frame) in robots() {
        let f = model.frame_id(frame).unwrap();
        let mut d = Data::new(&model);
        for _ in 0..6 {
            let q = random_regular_q(&mut r, &model, frame);
            let pose = algorithms::frame_pose(&model, &mut d, &q, f).unwrap();
            for c in surfaces_through(&pose, &mut r) {
                let mut psi = [0.0];
                c.residual(&pose, &mut psi).unwrap();
                assert!(psi[0].abs() < TOL, "{:?}: Ψ = {:e}", c.parameters(), psi[0]);
                let sys = ConstrainedRobot::with_frame_name(model.clone(), c, frame).unwrap();
                let mut cd = ConstrainedData::new(&sys);
                sys.update_position(&mut cd, &q).unwrap();
                let v = in_null_space(cd.e_q().unwrap(), &random_vec(&mut r, model.dof(), 1.5));
                let tau = random_vec(&mut r, model.dof(), 5.0);
                let (qdd, lam) = sys.forward_dynamics(&mut cd, &q, &v, &tau).unwrap();
                let (qdd, lam) = (qdd.clone(), lam.clone());
                assert!(cd.residual().unwrap().amax() < TOL);
                let vv = DVector::from_column_slice(&v);
                assert!((cd.e_q().unwrap() * &vv).amax() < TOL * 10.0);
                let acc = cd.e_q().unwrap() * &qdd + cd.e_q_dot_qdot().unwrap();
                let scale = qdd.amax().max(1.0) * cd.e_q().unwrap().amax().max(1.0);
                assert!(acc.amax() < 1e-9 * scale, "E_q q̈ + Ė_q q̇ = {acc}");
                let lhs = cd.mass().unwrap() * &qdd + cd.nle().unwrap()
                    - DVector::from_column_slice(&tau)
                    - cd.e_q().unwrap().transpose() * &lam;
                assert!(
                    lhs.amax() < 1e-9 * lam.amax().max(tau.iter().fold(1.0, |m, x| m.max(x.abs())))
                );
                // Ė_q q̇ by a finite difference of E_q q̇ along q(t) = q + t q̇
                let qp: Vec<f64> = q.iter().zip(&v).map(|(a, b)| a + H * b).collect();
                let qm: Vec<f64> = q.iter().zip(&v).map(|(a, b)| a - H * b).collect();
                sys.update_position(&mut cd, &qp).unwrap();
                let ep = cd.e_q().unwrap() * &vv;
                sys.update_position(&mut cd, &qm).unwrap();
                let em = cd.e_q().unwrap() * &vv;
                sys.update(&mut cd, &q, &v, false).unwrap();
                let fd = (ep - em) / (2.0 * H);
                assert!(
                    (&fd - cd.e_q_dot_qdot().unwrap()).amax() < FD_TOL * 10.0,
                    "Ė_q q̇"
                );
            }
        }
    }
}

#[test]
fn bad_parameters_are_typed_errors() {
    let z = Vector3::z();
    let o = Vector3::zeros();
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    let invalid = |e: Error, word: &str| match e {
        Error::InvalidParameter { what, .. } => assert!(what.contains(word), "{what}"),
        other => panic!("expected InvalidParameter about {word}, got {other:?}"),
    };
    invalid(Cylinder::new(o, o, 1.0).unwrap_err(), "axis");
    invalid(Cylinder::new(o, z * 1e-13, 1.0).unwrap_err(), "axis");
    invalid(Cylinder::new(nan, z, 1.0).unwrap_err(), "point");
    invalid(Cylinder::new(o, nan, 1.0).unwrap_err(), "axis");
    for rad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        invalid(Cylinder::new(o, z, rad).unwrap_err(), "radius");
        invalid(PointOnSurface::cylinder(o, z, rad).unwrap_err(), "radius");
    }
    invalid(Torus::new(o, o, 1.0, 0.5).unwrap_err(), "axis");
    invalid(Torus::new(nan, z, 1.0, 0.5).unwrap_err(), "center");
    invalid(Torus::new(o, z, 0.0, 0.5).unwrap_err(), "major");
    invalid(Torus::new(o, z, f64::NAN, 0.5).unwrap_err(), "major");
    invalid(Torus::new(o, z, 1.0, -0.5).unwrap_err(), "minor");
    invalid(Torus::new(o, z, 1.0, 1.0).unwrap_err(), "minor");
    invalid(Torus::new(o, z, 1.0, 2.0).unwrap_err(), "minor");
    invalid(PointOnSurface::torus(o, z, 1.0, 1.5).unwrap_err(), "minor");
    assert!(Torus::new(o, z, 1.0, 0.999).is_ok());
}
