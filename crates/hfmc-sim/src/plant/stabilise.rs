//! The stabilised state derivative of the constrained dynamics (18), shared by the plant
//! ([`super::PlantSystem`] in contact) and the ideal closed loop
//! ([`crate::simulation::ClosedLoop`]).

use nalgebra::{DVector, DVectorView};

use hfmc_core::constrained::ConstrainedData;
use hfmc_core::linalg::cholesky_solve_slice;

use crate::error::Result;

/// `ż = (q̇, q̈) − γ (E⁺ Ψ_q, E⁺ E_q q̇)`, `E⁺ = E_qᵀ (E_q E_qᵀ)⁻¹`, into `dz` (2n), with `E_q`,
/// the residual `Ψ_q` and `q̈` of the last update and dynamics in `cd`, the velocity `v` (n)
/// and the scratch `tmp_m` (m), `tmp_n` (n); the Cholesky factor of `E_q E_qᵀ` is the one the
/// position update made for its rank check ([`ConstrainedData::eet_factor`]). Allocates nothing.
///
/// # Errors
/// Stale quantities in `cd` (no successful position update at this state).
pub(crate) fn stabilised_derivative(
    cd: &ConstrainedData,
    v: &[f64],
    gamma: f64,
    tmp_m: &mut DVector<f64>,
    tmp_n: &mut DVector<f64>,
    dz: &mut [f64],
) -> Result<()> {
    let n = v.len();
    let (e, eet) = (cd.e_q()?, cd.eet_factor()?);
    let (dq, dv) = dz.split_at_mut(n);
    tmp_m.copy_from(cd.residual()?);
    cholesky_solve_slice(eet, tmp_m.as_mut_slice());
    e.tr_mul_to(tmp_m, tmp_n);
    for ((d, vi), c) in dq.iter_mut().zip(v).zip(tmp_n.iter()) {
        *d = vi - gamma * c;
    }
    let vv = DVectorView::from_slice(v, n);
    e.mul_to(&vv, tmp_m);
    cholesky_solve_slice(eet, tmp_m.as_mut_slice());
    e.tr_mul_to(tmp_m, tmp_n);
    for ((d, a), c) in dv.iter_mut().zip(cd.qdd()?.iter()).zip(tmp_n.iter()) {
        *d = a - gamma * c;
    }
    Ok(())
}
