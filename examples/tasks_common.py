"""Shared pieces of the task examples: the example-robot-data folder and the tools mounted
with hfmc.Robot.with_tool."""

from __future__ import annotations

import os
import pathlib
import sys

import numpy as np


def robots_dir() -> pathlib.Path:
    d = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    if d is None:
        import sysconfig

        d = str(pathlib.Path(sysconfig.get_paths()["purelib"], "cmeel.prefix/share/example-robot-data/robots"))
    p = pathlib.Path(d)
    if not p.is_dir():
        sys.exit(f"example-robot-data not found at {p} (pip install example-robot-data)")
    return p


def flip_x(z: float) -> np.ndarray:
    """The 4×4 parent ← tool transform of a tool turned half a turn about x, its origin
    `z` along the parent's z axis (the tool's z axis then points back at the flange)."""
    t = np.diag([1.0, -1.0, -1.0, 1.0])
    t[2, 3] = z
    return t


def disc_inertia(m: float, r: float) -> np.ndarray:
    """A thin disc of mass m and radius r about its centre, axis z."""
    return np.diag([m * r * r / 4, m * r * r / 4, m * r * r / 2])


def report(name: str, res) -> None:
    print(f"{name}: {len(res.t)} samples, {res.stats['steps']} steps")
    print(f"  max |gap|            {np.max(np.abs(res.gap)):.2e} m")
    print(f"  max |λ − λ_d|        {np.max(np.abs(res.lam - res.lam_ref)):.2e} N")
    print(f"  max path error       {np.max(np.abs(res.position - res.ref_position)):.2e} m")
    print(f"  normal force (mean)  {np.mean(res.force[:, 2]):.6f} N")
