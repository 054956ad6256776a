//! The tests that need example-robot-data (`common::example_robot`) skip when
//! `EXAMPLE_ROBOT_DATA_DIR` is not set, and fail under `CI=true`: the test binary runs its own
//! `needs_the_ur5` test as a child process with the variable removed.

use crate::common;

use std::process::Command;

#[test]
fn needs_the_ur5() {
    if let Some(ur5) = common::example_robot("ur_description/urdf/ur5_robot.urdf") {
        assert_eq!(ur5.dof(), 6);
    }
}

/// `(passed, stdout + stderr)` of the child.
fn child(ci: Option<&str>) -> (bool, String) {
    // the test's name in this binary: its module path without the crate's name
    let test = match module_path!().split_once("::") {
        Some((_, module)) => format!("{module}::needs_the_ur5"),
        None => "needs_the_ur5".to_string(),
    };
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args([test.as_str(), "--exact", "--nocapture"])
        .env_remove("EXAMPLE_ROBOT_DATA_DIR")
        .env_remove("CI");
    if let Some(ci) = ci {
        cmd.env("CI", ci);
    }
    let out = cmd.output().unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.success(), text)
}

#[test]
fn missing_robot_data_fails_under_ci_and_skips_otherwise() {
    for ci in ["true", "TRUE", "1"] {
        let (passed, text) = child(Some(ci));
        assert!(!passed, "CI={ci}: the child passed:\n{text}");
        assert!(
            text.contains("CI=true and EXAMPLE_ROBOT_DATA_DIR is not set"),
            "CI={ci}: {text}"
        );
    }
    for ci in [None, Some("false"), Some("")] {
        let (passed, text) = child(ci);
        assert!(passed, "CI={ci:?}: the child failed:\n{text}");
        assert!(text.contains("skipping the checks"), "CI={ci:?}: {text}");
    }
}
