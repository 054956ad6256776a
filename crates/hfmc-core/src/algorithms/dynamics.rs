use nalgebra::DVector;

use super::crba::mass_matrix_unchecked;
use super::kinematics::forward_kinematics_unchecked;
use super::rnea::rnea_unchecked;
use crate::data::Data;
use crate::error::{Result, check_output, check_vector};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place};
use crate::model::Model;

/// Forward dynamics `q̈ = M(q)⁻¹ (τ − C(q, v) v − N(q))` (n), by CRBA, RNEA and a Cholesky
/// factorisation of `M`. Writes the forward kinematics, `data.mass`, `data.nle`,
/// `data.mass_factor` and `data.qdd`; returns `data.qdd`. Fails with
/// [`Error::NotPositiveDefinite`](crate::Error::NotPositiveDefinite) if `M` is numerically
/// singular.
pub fn forward_dynamics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<&'a DVector<f64>> {
    super::check_qv(model, q, v)?;
    check_vector("tau", tau, model.dof())?;
    forward_kinematics_unchecked(model, data, q);
    mass_matrix_unchecked(model, data);
    rnea_unchecked(model, data, v, None, true);
    data.nle.copy_from(&data.tau);
    let inputs = [("q", q, 1), ("v", v, 2), ("tau", tau, 1)];
    check_output("forward_dynamics", "M", data.mass.as_slice(), &inputs)?;
    check_output("forward_dynamics", "nle", data.nle.as_slice(), &inputs)?;
    data.mass_factor.copy_from(&data.mass);
    cholesky_in_place(&mut data.mass_factor, "mass matrix")?;
    for ((qdd, t), nle) in data.qdd.iter_mut().zip(tau).zip(data.nle.iter()) {
        *qdd = t - nle;
    }
    cholesky_solve_in_place(&data.mass_factor, &mut data.qdd);
    check_output("forward_dynamics", "qdd", data.qdd.as_slice(), &inputs)?;
    Ok(&data.qdd)
}
