"""Shared fixtures: where the robot descriptions are.

example-robot-data's ``robots/`` folder comes from ``$EXAMPLE_ROBOT_DATA_DIR``
(scripts/test-all.sh sets it); if unset, from the ``cmeel.prefix`` tree of the installed
PyPI package ``example-robot-data``. Tests that need a robot description that cannot be
found are skipped with the reason, never failed.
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


def example_robot_data_dir() -> Optional[Path]:
    """example-robot-data's robots/ folder, or None."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    if env:
        return Path(env)
    paths = sysconfig.get_paths()
    candidates = [paths["purelib"], paths["platlib"], *site.getsitepackages()]
    for base in candidates:
        d = Path(base) / _ERD_SUBDIR
        if d.is_dir():
            return d
    return None


def example_robot(relative: str) -> Path:
    """A file under example-robot-data's robots/ folder (skips the test if missing)."""
    d = example_robot_data_dir()
    if d is None:
        pytest.skip(
            "example-robot-data not found: set EXAMPLE_ROBOT_DATA_DIR to its robots/ folder "
            "or pip install example-robot-data"
        )
    path = d / relative
    if not path.is_file():
        pytest.skip(f"{path} does not exist (EXAMPLE_ROBOT_DATA_DIR={d})")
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
