//! The size of a simulation's log (docs/mcap-log.md, "Size") at the default output rate
//! (`output_dt` = 1 ms) and default options (zstd chunks, meshes embedded): a 10 s UR5
//! raster (the task of `examples/ur5_raster.py`) is under 20 MB, and so is the Panda's
//! whole task (9.3 s, its 10.6 MB of COLLADA meshes embedded); the paper run's is measured.
//! Each size is printed, with the same run's size in lz4 and uncompressed
//! (`cargo test --release -p hfmc-sim --test log_size -- --nocapture`). Each log is read
//! back with the `mcap` crate: every chunk zstd, every message there, every mesh embedded,
//! every `/robot` entity on a frame that `/tf` publishes.
//!
//! The UR5 and Panda runs need EXAMPLE_ROBOT_DATA_DIR (skipped with a note without it).

use crate::common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use hfmc_core::Model;
use hfmc_core::urdf::{UrdfOptions, from_urdf_str};
use hfmc_sim::log::scene::{TOPIC_JOINT_STATES, TOPIC_ROBOT, TOPIC_SCENE};
use hfmc_sim::log::{LogCompression, LogOptions, TOPIC_TF};
use hfmc_sim::result::SimResult;
use hfmc_sim::scenarios::PolishSphere;
use hfmc_sim::simulate::{self, SimOptions};
use hfmc_sim::task::{Task, TaskWrench};
use nalgebra::Vector6;
use serde_json::Value;

use common::robots::with_tool;
use common::tasks::{panda_sphere_task, ur5_raster_task};

const MB: f64 = 1e6;

/// The robots folder of example-robot-data, or `None` (the UR5 and Panda tests skip).
fn robots_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("EXAMPLE_ROBOT_DATA_DIR").map(PathBuf::from);
    if dir.is_none() {
        eprintln!("EXAMPLE_ROBOT_DATA_DIR is not set: skipping the UR5 and Panda log sizes");
    }
    dir
}

/// `task` with its robot loaded again with the URDF's meshes found: the fixture loads the
/// URDF from text, where `package://example-robot-data/…` resolves through `package_dirs`
/// (the folder above `example-robot-data/`). The dynamics are the fixture's.
fn with_meshes(
    mut task: Task,
    robots: &Path,
    urdf: &str,
    tool: (&str, f64, f64),
    lock: &[(&str, f64)],
) -> Task {
    let xml = std::fs::read_to_string(robots.join(urdf)).unwrap();
    let (parent, offset, mass) = tool;
    let r: f64 = if parent == "tool0" { 0.05 } else { 0.04 };
    let xml = with_tool(
        &xml,
        parent,
        "disc",
        [0.0, 0.0, offset],
        [std::f64::consts::PI, 0.0, 0.0],
        mass,
        [0.0, 0.0, 0.01],
        [mass * r * r / 4.0, mass * r * r / 4.0, mass * r * r / 2.0],
    );
    let share = robots
        .parent()
        .and_then(Path::parent)
        .expect("EXAMPLE_ROBOT_DATA_DIR is …/share/example-robot-data/robots");
    let options = UrdfOptions {
        lock_joints: lock.iter().map(|(n, q)| (n.to_string(), *q)).collect(),
        package_dirs: vec![share.to_path_buf()],
        ..UrdfOptions::default()
    };
    let model: Model = from_urdf_str(&xml, &options).unwrap();
    assert_eq!(model.dof(), task.model.dof());
    assert!(
        model.visuals().iter().any(|v| matches!(
            &v.geometry,
            hfmc_core::model::VisualGeometry::Mesh { path: Some(_), .. }
        )),
        "{urdf}: its meshes are found"
    );
    task.model = model;
    task
}

/// What a log holds, read back with the `mcap` crate.
struct Log {
    bytes: usize,
    messages: BTreeMap<String, usize>,
    chunk_compressions: BTreeSet<String>,
    /// (embedded bytes, models referenced by URL)
    meshes: (usize, usize),
}

/// Writes `r`'s log with the default options, prints its size and reads it back: every
/// `/robot` entity on a `/tf` frame (or `world`), `/joint_states` at every sample.
fn save_and_read(name: &str, r: &SimResult) -> Log {
    let path = std::env::temp_dir().join(format!("hfmc-size-{name}-{}.mcap", std::process::id()));
    r.save_mcap(&path).unwrap();
    let data = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&data).unwrap().unwrap();
    let chunk_compressions = summary
        .chunk_indexes
        .iter()
        .map(|c| c.compression.clone())
        .collect();
    let uncompressed: u64 = summary
        .chunk_indexes
        .iter()
        .map(|c| c.uncompressed_size)
        .sum();
    let mut messages: BTreeMap<String, usize> = BTreeMap::new();
    let mut topic_bytes: BTreeMap<String, usize> = BTreeMap::new();
    let mut tf_frames: BTreeSet<String> = ["world".to_string()].into();
    let mut robot: Option<Value> = None;
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        *messages.entry(m.channel.topic.clone()).or_default() += 1;
        *topic_bytes.entry(m.channel.topic.clone()).or_default() += m.data.len();
        if m.channel.topic == TOPIC_TF && tf_frames.len() == 1 {
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            for tr in v["transforms"].as_array().unwrap() {
                tf_frames.insert(tr["child_frame_id"].as_str().unwrap().to_string());
            }
        }
        if m.channel.topic == TOPIC_ROBOT {
            robot = Some(serde_json::from_slice(&m.data).unwrap());
        }
    }
    let robot = robot.expect("one /robot message");
    let mut meshes = (0, 0);
    for e in robot["entities"].as_array().unwrap() {
        let frame = e["frame_id"].as_str().unwrap();
        assert!(
            tf_frames.contains(frame),
            "{name}: /robot on {frame}, not a /tf frame"
        );
        assert_eq!(e["frame_locked"], Value::Bool(true));
        for model in e["models"].as_array().unwrap() {
            let data = model["data"].as_str().unwrap();
            if data.is_empty() {
                meshes.1 += 1;
            } else {
                // base64: 4 characters per 3 bytes, padded
                meshes.0 +=
                    data.len() / 4 * 3 - data.bytes().rev().take_while(|&b| b == b'=').count();
            }
        }
    }
    assert_eq!(messages[TOPIC_JOINT_STATES], r.len(), "{name}");
    assert_eq!(messages[TOPIC_ROBOT], 1, "{name}");
    println!(
        "{name}: {} samples ({:.3} s, output_dt {} s) → {:.2} MB ({:.1} MB of messages, zstd \
         ×{:.1}); /scene {} messages; meshes {:.2} MB embedded, {} by URL",
        r.len(),
        r.t[r.len() - 1],
        r.t[1] - r.t[0],
        data.len() as f64 / MB,
        uncompressed as f64 / MB,
        uncompressed as f64 / data.len() as f64,
        messages[TOPIC_SCENE],
        meshes.0 as f64 / MB,
        meshes.1,
    );
    let mut by_topic: Vec<(usize, String)> = topic_bytes.into_iter().map(|(t, b)| (b, t)).collect();
    by_topic.sort_unstable_by(|a, b| b.cmp(a));
    let by_topic: Vec<String> = by_topic
        .iter()
        .map(|(b, t)| format!("{t} {:.1}", *b as f64 / MB))
        .collect();
    println!("{name}: MB of messages by topic: {}", by_topic.join(", "));
    // the same run in the other compressions (printed for the docs)
    let mut others = String::new();
    for c in [LogCompression::Lz4, LogCompression::None] {
        r.save_mcap_with_options(&path, LogOptions::default().compression(c))
            .unwrap();
        let size = std::fs::metadata(&path).unwrap().len();
        others += &format!(", {} {:.2} MB", c.name(), size as f64 / MB);
        if c == LogCompression::None {
            assert!(
                data.len() as u64 * 3 < size,
                "{name}: zstd shrinks the log threefold"
            );
        }
    }
    if std::env::var_os("HFMC_KEEP_LOG").is_none() {
        std::fs::remove_file(&path).ok();
    }
    println!("{name}: zstd {:.2} MB{others}", data.len() as f64 / MB);
    Log {
        bytes: data.len(),
        messages,
        chunk_compressions,
        meshes,
    }
}

#[test]
fn a_10_s_ur5_raster_log_at_the_default_rate_is_under_20_mb() {
    let Some(robots) = robots_dir() else { return };
    let task = with_meshes(
        ur5_raster_task().unwrap(),
        &robots,
        "ur_description/urdf/ur5_robot.urdf",
        ("tool0", 0.02, 1.0),
        &[],
    );
    let opts = SimOptions {
        t_end: Some(10.0),
        ..SimOptions::default()
    };
    assert_eq!(opts.output_dt, simulate::DEFAULT_OUTPUT_DT);
    assert_eq!(opts.output_dt, 1e-3);
    let r = simulate::simulate(&task, &opts).unwrap();
    assert_eq!(r.len(), 10_001);
    let log = save_and_read("ur5_raster 10 s", &r);
    assert_eq!(log.chunk_compressions, ["zstd".to_string()].into());
    assert_eq!(log.messages[TOPIC_TF], 10_001);
    assert_eq!(log.messages[TOPIC_SCENE], 501, "50 Hz over 10 s, both ends");
    assert_eq!(log.meshes.1, 0, "every UR5 mesh embedded");
    assert!(log.meshes.0 > 6_000_000, "the UR5's 6.7 MB of COLLADA");
    assert!(log.bytes < 20_000_000, "{} bytes", log.bytes);
}

#[test]
fn the_panda_log_embeds_its_meshes() {
    let Some(robots) = robots_dir() else { return };
    let task = with_meshes(
        panda_sphere_task(TaskWrench::Constant(Vector6::new(
            0.0, 0.0, 10.0, 0.0, 0.0, 0.0,
        )))
        .unwrap(),
        &robots,
        "panda_description/urdf/panda.urdf",
        ("panda_hand", 0.12, 0.5),
        &[("panda_finger_joint1", 0.02), ("panda_finger_joint2", 0.02)],
    );
    let r = simulate::simulate(&task, &SimOptions::default()).unwrap();
    let log = save_and_read("panda_sphere", &r);
    assert_eq!(log.chunk_compressions, ["zstd".to_string()].into());
    assert_eq!(
        log.meshes.1, 0,
        "every Panda mesh embedded, none by file:// URL"
    );
    assert!(log.meshes.0 > 10_000_000, "the Panda's 10.6 MB of COLLADA");
    // its whole task (9.3 s at 1 ms, 7 joints, 10.6 MB of meshes) under 20 MB too
    assert_eq!(r.len(), 9300);
    assert!(log.bytes < 20_000_000, "{} bytes", log.bytes);
    // and so would 10 s of it be: the same per-sample bytes over 10 001 samples, the
    // meshes once (an upper bound: the meshes' compressed share is taken as nothing)
    let ten_s = log.bytes as f64 * 10_001.0 / 9300.0;
    println!("panda_sphere scaled to 10 s: ≤ {:.2} MB", ten_s / MB);
    assert!(ten_s < 20e6, "{ten_s} bytes for 10 s");
}

#[test]
fn the_paper_run_log() {
    let r = PolishSphere::default().run().unwrap();
    assert_eq!(r.len(), 3001);
    let log = save_and_read("paper run (3 s)", &r);
    assert_eq!(log.chunk_compressions, ["zstd".to_string()].into());
    assert_eq!(log.meshes, (0, 0), "the paper arm has no meshes");
    // 3001 samples of a 6-joint arm without meshes: well under the UR5's 10 s
    assert!(log.bytes < 5_000_000, "{} bytes", log.bytes);
}
