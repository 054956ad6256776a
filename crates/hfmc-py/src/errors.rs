//! The exception tree of `hfmc` and the mapping from [`hfmc_core::Error`] onto it.
//!
//! The classes are defined in Python (`python/hfmc/_errors.py`), because two of them need
//! two bases (`ModelError(HfmcError, ValueError)`, `InputError(HfmcError, ValueError)`,
//! `SolverError(HfmcError, RuntimeError)`), which `pyo3::create_exception!` cannot give.
//! The module's init imports them once into [`PyOnceLock`]s; raising looks them up there.
//!
//! Mapping of [`hfmc_core::Error`]:
//! - a bad robot description (URDF parse, unreadable file, unsupported joint, loop, several
//!   roots, missing link, duplicate name, zero axis, non-finite or invalid number, negative
//!   mass, invalid inertia, massless subtree, refused mimic, no moving joint) → `ModelError`;
//!   an unreadable URDF file is a bad robot description too (`ModelError`, not `OSError`);
//! - a bad argument (wrong size, NaN/inf, unknown frame or joint name, bad option value)
//!   → `InputError`;
//! - `NotPositiveDefinite` (the Cholesky factorisation of `M(q)` broke down numerically)
//!   → `SolverError`: the inputs were valid and finite, the linear solve failed;
//! - any variant added later → the root `HfmcError`.

use hfmc_core::Error;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

/// The Python module that defines the classes.
const ERRORS_MODULE: &str = "hfmc._errors";

/// One class of the tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `hfmc.HfmcError`, the root.
    Hfmc,
    /// `hfmc.ModelError`: bad robot description.
    Model,
    /// `hfmc.InputError`: bad argument.
    Input,
    /// `hfmc.SolverError`: a numerical solve failed.
    Solver,
}

static HFMC_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static MODEL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INPUT_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SOLVER_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

impl Kind {
    const ALL: [Kind; 4] = [Kind::Hfmc, Kind::Model, Kind::Input, Kind::Solver];

    fn name(self) -> &'static str {
        match self {
            Kind::Hfmc => "HfmcError",
            Kind::Model => "ModelError",
            Kind::Input => "InputError",
            Kind::Solver => "SolverError",
        }
    }

    fn cell(self) -> &'static PyOnceLock<Py<PyType>> {
        match self {
            Kind::Hfmc => &HFMC_ERROR,
            Kind::Model => &MODEL_ERROR,
            Kind::Input => &INPUT_ERROR,
            Kind::Solver => &SOLVER_ERROR,
        }
    }

    /// The class, imported on first use.
    fn class(self, py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
        self.cell().import(py, ERRORS_MODULE, self.name()).cloned()
    }

    /// The builtin base raised if `hfmc._errors` cannot be imported (it ships in the wheel,
    /// so only a broken install gets here; never panic instead).
    fn fallback(self, py: Python<'_>) -> Bound<'_, PyType> {
        match self {
            Kind::Hfmc => py.get_type::<PyException>(),
            Kind::Model | Kind::Input => py.get_type::<PyValueError>(),
            Kind::Solver => py.get_type::<PyRuntimeError>(),
        }
    }
}

/// An exception of class `kind` with message `msg`.
pub fn new_err(kind: Kind, msg: impl Into<String>) -> PyErr {
    let msg = msg.into();
    Python::attach(|py| {
        let ty = kind.class(py).unwrap_or_else(|_| kind.fallback(py));
        PyErr::from_type(ty, msg)
    })
}

/// An `hfmc.InputError`.
pub fn input_error(msg: impl Into<String>) -> PyErr {
    new_err(Kind::Input, msg)
}

/// The class an [`hfmc_core::Error`] is raised as.
pub fn kind_of(e: &Error) -> Kind {
    match e {
        Error::UrdfParse { .. }
        | Error::Io { .. }
        | Error::UnsupportedJoint { .. }
        | Error::ClosedLoop { .. }
        | Error::MultipleRoots { .. }
        | Error::NoRoot
        | Error::MissingLink { .. }
        | Error::DuplicateName { .. }
        | Error::ZeroAxis { .. }
        | Error::NonFiniteModel { .. }
        | Error::InvalidNumber { .. }
        | Error::NegativeMass { .. }
        | Error::InvalidInertia { .. }
        | Error::MasslessSubtree { .. }
        | Error::MimicRefused { .. }
        | Error::NoDof => Kind::Model,
        Error::UnknownJoint { .. }
        | Error::UnknownFrame { .. }
        | Error::InvalidOption { .. }
        | Error::DimensionMismatch { .. }
        | Error::NonFiniteInput { .. } => Kind::Input,
        Error::NotPositiveDefinite { .. } => Kind::Solver,
        _ => Kind::Hfmc,
    }
}

/// Raises an [`hfmc_core::Error`] as its class of the tree, with its `Display` text.
pub fn core_err(e: Error) -> PyErr {
    new_err(kind_of(&e), e.to_string())
}

/// Imports the four classes (so that raising never has to) and adds them to the module,
/// where `hfmc._hfmc.InputError is hfmc.InputError`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    for kind in Kind::ALL {
        m.add(kind.name(), kind.class(py)?)?;
    }
    Ok(())
}
