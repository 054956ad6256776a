//! Bad URDFs: one test per case, each checking the exact error and what it names.

use hfmc_core::Error;
use hfmc_core::urdf::{InertiaCheck, MimicPolicy, UrdfOptions, from_urdf_file, from_urdf_str};

/// A link with a unit-ish inertia.
fn link(name: &str) -> String {
    format!(
        r#"<link name="{name}"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#
    )
}

/// A link with the given inertial body (mass and inertia elements).
fn link_with(name: &str, mass: &str, inertia: &str) -> String {
    format!(
        r#"<link name="{name}"><inertial><mass value="{mass}"/><inertia {inertia}/></inertial>
        </link>"#
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
        <axis xyz="0 0 1"/></joint>"#
    )
}

fn robot(parts: &[String]) -> String {
    format!("<robot name=\"bad\">{}</robot>", parts.concat())
}

fn load(xml: &str) -> Result<hfmc_core::Model, Error> {
    from_urdf_str(xml, &UrdfOptions::default())
}

/// base → a (continuous j1) → b (continuous j2), with b's joint given as `j2`.
fn chain_with(j2: &str) -> String {
    robot(&[
        "<link name=\"base\"/>".into(),
        link("a"),
        link("b"),
        joint("j1", "continuous", "base", "a"),
        j2.into(),
    ])
}

#[test]
fn floating_joint() {
    let xml = chain_with(&joint("free", "floating", "a", "b"));
    assert_eq!(
        load(&xml),
        Err(Error::UnsupportedJoint {
            joint: "free".into(),
            kind: "floating".into()
        })
    );
}

#[test]
fn planar_joint() {
    let xml = chain_with(&joint("slide", "planar", "a", "b"));
    assert_eq!(
        load(&xml),
        Err(Error::UnsupportedJoint {
            joint: "slide".into(),
            kind: "planar".into()
        })
    );
}

#[test]
fn closed_loop() {
    // b is the child of j2 (from a) and of j3 (from base)
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link("a"),
        link("b"),
        joint("j1", "continuous", "base", "a"),
        joint("j2", "continuous", "a", "b"),
        joint("j3", "continuous", "base", "b"),
    ]);
    assert_eq!(
        load(&xml),
        Err(Error::ClosedLoop {
            link: "b".into(),
            joints: "j2, j3".into()
        })
    );
}

#[test]
fn cycle_away_from_the_root() {
    // b → c → b: each has one parent, but neither hangs from the root
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link("a"),
        link("b"),
        link("c"),
        joint("j1", "continuous", "base", "a"),
        joint("jb", "continuous", "c", "b"),
        joint("jc", "continuous", "b", "c"),
    ]);
    match load(&xml) {
        Err(Error::ClosedLoop { link, joints }) => {
            assert!(link == "b" || link == "c", "{link}");
            assert!(joints.contains("jb") && joints.contains("jc"), "{joints}");
        }
        other => panic!("expected ClosedLoop, got {other:?}"),
    }
}

#[test]
fn several_roots() {
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link("a"),
        link("stray"),
        joint("j1", "continuous", "base", "a"),
    ]);
    assert_eq!(
        load(&xml),
        Err(Error::MultipleRoots {
            links: "base, stray".into()
        })
    );
}

#[test]
fn no_root() {
    let xml = robot(&[
        link("a"),
        link("b"),
        joint("ab", "continuous", "a", "b"),
        joint("ba", "continuous", "b", "a"),
    ]);
    assert_eq!(load(&xml), Err(Error::NoRoot));
}

#[test]
fn missing_parent() {
    let xml = chain_with(&joint("j2", "continuous", "ghost", "b"));
    assert_eq!(
        load(&xml),
        Err(Error::MissingLink {
            joint: "j2".into(),
            role: "parent",
            link: "ghost".into()
        })
    );
}

#[test]
fn missing_child() {
    let xml = chain_with(&joint("j2", "continuous", "a", "ghost"));
    assert_eq!(
        load(&xml),
        Err(Error::MissingLink {
            joint: "j2".into(),
            role: "child",
            link: "ghost".into()
        })
    );
}

#[test]
fn duplicate_link_name() {
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link("a"),
        link("a"),
        joint("j1", "continuous", "base", "a"),
    ]);
    assert_eq!(
        load(&xml),
        Err(Error::DuplicateName {
            kind: "link",
            name: "a".into()
        })
    );
}

#[test]
fn duplicate_joint_name() {
    let xml = chain_with(&joint("j1", "continuous", "a", "b"));
    assert_eq!(
        load(&xml),
        Err(Error::DuplicateName {
            kind: "joint",
            name: "j1".into()
        })
    );
}

#[test]
fn zero_axis() {
    let xml = chain_with(&joint("j2", "continuous", "a", "b").replace("0 0 1", "0 0 0"));
    assert_eq!(load(&xml), Err(Error::ZeroAxis { joint: "j2".into() }));
}

#[test]
fn nan_in_an_origin() {
    let j2 = r#"<joint name="j2" type="continuous"><origin xyz="0 NaN 0.3" rpy="0 0 0"/>
        <parent link="a"/><child link="b"/></joint>"#;
    assert_eq!(
        load(&chain_with(j2)),
        Err(Error::NonFiniteModel {
            what: "origin xyz".into(),
            element: "joint 'j2'".into()
        })
    );
}

#[test]
fn inf_in_an_inertia() {
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link_with(
            "a",
            "1",
            r#"ixx="0.1" ixy="0" ixz="0" iyy="inf" iyz="0" izz="0.1""#,
        ),
        joint("j1", "continuous", "base", "a"),
    ]);
    assert_eq!(
        load(&xml),
        Err(Error::NonFiniteModel {
            what: "inertia iyy".into(),
            element: "link 'a'".into()
        })
    );
}

#[test]
fn nan_in_a_mass() {
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link_with(
            "a",
            "NaN",
            r#"ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1""#,
        ),
        joint("j1", "continuous", "base", "a"),
    ]);
    assert_eq!(
        load(&xml),
        Err(Error::NonFiniteModel {
            what: "mass value".into(),
            element: "link 'a'".into()
        })
    );
}

#[test]
fn junk_inside_a_number_list() {
    // urdf-rs alone would read this as rpy = (0, 0, 1)
    let j2 = r#"<joint name="j2" type="continuous"><origin xyz="0 0 0" rpy="0 abc 0 1"/>
        <parent link="a"/><child link="b"/></joint>"#;
    assert_eq!(
        load(&chain_with(j2)),
        Err(Error::InvalidNumber {
            element: "joint 'j2'".into(),
            attribute: "origin rpy".into(),
            value: "0 abc 0 1".into(),
            expected: 3
        })
    );
}

#[test]
fn negative_mass() {
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link_with(
            "a",
            "-1.5",
            r#"ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1""#,
        ),
        joint("j1", "continuous", "base", "a"),
    ]);
    assert_eq!(
        load(&xml),
        Err(Error::NegativeMass {
            link: "a".into(),
            mass: -1.5
        })
    );
}

#[test]
fn inertia_not_positive_semidefinite() {
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link("a"),
        link_with(
            "b",
            "1",
            r#"ixx="0.1" ixy="0" ixz="0" iyy="-0.1" iyz="0" izz="0.1""#,
        ),
        joint("j1", "continuous", "base", "a"),
        joint("j2", "continuous", "a", "b"),
    ]);
    match load(&xml) {
        Err(Error::InvalidInertia { link, reason }) => {
            assert_eq!(link, "b");
            assert!(reason.contains("positive semidefinite"), "{reason}");
        }
        other => panic!("expected InvalidInertia, got {other:?}"),
    }
}

#[test]
fn inertia_breaks_triangle_inequality() {
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link_with(
            "a",
            "1",
            r#"ixx="1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1""#,
        ),
        joint("j1", "continuous", "base", "a"),
    ]);
    // refused with the strict check (the default, InertiaCheck::Warn, loads it: see
    // urdf_limits.rs)
    let strict = UrdfOptions {
        inertia: InertiaCheck::Strict,
        ..UrdfOptions::default()
    };
    match from_urdf_str(&xml, &strict) {
        Err(Error::InvalidInertia { link, reason }) => {
            assert_eq!(link, "a");
            assert!(reason.contains("triangle"), "{reason}");
        }
        other => panic!("expected InvalidInertia, got {other:?}"),
    }
}

#[test]
fn massless_moving_subtree() {
    // b has no inertial, and nothing hangs from it
    let xml = robot(&[
        "<link name=\"base\"/>".into(),
        link("a"),
        "<link name=\"b\"/>".into(),
        joint("j1", "continuous", "base", "a"),
        joint("j2", "continuous", "a", "b"),
    ]);
    assert_eq!(
        load(&xml),
        Err(Error::MasslessSubtree { joint: "j2".into() })
    );
}

#[test]
fn mimic_refused() {
    let j2 = r#"<joint name="j2" type="continuous"><parent link="a"/><child link="b"/>
        <mimic joint="j1" multiplier="2"/></joint>"#;
    let opts = UrdfOptions {
        mimic: MimicPolicy::Error,
        ..UrdfOptions::default()
    };
    assert_eq!(
        from_urdf_str(&chain_with(j2), &opts),
        Err(Error::MimicRefused {
            joint: "j2".into(),
            mimicked: "j1".into()
        })
    );
}

#[test]
fn mimic_of_unknown_joint() {
    let j2 = r#"<joint name="j2" type="continuous"><parent link="a"/><child link="b"/>
        <mimic joint="nobody"/></joint>"#;
    assert_eq!(
        load(&chain_with(j2)),
        Err(Error::UnknownJoint {
            name: "nobody".into()
        })
    );
}

#[test]
fn unknown_lock_joints_name() {
    let xml = chain_with(&joint("j2", "continuous", "a", "b"));
    let opts = UrdfOptions {
        lock_joints: vec![("j1".into(), 0.0), ("elbow".into(), 0.5)],
        ..UrdfOptions::default()
    };
    assert_eq!(
        from_urdf_str(&xml, &opts),
        Err(Error::UnknownJoint {
            name: "elbow".into()
        })
    );
}

#[test]
fn lock_joints_named_twice_or_not_finite() {
    let xml = chain_with(&joint("j2", "continuous", "a", "b"));
    let twice = UrdfOptions {
        lock_joints: vec![("j2".into(), 0.0), ("j2".into(), 0.5)],
        ..UrdfOptions::default()
    };
    assert!(matches!(
        from_urdf_str(&xml, &twice),
        Err(Error::InvalidOption { option: "lock_joints", value, .. }) if value == "j2"
    ));
    let nan = UrdfOptions {
        lock_joints: vec![("j2".into(), f64::NAN)],
        ..UrdfOptions::default()
    };
    assert!(matches!(
        from_urdf_str(&xml, &nan),
        Err(Error::InvalidOption { option: "lock_joints", value, .. }) if value.starts_with("j2")
    ));
}

#[test]
fn malformed_xml() {
    let xml = chain_with(&joint("j2", "continuous", "a", "b")).replace("</robot>", "</robt>");
    match load(&xml) {
        Err(Error::UrdfParse { reason }) => assert!(reason.contains("malformed XML"), "{reason}"),
        other => panic!("expected UrdfParse, got {other:?}"),
    }
}

#[test]
fn missing_file() {
    let path = std::env::temp_dir().join("hfmc-no-such-robot-7c1f/none.urdf");
    match from_urdf_file(&path, &UrdfOptions::default()) {
        Err(Error::Io { path: p, reason }) => {
            assert_eq!(p, path.display().to_string());
            assert!(!reason.is_empty());
        }
        other => panic!("expected Io, got {other:?}"),
    }
}

/// Mangled variants of a valid URDF (bytes cut, characters swapped, numbers replaced) must all
/// come back as `Ok` or `Err`, never as a panic.
#[test]
fn mangled_urdfs_never_panic() {
    use rand::{Rng, SeedableRng};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/paper_arm.urdf");
    let good = std::fs::read_to_string(path).unwrap();
    assert!(load(&good).is_ok());
    let pieces = [
        "",
        "<",
        ">",
        "\"",
        "/>",
        "NaN",
        "-1",
        "1e400",
        "0 0",
        "x",
        "<link name=\"l\"/>",
        "&amp;",
        "&bogus;",
        "\u{0}",
        "joint",
        "link",
        "fixed",
        "floating",
    ];
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let chars: Vec<char> = good.chars().collect();
    for _ in 0..400 {
        let mut s = chars.clone();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(0..s.len());
            let len = rng.random_range(0..8).min(s.len() - at);
            let piece = pieces[rng.random_range(0..pieces.len())];
            s.splice(at..at + len, piece.chars());
        }
        let text: String = s.into_iter().collect();
        let _ = load(&text);
    }
}
