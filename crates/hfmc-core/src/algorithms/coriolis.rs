use nalgebra::{DMatrix, Matrix3, Vector3};

use super::check_output;
use super::kinematics::forward_kinematics_unchecked;
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::spatial::{Force, Motion, OriginInertia};

/// The Coriolis matrix `C(q, v)` (n×n) with `C v` the Coriolis and centrifugal torques and
/// `Ṁ − 2C` skew-symmetric (so `Ṁ = C + Cᵀ`), the same matrix as Pinocchio's
/// `computeCoriolisMatrix`:
///
/// `C = Σ_b J_bᵀ (B_b J_b + I_b J̇_b)` over the bodies `b`, in world coordinates, where `J_b`
/// is the body's world Jacobian, `I_b` its spatial inertia and
/// `B_b = ½ (v_b ×* I_b − I_b v_b× + (I_b v_b) ×̄)` with `(h ×̄) v = v ×* h`, so that
/// `B_b v_b = v_b ×* I_b v_b` and `B_b + B_bᵀ = İ_b`. Writes the forward kinematics,
/// `data.v`, `data.world_subspace`, `data.world_subspace_dot`, `data.world_v` and
/// `data.coriolis`; returns `data.coriolis`.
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

/// The operator `B = ½ (v ×* I − I v× + (I v) ×̄)` of an inertia `I = (m, h, I_o)` and a
/// twist `v = (v, ω)`, both in one frame, by its two non-zero blocks: with `(f, n) = I v`
/// and `W = [ω]×`, `B = [[0, −[f]×], [0, b]]` with
/// `b = ½ (W I_o + (W I_o)ᵀ − h vᵀ − v hᵀ − [n]×) + (h·v) 1` (from
/// `[a]×[b]× − [b]×[a]× = [a × b]×` and `[a]×[b]× = b aᵀ − (a·b) 1`). Sums of such
/// operators (the composites over subtrees) keep the form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CoriolisOperator {
    /// `f`: the upper right block is `−[f]×`.
    f: Vector3<f64>,
    /// The lower right block.
    b: Matrix3<f64>,
}

impl CoriolisOperator {
    #[inline]
    fn new(i: &OriginInertia, v: &Motion) -> Self {
        let mom = i.apply(v);
        let w = &v.ang;
        // W I_o, column c is ω × (I_o)_c
        let mut wio = Matrix3::zeros();
        for c in 0..3 {
            let col = i.inertia.column(c);
            wio[(0, c)] = w.y * col[2] - w.z * col[1];
            wio[(1, c)] = w.z * col[0] - w.x * col[2];
            wio[(2, c)] = w.x * col[1] - w.y * col[0];
        }
        let (h, lin, n) = (&i.first_moment, &v.lin, &mom.ang);
        let d = h.dot(lin);
        let mut b = Matrix3::zeros();
        for r in 0..3 {
            for c in 0..3 {
                b[(r, c)] = 0.5 * (wio[(r, c)] + wio[(c, r)] - h[r] * lin[c] - lin[r] * h[c]);
            }
        }
        // − ½ [n]×
        b[(0, 1)] += 0.5 * n.z;
        b[(1, 0)] -= 0.5 * n.z;
        b[(0, 2)] -= 0.5 * n.y;
        b[(2, 0)] += 0.5 * n.y;
        b[(1, 2)] += 0.5 * n.x;
        b[(2, 1)] -= 0.5 * n.x;
        b[(0, 0)] += d;
        b[(1, 1)] += d;
        b[(2, 2)] += d;
        Self { f: mom.lin, b }
    }

    /// `B s` (a wrench).
    #[inline]
    fn apply(&self, s: &Motion) -> Force {
        Force {
            lin: s.ang.cross(&self.f),
            ang: self.b * s.ang,
        }
    }

    /// The angular part of `Bᵀ s` (its linear part is zero): `f × s_lin + bᵀ s_ang`.
    #[inline]
    fn tr_apply_ang(&self, s: &Motion) -> Vector3<f64> {
        self.f.cross(&s.lin) + self.b.tr_mul(&s.ang)
    }
}

impl std::ops::AddAssign for CoriolisOperator {
    #[inline]
    fn add_assign(&mut self, o: CoriolisOperator) {
        self.f += o.f;
        self.b += o.b;
    }
}

/// A body's world inertia and Coriolis operator, summed over its subtree by the backward
/// pass of [`coriolis_matrix`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CoriolisBody {
    inertia: OriginInertia,
    b: CoriolisOperator,
}

impl CoriolisBody {
    pub(crate) fn zero() -> Self {
        Self {
            inertia: OriginInertia::zero(),
            b: CoriolisOperator {
                f: Vector3::zeros(),
                b: Matrix3::zeros(),
            },
        }
    }
}

/// Coriolis matrix from the poses of the last forward kinematics.
pub(crate) fn coriolis_matrix_unchecked(model: &Model, data: &mut Data, v: &[f64]) {
    let n = model.dof();
    // forward: body and world twists, world axes and their derivatives, world inertias and
    // B; pairs on different branches stay zero
    data.coriolis.as_mut_slice().fill(0.0);
    for (i, joint) in model.joints().iter().enumerate() {
        let s = model.subspace(i);
        let x = &data.world_from_body[i];
        let os = x.act_motion(s);
        let ov = match joint.parent {
            Some(p) => data.world_v[p] + os * v[i],
            None => os * v[i],
        };
        data.v[i] = x.act_inv_motion(&ov);
        data.world_v[i] = ov;
        data.world_subspace[i] = os;
        data.world_subspace_dot[i] = ov.cross_motion(&os);
        let inertia = data.body_inertia[i].transformed(x);
        data.coriolis_bodies[i] = CoriolisBody {
            inertia,
            b: CoriolisOperator::new(&inertia, &ov),
        };
    }
    // backward: composite B and I over each subtree
    let c = data.coriolis.as_mut_slice();
    for k in (0..n).rev() {
        let sk = data.world_subspace[k];
        let sdk = data.world_subspace_dot[k];
        let body = data.coriolis_bodies[k];
        let isk = body.inertia.apply(&sk);
        let f1 = body.b.apply(&sk) + body.inertia.apply(&sdk);
        let r1 = body.b.tr_apply_ang(&sk);
        c[k + k * n] = sk.dot_force(&f1);
        let support = model.support(k);
        for &j in &support[..support.len() - 1] {
            let sj = &data.world_subspace[j];
            let sdj = &data.world_subspace_dot[j];
            c[j + k * n] = sj.dot_force(&f1);
            c[k + j * n] = r1.dot(&sj.ang) + sdj.dot_force(&isk);
        }
        if let Some(p) = model.parent(k) {
            let parent = &mut data.coriolis_bodies[p];
            parent.inertia += body.inertia;
            parent.b += body.b;
        }
    }
}
