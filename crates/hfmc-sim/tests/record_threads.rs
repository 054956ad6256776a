//! The full recording on several threads (`SimOptions::record_threads`): bit for bit the
//! record of one thread — the paper run (a task's own joint reference, made again by its
//! factory for each thread), a UR5 task (IK reference, copied), a plant that is not the
//! controller's model — and, when a sample fails, the same error and the same partial
//! record.

use crate::common;

use std::sync::Arc;

use hfmc_core::perturb::{RelativeAmounts, perturb};
use hfmc_sim::result::SimResult;
use hfmc_sim::scenarios::PolishSphere;
use hfmc_sim::simulate::{SimOptions, prepare};
use hfmc_sim::task::TaskWrench;
use hfmc_sim::{Task, simulate};
use nalgebra::Vector6;

fn paper(t_end: f64) -> (Task, SimOptions) {
    let cfg = PolishSphere {
        t_end,
        ..Default::default()
    };
    cfg.task().unwrap()
}

/// Runs `task` with `threads` recording threads (the wall time zeroed).
fn run(task: &Task, options: &SimOptions, threads: usize) -> SimResult {
    let o = SimOptions {
        record_threads: threads,
        ..options.clone()
    };
    let mut r = simulate(task, &o).unwrap();
    r.stats.wall_s = 0.0;
    r
}

/// The failure of `task` with `threads` recording threads (the wall time zeroed).
fn failure(task: &Task, options: &SimOptions, threads: usize) -> hfmc_sim::RunFailure {
    let o = SimOptions {
        record_threads: threads,
        ..options.clone()
    };
    let mut f = simulate(task, &o).unwrap_err();
    f.partial.stats.wall_s = 0.0;
    f
}

fn assert_same_for_threads(task: &Task, options: &SimOptions, threads: &[usize]) {
    let serial = run(task, options, 1);
    assert!(serial.tau.rows() == serial.len() && serial.len() > 100);
    for &k in threads {
        let r = run(task, options, k);
        assert!(r == serial, "{k} recording threads differ from one");
    }
}

#[test]
fn the_paper_run_records_the_same_on_any_number_of_threads() {
    let (task, options) = paper(0.75);
    // 3 threads: blocks of 250 and 251 samples; 0: the automatic choice; 40: blocks of 18–19
    assert_same_for_threads(&task, &options, &[2, 3, 0, 40]);
}

#[test]
fn a_ur5_task_records_the_same_on_several_threads() {
    let Some(task) = common::tasks::ur5_raster_task() else {
        return;
    };
    let options = SimOptions {
        t_end: Some(0.6),
        ..SimOptions::default()
    };
    assert_same_for_threads(&task, &options, &[2, 4]);
}

#[test]
fn a_plant_other_than_the_model_records_the_same_on_several_threads() {
    let (task, options) = paper(0.5);
    let plant = perturb(&task.model, &RelativeAmounts::mass(0.2)).unwrap();
    let record = |threads: usize| {
        let o = SimOptions {
            record_threads: threads,
            ..options.clone()
        };
        let mut r = prepare(&task, &o, Some(plant.clone()))
            .unwrap()
            .run()
            .unwrap();
        r.stats.wall_s = 0.0;
        r
    };
    let serial = record(1);
    // the model error shows: λ is not λ_d
    let dl = serial
        .lam
        .data
        .iter()
        .zip(&serial.lam_ref.data)
        .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(dl > 1e-3, "max |λ − λ_d| = {dl}");
    assert!(record(3) == serial);
}

/// The paper's 20 N, failing at the time `bad` only (an output time, which the integrator
/// never evaluates).
fn failing_at(bad: f64) -> TaskWrench {
    TaskWrench::Function(Arc::new(move |t: f64| {
        if t == bad {
            Err(hfmc_sim::Error::Path {
                reason: format!("no wrench at t = {t}"),
            })
        } else {
            Ok(Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0))
        }
    }))
}

#[test]
fn a_failing_sample_gives_the_same_error_and_partial_record_on_several_threads() {
    let (mut task, options) = paper(0.5);
    // the wrench fails at one output time only, which the integrator never evaluates
    let bad = 321.0 * 1e-3;
    task.wrench = failing_at(bad);
    let outcome = |threads: usize| failure(&task, &options, threads);
    let serial = outcome(1);
    assert!(serial.error.to_string().contains("no wrench at t = 0.321"));
    // every sample before the failing one, and its states
    assert_eq!(serial.partial.tau.rows(), 321);
    assert_eq!(serial.partial.len(), 322);
    for k in [2, 3, 7] {
        let f = outcome(k);
        assert_eq!(f.error.to_string(), serial.error.to_string(), "{k} threads");
        assert!(f.partial == serial.partial, "{k} threads: partial record");
    }
}

#[test]
fn an_integration_that_aborts_records_the_same_on_several_threads() {
    let (mut task, options) = paper(0.5);
    // the wrench fails from t = 0.3005 on (between output samples): the integration aborts
    task.wrench = TaskWrench::Function(Arc::new(|t: f64| {
        if t >= 0.3005 {
            Err(hfmc_sim::Error::Path {
                reason: "no wrench after 0.3005 s".into(),
            })
        } else {
            Ok(Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0))
        }
    }));
    let outcome = |threads: usize| failure(&task, &options, threads);
    let serial = outcome(1);
    assert!(
        serial.error.to_string().contains("aborted"),
        "{}",
        serial.error
    );
    let k = serial.partial.len();
    assert!(k > 250 && k <= 301, "{k} samples");
    assert_eq!(serial.partial.tau.rows(), k);
    for threads in [2, 5] {
        let f = outcome(threads);
        assert_eq!(f.error.to_string(), serial.error.to_string());
        assert!(
            f.partial == serial.partial,
            "{threads} threads: partial record"
        );
    }
}

#[test]
fn the_automatic_count_is_one_thread_for_short_runs_and_inside_a_pool() {
    use hfmc_sim::simulate::record_threads;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    assert_eq!(record_threads(0), 1);
    assert_eq!(record_threads(999), 1);
    assert_eq!(record_threads(1000), cores.min(2));
    assert_eq!(record_threads(1_000_000), cores);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    assert_eq!(pool.install(|| record_threads(1_000_000)), 1);
}

/// `simulate` pages in the result's storage on another thread beside the set-up where the
/// run has at least 1000 output samples and a core to spare: its record is bit for bit
/// that of `prepare` + `run`, which do not (states only and full, the paper run through
/// `PolishSphere::run` too, a UR5 task, a plant run, a failing sample).
#[test]
fn simulate_records_the_same_as_prepare_and_run_with_its_storage_paged_in_beside_the_set_up() {
    let plain = |task: &Task, o: &SimOptions| {
        let mut r = prepare(task, o, None).unwrap().run().unwrap();
        r.stats.wall_s = 0.0;
        r
    };
    let check = |task: &Task, o: &SimOptions| {
        let mut r = simulate(task, o).unwrap();
        r.stats.wall_s = 0.0;
        assert!(
            r.len() >= 1000,
            "{} samples: too few for the paging",
            r.len()
        );
        assert!(r == plain(task, o));
    };
    let (task, options) = paper(1.2);
    check(&task, &options);
    let states = SimOptions {
        recording: hfmc_sim::scenarios::Recording::States,
        ..options.clone()
    };
    check(&task, &states);
    let sampled = SimOptions {
        control_rate: Some(1000.0),
        integrator: hfmc_sim::simulate::IntegratorKind::Rk23,
        ..options.clone()
    };
    check(&task, &sampled);
    let cfg = PolishSphere {
        t_end: 1.2,
        ..Default::default()
    };
    let mut a = cfg.run().unwrap();
    let mut b = cfg.prepare().unwrap().run().unwrap();
    (a.stats.wall_s, b.stats.wall_s) = (0.0, 0.0);
    assert!(a == b, "PolishSphere::run");
    // a failing sample: the same error and partial record
    let mut bad_task = task.clone();
    let bad = 1111.0 * 1e-3;
    bad_task.wrench = failing_at(bad);
    let mut f = simulate(&bad_task, &options).unwrap_err();
    let mut g = prepare(&bad_task, &options, None)
        .unwrap()
        .run()
        .unwrap_err();
    (f.partial.stats.wall_s, g.partial.stats.wall_s) = (0.0, 0.0);
    assert_eq!(f.error.to_string(), g.error.to_string());
    assert_eq!(f.partial.tau.rows(), 1111);
    assert!(f.partial == g.partial, "partial record");
    if let Some(ur5) = common::tasks::ur5_raster_task() {
        let o = SimOptions {
            t_end: Some(1.2),
            ..SimOptions::default()
        };
        check(&ur5, &o);
    }
}
