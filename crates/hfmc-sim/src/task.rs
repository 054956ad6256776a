//! A task: *this* robot, tool frame, contact, path and force (`docs/tasks.md`), its joint
//! reference and the very controller [`crate::simulate::simulate`] uses.
//!
//! ```no_run
//! use std::sync::Arc;
//! use hfmc_core::constraints::DiscOnPlane;
//! use hfmc_sim::paths::{TaskConstraint, WaypointOptions, waypoints};
//! use hfmc_sim::task::{ControllerOptions, Task, TaskWrench};
//! use nalgebra::{Vector3, Vector6};
//! # fn robot() -> hfmc_core::Model { unimplemented!() }
//! let table = TaskConstraint::disc_on_plane(
//!     DiscOnPlane::new(Vector3::new(0.4, 0.0, 0.0), Vector3::z(), 0.03).unwrap());
//! let pts = [Vector3::new(0.4, -0.1, 0.0), Vector3::new(0.4, 0.1, 0.0)];
//! let path = waypoints(&table, &pts, &WaypointOptions::default()).unwrap();
//! let task = Task::new(robot(), table, Arc::new(path), "disc",
//!                      TaskWrench::Constant(Vector6::new(0.0, 0.0, 15.0, 0.0, 0.0, 0.0)));
//! let mut reference = task.joint_reference().unwrap();
//! let mut ctl = task.controller(&ControllerOptions::default()).unwrap();
//! let (q, qd, qdd) = reference.eval(0.5, task.model.dof()).unwrap();
//! ```

use std::sync::Arc;

use nalgebra::{DVector, Vector6};

use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::Constraint;
use hfmc_core::control::{
    AugmentedPd, ComputedTorque, ConePolicy, ContactLoss, ControlOutput, ForceComputedTorque,
    ForceLaw, ForcePi, FrictionCompensation, Gains, HybridController, JointReference,
    MotionIntegral, MotionLaw, MotionObserver, PickAndPlace, WrenchField,
};
use hfmc_core::partition::{Partition, PartitionSchedule};
use hfmc_core::spatial::Se3;
use hfmc_core::{FrameId, Model};

use crate::error::{Error, Result};
use crate::joint_reference::{PathJointReference, ReferenceOptions};
use crate::paths::{Path, TaskConstraint, time_law::quintic};
use crate::simulation::JointReferenceSource;

/// A function of time giving the reference wrench `(ρ, l)` (6, tool frame).
pub type WrenchFn = dyn Fn(f64) -> Result<Vector6<f64>> + Send + Sync;

/// The force of a task: a wrench `(ρ, l)` in the tool frame, constant or a function of time.
#[derive(Clone)]
pub enum TaskWrench {
    /// A constant wrench (the paper's `(0, 0, 20, 0, 0, 0)`).
    Constant(Vector6<f64>),
    /// `t ↦ D_d(t)`.
    Function(Arc<WrenchFn>),
}

impl std::fmt::Debug for TaskWrench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Constant(w) => f.debug_tuple("Constant").field(&w.as_slice()).finish(),
            Self::Function(_) => f.write_str("Function(..)"),
        }
    }
}

impl TaskWrench {
    /// `target` reached smoothly from zero over `[t0, t0 + duration]`: the quintic
    /// `s = 10τ³ − 15τ⁴ + 6τ⁵` (C², zero rate at both ends), `target` afterwards.
    pub fn ramp(target: Vector6<f64>, t0: f64, duration: f64) -> Result<Self> {
        hfmc_core::error::check_finite("ramp target", target.as_slice())?;
        hfmc_core::error::check_finite("ramp start", &[t0])?;
        crate::paths::check_positive("ramp duration", duration)?;
        Ok(Self::Function(Arc::new(move |t| {
            Ok(target * quintic((t - t0) / duration).0)
        })))
    }

    /// The wrench at `t`.
    pub fn at(&self, t: f64) -> Result<Vector6<f64>> {
        let w = match self {
            Self::Constant(w) => *w,
            Self::Function(f) => f(t)?,
        };
        if let Some(i) = w.iter().position(|x| !x.is_finite()) {
            return Err(hfmc_core::Error::NonFiniteInput {
                what: "task wrench",
                index: i,
                value: w[i],
            }
            .into());
        }
        Ok(w)
    }
}

impl WrenchField for TaskWrench {
    /// The wrench at `t = 0` (the controller calls [`WrenchField::wrench_at`]).
    fn wrench(&self, pose: &Se3, out: &mut Vector6<f64>) -> hfmc_core::Result<()> {
        self.wrench_at(0.0, pose, out)
    }

    fn wrench_at(&self, t: f64, _pose: &Se3, out: &mut Vector6<f64>) -> hfmc_core::Result<()> {
        *out = self.at(t).map_err(|e| match e {
            Error::Core(c) => c,
            other => hfmc_core::Error::Law {
                law: "task wrench".into(),
                reason: other.to_string(),
            },
        })?;
        Ok(())
    }
}

/// A joint reference of a task's own making (the paper arm's closed-form inverse
/// kinematics: [`crate::paper`]).
pub type JointReferenceFactory =
    dyn Fn(&Task) -> Result<Box<dyn JointReferenceSource>> + Send + Sync;

/// The joint reference of a task: IK along the path ([`PathJointReference`]) or the task's
/// own ([`Task::joint_reference_factory`]).
pub enum TaskReference {
    /// IK along the path with continuation.
    Path(PathJointReference),
    /// A task-specific source.
    Custom(Box<dyn JointReferenceSource>),
}

impl TaskReference {
    /// `(q_d, q̇_d, q̈_d)` at `t` (allocates the three vectors).
    pub fn eval(&mut self, t: f64, n: usize) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        JointReferenceSource::eval(self, t, &mut q, &mut qd, &mut qdd)?;
        Ok((q, qd, qdd))
    }

    /// A copy, when the reference can be copied: IK along the path (a custom source,
    /// `None`, is made again by the task's factory).
    pub fn try_clone(&self) -> Option<Self> {
        match self {
            Self::Path(p) => Some(Self::Path(p.clone())),
            Self::Custom(_) => None,
        }
    }

    /// `(t, σ_min(J))` at the worst knot (IK references; `None` for a custom one).
    pub fn sigma_min(&self) -> Option<(f64, f64)> {
        match self {
            Self::Path(p) => Some(p.sigma_min()),
            Self::Custom(_) => None,
        }
    }
}

impl JointReferenceSource for TaskReference {
    fn eval(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<()> {
        match self {
            Self::Path(p) => p.eval_into(t, q, qd, qdd),
            Self::Custom(c) => c.eval(t, q, qd, qdd),
        }
    }
}

/// A task (`hfmc.Task`).
#[derive(Clone)]
pub struct Task {
    /// The robot (tool included).
    pub model: Model,
    /// The contact.
    pub constraint: TaskConstraint,
    /// The path of the tool frame.
    pub path: Arc<dyn Path>,
    /// The tool frame's name.
    pub frame: String,
    /// The reference wrench in the tool frame.
    pub wrench: TaskWrench,
    /// IK start at `t = 0` (`None`: the robot's zero configuration).
    pub q_seed: Option<Vec<f64>>,
    /// Null-space target for n > 6.
    pub rest_posture: Option<Vec<f64>>,
    /// Options of the IK reference.
    pub reference_options: ReferenceOptions,
    /// A joint reference other than IK along the path (`None`: IK).
    pub joint_reference_factory: Option<Arc<JointReferenceFactory>>,
    /// A name for logs (`"task"` by default).
    pub name: String,
}

impl std::fmt::Debug for Task {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Task")
            .field("robot", &self.model.name())
            .field("constraint", &self.constraint)
            .field("frame", &self.frame)
            .field("duration", &self.path.duration())
            .field("wrench", &self.wrench)
            .finish_non_exhaustive()
    }
}

/// The motion law of a task's controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MotionKind {
    /// Computed torque (37) (the default).
    #[default]
    ComputedTorque,
    /// Augmented PD (42).
    AugmentedPd,
    /// PD with gravity compensation towards a fixed `q_d` (pick and place, §8).
    PickAndPlace,
}

impl MotionKind {
    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::ComputedTorque => "computed_torque",
            Self::AugmentedPd => "augmented_pd",
            Self::PickAndPlace => "pick_and_place",
        }
    }

    /// From its name.
    pub fn from_name(s: &str) -> Result<Self> {
        match s {
            "computed_torque" => Ok(Self::ComputedTorque),
            "augmented_pd" => Ok(Self::AugmentedPd),
            "pick_and_place" => Ok(Self::PickAndPlace),
            _ => Err(hfmc_core::Error::InvalidParameter {
                what: "motion".into(),
                reason: format!(
                    "'{s}' is not one of computed_torque | augmented_pd | pick_and_place"
                ),
            }
            .into()),
        }
    }
}

/// The PI force law's options ([`ForcePi`] with scalar gains on every row).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PiOptions {
    /// `K_F = kf·I` ([`hfmc_core::control::DEFAULT_KF`] = 0.2).
    pub kf: f64,
    /// `K_I = ki·I`, 1/s ([`hfmc_core::control::DEFAULT_KI`] = 50).
    pub ki: f64,
    /// The integral's clamp on every row, N·s ([`hfmc_core::control::DEFAULT_Z_MAX`] = 1).
    pub z_max: f64,
    /// The contact-loss option ([`ContactLoss`]; `None`: off).
    pub contact_loss: Option<ContactLoss>,
}

impl Default for PiOptions {
    fn default() -> Self {
        Self {
            kf: hfmc_core::control::DEFAULT_KF,
            ki: hfmc_core::control::DEFAULT_KI,
            z_max: hfmc_core::control::DEFAULT_Z_MAX,
            contact_loss: None,
        }
    }
}

impl PiOptions {
    /// The law for `m` rows. Checks the gains against what no sampling period makes
    /// stable: `|kf| < 1` and `ki ≥ 0` (see [`ForcePi`]); the bound on `ki h` needs the
    /// period: [`ForcePi::check_sampled_stability`].
    ///
    /// # Errors
    /// [`hfmc_core::Error::InvalidParameter`] naming `kf`, `ki`, `z_max` or the
    /// contact-loss field.
    pub fn law(&self, m: usize) -> Result<ForcePi> {
        if !(self.kf.is_finite() && self.kf.abs() < 1.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "kf".into(),
                reason: format!(
                    "is {}, needs |kf| < 1 (the sampled force loop is unstable otherwise at                      any control rate)",
                    self.kf
                ),
            }
            .into());
        }
        if !(self.ki.is_finite() && self.ki >= 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "ki".into(),
                reason: format!("is {}, needs finite and ≥ 0 (1/s)", self.ki),
            }
            .into());
        }
        let law = ForcePi::diagonal(m, self.kf, self.ki, self.z_max)?;
        Ok(match self.contact_loss {
            Some(cl) => law.with_contact_loss(cl)?,
            None => law,
        })
    }
}

/// The force law of a task's controller.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum ForceKind {
    /// Computed torque (38), feedforward only (the paper's; the default).
    #[default]
    ComputedTorque,
    /// (38) with a PI loop on the measured force ([`ForcePi`]).
    Pi(PiOptions),
}

impl ForceKind {
    /// `"computed_torque"` or `"pi"`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::ComputedTorque => "computed_torque",
            Self::Pi(_) => "pi",
        }
    }
}

/// A law of the user's own making, given by a name and a factory: every controller built
/// ([`Task::controller_with`]) gets a fresh law from `make` (a law keeps state, e.g. an
/// integral). Two factories are equal when they are the same `Arc` under the same name.
pub struct LawFactory<L: ?Sized> {
    /// The law's name (the log's `controller` / `force_law` entry).
    pub name: String,
    /// Makes a fresh law.
    pub make: Arc<dyn Fn() -> Box<L> + Send + Sync>,
}

impl<L: ?Sized> Clone for LawFactory<L> {
    fn clone(&self) -> Self {
        Self {
            name: self.name.clone(),
            make: self.make.clone(),
        }
    }
}

impl<L: ?Sized> PartialEq for LawFactory<L> {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && Arc::ptr_eq(&self.make, &other.make)
    }
}

impl<L: ?Sized> std::fmt::Debug for LawFactory<L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LawFactory")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// Laws that replace the built-in ones of [`ControllerOptions`] (`task.controller(motion=
/// callable, force=callable)` in Python): `motion` in place of
/// [`ControllerOptions::motion`] (the gains `kp`, `kd` are then unused), `force` in place
/// of the force law (38).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CustomLaws {
    /// The motion law (`τ_u` from a [`hfmc_core::control::MotionContext`]).
    pub motion: Option<LawFactory<dyn MotionLaw>>,
    /// The force law (`τ_λ` from a [`hfmc_core::control::ForceContext`]).
    pub force: Option<LawFactory<dyn ForceLaw>>,
}

/// Options of [`Task::controller`]; the defaults are those of `docs/tasks.md` (and the
/// Python signature's).
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerOptions {
    /// The motion law (computed torque).
    pub motion: MotionKind,
    /// `K_P = kp·I` (10).
    pub kp: f64,
    /// `K_D = kd·I` (`None`: critical damping [`critical_damping`]`(kp)` = 2√kp).
    pub kd: Option<f64>,
    /// The partition `A_k` is recomputed along `q_d` every `partition_dt` seconds (0.3).
    pub partition_dt: f64,
    /// What to do with a `λ_d` outside the wrench cone (report).
    pub cone: ConePolicy,
    /// The force law (computed torque (38)).
    pub force: ForceKind,
    /// A feedforward of the contact's friction ([`FrictionCompensation`]; `None`: off).
    pub friction_compensation: Option<FrictionCompensation>,
    /// Integral action on the motion error ([`MotionIntegral`]; `None`: off). Sampled
    /// control only.
    pub motion_integral: Option<MotionIntegral>,
    /// A disturbance observer on the motion coordinates ([`MotionObserver`]; `None`: off).
    /// Sampled control only; [`crate::simulate::simulate`] sets its `delay` to the run's.
    pub motion_observer: Option<MotionObserver>,
    /// Laws of the user's own in place of the built-in ones (none).
    pub laws: CustomLaws,
}

/// The default `kp` of [`ControllerOptions`].
pub const DEFAULT_KP: f64 = 10.0;
/// The default `partition_dt` of [`ControllerOptions`].
pub const DEFAULT_PARTITION_DT: f64 = 0.3;

/// Critical damping of `ë + kd ė + kp e = 0`: `kd = 2√kp`.
pub fn critical_damping(kp: f64) -> f64 {
    2.0 * kp.sqrt()
}

impl Default for ControllerOptions {
    fn default() -> Self {
        Self {
            motion: MotionKind::ComputedTorque,
            kp: DEFAULT_KP,
            kd: None,
            partition_dt: DEFAULT_PARTITION_DT,
            cone: ConePolicy::Report,
            force: ForceKind::ComputedTorque,
            friction_compensation: None,
            motion_integral: None,
            motion_observer: None,
            laws: CustomLaws::default(),
        }
    }
}

impl ControllerOptions {
    /// `kd`, or the critical damping of `kp`.
    pub fn kd(&self) -> f64 {
        self.kd.unwrap_or_else(|| critical_damping(self.kp))
    }

    /// The motion law's name: the custom law's, else [`MotionKind::name`].
    pub fn motion_name(&self) -> &str {
        match &self.laws.motion {
            Some(l) => &l.name,
            None => self.motion.name(),
        }
    }

    /// The force law's name: the custom law's, else [`ForceKind::name`].
    pub fn force_name(&self) -> &str {
        match &self.laws.force {
            Some(l) => &l.name,
            None => self.force.name(),
        }
    }
}

/// Checks the controller's options against the run's control rate (Hz, `None`:
/// continuous) and delay (samples): the PI law's gains must give a stable sampled loop
/// ([`ForcePi::check_sampled_stability`]) and the motion integral needs sampled control.
///
/// # Errors
/// [`hfmc_core::Error::InvalidParameter`] naming the gain (`K_F`, `K_I`) or
/// `motion_integral`.
pub fn check_sampling(
    options: &ControllerOptions,
    control_rate: Option<f64>,
    delay: usize,
) -> Result<()> {
    if let (ForceKind::Pi(pi), Some(rate)) = (&options.force, control_rate)
        && rate.is_finite()
        && rate > 0.0
    {
        pi.law(1)?.check_sampled_stability(1.0 / rate, delay)?;
    }
    let sampled_only = [
        (
            options.motion_integral.is_some(),
            "motion_integral",
            "its integral is advanced once per controller sample",
        ),
        (
            options.motion_observer.is_some(),
            "motion_observer",
            "it compares the velocities of successive controller samples",
        ),
    ];
    if control_rate.is_none()
        && let Some((_, what, why)) = sampled_only.iter().find(|(on, _, _)| *on)
    {
        return Err(hfmc_core::Error::InvalidParameter {
            what: (*what).into(),
            reason: format!("needs sampled control (a control_rate): {why}"),
        }
        .into());
    }
    Ok(())
}

/// The boxed hybrid controller of a task.
pub type BoxedController = HybridController<Box<dyn MotionLaw>, Box<dyn ForceLaw>>;

/// The controller of a task with its model (`task.controller()`): [`tau`](Self::tau) for a
/// 1 kHz loop, [`step`](Self::step) with every diagnostic.
pub struct TaskController {
    sys: ConstrainedRobot<Arc<dyn Constraint>>,
    controller: BoxedController,
    options: ControllerOptions,
}

impl TaskController {
    /// One control step at `(t, q, q̇)` against the joint reference; every quantity of
    /// [`ControlOutput`]. Allocation-free.
    pub fn step(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
    ) -> Result<&ControlOutput> {
        Ok(self.controller.step(&self.sys, t, q, qd, reference)?)
    }

    /// `τ` alone (the same computation as [`step`](Self::step)).
    pub fn tau(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
    ) -> Result<&DVector<f64>> {
        Ok(&self.step(t, q, qd, reference)?.tau)
    }

    /// The constrained robot the controller uses.
    pub fn system(&self) -> &ConstrainedRobot<Arc<dyn Constraint>> {
        &self.sys
    }

    /// The hybrid controller.
    pub fn controller(&self) -> &BoxedController {
        &self.controller
    }

    /// The hybrid controller, mutable (to set its measured wrench or friction feedforward).
    pub fn controller_mut(&mut self) -> &mut BoxedController {
        &mut self.controller
    }

    /// The force/torque sensor's latest reading for the following steps
    /// ([`HybridController::set_measured_wrench`]; the PI law's `λ_meas`).
    pub fn set_measured_wrench(&mut self, wrench: Option<Vector6<f64>>) {
        self.controller.set_measured_wrench(wrench);
    }

    /// The options it was built with.
    pub fn options(&self) -> &ControllerOptions {
        &self.options
    }

    /// `(system, controller)`.
    pub fn into_parts(self) -> (ConstrainedRobot<Arc<dyn Constraint>>, BoxedController) {
        (self.sys, self.controller)
    }
}

impl Task {
    /// A task with the defaults of `docs/tasks.md` (`q_seed`, `rest_posture`: `None`).
    pub fn new(
        model: Model,
        constraint: TaskConstraint,
        path: Arc<dyn Path>,
        frame: impl Into<String>,
        wrench: TaskWrench,
    ) -> Self {
        Self {
            model,
            constraint,
            path,
            frame: frame.into(),
            wrench,
            q_seed: None,
            rest_posture: None,
            reference_options: ReferenceOptions::default(),
            joint_reference_factory: None,
            name: "task".into(),
        }
    }

    /// The tool frame's id.
    pub fn frame_id(&self) -> Result<FrameId> {
        Ok(self.model.frame_id(&self.frame)?)
    }

    /// The constrained robot of the task.
    pub fn system(&self) -> Result<ConstrainedRobot<Arc<dyn Constraint>>> {
        Ok(ConstrainedRobot::with_frame_name(
            self.model.clone(),
            self.constraint.constraint().clone(),
            &self.frame,
        )?)
    }

    /// Checks sizes: `q_seed`, `rest_posture` (n), m < n.
    pub fn validate(&self) -> Result<()> {
        let n = self.model.dof();
        if let Some(q) = &self.q_seed {
            hfmc_core::error::check_vector("q_seed", q, n)?;
        }
        if let Some(q) = &self.rest_posture {
            hfmc_core::error::check_vector("rest_posture", q, n)?;
        }
        self.frame_id()?;
        crate::paths::check_positive("path duration", self.path.duration())?;
        Ok(())
    }

    /// The joint reference: IK along the path with continuation ([`PathJointReference`]),
    /// or the task's own. Checks that the path stays on the constraint manifold
    /// (`|Ψ(g_d)| ≤ 1e-9` at the knots; a custom path may not).
    pub fn joint_reference(&self) -> Result<TaskReference> {
        self.joint_reference_until(self.path.duration())
    }

    /// [`joint_reference`](Self::joint_reference) built over `[0, t_end]` only (see
    /// [`PathJointReference::new_until`]: equal to the whole one there, bit for bit); a
    /// custom reference is the task's own.
    pub fn joint_reference_until(&self, t_end: f64) -> Result<TaskReference> {
        self.validate()?;
        if let Some(f) = &self.joint_reference_factory {
            return Ok(TaskReference::Custom(f(self)?));
        }
        let n = self.model.dof();
        let seed = self.q_seed.clone().unwrap_or_else(|| vec![0.0; n]);
        let r = PathJointReference::new_until(
            &self.model,
            self.frame_id()?,
            self.path.as_ref(),
            &seed,
            self.rest_posture.as_deref(),
            &self.reference_options,
            t_end,
        )?;
        let c = self.constraint.constraint();
        let mut psi = vec![0.0; c.dim()];
        for &t in r.knots() {
            let g = self.path.eval(t)?;
            c.residual(&g.pose, &mut psi)?;
            let worst = psi.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            // paths built by hfmc are on Σ to ~1e-15; 1e-9 leaves room for a user's path
            if worst > 1e-9 {
                return Err(Error::Path {
                    reason: format!(
                        "the path leaves the constraint manifold at t = {t}: |Ψ(g_d)| = {worst:e}"
                    ),
                });
            }
        }
        Ok(TaskReference::Path(r))
    }

    /// The partition schedule along `q_d`: `A_k` from the SVD of `E_q(q_d(t_k))`,
    /// `t_k = 0, dt, 2dt, …` below `t_end`.
    pub fn partition_schedule(
        &self,
        sys: &ConstrainedRobot<Arc<dyn Constraint>>,
        reference: &mut TaskReference,
        partition_dt: f64,
        t_end: f64,
    ) -> Result<PartitionSchedule> {
        crate::paths::check_positive("partition_dt", partition_dt)?;
        let n = sys.dof();
        let mut cd = ConstrainedData::new(sys);
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut entries = Vec::new();
        let mut k = 0usize;
        loop {
            let tk = k as f64 * partition_dt;
            if tk >= t_end - 1e-12 && k > 0 {
                break;
            }
            JointReferenceSource::eval(reference, tk, &mut q, &mut qd, &mut qdd)?;
            entries.push((tk, Partition::at(sys, &mut cd, &q)?));
            k += 1;
        }
        Ok(PartitionSchedule::new(entries)?)
    }

    /// The controller the simulation uses, built along `reference` (which must be this
    /// task's [`joint_reference`](Self::joint_reference)) over the path's duration.
    pub fn controller_with(
        &self,
        reference: &mut TaskReference,
        options: &ControllerOptions,
        t_end: f64,
    ) -> Result<TaskController> {
        let sys = self.system()?;
        crate::paths::check_positive("kp", options.kp)?;
        let kd = options.kd();
        if !(kd.is_finite() && kd >= 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "kd".into(),
                reason: format!("must be finite and ≥ 0, got {kd}"),
            }
            .into());
        }
        let schedule = self.partition_schedule(&sys, reference, options.partition_dt, t_end)?;
        let gains = Gains::diagonal(sys.free_dof(), options.kp, kd)?;
        let motion: Box<dyn MotionLaw> = match (&options.laws.motion, options.motion) {
            (Some(custom), _) => (custom.make)(),
            (None, MotionKind::ComputedTorque) => Box::new(ComputedTorque::new(gains)),
            (None, MotionKind::AugmentedPd) => Box::new(AugmentedPd::new(gains)),
            (None, MotionKind::PickAndPlace) => Box::new(PickAndPlace::new(gains)),
        };
        let force: Box<dyn ForceLaw> = match (&options.laws.force, &options.force) {
            (Some(custom), _) => (custom.make)(),
            (None, ForceKind::ComputedTorque) => Box::new(ForceComputedTorque),
            (None, ForceKind::Pi(pi)) => Box::new(pi.law(sys.dim())?),
        };
        let mut controller = HybridController::new(
            &sys,
            motion,
            force,
            schedule,
            Box::new(self.wrench.clone()),
            options.cone.clone(),
        )?;
        controller.set_friction_compensation(options.friction_compensation)?;
        controller.set_motion_integral(options.motion_integral)?;
        controller.set_motion_observer(options.motion_observer)?;
        Ok(TaskController {
            sys,
            controller,
            options: options.clone(),
        })
    }

    /// [`controller_with`](Self::controller_with) a fresh reference over the whole path
    /// (`task.controller()` of Python): a user stepping their own plant gets the torques of
    /// [`crate::simulate::simulate`].
    pub fn controller(&self, options: &ControllerOptions) -> Result<TaskController> {
        let mut r = self.joint_reference()?;
        self.controller_with(&mut r, options, self.path.duration())
    }
}
