//! The constrained plant (paper eq. (18)) stabilised as Ascher, Chin, Petzold & Reich (1995),
//! closed with a [`HybridController`], as an [`OdeSystem`]; and the record of a run.
//!
//! State `z = (q, q̇)` (2n). With `h(z) = (Ψ_q(q), E_q q̇)` and
//! `F(z) = blockdiag(E_q⁺, E_q⁺)`, `E_q⁺ = E_qᵀ (E_q E_qᵀ)⁻¹`, the right-hand side is
//!
//! `ż = f(z) − γ F(z) h(z)`, `f(z) = (q̇, q̈)` with `q̈` from (18) under the controller's τ,
//!
//! whose invariant manifold `h = 0` attracts nearby solutions at rate `γ` (specs §5:
//! `γ = 5`, `E_q` from (52)).

use nalgebra::DVector;

use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::Constraint;
use hfmc_core::control::{ControlOutput, ForceLaw, HybridController, JointReference, MotionLaw};

use crate::error::Result;
use crate::integrators::{OdeSystem, RhsError};

/// A source of the joint reference `q_d(t)`, `q̇_d(t)`, `q̈_d(t)` (n each).
pub trait JointReferenceSource: Send {
    /// Writes the reference at `t`; must not allocate.
    fn eval(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<()>;
}

impl<T: JointReferenceSource + ?Sized> JointReferenceSource for Box<T> {
    fn eval(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<()> {
        (**self).eval(t, q, qd, qdd)
    }
}

/// A constant joint reference (pick and place): `q_d` fixed, `q̇_d = q̈_d = 0`.
#[derive(Clone, Debug)]
pub struct ConstantJointReference(pub Vec<f64>);

impl JointReferenceSource for ConstantJointReference {
    fn eval(&mut self, _t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<()> {
        q.copy_from_slice(&self.0);
        qd.fill(0.0);
        qdd.fill(0.0);
        Ok(())
    }
}

/// The stabilised constrained plant under a hybrid controller: an [`OdeSystem`] in
/// `z = (q, q̇)`.
///
/// The controller acts on `model`; the plant is `plant`. When `model` is `None` the
/// controller uses the plant's own model (the paper's "exact model") and the plant reuses
/// the controller's evaluation of `M`, `E_q`, … at the same state instead of repeating it.
pub struct ClosedLoop<C: Constraint, ML: MotionLaw, FL: ForceLaw, R: JointReferenceSource> {
    plant: ConstrainedRobot<C>,
    model: Option<ConstrainedRobot<C>>,
    controller: HybridController<ML, FL>,
    reference: R,
    gamma: f64,
    plant_cd: ConstrainedData,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    tau: DVector<f64>,
    /// The stabilisation's scratch.
    scratch: Vec<f64>,
}

impl<C: Constraint, ML: MotionLaw, FL: ForceLaw, R: JointReferenceSource> ClosedLoop<C, ML, FL, R> {
    /// Closes `plant` with `controller` (built for `model`, or for the plant itself when
    /// `model` is `None`) tracking `reference`, stabilised with `gamma ≥ 0`.
    pub fn new(
        plant: ConstrainedRobot<C>,
        model: Option<ConstrainedRobot<C>>,
        controller: HybridController<ML, FL>,
        reference: R,
        gamma: f64,
    ) -> Result<Self> {
        if !(gamma.is_finite() && gamma >= 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "gamma".into(),
                reason: format!("must be finite and ≥ 0, got {gamma}"),
            }
            .into());
        }
        if let Some(m) = &model
            && (m.dof() != plant.dof() || m.dim() != plant.dim())
        {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "controller model".into(),
                reason: format!(
                    "has n = {}, m = {}, the plant n = {}, m = {}",
                    m.dof(),
                    m.dim(),
                    plant.dof(),
                    plant.dim()
                ),
            }
            .into());
        }
        let (n, m) = (plant.dof(), plant.dim());
        Ok(Self {
            plant_cd: ConstrainedData::new(&plant),
            plant,
            model,
            controller,
            reference,
            gamma,
            q_ref: vec![0.0; n],
            qd_ref: vec![0.0; n],
            qdd_ref: vec![0.0; n],
            tau: DVector::zeros(n),
            scratch: vec![0.0; crate::plant::stabilise::stabilisation_scratch(n, m)],
        })
    }

    /// The plant.
    pub fn plant(&self) -> &ConstrainedRobot<C> {
        &self.plant
    }

    /// The controller.
    pub fn controller(&self) -> &HybridController<ML, FL> {
        &self.controller
    }

    /// The joint reference.
    pub fn reference_mut(&mut self) -> &mut R {
        &mut self.reference
    }

    /// The stabilisation parameter γ.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Number of joint coordinates n (the state has 2n).
    pub fn dof(&self) -> usize {
        self.plant.dof()
    }

    /// The plant's constrained quantities at the last evaluation (λ, q̈, E_q, Ψ_q, pose…).
    pub fn plant_data(&self) -> &ConstrainedData {
        if self.model.is_none() {
            self.controller.constrained_data()
        } else {
            &self.plant_cd
        }
    }

    /// The controller's output at the last evaluation.
    pub fn control_output(&self) -> &ControlOutput {
        self.controller.output()
    }

    /// The joint reference `(q_d, q̇_d, q̈_d)` at the last evaluation.
    pub fn joint_reference(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.q_ref, &self.qd_ref, &self.qdd_ref)
    }

    /// Evaluates reference, controller and plant at `(t, z)`: afterwards
    /// [`Self::plant_data`] holds `q̈` and `λ` and [`Self::control_output`] the torques.
    /// Writes `ż` into `dz` if given.
    pub fn evaluate(&mut self, t: f64, z: &[f64], dz: Option<&mut [f64]>) -> Result<()> {
        let n = self.dof();
        hfmc_core::error::check_finite("t", &[t])?;
        hfmc_core::error::check_vector("z", z, 2 * n)?;
        if let Some(dz) = &dz
            && dz.len() != 2 * n
        {
            return Err(hfmc_core::Error::DimensionMismatch {
                what: "dz",
                expected: 2 * n,
                got: dz.len(),
            }
            .into());
        }
        let (q, v) = z.split_at(n);
        self.reference
            .eval(t, &mut self.q_ref, &mut self.qd_ref, &mut self.qdd_ref)?;
        let reference = JointReference {
            q: &self.q_ref,
            qd: &self.qd_ref,
            qdd: &self.qdd_ref,
        };
        let sys = self.model.as_ref().unwrap_or(&self.plant);
        let out = self.controller.step(sys, t, q, v, &reference)?;
        self.tau.as_mut_slice().copy_from_slice(out.tau.as_slice());
        let cd = if self.model.is_none() {
            self.controller.constrained_data_mut()
        } else {
            self.plant.update(&mut self.plant_cd, q, v, false)?;
            &mut self.plant_cd
        };
        self.plant.dynamics(cd, self.tau.as_slice())?;
        let Some(dz) = dz else {
            return Ok(());
        };
        // ż = (q̇, q̈) − γ (E⁺ Ψ_q, E⁺ E_q q̇), E⁺ = Eᵀ (E Eᵀ)⁻¹
        crate::plant::stabilise::stabilised_derivative(cd, v, self.gamma, &mut self.scratch, dz)
    }
}

impl<C: Constraint, ML: MotionLaw, FL: ForceLaw, R: JointReferenceSource> OdeSystem
    for ClosedLoop<C, ML, FL, R>
{
    fn dim(&self) -> usize {
        2 * self.plant.dof()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> std::result::Result<(), RhsError> {
        self.evaluate(t, y, Some(dydt)).map_err(RhsError::new)
    }
}

/// Solver figures at one output sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolverSample {
    /// Last accepted step size.
    pub step: f64,
    /// Current order.
    pub order: usize,
    /// Right-hand-side evaluations so far.
    pub rhs_evals: u64,
    /// Rejected steps so far.
    pub rejected: u64,
}

/// Row-major `k × width` table of samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Width of a row.
    pub width: usize,
    /// The values, row after row.
    pub data: Vec<f64>,
}

impl Table {
    /// An empty table of rows of `width`.
    pub fn new(width: usize) -> Self {
        Self {
            width,
            data: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.width);
        self.data.extend_from_slice(row);
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.data.len().checked_div(self.width).unwrap_or(0)
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.width..(i + 1) * self.width]
    }

    /// Column `j` as a vector.
    pub fn column(&self, j: usize) -> Vec<f64> {
        (0..self.rows())
            .map(|i| self.data[i * self.width + j])
            .collect()
    }
}
