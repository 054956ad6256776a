//! hfmc-sim
#![warn(missing_docs)]

pub mod batch;
pub mod error;
pub mod ik;
pub mod integrators;
pub mod joint_reference;
pub mod log;
pub mod paper;
pub mod paper_arm_ik;
pub mod paths;
pub mod plant;
mod recording;
pub mod reference;
pub mod result;
pub mod scenarios;
pub mod simulate;
pub mod simulation;
pub mod task;

pub use error::{Error, Result};
pub use simulate::{RunFailure, SimOptions, simulate};
pub use task::Task;
