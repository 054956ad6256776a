//! `<dynamics damping friction>` of a URDF joint becomes the model's joint friction, with
//! the strict pre-pass's errors for bad numbers.

use hfmc_core::Error;
use hfmc_core::model::JointDynamics;
use hfmc_core::urdf::{UrdfOptions, from_urdf_str};

fn two_joints(dynamics_a: &str, dynamics_b: &str) -> String {
    format!(
        r#"<robot name="r">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="b"><inertial><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>{dynamics_a}</joint>
  <joint name="jb" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
    {dynamics_b}</joint>
</robot>"#
    )
}

#[test]
fn dynamics_are_read_per_joint_and_default_to_zero() {
    let xml = two_joints(r#"<dynamics damping="0.5" friction="1.25"/>"#, "");
    let m = from_urdf_str(&xml, &UrdfOptions::default()).unwrap();
    assert_eq!(
        m.joint_dynamics(),
        [
            JointDynamics {
                damping: 0.5,
                friction: 1.25
            },
            JointDynamics::default()
        ]
    );
    // one attribute alone: the other is 0
    let xml = two_joints("", r#"<dynamics friction="3"/>"#);
    let m = from_urdf_str(&xml, &UrdfOptions::default()).unwrap();
    assert_eq!(m.joint_dynamics()[1].friction, 3.0);
    assert_eq!(m.joint_dynamics()[1].damping, 0.0);
}

#[test]
fn bad_dynamics_numbers_are_typed_errors_naming_the_joint() {
    let cases = [
        (r#"<dynamics damping="abc"/>"#, "InvalidNumber"),
        (r#"<dynamics damping="1 2"/>"#, "InvalidNumber"),
        (r#"<dynamics friction="nan"/>"#, "NonFiniteModel"),
        (r#"<dynamics friction="-1"/>"#, "InvalidParameter"),
    ];
    for (d, kind) in cases {
        let xml = two_joints(d, "");
        let e = from_urdf_str(&xml, &UrdfOptions::default()).unwrap_err();
        let ok = match &e {
            Error::InvalidNumber { element, .. } => {
                kind == "InvalidNumber" && element.contains("ja")
            }
            Error::NonFiniteModel { element, .. } => {
                kind == "NonFiniteModel" && element.contains("ja")
            }
            Error::InvalidParameter { what, .. } => {
                kind == "InvalidParameter" && what.contains("ja")
            }
            _ => false,
        };
        assert!(ok, "{d}: expected {kind}, got {e:?}");
    }
}

#[test]
fn with_joint_dynamics_checks_count_and_sign() {
    let m = from_urdf_str(&two_joints("", ""), &UrdfOptions::default()).unwrap();
    assert!(matches!(
        m.clone()
            .with_joint_dynamics(vec![JointDynamics::default()]),
        Err(Error::DimensionMismatch { .. })
    ));
    let bad = JointDynamics {
        damping: -0.1,
        friction: 0.0,
    };
    assert!(matches!(
        m.with_joint_dynamics(vec![JointDynamics::default(), bad]),
        Err(Error::InvalidParameter { what, .. }) if what.contains("jb")
    ));
}
