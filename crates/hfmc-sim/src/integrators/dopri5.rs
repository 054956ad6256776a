//! Dormand–Prince 5(4) with FSAL, scipy-style step-size control and Shampine's 4th-order
//! dense output.

use super::{
    Checked, Driver, IntegrationError, OdeSystem, Options, Segment, Stats, Stepper, eval, h_min,
    rms_ratio,
};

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

const SAFETY: f64 = 0.9;
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 10.0;
/// `-1/(q+1)` with `q = 4` the order of the error estimator.
const ERROR_EXPONENT: f64 = -0.2;
/// Step reduction after a non-finite right-hand side.
const NONFINITE_FACTOR: f64 = 0.5;

/// `out = y + h·Σ a_j k_j` over the listed stages.
fn combine(out: &mut [f64], y: &[f64], h: f64, k: &[f64], coefs: &[(usize, f64)]) {
    let n = y.len();
    for (i, (o, yi)) in out.iter_mut().zip(y).enumerate() {
        let s: f64 = coefs.iter().map(|&(j, a)| a * k[j * n + i]).sum();
        *o = yi + h * s;
    }
}

/// The one-step core.
#[derive(Clone, Debug)]
struct Dp5 {
    opts: Checked,
    t: f64,
    y: Vec<f64>,
    /// Stages `k1..k7`, each of length `n`, one after the other.
    k: Vec<f64>,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    /// Dense-output coefficients of the last step (5 blocks of `n`).
    rcont: Vec<f64>,
    t_prev: f64,
    h_last: f64,
    has_step: bool,
    /// Step size proposed for the next step.
    h_abs: f64,
}

impl Dp5 {
    fn new(opts: Checked) -> Self {
        let n = opts.dim;
        Self {
            opts,
            t: 0.0,
            y: vec![0.0; n],
            k: vec![0.0; 7 * n],
            ytmp: vec![0.0; n],
            ynew: vec![0.0; n],
            rcont: vec![0.0; 5 * n],
            t_prev: 0.0,
            h_last: 0.0,
            has_step: false,
            h_abs: 0.0,
        }
    }

    fn n(&self) -> usize {
        self.opts.dim
    }

    /// Error scale `atol_i + rtol·|y_i|` into `ytmp` (used by the initial step selection).
    fn scale_into_ytmp(&mut self) {
        for ((s, y), a) in self.ytmp.iter_mut().zip(&self.y).zip(&self.opts.atol) {
            *s = (a + self.opts.rtol * y.abs()).max(f64::MIN_POSITIVE);
        }
    }

    /// scipy's `select_initial_step` (Hairer, Nørsett & Wanner, II.4), with `k1 = f(t, y)`.
    fn select_initial_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<f64, IntegrationError> {
        let n = self.n();
        let interval = seg.hi - self.t;
        self.scale_into_ytmp();
        let (k1, rest) = self.k.split_at_mut(n);
        let d0 = rms_ratio(&self.y, &self.ytmp);
        let d1 = rms_ratio(k1, &self.ytmp);
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h0 = h0.min(interval);
        // y1 = y + h0·f0 into ynew, f1 into the k2 slot.
        for ((y1, y), f) in self.ynew.iter_mut().zip(&self.y).zip(k1.iter()) {
            *y1 = y + h0 * f;
        }
        let f1 = &mut rest[..n];
        let finite = eval(sys, seg.eval_time(self.t + h0), &self.ynew, f1, stats)?;
        if !finite {
            // The probe failed: take the cautious first guess and let the step control act.
            return Ok(h0.min(self.opts.h_max));
        }
        let s: f64 = f1
            .iter()
            .zip(k1.iter())
            .zip(&self.ytmp)
            .map(|((a, b), sc)| {
                let r = (a - b) / sc;
                r * r
            })
            .sum();
        let d2 = (s / n as f64).sqrt() / h0;
        let h1 = if d1 <= 1e-15 && d2 <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / 5.0)
        };
        Ok((100.0 * h0).min(h1).min(interval).min(self.opts.h_max))
    }

    /// Computes stages 2..7, the new solution (in `ynew`) and the error norm for a step of
    /// size `h` from `t` to `t_new`. `Ok(None)` if the right-hand side returned a
    /// non-finite value or the error norm is not a number.
    fn attempt<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        h: f64,
        t_new: f64,
        stats: &mut Stats,
    ) -> Result<Option<f64>, IntegrationError> {
        let n = self.n();
        let t = self.t;
        let stages: [(&[(usize, f64)], f64); 4] = [
            (&A2, t + C2 * h),
            (&A3, t + C3 * h),
            (&A4, t + C4 * h),
            (&A5, t + C5 * h),
        ];
        for (s, (coefs, ts)) in stages.iter().enumerate() {
            combine(&mut self.ytmp, &self.y, h, &self.k, coefs);
            let dst = &mut self.k[(s + 1) * n..(s + 2) * n];
            if !eval(sys, seg.eval_time(*ts), &self.ytmp, dst, stats)? {
                return Ok(None);
            }
        }
        combine(&mut self.ytmp, &self.y, h, &self.k, &A6);
        let te = seg.eval_time(t_new);
        if !eval(sys, te, &self.ytmp, &mut self.k[5 * n..6 * n], stats)? {
            return Ok(None);
        }
        combine(&mut self.ynew, &self.y, h, &self.k, &B);
        if !eval(sys, te, &self.ynew, &mut self.k[6 * n..7 * n], stats)? {
            return Ok(None);
        }
        if self.opts.fixed_step.is_some() {
            return Ok(Some(0.0));
        }
        let rtol = self.opts.rtol;
        let mut s = 0.0;
        for i in 0..n {
            let e: f64 = h * E.iter().map(|&(j, c)| c * self.k[j * n + i]).sum::<f64>();
            let sc = (self.opts.atol[i] + rtol * self.y[i].abs().max(self.ynew[i].abs()))
                .max(f64::MIN_POSITIVE);
            let r = e / sc;
            s += r * r;
        }
        let norm = (s / n as f64).sqrt();
        Ok(if norm.is_nan() { None } else { Some(norm) })
    }

    /// Accepts the attempted step: dense output, state, FSAL.
    fn accept(&mut self, h: f64, t_new: f64, stats: &mut Stats) {
        let n = self.n();
        let (r, rest) = self.rcont.split_at_mut(n);
        let (r1, rest) = rest.split_at_mut(n);
        let (r2, rest) = rest.split_at_mut(n);
        let (r3, r4) = rest.split_at_mut(n);
        for i in 0..n {
            let y0 = self.y[i];
            let ydiff = self.ynew[i] - y0;
            let bspl = h * self.k[i] - ydiff;
            r[i] = y0;
            r1[i] = ydiff;
            r2[i] = bspl;
            r3[i] = ydiff - h * self.k[6 * n + i] - bspl;
            r4[i] = h * D.iter().map(|&(j, c)| c * self.k[j * n + i]).sum::<f64>();
        }
        std::mem::swap(&mut self.y, &mut self.ynew);
        self.k.copy_within(6 * n..7 * n, 0);
        self.t_prev = self.t;
        self.t = t_new;
        self.h_last = h;
        self.has_step = true;
        stats.steps += 1;
        stats.order = 5;
        stats.last_step = h;
    }
}

impl Stepper for Dp5 {
    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn set_state(&mut self, t: f64, y: &[f64]) {
        self.t = t;
        self.t_prev = t;
        self.y.copy_from_slice(y);
        self.has_step = false;
    }

    fn start<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError> {
        let n = self.n();
        let t = self.t;
        if !eval(sys, seg.eval_time(t), &self.y, &mut self.k[..n], stats)? {
            return Err(IntegrationError::NonFinite { t, retries: 0 });
        }
        self.h_abs = match (self.opts.fixed_step, self.opts.h_init) {
            (Some(h), _) => h,
            (None, Some(h)) => h.min(self.opts.h_max),
            (None, None) => self.select_initial_step(sys, seg, stats)?,
        };
        Ok(())
    }

    fn start_keeping_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError> {
        if self.opts.fixed_step.is_some() || self.h_abs.is_nan() || self.h_abs <= 0.0 {
            return self.start(sys, seg, stats);
        }
        let n = self.n();
        let t = self.t;
        if !eval(sys, seg.eval_time(t), &self.y, &mut self.k[..n], stats)? {
            return Err(IntegrationError::NonFinite { t, retries: 0 });
        }
        self.h_abs = self.h_abs.min(self.opts.h_max);
        Ok(())
    }

    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError> {
        let n = self.n();
        let t = self.t;
        let min_step = h_min(t);
        let remaining = seg.hi - t;
        if remaining <= min_step {
            // Too close to the stop for a real step: land on it with an Euler step (FSAL
            // derivative, no evaluation) and a linear interpolant.
            let h = remaining;
            for i in 0..n {
                self.ynew[i] = self.y[i] + h * self.k[i];
            }
            self.rcont.fill(0.0);
            for i in 0..n {
                self.rcont[i] = self.y[i];
                self.rcont[n + i] = self.ynew[i] - self.y[i];
            }
            std::mem::swap(&mut self.y, &mut self.ynew);
            self.t_prev = t;
            self.t = seg.hi;
            self.h_last = h;
            self.has_step = true;
            return Ok(());
        }
        if let Some(hf) = self.opts.fixed_step {
            let (h, t_new) = if t + hf >= seg.hi {
                (seg.hi - t, seg.hi)
            } else {
                (hf, t + hf)
            };
            return match self.attempt(sys, seg, h, t_new, stats)? {
                Some(_) => {
                    self.accept(h, t_new, stats);
                    Ok(())
                }
                None => Err(IntegrationError::NonFinite { t, retries: 0 }),
            };
        }
        let mut h_abs = self.h_abs.min(self.opts.h_max).max(min_step);
        let mut rejected = false;
        let mut retries = 0u32;
        let mut last_nonfinite = false;
        loop {
            if h_abs < min_step {
                return Err(if last_nonfinite {
                    IntegrationError::NonFinite { t, retries }
                } else {
                    IntegrationError::StepSizeUnderflow { t, h: h_abs }
                });
            }
            let (h, t_new) = if t + h_abs >= seg.hi {
                (seg.hi - t, seg.hi)
            } else {
                let t_new = t + h_abs;
                (t_new - t, t_new)
            };
            match self.attempt(sys, seg, h, t_new, stats)? {
                None => {
                    stats.rejected += 1;
                    stats.nonfinite_retries += 1;
                    if retries >= self.opts.max_nonfinite_retries {
                        return Err(IntegrationError::NonFinite { t, retries });
                    }
                    retries += 1;
                    last_nonfinite = true;
                    rejected = true;
                    h_abs = h * NONFINITE_FACTOR;
                }
                Some(err) if err < 1.0 => {
                    let mut factor = if err == 0.0 {
                        MAX_FACTOR
                    } else {
                        MAX_FACTOR.min(SAFETY * err.powf(ERROR_EXPONENT))
                    };
                    if rejected {
                        factor = factor.min(1.0);
                    }
                    self.h_abs = h * factor;
                    self.accept(h, t_new, stats);
                    return Ok(());
                }
                Some(err) => {
                    stats.rejected += 1;
                    last_nonfinite = false;
                    rejected = true;
                    h_abs = h * MIN_FACTOR.max(SAFETY * err.powf(ERROR_EXPONENT));
                }
            }
        }
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        if !self.has_step || t == self.t {
            out.copy_from_slice(&self.y);
            return;
        }
        let n = self.n();
        let th = (t - self.t_prev) / self.h_last;
        let th1 = 1.0 - th;
        let r = &self.rcont;
        for (i, o) in out.iter_mut().enumerate() {
            *o = r[i]
                + th * (r[n + i] + th1 * (r[2 * n + i] + th * (r[3 * n + i] + th1 * r[4 * n + i])));
        }
    }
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
    st: Dp5,
    drv: Driver,
}

impl Dopri5 {
    /// Checks the options and allocates every buffer for a system of dimension `dim`.
    /// `max_order` is ignored; `fixed_step` switches the error control off.
    pub fn new(dim: usize, options: Options) -> Result<Self, IntegrationError> {
        let opts = options.check(dim)?;
        Ok(Self {
            st: Dp5::new(opts.clone()),
            drv: Driver::new(opts),
        })
    }
}

impl_integrator!(Dopri5);
