"""Constraints and the constrained robot from Python (paper §3–§7, §9).

The paper arm (``Robot.paper_arm()``) is held on contacts built *through its tool pose* at
random configurations (fixed seed), so that every state is on Σ: a sphere whose surface
passes through the tool origin with its outward normal along ``z_E`` (``DiscOnSphere``,
``PointOnSurface``), a plane through the tool origin normal to ``z_E`` (``DiscOnPlane``).
Velocities are taken in σ_q (``q̇ = Aᵀ w`` with the rows of A spanning the null space of
E_q), so that ``E_q q̇ = 0``.

Tolerances: identities between exact linear-algebra expressions are compared relative to
the size of the quantities, at ``TOL = 1e-10``: the matrices involved (M, M_λ, the
projectors) have condition numbers below ~1e4 at the sampled states, so float64 round-off
stays below ~1e-11 relative (measured: ≤ 1.5e-13, and 6.1e-12 for E_q M⁻¹ τ_motion, which
goes through M⁻¹). Finite differences are central with step ``H = 1e-6``: truncation error
O(H²) ≈ 1e-12 and round-off O(ε/H) ≈ 1e-10 (measured ≤ 3.9e-10), so ``FD_TOL = 5e-9``
relative.
"""

from __future__ import annotations

import math
from typing import Iterator, Tuple

import numpy as np
import pytest

import hfmc

SEED = 20000521
N_STATES = 12
TOL = 1e-10
H = 1e-6
FD_TOL = 5e-9
FRAME = "ee"
RADIUS = 0.4
RIM = 0.02


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1.0))


@pytest.fixture(scope="module")
def robot() -> hfmc.Robot:
    return hfmc.Robot.paper_arm()


def random_configurations(robot: hfmc.Robot, count: int = N_STATES) -> Iterator[np.ndarray]:
    """Configurations away from kinematic singularities (cond(J) < 1e3)."""
    rng = np.random.default_rng(SEED)
    found = 0
    while found < count:
        q = rng.uniform(-1.3, 1.3, robot.dof)
        if np.linalg.cond(robot.frame_jacobian(q, FRAME)) < 1e3:
            found += 1
            yield q


def sphere_through_tool(robot: hfmc.Robot, q: np.ndarray) -> hfmc.DiscOnSphere:
    pose = robot.frame_pose(q, FRAME)
    a, z = pose[:3, 3], pose[:3, 2]
    return hfmc.DiscOnSphere(center=a - RADIUS * z, radius=RADIUS, rim_radius=RIM)


def plane_through_tool(robot: hfmc.Robot, q: np.ndarray) -> hfmc.DiscOnPlane:
    pose = robot.frame_pose(q, FRAME)
    return hfmc.DiscOnPlane(point=pose[:3, 3], normal=pose[:3, 2], rim_radius=RIM)


def point_on_sphere_through_tool(robot: hfmc.Robot, q: np.ndarray) -> hfmc.PointOnSurface:
    pose = robot.frame_pose(q, FRAME)
    a, z = pose[:3, 3], pose[:3, 2]
    return hfmc.PointOnSurface.sphere(a - RADIUS * z, RADIUS)


CONTACTS = {
    "disc_on_sphere": sphere_through_tool,
    "disc_on_plane": plane_through_tool,
    "point_on_surface": point_on_sphere_through_tool,
}


def states(robot: hfmc.Robot, kind: str) -> Iterator[Tuple[hfmc.ConstrainedRobot, np.ndarray, np.ndarray]]:
    """(sys, q, v): q on Σ, v in σ_q, a random torque scale of O(1)."""
    rng = np.random.default_rng(SEED + 1)
    for q in random_configurations(robot):
        sys = hfmc.ConstrainedRobot(robot, CONTACTS[kind](robot, q), frame=FRAME)
        a = sys.partition(q)
        v = a.T @ rng.normal(size=sys.free_dof)
        yield sys, q, v


def kkt(robot: hfmc.Robot, sys: hfmc.ConstrainedRobot, q, v, tau) -> Tuple[np.ndarray, np.ndarray]:
    """M q̈ + C q̇ + N = τ + E_qᵀ λ, E_q q̈ + Ė_q q̇ = 0, solved by numpy."""
    n, m = sys.dof, sys.dim
    mass = robot.mass_matrix(q)
    e_q = sys.constraint_jacobian(q)
    k = np.zeros((n + m, n + m))
    k[:n, :n] = mass
    k[:n, n:] = -e_q.T
    k[n:, :n] = e_q
    rhs = np.concatenate([tau - robot.nonlinear_effects(q, v), -sys.constraint_bias(q, v)])
    x = np.linalg.solve(k, rhs)
    return x[:n], x[n:]


# ---------------------------------------------------------------------------------------
# the constraint objects
# ---------------------------------------------------------------------------------------


def test_disc_on_sphere_defaults_are_the_paper() -> None:
    c = hfmc.DiscOnSphere()
    assert isinstance(c, hfmc.Constraint)
    assert c.name == "disc_on_sphere" and c.dim == 3
    np.testing.assert_array_equal(c.center, [1.0, 0.0, 0.2])
    assert (c.radius, c.rim_radius) == (0.4, 0.02)
    # sin α = 0.02 / 0.4
    assert c.tan_alpha == pytest.approx(0.05 / math.sqrt(1 - 0.05**2), rel=1e-15)
    assert c.cone == [{"kind": "second_order", "axis": 0, "tangential": [1, 2], "slope": c.tan_alpha}]
    assert set(c.parameters) == {"center", "radius", "rim_radius"}
    p = hfmc.DiscOnSphere.paper()
    np.testing.assert_array_equal(p.center, c.center)
    assert "DiscOnSphere" in repr(c)


def test_disc_on_plane_and_point_on_surface_properties() -> None:
    c = hfmc.DiscOnPlane(point=[0, 0, 0.1], normal=[0, 0, 2], rim_radius=0.03)
    assert (c.name, c.dim) == ("disc_on_plane", 3)
    np.testing.assert_array_equal(c.normal, [0, 0, 1])  # normalised
    assert c.cone[0]["slope"] == 0.03
    s = hfmc.PointOnSurface.sphere([1, 0, 0.2], 0.4)
    assert (s.name, s.dim, s.surface) == ("point_on_surface", 1, None)
    assert s.cone == [{"kind": "nonnegative", "row": 0}]


def test_constraint_residual_and_jacobian_at_poses() -> None:
    """E_g of eq. (52) and Ψ of eq. (51) at a pose on the paper's sphere."""
    c = hfmc.DiscOnSphere()
    # tool at the top of the sphere, z_E up, x_E along world x
    pose = np.eye(4)
    pose[:3, 3] = [1.0, 0.0, 0.6]
    np.testing.assert_allclose(c.residual(pose), [0, 0, 0], atol=1e-15)
    e_g = c.jacobian(pose)
    r = 0.4
    expected = np.array(
        [[0, 0, 1, 0, 0, 0], [1, 0, 0, 0, -r, 0], [0, 1, 0, r, 0, 0]], dtype=float
    )
    np.testing.assert_array_equal(e_g, expected)
    np.testing.assert_array_equal(c.jacobian_dot(pose, np.arange(6.0)), np.zeros((3, 6)))
    # off the sphere by 1 cm radially: Ψ1 = ((r+d)² − r²)/(2r)
    pose[2, 3] += 0.01
    assert c.residual(pose)[0] == pytest.approx((0.41**2 - 0.4**2) / 0.8, rel=1e-12)


# ---------------------------------------------------------------------------------------
# the constrained robot: kinematics
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_residual_vanishes_on_the_contact_built_through_the_tool(robot, kind) -> None:
    for sys, q, _ in states(robot, kind):
        assert sys.dof == 6 and sys.dim + sys.free_dof == 6
        np.testing.assert_allclose(sys.residual(q), 0.0, atol=1e-14)
        pose = robot.frame_pose(q, FRAME)
        np.testing.assert_array_equal(sys.residual(q), sys.constraint.residual(pose))
        np.testing.assert_allclose(
            sys.constraint_jacobian(q),
            sys.constraint.jacobian(pose) @ robot.frame_jacobian(q, FRAME),
            rtol=0,
            atol=1e-14,
        )


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_constraint_jacobian_is_the_derivative_of_the_residual(robot, kind) -> None:
    """dΨ_q/dt = E_q q̇ on Σ (central differences along q̇)."""
    rng = np.random.default_rng(SEED + 2)
    for sys, q, _ in states(robot, kind):
        v = rng.normal(size=6)  # any direction, not only σ
        fd = (sys.residual(q + H * v) - sys.residual(q - H * v)) / (2 * H)
        assert rel_err(sys.constraint_jacobian(q) @ v, fd) < FD_TOL


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_constraint_bias_is_the_derivative_of_the_jacobian(robot, kind) -> None:
    """Ė_q q̇ = d/dt (E_q(q)) q̇ (central differences of E_q along q̇)."""
    rng = np.random.default_rng(SEED + 3)
    for sys, q, _ in states(robot, kind):
        v = rng.normal(size=6)
        fd = (sys.constraint_jacobian(q + H * v) - sys.constraint_jacobian(q - H * v)) / (2 * H)
        assert rel_err(sys.constraint_bias(q, v), fd @ v) < FD_TOL


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_partition_spans_the_null_space(robot, kind) -> None:
    for sys, q, _ in states(robot, kind):
        a = sys.partition(q)
        e_q = sys.constraint_jacobian(q)
        assert a.shape == (sys.free_dof, 6)
        np.testing.assert_allclose(a @ a.T, np.eye(sys.free_dof), atol=1e-12)
        np.testing.assert_allclose(a @ e_q.T, 0.0, atol=1e-12)
        assert np.linalg.matrix_rank(np.vstack([a, e_q])) == 6


# ---------------------------------------------------------------------------------------
# the constrained robot: dynamics, Notes 6.1 and 6.2
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_forward_dynamics_agrees_with_a_numpy_kkt_solve(robot, kind) -> None:
    rng = np.random.default_rng(SEED + 4)
    for sys, q, v in states(robot, kind):
        tau = rng.normal(scale=5.0, size=6)
        qdd, lam = sys.forward_dynamics(q, v, tau)
        qdd_ref, lam_ref = kkt(robot, sys, q, v, tau)
        assert qdd.shape == (6,) and lam.shape == (sys.dim,)
        assert rel_err(qdd, qdd_ref) < TOL
        assert rel_err(lam, lam_ref) < TOL
        # the acceleration constraint holds
        e_q = sys.constraint_jacobian(q)
        assert rel_err(e_q @ qdd + sys.constraint_bias(q, v), np.zeros(sys.dim)) < TOL * max(
            1.0, np.abs(qdd).max()
        )


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_note_6_1_force_torques_do_not_change_the_motion(robot, kind) -> None:
    """τ ∈ σ° (τ = E_qᵀ μ) leaves q̈ unchanged."""
    rng = np.random.default_rng(SEED + 5)
    for sys, q, v in states(robot, kind):
        tau = rng.normal(scale=5.0, size=6)
        mu = rng.normal(scale=10.0, size=sys.dim)
        qdd0, lam0 = sys.forward_dynamics(q, v, tau)
        qdd1, lam1 = sys.forward_dynamics(q, v, tau + sys.constraint_jacobian(q).T @ mu)
        assert rel_err(qdd1, qdd0) < TOL
        # … and changes λ by exactly −μ (eq. (26): −λ + … = M_λ E_q M⁻¹ τ)
        assert rel_err(lam1, lam0 - mu) < TOL


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_note_6_2_motion_torques_do_not_change_the_contact_wrench(robot, kind) -> None:
    """τ ∈ σ°⊥ (E_q M⁻¹ τ = 0) leaves λ, and so D = E_gᵀ λ, unchanged."""
    rng = np.random.default_rng(SEED + 6)
    for sys, q, v in states(robot, kind):
        tau = rng.normal(scale=5.0, size=6)
        tau_motion, _ = sys.split_torque(q, rng.normal(scale=10.0, size=6))
        qdd0, lam0 = sys.forward_dynamics(q, v, tau)
        qdd1, lam1 = sys.forward_dynamics(q, v, tau + tau_motion)
        assert rel_err(lam1, lam0) < TOL
        assert rel_err(sys.contact_wrench(q, lam1), sys.contact_wrench(q, lam0)) < TOL
        # … while it does change the motion, by M⁻¹ τ_motion
        assert rel_err(qdd1 - qdd0, np.linalg.solve(robot.mass_matrix(q), tau_motion)) < TOL


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_split_torque_sums_and_lies_in_the_subspaces(robot, kind) -> None:
    rng = np.random.default_rng(SEED + 7)
    for sys, q, _ in states(robot, kind):
        tau = rng.normal(scale=5.0, size=6)
        tau_motion, tau_force = sys.split_torque(q, tau)
        e_q = sys.constraint_jacobian(q)
        mass = robot.mass_matrix(q)
        assert rel_err(tau_motion + tau_force, tau) < TOL
        # τ_force ∈ σ° = range(E_qᵀ)
        mu, *_ = np.linalg.lstsq(e_q.T, tau_force, rcond=None)
        assert rel_err(e_q.T @ mu, tau_force) < TOL
        # τ_motion ∈ σ°⊥: E_q M⁻¹ τ_motion = 0
        assert rel_err(e_q @ np.linalg.solve(mass, tau_motion), np.zeros(sys.dim)) < TOL
        alpha_t, beta_t = sys.projectors(q)
        assert rel_err(alpha_t @ tau, tau_motion) < TOL
        assert rel_err(beta_t @ tau, tau_force) < TOL


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_projectors_are_complementary_idempotents(robot, kind) -> None:
    for sys, q, _ in states(robot, kind):
        alpha_t, beta_t = sys.projectors(q)
        e_q = sys.constraint_jacobian(q)
        mass = robot.mass_matrix(q)
        assert rel_err(alpha_t @ alpha_t, alpha_t) < TOL
        assert rel_err(beta_t @ beta_t, beta_t) < TOL
        assert rel_err(alpha_t + beta_t, np.eye(6)) < TOL
        assert rel_err(beta_t @ e_q.T, e_q.T) < TOL
        assert rel_err(alpha_t @ e_q.T, np.zeros_like(e_q.T)) < TOL
        # eq. (15) and M_λ of (27)
        m_lambda = sys.mass_lambda(q)
        assert rel_err(m_lambda, np.linalg.inv(e_q @ np.linalg.solve(mass, e_q.T))) < TOL
        assert rel_err(beta_t, e_q.T @ m_lambda @ e_q @ np.linalg.inv(mass)) < TOL


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_force_loop_equation_26(robot, kind) -> None:
    """−λ + C_λ q̇ + N_λ = M_λ E_q M⁻¹ τ."""
    rng = np.random.default_rng(SEED + 8)
    for sys, q, v in states(robot, kind):
        tau = rng.normal(scale=5.0, size=6)
        _, lam = sys.forward_dynamics(q, v, tau)
        rhs = sys.mass_lambda(q) @ sys.constraint_jacobian(q) @ np.linalg.solve(
            robot.mass_matrix(q), tau
        )
        assert rel_err(-lam + sys.c_lambda_qdot_plus_n_lambda(q, v), rhs) < TOL


def test_lambda_desired_of_a_normal_force(robot) -> None:
    """λ_d = (20, 0, 0) for D_d = (0, 0, 20, 0, 0, 0) on the sphere (eq. (50))."""
    for sys, q, _ in states(robot, "disc_on_sphere"):
        lam = sys.lambda_desired(q, (0, 0, 20, 0, 0, 0))
        np.testing.assert_allclose(lam, [20, 0, 0], atol=1e-10)
        np.testing.assert_allclose(sys.contact_wrench(q, lam), [0, 0, 20, 0, 0, 0], atol=1e-10)


@pytest.mark.parametrize("kind", sorted(CONTACTS))
def test_lambda_desired_reproduces_transmissible_wrenches(robot, kind) -> None:
    """E_gᵀ λ_d = D_d for every D_d = E_gᵀ μ (§9.1), and J ᵀ D = E_qᵀ λ."""
    rng = np.random.default_rng(SEED + 9)
    for sys, q, _ in states(robot, kind):
        mu = rng.normal(scale=10.0, size=sys.dim)
        d = sys.contact_wrench(q, mu)
        lam = sys.lambda_desired(q, d)
        assert rel_err(lam, mu) < TOL
        assert rel_err(robot.frame_jacobian(q, FRAME).T @ d, sys.contact_torques(q, mu)) < TOL


# ---------------------------------------------------------------------------------------
# wrench cones and their projection
# ---------------------------------------------------------------------------------------


def soc_projection(lam: np.ndarray, mu: float) -> np.ndarray:
    """Euclidean projection onto {‖(λ2, λ3)‖ ≤ μ λ1} (closed form)."""
    a, t = lam[0], lam[1:]
    nt = np.linalg.norm(t)
    if nt <= mu * a:
        return lam.copy()
    if mu * nt <= -a:
        return np.zeros_like(lam)
    s = (a + mu * nt) / (1 + mu * mu)
    return np.concatenate([[s], mu * s * t / nt])


@pytest.fixture(scope="module")
def sphere_sys(robot) -> hfmc.ConstrainedRobot:
    return hfmc.ConstrainedRobot(robot, hfmc.DiscOnSphere(), frame=FRAME)


def test_cone_margin_inside_and_outside(sphere_sys) -> None:
    mu = sphere_sys.constraint.tan_alpha
    assert sphere_sys.cone_margin([20, 0, 0]) == pytest.approx(mu * 20 / math.sqrt(1 + mu * mu))
    assert sphere_sys.cone_margin([20, 0.5, 0.5]) > 0
    assert sphere_sys.cone_margin([20, 5, 0]) < 0
    assert sphere_sys.cone_margin([-1, 0, 0]) < 0
    assert sphere_sys.constraint.cone_margin([20, 0.5, 0]) == sphere_sys.cone_margin([20, 0.5, 0])
    assert sphere_sys.lifts_off([-1, 0, 0]) and not sphere_sys.lifts_off([1, 5, 5])


def test_project_wrench_inside_is_unchanged(sphere_sys) -> None:
    lam = np.array([20.0, 0.3, -0.4])
    out = sphere_sys.project_wrench(lam)
    assert out.tobytes() == lam.tobytes()  # bitwise
    info = sphere_sys.constraint.project_wrench_info(lam)
    assert info["status"] == "Inside" and not info["moved"] and info["iterations"] == 0


def test_project_wrench_outside_is_the_analytic_soc_projection(sphere_sys) -> None:
    """Generic outside points, away from the cone and from its polar: Clarabel is accurate to
    ~1e-8·‖λ‖ there (hfmc-core's cone docs); 1e-6 relative leaves room for that, not for a
    wrong projection (which would be off by O(‖λ‖))."""
    mu = sphere_sys.constraint.tan_alpha
    rng = np.random.default_rng(SEED + 10)
    checked = 0
    while checked < 20:
        lam = rng.normal(scale=10.0, size=3)
        nt = np.linalg.norm(lam[1:])
        if not (nt > 2 * mu * lam[0] + 0.1 and lam[0] + mu * nt > 0.1):
            continue
        out = sphere_sys.project_wrench(lam)
        expected = soc_projection(lam, mu)
        assert np.max(np.abs(out - expected)) <= 1e-6 * np.linalg.norm(lam)
        assert sphere_sys.cone_margin(out) >= 0
        checked += 1


def test_project_wrench_pulling_force_goes_to_the_apex(sphere_sys) -> None:
    out = sphere_sys.project_wrench([-20.0, 0.1, 0.0])
    np.testing.assert_array_equal(out, [0.0, 0.0, 0.0])  # exact (polished apex)
    info = sphere_sys.constraint.project_wrench_info([-20.0, 0.1, 0.0])
    assert info["moved"] and info["on_apex"] and info["lifts_off"]
    assert info["distance"] == pytest.approx(math.hypot(20.0, 0.1))


def test_project_wrench_point_and_plane_cones() -> None:
    point = hfmc.PointOnSurface.sphere([0, 0, 0], 1.0)
    np.testing.assert_array_equal(point.project_wrench([-3.0]), [0.0])
    np.testing.assert_array_equal(point.project_wrench([3.0]), [3.0])
    plane = hfmc.DiscOnPlane([0, 0, 0], [0, 0, 1], rim_radius=0.05)
    lam = np.array([10.0, 3.0, -4.0])
    out = plane.project_wrench(lam)
    assert np.max(np.abs(out - soc_projection(lam, 0.05))) <= 1e-6 * np.linalg.norm(lam)


def test_project_wrench_solver_failure_is_a_solver_error(sphere_sys) -> None:
    """One interior-point iteration cannot solve an outside projection: a typed failure,
    never a force."""
    with pytest.raises(hfmc.SolverError, match="projection failed"):
        sphere_sys.project_wrench([20.0, 5.0, 0.0], max_iter=1, accept_almost_solved=False)


# ---------------------------------------------------------------------------------------
# Python implicit surfaces
# ---------------------------------------------------------------------------------------


class SphereSurface:
    """ψ(a) = (|a − c|² − r²)/(2r), as PointOnSurface.sphere."""

    def __init__(self, center, radius: float) -> None:
        self.center = np.asarray(center, float)
        self.radius = float(radius)
        self.calls = 0

    def value(self, a: np.ndarray) -> float:
        self.calls += 1
        d = a - self.center
        return float((d @ d - self.radius**2) / (2 * self.radius))

    def gradient(self, a: np.ndarray) -> np.ndarray:
        return (a - self.center) / self.radius

    def hessian(self, a: np.ndarray) -> np.ndarray:
        return np.eye(3) / self.radius


class EllipsoidSurface:
    """ψ(a) = ½ (Σ (a_i − c_i)² / s_i² − 1)."""

    def __init__(self, center, semi_axes) -> None:
        self.center = np.asarray(center, float)
        self.w = 1.0 / np.asarray(semi_axes, float) ** 2

    def value(self, a):
        d = a - self.center
        return 0.5 * (np.sum(self.w * d * d) - 1.0)

    def gradient(self, a):
        return self.w * (a - self.center)

    def hessian(self, a):
        return np.diag(self.w)


def test_python_sphere_agrees_with_the_rust_sphere(robot) -> None:
    rng = np.random.default_rng(SEED + 11)
    for q in random_configurations(robot, 6):
        pose = robot.frame_pose(q, FRAME)
        center = pose[:3, 3] - RADIUS * pose[:3, 2] + rng.normal(scale=0.01, size=3)  # near Σ
        surface = SphereSurface(center, RADIUS)
        py_c = hfmc.PointOnSurface(surface)
        rs_c = hfmc.PointOnSurface.sphere(center, RADIUS)
        assert py_c.surface is surface
        twist = rng.normal(size=6)
        np.testing.assert_allclose(py_c.residual(pose), rs_c.residual(pose), rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(py_c.jacobian(pose), rs_c.jacobian(pose), rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(
            py_c.jacobian_dot(pose, twist), rs_c.jacobian_dot(pose, twist), rtol=1e-13, atol=1e-15
        )
        py_sys = hfmc.ConstrainedRobot(robot, py_c)
        rs_sys = hfmc.ConstrainedRobot(robot, rs_c)
        v, tau = rng.normal(size=6), rng.normal(scale=5.0, size=6)
        for a, b in zip(py_sys.forward_dynamics(q, v, tau), rs_sys.forward_dynamics(q, v, tau)):
            assert rel_err(a, b) < 1e-12
        assert rel_err(py_sys.constraint_bias(q, v), rs_sys.constraint_bias(q, v)) < 1e-12
    assert surface.calls > 0


def test_python_ellipsoid_kinematics_by_finite_differences(robot) -> None:
    rng = np.random.default_rng(SEED + 12)
    for q in random_configurations(robot, 6):
        a = robot.frame_pose(q, FRAME)[:3, 3]
        surface = EllipsoidSurface(a - np.array([0.3, -0.1, 0.2]), [0.5, 0.3, 0.4])
        sys = hfmc.ConstrainedRobot(robot, hfmc.PointOnSurface(surface))
        v = rng.normal(size=6)
        fd = (sys.residual(q + H * v) - sys.residual(q - H * v)) / (2 * H)
        assert rel_err(sys.constraint_jacobian(q) @ v, fd) < FD_TOL
        fd_e = (sys.constraint_jacobian(q + H * v) - sys.constraint_jacobian(q - H * v)) / (2 * H)
        assert rel_err(sys.constraint_bias(q, v), fd_e @ v) < FD_TOL
        qdd, lam = sys.forward_dynamics(q, v, np.ones(6))
        qdd_ref, lam_ref = kkt(robot, sys, q, v, np.ones(6))
        assert rel_err(qdd, qdd_ref) < TOL and rel_err(lam, lam_ref) < TOL


# ---------------------------------------------------------------------------------------
# bad inputs
# ---------------------------------------------------------------------------------------

Q = np.linspace(-0.5, 0.7, 6)

SYS_METHODS = {
    "residual": ("q",),
    "constraint_jacobian": ("q",),
    "constraint_bias": ("q", "v"),
    "forward_dynamics": ("q", "v", "tau"),
    "split_torque": ("q", "tau"),
    "lambda_desired": ("q", "wrench"),
    "mass_lambda": ("q",),
    "projectors": ("q",),
    "c_lambda_qdot_plus_n_lambda": ("q", "v"),
    "contact_wrench": ("q", "lam"),
    "contact_torques": ("q", "lam"),
    "partition": ("q",),
    "cone_margin": ("lam",),
    "lifts_off": ("lam",),
    "project_wrench": ("lam",),
}
VALID = {
    "q": Q,
    "v": np.linspace(0.3, -0.2, 6),
    "tau": np.linspace(-1, 1, 6),
    "wrench": [0, 0, 20, 0, 0, 0],
    "lam": [20.0, 0.1, 0.0],
}
SYS_ARGS = [(m, a) for m, args in SYS_METHODS.items() for a in args]


@pytest.mark.parametrize("method,arg", SYS_ARGS)
def test_sys_wrong_shape_is_an_input_error(sphere_sys, method, arg) -> None:
    args = {a: VALID[a] for a in SYS_METHODS[method]}
    args[arg] = np.zeros(len(np.atleast_1d(VALID[arg])) + 1)
    with pytest.raises(hfmc.InputError, match=rf"{arg} has shape"):
        getattr(sphere_sys, method)(*args.values())
    args[arg] = np.zeros((2, 3))
    with pytest.raises(ValueError):
        getattr(sphere_sys, method)(*args.values())


@pytest.mark.parametrize("method,arg", SYS_ARGS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_sys_non_finite_is_an_input_error(sphere_sys, method, arg, bad) -> None:
    args = {a: np.array(VALID[a], dtype=float) for a in SYS_METHODS[method]}
    args[arg][1] = bad
    with pytest.raises(hfmc.InputError, match=rf"{arg}\[1\] is not finite"):
        getattr(sphere_sys, method)(*args.values())


@pytest.mark.parametrize(
    "method,args",
    [
        ("residual", ()),
        ("jacobian", ()),
        ("jacobian_dot", (np.zeros(6),)),
    ],
)
def test_constraint_bad_poses(method, args) -> None:
    c = hfmc.DiscOnSphere()
    ok = np.eye(4)
    getattr(c, method)(ok, *args)
    with pytest.raises(hfmc.InputError, match=r"pose has shape \(3, 3\), expected \(4, 4\)"):
        getattr(c, method)(np.eye(3), *args)
    nan = ok.copy()
    nan[0, 3] = np.nan
    with pytest.raises(hfmc.InputError, match="not finite"):
        getattr(c, method)(nan, *args)
    skewed = ok.copy()
    skewed[0, 1] = 0.5
    with pytest.raises(hfmc.InputError, match="not a rotation"):
        getattr(c, method)(skewed, *args)
    mirrored = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(hfmc.InputError, match="not a rotation"):
        getattr(c, method)(mirrored, *args)
    bottom = ok.copy()
    bottom[3, 0] = 1.0
    with pytest.raises(hfmc.InputError, match="homogeneous"):
        getattr(c, method)(bottom, *args)
    if method == "jacobian_dot":
        with pytest.raises(hfmc.InputError, match="twist has shape"):
            c.jacobian_dot(ok, np.zeros(5))


@pytest.mark.parametrize(
    "make",
    [
        lambda: hfmc.DiscOnSphere(center=(np.nan, 0, 0)),
        lambda: hfmc.DiscOnSphere(center=(0, 0)),
        lambda: hfmc.DiscOnSphere(radius=-1.0),
        lambda: hfmc.DiscOnSphere(radius=0.4, rim_radius=0.5),
        lambda: hfmc.DiscOnSphere(rim_radius=float("nan")),
        lambda: hfmc.DiscOnPlane([0, 0, 0], [0, 0, 0], 0.1),
        lambda: hfmc.DiscOnPlane([0, 0, 0], [0, 0, 1], 0.0),
        lambda: hfmc.DiscOnPlane([0, 0, np.inf], [0, 0, 1], 0.1),
        lambda: hfmc.PointOnSurface.sphere([0, 0, 0], 0.0),
        lambda: hfmc.PointOnSurface.sphere([0, 0, 0, 0], 1.0),
        lambda: hfmc.PointOnSurface(object()),
        lambda: hfmc.PointOnSurface(type("NoHessian", (), {"value": 1, "gradient": 2})()),
    ],
)
def test_bad_constraint_parameters_are_input_errors(make) -> None:
    with pytest.raises(hfmc.InputError):
        make()


def test_bad_constrained_robot_arguments(robot) -> None:
    c = hfmc.DiscOnSphere()
    with pytest.raises(hfmc.InputError, match="no frame named 'nope'"):
        hfmc.ConstrainedRobot(robot, c, frame="nope")
    with pytest.raises(hfmc.InputError, match="fixed to the base"):
        hfmc.ConstrainedRobot(robot, c, frame="base_link")
    with pytest.raises(TypeError):
        hfmc.ConstrainedRobot(robot, "disc_on_sphere")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        hfmc.Constraint()  # type: ignore[call-arg]
    pendulum = hfmc.Robot.from_urdf_string(
        """<robot name="pendulum"><link name="base"/>
        <link name="bob"><inertial><origin xyz="0 0 -1"/><mass value="2"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
        <joint name="swing" type="continuous"><parent link="base"/><child link="bob"/>
        <axis xyz="0 1 0"/></joint></robot>"""
    )
    with pytest.raises(hfmc.InputError, match="needs m < n"):
        hfmc.ConstrainedRobot(pendulum, c, frame="bob")


def test_kinematics_at_a_singular_configuration(robot) -> None:
    """At the stretched-out arm (q = 0) the tool cannot translate along the arm: for a point
    on a surface normal to that direction E_q = 0 (to round-off). The kinematic methods do
    not need E_q of full rank and still work."""
    q = np.zeros(6)
    pose = robot.frame_pose(q, FRAME)
    j = robot.frame_jacobian(q, FRAME)
    u, s, _ = np.linalg.svd(j[:3])
    assert s[-1] < 1e-12  # the direction the tool cannot translate along
    normal = pose[:3, :3] @ u[:, -1]
    sys = hfmc.ConstrainedRobot(robot, hfmc.PointOnSurface.sphere(pose[:3, 3] - normal, 1.0))
    np.testing.assert_allclose(sys.residual(q), [0.0], atol=1e-15)
    np.testing.assert_allclose(sys.constraint_jacobian(q), 0.0, atol=1e-14)
    assert np.all(np.isfinite(sys.constraint_bias(q, np.ones(6))))


class Boom(Exception):
    pass


class RaisingSurface(SphereSurface):
    def __init__(self, method: str) -> None:
        super().__init__([1, 0, 0.2], 0.4)
        self.method = method
        self.error = Boom(f"{method} exploded")

    def __getattribute__(self, name):
        if name in ("value", "gradient", "hessian") and name == object.__getattribute__(self, "method"):
            err = object.__getattribute__(self, "error")

            def raiser(a):
                raise err

            return raiser
        return object.__getattribute__(self, name)


@pytest.mark.parametrize(
    "method,call",
    [
        ("value", lambda sys: sys.residual(Q)),
        ("gradient", lambda sys: sys.constraint_jacobian(Q)),
        ("gradient", lambda sys: sys.forward_dynamics(Q, Q, Q)),
        ("hessian", lambda sys: sys.constraint_bias(Q, Q)),
        ("hessian", lambda sys: sys.forward_dynamics(Q, Q, Q)),
        ("gradient", lambda sys: sys.partition(Q)),
    ],
)
def test_surface_exceptions_propagate_unchanged(robot, method, call) -> None:
    surface = RaisingSurface(method)
    sys = hfmc.ConstrainedRobot(robot, hfmc.PointOnSurface(surface))
    with pytest.raises(Boom) as info:
        call(sys)
    assert info.value is surface.error
    # the object still works afterwards for what does not need the failing method
    if method != "value":
        sys.residual(Q)


class BadReturnSurface(SphereSurface):
    def __init__(self, method: str, value) -> None:
        super().__init__([1, 0, 0.2], 0.4)
        self.bad = (method, value)

    def value(self, a):
        return self.bad[1] if self.bad[0] == "value" else super().value(a)

    def gradient(self, a):
        return self.bad[1] if self.bad[0] == "gradient" else super().gradient(a)

    def hessian(self, a):
        return self.bad[1] if self.bad[0] == "hessian" else super().hessian(a)


@pytest.mark.parametrize(
    "method,value,match",
    [
        ("value", np.zeros(2), r"surface.value\(a\) has shape \(2,\), expected a float"),
        ("value", float("nan"), r"surface.value\(a\)\[0\] is not finite"),
        ("value", "abc", r"surface.value\(a\) cannot be converted"),
        ("value", None, r"surface.value\(a\)"),
        ("gradient", np.zeros(4), r"surface.gradient\(a\) has shape \(4,\), expected \(3,\)"),
        ("gradient", [0.0, np.inf, 0.0], r"surface.gradient\(a\)\[1\] is not finite"),
        ("hessian", np.eye(2), r"surface.hessian\(a\) has shape \(2, 2\), expected \(3, 3\)"),
        ("hessian", np.full((3, 3), np.nan), r"surface.hessian\(a\)\[0\] is not finite"),
    ],
)
def test_surface_bad_return_values_are_input_errors(robot, method, value, match) -> None:
    sys = hfmc.ConstrainedRobot(robot, hfmc.PointOnSurface(BadReturnSurface(method, value)))
    with pytest.raises(hfmc.InputError, match=match):
        sys.residual(Q)
        sys.constraint_bias(Q, Q)


def test_surface_calling_back_into_its_own_system_does_not_crash(robot) -> None:
    """A re-entrant call on the same ConstrainedRobot is refused by pyo3's borrow check (a
    RuntimeError raised inside the callback, propagated), never a crash or a deadlock."""
    holder = {}

    class Reentrant(SphereSurface):
        def value(self, a):
            holder["sys"].mass_lambda(Q)
            return super().value(a)

    sys = hfmc.ConstrainedRobot(robot, hfmc.PointOnSurface(Reentrant([1, 0, 0.2], 0.4)))
    holder["sys"] = sys
    with pytest.raises(RuntimeError):
        sys.residual(Q)
    # calling another system from the callback works
    holder["sys"] = hfmc.ConstrainedRobot(robot, hfmc.DiscOnSphere())
    sys.residual(Q)
