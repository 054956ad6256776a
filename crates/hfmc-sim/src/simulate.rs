//! The one simulation loop (`hfmc.simulate`): any task, any n and m.
//!
//! [`simulate`] builds the task's joint reference and controller
//! ([`Task::controller_with`], the very controller a user gets from
//! [`Task::controller`]), closes the stabilised constrained plant with it
//! ([`ClosedLoop`]), integrates from `q(0) = q_d(0)`, `q̇(0) = q̇_d(0)` and records every
//! quantity of [`SimResult`] on the output grid. A run that fails part way returns a
//! [`RunFailure`] holding the error and everything recorded up to it.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Instant;

use hfmc_core::Model;
use hfmc_core::cone::cone_margin;
use hfmc_core::constrained::ConstrainedRobot;
use hfmc_core::constraints::Constraint;
use hfmc_core::control::{ForceLaw, MotionLaw};

use crate::error::{Error, Result};
use crate::integrators::{
    Adams, Dopri5, IntegrationError, Integrator, OdeSystem, Options, SolveReport, Stats,
};
use crate::paths::{Path, TaskConstraint};
use crate::result::{RunStats, SimResult};
use crate::simulation::{ClosedLoop, SolverSample};
use crate::task::{ControllerOptions, Task, TaskReference};

/// The integrator of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum IntegratorKind {
    /// Variable-step, variable-order Adams–Bashforth–Moulton (as ode113): the paper's.
    #[default]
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
            _ => Err(hfmc_core::Error::InvalidParameter {
                what: "integrator".into(),
                reason: format!("'{s}' is not one of adams | rk45"),
            }
            .into()),
        }
    }
}

/// What a run records at its output times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Recording {
    /// Everything (controller and contact re-evaluated at each output sample).
    #[default]
    Full,
    /// Only `t`, `q`, `q̇` and the solver figures (for benchmarks and batches).
    States,
}

/// Options of [`simulate`]; the defaults are those of `docs/tasks.md` (and the Python
/// signature's).
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// The controller (`task.controller()` with these options).
    pub controller: ControllerOptions,
    /// Integrator (Adams).
    pub integrator: IntegratorKind,
    /// Relative tolerance (1e-6).
    pub rtol: f64,
    /// Absolute tolerance (1e-6).
    pub atol: f64,
    /// Stabilisation parameter γ (5).
    pub gamma: f64,
    /// End time (`None`: the path's duration; never beyond it).
    pub t_end: Option<f64>,
    /// Output grid spacing (1 ms).
    pub output_dt: f64,
    /// What to record (everything).
    pub recording: Recording,
    /// `q(0)` (`None`: `q_d(0)`).
    pub q0: Option<Vec<f64>>,
    /// `q̇(0)` (`None`: `q̇_d(0)`).
    pub qd0: Option<Vec<f64>>,
}

/// Default `rtol` of [`SimOptions`].
pub const DEFAULT_RTOL: f64 = 1e-6;
/// Default `atol` of [`SimOptions`].
pub const DEFAULT_ATOL: f64 = 1e-6;
/// Default `gamma` of [`SimOptions`].
pub const DEFAULT_GAMMA: f64 = 5.0;
/// Default `output_dt` of [`SimOptions`].
pub const DEFAULT_OUTPUT_DT: f64 = 1e-3;

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            controller: ControllerOptions::default(),
            integrator: IntegratorKind::Adams,
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
            gamma: DEFAULT_GAMMA,
            t_end: None,
            output_dt: DEFAULT_OUTPUT_DT,
            recording: Recording::Full,
            q0: None,
            qd0: None,
        }
    }
}

/// A run that failed: the error and every sample recorded before it (empty when the
/// set-up failed).
#[derive(Debug, Clone, PartialEq)]
pub struct RunFailure {
    /// What went wrong.
    pub error: Error,
    /// The samples up to the failure.
    pub partial: Box<SimResult>,
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({} samples recorded)",
            self.error,
            self.partial.len()
        )
    }
}

impl std::error::Error for RunFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

/// The closed loop of a task.
pub type TaskClosedLoop =
    ClosedLoop<Arc<dyn Constraint>, Box<dyn MotionLaw>, Box<dyn ForceLaw>, TaskReference>;

/// A run's set-up (reference, partitions, controller, initial state), reusable for
/// several integrations.
pub struct PreparedSimulation {
    closed_loop: TaskClosedLoop,
    path: Arc<dyn Path>,
    constraint: TaskConstraint,
    options: SimOptions,
    z0: Vec<f64>,
    outputs: Vec<f64>,
    discontinuities: Vec<f64>,
    metadata: Vec<(String, String)>,
}

fn check_options(o: &SimOptions) -> Result<()> {
    let pos = |what: &str, x: f64| crate::paths::check_positive(what, x);
    pos("rtol", o.rtol)?;
    pos("atol", o.atol)?;
    pos("output_dt", o.output_dt)?;
    if let Some(t) = o.t_end {
        pos("t_end", t)?;
    }
    if !(o.gamma.is_finite() && o.gamma >= 0.0) {
        return Err(hfmc_core::Error::InvalidParameter {
            what: "gamma".into(),
            reason: format!("must be finite and ≥ 0, got {}", o.gamma),
        }
        .into());
    }
    Ok(())
}

/// Builds the set-up of `task`'s run. `plant_model` (same joints, frames and contact) is
/// the plant's robot when it differs from the controller's (a model error; `None`: the
/// exact model).
pub fn prepare(
    task: &Task,
    options: &SimOptions,
    plant_model: Option<Model>,
) -> Result<PreparedSimulation> {
    check_options(options)?;
    task.validate()?;
    let duration = task.path.duration();
    let t_end = options.t_end.unwrap_or(duration);
    if t_end > duration * (1.0 + 1e-12) {
        return Err(hfmc_core::Error::InvalidParameter {
            what: "t_end".into(),
            reason: format!("the path lasts {duration} s, got {t_end}"),
        }
        .into());
    }
    if t_end / options.output_dt > 1e7 {
        return Err(hfmc_core::Error::InvalidParameter {
            what: "output_dt".into(),
            reason: "more than 10⁷ output samples".into(),
        }
        .into());
    }
    let mut reference = task.joint_reference_until(t_end)?;
    let ctl = task.controller_with(&mut reference, &options.controller, t_end)?;
    let mut discontinuities: Vec<f64> = ctl
        .controller()
        .schedule()
        .switch_times()
        .chain(task.path.breakpoints().iter().copied())
        .filter(|&t| t > 0.0 && t < t_end)
        .collect();
    discontinuities.sort_by(f64::total_cmp);
    discontinuities.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let (sys, controller) = ctl.into_parts();
    let n = sys.dof();
    let (q_ref, qd_ref, _) = reference.eval(0.0, n)?;
    let q0 = match &options.q0 {
        Some(q) => {
            hfmc_core::error::check_vector("q0", q, n)?;
            q.clone()
        }
        None => q_ref,
    };
    let qd0 = match &options.qd0 {
        Some(q) => {
            hfmc_core::error::check_vector("qd0", q, n)?;
            q.clone()
        }
        None => qd_ref,
    };
    let mut z0 = q0;
    z0.extend_from_slice(&qd0);
    let (plant, model_sys) = match plant_model {
        None => (sys, None),
        Some(m) => (
            ConstrainedRobot::with_frame_name(
                m,
                task.constraint.constraint().clone(),
                &task.frame,
            )?,
            Some(sys),
        ),
    };
    let closed_loop = ClosedLoop::new(plant, model_sys, controller, reference, options.gamma)?;
    let steps = (t_end / options.output_dt).round() as usize;
    let mut outputs: Vec<f64> = (0..=steps).map(|i| i as f64 * options.output_dt).collect();
    if let Some(last) = outputs.last_mut() {
        *last = last.min(t_end);
    }
    if (outputs[outputs.len() - 1] - t_end).abs() > 1e-12 {
        outputs.push(t_end);
    }
    let metadata = task_metadata(task, options, t_end);
    Ok(PreparedSimulation {
        closed_loop,
        path: task.path.clone(),
        constraint: task.constraint.clone(),
        options: options.clone(),
        z0,
        outputs,
        discontinuities,
        metadata,
    })
}

/// The run's parameters as strings (the log's `hfmc.run` record).
fn task_metadata(task: &Task, o: &SimOptions, t_end: f64) -> Vec<(String, String)> {
    let c = task.constraint.constraint();
    let mut v = vec![
        ("scenario".to_string(), task.name.clone()),
        ("hfmc_version".into(), env!("CARGO_PKG_VERSION").into()),
        ("robot".into(), task.model.name().into()),
        ("frame".into(), task.frame.clone()),
        ("constraint".into(), c.name().into()),
    ];
    for (k, val) in c.parameters() {
        v.push((format!("constraint.{k}"), val));
    }
    v.extend([
        (
            "controller".to_string(),
            o.controller.motion_name().to_string(),
        ),
        ("force_law".into(), o.controller.force_name().into()),
        ("kp".into(), o.controller.kp.to_string()),
        ("kd".into(), o.controller.kd().to_string()),
        ("partition_dt".into(), o.controller.partition_dt.to_string()),
        ("integrator".into(), o.integrator.name().into()),
        ("rtol".into(), o.rtol.to_string()),
        ("atol".into(), o.atol.to_string()),
        ("gamma".into(), o.gamma.to_string()),
        ("t_end".into(), t_end.to_string()),
        ("output_dt".into(), o.output_dt.to_string()),
        ("path_duration".into(), task.path.duration().to_string()),
    ]);
    v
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

fn integration_error(e: IntegrationError) -> Error {
    Error::Integration {
        reason: e.to_string(),
    }
}

impl PreparedSimulation {
    /// The initial state `z0 = (q(0), q̇(0))`.
    pub fn initial_state(&self) -> &[f64] {
        &self.z0
    }

    /// One evaluation of the closed loop's right-hand side `ż = f(t, z)`.
    pub fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]) -> Result<()> {
        self.closed_loop.evaluate(t, z, Some(dz))
    }

    /// Declared discontinuities (partition switches, path breakpoints).
    pub fn discontinuities(&self) -> &[f64] {
        &self.discontinuities
    }

    /// The output times.
    pub fn output_times(&self) -> &[f64] {
        &self.outputs
    }

    /// The closed loop (plant, controller, reference).
    pub fn closed_loop_mut(&mut self) -> &mut TaskClosedLoop {
        &mut self.closed_loop
    }

    /// Replaces the run's metadata (a named instance such as the paper's keeps its own).
    pub fn set_metadata(&mut self, metadata: Vec<(String, String)>) {
        self.metadata = metadata;
    }

    /// Integrates and records.
    pub fn run(&mut self) -> std::result::Result<SimResult, RunFailure> {
        let n = self.closed_loop.dof();
        let m = self.closed_loop.plant().dim();
        let empty = |s: &Self, error: Error| RunFailure {
            error,
            partial: Box::new(SimResult::new(s.closed_loop.plant().model().clone(), m)),
        };
        let opts = Options::new(self.options.rtol, self.options.atol);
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
        let (outcome, stats) = match self.options.integrator {
            IntegratorKind::Adams => {
                let mut a = match Adams::new(2 * n, opts) {
                    Ok(a) => a,
                    Err(e) => return Err(empty(self, integration_error(e))),
                };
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
                let mut a = match Dopri5::new(2 * n, opts) {
                    Ok(a) => a,
                    Err(e) => return Err(empty(self, integration_error(e))),
                };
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
        let mut result = SimResult::new(self.closed_loop.plant().model().clone(), m);
        result.metadata = self.metadata.clone();
        result.stats = RunStats {
            steps: stats.steps,
            rejected: stats.rejected,
            rhs_evals: stats.rhs_evals,
            restarts: stats.restarts,
            wall_s,
        };
        if let Err(error) = self.record(&mut result, &times, &states, &solver) {
            return Err(RunFailure {
                error,
                partial: Box::new(result),
            });
        }
        match outcome {
            Ok(_) => Ok(result),
            Err(e) => {
                let t = result.t.last().copied().unwrap_or(0.0);
                Err(RunFailure {
                    error: Error::Integration {
                        reason: format!("the run aborted at t = {t}: {e}"),
                    },
                    partial: Box::new(result),
                })
            }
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
        let full = self.options.recording == Recording::Full;
        r.reserve(times.len(), full);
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
            let (gap, tilt) = self.constraint.drift(cd.pose()?)?;
            r.gap.push(gap);
            r.axis_angle.push(tilt);
            r.cone_margin.push(cone_margin(
                self.closed_loop.plant().constraint().cone(),
                cd.lambda()?.as_slice(),
            )?);
            r.omega.push(cd.twist()?.ang.as_slice());
            r.position.push(cd.pose()?.trans.as_slice());
            let g = self.path.eval(t)?;
            r.ref_position.push(g.pose.trans.as_slice());
            // row-major R_d: the column-major storage of its transpose
            r.ref_rotation.push(g.pose.rot.transpose().as_slice());
            r.ref_twist.push(g.twist.to_vector().as_slice());
        }
        Ok(())
    }
}

/// Simulates `task` (`hfmc.simulate`): [`prepare`] with the exact model, then
/// [`PreparedSimulation::run`].
pub fn simulate(task: &Task, options: &SimOptions) -> std::result::Result<SimResult, RunFailure> {
    let mut p = prepare(task, options, None).map_err(|error| RunFailure {
        error,
        partial: Box::new(SimResult::new(
            task.model.clone(),
            task.constraint.dim().min(task.model.dof()),
        )),
    })?;
    p.run()
}
