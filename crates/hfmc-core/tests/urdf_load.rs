//! Loading URDFs: the paper arm against the built-in constructor, trees with branches, merged
//! fixed joints, mimic joints, locked joints, and (when `EXAMPLE_ROBOT_DATA_DIR` is set) the
//! UR5 and the Panda of example-robot-data.

use std::path::{Path, PathBuf};

use hfmc_core::Model;
use hfmc_core::model::JointKind;
use hfmc_core::robots::paper_arm;
use hfmc_core::spatial::{Inertia, Se3, axis_angle};
use hfmc_core::urdf::{MimicPolicy, UrdfOptions, from_urdf_file, from_urdf_str};
use nalgebra::{Matrix3, Vector3};

const TOL: f64 = 1e-12;

fn paper_arm_urdf() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/paper_arm.urdf")
}

fn assert_se3_close(a: &Se3, b: &Se3, what: &str) {
    let d = (a.rot - b.rot)
        .abs()
        .max()
        .max((a.trans - b.trans).abs().max());
    assert!(d < TOL, "{what}: {a:?} vs {b:?} (difference {d:e})");
}

fn assert_inertia_close(a: &Inertia, b: &Inertia, what: &str) {
    let d = (a.mass - b.mass)
        .abs()
        .max((a.com - b.com).abs().max())
        .max((a.inertia - b.inertia).abs().max());
    assert!(d < TOL, "{what}: {a:?} vs {b:?} (difference {d:e})");
}

fn assert_models_close(a: &Model, b: &Model) {
    assert_eq!(a.name(), b.name());
    assert_eq!(a.dof(), b.dof());
    assert_eq!(a.gravity(), b.gravity());
    for (ja, jb) in a.joints().iter().zip(b.joints()) {
        let n = &ja.name;
        assert_eq!(ja.name, jb.name);
        assert_eq!(ja.body_name, jb.body_name, "{n}");
        assert_eq!(ja.parent, jb.parent, "{n}");
        assert_eq!(ja.kind, jb.kind, "{n}");
        assert_eq!(ja.limits, jb.limits, "{n}");
        assert!((ja.axis - jb.axis).abs().max() < TOL, "{n} axis");
        assert_se3_close(&ja.parent_from_joint, &jb.parent_from_joint, n);
        assert_inertia_close(&ja.inertia, &jb.inertia, n);
    }
    assert_eq!(a.frame_names(), b.frame_names());
    for (fa, fb) in a.frames().iter().zip(b.frames()) {
        assert_eq!(fa.body, fb.body, "frame {}", fa.name);
        assert_se3_close(&fa.body_from_frame, &fb.body_from_frame, &fa.name);
    }
    assert_eq!(a.ignored_mimics(), b.ignored_mimics());
}

#[test]
fn paper_arm_urdf_matches_builtin_model() {
    let loaded = from_urdf_file(paper_arm_urdf(), &UrdfOptions::default()).unwrap();
    let built = paper_arm();
    assert_models_close(&loaded, &built);
    assert_eq!(
        loaded.frame_names(),
        [
            "base_link",
            "link1",
            "link2",
            "link3",
            "link4",
            "link5",
            "link6",
            "ee"
        ]
    );
    assert!(
        loaded
            .joints()
            .iter()
            .all(|j| j.kind == JointKind::Continuous)
    );
    // the rpy of the wrist is W to round-off
    let w = hfmc_core::robots::paper_arm_wrist_rotation();
    assert!((loaded.joints()[3].parent_from_joint.rot - w).abs().max() < 1e-15);
}

#[test]
fn paper_arm_urdf_text_loads_like_file() {
    let xml = std::fs::read_to_string(paper_arm_urdf()).unwrap();
    let a = from_urdf_str(&xml, &UrdfOptions::default()).unwrap();
    let b = from_urdf_file(paper_arm_urdf(), &UrdfOptions::default()).unwrap();
    assert_eq!(a, b);
}

/// `<inertial>` with an identity origin except for the com.
fn inertial(mass: f64, com: &str, d: f64) -> String {
    format!(
        r#"<inertial><origin xyz="{com}"/><mass value="{mass}"/>
        <inertia ixx="{d}" ixy="0" ixz="0" iyy="{d}" iyz="0" izz="{d}"/></inertial>"#
    )
}

/// An arm joint carrying a palm, which carries a camera (fixed) and two fingers, the right
/// one mimicking the left. The camera's joint comes between the fingers in the file.
fn gripper() -> String {
    format!(
        r#"<robot name="gripper">
  <link name="world"/>
  <link name="palm">{palm}</link>
  <link name="left_finger">{finger}</link>
  <link name="camera">{camera}</link>
  <link name="right_finger">{finger}</link>
  <link name="tip"/>
  <joint name="arm" type="revolute">
    <parent link="world"/><child link="palm"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2.5" effort="10" velocity="3"/>
  </joint>
  <joint name="left" type="prismatic">
    <parent link="palm"/><child link="left_finger"/>
    <origin xyz="0 0.02 0.1"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <parent link="palm"/><child link="camera"/>
    <origin xyz="0.05 0 0.02" rpy="0 0 1.5707963267948966"/>
  </joint>
  <joint name="right" type="prismatic">
    <parent link="palm"/><child link="right_finger"/>
    <origin xyz="0 -0.02 0.1"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="left" multiplier="1.5" offset="0.001"/>
  </joint>
  <joint name="tip_mount" type="fixed">
    <parent link="left_finger"/><child link="tip"/><origin xyz="0 0 0.03"/>
  </joint>
</robot>"#,
        palm = inertial(1.0, "0 0 0.05", 0.002),
        finger = inertial(0.1, "0 0 0.02", 1e-5),
        camera = inertial(0.2, "0.01 0 0", 1e-4),
    )
}

#[test]
fn branched_tree_has_right_parents_frames_and_mimic() {
    let m = from_urdf_str(&gripper(), &UrdfOptions::default()).unwrap();
    assert_eq!(m.name(), "gripper");
    assert_eq!(m.joint_names(), ["arm", "left", "right"]);
    let parents: Vec<_> = (0..m.dof()).map(|i| m.parent(i)).collect();
    assert_eq!(parents, [None, Some(0), Some(0)]);
    let bodies: Vec<_> = m.joints().iter().map(|j| j.body_name.as_str()).collect();
    assert_eq!(bodies, ["palm", "left_finger", "right_finger"]);
    // frames depth-first, children in joint order
    assert_eq!(
        m.frame_names(),
        [
            "world",
            "palm",
            "left_finger",
            "tip",
            "camera",
            "right_finger"
        ]
    );
    let frame = |name: &str| m.frame(m.frame_id(name).unwrap()).clone();
    assert_eq!(frame("world").body, None);
    assert_eq!(frame("palm").body, Some(0));
    assert_eq!(frame("tip").body, Some(1));
    assert_se3_close(
        &frame("tip").body_from_frame,
        &Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, 0.03)),
        "tip",
    );
    let cam = frame("camera");
    assert_eq!(cam.body, Some(0));
    assert_se3_close(
        &cam.body_from_frame,
        &Se3::new(
            axis_angle(&Vector3::z(), std::f64::consts::FRAC_PI_2),
            Vector3::new(0.05, 0.0, 0.02),
        ),
        "camera",
    );
    // kinds, axes, limits
    let j = m.joints();
    assert_eq!(j[0].kind, JointKind::Revolute);
    let lim = j[0].limits.unwrap();
    assert_eq!(
        (lim.lower, lim.upper, lim.effort, lim.velocity),
        (-2.0, 2.5, 10.0, 3.0)
    );
    assert_eq!(j[2].kind, JointKind::Prismatic);
    assert_eq!(j[2].axis, Vector3::new(0.0, -1.0, 0.0));
    assert_se3_close(
        &j[2].parent_from_joint,
        &Se3::new(Matrix3::identity(), Vector3::new(0.0, -0.02, 0.1)),
        "right",
    );
    // the camera's inertia is merged into the palm
    assert!((j[0].inertia.mass - 1.2).abs() < TOL);
    // mimic reported, not enforced
    let mimics = m.ignored_mimics();
    assert_eq!(mimics.len(), 1);
    assert_eq!(mimics[0].joint, "right");
    assert_eq!(mimics[0].mimicked, "left");
    assert_eq!((mimics[0].multiplier, mimics[0].offset), (1.5, 0.001));
}

#[test]
fn mimic_defaults_are_one_and_zero() {
    let xml = gripper().replace(r#" multiplier="1.5" offset="0.001""#, "");
    let m = from_urdf_str(&xml, &UrdfOptions::default()).unwrap();
    let mimic = &m.ignored_mimics()[0];
    assert_eq!((mimic.multiplier, mimic.offset), (1.0, 0.0));
}

#[test]
fn mimic_error_policy_refuses_unless_the_mimic_is_locked() {
    let refuse = UrdfOptions {
        mimic: MimicPolicy::Error,
        ..UrdfOptions::default()
    };
    match from_urdf_str(&gripper(), &refuse) {
        Err(hfmc_core::Error::MimicRefused { joint, mimicked }) => {
            assert_eq!((joint.as_str(), mimicked.as_str()), ("right", "left"));
        }
        other => panic!("expected MimicRefused, got {other:?}"),
    }
    let locked = UrdfOptions {
        lock_joints: vec![("right".into(), 0.01)],
        ..refuse
    };
    let m = from_urdf_str(&gripper(), &locked).unwrap();
    assert_eq!(m.joint_names(), ["arm", "left"]);
    assert!(m.ignored_mimics().is_empty());
}

#[test]
fn locking_the_mimicked_joint_drops_the_coupling() {
    let opts = UrdfOptions {
        lock_joints: vec![("left".into(), 0.02)],
        ..UrdfOptions::default()
    };
    let m = from_urdf_str(&gripper(), &opts).unwrap();
    assert_eq!(m.joint_names(), ["arm", "right"]);
    assert!(m.ignored_mimics().is_empty());
    // the locked finger (and its tip) sit on the palm, moved along the axis by q
    let left = m.frame(m.frame_id("left_finger").unwrap());
    assert_eq!(left.body, Some(0));
    assert_se3_close(
        &left.body_from_frame,
        &Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.04, 0.1)),
        "left_finger",
    );
    let tip = m.frame(m.frame_id("tip").unwrap());
    assert_eq!(tip.body, Some(0));
    assert!((tip.body_from_frame.trans - Vector3::new(0.0, 0.04, 0.13)).norm() < TOL);
    // the locked finger's inertia is merged into the palm, at its locked place
    let palm = &m.joints()[0].inertia;
    assert!((palm.mass - 1.3).abs() < TOL);
    let com = (Vector3::new(0.0, 0.0, 0.05) * 1.0
        + Vector3::new(0.05, 0.01, 0.02) * 0.2
        + Vector3::new(0.0, 0.04, 0.12) * 0.1)
        / 1.3;
    assert!((palm.com - com).norm() < TOL, "{:?} vs {com:?}", palm.com);
}

#[test]
fn lock_joints_reduces_dof_and_places_the_locked_child() {
    let q = 0.7;
    let opts = UrdfOptions {
        lock_joints: vec![("arm".into(), q)],
        ..UrdfOptions::default()
    };
    let m = from_urdf_str(&gripper(), &opts).unwrap();
    let full = from_urdf_str(&gripper(), &UrdfOptions::default()).unwrap();
    assert_eq!(m.dof(), full.dof() - 1);
    assert_eq!(m.joint_names(), ["left", "right"]);
    assert_eq!((m.parent(0), m.parent(1)), (None, None));
    let placed = Se3::new(axis_angle(&Vector3::z(), q), Vector3::new(0.0, 0.0, 0.5));
    let palm = m.frame(m.frame_id("palm").unwrap());
    assert_eq!(palm.body, None);
    assert_se3_close(&palm.body_from_frame, &placed, "palm");
    // the fingers hang on the base, where the unlocked arm at q would put them
    assert_se3_close(
        &m.joints()[0].parent_from_joint,
        &full.joints()[0]
            .placement(q)
            .compose(&full.joints()[1].parent_from_joint),
        "left",
    );
    // the palm's mass is on the fixed base now: dropped
    assert!((m.total_mass() - 0.2).abs() < TOL);
}

#[test]
fn merged_fixed_joint_inertia_is_combined() {
    // two point masses: 2 kg at (0.1, 0, 0) of link a, 3 kg at (0, 0.2, 0) of link b, which
    // is fixed to a at (0.3, 0, 0.1), turned a quarter turn about z
    let xml = r#"<robot name="two_points">
      <link name="base"/>
      <link name="a"><inertial><origin xyz="0.1 0 0"/><mass value="2"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <link name="b"><inertial><origin xyz="0 0.2 0"/><mass value="3"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <joint name="hinge" type="continuous"><parent link="base"/><child link="a"/>
        <axis xyz="0 0 1"/></joint>
      <joint name="weld" type="fixed"><parent link="a"/><child link="b"/>
        <origin xyz="0.3 0 0.1" rpy="0 0 1.5707963267948966"/></joint>
    </robot>"#;
    let m = from_urdf_str(xml, &UrdfOptions::default()).unwrap();
    assert_eq!(m.dof(), 1);
    let got = m.joints()[0].inertia;
    // b's point in a's frame: (0.3, 0, 0.1) + Rz(90°)(0, 0.2, 0) = (0.1, 0, 0.1)
    let pa = Vector3::new(0.1, 0.0, 0.0);
    let pb = Vector3::new(0.1, 0.0, 0.1);
    let by_hand =
        Inertia::new(2.0, pa, Matrix3::zeros()).combined(&Inertia::new(3.0, pb, Matrix3::zeros()));
    assert_inertia_close(&got, &by_hand, "combined");
    // and from first principles: com and Σ m (|d|² I − d dᵀ) about it
    let com = (pa * 2.0 + pb * 3.0) / 5.0;
    let point = |p: Vector3<f64>, mass: f64| {
        let d = p - com;
        (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass
    };
    assert!((got.com - com).norm() < TOL);
    assert!((got.inertia - point(pa, 2.0) - point(pb, 3.0)).abs().max() < TOL);
    assert!((got.mass - 5.0).abs() < TOL);
    let b = m.frame(m.frame_id("b").unwrap());
    assert_eq!(b.body, Some(0));
}

#[test]
fn inertial_frame_rotation_is_applied() {
    // a rod along the inertial frame's x, turned to lie along the link's y
    let xml = r#"<robot name="rod">
      <link name="base"/>
      <link name="rod"><inertial><origin xyz="0 0.5 0" rpy="0 0 1.5707963267948966"/>
        <mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
      </inertial></link>
      <joint name="j" type="revolute"><parent link="base"/><child link="rod"/>
        <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
    </robot>"#;
    let m = from_urdf_str(xml, &UrdfOptions::default()).unwrap();
    let i = m.joints()[0].inertia;
    let expected = Matrix3::from_diagonal(&Vector3::new(0.1, 0.001, 0.1));
    assert!((i.inertia - expected).abs().max() < TOL, "{:?}", i.inertia);
    assert_eq!(i.com, Vector3::new(0.0, 0.5, 0.0));
}

#[test]
fn prismatic_joint_and_default_axis() {
    let xml = r#"<robot name="slider">
      <link name="base"/>
      <link name="cart"><inertial><mass value="4"/>
        <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
      <link name="pole"><inertial><origin xyz="0 0 0.5"/><mass value="1"/>
        <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.001"/></inertial></link>
      <joint name="rail" type="prismatic"><parent link="base"/><child link="cart"/>
        <origin xyz="1 2 3"/><axis xyz="0 3 4"/>
        <limit lower="-0.5" upper="0.5" effort="100" velocity="1"/></joint>
      <joint name="swing" type="continuous"><parent link="cart"/><child link="pole"/>
        <limit effort="5" velocity="10"/></joint>
    </robot>"#;
    let m = from_urdf_str(xml, &UrdfOptions::default()).unwrap();
    let rail = &m.joints()[0];
    assert_eq!(rail.kind, JointKind::Prismatic);
    assert!((rail.axis - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-15);
    assert_eq!(rail.limits.map(|l| (l.lower, l.upper)), Some((-0.5, 0.5)));
    // a prismatic joint translates along its axis
    let at = rail.placement(0.5);
    assert!((at.trans - Vector3::new(1.0, 2.3, 3.4)).norm() < 1e-15);
    assert_eq!(at.rot, Matrix3::identity());
    let sub = m.subspace(0);
    assert_eq!(sub.ang, Vector3::zeros());
    // no <axis>: (1, 0, 0); a continuous joint has no position limits
    let swing = &m.joints()[1];
    assert_eq!(swing.kind, JointKind::Continuous);
    assert_eq!(swing.axis, Vector3::x());
    assert_eq!(swing.limits, None);
    assert_eq!(swing.parent, Some(0));
}

#[test]
fn revolute_without_limit_element_has_no_limits() {
    let xml = r#"<robot name="r"><link name="a"/>
      <link name="b"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>"#;
    let m = from_urdf_str(xml, &UrdfOptions::default()).unwrap();
    assert_eq!(m.joints()[0].kind, JointKind::Revolute);
    assert_eq!(m.joints()[0].limits, None);
}

#[test]
fn inertia_on_the_fixed_base_is_dropped_unchecked() {
    // the root and the link fixed to it carry inertias that would be refused on a moving
    // body (triangle inequality broken, negative mass): they do not enter the model
    let xml = r#"<robot name="r">
      <link name="world"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
      <link name="pedestal"><inertial><mass value="-3"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="2"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
      <joint name="bolt" type="fixed"><parent link="world"/><child link="pedestal"/>
        <origin xyz="0 0 1"/></joint>
      <joint name="yaw" type="continuous"><parent link="pedestal"/><child link="arm"/>
        <axis xyz="0 0 1"/></joint>
    </robot>"#;
    let m = from_urdf_str(xml, &UrdfOptions::default()).unwrap();
    assert_eq!(m.total_mass(), 2.0);
    assert_eq!(
        m.joints()[0].parent_from_joint.trans,
        Vector3::new(0.0, 0.0, 1.0)
    );
    let pedestal = m.frame(m.frame_id("pedestal").unwrap());
    assert_eq!(
        (pedestal.body, pedestal.body_from_frame.trans.z),
        (None, 1.0)
    );
}

#[test]
fn urdf_1_2_omitted_limits_are_unbounded() {
    let xml = r#"<robot name="r" version="1.2"><link name="a"/>
      <link name="b"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        <limit upper="1.5" effort="3"/></joint></robot>"#;
    let m = from_urdf_str(xml, &UrdfOptions::default()).unwrap();
    let l = m.joints()[0].limits.unwrap();
    assert_eq!((l.lower, l.upper, l.effort), (f64::NEG_INFINITY, 1.5, 3.0));
    assert_eq!(l.velocity, f64::INFINITY);
}

#[test]
fn gravity_option_is_used() {
    let opts = UrdfOptions {
        gravity: Vector3::new(0.0, -9.81, 0.0),
        ..UrdfOptions::default()
    };
    let m = from_urdf_file(paper_arm_urdf(), &opts).unwrap();
    assert_eq!(m.gravity(), Vector3::new(0.0, -9.81, 0.0));
    assert_eq!(
        UrdfOptions::default().gravity,
        Vector3::new(0.0, 0.0, -9.81)
    );
}

// --- example-robot-data ----------------------------------------------------------------

fn example_robot_data() -> Option<PathBuf> {
    match std::env::var_os("EXAMPLE_ROBOT_DATA_DIR") {
        Some(dir) => Some(PathBuf::from(dir)),
        None => {
            // under CI a skip would be a silent pass
            let ci = std::env::var("CI")
                .is_ok_and(|v| matches!(v.trim().to_ascii_lowercase().as_str(), "true" | "1"));
            assert!(!ci, "CI=true and EXAMPLE_ROBOT_DATA_DIR is not set");
            eprintln!(
                "skipped: EXAMPLE_ROBOT_DATA_DIR is not set (point it at example-robot-data's \
                 robots/ folder to load the UR5 and Panda URDFs)"
            );
            None
        }
    }
}

#[test]
fn example_robot_data_ur5() {
    let Some(dir) = example_robot_data() else {
        return;
    };
    let m = from_urdf_file(
        dir.join("ur_description/urdf/ur5_robot.urdf"),
        &UrdfOptions::default(),
    )
    .unwrap();
    assert_eq!(m.dof(), 6);
    assert_eq!(
        m.joint_names(),
        [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint"
        ]
    );
    for i in 0..6 {
        assert_eq!(m.parent(i), i.checked_sub(1));
        assert_eq!(m.joints()[i].kind, JointKind::Revolute);
    }
    assert!(m.frame_id("tool0").is_ok());
    assert!(m.frame_id("ee_link").is_ok());
    assert!(m.ignored_mimics().is_empty());
}

#[test]
fn example_robot_data_panda() {
    let Some(dir) = example_robot_data() else {
        return;
    };
    let path = dir.join("panda_description/urdf/panda.urdf");
    let m = from_urdf_file(&path, &UrdfOptions::default()).unwrap();
    assert_eq!(m.dof(), 9);
    let names = m.joint_names();
    let arm: Vec<String> = (1..=7).map(|k| format!("panda_joint{k}")).collect();
    assert_eq!(names[..7], arm[..]);
    assert_eq!(names[7..], ["panda_finger_joint1", "panda_finger_joint2"]);
    assert_eq!(m.joints()[7].kind, JointKind::Prismatic);
    let mimics = m.ignored_mimics();
    assert_eq!(mimics.len(), 1);
    assert_eq!(mimics[0].joint, "panda_finger_joint2");
    assert_eq!(mimics[0].mimicked, "panda_finger_joint1");
    // the fixed links of the hand are merged into link 7's body
    let hand = m.frame(m.frame_id("panda_hand").unwrap());
    assert_eq!(hand.body, Some(6));

    let locked = UrdfOptions {
        lock_joints: vec![
            ("panda_finger_joint1".into(), 0.0),
            ("panda_finger_joint2".into(), 0.0),
        ],
        ..UrdfOptions::default()
    };
    let m7 = from_urdf_file(&path, &locked).unwrap();
    assert_eq!(m7.dof(), 7);
    assert_eq!(m7.joint_names(), arm);
    assert!(m7.ignored_mimics().is_empty());
    assert!((m7.total_mass() - m.total_mass()).abs() < 1e-12);
    let refuse = UrdfOptions {
        mimic: MimicPolicy::Error,
        ..locked
    };
    assert_eq!(from_urdf_file(&path, &refuse).unwrap().dof(), 7);
}
