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
//! Every Clarabel [`SolverStatus`](clarabel::solver::SolverStatus) maps to a typed outcome:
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

mod closed_form;
mod projector;

pub use closed_form::project_exact;
pub use projector::{ProjectorOptions, WrenchProjector, project_wrench};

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
                // normalise by the block's largest entry before any square, so that the
                // sign and the relative accuracy do not depend on the force's scale
                // (1e-200 N squared is 0, 1e200 N squared is ∞)
                let a = lambda[*axis];
                let s = rows_max_abs(tangential, lambda).max(a.abs());
                if !s.is_finite() || s == 0.0 {
                    // an infinite or NaN entry (NaN stays NaN), or the apex (margin 0)
                    let t = rows_norm(tangential, lambda);
                    return (slope * a - t) / slope.hypot(1.0);
                }
                let t = rows_norm_scaled(tangential, lambda, s);
                let unit = (slope * (a / s) - t) / slope.hypot(1.0);
                keep_sign(s * unit, unit)
            }
        }
    }
}

/// `scaled`, unless it underflowed to zero while `unit` is not: then the smallest subnormal
/// of `unit`'s sign, so that "inside" (`≥ 0`) and "outside" (`< 0`) survive the underflow.
#[inline]
fn keep_sign(scaled: f64, unit: f64) -> f64 {
    if scaled == 0.0 && unit != 0.0 {
        f64::from_bits(1).copysign(unit)
    } else {
        scaled
    }
}

/// `max |lambda[r]|` over `rows` (NaN if any entry is NaN).
#[inline]
fn rows_max_abs(rows: &[usize], lambda: &[f64]) -> f64 {
    let mut amax = 0.0_f64;
    for &r in rows {
        let v = lambda[r].abs();
        if v.is_nan() {
            return f64::NAN;
        }
        amax = amax.max(v);
    }
    amax
}

/// `‖(lambda[r] / s)_{r ∈ rows}‖` for a finite `s > 0` at least as large as every entry: no
/// square under- or overflows.
#[inline]
fn rows_norm_scaled(rows: &[usize], lambda: &[f64], s: f64) -> f64 {
    rows.iter()
        .map(|&r| {
            let x = lambda[r] / s;
            x * x
        })
        .sum::<f64>()
        .sqrt()
}

/// `‖(lambda[r])_{r ∈ rows}‖`, without overflow for huge or underflow for tiny finite
/// entries: the entries are divided by the largest one before squaring (an infinite entry
/// gives `∞`, a NaN gives NaN).
pub(crate) fn rows_norm(rows: &[usize], lambda: &[f64]) -> f64 {
    let amax = rows_max_abs(rows, lambda);
    if amax == 0.0 || !amax.is_finite() {
        return amax;
    }
    amax * rows_norm_scaled(rows, lambda, amax)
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
/// Scale-invariant: a second-order block is normalised by its largest entry before anything
/// is squared, so `cone_margin(cλ) = c · cone_margin(λ)` to rounding for every `c > 0` from
/// the subnormals (`5e-324`) to `1e308`, and the sign (inside or outside) never depends on
/// the scale. Where `|margin|` itself is below the smallest subnormal, `±5e-324` (of the
/// right sign) is returned instead of a zero that would read "inside".
///
/// # Errors
/// [`Error::DimensionMismatch`] if `lambda.len() != cone.dim()`, [`Error::NonFiniteInput`]
/// for a NaN or infinity in `lambda`.
pub fn cone_margin(cone: &WrenchCone, lambda: &[f64]) -> Result<f64> {
    check_vector("lambda", lambda, cone.dim)?;
    let margin = margin_unchecked(cone, lambda);
    // +∞ is the margin of an all-free cone; −∞ (or NaN) would be an overflow
    if margin.is_nan() || margin == f64::NEG_INFINITY {
        let inputs = [("lambda", lambda, 1)];
        return Err(crate::error::non_finite_result(
            "cone_margin",
            "margin",
            0,
            margin,
            &inputs,
        ));
    }
    Ok(margin)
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
