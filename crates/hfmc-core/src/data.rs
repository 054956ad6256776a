//! The preallocated workspace of the algorithms.

use nalgebra::{DMatrix, DVector, Matrix6xX};

use crate::model::Model;
use crate::spatial::{Force, Motion, OriginInertia, Se3};

/// Every buffer the algorithms write, allocated once by [`Data::new`]; no algorithm
/// allocates afterwards. Fields are public for reading; their content is whatever the last
/// algorithm that writes them left there (each algorithm's docs say what it writes).
#[derive(Clone, Debug)]
pub struct Data {
    /// `parent_from_body` of each body at the last `q`.
    pub parent_from_body: Vec<Se3>,
    /// `world_from_body` of each body at the last `q`.
    pub world_from_body: Vec<Se3>,
    /// `(sin q_i, cos q_i)` of each joint at the last `q` (forward kinematics' first pass).
    pub(crate) sin_cos: Vec<(f64, f64)>,
    /// Body twists in body coordinates.
    pub v: Vec<Motion>,
    /// Body spatial accelerations in body coordinates.
    pub a: Vec<Motion>,
    /// Body wrenches (RNEA), in body coordinates.
    pub f: Vec<Force>,
    /// Composite inertias (CRBA), in body coordinates.
    pub composite: Vec<OriginInertia>,
    /// Joint axes `S` in world coordinates (Coriolis matrix, CRBA).
    pub world_subspace: Vec<Motion>,
    /// `d/dt` of the world joint axes (Coriolis matrix).
    pub world_subspace_dot: Vec<Motion>,
    /// Body twists in world coordinates (Coriolis matrix).
    pub world_v: Vec<Motion>,
    /// Joint torques (RNEA output).
    pub tau: DVector<f64>,
    /// Gravity torques `N(q)`.
    pub gravity: DVector<f64>,
    /// Nonlinear effects `C(q, q̇) q̇ + N(q)`.
    pub nle: DVector<f64>,
    /// Joint accelerations (forward dynamics output).
    pub qdd: DVector<f64>,
    /// Mass matrix `M(q)` (CRBA output; both triangles filled).
    pub mass: DMatrix<f64>,
    /// Coriolis matrix `C(q, q̇)`.
    pub coriolis: DMatrix<f64>,
    /// Cholesky factor `L` of `M` (lower triangle), after the constrained dynamics.
    pub mass_factor: DMatrix<f64>,
    /// A frame Jacobian (6×n).
    pub jacobian: Matrix6xX<f64>,
    /// The time derivative of a frame Jacobian (6×n).
    pub jacobian_dot: Matrix6xX<f64>,
    /// Each body's own inertia about its frame origin (from the model, made once: the
    /// seed of CRBA's composite inertias).
    pub(crate) body_inertia: Vec<OriginInertia>,
    /// Per body: articulated inertia, `U` and `1/D` of the articulated-body algorithm
    /// (forward dynamics).
    pub(crate) aba: Vec<crate::algorithms::AbaBody>,
    /// Per body: world inertia and Coriolis operator, summed over the subtree (Coriolis
    /// matrix).
    pub(crate) coriolis_bodies: Vec<crate::algorithms::CoriolisBody>,
}

impl Data {
    /// Allocates every buffer for `model` (and keeps the model's body inertias in the form
    /// CRBA starts from: a `Data` belongs to the model it was made for).
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            parent_from_body: vec![Se3::identity(); n],
            world_from_body: vec![Se3::identity(); n],
            sin_cos: vec![(0.0, 1.0); n],
            v: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
            composite: vec![OriginInertia::zero(); n],
            world_subspace: vec![Motion::zero(); n],
            world_subspace_dot: vec![Motion::zero(); n],
            world_v: vec![Motion::zero(); n],
            tau: DVector::zeros(n),
            gravity: DVector::zeros(n),
            nle: DVector::zeros(n),
            qdd: DVector::zeros(n),
            mass: DMatrix::zeros(n, n),
            coriolis: DMatrix::zeros(n, n),
            mass_factor: DMatrix::zeros(n, n),
            jacobian: Matrix6xX::zeros(n),
            jacobian_dot: Matrix6xX::zeros(n),
            body_inertia: model
                .joints()
                .iter()
                .map(|j| OriginInertia::from(&j.inertia))
                .collect(),
            aba: vec![crate::algorithms::AbaBody::zero(); n],
            coriolis_bodies: vec![crate::algorithms::CoriolisBody::zero(); n],
        }
    }
}
