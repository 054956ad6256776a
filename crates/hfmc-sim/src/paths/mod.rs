//! Paths: the contact's pose over time, `g_d(t)` with body twist `V_d` and `V̇_d`
//! (`docs/tasks.md`, "Paths"), each a [`PoseReference`] with a duration.
//!
//! - [`waypoints()`]: through points on the surface with a quintic time law and a rest at
//!   each waypoint; geodesic segments on planes and spheres, the chord projected on the
//!   surface otherwise;
//! - [`raster()`]: a back-and-forth pattern on a plane (waypoints at its corners);
//! - [`great_circles()`]: great-circle arcs on a sphere with the orientation transported
//!   along them and a spin (the paper's reference is [`GreatCircles::paper`]);
//! - [`custom()`]: a user function.
//!
//! Orientation of [`waypoints()`] and [`raster()`]: the tool's `z` axis along the surface
//! normal (what `Ψ = 0` asks of a disc), its `x` axis the `heading` projected on the
//! tangent plane and turned about the normal by `φ(t) = φ0 + spin_rate·t`. Poses, twists
//! and their derivatives come from second-order jets ([`jet`]): `V_d` and `V̇_d` are exact.

pub mod custom;
pub mod great_circles;
pub mod jet;
pub mod raster;
pub mod surface;
pub mod time_law;
pub mod waypoints;

pub use crate::reference::{PoseReference, PoseSample};
pub use custom::{CustomPath, custom};
pub use great_circles::{GreatCircles, great_circles};
pub use raster::{RasterOptions, raster};
pub use surface::{ContactKind, Surface, TaskConstraint};
pub use time_law::TimeLaw;
pub use waypoints::{WaypointOptions, Waypoints, waypoints};

/// A path: a [`PoseReference`] on `[0, duration]`. Outside that span the pose is held
/// at the end points (with zero twist, unless a spin goes on, see each path).
pub trait Path: PoseReference + Send + Sync {
    /// The duration (s).
    fn duration(&self) -> f64;
}

impl<T: Path + ?Sized> Path for std::sync::Arc<T> {
    fn duration(&self) -> f64 {
        (**self).duration()
    }
}

impl<T: Path + ?Sized> Path for Box<T> {
    fn duration(&self) -> f64 {
        (**self).duration()
    }
}

impl Path for crate::reference::PolishSphereReference {
    fn duration(&self) -> f64 {
        crate::reference::POLISH_DURATION
    }
}

pub(crate) fn check_positive(what: &str, x: f64) -> crate::error::Result<()> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(hfmc_core::Error::InvalidParameter {
            what: what.to_string(),
            reason: format!("must be finite and > 0, got {x}"),
        }
        .into())
    }
}
