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
//!   mass, invalid inertia, massless subtree, refused mimic, no moving joint, a document
//!   beyond one of the loader's size limits (`UrdfTooLarge`)) → `ModelError`;
//!   an unreadable URDF file is a bad robot description too (`ModelError`, not `OSError`);
//! - a bad argument (wrong size, NaN/inf, unknown frame or joint name, bad option value)
//!   → `InputError`;
//! - an invalid constraint, controller or cone parameter (`InvalidParameter`, the wrench-cone
//!   block errors; e.g. a rim radius not below the sphere radius, a partition matrix of the
//!   wrong shape) → `InputError`;
//! - `NonFiniteResult` (a NaN or infinity computed from finite inputs: an input too large
//!   for `f64`, e.g. `v = 1e200`; the message names it) → `InputError`: the value passed is
//!   the cause;
//! - `SingularConfiguration` (a configuration beyond a conditioning limit of the constrained
//!   dynamics, e.g. where `E_q` loses rank; carries the condition estimate) → `SolverError`:
//!   a valid configuration at which the numerical solve is refused;
//! - `StaleData` (a workspace quantity read before its update) → the root `HfmcError`: the
//!   Python layer always updates first, so it would be an internal error;
//! - `NotPositiveDefinite` (the Cholesky factorisation of `M(q)` or `M_u` broke down
//!   numerically), `Singular` (`[A; E_q]` is singular), `ConeSolverSetup` and
//!   `ConeSolverFailed` (Clarabel returned no usable projection) → `SolverError`: the inputs
//!   were valid and finite, a numerical solve failed;
//! - `OutsideWrenchCone` (the controller's policy `cone="refuse"` met a desired contact force
//!   outside the wrench cone) → `SolverError`: every argument was valid, it is the state
//!   reached at run time that the controller refuses to act on (raised from inside a
//!   simulation it stops the run, as a solver failure does); a `ValueError` would wrongly
//!   say that the caller passed a bad value;
//! - `Constraint` and `Law` errors caused by a user's Python callback (an implicit surface,
//!   a motion or force law, a wrench field) → the **original Python exception**, re-raised
//!   unchanged (same object, traceback into the callback; on Python ≥ 3.11 with a note
//!   naming the callback, see [`with_note`]); a callback that returned a value of the wrong
//!   shape, NaN or infinity → `InputError` naming the callback; `Constraint`/`Law` errors of
//!   the Rust laws and constraints themselves → the root `HfmcError`;
//! - any variant added later → the root `HfmcError`.
//!
//! Mapping of [`hfmc_sim::Error`] (the scenarios, their runs and their logs, see
//! [`sim_err`]):
//! - `Core(e)` → the mapping of `e` above (an invalid scenario option such as `rtol <= 0`
//!   or an unknown integrator name is a core `InvalidParameter` → `InputError`);
//! - `IkNotConverged`, `BranchNotFound`, `Continuation` (the joint reference could not be
//!   computed), `Integration` (the integrator could not be set up) → `SolverError`;
//! - a failed run (`hfmc_sim::RunFailure { error, partial }`, see [`run_failure_err`]) →
//!   the class of its error; when the integrator gave up part way it is a `SolverError`
//!   whose attribute `partial` is an `hfmc.SimResult` with every sample recorded before the
//!   failure (its `save_mcap` still works);
//! - `Log`, `LogNonFinite`, `LogShape`, `LogTime` (the MCAP log could not be created or
//!   written: a missing directory, no permission, a full disk, or a sample the log cannot
//!   hold) → the root `HfmcError`, with the path and the OS's reason in the message. Not an
//!   `OSError`: the tree has no class that is both, and every error hfmc raises is an
//!   `HfmcError` (as an unreadable URDF is a `ModelError`, not an `OSError`);
//! - any variant added later → the root `HfmcError`.
//!
//! One warning class: [`ModelWarning`] (`hfmc.ModelWarning`, a `UserWarning`), issued by
//! `Robot.from_urdf*` for each entry of the loaded model's `warnings` (e.g. an inertia that
//! breaks the triangle inequality, loaded with `inertia="warn"`); defined here with
//! `create_exception!`, as it needs a single base.
//!
//! The original exception travels through `hfmc-core` (whose errors are plain values) in a
//! thread-local slot: the callback wrapper stores the `PyErr` ([`store_callback_error`]) and
//! returns a `Constraint`/`Law` error; [`core_err`] takes it back out. [`core_call`] clears
//! the slot before each core call, so a stale exception is never raised by a later call.

use std::cell::RefCell;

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
        | Error::InvalidVisual { .. }
        | Error::NegativeMass { .. }
        | Error::InvalidInertia { .. }
        | Error::MasslessSubtree { .. }
        | Error::MimicRefused { .. }
        | Error::NoDof
        | Error::UrdfTooLarge { .. } => Kind::Model,
        Error::UnknownJoint { .. }
        | Error::UnknownFrame { .. }
        | Error::InvalidOption { .. }
        | Error::DimensionMismatch { .. }
        | Error::NonFiniteInput { .. }
        | Error::InvalidParameter { .. }
        | Error::ConeRowOutOfRange { .. }
        | Error::ConeRowReused { .. }
        | Error::ConeRowUncovered { .. }
        | Error::InvalidConeSlope { .. }
        | Error::EmptyConeBlock { .. } => Kind::Input,
        // numbers that must not come back silently (issue 7)
        Error::NonFiniteResult { .. } => Kind::Input,
        Error::SingularConfiguration { .. } => Kind::Solver,
        Error::StaleData { .. } => Kind::Hfmc,
        Error::NotPositiveDefinite { .. }
        | Error::Singular { .. }
        | Error::ConeSolverSetup { .. }
        | Error::ConeSolverFailed { .. }
        | Error::OutsideWrenchCone { .. } => Kind::Solver,
        _ => Kind::Hfmc,
    }
}

thread_local! {
    /// The exception of the last failed Python callback on this thread, waiting for
    /// [`core_err`] to re-raise it.
    static CALLBACK_ERROR: RefCell<Option<PyErr>> = const { RefCell::new(None) };
}

/// Keeps `err`, raised by (or about) a user's Python callback, to be re-raised by
/// [`core_err`] when the core error it caused comes back out of `hfmc-core`.
fn store_callback_error(err: PyErr) {
    CALLBACK_ERROR.with(|slot| *slot.borrow_mut() = Some(err));
}

fn take_callback_error() -> Option<PyErr> {
    CALLBACK_ERROR.with(|slot| slot.borrow_mut().take())
}

/// Stores `err` (see [`store_callback_error`]) and returns the text that the core error
/// standing for it carries (`"<callback> raised ValueError: boom"`).
pub fn callback_failure(callback: &str, err: PyErr) -> String {
    let text = format!("{callback} raised {err}");
    store_callback_error(err);
    text
}

/// Raises an [`hfmc_core::Error`] as its class of the tree, with its `Display` text; a
/// `Constraint` or `Law` error caused by a Python callback re-raises the callback's own
/// exception instead (see the module docs).
pub fn core_err(e: Error) -> PyErr {
    let pending = take_callback_error();
    if let (Error::Constraint { .. } | Error::Law { .. }, Some(err)) = (&e, pending) {
        return err;
    }
    new_err(kind_of(&e), e.to_string())
}

/// `err` with a PEP 678 note (Python ≥ 3.11; on older versions `err` is returned as it is).
pub fn with_note(py: Python<'_>, err: PyErr, note: String) -> PyErr {
    let value = err.value(py);
    if value.hasattr("add_note").unwrap_or(false) {
        let _ = value.call_method1("add_note", (note,));
    }
    err
}

/// Runs a call into `hfmc-core` that may evaluate Python callbacks: clears the callback
/// slot first, and raises a failure through [`core_err`].
pub fn core_call<T>(f: impl FnOnce() -> hfmc_core::Result<T>) -> PyResult<T> {
    drop(take_callback_error());
    f().map_err(core_err)
}

pyo3::create_exception!(
    hfmc,
    ModelWarning,
    pyo3::exceptions::PyUserWarning,
    "A robot description that was loaded although part of it is suspect (e.g. an inertia that \
     breaks the triangle inequality, with inertia=\"warn\"): the message names the link and \
     why; Robot.model_warnings lists them all."
);

/// Issues each of `warnings` as a [`ModelWarning`] (`warnings.warn`, pointing at the
/// caller's line). Fails if a warnings filter turns them into errors.
pub fn warn_model(py: Python<'_>, warnings: &[String]) -> PyResult<()> {
    let category = py.get_type::<ModelWarning>();
    for w in warnings {
        // XML text holds no NUL, but never panic on one
        let message = std::ffi::CString::new(w.replace('\0', " ")).unwrap_or_default();
        PyErr::warn(py, category.as_any(), &message, 1)?;
    }
    Ok(())
}

/// Imports the four exception classes (so that raising never has to) and adds them, and
/// [`ModelWarning`], to the module, where `hfmc._hfmc.InputError is hfmc.InputError`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    for kind in Kind::ALL {
        m.add(kind.name(), kind.class(py)?)?;
    }
    m.add("ModelWarning", py.get_type::<ModelWarning>())?;
    Ok(())
}

/// The class an [`hfmc_sim::Error`] is raised as (see the module docs).
pub fn sim_kind_of(e: &hfmc_sim::Error) -> Kind {
    use hfmc_sim::Error as S;
    match e {
        S::Core(core) => kind_of(core),
        S::IkNotConverged { .. }
        | S::BranchNotFound { .. }
        | S::Continuation { .. }
        | S::Integration { .. } => Kind::Solver,
        S::Path { .. } | S::PathUnreachable { .. } | S::SingularPath { .. } => Kind::Input,
        S::Log { .. } | S::LogNonFinite { .. } | S::LogShape { .. } | S::LogTime { .. } => {
            Kind::Hfmc
        }
        _ => Kind::Hfmc,
    }
}

/// Raises an [`hfmc_sim::Error`] as its class of the tree, with its `Display` text. A core
/// error goes through [`core_err`].
pub fn sim_err(e: hfmc_sim::Error) -> PyErr {
    match e {
        hfmc_sim::Error::Core(core) => core_err(core),
        other => new_err(sim_kind_of(&other), other.to_string()),
    }
}

/// Raises a failed run ([`hfmc_sim::RunFailure`]) as [`sim_err`] raises its error; when
/// the integrator gave up part way (samples were recorded), the `SolverError` carries the
/// partial record as its attribute `partial` (an `hfmc.SimResult`).
pub fn run_failure_err(f: hfmc_sim::RunFailure) -> PyErr {
    let hfmc_sim::RunFailure { error, partial } = f;
    let aborted = matches!(error, hfmc_sim::Error::Integration { .. }) && !partial.is_empty();
    let err = sim_err(error);
    if !aborted {
        return err;
    }
    Python::attach(|py| {
        let result = Py::new(py, crate::scenarios::PySimResult::from(*partial))
            .and_then(|r| err.value(py).setattr("partial", r));
        match result {
            Ok(()) => err,
            Err(e) => e,
        }
    })
}
