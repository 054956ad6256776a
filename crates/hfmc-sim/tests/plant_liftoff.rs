//! Target 1 of issue 9 (the analytic lift-off): a Cartesian robot (prismatic x, y, z) with
//! its tool point on the plane z = 0, gravity on, commanded 20 N, then −5 N for 0.2 s,
//! then 20 N again, under 1 kHz sampled control and a unilateral contact. The feedforward
//! force law gives τ_z = m_z g − λ_d on this robot (M diagonal, E_q = e_z), so in flight
//! z̈ = −λ_d / m_z exactly: the tool rises with 5/m_z from the sample where −5 N starts,
//! falls with 20/m_z from the sample where 20 N is back, and touches down at the root of
//! a quadratic. Lift-off time, touch-down time and velocity are compared with that closed
//! form, and the contact's own invariants (λ_n ≥ 0 in contact, no penetration) are checked.

use crate::common;

use common::cartesian::task as cartesian_task;
use hfmc_sim::plant::{ContactModel, EventKind, Plant};
use hfmc_sim::simulate::{IntegratorKind, SimOptions, simulate};
use hfmc_sim::task::Task;
use nalgebra::Vector3;

const T_PULL: f64 = 0.3;
const T_PUSH: f64 = 0.5;
const RATE: f64 = 1000.0;

fn task() -> Task {
    cartesian_task(Vector3::new(0.04, 0.02, 0.0), T_PULL..T_PUSH)
}

#[test]
fn lift_off_flight_and_touch_down_match_the_closed_form() {
    let task = task();
    let m_z = 1.5;
    let g = 9.81;
    assert!((task.model.gravity().z + g).abs() < 1e-12);
    let plant = Plant {
        contact: ContactModel::Unilateral,
        ..Plant::default()
    };
    let options = SimOptions {
        plant: Some(plant),
        control_rate: Some(RATE),
        // tight tolerances: the closed form is compared to 1e-6 (s, m/s); the flight is a
        // polynomial the integrators follow to round-off, what remains is the tolerance
        // of the constrained phase and of the event location (1e-10 s)
        rtol: 1e-10,
        atol: 1e-12,
        t_end: Some(1.0),
        ..SimOptions::default()
    };
    let r = simulate(&task, &options).unwrap();
    // the samples where the commanded force switches (k·h, as the loop computes them)
    let h = 1.0 / RATE;
    let sample_at = |t: f64| (0..).map(|k| k as f64 * h).find(|&tk| tk >= t).unwrap();
    let t1 = sample_at(T_PULL);
    let t2 = sample_at(T_PUSH);
    // closed form
    let a1 = 5.0 / m_z;
    let a2 = 20.0 / m_z;
    let dt = t2 - t1;
    let (z2, v2) = (0.5 * a1 * dt * dt, a1 * dt);
    let s = (v2 + (v2 * v2 + 2.0 * a2 * z2).sqrt()) / a2;
    let t_td = t2 + s;
    let v_td = v2 - a2 * s;
    println!("events: {:?}", r.events);
    assert_eq!(r.events.len(), 2, "{:?}", r.events);
    let (lo, td) = (r.events[0], r.events[1]);
    assert_eq!(lo.kind, EventKind::LiftOff);
    assert_eq!(td.kind, EventKind::TouchDown);
    println!(
        "lift-off  t = {:.12} s (closed form {t1:.12}, error {:.2e})",
        lo.t,
        (lo.t - t1).abs()
    );
    println!(
        "touch-down t = {:.12} s (closed form {t_td:.12}, error {:.2e})",
        td.t,
        (td.t - t_td).abs()
    );
    println!(
        "touch-down velocity {:.12} m/s (closed form {v_td:.12}, error {:.2e})",
        td.normal_rate_before,
        (td.normal_rate_before - v_td).abs()
    );
    println!(
        "flight {:.9} s, apex {:.9} m",
        td.t - lo.t,
        z2 + v2 * v2 / (2.0 * a2)
    );
    assert!((lo.t - t1).abs() < 1e-6);
    assert!((td.t - t_td).abs() < 1e-6);
    assert!((td.normal_rate_before - v_td).abs() < 1e-6);
    // plastic impact: the normal velocity vanishes
    assert!(td.normal_rate_after.abs() < 1e-9);
    // the flight itself: z on the output grid against the closed form
    let mut worst_z = 0.0f64;
    let mut worst_lambda = f64::INFINITY;
    let mut worst_gap = f64::INFINITY;
    for i in 0..r.len() {
        let t = r.t[i];
        let z = r.q.row(i)[2];
        let expected = if t <= t1 {
            0.0
        } else if t <= t2 {
            0.5 * a1 * (t - t1).powi(2)
        } else if t <= t_td {
            z2 + v2 * (t - t2) - 0.5 * a2 * (t - t2).powi(2)
        } else {
            0.0
        };
        worst_z = worst_z.max((z - expected).abs());
        let in_contact = r.contact_state[i] == 1;
        // recorded after the sample at which the tool lifts off (an output time within
        // 1e-12 s of a sample counts as on it)
        assert_eq!(
            in_contact,
            t < lo.t - 1e-12 || t >= td.t,
            "contact state at t = {t}"
        );
        if in_contact {
            worst_lambda = worst_lambda.min(r.force.row(i)[2]);
        }
        worst_gap = worst_gap.min(r.gap[i]);
    }
    println!("worst |z − z_closed form| {worst_z:.2e} m");
    println!("smallest λ_n in contact {worst_lambda:.6} N, smallest gap {worst_gap:.2e} m");
    assert!(worst_z < 1e-6);
    assert!(worst_lambda >= -1e-9);
    assert!(worst_gap >= -1e-9);
    // back on the surface the commanded 20 N holds again
    let last = r.len() - 1;
    assert!((r.force.row(last)[2] - 20.0).abs() < 1e-6);
}

#[test]
fn bilateral_contact_pulls_the_tool_with_the_surface() {
    // the same run with the paper's bilateral contact: no event, λ_n = −5 N held
    let task = task();
    let options = SimOptions {
        plant: Some(Plant::default()),
        control_rate: Some(RATE),
        t_end: Some(0.4),
        ..SimOptions::default()
    };
    let r = simulate(&task, &options).unwrap();
    assert!(r.events.is_empty());
    assert!(r.contact_state.iter().all(|&c| c == 1));
    let i = r.t.iter().position(|&t| t > 0.35).unwrap();
    assert!(
        (r.force.row(i)[2] + 5.0).abs() < 1e-6,
        "{}",
        r.force.row(i)[2]
    );
}

#[test]
fn the_paper_run_on_a_realistic_plant_keeps_contact_and_slides_with_coulomb_friction() {
    // target 4's run (the criterion bench `simulate/polish_sphere_realistic`, integrated
    // with Rk23): unilateral contact, μ = 0.3, 1 kHz sampled control, the paper's gains;
    // with Rk23 and with Adams at the default tolerances, each within 1e-6 rad of a run at
    // 1e-10 (Dormand–Prince)
    let cfg = hfmc_sim::scenarios::PolishSphere::default();
    let (task, mut options) = cfg.task().unwrap();
    options.plant = Some(Plant {
        contact: ContactModel::Unilateral,
        friction: 0.3,
        ..Plant::default()
    });
    options.control_rate = Some(RATE);
    let tight = simulate(
        &task,
        &SimOptions {
            integrator: IntegratorKind::Rk45,
            rtol: 1e-10,
            atol: 1e-10,
            ..options.clone()
        },
    )
    .unwrap();
    for integrator in [IntegratorKind::Rk23, IntegratorKind::Adams] {
        let r = simulate(
            &task,
            &SimOptions {
                integrator,
                ..options.clone()
            },
        )
        .unwrap();
        let dq =
            r.q.data
                .iter()
                .zip(&tight.q.data)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
        println!(
            "realistic paper run, {}: {} steps, {} rhs, {} restarts, max |q − q_tight| = \
             {dq:.2e} rad, events {:?}, cone {:?}",
            integrator.name(),
            r.stats.steps,
            r.stats.rhs_evals,
            r.stats.restarts,
            r.events,
            r.cone_check
        );
        assert!(dq < 1e-6, "{}: {dq:e} rad", integrator.name());
        realistic_run_checks(&r);
    }
}

fn realistic_run_checks(r: &hfmc_sim::result::SimResult) {
    assert!(r.events.is_empty(), "{:?}", r.events);
    assert!(r.contact_state.iter().all(|&c| c == 1));
    // one check per control sample (3000 of them, t = 0 included)
    assert_eq!(r.cone_check.samples, 3000);
    // while sliding well above v_s = 1e-3 m/s the friction force is μ λ_n (to the
    // regularisation, v/√(v² + v_s²) ≥ 1 − 5e-5 at 0.1 m/s)
    let mut checked = 0;
    for i in 0..r.len() {
        let f = r.friction_force.row(i);
        let fnorm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        let lam_n = r.force.row(i)[2];
        let t = r.t[i];
        if t > 0.2 && t < 0.8 {
            assert!(
                (fnorm - 0.3 * lam_n).abs() < 1e-3 * lam_n,
                "t = {t}: |f_t| = {fnorm}, λ_n = {lam_n}"
            );
            assert!(f[2].abs() < 1e-9);
            checked += 1;
        }
    }
    assert!(checked > 500);
}
