"""Python callables as a task's motion and force laws, and hfmc.run_batch over tasks
(docs/tasks.md). The robot is a 3-axis Cartesian gantry written out here, so nothing needs
example-robot-data."""

from __future__ import annotations

import math
import pathlib
import threading
import time

import numpy as np
import pytest

import hfmc

# the gantry of the Rust task tests (crates/hfmc-sim/tests/tasks.rs)
GANTRY = (pathlib.Path(__file__).resolve().parents[2]
          / "crates/hfmc-sim/tests/data/gantry.urdf").read_text()

KP = 10.0
KD = 2.0 * math.sqrt(KP)


class Table:
    """The plane z = 0.1 as an implicit surface ψ = z − 0.1."""

    def value(self, a):
        return float(a[2]) - 0.1

    def gradient(self, a):
        return np.array([0.0, 0.0, 1.0])

    def hessian(self, a):
        return np.zeros((3, 3))


def gantry_task() -> hfmc.Task:
    robot = hfmc.Robot.from_urdf_string(GANTRY)
    table = hfmc.PointOnSurface(Table())
    path = hfmc.paths.waypoints(table, [(0.2, -0.1, 0.1), (0.35, -0.05, 0.1), (0.3, 0.05, 0.1)],
                                speed=0.1)
    return hfmc.Task(robot, table, path, frame="tip", wrench=(0, 0, 10, 0, 0, 0),
                     q_seed=[0.2, -0.1, -0.25])


def ct_law(ctx):
    """(37) written out: τ_u = M_u (ü_d − K_D ė_u − K_P e_u) + C_u u̇ + N_u."""
    return ctx["m_u"] @ (ctx["u_ddot_ref"] - KD * ctx["e_u_dot"] - KP * ctx["e_u"]) \
        + ctx["c_u_u_dot_plus_n_u"]


def ft_law(ctx):
    """(38) written out: τ_λ = C_λ q̇ + N_λ − λ_d."""
    return ctx["c_lambda_q_dot_plus_n_lambda"] - ctx["lambda_ref"]


def test_callable_laws_reproduce_the_built_in_run() -> None:
    task = gantry_task()
    builtin = hfmc.simulate(task, t_end=1.0)
    laws = {"motion": ct_law, "force": ft_law}
    custom = hfmc.simulate(task, controller=laws, t_end=1.0)
    assert custom.metadata["controller"] == "ct_law" and custom.metadata["force_law"] == "ft_law"
    assert builtin.metadata["controller"] == "computed_torque"
    # the same law in numpy: the same run up to the round-off of M_u @ x (numpy and
    # nalgebra sum in other orders: ~1e-15 relative), which the adaptive integrator
    # carries along without amplifying it beyond ~1e-12 over 1 s
    assert custom.t.shape == builtin.t.shape
    assert np.max(np.abs(custom.q - builtin.q)) <= 1e-10
    assert np.max(np.abs(custom.tau - builtin.tau)) <= 1e-8
    assert np.max(np.abs(custom.lam - custom.lam_ref)) <= 1e-8
    # task.controller() with the same callables is the controller the run used
    ctl = task.controller(motion=ct_law, force=ft_law)
    assert ctl.motion == "ct_law" and ctl.force == "ft_law"
    for i in range(0, len(custom.t), 83):
        tau = ctl.tau(custom.t[i], custom.q[i], custom.qd[i], custom.q_ref[i],
                      custom.qd_ref[i], custom.qdd_ref[i])
        assert np.max(np.abs(tau - custom.tau[i])) <= 1e-12 * (1 + np.max(np.abs(tau)))


def test_the_context_a_law_receives() -> None:
    task = gantry_task()
    seen: dict[str, object] = {}

    def motion(ctx):
        seen.update(motion=ctx)
        return ct_law(ctx)

    def force(ctx):
        seen.update(force=ctx)
        return ft_law(ctx)

    ctl = task.controller(motion=motion, force=force)
    ref = task.joint_reference()
    q, qd, qdd = ref.eval(0.3)
    ctl.step(0.3, q, qd, q, qd, qdd)
    m, f = seen["motion"], seen["force"]
    assert isinstance(m, dict) and isinstance(f, dict)
    # n = 3 joints, m = 1 contact row, f = 2 free coordinates
    for key in ["u", "u_dot", "u_ref", "u_dot_ref", "u_ddot_ref", "e_u", "e_u_dot", "n_u",
                "c_u_u_dot_plus_n_u"]:
        assert m[key].shape == (2,), key
    assert m["m_u"].shape == (2, 2) and m["c_u"] is None and m["t"] == 0.3
    assert f["q"].shape == (3,) and f["lambda_ref"].shape == (1,)
    assert f["m_lambda"].shape == (1, 1) and f["c_lambda_q_dot_plus_n_lambda"].shape == (1,)
    # on the reference the errors are zero
    assert np.max(np.abs(m["e_u"])) < 1e-12
    # a law asking for C_u gets it
    def pd_with_c(ctx):
        assert ctx["c_u"].shape == (2, 2)
        return ct_law(ctx)

    pd_with_c.needs_coriolis_matrix = True  # type: ignore[attr-defined]
    task.controller(motion=pd_with_c).step(0.3, q, qd, q, qd, qdd)


def test_wrong_shapes_and_exceptions() -> None:
    task = gantry_task()
    with pytest.raises(hfmc.InputError, match=r"motion law.*tau_u"):
        hfmc.simulate(task, controller={"motion": lambda ctx: np.zeros(5)}, t_end=0.1)
    with pytest.raises(hfmc.InputError, match=r"force law.*tau_lambda"):
        hfmc.simulate(task, controller={"force": lambda ctx: np.zeros(3)}, t_end=0.1)
    with pytest.raises(hfmc.InputError, match="motion law"):
        hfmc.simulate(task, controller={"motion": lambda ctx: np.full(2, np.nan)}, t_end=0.1)

    class Boom(Exception):
        pass

    def raising(ctx):
        raise Boom("from the law")

    # the law's own exception, unchanged
    with pytest.raises(Boom, match="from the law"):
        hfmc.simulate(task, controller={"motion": raising}, t_end=0.1)
    with pytest.raises(Boom):
        hfmc.simulate(task, controller={"force": raising}, t_end=0.1)
    with pytest.raises(hfmc.InputError, match="motion must be"):
        task.controller(motion=3)  # type: ignore[arg-type]
    with pytest.raises(hfmc.InputError):
        task.controller(motion="no_such_law")


def test_run_batch_of_tasks() -> None:
    task = gantry_task()
    alone_default = hfmc.simulate(task)
    alone_short = hfmc.simulate(task, t_end=0.5, rtol=1e-8, atol=1e-8)
    paper = hfmc.scenarios.polish_sphere(t_end=0.02)
    items = [task, (task, {"t_end": 0.5, "rtol": 1e-8, "atol": 1e-8}), paper]
    for threads in (1, 2):
        out = hfmc.run_batch(items, threads=threads, progress=False)
        assert len(out) == 3
        assert np.array_equal(out[0].q, alone_default.q)
        assert np.array_equal(out[0].tau, alone_default.tau)
        assert np.array_equal(out[1].q, alone_short.q)
        assert np.array_equal(out[2].q, paper.run().q)
    # callable laws in a batch
    out = hfmc.run_batch([(task, {"controller": {"motion": ct_law}, "t_end": 0.3})],
                         progress=False)
    ref = hfmc.simulate(task, controller={"motion": ct_law}, t_end=0.3)
    assert np.array_equal(out[0].q, ref.q)
    # per-run failures
    out = hfmc.run_batch([(task, {"rtol": -1.0}), (task, {"t_end": 0.1})], progress=False,
                         errors="return")
    assert isinstance(out[0], hfmc.InputError) and "rtol" in str(out[0])
    assert isinstance(out[1], hfmc.SimResult)
    with pytest.raises(hfmc.InputError, match="rtol"):
        hfmc.run_batch([(task, {"rtol": -1.0})], progress=False)
    with pytest.raises(hfmc.InputError, match="not a keyword of hfmc.simulate"):
        hfmc.run_batch([(task, {"rtool": 1e-6})], progress=False)
    with pytest.raises(hfmc.InputError, match="dict"):
        hfmc.run_batch([(task, 3)], progress=False)  # type: ignore[list-item]
    with pytest.raises(hfmc.InputError, match="expected an hfmc.scenarios.PolishSphere"):
        hfmc.run_batch([task, "task"], progress=False)  # type: ignore[list-item]


def test_run_batch_releases_the_gil() -> None:
    task = gantry_task()
    ticks = [0]
    running = threading.Event()
    done = threading.Event()

    def tick() -> None:
        running.set()
        while not done.is_set():
            ticks[0] += 1
            time.sleep(1e-3)

    th = threading.Thread(target=tick)
    th.start()
    running.wait()
    start = ticks[0]
    t0 = time.perf_counter()
    hfmc.run_batch([task] * 4, threads=1, progress=False)
    elapsed = time.perf_counter() - t0
    during = ticks[0] - start
    done.set()
    th.join()
    # the other thread ran while Rust integrated: with the GIL held it could not have
    # ticked more than once or twice in the whole batch
    assert elapsed > 0.05
    assert during >= 10, (during, elapsed)
