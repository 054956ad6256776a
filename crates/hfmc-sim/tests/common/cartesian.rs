//! The 3-DOF Cartesian robot (prismatic x, y, z) with its tool point on the plane z = 0,
//! shared by the plant tests (the analytic lift-off of issue 9, the plant's log).
#![allow(dead_code)] // each test binary uses some of them

use std::sync::Arc;

use hfmc_core::constraints::ImplicitSurface;
use hfmc_core::urdf::{UrdfOptions, from_urdf_str};
use hfmc_sim::paths::{TaskConstraint, WaypointOptions, waypoints};
use hfmc_sim::task::{Task, TaskWrench};
use nalgebra::{Matrix3, Vector3, Vector6};

/// `models/cartesian_xyz.urdf`: carriages of 3 kg and 2 kg, a 1.5 kg tool (the mass `m_z`
/// of the closed form).
pub const URDF: &str = include_str!("../../../../models/cartesian_xyz.urdf");

/// The plane z = 0, ψ = z (outside: above).
pub struct Floor;

impl ImplicitSurface for Floor {
    fn value(&self, a: &Vector3<f64>) -> hfmc_core::Result<f64> {
        Ok(a.z)
    }
    fn gradient(&self, _: &Vector3<f64>) -> hfmc_core::Result<Vector3<f64>> {
        Ok(Vector3::z())
    }
    fn hessian(&self, _: &Vector3<f64>) -> hfmc_core::Result<Matrix3<f64>> {
        Ok(Matrix3::zeros())
    }
}

/// The Cartesian robot on the floor, sliding from the origin to `end` (on the floor),
/// commanded a normal force of 20 N, but −5 N (pulling the tool off) for `t` in `pull`.
pub fn task(end: Vector3<f64>, pull: std::ops::Range<f64>) -> Task {
    let model = from_urdf_str(URDF, &UrdfOptions::default()).unwrap();
    let floor = TaskConstraint::point_on_surface(Arc::new(Floor));
    let pts = [Vector3::new(0.0, 0.0, 0.0), end];
    let path = waypoints(&floor, &pts, &WaypointOptions::default()).unwrap();
    let wrench = TaskWrench::Function(Arc::new(move |t| {
        let f = if pull.contains(&t) { -5.0 } else { 20.0 };
        Ok(Vector6::new(0.0, 0.0, f, 0.0, 0.0, 0.0))
    }));
    Task::new(model, floor, Arc::new(path), "tool", wrench)
}
