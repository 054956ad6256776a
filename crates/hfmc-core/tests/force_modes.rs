//! The PI force law's options: the sampled stability check and its spectral radius, the
//! contact-loss state machine and its approach mode (checked against the free-flight
//! dynamics (18) with `λ = 0`), and the friction feedforward of the hybrid controller.

use crate::common;

use common::paper_contact::{Q, controller, paper_system};
use hfmc_core::Error;
use hfmc_core::constrained::ConstrainedData;
use hfmc_core::control::*;
use nalgebra::{DMatrix, DVector, Vector6};

#[test]
fn spectral_radius_matches_the_jury_bound_without_delay() {
    // d = 0: stable exactly for |kf| < 1 and 0 < ki h < 2 (1 − kf); on the boundary
    // ki h = 2 (1 − kf) the root μ = −1 has modulus 1
    let h = 1e-3;
    for kf in [0.0, 0.2, 0.5] {
        let ki_edge = 2.0 * (1.0 - kf) / h;
        let rho = ForcePi::sampled_spectral_radius(kf, ki_edge, h, 0);
        // the companion eigenvalues are accurate to ~1e-12 for this 2×2 case
        assert!((rho - 1.0).abs() < 1e-9, "kf {kf}: {rho}");
        assert!(ForcePi::sampled_spectral_radius(kf, 0.99 * ki_edge, h, 0) < 1.0);
        assert!(ForcePi::sampled_spectral_radius(kf, 1.01 * ki_edge, h, 0) > 1.0);
    }
    // the closed form of the roots for d = 0: μ² − (1 − kf − ki h) μ − kf
    let (kf, ki) = (0.2, 100.0);
    let b = 1.0 - kf - ki * h;
    let disc: f64 = b * b + 4.0 * kf;
    let roots = [(b + disc.sqrt()) / 2.0, (b - disc.sqrt()) / 2.0];
    let rho = roots.iter().map(|r| r.abs()).fold(0.0, f64::max);
    assert!((ForcePi::sampled_spectral_radius(kf, ki, h, 0) - rho).abs() < 1e-12);
}

#[test]
fn default_gains_are_stable_at_the_rates_users_run() {
    // every period from 0.1 ms to 4 ms, with 0, 1 or 2 samples of delay
    let mut h = 1e-4;
    while h <= 4e-3 + 1e-12 {
        for d in 0..=2 {
            let rho = ForcePi::sampled_spectral_radius(DEFAULT_KF, DEFAULT_KI, h, d);
            assert!(rho < 0.99, "h {h}, delay {d}: {rho}");
        }
        h += 1e-4;
    }
    // the documented figures: 0.878 at 1 kHz without delay, 0.984 (two samples) and 0.757
    // (one) at 4 ms
    for (h, d, expected) in [(1e-3, 0, 0.8778), (4e-3, 2, 0.9835), (4e-3, 1, 0.7568)] {
        let r = ForcePi::sampled_spectral_radius(DEFAULT_KF, DEFAULT_KI, h, d);
        assert!((r - expected).abs() < 1e-4, "{h} {d}: {r}");
    }
    let pi = ForcePi::diagonal(3, DEFAULT_KF, DEFAULT_KI, DEFAULT_Z_MAX).unwrap();
    pi.check_sampled_stability(4e-3, 2).unwrap();
    // 5 ms with two samples of delay is beyond the defaults (root 1.06)
    assert!(pi.check_sampled_stability(5e-3, 2).is_err());
    // the lower K_I the docs name for slower loops: stable to 10 ms with two samples
    assert!(ForcePi::sampled_spectral_radius(DEFAULT_KF, 50.0, 1e-2, 2) < 0.93);
}

#[test]
fn unstable_gains_are_refused_naming_the_gain() {
    // K_I h = 0.2 with one sample of delay: the cubic has a root outside the unit circle
    let pi = ForcePi::diagonal(3, 0.2, 200.0, 1.0).unwrap();
    pi.check_sampled_stability(1e-3, 0).unwrap();
    let err = pi.check_sampled_stability(1e-2, 1).unwrap_err();
    match &err {
        Error::InvalidParameter { what, reason } => {
            assert_eq!(what, "K_I");
            assert!(reason.contains("row 0"), "{reason}");
        }
        other => panic!("{other}"),
    }
    let pi = ForcePi::diagonal(3, 1.5, 10.0, 1.0).unwrap();
    let err = pi.check_sampled_stability(1e-3, 0).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidParameter { what, .. } if what == "K_F"),
        "{err}"
    );
    for h in [0.0, -1e-3, f64::NAN] {
        assert!(matches!(
            pi.check_sampled_stability(h, 0),
            Err(Error::InvalidParameter { .. })
        ));
    }
}

#[test]
fn contact_loss_options_are_checked_by_name() {
    let d = ContactLoss::default();
    let bad = [
        ("contact_loss.fraction", ContactLoss { fraction: 1.0, ..d }),
        ("contact_loss.fraction", ContactLoss { fraction: 0.0, ..d }),
        ("contact_loss.dwell", ContactLoss { dwell: -1.0, ..d }),
        (
            "contact_loss.dwell",
            ContactLoss {
                dwell: f64::INFINITY,
                ..d
            },
        ),
        (
            "contact_loss.min_reference",
            ContactLoss {
                min_reference: f64::NAN,
                ..d
            },
        ),
        ("contact_loss.speed", ContactLoss { speed: 0.0, ..d }),
        (
            "contact_loss.bandwidth",
            ContactLoss {
                bandwidth: -3.0,
                ..d
            },
        ),
    ];
    for (name, c) in bad {
        let err = ForcePi::diagonal(3, 0.2, 50.0, 1.0)
            .unwrap()
            .with_contact_loss(c)
            .unwrap_err();
        assert!(
            matches!(&err, Error::InvalidParameter { what, .. } if what == name),
            "{err}"
        );
    }
    let bad = [
        FrictionCompensation::coulomb(-0.1),
        FrictionCompensation::coulomb(f64::NAN),
        FrictionCompensation {
            viscous: -1.0,
            ..FrictionCompensation::coulomb(0.3)
        },
        FrictionCompensation {
            velocity_scale: 0.0,
            ..FrictionCompensation::coulomb(0.3)
        },
    ];
    let sys = paper_system();
    let mut ctl = controller(&sys, ForceComputedTorque);
    for f in bad {
        let err = ctl.set_friction_compensation(Some(f)).unwrap_err();
        assert!(
            matches!(&err, Error::InvalidParameter { what, .. } if what.starts_with("friction_compensation.")),
            "{err}"
        );
    }
}

/// A synthetic context: λ_d = (20, 0, 0), M_λ = I·2, C_λq̇ + N_λ = (1, 2, 3).
struct Ctx {
    lambda_ref: DVector<f64>,
    residual: DVector<f64>,
    rate: DVector<f64>,
    m_lambda: DMatrix<f64>,
    c: DVector<f64>,
}

impl Ctx {
    fn new() -> Self {
        Self {
            lambda_ref: DVector::from_column_slice(&[20.0, 0.0, 0.0]),
            residual: DVector::zeros(3),
            rate: DVector::zeros(3),
            m_lambda: DMatrix::identity(3, 3) * 2.0,
            c: DVector::from_column_slice(&[1.0, 2.0, 3.0]),
        }
    }

    /// `λ_cmd` the law returns for a measured `λ` at `t`.
    fn command(&self, law: &mut ForcePi, t: f64, measured: &DVector<f64>) -> DVector<f64> {
        let q = [0.0; 6];
        let ctx = ForceContext {
            t,
            q: &q,
            q_dot: &q,
            measured_wrench: None,
            lambda_measured: Some(measured),
            lambda_ref: &self.lambda_ref,
            residual: &self.residual,
            residual_rate: &self.rate,
            normal_row: Some(0),
            m_lambda: &self.m_lambda,
            c_lambda_q_dot_plus_n_lambda: &self.c,
        };
        let mut tau = DVector::zeros(3);
        law.compute(&ctx, &mut tau).unwrap();
        &self.c - tau
    }
}

#[test]
fn contact_loss_switches_after_the_dwell_and_back_at_touch_down() {
    let h = 1e-3;
    let cl = ContactLoss::default(); // threshold 0.25 · 20 = 5 N, dwell 5 ms
    let mut law = ForcePi::diagonal(3, 0.2, 50.0, 1.0)
        .unwrap()
        .with_contact_loss(cl)
        .unwrap();
    let mut ctx = Ctx::new();
    let near = DVector::from_column_slice(&[18.0, 0.0, 0.0]);
    let mut k = 0usize;
    let mut t = || {
        k += 1;
        (k - 1) as f64 * h
    };
    // in contact, 2 N short: the integral grows, the law stays in contact mode
    for _ in 0..10 {
        let cmd = ctx.command(&mut law, t(), &near);
        assert_eq!(law.mode(), ForceMode::Contact);
        assert!(cmd[0] > 20.0);
    }
    let z_before = law.integral().clone();
    assert!(z_before[0] > 0.0);
    // lift-off: the sensor reads 0; 4 samples (< 5 ms) below the threshold keep the mode,
    // and the integral is frozen from the first of them
    let zero = DVector::zeros(3);
    let t_first = 10.0 * h;
    let mut switched_at = None;
    for _ in 0..10 {
        let tk = t();
        ctx.command(&mut law, tk, &zero);
        assert_eq!(law.integral(), &z_before, "frozen below the threshold");
        if law.mode() == ForceMode::Approach && switched_at.is_none() {
            switched_at = Some(tk);
        }
    }
    // the first sample at least 5 ms after the first one below: t_first + 5 ms
    let switched_at = switched_at.expect("approach mode");
    assert!(
        (switched_at - (t_first + cl.dwell)).abs() < 1e-12,
        "{switched_at}"
    );
    // approach: off the surface (gap 1 mm, at rest): the command is −M_λ a with the normal
    // acceleration of the velocity loop and the other rows held on the manifold
    ctx.residual = DVector::from_column_slice(&[1e-3, 2e-4, -1e-4]);
    ctx.rate = DVector::from_column_slice(&[0.0, 0.01, 0.0]);
    let cmd = ctx.command(&mut law, t(), &zero);
    let w = cl.bandwidth;
    let e_v = 0.0 + cl.speed;
    let a_t1 = -w * w * 2e-4 - 2.0 * w * 0.01;
    let a_t2 = -w * w * (-1e-4);
    assert!((cmd[1] + 2.0 * a_t1).abs() < 1e-12, "{cmd}");
    assert!((cmd[2] + 2.0 * a_t2).abs() < 1e-12, "{cmd}");
    // normal row: a_n = −2ω e_v − ω² ξ pushes toward the surface, at most λ_d
    assert!(cmd[0] > 0.0 && cmd[0] <= 20.0, "{cmd}");
    assert!(cmd[0] >= 2.0 * 2.0 * w * e_v - 1e-12, "{cmd}");
    // moving toward the surface at the approach speed and on the manifold: ξ alone
    ctx.residual.fill(0.0);
    ctx.residual[0] = 1e-3;
    ctx.rate = DVector::from_column_slice(&[-cl.speed, 0.0, 0.0]);
    let cmd = ctx.command(&mut law, t(), &zero);
    assert!(cmd[0].abs() <= 20.0);
    assert_eq!((cmd[1], cmd[2]), (0.0, 0.0));
    // moving away fast: the command is clamped to λ_d (the pull the tool resists with)
    ctx.rate[0] = 2.0;
    let cmd = ctx.command(&mut law, t(), &zero);
    assert_eq!(cmd[0], 20.0);
    // touch-down: the sensor sees 6 N ≥ 5 N; back to the hybrid law with the integral
    // held since the loss
    let touch = DVector::from_column_slice(&[6.0, 0.0, 0.0]);
    let tk = t();
    let cmd = ctx.command(&mut law, tk, &touch);
    assert_eq!(law.mode(), ForceMode::Contact);
    let z = law.integral();
    assert!((z[0] - (z_before[0] + 14.0 * h)).abs() < 1e-12, "{z}");
    // λ_cmd = λ_d + K_F e + K_I z: no spike beyond λ_d (1 + K_F) + K_I z
    let expected = 20.0 + 0.2 * 14.0 + 50.0 * z[0];
    assert!((cmd[0] - expected).abs() < 1e-12);
    assert!(cmd[0] < 40.0);
}

#[test]
fn no_detection_below_the_minimum_reference_or_without_a_normal_row() {
    let mut law = ForcePi::diagonal(3, 0.2, 50.0, 1.0)
        .unwrap()
        .with_contact_loss(ContactLoss::default())
        .unwrap();
    let mut ctx = Ctx::new();
    ctx.lambda_ref[0] = 1.5; // below min_reference = 2 N: a ramp starting from zero
    let zero = DVector::zeros(3);
    for k in 0..50 {
        ctx.command(&mut law, k as f64 * 1e-3, &zero);
        assert_eq!(law.mode(), ForceMode::Contact);
    }
    // integrated as usual (the detector is not armed)
    assert!((law.integral()[0] - 49.0 * 1e-3 * 1.5).abs() < 1e-12);
}

/// In free flight (`λ = 0`) the plant's `Ψ̈ = E_q q̈ + Ė_q q̇` with `q̈ = M⁻¹ (τ − C q̇ − N)`
/// under the controller's τ is the approach mode's commanded acceleration `a`, row by row
/// (the identity `M_λ Ψ̈ = −λ_cmd` the approach mode is built on).
#[test]
fn approach_mode_commands_the_free_flight_acceleration() {
    let sys = paper_system();
    let cl = ContactLoss::default();
    let law = ForcePi::diagonal(3, 0.2, 50.0, 1.0)
        .unwrap()
        .with_contact_loss(cl)
        .unwrap();
    let mut ctl = controller(&sys, law);
    // a state off the sphere (the reference is on it)
    let q = [0.1, 0.5, -1.0 + 1e-3, 0.3, 0.2, 0.0];
    let qd = [0.01, -0.02, 0.04, 0.0, 0.02, 0.06];
    let v = [0.0; 6];
    let reference = JointReference {
        q: &Q,
        qd: &v,
        qdd: &v,
    };
    let h = 1e-3;
    ctl.set_measured_wrench(Some(Vector6::zeros()));
    let mut k = 0;
    while ctl.output().force_mode != ForceMode::Approach {
        ctl.step(&sys, k as f64 * h, &q, &qd, &reference).unwrap();
        k += 1;
        assert!(k < 20, "never switched");
    }
    // ξ = 0 at the switch sample; the next sample's command uses ξ = e_v h
    let out = ctl
        .step(&sys, k as f64 * h, &q, &qd, &reference)
        .unwrap()
        .clone();
    assert_eq!(out.force_mode, ForceMode::Approach);
    let mut cd = ConstrainedData::new(&sys);
    sys.update(&mut cd, &q, &qd, false).unwrap();
    let psi = cd.residual().unwrap().clone();
    let e_q = cd.e_q().unwrap().clone();
    let rate = &e_q * DVector::from_column_slice(&qd);
    assert!(psi[0] > 1e-4, "off the surface: {psi}");
    // the commanded accelerations
    let w = cl.bandwidth;
    let e_v = rate[0] + cl.speed;
    let mut a = DVector::zeros(3);
    for i in 1..3 {
        a[i] = -w * w * psi[i] - 2.0 * w * rate[i];
    }
    a[0] = -2.0 * w * e_v - w * w * (e_v * h);
    let lambda_cmd = -(cd.m_lambda().unwrap() * &a);
    assert!(lambda_cmd[0].abs() < 20.0, "not clamped: {lambda_cmd}");
    assert!((&out.lambda_command - &lambda_cmd).norm() < 1e-9 * lambda_cmd.norm().max(1.0));
    // the free plant under τ
    let m = cd.mass().unwrap().clone();
    let rhs = &out.tau - cd.nle().unwrap();
    let qdd = m.cholesky().unwrap().solve(&rhs);
    let psi_dd = &e_q * qdd + cd.e_q_dot_qdot().unwrap();
    // round-off of M⁻¹ and M_λ (condition ≲ 1e3 here) on accelerations of ~1 m/s²
    assert!(
        (&psi_dd - &a).norm() < 1e-9 * a.norm().max(1.0),
        "{psi_dd} vs {a}"
    );
}

#[test]
fn friction_feedforward_pushes_along_the_sliding_direction_and_leaves_lambda() {
    let sys = paper_system();
    let mut with = controller(&sys, ForceComputedTorque);
    let mut without = controller(&sys, ForceComputedTorque);
    let fc = FrictionCompensation::coulomb(0.3);
    with.set_friction_compensation(Some(fc)).unwrap();
    // a reference velocity tangent to the sphere: q̇_d in the null space of E_q
    let mut cd = ConstrainedData::new(&sys);
    sys.update_position(&mut cd, &Q).unwrap();
    let e_q = cd.e_q().unwrap().clone();
    let x = DVector::from_column_slice(&[0.3, -0.2, 0.4, 0.1, -0.3, 0.2]);
    let g = (&e_q * e_q.transpose()).try_inverse().unwrap();
    let tangent = &x - e_q.transpose() * (g * (&e_q * &x));
    let qd_ref: Vec<f64> = tangent.iter().copied().collect();
    assert!((&e_q * DVector::from_column_slice(&qd_ref)).norm() < 1e-12);
    let qdd = [0.0; 6];
    let reference = JointReference {
        q: &Q,
        qd: &qd_ref,
        qdd: &qdd,
    };
    let a = with
        .step(&sys, 0.0, &Q, &qd_ref, &reference)
        .unwrap()
        .clone();
    let b = without
        .step(&sys, 0.0, &Q, &qd_ref, &reference)
        .unwrap()
        .clone();
    // τ differs by τ_friction alone, in τ_motion; the force loop is untouched
    assert!((&a.tau - &b.tau - &a.tau_friction).norm() < 1e-12 * a.tau.norm());
    assert_eq!(a.tau_force, b.tau_force);
    assert_eq!(b.tau_friction.norm(), 0.0);
    // it does not change λ of (26): E_q M⁻¹ τ_fc = 0
    sys.update(&mut cd, &Q, &qd_ref, false).unwrap();
    let minv_eqt = cd.minv_eqt().unwrap();
    assert!((minv_eqt.transpose() * &a.tau_friction).norm() < 1e-12 * a.tau_friction.norm());
    // its power on the reference velocity is F · v with |F| = μ f_d s/√(s² + ε²)
    let jv = cd.jacobian().unwrap() * DVector::from_column_slice(&qd_ref);
    let v = nalgebra::Vector3::new(jv[0], jv[1], jv[2]);
    // the disc's normal is the tool's z axis (E_g row 0 = (0, 0, 1, 0, 0, 0))
    let vt = nalgebra::Vector3::new(v.x, v.y, 0.0);
    let s = vt.norm();
    assert!(s > 1e-2, "sliding: {s}");
    let f = 0.3 * a.lambda_ref[0] * s / s.hypot(fc.velocity_scale);
    let power = a.tau_friction.dot(&DVector::from_column_slice(&qd_ref));
    assert!(
        (power - f * s).abs() < 1e-10 * f * s,
        "{power} vs {}",
        f * s
    );
}

#[test]
fn motion_observer_estimates_what_the_model_did_not_predict_over_the_last_sample() {
    let sys = paper_system();
    let (h, w): (f64, f64) = (1e-3, 200.0);
    let gain = 1.0 - (-w * h).exp();
    let x = DVector::from_column_slice(&[0.3, -0.2, 0.4, 0.1, -0.3, 0.2]);
    let qdd = [0.0; 6];
    let qd_ref = [0.0; 6];
    let reference = JointReference {
        q: &Q,
        qd: &qd_ref,
        qdd: &qdd,
    };
    // velocities of successive samples: growing, so that the measured A Δq̇/h differs
    // from every prediction
    let qd_at = |k: usize| -> Vec<f64> { (&x * (0.01 * (k * k) as f64)).iter().copied().collect() };
    for delay in [0usize, 1, 2] {
        let mut ctl = controller(&sys, ForceComputedTorque);
        let mut plain = controller(&sys, ForceComputedTorque);
        ctl.set_motion_observer(Some(MotionObserver::new(w, delay)))
            .unwrap();
        let a = ctl.schedule().at(0.0).1.matrix().clone();
        let mut predictions: Vec<DVector<f64>> = Vec::new();
        let mut est = DVector::zeros(3);
        for k in 0..6 {
            let (t, qd) = (k as f64 * h, qd_at(k));
            let out = ctl.step(&sys, t, &Q, &qd, &reference).unwrap().clone();
            let base = plain.step(&sys, t, &Q, &qd, &reference).unwrap().clone();
            if k > 0 {
                // the torque over [t_{k−1}, t_k] is that of sample k − 1 − delay
                let j = if k > delay { k - 1 - delay } else { 0 };
                let dqd =
                    DVector::from_column_slice(&qd) - DVector::from_column_slice(&qd_at(k - 1));
                let measured = &a * dqd / h;
                est += gain * (measured - &predictions[j] - &est);
            }
            let got = ctl.motion_observer_estimate().unwrap();
            assert!(
                (got - &est).norm() <= 1e-9 * est.norm().max(1.0),
                "delay {delay}, sample {k}: {got} vs {est}"
            );
            // τ_u is the law's less M_u d̂
            let pd = ctl.partition_data();
            let expected = &base.tau_u - &pd.m_u * &est;
            assert!((&out.tau_u - &expected).norm() <= 1e-9 * expected.norm().max(1.0));
            // the model's prediction of ü under this sample's torque
            let m_u_inv = pd.m_u.clone().try_inverse().unwrap();
            predictions.push(m_u_inv * (&out.tau_u - &pd.c_u_u_dot_plus_n_u));
        }
        assert!(est.norm() > 1.0, "the test exercises the observer: {est}");
        // a repeated step at the last sample's time does not advance the estimate
        let t_last = 5.0 * h;
        ctl.step(&sys, t_last, &Q, &qd_at(5), &reference).unwrap();
        assert!((ctl.motion_observer_estimate().unwrap() - &est).norm() <= 1e-9 * est.norm());
        // an earlier one is refused
        let err = ctl.step(&sys, 0.0, &Q, &qd_at(0), &reference).unwrap_err();
        assert!(
            matches!(&err, Error::Law { law, .. } if law == "motion observer"),
            "{err}"
        );
        // removing it restores the plain law
        ctl.set_motion_observer(None).unwrap();
        assert!(ctl.motion_observer_estimate().is_none());
    }
    let mut ctl = controller(&sys, ForceComputedTorque);
    for bad in [
        MotionObserver::new(0.0, 0),
        MotionObserver::new(f64::NAN, 1),
        MotionObserver::new(f64::INFINITY, 1),
        MotionObserver::new(100.0, 1001),
    ] {
        let err = ctl.set_motion_observer(Some(bad)).unwrap_err();
        assert!(
            matches!(&err, Error::InvalidParameter { what, .. } if what == "motion_observer"),
            "{err}"
        );
    }
}
