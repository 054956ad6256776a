//! The plant's dynamics in either phase (see the [module docs](super)): the stabilised
//! constrained dynamics (18) in contact, the free dynamics in flight, with friction,
//! disturbance and the held motor torques.

use std::sync::Arc;

use nalgebra::{DVector, Vector3, Vector6};

use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::Constraint;
use hfmc_core::linalg::cholesky_solve_slice;
use hfmc_core::model::JointDynamics;

use super::{DisturbanceFn, JOINT_VELOCITY_SCALE, Plant};
use crate::error::{Error, Result};

/// In contact (constrained) or in flight (free).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The contact holds: the stabilised constrained dynamics (18).
    Contact,
    /// The tool is off the surface: the unconstrained dynamics.
    Free,
}

/// The plant's right-hand side `ż = f(t, z)`, `z = (q, q̇)`, under the held motor torques
/// [`tau_motor`](Self::tau_motor).
///
/// Applied joint torques: `τ_a = sat(τ_motor) − τ_joint friction(q̇) + Jᵀ (w_dist + w_visc)
/// + λ_f Jᵀ w_dir`, with the disturbance `w_dist(t)`, the viscous contact force
/// `w_visc = (−c_v v_t, 0)` and the Coulomb part `w_dir = (−μ v_t/√(|v_t|²+v_s²), 0)` per
/// unit normal force `λ_f`.
///
/// In contact, the contact parameters are linear in the torque: `λ(τ) = λ(τ_0) − M_λ E_q
/// M⁻¹ δτ`. With `λ_1 = M_λ E_q M⁻¹ Jᵀ w_dir` (the map of eq. (50)) and `c` the normal
/// force per unit `λ` (`λ_n = cᵀλ`), the normal force that carries its own friction is
/// `λ_f = cᵀλ(τ_0) / (1 + cᵀλ_1)` (when `cᵀλ(τ_0) > 0`; no Coulomb force otherwise): one
/// extra solve instead of an iteration. `1 + cᵀλ_1 ≤ 0` (friction that would jam the tool
/// into the surface, Painlevé's paradox) is an error. The state derivative is then that of
/// the stabilised plant, `ż = (q̇, q̈) − γ (E⁺Ψ, E⁺E_q q̇)`, `E⁺ = E_qᵀ(E_qE_qᵀ)⁻¹`, as
/// [`crate::simulation::ClosedLoop`].
///
/// In flight `q̈ = M⁻¹ (τ_a − C q̇ − N)` (no contact force, no contact friction).
///
/// Evaluation allocates nothing (a disturbance function may, e.g. a Python callable).
pub struct PlantSystem {
    robot: ConstrainedRobot<Arc<dyn Constraint>>,
    cd: ConstrainedData,
    gamma: f64,
    phase: Phase,
    tau_motor: DVector<f64>,
    mu: f64,
    viscous: f64,
    v_scale: f64,
    joint_dynamics: Option<Vec<JointDynamics>>,
    effort: Option<Vec<f64>>,
    disturbance: Option<Arc<DisturbanceFn>>,
    // the last evaluation
    tau_applied: DVector<f64>,
    normal_force: f64,
    friction_force: Vector3<f64>,
    wrench: Vector6<f64>,
    // scratch
    c: DVector<f64>,
    lambda0: DVector<f64>,
    tmp_m: DVector<f64>,
    tmp_n: DVector<f64>,
    /// The stabilisation's scratch.
    scratch: Vec<f64>,
    tau1: DVector<f64>,
    /// `(t, z)` of the last successful evaluation (`t = NaN`: none, or inputs changed).
    last_t: f64,
    last_z: Vec<f64>,
}

impl PlantSystem {
    /// The plant `robot` with the options of `plant` (checked by [`Plant::validate`]),
    /// stabilised with `gamma`, starting in contact with zero motor torque.
    pub fn new(
        robot: ConstrainedRobot<Arc<dyn Constraint>>,
        plant: &Plant,
        gamma: f64,
    ) -> Result<Self> {
        let (n, m) = (robot.dof(), robot.dim());
        let model = robot.model();
        let joint_dynamics = plant
            .joint_friction
            .then(|| model.joint_dynamics().to_vec());
        let effort = plant.torque_limits.then(|| {
            model
                .joints()
                .iter()
                .map(|j| match j.limits {
                    Some(l) if l.effort > 0.0 => l.effort,
                    _ => f64::INFINITY,
                })
                .collect()
        });
        Ok(Self {
            cd: ConstrainedData::new(&robot),
            robot,
            gamma,
            phase: Phase::Contact,
            tau_motor: DVector::zeros(n),
            mu: plant.friction,
            viscous: plant.viscous_friction,
            v_scale: plant.sliding_velocity_scale,
            joint_dynamics,
            effort,
            disturbance: plant.disturbance.clone(),
            tau_applied: DVector::zeros(n),
            normal_force: 0.0,
            friction_force: Vector3::zeros(),
            wrench: Vector6::zeros(),
            c: DVector::zeros(m),
            lambda0: DVector::zeros(m),
            tmp_m: DVector::zeros(m),
            tmp_n: DVector::zeros(n),
            scratch: vec![0.0; super::stabilise::stabilisation_scratch(n, m)],
            tau1: DVector::zeros(n),
            last_t: f64::NAN,
            last_z: vec![0.0; 2 * n],
        })
    }

    /// The plant's constrained robot.
    pub fn robot(&self) -> &ConstrainedRobot<Arc<dyn Constraint>> {
        &self.robot
    }

    /// The quantities of the last evaluation (pose, `λ` in contact, …).
    pub fn data(&self) -> &ConstrainedData {
        &self.cd
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Sets the phase (the event logic of [`super::run`]).
    pub fn set_phase(&mut self, phase: Phase) {
        self.phase = phase;
        self.last_t = f64::NAN;
    }

    /// Whether the last evaluation was at exactly `(t, z)` with the current phase and
    /// torques (its quantities are then current).
    pub fn last_evaluated_at(&self, t: f64, z: &[f64]) -> bool {
        self.last_t == t && self.last_z.as_slice() == z
    }

    /// Whether the last evaluation was at the state `z` (at any time) with the current
    /// phase and torques.
    pub fn last_evaluated_state(&self, z: &[f64]) -> bool {
        !self.last_t.is_nan() && self.last_z.as_slice() == z
    }

    /// Whether the right-hand side under held torques is independent of time (no
    /// disturbance): an evaluation at the same state and another time is the same.
    pub fn is_autonomous(&self) -> bool {
        self.disturbance.is_none()
    }

    /// Sets the motor torques held until the next call, saturated to the effort limits
    /// when the plant has them. Allocates nothing.
    pub fn set_motor_torque(&mut self, tau: &[f64]) {
        self.last_t = f64::NAN;
        self.tau_motor.copy_from_slice(tau);
        if let Some(e) = &self.effort {
            for (t, l) in self.tau_motor.iter_mut().zip(e) {
                *t = t.clamp(-l, *l);
            }
        }
    }

    /// The held (saturated) motor torques.
    pub fn tau_motor(&self) -> &DVector<f64> {
        &self.tau_motor
    }

    /// All joint torques of the last evaluation: motor, joint friction, and the
    /// disturbance's and the contact friction's `Jᵀ w`.
    pub fn tau_applied(&self) -> &DVector<f64> {
        &self.tau_applied
    }

    /// The normal force `λ_n` of the last evaluation (0 in flight).
    pub fn normal_force(&self) -> f64 {
        self.normal_force
    }

    /// The tangential contact force on the tool (tool frame, N) of the last evaluation.
    pub fn friction_force(&self) -> &Vector3<f64> {
        &self.friction_force
    }

    /// The whole contact wrench on the tool `(ρ, l)` (tool frame) of the last evaluation:
    /// `E_gᵀλ` plus the tangential friction force; 0 in flight.
    pub fn contact_wrench(&self) -> &Vector6<f64> {
        &self.wrench
    }

    /// The gap `Ψ_1` at the last evaluation's configuration.
    pub fn gap(&self) -> Result<f64> {
        Ok(self.cd.residual()?[0])
    }

    /// The normal rate `(E_q q̇)_1` at the last evaluation's state.
    pub fn normal_rate(&self) -> Result<f64> {
        let e = self.cd.e_q()?;
        let v = self.cd.qd()?;
        Ok(e.row(0).iter().zip(v.iter()).map(|(a, b)| a * b).sum())
    }

    /// Evaluates the plant at `(t, z)` in its phase; writes `ż` into `dz` if given.
    pub fn evaluate(&mut self, t: f64, z: &[f64], dz: Option<&mut [f64]>) -> Result<()> {
        let n = self.robot.dof();
        hfmc_core::error::check_finite("t", &[t])?;
        hfmc_core::error::check_vector("z", z, 2 * n)?;
        let (q, v) = z.split_at(n);
        self.last_t = f64::NAN;
        self.robot.update(&mut self.cd, q, v, false)?;
        // motor torque and joint friction
        self.tau_applied.copy_from(&self.tau_motor);
        if let Some(jd) = &self.joint_dynamics {
            for ((t, d), w) in self.tau_applied.iter_mut().zip(jd).zip(v) {
                let s = (w * w + JOINT_VELOCITY_SCALE * JOINT_VELOCITY_SCALE).sqrt();
                *t -= d.damping * w + d.friction * w / s;
            }
        }
        // external wrench on the tool: disturbance and viscous contact friction
        let mut w_ext = match &self.disturbance {
            Some(f) => {
                let w = f(t)?;
                if let Some(i) = w.iter().position(|x| !x.is_finite()) {
                    return Err(hfmc_core::Error::NonFiniteInput {
                        what: "plant disturbance",
                        index: i,
                        value: w[i],
                    }
                    .into());
                }
                w
            }
            None => Vector6::zeros(),
        };
        let e_g = self.cd.e_g()?;
        let mut normal = Vector3::new(e_g[(0, 0)], e_g[(0, 1)], e_g[(0, 2)]);
        let len = normal.norm();
        if len > 0.0 {
            normal /= len;
        }
        let contact = self.phase == Phase::Contact;
        let vlin = self.cd.twist()?.lin;
        let v_t = vlin - normal * normal.dot(&vlin);
        self.friction_force = Vector3::zeros();
        if contact && self.viscous > 0.0 {
            self.friction_force = -self.viscous * v_t;
            for i in 0..3 {
                w_ext[i] += self.friction_force[i];
            }
        }
        self.cd.jacobian()?.tr_mul_to(&w_ext, &mut self.tmp_n);
        self.tau_applied += &self.tmp_n;
        if !contact {
            self.normal_force = 0.0;
            self.wrench = Vector6::zeros();
            self.last_t = t;
            self.last_z.copy_from_slice(z);
            return match dz {
                Some(dz) => self.derivative(dz),
                None => Ok(()),
            };
        }
        // c: the normal force per unit λ, c_i = nᵀ (linear part of row i of E_g)
        for i in 0..self.c.len() {
            self.c[i] = (0..3).map(|k| normal[k] * e_g[(i, k)]).sum();
        }
        self.robot
            .dynamics(&mut self.cd, self.tau_applied.as_slice())?;
        self.lambda0.copy_from(self.cd.lambda()?);
        let fn0 = self.c.dot(&self.lambda0);
        if self.mu > 0.0 && fn0 > 0.0 {
            let s = (v_t.norm_squared() + self.v_scale * self.v_scale).sqrt();
            let dir = -self.mu * v_t / s;
            let w_dir = Vector6::new(dir.x, dir.y, dir.z, 0.0, 0.0, 0.0);
            let lambda1 = self.robot.lambda_desired_from(&mut self.cd, &w_dir)?;
            let denom = 1.0 + self.c.dot(lambda1);
            if denom.is_nan() || denom <= 1e-12 {
                return Err(Error::Integration {
                    reason: format!(
                        "at t = {t} the contact friction (μ = {}) would drive the tool into \
                         the surface (1 + cᵀλ₁ = {denom:e}): Painlevé's paradox",
                        self.mu
                    ),
                });
            }
            let f = fn0 / denom;
            self.cd.jacobian()?.tr_mul_to(&w_dir, &mut self.tau1);
            self.tau_applied.axpy(f, &self.tau1, 1.0);
            self.friction_force += f * dir;
            self.robot
                .dynamics(&mut self.cd, self.tau_applied.as_slice())?;
        }
        let lambda = self.cd.lambda()?;
        self.normal_force = self.c.dot(lambda);
        self.wrench = self.robot.contact_wrench(&self.cd, lambda)?;
        for i in 0..3 {
            self.wrench[i] += self.friction_force[i];
        }
        self.last_t = t;
        self.last_z.copy_from_slice(z);
        match dz {
            Some(dz) => self.derivative(dz),
            None => Ok(()),
        }
    }

    /// The state derivative `ż` (2n) at the last evaluation (its state, phase and torques)
    /// into `dz`, from the quantities that evaluation left: in flight `q̈ = M⁻¹ (τ_a − C q̇ −
    /// N)`, in contact the stabilised `ż = (q̇, q̈) − γ (E⁺ Ψ_q, E⁺ E_q q̇)`, `E⁺ = Eᵀ (E Eᵀ)⁻¹`.
    /// Allocates nothing.
    ///
    /// # Errors
    /// No evaluation since the last change of phase or torque, or `dz` of the wrong length.
    pub fn derivative(&mut self, dz: &mut [f64]) -> Result<()> {
        let n = self.robot.dof();
        if self.last_t.is_nan() {
            return Err(Error::Integration {
                reason: "internal: the plant's derivative asked for before an evaluation".into(),
            });
        }
        if dz.len() != 2 * n {
            return Err(hfmc_core::Error::DimensionMismatch {
                what: "dz",
                expected: 2 * n,
                got: dz.len(),
            }
            .into());
        }
        let v = &self.last_z[n..];
        match self.phase {
            Phase::Free => {
                for ((a, t), h) in self
                    .tmp_n
                    .iter_mut()
                    .zip(self.tau_applied.iter())
                    .zip(self.cd.nle()?.iter())
                {
                    *a = t - h;
                }
                cholesky_solve_slice(self.cd.mass_factor()?, self.tmp_n.as_mut_slice());
                let (dq, dv) = dz.split_at_mut(n);
                dq.copy_from_slice(v);
                dv.copy_from_slice(self.tmp_n.as_slice());
                Ok(())
            }
            Phase::Contact => super::stabilise::stabilised_derivative(
                &self.cd,
                v,
                self.gamma,
                &mut self.scratch,
                dz,
            ),
        }
    }

    /// The impact at touch-down, in place on `z = (q, q̇⁻)`:
    /// `q̇⁺ = q̇⁻ − M⁻¹E_qᵀ M_λ (E_q q̇⁻ − w)`, `w = (−e (E_q q̇⁻)_1, 0, …)` (a plastic impact
    /// for `e = 0`). Returns the normal rates `((E_q q̇⁻)_1, (E_q q̇⁺)_1)`.
    pub fn impact(&mut self, z: &mut [f64], restitution: f64) -> Result<(f64, f64)> {
        self.last_t = f64::NAN;
        let n = self.robot.dof();
        let (q, v) = z.split_at_mut(n);
        self.robot.update(&mut self.cd, q, v, false)?;
        let cd = &self.cd;
        let vv = nalgebra::DVectorView::from_slice(v, n);
        cd.e_q()?.mul_to(&vv, &mut self.tmp_m);
        let before = self.tmp_m[0];
        if before < 0.0 {
            self.tmp_m[0] += restitution * before;
        }
        cd.m_lambda()?.mul_to(&self.tmp_m, &mut self.lambda0);
        cd.minv_eqt()?.mul_to(&self.lambda0, &mut self.tmp_n);
        for (a, d) in v.iter_mut().zip(self.tmp_n.iter()) {
            *a -= d;
        }
        let after: f64 = cd
            .e_q()?
            .row(0)
            .iter()
            .zip(v.iter())
            .map(|(a, b)| a * b)
            .sum();
        hfmc_core::error::check_finite("q̇ after the impact", v)?;
        Ok((before, after))
    }
}
