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
//! quantities through the accessors of [`ConstrainedData`] or call the methods that use them.
//! An accessor returns [`Error::StaleData`] for a quantity that the last update did not
//! compute (it failed, or only the position was updated), as RigidBodyDynamics.jl guards its
//! caches: a stale number is never read as a current one.
//!
//! # Numbers that do not come back silently
//!
//! - Every public method checks what it computes: a NaN or infinity from finite inputs (an
//!   input too large for `f64`, e.g. `q̇ = 1e200`) is [`Error::NonFiniteResult`] naming the
//!   likely input.
//! - [`ConditioningLimits`] bound how close to a singular configuration the position update
//!   goes (the defaults are documented there); beyond them it returns
//!   [`Error::SingularConfiguration`] with the condition estimate, instead of, e.g., a contact
//!   force of −1.85e8 N ten nano-radians away from a singularity.

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector6};

use crate::algorithms::{
    coriolis_matrix_unchecked, forward_kinematics_unchecked, frame_jacobian_dot_unchecked,
    frame_jacobian_unchecked, mass_matrix_and_gravity_unchecked, rnea_unchecked, world_from_frame,
};
use crate::constraints::{Constraint, TwistMatrix};
use crate::data::Data;
use crate::error::{CheckedInput, Error, Result, check_output, check_outputs, check_vector};
use crate::linalg::{
    cholesky_in_place, cholesky_solve_columns, cholesky_solve_slice, frobenius, mul_add_into,
    mul_into, tr_mul_into, transpose_into,
};
use crate::model::{FrameId, Model};
use crate::spatial::{Motion, Se3};

/// How close to a singular configuration [`ConstrainedRobot::update_position`] goes: three
/// condition estimates, each computed in O(n) or O(m²) from the factorisations the update
/// makes anyway (no allocation), each with a limit beyond which the update returns
/// [`Error::SingularConfiguration`]. A limit may be `+∞` (that check is off; an exact
/// breakdown of a factorisation is still an error).
///
/// - `rank` (default `1e5`): `‖E_g‖_F ‖J‖_F / min_i L_ii` with `L` the Cholesky factor of
///   `E_q E_qᵀ`. Since `min_i L_ii² ≥ λ_min(E_q E_qᵀ) = σ_min(E_q)²`, this is at most
///   `‖E_g‖ ‖J‖ / σ_min(E_q)` (for `m = 1` it equals it): how much smaller `E_q`'s weakest row
///   direction is than `E_g` and `J` would give. It catches a configuration where `E_q` loses
///   rank although `E_g` and `J` keep theirs: `M_λ` then grows like its square. Example: the
///   paper arm with `PointOnSurface.sphere((1, 0, 0.2), 0.4)` at `q = 1e-7 e₃` has
///   `8.5e6` (and `λ = −1.85e8 N` at rest); `q₃ = 1e-3` gives `850`, `q₃ = 0.1` gives `8.5`;
///   along the paper's run it stays below `16` (measured `15.7`; for the disc on the
///   sphere, `E_g`'s rows mix units). The default leaves more than three decades of room
///   above such regular states: it refuses states whose `σ_min(E_q)` is ~`1e4` times smaller
///   than along the paper's run, where `M_λ` (growing like `σ_min⁻²`) is ~`1e8` times larger.
/// - `mass` (default `1e10`): `max_i M_ii / min_i L_ii²` with `L` the Cholesky factor of `M`.
///   Since `max_i M_ii ≤ λ_max(M)` and `min_i L_ii² ≥ λ_min(M)`, this is a lower bound of
///   the 2-norm condition `κ₂(M)` (never a false alarm; the paper arm at `q = 1e-7 e₃`:
///   `2.8e3` with `κ₂ = 3.8e3`; at most `3.1e3` along the paper's run).
///   Beyond `1e10`, `q̈ = M⁻¹(…)` keeps fewer than ~6 significant digits (`κ ε`).
/// - `constraint` (default `1e12`): `‖A‖_F ‖A⁻¹‖_F` for `A = E_q M⁻¹ E_qᵀ = M_λ⁻¹`, whose
///   inverse `M_λ` the update forms anyway; `κ₂(A) ≤ ‖A‖_F ‖A⁻¹‖_F ≤ m κ₂(A)`. Beyond `1e12`
///   the contact parameters `λ` keep fewer than ~4 significant digits (the paper's run: at
///   most `6.0e2`). (`κ₂(A) ≤ κ₂(M)
///   κ₂(E_q)²`: it also grows near a loss of rank when `m ≥ 2`.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConditioningLimits {
    /// Limit of the condition estimate of `M` (default `1e10`).
    pub mass: f64,
    /// Limit of the condition estimate of `E_q M⁻¹ E_qᵀ` (default `1e12`).
    pub constraint: f64,
    /// Limit of `‖E_g‖_F ‖J‖_F / σ̂_min(E_q)` (default `1e5`).
    pub rank: f64,
}

impl Default for ConditioningLimits {
    fn default() -> Self {
        Self {
            mass: 1e10,
            constraint: 1e12,
            rank: 1e5,
        }
    }
}

impl ConditioningLimits {
    /// Checks that every limit is `≥ 1` (a condition number is never below 1) and not NaN.
    pub fn validate(&self) -> Result<()> {
        for (option, v) in [
            ("mass condition limit", self.mass),
            ("constraint condition limit", self.constraint),
            ("rank condition limit", self.rank),
        ] {
            if v.is_nan() || v < 1.0 {
                return Err(Error::InvalidOption {
                    option,
                    value: v.to_string(),
                    reason: "must be ≥ 1 (or +inf to switch the check off)".into(),
                });
            }
        }
        Ok(())
    }
}

/// The three condition estimates of [`ConditioningLimits`] at the last position update (see
/// [`ConstrainedData::conditions`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConditionEstimates {
    /// `max_i M_ii / min_i L_ii²` (a lower bound of `κ₂(M)`).
    pub mass: f64,
    /// `‖A‖_F ‖A⁻¹‖_F` for `A = E_q M⁻¹ E_qᵀ` (between `κ₂(A)` and `m κ₂(A)`).
    pub constraint: f64,
    /// `‖E_g‖_F ‖J‖_F / min_i L_ii` for `L L ᵀ = E_q E_qᵀ`.
    pub rank: f64,
}

/// A robot whose frame `frame` is held on a contact `constraint`.
#[derive(Clone, Debug)]
pub struct ConstrainedRobot<C: Constraint> {
    model: Model,
    constraint: C,
    frame: FrameId,
    limits: ConditioningLimits,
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
            limits: ConditioningLimits::default(),
        })
    }

    /// The same robot with other [`ConditioningLimits`].
    ///
    /// # Errors
    /// [`Error::InvalidOption`] for a limit below 1 or NaN.
    pub fn with_limits(mut self, limits: ConditioningLimits) -> Result<Self> {
        limits.validate()?;
        self.limits = limits;
        Ok(self)
    }

    /// The conditioning limits in force.
    pub fn limits(&self) -> &ConditioningLimits {
        &self.limits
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
    /// `E_g`, `E_q`, `M` and its factor, `N`, `M⁻¹ E_qᵀ` and `M_λ`. Invalidates every quantity of
    /// `cd` first, so that after a failure none reads as current.
    ///
    /// # Errors
    /// [`Error::SingularConfiguration`] beyond a [`ConditioningLimits`] limit (or where a
    /// factorisation breaks down); [`Error::NonFiniteResult`] if a quantity overflows.
    pub fn update_position(&self, cd: &mut ConstrainedData, q: &[f64]) -> Result<()> {
        check_vector("q", q, self.dof())?;
        self.check_data(cd)?;
        cd.fresh = Fresh::NONE;
        let model = &self.model;
        let (n, m) = (cd.n, cd.m);
        cd.q.copy_from_slice(q);
        let d = &mut cd.data;
        forward_kinematics_unchecked(model, d, q);
        cd.pose = world_from_frame(model, d, self.frame);
        frame_jacobian_unchecked(model, d, self.frame);
        // J moves to `cd` without a copy (`d.jacobian` gets the old buffer; the full
        // velocity update lends J back to `d` for J̇)
        std::mem::swap(&mut cd.jacobian, &mut d.jacobian);
        self.constraint
            .residual(&cd.pose, cd.residual.as_mut_slice())?;
        self.constraint.jacobian(&cd.pose, &mut cd.e_g)?;
        let (e_g, jac) = (cd.e_g.as_slice(), cd.jacobian.as_slice());
        mul_into(e_g, m, 6, jac, n, cd.e_q.as_mut_slice());
        let inputs: [CheckedInput<'_>; 1] = [("q", q, 1)];
        const F: &str = "ConstrainedRobot::update_position";
        let outputs = [
            ("pose translation", cd.pose.trans.as_slice()),
            ("J", cd.jacobian.as_slice()),
            ("residual", cd.residual.as_slice()),
            ("E_g", cd.e_g.as_slice()),
            ("E_q", cd.e_q.as_slice()),
        ];
        check_outputs(F, &outputs, &inputs)?;
        // E_q = E_g J must keep rank m relative to ‖E_g‖ ‖J‖ (else M_λ blows up): the
        // Cholesky pivots of its rows' Gram matrix bound σ_min(E_q) from above
        // (E_q E_qᵀ from the columns of E_qᵀ, which becomes M⁻¹ E_qᵀ below)
        transpose_into(cd.e_q.as_slice(), m, n, cd.minv_eqt.as_mut_slice());
        let e_qt = cd.minv_eqt.as_slice();
        tr_mul_into(e_qt, n, m, e_qt, m, cd.eet_factor.as_mut_slice());
        let scale = frobenius(cd.e_g.as_slice()) * frobenius(cd.jacobian.as_slice());
        let rank_condition = match cholesky_in_place(&mut cd.eet_factor, "E_q E_qᵀ") {
            Ok(()) => scale / min_diagonal(&cd.eet_factor),
            Err(_) => f64::INFINITY,
        };
        cd.conditions.rank = rank_condition;
        self.check_condition("E_q relative to ‖E_g‖‖J‖", rank_condition, self.limits.rank)?;
        // N(q) from CRBA's composite inertias, at three products a joint
        mass_matrix_and_gravity_unchecked(model, d);
        let outputs = [("M", d.mass.as_slice()), ("N", d.gravity.as_slice())];
        check_outputs(F, &outputs, &inputs)?;
        d.mass_factor
            .as_mut_slice()
            .copy_from_slice(d.mass.as_slice());
        let mass_condition = match cholesky_in_place(&mut d.mass_factor, "mass matrix") {
            Ok(()) => {
                let max_m = d
                    .mass
                    .as_slice()
                    .iter()
                    .step_by(n + 1)
                    .fold(0.0, |a, &b| f64::max(a, b));
                let min_l = min_diagonal(&d.mass_factor);
                max_m / (min_l * min_l)
            }
            Err(_) => f64::INFINITY,
        };
        cd.conditions.mass = mass_condition;
        self.check_condition("M", mass_condition, self.limits.mass)?;
        cholesky_solve_columns(&d.mass_factor, &mut cd.minv_eqt);
        // M_λ⁻¹ = E_q M⁻¹ E_qᵀ, factor, and invert
        let (e_q, minv_eqt) = (cd.e_q.as_slice(), cd.minv_eqt.as_slice());
        mul_into(e_q, m, n, minv_eqt, m, cd.m_lambda_factor.as_mut_slice());
        let a_norm = frobenius(cd.m_lambda_factor.as_slice());
        let factored = cholesky_in_place(&mut cd.m_lambda_factor, "E_q M⁻¹ E_qᵀ").is_ok();
        let constraint_condition = if factored {
            let m_lambda = cd.m_lambda.as_mut_slice();
            m_lambda.fill(0.0);
            m_lambda.iter_mut().step_by(m + 1).for_each(|d| *d = 1.0);
            cholesky_solve_columns(&cd.m_lambda_factor, &mut cd.m_lambda);
            a_norm * frobenius(cd.m_lambda.as_slice())
        } else {
            f64::INFINITY
        };
        cd.conditions.constraint = constraint_condition;
        self.check_condition("E_q M⁻¹ E_qᵀ", constraint_condition, self.limits.constraint)?;
        let outputs = [
            ("M⁻¹ E_qᵀ", cd.minv_eqt.as_slice()),
            ("M_λ", cd.m_lambda.as_slice()),
        ];
        check_outputs(F, &outputs, &inputs)?;
        cd.fresh.position = true;
        Ok(())
    }

    /// [`Error::SingularConfiguration`] if `condition` exceeds `limit`, or is `∞` (a
    /// factorisation broke down: an error even with the check switched off) or NaN.
    fn check_condition(&self, what: &'static str, condition: f64, limit: f64) -> Result<()> {
        if condition <= limit && condition.is_finite() {
            Ok(())
        } else {
            Err(Error::SingularConfiguration {
                what,
                condition,
                limit,
            })
        }
    }

    /// Velocity-level update at `v` (n) after [`Self::update_position`]: `C q̇ + N`,
    /// the twist `V = J q̇`, `J̇ q̇`, `Ė_g`, `Ė_q q̇`. With `full = true` also the matrices
    /// `C(q, q̇)`, `J̇` and `Ė_q` (needed by augmented PD and for `C_u`).
    pub fn update_velocity(&self, cd: &mut ConstrainedData, v: &[f64], full: bool) -> Result<()> {
        check_vector("v", v, self.dof())?;
        self.check_data(cd)?;
        cd.need_position("the velocity update")?;
        cd.fresh = Fresh {
            position: true,
            lambda_d: cd.fresh.lambda_d,
            split: cd.fresh.split,
            ..Fresh::NONE
        };
        let model = &self.model;
        let (n, m) = (cd.n, cd.m);
        let d = &mut cd.data;
        cd.qd.copy_from_slice(v);
        rnea_unchecked(model, d, v, None, true);
        d.nle.as_mut_slice().copy_from_slice(d.tau.as_slice());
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
        let mut tw = Vector6::zeros();
        mul_into(cd.jacobian.as_slice(), 6, n, v, 1, tw.as_mut_slice());
        cd.twist = Motion::from_vector(&tw);
        self.constraint
            .jacobian_dot(&cd.pose, &cd.twist, &mut cd.e_g_dot)?;
        // Ė_q q̇ = Ė_g V + E_g J̇ q̇
        let (e_g, e_g_dot) = (cd.e_g.as_slice(), cd.e_g_dot.as_slice());
        let e_q_dot_qdot = cd.e_q_dot_qdot.as_mut_slice();
        mul_into(e_g_dot, m, 6, tw.as_slice(), 1, e_q_dot_qdot);
        mul_add_into(e_g, m, 6, cd.jdot_qdot.as_slice(), 1, e_q_dot_qdot);
        if full {
            coriolis_matrix_unchecked(model, d, v);
            // J̇ reads J from `d`: lend it back for the call, and take J̇ the same way
            std::mem::swap(&mut cd.jacobian, &mut d.jacobian);
            frame_jacobian_dot_unchecked(model, d, v, self.frame);
            std::mem::swap(&mut cd.jacobian, &mut d.jacobian);
            std::mem::swap(&mut cd.jacobian_dot, &mut d.jacobian_dot);
            // Ė_q = Ė_g J + E_g J̇
            let e_q_dot = cd.e_q_dot.as_mut_slice();
            mul_into(e_g_dot, m, 6, cd.jacobian.as_slice(), n, e_q_dot);
            mul_add_into(e_g, m, 6, cd.jacobian_dot.as_slice(), n, e_q_dot);
        }
        let inputs: [CheckedInput<'_>; 2] = [("q", cd.q.as_slice(), 1), ("v", v, 2)];
        const F: &str = "ConstrainedRobot::update_velocity";
        let outputs = [
            ("C q̇ + N", d.nle.as_slice()),
            ("V", tw.as_slice()),
            ("J̇ q̇", cd.jdot_qdot.as_slice()),
            ("Ė_g", cd.e_g_dot.as_slice()),
            ("Ė_q q̇", cd.e_q_dot_qdot.as_slice()),
        ];
        check_outputs(F, &outputs, &inputs)?;
        if full {
            let outputs = [
                ("C", d.coriolis.as_slice()),
                ("J̇", cd.jacobian_dot.as_slice()),
                ("Ė_q", cd.e_q_dot.as_slice()),
            ];
            check_outputs(F, &outputs, &inputs)?;
        }
        cd.fresh.velocity = true;
        cd.fresh.full = full;
        Ok(())
    }

    /// [`Self::update_position`] then [`Self::update_velocity`].
    pub fn update(&self, cd: &mut ConstrainedData, q: &[f64], v: &[f64], full: bool) -> Result<()> {
        self.update_position(cd, q)?;
        self.update_velocity(cd, v, full)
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
        cd.need_position("the constrained data")
    }

    fn need_velocity(cd: &ConstrainedData) -> Result<()> {
        cd.need_velocity("the constrained data")
    }

    /// The contact parameters `λ` (m) of eq. (26) and the accelerations `q̈` (n) of eq.
    /// (18) under the joint torques `tau` (n), at the state of the last update. Writes
    /// `cd.lambda` and `cd.qdd`.
    pub fn dynamics(&self, cd: &mut ConstrainedData, tau: &[f64]) -> Result<()> {
        Self::need_velocity(cd)?;
        check_vector("tau", tau, self.dof())?;
        cd.fresh.dynamics = false;
        // w = M⁻¹ (C q̇ + N − τ)
        let (tmp_n, nle) = (cd.tmp_n.as_mut_slice(), cd.data.nle.as_slice());
        for ((w, nle), t) in tmp_n.iter_mut().zip(nle).zip(tau) {
            *w = nle - t;
        }
        cholesky_solve_slice(&cd.data.mass_factor, cd.tmp_n.as_mut_slice());
        let (n, m) = (cd.n, cd.m);
        // t = E_q w − Ė_q q̇ ; λ = M_λ t
        lambda_of_w(cd);
        cd.lambda.copy_from(&cd.tmp_m2);
        // q̈ = −w + M⁻¹ E_qᵀ λ
        for (a, w) in cd.qdd.as_mut_slice().iter_mut().zip(cd.tmp_n.as_slice()) {
            *a = -w;
        }
        let (minv_eqt, lambda) = (cd.minv_eqt.as_slice(), cd.lambda.as_slice());
        mul_add_into(minv_eqt, n, m, lambda, 1, cd.qdd.as_mut_slice());
        let inputs = [
            ("tau", tau, 1),
            ("v", cd.qd.as_slice(), 2),
            ("q", cd.q.as_slice(), 1),
        ];
        const F: &str = "ConstrainedRobot::dynamics";
        let outputs = [("lambda", cd.lambda.as_slice()), ("qdd", cd.qdd.as_slice())];
        check_outputs(F, &outputs, &inputs)?;
        cd.fresh.dynamics = true;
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
        let inputs = [("tau", tau, 1), ("q", cd.q.as_slice(), 1)];
        check_output(
            "ConstrainedRobot::beta_t_mul",
            "out",
            out.as_slice(),
            &inputs,
        )?;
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
        let inputs = [("tau", tau, 1), ("q", q, 1)];
        const F: &str = "ConstrainedRobot::split_torque";
        check_output(F, "tau_force", cd.tau_force.as_slice(), &inputs)?;
        check_output(F, "tau_motion", cd.tau_motion.as_slice(), &inputs)?;
        cd.fresh.split = true;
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
        let inputs = [("q", cd.q.as_slice(), 1)];
        check_output("ConstrainedRobot::beta_t", "out", out.as_slice(), &inputs)?;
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
        cd.fresh.lambda_d = false;
        let (n, m) = (cd.n, cd.m);
        let jac = cd.jacobian.as_slice();
        tr_mul_into(jac, 6, n, wrench.as_slice(), 1, cd.tmp_n.as_mut_slice());
        let (minv_eqt, tmp_n) = (cd.minv_eqt.as_slice(), cd.tmp_n.as_slice());
        tr_mul_into(minv_eqt, n, m, tmp_n, 1, cd.tmp_m.as_mut_slice());
        let (m_lambda, tmp_m) = (cd.m_lambda.as_slice(), cd.tmp_m.as_slice());
        mul_into(m_lambda, m, m, tmp_m, 1, cd.lambda_d.as_mut_slice());
        let inputs = [("wrench", wrench.as_slice(), 1), ("q", cd.q.as_slice(), 1)];
        let out = cd.lambda_d.as_slice();
        check_output("ConstrainedRobot::lambda_desired", "lambda_d", out, &inputs)?;
        cd.fresh.lambda_d = true;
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
    /// into `out`. (`E_q M⁻¹ (C q̇ + N)` as `(M⁻¹ E_qᵀ)ᵀ (C q̇ + N)`, with the `M⁻¹ E_qᵀ` of
    /// the position update: m·n products instead of a solve with `M`.)
    pub fn c_lambda_qdot_plus_n_lambda(
        &self,
        cd: &mut ConstrainedData,
        out: &mut DVector<f64>,
    ) -> Result<()> {
        Self::need_velocity(cd)?;
        let (n, m) = (cd.n, cd.m);
        if out.len() != m {
            return Err(Error::DimensionMismatch {
                what: "c_lambda_qdot_plus_n_lambda out",
                expected: m,
                got: out.len(),
            });
        }
        let (minv_eqt, nle) = (cd.minv_eqt.as_slice(), cd.data.nle.as_slice());
        tr_mul_into(minv_eqt, n, m, nle, 1, cd.tmp_m.as_mut_slice());
        let (tmp_m, e_q_dot_qdot) = (cd.tmp_m.as_mut_slice(), cd.e_q_dot_qdot.as_slice());
        for (t, e) in tmp_m.iter_mut().zip(e_q_dot_qdot) {
            *t -= e;
        }
        let (m_lambda, tmp_m) = (cd.m_lambda.as_slice(), cd.tmp_m.as_slice());
        mul_into(m_lambda, m, m, tmp_m, 1, out.as_mut_slice());
        let inputs = [("v", cd.qd.as_slice(), 2), ("q", cd.q.as_slice(), 1)];
        let f = "ConstrainedRobot::c_lambda_qdot_plus_n_lambda";
        check_output(f, "out", out.as_slice(), &inputs)?;
        Ok(())
    }

    /// `N_λ = M_λ E_q M⁻¹ N` (m) at the last update, into `out`.
    pub fn n_lambda(&self, cd: &mut ConstrainedData, out: &mut DVector<f64>) -> Result<()> {
        Self::need_velocity(cd)?;
        cd.tmp_n.copy_from(&cd.data.gravity);
        cholesky_solve_slice(&cd.data.mass_factor, cd.tmp_n.as_mut_slice());
        cd.e_q.mul_to(&cd.tmp_n, &mut cd.tmp_m);
        cd.m_lambda.mul_to(&cd.tmp_m, out);
        let inputs = [("q", cd.q.as_slice(), 1)];
        check_output("ConstrainedRobot::n_lambda", "out", out.as_slice(), &inputs)?;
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
        let inputs = [("lambda", lambda.as_slice(), 1), ("q", cd.q.as_slice(), 1)];
        check_output(
            "ConstrainedRobot::contact_wrench",
            "D",
            w.as_slice(),
            &inputs,
        )?;
        Ok(w)
    }

    /// The contact parameters `λ` (m) whose wrench `E_gᵀ λ` is nearest to `wrench` (6, in the
    /// tool frame), at the last position update: the least-squares inverse of
    /// [`contact_wrench`](Self::contact_wrench),
    ///
    /// `λ = (E_g E_gᵀ)⁻¹ E_g D`, the minimiser of `‖E_gᵀ λ − D‖₂`.
    ///
    /// A wrench in the contact's wrench space (`D = E_gᵀ λ`) gives back that `λ` exactly (to
    /// round-off); any other wrench (a measured one, with friction and noise in directions
    /// the contact cannot transmit) gives the `λ` of its orthogonal projection onto that
    /// space. The norm is the plain Euclidean one on `(ρ, l)` (N and N·m), the same metric in
    /// which `E_g` is written. Writes `out` (m); allocates nothing (the m×m normal matrix,
    /// m ≤ 6, lives on the stack).
    ///
    /// # Errors
    /// [`Error::StaleData`] without a position update; [`Error::NonFiniteInput`] for a NaN or
    /// infinity in `wrench`; [`Error::DimensionMismatch`] unless `out` has m entries;
    /// [`Error::NotPositiveDefinite`] if `E_g` has lost rank (`E_g E_gᵀ` singular).
    pub fn lambda_from_wrench(
        &self,
        cd: &ConstrainedData,
        wrench: &Vector6<f64>,
        out: &mut DVector<f64>,
    ) -> Result<()> {
        Self::need_position(cd)?;
        check_vector("wrench", wrench.as_slice(), 6)?;
        let m = self.dim();
        if out.len() != m {
            return Err(Error::DimensionMismatch {
                what: "lambda_from_wrench out",
                expected: m,
                got: out.len(),
            });
        }
        // 1 ≤ m ≤ 6 is checked by ConstrainedRobot::new, so G fits the 6×6 stack buffer
        let e = &cd.e_g;
        // G = E_g E_gᵀ (m×m) and b = E_g D, column-major in stack buffers
        let mut g = [0.0f64; 36];
        for i in 0..m {
            out[i] = (0..6).map(|k| e[(i, k)] * wrench[k]).sum();
            for j in 0..=i {
                let s: f64 = (0..6).map(|k| e[(i, k)] * e[(j, k)]).sum();
                g[i + j * m] = s;
                g[j + i * m] = s;
            }
        }
        // Cholesky G = L Lᵀ in the lower triangle
        for j in 0..m {
            let mut d = g[j + j * m];
            for k in 0..j {
                d -= g[j + k * m] * g[j + k * m];
            }
            if !(d > 0.0 && d.is_finite()) {
                return Err(Error::NotPositiveDefinite {
                    what: "E_g E_gᵀ",
                    pivot: j,
                    value: d,
                });
            }
            let d = d.sqrt();
            g[j + j * m] = d;
            for i in j + 1..m {
                let mut s = g[i + j * m];
                for k in 0..j {
                    s -= g[i + k * m] * g[j + k * m];
                }
                g[i + j * m] = s / d;
            }
        }
        // L y = b, then Lᵀ λ = y
        for i in 0..m {
            let mut s = out[i];
            for k in 0..i {
                s -= g[i + k * m] * out[k];
            }
            out[i] = s / g[i + i * m];
        }
        for i in (0..m).rev() {
            let mut s = out[i];
            for k in i + 1..m {
                s -= g[k + i * m] * out[k];
            }
            out[i] = s / g[i + i * m];
        }
        let inputs = [("wrench", wrench.as_slice(), 1), ("q", cd.q.as_slice(), 1)];
        check_output(
            "ConstrainedRobot::lambda_from_wrench",
            "lambda",
            out.as_slice(),
            &inputs,
        )?;
        Ok(())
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
        let inputs = [("lambda", lambda.as_slice(), 1), ("q", cd.q.as_slice(), 1)];
        check_output(
            "ConstrainedRobot::contact_torques",
            "D_q",
            out.as_slice(),
            &inputs,
        )?;
        Ok(())
    }
}

/// The smallest diagonal entry of `l` (a Cholesky factor: positive diagonal).
fn min_diagonal(l: &DMatrix<f64>) -> f64 {
    l.as_slice()
        .iter()
        .step_by(l.nrows() + 1)
        .fold(f64::INFINITY, |a, &b| f64::min(a, b))
}

/// `cd.tmp_m = E_q w − Ė_q q̇` and `cd.tmp_m2 = M_λ cd.tmp_m` for `w = cd.tmp_n` (the
/// contact parameters (26) for `w = M⁻¹ (C q̇ + N − τ)`).
fn lambda_of_w(cd: &mut ConstrainedData) {
    let (n, m) = (cd.n, cd.m);
    mul_into(
        cd.e_q.as_slice(),
        m,
        n,
        cd.tmp_n.as_slice(),
        1,
        cd.tmp_m.as_mut_slice(),
    );
    let (tmp_m, e_q_dot_qdot) = (cd.tmp_m.as_mut_slice(), cd.e_q_dot_qdot.as_slice());
    for (t, e) in tmp_m.iter_mut().zip(e_q_dot_qdot) {
        *t -= e;
    }
    let (m_lambda, tmp_m) = (cd.m_lambda.as_slice(), cd.tmp_m.as_slice());
    mul_into(m_lambda, m, m, tmp_m, 1, cd.tmp_m2.as_mut_slice());
}

/// `cd.tmp_n = β_qᵀ τ = E_qᵀ M_λ (M⁻¹E_qᵀ)ᵀ τ`.
fn beta_t_apply(cd: &mut ConstrainedData, tau: &[f64]) {
    let (n, m) = (cd.n, cd.m);
    tr_mul_into(
        cd.minv_eqt.as_slice(),
        n,
        m,
        tau,
        1,
        cd.tmp_m.as_mut_slice(),
    );
    let (m_lambda, tmp_m) = (cd.m_lambda.as_slice(), cd.tmp_m.as_slice());
    mul_into(m_lambda, m, m, tmp_m, 1, cd.tmp_m2.as_mut_slice());
    let (e_q, tmp_m2) = (cd.e_q.as_slice(), cd.tmp_m2.as_slice());
    tr_mul_into(e_q, m, n, tmp_m2, 1, cd.tmp_n.as_mut_slice());
}

/// Which groups of quantities of a [`ConstrainedData`] are current.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Fresh {
    position: bool,
    velocity: bool,
    full: bool,
    dynamics: bool,
    lambda_d: bool,
    split: bool,
}

impl Fresh {
    const NONE: Fresh = Fresh {
        position: false,
        velocity: false,
        full: false,
        dynamics: false,
        lambda_d: false,
        split: false,
    };
}

/// The workspace of a [`ConstrainedRobot`]. Its quantities are read through accessors that
/// return [`Error::StaleData`] unless the update that computes them succeeded at the current
/// state: the position-level ones need [`ConstrainedRobot::update_position`], the
/// velocity-level ones [`ConstrainedRobot::update_velocity`] after it, the matrices `C`, `J̇`,
/// `Ė_q` a full velocity update, `λ` and `q̈` [`ConstrainedRobot::dynamics`], `λ_d`
/// [`ConstrainedRobot::lambda_desired_from`], `τ_motion`, `τ_force`
/// [`ConstrainedRobot::split_torque`]. Every update first invalidates what it recomputes (and
/// a position update everything), so a failed update leaves nothing that reads as current.
#[derive(Clone, Debug)]
pub struct ConstrainedData {
    n: usize,
    m: usize,
    fresh: Fresh,
    conditions: ConditionEstimates,
    data: Data,
    pose: Se3,
    twist: Motion,
    q: DVector<f64>,
    qd: DVector<f64>,
    jacobian: Matrix6xX<f64>,
    jacobian_dot: Matrix6xX<f64>,
    jdot_qdot: Vector6<f64>,
    residual: DVector<f64>,
    e_g: TwistMatrix,
    e_g_dot: TwistMatrix,
    e_q: DMatrix<f64>,
    e_q_dot: DMatrix<f64>,
    e_q_dot_qdot: DVector<f64>,
    minv_eqt: DMatrix<f64>,
    m_lambda: DMatrix<f64>,
    m_lambda_factor: DMatrix<f64>,
    eet_factor: DMatrix<f64>,
    lambda: DVector<f64>,
    qdd: DVector<f64>,
    lambda_d: DVector<f64>,
    tau_motion: DVector<f64>,
    tau_force: DVector<f64>,
    tmp_n: DVector<f64>,
    tmp_m: DVector<f64>,
    tmp_m2: DVector<f64>,
}

/// Accessors, each `Err(StaleData)` unless its group is current.
macro_rules! accessors {
    ($($group:ident, $needs:literal { $($(#[$doc:meta])* $name:ident: $ty:ty = $($field:ident).+;)+ })+) => {
        $($(
            $(#[$doc])*
            ///
            /// # Errors
            #[doc = concat!("[`Error::StaleData`] unless ", $needs, " succeeded at the current state.")]
            pub fn $name(&self) -> Result<&$ty> {
                if self.fresh.$group {
                    Ok(&self.$($field).+)
                } else {
                    Err(Error::StaleData {
                        what: stringify!($name),
                        needs: $needs,
                    })
                }
            }
        )+)+
    };
}

impl ConstrainedData {
    accessors! {
        position, "the position update" {
            /// `world_from_frame` of the constrained frame.
            pose: Se3 = pose;
            /// Joint positions of the last position update.
            q: DVector<f64> = q;
            /// Body-frame Jacobian `J` (6×n) of the constrained frame.
            jacobian: Matrix6xX<f64> = jacobian;
            /// `Ψ_q(q)` (m).
            residual: DVector<f64> = residual;
            /// `E_g` (m×6).
            e_g: TwistMatrix = e_g;
            /// `E_q = E_g J` (m×n).
            e_q: DMatrix<f64> = e_q;
            /// `M⁻¹ E_qᵀ` (n×m).
            minv_eqt: DMatrix<f64> = minv_eqt;
            /// `M_λ` (m×m).
            m_lambda: DMatrix<f64> = m_lambda;
            /// Cholesky factor of `M_λ⁻¹ = E_q M⁻¹ E_qᵀ`.
            m_lambda_factor: DMatrix<f64> = m_lambda_factor;
            /// Cholesky factor `L` of `E_q E_qᵀ` (m×m, lower triangle; the rank check's
            /// factorisation), e.g. for `E_q⁺ = E_qᵀ (E_q E_qᵀ)⁻¹`.
            eet_factor: DMatrix<f64> = eet_factor;
            /// The mass matrix `M` (n×n).
            mass: DMatrix<f64> = data.mass;
            /// The Cholesky factor of `M`.
            mass_factor: DMatrix<f64> = data.mass_factor;
            /// `N(q)` (n), formed with `M` from its composite inertias.
            gravity: DVector<f64> = data.gravity;
            /// The condition estimates of [`ConditioningLimits`] at this configuration.
            conditions: ConditionEstimates = conditions;
        }
        velocity, "the velocity update" {
            /// Joint velocities of the last velocity update.
            qd: DVector<f64> = qd;
            /// The frame's body twist `V = J q̇`.
            twist: Motion = twist;
            /// `J̇ q̇` (6).
            jdot_qdot: Vector6<f64> = jdot_qdot;
            /// `Ė_g` (m×6).
            e_g_dot: TwistMatrix = e_g_dot;
            /// `Ė_q q̇` (m).
            e_q_dot_qdot: DVector<f64> = e_q_dot_qdot;
            /// `C(q, q̇) q̇ + N(q)` (n).
            nle: DVector<f64> = data.nle;
        }
        full, "a full velocity update (full = true)" {
            /// `J̇` (6×n).
            jacobian_dot: Matrix6xX<f64> = jacobian_dot;
            /// `Ė_q` (m×n).
            e_q_dot: DMatrix<f64> = e_q_dot;
            /// The Coriolis matrix `C(q, q̇)` (n×n).
            coriolis: DMatrix<f64> = data.coriolis;
        }
        dynamics, "ConstrainedRobot::dynamics" {
            /// `λ` (m) of the last [`ConstrainedRobot::dynamics`].
            lambda: DVector<f64> = lambda;
            /// `q̈` (n) of the last [`ConstrainedRobot::dynamics`].
            qdd: DVector<f64> = qdd;
        }
        lambda_d, "ConstrainedRobot::lambda_desired_from" {
            /// `λ_d` (m) of the last [`ConstrainedRobot::lambda_desired_from`].
            lambda_d: DVector<f64> = lambda_d;
        }
        split, "ConstrainedRobot::split_torque" {
            /// `τ_motion` of the last [`ConstrainedRobot::split_torque`].
            tau_motion: DVector<f64> = tau_motion;
            /// `τ_force` of the last [`ConstrainedRobot::split_torque`].
            tau_force: DVector<f64> = tau_force;
        }
    }

    /// The robot's dynamics workspace as scratch for other computations (e.g. the
    /// algorithms of [`crate::algorithms`] at another state). Invalidates every quantity:
    /// the next read needs a new update.
    pub fn scratch_data(&mut self) -> &mut Data {
        self.fresh = Fresh::NONE;
        &mut self.data
    }

    fn need_position(&self, what: &'static str) -> Result<()> {
        if self.fresh.position {
            Ok(())
        } else {
            Err(Error::StaleData {
                what,
                needs: "the position update",
            })
        }
    }

    fn need_velocity(&self, what: &'static str) -> Result<()> {
        if self.fresh.velocity {
            Ok(())
        } else {
            Err(Error::StaleData {
                what,
                needs: "the velocity update",
            })
        }
    }
    /// Allocates every buffer for `robot`.
    pub fn new<C: Constraint>(robot: &ConstrainedRobot<C>) -> Self {
        let n = robot.dof();
        let m = robot.dim();
        Self {
            n,
            m,
            fresh: Fresh::NONE,
            conditions: ConditionEstimates::default(),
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
            eet_factor: DMatrix::zeros(m, m),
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
        self.fresh.full
    }

    /// Whether the position-level quantities are current.
    pub fn has_position_update(&self) -> bool {
        self.fresh.position
    }

    /// Whether the velocity-level quantities are current.
    pub fn has_velocity_update(&self) -> bool {
        self.fresh.velocity
    }
}
