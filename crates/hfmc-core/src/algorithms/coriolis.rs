use nalgebra::{DMatrix, Matrix6, Vector6};

use super::kinematics::{body_velocities_unchecked, forward_kinematics_unchecked};
use crate::data::Data;
use crate::error::{Result, check_output};
use crate::model::Model;
use crate::spatial::{Motion, OriginInertia, skew};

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

/// The 6×6 matrix of an inertia about the frame origin: `[[m 1, −[h]×], [[h]×, I_o]]`.
#[inline]
fn origin_inertia_matrix(i: &OriginInertia) -> Matrix6<f64> {
    let h = skew(&i.first_moment);
    let mut x = Matrix6::zeros();
    x[(0, 0)] = i.mass;
    x[(1, 1)] = i.mass;
    x[(2, 2)] = i.mass;
    x.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-h));
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&h);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&i.inertia);
    x
}

/// `B = ½ (v ×* I − I v× + (I v) ×̄)` in closed form, for the inertia `I = (m, h, I_o)` and
/// the twist `v = (v, ω)`, both in one frame. With `(f, n) = I v`, `W = [ω]×`, the blocks
/// are `B = [[0, −[f]×], [0, ½ (W I_o + (W I_o)ᵀ − h vᵀ − v hᵀ − [n]×) + (h·v) 1]]`
/// (from `[a]×[b]× − [b]×[a]× = [a × b]×` and `[a]×[b]× = b aᵀ − (a·b) 1`): a few dozen
/// products instead of two 6×6 matrix products.
#[inline]
fn coriolis_operator(i: &OriginInertia, v: &Motion) -> Matrix6<f64> {
    let mom = i.apply(v);
    let wio = skew(&v.ang) * i.inertia;
    let hv = i.first_moment * v.lin.transpose();
    let mut b22 = (wio + wio.transpose() - hv - hv.transpose() - skew(&mom.ang)) * 0.5;
    let d = i.first_moment.dot(&v.lin);
    b22[(0, 0)] += d;
    b22[(1, 1)] += d;
    b22[(2, 2)] += d;
    let mut b = Matrix6::zeros();
    b.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&mom.lin)));
    b.fixed_view_mut::<3, 3>(3, 3).copy_from(&b22);
    b
}

/// Coriolis matrix from the poses of the last forward kinematics.
pub(crate) fn coriolis_matrix_unchecked(model: &Model, data: &mut Data, v: &[f64]) {
    let n = model.dof();
    body_velocities_unchecked(model, data, v);
    // forward: world twists, world axes and their derivatives, world inertias and B
    // pairs on different branches stay zero
    data.coriolis.fill(0.0);
    for i in 0..n {
        let s = model.subspace(i);
        let x = &data.world_from_body[i];
        let ov = x.act_motion(&data.v[i]);
        let os = x.act_motion(s);
        data.world_v[i] = ov;
        data.world_subspace[i] = os;
        data.world_subspace_dot[i] = ov.cross_motion(&os);
        let inertia = data.body_inertia[i].transformed(x);
        data.world_composite[i] = origin_inertia_matrix(&inertia);
        data.world_b[i] = coriolis_operator(&inertia, &ov);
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
}
