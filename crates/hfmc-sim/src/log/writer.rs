//! The MCAP writer: channels, chunks, the summary, and the checks before a sample is written.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{McapError, WriteOptions, Writer};

use super::json::{Json, write_frame_transforms};
use super::records::{LogSample, RunMetadata};
use super::{
    CHANNELS, MESSAGE_ENCODING, METADATA_NAME, SCHEMA_ENCODING, TOPIC_CONTACT, TOPIC_REFERENCE,
    TOPIC_SOLVER, TOPIC_STATE, TOPIC_TORQUE, TOPIC_TRACKING,
};
use crate::error::{Error, Result};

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

/// Writes a run's log (see the [module docs](super)).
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
            .map_err(|e| mcap_error(&path, e))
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
