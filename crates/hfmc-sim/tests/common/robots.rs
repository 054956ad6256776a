#![allow(dead_code)] // each test binary uses some of them
//! Robots of the task tests: example-robot-data URDFs with a tool link added to the text
//! (until `Model::with_tool` lands), skipped with a note when EXAMPLE_ROBOT_DATA_DIR is unset.

use hfmc_core::Model;
use hfmc_core::urdf::{UrdfOptions, from_urdf_str};

/// A tool link `name` fixed to `parent` at `xyz`/`rpy`, with `mass`, its centre of mass
/// `com` (tool frame) and diagonal inertia `inertia` about it, added to the URDF `xml`.
#[allow(clippy::too_many_arguments)]
pub fn with_tool(
    xml: &str,
    parent: &str,
    name: &str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 3],
) -> String {
    let link = format!(
        r#"<link name="{name}"><inertial><origin xyz="{} {} {}" rpy="0 0 0"/><mass value="{mass}"/>
<inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial></link>
<joint name="{name}_joint" type="fixed"><parent link="{parent}"/><child link="{name}"/>
<origin xyz="{} {} {}" rpy="{} {} {}"/></joint>
</robot>"#,
        com[0],
        com[1],
        com[2],
        inertia[0],
        inertia[1],
        inertia[2],
        xyz[0],
        xyz[1],
        xyz[2],
        rpy[0],
        rpy[1],
        rpy[2]
    );
    let end = xml.rfind("</robot>").expect("a URDF ends with </robot>");
    format!("{}{}", &xml[..end], link)
}

/// The URDF text of an example-robot-data robot, or `None` (with a note) without the data.
pub fn example_urdf(relative: &str) -> Option<String> {
    let Some(dir) = std::env::var_os("EXAMPLE_ROBOT_DATA_DIR") else {
        eprintln!("EXAMPLE_ROBOT_DATA_DIR is not set: skipping the task on {relative}");
        return None;
    };
    let path = std::path::Path::new(&dir).join(relative);
    Some(std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

/// Loads URDF text with options.
pub fn load(xml: &str, lock: &[(&str, f64)]) -> Model {
    let options = UrdfOptions {
        lock_joints: lock.iter().map(|(n, q)| (n.to_string(), *q)).collect(),
        ..UrdfOptions::default()
    };
    from_urdf_str(xml, &options).unwrap()
}

/// A UR5 with a 1 kg disc (radius 5 cm, 2 cm thick) on `tool0`: the `disc` frame sits on
/// its contact face, 2 cm out along tool0's z, turned by π about x so that its z axis
/// points back at the flange (along the outward normal of the surface it presses on).
pub fn ur5_with_disc() -> Option<Model> {
    let xml = example_urdf("ur_description/urdf/ur5_robot.urdf")?;
    let (m, r) = (1.0, 0.05);
    let xml = with_tool(
        &xml,
        "tool0",
        "disc",
        [0.0, 0.0, 0.02],
        [std::f64::consts::PI, 0.0, 0.0],
        m,
        [0.0, 0.0, 0.01],
        [m * r * r / 4.0, m * r * r / 4.0, m * r * r / 2.0],
    );
    Some(load(&xml, &[]))
}

/// A UR5 with a point tool (a 0.2 kg stylus tip 8 cm out of tool0, frame `tip`, z axis
/// back at the flange).
pub fn ur5_with_tip() -> Option<Model> {
    let xml = example_urdf("ur_description/urdf/ur5_robot.urdf")?;
    let xml = with_tool(
        &xml,
        "tool0",
        "tip",
        [0.0, 0.0, 0.08],
        [std::f64::consts::PI, 0.0, 0.0],
        0.2,
        [0.0, 0.0, 0.04],
        [1e-4, 1e-4, 2e-5],
    );
    Some(load(&xml, &[]))
}

/// A Panda with its fingers locked (7 DOF) and a 0.5 kg disc (radius 4 cm) on the hand,
/// frame `disc` 12 cm out along the hand's z, z axis back at the hand.
pub fn panda_with_disc() -> Option<Model> {
    let xml = example_urdf("panda_description/urdf/panda.urdf")?;
    let (m, r) = (0.5, 0.04);
    let xml = with_tool(
        &xml,
        "panda_hand",
        "disc",
        [0.0, 0.0, 0.12],
        [std::f64::consts::PI, 0.0, 0.0],
        m,
        [0.0, 0.0, 0.01],
        [m * r * r / 4.0, m * r * r / 4.0, m * r * r / 2.0],
    );
    Some(load(
        &xml,
        &[("panda_finger_joint1", 0.02), ("panda_finger_joint2", 0.02)],
    ))
}

/// `tests/data/gantry.urdf` (also read by `python/tests/test_task_laws.py`): a 3-axis
/// Cartesian gantry (prismatic x, y, z, 0.6 m of travel each; carriages of 8, 5
/// and 2 kg) with a stylus whose `tip` frame sits 0.15 m below the z carriage, its axes
/// those of the world (z up: the outward normal of a horizontal table), so the tool's
/// orientation is fixed and matches a path on a horizontal plane with heading x.
pub const GANTRY_URDF: &str = include_str!("../data/gantry.urdf");

/// The gantry of [`GANTRY_URDF`] (3 DOF, frame `tip`).
pub fn gantry() -> Model {
    load(GANTRY_URDF, &[])
}
