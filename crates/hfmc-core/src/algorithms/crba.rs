use nalgebra::DMatrix;

use super::check_output;
use super::kinematics::forward_kinematics_unchecked;
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;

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
    let n = model.dof();
    let axes = &model.axis_kinds()[..n];
    let subspaces = &model.subspaces()[..n];
    let joints = &model.joints()[..n];
    let parent_from_body = &data.parent_from_body[..n];
    let world_from_body = &data.world_from_body[..n];
    let composite = &mut data.composite[..n];
    let world_subspace = &mut data.world_subspace[..n];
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
        let Some(p) = joints[i].parent else {
            continue;
        };
        let fw = world_from_body[i].act_force(&f);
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
