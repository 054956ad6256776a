//! Wrench cones of unilateral contacts, their margin, and the projection of a desired contact
//! force onto them.
//!
//! A contact with `m` constraint rows transmits the wrench `D = E_gᵀ λ`, `λ ∈ Rᵐ`
//! (von Wattenwyl, Clerici & Brauchli 2000). The contact only holds while `λ` lies in a
//! *wrench cone* `K`: the normal force pushes, and friction or tilting moments stay bounded by
//! it. A [`WrenchCone`] is a product of blocks over the rows ([`ConeBlock`]):
//!
//! * [`ConeBlock::Free`]: a bilateral row, unconstrained;
//! * [`ConeBlock::NonNegative`]: `λ_row ≥ 0` (a point on a surface, `m = 1`);
//! * [`ConeBlock::SecondOrder`]: `‖λ_tangential‖ ≤ μ λ_axis` (the paper's disc on a sphere:
//!   `m = 3`, `‖(λ2, λ3)‖ ≤ tan α · λ1`, `tan α = 0.050063` from `sin α = 0.02 / 0.4`; a disc
//!   flat on a plane: the tilting moments bounded by the rim, `‖(λ2, λ3)‖ ≤ r λ1`).
//!
//! [`cone_margin`] is a cheap analytic signed distance to the cone's boundary (≥ 0 inside).
//! [`WrenchProjector`] (or the one-shot [`project_wrench`]) returns the Euclidean-nearest `λ`
//! in `K` to a desired `λ_d`, solved as the second-order-cone program
//!
//! ```text
//! min ½‖λ − λ_d‖²   s.t.   λ ∈ K
//! ```
//!
//! by [Clarabel](https://docs.rs/clarabel/0.11) (`P = I`, `q = −λ_d`; a second-order block is
//! the slack `s = (μ λ_axis, λ_tangential)` in Clarabel's second-order cone, a non-negative row
//! `s = λ_row` in its non-negative cone, free rows are left out of the program entirely).
//!
//! # How a projection is computed
//!
//! * `λ_d` is checked (size, finiteness). If it is inside the cone (`cone_margin ≥ 0`) it is
//!   returned **bitwise unchanged** and the solver is not called.
//! * Otherwise the projector rescales the program by `s = ‖λ_d‖` over the constrained rows
//!   (the projection onto a cone is positively homogeneous, `Π(sλ) = sΠ(λ)`), so the solver
//!   always sees a unit-size `q` and its tolerances act as *relative* tolerances. Clarabel's
//!   problem data (`P`, `A`, `b`, cones, KKT factorisation pattern) are built once in
//!   [`WrenchProjector::new`]; each call only overwrites `q` in place with
//!   `DefaultSolver::update_q` (Clarabel's presolve is disabled so that updates are always
//!   allowed) and re-runs the interior-point method.
//! * The solver's answer is then polished, using only facts that hold exactly for a product
//!   cone (the Euclidean projection decomposes block by block): free rows and blocks that
//!   `λ_d` already satisfies are copied from `λ_d` unchanged, a violated non-negative row is
//!   exactly `0`, a violated second-order block whose `λ_d` lies in the polar cone
//!   (`λ_axis + μ‖λ_tangential‖ ≤ 0`, the exact condition for its projection to be the apex) is
//!   set to exactly zero, and a second-order block that the interior-point method left a
//!   rounding error outside the cone is pulled radially onto it. The solver's answer is thus
//!   what is returned for a second-order block projected onto its lateral surface; the
//!   returned `λ` always satisfies `cone_margin(λ) ≥ 0`, and [`Projection::on_apex`] is exact.
//!
//! # Solver outcomes
//!
//! Every Clarabel [`SolverStatus`] maps to a typed outcome:
//!
//! | Clarabel status | result |
//! |---|---|
//! | `Solved` | `Ok`, [`ProjectionStatus::Solved`] |
//! | `AlmostSolved` (reduced accuracy) | `Ok`, [`ProjectionStatus::AlmostSolved`] if [`ProjectorOptions::accept_almost_solved`] (default), else [`Error::ConeSolverFailed`] |
//! | `PrimalInfeasible`, `DualInfeasible`, `AlmostPrimalInfeasible`, `AlmostDualInfeasible` | [`Error::ConeSolverFailed`]: an infeasibility certificate is never returned as a force (none of these can occur for a well-posed projection: `0 ∈ K` and `P = I`) |
//! | `MaxIterations`, `MaxTime`, `NumericalError`, `InsufficientProgress`, `CallbackTerminated`, `Unsolved` | [`Error::ConeSolverFailed`] naming the status |
//!
//! A solution with a non-finite entry is reported as `ConeSolverFailed { status:
//! "NonFiniteSolution", .. }`.
//!
//! # Accuracy
//!
//! Clarabel is an interior-point method; with the default tolerances (`1e-9` on the rescaled
//! program) a generic outside `λ_d` is projected to ~`1e-8 · ‖λ_d‖` or better (tests: worst
//! `1.3e-8` relative over 600 random points of the sphere cone). Where strict complementarity is
//! lost — `λ_d` just outside the cone, or just at the boundary of the polar cone (the region
//! that projects to the apex) — the error grows towards `√tol · ‖λ_d‖` (the strong-convexity
//! bound `‖λ − λ*‖² ≤ 2·gap`): measured up to `1.7e-5 · ‖λ_d‖`; the result is still in the
//! cone. An `AlmostSolved` result (e.g. after a timeout) is only accurate to Clarabel's reduced
//! tolerances (~`1e-4` relative). An apex is always exact (see above). (The Euclidean projection onto a product of these cones also has a closed form, block by
//! block; the tests use it as the oracle.)
//!
//! # Allocation
//!
//! [`cone_margin`] never allocates. [`WrenchProjector::project_into`] does not allocate for an
//! inside `λ_d` (no solver call); [`WrenchProjector::project`] allocates the returned `Vec`.
//! **A Clarabel solve allocates once**: Clarabel 0.11.1 rebuilds one ~400-byte hash table of
//! its internal timers in every `solve` (`Info::reset` → `Timers::reset_timer("solve")` drops
//! the nested timer maps), which cannot be avoided through its public API; everything else of
//! the solve (KKT refactorisation, iterates) reuses the buffers built at setup.
//! `tests/no_alloc_cone.rs` pins these counts with a counting global allocator. The error
//! path also allocates (the status name).
//!
//! # Time limit
//!
//! Clarabel checks `time_limit` against the sum of its top-level timers, which includes its
//! one-off setup time and a post-processing timer that it never resets between solves (so a
//! reused solver would eventually stop every solve with `MaxTime`). The projector resets both
//! before every solve, so that [`ProjectorOptions::time_limit`] bounds each solve alone.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::error::{Error, Result, check_vector};

/// One block of a [`WrenchCone`]: which rows of `λ` it constrains, and how.
#[derive(Debug, Clone, PartialEq)]
pub enum ConeBlock {
    /// A bilateral row: `λ_row` is unconstrained.
    Free {
        /// The row.
        row: usize,
    },
    /// A unilateral row: `λ_row ≥ 0` (e.g. the normal force of a point on a surface).
    NonNegative {
        /// The row.
        row: usize,
    },
    /// `‖(λ_t)_{t ∈ tangential}‖ ≤ slope · λ_axis`: a friction cone, or tilting moments bounded
    /// by a rim.
    SecondOrder {
        /// The row of the normal force (the cone's axis).
        axis: usize,
        /// The rows bounded by it (at least one).
        tangential: Vec<usize>,
        /// `μ > 0`, finite: the friction coefficient, `tan α`, or a rim radius.
        slope: f64,
    },
}

impl ConeBlock {
    /// The rows of this block, axis first for a second-order block.
    fn rows(&self) -> impl Iterator<Item = usize> + '_ {
        let (first, rest): (usize, &[usize]) = match self {
            ConeBlock::Free { row } | ConeBlock::NonNegative { row } => (*row, &[]),
            ConeBlock::SecondOrder {
                axis, tangential, ..
            } => (*axis, tangential),
        };
        std::iter::once(first).chain(rest.iter().copied())
    }

    /// Signed distance of `lambda` to the boundary of this block (see [`cone_margin`]).
    fn margin(&self, lambda: &[f64]) -> f64 {
        match self {
            ConeBlock::Free { .. } => f64::INFINITY,
            ConeBlock::NonNegative { row } => lambda[*row],
            ConeBlock::SecondOrder {
                axis,
                tangential,
                slope,
            } => {
                let t = rows_norm(tangential, lambda);
                (slope * lambda[*axis] - t) / (1.0 + slope * slope).sqrt()
            }
        }
    }
}

/// `‖(lambda[r])_{r ∈ rows}‖`, without overflow for huge finite entries.
fn rows_norm(rows: &[usize], lambda: &[f64]) -> f64 {
    let sum = rows.iter().map(|&r| lambda[r] * lambda[r]).sum::<f64>();
    if sum.is_finite() {
        return sum.sqrt();
    }
    let amax = rows.iter().map(|&r| lambda[r].abs()).fold(0.0, f64::max);
    if !amax.is_finite() {
        return sum.sqrt(); // an infinite or NaN entry
    }
    amax * rows
        .iter()
        .map(|&r| (lambda[r] / amax) * (lambda[r] / amax))
        .sum::<f64>()
        .sqrt()
}

/// A product cone over the `m` rows of a contact's force parameters `λ`: every row belongs to
/// exactly one [`ConeBlock`]. Built only through validating constructors.
#[derive(Debug, Clone, PartialEq)]
pub struct WrenchCone {
    dim: usize,
    blocks: Vec<ConeBlock>,
}

impl WrenchCone {
    /// A cone over `dim` rows made of `blocks`.
    ///
    /// Every row `0..dim` must appear in exactly one block (declare bilateral rows as
    /// [`ConeBlock::Free`]); second-order blocks need at least one tangential row and a finite
    /// slope `> 0`.
    ///
    /// # Errors
    /// [`Error::ConeRowOutOfRange`], [`Error::ConeRowReused`], [`Error::ConeRowUncovered`],
    /// [`Error::InvalidConeSlope`], [`Error::EmptyConeBlock`].
    pub fn new(dim: usize, blocks: Vec<ConeBlock>) -> Result<Self> {
        let mut owner: Vec<Option<usize>> = vec![None; dim];
        for (b, block) in blocks.iter().enumerate() {
            if let ConeBlock::SecondOrder {
                tangential, slope, ..
            } = block
            {
                if tangential.is_empty() {
                    return Err(Error::EmptyConeBlock { block: b });
                }
                if !(slope.is_finite() && *slope > 0.0) {
                    return Err(Error::InvalidConeSlope {
                        block: b,
                        slope: *slope,
                    });
                }
            }
            for row in block.rows() {
                if row >= dim {
                    return Err(Error::ConeRowOutOfRange { block: b, row, dim });
                }
                if let Some(first_block) = owner[row] {
                    return Err(Error::ConeRowReused {
                        row,
                        first_block,
                        second_block: b,
                    });
                }
                owner[row] = Some(b);
            }
        }
        if let Some(row) = owner.iter().position(Option::is_none) {
            return Err(Error::ConeRowUncovered { row });
        }
        Ok(Self { dim, blocks })
    }

    /// `dim` bilateral rows: the whole of `R^dim`.
    pub fn free(dim: usize) -> Self {
        Self {
            dim,
            blocks: (0..dim).map(|row| ConeBlock::Free { row }).collect(),
        }
    }

    /// A point on a surface: `m = 1`, `λ1 ≥ 0`.
    pub fn point_on_surface() -> Self {
        Self {
            dim: 1,
            blocks: vec![ConeBlock::NonNegative { row: 0 }],
        }
    }

    /// The paper's disc on a sphere: `m = 3`, `‖(λ2, λ3)‖ ≤ tan α · λ1` with `λ1` the normal
    /// force and `sin α = disc radius / sphere radius` (the paper: `0.02 / 0.4`, so
    /// `tan α = 0.050063`).
    ///
    /// # Errors
    /// [`Error::InvalidConeSlope`] if `tan_alpha` is not finite and `> 0`.
    pub fn disc_on_sphere(tan_alpha: f64) -> Result<Self> {
        Self::new(
            3,
            vec![ConeBlock::SecondOrder {
                axis: 0,
                tangential: vec![1, 2],
                slope: tan_alpha,
            }],
        )
    }

    /// A disc lying flat on a plane: `m = 3`, `λ1 ≥ 0` the normal force and the tilting
    /// moments bounded by the rim, `‖(λ2, λ3)‖ ≤ rim_radius · λ1`.
    ///
    /// # Errors
    /// [`Error::InvalidConeSlope`] if `rim_radius` is not finite and `> 0`.
    pub fn disc_on_plane(rim_radius: f64) -> Result<Self> {
        Self::disc_on_sphere(rim_radius)
    }

    /// Number of rows `m`.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The blocks, in the order given.
    pub fn blocks(&self) -> &[ConeBlock] {
        &self.blocks
    }

    /// `true` if no row is constrained (the cone is all of `R^m`).
    pub fn is_all_free(&self) -> bool {
        self.blocks
            .iter()
            .all(|b| matches!(b, ConeBlock::Free { .. }))
    }

    /// `true` if `lambda` lies in the cone (`cone_margin(self, lambda) ≥ 0`).
    ///
    /// # Panics
    /// If `lambda.len() != self.dim()`.
    pub fn contains(&self, lambda: &[f64]) -> bool {
        lambda.len() == self.dim && margin_unchecked(self, lambda) >= 0.0
    }

    /// `true` if `lambda_d` pulls on a unilateral row: a negative normal force (the axis of a
    /// second-order block, or a non-negative row). Such a desired force would lift the contact
    /// off.
    ///
    /// # Panics
    /// If `lambda_d.len() != self.dim()`.
    pub fn lifts_off(&self, lambda_d: &[f64]) -> bool {
        assert_eq!(lambda_d.len(), self.dim, "lambda has the wrong size");
        self.blocks.iter().any(|b| match b {
            ConeBlock::Free { .. } => false,
            ConeBlock::NonNegative { row } => lambda_d[*row] < 0.0,
            ConeBlock::SecondOrder { axis, .. } => lambda_d[*axis] < 0.0,
        })
    }
}

/// Signed Euclidean distance (in `λ`-space) from `lambda` to the boundary of `cone`: `≥ 0`
/// inside, `< 0` outside, the minimum over blocks of
///
/// * second-order block: `(μ λ_axis − ‖λ_tangential‖) / √(1 + μ²)`;
/// * non-negative row: `λ_row`;
/// * free row: `+∞` (so an all-free or empty cone gives `+∞`).
///
/// Inside the cone this is exactly the distance to the boundary. Outside, `−margin` is a lower
/// bound of the distance to the cone: it is exact when a single block is violated and, for a
/// second-order block, the point is not in the region that projects to the apex
/// (`λ_axis + μ‖λ_tangential‖ ≥ 0`); for points that project to the apex the distance is the
/// block's norm, larger than `−margin`. Cheap and allocation-free.
///
/// # Errors
/// [`Error::DimensionMismatch`] if `lambda.len() != cone.dim()`, [`Error::NonFiniteInput`]
/// for a NaN or infinity in `lambda`.
pub fn cone_margin(cone: &WrenchCone, lambda: &[f64]) -> Result<f64> {
    check_vector("lambda", lambda, cone.dim)?;
    Ok(margin_unchecked(cone, lambda))
}

/// [`cone_margin`] for a `lambda` of the right size (a NaN in a constrained row gives NaN,
/// never "inside").
fn margin_unchecked(cone: &WrenchCone, lambda: &[f64]) -> f64 {
    let mut margin = f64::INFINITY;
    for block in &cone.blocks {
        let m = block.margin(lambda);
        // NaN must win (f64::min would drop it).
        if m.is_nan() || m < margin {
            margin = m;
        }
    }
    margin
}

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

/// How a [`Projection`] was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProjectionStatus {
    /// `λ_d` was already inside the cone; the solver was not called.
    Inside,
    /// Clarabel solved the projection to the requested tolerances.
    Solved,
    /// Projected block by block in closed form ([`project_exact`]); no solver.
    ClosedForm,
    /// Clarabel only reached its reduced tolerances (`AlmostSolved`); the result is still
    /// polished into the cone. Only with [`ProjectorOptions::accept_almost_solved`].
    AlmostSolved,
}

/// The flags and figures of a projection, without the force itself (see
/// [`WrenchProjector::project_into`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionReport {
    /// `λ ≠ λ_d`: the desired force was outside the cone.
    pub moved: bool,
    /// Some unilateral block of `λ` (a second-order block, or a non-negative row) is exactly its
    /// apex, zero: that part of the contact transmits no force (e.g. a pulling normal force).
    pub on_apex: bool,
    /// `λ_d` pulls on a unilateral row (negative normal force): see [`WrenchCone::lifts_off`].
    pub lifts_off: bool,
    /// `‖λ − λ_d‖`.
    pub distance: f64,
    /// Interior-point iterations (0 if the solver was not called).
    pub iterations: u32,
    /// Wall time of the solve in seconds as Clarabel measures it (0 if the solver was not
    /// called).
    pub solve_time: f64,
    /// How the result was obtained.
    pub status: ProjectionStatus,
}

/// The nearest force in the cone to a desired force.
#[derive(Debug, Clone, PartialEq)]
pub struct Projection {
    /// The projected force parameters `λ ∈ K` (bitwise `λ_d` if `λ_d ∈ K`).
    pub lambda: Vec<f64>,
    /// `λ ≠ λ_d`: the desired force was outside the cone.
    pub moved: bool,
    /// Some unilateral block of `λ` (a second-order block, or a non-negative row) is exactly its
    /// apex, zero: that part of the contact transmits no force (e.g. a pulling normal force).
    pub on_apex: bool,
    /// `λ_d` pulls on a unilateral row (negative normal force): see [`WrenchCone::lifts_off`].
    pub lifts_off: bool,
    /// `‖λ − λ_d‖`.
    pub distance: f64,
    /// Interior-point iterations (0 if the solver was not called).
    pub iterations: u32,
    /// Wall time of the solve in seconds as Clarabel measures it (0 if the solver was not
    /// called).
    pub solve_time: f64,
    /// How the result was obtained.
    pub status: ProjectionStatus,
}

impl Projection {
    fn new(lambda: Vec<f64>, r: ProjectionReport) -> Self {
        Self {
            lambda,
            moved: r.moved,
            on_apex: r.on_apex,
            lifts_off: r.lifts_off,
            distance: r.distance,
            iterations: r.iterations,
            solve_time: r.solve_time,
            status: r.status,
        }
    }

    /// The flags and figures without the force.
    pub fn report(&self) -> ProjectionReport {
        ProjectionReport {
            moved: self.moved,
            on_apex: self.on_apex,
            lifts_off: self.lifts_off,
            distance: self.distance,
            iterations: self.iterations,
            solve_time: self.solve_time,
            status: self.status,
        }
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
/// once in [`new`](Self::new)) for every call. See the [module docs](self) for the method,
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
                let distance = lambda_d
                    .iter()
                    .zip(out.iter())
                    .map(|(d, l)| (l - d) * (l - d))
                    .sum::<f64>()
                    .sqrt();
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

/// The nearest `λ ∈ K` to `lambda_d` in closed form, block by block (the cone is a product,
/// so its projection is the product of the blocks' projections): a free row is kept, a
/// non-negative row clipped at 0, and for `‖t‖ ≤ μ a` a point with `‖t‖ ≤ μ a` is kept, one
/// with `a + μ‖t‖ ≤ 0` (the polar cone) goes to the apex, and any other to
/// `a* = (a + μ‖t‖)/(1 + μ²)`, `t* = μ a* t/‖t‖`. Exact, allocation-free and a few
/// nanoseconds: what the controller's [`ConePolicy::ProjectExact`](crate::control::ConePolicy)
/// uses in the loop; [`WrenchProjector`] solves the same problem with Clarabel.
///
/// # Errors
/// [`Error::DimensionMismatch`] / [`Error::NonFiniteInput`] for a bad `lambda_d`, or an
/// `out` of the wrong size.
pub fn project_exact(
    cone: &WrenchCone,
    lambda_d: &[f64],
    out: &mut [f64],
) -> Result<ProjectionReport> {
    let m = cone.dim;
    check_vector("lambda_d", lambda_d, m)?;
    if out.len() != m {
        return Err(Error::DimensionMismatch {
            what: "out",
            expected: m,
            got: out.len(),
        });
    }
    out.copy_from_slice(lambda_d);
    let mut on_apex = false;
    for block in &cone.blocks {
        match block {
            ConeBlock::Free { .. } => {}
            ConeBlock::NonNegative { row } => {
                if out[*row] <= 0.0 {
                    out[*row] = 0.0;
                    on_apex = true;
                }
            }
            ConeBlock::SecondOrder {
                axis,
                tangential,
                slope,
            } => {
                let a = lambda_d[*axis];
                let t = rows_norm(tangential, lambda_d);
                if t <= slope * a {
                    on_apex |= t == 0.0 && a == 0.0;
                    continue;
                }
                if a + slope * t <= 0.0 {
                    for r in block.rows() {
                        out[r] = 0.0;
                    }
                    on_apex = true;
                    continue;
                }
                let a_star = (a + slope * t) / (1.0 + slope * slope);
                out[*axis] = a_star;
                let k = slope * a_star / t;
                for &r in tangential {
                    out[r] = lambda_d[r] * k;
                }
            }
        }
    }
    let distance = lambda_d
        .iter()
        .zip(out.iter())
        .map(|(d, l)| (l - d) * (l - d))
        .sum::<f64>()
        .sqrt();
    let moved = out != lambda_d;
    Ok(ProjectionReport {
        moved,
        on_apex,
        lifts_off: cone.lifts_off(lambda_d),
        distance,
        iterations: 0,
        solve_time: 0.0,
        status: if moved {
            ProjectionStatus::ClosedForm
        } else {
            ProjectionStatus::Inside
        },
    })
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
