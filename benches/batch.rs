//! `run_batch/16_runs_<k>_thread(s)`: 16 paper polishing runs (`docs/polish-sphere.md`,
//! states recorded) through `run_batch` on 1 and on 2 worker threads; the ratio of the two
//! is the batch's parallel speed-up.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_sim::batch::{BatchOptions, run_batch};
use hfmc_sim::scenarios::{PolishSphere, Recording};

fn bench(c: &mut Criterion) {
    let cfg = PolishSphere {
        recording: Recording::States,
        ..Default::default()
    };
    let configs = vec![cfg; 16];
    for (threads, id) in [
        (1, "run_batch/16_runs_1_thread"),
        (2, "run_batch/16_runs_2_threads"),
    ] {
        let options = BatchOptions {
            threads: Some(threads),
        };
        c.bench_function(id, |b| {
            b.iter(|| {
                let out = run_batch(black_box(&configs), &options, |_, _| {});
                assert!(out.iter().all(|r| r.is_ok()));
                black_box(out)
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
