//! The stabilised state derivative of the constrained dynamics (18), shared by the plant
//! ([`super::PlantSystem`] in contact) and the ideal closed loop
//! ([`crate::simulation::ClosedLoop`]).

use hfmc_core::constrained::ConstrainedData;
use hfmc_core::linalg::{cholesky_solve_columns_slice, mul_into, tr_mul_into};

use crate::error::Result;

/// `ż = (q̇, q̈) − γ (E⁺ Ψ_q, E⁺ E_q q̇)`, `E⁺ = E_qᵀ (E_q E_qᵀ)⁻¹`, into `dz` (2n), with `E_q`,
/// the residual `Ψ_q` and `q̈` of the last update and dynamics in `cd`, the velocity `v` (n)
/// and the scratch `scratch` ([`stabilisation_scratch`] entries); the Cholesky factor of
/// `E_q E_qᵀ` is the one the position update made for its rank check
/// ([`ConstrainedData::eet_factor`]). The two corrections are one two-column solve and one
/// two-column product. Allocates nothing.
///
/// # Errors
/// Stale quantities in `cd` (no successful position update at this state).
pub(crate) fn stabilised_derivative(
    cd: &ConstrainedData,
    v: &[f64],
    gamma: f64,
    scratch: &mut [f64],
    dz: &mut [f64],
) -> Result<()> {
    let (n, m) = (v.len(), cd.dim());
    let (e, eet) = (cd.e_q()?.as_slice(), cd.eet_factor()?);
    let (rhs, corr) = scratch[..stabilisation_scratch(n, m)].split_at_mut(2 * m);
    // the columns Ψ_q and E_q q̇, then (E_q E_qᵀ)⁻¹ of both, then E_qᵀ of both
    rhs[..m].copy_from_slice(cd.residual()?.as_slice());
    mul_into(e, m, n, v, 1, &mut rhs[m..]);
    cholesky_solve_columns_slice(eet, rhs);
    tr_mul_into(e, m, n, rhs, 2, corr);
    let (dq, dv) = dz.split_at_mut(n);
    let (c_q, c_v) = corr.split_at(n);
    for ((d, vi), c) in dq.iter_mut().zip(v).zip(c_q) {
        *d = vi - gamma * c;
    }
    for ((d, a), c) in dv.iter_mut().zip(cd.qdd()?.as_slice()).zip(c_v) {
        *d = a - gamma * c;
    }
    Ok(())
}

/// The length of [`stabilised_derivative`]'s scratch for n joints and m constraint rows.
pub(crate) fn stabilisation_scratch(n: usize, m: usize) -> usize {
    2 * (m + n)
}
