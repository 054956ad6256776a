//! Not a timing benchmark: runs one call a given number of times, for instruction counts
//! under `valgrind --tool=callgrind` (repeatable on a shared, noisy machine, unlike
//! timings). Instructions per call = (count at 2N − count at N) / N.
//!
//!   target/release/deps/count-* <call> <robot> <N>
//!
//! `call`: fk, velocity, rnea, crba, coriolis, jacobian, jdot_qdot, forward_dynamics, constrained_fd,
//! control_step; `robot`: paper_arm, ur5, panda (the states of the criterion benchmarks).
//! `rhs` (one right-hand side of the paper's polishing run, as `simulate/rhs`) and
//! `polish_sphere` (the whole run, states only, as `simulate/polish_sphere`) ignore `robot`.

mod common;

use std::hint::black_box;

use hfmc_core::Data;
use hfmc_core::algorithms::*;
use hfmc_core::constrained::{ConstrainedData, ConstrainedRobot};
use hfmc_core::constraints::DiscOnSphere;
use hfmc_core::control::*;
use hfmc_core::partition::{Partition, PartitionSchedule};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if args.len() < 3 {
        eprintln!("usage: count <call> <robot> <N>");
        return;
    }
    let (call, robot, n): (&str, &str, usize) = (&args[0], &args[1], args[2].parse().unwrap());
    if call == "rhs" || call == "polish_sphere" {
        run_polish(call, n);
        return;
    }
    let r = common::robots()
        .into_iter()
        .find(|r| r.name == robot)
        .expect("robot");
    let m = &r.model;
    let (q, v, a) = common::state(m.dof(), 42);
    let mut d = Data::new(m);
    let pose = frame_pose(m, &mut d, &q, r.tool).unwrap();
    let sphere = DiscOnSphere::new(pose.trans - pose.rot.column(2) * 0.4, 0.4, 0.02).unwrap();
    let sys = ConstrainedRobot::new(m.clone(), sphere, r.tool).unwrap();
    let mut cd = ConstrainedData::new(&sys);
    let p = Partition::at(&sys, &mut cd, &q).unwrap();
    let mut ct = HybridController::new(
        &sys,
        ComputedTorque::new(Gains::paper(sys.free_dof())),
        ForceComputedTorque,
        PartitionSchedule::constant(p),
        Box::new(ConstantWrench::normal_force(20.0)) as Box<dyn WrenchField>,
        ConePolicy::Report,
    )
    .unwrap();
    let q_ref: Vec<f64> = q.iter().map(|x| x + 0.01).collect();
    let reference = JointReference {
        q: &q_ref,
        qd: &v,
        qdd: &a,
    };
    for _ in 0..n {
        match call {
            "fk" => {
                forward_kinematics(m, &mut d, black_box(&q)).unwrap();
            }
            "velocity" => {
                frame_velocity(m, &mut d, black_box(&q), black_box(&v), r.tool).unwrap();
            }
            "rnea" => {
                rnea(m, &mut d, black_box(&q), black_box(&v), black_box(&a)).unwrap();
            }
            "crba" => {
                mass_matrix(m, &mut d, black_box(&q)).unwrap();
            }
            "coriolis" => {
                coriolis_matrix(m, &mut d, black_box(&q), black_box(&v)).unwrap();
            }
            "jacobian" => {
                frame_jacobian(m, &mut d, black_box(&q), r.tool).unwrap();
            }
            "jdot_qdot" => {
                frame_jdot_qdot(m, &mut d, black_box(&q), black_box(&v), r.tool).unwrap();
            }
            "forward_dynamics" => {
                forward_dynamics(m, &mut d, black_box(&q), black_box(&v), black_box(&a)).unwrap();
            }
            "constrained_fd" => {
                sys.forward_dynamics(&mut cd, black_box(&q), black_box(&v), black_box(&a))
                    .unwrap();
            }
            "control_step" => {
                ct.step(&sys, 0.1, black_box(&q), black_box(&v), &reference)
                    .unwrap();
            }
            _ => panic!("unknown call {call}"),
        }
        black_box(&d);
    }
}

/// `rhs` and `polish_sphere`: the closed loop of the paper's polishing run.
fn run_polish(call: &str, n: usize) {
    use hfmc_sim::scenarios::{PolishSphere, Recording};
    let cfg = PolishSphere {
        recording: Recording::States,
        ..Default::default()
    };
    if call == "polish_sphere" {
        for _ in 0..n {
            black_box(cfg.run().unwrap());
        }
        return;
    }
    let mut prepared = cfg.prepare().unwrap();
    let (t, z) = (0.37, prepared.initial_state().to_vec());
    let mut dz = vec![0.0; z.len()];
    for _ in 0..n {
        prepared.rhs(black_box(t), black_box(&z), &mut dz).unwrap();
        black_box(&dz);
    }
}
