//! `hfmc.ConstrainedRobot`: a robot whose tool frame is held on a contact.

use std::sync::Arc;

use hfmc_core::FrameId;
use hfmc_core::algorithms;
use hfmc_core::constrained::{ConditioningLimits, ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::{Constraint, TwistMatrix};
use hfmc_core::error::check_output;
use hfmc_core::partition::Partition;
use hfmc_core::spatial::Se3;
use nalgebra::{DMatrix, DVector, Vector6};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::base::{PyConstraint, margin_of, projection, projector_options};
use crate::conversions::{matrix_out, vector, vector_out, vector6};
use crate::errors::{core_call, core_err, input_error};
use crate::robot::PyRobot;

/// Two arrays returned together.
type Pair<'py, T> = (Bound<'py, T>, Bound<'py, T>);

/// The core constrained robot held by the Python classes.
pub type SharedSystem = ConstrainedRobot<Arc<dyn Constraint>>;

/// A robot whose frame `frame` is held on a contact `constraint` (paper §3–§7).
///
/// Every method is stateless (it takes the state it needs) and takes array-likes; a wrong
/// shape, NaN or infinity raises `hfmc.InputError`, and so does a finite input so large that
/// a result overflows (the message names it). `residual`, `constraint_jacobian`,
/// `constraint_bias`, `contact_wrench` and `contact_torques` also work where E_q loses rank;
/// the other methods refuse configurations beyond the conditioning limits (`hfmc.SolverError`
/// carrying the condition estimate): `rank_condition_limit` (default 1e5) on
/// ‖E_g‖_F‖J‖_F / σ_min(E_q), `mass_condition_limit` (default 1e10) on the condition of M,
/// `constraint_condition_limit` (default 1e12) on that of E_q M⁻¹ E_qᵀ (see the Rust
/// `ConditioningLimits`; `float("inf")` switches a check off).
#[pyclass(name = "ConstrainedRobot", module = "hfmc")]
pub struct PyConstrainedRobot {
    sys: SharedSystem,
    cd: ConstrainedData,
    robot: Py<PyRobot>,
    constraint: Py<PyConstraint>,
    frame_name: String,
}

impl PyConstrainedRobot {
    /// The core system (cloned by the controller, so that it never borrows this object).
    pub fn system(&self) -> &SharedSystem {
        &self.sys
    }

    fn q(&self, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(q, "q", self.sys.dof())
    }

    fn v(&self, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(v, "v", self.sys.dof())
    }

    fn lambda(&self, lam: &Bound<'_, PyAny>) -> PyResult<DVector<f64>> {
        Ok(DVector::from_vec(vector(lam, "lam", self.sys.dim())?))
    }

    fn frame(&self) -> FrameId {
        self.sys.frame()
    }

    /// The tool pose and `E_g` at `q` (no rank needed).
    fn pose_and_e_g(&mut self, q: &[f64]) -> PyResult<(Se3, TwistMatrix)> {
        let (model, frame) = (self.sys.model(), self.sys.frame());
        let data = self.cd.scratch_data();
        let c = self.sys.constraint();
        core_call(|| {
            let g = algorithms::frame_pose(model, data, q, frame)?;
            let mut e_g = TwistMatrix::zeros(c.dim());
            c.jacobian(&g, &mut e_g)?;
            Ok((g, e_g))
        })
    }

    /// `E_q = E_g J` at `q` (no rank needed).
    fn e_q(&mut self, q: &[f64]) -> PyResult<DMatrix<f64>> {
        let (_, e_g) = self.pose_and_e_g(q)?;
        let (model, frame) = (self.sys.model(), self.frame());
        let j = algorithms::frame_jacobian(model, self.cd.scratch_data(), q, frame)
            .map_err(core_err)?;
        Ok(&e_g * j)
    }
}

#[pymethods]
impl PyConstrainedRobot {
    /// Couples `robot`'s frame `frame` to `constraint` (needs 1 ≤ m < n and a frame that the
    /// joints move). The robot's model is copied.
    #[new]
    #[pyo3(signature = (
        robot,
        constraint,
        frame = "ee",
        *,
        rank_condition_limit = ConditioningLimits::default().rank,
        mass_condition_limit = ConditioningLimits::default().mass,
        constraint_condition_limit = ConditioningLimits::default().constraint,
    ))]
    fn new(
        robot: &Bound<'_, PyRobot>,
        constraint: &Bound<'_, PyConstraint>,
        frame: &str,
        rank_condition_limit: f64,
        mass_condition_limit: f64,
        constraint_condition_limit: f64,
    ) -> PyResult<Self> {
        let model = robot.borrow().model().clone();
        let c = constraint.get().shared();
        if c.dim() >= model.dof() {
            return Err(input_error(format!(
                "constraint '{}' has m = {} rows, but the robot has only n = {} joint \
                 coordinates (needs m < n)",
                c.name(),
                c.dim(),
                model.dof()
            )));
        }
        let limits = ConditioningLimits {
            mass: mass_condition_limit,
            constraint: constraint_condition_limit,
            rank: rank_condition_limit,
        };
        let sys = ConstrainedRobot::with_frame_name(model, c, frame)
            .and_then(|s| s.with_limits(limits))
            .map_err(core_err)?;
        let cd = ConstrainedData::new(&sys);
        Ok(Self {
            sys,
            cd,
            robot: robot.clone().unbind(),
            constraint: constraint.clone().unbind(),
            frame_name: frame.to_string(),
        })
    }

    /// The robot (the object given; its model was copied).
    #[getter]
    fn robot(&self, py: Python<'_>) -> Py<PyRobot> {
        self.robot.clone_ref(py)
    }

    /// The constraint.
    #[getter]
    fn constraint(&self, py: Python<'_>) -> Py<PyConstraint> {
        self.constraint.clone_ref(py)
    }

    /// Name of the constrained frame.
    #[getter(frame)]
    fn frame_name(&self) -> &str {
        &self.frame_name
    }

    /// Number of joint coordinates n.
    #[getter]
    fn dof(&self) -> usize {
        self.sys.dof()
    }

    /// Number of constraint rows m.
    #[getter]
    fn dim(&self) -> usize {
        self.sys.dim()
    }

    /// Number of free coordinates f = n − m.
    #[getter]
    fn free_dof(&self) -> usize {
        self.sys.free_dof()
    }

    /// Ψ_q(q), (m,).
    fn residual<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let (model, frame) = (self.sys.model(), self.sys.frame());
        let data = self.cd.scratch_data();
        let c = self.sys.constraint();
        let mut out = vec![0.0; c.dim()];
        core_call(|| {
            let g = algorithms::frame_pose(model, data, &q, frame)?;
            c.residual(&g, &mut out)
        })?;
        Ok(vector_out(py, &out))
    }

    /// E_q(q) = E_g J, (m, n): Ψ̇_q = E_q q̇.
    fn constraint_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        Ok(matrix_out(py, &self.e_q(&q)?))
    }

    /// Ė_q q̇ = Ė_g V + E_g J̇ q̇, (m,) (eq. (12)): with it, E_q q̈ + Ė_q q̇ = 0 on Σ.
    fn constraint_bias<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let (g, e_g) = self.pose_and_e_g(&q)?;
        let (model, frame) = (self.sys.model(), self.sys.frame());
        let data = self.cd.scratch_data();
        let c = self.sys.constraint();
        let bias = core_call(|| {
            let twist = algorithms::frame_velocity(model, data, &q, &v, frame)?;
            let jdqd = algorithms::frame_jdot_qdot(model, data, &q, &v, frame)?;
            let mut e_g_dot = TwistMatrix::zeros(c.dim());
            c.jacobian_dot(&g, &twist, &mut e_g_dot)?;
            let bias = &e_g_dot * twist.to_vector() + &e_g * jdqd;
            let inputs = [("q", q.as_slice(), 1), ("v", v.as_slice(), 2)];
            check_output(
                "ConstrainedRobot.constraint_bias",
                "bias",
                bias.as_slice(),
                &inputs,
            )?;
            Ok(bias)
        })?;
        Ok(vector_out(py, bias.as_slice()))
    }

    /// Constrained forward dynamics: (q̈ (n,), λ (m,)) of eqs. (18) and (26) under the joint
    /// torques `tau` (n,): M q̈ + C q̇ + N = τ + E_qᵀ λ with E_q q̈ + Ė_q q̇ = 0.
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let tau = vector(tau, "tau", self.sys.dof())?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let (qdd, lam) = core_call(|| {
            let (qdd, lam) = sys.forward_dynamics(cd, &q, &v, &tau)?;
            Ok((qdd.clone(), lam.clone()))
        })?;
        Ok((
            vector_out(py, qdd.as_slice()),
            vector_out(py, lam.as_slice()),
        ))
    }

    /// The mass-orthogonal split (25) of `tau` (n,) at `q`: (τ_motion, τ_force) with
    /// τ_force = β_qᵀ τ ∈ σ°, τ_motion = α_qᵀ τ (E_q M⁻¹ τ_motion = 0), τ = τ_motion + τ_force.
    fn split_torque<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let tau = vector(tau, "tau", self.sys.dof())?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let (motion, force) = core_call(|| {
            let (m, f) = sys.split_torque(cd, &q, &tau)?;
            Ok((m.clone(), f.clone()))
        })?;
        Ok((
            vector_out(py, motion.as_slice()),
            vector_out(py, force.as_slice()),
        ))
    }

    /// λ_d = M_λ E_q M⁻¹ Jᵀ D_d (eq. (50)), (m,), for the wrench `wrench` = (ρ, l) (6,) in
    /// the tool frame: E_gᵀ λ_d = D_d for every D_d that the contact can transmit.
    fn lambda_desired<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        wrench: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let w = vector6(wrench, "wrench")?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let lam = core_call(|| sys.lambda_desired(cd, &q, &w).cloned())?;
        Ok(vector_out(py, lam.as_slice()))
    }

    /// The contact parameters λ (m,) whose wrench E_gᵀ λ is nearest to `wrench` (6,) =
    /// (force, torque) in the tool frame, at `q`: λ = (E_g E_gᵀ)⁻¹ E_g D, the least-squares
    /// inverse of `contact_wrench` (what a force/torque sensor's reading maps to).
    fn lambda_from_wrench<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        wrench: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let w = vector6(wrench, "wrench")?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let mut lam = DVector::zeros(sys.dim());
        core_call(|| {
            sys.update_position(cd, &q)?;
            sys.lambda_from_wrench(cd, &w, &mut lam)
        })?;
        Ok(vector_out(py, lam.as_slice()))
    }

    /// M_λ = (E_q M⁻¹ E_qᵀ)⁻¹, (m, m) (eq. (27)).
    fn mass_lambda<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        core_call(|| sys.update_position(cd, &q))?;
        Ok(matrix_out(py, self.cd.m_lambda().map_err(core_err)?))
    }

    /// The projectors (α_qᵀ, β_qᵀ), (n, n) each (eqs. (15), (17)): β_qᵀ = E_qᵀ M_λ E_q M⁻¹
    /// onto σ° along σ°⊥, α_qᵀ = I − β_qᵀ.
    fn projectors<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let n = self.sys.dof();
        let (sys, cd) = (&self.sys, &mut self.cd);
        core_call(|| sys.update_position(cd, &q))?;
        let mut beta_t = DMatrix::zeros(n, n);
        self.sys.beta_t(&self.cd, &mut beta_t).map_err(core_err)?;
        let alpha_t = DMatrix::identity(n, n) - &beta_t;
        Ok((matrix_out(py, &alpha_t), matrix_out(py, &beta_t)))
    }

    /// C_λ q̇ + N_λ = M_λ (E_q M⁻¹ (C q̇ + N) − Ė_q q̇), (m,) (eq. (27)): with it,
    /// −λ + C_λ q̇ + N_λ = M_λ E_q M⁻¹ τ (26).
    fn c_lambda_qdot_plus_n_lambda<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let mut out = DVector::zeros(self.sys.dim());
        let (sys, cd) = (&self.sys, &mut self.cd);
        core_call(|| {
            sys.update(cd, &q, &v, false)?;
            sys.c_lambda_qdot_plus_n_lambda(cd, &mut out)
        })?;
        Ok(vector_out(py, out.as_slice()))
    }

    /// The contact wrench D = E_gᵀ λ, (6,) = (force, torque) in the tool frame, at `q` for
    /// the contact parameters `lam` (m,).
    fn contact_wrench<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        lam: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let lam = self.lambda(lam)?;
        let (_, e_g) = self.pose_and_e_g(&q)?;
        let w: Vector6<f64> = e_g.tr_mul(&lam);
        let inputs = [("lam", lam.as_slice(), 1), ("q", q.as_slice(), 1)];
        check_output(
            "ConstrainedRobot.contact_wrench",
            "D",
            w.as_slice(),
            &inputs,
        )
        .map_err(core_err)?;
        Ok(vector_out(py, w.as_slice()))
    }

    /// The contact torques D_q = E_qᵀ λ, (n,) (eq. (16)), at `q` for `lam` (m,).
    fn contact_torques<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        lam: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let lam = self.lambda(lam)?;
        let e_q = self.e_q(&q)?;
        let d_q = e_q.tr_mul(&lam);
        let inputs = [("lam", lam.as_slice(), 1), ("q", q.as_slice(), 1)];
        check_output(
            "ConstrainedRobot.contact_torques",
            "D_q",
            d_q.as_slice(),
            &inputs,
        )
        .map_err(core_err)?;
        Ok(vector_out(py, d_q.as_slice()))
    }

    /// The coordinate partition A, (f, n), at `q` from the SVD of E_q(q) (paper §9.1,
    /// remark (ii)): orthonormal rows spanning the null space of E_q, so [A; E_q] is regular.
    fn partition<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let p = core_call(|| Partition::at(sys, cd, &q))?;
        Ok(matrix_out(py, p.matrix()))
    }

    /// The constraint's `cone_margin(lam)`: ≥ 0 inside the wrench cone.
    fn cone_margin(&self, lam: &Bound<'_, PyAny>) -> PyResult<f64> {
        let lam = self.lambda(lam)?;
        margin_of(&**self.sys.constraint(), lam.as_slice())
    }

    /// The constraint's `lifts_off(lam)`.
    fn lifts_off(&self, lam: &Bound<'_, PyAny>) -> PyResult<bool> {
        let lam = self.lambda(lam)?;
        Ok(self.sys.constraint().cone().lifts_off(lam.as_slice()))
    }

    /// The constraint's `project_wrench(lam)`: the nearest λ in the wrench cone (Clarabel);
    /// raises `hfmc.SolverError` on failure.
    #[pyo3(signature = (lam, *, max_iter = 50, time_limit = None, tol = 1e-9, accept_almost_solved = true))]
    fn project_wrench<'py>(
        &self,
        py: Python<'py>,
        lam: &Bound<'py, PyAny>,
        max_iter: u32,
        time_limit: Option<f64>,
        tol: f64,
        accept_almost_solved: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let lam = self.lambda(lam)?;
        let options = projector_options(max_iter, time_limit, tol, accept_almost_solved);
        let p = projection(&**self.sys.constraint(), lam.as_slice(), &options)?;
        Ok(vector_out(py, &p.lambda))
    }

    /// Pickle support: `ConstrainedRobot(robot, constraint, frame, **limits)`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let args = (
            self.robot.clone_ref(py),
            self.constraint.clone_ref(py),
            self.frame_name.as_str(),
        )
            .into_pyobject(py)?;
        let l = self.sys.limits();
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("rank_condition_limit", l.rank)?;
        kwargs.set_item("mass_condition_limit", l.mass)?;
        kwargs.set_item("constraint_condition_limit", l.constraint)?;
        crate::pickling::reduce_class(py, "ConstrainedRobot", None, args, Some(kwargs))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "ConstrainedRobot(robot='{}', constraint={}, frame='{}', n={}, m={})",
            self.robot.borrow(py).model().name(),
            self.constraint
                .bind(py)
                .repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "<constraint>".into()),
            self.frame_name,
            self.sys.dof(),
            self.sys.dim()
        )
    }
}
