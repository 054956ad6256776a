use nalgebra::Vector3;

use super::{Constraint, TwistMatrix, check_positive, check_vec3};
use crate::cone::WrenchCone;
use crate::error::{Error, Result};
use crate::spatial::{Motion, Se3};

/// A disc held flat on a plane (wiping a table): the origin of `K_E` on the plane through
/// `point` with unit normal `n`, the disc axis `z_E` along `n` (pointing away from the
/// surface, into the tool). m = 3:
///
/// `Ψ(g) = ( nᵀ(a − p0), nᵀ R e1, nᵀ R e2 )`, and on `Σ` (where `R e3 = n`)
/// `E_g` has rows `(e3ᵀ, 0)`, `(0, −e2ᵀ)`, `(0, e1ᵀ)`, constant in `K_E` (so `Ė_g = 0`),
/// used at every state as for [`DiscOnSphere`](super::DiscOnSphere).
/// `D = E_gᵀ λ` is the normal force `λ1` and the tilting moments `(λ3, −λ2)`; the pressure
/// centre stays on the disc (radius `rim_radius`) when `‖(λ2, λ3)‖ ≤ rim_radius · λ1`.
#[derive(Clone, Debug)]
pub struct DiscOnPlane {
    point: Vector3<f64>,
    normal: Vector3<f64>,
    rim_radius: f64,
    cone: WrenchCone,
}

impl DiscOnPlane {
    /// A disc of contact radius `rim_radius` on the plane through `point` with normal `normal`
    /// (normalised here).
    pub fn new(point: Vector3<f64>, normal: Vector3<f64>, rim_radius: f64) -> Result<Self> {
        check_vec3("plane point", &point)?;
        check_vec3("plane normal", &normal)?;
        check_positive("rim radius", rim_radius)?;
        let len = normal.norm();
        if len < 1e-12 {
            return Err(Error::InvalidParameter {
                what: "plane normal".into(),
                reason: "has zero length".into(),
            });
        }
        Ok(Self {
            point,
            normal: normal / len,
            rim_radius,
            cone: WrenchCone::disc_on_plane(rim_radius)?,
        })
    }

    /// A point of the plane.
    pub fn point(&self) -> Vector3<f64> {
        self.point
    }

    /// The unit normal.
    pub fn normal(&self) -> Vector3<f64> {
        self.normal
    }

    /// The disc's contact radius.
    pub fn rim_radius(&self) -> f64 {
        self.rim_radius
    }
}

impl Constraint for DiscOnPlane {
    fn name(&self) -> &str {
        "disc_on_plane"
    }

    fn dim(&self) -> usize {
        3
    }

    fn residual(&self, pose: &Se3, out: &mut [f64]) -> Result<()> {
        let n = &self.normal;
        out[0] = n.dot(&(pose.trans - self.point));
        out[1] = n.dot(&pose.rot.column(0));
        out[2] = n.dot(&pose.rot.column(1));
        Ok(())
    }

    fn jacobian(&self, _pose: &Se3, out: &mut TwistMatrix) -> Result<()> {
        out.as_mut_slice().fill(0.0);
        out[(0, 2)] = 1.0;
        out[(1, 4)] = -1.0;
        out[(2, 3)] = 1.0;
        Ok(())
    }

    fn jacobian_dot(&self, _pose: &Se3, _twist: &Motion, out: &mut TwistMatrix) -> Result<()> {
        out.as_mut_slice().fill(0.0);
        Ok(())
    }

    fn cone(&self) -> &WrenchCone {
        &self.cone
    }

    fn parameters(&self) -> Vec<(String, String)> {
        vec![
            ("point".into(), format!("{:?}", self.point.as_slice())),
            ("normal".into(), format!("{:?}", self.normal.as_slice())),
            ("rim_radius".into(), self.rim_radius.to_string()),
        ]
    }
}
