//! The immutable kinematic tree of a manipulator.
//!
//! A [`Model`] is flat, as Pinocchio's: body `i` hangs on joint `i`, which has exactly one
//! coordinate `q[i]`; `parents[i] < i` (topological order), `None` for a body on the fixed
//! base. Fixed joints are merged into their parent body (their inertia combined) and survive
//! as named [`Frame`]s. Build one with [`ModelBuilder`], from a URDF with
//! [`crate::urdf`], or take the paper's arm from [`crate::robots::paper_arm`].

use std::collections::HashSet;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::spatial::{Inertia, Motion, Se3};

/// The kind of a one-coordinate joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (URDF `revolute`, limited).
    Revolute,
    /// Rotation about the axis without limits (URDF `continuous`), one angle as coordinate.
    Continuous,
    /// Translation along the axis.
    Prismatic,
}

impl JointKind {
    /// The URDF name of the kind: `"revolute"`, `"continuous"` or `"prismatic"` (what an
    /// exporter writes, and what `hfmc.Robot.joints` reports as `type`).
    pub fn urdf_name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// Position, velocity and effort limits of a joint, as the URDF gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit.
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Maximal effort.
    pub effort: f64,
    /// Maximal velocity.
    pub velocity: f64,
}

/// Friction in a joint, as the URDF's `<dynamics damping friction>` gives it (both `≥ 0`,
/// 0 when absent): the joint's friction torque (force for a prismatic joint) is
/// `−damping · q̇ − friction · sign(q̇)` (N·m·s/rad or N·s/m, and N·m or N). The model's own
/// algorithms ignore it (the paper's arm is frictionless); a plant that models joint
/// friction reads it from [`Model::joint_dynamics`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct JointDynamics {
    /// Viscous coefficient.
    pub damping: f64,
    /// Coulomb (dry) friction magnitude.
    pub friction: f64,
}

/// A mimic coupling `q[joint] = multiplier · q[mimicked] + offset` that the model does **not**
/// enforce: each joint keeps its own coordinate (as Pinocchio does).
#[derive(Clone, Debug, PartialEq)]
pub struct MimicCoupling {
    /// The mimic joint.
    pub joint: String,
    /// The joint it follows.
    pub mimicked: String,
    /// Multiplier.
    pub multiplier: f64,
    /// Offset.
    pub offset: f64,
}

/// A joint of the model, with the body it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Joint name.
    pub name: String,
    /// Name of the body (URDF child link) it moves.
    pub body_name: String,
    /// Parent body, `None` for the fixed base.
    pub parent: Option<usize>,
    /// Placement of the joint frame at `q = 0` in the parent body's frame.
    pub parent_from_joint: Se3,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Inertia of the body (with merged fixed children) in the joint frame.
    pub inertia: Inertia,
    /// Limits, if the description gives them.
    pub limits: Option<JointLimits>,
}

impl Joint {
    /// The joint's motion subspace `S` (a unit twist in the body frame).
    #[inline]
    pub fn subspace(&self) -> Motion {
        match self.kind {
            JointKind::Prismatic => Motion::new(self.axis, Vector3::zeros()),
            _ => Motion::new(Vector3::zeros(), self.axis),
        }
    }

    /// `parent_from_body` at coordinate `q`.
    #[inline]
    pub fn placement(&self, q: f64) -> Se3 {
        match self.kind {
            JointKind::Prismatic => Se3 {
                rot: self.parent_from_joint.rot,
                trans: self.parent_from_joint.trans + self.parent_from_joint.rot * (self.axis * q),
            },
            _ => Se3 {
                rot: self.parent_from_joint.rot * crate::spatial::axis_angle(&self.axis, q),
                trans: self.parent_from_joint.trans,
            },
        }
    }
}

/// How inertias that are positive semidefinite but break the triangle inequality of their
/// principal moments (`I₁ ≤ I₂ + I₃`, which every real body obeys) are treated.
///
/// CAD exports and vendor URDFs often carry such inertias (rounded or hand-written values);
/// Pinocchio loads them. An inertia that is not finite, not symmetric, has a negative mass
/// or is not positive semidefinite is refused in every mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InertiaCheck {
    /// Accept the inertia as written and report it: the URDF loader names each such link in
    /// [`Model::warnings`]. [`ModelBuilder::add_joint`] in this mode accepts such a body
    /// inertia without a word; its caller reports it (with [`ModelBuilder::add_warning`]).
    /// The URDF loader's default.
    Warn,
    /// Refuse it ([`Error::InvalidInertia`]). [`ModelBuilder`]'s default.
    Strict,
}

/// Identifies a frame of a [`Model`] (see [`Model::frame_id`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FrameId(pub usize);

/// A named frame rigidly attached to a body (or to the fixed base).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Frame name (the URDF link name).
    pub name: String,
    /// The body it is attached to, `None` for the fixed base.
    pub body: Option<usize>,
    /// Its placement in that body's frame (in the world frame for the base).
    pub body_from_frame: Se3,
}

/// The shape of a [`Visual`] (URDF `<visual><geometry>`), in the visual's own frame.
#[derive(Clone, Debug, PartialEq)]
pub enum VisualGeometry {
    /// A box of edge lengths `size` (m), centred on the frame, edges along its axes.
    Box {
        /// Edge lengths along x, y, z (m), each > 0.
        size: [f64; 3],
    },
    /// A cylinder about the frame's z axis, centred on the frame.
    Cylinder {
        /// Radius (m), > 0.
        radius: f64,
        /// Length along z (m), > 0.
        length: f64,
    },
    /// A sphere centred on the frame.
    Sphere {
        /// Radius (m), > 0.
        radius: f64,
    },
    /// A mesh file.
    Mesh {
        /// The `filename` as written (`package://pkg/meshes/link.dae`, a relative path,
        /// `file:///abs/path.stl`).
        filename: String,
        /// The file it names, when the loader found it (see
        /// [`crate::urdf::UrdfOptions::package_dirs`]); `None` when it did not.
        path: Option<std::path::PathBuf>,
        /// Scale along x, y, z (default 1), each > 0.
        scale: [f64; 3],
    },
}

/// One visual element of a link: a shape, where it sits on its body and its colour. The
/// URDF loader carries the visuals of links merged through fixed joints to the body that
/// carries them, with their placement.
#[derive(Clone, Debug, PartialEq)]
pub struct Visual {
    /// The URDF link it belongs to.
    pub link: String,
    /// The body carrying it, `None` for the fixed base.
    pub body: Option<usize>,
    /// Its placement in that body's frame (the world frame for the base): the link's place
    /// on the body composed with the visual's `<origin>`.
    pub body_from_visual: Se3,
    /// Its shape.
    pub geometry: VisualGeometry,
    /// Its colour `[r, g, b, a]` in `[0, 1]` (from `<material><color rgba>`, inline or by
    /// name from a robot-level `<material>`), `None` if the URDF gives none.
    pub color: Option<[f64; 4]>,
}

/// An immutable kinematic tree. See the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    name: String,
    joints: Vec<Joint>,
    subspaces: Vec<Motion>,
    frames: Vec<Frame>,
    supports: Vec<Vec<usize>>,
    gravity: Vector3<f64>,
    mimics: Vec<MimicCoupling>,
    warnings: Vec<String>,
    dynamics: Vec<JointDynamics>,
    visuals: Vec<Visual>,
    axes: Vec<AxisKind>,
}

/// Where a joint's motion subspace `S` lies in its body frame, for the algorithms'
/// shortcuts: about (revolute, continuous) or along (prismatic) a signed coordinate axis
/// `sign · e_k` — every joint of the UR5, the Panda and the paper arm — or along any other
/// unit axis. With `S = ±e_k` the products with `S` reduce to picking (and negating) entries:
/// the same numbers as the full products, whose other terms are exact zeros.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum AxisKind {
    /// Rotation about `sign · e_k`.
    Revolute { k: usize, sign: f64 },
    /// Translation along `sign · e_k`.
    Prismatic { k: usize, sign: f64 },
    /// Any other axis: the full products with [`Model::subspace`].
    General,
}

impl AxisKind {
    fn of(joint: &Joint) -> AxisKind {
        let a = &joint.axis;
        let coordinate =
            (0..3).find(|&k| a[k].abs() == 1.0 && a[(k + 1) % 3] == 0.0 && a[(k + 2) % 3] == 0.0);
        match (coordinate, joint.kind) {
            (None, _) => AxisKind::General,
            (Some(k), JointKind::Prismatic) => AxisKind::Prismatic { k, sign: a[k] },
            (Some(k), _) => AxisKind::Revolute { k, sign: a[k] },
        }
    }

    /// `S · f` (the joint's share of the wrench `f`), `s` = the joint's [`Model::subspace`].
    #[inline(always)]
    pub(crate) fn dot_force(self, s: &Motion, f: &crate::spatial::Force) -> f64 {
        match self {
            AxisKind::Revolute { k, sign } => sign * f.ang[k],
            AxisKind::Prismatic { k, sign } => sign * f.lin[k],
            AxisKind::General => s.dot_force(f),
        }
    }

    /// `m × (S x)` (motion on motion), `s` = the joint's [`Model::subspace`].
    #[inline(always)]
    pub(crate) fn cross_motion(self, m: &Motion, s: &Motion, x: f64) -> Motion {
        match self {
            AxisKind::Revolute { k, sign } => {
                let c = sign * x;
                Motion {
                    lin: crate::spatial::cross_axis(&m.lin, k, c),
                    ang: crate::spatial::cross_axis(&m.ang, k, c),
                }
            }
            AxisKind::Prismatic { k, sign } => Motion {
                lin: crate::spatial::cross_axis(&m.ang, k, sign * x),
                ang: Vector3::zeros(),
            },
            AxisKind::General => m.cross_motion(&(*s * x)),
        }
    }

    /// `m + S x`, `s` = the joint's [`Model::subspace`].
    #[inline(always)]
    pub(crate) fn add_to(self, mut m: Motion, s: &Motion, x: f64) -> Motion {
        match self {
            AxisKind::Revolute { k, sign } => m.ang[k] += sign * x,
            AxisKind::Prismatic { k, sign } => m.lin[k] += sign * x,
            AxisKind::General => m = m + *s * x,
        }
        m
    }

    /// `Ad_x S`: the joint axis `s` (the joint's [`Model::subspace`]) moved by `x` (the
    /// body's world pose gives the world axis), as [`Se3::act_motion`] without its products
    /// with the exact zeros of `S = ±e_k`.
    #[inline(always)]
    pub(crate) fn act_subspace(self, x: &Se3, s: &Motion) -> Motion {
        match self {
            AxisKind::Revolute { k, sign } => {
                let ang = x.rot.column(k) * sign;
                Motion {
                    lin: x.trans.cross(&ang),
                    ang,
                }
            }
            AxisKind::Prismatic { k, sign } => Motion {
                lin: x.rot.column(k) * sign,
                ang: Vector3::zeros(),
            },
            AxisKind::General => x.act_motion(s),
        }
    }

    /// `I S`: the momentum of the unit joint motion, for an inertia about the body origin.
    #[inline(always)]
    pub(crate) fn apply_inertia(
        self,
        inertia: &crate::spatial::OriginInertia,
        s: &Motion,
    ) -> crate::spatial::Force {
        match self {
            AxisKind::Revolute { k, sign } => crate::spatial::Force {
                lin: crate::spatial::cross_axis(&inertia.first_moment, k, -sign),
                ang: inertia.inertia.column(k) * sign,
            },
            AxisKind::Prismatic { k, sign } => {
                let mut lin = Vector3::zeros();
                lin[k] = inertia.mass * sign;
                crate::spatial::Force {
                    lin,
                    ang: crate::spatial::cross_axis(&inertia.first_moment, k, sign),
                }
            }
            AxisKind::General => inertia.apply(s),
        }
    }
}

impl Model {
    /// Where joint `i`'s axis lies (see [`AxisKind`]).
    #[inline]
    pub(crate) fn axis_kind(&self, i: usize) -> AxisKind {
        self.axes[i]
    }

    /// The axis kinds of the joints in coordinate order.
    #[inline]
    pub(crate) fn axis_kinds(&self) -> &[AxisKind] {
        &self.axes
    }

    /// The joints' friction coefficients in coordinate order (URDF `<dynamics>`; zero for a
    /// joint without it and for models built with [`ModelBuilder`]).
    pub fn joint_dynamics(&self) -> &[JointDynamics] {
        &self.dynamics
    }

    /// The same model with these joint friction coefficients (n entries, each finite and
    /// `≥ 0`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a wrong count, [`Error::InvalidParameter`] naming
    /// the joint for a negative or non-finite coefficient.
    pub fn with_joint_dynamics(mut self, dynamics: Vec<JointDynamics>) -> Result<Self> {
        if dynamics.len() != self.dof() {
            return Err(Error::DimensionMismatch {
                what: "joint dynamics",
                expected: self.dof(),
                got: dynamics.len(),
            });
        }
        for (j, d) in self.joints.iter().zip(&dynamics) {
            for (what, v) in [("damping", d.damping), ("friction", d.friction)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(Error::InvalidParameter {
                        what: format!("joint '{}' dynamics {what}", j.name),
                        reason: format!("is {v}, must be finite and ≥ 0"),
                    });
                }
            }
        }
        self.dynamics = dynamics;
        Ok(self)
    }

    /// Robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The visual geometry of the links (URDF `<visual>`), in file order of the links; empty
    /// for a model built without any.
    pub fn visuals(&self) -> &[Visual] {
        &self.visuals
    }

    /// Number of coordinates (= number of joints = number of bodies).
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The joints in coordinate order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The joint of coordinate `i`, with the body it moves (its placement in the parent
    /// body at `q = 0`, axis, kind, limits and the body's inertia in the joint frame: what
    /// an exporter to another engine needs); `None` if `i ≥ dof`.
    ///
    /// ```
    /// let arm = hfmc_core::robots::paper_arm();
    /// let wrist = arm.joint(3).unwrap();
    /// assert_eq!(wrist.kind.urdf_name(), "continuous");
    /// assert_eq!(wrist.inertia.mass, 0.0); // the paper arm's link 4 has no mass
    /// assert_eq!(wrist.parent, Some(2));
    /// assert!(arm.joint(arm.dof()).is_none());
    /// ```
    pub fn joint(&self, i: usize) -> Option<&Joint> {
        self.joints.get(i)
    }

    /// Joint names in coordinate order.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// The frames (every link of the description, merged fixed children included).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Frame names.
    pub fn frame_names(&self) -> Vec<String> {
        self.frames.iter().map(|f| f.name.clone()).collect()
    }

    /// Looks a frame up by name.
    pub fn frame_id(&self, name: &str) -> Result<FrameId> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .map(FrameId)
            .ok_or_else(|| Error::UnknownFrame {
                name: name.to_string(),
            })
    }

    /// The frame with this id.
    ///
    /// # Panics
    /// If the id does not come from this model.
    pub fn frame(&self, id: FrameId) -> &Frame {
        &self.frames[id.0]
    }

    /// Looks a joint up by name; returns its coordinate index.
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        self.joints
            .iter()
            .position(|j| j.name == name)
            .ok_or_else(|| Error::UnknownJoint {
                name: name.to_string(),
            })
    }

    /// Parent body of body `i`.
    #[inline]
    pub fn parent(&self, i: usize) -> Option<usize> {
        self.joints[i].parent
    }

    /// The motion subspaces of the joints in coordinate order.
    #[inline]
    pub(crate) fn subspaces(&self) -> &[Motion] {
        &self.subspaces
    }

    /// Motion subspace of joint `i` in its body frame.
    #[inline]
    pub fn subspace(&self, i: usize) -> &Motion {
        &self.subspaces[i]
    }

    /// Bodies from the root to `i` (inclusive), in increasing order: the joints that move body `i`.
    #[inline]
    pub fn support(&self, i: usize) -> &[usize] {
        &self.supports[i]
    }

    /// Gravity in the world frame.
    #[inline]
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// A copy with another gravity vector.
    pub fn with_gravity(mut self, gravity: Vector3<f64>) -> Result<Self> {
        crate::error::check_finite("gravity", gravity.as_slice())?;
        self.gravity = gravity;
        Ok(self)
    }

    /// The mimic couplings the model ignores (each joint keeps its own coordinate).
    pub fn ignored_mimics(&self) -> &[MimicCoupling] {
        &self.mimics
    }

    /// What the model was accepted with although it is suspect, one sentence each naming the
    /// link and why (e.g. an inertia that breaks the triangle inequality, loaded with
    /// [`InertiaCheck::Warn`]). Empty for a clean description.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The joints, mutable, for [`crate::perturb`] (which keeps every inertia physical).
    pub(crate) fn joints_mut(&mut self) -> &mut [Joint] {
        &mut self.joints
    }

    /// Total mass of the moving bodies.
    pub fn total_mass(&self) -> f64 {
        self.joints.iter().map(|j| j.inertia.mass).sum()
    }

    /// A copy with a rigid tool mounted on the frame `parent` (the flange, say): the body
    /// carrying `parent` gains the tool's inertia and the frame list gains `name`, placed at
    /// `parent_from_tool` in `parent`, appended last.
    ///
    /// `tool` is the tool's inertia in the tool frame: its mass, its centre of mass `com` in
    /// tool-frame coordinates and its rotational inertia about `com` in tool-frame axes. It
    /// is merged exactly as the URDF loader merges a link hanging on a `fixed` joint
    /// ([`merge_fixed_inertia`]): the model equals the one loaded from the URDF with the tool
    /// written as a fixed-joint child link of `parent` (`<origin>` = `parent_from_tool`,
    /// `<inertial>` at `com` without rotation).
    ///
    /// A tool on a frame that no joint moves (a frame on the fixed base) adds the frame
    /// and leaves the dynamics unchanged: the base carries its weight, as the loader drops
    /// the inertia of links fixed to the root. That is exact, not an approximation: no joint
    /// accelerates the tool or holds it against gravity.
    ///
    /// # Errors
    /// - [`Error::UnknownFrame`]: `parent` is no frame of the model;
    /// - [`Error::DuplicateName`] (kind `"frame"`): the model already has a frame `name`;
    /// - [`Error::NonFiniteModel`]: a NaN or infinity in `parent_from_tool` (what
    ///   `"offset"`) or in `tool` (what `"inertial"`);
    /// - [`Error::InvalidParameter`]: the rotation of `parent_from_tool` is not a rotation
    ///   (`‖RᵀR − I‖∞ > 1e-9` or `det R < 0`);
    /// - [`Error::NegativeMass`], [`Error::InvalidInertia`]: the checks of
    ///   [`check_inertia`], the same as the loader's, with the tool's name as the link.
    ///
    /// The tool's inertia is checked even on a base frame, where it is not used.
    ///
    /// ```
    /// use hfmc_core::spatial::{Inertia, Se3};
    /// use nalgebra::{Matrix3, Vector3};
    /// let arm = hfmc_core::robots::paper_arm();
    /// // a 1.5 kg disc 5 cm out along the flange's z axis
    /// let disc = Inertia::new(
    ///     1.5,
    ///     Vector3::new(0.0, 0.0, 0.01),
    ///     Matrix3::from_diagonal(&Vector3::new(1e-3, 1e-3, 1.9e-3)),
    /// );
    /// let offset = Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, 0.05));
    /// let tooled = arm.with_tool("ee", "disc", &offset, &disc).unwrap();
    /// assert_eq!(tooled.frame_names().last().map(String::as_str), Some("disc"));
    /// assert!((tooled.total_mass() - arm.total_mass() - 1.5).abs() < 1e-12);
    /// ```
    pub fn with_tool(
        &self,
        parent: &str,
        name: &str,
        parent_from_tool: &Se3,
        tool: &Inertia,
    ) -> Result<Model> {
        let element = format!("tool '{name}'");
        let at = self.frame(self.frame_id(parent)?).clone();
        if self.frames.iter().any(|f| f.name == name) {
            return Err(Error::DuplicateName {
                kind: "frame",
                name: name.to_string(),
            });
        }
        check_placement(parent_from_tool, &element).map_err(|_| Error::NonFiniteModel {
            what: "offset".into(),
            element: element.clone(),
        })?;
        check_rotation(&parent_from_tool.rot, &format!("offset of {element}"))?;
        check_inertia(tool, name)?;
        let body_from_tool = at.body_from_frame.compose(parent_from_tool);
        let mut model = self.clone();
        if let Some(b) = at.body {
            let body = &mut model.joints[b].inertia;
            *body = merge_fixed_inertia(body, tool, &body_from_tool);
        }
        model.frames.push(Frame {
            name: name.to_string(),
            body: at.body,
            body_from_frame: body_from_tool,
        });
        Ok(model)
    }
}

/// How a rigidly attached body is merged into the body carrying it (the URDF loader's
/// `fixed` joints and [`Model::with_tool`]): `child` is given in its own frame, placed at
/// `body_from_child` in the carrying body's frame; the result is both together in the
/// carrying body's frame. A child without mass or inertia leaves `body` as it is (bit for
/// bit).
pub fn merge_fixed_inertia(body: &Inertia, child: &Inertia, body_from_child: &Se3) -> Inertia {
    let massless = child.mass == 0.0 && child.inertia.iter().all(|v| *v == 0.0);
    if massless {
        return *body;
    }
    body.combined(&child.transformed(body_from_child))
}

/// Largest `‖RᵀR − I‖∞` a placement's rotation may have: rotations built in float64 (from
/// rpy, axis–angle or a product of a few of them) are orthonormal to ~1e-15; a matrix off by
/// more than 1e-9 (typed with few digits, or float32) would shear the tool's inertia and pose.
pub const ROTATION_TOL: f64 = 1e-9;

/// Checks that `rot` is a rotation to [`ROTATION_TOL`] (orthonormal, right-handed).
fn check_rotation(rot: &nalgebra::Matrix3<f64>, what: &str) -> Result<()> {
    let deviation = (rot.transpose() * rot - nalgebra::Matrix3::identity()).amax();
    let det = rot.determinant();
    if deviation > ROTATION_TOL || det < 0.0 {
        return Err(Error::InvalidParameter {
            what: what.to_string(),
            reason: format!(
                "not a rigid transform: its rotation has |RᵀR − I| = {deviation:.3e} \
                 (at most {ROTATION_TOL:e}) and det R = {det:.6} (must be +1)"
            ),
        });
    }
    Ok(())
}

/// Builds a [`Model`] body by body; [`ModelBuilder::build`] validates it.
#[derive(Clone, Debug)]
pub struct ModelBuilder {
    name: String,
    joints: Vec<Joint>,
    frames: Vec<Frame>,
    gravity: Vector3<f64>,
    mimics: Vec<MimicCoupling>,
    warnings: Vec<String>,
    visuals: Vec<Visual>,
    inertia_check: InertiaCheck,
    // the names so far, so that the duplicate checks stay O(1) for models with 10⁵ frames
    joint_names: HashSet<String>,
    frame_names: HashSet<String>,
}

impl ModelBuilder {
    /// An empty model with gravity `(0, 0, −9.81)`; inertias are checked strictly
    /// ([`InertiaCheck::Strict`]).
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            joints: Vec::new(),
            frames: Vec::new(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            mimics: Vec::new(),
            warnings: Vec::new(),
            visuals: Vec::new(),
            inertia_check: InertiaCheck::Strict,
            joint_names: HashSet::new(),
            frame_names: HashSet::new(),
        }
    }

    /// Sets how [`ModelBuilder::add_joint`] treats inertias that break the triangle
    /// inequality (see [`InertiaCheck`]). Default [`InertiaCheck::Strict`].
    pub fn inertia_check(mut self, check: InertiaCheck) -> Self {
        self.inertia_check = check;
        self
    }

    /// Records a warning, returned by [`Model::warnings`].
    pub fn add_warning(&mut self, warning: impl Into<String>) {
        self.warnings.push(warning.into());
    }

    /// Sets gravity (world frame).
    pub fn gravity(mut self, g: Vector3<f64>) -> Self {
        self.gravity = g;
        self
    }

    /// Adds a joint and the body it moves; returns the body's index. The parent must already
    /// exist. The axis is normalised; `inertia` is the body's, in the joint frame.
    pub fn add_joint(&mut self, joint: Joint) -> Result<usize> {
        if let Some(p) = joint.parent
            && p >= self.joints.len()
        {
            return Err(Error::MissingLink {
                joint: joint.name.clone(),
                role: "parent",
                link: format!("#{p}"),
            });
        }
        if self.joint_names.contains(&joint.name) {
            return Err(Error::DuplicateName {
                kind: "joint",
                name: joint.name,
            });
        }
        let n = joint.axis.norm();
        if !n.is_finite() {
            return Err(Error::NonFiniteModel {
                what: "axis".into(),
                element: format!("joint '{}'", joint.name),
            });
        }
        if n < 1e-12 {
            return Err(Error::ZeroAxis { joint: joint.name });
        }
        check_placement(&joint.parent_from_joint, &format!("joint '{}'", joint.name))?;
        check_inertia_with(&joint.inertia, &joint.body_name, self.inertia_check)?;
        let mut joint = joint;
        joint.axis /= n;
        self.joint_names.insert(joint.name.clone());
        self.joints.push(joint);
        Ok(self.joints.len() - 1)
    }

    /// Adds a named frame on body `body` (`None`: the fixed base).
    pub fn add_frame(
        &mut self,
        name: impl Into<String>,
        body: Option<usize>,
        body_from_frame: Se3,
    ) -> Result<FrameId> {
        let name = name.into();
        if let Some(b) = body
            && b >= self.joints.len()
        {
            return Err(Error::MissingLink {
                joint: format!("frame '{name}'"),
                role: "parent",
                link: format!("#{b}"),
            });
        }
        if self.frame_names.contains(&name) {
            return Err(Error::DuplicateName {
                kind: "frame",
                name,
            });
        }
        check_placement(&body_from_frame, &format!("frame '{name}'"))?;
        self.frame_names.insert(name.clone());
        self.frames.push(Frame {
            name,
            body,
            body_from_frame,
        });
        Ok(FrameId(self.frames.len() - 1))
    }

    /// Adds a visual element. Its body must already exist; its placement must be finite.
    pub fn add_visual(&mut self, visual: Visual) -> Result<()> {
        if let Some(b) = visual.body
            && b >= self.joints.len()
        {
            return Err(Error::MissingLink {
                joint: format!("visual of link '{}'", visual.link),
                role: "parent",
                link: format!("#{b}"),
            });
        }
        check_placement(
            &visual.body_from_visual,
            &format!("visual of link '{}'", visual.link),
        )?;
        self.visuals.push(visual);
        Ok(())
    }

    /// Records a mimic coupling that the model does not enforce.
    pub fn add_ignored_mimic(&mut self, m: MimicCoupling) {
        self.mimics.push(m);
    }

    /// Number of bodies so far.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Whether no body was added yet.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// The names of the joints added so far, in coordinate order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// Validates and freezes the model: at least one joint, finite gravity, and every joint
    /// moving some mass or inertia (`Sᵢᵀ I_subtree Sᵢ > 0`, else M is singular).
    pub fn build(self) -> Result<Model> {
        if self.joints.is_empty() {
            return Err(Error::NoDof);
        }
        crate::error::check_finite("gravity", self.gravity.as_slice()).map_err(|_| {
            Error::NonFiniteModel {
                what: "gravity".into(),
                element: "model".into(),
            }
        })?;
        let n = self.joints.len();
        let subspaces: Vec<Motion> = self.joints.iter().map(Joint::subspace).collect();
        // composite inertias at q = 0, in each joint frame
        let mut composite: Vec<Inertia> = self.joints.iter().map(|j| j.inertia).collect();
        for i in (0..n).rev() {
            if let Some(p) = self.joints[i].parent {
                let moved = composite[i].transformed(&self.joints[i].parent_from_joint);
                composite[p] = composite[p].combined(&moved);
            }
        }
        let scale = composite
            .iter()
            .map(|c| c.mass + c.inertia.trace())
            .fold(0.0, f64::max);
        for i in 0..n {
            let s = &subspaces[i];
            let m_ii = s.dot_force(&composite[i].apply(s));
            // A moving subtree with no mass, or only a point mass on a revolute axis, makes
            // the joint's diagonal entry of M vanish identically.
            if m_ii <= 1e-12 * scale.max(1.0) {
                return Err(Error::MasslessSubtree {
                    joint: self.joints[i].name.clone(),
                });
            }
        }
        let mut supports = Vec::with_capacity(n);
        for i in 0..n {
            let mut s = vec![i];
            let mut j = i;
            while let Some(p) = self.joints[j].parent {
                s.push(p);
                j = p;
            }
            s.reverse();
            supports.push(s);
        }
        let axes = self.joints.iter().map(AxisKind::of).collect();
        Ok(Model {
            name: self.name,
            axes,
            joints: self.joints,
            subspaces,
            frames: self.frames,
            supports,
            gravity: self.gravity,
            mimics: self.mimics,
            warnings: self.warnings,
            dynamics: vec![JointDynamics::default(); n],
            visuals: self.visuals,
        })
    }
}

fn check_placement(x: &Se3, element: &str) -> Result<()> {
    if x.rot.iter().chain(x.trans.iter()).any(|v| !v.is_finite()) {
        return Err(Error::NonFiniteModel {
            what: "origin".into(),
            element: element.to_string(),
        });
    }
    Ok(())
}

/// Checks that an inertia is physical: finite, mass ≥ 0, rotational inertia symmetric positive
/// semidefinite and obeying the triangle inequality of its principal moments. Same as
/// [`check_inertia_with`] in [`InertiaCheck::Strict`] mode.
pub fn check_inertia(i: &Inertia, link: &str) -> Result<()> {
    check_inertia_with(i, link, InertiaCheck::Strict).map(|_| ())
}

/// Checks that an inertia is physical, as [`check_inertia`] does, except that with
/// [`InertiaCheck::Warn`] an inertia that is positive semidefinite but breaks the triangle
/// inequality is accepted: the reason is returned (`Ok(Some(reason))`) instead of an
/// [`Error::InvalidInertia`]. `Ok(None)`: nothing to say.
///
/// Tolerances, relative to the largest entry `s` of the rotational inertia: symmetric to
/// `1e-12 s`, the smallest principal moment `≥ −1e-9 s`, the largest `≤` the sum of the
/// others `+ 1e-9 s` (room for the round-off of a rotated or combined inertia, not for a
/// wrong one).
pub fn check_inertia_with(i: &Inertia, link: &str, check: InertiaCheck) -> Result<Option<String>> {
    let finite = i.mass.is_finite()
        && i.com.iter().all(|v| v.is_finite())
        && i.inertia.iter().all(|v| v.is_finite());
    if !finite {
        return Err(Error::NonFiniteModel {
            what: "inertial".into(),
            element: format!("link '{link}'"),
        });
    }
    if i.mass < 0.0 {
        return Err(Error::NegativeMass {
            link: link.to_string(),
            mass: i.mass,
        });
    }
    let m = &i.inertia;
    let scale = m.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let tol = 1e-12 * scale.max(1e-300);
    if (m - m.transpose()).iter().any(|v| v.abs() > tol) {
        return Err(Error::InvalidInertia {
            link: link.to_string(),
            reason: "not symmetric".into(),
        });
    }
    if scale == 0.0 {
        return Ok(None);
    }
    let eig = nalgebra::SymmetricEigen::new(*m).eigenvalues;
    let (mut a, mut b, mut c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-9 * scale;
    if a.min(b).min(c) < -tol {
        return Err(Error::InvalidInertia {
            link: link.to_string(),
            reason: format!(
                "not positive semidefinite (principal moments {a:.6e}, {b:.6e}, {c:.6e})"
            ),
        });
    }
    // sort descending: a ≥ b ≥ c, then the largest must not exceed the sum of the others
    let mut v = [a, b, c];
    v.sort_by(|x, y| y.total_cmp(x));
    [a, b, c] = v;
    if a > b + c + tol {
        let reason =
            format!("principal moments {a:.6e}, {b:.6e}, {c:.6e} break the triangle inequality");
        return match check {
            InertiaCheck::Strict => Err(Error::InvalidInertia {
                link: link.to_string(),
                reason,
            }),
            InertiaCheck::Warn => Ok(Some(reason)),
        };
    }
    Ok(None)
}
