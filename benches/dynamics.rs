//! Dynamics benchmarks: `rnea/<robot>`, `crba/<robot>`, `coriolis/<robot>`,
//! `jacobian/<robot>` (body-frame Jacobian of the tool frame), plus `aba`-style forward
//! dynamics, for the paper arm, the UR5 and the Panda.

mod common;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_core::Data;
use hfmc_core::algorithms::*;

fn bench(c: &mut Criterion) {
    for r in common::robots() {
        let m = &r.model;
        let (q, v, a) = common::state(m.dof(), 42);
        let mut d = Data::new(m);
        c.bench_function(&format!("rnea/{}", r.name), |b| {
            b.iter(|| {
                rnea(m, &mut d, black_box(&q), black_box(&v), black_box(&a)).unwrap();
            })
        });
        c.bench_function(&format!("crba/{}", r.name), |b| {
            b.iter(|| {
                mass_matrix(m, &mut d, black_box(&q)).unwrap();
            })
        });
        c.bench_function(&format!("coriolis/{}", r.name), |b| {
            b.iter(|| {
                coriolis_matrix(m, &mut d, black_box(&q), black_box(&v)).unwrap();
            })
        });
        c.bench_function(&format!("jacobian/{}", r.name), |b| {
            b.iter(|| {
                frame_jacobian(m, &mut d, black_box(&q), r.tool).unwrap();
            })
        });
        c.bench_function(&format!("forward_dynamics/{}", r.name), |b| {
            b.iter(|| {
                forward_dynamics(m, &mut d, black_box(&q), black_box(&v), black_box(&a)).unwrap();
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
