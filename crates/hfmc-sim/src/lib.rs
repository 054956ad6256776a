//! hfmc-sim
#![warn(missing_docs)]

pub mod batch;
pub mod error;
pub mod ik;
pub mod integrators;
pub mod log;
pub mod paper_arm_ik;
pub mod paths;
pub mod reference;
pub mod result;
pub mod scenarios;
pub mod simulation;

pub use error::{Error, Result};
