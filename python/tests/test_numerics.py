"""Numbers that must not come back silently (issue 7), through the Python layer.

- a finite input so large that a result overflows raises ``hfmc.InputError`` naming it;
- a configuration beyond a conditioning limit of the constrained dynamics raises
  ``hfmc.SolverError`` with the condition estimate (a numerical refusal on valid input);
- ``cone_margin`` gives the same sign at every scale, and the analytic value.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hfmc

Q = np.array([0.3, -0.4, 0.5, 0.2, -0.1, 0.7])
ZERO = np.zeros(6)


@pytest.fixture(scope="module")
def robot() -> hfmc.Robot:
    return hfmc.Robot.paper_arm()


def test_rnea_with_huge_velocity_names_v(robot) -> None:
    with pytest.raises(hfmc.InputError, match=r"rnea: tau\[\d\] is .* v\[\d\] = 1e200"):
        robot.rnea(Q, np.full(6, 1e200), ZERO)


def test_forward_dynamics_with_huge_torque_names_tau(robot) -> None:
    with pytest.raises(hfmc.InputError, match=r"forward_dynamics: .* tau\[\d\] = 1e308"):
        robot.forward_dynamics(Q, ZERO, np.full(6, 1e308))


@pytest.mark.parametrize(
    "method, args, culprit",
    [
        ("nonlinear_effects", (Q, np.full(6, 1e200)), "v"),
        ("coriolis_matrix", (Q, np.full(6, 1e308)), "v"),
        ("frame_jdot_qdot", (Q, np.full(6, 1e200), "ee"), "v"),
        ("frame_velocity", (Q, np.full(6, 1e308), "ee"), "v"),
    ],
)
def test_every_robot_method_checks_its_output(robot, method, args, culprit) -> None:
    with pytest.raises(hfmc.InputError, match=rf"{culprit}\[\d\] = 1e"):
        getattr(robot, method)(*args)


def test_constrained_forward_dynamics_with_huge_velocity_names_v(robot) -> None:
    sys = hfmc.ConstrainedRobot(robot, hfmc.DiscOnSphere.paper())
    with pytest.raises(hfmc.InputError, match=r"v\[\d\] = 1e200"):
        sys.forward_dynamics(Q, np.full(6, 1e200), ZERO)
    # E_q's first column sums to 1.31 over the first two rows: 1.7e308 · 1.31 overflows
    with pytest.raises(hfmc.InputError, match=r"D_q\[0\] is inf .* lam\[\d\] = 1.7e308"):
        sys.contact_torques(Q, [1.7e308, 1.7e308, 0.0])
    # the same object still works afterwards
    qdd, lam = sys.forward_dynamics(Q, np.full(6, 0.1), np.ones(6))
    assert np.all(np.isfinite(qdd)) and np.all(np.isfinite(lam))


def near_singular_state() -> np.ndarray:
    q = np.zeros(6)
    q[2] = 1e-7
    return q


def test_near_singular_configuration_is_a_solver_error(robot) -> None:
    """Was λ = −1.85e8 N, silently: ‖E_g‖‖J‖/|E_q| = 8.5e6 > the default limit 1e5."""
    sys = hfmc.ConstrainedRobot(robot, hfmc.PointOnSurface.sphere((1, 0, 0.2), 0.4))
    with pytest.raises(hfmc.SolverError, match="singular configuration") as info:
        sys.forward_dynamics(near_singular_state(), ZERO, ZERO)
    msg = str(info.value)
    assert "E_q relative to" in msg
    # the message carries the condition estimate and the limit
    assert "8.50" in msg and "1e5" in msg, msg
    # at q = 0 exactly (rank lost): also a SolverError now, not an InputError
    with pytest.raises(hfmc.SolverError, match="singular configuration"):
        sys.mass_lambda(ZERO)
    # a loose limit returns the exact-model (huge) force: the limit is what decides
    loose = hfmc.ConstrainedRobot(
        robot, hfmc.PointOnSurface.sphere((1, 0, 0.2), 0.4), rank_condition_limit=1e8
    )
    _, lam = loose.forward_dynamics(near_singular_state(), ZERO, ZERO)
    assert lam[0] < -1e8


def test_conditioning_limits_are_keywords(robot) -> None:
    c = hfmc.DiscOnSphere.paper()
    with pytest.raises(hfmc.SolverError, match=r"condition estimate of M is"):
        hfmc.ConstrainedRobot(robot, c, mass_condition_limit=10.0).mass_lambda(Q)
    with pytest.raises(hfmc.SolverError, match=r"E_q M⁻¹ E_qᵀ"):
        hfmc.ConstrainedRobot(robot, c, constraint_condition_limit=1.0).mass_lambda(Q)
    hfmc.ConstrainedRobot(robot, c, rank_condition_limit=math.inf).mass_lambda(Q)
    for bad in (0.5, math.nan):
        with pytest.raises(hfmc.InputError, match="condition limit"):
            hfmc.ConstrainedRobot(robot, c, mass_condition_limit=bad)


@pytest.mark.parametrize("scale", [1e-200, 1e-300, 1e-310, 5e-324, 1.0, 1e200, 1e300])
def test_cone_margin_is_scale_invariant(scale) -> None:
    c = hfmc.DiscOnSphere.paper()
    mu = c.tan_alpha
    # the force: outside the cone (friction 1 > μ), at every scale
    m = c.cone_margin([scale, scale, 0.0])
    assert m < 0.0, f"[{scale}, {scale}, 0] read as inside: {m}"
    # inside: tangential 0.5 μ
    assert c.cone_margin([scale, 0.3 * mu * scale, 0.4 * mu * scale]) >= 0.0
    if scale >= 1e-300:
        expected = scale * (mu - 1.0) / math.hypot(1.0, mu)
        # decimal scalings round each input by half an ulp: a few ulps of the result
        assert m == pytest.approx(expected, rel=1e-14)
    p = hfmc.PointOnSurface.sphere((1, 0, 0.2), 0.4)
    assert p.cone_margin([-scale]) < 0.0 and p.cone_margin([scale]) > 0.0
