//! A plant that differs from the controller's ideal (issue 9, `hfmc.Plant`): unilateral
//! contact with lift-off and re-contact, Coulomb and viscous friction at the contact, joint
//! friction, torque limits, a force/torque sensor at the tool ([`sensor::FtSensor`]), an
//! external disturbance wrench and any robot as the plant (a model error; the helper that
//! perturbs a model is [`hfmc_core::perturb`]).
//!
//! [`Plant`] holds the options (the Rust mirror of `hfmc.Plant`); the physics is
//! [`contact::PlantSystem`]; [`crate::simulate::simulate`] runs it when
//! [`crate::simulate::SimOptions::plant`] or
//! [`crate::simulate::SimOptions::control_rate`] is set (see [`run`] for the loop: sampled
//! control, events, impacts).
//!
//! # The contact
//!
//! The constraint's first row is its normal one (as for every constraint of hfmc:
//! [`DiscOnSphere`](hfmc_core::constraints::DiscOnSphere),
//! [`DiscOnPlane`](hfmc_core::constraints::DiscOnPlane),
//! [`PointOnSurface`](hfmc_core::constraints::PointOnSurface)): its residual `Ψ_1` is the
//! *gap* (> 0 off the surface) and the linear part of its row of `E_g` is the outward
//! normal `n` in the tool frame. The *normal force* is `λ_n = nᵀ ρ` for the contact wrench
//! `D = E_gᵀ λ = (ρ, l)` (N; `= λ_1` for the built-in constraints).
//!
//! - **Bilateral** (the paper's): the contact holds whatever the sign of `λ_n`.
//! - **Unilateral**: while in contact, the tool lifts off when `λ_n` would become negative;
//!   in flight the robot moves with the unconstrained dynamics `M q̈ = τ − C q̇ − N + …`
//!   while the gap is watched, and touches down when it reaches 0. At touch-down the
//!   velocity jumps through the impact map of the paper's mass-orthogonal projector,
//!   `q̇⁺ = q̇⁻ − M⁻¹E_qᵀ (E_q M⁻¹E_qᵀ)⁻¹ (E_q q̇⁻ − w)`, with `w = 0` for a plastic impact
//!   (`restitution = 0`: `q̇⁺ = (I − M⁻¹E_qᵀ M_λ E_q) q̇⁻`) and `w = (−e (E_q q̇⁻)_1, 0, …)`
//!   with Newton's coefficient `e`: the normal velocity is reversed and scaled by `e`, the
//!   other rows' velocities vanish. A rebound slower than [`BOUNCE_SPEED`] is taken as
//!   plastic (so a bouncing ball does not take infinitely many events).
//!
//! # Friction
//!
//! At the contact, in contact only, the force on the tool (tool frame)
//!
//! `f_t = −μ λ_n v_t / √(|v_t|² + v_s²) − c_v v_t`
//!
//! opposes the sliding velocity `v_t = v − (nᵀv) n` of the contact point (the tool frame's
//! origin, `v` the linear part of its body twist): Coulomb's law `|f_t| = μ λ_n` once
//! sliding is well above the velocity scale `v_s` ([`Plant::sliding_velocity_scale`],
//! default [`DEFAULT_SLIDING_SCALE`] = 1e-3 m/s: at the paper's 0.1 m/s polishing speed
//! the Coulomb force is within 5·10⁻⁵ of `μ λ_n`), regularised to a steep viscous law
//! below it so that the right-hand side stays continuous. The scale sets how stiff the
//! law is where the sliding stops (a stuck tool creeps at about `v_s` times the ratio of
//! the tangential load to `μ λ_n`): with 1e-4 m/s the paper's realistic run (unilateral
//! contact, μ = 0.3, 1 kHz control, `benches/plant.rs`) takes 26 377 right-hand sides with
//! [`IntegratorKind::Rk23`](crate::simulate::IntegratorKind::Rk23) instead of 13 756, for a
//! path error that differs by 0.1 % (0.1775 m against 0.1773 m: the paper's soft gains
//! do not overcome the friction at the arcs' corners). `λ_n` depends on the friction
//! torque itself (through the constrained dynamics); that dependence is linear and is
//! solved exactly at every evaluation (see [`contact::PlantSystem`]).
//!
//! In each joint `i` with [`JointDynamics`](hfmc_core::model::JointDynamics)
//! `(d_i, F_i)` (the URDF's `<dynamics damping friction>`), when
//! [`Plant::joint_friction`] is on, the torque `−d_i q̇_i − F_i q̇_i / √(q̇_i² + ω_s²)` with
//! [`JOINT_VELOCITY_SCALE`] `ω_s` = 1e-3 rad/s (or m/s).
//!
//! # Torque limits
//!
//! With [`Plant::torque_limits`], the motor torque is clamped to `±effort` of the joint's
//! URDF `<limit>` (a joint without limits, or with `effort ≤ 0`, is not clamped).

pub mod contact;
pub mod run;
pub mod sensor;
pub(crate) mod stabilise;

use std::sync::Arc;

use nalgebra::Vector6;

use hfmc_core::Model;

use crate::error::Result;

pub use contact::{Phase, PlantSystem};
pub use run::{ConeCheck, EventKind, PlantEvent};
pub use sensor::{FtSensor, FtSensorOptions};

/// Default [`Plant::sliding_velocity_scale`] `v_s` (m/s).
pub const DEFAULT_SLIDING_SCALE: f64 = 1e-3;
/// Velocity scale `ω_s` of the joint friction's regularisation (rad/s or m/s).
pub const JOINT_VELOCITY_SCALE: f64 = 1e-3;
/// A rebound slower than this (in the units of the normal row's rate, m/s for every
/// built-in constraint) is taken as a plastic impact.
pub const BOUNCE_SPEED: f64 = 1e-5;

/// An external wrench on the tool frame as a function of time: `(f, n)` (N, N·m, tool
/// frame), the same convention as the contact wrench.
pub type DisturbanceFn = dyn Fn(f64) -> Result<Vector6<f64>> + Send + Sync;

/// Bilateral (the paper's) or unilateral contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ContactModel {
    /// The contact holds whatever the sign of the normal force.
    #[default]
    Bilateral,
    /// `λ_n ≥ 0`: lift-off and re-contact.
    Unilateral,
}

impl ContactModel {
    /// `"bilateral"` or `"unilateral"`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Bilateral => "bilateral",
            Self::Unilateral => "unilateral",
        }
    }

    /// From its name.
    ///
    /// # Errors
    /// [`hfmc_core::Error::InvalidParameter`] for another name.
    pub fn from_name(s: &str) -> Result<Self> {
        match s {
            "bilateral" => Ok(Self::Bilateral),
            "unilateral" => Ok(Self::Unilateral),
            _ => Err(hfmc_core::Error::InvalidParameter {
                what: "plant contact".into(),
                reason: format!("'{s}' is not one of bilateral | unilateral"),
            }
            .into()),
        }
    }
}

/// The plant of a run (`hfmc.Plant`); the default is the paper's ideal plant (the task's
/// robot, bilateral frictionless contact, a perfect sensor).
#[derive(Clone)]
pub struct Plant {
    /// The plant's robot (`None`: the task's). It must have the task's joints (same
    /// count) and its tool frame; the controller keeps the task's model.
    pub robot: Option<Model>,
    /// Bilateral or unilateral contact.
    pub contact: ContactModel,
    /// Newton's restitution coefficient `e ∈ [0, 1]` at touch-down.
    pub restitution: f64,
    /// Coulomb coefficient `μ ≥ 0` at the contact.
    pub friction: f64,
    /// Viscous coefficient `c_v ≥ 0` at the contact (N per m/s).
    pub viscous_friction: f64,
    /// The regularisation's velocity scale `v_s > 0` (m/s).
    pub sliding_velocity_scale: f64,
    /// Whether the joints' URDF `<dynamics damping friction>` act in the plant.
    pub joint_friction: bool,
    /// Whether the URDF's effort limits saturate the motor torques.
    pub torque_limits: bool,
    /// The force/torque sensor at the tool frame.
    pub sensor: FtSensorOptions,
    /// An external wrench on the tool frame.
    pub disturbance: Option<Arc<DisturbanceFn>>,
}

impl Default for Plant {
    fn default() -> Self {
        Self {
            robot: None,
            contact: ContactModel::Bilateral,
            restitution: 0.0,
            friction: 0.0,
            viscous_friction: 0.0,
            sliding_velocity_scale: DEFAULT_SLIDING_SCALE,
            joint_friction: false,
            torque_limits: false,
            sensor: FtSensorOptions::default(),
            disturbance: None,
        }
    }
}

impl std::fmt::Debug for Plant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plant")
            .field("robot", &self.robot.as_ref().map(|m| m.name().to_string()))
            .field("contact", &self.contact)
            .field("restitution", &self.restitution)
            .field("friction", &self.friction)
            .field("viscous_friction", &self.viscous_friction)
            .field("sliding_velocity_scale", &self.sliding_velocity_scale)
            .field("joint_friction", &self.joint_friction)
            .field("torque_limits", &self.torque_limits)
            .field("sensor", &self.sensor)
            .field("disturbance", &self.disturbance.as_ref().map(|_| ".."))
            .finish()
    }
}

impl PartialEq for Plant {
    /// Equal options; disturbances are equal when they are the same function object.
    fn eq(&self, o: &Self) -> bool {
        self.robot == o.robot
            && self.contact == o.contact
            && self.restitution == o.restitution
            && self.friction == o.friction
            && self.viscous_friction == o.viscous_friction
            && self.sliding_velocity_scale == o.sliding_velocity_scale
            && self.joint_friction == o.joint_friction
            && self.torque_limits == o.torque_limits
            && self.sensor == o.sensor
            && match (&self.disturbance, &o.disturbance) {
                (None, None) => true,
                (Some(a), Some(b)) => Arc::ptr_eq(a, b),
                _ => false,
            }
    }
}

impl Plant {
    /// Checks the options against the task's robot `model` and tool `frame`.
    ///
    /// # Errors
    /// [`hfmc_core::Error::InvalidParameter`] naming the option: those of
    /// [`Self::check_options`], a plant robot with another number of joints or without the
    /// tool frame.
    pub fn validate(&self, model: &Model, frame: &str) -> Result<()> {
        self.check_options()?;
        if let Some(r) = &self.robot {
            if r.dof() != model.dof() {
                return Err(bad(
                    "robot",
                    format!(
                        "'{}' has {} joints, the task's robot '{}' {}",
                        r.name(),
                        r.dof(),
                        model.name(),
                        model.dof()
                    ),
                ));
            }
            if r.frame_id(frame).is_err() {
                return Err(bad(
                    "robot",
                    format!("'{}' has no frame '{frame}' (the task's tool)", r.name()),
                ));
            }
        }
        Ok(())
    }

    /// The checks that need no task.
    ///
    /// # Errors
    /// [`hfmc_core::Error::InvalidParameter`] naming the option: a restitution outside
    /// `[0, 1]`, a negative or non-finite friction coefficient, a velocity scale that is
    /// not finite and `> 0`; the sensor's errors of [`FtSensor::new`].
    pub fn check_options(&self) -> Result<()> {
        if !(self.restitution.is_finite() && (0.0..=1.0).contains(&self.restitution)) {
            return Err(bad(
                "restitution",
                format!("is {}, must lie in [0, 1]", self.restitution),
            ));
        }
        for (what, v) in [
            ("friction", self.friction),
            ("viscous_friction", self.viscous_friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(what, format!("is {v}, must be finite and ≥ 0")));
            }
        }
        let vs = self.sliding_velocity_scale;
        if !(vs.is_finite() && vs > 0.0) {
            return Err(bad(
                "sliding_velocity_scale",
                format!("is {vs}, must be finite and > 0"),
            ));
        }
        FtSensor::new(self.sensor.clone())?;
        Ok(())
    }
}

fn bad(what: &str, reason: String) -> crate::Error {
    hfmc_core::Error::InvalidParameter {
        what: format!("plant {what}"),
        reason,
    }
    .into()
}
