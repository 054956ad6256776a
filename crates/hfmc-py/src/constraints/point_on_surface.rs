//! `hfmc.PointOnSurface`: the tool point on an implicit surface, a ready-made one (sphere,
//! cylinder, torus, evaluated in Rust) or any Python object with `value`, `gradient` and
//! `hessian` methods (called through [`PySurface`]).

use std::sync::Arc;

use hfmc_core::Error;
use hfmc_core::constraints::{ImplicitSurface, PointOnSurface};
use nalgebra::{Matrix3, Vector3};
use pyo3::prelude::*;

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
