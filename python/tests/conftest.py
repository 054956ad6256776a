"""Shared fixtures: where the robot descriptions are.

example-robot-data's ``robots/`` folder comes from ``$EXAMPLE_ROBOT_DATA_DIR``
(scripts/test-all.sh sets it); if unset, from the ``cmeel.prefix`` tree of the installed
PyPI package ``example-robot-data``. Tests that need a robot description that cannot be
found are skipped with the reason — except under ``CI=true``, where a missing
description fails the test (a CI run must not pass by skipping the UR5 and Panda checks),
and only ``$EXAMPLE_ROBOT_DATA_DIR`` counts (no fallback: CI sets it, as test-all.sh does).
``test_conftest_ci.py`` checks both behaviours.
"""

from __future__ import annotations

import os
import site
import sysconfig
from pathlib import Path
from typing import Optional

import pytest

REPO = Path(__file__).resolve().parents[2]
PAPER_ARM_URDF = REPO / "models" / "paper_arm.urdf"
_ERD_SUBDIR = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


def running_in_ci() -> bool:
    """``CI`` is set to ``true`` or ``1`` (GitHub Actions, GitLab CI and .ci/run set it)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1")


def _missing(reason: str) -> None:
    """Skips the test, or fails it under CI."""
    if running_in_ci():
        pytest.fail(f"CI=true and {reason}", pytrace=False)
    pytest.skip(reason)


def example_robot_data_dir() -> Optional[Path]:
    """example-robot-data's robots/ folder, or None."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    if env:
        return Path(env)
    if running_in_ci():
        return None
    paths = sysconfig.get_paths()
    candidates = [paths["purelib"], paths["platlib"], *site.getsitepackages()]
    for base in candidates:
        d = Path(base) / _ERD_SUBDIR
        if d.is_dir():
            return d
    return None


def example_robot(relative: str) -> Path:
    """A file under example-robot-data's robots/ folder (skips the test if missing, fails
    it under CI)."""
    d = example_robot_data_dir()
    if d is None:
        _missing(
            "example-robot-data not found: set EXAMPLE_ROBOT_DATA_DIR to its robots/ folder "
            "or pip install example-robot-data"
        )
        raise AssertionError("unreachable")  # pytest.skip/fail raise
    path = d / relative
    if not path.is_file():
        _missing(f"{path} does not exist (EXAMPLE_ROBOT_DATA_DIR={d})")
    return path


@pytest.fixture(scope="session")
def ur5_urdf() -> Path:
    return example_robot("ur_description/urdf/ur5_robot.urdf")


@pytest.fixture(scope="session")
def panda_urdf() -> Path:
    return example_robot("panda_description/urdf/panda.urdf")


@pytest.fixture(scope="session")
def paper_arm_urdf() -> Path:
    if not PAPER_ARM_URDF.is_file():
        pytest.skip(f"{PAPER_ARM_URDF} does not exist yet")
    return PAPER_ARM_URDF
