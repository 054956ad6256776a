"""A UR5 (example-robot-data) with a 1 kg disc on tool0 rastering a table at 15 N.

    python examples/ur5_raster.py [out.mcap]
"""

import math
import sys

import hfmc
from tasks_common import report, robots_dir, with_tool

xml = (robots_dir() / "ur_description/urdf/ur5_robot.urdf").read_text()
m, r = 1.0, 0.05
xml = with_tool(xml, "tool0", "disc", (0, 0, 0.02), (math.pi, 0, 0), m, (0, 0, 0.01),
                (m * r * r / 4, m * r * r / 4, m * r * r / 2))
robot = hfmc.Robot.from_urdf_string(xml)
table = hfmc.DiscOnPlane(point=(0, 0, 0.1), normal=(0, 0, 1), rim_radius=0.05)
path = hfmc.paths.raster(table, corner=(0.35, -0.05, 0.1), along=(1, 0, 0), across=(0, 1, 0),
                         length=0.15, width=0.1, spacing=0.05, speed=0.1)
task = hfmc.Task(robot, table, path, frame="disc", wrench=(0, 0, 15, 0, 0, 0),
                 q_seed=[0.0, -1.9, 1.9, -1.57, -1.57, 0.0])
t, s = task.joint_reference().sigma_min()
print(f"path {path.duration:.2f} s, σ_min(J) = {s:.3f} at t = {t:.2f} s")
res = hfmc.simulate(task, t_end=10.0)
report("ur5 raster", res)
if len(sys.argv) > 1:
    res.save_mcap(sys.argv[1])
