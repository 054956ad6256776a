//! Reference and joint-reference benchmarks:
//! - `reference/polish_eval`: one evaluation of the polishing pose reference (closed form);
//! - `ik/paper_arm_step`: one `JointTrajectory::eval_into` of the paper arm along the
//!   polishing path (Newton seeded from the grid, then `q̇_d`, `q̈_d`), at times spread over
//!   `[0, 3]` as an integrator would ask for them;
//! - `ik/paper_arm_solve`: one damped-Newton solve from a seed 0.05 rad off.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_core::robots::paper_arm;
use hfmc_sim::ik::{IkOptions, IkSolver, JointTrajectoryOptions, paper_polish_trajectory};
use hfmc_sim::reference::{PolishSphereReference, PoseReference};

fn bench(c: &mut Criterion) {
    let reference = PolishSphereReference::paper();
    let mut k = 0u64;
    c.bench_function("reference/polish_eval", |b| {
        b.iter(|| {
            k += 1;
            let t = (k as f64 * 0.618_034).fract() * 3.0;
            black_box(reference.eval(black_box(t)).unwrap())
        })
    });

    let mut traj = paper_polish_trajectory(&JointTrajectoryOptions::default()).unwrap();
    let mut sample = traj.new_sample();
    let mut k = 0u64;
    c.bench_function("ik/paper_arm_step", |b| {
        b.iter(|| {
            k += 1;
            let t = (k as f64 * 0.618_034).fract() * 3.0;
            traj.eval_into(black_box(t), &mut sample).unwrap();
            black_box(sample.qdd[5])
        })
    });

    let arm = paper_arm();
    let mut solver = IkSolver::for_frame(&arm, "ee", IkOptions::default()).unwrap();
    let target = reference.eval(1.3).unwrap().pose;
    let q_star = traj.eval(1.3).unwrap().q;
    let mut q = [0.0; 6];
    c.bench_function("ik/paper_arm_solve", |b| {
        b.iter(|| {
            for (i, x) in q.iter_mut().enumerate() {
                *x = q_star[i] + 0.05;
            }
            black_box(solver.solve(black_box(&target), &mut q).unwrap())
        })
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
