//! `control_step/<robot>`: one full evaluation of the hybrid controller (34) — M, C q̇ + N, J,
//! J̇ q̇, E_q, M_λ, B_u, Ḃ_u u̇, λ_d (50), both laws and τ — for the paper arm on the
//! paper's sphere and the UR5 on a sphere through its tool; computed torque both loops.
//! `control_step_apd/<robot>` does the same with augmented PD (adds C and J̇).

mod common;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::DiscOnSphere;
use hfmc_core::control::*;
use hfmc_core::partition::{Partition, PartitionSchedule};
use hfmc_core::{Data, algorithms};

fn bench(c: &mut Criterion) {
    for r in common::robots() {
        if r.name == "panda" {
            continue;
        }
        let m = &r.model;
        let (q, v, a) = common::state(m.dof(), 7);
        let mut d = Data::new(m);
        let pose = algorithms::frame_pose(m, &mut d, &q, r.tool).unwrap();
        let sphere = DiscOnSphere::new(pose.trans - pose.rot.column(2) * 0.4, 0.4, 0.02).unwrap();
        let sys = ConstrainedRobot::new(m.clone(), sphere, r.tool).unwrap();
        let mut cd = ConstrainedData::new(&sys);
        let p = Partition::at(&sys, &mut cd, &q).unwrap();
        let schedule = PartitionSchedule::constant(p);
        let gains = Gains::paper(sys.free_dof());
        let field = || Box::new(ConstantWrench::normal_force(20.0)) as Box<dyn WrenchField>;
        let q_ref: Vec<f64> = q.iter().map(|x| x + 0.01).collect();
        let reference = JointReference {
            q: &q_ref,
            qd: &v,
            qdd: &a,
        };
        let id = if r.name == "ur5" {
            "ur5_sphere"
        } else {
            r.name
        };
        let mut ct = HybridController::new(
            &sys,
            ComputedTorque::new(gains.clone()),
            ForceComputedTorque,
            schedule.clone(),
            field(),
            ConePolicy::Report,
        )
        .unwrap();
        c.bench_function(&format!("control_step/{id}"), |b| {
            b.iter(|| {
                ct.step(&sys, 0.1, black_box(&q), black_box(&v), &reference)
                    .unwrap();
            })
        });
        let mut apd = HybridController::new(
            &sys,
            AugmentedPd::new(gains),
            ForceComputedTorque,
            schedule,
            field(),
            ConePolicy::Report,
        )
        .unwrap();
        c.bench_function(&format!("control_step_apd/{id}"), |b| {
            b.iter(|| {
                apd.step(&sys, 0.1, black_box(&q), black_box(&v), &reference)
                    .unwrap();
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
