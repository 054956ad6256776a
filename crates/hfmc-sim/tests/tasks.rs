//! Tasks end to end: a UR5 rastering a table with a disc at 15 N, a Panda (7 DOF) with a
//! disc on a sphere and its null space drawn to a rest posture, a point tool on a cylinder.
//! For each: drift ≤ 1e-6 m, |λ − λ_d| at round-off, path error ≤ 1e-5 m from q(0) on the
//! reference, and the controller of `task.controller()` reproducing the recorded τ.

use crate::common;

use std::sync::Arc;

use hfmc_core::constraints::{DiscOnPlane, PointOnSurface};
use hfmc_core::control::{ComputedTorque, ForceLaw, Gains, JointReference, MotionLaw};
use hfmc_sim::paths::{
    ContactKind, Path, RasterOptions, Surface, TaskConstraint, WaypointOptions, raster, waypoints,
};
use hfmc_sim::result::SimResult;
use hfmc_sim::simulate::SimOptions;
use hfmc_sim::task::{ControllerOptions, LawFactory, Task, TaskWrench};
use hfmc_sim::{Error, simulate};
use nalgebra::{Vector3, Vector6};

use common::robots::{gantry, ur5_with_tip};
use common::surfaces::{Cylinder, Plane};
use common::tasks::{UR5_SEED, panda_sphere_task, ur5_raster_task};

fn max_abs(x: impl Iterator<Item = f64>) -> f64 {
    x.fold(0.0, |a, v| a.max(v.abs()))
}

/// The checks of the issue on a full run.
fn check_run(name: &str, task: &Task, r: &SimResult, path_tol: f64) {
    assert!(r.len() > 10);
    let gap = max_abs(r.gap.iter().copied());
    let tilt = max_abs(r.axis_angle.iter().copied());
    // drift-off: the integrator's tolerance 1e-6, stabilised at γ = 5
    assert!(gap <= 1e-6, "{name}: max |gap| = {gap:e}");
    if r.dim() == 3 {
        assert!(tilt <= 1e-6, "{name}: max tilt = {tilt:e}");
    }
    // exact model: the computed-torque force loop gives λ = λ_d up to round-off of the
    // O(10–100) N terms of (50)
    let dl = max_abs(r.lam.data.iter().zip(&r.lam_ref.data).map(|(a, b)| a - b));
    assert!(dl <= 1e-8, "{name}: max |λ − λ_d| = {dl:e}");
    // the tool follows its path (q(0) on the reference, errors at integrator tolerance)
    let pe = max_abs(
        r.position
            .data
            .iter()
            .zip(&r.ref_position.data)
            .map(|(a, b)| a - b),
    );
    assert!(pe <= path_tol, "{name}: max path error = {pe:e} m");
    // the controller handed out reproduces the recorded torques on the recorded states
    let mut ctl = task.controller(&ControllerOptions::default()).unwrap();
    let mut worst: f64 = 0.0;
    for i in (0..r.len()).step_by(7) {
        let reference = JointReference {
            q: r.q_ref.row(i),
            qd: r.qd_ref.row(i),
            qdd: r.qdd_ref.row(i),
        };
        let tau = ctl
            .tau(r.t[i], r.q.row(i), r.qd.row(i), &reference)
            .unwrap();
        let d = max_abs(tau.iter().zip(r.tau.row(i)).map(|(a, b)| a - b));
        worst = worst.max(d / (1.0 + max_abs(tau.iter().copied())));
    }
    assert!(
        worst <= 1e-12,
        "{name}: controller vs recorded τ: {worst:e}"
    );
    // the reference the simulation used is the task's
    let mut reference = task.joint_reference().unwrap();
    let n = task.model.dof();
    for i in (0..r.len()).step_by(101) {
        let (q, _, _) = reference.eval(r.t[i], n).unwrap();
        assert!(max_abs(q.iter().zip(r.q_ref.row(i)).map(|(a, b)| a - b)) <= 1e-15);
    }
}

#[test]
fn ur5_rasters_a_table_at_15_newtons() {
    let Some(task) = ur5_raster_task() else {
        return;
    };
    assert!(task.path.duration() > 10.0);
    let reference = task.joint_reference().unwrap();
    let (_, s) = reference.sigma_min().unwrap();
    assert!(s > 0.01, "σ_min = {s}");
    let opts = SimOptions {
        t_end: Some(10.0),
        ..SimOptions::default()
    };
    let r = simulate(&task, &opts).unwrap();
    check_run("ur5 raster", &task, &r, 1e-5);
    // the normal force is the task's 15 N
    for i in 0..r.len() {
        assert!((r.force.row(i)[2] - 15.0).abs() < 1e-8);
    }
    // a batch of tasks gives each run's result bit for bit (wall time aside)
    let short = SimOptions {
        t_end: Some(0.5),
        ..SimOptions::default()
    };
    let alone = simulate(&task, &short).unwrap();
    let items = vec![(task.clone(), short.clone()), (task.clone(), opts.clone())];
    let batch = hfmc_sim::batch::run_task_batch(&items, &Default::default(), |_, _| {});
    let mut b0 = batch[0].clone().unwrap();
    b0.stats.wall_s = alone.stats.wall_s;
    assert_eq!(b0, alone);
    assert_eq!(batch[1].as_ref().unwrap().q, r.q);
}

#[test]
fn panda_disc_on_a_sphere_with_a_rest_posture() {
    let ramp = TaskWrench::ramp(Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0), 0.0, 0.5).unwrap();
    let Some(task) = panda_sphere_task(ramp) else {
        return;
    };
    assert_eq!(task.model.dof(), 7);
    let r = simulate(&task, &SimOptions::default()).unwrap();
    check_run("panda sphere", &task, &r, 1e-5);
    // the ramp: λ_d(0) = 0, the full 10 N after 0.5 s
    assert!(r.force.row(0)[2].abs() < 1e-8);
    let i = r.t.iter().position(|&t| t >= 0.6).unwrap();
    assert!((r.force.row(i)[2] - 10.0).abs() < 1e-8);
}

#[test]
fn point_tool_follows_waypoints_on_a_cylinder() {
    let Some(model) = ur5_with_tip() else { return };
    // a horizontal cylinder (axis along y) lying in front of the robot; the tip runs over
    // its top, pointing down
    let cyl = Arc::new(Cylinder {
        center: Vector3::new(0.45, 0.0, 0.0),
        axis: Vector3::y(),
        radius: 0.1,
    });
    let c = TaskConstraint::point_on_surface(cyl);
    let pts = [
        Vector3::new(0.42, -0.05, 0.1),
        Vector3::new(0.49, 0.0, 0.1),
        Vector3::new(0.44, 0.06, 0.1),
    ];
    let path = waypoints(&c, &pts, &WaypointOptions::default()).unwrap();
    let mut task = Task::new(
        model,
        c,
        Arc::new(path),
        "tip",
        TaskWrench::Constant(Vector6::new(0.0, 0.0, 5.0, 0.0, 0.0, 0.0)),
    );
    task.q_seed = Some(UR5_SEED.to_vec());
    let r = simulate(&task, &SimOptions::default()).unwrap();
    check_run("cylinder point", &task, &r, 1e-5);
}

#[test]
fn a_path_out_of_reach_is_refused_with_its_time() {
    let Some(mut task) = ur5_raster_task() else {
        return;
    };
    let table = TaskConstraint::disc_on_plane(
        DiscOnPlane::new(Vector3::new(0.0, 0.0, 0.1), Vector3::z(), 0.05).unwrap(),
    );
    let pts = [Vector3::new(0.4, 0.0, 0.1), Vector3::new(1.5, 0.0, 0.1)];
    task.path = Arc::new(
        waypoints(
            &table,
            &pts,
            &WaypointOptions {
                speed: 0.5,
                ..Default::default()
            },
        )
        .unwrap(),
    );
    match task.joint_reference() {
        Err(Error::PathUnreachable { t, .. }) | Err(Error::SingularPath { t, .. }) => {
            assert!(t > 0.0 && t < task.path.duration(), "t = {t}");
        }
        Err(e) => panic!("expected a refusal naming the time, got {e}"),
        Ok(_) => panic!("a path 1.5 m out is not reachable by a UR5"),
    }
}

/// The gantry's tip pressing 10 N on a table at z = 0.1 along a raster (three 0.2 m
/// strokes 5 cm apart at 0.1 m/s peak).
fn gantry_raster_task() -> Task {
    let model = gantry();
    assert_eq!(model.dof(), 3);
    let (point, normal) = (Vector3::new(0.0, 0.0, 0.1), Vector3::z());
    let plane = Arc::new(Plane { point, normal });
    let table = TaskConstraint::with_surface(
        Arc::new(PointOnSurface::new(plane)),
        Surface::Plane { point, normal },
        ContactKind::Point,
    );
    let pattern = RasterOptions {
        corner: Vector3::new(0.2, -0.1, 0.1),
        along: Vector3::x(),
        across: Vector3::y(),
        length: 0.2,
        width: 0.1,
        spacing: 0.05,
    };
    let opts = WaypointOptions {
        speed: 0.1,
        ..WaypointOptions::default()
    };
    let path = raster(&table, &pattern, &opts).unwrap();
    let mut task = Task::new(
        model,
        table,
        Arc::new(path),
        "tip",
        TaskWrench::Constant(Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0)),
    );
    task.q_seed = Some(vec![0.2, -0.1, -0.25]);
    task.name = "gantry_raster".into();
    task
}

#[test]
fn a_three_axis_gantry_rasters_a_table_with_a_point_tool() {
    // n = 3 < 6: the tool's orientation is fixed (the world's axes), and the path's (z the
    // table's normal, x the heading, no spin) is that orientation, so the least-squares
    // joint reference follows it exactly
    let task = gantry_raster_task();
    // the joint reference: q_d is the tip's position less the fixed offsets, exactly
    let mut reference = task.joint_reference().unwrap();
    let d = task.path.duration();
    for k in 0..=40 {
        let t = d * k as f64 / 40.0;
        let (q, qd, _) = reference.eval(t, 3).unwrap();
        let g = task.path.eval(t).unwrap();
        let a = g.pose.trans;
        // a = (q_x, q_y, 0.5 + q_z − 0.15); interpolation error O(h⁶) ≈ 1e-13 m
        let e = max_abs([q[0] - a.x, q[1] - a.y, q[2] + 0.35 - a.z].into_iter());
        assert!(e <= 1e-10, "t = {t}: |q_d − IK(g_d)| = {e:e}");
        // q̇_d is the tip's linear velocity (the body twist's, axes the world's)
        let v = g.twist.to_vector();
        let ev = max_abs(qd.iter().zip(&v.as_slice()[..3]).map(|(a, b)| a - b));
        assert!(ev <= 1e-9, "t = {t}: |q̇_d − v_d| = {ev:e}");
    }
    // the reference a shorter run builds is the whole one on its span, bit for bit
    let mut part = task.joint_reference_until(2.0).unwrap();
    for k in 0..=50 {
        let t = 2.0 * k as f64 / 50.0;
        assert_eq!(
            part.eval(t, 3).unwrap(),
            reference.eval(t, 3).unwrap(),
            "t = {t}"
        );
    }
    let r = simulate(&task, &SimOptions::default()).unwrap();
    assert!((r.t.last().unwrap() - d).abs() < 1e-12);
    check_run("gantry raster", &task, &r, 1e-5);
    for i in 0..r.len() {
        assert!((r.force.row(i)[2] - 10.0).abs() < 1e-8);
    }
}

/// A law that delegates to another and counts its calls.
struct Counting<L> {
    inner: L,
    calls: Arc<std::sync::atomic::AtomicUsize>,
}

impl<L: MotionLaw> MotionLaw for Counting<L> {
    fn name(&self) -> &str {
        "counting_ct"
    }
    fn compute(
        &mut self,
        ctx: &hfmc_core::control::MotionContext<'_>,
        tau_u: &mut nalgebra::DVector<f64>,
    ) -> hfmc_core::Result<()> {
        self.calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.inner.compute(ctx, tau_u)
    }
}

/// `τ_λ = C_λ q̇ + N_λ − 2 λ_d`: (38) asking for twice the force.
struct Double;

impl ForceLaw for Double {
    fn name(&self) -> &str {
        "double"
    }
    fn compute(
        &mut self,
        ctx: &hfmc_core::control::ForceContext<'_>,
        tau_lambda: &mut nalgebra::DVector<f64>,
    ) -> hfmc_core::Result<()> {
        tau_lambda.copy_from(ctx.c_lambda_q_dot_plus_n_lambda);
        *tau_lambda -= ctx.lambda_ref * 2.0;
        Ok(())
    }
}

#[test]
fn custom_laws_replace_the_built_in_ones() {
    let task = gantry_raster_task();
    let base = SimOptions {
        t_end: Some(1.0),
        ..SimOptions::default()
    };
    let builtin = simulate(&task, &base).unwrap();
    // a custom motion law re-implementing (37): the same run, bit for bit
    let calls = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let c = calls.clone();
    let mut o = base.clone();
    o.controller.laws.motion = Some(LawFactory {
        name: "counting_ct".into(),
        make: Arc::new(move || {
            let gains = Gains::diagonal(2, 10.0, 2.0 * 10f64.sqrt()).unwrap();
            Box::new(Counting {
                inner: ComputedTorque::new(gains),
                calls: c.clone(),
            }) as Box<dyn MotionLaw>
        }),
    });
    let custom = simulate(&task, &o).unwrap();
    assert!(calls.load(std::sync::atomic::Ordering::Relaxed) >= custom.stats.rhs_evals as usize);
    assert_eq!(custom.q, builtin.q);
    assert_eq!(custom.tau, builtin.tau);
    let meta = |r: &SimResult, k: &str| {
        r.metadata
            .iter()
            .find(|(key, _)| key == k)
            .unwrap()
            .1
            .clone()
    };
    assert_eq!(meta(&custom, "controller"), "counting_ct");
    assert_eq!(meta(&custom, "force_law"), "computed_torque");
    // a custom force law: (38) asking for 2 λ_d gives λ = 2 λ_d on the exact model
    let mut o = base.clone();
    o.controller.laws.force = Some(LawFactory {
        name: "double".into(),
        make: Arc::new(|| Box::new(Double) as Box<dyn ForceLaw>),
    });
    let doubled = simulate(&task, &o).unwrap();
    assert_eq!(meta(&doubled, "force_law"), "double");
    for i in 0..doubled.len() {
        assert!((doubled.force.row(i)[2] - 20.0).abs() < 1e-8);
    }
    // the controller handed out uses the same laws
    let ctl = task.controller(&o.controller).unwrap();
    assert_eq!(ctl.controller().force_law().name(), "double");
}
