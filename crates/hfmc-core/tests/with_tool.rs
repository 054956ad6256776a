//! `Model::with_tool`: a tool mounted on a frame equals the URDF with the tool written as a
//! fixed-joint child link (paper arm and, with `EXAMPLE_ROBOT_DATA_DIR`, the UR5 on
//! `tool0`), its weight gives the gravity torques of a point mass at its centre of mass
//! (an independent check through the Jacobian), a tool on a base frame changes no dynamics,
//! and every bad input is a typed error.

use crate::common;

use std::path::{Path, PathBuf};

use common::*;
use hfmc_core::spatial::{Inertia, Se3, axis_angle};
use hfmc_core::urdf::{UrdfOptions, from_urdf_str};
use hfmc_core::{Data, Error, Model, algorithms};
use nalgebra::{DVector, Matrix3, Vector3};

/// The two routes evaluate the same sums in the same order up to the composition of the
/// tool's placement, so they agree to round-off on O(1)–O(10) numbers.
const TOL: f64 = 1e-12;

fn paper_arm_urdf() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/paper_arm.urdf")
}

fn ur5_urdf() -> Option<PathBuf> {
    let Some(dir) = std::env::var_os("EXAMPLE_ROBOT_DATA_DIR") else {
        eprintln!("EXAMPLE_ROBOT_DATA_DIR is not set: skipping the UR5 checks");
        return None;
    };
    Some(Path::new(&dir).join("ur_description/urdf/ur5_robot.urdf"))
}

/// A tool whose placement and inertia are exactly what the URDF below writes: the rotation
/// from rpy (the loader's own formula), numbers printed round-trip (`{:?}`).
struct ToolSpec {
    xyz: [f64; 3],
    rpy: [f64; 3],
    mass: f64,
    com: [f64; 3],
    /// ixx, ixy, ixz, iyy, iyz, izz about the com, tool axes.
    moments: [f64; 6],
}

impl ToolSpec {
    fn disc() -> Self {
        Self {
            xyz: [0.01, -0.02, 0.05],
            rpy: [0.3, -0.2, 1.1],
            mass: 1.5,
            com: [0.003, -0.001, 0.02],
            // a solid disc of radius 0.05, height 0.02, a little off its axes
            moments: [9.875e-4, 1.0e-5, -2.0e-5, 9.9e-4, 3.0e-6, 1.875e-3],
        }
    }

    fn offset(&self) -> Se3 {
        let [r, p, y] = self.rpy;
        Se3::new(Se3::rot_from_rpy(r, p, y), Vector3::from(self.xyz))
    }

    fn inertia(&self) -> Inertia {
        let [xx, xy, xz, yy, yz, zz] = self.moments;
        Inertia::new(
            self.mass,
            Vector3::from(self.com),
            Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        )
    }

    /// The URDF text with the tool as a link `name` on a fixed joint under `parent`.
    fn in_urdf(&self, urdf: &str, parent: &str, name: &str) -> String {
        let v = |x: &[f64]| {
            x.iter()
                .map(|v| format!("{v:?}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let [xx, xy, xz, yy, yz, zz] = self.moments;
        let tool = format!(
            r#"<link name="{name}"><inertial><origin xyz="{com}" rpy="0 0 0"/>
              <mass value="{mass:?}"/>
              <inertia ixx="{xx:?}" ixy="{xy:?}" ixz="{xz:?}" iyy="{yy:?}" iyz="{yz:?}" izz="{zz:?}"/>
            </inertial></link>
            <joint name="{name}_mount" type="fixed"><origin xyz="{xyz}" rpy="{rpy}"/>
              <parent link="{parent}"/><child link="{name}"/></joint>
            </robot>"#,
            com = v(&self.com),
            mass = self.mass,
            xyz = v(&self.xyz),
            rpy = v(&self.rpy),
        );
        let end = urdf.rfind("</robot>").expect("a URDF ends with </robot>");
        format!("{}{}", &urdf[..end], tool)
    }
}

/// Same joints, same inertias, same frames (by name), and the same mass matrix, rnea and
/// frame poses at random states.
fn assert_same_dynamics(a: &Model, b: &Model, seed: u64) {
    assert_eq!(a.dof(), b.dof());
    assert_eq!(a.joint_names(), b.joint_names());
    for (ja, jb) in a.joints().iter().zip(b.joints()) {
        let (ia, ib) = (&ja.inertia, &jb.inertia);
        let d = (ia.mass - ib.mass)
            .abs()
            .max((ia.com - ib.com).amax())
            .max((ia.inertia - ib.inertia).amax());
        assert!(
            d < TOL,
            "inertia of body '{}' differs by {d:e}",
            ja.body_name
        );
    }
    let mut names_a = a.frame_names();
    let mut names_b = b.frame_names();
    names_a.sort();
    names_b.sort();
    assert_eq!(names_a, names_b);
    for f in a.frames() {
        let g = b.frame(b.frame_id(&f.name).unwrap());
        assert_eq!(f.body, g.body, "frame {}", f.name);
    }
    let (mut da, mut db) = (Data::new(a), Data::new(b));
    let mut r = rng(seed);
    for _ in 0..20 {
        let s = random_state(&mut r, a);
        let ma = algorithms::mass_matrix(a, &mut da, &s.q).unwrap().clone();
        let mb = algorithms::mass_matrix(b, &mut db, &s.q).unwrap().clone();
        let scale = ma.amax().max(1.0);
        assert!((&ma - &mb).amax() < TOL * scale, "M differs");
        let ta = algorithms::rnea(a, &mut da, &s.q, &s.v, &s.a)
            .unwrap()
            .clone();
        let tb = algorithms::rnea(b, &mut db, &s.q, &s.v, &s.a)
            .unwrap()
            .clone();
        let scale = ta.amax().max(1.0);
        assert!((&ta - &tb).amax() < TOL * scale, "rnea differs");
        for f in a.frames() {
            let pa =
                algorithms::frame_pose(a, &mut da, &s.q, a.frame_id(&f.name).unwrap()).unwrap();
            let pb =
                algorithms::frame_pose(b, &mut db, &s.q, b.frame_id(&f.name).unwrap()).unwrap();
            let d = (pa.rot - pb.rot).amax().max((pa.trans - pb.trans).amax());
            assert!(d < TOL, "pose of frame {} differs by {d:e}", f.name);
        }
    }
}

fn check_against_urdf(urdf: &str, parent: &str, seed: u64) {
    let options = UrdfOptions::default();
    let bare = from_urdf_str(urdf, &options).unwrap();
    let spec = ToolSpec::disc();
    let with_tool = bare
        .with_tool(parent, "disc", &spec.offset(), &spec.inertia())
        .unwrap();
    let loaded = from_urdf_str(&spec.in_urdf(urdf, parent, "disc"), &options).unwrap();
    assert_same_dynamics(&with_tool, &loaded, seed);
    // the frame list gains the tool, last; nothing else changes
    let mut names = bare.frame_names();
    names.push("disc".into());
    assert_eq!(with_tool.frame_names(), names);
    assert!((with_tool.total_mass() - bare.total_mass() - spec.mass).abs() < 1e-12);
    // the tool frame sits at the offset from its parent at every q
    let mut d = Data::new(&with_tool);
    let mut r = rng(seed + 1);
    let (fp, ft) = (
        with_tool.frame_id(parent).unwrap(),
        with_tool.frame_id("disc").unwrap(),
    );
    for _ in 0..5 {
        let q = random_vec(&mut r, with_tool.dof(), 3.0);
        let p = algorithms::frame_pose(&with_tool, &mut d, &q, fp).unwrap();
        let t = algorithms::frame_pose(&with_tool, &mut d, &q, ft).unwrap();
        let expected = p.compose(&spec.offset());
        let diff = (t.rot - expected.rot)
            .amax()
            .max((t.trans - expected.trans).amax());
        assert!(diff < TOL, "tool pose off by {diff:e}");
    }
}

#[test]
fn paper_arm_tool_equals_fixed_joint_link() {
    let urdf = std::fs::read_to_string(paper_arm_urdf()).unwrap();
    check_against_urdf(&urdf, "ee", 11);
}

#[test]
fn ur5_tool0_tool_equals_fixed_joint_link() {
    let Some(path) = ur5_urdf() else { return };
    let urdf = std::fs::read_to_string(path).unwrap();
    check_against_urdf(&urdf, "tool0", 12);
    // a frame that sits in the middle of a body (not at a joint) works the same
    check_against_urdf(&urdf, "ee_link", 13);
}

/// Independent of the merge: the tool's weight adds the gravity torques of a point mass
/// `m` at its centre of mass, `ΔN(q) = −J_c(q)ᵀ m g` with `J_c` the world-frame linear
/// Jacobian of the com (a massless frame placed there). Its rotational inertia adds
/// `M` terms only: `ΔM = J_cᵀ m J_c + J_ωᵀ I J_ω` (J_ω of the tool frame, world axes).
#[test]
fn tool_weight_and_inertia_from_the_jacobian() {
    let arm = hfmc_core::robots::paper_arm();
    let spec = ToolSpec::disc();
    let tool = spec.inertia();
    let with_tool = arm.with_tool("ee", "disc", &spec.offset(), &tool).unwrap();
    let com_frame = spec
        .offset()
        .compose(&Se3::new(Matrix3::identity(), tool.com));
    let probe = arm
        .with_tool("ee", "com", &com_frame, &Inertia::zero())
        .unwrap();
    assert_eq!(
        probe.joints(),
        arm.joints(),
        "a massless tool changes no body"
    );
    let (mut d0, mut d1, mut dp) = (Data::new(&arm), Data::new(&with_tool), Data::new(&probe));
    let fc = probe.frame_id("com").unwrap();
    let g = arm.gravity();
    let mut r = rng(14);
    for _ in 0..20 {
        let q = random_vec(&mut r, arm.dof(), 3.0);
        let n0 = algorithms::gravity(&arm, &mut d0, &q).unwrap().clone();
        let n1 = algorithms::gravity(&with_tool, &mut d1, &q)
            .unwrap()
            .clone();
        let pose = algorithms::frame_pose(&probe, &mut dp, &q, fc).unwrap();
        let j = algorithms::frame_jacobian(&probe, &mut dp, &q, fc)
            .unwrap()
            .clone();
        // world-frame linear and angular Jacobians of the com frame
        let jv = pose.rot * j.fixed_rows::<3>(0);
        let jw = pose.rot * j.fixed_rows::<3>(3);
        let expected_dn: DVector<f64> = -(jv.transpose() * (g * tool.mass));
        let dn = &n1 - &n0;
        assert!(
            (&dn - &expected_dn).amax() < TOL * n0.amax().max(1.0),
            "ΔN = {dn} vs {expected_dn}"
        );
        let m0 = algorithms::mass_matrix(&arm, &mut d0, &q).unwrap().clone();
        let m1 = algorithms::mass_matrix(&with_tool, &mut d1, &q)
            .unwrap()
            .clone();
        // the tool's rotational inertia in world axes (the com frame has the tool's axes)
        let i_world = pose.rot * tool.inertia * pose.rot.transpose();
        let expected_dm = jv.transpose() * jv * tool.mass + jw.transpose() * i_world * jw;
        assert!(
            (&m1 - &m0 - &expected_dm).amax() < TOL * m0.amax().max(1.0),
            "ΔM differs"
        );
    }
}

/// A tool on a frame that no joint moves adds the frame and changes no dynamics (the base
/// carries it), as the loader drops links fixed to the root.
#[test]
fn tool_on_a_base_frame_changes_no_dynamics() {
    let arm = hfmc_core::robots::paper_arm();
    let base = arm
        .frames()
        .iter()
        .find(|f| f.body.is_none())
        .expect("the paper arm has a base frame")
        .name
        .clone();
    let spec = ToolSpec::disc();
    let with_tool = arm
        .with_tool(&base, "fixture", &spec.offset(), &spec.inertia())
        .unwrap();
    assert_eq!(with_tool.joints(), arm.joints());
    let f = with_tool.frame(with_tool.frame_id("fixture").unwrap());
    assert_eq!(f.body, None);
    let expected = arm
        .frame(arm.frame_id(&base).unwrap())
        .body_from_frame
        .compose(&spec.offset());
    assert_eq!(f.body_from_frame, expected);
    // ... the same as the URDF with the tool fixed to the root link
    let urdf = std::fs::read_to_string(paper_arm_urdf()).unwrap();
    let loaded = from_urdf_str(
        &spec.in_urdf(&urdf, &base, "fixture"),
        &UrdfOptions::default(),
    )
    .unwrap();
    assert_same_dynamics(&with_tool, &loaded, 15);
    // ... and its inertia is still checked
    let bad = Inertia::new(-1.0, Vector3::zeros(), Matrix3::zeros());
    assert!(matches!(
        arm.with_tool(&base, "fixture", &Se3::identity(), &bad),
        Err(Error::NegativeMass { .. })
    ));
}

#[test]
fn tools_stack() {
    let arm = hfmc_core::robots::paper_arm();
    let spec = ToolSpec::disc();
    let one = arm
        .with_tool("ee", "disc", &spec.offset(), &spec.inertia())
        .unwrap();
    let two = one
        .with_tool("disc", "tip", &spec.offset(), &spec.inertia())
        .unwrap();
    let urdf = std::fs::read_to_string(paper_arm_urdf()).unwrap();
    let urdf = spec.in_urdf(&urdf, "ee", "disc");
    let urdf = spec.in_urdf(&urdf, "disc", "tip");
    let loaded = from_urdf_str(&urdf, &UrdfOptions::default()).unwrap();
    assert_same_dynamics(&two, &loaded, 16);
}

#[test]
fn bad_tools_are_typed_errors() {
    let arm = hfmc_core::robots::paper_arm();
    let spec = ToolSpec::disc();
    let (x, i) = (spec.offset(), spec.inertia());
    let err = |parent: &str, name: &str, x: &Se3, i: &Inertia| {
        arm.with_tool(parent, name, x, i).unwrap_err()
    };
    assert_eq!(
        err("flange", "disc", &x, &i),
        Error::UnknownFrame {
            name: "flange".into()
        }
    );
    assert_eq!(
        err("ee", "link3", &x, &i),
        Error::DuplicateName {
            kind: "frame",
            name: "link3".into()
        }
    );
    assert_eq!(
        err("ee", "ee", &x, &i),
        Error::DuplicateName {
            kind: "frame",
            name: "ee".into()
        }
    );
    // placements
    let mut nan = x;
    nan.trans[1] = f64::NAN;
    assert!(
        matches!(err("ee", "disc", &nan, &i), Error::NonFiniteModel { what, element }
        if what == "offset" && element == "tool 'disc'")
    );
    let mut nan = x;
    nan.rot[(2, 0)] = f64::INFINITY;
    assert!(matches!(
        err("ee", "disc", &nan, &i),
        Error::NonFiniteModel { .. }
    ));
    let scaled = Se3::new(x.rot * 1.001, x.trans);
    assert!(
        matches!(err("ee", "disc", &scaled, &i), Error::InvalidParameter { what, .. }
        if what.contains("tool 'disc'"))
    );
    let mirrored = Se3::new(
        x.rot * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)),
        x.trans,
    );
    assert!(matches!(
        err("ee", "disc", &mirrored, &i),
        Error::InvalidParameter { .. }
    ));
    let sheared = Se3::new(
        Matrix3::new(1.0, 1e-6, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        x.trans,
    );
    assert!(matches!(
        err("ee", "disc", &sheared, &i),
        Error::InvalidParameter { .. }
    ));
    // a rotation orthonormal to round-off passes
    let turned = Se3::new(
        axis_angle(&Vector3::new(0.3, -0.5, 0.8).normalize(), 2.0),
        x.trans,
    );
    assert!(arm.with_tool("ee", "disc", &turned, &i).is_ok());
    // inertias: the loader's checks, named after the tool
    let with = |f: &dyn Fn(&mut Inertia)| {
        let mut j = i;
        f(&mut j);
        err("ee", "disc", &x, &j)
    };
    assert!(
        matches!(with(&|j| j.mass = f64::NAN), Error::NonFiniteModel { what, element }
        if what == "inertial" && element == "link 'disc'")
    );
    assert!(matches!(
        with(&|j| j.mass = f64::INFINITY),
        Error::NonFiniteModel { .. }
    ));
    assert!(matches!(
        with(&|j| j.com[2] = f64::NAN),
        Error::NonFiniteModel { .. }
    ));
    assert!(matches!(
        with(&|j| j.inertia[(1, 1)] = f64::NAN),
        Error::NonFiniteModel { .. }
    ));
    assert_eq!(
        with(&|j| j.mass = -0.5),
        Error::NegativeMass {
            link: "disc".into(),
            mass: -0.5
        }
    );
    assert!(
        matches!(with(&|j| j.inertia[(0, 1)] += 1e-4), Error::InvalidInertia { link, reason }
        if link == "disc" && reason.contains("symmetric"))
    );
    assert!(
        matches!(with(&|j| j.inertia[(2, 2)] = -1e-3), Error::InvalidInertia { reason, .. }
        if reason.contains("semidefinite"))
    );
    assert!(
        matches!(with(&|j| j.inertia[(2, 2)] = 1e-2), Error::InvalidInertia { reason, .. }
        if reason.contains("triangle"))
    );
    // a massless tool (a marker frame) is allowed and changes no body
    let marker = arm.with_tool("ee", "marker", &x, &Inertia::zero()).unwrap();
    assert_eq!(marker.joints(), arm.joints());
    // the model given is not changed
    assert!(arm.frame_id("disc").is_err());
}
