"""The robot-description fixtures skip outside CI and fail under ``CI=true`` when
example-robot-data is missing: a child pytest runs a test that needs the Panda URDF."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Dict, Optional

HERE = Path(__file__).resolve().parent
CHILD_TEST = f"{HERE / 'test_inputs.py'}::test_panda_mimic"


def _child(ci: Optional[str], erd: Optional[str]) -> subprocess.CompletedProcess:
    env: Dict[str, str] = dict(os.environ)
    env.pop("CI", None)
    env.pop("EXAMPLE_ROBOT_DATA_DIR", None)
    if ci is not None:
        env["CI"] = ci
    if erd is not None:
        env["EXAMPLE_ROBOT_DATA_DIR"] = erd
    return subprocess.run(
        [sys.executable, "-m", "pytest", CHILD_TEST, "-q", "-rs", "-p", "no:cacheprovider"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_missing_robot_data_fails_under_ci(tmp_path: Path) -> None:
    # variable unset: under CI there is no fallback to the installed package
    r = _child("true", None)
    assert r.returncode != 0, r.stdout + r.stderr
    assert "CI=true and example-robot-data not found" in r.stdout, r.stdout
    # variable set to a folder without the robots
    r = _child("true", str(tmp_path))
    assert r.returncode != 0, r.stdout + r.stderr
    assert "CI=true and" in r.stdout and "does not exist" in r.stdout, r.stdout


def test_missing_robot_data_skips_outside_ci(tmp_path: Path) -> None:
    r = _child(None, str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 skipped" in r.stdout and "does not exist" in r.stdout, r.stdout
    r = _child("false", str(tmp_path))
    assert r.returncode == 0 and "1 skipped" in r.stdout, r.stdout
