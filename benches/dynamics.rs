//! Dynamics benchmarks: `rnea/<robot>`, `crba/<robot>`, `coriolis/<robot>`,
//! `jacobian/<robot>` (body-frame Jacobian of the tool frame), `jdot_qdot/<robot>` (`J̇ q̇`
//! of the tool frame), `forward_dynamics/<robot>` and `constrained_fd/<robot>` (the
//! constrained forward dynamics (18) with (26) under a disc-on-sphere contact of the tool,
//! m = 3, position and velocity update included), for the paper arm, the UR5 and the Panda.
//! `benches/pinocchio/bench.cpp` times Pinocchio's counterparts on the same states.

mod common;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hfmc_core::Data;
use hfmc_core::algorithms::*;
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::DiscOnSphere;

fn bench(c: &mut Criterion) {
    for r in common::robots() {
        let m = &r.model;
        let (q, v, a) = common::state(m.dof(), 42);
        let mut d = Data::new(m);
        c.bench_function(&format!("rnea/{}", r.name), |b| {
            b.iter(|| {
                rnea(m, &mut d, black_box(&q), black_box(&v), black_box(&a)).unwrap();
            })
        });
        c.bench_function(&format!("crba/{}", r.name), |b| {
            b.iter(|| {
                mass_matrix(m, &mut d, black_box(&q)).unwrap();
            })
        });
        c.bench_function(&format!("coriolis/{}", r.name), |b| {
            b.iter(|| {
                coriolis_matrix(m, &mut d, black_box(&q), black_box(&v)).unwrap();
            })
        });
        c.bench_function(&format!("jacobian/{}", r.name), |b| {
            b.iter(|| {
                frame_jacobian(m, &mut d, black_box(&q), r.tool).unwrap();
            })
        });
        c.bench_function(&format!("jdot_qdot/{}", r.name), |b| {
            b.iter(|| {
                frame_jdot_qdot(m, &mut d, black_box(&q), black_box(&v), r.tool).unwrap();
            })
        });
        c.bench_function(&format!("forward_dynamics/{}", r.name), |b| {
            b.iter(|| {
                forward_dynamics(m, &mut d, black_box(&q), black_box(&v), black_box(&a)).unwrap();
            })
        });
        // a sphere of radius 0.4 under the tool at q, the disc of radius 0.02 on it
        let pose = frame_pose(m, &mut d, &q, r.tool).unwrap();
        let sphere = DiscOnSphere::new(pose.trans - pose.rot.column(2) * 0.4, 0.4, 0.02).unwrap();
        let sys = ConstrainedRobot::new(m.clone(), sphere, r.tool).unwrap();
        let mut cd = ConstrainedData::new(&sys);
        c.bench_function(&format!("constrained_fd/{}", r.name), |b| {
            b.iter(|| {
                sys.forward_dynamics(&mut cd, black_box(&q), black_box(&v), black_box(&a))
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
