//! Holonomic contacts between the tool frame and the environment (paper §3).
//!
//! A [`Constraint`] describes `Ψ(g) = 0` with `m` rows for the pose `g = (a, R)` of the tool
//! frame `K_E`: its residual `Ψ(g)`, the matrix `E_g` (m×6) acting on the body twist
//! `V = (v, ω)` so that `dΨ/dt = E_g V` on `Σ`, the time derivative `Ė_g` along a motion,
//! and the wrench cone that the contact parameters `λ` (contact wrench `D = E_gᵀ λ`, in
//! `K_E`) must lie in for the contact to hold.
//!
//! Implement the trait for your own contact; the three shipped here are
//! [`DiscOnSphere`] (paper §10.1), [`DiscOnPlane`] and [`PointOnSurface`] (on any
//! [`ImplicitSurface`]; ready-made: [`Sphere`], [`Cylinder`], [`Torus`]).

mod disc_on_plane;
mod disc_on_sphere;
mod point_on_surface;
mod surfaces;

pub use disc_on_plane::DiscOnPlane;
pub use disc_on_sphere::DiscOnSphere;
pub use point_on_surface::{ImplicitSurface, PointOnSurface};
pub use surfaces::{Cylinder, Sphere, Torus};

use nalgebra::{Dyn, OMatrix, U6};

use crate::cone::WrenchCone;
use crate::error::Result;
use crate::spatial::{Motion, Se3};

/// An m×6 matrix acting on body twists (`E_g`, `Ė_g`).
pub type TwistMatrix = OMatrix<f64, Dyn, U6>;

/// A holonomic contact `Ψ(g) = 0` of the tool frame. See the module docs.
///
/// Every method writes into preallocated outputs of the right size (`dim()` rows) and must
/// not allocate; each may fail with an [`Error::Constraint`](crate::Error::Constraint) (a
/// user-defined surface that raised, say).
pub trait Constraint: Send + Sync {
    /// A short name for errors and logs.
    fn name(&self) -> &str;

    /// Number of constraint rows `m` (1 ≤ m ≤ 6).
    fn dim(&self) -> usize;

    /// The residual `Ψ(g)` (m), scaled so that `dΨ/dt = E_g V` on `Σ`.
    fn residual(&self, pose: &Se3, out: &mut [f64]) -> Result<()>;

    /// `E_g` (m×6) at `g`, acting on the body twist.
    fn jacobian(&self, pose: &Se3, out: &mut TwistMatrix) -> Result<()>;

    /// `Ė_g` (m×6): the time derivative of `E_g` along the motion with body twist `twist`.
    /// The term `Ė_g V` of (12) is this matrix times `twist`;
    /// [`ConstrainedRobot`](crate::constrained::ConstrainedRobot) forms it (and
    /// `Ė_q q̇ = Ė_g V + E_g J̇ q̇`) in its preallocated buffers.
    fn jacobian_dot(&self, pose: &Se3, twist: &Motion, out: &mut TwistMatrix) -> Result<()>;

    /// The wrench cone of `λ` (which rows are bilateral, which unilateral, which in
    /// second-order cones).
    fn cone(&self) -> &WrenchCone;

    /// The parameters as `(name, value)` strings, for logs.
    fn parameters(&self) -> Vec<(String, String)> {
        Vec::new()
    }
}

impl<C: Constraint + ?Sized> Constraint for Box<C> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn residual(&self, pose: &Se3, out: &mut [f64]) -> Result<()> {
        (**self).residual(pose, out)
    }
    fn jacobian(&self, pose: &Se3, out: &mut TwistMatrix) -> Result<()> {
        (**self).jacobian(pose, out)
    }
    fn jacobian_dot(&self, pose: &Se3, twist: &Motion, out: &mut TwistMatrix) -> Result<()> {
        (**self).jacobian_dot(pose, twist, out)
    }
    fn cone(&self) -> &WrenchCone {
        (**self).cone()
    }
    fn parameters(&self) -> Vec<(String, String)> {
        (**self).parameters()
    }
}

impl<C: Constraint + ?Sized> Constraint for std::sync::Arc<C> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn residual(&self, pose: &Se3, out: &mut [f64]) -> Result<()> {
        (**self).residual(pose, out)
    }
    fn jacobian(&self, pose: &Se3, out: &mut TwistMatrix) -> Result<()> {
        (**self).jacobian(pose, out)
    }
    fn jacobian_dot(&self, pose: &Se3, twist: &Motion, out: &mut TwistMatrix) -> Result<()> {
        (**self).jacobian_dot(pose, twist, out)
    }
    fn cone(&self) -> &WrenchCone {
        (**self).cone()
    }
    fn parameters(&self) -> Vec<(String, String)> {
        (**self).parameters()
    }
}

/// Checks a 3-vector parameter is finite.
pub(crate) fn check_vec3(what: &str, x: &nalgebra::Vector3<f64>) -> Result<()> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(crate::Error::InvalidParameter {
            what: what.to_string(),
            reason: format!("not finite: {x:?}"),
        })
    }
}

/// Checks a scalar parameter is finite and positive.
pub(crate) fn check_positive(what: &str, x: f64) -> Result<()> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(crate::Error::InvalidParameter {
            what: what.to_string(),
            reason: format!("must be finite and > 0, got {x}"),
        })
    }
}
