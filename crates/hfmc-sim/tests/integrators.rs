//! Tests of `hfmc_sim::integrators`: orders, exactness, Arenstorf orbit, dense output,
//! discontinuities, failures and option checking.

use std::ops::ControlFlow;

use hfmc_sim::integrators::{
    Adams, Dopri5, IntegrationError, Integrator, OdeSystem, Options, RhsError, Rk23, Stats, system,
};

/// Which method to build.
#[derive(Clone, Copy, Debug)]
enum Method {
    Dp,
    Abm,
    Bs,
}

const METHODS: [Method; 3] = [Method::Dp, Method::Abm, Method::Bs];

/// Runs either method: returns the final state and the statistics.
#[allow(clippy::too_many_arguments)]
fn run<S: OdeSystem>(
    method: Method,
    opts: Options,
    sys: &mut S,
    t0: f64,
    y0: &[f64],
    outputs: &[f64],
    discs: &[f64],
    mut cb: impl FnMut(f64, &[f64], &Stats),
) -> Result<(Vec<f64>, Stats), IntegrationError> {
    let n = y0.len();
    let mut last = vec![f64::NAN; n];
    let t_end = *outputs.last().unwrap();
    let mut f = |t: f64, y: &[f64], s: &Stats| {
        if t == t_end {
            last.copy_from_slice(y);
        }
        cb(t, y, s);
        ControlFlow::Continue(())
    };
    let report = match method {
        Method::Dp => Dopri5::new(n, opts)?.solve(sys, t0, y0, outputs, discs, &mut f)?,
        Method::Abm => Adams::new(n, opts)?.solve(sys, t0, y0, outputs, discs, &mut f)?,
        Method::Bs => Rk23::new(n, opts)?.solve(sys, t0, y0, outputs, discs, &mut f)?,
    };
    assert!(!report.interrupted);
    assert_eq!(report.t, t_end);
    Ok((last, report.stats))
}

fn tol(rtol: f64, atol: f64) -> Options {
    Options::new(rtol, atol)
}

/// `y' = cos(t)·y`, `y(0) = 1`: `y = exp(sin t)`.
fn exp_sin() -> impl OdeSystem {
    system(1, |t, y, dy| {
        dy[0] = t.cos() * y[0];
        Ok(())
    })
}

fn harmonic() -> impl OdeSystem {
    system(2, |_t, y, dy| {
        dy[0] = y[1];
        dy[1] = -y[0];
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------
// Arenstorf orbit.

// Period 17.0652165601579625588917206249 and y0[3] = -2.00158510637908252240537862224,
// rounded to f64.
const MU: f64 = 0.012277471;
const AREN_T: f64 = 17.065_216_560_157_96;
const AREN_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_4];

/// scipy 1.17.1 `solve_ivp` on the same problem and tolerances (rtol = atol), one period:
/// `(tol, RK45 nfev, LSODA nfev, LSODA ‖y(T) − y0‖₂)`.
const SCIPY: [(f64, u64, u64, f64); 2] = [(1e-6, 1004, 881, 4.54e-2), (1e-9, 3056, 1649, 6.36e-5)];

/// The same for scipy's `RK23`: `(tol, nfev, ‖y(T) − y0‖₂)`.
const SCIPY_RK23: [(f64, u64, f64); 2] = [(1e-6, 2477, 5.43e-2), (1e-9, 24701, 5.23e-5)];

fn arenstorf() -> impl OdeSystem {
    system(4, |_t, y, dy| {
        let mup = 1.0 - MU;
        let d1 = ((y[0] + MU).powi(2) + y[1] * y[1]).powf(1.5);
        let d2 = ((y[0] - mup).powi(2) + y[1] * y[1]).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mup * (y[0] + MU) / d1 - MU * (y[0] - mup) / d2;
        dy[3] = y[1] - 2.0 * y[2] - mup * y[1] / d1 - MU * y[1] / d2;
        Ok(())
    })
}

fn arenstorf_run(method: Method, tol: f64) -> (f64, Stats) {
    let (y, stats) = run(
        method,
        Options::new(tol, tol),
        &mut arenstorf(),
        0.0,
        &AREN_Y0,
        &[AREN_T],
        &[],
        |_, _, _| {},
    )
    .unwrap();
    let err = y
        .iter()
        .zip(&AREN_Y0)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    (err, stats)
}

#[test]
fn arenstorf_orbit_closes() {
    for m in METHODS {
        let (err, stats) = arenstorf_run(m, 1e-10);
        println!(
            "arenstorf {m:?} tol=1e-10: |y(T)-y0| = {err:.3e}, rhs evals = {}, steps = {}, rejected = {}",
            stats.rhs_evals, stats.steps, stats.rejected
        );
        assert!(err < 1e-5, "{m:?}: error {err:e}");
    }
}

#[test]
fn arenstorf_efficiency_vs_scipy() {
    for (tol, rk45, lsoda, lsoda_err) in SCIPY {
        let (dp_err, dp) = arenstorf_run(Method::Dp, tol);
        let (ab_err, ab) = arenstorf_run(Method::Abm, tol);
        println!(
            "arenstorf tol={tol:e}: Dopri5 {} evals (scipy RK45 {rk45}), error {dp_err:.3e}; \
             Adams {} evals (scipy LSODA {lsoda}), error {ab_err:.3e} (LSODA {lsoda_err:.3e}); \
             Adams steps {} rejected {}",
            dp.rhs_evals, ab.rhs_evals, ab.steps, ab.rejected
        );
        let rel = (dp.rhs_evals as f64 - rk45 as f64).abs() / rk45 as f64;
        assert!(
            rel <= 0.10,
            "Dopri5 uses {} evaluations, RK45 {rk45}",
            dp.rhs_evals
        );
        assert!(
            ab.rhs_evals <= lsoda,
            "Adams uses {} evaluations, LSODA {lsoda}",
            ab.rhs_evals
        );
        assert!(
            ab_err <= lsoda_err,
            "Adams error {ab_err:e}, LSODA {lsoda_err:e}"
        );
    }
}

/// Bogacki–Shampine is scipy's `RK23` step for step: the same evaluations (to the
/// round-off of the step-size decisions) and the same error.
#[test]
fn rk23_matches_scipy_rk23() {
    for (tol, nfev, err_ref) in SCIPY_RK23 {
        let (err, st) = arenstorf_run(Method::Bs, tol);
        println!(
            "arenstorf tol={tol:e}: Rk23 {} evals (scipy RK23 {nfev}), error {err:.3e} \
             (scipy {err_ref:.3e})",
            st.rhs_evals
        );
        let rel = (st.rhs_evals as f64 - nfev as f64).abs() / nfev as f64;
        assert!(
            rel <= 0.02,
            "Rk23 uses {} evaluations, RK23 {nfev}",
            st.rhs_evals
        );
        assert!(
            (err / err_ref).ln().abs() < 0.1f64.ln_1p(),
            "error {err:e} vs {err_ref:e}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Orders.

fn log2(x: f64) -> f64 {
    x.log2()
}

/// The observed orders `(p1, p2)` of `method` with the fixed steps `h`, `h/2`, `h/4` on
/// `exp_sin` over [0, 2] (error halvings in log2), and the statistics of the first run.
fn fixed_step_orders(method: Method, h: f64) -> (f64, f64, Stats) {
    let exact = 2.0f64.sin().exp();
    let err = |h: f64| {
        let (y, stats) = run(
            method,
            Options::new(1e-3, 1e-3).with_fixed_step(h),
            &mut exp_sin(),
            0.0,
            &[1.0],
            &[2.0],
            &[],
            |_, _, _| {},
        )
        .unwrap();
        assert_eq!(stats.rejected, 0);
        assert_eq!(stats.steps, (2.0 / h).round() as u64);
        ((y[0] - exact).abs(), stats)
    };
    let ((e1, stats), (e2, _), (e3, _)) = (err(h), err(h / 2.0), err(h / 4.0));
    let (p1, p2) = (log2(e1 / e2), log2(e2 / e3));
    println!("{method:?} fixed-step errors {e1:.3e} {e2:.3e} {e3:.3e}: orders {p1:.2} {p2:.2}");
    (p1, p2, stats)
}

#[test]
fn dopri5_fixed_step_order_is_five() {
    let (p1, p2, _) = fixed_step_orders(Method::Dp, 0.2);
    assert!(p1 >= 4.7 && p2 >= 4.7, "observed orders {p1} {p2}");
    assert!(p1 <= 5.6 && p2 <= 5.6, "observed orders {p1} {p2}");
}

#[test]
fn rk23_fixed_step_order_is_three() {
    let (p1, p2, stats) = fixed_step_orders(Method::Bs, 0.1);
    // four stages on the first step, three (FSAL) on each other
    assert_eq!(stats.rhs_evals, 3 * stats.steps + 1);
    assert!(p1 >= 2.7 && p2 >= 2.7, "observed orders {p1} {p2}");
    assert!(p1 <= 3.4 && p2 <= 3.4, "observed orders {p1} {p2}");
}

#[test]
fn rk23_adaptive_order_is_three() {
    let tols = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8];
    let p = observed_order(Method::Bs, 12, &tols, 20.0);
    println!("Rk23 observed order (error vs evaluations): {p:.2}");
    assert!((2.5..=3.6).contains(&p), "observed order {p}");
}

/// Least-squares slope of `log(err)` against `log(rhs evals)` over a tolerance sweep.
fn observed_order(method: Method, max_order: usize, tols: &[f64], t_end: f64) -> f64 {
    let exact = t_end.sin().exp();
    let pts: Vec<(f64, f64)> = tols
        .iter()
        .map(|&tol| {
            let (y, stats) = run(
                method,
                Options::new(tol, tol).with_max_order(max_order),
                &mut exp_sin(),
                0.0,
                &[1.0],
                &[t_end],
                &[],
                |_, _, _| {},
            )
            .unwrap();
            ((stats.rhs_evals as f64).ln(), (y[0] - exact).abs().ln())
        })
        .collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    -sxy / sxx
}

#[test]
fn dopri5_adaptive_order_is_five() {
    let tols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    let p = observed_order(Method::Dp, 12, &tols, 20.0);
    println!("Dopri5 observed order (error vs evaluations): {p:.2}");
    assert!((4.5..=5.8).contains(&p), "observed order {p}");
}

/// Global error of Adams with the step fixed to `h` after the start phase (which begins
/// with a tiny step so that its low-order steps do not pollute the result).
fn adams_fixed_error(k: usize, h: f64) -> f64 {
    // Maximum over several times: the error at one time may happen to cross zero.
    let outputs: Vec<f64> = (1..=8).map(|i| 0.5 * i as f64).collect();
    let mut max_err: f64 = 0.0;
    let (_, stats) = run(
        Method::Abm,
        tol(1e-3, 1e-3)
            .with_max_order(k)
            .with_fixed_step(h)
            .with_h_init(1e-7),
        &mut exp_sin(),
        0.0,
        &[1.0],
        &outputs,
        &[],
        |t, y, _| max_err = max_err.max((y[0] - t.sin().exp()).abs()),
    )
    .unwrap();
    assert_eq!(stats.rejected, 0);
    assert_eq!(stats.order, k);
    max_err
}

/// With `max_order = k` the Adams predictor has order `k`; the locally extrapolated
/// result (PECE with the order-`k+1` corrector) has order `k + 1`, like `ode113`'s orders
/// 1..=13 for `k` = 1..=12.
#[test]
fn adams_fixed_step_order_is_max_order_plus_one() {
    for k in 1..=6 {
        let hs = [0.04, 0.02, 0.01];
        let e: Vec<f64> = hs.iter().map(|&h| adams_fixed_error(k, h)).collect();
        let (p1, p2) = (log2(e[0] / e[1]), log2(e[1] / e[2]));
        println!(
            "Adams max_order {k}: errors {:.3e} {:.3e} {:.3e}, observed orders {p1:.2} {p2:.2}",
            e[0], e[1], e[2]
        );
        let expected = (k + 1) as f64;
        assert!(
            (p2 - expected).abs() <= 0.3,
            "max_order {k}: observed order {p2}"
        );
        assert!(
            (p1 - expected).abs() <= 0.5,
            "max_order {k}: observed order {p1}"
        );
    }
}

/// The same with error control (tolerance sweep): the slope of error against work.
#[test]
fn adams_adaptive_order_grows_with_max_order() {
    let mut last = 0.0;
    for k in [1, 2, 4, 12] {
        let tols: &[f64] = match k {
            1 => &[1e-3, 1e-4, 1e-5, 1e-6],
            2 => &[1e-4, 1e-5, 1e-6, 1e-7, 1e-8],
            _ => &[1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11],
        };
        let p = observed_order(Method::Abm, k, tols, 10.0);
        println!("Adams max_order {k}, adaptive: observed order {p:.2}");
        assert!(
            p > last + 0.5,
            "max_order {k}: observed order {p} after {last}"
        );
        last = p;
    }
}

// ---------------------------------------------------------------------------------------
// Exactness on polynomials.

/// `y' = Σ_{j≤p} (j+1)·t^j`, `y(0) = 0`: `y = Σ t^{j+1}`.
fn poly(p: usize) -> impl OdeSystem {
    system(1, move |t, _y, dy| {
        dy[0] = (0..=p).map(|j| (j + 1) as f64 * t.powi(j as i32)).sum();
        Ok(())
    })
}

fn poly_exact(p: usize, t: f64) -> f64 {
    (0..=p).map(|j| t.powi(j as i32 + 1)).sum()
}

/// `method` integrates `y' = p(t)` exactly (to round-off) for every degree up to `exact`
/// of the polynomial `p`, and not for the next one.
fn exact_for_degrees_up_to(method: Method, exact: usize) {
    let t_end = 3.0;
    for p in 0..=exact + 1 {
        let (y, stats) = run(
            method,
            tol(1e-4, 1e-4),
            &mut poly(p),
            0.0,
            &[0.0],
            &[t_end],
            &[],
            |_, _, _| {},
        )
        .unwrap();
        let want = poly_exact(p, t_end);
        let rel = ((y[0] - want) / want).abs();
        println!(
            "{method:?} degree {p}: rel. error {rel:.2e} in {} steps",
            stats.steps
        );
        if p <= exact {
            assert!(rel < 1e-13, "degree {p}: rel. error {rel:e}");
        } else {
            assert!(rel > 1e-10, "degree {p}: suspiciously exact ({rel:e})");
        }
    }
}

#[test]
fn rk23_exact_for_degree_up_to_two() {
    exact_for_degrees_up_to(Method::Bs, 2);
}

#[test]
fn dopri5_exact_for_degree_up_to_four() {
    exact_for_degrees_up_to(Method::Dp, 4);
}

#[test]
fn adams_exact_for_degree_up_to_max_order() {
    let t_end = 3.0;
    for k in 1..=6 {
        for p in 0..=k + 1 {
            // Fixed order k after the start phase, whose first steps are so small that
            // their low-order errors stay at round-off level.
            let (y, stats) = run(
                Method::Abm,
                tol(1e-4, 1e-4)
                    .with_max_order(k)
                    .with_h_init(1e-6)
                    .with_fixed_step(0.25),
                &mut poly(p),
                0.0,
                &[0.0],
                &[t_end],
                &[],
                |_, _, _| {},
            )
            .unwrap();
            let exact = poly_exact(p, t_end);
            let rel = ((y[0] - exact) / exact).abs();
            println!(
                "Adams max_order {k}, degree {p}: rel. error {rel:.2e} in {} steps",
                stats.steps
            );
            if p <= k {
                assert!(rel < 1e-12, "max_order {k}, degree {p}: rel. error {rel:e}");
            } else {
                assert!(
                    rel > 1e-10,
                    "max_order {k}, degree {p}: suspiciously exact ({rel:e})"
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Harmonic oscillator and dense output.

#[test]
fn harmonic_oscillator_at_many_outputs() {
    let outputs: Vec<f64> = (0..=2000).map(|i| i as f64 * 0.01).collect();
    for m in METHODS {
        // the 3rd-order pair at a tolerance its steps still span several outputs at
        let (tolerance, bound) = match m {
            Method::Bs => (1e-6, 1e-4),
            _ => (1e-9, 1e-7),
        };
        let mut max_err: f64 = 0.0;
        let mut count = 0;
        let mut last_steps = 0;
        let (_, stats) = run(
            m,
            tol(tolerance, tolerance),
            &mut harmonic(),
            0.0,
            &[1.0, 0.0],
            &outputs,
            &[],
            |t, y, s| {
                count += 1;
                assert!(s.steps >= last_steps);
                last_steps = s.steps;
                if t > 0.0 {
                    assert!((1..=12).contains(&s.order) && s.last_step > 0.0);
                }
                max_err = max_err
                    .max((y[0] - t.cos()).abs())
                    .max((y[1] + t.sin()).abs());
            },
        )
        .unwrap();
        println!(
            "harmonic {m:?}: max error {max_err:.2e} over {count} outputs, {} steps",
            stats.steps
        );
        assert_eq!(count, outputs.len());
        // Far fewer steps than outputs: the outputs come from interpolation.
        assert!(stats.steps < outputs.len() as u64 / 4);
        assert!(max_err < bound, "{m:?}: max error {max_err:e}");
    }
}

/// The interpolant between steps is as accurate as the steps: with big steps the error at
/// points inside steps is of the same size as at the step ends, and it shrinks like
/// `h^5` for Dopri5's 4th-order dense output (local error `O(h^5)`), like the global
/// `h³` for Rk23's.
#[test]
fn dense_output_accuracy_between_steps() {
    let interior_error = |m: Method, h: f64| {
        let outputs: Vec<f64> = (1..=400).map(|i| i as f64 * 0.005).collect();
        let mut max_err: f64 = 0.0;
        run(
            m,
            tol(1e-3, 1e-3).with_fixed_step(h),
            &mut exp_sin(),
            0.0,
            &[1.0],
            &outputs,
            &[],
            |t, y, _| max_err = max_err.max((y[0] - t.sin().exp()).abs()),
        )
        .unwrap();
        max_err
    };
    let (e1, e2) = (
        interior_error(Method::Dp, 0.2),
        interior_error(Method::Dp, 0.1),
    );
    let p = log2(e1 / e2);
    println!("dense output errors {e1:.2e} {e2:.2e}: order {p:.2}");
    assert!(p >= 3.7, "dense output order {p}");
    // Rk23's cubic Hermite interpolant: O(h⁴) locally, so the global O(h³) dominates
    let (e1, e2) = (
        interior_error(Method::Bs, 0.1),
        interior_error(Method::Bs, 0.05),
    );
    let p = log2(e1 / e2);
    println!("Rk23 dense output errors {e1:.2e} {e2:.2e}: order {p:.2}");
    assert!((2.7..=3.5).contains(&p), "Rk23 dense output order {p}");

    // Adaptive: interpolated values as accurate as a run that steps on every output.
    for m in METHODS {
        let outputs: Vec<f64> = (1..=1000).map(|i| i as f64 * 0.01).collect();
        let mut max_err: f64 = 0.0;
        let (_, stats) = run(
            m,
            tol(1e-8, 1e-8),
            &mut exp_sin(),
            0.0,
            &[1.0],
            &outputs,
            &[],
            |t, y, _| max_err = max_err.max((y[0] - t.sin().exp()).abs()),
        )
        .unwrap();
        println!(
            "{m:?} dense output: max error {max_err:.2e} with {} steps",
            stats.steps
        );
        assert!(max_err < 1e-6, "{m:?}: {max_err:e}");
    }
}

// ---------------------------------------------------------------------------------------
// Discontinuities.

#[test]
fn discontinuity_is_hit_exactly_and_restarts() {
    // Both one-sided conventions: the switch is at t < 1 or at t <= 1.
    for strict in [true, false] {
        for m in METHODS {
            let mut sys = system(1, move |t, _y, dy| {
                let before = if strict { t < 1.0 } else { t <= 1.0 };
                dy[0] = if before { 1.0 } else { -2.0 };
                Ok(())
            });
            let outputs = [0.5, 1.0, 2.0, 3.0];
            let mut seen = Vec::new();
            let (y, stats) = run(
                m,
                tol(1e-6, 1e-6),
                &mut sys,
                0.0,
                &[0.0],
                &outputs,
                &[1.0],
                |t, y, s| seen.push((t, y[0], s.restarts)),
            )
            .unwrap();
            println!("discontinuity {m:?} strict={strict}: {seen:?}, {stats:?}");
            assert!((y[0] + 3.0).abs() < 1e-12, "{m:?}: y(3) = {}", y[0]);
            assert!((seen[0].1 - 0.5).abs() < 1e-12);
            assert!((seen[1].1 - 1.0).abs() < 1e-12);
            assert!((seen[2].1 - (-1.0)).abs() < 1e-12);
            assert_eq!(stats.restarts, 1);
            assert_eq!(seen[2].2, 1);
        }
    }
}

#[test]
fn undeclared_discontinuity_is_less_accurate() {
    for m in METHODS {
        let mut sys = system(1, |t, _y, dy| {
            dy[0] = if t < 1.0 { 1.0 } else { -2.0 };
            Ok(())
        });
        let (y, stats) = run(
            m,
            tol(1e-6, 1e-6),
            &mut sys,
            0.0,
            &[0.0],
            &[3.0],
            &[],
            |_, _, _| {},
        )
        .unwrap();
        println!(
            "undeclared discontinuity {m:?}: error {:.2e}, {stats:?}",
            (y[0] + 3.0).abs()
        );
        assert_eq!(stats.restarts, 0);
        assert!((y[0] + 3.0).abs() < 1e-4);
    }
}

#[test]
fn rhs_never_sees_a_discontinuity_time() {
    for m in METHODS {
        let discs = [0.3, 0.7, 1.1];
        let mut sys = system(1, move |t, y, dy| {
            assert!(!discs.contains(&t), "evaluated at t = {t}");
            dy[0] = -y[0];
            Ok(())
        });
        let (y, stats) = run(
            m,
            tol(1e-10, 1e-12),
            &mut sys,
            0.0,
            &[1.0],
            &[0.7, 2.0],
            &discs,
            |_, _, _| {},
        )
        .unwrap();
        assert_eq!(stats.restarts, 3);
        assert!((y[0] - (-2.0f64).exp()).abs() < 1e-9, "{m:?}: {}", y[0]);
    }
}

// ---------------------------------------------------------------------------------------
// Resuming and interrupting.

#[test]
fn resume_continues_and_break_interrupts() {
    let exact = |t: f64| t.sin().exp();
    // One call to 10 versus solve to 4 and resume to 10.
    let mut dp = Dopri5::new(1, tol(1e-9, 1e-9)).unwrap();
    let mut ab = Adams::new(1, tol(1e-9, 1e-9)).unwrap();
    fn check<I: Integrator>(int: &mut I, exact: impl Fn(f64) -> f64) {
        let mut sys = exp_sin();
        let mut got = Vec::new();
        let r = int
            .solve(
                &mut sys,
                0.0,
                &[1.0],
                &[1.0, 2.0, 3.0, 4.0],
                &[],
                |t, y, _| {
                    got.push((t, y[0]));
                    if t >= 2.0 {
                        ControlFlow::Break(())
                    } else {
                        ControlFlow::Continue(())
                    }
                },
            )
            .unwrap();
        assert!(r.interrupted);
        assert_eq!(r.t, 2.0);
        assert_eq!(got.len(), 2);
        // Continue from 2 with new outputs, then once more after the end.
        let r = int
            .resume(&mut sys, &[2.5, 4.0], &[], |t, y, _| {
                got.push((t, y[0]));
                ControlFlow::Continue(())
            })
            .unwrap();
        assert!(!r.interrupted && r.t == 4.0);
        let steps_before = int.stats().steps;
        let r = int
            .resume(&mut sys, &[7.0, 10.0], &[8.0], |t, y, _| {
                got.push((t, y[0]));
                ControlFlow::Continue(())
            })
            .unwrap();
        assert!(r.stats.steps > steps_before);
        assert_eq!(r.stats.restarts, 1);
        assert_eq!(int.t(), 10.0);
        for (t, y) in &got {
            assert!(
                (y - exact(*t)).abs() < 1e-7,
                "t = {t}: {y} vs {}",
                exact(*t)
            );
        }
        assert_eq!(got.len(), 6);
        // Outputs before the reported time are rejected.
        let e = int.resume(&mut sys, &[9.0], &[], |_, _, _| ControlFlow::Continue(()));
        assert!(matches!(e, Err(IntegrationError::InvalidOptions { .. })));
        // A new solve starts afresh with new statistics.
        let r = int
            .solve(&mut sys, 0.0, &[1.0], &[1.0], &[], |_, _, _| {
                ControlFlow::Continue(())
            })
            .unwrap();
        assert_eq!(r.stats.restarts, 0);
        assert!(r.stats.steps < steps_before);
    }
    check(&mut dp, exact);
    check(&mut ab, exact);
}

#[test]
fn output_at_start_and_zero_length_interval() {
    for m in METHODS {
        let mut evals = 0;
        let mut sys = system(1, |_t, y, dy| {
            evals += 1;
            dy[0] = y[0];
            Ok(())
        });
        let mut seen = Vec::new();
        run(
            m,
            tol(1e-6, 1e-6),
            &mut sys,
            1.0,
            &[2.0],
            &[1.0, 1.0],
            &[],
            |t, y, _| seen.push((t, y[0])),
        )
        .unwrap();
        assert_eq!(seen, vec![(1.0, 2.0), (1.0, 2.0)]);
        assert_eq!(evals, 0);
    }
}

// ---------------------------------------------------------------------------------------
// Failures.

#[test]
fn nan_rhs_is_an_error_not_a_hang() {
    for m in METHODS {
        for t0 in [0.0, 1.0] {
            // NaN from the very first evaluation.
            let mut sys = system(1, |_t, _y, dy| {
                dy[0] = f64::NAN;
                Ok(())
            });
            let e = run(
                m,
                tol(1e-6, 1e-6),
                &mut sys,
                t0,
                &[1.0],
                &[5.0],
                &[],
                |_, _, _| {},
            )
            .unwrap_err();
            assert!(
                matches!(e, IntegrationError::NonFinite { t, .. } if t == t0),
                "{m:?}: {e}"
            );
            // NaN everywhere except at the start point.
            let mut sys = system(1, move |t, _y, dy| {
                dy[0] = if t == t0 { 1.0 } else { f64::NAN };
                Ok(())
            });
            let e = run(
                m,
                tol(1e-6, 1e-6),
                &mut sys,
                t0,
                &[1.0],
                &[5.0],
                &[],
                |_, _, _| {},
            )
            .unwrap_err();
            println!("{m:?}: {e}");
            assert!(
                matches!(e, IntegrationError::NonFinite { t, retries } if t == t0 && retries == 10),
                "{m:?}: {e}"
            );
        }
    }
}

#[test]
fn nan_for_large_steps_recovers_by_shrinking() {
    for m in METHODS {
        // The right-hand side "blows up" whenever it is called more than 0.05 after its
        // previous call, i.e. for steps longer than about 0.1.
        let mut last_t = 0.0f64;
        let mut sys = system(1, move |t, y, dy| {
            let jump = (t - last_t).abs();
            last_t = t;
            dy[0] = if jump > 0.05 { f64::NAN } else { -y[0] };
            Ok(())
        });
        let (y, stats) = run(
            m,
            tol(1e-6, 1e-8),
            &mut sys,
            0.0,
            &[1.0],
            &[10.0],
            &[],
            |_, _, _| {},
        )
        .unwrap();
        println!("{m:?} with NaN for large steps: {stats:?}");
        assert!(stats.nonfinite_retries > 0);
        assert!((y[0] - (-10.0f64).exp()).abs() < 1e-6, "{m:?}: {}", y[0]);
    }
}

#[test]
fn blow_up_gives_step_size_underflow_near_one() {
    for m in METHODS {
        let mut sys = system(1, |_t, y, dy| {
            dy[0] = y[0] * y[0];
            Ok(())
        });
        let e = run(
            m,
            tol(1e-6, 1e-6),
            &mut sys,
            0.0,
            &[1.0],
            &[2.0],
            &[],
            |_, _, _| {},
        )
        .unwrap_err();
        println!("{m:?}: {e}");
        match e {
            IntegrationError::StepSizeUnderflow { t, .. }
            | IntegrationError::TooManySteps { t, .. } => {
                assert!((t - 1.0).abs() < 1e-3, "{m:?}: t = {t}")
            }
            other => panic!("{m:?}: unexpected {other}"),
        }
    }
}

#[test]
fn too_many_steps() {
    for m in METHODS {
        let e = run(
            m,
            tol(1e-10, 1e-10).with_max_steps(50),
            &mut harmonic(),
            0.0,
            &[1.0, 0.0],
            &[100.0],
            &[],
            |_, _, _| {},
        )
        .unwrap_err();
        assert!(
            matches!(e, IntegrationError::TooManySteps { max_steps: 50, t } if t > 0.0 && t < 100.0),
            "{e}"
        );
    }
}

#[test]
fn rhs_error_is_passed_through() {
    for m in METHODS {
        let mut sys = system(1, |t, y, dy| {
            if t > 0.5 {
                return Err(RhsError::new(format!("joint limit violated at t={t:.1}")));
            }
            dy[0] = y[0];
            Ok(())
        });
        let e = run(
            m,
            tol(1e-6, 1e-6),
            &mut sys,
            0.0,
            &[1.0],
            &[1.0],
            &[],
            |_, _, _| {},
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("joint limit violated"), "{msg}");
        assert!(matches!(e, IntegrationError::Rhs { t, .. } if t > 0.5));
    }
}

#[test]
fn per_component_atol() {
    for m in METHODS {
        let opts = Options::new(1e-8, vec![1e-10, 1e-10]);
        let (y, _) = run(
            m,
            opts,
            &mut harmonic(),
            0.0,
            &[1.0, 0.0],
            &[5.0],
            &[],
            |_, _, _| {},
        )
        .unwrap();
        assert!((y[0] - 5.0f64.cos()).abs() < 1e-6);
    }
}

#[test]
fn invalid_options_are_errors() {
    let bad = |opts: Options| {
        for m in METHODS {
            let e = match m {
                Method::Dp => Dopri5::new(2, opts.clone()).map(|_| ()),
                Method::Abm => Adams::new(2, opts.clone()).map(|_| ()),
                Method::Bs => Rk23::new(2, opts.clone()).map(|_| ()),
            };
            assert!(
                matches!(
                    e,
                    Err(IntegrationError::InvalidOptions { .. }
                        | IntegrationError::DimensionMismatch { .. })
                ),
                "{m:?}: {opts:?} accepted"
            );
        }
    };
    bad(tol(0.0, 1e-6));
    bad(tol(-1e-6, 1e-6));
    bad(tol(f64::NAN, 1e-6));
    bad(tol(1e-6, f64::NAN));
    bad(tol(1e-6, -1.0));
    bad(tol(f64::INFINITY, 1e-6));
    bad(Options::new(1e-6, vec![1e-6]));
    bad(tol(1e-6, 1e-6).with_h_init(0.0));
    bad(tol(1e-6, 1e-6).with_h_init(f64::NAN));
    bad(tol(1e-6, 1e-6).with_h_max(-1.0));
    bad(tol(1e-6, 1e-6).with_max_order(0));
    bad(tol(1e-6, 1e-6).with_max_order(13));
    bad(tol(1e-6, 1e-6).with_fixed_step(0.0));
    assert!(Dopri5::new(0, tol(1e-6, 1e-6)).is_err());

    // Arguments of solve.
    for m in METHODS {
        let call = |t0: f64, y0: &[f64], outs: &[f64], discs: &[f64]| {
            run(
                m,
                tol(1e-6, 1e-6),
                &mut harmonic(),
                t0,
                y0,
                outs,
                discs,
                |_, _, _| {},
            )
            .map(|_| ())
        };
        let is_invalid = |r: Result<(), IntegrationError>| {
            matches!(
                r,
                Err(IntegrationError::InvalidOptions { .. }
                    | IntegrationError::DimensionMismatch { .. })
            )
        };
        assert!(
            is_invalid(call(1.0, &[1.0, 0.0], &[0.5], &[])),
            "t_end < t0"
        );
        assert!(
            is_invalid(call(0.0, &[1.0, 0.0], &[2.0, 1.0], &[])),
            "unsorted outputs"
        );
        assert!(is_invalid(call(0.0, &[1.0], &[1.0], &[])), "y0 too short");
        assert!(
            is_invalid(call(0.0, &[1.0, f64::NAN], &[1.0], &[])),
            "y0 NaN"
        );
        assert!(
            is_invalid(call(0.0, &[1.0, f64::INFINITY], &[1.0], &[])),
            "y0 inf"
        );
        assert!(
            is_invalid(call(f64::NAN, &[1.0, 0.0], &[1.0], &[])),
            "t0 NaN"
        );
        assert!(
            is_invalid(call(0.0, &[1.0, 0.0], &[f64::NAN], &[])),
            "t_end NaN"
        );
        assert!(
            is_invalid(call(0.0, &[1.0, 0.0], &[0.5, 2.0], &[1.0, 0.5])),
            "unsorted discontinuities"
        );
        assert!(
            is_invalid(call(0.0, &[1.0, 0.0], &[2.0], &[f64::NAN])),
            "NaN discontinuity"
        );
        // The system must have the integrator's dimension.
        let mut sys3 = system(3, |_t, _y, _dy| Ok(()));
        let e = match m {
            Method::Dp => Dopri5::new(2, tol(1e-6, 1e-6)).unwrap().solve(
                &mut sys3,
                0.0,
                &[1.0, 0.0],
                &[1.0],
                &[],
                |_, _, _| ControlFlow::Continue(()),
            ),
            Method::Abm => Adams::new(2, tol(1e-6, 1e-6)).unwrap().solve(
                &mut sys3,
                0.0,
                &[1.0, 0.0],
                &[1.0],
                &[],
                |_, _, _| ControlFlow::Continue(()),
            ),
            Method::Bs => Rk23::new(2, tol(1e-6, 1e-6)).unwrap().solve(
                &mut sys3,
                0.0,
                &[1.0, 0.0],
                &[1.0],
                &[],
                |_, _, _| ControlFlow::Continue(()),
            ),
        };
        assert!(matches!(
            e,
            Err(IntegrationError::DimensionMismatch { what: "system", .. })
        ));
        // resume before any solve.
        let e = match m {
            Method::Dp => Dopri5::new(2, tol(1e-6, 1e-6)).unwrap().resume(
                &mut harmonic(),
                &[1.0],
                &[],
                |_, _, _| ControlFlow::Continue(()),
            ),
            Method::Abm => Adams::new(2, tol(1e-6, 1e-6)).unwrap().resume(
                &mut harmonic(),
                &[1.0],
                &[],
                |_, _, _| ControlFlow::Continue(()),
            ),
            Method::Bs => Rk23::new(2, tol(1e-6, 1e-6)).unwrap().resume(
                &mut harmonic(),
                &[1.0],
                &[],
                |_, _, _| ControlFlow::Continue(()),
            ),
        };
        assert!(matches!(
            e,
            Err(IntegrationError::InvalidOptions { name: "resume", .. })
        ));
    }
}

/// `y' = slope`, where the caller changes `slope` between calls (a zero-order-hold input).
struct Ramp {
    slope: f64,
}

impl OdeSystem for Ramp {
    fn dim(&self) -> usize {
        1
    }

    fn rhs(&mut self, _t: f64, _y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        dydt[0] = self.slope;
        Ok(())
    }
}

fn zero_order_hold<I: Integrator>(int: &mut I) {
    // The input changes at the reported time: declaring it as a discontinuity restarts
    // there, also when the integrator had already stepped beyond it.
    for stop_by_break in [false, true] {
        let mut sys = Ramp { slope: 1.0 };
        let outputs: &[f64] = if stop_by_break { &[1.0, 3.0] } else { &[1.0] };
        let r = int
            .solve(&mut sys, 0.0, &[0.0], outputs, &[], |t, y, _| {
                assert!((y[0] - t).abs() < 1e-12);
                ControlFlow::Break(())
            })
            .unwrap();
        assert_eq!(r.t, 1.0);
        sys.slope = -2.0;
        let mut y3 = f64::NAN;
        let r = int
            .resume(&mut sys, &[2.0, 3.0], &[1.0], |_, y, _| {
                y3 = y[0];
                ControlFlow::Continue(())
            })
            .unwrap();
        assert_eq!(r.stats.restarts, 1);
        assert!((y3 + 3.0).abs() < 1e-12, "y(3) = {y3}");
    }
}

#[test]
fn resume_after_input_change_and_after_errors() {
    zero_order_hold(&mut Dopri5::new(1, tol(1e-8, 1e-8)).unwrap());
    zero_order_hold(&mut Adams::new(1, tol(1e-8, 1e-8)).unwrap());
    zero_order_hold(&mut Rk23::new(1, tol(1e-8, 1e-8)).unwrap());
    for m in METHODS {
        let opts = tol(1e-8, 1e-8).with_max_steps(25);
        let (errors, err) = match m {
            Method::Dp => resume_until_done(&mut Dopri5::new(2, opts).unwrap()),
            Method::Abm => resume_until_done(&mut Adams::new(2, opts).unwrap()),
            Method::Bs => resume_until_done(&mut Rk23::new(2, opts).unwrap()),
        };
        println!("{m:?}: {errors} TooManySteps errors before reaching t = 10, error {err:.2e}");
        assert!(errors >= 2);
        assert!(err < 1e-6);
    }
}

fn resume_until_done<I: Integrator>(int: &mut I) -> (u32, f64) {
    let mut sys = harmonic();
    let mut y10 = f64::NAN;
    let mut errors = 0;
    let mut r = int.solve(&mut sys, 0.0, &[1.0, 0.0], &[10.0], &[], |_, y, _| {
        y10 = y[0];
        ControlFlow::Continue(())
    });
    while let Err(e) = r {
        assert!(matches!(e, IntegrationError::TooManySteps { .. }), "{e}");
        errors += 1;
        assert!(errors < 100);
        r = int.resume(&mut sys, &[10.0], &[], |_, y, _| {
            y10 = y[0];
            ControlFlow::Continue(())
        });
    }
    (errors, (y10 - 10.0f64.cos()).abs())
}

#[test]
fn errors_are_thread_safe_std_errors() {
    fn check<T: Send + Sync + std::error::Error + 'static>() {}
    check::<IntegrationError>();
    check::<RhsError>();
    let e = IntegrationError::StepSizeUnderflow { t: 1.0, h: 1e-16 };
    assert!(e.to_string().contains("t = 1"));
}

#[test]
fn adams_restarts_at_order_one() {
    let mut sys = system(1, |_t, y, dy| {
        dy[0] = -y[0];
        Ok(())
    });
    let mut orders = Vec::new();
    let (_, stats) = run(
        Method::Abm,
        tol(1e-8, 1e-8),
        &mut sys,
        0.0,
        &[1.0],
        &[0.999, 1.0 + 1e-9, 2.0],
        &[1.0],
        |_, _, s| orders.push(s.order),
    )
    .unwrap();
    println!("orders at the outputs {orders:?}, {stats:?}");
    assert!(orders[0] >= 3, "{orders:?}");
    assert_eq!(orders[1], 1, "{orders:?}");
    assert_eq!(stats.restarts, 1);
}

/// A held input (zero-order hold, as the plant's sampled control): `x'' = u_k − x` with
/// `u_k = sin(k h)` held over `[k h, (k+1) h)`, integrated segment by segment; `warm`
/// keeps Dormand–Prince's step across the samples. Returns `x(1)` and the statistics.
fn held_input_run(warm: bool) -> (f64, Stats) {
    let h = 1e-3;
    let u = std::cell::Cell::new(0.0);
    let mut sys = system(2, |_t, y, dy| {
        dy[0] = y[1];
        dy[1] = u.get() - y[0];
        Ok(())
    });
    let mut dp = Dopri5::new(2, tol(1e-8, 1e-10)).unwrap();
    let mut y = [1.0, 0.0];
    for k in 0..1000 {
        let (a, b) = (k as f64 * h, (k + 1) as f64 * h);
        u.set((k as f64 * h).sin());
        if warm {
            dp.begin_segment_keeping_step(a, &y, b).unwrap();
        } else {
            dp.begin_segment(a, &y, b).unwrap();
        }
        while dp.step_segment(&mut sys).unwrap() < b {}
        y.copy_from_slice(dp.y());
    }
    (y[0], *dp.stats())
}

#[test]
fn dopri5_keeps_its_step_across_held_input_samples() {
    // the exact solution of x'' + x = u_k piece by piece (x, x' continuous at the samples)
    let h = 1e-3;
    let (mut x, mut v) = (1.0f64, 0.0f64);
    for k in 0..1000 {
        let uk = (k as f64 * h).sin();
        let (c, s) = (h.cos(), h.sin());
        let d = x - uk;
        (x, v) = (uk + d * c + v * s, -d * s + v * c);
    }
    let (cold, cold_stats) = held_input_run(false);
    let (warm, warm_stats) = held_input_run(true);
    println!("cold: {cold_stats:?}, error {:.1e}", (cold - x).abs());
    println!("warm: {warm_stats:?}, error {:.1e}", (warm - x).abs());
    assert!((cold - x).abs() < 1e-7);
    assert!((warm - x).abs() < 1e-7);
    // both count a restart per segment; the warm start skips the initial-step probe and
    // its small first steps
    assert_eq!(warm_stats.restarts, 1000);
    assert_eq!(cold_stats.restarts, 1000);
    assert!(warm_stats.rhs_evals < cold_stats.rhs_evals);
    assert!(warm_stats.steps <= cold_stats.steps);
}
