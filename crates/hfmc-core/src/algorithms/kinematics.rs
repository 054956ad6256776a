use crate::data::Data;
use crate::error::{Result, check_output};
use crate::model::{FrameId, Joint, JointKind, Model};
use crate::spatial::{Motion, Se3};

/// Forward kinematics: writes `data.parent_from_body` and `data.world_from_body` at `q` (n).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
    super::check_q(model, q)?;
    forward_kinematics_unchecked(model, data, q);
    // a rotation is finite for every finite angle: only the translations can overflow
    // (prismatic joints, or offsets summed along a long chain)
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
/// matrix and a 3×3 product).
#[inline]
pub(crate) fn joint_placement(joint: &Joint, q: f64) -> Se3 {
    if joint.kind == JointKind::Prismatic {
        return joint.placement(q);
    }
    let a = &joint.axis;
    // (i, j, sign): R = rotation in the plane of columns (i, j) by sign · q
    let (i, j, sign) = if a.x == 0.0 && a.y == 0.0 && a.z.abs() == 1.0 {
        (0, 1, a.z)
    } else if a.y == 0.0 && a.z == 0.0 && a.x.abs() == 1.0 {
        (1, 2, a.x)
    } else if a.z == 0.0 && a.x == 0.0 && a.y.abs() == 1.0 {
        (2, 0, a.y)
    } else {
        return joint.placement(q);
    };
    let (s, c) = q.sin_cos();
    let s = s * sign;
    let p = &joint.parent_from_joint.rot;
    let mut rot = *p;
    // (P R)_i = c P_i + s P_j, (P R)_j = −s P_i + c P_j
    for r in 0..3 {
        let (pi, pj) = (p[(r, i)], p[(r, j)]);
        rot[(r, i)] = c * pi + s * pj;
        rot[(r, j)] = c * pj - s * pi;
    }
    Se3 {
        rot,
        trans: joint.parent_from_joint.trans,
    }
}

pub(crate) fn forward_kinematics_unchecked(model: &Model, data: &mut Data, q: &[f64]) {
    for (i, joint) in model.joints().iter().enumerate() {
        let x = joint_placement(joint, q[i]);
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
