//! What the log records: the run's metadata and the borrowed arrays of one sample.

use crate::integrators::Stats;

#[allow(unused_imports)] // for the docs' links
use super::{METADATA_NAME, McapLogger};

/// The run's parameters, as `(key, value)` strings in insertion order (robot, constraint,
/// gains, tolerances, γ, crate version, …), written as the MCAP metadata record
/// [`METADATA_NAME`].
///
/// MCAP stores metadata as a string map: the record holds the keys sorted, not in
/// insertion order. Pushing a key twice replaces its value in place.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunMetadata {
    entries: Vec<(String, String)>,
}

impl RunMetadata {
    /// No entries.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets `key` to `value` (replacing an earlier value of `key`, keeping its place).
    pub fn push(&mut self, key: impl Into<String>, value: impl Into<String>) -> &mut Self {
        let (key, value) = (key.into(), value.into());
        match self.entries.iter_mut().find(|(k, _)| *k == key) {
            Some(entry) => entry.1 = value,
            None => self.entries.push((key, value)),
        }
        self
    }

    /// [`push`](Self::push) by value, for chaining.
    pub fn with(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.push(key, value);
        self
    }

    /// The value of `key`, if set.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.entries
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The entries in insertion order.
    pub fn entries(&self) -> &[(String, String)] {
        &self.entries
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// `true` if there is no entry.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

impl<K: Into<String>, V: Into<String>> FromIterator<(K, V)> for RunMetadata {
    fn from_iter<I: IntoIterator<Item = (K, V)>>(iter: I) -> Self {
        let mut meta = RunMetadata::new();
        for (k, v) in iter {
            meta.push(k, v);
        }
        meta
    }
}

// ---------------------------------------------------------------------------------------------
// One sample
// ---------------------------------------------------------------------------------------------

/// Everything recorded at one output sample (`docs/polish-sphere.md` §6). Borrows the
/// caller's arrays, so logging allocates nothing on the caller's side.
///
/// `n` joints, `m` constraint rows, `f = n − m`. The first logged sample fixes `n` (from
/// `q`) and `m` (from `contact.lambda`); every array of every sample must have its length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogSample<'a> {
    /// Simulated time (s), finite and ≥ 0: the messages' log and publish time in ns.
    pub t: f64,
    /// Joint positions (n).
    pub q: &'a [f64],
    /// Joint velocities (n).
    pub qd: &'a [f64],
    /// The reference (`/hfmc/reference`).
    pub reference: ReferenceSample<'a>,
    /// The torques (`/hfmc/torque`).
    pub torque: TorqueSample<'a>,
    /// The contact (`/hfmc/contact`).
    pub contact: ContactSample<'a>,
    /// The tracking (`/hfmc/tracking`).
    pub tracking: TrackingSample<'a>,
    /// The integrator (`/hfmc/solver`).
    pub solver: SolverSample,
    /// Every link's pose in its parent (`/tf`), e.g. from the robot's root frame down.
    pub frames: &'a [FramePose<'a>],
}

/// The reference at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceSample<'a> {
    /// Reference joint positions (n).
    pub q: &'a [f64],
    /// Reference joint velocities (n).
    pub qd: &'a [f64],
    /// Reference joint accelerations (n).
    pub qdd: &'a [f64],
    /// Reference end-effector position, world frame (m).
    pub position: [f64; 3],
    /// Reference end-effector orientation (world ← end-effector), row-major.
    pub rotation: [f64; 9],
    /// Reference end-effector twist (v, ω) in end-effector coordinates.
    pub twist: [f64; 6],
}

/// The joint torques at one sample: `total = motion + force`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueSample<'a> {
    /// τ (n).
    pub total: &'a [f64],
    /// τ_motion (n).
    pub motion: &'a [f64],
    /// τ_force (n).
    pub force: &'a [f64],
}

/// The contact at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSample<'a> {
    /// λ (m).
    pub lambda: &'a [f64],
    /// λ_d (m).
    pub lambda_ref: &'a [f64],
    /// Contact force ρ in the end-effector frame (N).
    pub force: [f64; 3],
    /// Contact torque l in the end-effector frame (N·m).
    pub torque: [f64; 3],
    /// Drift-off `|a − a0| − r` (m).
    pub gap: f64,
    /// Angle between z_E and the surface normal (rad).
    pub axis_angle: f64,
    /// Margin of λ in the wrench cone (≥ 0 inside).
    pub cone_margin: f64,
}

/// The tracking at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingSample<'a> {
    /// e_u (f).
    pub e_u: &'a [f64],
    /// ė_u (f).
    pub ed_u: &'a [f64],
    /// End-effector position a, world frame (m).
    pub position: [f64; 3],
    /// End-effector angular velocity ω in end-effector coordinates (rad/s).
    pub omega: [f64; 3],
}

/// The integrator at one sample; the counters run from the start of the run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolverSample {
    /// Size of the last accepted step (s), 0 before the first.
    pub step: f64,
    /// Order of the last accepted step, 0 before the first.
    pub order: u64,
    /// Right-hand-side evaluations so far.
    pub rhs_evals: u64,
    /// Rejected step attempts so far.
    pub rejected: u64,
}

impl From<&Stats> for SolverSample {
    fn from(s: &Stats) -> Self {
        Self {
            step: s.last_step,
            order: s.order as u64,
            rhs_evals: s.rhs_evals,
            rejected: s.rejected,
        }
    }
}

/// The pose of one frame in its parent frame, for `/tf`: a point `p` of `frame` is
/// `translation + R(rotation) · p` in `parent`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FramePose<'a> {
    /// The frame (Foxglove's `child_frame_id`).
    pub frame: &'a str,
    /// Its parent frame (`parent_frame_id`).
    pub parent: &'a str,
    /// Origin of `frame` in `parent` (m).
    pub translation: [f64; 3],
    /// Orientation of `frame` in `parent`, unit quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

impl<'a> FramePose<'a> {
    /// From the transform `parent ← frame` (`p_parent = rot · p_frame + trans`).
    pub fn from_se3(
        frame: &'a str,
        parent: &'a str,
        parent_from_frame: &hfmc_core::spatial::Se3,
    ) -> Self {
        let rot = nalgebra::Rotation3::from_matrix_unchecked(parent_from_frame.rot);
        let quat = nalgebra::UnitQuaternion::from_rotation_matrix(&rot);
        let t = &parent_from_frame.trans;
        Self {
            frame,
            parent,
            translation: [t.x, t.y, t.z],
            rotation: [quat.i, quat.j, quat.k, quat.w],
        }
    }
}

/// What a run with a plant records beyond [`LogSample`] at one output sample
/// ([`McapLogger::log_with_plant`], logs created with [`super::LogOptions::plant`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSample<'a> {
    /// 1 in contact, 0 in flight (`/hfmc/contact` `state`).
    pub contact_state: u8,
    /// The force law's mode ([`hfmc_core::control::ForceMode::code`]: 0 the hybrid law,
    /// 1 the approach mode; `/hfmc/contact` `force_mode`).
    pub force_mode: u8,
    /// What the F/T sensor reported, tool frame (force, torque; `/hfmc/contact`
    /// `measured_wrench`).
    pub measured_wrench: [f64; 6],
    /// The motor torques acting on the plant (n; `/hfmc/torque` `applied`).
    pub tau_applied: &'a [f64],
    /// The tangential (friction) force of the contact on the tool, tool frame
    /// (`/hfmc/contact` `friction`).
    pub friction: [f64; 3],
}

/// What happened at a [`LogEvent`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LogEventKind {
    /// The tool left the surface (`"lift_off"`).
    LiftOff {
        /// Normal rate just before (m/s).
        normal_rate_before: f64,
        /// Normal rate just after (m/s).
        normal_rate_after: f64,
    },
    /// The tool hit the surface (`"touch_down"`).
    TouchDown {
        /// Normal rate just before: the impact speed (m/s).
        normal_rate_before: f64,
        /// Normal rate after the impact map (m/s).
        normal_rate_after: f64,
    },
    /// The force law changed mode (`"mode"`).
    Mode {
        /// The mode before (written by its [`ForceMode::name`](hfmc_core::control::ForceMode::name)).
        from: hfmc_core::control::ForceMode,
        /// The mode after.
        to: hfmc_core::control::ForceMode,
    },
}

/// One message of `/hfmc/events` ([`McapLogger::log_event`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogEvent {
    /// Its time (s), finite and ≥ 0: the message's log and publish time in ns.
    pub t: f64,
    /// What happened.
    pub kind: LogEventKind,
}

impl From<&crate::plant::PlantEvent> for LogEvent {
    fn from(e: &crate::plant::PlantEvent) -> Self {
        let (normal_rate_before, normal_rate_after) = (e.normal_rate_before, e.normal_rate_after);
        let kind = match e.kind {
            crate::plant::EventKind::LiftOff => LogEventKind::LiftOff {
                normal_rate_before,
                normal_rate_after,
            },
            crate::plant::EventKind::TouchDown => LogEventKind::TouchDown {
                normal_rate_before,
                normal_rate_after,
            },
        };
        Self { t: e.t, kind }
    }
}
