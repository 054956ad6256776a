"""Pickling (``__reduce__``) of Robot, the constraints, paths, Task, ConstrainedRobot and
SimResult, and ``Robot.perturbed`` (model error): a pickled task simulates bit for bit as
the original, a seed replays a perturbation, every perturbed inertia stays physical."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import hfmc

cloudpickle = pytest.importorskip("cloudpickle")

# every array a SimResult hands out (the pickle must carry each one)
RESULT_ARRAYS = [
    "t", "q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau", "tau_motion", "tau_force", "lam",
    "lam_ref", "force", "torque", "gap", "axis_angle", "cone_margin", "omega", "position",
    "e_u", "ed_u", "ref_position", "ref_rotation", "ref_twist",
]


def roundtrip(x, dumps=pickle.dumps):
    return pickle.loads(dumps(x))


def result_arrays(res) -> dict:
    """Every ndarray attribute of a SimResult, found by introspection (so a field added
    later is checked too)."""
    out = {}
    for name in dir(res):
        if name.startswith("_"):
            continue
        try:
            v = getattr(res, name)
        except Exception:  # noqa: BLE001 -- a property that needs a full record
            continue
        if isinstance(v, np.ndarray):
            out[name] = v
    return out


def assert_results_identical(a, b) -> None:
    arrays_a, arrays_b = result_arrays(a), result_arrays(b)
    assert set(arrays_a) == set(arrays_b)
    assert set(RESULT_ARRAYS) <= set(arrays_a)
    for name, x in arrays_a.items():
        y = arrays_b[name]
        assert x.shape == y.shape, name
        # bit for bit: the same bytes (NaN-safe, -0.0 distinct)
        assert x.tobytes() == y.tobytes(), name


def paper_task(**kw) -> hfmc.Task:
    sphere = hfmc.DiscOnSphere.paper()
    return hfmc.Task(hfmc.Robot.paper_arm(), sphere, hfmc.paths.great_circles(sphere),
                     frame="ee", **kw)


def physical(i3: np.ndarray) -> bool:
    """Symmetric, PSD and obeying the triangle inequality (tolerance 1e-9 of the largest
    entry: the loader's own, room for the round-off of a rebuilt eigen-decomposition)."""
    s = max(np.abs(i3).max(), 1e-300)
    if np.abs(i3 - i3.T).max() > 1e-12 * s:
        return False
    p = np.sort(np.linalg.eigvalsh(i3))
    return p[0] >= -1e-9 * s and p[2] <= p[0] + p[1] + 1e-9 * s


def body_inertias(robot: hfmc.Robot):
    """(mass, com, 3x3 about com) of each body, read through the pickle state (the model's
    own numbers, not recomputed)."""
    state = robot.__reduce__()[1][2][0]
    return [(j[6][0], np.array(j[6][1:4]), np.array(j[6][4:]).reshape(3, 3, order="F"))
            for j in state[2]]


# ---------------------------------------------------------------------------------------
# Robot.perturbed
# ---------------------------------------------------------------------------------------


def test_perturbed_amounts_are_exact_and_the_original_is_left_alone() -> None:
    arm = hfmc.Robot.paper_arm()
    before = body_inertias(arm)
    heavy = arm.perturbed(mass=0.2)
    for (m0, c0, i0), (m1, c1, i1) in zip(before, body_inertias(heavy)):
        assert m1 == m0 * 1.2
        assert np.array_equal(c1, c0) and np.array_equal(i1, i0)
    assert [b[0] for b in body_inertias(arm)] == [b[0] for b in before]
    scaled = arm.perturbed(inertia=-0.5, com=0.1)
    for (m0, c0, i0), (m1, c1, i1) in zip(before, body_inertias(scaled)):
        assert m1 == m0
        assert np.array_equal(c1, c0 * 1.1)
        assert np.array_equal(i1, i0 * 0.5)
    q = np.linspace(-0.5, 0.5, arm.dof)
    assert not np.array_equal(heavy.mass_matrix(q), arm.mass_matrix(q))


def test_perturbed_random_inertias_stay_physical_and_a_seed_replays() -> None:
    arm = hfmc.Robot.paper_arm()
    for seed in range(50):
        p = arm.perturbed(mass=0.5, com=0.5, inertia=0.9, seed=seed)
        for m, _, i3 in body_inertias(p):
            assert m >= 0.0 and physical(i3), seed
        again = arm.perturbed(mass=0.5, com=0.5, inertia=0.9, seed=seed)
        assert pickle.dumps(p) == pickle.dumps(again)
    a = pickle.dumps(arm.perturbed(mass=0.3, seed=1))
    b = pickle.dumps(arm.perturbed(mass=0.3, seed=2))
    assert a != b


def test_perturbed_links_and_per_body_amounts() -> None:
    arm = hfmc.Robot.paper_arm()
    before = body_inertias(arm)
    massive = [i for i, b in enumerate(before) if b[0] > 0]
    target = massive[-1]
    body = pickle.loads(pickle.dumps(arm)).__reduce__()[1][2][0][2][target][1]
    p = arm.perturbed(mass=0.4, inertia=0.4, seed=3, links=[body])
    for i, (b0, b1) in enumerate(zip(before, body_inertias(p))):
        if i == target:
            assert b1[0] != b0[0]
        else:
            assert b1[0] == b0[0] and np.array_equal(b1[2], b0[2])
    amounts = np.zeros(arm.dof)
    amounts[target] = 0.25
    each = arm.perturbed(mass=amounts)
    assert body_inertias(each)[target][0] == before[target][0] * 1.25


@pytest.mark.parametrize("kw, match", [
    (dict(mass=-1.0), "mass"),
    (dict(inertia=-1.5), "inertia"),
    (dict(mass=1.0, seed=0), "mass"),
    (dict(mass=math.nan), "mass"),
    (dict(mass=[0.1, 0.2]), "mass"),
    (dict(links=["no_such_link"]), "no_such_link"),
])
def test_perturbed_refuses_bad_amounts(kw, match) -> None:
    with pytest.raises(hfmc.InputError, match=match):
        hfmc.Robot.paper_arm().perturbed(**kw)


# ---------------------------------------------------------------------------------------
# pickle round trips
# ---------------------------------------------------------------------------------------


def test_robot_pickles_bit_for_bit(ur5_urdf) -> None:
    ur5 = hfmc.Robot.from_urdf(ur5_urdf, lock_joints={"wrist_3_joint": 0.3})
    tool = ur5.with_tool(parent="tool0", name="disc", offset=np.eye(4), mass=1.0,
                         com=(0, 0, 0.01), inertia=np.diag([1e-3, 1e-3, 2e-3]))
    for robot in [hfmc.Robot.paper_arm(), ur5, tool, tool.perturbed(mass=0.2, com=0.3,
                                                                       inertia=0.4, seed=5)]:
        copy = roundtrip(robot)
        assert pickle.dumps(copy) == pickle.dumps(robot)
        assert copy.frame_names == robot.frame_names and copy.dof == robot.dof
        q = np.linspace(-1, 1, robot.dof)
        v = np.linspace(0.5, -0.5, robot.dof)
        assert copy.mass_matrix(q).tobytes() == robot.mass_matrix(q).tobytes()
        assert copy.rnea(q, v, v).tobytes() == robot.rnea(q, v, v).tobytes()


def test_constraints_pickle_with_their_given_arguments() -> None:
    plane = hfmc.DiscOnPlane(point=(0.1, 0, 0.1), normal=(0.3, 0.1, 1.0), rim_radius=0.05)
    for c in [hfmc.DiscOnSphere.paper(), plane,
              hfmc.PointOnSurface.sphere((1, 0, 0), 0.3),
              hfmc.PointOnSurface.cylinder((0, 0, 0), (0, 1, 1), 0.2),
              hfmc.PointOnSurface.torus((0, 0, 0), (0, 0, 1), 0.5, 0.1)]:
        copy = roundtrip(c)
        assert type(copy) is type(c) and repr(copy) == repr(c)
        g = np.eye(4)
        g[:3, 3] = (0.3, 0.2, 0.4)
        assert copy.residual(g).tobytes() == c.residual(g).tobytes()
        assert copy.jacobian(g).tobytes() == c.jacobian(g).tobytes()
    assert roundtrip(plane).normal.tobytes() == plane.normal.tobytes()


class Ball:
    """A Python surface (module level: pickle finds it by name)."""

    def value(self, a):
        return float(a @ a - 1.0) / 2.0

    def gradient(self, a):
        return np.asarray(a, dtype=float)

    def hessian(self, a):
        return np.eye(3)


def test_python_surface_and_custom_path_pickle_through_cloudpickle() -> None:
    c = roundtrip(hfmc.PointOnSurface(Ball()))
    assert c.residual(np.eye(4))[0] == -0.5
    lam = lambda t: (np.eye(4), np.full(6, t), np.zeros(6))  # noqa: E731
    p = hfmc.paths.custom(lam, 2.0, breakpoints=[1.0])
    with pytest.raises(Exception):
        pickle.dumps(p)  # a lambda: plain pickle cannot
    copy = roundtrip(p, cloudpickle.dumps)
    assert copy.duration == 2.0 and copy.breakpoints == [1.0]
    assert np.array_equal(copy.eval(0.5)["twist"], np.full(6, 0.5))


def test_paths_pickle_bit_for_bit() -> None:
    sphere = hfmc.DiscOnSphere.paper()
    plane = hfmc.DiscOnPlane(point=(0, 0, 0.1), normal=(0, 0, 1), rim_radius=0.05)
    paths = [
        hfmc.paths.great_circles(sphere),
        hfmc.paths.great_circles(sphere, points=[(1, 0, 0.6), (0.6, 0, 0.2), (1, 0.4, 0.2)],
                                 arc_durations=[0.5, 0.7], spin_rate=2.0),
        hfmc.paths.waypoints(sphere, np.array([(1, 0, 0.6), (0.7, 0.2, 0.5)]), speed=0.1,
                             heading=(0, 1, 0)),
        hfmc.paths.raster(plane, (0.35, -0.05, 0.1), (1, 0, 0), (0, 1, 0), 0.15, 0.1, 0.05,
                          speed=0.1),
    ]
    for p in paths:
        copy = roundtrip(p)
        assert copy.duration == p.duration and copy.breakpoints == p.breakpoints
        for t in np.linspace(0, p.duration, 13):
            a, b = p.eval(t), copy.eval(t)
            for k in a:
                assert a[k].tobytes() == b[k].tobytes(), (k, t)


def wrench_profile(t):
    """A wrench fn(t) at module level."""
    return (0.0, 0.0, 20.0 + 5.0 * t, 0.0, 0.0, 0.0)


def test_task_pickles_and_simulates_bit_for_bit() -> None:
    opts = dict(t_end=0.1, output_dt=1e-2)
    for task in [paper_task(), paper_task(wrench=wrench_profile)]:
        copy = roundtrip(task)
        assert repr(copy) == repr(task) and copy.frame == task.frame
        a = hfmc.simulate(task, controller={"kp": 20.0}, **opts)
        b = hfmc.simulate(copy, controller={"kp": 20.0}, **opts)
        assert_results_identical(a, b)
    sys = hfmc.ConstrainedRobot(hfmc.Robot.paper_arm(), hfmc.DiscOnSphere.paper(), "ee",
                                rank_condition_limit=1e4)
    sys2 = roundtrip(sys)
    q = np.full(6, 0.3)
    assert sys2.residual(q).tobytes() == sys.residual(q).tobytes()
    assert sys2.__reduce__()[1][3] == sys.__reduce__()[1][3]


def disturbance(t):
    """A disturbance fn(t) at module level."""
    return (0.0, 0.0, -2.0 * t, 0.0, 0.0, 0.0)


def test_plant_pickles_and_simulates_bit_for_bit() -> None:
    task = paper_task()
    plant = hfmc.Plant(robot=hfmc.Robot.paper_arm().perturbed(mass=0.2, seed=4),
                       contact="unilateral", friction=0.3, ft_noise=0.4, ft_bias=np.arange(6.0),
                       ft_cutoff_hz=200.0, seed=9, disturbance=disturbance)
    copy = roundtrip(plant)
    assert repr(copy) == repr(plant)
    opts = dict(t_end=0.04, output_dt=1e-2, control_rate=1000.0)
    a = hfmc.simulate(task, plant=plant, **opts)
    b = hfmc.simulate(task, plant=copy, **opts)
    assert_results_identical(a, b)
    # and the record of a plant run (events, measured wrench, ...) pickles whole
    assert pickle.dumps(roundtrip(a)) == pickle.dumps(a)
    assert_results_identical(a, roundtrip(a))


def test_sim_result_pickles_bit_for_bit() -> None:
    res = hfmc.simulate(paper_task(), t_end=0.05, output_dt=1e-2)
    copy = roundtrip(res)
    assert_results_identical(res, copy)
    assert copy.stats == res.stats and copy.metadata == res.metadata
    assert pickle.dumps(copy) == pickle.dumps(res)


def test_bad_pickle_state_is_an_input_error() -> None:
    with pytest.raises(hfmc.InputError, match="unpickle"):
        hfmc.Robot._from_state(("x", [0.0, 0.0], [], [], [], []))
    with pytest.raises(hfmc.InputError, match="unpickle"):
        hfmc.SimResult._from_state({"model": 3})
