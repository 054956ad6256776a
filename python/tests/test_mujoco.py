"""hfmc.mujoco: the exporter's accessors (``Robot.joints`` / ``Robot.frames``) against
Pinocchio and the URDF text, the MJCF's dynamics against hfmc's, and the paper's run in
MuJoCo with the contact parameters docs/mujoco.md recommends and with MuJoCo's defaults.

Run with ``-s`` to see the measured figures (they are quoted in docs/mujoco.md)."""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, Tuple

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import hfmc
import hfmc.mujoco as hm
from conftest import example_robot

UR5 = "ur_description/urdf/ur5_robot.urdf"
PANDA = "panda_description/urdf/panda.urdf"
PANDA_LOCKS = {"panda_finger_joint1": 0.01, "panda_finger_joint2": 0.025}
PAPER_ARM_URDF = Path(__file__).resolve().parents[2] / "models" / "paper_arm.urdf"


def _robots() -> Dict[str, Tuple[hfmc.Robot, Path]]:
    return {
        "paper_arm": (hfmc.Robot.from_urdf(PAPER_ARM_URDF), PAPER_ARM_URDF),
        "ur5": (hfmc.Robot.from_urdf(example_robot(UR5)), example_robot(UR5)),
        "panda": (
            hfmc.Robot.from_urdf(example_robot(PANDA), lock_joints=PANDA_LOCKS),
            example_robot(PANDA),
        ),
    }


def _pin_model(name: str, path: Path) -> "pin.Model":
    model = pin.buildModelFromUrdf(str(path))
    if name != "panda":
        return model
    q_ref = pin.neutral(model)
    ids = []
    for joint, position in PANDA_LOCKS.items():
        jid = model.getJointId(joint)
        q_ref[model.joints[jid].idx_q] = position
        ids.append(jid)
    return pin.buildReducedModel(model, ids, q_ref)


# --- Robot.joints / Robot.frames ----------------------------------------------------------


@pytest.mark.parametrize("name", ["paper_arm", "ur5", "panda"])
def test_joint_accessors_match_pinocchio_and_the_urdf(name: str) -> None:
    robot, path = _robots()[name]
    model = _pin_model(name, path)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model), np.zeros(model.nv))
    joints = robot.joints
    assert [j["name"] for j in joints] == robot.joint_names
    urdf = {j.get("name"): j for j in ET.parse(path).getroot().findall("joint")}
    for i, j in enumerate(joints):
        jid = model.getJointId(j["name"])
        parent = model.parents[jid]
        expected_parent = None if parent == 0 else robot.joint_names.index(model.names[parent])
        assert j["parent"] == expected_parent
        assert j["parent"] is None or j["parent"] < i
        # the same numbers, computed by another loader: round-off only (a few ulps of the
        # rpy → matrix conversion and of the merged fixed-link inertias)
        assert np.allclose(j["placement"], model.jointPlacements[jid].homogeneous, rtol=0, atol=1e-12)
        s = np.asarray(data.joints[jid].S).ravel()
        axis = s[:3] if j["type"] == "prismatic" else s[3:]
        assert np.allclose(j["axis"], axis, rtol=0, atol=1e-12)
        inertia = model.inertias[jid]
        assert abs(j["mass"] - inertia.mass) <= 1e-12 * max(1.0, inertia.mass)
        assert np.allclose(j["com"], inertia.lever, rtol=0, atol=1e-12)
        assert np.allclose(j["inertia"], inertia.inertia, rtol=0, atol=1e-12)
        # type and limits as the URDF text gives them
        element = urdf[j["name"]]
        assert j["type"] == element.get("type")
        limit = element.find("limit")
        if j["type"] == "continuous" or limit is None:
            assert j["limits"] is None or j["type"] == "continuous"
        else:
            assert j["limits"] is not None
            for key in ("lower", "upper", "effort", "velocity"):
                if limit.get(key) is not None:
                    assert j["limits"][key] == float(limit.get(key))
    frames = robot.frames
    assert [f["name"] for f in frames] == robot.frame_names
    q = np.linspace(-0.9, 0.8, robot.dof)
    for f in frames:
        # world ← frame = world ← body(q) · body ← frame: the accessor's placement is the
        # one frame_pose uses
        body_pose = np.eye(4)
        if f["body"] is not None:
            body_pose = robot.frame_pose(q, joints[f["body"]]["body"])
        assert np.allclose(body_pose @ f["placement"], robot.frame_pose(q, f["name"]), atol=1e-12)


def test_tool_inertia_is_in_the_accessors() -> None:
    arm = hfmc.Robot.paper_arm()
    offset = np.eye(4)
    offset[2, 3] = 0.05
    tooled = arm.with_tool("ee", "disc2", offset, 1.5, (0, 0, 0.01), np.diag([1e-3, 1e-3, 2e-3]))
    assert abs(tooled.joints[-1]["mass"] - arm.joints[-1]["mass"] - 1.5) < 1e-12
    assert tooled.frames[-1]["name"] == "disc2" and tooled.frames[-1]["body"] == 5
    assert np.allclose(tooled.frames[-1]["placement"], offset)


# --- the MJCF's dynamics ------------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper_arm", "ur5", "panda"])
def test_mjcf_mass_matrix_and_bias_equal_hfmc(name: str) -> None:
    robot, _ = _robots()[name]
    mj = hm.load(robot)
    rng = np.random.default_rng(11)
    worst_m = worst_b = 0.0
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, robot.dof)
        v = rng.uniform(-3.0, 3.0, robot.dof)
        mj.set_state(q, v)
        mujoco.mj_forward(mj.model, mj.data)
        m_hfmc = robot.mass_matrix(q)
        b_hfmc = robot.nonlinear_effects(q, v)
        worst_m = max(worst_m, np.abs(mj.mass_matrix() - m_hfmc).max() / np.linalg.norm(m_hfmc, 2))
        worst_b = max(worst_b, np.abs(mj.bias() - b_hfmc).max() / np.linalg.norm(b_hfmc))
    print(f"\n{name}: {mj.model.nbody - 1} MuJoCo bodies for {robot.dof} joints, "
          f"max |M_mj − M| / ‖M‖ = {worst_m:.2e}, max |bias_mj − (Cq̇ + N)| / ‖Cq̇ + N‖ = {worst_b:.2e}")
    # Two float64 recursions over the same tree (≤ 7 levels): they differ by round-off
    # only, ~1e-15 relative (MuJoCo also rewrites each placement as a quaternion and each
    # inertia as principal moments + a rotation, a few ulps each). 1e-12 leaves room for
    # that and still catches any modelling error: a lost inertia term, a wrong anchor or
    # axis of a merged joint changes M by far more than 1e-12 of its norm.
    assert worst_m <= 1e-12
    assert worst_b <= 1e-12


def test_massless_links_are_merged_into_one_body() -> None:
    robot = hfmc.Robot.paper_arm()
    xml = hm.to_mjcf(robot)
    root = ET.fromstring(xml)
    bodies = list(root.iter("body"))
    assert [b.get("name") for b in bodies] == ["link1", "link2", "link3", "link6"]
    assert [j.get("name") for j in bodies[-1].findall("joint")] == ["joint4", "joint5", "joint6"]
    # every moving MuJoCo body has mass
    mj = hm.load(robot)
    assert np.all(mj.model.body_mass[1:] > 0)


TWO_ARMS = """<robot name="fork">
  <link name="base"/>
  <link name="hub"/>
  <link name="b"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="c"><inertial><mass value="0.5"/><origin xyz="0 0.1 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="hub"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="hub"/><child link="b"/><axis xyz="1 0 0"/>
    <origin xyz="0.2 0 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="j3" type="continuous"><parent link="hub"/><child link="c"/><axis xyz="0 1 0"/>
    <origin xyz="0 0 0.3"/></joint>
</robot>"""


def test_a_massless_body_with_two_children_needs_min_mass() -> None:
    robot = hfmc.Robot.from_urdf_string(TWO_ARMS)  # the massless hub carries two bodies
    with pytest.raises(hfmc.ModelError, match="min_mass"):
        hm.to_mjcf(robot)
    mj = hm.load(robot, min_mass=1e-6)
    hub = mj.model.body("hub").id
    assert mj.model.body_mass[hub] == 1e-6
    q, v = np.array([0.3, 0.1, -0.4]), np.array([0.5, -0.2, 0.7])
    mj.set_state(q, v)
    mujoco.mj_forward(mj.model, mj.data)
    # the documented model error: the hub's 1e-6 kg and 1e-8 kg·m² about each axis, at
    # the joint-1 axis: M changes in its (j1, j1) entry by 1e-8 exactly (the hub's com is
    # on the axis), nothing else
    diff = mj.mass_matrix() - robot.mass_matrix(q)
    assert diff[0, 0] == pytest.approx(1e-8, rel=1e-6)
    diff[0, 0] = 0.0
    assert np.abs(diff).max() < 1e-14
    # prismatic → slide; limits → range; continuous → no range
    root = ET.fromstring(hm.to_mjcf(robot, min_mass=1e-6))
    joints = {j.get("name"): j for j in root.iter("joint")}
    assert joints["j1"].get("type") == "hinge" and joints["j1"].get("range") == "-1.0 1.0"
    assert joints["j2"].get("type") == "slide" and joints["j2"].get("range") == "-0.5 0.5"
    assert joints["j3"].get("type") == "hinge" and joints["j3"].get("range") is None


# --- surfaces -----------------------------------------------------------------------------


def test_surfaces_export_and_compile(paper_task: hfmc.Task) -> None:
    robot = hfmc.Robot.paper_arm()
    q, _, _ = paper_task.joint_reference().eval(0.0)  # the disc on the paper's sphere
    cases = [
        ({"task": paper_task}, "sphere", 8),
        ({"constraint": hfmc.PointOnSurface.sphere((1.0, 0.0, 0.2), 0.4), "frame": "ee"}, "sphere", 1),
    ]
    for kw, geom, points in cases:
        root = ET.fromstring(hm.to_mjcf(robot, **kw))
        surface = next(g for g in root.iter("geom") if g.get("name") == "surface")
        assert surface.get("type") == geom
        assert len(root.findall("./contact/pair")) == points
        mj = hm.load(robot, **kw)
        mj.set_state(q, np.zeros(robot.dof))
        mujoco.mj_forward(mj.model, mj.data)
        # on the constraint manifold the tool spheres touch the surface: distance 0 to the
        # IK's accuracy (1e-10 m) and MuJoCo's sphere–sphere distance (exact in float64)
        dist = [mujoco.mj_geomDistance(mj.model, mj.data, mj.surface_geom, g, 0.01, None)
                for g in mj.contact_geoms]
        assert len(dist) == points and np.abs(dist).max() < 1e-8, dist
    # a plane and a cylinder compile (MuJoCo's compiler checks the geometry)
    plane = hfmc.DiscOnPlane(point=(0.5, 0.0, 0.1), normal=(0, 0, 1), rim_radius=0.02)
    cyl = hfmc.PointOnSurface.cylinder((0.8, 0.0, 0.0), (0.0, 0.0, 1.0), 0.2)
    for constraint, geom, points in [(plane, "plane", 8), (cyl, "cylinder", 1)]:
        xml = hm.to_mjcf(robot, constraint=constraint)
        root = ET.fromstring(xml)
        assert next(g for g in root.iter("geom") if g.get("name") == "surface").get("type") == geom
        assert len(root.findall("./contact/pair")) == points
        mujoco.MjModel.from_xml_string(xml)
    torus = hfmc.PointOnSurface.torus((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.3, 0.1)
    with pytest.raises(hfmc.InputError, match="no MuJoCo geometry"):
        hm.to_mjcf(robot, constraint=torus)
    with pytest.raises(hfmc.InputError, match="frame"):
        hm.to_mjcf(robot, constraint=plane, frame="nowhere")


def test_bad_options_are_input_errors() -> None:
    robot = hfmc.Robot.paper_arm()
    for kw in [{"timestep": 0.0}, {"integrator": "leapfrog"}, {"cone": "round"},
               {"contact": {"stiffness": 1.0}}, {"contact": {"condim": 2}}, {"min_mass": -1.0}]:
        with pytest.raises(hfmc.InputError):
            hm.to_mjcf(robot, **kw)


def test_missing_mujoco_is_a_clear_import_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ImportError, match="pip install mujoco"):
        hm.load(hfmc.Robot.paper_arm())
    # writing the text needs no MuJoCo
    assert hm.to_mjcf(hfmc.Robot.paper_arm()).startswith("<mujoco")


# --- the paper's run in MuJoCo ------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_task() -> hfmc.Task:
    # the paper's start (its IK branch), then the Task's own IK along the great circles
    q0 = hfmc.scenarios.polish_sphere(t_end=0.01, recording="states").run().q[0]
    sphere = hfmc.DiscOnSphere.paper()
    return hfmc.Task(hfmc.Robot.paper_arm(), sphere, hfmc.paths.great_circles(sphere),
                     frame="ee", wrench=(0, 0, 20, 0, 0, 0), q_seed=q0)


def test_paper_run_holds_20_n_with_the_recommended_contact(paper_task: hfmc.Task) -> None:
    res = hm.simulate(paper_task, control_rate=1000.0, timestep=1e-4,
                      contact=hm.RECOMMENDED_CONTACT)
    assert res.t[-1] == pytest.approx(3.0) and res.q.shape == (3001, 6)
    # t = 0 starts at zero penetration (no force yet); from 10 control periods on
    after = res.t >= 0.01
    err = res.normal_force[after] - 20.0
    print(f"\nrecommended contact {hm.RECOMMENDED_CONTACT}: over t in [0.01, 3] s "
          f"max |F_n − 20| = {np.abs(err).max():.4f} N, RMS {np.sqrt(np.mean(err ** 2)):.4f} N, "
          f"gap in [{res.gap.min():.2e}, {res.gap.max():.2e}] m, "
          f"max |q − q_ref| = {np.abs(res.q - res.q_ref).max():.2e} rad, events {res.events}, "
          f"wall {res.stats['wall_s']:.1f} s")
    assert res.first_lift_off() is None
    assert np.all(res.contacts[after] == 8)
    assert np.abs(err).max() < 0.2
    # the force MuJoCo reports is the normal force: frictionless contacts through the
    # sphere's centre leave (almost) no tangential force in the tool frame
    assert np.abs(res.force[after, :2]).max() < 0.05


def test_default_contact_loses_contact(paper_task: hfmc.Task) -> None:
    """MuJoCo's default impedance (d = 0.9 … 0.95) and d = 0.2 lose contact on this path;
    d = 0.05 keeps it (docs/mujoco.md explains why)."""
    lines = []
    lifts = {}
    for label, contact in [
        ("default", hm.DEFAULT_CONTACT),
        ("d=0.2", {**hm.RECOMMENDED_CONTACT, "solimp": (0.2, 0.2, 0.001, 0.5, 2.0)}),
        ("d=0.05", hm.RECOMMENDED_CONTACT),
    ]:
        res = hm.simulate(paper_task, t_end=0.8, timestep=1e-4, contact=contact)
        after = res.t >= 0.01
        err = res.normal_force[after] - 20.0
        lifts[label] = res.first_lift_off()
        lines.append(f"{label}: first lift-off {lifts[label]} s, over [0.01, 0.8] s "
                     f"RMS |F_n − 20| = {np.sqrt(np.mean(err ** 2)):.2f} N, max {np.abs(err).max():.2f} N, "
                     f"{len(res.events)} contact events")
    # an outer PI on MuJoCo's measured normal force, through the task's wrench callable
    # and on_sample, does not keep the default contact either (docs/mujoco.md)
    kf, ki = 0.5, 10.0
    state = {"fn": 20.0, "integral": 0.0, "t": 0.0, "samples": 0}

    def wrench(t: float) -> Tuple[float, ...]:
        return (0.0, 0.0, 20.0 + kf * (20.0 - state["fn"]) + ki * state["integral"], 0.0, 0.0, 0.0)

    def on_sample(t: float, sample: Dict[str, object]) -> None:
        fn = float(np.asarray(sample["force"])[2])
        state["integral"] += (20.0 - fn) * (t - state["t"])
        state["t"], state["fn"] = t, fn
        state["samples"] += 1

    sphere = hfmc.DiscOnSphere.paper()
    q0 = paper_task.joint_reference().eval(0.0)[0]
    pi_task = hfmc.Task(hfmc.Robot.paper_arm(), sphere, hfmc.paths.great_circles(sphere),
                        frame="ee", wrench=wrench, q_seed=q0)
    res = hm.simulate(pi_task, t_end=0.8, timestep=1e-4, contact=hm.DEFAULT_CONTACT,
                      on_sample=on_sample)
    assert state["samples"] == len(res.t)
    after = res.t >= 0.01
    err = res.normal_force[after] - 20.0
    lifts["pi"] = res.first_lift_off()
    lines.append(f"default + outer PI (K_F = {kf}, K_I = {ki}): first lift-off {lifts['pi']} s, "
                 f"RMS |F_n − 20| = {np.sqrt(np.mean(err ** 2)):.2f} N")
    print("\n" + "\n".join(lines))
    assert lifts["pi"] is not None and lifts["pi"] < 0.8
    assert lifts["default"] is not None and lifts["default"] < 0.8
    assert lifts["d=0.2"] is not None and lifts["d=0.2"] < 0.8
    assert lifts["d=0.05"] is None


def test_on_a_plane_the_default_contact_holds() -> None:
    """The other half of the explanation: on a plane the curvature term J̇q̇ of the contact
    distance vanishes, so MuJoCo's default contact keeps the UR5's disc on the table (the
    README's raster task, 15 N)."""
    ur5 = hfmc.Robot.from_urdf(example_robot(UR5))
    offset = np.diag([1.0, -1.0, -1.0, 1.0])
    offset[2, 3] = 0.02
    robot = ur5.with_tool(parent="tool0", name="disc", offset=offset, mass=1.0,
                          com=(0, 0, 0.01), inertia=np.diag([6.25e-4, 6.25e-4, 1.25e-3]))
    table = hfmc.DiscOnPlane(point=(0, 0, 0.1), normal=(0, 0, 1), rim_radius=0.05)
    path = hfmc.paths.raster(table, corner=(0.35, -0.05, 0.1), along=(1, 0, 0), across=(0, 1, 0),
                             length=0.15, width=0.1, spacing=0.05, speed=0.1)
    task = hfmc.Task(robot, table, path, frame="disc", wrench=(0, 0, 15, 0, 0, 0),
                     q_seed=[0.0, -1.9, 1.9, -1.57, -1.57, 0.0])
    res = hm.simulate(task, t_end=3.0, timestep=1e-4, contact=hm.DEFAULT_CONTACT)
    err = res.normal_force[res.t >= 0.01] - 15.0
    print(f"\nUR5 raster on a plane, MuJoCo defaults, [0.01, 3] s: max |F_n − 15| = "
          f"{np.abs(err).max():.3f} N, RMS {np.sqrt(np.mean(err ** 2)):.4f} N, events {res.events}")
    assert res.first_lift_off() is None
    assert np.abs(err).max() < 0.2


def test_loop_applies_the_tasks_controller_and_checks_its_inputs(paper_task: hfmc.Task) -> None:
    res = hm.simulate(paper_task, t_end=0.05, contact=hm.RECOMMENDED_CONTACT)
    assert res.t.shape == (51,) and res.stats["control_steps"] == 51 and res.stats["steps"] == 500
    ctl, ref = paper_task.controller(), paper_task.joint_reference()
    # the held torque is the task's controller at the recorded state (bit for bit: the
    # same call on the same numbers)
    for i in (0, 17, 50):
        q_d, qd_d, qdd_d = ref.eval(res.t[i])
        assert np.array_equal(res.q_ref[i], q_d)
        assert np.array_equal(res.tau[i], ctl.tau(res.t[i], res.q[i], res.qd[i], q_d, qd_d, qdd_d))
    # the recorded state is MuJoCo's, mapped to hfmc's order
    assert np.array_equal(res.q[0], ref.eval(0.0)[0])
    for kw in [{"control_rate": 0.0}, {"control_rate": 300.0}, {"t_end": float("nan")},
               {"q0": np.zeros(5)}, {"qd0": [np.nan] * 6}, {"frame": "ee"}]:
        with pytest.raises(hfmc.InputError):
            hm.simulate(paper_task, **kw)


POINT_MASS = """<robot name="pendulum">
  <link name="base"/>
  <link name="bob"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="swing" type="continuous"><parent link="base"/><child link="bob"/>
    <axis xyz="0 1 0"/></joint>
</robot>"""


def test_inertias_mujoco_refuses_are_model_errors() -> None:
    # a point mass: hfmc's M is fine (m l² about the axis), MuJoCo needs positive moments
    robot = hfmc.Robot.from_urdf_string(POINT_MASS)
    assert robot.mass_matrix([0.0])[0, 0] == pytest.approx(0.25)
    with pytest.raises(hfmc.ModelError, match="principal moments"):
        hm.to_mjcf(robot)
    # an inertia that breaks the triangle inequality (hfmc loads it with a warning)
    bad = POINT_MASS.replace('ixx="0" iyy="0" izz="0"', 'ixx="1e-3" iyy="1e-3" izz="3e-3"')
    with pytest.warns(hfmc.ModelWarning):
        robot = hfmc.Robot.from_urdf_string(bad)
    with pytest.raises(hfmc.ModelError, match="triangle"):
        hm.to_mjcf(robot)


def test_joint_friction_and_torque_limits_are_exported_on_request() -> None:
    xml = TWO_ARMS.replace(
        '<axis xyz="0 0 1"/>\n    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
        '<axis xyz="0 0 1"/>\n    <limit lower="-1" upper="1" effort="7" velocity="1"/>'
        '<dynamics damping="0.5" friction="0.25"/></joint>')
    robot = hfmc.Robot.from_urdf_string(xml)
    j1 = robot.joints[0]
    assert (j1["damping"], j1["friction"]) == (0.5, 0.25)
    assert (robot.joints[1]["damping"], robot.joints[1]["friction"]) == (0.0, 0.0)
    plain = hm.load(robot, min_mass=1e-6).model
    assert not plain.dof_damping.any() and not plain.dof_frictionloss.any()
    assert not plain.actuator_ctrllimited.any()
    full = hm.load(robot, min_mass=1e-6, joint_friction=True, torque_limits=True)
    d = full.dof_index[0]
    assert full.model.dof_damping[d] == 0.5 and full.model.dof_frictionloss[d] == 0.25
    a = full.ctrl_index[0]
    assert full.model.actuator_ctrllimited[a] and list(full.model.actuator_ctrlrange[a]) == [-7.0, 7.0]


def test_mujocos_contact_force_is_the_pi_laws_sensor(paper_task: hfmc.Task) -> None:
    """The measured wrench feeds `set_measured_wrench`: with the PI force law (plant issue)
    and the recommended contact the force error shrinks below the computed-torque law's."""
    ctl = paper_task.controller(force="pi", contact_loss=True)
    res = hm.simulate(paper_task, ctl, t_end=1.0, contact=hm.RECOMMENDED_CONTACT)
    # the controller holds the last reading the loop handed it
    assert np.array_equal(ctl.measured_wrench, np.concatenate([res.force[-1], res.torque[-1]]))
    err = res.normal_force[res.t >= 0.01] - 20.0
    print(f"\nPI + contact_loss, recommended contact, [0.01, 1] s: max |F_n − 20| = "
          f"{np.abs(err).max():.3f} N, RMS {np.sqrt(np.mean(err ** 2)):.4f} N")
    assert res.first_lift_off() is None
    assert np.sqrt(np.mean(err ** 2)) < 0.02  # computed torque over [0.01, 1] s: 0.055 N (docs/mujoco.md)
    with pytest.raises(hfmc.InputError, match="controller"):
        hm.simulate(paper_task, 3.0, t_end=0.01)
