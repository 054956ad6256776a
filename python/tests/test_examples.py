"""The task examples of the README (examples/*.py) run as a user runs them, and meet the
accuracy the tasks issue asks of them: drift ≤ 1e-6 m, |λ − λ_d| at round-off with the
exact model, and a path error ≤ 1e-5 m (q(0) is on the reference)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# |λ − λ_d| is an identity of (34) with (18) on the exact model: round-off of λ ~ 20 N
# through M_λ (cond ≲ 1e3 on these paths) stays far below 1e-9 N (measured ≤ 7e-14).
LAMBDA_TOL = 1e-9
DRIFT_TOL = 1e-6  # the limit; measured ≤ 6e-8 at rtol = atol = 1e-6
PATH_TOL = 1e-5  # the limit; measured ≤ 7e-8


@pytest.mark.parametrize("script", ["ur5_raster.py", "panda_sphere.py", "cylinder_point.py"])
def test_example_runs_and_is_accurate(script: str, ur5_urdf: Path) -> None:
    # ur5_urdf: the fixture skips (fails under CI=true) without example-robot-data
    env = dict(os.environ)
    env.setdefault("EXAMPLE_ROBOT_DATA_DIR", str(ur5_urdf.parents[2]))
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / script)],
        cwd=EXAMPLES,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    value = {
        key: float(re.search(rf"{re.escape(label)}\s+(\S+)", out.stdout).group(1))
        for key, label in [("gap", "max |gap|"), ("lam", "max |λ − λ_d|"), ("path", "max path error")]
    }
    assert value["gap"] <= DRIFT_TOL, out.stdout
    assert value["lam"] <= LAMBDA_TOL, out.stdout
    assert value["path"] <= PATH_TOL, out.stdout
