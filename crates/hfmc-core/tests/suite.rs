//! hfmc-core's integration tests as one test binary (`cargo test -p hfmc-core --test suite`;
//! one file's tests: `cargo test -p hfmc-core --test suite -- <file>::`). Each file of this
//! folder is a module of it: one binary links, and optimises the generic code the tests
//! instantiate, once instead of once per file, which is most of the test build's time.
//! The counting global allocator of the no-allocation tests counts per thread, so it serves
//! every module.

#[path = "../../../tests/support/counting_alloc.rs"]
mod counting_alloc;

mod common;

mod aba;
mod cone;
mod constrained;
mod constrained_gravity;
mod control;
mod dynamics_identities;
mod example_robot_data;
mod force_modes;
mod force_pi;
mod no_alloc_cone;
mod no_alloc_control;
mod no_alloc_dynamics;
mod numerics;
mod perturb;
mod surfaces;
mod urdf_dynamics;
mod urdf_errors;
mod urdf_limits;
mod urdf_load;
mod urdf_visuals;
mod with_tool;
