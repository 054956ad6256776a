//! The hybrid force/motion controller of the paper (§7–§9): any motion law on the
//! independent coordinates `u` combined with any force law on the contact parameters `λ`,
//!
//! `τ = M B_u M_u⁻¹ τ_u + E_qᵀ τ_λ` (34), `τ_motion = M B_u M_u⁻¹ τ_u` (32),
//! `τ_force = E_qᵀ τ_λ` (33),
//!
//! which decouples the loops into `M_u ü + C_u u̇ + N_u = τ_u` (35) and
//! `−λ + C_λ q̇ + N_λ = τ_λ` (36). Shipped laws: [`ComputedTorque`] (37),
//! [`AugmentedPd`] (42), [`PickAndPlace`] (45) for the motion loop and
//! [`ForceComputedTorque`] (38) and [`ForcePi`] ((38) with a PI loop on the measured force)
//! for the force loop; implement [`MotionLaw`] or [`ForceLaw`] for your own. The reference
//! wrench is a field on the manifold ([`WrenchField`]) turned into `λ_d` by (50); it can be
//! projected into the contact's wrench cone before use.

use nalgebra::{DMatrix, DVector, Vector6};

use crate::cone::{ProjectorOptions, WrenchProjector, cone_margin, project_exact};
use crate::constrained::{ConstrainedData, ConstrainedRobot};
use crate::constraints::Constraint;
use crate::error::{CheckedInput, Error, Result, check_outputs, check_vector};
use crate::linalg::{
    add_into, cholesky_solve_slice, mul_add_into, mul_into, sub_into, tr_mul_into,
};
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
    /// The constraint's residual `Ψ(q)` (m): zero on the surface; its normal row
    /// ([`normal_row`](Self::normal_row)) is the gap, `> 0` off the surface.
    pub residual: &'a DVector<f64>,
    /// Its rate `Ψ̇ = E_q q̇` (m).
    pub residual_rate: &'a DVector<f64>,
    /// The row of `λ` that carries the normal force: the first unilateral row of the
    /// constraint's wrench cone (a non-negative row, or the axis of a second-order block);
    /// `None` for a bilateral contact.
    pub normal_row: Option<usize>,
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
    /// The mode the law was in at its last [`compute`](Self::compute) (recorded by the
    /// controller in [`ControlOutput::force_mode`]). A law without modes is always
    /// [`ForceMode::Contact`].
    fn mode(&self) -> ForceMode {
        ForceMode::Contact
    }
}

/// The mode of a force law: the hybrid law (34) in contact, or the approach mode of
/// [`ForcePi`] with [`ContactLoss`] after the contact was lost.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ForceMode {
    /// The hybrid law: the force loop regulates `λ` (the default).
    #[default]
    Contact,
    /// Contact lost: the force channel drives the tool back to the surface along the
    /// normal at a bounded speed ([`ContactLoss`]).
    Approach,
}

impl ForceMode {
    /// `"contact"` or `"approach"`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Contact => "contact",
            Self::Approach => "approach",
        }
    }

    /// 0 for [`Contact`](Self::Contact), 1 for [`Approach`](Self::Approach) (for tables
    /// and logs).
    pub fn code(&self) -> u8 {
        match self {
            Self::Contact => 0,
            Self::Approach => 1,
        }
    }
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
        let f = self.kp.nrows();
        let out = &mut out.as_mut_slice()[..f];
        mul_into(self.kp.as_slice(), f, f, e.as_slice(), 1, out);
        for o in out.iter_mut() {
            *o = -*o;
        }
        // − K_D ė, column by column
        for (col, &x) in self.kd.as_slice().chunks_exact(f).zip(e_dot.as_slice()) {
            for (o, k) in out.iter_mut().zip(col) {
                *o -= k * x;
            }
        }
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
        for (x, a) in self
            .tmp
            .as_mut_slice()
            .iter_mut()
            .zip(ctx.u_ddot_ref.as_slice())
        {
            *x += a;
        }
        let f = self.tmp.len();
        let tau = tau_u.as_mut_slice();
        tau.copy_from_slice(ctx.c_u_u_dot_plus_n_u.as_slice());
        mul_add_into(ctx.m_u.as_slice(), f, f, self.tmp.as_slice(), 1, tau);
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
/// **Sampled stability.** On a rigid contact `λ` follows `τ` without lag (26), so with the
/// sensor read once per sample (the reading of sample `k` is the `λ` of sample `k − 1`) the
/// loop is `e_{k+1} = −K_F e_k − K_I z_k − Δ`, `z_k = z_{k−1} + h e_k`. For diagonal gains
/// it is stable exactly when `|K_F| < 1` and `0 < K_I h < 2 (1 − K_F)` (Jury's conditions
/// on `μ² − (1 − K_F − K_I h) μ − K_F`). A torque applied `d` samples late turns the
/// characteristic polynomial into `μ^{d+1} (μ − 1) + K_F (μ − 1) + K_I h μ`
/// ([`sampled_spectral_radius`](Self::sampled_spectral_radius) computes its largest root;
/// [`check_sampled_stability`](Self::check_sampled_stability) refuses gains outside the
/// unit circle); a sensor low-pass adds lag the same way and needs smaller gains.
///
/// **Defaults** ([`DEFAULT_KF`], [`DEFAULT_KI`]): `K_F = 0.2`, `K_I = 150 /s`. Their
/// sampled loop is stable for every period `h ≤ 4 ms` (250 Hz and faster, the rates of
/// industrial and research arms) with up to two samples of delay (largest root 0.984 at
/// `h = 4 ms`, `d = 2`; 0.757 with one sample; 0.878 at 1 kHz without delay), and
/// converges in the continuous-time limit (`h → 0`) with the time constant
/// `(1 + K_F) / K_I` = 8 ms. Beyond 4 ms (or with a slow sensor filter) lower `K_I`:
/// `K_I = 50 /s` is stable up to 10 ms with two samples of delay.
/// `K_I` sets how closely a drifting model error is followed: an error that changes at
/// `r` N/s leaves `≈ r / K_I` (measured: the paper arm 20 % heavier, `r ≈ 17 N/s`, leaves
/// 0.1 N). `K_F` is kept small because the proportional term passes the sensor's noise
/// straight into `λ` (an RMS of `K_F σ`), and the integral adds `σ √(K_I h / 2)`.
///
/// - **Without a measurement** (`lambda_measured` is `None`) the law is (38) exactly and
///   the integral is held (the time without a measurement is not integrated).
/// - **Sampled control.** The integral is advanced in the law itself, by the time since
///   the previous call (backward rectangle: `z_k = z_{k−1} + e_k (t_k − t_{k−1})`; the
///   first call after construction or [`reset`](Self::reset) only records its time). It
///   is therefore meant to be called once per controller sample (zero-order hold between
///   samples). Under a continuous-time integrator, which evaluates the law at trial times
///   and steps back after a rejected step, the integral would have to be a state of the
///   integrator instead; a call with a measurement at an earlier time than the previous
///   one is refused ([`Error::Law`]) rather than integrated backwards (calls without a
///   measurement are (38) and may come in any order). [`reset`](Self::reset) restarts it.
/// - **Anti-windup**: after each update every component of the integral state is clamped,
///   `|z_i| ≤ z_max,i` (N·s for a force row, N·m·s for a moment row), so that after a
///   saturation or a loss of contact the integral cannot have wound up beyond
///   `K_I z_max`. `z_max,i = ∞` disables the clamp of that row.
/// - **Contact loss** ([`with_contact_loss`](Self::with_contact_loss), off by default): see
///   [`ContactLoss`]. While the measured normal force is below the loss threshold the
///   integral is not advanced (conditional integration), and in the approach mode the
///   force channel drives the tool back to the surface; [`mode`](ForceLaw::mode) says
///   which.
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
    contact_loss: Option<ContactLoss>,
    mode: ForceMode,
    below_since: Option<f64>,
    xi: f64,
    accel: DVector<f64>,
}

/// The default `K_F` of [`ForcePi`] (see its docs for why).
pub const DEFAULT_KF: f64 = 0.2;
/// The default `K_I` of [`ForcePi`], 1/s (see its docs for why).
pub const DEFAULT_KI: f64 = 150.0;
/// The default clamp `z_max` of [`ForcePi`]'s integral, N·s (`K_I z_max` = 60 N with the
/// default `K_I`: model errors up to 60 N are removed, a wind-up is bounded by it).
pub const DEFAULT_Z_MAX: f64 = 0.4;

/// The contact-loss option of [`ForcePi`]: a switch to an approach mode when the measured
/// normal force stays below a threshold, and back at touch-down.
///
/// With `f_d = λ_d,n` and `f = λ_meas,n` the normal rows ([`ForceContext::normal_row`]) of
/// the reference and of the measurement, and the threshold `f_low = fraction · f_d`:
///
/// - **Loss.** In contact mode, when `f < f_low` at every sample for `dwell` seconds (the
///   first sample below the threshold starts the clock; the switch happens at the first
///   sample at least `dwell` after it, to 1 ns) the law switches to the approach mode. Detection is
///   armed only while `f_d ≥ min_reference` (a ramp of the reference from zero, where the
///   noise alone would cross `fraction · f_d`, is not taken for a loss). While `f < f_low`
///   the PI integral is not advanced, so a lift-off does not wind it up.
/// - **Approach.** The force channel commands the normal acceleration of the contact
///   through (36): in free flight `M_λ Ψ̈ = −λ_cmd` (from (18) with `λ = 0` and
///   `E_q M⁻¹ τ_motion = 0`), so `λ_cmd = −M_λ a` gives `Ψ̈ = a`. The normal row tracks the
///   approach speed `Ψ̇_n = −speed` with a PI velocity loop, `a_n = −2ω (Ψ̇_n + speed) −
///   ω² ξ`, `ξ = ∫ (Ψ̇_n + speed) dt` (critically damped at `ω = bandwidth`); the other rows
///   are held on the manifold, `a_i = −ω² Ψ_i − 2ω Ψ̇_i`. The normal command is clamped to
///   `|λ_cmd,n| ≤ f_d` (the tool never pushes harder than the reference, in flight or after
///   touch-down, and `ξ` is not advanced while the clamp acts), which bounds the force at
///   touch-down by `f_d` plus the model's error. The motion loop keeps tracking the path
///   tangentially.
/// - **Touch-down.** In approach mode, the first sample with `f ≥ f_low` switches back to
///   the hybrid law with the integral as it was before the loss (in contact after the
///   impact `Ψ̇_n = 0`, the velocity error is `speed` and `ξ` ramps the pushing force up at
///   `M_λ ω² speed` until the sensor sees it).
///
/// Units: the thresholds are in the units of `λ_n` (N for the shipped contacts, whose
/// normal row is the normal force), `speed` in those of `Ψ̇_n` (m/s for the shipped
/// contacts, whose normal residual is the distance to the surface to first order).
/// A bilateral contact (no unilateral row) never switches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLoss {
    /// `f_low / f_d` (0.25).
    pub fraction: f64,
    /// Time below `f_low` before the switch, s (5 ms).
    pub dwell: f64,
    /// Smallest `f_d` for which a loss is detected (2 N).
    pub min_reference: f64,
    /// Approach speed along the normal (0.05 m/s).
    pub speed: f64,
    /// `ω` of the approach loops, rad/s (30).
    pub bandwidth: f64,
}

impl Default for ContactLoss {
    fn default() -> Self {
        Self {
            fraction: 0.25,
            dwell: 5e-3,
            min_reference: 2.0,
            speed: 0.05,
            bandwidth: 30.0,
        }
    }
}

impl ContactLoss {
    /// Checks every field: `0 < fraction < 1`, `dwell ≥ 0`, `min_reference ≥ 0`,
    /// `speed > 0`, `bandwidth > 0`, all finite.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let checks: [(&str, f64, bool, &str); 5] = [
            (
                "contact_loss.fraction",
                self.fraction,
                self.fraction > 0.0 && self.fraction < 1.0,
                "in (0, 1)",
            ),
            (
                "contact_loss.dwell",
                self.dwell,
                self.dwell >= 0.0,
                "finite and ≥ 0 (s)",
            ),
            (
                "contact_loss.min_reference",
                self.min_reference,
                self.min_reference >= 0.0,
                "finite and ≥ 0",
            ),
            (
                "contact_loss.speed",
                self.speed,
                self.speed > 0.0,
                "finite and > 0 (m/s)",
            ),
            (
                "contact_loss.bandwidth",
                self.bandwidth,
                self.bandwidth > 0.0,
                "finite and > 0 (rad/s)",
            ),
        ];
        for (what, v, ok, needs) in checks {
            if !(ok && v.is_finite()) {
                return Err(Error::InvalidParameter {
                    what: what.into(),
                    reason: format!("is {v}, needs {needs}"),
                });
            }
        }
        Ok(())
    }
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
            contact_loss: None,
            mode: ForceMode::Contact,
            below_since: None,
            xi: 0.0,
            accel: DVector::zeros(m),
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

    /// With the contact-loss option ([`ContactLoss`]).
    ///
    /// # Errors
    /// [`ContactLoss::validate`].
    pub fn with_contact_loss(mut self, options: ContactLoss) -> Result<Self> {
        options.validate()?;
        self.contact_loss = Some(options);
        Ok(self)
    }

    /// The contact-loss option, if enabled.
    pub fn contact_loss(&self) -> Option<&ContactLoss> {
        self.contact_loss.as_ref()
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

    /// Clears the integral, forgets the time of the last call and returns to the contact
    /// mode.
    pub fn reset(&mut self) {
        self.z.fill(0.0);
        self.last_t = None;
        self.mode = ForceMode::Contact;
        self.below_since = None;
        self.xi = 0.0;
    }

    /// The largest modulus of the roots of the sampled loop's characteristic polynomial
    /// `μ^{d+1} (μ − 1) + kf (μ − 1) + ki h μ` for scalar gains `kf`, `ki` (1/s), period
    /// `h` (s) and `delay` whole samples (see the type's docs); `< 1` is stable. Computed
    /// as the eigenvalues of the companion matrix (allocates; meant for set-up).
    pub fn sampled_spectral_radius(kf: f64, ki: f64, h: f64, delay: usize) -> f64 {
        // p(μ) = μ^{d+2} − μ^{d+1} + (kf + ki h) μ − kf, degree d + 2 ≥ 2
        let deg = delay + 2;
        let mut c = vec![0.0; deg + 1]; // c[i]: coefficient of μ^i
        c[deg] = 1.0;
        c[deg - 1] -= 1.0;
        c[1] += kf + ki * h;
        c[0] -= kf;
        let mut companion = DMatrix::zeros(deg, deg);
        for i in 1..deg {
            companion[(i, i - 1)] = 1.0;
        }
        for i in 0..deg {
            companion[(i, deg - 1)] = -c[i];
        }
        companion
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max)
    }

    /// Refuses gains whose sampled loop (period `h`, `delay` samples) is not stable
    /// ([`sampled_spectral_radius`](Self::sampled_spectral_radius) `≥ 1` for some row),
    /// checked row by row on the diagonals of `K_F`, `K_I` (the bound of the type's docs is
    /// for diagonal gains; off-diagonal entries are not analysed).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the gain (`what`: `"K_I"` when `K_F` alone is
    /// stable, i.e. `|K_F| < 1`, else `"K_F"`) and the spectral radius; or naming `h` if it
    /// is not finite and `> 0`.
    pub fn check_sampled_stability(&self, h: f64, delay: usize) -> Result<()> {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::InvalidParameter {
                what: "control period h".into(),
                reason: format!("is {h}, needs finite and > 0"),
            });
        }
        for i in 0..self.z.len() {
            let (kf, ki) = (self.kf[(i, i)], self.ki[(i, i)]);
            let rho = Self::sampled_spectral_radius(kf, ki, h, delay);
            if rho.is_nan() || rho >= 1.0 {
                let what = if kf.abs() < 1.0 { "K_I" } else { "K_F" };
                return Err(Error::InvalidParameter {
                    what: what.into(),
                    reason: format!(
                        "row {i}: K_F = {kf}, K_I = {ki} /s at a control period of {h} s with \
                         {delay} sample(s) of delay give a sampled force loop with a root of \
                         modulus {rho:.4} ≥ 1 (unstable; needs |K_F| < 1 and, without delay, \
                         0 < K_I h < 2 (1 − K_F))"
                    ),
                });
            }
        }
        Ok(())
    }

    /// The approach command (see [`ContactLoss`]) into `self.cmd`.
    fn approach(&mut self, ctx: &ForceContext<'_>, row: usize, cl: &ContactLoss, dt: f64) {
        let w = cl.bandwidth;
        for i in 0..self.accel.len() {
            self.accel[i] = -w * w * ctx.residual[i] - 2.0 * w * ctx.residual_rate[i];
        }
        let e_v = ctx.residual_rate[row] + cl.speed;
        let xi = self.xi + e_v * dt;
        self.accel[row] = -2.0 * w * e_v - w * w * xi;
        ctx.m_lambda.mul_to(&self.accel, &mut self.cmd);
        self.cmd.neg_mut();
        let limit = ctx.lambda_ref[row].abs();
        if self.cmd[row].abs() > limit {
            self.cmd[row] = self.cmd[row].clamp(-limit, limit);
        } else {
            self.xi = xi;
        }
    }
}

impl ForceLaw for ForcePi {
    fn name(&self) -> &str {
        "pi"
    }

    fn mode(&self) -> ForceMode {
        self.mode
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
        self.cmd.copy_from(ctx.lambda_ref);
        let Some(lambda_meas) = ctx.lambda_measured else {
            // (38) exactly; the integral and the mode are held
            self.last_t = Some(ctx.t);
            tau_lambda.copy_from(ctx.c_lambda_q_dot_plus_n_lambda);
            *tau_lambda -= &self.cmd;
            return Ok(());
        };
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
        // contact-loss detection on the normal row
        let watch = self.contact_loss.zip(ctx.normal_row);
        let mut below = false;
        let mut dt_approach = dt;
        if let Some((cl, row)) = watch {
            let f_d = ctx.lambda_ref[row];
            let f = lambda_meas[row];
            below = f_d >= cl.min_reference && f < cl.fraction * f_d;
            match self.mode {
                ForceMode::Contact => {
                    if below {
                        let since = *self.below_since.get_or_insert(ctx.t);
                        // 1 ns: sample times summed in floating point (k·h) fall short
                        // of the dwell by a few ulps
                        if ctx.t - since >= cl.dwell - 1e-9 {
                            self.mode = ForceMode::Approach;
                            self.below_since = None;
                            self.xi = 0.0;
                            dt_approach = 0.0;
                        }
                    } else {
                        self.below_since = None;
                    }
                }
                ForceMode::Approach => {
                    if !below {
                        self.mode = ForceMode::Contact;
                    }
                }
            }
        }
        match (self.mode, watch) {
            (ForceMode::Approach, Some((cl, row))) => self.approach(ctx, row, &cl, dt_approach),
            _ => {
                self.e.copy_from(ctx.lambda_ref);
                self.e -= lambda_meas;
                if !below {
                    self.z.axpy(dt, &self.e, 1.0);
                    for (z, lim) in self.z.iter_mut().zip(self.z_max.iter()) {
                        *z = z.clamp(-*lim, *lim);
                    }
                }
                self.cmd.gemv(1.0, &self.kf, &self.e, 1.0);
                self.cmd.gemv(1.0, &self.ki, &self.z, 1.0);
            }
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
    fn mode(&self) -> ForceMode {
        (**self).mode()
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
    /// `λ_cmd = C_λ q̇ + N_λ − τ_λ` (m): the contact parameters the force law commands
    /// through (36) (`λ_d` for (38); `λ_d + K_F e + K_I z` for [`ForcePi`]).
    pub lambda_command: DVector<f64>,
    /// The force law's mode ([`ForceLaw::mode`]) after this step.
    pub force_mode: ForceMode,
    /// The friction feedforward's share of `τ_motion` (n; zero without
    /// [`FrictionCompensation`]).
    pub tau_friction: DVector<f64>,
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
            lambda_command: DVector::zeros(m),
            force_mode: ForceMode::Contact,
            tau_friction: DVector::zeros(n),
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
    residual_rate: DVector<f64>,
    normal_row: Option<usize>,
    friction: Option<FrictionCompensation>,
    motion_integral: Option<MotionIntegral>,
    z_q: DVector<f64>,
    z_last_t: Option<f64>,
    observer: Option<ObserverState>,
    tmp_f2: DVector<f64>,
    tmp_m: DVector<f64>,
    tmp_m2: DVector<f64>,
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
            residual_rate: DVector::zeros(m),
            normal_row: normal_row(sys.constraint().cone()),
            friction: None,
            motion_integral: None,
            z_q: DVector::zeros(n),
            z_last_t: None,
            observer: None,
            tmp_f2: DVector::zeros(f),
            tmp_m: DVector::zeros(m),
            tmp_m2: DVector::zeros(m),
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

    /// Adds (or, with `None`, removes) the friction feedforward of [`FrictionCompensation`]
    /// to every following step.
    ///
    /// # Errors
    /// [`FrictionCompensation::validate`].
    pub fn set_friction_compensation(
        &mut self,
        friction: Option<FrictionCompensation>,
    ) -> Result<()> {
        if let Some(f) = &friction {
            f.validate()?;
        }
        self.friction = friction;
        Ok(())
    }

    /// The friction feedforward, if set.
    pub fn friction_compensation(&self) -> Option<&FrictionCompensation> {
        self.friction.as_ref()
    }

    /// Adds (or, with `None`, removes) integral action on the motion error
    /// ([`MotionIntegral`]); the integral restarts from zero.
    ///
    /// # Errors
    /// [`MotionIntegral::validate`].
    pub fn set_motion_integral(&mut self, integral: Option<MotionIntegral>) -> Result<()> {
        if let Some(i) = &integral {
            i.validate()?;
        }
        self.motion_integral = integral;
        self.z_q.fill(0.0);
        self.z_last_t = None;
        Ok(())
    }

    /// The motion integral's options, if set.
    pub fn motion_integral(&self) -> Option<&MotionIntegral> {
        self.motion_integral.as_ref()
    }

    /// The motion integral's state `∫ (q − q_d) dt` (n).
    pub fn motion_integral_state(&self) -> &DVector<f64> {
        &self.z_q
    }

    /// Adds (or, with `None`, removes) the disturbance observer on the motion coordinates
    /// ([`MotionObserver`]); its estimate restarts from zero. Allocates its history
    /// (`f × (delay + 1)`) here, nothing in [`step`](Self::step).
    ///
    /// # Errors
    /// [`MotionObserver::validate`].
    pub fn set_motion_observer(&mut self, observer: Option<MotionObserver>) -> Result<()> {
        self.observer = match observer {
            Some(o) => {
                o.validate()?;
                let f = self.pd.u.len();
                Some(ObserverState {
                    options: o,
                    estimate: DVector::zeros(f),
                    predicted: DMatrix::zeros(f, o.delay + 1),
                    qd_prev: DVector::zeros(self.tmp_n.len()),
                    t_prev: None,
                    samples: 0,
                })
            }
            None => None,
        };
        Ok(())
    }

    /// The motion observer's options, if set.
    pub fn motion_observer(&self) -> Option<&MotionObserver> {
        self.observer.as_ref().map(|o| &o.options)
    }

    /// The motion observer's estimate `d̂` of the disturbance acceleration in `u` (f; the
    /// motion law's `τ_u` is reduced by `M_u d̂`), `None` without an observer.
    pub fn motion_observer_estimate(&self) -> Option<&DVector<f64>> {
        self.observer.as_ref().map(|o| &o.estimate)
    }

    /// The row of `λ` carrying the normal force ([`ForceContext::normal_row`]).
    pub fn normal_row(&self) -> Option<usize> {
        self.normal_row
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
        let (f, a_s) = (a.nrows(), a.as_slice());
        mul_into(a_s, f, n, qv.as_slice(), 1, out.u_ref.as_mut_slice());
        mul_into(a_s, f, n, qdv.as_slice(), 1, out.u_dot_ref.as_mut_slice());
        mul_into(a_s, f, n, qddv.as_slice(), 1, out.u_ddot_ref.as_mut_slice());
        sub_into(
            out.e_u.as_mut_slice(),
            self.pd.u.as_slice(),
            out.u_ref.as_slice(),
        );
        let (e_u_dot, u_dot_ref) = (out.e_u_dot.as_mut_slice(), out.u_dot_ref.as_slice());
        sub_into(e_u_dot, self.pd.u_dot.as_slice(), u_dot_ref);
        // λ_d from the wrench field, eq. (50)
        let mut wrench = Vector6::zeros();
        self.wrench.wrench_at(t, self.cd.pose()?, &mut wrench)?;
        sys.lambda_desired_from(&mut self.cd, &wrench)?;
        let lambda_d = self.cd.lambda_d()?.as_slice();
        out.lambda_ref_raw.as_mut_slice().copy_from_slice(lambda_d);
        let cone = sys.constraint().cone();
        out.cone_margin = cone_margin(cone, out.lambda_ref_raw.as_slice())?;
        out.lifts_off = cone.lifts_off(out.lambda_ref_raw.as_slice());
        out.projected = false;
        let lambda_ref_raw = out.lambda_ref_raw.as_slice();
        out.lambda_ref
            .as_mut_slice()
            .copy_from_slice(lambda_ref_raw);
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
        let m = sys.dim();
        let rate = self.residual_rate.as_mut_slice();
        mul_into(self.cd.e_q()?.as_slice(), m, n, qd, 1, rate);
        let fctx = ForceContext {
            t,
            q,
            q_dot: qd,
            measured_wrench: self.measured_wrench.as_ref(),
            lambda_measured: self.measured_wrench.as_ref().map(|_| &self.lambda_measured),
            lambda_ref: &out.lambda_ref,
            residual: self.cd.residual()?,
            residual_rate: &self.residual_rate,
            normal_row: self.normal_row,
            m_lambda: self.cd.m_lambda()?,
            c_lambda_q_dot_plus_n_lambda: &out.c_lambda_q_dot_plus_n_lambda,
        };
        self.force.compute(&fctx, &mut out.tau_lambda)?;
        out.force_mode = self.force.mode();
        sub_into(
            out.lambda_command.as_mut_slice(),
            out.c_lambda_q_dot_plus_n_lambda.as_slice(),
            out.tau_lambda.as_slice(),
        );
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
        if let Some(mi) = &self.motion_integral {
            let dt = match self.z_last_t {
                Some(t0) if t < t0 => {
                    return Err(Error::Law {
                        law: "motion integral".into(),
                        reason: format!(
                            "called at t = {t} after t = {t0}: the integral is advanced \
                             between controller samples (sampled control only)"
                        ),
                    });
                }
                Some(t0) => t - t0,
                None => 0.0,
            };
            self.z_last_t = Some(t);
            for ((z, qi), qr) in self.z_q.iter_mut().zip(q).zip(reference.q) {
                *z = (*z + dt * (qi - qr)).clamp(-mi.z_max, mi.z_max);
            }
            // τ_u −= k_i M_u A ∫ e_q dt (A ∫ e_q = ∫ e_u between partition switches)
            a.mul_to(&self.z_q, &mut self.tmp_f);
            self.pd.m_u.mul_to(&self.tmp_f, &mut self.tmp_f2);
            out.tau_u.axpy(-mi.ki, &self.tmp_f2, 1.0);
        }
        if let Some(ob) = &mut self.observer {
            ob.update(t, qd, a, &mut self.tmp_n, &mut self.tmp_f)?;
            // τ_u −= M_u d̂
            self.pd.m_u.mul_to(&ob.estimate, &mut self.tmp_f2);
            out.tau_u -= &self.tmp_f2;
        }
        for (what, x) in [("tau_u", &out.tau_u), ("tau_lambda", &out.tau_lambda)] {
            if crate::error::all_finite(x.as_slice()) {
                continue;
            }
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
        // τ_motion = (M B_u) M_u⁻¹ τ_u, with the M B_u of the partition update
        let tau_u = out.tau_u.as_slice();
        self.tmp_f.as_mut_slice().copy_from_slice(tau_u);
        cholesky_solve_slice(&self.pd.m_u_factor, self.tmp_f.as_mut_slice());
        let (m_b_u, tmp_f) = (self.pd.mass_b_u().as_slice(), self.tmp_f.as_slice());
        mul_into(m_b_u, n, f, tmp_f, 1, out.tau_motion.as_mut_slice());
        // τ_force = E_qᵀ τ_λ
        let e_q = self.cd.e_q()?.as_slice();
        let tau_force = out.tau_force.as_mut_slice();
        tr_mul_into(e_q, m, n, out.tau_lambda.as_slice(), 1, tau_force);
        if let (Some(fc), Some(row)) = (&self.friction, self.normal_row) {
            friction_feedforward(
                fc,
                &self.cd,
                row,
                out.lambda_ref[row],
                reference.qd,
                &mut self.tmp_m,
                &mut self.tmp_m2,
                &mut out.tau_friction,
            )?;
            out.tau_motion += &out.tau_friction;
        } else {
            out.tau_friction.as_mut_slice().fill(0.0);
        }
        if let Some(ob) = &mut self.observer {
            // what the model predicts for ü under this sample's torque: M_u⁻¹ (τ_u − C_u u̇
            // − N_u); a friction feedforward is the model's friction cancelled, so it
            // predicts nothing
            self.tmp_f.copy_from(&out.tau_u);
            self.tmp_f -= &self.pd.c_u_u_dot_plus_n_u;
            cholesky_solve_slice(&self.pd.m_u_factor, self.tmp_f.as_mut_slice());
            ob.store_prediction(&self.tmp_f);
        }
        let (tau_motion, tau_force) = (out.tau_motion.as_slice(), out.tau_force.as_slice());
        add_into(out.tau.as_mut_slice(), tau_motion, tau_force);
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
        let outputs = [
            ("tau", out.tau.as_slice()),
            ("lambda_ref", out.lambda_ref.as_slice()),
            ("e_u", out.e_u.as_slice()),
            ("e_u_dot", out.e_u_dot.as_slice()),
            ("u_ddot_ref", out.u_ddot_ref.as_slice()),
            (
                "c_lambda_q_dot_plus_n_lambda",
                out.c_lambda_q_dot_plus_n_lambda.as_slice(),
            ),
        ];
        check_outputs(F, &outputs, &inputs)?;
        Ok(&self.out)
    }
}

/// The row of `λ` carrying the normal force: the first unilateral row of `cone`.
fn normal_row(cone: &crate::cone::WrenchCone) -> Option<usize> {
    cone.blocks().iter().find_map(|b| match b {
        crate::cone::ConeBlock::Free { .. } => None,
        crate::cone::ConeBlock::NonNegative { row } => Some(*row),
        crate::cone::ConeBlock::SecondOrder { axis, .. } => Some(*axis),
    })
}

/// A feedforward of the contact's friction, added to the motion torque of
/// [`HybridController`] ([`HybridController::set_friction_compensation`]).
///
/// The plant's friction at the contact opposes the sliding velocity with `μ f_n` (Coulomb)
/// plus `c v` (viscous). The feedforward pushes the tool along the reference's sliding
/// direction with the force the model expects,
///
/// `F = (μ f_d + c |v_t|) v_t / √(|v_t|² + ε²)`, `τ_fc = α_qᵀ Jᵀ (F, 0)`,
///
/// with `v_t` the tangential part of the tool frame's reference velocity `J(q) q̇_d`
/// (linear part, tool frame; tangential: orthogonal to the normal `n`, the force part of
/// the normal row of `E_g`), `f_d = λ_d,n |n|` the reference normal force (N, `≥ 0`), and
/// `ε` = [`velocity_scale`](Self::velocity_scale) regularising the direction near rest
/// (as a plant regularises Coulomb's law; polishing slides, so `|v_t| ≫ ε` where it
/// matters). The projection `α_qᵀ = I − β_qᵀ` (17) keeps the feedforward out of `σ°`:
/// it changes the motion loop (35) by `B_uᵀ Jᵀ (F, 0)` and leaves the force loop (36)
/// and `λ` untouched. The force acts at the tool frame's origin (the contact point of the
/// shipped disc and point contacts). [`ControlOutput::tau_friction`] records `τ_fc`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionCompensation {
    /// Coulomb coefficient `μ` the controller assumes (≥ 0).
    pub mu: f64,
    /// Viscous coefficient `c`, N per m/s (≥ 0; 0 by default).
    pub viscous: f64,
    /// `ε`, m/s (1e-3).
    pub velocity_scale: f64,
}

impl FrictionCompensation {
    /// Coulomb friction `mu`, no viscous part, `ε = 1e-3 m/s`.
    pub fn coulomb(mu: f64) -> Self {
        Self {
            mu,
            viscous: 0.0,
            velocity_scale: 1e-3,
        }
    }

    /// Checks `mu ≥ 0`, `viscous ≥ 0`, `velocity_scale > 0`, all finite.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (what, v, ok) in [
            ("friction_compensation.mu", self.mu, self.mu >= 0.0),
            (
                "friction_compensation.viscous",
                self.viscous,
                self.viscous >= 0.0,
            ),
            (
                "friction_compensation.velocity_scale",
                self.velocity_scale,
                self.velocity_scale > 0.0,
            ),
        ] {
            if !(ok && v.is_finite()) {
                return Err(Error::InvalidParameter {
                    what: what.into(),
                    reason: format!("is {v}, needs finite and ≥ 0 (velocity_scale > 0)"),
                });
            }
        }
        Ok(())
    }
}

/// `τ_fc` of [`FrictionCompensation`] into `out` (n), at the position update of `cd`.
#[allow(clippy::too_many_arguments)]
fn friction_feedforward(
    fc: &FrictionCompensation,
    cd: &ConstrainedData,
    row: usize,
    lambda_d_n: f64,
    qd_ref: &[f64],
    tmp_m: &mut DVector<f64>,
    tmp_m2: &mut DVector<f64>,
    out: &mut DVector<f64>,
) -> Result<()> {
    let e_g = cd.e_g()?;
    let j = cd.jacobian()?;
    let mut normal = nalgebra::Vector3::new(e_g[(row, 0)], e_g[(row, 1)], e_g[(row, 2)]);
    let scale = normal.norm();
    out.fill(0.0);
    if scale == 0.0 {
        return Ok(());
    }
    normal /= scale;
    let f_n = (lambda_d_n * scale).max(0.0);
    let mut v = nalgebra::Vector3::zeros();
    for (k, vk) in v.iter_mut().enumerate() {
        *vk = (0..qd_ref.len()).map(|i| j[(k, i)] * qd_ref[i]).sum();
    }
    let v_t = v - normal * v.dot(&normal);
    let speed = v_t.norm();
    let force = v_t * ((fc.mu * f_n + fc.viscous * speed) / speed.hypot(fc.velocity_scale));
    for (i, o) in out.iter_mut().enumerate() {
        *o = (0..3).map(|k| j[(k, i)] * force[k]).sum();
    }
    // α_qᵀ τ = τ − E_qᵀ M_λ (M⁻¹ E_qᵀ)ᵀ τ
    cd.minv_eqt()?.tr_mul_to(out, tmp_m);
    cd.m_lambda()?.mul_to(tmp_m, tmp_m2);
    out.gemv_tr(-1.0, cd.e_q()?, tmp_m2, 1.0);
    Ok(())
}

/// Integral action on the motion error, added to the motion law's `τ_u` by
/// [`HybridController`] ([`HybridController::set_motion_integral`]):
///
/// `τ_u ← τ_u − k_i M_u A z`, `z = ∫ (q − q_d) dt` (n, joint space),
///
/// so that with computed torque (37) the closed loop becomes
/// `e⃛_u + K_D ë_u + K_P ė_u + k_i e_u = 0` (stable when `k_i < K_P K_D` for scalar gains,
/// Routh) and a constant model error in the motion loop (a heavier arm's weight, the
/// contact's friction) leaves no steady path error. The integral is kept in joint space
/// and mapped by the partition in force, so a partition switch (a new `A`) does not
/// reinterpret it. It is advanced by the time since the previous step (backward
/// rectangle; meant for sampled control: a step at an earlier time is refused with
/// [`Error::Law`]) and clamped to `|z_i| ≤ z_max` (anti-windup).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionIntegral {
    /// `k_i`, 1/s³ (scaled by `M_u` like the gains of (37)).
    pub ki: f64,
    /// The clamp of each joint's integral, rad·s (or m·s).
    pub z_max: f64,
}

impl MotionIntegral {
    /// `k_i` with the clamp `z_max = 0.1` rad·s.
    pub fn new(ki: f64) -> Self {
        Self { ki, z_max: 0.1 }
    }

    /// Checks `ki ≥ 0` and `z_max > 0`, both finite.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.ki.is_finite() && self.ki >= 0.0) {
            return Err(Error::InvalidParameter {
                what: "motion_ki".into(),
                reason: format!("is {}, needs finite and ≥ 0 (1/s³)", self.ki),
            });
        }
        if !(self.z_max.is_finite() && self.z_max > 0.0) {
            return Err(Error::InvalidParameter {
                what: "motion integral z_max".into(),
                reason: format!("is {}, needs finite and > 0", self.z_max),
            });
        }
        Ok(())
    }
}

/// A disturbance observer on the motion coordinates, added to the motion law's `τ_u` by
/// [`HybridController`] ([`HybridController::set_motion_observer`]):
///
/// `d̂_k = d̂_{k−1} + (1 − e^{−ω_o h}) (A (q̇_k − q̇_{k−1})/h − ü_pred,j − d̂_{k−1})`,
/// `τ_u ← τ_u − M_u d̂_k`,
///
/// with `h = t_k − t_{k−1}` the controller's sample, `ü_pred,j = M_u⁻¹ (τ_u − C_u u̇ −
/// N_u)` what the model predicted for the motion coordinates under the torque that was
/// applied over the sample (the one computed `delay` samples before the previous one,
/// `j = k − 1 − delay`), and `ω_o` = [`bandwidth`](Self::bandwidth). A friction
/// feedforward ([`FrictionCompensation`]) is the model's own friction cancelled: it is
/// left out of the prediction, so the observer sees only the friction the feedforward
/// gets wrong (counting it in would make the observer compensate the friction a second
/// time). The difference of the
/// measured and the predicted acceleration is whatever the model does not know in the
/// motion loop (35): a heavier or lighter arm (its `M_u`, `C_u u̇`, `N_u`), friction at the
/// contact or in the joints, the coupling of the force loop through the model's error. The
/// estimate is that difference low-passed at `ω_o`; subtracting `M_u d̂` cancels it below
/// `ω_o`, so the motion error is `ë + K_D ė + K_P e = d − d̂` (d − d̂ ≈ ḋ/ω_o for slow d).
/// Since the prediction includes the compensation itself, the estimate does not feed back
/// on itself: a model error in `M_u` enters only as a relative error `|M_u,plant −
/// M_u| / M_u,plant` of the accelerations (stable below 1). Meant for sampled control (a
/// step at an earlier time than the previous one is refused with [`Error::Law`]; a
/// repeated step at the same time replaces that sample's prediction). A partition switch
/// re-reads `A` at once; the estimate, in the old coordinates for a sample, re-converges
/// within `1/ω_o`. A velocity jump (an impact) kicks the estimate by `ω_o Δu̇` for a
/// sample.
///
/// Choice of `ω_o`: well above the motion loop's bandwidth (`√K_P`) so that the estimate
/// is current, well below the sampling rate divided by `delay + 1` so that its own lag
/// stays small: `ω_o h (delay + 1) ≤ 0.5`. With measured (noisy) velocities the noise of
/// `A Δq̇/h` passes into `τ_u` scaled by `ω_o h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionObserver {
    /// `ω_o`, rad/s (> 0).
    pub bandwidth: f64,
    /// The samples between a controller step and the application of its torque (the
    /// `delay` of sampled control; 0: applied at once, held over the next sample).
    pub delay: usize,
}

impl MotionObserver {
    /// An observer of bandwidth `bandwidth` rad/s for a loop with `delay` samples of delay.
    pub fn new(bandwidth: f64, delay: usize) -> Self {
        Self { bandwidth, delay }
    }

    /// Checks `bandwidth > 0` (finite) and `delay ≤ 1000`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `motion_observer`.
    pub fn validate(&self) -> Result<()> {
        if !(self.bandwidth.is_finite() && self.bandwidth > 0.0) {
            return Err(Error::InvalidParameter {
                what: "motion_observer".into(),
                reason: format!(
                    "bandwidth is {}, needs finite and > 0 (rad/s)",
                    self.bandwidth
                ),
            });
        }
        if self.delay > 1000 {
            return Err(Error::InvalidParameter {
                what: "motion_observer".into(),
                reason: format!("delay is {} samples, at most 1000", self.delay),
            });
        }
        Ok(())
    }
}

/// The state of a [`MotionObserver`] in a [`HybridController`].
#[derive(Clone, Debug)]
struct ObserverState {
    options: MotionObserver,
    /// `d̂` (f).
    estimate: DVector<f64>,
    /// The last `delay + 1` predictions `ü_pred` (f × (delay + 1)), sample `j` in column
    /// `j mod (delay + 1)`.
    predicted: DMatrix<f64>,
    qd_prev: DVector<f64>,
    t_prev: Option<f64>,
    /// The index `k` of the current sample.
    samples: usize,
}

impl ObserverState {
    /// Advances the estimate to the sample at `t` with the velocity `qd` (a new sample:
    /// `t` later than the last; the same `t`: the same sample again, no update).
    fn update(
        &mut self,
        t: f64,
        qd: &[f64],
        a: &DMatrix<f64>,
        tmp_n: &mut DVector<f64>,
        tmp_f: &mut DVector<f64>,
    ) -> Result<()> {
        match self.t_prev {
            Some(t0) if t < t0 => {
                return Err(Error::Law {
                    law: "motion observer".into(),
                    reason: format!(
                        "called at t = {t} after t = {t0}: the observer is advanced between \
                         controller samples (sampled control only)"
                    ),
                });
            }
            Some(t0) if t > t0 => {
                let h = t - t0;
                self.samples += 1;
                let k = self.samples;
                let d = self.options.delay;
                // the torque over [t_{k−1}, t_k]: sample k − 1 − d (the first until then)
                let col = if k > d { k % (d + 1) } else { 0 };
                for ((x, v), v0) in tmp_n.iter_mut().zip(qd).zip(self.qd_prev.iter()) {
                    *x = (v - v0) / h;
                }
                a.mul_to(tmp_n, tmp_f);
                let gain = 1.0 - (-self.options.bandwidth * h).exp();
                for (i, (e, m)) in self.estimate.iter_mut().zip(tmp_f.iter()).enumerate() {
                    *e += gain * (m - self.predicted[(i, col)] - *e);
                }
            }
            _ => {}
        }
        self.t_prev = Some(t);
        self.qd_prev.copy_from_slice(qd);
        Ok(())
    }

    /// Stores this sample's predicted `ü`.
    fn store_prediction(&mut self, u_ddot: &DVector<f64>) {
        let col = self.samples % (self.options.delay + 1);
        self.predicted.set_column(col, u_ddot);
    }
}
