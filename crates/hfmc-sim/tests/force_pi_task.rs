//! `task.controller(force = "pi")` against a plant whose model is wrong (every link of the
//! paper arm 20 % heavier), sampled at 1 kHz: the plant's `λ` (26) at the reference's state
//! under the controller's torque, fed back through the force sensor's wrench one sample
//! later. The feedforward law (38) keeps the model's error; the PI law removes it.

use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::control::{ForceMode, JointReference};
use hfmc_core::perturb::{RelativeAmounts, perturb};
use hfmc_sim::task::{ControllerOptions, ForceKind, PiOptions, TaskReference};

/// `λ − λ_d` (normal row) at each sample `k h` for `k < samples`, the plant's state on the
/// reference.
fn sampled_errors(options: &ControllerOptions, h: f64, samples: usize) -> Vec<f64> {
    let task = hfmc_sim::paper::polish_sphere_task(20.0, 1e-2).unwrap();
    let mut reference: TaskReference = task.joint_reference().unwrap();
    let mut ctl = task
        .controller_with(&mut reference, options, task.path.duration())
        .unwrap();
    let heavy = perturb(&task.model, &RelativeAmounts::mass(0.2)).unwrap();
    let plant =
        ConstrainedRobot::with_frame_name(heavy, task.constraint.constraint().clone(), &task.frame)
            .unwrap();
    let mut cd = ConstrainedData::new(&plant);
    let n = task.model.dof();
    let mut errors = Vec::new();
    let mut measured = None;
    for k in 0..samples {
        let t = k as f64 * h;
        let (q, qd, qdd) = reference.eval(t, n).unwrap();
        let r = JointReference {
            q: &q,
            qd: &qd,
            qdd: &qdd,
        };
        ctl.set_measured_wrench(measured);
        let out = ctl.step(t, &q, &qd, &r).unwrap();
        assert_eq!(out.force_mode, ForceMode::Contact);
        let lambda_d = out.lambda_ref[0];
        let tau = out.tau.clone();
        plant.update(&mut cd, &q, &qd, false).unwrap();
        plant.dynamics(&mut cd, tau.as_slice()).unwrap();
        let lambda = cd.lambda().unwrap().clone();
        errors.push(lambda[0] - lambda_d);
        measured = Some(plant.contact_wrench(&cd, &lambda).unwrap());
    }
    errors
}

#[test]
fn pi_removes_the_force_error_of_a_heavier_plant() {
    let h = 1e-3;
    let samples = 600;
    let ff = sampled_errors(&ControllerOptions::default(), h, samples);
    let pi = sampled_errors(
        &ControllerOptions {
            force: ForceKind::Pi(PiOptions::default()),
            ..ControllerOptions::default()
        },
        h,
        samples,
    );
    let rms = |e: &[f64]| (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    // the last 300 samples (0.3 s–0.6 s), after ~40 time constants of the PI loop (8 ms)
    let (ff_tail, pi_tail) = (rms(&ff[300..]), rms(&pi[300..]));
    println!(
        "normal-force error RMS over [0.3, 0.6] s: feedforward {ff_tail:.4} N, PI {pi_tail:.2e} N"
    );
    // the heavier arm's weight along the normal: a few newtons for the feedforward law
    assert!(ff_tail > 1.0, "{ff_tail}");
    // the error drifts at up to ~17 N/s here; the PI law follows it with its lag, leaving
    // ≈ rate / K_I ≈ 0.11 N (measured 0.10 N RMS): less than a twentieth of the
    // feedforward's
    assert!(pi_tail < 0.05 * ff_tail, "{pi_tail} vs {ff_tail}");
    // the first sample has no measurement: both laws are (38)
    assert!((ff[0] - pi[0]).abs() < 1e-9);
}

#[test]
fn pi_options_name_the_bad_gain() {
    for (opts, name) in [
        (
            PiOptions {
                kf: 1.0,
                ..PiOptions::default()
            },
            "kf",
        ),
        (
            PiOptions {
                kf: f64::NAN,
                ..PiOptions::default()
            },
            "kf",
        ),
        (
            PiOptions {
                ki: -1.0,
                ..PiOptions::default()
            },
            "ki",
        ),
        (
            PiOptions {
                z_max: 0.0,
                ..PiOptions::default()
            },
            "integral limit z_max",
        ),
    ] {
        let err = opts.law(3).unwrap_err();
        match &err {
            hfmc_sim::Error::Core(hfmc_core::Error::InvalidParameter { what, .. }) => {
                assert_eq!(what, name)
            }
            other => panic!("{other}"),
        }
    }
    // and through the task's controller
    let task = hfmc_sim::paper::polish_sphere_task(20.0, 1e-2).unwrap();
    let err = task
        .controller(&ControllerOptions {
            force: ForceKind::Pi(PiOptions {
                kf: -1.5,
                ..PiOptions::default()
            }),
            ..ControllerOptions::default()
        })
        .err()
        .expect("refused");
    assert!(err.to_string().contains("kf"), "{err}");
}
