//! The simulation log: one [MCAP](https://mcap.dev) file per run (`docs/mcap-log.md`).
//!
//! [`McapLogger`] writes, per output sample, one JSON message (`message_encoding = "json"`)
//! on each of seven channels, every channel with a JSON Schema (`schema encoding =
//! "jsonschema"`, draft 2020-12):
//!
//! | topic | schema name | fields |
//! |---|---|---|
//! | `/hfmc/state` | `hfmc.State` | `t`, `q` (n), `qd` (n) |
//! | `/hfmc/reference` | `hfmc.Reference` | `t`, `q`, `qd`, `qdd` (n), `position` (3), `rotation` (9, row-major), `twist` (6) |
//! | `/hfmc/torque` | `hfmc.Torque` | `t`, `total`, `motion`, `force` (n) |
//! | `/hfmc/contact` | `hfmc.Contact` | `t`, `lambda`, `lambda_ref` (m), `force` (3), `torque` (3), `gap`, `axis_angle`, `cone_margin` |
//! | `/hfmc/tracking` | `hfmc.Tracking` | `t`, `e_u`, `ed_u` (f), `position` (3), `omega` (3) |
//! | `/hfmc/solver` | `hfmc.Solver` | `t`, `step`, `order`, `rhs_evals`, `rejected` |
//! | `/tf` | `foxglove.FrameTransforms` | every frame's pose in its parent, as Foxglove defines it |
//!
//! The fields of each message are written in exactly the order above. Every message of a
//! sample has `log_time = publish_time = round(t·10⁹)` ns and `sequence` = the sample's index
//! (0, 1, …). The run's parameters go into the metadata record [`METADATA_NAME`]
//! (`hfmc.run`), written before any message.
//!
//! # Numbers
//!
//! Floats are written in Rust's shortest round-trip form (`0.1`, `-2.5`, `1e-7`), so a
//! reader gets back exactly the `f64` that was logged; integers as integers. JSON has no
//! NaN or infinity, and a simulation should never produce one: [`McapLogger::log`] refuses a
//! sample holding a non-finite number with [`Error::LogNonFinite`], which names the topic and
//! the field (e.g. `q[3]`, `transforms[2].rotation.w`). A refused sample writes nothing, on
//! no channel: samples are all or nothing.
//!
//! # A run that stops part way
//!
//! * [`McapLogger::finish`] writes the summary section (schemas, channels, statistics,
//!   chunk and metadata indexes) and the footer. If the logger is dropped without it (an
//!   error path, a panic unwinding), `Drop` finishes the file the same way, ignoring errors.
//! * If the process dies (killed, aborted), the file has no summary or footer. Messages are
//!   written in small uncompressed chunks — by default one chunk per sample, closed and
//!   flushed to the OS after each sample ([`LogOptions::samples_per_chunk`]) — so a
//!   streaming reader gets every sample completed before the kill, then an error:
//!   - Rust, `mcap` crate: [`mcap::MessageStream::new`] (default options; add
//!     [`mcap::read::Options::ValidateChunkCrcs`] to check CRCs) yields every complete
//!     message, then `Err(McapError::UnexpectedEof)`. It streams the records of an
//!     uncompressed chunk as it reads them, so it may also yield the first messages of
//!     the chunk that was cut. (With [`mcap::read::Options::IgnoreEndMagic`] a cut that
//!     falls on a record boundary ends the stream without an error.)
//!   - Python, `mcap` package: `mcap.reader.NonSeekingReader(f, validate_crcs=True)
//!     .iter_messages(log_time_order=False)` (or `make_reader` on a non-seekable stream)
//!     yields the messages of every complete chunk — whole samples — then raises
//!     `McapError` (`EndOfFile`; `RecordLengthLimitExceeded` for a chunk whose header
//!     still holds the writer's placeholder lengths) or `struct.error` (a cut inside a
//!     record's opcode and length). The seeking reader that `make_reader` returns for a
//!     regular file reads the footer first and cannot open a cut file at all, and
//!     `log_time_order=True` (the default) sorts all messages before yielding any, so it
//!     yields none of them either.
//!
//! The chunks carry CRCs (chunk data and data section), which both readers check.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{McapError, WriteOptions, Writer};

use crate::error::{Error, Result};
use crate::integrators::Stats;

/// Topic of the joint state.
pub const TOPIC_STATE: &str = "/hfmc/state";
/// Topic of the reference.
pub const TOPIC_REFERENCE: &str = "/hfmc/reference";
/// Topic of the joint torques.
pub const TOPIC_TORQUE: &str = "/hfmc/torque";
/// Topic of the contact (constraint forces, drift-off, cone margin).
pub const TOPIC_CONTACT: &str = "/hfmc/contact";
/// Topic of the tracking errors.
pub const TOPIC_TRACKING: &str = "/hfmc/tracking";
/// Topic of the integrator's counters.
pub const TOPIC_SOLVER: &str = "/hfmc/solver";
/// Topic of the frame poses (Foxglove's transform tree).
pub const TOPIC_TF: &str = "/tf";

/// Name of the metadata record holding the run's parameters.
pub const METADATA_NAME: &str = "hfmc.run";
/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Every channel of the log, in the order they are registered and written per sample:
/// `(topic, schema name, JSON Schema text)`.
pub const CHANNELS: [(&str, &str, &str); 7] = [
    (TOPIC_STATE, "hfmc.State", SCHEMA_STATE),
    (TOPIC_REFERENCE, "hfmc.Reference", SCHEMA_REFERENCE),
    (TOPIC_TORQUE, "hfmc.Torque", SCHEMA_TORQUE),
    (TOPIC_CONTACT, "hfmc.Contact", SCHEMA_CONTACT),
    (TOPIC_TRACKING, "hfmc.Tracking", SCHEMA_TRACKING),
    (TOPIC_SOLVER, "hfmc.Solver", SCHEMA_SOLVER),
    (
        TOPIC_TF,
        "foxglove.FrameTransforms",
        SCHEMA_FRAME_TRANSFORMS,
    ),
];

// ---------------------------------------------------------------------------------------------
// Schemas
// ---------------------------------------------------------------------------------------------

/// JSON Schema of `hfmc.State`.
pub const SCHEMA_STATE: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.State",
  "description": "Joint state at one output sample (n joint coordinates).",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "q": { "type": "array", "items": { "type": "number" }, "description": "Joint positions q [n] (rad for revolute, m for prismatic joints)" },
    "qd": { "type": "array", "items": { "type": "number" }, "description": "Joint velocities dq/dt [n]" }
  },
  "required": ["t", "q", "qd"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Reference`.
pub const SCHEMA_REFERENCE: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Reference",
  "description": "The reference motion at one output sample.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "q": { "type": "array", "items": { "type": "number" }, "description": "Reference joint positions [n]" },
    "qd": { "type": "array", "items": { "type": "number" }, "description": "Reference joint velocities [n]" },
    "qdd": { "type": "array", "items": { "type": "number" }, "description": "Reference joint accelerations [n]" },
    "position": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "Reference end-effector position in the world frame (m)" },
    "rotation": { "type": "array", "items": { "type": "number" }, "minItems": 9, "maxItems": 9, "description": "Reference end-effector orientation, world from end-effector, 3x3 rotation matrix row-major" },
    "twist": { "type": "array", "items": { "type": "number" }, "minItems": 6, "maxItems": 6, "description": "Reference end-effector twist (v, omega) in end-effector coordinates (m/s, rad/s)" }
  },
  "required": ["t", "q", "qd", "qdd", "position", "rotation", "twist"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Torque`.
pub const SCHEMA_TORQUE: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Torque",
  "description": "Joint torques of the hybrid controller at one output sample: total = motion + force.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "total": { "type": "array", "items": { "type": "number" }, "description": "Applied joint torques tau [n] (N m or N)" },
    "motion": { "type": "array", "items": { "type": "number" }, "description": "Motion part tau_motion [n]" },
    "force": { "type": "array", "items": { "type": "number" }, "description": "Force part tau_force [n]" }
  },
  "required": ["t", "total", "motion", "force"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Contact`.
pub const SCHEMA_CONTACT: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Contact",
  "description": "The contact at one output sample (m constraint rows).",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "lambda": { "type": "array", "items": { "type": "number" }, "description": "Constraint forces lambda [m]" },
    "lambda_ref": { "type": "array", "items": { "type": "number" }, "description": "Desired constraint forces lambda_d [m]" },
    "force": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "Contact force rho in the end-effector frame (N)" },
    "torque": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "Contact torque l in the end-effector frame (N m)" },
    "gap": { "type": "number", "description": "Drift-off |a - a0| - r (m)" },
    "axis_angle": { "type": "number", "description": "Angle between the end-effector z axis and the surface normal (rad)" },
    "cone_margin": { "type": "number", "description": "Margin of lambda in the contact's wrench cone (>= 0 inside)" }
  },
  "required": ["t", "lambda", "lambda_ref", "force", "torque", "gap", "axis_angle", "cone_margin"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Tracking`.
pub const SCHEMA_TRACKING: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Tracking",
  "description": "Tracking of the motion at one output sample (f = n - m motion coordinates).",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "e_u": { "type": "array", "items": { "type": "number" }, "description": "Motion tracking error e_u [f]" },
    "ed_u": { "type": "array", "items": { "type": "number" }, "description": "Its time derivative [f]" },
    "position": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "End-effector position a in the world frame (m)" },
    "omega": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "End-effector angular velocity in end-effector coordinates (rad/s)" }
  },
  "required": ["t", "e_u", "ed_u", "position", "omega"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Solver`.
pub const SCHEMA_SOLVER: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Solver",
  "description": "The integrator's state at one output sample; counters run from the start of the run.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "step": { "type": "number", "minimum": 0, "description": "Size of the last accepted step (s), 0 before the first" },
    "order": { "type": "integer", "minimum": 0, "description": "Order of the last accepted step, 0 before the first" },
    "rhs_evals": { "type": "integer", "minimum": 0, "description": "Right-hand-side evaluations so far" },
    "rejected": { "type": "integer", "minimum": 0, "description": "Rejected step attempts so far" }
  },
  "required": ["t", "step", "order", "rhs_evals", "rejected"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `foxglove.FrameTransforms`, following Foxglove's published schema: each
/// transform gives the child frame's pose in its parent frame (a point `p` of the child
/// maps to `translation + rotation · p` in the parent).
pub const SCHEMA_FRAME_TRANSFORMS: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "foxglove.FrameTransforms",
  "description": "An array of FrameTransform messages",
  "type": "object",
  "properties": {
    "transforms": {
      "type": "array",
      "description": "Array of transforms",
      "items": {
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space: the pose of the child frame in the parent frame",
        "type": "object",
        "properties": {
          "timestamp": {
            "title": "time",
            "description": "Timestamp of transform",
            "type": "object",
            "properties": {
              "sec": { "type": "integer", "minimum": 0 },
              "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
            },
            "required": ["sec", "nsec"]
          },
          "parent_frame_id": { "type": "string", "description": "Name of the parent frame" },
          "child_frame_id": { "type": "string", "description": "Name of the child frame" },
          "translation": {
            "title": "foxglove.Vector3",
            "description": "Position of the child frame's origin in the parent frame (m)",
            "type": "object",
            "properties": {
              "x": { "type": "number", "description": "x coordinate length" },
              "y": { "type": "number", "description": "y coordinate length" },
              "z": { "type": "number", "description": "z coordinate length" }
            },
            "required": ["x", "y", "z"]
          },
          "rotation": {
            "title": "foxglove.Quaternion",
            "description": "Orientation of the child frame in the parent frame (unit quaternion)",
            "type": "object",
            "properties": {
              "x": { "type": "number", "description": "x value" },
              "y": { "type": "number", "description": "y value" },
              "z": { "type": "number", "description": "z value" },
              "w": { "type": "number", "description": "w value" }
            },
            "required": ["x", "y", "z", "w"]
          }
        },
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]
      }
    }
  },
  "required": ["transforms"]
}
"#;

// ---------------------------------------------------------------------------------------------
// Run metadata
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// The logger
// ---------------------------------------------------------------------------------------------

/// Options of [`McapLogger::create_with_options`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct LogOptions {
    /// Samples per MCAP chunk (≥ 1; 0 counts as 1). After that many samples the chunk is
    /// closed and the file flushed to the OS, so a killed run loses at most that many
    /// samples. Default 1.
    pub samples_per_chunk: u32,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            samples_per_chunk: 1,
        }
    }
}

impl LogOptions {
    /// Sets [`samples_per_chunk`](Self::samples_per_chunk).
    pub fn samples_per_chunk(mut self, samples: u32) -> Self {
        self.samples_per_chunk = samples;
        self
    }
}

#[derive(Clone, Copy, Debug)]
struct Dims {
    n: usize,
    m: usize,
}

/// Writes a run's log (see the [module docs](self)).
pub struct McapLogger {
    writer: Option<Writer<BufWriter<File>>>,
    path: PathBuf,
    channel_ids: [u16; 7],
    bufs: [Vec<u8>; 7],
    samples: u64,
    samples_in_chunk: u32,
    samples_per_chunk: u32,
    dims: Option<Dims>,
}

impl fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapLogger")
            .field("path", &self.path)
            .field("samples", &self.samples)
            .field("open", &self.writer.is_some())
            .finish_non_exhaustive()
    }
}

impl McapLogger {
    /// Creates (or truncates) the file at `path`, writes the header, the metadata record
    /// [`METADATA_NAME`] and the seven schemas and channels, with [`LogOptions::default`].
    pub fn create(path: impl AsRef<Path>, meta: &RunMetadata) -> Result<Self> {
        Self::create_with_options(path, meta, LogOptions::default())
    }

    /// [`create`](Self::create) with options.
    pub fn create_with_options(
        path: impl AsRef<Path>,
        meta: &RunMetadata,
        options: LogOptions,
    ) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|e| log_error(&path, e))?;
        let opts = WriteOptions::new()
            .compression(None)
            .use_chunks(true)
            // Chunks are closed by `log` every `samples_per_chunk` samples, never by size.
            .chunk_size(None)
            .library(format!(
                "hfmc-sim/{} {}",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ));
        let mut writer =
            Writer::with_options(BufWriter::new(file), opts).map_err(|e| mcap_error(&path, e))?;

        let metadata = Metadata {
            name: METADATA_NAME.to_string(),
            metadata: meta
                .entries()
                .iter()
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        };
        writer
            .write_metadata(&metadata)
            .map_err(|e| mcap_error(&path, e))?;

        let mut channel_ids = [0u16; 7];
        let no_metadata = BTreeMap::new();
        for (id, (topic, schema_name, schema)) in channel_ids.iter_mut().zip(CHANNELS) {
            let schema_id = writer
                .add_schema(schema_name, SCHEMA_ENCODING, schema.as_bytes())
                .map_err(|e| mcap_error(&path, e))?;
            *id = writer
                .add_channel(schema_id, topic, MESSAGE_ENCODING, &no_metadata)
                .map_err(|e| mcap_error(&path, e))?;
        }
        // Close the chunk holding schemas and channels, so that even a run killed before its
        // first sample leaves them readable.
        writer.flush().map_err(|e| mcap_error(&path, e))?;

        Ok(Self {
            writer: Some(writer),
            path,
            channel_ids,
            bufs: Default::default(),
            samples: 0,
            samples_in_chunk: 0,
            samples_per_chunk: options.samples_per_chunk.max(1),
            dims: None,
        })
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Samples logged so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Writes one message per channel for `sample`, all with `log_time = publish_time =
    /// round(t·10⁹)` ns.
    ///
    /// Errors, before anything of the sample is written: [`Error::LogTime`] (t negative,
    /// non-finite or past `u64` ns), [`Error::LogShape`] (an array of the wrong length),
    /// [`Error::LogNonFinite`] (a NaN or infinity). [`Error::Log`] if writing failed; the
    /// file then holds the samples before.
    pub fn log(&mut self, sample: &LogSample<'_>) -> Result<()> {
        if self.writer.is_none() {
            return Err(Error::Log {
                path: self.path.display().to_string(),
                reason: "the logger was already finished".into(),
            });
        }
        let t = sample.t;
        let ns = t * 1e9;
        if !(t >= 0.0 && ns.round() < u64::MAX as f64) {
            return Err(Error::LogTime { t });
        }
        let time_ns = ns.round() as u64;
        let dims = match self.dims {
            Some(d) => d,
            None => Dims {
                n: sample.q.len(),
                m: sample.contact.lambda.len(),
            },
        };
        check_shapes(sample, dims)?;
        self.serialize(sample, time_ns)?;
        self.dims = Some(dims);

        let sequence = self.samples as u32;
        let writer = self.writer.as_mut().expect("checked above");
        for (buf, &channel_id) in self.bufs.iter().zip(&self.channel_ids) {
            let header = MessageHeader {
                channel_id,
                sequence,
                log_time: time_ns,
                publish_time: time_ns,
            };
            writer
                .write_to_known_channel(&header, buf)
                .map_err(|e| mcap_error(&self.path, e))?;
        }
        self.samples += 1;
        self.samples_in_chunk += 1;
        if self.samples_in_chunk >= self.samples_per_chunk {
            self.samples_in_chunk = 0;
            writer.flush().map_err(|e| mcap_error(&self.path, e))?;
        }
        Ok(())
    }

    /// Closes the current chunk and flushes the file to the OS.
    pub fn flush(&mut self) -> Result<()> {
        if let Some(w) = self.writer.as_mut() {
            self.samples_in_chunk = 0;
            w.flush().map_err(|e| mcap_error(&self.path, e))?;
        }
        Ok(())
    }

    /// Writes the summary section and footer and closes the file.
    pub fn finish(mut self) -> Result<()> {
        match self.writer.take() {
            Some(w) => finish_writer(w, &self.path),
            None => Ok(()),
        }
    }

    /// Serializes the seven messages of `s` into `self.bufs` (all or error).
    fn serialize(&mut self, s: &LogSample<'_>, time_ns: u64) -> Result<()> {
        let t = s.t;
        let [state, reference, torque, contact, tracking, solver, tf] = &mut self.bufs;

        let mut j = Json::new(state, TOPIC_STATE);
        j.open_with_t(t)?;
        j.array("q", s.q)?;
        j.array("qd", s.qd)?;
        j.close();

        let r = &s.reference;
        let mut j = Json::new(reference, TOPIC_REFERENCE);
        j.open_with_t(t)?;
        j.array("q", r.q)?;
        j.array("qd", r.qd)?;
        j.array("qdd", r.qdd)?;
        j.array("position", &r.position)?;
        j.array("rotation", &r.rotation)?;
        j.array("twist", &r.twist)?;
        j.close();

        let tq = &s.torque;
        let mut j = Json::new(torque, TOPIC_TORQUE);
        j.open_with_t(t)?;
        j.array("total", tq.total)?;
        j.array("motion", tq.motion)?;
        j.array("force", tq.force)?;
        j.close();

        let c = &s.contact;
        let mut j = Json::new(contact, TOPIC_CONTACT);
        j.open_with_t(t)?;
        j.array("lambda", c.lambda)?;
        j.array("lambda_ref", c.lambda_ref)?;
        j.array("force", &c.force)?;
        j.array("torque", &c.torque)?;
        j.number("gap", c.gap)?;
        j.number("axis_angle", c.axis_angle)?;
        j.number("cone_margin", c.cone_margin)?;
        j.close();

        let tr = &s.tracking;
        let mut j = Json::new(tracking, TOPIC_TRACKING);
        j.open_with_t(t)?;
        j.array("e_u", tr.e_u)?;
        j.array("ed_u", tr.ed_u)?;
        j.array("position", &tr.position)?;
        j.array("omega", &tr.omega)?;
        j.close();

        let sv = &s.solver;
        let mut j = Json::new(solver, TOPIC_SOLVER);
        j.open_with_t(t)?;
        j.number("step", sv.step)?;
        j.integer("order", sv.order);
        j.integer("rhs_evals", sv.rhs_evals);
        j.integer("rejected", sv.rejected);
        j.close();

        write_frame_transforms(tf, s.frames, time_ns)?;
        Ok(())
    }
}

impl Drop for McapLogger {
    /// Finishes the file (summary and footer) if [`finish`](McapLogger::finish) was not
    /// called; errors are ignored.
    fn drop(&mut self) {
        if let Some(w) = self.writer.take() {
            let _ = finish_writer(w, &self.path);
        }
    }
}

fn finish_writer(mut w: Writer<BufWriter<File>>, path: &Path) -> Result<()> {
    w.finish().map_err(|e| mcap_error(path, e))?;
    let buffered = w.into_inner();
    buffered
        .into_inner()
        .map_err(|e| log_error(path, e.into_error()))?;
    Ok(())
}

fn log_error(path: &Path, e: std::io::Error) -> Error {
    Error::Log {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn mcap_error(path: &Path, e: McapError) -> Error {
    let reason = match &e {
        McapError::Io(io) => format!("{e}: {io}"),
        _ => e.to_string(),
    };
    Error::Log {
        path: path.display().to_string(),
        reason,
    }
}

fn check_len(topic: &'static str, field: &'static str, got: &[f64], expected: usize) -> Result<()> {
    if got.len() == expected {
        Ok(())
    } else {
        Err(Error::LogShape {
            topic,
            field,
            expected,
            got: got.len(),
        })
    }
}

fn check_shapes(s: &LogSample<'_>, Dims { n, m }: Dims) -> Result<()> {
    check_len(TOPIC_STATE, "q", s.q, n)?;
    check_len(TOPIC_STATE, "qd", s.qd, n)?;
    check_len(TOPIC_REFERENCE, "q", s.reference.q, n)?;
    check_len(TOPIC_REFERENCE, "qd", s.reference.qd, n)?;
    check_len(TOPIC_REFERENCE, "qdd", s.reference.qdd, n)?;
    check_len(TOPIC_TORQUE, "total", s.torque.total, n)?;
    check_len(TOPIC_TORQUE, "motion", s.torque.motion, n)?;
    check_len(TOPIC_TORQUE, "force", s.torque.force, n)?;
    check_len(TOPIC_CONTACT, "lambda", s.contact.lambda, m)?;
    check_len(TOPIC_CONTACT, "lambda_ref", s.contact.lambda_ref, m)?;
    // f = n − m; with m > n no length fits.
    let f = n.checked_sub(m).ok_or(Error::LogShape {
        topic: TOPIC_CONTACT,
        field: "lambda",
        expected: n,
        got: m,
    })?;
    check_len(TOPIC_TRACKING, "e_u", s.tracking.e_u, f)?;
    check_len(TOPIC_TRACKING, "ed_u", s.tracking.ed_u, f)?;
    Ok(())
}

/// A tiny JSON object writer into a reused buffer. Numbers in Rust's shortest round-trip
/// form; a non-finite number is an error naming the field.
struct Json<'b> {
    buf: &'b mut Vec<u8>,
    topic: &'static str,
    first: bool,
}

impl<'b> Json<'b> {
    fn new(buf: &'b mut Vec<u8>, topic: &'static str) -> Self {
        buf.clear();
        Self {
            buf,
            topic,
            first: true,
        }
    }

    fn open_with_t(&mut self, t: f64) -> Result<()> {
        self.buf.push(b'{');
        self.number("t", t)
    }

    fn close(&mut self) {
        self.buf.push(b'}');
    }

    fn key(&mut self, key: &str) {
        if !self.first {
            self.buf.push(b',');
        }
        self.first = false;
        self.buf.push(b'"');
        self.buf.extend_from_slice(key.as_bytes());
        self.buf.extend_from_slice(b"\":");
    }

    fn number(&mut self, key: &'static str, x: f64) -> Result<()> {
        self.key(key);
        write_f64(self.buf, x).map_err(|()| Error::LogNonFinite {
            topic: self.topic,
            field: key.to_string(),
            value: x,
        })
    }

    fn integer(&mut self, key: &'static str, x: u64) {
        self.key(key);
        write_u64(self.buf, x);
    }

    fn array(&mut self, key: &'static str, xs: &[f64]) -> Result<()> {
        self.key(key);
        self.buf.push(b'[');
        for (i, &x) in xs.iter().enumerate() {
            if i > 0 {
                self.buf.push(b',');
            }
            write_f64(self.buf, x).map_err(|()| Error::LogNonFinite {
                topic: self.topic,
                field: format!("{key}[{i}]"),
                value: x,
            })?;
        }
        self.buf.push(b']');
        Ok(())
    }
}

/// Appends `x` in Rust's shortest round-trip form, which is valid JSON for finite numbers
/// (`1.0`, `-0.5`, `1e-7`, `1.5e300`).
fn write_f64(buf: &mut Vec<u8>, x: f64) -> std::result::Result<(), ()> {
    if !x.is_finite() {
        return Err(());
    }
    // Writing to a Vec cannot fail.
    let _ = write!(buf, "{x:?}");
    Ok(())
}

fn write_u64(buf: &mut Vec<u8>, x: u64) {
    let _ = write!(buf, "{x}");
}

/// Appends `s` as a JSON string literal.
fn write_json_string(buf: &mut Vec<u8>, s: &str) {
    buf.push(b'"');
    for &b in s.as_bytes() {
        match b {
            b'"' => buf.extend_from_slice(b"\\\""),
            b'\\' => buf.extend_from_slice(b"\\\\"),
            b'\n' => buf.extend_from_slice(b"\\n"),
            b'\r' => buf.extend_from_slice(b"\\r"),
            b'\t' => buf.extend_from_slice(b"\\t"),
            0..=0x1f => {
                let _ = write!(buf, "\\u{b:04x}");
            }
            _ => buf.push(b),
        }
    }
    buf.push(b'"');
}

fn write_frame_transforms(buf: &mut Vec<u8>, frames: &[FramePose<'_>], time_ns: u64) -> Result<()> {
    const XYZW: [&str; 4] = ["x", "y", "z", "w"];
    buf.clear();
    let (sec, nsec) = (time_ns / 1_000_000_000, time_ns % 1_000_000_000);
    buf.extend_from_slice(b"{\"transforms\":[");
    for (i, f) in frames.iter().enumerate() {
        if i > 0 {
            buf.push(b',');
        }
        buf.extend_from_slice(b"{\"timestamp\":{\"sec\":");
        write_u64(buf, sec);
        buf.extend_from_slice(b",\"nsec\":");
        write_u64(buf, nsec);
        buf.extend_from_slice(b"},\"parent_frame_id\":");
        write_json_string(buf, f.parent);
        buf.extend_from_slice(b",\"child_frame_id\":");
        write_json_string(buf, f.frame);
        for (name, values) in [
            ("translation", &f.translation[..]),
            ("rotation", &f.rotation[..]),
        ] {
            buf.extend_from_slice(b",\"");
            buf.extend_from_slice(name.as_bytes());
            buf.extend_from_slice(b"\":{");
            for (k, &x) in values.iter().enumerate() {
                if k > 0 {
                    buf.push(b',');
                }
                buf.push(b'"');
                buf.extend_from_slice(XYZW[k].as_bytes());
                buf.extend_from_slice(b"\":");
                write_f64(buf, x).map_err(|()| Error::LogNonFinite {
                    topic: TOPIC_TF,
                    field: format!("transforms[{i}].{name}.{}", XYZW[k]),
                    value: x,
                })?;
            }
            buf.push(b'}');
        }
        buf.push(b'}');
    }
    buf.extend_from_slice(b"]}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(x: f64) -> String {
        let mut b = Vec::new();
        write_f64(&mut b, x).unwrap();
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn numbers_are_json() {
        assert_eq!(fmt(1.0), "1.0");
        assert_eq!(fmt(-0.5), "-0.5");
        assert_eq!(fmt(1e-7), "1e-7");
        assert_eq!(fmt(1e300), "1e300");
        assert_eq!(fmt(0.1), "0.1");
        assert!(write_f64(&mut Vec::new(), f64::NAN).is_err());
        assert!(write_f64(&mut Vec::new(), f64::INFINITY).is_err());
    }

    #[test]
    fn strings_are_escaped() {
        let mut b = Vec::new();
        write_json_string(&mut b, "a\"b\\c\n\u{1}é");
        assert_eq!(String::from_utf8(b).unwrap(), "\"a\\\"b\\\\c\\n\\u0001é\"");
    }
}
