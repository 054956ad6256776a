//! The constrained manipulator: a robot, a contact [`Constraint`] on one of its frames, and
//! the quantities of the paper's §3–§7 at a state `(q, q̇)`.
//!
//! With `E_q = E_g J` (m×n) and `Ė_q q̇ = Ė_g V + E_g J̇ q̇` (eq. (12)):
//! - `M_λ = (E_q M⁻¹ E_qᵀ)⁻¹` (27);
//! - `β_qᵀ = E_qᵀ M_λ E_q M⁻¹` (15), `α_qᵀ = I − β_qᵀ` (17);
//! - the contact parameters `λ = M_λ (E_q M⁻¹ (C q̇ + N − τ) − Ė_q q̇)` (26) and the contact
//!   torques `D_q = E_qᵀ λ` (16);
//! - the accelerations of (18): `q̈ = M⁻¹ (τ − C q̇ − N + E_qᵀ λ)`;
//! - `C_λ q̇ = M_λ E_q M⁻¹ C q̇ − M_λ Ė_q q̇`, `N_λ = M_λ E_q M⁻¹ N` (27);
//! - the mass-orthogonal split (25): `τ_force = β_qᵀ τ ∈ σ°`, `τ_motion = α_qᵀ τ` in its
//!   mass-orthogonal complement;
//! - `λ_d = M_λ E_q M⁻¹ Jᵀ D_d` (50) for a reference wrench `D_d` in the tool frame.
//!
//! [`ConstrainedRobot`] is immutable; [`ConstrainedData`] holds every buffer, so nothing
//! allocates after [`ConstrainedData::new`]. Call [`ConstrainedRobot::update`] (or
//! [`ConstrainedRobot::update_position`] for the position-level part) and then read the
//! fields or call the methods that use them.

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector6};

use crate::algorithms::{
    coriolis_matrix_unchecked, forward_kinematics_unchecked, frame_jacobian_dot_unchecked,
    frame_jacobian_unchecked, gravity_unchecked, mass_matrix_unchecked, rnea_unchecked,
    world_from_frame,
};
use crate::constraints::{Constraint, TwistMatrix};
use crate::data::Data;
use crate::error::{Error, Result, check_vector};
use crate::linalg::{cholesky_in_place, cholesky_solve_columns, cholesky_solve_slice, gram_rows};
use crate::model::{FrameId, Model};
use crate::spatial::{Motion, Se3};

/// A robot whose frame `frame` is held on a contact `constraint`.
#[derive(Clone, Debug)]
pub struct ConstrainedRobot<C: Constraint> {
    model: Model,
    constraint: C,
    frame: FrameId,
}

impl<C: Constraint> ConstrainedRobot<C> {
    /// Couples `model`'s frame `frame` to `constraint`. Needs `1 ≤ m ≤ min(6, n)` and a frame
    /// that the joints move.
    pub fn new(model: Model, constraint: C, frame: FrameId) -> Result<Self> {
        let m = constraint.dim();
        let n = model.dof();
        if m == 0 || m > 6 || m > n {
            return Err(Error::InvalidParameter {
                what: format!("constraint '{}'", constraint.name()),
                reason: format!("has {m} rows; needs 1 ≤ m ≤ min(6, n = {n})"),
            });
        }
        if frame.0 >= model.frames().len() {
            return Err(Error::UnknownFrame {
                name: format!("#{}", frame.0),
            });
        }
        if model.frame(frame).body.is_none() {
            return Err(Error::InvalidParameter {
                what: format!("frame '{}'", model.frame(frame).name),
                reason: "is fixed to the base: no joint moves it".into(),
            });
        }
        Ok(Self {
            model,
            constraint,
            frame,
        })
    }

    /// Couples the frame named `frame`.
    pub fn with_frame_name(model: Model, constraint: C, frame: &str) -> Result<Self> {
        let id = model.frame_id(frame)?;
        Self::new(model, constraint, id)
    }

    /// The robot.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The contact.
    pub fn constraint(&self) -> &C {
        &self.constraint
    }

    /// The constrained frame.
    pub fn frame(&self) -> FrameId {
        self.frame
    }

    /// Number of joint coordinates n.
    pub fn dof(&self) -> usize {
        self.model.dof()
    }

    /// Number of constraint rows m.
    pub fn dim(&self) -> usize {
        self.constraint.dim()
    }

    /// Number of free coordinates f = n − m.
    pub fn free_dof(&self) -> usize {
        self.model.dof() - self.constraint.dim()
    }

    /// Position-level update at `q` (n): forward kinematics, the frame pose, `J`, `Ψ_q`,
    /// `E_g`, `E_q`, `M` and its factor, `M⁻¹ E_qᵀ` and `M_λ`.
    pub fn update_position(&self, cd: &mut ConstrainedData, q: &[f64]) -> Result<()> {
        check_vector("q", q, self.dof())?;
        self.check_data(cd)?;
        let model = &self.model;
        cd.q.copy_from_slice(q);
        let d = &mut cd.data;
        forward_kinematics_unchecked(model, d, q);
        cd.pose = world_from_frame(model, d, self.frame);
        frame_jacobian_unchecked(model, d, self.frame);
        cd.jacobian.copy_from(&d.jacobian);
        self.constraint
            .residual(&cd.pose, cd.residual.as_mut_slice())?;
        self.constraint.jacobian(&cd.pose, &mut cd.e_g)?;
        cd.e_g.mul_to(&cd.jacobian, &mut cd.e_q);
        // E_q = E_g J must keep rank m: its rows' Gram matrix, scaled by ‖E_g‖ ‖J‖, must be
        // well away from singular (else M_λ blows up without any error)
        gram_rows(&cd.e_q, &mut cd.m_lambda_factor);
        let scale = cd.e_g.norm() * cd.jacobian.norm();
        let rank_ok = cholesky_in_place(&mut cd.m_lambda_factor, "E_q E_qᵀ").is_ok()
            && (0..cd.m).all(|i| cd.m_lambda_factor[(i, i)] > 1e-9 * scale);
        if !rank_ok {
            return Err(self.rank_error());
        }
        mass_matrix_unchecked(model, d);
        d.mass_factor.copy_from(&d.mass);
        cholesky_in_place(&mut d.mass_factor, "mass matrix")?;
        cd.e_q.transpose_to(&mut cd.minv_eqt);
        cholesky_solve_columns(&d.mass_factor, &mut cd.minv_eqt);
        // M_λ⁻¹ = E_q M⁻¹ E_qᵀ, factor, and invert
        cd.e_q.mul_to(&cd.minv_eqt, &mut cd.m_lambda_factor);
        cholesky_in_place(&mut cd.m_lambda_factor, "E_q M⁻¹ E_qᵀ")
            .map_err(|_| self.rank_error())?;
        cd.m_lambda.fill_with_identity();
        cholesky_solve_columns(&cd.m_lambda_factor, &mut cd.m_lambda);
        cd.has_position = true;
        cd.has_velocity = false;
        Ok(())
    }

    /// Velocity-level update at `v` (n) after [`Self::update_position`]: `C q̇ + N`, `N`,
    /// the twist `V = J q̇`, `J̇ q̇`, `Ė_g`, `Ė_q q̇`. With `full = true` also the matrices
    /// `C(q, q̇)`, `J̇` and `Ė_q` (needed by augmented PD and for `C_u`).
    pub fn update_velocity(&self, cd: &mut ConstrainedData, v: &[f64], full: bool) -> Result<()> {
        check_vector("v", v, self.dof())?;
        if !cd.has_position {
            return Err(Error::InvalidParameter {
                what: "constrained data".into(),
                reason: "update_velocity needs update_position first".into(),
            });
        }
        let model = &self.model;
        let d = &mut cd.data;
        cd.qd.copy_from_slice(v);
        gravity_unchecked(model, d);
        rnea_unchecked(model, d, v, None, true);
        d.nle.copy_from(&d.tau);
        // J̇ q̇ is the frame's acceleration at q̈ = 0 without gravity: RNEA's body
        // accelerations carry the base's upward −g, (−Rᵀg, 0) in body coordinates
        let frame = model.frame(self.frame);
        let b = frame.body.expect("checked in new");
        let g_body = Motion::new(
            -(d.world_from_body[b].rot.transpose() * model.gravity()),
            nalgebra::Vector3::zeros(),
        );
        cd.jdot_qdot = frame
            .body_from_frame
            .act_inv_motion(&(d.a[b] - g_body))
            .to_vector();
        let vv = &cd.jacobian * &cd.qd;
        cd.twist = Motion::from_vector(&Vector6::from_column_slice(vv.as_slice()));
        self.constraint
            .jacobian_dot(&cd.pose, &cd.twist, &mut cd.e_g_dot)?;
        // Ė_q q̇ = Ė_g V + E_g J̇ q̇
        let tw = cd.twist.to_vector();
        cd.e_g_dot.mul_to(&tw, &mut cd.e_q_dot_qdot);
        cd.e_q_dot_qdot.gemv(1.0, &cd.e_g, &cd.jdot_qdot, 1.0);
        if full {
            coriolis_matrix_unchecked(model, d, v);
            frame_jacobian_dot_unchecked(model, d, v, self.frame);
            cd.jacobian_dot.copy_from(&d.jacobian_dot);
            // Ė_q = Ė_g J + E_g J̇
            cd.e_g_dot.mul_to(&cd.jacobian, &mut cd.e_q_dot);
            cd.e_q_dot.gemm(1.0, &cd.e_g, &cd.jacobian_dot, 1.0);
        }
        cd.has_velocity = true;
        cd.has_full = full;
        Ok(())
    }

    /// [`Self::update_position`] then [`Self::update_velocity`].
    pub fn update(&self, cd: &mut ConstrainedData, q: &[f64], v: &[f64], full: bool) -> Result<()> {
        self.update_position(cd, q)?;
        self.update_velocity(cd, v, full)
    }

    fn rank_error(&self) -> Error {
        Error::InvalidParameter {
            what: format!(
                "constraint '{}' at this configuration",
                self.constraint.name()
            ),
            reason: "E_q = E_g J has lost rank (a singular configuration)".into(),
        }
    }

    fn check_data(&self, cd: &ConstrainedData) -> Result<()> {
        if cd.n != self.dof() || cd.m != self.dim() {
            return Err(Error::InvalidParameter {
                what: "constrained data".into(),
                reason: format!(
                    "was made for n = {}, m = {}, but the robot has n = {}, m = {}",
                    cd.n,
                    cd.m,
                    self.dof(),
                    self.dim()
                ),
            });
        }
        Ok(())
    }

    fn need_position(cd: &ConstrainedData) -> Result<()> {
        if cd.has_position {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                what: "constrained data".into(),
                reason: "needs update_position first".into(),
            })
        }
    }

    fn need_velocity(cd: &ConstrainedData) -> Result<()> {
        if cd.has_velocity {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                what: "constrained data".into(),
                reason: "needs update (position and velocity) first".into(),
            })
        }
    }

    /// The contact parameters `λ` (m) of eq. (26) and the accelerations `q̈` (n) of eq.
    /// (18) under the joint torques `tau` (n), at the state of the last update. Writes
    /// `cd.lambda` and `cd.qdd`.
    pub fn dynamics(&self, cd: &mut ConstrainedData, tau: &[f64]) -> Result<()> {
        Self::need_velocity(cd)?;
        check_vector("tau", tau, self.dof())?;
        // w = M⁻¹ (C q̇ + N − τ)
        for ((w, nle), t) in cd.tmp_n.iter_mut().zip(cd.data.nle.iter()).zip(tau) {
            *w = nle - t;
        }
        cholesky_solve_slice(&cd.data.mass_factor, cd.tmp_n.as_mut_slice());
        // t = E_q w − Ė_q q̇ ; λ = M_λ t
        cd.e_q.mul_to(&cd.tmp_n, &mut cd.tmp_m);
        cd.tmp_m -= &cd.e_q_dot_qdot;
        cd.m_lambda.mul_to(&cd.tmp_m, &mut cd.lambda);
        // q̈ = −w + M⁻¹ E_qᵀ λ
        cd.qdd.copy_from(&cd.tmp_n);
        cd.qdd.gemv(1.0, &cd.minv_eqt, &cd.lambda, -1.0);
        Ok(())
    }

    /// Stateless forward dynamics (18) with (26): `(q̈, λ)` at `(q, q̇, τ)`.
    pub fn forward_dynamics<'a>(
        &self,
        cd: &'a mut ConstrainedData,
        q: &[f64],
        v: &[f64],
        tau: &[f64],
    ) -> Result<(&'a DVector<f64>, &'a DVector<f64>)> {
        self.update(cd, q, v, false)?;
        self.dynamics(cd, tau)?;
        Ok((&cd.qdd, &cd.lambda))
    }

    /// `β_qᵀ τ` (n) into `out`: the part of `tau` in `σ°` (eq. (15)), at the last position
    /// update. `α_qᵀ τ = τ − β_qᵀ τ`.
    pub fn beta_t_mul(
        &self,
        cd: &mut ConstrainedData,
        tau: &[f64],
        out: &mut DVector<f64>,
    ) -> Result<()> {
        Self::need_position(cd)?;
        check_vector("tau", tau, self.dof())?;
        if out.len() != self.dof() {
            return Err(Error::DimensionMismatch {
                what: "beta_t_mul out",
                expected: self.dof(),
                got: out.len(),
            });
        }
        beta_t_apply(cd, tau);
        out.copy_from(&cd.tmp_n);
        Ok(())
    }

    /// Splits `tau` (n) at `q` into `(τ_motion, τ_force)` with `τ_force = β_qᵀ τ ∈ σ°`
    /// and `τ_motion = α_qᵀ τ` in the mass-orthogonal complement (eq. (25)):
    /// `τ = τ_motion + τ_force`, `E_q M⁻¹ τ_motion = 0`. Writes `cd.tau_motion`, `cd.tau_force`.
    pub fn split_torque<'a>(
        &self,
        cd: &'a mut ConstrainedData,
        q: &[f64],
        tau: &[f64],
    ) -> Result<(&'a DVector<f64>, &'a DVector<f64>)> {
        check_vector("tau", tau, self.dof())?;
        self.update_position(cd, q)?;
        beta_t_apply(cd, tau);
        cd.tau_force.copy_from(&cd.tmp_n);
        for ((m, t), f) in cd.tau_motion.iter_mut().zip(tau).zip(cd.tau_force.iter()) {
            *m = t - f;
        }
        Ok((&cd.tau_motion, &cd.tau_force))
    }

    /// `β_qᵀ` (n×n, eq. (15)) at the last position update, into `out` (n×n). Allocates a
    /// temporary: meant for analysis, not for the control loop.
    pub fn beta_t(&self, cd: &ConstrainedData, out: &mut DMatrix<f64>) -> Result<()> {
        Self::need_position(cd)?;
        let n = self.dof();
        if out.shape() != (n, n) {
            return Err(Error::DimensionMismatch {
                what: "beta_t out (n·n entries)",
                expected: n * n,
                got: out.len(),
            });
        }
        // E_qᵀ M_λ (M⁻¹E_qᵀ)ᵀ
        let t = &cd.e_q.transpose() * &cd.m_lambda;
        t.mul_to(&cd.minv_eqt.transpose(), out);
        Ok(())
    }

    /// `λ_d = M_λ E_q M⁻¹ Jᵀ D_d` (eq. (50)) for a reference wrench `wrench = (ρ, l)` in the
    /// tool frame, at the last position update; writes `cd.lambda_d` and returns it.
    pub fn lambda_desired_from<'a>(
        &self,
        cd: &'a mut ConstrainedData,
        wrench: &Vector6<f64>,
    ) -> Result<&'a DVector<f64>> {
        Self::need_position(cd)?;
        crate::error::check_finite("wrench", wrench.as_slice())?;
        cd.jacobian.tr_mul_to(wrench, &mut cd.tmp_n);
        cd.minv_eqt.tr_mul_to(&cd.tmp_n, &mut cd.tmp_m);
        cd.m_lambda.mul_to(&cd.tmp_m, &mut cd.lambda_d);
        Ok(&cd.lambda_d)
    }

    /// Stateless [`Self::lambda_desired_from`] at `q`.
    pub fn lambda_desired<'a>(
        &self,
        cd: &'a mut ConstrainedData,
        q: &[f64],
        wrench: &Vector6<f64>,
    ) -> Result<&'a DVector<f64>> {
        self.update_position(cd, q)?;
        self.lambda_desired_from(cd, wrench)
    }

    /// `C_λ q̇ + N_λ = M_λ (E_q M⁻¹ (C q̇ + N) − Ė_q q̇)` (m, eq. (27)) at the last update,
    /// into `out`.
    pub fn c_lambda_qdot_plus_n_lambda(
        &self,
        cd: &mut ConstrainedData,
        out: &mut DVector<f64>,
    ) -> Result<()> {
        Self::need_velocity(cd)?;
        cd.tmp_n.copy_from(&cd.data.nle);
        cholesky_solve_slice(&cd.data.mass_factor, cd.tmp_n.as_mut_slice());
        cd.e_q.mul_to(&cd.tmp_n, &mut cd.tmp_m);
        cd.tmp_m -= &cd.e_q_dot_qdot;
        cd.m_lambda.mul_to(&cd.tmp_m, out);
        Ok(())
    }

    /// `N_λ = M_λ E_q M⁻¹ N` (m) at the last update, into `out`.
    pub fn n_lambda(&self, cd: &mut ConstrainedData, out: &mut DVector<f64>) -> Result<()> {
        Self::need_velocity(cd)?;
        cd.tmp_n.copy_from(&cd.data.gravity);
        cholesky_solve_slice(&cd.data.mass_factor, cd.tmp_n.as_mut_slice());
        cd.e_q.mul_to(&cd.tmp_n, &mut cd.tmp_m);
        cd.m_lambda.mul_to(&cd.tmp_m, out);
        Ok(())
    }

    /// The contact wrench `D = E_gᵀ λ` (6, in the tool frame) for parameters `lambda` (m),
    /// at the last position update.
    pub fn contact_wrench(
        &self,
        cd: &ConstrainedData,
        lambda: &DVector<f64>,
    ) -> Result<Vector6<f64>> {
        Self::need_position(cd)?;
        check_vector("lambda", lambda.as_slice(), self.dim())?;
        let mut w = Vector6::zeros();
        cd.e_g.tr_mul_to(lambda, &mut w);
        Ok(w)
    }

    /// The contact torques `D_q = E_qᵀ λ` (n, eq. (16)) for `lambda` (m), into `out` (n).
    pub fn contact_torques(
        &self,
        cd: &ConstrainedData,
        lambda: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> Result<()> {
        Self::need_position(cd)?;
        check_vector("lambda", lambda.as_slice(), self.dim())?;
        if out.len() != self.dof() {
            return Err(Error::DimensionMismatch {
                what: "contact_torques out",
                expected: self.dof(),
                got: out.len(),
            });
        }
        cd.e_q.tr_mul_to(lambda, out);
        Ok(())
    }
}

/// `cd.tmp_n = β_qᵀ τ = E_qᵀ M_λ (M⁻¹E_qᵀ)ᵀ τ`.
fn beta_t_apply(cd: &mut ConstrainedData, tau: &[f64]) {
    let tau_v = nalgebra::DVectorView::from_slice(tau, tau.len());
    cd.minv_eqt.tr_mul_to(&tau_v, &mut cd.tmp_m);
    cd.m_lambda.mul_to(&cd.tmp_m, &mut cd.tmp_m2);
    cd.e_q.tr_mul_to(&cd.tmp_m2, &mut cd.tmp_n);
}

/// The workspace of a [`ConstrainedRobot`]; every field is written by the updates and
/// methods whose docs name it.
#[derive(Clone, Debug)]
pub struct ConstrainedData {
    n: usize,
    m: usize,
    has_position: bool,
    has_velocity: bool,
    has_full: bool,
    /// The robot's dynamics workspace (M, its factor, C q̇ + N in `nle`, N in `gravity`,
    /// the Coriolis matrix after a full update).
    pub data: Data,
    /// `world_from_frame` of the constrained frame.
    pub pose: Se3,
    /// Its body twist `V = J q̇`.
    pub twist: Motion,
    /// Joint positions of the last position update.
    pub q: DVector<f64>,
    /// Joint velocities of the last velocity update.
    pub qd: DVector<f64>,
    /// Body-frame Jacobian `J` (6×n) of the constrained frame.
    pub jacobian: Matrix6xX<f64>,
    /// `J̇` (6×n) after a full update.
    pub jacobian_dot: Matrix6xX<f64>,
    /// `J̇ q̇` (6).
    pub jdot_qdot: Vector6<f64>,
    /// `Ψ_q(q)` (m).
    pub residual: DVector<f64>,
    /// `E_g` (m×6).
    pub e_g: TwistMatrix,
    /// `Ė_g` (m×6).
    pub e_g_dot: TwistMatrix,
    /// `E_q = E_g J` (m×n).
    pub e_q: DMatrix<f64>,
    /// `Ė_q` (m×n) after a full update.
    pub e_q_dot: DMatrix<f64>,
    /// `Ė_q q̇` (m).
    pub e_q_dot_qdot: DVector<f64>,
    /// `M⁻¹ E_qᵀ` (n×m).
    pub minv_eqt: DMatrix<f64>,
    /// `M_λ` (m×m).
    pub m_lambda: DMatrix<f64>,
    /// Cholesky factor of `M_λ⁻¹ = E_q M⁻¹ E_qᵀ`.
    pub m_lambda_factor: DMatrix<f64>,
    /// `λ` (m) of the last [`ConstrainedRobot::dynamics`].
    pub lambda: DVector<f64>,
    /// `q̈` (n) of the last [`ConstrainedRobot::dynamics`].
    pub qdd: DVector<f64>,
    /// `λ_d` (m) of the last [`ConstrainedRobot::lambda_desired_from`].
    pub lambda_d: DVector<f64>,
    /// `τ_motion` of the last [`ConstrainedRobot::split_torque`].
    pub tau_motion: DVector<f64>,
    /// `τ_force` of the last [`ConstrainedRobot::split_torque`].
    pub tau_force: DVector<f64>,
    tmp_n: DVector<f64>,
    tmp_m: DVector<f64>,
    tmp_m2: DVector<f64>,
}

impl ConstrainedData {
    /// Allocates every buffer for `robot`.
    pub fn new<C: Constraint>(robot: &ConstrainedRobot<C>) -> Self {
        let n = robot.dof();
        let m = robot.dim();
        Self {
            n,
            m,
            has_position: false,
            has_velocity: false,
            has_full: false,
            data: Data::new(robot.model()),
            pose: Se3::identity(),
            twist: Motion::zero(),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            jacobian: Matrix6xX::zeros(n),
            jacobian_dot: Matrix6xX::zeros(n),
            jdot_qdot: Vector6::zeros(),
            residual: DVector::zeros(m),
            e_g: TwistMatrix::zeros(m),
            e_g_dot: TwistMatrix::zeros(m),
            e_q: DMatrix::zeros(m, n),
            e_q_dot: DMatrix::zeros(m, n),
            e_q_dot_qdot: DVector::zeros(m),
            minv_eqt: DMatrix::zeros(n, m),
            m_lambda: DMatrix::zeros(m, m),
            m_lambda_factor: DMatrix::zeros(m, m),
            lambda: DVector::zeros(m),
            qdd: DVector::zeros(n),
            lambda_d: DVector::zeros(m),
            tau_motion: DVector::zeros(n),
            tau_force: DVector::zeros(n),
            tmp_n: DVector::zeros(n),
            tmp_m: DVector::zeros(m),
            tmp_m2: DVector::zeros(m),
        }
    }

    /// Number of joint coordinates.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Number of constraint rows.
    pub fn dim(&self) -> usize {
        self.m
    }

    /// Whether the last velocity update was a full one (`C`, `J̇`, `Ė_q` available).
    pub fn has_full_update(&self) -> bool {
        self.has_full
    }
}
