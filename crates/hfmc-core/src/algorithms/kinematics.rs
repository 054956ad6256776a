use crate::data::Data;
use crate::error::Result;
use crate::model::{FrameId, Model};
use crate::spatial::{Motion, Se3};

/// Forward kinematics: writes `data.parent_from_body` and `data.world_from_body` at `q` (n).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
    super::check_q(model, q)?;
    forward_kinematics_unchecked(model, data, q);
    Ok(())
}

pub(crate) fn forward_kinematics_unchecked(model: &Model, data: &mut Data, q: &[f64]) {
    for (i, joint) in model.joints().iter().enumerate() {
        let x = joint.placement(q[i]);
        data.parent_from_body[i] = x;
        data.world_from_body[i] = match joint.parent {
            Some(p) => data.world_from_body[p].compose(&x),
            None => x,
        };
    }
}

/// The body twists `data.v[i]` (body coordinates) at `v` from the poses of the last forward
/// kinematics: `V_i = X_{i←p} V_p + S_i v_i`. The one velocity pass every algorithm that
/// needs body twists without accelerations shares.
#[inline]
pub(crate) fn body_velocities_unchecked(model: &Model, data: &mut Data, v: &[f64]) {
    for (i, joint) in model.joints().iter().enumerate() {
        let s = *model.subspace(i) * v[i];
        data.v[i] = match joint.parent {
            Some(p) => data.parent_from_body[i].act_inv_motion(&data.v[p]) + s,
            None => s,
        };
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
    Ok(world_from_frame(model, data, frame))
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
    Ok(match f.body {
        Some(b) => f.body_from_frame.act_inv_motion(&data.v[b]),
        None => Motion::zero(),
    })
}

pub(crate) fn check_frame(model: &Model, frame: FrameId) -> Result<()> {
    if frame.0 >= model.frames().len() {
        return Err(crate::Error::UnknownFrame {
            name: format!("#{}", frame.0),
        });
    }
    Ok(())
}
