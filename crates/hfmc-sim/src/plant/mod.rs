//! Building blocks of a plant that differs from the controller's ideal (issue 9): so far the
//! force/torque sensor at the tool ([`sensor::FtSensor`]). The model-error helper is
//! [`hfmc_core::perturb`].

pub mod sensor;

pub use sensor::{FtSensor, FtSensorOptions};
