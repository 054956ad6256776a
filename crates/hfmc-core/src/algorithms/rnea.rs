use nalgebra::DVector;

use super::kinematics::forward_kinematics_unchecked;
use super::{check_output, check_vector};
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::spatial::Motion;

/// Recursive Newton–Euler: the inverse dynamics `τ = M(q) a + C(q, v) v + N(q)` (paper
/// eq. (13) without contact). `q`, `v`, `a` have n entries. Writes the forward kinematics,
/// `data.v`, `data.a`, `data.f` and `data.tau`, and returns `data.tau`.
pub fn rnea<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<&'a DVector<f64>> {
    super::check_qv(model, q, v)?;
    check_vector("a", a, model.dof())?;
    forward_kinematics_unchecked(model, data, q);
    rnea_unchecked(model, data, v, Some(a), true);
    let inputs = [("q", q, 1), ("v", v, 2), ("a", a, 1)];
    check_output("rnea", "tau", data.tau.as_slice(), &inputs)?;
    Ok(&data.tau)
}

/// RNEA from the poses of the last forward kinematics. `a = None` means zero acceleration;
/// `with_gravity = false` drops `N`. Writes `data.v`, `data.a`, `data.f`, `data.tau`.
pub(crate) fn rnea_unchecked(
    model: &Model,
    data: &mut Data,
    v: &[f64],
    a: Option<&[f64]>,
    with_gravity: bool,
) {
    let g = model.gravity();
    // the base accelerates upwards at -g: gravity without a force field
    let base_acc = if with_gravity {
        Motion::new(-g, nalgebra::Vector3::zeros())
    } else {
        Motion::zero()
    };
    let n = model.dof();
    let joints = &model.joints()[..n];
    let axes = &model.axis_kinds()[..n];
    let subspaces = &model.subspaces()[..n];
    let parent_from_body = &data.parent_from_body[..n];
    let v = &v[..n];
    let a = a.map(|a| &a[..n]);
    let (dv, da, df) = (&mut data.v[..n], &mut data.a[..n], &mut data.f[..n]);
    for i in 0..n {
        let (axis, s, x) = (axes[i], &subspaces[i], &parent_from_body[i]);
        let (vp, ap) = match joints[i].parent {
            Some(p) => (x.act_inv_motion(&dv[p]), x.act_inv_motion(&da[p])),
            None => (Motion::zero(), x.act_inv_motion(&base_acc)),
        };
        let vi = axis.add_to(vp, s, v[i]);
        let mut ai = ap + axis.cross_motion(&vi, s, v[i]);
        if let Some(a) = a {
            ai = axis.add_to(ai, s, a[i]);
        }
        dv[i] = vi;
        da[i] = ai;
        let inertia = &joints[i].inertia;
        df[i] = inertia.apply(&ai) + vi.cross_force(&inertia.apply(&vi));
    }
    backward_torques(model, data);
}

/// τᵢ = Sᵢ·fᵢ, then fₚ += X fᵢ, leaves first.
fn backward_torques(model: &Model, data: &mut Data) {
    let n = model.dof();
    let joints = &model.joints()[..n];
    let axes = &model.axis_kinds()[..n];
    let subspaces = &model.subspaces()[..n];
    let parent_from_body = &data.parent_from_body[..n];
    let f = &mut data.f[..n];
    let tau = &mut data.tau.as_mut_slice()[..n];
    for i in (0..n).rev() {
        let fi = f[i];
        tau[i] = axes[i].dot_force(&subspaces[i], &fi);
        if let Some(p) = joints[i].parent {
            let fp = parent_from_body[i].act_force(&fi);
            f[p] += fp;
        }
    }
}

/// The gravity torques `N(q)` (n) = `rnea(q, 0, 0)`. Writes the forward kinematics,
/// `data.f` and `data.gravity`, and returns `data.gravity`.
pub fn gravity<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DVector<f64>> {
    super::check_q(model, q)?;
    forward_kinematics_unchecked(model, data, q);
    gravity_unchecked(model, data);
    check_output(
        "gravity",
        "gravity",
        data.gravity.as_slice(),
        &[("q", q, 1)],
    )?;
    Ok(&data.gravity)
}

/// `N(q)` from the poses of the last forward kinematics; writes `data.f`, `data.gravity`
/// (and leaves `data.tau` equal to it).
pub(crate) fn gravity_unchecked(model: &Model, data: &mut Data) {
    let g = model.gravity();
    for (i, joint) in model.joints().iter().enumerate() {
        // body acceleration -g in body coordinates; no velocity terms
        let acc = Motion::new(
            -(data.world_from_body[i].rot.transpose() * g),
            nalgebra::Vector3::zeros(),
        );
        data.f[i] = joint.inertia.apply(&acc);
    }
    backward_torques(model, data);
    data.gravity.copy_from(&data.tau);
}

/// The nonlinear effects `C(q, v) v + N(q)` (n) = `rnea(q, v, 0)`. Writes the forward
/// kinematics, `data.v`, `data.a`, `data.f`, `data.tau` and `data.nle`, and returns `data.nle`.
pub fn nonlinear_effects<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'a DVector<f64>> {
    super::check_qv(model, q, v)?;
    forward_kinematics_unchecked(model, data, q);
    rnea_unchecked(model, data, v, None, true);
    data.nle.copy_from(&data.tau);
    let inputs = [("q", q, 1), ("v", v, 2)];
    check_output("nonlinear_effects", "nle", data.nle.as_slice(), &inputs)?;
    Ok(&data.nle)
}
