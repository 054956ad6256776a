//! A user's path (`hfmc.paths.custom`).

use std::sync::Arc;

use super::{Path, check_positive};
use crate::error::{Error, Result};
use crate::reference::{PoseReference, PoseSample};

/// The user's function `t ↦ (g_d, V_d, V̇_d)`.
pub type PathFn = dyn Fn(f64) -> Result<PoseSample> + Send + Sync;

/// A path given by a function ([`custom`]).
#[derive(Clone)]
pub struct CustomPath {
    f: Arc<PathFn>,
    duration: f64,
    breakpoints: Vec<f64>,
}

impl std::fmt::Debug for CustomPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CustomPath")
            .field("duration", &self.duration)
            .field("breakpoints", &self.breakpoints)
            .finish_non_exhaustive()
    }
}

/// The path `f` on `[0, duration]` with the times `breakpoints` (strictly increasing,
/// inside the span) where `V̇_d` may jump. Nothing checks that `f` stays on the constraint
/// manifold or that its twists are the derivatives of its poses: a [`crate::task::Task`]
/// checks the first along its joint reference.
pub fn custom(f: Arc<PathFn>, duration: f64, breakpoints: &[f64]) -> Result<CustomPath> {
    check_positive("path duration", duration)?;
    for (i, &b) in breakpoints.iter().enumerate() {
        if !(b > 0.0 && b < duration) || (i > 0 && b <= breakpoints[i - 1]) {
            return Err(Error::Path {
                reason: format!(
                    "breakpoints must increase strictly inside (0, {duration}), got {breakpoints:?}"
                ),
            });
        }
    }
    Ok(CustomPath {
        f,
        duration,
        breakpoints: breakpoints.to_vec(),
    })
}

impl PoseReference for CustomPath {
    fn eval(&self, t: f64) -> Result<PoseSample> {
        hfmc_core::error::check_finite("t", &[t])?;
        let s = (self.f)(t)?;
        let all = s
            .pose
            .rot
            .iter()
            .chain(s.pose.trans.iter())
            .chain(s.twist.to_vector().iter())
            .chain(s.twist_dot.to_vector().iter())
            .all(|x| x.is_finite());
        if !all {
            return Err(Error::Path {
                reason: format!("the custom path returned a non-finite value at t = {t}"),
            });
        }
        Ok(s)
    }

    fn breakpoints(&self) -> &[f64] {
        &self.breakpoints
    }
}

impl Path for CustomPath {
    fn duration(&self) -> f64 {
        self.duration
    }
}
