//! Ready-made runs. [`PolishSphere`] is the paper's §11 experiment exactly as
//! `specs/polish-sphere.md` pins it down: the paper arm pressing its disc on the sphere with
//! 20 N while its contact point follows three great-circle arcs and the disc spins up to
//! 10 rev/s, computed torque on both loops, Adams at `rtol = atol = 1e-6`, `γ = 5`, a 1 ms
//! output grid.

use std::ops::ControlFlow;
use std::time::Instant;

use nalgebra::Vector3;

use hfmc_core::cone::cone_margin;
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::{Constraint, DiscOnSphere};
use hfmc_core::control::{
    AugmentedPd, ComputedTorque, ConePolicy, ConstantWrench, ForceComputedTorque, ForceLaw, Gains,
    HybridController, MotionLaw,
};
use hfmc_core::partition::{Partition, PartitionSchedule};
use hfmc_core::robots::paper_arm;

use crate::error::{Error, Result};
use crate::integrators::{
    Adams, Dopri5, IntegrationError, Integrator, OdeSystem, Options, SolveReport, Stats,
};
use crate::paper_arm_ik::PaperArmReference;
use crate::reference::{PolishSphereReference, PoseReference};
use crate::result::{RunStats, SimResult};
use crate::simulation::{ClosedLoop, JointReferenceSource, SolverSample};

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

/// The integrator of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Variable-step, variable-order Adams–Bashforth–Moulton (as ode113): the paper's.
    Adams,
    /// Dormand–Prince 5(4) (as ode45 / scipy's RK45).
    Rk45,
}

impl IntegratorKind {
    /// `"adams"` or `"rk45"`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Adams => "adams",
            Self::Rk45 => "rk45",
        }
    }

    /// From its name.
    pub fn from_name(s: &str) -> Result<Self> {
        match s {
            "adams" => Ok(Self::Adams),
            "rk45" => Ok(Self::Rk45),
            _ => Err(invalid("integrator", s, "adams | rk45")),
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

/// What a run records at its output times.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recording {
    /// Everything of `specs/polish-sphere.md` §6 (controller and contact re-evaluated at
    /// each output sample).
    Full,
    /// Only `t`, `q`, `q̇` and the solver figures (for benchmarks and batches).
    States,
}

/// The polishing experiment (paper §10–11, `specs/polish-sphere.md`). Every field has the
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
/// controller), reusable for several integrations.
pub struct PreparedRun {
    config: PolishSphere,
    closed_loop: ClosedLoop<DiscOnSphere, Box<dyn MotionLaw>, Box<dyn ForceLaw>, PolishReference>,
    reference: PolishSphereReference,
    z0: Vec<f64>,
    outputs: Vec<f64>,
    discontinuities: Vec<f64>,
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

    /// Builds the reference, its inverse kinematics, the partition schedule and the
    /// controller.
    pub fn prepare(&self) -> Result<PreparedRun> {
        self.validate()?;
        let reference = PolishSphereReference::paper();
        let mut traj_ref =
            PaperArmReference::new(reference.clone(), (0.0, 3.0), self.ik_grid_step)?;
        let model = paper_arm();
        let sys = ConstrainedRobot::with_frame_name(model.clone(), DiscOnSphere::paper(), "ee")?;
        // A_k from the SVD of E_q(q_d(t_k)), t_k = 0, 0.3, …
        let mut cd = ConstrainedData::new(&sys);
        let n = sys.dof();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut entries = Vec::new();
        let mut k = 0usize;
        loop {
            let tk = k as f64 * self.partition_dt;
            if tk >= self.t_end - 1e-12 && k > 0 {
                break;
            }
            traj_ref.eval(tk, &mut q, &mut qd, &mut qdd)?;
            entries.push((tk, Partition::at(&sys, &mut cd, &q)?));
            k += 1;
        }
        let schedule = PartitionSchedule::new(entries)?;
        let gains = Gains::diagonal(sys.free_dof(), self.kp, self.kd)?;
        let motion: Box<dyn MotionLaw> = match self.controller {
            ControllerKind::ComputedTorque => Box::new(ComputedTorque::new(gains)),
            ControllerKind::AugmentedPd => Box::new(AugmentedPd::new(gains)),
        };
        let mut discontinuities: Vec<f64> = schedule
            .switch_times()
            .chain(reference.breakpoints().iter().copied())
            .filter(|&t| t > 0.0 && t < self.t_end)
            .collect();
        discontinuities.sort_by(f64::total_cmp);
        discontinuities.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let controller = HybridController::new(
            &sys,
            motion,
            Box::new(ForceComputedTorque) as Box<dyn ForceLaw>,
            schedule,
            Box::new(ConstantWrench::normal_force(self.normal_force)),
            ConePolicy::Report,
        )?;
        // the plant: the same arm, with its disc's mass possibly off the model's
        let (plant, model_sys) = if self.plant_disc_mass == 2.0 {
            (sys, None)
        } else {
            let plant_model = with_disc_mass(&model, self.plant_disc_mass)?;
            let plant =
                ConstrainedRobot::with_frame_name(plant_model, DiscOnSphere::paper(), "ee")?;
            (plant, Some(sys))
        };
        traj_ref.eval(0.0, &mut q, &mut qd, &mut qdd)?;
        // q(0) = q_d(0), q̇(0) = 0: everything on the reference but the disc's spin
        let mut z0 = q.clone();
        z0.extend(std::iter::repeat_n(0.0, n));
        let closed_loop = ClosedLoop::new(plant, model_sys, controller, traj_ref, self.gamma)?;
        let steps = (self.t_end / self.output_dt).round() as usize;
        let mut outputs: Vec<f64> = (0..=steps).map(|i| i as f64 * self.output_dt).collect();
        if let Some(last) = outputs.last_mut() {
            *last = last.min(self.t_end);
        }
        if (outputs[outputs.len() - 1] - self.t_end).abs() > 1e-12 {
            outputs.push(self.t_end);
        }
        Ok(PreparedRun {
            config: self.clone(),
            closed_loop,
            reference,
            z0,
            outputs,
            discontinuities,
        })
    }

    /// Prepares and runs.
    pub fn run(&self) -> Result<SimResult> {
        self.prepare()?.run()
    }
}

fn integration_error(e: IntegrationError) -> Error {
    Error::Integration {
        reason: e.to_string(),
    }
}

/// Runs `solve` and returns its outcome with the statistics reached (also on failure).
fn integrate<I: Integrator, S: OdeSystem, F>(
    integrator: &mut I,
    sys: &mut S,
    z0: &[f64],
    outputs: &[f64],
    discontinuities: &[f64],
    callback: F,
) -> (std::result::Result<SolveReport, IntegrationError>, Stats)
where
    F: FnMut(f64, &[f64], &Stats) -> ControlFlow<()>,
{
    let r = integrator.solve(sys, 0.0, z0, outputs, discontinuities, callback);
    (r, *integrator.stats())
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
        self.closed_loop.reference_mut().sigma_min(times)
    }

    /// The initial state `z0 = (q_d(0), 0)`.
    pub fn initial_state(&self) -> &[f64] {
        &self.z0
    }

    /// One evaluation of the closed loop's right-hand side `ż = f(t, z)`.
    pub fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]) -> Result<()> {
        self.closed_loop.evaluate(t, z, Some(dz))
    }

    /// Declared discontinuities of the right-hand side (partition switches, arc corners).
    pub fn discontinuities(&self) -> &[f64] {
        &self.discontinuities
    }

    /// Integrates and records. On an integration failure returns
    /// [`Error::RunAborted`] holding everything recorded up to the failure.
    pub fn run(&mut self) -> Result<SimResult> {
        let n = self.closed_loop.dof();
        let cfg = self.config.clone();
        let opts = Options::new(cfg.rtol, cfg.atol);
        let mut times: Vec<f64> = Vec::with_capacity(self.outputs.len());
        let mut states: Vec<f64> = Vec::with_capacity(self.outputs.len() * 2 * n);
        let mut solver: Vec<SolverSample> = Vec::with_capacity(self.outputs.len());
        let callback = |t: f64, y: &[f64], s: &Stats| {
            times.push(t);
            states.extend_from_slice(y);
            solver.push(SolverSample {
                step: s.last_step,
                order: s.order,
                rhs_evals: s.rhs_evals,
                rejected: s.rejected,
            });
            ControlFlow::Continue(())
        };
        let start = Instant::now();
        let (outcome, stats) = match cfg.integrator {
            IntegratorKind::Adams => {
                let mut a = Adams::new(2 * n, opts).map_err(integration_error)?;
                integrate(
                    &mut a,
                    &mut self.closed_loop,
                    &self.z0,
                    &self.outputs,
                    &self.discontinuities,
                    callback,
                )
            }
            IntegratorKind::Rk45 => {
                let mut a = Dopri5::new(2 * n, opts).map_err(integration_error)?;
                integrate(
                    &mut a,
                    &mut self.closed_loop,
                    &self.z0,
                    &self.outputs,
                    &self.discontinuities,
                    callback,
                )
            }
        };
        let wall_s = start.elapsed().as_secs_f64();
        let mut result = SimResult::new(self.closed_loop.plant().model().clone(), 3);
        result.metadata = cfg.metadata();
        result.stats = RunStats {
            steps: stats.steps,
            rejected: stats.rejected,
            rhs_evals: stats.rhs_evals,
            restarts: stats.restarts,
            wall_s,
        };
        self.record(&mut result, &times, &states, &solver)?;
        match outcome {
            Ok(_) => Ok(result),
            Err(e) => Err(Error::RunAborted {
                t: result.t.last().copied().unwrap_or(0.0),
                reason: e.to_string(),
                partial: Box::new(result),
            }),
        }
    }

    fn record(
        &mut self,
        r: &mut SimResult,
        times: &[f64],
        states: &[f64],
        solver: &[SolverSample],
    ) -> Result<()> {
        let n = self.closed_loop.dof();
        let full = self.config.recording == Recording::Full;
        let sphere = DiscOnSphere::paper();
        let (a0, radius) = (sphere.center(), sphere.radius());
        for (i, &t) in times.iter().enumerate() {
            let z = &states[i * 2 * n..(i + 1) * 2 * n];
            r.t.push(t);
            r.q.push(&z[..n]);
            r.qd.push(&z[n..]);
            r.solver.push(solver[i]);
            if !full {
                continue;
            }
            self.closed_loop.evaluate(t, z, None)?;
            let (q_ref, qd_ref, qdd_ref) = self.closed_loop.joint_reference();
            r.q_ref.push(q_ref);
            r.qd_ref.push(qd_ref);
            r.qdd_ref.push(qdd_ref);
            let out = self.closed_loop.control_output();
            r.tau.push(out.tau.as_slice());
            r.tau_motion.push(out.tau_motion.as_slice());
            r.tau_force.push(out.tau_force.as_slice());
            r.lam_ref.push(out.lambda_ref.as_slice());
            r.e_u.push(out.e_u.as_slice());
            r.ed_u.push(out.e_u_dot.as_slice());
            r.partition_index.push(out.partition_index);
            let cd = self.closed_loop.plant_data();
            r.lam.push(cd.lambda()?.as_slice());
            let w = self.closed_loop.plant().contact_wrench(cd, cd.lambda()?)?;
            r.force.push(&[w[0], w[1], w[2]]);
            r.torque.push(&[w[3], w[4], w[5]]);
            let d = cd.pose()?.trans - a0;
            r.gap.push(d.norm() - radius);
            let z_e: Vector3<f64> = cd.pose()?.rot.column(2).into_owned();
            let normal = d / d.norm();
            r.axis_angle
                .push(z_e.cross(&normal).norm().atan2(z_e.dot(&normal)));
            r.cone_margin.push(cone_margin(
                self.closed_loop.plant().constraint().cone(),
                cd.lambda()?.as_slice(),
            )?);
            r.omega.push(cd.twist()?.ang.as_slice());
            r.position.push(cd.pose()?.trans.as_slice());
            let g = self.reference.eval(t)?;
            r.ref_position.push(g.pose.trans.as_slice());
            // row-major R_d: the column-major storage of its transpose
            r.ref_rotation.push(g.pose.rot.transpose().as_slice());
            r.ref_twist.push(g.twist.to_vector().as_slice());
        }
        Ok(())
    }
}
