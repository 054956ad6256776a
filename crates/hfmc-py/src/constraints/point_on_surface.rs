//! `hfmc.PointOnSurface`: the tool point on an implicit surface, a ready-made one (sphere,
//! cylinder, torus, evaluated in Rust) or any Python object with `value`, `gradient` and
//! `hessian` methods (called through [`PySurface`]).

use std::sync::Arc;

use hfmc_core::Error;
use hfmc_core::constraints::{Constraint, ImplicitSurface, PointOnSurface};
use nalgebra::{Matrix3, Vector3};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::base::PyConstraint;
use crate::conversions::{float_array, fmt_shape, matrix, vector_out, vector3};
use crate::errors::{callback_failure, core_err, input_error, with_note};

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
    /// The surface the constraint evaluates (the Rust one, or the Python object's adapter).
    implicit: Arc<dyn ImplicitSurface>,
    /// `PointOnSurface.<kind>(name=value, ...)` for a ready-made surface.
    repr: String,
    /// The constructor (`"sphere"`, ...) and its arguments as read, for pickling a
    /// ready-made surface.
    made_by: Option<(&'static str, Py<PyTuple>)>,
}

/// Whether `c` is a `PointOnSurface` on a Python object: its every evaluation calls into
/// Python (and takes the GIL).
pub(crate) fn calls_python(c: &Bound<'_, PyConstraint>) -> bool {
    c.cast::<PyPointOnSurface>()
        .is_ok_and(|p| p.get().surface.is_some())
}

impl PyPointOnSurface {
    /// The implicit surface the constraint evaluates (for paths over it).
    pub fn implicit_surface(&self) -> Arc<dyn ImplicitSurface> {
        Arc::clone(&self.implicit)
    }

    /// A ready-made (Rust) surface, or its construction error.
    fn ready_made(
        py: Python<'_>,
        c: hfmc_core::Result<PointOnSurface>,
        made_by: (&'static str, Bound<'_, PyTuple>),
    ) -> PyResult<Py<Self>> {
        let inner = c.map_err(core_err)?;
        let params = inner.parameters();
        let kind = params
            .iter()
            .find(|(k, _)| k == "surface")
            .map_or("surface", |(_, v)| v.as_str());
        let args: Vec<String> = params
            .iter()
            .filter(|(k, _)| k != "surface")
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        let repr = format!("PointOnSurface.{kind}({})", args.join(", "));
        let implicit = Arc::clone(inner.surface());
        Py::new(
            py,
            PyClassInitializer::from(PyConstraint {
                inner: Arc::new(inner),
            })
            .add_subclass(Self {
                surface: None,
                implicit,
                repr,
                made_by: Some((made_by.0, made_by.1.unbind())),
            }),
        )
    }
}

#[pymethods]
impl PyPointOnSurface {
    #[new]
    fn new(surface: &Bound<'_, PyAny>) -> PyResult<PyClassInitializer<Self>> {
        let implicit: Arc<dyn ImplicitSurface> = Arc::new(PySurface::new(surface)?);
        let inner = PointOnSurface::new(Arc::clone(&implicit));
        Ok(PyClassInitializer::from(PyConstraint {
            inner: Arc::new(inner),
        })
        .add_subclass(Self {
            surface: Some(surface.clone().unbind()),
            implicit,
            repr: String::new(),
            made_by: None,
        }))
    }

    /// The tool point on the sphere of `center` (3,) and `radius`, ψ(a) = (|a − c|² − r²)/(2r)
    /// (evaluated in Rust).
    #[staticmethod]
    fn sphere(py: Python<'_>, center: &Bound<'_, PyAny>, radius: f64) -> PyResult<Py<Self>> {
        let center = vector3(center, "center")?;
        let args = ((center.x, center.y, center.z), radius).into_pyobject(py)?;
        Self::ready_made(py, PointOnSurface::sphere(center, radius), ("sphere", args))
    }

    /// The tool point on the outside of the infinite cylinder of `radius` about the line
    /// through `point` (3,) along `axis` (3,, normalised): ψ(a) = (|P d|² − r²)/(2r) with
    /// d = a − point, P = I − u uᵀ (evaluated in Rust; |∇ψ| = 1 on the surface).
    #[staticmethod]
    fn cylinder(
        py: Python<'_>,
        point: &Bound<'_, PyAny>,
        axis: &Bound<'_, PyAny>,
        radius: f64,
    ) -> PyResult<Py<Self>> {
        let point = vector3(point, "point")?;
        let axis = vector3(axis, "axis")?;
        let args = (
            (point.x, point.y, point.z),
            (axis.x, axis.y, axis.z),
            radius,
        )
            .into_pyobject(py)?;
        Self::ready_made(
            py,
            PointOnSurface::cylinder(point, axis, radius),
            ("cylinder", args),
        )
    }

    /// The tool point on the outside of the ring torus about `axis` (3,, normalised)
    /// through `center` (3,): the tube of radius `minor` about the circle of radius
    /// `major > minor`; ψ(a) = (s² − r²)/(2r) with s the distance from that circle
    /// (evaluated in Rust; |∇ψ| = 1 on the surface; on the axis itself, inside the hole, the
    /// gradient is undefined and evaluating it raises `hfmc.HfmcError`).
    #[staticmethod]
    fn torus(
        py: Python<'_>,
        center: &Bound<'_, PyAny>,
        axis: &Bound<'_, PyAny>,
        major: f64,
        minor: f64,
    ) -> PyResult<Py<Self>> {
        let center = vector3(center, "center")?;
        let axis = vector3(axis, "axis")?;
        let args = (
            (center.x, center.y, center.z),
            (axis.x, axis.y, axis.z),
            major,
            minor,
        )
            .into_pyobject(py)?;
        Self::ready_made(
            py,
            PointOnSurface::torus(center, axis, major, minor),
            ("torus", args),
        )
    }

    /// The Python surface object (None for the ready-made `sphere`, `cylinder` and `torus`).
    #[getter]
    fn surface(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.surface.as_ref().map(|s| s.clone_ref(py))
    }

    /// Pickle support: `PointOnSurface.sphere(...)` (cylinder, torus) with the arguments as
    /// read, or `PointOnSurface(surface)` with the Python surface object pickled as Python
    /// pickles it (its class by reference; cloudpickle for one defined interactively).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        match (&self.made_by, &self.surface) {
            (Some((name, args)), _) => crate::pickling::reduce_class(
                py,
                "PointOnSurface",
                Some(name),
                args.bind(py).clone(),
                None,
            ),
            (None, Some(s)) => {
                let args = PyTuple::new(py, [s.bind(py).clone()])?;
                crate::pickling::reduce_class(py, "PointOnSurface", None, args, None)
            }
            (None, None) => Err(crate::errors::new_err(
                crate::errors::Kind::Hfmc,
                "cannot pickle this PointOnSurface: it holds no surface to rebuild it from",
            )),
        }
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
            None => self.repr.clone(),
        }
    }
}
