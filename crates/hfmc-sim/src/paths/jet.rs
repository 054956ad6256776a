//! Second-order jets: a value with its first two time derivatives, and the operations the
//! paths need (sums, products, dot and cross products, normalisation, sine and cosine).
//! Every path builds its pose from jets, so `V_d` and `V̇_d` are exact derivatives of
//! `g_d` (no differencing), and [`frame_sample`] turns the jets of a contact point, a unit
//! normal and a spin angle into a [`PoseSample`].

use nalgebra::{Matrix3, Vector3};

use hfmc_core::spatial::{Motion, Se3};

use crate::error::Result;
use crate::reference::PoseSample;

/// A scalar `x(t)` with `ẋ`, `ẍ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet {
    /// `x`.
    pub v: f64,
    /// `ẋ`.
    pub d: f64,
    /// `ẍ`.
    pub dd: f64,
}

impl Jet {
    /// `(x, ẋ, ẍ)`.
    pub fn new(v: f64, d: f64, dd: f64) -> Self {
        Self { v, d, dd }
    }

    /// A constant.
    pub fn constant(v: f64) -> Self {
        Self::new(v, 0.0, 0.0)
    }

    /// `(sin x, cos x)` with their derivatives.
    pub fn sin_cos(self) -> (Jet, Jet) {
        let (s, c) = self.v.sin_cos();
        let d2 = self.d * self.d;
        (
            Jet::new(s, c * self.d, c * self.dd - s * d2),
            Jet::new(c, -s * self.d, -s * self.dd - c * d2),
        )
    }

    /// `f(x)` for `f` with value, first and second derivative `(f, f', f'')` at `x`.
    pub fn chain(self, f: f64, f1: f64, f2: f64) -> Jet {
        Jet::new(f, f1 * self.d, f2 * self.d * self.d + f1 * self.dd)
    }

    /// `a · x`.
    pub fn times(self, o: Jet) -> Jet {
        Jet::new(
            self.v * o.v,
            self.d * o.v + self.v * o.d,
            self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        )
    }
}

/// A 3-vector `x(t)` with `ẋ`, `ẍ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet3 {
    /// `x`.
    pub v: Vector3<f64>,
    /// `ẋ`.
    pub d: Vector3<f64>,
    /// `ẍ`.
    pub dd: Vector3<f64>,
}

impl Jet3 {
    /// `(x, ẋ, ẍ)`.
    pub fn new(v: Vector3<f64>, d: Vector3<f64>, dd: Vector3<f64>) -> Self {
        Self { v, d, dd }
    }

    /// A constant vector.
    pub fn constant(v: Vector3<f64>) -> Self {
        Self::new(v, Vector3::zeros(), Vector3::zeros())
    }

    /// `x + y`.
    pub fn plus(self, o: Jet3) -> Jet3 {
        Jet3::new(self.v + o.v, self.d + o.d, self.dd + o.dd)
    }

    /// `x − y`.
    pub fn minus(self, o: Jet3) -> Jet3 {
        Jet3::new(self.v - o.v, self.d - o.d, self.dd - o.dd)
    }

    /// `s(t) x(t)`.
    pub fn scale(self, s: Jet) -> Jet3 {
        Jet3::new(
            self.v * s.v,
            self.d * s.v + self.v * s.d,
            self.dd * s.v + self.d * (2.0 * s.d) + self.v * s.dd,
        )
    }

    /// `x · y`.
    pub fn dot(self, o: Jet3) -> Jet {
        Jet::new(
            self.v.dot(&o.v),
            self.d.dot(&o.v) + self.v.dot(&o.d),
            self.dd.dot(&o.v) + 2.0 * self.d.dot(&o.d) + self.v.dot(&o.dd),
        )
    }

    /// `x × y`.
    pub fn cross(self, o: Jet3) -> Jet3 {
        Jet3::new(
            self.v.cross(&o.v),
            self.d.cross(&o.v) + self.v.cross(&o.d),
            self.dd.cross(&o.v) + self.d.cross(&o.d) * 2.0 + self.v.cross(&o.dd),
        )
    }

    /// `x / |x|` (fails near `x = 0`: `what` names the vector in the error).
    pub fn normalize(self, what: &str) -> Result<Jet3> {
        let rho = self.dot(self);
        if rho.v.is_nan() || rho.v <= 1e-24 || !rho.v.is_finite() {
            return Err(hfmc_core::Error::InvalidParameter {
                what: what.to_string(),
                reason: format!("has (near) zero length {}", rho.v.sqrt()),
            }
            .into());
        }
        // f(ρ) = ρ^{-1/2}, f' = −½ ρ^{-3/2}, f'' = ¾ ρ^{-5/2}
        let f = 1.0 / rho.v.sqrt();
        let inv = rho.chain(f, -0.5 * f / rho.v, 0.75 * f / (rho.v * rho.v));
        Ok(self.scale(inv))
    }
}

/// The pose sample of the frame `R = [x y z]`, `z = normal`, `x` = `heading` projected on
/// the plane normal to `z` and turned about `z` by `spin`, with origin `position`:
///
/// - `x0 = normalize(h − (h·z) z)`, `y0 = z × x0`, `x = cos φ x0 + sin φ y0`, `y = z × x`;
/// - `V = (v, ω)` with `v = Rᵀ ȧ = (x·ȧ, y·ȧ, z·ȧ)` and `ω = (RᵀṘ)^∨ = (z·ẏ, x·ż, y·ẋ)`;
/// - `V̇` their exact time derivatives (`v̇ = Ṙᵀȧ + Rᵀä`, `ω̇ = (ż·ẏ + z·ÿ, …)`).
///
/// `normal` must be a unit-vector jet. Fails when `heading` is (nearly) parallel to the normal.
pub fn frame_sample(
    position: Jet3,
    normal: Jet3,
    heading: &Vector3<f64>,
    spin: Jet,
) -> Result<PoseSample> {
    let z = normal;
    let h = Jet3::constant(*heading);
    let x0 = h
        .minus(z.scale(h.dot(z)))
        .normalize("heading projected on the tangent plane")?;
    let y0 = z.cross(x0);
    let (s, c) = spin.sin_cos();
    let x = x0.scale(c).plus(y0.scale(s));
    let y = z.cross(x);
    Ok(frame_from_axes(position, x, y, z))
}

/// The pose sample of `R = [x y z]` (orthonormal jets) at `position`.
pub fn frame_from_axes(a: Jet3, x: Jet3, y: Jet3, z: Jet3) -> PoseSample {
    let rot = Matrix3::from_columns(&[x.v, y.v, z.v]);
    let v = Vector3::new(x.v.dot(&a.d), y.v.dot(&a.d), z.v.dot(&a.d));
    let vd = Vector3::new(
        x.d.dot(&a.d) + x.v.dot(&a.dd),
        y.d.dot(&a.d) + y.v.dot(&a.dd),
        z.d.dot(&a.d) + z.v.dot(&a.dd),
    );
    let w = Vector3::new(z.v.dot(&y.d), x.v.dot(&z.d), y.v.dot(&x.d));
    let wd = Vector3::new(
        z.d.dot(&y.d) + z.v.dot(&y.dd),
        x.d.dot(&z.d) + x.v.dot(&z.dd),
        y.d.dot(&x.d) + y.v.dot(&x.dd),
    );
    PoseSample {
        pose: Se3::new(rot, a.v),
        twist: Motion::new(v, w),
        twist_dot: Motion::new(vd, wd),
    }
}
