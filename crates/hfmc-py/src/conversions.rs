//! numpy ↔ nalgebra conversions and the checks of every array argument.
//!
//! Inputs are taken as `numpy.asarray(x, dtype=numpy.float64)` takes them (lists, tuples,
//! ints, other dtypes, any array-like), then checked: a wrong shape is an `InputError` that
//! names the argument and both shapes, a NaN or infinity an `InputError` that names the
//! argument and the index. Outputs are new, C-contiguous float64 arrays.

use hfmc_core::spatial::{Motion, Se3};
use nalgebra::{DMatrix, Dim, Matrix, Matrix3, RawStorage, Vector3, Vector6};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::input_error;

/// A shape written as Python writes it: `()`, `(6,)`, `(6, 2)`.
pub fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(usize::to_string).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// A float written as Python writes it (`nan`, `inf`, `-inf`, `1.5`).
fn fmt_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
}

/// `x` as a float64 array of any shape (`numpy.asarray(x, dtype=float64)`).
fn as_float_array<'py>(
    x: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    x.extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>()
        .map_err(|e| {
            input_error(format!(
                "{name} cannot be converted to a float64 array: {e}"
            ))
        })
}

/// Raises an `InputError` naming `name[index]` if some entry of `x` is not finite.
pub fn check_finite(name: &str, x: &[f64]) -> PyResult<()> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(input_error(format!(
            "{name}[{i}] is not finite ({})",
            fmt_float(x[i])
        ))),
        None => Ok(()),
    }
}

/// A finite vector of exactly `n` entries (shape `(n,)`).
pub fn vector(x: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let array = as_float_array(x, name)?;
    let shape = array.shape();
    if shape != [n] {
        return Err(input_error(format!(
            "{name} has shape {}, expected ({n},)",
            fmt_shape(shape)
        )));
    }
    let values: Vec<f64> = array.as_array().iter().copied().collect();
    check_finite(name, &values)?;
    Ok(values)
}

/// A finite 3-vector (shape `(3,)`).
pub fn vector3(x: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector3<f64>> {
    Ok(Vector3::from_column_slice(&vector(x, name, 3)?))
}

/// A finite float (anything `float()` accepts).
pub fn finite_float(x: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let value: f64 = x
        .extract()
        .map_err(|e| input_error(format!("{name} is not a number: {e}")))?;
    if !value.is_finite() {
        return Err(input_error(format!(
            "{name} is not finite ({})",
            fmt_float(value)
        )));
    }
    Ok(value)
}

/// A new `(n,)` float64 array.
pub fn vector_out<'py>(py: Python<'py>, x: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, x)
}

/// A new C-contiguous `(rows, cols)` float64 array.
pub fn matrix_out<'py, R, C, S>(
    py: Python<'py>,
    m: &Matrix<f64, R, C, S>,
) -> Bound<'py, PyArray2<f64>>
where
    R: Dim,
    C: Dim,
    S: RawStorage<f64, R, C>,
{
    let array = Array2::from_shape_fn(m.shape(), |(i, j)| m[(i, j)]);
    PyArray2::from_owned_array(py, array)
}

/// A finite float64 array of any shape: its shape and its entries in row-major order.
pub fn float_array(x: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let array = as_float_array(x, name)?;
    let shape = array.shape().to_vec();
    let values: Vec<f64> = array.as_array().iter().copied().collect();
    check_finite(name, &values)?;
    Ok((shape, values))
}

/// A finite `(rows, cols)` matrix.
pub fn matrix(
    x: &Bound<'_, PyAny>,
    name: &str,
    rows: usize,
    cols: usize,
) -> PyResult<DMatrix<f64>> {
    let array = as_float_array(x, name)?;
    let shape = array.shape();
    if shape != [rows, cols] {
        return Err(input_error(format!(
            "{name} has shape {}, expected ({rows}, {cols})",
            fmt_shape(shape)
        )));
    }
    let values: Vec<f64> = array.as_array().iter().copied().collect();
    check_finite(name, &values)?;
    Ok(DMatrix::from_row_slice(rows, cols, &values))
}

/// Largest deviation from a rotation (`‖RᵀR − I‖∞`) or from the bottom row `(0, 0, 0, 1)`
/// that a pose may have: poses from `Robot.frame_pose` are orthonormal to ~1e-15; 1e-6 also
/// takes poses that went through float32 or were typed with 7 digits.
const POSE_TOL: f64 = 1e-6;

/// A homogeneous transform `(4, 4)`, finite, with bottom row `(0, 0, 0, 1)` and an
/// orthonormal, right-handed rotation block (to [`POSE_TOL`]).
pub fn pose(x: &Bound<'_, PyAny>, name: &str) -> PyResult<Se3> {
    let m = matrix(x, name, 4, 4)?;
    let bottom = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)] - 1.0];
    if bottom.iter().any(|v| v.abs() > POSE_TOL) {
        return Err(input_error(format!(
            "{name} is not a homogeneous transform: its last row is {:?}, expected [0, 0, 0, 1]",
            [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]]
        )));
    }
    let rot = Matrix3::from_fn(|i, j| m[(i, j)]);
    let deviation = (rot.transpose() * rot - Matrix3::identity()).amax();
    if deviation > POSE_TOL || rot.determinant() < 0.0 {
        return Err(input_error(format!(
            "{name}[:3, :3] is not a rotation matrix (|RᵀR − I| = {deviation:.3e}, det = {:.6})",
            rot.determinant()
        )));
    }
    let trans = Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    Ok(Se3::new(rot, trans))
}

/// A body twist `(v, ω)`, shape `(6,)`.
pub fn twist(x: &Bound<'_, PyAny>, name: &str) -> PyResult<Motion> {
    let v = vector(x, name, 6)?;
    Ok(Motion::from_vector(&Vector6::from_column_slice(&v)))
}

/// A wrench `(ρ, l)`, shape `(6,)`.
pub fn vector6(x: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector6<f64>> {
    Ok(Vector6::from_column_slice(&vector(x, name, 6)?))
}
