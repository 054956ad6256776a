//! `hfmc._hfmc`: the thin pyo3 layer over `hfmc-core` (registration only; see
//! `conversions.rs`, `errors.rs`, `robot.rs`, `constraints.rs`, `control.rs`, `scenarios.rs` and `tasks.rs`).

mod constraints;
mod control;
mod conversions;
mod errors;
mod integrators;
mod perturbing;
mod pickling;
mod plant;
mod robot;
mod scenarios;
mod tasks;

use pyo3::prelude::*;

/// The extension module `hfmc._hfmc`; `import hfmc` re-exports it.
#[pymodule]
fn _hfmc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<constraints::PyConstraint>()?;
    m.add_class::<constraints::PyDiscOnSphere>()?;
    m.add_class::<constraints::PyDiscOnPlane>()?;
    m.add_class::<constraints::PyPointOnSurface>()?;
    m.add_class::<constraints::PyConstrainedRobot>()?;
    m.add_class::<control::PyHybridController>()?;
    m.add_class::<scenarios::PyPolishSphere>()?;
    m.add_class::<scenarios::PySimResult>()?;
    m.add_function(wrap_pyfunction!(scenarios::polish_sphere, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios::run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(integrators::solve_ivp, m)?)?;
    m.add_class::<tasks::PyPath>()?;
    m.add_class::<tasks::PyTask>()?;
    m.add_class::<tasks::PyJointReference>()?;
    m.add_function(wrap_pyfunction!(tasks::waypoints, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::raster, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::great_circles, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::custom, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::task_defaults, m)?)?;
    m.add_class::<plant::PyPlant>()?;
    Ok(())
}
