//! Coordinate partitioning (paper §9.1): independent coordinates `u = A q` on the constraint
//! manifold and the motion-loop dynamics (29)–(30) in them.
//!
//! With a constant `A` (f×n) such that `K = [A; E_q]` is regular:
//! - `B_u = K⁻¹ [I; 0]` (48), so `q̇ = B_u u̇` on `σ_q` and `E_q B_u = 0` (28);
//! - `Ḃ_u u̇ = −K⁻¹ [0; Ė_q q̇]` (49), so `q̈ = B_u ü + Ḃ_u u̇` whenever
//!   `E_q q̈ + Ė_q q̇ = 0`;
//! - `M_u = B_uᵀ M B_u`, `N_u = B_uᵀ N` and `C_u u̇ + N_u = B_uᵀ (C q̇ + N + M Ḃ_u u̇)` (30);
//! - after a full update, `Ḃ_u = −K⁻¹ [0; Ė_q B_u]` and `C_u = B_uᵀ C B_u + B_uᵀ M Ḃ_u`,
//!   with `Ṁ_u − 2 C_u` skew-symmetric.
//!
//! [`PartitionData::update`] solves with `K` through `W = [A⁺ Cᵀ]` ([`Partition`] keeps a
//! right inverse `A⁺` of `A` and an orthonormal basis `Cᵀ` of its null space): `K W =
//! [[I, 0], [E_q A⁺, G]]` with `G = E_q Cᵀ`, so `B_u = A⁺ − Cᵀ G⁻¹ E_q A⁺` and
//! `−K⁻¹ [0; r] = −Cᵀ G⁻¹ r` — an m×m factorisation per update instead of an n×n one (for an
//! `A` without full row rank, `K`'s own LU, which then reports it singular).

use nalgebra::{DMatrix, DVector};

use crate::constrained::{ConstrainedData, ConstrainedRobot};
use crate::constraints::Constraint;
use crate::error::{CheckedInput, Error, Result, check_output, check_outputs};
use crate::linalg::{
    cholesky_in_place, lu_in_place, lu_in_place_scaled, lu_solve_columns, lu_solve_slice, max_abs,
    mul_add_into, mul_into, tr_mul_into,
};

/// `σ_max / σ_m` of `E_q` beyond which [`Partition::from_constraint_jacobian`] reports a
/// loss of rank.
const PARTITION_RANK_LIMIT: f64 = 1e10;

/// A constant selection matrix `A` (f×n) of independent coordinates `u = A q`.
#[derive(Clone, Debug, PartialEq)]
pub struct Partition {
    a: DMatrix<f64>,
    /// `(A⁺, Cᵀ)` when `A` has full row rank and `f < n`: `A⁺ = Aᵀ (A Aᵀ)⁻¹` (n×f) and
    /// `Cᵀ` (n×m), orthonormal columns spanning `A`'s null space ([`PartitionData::update`]
    /// solves with them).
    split: Option<(DMatrix<f64>, DMatrix<f64>)>,
}

/// [`Partition::split`] of `a`, `None` unless `a` has full row rank (`σ_f > 1e-10 σ_1`)
/// and fewer rows than columns.
fn split_of(a: &DMatrix<f64>) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let (f, n) = a.shape();
    if f >= n {
        return None;
    }
    let (vt, s, order) = right_singular_vectors(a)?;
    // full row rank (a NaN singular value fails too)
    let smallest = s[order[f - 1]];
    if smallest.is_nan() || smallest <= 1e-10 * s.max() {
        return None;
    }
    let mut ct = DMatrix::zeros(n, n - f);
    for (c, &k) in order[f..].iter().enumerate() {
        ct.column_mut(c).copy_from(&vt.row(k).transpose());
    }
    let a_pinv = a.transpose() * (a * a.transpose()).cholesky()?.inverse();
    let finite = a_pinv.iter().chain(ct.iter()).all(|v| v.is_finite());
    finite.then_some((a_pinv, ct))
}

/// The right singular vectors of the r×n `mat` (r ≤ n), padded to n×n so that `Vᵀ` is square
/// and holds the null space: `(Vᵀ, σ, order)`, `order` the rows of `Vᵀ` by decreasing
/// singular value (the last `n − rank` span the null space). `None` if the SVD fails.
fn right_singular_vectors(mat: &DMatrix<f64>) -> Option<(DMatrix<f64>, DVector<f64>, Vec<usize>)> {
    let (r, n) = mat.shape();
    let mut padded = DMatrix::zeros(n, n);
    padded.view_mut((0, 0), (r, n)).copy_from(mat);
    let svd = padded.svd(false, true);
    let vt = svd.v_t?;
    let s = svd.singular_values;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
    Some((vt, s, order))
}

impl Partition {
    /// From an explicit `A` (f×n, finite).
    pub fn new(a: DMatrix<f64>) -> Result<Self> {
        if let Some(i) = a.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteInput {
                what: "A",
                index: i,
                value: a[i],
            });
        }
        if a.nrows() == 0 || a.nrows() > a.ncols() {
            return Err(Error::InvalidParameter {
                what: "partition matrix A".into(),
                reason: format!("is {}×{}; needs 1 ≤ f ≤ n rows", a.nrows(), a.ncols()),
            });
        }
        let split = split_of(&a);
        Ok(Self { a, split })
    }

    /// The rows spanning the null space of `E_q` (m×n, rank m), from its SVD (the paper's
    /// remark (ii) of §9.1): an orthonormal `A` with `[A; E_q]` regular.
    ///
    /// # Errors
    /// [`Error::NonFiniteInput`] for a NaN or infinity in `E_q`,
    /// [`Error::InvalidParameter`] unless `1 ≤ m < n`, [`Error::SingularConfiguration`] if
    /// `σ_max / σ_m ≥ 1e10` (rank below m to within ~1e6 ulps).
    pub fn from_constraint_jacobian(e_q: &DMatrix<f64>) -> Result<Self> {
        crate::error::check_finite("E_q", e_q.as_slice())?;
        let (m, n) = e_q.shape();
        if m == 0 || m >= n {
            return Err(Error::InvalidParameter {
                what: "E_q".into(),
                reason: format!("is {m}×{n}; a partition needs 1 ≤ m < n"),
            });
        }
        let (vt, s, order) =
            right_singular_vectors(e_q).ok_or_else(|| Error::InvalidParameter {
                what: "E_q".into(),
                reason: "SVD failed".into(),
            })?;
        let smax = s.max();
        let smallest = s[order[m - 1]];
        // a valid (finite) E_q of rank < m: a singular configuration, not a bad argument
        let condition = smax / smallest;
        if condition.is_nan() || condition >= PARTITION_RANK_LIMIT {
            return Err(Error::SingularConfiguration {
                what: "E_q (its m-th singular value, for the partition)",
                condition,
                limit: PARTITION_RANK_LIMIT,
            });
        }
        let f = n - m;
        let mut a = DMatrix::zeros(f, n);
        for (r, &k) in order[m..].iter().enumerate() {
            a.row_mut(r).copy_from(&vt.row(k));
        }
        let inputs = [("E_q", e_q.as_slice(), 1)];
        check_output(
            "Partition::from_constraint_jacobian",
            "A",
            a.as_slice(),
            &inputs,
        )?;
        Self::new(a)
    }

    /// The partition of a constrained robot at `q`, from the SVD of `E_q(q)`.
    pub fn at<C: Constraint>(
        sys: &ConstrainedRobot<C>,
        cd: &mut ConstrainedData,
        q: &[f64],
    ) -> Result<Self> {
        sys.update_position(cd, q)?;
        Self::from_constraint_jacobian(cd.e_q()?)
    }

    /// `A` (f×n).
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// Number of independent coordinates f.
    pub fn free_dof(&self) -> usize {
        self.a.nrows()
    }

    /// `(A⁺, Cᵀ)`: a right inverse of `A` and an orthonormal basis of its null space, when
    /// `A` has full row rank and `f < n`.
    pub(crate) fn split(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
        self.split.as_ref().map(|(p, c)| (p, c))
    }
}

/// A piecewise-constant partition: `A_k` is used on `[t_k, t_{k+1})` (the first one also
/// before `t_0`), as the paper recomputes `A` every 0.3 s along the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct PartitionSchedule {
    entries: Vec<(f64, Partition)>,
}

impl PartitionSchedule {
    /// From `(t_k, A_k)` pairs with strictly increasing finite `t_k`, all of one shape.
    pub fn new(entries: Vec<(f64, Partition)>) -> Result<Self> {
        if entries.is_empty() {
            return Err(Error::InvalidParameter {
                what: "partition schedule".into(),
                reason: "is empty".into(),
            });
        }
        for w in entries.windows(2) {
            if w[1].0.is_nan() || w[1].0 <= w[0].0 || !w[1].0.is_finite() {
                return Err(Error::InvalidParameter {
                    what: "partition schedule".into(),
                    reason: format!("times must increase strictly: {} then {}", w[0].0, w[1].0),
                });
            }
            if w[1].1.a.shape() != w[0].1.a.shape() {
                return Err(Error::InvalidParameter {
                    what: "partition schedule".into(),
                    reason: "partitions of different shapes".into(),
                });
            }
        }
        Ok(Self { entries })
    }

    /// A single partition for all times.
    pub fn constant(p: Partition) -> Self {
        Self {
            entries: vec![(f64::NEG_INFINITY, p)],
        }
    }

    /// The partition in force at `t` and its index.
    pub fn at(&self, t: f64) -> (usize, &Partition) {
        let k = self
            .entries
            .partition_point(|(tk, _)| *tk <= t)
            .saturating_sub(1);
        (k, &self.entries[k].1)
    }

    /// The switching times `t_k` (k ≥ 1): where the motion torques jump.
    pub fn switch_times(&self) -> impl Iterator<Item = f64> + '_ {
        self.entries.iter().skip(1).map(|(t, _)| *t)
    }

    /// The entries.
    pub fn entries(&self) -> &[(f64, Partition)] {
        &self.entries
    }

    /// Number of independent coordinates f.
    pub fn free_dof(&self) -> usize {
        self.entries[0].1.free_dof()
    }
}

/// The motion-loop quantities in the coordinates of a [`Partition`], preallocated.
#[derive(Clone, Debug)]
pub struct PartitionData {
    n: usize,
    f: usize,
    k_lu: DMatrix<f64>,
    perm: Vec<usize>,
    g_lu: DMatrix<f64>,
    g_perm: Vec<usize>,
    h: DMatrix<f64>,
    y: DVector<f64>,
    g_work: Vec<f64>,
    work: DVector<f64>,
    rhs: DVector<f64>,
    nf: DMatrix<f64>,
    m_b_u: DMatrix<f64>,
    /// `u = A q` (f).
    pub u: DVector<f64>,
    /// `u̇ = A q̇` (f).
    pub u_dot: DVector<f64>,
    /// `B_u` (n×f).
    pub b_u: DMatrix<f64>,
    /// `Ḃ_u u̇` (n).
    pub b_u_dot_u_dot: DVector<f64>,
    /// `M_u` (f×f).
    pub m_u: DMatrix<f64>,
    /// Cholesky factor of `M_u`.
    pub m_u_factor: DMatrix<f64>,
    /// `N_u` (f).
    pub n_u: DVector<f64>,
    /// `C_u u̇ + N_u` (f).
    pub c_u_u_dot_plus_n_u: DVector<f64>,
    /// `Ḃ_u` (n×f), after a full update.
    pub b_u_dot: DMatrix<f64>,
    /// `C_u` (f×f), after a full update.
    pub c_u: DMatrix<f64>,
    has_full: bool,
}

impl PartitionData {
    /// Buffers for n coordinates and f independent ones.
    pub fn new(n: usize, f: usize) -> Self {
        // m = n − f constraint rows (none for f ≥ n: `update` then refuses the shapes)
        let m = n.saturating_sub(f);
        Self {
            n,
            f,
            k_lu: DMatrix::zeros(n, n),
            perm: vec![0; n],
            g_lu: DMatrix::zeros(m, m),
            g_perm: vec![0; m],
            h: DMatrix::zeros(m, f),
            y: DVector::zeros(m),
            g_work: vec![0.0; m],
            work: DVector::zeros(n),
            rhs: DVector::zeros(n),
            nf: DMatrix::zeros(n, f),
            m_b_u: DMatrix::zeros(n, f),
            u: DVector::zeros(f),
            u_dot: DVector::zeros(f),
            b_u: DMatrix::zeros(n, f),
            b_u_dot_u_dot: DVector::zeros(n),
            m_u: DMatrix::zeros(f, f),
            m_u_factor: DMatrix::zeros(f, f),
            n_u: DVector::zeros(f),
            c_u_u_dot_plus_n_u: DVector::zeros(f),
            b_u_dot: DMatrix::zeros(n, f),
            c_u: DMatrix::zeros(f, f),
            has_full: false,
        }
    }

    /// `M B_u` (n×f) of the last update (the product `M_u = B_uᵀ (M B_u)` is formed from;
    /// the motion torque `M B_u M_u⁻¹ τ_u` of the hybrid controller reuses it).
    pub fn mass_b_u(&self) -> &DMatrix<f64> {
        &self.m_b_u
    }

    /// Whether `Ḃ_u` and `C_u` are up to date.
    pub fn has_full_update(&self) -> bool {
        self.has_full
    }

    /// Computes everything above from a constrained update (`cd` after
    /// [`ConstrainedRobot::update`]); `Ḃ_u` and `C_u` too when `cd` had a full update.
    /// Fails if `[A; E_q]` is singular at this state.
    pub fn update(&mut self, partition: &Partition, cd: &ConstrainedData) -> Result<()> {
        let (n, f) = (self.n, self.f);
        let a = &partition.a;
        if a.shape() != (f, n) || cd.dof() != n || cd.dim() + f != n {
            return Err(Error::InvalidParameter {
                what: "partition matrix A".into(),
                reason: format!(
                    "is {}×{}, but the constrained robot needs {}×{n}",
                    a.nrows(),
                    a.ncols(),
                    cd.dof() - cd.dim()
                ),
            });
        }
        let m = n - f;
        // every quantity read from `cd`, each failing if `cd` is not current
        let (e_q, e_q_dot_qdot, q, qd) = (cd.e_q()?, cd.e_q_dot_qdot()?, cd.q()?, cd.qd()?);
        let (mass, gravity, nle) = (cd.mass()?, cd.gravity()?, cd.nle()?);
        self.has_full = false;
        let a_s = a.as_slice();
        let e_s = e_q.as_slice();
        if let Some((a_pinv, ct)) = partition.split() {
            // with W = [A⁺ Cᵀ], K W = [[I, 0], [E_q A⁺, G]] for K = [A; E_q] and
            // G = E_q Cᵀ (m×m): K is regular iff G is, and
            // B_u = K⁻¹ [I; 0] = A⁺ − Cᵀ G⁻¹ E_q A⁺, −K⁻¹ [0; r] = −Cᵀ G⁻¹ r —
            // an m×m factorisation instead of K's n×n one
            let (ct_s, a_pinv_s) = (ct.as_slice(), a_pinv.as_slice());
            mul_into(e_s, m, n, ct_s, m, self.g_lu.as_mut_slice());
            mul_into(e_s, m, n, a_pinv_s, f, self.h.as_mut_slice());
            // G's entries vanish with it at a singular K: the threshold is E_q's scale
            lu_in_place_scaled(&mut self.g_lu, &mut self.g_perm, max_abs(e_s), "[A; E_q]")?;
            let gw = self.g_work.as_mut_slice();
            lu_solve_columns(&self.g_lu, &self.g_perm, self.h.as_mut_slice(), gw);
            mul_into(ct_s, n, m, self.h.as_slice(), f, self.nf.as_mut_slice());
            let b_u = self.b_u.as_mut_slice();
            for ((b, p), x) in b_u.iter_mut().zip(a_pinv_s).zip(self.nf.as_slice()) {
                *b = p - x;
            }
            // Ḃ_u u̇ = −Cᵀ G⁻¹ Ė_q q̇
            self.y
                .as_mut_slice()
                .copy_from_slice(e_q_dot_qdot.as_slice());
            lu_solve_slice(&self.g_lu, &self.g_perm, self.y.as_mut_slice(), gw);
            let rhs = self.b_u_dot_u_dot.as_mut_slice();
            mul_into(ct_s, n, m, self.y.as_slice(), 1, rhs);
            for r in rhs.iter_mut() {
                *r = -*r;
            }
        } else {
            // K = [A; E_q], column by column (column-major: rows 0..f from A, f..n from E_q)
            for ((kc, ac), ec) in self
                .k_lu
                .as_mut_slice()
                .chunks_exact_mut(n)
                .zip(a_s.chunks_exact(f))
                .zip(e_s.chunks_exact(m))
            {
                kc[..f].copy_from_slice(ac);
                kc[f..].copy_from_slice(ec);
            }
            lu_in_place(&mut self.k_lu, &mut self.perm, "[A; E_q]")?;
            // B_u = K⁻¹ [I; 0]
            // (solved in place in B_u's columns: column-major, each n contiguous entries)
            self.b_u.fill(0.0);
            for (i, col) in self.b_u.as_mut_slice().chunks_exact_mut(n).enumerate() {
                col[i] = 1.0;
            }
            let work = self.work.as_mut_slice();
            lu_solve_columns(&self.k_lu, &self.perm, self.b_u.as_mut_slice(), work);
            // Ḃ_u u̇ = −K⁻¹ [0; Ė_q q̇]
            let rhs = self.b_u_dot_u_dot.as_mut_slice();
            rhs[..f].fill(0.0);
            for (r, e) in rhs[f..].iter_mut().zip(e_q_dot_qdot.iter()) {
                *r = -e;
            }
            lu_solve_slice(&self.k_lu, &self.perm, rhs, work);
        }
        mul_into(a_s, f, n, q.as_slice(), 1, self.u.as_mut_slice());
        mul_into(a_s, f, n, qd.as_slice(), 1, self.u_dot.as_mut_slice());
        // M_u = B_uᵀ M B_u
        let (mass_s, b_u) = (mass.as_slice(), self.b_u.as_slice());
        mul_into(mass_s, n, n, b_u, f, self.m_b_u.as_mut_slice());
        tr_mul_into(b_u, n, f, self.m_b_u.as_slice(), f, self.m_u.as_mut_slice());
        self.m_u_factor
            .as_mut_slice()
            .copy_from_slice(self.m_u.as_slice());
        cholesky_in_place(&mut self.m_u_factor, "M_u")?;
        tr_mul_into(b_u, n, f, gravity.as_slice(), 1, self.n_u.as_mut_slice());
        // C_u u̇ + N_u = B_uᵀ (C q̇ + N + M Ḃ_u u̇)
        self.work.as_mut_slice().copy_from_slice(nle.as_slice());
        let work = self.work.as_mut_slice();
        mul_add_into(mass_s, n, n, self.b_u_dot_u_dot.as_slice(), 1, work);
        let out = self.c_u_u_dot_plus_n_u.as_mut_slice();
        tr_mul_into(b_u, n, f, self.work.as_slice(), 1, out);
        let inputs: [CheckedInput<'_>; 2] = [("q", q.as_slice(), 1), ("v", qd.as_slice(), 2)];
        const F: &str = "PartitionData::update";
        let outputs = [
            ("B_u", self.b_u.as_slice()),
            ("Ḃ_u u̇", self.b_u_dot_u_dot.as_slice()),
            ("u", self.u.as_slice()),
            ("u̇", self.u_dot.as_slice()),
            ("M_u", self.m_u.as_slice()),
            ("N_u", self.n_u.as_slice()),
            ("C_u u̇ + N_u", self.c_u_u_dot_plus_n_u.as_slice()),
        ];
        check_outputs(F, &outputs, &inputs)?;
        if cd.has_full_update() {
            let (e_q_dot, coriolis) = (cd.e_q_dot()?, cd.coriolis()?);
            // Ḃ_u = −K⁻¹ [0; Ė_q B_u]
            if let Some((_, ct)) = partition.split() {
                // −Cᵀ G⁻¹ Ė_q B_u (see above)
                let (e_q_dot_s, b_u) = (e_q_dot.as_slice(), self.b_u.as_slice());
                mul_into(e_q_dot_s, m, n, b_u, f, self.h.as_mut_slice());
                let gw = self.g_work.as_mut_slice();
                lu_solve_columns(&self.g_lu, &self.g_perm, self.h.as_mut_slice(), gw);
                let out = self.b_u_dot.as_mut_slice();
                mul_into(ct.as_slice(), n, m, self.h.as_slice(), f, out);
                for x in out.iter_mut() {
                    *x = -*x;
                }
            } else {
                for i in 0..f {
                    self.rhs.fill(0.0);
                    for r in 0..m {
                        let mut s = 0.0;
                        for j in 0..n {
                            s += e_q_dot[(r, j)] * self.b_u[(j, i)];
                        }
                        self.rhs[f + r] = -s;
                    }
                    lu_solve_slice(
                        &self.k_lu,
                        &self.perm,
                        self.rhs.as_mut_slice(),
                        self.work.as_mut_slice(),
                    );
                    self.b_u_dot.column_mut(i).copy_from(&self.rhs);
                }
            }
            // C_u = B_uᵀ (C B_u + M Ḃ_u)
            coriolis.mul_to(&self.b_u, &mut self.nf);
            self.nf.gemm(1.0, mass, &self.b_u_dot, 1.0);
            self.b_u.tr_mul_to(&self.nf, &mut self.c_u);
            let outputs = [
                ("Ḃ_u", self.b_u_dot.as_slice()),
                ("C_u", self.c_u.as_slice()),
            ];
            check_outputs(F, &outputs, &inputs)?;
            self.has_full = true;
        }
        Ok(())
    }
}
