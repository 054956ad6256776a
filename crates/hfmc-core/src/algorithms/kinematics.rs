use nalgebra::Matrix3;

use super::check_output;
use crate::data::Data;
use crate::error::Result;
use crate::model::{AxisKind, FrameId, Joint, Model};
use crate::spatial::{Motion, Se3};

/// Forward kinematics: writes `data.parent_from_body` and `data.world_from_body` at `q` (n).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
    super::check_q(model, q)?;
    forward_kinematics_unchecked(model, data, q);
    // a rotation is finite for every finite angle: only the translations can overflow
    // (prismatic joints, or offsets summed along a long chain)
    let mut acc = 0.0;
    for x in &data.world_from_body {
        // x − x: 0 if finite, NaN otherwise
        #[allow(clippy::eq_op)]
        let e = (x.trans.x - x.trans.x) + (x.trans.y - x.trans.y) + (x.trans.z - x.trans.z);
        acc += e;
    }
    if acc == 0.0 {
        return Ok(());
    }
    for x in &data.world_from_body {
        check_output(
            "forward_kinematics",
            "body translation",
            x.trans.as_slice(),
            &[("q", q, 1)],
        )?;
    }
    Ok(())
}

/// `parent_from_body` of `joint` at `q`: [`Joint::placement`], with the rotation about a
/// coordinate axis `±e_k` (every joint of the UR5, the Panda and the paper arm) applied as a
/// plane rotation of two columns of the fixed placement (12 products instead of Rodrigues'
/// matrix and a 3×3 product); `(s, c)` = `(sin q, cos q)`.
#[inline]
pub(crate) fn joint_placement(joint: &Joint, axis: AxisKind, q: f64, (s, c): (f64, f64)) -> Se3 {
    let AxisKind::Revolute { k, sign } = axis else {
        return joint.placement(q);
    };
    // R = rotation in the plane of columns (i, j) by sign · q, (i, j) = (k+1, k+2) mod 3:
    // (P R)_i = c P_i + s P_j, (P R)_j = −s P_i + c P_j. Each k builds the matrix from its
    // three columns at once: writing columns at run-time indices into a copy of P and reading
    // the matrix back stalled on store forwarding (15 % of forward kinematics' samples in
    // the Jacobian benchmark sat on that reload on an Intel Xeon, perf annotate)
    let s = s * sign;
    let p = &joint.parent_from_joint.rot;
    let (p0, p1, p2) = (
        p.column(0).into_owned(),
        p.column(1).into_owned(),
        p.column(2).into_owned(),
    );
    let rot = match k {
        0 => Matrix3::from_columns(&[p0, p1 * c + p2 * s, p2 * c - p1 * s]),
        1 => Matrix3::from_columns(&[p0 * c - p2 * s, p1, p2 * c + p0 * s]),
        _ => Matrix3::from_columns(&[p0 * c + p1 * s, p1 * c - p0 * s, p2]),
    };
    Se3 {
        rot,
        trans: joint.parent_from_joint.trans,
    }
}

pub(crate) fn forward_kinematics_unchecked(model: &Model, data: &mut Data, q: &[f64]) {
    // the placements first (every joint's sine and cosine two at a time), then their
    // products down the tree
    joint_placements_unchecked(model, data, q);
    let n = model.dof();
    let joints = &model.joints()[..n];
    let parent_from_body = &data.parent_from_body[..n];
    let world_from_body = &mut data.world_from_body[..n];
    for i in 0..n {
        let x = &parent_from_body[i];
        world_from_body[i] = match joints[i].parent {
            Some(p) => world_from_body[p].compose(x),
            None => *x,
        };
    }
}

/// The joints' placements `data.parent_from_body` at `q` alone (no world poses): what the
/// frame Jacobian's backward pass ([`super::jacobian::frame_jacobian`]) reads.
pub(crate) fn joint_placements_unchecked(model: &Model, data: &mut Data, q: &[f64]) {
    let n = model.dof();
    let joints = &model.joints()[..n];
    let axes = &model.axis_kinds()[..n];
    let q = &q[..n];
    // (prismatic and general joints' sines and cosines too: cheaper than sorting them out)
    crate::sincos::sin_cos_into(q, &mut data.sin_cos);
    let sin_cos = &data.sin_cos[..n];
    let parent_from_body = &mut data.parent_from_body[..n];
    for i in 0..n {
        parent_from_body[i] = joint_placement(&joints[i], axes[i], q[i], sin_cos[i]);
    }
}

/// The body twists `data.v[i]` (body coordinates) at `v` from the poses of the last forward
/// kinematics: `V_i = X_{i←p} V_p + S_i v_i`. The one velocity pass every algorithm that
/// needs body twists without accelerations shares.
#[inline]
pub(crate) fn body_velocities_unchecked(model: &Model, data: &mut Data, v: &[f64]) {
    for (i, joint) in model.joints().iter().enumerate() {
        let vp = match joint.parent {
            Some(p) => data.parent_from_body[i].act_inv_motion(&data.v[p]),
            None => Motion::zero(),
        };
        data.v[i] = model.axis_kind(i).add_to(vp, model.subspace(i), v[i]);
    }
}

/// `world_from_frame` from the poses of the last forward kinematics.
#[inline]
pub(crate) fn world_from_frame(model: &Model, data: &Data, frame: FrameId) -> Se3 {
    let f = model.frame(frame);
    match f.body {
        Some(b) => data.world_from_body[b].compose(&f.body_from_frame),
        None => f.body_from_frame,
    }
}

/// The pose `world_from_frame` of `frame` at `q` (n). Writes the forward kinematics.
pub fn frame_pose(model: &Model, data: &mut Data, q: &[f64], frame: FrameId) -> Result<Se3> {
    check_frame(model, frame)?;
    forward_kinematics(model, data, q)?;
    let pose = world_from_frame(model, data, frame);
    check_output(
        "frame_pose",
        "translation",
        pose.trans.as_slice(),
        &[("q", q, 1)],
    )?;
    Ok(pose)
}

/// The body twist `V = (v, ω)` of `frame` at `(q, q̇)`, in the frame's own coordinates
/// (`v = Rᵀȧ`, Pinocchio's LOCAL). Writes the forward kinematics and `data.v`.
pub fn frame_velocity(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    frame: FrameId,
) -> Result<Motion> {
    check_frame(model, frame)?;
    super::check_qv(model, q, v)?;
    forward_kinematics_unchecked(model, data, q);
    body_velocities_unchecked(model, data, v);
    let f = model.frame(frame);
    let twist = match f.body {
        Some(b) => f.body_from_frame.act_inv_motion(&data.v[b]),
        None => Motion::zero(),
    };
    let inputs = [("q", q, 1), ("v", v, 1)];
    check_output(
        "frame_velocity",
        "twist",
        twist.to_vector().as_slice(),
        &inputs,
    )?;
    Ok(twist)
}

pub(crate) fn check_frame(model: &Model, frame: FrameId) -> Result<()> {
    if frame.0 >= model.frames().len() {
        return Err(crate::Error::UnknownFrame {
            name: format!("#{}", frame.0),
        });
    }
    Ok(())
}
