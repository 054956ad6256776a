//! Dormand–Prince 5(4) with FSAL, scipy-style step-size control and Shampine's 4th-order
//! dense output.

use super::erk::{Erk, Row, Tableau};
use super::{Driver, IntegrationError, Options};

// Nodes.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;

// Runge–Kutta matrix, row by row: `(stage index, coefficient)`.
const A2: [(usize, f64); 1] = [(0, 1.0 / 5.0)];
const A3: [(usize, f64); 2] = [(0, 3.0 / 40.0), (1, 9.0 / 40.0)];
const A4: [(usize, f64); 3] = [(0, 44.0 / 45.0), (1, -56.0 / 15.0), (2, 32.0 / 9.0)];
const A5: [(usize, f64); 4] = [
    (0, 19372.0 / 6561.0),
    (1, -25360.0 / 2187.0),
    (2, 64448.0 / 6561.0),
    (3, -212.0 / 729.0),
];
const A6: [(usize, f64); 5] = [
    (0, 9017.0 / 3168.0),
    (1, -355.0 / 33.0),
    (2, 46732.0 / 5247.0),
    (3, 49.0 / 176.0),
    (4, -5103.0 / 18656.0),
];
/// 5th-order weights (= the last row of the matrix: FSAL).
const B: [(usize, f64); 5] = [
    (0, 35.0 / 384.0),
    (2, 500.0 / 1113.0),
    (3, 125.0 / 192.0),
    (4, -2187.0 / 6784.0),
    (5, 11.0 / 84.0),
];
/// Difference between the 5th- and the embedded 4th-order weights.
const E: [(usize, f64); 6] = [
    (0, 71.0 / 57600.0),
    (2, -71.0 / 16695.0),
    (3, 71.0 / 1920.0),
    (4, -17253.0 / 339200.0),
    (5, 22.0 / 525.0),
    (6, -1.0 / 40.0),
];
/// Shampine's dense-output coefficients (as in Hairer's `DOPRI5`).
const D: [(usize, f64); 6] = [
    (0, -12715105075.0 / 11282082432.0),
    (2, 87487479700.0 / 32700410799.0),
    (3, -10690763975.0 / 1880347072.0),
    (4, 701980252875.0 / 199316789632.0),
    (5, -1453857185.0 / 822651844.0),
    (6, 69997945.0 / 29380423.0),
];

/// The Dormand–Prince tableau.
#[derive(Clone, Debug)]
pub(crate) struct Dp5;

impl Tableau for Dp5 {
    const STAGES: usize = 7;
    const ORDER: usize = 5;
    const INTERIOR: &'static [(Row, f64)] =
        &[(&A2, C2), (&A3, C3), (&A4, C4), (&A5, C5), (&A6, 1.0)];
    const B: Row = &B;
    const E: Row = &E;
    const ERROR_EXPONENT: f64 = -0.2;
    const INITIAL_EXPONENT: f64 = 1.0 / 5.0;
    const DENSE: Option<Row> = Some(&D);
}

/// Dormand–Prince 5(4) integrator (see the [module documentation](super)).
///
/// ```
/// use std::ops::ControlFlow;
/// use hfmc_sim::integrators::{Dopri5, Options, system};
///
/// // y'' = -y as a first-order system.
/// let mut sys = system(2, |_t, y, dy| {
///     dy[0] = y[1];
///     dy[1] = -y[0];
///     Ok(())
/// });
/// let mut dp = Dopri5::new(2, Options::new(1e-8, 1e-10)).unwrap();
/// let times = [1.0, 2.0, 3.0];
/// let mut err: f64 = 0.0;
/// dp.solve(&mut sys, 0.0, &[1.0, 0.0], &times, &[], |t, y, _stats| {
///     err = err.max((y[0] - t.cos()).abs());
///     ControlFlow::Continue(())
/// })
/// .unwrap();
/// assert!(err < 1e-7);
/// ```
#[derive(Clone, Debug)]
pub struct Dopri5 {
    st: Erk<Dp5>,
    drv: Driver,
}

impl Dopri5 {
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

impl_integrator!(Dopri5);
