//! The paper arm's branch of `docs/polish-sphere.md` §3, its seed grid and the polishing
//! run's joint reference by the general damped-Newton IK ([`crate::ik`]).

use std::f64::consts::{FRAC_PI_2, PI};

use hfmc_core::algorithms::forward_kinematics;
use hfmc_core::spatial::Se3;
use hfmc_core::{Data, Model};
use nalgebra::{DVector, Vector3};

use crate::error::Result;
use crate::ik::{
    IkOptions, IkSolver, JointTrajectory, JointTrajectoryOptions, MultiStart, wrap_angle,
};
use crate::reference::{PolishSphereReference, PoseReference};

// ---------------------------------------------------------------------------------------
// The paper arm's branch
// ---------------------------------------------------------------------------------------

/// The branch conditions of `docs/polish-sphere.md` §3 evaluated at one configuration of
/// the paper arm ([`paper_arm_branch`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperArmBranch {
    /// `q1 ∈ (−π/2, π/2)`.
    pub q1_ok: bool,
    /// `q5 ∈ (−π/2, π/2)`.
    pub q5_ok: bool,
    /// Signed distance (m) of the elbow from the shoulder–wrist line, positive above.
    pub elbow_height: f64,
    /// Horizontal reach of the wrist centre from the shoulder along the arm plane (m).
    pub wrist_reach: f64,
}

impl PaperArmBranch {
    /// All three conditions hold (`q1`, `q5`, elbow above).
    pub fn holds(&self) -> bool {
        self.q1_ok && self.q5_ok && self.elbow_height > 0.0
    }
}

/// Checks the spec's branch of the paper arm at `q` (6, **not** wrapped: `q1` and `q5` are
/// tested as given).
///
/// The elbow condition: the shoulder `S` (joint-2 origin), the elbow `E` (joint-3 origin)
/// and the wrist centre `W` (joint-4 origin) lie in the vertical arm plane spanned by
/// `x1` (link 1's x-axis, horizontal) and `e_z`. With `d = W − S`, `e = E − S` and the
/// in-plane coordinates `(ρ, z) = (·x1, ·e_z)`, the elbow height is
/// `h = sign(d_ρ)·(d_ρ e_z − d_z e_ρ)/|d|`: the distance of `E` from the line `SW`,
/// positive when `E` is above it (on the side of the line's normal that points up). For
/// the paper arm `h = sign(d_ρ) L2 L3 sin q3 / |d|`, so with the wrist in front of the
/// shoulder (`d_ρ > 0`) the elbow is above iff `sin q3 > 0`. A vertical line `SW`
/// (`d_ρ = 0`) gives `h = 0`: not on the branch.
pub fn paper_arm_branch(model: &Model, data: &mut Data, q: &[f64]) -> Result<PaperArmBranch> {
    if model.dof() != 6 {
        return Err(hfmc_core::Error::DimensionMismatch {
            what: "paper arm joints",
            expected: 6,
            got: model.dof(),
        }
        .into());
    }
    forward_kinematics(model, data, q)?;
    let s = data.world_from_body[1].trans;
    let e = data.world_from_body[2].trans - s;
    let d = data.world_from_body[3].trans - s;
    let x1: Vector3<f64> = data.world_from_body[0].rot.column(0).into_owned();
    let (d_rho, d_z, e_rho, e_z) = (d.dot(&x1), d.z, e.dot(&x1), e.z);
    let dn = d.norm();
    let cross = d_rho * e_z - d_z * e_rho;
    let elbow_height = if d_rho == 0.0 || dn == 0.0 {
        0.0
    } else {
        d_rho.signum() * cross / dn
    };
    let open = |x: f64| x > -FRAC_PI_2 && x < FRAC_PI_2;
    Ok(PaperArmBranch {
        q1_ok: open(q[0]),
        q5_ok: open(q[4]),
        elbow_height,
        wrist_reach: d_rho,
    })
}

/// The seeds of [`paper_arm_initial_guess`]: the full grid `{−2π/3, 0, 2π/3}⁶`
/// (729 seeds, not biased towards the branch).
pub fn paper_arm_seed_grid() -> Vec<[f64; 6]> {
    let vals = [-2.0 * PI / 3.0, 0.0, 2.0 * PI / 3.0];
    let mut seeds = Vec::with_capacity(729);
    for i in 0..729usize {
        let mut s = [0.0; 6];
        let mut k = i;
        for x in &mut s {
            *x = vals[k % 3];
            k /= 3;
        }
        seeds.push(s);
    }
    seeds
}

/// The IK solution of the paper arm at `target` on the spec's branch, `q ∈ (−π, π]⁶`:
/// multi-start damped Newton ([`IkSolver::solve_multistart`]) from
/// [`paper_arm_seed_grid`]; every converged solution is wrapped into `(−π, π]` and kept if
/// [`paper_arm_branch`] holds. `solver` must be a solver of the paper arm (6 joints, the
/// joint order and link frames of [`hfmc_core::robots::paper_arm`]).
pub fn paper_arm_branch_solution(solver: &mut IkSolver, target: &Se3) -> Result<MultiStart> {
    let model = solver.model().clone();
    let mut data = Data::new(&model);
    let seeds = paper_arm_seed_grid();
    solver.solve_multistart(
        target,
        seeds.iter(),
        "q1 ∈ (−π/2, π/2), elbow above the shoulder–wrist line, q5 ∈ (−π/2, π/2)",
        |q| {
            for x in q.iter_mut() {
                *x = wrap_angle(*x);
            }
            paper_arm_branch(&model, &mut data, q)
                .map(|b| b.holds())
                .unwrap_or(false)
        },
    )
}

/// `q_d(0)` of the polishing scenario: the branch solution ([`paper_arm_branch_solution`])
/// of [`hfmc_core::robots::paper_arm`]'s `ee` frame at the paper reference's pose at
/// `t = 0`, in `(−π, π]⁶`.
pub fn paper_arm_initial_guess() -> Result<DVector<f64>> {
    let arm = hfmc_core::robots::paper_arm();
    let mut solver = IkSolver::for_frame(&arm, "ee", IkOptions::default())?;
    let target = PolishSphereReference::paper().eval(0.0)?.pose;
    Ok(paper_arm_branch_solution(&mut solver, &target)?.q)
}

/// The joint reference of the polishing scenario: [`hfmc_core::robots::paper_arm`]'s `ee`
/// along [`PolishSphereReference::paper`] over `[0, 3]` s, from
/// [`paper_arm_initial_guess`], continued on the grid of `options`.
pub fn paper_polish_trajectory(
    options: &JointTrajectoryOptions,
) -> Result<JointTrajectory<PolishSphereReference>> {
    let arm = hfmc_core::robots::paper_arm();
    let frame = arm.frame_id("ee")?;
    let reference = PolishSphereReference::paper();
    let q0 = paper_arm_initial_guess()?;
    JointTrajectory::new(&arm, frame, reference, (0.0, 3.0), q0.as_slice(), options)
}
