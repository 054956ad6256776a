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
//! # A run with a plant
//!
//! A log created with [`LogOptions::plant`] holds what the plant records too: its samples
//! are written with [`McapLogger::log_with_plant`], and
//!
//! * `/hfmc/torque` (schema [`SCHEMA_TORQUE_PLANT`]) gains `applied` (n): the motor torques
//!   acting on the plant;
//! * `/hfmc/contact` (schema [`SCHEMA_CONTACT_PLANT`]) gains `state` (1 contact, 0 flight),
//!   `force_mode` (0 the hybrid law, 1 approach), `measured_wrench` (6) and `friction` (3),
//!   after the fields above; its `cone_margin` is `null` in flight;
//! * an eighth channel `/hfmc/events` (`hfmc.Event`, [`SCHEMA_EVENT`]) gets one message per
//!   event ([`McapLogger::log_event`]) at the event's own time: `t`, `kind`
//!   (`"lift_off"`, `"touch_down"`: then `normal_rate_before`, `normal_rate_after`;
//!   `"mode"`: then `from`, `to`, each `"contact"` or `"approach"`), `sequence` the event's
//!   index.
//!
//! A log without the option is exactly the seven channels above.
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
//! # Compression and chunks
//!
//! Messages go into MCAP chunks, compressed with zstd by default
//! ([`LogOptions::compression`]: [`LogCompression::Zstd`], [`LogCompression::Lz4`] or
//! [`LogCompression::None`]). A chunk is closed at a sample boundary, after the sample that
//! brings it to [`LogOptions::chunk_bytes`] (default [`DEFAULT_CHUNK_BYTES`], 1 MiB) of
//! messages or to [`LogOptions::samples_per_chunk`] samples (default no limit), so every
//! chunk holds whole samples. zstd shrinks a simulation's log about 4–5 times (a 10 s UR5
//! raster at `output_dt` = 1 ms with its meshes: 69.8 MB uncompressed, 14.6 MB in zstd,
//! 24.7 MB in lz4; `tests/log_size.rs`).
//!
//! # A run that stops part way
//!
//! * [`McapLogger::finish`] writes the summary section (schemas, channels, statistics,
//!   chunk and metadata indexes) and the footer. If the logger is dropped without it (an
//!   error path, a panic unwinding), `Drop` finishes the file the same way, ignoring errors.
//! * If the process dies (killed, aborted), the file has no summary or footer. Every closed
//!   chunk was flushed to the OS when it was closed, so a streaming reader gets every sample
//!   of every complete chunk, then an error; the samples of the open chunk are lost (with
//!   [`LogOptions::samples_per_chunk`] = 1 a chunk is closed after every sample and a
//!   killed run loses none):
//!   - Rust, `mcap` crate: [`mcap::MessageStream::new`] (default options; add
//!     [`mcap::read::Options::ValidateChunkCrcs`] to check CRCs) yields every complete
//!     message, then `Err(McapError::UnexpectedEof)`. A compressed chunk is decompressed
//!     whole, so it yields whole chunks; it streams the records of an uncompressed chunk
//!     as it reads them, so there it may also yield the first messages of the chunk that
//!     was cut. (With [`mcap::read::Options::IgnoreEndMagic`] a cut that falls on a record
//!     boundary ends the stream without an error.)
//!   - Python, `mcap` package: `mcap.reader.NonSeekingReader(f, validate_crcs=True)
//!     .iter_messages(log_time_order=False)` (or `make_reader` on a non-seekable stream)
//!     yields the messages of every complete chunk — whole samples — then raises
//!     `McapError` (`EndOfFile`; `RecordLengthLimitExceeded` for a chunk whose header
//!     still holds the writer's placeholder lengths) or `struct.error` (a cut inside a
//!     record's opcode and length). The seeking reader that `make_reader` returns for a
//!     regular file reads the footer first and cannot open a cut file at all, and
//!     `log_time_order=True` (the default) sorts all messages before yielding any, so it
//!     yields none of them either. Reading zstd chunks needs the `zstandard` package, lz4
//!     chunks `lz4` (both dependencies of the `hfmc` wheel).
//!
//! The chunks carry CRCs (of the uncompressed chunk data, and of the data section), which
//! both readers check.
//!
//! # Layout
//!
//! `schemas` holds the JSON Schema texts, `records` the metadata and the borrowed sample
//! types, `json` the encoding of each message into reused buffers, `writer` the MCAP file
//! ([`McapLogger`]) and the shape checks before a sample is written.

#[cfg(doc)]
use crate::error::Error;

mod json;
mod records;
pub mod scene;
mod schemas;
mod writer;

pub use records::{
    ContactSample, FramePose, LogEvent, LogEventKind, LogSample, PlantSample, ReferenceSample,
    RunMetadata, SolverSample, TorqueSample, TrackingSample,
};
pub use schemas::{
    SCHEMA_CONTACT, SCHEMA_CONTACT_PLANT, SCHEMA_EVENT, SCHEMA_FRAME_TRANSFORMS,
    SCHEMA_JOINT_STATES, SCHEMA_REFERENCE, SCHEMA_SCENE_UPDATE, SCHEMA_SOLVER, SCHEMA_STATE,
    SCHEMA_TORQUE, SCHEMA_TORQUE_PLANT, SCHEMA_TRACKING,
};
pub use writer::{DEFAULT_CHUNK_BYTES, LogCompression, LogOptions, McapLogger, ZSTD_LEVEL};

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
/// Topic of the plant's events (lift-off, touch-down, force-mode change), in logs with a
/// plant ([`LogOptions::plant`]).
pub const TOPIC_EVENTS: &str = "/hfmc/events";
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
