//! `hfmc.Constraint` (the base class) with `DiscOnSphere`, `DiscOnPlane` and
//! `PointOnSurface`, an [`ImplicitSurface`](hfmc_core::constraints::ImplicitSurface) that
//! calls into Python, and `hfmc.ConstrainedRobot`: a
//! [`ConstrainedRobot`](hfmc_core::constrained::ConstrainedRobot) with its
//! [`ConstrainedData`](hfmc_core::constrained::ConstrainedData) workspace.
//!
//! Every constraint is held as an `Arc<dyn Constraint>` by the base class, so that
//! `ConstrainedRobot` and `HybridController` take any of them. Poses are `(4, 4)`
//! homogeneous transforms world ← tool frame, twists and wrenches `(6,)` in the tool frame.
//!
//! One file per class family: `base.rs` (the base class and the wrench-cone helpers),
//! `discs.rs` (`DiscOnSphere`, `DiscOnPlane`), `point_on_surface.rs` (`PointOnSurface` and
//! the Python surface), `constrained_robot.rs` (`ConstrainedRobot`).

mod base;
mod constrained_robot;
mod discs;
pub(crate) mod point_on_surface;

pub use base::{PyConstraint, projector_options};
pub use constrained_robot::{PyConstrainedRobot, SharedSystem};
pub use discs::{PyDiscOnPlane, PyDiscOnSphere};
pub use point_on_surface::{PyPointOnSurface, type_name};
