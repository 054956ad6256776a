//! Bogacki–Shampine 3(2) with FSAL (the method of MATLAB's `ode23` and scipy's `RK23`),
//! scipy-style step-size control and cubic Hermite dense output.

use super::erk::{Erk, Row, Tableau};
use super::{Driver, IntegrationError, Options};

/// The Bogacki–Shampine tableau: nodes 1/2, 3/4, 1; the 3rd-order weights are the last
/// row of the matrix (FSAL); the embedded 2nd-order weights are (7/24, 1/4, 1/3, 1/8).
#[derive(Clone, Debug)]
pub(crate) struct Bs3;

impl Tableau for Bs3 {
    const STAGES: usize = 4;
    const ORDER: usize = 3;
    const INTERIOR: &'static [(Row, f64)] = &[
        (&[(0, 1.0 / 2.0)], 1.0 / 2.0),
        (&[(1, 3.0 / 4.0)], 3.0 / 4.0),
    ];
    const B: Row = &[(0, 2.0 / 9.0), (1, 1.0 / 3.0), (2, 4.0 / 9.0)];
    const E: Row = &[
        (0, 2.0 / 9.0 - 7.0 / 24.0),
        (1, 1.0 / 3.0 - 1.0 / 4.0),
        (2, 4.0 / 9.0 - 1.0 / 3.0),
        (3, -1.0 / 8.0),
    ];
    const ERROR_EXPONENT: f64 = -1.0 / 3.0;
    const INITIAL_EXPONENT: f64 = 1.0 / 3.0;
    const DENSE: Option<Row> = None;
}

/// Bogacki–Shampine 3(2) integrator: four stages with FSAL, so three right-hand-side
/// evaluations per step (four on the first step after a start). The step is advanced with
/// the 3rd-order solution and controlled with the embedded 2nd-order estimate, as scipy's
/// `RK23` does (the same norm and factors as [`Dopri5`](super::Dopri5), with the exponent
/// −1/3); output between steps is the cubic Hermite interpolant of the step's ends and
/// their derivatives (3rd order, like the method).
///
/// It suits a right-hand side that jumps often, such as a sampled controller's
/// zero-order hold: every sample restarts the integrator, which costs a one-step method
/// only its first stage, and at the step sizes a sampling period allows a low order is
/// enough.
///
/// ```
/// use std::ops::ControlFlow;
/// use hfmc_sim::integrators::{Options, Rk23, system};
///
/// // y'' = -y as a first-order system.
/// let mut sys = system(2, |_t, y, dy| {
///     dy[0] = y[1];
///     dy[1] = -y[0];
///     Ok(())
/// });
/// let mut rk = Rk23::new(2, Options::new(1e-8, 1e-10)).unwrap();
/// let times = [1.0, 2.0, 3.0];
/// let mut err: f64 = 0.0;
/// rk.solve(&mut sys, 0.0, &[1.0, 0.0], &times, &[], |t, y, _stats| {
///     err = err.max((y[0] - t.cos()).abs());
///     ControlFlow::Continue(())
/// })
/// .unwrap();
/// assert!(err < 1e-6);
/// ```
#[derive(Clone, Debug)]
pub struct Rk23 {
    st: Erk<Bs3>,
    drv: Driver,
}

impl Rk23 {
    /// Checks the options and allocates every buffer for a system of dimension `dim`.
    /// `max_order` is ignored; `fixed_step` switches the error control off.
    pub fn new(dim: usize, options: Options) -> Result<Self, IntegrationError> {
        let opts = options.check(dim)?;
        Ok(Self {
            st: Erk::new(opts.clone()),
            drv: Driver::new(opts),
        })
    }
}

impl_integrator!(Rk23);
