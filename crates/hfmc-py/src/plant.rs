//! `hfmc.Plant` (`docs/tasks.md`, "Plant"): the options of [`hfmc_sim::plant::Plant`]
//! for `hfmc.simulate(task, plant=…)`. A Python `disturbance` callable `fn(t) -> (6,)` is
//! called from the simulation (with the GIL); an exception it raises is kept and raised
//! again, unchanged, by `hfmc.simulate`.

use std::sync::{Arc, Mutex};

use hfmc_sim::plant::{ContactModel, FtSensorOptions, Plant};
use nalgebra::Vector6;
use pyo3::prelude::*;

use crate::conversions::{finite_float, float_array, vector6};
use crate::errors::{input_error, sim_err};
use crate::robot::PyRobot;

/// The exception a disturbance callable raised during the last run, if any.
pub(crate) type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// A plant that differs from the controller's ideal. `robot`: another `hfmc.Robot` (a model
/// error; `None`: the task's). `contact`: `"bilateral"` (the paper's) or `"unilateral"`
/// (λ_n ≥ 0: lift-off and re-contact, with Newton's `restitution`). `friction`: Coulomb μ at
/// the contact (regularised below 1e-3 m/s of sliding), `viscous_friction` (N per m/s),
/// `sliding_velocity_scale` v_s (m/s; `None`: the default);
/// `joint_friction`: the URDF's `<dynamics damping friction>`; `torque_limits`: the URDF's
/// effort limits saturate τ. The F/T sensor at the tool: `ft_noise` σ (a float for every
/// component, or (6,)), `ft_bias` (6,), `ft_cutoff_hz` (first-order low-pass), `seed`.
/// `disturbance`: `fn(t) -> (6,)`, an external wrench (force, moment) on the tool frame.
#[pyclass(name = "Plant", module = "hfmc", frozen)]
pub struct PyPlant {
    pub(crate) inner: Plant,
    pub(crate) errors: ErrorSlot,
    contact: String,
    /// The `disturbance` callable as given, for pickling.
    disturbance_object: Option<Py<PyAny>>,
}

fn six(x: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector6<f64>> {
    if let Ok(v) = finite_float(x, name) {
        return Ok(Vector6::repeat(v));
    }
    let (shape, _) = float_array(x, name)?;
    if shape != [6] {
        return Err(input_error(format!("{name}: pass a float or a (6,) array")));
    }
    vector6(x, name)
}

#[pymethods]
impl PyPlant {
    #[new]
    #[pyo3(signature = (robot=None, contact="bilateral", restitution=0.0, friction=0.0, viscous_friction=0.0, sliding_velocity_scale=None, joint_friction=false, torque_limits=false, ft_noise=None, ft_bias=None, ft_cutoff_hz=None, seed=0, disturbance=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: Option<PyRef<'_, PyRobot>>,
        contact: &str,
        restitution: f64,
        friction: f64,
        viscous_friction: f64,
        sliding_velocity_scale: Option<f64>,
        joint_friction: bool,
        torque_limits: bool,
        ft_noise: Option<&Bound<'_, PyAny>>,
        ft_bias: Option<&Bound<'_, PyAny>>,
        ft_cutoff_hz: Option<f64>,
        seed: u64,
        disturbance: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let errors: ErrorSlot = Arc::new(Mutex::new(None));
        let disturbance_object = disturbance
            .as_ref()
            .filter(|f| !f.is_none())
            .map(|f| f.clone().unbind());
        let noise = match ft_noise {
            Some(x) if !x.is_none() => six(x, "ft_noise")?,
            _ => Vector6::zeros(),
        };
        let bias = match ft_bias {
            Some(x) if !x.is_none() => vector6(x, "ft_bias")?,
            _ => Vector6::zeros(),
        };
        let disturbance = match disturbance {
            Some(f) if !f.is_none() => {
                if !f.is_callable() {
                    return Err(input_error("disturbance: pass a callable fn(t) -> (6,)"));
                }
                let f: Py<PyAny> = f.unbind();
                let slot = errors.clone();
                let g = move |t: f64| -> hfmc_sim::Result<Vector6<f64>> {
                    Python::attach(|py| {
                        let r = f
                            .bind(py)
                            .call1((t,))
                            .and_then(|v| vector6(&v, "disturbance(t)"));
                        r.map_err(|e| {
                            let text = format!("the disturbance raised {e}");
                            if let Ok(mut s) = slot.lock() {
                                s.get_or_insert(e);
                            }
                            hfmc_sim::Error::Core(hfmc_core::Error::Law {
                                law: "disturbance".into(),
                                reason: text,
                            })
                        })
                    })
                };
                Some(Arc::new(g) as Arc<hfmc_sim::plant::DisturbanceFn>)
            }
            _ => None,
        };
        let inner = Plant {
            robot: robot.map(|r| r.model().clone()),
            contact: ContactModel::from_name(contact).map_err(sim_err)?,
            restitution,
            friction,
            viscous_friction,
            sliding_velocity_scale: sliding_velocity_scale
                .unwrap_or(hfmc_sim::plant::DEFAULT_SLIDING_SCALE),
            joint_friction,
            torque_limits,
            sensor: FtSensorOptions {
                bias,
                noise_std: noise,
                cutoff_hz: ft_cutoff_hz,
                seed,
            },
            disturbance,
        };
        // the checks that need no task (the robot's are made by simulate)
        inner.check_options().map_err(sim_err)?;
        Ok(Self {
            inner,
            errors,
            contact: contact.to_string(),
            disturbance_object,
        })
    }

    /// `"bilateral"` or `"unilateral"`.
    #[getter]
    fn contact(&self) -> &str {
        &self.contact
    }

    /// Newton's restitution coefficient.
    #[getter]
    fn restitution(&self) -> f64 {
        self.inner.restitution
    }

    /// Coulomb μ at the contact.
    #[getter]
    fn friction(&self) -> f64 {
        self.inner.friction
    }

    /// Viscous coefficient at the contact (N per m/s).
    #[getter]
    fn viscous_friction(&self) -> f64 {
        self.inner.viscous_friction
    }

    /// The regularisation's sliding-velocity scale (m/s).
    #[getter]
    fn sliding_velocity_scale(&self) -> f64 {
        self.inner.sliding_velocity_scale
    }

    /// Pickle support: `Plant(...)` with every option as read (the robot pickled as its
    /// model, a disturbance `fn(t)` as Python pickles it).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let p = &self.inner;
        let robot = match &p.robot {
            Some(m) => Some(Py::new(py, PyRobot::new(m.clone()))?),
            None => None,
        };
        let six = |v: &Vector6<f64>| v.iter().copied().collect::<Vec<f64>>();
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("robot", robot)?;
        kwargs.set_item("contact", &self.contact)?;
        kwargs.set_item("restitution", p.restitution)?;
        kwargs.set_item("friction", p.friction)?;
        kwargs.set_item("viscous_friction", p.viscous_friction)?;
        kwargs.set_item("sliding_velocity_scale", p.sliding_velocity_scale)?;
        kwargs.set_item("joint_friction", p.joint_friction)?;
        kwargs.set_item("torque_limits", p.torque_limits)?;
        kwargs.set_item("ft_noise", six(&p.sensor.noise_std))?;
        kwargs.set_item("ft_bias", six(&p.sensor.bias))?;
        kwargs.set_item("ft_cutoff_hz", p.sensor.cutoff_hz)?;
        kwargs.set_item("seed", p.sensor.seed)?;
        kwargs.set_item(
            "disturbance",
            self.disturbance_object.as_ref().map(|d| d.clone_ref(py)),
        )?;
        let args = pyo3::types::PyTuple::empty(py);
        crate::pickling::reduce_class(py, "Plant", None, args, Some(kwargs))
    }

    fn __repr__(&self) -> String {
        format!(
            "Plant(contact='{}', restitution={}, friction={}, viscous_friction={}, \
             joint_friction={}, torque_limits={}, model_error={}, disturbance={})",
            self.contact,
            self.inner.restitution,
            self.inner.friction,
            self.inner.viscous_friction,
            if self.inner.joint_friction {
                "True"
            } else {
                "False"
            },
            if self.inner.torque_limits {
                "True"
            } else {
                "False"
            },
            if self.inner.robot.is_some() {
                "True"
            } else {
                "False"
            },
            if self.inner.disturbance.is_some() {
                "True"
            } else {
                "False"
            },
        )
    }
}
