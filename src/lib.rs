#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

/// The dynamics core: models, algorithms, constraints, controllers.
pub use hfmc_core as core;
/// Integrators, references, inverse kinematics, scenarios and logs.
pub use hfmc_sim as sim;

use hfmc_sim::result::SimResult;

/// A short text summary of a polishing run: the largest drift-off, the largest
/// `|λ − λ_d|`, `ω3` at t = 1, 2, 3 s, the solver's work and the wall time.
pub fn summary(r: &SimResult, sigma_min: (f64, f64), wall_total: f64) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let max_abs = |x: &[f64]| x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let gap = max_abs(&r.gap);
    let angle = max_abs(&r.axis_angle);
    let dl = r
        .lam
        .data
        .iter()
        .zip(&r.lam_ref.data)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    let _ = writeln!(
        s,
        "samples: {} (t = 0 … {:.3} s)",
        r.len(),
        r.t.last().copied().unwrap_or(0.0)
    );
    let _ = writeln!(
        s,
        "max drift-off: |a − a0| − r = {gap:.3e} m, axis angle = {angle:.3e} rad"
    );
    let _ = writeln!(s, "max |λ − λ_d|: {dl:.3e}");
    for t in [1.0, 2.0, 3.0] {
        if let Some(i) = r.t.iter().position(|&x| (x - t).abs() < 1e-9)
            && r.omega.rows() > i
        {
            let _ = writeln!(
                s,
                "ω3(t = {t}) = {:.9} rad/s (reference 20π = {:.9})",
                r.omega.row(i)[2],
                20.0 * std::f64::consts::PI
            );
        }
    }
    let _ = writeln!(
        s,
        "σ_min(J) along the reference: {:.4} (at t = {:.3} s)",
        sigma_min.1, sigma_min.0
    );
    let st = &r.stats;
    let _ = writeln!(
        s,
        "solver: {} steps, {} rejected, {} right-hand-side evaluations, {} restarts",
        st.steps, st.rejected, st.rhs_evals, st.restarts
    );
    let _ = writeln!(
        s,
        "wall time: integration {:.2} ms, total {:.1} ms",
        st.wall_s * 1e3,
        wall_total * 1e3
    );
    s
}
