//! The closed-form Euclidean projection onto a wrench cone, block by block.

use super::{ConeBlock, ProjectionReport, ProjectionStatus, WrenchCone, rows_norm};
use crate::error::{Error, Result, check_vector};

/// The nearest `λ ∈ K` to `lambda_d` in closed form, block by block (the cone is a product,
/// so its projection is the product of the blocks' projections): a free row is kept, a
/// non-negative row clipped at 0, and for `‖t‖ ≤ μ a` a point with `‖t‖ ≤ μ a` is kept, one
/// with `a + μ‖t‖ ≤ 0` (the polar cone) goes to the apex, and any other to
/// `a* = (a + μ‖t‖)/(1 + μ²)`, `t* = μ a* t/‖t‖`. Exact, allocation-free and a few
/// nanoseconds: what the controller's [`ConePolicy::ProjectExact`](crate::control::ConePolicy)
/// uses in the loop; [`WrenchProjector`](super::WrenchProjector) solves the same problem with Clarabel.
///
/// # Errors
/// [`Error::DimensionMismatch`] / [`Error::NonFiniteInput`] for a bad `lambda_d`, or an
/// `out` of the wrong size.
pub fn project_exact(
    cone: &WrenchCone,
    lambda_d: &[f64],
    out: &mut [f64],
) -> Result<ProjectionReport> {
    let m = cone.dim;
    check_vector("lambda_d", lambda_d, m)?;
    if out.len() != m {
        return Err(Error::DimensionMismatch {
            what: "out",
            expected: m,
            got: out.len(),
        });
    }
    out.copy_from_slice(lambda_d);
    let mut on_apex = false;
    for block in &cone.blocks {
        match block {
            ConeBlock::Free { .. } => {}
            ConeBlock::NonNegative { row } => {
                if out[*row] <= 0.0 {
                    out[*row] = 0.0;
                    on_apex = true;
                }
            }
            ConeBlock::SecondOrder {
                axis,
                tangential,
                slope,
            } => {
                let a = lambda_d[*axis];
                let t = rows_norm(tangential, lambda_d);
                if t <= slope * a {
                    on_apex |= t == 0.0 && a == 0.0;
                    continue;
                }
                if a + slope * t <= 0.0 {
                    for r in block.rows() {
                        out[r] = 0.0;
                    }
                    on_apex = true;
                    continue;
                }
                let a_star = (a + slope * t) / (1.0 + slope * slope);
                out[*axis] = a_star;
                let k = slope * a_star / t;
                for &r in tangential {
                    out[r] = lambda_d[r] * k;
                }
            }
        }
    }
    let distance = diff_norm(lambda_d, out);
    let inputs = [("lambda_d", lambda_d, 1)];
    crate::error::check_output("project_exact", "out", out, &inputs)?;
    crate::error::check_output("project_exact", "distance", &[distance], &inputs)?;
    let moved = out != lambda_d;
    Ok(ProjectionReport {
        moved,
        on_apex,
        lifts_off: cone.lifts_off(lambda_d),
        distance,
        iterations: 0,
        solve_time: 0.0,
        status: if moved {
            ProjectionStatus::ClosedForm
        } else {
            ProjectionStatus::Inside
        },
    })
}

/// `‖a − b‖`, normalised by the largest difference before squaring (no under- or overflow).
pub(crate) fn diff_norm(a: &[f64], b: &[f64]) -> f64 {
    let amax = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    if amax == 0.0 || !amax.is_finite() {
        return amax;
    }
    amax * a
        .iter()
        .zip(b)
        .map(|(x, y)| {
            let d = (x - y) / amax;
            d * d
        })
        .sum::<f64>()
        .sqrt()
}
