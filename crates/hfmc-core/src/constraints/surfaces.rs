//! Ready-made implicit surfaces for [`PointOnSurface`](super::PointOnSurface): a sphere, an
//! infinite circular cylinder and a ring torus.
//!
//! Each `ψ` is written as `(s² − r²)/(2r)` with `s` the distance from a core set (the centre,
//! the axis, the core circle) and `r` the radius about it, so that on the surface `ψ = 0`,
//! `|∇ψ| = 1`, and along the outward normal `ψ(a₀ + t n) = t + t²/(2r)`: ψ is the signed
//! distance to first order, positive outside (where the tool is), with the surface's
//! curvature `1/r` as its Hessian's normal-plane eigenvalue. Value, gradient and Hessian are
//! analytic.

use nalgebra::{Matrix3, Vector3};

use super::point_on_surface::ImplicitSurface;
use super::{check_positive, check_vec3};
use crate::error::{Error, Result};

/// A sphere as an implicit surface, `ψ(a) = (|a − c|² − r²)/(2r)` (so `|∇ψ| = 1` on it).
#[derive(Clone, Debug)]
pub struct Sphere {
    /// Centre.
    pub center: Vector3<f64>,
    /// Radius.
    pub radius: f64,
}

impl ImplicitSurface for Sphere {
    fn value(&self, a: &Vector3<f64>) -> Result<f64> {
        let r = self.radius;
        Ok(((a - self.center).norm_squared() - r * r) / (2.0 * r))
    }
    fn gradient(&self, a: &Vector3<f64>) -> Result<Vector3<f64>> {
        Ok((a - self.center) / self.radius)
    }
    fn hessian(&self, _a: &Vector3<f64>) -> Result<Matrix3<f64>> {
        Ok(Matrix3::identity() / self.radius)
    }
    fn parameters(&self) -> Vec<(String, String)> {
        vec![
            ("surface".into(), "sphere".into()),
            ("center".into(), format!("{:?}", self.center.as_slice())),
            ("radius".into(), self.radius.to_string()),
        ]
    }
}

/// A unit axis from a finite, non-zero vector ([`Error::InvalidParameter`] otherwise).
fn unit_axis(what: &str, axis: &Vector3<f64>) -> Result<Vector3<f64>> {
    check_vec3(what, axis)?;
    let n = axis.norm();
    if n < 1e-12 {
        return Err(Error::InvalidParameter {
            what: what.to_string(),
            reason: format!("must be a non-zero vector, got {:?}", axis.as_slice()),
        });
    }
    Ok(axis / n)
}

/// An infinite circular cylinder of radius `r` about the line through `point` along the
/// unit `axis` `u`: with `P = I − u uᵀ` and `d = a − point`,
///
/// `ψ(a) = (|P d|² − r²)/(2r)`, `∇ψ = P d / r`, `∇²ψ = P / r`,
///
/// smooth everywhere, `ψ > 0` outside (the tool presses on the outer wall).
#[derive(Clone, Debug, PartialEq)]
pub struct Cylinder {
    point: Vector3<f64>,
    axis: Vector3<f64>,
    radius: f64,
}

impl Cylinder {
    /// The cylinder through `point` along `axis` (normalised) of radius `radius`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`]: a non-finite `point` or `axis`, a zero `axis`, or a
    /// `radius` that is not finite and > 0.
    pub fn new(point: Vector3<f64>, axis: Vector3<f64>, radius: f64) -> Result<Self> {
        check_vec3("cylinder point", &point)?;
        let axis = unit_axis("cylinder axis", &axis)?;
        check_positive("cylinder radius", radius)?;
        Ok(Self {
            point,
            axis,
            radius,
        })
    }

    /// A point of the axis.
    pub fn point(&self) -> Vector3<f64> {
        self.point
    }

    /// The unit axis.
    pub fn axis(&self) -> Vector3<f64> {
        self.axis
    }

    /// The radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// `P d`: the part of `a − point` orthogonal to the axis.
    fn radial(&self, a: &Vector3<f64>) -> Vector3<f64> {
        let d = a - self.point;
        d - self.axis * self.axis.dot(&d)
    }
}

impl ImplicitSurface for Cylinder {
    fn value(&self, a: &Vector3<f64>) -> Result<f64> {
        let r = self.radius;
        Ok((self.radial(a).norm_squared() - r * r) / (2.0 * r))
    }
    fn gradient(&self, a: &Vector3<f64>) -> Result<Vector3<f64>> {
        Ok(self.radial(a) / self.radius)
    }
    fn hessian(&self, _a: &Vector3<f64>) -> Result<Matrix3<f64>> {
        let u = self.axis;
        Ok((Matrix3::identity() - u * u.transpose()) / self.radius)
    }
    fn parameters(&self) -> Vec<(String, String)> {
        vec![
            ("surface".into(), "cylinder".into()),
            ("point".into(), format!("{:?}", self.point.as_slice())),
            ("axis".into(), format!("{:?}", self.axis.as_slice())),
            ("radius".into(), self.radius.to_string()),
        ]
    }
}

/// A ring torus: the tube of radius `minor` (`r`) about the circle of radius `major` (`R`)
/// centred at `center` in the plane normal to the unit `axis` `u`, `0 < r < R`. With
/// `d = a − center`, `h = u·d`, `p = P d` (`P = I − u uᵀ`), `ρ = |p|` and
/// `s² = (ρ − R)² + h² = |d|² − 2Rρ + R²` (the squared distance from the core circle),
///
/// `ψ(a) = (s² − r²)/(2r)`, `∇ψ = (d − R p/ρ)/r`,
/// `∇²ψ = (I − (R/ρ)(P − p pᵀ/ρ²))/r`.
///
/// ψ is smooth wherever `ρ > 0`, which holds on the surface and within `R − r` of it; on the
/// axis itself (`ρ = 0`, inside the hole, ψ > 0) the gradient and Hessian are undefined and
/// are an [`Error::Constraint`].
#[derive(Clone, Debug, PartialEq)]
pub struct Torus {
    center: Vector3<f64>,
    axis: Vector3<f64>,
    major: f64,
    minor: f64,
}

impl Torus {
    /// The torus about `axis` (normalised) through `center`, core radius `major`, tube
    /// radius `minor`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`]: a non-finite `center` or `axis`, a zero `axis`, a radius
    /// that is not finite and > 0, or `minor ≥ major` (a horn or spindle torus, which
    /// crosses its own axis).
    pub fn new(center: Vector3<f64>, axis: Vector3<f64>, major: f64, minor: f64) -> Result<Self> {
        check_vec3("torus center", &center)?;
        let axis = unit_axis("torus axis", &axis)?;
        check_positive("torus major radius", major)?;
        check_positive("torus minor radius", minor)?;
        if minor >= major {
            return Err(Error::InvalidParameter {
                what: "torus minor radius".into(),
                reason: format!(
                    "must be smaller than the major radius {major} (a ring torus), got {minor}"
                ),
            });
        }
        Ok(Self {
            center,
            axis,
            major,
            minor,
        })
    }

    /// The centre.
    pub fn center(&self) -> Vector3<f64> {
        self.center
    }

    /// The unit axis.
    pub fn axis(&self) -> Vector3<f64> {
        self.axis
    }

    /// Radius of the core circle `R`.
    pub fn major(&self) -> f64 {
        self.major
    }

    /// Radius of the tube `r`.
    pub fn minor(&self) -> f64 {
        self.minor
    }

    /// `(d, p, ρ)`, refusing a point on the axis where ψ is not differentiable.
    fn split(&self, a: &Vector3<f64>) -> Result<(Vector3<f64>, Vector3<f64>, f64)> {
        let d = a - self.center;
        let p = d - self.axis * self.axis.dot(&d);
        let rho = p.norm();
        // below this, R/ρ amplifies the round-off of p beyond 1e-4 relative
        if rho.is_nan() || rho <= 1e-12 * self.major {
            return Err(Error::Constraint {
                constraint: "point_on_surface".into(),
                reason: format!(
                    "the point {:?} lies on the torus axis, where ψ is not differentiable",
                    a.as_slice()
                ),
            });
        }
        Ok((d, p, rho))
    }
}

impl ImplicitSurface for Torus {
    fn value(&self, a: &Vector3<f64>) -> Result<f64> {
        let d = a - self.center;
        let h = self.axis.dot(&d);
        let rho = (d - self.axis * h).norm();
        let (big, r) = (self.major, self.minor);
        let s2 = (rho - big).powi(2) + h * h;
        Ok((s2 - r * r) / (2.0 * r))
    }
    fn gradient(&self, a: &Vector3<f64>) -> Result<Vector3<f64>> {
        let (d, p, rho) = self.split(a)?;
        Ok((d - p * (self.major / rho)) / self.minor)
    }
    fn hessian(&self, a: &Vector3<f64>) -> Result<Matrix3<f64>> {
        let (_, p, rho) = self.split(a)?;
        let u = self.axis;
        let proj = Matrix3::identity() - u * u.transpose();
        let bend = (proj - p * p.transpose() / (rho * rho)) * (self.major / rho);
        Ok((Matrix3::identity() - bend) / self.minor)
    }
    fn parameters(&self) -> Vec<(String, String)> {
        vec![
            ("surface".into(), "torus".into()),
            ("center".into(), format!("{:?}", self.center.as_slice())),
            ("axis".into(), format!("{:?}", self.axis.as_slice())),
            ("major".into(), self.major.to_string()),
            ("minor".into(), self.minor.to_string()),
        ]
    }
}
