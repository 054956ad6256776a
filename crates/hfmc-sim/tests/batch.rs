//! Tests of `hfmc_sim::batch`: parallel variants of the polishing run, in input order,
//! bit for bit equal to the runs made alone, each failing on its own.
//!
//! Kept short (0.1 s of simulated time, `Recording::States`): in a debug build a run of the
//! full 3 s takes a while.

use std::ops::ControlFlow;
use std::sync::Mutex;

use hfmc_sim::batch::{BatchOptions, gain_sweep, run_batch, run_batch_until, sweep};
use hfmc_sim::result::SimResult;
use hfmc_sim::scenarios::{ControllerKind, IntegratorKind, PolishSphere, Recording};
use hfmc_sim::{Error, RunFailure};

fn short() -> PolishSphere {
    PolishSphere {
        t_end: 0.1,
        recording: Recording::States,
        ..PolishSphere::default()
    }
}

/// Everything but the wall-clock time.
fn assert_same(a: &SimResult, b: &SimResult) {
    assert_eq!(a.t, b.t);
    assert_eq!(a.q.width, b.q.width);
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.q.data), bits(&b.q.data));
    assert_eq!(bits(&a.qd.data), bits(&b.qd.data));
    assert_eq!(a.solver, b.solver);
    assert_eq!(a.metadata, b.metadata);
    assert_eq!(
        (
            a.stats.steps,
            a.stats.rejected,
            a.stats.rhs_evals,
            a.stats.restarts
        ),
        (
            b.stats.steps,
            b.stats.rejected,
            b.stats.rhs_evals,
            b.stats.restarts
        )
    );
}

#[test]
fn batch_equals_the_runs_alone_in_order_and_reports_progress() {
    let base = short();
    let variants = vec![
        PolishSphere {
            controller: ControllerKind::AugmentedPd,
            ..base.clone()
        },
        PolishSphere {
            integrator: IntegratorKind::Rk45,
            gamma: 2.0,
            ..base.clone()
        },
        PolishSphere {
            plant_disc_mass: 2.2,
            kp: 20.0,
            kd: 2.0 * 20f64.sqrt(),
            ..base.clone()
        },
    ];
    let calls = Mutex::new(Vec::new());
    let results = run_batch(
        &variants,
        &BatchOptions { threads: Some(2) },
        |done, total| {
            calls.lock().unwrap().push((done, total));
        },
    );
    assert_eq!(results.len(), variants.len());
    for (config, got) in variants.iter().zip(&results) {
        let alone = config.run().expect("the variant runs alone");
        let got = got.as_ref().expect("the variant runs in the batch");
        assert_same(got, &alone);
        assert_eq!(got.metadata, config.metadata());
        assert_eq!(got.len(), 101);
    }
    // the variants differ from each other
    let q_end = |r: &SimResult| r.q.row(r.len() - 1).to_vec();
    let ends: Vec<Vec<f64>> = results.iter().map(|r| q_end(r.as_ref().unwrap())).collect();
    assert_ne!(ends[0], ends[1]);
    assert_ne!(ends[1], ends[2]);
    assert_eq!(calls.into_inner().unwrap(), vec![(1, 3), (2, 3), (3, 3)]);
}

#[test]
fn a_failing_variant_fails_alone() {
    let base = PolishSphere {
        t_end: 0.05,
        ..short()
    };
    let variants = vec![
        base.clone(),
        PolishSphere {
            rtol: -1.0,
            ..base.clone()
        },
        PolishSphere {
            atol: 1e-5,
            ..base.clone()
        },
        // so stiff that the step size underflows at once: the integrator gives up
        PolishSphere {
            gamma: 1e300,
            ..base.clone()
        },
    ];
    let count = Mutex::new(0usize);
    let results = run_batch(&variants, &BatchOptions::default(), |done, total| {
        assert_eq!(total, 4);
        let mut c = count.lock().unwrap();
        *c += 1;
        assert_eq!(done, *c);
    });
    assert_eq!(*count.lock().unwrap(), 4);
    assert!(results[0].is_ok());
    match &results[1] {
        Err(RunFailure {
            error: Error::Core(hfmc_core::Error::InvalidParameter { what, .. }),
            partial,
        }) => {
            assert_eq!(what, "rtol");
            // the set-up failed: nothing was recorded
            assert!(partial.is_empty());
        }
        other => panic!("expected an InvalidParameter error for rtol, got {other:?}"),
    }
    assert_same(results[2].as_ref().unwrap(), &variants[2].run().unwrap());
    match &results[3] {
        Err(RunFailure {
            error: Error::Integration { reason },
            partial,
        }) => {
            assert!(reason.contains("aborted at t = 0"), "{reason}");
            assert_eq!(partial.t, [0.0]);
            assert_eq!(
                partial.q.row(0),
                variants[3].prepare().unwrap().initial_state()[..6].to_vec()
            );
        }
        other => panic!("expected an integration failure with its partial record, got {other:?}"),
    }
}

#[test]
fn one_thread_and_helpers() {
    let variants = gain_sweep(
        &PolishSphere {
            t_end: 0.02,
            ..short()
        },
        &[5.0, 10.0],
    );
    assert_eq!((variants[1].kp, variants[1].kd), (10.0, 2.0 * 10f64.sqrt()));
    // kp = 10 with the critically damped kd is the default configuration
    assert_eq!(
        variants[1],
        PolishSphere {
            t_end: 0.02,
            ..short()
        }
    );
    let results = run_batch(&variants, &BatchOptions { threads: Some(1) }, |_, _| {});
    for (c, r) in variants.iter().zip(&results) {
        assert_same(r.as_ref().unwrap(), &c.run().unwrap());
    }
    let tols = sweep(&short(), [1e-4, 1e-8], |c, tol| {
        c.rtol = tol;
        c.atol = tol;
    });
    assert_eq!((tols[0].rtol, tols[1].atol), (1e-4, 1e-8));
}

#[test]
fn stopping_early_skips_the_variants_not_started() {
    let variants = vec![
        PolishSphere {
            t_end: 0.01,
            ..short()
        };
        4
    ];
    let calls = Mutex::new(0usize);
    let results = run_batch_until(&variants, &BatchOptions { threads: Some(1) }, |done, _| {
        *calls.lock().unwrap() += 1;
        if done == 2 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    assert_eq!(*calls.lock().unwrap(), 2);
    assert_eq!(results.len(), 4);
    assert!(results[0].as_ref().unwrap().is_ok() && results[1].as_ref().unwrap().is_ok());
    assert!(results[2].is_none() && results[3].is_none());
}
