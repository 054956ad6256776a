//! Model error: a copy of a [`Model`] whose link masses, centres of mass and rotational
//! inertias differ from the original by given or random (seeded) relative amounts, for a
//! plant that disagrees with the controller's model.
//!
//! # What an amount means
//! For each moving body (with the fixed children merged into it, as the model holds it):
//! - **mass** `m ← m (1 + δ_m)`, `δ_m > −1`;
//! - **centre of mass**, each coordinate in the joint frame `c_k ← c_k (1 + δ_c)`: a relative
//!   change of the offset (a coordinate that is zero stays zero);
//! - **rotational inertia** about the centre of mass: the principal *second moments of the
//!   mass distribution* `Σ_j = ∫ x_j² dm = ½ (I_k + I_l − I_j)` along the principal axes are
//!   scaled, `Σ_j ← Σ_j (1 + δ_I,j)`, `δ_I > −1`, and the inertia rebuilt with the same
//!   principal axes as `I_j = Σ_k + Σ_l`.
//!
//! # Why every inertia stays physical
//! Every triple `Σ_j ≥ 0` is the second moment of some mass distribution, and its inertia
//! `I_j = Σ_k + Σ_l` is positive semidefinite and obeys the triangle inequality
//! (`I_j ≤ I_k + I_l ⟺ Σ_j ≥ 0`) by construction; scaling each `Σ_j` by a positive factor
//! keeps `Σ_j ≥ 0`. A uniform amount (the same `δ_I` on the three moments, as [`perturb`]
//! applies) scales the whole rotational inertia by exactly `1 + δ_I`. The result is checked
//! by the URDF loader's own [`check_inertia_with`] anyway (in the mode the original
//! passes: an inertia that already broke the triangle inequality, loaded with
//! [`InertiaCheck::Warn`], has a negative `Σ_j` and stays as it was written, scaled).
//!
//! Mass and rotational inertia are perturbed independently: a heavier link with the same
//! inertia is a different (but physical) body. Give the same amount to both to scale a body
//! uniformly.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rand::{Rng, SeedableRng, rngs::StdRng};

use crate::error::{Error, Result};
use crate::model::{InertiaCheck, Model, check_inertia_with};
use crate::spatial::Inertia;

/// Relative amounts for one body (or, for [`perturb_random`], the half-widths of the
/// uniform distributions they are drawn from): `0.2` is +20 %.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RelativeAmounts {
    /// `δ_m`: the mass becomes `m (1 + δ_m)`; must be `> −1`.
    pub mass: f64,
    /// `δ_c`: each centre-of-mass coordinate becomes `c_k (1 + δ_c)`; any finite value.
    pub com: f64,
    /// `δ_I`: each principal second moment becomes `Σ_j (1 + δ_I)`; must be `> −1`.
    pub inertia: f64,
}

impl RelativeAmounts {
    /// The same amount `mass` on the mass only.
    pub fn mass(mass: f64) -> Self {
        Self {
            mass,
            ..Self::default()
        }
    }

    fn check(&self, what: &str, is_amplitude: bool) -> Result<()> {
        for (field, v) in [
            ("mass", self.mass),
            ("com", self.com),
            ("inertia", self.inertia),
        ] {
            let bad = |reason: String| Error::InvalidParameter {
                what: format!("{what}.{field}"),
                reason,
            };
            if !v.is_finite() {
                return Err(bad(format!("is {v}, needs a finite relative amount")));
            }
            if is_amplitude {
                if v < 0.0 {
                    return Err(bad(format!("is {v}, a half-width must be ≥ 0")));
                }
                if field != "com" && v >= 1.0 {
                    return Err(bad(format!(
                        "is {v}: draws down to −{v} would reach −100 % (needs < 1)"
                    )));
                }
            } else if field != "com" && v <= -1.0 {
                return Err(bad(format!(
                    "is {v}, at or below −100 % (the {field} would vanish or turn negative)"
                )));
            }
        }
        Ok(())
    }
}

/// A copy of `model` with every body perturbed by the same `amounts` (see the module docs).
///
/// ```
/// use hfmc_core::perturb::{perturb, RelativeAmounts};
/// let arm = hfmc_core::robots::paper_arm();
/// let heavy = perturb(&arm, &RelativeAmounts::mass(0.2)).unwrap();
/// assert!((heavy.total_mass() - 1.2 * arm.total_mass()).abs() < 1e-12);
/// ```
///
/// # Errors
/// [`Error::InvalidParameter`] for a non-finite amount or a mass or inertia amount `≤ −1`;
/// the errors of [`check_inertia_with`] if a perturbed inertia fails the loader's check
/// (which the construction rules out up to round-off).
pub fn perturb(model: &Model, amounts: &RelativeAmounts) -> Result<Model> {
    amounts.check("amounts", false)?;
    perturb_with(model, |_| {
        (amounts.mass, [amounts.com; 3], [amounts.inertia; 3])
    })
}

/// A copy of `model` with body `i` perturbed by `amounts[i]` (one entry per joint, in the
/// model's joint order).
///
/// # Errors
/// As [`perturb`], and [`Error::InvalidParameter`] unless there is one entry per joint.
pub fn perturb_each(model: &Model, amounts: &[RelativeAmounts]) -> Result<Model> {
    if amounts.len() != model.dof() {
        return Err(Error::InvalidParameter {
            what: "amounts".into(),
            reason: format!(
                "has {} entries, the model has {} joints",
                amounts.len(),
                model.dof()
            ),
        });
    }
    for (i, a) in amounts.iter().enumerate() {
        a.check(&format!("amounts[{i}]"), false)?;
    }
    perturb_with(model, |i| {
        let a = amounts[i];
        (a.mass, [a.com; 3], [a.inertia; 3])
    })
}

/// A copy of `model` with random relative amounts, drawn independently and uniformly from
/// `[−a, a]` for each body's mass, each of its centre-of-mass coordinates and each of its
/// three principal second moments, with `a` the matching field of `amplitude`. The same
/// `seed` gives the same model (a [`StdRng`] seeded with it, drawn in joint order).
///
/// # Errors
/// [`Error::InvalidParameter`] for a non-finite or negative half-width, or a mass or
/// inertia half-width `≥ 1` (a draw could reach −100 %); as [`perturb`] otherwise.
pub fn perturb_random(model: &Model, amplitude: &RelativeAmounts, seed: u64) -> Result<Model> {
    amplitude.check("amplitude", true)?;
    perturb_random_each(model, &vec![*amplitude; model.dof()], seed)
}

/// As [`perturb_random`] with half-widths of their own for body `i`, `amplitudes[i]` (one
/// entry per joint, in the model's joint order): a body whose half-widths are all zero stays
/// as it is. Draws are made in joint order, and a zero half-width draws nothing, so with the
/// same half-widths everywhere this is [`perturb_random`] exactly; zeroing some bodies
/// changes the draws of the bodies after them.
///
/// # Errors
/// As [`perturb_random`], and [`Error::InvalidParameter`] unless there is one entry per
/// joint.
pub fn perturb_random_each(
    model: &Model,
    amplitudes: &[RelativeAmounts],
    seed: u64,
) -> Result<Model> {
    if amplitudes.len() != model.dof() {
        return Err(Error::InvalidParameter {
            what: "amplitudes".into(),
            reason: format!(
                "has {} entries, the model has {} joints",
                amplitudes.len(),
                model.dof()
            ),
        });
    }
    for (i, a) in amplitudes.iter().enumerate() {
        a.check(&format!("amplitudes[{i}]"), true)?;
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let mut draw = |a: f64| {
        if a > 0.0 {
            rng.random_range(-a..=a)
        } else {
            0.0
        }
    };
    let draws: Vec<(f64, [f64; 3], [f64; 3])> = amplitudes
        .iter()
        .map(|amplitude| {
            let m = draw(amplitude.mass);
            let c = [
                draw(amplitude.com),
                draw(amplitude.com),
                draw(amplitude.com),
            ];
            let i = [
                draw(amplitude.inertia),
                draw(amplitude.inertia),
                draw(amplitude.inertia),
            ];
            (m, c, i)
        })
        .collect();
    perturb_with(model, |i| draws[i])
}

fn perturb_with(
    model: &Model,
    amounts: impl Fn(usize) -> (f64, [f64; 3], [f64; 3]),
) -> Result<Model> {
    let mut out = model.clone();
    for (i, joint) in out.joints_mut().iter_mut().enumerate() {
        let (dm, dc, di) = amounts(i);
        let before = joint.inertia;
        // the mode the original passes: Strict unless it was accepted with a warning
        let mode = match check_inertia_with(&before, &joint.body_name, InertiaCheck::Strict) {
            Ok(_) => InertiaCheck::Strict,
            Err(_) => InertiaCheck::Warn,
        };
        let after = Inertia {
            mass: before.mass * (1.0 + dm),
            com: Vector3::new(
                before.com.x * (1.0 + dc[0]),
                before.com.y * (1.0 + dc[1]),
                before.com.z * (1.0 + dc[2]),
            ),
            inertia: scale_second_moments(&before.inertia, di),
        };
        check_inertia_with(&after, &joint.body_name, mode)?;
        joint.inertia = after;
    }
    Ok(out)
}

/// `I = R diag(I_j) Rᵀ` → `Σ_j = ½(I_k + I_l − I_j)`, `Σ_j ← Σ_j (1 + δ_j)`,
/// `I_j = Σ_k + Σ_l`, same `R`. A uniform `δ` is applied as an exact scaling.
fn scale_second_moments(inertia: &Matrix3<f64>, d: [f64; 3]) -> Matrix3<f64> {
    if d[0] == d[1] && d[1] == d[2] {
        return inertia * (1.0 + d[0]);
    }
    let eig = SymmetricEigen::new(*inertia);
    let p = eig.eigenvalues;
    let half_trace = 0.5 * (p[0] + p[1] + p[2]);
    let sigma = Vector3::from_fn(|j, _| (half_trace - p[j]) * (1.0 + d[j]));
    let moments = Vector3::new(
        sigma[1] + sigma[2],
        sigma[0] + sigma[2],
        sigma[0] + sigma[1],
    );
    let r = eig.eigenvectors;
    let m = r * Matrix3::from_diagonal(&moments) * r.transpose();
    // exact symmetry (the loader's check allows 1e-12 relative)
    (m + m.transpose()) * 0.5
}
