//! Great-circle arcs on a sphere with the tool's orientation transported along them
//! (`hfmc.paths.great_circles`): the family of the paper's reference (§10.2, (53)–(55)).

use std::f64::consts::TAU;

use nalgebra::{Matrix3, Vector3};

use super::jet::{Jet, Jet3, frame_from_axes};
use super::surface::{Surface, TaskConstraint};
use super::{Path, check_positive};
use crate::error::{Error, Result};
use crate::reference::{PAPER_SPIN_RATE, PoseReference, PoseSample};

#[derive(Clone, Copy, Debug)]
struct Arc {
    start: f64,
    axis: Vector3<f64>,
    angle: f64,
    /// Orientation at the arc's start without the spin.
    transport: Matrix3<f64>,
}

/// Arcs of great circles through points of a sphere ([`great_circles`]).
///
/// On arc `i` (axis `k_i = n_i × n_{i+1}/|·|`, angle `θ_i`, duration `T_i`) the contact
/// normal turns about `k_i` by `σ(τ) = θ_i (τ − sin(2πτ)/(2π))`, `τ = (t − t_i)/T_i` (the
/// paper's `s(t)`: rest to rest, `σ̇ = σ̈ = 0` at both ends), and
/// `R_d(t) = Rot(k_i, σ) · T_i · Rot_z(φ0 + ω3 t)` with `T_{i+1} = Rot(k_i, θ_i) T_i`, `T_0`
/// the initial orientation: the orientation is transported along the arcs
/// (`ω_d = (−v2/r, v1/r, ω3)`, eq. (55)) and spins at `ω3` about the normal. Outside the
/// span the contact point rests and the spin goes on.
#[derive(Clone, Debug)]
pub struct GreatCircles {
    center: Vector3<f64>,
    radius: f64,
    spin_rate: f64,
    spin0: f64,
    arcs: Vec<Arc>,
    breakpoints: Vec<f64>,
    duration: f64,
}

/// Arcs through `points` (projected radially on the sphere of `constraint`), arc `i`
/// lasting `arc_durations[i]` (one value: every arc), spinning at `spin_rate` (rad/s),
/// starting from the orientation `r0` (its `z` axis is set to the normal at the first
/// point: `r0` is rotated minimally onto it; `None`: the identity).
pub fn great_circles(
    constraint: &TaskConstraint,
    points: &[Vector3<f64>],
    arc_durations: &[f64],
    spin_rate: f64,
    r0: Option<Matrix3<f64>>,
) -> Result<GreatCircles> {
    let Surface::Sphere { center, radius } = constraint.surface() else {
        return Err(Error::Path {
            reason: "great circles need a sphere (DiscOnSphere)".into(),
        });
    };
    GreatCircles::new(*center, *radius, points, arc_durations, spin_rate, r0)
}

impl GreatCircles {
    /// See [`great_circles`].
    pub fn new(
        center: Vector3<f64>,
        radius: f64,
        points: &[Vector3<f64>],
        arc_durations: &[f64],
        spin_rate: f64,
        r0: Option<Matrix3<f64>>,
    ) -> Result<Self> {
        check_positive("sphere radius", radius)?;
        hfmc_core::error::check_finite("spin_rate", &[spin_rate])?;
        if points.len() < 2 {
            return Err(Error::Path {
                reason: format!("great circles need at least 2 points, got {}", points.len()),
            });
        }
        let k = points.len() - 1;
        if !(arc_durations.len() == 1 || arc_durations.len() == k) {
            return Err(hfmc_core::Error::DimensionMismatch {
                what: "arc_durations",
                expected: k,
                got: arc_durations.len(),
            }
            .into());
        }
        let normals: Vec<Vector3<f64>> = points
            .iter()
            .map(|p| {
                let d = p - center;
                let n = d.norm();
                if n < 1e-12 || !n.is_finite() {
                    Err(Error::Path {
                        reason: format!("point {:?} has no radial projection", p.as_slice()),
                    })
                } else {
                    Ok(d / n)
                }
            })
            .collect::<Result<_>>()?;
        let mut t0 = r0.unwrap_or_else(Matrix3::identity);
        hfmc_core::error::check_finite("r0", t0.as_slice())?;
        // rotate r0 minimally so that its z axis is the first normal
        let z: Vector3<f64> = t0.column(2).into_owned();
        let c = z.cross(&normals[0]);
        let s = c.norm();
        let angle = s.atan2(z.dot(&normals[0]));
        if s > 1e-15 {
            t0 = hfmc_core::spatial::axis_angle(&(c / s), angle) * t0;
        } else if angle > 1.0 {
            return Err(Error::Path {
                reason: "r0's z axis is opposite to the first normal".into(),
            });
        }
        let mut arcs = Vec::with_capacity(k);
        let mut t = 0.0;
        let mut transport = t0;
        for i in 0..k {
            let (n0, n1) = (normals[i], normals[i + 1]);
            let kx = n0.cross(&n1);
            let s = kx.norm();
            if s < 1e-9 {
                return Err(Error::Path {
                    reason: format!(
                        "points {i} and {} are equal or antipodal: no unique great circle",
                        i + 1
                    ),
                });
            }
            let dur = arc_durations[if arc_durations.len() == 1 { 0 } else { i }];
            check_positive("arc duration", dur)?;
            let axis = kx / s;
            let angle = s.atan2(n0.dot(&n1));
            arcs.push(Arc {
                start: t,
                axis,
                angle,
                transport,
            });
            transport = hfmc_core::spatial::axis_angle(&axis, angle) * transport;
            t += dur;
        }
        let breakpoints = arcs.iter().skip(1).map(|a| a.start).collect();
        Ok(Self {
            center,
            radius,
            spin_rate,
            spin0: 0.0,
            arcs,
            breakpoints,
            duration: t,
        })
    }

    /// The paper's reference (`docs/polish-sphere.md` §3): sphere `(1, 0, 0.2)`, `r = 0.4`,
    /// top → `a0 − r e_x` → `a0 − r e_y` → top, one second per arc, `R_d(0) = I`, spin
    /// `2π·10` rad/s. Equal to [`crate::reference::PolishSphereReference::paper`] to round-off (tested).
    pub fn paper() -> Self {
        let c = Vector3::new(1.0, 0.0, 0.2);
        let r = 0.4;
        let pts = [
            c + Vector3::z() * r,
            c - Vector3::x() * r,
            c - Vector3::y() * r,
            c + Vector3::z() * r,
        ];
        Self::new(c, r, &pts, &[1.0], PAPER_SPIN_RATE, None).expect("the paper's arcs are valid")
    }

    /// End time of arc `i`.
    fn arc_end(&self, i: usize) -> f64 {
        self.arcs.get(i + 1).map_or(self.duration, |a| a.start)
    }
}

/// `Rot(k, σ) u` as a jet, for a constant unit `k` and constant `u`.
fn rotate(k: &Vector3<f64>, u: &Vector3<f64>, sigma: Jet) -> Jet3 {
    let (sn, cs) = sigma.sin_cos();
    let kk = k * k.dot(u);
    let one_minus = Jet::new(1.0 - cs.v, -cs.d, -cs.dd);
    Jet3::constant(*u)
        .scale(cs)
        .plus(Jet3::constant(k.cross(u)).scale(sn))
        .plus(Jet3::constant(kk).scale(one_minus))
}

impl PoseReference for GreatCircles {
    /// Allocation-free.
    fn eval(&self, t: f64) -> Result<PoseSample> {
        hfmc_core::error::check_finite("t", &[t])?;
        let i = self
            .arcs
            .partition_point(|a| a.start <= t)
            .saturating_sub(1);
        let arc = &self.arcs[i];
        let (t_a, t_b) = (arc.start, self.arc_end(i));
        let dur = t_b - t_a;
        let sigma = if t <= 0.0 {
            Jet::constant(0.0)
        } else if t >= self.duration {
            Jet::constant(arc.angle)
        } else {
            let tau = (t - t_a) / dur;
            let (sn, cs) = (TAU * tau).sin_cos();
            let th = arc.angle;
            Jet::new(
                th * (tau - sn / TAU),
                th * (1.0 - cs) / dur,
                th * TAU * sn / (dur * dur),
            )
        };
        let cols: [Vector3<f64>; 3] = [
            arc.transport.column(0).into_owned(),
            arc.transport.column(1).into_owned(),
            arc.transport.column(2).into_owned(),
        ];
        let c0 = rotate(&arc.axis, &cols[0], sigma);
        let c1 = rotate(&arc.axis, &cols[1], sigma);
        let z = rotate(&arc.axis, &cols[2], sigma);
        let phi = Jet::new(self.spin0 + self.spin_rate * t, self.spin_rate, 0.0);
        let (s, c) = phi.sin_cos();
        let x = c0.scale(c).plus(c1.scale(s));
        let y = c1.scale(c).minus(c0.scale(s));
        let a = Jet3::constant(self.center).plus(z.scale(Jet::constant(self.radius)));
        Ok(frame_from_axes(a, x, y, z))
    }

    fn breakpoints(&self) -> &[f64] {
        &self.breakpoints
    }
}

impl Path for GreatCircles {
    fn duration(&self) -> f64 {
        self.duration
    }
}
