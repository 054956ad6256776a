//! The surfaces paths run on, and the contact of a task: a [`Constraint`] together with
//! the geometry of its surface (for paths, for the recorded gap and tilt).

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use hfmc_core::constraints::{
    Constraint, DiscOnPlane, DiscOnSphere, ImplicitSurface, PointOnSurface,
};
use hfmc_core::spatial::Se3;

use super::jet::Jet3;
use crate::error::{Error, Result};

/// A surface: a plane, a sphere or any implicit surface `ψ(a) = 0` (`ψ > 0` outside, on
/// the tool's side).
#[derive(Clone)]
pub enum Surface {
    /// The plane through `point` with unit `normal` (pointing to the tool's side).
    Plane {
        /// A point of the plane.
        point: Vector3<f64>,
        /// Unit normal.
        normal: Vector3<f64>,
    },
    /// The sphere of `center` and `radius` (outward normal).
    Sphere {
        /// Centre.
        center: Vector3<f64>,
        /// Radius.
        radius: f64,
    },
    /// Any implicit surface (normal `∇ψ/|∇ψ|`).
    Implicit(Arc<dyn ImplicitSurface>),
}

impl std::fmt::Debug for Surface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Plane { point, normal } => f
                .debug_struct("Plane")
                .field("point", point)
                .field("normal", normal)
                .finish(),
            Self::Sphere { center, radius } => f
                .debug_struct("Sphere")
                .field("center", center)
                .field("radius", radius)
                .finish(),
            Self::Implicit(_) => f.write_str("Implicit(..)"),
        }
    }
}

/// Relative step of the central difference of the Hessian along the velocity, used for the
/// third derivative of `ψ` in the normal's second derivative on implicit surfaces (exact
/// for quadrics, whose Hessian is constant; `O(δ²)` ≈ 1e-10 relative otherwise).
const HESSIAN_DIFF_STEP: f64 = 1e-5;

impl Surface {
    /// `ψ(a)`: the signed distance for planes and spheres, the user's function otherwise.
    pub fn value(&self, a: &Vector3<f64>) -> Result<f64> {
        Ok(match self {
            Self::Plane { point, normal } => normal.dot(&(a - point)),
            Self::Sphere { center, radius } => (a - center).norm() - radius,
            Self::Implicit(s) => s.value(a)?,
        })
    }

    /// `∇ψ(a)`.
    pub fn gradient(&self, a: &Vector3<f64>) -> Result<Vector3<f64>> {
        Ok(match self {
            Self::Plane { normal, .. } => *normal,
            Self::Sphere { center, .. } => {
                let d = a - center;
                d / d.norm()
            }
            Self::Implicit(s) => s.gradient(a)?,
        })
    }

    /// The distance of `a` from the surface along the normal (m): exact for planes and
    /// spheres (`|a − c| − r`), the first-order `ψ/|∇ψ|` for implicit surfaces.
    pub fn gap(&self, a: &Vector3<f64>) -> Result<f64> {
        match self {
            Self::Implicit(s) => Ok(s.value(a)? / s.gradient(a)?.norm()),
            _ => self.value(a),
        }
    }

    /// The unit normal at (or nearest to) `a`.
    pub fn normal(&self, a: &Vector3<f64>) -> Result<Vector3<f64>> {
        let g = self.gradient(a)?;
        let n = g.norm();
        if !(n > 1e-12 && n.is_finite()) {
            return Err(Error::Path {
                reason: format!("the surface's gradient vanishes at {:?}", a.as_slice()),
            });
        }
        Ok(g / n)
    }

    /// The point of the surface nearest to `p` (planes, spheres), or reached from `p` by
    /// Newton steps along the gradient (implicit surfaces, to `|ψ| ≤ 1e-14`).
    pub fn project(&self, p: &Vector3<f64>) -> Result<Vector3<f64>> {
        match self {
            Self::Plane { point, normal } => Ok(p - normal * normal.dot(&(p - point))),
            Self::Sphere { center, radius } => {
                let d = p - center;
                let n = d.norm();
                if n < 1e-12 {
                    return Err(Error::Path {
                        reason: "a waypoint at the sphere's centre has no projection".into(),
                    });
                }
                Ok(center + d * (radius / n))
            }
            Self::Implicit(s) => {
                let mut a = *p;
                for _ in 0..100 {
                    let v = s.value(&a)?;
                    if v.abs() <= 1e-14 {
                        return Ok(a);
                    }
                    let g = s.gradient(&a)?;
                    let g2 = g.norm_squared();
                    if g2.is_nan() || g2 <= 1e-24 {
                        break;
                    }
                    a -= g * (v / g2);
                }
                Err(Error::Path {
                    reason: format!(
                        "the waypoint {:?} could not be projected on the surface",
                        p.as_slice()
                    ),
                })
            }
        }
    }

    /// The jet of the unit normal along the motion `a` (a point jet on the surface).
    pub fn normal_jet(&self, a: &Jet3) -> Result<Jet3> {
        match self {
            Self::Plane { normal, .. } => Ok(Jet3::constant(*normal)),
            Self::Sphere { center, .. } => {
                a.minus(Jet3::constant(*center)).normalize("sphere normal")
            }
            Self::Implicit(s) => {
                let h = s.hessian(&a.v)?;
                let speed = a.d.norm();
                let third = if speed > 0.0 {
                    let u = a.d / speed;
                    let hp = s.hessian(&(a.v + u * HESSIAN_DIFF_STEP))?;
                    let hm = s.hessian(&(a.v - u * HESSIAN_DIFF_STEP))?;
                    ((hp - hm) / (2.0 * HESSIAN_DIFF_STEP)) * u * (speed * speed)
                } else {
                    Vector3::zeros()
                };
                let g = Jet3::new(s.gradient(&a.v)?, h * a.d, h * a.dd + third);
                g.normalize("surface gradient")
            }
        }
    }

    /// `∇²ψ(a)`.
    pub fn hessian(&self, a: &Vector3<f64>) -> Result<Matrix3<f64>> {
        Ok(match self {
            Self::Plane { .. } => Matrix3::zeros(),
            Self::Sphere { center, radius: _ } => {
                let d = a - center;
                let r = d.norm();
                let u = d / r;
                (Matrix3::identity() - u * u.transpose()) / r
            }
            Self::Implicit(s) => s.hessian(a)?,
        })
    }
}

/// How the contact constrains the tool's orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactKind {
    /// A disc: its axis `z` must lie along the surface normal (m = 3).
    Disc,
    /// A point: the orientation is free (m = 1); paths still align `z` with the normal.
    Point,
    /// A user's constraint.
    Custom,
}

/// The contact of a task: the constraint (what the dynamics and the controller use) and
/// its surface (what paths run on and what the record's gap and tilt are measured against).
#[derive(Clone)]
pub struct TaskConstraint {
    constraint: Arc<dyn Constraint>,
    surface: Surface,
    kind: ContactKind,
}

impl std::fmt::Debug for TaskConstraint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TaskConstraint")
            .field("constraint", &self.constraint.name())
            .field("surface", &self.surface)
            .field("kind", &self.kind)
            .finish()
    }
}

impl TaskConstraint {
    /// A disc on a sphere.
    pub fn disc_on_sphere(c: DiscOnSphere) -> Self {
        Self {
            surface: Surface::Sphere {
                center: c.center(),
                radius: c.radius(),
            },
            constraint: Arc::new(c),
            kind: ContactKind::Disc,
        }
    }

    /// A disc on a plane.
    pub fn disc_on_plane(c: DiscOnPlane) -> Self {
        Self {
            surface: Surface::Plane {
                point: c.point(),
                normal: c.normal(),
            },
            constraint: Arc::new(c),
            kind: ContactKind::Disc,
        }
    }

    /// The tool point on an implicit surface ([`PointOnSurface`]).
    pub fn point_on_surface(surface: Arc<dyn ImplicitSurface>) -> Self {
        Self {
            constraint: Arc::new(PointOnSurface::new(surface.clone())),
            surface: Surface::Implicit(surface),
            kind: ContactKind::Point,
        }
    }

    /// A constraint with its surface and kind (a binding that knows both).
    pub fn with_surface(
        constraint: Arc<dyn Constraint>,
        surface: Surface,
        kind: ContactKind,
    ) -> Self {
        Self {
            constraint,
            surface,
            kind,
        }
    }

    /// Any constraint with the surface its paths run on.
    pub fn custom(constraint: Arc<dyn Constraint>, surface: Surface) -> Self {
        Self {
            constraint,
            surface,
            kind: ContactKind::Custom,
        }
    }

    /// The constraint.
    pub fn constraint(&self) -> &Arc<dyn Constraint> {
        &self.constraint
    }

    /// Its surface.
    pub fn surface(&self) -> &Surface {
        &self.surface
    }

    /// The kind of contact.
    pub fn kind(&self) -> ContactKind {
        self.kind
    }

    /// `m`.
    pub fn dim(&self) -> usize {
        self.constraint.dim()
    }

    /// `(gap, axis_angle)` of the tool pose: the distance of the contact point from the
    /// surface (m) and the angle between the tool's `z` axis and the surface normal there
    /// (rad).
    pub fn drift(&self, pose: &Se3) -> Result<(f64, f64)> {
        let a = pose.trans;
        let gap = self.surface.gap(&a)?;
        let normal = match &self.surface {
            Surface::Sphere { center, .. } => {
                let d = a - center;
                d / d.norm()
            }
            s => s.normal(&a)?,
        };
        let z: Vector3<f64> = pose.rot.column(2).into_owned();
        Ok((gap, z.cross(&normal).norm().atan2(z.dot(&normal))))
    }
}
