//! The error type of `hfmc-sim` (everything except the integrators, which report
//! [`IntegrationError`](crate::integrators::IntegrationError)s).

use thiserror::Error;

/// Everything that can go wrong in `hfmc-sim`'s references, inverse kinematics and
/// scenarios. Errors of `hfmc-core` are wrapped unchanged in [`Error::Core`].
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// An error of `hfmc-core` (bad input, unknown frame, singular matrix, ...).
    #[error(transparent)]
    Core(#[from] hfmc_core::Error),
    /// The inverse kinematics did not reach its tolerance.
    #[error(
        "inverse kinematics did not converge: residual {residual:e} (tolerance {tolerance:e}) \
         after {iterations} iteration(s): {reason}"
    )]
    IkNotConverged {
        /// Norm of the pose error (body-frame SE(3) log) at the best configuration found.
        residual: f64,
        /// The tolerance asked for.
        tolerance: f64,
        /// Newton iterations done (accepted and rejected steps).
        iterations: usize,
        /// Why it stopped (iteration limit, damping limit, non-finite values).
        reason: &'static str,
    },
    /// No inverse-kinematics solution on the requested branch was found.
    #[error(
        "no inverse-kinematics solution on the branch {branch} was found ({tried} seed(s) tried, {converged} converged)"
    )]
    BranchNotFound {
        /// Which branch.
        branch: &'static str,
        /// Number of seeds tried.
        tried: usize,
        /// Number of seeds whose Newton iteration converged (to another branch).
        converged: usize,
    },
    /// The continuation of the inverse kinematics along a path left the branch it started
    /// on or jumped (a step of the joint coordinates much larger than the predictor).
    #[error("inverse-kinematics continuation failed at t = {t}: {reason}")]
    Continuation {
        /// Time of the failed step.
        t: f64,
        /// What went wrong.
        reason: String,
    },
    /// A path could not be built or evaluated (bad waypoints, a heading parallel to the
    /// normal, a surface it cannot follow).
    #[error("path: {reason}")]
    Path {
        /// What was wrong.
        reason: String,
    },
    /// The joint reference cannot follow the path: at time `t` the inverse kinematics found
    /// no configuration reaching the path's pose (it leaves the workspace, or a robot with
    /// fewer than 6 joints cannot take the path's orientation).
    #[error(
        "the path leaves the robot's workspace at t = {t} s: pose error {residual:e} ({reason})"
    )]
    PathUnreachable {
        /// Time on the path (s).
        t: f64,
        /// Remaining pose error `‖log(g(q)⁻¹ g_d)‖` at the best configuration found.
        residual: f64,
        /// What the solver said.
        reason: String,
    },
    /// The joint reference crosses (or comes closer than the limit to) a singularity of the
    /// tool frame's Jacobian at time `t`.
    #[error(
        "the joint reference reaches a singularity at t = {t} s: σ_min(J) = {sigma_min:e} < {limit:e}"
    )]
    SingularPath {
        /// Time on the path (s).
        t: f64,
        /// Smallest singular value of `J` there.
        sigma_min: f64,
        /// The limit asked for.
        limit: f64,
    },
    /// The MCAP log could not be created or written (see [`crate::log`]).
    #[error("MCAP log {path}: {reason}")]
    Log {
        /// The log file.
        path: String,
        /// What the OS or the MCAP writer said.
        reason: String,
    },
    /// A value to be logged is NaN or infinite, which JSON cannot hold; nothing of the
    /// sample was written.
    #[error("cannot log the non-finite value {value} of {field} on {topic}")]
    LogNonFinite {
        /// The topic (`/hfmc/state`, ...).
        topic: &'static str,
        /// The field, with its index (`q[3]`, `gap`, `transforms[2].rotation.w`).
        field: String,
        /// The value.
        value: f64,
    },
    /// An array to be logged has the wrong length (n, m and f = n − m are fixed by the first
    /// sample); nothing of the sample was written.
    #[error("cannot log {field} on {topic}: length {got}, expected {expected}")]
    LogShape {
        /// The topic.
        topic: &'static str,
        /// The field.
        field: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// A sample time that is not a finite, non-negative number of nanoseconds below 2⁶⁴.
    #[error("cannot log a sample at t = {t}: the log time must be finite, >= 0 and below 2^64 ns")]
    LogTime {
        /// The time given (s).
        t: f64,
    },
    /// The integrator could not be set up or failed outside a run.
    #[error("integration failed: {reason}")]
    Integration {
        /// What the integrator said.
        reason: String,
    },
}

/// `Result` with [`enum@Error`].
pub type Result<T> = std::result::Result<T, Error>;
