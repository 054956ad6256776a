//! Reference trajectories of a tool pose `g_d(t) = (a_d(t), R_d(t))` with its body twist
//! `V_d` and the time derivative `V̇_d` of that twist.
//!
//! [`PolishSphereReference`] is the paper's polishing path (§10.2, eqs. (53)–(55)) as
//! pinned down by `docs/polish-sphere.md` §3: three great-circle arcs on the sphere, the
//! disc axis `z_E` along the outward normal, the disc spinning at `ω_{3,d}` about it.
//!
//! # Conventions
//!
//! Twists are body twists `V = (v, ω)` in the coordinates of the moving frame, `v = Rᵀȧ`,
//! `ω = (RᵀṘ)^∨` (as `hfmc_core::algorithms::frame_jacobian`: `V = J q̇`). `V̇` is the plain
//! time derivative of the components of `V`, so that `V̇ = J q̈ + J̇ q̇`.

use std::f64::consts::{FRAC_PI_2, PI};

use hfmc_core::spatial::{Motion, Se3, axis_angle};
use nalgebra::{Matrix3, Vector3};

use crate::error::Result;

/// One sample of a pose reference: the pose, its body twist and the twist's time derivative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSample {
    /// `g_d = world_from_tool`: `rot = R_d`, `trans = a_d`.
    pub pose: Se3,
    /// Body twist `V_d = (R_dᵀ ȧ_d, (R_dᵀ Ṙ_d)^∨)`.
    pub twist: Motion,
    /// `V̇_d`, the time derivative of the components of [`twist`](Self::twist).
    pub twist_dot: Motion,
}

/// A time-parametrised reference of a tool pose.
pub trait PoseReference {
    /// The reference at time `t`. Implementations must not allocate and must return an
    /// error (never panic) for a non-finite `t`.
    fn eval(&self, t: f64) -> Result<PoseSample>;

    /// Times, strictly increasing, at which the reference is not smooth (a right-hand side
    /// built from it should be restarted there). Empty by default.
    fn breakpoints(&self) -> &[f64] {
        &[]
    }
}

impl<T: PoseReference + ?Sized> PoseReference for &T {
    fn eval(&self, t: f64) -> Result<PoseSample> {
        (**self).eval(t)
    }

    fn breakpoints(&self) -> &[f64] {
        (**self).breakpoints()
    }
}

impl<T: PoseReference + ?Sized> PoseReference for Box<T> {
    fn eval(&self, t: f64) -> Result<PoseSample> {
        (**self).eval(t)
    }

    fn breakpoints(&self) -> &[f64] {
        (**self).breakpoints()
    }
}

impl<T: PoseReference + ?Sized> PoseReference for std::sync::Arc<T> {
    fn eval(&self, t: f64) -> Result<PoseSample> {
        (**self).eval(t)
    }

    fn breakpoints(&self) -> &[f64] {
        (**self).breakpoints()
    }
}

/// The paper's disc spin rate `ω_{3,d}` = 10 revolutions per second (rad/s).
pub const PAPER_SPIN_RATE: f64 = 2.0 * PI * 10.0;

/// The corners of the polishing path (s): the arcs meet there, the velocity of the contact
/// point vanishes, and the reference's jerk jumps.
pub const POLISH_CORNER_TIMES: [f64; 2] = [1.0, 2.0];

/// Duration of the polishing path (s): three arcs of one second each.
pub const POLISH_DURATION: f64 = 3.0;

/// The path parameter of eq. (53) on one arc, as a function of the time `τ ∈ [0, 1]` since
/// the arc's start: `σ(τ) = π/2·τ − ¼ sin 2πτ`, with `σ̇` and `σ̈`. The paper's
/// `s(t) = π/2·t − ¼ sin 2πt` is `s(t) = i·π/2 + σ(t − i)` on arc `i` (`i = 0, 1, 2`), since
/// `sin 2πt` is 1-periodic; evaluating it through `τ` keeps full relative precision of the
/// arc angle.
#[inline]
pub fn arc_parameter(tau: f64) -> (f64, f64, f64) {
    let (sn, cs) = (2.0 * PI * tau).sin_cos();
    (
        FRAC_PI_2 * tau - 0.25 * sn,
        FRAC_PI_2 * (1.0 - cs),
        PI * PI * sn,
    )
}

/// The paper's `s(t) = π/2·t − ¼ sin 2πt` with `ṡ` and `s̈`, for any real `t` (not clamped).
#[inline]
pub fn path_parameter(t: f64) -> (f64, f64, f64) {
    let (sn, cs) = (2.0 * PI * t).sin_cos();
    (
        FRAC_PI_2 * t - 0.25 * sn,
        FRAC_PI_2 * (1.0 - cs),
        PI * PI * sn,
    )
}

/// One great-circle arc of the polishing path.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ArcSegment {
    /// Fixed axis `k` (world) about which the contact normal turns.
    axis: Vector3<f64>,
    /// `R_transport(t_arc)`: the orientation at the arc's start without the spin.
    transport: Matrix3<f64>,
    /// Outward normal at the arc's start, `R_transport e3`.
    start_normal: Vector3<f64>,
    /// `κ0 = R_transportᵀ k`: the arc axis in the de-spun tool frame (lies in its xy-plane).
    kappa0: Vector3<f64>,
}

impl ArcSegment {
    fn new(axis: Vector3<f64>, transport: Matrix3<f64>) -> Self {
        Self {
            axis,
            transport,
            start_normal: transport.column(2).into_owned(),
            kappa0: transport.transpose() * axis,
        }
    }
}

/// The polishing reference of the paper (§10.2; `docs/polish-sphere.md` §3).
///
/// **Position** (eq. (53)): `a_d(t) = a0 + r n(t)` with the outward unit normal `n(t)`
/// running along three great-circle arcs of one second each — top `a0 + r e_z` →
/// `a0 − r e_x` → `a0 − r e_y` → top — with the path parameter
/// `s(t) = π/2·t − ¼ sin 2πt` (so `ṡ = s̈ = 0` at `t = 0, 1, 2, 3`: the contact point stops
/// at the corners).
///
/// **Orientation**: the solution of `Ṙ_d = R_d ω̂_d`, `R_d(0) = I` (eq. (55)) with
/// `ω_d = (−v_{2,d}/r, v_{1,d}/r, ω_{3,d})`, `v_d = R_dᵀ ȧ_d` (eq. (54) with the spec's
/// `1/r`). It is evaluated in closed form: on arc `i` (`t_arc = i`, axes `k = −e_y, +e_z,
/// −e_x`)
///
/// `R_d(t) = Rot(k, s(t) − s(t_arc)) · R_transport(t_arc) · Rot_z(ω_{3,d} t)`,
///
/// where `R_transport(t_arc)` is the same product without the spin at the arc's start
/// (`I`, `Rot(−e_y, π/2)`, `Rot(e_z, π/2)·Rot(−e_y, π/2)`). So `R_d e3 = n`: the disc lies
/// tangent to the sphere.
///
/// **Twist** (derived, not differenced): with `κ = R_dᵀ k` (the arc axis in tool
/// coordinates; `κ ⊥ e3` because `k ⊥ n`),
///
/// - `v_d = r ṡ κ × e3`, `ω_d = ṡ κ + ω_{3,d} e3`;
/// - `κ̇ = ω_{3,d} κ × e3` (as `κ̇ = κ × ω_d` and `κ × κ = 0`), hence
///   `v̇_d = r s̈ κ × e3 − r ṡ ω_{3,d} κ`, `ω̇_d = s̈ κ + ṡ ω_{3,d} κ × e3`.
///
/// One checks `ω_{1,d} = ṡ κ1 = −v_{2,d}/r`, `ω_{2,d} = ṡ κ2 = v_{1,d}/r`: the closed form
/// solves (55). At the corners `ṡ = s̈ = 0` on both sides, so `g_d`, `V_d` and `V̇_d` are
/// continuous there; only the jerk jumps (the arc axis `k` changes). See
/// [`corner_times`](Self::corner_times).
///
/// **Outside `[0, 3]`** the path parameter is held constant (`s = 0` before, `s = 3π/2`
/// after): the contact point stays at the top of the sphere and the tool keeps its
/// orientation **except for the spin**, which goes on at `ω_{3,d}`,
/// `R_d(t) = R_d(t_end) Rot_z(ω_{3,d}(t − t_end))`. This is (55) continued with `ȧ_d = 0`, so
/// `V_d = (0, ω_{3,d} e3)` and `V̇_d = 0` there and `V_d` stays continuous at `t = 0` and
/// `t = 3` (a frozen pose would make the spin jump to zero). With `spin_rate = 0` the pose
/// is constant outside `[0, 3]`.
#[derive(Clone, Debug, PartialEq)]
pub struct PolishSphereReference {
    center: Vector3<f64>,
    radius: f64,
    spin_rate: f64,
    arcs: [ArcSegment; 3],
}

impl Default for PolishSphereReference {
    fn default() -> Self {
        Self::paper()
    }
}

impl PolishSphereReference {
    /// The path on the sphere of `center` and `radius` (> 0), the disc spinning at
    /// `spin_rate` (rad/s, any finite value, 0 allowed) about its axis.
    pub fn new(center: Vector3<f64>, radius: f64, spin_rate: f64) -> Result<Self> {
        hfmc_core::error::check_finite("sphere center", center.as_slice())?;
        if !(radius.is_finite() && radius > 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "sphere radius".into(),
                reason: format!("must be finite and > 0, got {radius}"),
            }
            .into());
        }
        if !spin_rate.is_finite() {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "spin rate".into(),
                reason: format!("must be finite, got {spin_rate}"),
            }
            .into());
        }
        // R_transport at the arc starts, exactly: I, Rot(−e_y, π/2), Rot(e_z, π/2)·Rot(−e_y, π/2).
        let t1 = Matrix3::identity();
        let t2 = Matrix3::new(0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
        let t3 = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
        Ok(Self {
            center,
            radius,
            spin_rate,
            arcs: [
                ArcSegment::new(-Vector3::y(), t1),
                ArcSegment::new(Vector3::z(), t2),
                ArcSegment::new(-Vector3::x(), t3),
            ],
        })
    }

    /// The paper's reference: sphere centre `(1, 0, 0.2)` m, radius 0.4 m, spin
    /// `2π·10` rad/s ([`PAPER_SPIN_RATE`]).
    pub fn paper() -> Self {
        Self::new(Vector3::new(1.0, 0.0, 0.2), 0.4, PAPER_SPIN_RATE)
            .expect("the paper's reference parameters are valid")
    }

    /// Sphere centre `a0`.
    pub fn center(&self) -> Vector3<f64> {
        self.center
    }

    /// Sphere radius `r`.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Disc spin rate `ω_{3,d}` (rad/s).
    pub fn spin_rate(&self) -> f64 {
        self.spin_rate
    }

    /// The corners `[1.0, 2.0]` s, where the arcs meet: the reference is `C²` there but
    /// its jerk jumps, so an integrator of a right-hand side built from it must restart.
    pub fn corner_times(&self) -> [f64; 2] {
        POLISH_CORNER_TIMES
    }

    /// The time span `(0, 3)` s of the path (outside it see the type's docs).
    pub fn time_span(&self) -> (f64, f64) {
        (0.0, POLISH_DURATION)
    }

    /// The fixed world axis `k` of arc `i` (0, 1, 2): `−e_y`, `+e_z`, `−e_x`.
    ///
    /// # Panics
    /// If `i > 2`.
    pub fn arc_axis(&self, i: usize) -> Vector3<f64> {
        self.arcs[i].axis
    }

    /// `R_transport(t_arc)` of arc `i` (0, 1, 2): the orientation at the arc's start
    /// without the spin.
    ///
    /// # Panics
    /// If `i > 2`.
    pub fn arc_transport(&self, i: usize) -> Matrix3<f64> {
        self.arcs[i].transport
    }

    /// The arc, the arc-local angle `σ = s(t) − s(t_arc)` and its first two derivatives
    /// (zero outside `[0, 3]`).
    #[inline]
    fn locate(t: f64) -> (usize, f64, f64, f64) {
        if t <= 0.0 {
            (0, 0.0, 0.0, 0.0)
        } else if t >= POLISH_DURATION {
            // σ(1) = π/2 up to the rounding of sin 2π; use the exact value.
            (2, FRAC_PI_2, 0.0, 0.0)
        } else {
            let i = (t.floor() as usize).min(2);
            let (s, sd, sdd) = arc_parameter(t - i as f64);
            (i, s, sd, sdd)
        }
    }
}

impl PoseReference for PolishSphereReference {
    /// The closed form of the type's docs. Allocation-free.
    fn eval(&self, t: f64) -> Result<PoseSample> {
        hfmc_core::error::check_finite("t", &[t])?;
        let (i, sigma, sd, sdd) = Self::locate(t);
        let arc = &self.arcs[i];
        let r = self.radius;
        let w3 = self.spin_rate;
        let rk = axis_angle(&arc.axis, sigma);
        let (sp, cp) = (w3 * t).sin_cos();
        let spin = Matrix3::new(cp, -sp, 0.0, sp, cp, 0.0, 0.0, 0.0, 1.0);
        let rot = rk * arc.transport * spin;
        let trans = self.center + (rk * arc.start_normal) * r;
        // κ = R_dᵀ k = Rot_z(−ω3 t) κ0
        let k0 = arc.kappa0;
        let kappa = Vector3::new(cp * k0.x + sp * k0.y, -sp * k0.x + cp * k0.y, k0.z);
        let kxe3 = Vector3::new(kappa.y, -kappa.x, 0.0);
        let twist = Motion::new(kxe3 * (r * sd), kappa * sd + Vector3::new(0.0, 0.0, w3));
        let twist_dot = Motion::new(
            kxe3 * (r * sdd) - kappa * (r * sd * w3),
            kappa * sdd + kxe3 * (sd * w3),
        );
        Ok(PoseSample {
            pose: Se3::new(rot, trans),
            twist,
            twist_dot,
        })
    }

    /// [`POLISH_CORNER_TIMES`].
    fn breakpoints(&self) -> &[f64] {
        &POLISH_CORNER_TIMES
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transports_are_the_products_of_the_spec() {
        let r = PolishSphereReference::paper();
        let t2 = axis_angle(&-Vector3::y(), FRAC_PI_2);
        let t3 = axis_angle(&Vector3::z(), FRAC_PI_2) * t2;
        assert!((r.arc_transport(1) - t2).norm() < 1e-15);
        assert!((r.arc_transport(2) - t3).norm() < 1e-15);
        // the transport of arc i+1 is where arc i ends
        for i in 0..2 {
            let end = axis_angle(&r.arc_axis(i), FRAC_PI_2) * r.arc_transport(i);
            assert!((end - r.arc_transport(i + 1)).norm() < 1e-15);
        }
        let end = axis_angle(&r.arc_axis(2), FRAC_PI_2) * r.arc_transport(2);
        assert!((end * Vector3::z() - Vector3::z()).norm() < 1e-15);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(PolishSphereReference::new(Vector3::zeros(), 0.0, 1.0).is_err());
        assert!(PolishSphereReference::new(Vector3::zeros(), 1.0, f64::NAN).is_err());
        assert!(
            PolishSphereReference::new(Vector3::new(f64::INFINITY, 0.0, 0.0), 1.0, 1.0).is_err()
        );
        assert!(PolishSphereReference::paper().eval(f64::NAN).is_err());
    }
}
