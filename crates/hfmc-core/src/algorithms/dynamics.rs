use nalgebra::{DVector, Matrix3, Vector3};

use super::kinematics::forward_kinematics_unchecked;
use super::{check_output, check_vector};
use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::{JointKind, Model};
use crate::spatial::{Force, Motion, OriginInertia, Se3};

/// Forward dynamics `q̈ = M(q)⁻¹ (τ − C(q, v) v − N(q))` (n), by Featherstone's
/// articulated-body algorithm in body coordinates (as Pinocchio's `aba`): one pass from the
/// root for the twists and the velocity-product accelerations, one from the leaves for the
/// articulated inertias and bias forces, one from the root for the accelerations. Writes the
/// forward kinematics, `data.v` (body twists), `data.a` (body accelerations, gravity as an
/// upward acceleration of the base, as in [`rnea`](super::rnea)), `data.f` (the articulated
/// bias forces) and `data.qdd`; returns `data.qdd`. Fails with
/// [`Error::NotPositiveDefinite`](crate::Error::NotPositiveDefinite) (`what: "mass matrix"`,
/// `pivot` the joint) if an articulated inertia about a joint axis is not positive — which
/// happens exactly when `M` is singular (a massless leaf body, say).
pub fn forward_dynamics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<&'a DVector<f64>> {
    super::check_qv(model, q, v)?;
    check_vector("tau", tau, model.dof())?;
    forward_kinematics_unchecked(model, data, q);
    aba_unchecked(model, data, v, tau)?;
    let inputs = [("q", q, 1), ("v", v, 2), ("tau", tau, 1)];
    check_output("forward_dynamics", "qdd", data.qdd.as_slice(), &inputs)?;
    Ok(&data.qdd)
}

/// A symmetric 6×6 spatial inertia about the frame origin as three 3×3 blocks:
/// `(f, n) = [[a, b], [bᵀ, c]] (v, ω)`, `a` and `c` symmetric. The articulated inertias of
/// [`forward_dynamics`] (a rigid body's inertia is `a = m 1`, `b = −[h]×`, `c = I_o`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BlockInertia {
    a: Matrix3<f64>,
    b: Matrix3<f64>,
    c: Matrix3<f64>,
}

impl BlockInertia {
    pub(crate) fn zero() -> Self {
        Self {
            a: Matrix3::zeros(),
            b: Matrix3::zeros(),
            c: Matrix3::zeros(),
        }
    }

    #[inline]
    fn from_origin(i: &OriginInertia) -> Self {
        let h = &i.first_moment;
        let m = i.mass;
        Self {
            a: Matrix3::new(m, 0.0, 0.0, 0.0, m, 0.0, 0.0, 0.0, m),
            // −[h]×
            b: Matrix3::new(0.0, h.z, -h.y, -h.z, 0.0, h.x, h.y, -h.x, 0.0),
            c: i.inertia,
        }
    }

    #[inline]
    fn apply(&self, m: &Motion) -> Force {
        Force {
            lin: self.a * m.lin + self.b * m.ang,
            ang: self.b.tr_mul(&m.lin) + self.c * m.ang,
        }
    }

    /// `self − u uᵀ / d`, `u` as a 6-vector `(lin, ang)`.
    #[inline]
    fn minus_rank_one(&self, u: &Force, dinv: f64) -> Self {
        let (ul, ua) = (u.lin * dinv, u.ang);
        Self {
            a: self.a - ul * u.lin.transpose(),
            b: self.b - ul * ua.transpose(),
            c: self.c - (ua * dinv) * ua.transpose(),
        }
    }

    /// `X* self X⁻¹`: the inertia (given in the body frame) in the parent frame, for
    /// `x = parent_from_body`. With `a' = R a Rᵀ` (and so on) and `T = [t]×`:
    /// `a_p = a'`, `b_p = b' − a' T`, `c_p = c' + T b' + (T b')ᵀ − T a' T`.
    #[inline]
    fn moved_to_parent(&self, x: &Se3) -> Self {
        let r = &x.rot;
        let t = &x.trans;
        let ar = r * self.a * r.transpose();
        let br = r * self.b * r.transpose();
        let cr = r * self.c * r.transpose();
        // M T has rows m_r × t; T M has columns t × m_c
        let at = row_cross(&ar, t);
        let tb = col_cross(t, &br);
        let tat = col_cross(t, &at);
        Self {
            a: ar,
            b: br - at,
            c: cr + tb + tb.transpose() - tat,
        }
    }
}

impl std::ops::AddAssign for BlockInertia {
    #[inline]
    fn add_assign(&mut self, o: BlockInertia) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}

/// `M [t]×` (row `r` is `m_r × t`).
#[inline]
fn row_cross(m: &Matrix3<f64>, t: &Vector3<f64>) -> Matrix3<f64> {
    let mut out = Matrix3::zeros();
    for r in 0..3 {
        let (x, y, z) = (m[(r, 0)], m[(r, 1)], m[(r, 2)]);
        out[(r, 0)] = y * t.z - z * t.y;
        out[(r, 1)] = z * t.x - x * t.z;
        out[(r, 2)] = x * t.y - y * t.x;
    }
    out
}

/// `[t]× M` (column `c` is `t × m_c`).
#[inline]
fn col_cross(t: &Vector3<f64>, m: &Matrix3<f64>) -> Matrix3<f64> {
    let mut out = Matrix3::zeros();
    for c in 0..3 {
        let col = m.column(c);
        out.set_column(c, &t.cross(&col.into_owned()));
    }
    out
}

/// What the backward pass of the articulated-body algorithm leaves per body for the
/// forward one: the articulated inertia, `U = I^A S` and `1 / (Sᵀ U)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AbaBody {
    inertia: BlockInertia,
    u: Force,
    dinv: f64,
}

impl AbaBody {
    pub(crate) fn zero() -> Self {
        Self {
            inertia: BlockInertia::zero(),
            u: Force::zero(),
            dinv: 0.0,
        }
    }
}

/// The velocity-product acceleration `V × (S q̇)` of a one-coordinate joint.
#[inline]
fn bias_acceleration(v: &Motion, s: &Motion, qd: f64, prismatic: bool) -> Motion {
    if prismatic {
        // S q̇ = (w, 0)
        let w = s.lin * qd;
        Motion::new(v.ang.cross(&w), Vector3::zeros())
    } else {
        // S q̇ = (0, w)
        let w = s.ang * qd;
        Motion::new(v.lin.cross(&w), v.ang.cross(&w))
    }
}

/// The articulated-body algorithm from the poses of the last forward kinematics; writes
/// `data.v`, `data.a`, `data.f`, `data.aba` and `data.qdd`.
pub(crate) fn aba_unchecked(model: &Model, data: &mut Data, v: &[f64], tau: &[f64]) -> Result<()> {
    let n = model.dof();
    let joints = model.joints();
    // root to leaves: twists, velocity-product accelerations (kept in data.a), rigid-body
    // inertias and bias forces V ×* I V
    for i in 0..n {
        let joint = &joints[i];
        let s = model.subspace(i);
        let sv = *s * v[i];
        let vi = match joint.parent {
            Some(p) => data.parent_from_body[i].act_inv_motion(&data.v[p]) + sv,
            None => sv,
        };
        data.v[i] = vi;
        data.a[i] = bias_acceleration(&vi, s, v[i], joint.kind == JointKind::Prismatic);
        let inertia = &data.body_inertia[i];
        data.f[i] = vi.cross_force(&inertia.apply(&vi));
        data.aba[i].inertia = BlockInertia::from_origin(inertia);
    }
    // leaves to root: articulated inertias and bias forces
    for i in (0..n).rev() {
        let s = model.subspace(i);
        let (head, tail) = data.aba.split_at_mut(i);
        let body = &mut tail[0];
        let ia = body.inertia;
        let u = if joints[i].kind == JointKind::Prismatic {
            Force {
                lin: ia.a * s.lin,
                ang: ia.b.tr_mul(&s.lin),
            }
        } else {
            Force {
                lin: ia.b * s.ang,
                ang: ia.c * s.ang,
            }
        };
        let d = s.dot_force(&u);
        if !(d > 0.0 && d.is_finite()) {
            return Err(Error::NotPositiveDefinite {
                what: "mass matrix",
                pivot: i,
                value: d,
            });
        }
        let dinv = 1.0 / d;
        body.u = u;
        body.dinv = dinv;
        let pa = data.f[i];
        let ui = tau[i] - s.dot_force(&pa);
        data.qdd[i] = ui;
        if let Some(p) = joints[i].parent {
            let x = &data.parent_from_body[i];
            let ia_a = ia.minus_rank_one(&u, dinv);
            let c = data.a[i];
            let g = ia_a.apply(&c);
            let k = ui * dinv;
            let pa = Force {
                lin: pa.lin + g.lin + u.lin * k,
                ang: pa.ang + g.ang + u.ang * k,
            };
            head[p].inertia += ia_a.moved_to_parent(x);
            let fp = x.act_force(&pa);
            data.f[p] += fp;
        }
    }
    // root to leaves: accelerations; the base accelerates upwards at −g
    let base = Motion::new(-model.gravity(), Vector3::zeros());
    for (i, joint) in joints.iter().enumerate() {
        let x = &data.parent_from_body[i];
        let ap = match joint.parent {
            Some(p) => x.act_inv_motion(&data.a[p]),
            None => x.act_inv_motion(&base),
        };
        let ai = ap + data.a[i];
        let body = &data.aba[i];
        let qdd = (data.qdd[i] - ai.dot_force(&body.u)) * body.dinv;
        data.qdd[i] = qdd;
        data.a[i] = ai + *model.subspace(i) * qdd;
    }
    Ok(())
}
