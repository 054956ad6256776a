//! Targets 2 and 3 of issue 9: the force loop against a plant that tells the truth.
//!
//! - **Target 2** (robustness of the paper run): the plant's disc 2.5 kg instead of 2 kg,
//!   every other link 20 % heavier (mass and rotational inertia scaled together), Coulomb
//!   friction μ = 0.3 at the contact, unilateral contact, a force/torque sensor with
//!   Gaussian noise σ = 0.5 N on the forces (0.01 N·m on the moments: 0.5 N at the disc's
//!   2 cm rim), 1 kHz sampled control with one sample of delay, K_P = 400 I, K_D = 40 I.
//!   The feedforward law (38), the PI law with its default gains, and the PI law with the
//!   friction feedforward (μ = 0.3), the motion integral and the motion observer are run;
//!   the figures are printed. Both errors are taken over [0.5, 3] s (the force window,
//!   after the start-up); the path error is `max |a − a_d|` of the tool frame's origin,
//!   with its RMS and its largest value in each quarter second (where it comes from).
//! - **Target 3** (contact loss and recovery): the UR5 raster task of
//!   `examples/ur5_raster.py` (15 N), a 20 ms pull of 60 N away from the table on the tool,
//!   unilateral contact, 1 kHz, the PI law with contact loss.
//!
//! Run with `--nocapture` to see the figures (the README's table quotes them).

use crate::common;

use std::sync::Arc;

use hfmc_core::control::{ContactLoss, FrictionCompensation, MotionIntegral, MotionObserver};
use hfmc_core::perturb::{RelativeAmounts, perturb_each};
use hfmc_sim::plant::{ContactModel, EventKind, FtSensorOptions, Plant};
use hfmc_sim::result::SimResult;
use hfmc_sim::simulate::{SimOptions, simulate};
use hfmc_sim::task::{ControllerOptions, ForceKind, PiOptions, Task};
use nalgebra::Vector6;

/// RMS of `λ_n − λ_d,n` (plant, normal row) over `[t0, t1]`, and its largest magnitude.
fn normal_force_error(r: &SimResult, t0: f64, t1: f64) -> (f64, f64) {
    let (mut s, mut worst, mut k) = (0.0, 0.0f64, 0usize);
    for i in 0..r.len() {
        if r.t[i] < t0 - 1e-12 || r.t[i] > t1 + 1e-12 {
            continue;
        }
        let e = r.lam.row(i)[0] - r.lam_ref.row(i)[0];
        s += e * e;
        worst = worst.max(e.abs());
        k += 1;
    }
    ((s / k as f64).sqrt(), worst)
}

/// Largest and RMS distance of the tool frame from its reference over `[t0, t1]` (m).
fn path_error(r: &SimResult, t0: f64, t1: f64) -> (f64, f64) {
    let (mut s, mut worst, mut k) = (0.0, 0.0f64, 0usize);
    for i in 0..r.len() {
        if r.t[i] < t0 - 1e-12 || r.t[i] > t1 + 1e-12 {
            continue;
        }
        let (p, p_ref) = (r.position.row(i), r.ref_position.row(i));
        let d = ((p[0] - p_ref[0]).powi(2) + (p[1] - p_ref[1]).powi(2) + (p[2] - p_ref[2]).powi(2))
            .sqrt();
        s += d * d;
        worst = worst.max(d);
        k += 1;
    }
    (worst, (s / k as f64).sqrt())
}

/// The paper arm with every link 20 % heavier and its disc (the last body) at 2.5 kg.
fn heavier_paper_arm(task: &Task) -> hfmc_core::Model {
    let n = task.model.dof();
    let mut amounts = vec![
        RelativeAmounts {
            mass: 0.2,
            com: 0.0,
            inertia: 0.2,
        };
        n
    ];
    // the disc: 2 kg → 2.5 kg, scaled uniformly
    amounts[n - 1] = RelativeAmounts {
        mass: 0.25,
        com: 0.0,
        inertia: 0.25,
    };
    let m = perturb_each(&task.model, &amounts).unwrap();
    let disc = m.joints()[n - 1].inertia.mass;
    assert!((disc - 2.5).abs() < 1e-12, "disc {disc} kg");
    m
}

/// The controller's extras of a target-2 run.
#[derive(Clone, Copy, Default)]
struct Extras {
    friction: Option<FrictionCompensation>,
    integral: Option<MotionIntegral>,
    observer: Option<MotionObserver>,
}

fn target2_run(force: ForceKind, extras: Extras, heavier: bool) -> SimResult {
    let task = hfmc_sim::paper::polish_sphere_task(20.0, 1e-2).unwrap();
    let plant = Plant {
        robot: heavier.then(|| heavier_paper_arm(&task)),
        contact: ContactModel::Unilateral,
        friction: 0.3,
        sensor: FtSensorOptions {
            seed: 9,
            ..FtSensorOptions::noise(0.5, 0.01)
        },
        ..Plant::default()
    };
    let options = SimOptions {
        controller: ControllerOptions {
            kp: KP,
            kd: Some(KD),
            force,
            friction_compensation: extras.friction,
            motion_integral: extras.integral,
            motion_observer: extras.observer,
            ..ControllerOptions::default()
        },
        plant: Some(plant),
        control_rate: Some(RATE),
        delay: DELAY,
        ..SimOptions::default()
    };
    simulate(&task, &options).unwrap_or_else(|f| panic!("{f}"))
}

const KP: f64 = 400.0;
const KD: f64 = 40.0;
const RATE: f64 = 1000.0;
const DELAY: usize = 1;

/// The window of both metrics (s): the force window, after the start-up.
const WINDOW: (f64, f64) = (0.5, 3.0);

#[test]
fn target2_paper_run_against_a_heavier_plant_with_friction_and_noise() {
    let pi = || ForceKind::Pi(PiOptions::default());
    let fc = Some(FrictionCompensation::coulomb(0.3));
    // k_i = 10⁴ /s³ with K_P = 400, K_D = 40: s³ + 40 s² + 400 s + 10⁴ is Hurwitz
    // (k_i < K_P K_D = 16000, Routh); measured best of 2000, 5000, 10000, 14000
    let mi = Some(MotionIntegral::new(1e4));
    // the observer's bandwidth from its design rule ω_o h (delay + 1) = 0.5
    // (docs/tasks.md), not fitted to this run: 250 rad/s at 1 kHz with one sample of delay
    let ob = Some(MotionObserver::new(0.5 * RATE / (DELAY + 1) as f64, DELAY));
    let none = Extras::default();
    let both = Extras {
        friction: fc,
        observer: ob,
        ..none
    };
    let runs = [
        (
            "feedforward (38)",
            target2_run(ForceKind::ComputedTorque, none, true),
        ),
        ("PI, default gains", target2_run(pi(), none, true)),
        (
            "PI + friction feedforward",
            target2_run(
                pi(),
                Extras {
                    friction: fc,
                    ..none
                },
                true,
            ),
        ),
        (
            "PI + motion integral",
            target2_run(
                pi(),
                Extras {
                    integral: mi,
                    ..none
                },
                true,
            ),
        ),
        (
            "PI + friction ff + integral",
            target2_run(
                pi(),
                Extras {
                    friction: fc,
                    integral: mi,
                    ..none
                },
                true,
            ),
        ),
        (
            "PI + motion observer",
            target2_run(
                pi(),
                Extras {
                    observer: ob,
                    ..none
                },
                true,
            ),
        ),
        ("PI + friction ff + observer", target2_run(pi(), both, true)),
        // the same controller against the exact model (friction, noise and delay only):
        // what the delay and the sampling leave of the path error
        (
            "PI + friction ff + observer, exact model",
            target2_run(pi(), both, false),
        ),
    ];
    println!(
        "target 2: paper run, plant disc 2.5 kg, links +20 %, μ = 0.3, σ = 0.5 N, 1 kHz, delay 1; \
         errors over [{}, {}] s (path error: max and RMS of |a − a_d|; over [0, 3] s in brackets)",
        WINDOW.0, WINDOW.1
    );
    let mut figures = Vec::new();
    for (name, r) in &runs {
        let (rms, worst) = normal_force_error(r, WINDOW.0, WINDOW.1);
        let (path_max, path_rms) = path_error(r, WINDOW.0, WINDOW.1);
        let (all_max, _) = path_error(r, 0.0, 3.0);
        let lift_offs = r
            .events
            .iter()
            .filter(|e| e.kind == EventKind::LiftOff)
            .count();
        println!(
            "  {name:40} normal force RMS {rms:.3} N, max {worst:.3} N; path max {:.3} mm, \
             RMS {:.3} mm ([0, 3] s: max {:.3} mm); lift-offs {lift_offs}",
            path_max * 1e3,
            path_rms * 1e3,
            all_max * 1e3,
        );
        // where the path error is: its largest value in each quarter second
        let quarters: Vec<String> = (0..12)
            .map(|i| {
                let t0 = 0.25 * i as f64;
                format!("{:.2}", path_error(r, t0, t0 + 0.25).0 * 1e3)
            })
            .collect();
        println!("    path max per 0.25 s (mm): {}", quarters.join(" "));
        figures.push((rms, path_max, lift_offs));
    }
    let (ff, pi, pi_fi, pi_fo) = (figures[0], figures[1], figures[4], figures[6]);
    // the feedforward law keeps the model's error (4.9 N of the disc's weight alone at t = 0)
    assert!(ff.0 > 1.0, "feedforward RMS {}", ff.0);
    // the limits: RMS ≤ 0.5 N with the default gains, no lift-off, for every PI run
    for (i, (name, _)) in runs.iter().enumerate().skip(1) {
        assert!(figures[i].0 <= 0.5, "{name}: RMS {}", figures[i].0);
        assert_eq!(figures[i].2, 0, "{name}: lift-off");
    }
    // friction feedforward and motion integral together cut the PI law's path error but do
    // not reach 1 mm against the heavier arm (the model's error in M_u, C_u u̇ + N_u varies
    // along the path faster than the integral follows)
    assert!(
        pi_fi.1 < 0.5 * pi.1,
        "path error {} m vs {} m",
        pi_fi.1,
        pi.1
    );
    // the goal: ≤ 1 mm with friction compensated, met with the observer
    assert!(
        pi_fo.1 <= 1e-3,
        "path error with friction feedforward and observer {} mm",
        pi_fo.1 * 1e3
    );
    println!(
        "  reach with friction compensated and the motion observer: {:.3} mm (issue's goal 1 mm)",
        pi_fo.1 * 1e3
    );
    // and the modes: no contact loss was detected (no contact_loss option)
    for (_, r) in &runs {
        assert!(r.force_mode.iter().all(|&m| m == 0));
    }
}

const PULL_START: f64 = 1.0;
const PULL_END: f64 = 1.02;

#[test]
fn target3_ur5_recovers_contact_after_a_pull() {
    let Some(task) = common::tasks::ur5_raster_task() else {
        return;
    };
    // 60 N along the tool's z axis, the table's outward normal: away from the surface
    let pull = Arc::new(|t: f64| {
        let f = if (PULL_START..PULL_END).contains(&t) {
            60.0
        } else {
            0.0
        };
        Ok(Vector6::new(0.0, 0.0, f, 0.0, 0.0, 0.0))
    });
    let plant = Plant {
        contact: ContactModel::Unilateral,
        sensor: FtSensorOptions {
            seed: 3,
            ..FtSensorOptions::noise(0.5, 0.01)
        },
        disturbance: Some(pull),
        ..Plant::default()
    };
    let options = SimOptions {
        controller: ControllerOptions {
            force: ForceKind::Pi(PiOptions {
                contact_loss: Some(ContactLoss::default()),
                ..PiOptions::default()
            }),
            ..ControllerOptions::default()
        },
        plant: Some(plant),
        control_rate: Some(1000.0),
        delay: 1,
        t_end: Some(1.6),
        ..SimOptions::default()
    };
    let r = simulate(&task, &options).unwrap_or_else(|f| panic!("{f}"));
    println!("target 3: UR5 raster at 15 N, 60 N pull over [{PULL_START}, {PULL_END}] s");
    for e in &r.events {
        println!(
            "  {:10} t = {:.6} s, normal rate before {:.4} m/s",
            e.kind.name(),
            e.t,
            e.normal_rate_before
        );
    }
    let lift = r
        .events
        .iter()
        .find(|e| e.kind == EventKind::LiftOff)
        .expect("the pull lifts the tool off");
    assert!(
        lift.t >= PULL_START && lift.t < PULL_END + 1e-3,
        "{}",
        lift.t
    );
    let touch = r
        .events
        .iter()
        .rfind(|e| e.kind == EventKind::TouchDown)
        .expect("the tool touches down again");
    let recovery = touch.t - PULL_END;
    let apex = (0..r.len())
        .filter(|&i| r.t[i] >= PULL_START)
        .map(|i| r.gap[i])
        .fold(0.0f64, f64::max);
    // the approach mode, entered and left
    let approach: Vec<f64> = (0..r.len())
        .filter(|&i| r.force_mode[i] == 1)
        .map(|i| r.t[i])
        .collect();
    // the force from the touch-down on
    let peak = (0..r.len())
        .filter(|&i| r.t[i] >= touch.t)
        .map(|i| r.lam.row(i)[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let (rms_after, _) = normal_force_error(&r, touch.t + 0.2, 1.6);
    let (rms_before, _) = normal_force_error(&r, 0.5, PULL_START - 1e-3);
    println!(
        "  lift-off {:.4} s, apex gap {:.3} mm, approach mode {:.3}–{:.3} s, touch-down {:.4} s \
         ({:.1} ms after the pull's end) at {:.4} m/s",
        lift.t,
        apex * 1e3,
        approach.first().copied().unwrap_or(f64::NAN),
        approach.last().copied().unwrap_or(f64::NAN),
        touch.t,
        recovery * 1e3,
        touch.normal_rate_before
    );
    println!(
        "  peak normal force after touch-down {peak:.2} N (limit 30 N); RMS force error before \
         the pull {rms_before:.3} N, from 0.2 s after touch-down on {rms_after:.3} N"
    );
    assert!(!approach.is_empty(), "the approach mode was used");
    assert!(recovery <= 0.2, "recovered {recovery} s after the pull");
    assert!(peak <= 30.0, "force spike {peak} N");
    // the contact holds after the touch-down, the force back at the reference (the noise
    // σ = 0.5 N reaches λ through K_F and K_I: ≈ 0.2 N RMS)
    assert!(r.events.iter().all(|e| e.t <= touch.t + 1e-12));
    assert!(rms_after < 0.5, "{rms_after}");
    assert_eq!(*r.force_mode.last().unwrap(), 0);
}
