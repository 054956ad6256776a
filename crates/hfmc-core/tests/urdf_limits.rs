//! Hostile and real-world URDFs: the loader's size limits ([`UrdfLimits`]), documents that
//! used to overflow the stack (deep nesting, markup hidden in a `<!DOCTYPE>`), huge
//! attributes and long chains, and the inertia policy ([`InertiaCheck`]) on inertias that
//! break the triangle inequality (example-robot-data's Allegro hand when
//! `EXAMPLE_ROBOT_DATA_DIR` is set).
//!
//! The hostile documents are loaded on a thread with a small stack ([`SMALL_STACK`]): a
//! recursion that grows with the input would overflow it long before the 8 MB of a main
//! thread, and abort the test binary (which fails the run: an abort is never a pass).

use std::path::PathBuf;

use hfmc_core::algorithms;
use hfmc_core::urdf::{InertiaCheck, UrdfLimits, UrdfOptions, from_urdf_file, from_urdf_str};
use hfmc_core::{Data, Error, Model};
use nalgebra::{DVector, Matrix3};

/// 256 KiB: a tenth of a test thread's default stack, a thirty-second of a main thread's.
const SMALL_STACK: usize = 256 << 10;

/// Runs `f` on a thread with [`SMALL_STACK`].
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(SMALL_STACK)
        .spawn(f)
        .expect("spawn")
        .join()
        .expect("the loader panicked")
}

fn load(xml: String, options: UrdfOptions) -> Result<Model, Error> {
    on_small_stack(move || from_urdf_str(&xml, &options))
}

fn default_load(xml: String) -> Result<Model, Error> {
    load(xml, UrdfOptions::default())
}

/// `<robot name="x"><link name="l"/><a><a>…</a></a></robot>` with `n` nested `<a>`.
fn nested(n: usize) -> String {
    let mut s = String::with_capacity(7 * n + 64);
    s.push_str(r#"<robot name="x"><link name="l"/>"#);
    s.push_str(&"<a>".repeat(n));
    s.push_str(&"</a>".repeat(n));
    s.push_str("</robot>");
    s
}

/// A one-joint robot that loads: base → (continuous `j`) → `arm`, with `extra` inside
/// `<robot>`.
fn pendulum_with(extra: &str) -> String {
    format!(
        r#"<robot name="p"><link name="base"/>
        <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="2"/>
          <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
        <joint name="j" type="continuous"><parent link="base"/><child link="arm"/>
          <axis xyz="0 1 0"/></joint>{extra}</robot>"#
    )
}

fn too_large(result: Result<Model, Error>) -> (&'static str, usize, usize) {
    match result {
        Err(Error::UrdfTooLarge { what, limit, got }) => (what, limit, got),
        other => panic!("expected UrdfTooLarge, got {other:?}"),
    }
}

// --- nesting ----------------------------------------------------------------------------

#[test]
fn nesting_1e5_is_refused_by_the_depth_limit() {
    // `<robot>` is depth 1, so n nested <a> reach depth n + 1
    assert_eq!(
        too_large(default_load(nested(100_000))),
        ("nesting depth", 64, 100_001)
    );
}

#[test]
fn nesting_1e6_is_refused_by_the_depth_limit() {
    assert_eq!(
        too_large(default_load(nested(1_000_000))),
        ("nesting depth", 64, 1_000_001)
    );
}

#[test]
fn nesting_at_the_limit_passes_the_limit() {
    // depth exactly 64: no limit error; the robot itself has no joint
    assert_eq!(default_load(nested(63)), Err(Error::NoDof));
    assert_eq!(
        too_large(default_load(nested(64))),
        ("nesting depth", 64, 65)
    );
}

/// The recursion that crashed (urdf-rs's XML parser and serde deserialiser, once per level)
/// never sees the user's nesting, even with the limits lifted: urdf-rs reads a copy at most
/// five levels deep. 10⁵ levels under `<robot>` and inside a `<joint>`, on a 256 KiB stack.
#[test]
fn deep_nesting_does_not_reach_urdf_rs_even_with_the_limits_lifted() {
    let lifted = UrdfOptions {
        limits: UrdfLimits {
            max_depth: usize::MAX,
            ..UrdfLimits::default()
        },
        ..UrdfOptions::default()
    };
    assert_eq!(load(nested(100_000), lifted.clone()), Err(Error::NoDof));
    let deep = format!("{}{}", "<a>".repeat(100_000), "</a>".repeat(100_000));
    let in_joint = pendulum_with("").replace("<axis", &format!("{deep}<axis"));
    let m = load(in_joint, lifted).unwrap();
    assert_eq!(m.joint_names(), ["j"]);
}

/// roxmltree (the strict pre-pass) keeps markup inside a `<!DOCTYPE>` entity as entity text;
/// urdf-rs's own XML parser ends the DOCTYPE at its first `>` and reads the rest as
/// elements. 10⁵ nested elements hidden there used to reach urdf-rs's recursion past every
/// check; now urdf-rs never sees the raw text.
#[test]
fn markup_hidden_in_a_doctype_does_not_reach_urdf_rs() {
    let hidden = format!("{}{}", "<a>".repeat(100_000), "</a>".repeat(100_000));
    let xml = format!(
        "<!DOCTYPE robot [<!ENTITY hidden \"{hidden}\">]>{}",
        pendulum_with("")
    );
    let m = default_load(xml).unwrap();
    assert_eq!(m.joint_names(), ["j"]);
}

// --- size, elements, attributes, nodes ------------------------------------------------------

/// A 50 MB attribute (on an element hfmc does not read).
fn with_50mb_attribute() -> String {
    let big = "x".repeat(50_000_000);
    pendulum_with(&format!(r#"<gazebo reference="{big}"/>"#))
}

#[test]
fn a_50mb_attribute_is_refused_by_the_size_limit() {
    let xml = with_50mb_attribute();
    let len = xml.len();
    assert_eq!(
        too_large(default_load(xml)),
        ("document size in bytes", 32 << 20, len)
    );
}

#[test]
fn a_50mb_attribute_within_raised_limits_loads_or_is_a_typed_error() {
    let raised = UrdfOptions {
        limits: UrdfLimits {
            max_bytes: 64 << 20,
            ..UrdfLimits::default()
        },
        ..UrdfOptions::default()
    };
    // on an element hfmc ignores: loads
    let m = load(with_50mb_attribute(), raised.clone()).unwrap();
    assert_eq!(m.joint_names(), ["j"]);
    // as a number list: the error quotes 64 characters of it and its length, not 50 MB
    let numbers = "0 ".repeat(25_000_000);
    let xml = pendulum_with("").replace(r#"xyz="0.5 0 0""#, &format!(r#"xyz="{numbers}""#));
    match load(xml, raised) {
        Err(Error::InvalidNumber {
            element,
            attribute,
            value,
            expected: 3,
        }) => {
            assert_eq!(element, "link 'arm'");
            assert_eq!(attribute, "inertial origin xyz");
            assert!(value.len() < 200, "{} bytes quoted", value.len());
            assert!(value.ends_with("(50000000 bytes in all)"), "{value}");
        }
        other => panic!("expected InvalidNumber, got {other:?}"),
    }
}

#[test]
fn element_count_limit() {
    let many = "<a/>".repeat(1_000_000);
    // robot, base, arm, inertial, origin, mass, inertia, joint, parent, child, axis: 11 more
    assert_eq!(
        too_large(default_load(pendulum_with(&many))),
        ("element count", 1_000_000, 1_000_011)
    );
    let fewer = UrdfOptions {
        limits: UrdfLimits {
            max_elements: 11,
            ..UrdfLimits::default()
        },
        ..UrdfOptions::default()
    };
    assert!(load(pendulum_with(""), fewer.clone()).is_ok());
    assert_eq!(
        too_large(load(pendulum_with("<a/>"), fewer)),
        ("element count", 11, 12)
    );
}

#[test]
fn attribute_count_limit() {
    let attrs: String = (0..300).map(|k| format!(r#" a{k}="1""#)).collect();
    assert_eq!(
        too_large(default_load(pendulum_with(&format!("<gazebo{attrs}/>")))),
        ("attributes on one element", 256, 300)
    );
}

/// Quotes, comments, CDATA and processing instructions are not markup: `>` and `/>` inside
/// them change no count.
#[test]
fn limits_count_elements_not_look_alikes() {
    let tricky =
        r#"<!-- <a><a><a> --><?pi <a><a> ?><gazebo v="/> &lt;a> >"><![CDATA[<a><a><a>]]></gazebo>"#;
    let exact = UrdfOptions {
        limits: UrdfLimits {
            max_depth: 3,     // robot / link / inertial, robot / gazebo
            max_elements: 12, // the pendulum's 11 and <gazebo>
            max_attributes: 6,
            ..UrdfLimits::default()
        },
        ..UrdfOptions::default()
    };
    // max_depth 3 would be exceeded by robot/link/inertial/mass (depth 4): raise it to 4
    let exact = UrdfOptions {
        limits: UrdfLimits {
            max_depth: 4,
            ..exact.limits
        },
        ..exact
    };
    let m = load(pendulum_with(tricky), exact.clone()).unwrap();
    assert_eq!(m.joint_names(), ["j"]);
    let one_less = UrdfOptions {
        limits: UrdfLimits {
            max_elements: 11,
            ..exact.limits
        },
        ..exact
    };
    assert_eq!(
        too_large(load(pendulum_with(tricky), one_less)),
        ("element count", 11, 12)
    );
}

/// Entity references expand into nodes the lexical scan cannot count: roxmltree's node
/// limit (4 · max_elements + 16) stops the expansion.
#[test]
fn entity_expansion_is_capped_by_the_node_limit() {
    let tens = "<b/>".repeat(100);
    let refs = "&e;".repeat(100); // 10⁴ <b/> after expansion
    let xml = format!(
        "<!DOCTYPE robot [<!ENTITY e \"{tens}\">]>{}",
        pendulum_with(&format!("<gazebo>{refs}</gazebo>"))
    );
    let small = UrdfOptions {
        limits: UrdfLimits {
            max_elements: 1000,
            ..UrdfLimits::default()
        },
        ..UrdfOptions::default()
    };
    assert_eq!(
        too_large(load(xml.clone(), small)),
        ("XML node count (entity references expanded)", 4016, 4017)
    );
    // within the default limits the same document loads
    assert_eq!(default_load(xml).unwrap().joint_names(), ["j"]);
}

// --- long chains ------------------------------------------------------------------------

const CHAIN: usize = 100_000;
const DX: f64 = 1e-3;
const MASS: f64 = 0.01;
/// Each link's rotational inertia about its centre (a small sphere).
const I0: f64 = 1e-6;

/// base → (revolute `j0` about y) → `l0` → (`kind` joints `j1 … jn`, each 1 mm along x) →
/// `l1 … ln`, every `lk` a 10 g ball at its origin. Lean (4 elements a link, 4 a fixed joint,
/// 5 a continuous one), so that 10⁵ links stay within the element limit.
fn chain(n: usize, kind: &str) -> String {
    let mut s = String::with_capacity(300 * n);
    s.push_str(r#"<robot name="chain"><link name="base"/>"#);
    for k in 0..=n {
        s.push_str(&format!(
            r#"<link name="l{k}"><inertial><mass value="{MASS}"/><inertia ixx="{I0}" ixy="0" ixz="0" iyy="{I0}" iyz="0" izz="{I0}"/></inertial></link>"#
        ));
    }
    s.push_str(
        r#"<joint name="j0" type="revolute"><parent link="base"/><child link="l0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>"#,
    );
    let axis = if kind == "fixed" {
        ""
    } else {
        r#"<axis xyz="0 1 0"/>"#
    };
    for k in 1..=n {
        s.push_str(&format!(
            r#"<joint name="j{k}" type="{kind}"><origin xyz="{DX} 0 0"/><parent link="l{p}"/><child link="l{k}"/>{axis}</joint>"#,
            p = k - 1
        ));
    }
    s.push_str("</robot>");
    s
}

/// 10⁵ links fixed in a chain load as one body with 10⁵ + 2 frames, and every algorithm
/// runs on a 256 KiB stack (the tree walks are loops). Checked against the closed form of
/// balls of mass m and inertia I₀ at x_k = k·dx on a pendulum about y:
/// M = m dx² Σk² + (n + 1) I₀, N(q) = −m g dx Σk cos q, the last frame at
/// (n dx cos q, 0, −n dx sin q).
#[test]
fn fixed_chain_of_1e5_links_loads_and_every_algorithm_runs() {
    let xml = chain(CHAIN, "fixed");
    let m = load(xml, UrdfOptions::default()).unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.frames().len(), CHAIN + 2);
    let n = CHAIN as f64;
    let g = 9.81;
    let q = 0.3_f64;
    let out = on_small_stack(move || {
        let mut d = Data::new(&m);
        let (qv, v, a, tau) = ([q], [0.7], [0.2], [1.5]);
        let tip = m.frame_id(&format!("l{CHAIN}")).unwrap();
        let mass = algorithms::mass_matrix(&m, &mut d, &qv).unwrap()[(0, 0)];
        let grav = algorithms::gravity(&m, &mut d, &qv).unwrap()[0];
        let rnea = algorithms::rnea(&m, &mut d, &qv, &v, &a).unwrap()[0];
        let nle = algorithms::nonlinear_effects(&m, &mut d, &qv, &v).unwrap()[0];
        let cor = algorithms::coriolis_matrix(&m, &mut d, &qv, &v).unwrap()[(0, 0)];
        let qdd = algorithms::forward_dynamics(&m, &mut d, &qv, &v, &tau).unwrap()[0];
        let pose = algorithms::frame_pose(&m, &mut d, &qv, tip).unwrap();
        let jac = algorithms::frame_jacobian(&m, &mut d, &qv, tip)
            .unwrap()
            .clone();
        let jdqd = algorithms::frame_jdot_qdot(&m, &mut d, &qv, &v, tip).unwrap();
        let twist = algorithms::frame_velocity(&m, &mut d, &qv, &v, tip).unwrap();
        (mass, grav, rnea, nle, cor, qdd, pose, jac, jdqd, twist)
    });
    let (mass, grav, rnea, nle, cor, qdd, pose, jac, jdqd, twist) = out;
    // Σ_{k=0}^{n} k² and Σ k
    let sum_k2 = n * (n + 1.0) * (2.0 * n + 1.0) / 6.0;
    let sum_k = n * (n + 1.0) / 2.0;
    let m_exact = MASS * DX * DX * sum_k2 + (n + 1.0) * I0;
    let n_exact = -MASS * g * DX * sum_k * q.cos();
    // 10⁵ placements composed one after another: round-off grows like n·ε ≈ 2e-11
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    let tol = 1e-9;
    assert!(rel(mass, m_exact) < tol, "M = {mass}, exact {m_exact}");
    assert!(rel(grav, n_exact) < tol, "N = {grav}, exact {n_exact}");
    // one coordinate: C = 0 (M is constant), rnea = M a + N, nle = N, qdd = (τ − N) / M
    assert!(cor.abs() < tol * m_exact, "C = {cor}");
    assert!(rel(rnea, m_exact * 0.2 + n_exact) < tol);
    assert!(rel(nle, n_exact) < tol);
    assert!(rel(qdd, (1.5 - n_exact) / m_exact) < tol);
    let reach = n * DX;
    let p = pose.trans;
    assert!((p - nalgebra::Vector3::new(reach * q.cos(), 0.0, -reach * q.sin())).norm() < tol);
    // in the tip frame (rotated by q about y like the body): v = ω × r, ω = (0, 0.7, 0)
    let v_exact = nalgebra::Vector3::new(0.0, 0.0, -0.7 * reach);
    assert!((twist.lin - v_exact).norm() < tol * reach);
    assert!((twist.ang - nalgebra::Vector3::new(0.0, 0.7, 0.0)).norm() < tol);
    assert!((jac[(2, 0)] + reach).abs() < tol * reach && (jac[(4, 0)] - 1.0).abs() < tol);
    // one joint: the tip's twist in its own frame does not depend on q, so J̇ q̇ = 0 (the
    // spatial acceleration, Pinocchio's LOCAL; the centripetal term is not part of it)
    assert!(jdqd.norm() < tol * reach, "{jdqd:?}");
}

#[test]
fn moving_chain_of_1e5_links_is_refused_by_the_dof_limit() {
    assert_eq!(
        too_large(default_load(chain(CHAIN, "continuous"))),
        ("degrees of freedom", 1000, CHAIN + 1)
    );
}

#[test]
fn dof_limit_counts_moving_unlocked_joints() {
    let options = |max_dof, locks: &[&str]| UrdfOptions {
        lock_joints: locks.iter().map(|j| (j.to_string(), 0.0)).collect(),
        limits: UrdfLimits {
            max_dof,
            ..UrdfLimits::default()
        },
        ..UrdfOptions::default()
    };
    // 21 moving joints
    assert_eq!(
        load(chain(20, "continuous"), options(21, &[]))
            .unwrap()
            .dof(),
        21
    );
    assert_eq!(
        too_large(load(chain(20, "continuous"), options(20, &[]))),
        ("degrees of freedom", 20, 21)
    );
    // a locked joint is no degree of freedom
    assert_eq!(
        load(chain(20, "continuous"), options(20, &["j20"]))
            .unwrap()
            .dof(),
        20
    );
}

// --- inertias that break the triangle inequality -----------------------------------------

/// base → (continuous `j1`) → `a` → (fixed `f`) → `tip`, with the given inertia on `a` and
/// on `tip`.
fn arm_with(a_inertia: &str, tip_inertia: &str) -> String {
    format!(
        r#"<robot name="r"><link name="base"/>
        <link name="a"><inertial><mass value="1"/><inertia {a_inertia}/></inertial></link>
        <link name="tip"><inertial><origin xyz="0.2 0 0"/><mass value="0.5"/><inertia {tip_inertia}/></inertial></link>
        <joint name="j1" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint>
        <joint name="f" type="fixed"><origin xyz="0.3 0 0"/><parent link="a"/><child link="tip"/></joint>
        </robot>"#
    )
}

const GOOD: &str = r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01""#;
/// Positive definite, 1 > 0.1 + 0.1.
const TRIANGLE: &str = r#"ixx="1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1""#;
/// A negative principal moment.
const NOT_PSD: &str = r#"ixx="0.1" ixy="0" ixz="0" iyy="-0.1" iyz="0" izz="0.1""#;

fn strict() -> UrdfOptions {
    UrdfOptions {
        inertia: InertiaCheck::Strict,
        ..UrdfOptions::default()
    }
}

#[test]
fn triangle_inequality_warns_by_default_and_keeps_the_values() {
    let m = default_load(arm_with(TRIANGLE, GOOD)).unwrap();
    assert_eq!(m.warnings().len(), 1, "{:?}", m.warnings());
    let w = &m.warnings()[0];
    assert!(w.starts_with("link 'a': "), "{w}");
    assert!(w.contains("triangle inequality"), "{w}");
    // kept as written: the body's inertia is a's plus tip's moved 0.5 m out along x
    let body = m.joints()[0].inertia;
    assert_eq!(body.mass, 1.5);
    let strict_model = {
        // the same robot with a's inertia as its clean twin, to isolate tip's contribution
        let clean = default_load(arm_with(GOOD, GOOD)).unwrap();
        assert!(clean.warnings().is_empty());
        clean.joints()[0].inertia
    };
    // the combined inertia about the common centre of mass differs only by a's own term
    let diff = body.inertia - strict_model.inertia;
    let expected = Matrix3::from_diagonal(&nalgebra::Vector3::new(0.99, 0.09, 0.09));
    assert!((diff - expected).norm() < 1e-12, "{diff}");
}

#[test]
fn triangle_inequality_on_a_merged_fixed_link_names_that_link() {
    let m = default_load(arm_with(GOOD, TRIANGLE)).unwrap();
    assert_eq!(m.warnings().len(), 1, "{:?}", m.warnings());
    assert!(
        m.warnings()[0].starts_with("link 'tip': "),
        "{:?}",
        m.warnings()
    );
}

#[test]
fn triangle_inequality_is_refused_when_strict() {
    for (a, tip, link) in [(TRIANGLE, GOOD, "a"), (GOOD, TRIANGLE, "tip")] {
        match load(arm_with(a, tip), strict()) {
            Err(Error::InvalidInertia { link: l, reason }) => {
                assert_eq!(l, link);
                assert!(reason.contains("triangle inequality"), "{reason}");
            }
            other => panic!("expected InvalidInertia, got {other:?}"),
        }
    }
}

#[test]
fn not_positive_semidefinite_is_refused_in_both_modes() {
    for options in [UrdfOptions::default(), strict()] {
        for (a, tip, link) in [(NOT_PSD, GOOD, "a"), (GOOD, NOT_PSD, "tip")] {
            match load(arm_with(a, tip), options.clone()) {
                Err(Error::InvalidInertia { link: l, reason }) => {
                    assert_eq!(l, link);
                    assert!(reason.contains("not positive semidefinite"), "{reason}");
                }
                other => panic!("expected InvalidInertia, got {other:?}"),
            }
        }
    }
}

#[test]
fn a_clean_model_has_no_warnings() {
    assert!(
        default_load(arm_with(GOOD, GOOD))
            .unwrap()
            .warnings()
            .is_empty()
    );
}

// --- example-robot-data's Allegro hand ----------------------------------------------------

/// example-robot-data's `robots/` folder: `None` (skip, with a note) when
/// `EXAMPLE_ROBOT_DATA_DIR` is unset, except under `CI=true`, where a missing folder fails.
fn example_robot_data() -> Option<PathBuf> {
    match std::env::var_os("EXAMPLE_ROBOT_DATA_DIR") {
        Some(dir) => Some(PathBuf::from(dir)),
        None if std::env::var("CI").as_deref() == Ok("true") => {
            panic!("EXAMPLE_ROBOT_DATA_DIR is not set, and CI=true: the Allegro test must run")
        }
        None => {
            eprintln!("skipped: EXAMPLE_ROBOT_DATA_DIR is not set");
            None
        }
    }
}

const ALLEGRO: &str = "allegro_hand_description/urdf/allegro_right_hand.urdf";

/// The Allegro hand's `link_3.0`, `link_7.0`, `link_11.0` and `link_15.0` have positive
/// definite inertias whose largest principal moment exceeds the sum of the others by
/// 1.5e-6 (out of 7.3e-6; 8.4e-6 out of 4.4e-5 for `link_15.0`).
#[test]
fn allegro_hand_loads_with_warnings_and_strict_refuses_it() {
    let Some(dir) = example_robot_data() else {
        return;
    };
    let path = dir.join(ALLEGRO);
    let m = from_urdf_file(&path, &UrdfOptions::default()).unwrap();
    assert_eq!(m.dof(), 16);
    let warned: Vec<&str> = m
        .warnings()
        .iter()
        .map(|w| w.split('\'').nth(1).unwrap())
        .collect();
    assert_eq!(warned, ["link_3.0", "link_7.0", "link_11.0", "link_15.0"]);
    // the values are kept: the mass matrix is that of the file's inertias (checked against
    // Pinocchio in python/tests/test_urdf_hardening.py); here it must be positive definite
    let mut d = Data::new(&m);
    let q = DVector::from_element(16, 0.1);
    let tau = DVector::from_element(16, 0.01);
    let v = DVector::zeros(16);
    let qdd = algorithms::forward_dynamics(&m, &mut d, q.as_slice(), v.as_slice(), tau.as_slice())
        .unwrap();
    assert!(qdd.iter().all(|x| x.is_finite()));
    match from_urdf_file(&path, &strict()) {
        Err(Error::InvalidInertia { link, reason }) => {
            assert_eq!(link, "link_3.0");
            assert!(reason.contains("triangle inequality"), "{reason}");
        }
        other => panic!("expected InvalidInertia, got {other:?}"),
    }
}

// --- files ------------------------------------------------------------------------------

#[test]
fn a_file_beyond_the_size_limit_is_not_read_whole() {
    let small = UrdfOptions {
        limits: UrdfLimits {
            max_bytes: 100,
            ..UrdfLimits::default()
        },
        ..UrdfOptions::default()
    };
    let dir = std::env::temp_dir().join(format!("hfmc-urdf-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("big.urdf");
    let xml = pendulum_with("");
    std::fs::write(&path, &xml).unwrap();
    assert_eq!(
        too_large(from_urdf_file(&path, &small)),
        ("document size in bytes", 100, xml.len())
    );
    assert!(from_urdf_file(&path, &UrdfOptions::default()).is_ok());
    // an endless file: refused after max_bytes + 1 bytes
    if std::path::Path::new("/dev/zero").exists() {
        let (what, limit, got) = too_large(from_urdf_file("/dev/zero", &small));
        assert_eq!((what, limit), ("document size in bytes", 100));
        assert!(got > 100);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
