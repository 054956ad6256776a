use nalgebra::{DMatrix, Matrix3};

use super::kinematics::forward_kinematics_unchecked;
use crate::data::Data;
use crate::error::{Result, check_output};
use crate::model::Model;
use crate::spatial::{Inertia, OriginInertia, Se3};

/// The joint-space mass matrix `M(q)` (n×n, symmetric, both triangles filled) by the
/// composite-rigid-body algorithm. Writes the forward kinematics, `data.world_subspace`,
/// `data.composite` and `data.mass`, and returns `data.mass`.
pub fn mass_matrix<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DMatrix<f64>> {
    super::check_q(model, q)?;
    forward_kinematics_unchecked(model, data, q);
    mass_matrix_unchecked(model, data);
    check_output("mass_matrix", "M", data.mass.as_slice(), &[("q", q, 1)])?;
    Ok(&data.mass)
}

/// `R I Rᵀ` of a symmetric `I`: `R I` (27 products) and the upper triangle of `(R I) Rᵀ`
/// (18), mirrored, instead of two full 3×3 products.
#[inline]
fn rotate_symmetric(r: &Matrix3<f64>, i: &Matrix3<f64>) -> Matrix3<f64> {
    let a = r * i;
    let mut out = Matrix3::zeros();
    for row in 0..3 {
        for col in row..3 {
            let x =
                a[(row, 0)] * r[(col, 0)] + a[(row, 1)] * r[(col, 1)] + a[(row, 2)] * r[(col, 2)];
            out[(row, col)] = x;
            out[(col, row)] = x;
        }
    }
    out
}

/// A body's inertia (mass, centre of mass and inertia about it, in body coordinates) about
/// the world origin in world axes, for its pose `world_from_body`:
/// `h = m c_w`, `I_o = R I_c Rᵀ + m (|c_w|² 𝟙 − c_w c_wᵀ)` with `c_w = R c + t`.
#[inline]
pub(crate) fn world_origin_inertia(body: &Inertia, world_from_body: &Se3) -> OriginInertia {
    let m = body.mass;
    let c = world_from_body.act_point(&body.com);
    let mut io = rotate_symmetric(&world_from_body.rot, &body.inertia);
    let mc = c * m;
    let d = mc.dot(&c);
    for row in 0..3 {
        for col in 0..3 {
            io[(row, col)] -= mc[row] * c[col];
        }
        io[(row, row)] += d;
    }
    OriginInertia {
        mass: m,
        first_moment: mc,
        inertia: io,
    }
}

/// CRBA from the poses of the last forward kinematics, in world coordinates: each body's
/// inertia is moved once to the world origin (no transform of composite inertias or of
/// column wrenches along the chain, as the local-frame CRBA needs), composites are plain
/// sums over the subtree, and `M_ij = S_jᵀ (I^c_i S_i)` for every `j` supporting `i`, with
/// the world joint axes `S_j` (Featherstone's branch-induced sparsity: entries between
/// bodies on different branches stay zero).
pub(crate) fn mass_matrix_unchecked(model: &Model, data: &mut Data) {
    let n = model.dof();
    for (i, joint) in model.joints().iter().enumerate() {
        let x = &data.world_from_body[i];
        data.world_subspace[i] = x.act_motion(model.subspace(i));
        data.composite[i] = world_origin_inertia(&joint.inertia, x);
    }
    let mass = data.mass.as_mut_slice();
    mass.fill(0.0);
    for i in (0..n).rev() {
        let ci = data.composite[i];
        let f = ci.apply(&data.world_subspace[i]);
        for &j in model.support(i) {
            let mij = data.world_subspace[j].dot_force(&f);
            // column-major n×n
            mass[i * n + j] = mij;
            mass[j * n + i] = mij;
        }
        if let Some(p) = model.parent(i) {
            data.composite[p] += ci;
        }
    }
}
