//! The joint reference of a task: inverse kinematics along a path by continuation, for any
//! number of joints (`task.joint_reference()`).
//!
//! `q_d(t)` is the solution of the second-order reference dynamics
//!
//! `q̈ = J_W⁺ (V̇_d − J̇ q̇) + N_W (k_p (q_rest − q) − k_d q̇)`, `q̇(0) = J_W⁺ V_d(0)`,
//!
//! with `J_W⁺ = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹` the weighted least-norm inverse and
//! `N_W = I − J_W⁺ J` its null-space projector (n > 6; for n = 6 `J_W⁺ = J⁻¹`, `N = 0`; for
//! n < 6 the least-squares inverse `(JᵀJ)⁻¹Jᵀ`, `N = 0`, and the path must be one the robot
//! can follow exactly: a gantry's fixed orientation). So `J q̈ + J̇ q̇ = V̇_d`: the tool
//! follows `g_d` while the null-space motion is drawn to `rest_posture` like a critically
//! damped spring. The reference is integrated with the classical Runge–Kutta method on a
//! grid (knots at the path's breakpoints); at each knot `q` is projected back on the
//! path's pose by Newton's method and `q̇` on `J q̇ = V_d` (removing the integration's
//! drift), `q̈` is evaluated there, and between knots `q_d` is the quintic Hermite
//! interpolant of `(q, q̇, q̈)` at both ends. `q_d` is therefore C² inside every piece
//! between breakpoints (left and right limits are stored at a breakpoint), its derivatives
//! are exactly `q̇_d`, `q̈_d`, and it reaches the path's pose to the interpolation error
//! (`O(h⁶)`: ~1e-13 m on the tasks tested). Evaluation allocates nothing.
//!
//! Without a null space (n ≤ 6) the knot does not depend on the integration: `q` is the
//! pose's projection of any nearby prediction (to Newton's tolerance) and `q̇ = J_W⁺ V_d`
//! there. The set-up then predicts the next knot by extrapolating the quintic Hermite
//! piece of the last two knots one step (a second-order Taylor step on a piece's first
//! step) instead of RK4's three evaluations of the reference dynamics: the knots equal
//! RK4's to 1.5e-13 (`tests/reference_setup.rs`), and the UR5 raster's set-up takes
//! 37.4 M instructions instead of 71.5 M (callgrind; Newton still takes one iteration at
//! 1 338 of its 2 004 knots, against every knot after a second-order Taylor step).
//!
//! `σ_min(J)` at each knot ([`PathJointReference::knot_sigma_min`]) agrees with the SVD
//! of `J` to rounding (≤ 3.1e-15 relative on the tasks tested): for n ≥ 6 it is computed
//! by inverse iteration warm-started from the last knot and accepted only with a
//! certified bound (5e-15 relative) on the iteration's error, else by the SVD.
//!
//! Refusals, naming the time: a pose Newton cannot reach ([`Error::PathUnreachable`]: the
//! path leaves the workspace) and `σ_min(J)` below the limit ([`Error::SingularPath`]).

use nalgebra::{DMatrix, Matrix6, Matrix6xX, Vector6};

use hfmc_core::algorithms::{frame_jacobian, frame_jdot_qdot, frame_jdot_qdot_from_poses};
use hfmc_core::{Data, FrameId, Model};

use crate::error::{Error, Result};
use crate::ik::{IkOptions, IkSolver};
use crate::paths::{Path, PoseSample};
use crate::simulation::JointReferenceSource;

/// Options of the joint reference (`Task::reference_options`).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceOptions {
    /// Largest spacing of the grid (s, default 5 ms).
    pub grid_step: f64,
    /// Smallest `σ_min(J)` accepted along the path (default 1e-3).
    pub min_sigma: f64,
    /// Stiffness `k_p` of the null-space spring to the rest posture (1/s², default 4).
    pub null_kp: f64,
    /// Its damping `k_d` (1/s; `None`: critical, `2√k_p`).
    pub null_kd: Option<f64>,
    /// Joint weights `W` of the least-norm step (n, > 0; `None`: all 1).
    pub weights: Option<Vec<f64>>,
}

impl Default for ReferenceOptions {
    fn default() -> Self {
        Self {
            grid_step: 5e-3,
            min_sigma: 1e-3,
            null_kp: 4.0,
            null_kd: None,
            weights: None,
        }
    }
}

/// The joint reference along a path (see the module docs).
#[derive(Clone, Debug)]
pub struct PathJointReference {
    n: usize,
    /// Knot times, non-decreasing: a breakpoint appears twice (left, right limits).
    knots: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    sigma: Vec<f64>,
    duration: f64,
}

/// Workspace of the reference dynamics: `J`, `J_W⁺` at one `q` and the buffers of a knot,
/// all allocated once.
struct Dynamics<'a> {
    model: &'a Model,
    frame: FrameId,
    data: Data,
    n: usize,
    winv: Vec<f64>,
    rest: Option<Vec<f64>>,
    kp: f64,
    kd: f64,
    /// `J` at `jq` (when `j_valid`).
    j: Matrix6xX<f64>,
    /// `J_W⁺` at `jq`, n×6 row by row: `p[6 c + b]`.
    p: Vec<f64>,
    /// The `q` of `j` and `p`: a knot asks for them at the same `q` several times
    /// (velocity projection, `q̈`, `σ_min`).
    jq: Vec<f64>,
    j_valid: bool,
    /// The `q` of the joint placements held in `data` (written by every
    /// [`Self::set_jacobian_at`]): `J̇ q̇` at that `q` reuses its poses.
    fk_q: Vec<f64>,
    fk_valid: bool,
    /// The null-space pull (n).
    pull: Vec<f64>,
    /// The smallest singular value's state (see [`SigmaMin`]).
    sigma: SigmaMin,
    /// All weights 1 (then `G = J W⁻¹ Jᵀ` of [`Self::pinv`] is `J Jᵀ`).
    unweighted: bool,
    /// `J Jᵀ` of the last [`Self::pinv`] when `unweighted` (n ≥ 6).
    gram: Option<Matrix6<f64>>,
}

/// `y_c = Σ_b A[c, b] x_b` for the n×6 row-by-row `a`, summed in the order of nalgebra's
/// matrix–vector product (`b = 0, 1, …`), so that the values are those of `&A * x`.
#[inline]
fn mul_n6(a: &[f64], x: &[f64; 6], c: usize) -> f64 {
    let r = &a[6 * c..6 * c + 6];
    // (`s += p` is `p + s` bit for bit: IEEE addition commutes)
    let mut s = r[0] * x[0];
    for b in 1..6 {
        s += r[b] * x[b];
    }
    s
}

/// `y = J x` (6) for the 6×n `j`, in the order of nalgebra's matrix–vector product.
#[inline]
fn mul_j(j: &Matrix6xX<f64>, x: &[f64]) -> [f64; 6] {
    let mut y = [0.0; 6];
    for (r, yr) in y.iter_mut().enumerate() {
        *yr = j[(r, 0)] * x[0];
    }
    for (c, xc) in x.iter().enumerate().skip(1) {
        for (r, yr) in y.iter_mut().enumerate() {
            *yr += j[(r, c)] * xc;
        }
    }
    y
}

impl Dynamics<'_> {
    /// `J`, `J_W⁺` at `q` into `j`, `p` (nothing to do when they are at `q` already: both
    /// are functions of `q` alone); the joint placements in `data` are at `q` after a
    /// recomputation.
    fn set_jacobian_at(&mut self, q: &[f64], t: f64) -> Result<()> {
        if self.j_valid && self.jq.as_slice() == q {
            return Ok(());
        }
        self.j_valid = false;
        self.fk_valid = false;
        self.gram = None;
        let j = frame_jacobian(self.model, &mut self.data, q, self.frame)?;
        self.j.copy_from(j);
        self.fk_q.copy_from_slice(q);
        self.fk_valid = true;
        self.jq.copy_from_slice(q);
        self.pinv(t)?;
        self.j_valid = true;
        Ok(())
    }

    /// `J` at `q` given (from the IK solver's last iterate), and `J_W⁺` from it; `data`'s
    /// forward kinematics are not at `q`.
    fn set_jacobian(&mut self, q: &[f64], j: &Matrix6xX<f64>, t: f64) -> Result<()> {
        self.j_valid = false;
        self.gram = None;
        self.j.copy_from(j);
        self.jq.copy_from_slice(q);
        self.pinv(t)?;
        self.j_valid = true;
        Ok(())
    }

    /// `J_W⁺` (n×6) of `self.j` into `self.p`.
    fn pinv(&mut self, t: f64) -> Result<()> {
        let n = self.n;
        let j = &self.j;
        // a rank-deficient J: σ_min(J) = 0 to working precision
        let singular = || Error::SingularPath {
            t,
            sigma_min: 0.0,
            limit: 0.0,
        };
        if n >= 6 {
            // G = J W⁻¹ Jᵀ (6×6, on the stack) and J_W⁺ = W⁻¹Jᵀ G⁻¹: row i of J_W⁺ is
            // w⁻¹_i (G⁻¹ J_i)ᵀ for the column J_i of J (G is symmetric)
            let mut g = Matrix6::<f64>::zeros();
            for c in 0..n {
                let (col, w) = (j.column(c), self.winv[c]);
                for b in 0..6 {
                    let x = w * col[b];
                    for a in b..6 {
                        g[(a, b)] += col[a] * x;
                    }
                }
            }
            for b in 0..6 {
                for a in b + 1..6 {
                    g[(b, a)] = g[(a, b)];
                }
            }
            // unweighted, G is J Jᵀ as σ_min forms it (the same sums): keep it
            self.gram = if self.unweighted { Some(g) } else { None };
            let chol = g.cholesky().ok_or_else(singular)?;
            for c in 0..n {
                let mut x = Vector6::from_iterator(j.column(c).iter().copied());
                chol.solve_mut(&mut x);
                for b in 0..6 {
                    self.p[6 * c + b] = self.winv[c] * x[b];
                }
            }
        } else {
            // the least-squares inverse (JᵀJ)⁻¹Jᵀ (n < 6: set-up of a gantry, not a hot
            // path)
            let jd = DMatrix::from_iterator(6, n, j.iter().copied());
            let g = jd.transpose() * &jd;
            let chol = g.cholesky().ok_or_else(singular)?;
            let p = chol.solve(&jd.transpose());
            for c in 0..n {
                for b in 0..6 {
                    self.p[6 * c + b] = p[(c, b)];
                }
            }
        }
        Ok(())
    }

    /// `J̇ q̇` at `(q, q̇)`, from the poses in `data` when they are at `q`.
    fn jdot_qdot(&mut self, q: &[f64], qd: &[f64]) -> Result<Vector6<f64>> {
        if self.fk_valid && self.fk_q.as_slice() == q {
            Ok(frame_jdot_qdot_from_poses(
                self.model,
                &mut self.data,
                qd,
                self.frame,
            )?)
        } else {
            self.fk_valid = false;
            let a = frame_jdot_qdot(self.model, &mut self.data, q, qd, self.frame)?;
            self.fk_q.copy_from_slice(q);
            self.fk_valid = true;
            Ok(a)
        }
    }

    /// `q̈` of the reference dynamics at `(q, q̇)` for the path sample `s` into `out`.
    fn qdd(
        &mut self,
        t: f64,
        s: &PoseSample,
        q: &[f64],
        qd: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        self.set_jacobian_at(q, t)?;
        let jdqd = self.jdot_qdot(q, qd)?;
        self.accel(s, q, qd, &jdqd, out);
        Ok(())
    }

    /// `q̈` from `J`, `J_W⁺` (at `q`) and `J̇ q̇` into `out`.
    fn accel(
        &mut self,
        s: &PoseSample,
        q: &[f64],
        qd: &[f64],
        jdqd: &Vector6<f64>,
        out: &mut [f64],
    ) {
        let n = self.n;
        let b: Vector6<f64> = s.twist_dot.to_vector() - jdqd;
        let b: [f64; 6] = b.into();
        for (c, o) in out.iter_mut().enumerate() {
            *o = mul_n6(&self.p, &b, c);
        }
        if n > 6 {
            match &self.rest {
                Some(r) => {
                    for (((p, r), q), v) in self.pull.iter_mut().zip(r).zip(q).zip(qd) {
                        *p = (r - q) * self.kp - v * self.kd;
                    }
                }
                None => {
                    for (p, v) in self.pull.iter_mut().zip(qd) {
                        *p = -v * self.kd;
                    }
                }
            }
            // N_W pull = pull − J_W⁺ J pull
            let jp = mul_j(&self.j, &self.pull);
            for (c, o) in out.iter_mut().enumerate() {
                *o += self.pull[c] - mul_n6(&self.p, &jp, c);
            }
        }
    }

    /// Projects `qd` on `J q̇ = V` (keeping its null-space part) with `J`, `J_W⁺` at `q`;
    /// for n < 6 checks the twist is reachable.
    fn project_velocity(&mut self, t: f64, s: &PoseSample, qd: &mut [f64]) -> Result<()> {
        let v: [f64; 6] = s.twist.to_vector().into();
        let jqd = mul_j(&self.j, qd);
        let r: [f64; 6] = std::array::from_fn(|a| v[a] - jqd[a]);
        for (c, x) in qd.iter_mut().enumerate() {
            *x += mul_n6(&self.p, &r, c);
        }
        if self.n < 6 {
            let jn = mul_j(&self.j, qd);
            let res = (0..6).fold(0.0f64, |m, a| m.max((v[a] - jn[a]).abs()));
            let vmax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if res > 1e-9 * (1.0 + vmax) {
                return Err(Error::PathUnreachable {
                    t,
                    residual: res,
                    reason: format!(
                        "the robot's {} joints cannot produce the path's twist",
                        self.n
                    ),
                });
            }
        }
        Ok(())
    }
}

/// `σ_min(J)` at the knots, for n ≥ 6 without a full SVD where that is exact enough.
///
/// The left singular vector `u` of `σ_min` is the eigenvector of the smallest eigenvalue
/// of `G = J Jᵀ` (6×6). It changes little from knot to knot, so inverse iteration on
/// `G − μI` (shift `μ` just below the last knot's `σ_min²`, unshifted if that is not
/// positive definite) from the last knot's `u` converges in a few steps; the first knot
/// starts from the eigenvector of a symmetric eigen-decomposition. The value is then
/// taken from `J` itself, `σ = ‖Jᵀx‖` for the unit iterate `x` (no squaring: `σ ≥ σ_min`
/// and `σ² − σ_min² ≤ (λ_max − λ_min) sin²θ`, `θ` the angle between `x` and `u`), and it
/// is accepted only with a bound on that error: `λ₂(G) ≥ ν` is certified by the inertia
/// of an `LDLᵀ` factorisation of `G − νI` (exactly one negative pivot, Sylvester's law,
/// less the factorisation's backward error), so `sin θ ≤ (‖Gx − ρx‖ + δ)/(ν − ρ)`
/// (Davis–Kahan, `δ` the rounding of `G`), and `x` is accepted when
/// `tr(G) sin²θ / ρ ≤ 1e-14` (`σ` exact to ~5e-15 relative besides the rounding of
/// `‖Jᵀx‖`, of the order of an SVD's own). Otherwise, and for n < 6, the SVD of `J`.
#[derive(Clone, Debug, Default)]
struct SigmaMin {
    /// The last knot's unit `x` (when `warm`) and its `ρ = xᵀGx`.
    u: [f64; 6],
    rho: f64,
    /// `ν/ρ` of the last knot's certificate.
    nu_ratio: f64,
    warm: bool,
}

/// Number of negative pivots of the `LDLᵀ` factorisation (no pivoting) of the symmetric
/// `m` and a bound on its backward error (the eigenvalues are those of `m + E`, `‖E‖₂ ≤`
/// the bound); `None` if a pivot is too small to decide.
fn negative_pivots(m: &Matrix6<f64>, scale: f64) -> Option<(usize, f64)> {
    let mut l = [[0.0f64; 6]; 6];
    let mut d = [0.0f64; 6];
    let mut neg = 0;
    let mut err = 0.0;
    for k in 0..6 {
        let mut dk = m[(k, k)];
        for jj in 0..k {
            dk -= l[k][jj] * l[k][jj] * d[jj];
        }
        if dk.is_nan() || dk.abs() <= 1e-10 * scale {
            return None;
        }
        d[k] = dk;
        if dk < 0.0 {
            neg += 1;
        }
        l[k][k] = 1.0;
        let mut lmax = 1.0f64;
        for i in k + 1..6 {
            let mut s = m[(i, k)];
            for jj in 0..k {
                s -= l[i][jj] * l[k][jj] * d[jj];
            }
            let x = s / dk;
            if !x.is_finite() {
                return None;
            }
            l[i][k] = x;
            lmax = lmax.max(x.abs());
        }
        // |E| ≤ γ |L||D||Lᵀ| (γ = 7u for 6×6, rounded up), ‖·‖₂ ≤ 6 max entry
        err += dk.abs() * lmax * lmax;
    }
    Some((neg, 6.0 * 8.0 * f64::EPSILON * err))
}

impl SigmaMin {
    /// `σ_min(j)` (see the type's docs); `gram`: `j jᵀ` if known, summed as [`Self::fast`]
    /// does.
    fn of(&mut self, j: &Matrix6xX<f64>, gram: Option<&Matrix6<f64>>, ik: &mut IkSolver) -> f64 {
        let n = j.ncols();
        if n < 6 {
            return ik.sigma_min_of_jacobian(j);
        }
        if let Some(s) = self.fast(j, gram) {
            return s;
        }
        self.warm = false;
        if n == 6 {
            Matrix6::from_fn(|r, c| j[(r, c)]).singular_values().min()
        } else {
            j.clone().singular_values().min()
        }
    }

    fn fast(&mut self, j: &Matrix6xX<f64>, gram: Option<&Matrix6<f64>>) -> Option<f64> {
        let n = j.ncols();
        let g = match gram {
            Some(g) => *g,
            None => {
                let mut g = Matrix6::<f64>::zeros();
                for c in 0..n {
                    let col = j.column(c);
                    for b in 0..6 {
                        let x = col[b];
                        for a in b..6 {
                            g[(a, b)] += col[a] * x;
                        }
                    }
                }
                for b in 0..6 {
                    for a in b + 1..6 {
                        g[(b, a)] = g[(a, b)];
                    }
                }
                g
            }
        };
        let tr = g.trace();
        if !(tr.is_finite() && tr > 0.0) {
            return None;
        }
        // ‖Ĝ − J Jᵀ‖₂ ≤ n u tr(G) (rounded up), and the residual's own rounding
        let delta = 2.0 * (n as f64 + 2.0) * f64::EPSILON * tr;
        let mut x = if self.warm {
            Vector6::from(self.u)
        } else {
            let e = g.symmetric_eigen();
            e.eigenvectors.column(e.eigenvalues.imin()).into_owned()
        };
        // the shift: just below the last σ_min² (G − μI positive definite), else none
        let mut chol = None;
        if self.warm {
            for f in [0.999, 0.99, 0.9] {
                chol = (g - Matrix6::identity() * (f * self.rho)).cholesky();
                if chol.is_some() {
                    break;
                }
            }
        }
        let chol = match chol {
            Some(c) => c,
            None => g.cholesky()?,
        };
        let nx = x.norm();
        if !(nx.is_finite() && nx > 0.0) {
            return None;
        }
        x /= nx;
        let mut nu: Option<f64> = None;
        for _ in 0..30 {
            chol.solve_mut(&mut x);
            let nx = x.norm();
            if !(nx.is_finite() && nx > 0.0) {
                return None;
            }
            x /= nx;
            let gx = g * x;
            let rho = x.dot(&gx);
            let r = (gx - x * rho).norm();
            if !(rho > 0.0 && r <= 1e-3 * rho) {
                continue;
            }
            let nu = match nu {
                Some(v) => v,
                None => {
                    // the largest candidate ν with exactly one eigenvalue of G below it
                    // (from one step above the last knot's: it changes little)
                    let mut found = None;
                    let top = if self.warm {
                        1.6 * self.nu_ratio
                    } else {
                        f64::INFINITY
                    };
                    for f in [16.0, 8.0, 4.0, 2.0, 1.5, 1.25, 1.1, 1.05] {
                        if f > top {
                            continue;
                        }
                        let v = f * rho;
                        if let Some((1, err)) = negative_pivots(&(g - Matrix6::identity() * v), tr)
                        {
                            found = Some(v - err);
                            break;
                        }
                    }
                    let v = found?;
                    nu = Some(v);
                    v
                }
            };
            let gap = nu - rho - delta;
            if gap.is_nan() || gap <= 0.0 {
                return None;
            }
            let sin = (r + delta) / gap;
            if tr * sin * sin <= 1e-14 * rho {
                self.nu_ratio = nu / rho;
                self.u = x.into();
                self.rho = rho;
                self.warm = true;
                let mut s2 = 0.0;
                for c in 0..n {
                    let v = j.column(c).dot(&x);
                    s2 += v * v;
                }
                return Some(s2.sqrt());
            }
        }
        None
    }
}

/// The path sample at `t`; `left`: the left limit at a breakpoint (one ulp before).
fn sample(path: &dyn Path, t: f64, left: bool) -> Result<PoseSample> {
    if left && t > 0.0 && path.breakpoints().contains(&t) {
        path.eval(f64::from_bits(t.to_bits() - 1))
    } else {
        path.eval(t)
    }
}

impl PathJointReference {
    /// Builds the reference of `frame` of `model` along `path` from `q_seed` (solved on
    /// the pose at `t = 0` by damped Newton; for n > 6 first drawn to `rest` in the null
    /// space). `rest` (n) is the null-space target (n > 6 only).
    pub fn new(
        model: &Model,
        frame: FrameId,
        path: &dyn Path,
        q_seed: &[f64],
        rest: Option<&[f64]>,
        options: &ReferenceOptions,
    ) -> Result<Self> {
        Self::new_until(model, frame, path, q_seed, rest, options, path.duration())
    }

    /// [`new`](Self::new) over `[0, t_stop]` only: the knots are those of the whole
    /// path's reference up to the first knot at or after `t_stop` (so on `[0, t_stop]` it
    /// equals the whole path's reference bit for bit); beyond the last knot it is that
    /// knot's Taylor polynomial. A simulation to `t_end` builds no more than it uses.
    #[allow(clippy::too_many_arguments)]
    pub fn new_until(
        model: &Model,
        frame: FrameId,
        path: &dyn Path,
        q_seed: &[f64],
        rest: Option<&[f64]>,
        options: &ReferenceOptions,
        t_stop: f64,
    ) -> Result<Self> {
        hfmc_core::error::check_finite("t_stop", &[t_stop])?;
        let n = model.dof();
        hfmc_core::error::check_vector("q_seed", q_seed, n)?;
        crate::paths::check_positive("grid_step", options.grid_step)?;
        if !(options.min_sigma.is_finite() && options.min_sigma >= 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "min_sigma".into(),
                reason: format!("must be finite and ≥ 0, got {}", options.min_sigma),
            }
            .into());
        }
        if !(options.null_kp.is_finite() && options.null_kp >= 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "null_kp".into(),
                reason: format!("must be finite and ≥ 0, got {}", options.null_kp),
            }
            .into());
        }
        let kd = options.null_kd.unwrap_or(2.0 * options.null_kp.sqrt());
        if !(kd.is_finite() && kd >= 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "null_kd".into(),
                reason: format!("must be finite and ≥ 0, got {kd}"),
            }
            .into());
        }
        let winv = match &options.weights {
            Some(w) => {
                hfmc_core::error::check_vector("weights", w, n)?;
                if let Some(i) = w.iter().position(|&x| x <= 0.0) {
                    return Err(hfmc_core::Error::InvalidParameter {
                        what: "weights".into(),
                        reason: format!("weight {i} is {} (must be > 0)", w[i]),
                    }
                    .into());
                }
                w.iter().map(|x| 1.0 / x).collect()
            }
            None => vec![1.0; n],
        };
        let rest = match rest {
            Some(r) => {
                hfmc_core::error::check_vector("rest_posture", r, n)?;
                Some(r.to_vec())
            }
            None => None,
        };
        let duration = path.duration();
        let mut ik = IkSolver::new(model, frame, IkOptions::default())?;
        let unreachable = |t: f64, e: Error| match e {
            Error::IkNotConverged {
                residual, reason, ..
            } => Error::PathUnreachable {
                t,
                residual,
                reason: reason.to_string(),
            },
            other => other,
        };
        let mut dynamics = Dynamics {
            model,
            frame,
            data: Data::new(model),
            n,
            winv,
            rest,
            kp: options.null_kp,
            kd,
            j: Matrix6xX::zeros(n),
            p: vec![0.0; 6 * n],
            jq: vec![0.0; n],
            j_valid: false,
            fk_q: vec![0.0; n],
            fk_valid: false,
            pull: vec![0.0; n],
            sigma: SigmaMin::default(),
            unweighted: options
                .weights
                .as_ref()
                .is_none_or(|w| w.iter().all(|&x| x == 1.0)),
            gram: None,
        };
        // q(0): damped Newton from the seed, then (n > 6) drawn to the rest posture
        let s0 = path.eval(0.0)?;
        let mut q = q_seed.to_vec();
        ik.solve(&s0.pose, &mut q)
            .map_err(|e| unreachable(0.0, e))?;
        if n > 6
            && let Some(r) = dynamics.rest.clone()
        {
            let mut d = vec![0.0; n];
            let mut step = vec![0.0; n];
            for _ in 0..200 {
                dynamics.set_jacobian_at(&q, 0.0)?;
                for i in 0..n {
                    d[i] = r[i] - q[i];
                }
                // step = d − J_W⁺ J d
                let jd = mul_j(&dynamics.j, &d);
                for (c, s) in step.iter_mut().enumerate() {
                    *s = d[c] - mul_n6(&dynamics.p, &jd, c);
                }
                if step.iter().fold(0.0f64, |m, x| m.max(x.abs())) < 1e-12 {
                    break;
                }
                for (qi, si) in q.iter_mut().zip(step.iter()) {
                    *qi += 0.5 * si;
                }
                ik.solve(&s0.pose, &mut q)
                    .map_err(|e| unreachable(0.0, e))?;
            }
        }
        ik.set_options(IkOptions::tracking())?;
        let mut qd = vec![0.0; n];
        dynamics.set_jacobian_at(&q, 0.0)?;
        dynamics.project_velocity(0.0, &s0, &mut qd)?;
        // knots: [0, breakpoints (twice), T], pieces cut into equal steps ≤ grid_step
        let mut pieces = vec![0.0];
        pieces.extend(
            path.breakpoints()
                .iter()
                .copied()
                .filter(|&b| b > 0.0 && b < duration),
        );
        pieces.push(duration);
        let t_last = t_stop.clamp(0.0, duration);
        let capacity = ((t_last / options.grid_step).ceil() as usize)
            .saturating_add(2 * pieces.len() + 2)
            .min(1 << 24);
        let mut out = Self {
            n,
            knots: Vec::with_capacity(capacity),
            q: Vec::with_capacity(capacity * n),
            qd: Vec::with_capacity(capacity * n),
            qdd: Vec::with_capacity(capacity * n),
            sigma: Vec::with_capacity(capacity),
            duration,
        };
        // a knot at t with the path's sample `s` there: `J`, `J_W⁺` are at `q` and
        // `jdqd` is `J̇ q̇` at `(q, q̇)`; `sigma`: `σ_min(J)` when known (a second knot at
        // the same `q`, the right limit at a breakpoint)
        let mut acc = vec![0.0; n];
        let mut push = |out: &mut Self,
                        dyn_: &mut Dynamics,
                        ik: &mut IkSolver,
                        t: f64,
                        s: &PoseSample,
                        q: &[f64],
                        qd: &[f64],
                        jdqd: &Vector6<f64>,
                        sigma: Option<f64>|
         -> Result<f64> {
            dyn_.accel(s, q, qd, jdqd, &mut acc);
            let sigma = match sigma {
                Some(s) => s,
                None => dyn_.sigma.of(&dyn_.j, dyn_.gram.as_ref(), ik),
            };
            if sigma < options.min_sigma {
                return Err(Error::SingularPath {
                    t,
                    sigma_min: sigma,
                    limit: options.min_sigma,
                });
            }
            out.knots.push(t);
            out.q.extend_from_slice(q);
            out.qd.extend_from_slice(qd);
            out.qdd.extend_from_slice(&acc);
            out.sigma.push(sigma);
            Ok(sigma)
        };
        let jdqd0 = dynamics.jdot_qdot(&q, &qd)?;
        push(
            &mut out,
            &mut dynamics,
            &mut ik,
            0.0,
            &s0,
            &q,
            &qd,
            &jdqd0,
            None,
        )?;
        let nn = n;
        // the RK4 stages (n each)
        let mut k1v = vec![0.0; n];
        let mut k1a = vec![0.0; n];
        let (mut q2, mut v2, mut k2a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut q3, mut v3, mut k3a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut q4, mut v4, mut k4a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let add = |y: &mut [f64], x: &[f64], d: &[f64], c: f64| {
            for ((y, a), b) in y.iter_mut().zip(x).zip(d) {
                *y = a + c * b;
            }
        };
        'pieces: for (pi, w) in pieces.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let steps = (((b - a) / options.grid_step) - 1e-9).ceil().max(1.0) as usize;
            for k in 1..=steps {
                let t0 = a + (b - a) * ((k - 1) as f64) / (steps as f64);
                let t1 = if k == steps {
                    b
                } else {
                    a + (b - a) * (k as f64) / (steps as f64)
                };
                let h = t1 - t0;
                // the path at t1, left limit: RK4's stage 4 (n > 6), the projection and,
                // where the left limit is the sample, the knot
                let s1 = sample(path, t1, true)?;
                // the q̈ just stored with the knot at t0 (the same path sample, right
                // limit, and the same projected (q, q̇))
                let qdd0 = &out.qdd[out.qdd.len() - nn..];
                if nn <= 6 {
                    // no null space: the knot is the pose's projection (Newton, to its
                    // tolerance) of any nearby q, and q̇ is J_W⁺ V_d there, whatever the
                    // prediction (q̇'s is only kept finite), so an extrapolation of the
                    // last knots stands in for RK4's three evaluations of the reference
                    // dynamics
                    let kk = out.knots.len();
                    let tau = if k > 1 { t0 - out.knots[kk - 2] } else { 0.0 };
                    if tau > 0.0 && (h - tau).abs() <= 1e-9 * tau {
                        // the quintic Hermite piece of the last two knots (equal steps),
                        // extrapolated one step: its basis at s = 2 is (−31, −14τ, −2τ²)
                        // for (q, q̇, q̈) at the earlier knot, (32, −16τ, 4τ²) at the later
                        let p = (kk - 2) * nn;
                        let (qa, va, aa) =
                            (&out.q[p..p + nn], &out.qd[p..p + nn], &out.qdd[p..p + nn]);
                        let (qb, vb, ab) = (
                            &out.q[p + nn..p + 2 * nn],
                            &out.qd[p + nn..p + 2 * nn],
                            &out.qdd[p + nn..p + 2 * nn],
                        );
                        for i in 0..nn {
                            q[i] = (32.0 * qb[i] - 31.0 * qa[i])
                                - tau
                                    * ((14.0 * va[i] + 16.0 * vb[i])
                                        + tau * (2.0 * aa[i] - 4.0 * ab[i]));
                            qd[i] += h * qdd0[i];
                        }
                    } else {
                        for i in 0..nn {
                            q[i] += h * (qd[i] + 0.5 * h * qdd0[i]);
                            qd[i] += h * qdd0[i];
                        }
                    }
                } else {
                    // RK4 on (q, q̇), the path sampled once at the midpoint (stages 2, 3)
                    let t_half = t0 + 0.5 * h;
                    let s_half = sample(path, t_half, false)?;
                    k1v.copy_from_slice(&qd);
                    k1a.copy_from_slice(qdd0);
                    add(&mut q2, &q, &k1v, 0.5 * h);
                    add(&mut v2, &qd, &k1a, 0.5 * h);
                    dynamics.qdd(t_half, &s_half, &q2, &v2, &mut k2a)?;
                    add(&mut q3, &q, &v2, 0.5 * h);
                    add(&mut v3, &qd, &k2a, 0.5 * h);
                    dynamics.qdd(t_half, &s_half, &q3, &v3, &mut k3a)?;
                    add(&mut q4, &q, &v3, h);
                    add(&mut v4, &qd, &k3a, h);
                    dynamics.qdd(t1, &s1, &q4, &v4, &mut k4a)?;
                    for i in 0..nn {
                        q[i] += h / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                        qd[i] += h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
                    }
                }
                // project on the path's pose and twist at t1: Newton leaves J and the
                // forward kinematics at its solution, which the velocity projection,
                // the knot's q̈ (J̇ q̇ from those poses) and σ_min use
                ik.solve(&s1.pose, &mut q).map_err(|e| unreachable(t1, e))?;
                let (j_sol, ik_model, ik_data) = ik.solution_kinematics();
                dynamics.set_jacobian(&q, j_sol, t1)?;
                dynamics.project_velocity(t1, &s1, &mut qd)?;
                let jdqd = frame_jdot_qdot_from_poses(ik_model, ik_data, &qd, frame)?;
                let last_of_piece = k == steps && pi + 2 < pieces.len();
                // the knot's sample: the left limit at the end of a piece, else the value
                // at t1 (the same as s1 unless t1 is a breakpoint, such as the path's end)
                let at_breakpoint = t1 > 0.0 && path.breakpoints().contains(&t1);
                let sigma = if last_of_piece || !at_breakpoint {
                    push(
                        &mut out,
                        &mut dynamics,
                        &mut ik,
                        t1,
                        &s1,
                        &q,
                        &qd,
                        &jdqd,
                        None,
                    )?
                } else {
                    let s = sample(path, t1, false)?;
                    push(
                        &mut out,
                        &mut dynamics,
                        &mut ik,
                        t1,
                        &s,
                        &q,
                        &qd,
                        &jdqd,
                        None,
                    )?
                };
                if last_of_piece {
                    // the right limit at the breakpoint (the same q, q̇: the same J, J̇ q̇
                    // and σ_min)
                    let s = sample(path, t1, false)?;
                    push(
                        &mut out,
                        &mut dynamics,
                        &mut ik,
                        t1,
                        &s,
                        &q,
                        &qd,
                        &jdqd,
                        Some(sigma),
                    )?;
                }
                if t1 >= t_stop {
                    break 'pieces;
                }
            }
        }
        Ok(out)
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// The path's duration.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The knot times (a breakpoint appears twice).
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// `σ_min(J)` at the knots.
    pub fn knot_sigma_min(&self) -> &[f64] {
        &self.sigma
    }

    /// `(q, q̇, q̈)` at the knots, knot by knot (`n` values each per knot, in the order of
    /// [`knots`](Self::knots)).
    pub fn knot_states(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.q, &self.qd, &self.qdd)
    }

    /// `(t, σ_min(J))` at the knot where `σ_min` is smallest.
    pub fn sigma_min(&self) -> (f64, f64) {
        let mut best = (0.0, f64::INFINITY);
        for (t, s) in self.knots.iter().zip(&self.sigma) {
            if *s < best.1 {
                best = (*t, *s);
            }
        }
        best
    }

    /// `(q_d, q̇_d, q̈_d)` at `t` into the three slices (n each): the quintic Hermite
    /// interpolant of the knots. Outside `[0, duration]` the end knot's second-order Taylor
    /// polynomial. Allocation-free.
    pub fn eval_into(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<()> {
        let n = self.n;
        hfmc_core::error::check_finite("t", &[t])?;
        for (what, x) in [("q", &*q), ("qd", &*qd), ("qdd", &*qdd)] {
            if x.len() != n {
                return Err(hfmc_core::Error::DimensionMismatch {
                    what: if what == "q" {
                        "q_d"
                    } else if what == "qd" {
                        "qd_d"
                    } else {
                        "qdd_d"
                    },
                    expected: n,
                    got: x.len(),
                }
                .into());
            }
        }
        let last = self.knots.len() - 1;
        if t <= self.knots[0] || t >= self.knots[last] {
            let k = if t <= self.knots[0] { 0 } else { last };
            let dt = t - self.knots[k];
            for i in 0..n {
                let (p, v, a) = (self.q[k * n + i], self.qd[k * n + i], self.qdd[k * n + i]);
                q[i] = p + dt * v + 0.5 * dt * dt * a;
                qd[i] = v + dt * a;
                qdd[i] = a;
            }
            return Ok(());
        }
        // interval [k, k+1] with knots[k] ≤ t < knots[k+1] (zero-length ones skipped)
        let k = self.knots.partition_point(|&x| x <= t) - 1;
        let (ta, tb) = (self.knots[k], self.knots[k + 1]);
        let h = tb - ta;
        let s = (t - ta) / h;
        let b = hermite5(s);
        let (a0, a1) = (k * n, (k + 1) * n);
        for i in 0..n {
            let c = [
                self.q[a0 + i],
                h * self.qd[a0 + i],
                h * h * self.qdd[a0 + i],
                self.q[a1 + i],
                h * self.qd[a1 + i],
                h * h * self.qdd[a1 + i],
            ];
            let (mut x, mut dx, mut ddx) = (0.0, 0.0, 0.0);
            for j in 0..6 {
                x += c[j] * b[0][j];
                dx += c[j] * b[1][j];
                ddx += c[j] * b[2][j];
            }
            q[i] = x;
            qd[i] = dx / h;
            qdd[i] = ddx / (h * h);
        }
        Ok(())
    }
}

/// The quintic Hermite basis at `s ∈ [0, 1]` and its first two derivatives in `s`, in the
/// order `(p0, v0, a0, p1, v1, a1)`.
fn hermite5(s: f64) -> [[f64; 6]; 3] {
    // coefficients of s^0..s^5
    const C: [[f64; 6]; 6] = [
        [1.0, 0.0, 0.0, -10.0, 15.0, -6.0],
        [0.0, 1.0, 0.0, -6.0, 8.0, -3.0],
        [0.0, 0.0, 0.5, -1.5, 1.5, -0.5],
        [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
        [0.0, 0.0, 0.0, -4.0, 7.0, -3.0],
        [0.0, 0.0, 0.0, 0.5, -1.0, 0.5],
    ];
    let mut out = [[0.0; 6]; 3];
    for (j, c) in C.iter().enumerate() {
        let (mut v, mut d, mut dd) = (0.0, 0.0, 0.0);
        for p in (0..6).rev() {
            dd = dd * s + d * 2.0;
            d = d * s + v;
            v = v * s + c[p];
        }
        out[0][j] = v;
        out[1][j] = d;
        out[2][j] = dd;
    }
    out
}

impl JointReferenceSource for PathJointReference {
    fn eval(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<()> {
        self.eval_into(t, q, qd, qdd)
    }
}

#[cfg(test)]
mod tests {
    use super::{SigmaMin, hermite5};
    use nalgebra::{DMatrix, Matrix6xX};

    /// A deterministic orthogonal k×k matrix (QR of a pseudo-random one), rotating with `t`.
    fn orthogonal(k: usize, seed: u64, t: f64) -> DMatrix<f64> {
        let mut x = seed;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = DMatrix::from_fn(k, k, |_, _| next());
        let b = DMatrix::from_fn(k, k, |_, _| next());
        (a + b * t).qr().q()
    }

    /// σ_min of a sequence of Jacobian-like 6×n matrices `U diag(σ) Vᵀ` whose smallest two
    /// singular values cross, become nearly equal, and whose condition reaches 1e4, against
    /// nalgebra's SVD: the fast path must be exact to 1e-12 relative whenever it answers,
    /// and it must answer on most of a smooth sequence.
    #[test]
    fn sigma_min_matches_the_svd_through_crossings_and_bad_conditioning() {
        for n in [6usize, 7] {
            let mut sig = SigmaMin::default();
            let (mut fast, mut total) = (0, 0);
            for k in 0..400 {
                let t = k as f64 * 5e-3;
                let u = orthogonal(6, 1, t);
                let v = orthogonal(n, 2, 0.5 * t);
                // the smallest two cross at t = 1 (the singular vector of σ_min jumps
                // from U's 6th column to its 5th), are nearly equal around it, and the
                // smallest falls to 1e-4 (condition 1e4) after t = 1.8
                let s6 = 0.05 + 0.02 * (t - 1.0);
                let s5 = 0.05 - 0.02 * (t - 1.0) + 1e-9;
                let (s5, s6) = if t > 1.8 { (s5, 1e-4) } else { (s5, s6) };
                let d = [1.0, 0.7, 0.4, 0.2, s5, s6];
                let mut m = DMatrix::zeros(6, n);
                for i in 0..6 {
                    m[(i, i)] = d[i];
                }
                let j = &u * m * v.transpose();
                let svd = j.clone().singular_values().min();
                let jx = Matrix6xX::from_iterator(n, j.iter().copied());
                total += 1;
                match sig.fast(&jx, None) {
                    Some(s) => {
                        fast += 1;
                        let rel = ((s - svd) / svd).abs();
                        assert!(rel <= 1e-12, "n {n} t {t}: {s:e} vs SVD {svd:e} ({rel:e})");
                    }
                    // the SVD's turn (near the crossing, at condition 1e4)
                    None => sig.warm = false,
                }
            }
            assert!(
                fast * 10 >= total * 8,
                "n {n}: fast path on {fast} of {total}"
            );
        }
    }

    #[test]
    fn hermite_basis_interpolates() {
        let b0 = hermite5(0.0);
        let b1 = hermite5(1.0);
        for j in 0..6 {
            for d in 0..3 {
                let want0 = if j == d { 1.0 } else { 0.0 };
                let want1 = if j == d + 3 { 1.0 } else { 0.0 };
                assert!((b0[d][j] - want0).abs() < 1e-15, "{d} {j}");
                assert!((b1[d][j] - want1).abs() < 1e-13, "{d} {j} {}", b1[d][j]);
            }
        }
    }
}
