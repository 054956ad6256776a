//! Implicit surfaces defined in the tests (a cylinder and a torus), with gradients and
//! Hessians written by hand.
#![allow(dead_code)] // each test binary uses some of them

use hfmc_core::constraints::ImplicitSurface;
use nalgebra::{Matrix3, Vector3};

/// The cylinder of axis `(c, u)` (`u` a unit vector) and radius `r`:
/// `ψ = (ρ² − r²)/(2r)`, ρ the distance from the axis (a quadric: constant Hessian).
#[derive(Clone, Debug)]
pub struct Cylinder {
    pub center: Vector3<f64>,
    pub axis: Vector3<f64>,
    pub radius: f64,
}

impl Cylinder {
    fn radial(&self, a: &Vector3<f64>) -> Vector3<f64> {
        let d = a - self.center;
        d - self.axis * self.axis.dot(&d)
    }
}

impl ImplicitSurface for Cylinder {
    fn value(&self, a: &Vector3<f64>) -> hfmc_core::Result<f64> {
        let p = self.radial(a);
        Ok((p.norm_squared() - self.radius * self.radius) / (2.0 * self.radius))
    }
    fn gradient(&self, a: &Vector3<f64>) -> hfmc_core::Result<Vector3<f64>> {
        Ok(self.radial(a) / self.radius)
    }
    fn hessian(&self, _a: &Vector3<f64>) -> hfmc_core::Result<Matrix3<f64>> {
        Ok((Matrix3::identity() - self.axis * self.axis.transpose()) / self.radius)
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

/// The plane through `point` with unit normal `normal` as an implicit surface
/// `ψ = n·(a − p)` (for a point tool: `PointOnSurface` on a table).
#[derive(Clone, Debug)]
pub struct Plane {
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
}

impl ImplicitSurface for Plane {
    fn value(&self, a: &Vector3<f64>) -> hfmc_core::Result<f64> {
        Ok(self.normal.dot(&(a - self.point)))
    }
    fn gradient(&self, _a: &Vector3<f64>) -> hfmc_core::Result<Vector3<f64>> {
        Ok(self.normal)
    }
    fn hessian(&self, _a: &Vector3<f64>) -> hfmc_core::Result<Matrix3<f64>> {
        Ok(Matrix3::zeros())
    }
}
