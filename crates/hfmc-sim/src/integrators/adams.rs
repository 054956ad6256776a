//! Variable-step, variable-order Adams–Bashforth–Moulton PECE: Shampine & Gordon's
//! `STEP` (one step: modified divided differences, order and step selection), `INTRP`
//! (interpolation) and the step limiting of `DE`.
//!
//! Notation follows the book: `φ_i` (the modified divided differences, columns `1..=k+2`
//! of `phi`, plus columns 15/16 for the round-off compensation), `ψ_i = x_{n+1} − x_{n+1−i}`,
//! `α_i`, `β_i`, `σ_i`, and the integration coefficients `g_i`. Small arrays are indexed
//! from 1 as in the book (index 0 unused). The error tolerance `eps` of the book is 1
//! here: the weights `w_i = rtol·|y_i| + atol_i` already carry the tolerances.

// The loops keep the book's (1-based) index notation.
#![allow(clippy::needless_range_loop)]

use super::{
    Checked, Driver, IntegrationError, OdeSystem, Options, Segment, Stats, Stepper, eval, h_min,
};

/// Largest order `k` of the formulas.
const KMAX: usize = 12;
/// `2u` with `u` the unit round-off as used by `STEP` (`2·ε`).
const TWOU: f64 = 2.0 * f64::EPSILON;
/// `4u`.
const FOURU: f64 = 4.0 * f64::EPSILON;
/// Step reduction after a non-finite right-hand side.
const NONFINITE_FACTOR: f64 = 0.5;

/// `|γ*_i|`, `i = 1..=13`: error constants of the Adams–Moulton formulas (the `gstr` table
/// of `STEP`, here exact), from `Σ_{j=0}^{m} γ*_j / (m+1−j) = 0`, `γ*_0 = 1`.
fn gstr_table() -> [f64; KMAX + 2] {
    let mut gs = [0.0f64; KMAX + 2];
    gs[0] = 1.0;
    for m in 1..=KMAX + 1 {
        let s: f64 = (0..m).map(|j| gs[j] / (m + 1 - j) as f64).sum();
        gs[m] = -s;
    }
    let mut out = [0.0; KMAX + 2];
    for i in 1..=KMAX + 1 {
        out[i] = gs[i].abs();
    }
    out
}

/// How the step in progress failed.
enum Failure {
    /// Error test failed (estimate `erk` of the order-k error for the optimal step).
    Error { erk: f64 },
    /// A right-hand side value was not finite.
    NonFinite,
}

/// The one-step core.
#[derive(Clone, Debug)]
struct Abm {
    opts: Checked,
    gstr: [f64; KMAX + 2],
    x: f64,
    y: Vec<f64>,
    /// Derivative at `x` (after a step: at the corrected solution).
    yp: Vec<f64>,
    /// Predicted solution.
    p: Vec<f64>,
    /// Error weights for the current step.
    wt: Vec<f64>,
    /// Solution at the start of the step (to undo a correction).
    ysave: Vec<f64>,
    /// New round-off compensation term (column 15) before it is committed.
    comp: Vec<f64>,
    /// `φ`: 16 columns of length `n`, column `j` (1-based) at `(j−1)·n`.
    phi: Vec<f64>,
    psi: [f64; KMAX + 2],
    alpha: [f64; KMAX + 2],
    beta: [f64; KMAX + 2],
    sig: [f64; KMAX + 2],
    v: [f64; KMAX + 2],
    w: [f64; KMAX + 2],
    g: [f64; KMAX + 2],
    h: f64,
    hold: f64,
    xold: f64,
    k: usize,
    kold: usize,
    ns: usize,
    phase1: bool,
    nornd: bool,
    has_step: bool,
}

impl Abm {
    fn new(opts: Checked) -> Self {
        let n = opts.dim;
        Self {
            opts,
            gstr: gstr_table(),
            x: 0.0,
            y: vec![0.0; n],
            yp: vec![0.0; n],
            p: vec![0.0; n],
            wt: vec![0.0; n],
            ysave: vec![0.0; n],
            comp: vec![0.0; n],
            phi: vec![0.0; 16 * n],
            psi: [0.0; KMAX + 2],
            alpha: [0.0; KMAX + 2],
            beta: [0.0; KMAX + 2],
            sig: [0.0; KMAX + 2],
            v: [0.0; KMAX + 2],
            w: [0.0; KMAX + 2],
            g: [0.0; KMAX + 2],
            h: 0.0,
            hold: 0.0,
            xold: 0.0,
            k: 1,
            kold: 0,
            ns: 0,
            phase1: true,
            nornd: true,
            has_step: false,
        }
    }

    fn n(&self) -> usize {
        self.opts.dim
    }

    /// Range of column `j` (1-based) of `phi`.
    fn col(&self, j: usize) -> std::ops::Range<usize> {
        let n = self.n();
        (j - 1) * n..j * n
    }

    /// `phi[:, dst] = a·phi[:, dst] + b·phi[:, src]` (columns 1-based).
    fn col_axpby(&mut self, dst: usize, a: f64, src: usize, b: f64) {
        let n = self.n();
        for l in 0..n {
            let s = self.phi[(src - 1) * n + l];
            let d = &mut self.phi[(dst - 1) * n + l];
            *d = a * *d + b * s;
        }
    }

    /// Sets the weights from the current solution and returns the round-off level
    /// `2u·‖y/w‖` of `STEP`'s block 0.
    fn weights_and_round(&mut self) -> f64 {
        let rtol = self.opts.rtol;
        let mut s = 0.0;
        for ((w, y), a) in self.wt.iter_mut().zip(&self.y).zip(&self.opts.atol) {
            *w = (rtol * y.abs() + a).max(f64::MIN_POSITIVE);
            let r = y / *w;
            s += r * r;
        }
        TWOU * s.sqrt()
    }

    /// Block 3 (first part): undo the prediction — restore `x`, `φ` and `ψ`.
    fn restore(&mut self) {
        let k = self.k;
        self.x = self.xold;
        for i in 1..=k {
            let temp1 = 1.0 / self.beta[i];
            self.col_axpby(i, temp1, i + 1, -temp1);
        }
        for i in 2..=k {
            self.psi[i - 1] = self.psi[i] - self.h;
        }
    }

    /// Block 1: coefficients of the formulas for the step `h` at order `k`.
    fn coefficients(&mut self) {
        let k = self.k;
        let kp1 = k + 1;
        let kp2 = k + 2;
        let h = self.h;
        // ns is the number of steps taken with size h, including the current one; when
        // k < ns no coefficient changes.
        if h != self.hold {
            self.ns = 0;
        }
        if self.ns <= self.kold {
            self.ns += 1;
        }
        let ns = self.ns;
        let nsp1 = ns + 1;
        if k < ns {
            return;
        }
        // Those α, β, ψ, σ that change.
        self.beta[ns] = 1.0;
        self.alpha[ns] = 1.0 / ns as f64;
        let mut temp1 = h * ns as f64;
        self.sig[nsp1] = 1.0;
        for i in nsp1..=k {
            let temp2 = self.psi[i - 1];
            self.psi[i - 1] = temp1;
            self.beta[i] = self.beta[i - 1] * self.psi[i - 1] / temp2;
            temp1 = temp2 + h;
            self.alpha[i] = h / temp1;
            self.sig[i + 1] = i as f64 * self.alpha[i] * self.sig[i];
        }
        self.psi[k] = temp1;
        // The g_i, computed through the work vectors v (kept between steps) and w.
        if ns <= 1 {
            for iq in 1..=k {
                self.v[iq] = 1.0 / (iq * (iq + 1)) as f64;
                self.w[iq] = self.v[iq];
            }
        } else {
            if k > self.kold {
                // Order raised: update the diagonal part of v.
                self.v[k] = 1.0 / (k * kp1) as f64;
                for j in 1..=ns.saturating_sub(2) {
                    let i = k - j;
                    self.v[i] -= self.alpha[j + 1] * self.v[i + 1];
                }
            }
            let limit1 = kp1 - ns;
            let temp5 = self.alpha[ns];
            for iq in 1..=limit1 {
                self.v[iq] -= temp5 * self.v[iq + 1];
                self.w[iq] = self.v[iq];
            }
            self.g[nsp1] = self.w[1];
        }
        for i in ns + 2..=kp1 {
            let limit2 = kp2 - i;
            let temp6 = self.alpha[i - 1];
            for iq in 1..=limit2 {
                self.w[iq] -= temp6 * self.w[iq + 1];
            }
            self.g[i] = self.w[1];
        }
    }

    /// Block 2, first part: φ → φ*, prediction `p` and predicted differences.
    fn predict(&mut self) {
        let n = self.n();
        let k = self.k;
        let kp1 = k + 1;
        let h = self.h;
        for i in self.ns + 1..=k {
            let b = self.beta[i];
            let c = self.col(i);
            self.phi[c].iter_mut().for_each(|v| *v *= b);
        }
        let (ckp1, ckp2) = (self.col(kp1), self.col(k + 2));
        self.phi.copy_within(ckp1.clone(), ckp2.start);
        self.phi[ckp1].fill(0.0);
        self.p.fill(0.0);
        for j in 1..=k {
            let i = kp1 - j;
            let temp2 = self.g[i];
            for l in 0..n {
                let pi = self.phi[(i - 1) * n + l];
                self.p[l] += temp2 * pi;
                self.phi[(i - 1) * n + l] = pi + self.phi[i * n + l];
            }
        }
        if self.nornd {
            for l in 0..n {
                self.p[l] = self.y[l] + h * self.p[l];
            }
        } else {
            for l in 0..n {
                let tau = h * self.p[l] - self.phi[14 * n + l];
                self.p[l] = self.y[l] + tau;
                self.phi[15 * n + l] = (self.p[l] - self.y[l]) - tau;
            }
        }
    }

    /// `INTRP`: the interpolating polynomial of the last step at `xout`.
    ///
    /// The loops run over slices of fixed length (no bounds checks inside them) and `1/i`
    /// comes from a table; the operations and their order are those of Shampine and
    /// Gordon's `INTRP`, so the values are unchanged bit for bit.
    fn intrp(&self, xout: f64, out: &mut [f64]) {
        let n = self.n();
        let hi = xout - self.x;
        let ki = self.kold + 1;
        let mut g = [0.0f64; KMAX + 3];
        let mut w = [0.0f64; KMAX + 3];
        g[1] = 1.0;
        w[1..=ki].copy_from_slice(&RECIPROCALS[1..=ki]);
        let mut term = 0.0;
        for j in 2..=ki {
            let psijm1 = self.psi[j - 1];
            let gamma = (hi + term) / psijm1;
            let eta = hi / psijm1;
            // w[i] = γ w[i] − η w[i+1] for i = 1..=ki+1−j (w[i+1] read before it changes)
            let wj = &mut w[1..ki + 3 - j];
            for i in 0..wj.len() - 1 {
                wj[i] = gamma * wj[i] - eta * wj[i + 1];
            }
            g[j] = w[1];
            term = psijm1;
        }
        let out = &mut out[..n];
        let phi = &self.phi[..ki * n];
        out.fill(0.0);
        for (gi, col) in g[1..=ki].iter().zip(phi.chunks_exact(n.max(1))).rev() {
            for (o, p) in out.iter_mut().zip(col) {
                *o += gi * p;
            }
        }
        for (o, y) in out.iter_mut().zip(&self.y[..n]) {
            *o = y + hi * *o;
        }
    }
}

/// `1/i` for `i = 1..=KMAX+1` (index 0 unused), as `INTRP` divides them.
const RECIPROCALS: [f64; KMAX + 3] = {
    let mut r = [0.0f64; KMAX + 3];
    let mut i = 1;
    while i < KMAX + 3 {
        r[i] = 1.0 / i as f64;
        i += 1;
    }
    r
};

impl Stepper for Abm {
    fn t(&self) -> f64 {
        self.x
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn set_state(&mut self, t: f64, y: &[f64]) {
        self.x = t;
        self.xold = t;
        self.y.copy_from_slice(y);
        self.has_step = false;
    }

    /// `STEP`'s block 0 with `start = true`: first derivative, φ, first step size, order 1.
    fn start<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError> {
        let n = self.n();
        let x = self.x;
        let round = self.weights_and_round();
        if 0.5 < round {
            return Err(IntegrationError::ToleranceTooSmall {
                t: x,
                factor: 2.0 * round * (1.0 + FOURU),
            });
        }
        if !eval(sys, seg.eval_time(x), &self.y, &mut self.yp, stats)? {
            return Err(IntegrationError::NonFinite { t: x, retries: 0 });
        }
        let mut sum = 0.0;
        for l in 0..n {
            self.phi[l] = self.yp[l];
            self.phi[n + l] = 0.0;
            let r = self.yp[l] / self.wt[l];
            sum += r * r;
        }
        let sum = sum.sqrt();
        let remaining = seg.hi - x;
        let h = match self.opts.h_init {
            Some(h) => h,
            None => {
                // DE starts with the distance to the stop; STEP reduces it.
                let h = remaining;
                if 1.0 < 16.0 * sum * h * h {
                    0.25 * (1.0 / sum).sqrt()
                } else {
                    h
                }
            }
        };
        let h = self.opts.fixed_step.map_or(h, |hf| h.min(hf));
        self.h = h.min(self.opts.h_max).max(h_min(x));
        self.hold = 0.0;
        self.k = 1;
        self.kold = 0;
        self.ns = 0;
        self.phase1 = true;
        self.nornd = true;
        if 0.5 <= 100.0 * round {
            self.nornd = false;
            self.phi[14 * n..15 * n].fill(0.0);
        }
        self.has_step = false;
        Ok(())
    }

    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        stats: &mut Stats,
    ) -> Result<(), IntegrationError> {
        let n = self.n();
        let x0 = self.x;
        let remaining = seg.hi - x0;
        if remaining <= h_min(x0) {
            // DE's extrapolation when the stop is within round-off: Euler step with the
            // derivative at x, the history is left as it is.
            for l in 0..n {
                self.y[l] += remaining * self.yp[l];
            }
            self.x = seg.hi;
            return Ok(());
        }
        // DE: limit the step size and set the weights; then STEP's block 0.
        self.h = self.h.min(self.opts.h_max).min(remaining).max(h_min(x0));
        let round = self.weights_and_round();
        let p5eps = 0.5;
        if p5eps < round {
            return Err(IntegrationError::ToleranceTooSmall {
                t: x0,
                factor: 2.0 * round * (1.0 + FOURU),
            });
        }
        self.g[1] = 1.0;
        self.g[2] = 0.5;
        self.sig[1] = 1.0;
        let mut ifail = 0u32;
        let mut nonfinite = 0u32;
        let max_order = self.opts.max_order;
        loop {
            // Block 1.
            self.coefficients();
            let k = self.k;
            let km1 = k - 1;
            let kp1 = k + 1;
            // Block 2: predict, evaluate, estimate the errors at orders k, k−1, k−2.
            self.predict();
            self.xold = self.x;
            let land = self.h >= seg.hi - self.xold;
            self.x = if land { seg.hi } else { self.xold + self.h };
            let absh = self.h.abs();
            let mut knew = k;
            let failure;
            if !eval(sys, seg.eval_time(self.x), &self.p, &mut self.yp, stats)? {
                failure = Failure::NonFinite;
            } else {
                let (mut erkm2, mut erkm1, mut erk) = (0.0f64, 0.0f64, 0.0f64);
                for l in 0..n {
                    let temp3 = 1.0 / self.wt[l];
                    let temp4 = self.yp[l] - self.phi[l];
                    if k >= 3 {
                        let e = (self.phi[(km1 - 1) * n + l] + temp4) * temp3;
                        erkm2 += e * e;
                    }
                    if k >= 2 {
                        let e = (self.phi[(k - 1) * n + l] + temp4) * temp3;
                        erkm1 += e * e;
                    }
                    let e = temp4 * temp3;
                    erk += e * e;
                }
                if k >= 3 {
                    erkm2 = absh * self.sig[km1] * self.gstr[k - 2] * erkm2.sqrt();
                }
                if k >= 2 {
                    erkm1 = absh * self.sig[k] * self.gstr[km1] * erkm1.sqrt();
                }
                let temp5 = absh * erk.sqrt();
                let err = temp5 * (self.g[k] - self.g[kp1]);
                erk = temp5 * self.sig[kp1] * self.gstr[k];
                // Lower the order?
                let fixed = self.opts.fixed_step.is_some();
                if fixed {
                    // No error control: keep the order, accept the step.
                } else if k >= 3 {
                    if erkm1.max(erkm2) <= erk {
                        knew = km1;
                    }
                } else if k == 2 && erkm1 <= 0.5 * erk {
                    knew = km1;
                }
                if fixed || err <= 1.0 {
                    // Block 4: correct, evaluate, update the differences.
                    std::mem::swap(&mut self.y, &mut self.ysave);
                    let temp1 = self.h * self.g[kp1];
                    if self.nornd {
                        for l in 0..n {
                            self.y[l] = self.p[l] + temp1 * (self.yp[l] - self.phi[l]);
                        }
                    } else {
                        for l in 0..n {
                            let rho = temp1 * (self.yp[l] - self.phi[l]) - self.phi[15 * n + l];
                            self.y[l] = self.p[l] + rho;
                            self.comp[l] = (self.y[l] - self.p[l]) - rho;
                        }
                    }
                    if eval(sys, seg.eval_time(self.x), &self.y, &mut self.yp, stats)? {
                        if !self.nornd {
                            self.phi[14 * n..15 * n].copy_from_slice(&self.comp);
                        }
                        self.kold = k;
                        self.hold = self.h;
                        self.finish_step(k, knew, erk, erkm1, absh, max_order);
                        self.has_step = true;
                        stats.steps += 1;
                        stats.order = self.kold;
                        stats.last_step = self.hold;
                        return Ok(());
                    }
                    // Non-finite derivative at the corrected solution: undo the step.
                    std::mem::swap(&mut self.y, &mut self.ysave);
                    failure = Failure::NonFinite;
                } else {
                    failure = Failure::Error { erk };
                }
            }
            // Block 3: the step is unsuccessful.
            self.phase1 = false;
            self.restore();
            if self.opts.fixed_step.is_some() {
                return Err(IntegrationError::NonFinite {
                    t: self.x,
                    retries: 0,
                });
            }
            stats.rejected += 1;
            ifail += 1;
            let mut temp2 = 0.5;
            match failure {
                Failure::Error { erk } => {
                    // On the third failure set the order to one; thereafter use the
                    // optimal step size.
                    if ifail > 3 && p5eps < 0.25 * erk {
                        temp2 = (p5eps / erk).sqrt();
                    }
                }
                Failure::NonFinite => {
                    stats.nonfinite_retries += 1;
                    if nonfinite >= self.opts.max_nonfinite_retries {
                        return Err(IntegrationError::NonFinite {
                            t: self.x,
                            retries: nonfinite,
                        });
                    }
                    nonfinite += 1;
                    temp2 = NONFINITE_FACTOR;
                }
            }
            if ifail >= 3 {
                knew = 1;
            }
            self.h *= temp2;
            self.k = knew;
            if self.h.abs() < h_min(self.x) {
                return Err(match failure {
                    Failure::NonFinite => IntegrationError::NonFinite {
                        t: self.x,
                        retries: nonfinite,
                    },
                    Failure::Error { .. } => IntegrationError::StepSizeUnderflow {
                        t: self.x,
                        h: self.h,
                    },
                });
            }
        }
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        if !self.has_step || t == self.x {
            out.copy_from_slice(&self.y);
        } else {
            self.intrp(t, out);
        }
    }
}

impl Abm {
    /// Block 4 after the evaluation at the corrected solution: update the differences,
    /// choose the order and the step size for the next step.
    fn finish_step(
        &mut self,
        k: usize,
        knew: usize,
        erk: f64,
        erkm1: f64,
        absh: f64,
        max_order: usize,
    ) {
        let n = self.n();
        let km1 = k - 1;
        let kp1 = k + 1;
        let kp2 = k + 2;
        for l in 0..n {
            let d = self.yp[l] - self.phi[l];
            self.phi[k * n + l] = d;
            self.phi[(kp2 - 1) * n + l] = d - self.phi[(kp2 - 1) * n + l];
        }
        for i in 1..=k {
            self.col_axpby(i, 1.0, kp1, 1.0);
        }
        // Estimate the error at order k+1 unless in the first phase (always raise the
        // order), already decided to lower it, or the step size was not constant (the
        // estimate would be unreliable).
        if knew == km1 || k == max_order {
            self.phase1 = false;
        }
        let mut erk = erk;
        enum Change {
            Raise,
            Lower,
            Keep,
        }
        let mut erkp1 = 0.0;
        if let Some(hf) = self.opts.fixed_step {
            // Start phase of the fixed-step mode: raise the order up to `max_order` and
            // double the step up to `hf`, then keep both.
            if k < max_order {
                self.k = kp1;
            }
            self.h = (self.h + self.h).min(hf);
            return;
        }
        let change = if self.phase1 {
            Change::Raise
        } else if knew == km1 {
            Change::Lower
        } else if kp1 > self.ns {
            Change::Keep
        } else {
            let mut s = 0.0;
            for l in 0..n {
                let r = self.phi[(kp2 - 1) * n + l] / self.wt[l];
                s += r * r;
            }
            erkp1 = absh * self.gstr[kp1] * s.sqrt();
            if k == 1 {
                if erkp1 >= 0.5 * erk || k == max_order {
                    Change::Keep
                } else {
                    Change::Raise
                }
            } else if erkm1 <= erk.min(erkp1) {
                Change::Lower
            } else if erkp1 >= erk || k == max_order {
                Change::Keep
            } else {
                // Here erkp1 < erk < max(erkm1, erkm2), else the order would have been
                // lowered in block 2: raise it.
                Change::Raise
            }
        };
        match change {
            Change::Raise => {
                self.k = kp1;
                erk = erkp1;
            }
            Change::Lower => {
                self.k = km1;
                erk = erkm1;
            }
            Change::Keep => {}
        }
        // With the new order determine the step size for the next step.
        let h = self.h;
        let p5eps = 0.5;
        let mut hnew = h + h;
        if !self.phase1 && p5eps < erk * (2.0f64).powi(self.k as i32 + 1) {
            hnew = h;
            if p5eps < erk {
                let r = (p5eps / erk).powf(1.0 / (self.k + 1) as f64);
                hnew = absh * 0.5f64.max(0.9f64.min(r));
                hnew = hnew.max(h_min(self.x));
            }
        }
        self.h = hnew;
    }
}

/// Adams–Bashforth–Moulton integrator of Shampine & Gordon (see the
/// [module documentation](super)).
///
/// ```
/// use std::ops::ControlFlow;
/// use hfmc_sim::integrators::{Adams, Options, system};
///
/// let mut sys = system(1, |_t, y, dy| {
///     dy[0] = -y[0];
///     Ok(())
/// });
/// let mut abm = Adams::new(1, Options::new(1e-10, 1e-12)).unwrap();
/// let mut last = f64::NAN;
/// let report = abm
///     .solve(&mut sys, 0.0, &[1.0], &[2.0], &[], |_t, y, _stats| {
///         last = y[0];
///         ControlFlow::Continue(())
///     })
///     .unwrap();
/// assert!((last - (-2.0f64).exp()).abs() < 1e-9);
/// assert!(report.stats.order >= 1);
/// ```
#[derive(Clone, Debug)]
pub struct Adams {
    st: Abm,
    drv: Driver,
}

impl Adams {
    /// Checks the options and allocates every buffer for a system of dimension `dim`.
    ///
    /// With `fixed_step = Some(h)` the error control is off: the start phase still begins
    /// at order 1 with the first step (`h_init` or the automatic one, at most `h`) and
    /// raises the order by one and doubles the step at every step, until `max_order` and
    /// `h` are reached; then both stay fixed.
    pub fn new(dim: usize, options: Options) -> Result<Self, IntegrationError> {
        let opts = options.check(dim)?;
        Ok(Self {
            st: Abm::new(opts.clone()),
            drv: Driver::new(opts),
        })
    }
}

impl_integrator!(Adams);
