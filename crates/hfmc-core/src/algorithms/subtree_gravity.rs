//! The gravity torques `N(q)` from the poses of the last forward kinematics by subtree
//! masses and first moments, in world coordinates: one backward pass with a handful of
//! products per joint, instead of RNEA's forward pass of body accelerations and wrenches and
//! its backward pass of wrench transforms.
//!
//! For the subtree `T_i` carried by joint `i` (body `i` and every body after it), with mass
//! `M_i = Σ_{k∈T_i} m_k` and first moment `h_i = Σ_{k∈T_i} m_k c_k` (`c_k` the world centre
//! of mass of body `k`), gravity `g` exerts the force `M_i g` and, about the origin `t_i` of
//! body `i`, the moment `(h_i − M_i t_i) × g`. Holding the subtree at rest takes the
//! opposite wrench from joint `i`, whose axis in world coordinates (at `t_i`) is
//! `(R_i S_lin, R_i S_ang)`: `N_i = −(R_i S_lin) · M_i g − (R_i S_ang) · ((h_i − M_i t_i) × g)`.
//! That is `rnea(q, 0, 0)_i` (the wrench RNEA propagates to joint `i` is the same one,
//! written in body `i`'s coordinates), to round-off.

use nalgebra::Vector3;

use crate::data::Data;
use crate::model::{AxisKind, Model};

/// One subtree's mass and world first moment (scratch of [`gravity_from_poses_unchecked`]).
pub(crate) type SubtreeMass = (f64, Vector3<f64>);

/// Writes `data.gravity = N(q)` from `data.world_from_body` (the last forward kinematics).
/// `scratch` has one entry per body. Leaves every other field of `data` as it was.
pub(crate) fn gravity_from_poses_unchecked(
    model: &Model,
    data: &mut Data,
    scratch: &mut [SubtreeMass],
) {
    let n = model.dof();
    let joints = &model.joints()[..n];
    let poses = &data.world_from_body[..n];
    let scratch = &mut scratch[..n];
    for ((s, joint), x) in scratch.iter_mut().zip(joints).zip(poses) {
        let m = joint.inertia.mass;
        *s = (m, (x.rot * joint.inertia.com + x.trans) * m);
    }
    let g = model.gravity();
    let gravity = &mut data.gravity.as_mut_slice()[..n];
    for i in (0..n).rev() {
        let (mass, h) = scratch[i];
        let x = &poses[i];
        let moment = (h - x.trans * mass).cross(&g);
        gravity[i] = match model.axis_kind(i) {
            AxisKind::Revolute { k, sign } => -sign * x.rot.column(k).dot(&moment),
            AxisKind::Prismatic { k, sign } => -sign * mass * x.rot.column(k).dot(&g),
            AxisKind::General => {
                let s = model.subspace(i);
                -(x.rot * s.lin).dot(&g) * mass - (x.rot * s.ang).dot(&moment)
            }
        };
        if let Some(p) = joints[i].parent {
            scratch[p].0 += mass;
            scratch[p].1 += h;
        }
    }
}
