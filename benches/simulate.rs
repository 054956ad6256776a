//! `simulate/polish_sphere`: the whole 3 s polishing run of `docs/polish-sphere.md`
//! (reference and IK set-up, partitions, Adams at 1e-6, states on the 1 ms grid; no
//! logging, no re-evaluation of the outputs). `simulate/polish_sphere_full`: the same run
//! with full recording (controller and contact re-evaluated at every output sample), as
//! the example does (its recording on one thread per core, the automatic choice);
//! `simulate/polish_sphere_full_serial_record`: the same with the recording on the calling
//! thread alone (`record_threads = 1`). `simulate/polish_sphere_integrate`: the
//! integration alone, on a prepared run. `simulate/rhs`: one right-hand-side evaluation.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_sim::scenarios::{PolishSphere, Recording};

fn bench(c: &mut Criterion) {
    let cfg = PolishSphere {
        recording: Recording::States,
        ..Default::default()
    };
    c.bench_function("simulate/polish_sphere", |b| {
        b.iter(|| black_box(cfg.run().unwrap()))
    });
    let full = PolishSphere {
        recording: Recording::Full,
        ..Default::default()
    };
    c.bench_function("simulate/polish_sphere_full", |b| {
        b.iter(|| black_box(full.run().unwrap()))
    });
    let (task, options) = full.task().unwrap();
    let serial = hfmc_sim::SimOptions {
        record_threads: 1,
        ..options
    };
    c.bench_function("simulate/polish_sphere_full_serial_record", |b| {
        b.iter(|| black_box(hfmc_sim::simulate(&task, &serial).unwrap()))
    });
    let mut prepared = cfg.prepare().unwrap();
    c.bench_function("simulate/polish_sphere_integrate", |b| {
        b.iter(|| black_box(prepared.run().unwrap()))
    });
    let mut prepared = cfg.prepare().unwrap();
    let (t, z) = (0.37, prepared.initial_state().to_vec());
    let mut dz = vec![0.0; z.len()];
    c.bench_function("simulate/rhs", |b| {
        b.iter(|| prepared.rhs(black_box(t), black_box(&z), &mut dz).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
