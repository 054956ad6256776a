//! The Ascher–Chin–Petzold–Reich stabilisation of the closed loop, started off the manifold.
//!
//! [`ClosedLoop`] integrates `ż = f(z) − γ F(z) h(z)` with `z = (q, q̇)`,
//! `h = (Ψ(q), w)`, `w = E_q q̇`, `F = blockdiag(E⁺, E⁺)`, `E⁺ = E_qᵀ (E_q E_qᵀ)⁻¹`, and
//! `q̈` from (18), which imposes `E_q q̈ = −Ė_q q̇` (for the disc on the sphere `E_g` of
//! (52) is constant, so `Ė_q q̇ = E_g J̇ q̇`). Along a solution, with `q' = q̇ − γ E⁺ Ψ`:
//!
//! - `w' = E_g (J q̇' + J̇(q, q̇) q̇) − γ E_g (∂J/∂q · E⁺Ψ) q̇ = −γ w − γ K Ψ`, where the
//!   coupling `K = E_g (∂J/∂q · E⁺ ·) q̇` is linear in the joint speed (the position
//!   correction moves `q` under a fixed `q̇`); joint 6's column of the body Jacobian is
//!   constant, so the disc's spin does not enter `K`;
//! - `Ψ' = E_exact J q' = w − γ Ψ + Ω Ψ + O(|Ψ|²/r)`: off the sphere the exact derivative
//!   of Ψ differs from (52) by `Ω Ψ`, `Ω` skew in the body angular velocity (the residual
//!   vector, seen from the moving disc frame, turns), so `Ω` does not change `|Ψ|`.
//!
//! Hence, with `K` and the second-order terms neglected, `w(t) = w₀ e^{−γt}` and
//! `Ψ(t) = e^{−γt} Ψ_{γ=0}(t)`; with the arm at rest apart from the perturbation (no `Ω`,
//! no `K` to first order) that is the closed form `Ψ(t) = (Ψ₀ + w₀ t) e^{−γt}`, and with
//! `γ = 0` the residual velocity stays `w₀` exactly and `Ψ` grows linearly. The tests
//! compute Ψ and `w` independently of the implementation (from the frame pose, the
//! Jacobian and (52)), integrate with Adams at rtol = atol = 1e-11 (so the integration
//! error is far below what is checked), and start 1e-3 rad off `q_d(0)` with a joint
//! velocity off the tangent space.

use std::ops::ControlFlow;

use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::DiscOnSphere;
use hfmc_core::control::{
    ComputedTorque, ConePolicy, ConstantWrench, ForceComputedTorque, Gains, HybridController,
};
use hfmc_core::partition::{Partition, PartitionSchedule};
use hfmc_core::{Data, FrameId, Model, algorithms};
use hfmc_sim::integrators::{Adams, Options};
use hfmc_sim::paper_arm_ik::PaperArmReference;
use hfmc_sim::reference::PolishSphereReference;
use hfmc_sim::simulation::{ClosedLoop, ConstantJointReference, JointReferenceSource};
use nalgebra::{DVector, Vector3};

/// Ψ of `docs/polish-sphere.md` (the contact) and `w = E_g J q̇` with `E_g` of (52),
/// computed from the kinematics alone.
struct Residuals {
    model: Model,
    data: Data,
    ee: FrameId,
    a0: Vector3<f64>,
    r: f64,
}

impl Residuals {
    fn new() -> Self {
        let model = hfmc_core::robots::paper_arm();
        let data = Data::new(&model);
        let ee = model.frame_id("ee").unwrap();
        let s = DiscOnSphere::paper();
        Self {
            model,
            data,
            ee,
            a0: s.center(),
            r: s.radius(),
        }
    }

    fn eval(&mut self, q: &[f64], v: &[f64]) -> ([f64; 3], [f64; 3]) {
        let g = algorithms::frame_pose(&self.model, &mut self.data, q, self.ee).unwrap();
        let d = g.trans - self.a0;
        let psi = [
            (d.dot(&d) - self.r * self.r) / (2.0 * self.r),
            d.dot(&g.rot.column(0)),
            d.dot(&g.rot.column(1)),
        ];
        let jac = algorithms::frame_jacobian(&self.model, &mut self.data, q, self.ee).unwrap();
        let tw = jac * DVector::from_column_slice(v); // body twist (v, ω)
        let r = self.r;
        (psi, [tw[2], tw[0] - r * tw[4], tw[1] + r * tw[3]])
    }
}

fn norm(x: &[f64; 3]) -> f64 {
    x.iter().map(|a| a * a).sum::<f64>().sqrt()
}

type Loop<R> = ClosedLoop<DiscOnSphere, ComputedTorque, ForceComputedTorque, R>;

/// The paper's closed loop (computed torque on both loops, K_P = 10, K_D = 2√10, 20 N)
/// around `reference`, with the partition of `q_at`.
fn closed_loop<R: JointReferenceSource>(gamma: f64, reference: R, q_at: &[f64]) -> Loop<R> {
    let sys = ConstrainedRobot::with_frame_name(
        hfmc_core::robots::paper_arm(),
        DiscOnSphere::paper(),
        "ee",
    )
    .unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let p = Partition::at(&sys, &mut cd, q_at).unwrap();
    let ctl = HybridController::new(
        &sys,
        ComputedTorque::new(Gains::diagonal(3, 10.0, 2.0 * 10f64.sqrt()).unwrap()),
        ForceComputedTorque,
        PartitionSchedule::constant(p),
        Box::new(ConstantWrench::normal_force(20.0)),
        ConePolicy::Report,
    )
    .unwrap();
    ClosedLoop::new(sys, None, ctl, reference, gamma).unwrap()
}

fn paper_reference() -> (PaperArmReference<PolishSphereReference>, Vec<f64>) {
    let mut reference =
        PaperArmReference::new(PolishSphereReference::paper(), (0.0, 3.0), 1e-2).unwrap();
    let (mut q, mut qd, mut qdd) = (vec![0.0; 6], vec![0.0; 6], vec![0.0; 6]);
    reference.eval(0.0, &mut q, &mut qd, &mut qdd).unwrap();
    (reference, q)
}

/// `q_d(0)` moved by 1e-3 rad on every joint (|Ψ₀| ≈ 8e-4 m) and a joint velocity
/// 1e-2 rad/s on joints 1–3 (|E_q q̇| ≈ 1.1e-2 m/s): off the manifold in both parts of `h`.
fn perturbed(q: &[f64]) -> Vec<f64> {
    let mut z: Vec<f64> = q
        .iter()
        .zip([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
        .map(|(a, s)| a + 1e-3 * s)
        .collect();
    z.extend([1e-2, -1e-2, 1e-2, 0.0, 0.0, 0.0]);
    z
}

/// `(t, Ψ(t), w(t))` at `outputs`.
fn integrate<R: JointReferenceSource>(
    cl: &mut Loop<R>,
    z0: &[f64],
    outputs: &[f64],
) -> Vec<(f64, [f64; 3], [f64; 3])> {
    let mut res = Residuals::new();
    let mut out = Vec::new();
    let mut adams = Adams::new(12, Options::new(1e-11, 1e-11)).unwrap();
    adams
        .solve(cl, 0.0, z0, outputs, &[], |t, y, _| {
            let (psi, w) = res.eval(&y[..6], &y[6..]);
            out.push((t, psi, w));
            ControlFlow::Continue(())
        })
        .unwrap();
    out
}

/// Least-squares slope of `y` against `t`.
fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (mt, my) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = t.iter().zip(y).map(|(a, b)| (a - mt) * (b - my)).sum();
    let sxx: f64 = t.iter().map(|a| (a - mt) * (a - mt)).sum();
    sxy / sxx
}

/// The arm held at `q_d(0)` (constant reference): the closed form `w = w₀ e^{−γt}`,
/// `Ψ = (Ψ₀ + w₀ t) e^{−γt}` holds for every γ, and for γ = 0 the residual velocity is
/// constant and the position residual grows linearly.
#[test]
fn off_the_manifold_the_residual_follows_the_closed_form_of_the_stabilised_ode() {
    let (_, q_hold) = paper_reference();
    let z0 = perturbed(&q_hold);
    let (psi0, w0) = Residuals::new().eval(&z0[..6], &z0[6..]);
    assert!(
        norm(&psi0) > 5e-4 && norm(&w0) > 5e-3,
        "Ψ₀ = {psi0:?}, w₀ = {w0:?}"
    );
    let outputs: Vec<f64> = (0..=16).map(|i| i as f64 * 0.05).collect();
    for gamma in [0.0, 2.0, 5.0, 10.0] {
        let mut cl = closed_loop(gamma, ConstantJointReference(q_hold.clone()), &q_hold);
        let run = integrate(&mut cl, &z0, &outputs);
        let (mut err_psi, mut err_w, mut scale_psi) = (0.0f64, 0.0f64, 0.0f64);
        for (t, psi, w) in &run {
            let f = (-gamma * t).exp();
            for k in 0..3 {
                let predicted = (psi0[k] + w0[k] * t) * f;
                scale_psi = scale_psi.max(predicted.abs());
                err_psi = err_psi.max((psi[k] - predicted).abs());
                err_w = err_w.max((w[k] - w0[k] * f).abs());
            }
        }
        let (t_end, psi_end, w_end) = run.last().unwrap();
        println!(
            "γ = {gamma}: |w(0.8)|/|w₀| = {:.6} (e^(−γt) = {:.6}), |Ψ(0.8)| = {:.3e} m; \
             off the closed form by {err_w:.2e} m/s (|w₀| = {:.2e}) and {err_psi:.2e} m \
             (max |Ψ| = {scale_psi:.2e})",
            norm(w_end) / norm(&w0),
            (-gamma * t_end).exp(),
            norm(psi_end),
            norm(&w0),
        );
        if gamma == 0.0 {
            // (18) imposes d(E_q q̇)/dt = 0 exactly: only the integration error remains
            // (measured 3e-13 m/s at rtol = atol = 1e-11)
            assert!(err_w <= 1e-10, "γ = 0: w drifts by {err_w:e}");
            // Ψ₀ + w₀ t up to the slow turn of the disc frame under the perturbation's own
            // motion (|ω| ≈ 1e-2 rad/s over 0.8 s) and the |Ψ|²/r terms: measured 0.9 % of
            // max |Ψ|
            assert!(
                err_psi <= 2e-2 * scale_psi,
                "γ = 0: Ψ off Ψ₀ + w₀ t by {err_psi:e}"
            );
            // no decay: the residual has grown from 8e-4 to about 9e-3 m
            assert!(norm(psi_end) > 8.0 * norm(&psi0));
        } else {
            // what remains is second order in the perturbation (K Ψ with K ∝ |q̇| ≈ 1e-2
            // rad/s, |Ψ|²/r): measured ≤ 2.7e-4 |w₀| and ≤ 1.7e-3 max |Ψ| (γ = 2)
            assert!(err_w <= 1e-3 * norm(&w0), "γ = {gamma}: w off by {err_w:e}");
            assert!(
                err_psi <= 3e-3 * scale_psi,
                "γ = {gamma}: Ψ off by {err_psi:e}"
            );
        }
    }
}

/// The paper's run (the disc spun up to 20π rad/s while the contact point moves along the
/// arcs) started off the manifold: `|w|` and `|Ψ| / |Ψ_{γ=0}|` decay at rate γ, for three
/// values of γ; with γ = 0 neither decays.
#[test]
fn on_the_paper_run_the_residual_decays_at_rate_gamma_and_not_without_it() {
    let (_, q0) = paper_reference();
    let z0 = perturbed(&q0);
    // t ∈ [0, 0.6] s: inside the first arc and the first partition interval
    let outputs: Vec<f64> = (0..=12).map(|i| i as f64 * 0.05).collect();
    let free = integrate(
        &mut closed_loop(0.0, paper_reference().0, &q0),
        &z0,
        &outputs,
    );
    let (_, psi0, w0) = free[0];
    for (t, psi, w) in &free {
        // d(E_q q̇)/dt = 0 under (18): w stays w₀ up to the integration error (rtol =
        // atol = 1e-11 on a state whose spin reaches ≈ 40 rad/s here: measured 1.1e-10)
        let dw = (0..3).map(|k| (w[k] - w0[k]).abs()).fold(0.0, f64::max);
        assert!(dw <= 1e-9, "γ = 0: w moved by {dw:e} at t = {t}");
        // and Ψ does not decay (it grows and turns with the disc)
        assert!(
            norm(psi) >= 0.99 * norm(&psi0),
            "γ = 0: |Ψ({t})| = {:e}",
            norm(psi)
        );
    }
    let t: Vec<f64> = free.iter().map(|s| s.0).collect();
    for gamma in [2.0, 5.0, 10.0] {
        let run = integrate(
            &mut closed_loop(gamma, paper_reference().0, &q0),
            &z0,
            &outputs,
        );
        let log_w: Vec<f64> = run.iter().map(|s| norm(&s.2).ln()).collect();
        let log_psi: Vec<f64> = run
            .iter()
            .zip(&free)
            .map(|(s, f)| (norm(&s.1) / norm(&f.1)).ln())
            .collect();
        let (rate_w, rate_psi) = (-slope(&t, &log_w), -slope(&t, &log_psi));
        println!(
            "γ = {gamma}: fitted decay rate of |w| {rate_w:.4}/s, of |Ψ|/|Ψ_γ=0| {rate_psi:.4}/s"
        );
        // The neglected coupling −γ K Ψ (K linear in the joints' speed along the path,
        // which grows from 0 to ≈ 1 rad/s on [0, 0.6] s) slows the decay a little; it is
        // first order in the speed, not in the perturbation, so it does not vanish with
        // a smaller start-off. Measured: |w| 3.6 / 4.3 / 5.2 % and |Ψ|/|Ψ_γ=0| 7.6 / 7.5 / 7.2 %
        // below γ = 2 / 5 / 10; a factor error in the stabilisation (γ/2, 2γ) fails.
        assert!(
            (rate_w - gamma).abs() <= 0.08 * gamma,
            "γ = {gamma}: |w| decays at {rate_w}/s"
        );
        assert!(
            (rate_psi - gamma).abs() <= 0.12 * gamma,
            "γ = {gamma}: |Ψ| decays at {rate_psi}/s relative to γ = 0"
        );
    }
}
