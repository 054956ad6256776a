//! `hfmc.Constraint` (the base class) with `DiscOnSphere`, `DiscOnPlane` and
//! `PointOnSurface`, an [`ImplicitSurface`] that calls into Python, and
//! `hfmc.ConstrainedRobot`: a [`ConstrainedRobot`] with its [`ConstrainedData`] workspace.
//!
//! Every constraint is held as an `Arc<dyn Constraint>` by the base class, so that
//! `ConstrainedRobot` and `HybridController` take any of them. Poses are `(4, 4)`
//! homogeneous transforms world ← tool frame, twists and wrenches `(6,)` in the tool frame.

use std::sync::Arc;

use hfmc_core::algorithms;
use hfmc_core::cone::{ConeBlock, Projection, ProjectorOptions, cone_margin, project_wrench};
use hfmc_core::constrained::{ConditioningLimits, ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::{
    Constraint, DiscOnPlane, DiscOnSphere, ImplicitSurface, PointOnSurface, TwistMatrix,
};
use hfmc_core::error::check_output;
use hfmc_core::partition::Partition;
use hfmc_core::spatial::Se3;
use hfmc_core::{Error, FrameId};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::conversions::{
    float_array, fmt_shape, matrix, matrix_out, vector, vector_out, vector3, vector6,
};
use crate::errors::{callback_failure, core_call, core_err, input_error, with_note};
use crate::robot::PyRobot;

// ---------------------------------------------------------------------------------------
// Python implicit surfaces
// ---------------------------------------------------------------------------------------

/// An [`ImplicitSurface`] whose `value`, `gradient` and `hessian` are the methods of a
/// Python object, each called with `a` as a new `(3,)` float64 array.
///
/// A method that raises makes the constraint fail with [`Error::Constraint`] and the
/// exception is re-raised to the Python caller as it is; a return value that is not a
/// finite float / `(3,)` / `(3, 3)` array raises `hfmc.InputError` naming the method.
struct PySurface {
    object: Py<PyAny>,
}

const SURFACE_METHODS: [&str; 3] = ["value", "gradient", "hessian"];

impl PySurface {
    fn new(object: &Bound<'_, PyAny>) -> PyResult<Self> {
        for method in SURFACE_METHODS {
            let callable = object
                .getattr(method)
                .map(|m| m.is_callable())
                .unwrap_or(false);
            if !callable {
                return Err(input_error(format!(
                    "surface must have callable methods value(a), gradient(a) and hessian(a); \
                     {} has no callable '{method}'",
                    type_name(object)
                )));
            }
        }
        Ok(Self {
            object: object.clone().unbind(),
        })
    }

    /// Calls `surface.<method>(a)` and converts its return value with `convert`.
    fn call<T>(
        &self,
        method: &str,
        a: &Vector3<f64>,
        convert: impl FnOnce(&Bound<'_, PyAny>, &str) -> PyResult<T>,
    ) -> hfmc_core::Result<T> {
        let callback = format!("surface.{method}(a)");
        Python::attach(|py| {
            let out = self
                .object
                .bind(py)
                .call_method1(method, (vector_out(py, a.as_slice()),))
                .map_err(|e| {
                    with_note(
                        py,
                        e,
                        format!("raised by {callback} of an hfmc.PointOnSurface"),
                    )
                })?;
            convert(&out, &format!("the return value of {callback}"))
        })
        .map_err(|err| Error::Constraint {
            constraint: "point_on_surface".into(),
            reason: callback_failure(&callback, err),
        })
    }
}

impl ImplicitSurface for PySurface {
    fn value(&self, a: &Vector3<f64>) -> hfmc_core::Result<f64> {
        self.call("value", a, scalar)
    }

    fn gradient(&self, a: &Vector3<f64>) -> hfmc_core::Result<Vector3<f64>> {
        self.call("gradient", a, vector3)
    }

    fn hessian(&self, a: &Vector3<f64>) -> hfmc_core::Result<Matrix3<f64>> {
        self.call("hessian", a, |x, name| {
            let m = matrix(x, name, 3, 3)?;
            Ok(Matrix3::from_fn(|i, j| m[(i, j)]))
        })
    }
}

/// A finite float from anything numpy turns into one element (shape `()` or `(1,)`).
fn scalar(x: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let (shape, values) = float_array(x, name)?;
    if values.len() != 1 || shape.len() > 1 {
        return Err(input_error(format!(
            "{name} has shape {}, expected a float",
            fmt_shape(&shape)
        )));
    }
    Ok(values[0])
}

/// `type(x).__name__`, for messages.
pub fn type_name(x: &Bound<'_, PyAny>) -> String {
    x.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "object".into())
}

// ---------------------------------------------------------------------------------------
// Constraints
// ---------------------------------------------------------------------------------------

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
    inner: Arc<dyn Constraint>,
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
fn margin_of(c: &dyn Constraint, lam: &[f64]) -> PyResult<f64> {
    core_call(|| cone_margin(c.cone(), lam))
}

/// The one-shot projection of `lam` onto the cone of `c`.
fn projection(c: &dyn Constraint, lam: &[f64], options: &ProjectorOptions) -> PyResult<Projection> {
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

/// An annular disc pressed on a sphere (paper §10.1, eq. (51)–(52)): m = 3, the tool origin
/// on the sphere, `z_E` along the outward normal; wrench cone ‖(λ2, λ3)‖ ≤ tan α · λ1 with
/// sin α = rim_radius / radius. The defaults are the paper's sphere.
#[pyclass(name = "DiscOnSphere", module = "hfmc", extends = PyConstraint, frozen)]
pub struct PyDiscOnSphere {
    inner: DiscOnSphere,
}

#[pymethods]
impl PyDiscOnSphere {
    #[new]
    #[pyo3(
        signature = (center = None, radius = 0.4, rim_radius = 0.02),
        text_signature = "(center=(1.0, 0.0, 0.2), radius=0.4, rim_radius=0.02)"
    )]
    fn new(
        center: Option<&Bound<'_, PyAny>>,
        radius: f64,
        rim_radius: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        let center = match center {
            Some(c) => vector3(c, "center")?,
            None => Vector3::new(1.0, 0.0, 0.2),
        };
        let inner = DiscOnSphere::new(center, radius, rim_radius).map_err(core_err)?;
        Ok(PyClassInitializer::from(PyConstraint {
            inner: Arc::new(inner.clone()),
        })
        .add_subclass(Self { inner }))
    }

    /// The paper's sphere: center (1, 0, 0.2), radius 0.4, rim radius 0.02.
    #[staticmethod]
    fn paper(py: Python<'_>) -> PyResult<Py<Self>> {
        let inner = DiscOnSphere::paper();
        Py::new(
            py,
            PyClassInitializer::from(PyConstraint {
                inner: Arc::new(inner.clone()),
            })
            .add_subclass(Self { inner }),
        )
    }

    /// Sphere center a0, (3,).
    #[getter]
    fn center<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.center().as_slice())
    }

    /// Sphere radius r.
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius()
    }

    /// Radius of the disc's contact rim.
    #[getter]
    fn rim_radius(&self) -> f64 {
        self.inner.rim_radius()
    }

    /// tan α, the slope of the wrench cone.
    #[getter]
    fn tan_alpha(&self) -> f64 {
        self.inner.tan_alpha()
    }

    fn __repr__(&self) -> String {
        format!(
            "DiscOnSphere(center={:?}, radius={:?}, rim_radius={:?})",
            self.inner.center().as_slice(),
            self.inner.radius(),
            self.inner.rim_radius()
        )
    }
}

/// A disc held flat on the plane through `point` with normal `normal` (normalised): m = 3,
/// `z_E` along the normal; the tilting moments bounded by the rim, ‖(λ2, λ3)‖ ≤
/// rim_radius · λ1.
#[pyclass(name = "DiscOnPlane", module = "hfmc", extends = PyConstraint, frozen)]
pub struct PyDiscOnPlane {
    inner: DiscOnPlane,
}

#[pymethods]
impl PyDiscOnPlane {
    #[new]
    #[pyo3(signature = (point, normal, rim_radius))]
    fn new(
        point: &Bound<'_, PyAny>,
        normal: &Bound<'_, PyAny>,
        rim_radius: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        let point = vector3(point, "point")?;
        let normal = vector3(normal, "normal")?;
        let inner = DiscOnPlane::new(point, normal, rim_radius).map_err(core_err)?;
        Ok(PyClassInitializer::from(PyConstraint {
            inner: Arc::new(inner.clone()),
        })
        .add_subclass(Self { inner }))
    }

    /// A point of the plane, (3,).
    #[getter]
    fn point<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.point().as_slice())
    }

    /// The unit normal, (3,).
    #[getter]
    fn normal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.normal().as_slice())
    }

    /// The disc's contact radius.
    #[getter]
    fn rim_radius(&self) -> f64 {
        self.inner.rim_radius()
    }

    fn __repr__(&self) -> String {
        format!(
            "DiscOnPlane(point={:?}, normal={:?}, rim_radius={:?})",
            self.inner.point().as_slice(),
            self.inner.normal().as_slice(),
            self.inner.rim_radius()
        )
    }
}

/// The tool point on an implicit surface ψ(a) = 0 (ψ > 0 outside, where the tool is):
/// m = 1, Ψ = ψ(a), E_g = (∇ψᵀ R, 0); the normal force λ ≥ 0.
///
/// `surface` is any object with methods `value(a) -> float`, `gradient(a) -> (3,)` and
/// `hessian(a) -> (3, 3)` (`a`: a (3,) float64 array, the tool position in the world). An
/// exception raised by one of them propagates to the caller unchanged; a return value of
/// the wrong shape, NaN or infinity raises `hfmc.InputError`.
#[pyclass(name = "PointOnSurface", module = "hfmc", extends = PyConstraint, frozen)]
pub struct PyPointOnSurface {
    surface: Option<Py<PyAny>>,
}

#[pymethods]
impl PyPointOnSurface {
    #[new]
    fn new(surface: &Bound<'_, PyAny>) -> PyResult<PyClassInitializer<Self>> {
        let inner = PointOnSurface::new(Arc::new(PySurface::new(surface)?));
        Ok(PyClassInitializer::from(PyConstraint {
            inner: Arc::new(inner),
        })
        .add_subclass(Self {
            surface: Some(surface.clone().unbind()),
        }))
    }

    /// The tool point on the sphere of `center` (3,) and `radius`, ψ(a) = (|a − c|² − r²)/(2r)
    /// (evaluated in Rust).
    #[staticmethod]
    fn sphere(py: Python<'_>, center: &Bound<'_, PyAny>, radius: f64) -> PyResult<Py<Self>> {
        let center = vector3(center, "center")?;
        let inner = PointOnSurface::sphere(center, radius).map_err(core_err)?;
        Py::new(
            py,
            PyClassInitializer::from(PyConstraint {
                inner: Arc::new(inner),
            })
            .add_subclass(Self { surface: None }),
        )
    }

    /// The Python surface object (None for `PointOnSurface.sphere`).
    #[getter]
    fn surface(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.surface.as_ref().map(|s| s.clone_ref(py))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        match &self.surface {
            Some(s) => {
                let r = s
                    .bind(py)
                    .repr()
                    .map(|r| r.to_string())
                    .unwrap_or_else(|_| "<surface>".into());
                format!("PointOnSurface({r})")
            }
            None => "PointOnSurface.sphere(...)".into(),
        }
    }
}

// ---------------------------------------------------------------------------------------
// The constrained robot
// ---------------------------------------------------------------------------------------

/// Two arrays returned together.
type Pair<'py, T> = (Bound<'py, T>, Bound<'py, T>);

/// The core constrained robot held by the Python classes.
pub type SharedSystem = ConstrainedRobot<Arc<dyn Constraint>>;

/// A robot whose frame `frame` is held on a contact `constraint` (paper §3–§7).
///
/// Every method is stateless (it takes the state it needs) and takes array-likes; a wrong
/// shape, NaN or infinity raises `hfmc.InputError`, and so does a finite input so large that
/// a result overflows (the message names it). `residual`, `constraint_jacobian`,
/// `constraint_bias`, `contact_wrench` and `contact_torques` also work where E_q loses rank;
/// the other methods refuse configurations beyond the conditioning limits (`hfmc.SolverError`
/// carrying the condition estimate): `rank_condition_limit` (default 1e5) on
/// ‖E_g‖_F‖J‖_F / σ_min(E_q), `mass_condition_limit` (default 1e10) on the condition of M,
/// `constraint_condition_limit` (default 1e12) on that of E_q M⁻¹ E_qᵀ (see the Rust
/// `ConditioningLimits`; `float("inf")` switches a check off).
#[pyclass(name = "ConstrainedRobot", module = "hfmc")]
pub struct PyConstrainedRobot {
    sys: SharedSystem,
    cd: ConstrainedData,
    robot: Py<PyRobot>,
    constraint: Py<PyConstraint>,
    frame_name: String,
}

impl PyConstrainedRobot {
    /// The core system (cloned by the controller, so that it never borrows this object).
    pub fn system(&self) -> &SharedSystem {
        &self.sys
    }

    fn q(&self, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(q, "q", self.sys.dof())
    }

    fn v(&self, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(v, "v", self.sys.dof())
    }

    fn lambda(&self, lam: &Bound<'_, PyAny>) -> PyResult<DVector<f64>> {
        Ok(DVector::from_vec(vector(lam, "lam", self.sys.dim())?))
    }

    fn frame(&self) -> FrameId {
        self.sys.frame()
    }

    /// The tool pose and `E_g` at `q` (no rank needed).
    fn pose_and_e_g(&mut self, q: &[f64]) -> PyResult<(Se3, TwistMatrix)> {
        let (model, frame) = (self.sys.model(), self.sys.frame());
        let data = self.cd.scratch_data();
        let c = self.sys.constraint();
        core_call(|| {
            let g = algorithms::frame_pose(model, data, q, frame)?;
            let mut e_g = TwistMatrix::zeros(c.dim());
            c.jacobian(&g, &mut e_g)?;
            Ok((g, e_g))
        })
    }

    /// `E_q = E_g J` at `q` (no rank needed).
    fn e_q(&mut self, q: &[f64]) -> PyResult<DMatrix<f64>> {
        let (_, e_g) = self.pose_and_e_g(q)?;
        let (model, frame) = (self.sys.model(), self.frame());
        let j = algorithms::frame_jacobian(model, self.cd.scratch_data(), q, frame)
            .map_err(core_err)?;
        Ok(&e_g * j)
    }
}

#[pymethods]
impl PyConstrainedRobot {
    /// Couples `robot`'s frame `frame` to `constraint` (needs 1 ≤ m < n and a frame that the
    /// joints move). The robot's model is copied.
    #[new]
    #[pyo3(signature = (
        robot,
        constraint,
        frame = "ee",
        *,
        rank_condition_limit = ConditioningLimits::default().rank,
        mass_condition_limit = ConditioningLimits::default().mass,
        constraint_condition_limit = ConditioningLimits::default().constraint,
    ))]
    fn new(
        robot: &Bound<'_, PyRobot>,
        constraint: &Bound<'_, PyConstraint>,
        frame: &str,
        rank_condition_limit: f64,
        mass_condition_limit: f64,
        constraint_condition_limit: f64,
    ) -> PyResult<Self> {
        let model = robot.borrow().model().clone();
        let c = constraint.get().shared();
        if c.dim() >= model.dof() {
            return Err(input_error(format!(
                "constraint '{}' has m = {} rows, but the robot has only n = {} joint \
                 coordinates (needs m < n)",
                c.name(),
                c.dim(),
                model.dof()
            )));
        }
        let limits = ConditioningLimits {
            mass: mass_condition_limit,
            constraint: constraint_condition_limit,
            rank: rank_condition_limit,
        };
        let sys = ConstrainedRobot::with_frame_name(model, c, frame)
            .and_then(|s| s.with_limits(limits))
            .map_err(core_err)?;
        let cd = ConstrainedData::new(&sys);
        Ok(Self {
            sys,
            cd,
            robot: robot.clone().unbind(),
            constraint: constraint.clone().unbind(),
            frame_name: frame.to_string(),
        })
    }

    /// The robot (the object given; its model was copied).
    #[getter]
    fn robot(&self, py: Python<'_>) -> Py<PyRobot> {
        self.robot.clone_ref(py)
    }

    /// The constraint.
    #[getter]
    fn constraint(&self, py: Python<'_>) -> Py<PyConstraint> {
        self.constraint.clone_ref(py)
    }

    /// Name of the constrained frame.
    #[getter(frame)]
    fn frame_name(&self) -> &str {
        &self.frame_name
    }

    /// Number of joint coordinates n.
    #[getter]
    fn dof(&self) -> usize {
        self.sys.dof()
    }

    /// Number of constraint rows m.
    #[getter]
    fn dim(&self) -> usize {
        self.sys.dim()
    }

    /// Number of free coordinates f = n − m.
    #[getter]
    fn free_dof(&self) -> usize {
        self.sys.free_dof()
    }

    /// Ψ_q(q), (m,).
    fn residual<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let (model, frame) = (self.sys.model(), self.sys.frame());
        let data = self.cd.scratch_data();
        let c = self.sys.constraint();
        let mut out = vec![0.0; c.dim()];
        core_call(|| {
            let g = algorithms::frame_pose(model, data, &q, frame)?;
            c.residual(&g, &mut out)
        })?;
        Ok(vector_out(py, &out))
    }

    /// E_q(q) = E_g J, (m, n): Ψ̇_q = E_q q̇.
    fn constraint_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        Ok(matrix_out(py, &self.e_q(&q)?))
    }

    /// Ė_q q̇ = Ė_g V + E_g J̇ q̇, (m,) (eq. (12)): with it, E_q q̈ + Ė_q q̇ = 0 on Σ.
    fn constraint_bias<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let (g, e_g) = self.pose_and_e_g(&q)?;
        let (model, frame) = (self.sys.model(), self.sys.frame());
        let data = self.cd.scratch_data();
        let c = self.sys.constraint();
        let bias = core_call(|| {
            let twist = algorithms::frame_velocity(model, data, &q, &v, frame)?;
            let jdqd = algorithms::frame_jdot_qdot(model, data, &q, &v, frame)?;
            let mut e_g_dot = TwistMatrix::zeros(c.dim());
            c.jacobian_dot(&g, &twist, &mut e_g_dot)?;
            let bias = &e_g_dot * twist.to_vector() + &e_g * jdqd;
            let inputs = [("q", q.as_slice(), 1), ("v", v.as_slice(), 2)];
            check_output(
                "ConstrainedRobot.constraint_bias",
                "bias",
                bias.as_slice(),
                &inputs,
            )?;
            Ok(bias)
        })?;
        Ok(vector_out(py, bias.as_slice()))
    }

    /// Constrained forward dynamics: (q̈ (n,), λ (m,)) of eqs. (18) and (26) under the joint
    /// torques `tau` (n,): M q̈ + C q̇ + N = τ + E_qᵀ λ with E_q q̈ + Ė_q q̇ = 0.
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let tau = vector(tau, "tau", self.sys.dof())?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let (qdd, lam) = core_call(|| {
            let (qdd, lam) = sys.forward_dynamics(cd, &q, &v, &tau)?;
            Ok((qdd.clone(), lam.clone()))
        })?;
        Ok((
            vector_out(py, qdd.as_slice()),
            vector_out(py, lam.as_slice()),
        ))
    }

    /// The mass-orthogonal split (25) of `tau` (n,) at `q`: (τ_motion, τ_force) with
    /// τ_force = β_qᵀ τ ∈ σ°, τ_motion = α_qᵀ τ (E_q M⁻¹ τ_motion = 0), τ = τ_motion + τ_force.
    fn split_torque<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let tau = vector(tau, "tau", self.sys.dof())?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let (motion, force) = core_call(|| {
            let (m, f) = sys.split_torque(cd, &q, &tau)?;
            Ok((m.clone(), f.clone()))
        })?;
        Ok((
            vector_out(py, motion.as_slice()),
            vector_out(py, force.as_slice()),
        ))
    }

    /// λ_d = M_λ E_q M⁻¹ Jᵀ D_d (eq. (50)), (m,), for the wrench `wrench` = (ρ, l) (6,) in
    /// the tool frame: E_gᵀ λ_d = D_d for every D_d that the contact can transmit.
    fn lambda_desired<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        wrench: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let w = vector6(wrench, "wrench")?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let lam = core_call(|| sys.lambda_desired(cd, &q, &w).cloned())?;
        Ok(vector_out(py, lam.as_slice()))
    }

    /// M_λ = (E_q M⁻¹ E_qᵀ)⁻¹, (m, m) (eq. (27)).
    fn mass_lambda<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        core_call(|| sys.update_position(cd, &q))?;
        Ok(matrix_out(py, self.cd.m_lambda().map_err(core_err)?))
    }

    /// The projectors (α_qᵀ, β_qᵀ), (n, n) each (eqs. (15), (17)): β_qᵀ = E_qᵀ M_λ E_q M⁻¹
    /// onto σ° along σ°⊥, α_qᵀ = I − β_qᵀ.
    fn projectors<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let n = self.sys.dof();
        let (sys, cd) = (&self.sys, &mut self.cd);
        core_call(|| sys.update_position(cd, &q))?;
        let mut beta_t = DMatrix::zeros(n, n);
        self.sys.beta_t(&self.cd, &mut beta_t).map_err(core_err)?;
        let alpha_t = DMatrix::identity(n, n) - &beta_t;
        Ok((matrix_out(py, &alpha_t), matrix_out(py, &beta_t)))
    }

    /// C_λ q̇ + N_λ = M_λ (E_q M⁻¹ (C q̇ + N) − Ė_q q̇), (m,) (eq. (27)): with it,
    /// −λ + C_λ q̇ + N_λ = M_λ E_q M⁻¹ τ (26).
    fn c_lambda_qdot_plus_n_lambda<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let mut out = DVector::zeros(self.sys.dim());
        let (sys, cd) = (&self.sys, &mut self.cd);
        core_call(|| {
            sys.update(cd, &q, &v, false)?;
            sys.c_lambda_qdot_plus_n_lambda(cd, &mut out)
        })?;
        Ok(vector_out(py, out.as_slice()))
    }

    /// The contact wrench D = E_gᵀ λ, (6,) = (force, torque) in the tool frame, at `q` for
    /// the contact parameters `lam` (m,).
    fn contact_wrench<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        lam: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let lam = self.lambda(lam)?;
        let (_, e_g) = self.pose_and_e_g(&q)?;
        let w: Vector6<f64> = e_g.tr_mul(&lam);
        let inputs = [("lam", lam.as_slice(), 1), ("q", q.as_slice(), 1)];
        check_output(
            "ConstrainedRobot.contact_wrench",
            "D",
            w.as_slice(),
            &inputs,
        )
        .map_err(core_err)?;
        Ok(vector_out(py, w.as_slice()))
    }

    /// The contact torques D_q = E_qᵀ λ, (n,) (eq. (16)), at `q` for `lam` (m,).
    fn contact_torques<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        lam: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let lam = self.lambda(lam)?;
        let e_q = self.e_q(&q)?;
        let d_q = e_q.tr_mul(&lam);
        let inputs = [("lam", lam.as_slice(), 1), ("q", q.as_slice(), 1)];
        check_output(
            "ConstrainedRobot.contact_torques",
            "D_q",
            d_q.as_slice(),
            &inputs,
        )
        .map_err(core_err)?;
        Ok(vector_out(py, d_q.as_slice()))
    }

    /// The coordinate partition A, (f, n), at `q` from the SVD of E_q(q) (paper §9.1,
    /// remark (ii)): orthonormal rows spanning the null space of E_q, so [A; E_q] is regular.
    fn partition<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let (sys, cd) = (&self.sys, &mut self.cd);
        let p = core_call(|| Partition::at(sys, cd, &q))?;
        Ok(matrix_out(py, p.matrix()))
    }

    /// The constraint's `cone_margin(lam)`: ≥ 0 inside the wrench cone.
    fn cone_margin(&self, lam: &Bound<'_, PyAny>) -> PyResult<f64> {
        let lam = self.lambda(lam)?;
        margin_of(&**self.sys.constraint(), lam.as_slice())
    }

    /// The constraint's `lifts_off(lam)`.
    fn lifts_off(&self, lam: &Bound<'_, PyAny>) -> PyResult<bool> {
        let lam = self.lambda(lam)?;
        Ok(self.sys.constraint().cone().lifts_off(lam.as_slice()))
    }

    /// The constraint's `project_wrench(lam)`: the nearest λ in the wrench cone (Clarabel);
    /// raises `hfmc.SolverError` on failure.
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
        let lam = self.lambda(lam)?;
        let options = projector_options(max_iter, time_limit, tol, accept_almost_solved);
        let p = projection(&**self.sys.constraint(), lam.as_slice(), &options)?;
        Ok(vector_out(py, &p.lambda))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "ConstrainedRobot(robot='{}', constraint={}, frame='{}', n={}, m={})",
            self.robot.borrow(py).model().name(),
            self.constraint
                .bind(py)
                .repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "<constraint>".into()),
            self.frame_name,
            self.sys.dof(),
            self.sys.dim()
        )
    }
}
