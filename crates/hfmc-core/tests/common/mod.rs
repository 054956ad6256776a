//! Random models and states for the tests, all from fixed seeds.
#![allow(dead_code)]

use hfmc_core::model::{Joint, JointKind, ModelBuilder};
use hfmc_core::spatial::{Inertia, Se3, axis_angle};
use hfmc_core::{Data, Model};
use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

pub mod paper_contact;

pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

pub fn unit(r: &mut StdRng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 0.2 && n < 1.0 {
            return v / n;
        }
    }
}

pub fn placement(r: &mut StdRng) -> Se3 {
    Se3::new(
        axis_angle(&unit(r), r.random_range(-3.0..3.0)),
        Vector3::new(
            r.random_range(-0.5..0.5),
            r.random_range(-0.5..0.5),
            r.random_range(-0.5..0.5),
        ),
    )
}

/// A physical inertia: principal moments from a random mass distribution.
pub fn inertia(r: &mut StdRng) -> Inertia {
    let m = r.random_range(0.2..3.0);
    // principal moments from a box of random sides
    let (a, b, c): (f64, f64, f64) = (
        r.random_range(0.05..0.5),
        r.random_range(0.05..0.5),
        r.random_range(0.05..0.5),
    );
    let d = Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (m / 12.0);
    let rot = axis_angle(&unit(r), r.random_range(-3.0..3.0));
    Inertia::new(
        m,
        Vector3::new(
            r.random_range(-0.2..0.2),
            r.random_range(-0.2..0.2),
            r.random_range(-0.2..0.2),
        ),
        rot * Matrix3::from_diagonal(&d) * rot.transpose(),
    )
}

/// A random tree of `n` bodies (revolute, continuous and prismatic joints, arbitrary axes,
/// branches), with a frame `tool` on the last body and a frame on each body.
pub fn random_tree(seed: u64, n: usize) -> Model {
    random_tree_axes(seed, n, false)
}

/// [`random_tree`] with every joint axis a signed coordinate axis `±e_k` (`coordinate`),
/// random `k` and sign: the axis-picking shortcuts of the algorithms, on trees.
pub fn random_tree_axes(seed: u64, n: usize, coordinate: bool) -> Model {
    let mut r = rng(seed);
    let mut b = ModelBuilder::new(format!("random_{seed}")).gravity(Vector3::new(0.3, -0.2, -9.81));
    for i in 0..n {
        let parent = if i == 0 || r.random_bool(0.15) {
            None
        } else {
            Some(r.random_range(0..i))
        };
        let kind = match r.random_range(0..3) {
            0 => JointKind::Revolute,
            1 => JointKind::Continuous,
            _ => JointKind::Prismatic,
        };
        let idx = b
            .add_joint(Joint {
                name: format!("j{i}"),
                body_name: format!("b{i}"),
                parent,
                parent_from_joint: placement(&mut r),
                kind,
                axis: {
                    // drawn in both modes: `random_tree`'s sequence stays as it was
                    let a = unit(&mut r);
                    if coordinate {
                        let sign = if r.random_bool(0.5) { 1.0 } else { -1.0 };
                        let mut e = Vector3::zeros();
                        e[r.random_range(0..3)] = sign;
                        e
                    } else {
                        a
                    }
                },
                inertia: inertia(&mut r),
                limits: None,
            })
            .unwrap();
        b.add_frame(format!("b{i}"), Some(idx), Se3::identity())
            .unwrap();
    }
    let last = n - 1;
    let tool = placement(&mut r);
    b.add_frame("tool", Some(last), tool).unwrap();
    b.build().unwrap()
}

pub fn random_vec(r: &mut StdRng, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| r.random_range(-scale..scale)).collect()
}

pub struct State {
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

pub fn random_state(r: &mut StdRng, model: &Model) -> State {
    let n = model.dof();
    State {
        q: random_vec(r, n, 3.0),
        v: random_vec(r, n, 2.0),
        a: random_vec(r, n, 2.0),
    }
}

/// Kinetic plus potential energy at (q, v).
pub fn energy(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> f64 {
    let m = hfmc_core::algorithms::mass_matrix(model, data, q)
        .unwrap()
        .clone();
    let vv = nalgebra::DVector::from_column_slice(v);
    let kinetic = 0.5 * vv.dot(&(&m * &vv));
    let g = model.gravity();
    let mut potential = 0.0;
    for (i, j) in model.joints().iter().enumerate() {
        let c = data.world_from_body[i].act_point(&j.inertia.com);
        potential -= j.inertia.mass * g.dot(&c);
    }
    kinetic + potential
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// `CI` is `true` or `1` (GitHub Actions, GitLab CI and `.ci/run` set it).
pub fn running_in_ci() -> bool {
    std::env::var("CI")
        .is_ok_and(|v| matches!(v.trim().to_ascii_lowercase().as_str(), "true" | "1"))
}

/// A robot of example-robot-data (`EXAMPLE_ROBOT_DATA_DIR` = its `robots/` folder), or
/// `None` with a note on stderr when the variable is not set — except under `CI=true`,
/// where a missing variable fails the test (a CI run must not pass by skipping the UR5
/// and Panda checks; `tests/example_robot_data.rs` checks this).
pub fn example_robot(relative: &str) -> Option<Model> {
    let Some(dir) = std::env::var_os("EXAMPLE_ROBOT_DATA_DIR") else {
        assert!(
            !running_in_ci(),
            "CI=true and EXAMPLE_ROBOT_DATA_DIR is not set: the checks on {relative} need \
             example-robot-data's robots/ folder (scripts/test-all.sh sets it)"
        );
        eprintln!(
            "EXAMPLE_ROBOT_DATA_DIR is not set: skipping the checks on {relative} \
             (scripts/test-all.sh sets it after installing example-robot-data)"
        );
        return None;
    };
    let path = std::path::Path::new(&dir).join(relative);
    Some(
        hfmc_core::urdf::from_urdf_file(&path, &hfmc_core::urdf::UrdfOptions::default())
            .unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
}

/// A random configuration away from the frame's Jacobian singularities (σ_min(J) > 0.05).
pub fn random_regular_q(r: &mut StdRng, model: &Model, frame: &str) -> Vec<f64> {
    let mut d = Data::new(model);
    let f = model.frame_id(frame).unwrap();
    loop {
        let q = random_vec(r, model.dof(), 2.5);
        let j = hfmc_core::algorithms::frame_jacobian(model, &mut d, &q, f)
            .unwrap()
            .clone();
        if j.svd(false, false).singular_values.min() > 0.05 {
            return q;
        }
    }
}

/// The part of `w` in the null space of `e` (m×n, full rank): `(I − E⁺E) w`, a velocity
/// in σ_q when `e = E_q`.
pub fn in_null_space(e: &nalgebra::DMatrix<f64>, w: &[f64]) -> Vec<f64> {
    let w = nalgebra::DVector::from_column_slice(w);
    let pinv = e.transpose() * (e * e.transpose()).try_inverse().unwrap();
    (&w - pinv * (e * &w)).as_slice().to_vec()
}
