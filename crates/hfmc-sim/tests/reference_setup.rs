//! The joint reference's set-up (`PathJointReference::new_until`) against a copy of the
//! implementation it replaced (commit 6a3a769, kept below as `old`): the knots and
//! `(q, q̇, q̈)` there are bit-identical on the Panda on a sphere (rest posture; and with
//! joint weights), and equal to 1e-12 (Newton's tolerance: the new set-up predicts the next
//! knot by extrapolating the last two where there is no null space, n ≤ 6, instead of RK4) on the UR5
//! raster, a UR5 point tool on a cylinder and the 3-axis gantry; `knot_sigma_min` equals
//! the SVD of `J(q)` at every knot to 1e-12 relative.

use crate::common;

use std::sync::Arc;

use hfmc_core::algorithms::frame_jacobian;
use hfmc_core::constraints::PointOnSurface;
use hfmc_core::{Data, Model};
use hfmc_sim::joint_reference::{PathJointReference, ReferenceOptions};
use hfmc_sim::paths::{
    ContactKind, RasterOptions, Surface, TaskConstraint, WaypointOptions, raster, waypoints,
};
use hfmc_sim::task::{Task, TaskWrench};
use nalgebra::{DMatrix, Vector3, Vector6};

use common::robots::{gantry, ur5_with_tip};
use common::surfaces::{Cylinder, Plane};
use common::tasks::{UR5_SEED, panda_sphere_task, ur5_raster_task};

/// The set-up before the optimisation, verbatim but for the public paths of its imports,
/// the validation (done by the new one on the same inputs) and its output (the knot data).
mod old {
    use hfmc_core::algorithms::{frame_jacobian, frame_jdot_qdot, frame_jdot_qdot_from_poses};
    use hfmc_core::{Data, FrameId, Model};
    use hfmc_sim::error::{Error, Result};
    use hfmc_sim::ik::{IkOptions, IkSolver};
    use hfmc_sim::joint_reference::ReferenceOptions;
    use hfmc_sim::paths::{Path, PoseSample};
    use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

    pub struct Knots {
        pub knots: Vec<f64>,
        pub q: Vec<f64>,
        pub qd: Vec<f64>,
        pub qdd: Vec<f64>,
        pub sigma: Vec<f64>,
    }

    struct Dynamics<'a> {
        model: &'a Model,
        frame: FrameId,
        data: Data,
        n: usize,
        winv: DVector<f64>,
        rest: Option<DVector<f64>>,
        kp: f64,
        kd: f64,
        cache: Option<(Vec<f64>, DMatrix<f64>, DMatrix<f64>)>,
        fk_q: Vec<f64>,
    }

    impl Dynamics<'_> {
        fn jacobian(&mut self, q: &[f64]) -> Result<DMatrix<f64>> {
            self.fk_q.clear();
            let j = frame_jacobian(self.model, &mut self.data, q, self.frame)?;
            let j = DMatrix::from_iterator(6, self.n, j.iter().copied());
            self.fk_q.extend_from_slice(q);
            Ok(j)
        }

        fn jacobian_pinv(&mut self, q: &[f64], t: f64) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
            if let Some((cq, j, p)) = &self.cache
                && cq.as_slice() == q
            {
                return Ok((j.clone(), p.clone()));
            }
            let j = self.jacobian(q)?;
            let p = self.pinv(&j, t)?;
            self.cache = Some((q.to_vec(), j.clone(), p.clone()));
            Ok((j, p))
        }

        fn pinv(&self, j: &DMatrix<f64>, t: f64) -> Result<DMatrix<f64>> {
            let n = self.n;
            let singular = || Error::SingularPath {
                t,
                sigma_min: 0.0,
                limit: 0.0,
            };
            if n >= 6 {
                let mut g = Matrix6::<f64>::zeros();
                for c in 0..n {
                    let (col, w) = (j.column(c), self.winv[c]);
                    for b in 0..6 {
                        let x = w * col[b];
                        for a in b..6 {
                            g[(a, b)] += col[a] * x;
                        }
                    }
                }
                for b in 0..6 {
                    for a in b + 1..6 {
                        g[(b, a)] = g[(a, b)];
                    }
                }
                let chol = g.cholesky().ok_or_else(singular)?;
                let mut p = DMatrix::zeros(n, 6);
                for c in 0..n {
                    let mut x = Vector6::from_iterator(j.column(c).iter().copied());
                    chol.solve_mut(&mut x);
                    for b in 0..6 {
                        p[(c, b)] = self.winv[c] * x[b];
                    }
                }
                Ok(p)
            } else {
                let g = j.transpose() * j;
                let chol = g.cholesky().ok_or_else(singular)?;
                Ok(chol.solve(&j.transpose()))
            }
        }

        fn qdd(&mut self, t: f64, s: &PoseSample, q: &[f64], qd: &[f64]) -> Result<DVector<f64>> {
            let n = self.n;
            let (j, p) = self.jacobian_pinv(q, t)?;
            let jdqd = if self.fk_q.as_slice() == q {
                frame_jdot_qdot_from_poses(self.model, &mut self.data, qd, self.frame)?
            } else {
                self.fk_q.clear();
                let a = frame_jdot_qdot(self.model, &mut self.data, q, qd, self.frame)?;
                self.fk_q.extend_from_slice(q);
                a
            };
            let b: Vector6<f64> = s.twist_dot.to_vector() - jdqd;
            let mut a = &p * DVector::from_column_slice(b.as_slice());
            if n > 6 {
                let qv = DVector::from_column_slice(q);
                let qdv = DVector::from_column_slice(qd);
                let pull = match &self.rest {
                    Some(r) => (r - &qv) * self.kp - &qdv * self.kd,
                    None => -&qdv * self.kd,
                };
                let jp = &j * &pull;
                a += &pull - &p * jp;
            }
            Ok(a)
        }

        fn project_velocity(
            &mut self,
            t: f64,
            s: &PoseSample,
            q: &[f64],
            qd: &mut [f64],
        ) -> Result<()> {
            let (j, p) = self.jacobian_pinv(q, t)?;
            let v = DVector::from_column_slice(s.twist.to_vector().as_slice());
            let qdv = DVector::from_column_slice(qd);
            let r = &v - &j * &qdv;
            let new = qdv + &p * &r;
            if self.n < 6 {
                let res = (&v - &j * &new).amax();
                if res > 1e-9 * (1.0 + v.amax()) {
                    return Err(Error::PathUnreachable {
                        t,
                        residual: res,
                        reason: "twist".into(),
                    });
                }
            }
            qd.copy_from_slice(new.as_slice());
            Ok(())
        }
    }

    fn sample(path: &dyn Path, t: f64, left: bool) -> Result<PoseSample> {
        if left && t > 0.0 && path.breakpoints().contains(&t) {
            path.eval(f64::from_bits(t.to_bits() - 1))
        } else {
            path.eval(t)
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub fn new_until(
        model: &Model,
        frame: FrameId,
        path: &dyn Path,
        q_seed: &[f64],
        rest: Option<&[f64]>,
        options: &ReferenceOptions,
        t_stop: f64,
    ) -> Result<Knots> {
        let n = model.dof();
        let kd = options.null_kd.unwrap_or(2.0 * options.null_kp.sqrt());
        let winv = match &options.weights {
            Some(w) => DVector::from_iterator(n, w.iter().map(|x| 1.0 / x)),
            None => DVector::from_element(n, 1.0),
        };
        let rest = rest.map(DVector::from_column_slice);
        let duration = path.duration();
        let mut ik = IkSolver::new(model, frame, IkOptions::default())?;
        let mut dynamics = Dynamics {
            model,
            frame,
            data: Data::new(model),
            n,
            winv,
            rest,
            kp: options.null_kp,
            kd,
            cache: None,
            fk_q: Vec::with_capacity(n),
        };
        let s0 = path.eval(0.0)?;
        let mut q = q_seed.to_vec();
        ik.solve(&s0.pose, &mut q)?;
        if n > 6
            && let Some(r) = dynamics.rest.clone()
        {
            for _ in 0..200 {
                let j = dynamics.jacobian(&q)?;
                let p = dynamics.pinv(&j, 0.0)?;
                let d = &r - DVector::from_column_slice(&q);
                let step = &d - &p * (&j * &d);
                if step.amax() < 1e-12 {
                    break;
                }
                for (qi, si) in q.iter_mut().zip(step.iter()) {
                    *qi += 0.5 * si;
                }
                ik.solve(&s0.pose, &mut q)?;
            }
        }
        ik.set_options(IkOptions::tracking())?;
        let mut qd = vec![0.0; n];
        dynamics.project_velocity(0.0, &s0, &q, &mut qd)?;
        let mut pieces = vec![0.0];
        pieces.extend(
            path.breakpoints()
                .iter()
                .copied()
                .filter(|&b| b > 0.0 && b < duration),
        );
        pieces.push(duration);
        let mut out = Knots {
            knots: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            qdd: Vec::new(),
            sigma: Vec::new(),
        };
        let push = |out: &mut Knots,
                    dyn_: &mut Dynamics,
                    ik: &mut IkSolver,
                    t: f64,
                    s: &PoseSample,
                    q: &[f64],
                    qd: &[f64]|
         -> Result<()> {
            let a = dyn_.qdd(t, s, q, qd)?;
            let (j, _) = dyn_.jacobian_pinv(q, t)?;
            let sigma = ik.sigma_min_of(&j);
            out.knots.push(t);
            out.q.extend_from_slice(q);
            out.qd.extend_from_slice(qd);
            out.qdd.extend_from_slice(a.as_slice());
            out.sigma.push(sigma);
            Ok(())
        };
        push(&mut out, &mut dynamics, &mut ik, 0.0, &s0, &q, &qd)?;
        let nn = n;
        'pieces: for (pi, w) in pieces.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let steps = (((b - a) / options.grid_step) - 1e-9).ceil().max(1.0) as usize;
            for k in 1..=steps {
                let t0 = a + (b - a) * ((k - 1) as f64) / (steps as f64);
                let t1 = if k == steps {
                    b
                } else {
                    a + (b - a) * (k as f64) / (steps as f64)
                };
                let h = t1 - t0;
                let t_half = t0 + 0.5 * h;
                let s_half = sample(path, t_half, false)?;
                let s1 = sample(path, t1, true)?;
                let add = |x: &[f64], d: &[f64], c: f64| -> Vec<f64> {
                    x.iter().zip(d).map(|(a, b)| a + c * b).collect()
                };
                let k1v = qd.clone();
                let k1a = DVector::from_column_slice(&out.qdd[out.qdd.len() - nn..]);
                let q2 = add(&q, &k1v, 0.5 * h);
                let v2 = add(&qd, k1a.as_slice(), 0.5 * h);
                let k2a = dynamics.qdd(t_half, &s_half, &q2, &v2)?;
                let q3 = add(&q, &v2, 0.5 * h);
                let v3 = add(&qd, k2a.as_slice(), 0.5 * h);
                let k3a = dynamics.qdd(t_half, &s_half, &q3, &v3)?;
                let q4 = add(&q, &v3, h);
                let v4 = add(&qd, k3a.as_slice(), h);
                let k4a = dynamics.qdd(t1, &s1, &q4, &v4)?;
                for i in 0..nn {
                    q[i] += h / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                    qd[i] += h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
                }
                ik.solve(&s1.pose, &mut q)?;
                dynamics.project_velocity(t1, &s1, &q, &mut qd)?;
                let last_of_piece = k == steps && pi + 2 < pieces.len();
                let at_breakpoint = t1 > 0.0 && path.breakpoints().contains(&t1);
                if last_of_piece || !at_breakpoint {
                    push(&mut out, &mut dynamics, &mut ik, t1, &s1, &q, &qd)?;
                } else {
                    let s = sample(path, t1, false)?;
                    push(&mut out, &mut dynamics, &mut ik, t1, &s, &q, &qd)?;
                }
                if last_of_piece {
                    let s = sample(path, t1, false)?;
                    push(&mut out, &mut dynamics, &mut ik, t1, &s, &q, &qd)?;
                }
                if t1 >= t_stop {
                    break 'pieces;
                }
            }
        }
        Ok(out)
    }
}

/// `σ_min` of `J(q)` by nalgebra's SVD of the 6×n Jacobian (for n < 6 its n singular
/// values).
fn svd_sigma_min(model: &Model, data: &mut Data, task: &Task, q: &[f64]) -> f64 {
    let j = frame_jacobian(model, data, q, task.frame_id().unwrap()).unwrap();
    let j = DMatrix::from_iterator(6, model.dof(), j.iter().copied());
    j.singular_values().min()
}

/// For n ≤ 6, the new knots' `q`, `q̇`, `q̈` against the old ones, relative to `1 + |x|`
/// (measured: at most 1.5e-13 (the gantry), 9.0e-14, 1.2e-13 (the UR5 raster)).
const BOUND_Q: f64 = 1e-12;
const BOUND_QD: f64 = 1e-12;
const BOUND_QDD: f64 = 1e-12;

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// New against old on `task` up to `t_stop`: bit for bit in the knots, and in `(q, q̇, q̈)`
/// for n > 6 (to the `BOUND_*` for n ≤ 6),
/// `σ_min` against the SVD to 1e-12 relative (and the old one's to the same).
fn check(name: &str, task: &Task, options: &ReferenceOptions, t_stop: f64) {
    let n = task.model.dof();
    let seed = task.q_seed.clone().unwrap_or_else(|| vec![0.0; n]);
    let frame = task.frame_id().unwrap();
    let new = PathJointReference::new_until(
        &task.model,
        frame,
        task.path.as_ref(),
        &seed,
        task.rest_posture.as_deref(),
        options,
        t_stop,
    )
    .unwrap();
    let old = old::new_until(
        &task.model,
        frame,
        task.path.as_ref(),
        &seed,
        task.rest_posture.as_deref(),
        options,
        t_stop,
    )
    .unwrap();
    assert!(old.knots.len() > 100, "{name}: {} knots", old.knots.len());
    assert_eq!(bits(new.knots()), bits(&old.knots), "{name}: knots");
    let (q, qd, qdd) = new.knot_states();
    if n > 6 {
        assert_eq!(bits(q), bits(&old.q), "{name}: q");
        assert_eq!(bits(qd), bits(&old.qd), "{name}: q̇");
        assert_eq!(bits(qdd), bits(&old.qdd), "{name}: q̈");
    } else {
        // without a null space the knots are Newton's projections from a Taylor step
        // instead of RK4's: the same up to Newton's tolerance (1e-13 in the pose)
        let dev = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / (1.0 + y.abs())))
        };
        let (dq, dqd, dqdd) = (dev(q, &old.q), dev(qd, &old.qd), dev(qdd, &old.qdd));
        eprintln!("{name}: |Δq| {dq:.1e}, |Δq̇| {dqd:.1e}, |Δq̈| {dqdd:.1e}");
        assert!(
            dq <= BOUND_Q && dqd <= BOUND_QD && dqdd <= BOUND_QDD,
            "{name}: |Δq| {dq:e}, |Δq̇| {dqd:e}, |Δq̈| {dqdd:e}"
        );
    }
    let mut data = Data::new(&task.model);
    let mut worst: f64 = 0.0;
    for (k, (&s, &s_old)) in new.knot_sigma_min().iter().zip(&old.sigma).enumerate() {
        let svd = svd_sigma_min(&task.model, &mut data, task, &q[k * n..(k + 1) * n]);
        let rel = ((s - svd) / svd).abs();
        worst = worst.max(rel);
        assert!(rel <= 1e-12, "{name}: knot {k}: σ_min {s:e} vs SVD {svd:e}");
        assert!(
            ((s_old - svd) / svd).abs() <= 1e-12,
            "{name}: knot {k}: old σ_min {s_old:e} vs SVD {svd:e}"
        );
    }
    eprintln!(
        "{name}: {} knots, σ_min vs SVD ≤ {worst:.1e} relative",
        old.knots.len()
    );
}

#[test]
fn ur5_raster_reference_equals_the_old_set_up_to_newtons_tolerance() {
    let Some(task) = ur5_raster_task() else {
        return;
    };
    // the simulation's span (10 s) and the whole path
    check("ur5 raster 10 s", &task, &task.reference_options, 10.0);
    check(
        "ur5 raster",
        &task,
        &task.reference_options,
        task.path.duration(),
    );
}

#[test]
fn panda_sphere_reference_is_bit_identical_to_the_old_set_up() {
    let Some(task) = panda_sphere_task(TaskWrench::Constant(Vector6::zeros())) else {
        return;
    };
    check(
        "panda sphere",
        &task,
        &task.reference_options,
        task.path.duration(),
    );
    // the weighted least-norm step, a stiffer spring with its own damping
    let options = ReferenceOptions {
        weights: Some(vec![1.0, 2.0, 0.5, 1.5, 1.0, 3.0, 0.7]),
        null_kp: 9.0,
        null_kd: Some(4.0),
        ..task.reference_options.clone()
    };
    check(
        "panda sphere weighted",
        &task,
        &options,
        task.path.duration(),
    );
    // without a rest posture: the null space damped only
    let mut free = task.clone();
    free.rest_posture = None;
    check("panda sphere free", &free, &options, free.path.duration());
}

#[test]
fn cylinder_and_gantry_references_equal_the_old_set_up_to_newtons_tolerance() {
    if let Some(model) = ur5_with_tip() {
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
            TaskWrench::Constant(Vector6::zeros()),
        );
        task.q_seed = Some(UR5_SEED.to_vec());
        check(
            "ur5 cylinder",
            &task,
            &task.reference_options,
            task.path.duration(),
        );
    }
    // n = 3 < 6: the least-squares inverse
    let model = gantry();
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
        TaskWrench::Constant(Vector6::zeros()),
    );
    task.q_seed = Some(vec![0.2, -0.1, -0.25]);
    check(
        "gantry raster",
        &task,
        &task.reference_options,
        task.path.duration(),
    );
}
