//! `hfmc.Constraint`, the base class of every contact, and the wrench-cone helpers that
//! `ConstrainedRobot` shares.

use std::sync::Arc;

use hfmc_core::cone::{ConeBlock, Projection, ProjectorOptions, cone_margin, project_wrench};
use hfmc_core::constraints::{Constraint, TwistMatrix};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::conversions::{matrix_out, vector, vector_out};
use crate::errors::core_call;

/// Solver options of a wrench projection from the Python keywords. Python loops are not
/// real-time, so `time_limit=None` means no limit (the Rust default, 1 ms, is the period of
/// a 1 kHz loop; pass `time_limit=1e-3` to get it).
pub fn projector_options(
    max_iter: u32,
    time_limit: Option<f64>,
    tol: f64,
    accept_almost_solved: bool,
) -> ProjectorOptions {
    ProjectorOptions {
        max_iter,
        time_limit: time_limit.unwrap_or(f64::INFINITY),
        tol_gap_abs: tol,
        tol_gap_rel: tol,
        tol_feas: tol,
        accept_almost_solved,
        ..ProjectorOptions::default()
    }
}

/// A holonomic contact `Ψ(g) = 0` of the tool frame (paper §3): the base class of
/// `DiscOnSphere`, `DiscOnPlane` and `PointOnSurface`.
///
/// `residual(pose)` is `Ψ(g)` (m,), `jacobian(pose)` is `E_g` (m, 6) acting on the body twist
/// `V = (v, ω)` so that `dΨ/dt = E_g V` on Σ, `jacobian_dot(pose, twist)` is `Ė_g` (m, 6)
/// along the motion; `pose` is the (4, 4) transform world ← tool frame. The contact
/// parameters `λ` (m,) give the wrench `D = E_gᵀ λ` in the tool frame and must lie in the
/// contact's wrench cone for the contact to hold.
#[pyclass(name = "Constraint", module = "hfmc", subclass, frozen)]
pub struct PyConstraint {
    pub(super) inner: Arc<dyn Constraint>,
}

impl PyConstraint {
    /// The shared constraint.
    pub fn shared(&self) -> Arc<dyn Constraint> {
        Arc::clone(&self.inner)
    }

    fn lambda(&self, lam: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(lam, "lam", self.inner.dim())
    }

    fn twist_matrix<'py>(
        &self,
        py: Python<'py>,
        f: impl FnOnce(&mut TwistMatrix) -> hfmc_core::Result<()>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut out = TwistMatrix::zeros(self.inner.dim());
        core_call(|| f(&mut out))?;
        Ok(matrix_out(py, &out))
    }
}

/// `cone_margin` of `lam`.
pub(super) fn margin_of(c: &dyn Constraint, lam: &[f64]) -> PyResult<f64> {
    core_call(|| cone_margin(c.cone(), lam))
}

/// The one-shot projection of `lam` onto the cone of `c`.
pub(super) fn projection(
    c: &dyn Constraint,
    lam: &[f64],
    options: &ProjectorOptions,
) -> PyResult<Projection> {
    core_call(|| project_wrench(c.cone(), lam, options))
}

/// The report of a projection as a dict.
fn projection_info<'py>(py: Python<'py>, p: &Projection) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("lambda", vector_out(py, &p.lambda))?;
    d.set_item("moved", p.moved)?;
    d.set_item("on_apex", p.on_apex)?;
    d.set_item("lifts_off", p.lifts_off)?;
    d.set_item("distance", p.distance)?;
    d.set_item("iterations", p.iterations)?;
    d.set_item("solve_time", p.solve_time)?;
    d.set_item("status", format!("{:?}", p.status))?;
    Ok(d)
}

#[pymethods]
impl PyConstraint {
    /// A short name ("disc_on_sphere", "disc_on_plane", "point_on_surface").
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Number of constraint rows m.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// The parameters as {name: value text}.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.inner.parameters() {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The wrench cone of λ, block by block: a list of dicts
    /// `{"kind": "free", "row": i}`, `{"kind": "nonnegative", "row": i}` (λ_i ≥ 0) or
    /// `{"kind": "second_order", "axis": i, "tangential": [j, ...], "slope": μ}`
    /// (‖λ_tangential‖ ≤ μ λ_axis).
    #[getter]
    fn cone<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for block in self.inner.cone().blocks() {
            let d = PyDict::new(py);
            match block {
                ConeBlock::Free { row } => {
                    d.set_item("kind", "free")?;
                    d.set_item("row", row)?;
                }
                ConeBlock::NonNegative { row } => {
                    d.set_item("kind", "nonnegative")?;
                    d.set_item("row", row)?;
                }
                ConeBlock::SecondOrder {
                    axis,
                    tangential,
                    slope,
                } => {
                    d.set_item("kind", "second_order")?;
                    d.set_item("axis", axis)?;
                    d.set_item("tangential", tangential.clone())?;
                    d.set_item("slope", slope)?;
                }
            }
            list.append(d)?;
        }
        Ok(list)
    }

    /// The residual Ψ(g), (m,), at the tool pose `pose` (4, 4).
    fn residual<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = crate::conversions::pose(pose, "pose")?;
        let mut out = vec![0.0; self.inner.dim()];
        core_call(|| self.inner.residual(&g, &mut out))?;
        Ok(vector_out(py, &out))
    }

    /// E_g, (m, 6), at the tool pose `pose` (4, 4).
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let g = crate::conversions::pose(pose, "pose")?;
        self.twist_matrix(py, |out| self.inner.jacobian(&g, out))
    }

    /// Ė_g, (m, 6), at the tool pose `pose` (4, 4) moving with the body twist `twist` (6,).
    fn jacobian_dot<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let g = crate::conversions::pose(pose, "pose")?;
        let v = crate::conversions::twist(twist, "twist")?;
        self.twist_matrix(py, |out| self.inner.jacobian_dot(&g, &v, out))
    }

    /// Signed distance of `lam` (m,) to the boundary of the wrench cone: ≥ 0 inside, < 0
    /// outside (exact inside; outside a lower bound of the distance to the cone).
    fn cone_margin(&self, lam: &Bound<'_, PyAny>) -> PyResult<f64> {
        margin_of(&*self.inner, &self.lambda(lam)?)
    }

    /// Whether `lam` (m,) pulls on a unilateral row (a negative normal force: the tool would
    /// lift off).
    fn lifts_off(&self, lam: &Bound<'_, PyAny>) -> PyResult<bool> {
        Ok(self.inner.cone().lifts_off(&self.lambda(lam)?))
    }

    /// The nearest λ (m,) in the wrench cone to `lam` (Euclidean), solved by Clarabel;
    /// `lam` itself (unchanged) if it is inside. Raises `hfmc.SolverError` if the solver
    /// returns no usable projection. `time_limit=None`: no limit; `tol` sets Clarabel's gap
    /// and feasibility tolerances (on the problem scaled to ‖lam‖ = 1).
    #[pyo3(signature = (lam, *, max_iter = 50, time_limit = None, tol = 1e-9, accept_almost_solved = true))]
    fn project_wrench<'py>(
        &self,
        py: Python<'py>,
        lam: &Bound<'py, PyAny>,
        max_iter: u32,
        time_limit: Option<f64>,
        tol: f64,
        accept_almost_solved: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let options = projector_options(max_iter, time_limit, tol, accept_almost_solved);
        let p = projection(&*self.inner, &self.lambda(lam)?, &options)?;
        Ok(vector_out(py, &p.lambda))
    }

    /// As `project_wrench`, with the solver's report: a dict with keys lambda (m,), moved,
    /// on_apex, lifts_off, distance, iterations, solve_time, status ("Inside", "Solved",
    /// "AlmostSolved").
    #[pyo3(signature = (lam, *, max_iter = 50, time_limit = None, tol = 1e-9, accept_almost_solved = true))]
    fn project_wrench_info<'py>(
        &self,
        py: Python<'py>,
        lam: &Bound<'py, PyAny>,
        max_iter: u32,
        time_limit: Option<f64>,
        tol: f64,
        accept_almost_solved: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let options = projector_options(max_iter, time_limit, tol, accept_almost_solved);
        projection_info(py, &projection(&*self.inner, &self.lambda(lam)?, &options)?)
    }

    fn __repr__(&self) -> String {
        let params: Vec<String> = self
            .inner
            .parameters()
            .into_iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        format!("Constraint('{}', {})", self.inner.name(), params.join(", "))
    }
}
