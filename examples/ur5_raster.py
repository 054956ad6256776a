"""A UR5 (example-robot-data) with a 1 kg disc on tool0 rastering a table at 15 N.

    python examples/ur5_raster.py [out.mcap]
"""

import sys

import hfmc
from tasks_common import disc_inertia, flip_x, report, robots_dir

ur5 = hfmc.Robot.from_urdf(robots_dir() / "ur_description/urdf/ur5_robot.urdf")
robot = ur5.with_tool(parent="tool0", name="disc", offset=flip_x(0.02), mass=1.0,
                      com=(0, 0, 0.01), inertia=disc_inertia(1.0, 0.05))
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
