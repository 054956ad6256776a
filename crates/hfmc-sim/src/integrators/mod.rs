//! Allocation-free ODE integrators for `y' = f(t, y)`, `y ∈ Rⁿ`.
//!
//! Three explicit methods share one driver:
//!
//! * [`Dopri5`] — the Dormand–Prince 5(4) Runge–Kutta pair (the method of MATLAB's `ode45`
//!   and scipy's `RK45`). Seven stages with FSAL, so six right-hand-side evaluations per
//!   step. The step is advanced with the 5th-order solution (local extrapolation) and the
//!   step size is controlled with the embedded 4th-order error estimate, exactly as scipy
//!   does it: error norm `‖e‖ = RMS_i( e_i / (atol_i + rtol·max(|y_i|, |y_new,i|)) )`,
//!   step accepted when `‖e‖ < 1`, new step `h·min(10, 0.9·‖e‖^(-1/5))` after an accepted
//!   step (at most `h` right after a rejection) and `h·max(0.2, 0.9·‖e‖^(-1/5))` after a
//!   rejection; the first step is chosen by scipy's `select_initial_step` (Hairer, Nørsett
//!   & Wanner, II.4). Output between steps comes from Shampine's 4th-order continuous
//!   extension (the dense output of Hairer's `DOPRI5`), so the steps never have to land
//!   on output times.
//! * [`Rk23`] — the Bogacki–Shampine 3(2) pair (MATLAB's `ode23`, scipy's `RK23`): four
//!   stages with FSAL, three evaluations per step, controlled like [`Dopri5`] with the
//!   exponent −1/3, cubic Hermite dense output. Both pairs run on one generic core.
//!   It is the cheap choice when the right-hand side jumps often (a sampled
//!   controller's zero-order hold restarts the integrator at every sample, which costs a
//!   one-step method one evaluation, and a sampling period's steps need no high order).
//! * [`Adams`] — variable-step, variable-order Adams–Bashforth–Moulton PECE with local
//!   extrapolation: the `DE`/`STEP`/`INTRP` algorithm of Shampine & Gordon (*Computer
//!   Solution of Ordinary Differential Equations*, 1975), which is also MATLAB's `ode113`.
//!   The history is kept as modified divided differences `φ`, the predictor is the order-`k`
//!   Adams–Bashforth formula and the corrector the order-`k+1` Adams–Moulton formula
//!   (`k = 1..=12`, so the result has order `k+1`, i.e. 2..=13). Error estimates for the
//!   order-`k` formula and for orders `k−2`, `k−1` (and `k+1` after a step) drive the order
//!   selection. The start phase raises the order and doubles the step at every step; later
//!   the step is doubled when the estimate `erk` for the new order allows it
//!   (`2^(k+1)·erk ≤ ½`), kept when `erk ≤ ½`, and otherwise reduced to
//!   `h·max(0.5, min(0.9, (1/(2·erk))^(1/(k+1))))`; after a failed error test it is halved
//!   (on the third failure in a row the order drops to 1, from the fourth on the optimal
//!   step is used). A round-off test rejects tolerances too small for `f64`, and for
//!   tolerances near that limit the sums are compensated (Kahan-style), as in `STEP`.
//!   Output between steps uses the interpolating polynomial of the last step (`INTRP`).
//!   Error norm: as in `DE`, the weights `w_i = rtol·|y_i| + atol_i` are taken at the start
//!   of the step and the norm is Euclidean, `‖e‖ = (Σ_i (e_i / w_i)²)^½`; the step is
//!   accepted when the order-`k` local error estimate is `≤ 1`. For `n` components this is
//!   up to `√n` times stricter than the RMS norm of [`Dopri5`] at the same tolerances.
//!
//! All integrators take the same [`Options`], drive any [`OdeSystem`], stop exactly at
//! declared discontinuity times and restart there (fresh start: new initial step, order 1
//! for Adams; the right-hand side is evaluated strictly inside each interval between
//! discontinuities, so either one-sided convention works), report the solution at
//! user-given output times through a callback (which may stop the integration), and keep
//! [`Stats`]. All buffers are allocated by `new`; [`Dopri5::solve`] / [`Adams::solve`] / [`Rk23::solve`]
//! (fresh start) and `resume` (continue from where the last call stopped) do not allocate.
//!
//! Failures are [`IntegrationError`]s, never panics: a NaN or infinite right-hand side value
//! rejects the step and retries with half the step (up to
//! [`Options::max_nonfinite_retries`] times in a row), steps below `16·ε·|t|` are a step
//! size underflow, and `max_steps` bounds the work of one call. [`Options::fixed_step`]
//! switches the error control off (to check the orders of the formulas).
//!
//! Only forward integration (`t_end ≥ t0`) is supported.

/// Generates the public driver methods of an integrator type with fields `st` (its
/// [`Stepper`]) and `drv` (its [`Driver`]), and its [`Integrator`] implementation.
macro_rules! impl_integrator {
    ($ty:ident) => {
        impl $ty {
            /// Fresh start at `(t0, y0)`, integrating up to the last of `output_times`
            /// (the end time; all must be finite, non-decreasing and `≥ t0`).
            ///
            /// The callback receives `(t, y(t), stats)` at every output time, in order
            /// (an output at `t0` reports `y0`), and may stop the integration by returning
            /// [`ControlFlow::Break`](std::ops::ControlFlow::Break). The integration stops
            /// exactly at every time of `discontinuities` (strictly increasing; those
            /// outside `(t0, t_end)` are ignored) and restarts there; the right-hand side
            /// is evaluated only strictly between two such times. Does not allocate.
            pub fn solve<S, F>(
                &mut self,
                sys: &mut S,
                t0: f64,
                y0: &[f64],
                output_times: &[f64],
                discontinuities: &[f64],
                callback: F,
            ) -> Result<$crate::integrators::SolveReport, $crate::integrators::IntegrationError>
            where
                S: $crate::integrators::OdeSystem + ?Sized,
                F: FnMut(f64, &[f64], &$crate::integrators::Stats) -> std::ops::ControlFlow<()>,
            {
                self.drv
                    .setup_solve(&mut self.st, sys, t0, y0, output_times, discontinuities)?;
                self.drv
                    .drive(&mut self.st, sys, output_times, discontinuities, callback)
            }

            /// Continues the last integration (keeping the step size, the history and the
            /// statistics) from the time reported last — the end time of the last call, the
            /// output time at which its callback stopped it, or after an error the state
            /// reached ([`t`](Self::t)) — up to the last of `output_times` (all `≥` that
            /// time). The step budget `max_steps` starts anew.
            ///
            /// If the right-hand side changes at the reported time (say a controller
            /// updated its input in the callback), include that time in `discontinuities`:
            /// the integration then restarts there, from the solution interpolated at that
            /// time if the integrator had already stepped beyond it. Does not allocate.
            pub fn resume<S, F>(
                &mut self,
                sys: &mut S,
                output_times: &[f64],
                discontinuities: &[f64],
                callback: F,
            ) -> Result<$crate::integrators::SolveReport, $crate::integrators::IntegrationError>
            where
                S: $crate::integrators::OdeSystem + ?Sized,
                F: FnMut(f64, &[f64], &$crate::integrators::Stats) -> std::ops::ControlFlow<()>,
            {
                self.drv.setup_resume(sys, output_times, discontinuities)?;
                self.drv
                    .drive(&mut self.st, sys, output_times, discontinuities, callback)
            }

            /// Stepwise use, for a driver of its own (a hybrid simulation that locates
            /// events on the dense output): a fresh start at `(t0, y0)` of a segment that
            /// ends at the declared discontinuity `t_stop > t0` (the right-hand side is
            /// evaluated only strictly inside `(t0, t_stop)`). Take the steps with
            /// [`step_segment`](Self::step_segment). The statistics keep counting (a
            /// `solve` resets them); each call counts as a restart. Does not allocate.
            pub fn begin_segment(
                &mut self,
                t0: f64,
                y0: &[f64],
                t_stop: f64,
            ) -> Result<(), $crate::integrators::IntegrationError> {
                if y0.len() != self.drv.opts.dim {
                    return Err($crate::integrators::IntegrationError::DimensionMismatch {
                        what: "y0",
                        expected: self.drv.opts.dim,
                        found: y0.len(),
                    });
                }
                if !(t0.is_finite() && t_stop.is_finite() && t_stop > t0)
                    || y0.iter().any(|v| !v.is_finite())
                {
                    return Err($crate::integrators::IntegrationError::InvalidOptions {
                        name: "begin_segment",
                        reason: "needs finite t0 < t_stop and a finite y0",
                    });
                }
                $crate::integrators::Stepper::set_state(&mut self.st, t0, y0);
                self.drv.seg_lo = t0;
                self.drv.seg_lo_disc = true;
                self.drv.seg_hi = t_stop;
                self.drv.needs_start = true;
                self.drv.warm_start = false;
                self.drv.active = false;
                self.drv.stats.restarts += 1;
                Ok(())
            }

            /// [`begin_segment`](Self::begin_segment) after a discontinuity that only
            /// changes the right-hand side (a zero-order-hold sample): the first
            /// derivative is evaluated anew, but a one-step method keeps the step size it
            /// proposed last instead of choosing a first step again (`Dopri5`; Adams
            /// restarts cold, at order 1: its history of derivatives is invalid across the
            /// jump). Without a step taken before it is `begin_segment`. Does not allocate.
            pub fn begin_segment_keeping_step(
                &mut self,
                t0: f64,
                y0: &[f64],
                t_stop: f64,
            ) -> Result<(), $crate::integrators::IntegrationError> {
                self.begin_segment(t0, y0, t_stop)?;
                self.drv.warm_start = true;
                Ok(())
            }

            /// One accepted step of the segment begun by
            /// [`begin_segment`](Self::begin_segment), never beyond its end (landing on it
            /// exactly when shortened); returns the time reached. The solution inside the
            /// step is [`dense_output`](Self::dense_output). Does not allocate.
            pub fn step_segment<S>(
                &mut self,
                sys: &mut S,
            ) -> Result<f64, $crate::integrators::IntegrationError>
            where
                S: $crate::integrators::OdeSystem + ?Sized,
            {
                let seg = $crate::integrators::Segment {
                    lo: self.drv.seg_lo,
                    lo_disc: true,
                    hi: self.drv.seg_hi,
                    hi_disc: true,
                };
                if self.drv.needs_start {
                    if self.drv.warm_start {
                        $crate::integrators::Stepper::start_keeping_step(
                            &mut self.st,
                            sys,
                            &seg,
                            &mut self.drv.stats,
                        )?;
                    } else {
                        $crate::integrators::Stepper::start(
                            &mut self.st,
                            sys,
                            &seg,
                            &mut self.drv.stats,
                        )?;
                    }
                    self.drv.needs_start = false;
                    self.drv.warm_start = false;
                }
                $crate::integrators::Stepper::step(&mut self.st, sys, &seg, &mut self.drv.stats)?;
                Ok($crate::integrators::Stepper::t(&self.st))
            }

            /// The solution at `t` inside the last step (its dense output) into `out`.
            pub fn dense_output(&self, t: f64, out: &mut [f64]) {
                $crate::integrators::Stepper::interpolate(&self.st, t, out);
            }

            /// Statistics of the integration since the last `solve`.
            pub fn stats(&self) -> &$crate::integrators::Stats {
                &self.drv.stats
            }

            /// Internal time reached (may lie beyond the last reported output).
            pub fn t(&self) -> f64 {
                $crate::integrators::Stepper::t(&self.st)
            }

            /// State at [`t`](Self::t).
            pub fn y(&self) -> &[f64] {
                $crate::integrators::Stepper::y(&self.st)
            }

            /// Dimension of the systems this integrator was made for.
            pub fn dim(&self) -> usize {
                self.drv.opts.dim
            }
        }

        impl $crate::integrators::Integrator for $ty {
            fn solve<S, F>(
                &mut self,
                sys: &mut S,
                t0: f64,
                y0: &[f64],
                output_times: &[f64],
                discontinuities: &[f64],
                callback: F,
            ) -> Result<$crate::integrators::SolveReport, $crate::integrators::IntegrationError>
            where
                S: $crate::integrators::OdeSystem + ?Sized,
                F: FnMut(f64, &[f64], &$crate::integrators::Stats) -> std::ops::ControlFlow<()>,
            {
                $ty::solve(self, sys, t0, y0, output_times, discontinuities, callback)
            }

            fn resume<S, F>(
                &mut self,
                sys: &mut S,
                output_times: &[f64],
                discontinuities: &[f64],
                callback: F,
            ) -> Result<$crate::integrators::SolveReport, $crate::integrators::IntegrationError>
            where
                S: $crate::integrators::OdeSystem + ?Sized,
                F: FnMut(f64, &[f64], &$crate::integrators::Stats) -> std::ops::ControlFlow<()>,
            {
                $ty::resume(self, sys, output_times, discontinuities, callback)
            }

            fn stats(&self) -> &$crate::integrators::Stats {
                $ty::stats(self)
            }

            fn t(&self) -> f64 {
                $ty::t(self)
            }

            fn y(&self) -> &[f64] {
                $ty::y(self)
            }
        }
    };
}

mod adams;
mod bs23;
mod dopri5;
mod erk;

pub use adams::Adams;
pub use bs23::Rk23;
pub use dopri5::Dopri5;

use std::error::Error as StdError;
use std::fmt;
use std::ops::ControlFlow;

/// The error a right-hand side may return; its message is carried through
/// [`IntegrationError::Rhs`].
#[derive(Debug)]
pub struct RhsError {
    inner: Box<dyn StdError + Send + Sync + 'static>,
}

impl RhsError {
    /// Wraps an error value or a message (`&str` and `String` work too).
    pub fn new(error: impl Into<Box<dyn StdError + Send + Sync + 'static>>) -> Self {
        Self {
            inner: error.into(),
        }
    }

    /// The wrapped error.
    pub fn get_ref(&self) -> &(dyn StdError + Send + Sync + 'static) {
        &*self.inner
    }

    /// Unwraps the wrapped error.
    pub fn into_inner(self) -> Box<dyn StdError + Send + Sync + 'static> {
        self.inner
    }
}

impl fmt::Display for RhsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.inner, f)
    }
}

impl StdError for RhsError {
    fn source(&self) -> Option<&(dyn StdError + 'static)> {
        self.inner.source()
    }
}

/// A right-hand side `y' = f(t, y)`.
pub trait OdeSystem {
    /// The dimension `n` of the state.
    fn dim(&self) -> usize;

    /// Writes `f(t, y)` into `dydt` (both of length [`dim`](Self::dim)).
    ///
    /// Non-finite values in `dydt` are not errors: the integrators shrink the step and
    /// retry, and give up with [`IntegrationError::NonFinite`].
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError>;
}

impl<S: OdeSystem + ?Sized> OdeSystem for &mut S {
    fn dim(&self) -> usize {
        (**self).dim()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        (**self).rhs(t, y, dydt)
    }
}

/// An [`OdeSystem`] made of a dimension and a closure, see [`system`].
#[derive(Clone, Debug)]
pub struct FnSystem<F> {
    dim: usize,
    f: F,
}

/// Wraps a closure `f(t, y, dydt) -> Result<(), RhsError>` as an [`OdeSystem`] of
/// dimension `dim`.
pub fn system<F>(dim: usize, f: F) -> FnSystem<F>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), RhsError>,
{
    FnSystem { dim, f }
}

impl<F> OdeSystem for FnSystem<F>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), RhsError>,
{
    fn dim(&self) -> usize {
        self.dim
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        (self.f)(t, y, dydt)
    }
}

/// Absolute tolerance: one value for all components or one per component.
#[derive(Clone, Debug, PartialEq)]
pub enum AbsTol {
    /// The same absolute tolerance for every component.
    Scalar(f64),
    /// One absolute tolerance per component (length must equal the dimension).
    PerComponent(Vec<f64>),
}

impl From<f64> for AbsTol {
    fn from(v: f64) -> Self {
        AbsTol::Scalar(v)
    }
}

impl From<Vec<f64>> for AbsTol {
    fn from(v: Vec<f64>) -> Self {
        AbsTol::PerComponent(v)
    }
}

/// Options shared by [`Dopri5`] and [`Adams`]; checked by their `new`.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Relative tolerance, `> 0` (values below `100·ε` are raised to `100·ε`, as scipy does).
    pub rtol: f64,
    /// Absolute tolerance(s), `≥ 0` and finite.
    pub atol: AbsTol,
    /// Size of the first step (and of the first step after each discontinuity); `None`
    /// chooses it automatically.
    pub h_init: Option<f64>,
    /// Largest step size; `None` for no limit.
    pub h_max: Option<f64>,
    /// Largest number of accepted steps in one call of `solve` or `resume`.
    pub max_steps: u64,
    /// Largest order `k` of the Adams formulas, `1..=12` (only [`Adams`]): the predictor
    /// has order `k` and the (locally extrapolated) result order `k+1`.
    pub max_order: usize,
    /// Fixed step size without error control (for tests of the formulas' order). Steps
    /// are shortened only to land on discontinuities and on the end time; [`Adams`] gets
    /// there through its start phase (see [`Adams::new`]) and keeps the order at
    /// `max_order`.
    pub fixed_step: Option<f64>,
    /// How many times in a row a step is shrunk because the right-hand side returned a
    /// non-finite value before giving up with [`IntegrationError::NonFinite`].
    pub max_nonfinite_retries: u32,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: AbsTol::Scalar(1e-9),
            h_init: None,
            h_max: None,
            max_steps: 500_000,
            max_order: 12,
            fixed_step: None,
            max_nonfinite_retries: 10,
        }
    }
}

impl Options {
    /// Default options with the given tolerances.
    pub fn new(rtol: f64, atol: impl Into<AbsTol>) -> Self {
        Self {
            rtol,
            atol: atol.into(),
            ..Self::default()
        }
    }

    /// Sets [`h_init`](Self::h_init).
    pub fn with_h_init(mut self, h: f64) -> Self {
        self.h_init = Some(h);
        self
    }

    /// Sets [`h_max`](Self::h_max).
    pub fn with_h_max(mut self, h: f64) -> Self {
        self.h_max = Some(h);
        self
    }

    /// Sets [`max_steps`](Self::max_steps).
    pub fn with_max_steps(mut self, n: u64) -> Self {
        self.max_steps = n;
        self
    }

    /// Sets [`max_order`](Self::max_order).
    pub fn with_max_order(mut self, k: usize) -> Self {
        self.max_order = k;
        self
    }

    /// Sets [`fixed_step`](Self::fixed_step).
    pub fn with_fixed_step(mut self, h: f64) -> Self {
        self.fixed_step = Some(h);
        self
    }

    /// Checks the options for a system of dimension `dim` and returns them in the form the
    /// steppers use.
    pub(crate) fn check(&self, dim: usize) -> Result<Checked, IntegrationError> {
        let invalid = |name, reason| Err(IntegrationError::InvalidOptions { name, reason });
        if dim == 0 {
            return invalid("dim", "must be at least 1");
        }
        if !(self.rtol.is_finite() && self.rtol > 0.0) {
            return invalid("rtol", "must be finite and > 0");
        }
        let atol = match &self.atol {
            AbsTol::Scalar(a) => vec![*a; dim],
            AbsTol::PerComponent(v) => {
                if v.len() != dim {
                    return Err(IntegrationError::DimensionMismatch {
                        what: "atol",
                        expected: dim,
                        found: v.len(),
                    });
                }
                v.clone()
            }
        };
        if atol.iter().any(|a| !(a.is_finite() && *a >= 0.0)) {
            return invalid("atol", "must be finite and >= 0");
        }
        let positive = |h: f64| h.is_finite() && h > 0.0;
        if self.h_init.is_some_and(|h| !positive(h)) {
            return invalid("h_init", "must be finite and > 0");
        }
        let h_max = match self.h_max {
            None => f64::INFINITY,
            Some(h) if h > 0.0 => h,
            Some(_) => return invalid("h_max", "must be > 0"),
        };
        if !(1..=12).contains(&self.max_order) {
            return invalid("max_order", "must be in 1..=12");
        }
        if self.fixed_step.is_some_and(|h| !positive(h)) {
            return invalid("fixed_step", "must be finite and > 0");
        }
        Ok(Checked {
            dim,
            rtol: self.rtol.max(100.0 * f64::EPSILON),
            atol,
            h_init: self.h_init,
            h_max,
            max_steps: self.max_steps,
            max_order: self.max_order,
            fixed_step: self.fixed_step,
            max_nonfinite_retries: self.max_nonfinite_retries,
        })
    }
}

/// Validated options.
#[derive(Clone, Debug)]
pub(crate) struct Checked {
    pub dim: usize,
    pub rtol: f64,
    pub atol: Vec<f64>,
    pub h_init: Option<f64>,
    pub h_max: f64,
    pub max_steps: u64,
    pub max_order: usize,
    pub fixed_step: Option<f64>,
    pub max_nonfinite_retries: u32,
}

/// The interface common to [`Dopri5`] and [`Adams`], for code generic over the method.
/// The methods are documented on the types ([`Dopri5::solve`], [`Dopri5::resume`], …).
pub trait Integrator {
    /// See [`Dopri5::solve`].
    fn solve<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        output_times: &[f64],
        discontinuities: &[f64],
        callback: F,
    ) -> Result<SolveReport, IntegrationError>
    where
        S: OdeSystem + ?Sized,
        F: FnMut(f64, &[f64], &Stats) -> ControlFlow<()>;

    /// See [`Dopri5::resume`].
    fn resume<S, F>(
        &mut self,
        sys: &mut S,
        output_times: &[f64],
        discontinuities: &[f64],
        callback: F,
    ) -> Result<SolveReport, IntegrationError>
    where
        S: OdeSystem + ?Sized,
        F: FnMut(f64, &[f64], &Stats) -> ControlFlow<()>;

    /// Statistics since the last `solve`.
    fn stats(&self) -> &Stats;

    /// Internal time reached.
    fn t(&self) -> f64;

    /// State at [`t`](Self::t).
    fn y(&self) -> &[f64];
}

/// Counters of one integration (since the last `solve`; `resume` keeps counting).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts (error test failures and non-finite right-hand sides).
    pub rejected: u64,
    /// Of [`rejected`](Self::rejected), those caused by a non-finite right-hand side.
    pub nonfinite_retries: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Fresh starts at declared discontinuities (the initial start is not counted).
    pub restarts: u64,
    /// Order of the last accepted step: 5 for [`Dopri5`], the Adams order `k` (1..=12,
    /// the predictor's order) for [`Adams`]; 0 before the first step.
    pub order: usize,
    /// Size of the last accepted step (0 before the first step).
    pub last_step: f64,
}

/// What `solve` and `resume` return when no error occurred.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveReport {
    /// The time the solution has been reported up to: the end time, or the output time at
    /// which the callback stopped the integration.
    pub t: f64,
    /// `true` if the callback returned [`ControlFlow::Break`].
    pub interrupted: bool,
    /// The statistics at that point.
    pub stats: Stats,
}

/// Everything that can make an integration fail.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrationError {
    /// The right-hand side kept returning NaN or infinite values although the step was
    /// shrunk (or it did so at a point where no step can be shrunk).
    #[error(
        "the right-hand side returned a non-finite value at t = {t} (after {retries} step reductions)"
    )]
    NonFinite {
        /// Start of the step that could not be taken.
        t: f64,
        /// Step reductions tried.
        retries: u32,
    },
    /// The step size needed fell below `16·ε·|t|`.
    #[error("step size underflow at t = {t} (h = {h:e})")]
    StepSizeUnderflow {
        /// Where the integration got stuck.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// More than `max_steps` accepted steps in one call.
    #[error("more than {max_steps} steps needed, stopped at t = {t}")]
    TooManySteps {
        /// Where the integration stopped.
        t: f64,
        /// The limit.
        max_steps: u64,
    },
    /// The tolerances are too small for the floating-point precision (Adams' round-off test).
    #[error(
        "tolerance too small for the machine precision at t = {t}; rtol and atol must be scaled by at least {factor}"
    )]
    ToleranceTooSmall {
        /// Where it was noticed.
        t: f64,
        /// Factor by which the tolerances would have to grow.
        factor: f64,
    },
    /// The right-hand side returned an error.
    #[error("the right-hand side failed at t = {t}: {source}")]
    Rhs {
        /// Time of the failing evaluation.
        t: f64,
        /// The error it returned.
        #[source]
        source: RhsError,
    },
    /// An option or argument is invalid.
    #[error("invalid `{name}`: {reason}")]
    InvalidOptions {
        /// The option or argument.
        name: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A slice or the system has the wrong length.
    #[error("`{what}` has dimension {found}, expected {expected}")]
    DimensionMismatch {
        /// The slice or system.
        what: &'static str,
        /// The integrator's dimension.
        expected: usize,
        /// The length given.
        found: usize,
    },
}

// ---------------------------------------------------------------------------------------
// Shared machinery (crate-private).

/// Smallest step allowed at time `t`.
pub(crate) fn h_min(t: f64) -> f64 {
    (16.0 * f64::EPSILON * t.abs()).max(f64::MIN_POSITIVE)
}

/// The next representable number above `x` (finite `x`).
fn next_up(x: f64) -> f64 {
    if x == 0.0 {
        f64::from_bits(1)
    } else if x > 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        f64::from_bits(x.to_bits() - 1)
    }
}

/// The next representable number below `x` (finite `x`).
fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

/// The interval between two stops (start, discontinuities, end) being integrated.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Segment {
    /// Left end (start of the integration or a discontinuity).
    pub lo: f64,
    /// Whether `lo` is a declared discontinuity.
    pub lo_disc: bool,
    /// Right end: steps are shortened to land on it.
    pub hi: f64,
    /// Whether `hi` is a declared discontinuity.
    pub hi_disc: bool,
}

impl Segment {
    /// The time at which to evaluate the right-hand side for a point at `t`: discontinuity
    /// ends are replaced by the nearest representable time inside the segment.
    pub fn eval_time(&self, t: f64) -> f64 {
        if self.hi_disc && t >= self.hi {
            let d = next_down(self.hi);
            if d > self.lo { d } else { t }
        } else if self.lo_disc && t <= self.lo {
            let u = next_up(self.lo);
            if u < self.hi { u } else { t }
        } else {
            t
        }
    }
}

/// Evaluates the right-hand side, counts it, and says whether all values are finite.
pub(crate) fn eval<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    dydt: &mut [f64],
    stats: &mut Stats,
) -> Result<bool, IntegrationError> {
    stats.rhs_evals += 1;
    sys.rhs(t, y, dydt)
        .map_err(|source| IntegrationError::Rhs { t, source })?;
    Ok(dydt.iter().all(|v| v.is_finite()))
}

/// Root mean square of `num_i / den_i`.
pub(crate) fn rms_ratio(num: &[f64], den: &[f64]) -> f64 {
    let s: f64 = num
        .iter()
        .zip(den)
        .map(|(a, b)| {
            let r = a / b;
            r * r
        })
        .sum();
    (s / num.len() as f64).sqrt()
}

/// What the driver needs from a one-step method.
pub(crate) trait Stepper {
    /// Current time.
    fn t(&self) -> f64;
    /// Current state.
    fn y(&self) -> &[f64];
    /// Sets the state (no step taken yet); `start` must follow before `step`.
    fn set_state(&mut self, t: f64, y: &[f64]);
    /// Fresh start at the current state: evaluates the derivative, chooses the first step.
    fn start<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError>;
    /// [`start`](Self::start) after a discontinuity of the right-hand side only: evaluates
    /// the derivative but may keep the step size proposed last (a one-step method). The
    /// default is a cold start.
    fn start_keeping_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError> {
        self.start(sys, seg, stats)
    }
    /// Takes one accepted step, not beyond `seg.hi` (landing on it exactly when shortened).
    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError>;
    /// The solution at `t` in the last step `[t_prev, t]` (or at `t` itself) into `out`.
    fn interpolate(&self, t: f64, out: &mut [f64]);
}

/// Driver state shared by the integrators.
#[derive(Clone, Debug)]
pub(crate) struct Driver {
    pub opts: Checked,
    /// Buffer handed to the output callback.
    pub yout: Vec<f64>,
    pub stats: Stats,
    /// Time up to which the solution has been reported.
    pub t_reported: f64,
    /// Start time of the last solve.
    pub t_start: f64,
    /// Whether a solve has been set up (so `resume` can work).
    pub active: bool,
    /// Whether the stepper must be started before its next step.
    pub needs_start: bool,
    /// Left end of the current segment.
    pub seg_lo: f64,
    /// Whether `seg_lo` is a discontinuity.
    pub seg_lo_disc: bool,
    /// Right end of a stepwise segment ([`Dopri5::begin_segment`]).
    pub seg_hi: f64,
    /// Whether the next start may keep the step size ([`Dopri5::begin_segment_keeping_step`]).
    pub warm_start: bool,
}

impl Driver {
    pub fn new(opts: Checked) -> Self {
        let n = opts.dim;
        Self {
            opts,
            yout: vec![0.0; n],
            stats: Stats::default(),
            t_reported: 0.0,
            t_start: 0.0,
            active: false,
            needs_start: false,
            seg_lo: 0.0,
            seg_lo_disc: false,
            seg_hi: 0.0,
            warm_start: false,
        }
    }

    fn check_dim<S: OdeSystem + ?Sized>(&self, sys: &S) -> Result<(), IntegrationError> {
        if sys.dim() != self.opts.dim {
            return Err(IntegrationError::DimensionMismatch {
                what: "system",
                expected: self.opts.dim,
                found: sys.dim(),
            });
        }
        Ok(())
    }

    /// Checks output times (non-empty, finite, non-decreasing, `≥ t_start`) and
    /// discontinuities (finite, strictly increasing).
    fn check_times(
        t_start: f64,
        outputs: &[f64],
        discontinuities: &[f64],
    ) -> Result<(), IntegrationError> {
        let invalid = |name, reason| Err(IntegrationError::InvalidOptions { name, reason });
        let Some(&first) = outputs.first() else {
            return invalid(
                "output_times",
                "must not be empty (its last entry is the end time)",
            );
        };
        if outputs.iter().any(|t| !t.is_finite()) {
            return invalid("output_times", "must be finite");
        }
        if outputs.windows(2).any(|w| w[1] < w[0]) {
            return invalid("output_times", "must be non-decreasing");
        }
        if first < t_start {
            return invalid(
                "output_times",
                "must not lie before the start time (t_end < t0 or output before t0)",
            );
        }
        if discontinuities.iter().any(|t| !t.is_finite()) {
            return invalid("discontinuities", "must be finite");
        }
        if discontinuities.windows(2).any(|w| w[1] <= w[0]) {
            return invalid("discontinuities", "must be strictly increasing");
        }
        Ok(())
    }

    /// Validates the arguments of a fresh solve and sets the stepper to `(t0, y0)`.
    pub fn setup_solve<St: Stepper, S: OdeSystem + ?Sized>(
        &mut self,
        stepper: &mut St,
        sys: &S,
        t0: f64,
        y0: &[f64],
        outputs: &[f64],
        discontinuities: &[f64],
    ) -> Result<(), IntegrationError> {
        self.check_dim(sys)?;
        if !t0.is_finite() {
            return Err(IntegrationError::InvalidOptions {
                name: "t0",
                reason: "must be finite",
            });
        }
        if y0.len() != self.opts.dim {
            return Err(IntegrationError::DimensionMismatch {
                what: "y0",
                expected: self.opts.dim,
                found: y0.len(),
            });
        }
        if y0.iter().any(|v| !v.is_finite()) {
            return Err(IntegrationError::InvalidOptions {
                name: "y0",
                reason: "must be finite",
            });
        }
        Self::check_times(t0, outputs, discontinuities)?;
        stepper.set_state(t0, y0);
        self.stats = Stats::default();
        self.t_reported = t0;
        self.t_start = t0;
        self.active = true;
        self.needs_start = true;
        self.seg_lo = t0;
        self.seg_lo_disc = false;
        Ok(())
    }

    /// Validates the arguments of a resume.
    pub fn setup_resume<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &S,
        outputs: &[f64],
        discontinuities: &[f64],
    ) -> Result<(), IntegrationError> {
        if !self.active {
            return Err(IntegrationError::InvalidOptions {
                name: "resume",
                reason: "no integration to resume: call solve first",
            });
        }
        self.check_dim(sys)?;
        Self::check_times(self.t_reported, outputs, discontinuities)
    }

    /// Integrates from the reported time to the last output time. After an error the
    /// integration can be resumed from the state reached ([`Stepper::t`]).
    pub fn drive<St, S, F>(
        &mut self,
        stepper: &mut St,
        sys: &mut S,
        outputs: &[f64],
        discontinuities: &[f64],
        callback: F,
    ) -> Result<SolveReport, IntegrationError>
    where
        St: Stepper,
        S: OdeSystem + ?Sized,
        F: FnMut(f64, &[f64], &Stats) -> ControlFlow<()>,
    {
        let result = self.drive_inner(stepper, sys, outputs, discontinuities, callback);
        if result.is_err() {
            self.t_reported = self.t_reported.max(stepper.t());
        }
        result
    }

    fn drive_inner<St, S, F>(
        &mut self,
        stepper: &mut St,
        sys: &mut S,
        outputs: &[f64],
        discontinuities: &[f64],
        mut callback: F,
    ) -> Result<SolveReport, IntegrationError>
    where
        St: Stepper,
        S: OdeSystem + ?Sized,
        F: FnMut(f64, &[f64], &Stats) -> ControlFlow<()>,
    {
        let t_end = outputs[outputs.len() - 1];
        let mut oi = 0;
        // Discontinuities at or before the start of the solve are ignored; one at the
        // reported time is still ahead (the callback stopped right before the restart, or
        // the last call ended there).
        let (t_start, t_rep) = (self.t_start, self.t_reported);
        let mut di = discontinuities.partition_point(|&d| d <= t_start || d < t_rep);
        let mut steps = 0u64;
        loop {
            let t_int = stepper.t();
            let (hi, hi_disc) = match discontinuities.get(di) {
                Some(&d) if d < t_end => (d, true),
                _ => (t_end, false),
            };
            // Report everything up to the current time (but not past the next stop).
            let limit = t_int.min(hi);
            while oi < outputs.len() && outputs[oi] <= limit {
                let to = outputs[oi];
                if to == t_int {
                    self.yout.copy_from_slice(stepper.y());
                } else {
                    stepper.interpolate(to, &mut self.yout);
                }
                oi += 1;
                if callback(to, &self.yout, &self.stats).is_break() {
                    self.t_reported = to;
                    return Ok(SolveReport {
                        t: to,
                        interrupted: true,
                        stats: self.stats,
                    });
                }
            }
            if t_int >= hi {
                if !hi_disc {
                    break;
                }
                // Stop exactly at the discontinuity and restart there.
                if t_int > hi {
                    // Only on resume: the last step went past a newly declared discontinuity.
                    stepper.interpolate(hi, &mut self.yout);
                    stepper.set_state(hi, &self.yout);
                }
                self.needs_start = true;
                self.seg_lo = hi;
                self.seg_lo_disc = true;
                self.stats.restarts += 1;
                di += 1;
                continue;
            }
            let seg = Segment {
                lo: self.seg_lo,
                lo_disc: self.seg_lo_disc,
                hi,
                hi_disc,
            };
            if self.needs_start {
                stepper.start(sys, &seg, &mut self.stats)?;
                self.needs_start = false;
            }
            if steps >= self.opts.max_steps {
                return Err(IntegrationError::TooManySteps {
                    t: t_int,
                    max_steps: self.opts.max_steps,
                });
            }
            stepper.step(sys, &seg, &mut self.stats)?;
            steps += 1;
        }
        self.t_reported = t_end;
        Ok(SolveReport {
            t: t_end,
            interrupted: false,
            stats: self.stats,
        })
    }
}
