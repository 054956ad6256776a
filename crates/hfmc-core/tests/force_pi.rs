//! The force loop's measured inputs: `lambda_from_wrench` (the least-squares inverse of
//! `contact_wrench`) and the `ForcePi` law, whose closed loop is checked at the algebraic
//! level against the constrained plant (18): a fixed state, the controller's torque, and
//! the plant's `λ` (26) fed back as the next sample's measurement.

use crate::common;

use common::paper_contact::{Q, controller, paper_system};
use hfmc_core::Error;
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::DiscOnSphere;
use hfmc_core::control::*;
use nalgebra::{DMatrix, DVector, Vector6};
use rand::{Rng, SeedableRng, rngs::StdRng};

#[test]
fn lambda_from_wrench_inverts_contact_wrench() {
    let sys = paper_system();
    let mut cd = ConstrainedData::new(&sys);
    sys.update_position(&mut cd, &Q).unwrap();
    let m = sys.dim();
    let e_g = DMatrix::from_fn(m, 6, |i, j| cd.e_g().unwrap()[(i, j)]);
    let mut r = StdRng::seed_from_u64(9);
    let mut out = DVector::zeros(m);
    for _ in 0..50 {
        let lambda = DVector::from_fn(m, |_, _| r.random_range(-30.0..30.0));
        let w = sys.contact_wrench(&cd, &lambda).unwrap();
        sys.lambda_from_wrench(&cd, &w, &mut out).unwrap();
        // round-off: a few ulps times the condition number of E_g E_gᵀ (the disc's rows
        // mix N and N·m, cond ≈ 1e1–1e2 here), relative to |λ|
        assert!(
            (&out - &lambda).norm() <= 1e-12 * lambda.norm(),
            "{out} vs {lambda}"
        );
        // a wrench outside σ°: adding a component orthogonal to the rows of E_g leaves the
        // least-squares λ unchanged, and it agrees with nalgebra's SVD least squares
        let extra = Vector6::from_fn(|_, _| r.random_range(-10.0..10.0));
        let g = &e_g * e_g.transpose();
        let proj = e_g.transpose() * g.clone().try_inverse().unwrap() * &e_g;
        let d = DVector::from_column_slice(extra.as_slice());
        let perp = &d - &proj * &d;
        assert!((&e_g * &perp).norm() < 1e-12 * d.norm());
        let w_out = w + Vector6::from_column_slice(perp.as_slice());
        sys.lambda_from_wrench(&cd, &w_out, &mut out).unwrap();
        assert!((&out - &lambda).norm() <= 1e-12 * (lambda.norm() + d.norm()));
        // an arbitrary wrench: the minimiser of ‖E_gᵀ λ − D‖
        let dw = DVector::from_column_slice(extra.as_slice());
        let ls = e_g.transpose().svd(true, true).solve(&dw, 1e-14).unwrap();
        sys.lambda_from_wrench(&cd, &extra, &mut out).unwrap();
        assert!(
            (&out - &ls).norm() <= 1e-11 * ls.norm().max(1.0),
            "{out} vs {ls}"
        );
        // and its residual is orthogonal to the wrench space (normal equations)
        let res = e_g.transpose() * &out - &dw;
        assert!((&e_g * res).norm() <= 1e-11 * dw.norm());
    }
}

#[test]
fn lambda_from_wrench_errors() {
    let sys = paper_system();
    let mut cd = ConstrainedData::new(&sys);
    let mut out = DVector::zeros(sys.dim());
    let w = Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        sys.lambda_from_wrench(&cd, &w, &mut out),
        Err(Error::StaleData { .. })
    ));
    sys.update_position(&mut cd, &Q).unwrap();
    let mut bad = w;
    bad[4] = f64::NAN;
    assert!(matches!(
        sys.lambda_from_wrench(&cd, &bad, &mut out),
        Err(Error::NonFiniteInput {
            what: "wrench",
            index: 4,
            ..
        })
    ));
    let mut short = DVector::zeros(sys.dim() - 1);
    assert!(matches!(
        sys.lambda_from_wrench(&cd, &w, &mut short),
        Err(Error::DimensionMismatch { .. })
    ));
}

#[test]
fn context_carries_state_and_measurement() {
    /// What the law saw: q, q̇, the measured wrench, the measured λ.
    type Seen = (Vec<f64>, Vec<f64>, Option<Vector6<f64>>, Option<Vec<f64>>);
    struct Spy(Vec<Seen>);
    impl ForceLaw for Spy {
        fn name(&self) -> &str {
            "spy"
        }
        fn compute(
            &mut self,
            ctx: &ForceContext<'_>,
            tau: &mut DVector<f64>,
        ) -> hfmc_core::Result<()> {
            self.0.push((
                ctx.q.to_vec(),
                ctx.q_dot.to_vec(),
                ctx.measured_wrench.copied(),
                ctx.lambda_measured.map(|l| l.as_slice().to_vec()),
            ));
            ForceComputedTorque.compute(ctx, tau)
        }
    }
    let sys = paper_system();
    let mut ctl = controller(&sys, Spy(Vec::new()));
    let v = [0.0; 6];
    let reference = JointReference {
        q: &Q,
        qd: &v,
        qdd: &v,
    };
    let qd = [0.3, 0.0, 0.1, 0.0, 0.0, -0.2];
    ctl.step(&sys, 0.0, &Q, &qd, &reference).unwrap();
    let w = Vector6::new(0.5, -0.3, 19.0, 0.1, 0.0, 0.2);
    ctl.set_measured_wrench(Some(w));
    ctl.step(&sys, 0.001, &Q, &qd, &reference).unwrap();
    let mut lam = DVector::zeros(sys.dim());
    sys.lambda_from_wrench(ctl.constrained_data(), &w, &mut lam)
        .unwrap();
    let calls = &ctl.force_law().0;
    assert_eq!(calls[0].0, Q.to_vec());
    assert_eq!(calls[0].1, qd.to_vec());
    assert_eq!((calls[0].2, calls[0].3.clone()), (None, None));
    assert_eq!(calls[1].2, Some(w));
    assert_eq!(calls[1].3.as_deref(), Some(lam.as_slice()));
    // a non-finite reading is refused by the step
    let mut bad = w;
    bad[0] = f64::INFINITY;
    ctl.set_measured_wrench(Some(bad));
    assert!(matches!(
        ctl.step(&sys, 0.002, &Q, &qd, &reference),
        Err(Error::NonFiniteInput { what: "wrench", .. })
    ));
}

#[test]
fn pi_without_measurement_is_the_feedforward_exactly() {
    let sys = paper_system();
    let mut ff = controller(&sys, ForceComputedTorque);
    let mut pi = controller(&sys, ForcePi::diagonal(3, 0.5, 40.0, 1.0).unwrap());
    let v = [0.2, -0.1, 0.0, 0.3, 0.1, 0.4];
    let reference = JointReference {
        q: &Q,
        qd: &v,
        qdd: &v,
    };
    for k in 0..5 {
        let t = 1e-3 * k as f64;
        let a = ff.step(&sys, t, &Q, &v, &reference).unwrap().tau.clone();
        let b = pi.step(&sys, t, &Q, &v, &reference).unwrap().tau.clone();
        assert_eq!(a, b, "bit for bit");
    }
    assert_eq!(pi.force_law().integral().norm(), 0.0);
}

/// The algebraic sampled loop: at a fixed state the plant's `λ` (26) under the controller's
/// torque plus an unmodelled torque `E_qᵀ δ` (a model error along the constraint) is
/// `λ_cmd − δ`; each sample measures the previous sample's `λ`. Returns `λ_k − λ_d` per
/// sample and the `λ_cmd` the law reported.
fn sampled_loop<FL: ForceLaw>(
    sys: &ConstrainedRobot<DiscOnSphere>,
    ctl: &mut HybridController<ComputedTorque, FL>,
    delta: &DVector<f64>,
    h: f64,
    samples: usize,
) -> Vec<DVector<f64>> {
    let v = [0.0; 6];
    let reference = JointReference {
        q: &Q,
        qd: &v,
        qdd: &v,
    };
    let mut plant = ConstrainedData::new(sys);
    sys.update(&mut plant, &Q, &v, false).unwrap();
    let e_q = plant.e_q().unwrap().clone();
    let mut errors = Vec::new();
    for k in 0..samples {
        let out = ctl.step(sys, h * k as f64, &Q, &v, &reference).unwrap();
        let lambda_d = out.lambda_ref.clone();
        let tau = &out.tau + e_q.transpose() * delta;
        sys.dynamics(&mut plant, tau.as_slice()).unwrap();
        let lambda = plant.lambda().unwrap().clone();
        errors.push(&lambda - &lambda_d);
        ctl.set_measured_wrench(Some(sys.contact_wrench(&plant, &lambda).unwrap()));
    }
    errors
}

#[test]
fn pi_follows_its_recurrence_and_removes_a_constant_bias() {
    let sys = paper_system();
    let h = 1e-3;
    let (kf, ki) = (0.2, 100.0); // k_i h = 0.1: eigenvalues of the sampled loop 0.918, −0.218
    let delta = DVector::from_column_slice(&[4.9, -0.7, 0.3]);
    // exact model, no bias: λ = λ_cmd = λ_d from the first sample on (40)
    let mut pi = controller(&sys, ForcePi::diagonal(3, kf, ki, f64::INFINITY).unwrap());
    let errs = sampled_loop(&sys, &mut pi, &DVector::zeros(3), h, 5);
    for e in &errs {
        // round-off of (18)/(26) relative to λ_d ≈ 20 N
        assert!(e.norm() < 1e-9, "{e}");
    }
    // feedforward (38): the error stays −δ at every sample
    let mut ff = controller(&sys, ForceComputedTorque);
    for e in sampled_loop(&sys, &mut ff, &delta, h, 200) {
        assert!((&e + &delta).norm() < 1e-9, "{e}");
    }
    // PI: the recurrence e_{k+1} = −K_F e_k − K_I z_k + (−δ), z_k = z_{k−1} + h e_k with
    // e_k = λ_d − λ_{k−1} holds sample by sample, and the error converges to zero
    let mut pi = controller(&sys, ForcePi::diagonal(3, kf, ki, f64::INFINITY).unwrap());
    let errs = sampled_loop(&sys, &mut pi, &delta, h, 400);
    let mut z = DVector::zeros(3);
    let mut predicted = -&delta; // first sample: no measurement yet, (38) plus the bias
    for (k, e) in errs.iter().enumerate() {
        assert!(
            (e - &predicted).norm() < 1e-8,
            "sample {k}: {e} vs {predicted}"
        );
        // next sample's PI error is λ_d − λ_k = −e
        // (every call after the first advances the integral by h)
        let pi_err = -e;
        z += &pi_err * h;
        predicted = &pi_err * kf + &z * ki - &delta;
    }
    let last = errs.last().unwrap();
    // 0.918^400 ≈ 1e-15 of the initial 5 N, so only round-off remains
    assert!(last.norm() < 1e-8, "{last}");
    // the integral has taken over the bias: K_I z = δ
    assert!((pi.force_law().integral() * ki - &delta).norm() < 1e-8);
}

#[test]
fn pi_integral_is_clamped_and_time_cannot_go_back() {
    let sys = paper_system();
    let z_max = 0.01;
    let mut pi = controller(&sys, ForcePi::diagonal(3, 0.2, 100.0, z_max).unwrap());
    let delta = DVector::from_column_slice(&[40.0, 0.0, 0.0]); // needs K_I z = 40 > K_I z_max = 1
    let errs = sampled_loop(&sys, &mut pi, &delta, 1e-3, 300);
    let z = pi.force_law().integral();
    assert!(z.iter().all(|v| v.abs() <= z_max), "{z}");
    assert_eq!(z[0], z_max, "wound up to the clamp");
    // the clamp leaves a steady error: e = −(δ − K_I z_max)/(1 + K_F) on the biased row
    let e = errs.last().unwrap();
    let expected = -(40.0 - 100.0 * z_max) / 1.2;
    assert!((e[0] - expected).abs() < 1e-8, "{} vs {expected}", e[0]);
    let v = [0.0; 6];
    let reference = JointReference {
        q: &Q,
        qd: &v,
        qdd: &v,
    };
    let err = pi.step(&sys, 0.0, &Q, &v, &reference).unwrap_err();
    assert!(matches!(err, Error::Law { .. }), "{err}");
    let mut fresh = pi.force_law().clone();
    fresh.reset();
    assert_eq!(fresh.integral().norm(), 0.0);
}

#[test]
fn pi_parameters_are_checked() {
    let bad = [
        ForcePi::diagonal(0, 1.0, 1.0, 1.0),
        ForcePi::diagonal(3, f64::NAN, 1.0, 1.0),
        ForcePi::diagonal(3, 1.0, f64::INFINITY, 1.0),
        ForcePi::diagonal(3, 1.0, 1.0, 0.0),
        ForcePi::diagonal(3, 1.0, 1.0, f64::NAN),
        ForcePi::new(
            DMatrix::zeros(3, 3),
            DMatrix::zeros(2, 2),
            DVector::from_element(3, 1.0),
        ),
        ForcePi::new(
            DMatrix::zeros(3, 3),
            DMatrix::zeros(3, 3),
            DVector::from_element(2, 1.0),
        ),
    ];
    for b in bad {
        assert!(matches!(b, Err(Error::InvalidParameter { .. })), "{b:?}");
    }
    // gains of the wrong size for the system are a typed error at the step
    let sys = paper_system();
    let mut ctl = controller(&sys, ForcePi::diagonal(2, 1.0, 1.0, 1.0).unwrap());
    let v = [0.0; 6];
    let reference = JointReference {
        q: &Q,
        qd: &v,
        qdd: &v,
    };
    assert!(matches!(
        ctl.step(&sys, 0.0, &Q, &v, &reference),
        Err(Error::Law { .. })
    ));
}

#[test]
fn pi_sampled_stability_bound_is_as_documented() {
    // |K_F| < 1 and 0 < K_I h < 2 (1 − K_F): with K_F = 0.2, h = 1 ms the bound is K_I = 1600
    let sys = paper_system();
    let h = 1e-3;
    let delta = DVector::from_column_slice(&[5.0, 0.0, 0.0]);
    let run = |ki: f64| {
        let mut pi = controller(&sys, ForcePi::diagonal(3, 0.2, ki, f64::INFINITY).unwrap());
        sampled_loop(&sys, &mut pi, &delta, h, 200)
            .last()
            .unwrap()
            .norm()
    };
    // inside: slowest mode |μ| = 0.918, 0.918^200 · 5 N ≈ 2e-7 N
    assert!(run(1500.0) < 1e-6);
    // outside: a mode at μ ≈ −1.084 grows ≈ 1e7 times in 200 samples
    assert!(run(1700.0) > 1e3);
}
