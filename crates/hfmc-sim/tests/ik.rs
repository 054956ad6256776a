//! Tests of the inverse kinematics and of the joint reference of the polishing scenario
//! (`docs/polish-sphere.md` §3).

use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::OnceLock;
use std::time::Instant;

use hfmc_core::algorithms::{frame_jacobian, frame_jdot_qdot, frame_pose};
use hfmc_core::model::{Joint, JointKind};
use hfmc_core::robots::{PAPER_ARM_LENGTHS, paper_arm, paper_arm_wrist_rotation};
use hfmc_core::spatial::{Inertia, Motion, Se3, axis_angle};
use hfmc_core::{Data, Model, ModelBuilder};
use hfmc_sim::Error;
use hfmc_sim::ik::{
    ContinuationOptions, IkOptions, IkSolver, JointSample, JointTrajectory, JointTrajectoryOptions,
    paper_arm_branch, paper_arm_branch_solution, paper_arm_initial_guess, paper_polish_trajectory,
    pose_error, se3_exp, se3_log, so3_log, wrap_angle,
};
use hfmc_sim::reference::{PolishSphereReference, PoseReference};
use nalgebra::{DVector, Matrix3, Vector3, Vector6};

/// Allocations so far on this thread (the suite's counting global allocator).
fn allocations() -> usize {
    crate::counting_alloc::count()
}

// ---------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------

/// xorshift64*: deterministic pseudo-random numbers without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    fn unit(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

/// The full pose mismatch: `|ΔR|_F + |Δa|`.
fn pose_distance(a: &Se3, b: &Se3) -> f64 {
    (a.rot - b.rot).norm() + (a.trans - b.trans).norm()
}

/// The paper's trajectory, built once for all tests of this binary.
fn trajectory() -> &'static std::sync::Mutex<JointTrajectory<PolishSphereReference>> {
    static T: OnceLock<std::sync::Mutex<JointTrajectory<PolishSphereReference>>> = OnceLock::new();
    T.get_or_init(|| {
        let start = Instant::now();
        let t = paper_polish_trajectory(&JointTrajectoryOptions::default()).unwrap();
        println!(
            "JointTrajectory construction (grid of {} points): {:.3} s",
            t.grid_times().len(),
            start.elapsed().as_secs_f64()
        );
        std::sync::Mutex::new(t)
    })
}

/// A random serial chain of `n` revolute/prismatic joints with frame `tool`.
fn random_chain(rng: &mut Rng, n: usize, prismatic: bool) -> Model {
    let mut b = ModelBuilder::new("random");
    b.add_frame("base", None, Se3::identity()).unwrap();
    for i in 0..n {
        let placement = Se3::new(
            axis_angle(&rng.unit(), rng.uniform(-PI, PI)),
            Vector3::new(
                rng.uniform(-0.4, 0.4),
                rng.uniform(-0.4, 0.4),
                rng.uniform(0.05, 0.4),
            ),
        );
        let kind = if prismatic && i == 1 {
            JointKind::Prismatic
        } else {
            JointKind::Continuous
        };
        let j = b
            .add_joint(Joint {
                name: format!("j{i}"),
                body_name: format!("l{i}"),
                parent: if i == 0 { None } else { Some(i - 1) },
                parent_from_joint: placement,
                kind,
                axis: rng.unit(),
                inertia: Inertia::new(1.0, Vector3::zeros(), Matrix3::identity() * 0.01),
                limits: None,
            })
            .unwrap();
        b.add_frame(format!("l{i}"), Some(j), Se3::identity())
            .unwrap();
    }
    let tool = Se3::new(axis_angle(&rng.unit(), 0.7), Vector3::new(0.1, -0.05, 0.2));
    b.add_frame("tool", Some(n - 1), tool).unwrap();
    b.build().unwrap()
}

/// The closed-form IK of the paper arm on the spec's branch (spherical wrist: the wrist
/// centre is the `ee` origin): q1 from the wrist direction, (q2, q3) from the planar
/// two-link problem with the elbow up (`sin q3 > 0`), (q4, q5, q6) as x-y-z Euler angles of
/// `(R_03 W)ᵀ R_d` with `q5 ∈ [−π/2, π/2]`.
fn paper_arm_closed_form(target: &Se3) -> [f64; 6] {
    let [l1, l2, l3] = PAPER_ARM_LENGTHS;
    let w = target.trans;
    let q1 = w.y.atan2(w.x);
    let x = w.x.hypot(w.y);
    let y = -(w.z - l1);
    let c3 = (x * x + y * y - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
    let q3 = c3.acos();
    let q2 = y.atan2(x) - (l3 * q3.sin()).atan2(l2 + l3 * q3.cos());
    let r03 = axis_angle(&Vector3::z(), q1) * axis_angle(&Vector3::y(), q2 + q3);
    let m = (r03 * paper_arm_wrist_rotation()).transpose() * target.rot;
    let q5 = m[(0, 2)].clamp(-1.0, 1.0).asin();
    let q4 = (-m[(1, 2)]).atan2(m[(2, 2)]);
    let q6 = (-m[(0, 1)]).atan2(m[(0, 0)]);
    [q1, q2, q3, q4, q5, q6]
}

// ---------------------------------------------------------------------------------------
// SE(3) log / exp
// ---------------------------------------------------------------------------------------

#[test]
fn se3_log_inverts_exp_including_near_zero_and_pi() {
    let mut rng = Rng(7);
    let mut angles = vec![
        0.0,
        1e-12,
        1e-8,
        1e-4,
        9.9e-3,
        1.01e-2,
        0.5,
        2.0,
        2.3,
        2.5,
        PI - 1e-3,
        PI - 1e-7,
    ];
    for _ in 0..200 {
        angles.push(rng.uniform(0.0, PI - 1e-9));
    }
    for theta in angles {
        let u = rng.unit();
        let xi = Motion::new(
            Vector3::new(
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
            ),
            u * theta,
        );
        let g = se3_exp(&xi);
        assert!((g.rot.transpose() * g.rot - Matrix3::identity()).norm() < 1e-14);
        assert!((g.rot - axis_angle(&u, theta)).norm() < 1e-14);
        let back = se3_log(&g);
        let err = (back - xi).to_vector().norm();
        let tol = if theta > PI - 1e-6 { 1e-7 } else { 1e-12 };
        assert!(err < tol, "θ = {theta:e}: |log(exp ξ) − ξ| = {err:e}");
        assert!(pose_distance(&se3_exp(&back), &g) < 1e-13, "θ = {theta:e}");
    }
    // exactly π: the axis up to sign
    let w = so3_log(&axis_angle(&Vector3::new(0.0, 0.6, 0.8), PI));
    assert!((w.norm() - PI).abs() < 1e-12);
    assert!(
        (w / PI - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-8
            || (w / PI + Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-8
    );
    // the pose error carries current to target
    let a = se3_exp(&Motion::new(
        Vector3::new(0.1, 0.2, 0.3),
        Vector3::new(0.3, -0.2, 1.0),
    ));
    let b = se3_exp(&Motion::new(
        Vector3::new(-0.4, 0.0, 0.5),
        Vector3::new(-1.0, 0.5, 0.2),
    ));
    let e = pose_error(&a, &b);
    assert!(pose_distance(&a.compose(&se3_exp(&e)), &b) < 1e-14);
}

// ---------------------------------------------------------------------------------------
// The solver
// ---------------------------------------------------------------------------------------

#[test]
fn paper_arm_ik_on_random_reachable_poses() {
    let arm = paper_arm();
    let mut solver = IkSolver::for_frame(&arm, "ee", IkOptions::default()).unwrap();
    let mut data = Data::new(&arm);
    let ee = arm.frame_id("ee").unwrap();
    let mut rng = Rng(42);
    let mut worst: f64 = 0.0;
    let mut iters = 0;
    let cases = 300;
    for _ in 0..cases {
        let q_true: Vec<f64> = (0..6).map(|_| rng.uniform(-PI, PI)).collect();
        let target = frame_pose(&arm, &mut data, &q_true, ee).unwrap();
        let mut q: Vec<f64> = q_true.iter().map(|x| x + rng.uniform(-0.5, 0.5)).collect();
        let rep = solver.solve(&target, &mut q).unwrap();
        iters += rep.iterations;
        assert!(rep.residual <= 1e-13);
        let got = frame_pose(&arm, &mut data, &q, ee).unwrap();
        let d = pose_distance(&got, &target);
        worst = worst.max(d);
        assert!(d < 1e-12, "pose mismatch {d:e}");
    }
    println!(
        "paper arm, {cases} random reachable poses (seeds ±0.5 rad): max pose mismatch {worst:e}, \
         mean {:.1} iterations",
        iters as f64 / cases as f64
    );
}

#[test]
fn paper_arm_ik_from_the_seed_grid_reaches_random_poses() {
    // fully random targets, no seed near the answer: multi-start (any branch)
    let arm = paper_arm();
    let mut solver = IkSolver::for_frame(&arm, "ee", IkOptions::default()).unwrap();
    let mut data = Data::new(&arm);
    let ee = arm.frame_id("ee").unwrap();
    let mut rng = Rng(3);
    let seeds = hfmc_sim::ik::paper_arm_seed_grid();
    for _ in 0..5 {
        let q_true: Vec<f64> = (0..6).map(|_| rng.uniform(-PI, PI)).collect();
        let target = frame_pose(&arm, &mut data, &q_true, ee).unwrap();
        let m = solver
            .solve_multistart(&target, seeds.iter(), "any", |_| true)
            .unwrap();
        let got = frame_pose(&arm, &mut data, m.q.as_slice(), ee).unwrap();
        assert!(pose_distance(&got, &target) < 1e-12);
        // a 6R arm with a spherical wrist has 8 solutions
        assert!(m.converged > 0 && m.distinct <= 8, "{m:?}");
    }
}

#[test]
fn ik_on_random_other_robots_converges() {
    let mut rng = Rng(1234);
    for (n, prismatic) in [
        (6, false),
        (6, true),
        (7, false),
        (9, false),
        (4, false),
        (3, true),
    ] {
        for case in 0..4 {
            let model = random_chain(&mut rng, n, prismatic);
            let tool = model.frame_id("tool").unwrap();
            let mut solver = IkSolver::new(&model, tool, IkOptions::default()).unwrap();
            let mut data = Data::new(&model);
            for _ in 0..25 {
                let q_true: Vec<f64> = (0..n).map(|_| rng.uniform(-PI, PI)).collect();
                let target = frame_pose(&model, &mut data, &q_true, tool).unwrap();
                let mut q: Vec<f64> = q_true.iter().map(|x| x + rng.uniform(-0.3, 0.3)).collect();
                match solver.solve(&target, &mut q) {
                    Ok(_) => {}
                    Err(e) => panic!("n = {n}, chain {case}: {e}"),
                }
                let got = frame_pose(&model, &mut data, &q, tool).unwrap();
                assert!(pose_distance(&got, &target) < 1e-12, "n = {n}");
                // rates: J q̇ = V (reachable V for n < 6: V = J q̇_true)
                let qd_true: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
                let j = frame_jacobian(&model, &mut data, &q, tool).unwrap().clone();
                let v = &j * DVector::from_column_slice(&qd_true);
                let a = Motion::from_vector(&Vector6::new(0.3, -0.1, 0.2, 0.5, 0.4, -0.6));
                let (mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n]);
                let twist = Motion::from_vector(&Vector6::from_column_slice(v.as_slice()));
                if n < 6 {
                    solver
                        .joint_rates(&q, &twist, &Motion::zero(), &mut qd, &mut qdd)
                        .unwrap();
                } else {
                    solver
                        .joint_rates(&q, &twist, &a, &mut qd, &mut qdd)
                        .unwrap();
                }
                let jqd = &j * DVector::from_column_slice(&qd);
                assert!(
                    (jqd - v).norm() < 1e-10 * (1.0 + v.norm()),
                    "n = {n}: J q̇ ≠ V"
                );
                if n >= 6 {
                    let jd = frame_jdot_qdot(&model, &mut data, &q, &qd, tool).unwrap();
                    let lhs = &j * DVector::from_column_slice(&qdd)
                        + DVector::from_column_slice(jd.as_slice());
                    let rhs = DVector::from_column_slice(a.to_vector().as_slice());
                    assert!((lhs - rhs).norm() < 1e-9, "n = {n}: J q̈ + J̇ q̇ ≠ V̇");
                }
                if n > 6 {
                    // minimum norm: q̇ ⟂ null(J), i.e. q̇ ∈ range(Jᵀ)
                    let jt = j.transpose();
                    let proj = &jt
                        * (&j * &jt).try_inverse().unwrap()
                        * &j
                        * DVector::from_column_slice(&qd);
                    assert!((proj - DVector::from_column_slice(&qd)).norm() < 1e-9);
                }
                assert!(solver.sigma_min(&q).unwrap() >= 0.0);
            }
        }
    }
}

#[test]
fn sigma_min_agrees_with_the_svd() {
    let mut rng = Rng(99);
    for n in [3, 6, 8] {
        let model = random_chain(&mut rng, n, false);
        let tool = model.frame_id("tool").unwrap();
        let mut solver = IkSolver::new(&model, tool, IkOptions::default()).unwrap();
        let mut data = Data::new(&model);
        for _ in 0..10 {
            let q: Vec<f64> = (0..n).map(|_| rng.uniform(-PI, PI)).collect();
            let j = frame_jacobian(&model, &mut data, &q, tool).unwrap().clone();
            let svd = nalgebra::DMatrix::from_fn(6, n, |r, c| j[(r, c)]).singular_values();
            let expect = svd.min();
            let got = solver.sigma_min(&q).unwrap();
            assert!(
                (got - expect).abs() < 1e-9 * (1.0 + expect),
                "n = {n}: {got} vs {expect}"
            );
        }
    }
}

#[test]
fn unreachable_target_is_a_typed_error() {
    let arm = paper_arm();
    let mut solver = IkSolver::for_frame(&arm, "ee", IkOptions::default()).unwrap();
    let far = Se3::new(Matrix3::identity(), Vector3::new(3.0, 0.0, 0.5));
    let mut q = vec![0.1, 0.2, 0.3, 0.1, 0.2, 0.3];
    match solver.solve(&far, &mut q) {
        Err(Error::IkNotConverged {
            residual,
            tolerance,
            iterations,
            reason,
        }) => {
            println!(
                "unreachable target: residual {residual:.6}, {iterations} iterations ({reason})"
            );
            assert!(residual > 1.0, "residual {residual}");
            assert_eq!(tolerance, 1e-13);
            assert!(iterations > 0 && iterations <= 500);
            // q holds the best iterate: the arm stretched towards the target
            assert!(q.iter().all(|x| x.is_finite()));
            let reach = solver.pose(&q).unwrap().trans - Vector3::new(0.0, 0.0, 0.2);
            assert!(
                (reach.norm() - 1.2364).abs() < 1e-3,
                "reach {}",
                reach.norm()
            );
        }
        other => panic!("expected IkNotConverged, got {other:?}"),
    }
    // an iteration limit is reported as such
    solver
        .set_options(IkOptions {
            max_iterations: 1,
            ..IkOptions::default()
        })
        .unwrap();
    let target = solver.pose(&[0.5, -0.3, 1.0, 0.2, 0.1, -0.4]).unwrap();
    let mut q = vec![0.0; 6];
    assert!(matches!(
        solver.solve(&target, &mut q),
        Err(Error::IkNotConverged { iterations: 1, .. })
    ));
    // bad inputs
    let mut short = vec![0.0; 5];
    assert!(matches!(
        solver.solve(&target, &mut short),
        Err(Error::Core(hfmc_core::Error::DimensionMismatch { .. }))
    ));
    let mut nan = vec![0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0];
    assert!(matches!(
        solver.solve(&target, &mut nan),
        Err(Error::Core(hfmc_core::Error::NonFiniteInput { .. }))
    ));
    assert!(IkSolver::for_frame(&arm, "nope", IkOptions::default()).is_err());
    assert!(
        IkSolver::for_frame(
            &arm,
            "ee",
            IkOptions {
                tolerance: 0.0,
                ..IkOptions::default()
            }
        )
        .is_err()
    );
}

// ---------------------------------------------------------------------------------------
// The paper arm's branch and q_d(0)
// ---------------------------------------------------------------------------------------

#[test]
fn initial_configuration_is_on_the_branch_and_matches_the_closed_form() {
    let arm = paper_arm();
    let ee = arm.frame_id("ee").unwrap();
    let mut data = Data::new(&arm);
    let reference = PolishSphereReference::paper();
    let target = reference.eval(0.0).unwrap().pose;
    let mut solver = IkSolver::new(&arm, ee, IkOptions::default()).unwrap();
    let start = Instant::now();
    let m = paper_arm_branch_solution(&mut solver, &target).unwrap();
    println!(
        "branch search: {} seeds, {} converged, {} on the branch, {} distinct ({:.3} s)",
        m.tried,
        m.converged,
        m.accepted,
        m.distinct,
        start.elapsed().as_secs_f64()
    );
    assert_eq!(m.distinct, 1, "the branch conditions must determine q_d(0)");
    let q0 = m.q.clone();
    println!(
        "q_d(0) = [{}]",
        q0.iter()
            .map(|x| format!("{x:.12}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    assert!(q0.iter().all(|&x| x > -PI && x <= PI));
    let b = paper_arm_branch(&arm, &mut data, q0.as_slice()).unwrap();
    assert!(b.holds(), "{b:?}");
    assert!(b.wrist_reach > 0.0);
    // elbow above ⇔ sin q3 > 0 (wrist in front of the shoulder)
    assert!(q0[2].sin() > 0.0);
    let got = frame_pose(&arm, &mut data, q0.as_slice(), ee).unwrap();
    assert!(pose_distance(&got, &target) < 1e-12);
    let closed = paper_arm_closed_form(&target);
    for i in 0..6 {
        assert!(
            wrap_angle(q0[i] - closed[i]).abs() < 1e-10,
            "q{}: {} vs {}",
            i + 1,
            q0[i],
            closed[i]
        );
    }
    assert_eq!(paper_arm_initial_guess().unwrap(), q0);
    // the elbow-down solution (q2, q3 mirrored about the shoulder–wrist line) reaches the
    // same wrist centre and is rejected by the elbow test
    let [_, l2, l3] = PAPER_ARM_LENGTHS;
    let mut elbow_down = q0.clone();
    elbow_down[2] = -q0[2];
    elbow_down[1] = q0[1] + 2.0 * (l3 * q0[2].sin()).atan2(l2 + l3 * q0[2].cos());
    let wd = frame_pose(&arm, &mut data, elbow_down.as_slice(), ee)
        .unwrap()
        .trans;
    assert!((wd - target.trans).norm() < 1e-12);
    let bd = paper_arm_branch(&arm, &mut data, elbow_down.as_slice()).unwrap();
    assert!(bd.elbow_height < 0.0 && !bd.holds(), "{bd:?}");
    assert!((bd.elbow_height + b.elbow_height).abs() < 1e-12);
}

// ---------------------------------------------------------------------------------------
// The joint reference along the path
// ---------------------------------------------------------------------------------------

/// Every 1 ms on [0, 3], plus points between the grid nodes.
fn path_times() -> Vec<f64> {
    let mut ts: Vec<f64> = (0..=3000).map(|k| k as f64 * 1e-3).collect();
    ts.extend((0..3000).map(|k| (k as f64 + 0.371) * 1e-3));
    ts.sort_by(f64::total_cmp);
    ts
}

#[test]
fn joint_reference_along_the_path_meets_the_spec() {
    let mut traj = trajectory().lock().unwrap();
    let arm = paper_arm();
    let ee = arm.frame_id("ee").unwrap();
    let mut data = Data::new(&arm);
    let reference = PolishSphereReference::paper();
    let mut s = traj.new_sample();
    let (mut min_sigma, mut t_sigma) = (f64::INFINITY, 0.0);
    let (mut min_cos5, mut t_cos5) = (f64::INFINITY, 0.0);
    let mut min_elbow = f64::INFINITY;
    let (mut max_q1, mut max_q5) = (0.0f64, 0.0f64);
    let mut worst_pose: f64 = 0.0;
    let mut worst_v: f64 = 0.0;
    let mut worst_a: f64 = 0.0;
    let mut max_iter = 0;
    for t in path_times() {
        let sigma = traj.sigma_min_at(t, &mut s).unwrap();
        if sigma < min_sigma {
            (min_sigma, t_sigma) = (sigma, t);
        }
        let q = s.q.as_slice();
        let c5 = q[4].cos().abs();
        if c5 < min_cos5 {
            (min_cos5, t_cos5) = (c5, t);
        }
        let b = paper_arm_branch(&arm, &mut data, q).unwrap();
        assert!(b.holds(), "t = {t}: off the branch {b:?}");
        min_elbow = min_elbow.min(b.elbow_height);
        max_q1 = max_q1.max(q[0].abs());
        max_q5 = max_q5.max(q[4].abs());
        max_iter = max_iter.max(s.iterations);
        let p = reference.eval(t).unwrap();
        let got = frame_pose(&arm, &mut data, q, ee).unwrap();
        worst_pose = worst_pose.max(pose_distance(&got, &p.pose));
        let j = frame_jacobian(&arm, &mut data, q, ee).unwrap().clone();
        let v = &j * &s.qd;
        let dv = (v - DVector::from_column_slice(p.twist.to_vector().as_slice())).norm();
        worst_v = worst_v.max(dv);
        let jd = frame_jdot_qdot(&arm, &mut data, q, s.qd.as_slice(), ee).unwrap();
        let acc = &j * &s.qdd + DVector::from_column_slice(jd.as_slice());
        let da = (acc - DVector::from_column_slice(p.twist_dot.to_vector().as_slice())).norm();
        worst_a = worst_a.max(da);
    }
    let (tg, sg) = traj.min_sigma();
    println!(
        "along [0, 3] every 0.5 ms or so ({} samples):",
        path_times().len()
    );
    println!("  min σ_min(J) = {min_sigma:.6} at t = {t_sigma:.4} s (grid: {sg:.6} at {tg:.3} s)");
    println!(
        "  min |cos q5| = {min_cos5:.12} (2/3 = {:.12}) at t = {t_cos5:.4} s (max |q5| = {max_q5:.6} rad)",
        2.0 / 3.0
    );
    println!("  min elbow height = {min_elbow:.6} m, max |q1| = {max_q1:.6} rad");
    println!(
        "  max pose mismatch {worst_pose:e}, max |J q̇ − V| {worst_v:e}, max |J q̈ + J̇ q̇ − V̇| {worst_a:e}"
    );
    println!("  max Newton iterations per evaluation: {max_iter}");
    assert!(worst_pose < 1e-12, "pose mismatch {worst_pose:e}");
    assert!(worst_v < 1e-11, "|J q̇ − V| = {worst_v:e}");
    assert!(worst_a < 1e-9, "|J q̈ + J̇ q̇ − V̇| = {worst_a:e}");
    assert!(
        min_sigma >= 0.22,
        "spec §3: σ_min(J) ≥ 0.22 violated: {min_sigma} at t = {t_sigma}"
    );
    assert!(
        min_cos5 >= 2.0 / 3.0,
        "spec §3: |cos q5| ≥ 2/3 violated: {min_cos5} at t = {t_cos5}"
    );
}

#[test]
fn joint_reference_is_continuous_and_differentiable() {
    let mut traj = trajectory().lock().unwrap();
    let n = 6;
    let mut s = traj.new_sample();
    let mut prev: Option<JointSample> = None;
    let mut max_jump = [0.0f64; 6];
    let mut max_rate = [0.0f64; 6];
    for k in 0..=3000 {
        let t = k as f64 * 1e-3;
        traj.eval_into(t, &mut s).unwrap();
        for (m, x) in max_rate.iter_mut().zip(s.qd.iter()) {
            *m = m.max(x.abs());
        }
        if let Some(p) = &prev {
            for (i, m) in max_jump.iter_mut().enumerate() {
                *m = m.max((s.q[i] - p.q[i]).abs());
            }
        }
        prev = Some(s.clone());
    }
    println!("max |Δq| between 1 ms samples: {max_jump:.5?}");
    println!("max |q̇_d|: {max_rate:.4?}");
    for i in 0..n {
        // no jumps: the change over 1 ms is bounded by the largest rate
        assert!(
            max_jump[i] <= max_rate[i] * 1e-3 * 1.001 + 1e-12,
            "q{} jumps",
            i + 1
        );
    }
    // q6 unwrapped: the spin adds 2π·10 rad/s
    let q_end = traj.eval(3.0).unwrap().q;
    let q_start = traj.eval(0.0).unwrap().q;
    let turns = (q_end[5] - q_start[5]) / (2.0 * PI);
    println!(
        "q6(3) − q6(0) = {:.6} turns; q_d(3) = {:.9?}",
        turns,
        q_end.as_slice()
    );
    assert!(turns > 29.0 && turns < 31.0);
    // q̇_d = d/dt q_d and q̈_d = d/dt q̇_d (central differences, away from the corners)
    let mut worst_qd: f64 = 0.0;
    let mut worst_qdd: f64 = 0.0;
    let h = 1e-5;
    for k in 1..300 {
        let t = k as f64 * 0.01 + 0.0037;
        if [1.0, 2.0].iter().any(|c: &f64| (t - c).abs() < 2.0 * h) {
            continue;
        }
        let (a, b, c) = (
            traj.eval(t - h).unwrap(),
            traj.eval(t).unwrap(),
            traj.eval(t + h).unwrap(),
        );
        let fd = (&c.q - &a.q) / (2.0 * h);
        let fdd = (&c.qd - &a.qd) / (2.0 * h);
        worst_qd = worst_qd.max((fd - &b.qd).amax());
        worst_qdd = worst_qdd.max((fdd - &b.qdd).amax());
    }
    println!("max |q̇_d − FD(q_d)| = {worst_qd:e}, max |q̈_d − FD(q̇_d)| = {worst_qdd:e}");
    assert!(worst_qd < 1e-6, "{worst_qd:e}");
    assert!(worst_qdd < 1e-4, "{worst_qdd:e}");
    // across the corners: continuous (C²)
    for tc in [1.0, 2.0] {
        // over 2δ q6 moves by about 2δ·63 rad/s
        let (a, b) = (
            traj.eval(tc - 1e-12).unwrap(),
            traj.eval(tc + 1e-12).unwrap(),
        );
        assert!((&a.q - &b.q).amax() < 1e-9, "t = {tc}");
        assert!((&a.qd - &b.qd).amax() < 1e-9, "t = {tc}");
        assert!((&a.qdd - &b.qdd).amax() < 1e-8, "t = {tc}");
    }
}

#[test]
fn evaluation_is_the_ik_solution_not_an_interpolant() {
    let mut traj = trajectory().lock().unwrap();
    let arm = paper_arm();
    let ee = arm.frame_id("ee").unwrap();
    let mut solver = IkSolver::new(&arm, ee, IkOptions::default()).unwrap();
    let reference = PolishSphereReference::paper();
    for k in 0..50 {
        let t = 0.0123 + k as f64 * 0.0591;
        let s = traj.eval(t).unwrap();
        // an independent Newton solve from the evaluated q converges without moving
        let mut q = s.q.as_slice().to_vec();
        let rep = solver
            .solve(&reference.eval(t).unwrap().pose, &mut q)
            .unwrap();
        assert!(rep.residual <= 1e-13);
        let dq = q
            .iter()
            .zip(s.q.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dq < 1e-12, "t = {t}: Δq = {dq:e}");
    }
    // continuation with coarse output times and substeps lands on the same branch
    let times: Vec<f64> = (0..=30).map(|k| k as f64 * 0.1).collect();
    let q0 = traj.grid_q(0).to_vec();
    let track = solver
        .track(&reference, &times, &q0, &ContinuationOptions::default())
        .unwrap();
    for (s, &t) in track.samples.iter().zip(&times) {
        let e = traj.eval(t).unwrap();
        assert!((&s.q - &e.q).amax() < 1e-11, "t = {t}");
        assert!((&s.qd - &e.qd).amax() < 1e-9, "t = {t}");
    }
    assert!(track.sigma_min.iter().all(|&x| x >= 0.22));
    // outside the span the disc keeps spinning: only q6 moves
    let end = traj.eval(3.0).unwrap();
    let after = traj.eval(3.05).unwrap();
    for i in 0..5 {
        assert!((after.q[i] - end.q[i]).abs() < 1e-10);
    }
    assert!((after.q[5] - end.q[5] - 2.0 * PI * 10.0 * 0.05).abs() < 1e-9);
    let before = traj.eval(-0.02).unwrap();
    assert!((before.q[5] - traj.grid_q(0)[5] + 2.0 * PI * 10.0 * 0.02).abs() < 1e-9);
    assert!(traj.eval(f64::NAN).is_err());
    assert_eq!(traj.breakpoints(), &[1.0, 2.0]);
    assert!(traj.grid_times().contains(&1.0) && traj.grid_times().contains(&2.0));
}

#[test]
fn evaluation_does_not_allocate_and_is_fast() {
    let mut traj = trajectory().lock().unwrap();
    let mut s = traj.new_sample();
    traj.eval_into(0.5, &mut s).unwrap();
    let arm = paper_arm();
    let mut solver = IkSolver::for_frame(&arm, "ee", IkOptions::default()).unwrap();
    let target = PolishSphereReference::paper().eval(1.3).unwrap().pose;
    let mut q = traj.eval(1.3).unwrap().q.as_slice().to_vec();
    q[0] += 0.1;
    let (mut qd, mut qdd) = ([0.0; 6], [0.0; 6]);
    let p = PolishSphereReference::paper().eval(1.3).unwrap();
    let calls = 20_000;
    let before = allocations();
    let start = Instant::now();
    let mut iters = 0;
    for k in 0..calls {
        let t = (k as f64 * 0.618_034).fract() * 3.0;
        traj.eval_into(t, &mut s).unwrap();
        iters += s.iterations;
    }
    let per_call = start.elapsed().as_secs_f64() / calls as f64;
    solver.solve(&target, &mut q).unwrap();
    solver
        .joint_rates(&q, &p.twist, &p.twist_dot, &mut qd, &mut qdd)
        .unwrap();
    solver.sigma_min(&q).unwrap();
    let _ = PolishSphereReference::paper().eval(2.5).unwrap();
    let after = allocations();
    println!(
        "JointTrajectory::eval_into: {:.2} µs per call ({} build, mean {:.2} Newton iterations)",
        per_call * 1e6,
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        iters as f64 / calls as f64
    );
    assert_eq!(after - before, 0, "allocations during evaluation");
}

#[test]
fn trajectory_rejects_bad_arguments() {
    let arm = paper_arm();
    let ee = arm.frame_id("ee").unwrap();
    let reference = PolishSphereReference::paper();
    let q0 = [0.0; 6];
    let opts = JointTrajectoryOptions::default();
    assert!(JointTrajectory::new(&arm, ee, reference.clone(), (1.0, 1.0), &q0, &opts).is_err());
    assert!(
        JointTrajectory::new(&arm, ee, reference.clone(), (0.0, 3.0), &q0[..5], &opts).is_err()
    );
    let bad = JointTrajectoryOptions {
        grid_step: 0.0,
        ..opts
    };
    assert!(JointTrajectory::new(&arm, ee, reference.clone(), (0.0, 3.0), &q0, &bad).is_err());
    // a tiny jump bound makes the continuation fail with a typed error
    let strict = JointTrajectoryOptions {
        grid_step: 0.05,
        max_jump: 1e-9,
        ..opts
    };
    let q_init = paper_arm_initial_guess().unwrap();
    match JointTrajectory::new(&arm, ee, reference, (0.0, 3.0), q_init.as_slice(), &strict) {
        Err(Error::Continuation { t, .. }) => assert!(t > 0.0),
        other => panic!("expected a continuation error, got {:?}", other.map(|_| ())),
    }
    let _ = FRAC_PI_2;
}
