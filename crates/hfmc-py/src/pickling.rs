//! Pickle support (pyo3 classes have none of their own): the `__reduce__` pieces shared by
//! `Robot`, the constraints, `Path`, `Task`, `ConstrainedRobot` and `SimResult`.
//!
//! Every object pickles as a call of `hfmc._pickle._rebuild(owner, name, args, kwargs)`
//! (`owner` a class or a module's name, `name` a constructor or `None` for the class
//! itself), so that an unpickling process needs nothing but `hfmc` installed:
//! - a **model** (of a `Robot` or a `SimResult`) pickles as its own contents — every joint
//!   placement, axis, body inertia and limit, every frame, gravity, the mimic couplings and
//!   the loader's warnings — rebuilt through `ModelBuilder`. That captures whatever made the
//!   model (URDF text and options, `lock_joints`, `with_tool`, `perturbed`) exactly, whatever
//!   built it; `__reduce__` rebuilds it once and refuses (`hfmc.HfmcError`) a model that
//!   would not come back equal field for field, so a pickle never silently differs;
//! - constraints, paths and tasks pickle as the constructor call that made them, with the
//!   arguments as the constructor read them (floats as given: a plane's normal before it is
//!   normalised), so the rebuilt object is computed by the same code from the same numbers;
//! - a `SimResult` pickles as its arrays, as little-endian f64 bytes.
//!
//! Python callables inside (a custom path's `fn`, a wrench `fn(t)`, a Python surface)
//! pickle as Python pickles them: module-level functions by reference with `pickle`,
//! lambdas and closures with `cloudpickle` (what Dask and Ray use).

use std::path::PathBuf;

use hfmc_core::model::{
    InertiaCheck, Joint, JointDynamics, JointKind, JointLimits, MimicCoupling, ModelBuilder,
};
use hfmc_core::spatial::{Inertia, Se3};
use hfmc_core::{Model, Visual, VisualGeometry};
use hfmc_sim::log::scene::RunScene;
use hfmc_sim::paths::Surface;
use hfmc_sim::plant::{ConeCheck, EventKind, PlantEvent};
use nalgebra::{Matrix3, Vector3};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};

use crate::errors::{Kind, core_err, input_error, new_err};

/// `(hfmc._pickle._rebuild, (owner, name, args, kwargs))`: what `__reduce__` returns.
pub fn reduce<'py>(
    py: Python<'py>,
    owner: Bound<'py, PyAny>,
    name: Option<&str>,
    args: Bound<'py, PyTuple>,
    kwargs: Option<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let rebuild = py.import("hfmc._pickle")?.getattr("_rebuild")?;
    let call = PyTuple::new(
        py,
        [
            owner,
            name.into_pyobject(py)?.into_any(),
            args.into_any(),
            match kwargs {
                Some(k) => k.into_any(),
                None => py.None().into_bound(py),
            },
        ],
    )?;
    PyTuple::new(py, [rebuild, call.into_any()])
}

/// `__reduce__` of an object rebuilt by calling `hfmc.<class_name>(*args)`.
pub fn reduce_class<'py>(
    py: Python<'py>,
    class_name: &str,
    name: Option<&str>,
    args: Bound<'py, PyTuple>,
    kwargs: Option<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let owner = py.import("hfmc")?.getattr(class_name)?;
    reduce(py, owner, name, args, kwargs)
}

/// A malformed pickle state.
fn bad_state(what: &str) -> PyErr {
    input_error(format!(
        "cannot unpickle: {what} is malformed (a pickle of another hfmc version?)"
    ))
}

/// Little-endian bytes of `x`.
pub fn f64_bytes<'py>(py: Python<'py>, x: &[f64]) -> Bound<'py, PyBytes> {
    let mut out = Vec::with_capacity(8 * x.len());
    for v in x {
        out.extend_from_slice(&v.to_le_bytes());
    }
    PyBytes::new(py, &out)
}

/// The f64 values of little-endian bytes.
pub fn f64_from_bytes(b: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let bytes = b.cast::<PyBytes>().map_err(|_| bad_state(what))?.as_bytes();
    if bytes.len() % 8 != 0 {
        return Err(bad_state(what));
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|c| {
            let mut a = [0u8; 8];
            a.copy_from_slice(c);
            f64::from_le_bytes(a)
        })
        .collect())
}

fn se3_values(x: &Se3) -> Vec<f64> {
    x.rot.iter().chain(x.trans.iter()).copied().collect()
}

fn se3_from(v: &[f64], what: &str) -> PyResult<Se3> {
    if v.len() != 12 {
        return Err(bad_state(what));
    }
    Ok(Se3 {
        rot: Matrix3::from_column_slice(&v[..9]),
        trans: Vector3::new(v[9], v[10], v[11]),
    })
}

fn inertia_values(i: &Inertia) -> Vec<f64> {
    std::iter::once(i.mass)
        .chain(i.com.iter().copied())
        .chain(i.inertia.iter().copied())
        .collect()
}

fn inertia_from(v: &[f64], what: &str) -> PyResult<Inertia> {
    if v.len() != 13 {
        return Err(bad_state(what));
    }
    Ok(Inertia {
        mass: v[0],
        com: Vector3::new(v[1], v[2], v[3]),
        inertia: Matrix3::from_column_slice(&v[4..]),
    })
}

fn kind_name(k: JointKind) -> &'static str {
    match k {
        JointKind::Revolute => "revolute",
        JointKind::Continuous => "continuous",
        JointKind::Prismatic => "prismatic",
    }
}

fn kind_from(name: &str) -> PyResult<JointKind> {
    match name {
        "revolute" => Ok(JointKind::Revolute),
        "continuous" => Ok(JointKind::Continuous),
        "prismatic" => Ok(JointKind::Prismatic),
        _ => Err(bad_state("a joint kind")),
    }
}

/// One joint: `(name, body_name, parent, placement (12), kind, axis (3), inertia (13),
/// limits (4) | None)`.
type JointState = (
    String,
    String,
    Option<usize>,
    Vec<f64>,
    String,
    Vec<f64>,
    Vec<f64>,
    Option<Vec<f64>>,
);
/// One frame: `(name, body, placement (12))`.
type FrameState = (String, Option<usize>, Vec<f64>);
/// One ignored mimic coupling: `(joint, mimicked, multiplier, offset)`.
type MimicState = (String, String, f64, f64);
/// One visual: `(link, body, placement (12), kind, numbers, mesh filename, mesh path,
/// rgba)`; the numbers are a box's size (3), a cylinder's (radius, length), a sphere's
/// radius or a mesh's scale (3).
type VisualState = (
    String,
    Option<usize>,
    Vec<f64>,
    String,
    Vec<f64>,
    Option<String>,
    Option<PathBuf>,
    Option<Vec<f64>>,
);
/// A model: `(name, gravity (3), joints, frames, mimics, warnings, joint dynamics
/// [(damping, friction)], visuals)`.
type ModelState = (
    String,
    Vec<f64>,
    Vec<JointState>,
    Vec<FrameState>,
    Vec<MimicState>,
    Vec<String>,
    Vec<(f64, f64)>,
    Vec<VisualState>,
);

fn visual_state(v: &Visual) -> VisualState {
    let (kind, numbers, filename, path) = match &v.geometry {
        VisualGeometry::Box { size } => ("box", size.to_vec(), None, None),
        VisualGeometry::Cylinder { radius, length } => {
            ("cylinder", vec![*radius, *length], None, None)
        }
        VisualGeometry::Sphere { radius } => ("sphere", vec![*radius], None, None),
        VisualGeometry::Mesh {
            filename,
            path,
            scale,
        } => ("mesh", scale.to_vec(), Some(filename.clone()), path.clone()),
    };
    (
        v.link.clone(),
        v.body,
        se3_values(&v.body_from_visual),
        kind.to_string(),
        numbers,
        filename,
        path,
        v.color.map(|c| c.to_vec()),
    )
}

fn visual_of(state: VisualState) -> PyResult<Visual> {
    let (link, body, placement, kind, numbers, filename, path, color) = state;
    let three = |v: &[f64]| -> PyResult<[f64; 3]> {
        v.try_into().map_err(|_| bad_state("a visual's numbers"))
    };
    let geometry = match (kind.as_str(), numbers.as_slice(), filename) {
        ("box", n, None) => VisualGeometry::Box { size: three(n)? },
        ("cylinder", &[radius, length], None) => VisualGeometry::Cylinder { radius, length },
        ("sphere", &[radius], None) => VisualGeometry::Sphere { radius },
        ("mesh", n, Some(filename)) => VisualGeometry::Mesh {
            filename,
            path,
            scale: three(n)?,
        },
        _ => return Err(bad_state("a visual's geometry")),
    };
    let color = match color {
        None => None,
        Some(c) => {
            Some(<[f64; 4]>::try_from(c.as_slice()).map_err(|_| bad_state("a visual's colour"))?)
        }
    };
    Ok(Visual {
        link,
        body,
        body_from_visual: se3_from(&placement, "a visual placement")?,
        geometry,
        color,
    })
}

fn state_of(model: &Model) -> ModelState {
    let joints = model
        .joints()
        .iter()
        .map(|j| {
            (
                j.name.clone(),
                j.body_name.clone(),
                j.parent,
                se3_values(&j.parent_from_joint),
                kind_name(j.kind).to_string(),
                j.axis.iter().copied().collect(),
                inertia_values(&j.inertia),
                j.limits
                    .map(|l| vec![l.lower, l.upper, l.effort, l.velocity]),
            )
        })
        .collect();
    let frames = model
        .frames()
        .iter()
        .map(|f| (f.name.clone(), f.body, se3_values(&f.body_from_frame)))
        .collect();
    let mimics = model
        .ignored_mimics()
        .iter()
        .map(|m| (m.joint.clone(), m.mimicked.clone(), m.multiplier, m.offset))
        .collect();
    (
        model.name().to_string(),
        model.gravity().iter().copied().collect(),
        joints,
        frames,
        mimics,
        model.warnings().to_vec(),
        model
            .joint_dynamics()
            .iter()
            .map(|d| (d.damping, d.friction))
            .collect(),
        model.visuals().iter().map(visual_state).collect(),
    )
}

fn model_of(state: ModelState) -> PyResult<Model> {
    let (name, gravity, joints, frames, mimics, warnings, dynamics, visuals) = state;
    if gravity.len() != 3 {
        return Err(bad_state("the model's gravity"));
    }
    // Warn: an inertia the loader accepted with a warning (carried in `warnings`) is
    // accepted again, silently
    let mut b = ModelBuilder::new(name)
        .inertia_check(InertiaCheck::Warn)
        .gravity(Vector3::new(gravity[0], gravity[1], gravity[2]));
    for (name, body_name, parent, placement, kind, axis, inertia, limits) in joints {
        if axis.len() != 3 {
            return Err(bad_state("a joint axis"));
        }
        let limits = match limits {
            None => None,
            Some(l) if l.len() == 4 => Some(JointLimits {
                lower: l[0],
                upper: l[1],
                effort: l[2],
                velocity: l[3],
            }),
            Some(_) => return Err(bad_state("joint limits")),
        };
        b.add_joint(Joint {
            name,
            body_name,
            parent,
            parent_from_joint: se3_from(&placement, "a joint placement")?,
            kind: kind_from(&kind)?,
            axis: Vector3::new(axis[0], axis[1], axis[2]),
            inertia: inertia_from(&inertia, "a body inertia")?,
            limits,
        })
        .map_err(core_err)?;
    }
    for (name, body, placement) in frames {
        b.add_frame(name, body, se3_from(&placement, "a frame placement")?)
            .map_err(core_err)?;
    }
    for (joint, mimicked, multiplier, offset) in mimics {
        b.add_ignored_mimic(MimicCoupling {
            joint,
            mimicked,
            multiplier,
            offset,
        });
    }
    for w in warnings {
        b.add_warning(w);
    }
    for v in visuals {
        b.add_visual(visual_of(v)?).map_err(core_err)?;
    }
    let dynamics = dynamics
        .into_iter()
        .map(|(damping, friction)| JointDynamics { damping, friction })
        .collect();
    b.build()
        .and_then(|m| m.with_joint_dynamics(dynamics))
        .map_err(core_err)
}

/// The pickle state of `model`, checked to rebuild equal to it field for field.
///
/// # Errors
/// `hfmc.HfmcError` if the rebuilt model would differ (the builder renormalises joint axes:
/// an axis whose norm is not exactly 1 in floating point would come back changed).
pub fn model_state<'py>(py: Python<'py>, model: &Model) -> PyResult<Bound<'py, PyAny>> {
    let state = state_of(model);
    let again = model_of(state.clone())?;
    if &again != model {
        return Err(new_err(
            Kind::Hfmc,
            format!(
                "cannot pickle robot '{}': its model does not rebuild bit for bit (a joint \
                 axis whose norm is not exactly 1.0 in floating point is renormalised)",
                model.name()
            ),
        ));
    }
    Ok(state.into_pyobject(py)?.into_any())
}

/// The model of a pickle state made by [`model_state`].
pub fn model_from_state(state: &Bound<'_, PyAny>) -> PyResult<Model> {
    let state: ModelState = state.extract().map_err(|_| bad_state("a robot model"))?;
    model_of(state)
}

/// Applies `$m!(name)` to every table field of a `SimResult`.
macro_rules! sim_tables {
    ($m:ident) => {
        $m!(q);
        $m!(qd);
        $m!(q_ref);
        $m!(qd_ref);
        $m!(qdd_ref);
        $m!(tau);
        $m!(tau_motion);
        $m!(tau_force);
        $m!(lam);
        $m!(lam_ref);
        $m!(force);
        $m!(torque);
        $m!(omega);
        $m!(position);
        $m!(e_u);
        $m!(ed_u);
        $m!(ref_position);
        $m!(ref_rotation);
        $m!(ref_twist);
        $m!(measured_wrench);
        $m!(tau_applied);
        $m!(friction_force);
    };
}

/// Applies `$m!(name)` to every `Vec<f64>` field of a `SimResult`.
macro_rules! sim_vectors {
    ($m:ident) => {
        $m!(t);
        $m!(gap);
        $m!(axis_angle);
        $m!(cone_margin);
    };
}

/// The pickle state of a run record: `{field: bytes | (width, bytes) | ...}`, the model as
/// [`model_state`].
pub fn sim_result_state<'py>(
    py: Python<'py>,
    r: &hfmc_sim::result::SimResult,
) -> PyResult<Bound<'py, PyDict>> {
    // every field named, no `..`: a field added to SimResult does not compile here until
    // it is pickled too (a pickle that silently dropped it would not be bit for bit)
    let hfmc_sim::result::SimResult {
        model: _,
        t: _,
        q: _,
        qd: _,
        q_ref: _,
        qd_ref: _,
        qdd_ref: _,
        tau: _,
        tau_motion: _,
        tau_force: _,
        lam: _,
        lam_ref: _,
        force: _,
        torque: _,
        gap: _,
        axis_angle: _,
        cone_margin: _,
        omega: _,
        position: _,
        e_u: _,
        ed_u: _,
        ref_position: _,
        ref_rotation: _,
        ref_twist: _,
        solver: _,
        partition_index: _,
        contact_state: _,
        force_mode: _,
        measured_wrench: _,
        tau_applied: _,
        friction_force: _,
        plant_run: _,
        events: _,
        cone_check: _,
        stats: _,
        metadata: _,
        scene: _,
    } = r;
    let d = PyDict::new(py);
    d.set_item("model", model_state(py, &r.model)?)?;
    macro_rules! table {
        ($f:ident) => {
            d.set_item(stringify!($f), (r.$f.width, f64_bytes(py, &r.$f.data)))?;
        };
    }
    macro_rules! vector {
        ($f:ident) => {
            d.set_item(stringify!($f), f64_bytes(py, &r.$f))?;
        };
    }
    sim_tables!(table);
    sim_vectors!(vector);
    let solver: Vec<(f64, usize, u64, u64)> = r
        .solver
        .iter()
        .map(|s| (s.step, s.order, s.rhs_evals, s.rejected))
        .collect();
    d.set_item("solver", solver)?;
    d.set_item("partition_index", r.partition_index.clone())?;
    d.set_item("contact_state", PyBytes::new(py, &r.contact_state))?;
    d.set_item("force_mode", PyBytes::new(py, &r.force_mode))?;
    let events: Vec<(f64, &str, f64, f64)> = r
        .events
        .iter()
        .map(|e| {
            (
                e.t,
                e.kind.name(),
                e.normal_rate_before,
                e.normal_rate_after,
            )
        })
        .collect();
    d.set_item("plant_run", r.plant_run)?;
    d.set_item("events", events)?;
    let c = &r.cone_check;
    d.set_item(
        "cone_check",
        (c.samples, c.outside, c.worst_margin, c.worst_t),
    )?;
    let s = &r.stats;
    d.set_item(
        "stats",
        (s.steps, s.rejected, s.rhs_evals, s.restarts, s.wall_s),
    )?;
    d.set_item("metadata", r.metadata.clone())?;
    d.set_item("scene", r.scene.as_ref().and_then(scene_state))?;
    Ok(d)
}

/// The run record of a pickle state made by [`sim_result_state`].
pub fn sim_result_from_state(state: &Bound<'_, PyAny>) -> PyResult<hfmc_sim::result::SimResult> {
    let d = state
        .cast::<PyDict>()
        .map_err(|_| bad_state("a SimResult"))?;
    let item =
        |k: &str| -> PyResult<Bound<'_, PyAny>> { d.get_item(k)?.ok_or_else(|| bad_state(k)) };
    let model = model_from_state(&item("model")?)?;
    let (lam_width, _): (usize, Bound<'_, PyAny>) =
        item("lam")?.extract().map_err(|_| bad_state("lam"))?;
    let mut r = hfmc_sim::result::SimResult::new(model, lam_width);
    macro_rules! table {
        ($f:ident) => {
            let (width, bytes): (usize, Bound<'_, PyAny>) = item(stringify!($f))?
                .extract()
                .map_err(|_| bad_state(stringify!($f)))?;
            let data = f64_from_bytes(&bytes, stringify!($f))?;
            if width == 0 && !data.is_empty() || width > 0 && data.len() % width != 0 {
                return Err(bad_state(stringify!($f)));
            }
            r.$f = hfmc_sim::result::Table { width, data };
        };
    }
    macro_rules! vector {
        ($f:ident) => {
            r.$f = f64_from_bytes(&item(stringify!($f))?, stringify!($f))?;
        };
    }
    sim_tables!(table);
    sim_vectors!(vector);
    let solver: Vec<(f64, usize, u64, u64)> =
        item("solver")?.extract().map_err(|_| bad_state("solver"))?;
    r.solver = solver
        .into_iter()
        .map(
            |(step, order, rhs_evals, rejected)| hfmc_sim::result::SolverSample {
                step,
                order,
                rhs_evals,
                rejected,
            },
        )
        .collect();
    r.partition_index = item("partition_index")?
        .extract()
        .map_err(|_| bad_state("partition_index"))?;
    r.contact_state = item("contact_state")?
        .cast::<PyBytes>()
        .map_err(|_| bad_state("contact_state"))?
        .as_bytes()
        .to_vec();
    r.force_mode = item("force_mode")?
        .cast::<PyBytes>()
        .map_err(|_| bad_state("force_mode"))?
        .as_bytes()
        .to_vec();
    r.plant_run = item("plant_run")?
        .extract()
        .map_err(|_| bad_state("plant_run"))?;
    let events: Vec<(f64, String, f64, f64)> =
        item("events")?.extract().map_err(|_| bad_state("events"))?;
    r.events = events
        .into_iter()
        .map(|(t, kind, before, after)| {
            let kind = match kind.as_str() {
                "lift_off" => EventKind::LiftOff,
                "touch_down" => EventKind::TouchDown,
                _ => return Err(bad_state("an event kind")),
            };
            Ok(PlantEvent {
                t,
                kind,
                normal_rate_before: before,
                normal_rate_after: after,
            })
        })
        .collect::<PyResult<_>>()?;
    let (samples, outside, worst_margin, worst_t): (usize, usize, f64, f64) = item("cone_check")?
        .extract()
        .map_err(|_| bad_state("cone_check"))?;
    r.cone_check = ConeCheck {
        samples,
        outside,
        worst_margin,
        worst_t,
    };
    let (steps, rejected, rhs_evals, restarts, wall_s): (u64, u64, u64, u64, f64) =
        item("stats")?.extract().map_err(|_| bad_state("stats"))?;
    r.stats = hfmc_sim::result::RunStats {
        steps,
        rejected,
        rhs_evals,
        restarts,
        wall_s,
    };
    r.metadata = item("metadata")?
        .extract()
        .map_err(|_| bad_state("metadata"))?;
    let scene: Option<SceneState> = item("scene")?.extract().map_err(|_| bad_state("scene"))?;
    r.scene = scene.map(scene_of).transpose()?;
    Ok(r)
}

/// The log's scene of a task: `(surface kind, numbers, tool frame, tool radius)`, a plane's
/// (point, normal) or a sphere's (center, radius).
type SceneState = (String, Vec<f64>, String, Option<f64>);

/// The scene's state; `None` for an implicit surface (a Rust or Python object the record
/// cannot carry: the unpickled record's log draws the paths, the robot and the force, not
/// that surface).
fn scene_state(s: &RunScene) -> Option<SceneState> {
    let (kind, numbers) = match &s.surface {
        Surface::Plane { point, normal } => (
            "plane",
            point.iter().chain(normal.iter()).copied().collect(),
        ),
        Surface::Sphere { center, radius } => {
            ("sphere", center.iter().copied().chain([*radius]).collect())
        }
        Surface::Implicit(_) => return None,
    };
    Some((
        kind.to_string(),
        numbers,
        s.tool_frame.clone(),
        s.tool_radius,
    ))
}

fn scene_of(state: SceneState) -> PyResult<RunScene> {
    let (kind, n, tool_frame, tool_radius) = state;
    let surface = match (kind.as_str(), n.as_slice()) {
        ("plane", &[px, py, pz, nx, ny, nz]) => Surface::Plane {
            point: Vector3::new(px, py, pz),
            normal: Vector3::new(nx, ny, nz),
        },
        ("sphere", &[cx, cy, cz, radius]) => Surface::Sphere {
            center: Vector3::new(cx, cy, cz),
            radius,
        },
        _ => return Err(bad_state("the scene's surface")),
    };
    Ok(RunScene {
        surface,
        tool_frame,
        tool_radius,
    })
}
