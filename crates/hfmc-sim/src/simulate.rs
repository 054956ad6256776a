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
use hfmc_core::control::{ControlOutput, ForceLaw, MotionLaw, MotionObserver};

use crate::error::{Error, Result};
use crate::integrators::{
    Adams, Dopri5, IntegrationError, Integrator, OdeSystem, Options, Rk23, SolveReport, Stats,
};
use crate::paths::{Path, TaskConstraint};
use crate::plant::Plant;
use crate::plant::run::{OutputSample, PlantLoop, Recorder, Stepwise};
use crate::recording::{
    CHUNK, Claims, Feed, Shared, assemble, keep_states, push_state, record_claimed,
};
use crate::result::{RowSink, RunStats, SimResult};
use crate::simulation::{ClosedLoop, JointReferenceSource, SolverSample};
use crate::task::{ControllerOptions, Task, TaskReference};

/// The integrator of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum IntegratorKind {
    /// Variable-step, variable-order Adams–Bashforth–Moulton (as ode113): the paper's.
    #[default]
    Adams,
    /// Dormand–Prince 5(4) (as ode45 / scipy's RK45).
    Rk45,
    /// Bogacki–Shampine 3(2) (as ode23 / scipy's RK23): the cheapest per step; suits
    /// sampled control, whose every sample restarts the integrator.
    Rk23,
}

impl IntegratorKind {
    /// `"adams"`, `"rk45"` or `"rk23"`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Adams => "adams",
            Self::Rk45 => "rk45",
            Self::Rk23 => "rk23",
        }
    }

    /// From its name.
    pub fn from_name(s: &str) -> Result<Self> {
        match s {
            "adams" => Ok(Self::Adams),
            "rk45" => Ok(Self::Rk45),
            "rk23" => Ok(Self::Rk23),
            _ => Err(hfmc_core::Error::InvalidParameter {
                what: "integrator".into(),
                reason: format!("'{s}' is not one of adams | rk45 | rk23"),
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
    /// The plant (`None`: the exact model, bilateral, frictionless: the paper's).
    pub plant: Option<Plant>,
    /// The controller's rate (Hz; `None`: continuous, the paper's): zero-order hold, each
    /// sample a declared discontinuity. Use it with [`IntegratorKind::Rk23`]: Adams
    /// restarts at order 1 at every sample (about 10 right-hand sides per 1 ms sample
    /// against Rk23's 4; docs/tasks.md).
    pub control_rate: Option<f64>,
    /// Delay of the applied torque in whole control samples (needs `control_rate`).
    pub delay: usize,
    /// Threads for the full recording of a run with the ideal plant (its re-evaluation of
    /// controller and plant at every output sample): `0` chooses ([`record_threads`]), `1`
    /// records on the calling thread after the integration (at most one thread a chunk of
    /// 64 samples is used). With more, the recording runs
    /// beside the integration: the other threads record the output samples in chunks as
    /// the integration publishes them, and the integrating thread joins them when it is
    /// done. The record is bit for bit the same for every count: each thread evaluates its
    /// own copy of the closed loop, built by the same calls as [`prepare`]'s (not with a
    /// law of the user's, [`ControllerOptions::laws`], which then records serially).
    pub record_threads: usize,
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
            plant: None,
            control_rate: None,
            delay: 0,
            record_threads: 0,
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
    ClosedLoop<Arc<dyn Constraint>, Box<dyn MotionLaw>, Box<dyn ForceLaw>, LastSampleReference>;

/// A task's joint reference that keeps its last sample: the reference is a function of
/// `t` alone, and the integrator asks for it more than once at the same `t` (Adams' PECE
/// evaluates the right-hand side at `t_{n+1}` for the predictor and again for the
/// corrector); a repeated `t` is answered with a copy of the last sample, bit for bit the
/// value a fresh evaluation gives. Allocation-free after [`LastSampleReference::new`].
pub struct LastSampleReference {
    inner: TaskReference,
    /// The time of the kept sample (NaN: none).
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl LastSampleReference {
    /// Wraps `inner` (n joints).
    pub fn new(inner: TaskReference, n: usize) -> Self {
        Self {
            inner,
            t: f64::NAN,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
        }
    }

    /// The wrapped reference.
    pub fn inner(&self) -> &TaskReference {
        &self.inner
    }
}

impl JointReferenceSource for LastSampleReference {
    fn eval(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<()> {
        let n = self.q.len();
        if q.len() != n || qd.len() != n || qdd.len() != n {
            // not buffers of the run's n: nothing to keep; the inner reference reports them
            return JointReferenceSource::eval(&mut self.inner, t, q, qd, qdd);
        }
        if t.to_bits() == self.t.to_bits() {
            q.copy_from_slice(&self.q);
            qd.copy_from_slice(&self.qd);
            qdd.copy_from_slice(&self.qdd);
            return Ok(());
        }
        self.t = f64::NAN;
        JointReferenceSource::eval(&mut self.inner, t, q, qd, qdd)?;
        self.q.copy_from_slice(q);
        self.qd.copy_from_slice(qd);
        self.qdd.copy_from_slice(qdd);
        self.t = t;
        Ok(())
    }
}

/// What a prepared run integrates.
enum Engine {
    /// The paper's ideal plant under continuous control.
    Ideal(Box<TaskClosedLoop>),
    /// A [`Plant`] or sampled control ([`crate::plant::run`]).
    Plant(Box<PlantLoop>),
}

/// A run's set-up (reference, partitions, controller, initial state), reusable for
/// several integrations.
pub struct PreparedSimulation {
    engine: Engine,
    /// The model of the recorded robot (the plant's).
    plant_model: Model,
    /// Constraint rows m.
    m: usize,
    path: Arc<dyn Path>,
    constraint: TaskConstraint,
    options: SimOptions,
    z0: Vec<f64>,
    outputs: Vec<f64>,
    discontinuities: Vec<f64>,
    metadata: Vec<(String, String)>,
    /// The task's tool frame (for the log's scene).
    tool_frame: String,
    /// How to build more copies of the ideal closed loop, for a recording on several
    /// threads (`None`: a plant run, or a task whose copies could differ).
    recipe: Option<Arc<LoopRecipe>>,
}

/// What builds a copy of an ideal run's closed loop ([`PreparedSimulation`]'s, for a
/// recording thread): the same task, controller options and plant, through the same
/// calls as [`prepare`], so the copy evaluates bit for bit as the original.
struct LoopRecipe {
    task: Task,
    controller: ControllerOptions,
    t_end: f64,
    plant_model: Option<Model>,
    gamma: f64,
}

impl LoopRecipe {
    /// A copy of the closed loop whose joint reference is `reference` (a copy of the
    /// original's, when it can be copied: IK along the path), else made again by the
    /// task's factory.
    fn build(&self, reference: Option<TaskReference>) -> Result<TaskClosedLoop> {
        let mut reference = match reference {
            Some(r) => r,
            None => self.task.joint_reference_until(self.t_end)?,
        };
        let ctl = self
            .task
            .controller_with(&mut reference, &self.controller, self.t_end)?;
        let (sys, controller) = ctl.into_parts();
        let n = sys.dof();
        let (plant, model_sys) = plant_and_model(&self.task, sys, self.plant_model.clone())?;
        ClosedLoop::new(
            plant,
            model_sys,
            controller,
            LastSampleReference::new(reference, n),
            self.gamma,
        )
    }
}

/// A task's constrained robot.
type TaskSystem = ConstrainedRobot<Arc<dyn Constraint>>;

/// The plant of a run and the controller's model when they differ: `sys` (the task's
/// system) is the plant, unless `plant_model` replaces it.
fn plant_and_model(
    task: &Task,
    sys: TaskSystem,
    plant_model: Option<Model>,
) -> Result<(TaskSystem, Option<TaskSystem>)> {
    Ok(match plant_model {
        None => (sys, None),
        Some(m) => (
            ConstrainedRobot::with_frame_name(
                m,
                task.constraint.constraint().clone(),
                &task.frame,
            )?,
            Some(sys),
        ),
    })
}

/// The number of threads [`SimOptions::record_threads`]` = 0` chooses for `samples`
/// full-recording samples: one per core ([`std::thread::available_parallelism`], read once
/// per process), but at least 500 samples a thread; 1 below 1000 samples and on a thread
/// of a rayon pool (a worker of [`crate::batch::run_batch`], whose runs already fill the
/// cores).
pub fn record_threads(samples: usize) -> usize {
    if samples < 1000 || rayon::current_thread_index().is_some() {
        return 1;
    }
    // the count of cores reads the process's CPU quota and affinity: once per process
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let cores = *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    cores.min(samples / 500).max(1)
}

/// The recording threads of a run of `options` with `samples` output samples: 1 for a
/// record of the states alone, [`record_threads`] for `record_threads = 0`, else the
/// option's count, but never more than the record's chunks (a thread without one would
/// only build its copy of the closed loop).
fn recording_threads(options: &SimOptions, samples: usize) -> usize {
    match (options.recording, options.record_threads) {
        (Recording::States, _) => 1,
        (Recording::Full, 0) => record_threads(samples),
        (Recording::Full, t) => t.min(samples.div_ceil(CHUNK)).max(1),
    }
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

/// The most output intervals (`t_end / output_dt`) a run may have.
const MAX_OUTPUT_INTERVALS: f64 = 1e7;

/// The end time of `task`'s run under `options` (its `t_end`, else the path's duration)
/// and its number of output intervals, `t_end / output_dt` (unchecked).
fn output_span(task: &Task, options: &SimOptions) -> (f64, f64) {
    let t_end = options.t_end.unwrap_or_else(|| task.path.duration());
    (t_end, t_end / options.output_dt)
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
    crate::task::check_sampling(&options.controller, options.control_rate, options.delay)?;
    let duration = task.path.duration();
    let (t_end, intervals) = output_span(task, options);
    if t_end > duration * (1.0 + 1e-12) {
        return Err(hfmc_core::Error::InvalidParameter {
            what: "t_end".into(),
            reason: format!("the path lasts {duration} s, got {t_end}"),
        }
        .into());
    }
    if intervals > MAX_OUTPUT_INTERVALS {
        return Err(hfmc_core::Error::InvalidParameter {
            what: "output_dt".into(),
            reason: "more than 10⁷ output samples".into(),
        }
        .into());
    }
    let mut reference = task.joint_reference_until(t_end)?;
    // the observer's delay is the loop's
    let controller_options = match options.controller.motion_observer {
        Some(o) if o.delay != options.delay => {
            let mut c = options.controller.clone();
            c.motion_observer = Some(MotionObserver {
                delay: options.delay,
                ..o
            });
            std::borrow::Cow::Owned(c)
        }
        _ => std::borrow::Cow::Borrowed(&options.controller),
    };
    let ctl = task.controller_with(&mut reference, &controller_options, t_end)?;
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
    let steps = (t_end / options.output_dt).round() as usize;
    let mut outputs: Vec<f64> = (0..=steps).map(|i| i as f64 * options.output_dt).collect();
    if let Some(last) = outputs.last_mut() {
        *last = last.min(t_end);
    }
    if (outputs[outputs.len() - 1] - t_end).abs() > 1e-12 {
        outputs.push(t_end);
    }
    // copies of the loop for a recording on several threads: only where more than one is
    // used, and not with a law of the user's (its state could depend on what it saw before)
    let laws = &controller_options.laws;
    let ideal = options.plant.is_none() && options.control_rate.is_none();
    let copies = ideal
        && recording_threads(options, outputs.len()) > 1
        && laws.motion.is_none()
        && laws.force.is_none();
    let recipe_plant_model = if copies { plant_model.clone() } else { None };
    let (plant, model_sys) = plant_and_model(task, sys, plant_model)?;
    let plant_model_used = plant.model().clone();
    let m = plant.dim();
    let engine = if options.plant.is_some() || options.control_rate.is_some() {
        let p = options.plant.clone().unwrap_or_default();
        p.validate(&task.model, &task.frame)?;
        let (plant_robot, model_sys) = match (&p.robot, model_sys) {
            (Some(r), ms) => (
                ConstrainedRobot::with_frame_name(
                    r.clone(),
                    task.constraint.constraint().clone(),
                    &task.frame,
                )?,
                ms.unwrap_or(plant),
            ),
            (None, Some(ms)) => (plant, ms),
            (None, None) => (plant.clone(), plant),
        };
        let plant_model_used = plant_robot.model().clone();
        let lp = PlantLoop::new(
            model_sys,
            controller,
            reference,
            plant_robot,
            &p,
            options.gamma,
            options.control_rate,
            options.delay,
        )?;
        (Engine::Plant(Box::new(lp)), plant_model_used, None)
    } else {
        if options.delay > 0 {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "delay".into(),
                reason: format!("is {} samples, but there is no control_rate", options.delay),
            }
            .into());
        }
        let recipe = copies
            .then(|| LoopRecipe {
                task: task.clone(),
                controller: controller_options.clone().into_owned(),
                t_end,
                plant_model: recipe_plant_model,
                gamma: options.gamma,
            })
            .map(Arc::new);
        let reference = LastSampleReference::new(reference, n);
        let closed_loop = ClosedLoop::new(plant, model_sys, controller, reference, options.gamma)?;
        (
            Engine::Ideal(Box::new(closed_loop)),
            plant_model_used,
            recipe,
        )
    };
    let (engine, plant_model_used, recipe) = engine;
    let metadata = task_metadata(task, options, t_end);
    Ok(PreparedSimulation {
        engine,
        plant_model: plant_model_used,
        m,
        path: task.path.clone(),
        constraint: task.constraint.clone(),
        options: options.clone(),
        z0,
        outputs,
        discontinuities,
        metadata,
        tool_frame: task.frame.clone(),
        recipe,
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

/// `$body` with `$made` bound to the integrator of kind `$kind` for a state of `$dim`
/// (`Result<Adams | Dopri5 | Rk23, IntegrationError>`): the one place that maps an
/// [`IntegratorKind`] to its type (a closure can't be generic over it).
macro_rules! with_integrator {
    ($kind:expr, $dim:expr, $opts:expr, |$made:ident| $body:expr) => {
        match $kind {
            IntegratorKind::Adams => {
                let $made = Adams::new($dim, $opts);
                $body
            }
            IntegratorKind::Rk45 => {
                let $made = Dopri5::new($dim, $opts);
                $body
            }
            IntegratorKind::Rk23 => {
                let $made = Rk23::new($dim, $opts);
                $body
            }
        }
    };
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

/// The plant loop driven by the integrator `made` (or its construction error), with the
/// integrator's statistics.
fn drive_plant<I: Stepwise, R: Recorder>(
    made: std::result::Result<I, IntegrationError>,
    lp: &mut PlantLoop,
    z0: &[f64],
    outputs: &[f64],
    discontinuities: &[f64],
    events: &mut Vec<crate::plant::PlantEvent>,
    rec: &mut R,
) -> (Result<()>, Stats) {
    match made {
        Ok(mut integ) => {
            let r =
                crate::plant::run::drive(lp, &mut integ, z0, outputs, discontinuities, events, rec);
            (r, *integ.statistics())
        }
        Err(e) => (Err(integration_error(e)), Stats::default()),
    }
}

impl PreparedSimulation {
    /// The initial state `z0 = (q(0), q̇(0))`.
    pub fn initial_state(&self) -> &[f64] {
        &self.z0
    }

    /// One evaluation of the closed loop's right-hand side `ż = f(t, z)`.
    pub fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]) -> Result<()> {
        match &mut self.engine {
            Engine::Ideal(cl) => cl.evaluate(t, z, Some(dz)),
            Engine::Plant(lp) => lp.evaluate(t, z, Some(dz)),
        }
    }

    /// Declared discontinuities (partition switches, path breakpoints).
    pub fn discontinuities(&self) -> &[f64] {
        &self.discontinuities
    }

    /// The output times.
    pub fn output_times(&self) -> &[f64] {
        &self.outputs
    }

    /// The closed loop (plant, controller, reference) of a run without a [`Plant`] and
    /// with continuous control (`None` otherwise: see [`Self::plant_loop_mut`]).
    pub fn closed_loop_mut(&mut self) -> Option<&mut TaskClosedLoop> {
        match &mut self.engine {
            Engine::Ideal(cl) => Some(cl),
            Engine::Plant(_) => None,
        }
    }

    /// The plant loop of a run with a [`Plant`] or sampled control.
    pub fn plant_loop_mut(&mut self) -> Option<&mut PlantLoop> {
        match &mut self.engine {
            Engine::Ideal(_) => None,
            Engine::Plant(lp) => Some(lp),
        }
    }

    /// What the log draws of this run's task (surface, tool frame, disc radius).
    fn run_scene(&self) -> crate::log::scene::RunScene {
        let tool_radius = match self.constraint.kind() {
            crate::paths::ContactKind::Disc => self
                .constraint
                .constraint()
                .parameters()
                .into_iter()
                .find(|(k, _)| k == "rim_radius")
                .and_then(|(_, v)| v.parse::<f64>().ok()),
            _ => None,
        };
        crate::log::scene::RunScene {
            surface: self.constraint.surface().clone(),
            tool_frame: self.tool_frame.clone(),
            tool_radius,
        }
    }

    /// Replaces the run's metadata (a named instance such as the paper's keeps its own).
    pub fn set_metadata(&mut self, metadata: Vec<(String, String)>) {
        self.metadata = metadata;
    }

    /// Integrates and records.
    pub fn run(&mut self) -> std::result::Result<SimResult, RunFailure> {
        self.run_into(None)
    }

    /// The result's storage: `storage` (a record reserved by `prepare_and_run` for this
    /// run's robot and rows, its pages mapped as far as the set-up left time) or a new
    /// record, for the plant's robot.
    fn result_storage(&self, storage: Option<SimResult>) -> SimResult {
        match storage {
            Some(mut r) if r.dof() == self.plant_model.dof() && r.dim() == self.m => {
                r.model = self.plant_model.clone();
                r
            }
            _ => SimResult::new(self.plant_model.clone(), self.m),
        }
    }

    /// [`Self::run`], recording into `storage` if given ([`Self::result_storage`]).
    fn run_into(
        &mut self,
        storage: Option<SimResult>,
    ) -> std::result::Result<SimResult, RunFailure> {
        if matches!(self.engine, Engine::Plant(_)) {
            return self.run_plant(storage);
        }
        let mut result = self.result_storage(storage);
        let m = self.m;
        let plant_model = &self.plant_model;
        let empty = |error: Error| RunFailure {
            error,
            partial: Box::new(SimResult::new(plant_model.clone(), m)),
        };
        let Engine::Ideal(closed_loop) = &mut self.engine else {
            return Err(empty(Error::Integration {
                reason: "internal: no closed loop".into(),
            }));
        };
        let closed_loop: &mut TaskClosedLoop = closed_loop;
        let n = closed_loop.dof();
        let k = self.outputs.len();
        let opts = Options::new(self.options.rtol, self.options.atol);
        // several recording threads: pipelined with the integration (crate::recording)
        let threads = recording_threads(&self.options, k);
        let recipe = self.recipe.as_deref().filter(|_| threads > 1);
        let feed = recipe.map(|_| Feed::new(2 * n, k));
        let references: Vec<Option<TaskReference>> = match recipe {
            Some(_) => (1..threads)
                .map(|_| closed_loop.reference_mut().inner().try_clone())
                .collect(),
            None => Vec::new(),
        };
        let claims = Claims::default();
        // the recording threads' rows go straight into the result's full columns, and the
        // integration's states into its state columns
        let sink = feed.as_ref().map(|_| RowSink::new(&mut result, k));
        result.reserve(k, false);
        let (path, constraint) = (&*self.path, &self.constraint);
        let shared = feed.as_ref().zip(sink.as_ref()).map(|(feed, sink)| Shared {
            feed,
            claims: &claims,
            path,
            constraint,
            model: &self.plant_model,
            m,
            sink,
        });
        let (z0, outputs, discontinuities) = (&self.z0, &self.outputs, &self.discontinuities);
        let integrator = self.options.integrator;
        let (integrated, wall_s, blocks) = std::thread::scope(|scope| {
            let workers: Vec<_> = match (&shared, recipe) {
                (Some(shared), Some(recipe)) => references
                    .into_iter()
                    .map(|reference| {
                        scope.spawn(move || match recipe.build(reference) {
                            Ok(mut cl) => record_claimed(&mut cl, shared),
                            // (cannot fail where `prepare` succeeded; the other threads
                            // then take this one's share)
                            Err(_) => Vec::new(),
                        })
                    })
                    .collect(),
                _ => Vec::new(),
            };
            let states = &mut result;
            let callback = |t: f64, y: &[f64], s: &Stats| {
                let solver = SolverSample {
                    step: s.last_step,
                    order: s.order,
                    rhs_evals: s.rhs_evals,
                    rejected: s.rejected,
                };
                push_state(states, t, y, solver);
                if let Some(feed) = &feed
                    && states.t.len().is_multiple_of(CHUNK)
                {
                    feed.publish(states, false);
                }
                ControlFlow::Continue(())
            };
            let start = Instant::now();
            let integrated = with_integrator!(integrator, 2 * n, opts, |made| {
                made.map(|mut integ| {
                    integrate(
                        &mut integ,
                        closed_loop,
                        z0,
                        outputs,
                        discontinuities,
                        callback,
                    )
                })
            });
            let wall_s = start.elapsed().as_secs_f64();
            let mut blocks = Vec::new();
            if let (Some(feed), Some(shared)) = (&feed, &shared) {
                // every path ends the feed: the recording threads wait on it
                feed.publish(&result, true);
                if integrated.is_ok() {
                    blocks = record_claimed(closed_loop, shared);
                }
                for w in workers {
                    // a thread that panicked leaves its chunk out (`assemble` reports it)
                    blocks.extend(w.join().unwrap_or_default());
                }
            }
            (integrated, wall_s, blocks)
        });
        let (outcome, stats) = match integrated {
            Ok(r) => r,
            Err(e) => return Err(empty(integration_error(e))),
        };
        result.metadata = self.metadata.clone();
        result.scene = Some(self.run_scene());
        result.stats = RunStats {
            steps: stats.steps,
            rejected: stats.rejected,
            rhs_evals: stats.rhs_evals,
            restarts: stats.restarts,
            wall_s,
        };
        let recorded = if let Some(sink) = sink {
            assemble(&mut result, sink, blocks)
        } else {
            self.record(&mut result)
        };
        if let Err(error) = recorded {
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

    /// [`Self::run`] with a [`Plant`] or sampled control ([`crate::plant::run`]).
    fn run_plant(
        &mut self,
        storage: Option<SimResult>,
    ) -> std::result::Result<SimResult, RunFailure> {
        let mut result = self.result_storage(storage);
        let full = self.options.recording == Recording::Full;
        result.reserve(self.outputs.len(), full);
        result.metadata = self.metadata.clone();
        result.scene = Some(self.run_scene());
        let Engine::Plant(lp) = &mut self.engine else {
            return Err(RunFailure {
                error: Error::Integration {
                    reason: "internal: no plant loop".into(),
                },
                partial: Box::new(result),
            });
        };
        let lp: &mut PlantLoop = lp;
        let n2 = self.z0.len();
        let opts = Options::new(self.options.rtol, self.options.atol);
        let mut rec = PlantRecorder {
            result: &mut result,
            full,
            path: self.path.as_ref(),
            constraint: &self.constraint,
        };
        let mut events = Vec::new();
        let start = Instant::now();
        let (z0, outputs, discs) = (&self.z0, &self.outputs, &self.discontinuities);
        let outcome = with_integrator!(self.options.integrator, n2, opts, |made| {
            drive_plant(made, lp, z0, outputs, discs, &mut events, &mut rec)
        });
        let wall_s = start.elapsed().as_secs_f64();
        let (outcome, stats) = outcome;
        result.plant_run = true;
        result.events = events;
        result.cone_check = lp.cone_check();
        result.stats = RunStats {
            steps: stats.steps,
            rejected: stats.rejected,
            rhs_evals: stats.rhs_evals,
            restarts: stats.restarts,
            wall_s,
        };
        match outcome {
            Ok(()) => Ok(result),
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

    /// The record on this thread: states, and the full record of each sample.
    fn record(&mut self, r: &mut SimResult) -> Result<()> {
        let Engine::Ideal(closed_loop) = &mut self.engine else {
            return Ok(());
        };
        if self.options.recording != Recording::Full {
            return Ok(());
        }
        let (n, k) = (closed_loop.dof(), r.len());
        r.reserve_full(k);
        let mut z = vec![0.0; 2 * n];
        for i in 0..k {
            z[..n].copy_from_slice(r.q.row(i));
            z[n..].copy_from_slice(r.qd.row(i));
            if let Err(e) = record_sample(closed_loop, &*self.path, &self.constraint, r, r.t[i], &z)
            {
                // the failing sample's states end the record
                keep_states(r, i + 1);
                return Err(e);
            }
        }
        Ok(())
    }
}

/// Records the full sample at `(t, z)` into `r` (not its states): `cl` evaluated there.
pub(crate) fn record_sample(
    cl: &mut TaskClosedLoop,
    path: &dyn Path,
    constraint: &TaskConstraint,
    r: &mut SimResult,
    t: f64,
    z: &[f64],
) -> Result<()> {
    cl.evaluate(t, z, None)?;
    let (q_ref, qd_ref, qdd_ref) = cl.joint_reference();
    r.q_ref.push(q_ref);
    r.qd_ref.push(qd_ref);
    r.qdd_ref.push(qdd_ref);
    let out = cl.control_output();
    push_control(r, out);
    let cd = cl.plant_data();
    r.lam.push(cd.lambda()?.as_slice());
    let w = cl.plant().contact_wrench(cd, cd.lambda()?)?;
    r.force.push(&[w[0], w[1], w[2]]);
    r.torque.push(&[w[3], w[4], w[5]]);
    let (gap, tilt) = constraint.drift(cd.pose()?)?;
    r.gap.push(gap);
    r.axis_angle.push(tilt);
    r.cone_margin.push(cone_margin(
        cl.plant().constraint().cone(),
        cd.lambda()?.as_slice(),
    )?);
    r.omega.push(cd.twist()?.ang.as_slice());
    r.position.push(cd.pose()?.trans.as_slice());
    let g = path.eval(t)?;
    r.ref_position.push(g.pose.trans.as_slice());
    // row-major R_d: the column-major storage of its transpose
    r.ref_rotation.push(g.pose.rot.transpose().as_slice());
    r.ref_twist.push(g.twist.to_vector().as_slice());
    // the ideal plant: always in contact, a perfect sensor, τ applied as commanded
    r.contact_state.push(1);
    r.measured_wrench.push(w.as_slice());
    r.tau_applied.push(out.tau.as_slice());
    r.friction_force.push(&[0.0; 3]);
    Ok(())
}

/// Records the controller's output of one sample into `r` (the ideal and the plant runs
/// alike).
fn push_control(r: &mut SimResult, out: &ControlOutput) {
    r.tau.push(out.tau.as_slice());
    r.tau_motion.push(out.tau_motion.as_slice());
    r.tau_force.push(out.tau_force.as_slice());
    r.lam_ref.push(out.lambda_ref.as_slice());
    r.e_u.push(out.e_u.as_slice());
    r.ed_u.push(out.e_u_dot.as_slice());
    r.partition_index.push(out.partition_index);
    r.force_mode.push(out.force_mode.code());
}

/// Simulates `task` (`hfmc.simulate`): [`prepare`] with the exact model, then
/// [`PreparedSimulation::run`].
///
/// Where the run has a core to spare ([`record_threads`] of its output samples above 1),
/// the result's storage is allocated and its pages mapped on another thread while this
/// one builds the set-up, until the set-up is done (`SimResult::touch_storage`): the UR5
/// raster's set-up (its IK reference) takes a few milliseconds, and so did paging in its
/// 10 MB record.
pub fn simulate(task: &Task, options: &SimOptions) -> std::result::Result<SimResult, RunFailure> {
    prepare_and_run(task, options, None, None, || {
        SimResult::new(
            task.model.clone(),
            task.constraint.dim().min(task.model.dof()),
        )
    })
}

/// [`prepare`] (with `metadata` for the log if given) and [`PreparedSimulation::run`],
/// the result's storage made beside the set-up as [`simulate()`] says; `empty` is the
/// partial record of a failed set-up.
pub(crate) fn prepare_and_run(
    task: &Task,
    options: &SimOptions,
    plant_model: Option<Model>,
    metadata: Option<Vec<(String, String)>>,
    empty: impl FnOnce() -> SimResult,
) -> std::result::Result<SimResult, RunFailure> {
    let (_, intervals) = output_span(task, options);
    // (out of range: `prepare` reports it)
    let rows = (0.0..=MAX_OUTPUT_INTERVALS)
        .contains(&intervals)
        .then(|| intervals.round() as usize + 2)
        .filter(|&rows| record_threads(rows) > 1);
    let (n, m) = (task.model.dof(), task.constraint.dim());
    // allocated here (this thread's malloc arena, as without it), paged in over there
    let mut storage = rows.filter(|_| m <= n).map(|rows| {
        let mut r = SimResult::new(task.model.clone(), m);
        r.reserve(rows, options.recording == Recording::Full);
        r
    });
    let stop = std::sync::atomic::AtomicBool::new(false);
    let prepared = std::thread::scope(|scope| {
        let toucher = storage
            .as_mut()
            .map(|r| scope.spawn(|| r.touch_storage(&stop)));
        let prepared = prepare(task, options, plant_model);
        // the rest of the pages as the rows come (the run's threads use the cores now)
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(h) = toucher {
            // (it writes into spare capacity only: whatever it did, the record is intact)
            let _ = h.join();
        }
        prepared
    });
    let mut p = prepared.map_err(|error| RunFailure {
        error,
        partial: Box::new(empty()),
    })?;
    if let Some(metadata) = metadata {
        p.set_metadata(metadata);
    }
    p.run_into(storage)
}

/// Records the outputs of a plant run ([`crate::plant::run::drive`]).
struct PlantRecorder<'a> {
    result: &'a mut SimResult,
    full: bool,
    path: &'a dyn Path,
    constraint: &'a TaskConstraint,
}

impl Recorder for PlantRecorder<'_> {
    fn record(&mut self, lp: &mut PlantLoop, s: OutputSample<'_>) -> Result<()> {
        let r = &mut *self.result;
        let n = s.z.len() / 2;
        let (t, z) = (s.t, s.z);
        r.t.push(t);
        r.q.push(&z[..n]);
        r.qd.push(&z[n..]);
        r.solver.push(s.solver);
        let contact = lp.plant().phase() == crate::plant::Phase::Contact;
        r.contact_state.push(u8::from(contact));
        if !self.full {
            return Ok(());
        }
        lp.evaluate(t, z, None)?;
        let (q_ref, qd_ref, qdd_ref) = lp.joint_reference_at(t)?;
        r.q_ref.push(q_ref);
        r.qd_ref.push(qd_ref);
        r.qdd_ref.push(qdd_ref);
        let out = lp.controller().output();
        push_control(r, out);
        let plant = lp.plant();
        let cd = plant.data();
        let m = r.lam.width;
        if contact {
            r.lam.push(cd.lambda()?.as_slice());
            r.cone_margin.push(cone_margin(
                plant.robot().constraint().cone(),
                cd.lambda()?.as_slice(),
            )?);
        } else {
            r.lam.push(&vec![0.0; m]);
            r.cone_margin.push(f64::NAN);
        }
        let w = *plant.contact_wrench();
        r.force.push(&[w[0], w[1], w[2]]);
        r.torque.push(&[w[3], w[4], w[5]]);
        r.friction_force.push(plant.friction_force().as_slice());
        r.tau_applied.push(plant.tau_motor().as_slice());
        let (gap, tilt) = self.constraint.drift(cd.pose()?)?;
        r.gap.push(gap);
        r.axis_angle.push(tilt);
        r.omega.push(cd.twist()?.ang.as_slice());
        r.position.push(cd.pose()?.trans.as_slice());
        let measured = lp.reading_at(t, &w)?;
        r.measured_wrench.push(measured.as_slice());
        let g = self.path.eval(t)?;
        r.ref_position.push(g.pose.trans.as_slice());
        r.ref_rotation.push(g.pose.rot.transpose().as_slice());
        r.ref_twist.push(g.twist.to_vector().as_slice());
        Ok(())
    }
}
