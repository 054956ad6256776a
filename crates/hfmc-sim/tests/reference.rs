//! Tests of the polishing reference (`docs/polish-sphere.md` §3, paper eqs. (53)–(55)).

use std::f64::consts::{FRAC_PI_2, PI};

use hfmc_core::constraints::{Constraint, DiscOnSphere, TwistMatrix};
use hfmc_core::spatial::{Motion, axis_angle, skew};
use hfmc_sim::Error;
use hfmc_sim::reference::{
    PAPER_SPIN_RATE, PolishSphereReference, PoseReference, PoseSample, arc_parameter,
    path_parameter,
};
use nalgebra::{Matrix3, Vector3};

fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// Equation (53) literally, with its analytic time derivative `ȧ_d = r ṡ dn/ds`.
fn paper_position(a0: Vector3<f64>, r: f64, t: f64) -> (Vector3<f64>, Vector3<f64>) {
    let (s, sd, _) = path_parameter(t);
    let (n, dn) = if t <= 1.0 {
        (
            Vector3::new(-s.sin(), 0.0, s.cos()),
            Vector3::new(-s.cos(), 0.0, -s.sin()),
        )
    } else if t <= 2.0 {
        let u = s - FRAC_PI_2;
        (
            Vector3::new(-u.cos(), -u.sin(), 0.0),
            Vector3::new(u.sin(), -u.cos(), 0.0),
        )
    } else {
        let u = s - PI;
        (
            Vector3::new(0.0, -u.cos(), u.sin()),
            Vector3::new(0.0, u.sin(), u.cos()),
        )
    };
    (a0 + n * r, dn * (r * sd))
}

/// The spec's `ω_d = (−v2/r, v1/r, ω3)` with `v = Rᵀȧ_d` for a given `R`.
fn spec_omega(rot: &Matrix3<f64>, adot: &Vector3<f64>, r: f64, w3: f64) -> Vector3<f64> {
    let v = rot.transpose() * adot;
    Vector3::new(-v.y / r, v.x / r, w3)
}

/// Times spread over [0, 3], including the ends, the corners and points near them.
fn sample_times() -> Vec<f64> {
    let mut ts: Vec<f64> = (0..=600).map(|k| k as f64 * 0.005).collect();
    ts.extend([
        1e-7,
        0.999_999,
        1.000_001,
        1.999_999,
        2.000_001,
        2.999_999,
        0.123_456_7,
        1.618,
        2.75,
    ]);
    ts
}

/// A difference step at `t` whose five-point stencil does not straddle a breakpoint of the
/// reference (0, 1, 2, 3 s: the jerk jumps there, which would make the difference only
/// first-order accurate); `None` exactly at a breakpoint (covered by the continuity test).
fn fd_step(t: f64) -> Option<f64> {
    let dist = [0.0f64, 1.0, 2.0, 3.0]
        .iter()
        .map(|b| (t - b).abs())
        .fold(f64::INFINITY, f64::min);
    (dist > 0.0).then(|| (dist / 2.01).min(1e-4))
}

/// Five-point central difference of `f` at `t`.
fn d5<T, F>(f: F, t: f64, h: f64) -> T
where
    F: Fn(f64) -> T,
    T: std::ops::Sub<Output = T> + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
{
    let a = f(t - 2.0 * h);
    let b = f(t - h);
    let c = f(t + h);
    let d = f(t + 2.0 * h);
    (a - d + (c - b) * 8.0) * (1.0 / (12.0 * h))
}

fn eval(r: &PolishSphereReference, t: f64) -> PoseSample {
    r.eval(t).unwrap()
}

#[test]
fn position_is_equation_53_on_the_sphere_and_disc_is_tangent() {
    for reference in [
        PolishSphereReference::paper(),
        PolishSphereReference::new(Vector3::new(-0.3, 0.5, 1.0), 0.25, -3.0).unwrap(),
    ] {
        let (a0, r) = (reference.center(), reference.radius());
        for t in sample_times() {
            let p = eval(&reference, t);
            let (a53, _) = paper_position(a0, r, t);
            assert!(
                (p.pose.trans - a53).norm() < 1e-15,
                "t = {t}: a_d differs from (53)"
            );
            assert!(
                ((p.pose.trans - a0).norm() - r).abs() < 1e-15,
                "t = {t}: off the sphere"
            );
            let normal = (p.pose.trans - a0) / r;
            let z = p.pose.rot.column(2).into_owned();
            assert!(
                (z - normal).norm() < 1e-14,
                "t = {t}: z_E is not the outward normal"
            );
            let rt_r = p.pose.rot.transpose() * p.pose.rot;
            assert!((rt_r - Matrix3::identity()).norm() < 1e-14);
            assert!((p.pose.rot.determinant() - 1.0).abs() < 1e-14);
        }
    }
}

#[test]
fn passes_through_the_corners_of_the_spec() {
    let reference = PolishSphereReference::paper();
    let (a0, r) = (reference.center(), reference.radius());
    let expect = [
        (0.0, a0 + Vector3::z() * r),
        (1.0, a0 - Vector3::x() * r),
        (2.0, a0 - Vector3::y() * r),
        (3.0, a0 + Vector3::z() * r),
    ];
    for (t, a) in expect {
        assert!(
            (eval(&reference, t).pose.trans - a).norm() < 1e-15,
            "t = {t}"
        );
    }
    assert_eq!(eval(&reference, 0.0).pose.rot, Matrix3::identity());
    assert_eq!(reference.corner_times(), [1.0, 2.0]);
    assert_eq!(reference.breakpoints(), &[1.0, 2.0]);
    assert_eq!(reference.time_span(), (0.0, 3.0));
    // Around the octant the transport turns by its area π/2 about the normal; the spin
    // has made 30 full turns at t = 3: R_d(3) = Rot_z(π/2).
    let r3 = eval(&reference, 3.0).pose.rot;
    assert!(
        (r3 - axis_angle(&Vector3::z(), FRAC_PI_2)).norm() < 1e-12,
        "{r3}"
    );
}

#[test]
fn closed_form_solves_the_orientation_ode_pointwise() {
    // Ṙ_d (finite differences of the closed form) = R_d ω̂_d with the spec's ω_d.
    let reference = PolishSphereReference::paper();
    let (a0, r, w3) = (
        reference.center(),
        reference.radius(),
        reference.spin_rate(),
    );
    let mut worst: f64 = 0.0;
    for t in sample_times() {
        let Some(h) = fd_step(t) else { continue };
        let rot = eval(&reference, t).pose.rot;
        let rdot = d5(|s| eval(&reference, s).pose.rot, t, h);
        let (_, adot) = paper_position(a0, r, t.clamp(0.0, 3.0));
        let w = spec_omega(&rot, &adot, r, w3);
        let err = (rdot - rot * skew(&w)).norm();
        worst = worst.max(err);
        assert!(err < 1e-7, "t = {t}: |Ṙ − R ω̂| = {err:e}");
    }
    println!("max |Ṙ_d − R_d ω̂_d| (FD) = {worst:e}");
}

/// Right-hand side of (55) with `ω_d` computed from the current `R` (the ODE, not the
/// closed form).
fn ode55(reference: &PolishSphereReference, t: f64, rot: &Matrix3<f64>) -> Matrix3<f64> {
    let (_, adot) = paper_position(reference.center(), reference.radius(), t);
    rot * skew(&spec_omega(
        rot,
        &adot,
        reference.radius(),
        reference.spin_rate(),
    ))
}

#[test]
fn rk4_integration_of_equation_55_matches_the_closed_form() {
    let reference = PolishSphereReference::paper();
    let steps_per_second = 20_000usize;
    let h = 1.0 / steps_per_second as f64;
    let mut rot = Matrix3::identity();
    let mut worst: f64 = 0.0;
    for k in 0..3 * steps_per_second {
        let t = k as f64 * h;
        // keep the stages on one arc: a step ends exactly on a corner
        let k1 = ode55(&reference, t, &rot);
        let k2 = ode55(&reference, t + 0.5 * h, &(rot + k1 * (0.5 * h)));
        let k3 = ode55(&reference, t + 0.5 * h, &(rot + k2 * (0.5 * h)));
        let k4 = ode55(&reference, t + h, &(rot + k3 * h));
        rot += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        if (k + 1) % 100 == 0 {
            let t1 = (k + 1) as f64 * h;
            let err = (rot - eval(&reference, t1).pose.rot).norm();
            worst = worst.max(err);
        }
    }
    println!("RK4 (h = {h:e}) of (55) vs closed form on [0, 3]: max |ΔR| = {worst:e}");
    assert!(worst < 2e-9, "max |ΔR| = {worst:e}");
}

#[test]
fn twist_is_the_body_twist_of_the_pose() {
    for reference in [
        PolishSphereReference::paper(),
        PolishSphereReference::new(Vector3::new(0.2, -0.1, 0.4), 0.7, 5.0).unwrap(),
    ] {
        for t in sample_times() {
            let p = eval(&reference, t);
            // the spec's ω_d = (−v2/r, v1/r, ω3), exactly
            let r = reference.radius();
            let spec = Vector3::new(-p.twist.lin.y / r, p.twist.lin.x / r, reference.spin_rate());
            assert!((p.twist.ang - spec).norm() < 1e-13, "t = {t}");
            let Some(h) = fd_step(t) else { continue };
            let adot = d5(|s| eval(&reference, s).pose.trans, t, h);
            let rdot = d5(|s| eval(&reference, s).pose.rot, t, h);
            let v = p.pose.rot.transpose() * adot;
            let w = vee(&(p.pose.rot.transpose() * rdot));
            assert!(
                (p.twist.lin - v).norm() < 1e-9,
                "t = {t}: v {} vs {}",
                p.twist.lin,
                v
            );
            assert!(
                (p.twist.ang - w).norm() < 1e-7,
                "t = {t}: ω {} vs {}",
                p.twist.ang,
                w
            );
        }
    }
}

#[test]
fn twist_dot_is_the_derivative_of_the_twist() {
    let reference = PolishSphereReference::paper();
    for t in sample_times() {
        let Some(h) = fd_step(t) else { continue };
        let p = eval(&reference, t);
        let fd = d5(|s| eval(&reference, s).twist, t, h);
        let err = (p.twist_dot - fd).to_vector().norm();
        assert!(err < 1e-6, "t = {t}: |V̇ − FD| = {err:e}");
    }
}

#[test]
fn twist_satisfies_the_constraint() {
    let reference = PolishSphereReference::paper();
    let contact = DiscOnSphere::paper();
    let mut eg = TwistMatrix::zeros(3);
    let mut psi = [0.0; 3];
    for t in sample_times() {
        let p = eval(&reference, t);
        contact.jacobian(&p.pose, &mut eg).unwrap();
        let ev = &eg * p.twist.to_vector();
        assert!(ev.norm() < 1e-14, "t = {t}: E_g V_d = {ev}");
        // and so does its derivative (Ė_g = 0): E_g V̇_d = 0
        let ea = &eg * p.twist_dot.to_vector();
        assert!(ea.norm() < 1e-12, "t = {t}: E_g V̇_d = {ea}");
        contact.residual(&p.pose, &mut psi).unwrap();
        assert!(psi.iter().all(|x| x.abs() < 1e-15), "t = {t}: Ψ = {psi:?}");
    }
}

#[test]
fn continuous_at_the_corners_and_at_rest_there() {
    let reference = PolishSphereReference::paper();
    let w3 = reference.spin_rate();
    for tc in [0.0, 1.0, 2.0, 3.0] {
        // a jump would be O(1); over 2δ the spin alone turns R by 2δω3
        let d = 1e-12;
        let (a, b, c) = (
            eval(&reference, tc - d),
            eval(&reference, tc + d),
            eval(&reference, tc),
        );
        assert!((a.pose.trans - b.pose.trans).norm() < 1e-14, "t = {tc}");
        assert!((a.pose.rot - b.pose.rot).norm() < 1e-9, "t = {tc}");
        assert!((a.twist - b.twist).to_vector().norm() < 1e-9, "t = {tc}");
        assert!(
            (a.twist_dot - b.twist_dot).to_vector().norm() < 1e-9,
            "t = {tc}"
        );
        // the contact point is at rest, the disc spins: V = (0, ω3 e3), V̇ = 0
        assert!(c.twist.lin.norm() < 1e-15, "t = {tc}");
        assert!(
            (c.twist.ang - Vector3::new(0.0, 0.0, w3)).norm() < 1e-15,
            "t = {tc}"
        );
        assert!(c.twist_dot.to_vector().norm() < 1e-12, "t = {tc}");
    }
}

#[test]
fn outside_the_span_the_contact_stays_and_the_disc_spins() {
    let reference = PolishSphereReference::paper();
    let w3 = PAPER_SPIN_RATE;
    let end = eval(&reference, 3.0);
    for t in [-1.0, -0.25, -1e-9] {
        let p = eval(&reference, t);
        assert!((p.pose.rot - axis_angle(&Vector3::z(), w3 * t)).norm() < 1e-13);
        assert_eq!(p.pose.trans, eval(&reference, 0.0).pose.trans);
        assert_eq!(
            p.twist,
            Motion::new(Vector3::zeros(), Vector3::new(0.0, 0.0, w3))
        );
        assert_eq!(p.twist_dot, Motion::zero());
    }
    for t in [3.0 + 1e-9, 3.3, 10.0] {
        let p = eval(&reference, t);
        let expect = end.pose.rot * axis_angle(&Vector3::z(), w3 * (t - 3.0));
        assert!((p.pose.rot - expect).norm() < 1e-12, "t = {t}");
        assert_eq!(p.pose.trans, end.pose.trans);
        assert_eq!(
            p.twist,
            Motion::new(Vector3::zeros(), Vector3::new(0.0, 0.0, w3))
        );
        assert_eq!(p.twist_dot, Motion::zero());
    }
    // without spin the pose is constant outside [0, 3]
    let still = PolishSphereReference::new(Vector3::zeros(), 1.0, 0.0).unwrap();
    assert_eq!(eval(&still, -2.0).pose, eval(&still, 0.0).pose);
    assert_eq!(eval(&still, 7.0).pose, eval(&still, 3.0).pose);
}

#[test]
fn path_parameter_matches_the_paper() {
    for k in 0..=300 {
        let t = k as f64 * 0.01;
        let (s, sd, sdd) = path_parameter(t);
        assert!((s - (FRAC_PI_2 * t - 0.25 * (2.0 * PI * t).sin())).abs() < 1e-15);
        let h = 1e-5;
        let fd = (path_parameter(t + h).0 - path_parameter(t - h).0) / (2.0 * h);
        assert!((sd - fd).abs() < 1e-8);
        let fdd = (path_parameter(t + h).1 - path_parameter(t - h).1) / (2.0 * h);
        assert!((sdd - fdd).abs() < 1e-7);
        let i = (t.floor()).min(2.0);
        let (sa, sda, sdda) = arc_parameter(t - i);
        assert!((s - i * FRAC_PI_2 - sa).abs() < 1e-14);
        assert!((sd - sda).abs() < 1e-13 && (sdd - sdda).abs() < 1e-12);
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let reference = PolishSphereReference::paper();
    for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        match reference.eval(t) {
            Err(Error::Core(hfmc_core::Error::NonFiniteInput { what: "t", .. })) => {}
            other => panic!("t = {t}: {other:?}"),
        }
    }
    assert!(matches!(
        PolishSphereReference::new(Vector3::zeros(), -1.0, 1.0),
        Err(Error::Core(hfmc_core::Error::InvalidParameter { .. }))
    ));
    // the trait works through references and boxes
    let boxed: Box<dyn PoseReference> = Box::new(PolishSphereReference::paper());
    assert_eq!(boxed.eval(0.7).unwrap(), reference.eval(0.7).unwrap());
    assert_eq!(boxed.breakpoints(), &[1.0, 2.0]);
}
