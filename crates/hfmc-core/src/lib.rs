#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod algorithms;
pub mod cone;
pub mod constrained;
pub mod constraints;
pub mod control;
pub mod data;
pub mod error;
pub mod linalg;
pub mod model;
pub mod partition;
pub mod perturb;
pub mod robots;
mod sincos;
pub mod spatial;
pub mod urdf;

pub use data::Data;
pub use error::{Error, Result};
pub use model::{FrameId, Model, ModelBuilder, Visual, VisualGeometry};
