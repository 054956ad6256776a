use nalgebra::Vector3;

use super::{Constraint, TwistMatrix, check_positive, check_vec3};
use crate::cone::WrenchCone;
use crate::error::{Error, Result};
use crate::spatial::{Motion, Se3};

/// An annular disc pressed on a sphere (paper §10.1, `docs/polish-sphere.md` §2): the
/// origin of `K_E` on the sphere, the disc axis `z_E` along the outward normal.
///
/// `Ψ(g) = ( (|a−a0|² − r²)/(2r), (a−a0)ᵀ R e1, (a−a0)ᵀ R e2 )` (eq. (51), scaled so that
/// `dΨ/dt = E_g V` on `Σ`), and `E_g` of eq. (52), rows `(e3ᵀ, 0)`, `(e1ᵀ, −r e2ᵀ)`,
/// `(e2ᵀ, r e1ᵀ)`, used at every state (constant in `K_E`, so `Ė_g = 0`). The disc touches
/// the convex sphere along its inner rim, so the wrench cone is
/// `‖(λ2, λ3)‖ ≤ tan α · λ1`, `sin α = rim radius / sphere radius`.
#[derive(Clone, Debug)]
pub struct DiscOnSphere {
    center: Vector3<f64>,
    radius: f64,
    rim_radius: f64,
    cone: WrenchCone,
}

impl DiscOnSphere {
    /// A disc whose contact rim has radius `rim_radius` on the sphere of `center`, `radius`.
    pub fn new(center: Vector3<f64>, radius: f64, rim_radius: f64) -> Result<Self> {
        check_vec3("sphere center", &center)?;
        check_positive("sphere radius", radius)?;
        check_positive("rim radius", rim_radius)?;
        if rim_radius >= radius {
            return Err(Error::InvalidParameter {
                what: "rim radius".into(),
                reason: format!(
                    "must be smaller than the sphere radius {radius}, got {rim_radius}"
                ),
            });
        }
        let sin_a = rim_radius / radius;
        let tan_a = sin_a / (1.0 - sin_a * sin_a).sqrt();
        Ok(Self {
            center,
            radius,
            rim_radius,
            cone: WrenchCone::disc_on_sphere(tan_a)?,
        })
    }

    /// The paper's sphere: centre (1, 0, 0.2) m, radius 0.4 m, rim radius 0.02 m.
    pub fn paper() -> Self {
        Self::new(Vector3::new(1.0, 0.0, 0.2), 0.4, 0.02).expect("valid paper sphere")
    }

    /// Sphere centre `a0`.
    pub fn center(&self) -> Vector3<f64> {
        self.center
    }

    /// Sphere radius `r`.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Radius of the disc's contact rim.
    pub fn rim_radius(&self) -> f64 {
        self.rim_radius
    }

    /// `tan α` of the wrench cone.
    pub fn tan_alpha(&self) -> f64 {
        let s = self.rim_radius / self.radius;
        s / (1.0 - s * s).sqrt()
    }
}

impl Constraint for DiscOnSphere {
    fn name(&self) -> &str {
        "disc_on_sphere"
    }

    fn dim(&self) -> usize {
        3
    }

    fn residual(&self, pose: &Se3, out: &mut [f64]) -> Result<()> {
        let d = pose.trans - self.center;
        let r = self.radius;
        out[0] = (d.norm_squared() - r * r) / (2.0 * r);
        out[1] = d.dot(&pose.rot.column(0));
        out[2] = d.dot(&pose.rot.column(1));
        Ok(())
    }

    fn jacobian(&self, _pose: &Se3, out: &mut TwistMatrix) -> Result<()> {
        let r = self.radius;
        out.as_mut_slice().fill(0.0);
        out[(0, 2)] = 1.0;
        out[(1, 0)] = 1.0;
        out[(1, 4)] = -r;
        out[(2, 1)] = 1.0;
        out[(2, 3)] = r;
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
            ("center".into(), format!("{:?}", self.center.as_slice())),
            ("radius".into(), self.radius.to_string()),
            ("rim_radius".into(), self.rim_radius.to_string()),
        ]
    }
}
