"""The hybrid force/motion controller from Python (paper §7–§9).

The plant is ``sys.forward_dynamics(q, v, tau)``, the exact constrained dynamics, so the
closed-loop identities of the paper hold at a single step to round-off:

- computed torque on both loops (41): λ = λ_d (40) and ë_u + K_D ė_u + K_P e_u = 0 (39),
  with ë_u = A q̈ − ü_d;
- augmented PD (44): M_u ë_u + C_u ė_u + K_D ė_u + K_P e_u = 0 (43).

States: the paper arm on a sphere through its tool pose at random configurations (fixed
seed), q̇ in σ_q, a joint reference near the state. Tolerance ``TOL = 1e-11`` relative: the
identities are exact in exact arithmetic; M, M_u and M_λ have condition numbers below ~1e4 at
these states, so float64 round-off stays below ~1e-11 relative (measured ≤ 2.9e-13).
"""

from __future__ import annotations

import math
from sys import version_info
from typing import Iterator, Tuple

import numpy as np
import pytest

import hfmc

SEED = 20000522
N_STATES = 8
TOL = 1e-11
FRAME = "ee"
RADIUS = 0.4


def rel_err(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1.0))


@pytest.fixture(scope="module")
def robot() -> hfmc.Robot:
    return hfmc.Robot.paper_arm()


class State:
    def __init__(self, sys, q, v, q_ref, qd_ref, qdd_ref) -> None:
        self.sys, self.q, self.v = sys, q, v
        self.q_ref, self.qd_ref, self.qdd_ref = q_ref, qd_ref, qdd_ref

    def args(self, t: float = 0.0):
        return (t, self.q, self.v, self.q_ref, self.qd_ref, self.qdd_ref)


def states(robot: hfmc.Robot, count: int = N_STATES) -> Iterator[State]:
    rng = np.random.default_rng(SEED)
    found = 0
    while found < count:
        q = rng.uniform(-1.3, 1.3, 6)
        if np.linalg.cond(robot.frame_jacobian(q, FRAME)) > 1e3:
            continue
        found += 1
        pose = robot.frame_pose(q, FRAME)
        c = hfmc.DiscOnSphere(center=pose[:3, 3] - RADIUS * pose[:3, 2], radius=RADIUS, rim_radius=0.02)
        sys = hfmc.ConstrainedRobot(robot, c, frame=FRAME)
        a = sys.partition(q)
        v = a.T @ rng.normal(size=3)
        yield State(
            sys,
            q,
            v,
            q + rng.normal(scale=0.05, size=6),
            v + rng.normal(scale=0.1, size=6),
            rng.normal(size=6),
        )


def loop_errors(st: State, a: np.ndarray, qdd: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(e_u, ė_u, ë_u) in the coordinates u = A q."""
    return a @ (st.q - st.q_ref), a @ (st.v - st.qd_ref), a @ qdd - a @ st.qdd_ref


SPD_KP = np.array([[12.0, 1.0, 0.5], [1.0, 9.0, -0.3], [0.5, -0.3, 7.0]])


@pytest.mark.parametrize("gains", ["default", "diagonal", "matrix"])
def test_computed_torque_closed_loop(robot, gains) -> None:
    for st in states(robot):
        a = st.sys.partition(st.q_ref)
        kw = {
            "default": {},
            "diagonal": {"kp": [4.0, 9.0, 16.0], "kd": [1.0, 2.0, 3.0]},
            "matrix": {"kp": SPD_KP},
        }[gains]
        ctrl = hfmc.HybridController(st.sys, partitions=[(0.0, a)], **kw)
        out = ctrl.step(*st.args())
        qdd, lam = st.sys.forward_dynamics(st.q, st.v, out["tau"])
        # (40): the plant's λ is the reference
        assert rel_err(lam, out["lambda_ref"]) < TOL
        np.testing.assert_allclose(out["lambda_ref"], [20, 0, 0], atol=1e-9)
        # (39): ë_u + K_D ė_u + K_P e_u = 0
        e, ed, edd = loop_errors(st, a, qdd)
        np.testing.assert_allclose(out["e_u"], e, rtol=0, atol=1e-14)
        np.testing.assert_allclose(out["ed_u"], ed, rtol=0, atol=1e-14)
        kp, kd = ctrl.kp, ctrl.kd
        assert rel_err(edd + kd @ ed + kp @ e, np.zeros(3)) < TOL * max(1.0, np.abs(edd).max())
        # (34): the torques split mass-orthogonally
        tm, tf = st.sys.split_torque(st.q, out["tau"])
        assert rel_err(tm, out["tau_motion"]) < TOL and rel_err(tf, out["tau_force"]) < TOL
        # each part in its subspace, from E_q and M rather than from their sum (which is
        # how τ is built): τ_force ∈ σ° = range(E_qᵀ), E_q M⁻¹ τ_motion = 0
        e_q = st.sys.constraint_jacobian(st.q)
        minv = np.linalg.inv(robot.mass_matrix(st.q))
        mu, *_ = np.linalg.lstsq(e_q.T, out["tau_force"], rcond=None)
        assert rel_err(e_q.T @ mu, out["tau_force"]) < TOL
        scale = np.abs(e_q).max() * np.abs(minv).max() * max(1.0, np.abs(out["tau"]).max())
        assert np.abs(e_q @ minv @ out["tau_motion"]).max() < TOL * scale


def test_default_gains_are_the_papers(robot) -> None:
    st = next(states(robot, 1))
    ctrl = hfmc.HybridController(st.sys)
    np.testing.assert_array_equal(ctrl.kp, 10.0 * np.eye(3))
    np.testing.assert_allclose(ctrl.kd, 2 * math.sqrt(10.0) * np.eye(3), rtol=1e-15)
    # kd=None for a full kp is the critically damped symmetric square root
    ctrl = hfmc.HybridController(st.sys, kp=SPD_KP)
    np.testing.assert_allclose(ctrl.kd @ ctrl.kd, 4 * SPD_KP, rtol=1e-12)
    assert (ctrl.motion, ctrl.force, ctrl.cone) == ("computed_torque", "computed_torque", "report")


def test_partitions_none_uses_the_svd_at_the_first_reference(robot) -> None:
    st = next(states(robot, 1))
    ctrl = hfmc.HybridController(st.sys)
    assert ctrl.partitions is None
    out = ctrl.step(*st.args())
    [(t0, a)] = ctrl.partitions
    assert t0 == -math.inf
    np.testing.assert_allclose(a, st.sys.partition(st.q_ref), rtol=0, atol=1e-15)
    # A is kept afterwards
    ctrl.step(*st.args(1.0))
    np.testing.assert_array_equal(ctrl.partitions[0][1], a)
    explicit = hfmc.HybridController(st.sys, partitions=a).step(*st.args())
    np.testing.assert_allclose(explicit["tau"], out["tau"], rtol=1e-14)


def test_partition_schedule_switches(robot) -> None:
    st = next(states(robot, 1))
    a0 = st.sys.partition(st.q)
    a1 = st.sys.partition(st.q_ref + 0.1)
    ctrl = hfmc.HybridController(st.sys, partitions=[(0.0, a0), (1.0, a1)])
    assert [t for t, _ in ctrl.partitions] == [0.0, 1.0]
    for t, k, a in [(-1.0, 0, a0), (0.5, 0, a0), (1.0, 1, a1), (2.0, 1, a1)]:
        out = ctrl.step(*st.args(t))
        assert out["partition_index"] == k
        qdd, _ = st.sys.forward_dynamics(st.q, st.v, out["tau"])
        e, ed, edd = loop_errors(st, a, qdd)
        assert rel_err(edd + ctrl.kd @ ed + ctrl.kp @ e, np.zeros(3)) < TOL * max(1.0, np.abs(edd).max())


class Spy:
    """A motion law that records its context and returns a given law's τ_u."""

    def __init__(self, formula, needs_c_u: bool = False) -> None:
        self.formula = formula
        self.needs_coriolis_matrix = needs_c_u
        self.ctx: dict = {}

    def __call__(self, ctx):
        self.ctx = ctx
        return self.formula(ctx)


KP, KD = 10.0, 2 * math.sqrt(10.0)


def computed_torque(ctx):
    return ctx["m_u"] @ (ctx["u_ddot_ref"] - KD * ctx["e_u_dot"] - KP * ctx["e_u"]) + ctx["c_u_u_dot_plus_n_u"]


def augmented_pd(ctx):
    return (
        ctx["m_u"] @ ctx["u_ddot_ref"]
        + ctx["c_u"] @ ctx["u_dot_ref"]
        + ctx["n_u"]
        - KD * ctx["e_u_dot"]
        - KP * ctx["e_u"]
    )


def pick_and_place(ctx):
    return ctx["n_u"] - KD * ctx["e_u_dot"] - KP * ctx["e_u"]


def test_python_motion_law_matches_computed_torque(robot) -> None:
    for st in states(robot):
        a = st.sys.partition(st.q_ref)
        spy = Spy(computed_torque)
        ours = hfmc.HybridController(st.sys, motion=spy, partitions=a).step(*st.args(0.25))
        ref = hfmc.HybridController(st.sys, motion="computed_torque", partitions=a).step(*st.args(0.25))
        for key in ("tau", "tau_motion", "tau_u"):
            assert rel_err(ours[key], ref[key]) < 1e-12
        ctx = spy.ctx
        assert ctx["t"] == 0.25 and ctx["c_u"] is None
        for key in ("u", "u_dot", "u_ref", "u_dot_ref", "u_ddot_ref", "e_u", "e_u_dot", "n_u", "c_u_u_dot_plus_n_u"):
            assert ctx[key].shape == (3,) and ctx[key].dtype == np.float64
        assert ctx["m_u"].shape == (3, 3)
        np.testing.assert_allclose(ctx["u"], a @ st.q, atol=1e-15)
        np.testing.assert_allclose(ctx["e_u"], ours["e_u"], atol=0)


@pytest.mark.parametrize("name,formula", [("augmented_pd", augmented_pd), ("pick_and_place", pick_and_place)])
def test_python_motion_law_matches_builtin(robot, name, formula) -> None:
    for st in states(robot):
        a = st.sys.partition(st.q_ref)
        spy = Spy(formula, needs_c_u=name == "augmented_pd")
        ours = hfmc.HybridController(st.sys, motion=spy, partitions=a).step(*st.args())
        ref = hfmc.HybridController(st.sys, motion=name, partitions=a).step(*st.args())
        assert rel_err(ours["tau"], ref["tau"]) < 1e-12
        if name == "augmented_pd":
            # (43): M_u ë_u + C_u ė_u + K_D ė_u + K_P e_u = 0
            ctx = spy.ctx
            assert ctx["c_u"].shape == (3, 3)
            qdd, lam = st.sys.forward_dynamics(st.q, st.v, ref["tau"])
            e, ed, edd = loop_errors(st, a, qdd)
            residual = ctx["m_u"] @ edd + ctx["c_u"] @ ed + KD * ed + KP * e
            assert rel_err(residual, np.zeros(3)) < TOL * max(1.0, np.abs(ctx["m_u"] @ edd).max())
            assert rel_err(lam, ref["lambda_ref"]) < TOL


def test_python_force_law(robot) -> None:
    for st in states(robot):
        seen = {}

        def force_law(ctx):
            seen.update(ctx)
            return -ctx["lambda_ref"] + ctx["c_lambda_q_dot_plus_n_lambda"]

        ours = hfmc.HybridController(st.sys, force=force_law).step(*st.args())
        ref = hfmc.HybridController(st.sys).step(*st.args())
        assert rel_err(ours["tau"], ref["tau"]) < 1e-12
        assert set(seen) == {
            "t",
            "q",
            "q_dot",
            "measured_wrench",
            "lambda_measured",
            "lambda_ref",
            "residual",
            "residual_rate",
            "normal_row",
            "m_lambda",
            "c_lambda_q_dot_plus_n_lambda",
        }
        assert seen["m_lambda"].shape == (3, 3)
        np.testing.assert_array_equal(seen["q"], st.q)
        np.testing.assert_array_equal(seen["q_dot"], st.v)
        # no sensor on a bare controller step
        assert seen["measured_wrench"] is None and seen["lambda_measured"] is None

        # (36) for any force law: −λ + C_λ q̇ + N_λ = τ_λ
        def weak(ctx):
            return 0.5 * (-ctx["lambda_ref"] + ctx["c_lambda_q_dot_plus_n_lambda"]) + np.array([1.0, 0.0, -2.0])

        ctrl = hfmc.HybridController(st.sys, force=weak)
        assert ctrl.force == "test_python_force_law.<locals>.weak"
        out = ctrl.step(*st.args())
        _, lam = st.sys.forward_dynamics(st.q, st.v, out["tau"])
        assert rel_err(-lam + out["c_lambda_q_dot_plus_n_lambda"], out["tau_lambda"]) < TOL


def test_laws_may_call_the_system(robot) -> None:
    """The controller holds its own copy of the system: laws can use `sys` freely."""
    st = next(states(robot, 1))

    def law(ctx):
        st.sys.mass_lambda(st.q)
        return computed_torque(ctx)

    out = hfmc.HybridController(st.sys, motion=law).step(*st.args())
    assert np.all(np.isfinite(out["tau"]))


def test_wrench_field_callable(robot) -> None:
    st = next(states(robot, 1))
    poses = []

    def field(pose):
        poses.append(pose)
        return (0.0, 0.0, 15.0, 0.0, 0.0, 0.0)

    out = hfmc.HybridController(st.sys, wrench=field).step(*st.args())
    np.testing.assert_allclose(out["lambda_ref"], [15, 0, 0], atol=1e-9)
    np.testing.assert_allclose(poses[-1], robot.frame_pose(st.q, FRAME), atol=1e-15)
    const = hfmc.HybridController(st.sys, wrench=[0, 0, 15, 0, 0, 0]).step(*st.args())
    np.testing.assert_allclose(const["tau"], out["tau"], rtol=1e-14)


def test_cone_policies(robot) -> None:
    st = next(states(robot, 1))
    pull = (0, 0, -20, 0, 0, 0)
    out = hfmc.HybridController(st.sys, wrench=pull).step(*st.args())
    assert out["lifts_off"] and not out["projected"] and out["cone_margin"] < 0
    np.testing.assert_array_equal(out["lambda_ref"], out["lambda_ref_raw"])
    ctrl = hfmc.HybridController(st.sys, wrench=pull, cone="project")
    out = ctrl.step(*st.args())
    assert out["projected"] and out["lifts_off"]
    np.testing.assert_array_equal(out["lambda_ref"], [0, 0, 0])  # the apex, exactly
    _, lam = st.sys.forward_dynamics(st.q, st.v, out["tau"])
    assert rel_err(lam, np.zeros(3)) < TOL
    with pytest.raises(hfmc.SolverError, match="leaves the wrench cone"):
        hfmc.HybridController(st.sys, wrench=pull, cone="refuse").step(*st.args())
    # a tangential force too large for the rim: projected onto the cone's surface
    mu = st.sys.constraint.tan_alpha
    d = st.sys.contact_wrench(st.q, [20.0, 5.0, 0.0])
    out = hfmc.HybridController(
        st.sys, wrench=d, cone="project", projector_options={"max_iter": 100, "tol": 1e-10}
    ).step(*st.args())
    s = (20 + mu * 5) / (1 + mu * mu)
    np.testing.assert_allclose(out["lambda_ref_raw"], [20, 5, 0], atol=1e-9)
    assert np.max(np.abs(out["lambda_ref"] - [s, mu * s, 0])) < 1e-6 * 20
    # inside: nothing happens under any policy
    for cone in ("report", "project", "refuse"):
        out = hfmc.HybridController(st.sys, cone=cone).step(*st.args())
        assert out["cone_margin"] > 0 and not out["projected"] and not out["lifts_off"]


# ---------------------------------------------------------------------------------------
# bad inputs and failing callbacks
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def st(robot) -> State:
    return next(states(robot, 1))


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"motion": "bogus"}, "motion is 'bogus'"),
        ({"motion": 3}, "motion must be"),
        ({"force": "augmented_pd"}, "force is 'augmented_pd'"),
        ({"force": 1.5}, "force must be"),
        ({"cone": "maybe"}, "cone is 'maybe'"),
        ({"kp": [1.0, 2.0]}, r"kp has shape \(2,\)"),
        ({"kp": np.eye(4)}, r"kp has shape \(4, 4\)"),
        ({"kp": float("nan")}, "kp.* is not finite"),
        ({"kd": [[1.0, 2.0, 3.0]]}, r"kd has shape \(1, 3\)"),
        ({"kp": [[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, "symmetric positive"),
        ({"kp": -1.0}, "symmetric positive"),
        ({"partitions": np.zeros((3, 5))}, r"partitions has shape \(3, 5\), expected \(3, 6\)"),
        ({"partitions": [(0.0, np.zeros((2, 6)))]}, r"partitions\[0\]\[1\] \(A\) has shape"),
        ({"partitions": [(1.0, np.eye(3, 6)), (0.5, np.eye(3, 6))]}, "increase strictly"),
        ({"partitions": [(math.nan, np.eye(3, 6))]}, "not finite"),
        ({"partitions": []}, "is empty"),
        ({"partitions": "abc"}, "partitions must be"),
        ({"partitions": [1.0, 2.0]}, "partitions must be"),
        ({"wrench": (0, 0, 20)}, r"wrench has shape \(3,\)"),
        ({"wrench": (0, 0, math.inf, 0, 0, 0)}, r"wrench\[2\] is not finite"),
        ({"projector_options": {"max_iter": 5}}, "only used with cone='project'"),
        ({"cone": "project", "projector_options": {"iterations": 5}}, "unknown projector option"),
        ({"cone": "project", "projector_options": {"max_iter": 0}}, "max_iter"),
        ({"cone": "project", "projector_options": {"time_limit": -1.0}}, "time_limit"),
        ({"cone": "project", "projector_options": {"tol": "x"}}, "tol"),
    ],
)
def test_bad_controller_options_are_input_errors(st, kwargs, match) -> None:
    with pytest.raises(hfmc.InputError, match=match):
        hfmc.HybridController(st.sys, **kwargs)


def test_singular_partition_is_a_solver_error(st) -> None:
    """A = E_q's own rows: [A; E_q] is singular (a valid matrix, a failed solve)."""
    e_q = st.sys.constraint_jacobian(st.q)
    ctrl = hfmc.HybridController(st.sys, partitions=e_q)
    with pytest.raises(hfmc.SolverError, match="singular"):
        ctrl.step(*st.args())


@pytest.mark.parametrize("index,name", [(1, "q"), (2, "qd"), (3, "q_ref"), (4, "qd_ref"), (5, "qdd_ref")])
def test_step_bad_arrays(st, index, name) -> None:
    ctrl = hfmc.HybridController(st.sys)
    args = list(st.args())
    args[index] = np.zeros(5)
    with pytest.raises(hfmc.InputError, match=rf"{name} has shape \(5,\), expected \(6,\)"):
        ctrl.step(*args)
    args[index] = np.full(6, np.nan)
    with pytest.raises(hfmc.InputError, match=rf"{name}\[0\] is not finite"):
        ctrl.step(*args)
    with pytest.raises(hfmc.InputError, match="t is not finite"):
        ctrl.step(math.nan, *st.args()[1:])
    # a failed first step leaves a lazily partitioned controller usable
    assert ctrl.partitions is None
    ctrl.step(*st.args())


class LawError(Exception):
    pass


def raising(ctx):
    raise LawError("law exploded")


@pytest.mark.parametrize("which", ["motion", "force", "wrench"])
def test_callback_exceptions_propagate_unchanged(st, which) -> None:
    ctrl = hfmc.HybridController(st.sys, **{which: raising})
    with pytest.raises(LawError, match="law exploded") as info:
        ctrl.step(*st.args())
    assert info.value.__traceback__ is not None
    if version_info >= (3, 11):  # PEP 678 notes name the callback
        assert any("raised by the" in note for note in info.value.__notes__)
    # the controller survives, and a later unrelated failure has its own class
    with pytest.raises(hfmc.InputError, match="q has shape"):
        ctrl.step(0.0, np.zeros(5), *st.args()[2:])


@pytest.mark.parametrize(
    "which,value,match",
    [
        ("motion", np.zeros(4), r"motion law \(tau_u\) has shape \(4,\), expected \(3,\)"),
        ("motion", [1.0, math.nan, 0.0], r"motion law \(tau_u\)\[1\] is not finite"),
        ("motion", None, r"motion law \(tau_u\)"),
        ("motion", "abc", "cannot be converted"),
        ("force", np.zeros(2), r"force law \(tau_lambda\) has shape \(2,\), expected \(3,\)"),
        ("force", np.full(3, np.inf), r"force law \(tau_lambda\)\[0\] is not finite"),
        ("wrench", np.zeros(5), r"wrench field has shape \(5,\), expected \(6,\)"),
        ("wrench", np.eye(6), r"wrench field has shape \(6, 6\)"),
    ],
)
def test_callback_bad_return_values_are_input_errors(st, which, value, match) -> None:
    ctrl = hfmc.HybridController(st.sys, **{which: lambda _ctx: value})
    with pytest.raises(hfmc.InputError, match=match):
        ctrl.step(*st.args())


def test_refuse_after_a_callback_error_is_a_solver_error(st) -> None:
    """No stale callback exception leaks into a later failure."""
    calls = []

    def field(pose):
        calls.append(1)
        if len(calls) == 1:
            raise LawError("first call fails")
        return (0, 0, -20, 0, 0, 0)

    ctrl = hfmc.HybridController(st.sys, wrench=field, cone="refuse")
    with pytest.raises(LawError):
        ctrl.step(*st.args())
    with pytest.raises(hfmc.SolverError):
        ctrl.step(*st.args())
