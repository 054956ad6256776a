//! Tasks in Python (`docs/tasks.md`): `hfmc.paths.*` (the `Path` class), `hfmc.Task`,
//! its `JointReference`, `task.controller()` (an `hfmc.HybridController`) and
//! `hfmc.simulate`. Every default lives in Rust (`hfmc_sim`): a keyword left at `None`
//! takes the Rust default, which the docstrings name and `task_defaults()` returns.

use std::sync::Arc;

use hfmc_core::control::ConePolicy;
use hfmc_core::spatial::Motion;
use hfmc_sim::paths::{
    self, ContactKind, Path, PoseReference, PoseSample, RasterOptions, Surface, TaskConstraint,
    TimeLaw, WaypointOptions,
};
use hfmc_sim::simulate::{IntegratorKind, SimOptions};
use hfmc_sim::task::{
    ControllerOptions, ForceKind, MotionKind, PiOptions, Task, TaskReference, TaskWrench,
};
use nalgebra::{Vector3, Vector6};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::constraints::{PyConstrainedRobot, PyConstraint, PyPointOnSurface};
use crate::control::PyHybridController;
use crate::conversions::{finite_float, matrix_out, pose, twist, vector, vector_out, vector3};
use crate::errors::{callback_failure, input_error, run_failure_err, sim_err, with_note};
use crate::plant::PyPlant;
use crate::robot::PyRobot;
use crate::scenarios::PySimResult;

// ---------------------------------------------------------------------------------------
// Paths
// ---------------------------------------------------------------------------------------

/// A path of the tool frame: `g_d(t)` (4×4), its body twist `V_d` (6,) and `V̇_d` (6,) for
/// `t ∈ [0, duration]`, C² inside segments, `breakpoints` where `V̇_d` may jump. Made by
/// `hfmc.paths.waypoints`, `raster`, `great_circles`, `custom`.
#[pyclass(name = "Path", module = "hfmc.paths", frozen)]
pub struct PyPath {
    pub(crate) inner: Arc<dyn Path>,
    /// The `hfmc.paths` function that made it and its arguments as read, for pickling
    /// (`None`: not picklable).
    pub(crate) made_by: Option<(&'static str, Py<PyTuple>)>,
    /// Whether evaluating the path calls into Python (`custom`, or a path over a
    /// `PointOnSurface` on a Python object).
    pub(crate) calls_python: bool,
}

impl PyPath {
    /// A path made by `hfmc.paths.<function>(*args)`.
    fn made(
        inner: Arc<dyn Path>,
        function: &'static str,
        args: Bound<'_, PyTuple>,
        calls_python: bool,
    ) -> Self {
        Self {
            inner,
            made_by: Some((function, args.unbind())),
            calls_python,
        }
    }
}

fn sample_dict<'py>(py: Python<'py>, s: &PoseSample) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("pose", matrix_out(py, &s.pose.to_homogeneous()))?;
    d.set_item("twist", vector_out(py, s.twist.to_vector().as_slice()))?;
    d.set_item(
        "twist_dot",
        vector_out(py, s.twist_dot.to_vector().as_slice()),
    )?;
    Ok(d)
}

#[pymethods]
impl PyPath {
    /// Duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// Times (s) where `V̇_d` may jump (segment ends).
    #[getter]
    fn breakpoints(&self) -> Vec<f64> {
        self.inner.breakpoints().to_vec()
    }

    /// `{"pose": (4, 4), "twist": (6,), "twist_dot": (6,)}` at `t`.
    fn eval<'py>(&self, py: Python<'py>, t: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let t = finite_float(t, "t")?;
        let s = self.inner.eval(t).map_err(sim_err)?;
        sample_dict(py, &s)
    }

    /// Pickle support: the `hfmc.paths` call that made the path, with its arguments as read
    /// (a custom path's `fn` pickles as Python pickles it: cloudpickle for a lambda).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        match &self.made_by {
            Some((function, args)) => crate::pickling::reduce(
                py,
                "hfmc.paths".into_pyobject(py)?.into_any(),
                Some(function),
                args.bind(py).clone(),
                None,
            ),
            None => Err(crate::errors::new_err(
                crate::errors::Kind::Hfmc,
                "cannot pickle this Path: it was not made by an hfmc.paths function",
            )),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Path(duration={}, breakpoints={})",
            self.inner.duration(),
            self.inner.breakpoints().len()
        )
    }
}

/// The task contact of a Python constraint: the constraint and its surface (read from the
/// object's `center`/`radius` or `point`/`normal` attributes, or the surface a
/// `PointOnSurface` evaluates).
fn task_constraint(c: &Bound<'_, PyConstraint>) -> PyResult<TaskConstraint> {
    let shared = c.get().shared();
    let name = shared.name().to_string();
    let any = c.as_any();
    let (surface, kind) = match name.as_str() {
        "disc_on_sphere" => (
            Surface::Sphere {
                center: vector3(&any.getattr("center")?, "center")?,
                radius: finite_float(&any.getattr("radius")?, "radius")?,
            },
            ContactKind::Disc,
        ),
        "disc_on_plane" => (
            Surface::Plane {
                point: vector3(&any.getattr("point")?, "point")?,
                normal: vector3(&any.getattr("normal")?, "normal")?,
            },
            ContactKind::Disc,
        ),
        _ => match any.cast::<PyPointOnSurface>() {
            // the surface the constraint evaluates: ready-made (in Rust) or a Python object
            Ok(p) => (
                Surface::Implicit(p.get().implicit_surface()),
                ContactKind::Point,
            ),
            Err(_) => {
                return Err(input_error(format!(
                    "constraint '{name}' has no surface paths can run on (needs a \
                     DiscOnSphere, a DiscOnPlane or a PointOnSurface)"
                )));
            }
        },
    };
    Ok(TaskConstraint::with_surface(shared, surface, kind))
}

fn waypoint_options(
    speed: Option<f64>,
    spin_rate: Option<f64>,
    heading: Option<&Bound<'_, PyAny>>,
    time_law: Option<&str>,
    dwell: Option<f64>,
) -> PyResult<WaypointOptions> {
    let d = WaypointOptions::default();
    Ok(WaypointOptions {
        speed: speed.unwrap_or(d.speed),
        spin_rate: spin_rate.unwrap_or(d.spin_rate),
        spin0: d.spin0,
        heading: match heading {
            Some(h) => vector3(h, "heading")?,
            None => d.heading,
        },
        time_law: match time_law {
            Some(s) => TimeLaw::from_name(s).map_err(sim_err)?,
            None => d.time_law,
        },
        dwell: dwell.unwrap_or(d.dwell),
    })
}

/// Points as rows `[x, y, z]` (their pickled form).
fn point_rows(points: &[Vector3<f64>]) -> Vec<(f64, f64, f64)> {
    points.iter().map(|p| (p.x, p.y, p.z)).collect()
}

fn points(x: &Bound<'_, PyAny>) -> PyResult<Vec<Vector3<f64>>> {
    let (shape, data) = crate::conversions::float_array(x, "points")?;
    if shape.len() != 2 || shape[1] != 3 {
        return Err(input_error(format!(
            "points must have shape (k, 3), got {}",
            crate::conversions::fmt_shape(&shape)
        )));
    }
    crate::conversions::check_finite("points", &data)?;
    Ok(data
        .chunks(3)
        .map(|c| Vector3::new(c[0], c[1], c[2]))
        .collect())
}

/// Waypoints on the constraint's surface, rest to rest (quintic time law, peak speed
/// `speed`; `None` = Rust's defaults: speed 0.05 m/s, spin_rate 0, heading (1, 0, 0),
/// time_law "quintic", dwell 0 s).
#[pyfunction]
#[pyo3(signature = (constraint, points, speed=None, spin_rate=None, heading=None, time_law=None, dwell=None))]
pub fn waypoints(
    constraint: &Bound<'_, PyConstraint>,
    points: &Bound<'_, PyAny>,
    speed: Option<f64>,
    spin_rate: Option<f64>,
    heading: Option<&Bound<'_, PyAny>>,
    time_law: Option<&str>,
    dwell: Option<f64>,
) -> PyResult<PyPath> {
    let c = task_constraint(constraint)?;
    let pts = self::points(points)?;
    let o = waypoint_options(speed, spin_rate, heading, time_law, dwell)?;
    let p = paths::waypoints(&c, &pts, &o).map_err(sim_err)?;
    let py = constraint.py();
    let args = (
        constraint.clone(),
        point_rows(&pts),
        speed,
        spin_rate,
        heading.map(|_| (o.heading.x, o.heading.y, o.heading.z)),
        time_law,
        dwell,
    )
        .into_pyobject(py)?;
    let calls_python = crate::constraints::point_on_surface::calls_python(constraint);
    Ok(PyPath::made(Arc::new(p), "waypoints", args, calls_python))
}

/// A raster on a plane (a DiscOnPlane): strokes of `length` along `along`, `spacing` apart
/// across `across` over `width`, from `corner`; the other keywords as `waypoints`.
#[pyfunction]
#[pyo3(signature = (plane, corner, along, across, length, width, spacing, speed=None, spin_rate=None, heading=None, dwell=None))]
#[allow(clippy::too_many_arguments)]
pub fn raster(
    plane: &Bound<'_, PyConstraint>,
    corner: &Bound<'_, PyAny>,
    along: &Bound<'_, PyAny>,
    across: &Bound<'_, PyAny>,
    length: f64,
    width: f64,
    spacing: f64,
    speed: Option<f64>,
    spin_rate: Option<f64>,
    heading: Option<&Bound<'_, PyAny>>,
    dwell: Option<f64>,
) -> PyResult<PyPath> {
    let c = task_constraint(plane)?;
    let pattern = RasterOptions {
        corner: vector3(corner, "corner")?,
        along: vector3(along, "along")?,
        across: vector3(across, "across")?,
        length,
        width,
        spacing,
    };
    let o = waypoint_options(speed, spin_rate, heading, None, dwell)?;
    let p = paths::raster(&c, &pattern, &o).map_err(sim_err)?;
    let v = |x: Vector3<f64>| (x.x, x.y, x.z);
    let args = (
        plane.clone(),
        v(pattern.corner),
        v(pattern.along),
        v(pattern.across),
        length,
        width,
        spacing,
        speed,
        spin_rate,
        heading.map(|_| v(o.heading)),
        dwell,
    )
        .into_pyobject(plane.py())?;
    let calls_python = crate::constraints::point_on_surface::calls_python(plane);
    Ok(PyPath::made(Arc::new(p), "raster", args, calls_python))
}

/// Great-circle arcs through `points` on a sphere (a DiscOnSphere), the orientation
/// transported along them and spinning at `spin_rate`; arc i lasts `arc_durations[i]`
/// (one value: all). Without points: the paper's reference (sphere of
/// `DiscOnSphere.paper`, top → −x → −y → top, 1 s per arc, 10 rev/s).
#[pyfunction]
#[pyo3(signature = (sphere, points=None, arc_durations=None, spin_rate=None))]
pub fn great_circles(
    sphere: &Bound<'_, PyConstraint>,
    points: Option<&Bound<'_, PyAny>>,
    arc_durations: Option<Vec<f64>>,
    spin_rate: Option<f64>,
) -> PyResult<PyPath> {
    let c = task_constraint(sphere)?;
    let py = sphere.py();
    let mut read_points = None;
    let p = match points {
        None => {
            if arc_durations.is_some() || spin_rate.is_some() {
                return Err(input_error(
                    "arc_durations and spin_rate need points (without points: the paper's path)",
                ));
            }
            paths::GreatCircles::paper()
        }
        Some(pts) => {
            let pts = self::points(pts)?;
            read_points = Some(point_rows(&pts));
            let durations = arc_durations.clone().unwrap_or_else(|| vec![1.0]);
            paths::great_circles(&c, &pts, &durations, spin_rate.unwrap_or(0.0), None)
                .map_err(sim_err)?
        }
    };
    let args = (sphere.clone(), read_points, arc_durations, spin_rate).into_pyobject(py)?;
    let calls_python = crate::constraints::point_on_surface::calls_python(sphere);
    Ok(PyPath::made(
        Arc::new(p),
        "great_circles",
        args,
        calls_python,
    ))
}

/// A path given by `fn(t) -> (pose (4, 4), twist (6,), twist_dot (6,))` on
/// `[0, duration]`, with `breakpoints`.
#[pyfunction]
#[pyo3(signature = (fn_, duration, breakpoints=Vec::new()))]
pub fn custom(fn_: &Bound<'_, PyAny>, duration: f64, breakpoints: Vec<f64>) -> PyResult<PyPath> {
    if !fn_.is_callable() {
        return Err(input_error("custom needs a callable fn(t)"));
    }
    let args = (fn_.clone(), duration, breakpoints.clone()).into_pyobject(fn_.py())?;
    let f = fn_.clone().unbind();
    let call = move |t: f64| -> hfmc_sim::Result<PoseSample> {
        Python::attach(|py| -> PyResult<PoseSample> {
            let out = f.bind(py).call1((t,)).map_err(|e| {
                with_note(
                    py,
                    e,
                    "raised by the fn(t) of an hfmc.paths.custom path".into(),
                )
            })?;
            let tup = out.cast::<PyTuple>().map_err(|_| {
                input_error("a custom path's fn(t) must return (pose, twist, twist_dot)")
            })?;
            if tup.len() != 3 {
                return Err(input_error(
                    "a custom path's fn(t) must return (pose, twist, twist_dot)",
                ));
            }
            Ok(PoseSample {
                pose: pose(&tup.get_item(0)?, "pose")?,
                twist: twist(&tup.get_item(1)?, "twist")?,
                twist_dot: Motion::from_vector(&crate::conversions::vector6(
                    &tup.get_item(2)?,
                    "twist_dot",
                )?),
            })
        })
        .map_err(|e| hfmc_sim::Error::Path {
            reason: callback_failure("fn(t)", e),
        })
    };
    let p = paths::custom(Arc::new(call), duration, &breakpoints).map_err(sim_err)?;
    Ok(PyPath::made(Arc::new(p), "custom", args, true))
}

// ---------------------------------------------------------------------------------------
// Task
// ---------------------------------------------------------------------------------------

/// A task: `robot`'s frame `frame` on `constraint` following `path` while pressing with
/// `wrench` ((6,) in the tool frame, or `fn(t) -> (6,)`). `q_seed`: IK start at t = 0
/// (None: the zero configuration); `rest_posture` (n,): for n > 6 the null space is drawn
/// to it.
#[pyclass(name = "Task", module = "hfmc", frozen)]
pub struct PyTask {
    inner: Task,
    robot: Py<PyRobot>,
    constraint: Py<PyConstraint>,
    /// The path object and the wrench as read (a (6,) tuple or the callable), for pickling.
    path_object: Py<PyPath>,
    wrench_arg: Py<PyAny>,
    /// Whether the task's evaluation calls into Python (a `PointOnSurface` on a Python
    /// object, a custom path, a wrench function): its full record then stays on one thread,
    /// since threads would only take turns at the GIL.
    calls_python: bool,
}

fn wrench_of(w: &Bound<'_, PyAny>) -> PyResult<TaskWrench> {
    if w.is_callable() {
        let f = w.clone().unbind();
        return Ok(TaskWrench::Function(Arc::new(move |t: f64| {
            Python::attach(|py| -> PyResult<Vector6<f64>> {
                let out = f.bind(py).call1((t,))?;
                crate::conversions::vector6(&out, "the return value of wrench(t)")
            })
            .map_err(|e| hfmc_sim::Error::Path {
                reason: callback_failure("wrench(t)", e),
            })
        })));
    }
    Ok(TaskWrench::Constant(crate::conversions::vector6(
        w, "wrench",
    )?))
}

#[pymethods]
impl PyTask {
    #[new]
    #[pyo3(signature = (robot, constraint, path, frame="ee", wrench=None, q_seed=None, rest_posture=None))]
    fn new(
        robot: &Bound<'_, PyRobot>,
        constraint: &Bound<'_, PyConstraint>,
        path: &Bound<'_, PyPath>,
        frame: &str,
        wrench: Option<&Bound<'_, PyAny>>,
        q_seed: Option<&Bound<'_, PyAny>>,
        rest_posture: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = robot.borrow().model().clone();
        let n = model.dof();
        let c = task_constraint(constraint)?;
        if c.dim() >= n {
            return Err(input_error(format!(
                "the constraint has m = {} rows, the robot n = {n} joints (needs m < n)",
                c.dim()
            )));
        }
        let callable_wrench = wrench.filter(|w| w.is_callable()).cloned();
        let wrench = match wrench {
            Some(w) => wrench_of(w)?,
            None => TaskWrench::Constant(Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0)),
        };
        let wrench_arg = match (&wrench, callable_wrench) {
            (_, Some(f)) => f.unbind(),
            (TaskWrench::Constant(w), None) => PyTuple::new(robot.py(), w.iter().copied())?
                .into_any()
                .unbind(),
            (_, None) => robot.py().None(),
        };
        let mut task = Task::new(model, c, path.get().inner.clone(), frame, wrench);
        task.q_seed = q_seed.map(|q| vector(q, "q_seed", n)).transpose()?;
        task.rest_posture = rest_posture
            .map(|q| vector(q, "rest_posture", n))
            .transpose()?;
        task.validate().map_err(sim_err)?;
        let calls_python = matches!(task.wrench, TaskWrench::Function(_))
            || path.get().calls_python
            || crate::constraints::point_on_surface::calls_python(constraint);
        Ok(Self {
            inner: task,
            robot: robot.clone().unbind(),
            constraint: constraint.clone().unbind(),
            path_object: path.clone().unbind(),
            wrench_arg,
            calls_python,
        })
    }

    /// Whether the task's evaluation calls into Python (its full record then stays on the
    /// calling thread).
    #[getter]
    fn _calls_python(&self) -> bool {
        self.calls_python
    }

    /// The path (the object the task was made with).
    #[getter]
    fn path(&self, py: Python<'_>) -> Py<PyPath> {
        self.path_object.clone_ref(py)
    }

    /// The robot (the object the task was made with; the task holds a copy of its model).
    #[getter]
    fn robot(&self, py: Python<'_>) -> Py<PyRobot> {
        self.robot.clone_ref(py)
    }

    /// The constraint (the object the task was made with).
    #[getter]
    fn constraint(&self, py: Python<'_>) -> Py<PyConstraint> {
        self.constraint.clone_ref(py)
    }

    /// The tool frame.
    #[getter]
    fn frame(&self) -> &str {
        &self.inner.frame
    }

    /// IK along the path, continued (any n): a `JointReference`. Raises `hfmc.InputError`
    /// naming the time where the path leaves the workspace or meets a singularity.
    fn joint_reference(&self, py: Python<'_>) -> PyResult<PyJointReference> {
        let task = &self.inner;
        let r = py.detach(|| task.joint_reference()).map_err(sim_err)?;
        Ok(PyJointReference {
            inner: std::sync::Mutex::new(r),
            n: task.model.dof(),
        })
    }

    /// The controller `hfmc.simulate` uses: an `hfmc.HybridController` with the partition
    /// recomputed along q_d every `partition_dt`, the gains and the task's wrench. `None`
    /// keywords take Rust's defaults: kp 10, kd 2√kp (critical), partition_dt 0.3.
    /// `force="pi"`: (38) with a PI loop on the measured force (`ctl.set_measured_wrench`),
    /// gains `kf` (0.2), `ki` (150 /s), integral clamp `z_max` (0.4 N·s), stable at every
    /// control period up to 4 ms with up to two samples of delay; `contact_loss` (True
    /// or a dict) adds the approach mode. `friction_compensation` (μ or a dict): the
    /// friction feedforward. `motion_ki` (1/s³): integral action on the motion error
    /// (sampled control only; stable for motion_ki < kp·kd). `motion_observer` (ω_o rad/s,
    /// or a dict: bandwidth, delay): a disturbance observer on the motion coordinates
    /// (sampled control only; `hfmc.simulate` sets its delay to the run's).
    /// `motion` and `force` may be Python callables (`law(ctx) -> tau_u (f,)`,
    /// `law(ctx) -> tau_lambda (m,)`, `ctx` a dict: the convention of
    /// `hfmc.HybridController`, `docs/tasks.md`).
    #[pyo3(signature = (motion=None, force=None, kp=None, kd=None, partition_dt=None, cone="report", kf=None, ki=None, z_max=None, contact_loss=None, friction_compensation=None, motion_ki=None, motion_observer=None))]
    #[allow(clippy::too_many_arguments)]
    fn controller(
        &self,
        py: Python<'_>,
        motion: Option<&Bound<'_, PyAny>>,
        force: Option<&Bound<'_, PyAny>>,
        kp: Option<f64>,
        kd: Option<f64>,
        partition_dt: Option<f64>,
        cone: &str,
        kf: Option<f64>,
        ki: Option<f64>,
        z_max: Option<f64>,
        contact_loss: Option<&Bound<'_, PyAny>>,
        friction_compensation: Option<&Bound<'_, PyAny>>,
        motion_ki: Option<f64>,
        motion_observer: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyHybridController> {
        let (motion, motion_law) = law_keyword(motion, "motion")?;
        let (force, force_law) = law_keyword(force, "force")?;
        let mut options = controller_options(&motion, &force, kp, kd, partition_dt, cone)?;
        set_laws(&mut options, motion_law, force_law)?;
        force_options(
            &mut options,
            kf,
            ki,
            z_max,
            contact_loss,
            friction_compensation,
        )?;
        motion_options(&mut options, motion_ki, motion_observer)?;
        let task = &self.inner;
        let ctl = py.detach(|| task.controller(&options)).map_err(sim_err)?;
        let sys = py
            .get_type::<PyConstrainedRobot>()
            .call1((
                self.robot.bind(py),
                self.constraint.bind(py),
                task.frame.as_str(),
            ))?
            .cast_into::<PyConstrainedRobot>()?;
        PyHybridController::from_task(sys, ctl, cone)
    }

    /// Pickle support: `Task(robot, constraint, path, frame, wrench, q_seed, rest_posture)`
    /// with each part pickled by its own `__reduce__` (a wrench `fn(t)` as Python pickles
    /// it).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let t = &self.inner;
        let args = (
            self.robot.clone_ref(py),
            self.constraint.clone_ref(py),
            self.path_object.clone_ref(py),
            t.frame.as_str(),
            self.wrench_arg.clone_ref(py),
            t.q_seed.clone(),
            t.rest_posture.clone(),
        )
            .into_pyobject(py)?;
        crate::pickling::reduce_class(py, "Task", None, args, None)
    }

    fn __repr__(&self) -> String {
        format!(
            "Task(robot='{}', constraint='{}', frame='{}', duration={})",
            self.inner.model.name(),
            self.inner.constraint.constraint().name(),
            self.inner.frame,
            self.inner.path.duration()
        )
    }
}

/// A `motion=` / `force=` keyword: a law's name, or a Python callable (returned apart, the
/// name then the default's, which the callable replaces in [`set_laws`]).
fn law_keyword<'py>(
    x: Option<&Bound<'py, PyAny>>,
    what: &str,
) -> PyResult<(String, Option<Bound<'py, PyAny>>)> {
    match x {
        None => Ok(("computed_torque".into(), None)),
        Some(v) if v.is_none() => Ok(("computed_torque".into(), None)),
        Some(v) if v.is_callable() => Ok(("computed_torque".into(), Some(v.clone()))),
        Some(v) => match v.extract::<String>() {
            Ok(name) => Ok((name, None)),
            Err(_) => Err(input_error(format!(
                "{what} must be a law's name or a callable law(ctx), not {}",
                crate::constraints::type_name(v)
            ))),
        },
    }
}

/// Python callables as the controller's motion and force laws.
fn set_laws(
    options: &mut ControllerOptions,
    motion: Option<Bound<'_, PyAny>>,
    force: Option<Bound<'_, PyAny>>,
) -> PyResult<()> {
    if let Some(m) = motion {
        options.laws.motion = Some(crate::control::motion_law_factory(&m)?);
    }
    if let Some(f) = force {
        options.laws.force = Some(crate::control::force_law_factory(&f));
    }
    Ok(())
}

fn controller_options(
    motion: &str,
    force: &str,
    kp: Option<f64>,
    kd: Option<f64>,
    partition_dt: Option<f64>,
    cone: &str,
) -> PyResult<ControllerOptions> {
    let d = ControllerOptions::default();
    let force = match force {
        "computed_torque" => ForceKind::ComputedTorque,
        "pi" => ForceKind::Pi(PiOptions::default()),
        other => {
            return Err(input_error(format!(
                "force is '{other}', expected 'computed_torque' or 'pi'"
            )));
        }
    };
    let cone = match cone {
        "report" => ConePolicy::Report,
        "project_exact" => ConePolicy::ProjectExact,
        "refuse" => ConePolicy::Refuse,
        other => {
            return Err(input_error(format!(
                "cone is '{other}', expected 'report', 'project_exact' or 'refuse'"
            )));
        }
    };
    Ok(ControllerOptions {
        motion: MotionKind::from_name(motion).map_err(sim_err)?,
        kp: kp.unwrap_or(d.kp),
        kd,
        partition_dt: partition_dt.unwrap_or(d.partition_dt),
        cone,
        force,
        ..d
    })
}

/// The PI law's keywords and the friction feedforward, on top of [`controller_options`].
fn force_options(
    options: &mut ControllerOptions,
    kf: Option<f64>,
    ki: Option<f64>,
    z_max: Option<f64>,
    contact_loss: Option<&Bound<'_, PyAny>>,
    friction_compensation: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let contact_loss = crate::control::contact_loss_option(contact_loss)?;
    match &mut options.force {
        ForceKind::Pi(pi) => {
            pi.kf = kf.unwrap_or(pi.kf);
            pi.ki = ki.unwrap_or(pi.ki);
            pi.z_max = z_max.unwrap_or(pi.z_max);
            pi.contact_loss = contact_loss;
            // the gains' checks, now rather than at the first step
            pi.law(1).map_err(sim_err)?;
        }
        ForceKind::ComputedTorque => {
            if kf.is_some() || ki.is_some() || z_max.is_some() || contact_loss.is_some() {
                return Err(input_error(
                    "kf, ki, z_max and contact_loss are options of force='pi', not of \
                     force='computed_torque'",
                ));
            }
        }
    }
    options.friction_compensation = crate::control::friction_option(friction_compensation)?;
    Ok(())
}

/// The motion integral and the motion observer, on top of [`controller_options`].
fn motion_options(
    options: &mut ControllerOptions,
    motion_ki: Option<f64>,
    motion_observer: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    options.motion_integral = match motion_ki {
        Some(k) => {
            let mi = hfmc_core::control::MotionIntegral::new(k);
            mi.validate().map_err(crate::errors::core_err)?;
            Some(mi)
        }
        None => None,
    };
    options.motion_observer = crate::control::observer_option(motion_observer)?;
    Ok(())
}

/// The joint reference of a task: `eval(t) -> (q_d, q̇_d, q̈_d)`, `sigma_min() -> (t, σ)`.
#[pyclass(name = "JointReference", module = "hfmc")]
pub struct PyJointReference {
    inner: std::sync::Mutex<TaskReference>,
    n: usize,
}

type Triple<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

#[pymethods]
impl PyJointReference {
    /// `(q_d, q̇_d, q̈_d)` at `t`, each (n,).
    fn eval<'py>(&self, py: Python<'py>, t: &Bound<'py, PyAny>) -> PyResult<Triple<'py>> {
        let t = finite_float(t, "t")?;
        let mut r = self
            .inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (q, qd, qdd) = r.eval(t, self.n).map_err(sim_err)?;
        Ok((
            vector_out(py, &q),
            vector_out(py, &qd),
            vector_out(py, &qdd),
        ))
    }

    /// `(t, σ_min(J))` where the Jacobian's smallest singular value is smallest along the
    /// reference (on its grid).
    fn sigma_min(&self) -> PyResult<(f64, f64)> {
        let r = self
            .inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        r.sigma_min()
            .ok_or_else(|| input_error("this reference does not report σ_min"))
    }
}

/// Simulates the task: `controller=None` is `task.controller()` with its defaults; a
/// `HybridController` returned by `task.controller(...)` is rebuilt from the same options
/// (the same controller, from its state at t = 0), a dict gives `task.controller()`'s
/// keywords. `plant=None` is the exact model (the paper's); an `hfmc.Plant` changes the
/// plant. `control_rate` (Hz; `None`: continuous, the paper's) samples the controller with
/// zero-order hold, its torque applied `delay` samples later. `None` keywords take Rust's
/// defaults (integrator "adams", rtol = atol = 1e-6, gamma 5, t_end the path's duration,
/// output_dt 1e-3). An exception raised by the plant's disturbance propagates unchanged.
#[pyfunction]
#[pyo3(signature = (task, controller=None, integrator=None, rtol=None, atol=None, gamma=None, t_end=None, output_dt=None, plant=None, control_rate=None, delay=0))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    task: &Bound<'_, PyTask>,
    controller: Option<&Bound<'_, PyAny>>,
    integrator: Option<&str>,
    rtol: Option<f64>,
    atol: Option<f64>,
    gamma: Option<f64>,
    t_end: Option<f64>,
    output_dt: Option<f64>,
    plant: Option<&Bound<'_, PyAny>>,
    control_rate: Option<f64>,
    delay: usize,
) -> PyResult<PySimResult> {
    let (mut options, plant_errors) = simulate_options(
        controller,
        integrator,
        rtol,
        atol,
        gamma,
        t_end,
        output_dt,
        plant,
        control_rate,
        delay,
    )?;
    let (calls_python, task) = (task.get().calls_python, &task.get().inner);
    if calls_python {
        // recording threads would only take turns at the GIL (4× slower, measured)
        options.record_threads = 1;
    }
    if let Some(slot) = &plant_errors
        && let Ok(mut s) = slot.lock()
    {
        *s = None;
    }
    let r = py.detach(|| hfmc_sim::simulate(task, &options));
    if r.is_err()
        && let Some(slot) = &plant_errors
        && let Some(err) = slot.lock().ok().and_then(|mut s| s.take())
    {
        return Err(err);
    }
    r.map(PySimResult::from).map_err(run_failure_err)
}

/// The options of `hfmc.simulate`'s keywords (`hfmc.run_batch` reads them too), and the
/// plant's slot for the exception of a Python callback.
#[allow(clippy::too_many_arguments)]
fn simulate_options(
    controller: Option<&Bound<'_, PyAny>>,
    integrator: Option<&str>,
    rtol: Option<f64>,
    atol: Option<f64>,
    gamma: Option<f64>,
    t_end: Option<f64>,
    output_dt: Option<f64>,
    plant: Option<&Bound<'_, PyAny>>,
    control_rate: Option<f64>,
    delay: usize,
) -> PyResult<(SimOptions, Option<crate::plant::ErrorSlot>)> {
    let (plant, plant_errors) = match plant {
        Some(p) if !p.is_none() => match p.cast::<PyPlant>() {
            Ok(p) => {
                let p = p.get();
                (Some(p.inner.clone()), Some(p.errors.clone()))
            }
            Err(_) => return Err(input_error("plant: pass None or an hfmc.Plant")),
        },
        _ => (None, None),
    };
    let d = SimOptions::default();
    let controller = match controller {
        None => d.controller.clone(),
        Some(c) if c.is_none() => d.controller.clone(),
        Some(c) => match c.cast::<PyDict>() {
            Ok(kw) => {
                let get = |k: &str| -> PyResult<Option<Bound<'_, PyAny>>> { kw.get_item(k) };
                let s = |k: &str, dflt: &str| -> PyResult<String> {
                    Ok(match get(k)? {
                        Some(v) => v.extract()?,
                        None => dflt.to_string(),
                    })
                };
                let f = |k: &str| -> PyResult<Option<f64>> {
                    match get(k)? {
                        Some(v) if !v.is_none() => Ok(Some(finite_float(&v, k)?)),
                        _ => Ok(None),
                    }
                };
                for key in kw.keys() {
                    let key: String = key.extract()?;
                    if ![
                        "motion",
                        "force",
                        "kp",
                        "kd",
                        "partition_dt",
                        "cone",
                        "kf",
                        "ki",
                        "z_max",
                        "contact_loss",
                        "friction_compensation",
                        "motion_ki",
                        "motion_observer",
                    ]
                    .contains(&key.as_str())
                    {
                        return Err(input_error(format!(
                            "controller options: unknown key '{key}'"
                        )));
                    }
                }
                let (motion, motion_law) = law_keyword(get("motion")?.as_ref(), "motion")?;
                let (force, force_law) = law_keyword(get("force")?.as_ref(), "force")?;
                let mut o = controller_options(
                    &motion,
                    &force,
                    f("kp")?,
                    f("kd")?,
                    f("partition_dt")?,
                    &s("cone", "report")?,
                )?;
                set_laws(&mut o, motion_law, force_law)?;
                force_options(
                    &mut o,
                    f("kf")?,
                    f("ki")?,
                    f("z_max")?,
                    get("contact_loss")?.as_ref(),
                    get("friction_compensation")?.as_ref(),
                )?;
                motion_options(&mut o, f("motion_ki")?, get("motion_observer")?.as_ref())?;
                o
            }
            Err(_) => match c.cast::<PyHybridController>() {
                Ok(h) => match &h.borrow().task_options {
                    Some(o) => o.clone(),
                    None => {
                        return Err(input_error(
                            "controller: this HybridController was not made by \
                             task.controller(); pass task.controller(...), a dict of its \
                             keywords, or None",
                        ));
                    }
                },
                Err(_) => {
                    return Err(input_error(
                        "controller: pass None (task.controller() with its defaults), the \
                         HybridController returned by task.controller(...), or a dict of \
                         task.controller()'s keywords",
                    ));
                }
            },
        },
    };
    let options = SimOptions {
        controller,
        integrator: match integrator {
            Some(s) => IntegratorKind::from_name(s).map_err(sim_err)?,
            None => d.integrator,
        },
        rtol: rtol.unwrap_or(d.rtol),
        atol: atol.unwrap_or(d.atol),
        gamma: gamma.unwrap_or(d.gamma),
        t_end,
        output_dt: output_dt.unwrap_or(d.output_dt),
        plant,
        control_rate,
        delay,
        ..d
    };
    Ok((options, plant_errors))
}

/// A task of `hfmc.run_batch`: a `Task` (simulated with `hfmc.simulate`'s defaults) or a
/// pair `(task, options)`, `options` a dict of `hfmc.simulate`'s keywords.
pub(crate) fn batch_task(item: &Bound<'_, PyAny>) -> PyResult<Option<(Task, SimOptions)>> {
    if let Ok(task) = item.cast::<PyTask>() {
        return Ok(Some((
            task.get().inner.clone(),
            simulate_options(None, None, None, None, None, None, None, None, None, 0)?.0,
        )));
    }
    let Ok(pair) = item.cast::<PyTuple>() else {
        return Ok(None);
    };
    if pair.len() != 2 {
        return Ok(None);
    }
    let Ok(task) = pair.get_item(0)?.cast_into::<PyTask>() else {
        return Ok(None);
    };
    let kw = pair.get_item(1)?;
    let kw = kw.cast::<PyDict>().map_err(|_| {
        input_error("a (task, options) pair needs a dict of hfmc.simulate's keywords")
    })?;
    const KEYS: [&str; 10] = [
        "controller",
        "integrator",
        "rtol",
        "atol",
        "gamma",
        "t_end",
        "output_dt",
        "plant",
        "control_rate",
        "delay",
    ];
    for key in kw.keys() {
        let key: String = key.extract()?;
        if !KEYS.contains(&key.as_str()) {
            return Err(input_error(format!(
                "'{key}' is not a keyword of hfmc.simulate (expected one of {})",
                KEYS.join(", ")
            )));
        }
    }
    let get = |k: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        Ok(kw.get_item(k)?.filter(|v| !v.is_none()))
    };
    let f = |k: &str| -> PyResult<Option<f64>> { get(k)?.map(|v| finite_float(&v, k)).transpose() };
    let integrator: Option<String> = get("integrator")?.map(|v| v.extract()).transpose()?;
    let options = simulate_options(
        get("controller")?.as_ref(),
        integrator.as_deref(),
        f("rtol")?,
        f("atol")?,
        f("gamma")?,
        f("t_end")?,
        f("output_dt")?,
        get("plant")?.as_ref(),
        f("control_rate")?,
        get("delay")?
            .map(|v| v.extract::<usize>())
            .transpose()?
            .unwrap_or(0),
    )?
    .0;
    Ok(Some((task.get().inner.clone(), options)))
}

/// The defaults Rust fills in for `None` keywords (so tests and stubs can check them).
#[pyfunction]
pub fn task_defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let w = WaypointOptions::default();
    let c = ControllerOptions::default();
    let s = SimOptions::default();
    d.set_item("speed", w.speed)?;
    d.set_item("spin_rate", w.spin_rate)?;
    d.set_item("heading", vector_out(py, w.heading.as_slice()))?;
    d.set_item("time_law", w.time_law.name())?;
    d.set_item("dwell", w.dwell)?;
    d.set_item("kp", c.kp)?;
    d.set_item("kd", c.kd())?;
    d.set_item("partition_dt", c.partition_dt)?;
    let pi = PiOptions::default();
    d.set_item("kf", pi.kf)?;
    d.set_item("ki", pi.ki)?;
    d.set_item("z_max", pi.z_max)?;
    d.set_item("integrator", s.integrator.name())?;
    d.set_item("rtol", s.rtol)?;
    d.set_item("atol", s.atol)?;
    d.set_item("gamma", s.gamma)?;
    d.set_item("output_dt", s.output_dt)?;
    d.set_item(
        "sliding_velocity_scale",
        hfmc_sim::plant::DEFAULT_SLIDING_SCALE,
    )?;
    Ok(d)
}
