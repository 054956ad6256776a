//! `hfmc.scenarios`: the paper's polishing run ([`PyPolishSphere`], `polish_sphere`), its
//! record ([`PySimResult`], `hfmc.SimResult`) and parallel batches of variants
//! (`run_batch`, over `hfmc_sim::batch`).
//!
//! Runs and batches release the GIL while they integrate: other Python threads go on, and
//! a batch's worker threads (a local rayon pool) only take it for the short moments where
//! the progress bar or a progress callback runs. A single run cannot be interrupted with
//! Ctrl-C (the integrator does not look at signals). A batch runs on a helper thread while
//! the calling thread looks for pending signals every 100 ms: on Ctrl-C no further
//! variant is started, and `KeyboardInterrupt` is raised once the running ones are done.
//!
//! A `SimResult` hands out a new numpy array at each attribute access (the record itself
//! is immutable). The progress bar is written through `sys.stderr` (so pytest, Jupyter and
//! redirections see it), not to file descriptor 2.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, mpsc};
use std::time::{Duration, Instant};

use hfmc_sim::batch::{BatchItem, BatchOptions, run_items_until};
use hfmc_sim::log::{DEFAULT_CHUNK_BYTES, LogCompression, LogOptions};
use hfmc_sim::result::{SimResult, Table};
use hfmc_sim::scenarios::{ControllerKind, IntegratorKind, PolishSphere, Recording};
use numpy::ndarray::{ArrayView1, ArrayView2, ArrayView3};
use numpy::{PyArray1, PyArray2, PyArray3, ToPyArray};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat};

use crate::errors::{Kind, input_error, new_err, run_failure_err, sim_err, with_note};
use crate::robot::PyRobot;

// ---------------------------------------------------------------------------------------
// PolishSphere
// ---------------------------------------------------------------------------------------

fn recording_name(r: Recording) -> &'static str {
    match r {
        Recording::Full => "full",
        Recording::States => "states",
    }
}

fn recording_from_name(s: &str) -> PyResult<Recording> {
    match s {
        "full" => Ok(Recording::Full),
        "states" => Ok(Recording::States),
        other => Err(input_error(format!(
            "recording is '{other}', expected 'full' or 'states'"
        ))),
    }
}

/// `2·√kp`: the critically damped derivative gain.
fn critical_kd(kp: f64) -> f64 {
    2.0 * kp.sqrt()
}

/// A float as Python's `repr` writes it (`1e-06`, `3.0`).
fn py_float(py: Python<'_>, x: f64) -> String {
    PyFloat::new(py, x)
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| format!("{x:?}"))
}

/// The paper's polishing experiment (§10–11, `docs/polish-sphere.md`) as a configuration:
/// every option of `hfmc.scenarios.polish_sphere` as a read-only attribute. `run()`
/// integrates it and returns an `hfmc.SimResult`; `replace(**changes)` gives a copy with
/// some options changed (for batches, `hfmc.scenarios.run_batch`).
#[pyclass(name = "PolishSphere", module = "hfmc.scenarios", frozen, eq)]
pub struct PyPolishSphere {
    config: PolishSphere,
    /// `kd` was not given: it follows `kp` (`2·√kp`), also through `replace(kp=...)`.
    kd_auto: bool,
}

impl PartialEq for PyPolishSphere {
    fn eq(&self, other: &Self) -> bool {
        self.config == other.config
    }
}

impl PyPolishSphere {
    /// The configuration.
    pub fn config(&self) -> &PolishSphere {
        &self.config
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        controller: &str,
        integrator: &str,
        rtol: f64,
        atol: f64,
        gamma: f64,
        t_end: f64,
        output_dt: f64,
        kp: f64,
        kd: Option<f64>,
        normal_force: f64,
        plant_disc_mass: f64,
        partition_dt: f64,
        ik_grid_step: f64,
        recording: &str,
    ) -> PyResult<Self> {
        let config = PolishSphere {
            controller: ControllerKind::from_name(controller).map_err(sim_err)?,
            integrator: IntegratorKind::from_name(integrator).map_err(sim_err)?,
            rtol,
            atol,
            gamma,
            t_end,
            output_dt,
            kp,
            kd: kd.unwrap_or_else(|| critical_kd(kp)),
            normal_force,
            partition_dt,
            plant_disc_mass,
            ik_grid_step,
            recording: recording_from_name(recording)?,
        };
        config.validate().map_err(sim_err)?;
        Ok(Self {
            config,
            kd_auto: kd.is_none(),
        })
    }
}

#[pymethods]
impl PyPolishSphere {
    #[new]
    #[pyo3(signature = (
        *, controller = "computed_torque", integrator = "adams", rtol = 1e-6, atol = 1e-6,
        gamma = 5.0, t_end = 3.0, output_dt = 1e-3, kp = 10.0, kd = None, normal_force = 20.0,
        plant_disc_mass = 2.0, partition_dt = 0.3, ik_grid_step = 1e-2, recording = "full"
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        controller: &str,
        integrator: &str,
        rtol: f64,
        atol: f64,
        gamma: f64,
        t_end: f64,
        output_dt: f64,
        kp: f64,
        kd: Option<f64>,
        normal_force: f64,
        plant_disc_mass: f64,
        partition_dt: f64,
        ik_grid_step: f64,
        recording: &str,
    ) -> PyResult<Self> {
        Self::build(
            controller,
            integrator,
            rtol,
            atol,
            gamma,
            t_end,
            output_dt,
            kp,
            kd,
            normal_force,
            plant_disc_mass,
            partition_dt,
            ik_grid_step,
            recording,
        )
    }

    /// `"computed_torque"` or `"augmented_pd"`.
    #[getter]
    fn controller(&self) -> &'static str {
        self.config.controller.name()
    }

    /// `"adams"`, `"rk45"` or `"rk23"`.
    #[getter]
    fn integrator(&self) -> &'static str {
        self.config.integrator.name()
    }

    #[getter]
    fn rtol(&self) -> f64 {
        self.config.rtol
    }

    #[getter]
    fn atol(&self) -> f64 {
        self.config.atol
    }

    #[getter]
    fn gamma(&self) -> f64 {
        self.config.gamma
    }

    #[getter]
    fn t_end(&self) -> f64 {
        self.config.t_end
    }

    #[getter]
    fn output_dt(&self) -> f64 {
        self.config.output_dt
    }

    #[getter]
    fn kp(&self) -> f64 {
        self.config.kp
    }

    #[getter]
    fn kd(&self) -> f64 {
        self.config.kd
    }

    #[getter]
    fn normal_force(&self) -> f64 {
        self.config.normal_force
    }

    #[getter]
    fn plant_disc_mass(&self) -> f64 {
        self.config.plant_disc_mass
    }

    #[getter]
    fn partition_dt(&self) -> f64 {
        self.config.partition_dt
    }

    #[getter]
    fn ik_grid_step(&self) -> f64 {
        self.config.ik_grid_step
    }

    /// `"full"` or `"states"`.
    #[getter]
    fn recording(&self) -> &'static str {
        recording_name(self.config.recording)
    }

    /// The run's parameters as strings (the MCAP log's `hfmc.run` record).
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.config.metadata() {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// A copy with some options changed (the keywords of `polish_sphere`). `kd` follows a
    /// new `kp` (`2·√kp`) unless it was given explicitly, here or when this configuration
    /// was made; `kd=None` makes it follow `kp` again.
    #[pyo3(signature = (**changes))]
    fn replace(&self, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let c = &self.config;
        let mut controller = c.controller.name().to_string();
        let mut integrator = c.integrator.name().to_string();
        let mut recording = recording_name(c.recording).to_string();
        let (mut rtol, mut atol, mut gamma, mut t_end, mut output_dt) =
            (c.rtol, c.atol, c.gamma, c.t_end, c.output_dt);
        let (mut kp, mut normal_force, mut plant_disc_mass) =
            (c.kp, c.normal_force, c.plant_disc_mass);
        let (mut partition_dt, mut ik_grid_step) = (c.partition_dt, c.ik_grid_step);
        let mut kd = if self.kd_auto { None } else { Some(c.kd) };
        if let Some(changes) = changes {
            for (key, value) in changes.iter() {
                let key: String = key.extract()?;
                let num = |v: &Bound<'_, PyAny>| -> PyResult<f64> { v.extract::<f64>() };
                match key.as_str() {
                    "controller" => controller = value.extract()?,
                    "integrator" => integrator = value.extract()?,
                    "recording" => recording = value.extract()?,
                    "rtol" => rtol = num(&value)?,
                    "atol" => atol = num(&value)?,
                    "gamma" => gamma = num(&value)?,
                    "t_end" => t_end = num(&value)?,
                    "output_dt" => output_dt = num(&value)?,
                    "kp" => kp = num(&value)?,
                    "kd" => kd = value.extract::<Option<f64>>()?,
                    "normal_force" => normal_force = num(&value)?,
                    "plant_disc_mass" => plant_disc_mass = num(&value)?,
                    "partition_dt" => partition_dt = num(&value)?,
                    "ik_grid_step" => ik_grid_step = num(&value)?,
                    other => {
                        return Err(PyTypeError::new_err(format!(
                            "replace() got an unexpected keyword argument '{other}'"
                        )));
                    }
                }
            }
        }
        Self::build(
            &controller,
            &integrator,
            rtol,
            atol,
            gamma,
            t_end,
            output_dt,
            kp,
            kd,
            normal_force,
            plant_disc_mass,
            partition_dt,
            ik_grid_step,
            &recording,
        )
    }

    /// Integrates the run (the GIL is released meanwhile) and returns its record. An
    /// integrator that gives up part way raises `hfmc.SolverError` whose attribute
    /// `partial` holds the `SimResult` recorded up to the failure.
    fn run(&self, py: Python<'_>) -> PyResult<PySimResult> {
        let config = &self.config;
        py.detach(|| config.run())
            .map(PySimResult::from)
            .map_err(run_failure_err)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let c = &self.config;
        let f = |x: f64| py_float(py, x);
        format!(
            "PolishSphere(controller='{}', integrator='{}', rtol={}, atol={}, gamma={}, \
             t_end={}, output_dt={}, kp={}, kd={}, normal_force={}, plant_disc_mass={}, \
             partition_dt={}, ik_grid_step={}, recording='{}')",
            c.controller.name(),
            c.integrator.name(),
            f(c.rtol),
            f(c.atol),
            f(c.gamma),
            f(c.t_end),
            f(c.output_dt),
            f(c.kp),
            f(c.kd),
            f(c.normal_force),
            f(c.plant_disc_mass),
            f(c.partition_dt),
            f(c.ik_grid_step),
            recording_name(c.recording),
        )
    }
}

/// `hfmc.scenarios.polish_sphere(**options)`: the configuration of the paper's run with
/// keyword overrides (see `PolishSphere`).
#[pyfunction]
#[pyo3(signature = (
    *, controller = "computed_torque", integrator = "adams", rtol = 1e-6, atol = 1e-6,
    gamma = 5.0, t_end = 3.0, output_dt = 1e-3, kp = 10.0, kd = None, normal_force = 20.0,
    plant_disc_mass = 2.0, partition_dt = 0.3, ik_grid_step = 1e-2, recording = "full"
))]
#[allow(clippy::too_many_arguments)]
pub fn polish_sphere(
    controller: &str,
    integrator: &str,
    rtol: f64,
    atol: f64,
    gamma: f64,
    t_end: f64,
    output_dt: f64,
    kp: f64,
    kd: Option<f64>,
    normal_force: f64,
    plant_disc_mass: f64,
    partition_dt: f64,
    ik_grid_step: f64,
    recording: &str,
) -> PyResult<PyPolishSphere> {
    PyPolishSphere::build(
        controller,
        integrator,
        rtol,
        atol,
        gamma,
        t_end,
        output_dt,
        kp,
        kd,
        normal_force,
        plant_disc_mass,
        partition_dt,
        ik_grid_step,
        recording,
    )
}

// ---------------------------------------------------------------------------------------
// SimResult
// ---------------------------------------------------------------------------------------

/// The record of a run: every quantity of `docs/polish-sphere.md` §6 at every output
/// sample, as new float64 arrays (a fresh copy at each attribute access). With
/// `recording="states"` only `t`, `q`, `qd`, `solver`, `stats` and `metadata` are filled;
/// the other arrays have 0 rows (and such a record cannot be written by `save_mcap`).
#[pyclass(name = "SimResult", module = "hfmc", frozen)]
pub struct PySimResult {
    inner: SimResult,
}

impl From<SimResult> for PySimResult {
    fn from(inner: SimResult) -> Self {
        Self { inner }
    }
}

fn table_out<'py>(py: Python<'py>, t: &Table) -> Bound<'py, PyArray2<f64>> {
    let rows = t.rows();
    match ArrayView2::from_shape((rows, t.width), &t.data[..rows * t.width]) {
        Ok(view) => view.to_pyarray(py),
        Err(_) => unreachable!("a table holds rows × width values"),
    }
}

fn vec_out<'py>(py: Python<'py>, x: &[f64]) -> Bound<'py, PyArray1<f64>> {
    ArrayView1::from(x).to_pyarray(py)
}

impl PySimResult {
    /// The wrapped record.
    #[allow(dead_code)]
    pub fn inner(&self) -> &SimResult {
        &self.inner
    }

    /// Whether every array has a row per sample (`recording="full"`).
    fn is_full(&self) -> bool {
        let r = &self.inner;
        let k = r.len();
        r.q_ref.rows() == k && r.tau.rows() == k && r.lam.rows() == k && r.gap.len() == k
    }
}

#[pymethods]
impl PySimResult {
    /// Pickle support: every array as its f64 bytes and the plant's model (see
    /// `crates/hfmc-py/src/pickling.rs`); the copy equals the record bit for bit.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let state = crate::pickling::sim_result_state(py, &self.inner)?;
        let args = pyo3::types::PyTuple::new(py, [state])?;
        crate::pickling::reduce_class(py, "SimResult", Some("_from_state"), args, None)
    }

    /// The record of a pickle state (`__reduce__`); not for direct use.
    #[staticmethod]
    fn _from_state(state: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self {
            inner: crate::pickling::sim_result_from_state(state)?,
        })
    }

    /// Output times (k,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.t)
    }

    /// Joint positions q (k, n).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.q)
    }

    /// Joint velocities q̇ (k, n).
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.qd)
    }

    /// Joint reference q_d (k, n).
    #[getter]
    fn q_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.q_ref)
    }

    /// q̇_d (k, n).
    #[getter]
    fn qd_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.qd_ref)
    }

    /// q̈_d (k, n).
    #[getter]
    fn qdd_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.qdd_ref)
    }

    /// τ (k, n).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.tau)
    }

    /// τ_motion (k, n).
    #[getter]
    fn tau_motion<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.tau_motion)
    }

    /// τ_force (k, n).
    #[getter]
    fn tau_force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.tau_force)
    }

    /// λ of the plant (k, m).
    #[getter]
    fn lam<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.lam)
    }

    /// λ_d of the controller (k, m).
    #[getter]
    fn lam_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.lam_ref)
    }

    /// Contact force ρ in the end-effector frame (k, 3).
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.force)
    }

    /// Contact torque l in the end-effector frame (k, 3).
    #[getter]
    fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.torque)
    }

    /// Position drift-off |a − a0| − r (k,).
    #[getter]
    fn gap<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.gap)
    }

    /// Orientation drift-off: angle between z_E and the sphere normal (k,).
    #[getter]
    fn axis_angle<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.axis_angle)
    }

    /// Distance of λ to the boundary of the wrench cone, ≥ 0 inside (k,).
    #[getter]
    fn cone_margin<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.cone_margin)
    }

    /// Body angular velocity ω of the end-effector (k, 3).
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.omega)
    }

    /// End-effector position a (k, 3).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.position)
    }

    /// e_u (k, f).
    #[getter]
    fn e_u<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.e_u)
    }

    /// ė_u (k, f).
    #[getter]
    fn ed_u<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.ed_u)
    }

    /// Reference position a_d (k, 3).
    #[getter]
    fn ref_position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.ref_position)
    }

    /// Reference rotation R_d (k, 3, 3).
    #[getter]
    fn ref_rotation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let t = &self.inner.ref_rotation;
        let rows = t.rows();
        match ArrayView3::from_shape((rows, 3, 3), &t.data[..rows * t.width]) {
            Ok(view) => view.to_pyarray(py),
            Err(_) => unreachable!("ref_rotation holds 9 values per row"),
        }
    }

    /// Reference body twist V_d = (v, ω) (k, 6).
    #[getter]
    fn ref_twist<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.ref_twist)
    }

    /// The integrator at each sample: `step` (last accepted step size), `order`,
    /// `rhs_evals` and `rejected` (totals so far), each a float64 array (k,).
    #[getter]
    fn solver<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.inner.solver;
        let d = PyDict::new(py);
        let col = |f: &dyn Fn(&hfmc_sim::result::SolverSample) -> f64| -> Vec<f64> {
            s.iter().map(f).collect()
        };
        d.set_item("step", vec_out(py, &col(&|x| x.step)))?;
        d.set_item("order", vec_out(py, &col(&|x| x.order as f64)))?;
        d.set_item("rhs_evals", vec_out(py, &col(&|x| x.rhs_evals as f64)))?;
        d.set_item("rejected", vec_out(py, &col(&|x| x.rejected as f64)))?;
        Ok(d)
    }

    /// 1 in contact, 0 in flight, an int64 array (k,) (always 1 with bilateral contact).
    #[getter]
    fn contact_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let v: Vec<i64> = self
            .inner
            .contact_state
            .iter()
            .map(|&c| i64::from(c))
            .collect();
        v.to_pyarray(py)
    }

    /// The force law's mode at each sample, an int64 array (k,): 0 the hybrid law, 1 the
    /// approach mode of force="pi" with contact_loss (after a loss of contact).
    #[getter]
    fn force_mode<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let v: Vec<i64> = self
            .inner
            .force_mode
            .iter()
            .map(|&c| i64::from(c))
            .collect();
        v.to_pyarray(py)
    }

    /// Lift-offs and touch-downs: a list of dicts `{"t", "kind": "lift_off" | "touch_down",
    /// "normal_rate_before", "normal_rate_after"}` in time order.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyList>> {
        let list = pyo3::types::PyList::empty(py);
        for e in &self.inner.events {
            let d = PyDict::new(py);
            d.set_item("t", e.t)?;
            d.set_item("kind", e.kind.name())?;
            d.set_item("normal_rate_before", e.normal_rate_before)?;
            d.set_item("normal_rate_after", e.normal_rate_after)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// What the F/T sensor reported (k, 6), tool frame.
    #[getter]
    fn measured_wrench<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.measured_wrench)
    }

    /// The motor torques acting on the plant (k, n): delayed, held and saturated.
    #[getter]
    fn tau_applied<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.tau_applied)
    }

    /// The tangential (friction) force of the contact on the tool (k, 3), tool frame.
    #[getter]
    fn friction_force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        table_out(py, &self.inner.friction_force)
    }

    /// The wrench-cone check at the control samples in contact: a dict `{"samples",
    /// "outside", "worst_margin", "worst_t"}`.
    #[getter]
    fn cone_check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = &self.inner.cone_check;
        let d = PyDict::new(py);
        d.set_item("samples", c.samples)?;
        d.set_item("outside", c.outside)?;
        d.set_item("worst_margin", c.worst_margin)?;
        d.set_item("worst_t", c.worst_t)?;
        Ok(d)
    }

    /// Index of the partition A_k in force at each sample, an int64 array (k,).
    #[getter]
    fn partition_index<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let v: Vec<i64> = self
            .inner
            .partition_index
            .iter()
            .map(|&i| i as i64)
            .collect();
        PyArray1::from_vec(py, v)
    }

    /// Totals: `steps`, `rejected`, `rhs_evals`, `restarts` (ints) and `wall_s` (the
    /// integration's wall-clock time in seconds, without recording).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.inner.stats;
        let d = PyDict::new(py);
        d.set_item("steps", s.steps)?;
        d.set_item("rejected", s.rejected)?;
        d.set_item("rhs_evals", s.rhs_evals)?;
        d.set_item("restarts", s.restarts)?;
        d.set_item("wall_s", s.wall_s)?;
        Ok(d)
    }

    /// The run's parameters as strings (the log's `hfmc.run` record).
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.inner.metadata {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// `"full"` or `"states"` (only `t`, `q`, `qd` and the solver figures recorded).
    #[getter]
    fn recording(&self) -> &'static str {
        if self.is_full() { "full" } else { "states" }
    }

    /// The plant's robot (a new `hfmc.Robot`).
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot::new(self.inner.model.clone())
    }

    /// Number of joints n.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }

    /// Number of constraint rows m.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// Writes the MCAP log of `docs/mcap-log.md` (the GIL is released meanwhile): chunks
    /// compressed with `compression` (`"zstd"`, the default; `"lz4"`; `"none"`), each closed
    /// after the sample that brings it to `chunk_bytes` bytes of messages (default 1 MiB).
    /// A file that cannot be created or written raises `hfmc.HfmcError`; a
    /// `recording="states"` record, an unknown compression or `chunk_bytes` = 0 raise
    /// `hfmc.InputError`.
    #[pyo3(signature = (path, *, compression = "zstd", chunk_bytes = DEFAULT_CHUNK_BYTES))]
    fn save_mcap(
        &self,
        py: Python<'_>,
        path: PathBuf,
        compression: &str,
        chunk_bytes: u64,
    ) -> PyResult<()> {
        let Some(compression) = LogCompression::from_name(compression) else {
            return Err(input_error(format!(
                "save_mcap: compression must be \"zstd\", \"lz4\" or \"none\", not {compression:?}"
            )));
        };
        if chunk_bytes == 0 {
            return Err(input_error("save_mcap: chunk_bytes must be at least 1"));
        }
        let options = LogOptions::default()
            .compression(compression)
            .chunk_bytes(chunk_bytes);
        if !self.is_full() {
            return Err(input_error(
                "this SimResult was recorded with recording='states' (no reference, torques \
                 or contact data): only a recording='full' run can be written as an MCAP log",
            ));
        }
        let inner = &self.inner;
        py.detach(|| inner.save_mcap_with_options(&path, options))
            .map_err(sim_err)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let r = &self.inner;
        let span = match (r.t.first(), r.t.last()) {
            (Some(&a), Some(&b)) => format!("[{}, {}]", py_float(py, a), py_float(py, b)),
            _ => "[]".to_string(),
        };
        format!(
            "SimResult(samples={}, t={}, n={}, m={}, recording='{}', steps={}, rejected={}, \
             rhs_evals={}, wall_s={:.3})",
            r.len(),
            span,
            r.dof(),
            r.dim(),
            self.recording(),
            r.stats.steps,
            r.stats.rejected,
            r.stats.rhs_evals,
            r.stats.wall_s,
        )
    }
}

// ---------------------------------------------------------------------------------------
// run_batch
// ---------------------------------------------------------------------------------------

/// `progress=` of `run_batch`: `True`/`False` for the text bar on `sys.stderr`, or a
/// callable `f(done, total)`.
#[derive(FromPyObject)]
pub enum Progress {
    /// The bar on or off.
    Bar(bool),
    /// A callable.
    Callback(Py<PyAny>),
}

const BAR_WIDTH: usize = 30;

/// Draws `run_batch [#####.....] 3/8  2.1 s` on `sys.stderr` (a carriage return first, a
/// newline once `done == total`); does nothing if `sys.stderr` is `None` or fails.
fn draw_bar(py: Python<'_>, done: usize, total: usize, elapsed: f64) {
    let filled = (BAR_WIDTH * done).checked_div(total).unwrap_or(BAR_WIDTH);
    let mut line = format!(
        "\rrun_batch [{}{}] {done}/{total}  {elapsed:.1} s",
        "#".repeat(filled),
        ".".repeat(BAR_WIDTH - filled)
    );
    if done == total {
        line.push('\n');
    }
    let _ = (|| -> PyResult<()> {
        let stderr = py.import("sys")?.getattr("stderr")?;
        if stderr.is_none() {
            return Ok(());
        }
        stderr.call_method1("write", (line,))?;
        stderr.call_method0("flush")?;
        Ok(())
    })();
}

/// `hfmc.run_batch(scenarios, *, threads=None, progress=True, errors="raise")` (also
/// `hfmc.scenarios.run_batch`): `scenarios` holds `PolishSphere`s, `Task`s (run with
/// `hfmc.simulate`'s defaults) and pairs `(task, dict of hfmc.simulate's keywords)`.
#[pyfunction]
#[pyo3(
    signature = (scenarios, *, threads = None, progress = Progress::Bar(true), errors = "raise"),
    text_signature = "(scenarios, *, threads=None, progress=True, errors='raise')"
)]
pub fn run_batch(
    py: Python<'_>,
    scenarios: &Bound<'_, PyAny>,
    threads: Option<i64>,
    progress: Progress,
    errors: &str,
) -> PyResult<Vec<Py<PyAny>>> {
    let raise = match errors {
        "raise" => true,
        "return" => false,
        other => {
            return Err(input_error(format!(
                "errors is '{other}', expected 'raise' or 'return'"
            )));
        }
    };
    let threads = match threads {
        None => None,
        Some(n) if n >= 1 => Some(n as usize),
        Some(n) => {
            return Err(input_error(format!(
                "threads is {n}, expected None (one per core) or an int >= 1"
            )));
        }
    };
    let mut configs = Vec::new();
    for (i, item) in scenarios.try_iter()?.enumerate() {
        let item = item?;
        if let Ok(scn) = item.cast::<PyPolishSphere>() {
            configs.push(BatchItem::Scenario(scn.get().config.clone()));
            continue;
        }
        let task = crate::tasks::batch_task(&item)
            .map_err(|e| with_note(py, e, format!("raised by scenarios[{i}] of hfmc.run_batch")))?;
        match task {
            Some(pair) => configs.push(BatchItem::Task(Box::new(pair))),
            None => {
                return Err(input_error(format!(
                    "scenarios[{i}] is a {}, expected an hfmc.scenarios.PolishSphere, an \
                     hfmc.Task or a pair (task, dict of hfmc.simulate's keywords)",
                    item.get_type()
                        .name()
                        .map(|n| n.to_string())
                        .unwrap_or_else(|_| "?".into())
                )));
            }
        }
    }
    let total = configs.len();
    let (bar, callback) = match progress {
        Progress::Bar(on) => (on, None),
        Progress::Callback(f) => {
            if !f.bind(py).is_callable() {
                return Err(input_error(
                    "progress must be True, False or a callable f(done, total)",
                ));
            }
            (false, Some(f))
        }
    };
    let options = BatchOptions { threads };
    let start = Instant::now();
    if bar && total > 0 {
        draw_bar(py, 0, total, 0.0);
    }
    // the first exception of the progress callback; Ctrl-C on the main thread sets `stop`
    let failure: Mutex<Option<PyErr>> = Mutex::new(None);
    let stop = AtomicBool::new(false);
    let report = |done: usize, total: usize| -> ControlFlow<()> {
        if bar || callback.is_some() {
            Python::attach(|py| {
                if bar {
                    draw_bar(py, done, total, start.elapsed().as_secs_f64());
                }
                if let Some(f) = &callback {
                    let mut slot = failure.lock().unwrap_or_else(|e| e.into_inner());
                    if slot.is_none()
                        && let Err(e) = f.bind(py).call1((done, total))
                    {
                        *slot = Some(with_note(
                            py,
                            e,
                            "raised by the progress callback of hfmc.scenarios.run_batch".into(),
                        ));
                        stop.store(true, Ordering::Relaxed);
                    }
                }
            });
        }
        if stop.load(Ordering::Relaxed) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    // The batch runs on a helper thread, so that this (the main) thread can look for
    // Ctrl-C: Python runs signal handlers on the main thread only.
    let mut interrupt: Option<PyErr> = None;
    let outcomes = std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<()>();
        let (configs, options) = (&configs, &options);
        let worker = scope.spawn(move || {
            let out = run_items_until(configs, options, report);
            let _ = tx.send(());
            out
        });
        let mut rx = rx;
        loop {
            // (the receiver is Send but not Sync: move it in and back out)
            let (waited, back) = py.detach(move || {
                let waited = rx.recv_timeout(Duration::from_millis(100));
                (waited, rx)
            });
            rx = back;
            match waited {
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupt.is_none()
                        && let Err(e) = py.check_signals()
                    {
                        stop.store(true, Ordering::Relaxed);
                        interrupt = Some(e);
                    }
                }
                _ => break,
            }
        }
        py.detach(|| worker.join())
    });
    let outcomes = match outcomes {
        Ok(o) => o,
        Err(panic) => std::panic::resume_unwind(panic),
    };
    if let Some(e) = interrupt {
        if bar {
            // end the bar's line, which never reached total/total
            let _ = py
                .import("sys")
                .and_then(|sys| sys.getattr("stderr"))
                .and_then(|err| err.call_method1("write", ("\n",)));
        }
        return Err(e);
    }
    if let Some(e) = failure.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    let mut out = Vec::with_capacity(total);
    for (i, outcome) in outcomes.into_iter().enumerate() {
        match outcome {
            Some(Ok(r)) => out.push(Py::new(py, PySimResult::from(r))?.into_any()),
            Some(Err(e)) => {
                let err = with_note(
                    py,
                    run_failure_err(e),
                    format!("raised by scenarios[{i}] of hfmc.scenarios.run_batch"),
                );
                if raise {
                    return Err(err);
                }
                out.push(err.into_value(py).into_any());
            }
            None => {
                return Err(new_err(
                    Kind::Hfmc,
                    format!("scenarios[{i}] was not run (the batch was stopped)"),
                ));
            }
        }
    }
    Ok(out)
}
