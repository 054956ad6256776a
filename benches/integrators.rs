//! Integrator benchmarks: `integrators/dopri5_arenstorf` and `integrators/adams_arenstorf`,
//! one period of the Arenstorf orbit at `rtol = atol = 1e-9`.

use std::hint::black_box;
use std::ops::ControlFlow;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_sim::integrators::{Adams, Dopri5, Integrator, OdeSystem, Options, RhsError};

const MU: f64 = 0.012277471;
const PERIOD: f64 = 17.065_216_560_157_96;
const Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_4];

/// The restricted three-body problem of the Arenstorf orbit.
struct Arenstorf;

impl OdeSystem for Arenstorf {
    fn dim(&self) -> usize {
        4
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        let mup = 1.0 - MU;
        let d1 = ((y[0] + MU).powi(2) + y[1] * y[1]).powf(1.5);
        let d2 = ((y[0] - mup).powi(2) + y[1] * y[1]).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mup * (y[0] + MU) / d1 - MU * (y[0] - mup) / d2;
        dy[3] = y[1] - 2.0 * y[2] - mup * y[1] / d1 - MU * y[1] / d2;
        Ok(())
    }
}

fn one_period<I: Integrator>(int: &mut I) -> f64 {
    let mut last = 0.0;
    int.solve(
        &mut Arenstorf,
        0.0,
        black_box(&Y0),
        &[PERIOD],
        &[],
        |_, y, _| {
            last = y[0];
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    last
}

fn bench(c: &mut Criterion) {
    let opts = Options::new(1e-9, 1e-9);
    let mut dp = Dopri5::new(4, opts.clone()).unwrap();
    let mut ab = Adams::new(4, opts).unwrap();
    c.bench_function("integrators/dopri5_arenstorf", |b| {
        b.iter(|| black_box(one_period(&mut dp)))
    });
    c.bench_function("integrators/adams_arenstorf", |b| {
        b.iter(|| black_box(one_period(&mut ab)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
