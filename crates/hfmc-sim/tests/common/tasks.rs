//! The tasks of the examples, shared by the task tests and `benches/tasks.rs` (which
//! includes this folder by path): a UR5 rastering a table, a Panda on a sphere. `None`
//! (with a note) without EXAMPLE_ROBOT_DATA_DIR.
#![allow(dead_code)] // each test binary uses some of them

use std::sync::Arc;

use hfmc_core::constraints::{DiscOnPlane, DiscOnSphere};
use hfmc_sim::paths::{RasterOptions, TaskConstraint, WaypointOptions, raster, waypoints};
use hfmc_sim::task::{Task, TaskWrench};
use nalgebra::{Vector3, Vector6};

use super::robots::{panda_with_disc, ur5_with_disc};

/// UR5 "tool down" configuration near the table.
pub const UR5_SEED: [f64; 6] = [0.0, -1.9, 1.9, -1.57, -1.57, 0.0];

/// The Panda's rest posture (elbow up, hand down), also its IK seed.
pub const PANDA_REST: [f64; 7] = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785];

/// A UR5 with a 1 kg disc on tool0 rastering the table z = 0.1 at 15 N: three 0.15 m
/// strokes 5 cm apart at 0.1 m/s peak (10.3 s).
pub fn ur5_raster_task() -> Option<Task> {
    let model = ur5_with_disc()?;
    let table = TaskConstraint::disc_on_plane(
        DiscOnPlane::new(Vector3::new(0.0, 0.0, 0.1), Vector3::z(), 0.05).unwrap(),
    );
    let pattern = RasterOptions {
        corner: Vector3::new(0.35, -0.05, 0.1),
        along: Vector3::x(),
        across: Vector3::y(),
        length: 0.15,
        width: 0.1,
        spacing: 0.05,
    };
    let opts = WaypointOptions {
        speed: 0.1,
        ..WaypointOptions::default()
    };
    let path = raster(&table, &pattern, &opts).unwrap();
    let mut task = Task::new(
        model,
        table,
        Arc::new(path),
        "disc",
        TaskWrench::Constant(Vector6::new(0.0, 0.0, 15.0, 0.0, 0.0, 0.0)),
    );
    task.q_seed = Some(UR5_SEED.to_vec());
    task.name = "ur5_raster".into();
    Some(task)
}

/// A Panda (fingers locked, 7 DOF) holding a 0.5 kg disc on the sphere of centre
/// (0.5, 0, 0.1) and radius 0.2 through three waypoints (1.5 s and more), pressing with
/// `wrench`, its null space drawn to [`PANDA_REST`].
pub fn panda_sphere_task(wrench: TaskWrench) -> Option<Task> {
    let model = panda_with_disc()?;
    let a0 = Vector3::new(0.5, 0.0, 0.1);
    let c = TaskConstraint::disc_on_sphere(DiscOnSphere::new(a0, 0.2, 0.01).unwrap());
    let pts = [
        a0 + Vector3::new(0.0, 0.0, 0.2),
        a0 + Vector3::new(0.08, 0.05, 0.17),
        a0 + Vector3::new(-0.05, 0.1, 0.16),
    ];
    let path = waypoints(&c, &pts, &WaypointOptions::default()).unwrap();
    let mut task = Task::new(model, c, Arc::new(path), "disc", wrench);
    task.q_seed = Some(PANDA_REST.to_vec());
    task.rest_posture = Some(PANDA_REST.to_vec());
    task.name = "panda_sphere".into();
    Some(task)
}
