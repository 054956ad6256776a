//! Not a timing benchmark: runs one whole-run workload of `benches/simulate.rs` /
//! `benches/tasks.rs` a given number of times, for instruction counts under
//! `valgrind --tool=callgrind` (per run = (count at 2N − count at N) / N), and prints the
//! run's solver figures (steps, rejected, rhs evaluations, restarts) on stderr.
//!
//!   target/release/deps/count_run-* <workload> <N> [prepare|reference]
//!
//! `workload`: ur5_raster, panda_sphere (need EXAMPLE_ROBOT_DATA_DIR), polish_sphere,
//! polish_sphere_full; `prepare`: the set-up alone (reference, partitions, controller);
//! `reference`: the joint reference alone (`Task::joint_reference_until(t_end)`, the
//! tasks' `PathJointReference::new_until`; not for the polish_sphere workloads).
//! `HFMC_RECORD_THREADS=k` sets `SimOptions::record_threads` of the task workloads.

#[path = "../crates/hfmc-sim/tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use hfmc_sim::scenarios::{PolishSphere, Recording};
use hfmc_sim::simulate::SimOptions;
use hfmc_sim::task::TaskWrench;
use nalgebra::Vector6;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if args.len() < 2 {
        eprintln!("usage: count_run <workload> <N> [prepare|reference]");
        return;
    }
    let (workload, n): (&str, usize) = (&args[0], args[1].parse().unwrap());
    let prepare_only = args.get(2).is_some_and(|a| a == "prepare");
    let reference_only = args.get(2).is_some_and(|a| a == "reference");
    let (task, o) = match workload {
        "ur5_raster" => (
            common::tasks::ur5_raster_task().expect("EXAMPLE_ROBOT_DATA_DIR"),
            SimOptions {
                t_end: Some(10.0),
                ..SimOptions::default()
            },
        ),
        "panda_sphere" => (
            common::tasks::panda_sphere_task(TaskWrench::Constant(Vector6::new(
                0.0, 0.0, 10.0, 0.0, 0.0, 0.0,
            )))
            .expect("EXAMPLE_ROBOT_DATA_DIR"),
            SimOptions {
                t_end: Some(1.5),
                ..SimOptions::default()
            },
        ),
        "polish_sphere" | "polish_sphere_full" => {
            let cfg = PolishSphere {
                recording: if workload == "polish_sphere" {
                    Recording::States
                } else {
                    Recording::Full
                },
                ..Default::default()
            };
            for _ in 0..n {
                if prepare_only {
                    black_box(cfg.prepare().unwrap());
                } else {
                    let r = black_box(cfg.run().unwrap());
                    eprintln!("{:?}", r.stats);
                }
            }
            return;
        }
        _ => panic!("unknown workload {workload}"),
    };
    // HFMC_RECORD_THREADS: SimOptions::record_threads (default 0, the automatic choice)
    let o = SimOptions {
        record_threads: std::env::var("HFMC_RECORD_THREADS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(0),
        ..o
    };
    for _ in 0..n {
        if reference_only {
            black_box(task.joint_reference_until(o.t_end.unwrap()).unwrap());
        } else if prepare_only {
            black_box(hfmc_sim::simulate::prepare(&task, &o, None).unwrap());
        } else {
            let r = black_box(hfmc_sim::simulate(&task, &o).unwrap());
            eprintln!("{:?} samples {}", r.stats, r.len());
        }
    }
}
