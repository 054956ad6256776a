//! A raster (back-and-forth) pattern on a plane (`hfmc.paths.raster`).

use nalgebra::Vector3;

use super::check_positive;
use super::surface::{Surface, TaskConstraint};
use super::waypoints::{WaypointOptions, Waypoints};
use crate::error::{Error, Result};

/// The pattern of [`raster`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RasterOptions {
    /// First corner (projected on the plane).
    pub corner: Vector3<f64>,
    /// Direction of the strokes (projected on the plane).
    pub along: Vector3<f64>,
    /// Direction in which the strokes advance (projected on the plane and made orthogonal
    /// to `along`).
    pub across: Vector3<f64>,
    /// Length of a stroke (m).
    pub length: f64,
    /// Extent across (m): strokes at `0, spacing, 2·spacing, … ≤ width`.
    pub width: f64,
    /// Distance between strokes (m).
    pub spacing: f64,
}

/// The corners of the raster: stroke `j` runs from `corner + j·spacing·across` along
/// `±along` (alternating) for `length`; the path visits them as [`Waypoints`] (straight
/// segments, a rest at each corner). `constraint`'s surface must be a plane.
pub fn raster(
    constraint: &TaskConstraint,
    pattern: &RasterOptions,
    options: &WaypointOptions,
) -> Result<Waypoints> {
    let Surface::Plane { normal, .. } = constraint.surface() else {
        return Err(Error::Path {
            reason: "a raster needs a plane (DiscOnPlane or a plane surface)".into(),
        });
    };
    check_positive("raster length", pattern.length)?;
    check_positive("raster spacing", pattern.spacing)?;
    if !(pattern.width.is_finite() && pattern.width >= 0.0) {
        return Err(hfmc_core::Error::InvalidParameter {
            what: "raster width".into(),
            reason: format!("must be finite and ≥ 0, got {}", pattern.width),
        }
        .into());
    }
    let flat = |v: &Vector3<f64>, what: &str| -> Result<Vector3<f64>> {
        let p = v - normal * normal.dot(v);
        if p.norm() < 1e-9 {
            return Err(Error::Path {
                reason: format!("raster {what} is normal to the plane"),
            });
        }
        Ok(p.normalize())
    };
    let along = flat(&pattern.along, "along")?;
    let across = flat(
        &(pattern.across - along * along.dot(&pattern.across)),
        "across",
    )?;
    let strokes = (pattern.width / pattern.spacing + 1e-9).floor() as usize + 1;
    if strokes > 10_000 {
        return Err(Error::Path {
            reason: format!("{strokes} raster strokes (more than 10⁴)"),
        });
    }
    let mut points = Vec::with_capacity(2 * strokes);
    for j in 0..strokes {
        let start = pattern.corner + across * (j as f64 * pattern.spacing);
        let end = start + along * pattern.length;
        if j % 2 == 0 {
            points.extend([start, end]);
        } else {
            points.extend([end, start]);
        }
    }
    Waypoints::new(constraint.surface().clone(), &points, options)
}
