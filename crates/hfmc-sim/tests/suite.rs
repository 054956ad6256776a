//! hfmc-sim's integration tests as one test binary (`cargo test -p hfmc-sim --test suite`;
//! one file's tests: `cargo test -p hfmc-sim --test suite -- <file>::`). Each file of this
//! folder is a module of it: one binary links, and optimises the generic code the tests
//! instantiate, once instead of once per file, which is most of the test build's time.
//! The counting global allocator of the no-allocation tests counts per thread, so it serves
//! every module.

#[path = "../../../tests/support/counting_alloc.rs"]
mod counting_alloc;

mod common;

mod batch;
mod force_loop;
mod force_pi_task;
mod ik;
mod integrators;
mod log_size;
mod mcap_log;
mod no_alloc_integrators;
mod no_alloc_rhs;
mod no_alloc_task_rhs;
mod paths;
mod plant;
mod plant_liftoff;
mod plant_log;
mod record_threads;
mod reference;
mod reference_setup;
mod scene_log;
mod stabilisation;
mod tasks;
