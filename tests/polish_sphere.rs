//! The paper's experiment (§11, `specs/polish-sphere.md`) checked on the real run at
//! rtol = atol = 1e-6, against the closed-form solution of the exact-model closed loop.
//!
//! With the exact model and computed torque on both loops the closed loop is
//! `ë_u + K_D ė_u + K_P e_u = 0` and `λ = λ_d`. The run starts on the reference except for
//! the disc's spin: `q(0) = q_d(0)`, `q̇(0) = 0`, `q̇_d(0) = J⁻¹ V_d(0) = 20π e6` (the pose
//! only spins about `z_E`, which is joint 6's axis). Turning joint 6 alone keeps the disc on
//! the sphere, so `q(t) = q_d(t) − φ(t) e6` solves the closed loop for every partition with
//! `φ̈ + K_D φ̇ + K_P φ = 0`, `φ(0) = 0`, `φ̇(0) = 20π`: critically damped with `ω = √10`,
//! `φ(t) = 20π t e^{−ωt}`, and `ω3(t) = 20π − φ̇(t)`.

use std::f64::consts::PI;
use std::sync::OnceLock;

use hfmc::sim::result::SimResult;
use hfmc::sim::scenarios::{ControllerKind, IntegratorKind, PolishSphere};

const OMEGA: f64 = 3.1622776601683795; // √10

fn phi(t: f64) -> f64 {
    20.0 * PI * t * (-OMEGA * t).exp()
}

fn phi_dot(t: f64) -> f64 {
    20.0 * PI * (1.0 - OMEGA * t) * (-OMEGA * t).exp()
}

fn paper_run() -> &'static SimResult {
    static RUN: OnceLock<SimResult> = OnceLock::new();
    RUN.get_or_init(|| PolishSphere::default().run().expect("the paper's run"))
}

fn max_abs(x: impl IntoIterator<Item = f64>) -> f64 {
    x.into_iter().fold(0.0, |a, v| a.max(v.abs()))
}

#[test]
fn the_reference_wrench_is_tracked_identically() {
    let r = paper_run();
    assert_eq!(r.len(), 3001);
    // an algebraic identity of the computed-torque force loop: round-off only
    let dl = max_abs(r.lam.data.iter().zip(&r.lam_ref.data).map(|(a, b)| a - b));
    assert!(dl <= 1e-9, "max |λ − λ_d| = {dl:e}");
    for i in 0..r.len() {
        let f = r.force.row(i);
        let l = r.torque.row(i);
        assert!(
            f[0].abs() <= 1e-9 && f[1].abs() <= 1e-9 && (f[2] - 20.0).abs() <= 1e-9,
            "ρ = {f:?} at t = {}",
            r.t[i]
        );
        assert!(
            max_abs(l.iter().copied()) <= 1e-9,
            "l = {l:?} at t = {}",
            r.t[i]
        );
        assert!(r.cone_margin[i] > 0.0);
    }
}

#[test]
fn the_drift_off_stays_small() {
    let r = paper_run();
    let gap = max_abs(r.gap.iter().copied());
    let angle = max_abs(r.axis_angle.iter().copied());
    assert!(gap < 1e-5, "max gap {gap:e} m");
    assert!(angle < 1e-5, "max axis angle {angle:e} rad");
}

fn closed_form_error(r: &SimResult) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..r.len() {
        let (q, qd) = (r.q.row(i), r.q_ref.row(i));
        for j in 0..6 {
            let expect = qd[j] - if j == 5 { phi(r.t[i]) } else { 0.0 };
            worst = worst.max((q[j] - expect).abs());
        }
    }
    worst
}

#[test]
fn the_run_matches_the_closed_form_solution() {
    let r = paper_run();
    let e = closed_form_error(r);
    assert!(
        e < 1e-4,
        "max joint error against the closed form: {e:e} rad"
    );
    // ω3 = 20π − φ̇ converges to 20π
    for i in 0..r.len() {
        let w3 = r.omega.row(i)[2];
        let expect = 20.0 * PI - phi_dot(r.t[i]);
        assert!(
            (w3 - expect).abs() < 1e-3,
            "ω3({}) = {w3}, closed form {expect}",
            r.t[i]
        );
    }
    let last = r.omega.row(r.len() - 1)[2];
    assert!((last - 20.0 * PI).abs() < 0.05, "ω3(3) = {last}");
}

#[test]
fn the_run_matches_the_closed_form_at_tight_tolerances() {
    let cfg = PolishSphere {
        rtol: 1e-10,
        atol: 1e-10,
        output_dt: 1e-2,
        ..Default::default()
    };
    let r = cfg.run().unwrap();
    let e = closed_form_error(&r);
    assert!(
        e < 1e-8,
        "max joint error against the closed form at 1e-10: {e:e} rad"
    );
}

#[test]
fn e_u_follows_the_analytic_solution_on_each_interval() {
    let r = paper_run();
    let f = r.e_u.width;
    let mut k0 = 0usize;
    let mut worst: f64 = 0.0;
    for i in 0..r.len() {
        if r.partition_index[i] != r.partition_index[k0] {
            k0 = i;
        }
        let dt = r.t[i] - r.t[k0];
        for j in 0..f {
            let (e0, ed0) = (r.e_u.row(k0)[j], r.ed_u.row(k0)[j]);
            let e = (e0 + (ed0 + OMEGA * e0) * dt) * (-OMEGA * dt).exp();
            worst = worst.max((r.e_u.row(i)[j] - e).abs());
        }
    }
    assert!(worst < 1e-4, "e_u off its analytic solution by {worst:e}");
    // and the partition did switch every 0.3 s
    assert_eq!(*r.partition_index.last().unwrap(), 9);
}

/// Largest change of slope across `t` among the columns of `x`: the second-order
/// one-sided derivatives from the samples on each side (their error is O(h² x‴), so a
/// smooth column gives nearly no jump and a kink its full jump).
fn slope_jump(r: &SimResult, x: &hfmc::sim::result::Table, t: f64) -> f64 {
    let i = r.t.iter().position(|&s| (s - t).abs() < 1e-9).unwrap();
    let h = r.t[i + 1] - r.t[i];
    (0..x.width)
        .map(|j| {
            let c = |k: usize| x.row(k)[j];
            let left = (3.0 * c(i) - 4.0 * c(i - 1) + c(i - 2)) / (2.0 * h);
            let right = (-3.0 * c(i) + 4.0 * c(i + 1) - c(i + 2)) / (2.0 * h);
            (right - left).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn torques_superpose_and_only_the_motion_torques_kink_at_the_corners() {
    let r = paper_run();
    for i in 0..r.len() {
        for j in 0..6 {
            let (t, m, f) = (
                r.tau.row(i)[j],
                r.tau_motion.row(i)[j],
                r.tau_force.row(i)[j],
            );
            assert!((t - m - f).abs() <= 1e-12 * t.abs().max(1.0));
        }
    }
    for t in [0.5, 1.0, 1.5, 2.0, 2.5] {
        println!(
            "t = {t}: slope jumps τ_motion {:.4}, τ_force {:.4}",
            slope_jump(r, &r.tau_motion, t),
            slope_jump(r, &r.tau_force, t)
        );
    }
    for corner in [1.0, 2.0] {
        let jm = slope_jump(r, &r.tau_motion, corner);
        let jf = slope_jump(r, &r.tau_force, corner);
        assert!(
            jm > 10.0,
            "τ_motion's slope jumps by only {jm} N·m/s at t = {corner}"
        );
        assert!(
            jf < 1.0,
            "τ_force's slope jumps by {jf} N·m/s at t = {corner}"
        );
    }
    // away from the corners the motion torques are smooth too (the detector is not trivial)
    assert!(slope_jump(r, &r.tau_motion, 1.5) < 1.0);
}

#[test]
fn the_jacobian_keeps_full_rank_along_the_reference() {
    let mut p = PolishSphere::default().prepare().unwrap();
    let (t, s) = p.sigma_min().unwrap();
    println!("σ_min(J) along the reference: {s:.6} at t = {t:.3} s");
    assert!(s >= 0.22, "σ_min(J) = {s} at t = {t}");
}

#[test]
fn augmented_pd_and_rk45_runs_work_the_same_way() {
    for (controller, integrator) in [
        (ControllerKind::AugmentedPd, IntegratorKind::Adams),
        (ControllerKind::ComputedTorque, IntegratorKind::Rk45),
    ] {
        let r = PolishSphere {
            controller,
            integrator,
            ..Default::default()
        }
        .run()
        .unwrap();
        let dl = max_abs(r.lam.data.iter().zip(&r.lam_ref.data).map(|(a, b)| a - b));
        assert!(
            dl <= 1e-9,
            "{controller:?}/{integrator:?}: max |λ − λ_d| = {dl:e}"
        );
        assert!(max_abs(r.gap.iter().copied()) < 1e-5);
        let last = r.omega.row(r.len() - 1)[2];
        assert!(
            (last - 20.0 * PI).abs() < 0.5,
            "{controller:?}: ω3(3) = {last}"
        );
        // the spin error decays from its peak (≈ 20π/(√10 e) ≈ 7.3 rad for computed torque)
        let peak = max_abs(r.e_u.data.iter().copied());
        let e_end = max_abs(r.e_u.row(r.len() - 1).iter().copied());
        assert!(
            e_end < 0.01 * peak,
            "{controller:?}: e_u(3) = {e_end}, peak {peak}"
        );
    }
}

#[test]
fn the_log_has_every_channel_at_every_sample() {
    let r = paper_run();
    let dir = std::env::temp_dir().join(format!("hfmc-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("polish_sphere.mcap");
    r.save_mcap(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        *counts.entry(m.channel.topic.clone()).or_insert(0usize) += 1;
    }
    for topic in [
        "/hfmc/state",
        "/hfmc/reference",
        "/hfmc/torque",
        "/hfmc/contact",
        "/hfmc/tracking",
        "/hfmc/solver",
        "/tf",
    ] {
        assert_eq!(counts.get(topic), Some(&3001), "{topic}: {counts:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_configurations_are_typed_errors() {
    for cfg in [
        PolishSphere {
            rtol: -1.0,
            ..Default::default()
        },
        PolishSphere {
            gamma: f64::NAN,
            ..Default::default()
        },
        PolishSphere {
            t_end: 4.0,
            ..Default::default()
        },
        PolishSphere {
            output_dt: 0.0,
            ..Default::default()
        },
    ] {
        assert!(cfg.run().is_err());
    }
    assert!(ControllerKind::from_name("pid").is_err());
    assert!(IntegratorKind::from_name("euler").is_err());
}

#[test]
fn a_states_only_record_cannot_be_logged() {
    let r = PolishSphere {
        t_end: 0.01,
        recording: hfmc::sim::scenarios::Recording::States,
        ..Default::default()
    }
    .run()
    .unwrap();
    let path = std::env::temp_dir().join(format!("hfmc-states-{}.mcap", std::process::id()));
    assert!(matches!(
        r.save_mcap(&path),
        Err(hfmc::sim::Error::Log { .. })
    ));
    std::fs::remove_file(&path).ok();
}

#[test]
fn the_recorded_reference_pose_is_row_major_and_tangent() {
    let r = paper_run();
    let (a0, radius) = (nalgebra::Vector3::new(1.0, 0.0, 0.2), 0.4);
    for i in (0..r.len()).step_by(50) {
        let rot = r.ref_rotation.row(i);
        // third column of the row-major R_d: the disc axis, along the outward normal
        let z = nalgebra::Vector3::new(rot[2], rot[5], rot[8]);
        let p = r.ref_position.row(i);
        let n = (nalgebra::Vector3::new(p[0], p[1], p[2]) - a0) / radius;
        assert!(
            (z - n).amax() < 1e-12,
            "R_d e3 = {z:?}, normal {n:?} at t = {}",
            r.t[i]
        );
    }
}

#[test]
fn the_paper_run_stays_well_inside_the_default_conditioning_limits() {
    use hfmc::core::constrained::{ConditioningLimits, ConstrainedData, ConstrainedRobot};
    use hfmc::core::constraints::DiscOnSphere;
    let r = paper_run();
    let sys = ConstrainedRobot::with_frame_name(
        hfmc::core::robots::paper_arm(),
        DiscOnSphere::paper(),
        "ee",
    )
    .unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let (mut mass, mut constraint, mut rank) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..r.len() {
        // the run itself went through these updates with the defaults
        sys.update_position(&mut cd, r.q.row(i)).unwrap();
        let c = cd.conditions().unwrap();
        (mass, constraint, rank) = (
            mass.max(c.mass),
            constraint.max(c.constraint),
            rank.max(c.rank),
        );
    }
    println!(
        "max condition estimates along the run: M {mass:.3e}, E_q M⁻¹ E_qᵀ {constraint:.3e}, rank {rank:.3e}"
    );
    let d = ConditioningLimits::default();
    // measured: M 3.09e3, E_q M⁻¹ E_qᵀ 6.03e2, rank 15.7; the bounds are a small factor
    // above these, so that the defaults are shown to leave 6, 9 and 3 decades of room
    assert!(mass < 1e-6 * d.mass, "cond M {mass:e}");
    assert!(
        constraint < 1e-9 * d.constraint,
        "cond E_q M⁻¹ E_qᵀ {constraint:e}"
    );
    assert!(rank < 1e-3 * d.rank, "rank estimate {rank:e}");
}
