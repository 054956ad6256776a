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
//! Refusals, naming the time: a pose Newton cannot reach ([`Error::PathUnreachable`]: the
//! path leaves the workspace) and `σ_min(J)` below the limit ([`Error::SingularPath`]).

use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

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

/// Workspace of the reference dynamics.
struct Dynamics<'a> {
    model: &'a Model,
    frame: FrameId,
    data: Data,
    n: usize,
    winv: DVector<f64>,
    rest: Option<DVector<f64>>,
    kp: f64,
    kd: f64,
    /// `(q, J(q), J_W⁺(q))` of the last [`Self::jacobian_pinv`]: a knot asks for them at
    /// the same `q` three times (velocity projection, `q̈`, `σ_min`).
    cache: Option<(Vec<f64>, DMatrix<f64>, DMatrix<f64>)>,
    /// The `q` of the forward kinematics held in `data` (written by every
    /// [`Self::jacobian`]): `J̇ q̇` at that `q` reuses its poses.
    fk_q: Vec<f64>,
}

impl Dynamics<'_> {
    /// `J` at `q`.
    fn jacobian(&mut self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.fk_q.clear();
        let j = frame_jacobian(self.model, &mut self.data, q, self.frame)?;
        let j = DMatrix::from_iterator(6, self.n, j.iter().copied());
        self.fk_q.extend_from_slice(q);
        Ok(j)
    }

    /// `(J, J_W⁺)` at `q`, from the cache when `q` is the last one asked for (the same
    /// values: both are functions of `q` alone).
    fn jacobian_pinv(&mut self, q: &[f64], t: f64) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        if let Some((cq, j, p)) = &self.cache
            && cq.as_slice() == q
        {
            return Ok((j.clone(), p.clone()));
        }
        let j = self.jacobian(q)?;
        let p = self.pinv(&j, t)?;
        self.cache = Some((q.to_vec(), j.clone(), p.clone()));
        Ok((j, p))
    }

    /// `J_W⁺` (n×6).
    fn pinv(&self, j: &DMatrix<f64>, t: f64) -> Result<DMatrix<f64>> {
        let n = self.n;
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
            let chol = g.cholesky().ok_or_else(singular)?;
            let mut p = DMatrix::zeros(n, 6);
            for c in 0..n {
                let mut x = Vector6::from_iterator(j.column(c).iter().copied());
                chol.solve_mut(&mut x);
                for b in 0..6 {
                    p[(c, b)] = self.winv[c] * x[b];
                }
            }
            Ok(p)
        } else {
            let g = j.transpose() * j;
            let chol = g.cholesky().ok_or_else(singular)?;
            Ok(chol.solve(&j.transpose()))
        }
    }

    /// `q̈` of the reference dynamics at `(q, q̇)` for the path sample `s`.
    fn qdd(&mut self, t: f64, s: &PoseSample, q: &[f64], qd: &[f64]) -> Result<DVector<f64>> {
        let n = self.n;
        let (j, p) = self.jacobian_pinv(q, t)?;
        // J̇ q̇ from the poses `jacobian` left in `data` when they are at this q
        let jdqd = if self.fk_q.as_slice() == q {
            frame_jdot_qdot_from_poses(self.model, &mut self.data, qd, self.frame)?
        } else {
            self.fk_q.clear();
            let a = frame_jdot_qdot(self.model, &mut self.data, q, qd, self.frame)?;
            self.fk_q.extend_from_slice(q);
            a
        };
        let b: Vector6<f64> = s.twist_dot.to_vector() - jdqd;
        let mut a = &p * DVector::from_column_slice(b.as_slice());
        if n > 6 {
            let qv = DVector::from_column_slice(q);
            let qdv = DVector::from_column_slice(qd);
            let pull = match &self.rest {
                Some(r) => (r - &qv) * self.kp - &qdv * self.kd,
                None => -&qdv * self.kd,
            };
            // N_W pull = pull − J_W⁺ J pull
            let jp = &j * &pull;
            a += &pull - &p * jp;
        }
        Ok(a)
    }

    /// Projects `qd` on `J q̇ = V` (keeping its null-space part); for n < 6 checks the twist
    /// is reachable.
    fn project_velocity(
        &mut self,
        t: f64,
        s: &PoseSample,
        q: &[f64],
        qd: &mut [f64],
    ) -> Result<()> {
        let (j, p) = self.jacobian_pinv(q, t)?;
        let v = DVector::from_column_slice(s.twist.to_vector().as_slice());
        let qdv = DVector::from_column_slice(qd);
        let r = &v - &j * &qdv;
        let new = qdv + &p * &r;
        if self.n < 6 {
            let res = (&v - &j * &new).amax();
            if res > 1e-9 * (1.0 + v.amax()) {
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
        qd.copy_from_slice(new.as_slice());
        Ok(())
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
                DVector::from_iterator(n, w.iter().map(|x| 1.0 / x))
            }
            None => DVector::from_element(n, 1.0),
        };
        let rest = match rest {
            Some(r) => {
                hfmc_core::error::check_vector("rest_posture", r, n)?;
                Some(DVector::from_column_slice(r))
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
            cache: None,
            fk_q: Vec::with_capacity(n),
        };
        // q(0): damped Newton from the seed, then (n > 6) drawn to the rest posture
        let s0 = path.eval(0.0)?;
        let mut q = q_seed.to_vec();
        ik.solve(&s0.pose, &mut q)
            .map_err(|e| unreachable(0.0, e))?;
        if n > 6
            && let Some(r) = dynamics.rest.clone()
        {
            for _ in 0..200 {
                let j = dynamics.jacobian(&q)?;
                let p = dynamics.pinv(&j, 0.0)?;
                let d = &r - DVector::from_column_slice(&q);
                let step = &d - &p * (&j * &d);
                if step.amax() < 1e-12 {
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
        dynamics.project_velocity(0.0, &s0, &q, &mut qd)?;
        // knots: [0, breakpoints (twice), T], pieces cut into equal steps ≤ grid_step
        let mut pieces = vec![0.0];
        pieces.extend(
            path.breakpoints()
                .iter()
                .copied()
                .filter(|&b| b > 0.0 && b < duration),
        );
        pieces.push(duration);
        let mut out = Self {
            n,
            knots: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            qdd: Vec::new(),
            sigma: Vec::new(),
            duration,
        };
        // a knot at t with the path's sample `s` there
        let push = |out: &mut Self,
                    dyn_: &mut Dynamics,
                    ik: &mut IkSolver,
                    t: f64,
                    s: &PoseSample,
                    q: &[f64],
                    qd: &[f64]|
         -> Result<()> {
            let a = dyn_.qdd(t, s, q, qd)?;
            // J(q) of the q̈ just computed
            let (j, _) = dyn_.jacobian_pinv(q, t)?;
            let sigma = ik.sigma_min_of(&j);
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
            out.qdd.extend_from_slice(a.as_slice());
            out.sigma.push(sigma);
            Ok(())
        };
        push(&mut out, &mut dynamics, &mut ik, 0.0, &s0, &q, &qd)?;
        let nn = n;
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
                // RK4 on (q, q̇); the stage at t1 takes the left limit of the path. The
                // path is sampled once per time: at the midpoint (stages 2 and 3) and at
                // t1 (stage 4, the projection and, where the left limit is the sample,
                // the knot)
                let t_half = t0 + 0.5 * h;
                let s_half = sample(path, t_half, false)?;
                let s1 = sample(path, t1, true)?;
                let add = |x: &[f64], d: &[f64], c: f64| -> Vec<f64> {
                    x.iter().zip(d).map(|(a, b)| a + c * b).collect()
                };
                let k1v = qd.clone();
                // the stage at t0 is the q̈ just stored with the knot at t0 (the same path
                // sample, right limit, and the same projected (q, q̇)): reuse it
                let k1a = DVector::from_column_slice(&out.qdd[out.qdd.len() - nn..]);
                let q2 = add(&q, &k1v, 0.5 * h);
                let v2 = add(&qd, k1a.as_slice(), 0.5 * h);
                let k2a = dynamics.qdd(t_half, &s_half, &q2, &v2)?;
                let q3 = add(&q, &v2, 0.5 * h);
                let v3 = add(&qd, k2a.as_slice(), 0.5 * h);
                let k3a = dynamics.qdd(t_half, &s_half, &q3, &v3)?;
                let q4 = add(&q, &v3, h);
                let v4 = add(&qd, k3a.as_slice(), h);
                let k4a = dynamics.qdd(t1, &s1, &q4, &v4)?;
                for i in 0..nn {
                    q[i] += h / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                    qd[i] += h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
                }
                // project on the path's pose and twist at t1
                ik.solve(&s1.pose, &mut q).map_err(|e| unreachable(t1, e))?;
                dynamics.project_velocity(t1, &s1, &q, &mut qd)?;
                let last_of_piece = k == steps && pi + 2 < pieces.len();
                // the knot's sample: the left limit at the end of a piece, else the value
                // at t1 (the same as s1 unless t1 is a breakpoint, such as the path's end)
                let at_breakpoint = t1 > 0.0 && path.breakpoints().contains(&t1);
                if last_of_piece || !at_breakpoint {
                    push(&mut out, &mut dynamics, &mut ik, t1, &s1, &q, &qd)?;
                } else {
                    let s = sample(path, t1, false)?;
                    push(&mut out, &mut dynamics, &mut ik, t1, &s, &q, &qd)?;
                }
                if last_of_piece {
                    // the right limit at the breakpoint
                    let s = sample(path, t1, false)?;
                    push(&mut out, &mut dynamics, &mut ik, t1, &s, &q, &qd)?;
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
    use super::hermite5;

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
