use nalgebra::{DMatrix, Matrix6, Vector6};

use super::kinematics::forward_kinematics_unchecked;
use crate::data::Data;
use crate::error::{Result, check_output};
use crate::model::Model;
use crate::spatial::{Motion, skew};

/// The Coriolis matrix `C(q, v)` (n×n) with `C v` the Coriolis and centrifugal torques and
/// `Ṁ − 2C` skew-symmetric (so `Ṁ = C + Cᵀ`), the same matrix as Pinocchio's
/// `computeCoriolisMatrix`:
///
/// `C = Σ_b J_bᵀ (B_b J_b + I_b J̇_b)` over the bodies `b`, in world coordinates, where `J_b`
/// is the body's world Jacobian, `I_b` its spatial inertia and
/// `B_b = ½ (v_b ×* I_b − I_b v_b× + (I_b v_b) ×̄)` with `(h ×̄) v = v ×* h`, so that
/// `B_b v_b = v_b ×* I_b v_b` and `B_b + B_bᵀ = İ_b`. Writes the forward kinematics,
/// `data.v`, the `data.world_*` buffers and `data.coriolis`; returns `data.coriolis`.
pub fn coriolis_matrix<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'a DMatrix<f64>> {
    super::check_qv(model, q, v)?;
    forward_kinematics_unchecked(model, data, q);
    coriolis_matrix_unchecked(model, data, v);
    let inputs = [("q", q, 1), ("v", v, 1)];
    check_output("coriolis_matrix", "C", data.coriolis.as_slice(), &inputs)?;
    Ok(&data.coriolis)
}

/// `[v×]` acting on motions, linear part first.
#[inline]
fn motion_cross_matrix(m: &Motion) -> Matrix6<f64> {
    let w = skew(&m.ang);
    let l = skew(&m.lin);
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    x.fixed_view_mut::<3, 3>(0, 3).copy_from(&l);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    x
}

/// `(h ×̄)`: the matrix with `(h ×̄) v = v ×* h` for a wrench `h = (f, n)`.
#[inline]
fn force_bar_matrix(f: &nalgebra::Vector3<f64>, n: &nalgebra::Vector3<f64>) -> Matrix6<f64> {
    let sf = skew(f);
    let sn = skew(n);
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sf));
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sf));
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-sn));
    x
}

/// Coriolis matrix from the poses of the last forward kinematics.
pub(crate) fn coriolis_matrix_unchecked(model: &Model, data: &mut Data, v: &[f64]) {
    let n = model.dof();
    // forward: world twists, world axes and their derivatives, world inertias and B
    for (i, joint) in model.joints().iter().enumerate() {
        let s = model.subspace(i);
        let sv = *s * v[i];
        data.v[i] = match joint.parent {
            Some(p) => data.parent_from_body[i].act_inv_motion(&data.v[p]) + sv,
            None => sv,
        };
        let x = &data.world_from_body[i];
        let ov = x.act_motion(&data.v[i]);
        let os = x.act_motion(s);
        data.world_v[i] = ov;
        data.world_subspace[i] = os;
        data.world_subspace_dot[i] = ov.cross_motion(&os);
        let inertia = joint.inertia.transformed(x).to_matrix();
        let h = inertia * ov.to_vector();
        let cross = motion_cross_matrix(&ov);
        // v×* = −(v×)ᵀ
        let b = (-(cross.transpose() * inertia) - inertia * cross
            + force_bar_matrix(
                &nalgebra::Vector3::new(h[0], h[1], h[2]),
                &nalgebra::Vector3::new(h[3], h[4], h[5]),
            ))
            * 0.5;
        data.world_composite[i] = inertia;
        data.world_b[i] = b;
    }
    // backward: composite B and I over each subtree
    for k in (0..n).rev() {
        let sk = data.world_subspace[k].to_vector();
        let sdk = data.world_subspace_dot[k].to_vector();
        let ic = data.world_composite[k];
        let bc = data.world_b[k];
        let f1: Vector6<f64> = bc * sk + ic * sdk;
        let r1 = sk.transpose() * bc;
        let r2 = sk.transpose() * ic;
        data.coriolis[(k, k)] = sk.dot(&f1);
        for &j in model.support(k) {
            if j == k {
                continue;
            }
            let sj = data.world_subspace[j].to_vector();
            let sdj = data.world_subspace_dot[j].to_vector();
            data.coriolis[(j, k)] = sj.dot(&f1);
            data.coriolis[(k, j)] = (r1 * sj)[0] + (r2 * sdj)[0];
        }
        if let Some(p) = model.parent(k) {
            data.world_composite[p] += ic;
            data.world_b[p] += bc;
        }
    }
    for i in 0..n {
        for j in 0..i {
            if !model.support(i).contains(&j) {
                data.coriolis[(i, j)] = 0.0;
                data.coriolis[(j, i)] = 0.0;
            }
        }
    }
}
