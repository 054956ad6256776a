"""A point tool on a UR5 following waypoints over a horizontal cylinder at 5 N.

The cylinder is the ready-made implicit surface `hfmc.PointOnSurface.cylinder`; any Python
object with value(a), gradient(a) and hessian(a) works the same way
(`hfmc.PointOnSurface(my_surface)`).

    python examples/cylinder_point.py
"""

import hfmc
from tasks_common import flip_x, report, robots_dir

ur5 = hfmc.Robot.from_urdf(robots_dir() / "ur_description/urdf/ur5_robot.urdf")
robot = ur5.with_tool(parent="tool0", name="tip", offset=flip_x(0.08), mass=0.2,
                      com=(0, 0, 0.04), inertia=[[1e-4, 0, 0], [0, 1e-4, 0], [0, 0, 2e-5]])
# axis along y through (0.45, 0, 0), radius 0.1
cyl = hfmc.PointOnSurface.cylinder(point=(0.45, 0, 0), axis=(0, 1, 0), radius=0.1)
path = hfmc.paths.waypoints(cyl, [(0.42, -0.05, 0.1), (0.49, 0.0, 0.1), (0.44, 0.06, 0.1)])
task = hfmc.Task(robot, cyl, path, frame="tip", wrench=(0, 0, 5, 0, 0, 0),
                 q_seed=[0.0, -1.9, 1.9, -1.57, -1.57, 0.0])
res = hfmc.simulate(task)
report("cylinder point", res)
