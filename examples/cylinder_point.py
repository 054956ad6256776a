"""A point tool on a UR5 following waypoints over a horizontal cylinder (a Python implicit
surface) at 5 N.

    python examples/cylinder_point.py
"""

import math

import numpy as np

import hfmc
from tasks_common import report, robots_dir, with_tool


class Cylinder:
    """Axis along y through (0.45, 0, 0), radius 0.1: ψ = (ρ² − r²)/(2r)."""

    c, r = np.array([0.45, 0.0, 0.0]), 0.1

    def value(self, a):
        d = np.asarray(a) - self.c
        return (d[0] ** 2 + d[2] ** 2 - self.r ** 2) / (2 * self.r)

    def gradient(self, a):
        d = np.asarray(a) - self.c
        return np.array([d[0], 0.0, d[2]]) / self.r

    def hessian(self, a):
        return np.diag([1.0, 0.0, 1.0]) / self.r


xml = (robots_dir() / "ur_description/urdf/ur5_robot.urdf").read_text()
xml = with_tool(xml, "tool0", "tip", (0, 0, 0.08), (math.pi, 0, 0), 0.2, (0, 0, 0.04), (1e-4, 1e-4, 2e-5))
robot = hfmc.Robot.from_urdf_string(xml)
cyl = hfmc.PointOnSurface(Cylinder())
path = hfmc.paths.waypoints(cyl, [(0.42, -0.05, 0.1), (0.49, 0.0, 0.1), (0.44, 0.06, 0.1)])
task = hfmc.Task(robot, cyl, path, frame="tip", wrench=(0, 0, 5, 0, 0, 0),
                 q_seed=[0.0, -1.9, 1.9, -1.57, -1.57, 0.0])
res = hfmc.simulate(task)
report("cylinder point", res)
