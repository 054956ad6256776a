//! `hfmc.HybridController`: the hybrid force/motion controller (34) of `hfmc-core` with a
//! motion law, a force law, a partition schedule, a reference wrench and a cone policy, any
//! of which may be a Python callable.
//!
//! Python callables are wrapped as [`MotionLaw`], [`ForceLaw`] and [`WrenchField`]
//! implementations that call into Python with the GIL the caller already holds. An exception
//! they raise is re-raised unchanged by `step`; a return value of the wrong shape, NaN or
//! infinity raises `hfmc.InputError` naming the callback (see `errors.rs`).

use std::sync::{Mutex, PoisonError};

use hfmc_core::Error;
use hfmc_core::cone::WrenchProjector;
use hfmc_core::constrained::ConstrainedData;
use hfmc_core::control::{
    AugmentedPd, ComputedTorque, ConePolicy, ConstantWrench, ContactLoss, ForceComputedTorque,
    ForceContext, ForceLaw, ForcePi, FrictionCompensation, Gains, HybridController, JointReference,
    MotionContext, MotionLaw, PickAndPlace, WrenchField,
};
use hfmc_core::partition::{Partition, PartitionSchedule};
use hfmc_core::spatial::Se3;
use nalgebra::{DMatrix, DVector, SymmetricEigen, Vector6};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use crate::constraints::{PyConstrainedRobot, SharedSystem, projector_options, type_name};
use crate::conversions::{
    finite_float, float_array, fmt_shape, matrix, matrix_out, vector, vector_out,
};
use crate::errors::{callback_failure, core_call, core_err, input_error, with_note};

// ---------------------------------------------------------------------------------------
// Python callbacks
// ---------------------------------------------------------------------------------------

/// A name for a Python callable in messages: its `__qualname__`, else its type's name.
fn callable_name(f: &Bound<'_, PyAny>) -> String {
    f.getattr("__qualname__")
        .and_then(|n| n.extract::<String>())
        .unwrap_or_else(|_| type_name(f))
}

/// A motion law `f(ctx) -> tau_u (f,)` written in Python; `ctx` is a dict (see the class
/// docs of `HybridController`). `C_u` is computed only when the callable has a true
/// attribute `needs_coriolis_matrix`.
struct PyMotionLaw {
    func: Py<PyAny>,
    name: String,
    needs_c_u: bool,
}

impl MotionLaw for PyMotionLaw {
    fn name(&self) -> &str {
        &self.name
    }

    fn needs_coriolis_matrix(&self) -> bool {
        self.needs_c_u
    }

    fn compute(
        &mut self,
        ctx: &MotionContext<'_>,
        tau_u: &mut DVector<f64>,
    ) -> hfmc_core::Result<()> {
        let f = tau_u.len();
        Python::attach(|py| -> PyResult<()> {
            let d = PyDict::new(py);
            d.set_item("t", ctx.t)?;
            for (key, x) in [
                ("u", ctx.u),
                ("u_dot", ctx.u_dot),
                ("u_ref", ctx.u_ref),
                ("u_dot_ref", ctx.u_dot_ref),
                ("u_ddot_ref", ctx.u_ddot_ref),
                ("e_u", ctx.e_u),
                ("e_u_dot", ctx.e_u_dot),
                ("n_u", ctx.n_u),
                ("c_u_u_dot_plus_n_u", ctx.c_u_u_dot_plus_n_u),
            ] {
                d.set_item(key, vector_out(py, x.as_slice()))?;
            }
            d.set_item("m_u", matrix_out(py, ctx.m_u))?;
            match ctx.c_u {
                Some(c_u) => d.set_item("c_u", matrix_out(py, c_u))?,
                None => d.set_item("c_u", py.None())?,
            }
            let out = self.func.bind(py).call1((d,)).map_err(|e| {
                with_note(
                    py,
                    e,
                    format!(
                        "raised by the motion law {}(ctx) of an hfmc.HybridController",
                        self.name
                    ),
                )
            })?;
            let values = vector(&out, "the return value of the motion law (tau_u)", f)?;
            tau_u.copy_from_slice(&values);
            Ok(())
        })
        .map_err(|err| Error::Law {
            law: self.name.clone(),
            reason: callback_failure(&format!("motion law {}(ctx)", self.name), err),
        })
    }
}

/// A force law `f(ctx) -> tau_lambda (m,)` written in Python.
struct PyForceLaw {
    func: Py<PyAny>,
    name: String,
}

impl ForceLaw for PyForceLaw {
    fn name(&self) -> &str {
        &self.name
    }

    fn compute(
        &mut self,
        ctx: &ForceContext<'_>,
        tau_lambda: &mut DVector<f64>,
    ) -> hfmc_core::Result<()> {
        let m = tau_lambda.len();
        Python::attach(|py| -> PyResult<()> {
            let d = PyDict::new(py);
            d.set_item("t", ctx.t)?;
            d.set_item("q", vector_out(py, ctx.q))?;
            d.set_item("q_dot", vector_out(py, ctx.q_dot))?;
            match ctx.measured_wrench {
                Some(w) => d.set_item("measured_wrench", vector_out(py, w.as_slice()))?,
                None => d.set_item("measured_wrench", py.None())?,
            }
            match ctx.lambda_measured {
                Some(l) => d.set_item("lambda_measured", vector_out(py, l.as_slice()))?,
                None => d.set_item("lambda_measured", py.None())?,
            }
            d.set_item("lambda_ref", vector_out(py, ctx.lambda_ref.as_slice()))?;
            d.set_item("residual", vector_out(py, ctx.residual.as_slice()))?;
            d.set_item(
                "residual_rate",
                vector_out(py, ctx.residual_rate.as_slice()),
            )?;
            d.set_item("normal_row", ctx.normal_row)?;
            d.set_item("m_lambda", matrix_out(py, ctx.m_lambda))?;
            d.set_item(
                "c_lambda_q_dot_plus_n_lambda",
                vector_out(py, ctx.c_lambda_q_dot_plus_n_lambda.as_slice()),
            )?;
            let out = self.func.bind(py).call1((d,)).map_err(|e| {
                with_note(
                    py,
                    e,
                    format!(
                        "raised by the force law {}(ctx) of an hfmc.HybridController",
                        self.name
                    ),
                )
            })?;
            let values = vector(&out, "the return value of the force law (tau_lambda)", m)?;
            tau_lambda.copy_from_slice(&values);
            Ok(())
        })
        .map_err(|err| Error::Law {
            law: self.name.clone(),
            reason: callback_failure(&format!("force law {}(ctx)", self.name), err),
        })
    }
}

/// A reference wrench field `f(pose (4, 4)) -> (6,)` written in Python.
struct PyWrenchField {
    func: Py<PyAny>,
    name: String,
}

impl WrenchField for PyWrenchField {
    fn wrench(&self, pose: &Se3, out: &mut Vector6<f64>) -> hfmc_core::Result<()> {
        Python::attach(|py| -> PyResult<()> {
            let g = matrix_out(py, &pose.to_homogeneous());
            let w = self.func.bind(py).call1((g,)).map_err(|e| {
                with_note(
                    py,
                    e,
                    format!(
                        "raised by the wrench field {}(pose) of an hfmc.HybridController",
                        self.name
                    ),
                )
            })?;
            let values = vector(&w, "the return value of the wrench field", 6)?;
            out.copy_from_slice(&values);
            Ok(())
        })
        .map_err(|err| Error::Law {
            law: format!("wrench field {}", self.name),
            reason: callback_failure(&format!("wrench field {}(pose)", self.name), err),
        })
    }
}

/// A task's motion law from a Python callable `law(ctx) -> tau_u` (the convention of
/// `HybridController`'s callables): every controller built gets a fresh wrapper around the
/// same callable.
pub(crate) fn motion_law_factory(
    f: &Bound<'_, PyAny>,
) -> PyResult<hfmc_sim::task::LawFactory<dyn MotionLaw>> {
    let name = callable_name(f);
    let needs_c_u = match f.getattr_opt("needs_coriolis_matrix")? {
        Some(flag) => flag.is_truthy()?,
        None => false,
    };
    let func = f.clone().unbind();
    let law_name = name.clone();
    Ok(hfmc_sim::task::LawFactory {
        name,
        make: std::sync::Arc::new(move || {
            let func = Python::attach(|py| func.clone_ref(py));
            Box::new(PyMotionLaw {
                func,
                name: law_name.clone(),
                needs_c_u,
            }) as Box<dyn MotionLaw>
        }),
    })
}

/// A task's force law from a Python callable `law(ctx) -> tau_lambda`.
pub(crate) fn force_law_factory(f: &Bound<'_, PyAny>) -> hfmc_sim::task::LawFactory<dyn ForceLaw> {
    let name = callable_name(f);
    let func = f.clone().unbind();
    let law_name = name.clone();
    hfmc_sim::task::LawFactory {
        name,
        make: std::sync::Arc::new(move || {
            let func = Python::attach(|py| func.clone_ref(py));
            Box::new(PyForceLaw {
                func,
                name: law_name.clone(),
            }) as Box<dyn ForceLaw>
        }),
    }
}

// ---------------------------------------------------------------------------------------
// Options
// ---------------------------------------------------------------------------------------

/// A gain: a scalar (times I), an `(f,)` diagonal or an `(f, f)` matrix.
fn gain_matrix(x: &Bound<'_, PyAny>, name: &str, f: usize) -> PyResult<DMatrix<f64>> {
    let (shape, values) = float_array(x, name)?;
    match shape.as_slice() {
        [] => Ok(DMatrix::identity(f, f) * values[0]),
        [k] if *k == f => Ok(DMatrix::from_diagonal(&DVector::from_vec(values))),
        [r, c] if *r == f && *c == f => Ok(DMatrix::from_row_slice(f, f, &values)),
        _ => Err(input_error(format!(
            "{name} has shape {}, expected a scalar, ({f},) or ({f}, {f}) (f = n − m = {f})",
            fmt_shape(&shape)
        ))),
    }
}

/// The critically damped `K_D = 2 √K_P` (the symmetric square root) for a symmetric positive
/// semi-definite `K_P`.
fn critical_damping(kp: &DMatrix<f64>) -> PyResult<DMatrix<f64>> {
    let f = kp.nrows();
    let scale = kp.amax().max(f64::MIN_POSITIVE);
    let asym = (kp - kp.transpose()).amax();
    let not_psd = || {
        input_error(
            "kd=None needs kp symmetric positive semi-definite (to use the critically damped \
             kd = 2·sqrt(kp)); give kd explicitly",
        )
    };
    if asym > 1e-12 * scale {
        return Err(not_psd());
    }
    let is_diagonal = (0..f).all(|i| (0..f).all(|j| i == j || kp[(i, j)] == 0.0));
    if is_diagonal {
        if kp.diagonal().iter().any(|&k| k < 0.0) {
            return Err(not_psd());
        }
        return Ok(DMatrix::from_diagonal(
            &kp.diagonal().map(|k| 2.0 * k.sqrt()),
        ));
    }
    let eig = SymmetricEigen::new(kp.clone());
    if eig.eigenvalues.iter().any(|&l| l < -1e-12 * scale) {
        return Err(not_psd());
    }
    let roots = eig.eigenvalues.map(|l| 2.0 * l.max(0.0).sqrt());
    Ok(&eig.eigenvectors * DMatrix::from_diagonal(&roots) * eig.eigenvectors.transpose())
}

/// The partition schedule: `None` (computed at the first step), a constant `(f, n)` matrix,
/// or `[(t0, A0), (t1, A1), ...]` with increasing times.
fn schedule(
    x: Option<&Bound<'_, PyAny>>,
    f: usize,
    n: usize,
) -> PyResult<Option<PartitionSchedule>> {
    let Some(x) = x else { return Ok(None) };
    if let Ok(array) = x.extract::<PyArrayLikeDyn<'_, f64, AllowTypeChange>>()
        && array.ndim() == 2
    {
        let a = matrix(x, "partitions", f, n)?;
        return Ok(Some(PartitionSchedule::constant(
            Partition::new(a).map_err(core_err)?,
        )));
    }
    let bad = || {
        input_error(
            "partitions must be None, an (f, n) matrix A or a list of (t, A) pairs with \
             increasing t",
        )
    };
    let mut entries = Vec::new();
    for (k, item) in x.try_iter().map_err(|_| bad())?.enumerate() {
        let item = item?;
        if item.is_instance_of::<PyString>() || item.len().ok() != Some(2) {
            return Err(bad());
        }
        let t = finite_float(&item.get_item(0)?, &format!("partitions[{k}][0] (t)"))?;
        let a = matrix(&item.get_item(1)?, &format!("partitions[{k}][1] (A)"), f, n)?;
        entries.push((t, Partition::new(a).map_err(core_err)?));
    }
    Ok(Some(PartitionSchedule::new(entries).map_err(core_err)?))
}

/// The cone policy from its name.
fn cone_policy(cone: &str, options: Option<&Bound<'_, PyDict>>) -> PyResult<ConePolicy> {
    match cone {
        "report" | "refuse" if options.is_some_and(|o| !o.is_empty()) => Err(input_error(format!(
            "projector_options are only used with cone='project', not cone='{cone}'"
        ))),
        "report" => Ok(ConePolicy::Report),
        "refuse" => Ok(ConePolicy::Refuse),
        "project" => {
            let mut max_iter = 50u32;
            let mut time_limit = None;
            let mut tol = 1e-9;
            let mut accept = true;
            if let Some(o) = options {
                for (key, value) in o.iter() {
                    let key: String = key
                        .extract()
                        .map_err(|_| input_error("projector_options keys must be strings"))?;
                    let name = format!("projector_options['{key}']");
                    match key.as_str() {
                        "max_iter" => {
                            max_iter = value
                                .extract()
                                .map_err(|_| input_error(format!("{name} must be an int ≥ 1")))?;
                        }
                        "time_limit" => {
                            time_limit = if value.is_none() {
                                None
                            } else {
                                Some(value.extract::<f64>().map_err(|_| {
                                    input_error(format!("{name} must be a float or None"))
                                })?)
                            };
                        }
                        "tol" => tol = finite_float(&value, &name)?,
                        "accept_almost_solved" => {
                            accept = value
                                .extract()
                                .map_err(|_| input_error(format!("{name} must be a bool")))?;
                        }
                        _ => {
                            return Err(input_error(format!(
                                "unknown projector option '{key}' (expected max_iter, \
                                 time_limit, tol, accept_almost_solved)"
                            )));
                        }
                    }
                }
            }
            Ok(ConePolicy::Project(projector_options(
                max_iter, time_limit, tol, accept,
            )))
        }
        other => Err(input_error(format!(
            "cone is '{other}', expected 'report', 'project' or 'refuse'"
        ))),
    }
}

/// The keys of a dict option with their float values, refusing unknown keys.
fn dict_floats(d: &Bound<'_, PyDict>, option: &str, keys: &[&str]) -> PyResult<Vec<(String, f64)>> {
    let mut out = Vec::new();
    for (key, value) in d.iter() {
        let key: String = key
            .extract()
            .map_err(|_| input_error(format!("{option} keys must be strings")))?;
        if !keys.contains(&key.as_str()) {
            return Err(input_error(format!(
                "unknown {option} key '{key}' (expected {})",
                keys.join(", ")
            )));
        }
        let v = finite_float(&value, &format!("{option}['{key}']"))?;
        out.push((key, v));
    }
    Ok(out)
}

/// `contact_loss`: None or False (off), True (the defaults of `ContactLoss`) or a dict
/// with any of fraction, dwell, min_reference, speed, bandwidth.
pub(crate) fn contact_loss_option(x: Option<&Bound<'_, PyAny>>) -> PyResult<Option<ContactLoss>> {
    let Some(x) = x else { return Ok(None) };
    if x.is_none() {
        return Ok(None);
    }
    if let Ok(flag) = x.cast::<pyo3::types::PyBool>() {
        return Ok(flag.is_true().then(ContactLoss::default));
    }
    let d = x.cast::<PyDict>().map_err(|_| {
        input_error(format!(
            "contact_loss must be None, a bool or a dict, not {}",
            type_name(x)
        ))
    })?;
    let mut c = ContactLoss::default();
    let keys = ["fraction", "dwell", "min_reference", "speed", "bandwidth"];
    for (key, v) in dict_floats(d, "contact_loss", &keys)? {
        match key.as_str() {
            "fraction" => c.fraction = v,
            "dwell" => c.dwell = v,
            "min_reference" => c.min_reference = v,
            "speed" => c.speed = v,
            _ => c.bandwidth = v,
        }
    }
    c.validate().map_err(core_err)?;
    Ok(Some(c))
}

/// `friction_compensation`: None (off), a float μ (Coulomb) or a dict with any of mu,
/// viscous, velocity_scale.
pub(crate) fn friction_option(
    x: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<FrictionCompensation>> {
    let Some(x) = x else { return Ok(None) };
    if x.is_none() {
        return Ok(None);
    }
    let f = if let Ok(d) = x.cast::<PyDict>() {
        let mut f = FrictionCompensation::coulomb(0.0);
        let keys = ["mu", "viscous", "velocity_scale"];
        for (key, v) in dict_floats(d, "friction_compensation", &keys)? {
            match key.as_str() {
                "mu" => f.mu = v,
                "viscous" => f.viscous = v,
                _ => f.velocity_scale = v,
            }
        }
        f
    } else {
        FrictionCompensation::coulomb(finite_float(x, "friction_compensation")?)
    };
    f.validate().map_err(core_err)?;
    Ok(Some(f))
}

/// `motion_observer`: None (off), a float (the bandwidth ω_o, rad/s; delay 0, which
/// `hfmc.simulate` replaces by its `delay`) or a dict with bandwidth and delay.
pub(crate) fn observer_option(
    x: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<hfmc_core::control::MotionObserver>> {
    let Some(x) = x else { return Ok(None) };
    if x.is_none() {
        return Ok(None);
    }
    let o = if let Ok(d) = x.cast::<PyDict>() {
        let mut o = hfmc_core::control::MotionObserver::new(f64::NAN, 0);
        for (key, v) in dict_floats(d, "motion_observer", &["bandwidth", "delay"])? {
            if key == "bandwidth" {
                o.bandwidth = v;
            } else if v >= 0.0 && v.fract() == 0.0 && v <= 1000.0 {
                o.delay = v as usize;
            } else {
                return Err(input_error(format!(
                    "motion_observer: delay is {v}, needs a whole number of samples in [0, 1000]"
                )));
            }
        }
        o
    } else {
        hfmc_core::control::MotionObserver::new(finite_float(x, "motion_observer")?, 0)
    };
    o.validate().map_err(core_err)?;
    Ok(Some(o))
}

type Controller = HybridController<Box<dyn MotionLaw>, Box<dyn ForceLaw>>;

/// The laws, wrench and policy until the partition is known (`partitions=None`).
struct Parts {
    motion: Box<dyn MotionLaw>,
    force: Box<dyn ForceLaw>,
    wrench: Box<dyn WrenchField>,
    policy: ConePolicy,
    friction: Option<FrictionCompensation>,
}

enum State {
    /// Waiting for the first step's `q_ref` to compute `A` from the SVD of `E_q`.
    Pending(Parts),
    Ready(Box<Controller>),
    /// Construction of the core controller failed at the first step (never expected).
    Broken,
}

// ---------------------------------------------------------------------------------------
// The controller
// ---------------------------------------------------------------------------------------

/// The hybrid force/motion controller of the paper (§7–§9, eq. (34)):
/// τ = M B_u M_u⁻¹ τ_u + E_qᵀ τ_λ, decoupling the loops into M_u ü + C_u u̇ + N_u = τ_u (35)
/// and −λ + C_λ q̇ + N_λ = τ_λ (36).
///
/// - `motion`: "computed_torque" (37), "augmented_pd" (42), "pick_and_place" (45) or a
///   callable `law(ctx) -> tau_u (f,)`, `ctx` a dict with t, u, u_dot, u_ref, u_dot_ref,
///   u_ddot_ref, e_u, e_u_dot (f,), m_u (f, f), n_u, c_u_u_dot_plus_n_u (f,) and c_u (f, f)
///   — `None` unless the callable has a true attribute `needs_coriolis_matrix`.
/// - `force`: "computed_torque" (38), "pi" ((38) with a PI loop on the measured force,
///   λ_cmd = λ_d + K_F e + K_I ∫e dt, e = λ_d − λ_meas, gains `kf` (default 0.2) and `ki`
///   (150 /s) times I, integral clamp `z_max` (0.4 N·s), optional `contact_loss` (True or a
///   dict: fraction, dwell, min_reference, speed, bandwidth)) or a callable
///   `law(ctx) -> tau_lambda (m,)`, `ctx` a dict with t, q, q_dot (n,), measured_wrench
///   (6,) or None, lambda_measured (m,) or None, lambda_ref, residual, residual_rate (m,),
///   normal_row (int or None), m_lambda (m, m), c_lambda_q_dot_plus_n_lambda (m,). The
///   measurement is what `set_measured_wrench` last set.
/// - `friction_compensation`: None, μ (float) or a dict (mu, viscous, velocity_scale): a
///   feedforward μ f_d along the reference's sliding direction in the motion torque.
/// - `kp`, `kd`: K_P, K_D as scalars (times I), (f,) diagonals or (f, f) matrices;
///   `kd=None` is the critically damped 2·sqrt(K_P) (2√10 for the default kp=10).
/// - `partitions`: `[(t0, A0), (t1, A1), ...]` (A_k (f, n) used from t_k on, the first also
///   before t0), one (f, n) matrix for all times, or None: A from the SVD of E_q at the
///   first step's `q_ref`, then kept.
/// - `wrench`: the reference wrench D_d = (ρ, l) in the tool frame, a constant (6,) or a
///   callable `field(pose (4, 4)) -> (6,)`; λ_d of eq. (50) follows from it.
/// - `cone`: what to do with a λ_d outside the wrench cone: "report" (use it, report the
///   margin), "project" (use its projection onto the cone, solved by Clarabel; options in
///   `projector_options`: max_iter, time_limit (None: no limit), tol, accept_almost_solved)
///   or "refuse" (raise `hfmc.SolverError`).
///
/// Exceptions raised by a callable propagate out of `step` unchanged.
#[pyclass(name = "HybridController", module = "hfmc")]
pub struct PyHybridController {
    sys: SharedSystem,
    sys_object: Py<PyConstrainedRobot>,
    /// In a mutex only to make the class `Sync` (the laws are `Send`, not `Sync`); every
    /// access is through `&mut self` (`Mutex::get_mut`), so it is never locked.
    state: Mutex<State>,
    motion_name: String,
    force_name: String,
    cone: String,
    kp: DMatrix<f64>,
    kd: DMatrix<f64>,
    /// The options of `task.controller()` for a task's controller (`hfmc.simulate` builds
    /// the same controller from them); `None` for one made by the constructor.
    pub(crate) task_options: Option<hfmc_sim::task::ControllerOptions>,
    measured: Option<Vector6<f64>>,
}

#[pymethods]
impl PyHybridController {
    #[new]
    #[pyo3(
        signature = (
            sys, motion = None, force = None, kp = None, kd = None, partitions = None,
            wrench = None, cone = "report", projector_options = None, kf = None, ki = None,
            z_max = None, contact_loss = None, friction_compensation = None
        ),
        text_signature = "(sys, motion='computed_torque', force='computed_torque', kp=10.0, \
                          kd=None, partitions=None, wrench=(0.0, 0.0, 20.0, 0.0, 0.0, 0.0), \
                          cone='report', projector_options=None, kf=None, ki=None, \
                          z_max=None, contact_loss=None, friction_compensation=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn new(
        sys: &Bound<'_, PyConstrainedRobot>,
        motion: Option<&Bound<'_, PyAny>>,
        force: Option<&Bound<'_, PyAny>>,
        kp: Option<&Bound<'_, PyAny>>,
        kd: Option<&Bound<'_, PyAny>>,
        partitions: Option<&Bound<'_, PyAny>>,
        wrench: Option<&Bound<'_, PyAny>>,
        cone: &str,
        projector_options: Option<&Bound<'_, PyDict>>,
        kf: Option<f64>,
        ki: Option<f64>,
        z_max: Option<f64>,
        contact_loss: Option<&Bound<'_, PyAny>>,
        friction_compensation: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let system = sys.borrow().system().clone();
        let (n, f) = (system.dof(), system.free_dof());
        let kp = match kp {
            Some(k) => gain_matrix(k, "kp", f)?,
            None => DMatrix::identity(f, f) * 10.0,
        };
        let kd = match kd {
            Some(k) => gain_matrix(k, "kd", f)?,
            None => critical_damping(&kp)?,
        };
        let gains = Gains::new(kp.clone(), kd.clone()).map_err(core_err)?;
        let (motion, motion_name): (Box<dyn MotionLaw>, String) = match motion {
            None => (
                Box::new(ComputedTorque::new(gains)),
                "computed_torque".into(),
            ),
            Some(m) if m.is_callable() => {
                let name = callable_name(m);
                let needs_c_u = match m.getattr_opt("needs_coriolis_matrix")? {
                    Some(flag) => flag.is_truthy()?,
                    None => false,
                };
                let law = PyMotionLaw {
                    func: m.clone().unbind(),
                    name: name.clone(),
                    needs_c_u,
                };
                (Box::new(law), name)
            }
            Some(m) => {
                let name: String = m.extract().map_err(|_| {
                    input_error(format!(
                        "motion must be 'computed_torque', 'augmented_pd', 'pick_and_place' \
                         or a callable, not {}",
                        type_name(m)
                    ))
                })?;
                let law: Box<dyn MotionLaw> = match name.as_str() {
                    "computed_torque" => Box::new(ComputedTorque::new(gains)),
                    "augmented_pd" => Box::new(AugmentedPd::new(gains)),
                    "pick_and_place" => Box::new(PickAndPlace::new(gains)),
                    other => {
                        return Err(input_error(format!(
                            "motion is '{other}', expected 'computed_torque', 'augmented_pd', \
                             'pick_and_place' or a callable"
                        )));
                    }
                };
                (law, name)
            }
        };
        let (force, force_name): (Box<dyn ForceLaw>, String) = match force {
            None => (Box::new(ForceComputedTorque), "computed_torque".into()),
            Some(l) if l.is_callable() => {
                let name = callable_name(l);
                (
                    Box::new(PyForceLaw {
                        func: l.clone().unbind(),
                        name: name.clone(),
                    }),
                    name,
                )
            }
            Some(l) => match l.extract::<String>().ok().as_deref() {
                Some("computed_torque") => {
                    (Box::new(ForceComputedTorque), "computed_torque".into())
                }
                Some("pi") => {
                    let options = hfmc_sim::task::PiOptions {
                        kf: kf.unwrap_or(hfmc_core::control::DEFAULT_KF),
                        ki: ki.unwrap_or(hfmc_core::control::DEFAULT_KI),
                        z_max: z_max.unwrap_or(hfmc_core::control::DEFAULT_Z_MAX),
                        contact_loss: contact_loss_option(contact_loss)?,
                    };
                    let law: ForcePi = options.law(system.dim()).map_err(crate::errors::sim_err)?;
                    (Box::new(law), "pi".into())
                }
                Some(other) => {
                    return Err(input_error(format!(
                        "force is '{other}', expected 'computed_torque', 'pi' or a callable"
                    )));
                }
                None => {
                    return Err(input_error(format!(
                        "force must be 'computed_torque', 'pi' or a callable, not {}",
                        type_name(l)
                    )));
                }
            },
        };
        if force_name != "pi"
            && (kf.is_some() || ki.is_some() || z_max.is_some() || contact_loss.is_some())
        {
            return Err(input_error(format!(
                "kf, ki, z_max and contact_loss are options of force='pi', not of \
                 force='{force_name}'"
            )));
        }
        let friction = friction_option(friction_compensation)?;
        let wrench: Box<dyn WrenchField> = match wrench {
            None => Box::new(ConstantWrench::normal_force(20.0)),
            Some(w) if w.is_callable() => Box::new(PyWrenchField {
                func: w.clone().unbind(),
                name: callable_name(w),
            }),
            Some(w) => Box::new(ConstantWrench(Vector6::from_column_slice(&vector(
                w, "wrench", 6,
            )?))),
        };
        let policy = cone_policy(cone, projector_options)?;
        if let ConePolicy::Project(options) = &policy {
            // check the options now rather than at the first step
            WrenchProjector::new(system.constraint().cone().clone(), options.clone())
                .map_err(core_err)?;
        }
        let parts = Parts {
            motion,
            force,
            wrench,
            policy,
            friction,
        };
        let state = match schedule(partitions, f, n)? {
            Some(s) => State::Ready(Box::new(build(&system, parts, s)?)),
            None => State::Pending(parts),
        };
        Ok(Self {
            sys: system,
            sys_object: sys.clone().unbind(),
            state: Mutex::new(state),
            motion_name,
            force_name,
            cone: cone.to_string(),
            kp,
            kd,
            task_options: None,
            measured: None,
        })
    }

    /// The constrained robot.
    #[getter]
    fn sys(&self, py: Python<'_>) -> Py<PyConstrainedRobot> {
        self.sys_object.clone_ref(py)
    }

    /// Name of the motion law ("computed_torque", ..., or the callable's qualified name).
    #[getter]
    fn motion(&self) -> &str {
        &self.motion_name
    }

    /// Name of the force law.
    #[getter]
    fn force(&self) -> &str {
        &self.force_name
    }

    /// The cone policy ("report", "project" or "refuse").
    #[getter]
    fn cone(&self) -> &str {
        &self.cone
    }

    /// K_P, (f, f) (unused by a callable motion law).
    #[getter]
    fn kp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.kp)
    }

    /// K_D, (f, f) (unused by a callable motion law).
    #[getter]
    fn kd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.kd)
    }

    /// The partition schedule as [(t_k, A_k (f, n)), ...] (t = -inf for a constant A), or
    /// None while `partitions=None` waits for the first step.
    #[getter]
    fn partitions<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyList>>> {
        let State::Ready(ctrl) = state(&mut self.state) else {
            return Ok(None);
        };
        let list = PyList::empty(py);
        for (t, p) in ctrl.schedule().entries() {
            list.append((*t, matrix_out(py, p.matrix())))?;
        }
        Ok(Some(list))
    }

    /// The force/torque sensor's latest reading, (6,) = (force, torque) in the tool frame,
    /// or None (no sensor, the default). It stays in force for every following `step`/`tau`
    /// until replaced; the force law sees it as `measured_wrench` and the λ it maps to
    /// (`sys.lambda_from_wrench` at the step's q) as `lambda_measured`.
    #[pyo3(signature = (wrench))]
    fn set_measured_wrench(&mut self, wrench: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        self.measured = match wrench {
            Some(w) if !w.is_none() => Some(crate::conversions::vector6(w, "wrench")?),
            _ => None,
        };
        Ok(())
    }

    /// The reading set by `set_measured_wrench`, (6,) or None.
    #[getter]
    fn measured_wrench<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.measured.map(|w| vector_out(py, w.as_slice()))
    }

    /// The force law's mode after the last step: "contact" (the hybrid law) or "approach"
    /// (force="pi" with contact_loss, after the contact was lost).
    #[getter]
    fn force_mode(&mut self) -> &'static str {
        match state(&mut self.state) {
            State::Ready(c) => c.output().force_mode.name(),
            _ => "contact",
        }
    }

    /// One evaluation of the control law τ = c(t, q, q̇) (21) against the joint reference
    /// (q_ref, qd_ref, qdd_ref) (n,) each. Returns a dict: tau, tau_motion, tau_force (n,),
    /// tau_u (f,), tau_lambda (m,), lambda_ref (λ_d used, after any projection) and
    /// lambda_ref_raw (λ_d of (50)) (m,), cone_margin (of the raw λ_d), projected, lifts_off,
    /// e_u, ed_u, u_ref, u_dot_ref, u_ddot_ref (f,), c_lambda_q_dot_plus_n_lambda (m,),
    /// lambda_command (m,) (the λ the force law commands), tau_friction (n,) (the friction
    /// feedforward), force_mode ("contact" | "approach"), partition_index.
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        q_ref: &Bound<'py, PyAny>,
        qd_ref: &Bound<'py, PyAny>,
        qdd_ref: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.sys.dof();
        let t = finite_float(t, "t")?;
        let q = vector(q, "q", n)?;
        let qd = vector(qd, "qd", n)?;
        let q_ref = vector(q_ref, "q_ref", n)?;
        let qd_ref = vector(qd_ref, "qd_ref", n)?;
        let qdd_ref = vector(qdd_ref, "qdd_ref", n)?;
        let sys = &self.sys;
        let state = state(&mut self.state);
        if let State::Pending(_) = state {
            let mut cd = ConstrainedData::new(sys);
            let a = core_call(|| Partition::at(sys, &mut cd, &q_ref))?;
            let State::Pending(parts) = std::mem::replace(state, State::Broken) else {
                unreachable!("checked above");
            };
            *state = State::Ready(Box::new(build(sys, parts, PartitionSchedule::constant(a))?));
        }
        let ctrl = match state {
            State::Ready(c) => c,
            _ => {
                return Err(crate::errors::new_err(
                    crate::errors::Kind::Hfmc,
                    "the controller could not be built at its first step",
                ));
            }
        };
        let reference = JointReference {
            q: &q_ref,
            qd: &qd_ref,
            qdd: &qdd_ref,
        };
        ctrl.set_measured_wrench(self.measured);
        core_call(|| ctrl.step(sys, t, &q, &qd, &reference).map(|_| ()))?;
        let out = ctrl.output();
        let d = PyDict::new(py);
        for (key, x) in [
            ("tau", &out.tau),
            ("tau_motion", &out.tau_motion),
            ("tau_force", &out.tau_force),
            ("tau_u", &out.tau_u),
            ("tau_lambda", &out.tau_lambda),
            ("lambda_ref", &out.lambda_ref),
            ("lambda_ref_raw", &out.lambda_ref_raw),
            ("e_u", &out.e_u),
            ("ed_u", &out.e_u_dot),
            ("u_ref", &out.u_ref),
            ("u_dot_ref", &out.u_dot_ref),
            ("u_ddot_ref", &out.u_ddot_ref),
            (
                "c_lambda_q_dot_plus_n_lambda",
                &out.c_lambda_q_dot_plus_n_lambda,
            ),
            ("lambda_command", &out.lambda_command),
            ("tau_friction", &out.tau_friction),
        ] {
            d.set_item(key, vector_out(py, x.as_slice()))?;
        }
        d.set_item("force_mode", out.force_mode.name())?;
        d.set_item("cone_margin", out.cone_margin)?;
        d.set_item("projected", out.projected)?;
        d.set_item("lifts_off", out.lifts_off)?;
        d.set_item("partition_index", out.partition_index)?;
        Ok(d)
    }

    /// `τ` (n,) alone: the torque of `step` without its diagnostics (for 1 kHz loops).
    #[allow(clippy::too_many_arguments)]
    fn tau<'py>(
        &mut self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        q_ref: &Bound<'py, PyAny>,
        qd_ref: &Bound<'py, PyAny>,
        qdd_ref: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let State::Pending(_) = state(&mut self.state) {
            let d = self.step(py, t, q, qd, q_ref, qd_ref, qdd_ref)?;
            return d
                .get_item("tau")?
                .ok_or_else(|| crate::errors::input_error("step() returned no tau"));
        }
        let n = self.sys.dof();
        let t = finite_float(t, "t")?;
        let q = vector(q, "q", n)?;
        let qd = vector(qd, "qd", n)?;
        let q_ref = vector(q_ref, "q_ref", n)?;
        let qd_ref = vector(qd_ref, "qd_ref", n)?;
        let qdd_ref = vector(qdd_ref, "qdd_ref", n)?;
        let reference = JointReference {
            q: &q_ref,
            qd: &qd_ref,
            qdd: &qdd_ref,
        };
        let tau = self.tau_only(t, &q, &qd, &reference)?;
        Ok(vector_out(py, &tau).into_any())
    }

    fn __repr__(&self) -> String {
        format!(
            "HybridController(motion='{}', force='{}', cone='{}', n={}, m={})",
            self.motion_name,
            self.force_name,
            self.cone,
            self.sys.dof(),
            self.sys.dim()
        )
    }
}

impl PyHybridController {
    /// The controller of a task (`task.controller()`, `crates/hfmc-py/src/tasks.rs`): the
    /// very core controller `hfmc.simulate` builds, wrapped for Python.
    pub(crate) fn from_task(
        sys_object: Bound<'_, PyConstrainedRobot>,
        ctl: hfmc_sim::task::TaskController,
        cone: &str,
    ) -> PyResult<Self> {
        let options = ctl.options().clone();
        let (sys, controller) = ctl.into_parts();
        let f = sys.free_dof();
        Ok(Self {
            sys,
            sys_object: sys_object.unbind(),
            state: Mutex::new(State::Ready(Box::new(controller))),
            motion_name: options.motion_name().to_string(),
            force_name: options.force_name().to_string(),
            cone: cone.to_string(),
            kp: DMatrix::identity(f, f) * options.kp,
            kd: DMatrix::identity(f, f) * options.kd(),
            task_options: Some(options.clone()),
            measured: None,
        })
    }

    /// `τ` (n,) alone: [`Self::step`] without building the diagnostics' dictionary.
    pub(crate) fn tau_only(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
    ) -> PyResult<Vec<f64>> {
        let sys = &self.sys;
        let measured = self.measured;
        match state(&mut self.state) {
            State::Ready(ctrl) => core_call(|| {
                ctrl.set_measured_wrench(measured);
                ctrl.step(sys, t, q, qd, reference)
                    .map(|o| o.tau.as_slice().to_vec())
            }),
            _ => Err(crate::errors::new_err(
                crate::errors::Kind::Hfmc,
                "tau() needs a controller whose partitions are known (call step() first)",
            )),
        }
    }
}

/// The state behind its (never contended) mutex.
fn state(m: &mut Mutex<State>) -> &mut State {
    m.get_mut().unwrap_or_else(PoisonError::into_inner)
}

fn build(sys: &SharedSystem, parts: Parts, schedule: PartitionSchedule) -> PyResult<Controller> {
    let mut c = HybridController::new(
        sys,
        parts.motion,
        parts.force,
        schedule,
        parts.wrench,
        parts.policy,
    )
    .map_err(core_err)?;
    c.set_friction_compensation(parts.friction)
        .map_err(core_err)?;
    Ok(c)
}
