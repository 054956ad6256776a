//! `simulate/ur5_raster`: a UR5 with a 1 kg disc on tool0 rastering a table at 15 N for
//! 10 s (joint reference, partitions, Adams at 1e-6, full recording on the 1 ms grid).
//! `simulate/panda_sphere`: a Panda (fingers locked, 7 DOF) holding a disc on a sphere with
//! its null space drawn to a rest posture (1.5 s path, full recording).
//! Needs EXAMPLE_ROBOT_DATA_DIR (example-robot-data's robots/ folder); without it the
//! benchmarks are skipped with a note.

use std::f64::consts::PI;
use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_core::constraints::{DiscOnPlane, DiscOnSphere};
use hfmc_core::urdf::{UrdfOptions, from_urdf_str};
use hfmc_sim::paths::{RasterOptions, TaskConstraint, WaypointOptions, raster, waypoints};
use hfmc_sim::simulate::SimOptions;
use hfmc_sim::task::{Task, TaskWrench};
use nalgebra::{Vector3, Vector6};

fn urdf(relative: &str) -> Option<String> {
    let dir = std::env::var_os("EXAMPLE_ROBOT_DATA_DIR")?;
    std::fs::read_to_string(std::path::Path::new(&dir).join(relative)).ok()
}

/// A disc link (mass m, radius r, 2 cm thick) fixed to `parent`, its frame on the contact
/// face, z back at the flange.
fn add_disc(xml: &str, parent: &str, offset: f64, m: f64, r: f64) -> String {
    let (ixx, izz) = (m * r * r / 4.0, m * r * r / 2.0);
    let link = format!(
        r#"<link name="disc"><inertial><origin xyz="0 0 0.01" rpy="0 0 0"/><mass value="{m}"/>
<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{ixx}" iyz="0" izz="{izz}"/></inertial></link>
<joint name="disc_joint" type="fixed"><parent link="{parent}"/><child link="disc"/>
<origin xyz="0 0 {offset}" rpy="{PI} 0 0"/></joint></robot>"#
    );
    let end = xml.rfind("</robot>").expect("a URDF");
    format!("{}{}", &xml[..end], link)
}

fn ur5_raster() -> Option<Task> {
    let xml = add_disc(
        &urdf("ur_description/urdf/ur5_robot.urdf")?,
        "tool0",
        0.02,
        1.0,
        0.05,
    );
    let model = from_urdf_str(&xml, &UrdfOptions::default()).unwrap();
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
    let path = raster(
        &table,
        &pattern,
        &WaypointOptions {
            speed: 0.1,
            ..Default::default()
        },
    )
    .unwrap();
    let mut task = Task::new(
        model,
        table,
        Arc::new(path),
        "disc",
        TaskWrench::Constant(Vector6::new(0.0, 0.0, 15.0, 0.0, 0.0, 0.0)),
    );
    task.q_seed = Some(vec![0.0, -1.9, 1.9, -1.57, -1.57, 0.0]);
    Some(task)
}

fn panda_sphere() -> Option<Task> {
    let xml = add_disc(
        &urdf("panda_description/urdf/panda.urdf")?,
        "panda_hand",
        0.12,
        0.5,
        0.04,
    );
    let options = UrdfOptions {
        lock_joints: vec![
            ("panda_finger_joint1".into(), 0.02),
            ("panda_finger_joint2".into(), 0.02),
        ],
        ..UrdfOptions::default()
    };
    let model = from_urdf_str(&xml, &options).unwrap();
    let a0 = Vector3::new(0.5, 0.0, 0.1);
    let c = TaskConstraint::disc_on_sphere(DiscOnSphere::new(a0, 0.2, 0.01).unwrap());
    let pts = [
        a0 + Vector3::new(0.0, 0.0, 0.2),
        a0 + Vector3::new(0.08, 0.05, 0.17),
        a0 + Vector3::new(-0.05, 0.1, 0.16),
    ];
    let path = waypoints(&c, &pts, &WaypointOptions::default()).unwrap();
    let rest = vec![0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785];
    let mut task = Task::new(
        model,
        c,
        Arc::new(path),
        "disc",
        TaskWrench::Constant(Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0)),
    );
    task.q_seed = Some(rest.clone());
    task.rest_posture = Some(rest);
    Some(task)
}

fn bench(c: &mut Criterion) {
    let (Some(ur5), Some(panda)) = (ur5_raster(), panda_sphere()) else {
        eprintln!(
            "EXAMPLE_ROBOT_DATA_DIR is not set: skipping simulate/ur5_raster and simulate/panda_sphere"
        );
        return;
    };
    let o = SimOptions {
        t_end: Some(10.0),
        ..SimOptions::default()
    };
    c.bench_function("simulate/ur5_raster", |b| {
        b.iter(|| black_box(hfmc_sim::simulate(&ur5, &o).unwrap()))
    });
    let o = SimOptions {
        t_end: Some(1.5),
        ..SimOptions::default()
    };
    c.bench_function("simulate/panda_sphere", |b| {
        b.iter(|| black_box(hfmc_sim::simulate(&panda, &o).unwrap()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
