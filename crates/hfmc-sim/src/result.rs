//! The record of a simulated run: every quantity of `docs/polish-sphere.md` §6 at every
//! output sample, and its MCAP log (`docs/mcap-log.md`).

use std::path::Path;

use hfmc_core::Model;
use hfmc_core::spatial::Se3;

use crate::error::Result;
use crate::log::{
    ContactSample, FramePose, LogSample, McapLogger, ReferenceSample, RunMetadata,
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
    /// Totals.
    pub stats: RunStats,
    /// The run's parameters, as strings (written into the log's `hfmc.run` record).
    pub metadata: Vec<(String, String)>,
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
            stats: RunStats::default(),
            metadata: Vec::new(),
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
        if !full {
            return;
        }
        for table in [
            &mut self.q_ref,
            &mut self.qd_ref,
            &mut self.qdd_ref,
            &mut self.tau,
            &mut self.tau_motion,
            &mut self.tau_force,
            &mut self.lam,
            &mut self.lam_ref,
            &mut self.force,
            &mut self.torque,
            &mut self.omega,
            &mut self.position,
            &mut self.e_u,
            &mut self.ed_u,
            &mut self.ref_position,
            &mut self.ref_rotation,
            &mut self.ref_twist,
        ] {
            table.data.reserve(rows * table.width);
        }
        for column in [&mut self.gap, &mut self.axis_angle, &mut self.cone_margin] {
            column.reserve(rows);
        }
        self.partition_index.reserve(rows);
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
    /// with every link's pose, the `hfmc.run` metadata).
    pub fn save_mcap(&self, path: impl AsRef<Path>) -> Result<()> {
        if self.tau.rows() != self.len() || self.solver.len() != self.len() {
            return Err(crate::Error::Log {
                path: path.as_ref().display().to_string(),
                reason: "the run recorded only its states (Recording::States): a log needs \
                         the full record"
                    .into(),
            });
        }
        let meta: RunMetadata = self.metadata.iter().cloned().collect();
        let mut logger = McapLogger::create(path.as_ref(), &meta)?;
        let mut data = hfmc_core::Data::new(&self.model);
        let plan = tf_plan(&self.model);
        let mut poses: Vec<FramePose> = Vec::with_capacity(plan.len());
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
            logger.log(&sample)?;
        }
        logger.finish()?;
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
