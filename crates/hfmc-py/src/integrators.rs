//! `hfmc.solve_ivp`: hfmc's integrators (Dormand–Prince 5(4), Adams–Bashforth–Moulton) on a
//! Python right-hand side, with scipy's calling convention.

use std::ops::ControlFlow;

use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hfmc_sim::integrators::{
    Adams, Dopri5, IntegrationError, Integrator, OdeSystem, Options, RhsError, Rk23, Stats,
};

use crate::conversions::{check_finite, float_array, fmt_shape, vector_out};
use crate::errors::{Kind, input_error, new_err};

/// A Python callable `fun(t, y) -> dy/dt` as an [`OdeSystem`]; the first exception it
/// raises is kept and re-raised after the solve.
struct PyRhs<'py> {
    py: Python<'py>,
    fun: Bound<'py, PyAny>,
    n: usize,
    error: Option<PyErr>,
}

impl OdeSystem for PyRhs<'_> {
    fn dim(&self) -> usize {
        self.n
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        let result = (|| -> PyResult<()> {
            let out = self.fun.call1((t, vector_out(self.py, y)))?;
            let (shape, values) = float_array(&out, "fun(t, y)")?;
            if shape != [self.n] {
                return Err(input_error(format!(
                    "fun(t, y) returned shape {}, expected ({},)",
                    fmt_shape(&shape),
                    self.n
                )));
            }
            dydt.copy_from_slice(&values);
            Ok(())
        })();
        match result {
            Ok(()) => Ok(()),
            Err(e) => {
                let msg = e.to_string();
                self.error.get_or_insert(e);
                Err(RhsError::new(msg))
            }
        }
    }
}

fn solve_with<I: Integrator>(
    integrator: &mut I,
    sys: &mut PyRhs<'_>,
    t0: f64,
    y0: &[f64],
    t_eval: &[f64],
    discontinuities: &[f64],
    out: &mut (Vec<f64>, Vec<f64>),
) -> (Result<(), IntegrationError>, Stats) {
    let r = integrator.solve(sys, t0, y0, t_eval, discontinuities, |t, y, _| {
        out.0.push(t);
        out.1.extend_from_slice(y);
        ControlFlow::Continue(())
    });
    (r.map(|_| ()), *integrator.stats())
}

/// Integrates `dy/dt = fun(t, y)` from `t_span[0]` to `t_span[1]` with hfmc's
/// `"adams"` (variable-step, variable-order Adams–Bashforth–Moulton, as MATLAB's ode113)
/// `"rk45"` (Dormand–Prince 5(4) with dense output, as scipy's RK45) or `"rk23"`
/// (Bogacki–Shampine 3(2), as scipy's RK23). Returns a dict:
/// `t` (k,), `y` (n, k) — scipy's layout — and the counters `nfev`, `steps`, `rejected`,
/// `restarts`, `order`.
#[pyfunction]
#[pyo3(signature = (fun, t_span, y0, method="adams", rtol=1e-6, atol=1e-6, t_eval=None, discontinuities=None, max_steps=None))]
#[allow(clippy::too_many_arguments)]
pub fn solve_ivp<'py>(
    py: Python<'py>,
    fun: Bound<'py, PyAny>,
    t_span: (f64, f64),
    y0: &Bound<'py, PyAny>,
    method: &str,
    rtol: f64,
    atol: f64,
    t_eval: Option<&Bound<'py, PyAny>>,
    discontinuities: Option<&Bound<'py, PyAny>>,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    if !fun.is_callable() {
        return Err(input_error("fun must be callable as fun(t, y)"));
    }
    let (t0, t1) = t_span;
    check_finite("t_span", &[t0, t1])?;
    let (shape, y0) = float_array(y0, "y0")?;
    if shape.len() != 1 || y0.is_empty() {
        return Err(input_error(format!(
            "y0 has shape {}, expected (n,)",
            fmt_shape(&shape)
        )));
    }
    check_finite("y0", &y0)?;
    let list =
        |x: Option<&Bound<'py, PyAny>>, name: &str, default: Vec<f64>| -> PyResult<Vec<f64>> {
            match x {
                None => Ok(default),
                Some(x) => {
                    let (shape, v) = float_array(x, name)?;
                    if shape.len() != 1 {
                        return Err(input_error(format!(
                            "{name} has shape {}, expected (k,)",
                            fmt_shape(&shape)
                        )));
                    }
                    check_finite(name, &v)?;
                    Ok(v)
                }
            }
        };
    let t_eval = list(t_eval, "t_eval", vec![t0, t1])?;
    let discontinuities = list(discontinuities, "discontinuities", Vec::new())?;
    let mut opts = Options::new(rtol, atol);
    if let Some(m) = max_steps {
        opts = opts.with_max_steps(m);
    }
    let n = y0.len();
    let mut sys = PyRhs {
        py,
        fun,
        n,
        error: None,
    };
    let mut out = (Vec::new(), Vec::new());
    let solver_error = |e: IntegrationError| match e {
        IntegrationError::InvalidOptions { .. } | IntegrationError::DimensionMismatch { .. } => {
            input_error(e.to_string())
        }
        e => new_err(Kind::Solver, e.to_string()),
    };
    // the same solve with the method's type
    macro_rules! solve {
        ($method:ty) => {{
            let mut a = <$method>::new(n, opts).map_err(solver_error)?;
            let (outputs, events) = (&t_eval, &discontinuities);
            solve_with(&mut a, &mut sys, t0, &y0, outputs, events, &mut out)
        }};
    }
    let (result, stats) = match method {
        "adams" => solve!(Adams),
        "rk45" => solve!(Dopri5),
        "rk23" => solve!(Rk23),
        other => {
            return Err(input_error(format!(
                "method '{other}' is not one of adams | rk45 | rk23"
            )));
        }
    };
    if let Some(e) = sys.error.take() {
        return Err(e);
    }
    result.map_err(solver_error)?;
    let (out_t, out_y) = out;
    let k = out_t.len();
    // (k, n) row-major → scipy's (n, k)
    let y = PyArray2::from_vec2(
        py,
        &(0..n)
            .map(|i| (0..k).map(|j| out_y[j * n + i]).collect::<Vec<f64>>())
            .collect::<Vec<_>>(),
    )?;
    let d = PyDict::new(py);
    d.set_item("t", vector_out(py, &out_t))?;
    d.set_item("y", y)?;
    d.set_item("nfev", stats.rhs_evals)?;
    d.set_item("steps", stats.steps)?;
    d.set_item("rejected", stats.rejected)?;
    d.set_item("restarts", stats.restarts)?;
    d.set_item("order", stats.order)?;
    Ok(d)
}
