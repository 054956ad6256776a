//! `simulate/polish_sphere_realistic` (issue 9, target 4): the paper's whole 3 s polishing
//! run (`simulate/polish_sphere`'s set-up and recording: states on the 1 ms grid) with the
//! realistic plant: unilateral contact, Coulomb friction μ = 0.3 at the disc, and the
//! controller sampled at 1 kHz with zero-order hold (each sample a restart of the
//! integrator), integrated with Bogacki–Shampine 3(2) (`IntegratorKind::Rk23`; within
//! 2.8e-7 rad of a run at 1e-10, `tests/plant_liftoff.rs`). Goal: under 50 ms.
//!
//! With `HFMC_COUNT=N` in the environment the bench runs the simulation `N` times and exits
//! without criterion: for instruction counts under `valgrind --tool=callgrind`
//! (instructions per run = (count at 2N − count at N) / N).

use std::hint::black_box;

use criterion::{Criterion, criterion_group};
use hfmc_sim::plant::{ContactModel, Plant};
use hfmc_sim::scenarios::{PolishSphere, Recording};

fn setup() -> (hfmc_sim::Task, hfmc_sim::SimOptions) {
    let cfg = PolishSphere {
        recording: Recording::States,
        ..Default::default()
    };
    let (task, mut options) = cfg.task().unwrap();
    options.plant = Some(Plant {
        contact: ContactModel::Unilateral,
        friction: 0.3,
        ..Plant::default()
    });
    options.control_rate = Some(1000.0);
    // a one-step method of low order: every control sample restarts the integrator
    // (Adams restarts at order 1: 38 k right-hand sides instead of 14 k)
    options.integrator = hfmc_sim::simulate::IntegratorKind::Rk23;
    (task, options)
}

fn bench(c: &mut Criterion) {
    let (task, options) = setup();
    let r = hfmc_sim::simulate(&task, &options).unwrap();
    eprintln!(
        "polish_sphere_realistic: {} steps, {} rhs evaluations, {} restarts, {} events",
        r.stats.steps,
        r.stats.rhs_evals,
        r.stats.restarts,
        r.events.len()
    );
    c.bench_function("simulate/polish_sphere_realistic", |b| {
        b.iter(|| black_box(hfmc_sim::simulate(&task, &options).unwrap()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
fn main() {
    if let Some(n) = std::env::var("HFMC_COUNT")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let (task, mut options) = setup();
        // `HFMC_INTEGRATOR=adams|rk45|rk23` overrides the bench's Rk23
        if let Ok(name) = std::env::var("HFMC_INTEGRATOR") {
            options.integrator = hfmc_sim::simulate::IntegratorKind::from_name(&name).unwrap();
        }
        for _ in 0..n {
            let r = black_box(hfmc_sim::simulate(&task, &options).unwrap());
            if n == 1 {
                eprintln!(
                    "polish_sphere_realistic: {} steps, {} rejected, {} rhs evaluations, {} restarts, {} events",
                    r.stats.steps,
                    r.stats.rejected,
                    r.stats.rhs_evals,
                    r.stats.restarts,
                    r.events.len()
                );
            }
        }
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
