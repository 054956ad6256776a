//! Ready-made runs. [`PolishSphere`] is the paper's §11 experiment exactly as
//! `docs/polish-sphere.md` pins it down: the paper arm pressing its disc on the sphere with
//! 20 N while its contact point follows three great-circle arcs and the disc spins up to
//! 10 rev/s, computed torque on both loops, Adams at `rtol = atol = 1e-6`, `γ = 5`, a 1 ms
//! output grid.

use hfmc_core::constraints::{Constraint, DiscOnSphere};
use hfmc_core::control::ConePolicy;

use crate::error::{Error, Result};
use crate::paper_arm_ik::PaperArmReference;
use crate::reference::PolishSphereReference;
use crate::result::SimResult;
use crate::simulate::{PreparedSimulation, RunFailure, SimOptions};
use crate::task::{ControllerOptions, MotionKind, Task};

/// The motion law of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerKind {
    /// Computed torque (37) with the force loop's (38): the paper's run.
    ComputedTorque,
    /// Augmented PD (42) with (38).
    AugmentedPd,
}

impl ControllerKind {
    /// `"computed_torque"` or `"augmented_pd"`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::ComputedTorque => "computed_torque",
            Self::AugmentedPd => "augmented_pd",
        }
    }

    /// From its name.
    pub fn from_name(s: &str) -> Result<Self> {
        match s {
            "computed_torque" => Ok(Self::ComputedTorque),
            "augmented_pd" => Ok(Self::AugmentedPd),
            _ => Err(invalid("controller", s, "computed_torque | augmented_pd")),
        }
    }
}

fn invalid(what: &str, value: &str, allowed: &str) -> Error {
    hfmc_core::Error::InvalidParameter {
        what: what.to_string(),
        reason: format!("'{value}' is not one of {allowed}"),
    }
    .into()
}

pub use crate::simulate::{IntegratorKind, Recording};

/// The polishing experiment (paper §10–11, `docs/polish-sphere.md`). Every field has the
/// spec's value by default; change any and [`run`](Self::run).
#[derive(Clone, Debug, PartialEq)]
pub struct PolishSphere {
    /// Motion law (computed torque by default).
    pub controller: ControllerKind,
    /// Integrator (Adams by default).
    pub integrator: IntegratorKind,
    /// Relative tolerance (1e-6).
    pub rtol: f64,
    /// Absolute tolerance (1e-6).
    pub atol: f64,
    /// Stabilisation parameter γ (5).
    pub gamma: f64,
    /// End time (3 s).
    pub t_end: f64,
    /// Output grid spacing (1 ms).
    pub output_dt: f64,
    /// `K_P = kp·I` (10).
    pub kp: f64,
    /// `K_D = kd·I` (2√10).
    pub kd: f64,
    /// The reference normal force `ρ_3,d` (20 N).
    pub normal_force: f64,
    /// The partition `A_k` is recomputed every `partition_dt` along `q_d` (0.3 s).
    pub partition_dt: f64,
    /// Mass of the plant's disc (kg); the controller's model keeps the nominal 2 kg, so a
    /// value other than 2 is a model error (the paper's exact model: 2).
    pub plant_disc_mass: f64,
    /// Grid spacing of the table that keeps the closed-form inverse kinematics continuous
    /// along the path (s).
    pub ik_grid_step: f64,
    /// What to record.
    pub recording: Recording,
}

impl Default for PolishSphere {
    fn default() -> Self {
        Self {
            controller: ControllerKind::ComputedTorque,
            integrator: IntegratorKind::Adams,
            rtol: 1e-6,
            atol: 1e-6,
            gamma: 5.0,
            t_end: 3.0,
            output_dt: 1e-3,
            kp: 10.0,
            kd: 2.0 * 10f64.sqrt(),
            normal_force: 20.0,
            partition_dt: 0.3,
            plant_disc_mass: 2.0,
            ik_grid_step: 1e-2,
            recording: Recording::Full,
        }
    }
}

/// The joint reference of the polishing run: the paper arm's closed-form inverse
/// kinematics along the reference ([`PaperArmReference`]).
pub type PolishReference = PaperArmReference<PolishSphereReference>;

/// A run's set-up: everything built before integrating (reference, IK, partitions,
/// controller), reusable for several integrations: the generic
/// [`PreparedSimulation`] of [`crate::paper::polish_sphere_task`].
pub struct PreparedRun {
    config: PolishSphere,
    sim: PreparedSimulation,
    /// The reference `σ_min` is sampled on, built on the first [`PreparedRun::sigma_min`]
    /// (a run that never asks for it does not build the reference a second time).
    sigma_reference: Option<PolishReference>,
    outputs: Vec<f64>,
}

impl PolishSphere {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        let pos = |what: &str, x: f64| -> Result<()> {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(hfmc_core::Error::InvalidParameter {
                    what: what.to_string(),
                    reason: format!("must be finite and > 0, got {x}"),
                }
                .into())
            }
        };
        pos("rtol", self.rtol)?;
        pos("atol", self.atol)?;
        pos("t_end", self.t_end)?;
        pos("output_dt", self.output_dt)?;
        pos("kp", self.kp)?;
        pos("kd", self.kd)?;
        pos("partition_dt", self.partition_dt)?;
        pos("plant_disc_mass", self.plant_disc_mass)?;
        pos("ik_grid_step", self.ik_grid_step)?;
        if !(self.gamma.is_finite() && self.gamma >= 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "gamma".into(),
                reason: format!("must be finite and ≥ 0, got {}", self.gamma),
            }
            .into());
        }
        if !self.normal_force.is_finite() {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "normal_force".into(),
                reason: "must be finite".into(),
            }
            .into());
        }
        if self.t_end > 3.0 + 1e-12 {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "t_end".into(),
                reason: format!("the polishing path lasts 3 s, got {}", self.t_end),
            }
            .into());
        }
        if self.t_end / self.output_dt > 1e7 {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "output_dt".into(),
                reason: "more than 10⁷ output samples".into(),
            }
            .into());
        }
        Ok(())
    }

    /// The run's parameters as strings (the log's `hfmc.run` record).
    pub fn metadata(&self) -> Vec<(String, String)> {
        let sphere = DiscOnSphere::paper();
        let mut v = vec![
            ("scenario".to_string(), "polish_sphere".to_string()),
            ("hfmc_version".into(), env!("CARGO_PKG_VERSION").into()),
            ("robot".into(), "paper_arm".into()),
            ("frame".into(), "ee".into()),
            ("constraint".into(), sphere.name().into()),
        ];
        for (k, val) in sphere.parameters() {
            v.push((format!("constraint.{k}"), val));
        }
        v.extend([
            ("controller".to_string(), self.controller.name().to_string()),
            ("force_law".into(), "computed_torque".into()),
            ("kp".into(), self.kp.to_string()),
            ("kd".into(), self.kd.to_string()),
            ("normal_force".into(), self.normal_force.to_string()),
            ("partition_dt".into(), self.partition_dt.to_string()),
            ("integrator".into(), self.integrator.name().into()),
            ("rtol".into(), self.rtol.to_string()),
            ("atol".into(), self.atol.to_string()),
            ("gamma".into(), self.gamma.to_string()),
            ("t_end".into(), self.t_end.to_string()),
            ("output_dt".into(), self.output_dt.to_string()),
            ("plant_disc_mass".into(), self.plant_disc_mass.to_string()),
            ("ik_grid_step".into(), self.ik_grid_step.to_string()),
        ]);
        v
    }

    /// The task this configuration runs ([`crate::paper::polish_sphere_task`]) and the
    /// options of [`crate::simulate()`].
    pub fn task(&self) -> Result<(Task, SimOptions)> {
        let task = crate::paper::polish_sphere_task(self.normal_force, self.ik_grid_step)?;
        let options = SimOptions {
            controller: ControllerOptions {
                motion: match self.controller {
                    ControllerKind::ComputedTorque => MotionKind::ComputedTorque,
                    ControllerKind::AugmentedPd => MotionKind::AugmentedPd,
                },
                kp: self.kp,
                kd: Some(self.kd),
                partition_dt: self.partition_dt,
                cone: ConePolicy::Report,
                ..ControllerOptions::default()
            },
            integrator: self.integrator,
            rtol: self.rtol,
            atol: self.atol,
            gamma: self.gamma,
            t_end: Some(self.t_end),
            output_dt: self.output_dt,
            recording: self.recording,
            q0: None,
            // q̇(0) = 0: everything on the reference but the disc's spin
            qd0: Some(vec![0.0; 6]),
            plant: None,
            control_rate: None,
            delay: 0,
            record_threads: 0,
        };
        Ok((task, options))
    }

    /// The plant's robot when it differs from the model: the same arm, with its disc's
    /// mass off the model's.
    fn plant_model(&self, task: &Task) -> Result<Option<hfmc_core::Model>> {
        if self.plant_disc_mass == 2.0 {
            Ok(None)
        } else {
            Ok(Some(with_disc_mass(&task.model, self.plant_disc_mass)?))
        }
    }

    /// Builds the reference, its inverse kinematics, the partition schedule and the
    /// controller.
    pub fn prepare(&self) -> Result<PreparedRun> {
        self.validate()?;
        let (task, options) = self.task()?;
        let plant = self.plant_model(&task)?;
        let mut sim = crate::simulate::prepare(&task, &options, plant)?;
        sim.set_metadata(self.metadata());
        let outputs = sim.output_times().to_vec();
        Ok(PreparedRun {
            config: self.clone(),
            sim,
            sigma_reference: None,
            outputs,
        })
    }

    /// Prepares and runs. A failure is a [`RunFailure`]: the error and every sample
    /// recorded before it (an empty record when the set-up failed).
    ///
    /// As [`crate::simulate()`], the result's storage is made on another core beside the
    /// set-up where the run has one to spare.
    pub fn run(&self) -> std::result::Result<SimResult, RunFailure> {
        let empty = || SimResult::new(hfmc_core::robots::paper_arm(), 3);
        let failed = |error| RunFailure {
            error,
            partial: Box::new(empty()),
        };
        let (task, options) = self.validate().and_then(|()| self.task()).map_err(failed)?;
        let plant = self.plant_model(&task).map_err(failed)?;
        crate::simulate::prepare_and_run(&task, &options, plant, Some(self.metadata()), empty)
    }
}

/// The paper arm with another disc mass (inertia scaled with it).
fn with_disc_mass(model: &hfmc_core::Model, mass: f64) -> Result<hfmc_core::Model> {
    let mut b = hfmc_core::ModelBuilder::new(model.name()).gravity(model.gravity());
    for (i, j) in model.joints().iter().enumerate() {
        let mut j = j.clone();
        if i == model.dof() - 1 {
            let s = mass / j.inertia.mass;
            j.inertia.mass = mass;
            j.inertia.inertia *= s;
        }
        b.add_joint(j)?;
    }
    for f in model.frames() {
        b.add_frame(f.name.clone(), f.body, f.body_from_frame)?;
    }
    Ok(b.build()?)
}

impl PreparedRun {
    /// The configuration.
    pub fn config(&self) -> &PolishSphere {
        &self.config
    }

    /// `(t, σ_min)`: the smallest singular value of the Jacobian along the joint
    /// reference, sampled on the output grid.
    pub fn sigma_min(&mut self) -> Result<(f64, f64)> {
        let times = self.outputs.clone();
        let reference = match &mut self.sigma_reference {
            Some(r) => r,
            None => self
                .sigma_reference
                .insert(crate::paper::paper_joint_reference(
                    self.config.ik_grid_step,
                )?),
        };
        reference.sigma_min(times)
    }

    /// The initial state `z0 = (q_d(0), 0)`.
    pub fn initial_state(&self) -> &[f64] {
        self.sim.initial_state()
    }

    /// One evaluation of the closed loop's right-hand side `ż = f(t, z)`.
    pub fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]) -> Result<()> {
        self.sim.rhs(t, z, dz)
    }

    /// Declared discontinuities of the right-hand side (partition switches, arc corners).
    pub fn discontinuities(&self) -> &[f64] {
        self.sim.discontinuities()
    }

    /// Integrates and records. A failure part way is a [`RunFailure`] holding the error
    /// and everything recorded up to it (its log can still be written).
    pub fn run(&mut self) -> std::result::Result<SimResult, RunFailure> {
        self.sim.run()
    }
}
