//! URDF `<visual>` elements: shapes, placements (through fixed joints), colours, mesh
//! resolution and the strict errors that name the link.

use crate::common;

use hfmc_core::urdf::{UrdfOptions, from_urdf_file, from_urdf_str};
use hfmc_core::{Error, VisualGeometry};
use nalgebra::Vector3;

const INERTIAL: &str = r#"<inertial><mass value="1"/>
  <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

fn arm(visuals_b: &str, tail: &str) -> String {
    format!(
        r#"<robot name="v">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <link name="base"><visual><geometry><box size="0.2 0.3 0.1"/></geometry></visual></link>
  <link name="b">{INERTIAL}{visuals_b}</link>
  <link name="tip"><visual><origin xyz="0 0 0.05" rpy="0 0 1.5707963267948966"/>
    <geometry><sphere radius="0.02"/></geometry><material name="grey"/></visual></link>
  <joint name="j" type="revolute"><origin xyz="0 0 0.1"/><parent link="base"/><child link="b"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="fix" type="fixed"><origin xyz="0.3 0 0"/><parent link="b"/><child link="tip"/></joint>
  {tail}
</robot>"#
    )
}

#[test]
fn shapes_placements_and_colours() {
    let xml = arm(
        r#"<visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
           <geometry><cylinder radius="0.03" length="0.3"/></geometry>
           <material name="inline"><color rgba="1 0 0 0.5"/></material></visual>
           <visual><geometry><mesh filename="meshes/b.stl" scale="0.001 0.001 0.001"/></geometry></visual>"#,
        "",
    );
    let m = from_urdf_str(&xml, &UrdfOptions::default()).unwrap();
    let v = m.visuals();
    assert_eq!(v.len(), 4, "{v:?}");
    // the base's box on the base, at the identity
    assert_eq!(v[0].link, "base");
    assert_eq!(v[0].body, None);
    assert_eq!(
        v[0].geometry,
        VisualGeometry::Box {
            size: [0.2, 0.3, 0.1]
        }
    );
    assert_eq!(v[0].color, None);
    // the cylinder of b, its own origin, an inline colour
    assert_eq!(v[1].body, Some(0));
    assert_eq!(
        v[1].geometry,
        VisualGeometry::Cylinder {
            radius: 0.03,
            length: 0.3
        }
    );
    assert_eq!(v[1].color, Some([1.0, 0.0, 0.0, 0.5]));
    assert!((v[1].body_from_visual.trans - Vector3::new(0.15, 0.0, 0.0)).norm() < 1e-15);
    // its axis (visual z) along the body's x: rpy = (0, π/2, 0)
    let z = v[1].body_from_visual.rot.column(2).into_owned();
    assert!((z - Vector3::x()).norm() < 1e-15, "{z}");
    // a mesh from a URDF given as text: no directory to resolve it against
    match &v[2].geometry {
        VisualGeometry::Mesh {
            filename,
            path,
            scale,
        } => {
            assert_eq!(filename, "meshes/b.stl");
            assert_eq!(path, &None);
            assert_eq!(scale, &[0.001; 3]);
        }
        g => panic!("{g:?}"),
    }
    // tip is fixed to b: its sphere is carried to body 0 at fix's origin + its own
    assert_eq!(v[3].link, "tip");
    assert_eq!(v[3].body, Some(0));
    assert!((v[3].body_from_visual.trans - Vector3::new(0.3, 0.0, 0.05)).norm() < 1e-15);
    let x = v[3].body_from_visual.rot.column(0).into_owned();
    assert!((x - Vector3::y()).norm() < 1e-15, "{x}");
    // the colour by name from the robot-level material
    assert_eq!(v[3].color, Some([0.5, 0.5, 0.5, 1.0]));
}

#[test]
fn meshes_resolve_relative_and_package_paths() {
    let dir = std::env::temp_dir().join(format!("hfmc-visuals-{}", std::process::id()));
    let pkg = dir.join("my_pkg");
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    std::fs::write(pkg.join("meshes/b.stl"), b"solid b\nendsolid b\n").unwrap();
    let xml = arm(
        r#"<visual><geometry><mesh filename="../meshes/b.stl"/></geometry></visual>
           <visual><geometry><mesh filename="package://my_pkg/meshes/b.stl"/></geometry></visual>
           <visual><geometry><mesh filename="package://other_pkg/meshes/b.stl"/></geometry></visual>"#,
        "",
    );
    let urdf = pkg.join("urdf/v.urdf");
    std::fs::write(&urdf, &xml).unwrap();
    let paths = |opts: &UrdfOptions| -> Vec<Option<std::path::PathBuf>> {
        from_urdf_file(&urdf, opts)
            .unwrap()
            .visuals()
            .iter()
            .filter_map(|v| match &v.geometry {
                VisualGeometry::Mesh { path, .. } => Some(path.clone()),
                _ => None,
            })
            .collect()
    };
    let found = paths(&UrdfOptions::default());
    // relative to the URDF's directory; package:// through the ancestor named my_pkg
    assert!(
        found[0].as_ref().unwrap().ends_with("urdf/../meshes/b.stl"),
        "{found:?}"
    );
    assert_eq!(
        found[1].as_deref(),
        Some(pkg.join("meshes/b.stl").as_path())
    );
    assert_eq!(found[2], None, "other_pkg is nowhere");
    // a user's package directory: D/PKG/REST or D/REST
    let other = dir.join("elsewhere/other_pkg");
    std::fs::create_dir_all(other.join("meshes")).unwrap();
    std::fs::write(other.join("meshes/b.stl"), b"solid b\nendsolid b\n").unwrap();
    let opts = UrdfOptions {
        package_dirs: vec![dir.join("elsewhere")],
        ..UrdfOptions::default()
    };
    assert_eq!(
        paths(&opts)[2].as_deref(),
        Some(other.join("meshes/b.stl").as_path())
    );
    let opts = UrdfOptions {
        package_dirs: vec![other.clone()],
        ..UrdfOptions::default()
    };
    assert_eq!(
        paths(&opts)[2].as_deref(),
        Some(other.join("meshes/b.stl").as_path())
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_visuals_name_the_link() {
    let cases = [
        (r#"<box size="0.1 0 0.1"/>"#, "box size must be > 0"),
        (r#"<box size="0.1 0.1"/>"#, "box size"),
        (r#"<box/>"#, "box size is missing"),
        (
            r#"<cylinder radius="-1" length="1"/>"#,
            "cylinder radius must be > 0",
        ),
        (r#"<cylinder radius="1"/>"#, "cylinder length is missing"),
        (r#"<sphere radius="nan"/>"#, "sphere radius"),
        (r#"<mesh filename=""/>"#, "mesh filename is missing"),
        (
            r#"<mesh filename="a.stl" scale="1 1 0"/>"#,
            "mesh scale must be > 0",
        ),
    ];
    for (geometry, expected) in cases {
        let xml = arm(
            &format!("<visual><geometry>{geometry}</geometry></visual>"),
            "",
        );
        let e = from_urdf_str(&xml, &UrdfOptions::default()).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("link 'b' visual 0"), "{geometry}: {text}");
        assert!(text.contains(expected), "{geometry}: {text}");
        assert!(
            matches!(
                e,
                Error::InvalidVisual { .. }
                    | Error::InvalidNumber { .. }
                    | Error::NonFiniteModel { .. }
            ),
            "{e:?}"
        );
    }
    let xml = arm(
        r#"<visual><origin xyz="0 0 x"/><geometry><sphere radius="1"/></geometry></visual>"#,
        "",
    );
    let e = from_urdf_str(&xml, &UrdfOptions::default()).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidNumber { element, .. } if element == "link 'b' visual 0"),
        "{e:?}"
    );
    let xml = arm(
        r#"<visual><geometry><sphere radius="1"/></geometry>
           <material name="m"><color rgba="1 0 0 2"/></material></visual>"#,
        "",
    );
    let e = from_urdf_str(&xml, &UrdfOptions::default()).unwrap_err();
    assert!(e.to_string().contains("rgba must lie in [0, 1]"), "{e}");
}

#[test]
fn example_robot_meshes_are_found() {
    let Some(dir) = std::env::var_os("EXAMPLE_ROBOT_DATA_DIR") else {
        // common::example_robot reports the skip (and fails under CI)
        let _ = common::example_robot("ur_description/urdf/ur5_robot.urdf");
        return;
    };
    for urdf in [
        "ur_description/urdf/ur5_robot.urdf",
        "panda_description/urdf/panda.urdf",
    ] {
        let path = std::path::Path::new(&dir).join(urdf);
        let m = from_urdf_file(&path, &UrdfOptions::default()).unwrap();
        let meshes: Vec<_> = m
            .visuals()
            .iter()
            .filter_map(|v| match &v.geometry {
                VisualGeometry::Mesh { path, filename, .. } => Some((filename, path)),
                _ => None,
            })
            .collect();
        assert!(meshes.len() >= 7, "{urdf}: {meshes:?}");
        for (filename, path) in meshes {
            let p = path
                .as_ref()
                .unwrap_or_else(|| panic!("{urdf}: {filename} not found"));
            assert!(p.is_file());
        }
    }
}
