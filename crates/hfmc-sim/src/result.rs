//! The record of a simulated run: every quantity of `docs/polish-sphere.md` §6 at every
//! output sample, and its MCAP log (`docs/mcap-log.md`).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use hfmc_core::Model;
use hfmc_core::spatial::Se3;

use crate::error::Result;
use crate::log::scene::{self, RunScene, SceneFrame, SceneSurface};
use crate::log::{
    ContactSample, FramePose, LogEvent, LogEventKind, LogOptions, LogSample, McapLogger,
    PlantSample, ReferenceSample, RunMetadata, SCHEMA_JOINT_STATES, SCHEMA_SCENE_UPDATE,
    SolverSample as LogSolverSample, TorqueSample, TrackingSample,
};
pub use crate::simulation::{SolverSample, Table};

/// Totals of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Restarts at declared discontinuities.
    pub restarts: u64,
    /// Wall-clock time of the integration (s), without recording and logging.
    pub wall_s: f64,
}

/// Every output sample of a run (rows of the tables are samples). `n` joints, `m`
/// constraint rows, `f = n − m`.
#[derive(Clone, Debug, PartialEq)]
pub struct SimResult {
    /// The plant's robot (for the link poses of `/tf`).
    pub model: Model,
    /// Output times (k).
    pub t: Vec<f64>,
    /// `q` (k×n).
    pub q: Table,
    /// `q̇` (k×n).
    pub qd: Table,
    /// `q_d` (k×n).
    pub q_ref: Table,
    /// `q̇_d` (k×n).
    pub qd_ref: Table,
    /// `q̈_d` (k×n).
    pub qdd_ref: Table,
    /// `τ` (k×n).
    pub tau: Table,
    /// `τ_motion` (k×n).
    pub tau_motion: Table,
    /// `τ_force` (k×n).
    pub tau_force: Table,
    /// `λ` of the plant (k×m).
    pub lam: Table,
    /// `λ_d` used by the controller (k×m).
    pub lam_ref: Table,
    /// Contact force `ρ` in the tool frame (k×3).
    pub force: Table,
    /// Contact torque `l` in the tool frame (k×3).
    pub torque: Table,
    /// Drift-off of the position: `|a − a0| − r` (k).
    pub gap: Vec<f64>,
    /// Drift-off of the orientation: angle between `z_E` and the sphere normal (k).
    pub axis_angle: Vec<f64>,
    /// Distance of `λ` to the boundary of the wrench cone, ≥ 0 inside (k).
    pub cone_margin: Vec<f64>,
    /// Body angular velocity `ω` of the tool (k×3).
    pub omega: Table,
    /// Tool position `a` (k×3).
    pub position: Table,
    /// `e_u` (k×f).
    pub e_u: Table,
    /// `ė_u` (k×f).
    pub ed_u: Table,
    /// Reference position `a_d` (k×3).
    pub ref_position: Table,
    /// Reference rotation `R_d`, row-major (k×9).
    pub ref_rotation: Table,
    /// Reference body twist `V_d` (k×6).
    pub ref_twist: Table,
    /// Solver figures at each sample.
    pub solver: Vec<SolverSample>,
    /// Index of the partition in force at each sample.
    pub partition_index: Vec<usize>,
    /// 1 in contact, 0 in flight (k; always 1 with bilateral contact).
    pub contact_state: Vec<u8>,
    /// The force law's mode at each sample ([`hfmc_core::control::ForceMode::code`]: 0 the
    /// hybrid law, 1 the approach mode of `force = "pi"` with contact loss; k).
    pub force_mode: Vec<u8>,
    /// What the F/T sensor reported (k×6, tool frame; the last reading before the sample
    /// under sampled control; the true contact wrench for the ideal plant).
    pub measured_wrench: Table,
    /// The motor torques acting on the plant (k×n): the controller's, delayed and held
    /// under sampled control, saturated with torque limits. Motor torques only: the
    /// plant's joint friction (the URDF's `<dynamics>`), the contact's tangential force
    /// ([`Self::friction_force`]) and a disturbance wrench act besides them, so
    /// `M q̈ + C q̇ + N = tau_applied − τ_joint_friction + Jᵀ (w + w_disturbance)` with `w`
    /// the contact wrench ([`Self::force`], [`Self::torque`]; friction included).
    pub tau_applied: Table,
    /// The tangential (friction) force of the contact on the tool (k×3, tool frame).
    pub friction_force: Table,
    /// Whether the run had a plant or sampled control ([`crate::SimOptions::plant`],
    /// [`crate::SimOptions::control_rate`]): set by [`crate::simulate()`], it makes the log
    /// carry the plant's fields ([`Self::has_plant_record`]).
    pub plant_run: bool,
    /// Lift-offs and touch-downs, in time order.
    pub events: Vec<crate::plant::PlantEvent>,
    /// The wrench-cone check at the control samples (runs with a plant and sampled
    /// control; default otherwise).
    pub cone_check: crate::plant::ConeCheck,
    /// Totals.
    pub stats: RunStats,
    /// The run's parameters, as strings (written into the log's `hfmc.run` record).
    pub metadata: Vec<(String, String)>,
    /// The task's surface and tool, for the log's 3-D scene (`/scene`); `None` when the
    /// record does not come from a task (the scene then shows the paths and the robot only).
    pub scene: Option<RunScene>,
}

impl SimResult {
    /// An empty record for a robot with `n` joints and `m` constraint rows.
    pub fn new(model: Model, m: usize) -> Self {
        let n = model.dof();
        let f = n - m;
        Self {
            model,
            t: Vec::new(),
            q: Table::new(n),
            qd: Table::new(n),
            q_ref: Table::new(n),
            qd_ref: Table::new(n),
            qdd_ref: Table::new(n),
            tau: Table::new(n),
            tau_motion: Table::new(n),
            tau_force: Table::new(n),
            lam: Table::new(m),
            lam_ref: Table::new(m),
            force: Table::new(3),
            torque: Table::new(3),
            gap: Vec::new(),
            axis_angle: Vec::new(),
            cone_margin: Vec::new(),
            omega: Table::new(3),
            position: Table::new(3),
            e_u: Table::new(f),
            ed_u: Table::new(f),
            ref_position: Table::new(3),
            ref_rotation: Table::new(9),
            ref_twist: Table::new(6),
            solver: Vec::new(),
            partition_index: Vec::new(),
            contact_state: Vec::new(),
            force_mode: Vec::new(),
            measured_wrench: Table::new(6),
            tau_applied: Table::new(n),
            friction_force: Table::new(3),
            events: Vec::new(),
            plant_run: false,
            cone_check: crate::plant::ConeCheck::default(),
            stats: RunStats::default(),
            metadata: Vec::new(),
            scene: None,
        }
    }

    /// Makes room for `rows` more samples in every column (`full`: all of them, else the
    /// states and solver figures only), so that recording a run grows no vector.
    pub fn reserve(&mut self, rows: usize, full: bool) {
        self.t.reserve(rows);
        self.solver.reserve(rows);
        for table in [&mut self.q, &mut self.qd] {
            table.data.reserve(rows * table.width);
        }
        if full {
            self.reserve_full(rows);
        }
    }

    /// Makes room for `rows` more samples in the full record's columns (every column
    /// but the states and solver figures).
    pub(crate) fn reserve_full(&mut self, rows: usize) {
        for c in self.full_columns() {
            on_column!(c, |v, width| v.reserve(rows * width));
        }
    }

    /// Writes the storage reserved for the record's columns (capacity beyond their
    /// lengths) once, a byte a page, until `stop` is set: the kernel then has mapped and
    /// zeroed those pages before the rows are written. Run on a core that would
    /// otherwise wait (beside a run's set-up, [`crate::simulate()`], which sets `stop`
    /// when the set-up is done), it takes page faults of a fresh record off the run: the
    /// UR5 raster's full record is about 10 MB, 2 500 pages, and each fault cost about
    /// 2 µs on this project's machine. The record's contents are unchanged.
    pub(crate) fn touch_storage(&mut self, stop: &AtomicBool) {
        let mut go = touch_spare(&mut self.t, stop)
            && touch_spare(&mut self.q.data, stop)
            && touch_spare(&mut self.qd.data, stop)
            && touch_spare(&mut self.solver, stop);
        for c in self.full_columns() {
            go = go && on_column!(c, |v, _width| touch_spare(v, stop));
        }
    }

    /// The full record's columns (every column but `t`, `q`, `q̇` and the solver
    /// figures), listed once for [`Self::reserve`], [`Self::append_full`] and
    /// [`RowSink`].
    fn full_columns(&mut self) -> [Column<'_>; FULL_COLUMNS] {
        fn t(table: &mut Table) -> Column<'_> {
            Column::Real(&mut table.data, table.width)
        }
        [
            t(&mut self.q_ref),
            t(&mut self.qd_ref),
            t(&mut self.qdd_ref),
            t(&mut self.tau),
            t(&mut self.tau_motion),
            t(&mut self.tau_force),
            t(&mut self.lam),
            t(&mut self.lam_ref),
            t(&mut self.force),
            t(&mut self.torque),
            t(&mut self.omega),
            t(&mut self.position),
            t(&mut self.e_u),
            t(&mut self.ed_u),
            t(&mut self.ref_position),
            t(&mut self.ref_rotation),
            t(&mut self.ref_twist),
            t(&mut self.measured_wrench),
            t(&mut self.tau_applied),
            t(&mut self.friction_force),
            Column::Real(&mut self.gap, 1),
            Column::Real(&mut self.axis_angle, 1),
            Column::Real(&mut self.cone_margin, 1),
            Column::Index(&mut self.partition_index),
            Column::Code(&mut self.contact_state),
            Column::Code(&mut self.force_mode),
        ]
    }

    /// Appends the full-recording columns of `other` (every column but `t`, `q`, `q̇`
    /// and the solver figures, which the caller appends): the rows of a block of samples
    /// recorded apart ([`crate::simulate::SimOptions::record_threads`]).
    pub(crate) fn append_full(&mut self, mut other: SimResult) {
        for (to, from) in self.full_columns().into_iter().zip(other.full_columns()) {
            on_columns!(to, from, |to, from, _width| to.extend_from_slice(from));
        }
    }

    /// Empties the full-recording columns, keeping their capacity.
    pub(crate) fn clear_full(&mut self) {
        for c in self.full_columns() {
            on_column!(c, |v, _width| v.clear());
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.q.width
    }

    /// Number of constraint rows m.
    pub fn dim(&self) -> usize {
        self.lam.width
    }

    /// Writes the MCAP log of `docs/mcap-log.md` (every channel at every sample, `/tf`
    /// with every link's pose, the `hfmc.run` metadata), with its 3-D scene: `/joint_states`
    /// at every sample, `/robot` once (frame-locked to `/tf`), `/scene` at most every
    /// [`scene::SCENE_PERIOD`] (50 Hz) and at the last sample. The chunks are zstd
    /// compressed ([`LogOptions::default`]); [`save_mcap_with_options`](Self::save_mcap_with_options)
    /// chooses otherwise.
    pub fn save_mcap(&self, path: impl AsRef<Path>) -> Result<()> {
        self.save_mcap_with_options(path, LogOptions::default())
    }

    /// [`save_mcap`](Self::save_mcap) with the log's compression and chunking (`options`;
    /// its [`plant`](LogOptions::plant) is set from the record, not from `options`).
    pub fn save_mcap_with_options(
        &self,
        path: impl AsRef<Path>,
        options: LogOptions,
    ) -> Result<()> {
        if self.tau.rows() != self.len() || self.solver.len() != self.len() {
            return Err(crate::Error::Log {
                path: path.as_ref().display().to_string(),
                reason: "the run recorded only its states (Recording::States): a log needs \
                         the full record"
                    .into(),
            });
        }
        let meta: RunMetadata = self.metadata.iter().cloned().collect();
        let plant = self.has_plant_record();
        let mut logger =
            McapLogger::create_with_options(path.as_ref(), &meta, options.plant(plant))?;
        let events = if plant { self.log_events() } else { Vec::new() };
        let mut next_event = 0;
        let mut data = hfmc_core::Data::new(&self.model);
        let plan = tf_plan(&self.model);
        let mut poses: Vec<FramePose> = Vec::with_capacity(plan.len());
        let mut scene_log = SceneLog::new(self, &mut logger)?;
        for i in 0..self.len() {
            hfmc_core::algorithms::forward_kinematics(&self.model, &mut data, self.q.row(i))?;
            poses.clear();
            for (name, parent, how) in &plan {
                let x = match *how {
                    TfLink::Base(x) => x,
                    TfLink::BodyInParent(b) => data.parent_from_body[b],
                    TfLink::OnBody(x) => x,
                    TfLink::World(b, x) => data.world_from_body[b].compose(&x),
                };
                poses.push(FramePose::from_se3(name, parent, &x));
            }
            let rot = self.ref_rotation.row(i);
            let mut rotation = [0.0; 9];
            rotation.copy_from_slice(rot);
            let s = &self.solver[i];
            let sample = LogSample {
                t: self.t[i],
                q: self.q.row(i),
                qd: self.qd.row(i),
                reference: ReferenceSample {
                    q: self.q_ref.row(i),
                    qd: self.qd_ref.row(i),
                    qdd: self.qdd_ref.row(i),
                    position: arr3(self.ref_position.row(i)),
                    rotation,
                    twist: arr6(self.ref_twist.row(i)),
                },
                torque: TorqueSample {
                    total: self.tau.row(i),
                    motion: self.tau_motion.row(i),
                    force: self.tau_force.row(i),
                },
                contact: ContactSample {
                    lambda: self.lam.row(i),
                    lambda_ref: self.lam_ref.row(i),
                    force: arr3(self.force.row(i)),
                    torque: arr3(self.torque.row(i)),
                    gap: self.gap[i],
                    axis_angle: self.axis_angle[i],
                    cone_margin: self.cone_margin[i],
                },
                tracking: TrackingSample {
                    e_u: self.e_u.row(i),
                    ed_u: self.ed_u.row(i),
                    position: arr3(self.position.row(i)),
                    omega: arr3(self.omega.row(i)),
                },
                solver: LogSolverSample {
                    step: s.step,
                    order: s.order as u64,
                    rhs_evals: s.rhs_evals,
                    rejected: s.rejected,
                },
                frames: &poses,
            };
            if plant {
                // the events up to this sample go before it (time order in the file)
                while next_event < events.len() && events[next_event].t <= self.t[i] {
                    logger.log_event(&events[next_event])?;
                    next_event += 1;
                }
                let w = self.measured_wrench.row(i);
                let plant_sample = PlantSample {
                    contact_state: self.contact_state[i],
                    force_mode: self.force_mode[i],
                    measured_wrench: arr6(w),
                    tau_applied: self.tau_applied.row(i),
                    friction: arr3(self.friction_force.row(i)),
                };
                logger.log_with_plant(&sample, Some(&plant_sample))?;
            } else {
                logger.log(&sample)?;
            }
            scene_log.write(self, &mut logger, &data, i)?;
        }
        for e in &events[next_event..] {
            logger.log_event(e)?;
        }
        logger.finish()?;
        Ok(())
    }

    /// Whether the log gets the plant's fields and `/hfmc/events` (`docs/mcap-log.md`):
    /// the run had a plant or sampled control ([`Self::plant_run`]) and its plant columns
    /// are full. A run without a plant logs the seven ideal channels.
    pub fn has_plant_record(&self) -> bool {
        let k = self.len();
        self.plant_run
            && k > 0
            && self.contact_state.len() == k
            && self.force_mode.len() == k
            && self.measured_wrench.rows() == k
            && self.tau_applied.rows() == k
            && self.friction_force.rows() == k
    }

    /// The events of `/hfmc/events` in time order: the plant's lift-offs and touch-downs,
    /// and a `mode` event at the first output sample in a new force mode.
    pub fn log_events(&self) -> Vec<LogEvent> {
        let mut events: Vec<LogEvent> = self.events.iter().map(LogEvent::from).collect();
        for i in 1..self.force_mode.len().min(self.len()) {
            let (a, b) = (self.force_mode[i - 1], self.force_mode[i]);
            if a != b {
                let mode = |c: u8| {
                    if c == 0 {
                        hfmc_core::control::ForceMode::Contact
                    } else {
                        hfmc_core::control::ForceMode::Approach
                    }
                };
                events.push(LogEvent {
                    t: self.t[i],
                    kind: LogEventKind::Mode {
                        from: mode(a),
                        to: mode(b),
                    },
                });
            }
        }
        // stable: at equal times the plant's event comes before the mode change it caused
        events.sort_by(|x, y| x.t.total_cmp(&y.t));
        events
    }
}

/// The scene channels of one log being written.
struct SceneLog {
    scene_id: u16,
    robot_id: u16,
    joints_id: u16,
    joint_names: Vec<String>,
    surface: Option<SceneSurface>,
    reference: Vec<[f64; 3]>,
    travelled: Vec<[f64; 3]>,
    /// The tool frame: its body (`None`: the base) and placement on it.
    tool: Option<(Option<usize>, Se3)>,
    scenes: u32,
    last_scene: f64,
    last_key: f64,
    buf: Vec<u8>,
}

impl SceneLog {
    fn new(r: &SimResult, logger: &mut McapLogger) -> Result<Self> {
        let rows = |t: &Table| -> Vec<[f64; 3]> { (0..t.rows()).map(|i| arr3(t.row(i))).collect() };
        let reference = rows(&r.ref_position);
        let travelled = rows(&r.position);
        let surface = match &r.scene {
            Some(s) => {
                let mut pts = reference.clone();
                pts.extend_from_slice(&travelled);
                SceneSurface::around(&s.surface, &pts).map_err(|e| match e {
                    crate::Error::Log { reason, .. } => crate::Error::Log {
                        path: logger.path().display().to_string(),
                        reason,
                    },
                    e => e,
                })?
            }
            None => None,
        };
        let tool = r.scene.as_ref().and_then(|s| {
            r.model
                .frames()
                .iter()
                .find(|f| f.name == s.tool_frame)
                .map(|f| (f.body, f.body_from_frame))
        });
        Ok(Self {
            scene_id: logger.add_channel(
                scene::TOPIC_SCENE,
                "foxglove.SceneUpdate",
                SCHEMA_SCENE_UPDATE,
            )?,
            robot_id: logger.add_channel(
                scene::TOPIC_ROBOT,
                "foxglove.SceneUpdate",
                SCHEMA_SCENE_UPDATE,
            )?,
            joints_id: logger.add_channel(
                scene::TOPIC_JOINT_STATES,
                "foxglove.JointStates",
                SCHEMA_JOINT_STATES,
            )?,
            joint_names: r.model.joint_names(),
            surface,
            reference,
            travelled,
            tool,
            scenes: 0,
            last_scene: f64::NEG_INFINITY,
            last_key: f64::NEG_INFINITY,
            buf: Vec::new(),
        })
    }

    /// The scene messages of sample `i` (`data` holds its forward kinematics).
    fn write(
        &mut self,
        r: &SimResult,
        logger: &mut McapLogger,
        data: &hfmc_core::Data,
        i: usize,
    ) -> Result<()> {
        let t = r.t[i];
        let ns = (t * 1e9).round() as u64;
        scene::write_joint_states(
            &mut self.buf,
            ns,
            &self.joint_names,
            r.q.row(i),
            r.qd.row(i),
            r.tau.row(i),
        )?;
        logger.write_message(self.joints_id, i as u32, ns, &self.buf)?;
        if i == 0 {
            let tool = r
                .scene
                .as_ref()
                .and_then(|s| s.tool_radius.map(|rad| (s.tool_frame.as_str(), rad)));
            scene::write_robot(&mut self.buf, ns, &r.model, tool)?;
            logger.write_message(self.robot_id, 0, ns, &self.buf)?;
        }
        // 1e-9 s: output grids are multiples of output_dt up to round-off
        let last = i + 1 == r.len();
        if i == 0 || last || t >= self.last_scene + scene::SCENE_PERIOD - 1e-9 {
            let keyframe = i == 0 || t >= self.last_key + scene::SCENE_KEYFRAME_PERIOD - 1e-9;
            let force = self.tool.map(|(body, body_from_tool)| {
                let x = match body {
                    Some(b) => data.world_from_body[b].compose(&body_from_tool),
                    None => body_from_tool,
                };
                let rho = r.force.row(i);
                (
                    x.trans,
                    x.rot * nalgebra::Vector3::new(rho[0], rho[1], rho[2]),
                )
            });
            let frame = SceneFrame {
                reference: &self.reference,
                travelled: &self.travelled,
                index: i,
                force,
                keyframe,
            };
            scene::write_scene(&mut self.buf, ns, self.surface.as_ref(), &frame)?;
            logger.write_message(self.scene_id, self.scenes, ns, &self.buf)?;
            self.scenes += 1;
            self.last_scene = t;
            if keyframe {
                self.last_key = t;
            }
        }
        Ok(())
    }
}

/// How a frame's pose in its `/tf` parent is computed.
enum TfLink {
    /// A frame of the fixed base: its constant pose in the world.
    Base(Se3),
    /// A body's own link frame: `parent_from_body` (parent: the parent body's link frame,
    /// or the world for a root body).
    BodyInParent(usize),
    /// Another frame on a body: its constant placement in the body's link frame.
    OnBody(Se3),
    /// A frame on a body without a link frame of its own: its world pose.
    World(usize, Se3),
}

/// `(frame, parent, how)` for every frame of `model`: the tree that `/tf` replays.
fn tf_plan(model: &Model) -> Vec<(String, String, TfLink)> {
    let has_frame = |name: &str| model.frames().iter().any(|f| f.name == name);
    let joints = model.joints();
    model
        .frames()
        .iter()
        .map(|f| {
            let (parent, how) = match f.body {
                None => ("world".to_string(), TfLink::Base(f.body_from_frame)),
                Some(b) if f.name == joints[b].body_name => match joints[b].parent {
                    None => ("world".to_string(), TfLink::BodyInParent(b)),
                    Some(p) if has_frame(&joints[p].body_name) => {
                        (joints[p].body_name.clone(), TfLink::BodyInParent(b))
                    }
                    Some(_) => ("world".to_string(), TfLink::World(b, f.body_from_frame)),
                },
                Some(b) if has_frame(&joints[b].body_name) => (
                    joints[b].body_name.clone(),
                    TfLink::OnBody(f.body_from_frame),
                ),
                Some(b) => ("world".to_string(), TfLink::World(b, f.body_from_frame)),
            };
            (f.name.clone(), parent, how)
        })
        .collect()
}

fn arr3(x: &[f64]) -> [f64; 3] {
    [x[0], x[1], x[2]]
}

fn arr6(x: &[f64]) -> [f64; 6] {
    [x[0], x[1], x[2], x[3], x[4], x[5]]
}

/// Writes one byte of every 4 KiB of `v`'s spare capacity (uninitialised storage the
/// vector owns; its length and contents are left as they are), so that its pages are
/// mapped before the rows are written; false if it stopped early because `stop` was set.
fn touch_spare<T>(v: &mut Vec<T>, stop: &AtomicBool) -> bool {
    let spare = v.spare_capacity_mut();
    let bytes = std::mem::size_of_val(spare);
    let base = spare.as_mut_ptr().cast::<u8>();
    for offset in (0..bytes).step_by(4096) {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        // SAFETY: `offset < bytes`, within the spare capacity, which is this vector's
        // allocation and uninitialised (any byte may be written there); volatile so that
        // the write, which nothing reads, is not left out
        unsafe { base.add(offset).write_volatile(0) };
    }
    true
}

/// How many columns [`SimResult::full_columns`] lists.
const FULL_COLUMNS: usize = 26;

/// One column of the full record, borrowed: its entries (rows of `width`) by type.
enum Column<'a> {
    /// A table (rows of its width) or a scalar column (width 1).
    Real(&'a mut Vec<f64>, usize),
    /// `partition_index`.
    Index(&'a mut Vec<usize>),
    /// `contact_state`, `force_mode`.
    Code(&'a mut Vec<u8>),
}

/// `$body` with `$v` bound to the vector of the [`Column`] `$c` (whatever its element
/// type) and `$w` to its row's width: one walk over the columns for every element type.
macro_rules! on_column {
    ($c:expr, |$v:ident, $w:ident| $body:expr) => {
        match $c {
            Column::Real($v, $w) => $body,
            Column::Index($v) => {
                let $w = 1usize;
                $body
            }
            Column::Code($v) => {
                let $w = 1usize;
                $body
            }
        }
    };
}
use on_column;

/// [`on_column!`] for two columns of the same place in the list (so of the same type):
/// `$a` and `$b` their vectors, `$w` the first's width.
macro_rules! on_columns {
    ($a:expr, $b:expr, |$x:ident, $y:ident, $w:ident| $body:expr) => {
        match ($a, $b) {
            (Column::Real($x, $w), Column::Real($y, _)) => $body,
            (Column::Index($x), Column::Index($y)) => {
                let $w = 1usize;
                $body
            }
            (Column::Code($x), Column::Code($y)) => {
                let $w = 1usize;
                $body
            }
            _ => unreachable!("the same list of columns on both sides"),
        }
    };
}
use on_columns;

/// One column's storage for [`RowSink`]: its first element and its row's width.
struct RawColumn<T> {
    ptr: *mut T,
    width: usize,
}

impl<T: Copy> RawColumn<T> {
    fn new(v: &mut Vec<T>, width: usize, rows: usize) -> Self {
        v.clear();
        v.reserve_exact(rows * width);
        Self {
            ptr: v.as_mut_ptr(),
            width,
        }
    }

    /// # Safety
    /// `src` holds whole rows, and rows `row0..row0 + src.len() / width` lie within the
    /// reserved rows and are written by no one else.
    unsafe fn write(&self, row0: usize, src: &[T]) {
        // SAFETY: within the reservation (the caller's contract), and `src` cannot
        // overlap it (it is another vector's storage)
        unsafe {
            std::ptr::copy_nonoverlapping(src.as_ptr(), self.ptr.add(row0 * self.width), src.len())
        }
    }
}

/// The full-record columns of a run's result, reserved for every output sample, which the
/// recording threads ([`crate::recording`]) fill in place: each writes the rows of the
/// chunks it claimed, so that no copy of the whole record is left to make when they are
/// done (joining the chunks by copying took 3 ms of the paper run's 13 ms and 8 ms of
/// the UR5 raster's 40 on this project's machine).
///
/// The columns' lengths are set by [`RowSink::finish`], once every row up to it is
/// written; until then the result's full columns must not be touched (they are this
/// sink's; its states, `t`, `q`, `q̇` and the solver figures, are not).
pub(crate) struct RowSink {
    columns: Vec<RawAny>,
    rows: usize,
}

/// A [`RawColumn`] of a [`Column`]'s element type.
enum RawAny {
    Real(RawColumn<f64>),
    Index(RawColumn<usize>),
    Code(RawColumn<u8>),
}

/// `$body` with `$raw` bound to the [`RawColumn`] of `$r` and `$v` to the vector of the
/// [`Column`] `$c` at the same place of the list (so of the same element type).
macro_rules! on_raw {
    ($r:expr, $c:expr, |$raw:ident, $v:ident| $body:expr) => {
        match ($r, $c) {
            (RawAny::Real($raw), Column::Real($v, _)) => $body,
            (RawAny::Index($raw), Column::Index($v)) => $body,
            (RawAny::Code($raw), Column::Code($v)) => $body,
            _ => unreachable!("the sink's columns are its result's"),
        }
    };
}

// SAFETY: the sink is only raw storage; its users write disjoint rows (the chunks each
// thread claimed exclusively) and the result is read only after the threads are joined
unsafe impl Send for RowSink {}
unsafe impl Sync for RowSink {}

impl RowSink {
    /// Empties the full columns of `r` and reserves `rows` rows in each.
    pub(crate) fn new(r: &mut SimResult, rows: usize) -> Self {
        let columns = r
            .full_columns()
            .into_iter()
            .map(|c| match c {
                Column::Real(v, w) => RawAny::Real(RawColumn::new(v, w, rows)),
                Column::Index(v) => RawAny::Index(RawColumn::new(v, 1, rows)),
                Column::Code(v) => RawAny::Code(RawColumn::new(v, 1, rows)),
            })
            .collect();
        Self { columns, rows }
    }

    /// Writes the full record of `part` (`len` complete rows in every full column) at
    /// rows `row0..row0 + len`.
    ///
    /// # Safety
    /// No other thread writes these rows, and the result is not touched until
    /// [`Self::finish`].
    pub(crate) unsafe fn write(&self, row0: usize, part: &mut SimResult, len: usize) {
        assert!(row0 + len <= self.rows, "rows within the reservation");
        for (to, from) in self.columns.iter().zip(part.full_columns()) {
            on_raw!(to, from, |to, from| {
                assert_eq!(from.len(), len * to.width, "complete rows");
                // SAFETY: `len` rows at `row0` (checked against the reservation above),
                // complete (checked), the caller's exclusive rows
                unsafe { to.write(row0, from) }
            });
        }
    }

    /// Gives the full columns of `r` (the result the sink was made from) their first
    /// `rows` rows.
    ///
    /// # Safety
    /// `r` is the sink's result, its full columns untouched since [`Self::new`], and rows
    /// `0..rows` were written by [`Self::write`] and are complete.
    pub(crate) unsafe fn finish(self, r: &mut SimResult, rows: usize) {
        assert!(rows <= self.rows, "rows within the reservation");
        for (raw, c) in self.columns.iter().zip(r.full_columns()) {
            on_raw!(raw, c, |raw, v| {
                assert_eq!(v.as_mut_ptr(), raw.ptr, "the sink's result");
                // SAFETY: the caller's contract: initialised up to `rows` rows, within
                // the capacity reserved by `new`
                unsafe { v.set_len(rows * raw.width) }
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A result of `rows` samples whose every full-record entry is distinct (from `base`).
    fn filled(rows: usize, base: f64) -> SimResult {
        let mut r = SimResult::new(hfmc_core::robots::paper_arm(), 3);
        let mut x = base;
        let mut next = || {
            x += 1.0;
            x
        };
        for _ in 0..rows {
            for c in r.full_columns() {
                match c {
                    Column::Real(v, w) => (0..w).for_each(|_| v.push(next())),
                    Column::Index(v) => v.push(next() as usize),
                    Column::Code(v) => v.push(next() as u8),
                }
            }
        }
        r
    }

    /// Every full-record column of `r`, as numbers.
    fn columns(r: &mut SimResult) -> Vec<Vec<f64>> {
        r.full_columns()
            .into_iter()
            .map(|c| match c {
                Column::Real(v, _) => v.clone(),
                Column::Index(v) => v.iter().map(|&i| i as f64).collect(),
                Column::Code(v) => v.iter().map(|&b| f64::from(b)).collect(),
            })
            .collect()
    }

    #[test]
    fn row_sink_places_parts_written_from_threads_in_any_order() {
        let mut parts = [filled(3, 0.0), filled(2, 1000.0), filled(4, 2000.0)];
        // the same rows appended in order
        let mut expected = SimResult::new(hfmc_core::robots::paper_arm(), 3);
        for p in &parts {
            expected.append_full(p.clone());
        }
        let mut r = SimResult::new(hfmc_core::robots::paper_arm(), 3);
        let sink = RowSink::new(&mut r, 9);
        let [a, b, c] = &mut parts;
        std::thread::scope(|s| {
            let sink = &sink;
            // SAFETY: disjoint rows (5..9, 3..5, 0..3); `r` untouched until `finish`
            s.spawn(move || unsafe { sink.write(5, c, 4) });
            s.spawn(move || unsafe { sink.write(3, b, 2) });
            unsafe { sink.write(0, a, 3) };
        });
        // SAFETY: rows 0..9 written, `r` untouched
        unsafe { sink.finish(&mut r, 9) };
        assert_eq!(columns(&mut r), columns(&mut expected));
        // a shorter end keeps the first rows
        let mut r2 = SimResult::new(hfmc_core::robots::paper_arm(), 3);
        let sink = RowSink::new(&mut r2, 9);
        // SAFETY: rows 0..3, `r2` untouched
        unsafe {
            sink.write(0, &mut parts[0], 3);
            sink.finish(&mut r2, 3);
        }
        assert_eq!(columns(&mut r2), columns(&mut parts[0].clone()));
        assert_eq!(r2.tau.rows(), 3);
    }

    #[test]
    fn paging_in_the_storage_leaves_the_record_and_its_capacity_as_they_are() {
        let mut r = filled(5, 0.0);
        r.reserve(3000, true);
        let before = r.clone();
        let capacity = |r: &mut SimResult| {
            let mut c = vec![r.t.capacity(), r.q.data.capacity(), r.solver.capacity()];
            for col in r.full_columns() {
                on_column!(col, |v, _width| c.push(v.capacity()));
            }
            c
        };
        let caps = capacity(&mut r);
        assert!(caps.iter().all(|&c| c >= 3000));
        r.touch_storage(&AtomicBool::new(false));
        assert!(r == before);
        assert_eq!(capacity(&mut r), caps);
        // a set flag stops it before the first page; an unset one goes through
        let mut v: Vec<f64> = Vec::with_capacity(10_000);
        assert!(!touch_spare(&mut v, &AtomicBool::new(true)));
        assert!(touch_spare(&mut v, &AtomicBool::new(false)));
        assert!(v.is_empty() && v.capacity() == 10_000);
        // nothing to touch: done
        assert!(touch_spare(&mut Vec::<u8>::new(), &AtomicBool::new(false)));
    }

    #[test]
    #[should_panic(expected = "complete rows")]
    fn row_sink_refuses_a_ragged_part() {
        let mut part = filled(2, 0.0);
        part.tau.data.pop();
        let mut r = SimResult::new(hfmc_core::robots::paper_arm(), 3);
        let sink = RowSink::new(&mut r, 4);
        // SAFETY: rows 0..2 of a fresh sink
        unsafe { sink.write(0, &mut part, 2) };
    }
}
