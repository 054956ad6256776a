//! `hfmc.Robot`: a [`Model`] with its [`Data`] workspace.

use std::path::PathBuf;

use hfmc_core::algorithms;
use hfmc_core::spatial::Inertia;
use hfmc_core::urdf::{self, InertiaCheck, MimicPolicy, UrdfOptions};
use hfmc_core::{Data, FrameId, Model};
use nalgebra::Matrix3;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::conversions::{finite_float, matrix, matrix_out, vector, vector_out, vector3};
use crate::errors::{core_err, input_error, warn_model};

/// A robot manipulator: its kinematic tree and the workspace of the dynamics algorithms.
///
/// Build one with `Robot.from_urdf(path)`, `Robot.from_urdf_string(xml)` or
/// `Robot.paper_arm()`. Every method takes array-likes (converted as
/// `numpy.asarray(x, dtype=float64)`) and returns new float64 arrays; a wrong shape, NaN or
/// infinity raises `hfmc.InputError`.
#[pyclass(name = "Robot", module = "hfmc")]
pub struct PyRobot {
    model: Model,
    data: Data,
}

impl PyRobot {
    /// Wraps a model, allocating its workspace.
    pub fn new(model: Model) -> Self {
        let data = Data::new(&model);
        Self { model, data }
    }

    /// The wrapped model.
    #[allow(dead_code)]
    pub fn model(&self) -> &Model {
        &self.model
    }

    fn frame(&self, frame: &str) -> PyResult<FrameId> {
        self.model.frame_id(frame).map_err(core_err)
    }

    fn q(&self, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(q, "q", self.model.dof())
    }

    fn v(&self, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(v, "v", self.model.dof())
    }
}

/// URDF loading options from the Python arguments.
fn urdf_options(
    gravity: Option<&Bound<'_, PyAny>>,
    mimic: &str,
    lock_joints: Option<&Bound<'_, PyAny>>,
    inertia: &str,
) -> PyResult<UrdfOptions> {
    let mut options = UrdfOptions::default();
    if let Some(g) = gravity {
        options.gravity = vector3(g, "gravity")?;
    }
    options.mimic = match mimic {
        "independent" => MimicPolicy::Independent,
        "error" => MimicPolicy::Error,
        other => {
            return Err(input_error(format!(
                "mimic is '{other}', expected 'independent' or 'error'"
            )));
        }
    };
    if let Some(locks) = lock_joints {
        options.lock_joints = lock_joint_list(locks)?;
    }
    options.inertia = match inertia {
        "warn" => InertiaCheck::Warn,
        "strict" => InertiaCheck::Strict,
        other => {
            return Err(input_error(format!(
                "inertia is '{other}', expected 'warn' or 'strict'"
            )));
        }
    };
    Ok(options)
}

/// The robot of a loaded model, after issuing its warnings as `hfmc.ModelWarning`s.
fn loaded(py: Python<'_>, model: Model) -> PyResult<PyRobot> {
    warn_model(py, model.warnings())?;
    Ok(PyRobot::new(model))
}

/// `{joint name: position}` (any mapping, or an iterable of `(name, position)` pairs).
fn lock_joint_list(locks: &Bound<'_, PyAny>) -> PyResult<Vec<(String, f64)>> {
    let pairs = if locks.hasattr("items")? {
        locks.call_method0("items")?
    } else {
        locks.clone()
    };
    let mut out = Vec::new();
    for item in pairs
        .try_iter()
        .map_err(|_| input_error("lock_joints must be a mapping {joint name: position}"))?
    {
        let (name, position): (String, Bound<'_, PyAny>) = item?
            .extract()
            .map_err(|_| input_error("lock_joints must be a mapping {joint name: position}"))?;
        let position = finite_float(&position, &format!("lock_joints['{name}']"))?;
        out.push((name, position));
    }
    Ok(out)
}

#[pymethods]
impl PyRobot {
    /// Loads a robot from a URDF file.
    ///
    /// `gravity` is in the root link's frame; `mimic` is "independent" (each mimic joint
    /// keeps its own coordinate, as Pinocchio does) or "error" (refuse mimic joints);
    /// `lock_joints` maps joint names to the positions at which they are made fixed;
    /// `inertia` is "warn" (an inertia that is positive semidefinite but breaks the triangle
    /// inequality is loaded as written, with an `hfmc.ModelWarning` naming the link, also
    /// listed in `model_warnings`) or "strict" (refuse it: `ModelError`). A document beyond
    /// the loader's size limits (32 MiB, nesting depth 64, 10⁶ elements, 256 attributes on
    /// an element, 1000 degrees of freedom) is a `ModelError` naming the limit.
    #[staticmethod]
    #[pyo3(
        signature = (path, gravity = None, mimic = "independent", lock_joints = None, inertia = "warn"),
        text_signature = "(path, gravity=(0.0, 0.0, -9.81), mimic='independent', lock_joints=None, inertia='warn')"
    )]
    fn from_urdf(
        py: Python<'_>,
        path: PathBuf,
        gravity: Option<&Bound<'_, PyAny>>,
        mimic: &str,
        lock_joints: Option<&Bound<'_, PyAny>>,
        inertia: &str,
    ) -> PyResult<Self> {
        let options = urdf_options(gravity, mimic, lock_joints, inertia)?;
        let model = py
            .detach(|| urdf::from_urdf_file(&path, &options))
            .map_err(core_err)?;
        loaded(py, model)
    }

    /// Loads a robot from URDF text; the options are those of `from_urdf`.
    #[staticmethod]
    #[pyo3(
        signature = (xml, gravity = None, mimic = "independent", lock_joints = None, inertia = "warn"),
        text_signature = "(xml, gravity=(0.0, 0.0, -9.81), mimic='independent', lock_joints=None, inertia='warn')"
    )]
    fn from_urdf_string(
        py: Python<'_>,
        xml: &str,
        gravity: Option<&Bound<'_, PyAny>>,
        mimic: &str,
        lock_joints: Option<&Bound<'_, PyAny>>,
        inertia: &str,
    ) -> PyResult<Self> {
        let options = urdf_options(gravity, mimic, lock_joints, inertia)?;
        let model = py
            .detach(|| urdf::from_urdf_str(xml, &options))
            .map_err(core_err)?;
        loaded(py, model)
    }

    /// The six-joint arm of the paper (end-effector frame "ee").
    #[staticmethod]
    fn paper_arm() -> Self {
        Self::new(hfmc_core::robots::paper_arm())
    }

    /// A new robot with a rigid tool mounted on the frame `parent` (the flange, say), merged
    /// as the URDF loader merges a link on a fixed joint: the body carrying `parent` gains
    /// the tool's inertia and the frame list gains `name` (last).
    ///
    /// `offset` (4, 4) is the transform parent ← tool frame; `mass` [kg]; `com` (3,) the
    /// centre of mass in the tool frame; `inertia` (3, 3) the rotational inertia about the
    /// centre of mass in tool-frame axes [kg·m²]. This robot is left as it is. A tool on a
    /// frame that no joint moves (on the fixed base) adds the frame and changes no dynamics
    /// (the base carries it). A wrong shape, NaN or infinity, or an `offset` that is not a
    /// rigid transform raises `hfmc.InputError`, as do an unknown `parent`; a `name` that is
    /// already a frame, a negative mass or an inertia that is not physical (not symmetric,
    /// not positive semidefinite, principal moments breaking the triangle inequality)
    /// raises `hfmc.ModelError`.
    #[pyo3(signature = (parent, name, offset, mass, com, inertia))]
    fn with_tool(
        &self,
        parent: &str,
        name: &str,
        offset: &Bound<'_, PyAny>,
        mass: &Bound<'_, PyAny>,
        com: &Bound<'_, PyAny>,
        inertia: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let offset = crate::conversions::pose(offset, "offset")?;
        let mass = finite_float(mass, "mass")?;
        let com = vector3(com, "com")?;
        let i = matrix(inertia, "inertia", 3, 3)?;
        let tool = Inertia::new(mass, com, Matrix3::from_fn(|r, c| i[(r, c)]));
        let model = self
            .model
            .with_tool(parent, name, &offset, &tool)
            .map_err(core_err)?;
        Ok(Self::new(model))
    }

    /// Robot name (the URDF's `<robot name=...>`).
    #[getter]
    fn name(&self) -> &str {
        self.model.name()
    }

    /// Number of joint coordinates n (a continuous joint has one angle).
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// Joint names, in coordinate order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joint_names()
    }

    /// Frame names: every URDF link, fixed-joint children included.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frame_names()
    }

    /// Gravity in the world frame, (3,).
    #[getter]
    fn gravity_vector<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.model.gravity().as_slice())
    }

    /// The mimic couplings `q[joint] = multiplier * q[mimicked] + offset` that the model
    /// does not enforce: a list of dicts with keys joint, mimicked, multiplier, offset.
    #[getter]
    fn ignored_mimics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for m in self.model.ignored_mimics() {
            let d = PyDict::new(py);
            d.set_item("joint", &m.joint)?;
            d.set_item("mimicked", &m.mimicked)?;
            d.set_item("multiplier", m.multiplier)?;
            d.set_item("offset", m.offset)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// What the robot was loaded with although it is suspect, one sentence per item naming
    /// the link and why (each was also issued as an `hfmc.ModelWarning`); `[]` for a clean
    /// description.
    #[getter]
    fn model_warnings(&self) -> Vec<String> {
        self.model.warnings().to_vec()
    }

    /// The joints in coordinate order, each with the body it moves: what an exporter to
    /// another engine (`hfmc.mujoco`) needs. A list of dicts with keys
    ///
    /// - `name` (str), `body` (str: the URDF child link the joint moves);
    /// - `parent` (int or None): index of the parent body (its joint), None for the fixed
    ///   base; parents come before their children;
    /// - `type` ("revolute" | "continuous" | "prismatic");
    /// - `placement` (4, 4): parent body frame ← joint frame at q = 0 (the body frame is the
    ///   joint frame);
    /// - `axis` (3,): unit axis in the joint frame;
    /// - `limits`: None, or a dict with `lower`, `upper`, `effort`, `velocity`;
    /// - `mass` [kg], `com` (3,) in the joint frame, `inertia` (3, 3) about the centre of
    ///   mass in joint-frame axes [kg·m²]: the body's inertia with the links on fixed joints
    ///   below it (and a tool of `with_tool`) merged in;
    /// - `damping`, `friction`: the URDF `<dynamics>` coefficients (0 when absent), which
    ///   the model's own dynamics ignore.
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (j, dynamics) in self.model.joints().iter().zip(self.model.joint_dynamics()) {
            let d = PyDict::new(py);
            d.set_item("name", &j.name)?;
            d.set_item("body", &j.body_name)?;
            d.set_item("parent", j.parent)?;
            d.set_item("type", j.kind.urdf_name())?;
            d.set_item(
                "placement",
                matrix_out(py, &j.parent_from_joint.to_homogeneous()),
            )?;
            d.set_item("axis", vector_out(py, j.axis.as_slice()))?;
            match &j.limits {
                Some(l) => {
                    let ld = PyDict::new(py);
                    ld.set_item("lower", l.lower)?;
                    ld.set_item("upper", l.upper)?;
                    ld.set_item("effort", l.effort)?;
                    ld.set_item("velocity", l.velocity)?;
                    d.set_item("limits", ld)?;
                }
                None => d.set_item("limits", py.None())?,
            }
            d.set_item("mass", j.inertia.mass)?;
            d.set_item("com", vector_out(py, j.inertia.com.as_slice()))?;
            d.set_item("inertia", matrix_out(py, &j.inertia.inertia))?;
            d.set_item("damping", dynamics.damping)?;
            d.set_item("friction", dynamics.friction)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The frames, in the order of `frame_names`: a list of dicts with keys `name` (str),
    /// `body` (int or None: the index of the body (joint) carrying it, None for the fixed
    /// base) and `placement` (4, 4): body frame ← frame (world ← frame on the base).
    #[getter]
    fn frames<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for f in self.model.frames() {
            let d = PyDict::new(py);
            d.set_item("name", &f.name)?;
            d.set_item("body", f.body)?;
            d.set_item(
                "placement",
                matrix_out(py, &f.body_from_frame.to_homogeneous()),
            )?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Inverse dynamics `M(q) a + C(q, v) v + N(q)`, (n,).
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let a = vector(a, "a", self.model.dof())?;
        let tau = algorithms::rnea(&self.model, &mut self.data, &q, &v, &a).map_err(core_err)?;
        Ok(vector_out(py, tau.as_slice()))
    }

    /// Mass matrix `M(q)`, (n, n).
    fn mass_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let m = algorithms::mass_matrix(&self.model, &mut self.data, &q).map_err(core_err)?;
        Ok(matrix_out(py, m))
    }

    /// Coriolis matrix `C(q, v)`, (n, n): `C v` is the Coriolis vector, `Ṁ − 2C` is skew.
    fn coriolis_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let c =
            algorithms::coriolis_matrix(&self.model, &mut self.data, &q, &v).map_err(core_err)?;
        Ok(matrix_out(py, c))
    }

    /// Gravity torques `N(q)`, (n,).
    fn gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q)?;
        let g = algorithms::gravity(&self.model, &mut self.data, &q).map_err(core_err)?;
        Ok(vector_out(py, g.as_slice()))
    }

    /// Nonlinear effects `C(q, v) v + N(q)`, (n,).
    fn nonlinear_effects<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let nle =
            algorithms::nonlinear_effects(&self.model, &mut self.data, &q, &v).map_err(core_err)?;
        Ok(vector_out(py, nle.as_slice()))
    }

    /// Forward dynamics `M⁻¹ (τ − C v − N)`, (n,).
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let tau = vector(tau, "tau", self.model.dof())?;
        let qdd = algorithms::forward_dynamics(&self.model, &mut self.data, &q, &v, &tau)
            .map_err(core_err)?;
        Ok(vector_out(py, qdd.as_slice()))
    }

    /// Pose of `frame`, (4, 4): the homogeneous transform world ← frame.
    fn frame_pose<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let id = self.frame(frame)?;
        let pose = algorithms::frame_pose(&self.model, &mut self.data, &q, id).map_err(core_err)?;
        Ok(matrix_out(py, &pose.to_homogeneous()))
    }

    /// Jacobian of `frame`, (6, n): its twist `V = (v, ω) = J q̇` in its own coordinates.
    fn frame_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let id = self.frame(frame)?;
        let j =
            algorithms::frame_jacobian(&self.model, &mut self.data, &q, id).map_err(core_err)?;
        Ok(matrix_out(py, j))
    }

    /// `(d/dt J(q)) q̇` of `frame`, (6,), in its own coordinates.
    fn frame_jdot_qdot<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let id = self.frame(frame)?;
        let a = algorithms::frame_jdot_qdot(&self.model, &mut self.data, &q, &v, id)
            .map_err(core_err)?;
        Ok(vector_out(py, a.as_slice()))
    }

    /// Twist `V = (v, ω)` of `frame` at `(q, v)`, (6,), in its own coordinates.
    fn frame_velocity<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.q(q)?, self.v(v)?);
        let id = self.frame(frame)?;
        let twist = algorithms::frame_velocity(&self.model, &mut self.data, &q, &v, id)
            .map_err(core_err)?;
        Ok(vector_out(py, twist.to_vector().as_slice()))
    }

    /// A copy with link masses, centres of mass and rotational inertias changed by relative
    /// amounts (model error for a plant), every inertia kept physical (Rust
    /// `hfmc_core::perturb`: the principal second moments of the mass distribution are
    /// scaled, so the triangle inequality holds by construction).
    ///
    /// `mass`, `com`, `inertia`: one float for every body or one per body (n values, joint
    /// order); `0.2` is +20 %. Without `seed` they are the amounts themselves: mass
    /// `m(1 + δ)`, each centre-of-mass coordinate `c(1 + δ)`, the rotational inertia
    /// `I(1 + δ)`. With an integer `seed` they are half-widths and each body's mass, its
    /// three centre-of-mass coordinates and its three principal second moments are drawn
    /// uniformly from `[−a, a]` (the same seed gives the same robot, bit for bit). `links`:
    /// the bodies to perturb, by link or joint name (None: all); the others keep their
    /// inertia bit for bit. A mass or inertia amount at or below −100 % (a half-width ≥ 1),
    /// a non-finite amount, a wrong count or an unknown name raises `hfmc.InputError`.
    #[pyo3(signature = (mass = None, com = None, inertia = None, seed = None, links = None))]
    fn perturbed(
        &self,
        mass: Option<&Bound<'_, PyAny>>,
        com: Option<&Bound<'_, PyAny>>,
        inertia: Option<&Bound<'_, PyAny>>,
        seed: Option<u64>,
        links: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let model = crate::perturbing::perturbed(&self.model, mass, com, inertia, seed, links)?;
        Ok(Self::new(model))
    }

    /// Pickle support: the robot's model itself (every joint, body inertia, frame and the
    /// loader's warnings), rebuilt bit for bit (see `crates/hfmc-py/src/pickling.rs`).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let state = crate::pickling::model_state(py, &self.model)?;
        let args = pyo3::types::PyTuple::new(py, [state])?;
        crate::pickling::reduce_class(py, "Robot", Some("_from_state"), args, None)
    }

    /// The robot of a pickle state (`__reduce__`); not for direct use.
    #[staticmethod]
    fn _from_state(state: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self::new(crate::pickling::model_from_state(state)?))
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot(name='{}', dof={}, frames={})",
            self.model.name(),
            self.model.dof(),
            self.model.frames().len()
        )
    }
}
