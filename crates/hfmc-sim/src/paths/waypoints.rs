//! Waypoints on a surface with a rest at each (`hfmc.paths.waypoints`).

use nalgebra::Vector3;

use super::jet::{Jet, Jet3, frame_sample};
use super::surface::{Surface, TaskConstraint};
use super::time_law::TimeLaw;
use super::{Path, check_positive};
use crate::error::{Error, Result};
use crate::reference::{PoseReference, PoseSample};

/// Options of [`waypoints`] (and [`super::raster()`]); the defaults are those of `docs/tasks.md`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaypointOptions {
    /// Peak speed of the contact point on each segment (m/s, default 0.05).
    pub speed: f64,
    /// Spin rate of the tool about the normal (rad/s, default 0).
    pub spin_rate: f64,
    /// Spin angle at `t = 0` (rad, default 0).
    pub spin0: f64,
    /// The direction the tool's `x` axis is projected from (default world x).
    pub heading: Vector3<f64>,
    /// Time law of each segment (default quintic).
    pub time_law: TimeLaw,
    /// How long the contact rests at each inner waypoint (s, default 0: it only stops).
    pub dwell: f64,
}

impl Default for WaypointOptions {
    fn default() -> Self {
        Self {
            speed: 0.05,
            spin_rate: 0.0,
            spin0: 0.0,
            heading: Vector3::x(),
            time_law: TimeLaw::Quintic,
            dwell: 0.0,
        }
    }
}

impl WaypointOptions {
    fn validate(&self) -> Result<()> {
        check_positive("speed", self.speed)?;
        hfmc_core::error::check_finite("spin_rate", &[self.spin_rate, self.spin0])?;
        hfmc_core::error::check_finite("heading", self.heading.as_slice())?;
        if self.heading.norm() < 1e-12 {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "heading".into(),
                reason: "has zero length".into(),
            }
            .into());
        }
        if !(self.dwell.is_finite() && self.dwell >= 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "dwell".into(),
                reason: format!("must be finite and ≥ 0, got {}", self.dwell),
            }
            .into());
        }
        Ok(())
    }
}

/// The geometry of one segment.
#[derive(Clone, Copy, Debug)]
enum Geometry {
    /// `a = p0 + s (p1 − p0)` (a plane's geodesic).
    Line { p0: Vector3<f64>, p1: Vector3<f64> },
    /// `a = c + r (cos σ n0 + sin σ m0)`, `σ = θ s` (a sphere's geodesic).
    Arc {
        center: Vector3<f64>,
        radius: f64,
        n0: Vector3<f64>,
        m0: Vector3<f64>,
        angle: f64,
    },
    /// `a = c(s) + μ d` with `c = p0 + s (p1 − p0)` and `ψ(a) = 0` (the chord projected along
    /// the fixed direction `d`, the mean of the end normals).
    Chord {
        p0: Vector3<f64>,
        p1: Vector3<f64>,
        d: Vector3<f64>,
    },
}

#[derive(Clone, Copy, Debug)]
struct Segment {
    start: f64,
    duration: f64,
    geometry: Geometry,
}

/// A path through waypoints ([`waypoints`]).
#[derive(Clone, Debug)]
pub struct Waypoints {
    surface: Surface,
    points: Vec<Vector3<f64>>,
    segments: Vec<Segment>,
    breakpoints: Vec<f64>,
    duration: f64,
    options: WaypointOptions,
}

/// The path through `points` (each projected on the constraint's surface first), from rest
/// to rest on each segment with the time law (peak speed `options.speed`), resting
/// `options.dwell` at inner waypoints. Segments are geodesics on planes and spheres, the
/// chord projected on the surface along the mean of its end normals otherwise (its peak
/// speed is then `speed` times the ratio of the projected curve's to the chord's length,
/// close to 1 for short segments). Fails for fewer than two points, coincident or
/// antipodal neighbours, or a heading parallel to the normal somewhere on the path.
pub fn waypoints(
    constraint: &TaskConstraint,
    points: &[Vector3<f64>],
    options: &WaypointOptions,
) -> Result<Waypoints> {
    Waypoints::new(constraint.surface().clone(), points, options)
}

impl Waypoints {
    /// See [`waypoints`].
    pub fn new(
        surface: Surface,
        points: &[Vector3<f64>],
        options: &WaypointOptions,
    ) -> Result<Self> {
        options.validate()?;
        if points.len() < 2 {
            return Err(Error::Path {
                reason: format!("waypoints need at least 2 points, got {}", points.len()),
            });
        }
        for (i, p) in points.iter().enumerate() {
            if !p.iter().all(|x| x.is_finite()) {
                return Err(Error::Path {
                    reason: format!("waypoint {i} is not finite: {:?}", p.as_slice()),
                });
            }
        }
        let pts: Vec<Vector3<f64>> = points
            .iter()
            .map(|p| surface.project(p))
            .collect::<Result<_>>()?;
        let mut segments = Vec::with_capacity(pts.len() - 1);
        let mut t = 0.0;
        for (i, w) in pts.windows(2).enumerate() {
            let (p0, p1) = (w[0], w[1]);
            let chord = (p1 - p0).norm();
            if chord < 1e-9 {
                return Err(Error::Path {
                    reason: format!("waypoints {i} and {} coincide", i + 1),
                });
            }
            let (geometry, length) = match &surface {
                Surface::Plane { .. } => (Geometry::Line { p0, p1 }, chord),
                Surface::Sphere { center, radius } => {
                    let n0 = (p0 - center) / *radius;
                    let n1 = (p1 - center) / *radius;
                    let k = n0.cross(&n1);
                    let s = k.norm();
                    if s < 1e-9 {
                        return Err(Error::Path {
                            reason: format!(
                                "waypoints {i} and {} are antipodal: their great circle is not unique",
                                i + 1
                            ),
                        });
                    }
                    let angle = s.atan2(n0.dot(&n1));
                    let m0 = (k / s).cross(&n0);
                    (
                        Geometry::Arc {
                            center: *center,
                            radius: *radius,
                            n0,
                            m0,
                            angle,
                        },
                        radius * angle,
                    )
                }
                Surface::Implicit(_) => {
                    let d = surface.normal(&p0)? + surface.normal(&p1)?;
                    if d.norm() < 1e-6 {
                        return Err(Error::Path {
                            reason: format!(
                                "the normals at waypoints {i} and {} are opposite: no projection direction",
                                i + 1
                            ),
                        });
                    }
                    (
                        Geometry::Chord {
                            p0,
                            p1,
                            d: d.normalize(),
                        },
                        chord,
                    )
                }
            };
            let duration = options.time_law.peak_rate() * length / options.speed;
            segments.push(Segment {
                start: t,
                duration,
                geometry,
            });
            t += duration;
            if i + 2 < pts.len() {
                t += options.dwell;
            }
        }
        let duration = t;
        let mut breakpoints = Vec::new();
        for s in &segments {
            for b in [s.start, s.start + s.duration] {
                if b > 0.0
                    && b < duration
                    && breakpoints.last().is_none_or(|&l: &f64| b > l + 1e-12)
                {
                    breakpoints.push(b);
                }
            }
        }
        let path = Self {
            surface,
            points: pts,
            segments,
            breakpoints,
            duration,
            options: *options,
        };
        // refuse a heading parallel to the normal anywhere (checked on a grid)
        for s in &path.segments {
            for k in 0..=32 {
                let t = s.start + s.duration * k as f64 / 32.0;
                path.eval(t).map_err(|e| Error::Path {
                    reason: format!("at t = {t}: {e}"),
                })?;
            }
        }
        Ok(path)
    }

    /// The waypoints, projected on the surface.
    pub fn points(&self) -> &[Vector3<f64>] {
        &self.points
    }

    /// Start time and duration of each segment.
    pub fn segment_times(&self) -> Vec<(f64, f64)> {
        self.segments
            .iter()
            .map(|s| (s.start, s.duration))
            .collect()
    }

    /// The options it was built with.
    pub fn options(&self) -> &WaypointOptions {
        &self.options
    }

    fn position(&self, seg: &Segment, s: Jet) -> Result<Jet3> {
        Ok(match seg.geometry {
            Geometry::Line { p0, p1 } => Jet3::constant(p0).plus(Jet3::constant(p1 - p0).scale(s)),
            Geometry::Arc {
                center,
                radius,
                n0,
                m0,
                angle,
            } => {
                let sigma = Jet::new(angle * s.v, angle * s.d, angle * s.dd);
                let (sn, cs) = sigma.sin_cos();
                Jet3::constant(center).plus(
                    Jet3::constant(n0 * radius)
                        .scale(cs)
                        .plus(Jet3::constant(m0 * radius).scale(sn)),
                )
            }
            Geometry::Chord { p0, p1, d } => {
                let c = Jet3::constant(p0).plus(Jet3::constant(p1 - p0).scale(s));
                // ψ(c + μ d) = 0 by Newton, from μ = 0
                let mut mu = 0.0;
                let mut ok = false;
                for _ in 0..50 {
                    let a = c.v + d * mu;
                    let v = self.surface.value(&a)?;
                    if v.abs() <= 1e-15 {
                        ok = true;
                        break;
                    }
                    let gd = self.surface.gradient(&a)?.dot(&d);
                    if gd.abs() < 1e-12 {
                        break;
                    }
                    let step = v / gd;
                    mu -= step;
                    if step.abs() <= 1e-16 * (1.0 + mu.abs()) {
                        ok = true;
                        break;
                    }
                }
                let a = c.v + d * mu;
                let g = self.surface.gradient(&a)?;
                let gd = g.dot(&d);
                if !ok || gd.abs() < 1e-9 {
                    return Err(Error::Path {
                        reason: "the chord's projection on the surface is lost (the surface turns \
                                 away from the projection direction)"
                            .into(),
                    });
                }
                let h = self.surface.hessian(&a)?;
                let mu_d = -g.dot(&c.d) / gd;
                let ad = c.d + d * mu_d;
                let mu_dd = -(ad.dot(&(h * ad)) + g.dot(&c.dd)) / gd;
                Jet3::new(a, ad, c.dd + d * mu_dd)
            }
        })
    }
}

impl PoseReference for Waypoints {
    /// Allocation-free.
    fn eval(&self, t: f64) -> Result<PoseSample> {
        hfmc_core::error::check_finite("t", &[t])?;
        let tc = t.clamp(0.0, self.duration);
        let k = self
            .segments
            .partition_point(|s| s.start <= tc)
            .saturating_sub(1);
        let seg = &self.segments[k];
        let tau = ((tc - seg.start) / seg.duration).clamp(0.0, 1.0);
        let (s, ds, dds) = self.options.time_law.eval(tau);
        let inside = t > seg.start && t < seg.start + seg.duration;
        let sj = if inside {
            Jet::new(s, ds / seg.duration, dds / (seg.duration * seg.duration))
        } else {
            Jet::constant(s)
        };
        let a = self.position(seg, sj)?;
        let n = self.surface.normal_jet(&a)?;
        let w = self.options.spin_rate;
        frame_sample(
            a,
            n,
            &self.options.heading,
            Jet::new(self.options.spin0 + w * t, w, 0.0),
        )
    }

    fn breakpoints(&self) -> &[f64] {
        &self.breakpoints
    }
}

impl Path for Waypoints {
    fn duration(&self) -> f64 {
        self.duration
    }
}
