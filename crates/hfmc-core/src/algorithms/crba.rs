use nalgebra::DMatrix;

use super::kinematics::forward_kinematics_unchecked;
use crate::data::Data;
use crate::error::{Result, check_output};
use crate::model::Model;

/// The joint-space mass matrix `M(q)` (n×n, symmetric, both triangles filled) by the
/// composite-rigid-body algorithm. Writes the forward kinematics, `data.composite` and
/// `data.mass`, and returns `data.mass`.
pub fn mass_matrix<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DMatrix<f64>> {
    super::check_q(model, q)?;
    forward_kinematics_unchecked(model, data, q);
    mass_matrix_unchecked(model, data);
    check_output("mass_matrix", "M", data.mass.as_slice(), &[("q", q, 1)])?;
    Ok(&data.mass)
}

/// CRBA from the poses of the last forward kinematics.
pub(crate) fn mass_matrix_unchecked(model: &Model, data: &mut Data) {
    let n = model.dof();
    data.composite.copy_from_slice(&data.body_inertia);
    // entries between bodies on different branches stay zero
    data.mass.as_mut_slice().fill(0.0);
    for i in (0..n).rev() {
        let mut f = model
            .axis_kind(i)
            .apply_inertia(&data.composite[i], model.subspace(i));
        let mass = data.mass.as_mut_slice();
        mass[i * n + i] = model.axis_kind(i).dot_force(model.subspace(i), &f);
        let mut j = i;
        while let Some(p) = model.parent(j) {
            f = data.parent_from_body[j].act_force(&f);
            j = p;
            let mij = model.axis_kind(j).dot_force(model.subspace(j), &f);
            mass[j * n + i] = mij;
            mass[i * n + j] = mij;
        }
        if let Some(p) = model.parent(i) {
            let moved = data.composite[i].transformed(&data.parent_from_body[i]);
            data.composite[p] += moved;
        }
    }
}
