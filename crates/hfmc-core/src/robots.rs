//! Built-in robots.

use nalgebra::{Matrix3, Vector3};

use crate::error::Result;
use crate::model::{Joint, JointKind, Model, ModelBuilder};
use crate::spatial::{Inertia, Se3};

/// Link lengths `L1, L2, L3` of the paper arm (m).
pub const PAPER_ARM_LENGTHS: [f64; 3] = [0.2, 0.4726, 0.7638];

/// The wrist rotation `W` of the paper arm (`docs/polish-sphere.md` §1): its columns, in
/// link-3 coordinates, are `a4 = (−1, 2, 2)/3`, `a5 = (2, −1, 2)/3`, `a6 = (2, 2, −1)/3`.
pub fn paper_arm_wrist_rotation() -> Matrix3<f64> {
    Matrix3::new(-1.0, 2.0, 2.0, 2.0, -1.0, 2.0, 2.0, 2.0, -1.0) / 3.0
}

/// A hollow cylinder (inner radius `ri`, outer `ra`, length `l`, density `rho`) whose axis is
/// the unit vector `axis` (one of the coordinate axes) starting at the frame origin.
fn hollow_cylinder(ri: f64, ra: f64, l: f64, rho: f64, axis: usize) -> Inertia {
    let m = rho * std::f64::consts::PI * (ra * ra - ri * ri) * l;
    let along = m / 2.0 * (ri * ri + ra * ra);
    let across = m / 12.0 * (3.0 * (ri * ri + ra * ra) + l * l);
    let mut d = Vector3::repeat(across);
    d[axis] = along;
    let mut com = Vector3::zeros();
    com[axis] = l / 2.0;
    Inertia::new(m, com, Matrix3::from_diagonal(&d))
}

/// The six-joint arm of the paper's Figure 1 as pinned down by `docs/polish-sphere.md` §1:
/// three hollow steel cylinders (`L = 0.2, 0.4726, 0.7638` m), a massless wrist whose axes
/// form the triad `W`, and a 2 kg annular disc (radii 0.02 / 0.05 m) spinning about the
/// last axis. Frames: `base_link`, `link1` … `link6`, and the end-effector `ee` (identity on
/// `link6`). Gravity `(0, 0, −9.81)`.
///
/// ```
/// let arm = hfmc_core::robots::paper_arm();
/// assert_eq!(arm.dof(), 6);
/// assert!(arm.frame_id("ee").is_ok());
/// ```
pub fn paper_arm() -> Model {
    build_paper_arm().expect("the paper arm is a valid model")
}

fn build_paper_arm() -> Result<Model> {
    let [l1, l2, l3] = PAPER_ARM_LENGTHS;
    let (ri, ra, rho) = (0.005, 0.01, 7000.0);
    let (md, rdi, rdo) = (2.0, 0.02, 0.05);
    let disc = Inertia::new(
        md,
        Vector3::zeros(),
        Matrix3::from_diagonal(&Vector3::new(
            md / 4.0 * (rdi * rdi + rdo * rdo),
            md / 4.0 * (rdi * rdi + rdo * rdo),
            md / 2.0 * (rdi * rdi + rdo * rdo),
        )),
    );
    let x = Vector3::x();
    let y = Vector3::y();
    let z = Vector3::z();
    type Spec<'a> = (&'a str, &'a str, Option<usize>, Se3, Vector3<f64>, Inertia);
    let specs: [Spec; 6] = [
        (
            "joint1",
            "link1",
            None,
            Se3::identity(),
            z,
            hollow_cylinder(ri, ra, l1, rho, 2),
        ),
        (
            "joint2",
            "link2",
            Some(0),
            Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, l1)),
            y,
            hollow_cylinder(ri, ra, l2, rho, 0),
        ),
        (
            "joint3",
            "link3",
            Some(1),
            Se3::new(Matrix3::identity(), Vector3::new(l2, 0.0, 0.0)),
            y,
            hollow_cylinder(ri, ra, l3, rho, 0),
        ),
        (
            "joint4",
            "link4",
            Some(2),
            Se3::new(paper_arm_wrist_rotation(), Vector3::new(l3, 0.0, 0.0)),
            x,
            Inertia::zero(),
        ),
        (
            "joint5",
            "link5",
            Some(3),
            Se3::identity(),
            y,
            Inertia::zero(),
        ),
        ("joint6", "link6", Some(4), Se3::identity(), z, disc),
    ];
    let mut b = ModelBuilder::new("paper_arm");
    b.add_frame("base_link", None, Se3::identity())?;
    for (name, body, parent, placement, axis, inertia) in specs {
        let i = b.add_joint(Joint {
            name: name.into(),
            body_name: body.into(),
            parent,
            parent_from_joint: placement,
            kind: JointKind::Continuous,
            axis,
            inertia,
            limits: None,
        })?;
        b.add_frame(body, Some(i), Se3::identity())?;
    }
    b.add_frame("ee", Some(5), Se3::identity())?;
    b.build()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_arm_masses_match_spec() {
        let arm = paper_arm();
        let m: Vec<f64> = arm.joints().iter().map(|j| j.inertia.mass).collect();
        // docs/polish-sphere.md §1 quotes these to 6 digits
        assert!((m[0] - 0.329867).abs() < 5e-7);
        assert!((m[1] - 0.779476).abs() < 5e-7);
        assert!((m[2] - 1.259763).abs() < 5e-7);
        assert_eq!(m[3], 0.0);
        assert_eq!(m[4], 0.0);
        assert_eq!(m[5], 2.0);
        assert!((arm.joints()[5].inertia.inertia[(2, 2)] - 0.0029).abs() < 1e-15);
    }

    #[test]
    fn wrist_rotation_is_proper() {
        let w = paper_arm_wrist_rotation();
        assert!((w.transpose() * w - Matrix3::identity()).norm() < 1e-15);
        assert!((w.determinant() - 1.0).abs() < 1e-15);
    }
}
