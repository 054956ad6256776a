//! The rigid-body algorithms. Each takes the immutable [`Model`], writes into
//! a [`Data`](crate::Data) made for it, checks sizes and finiteness of its inputs, and
//! allocates nothing.
//!
//! Identities that hold between them (and are tested):
//! - `nonlinear_effects(q, v) == rnea(q, v, 0)`, `gravity(q) == rnea(q, 0, 0)`;
//! - column `i` of `mass_matrix(q)` is `rnea(q, 0, e_i) − gravity(q)`;
//! - `coriolis_matrix(q, v) · v == nonlinear_effects(q, v) − gravity(q)`, and
//!   `Ṁ = C + Cᵀ`;
//! - `forward_dynamics(q, v, rnea(q, v, a)) == a`.

mod coriolis;
mod crba;
mod dynamics;
mod jacobian;
mod kinematics;
mod rnea;
mod subtree_gravity;

pub use coriolis::coriolis_matrix;
pub use crba::mass_matrix;
pub use dynamics::forward_dynamics;
pub use jacobian::{
    frame_jacobian, frame_jacobian_dot, frame_jdot_qdot, frame_jdot_qdot_from_poses,
};
pub use kinematics::{forward_kinematics, frame_pose, frame_velocity};
pub use rnea::{gravity, nonlinear_effects, rnea};

pub(crate) use coriolis::{CoriolisBody, coriolis_matrix_unchecked};
pub(crate) use crba::mass_matrix_unchecked;
pub(crate) use dynamics::AbaBody;
pub(crate) use jacobian::{frame_jacobian_dot_unchecked, frame_jacobian_unchecked};
pub(crate) use kinematics::{forward_kinematics_unchecked, world_from_frame};
pub(crate) use rnea::rnea_unchecked;
pub(crate) use subtree_gravity::{SubtreeMass, gravity_from_poses_unchecked};

use crate::error::{CheckedInput, Result};
use crate::model::Model;

/// Whether every entry of `x` is finite, without a branch per entry: `x − x` is `0` for a
/// finite entry and NaN for an infinite or NaN one, and the sum of four lanes is `0` exactly
/// when all are finite (the checks of the algorithms' inputs and outputs: their typed errors
/// come from [`crate::error`] when this fails).
#[inline]
#[allow(clippy::eq_op)] // x − x is the test
pub(crate) fn all_finite(x: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let mut chunks = x.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            acc[k] += c[k] - c[k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for v in chunks.remainder() {
        s += v - v;
    }
    s == 0.0
}

/// [`crate::error::check_vector`] with a branch-free fast path for the usual valid input.
#[inline]
pub(crate) fn check_vector(what: &'static str, x: &[f64], expected: usize) -> Result<()> {
    if x.len() == expected && all_finite(x) {
        return Ok(());
    }
    crate::error::check_vector(what, x, expected)
}

/// [`crate::error::check_output`] with a branch-free fast path for the usual finite output.
#[inline]
pub(crate) fn check_output(
    function: &'static str,
    output: &'static str,
    x: &[f64],
    inputs: &[CheckedInput<'_>],
) -> Result<()> {
    if all_finite(x) {
        return Ok(());
    }
    crate::error::check_output(function, output, x, inputs)
}

pub(crate) fn check_q(model: &Model, q: &[f64]) -> Result<()> {
    check_vector("q", q, model.dof())
}

pub(crate) fn check_qv(model: &Model, q: &[f64], v: &[f64]) -> Result<()> {
    check_vector("q", q, model.dof())?;
    check_vector("v", v, model.dof())
}
