//! Closed-form inverse kinematics of the paper arm (`docs/polish-sphere.md` §1) on the
//! spec's branch, and the polishing run's joint reference built on it.
//!
//! The arm's wrist centre is its tool point (`L4 = L5 = L6 = 0`), so the position fixes
//! joints 1–3 and the orientation joints 4–6:
//! - `q1 = atan2(a_y, a_x)` (branch `q1 ∈ (−π/2, π/2)`), then in the arm's plane the
//!   two-link solution for `q2`, `q3` with the elbow above the shoulder–wrist line;
//! - `Rx(q4) Ry(q5) Rz(q6) = Wᵀ R_03ᵀ R` with `q5 = asin(·) ∈ (−π/2, π/2)`.
//!
//! It is exact to round-off, allocation-free and about a microsecond, so the simulation
//! evaluates `q_d(t)` exactly at every right-hand-side call. The general damped-Newton
//! solver of [`crate::ik`] gives the same branch (tested).

use nalgebra::{DMatrix, Matrix3, Vector6};

use hfmc_core::algorithms::{frame_jacobian, frame_jdot_qdot_from_poses};
use hfmc_core::linalg::{lu_in_place, lu_solve_slice};
use hfmc_core::robots::{PAPER_ARM_LENGTHS, paper_arm, paper_arm_wrist_rotation};
use hfmc_core::spatial::Se3;
use hfmc_core::{Data, FrameId, Model};

use crate::error::{Error, Result};
use crate::reference::PoseReference;
use crate::simulation::JointReferenceSource;

/// The paper arm's joint angles reaching `target` on the spec's branch (q1, q5 in
/// (−π/2, π/2), elbow up), every angle in `(−π, π]`. Fails for an unreachable pose or one
/// off the branch (`|q1| ≥ π/2`).
pub fn paper_arm_ik(target: &Se3) -> Result<[f64; 6]> {
    let [l1, l2, l3] = PAPER_ARM_LENGTHS;
    let a = target.trans;
    if !a.iter().chain(target.rot.iter()).all(|v| v.is_finite()) {
        return Err(hfmc_core::Error::NonFiniteInput {
            what: "target",
            index: 0,
            value: f64::NAN,
        }
        .into());
    }
    let q1 = a.y.atan2(a.x);
    if q1.abs() >= std::f64::consts::FRAC_PI_2 {
        return Err(unreachable_pose(
            "the target lies behind the base (|q1| ≥ π/2)",
        ));
    }
    // in the arm's plane: x along the arm, Z = −(height above the shoulder), so that
    // Ry(θ) e_x = (cos θ, −sin θ) in (x, Z)
    let x = a.x.hypot(a.y);
    let z = -(a.z - l1);
    let c3 = (x * x + z * z - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
    if !(-1.0..=1.0).contains(&c3) {
        return Err(unreachable_pose("the target is out of the arm's reach"));
    }
    // the elbow (l2 cos q2, l2 sin q2) lies above the shoulder–wrist line when it is on
    // the side of smaller Z (greater height): pick the sign of q3 that does so
    let mut best = None;
    for s in [1.0, -1.0] {
        let q3 = s * c3.acos();
        let q2 = z.atan2(x) - (l3 * q3.sin()).atan2(l2 + l3 * q3.cos());
        let (ex, ez) = (l2 * q2.cos(), l2 * q2.sin());
        // sign of the elbow's offset from the line, positive = above (smaller Z)
        let side = -(x * ez - z * ex);
        if side > 0.0 {
            best = Some((q2, q3));
        }
    }
    let (q2, q3) = best.ok_or_else(|| unreachable_pose("the elbow cannot be above the line"))?;
    let r03 = rot_z(q1) * rot_y(q2 + q3);
    let m = paper_arm_wrist_rotation().transpose() * r03.transpose() * target.rot;
    // Rx(q4) Ry(q5) Rz(q6) = [[c5c6, −c5s6, s5], [·, ·, −s4c5], [·, ·, c4c5]]
    let q5 = m[(0, 2)].clamp(-1.0, 1.0).asin();
    let q4 = (-m[(1, 2)]).atan2(m[(2, 2)]);
    let q6 = (-m[(0, 1)]).atan2(m[(0, 0)]);
    Ok([q1, q2, q3, q4, q5, q6])
}

fn unreachable_pose(reason: &str) -> Error {
    hfmc_core::Error::InvalidParameter {
        what: "paper arm IK target".into(),
        reason: reason.into(),
    }
    .into()
}

fn rot_z(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

fn rot_y(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// `x + 2πk` nearest to `near`.
fn unwrap_near(x: f64, near: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    x + ((near - x) / tau).round() * tau
}

/// The joint reference `q_d`, `q̇_d = J⁻¹ V_d`, `q̈_d = J⁻¹ (V̇_d − J̇ q̇_d)` of the paper
/// arm along any pose reference, from [`paper_arm_ik`], with every angle continued
/// continuously in `t` (not wrapped): the angles are unwrapped against a table of the
/// continued solution precomputed on a coarse grid, so evaluations in any order agree.
pub struct PaperArmReference<R: PoseReference> {
    reference: R,
    model: Model,
    frame: FrameId,
    data: Data,
    table_t: Vec<f64>,
    table_q: Vec<[f64; 6]>,
    /// `J(q_d)`'s LU factors (6×6, allocated once) and permutation, for `q̇_d` and `q̈_d`.
    lu: DMatrix<f64>,
    perm: [usize; 6],
}

impl<R: PoseReference> PaperArmReference<R> {
    /// Tabulates the continued solution on `[t0, t1]` every `grid` seconds (the angles may
    /// change by less than π between two grid points; 10 ms is ample for the paper's path).
    pub fn new(reference: R, span: (f64, f64), grid: f64) -> Result<Self> {
        let (t0, t1) = span;
        if !(t0.is_finite() && t1.is_finite() && t0 < t1 && grid.is_finite() && grid > 0.0) {
            return Err(hfmc_core::Error::InvalidParameter {
                what: "paper arm reference grid".into(),
                reason: format!("needs t0 < t1 and grid > 0, got ({t0}, {t1}), {grid}"),
            }
            .into());
        }
        let model = paper_arm();
        let frame = model.frame_id("ee")?;
        let data = Data::new(&model);
        let k = ((t1 - t0) / grid).ceil() as usize;
        let mut table_t = Vec::with_capacity(k + 1);
        let mut table_q: Vec<[f64; 6]> = Vec::with_capacity(k + 1);
        for i in 0..=k {
            let t = (t0 + i as f64 * grid).min(t1);
            let mut q = paper_arm_ik(&reference.eval(t)?.pose)?;
            if let Some(prev) = table_q.last() {
                for j in 0..6 {
                    q[j] = unwrap_near(q[j], prev[j]);
                }
            }
            table_t.push(t);
            table_q.push(q);
        }
        Ok(Self {
            reference,
            model,
            frame,
            data,
            table_t,
            table_q,
            lu: DMatrix::zeros(6, 6),
            perm: [0; 6],
        })
    }

    /// The pose reference.
    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// `(t, σ_min(J(q_d(t))))` at the smallest singular value of the Jacobian over the
    /// times `times`.
    pub fn sigma_min(&mut self, times: impl IntoIterator<Item = f64>) -> Result<(f64, f64)> {
        let mut best = (f64::NAN, f64::INFINITY);
        let mut q = [0.0; 6];
        for t in times {
            self.position(t, &mut q)?;
            let jac = frame_jacobian(&self.model, &mut self.data, &q, self.frame)?;
            let s = jac.clone_owned().svd(false, false).singular_values.min();
            if s < best.1 {
                best = (t, s);
            }
        }
        Ok(best)
    }

    /// `q_d(t)` alone (continued), into `q`.
    pub fn position(&self, t: f64, q: &mut [f64]) -> Result<()> {
        let pose = self.reference.eval(t)?.pose;
        self.position_of(t, &pose, q)
    }

    /// The continued solution at `t` for the reference pose `pose` (= `g_d(t)`).
    fn position_of(&self, t: f64, pose: &Se3, q: &mut [f64]) -> Result<()> {
        let raw = paper_arm_ik(pose)?;
        let k = self
            .table_t
            .partition_point(|&x| x <= t)
            .saturating_sub(1)
            .min(self.table_t.len() - 1);
        // the nearer of the two enclosing grid points
        let k = if k + 1 < self.table_t.len() && (self.table_t[k + 1] - t) < (t - self.table_t[k]) {
            k + 1
        } else {
            k
        };
        let near = &self.table_q[k];
        for j in 0..6 {
            q[j] = unwrap_near(raw[j], near[j]);
        }
        Ok(())
    }
}

impl<R: PoseReference + Send> JointReferenceSource for PaperArmReference<R> {
    fn eval(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<()> {
        let g = self.reference.eval(t)?;
        self.position_of(t, &g.pose, q)?;
        let jac = frame_jacobian(&self.model, &mut self.data, q, self.frame)?;
        // J q̇_d = V_d and J q̈_d = V̇_d − J̇ q̇_d with one LU of J (the crate's 6×6 kernel:
        // partial pivoting, a pivot below 1e-13 max |J| is an error naming it)
        self.lu.as_mut_slice().copy_from_slice(jac.as_slice());
        lu_in_place(
            &mut self.lu,
            &mut self.perm,
            "the paper arm's Jacobian along the reference",
        )?;
        let mut work = [0.0; 6];
        qd.copy_from_slice(g.twist.to_vector().as_slice());
        lu_solve_slice(&self.lu, &self.perm, qd, &mut work);
        let jdqd = frame_jdot_qdot_from_poses(&self.model, &mut self.data, qd, self.frame)?;
        let rhs: Vector6<f64> = g.twist_dot.to_vector() - jdqd;
        qdd.copy_from_slice(rhs.as_slice());
        lu_solve_slice(&self.lu, &self.perm, qdd, &mut work);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hfmc_core::algorithms::frame_pose;
    use nalgebra::Vector3;

    #[test]
    fn closed_form_reproduces_poses_on_the_branch() {
        let arm = paper_arm();
        let ee = arm.frame_id("ee").unwrap();
        let mut d = Data::new(&arm);
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut checked = 0;
        for _ in 0..500 {
            let q = [
                1.4 * next(),
                3.0 * next(),
                3.0 * next(),
                3.0 * next(),
                1.5 * next(),
                3.0 * next(),
            ];
            let target = frame_pose(&arm, &mut d, &q, ee).unwrap();
            let Ok(sol) = paper_arm_ik(&target) else {
                continue;
            };
            let back = frame_pose(&arm, &mut d, &sol, ee).unwrap();
            assert!((back.trans - target.trans).amax() < 1e-12);
            assert!((back.rot - target.rot).amax() < 1e-12);
            assert!(sol[0].abs() < std::f64::consts::FRAC_PI_2);
            assert!(sol[4].abs() <= std::f64::consts::FRAC_PI_2);
            checked += 1;
        }
        assert!(checked > 100, "{checked} reachable samples");
    }

    #[test]
    fn unreachable_targets_are_errors() {
        let far = Se3::new(Matrix3::identity(), Vector3::new(5.0, 0.0, 0.0));
        assert!(paper_arm_ik(&far).is_err());
        let behind = Se3::new(Matrix3::identity(), Vector3::new(-0.5, 0.0, 0.3));
        assert!(paper_arm_ik(&behind).is_err());
        let nan = Se3::new(Matrix3::identity(), Vector3::new(f64::NAN, 0.0, 0.0));
        assert!(paper_arm_ik(&nan).is_err());
    }
}
