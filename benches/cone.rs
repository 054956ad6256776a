//! Wrench-cone projection benchmarks for the paper's disc-on-sphere cone (m = 3,
//! tan α = 0.050063): `project_wrench/inside` (λ_d already in the cone: margin check and copy,
//! no solver call) and `project_wrench/outside` (a Clarabel solve on the reused projector),
//! plus `cone_margin/sphere`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_core::cone::{ProjectorOptions, WrenchCone, WrenchProjector, cone_margin};

fn bench(c: &mut Criterion) {
    let cone = WrenchCone::disc_on_sphere(0.050063).unwrap();
    // Default options but a 1 s time limit: on a loaded machine a descheduled sample can exceed
    // the default 1 ms and come back `MaxTime`, which would abort the benchmark.
    let opts = ProjectorOptions {
        time_limit: 1.0,
        ..Default::default()
    };
    let mut p = WrenchProjector::new(cone.clone(), opts).unwrap();
    let mut out = [0.0; 3];
    let inside = [10.0, 0.2, -0.3];
    let outside = [10.0, 1.0, -0.5];
    c.bench_function("project_wrench/inside", |b| {
        b.iter(|| p.project_into(black_box(&inside), &mut out).unwrap())
    });
    c.bench_function("project_wrench/outside", |b| {
        b.iter(|| p.project_into(black_box(&outside), &mut out).unwrap())
    });
    c.bench_function("cone_margin/sphere", |b| {
        b.iter(|| cone_margin(&cone, black_box(&outside)).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
