//! The MCAP log (`hfmc_sim::log`, docs/mcap-log.md): written, read back with the `mcap`
//! crate, compressed (zstd, the default; lz4; none), truncated, dropped unfinished, refused
//! on NaN, compared with a golden file.
//!
//! `HFMC_BLESS=1 cargo test -p hfmc-sim --test suite -- mcap_log::` rewrites the golden files in
//! `tests/data/` (the JSON of one sample, and `synthetic.mcap` — zstd chunks of one sample
//! each ([`synthetic_options`]) — which `python/tests/test_mcap_log.py` reads with the
//! Python `mcap` package).

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use hfmc_sim::Error;
use hfmc_sim::log::{
    CHANNELS, ContactSample, FramePose, LogCompression, LogOptions, LogSample, METADATA_NAME,
    McapLogger, ReferenceSample, RunMetadata, SolverSample, TorqueSample, TrackingSample,
};
use mcap::read::Options;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde_json::Value;

const N: usize = 6;
const M: usize = 3;
const F: usize = N - M;
const FRAMES: [(&str, &str); 7] = [
    ("link1", "world"),
    ("link2", "link1"),
    ("link3", "link2"),
    ("link4", "link3"),
    ("link5", "link4"),
    ("link6", "link5"),
    ("ee", "link6"),
];
/// Sample times: the last two need rounding to whole nanoseconds, the last is past 1 s.
const TIMES: [f64; 4] = [0.0, 0.001, 0.0025, 1.000000001];
const TIMES_NS: [u64; 4] = [0, 1_000_000, 2_500_000, 1_000_000_001];

const TOPICS: [&str; 7] = [
    "/hfmc/state",
    "/hfmc/reference",
    "/hfmc/torque",
    "/hfmc/contact",
    "/hfmc/tracking",
    "/hfmc/solver",
    "/tf",
];
const SCHEMA_NAMES: [&str; 7] = [
    "hfmc.State",
    "hfmc.Reference",
    "hfmc.Torque",
    "hfmc.Contact",
    "hfmc.Tracking",
    "hfmc.Solver",
    "foxglove.FrameTransforms",
];
/// The spec's fields of each topic, in order.
const FIELDS: [&[&str]; 7] = [
    &["t", "q", "qd"],
    &["t", "q", "qd", "qdd", "position", "rotation", "twist"],
    &["t", "total", "motion", "force"],
    &[
        "t",
        "lambda",
        "lambda_ref",
        "force",
        "torque",
        "gap",
        "axis_angle",
        "cone_margin",
    ],
    &["t", "e_u", "ed_u", "position", "omega"],
    &["t", "step", "order", "rhs_evals", "rejected"],
    &["transforms"],
];

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("data")
}

fn bless() -> bool {
    std::env::var_os("HFMC_BLESS").is_some_and(|v| v == "1")
}

fn tmp_path(name: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("mcap_log-{}-{k}-{name}.mcap", std::process::id()))
}

fn read(path: &Path) -> Vec<u8> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .unwrap()
        .read_to_end(&mut bytes)
        .unwrap();
    bytes
}

/// The owned data of one synthetic sample.
struct Data {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    rq: Vec<f64>,
    rqd: Vec<f64>,
    rqdd: Vec<f64>,
    position: [f64; 3],
    rotation: [f64; 9],
    twist: [f64; 6],
    total: Vec<f64>,
    motion: Vec<f64>,
    force: Vec<f64>,
    lambda: Vec<f64>,
    lambda_ref: Vec<f64>,
    cforce: [f64; 3],
    ctorque: [f64; 3],
    gap: f64,
    axis_angle: f64,
    cone_margin: f64,
    e_u: Vec<f64>,
    ed_u: Vec<f64>,
    tpos: [f64; 3],
    omega: [f64; 3],
    solver: SolverSample,
    poses: Vec<([f64; 3], [f64; 4])>,
}

fn data(k: usize) -> Data {
    let kf = k as f64;
    let v = |len: usize, base: f64| -> Vec<f64> {
        (0..len)
            .map(|i| base + 0.125 * i as f64 - 0.25 * kf)
            .collect()
    };
    let (s, c) = (0.6, 0.8);
    let motion = v(N, -1.5);
    let force = v(N, 0.75);
    let total = motion.iter().zip(&force).map(|(a, b)| a + b).collect();
    Data {
        t: TIMES[k],
        q: v(N, 0.5),
        qd: v(N, -0.25),
        rq: v(N, 0.375),
        rqd: v(N, 1.0),
        rqdd: v(N, -2.0),
        position: [1.0 - 0.4, 0.0 + kf * 0.015625, 0.2],
        rotation: [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0],
        twist: [0.0, 0.25, -0.5, 1e-9, -3.5e-7, 2.0],
        total,
        motion,
        force,
        lambda: v(M, 10.0),
        lambda_ref: v(M, 10.5),
        cforce: [0.0, 0.0, -10.0 - kf],
        ctorque: [0.5, -0.5, 0.0],
        gap: -1.25e-6 * (kf + 1.0),
        axis_angle: 0.001953125 * kf,
        cone_margin: 0.75,
        e_u: v(F, 1e-4),
        ed_u: v(F, -1e-3),
        tpos: [0.6, 0.015625 * kf, 0.1875],
        omega: [0.0, -0.0, 0.5 * kf],
        solver: SolverSample {
            step: 0.0009765625,
            order: 4 + k as u64,
            rhs_evals: 12 * k as u64,
            rejected: k as u64 / 2,
        },
        // Unit quaternions about z with exact components (no libm in the golden file).
        poses: (0..FRAMES.len())
            .map(|i| {
                const SC: [(f64, f64); 5] =
                    [(0.0, 1.0), (0.6, 0.8), (0.8, 0.6), (1.0, 0.0), (-0.6, 0.8)];
                let (s, c) = SC[(i + k) % SC.len()];
                ([0.0, 0.0, 0.125 * i as f64], [0.0, 0.0, s, c])
            })
            .collect(),
    }
}

impl Data {
    fn frames(&self) -> Vec<FramePose<'static>> {
        FRAMES
            .iter()
            .zip(&self.poses)
            .map(|(&(frame, parent), &(translation, rotation))| FramePose {
                frame,
                parent,
                translation,
                rotation,
            })
            .collect()
    }

    fn sample<'a>(&'a self, frames: &'a [FramePose<'a>]) -> LogSample<'a> {
        LogSample {
            t: self.t,
            q: &self.q,
            qd: &self.qd,
            reference: ReferenceSample {
                q: &self.rq,
                qd: &self.rqd,
                qdd: &self.rqdd,
                position: self.position,
                rotation: self.rotation,
                twist: self.twist,
            },
            torque: TorqueSample {
                total: &self.total,
                motion: &self.motion,
                force: &self.force,
            },
            contact: ContactSample {
                lambda: &self.lambda,
                lambda_ref: &self.lambda_ref,
                force: self.cforce,
                torque: self.ctorque,
                gap: self.gap,
                axis_angle: self.axis_angle,
                cone_margin: self.cone_margin,
            },
            tracking: TrackingSample {
                e_u: &self.e_u,
                ed_u: &self.ed_u,
                position: self.tpos,
                omega: self.omega,
            },
            solver: self.solver,
            frames,
        }
    }
}

fn metadata() -> RunMetadata {
    RunMetadata::new()
        .with("robot", "paper_arm")
        .with(
            "constraint",
            "DiscOnSphere(center=(1, 0, 0.2), radius=0.4, rim_radius=0.02)",
        )
        .with("gamma", "0.5")
        .with("hfmc_version", env!("CARGO_PKG_VERSION"))
}

/// The uncompressed log of one chunk per sample: a streaming reader gets every message
/// before a cut, even from the chunk that was cut.
fn streaming() -> LogOptions {
    LogOptions::default()
        .compression(LogCompression::None)
        .samples_per_chunk(1)
}

/// The options of `tests/data/synthetic.mcap`: zstd (the default) in chunks of one sample,
/// so that the Python test has several compressed chunks to cut.
fn synthetic_options() -> LogOptions {
    LogOptions::default().samples_per_chunk(1)
}

/// Writes `samples` synthetic samples to `path` and finishes the file.
fn write_log(path: &Path, samples: usize, options: LogOptions) {
    let mut logger = McapLogger::create_with_options(path, &metadata(), options).unwrap();
    for k in 0..samples {
        let d = data(k);
        let frames = d.frames();
        logger.log(&d.sample(&frames)).unwrap();
    }
    assert_eq!(logger.samples(), samples as u64);
    logger.finish().unwrap();
}

/// A message as read back: (topic, sequence, log_time, publish_time, data).
type Msg = (String, u32, u64, u64, Vec<u8>);

/// Streams the messages of a possibly truncated log, stopping at the first error; returns
/// them and whether the stream ended with an error.
fn stream(bytes: &[u8]) -> (Vec<Msg>, Option<mcap::McapError>) {
    let mut out = Vec::new();
    let stream =
        match mcap::MessageStream::new_with_options(bytes, Options::ValidateChunkCrcs.into()) {
            Ok(s) => s,
            Err(e) => return (out, Some(e)),
        };
    for m in stream {
        match m {
            Ok(m) => out.push((
                m.channel.topic.clone(),
                m.sequence,
                m.log_time,
                m.publish_time,
                m.data.into_owned(),
            )),
            Err(e) => return (out, Some(e)),
        }
    }
    (out, None)
}

/// Reads a finished log strictly (end magic required, chunk CRCs checked).
fn read_all(bytes: &[u8]) -> Vec<Msg> {
    mcap::MessageStream::new_with_options(bytes, Options::ValidateChunkCrcs.into())
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (
                m.channel.topic.clone(),
                m.sequence,
                m.log_time,
                m.publish_time,
                m.data.into_owned(),
            )
        })
        .collect()
}

/// Runs the sans-io linear reader over the whole file with every CRC check on.
fn validate_crcs(bytes: &[u8]) {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true),
    );
    let mut cursor = std::io::Cursor::new(bytes);
    let mut records = 0;
    while let Some(event) = reader.next_event() {
        match event.expect("CRCs and structure valid") {
            LinearReadEvent::ReadRequest(n) => {
                let read = cursor.read(reader.insert(n)).unwrap();
                reader.notify_read(read);
            }
            LinearReadEvent::Record { .. } => records += 1,
        }
    }
    assert!(records > 0);
}

fn json(data: &[u8]) -> Value {
    serde_json::from_slice(data).expect("message is JSON")
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

/// The top-level keys of a JSON object in the order they appear in its text (no nesting
/// of objects in the hfmc.* messages; `/tf` is checked by the golden file).
fn top_level_key_order(text: &str, keys: &[&str]) -> Vec<usize> {
    keys.iter()
        .map(|k| text.find(&format!("\"{k}\":")).expect("key present"))
        .collect()
}

#[test]
fn log_round_trip() {
    let path = tmp_path("round_trip");
    write_log(&path, TIMES.len(), LogOptions::default());
    let bytes = read(&path);
    validate_crcs(&bytes);

    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, (7 * TIMES.len()) as u64);
    assert_eq!(stats.channel_count, 7);
    assert_eq!(stats.schema_count, 7);
    assert_eq!(stats.metadata_count, 1);
    assert_eq!(stats.message_start_time, TIMES_NS[0]);
    assert_eq!(stats.message_end_time, *TIMES_NS.last().unwrap());
    // Summary: schemas and channels in the first chunk, then every sample in one zstd
    // chunk (the default closes chunks at 1 MiB of messages).
    assert_eq!(summary.chunk_indexes.len(), 2);
    for ci in &summary.chunk_indexes {
        assert_eq!(ci.compression, "zstd");
        assert!(ci.compressed_size < ci.uncompressed_size, "{ci:?}");
    }
    let mut topics: Vec<_> = summary.channels.values().map(|c| c.topic.clone()).collect();
    topics.sort();
    let mut expected_topics = TOPICS.map(String::from).to_vec();
    expected_topics.sort();
    assert_eq!(topics, expected_topics);
    for channel in summary.channels.values() {
        let i = TOPICS.iter().position(|t| *t == channel.topic).unwrap();
        assert_eq!(channel.message_encoding, "json");
        let schema = channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.name, SCHEMA_NAMES[i], "{}", channel.topic);
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(
            stats.channel_message_counts[&channel.id],
            TIMES.len() as u64
        );
    }

    // Metadata `hfmc.run`.
    assert_eq!(summary.metadata_indexes.len(), 1);
    assert_eq!(summary.metadata_indexes[0].name, METADATA_NAME);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "hfmc.run");
    let expected: BTreeMap<String, String> = metadata().entries().iter().cloned().collect();
    assert_eq!(meta.metadata, expected);

    // Messages: every channel at every sample, same timestamps on every channel.
    let messages = read_all(&bytes);
    assert_eq!(messages.len(), 7 * TIMES.len());
    for (k, per_sample) in messages.chunks(7).enumerate() {
        for (i, (topic, seq, log_time, publish_time, _)) in per_sample.iter().enumerate() {
            assert_eq!(topic, TOPICS[i]);
            assert_eq!(*seq, k as u32);
            assert_eq!(*log_time, TIMES_NS[k]);
            assert_eq!(*publish_time, TIMES_NS[k]);
        }
    }

    for (k, per_sample) in messages.chunks(7).enumerate() {
        let d = data(k);
        let v: Vec<Value> = per_sample.iter().map(|m| json(&m.4)).collect();
        for (i, m) in per_sample.iter().enumerate() {
            let obj = v[i].as_object().expect("object");
            let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
            let mut want = FIELDS[i].to_vec();
            keys.sort();
            want.sort();
            assert_eq!(keys, want, "fields of {}", TOPICS[i]);
            if i < 6 {
                let text = std::str::from_utf8(&m.4).unwrap();
                let pos = top_level_key_order(text, FIELDS[i]);
                assert!(
                    pos.windows(2).all(|w| w[0] < w[1]),
                    "field order of {}",
                    TOPICS[i]
                );
                assert_eq!(f(&v[i]["t"]), d.t);
            }
        }
        let [state, reference, torque, contact, tracking, solver, tf] = &v[..] else {
            unreachable!()
        };
        assert_eq!(numbers(&state["q"]), d.q);
        assert_eq!(numbers(&state["qd"]), d.qd);
        assert_eq!(numbers(&reference["q"]), d.rq);
        assert_eq!(numbers(&reference["qd"]), d.rqd);
        assert_eq!(numbers(&reference["qdd"]), d.rqdd);
        assert_eq!(numbers(&reference["position"]), d.position);
        assert_eq!(numbers(&reference["rotation"]), d.rotation);
        assert_eq!(numbers(&reference["twist"]), d.twist);
        assert_eq!(numbers(&torque["total"]), d.total);
        assert_eq!(numbers(&torque["motion"]), d.motion);
        assert_eq!(numbers(&torque["force"]), d.force);
        assert_eq!(numbers(&contact["lambda"]), d.lambda);
        assert_eq!(numbers(&contact["lambda_ref"]), d.lambda_ref);
        assert_eq!(numbers(&contact["force"]), d.cforce);
        assert_eq!(numbers(&contact["torque"]), d.ctorque);
        assert_eq!(f(&contact["gap"]), d.gap);
        assert_eq!(f(&contact["axis_angle"]), d.axis_angle);
        assert_eq!(f(&contact["cone_margin"]), d.cone_margin);
        assert_eq!(numbers(&tracking["e_u"]).len(), F);
        assert_eq!(numbers(&tracking["e_u"]), d.e_u);
        assert_eq!(numbers(&tracking["ed_u"]), d.ed_u);
        assert_eq!(numbers(&tracking["position"]), d.tpos);
        assert_eq!(numbers(&tracking["omega"]), d.omega);
        assert!(
            numbers(&tracking["omega"])[1].is_sign_negative(),
            "-0.0 survives"
        );
        assert_eq!(f(&solver["step"]), d.solver.step);
        assert_eq!(solver["order"].as_u64(), Some(d.solver.order));
        assert_eq!(solver["rhs_evals"].as_u64(), Some(d.solver.rhs_evals));
        assert_eq!(solver["rejected"].as_u64(), Some(d.solver.rejected));

        let transforms = tf["transforms"].as_array().unwrap();
        assert_eq!(transforms.len(), FRAMES.len());
        for (j, tr) in transforms.iter().enumerate() {
            assert_eq!(tr["child_frame_id"], FRAMES[j].0);
            assert_eq!(tr["parent_frame_id"], FRAMES[j].1);
            assert_eq!(
                tr["timestamp"]["sec"].as_u64(),
                Some(TIMES_NS[k] / 1_000_000_000)
            );
            assert_eq!(
                tr["timestamp"]["nsec"].as_u64(),
                Some(TIMES_NS[k] % 1_000_000_000)
            );
            let (t, r) = d.poses[j];
            assert_eq!(
                [
                    f(&tr["translation"]["x"]),
                    f(&tr["translation"]["y"]),
                    f(&tr["translation"]["z"])
                ],
                t
            );
            assert_eq!(
                [
                    f(&tr["rotation"]["x"]),
                    f(&tr["rotation"]["y"]),
                    f(&tr["rotation"]["z"]),
                    f(&tr["rotation"]["w"])
                ],
                r
            );
        }
    }
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn schemas_are_json_schema_documents_of_the_messages() {
    assert_eq!(CHANNELS.len(), 7);
    for (i, (topic, name, text)) in CHANNELS.iter().enumerate() {
        assert_eq!(*topic, TOPICS[i]);
        assert_eq!(*name, SCHEMA_NAMES[i]);
        let s: Value = serde_json::from_str(text).expect("schema is JSON");
        assert_eq!(s["$schema"], "https://json-schema.org/draft/2020-12/schema");
        assert_eq!(s["title"], *name);
        assert_eq!(s["type"], "object");
        let required: Vec<&str> = s["required"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(
            required, FIELDS[i],
            "required fields of {name}, in the spec's order"
        );
        let mut props: Vec<&str> = s["properties"]
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let mut want = FIELDS[i].to_vec();
        props.sort();
        want.sort();
        assert_eq!(props, want, "properties of {name}");
        for (field, p) in s["properties"].as_object().unwrap() {
            let ty = p["type"].as_str().unwrap();
            assert!(
                ["number", "integer", "array", "object"].contains(&ty),
                "{name}.{field}: {ty}"
            );
            if ty == "array" && i < 6 {
                assert_eq!(p["items"]["type"], "number", "{name}.{field}");
            }
        }
    }
    // foxglove.FrameTransforms as Foxglove publishes it.
    let s: Value = serde_json::from_str(CHANNELS[6].2).unwrap();
    let item = &s["properties"]["transforms"]["items"];
    assert_eq!(item["title"], "foxglove.FrameTransform");
    let req: Vec<&str> = item["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        req,
        [
            "timestamp",
            "parent_frame_id",
            "child_frame_id",
            "translation",
            "rotation"
        ]
    );
    assert_eq!(
        item["properties"]["timestamp"]["properties"]["sec"]["type"],
        "integer"
    );
    assert_eq!(
        item["properties"]["timestamp"]["properties"]["nsec"]["maximum"],
        999_999_999
    );
    assert_eq!(
        item["properties"]["translation"]["title"],
        "foxglove.Vector3"
    );
    assert_eq!(
        item["properties"]["rotation"]["title"],
        "foxglove.Quaternion"
    );
    let q: Vec<&str> = item["properties"]["rotation"]["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(q, ["x", "y", "z", "w"]);
}

/// The JSON of the seven messages of one sample, byte for byte (field names, order,
/// number formatting).
#[test]
fn golden_json_of_one_sample() {
    let path = tmp_path("golden");
    write_log(&path, 2, LogOptions::default());
    let messages = read_all(&read(&path));
    let mut text = String::new();
    for (topic, _, _, _, data) in &messages[7..14] {
        text.push_str(topic);
        text.push(' ');
        text.push_str(std::str::from_utf8(data).unwrap());
        text.push('\n');
    }
    let golden = data_dir().join("mcap_log_golden.txt");
    if bless() {
        std::fs::create_dir_all(data_dir()).unwrap();
        std::fs::write(&golden, &text).unwrap();
    }
    let want = std::fs::read_to_string(&golden).expect("golden file (HFMC_BLESS=1 writes it)");
    for (got, want) in text.lines().zip(want.lines()) {
        assert_eq!(got, want);
    }
    assert_eq!(text, want);
    std::fs::remove_file(&path).unwrap();
}

/// `tests/data/synthetic.mcap` (read by the Python test) holds what the logger writes now.
#[test]
fn committed_synthetic_log_is_current() {
    let path = tmp_path("synthetic");
    write_log(&path, TIMES.len(), synthetic_options());
    let committed = data_dir().join("synthetic.mcap");
    if bless() {
        std::fs::copy(&path, &committed).unwrap();
    }
    let fresh = read(&path);
    let old = read(&committed);
    validate_crcs(&old);
    assert_eq!(
        read_all(&old),
        read_all(&fresh),
        "HFMC_BLESS=1 rewrites tests/data/synthetic.mcap"
    );
    let (a, b) = (
        mcap::Summary::read(&old).unwrap().unwrap(),
        mcap::Summary::read(&fresh).unwrap().unwrap(),
    );
    let layout = |s: &mcap::Summary| -> Vec<String> {
        s.chunk_indexes
            .iter()
            .map(|ci| ci.compression.clone())
            .collect()
    };
    assert_eq!(layout(&a), layout(&b), "the same chunks, compressed alike");
    assert_eq!(layout(&a), vec!["zstd"; 1 + TIMES.len()]);
    assert_eq!(
        mcap::read::metadata(&old, &a.metadata_indexes[0])
            .unwrap()
            .metadata,
        mcap::read::metadata(&fresh, &b.metadata_indexes[0])
            .unwrap()
            .metadata
    );
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn truncated_log_keeps_every_earlier_sample() {
    // uncompressed: the records of the chunk that was cut stream as far as they go
    check_truncations(streaming(), true);
    // zstd: a chunk is decompressed whole, so exactly the complete chunks' samples
    check_truncations(LogOptions::default().samples_per_chunk(1), false);
    // lz4 frames decode block by block: like uncompressed, the cut chunk streams too
    check_truncations(
        LogOptions::default()
            .compression(LogCompression::Lz4)
            .samples_per_chunk(1),
        true,
    );
    // chunks of several samples (closed by size): whole chunks, whole samples
    check_truncations(LogOptions::default().chunk_bytes(4000), false);
}

/// Cuts a log written with `options` at many offsets: the stream is a prefix of the
/// messages, holds every sample of the complete chunks, and (`partial_chunks` false) no
/// message of a cut chunk.
fn check_truncations(options: LogOptions, partial_chunks: bool) {
    let path = tmp_path("truncated");
    write_log(&path, TIMES.len(), options);
    let bytes = read(&path);
    let full = read_all(&bytes);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(
        summary.chunk_indexes.len() >= 3,
        "{options:?}: several chunks"
    );
    let chunk_ends: Vec<usize> = summary
        .chunk_indexes
        .iter()
        .map(|ci| (ci.chunk_start_offset + ci.chunk_length) as usize)
        .collect();
    // counts[i]: the messages of the first i chunks
    let mut counts = vec![0usize];
    for ci in &summary.chunk_indexes {
        let n = summary.stream_chunk(&bytes, ci).unwrap().count();
        counts.push(counts.last().unwrap() + n);
    }
    let data_end = summary
        .chunk_indexes
        .last()
        .map(|ci| (ci.chunk_start_offset + ci.chunk_length + ci.message_index_length) as usize)
        .unwrap();

    // Cut exactly after a chunk's message indexes: exactly the samples before.
    for (i, ci) in summary.chunk_indexes.iter().enumerate() {
        let end = (ci.chunk_start_offset + ci.chunk_length + ci.message_index_length) as usize;
        let (got, _) = stream(&bytes[..end]);
        assert_eq!(got.len(), counts[i + 1], "{options:?}: cut at {end}");
        assert_eq!(got[..], full[..got.len()]);
    }

    // Cut anywhere: a prefix of the messages, never a partial one, and at least every
    // sample whose chunk is complete.
    let mut offsets: Vec<usize> = (0..bytes.len()).step_by(23).collect();
    for &e in &chunk_ends {
        offsets.extend([e - 1, e, e + 1, e + 9, e + 20]);
    }
    offsets.extend([data_end, bytes.len() - 1]);
    for off in offsets {
        let cut = &bytes[..off.min(bytes.len())];
        let (got, err) = stream(cut);
        assert!(got.len() <= full.len());
        assert_eq!(got[..], full[..got.len()], "cut at {off}: not a prefix");
        let complete = chunk_ends.iter().filter(|&&e| e <= off).count();
        assert!(
            got.len() >= counts[complete],
            "{options:?}: cut at {off}: {} messages, {} in complete chunks",
            got.len(),
            counts[complete]
        );
        if off < data_end {
            if partial_chunks {
                assert!(got.len() <= counts[(complete + 1).min(counts.len() - 1)]);
            } else {
                assert_eq!(got.len(), counts[complete], "{options:?}: cut at {off}");
                assert_eq!(got.len() % 7, 0, "whole samples");
            }
            assert!(err.is_some(), "cut at {off}: the truncation is reported");
        }
        for m in &got {
            json(&m.4);
        }
    }
    std::fs::remove_file(&path).unwrap();
}

/// What a killed process leaves: the samples logged so far, flushed chunk by chunk, and
/// no summary or footer. (`mem::forget` keeps Drop from finishing the file.)
#[test]
fn killed_run_is_readable_up_to_the_last_sample() {
    let path = tmp_path("killed");
    // zstd chunks of one sample: each closed, compressed and flushed after its sample
    let mut logger =
        McapLogger::create_with_options(&path, &metadata(), synthetic_options()).unwrap();
    let (head, _) = stream(&read(&path));
    assert!(head.is_empty());
    for k in 0..3 {
        let d = data(k);
        let frames = d.frames();
        logger.log(&d.sample(&frames)).unwrap();
        let (got, err) = stream(&read(&path));
        assert_eq!(got.len(), 7 * (k + 1), "after sample {k}");
        assert!(err.is_some(), "no data end / footer yet");
    }
    std::mem::forget(logger);
    let bytes = read(&path);
    assert!(mcap::Summary::read(&bytes).is_err() || mcap::Summary::read(&bytes).unwrap().is_none());
    let (got, _) = stream(&bytes);
    assert_eq!(got.len(), 21);
    for (k, per_sample) in got.chunks(7).enumerate() {
        for (i, m) in per_sample.iter().enumerate() {
            assert_eq!(m.0, TOPICS[i]);
            assert_eq!(m.2, TIMES_NS[k]);
        }
    }

    // Killed while a chunk was being written: its header still holds the placeholder
    // lengths the writer patches when it closes the chunk.
    let summary_bytes = {
        let p = tmp_path("killed-ref");
        write_log(&p, 3, streaming());
        let b = read(&p);
        std::fs::remove_file(&p).unwrap();
        b
    };
    let summary = mcap::Summary::read(&summary_bytes).unwrap().unwrap();
    let last = summary.chunk_indexes.last().unwrap();
    let start = last.chunk_start_offset as usize;
    let mut killed = summary_bytes[..start + last.chunk_length as usize / 2].to_vec();
    placeholder_chunk_header(&mut killed[start..]);
    let (got, err) = stream(&killed);
    assert!(err.is_some());
    assert!(got.len() >= 14 && got.len() <= 21, "{}", got.len());
    assert_eq!(got[..], read_all(&summary_bytes)[..got.len()]);
    std::fs::remove_file(&path).unwrap();
}

/// Overwrites a chunk record's length and header with the placeholders the mcap writer
/// puts there until the chunk is closed (opcode, len = !0, start = end = 0,
/// uncompressed size = !0, crc = !0, compression "", compressed size = !0).
fn placeholder_chunk_header(chunk: &mut [u8]) {
    assert_eq!(chunk[0], 0x06, "a chunk record");
    chunk[1..9].copy_from_slice(&u64::MAX.to_le_bytes());
    chunk[9..25].fill(0);
    chunk[25..33].copy_from_slice(&u64::MAX.to_le_bytes());
    chunk[33..37].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_eq!(&chunk[37..41], &0u32.to_le_bytes(), "no compression");
    chunk[41..49].copy_from_slice(&u64::MAX.to_le_bytes());
}

fn log_then_fail(path: &Path) -> hfmc_sim::Result<()> {
    let mut logger = McapLogger::create(path, &metadata())?;
    for k in 0..3 {
        let d = data(k);
        let frames = d.frames();
        logger.log(&d.sample(&frames))?;
    }
    // An error path: the logger is dropped without finish().
    Err(Error::Log {
        path: path.display().to_string(),
        reason: "simulated failure".into(),
    })
}

#[test]
fn dropped_logger_finishes_the_file() {
    let path = tmp_path("dropped");
    assert!(log_then_fail(&path).is_err());
    let bytes = read(&path);
    validate_crcs(&bytes);
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary written by Drop");
    assert_eq!(summary.stats.unwrap().message_count, 21);
    assert_eq!(summary.metadata_indexes[0].name, "hfmc.run");
    let messages = read_all(&bytes);
    assert_eq!(messages.len(), 21);

    // A logger dropped before any sample still leaves a valid, empty log.
    let path2 = tmp_path("dropped-empty");
    drop(McapLogger::create(&path2, &metadata()).unwrap());
    let bytes = read(&path2);
    validate_crcs(&bytes);
    assert!(read_all(&bytes).is_empty());
    assert_eq!(
        mcap::Summary::read(&bytes).unwrap().unwrap().channels.len(),
        7
    );
    std::fs::remove_file(&path).unwrap();
    std::fs::remove_file(&path2).unwrap();
}

#[test]
fn non_finite_and_misshapen_samples_are_refused_whole() {
    let path = tmp_path("refused");
    let mut logger = McapLogger::create(&path, &metadata()).unwrap();
    let good = data(0);
    let frames = good.frames();
    logger.log(&good.sample(&frames)).unwrap();

    let mut d = data(1);
    d.q[3] = f64::NAN;
    let fr = d.frames();
    match logger.log(&d.sample(&fr)) {
        Err(Error::LogNonFinite {
            topic,
            field,
            value,
        }) => {
            assert_eq!((topic, field.as_str()), ("/hfmc/state", "q[3]"));
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }

    let mut d = data(1);
    d.gap = f64::INFINITY;
    let fr = d.frames();
    let err = logger.log(&d.sample(&fr)).unwrap_err();
    assert_eq!(
        err,
        Error::LogNonFinite {
            topic: "/hfmc/contact",
            field: "gap".into(),
            value: f64::INFINITY
        }
    );
    assert!(err.to_string().contains("gap"), "{err}");

    let d = data(1);
    let mut fr = d.frames();
    fr[2].rotation[3] = f64::NEG_INFINITY;
    let err = logger.log(&d.sample(&fr)).unwrap_err();
    assert!(
        matches!(&err, Error::LogNonFinite { topic: "/tf", field, .. } if field == "transforms[2].rotation.w"),
        "{err:?}"
    );

    let mut d = data(1);
    d.solver.step = f64::NAN;
    let fr = d.frames();
    assert!(matches!(
        logger.log(&d.sample(&fr)),
        Err(Error::LogNonFinite {
            topic: "/hfmc/solver",
            ..
        })
    ));

    for t in [f64::NAN, -1e-3, f64::INFINITY, 1e12] {
        let mut d = data(1);
        d.t = t;
        let fr = d.frames();
        assert!(
            matches!(logger.log(&d.sample(&fr)), Err(Error::LogTime { .. })),
            "t = {t}"
        );
    }

    // Shapes are fixed by the first sample: n = 6, m = 3, f = 3.
    let mut d = data(1);
    d.qd.pop();
    let fr = d.frames();
    assert_eq!(
        logger.log(&d.sample(&fr)).unwrap_err(),
        Error::LogShape {
            topic: "/hfmc/state",
            field: "qd",
            expected: 6,
            got: 5
        }
    );
    let mut d = data(1);
    d.e_u.push(0.0);
    let fr = d.frames();
    assert_eq!(
        logger.log(&d.sample(&fr)).unwrap_err(),
        Error::LogShape {
            topic: "/hfmc/tracking",
            field: "e_u",
            expected: 3,
            got: 4
        }
    );
    let mut d = data(1);
    d.lambda.push(0.0);
    d.lambda_ref.push(0.0);
    let fr = d.frames();
    assert!(matches!(
        logger.log(&d.sample(&fr)),
        Err(Error::LogShape {
            topic: "/hfmc/contact",
            field: "lambda",
            expected: 3,
            got: 4
        })
    ));

    // The logger goes on; refused samples left nothing in the file.
    let d = data(1);
    let fr = d.frames();
    logger.log(&d.sample(&fr)).unwrap();
    logger.finish().unwrap();
    let messages = read_all(&read(&path));
    assert_eq!(messages.len(), 14);
    assert!(messages[..7].iter().all(|m| m.1 == 0 && m.2 == TIMES_NS[0]));
    assert!(messages[7..].iter().all(|m| m.1 == 1 && m.2 == TIMES_NS[1]));
    std::fs::remove_file(&path).unwrap();
}

/// The same messages whatever the compression and chunking; each chunk says how it is
/// compressed, and compression makes the file smaller.
#[test]
fn every_compression_reads_back_the_same_messages() {
    let reference = {
        let p = tmp_path("compression-ref");
        write_log(&p, TIMES.len(), streaming());
        let b = read(&p);
        std::fs::remove_file(&p).unwrap();
        b
    };
    let want = read_all(&reference);
    assert_eq!(want.len(), 7 * TIMES.len());
    for compression in [
        LogCompression::Zstd,
        LogCompression::Lz4,
        LogCompression::None,
    ] {
        for options in [
            LogOptions::default().compression(compression),
            LogOptions::default()
                .compression(compression)
                .samples_per_chunk(1),
            LogOptions::default()
                .compression(compression)
                .chunk_bytes(1),
        ] {
            let path = tmp_path("compression");
            write_log(&path, TIMES.len(), options);
            let bytes = read(&path);
            validate_crcs(&bytes);
            assert_eq!(read_all(&bytes), want, "{options:?}");
            let (streamed, err) = stream(&bytes);
            assert!(err.is_none());
            assert_eq!(streamed, want, "{options:?}");
            let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
            for ci in &summary.chunk_indexes {
                assert_eq!(ci.compression, compression.mcap_name(), "{options:?}");
            }
            let data_chunks = summary.chunk_indexes.len() - 1;
            let expected_chunks = if options.samples_per_chunk == 1 || options.chunk_bytes == 1 {
                TIMES.len()
            } else {
                1
            };
            assert_eq!(data_chunks, expected_chunks, "{options:?}");
            if compression != LogCompression::None && expected_chunks == 1 {
                assert!(bytes.len() < reference.len(), "{compression:?}");
            }
            std::fs::remove_file(&path).unwrap();
        }
    }
    for c in [
        LogCompression::Zstd,
        LogCompression::Lz4,
        LogCompression::None,
    ] {
        assert_eq!(LogCompression::from_name(c.name()), Some(c));
    }
    assert_eq!(LogCompression::from_name("gzip"), None);
    assert_eq!(LogCompression::default(), LogCompression::Zstd);
}

#[test]
fn several_samples_per_chunk_and_run_metadata() {
    let path = tmp_path("chunked");
    write_log(
        &path,
        TIMES.len(),
        LogOptions::default().samples_per_chunk(3),
    );
    let bytes = read(&path);
    validate_crcs(&bytes);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    // schemas, samples 0..3, sample 3
    assert_eq!(summary.chunk_indexes.len(), 3);
    assert_eq!(read_all(&bytes).len(), 7 * TIMES.len());

    let mut meta = RunMetadata::new();
    meta.push("b", "1").push("a", "2").push("b", "3");
    assert_eq!(
        meta.entries(),
        [("b".into(), "3".into()), ("a".into(), "2".into())]
    );
    assert_eq!(meta.get("b"), Some("3"));
    let collected: RunMetadata = [("x", "1")].into_iter().collect();
    assert_eq!(collected.len(), 1);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn frame_pose_from_se3() {
    use hfmc_core::spatial::Se3;
    use nalgebra::{Matrix3, Vector3};
    let a = 0.3f64;
    let rot = Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0);
    let pose = FramePose::from_se3("ee", "link6", &Se3::new(rot, Vector3::new(1.0, 2.0, 3.0)));
    assert_eq!(pose.translation, [1.0, 2.0, 3.0]);
    let [x, y, z, w] = pose.rotation;
    let want = [0.0, 0.0, (a / 2.0).sin(), (a / 2.0).cos()];
    for (g, e) in [x, y, z, w].iter().zip(want) {
        assert!((g - e).abs() < 1e-15, "{:?}", pose.rotation);
    }
}

#[test]
fn create_in_missing_directory_is_a_log_error() {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("no/such/dir/x.mcap");
    match McapLogger::create(&path, &metadata()) {
        Err(Error::Log { path: p, reason }) => {
            assert!(p.contains("x.mcap"));
            assert!(!reason.is_empty());
        }
        other => panic!("{other:?}"),
    }
}
