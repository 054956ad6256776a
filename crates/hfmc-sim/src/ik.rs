//! Inverse kinematics on SE(3) and joint references `q_d(t)`, `q̇_d(t)`, `q̈_d(t)` from a
//! [`PoseReference`].
//!
//! * [`se3_log`], [`se3_exp`], [`so3_log`], [`pose_error`]: the exponential coordinates used
//!   as the pose error.
//! * [`IkSolver`]: damped Newton (Levenberg–Marquardt) IK for any [`Model`] and frame,
//!   allocation-free after construction; [`IkSolver::track`] continues a solution along a
//!   path; [`IkSolver::solve_multistart`] searches a branch from many seeds;
//!   [`IkSolver::joint_rates`] gives `q̇ = J⁻¹V`, `q̈ = J⁻¹(V̇ − J̇q̇)`.
//! * [`JointTrajectory`]: `q_d` precomputed on a fine grid by continuation, evaluated at any
//!   `t` by Newton iterations seeded from the Hermite interpolation of the grid (so the
//!   result is the IK solution to the solver's tolerance, not an interpolation), with
//!   `q̇_d`, `q̈_d` from the Jacobian. Allocation-free per evaluation.
//! * The paper arm's branch (`docs/polish-sphere.md` §3) lives in [`crate::paper`]
//!   (re-exported here: [`paper_arm_branch`], [`paper_arm_initial_guess`],
//!   [`paper_polish_trajectory`]).

use std::f64::consts::{PI, TAU};

use hfmc_core::algorithms::{
    forward_kinematics, frame_jacobian, frame_jacobian_and_pose, frame_jdot_qdot,
};
use hfmc_core::error::{check_finite, check_vector};
use hfmc_core::linalg::{cholesky_in_place, cholesky_solve_slice, lu_in_place, lu_solve_slice};
use hfmc_core::spatial::{Motion, Se3};
use hfmc_core::{Data, FrameId, Model};
use nalgebra::{DMatrix, DVector, Matrix6, Matrix6xX, Vector6};

use crate::error::{Error, Result};
use crate::reference::{PoseReference, PoseSample};

pub use crate::paper::branch::{
    PaperArmBranch, paper_arm_branch, paper_arm_branch_solution, paper_arm_initial_guess,
    paper_arm_seed_grid, paper_polish_trajectory,
};
/// The exponential coordinates live in `hfmc_core::spatial`; re-exported here.
pub use hfmc_core::spatial::{se3_exp, se3_log, so3_log};

// ---------------------------------------------------------------------------------------
// Exponential coordinates
// ---------------------------------------------------------------------------------------

/// The body-frame pose error `e = log(current⁻¹ · target)^∨` ([`se3_log`]): the body twist
/// (in `current`'s coordinates) that carries `current` to `target` in unit time. For a
/// configuration change `dq`, `current(q + dq) ≈ current(q)·exp(J dq)`, so
/// `e(q + dq) ≈ e(q) − J dq` near the solution and the Newton step is `dq = J⁻¹ e`.
pub fn pose_error(current: &Se3, target: &Se3) -> Motion {
    se3_log(&current.inverse().compose(target))
}

// ---------------------------------------------------------------------------------------
// Options, reports, samples
// ---------------------------------------------------------------------------------------

/// Options of the damped Newton iteration of [`IkSolver::solve`].
///
/// The step is `Δq = Jᵀ(JJᵀ + μ²I)⁻¹ e` (for `n ≥ 6`; `(JᵀJ + μ²I)⁻¹Jᵀ e`, the same vector,
/// for `n < 6`), scaled down to `‖Δq‖∞ ≤ max_step`. The damping follows Nielsen's gain-ratio
/// rule (Madsen, Nielsen & Tingleff, *Methods for non-linear least squares problems*,
/// 2004, §3.2): with `ϱ = (‖e‖² − ‖e_new‖²) / (‖e‖² − ‖e − JΔq‖²)` (actual over predicted
/// decrease), a step with `ϱ > 0` is accepted and `μ² ← μ²·max(1/3, 1 − (2ϱ − 1)³)`, `ν ← ν₀`
/// (and `μ ← 0`, a pure Newton step, once `μ < min_damping`); a step with `ϱ ≤ 0` is
/// rejected and `μ² ← μ²·ν`, `ν ← 2ν` (from `μ = 0`: `μ ← restart_damping`). Converged when
/// `‖e‖₂ ≤ tolerance` (`e` mixes metres and radians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkOptions {
    /// Convergence threshold on `‖e‖₂` (default `1e-13`).
    pub tolerance: f64,
    /// Maximal number of iterations, accepted and rejected steps together (default 500).
    pub max_iterations: usize,
    /// `μ` at the start (default `1e-2`; [`IkOptions::tracking`] uses 0).
    pub initial_damping: f64,
    /// `ν₀`: the factor by which `μ²` grows on the first rejected step in a row (doubling
    /// on each further one; default 2).
    pub damping_factor: f64,
    /// Below this `μ` is set to 0 (default `1e-9`).
    pub min_damping: f64,
    /// `μ` after a rejected pure Newton step (default `1e-3`).
    pub restart_damping: f64,
    /// Above this `μ` the iteration gives up: no step reduces the error (default `1e6`).
    pub max_damping: f64,
    /// Largest joint step `‖Δq‖∞` per iteration (default 1.0).
    pub max_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-13,
            max_iterations: 500,
            initial_damping: 1e-2,
            damping_factor: 2.0,
            min_damping: 1e-9,
            restart_damping: 1e-3,
            max_damping: 1e6,
            max_step: 1.0,
        }
    }
}

impl IkOptions {
    /// Options for seeds close to the solution (continuation, [`JointTrajectory`]): the
    /// defaults with `initial_damping = 0` (pure Newton while it reduces the error).
    pub fn tracking() -> Self {
        Self {
            initial_damping: 0.0,
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |what: &str, reason: String| -> Result<()> {
            Err(hfmc_core::Error::InvalidParameter {
                what: format!("IK option {what}"),
                reason,
            }
            .into())
        };
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad(
                "tolerance",
                format!("must be finite and > 0, got {}", self.tolerance),
            );
        }
        if !(self.initial_damping.is_finite() && self.initial_damping >= 0.0) {
            return bad(
                "initial_damping",
                format!("must be finite and ≥ 0, got {}", self.initial_damping),
            );
        }
        if !(self.damping_factor.is_finite() && self.damping_factor > 1.0) {
            return bad(
                "damping_factor",
                format!("must be finite and > 1, got {}", self.damping_factor),
            );
        }
        for (what, v) in [
            ("min_damping", self.min_damping),
            ("restart_damping", self.restart_damping),
            ("max_damping", self.max_damping),
            ("max_step", self.max_step),
        ] {
            if v.is_nan() || v <= 0.0 {
                return bad(what, format!("must be > 0, got {v}"));
            }
        }
        if self.restart_damping > self.max_damping {
            return bad(
                "restart_damping",
                format!(
                    "must not exceed max_damping {}, got {}",
                    self.max_damping, self.restart_damping
                ),
            );
        }
        Ok(())
    }
}

/// What a successful [`IkSolver::solve`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkReport {
    /// Iterations done (0 if the seed already met the tolerance).
    pub iterations: usize,
    /// `‖e‖₂` at the solution.
    pub residual: f64,
    /// The damping `μ` at the end.
    pub damping: f64,
}

/// A joint-space reference sample: `q_d`, `q̇_d`, `q̈_d` at `t`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointSample {
    /// Time.
    pub t: f64,
    /// `q_d(t)` (n).
    pub q: DVector<f64>,
    /// `q̇_d(t) = J⁻¹ V_d` (n).
    pub qd: DVector<f64>,
    /// `q̈_d(t) = J⁻¹ (V̇_d − J̇ q̇_d)` (n).
    pub qdd: DVector<f64>,
    /// Newton iterations the IK needed at `t`.
    pub iterations: usize,
    /// Pose error `‖e‖₂` of `q` at `t`.
    pub residual: f64,
}

impl JointSample {
    /// A zero sample for `n` joints (to be filled by [`JointTrajectory::eval_into`]).
    pub fn zeros(n: usize) -> Self {
        Self {
            t: 0.0,
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            qdd: DVector::zeros(n),
            iterations: 0,
            residual: 0.0,
        }
    }
}

/// Options of the continuation [`IkSolver::track`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContinuationOptions {
    /// Largest time step of the continuation (s): longer intervals between the requested
    /// times are subdivided (default `1e-3`).
    pub max_substep: f64,
    /// Largest allowed distance `‖q − q_pred‖∞` (rad) between a solution and its predictor
    /// `q + h q̇ + ½h² q̈`; a larger one means the iteration jumped to another branch and is
    /// an [`Error::Continuation`] (default 0.05).
    pub max_jump: f64,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        Self {
            max_substep: 1e-3,
            max_jump: 0.05,
        }
    }
}

/// The result of [`IkSolver::track`].
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// One sample per requested time.
    pub samples: Vec<JointSample>,
    /// `σ_min(J)` at each requested time.
    pub sigma_min: Vec<f64>,
}

/// The result of [`IkSolver::solve_multistart`].
#[derive(Clone, Debug, PartialEq)]
pub struct MultiStart {
    /// The accepted solution (the first seed, in seed order, whose solution was accepted).
    pub q: DVector<f64>,
    /// Seeds tried.
    pub tried: usize,
    /// Seeds whose Newton iteration converged.
    pub converged: usize,
    /// Converged solutions the predicate accepted.
    pub accepted: usize,
    /// Distinct accepted solutions (differing by more than `1e-6` rad in some coordinate,
    /// modulo 2π): 1 when the branch determines the solution uniquely.
    pub distinct: usize,
}

// ---------------------------------------------------------------------------------------
// The solver
// ---------------------------------------------------------------------------------------

/// Damped Newton (Levenberg–Marquardt) inverse kinematics of one frame of any [`Model`].
///
/// The pose error is the body-frame SE(3) logarithm `e = log(g(q)⁻¹ g_target)^∨`
/// ([`pose_error`]); the step and the damping are described in [`IkOptions`]. The solver
/// owns a copy of the model and all workspaces: after [`IkSolver::new`] none of
/// [`solve`](Self::solve), [`joint_rates`](Self::joint_rates),
/// [`sigma_min`](Self::sigma_min) allocates.
///
/// For `n ≠ 6` joints the rates are least-squares/minimum-norm solutions (see
/// [`joint_rates`](Self::joint_rates)).
#[derive(Clone, Debug)]
pub struct IkSolver {
    model: Model,
    data: Data,
    frame: FrameId,
    options: IkOptions,
    n: usize,
    /// `J` at the current (last accepted) iterate.
    jac: Matrix6xX<f64>,
    /// Gram matrix `JJᵀ` (6×6, n ≥ 6) or `JᵀJ` (n×n, n < 6), factored in place.
    gram: DMatrix<f64>,
    /// LU of `J` (n = 6 only).
    lu: DMatrix<f64>,
    perm: Vec<usize>,
    work: Vec<f64>,
    q_trial: Vec<f64>,
    dq: Vec<f64>,
    rhs: Vec<f64>,
}

impl IkSolver {
    /// A solver for `frame` of `model` (a copy of the model is kept).
    pub fn new(model: &Model, frame: FrameId, options: IkOptions) -> Result<Self> {
        options.validate()?;
        if frame.0 >= model.frames().len() {
            return Err(hfmc_core::Error::UnknownFrame {
                name: format!("#{}", frame.0),
            }
            .into());
        }
        let n = model.dof();
        if n == 0 {
            return Err(hfmc_core::Error::NoDof.into());
        }
        let m = n.min(6);
        let nlu = if n == 6 { 6 } else { 0 };
        Ok(Self {
            model: model.clone(),
            data: Data::new(model),
            frame,
            options,
            n,
            jac: Matrix6xX::zeros(n),
            gram: DMatrix::zeros(m, m),
            lu: DMatrix::zeros(nlu, nlu),
            perm: vec![0; n],
            work: vec![0.0; n.max(6)],
            q_trial: vec![0.0; n],
            dq: vec![0.0; n],
            rhs: vec![0.0; n.max(6)],
        })
    }

    /// A solver for the frame named `frame`.
    pub fn for_frame(model: &Model, frame: &str, options: IkOptions) -> Result<Self> {
        let id = model.frame_id(frame)?;
        Self::new(model, id, options)
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The frame.
    pub fn frame(&self) -> FrameId {
        self.frame
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// The options.
    pub fn options(&self) -> &IkOptions {
        &self.options
    }

    /// Replaces the options.
    pub fn set_options(&mut self, options: IkOptions) -> Result<()> {
        options.validate()?;
        self.options = options;
        Ok(())
    }

    /// The pose `world_from_frame` at `q` (forward kinematics).
    pub fn pose(&mut self, q: &[f64]) -> Result<Se3> {
        forward_kinematics(&self.model, &mut self.data, q)?;
        Ok(self.pose_from_data())
    }

    /// The frame pose from the last forward kinematics in `self.data`.
    fn pose_from_data(&self) -> Se3 {
        let f = self.model.frame(self.frame);
        match f.body {
            Some(b) => self.data.world_from_body[b].compose(&f.body_from_frame),
            None => f.body_from_frame,
        }
    }

    /// The pose error `log(g(q)⁻¹ target)^∨` at `q`; computes `J(q)` into `data.jacobian`.
    fn error_at(&mut self, q: &[f64], target: &Se3) -> Result<Vector6<f64>> {
        let (_, pose) = frame_jacobian_and_pose(&self.model, &mut self.data, q, self.frame)?;
        Ok(pose_error(&pose, target).to_vector())
    }

    /// The body-frame pose error [`pose_error`] of `g(q)` with respect to `target`.
    pub fn error(&mut self, q: &[f64], target: &Se3) -> Result<Motion> {
        Ok(Motion::from_vector(&self.error_at(q, target)?))
    }

    /// The damped step `Δq = Jᵀ(JJᵀ + μ²I)⁻¹ e` into `self.dq` from `self.jac`; `false` if
    /// the (damped) Gram matrix is not numerically positive definite.
    fn damped_step(&mut self, e: &Vector6<f64>, mu: f64) -> bool {
        let n = self.n;
        let mu2 = mu * mu;
        let j = &self.jac;
        if n >= 6 {
            for r in 0..6 {
                for c in 0..=r {
                    let mut s = 0.0;
                    for k in 0..n {
                        s += j[(r, k)] * j[(c, k)];
                    }
                    self.gram[(r, c)] = s;
                    self.gram[(c, r)] = s;
                }
                self.gram[(r, r)] += mu2;
            }
            if cholesky_in_place(&mut self.gram, "damped J Jᵀ").is_err() {
                return false;
            }
            self.rhs[..6].copy_from_slice(e.as_slice());
            cholesky_solve_slice(&self.gram, &mut self.rhs[..6]);
            for k in 0..n {
                let mut s = 0.0;
                for r in 0..6 {
                    s += j[(r, k)] * self.rhs[r];
                }
                self.dq[k] = s;
            }
        } else {
            for r in 0..n {
                for c in 0..=r {
                    let mut s = 0.0;
                    for k in 0..6 {
                        s += j[(k, r)] * j[(k, c)];
                    }
                    self.gram[(r, c)] = s;
                    self.gram[(c, r)] = s;
                }
                self.gram[(r, r)] += mu2;
                let mut s = 0.0;
                for k in 0..6 {
                    s += j[(k, r)] * e[k];
                }
                self.dq[r] = s;
            }
            if cholesky_in_place(&mut self.gram, "damped Jᵀ J").is_err() {
                return false;
            }
            cholesky_solve_slice(&self.gram, &mut self.dq);
        }
        self.dq.iter().all(|x| x.is_finite())
    }

    /// Solves `g(q) = target` by damped Newton from the seed in `q`; on success `q` holds the
    /// solution, on failure the best iterate found and the error is
    /// [`Error::IkNotConverged`] (residual, iterations, reason). Allocation-free.
    pub fn solve(&mut self, target: &Se3, q: &mut [f64]) -> Result<IkReport> {
        let n = self.n;
        check_vector("q", q, n)?;
        check_finite("target rotation", target.rot.as_slice())?;
        check_finite("target translation", target.trans.as_slice())?;
        let opts = self.options;
        let mut e = self.error_at(q, target)?;
        self.jac.copy_from(&self.data.jacobian);
        let mut res = e.norm();
        let not_converged =
            |residual: f64, iterations: usize, reason: &'static str| Error::IkNotConverged {
                residual,
                tolerance: opts.tolerance,
                iterations,
                reason,
            };
        if !res.is_finite() {
            return Err(not_converged(res, 0, "non-finite pose error at the seed"));
        }
        let mut mu = opts.initial_damping;
        let mut nu = opts.damping_factor;
        let mut iterations = 0;
        let mut q_trial = std::mem::take(&mut self.q_trial);
        let result = loop {
            if res <= opts.tolerance {
                break Ok(IkReport {
                    iterations,
                    residual: res,
                    damping: mu,
                });
            }
            if iterations >= opts.max_iterations {
                break Err(not_converged(res, iterations, "iteration limit reached"));
            }
            iterations += 1;
            if self.damped_step(&e, mu) {
                let amax = self.dq.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let scale = if amax > opts.max_step {
                    opts.max_step / amax
                } else {
                    1.0
                };
                // predicted error e − J Δq of the linear model
                let mut lin = e;
                for i in 0..n {
                    let d = scale * self.dq[i];
                    q_trial[i] = q[i] + d;
                    for r in 0..6 {
                        lin[r] -= self.jac[(r, i)] * d;
                    }
                }
                let predicted = res * res - lin.norm_squared();
                let e_t = match self.error_at(&q_trial, target) {
                    Ok(e_t) => e_t,
                    Err(err) => break Err(err),
                };
                let r_t = e_t.norm();
                if r_t.is_finite() && r_t < res {
                    let gain = if predicted > 0.0 {
                        (res * res - r_t * r_t) / predicted
                    } else {
                        1.0
                    };
                    q.copy_from_slice(&q_trial);
                    e = e_t;
                    res = r_t;
                    self.jac.copy_from(&self.data.jacobian);
                    mu *= (1.0f64 / 3.0).max(1.0 - (2.0 * gain - 1.0).powi(3)).sqrt();
                    nu = opts.damping_factor;
                    if mu < opts.min_damping {
                        mu = 0.0;
                    }
                    continue;
                }
            }
            if mu <= 0.0 {
                mu = opts.restart_damping;
            } else {
                mu *= nu.sqrt();
                nu *= 2.0;
            }
            if mu > opts.max_damping {
                break Err(not_converged(
                    res,
                    iterations,
                    "no step reduces the pose error (a local minimum: target unreachable?)",
                ));
            }
        };
        self.q_trial = q_trial;
        // `self.jac` is J at the returned q (`self.data` may hold a rejected trial's
        // kinematics; nothing relies on it).
        result
    }

    /// After a successful [`solve`](Self::solve): `J` at the returned `q` and the model
    /// and data whose joint placements (`parent_from_body`) are at that `q` (the returned
    /// `q` is always the last one whose error was evaluated: the initial seed or the last
    /// accepted trial), so a caller can take `J` and `J̇ q̇` from the placements without
    /// recomputing them. Not meaningful after a failed solve.
    pub(crate) fn solution_kinematics(&mut self) -> (&Matrix6xX<f64>, &Model, &mut Data) {
        (&self.jac, &self.model, &mut self.data)
    }

    /// Factorises the current `self.jac` for [`Self::solve_rates`].
    fn factor_jac(&mut self) -> Result<()> {
        let n = self.n;
        if n == 6 {
            for r in 0..6 {
                for c in 0..6 {
                    self.lu[(r, c)] = self.jac[(r, c)];
                }
            }
            lu_in_place(&mut self.lu, &mut self.perm, "frame Jacobian J")?;
        } else if n > 6 {
            let j = &self.jac;
            for r in 0..6 {
                for c in 0..=r {
                    let mut s = 0.0;
                    for k in 0..n {
                        s += j[(r, k)] * j[(c, k)];
                    }
                    self.gram[(r, c)] = s;
                    self.gram[(c, r)] = s;
                }
            }
            cholesky_in_place(&mut self.gram, "J Jᵀ")?;
        } else {
            let j = &self.jac;
            for r in 0..n {
                for c in 0..=r {
                    let mut s = 0.0;
                    for k in 0..6 {
                        s += j[(k, r)] * j[(k, c)];
                    }
                    self.gram[(r, c)] = s;
                    self.gram[(c, r)] = s;
                }
            }
            cholesky_in_place(&mut self.gram, "Jᵀ J")?;
        }
        Ok(())
    }

    /// `x = J⁺ b` with the factorisation of [`Self::factor_jac`].
    fn solve_rates(&mut self, b: &Vector6<f64>, x: &mut [f64]) {
        let n = self.n;
        if n == 6 {
            x.copy_from_slice(b.as_slice());
            lu_solve_slice(&self.lu, &self.perm, x, &mut self.work[..6]);
        } else if n > 6 {
            self.rhs[..6].copy_from_slice(b.as_slice());
            cholesky_solve_slice(&self.gram, &mut self.rhs[..6]);
            for (k, xk) in x.iter_mut().enumerate() {
                let mut s = 0.0;
                for r in 0..6 {
                    s += self.jac[(r, k)] * self.rhs[r];
                }
                *xk = s;
            }
        } else {
            for (k, xk) in x.iter_mut().enumerate() {
                let mut s = 0.0;
                for r in 0..6 {
                    s += self.jac[(r, k)] * b[r];
                }
                *xk = s;
            }
            cholesky_solve_slice(&self.gram, x);
        }
    }

    /// Rates from `self.jac = J(q)`.
    fn rates_from_jac(
        &mut self,
        q: &[f64],
        twist: &Motion,
        twist_dot: &Motion,
        qd: &mut [f64],
        qdd: &mut [f64],
    ) -> Result<()> {
        self.factor_jac()?;
        self.solve_rates(&twist.to_vector(), qd);
        let jdqd = frame_jdot_qdot(&self.model, &mut self.data, q, qd, self.frame)?;
        let b = twist_dot.to_vector() - jdqd;
        self.solve_rates(&b, qdd);
        Ok(())
    }

    /// `q̇ = J⁻¹ V` and `q̈ = J⁻¹ (V̇ − J̇(q, q̇) q̇)` at `q` for the body twist `V` = `twist` and
    /// its time derivative `V̇` = `twist_dot`, written into `qd` and `qdd` (n each).
    ///
    /// `n = 6`: LU of `J` (an [`hfmc_core::Error::Singular`] if `J` is numerically
    /// singular). `n > 6`: the minimum-norm solutions `Jᵀ(JJᵀ)⁻¹(·)` (`J` must have full row
    /// rank). `n < 6`: the least-squares solutions `(JᵀJ)⁻¹Jᵀ(·)` (full column rank; `V`
    /// need not be reachable, the residual is not reported). Allocation-free.
    pub fn joint_rates(
        &mut self,
        q: &[f64],
        twist: &Motion,
        twist_dot: &Motion,
        qd: &mut [f64],
        qdd: &mut [f64],
    ) -> Result<()> {
        check_vector("qd", qd, self.n)?;
        check_vector("qdd", qdd, self.n)?;
        frame_jacobian(&self.model, &mut self.data, q, self.frame)?;
        self.jac.copy_from(&self.data.jacobian);
        self.rates_from_jac(q, twist, twist_dot, qd, qdd)
    }

    /// The smallest singular value of the 6×n frame Jacobian at `q` (for `n < 6` the
    /// smallest of its `n` singular values). `n = 6`: SVD; otherwise `√λ_min` of `JJᵀ`
    /// (`n > 6`) or `JᵀJ` (`n < 6`). Allocation-free.
    pub fn sigma_min(&mut self, q: &[f64]) -> Result<f64> {
        frame_jacobian(&self.model, &mut self.data, q, self.frame)?;
        self.jac.copy_from(&self.data.jacobian);
        Ok(self.sigma_min_of_jac())
    }

    /// `σ_min` of a Jacobian `j` (6×n) of this solver's frame, computed as
    /// [`sigma_min`](Self::sigma_min) does at the `q` where `j` was evaluated.
    pub fn sigma_min_of(&mut self, j: &nalgebra::DMatrix<f64>) -> f64 {
        self.jac.copy_from(j);
        self.sigma_min_of_jac()
    }

    /// [`sigma_min_of`](Self::sigma_min_of) for a `Matrix6xX` (no conversion).
    pub(crate) fn sigma_min_of_jacobian(&mut self, j: &Matrix6xX<f64>) -> f64 {
        self.jac.copy_from(j);
        self.sigma_min_of_jac()
    }

    fn sigma_min_of_jac(&self) -> f64 {
        let n = self.n;
        let j = &self.jac;
        if n == 6 {
            let m = Matrix6::from_fn(|r, c| j[(r, c)]);
            return m.singular_values().min();
        }
        let mut g: Matrix6<f64> = Matrix6::zeros();
        if n > 6 {
            for r in 0..6 {
                for c in 0..6 {
                    g[(r, c)] = (0..n).map(|k| j[(r, k)] * j[(c, k)]).sum();
                }
            }
        } else {
            for r in 0..n {
                for c in 0..n {
                    g[(r, c)] = (0..6).map(|k| j[(k, r)] * j[(k, c)]).sum();
                }
            }
            let pad = g.trace() + 1.0;
            for r in n..6 {
                g[(r, r)] = pad;
            }
        }
        g.symmetric_eigenvalues().min().max(0.0).sqrt()
    }

    /// Solves at `sample`'s pose from `q` (in/out) and fills `out` (`q`, `q̇`, `q̈`, report).
    fn sample_into(
        &mut self,
        t: f64,
        sample: &PoseSample,
        q: &mut [f64],
        out: &mut JointSample,
    ) -> Result<()> {
        let report = self.solve(&sample.pose, q)?;
        out.t = t;
        out.q.as_mut_slice().copy_from_slice(q);
        out.iterations = report.iterations;
        out.residual = report.residual;
        self.rates_from_jac(
            q,
            &sample.twist,
            &sample.twist_dot,
            out.qd.as_mut_slice(),
            out.qdd.as_mut_slice(),
        )
    }

    /// Continuation along `reference`: solves at each of `times` (non-decreasing, finite),
    /// the first from `q_seed`, every further one from the predictor
    /// `q + h q̇ + ½h² q̈` of the previous solution, subdividing intervals longer than
    /// `options.max_substep`. Joint angles are never wrapped, so they stay continuous in
    /// `t` (a spinning last joint keeps growing). A solution farther than
    /// `options.max_jump` from its predictor is an [`Error::Continuation`].
    pub fn track<R: PoseReference + ?Sized>(
        &mut self,
        reference: &R,
        times: &[f64],
        q_seed: &[f64],
        options: &ContinuationOptions,
    ) -> Result<Track> {
        let n = self.n;
        check_vector("q_seed", q_seed, n)?;
        check_finite("times", times)?;
        let positive = |x: f64| x > 0.0;
        if !positive(options.max_substep) || !positive(options.max_jump) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "continuation options".into(),
                reason: format!(
                    "max_substep and max_jump must be > 0, got {} and {}",
                    options.max_substep, options.max_jump
                ),
            }
            .into());
        }
        if let Some(k) = times.windows(2).position(|w| w[1] < w[0]) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "times".into(),
                reason: format!("must be non-decreasing, but times[{}] < times[{k}]", k + 1),
            }
            .into());
        }
        let mut samples = Vec::with_capacity(times.len());
        let mut sigma = Vec::with_capacity(times.len());
        let Some(&t_first) = times.first() else {
            return Ok(Track {
                samples,
                sigma_min: sigma,
            });
        };
        let mut cur = JointSample::zeros(n);
        let mut q = q_seed.to_vec();
        let pose = reference.eval(t_first)?;
        self.sample_into(t_first, &pose, &mut q, &mut cur)?;
        samples.push(cur.clone());
        sigma.push(self.sigma_min_of_jac());
        let mut pred = vec![0.0; n];
        for &t_next in &times[1..] {
            let span = t_next - cur.t;
            let steps = ((span / options.max_substep) - 1e-9).ceil().max(1.0) as usize;
            let t_start = cur.t;
            for s in 1..=steps {
                let t = if s == steps {
                    t_next
                } else {
                    t_start + span * (s as f64) / (steps as f64)
                };
                let h = t - cur.t;
                for (i, p) in pred.iter_mut().enumerate() {
                    *p = cur.q[i] + h * cur.qd[i] + 0.5 * h * h * cur.qdd[i];
                }
                q.copy_from_slice(&pred);
                let pose = reference.eval(t)?;
                self.sample_into(t, &pose, &mut q, &mut cur)
                    .map_err(|e| match e {
                        Error::IkNotConverged { .. } => Error::Continuation {
                            t,
                            reason: e.to_string(),
                        },
                        other => other,
                    })?;
                let jump = (0..n).fold(0.0f64, |m, i| m.max((q[i] - pred[i]).abs()));
                if jump > options.max_jump {
                    return Err(Error::Continuation {
                        t,
                        reason: format!(
                            "the solution is {jump:.3e} rad from its predictor (max_jump {}): \
                             a jump to another branch?",
                            options.max_jump
                        ),
                    });
                }
            }
            samples.push(cur.clone());
            sigma.push(self.sigma_min_of_jac());
        }
        Ok(Track {
            samples,
            sigma_min: sigma,
        })
    }

    /// Multi-start IK: solves from every seed (each of length n) and passes each converged
    /// solution to `accept`, which may modify it (e.g. wrap angles into `(−π, π]`) and
    /// returns whether it lies on the wanted branch. Returns the first accepted solution (in
    /// seed order) and counts; [`Error::BranchNotFound`] (named `branch`) if none is
    /// accepted. Allocates (this is a set-up function).
    pub fn solve_multistart<I, S, F>(
        &mut self,
        target: &Se3,
        seeds: I,
        branch: &'static str,
        mut accept: F,
    ) -> Result<MultiStart>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<[f64]>,
        F: FnMut(&mut [f64]) -> bool,
    {
        let mut tried = 0;
        let mut converged = 0;
        let mut found: Vec<DVector<f64>> = Vec::new();
        let mut accepted = 0;
        let mut q = vec![0.0; self.n];
        for seed in seeds {
            let seed = seed.as_ref();
            check_vector("seed", seed, self.n)?;
            tried += 1;
            q.copy_from_slice(seed);
            match self.solve(target, &mut q) {
                Ok(_) => {}
                Err(Error::IkNotConverged { .. }) => continue,
                Err(e) => return Err(e),
            }
            converged += 1;
            if !accept(&mut q) {
                continue;
            }
            accepted += 1;
            let same = |p: &DVector<f64>| {
                p.iter()
                    .zip(&q)
                    .all(|(a, b)| wrap_angle(a - b).abs() <= 1e-6)
            };
            if !found.iter().any(same) {
                found.push(DVector::from_column_slice(&q));
            }
        }
        let distinct = found.len();
        match found.into_iter().next() {
            Some(q) => Ok(MultiStart {
                q,
                tried,
                converged,
                accepted,
                distinct,
            }),
            None => Err(Error::BranchNotFound {
                branch,
                tried,
                converged,
            }),
        }
    }
}

/// `x` wrapped into `(−π, π]`.
#[inline]
pub fn wrap_angle(x: f64) -> f64 {
    let y = (x + PI).rem_euclid(TAU) - PI;
    if y <= -PI { y + TAU } else { y }
}

// ---------------------------------------------------------------------------------------
// Joint trajectory
// ---------------------------------------------------------------------------------------

/// Options of [`JointTrajectory::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTrajectoryOptions {
    /// Spacing of the precomputed grid (s, default `1e-3`); the reference's breakpoints
    /// are grid points.
    pub grid_step: f64,
    /// Largest allowed distance of a grid solution from its predictor (see
    /// [`ContinuationOptions::max_jump`], default 0.05 rad).
    pub max_jump: f64,
    /// IK options for the grid and for the evaluations (default [`IkOptions::tracking`]).
    pub ik: IkOptions,
}

impl Default for JointTrajectoryOptions {
    fn default() -> Self {
        Self {
            grid_step: 1e-3,
            max_jump: 0.05,
            ik: IkOptions::tracking(),
        }
    }
}

/// The joint reference `q_d(t)`, `q̇_d(t)`, `q̈_d(t)` of a [`PoseReference`], for use inside
/// an integrator's right-hand side.
///
/// Construction solves the IK by continuation ([`IkSolver::track`]) on a grid over the
/// span (spacing `grid_step`, breakpoints of the reference included) starting from `q0`,
/// and stores `q`, `q̇` and `σ_min(J)` at the grid points. [`eval_into`](Self::eval_into) at
/// any `t` seeds Newton with the cubic Hermite interpolation of `(q, q̇)` between the
/// enclosing grid points (error `O(h⁴)`, about `1e-12` for `h = 1 ms` on the paper's path),
/// iterates to the IK tolerance (usually 0–1 iterations), and computes `q̇_d = J⁻¹V_d`,
/// `q̈_d = J⁻¹(V̇_d − J̇q̇_d)` ([`IkSolver::joint_rates`]; least squares / minimum norm for
/// `n ≠ 6`). So `q_d(t)` is the IK solution on the continued branch to the tolerance, not
/// an interpolant. Evaluation does not allocate.
///
/// Outside the span the seed is extrapolated linearly from the end point
/// (`q(t_end) + (t − t_end) q̇(t_end)`) before the Newton iterations: exact for the
/// polishing reference, whose pose only spins about the last joint's axis there; far
/// outside the span of other references the branch is not guaranteed.
#[derive(Clone, Debug)]
pub struct JointTrajectory<R> {
    reference: R,
    solver: IkSolver,
    times: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    sigma_min: Vec<f64>,
    seed: Vec<f64>,
    n: usize,
}

impl<R: PoseReference> JointTrajectory<R> {
    /// Precomputes the trajectory of `frame` of `model` along `reference` over
    /// `span = (t0, t1)` (`t0 < t1`), starting from `q0` (a seed at `t0`, refined by Newton).
    pub fn new(
        model: &Model,
        frame: FrameId,
        reference: R,
        span: (f64, f64),
        q0: &[f64],
        options: &JointTrajectoryOptions,
    ) -> Result<Self> {
        let (t0, t1) = span;
        if !(t0.is_finite() && t1.is_finite() && t0 < t1) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "trajectory span".into(),
                reason: format!("must be finite with t0 < t1, got ({t0}, {t1})"),
            }
            .into());
        }
        if !(options.grid_step.is_finite() && options.grid_step > 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "grid step".into(),
                reason: format!("must be finite and > 0, got {}", options.grid_step),
            }
            .into());
        }
        let mut solver = IkSolver::new(model, frame, options.ik)?;
        let n = solver.dof();
        check_vector("q0", q0, n)?;
        // Grid: [t0, breakpoints in (t0, t1), t1], each piece cut into equal steps ≤ h.
        let mut knots = vec![t0];
        knots.extend(
            reference
                .breakpoints()
                .iter()
                .copied()
                .filter(|&b| b > t0 && b < t1),
        );
        knots.push(t1);
        let mut times = vec![t0];
        for w in knots.windows(2) {
            let (a, b) = (w[0], w[1]);
            let m = (((b - a) / options.grid_step) - 1e-9).ceil().max(1.0) as usize;
            for j in 1..=m {
                times.push(if j == m {
                    b
                } else {
                    a + (b - a) * (j as f64) / (m as f64)
                });
            }
        }
        let cont = ContinuationOptions {
            max_substep: f64::INFINITY,
            max_jump: options.max_jump,
        };
        // The first solve may start from a rough seed: use damped Newton for it.
        let mut q_start = q0.to_vec();
        solver.set_options(IkOptions {
            initial_damping: IkOptions::default().initial_damping,
            ..options.ik
        })?;
        solver.solve(&reference.eval(t0)?.pose, &mut q_start)?;
        solver.set_options(options.ik)?;
        let track = solver.track(&reference, &times, &q_start, &cont)?;
        let mut q = Vec::with_capacity(times.len() * n);
        let mut qd = Vec::with_capacity(times.len() * n);
        for s in &track.samples {
            q.extend_from_slice(s.q.as_slice());
            qd.extend_from_slice(s.qd.as_slice());
        }
        Ok(Self {
            reference,
            solver,
            times,
            q,
            qd,
            sigma_min: track.sigma_min,
            seed: vec![0.0; n],
            n,
        })
    }

    /// The reference.
    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// The solver (its model, frame, options).
    pub fn solver(&self) -> &IkSolver {
        &self.solver
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// The span `(t0, t1)`.
    pub fn span(&self) -> (f64, f64) {
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// The reference's breakpoints (an integrator should restart there).
    pub fn breakpoints(&self) -> &[f64] {
        self.reference.breakpoints()
    }

    /// The grid times.
    pub fn grid_times(&self) -> &[f64] {
        &self.times
    }

    /// `q` at grid point `k`.
    pub fn grid_q(&self, k: usize) -> &[f64] {
        &self.q[k * self.n..(k + 1) * self.n]
    }

    /// `q̇` at grid point `k`.
    pub fn grid_qd(&self, k: usize) -> &[f64] {
        &self.qd[k * self.n..(k + 1) * self.n]
    }

    /// `σ_min(J)` at the grid points.
    pub fn grid_sigma_min(&self) -> &[f64] {
        &self.sigma_min
    }

    /// The smallest `σ_min(J)` on the grid and the grid time where it occurs.
    pub fn min_sigma(&self) -> (f64, f64) {
        let (k, s) =
            self.sigma_min
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |(kb, sb), (k, &s)| if s < sb { (k, s) } else { (kb, sb) },
                );
        (self.times[k], s)
    }

    /// A sample of the right size for [`eval_into`](Self::eval_into).
    pub fn new_sample(&self) -> JointSample {
        JointSample::zeros(self.n)
    }

    /// The Newton seed at `t`: Hermite interpolation of the grid, linear extrapolation
    /// outside the span.
    fn seed_at(&mut self, t: f64) {
        let n = self.n;
        let last = self.times.len() - 1;
        if t <= self.times[0] || t >= self.times[last] {
            let k = if t <= self.times[0] { 0 } else { last };
            let dt = t - self.times[k];
            for i in 0..n {
                self.seed[i] = self.q[k * n + i] + dt * self.qd[k * n + i];
            }
            return;
        }
        let k = (self.times.partition_point(|&x| x <= t) - 1).min(last - 1);
        let (ta, tb) = (self.times[k], self.times[k + 1]);
        let h = tb - ta;
        let s = (t - ta) / h;
        let s2 = s * s;
        let s3 = s2 * s;
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = (s3 - 2.0 * s2 + s) * h;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = (s3 - s2) * h;
        let (a, b) = (k * n, (k + 1) * n);
        for i in 0..n {
            self.seed[i] = h00 * self.q[a + i]
                + h10 * self.qd[a + i]
                + h01 * self.q[b + i]
                + h11 * self.qd[b + i];
        }
    }

    /// `q_d(t)`, `q̇_d(t)`, `q̈_d(t)` into `out` (made by [`new_sample`](Self::new_sample)).
    /// Allocation-free.
    pub fn eval_into(&mut self, t: f64, out: &mut JointSample) -> Result<()> {
        check_finite("t", &[t])?;
        if out.q.len() != self.n || out.qd.len() != self.n || out.qdd.len() != self.n {
            return Err(hfmc_core::Error::DimensionMismatch {
                what: "joint sample",
                expected: self.n,
                got: out.q.len(),
            }
            .into());
        }
        let pose = self.reference.eval(t)?;
        self.seed_at(t);
        let mut seed = std::mem::take(&mut self.seed);
        let r = self.solver.sample_into(t, &pose, &mut seed, out);
        self.seed = seed;
        r
    }

    /// [`eval_into`](Self::eval_into) into a new sample (allocates the sample).
    pub fn eval(&mut self, t: f64) -> Result<JointSample> {
        let mut out = self.new_sample();
        self.eval_into(t, &mut out)?;
        Ok(out)
    }

    /// `σ_min(J(q_d(t)))` (evaluates `q_d(t)` first). Allocation-free.
    pub fn sigma_min_at(&mut self, t: f64, scratch: &mut JointSample) -> Result<f64> {
        self.eval_into(t, scratch)?;
        Ok(self.solver.sigma_min_of_jac())
    }
}
