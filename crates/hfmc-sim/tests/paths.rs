//! Paths (`hfmc_sim::paths`): every path stays on its constraint manifold (Ψ(g_d) = 0 to
//! 1e-12), and its V_d and V̇_d are the derivatives of g_d (central differences).

use crate::common;

use std::sync::Arc;

use hfmc_core::constraints::{Constraint, DiscOnPlane, DiscOnSphere};
use hfmc_core::spatial::{Motion, Se3};
use hfmc_sim::ik::se3_log;
use hfmc_sim::paths::{
    GreatCircles, Path, PoseReference, RasterOptions, TaskConstraint, WaypointOptions, custom,
    great_circles, raster, waypoints,
};
use hfmc_sim::reference::PolishSphereReference;
use nalgebra::{Matrix3, Vector3};

use common::surfaces::{Cylinder, Torus};

/// Checks Ψ(g_d) ≈ 0, the twist against differences of the pose and V̇ against
/// differences of V at `samples` times on [0, duration] (breakpoints avoided by the
/// difference step).
fn check_path(name: &str, c: &TaskConstraint, p: &dyn Path, samples: usize, psi_tol: f64) {
    let m = c.dim();
    let mut psi = vec![0.0; m];
    let dur = p.duration();
    assert!(dur > 0.0);
    // the difference steps: 1e-5 s for the twist (error O(h²)·|V⃛| ≈ 1e-10), 1e-5 s for V̇
    let h = 1e-5;
    let mut worst_v: f64 = 0.0;
    let mut worst_vd: f64 = 0.0;
    for k in 0..=samples {
        let t = dur * k as f64 / samples as f64;
        let s = p.eval(t).unwrap();
        // on the manifold and orthonormal
        c.constraint().residual(&s.pose, &mut psi).unwrap();
        let r = psi.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        assert!(r <= psi_tol, "{name}: |Ψ(g_d({t}))| = {r:e}");
        let o = (s.pose.rot.transpose() * s.pose.rot - Matrix3::identity()).amax();
        assert!(o < 1e-14, "{name}: R_d not orthonormal at {t}: {o:e}");
        if t - h < 0.0 || t + h > dur || p.breakpoints().iter().any(|&b| (b - t).abs() < 2.0 * h) {
            continue;
        }
        let gp = p.eval(t + h).unwrap();
        let gm = p.eval(t - h).unwrap();
        let fd = (se3_log(&s.pose.inverse().compose(&gp.pose)).to_vector()
            - se3_log(&s.pose.inverse().compose(&gm.pose)).to_vector())
            / (2.0 * h);
        let scale = 1.0 + s.twist.to_vector().amax();
        worst_v = worst_v.max((fd - s.twist.to_vector()).amax() / scale);
        let fdd = (gp.twist.to_vector() - gm.twist.to_vector()) / (2.0 * h);
        let scale = 1.0 + s.twist_dot.to_vector().amax() + s.twist.to_vector().amax();
        worst_vd = worst_vd.max((fdd - s.twist_dot.to_vector()).amax() / scale);
    }
    // relative tolerances: the central differences' truncation O(h²) plus rounding ε/h
    assert!(
        worst_v < 1e-7,
        "{name}: V_d vs differences of g_d: {worst_v:e}"
    );
    assert!(
        worst_vd < 1e-7,
        "{name}: V̇_d vs differences of V_d: {worst_vd:e}"
    );
}

fn plane() -> TaskConstraint {
    TaskConstraint::disc_on_plane(
        DiscOnPlane::new(
            Vector3::new(0.4, 0.0, 0.1),
            Vector3::new(0.1, -0.2, 1.0),
            0.03,
        )
        .unwrap(),
    )
}

fn sphere() -> TaskConstraint {
    TaskConstraint::disc_on_sphere(DiscOnSphere::paper())
}

#[test]
fn waypoints_on_a_plane() {
    let c = plane();
    let pts = [
        Vector3::new(0.3, -0.1, 0.5),
        Vector3::new(0.5, 0.1, 0.0),
        Vector3::new(0.45, 0.2, 0.3),
    ];
    let opts = WaypointOptions {
        spin_rate: 3.0,
        dwell: 0.2,
        ..WaypointOptions::default()
    };
    let p = waypoints(&c, &pts, &opts).unwrap();
    check_path("plane waypoints", &c, &p, 400, 1e-12);
    // rests at the waypoints: the contact point stops there
    for &b in p.breakpoints() {
        let s = p.eval(b).unwrap();
        assert!(s.twist.lin.norm() < 1e-12, "moving at the breakpoint {b}");
    }
    // the peak speed is the one asked for
    let (t0, d0) = p.segment_times()[0];
    let s = p.eval(t0 + 0.5 * d0).unwrap();
    assert!((s.twist.lin.norm() - 0.05).abs() < 1e-12);
}

#[test]
fn waypoints_on_a_sphere_are_great_circle_arcs() {
    let c = sphere();
    let a0 = Vector3::new(1.0, 0.0, 0.2);
    let pts = [
        a0 + Vector3::new(0.0, 0.1, 1.0),
        a0 + Vector3::new(-0.5, 0.2, 0.7),
        a0 + Vector3::new(-0.6, -0.4, 0.3),
    ];
    let p = waypoints(&c, &pts, &WaypointOptions::default()).unwrap();
    check_path("sphere waypoints", &c, &p, 400, 1e-12);
    // the contact stays in the plane of the arc's end points and the centre
    let q = p.points();
    let k = (q[0] - a0).cross(&(q[1] - a0)).normalize();
    let (t0, d0) = p.segment_times()[0];
    for i in 0..10 {
        let s = p.eval(t0 + d0 * i as f64 / 10.0).unwrap();
        assert!(k.dot(&(s.pose.trans - a0)).abs() < 1e-14);
    }
}

#[test]
fn waypoints_on_implicit_surfaces_are_projected_chords() {
    let cyl = TaskConstraint::point_on_surface(Arc::new(Cylinder {
        center: Vector3::new(0.5, 0.0, 0.0),
        axis: Vector3::z(),
        radius: 0.15,
    }));
    let pts = [
        Vector3::new(0.35, 0.0, 0.3),
        Vector3::new(0.45, -0.14, 0.4),
        Vector3::new(0.6, -0.1, 0.25),
    ];
    let opts = WaypointOptions {
        heading: Vector3::z(),
        ..Default::default()
    };
    let p = waypoints(&cyl, &pts, &opts).unwrap();
    check_path("cylinder waypoints", &cyl, &p, 400, 1e-12);
    let torus = TaskConstraint::point_on_surface(Arc::new(Torus {
        center: Vector3::zeros(),
        big: 0.3,
        small: 0.1,
    }));
    let pts = [
        Vector3::new(0.4, 0.0, 0.0),
        Vector3::new(0.3, 0.2, 0.05),
        Vector3::new(0.1, 0.35, 0.06),
    ];
    let p = waypoints(
        &torus,
        &pts,
        &WaypointOptions {
            spin_rate: -1.0,
            heading: Vector3::z(),
            ..Default::default()
        },
    )
    .unwrap();
    check_path("torus waypoints", &torus, &p, 400, 1e-12);
}

#[test]
fn raster_on_a_plane() {
    let c = plane();
    let pattern = RasterOptions {
        corner: Vector3::new(0.3, -0.1, 0.2),
        along: Vector3::x(),
        across: Vector3::y(),
        length: 0.2,
        width: 0.1,
        spacing: 0.025,
    };
    let p = raster(&c, &pattern, &WaypointOptions::default()).unwrap();
    assert_eq!(p.points().len(), 10);
    check_path("raster", &c, &p, 1000, 1e-12);
    // strokes are `length` long and `spacing` apart
    let q = p.points();
    assert!(((q[1] - q[0]).norm() - 0.2).abs() < 1e-12);
    assert!(((q[2] - q[1]).norm() - 0.025).abs() < 1e-12);
    // a raster on a sphere is refused
    assert!(raster(&sphere(), &pattern, &WaypointOptions::default()).is_err());
}

#[test]
fn great_circles_reproduce_the_paper_reference() {
    let g = GreatCircles::paper();
    let p = PolishSphereReference::paper();
    assert_eq!(g.duration(), 3.0);
    assert_eq!(g.breakpoints(), p.breakpoints());
    for k in 0..=3000 {
        let t = k as f64 * 1e-3;
        let (a, b) = (g.eval(t).unwrap(), p.eval(t).unwrap());
        assert!((a.pose.rot - b.pose.rot).amax() < 1e-13, "R at {t}");
        assert!((a.pose.trans - b.pose.trans).amax() < 1e-15, "a at {t}");
        assert!(
            (a.twist.to_vector() - b.twist.to_vector()).amax() < 1e-12,
            "V at {t}"
        );
        assert!(
            (a.twist_dot.to_vector() - b.twist_dot.to_vector()).amax() < 1e-9,
            "V̇ at {t}"
        );
    }
    check_path("paper great circles", &sphere(), &g, 600, 1e-12);
    // and another set of arcs
    let c = sphere();
    let a0 = Vector3::new(1.0, 0.0, 0.2);
    let g = great_circles(
        &c,
        &[
            a0 + Vector3::new(0.3, 0.0, 0.3),
            a0 + Vector3::new(0.0, 0.4, 0.1),
            a0 - Vector3::x(),
        ],
        &[1.5, 0.8],
        2.0,
        None,
    )
    .unwrap();
    check_path("great circles", &c, &g, 600, 1e-12);
}

#[test]
fn custom_paths_evaluate_the_function() {
    let f = Arc::new(|t: f64| {
        Ok(hfmc_sim::paths::PoseSample {
            pose: Se3::new(Matrix3::identity(), Vector3::new(t, 0.0, 0.0)),
            twist: Motion::new(Vector3::x(), Vector3::zeros()),
            twist_dot: Motion::zero(),
        })
    });
    let p = custom(f, 2.0, &[1.0]).unwrap();
    assert_eq!(p.duration(), 2.0);
    assert_eq!(p.breakpoints(), &[1.0]);
    assert_eq!(p.eval(0.5).unwrap().pose.trans.x, 0.5);
    assert!(
        custom(
            Arc::new(|_| Err(hfmc_sim::Error::Path { reason: "x".into() })),
            1.0,
            &[2.0]
        )
        .is_err()
    );
}

#[test]
fn bad_waypoints_are_typed_errors() {
    let c = plane();
    let p = Vector3::new(0.3, 0.0, 0.0);
    assert!(matches!(
        waypoints(&c, &[p], &WaypointOptions::default()),
        Err(hfmc_sim::Error::Path { .. })
    ));
    assert!(matches!(
        waypoints(&c, &[p, p], &WaypointOptions::default()),
        Err(hfmc_sim::Error::Path { .. })
    ));
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    assert!(waypoints(&c, &[p, nan], &WaypointOptions::default()).is_err());
    // a heading along the normal cannot be projected on the tangent plane
    let opts = WaypointOptions {
        heading: Vector3::new(0.1, -0.2, 1.0),
        ..Default::default()
    };
    assert!(matches!(
        waypoints(&c, &[p, p + Vector3::x() * 0.1], &opts),
        Err(hfmc_sim::Error::Path { .. })
    ));
    let a0 = Vector3::new(1.0, 0.0, 0.2);
    assert!(
        waypoints(
            &sphere(),
            &[a0 + Vector3::z(), a0 - Vector3::z()],
            &WaypointOptions::default()
        )
        .is_err()
    );
    let bad = WaypointOptions {
        speed: 0.0,
        ..Default::default()
    };
    assert!(waypoints(&c, &[p, p + Vector3::x()], &bad).is_err());
}
