//! A six-axis force/torque sensor at the tool frame: what it reports for a true contact
//! wrench `D = (ρ, l)` (N, N·m, tool frame, as `ConstrainedRobot::contact_wrench`).
//!
//! At each reading `k` (time `t_k`):
//!
//! 1. the raw signal `r_k = D_k + b + σ ∘ n_k`, with a constant bias `b` (6) and white
//!    Gaussian noise of standard deviation `σ_i` per component (`n_k` independent standard
//!    normal draws, Box–Muller on [`rand`]'s uniform numbers from a [`StdRng`] seeded with
//!    [`FtSensorOptions::seed`]: the same seed gives the same sequence);
//! 2. optionally a first-order low-pass `τ ẏ + y = r` with `τ = 1 / (2π f_c)`, discretised
//!    exactly for the time since the previous reading with the raw signal held over it
//!    (zero-order hold of the new sample, i.e. `r_k` acts on `(t_{k−1}, t_k]`):
//!    `y_k = y_{k−1} + (1 − e^{−(t_k − t_{k−1})/τ}) (r_k − y_{k−1})`. At a fixed sample
//!    period `h` the factor is the constant `1 − e^{−h/τ}`; a unit step in `D` right after
//!    a reading is then seen as `1 − e^{−(t_k − t_0)/τ}` at the readings, exactly. The
//!    filter starts settled on the first reading (`y_0 = r_0`), as a sensor that was on
//!    before the run. The noise is filtered with the signal (the filter is the sensor's).
//!
//! Readings must come in non-decreasing time (a sampled controller's instants); an earlier
//! time is refused. [`FtSensor::reset`] starts over (same seed, same sequence).

use nalgebra::Vector6;
use rand::{Rng, SeedableRng, rngs::StdRng};

use crate::error::Result;
use hfmc_core::Error as CoreError;

/// How an [`FtSensor`] distorts the true wrench. The default is a perfect sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct FtSensorOptions {
    /// Constant bias `b` (N for `ρ`, N·m for `l`).
    pub bias: Vector6<f64>,
    /// Standard deviation `σ` of the Gaussian noise per component (≥ 0; N, N·m).
    pub noise_std: Vector6<f64>,
    /// Cutoff `f_c` of the first-order low-pass (Hz, > 0), or `None` for no filter.
    pub cutoff_hz: Option<f64>,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for FtSensorOptions {
    fn default() -> Self {
        Self {
            bias: Vector6::zeros(),
            noise_std: Vector6::zeros(),
            cutoff_hz: None,
            seed: 0,
        }
    }
}

impl FtSensorOptions {
    /// The same noise `force_std` (N) on the three force components and `moment_std`
    /// (N·m) on the three moment components, no bias, no filter, seed 0.
    pub fn noise(force_std: f64, moment_std: f64) -> Self {
        Self {
            noise_std: Vector6::new(
                force_std, force_std, force_std, moment_std, moment_std, moment_std,
            ),
            ..Self::default()
        }
    }
}

/// A force/torque sensor (see the module docs). [`measure`](Self::measure) allocates
/// nothing.
#[derive(Clone, Debug)]
pub struct FtSensor {
    options: FtSensorOptions,
    tau: Option<f64>,
    rng: StdRng,
    spare: Option<f64>,
    state: Vector6<f64>,
    last_t: Option<f64>,
}

impl FtSensor {
    /// A sensor with these options.
    ///
    /// # Errors
    /// [`hfmc_core::Error::InvalidParameter`] (wrapped in [`crate::Error::Core`]) for a
    /// non-finite bias, a negative or non-finite noise, or a cutoff that is not finite and
    /// `> 0`.
    pub fn new(options: FtSensorOptions) -> Result<Self> {
        let bad = |what: &str, reason: String| CoreError::InvalidParameter {
            what: format!("F/T sensor {what}"),
            reason,
        };
        if let Some(i) = options.bias.iter().position(|v| !v.is_finite()) {
            return Err(bad("bias", format!("entry {i} is {}", options.bias[i])).into());
        }
        if let Some(i) = options
            .noise_std
            .iter()
            .position(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(bad(
                "noise_std",
                format!(
                    "entry {i} is {}, needs finite and ≥ 0",
                    options.noise_std[i]
                ),
            )
            .into());
        }
        let tau = match options.cutoff_hz {
            None => None,
            Some(f) if f.is_finite() && f > 0.0 => Some(1.0 / (2.0 * std::f64::consts::PI * f)),
            Some(f) => {
                return Err(bad("cutoff_hz", format!("is {f}, needs finite and > 0 Hz")).into());
            }
        };
        Ok(Self {
            rng: StdRng::seed_from_u64(options.seed),
            options,
            tau,
            spare: None,
            state: Vector6::zeros(),
            last_t: None,
        })
    }

    /// The options.
    pub fn options(&self) -> &FtSensorOptions {
        &self.options
    }

    /// The low-pass time constant `τ = 1/(2π f_c)` (s), if filtered.
    pub fn time_constant(&self) -> Option<f64> {
        self.tau
    }

    /// Back to the state after [`new`](Self::new): the noise sequence restarts from the
    /// seed and the filter forgets its state.
    pub fn reset(&mut self) {
        self.rng = StdRng::seed_from_u64(self.options.seed);
        self.spare = None;
        self.state = Vector6::zeros();
        self.last_t = None;
    }

    /// One standard normal draw (Box–Muller, both values used).
    fn standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // u1 in (0, 1] so that ln u1 is finite; u2 in [0, 1)
        let u1 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// What the sensor reports at time `t` for the true wrench `true_wrench`.
    ///
    /// # Errors
    /// [`hfmc_core::Error::NonFiniteInput`] for a non-finite `t` or wrench;
    /// [`hfmc_core::Error::InvalidParameter`] for a `t` before the previous reading's.
    pub fn measure(&mut self, t: f64, true_wrench: &Vector6<f64>) -> Result<Vector6<f64>> {
        if !t.is_finite() {
            return Err(CoreError::NonFiniteInput {
                what: "t",
                index: 0,
                value: t,
            }
            .into());
        }
        if let Some(i) = true_wrench.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::NonFiniteInput {
                what: "true_wrench",
                index: i,
                value: true_wrench[i],
            }
            .into());
        }
        match self.last_t {
            Some(t0) if t < t0 => {
                return Err(CoreError::InvalidParameter {
                    what: "F/T sensor reading time".into(),
                    reason: format!("t = {t} is before the previous reading at t = {t0}"),
                }
                .into());
            }
            _ => {}
        }
        let mut raw = true_wrench + self.options.bias;
        for i in 0..6 {
            let s = self.options.noise_std[i];
            if s > 0.0 {
                raw[i] += s * self.standard_normal();
            }
        }
        match (self.tau, self.last_t) {
            (Some(tau), Some(t0)) => {
                // exact: 1 − e^{−h/τ}, as −expm1(−h/τ) to keep its digits for h ≪ τ
                let alpha = -(-(t - t0) / tau).exp_m1();
                self.state += (raw - self.state) * alpha;
            }
            _ => self.state = raw,
        }
        self.last_t = Some(t);
        Ok(self.state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 100_000;

    fn noisy() -> FtSensorOptions {
        FtSensorOptions {
            bias: Vector6::new(0.3, -0.2, 1.0, 0.01, -0.02, 0.0),
            noise_std: Vector6::new(0.5, 0.5, 0.5, 0.02, 0.02, 0.0),
            cutoff_hz: None,
            seed: 42,
        }
    }

    #[test]
    fn noise_has_the_bias_as_mean_and_sigma_as_spread() {
        let opts = noisy();
        let mut s = FtSensor::new(opts.clone()).unwrap();
        let d = Vector6::new(1.0, 2.0, 20.0, 0.1, 0.2, 0.3);
        let mut x = vec![[0.0; 6]; N];
        for (k, xk) in x.iter_mut().enumerate() {
            let m = s.measure(1e-3 * k as f64, &d).unwrap();
            xk.copy_from_slice(m.as_slice());
        }
        let nf = N as f64;
        for i in 0..6 {
            let (mu, sigma) = (d[i] + opts.bias[i], opts.noise_std[i]);
            let mean = x.iter().map(|v| v[i]).sum::<f64>() / nf;
            let var = x.iter().map(|v| (v[i] - mean).powi(2)).sum::<f64>() / (nf - 1.0);
            if sigma == 0.0 {
                // no noise: the reading is D + b exactly, every time
                assert!(x.iter().all(|v| v[i] == mu));
                continue;
            }
            // the sample mean has standard error σ/√N, the sample standard deviation
            // ≈ σ/√(2N); 5 standard errors: a false failure has probability < 1e-6 (and the
            // seed is fixed, so the test is deterministic)
            assert!(
                (mean - mu).abs() < 5.0 * sigma / nf.sqrt(),
                "mean {mean} vs {mu}"
            );
            let sd = var.sqrt();
            assert!(
                (sd - sigma).abs() < 5.0 * sigma / (2.0 * nf).sqrt(),
                "σ {sd} vs {sigma}"
            );
            // Gaussian shape: P(|n| < 1σ) = 0.682689, standard error √(p(1−p)/N)
            let p = 0.682_689_492;
            let inside = x.iter().filter(|v| (v[i] - mu).abs() < sigma).count() as f64 / nf;
            assert!(
                (inside - p).abs() < 5.0 * (p * (1.0 - p) / nf).sqrt(),
                "{inside}"
            );
            // white: lag-1 correlation has standard error 1/√N
            let c1 = x
                .windows(2)
                .map(|w| (w[0][i] - mean) * (w[1][i] - mean))
                .sum::<f64>()
                / (nf - 1.0)
                / var;
            assert!(c1.abs() < 5.0 / nf.sqrt(), "lag-1 correlation {c1}");
        }
        // components are independent: correlation of ρ_x and ρ_y
        let c = x.iter().map(|v| (v[0] - 1.3) * (v[1] - 1.8)).sum::<f64>() / nf / 0.25;
        assert!(c.abs() < 5.0 / nf.sqrt(), "cross-correlation {c}");
    }

    #[test]
    fn same_seed_same_sequence() {
        let d = Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0);
        let run = |seed: u64| {
            let mut s = FtSensor::new(FtSensorOptions {
                seed,
                cutoff_hz: Some(50.0),
                ..noisy()
            })
            .unwrap();
            (0..100)
                .map(|k| s.measure(1e-3 * k as f64, &d).unwrap())
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
        // reset restarts the same sequence
        let mut s = FtSensor::new(noisy()).unwrap();
        let a: Vec<_> = (0..10).map(|k| s.measure(k as f64, &d).unwrap()).collect();
        s.reset();
        let b: Vec<_> = (0..10).map(|k| s.measure(k as f64, &d).unwrap()).collect();
        assert_eq!(a, b);
    }

    #[test]
    fn low_pass_step_response_is_exact_at_the_samples() {
        let fc = 20.0;
        let mut s = FtSensor::new(FtSensorOptions {
            cutoff_hz: Some(fc),
            ..FtSensorOptions::default()
        })
        .unwrap();
        let tau = s.time_constant().unwrap();
        assert_eq!(tau, 1.0 / (2.0 * std::f64::consts::PI * fc));
        let h = 1e-3;
        let step = Vector6::new(1.0, -2.0, 20.0, 0.5, 0.0, -0.1);
        assert_eq!(s.measure(0.0, &Vector6::zeros()).unwrap(), Vector6::zeros());
        for k in 1..=200 {
            let t = h * k as f64;
            let y = s.measure(t, &step).unwrap();
            let expected = step * (-(-t / tau).exp_m1());
            // round-off of k multiply-adds, relative to the step (k ≤ 200 ulps)
            assert!(
                (y - expected).amax() < 1e-13 * step.amax(),
                "t = {t}: {y} vs {expected}"
            );
        }
        // an irregular sampling gives the same exact response (the factor uses the real Δt)
        let mut s = FtSensor::new(FtSensorOptions {
            cutoff_hz: Some(fc),
            ..FtSensorOptions::default()
        })
        .unwrap();
        s.measure(0.0, &Vector6::zeros()).unwrap();
        let mut t = 0.0;
        for k in 1..100 {
            t += 1e-4 * (1 + k % 7) as f64;
            let y = s.measure(t, &step).unwrap();
            let expected = step * (-(-t / tau).exp_m1());
            assert!((y - expected).amax() < 1e-13 * step.amax());
        }
        // the filter cuts the noise: stationary variance of y = σ² α/(2 − α)
        let sigma = 0.5;
        let mut s = FtSensor::new(FtSensorOptions {
            cutoff_hz: Some(fc),
            ..FtSensorOptions::noise(sigma, 0.0)
        })
        .unwrap();
        let alpha = -(-h / tau).exp_m1();
        let ys: Vec<f64> = (0..N)
            .map(|k| s.measure(h * k as f64, &Vector6::zeros()).unwrap()[2])
            .collect();
        let var = ys.iter().map(|v| v * v).sum::<f64>() / N as f64;
        let expected = sigma * sigma * alpha / (2.0 - alpha);
        // the filtered samples are correlated over ≈ τ/h samples, so the variance estimate
        // has ≈ √(2 (2τ/h)/N) relative error (≈ 4 % here); allow 5 of it
        let rel = (2.0 * (2.0 * tau / h) / N as f64).sqrt();
        assert!(
            (var / expected - 1.0).abs() < 5.0 * rel,
            "{var} vs {expected}"
        );
        assert!(var < 0.1 * sigma * sigma);
    }

    #[test]
    fn bad_options_and_readings_are_typed_errors() {
        let bad = [
            FtSensorOptions {
                cutoff_hz: Some(0.0),
                ..FtSensorOptions::default()
            },
            FtSensorOptions {
                cutoff_hz: Some(f64::INFINITY),
                ..FtSensorOptions::default()
            },
            FtSensorOptions::noise(-0.1, 0.0),
            FtSensorOptions::noise(f64::NAN, 0.0),
            FtSensorOptions {
                bias: Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0),
                ..FtSensorOptions::default()
            },
        ];
        for o in bad {
            assert!(
                matches!(
                    FtSensor::new(o.clone()),
                    Err(crate::Error::Core(CoreError::InvalidParameter { .. }))
                ),
                "{o:?}"
            );
        }
        let mut s = FtSensor::new(FtSensorOptions::default()).unwrap();
        let d = Vector6::zeros();
        s.measure(1.0, &d).unwrap();
        assert!(s.measure(0.5, &d).is_err());
        assert!(s.measure(f64::NAN, &d).is_err());
        let mut bad = d;
        bad[5] = f64::INFINITY;
        assert!(matches!(
            s.measure(2.0, &bad),
            Err(crate::Error::Core(CoreError::NonFiniteInput {
                index: 5,
                ..
            }))
        ));
        // a perfect sensor reports the truth
        let w = Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
        assert_eq!(s.measure(3.0, &w).unwrap(), w);
    }
}
