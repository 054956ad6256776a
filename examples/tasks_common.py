"""Shared pieces of the task examples: the example-robot-data folder and a tool link added
to a URDF text (until hfmc.Robot.with_tool lands)."""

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


def with_tool(xml: str, parent: str, name: str, xyz, rpy, mass, com, inertia) -> str:
    link = (
        f'<link name="{name}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{inertia[0]}" ixy="0" ixz="0" iyy="{inertia[1]}" '
        f'iyz="0" izz="{inertia[2]}"/></inertial></link>'
        f'<joint name="{name}_joint" type="fixed"><parent link="{parent}"/><child link="{name}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/></joint></robot>'
    )
    return xml[: xml.rfind("</robot>")] + link


def report(name: str, res) -> None:
    print(f"{name}: {len(res.t)} samples, {res.stats['steps']} steps")
    print(f"  max |gap|            {np.max(np.abs(res.gap)):.2e} m")
    print(f"  max |λ − λ_d|        {np.max(np.abs(res.lam - res.lam_ref)):.2e} N")
    print(f"  max path error       {np.max(np.abs(res.position - res.ref_position)):.2e} m")
    print(f"  normal force (mean)  {np.mean(res.force[:, 2]):.6f} N")
