//! The MCAP writer: channels, chunks, the summary, and the checks before a sample is written.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{McapError, WriteOptions, Writer};

use super::json::{Json, write_frame_transforms};
use super::records::{LogEvent, LogEventKind, LogSample, PlantSample, RunMetadata};
use super::{
    CHANNELS, MESSAGE_ENCODING, METADATA_NAME, SCHEMA_CONTACT_PLANT, SCHEMA_ENCODING, SCHEMA_EVENT,
    SCHEMA_TORQUE_PLANT, TOPIC_CONTACT, TOPIC_EVENTS, TOPIC_REFERENCE, TOPIC_SOLVER, TOPIC_STATE,
    TOPIC_TORQUE, TOPIC_TRACKING,
};
use crate::error::{Error, Result};

/// How the chunks of a log are compressed ([`LogOptions::compression`]). Foxglove, the
/// `mcap` CLI, the `mcap` crate (features `zstd`, `lz4`) and the Python `mcap` package
/// (with `zstandard`, `lz4`; both are dependencies of `hfmc`) read all three.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum LogCompression {
    /// zstd at level [`ZSTD_LEVEL`] (6), single-threaded: the default, the smallest file.
    #[default]
    Zstd,
    /// lz4 frames: faster to write and to read, larger.
    Lz4,
    /// No compression: a killed run's file can be streamed up to the very message that was
    /// cut (an uncompressed chunk's records are read as they come).
    None,
}

impl LogCompression {
    /// The name MCAP writes into each chunk record (`"zstd"`, `"lz4"`, `""` for none).
    pub fn mcap_name(self) -> &'static str {
        match self {
            Self::Zstd => "zstd",
            Self::Lz4 => "lz4",
            Self::None => "",
        }
    }

    /// The option's name: `"zstd"`, `"lz4"` or `"none"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            other => other.mcap_name(),
        }
    }

    /// The compression named `name` ([`name`](Self::name)), `None` for any other name.
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Zstd, Self::Lz4, Self::None]
            .into_iter()
            .find(|c| c.name() == name)
    }

    /// The compressor's level (0: the compressor's own default).
    fn level(self) -> u32 {
        match self {
            Self::Zstd => ZSTD_LEVEL,
            Self::Lz4 | Self::None => 0,
        }
    }

    fn to_mcap(self) -> Option<mcap::Compression> {
        match self {
            Self::Zstd => Some(mcap::Compression::Zstd),
            Self::Lz4 => Some(mcap::Compression::Lz4),
            Self::None => None,
        }
    }
}

/// The zstd level of [`LogCompression::Zstd`]. Measured on the Panda's 9.3 s log
/// (`tests/log_size.rs`, 82.5 MB of messages): level 3 (zstd's default) 19.81 MB, level 6
/// 18.42 MB, level 9 18.13 MB; 6 takes about 1.3× the writing time of 3, 9 about 2×.
pub const ZSTD_LEVEL: u32 = 6;

/// Options of [`McapLogger::create_with_options`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct LogOptions {
    /// How chunks are compressed. Default [`LogCompression::Zstd`].
    pub compression: LogCompression,
    /// A chunk is closed (compressed, written and flushed to the OS) after the sample that
    /// brings its messages to at least this many bytes (uncompressed), so a chunk always
    /// holds whole samples. Default [`DEFAULT_CHUNK_BYTES`] (1 MiB, MCAP's usual size:
    /// large enough for zstd to find the repetition between samples).
    pub chunk_bytes: u64,
    /// At most this many samples per chunk (≥ 1; 0 counts as 1): `1` closes and flushes the
    /// chunk after every sample, so a killed run loses no completed sample (with
    /// [`LogCompression::None`] the file then compresses nothing). Default `u32::MAX`: chunks
    /// are closed by [`chunk_bytes`](Self::chunk_bytes) only.
    pub samples_per_chunk: u32,
    /// A run with a plant (see the [module docs](super#a-run-with-a-plant)): `/hfmc/torque`
    /// and `/hfmc/contact` get the plant's fields, `/hfmc/events` is added, and every
    /// sample must be logged with [`McapLogger::log_with_plant`]. Default `false`: the
    /// seven channels only.
    pub plant: bool,
}

/// Default of [`LogOptions::chunk_bytes`]: 1 MiB of messages per chunk.
pub const DEFAULT_CHUNK_BYTES: u64 = 1 << 20;

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            compression: LogCompression::default(),
            chunk_bytes: DEFAULT_CHUNK_BYTES,
            samples_per_chunk: u32::MAX,
            plant: false,
        }
    }
}

/// Builder methods `fn field(self, value) -> Self`, one per named field.
macro_rules! setters {
    ($($field:ident: $ty:ty),+ $(,)?) => {
        $(
            #[doc = concat!("Sets [`", stringify!($field), "`](Self::", stringify!($field), ").")]
            pub fn $field(mut self, $field: $ty) -> Self {
                self.$field = $field;
                self
            }
        )+
    };
}

impl LogOptions {
    setters!(
        compression: LogCompression,
        chunk_bytes: u64,
        samples_per_chunk: u32,
        plant: bool,
    );
}

#[derive(Clone, Copy, Debug)]
struct Dims {
    n: usize,
    m: usize,
}

/// Writes a run's log (see the [module docs](super)).
pub struct McapLogger {
    writer: Option<Writer<BufWriter<File>>>,
    path: PathBuf,
    channel_ids: [u16; 7],
    bufs: [Vec<u8>; 7],
    samples: u64,
    samples_in_chunk: u32,
    samples_per_chunk: u32,
    /// Message bytes (uncompressed) in the open chunk.
    bytes_in_chunk: u64,
    chunk_bytes: u64,
    dims: Option<Dims>,
    /// `/hfmc/events` and its buffer, in a log with a plant.
    events: Option<(u16, Vec<u8>)>,
    events_logged: u32,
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
            .compression(options.compression.to_mcap())
            // one thread, in the caller's: no worker threads per log (run_batch saves
            // logs from its own pool), and the bytes do not depend on the machine
            .compression_threads(0)
            .compression_level(options.compression.level())
            .use_chunks(true)
            // Chunks are closed by `log` at sample boundaries (`chunk_bytes`,
            // `samples_per_chunk`), never by the mcap writer in the middle of a sample.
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
            let schema = match topic {
                TOPIC_TORQUE if options.plant => SCHEMA_TORQUE_PLANT,
                TOPIC_CONTACT if options.plant => SCHEMA_CONTACT_PLANT,
                _ => schema,
            };
            let schema_id = writer
                .add_schema(schema_name, SCHEMA_ENCODING, schema.as_bytes())
                .map_err(|e| mcap_error(&path, e))?;
            *id = writer
                .add_channel(schema_id, topic, MESSAGE_ENCODING, &no_metadata)
                .map_err(|e| mcap_error(&path, e))?;
        }
        let events = if options.plant {
            let schema_id = writer
                .add_schema("hfmc.Event", SCHEMA_ENCODING, SCHEMA_EVENT.as_bytes())
                .map_err(|e| mcap_error(&path, e))?;
            let id = writer
                .add_channel(schema_id, TOPIC_EVENTS, MESSAGE_ENCODING, &no_metadata)
                .map_err(|e| mcap_error(&path, e))?;
            Some((id, Vec::new()))
        } else {
            None
        };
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
            bytes_in_chunk: 0,
            chunk_bytes: options.chunk_bytes,
            dims: None,
            events,
            events_logged: 0,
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
    ///
    /// In a log with a plant ([`LogOptions::plant`]) use [`log_with_plant`](Self::log_with_plant).
    pub fn log(&mut self, sample: &LogSample<'_>) -> Result<()> {
        self.log_with_plant(sample, None)
    }

    /// [`log`](Self::log) with the plant's part of the sample: `plant` must be `Some` in a
    /// log created with [`LogOptions::plant`] and `None` otherwise ([`Error::Log`] if not,
    /// writing nothing). [`Error::LogShape`] if `tau_applied` is not n long.
    pub fn log_with_plant(
        &mut self,
        sample: &LogSample<'_>,
        plant: Option<&PlantSample<'_>>,
    ) -> Result<()> {
        if self.events.is_some() != plant.is_some() {
            return Err(Error::Log {
                path: self.path.display().to_string(),
                reason: if plant.is_some() {
                    "a plant sample given to a log created without LogOptions::plant".into()
                } else {
                    "a log created with LogOptions::plant needs the plant sample of every \
                     sample (McapLogger::log_with_plant)"
                        .into()
                },
            });
        }
        if self.writer.is_none() {
            return Err(Error::Log {
                path: self.path.display().to_string(),
                reason: "the logger was already finished".into(),
            });
        }
        let time_ns = log_time_ns(sample.t)?;
        let dims = match self.dims {
            Some(d) => d,
            None => Dims {
                n: sample.q.len(),
                m: sample.contact.lambda.len(),
            },
        };
        check_shapes(sample, dims)?;
        if let Some(p) = plant {
            check_len(TOPIC_TORQUE, "applied", p.tau_applied, dims.n)?;
        }
        self.serialize(sample, plant, time_ns)?;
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
        self.bytes_in_chunk += self.bufs.iter().map(|b| b.len() as u64).sum::<u64>();
        if self.samples_in_chunk >= self.samples_per_chunk
            || self.bytes_in_chunk >= self.chunk_bytes
        {
            self.samples_in_chunk = 0;
            self.bytes_in_chunk = 0;
            writer.flush().map_err(|e| mcap_error(&self.path, e))?;
        }
        Ok(())
    }

    /// Writes one message on `/hfmc/events` (log created with [`LogOptions::plant`]) with
    /// `log_time = publish_time = round(t·10⁹)` ns and `sequence` the event's index. It goes
    /// into the chunk of the next [`log`](Self::log)ged sample; log an event before the
    /// first sample at or after its time, so the file stays in time order.
    ///
    /// Errors: [`Error::Log`] (no plant in this log, or finished), [`Error::LogTime`],
    /// [`Error::LogNonFinite`] (a non-finite normal rate).
    pub fn log_event(&mut self, event: &LogEvent) -> Result<()> {
        let path = self.path.clone();
        let Some((channel_id, buf)) = self.events.as_mut() else {
            return Err(Error::Log {
                path: path.display().to_string(),
                reason: "an event given to a log created without LogOptions::plant".into(),
            });
        };
        let t = event.t;
        let time_ns = log_time_ns(t)?;
        let mut j = Json::new(buf, TOPIC_EVENTS);
        j.open_with_t(t)?;
        match event.kind {
            LogEventKind::LiftOff {
                normal_rate_before,
                normal_rate_after,
            }
            | LogEventKind::TouchDown {
                normal_rate_before,
                normal_rate_after,
            } => {
                let kind = if matches!(event.kind, LogEventKind::LiftOff { .. }) {
                    "lift_off"
                } else {
                    "touch_down"
                };
                j.string("kind", kind);
                j.number("normal_rate_before", normal_rate_before)?;
                j.number("normal_rate_after", normal_rate_after)?;
            }
            LogEventKind::Mode { from, to } => {
                j.string("kind", "mode");
                j.string("from", from.name());
                j.string("to", to.name());
            }
        }
        j.close();
        let channel_id = *channel_id;
        let sequence = self.events_logged;
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        let (_, buf) = self.events.as_ref().expect("checked above");
        let writer = match self.writer.as_mut() {
            Some(w) => w,
            None => {
                return Err(Error::Log {
                    path: path.display().to_string(),
                    reason: "the logger was already finished".into(),
                });
            }
        };
        writer
            .write_to_known_channel(&header, buf)
            .map_err(|e| mcap_error(&path, e))?;
        self.bytes_in_chunk += buf.len() as u64;
        self.events_logged += 1;
        Ok(())
    }

    /// Events logged so far.
    pub fn events(&self) -> u32 {
        self.events_logged
    }

    /// Registers a further JSON channel (`topic`, schema `schema_name` with the JSON Schema
    /// text `schema`) next to the seven per-sample ones, such as the scene channels
    /// ([`super::scene`]); returns its id for [`write_message`](Self::write_message).
    pub fn add_channel(&mut self, topic: &str, schema_name: &str, schema: &str) -> Result<u16> {
        let path = self.path.clone();
        let writer = self.open_writer()?;
        let schema_id = writer
            .add_schema(schema_name, SCHEMA_ENCODING, schema.as_bytes())
            .map_err(|e| mcap_error(&path, e))?;
        writer
            .add_channel(schema_id, topic, MESSAGE_ENCODING, &BTreeMap::new())
            .map_err(|e| mcap_error(&path, e))
    }

    /// Writes one message (`data`, JSON) on a channel of [`add_channel`](Self::add_channel)
    /// with `log_time = publish_time = time_ns`. It goes into the chunk of the next
    /// [`log`](Self::log)ged sample.
    pub fn write_message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        time_ns: u64,
        data: &[u8],
    ) -> Result<()> {
        let path = self.path.clone();
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.open_writer()?
            .write_to_known_channel(&header, data)
            .map_err(|e| mcap_error(&path, e))?;
        self.bytes_in_chunk += data.len() as u64;
        Ok(())
    }

    fn open_writer(&mut self) -> Result<&mut Writer<BufWriter<File>>> {
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(Error::Log {
                path: self.path.display().to_string(),
                reason: "the logger was already finished".into(),
            }),
        }
    }

    /// Closes the current chunk and flushes the file to the OS.
    pub fn flush(&mut self) -> Result<()> {
        if let Some(w) = self.writer.as_mut() {
            self.samples_in_chunk = 0;
            self.bytes_in_chunk = 0;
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
    fn serialize(
        &mut self,
        s: &LogSample<'_>,
        plant: Option<&PlantSample<'_>>,
        time_ns: u64,
    ) -> Result<()> {
        let t = s.t;
        let [state, reference, torque, contact, tracking, solver, tf] = &mut self.bufs;

        Json::message(state, TOPIC_STATE, t, |j| {
            j.arrays(&[("q", s.q), ("qd", s.qd)])
        })?;

        let r = &s.reference;
        Json::message(reference, TOPIC_REFERENCE, t, |j| {
            j.arrays(&[
                ("q", r.q),
                ("qd", r.qd),
                ("qdd", r.qdd),
                ("position", &r.position),
                ("rotation", &r.rotation),
                ("twist", &r.twist),
            ])
        })?;

        let tq = &s.torque;
        Json::message(torque, TOPIC_TORQUE, t, |j| {
            j.arrays(&[
                ("total", tq.total),
                ("motion", tq.motion),
                ("force", tq.force),
            ])?;
            match plant {
                Some(p) => j.array("applied", p.tau_applied),
                None => Ok(()),
            }
        })?;

        let c = &s.contact;
        Json::message(contact, TOPIC_CONTACT, t, |j| {
            j.arrays(&[
                ("lambda", c.lambda),
                ("lambda_ref", c.lambda_ref),
                ("force", &c.force),
                ("torque", &c.torque),
            ])?;
            j.number("gap", c.gap)?;
            j.number("axis_angle", c.axis_angle)?;
            let Some(p) = plant else {
                return j.number("cone_margin", c.cone_margin);
            };
            // In flight there is no contact and no cone: the margin is null there.
            j.number_or_null("cone_margin", c.cone_margin, p.contact_state == 0)?;
            j.integer("state", u64::from(p.contact_state));
            j.integer("force_mode", u64::from(p.force_mode));
            j.arrays(&[
                ("measured_wrench", &p.measured_wrench),
                ("friction", &p.friction),
            ])
        })?;

        let tr = &s.tracking;
        Json::message(tracking, TOPIC_TRACKING, t, |j| {
            j.arrays(&[
                ("e_u", tr.e_u),
                ("ed_u", tr.ed_u),
                ("position", &tr.position),
                ("omega", &tr.omega),
            ])
        })?;

        let sv = &s.solver;
        Json::message(solver, TOPIC_SOLVER, t, |j| {
            j.number("step", sv.step)?;
            j.integer("order", sv.order);
            j.integer("rhs_evals", sv.rhs_evals);
            j.integer("rejected", sv.rejected);
            Ok(())
        })?;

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

/// `round(t·10⁹)` ns, or [`Error::LogTime`] for a negative, non-finite or too large `t`.
fn log_time_ns(t: f64) -> Result<u64> {
    let ns = t * 1e9;
    if t >= 0.0 && ns.round() < u64::MAX as f64 {
        Ok(ns.round() as u64)
    } else {
        Err(Error::LogTime { t })
    }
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
