//! Preallocated workspace of the algorithms.
use crate::model::Model;
/// Workspace.
#[derive(Clone, Debug)]
pub struct Data {}
impl Data {
    /// Allocates for `model`.
    pub fn new(_model: &Model) -> Self { Data {} }
}
