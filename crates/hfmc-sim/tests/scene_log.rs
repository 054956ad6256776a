//! The scene channels of a simulation's log (`docs/mcap-log.md`, "Scene"), read back with
//! the `mcap` crate: rates, entities and what they draw for the paper's run. (Every message
//! is validated against Foxglove's published schemas in `python/tests/test_scene_log.py`.)

use std::collections::BTreeMap;

use hfmc_sim::log::scene::{SCENE_PERIOD, TOPIC_JOINT_STATES, TOPIC_ROBOT, TOPIC_SCENE};
use hfmc_sim::scenarios::PolishSphere;
use serde_json::Value;

#[test]
fn the_paper_run_log_draws_arm_sphere_paths_and_force() {
    let r = PolishSphere {
        t_end: 0.2,
        ..Default::default()
    }
    .run()
    .unwrap();
    let path = std::env::temp_dir().join(format!("hfmc-scene-{}.mcap", std::process::id()));
    r.save_mcap(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).ok();
    let mut by_topic: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap().name.clone();
        let expected = match m.channel.topic.as_str() {
            TOPIC_SCENE | TOPIC_ROBOT => "foxglove.SceneUpdate",
            TOPIC_JOINT_STATES => "foxglove.JointStates",
            _ => schema.as_str(),
        };
        assert_eq!(schema, expected, "{}", m.channel.topic);
        by_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, serde_json::from_slice(&m.data).unwrap()));
    }
    let k = r.len();
    assert_eq!(by_topic[TOPIC_JOINT_STATES].len(), k);
    let js = &by_topic[TOPIC_JOINT_STATES][k - 1].1["joints"];
    assert_eq!(js.as_array().unwrap().len(), 6);
    assert_eq!(js[2]["position"].as_f64().unwrap(), r.q.row(k - 1)[2]);
    assert_eq!(js[2]["effort"].as_f64().unwrap(), r.tau.row(k - 1)[2]);

    // /robot once: a stick figure (no URDF visuals) and the disc on the tool frame, locked
    let robot = &by_topic[TOPIC_ROBOT];
    assert_eq!(robot.len(), 1);
    let entities = robot[0].1["entities"].as_array().unwrap();
    let spheres: usize = entities
        .iter()
        .map(|e| e["spheres"].as_array().unwrap().len())
        .sum();
    assert_eq!(spheres, 6, "one per joint");
    assert!(
        entities
            .iter()
            .all(|e| e["frame_locked"] == Value::Bool(true))
    );
    let disc = entities.iter().find(|e| e["frame_id"] == "ee").unwrap();
    let size = &disc["cylinders"][0]["size"];
    assert_eq!(
        size["x"].as_f64().unwrap(),
        2.0 * 0.02,
        "the paper's rim radius"
    );

    // /scene: 50 Hz over 0.2 s (11 messages), the sphere in the first
    let scene = &by_topic[TOPIC_SCENE];
    assert_eq!(scene.len(), (0.2 / SCENE_PERIOD).round() as usize + 1);
    let first = scene[0].1["entities"].as_array().unwrap();
    let surface = first.iter().find(|e| e["id"] == "surface").unwrap();
    let sphere = &surface["spheres"][0];
    assert_eq!(sphere["size"]["x"].as_f64().unwrap(), 0.8);
    assert_eq!(sphere["pose"]["position"]["z"].as_f64().unwrap(), 0.2);
    // the force arrow: 0.01 m per newton of |ρ|
    let last = scene.last().unwrap();
    assert_eq!(last.0, (r.t[k - 1] * 1e9).round() as u64);
    let arrow = last.1["entities"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["id"] == "contact_force")
        .unwrap()["arrows"][0]
        .clone();
    let length = arrow["shaft_length"].as_f64().unwrap() + arrow["head_length"].as_f64().unwrap();
    let f = r.force.row(k - 1);
    let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    // 1e-12: the sum of the shaft and head lengths rounds once
    assert!((length - 0.01 * norm).abs() < 1e-12, "{length} vs {norm}");
}
