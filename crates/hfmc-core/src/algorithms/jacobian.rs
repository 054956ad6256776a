use nalgebra::{Matrix6xX, Vector3, Vector6};

use super::check_output;
use super::kinematics::{
    body_velocities_unchecked, check_frame, forward_kinematics_unchecked, world_from_frame,
};
use crate::data::Data;
use crate::error::Result;
use crate::model::{AxisKind, FrameId, JointKind, Model};
use crate::spatial::Motion;

/// The body-frame Jacobian `J(q)` (6×n) of `frame`: `V = J q̇` with `V = (v, ω)` in the
/// frame's own coordinates, `v = Rᵀȧ` (paper eq. (2); Pinocchio's LOCAL). Columns of joints
/// that do not move the frame are zero. Writes the forward kinematics and `data.jacobian`.
pub fn frame_jacobian<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    frame: FrameId,
) -> Result<&'a Matrix6xX<f64>> {
    check_frame(model, frame)?;
    super::check_q(model, q)?;
    forward_kinematics_unchecked(model, data, q);
    frame_jacobian_unchecked(model, data, frame);
    check_output(
        "frame_jacobian",
        "J",
        data.jacobian.as_slice(),
        &[("q", q, 1)],
    )?;
    Ok(&data.jacobian)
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

/// [`frame_jdot_qdot`] reusing the poses that the last forward kinematics (or
/// [`frame_jacobian`], ...) left in `data` — call it at the same `q` to save a pass, e.g.
/// after `frame_jacobian` when `q̇` comes from solving with `J`. Writes `data.v`, `data.a`.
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
