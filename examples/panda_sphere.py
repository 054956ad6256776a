"""A Panda (fingers locked, 7 DOF) holding a disc on a sphere while its null space (the
elbow) is drawn to a rest posture; the force ramps up to 10 N over 0.5 s.

    python examples/panda_sphere.py
"""


import numpy as np

import hfmc
from tasks_common import disc_inertia, flip_x, report, robots_dir

panda = hfmc.Robot.from_urdf(robots_dir() / "panda_description/urdf/panda.urdf",
                             lock_joints={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02})
robot = panda.with_tool(parent="panda_hand", name="disc", offset=flip_x(0.12), mass=0.5,
                        com=(0, 0, 0.01), inertia=disc_inertia(0.5, 0.04))
sphere = hfmc.DiscOnSphere(center=(0.5, 0, 0.1), radius=0.2, rim_radius=0.01)
a0 = np.array([0.5, 0, 0.1])
path = hfmc.paths.waypoints(sphere, [a0 + (0, 0, 0.2), a0 + (0.08, 0.05, 0.17), a0 + (-0.05, 0.1, 0.16)])
rest = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]


def ramp(t: float):
    s = min(1.0, t / 0.5)
    return (0, 0, 10 * s * s * (3 - 2 * s), 0, 0, 0)


task = hfmc.Task(robot, sphere, path, frame="disc", wrench=ramp, q_seed=rest, rest_posture=rest)
res = hfmc.simulate(task)
report("panda sphere", res)
print(f"  elbow (q4) at the end {res.q[-1, 3]:.4f} rad, rest {rest[3]}")
