use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use super::surfaces::{Cylinder, Sphere, Torus};
use super::{Constraint, TwistMatrix, check_positive, check_vec3};
use crate::cone::WrenchCone;
use crate::error::{Error, Result};
use crate::spatial::{Motion, Se3};

/// An implicit surface `ψ(a) = 0`, `ψ > 0` outside (where the tool is), with gradient and
/// Hessian. Implement it for your own surface (in Python: any object with `value`,
/// `gradient` and `hessian` methods).
pub trait ImplicitSurface: Send + Sync {
    /// `ψ(a)`.
    fn value(&self, a: &Vector3<f64>) -> Result<f64>;
    /// `∇ψ(a)`.
    fn gradient(&self, a: &Vector3<f64>) -> Result<Vector3<f64>>;
    /// `∇²ψ(a)`.
    fn hessian(&self, a: &Vector3<f64>) -> Result<Matrix3<f64>>;
    /// The surface's parameters as `(name, value)` strings, for logs (the ready-made
    /// surfaces give `("surface", kind)` first). Default: none.
    fn parameters(&self) -> Vec<(String, String)> {
        Vec::new()
    }
}

/// The tool point (the origin of `K_E`) on an implicit surface: m = 1,
/// `Ψ(g) = ψ(a)`, `E_g = (∇ψᵀ R, 0)` (exact at every pose), and
/// `Ė_g = ((∇²ψ ȧ)ᵀ R + ∇ψᵀ R [ω]×, 0)` with `ȧ = R v`. The normal force `λ ≥ 0`
/// (the surface pushes along `+∇ψ`, i.e. `D = (λ Rᵀ∇ψ, 0)`).
#[derive(Clone)]
pub struct PointOnSurface {
    surface: Arc<dyn ImplicitSurface>,
    cone: WrenchCone,
}

impl std::fmt::Debug for PointOnSurface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PointOnSurface").finish_non_exhaustive()
    }
}

impl PointOnSurface {
    /// The tool point on `surface`.
    pub fn new(surface: Arc<dyn ImplicitSurface>) -> Self {
        Self {
            surface,
            cone: WrenchCone::point_on_surface(),
        }
    }

    /// The tool point on a sphere.
    pub fn sphere(center: Vector3<f64>, radius: f64) -> Result<Self> {
        check_vec3("sphere center", &center)?;
        check_positive("sphere radius", radius)?;
        Ok(Self::new(Arc::new(Sphere { center, radius })))
    }

    /// The tool point on the outside of the infinite cylinder of `radius` about the line
    /// through `point` along `axis` (see [`Cylinder`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] as [`Cylinder::new`].
    pub fn cylinder(point: Vector3<f64>, axis: Vector3<f64>, radius: f64) -> Result<Self> {
        Ok(Self::new(Arc::new(Cylinder::new(point, axis, radius)?)))
    }

    /// The tool point on the outside of the ring torus about `axis` through `center`, core
    /// radius `major`, tube radius `minor < major` (see [`Torus`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] as [`Torus::new`].
    pub fn torus(center: Vector3<f64>, axis: Vector3<f64>, major: f64, minor: f64) -> Result<Self> {
        Ok(Self::new(Arc::new(Torus::new(center, axis, major, minor)?)))
    }

    /// The implicit surface.
    pub fn surface(&self) -> &Arc<dyn ImplicitSurface> {
        &self.surface
    }

    fn finite<T: AsRef<[f64]>>(&self, what: &str, x: T) -> Result<T> {
        if x.as_ref().iter().all(|v| v.is_finite()) {
            Ok(x)
        } else {
            Err(Error::Constraint {
                constraint: self.name().to_string(),
                reason: format!("the surface's {what} is not finite"),
            })
        }
    }
}

impl Constraint for PointOnSurface {
    fn name(&self) -> &str {
        "point_on_surface"
    }

    fn dim(&self) -> usize {
        1
    }

    fn residual(&self, pose: &Se3, out: &mut [f64]) -> Result<()> {
        let v = self.surface.value(&pose.trans)?;
        out[0] = self.finite("value", [v])?[0];
        Ok(())
    }

    fn jacobian(&self, pose: &Se3, out: &mut TwistMatrix) -> Result<()> {
        let g = self.finite("gradient", self.surface.gradient(&pose.trans)?)?;
        let row = pose.rot.transpose() * g;
        out.as_mut_slice().fill(0.0);
        for k in 0..3 {
            out[(0, k)] = row[k];
        }
        Ok(())
    }

    fn jacobian_dot(&self, pose: &Se3, twist: &Motion, out: &mut TwistMatrix) -> Result<()> {
        let g = self.finite("gradient", self.surface.gradient(&pose.trans)?)?;
        let h = self.finite("hessian", self.surface.hessian(&pose.trans)?)?;
        let adot = pose.rot * twist.lin;
        // d/dt (Rᵀ ∇ψ) = Rᵀ H ȧ − ω × (Rᵀ ∇ψ)
        let rg = pose.rot.transpose() * g;
        let row = pose.rot.transpose() * (h * adot) - twist.ang.cross(&rg);
        out.as_mut_slice().fill(0.0);
        for k in 0..3 {
            out[(0, k)] = row[k];
        }
        Ok(())
    }

    fn cone(&self) -> &WrenchCone {
        &self.cone
    }

    fn parameters(&self) -> Vec<(String, String)> {
        self.surface.parameters()
    }
}
