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

pub use coriolis::coriolis_matrix;
pub use crba::mass_matrix;
pub use dynamics::forward_dynamics;
pub use jacobian::{
    frame_jacobian, frame_jacobian_and_pose, frame_jacobian_dot, frame_jdot_qdot,
    frame_jdot_qdot_from_poses,
};
pub use kinematics::{forward_kinematics, frame_pose, frame_velocity};
pub use rnea::{gravity, nonlinear_effects, rnea};

pub(crate) use coriolis::{CoriolisBody, coriolis_matrix_unchecked};
pub(crate) use crba::mass_matrix_and_gravity_unchecked;
pub(crate) use dynamics::AbaBody;
pub(crate) use jacobian::{frame_jacobian_dot_unchecked, frame_jacobian_unchecked};
pub(crate) use kinematics::{forward_kinematics_unchecked, world_from_frame};
pub(crate) use rnea::rnea_unchecked;

use crate::error::Result;
use crate::model::Model;

// the checks with a branch-free fast path for the usual valid input, and the typed errors
pub(crate) use crate::error::{check_output, check_vector};

pub(crate) fn check_q(model: &Model, q: &[f64]) -> Result<()> {
    check_vector("q", q, model.dof())
}

pub(crate) fn check_qv(model: &Model, q: &[f64], v: &[f64]) -> Result<()> {
    check_vector("q", q, model.dof())?;
    check_vector("v", v, model.dof())
}
