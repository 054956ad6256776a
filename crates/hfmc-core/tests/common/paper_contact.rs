//! The paper arm pressing a sphere through its disc at a fixed configuration, and a
//! hybrid controller for it: the set-up of the force-loop tests (`force_pi.rs`,
//! `force_modes.rs`).

use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::DiscOnSphere;
use hfmc_core::control::{
    ComputedTorque, ConePolicy, ConstantWrench, ForceLaw, Gains, HybridController,
};
use hfmc_core::partition::{Partition, PartitionSchedule};
use hfmc_core::{Data, algorithms};

/// The configuration of every test (the sphere touches the disc there).
pub const Q: [f64; 6] = [0.1, 0.5, -1.0, 0.3, 0.2, 0.0];

/// The paper arm's `ee` on a sphere of radius 0.4 (rim 0.02) touching it at [`Q`].
pub fn paper_system() -> ConstrainedRobot<DiscOnSphere> {
    let arm = hfmc_core::robots::paper_arm();
    let mut d = Data::new(&arm);
    let pose = algorithms::frame_pose(&arm, &mut d, &Q, arm.frame_id("ee").unwrap()).unwrap();
    let sphere = DiscOnSphere::new(pose.trans - pose.rot.column(2) * 0.4, 0.4, 0.02).unwrap();
    ConstrainedRobot::with_frame_name(arm, sphere, "ee").unwrap()
}

/// Computed torque with the paper's gains, `force`, the partition at [`Q`], 20 N.
pub fn controller<FL: ForceLaw>(
    sys: &ConstrainedRobot<DiscOnSphere>,
    force: FL,
) -> HybridController<ComputedTorque, FL> {
    let mut cd = ConstrainedData::new(sys);
    let p = Partition::at(sys, &mut cd, &Q).unwrap();
    HybridController::new(
        sys,
        ComputedTorque::new(Gains::paper(3)),
        force,
        PartitionSchedule::constant(p),
        Box::new(ConstantWrench::normal_force(20.0)),
        ConePolicy::Report,
    )
    .unwrap()
}
