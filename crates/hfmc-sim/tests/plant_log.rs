//! The MCAP log of a plant run with a lift-off (issue 9): `/hfmc/events` holds the
//! lift-off and touch-down at their own times, `/hfmc/contact` the contact state, force mode,
//! measured wrench and friction, `/hfmc/torque` the applied torque — read back with the
//! `mcap` crate and compared with the record.

use crate::common;

use hfmc_sim::plant::{ContactModel, EventKind, Plant};
use hfmc_sim::simulate::{SimOptions, simulate};
use hfmc_sim::task::Task;
use nalgebra::Vector3;
use serde_json::Value;

/// 20 N, −5 N on [0.1, 0.2) s (the tool lifts off), 20 N again (it lands).
fn task() -> Task {
    common::cartesian::task(Vector3::new(0.02, 0.01, 0.0), 0.1..0.2)
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn plant_run_logs_events_contact_state_and_sensor() {
    let options = SimOptions {
        plant: Some(Plant {
            contact: ContactModel::Unilateral,
            ..Plant::default()
        }),
        control_rate: Some(1000.0),
        t_end: Some(0.6),
        output_dt: 0.01,
        ..SimOptions::default()
    };
    let r = simulate(&task(), &options).unwrap();
    assert_eq!(r.events.len(), 2, "{:?}", r.events);
    assert_eq!(r.events[0].kind, EventKind::LiftOff);
    assert!(r.contact_state.contains(&0), "no sample in flight");
    assert!(r.has_plant_record());

    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("plant_log-{}.mcap", std::process::id()));
    r.save_mcap(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let events_channel = summary
        .channels
        .values()
        .find(|c| c.topic == "/hfmc/events")
        .expect("/hfmc/events channel");
    assert_eq!(events_channel.schema.as_ref().unwrap().name, "hfmc.Event");

    let mut events = Vec::new();
    let mut contact = Vec::new();
    let mut torque = Vec::new();
    let mut last_time = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        // every message, events included, in time order in the file
        assert!(m.log_time >= last_time, "{} out of order", m.channel.topic);
        last_time = m.log_time;
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        match m.channel.topic.as_str() {
            "/hfmc/events" => events.push((m.log_time, m.sequence, v)),
            "/hfmc/contact" => contact.push(v),
            "/hfmc/torque" => torque.push(v),
            _ => {}
        }
    }
    assert_eq!(events.len(), r.log_events().len());
    let plant_events: Vec<_> = events
        .iter()
        .filter(|(_, _, v)| v["kind"] != "mode")
        .collect();
    assert_eq!(plant_events.len(), 2);
    for ((ns, _, v), e) in plant_events.iter().zip(&r.events) {
        assert_eq!(*ns, (e.t * 1e9).round() as u64);
        assert_eq!(v["t"].as_f64().unwrap(), e.t);
        assert_eq!(v["kind"], e.kind.name());
        assert_eq!(
            v["normal_rate_before"].as_f64().unwrap(),
            e.normal_rate_before
        );
        assert_eq!(
            v["normal_rate_after"].as_f64().unwrap(),
            e.normal_rate_after
        );
        let keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
        assert_eq!(keys.len(), 4, "{keys:?}");
    }
    for (k, (_, seq, _)) in events.iter().enumerate() {
        assert_eq!(*seq as usize, k);
    }

    assert_eq!(contact.len(), r.len());
    for (i, c) in contact.iter().enumerate() {
        assert_eq!(c["state"].as_u64().unwrap(), u64::from(r.contact_state[i]));
        assert_eq!(
            c["force_mode"].as_u64().unwrap(),
            u64::from(r.force_mode[i])
        );
        assert_eq!(numbers(&c["measured_wrench"]), r.measured_wrench.row(i));
        assert_eq!(numbers(&c["friction"]), r.friction_force.row(i));
        if r.contact_state[i] == 0 {
            assert!(c["cone_margin"].is_null(), "cone margin in flight: {c}");
        } else {
            assert_eq!(c["cone_margin"].as_f64().unwrap(), r.cone_margin[i]);
        }
        assert_eq!(numbers(&torque[i]["applied"]), r.tau_applied.row(i));
    }
    std::fs::remove_file(&path).unwrap();
}
