//! `simulate/ur5_raster`: a UR5 with a 1 kg disc on tool0 rastering a table at 15 N for
//! 10 s (joint reference, partitions, Adams at 1e-6, full recording on the 1 ms grid).
//! `simulate/panda_sphere`: a Panda (fingers locked, 7 DOF) holding a disc on a sphere with
//! its null space drawn to a rest posture (1.5 s path, full recording).
//! `simulate/ur5_raster_serial_record`, `simulate/panda_sphere_serial_record`: the same
//! with the full recording on the calling thread alone (`record_threads = 1`; the others
//! take the automatic choice, one thread per core).
//! The tasks are those of the task tests (`crates/hfmc-sim/tests/common/tasks.rs`).
//! Needs EXAMPLE_ROBOT_DATA_DIR (example-robot-data's robots/ folder); without it the
//! benchmarks are skipped with a note.

#[path = "../crates/hfmc-sim/tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_sim::simulate::SimOptions;
use hfmc_sim::task::TaskWrench;
use nalgebra::Vector6;

use common::tasks::{panda_sphere_task, ur5_raster_task};

fn bench(c: &mut Criterion) {
    let panda = panda_sphere_task(TaskWrench::Constant(Vector6::new(
        0.0, 0.0, 10.0, 0.0, 0.0, 0.0,
    )));
    let (Some(ur5), Some(panda)) = (ur5_raster_task(), panda) else {
        eprintln!(
            "EXAMPLE_ROBOT_DATA_DIR is not set: skipping simulate/ur5_raster and simulate/panda_sphere"
        );
        return;
    };
    for (name, task, t_end) in [("ur5_raster", &ur5, 10.0), ("panda_sphere", &panda, 1.5)] {
        for (suffix, record_threads) in [("", 0), ("_serial_record", 1)] {
            let o = SimOptions {
                t_end: Some(t_end),
                record_threads,
                ..SimOptions::default()
            };
            c.bench_function(&format!("simulate/{name}{suffix}"), |b| {
                b.iter(|| black_box(hfmc_sim::simulate(task, &o).unwrap()))
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
