//! Time laws `s(τ)`, `τ ∈ [0, 1]`, from rest to rest.

/// The quintic `s = 10τ³ − 15τ⁴ + 6τ⁵`: `s(0) = 0`, `s(1) = 1`, `ṡ` and `s̈` vanish at both
/// ends (a rest at each waypoint), peak `ds/dτ = 15/8` at `τ = ½`. Returns `(s, ds/dτ, d²s/dτ²)`.
#[inline]
pub fn quintic(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let t2 = t * t;
    (
        t2 * t * (10.0 + t * (-15.0 + 6.0 * t)),
        30.0 * t2 * (1.0 - t) * (1.0 - t),
        60.0 * t * (1.0 - t) * (1.0 - 2.0 * t),
    )
}

/// Peak of `ds/dτ` of [`quintic`].
pub const QUINTIC_PEAK_RATE: f64 = 15.0 / 8.0;

/// The time law of [`super::waypoints()`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TimeLaw {
    /// [`quintic`] on every segment (the default).
    #[default]
    Quintic,
}

impl TimeLaw {
    /// From its name (`"quintic"`).
    pub fn from_name(s: &str) -> crate::error::Result<Self> {
        match s {
            "quintic" => Ok(Self::Quintic),
            _ => Err(hfmc_core::Error::InvalidParameter {
                what: "time_law".into(),
                reason: format!("'{s}' is not one of quintic"),
            }
            .into()),
        }
    }

    /// Its name.
    pub fn name(&self) -> &'static str {
        "quintic"
    }

    /// `(s, ds/dτ, d²s/dτ²)` at `τ`.
    pub fn eval(&self, tau: f64) -> (f64, f64, f64) {
        quintic(tau)
    }

    /// Peak of `ds/dτ`.
    pub fn peak_rate(&self) -> f64 {
        QUINTIC_PEAK_RATE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_derivatives_match_differences() {
        let h = 1e-6;
        for k in 1..20 {
            let t = k as f64 / 20.0;
            let (s, ds, dds) = quintic(t);
            let (sp, dsp, _) = quintic(t + h);
            let (sm, dsm, _) = quintic(t - h);
            assert!(((sp - sm) / (2.0 * h) - ds).abs() < 1e-8);
            assert!(((dsp - dsm) / (2.0 * h) - dds).abs() < 1e-7);
            assert!(ds <= QUINTIC_PEAK_RATE + 1e-15 && (0.0..=1.0).contains(&s));
        }
        assert_eq!(quintic(0.0), (0.0, 0.0, 0.0));
        assert_eq!(quintic(1.0).0, 1.0);
        assert!((quintic(0.5).1 - QUINTIC_PEAK_RATE).abs() < 1e-15);
    }
}
