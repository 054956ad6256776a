use nalgebra::DMatrix;

use super::check_output;
use super::kinematics::forward_kinematics_unchecked;
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::spatial::Force;

/// The joint-space mass matrix `M(q)` (n×n, symmetric, both triangles filled) by the
/// composite-rigid-body algorithm. Writes the forward kinematics, `data.composite`,
/// `data.world_subspace` and `data.mass`, and returns `data.mass`.
pub fn mass_matrix<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DMatrix<f64>> {
    super::check_q(model, q)?;
    forward_kinematics_unchecked(model, data, q);
    mass_matrix_unchecked(model, data);
    check_output("mass_matrix", "M", data.mass.as_slice(), &[("q", q, 1)])?;
    Ok(&data.mass)
}

/// CRBA from the poses of the last forward kinematics: the composite inertias `I^c_i` are
/// summed in body coordinates (leaves first), `M_ii = S_i · I^c_i S_i`, and the entries of
/// the ancestors `j` of `i` are `M_ji = S_j · I^c_i S_i` in world coordinates: the momentum
/// `I^c_i S_i` moved to the world once (not once per ancestor), dotted with the world joint
/// axes `data.world_subspace` (which this writes).
pub(crate) fn mass_matrix_unchecked(model: &Model, data: &mut Data) {
    crba_pass::<false>(model, data);
}

/// [`mass_matrix_unchecked`] that also writes the gravity torques `data.gravity = N(q)`
/// from the same composite inertias, at three products a joint.
///
/// Every body of the subtree `T_i` of joint `i` held at rest against gravity has the same
/// body acceleration, the base's upward `(−R_kᵀ g, 0)`, so the wrench joint `i` transmits is
/// `I^c_i (−R_iᵀ g, 0)` and `N_i = S_i · I^c_i (−R_iᵀ g, 0) = (I^c_i S_i) · (−R_iᵀ g, 0)`
/// (`I^c_i` symmetric) `= −g · (R_i (I^c_i S_i)_lin)`: the linear part of the world momentum
/// the pass moves to the world for `M` anyway. That is `rnea(q, 0, 0)_i` to round-off
/// (`tests/constrained_gravity.rs`).
pub(crate) fn mass_matrix_and_gravity_unchecked(model: &Model, data: &mut Data) {
    crba_pass::<true>(model, data);
}

#[inline(always)]
fn crba_pass<const GRAVITY: bool>(model: &Model, data: &mut Data) {
    let n = model.dof();
    let axes = &model.axis_kinds()[..n];
    let subspaces = &model.subspaces()[..n];
    let joints = &model.joints()[..n];
    let parent_from_body = &data.parent_from_body[..n];
    let world_from_body = &data.world_from_body[..n];
    let composite = &mut data.composite[..n];
    let world_subspace = &mut data.world_subspace[..n];
    let gravity = &mut data.gravity.as_mut_slice()[..n];
    let g = model.gravity();
    composite.copy_from_slice(&data.body_inertia[..n]);
    for i in 0..n {
        world_subspace[i] = axes[i].act_subspace(&world_from_body[i], &subspaces[i]);
    }
    // entries between bodies on different branches stay zero
    let mass = data.mass.as_mut_slice();
    mass.fill(0.0);
    let mass = &mut mass[..n * n];
    for i in (0..n).rev() {
        let (axis, s) = (axes[i], &subspaces[i]);
        let f = axis.apply_inertia(&composite[i], s);
        mass[i * n + i] = axis.dot_force(s, &f);
        let x = &world_from_body[i];
        // the world momentum's linear part (`Se3::act_force`'s, in its order)
        let lin = x.rot * f.lin;
        if GRAVITY {
            gravity[i] = -lin.dot(&g);
        }
        let Some(p) = joints[i].parent else {
            continue;
        };
        let fw = Force {
            lin,
            ang: x.rot * f.ang + x.trans.cross(&lin),
        };
        let support = model.support(p);
        for &j in support {
            let mji = world_subspace[j].dot_force(&fw);
            mass[j * n + i] = mji;
            mass[i * n + j] = mji;
        }
        let moved = composite[i].transformed(&parent_from_body[i]);
        composite[p] += moved;
    }
}
