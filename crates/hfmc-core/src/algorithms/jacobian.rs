use nalgebra::{Matrix6xX, Vector3, Vector6};

use super::check_output;
use super::kinematics::{
    body_velocities_unchecked, check_frame, forward_kinematics_unchecked,
    joint_placements_unchecked, world_from_frame,
};
use crate::data::Data;
use crate::error::Result;
use crate::model::{AxisKind, FrameId, JointKind, Model};
use crate::spatial::{Motion, Se3};

/// The body-frame Jacobian `J(q)` (6×n) of `frame`: `V = J q̇` with `V = (v, ω)` in the
/// frame's own coordinates, `v = Rᵀȧ` (paper eq. (2); Pinocchio's LOCAL). Columns of joints
/// that do not move the frame are zero. Writes the joints' placements
/// `data.parent_from_body` and `data.jacobian`, not the world poses `data.world_from_body`
/// (by one pass from the frame back to the root: [`frame_jacobian_and_pose`] also gives the
/// frame's pose, [`super::forward_kinematics`] the world poses of all bodies).
pub fn frame_jacobian<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    frame: FrameId,
) -> Result<&'a Matrix6xX<f64>> {
    check_frame(model, frame)?;
    super::check_q(model, q)?;
    joint_placements_unchecked(model, data, q);
    frame_jacobian_backward_unchecked::<false>(model, data, frame);
    check_output(
        "frame_jacobian",
        "J",
        data.jacobian.as_slice(),
        &[("q", q, 1)],
    )?;
    Ok(&data.jacobian)
}

/// [`frame_jacobian`] and the frame's pose `world_from_frame` at `q`, from the same pass
/// (one product of placements more than the Jacobian alone). Writes what
/// [`frame_jacobian`] writes.
pub fn frame_jacobian_and_pose<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    frame: FrameId,
) -> Result<(&'a Matrix6xX<f64>, Se3)> {
    check_frame(model, frame)?;
    super::check_q(model, q)?;
    joint_placements_unchecked(model, data, q);
    let pose = frame_jacobian_backward_unchecked::<true>(model, data, frame);
    let inputs = [("q", q, 1)];
    check_output(
        "frame_jacobian_and_pose",
        "J",
        data.jacobian.as_slice(),
        &inputs,
    )?;
    check_output(
        "frame_jacobian_and_pose",
        "pose translation",
        pose.trans.as_slice(),
        &inputs,
    )?;
    Ok((&data.jacobian, pose))
}

/// Fills `data.jacobian` from the joints' placements `data.parent_from_body` alone, walking
/// from the frame back to the root with `Y_j = X_{j←F}` (the frame's pose in body `j`,
/// `Y_p = X_{p←j} Y_j` for `j`'s parent `p`): column `j` is `Ad_{Y_j⁻¹} S_j`, which for a
/// joint about `sign · e_k` is `ω = sign · (row k of R_Y)`, `v = sign · R_Yᵀ (e_k × t_Y)`,
/// and for one along it `v = sign · (row k of R_Y)`, `ω = 0`. One product of placements per
/// joint and no rotation per column, against forward kinematics' product per joint and two
/// rotations per column in [`frame_jacobian_unchecked`]. With `POSE` the walk continues
/// through the root joint and returns `world_from_frame`; without, the frame's pose in the
/// root body (`X_{0←F}`) or, for a frame on no body, `body_from_frame`.
pub(crate) fn frame_jacobian_backward_unchecked<const POSE: bool>(
    model: &Model,
    data: &mut Data,
    frame: FrameId,
) -> Se3 {
    let f = model.frame(frame);
    let Some(body) = f.body else {
        data.jacobian.as_mut_slice().fill(0.0);
        return f.body_from_frame;
    };
    // the walk writes the column of every joint that moves the frame: the others are zero
    if model.support(body).len() < model.dof() {
        data.jacobian.as_mut_slice().fill(0.0);
    }
    let joints = model.joints();
    let columns = data.jacobian.as_mut_slice();
    let mut y = f.body_from_frame;
    let mut j = body;
    loop {
        let (r, t) = (&y.rot, &y.trans);
        let (lin, ang) = match model.axis_kind(j) {
            AxisKind::Revolute { k, sign } => {
                // e_k × t has a zero in entry k: Rᵀ (e_k × t) takes two rows of R
                let v = match k {
                    0 => Vector3::new(
                        r[(2, 0)] * t.y - r[(1, 0)] * t.z,
                        r[(2, 1)] * t.y - r[(1, 1)] * t.z,
                        r[(2, 2)] * t.y - r[(1, 2)] * t.z,
                    ),
                    1 => Vector3::new(
                        r[(0, 0)] * t.z - r[(2, 0)] * t.x,
                        r[(0, 1)] * t.z - r[(2, 1)] * t.x,
                        r[(0, 2)] * t.z - r[(2, 2)] * t.x,
                    ),
                    _ => Vector3::new(
                        r[(1, 0)] * t.x - r[(0, 0)] * t.y,
                        r[(1, 1)] * t.x - r[(0, 1)] * t.y,
                        r[(1, 2)] * t.x - r[(0, 2)] * t.y,
                    ),
                };
                (v * sign, r.row(k).transpose() * sign)
            }
            AxisKind::Prismatic { k, sign } => (r.row(k).transpose() * sign, Vector3::zeros()),
            AxisKind::General => {
                let s = model.subspace(j);
                (r.tr_mul(&(s.lin + s.ang.cross(t))), r.tr_mul(&s.ang))
            }
        };
        let col = &mut columns[6 * j..6 * j + 6];
        col[..3].copy_from_slice(lin.as_slice());
        col[3..].copy_from_slice(ang.as_slice());
        match joints[j].parent {
            Some(p) => {
                y = data.parent_from_body[j].compose(&y);
                j = p;
            }
            None => {
                if POSE {
                    y = data.parent_from_body[j].compose(&y);
                }
                return y;
            }
        }
    }
}

/// Fills `data.jacobian` from the poses of the last forward kinematics: column `j` is the
/// joint axis `S_j` moved to the world (`Ad_{W←j} S_j`) and then into the frame
/// (`Ad_{F←W}`), in one step: `ω = R_j S_ω`, `v = R_j S_v + (t_j − t_F) × ω`, column
/// `(R_Fᵀ v, R_Fᵀ ω)` (no pose products per column).
pub(crate) fn frame_jacobian_unchecked(model: &Model, data: &mut Data, frame: FrameId) {
    data.jacobian.as_mut_slice().fill(0.0);
    let Some(body) = model.frame(frame).body else {
        return;
    };
    let world_from_frame = world_from_frame(model, data, frame);
    let rf = &world_from_frame.rot;
    let columns = data.jacobian.as_mut_slice();
    for &j in model.support(body) {
        let x = &data.world_from_body[j];
        let s = model.subspace(j);
        let (lin, ang) = match model.axis_kind(j) {
            AxisKind::Revolute { k, sign } => {
                let w = x.rot.column(k) * sign;
                let lin = (x.trans - world_from_frame.trans).cross(&w);
                (rf.tr_mul(&lin), rf.tr_mul(&w))
            }
            AxisKind::Prismatic { k, sign } => {
                (rf.tr_mul(&(x.rot.column(k) * sign)), Vector3::zeros())
            }
            AxisKind::General if model.joints()[j].kind == JointKind::Prismatic => {
                (rf.tr_mul(&(x.rot * s.lin)), Vector3::zeros())
            }
            AxisKind::General => {
                let w = x.rot * s.ang;
                let lin = (x.trans - world_from_frame.trans).cross(&w);
                (rf.tr_mul(&lin), rf.tr_mul(&w))
            }
        };
        let col = &mut columns[6 * j..6 * j + 6];
        col[..3].copy_from_slice(lin.as_slice());
        col[3..].copy_from_slice(ang.as_slice());
    }
}

/// `J̇(q, q̇) q̇` (6) of `frame`: the time derivative of the body-frame Jacobian along the
/// motion, applied to `q̇`, so that `V̇ = J q̈ + J̇ q̇` (paper eq. (12)). It is the frame's
/// spatial acceleration at `q̈ = 0` (Pinocchio's LOCAL frame acceleration after
/// `forwardKinematics(q, v, 0)`). Writes the forward kinematics, `data.v` and `data.a`.
pub fn frame_jdot_qdot(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    frame: FrameId,
) -> Result<Vector6<f64>> {
    check_frame(model, frame)?;
    super::check_qv(model, q, v)?;
    forward_kinematics_unchecked(model, data, q);
    let out = frame_jdot_qdot_unchecked(model, data, v, frame);
    let inputs = [("q", q, 1), ("v", v, 2)];
    check_output("frame_jdot_qdot", "jdot_qdot", out.as_slice(), &inputs)?;
    Ok(out)
}

/// [`frame_jdot_qdot`] reusing the joints' placements `data.parent_from_body` that the last
/// forward kinematics (or [`frame_jacobian`], ...) left in `data` — call it at the same `q`
/// to save a pass, e.g. after `frame_jacobian` when `q̇` comes from solving with `J`. Writes
/// `data.v`, `data.a`.
pub fn frame_jdot_qdot_from_poses(
    model: &Model,
    data: &mut Data,
    v: &[f64],
    frame: FrameId,
) -> Result<Vector6<f64>> {
    check_frame(model, frame)?;
    super::check_vector("v", v, model.dof())?;
    let out = frame_jdot_qdot_unchecked(model, data, v, frame);
    let inputs = [("v", v, 2)];
    check_output(
        "frame_jdot_qdot_from_poses",
        "jdot_qdot",
        out.as_slice(),
        &inputs,
    )?;
    Ok(out)
}

/// `J̇ q̇` from the poses of the last forward kinematics (writes `data.v`, `data.a`).
pub(crate) fn frame_jdot_qdot_unchecked(
    model: &Model,
    data: &mut Data,
    v: &[f64],
    frame: FrameId,
) -> Vector6<f64> {
    // V_i = X_{i←p} V_p + S_i v_i, A_i = X_{i←p} A_p + V_i × S_i v_i (q̈ = 0), one pass
    let n = model.dof();
    let joints = &model.joints()[..n];
    let axes = &model.axis_kinds()[..n];
    let subspaces = &model.subspaces()[..n];
    let parent_from_body = &data.parent_from_body[..n];
    let v = &v[..n];
    let (dv, da) = (&mut data.v[..n], &mut data.a[..n]);
    for i in 0..n {
        let (axis, s) = (axes[i], &subspaces[i]);
        let (vp, ap) = match joints[i].parent {
            Some(p) => {
                let x = &parent_from_body[i];
                (x.act_inv_motion(&dv[p]), x.act_inv_motion(&da[p]))
            }
            None => (Motion::zero(), Motion::zero()),
        };
        let vi = axis.add_to(vp, s, v[i]);
        dv[i] = vi;
        da[i] = ap + axis.cross_motion(&vi, s, v[i]);
    }
    let f = model.frame(frame);
    match f.body {
        Some(b) => f.body_from_frame.act_inv_motion(&data.a[b]).to_vector(),
        None => Vector6::zeros(),
    }
}

/// `J̇(q, q̇)` (6×n): the time derivative of the body-frame Jacobian of `frame` along the
/// motion `(q, q̇)`, so that `J̇ q̇ = frame_jdot_qdot(q, q̇)`. Column `j` is
/// `(X_{F←j} V_j − V_F) × J_j` with `V_j`, `V_F` the body twists of body `j` and of the frame.
/// Writes the forward kinematics, `data.v`, `data.jacobian` and `data.jacobian_dot`;
/// returns `data.jacobian_dot`.
pub fn frame_jacobian_dot<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    frame: FrameId,
) -> Result<&'a Matrix6xX<f64>> {
    check_frame(model, frame)?;
    super::check_qv(model, q, v)?;
    forward_kinematics_unchecked(model, data, q);
    frame_jacobian_unchecked(model, data, frame);
    frame_jacobian_dot_unchecked(model, data, v, frame);
    let inputs = [("q", q, 1), ("v", v, 1)];
    check_output("frame_jacobian_dot", "J", data.jacobian.as_slice(), &inputs)?;
    check_output(
        "frame_jacobian_dot",
        "Jdot",
        data.jacobian_dot.as_slice(),
        &inputs,
    )?;
    Ok(&data.jacobian_dot)
}

/// `J̇` from the poses of the last forward kinematics and `data.jacobian` of `frame`.
pub(crate) fn frame_jacobian_dot_unchecked(
    model: &Model,
    data: &mut Data,
    v: &[f64],
    frame: FrameId,
) {
    data.jacobian_dot.as_mut_slice().fill(0.0);
    let Some(body) = model.frame(frame).body else {
        return;
    };
    body_velocities_unchecked(model, data, v);
    let world_from_frame = world_from_frame(model, data, frame);
    let frame_from_world = world_from_frame.inverse();
    let vf = model
        .frame(frame)
        .body_from_frame
        .act_inv_motion(&data.v[body]);
    for &j in model.support(body) {
        let x = frame_from_world.compose(&data.world_from_body[j]);
        let rel = x.act_motion(&data.v[j]) - vf;
        let col = Motion::new(
            data.jacobian.fixed_view::<3, 1>(0, j).into_owned(),
            data.jacobian.fixed_view::<3, 1>(3, j).into_owned(),
        );
        let d = rel.cross_motion(&col);
        data.jacobian_dot
            .fixed_view_mut::<3, 1>(0, j)
            .copy_from(&d.lin);
        data.jacobian_dot
            .fixed_view_mut::<3, 1>(3, j)
            .copy_from(&d.ang);
    }
}
