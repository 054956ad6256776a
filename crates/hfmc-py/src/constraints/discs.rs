//! `hfmc.DiscOnSphere` and `hfmc.DiscOnPlane`: a disc pressed on a sphere or held on a plane.

use std::sync::Arc;

use hfmc_core::constraints::{DiscOnPlane, DiscOnSphere};
use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::base::PyConstraint;
use crate::conversions::{vector_out, vector3};
use crate::errors::core_err;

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

    /// Pickle support: `DiscOnSphere(center, radius, rim_radius)`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let c = self.inner.center();
        let args = (
            (c.x, c.y, c.z),
            self.inner.radius(),
            self.inner.rim_radius(),
        )
            .into_pyobject(py)?;
        crate::pickling::reduce_class(py, "DiscOnSphere", None, args, None)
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
    /// `point` and `normal` as given (before normalisation), for pickling.
    given: [Vector3<f64>; 2],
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
        .add_subclass(Self {
            inner,
            given: [point, normal],
        }))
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

    /// Pickle support: `DiscOnPlane(point, normal, rim_radius)` with the point and normal
    /// as they were given.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let [p, n] = self.given;
        let args = ((p.x, p.y, p.z), (n.x, n.y, n.z), self.inner.rim_radius()).into_pyobject(py)?;
        crate::pickling::reduce_class(py, "DiscOnPlane", None, args, None)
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
