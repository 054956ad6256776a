//! `Robot.perturbed`: the Python arguments of [`hfmc_core::perturb`] (model error).

use hfmc_core::Model;
use hfmc_core::perturb::{RelativeAmounts, perturb_each, perturb_random_each};
use pyo3::prelude::*;

use crate::conversions::{check_finite, float_array, fmt_shape};
use crate::errors::{core_err, input_error};

/// One float for every body, or one per body (n values).
fn per_body(x: Option<&Bound<'_, PyAny>>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let Some(x) = x.filter(|x| !x.is_none()) else {
        return Ok(vec![0.0; n]);
    };
    let (shape, values) = float_array(x, name)?;
    check_finite(name, &values)?;
    match shape.as_slice() {
        [] => Ok(vec![values[0]; n]),
        [k] if *k == n => Ok(values),
        _ => Err(input_error(format!(
            "{name} must be a float or {n} values (one per body, joint order), got shape {}",
            fmt_shape(&shape)
        ))),
    }
}

/// The bodies `links` names (link or joint names), as a mask over the joints.
fn body_mask(model: &Model, links: Option<Vec<String>>) -> PyResult<Vec<bool>> {
    let joints = model.joints();
    let Some(links) = links else {
        return Ok(vec![true; joints.len()]);
    };
    let mut mask = vec![false; joints.len()];
    for name in &links {
        match joints
            .iter()
            .position(|j| &j.body_name == name || &j.name == name)
        {
            Some(i) => mask[i] = true,
            None => {
                let bodies: Vec<&str> = joints.iter().map(|j| j.body_name.as_str()).collect();
                return Err(input_error(format!(
                    "links: '{name}' is neither a moving body nor a joint of robot '{}' \
                     (its bodies: {})",
                    model.name(),
                    bodies.join(", ")
                )));
            }
        }
    }
    Ok(mask)
}

/// `model` perturbed as `Robot.perturbed` documents.
pub fn perturbed(
    model: &Model,
    mass: Option<&Bound<'_, PyAny>>,
    com: Option<&Bound<'_, PyAny>>,
    inertia: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
    links: Option<Vec<String>>,
) -> PyResult<Model> {
    let n = model.dof();
    let (m, c, i) = (
        per_body(mass, "mass", n)?,
        per_body(com, "com", n)?,
        per_body(inertia, "inertia", n)?,
    );
    let mask = body_mask(model, links)?;
    let amounts: Vec<RelativeAmounts> = (0..n)
        .map(|k| {
            if mask[k] {
                RelativeAmounts {
                    mass: m[k],
                    com: c[k],
                    inertia: i[k],
                }
            } else {
                RelativeAmounts::default()
            }
        })
        .collect();
    let out = match seed {
        None => perturb_each(model, &amounts),
        Some(seed) => perturb_random_each(model, &amounts, seed),
    };
    out.map_err(|e| match e {
        // a bad amount is the caller's input
        hfmc_core::Error::InvalidParameter { what, reason } => {
            input_error(format!("perturbed: {what} {reason}"))
        }
        other => core_err(other),
    })
}
