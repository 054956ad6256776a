//! The explicit Runge–Kutta core shared by [`Dopri5`](super::Dopri5) and
//! [`Rk23`](super::Rk23): an embedded pair with FSAL (its last stage is the derivative at
//! the new solution), scipy-style step-size control, and a continuous extension of the
//! form of Hairer's `DOPRI5` (cubic Hermite plus an optional higher-order correction).

use super::{
    Checked, IntegrationError, OdeSystem, Segment, Stats, Stepper, eval, h_min, rms_ratio,
};

/// One row of a Runge–Kutta matrix or a weight vector: `(stage index, coefficient)`.
pub(crate) type Row = &'static [(usize, f64)];

/// An embedded explicit pair with FSAL. Stage 1 is `f(t, y)`; the stages listed in
/// [`Self::INTERIOR`] follow; the solution is `y + h·Σ b_j k_j` ([`Self::B`]); the last
/// stage (index [`Self::STAGES`] − 1) is `f(t + h, y_new)`, which is the next step's
/// stage 1.
pub(crate) trait Tableau: Clone + std::fmt::Debug {
    /// Stages, the FSAL one included.
    const STAGES: usize;
    /// Order of the propagated solution (reported in [`Stats::order`]).
    const ORDER: usize;
    /// Stages 2 ..= `STAGES − 1`: their matrix rows and nodes `c` (a node of 1 is
    /// evaluated at the step's end time itself).
    const INTERIOR: &'static [(Row, f64)];
    /// Weights of the propagated solution.
    const B: Row;
    /// Differences between the propagated and the embedded weights.
    const E: Row;
    /// `−1/(q+1)` with `q` the order of the error estimator.
    const ERROR_EXPONENT: f64;
    /// `1/(q+1)`, the exponent of the initial step selection.
    const INITIAL_EXPONENT: f64;
    /// Weights of the continuous extension's correction (`None`: cubic Hermite).
    const DENSE: Option<Row>;
}

const SAFETY: f64 = 0.9;
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 10.0;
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

/// The one-step core of the pair `T`.
#[derive(Clone, Debug)]
pub(crate) struct Erk<T: Tableau> {
    opts: Checked,
    t: f64,
    y: Vec<f64>,
    /// Stages `k1..k_s`, each of length `n`, one after the other.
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
    tableau: std::marker::PhantomData<T>,
}

impl<T: Tableau> Erk<T> {
    /// Every buffer for the dimension of `opts`.
    pub(crate) fn new(opts: Checked) -> Self {
        let n = opts.dim;
        Self {
            opts,
            t: 0.0,
            y: vec![0.0; n],
            k: vec![0.0; T::STAGES * n],
            ytmp: vec![0.0; n],
            ynew: vec![0.0; n],
            rcont: vec![0.0; 5 * n],
            t_prev: 0.0,
            h_last: 0.0,
            has_step: false,
            h_abs: 0.0,
            tableau: std::marker::PhantomData,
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
            (0.01 / d1.max(d2)).powf(T::INITIAL_EXPONENT)
        };
        Ok((100.0 * h0).min(h1).min(interval).min(self.opts.h_max))
    }

    /// Stage 1, `f(t, y)`, at the current state (a start's, after a discontinuity).
    fn first_stage<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError> {
        let (n, t) = (self.n(), self.t);
        if !eval(sys, seg.eval_time(t), &self.y, &mut self.k[..n], stats)? {
            return Err(IntegrationError::NonFinite { t, retries: 0 });
        }
        Ok(())
    }

    /// Computes stages 2..s, the new solution (in `ynew`) and the error norm for a step of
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
        for (s, &(coefs, c)) in T::INTERIOR.iter().enumerate() {
            combine(&mut self.ytmp, &self.y, h, &self.k, coefs);
            let ts = if c == 1.0 { t_new } else { t + c * h };
            let dst = &mut self.k[(s + 1) * n..(s + 2) * n];
            if !eval(sys, seg.eval_time(ts), &self.ytmp, dst, stats)? {
                return Ok(None);
            }
        }
        combine(&mut self.ynew, &self.y, h, &self.k, T::B);
        let last = (T::STAGES - 1) * n;
        let te = seg.eval_time(t_new);
        if !eval(sys, te, &self.ynew, &mut self.k[last..last + n], stats)? {
            return Ok(None);
        }
        if self.opts.fixed_step.is_some() {
            return Ok(Some(0.0));
        }
        let rtol = self.opts.rtol;
        let mut s = 0.0;
        for i in 0..n {
            let e: f64 = h * T::E
                .iter()
                .map(|&(j, c)| c * self.k[j * n + i])
                .sum::<f64>();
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
        let last = (T::STAGES - 1) * n;
        for i in 0..n {
            let y0 = self.y[i];
            let ydiff = self.ynew[i] - y0;
            let bspl = h * self.k[i] - ydiff;
            r[i] = y0;
            r1[i] = ydiff;
            r2[i] = bspl;
            r3[i] = ydiff - h * self.k[last + i] - bspl;
            r4[i] = match T::DENSE {
                Some(d) => h * d.iter().map(|&(j, c)| c * self.k[j * n + i]).sum::<f64>(),
                None => 0.0,
            };
        }
        std::mem::swap(&mut self.y, &mut self.ynew);
        self.k.copy_within((T::STAGES - 1) * n..T::STAGES * n, 0);
        self.t_prev = self.t;
        self.t = t_new;
        self.h_last = h;
        self.has_step = true;
        stats.steps += 1;
        stats.order = T::ORDER;
        stats.last_step = h;
    }
}

impl<T: Tableau> Stepper for Erk<T> {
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
        self.first_stage(sys, seg, stats)?;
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
        self.first_stage(sys, seg, stats)?;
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
                        MAX_FACTOR.min(SAFETY * err.powf(T::ERROR_EXPONENT))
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
                    h_abs = h * MIN_FACTOR.max(SAFETY * err.powf(T::ERROR_EXPONENT));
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
