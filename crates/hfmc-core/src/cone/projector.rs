//! The Clarabel projector: [`WrenchProjector`], its [`ProjectorOptions`] and the one-shot
//! [`project_wrench`] (see the [module docs](super) for the method and its guarantees).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::{
    ConeBlock, Projection, ProjectionReport, ProjectionStatus, WrenchCone, margin_unchecked,
    rows_norm,
};
use crate::error::{Error, Result, check_vector};

/// Solver options of a [`WrenchProjector`]. `Default` gives settings for tiny repeated problems
/// in a 1 kHz loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectorOptions {
    /// Interior-point iteration limit (≥ 1). Default 50 (a 3-row projection takes 6–13).
    pub max_iter: u32,
    /// Wall-time limit per solve in seconds (> 0, may be `+∞`). Default `1e-3` (one 1 kHz
    /// period; a sphere-cone solve takes ~15 µs in a release build). A solve that runs out of
    /// time (e.g. the thread was descheduled) ends as `MaxTime` → [`Error::ConeSolverFailed`],
    /// or as `AlmostSolved` if Clarabel finds the last iterate within its reduced tolerances.
    pub time_limit: f64,
    /// Absolute duality-gap tolerance on the rescaled (unit-size) program. Default `1e-9`.
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance. Default `1e-9`.
    pub tol_gap_rel: f64,
    /// Primal/dual feasibility tolerance. Default `1e-9`.
    pub tol_feas: f64,
    /// Whether Clarabel's `AlmostSolved` (reduced accuracy) is returned as
    /// [`ProjectionStatus::AlmostSolved`] (`true`, default) or as
    /// [`Error::ConeSolverFailed`] (`false`).
    pub accept_almost_solved: bool,
    /// Print Clarabel's iteration log. Default `false`.
    pub verbose: bool,
}

impl Default for ProjectorOptions {
    fn default() -> Self {
        Self {
            max_iter: 50,
            time_limit: 1e-3,
            tol_gap_abs: 1e-9,
            tol_gap_rel: 1e-9,
            tol_feas: 1e-9,
            accept_almost_solved: true,
            verbose: false,
        }
    }
}

impl ProjectorOptions {
    fn validate(&self) -> Result<()> {
        fn bad(option: &'static str, value: f64, reason: &str) -> Error {
            Error::InvalidOption {
                option,
                value: value.to_string(),
                reason: reason.to_string(),
            }
        }
        if self.max_iter == 0 {
            return Err(bad("max_iter", 0.0, "must be at least 1"));
        }
        if self.time_limit.is_nan() || self.time_limit <= 0.0 {
            return Err(bad("time_limit", self.time_limit, "must be > 0 seconds"));
        }
        for (name, v) in [
            ("tol_gap_abs", self.tol_gap_abs),
            ("tol_gap_rel", self.tol_gap_rel),
            ("tol_feas", self.tol_feas),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, v, "must be finite and > 0"));
            }
        }
        Ok(())
    }

    fn settings(&self) -> Result<DefaultSettings<f64>> {
        DefaultSettingsBuilder::default()
            .verbose(self.verbose)
            .max_iter(self.max_iter)
            .time_limit(self.time_limit)
            .tol_gap_abs(self.tol_gap_abs)
            .tol_gap_rel(self.tol_gap_rel)
            .tol_feas(self.tol_feas)
            // data updates (update_q) are refused after presolve or dropped zeros
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .build()
            .map_err(|e| Error::ConeSolverSetup {
                reason: e.to_string(),
            })
    }
}

/// The Clarabel program of a cone with at least one constrained row.
struct Program {
    solver: DefaultSolver<f64>,
    /// `λ` row of each solver variable.
    var_rows: Vec<usize>,
    /// The linear cost `q = −λ_d / s` (solver-variable order), overwritten per call.
    q: Vec<f64>,
}

/// Projects desired contact forces onto a [`WrenchCone`], reusing one Clarabel problem (built
/// once in [`new`](Self::new)) for every call. See the [module docs](crate::cone) for the method,
/// the status mapping and allocation.
pub struct WrenchProjector {
    cone: WrenchCone,
    options: ProjectorOptions,
    /// `None` for a cone without constrained rows.
    program: Option<Program>,
}

impl std::fmt::Debug for WrenchProjector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WrenchProjector")
            .field("cone", &self.cone)
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

impl WrenchProjector {
    /// Builds the projection program for `cone` once.
    ///
    /// # Errors
    /// [`Error::InvalidOption`] for a bad option; [`Error::ConeSolverSetup`] if Clarabel refuses
    /// the program (not expected).
    pub fn new(cone: WrenchCone, options: ProjectorOptions) -> Result<Self> {
        options.validate()?;
        let program = if cone.is_all_free() {
            None
        } else {
            Some(Self::build(&cone, &options)?)
        };
        Ok(Self {
            cone,
            options,
            program,
        })
    }

    fn build(cone: &WrenchCone, options: &ProjectorOptions) -> Result<Program> {
        // solver variable of each constrained row
        let mut var_of_row = vec![usize::MAX; cone.dim];
        let mut var_rows = Vec::new();
        for block in &cone.blocks {
            if !matches!(block, ConeBlock::Free { .. }) {
                for row in block.rows() {
                    var_of_row[row] = var_rows.len();
                    var_rows.push(row);
                }
            }
        }
        let n = var_rows.len();
        // A x + s = b, b = 0, s = −A x ∈ K: one entry per variable.
        let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
        let mut cones = Vec::new();
        let mut k = 0; // constraint row
        for block in &cone.blocks {
            match block {
                ConeBlock::Free { .. } => {}
                ConeBlock::NonNegative { row } => {
                    ai.push(k);
                    aj.push(var_of_row[*row]);
                    av.push(-1.0);
                    k += 1;
                    cones.push(SupportedConeT::NonnegativeConeT(1));
                }
                ConeBlock::SecondOrder {
                    axis,
                    tangential,
                    slope,
                } => {
                    ai.push(k);
                    aj.push(var_of_row[*axis]);
                    av.push(-slope);
                    k += 1;
                    for r in tangential {
                        ai.push(k);
                        aj.push(var_of_row[*r]);
                        av.push(-1.0);
                        k += 1;
                    }
                    cones.push(SupportedConeT::SecondOrderConeT(tangential.len() + 1));
                }
            }
        }
        let a = CscMatrix::new_from_triplets(k, n, ai, aj, av);
        let p = CscMatrix::identity(n);
        let q = vec![0.0; n];
        let b = vec![0.0; k];
        let solver =
            DefaultSolver::new(&p, &q, &a, &b, &cones, options.settings()?).map_err(|e| {
                Error::ConeSolverSetup {
                    reason: e.to_string(),
                }
            })?;
        if !solver.is_data_update_allowed() {
            return Err(Error::ConeSolverSetup {
                reason: "Clarabel refuses in-place data updates for this program".into(),
            });
        }
        Ok(Program {
            solver,
            var_rows,
            q,
        })
    }

    /// The cone projected onto.
    pub fn cone(&self) -> &WrenchCone {
        &self.cone
    }

    /// The options in use.
    pub fn options(&self) -> &ProjectorOptions {
        &self.options
    }

    /// The nearest `λ ∈ K` to `lambda_d` (allocates the returned `Vec`; see
    /// [`project_into`](Self::project_into)).
    ///
    /// # Errors
    /// As [`project_into`](Self::project_into).
    pub fn project(&mut self, lambda_d: &[f64]) -> Result<Projection> {
        let mut lambda = vec![0.0; self.cone.dim];
        let report = self.project_into(lambda_d, &mut lambda)?;
        Ok(Projection::new(lambda, report))
    }

    /// Writes the nearest `λ ∈ K` to `lambda_d` into `out` and returns the flags. Allocates
    /// nothing for an inside `λ_d`, and once per Clarabel solve (see the module docs).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] / [`Error::NonFiniteInput`] for a bad `lambda_d` or `out`
    /// of the wrong size; [`Error::ConeSolverFailed`] if Clarabel returns anything but a
    /// solution (see the module docs). On error `out` holds no force: it is filled with NaN.
    pub fn project_into(&mut self, lambda_d: &[f64], out: &mut [f64]) -> Result<ProjectionReport> {
        let m = self.cone.dim;
        check_vector("lambda_d", lambda_d, m)?;
        if out.len() != m {
            return Err(Error::DimensionMismatch {
                what: "out",
                expected: m,
                got: out.len(),
            });
        }
        let lifts_off = self.cone.lifts_off(lambda_d);
        if margin_unchecked(&self.cone, lambda_d) >= 0.0 {
            out.copy_from_slice(lambda_d);
            return Ok(ProjectionReport {
                moved: false,
                on_apex: self.any_apex(out),
                lifts_off,
                distance: 0.0,
                iterations: 0,
                solve_time: 0.0,
                status: ProjectionStatus::Inside,
            });
        }
        let result = self.solve(lambda_d, out);
        match result {
            Ok((iterations, solve_time, status)) => {
                let distance = super::closed_form::diff_norm(lambda_d, out);
                let inputs = [("lambda_d", lambda_d, 1)];
                const F: &str = "WrenchProjector::project_into";
                if let Err(e) = crate::error::check_output(F, "out", out, &inputs)
                    .and_then(|()| crate::error::check_output(F, "distance", &[distance], &inputs))
                {
                    out.fill(f64::NAN); // as on any error: `out` holds no force
                    return Err(e);
                }
                Ok(ProjectionReport {
                    moved: out != lambda_d,
                    on_apex: self.any_apex(out),
                    lifts_off,
                    distance,
                    iterations,
                    solve_time,
                    status,
                })
            }
            Err(e) => {
                out.fill(f64::NAN);
                Err(e)
            }
        }
    }

    /// Runs Clarabel on an outside `lambda_d` and writes the polished solution into `out`.
    fn solve(&mut self, lambda_d: &[f64], out: &mut [f64]) -> Result<(u32, f64, ProjectionStatus)> {
        // An outside point violates a constrained block, so a program exists.
        let Some(prog) = self.program.as_mut() else {
            unreachable!("a cone without constrained rows contains every λ");
        };
        // Π(sλ) = sΠ(λ) for any s > 0: use the Euclidean norm (> 0 as an outside λ_d is not
        // 0), computed without overflow
        let scale = rows_norm(&prog.var_rows, lambda_d);
        for (q, &r) in prog.q.iter_mut().zip(&prog.var_rows) {
            *q = -lambda_d[r] / scale;
        }
        prog.solver
            .update_q(&prog.q)
            .map_err(|e| Error::ConeSolverSetup {
                reason: e.to_string(),
            })?;
        // Clarabel's time_limit is checked against the sum of its top-level timers, which
        // includes the one-off "setup" and a "post-process" timer that it never resets between
        // solves: reset both, so that time_limit bounds this solve alone (otherwise a long-lived
        // projector ends in MaxTime after enough calls).
        if let Some(t) = prog.solver.timers.as_mut() {
            t.reset_timer("setup");
            t.reset_timer("post-process");
        }
        prog.solver.solve();
        let sol = &prog.solver.solution;
        let iterations = sol.iterations;
        let fail = |status: &str| Error::ConeSolverFailed {
            status: status.to_string(),
            iterations,
        };
        let status = match sol.status {
            SolverStatus::Solved => ProjectionStatus::Solved,
            SolverStatus::AlmostSolved if self.options.accept_almost_solved => {
                ProjectionStatus::AlmostSolved
            }
            s @ (SolverStatus::AlmostSolved
            | SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible
            | SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::NumericalError
            | SolverStatus::InsufficientProgress
            | SolverStatus::CallbackTerminated
            | SolverStatus::Unsolved) => return Err(fail(&format!("{s:?}"))),
        };
        if sol.x.iter().any(|v| !v.is_finite()) {
            return Err(fail("NonFiniteSolution"));
        }
        for (&x, &r) in sol.x.iter().zip(&prog.var_rows) {
            out[r] = x * scale;
        }
        polish(&self.cone, lambda_d, out);
        Ok((iterations, sol.solve_time, status))
    }

    fn any_apex(&self, lambda: &[f64]) -> bool {
        self.cone.blocks.iter().any(|b| match b {
            ConeBlock::Free { .. } => false,
            ConeBlock::NonNegative { row } => lambda[*row] == 0.0,
            ConeBlock::SecondOrder { .. } => b.rows().all(|r| lambda[r] == 0.0),
        })
    }
}

/// Makes the solver's `out` exact where the block structure of the projection says so, and
/// pushes rounding errors back into the cone (see the module docs).
fn polish(cone: &WrenchCone, lambda_d: &[f64], out: &mut [f64]) {
    for block in &cone.blocks {
        if block.margin(lambda_d) >= 0.0 {
            // satisfied (or free) block: its projection is itself
            for r in block.rows() {
                out[r] = lambda_d[r];
            }
            continue;
        }
        match block {
            ConeBlock::Free { .. } => unreachable!("a free block is never violated"),
            ConeBlock::NonNegative { row } => out[*row] = 0.0,
            ConeBlock::SecondOrder {
                axis,
                tangential,
                slope,
            } => {
                // λ_d in the polar cone: the projection is exactly the apex
                let polar = lambda_d[*axis] + slope * rows_norm(tangential, lambda_d) <= 0.0;
                let a = out[*axis];
                let t = rows_norm(tangential, out);
                // (a ≤ 0: only the apex of the cone has a non-positive axis)
                if polar || a <= 0.0 {
                    for r in block.rows() {
                        out[r] = 0.0;
                    }
                } else {
                    // a rounding error outside: pull radially onto the cone (a few ulps inside,
                    // so that cone_margin(out) >= 0 holds in floating point)
                    let mut t = t;
                    while t > slope * a {
                        let shrink = slope * a / t * (1.0 - 4.0 * f64::EPSILON);
                        for &r in tangential {
                            out[r] *= shrink;
                        }
                        t = rows_norm(tangential, out);
                    }
                }
            }
        }
    }
}

/// One-shot projection of `lambda_d` onto `cone` (builds a [`WrenchProjector`]; in a loop,
/// build the projector once and call [`WrenchProjector::project`]).
///
/// # Errors
/// As [`WrenchProjector::new`] and [`WrenchProjector::project_into`].
pub fn project_wrench(
    cone: &WrenchCone,
    lambda_d: &[f64],
    options: &ProjectorOptions,
) -> Result<Projection> {
    WrenchProjector::new(cone.clone(), options.clone())?.project(lambda_d)
}
