//! Robots and fixed-seed states for the benchmarks.
#![allow(dead_code)]

use std::path::PathBuf;

use hfmc_core::urdf::{UrdfOptions, from_urdf_file};
use hfmc_core::{FrameId, Model};

/// A benchmark robot and its tool frame.
pub struct BenchRobot {
    pub name: &'static str,
    pub model: Model,
    pub tool: FrameId,
}

/// `EXAMPLE_ROBOT_DATA_DIR`: example-robot-data's `robots/` folder.
pub fn example_robot_data() -> Option<PathBuf> {
    match std::env::var_os("EXAMPLE_ROBOT_DATA_DIR") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            // under CI a missing robot set is an error, not a smaller benchmark
            let ci = std::env::var("CI")
                .is_ok_and(|v| matches!(v.trim().to_ascii_lowercase().as_str(), "true" | "1"));
            assert!(
                !ci,
                "CI=true and EXAMPLE_ROBOT_DATA_DIR is not set: the ur5 and panda benchmarks \
                 need example-robot-data's robots/ folder"
            );
            eprintln!(
                "EXAMPLE_ROBOT_DATA_DIR is not set: benchmarking the paper arm only \
                 (set it to example-robot-data's robots/ folder for ur5 and panda)"
            );
            None
        }
    }
}

/// The paper arm, and the UR5 and the Panda when example-robot-data is available.
pub fn robots() -> Vec<BenchRobot> {
    let arm = hfmc_core::robots::paper_arm();
    let ee = arm.frame_id("ee").unwrap();
    let mut v = vec![BenchRobot {
        name: "paper_arm",
        model: arm,
        tool: ee,
    }];
    if let Some(dir) = example_robot_data() {
        for (name, file, tool) in [
            ("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0"),
            (
                "panda",
                "panda_description/urdf/panda.urdf",
                "panda_hand_tcp",
            ),
        ] {
            let model = from_urdf_file(dir.join(file), &UrdfOptions::default())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let tool = model.frame_id(tool).unwrap();
            v.push(BenchRobot { name, model, tool });
        }
    }
    v
}

/// A fixed-seed state (a small LCG, so the benches need no extra dependency).
pub fn state(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let q = (0..n).map(|_| 3.0 * next()).collect();
    let v = (0..n).map(|_| 2.0 * next()).collect();
    let a = (0..n).map(|_| 2.0 * next()).collect();
    (q, v, a)
}
