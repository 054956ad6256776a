//! Spatial algebra on fixed-size nalgebra types.
//!
//! Conventions follow Pinocchio and the paper: a twist (motion) is `(v, ω)` — linear part
//! first — and a wrench (force) is `(f, n)`. A transform `b_from_a: Se3` maps coordinates in
//! frame `a` into frame `b`: `p_b = R p_a + t`.

use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};

/// The skew-symmetric matrix `[x]×` with `[x]× y = x × y`.
#[inline]
pub fn skew(x: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -x.z, x.y, x.z, 0.0, -x.x, -x.y, x.x, 0.0)
}

/// `x × (c e_k)`: the cross product with a multiple of a coordinate axis, as the same
/// products as the full cross product without its exact zeros.
#[inline]
pub(crate) fn cross_axis(x: &Vector3<f64>, k: usize, c: f64) -> Vector3<f64> {
    match k {
        0 => Vector3::new(0.0, x.z * c, -(x.y * c)),
        1 => Vector3::new(-(x.z * c), 0.0, x.x * c),
        _ => Vector3::new(x.y * c, -(x.x * c), 0.0),
    }
}

/// A rigid transform (rotation, translation): `p_b = rot · p_a + trans` for `b_from_a`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    /// Rotation matrix.
    pub rot: Matrix3<f64>,
    /// Translation (origin of `a` expressed in `b`).
    pub trans: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity transform.
    #[inline]
    pub fn identity() -> Self {
        Self {
            rot: Matrix3::identity(),
            trans: Vector3::zeros(),
        }
    }

    /// A transform from its parts.
    #[inline]
    pub fn new(rot: Matrix3<f64>, trans: Vector3<f64>) -> Self {
        Self { rot, trans }
    }

    /// `self ∘ other`: if `self = c_from_b` and `other = b_from_a`, the result is `c_from_a`.
    #[inline]
    pub fn compose(&self, other: &Se3) -> Se3 {
        Se3 {
            rot: self.rot * other.rot,
            trans: self.rot * other.trans + self.trans,
        }
    }

    /// The inverse transform.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rot.transpose();
        Se3 {
            rot: rt,
            trans: -(rt * self.trans),
        }
    }

    /// Transforms a point.
    #[inline]
    pub fn act_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.trans
    }

    /// Maps a twist given in frame `a` into frame `b` (the adjoint `Ad_{b_from_a}`).
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let w = self.rot * m.ang;
        Motion {
            lin: self.rot * m.lin + self.trans.cross(&w),
            ang: w,
        }
    }

    /// Maps a twist given in frame `b` into frame `a` (the inverse adjoint).
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        let rt = self.rot.transpose();
        Motion {
            lin: rt * (m.lin - self.trans.cross(&m.ang)),
            ang: rt * m.ang,
        }
    }

    /// Maps a wrench given in frame `a` into frame `b` (the dual adjoint).
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let lin = self.rot * f.lin;
        Force {
            lin,
            ang: self.rot * f.ang + self.trans.cross(&lin),
        }
    }

    /// Maps a wrench given in frame `b` into frame `a`.
    #[inline]
    pub fn act_inv_force(&self, f: &Force) -> Force {
        let rt = self.rot.transpose();
        Force {
            lin: rt * f.lin,
            ang: rt * (f.ang - self.trans.cross(&f.lin)),
        }
    }

    /// The 4×4 homogeneous matrix.
    pub fn to_homogeneous(&self) -> Matrix4<f64> {
        let mut h = Matrix4::identity();
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        h.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.trans);
        h
    }

    /// The 6×6 matrix of [`Se3::act_motion`].
    pub fn action_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(skew(&self.trans) * self.rot));
        x
    }

    /// A rotation from roll, pitch, yaw (URDF's `rpy`: `R = Rz(yaw) Ry(pitch) Rx(roll)`).
    pub fn rot_from_rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
        *nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw).matrix()
    }
}

/// The rotation by `angle` about the unit `axis` (Rodrigues' formula).
#[inline]
pub fn axis_angle(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    Matrix3::new(
        t * x * x + c,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        t * y * y + c,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        t * z * z + c,
    )
}

/// A twist or spatial acceleration `(v, ω)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Linear part `v`.
    pub lin: Vector3<f64>,
    /// Angular part `ω`.
    pub ang: Vector3<f64>,
}

impl Motion {
    /// The zero twist.
    #[inline]
    pub fn zero() -> Self {
        Self {
            lin: Vector3::zeros(),
            ang: Vector3::zeros(),
        }
    }

    /// A twist from its parts.
    #[inline]
    pub fn new(lin: Vector3<f64>, ang: Vector3<f64>) -> Self {
        Self { lin, ang }
    }

    /// The spatial cross product `self × m` (motion on motion).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
            ang: self.ang.cross(&m.ang),
        }
    }

    /// The dual cross product `self ×* f` (motion on force).
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            lin: self.ang.cross(&f.lin),
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
        }
    }

    /// `(v, ω)` as one 6-vector.
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.lin.x, self.lin.y, self.lin.z, self.ang.x, self.ang.y, self.ang.z,
        )
    }

    /// From a 6-vector `(v, ω)`.
    #[inline]
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Self {
            lin: Vector3::new(x[0], x[1], x[2]),
            ang: Vector3::new(x[3], x[4], x[5]),
        }
    }

    /// Dot product with a wrench (power).
    #[inline]
    pub fn dot_force(&self, f: &Force) -> f64 {
        self.lin.dot(&f.lin) + self.ang.dot(&f.ang)
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, o: Motion) -> Motion {
        Motion {
            lin: self.lin + o.lin,
            ang: self.ang + o.ang,
        }
    }
}

impl std::ops::Sub for Motion {
    type Output = Motion;
    #[inline]
    fn sub(self, o: Motion) -> Motion {
        Motion {
            lin: self.lin - o.lin,
            ang: self.ang - o.ang,
        }
    }
}

impl std::ops::Mul<f64> for Motion {
    type Output = Motion;
    #[inline]
    fn mul(self, s: f64) -> Motion {
        Motion {
            lin: self.lin * s,
            ang: self.ang * s,
        }
    }
}

/// A wrench `(f, n)`: force and moment.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    /// Force.
    pub lin: Vector3<f64>,
    /// Moment.
    pub ang: Vector3<f64>,
}

impl Force {
    /// The zero wrench.
    #[inline]
    pub fn zero() -> Self {
        Self {
            lin: Vector3::zeros(),
            ang: Vector3::zeros(),
        }
    }

    /// `(f, n)` as one 6-vector.
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.lin.x, self.lin.y, self.lin.z, self.ang.x, self.ang.y, self.ang.z,
        )
    }

    /// From a 6-vector `(f, n)`.
    #[inline]
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Self {
            lin: Vector3::new(x[0], x[1], x[2]),
            ang: Vector3::new(x[3], x[4], x[5]),
        }
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force {
            lin: self.lin + o.lin,
            ang: self.ang + o.ang,
        }
    }
}

impl std::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.lin += o.lin;
        self.ang += o.ang;
    }
}

impl std::ops::Sub for Force {
    type Output = Force;
    #[inline]
    fn sub(self, o: Force) -> Force {
        Force {
            lin: self.lin - o.lin,
            ang: self.ang - o.ang,
        }
    }
}

/// A spatial inertia: mass, centre of mass and rotational inertia about the centre of mass,
/// all in the body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass in kg.
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in body-frame axes.
    pub inertia: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// No mass, no inertia.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// From mass, centre of mass and the inertia about the centre of mass.
    pub fn new(mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Self {
        Self { mass, com, inertia }
    }

    /// The momentum `I V` of the twist `V`.
    #[inline]
    pub fn apply(&self, m: &Motion) -> Force {
        // velocity of the centre of mass
        let vc = m.lin - self.com.cross(&m.ang);
        let lin = vc * self.mass;
        let ang = self.inertia * m.ang + self.com.cross(&lin);
        Force { lin, ang }
    }

    /// The same body described in frame `b`, for `b_from_a` (`self` given in `a`).
    #[inline]
    pub fn transformed(&self, b_from_a: &Se3) -> Inertia {
        Inertia {
            mass: self.mass,
            com: b_from_a.act_point(&self.com),
            inertia: b_from_a.rot * self.inertia * b_from_a.rot.transpose(),
        }
    }

    /// Two bodies rigidly joined, both described in the same frame.
    pub fn combined(&self, other: &Inertia) -> Inertia {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return Inertia {
                mass: 0.0,
                com: Vector3::zeros(),
                inertia: self.inertia + other.inertia,
            };
        }
        let com = (self.com * self.mass + other.com * other.mass) / m;
        let steiner = |i: &Inertia| {
            let d = i.com - com;
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * i.mass
        };
        Inertia {
            mass: m,
            com,
            inertia: self.inertia + steiner(self) + other.inertia + steiner(other),
        }
    }

    /// The 6×6 matrix with `I V = matrix · V` (linear part first).
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        let c = skew(&self.com);
        x.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        x.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-c * self.mass));
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(c * self.mass));
        x.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(self.inertia - c * c * self.mass));
        x
    }

    /// Kinetic energy `½ Vᵀ I V`.
    #[inline]
    pub fn kinetic_energy(&self, m: &Motion) -> f64 {
        0.5 * m.dot_force(&self.apply(m))
    }
}

/// A spatial inertia about the frame origin: mass `m`, first moment `h = m c` and rotational
/// inertia `I_o = I_c − m [c]×²` about the origin. Sums of bodies are plain sums, so this is
/// the form composite inertias are accumulated in (CRBA).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OriginInertia {
    /// Mass.
    pub mass: f64,
    /// First moment of mass `m c`.
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the frame origin.
    pub inertia: Matrix3<f64>,
}

impl OriginInertia {
    /// No mass.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// The momentum `I V`.
    #[inline]
    pub fn apply(&self, m: &Motion) -> Force {
        Force {
            lin: m.lin * self.mass - self.first_moment.cross(&m.ang),
            ang: self.inertia * m.ang + self.first_moment.cross(&m.lin),
        }
    }

    /// The same inertia described in frame `b` (`self` given in `a`), for `b_from_a`.
    #[inline]
    pub fn transformed(&self, b_from_a: &Se3) -> OriginInertia {
        let r = &b_from_a.rot;
        let p = &b_from_a.trans;
        let m = self.mass;
        let hy = r * self.first_moment;
        // R I_o Rᵀ − (h pᵀ + p hᵀ) − m p pᵀ + (2 h·p + m |p|²) I, with h = R (m c), as
        // R I_o Rᵀ − (u pᵀ + p uᵀ) + 2 (u·p) I with u = h + (m/2) p: the upper triangle of
        // the symmetric result, mirrored
        let ri = r * self.inertia;
        let u = hy + p * (0.5 * m);
        let d = 2.0 * u.dot(p);
        let mut io = Matrix3::zeros();
        for b in 0..3 {
            for a in 0..=b {
                let rir = ri[(a, 0)] * r[(b, 0)] + ri[(a, 1)] * r[(b, 1)] + ri[(a, 2)] * r[(b, 2)];
                let mut e = rir - (u[a] * p[b] + p[a] * u[b]);
                if a == b {
                    e += d;
                }
                io[(a, b)] = e;
                io[(b, a)] = e;
            }
        }
        OriginInertia {
            mass: m,
            first_moment: hy + p * m,
            inertia: io,
        }
    }
}

impl From<&Inertia> for OriginInertia {
    fn from(i: &Inertia) -> Self {
        let c = skew(&i.com);
        OriginInertia {
            mass: i.mass,
            first_moment: i.com * i.mass,
            inertia: i.inertia - c * c * i.mass,
        }
    }
}

impl std::ops::AddAssign for OriginInertia {
    #[inline]
    fn add_assign(&mut self, o: OriginInertia) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.inertia += o.inertia;
    }
}

// ---------------------------------------------------------------------------------------
// Exponential coordinates of SO(3) and SE(3)
// ---------------------------------------------------------------------------------------

/// The rotation vector `ω = θ u` (`θ ∈ [0, π]`) with `exp(ω̂) = R`: the inverse of
/// [`axis_angle`]. Robust at `θ → 0` (no division by `sin θ` of a small, inaccurate
/// number: `θ = atan2(sin θ, cos θ)` with `sin θ u = (R − Rᵀ)^∨/2`) and at `θ → π` (the
/// axis from the symmetric part `(R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ`). At exactly
/// `θ = π` the sign of `ω` is arbitrary. `R` is assumed orthonormal.
pub fn so3_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let w = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let s = w.norm();
    let theta = s.atan2(c);
    if c > -0.7 {
        // θ < ~2.35: (R − Rᵀ)/2 carries the axis to full relative precision.
        if s == 0.0 {
            return Vector3::zeros();
        }
        return w * (theta / s);
    }
    // θ near π: axis from the symmetric part.
    let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * c;
    let mut j = 0;
    for k in 1..3 {
        if b[(k, k)] > b[(j, j)] {
            j = k;
        }
    }
    let mut u: Vector3<f64> = b.column(j).into_owned();
    let nu = u.norm();
    if nu == 0.0 {
        return Vector3::zeros();
    }
    u /= nu;
    if u.dot(&w) < 0.0 {
        u = -u;
    }
    u * theta
}

/// `coth`-type coefficient `β(θ) = (1 − (θ/2) cot(θ/2)) / θ²` of `V⁻¹` (series below 1e-2).
#[inline]
fn vinv_beta(theta: f64) -> f64 {
    if theta < 1e-2 {
        let t2 = theta * theta;
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        let h = 0.5 * theta;
        (1.0 - h * h.cos() / h.sin()) / (theta * theta)
    }
}

/// The twist `ξ = (v, ω)` with `exp(ξ̂) = g` (`‖ω‖ ≤ π`): `ω = log R` ([`so3_log`]) and
/// `v = V(ω)⁻¹ p` with `V⁻¹ = I − ½ω̂ + β(θ) ω̂²`, `β = (1 − (θ/2)cot(θ/2))/θ²` (its Taylor
/// series `1/12 + θ²/720 + θ⁴/30240` for small `θ`).
pub fn se3_log(g: &Se3) -> Motion {
    let w = so3_log(&g.rot);
    let theta = w.norm();
    let wx = skew(&w);
    let vinv = Matrix3::identity() - wx * 0.5 + wx * wx * vinv_beta(theta);
    Motion::new(vinv * g.trans, w)
}

/// The exponential `exp(ξ̂)` of the twist `ξ = (v, ω)`: `R = exp(ω̂)`, `p = V(ω) v` with
/// `V = I + (1 − cos θ)/θ² ω̂ + (θ − sin θ)/θ³ ω̂²` (Taylor series for small `θ`).
pub fn se3_exp(xi: &Motion) -> Se3 {
    let w = xi.ang;
    let theta = w.norm();
    let wx = skew(&w);
    let (a, b) = if theta < 1e-2 {
        let t2 = theta * theta;
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
        )
    } else {
        let h = 0.5 * theta;
        let sh = h.sin();
        (
            2.0 * sh * sh / (theta * theta),
            (theta - theta.sin()) / (theta * theta * theta),
        )
    };
    let rot = if theta == 0.0 {
        Matrix3::identity()
    } else {
        axis_angle(&(w / theta), theta)
    };
    let v = Matrix3::identity() + wx * a + wx * wx * b;
    Se3::new(rot, v * xi.lin)
}

#[cfg(test)]
mod tests {
    #[test]
    fn origin_inertia_agrees_with_com_form() {
        let (x, m, _, i) = sample();
        let o = OriginInertia::from(&i);
        assert!((o.apply(&m).to_vector() - i.apply(&m).to_vector()).norm() < 1e-13);
        let ot = o.transformed(&x);
        let it = OriginInertia::from(&i.transformed(&x));
        assert!((ot.apply(&m).to_vector() - it.apply(&m).to_vector()).norm() < 1e-13);
        assert!((ot.inertia - it.inertia).norm() < 1e-13);
    }

    use super::*;

    fn sample() -> (Se3, Motion, Force, Inertia) {
        let x = Se3::new(
            axis_angle(&Vector3::new(1.0, 2.0, -0.5).normalize(), 0.7),
            Vector3::new(0.3, -0.2, 0.9),
        );
        let m = Motion::new(Vector3::new(0.1, -1.0, 2.0), Vector3::new(0.5, 0.4, -0.3));
        let f = Force {
            lin: Vector3::new(3.0, 1.0, -2.0),
            ang: Vector3::new(-0.2, 0.7, 0.1),
        };
        let i = Inertia::new(
            2.5,
            Vector3::new(0.1, 0.05, -0.2),
            Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.2, -0.01, 0.02, -0.01, 0.25),
        );
        (x, m, f, i)
    }

    #[test]
    fn action_matrix_matches_act_motion_and_inverse() {
        let (x, m, _, _) = sample();
        let a = x.action_matrix() * m.to_vector();
        assert!((a - x.act_motion(&m).to_vector()).norm() < 1e-14);
        let back = x.act_inv_motion(&x.act_motion(&m));
        assert!((back.to_vector() - m.to_vector()).norm() < 1e-14);
    }

    #[test]
    fn force_action_is_dual_of_motion_action() {
        let (x, m, f, _) = sample();
        // power is frame invariant: (X m)·(X* f) = m·f
        let p1 = x.act_motion(&m).dot_force(&x.act_force(&f));
        assert!((p1 - m.dot_force(&f)).abs() < 1e-13);
        let back = x.act_inv_force(&x.act_force(&f));
        assert!((back.to_vector() - f.to_vector()).norm() < 1e-14);
    }

    #[test]
    fn inertia_matrix_and_transform_agree() {
        let (x, m, _, i) = sample();
        assert!((i.to_matrix() * m.to_vector() - i.apply(&m).to_vector()).norm() < 1e-13);
        // I_b = X*ᵀ... check via momentum: I_b (X m) = X* (I_a m)
        let ib = i.transformed(&x);
        let lhs = ib.apply(&x.act_motion(&m));
        let rhs = x.act_force(&i.apply(&m));
        assert!((lhs.to_vector() - rhs.to_vector()).norm() < 1e-13);
    }

    #[test]
    fn combined_inertia_adds_matrices() {
        let (x, _, _, i) = sample();
        let j = i.transformed(&x);
        let c = i.combined(&j);
        assert!((c.to_matrix() - i.to_matrix() - j.to_matrix()).norm() < 1e-13);
    }

    #[test]
    fn cross_products_match_matrices() {
        let (_, m, f, _) = sample();
        let n = Motion::new(Vector3::new(-0.3, 0.2, 0.8), Vector3::new(1.0, -0.1, 0.4));
        // duality: (m × n)·f = -n·(m ×* f)
        let lhs = m.cross_motion(&n).dot_force(&f);
        let rhs = -n.dot_force(&m.cross_force(&f));
        assert!((lhs - rhs).abs() < 1e-13);
    }
}
