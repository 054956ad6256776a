//! Implicit surfaces defined in the tests (a cylinder and a torus), with gradients and
//! Hessians written by hand.

use hfmc_core::constraints::ImplicitSurface;
use nalgebra::{Matrix3, Vector3};

/// The cylinder of axis `(c, e_z)` and radius `r`: `ψ = (ρ² − r²)/(2r)`, ρ the distance
/// from the axis (a quadric: constant Hessian).
#[derive(Clone, Debug)]
pub struct Cylinder {
    pub center: Vector3<f64>,
    pub radius: f64,
}

impl ImplicitSurface for Cylinder {
    fn value(&self, a: &Vector3<f64>) -> hfmc_core::Result<f64> {
        let d = a - self.center;
        Ok((d.x * d.x + d.y * d.y - self.radius * self.radius) / (2.0 * self.radius))
    }
    fn gradient(&self, a: &Vector3<f64>) -> hfmc_core::Result<Vector3<f64>> {
        let d = a - self.center;
        Ok(Vector3::new(d.x, d.y, 0.0) / self.radius)
    }
    fn hessian(&self, _a: &Vector3<f64>) -> hfmc_core::Result<Matrix3<f64>> {
        Ok(Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0)) / self.radius)
    }
}

/// The torus of centre `c`, axis `e_z`, radii `big` (of the centre circle) and `small`:
/// `ψ = ((ρ − R)² + z² − r²)/(2r)` (not a quadric: its Hessian varies).
#[derive(Clone, Debug)]
pub struct Torus {
    pub center: Vector3<f64>,
    pub big: f64,
    pub small: f64,
}

impl ImplicitSurface for Torus {
    fn value(&self, a: &Vector3<f64>) -> hfmc_core::Result<f64> {
        let d = a - self.center;
        let rho = d.x.hypot(d.y);
        Ok(((rho - self.big).powi(2) + d.z * d.z - self.small * self.small) / (2.0 * self.small))
    }
    fn gradient(&self, a: &Vector3<f64>) -> hfmc_core::Result<Vector3<f64>> {
        let d = a - self.center;
        let rho = d.x.hypot(d.y);
        let f = (rho - self.big) / rho;
        Ok(Vector3::new(f * d.x, f * d.y, d.z) / self.small)
    }
    fn hessian(&self, a: &Vector3<f64>) -> hfmc_core::Result<Matrix3<f64>> {
        let d = a - self.center;
        let rho = d.x.hypot(d.y);
        let f = (rho - self.big) / rho;
        // ∂/∂x (f x) = f + x ∂f/∂x, ∂f/∂x = R x / ρ³
        let g = self.big / (rho * rho * rho);
        let m = Matrix3::new(
            f + g * d.x * d.x,
            g * d.x * d.y,
            0.0,
            g * d.x * d.y,
            f + g * d.y * d.y,
            0.0,
            0.0,
            0.0,
            1.0,
        );
        Ok(m / self.small)
    }
}
