//! The hybrid force/motion controller of the paper (§7–§9): any motion law on the
//! independent coordinates `u` combined with any force law on the contact parameters `λ`,
//!
//! `τ = M B_u M_u⁻¹ τ_u + E_qᵀ τ_λ` (34), `τ_motion = M B_u M_u⁻¹ τ_u` (32),
//! `τ_force = E_qᵀ τ_λ` (33),
//!
//! which decouples the loops into `M_u ü + C_u u̇ + N_u = τ_u` (35) and
//! `−λ + C_λ q̇ + N_λ = τ_λ` (36). Shipped laws: [`ComputedTorque`] (37),
//! [`AugmentedPd`] (42), [`PickAndPlace`] (45) for the motion loop and
//! [`ForceComputedTorque`] (38) and [`ForcePi`] (38 around a measured force) for the force loop; implement [`MotionLaw`] or [`ForceLaw`]
//! for your own. The reference wrench is a field on the manifold ([`WrenchField`]) turned
//! into `λ_d` by (50); it can be projected into the contact's wrench cone before use.

use nalgebra::{DMatrix, DVector, Vector6};

use crate::cone::{ProjectorOptions, WrenchProjector, cone_margin, project_exact};
use crate::constrained::{ConstrainedData, ConstrainedRobot};
use crate::constraints::Constraint;
use crate::error::{CheckedInput, Error, Result, check_output, check_vector};
use crate::linalg::cholesky_solve_slice;
use crate::partition::{PartitionData, PartitionSchedule};
use crate::spatial::Se3;

/// What a motion law sees at one step (all in the partition's coordinates, size f).
#[derive(Debug)]
pub struct MotionContext<'a> {
    /// Time.
    pub t: f64,
    /// `u = A q`.
    pub u: &'a DVector<f64>,
    /// `u̇ = A q̇`.
    pub u_dot: &'a DVector<f64>,
    /// `u_d = A q_d`.
    pub u_ref: &'a DVector<f64>,
    /// `u̇_d = A q̇_d`.
    pub u_dot_ref: &'a DVector<f64>,
    /// `ü_d = A q̈_d`.
    pub u_ddot_ref: &'a DVector<f64>,
    /// `e_u = u − u_d`.
    pub e_u: &'a DVector<f64>,
    /// `ė_u = u̇ − u̇_d`.
    pub e_u_dot: &'a DVector<f64>,
    /// `M_u` (f×f).
    pub m_u: &'a DMatrix<f64>,
    /// `N_u`.
    pub n_u: &'a DVector<f64>,
    /// `C_u u̇ + N_u`.
    pub c_u_u_dot_plus_n_u: &'a DVector<f64>,
    /// `C_u` (f×f), present when the law asked for it ([`MotionLaw::needs_coriolis_matrix`]).
    pub c_u: Option<&'a DMatrix<f64>>,
}

/// A control law for the motion loop (35): returns `τ_u` (f).
pub trait MotionLaw: Send {
    /// A short name for logs.
    fn name(&self) -> &str;
    /// Whether the law needs the matrix `C_u` (costs the Coriolis matrix and `J̇`).
    fn needs_coriolis_matrix(&self) -> bool {
        false
    }
    /// Writes `τ_u` (f) into `tau_u`; must not allocate.
    fn compute(&mut self, ctx: &MotionContext<'_>, tau_u: &mut DVector<f64>) -> Result<()>;
}

/// What a force law sees at one step (size m, except `q`, `q_dot`: n).
#[derive(Debug)]
pub struct ForceContext<'a> {
    /// Time.
    pub t: f64,
    /// Joint positions `q` (n) the step was evaluated at.
    pub q: &'a [f64],
    /// Joint velocities `q̇` (n).
    pub q_dot: &'a [f64],
    /// The wrench the force/torque sensor reported (6, tool frame, `(ρ, l)` as
    /// [`ConstrainedRobot::contact_wrench`]); `None` without a sensor (or before its first
    /// sample). Set with [`HybridController::set_measured_wrench`].
    pub measured_wrench: Option<&'a Vector6<f64>>,
    /// The contact parameters the measured wrench maps to,
    /// [`ConstrainedRobot::lambda_from_wrench`] (m); `Some` exactly when `measured_wrench` is.
    pub lambda_measured: Option<&'a DVector<f64>>,
    /// `λ_d`, after the projection into the wrench cone if that is enabled.
    pub lambda_ref: &'a DVector<f64>,
    /// `M_λ` (m×m).
    pub m_lambda: &'a DMatrix<f64>,
    /// `C_λ q̇ + N_λ`.
    pub c_lambda_q_dot_plus_n_lambda: &'a DVector<f64>,
}

/// A control law for the force loop (36): returns `τ_λ` (m).
pub trait ForceLaw: Send {
    /// A short name for logs.
    fn name(&self) -> &str;
    /// Writes `τ_λ` (m) into `tau_lambda`; must not allocate.
    fn compute(&mut self, ctx: &ForceContext<'_>, tau_lambda: &mut DVector<f64>) -> Result<()>;
}

/// PD gains `K_P`, `K_D` (f×f).
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    /// Stiffness `K_P`.
    pub kp: DMatrix<f64>,
    /// Damping `K_D`.
    pub kd: DMatrix<f64>,
}

impl Gains {
    /// Full gain matrices (f×f each, finite).
    pub fn new(kp: DMatrix<f64>, kd: DMatrix<f64>) -> Result<Self> {
        let f = kp.nrows();
        for (what, m) in [("K_P", &kp), ("K_D", &kd)] {
            if m.shape() != (f, f) || f == 0 {
                return Err(Error::InvalidParameter {
                    what: what.into(),
                    reason: format!("is {}×{}, needs {f}×{f}", m.nrows(), m.ncols()),
                });
            }
            if m.iter().any(|v| !v.is_finite()) {
                return Err(Error::InvalidParameter {
                    what: what.into(),
                    reason: "has a non-finite entry".into(),
                });
            }
        }
        Ok(Self { kp, kd })
    }

    /// `K_P = kp·I`, `K_D = kd·I` (f×f).
    pub fn diagonal(f: usize, kp: f64, kd: f64) -> Result<Self> {
        Self::new(DMatrix::identity(f, f) * kp, DMatrix::identity(f, f) * kd)
    }

    /// The paper's gains (§11): critically damped, `K_P = 10 I`, `K_D = 2√10 I`.
    pub fn paper(f: usize) -> Self {
        Self::diagonal(f, 10.0, 2.0 * 10f64.sqrt()).expect("finite gains")
    }

    /// f.
    pub fn dim(&self) -> usize {
        self.kp.nrows()
    }

    /// `out = −K_D ė − K_P e`.
    fn feedback(&self, e: &DVector<f64>, e_dot: &DVector<f64>, out: &mut DVector<f64>) {
        self.kp.mul_to(e, out);
        out.gemv(-1.0, &self.kd, e_dot, -1.0);
    }
}

/// Computed torque for the motion loop, eq. (37):
/// `τ_u = M_u (ü_d − K_D ė_u − K_P e_u) + C_u u̇ + N_u`; closed loop (39)
/// `ë_u + K_D ė_u + K_P e_u = 0`.
#[derive(Clone, Debug)]
pub struct ComputedTorque {
    gains: Gains,
    tmp: DVector<f64>,
}

impl ComputedTorque {
    /// With these gains.
    pub fn new(gains: Gains) -> Self {
        let f = gains.dim();
        Self {
            gains,
            tmp: DVector::zeros(f),
        }
    }

    /// The gains.
    pub fn gains(&self) -> &Gains {
        &self.gains
    }
}

impl MotionLaw for ComputedTorque {
    fn name(&self) -> &str {
        "computed_torque"
    }

    fn compute(&mut self, ctx: &MotionContext<'_>, tau_u: &mut DVector<f64>) -> Result<()> {
        check_law_size(self.name(), self.gains.dim(), ctx.u.len())?;
        self.gains.feedback(ctx.e_u, ctx.e_u_dot, &mut self.tmp);
        self.tmp += ctx.u_ddot_ref;
        ctx.m_u.mul_to(&self.tmp, tau_u);
        *tau_u += ctx.c_u_u_dot_plus_n_u;
        Ok(())
    }
}

/// Augmented PD for the motion loop, eq. (42):
/// `τ_u = M_u ü_d + C_u u̇_d + N_u − K_D ė_u − K_P e_u`; closed loop (43)
/// `M_u ë_u + C_u ė_u + K_D ė_u + K_P e_u = 0` (stable because `Ṁ_u − 2C_u` is skew).
#[derive(Clone, Debug)]
pub struct AugmentedPd {
    gains: Gains,
    tmp: DVector<f64>,
}

impl AugmentedPd {
    /// With these gains.
    pub fn new(gains: Gains) -> Self {
        let f = gains.dim();
        Self {
            gains,
            tmp: DVector::zeros(f),
        }
    }
}

impl MotionLaw for AugmentedPd {
    fn name(&self) -> &str {
        "augmented_pd"
    }

    fn needs_coriolis_matrix(&self) -> bool {
        true
    }

    fn compute(&mut self, ctx: &MotionContext<'_>, tau_u: &mut DVector<f64>) -> Result<()> {
        check_law_size(self.name(), self.gains.dim(), ctx.u.len())?;
        let c_u = ctx.c_u.ok_or_else(|| Error::Law {
            law: self.name().into(),
            reason: "needs C_u, which the controller did not compute".into(),
        })?;
        self.gains.feedback(ctx.e_u, ctx.e_u_dot, &mut self.tmp);
        self.tmp += ctx.n_u;
        ctx.m_u.mul_to(ctx.u_ddot_ref, tau_u);
        tau_u.gemv(1.0, c_u, ctx.u_dot_ref, 1.0);
        *tau_u += &self.tmp;
        Ok(())
    }
}

/// Pick-and-place on the constraint manifold, eq. (45), for a constant reference:
/// `τ_u = N_u − K_D ė_u − K_P e_u`.
#[derive(Clone, Debug)]
pub struct PickAndPlace {
    gains: Gains,
}

impl PickAndPlace {
    /// With these gains.
    pub fn new(gains: Gains) -> Self {
        Self { gains }
    }
}

impl MotionLaw for PickAndPlace {
    fn name(&self) -> &str {
        "pick_and_place"
    }

    fn compute(&mut self, ctx: &MotionContext<'_>, tau_u: &mut DVector<f64>) -> Result<()> {
        check_law_size(self.name(), self.gains.dim(), ctx.u.len())?;
        self.gains.feedback(ctx.e_u, ctx.e_u_dot, tau_u);
        *tau_u += ctx.n_u;
        Ok(())
    }
}

/// Computed torque for the force loop, eq. (38): `τ_λ = −λ_d + C_λ q̇ + N_λ`; closed loop
/// (40) `λ = λ_d`.
#[derive(Clone, Debug, Default)]
pub struct ForceComputedTorque;

impl ForceLaw for ForceComputedTorque {
    fn name(&self) -> &str {
        "computed_torque"
    }

    fn compute(&mut self, ctx: &ForceContext<'_>, tau_lambda: &mut DVector<f64>) -> Result<()> {
        tau_lambda.copy_from(ctx.c_lambda_q_dot_plus_n_lambda);
        *tau_lambda -= ctx.lambda_ref;
        Ok(())
    }
}

/// A proportional-integral force loop around the feedforward (38):
///
/// `τ_λ = −λ_cmd + C_λ q̇ + N_λ`, `λ_cmd = λ_d + K_F e + K_I z`, `e = λ_d − λ_meas`,
/// `z = ∫ e dt`,
///
/// with `λ_meas` = [`ForceContext::lambda_measured`], the force sensor's reading mapped to
/// the contact parameters. Against the exact model (38) already gives `λ = λ_d` (40); the PI
/// terms remove what the model gets wrong (a heavier tool, friction, an unmodelled
/// torque): against a plant whose `λ` is the commanded one offset by a constant `Δ` the
/// integral converges to `K_I z = −Δ` and the force error to zero, where (38) keeps the
/// error `Δ` for ever.
///
/// - **Without a measurement** (`lambda_measured` is `None`) the law is (38) exactly and
///   the integral is held (the time without a measurement is not integrated).
/// - **Sampled control.** The integral is advanced in the law itself, by the time since
///   the previous call (backward rectangle: `z_k = z_{k−1} + e_k (t_k − t_{k−1})`; the
///   first call after construction or [`reset`](Self::reset) only records its time). It is therefore meant to be
///   called once per controller sample (zero-order hold between samples). Under a
///   continuous-time integrator, which evaluates the law at trial times and steps back
///   after a rejected step, the integral would have to be a state of the integrator
///   instead; a call at an earlier time than the previous one is refused
///   ([`Error::Law`]) rather than integrated backwards. [`reset`](Self::reset) restarts it.
/// - **Anti-windup**: after each update every component of the integral state is clamped,
///   `|z_i| ≤ z_max,i` (N·s for a force row, N·m·s for a moment row), so that after a
///   saturation or a loss of contact the integral cannot have wound up beyond
///   `K_I z_max`. `z_max,i = ∞` disables the clamp of that row.
///
/// Allocates nothing in [`compute`](ForceLaw::compute).
#[derive(Clone, Debug)]
pub struct ForcePi {
    kf: DMatrix<f64>,
    ki: DMatrix<f64>,
    z_max: DVector<f64>,
    z: DVector<f64>,
    last_t: Option<f64>,
    e: DVector<f64>,
    cmd: DVector<f64>,
}

impl ForcePi {
    /// Gains `K_F`, `K_I` (m×m, finite) and the clamp of the integral state `z_max` (m,
    /// each `> 0`, `∞` allowed).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a gain of the wrong shape or with a non-finite entry,
    /// or a `z_max` of the wrong size or with an entry that is not `> 0` (NaN included).
    pub fn new(kf: DMatrix<f64>, ki: DMatrix<f64>, z_max: DVector<f64>) -> Result<Self> {
        let m = kf.nrows();
        for (what, g) in [("K_F", &kf), ("K_I", &ki)] {
            if g.shape() != (m, m) || m == 0 {
                return Err(Error::InvalidParameter {
                    what: what.into(),
                    reason: format!("is {}×{}, needs {m}×{m} with m ≥ 1", g.nrows(), g.ncols()),
                });
            }
            if g.iter().any(|v| !v.is_finite()) {
                return Err(Error::InvalidParameter {
                    what: what.into(),
                    reason: "has a non-finite entry".into(),
                });
            }
        }
        if z_max.len() != m {
            return Err(Error::InvalidParameter {
                what: "integral limit z_max".into(),
                reason: format!("has {} entries, needs {m}", z_max.len()),
            });
        }
        if let Some(i) = z_max.iter().position(|v| v.is_nan() || *v <= 0.0) {
            return Err(Error::InvalidParameter {
                what: "integral limit z_max".into(),
                reason: format!("entry {i} is {}, needs > 0 (∞ for no clamp)", z_max[i]),
            });
        }
        Ok(Self {
            kf,
            ki,
            z_max,
            z: DVector::zeros(m),
            last_t: None,
            e: DVector::zeros(m),
            cmd: DVector::zeros(m),
        })
    }

    /// `K_F = kf·I`, `K_I = ki·I` (m×m) and the same clamp `z_max` on every row.
    ///
    /// # Errors
    /// As [`new`](Self::new).
    pub fn diagonal(m: usize, kf: f64, ki: f64, z_max: f64) -> Result<Self> {
        Self::new(
            DMatrix::identity(m, m) * kf,
            DMatrix::identity(m, m) * ki,
            DVector::from_element(m, z_max),
        )
    }

    /// `K_F`.
    pub fn kf(&self) -> &DMatrix<f64> {
        &self.kf
    }

    /// `K_I`.
    pub fn ki(&self) -> &DMatrix<f64> {
        &self.ki
    }

    /// The integral state `z = ∫ (λ_d − λ_meas) dt` (m), after the clamp.
    pub fn integral(&self) -> &DVector<f64> {
        &self.z
    }

    /// The last commanded `λ_cmd` (m) (`λ_d` itself when the last call had no measurement).
    pub fn lambda_command(&self) -> &DVector<f64> {
        &self.cmd
    }

    /// Clears the integral and forgets the time of the last call.
    pub fn reset(&mut self) {
        self.z.fill(0.0);
        self.last_t = None;
    }
}

impl ForceLaw for ForcePi {
    fn name(&self) -> &str {
        "pi"
    }

    fn compute(&mut self, ctx: &ForceContext<'_>, tau_lambda: &mut DVector<f64>) -> Result<()> {
        let m = self.z.len();
        if ctx.lambda_ref.len() != m {
            return Err(Error::Law {
                law: self.name().into(),
                reason: format!(
                    "gains are {m}×{m}, but the force loop has m = {}",
                    ctx.lambda_ref.len()
                ),
            });
        }
        let dt = match self.last_t {
            Some(t0) if ctx.t < t0 => {
                return Err(Error::Law {
                    law: self.name().into(),
                    reason: format!(
                        "called at t = {} after t = {t0}: the integral is advanced between \
                         controller samples and cannot run backwards (sampled control only; \
                         reset() to restart)",
                        ctx.t
                    ),
                });
            }
            Some(t0) => ctx.t - t0,
            None => 0.0,
        };
        self.last_t = Some(ctx.t);
        self.cmd.copy_from(ctx.lambda_ref);
        if let Some(lambda_meas) = ctx.lambda_measured {
            self.e.copy_from(ctx.lambda_ref);
            self.e -= lambda_meas;
            self.z.axpy(dt, &self.e, 1.0);
            for (z, lim) in self.z.iter_mut().zip(self.z_max.iter()) {
                *z = z.clamp(-*lim, *lim);
            }
            self.cmd.gemv(1.0, &self.kf, &self.e, 1.0);
            self.cmd.gemv(1.0, &self.ki, &self.z, 1.0);
        }
        tau_lambda.copy_from(ctx.c_lambda_q_dot_plus_n_lambda);
        *tau_lambda -= &self.cmd;
        Ok(())
    }
}

fn check_law_size(law: &str, gains: usize, f: usize) -> Result<()> {
    if gains != f {
        return Err(Error::Law {
            law: law.into(),
            reason: format!("gains are {gains}×{gains}, but the motion loop has f = {f}"),
        });
    }
    Ok(())
}

impl<T: MotionLaw + ?Sized> MotionLaw for Box<T> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn needs_coriolis_matrix(&self) -> bool {
        (**self).needs_coriolis_matrix()
    }
    fn compute(&mut self, ctx: &MotionContext<'_>, tau_u: &mut DVector<f64>) -> Result<()> {
        (**self).compute(ctx, tau_u)
    }
}

impl<T: ForceLaw + ?Sized> ForceLaw for Box<T> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn compute(&mut self, ctx: &ForceContext<'_>, tau_lambda: &mut DVector<f64>) -> Result<()> {
        (**self).compute(ctx, tau_lambda)
    }
}

/// The reference wrench as a field on the manifold, `D_d(g)` (eq. (20)): a wrench
/// `(ρ, l)` in the tool frame for each tool pose.
pub trait WrenchField: Send + Sync {
    /// Writes `D_d(g)` into `out`; must not allocate.
    fn wrench(&self, pose: &Se3, out: &mut Vector6<f64>) -> Result<()>;

    /// `D_d(t, g)` for a field that also depends on time (a force ramped up on contact);
    /// [`HybridController::step`] calls this one. By default the field does not depend on
    /// `t`: [`wrench`](Self::wrench).
    fn wrench_at(&self, t: f64, pose: &Se3, out: &mut Vector6<f64>) -> Result<()> {
        let _ = t;
        self.wrench(pose, out)
    }
}

/// A wrench constant in the tool frame, as the paper's (56): `D_d = (20 e3, 0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantWrench(pub Vector6<f64>);

impl ConstantWrench {
    /// A pure normal force `f` along `z_E` (the paper: 20 N).
    pub fn normal_force(f: f64) -> Self {
        Self(Vector6::new(0.0, 0.0, f, 0.0, 0.0, 0.0))
    }
}

impl WrenchField for ConstantWrench {
    fn wrench(&self, _pose: &Se3, out: &mut Vector6<f64>) -> Result<()> {
        *out = self.0;
        Ok(())
    }
}

impl<T: WrenchField + ?Sized> WrenchField for Box<T> {
    fn wrench(&self, pose: &Se3, out: &mut Vector6<f64>) -> Result<()> {
        (**self).wrench(pose, out)
    }
    fn wrench_at(&self, t: f64, pose: &Se3, out: &mut Vector6<f64>) -> Result<()> {
        (**self).wrench_at(t, pose, out)
    }
}

/// The joint reference at one instant: `q_d`, `q̇_d`, `q̈_d` (n each).
#[derive(Clone, Copy, Debug)]
pub struct JointReference<'a> {
    /// `q_d`.
    pub q: &'a [f64],
    /// `q̇_d`.
    pub qd: &'a [f64],
    /// `q̈_d`.
    pub qdd: &'a [f64],
}

/// Everything one controller step produces.
#[derive(Clone, Debug)]
pub struct ControlOutput {
    /// `τ` (n), eq. (34).
    pub tau: DVector<f64>,
    /// `τ_motion = M B_u M_u⁻¹ τ_u` (n), eq. (32).
    pub tau_motion: DVector<f64>,
    /// `τ_force = E_qᵀ τ_λ` (n), eq. (33).
    pub tau_force: DVector<f64>,
    /// `τ_u` (f).
    pub tau_u: DVector<f64>,
    /// `τ_λ` (m).
    pub tau_lambda: DVector<f64>,
    /// `λ_d` (m) used by the force law (after projection, if enabled).
    pub lambda_ref: DVector<f64>,
    /// `λ_d` (m) from (50) before any projection.
    pub lambda_ref_raw: DVector<f64>,
    /// [`cone_margin`] of the raw `λ_d` (≥ 0 inside the wrench cone).
    pub cone_margin: f64,
    /// Whether the projection moved `λ_d`.
    pub projected: bool,
    /// Whether the raw `λ_d` pulls on a unilateral row (the tool would lift off).
    pub lifts_off: bool,
    /// `e_u` (f).
    pub e_u: DVector<f64>,
    /// `ė_u` (f).
    pub e_u_dot: DVector<f64>,
    /// `u_d`, `u̇_d`, `ü_d` (f each).
    pub u_ref: DVector<f64>,
    /// `u̇_d`.
    pub u_dot_ref: DVector<f64>,
    /// `ü_d`.
    pub u_ddot_ref: DVector<f64>,
    /// `C_λ q̇ + N_λ` (m).
    pub c_lambda_q_dot_plus_n_lambda: DVector<f64>,
    /// Index of the partition in force.
    pub partition_index: usize,
}

impl ControlOutput {
    fn new(n: usize, m: usize) -> Self {
        let f = n - m;
        Self {
            tau: DVector::zeros(n),
            tau_motion: DVector::zeros(n),
            tau_force: DVector::zeros(n),
            tau_u: DVector::zeros(f),
            tau_lambda: DVector::zeros(m),
            lambda_ref: DVector::zeros(m),
            lambda_ref_raw: DVector::zeros(m),
            cone_margin: 0.0,
            projected: false,
            lifts_off: false,
            e_u: DVector::zeros(f),
            e_u_dot: DVector::zeros(f),
            u_ref: DVector::zeros(f),
            u_dot_ref: DVector::zeros(f),
            u_ddot_ref: DVector::zeros(f),
            c_lambda_q_dot_plus_n_lambda: DVector::zeros(m),
            partition_index: 0,
        }
    }
}

/// What the controller does with a `λ_d` outside the wrench cone.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum ConePolicy {
    /// Use `λ_d` as it is; only report the margin (the default).
    #[default]
    Report,
    /// Replace `λ_d` by its projection into the cone, solved by Clarabel (one allocation
    /// inside Clarabel per solve, i.e. per step whose `λ_d` leaves the cone).
    Project(ProjectorOptions),
    /// Replace `λ_d` by its projection into the cone in closed form
    /// ([`project_exact`]): exact and allocation-free.
    ProjectExact,
    /// Fail with [`Error::OutsideWrenchCone`] when `λ_d` leaves the cone.
    Refuse,
}

/// The hybrid force/motion controller (34): a motion law, a force law, a partition
/// schedule, a reference wrench field and a cone policy, with every buffer preallocated.
pub struct HybridController<ML: MotionLaw, FL: ForceLaw> {
    motion: ML,
    force: FL,
    schedule: PartitionSchedule,
    wrench: Box<dyn WrenchField>,
    policy: ConePolicy,
    projector: Option<WrenchProjector>,
    cd: ConstrainedData,
    pd: PartitionData,
    out: ControlOutput,
    tmp_n: DVector<f64>,
    tmp_f: DVector<f64>,
    tmp_lambda: Vec<f64>,
    measured_wrench: Option<Vector6<f64>>,
    lambda_measured: DVector<f64>,
}

impl<ML: MotionLaw, FL: ForceLaw> std::fmt::Debug for HybridController<ML, FL> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HybridController")
            .field("motion", &self.motion.name())
            .field("force", &self.force.name())
            .field("policy", &self.policy)
            .finish_non_exhaustive()
    }
}

impl<ML: MotionLaw, FL: ForceLaw> HybridController<ML, FL> {
    /// A controller for `sys` with these laws, partitions and reference wrench.
    pub fn new<C: Constraint>(
        sys: &ConstrainedRobot<C>,
        motion: ML,
        force: FL,
        schedule: PartitionSchedule,
        wrench: Box<dyn WrenchField>,
        policy: ConePolicy,
    ) -> Result<Self> {
        let (n, m) = (sys.dof(), sys.dim());
        let f = n - m;
        for (_, p) in schedule.entries() {
            if p.matrix().shape() != (f, n) {
                return Err(Error::InvalidParameter {
                    what: "partition schedule".into(),
                    reason: format!(
                        "A is {}×{}, the robot needs {f}×{n}",
                        p.matrix().nrows(),
                        p.matrix().ncols()
                    ),
                });
            }
        }
        let projector = match &policy {
            ConePolicy::Project(opts) => Some(WrenchProjector::new(
                sys.constraint().cone().clone(),
                opts.clone(),
            )?),
            _ => None,
        };
        Ok(Self {
            motion,
            force,
            schedule,
            wrench,
            policy,
            projector,
            cd: ConstrainedData::new(sys),
            pd: PartitionData::new(n, f),
            out: ControlOutput::new(n, m),
            tmp_n: DVector::zeros(n),
            tmp_f: DVector::zeros(f),
            tmp_lambda: vec![0.0; m],
            measured_wrench: None,
            lambda_measured: DVector::zeros(m),
        })
    }

    /// The motion law.
    pub fn motion_law(&self) -> &ML {
        &self.motion
    }

    /// The force law.
    pub fn force_law(&self) -> &FL {
        &self.force
    }

    /// The partition schedule.
    pub fn schedule(&self) -> &PartitionSchedule {
        &self.schedule
    }

    /// The constrained quantities of the last step.
    pub fn constrained_data(&self) -> &ConstrainedData {
        &self.cd
    }

    /// Mutable access to the constrained quantities of the last step, for a plant that
    /// shares the controller's model and evaluates its own dynamics (18) at the same state
    /// (see `hfmc_sim::simulation::ClosedLoop`). Changing them does not affect the next
    /// step, which recomputes everything.
    pub fn constrained_data_mut(&mut self) -> &mut ConstrainedData {
        &mut self.cd
    }

    /// The partition quantities of the last step.
    pub fn partition_data(&self) -> &PartitionData {
        &self.pd
    }

    /// The last output.
    pub fn output(&self) -> &ControlOutput {
        &self.out
    }

    /// The force/torque sensor's latest reading (6, tool frame), handed to the force law as
    /// [`ForceContext::measured_wrench`] together with the `λ` it maps to
    /// ([`ConstrainedRobot::lambda_from_wrench`], computed in [`step`](Self::step) at the
    /// step's configuration). It stays in force for every following step until replaced;
    /// `None` (the default) means no sensor. Checked for NaN and infinity by the next step
    /// ([`Error::NonFiniteInput`], what `"wrench"`).
    pub fn set_measured_wrench(&mut self, wrench: Option<Vector6<f64>>) {
        self.measured_wrench = wrench;
    }

    /// The reading set by [`set_measured_wrench`](Self::set_measured_wrench).
    pub fn measured_wrench(&self) -> Option<&Vector6<f64>> {
        self.measured_wrench.as_ref()
    }

    /// One evaluation of the control law `c(t, q, q̇) = τ` (21) against the joint
    /// reference: updates the dynamics, the constraint, the partition in force at `t`,
    /// `λ_d` (50), both laws and the torques (34). Allocates nothing.
    pub fn step<C: Constraint>(
        &mut self,
        sys: &ConstrainedRobot<C>,
        t: f64,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
    ) -> Result<&ControlOutput> {
        let n = sys.dof();
        if !t.is_finite() {
            return Err(Error::NonFiniteInput {
                what: "t",
                index: 0,
                value: t,
            });
        }
        check_vector("q_ref", reference.q, n)?;
        check_vector("qd_ref", reference.qd, n)?;
        check_vector("qdd_ref", reference.qdd, n)?;
        let full = self.motion.needs_coriolis_matrix();
        sys.update(&mut self.cd, q, qd, full)?;
        let (k, partition) = self.schedule.at(t);
        self.out.partition_index = k;
        self.pd.update(partition, &self.cd)?;
        let a = partition.matrix();
        let out = &mut self.out;
        // references and errors in u
        let qv = nalgebra::DVectorView::from_slice(reference.q, n);
        let qdv = nalgebra::DVectorView::from_slice(reference.qd, n);
        let qddv = nalgebra::DVectorView::from_slice(reference.qdd, n);
        a.mul_to(&qv, &mut out.u_ref);
        a.mul_to(&qdv, &mut out.u_dot_ref);
        a.mul_to(&qddv, &mut out.u_ddot_ref);
        out.e_u.copy_from(&self.pd.u);
        out.e_u -= &out.u_ref;
        out.e_u_dot.copy_from(&self.pd.u_dot);
        out.e_u_dot -= &out.u_dot_ref;
        // λ_d from the wrench field, eq. (50)
        let mut wrench = Vector6::zeros();
        self.wrench.wrench_at(t, self.cd.pose()?, &mut wrench)?;
        sys.lambda_desired_from(&mut self.cd, &wrench)?;
        out.lambda_ref_raw.copy_from(self.cd.lambda_d()?);
        let cone = sys.constraint().cone();
        out.cone_margin = cone_margin(cone, out.lambda_ref_raw.as_slice())?;
        out.lifts_off = cone.lifts_off(out.lambda_ref_raw.as_slice());
        out.projected = false;
        out.lambda_ref.copy_from(&out.lambda_ref_raw);
        if out.cone_margin < 0.0 {
            match &self.policy {
                ConePolicy::Report => {}
                ConePolicy::Refuse => {
                    return Err(Error::OutsideWrenchCone {
                        t,
                        margin: out.cone_margin,
                    });
                }
                ConePolicy::ProjectExact => {
                    let report = project_exact(
                        cone,
                        out.lambda_ref_raw.as_slice(),
                        out.lambda_ref.as_mut_slice(),
                    )?;
                    out.projected = report.moved;
                }
                ConePolicy::Project(_) => {
                    let projector = self
                        .projector
                        .as_mut()
                        .expect("projector for Project policy");
                    let report = projector
                        .project_into(out.lambda_ref_raw.as_slice(), &mut self.tmp_lambda)?;
                    out.lambda_ref.copy_from_slice(&self.tmp_lambda);
                    out.projected = report.moved;
                }
            }
        }
        // force law
        sys.c_lambda_qdot_plus_n_lambda(&mut self.cd, &mut out.c_lambda_q_dot_plus_n_lambda)?;
        if let Some(w) = &self.measured_wrench {
            sys.lambda_from_wrench(&self.cd, w, &mut self.lambda_measured)?;
        }
        let fctx = ForceContext {
            t,
            q,
            q_dot: qd,
            measured_wrench: self.measured_wrench.as_ref(),
            lambda_measured: self.measured_wrench.as_ref().map(|_| &self.lambda_measured),
            lambda_ref: &out.lambda_ref,
            m_lambda: self.cd.m_lambda()?,
            c_lambda_q_dot_plus_n_lambda: &out.c_lambda_q_dot_plus_n_lambda,
        };
        self.force.compute(&fctx, &mut out.tau_lambda)?;
        // motion law
        let mctx = MotionContext {
            t,
            u: &self.pd.u,
            u_dot: &self.pd.u_dot,
            u_ref: &out.u_ref,
            u_dot_ref: &out.u_dot_ref,
            u_ddot_ref: &out.u_ddot_ref,
            e_u: &out.e_u,
            e_u_dot: &out.e_u_dot,
            m_u: &self.pd.m_u,
            n_u: &self.pd.n_u,
            c_u_u_dot_plus_n_u: &self.pd.c_u_u_dot_plus_n_u,
            c_u: if self.pd.has_full_update() {
                Some(&self.pd.c_u)
            } else {
                None
            },
        };
        self.motion.compute(&mctx, &mut out.tau_u)?;
        for (what, x) in [("tau_u", &out.tau_u), ("tau_lambda", &out.tau_lambda)] {
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(Error::Law {
                    law: format!(
                        "{} ({what})",
                        if what == "tau_u" {
                            self.motion.name()
                        } else {
                            self.force.name()
                        }
                    ),
                    reason: format!("returned a non-finite entry at index {i}"),
                });
            }
        }
        // τ_motion = M B_u M_u⁻¹ τ_u
        self.tmp_f.copy_from(&out.tau_u);
        cholesky_solve_slice(&self.pd.m_u_factor, self.tmp_f.as_mut_slice());
        self.pd.b_u.mul_to(&self.tmp_f, &mut self.tmp_n);
        self.cd.mass()?.mul_to(&self.tmp_n, &mut out.tau_motion);
        // τ_force = E_qᵀ τ_λ
        self.cd
            .e_q()?
            .tr_mul_to(&out.tau_lambda, &mut out.tau_force);
        out.tau.copy_from(&out.tau_motion);
        out.tau += &out.tau_force;
        // the constrained and partition updates checked their own outputs; what is left to
        // overflow is the references (A q_d, …) and the laws' arithmetic on them
        let inputs: [CheckedInput<'_>; 5] = [
            ("q", q, 1),
            ("qd", qd, 2),
            ("q_ref", reference.q, 1),
            ("qd_ref", reference.qd, 2),
            ("qdd_ref", reference.qdd, 1),
        ];
        const F: &str = "HybridController::step";
        for (what, x) in [
            ("tau", &out.tau),
            ("lambda_ref", &out.lambda_ref),
            ("e_u", &out.e_u),
            ("e_u_dot", &out.e_u_dot),
            ("u_ddot_ref", &out.u_ddot_ref),
            (
                "c_lambda_q_dot_plus_n_lambda",
                &out.c_lambda_q_dot_plus_n_lambda,
            ),
        ] {
            check_output(F, what, x.as_slice(), &inputs)?;
        }
        Ok(&self.out)
    }
}
