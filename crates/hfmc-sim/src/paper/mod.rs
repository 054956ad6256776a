//! The paper's §11 experiment as one task: the paper arm (`hfmc_core::robots::paper_arm`),
//! [`DiscOnSphere::paper`], the great-circle reference, 20 N — and everything specific to
//! the paper arm: its closed-form inverse kinematics ([`closed_form`]), its branch and seed
//! grid ([`branch`]). [`crate::scenarios::PolishSphere`] runs [`polish_sphere_task`]
//! through the generic [`crate::simulate()`].

pub mod branch;
pub mod closed_form;

use std::sync::Arc;

use hfmc_core::constraints::DiscOnSphere;
use hfmc_core::robots::paper_arm;
use nalgebra::Vector6;

use crate::error::Result;
use crate::paths::TaskConstraint;
use crate::reference::{POLISH_DURATION, PolishSphereReference};
use crate::simulation::JointReferenceSource;
use crate::task::{Task, TaskWrench};

pub use branch::{
    PaperArmBranch, paper_arm_branch, paper_arm_branch_solution, paper_arm_initial_guess,
    paper_arm_seed_grid, paper_polish_trajectory,
};
pub use closed_form::{PaperArmReference, paper_arm_ik};

/// The paper's joint reference: the closed-form IK along the reference, kept continuous by
/// a table every `ik_grid_step` seconds ([`PaperArmReference`]).
pub fn paper_joint_reference(
    ik_grid_step: f64,
) -> Result<PaperArmReference<PolishSphereReference>> {
    PaperArmReference::new(
        PolishSphereReference::paper(),
        (0.0, POLISH_DURATION),
        ik_grid_step,
    )
}

/// The polishing task of `docs/polish-sphere.md`: the paper arm's `ee` on
/// [`DiscOnSphere::paper`] along [`PolishSphereReference::paper`] (the great circles of
/// [`crate::paths::GreatCircles::paper`]) pressing with `normal_force` (the paper: 20 N),
/// its joint reference the closed-form IK ([`paper_joint_reference`]).
pub fn polish_sphere_task(normal_force: f64, ik_grid_step: f64) -> Result<Task> {
    hfmc_core::error::check_finite("normal_force", &[normal_force])?;
    crate::paths::check_positive("ik_grid_step", ik_grid_step)?;
    let mut task = Task::new(
        paper_arm(),
        TaskConstraint::disc_on_sphere(DiscOnSphere::paper()),
        Arc::new(PolishSphereReference::paper()),
        "ee",
        TaskWrench::Constant(Vector6::new(0.0, 0.0, normal_force, 0.0, 0.0, 0.0)),
    );
    task.name = "polish_sphere".into();
    task.joint_reference_factory = Some(Arc::new(move |_task: &Task| {
        Ok(Box::new(paper_joint_reference(ik_grid_step)?) as Box<dyn JointReferenceSource>)
    }));
    Ok(task)
}
