"""Tasks from Python (docs/tasks.md): paths, Task, its joint reference and controller,
hfmc.simulate, checked against Pinocchio along the recorded runs."""

from __future__ import annotations

import math
import os
import pathlib

import numpy as np
import pytest

import hfmc

from test_plant import Floor

ROBOTS = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
needs_robots = pytest.mark.skipif(ROBOTS is None, reason="EXAMPLE_ROBOT_DATA_DIR is not set")


def with_tool(xml: str, parent: str, name: str, xyz, rpy, mass, com, inertia) -> str:
    """The URDF text with a tool link fixed to `parent` (until Robot.with_tool lands)."""
    link = (
        f'<link name="{name}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{inertia[0]}" ixy="0" ixz="0" iyy="{inertia[1]}" '
        f'iyz="0" izz="{inertia[2]}"/></inertial></link>'
        f'<joint name="{name}_joint" type="fixed"><parent link="{parent}"/><child link="{name}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/></joint></robot>'
    )
    end = xml.rfind("</robot>")
    return xml[:end] + link


def ur5_disc_xml() -> str:
    xml = pathlib.Path(ROBOTS, "ur_description/urdf/ur5_robot.urdf").read_text()
    m, r = 1.0, 0.05
    return with_tool(xml, "tool0", "disc", (0, 0, 0.02), (math.pi, 0, 0), m, (0, 0, 0.01),
                     (m * r * r / 4, m * r * r / 4, m * r * r / 2))


UR5_SEED = [0.0, -1.9, 1.9, -1.57, -1.57, 0.0]


def ur5_raster_task() -> tuple[hfmc.Task, str]:
    xml = ur5_disc_xml()
    robot = hfmc.Robot.from_urdf_string(xml)
    table = hfmc.DiscOnPlane(point=(0, 0, 0.1), normal=(0, 0, 1), rim_radius=0.05)
    path = hfmc.paths.raster(table, corner=(0.35, -0.05, 0.1), along=(1, 0, 0), across=(0, 1, 0),
                             length=0.15, width=0.1, spacing=0.05, speed=0.1)
    task = hfmc.Task(robot, table, path, frame="disc", wrench=(0, 0, 15, 0, 0, 0), q_seed=UR5_SEED)
    return task, xml


def pinocchio_residual(xml: str, frame: str, res: hfmc.SimResult, every: int = 5,
                       locked: dict[str, float] | None = None) -> float:
    """max |M q̈ + C q̇ + N − τ − Jᵀ w| over the recorded run (Pinocchio's dynamics, q̈ from
    central differences of the recorded q̇ on the output grid)."""
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromXML(xml)
    if locked:
        q0 = pin.neutral(model)
        ids = []
        for name, v in locked.items():
            jid = model.getJointId(name)
            q0[model.joints[jid].idx_q] = v
            ids.append(jid)
        model = pin.buildReducedModel(model, ids, q0)
    data = model.createData()
    fid = model.getFrameId(frame)
    t, q, qd, tau = res.t, res.q, res.qd, res.tau
    w = np.hstack([res.force, res.torque])
    worst = 0.0
    for i in range(1, len(t) - 1, every):
        qdd = (qd[i + 1] - qd[i - 1]) / (t[i + 1] - t[i - 1])
        lhs = pin.rnea(model, data, q[i], qd[i], qdd) - tau[i]
        pin.computeJointJacobians(model, data, q[i])
        pin.updateFramePlacements(model, data)
        jac = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)
        worst = max(worst, float(np.max(np.abs(lhs - jac.T @ w[i]))))
    return worst


def check_run(task: hfmc.Task, res: hfmc.SimResult, xml: str, frame: str, locked=None) -> None:
    # drift-off at the integrator's tolerance (stabilised, γ = 5)
    assert np.max(np.abs(res.gap)) <= 1e-6
    # exact model: λ = λ_d to round-off
    assert np.max(np.abs(res.lam - res.lam_ref)) <= 1e-8
    # path error from q(0) on the reference
    assert np.max(np.abs(res.position - res.ref_position)) <= 1e-5
    # the controller handed out reproduces the recorded τ on the recorded states
    ctl = task.controller()
    for i in range(0, len(res.t), 97):
        tau = ctl.tau(res.t[i], res.q[i], res.qd[i], res.q_ref[i], res.qd_ref[i], res.qdd_ref[i])
        assert np.max(np.abs(tau - res.tau[i])) <= 1e-12 * (1 + np.max(np.abs(tau)))
        step = ctl.step(res.t[i], res.q[i], res.qd[i], res.q_ref[i], res.qd_ref[i], res.qdd_ref[i])
        assert np.array_equal(step["tau"], tau)
    # Pinocchio: M q̈ + C q̇ + N − τ = Jᵀ w. q̈ from differences of q̇ on the 1 ms grid: with
    # rtol = atol = 1e-9 the output's q̇ carries ~1e-8 rad/s, so q̈ ~1e-5 rad/s² (+ h²/6·q⃛),
    # times |M| ≲ 3 kg·m²: 1e-3 N·m leaves a margin of ~30 while Jᵀw is O(1–10) N·m.
    assert pinocchio_residual(xml, frame, res, locked=locked) <= 1e-3


@needs_robots
def test_ur5_raster_table_15N() -> None:
    task, xml = ur5_raster_task()
    ref = task.joint_reference()
    t_min, s_min = ref.sigma_min()
    assert s_min > 0.01 and 0.0 <= t_min <= task.path.duration
    q, qd, qdd = ref.eval(1.0)
    assert q.shape == qd.shape == qdd.shape == (6,)
    res = hfmc.simulate(task, rtol=1e-9, atol=1e-9, t_end=2.0)
    assert res.q.shape[1] == 6 and res.lam.shape[1] == 3
    assert np.allclose(res.force[:, 2], 15.0, atol=1e-8)
    check_run(task, res, xml, "disc")


@needs_robots
def test_panda_disc_on_sphere_rest_posture() -> None:
    xml = pathlib.Path(ROBOTS, "panda_description/urdf/panda.urdf").read_text()
    m, r = 0.5, 0.04
    xml = with_tool(xml, "panda_hand", "disc", (0, 0, 0.12), (math.pi, 0, 0), m, (0, 0, 0.01),
                    (m * r * r / 4, m * r * r / 4, m * r * r / 2))
    locked = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
    robot = hfmc.Robot.from_urdf_string(xml, lock_joints=locked)
    assert robot.dof == 7
    sphere = hfmc.DiscOnSphere(center=(0.5, 0, 0.1), radius=0.2, rim_radius=0.01)
    a0 = np.array([0.5, 0, 0.1])
    pts = [a0 + (0, 0, 0.2), a0 + (0.08, 0.05, 0.17), a0 + (-0.05, 0.1, 0.16)]
    path = hfmc.paths.waypoints(sphere, pts)
    rest = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]
    ramp = lambda t: (0, 0, 10 * min(1.0, t / 0.5) ** 2 * (3 - 2 * min(1.0, t / 0.5)), 0, 0, 0)  # noqa: E731
    task = hfmc.Task(robot, sphere, path, frame="disc", wrench=ramp, q_seed=rest, rest_posture=rest)
    res = hfmc.simulate(task, rtol=1e-9, atol=1e-9, t_end=1.5)
    check_run(task, res, xml, "disc", locked=locked)


@needs_robots
def test_point_tool_waypoints_on_cylinder() -> None:
    xml = pathlib.Path(ROBOTS, "ur_description/urdf/ur5_robot.urdf").read_text()
    xml = with_tool(xml, "tool0", "tip", (0, 0, 0.08), (math.pi, 0, 0), 0.2, (0, 0, 0.04), (1e-4, 1e-4, 2e-5))
    robot = hfmc.Robot.from_urdf_string(xml)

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

    cyl = hfmc.PointOnSurface(Cylinder())
    path = hfmc.paths.waypoints(cyl, [(0.42, -0.05, 0.1), (0.49, 0.0, 0.1), (0.44, 0.06, 0.1)])
    task = hfmc.Task(robot, cyl, path, frame="tip", wrench=(0, 0, 5, 0, 0, 0), q_seed=UR5_SEED)
    res = hfmc.simulate(task, rtol=1e-9, atol=1e-9, t_end=1.5)
    assert res.lam.shape[1] == 1
    check_run(task, res, xml, "tip")


def test_tasks_that_call_python_record_on_one_thread() -> None:
    """A task whose evaluation calls into Python (a PointOnSurface on a Python object, a
    custom path, a wrench function) keeps its full record on the calling thread: recording
    threads would only take turns at the GIL. Built-in surfaces, paths and constant
    wrenches do not call Python."""

    robot = hfmc.Robot.paper_arm()
    sphere = hfmc.DiscOnSphere(center=(1, 0, 0.2), radius=0.4, rim_radius=0.02)
    native = hfmc.Task(robot, sphere, hfmc.paths.great_circles(sphere), frame="ee")
    assert not native._calls_python
    ramp = hfmc.Task(robot, sphere, hfmc.paths.great_circles(sphere), frame="ee",
                     wrench=lambda t: (0, 0, 20 * min(t, 1.0), 0, 0, 0))
    assert ramp._calls_python
    custom = hfmc.paths.custom(lambda t: (np.eye(4), np.zeros(6), np.zeros(6)), 1.0)
    assert hfmc.Task(robot, sphere, custom, frame="ee")._calls_python
    py_plane = hfmc.PointOnSurface(Floor())
    on_py = hfmc.paths.waypoints(py_plane, [(0.6, 0.0, 0.0), (0.7, 0.0, 0.0)])
    assert hfmc.Task(robot, py_plane, on_py, frame="ee")._calls_python
    rust_sphere = hfmc.PointOnSurface.sphere((1, 0, 0.2), 0.4)
    assert not hfmc.Task(robot, rust_sphere, hfmc.paths.great_circles(sphere), frame="ee")._calls_python


def test_paths_and_errors() -> None:
    sphere = hfmc.DiscOnSphere(center=(1, 0, 0.2), radius=0.4, rim_radius=0.02)
    p = hfmc.paths.great_circles(sphere)
    assert p.duration == 3.0 and p.breakpoints == [1.0, 2.0]
    s = p.eval(0.5)
    assert s["pose"].shape == (4, 4) and s["twist"].shape == (6,) and s["twist_dot"].shape == (6,)
    # on the sphere, disc axis along the normal
    a = s["pose"][:3, 3]
    assert abs(np.linalg.norm(a - (1, 0, 0.2)) - 0.4) < 1e-14
    plane = hfmc.DiscOnPlane(point=(0, 0, 0), normal=(0, 0, 1), rim_radius=0.02)
    with pytest.raises(hfmc.InputError):
        hfmc.paths.waypoints(plane, [(0, 0, 0)])
    with pytest.raises(hfmc.InputError):
        hfmc.paths.raster(sphere, (0, 0, 0), (1, 0, 0), (0, 1, 0), 0.1, 0.1, 0.05)
    c = hfmc.paths.custom(lambda t: (np.eye(4), np.zeros(6), np.zeros(6)), 1.0)
    assert c.duration == 1.0
    assert np.array_equal(c.eval(0.3)["pose"], np.eye(4))
    robot = hfmc.Robot.paper_arm()
    task = hfmc.Task(robot, sphere, p, frame="ee")
    with pytest.raises(hfmc.InputError, match="plant"):
        hfmc.simulate(task, plant=object())


def test_defaults_come_from_rust() -> None:
    d = hfmc._hfmc.task_defaults()
    assert d["speed"] == 0.05 and d["kp"] == 10.0 and d["kd"] == 2 * math.sqrt(10.0)
    assert d["partition_dt"] == 0.3 and d["rtol"] == 1e-6 and d["gamma"] == 5.0
    assert list(d["heading"]) == [1.0, 0.0, 0.0] and d["integrator"] == "adams"
    assert d["sliding_velocity_scale"] == 1e-3 == hfmc.Plant().sliding_velocity_scale
    # the Python signatures leave them to Rust (None) and say so
    import inspect

    for fn, keys in [(hfmc.paths.waypoints, ["speed", "spin_rate", "heading", "dwell"]),
                     (hfmc.simulate, ["rtol", "atol", "gamma", "output_dt", "integrator"]),
                     (hfmc.Plant, ["sliding_velocity_scale"])]:
        sig = inspect.signature(fn)
        for k in keys:
            assert sig.parameters[k].default is None, (fn, k)
