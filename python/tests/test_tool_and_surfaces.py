"""``Robot.with_tool`` and the ready-made ``PointOnSurface.cylinder`` / ``.torus``.

Tool: ``with_tool`` must give the same dynamics as the URDF with the tool written as a
fixed-joint child link (loaded by hfmc), and as Pinocchio's model of the bare URDF with the
tool appended by ``appendBodyToJoint`` (an independent implementation of the merge), on the
UR5's ``tool0`` and the paper arm's ``ee`` at random states (fixed seed). Compared: M, rnea
(so C q̇ + N), the tool frame's pose and Jacobian. Both libraries evaluate the same
recursions in float64 on O(1)–O(100) numbers, so they agree to a few hundred ulps:
``TOL = 1e-10`` relative (as ``test_dynamics.py``); hfmc against itself (two routes to the
same merged inertia) agrees to ``1e-12``.

Surfaces: each Rust surface against a numpy implementation of the same ψ plugged in as a
Python surface (residual, E_g, Ė_g, the constrained dynamics), and against finite
differences (central, H = 1e-6: truncation O(H²) and round-off O(ε/H) ≈ 1e-10, so 1e-7).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Tuple

import numpy as np
import pytest

import hfmc

from conftest import PAPER_ARM_URDF, example_robot

SEED = 20000521
TOL = 1e-10
SELF_TOL = 1e-12
H = 1e-6
FD_TOL = 1e-7
UR5 = "ur_description/urdf/ur5_robot.urdf"


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1.0))


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF rpy: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


# The tool: a 1.5 kg disc, a little off its axes, mounted off-centre and turned.
XYZ = (0.01, -0.02, 0.05)
RPY = (0.3, -0.2, 1.1)
MASS = 1.5
COM = (0.003, -0.001, 0.02)
IXX, IXY, IXZ, IYY, IYZ, IZZ = 9.875e-4, 1.0e-5, -2.0e-5, 9.9e-4, 3.0e-6, 1.875e-3
INERTIA = np.array([[IXX, IXY, IXZ], [IXY, IYY, IYZ], [IXZ, IYZ, IZZ]])


def offset() -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(*RPY)
    t[:3, 3] = XYZ
    return t


def with_tool_link(urdf: str, parent: str, name: str = "disc") -> str:
    """The URDF text with the tool as link `name` on a fixed joint under `parent`."""
    f = lambda xs: " ".join(repr(float(x)) for x in xs)  # noqa: E731 - round-trip floats
    tool = f"""
  <link name="{name}"><inertial><origin xyz="{f(COM)}" rpy="0 0 0"/><mass value="{MASS!r}"/>
    <inertia ixx="{IXX!r}" ixy="{IXY!r}" ixz="{IXZ!r}" iyy="{IYY!r}" iyz="{IYZ!r}" izz="{IZZ!r}"/>
  </inertial></link>
  <joint name="{name}_mount" type="fixed"><origin xyz="{f(XYZ)}" rpy="{f(RPY)}"/>
    <parent link="{parent}"/><child link="{name}"/></joint>
</robot>"""
    end = urdf.rindex("</robot>")
    return urdf[:end] + tool


def random_states(n: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-3, 3, n), rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)


@pytest.fixture(scope="module")
def ur5_path() -> Path:
    return example_robot(UR5)


# ---------------------------------------------------------------------------------------
# with_tool
# ---------------------------------------------------------------------------------------


def check_against_urdf(urdf: str, parent: str) -> None:
    bare = hfmc.Robot.from_urdf_string(urdf)
    tooled = bare.with_tool(parent=parent, name="disc", offset=offset(), mass=MASS, com=COM,
                            inertia=INERTIA)
    loaded = hfmc.Robot.from_urdf_string(with_tool_link(urdf, parent))
    assert tooled.frame_names == bare.frame_names + ["disc"]
    assert sorted(tooled.frame_names) == sorted(loaded.frame_names)
    assert "disc" not in bare.frame_names  # the robot given is unchanged
    for q, v, a in random_states(bare.dof, 20, SEED):
        assert rel_err(tooled.mass_matrix(q), loaded.mass_matrix(q)) < SELF_TOL
        assert rel_err(tooled.rnea(q, v, a), loaded.rnea(q, v, a)) < SELF_TOL
        for frame in ("disc", parent):
            assert rel_err(tooled.frame_pose(q, frame), loaded.frame_pose(q, frame)) < SELF_TOL
        np.testing.assert_allclose(tooled.frame_pose(q, "disc"),
                                   tooled.frame_pose(q, parent) @ offset(), atol=SELF_TOL)
        # the tool adds mass where it is: the dynamics change
        assert rel_err(tooled.mass_matrix(q), bare.mass_matrix(q)) > 1e-4


def test_with_tool_paper_arm_equals_fixed_joint_link() -> None:
    if not PAPER_ARM_URDF.is_file():
        pytest.skip(f"{PAPER_ARM_URDF} does not exist")
    check_against_urdf(PAPER_ARM_URDF.read_text(), "ee")


def test_with_tool_ur5_equals_fixed_joint_link(ur5_path: Path) -> None:
    check_against_urdf(ur5_path.read_text(), "tool0")


def test_with_tool_ur5_against_pinocchio(ur5_path: Path) -> None:
    """Pinocchio: the bare UR5 with the tool appended to tool0's joint by
    ``appendBodyToJoint`` (its own SE(3) action and inertia sum) and an ``OP_FRAME`` there."""
    pin = pytest.importorskip("pinocchio", reason="Pinocchio (PyPI package 'pin') is not installed")
    model = pin.buildModelFromUrdf(str(ur5_path))
    fid = model.getFrameId("tool0")
    tool0 = model.frames[fid]
    jid = tool0.parentJoint
    placement = tool0.placement * pin.SE3(offset()[:3, :3], np.array(XYZ))
    model.appendBodyToJoint(jid, pin.Inertia(MASS, np.array(COM), INERTIA), placement)
    disc = model.addFrame(pin.Frame("disc", jid, fid, placement, pin.FrameType.OP_FRAME))
    data = model.createData()

    ours = hfmc.Robot.from_urdf(ur5_path).with_tool("tool0", "disc", offset(), MASS, COM, INERTIA)
    names = list(model.names)[1:]
    assert model.nq == model.nv == ours.dof
    perm = [names.index(j) for j in ours.joint_names]  # our coordinate i is pin's perm[i]

    def to_pin(x: np.ndarray) -> np.ndarray:
        out = np.zeros(model.nv)
        out[perm] = x
        return out

    for q, v, a in random_states(ours.dof, 50, SEED + 1):
        qp, vp, ap = to_pin(q), to_pin(v), to_pin(a)
        m_pin = pin.crba(model, data, qp)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        assert rel_err(ours.mass_matrix(q), m_pin[np.ix_(perm, perm)]) < TOL
        assert rel_err(ours.rnea(q, v, a), pin.rnea(model, data, qp, vp, ap)[perm]) < TOL
        pin.forwardKinematics(model, data, qp)
        pin.updateFramePlacements(model, data)
        assert rel_err(ours.frame_pose(q, "disc"), data.oMf[disc].homogeneous) < TOL
        j_pin = pin.computeFrameJacobian(model, data, qp, disc, pin.ReferenceFrame.LOCAL)
        assert rel_err(ours.frame_jacobian(q, "disc"), j_pin[:, perm]) < TOL


def test_with_tool_on_a_base_frame_changes_no_dynamics() -> None:
    arm = hfmc.Robot.paper_arm()
    fixture = arm.with_tool("base_link", "fixture", offset(), MASS, COM, INERTIA)
    assert fixture.frame_names == arm.frame_names + ["fixture"]
    for q, v, a in random_states(arm.dof, 5, SEED + 2):
        np.testing.assert_array_equal(fixture.mass_matrix(q), arm.mass_matrix(q))
        np.testing.assert_array_equal(fixture.rnea(q, v, a), arm.rnea(q, v, a))
        np.testing.assert_allclose(fixture.frame_pose(q, "fixture"), offset(), atol=1e-15)


def test_with_tool_stacks_and_accepts_array_likes() -> None:
    arm = hfmc.Robot.paper_arm()
    a = arm.with_tool("ee", "disc", offset().tolist(), 1, [0, 0, 0.02], np.eye(3).tolist())
    b = a.with_tool("disc", "tip", np.eye(4), 0.0, (0, 0, 0), np.zeros((3, 3)))  # a marker
    assert b.frame_names[-2:] == ["disc", "tip"]
    q = np.full(arm.dof, 0.3)
    np.testing.assert_array_equal(b.mass_matrix(q), a.mass_matrix(q))
    assert a.mass_matrix(q)[0, 0] > arm.mass_matrix(q)[0, 0]


BAD_TOOLS: Tuple[Tuple[str, dict, type, str], ...] = (
    ("unknown parent", {"parent": "flange"}, hfmc.InputError, "flange"),
    ("duplicate name", {"name": "link3"}, hfmc.ModelError, "link3"),
    ("duplicate of the parent", {"name": "ee"}, hfmc.ModelError, "ee"),
    ("nan mass", {"mass": float("nan")}, hfmc.InputError, "mass"),
    ("mass not a number", {"mass": "heavy"}, hfmc.InputError, "mass"),
    ("negative mass", {"mass": -1.0}, hfmc.ModelError, "negative mass"),
    ("com shape", {"com": (0, 0)}, hfmc.InputError, "com"),
    ("com nan", {"com": (0, float("inf"), 0)}, hfmc.InputError, "com"),
    ("inertia shape", {"inertia": np.eye(2)}, hfmc.InputError, "inertia"),
    ("inertia nan", {"inertia": np.diag([1e-3, float("nan"), 1e-3])}, hfmc.InputError, "inertia"),
    ("asymmetric", {"inertia": INERTIA + np.triu(np.full((3, 3), 1e-4), 1)}, hfmc.ModelError,
     "symmetric"),
    ("negative moment", {"inertia": np.diag([1e-3, 1e-3, -1e-3])}, hfmc.ModelError,
     "semidefinite"),
    ("triangle", {"inertia": np.diag([1e-3, 1e-3, 1e-2])}, hfmc.ModelError, "triangle"),
    ("offset shape", {"offset": np.eye(3)}, hfmc.InputError, "offset"),
    ("offset bottom row", {"offset": np.diag([1.0, 1.0, 1.0, 2.0])}, hfmc.InputError, "offset"),
    ("offset scaled", {"offset": np.diag([1.1, 1.0, 1.0, 1.0])}, hfmc.InputError, "offset"),
    ("offset mirrored", {"offset": np.diag([1.0, 1.0, -1.0, 1.0])}, hfmc.InputError, "offset"),
    # within the 1e-6 of a pose argument, beyond the 1e-9 a model placement takes
    ("offset sheared", {"offset": np.array([[1, 1e-7, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                            [0, 0, 0, 1.0]])}, hfmc.InputError, "rigid"),
)


@pytest.mark.parametrize("what,change,error,match", BAD_TOOLS, ids=[b[0] for b in BAD_TOOLS])
def test_bad_tools_are_typed_errors(what: str, change: dict, error: type, match: str) -> None:
    arm = hfmc.Robot.paper_arm()
    kwargs = dict(parent="ee", name="disc", offset=offset(), mass=MASS, com=COM, inertia=INERTIA)
    kwargs.update(change)
    with pytest.raises(error, match=match):
        arm.with_tool(**kwargs)
    assert "disc" not in arm.frame_names


# ---------------------------------------------------------------------------------------
# cylinder and torus
# ---------------------------------------------------------------------------------------


class NumpyCylinder:
    """ψ(a) = (|P d|² − r²)/(2r), written independently of the Rust one."""

    def __init__(self, point, axis, radius: float) -> None:
        self.p = np.asarray(point, float)
        u = np.asarray(axis, float)
        self.u = u / np.linalg.norm(u)
        self.r = float(radius)
        self.proj = np.eye(3) - np.outer(self.u, self.u)

    def value(self, a):
        d = self.proj @ (a - self.p)
        return (d @ d - self.r**2) / (2 * self.r)

    def gradient(self, a):
        return self.proj @ (a - self.p) / self.r

    def hessian(self, a):
        return self.proj / self.r


class NumpyTorus:
    """ψ(a) = (s² − r²)/(2r), s² = (ρ − R)² + h², derivatives from ∇s² = 2(d − R p/ρ)."""

    def __init__(self, center, axis, major: float, minor: float) -> None:
        self.c = np.asarray(center, float)
        u = np.asarray(axis, float)
        self.u = u / np.linalg.norm(u)
        self.big, self.r = float(major), float(minor)

    def _parts(self, a):
        d = a - self.c
        h = d @ self.u
        p = d - h * self.u
        return d, h, p, float(np.linalg.norm(p))

    def value(self, a):
        _, h, _, rho = self._parts(a)
        return ((rho - self.big) ** 2 + h * h - self.r**2) / (2 * self.r)

    def gradient(self, a):
        d, _, p, rho = self._parts(a)
        return (d - self.big * p / rho) / self.r

    def hessian(self, a):
        _, _, p, rho = self._parts(a)
        proj = np.eye(3) - np.outer(self.u, self.u)
        n = p / rho
        return (np.eye(3) - self.big / rho * (proj - np.outer(n, n))) / self.r


def orthogonal(u: np.ndarray) -> np.ndarray:
    e = np.eye(3)[0] if abs(u[0]) < 0.6 else np.eye(3)[1]
    w = np.cross(u, e)
    return w / np.linalg.norm(w)


def cylinder_through(pose: np.ndarray, rng) -> Tuple[hfmc.PointOnSurface, NumpyCylinder]:
    """A cylinder of radius 0.3 whose surface passes through the tool origin, normal z_E."""
    a, n = pose[:3, 3], pose[:3, 2]
    u = orthogonal(n) * rng.uniform(0.5, 2.0)
    args = (a - 0.3 * n + rng.normal(size=1) * u, u, 0.3)
    return hfmc.PointOnSurface.cylinder(*args), NumpyCylinder(*args)


def torus_through(pose: np.ndarray, rng) -> Tuple[hfmc.PointOnSurface, NumpyTorus]:
    """A torus (R = 0.5, r = 0.2) through the tool origin at latitude θ, normal z_E."""
    a, n = pose[:3, 3], pose[:3, 2]
    u = orthogonal(n)
    th = rng.uniform(-1.2, 1.2)
    axis = n * math.sin(th) + u * math.cos(th)
    radial = (n - axis * math.sin(th)) / math.cos(th)
    args = (a - 0.2 * n - 0.5 * radial, 3.0 * axis, 0.5, 0.2)
    return hfmc.PointOnSurface.torus(*args), NumpyTorus(*args)


SURFACES: dict = {"cylinder": cylinder_through, "torus": torus_through}


def configurations(robot: hfmc.Robot, frame: str, count: int, seed: int):
    rng = np.random.default_rng(seed)
    found = 0
    while found < count:
        q = rng.uniform(-1.3, 1.3, robot.dof)
        if np.linalg.cond(robot.frame_jacobian(q, frame)) < 1e3:
            found += 1
            yield q


@pytest.mark.parametrize("kind", sorted(SURFACES))
def test_rust_surface_agrees_with_numpy_surface(kind: str) -> None:
    robot = hfmc.Robot.paper_arm()
    rng = np.random.default_rng(SEED + 3)
    make: Callable = SURFACES[kind]
    for q in configurations(robot, "ee", 8, SEED + 4):
        pose = robot.frame_pose(q, "ee")
        rust, numpy_surface = make(pose, rng)
        py = hfmc.PointOnSurface(numpy_surface)
        assert abs(rust.residual(pose)[0]) < 1e-12  # built through the tool
        off = pose.copy()
        off[:3, 3] += rng.normal(scale=0.05, size=3)  # and off the surface
        twist = rng.normal(size=6)
        for g in (pose, off):
            np.testing.assert_allclose(rust.residual(g), py.residual(g), rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(rust.jacobian(g), py.jacobian(g), rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(rust.jacobian_dot(g, twist), py.jacobian_dot(g, twist),
                                       rtol=1e-11, atol=1e-13)
        rs_sys, py_sys = hfmc.ConstrainedRobot(robot, rust), hfmc.ConstrainedRobot(robot, py)
        v, tau = rng.normal(size=6), rng.normal(scale=5.0, size=6)
        for x, y in zip(rs_sys.forward_dynamics(q, v, tau), py_sys.forward_dynamics(q, v, tau)):
            assert rel_err(x, y) < 1e-11


@pytest.mark.parametrize("kind", sorted(SURFACES))
def test_surface_kinematics_by_finite_differences(kind: str) -> None:
    """E_q = ∂Ψ_q/∂q and Ė_q q̇ = d/dt (E_q q̇) along q + t q̇, on Σ with q̇ in σ_q."""
    robot = hfmc.Robot.paper_arm()
    rng = np.random.default_rng(SEED + 5)
    for q in configurations(robot, "ee", 6, SEED + 6):
        c, _ = SURFACES[kind](robot.frame_pose(q, "ee"), rng)
        sys = hfmc.ConstrainedRobot(robot, c)
        assert abs(sys.residual(q)[0]) < 1e-12
        v = sys.partition(q).T @ rng.normal(size=sys.free_dof)
        e = sys.constraint_jacobian(q)
        assert abs((e @ v)[0]) < 1e-12
        fd = np.stack([(sys.residual(q + H * ei) - sys.residual(q - H * ei)) / (2 * H)
                       for ei in np.eye(robot.dof)], axis=1)
        assert rel_err(e, fd) < FD_TOL
        fd_bias = (sys.constraint_jacobian(q + H * v) @ v - sys.constraint_jacobian(q - H * v) @ v) / (2 * H)
        assert rel_err(sys.constraint_bias(q, v), fd_bias) < FD_TOL
        qdd, lam = sys.forward_dynamics(q, v, rng.normal(scale=5.0, size=robot.dof))
        assert abs((e @ qdd + sys.constraint_bias(q, v))[0]) < 1e-9 * max(1.0, np.abs(qdd).max())


def test_ready_made_surfaces_describe_themselves() -> None:
    c = hfmc.PointOnSurface.cylinder([0, 0, 0.1], [0, 0, 2], 0.25)
    assert (c.name, c.dim, c.surface) == ("point_on_surface", 1, None)
    assert c.cone == [{"kind": "nonnegative", "row": 0}]
    assert c.parameters == {"surface": "cylinder", "point": "[0.0, 0.0, 0.1]",
                            "axis": "[0.0, 0.0, 1.0]", "radius": "0.25"}
    assert repr(c) == "PointOnSurface.cylinder(point=[0.0, 0.0, 0.1], axis=[0.0, 0.0, 1.0], radius=0.25)"
    t = hfmc.PointOnSurface.torus([0, 0, 0], [1, 0, 0], 0.5, 0.1)
    assert t.parameters["surface"] == "torus" and t.parameters["minor"] == "0.1"
    assert repr(t).startswith("PointOnSurface.torus(center=[0.0, 0.0, 0.0], axis=[1.0, 0.0, 0.0]")
    s = hfmc.PointOnSurface.sphere([1, 0, 0.2], 0.4)
    assert repr(s) == "PointOnSurface.sphere(center=[1.0, 0.0, 0.2], radius=0.4)"
    # on the torus axis the gradient does not exist: a typed error, not a NaN
    pose = np.eye(4)
    with pytest.raises(hfmc.HfmcError, match="axis"):
        t.jacobian(pose)
    assert t.residual(pose)[0] == pytest.approx((0.25 - 0.01) / 0.2)


BAD_SURFACES = (
    ("cylinder zero axis", lambda: hfmc.PointOnSurface.cylinder([0, 0, 0], [0, 0, 0], 1.0), "axis"),
    ("cylinder radius 0", lambda: hfmc.PointOnSurface.cylinder([0, 0, 0], [0, 0, 1], 0.0), "radius"),
    ("cylinder radius < 0", lambda: hfmc.PointOnSurface.cylinder([0, 0, 0], [0, 0, 1], -1), "radius"),
    ("cylinder radius nan", lambda: hfmc.PointOnSurface.cylinder([0, 0, 0], [0, 0, 1], math.nan),
     "radius"),
    ("cylinder point shape", lambda: hfmc.PointOnSurface.cylinder([0, 0], [0, 0, 1], 1.0), "point"),
    ("cylinder point nan", lambda: hfmc.PointOnSurface.cylinder([0, math.inf, 0], [0, 0, 1], 1.0),
     "point"),
    ("torus zero axis", lambda: hfmc.PointOnSurface.torus([0, 0, 0], [0, 0, 0], 1.0, 0.5), "axis"),
    ("torus axis shape", lambda: hfmc.PointOnSurface.torus([0, 0, 0], [0, 1], 1.0, 0.5), "axis"),
    ("torus major 0", lambda: hfmc.PointOnSurface.torus([0, 0, 0], [0, 0, 1], 0.0, 0.5), "major"),
    ("torus minor < 0", lambda: hfmc.PointOnSurface.torus([0, 0, 0], [0, 0, 1], 1.0, -0.5), "minor"),
    ("torus minor = major", lambda: hfmc.PointOnSurface.torus([0, 0, 0], [0, 0, 1], 1.0, 1.0),
     "minor"),
    ("torus minor > major", lambda: hfmc.PointOnSurface.torus([0, 0, 0], [0, 0, 1], 1.0, 2.0),
     "minor"),
    ("torus center nan", lambda: hfmc.PointOnSurface.torus([math.nan, 0, 0], [0, 0, 1], 1.0, 0.5),
     "center"),
)


@pytest.mark.parametrize("what,make,match", BAD_SURFACES, ids=[b[0] for b in BAD_SURFACES])
def test_bad_surface_parameters_are_input_errors(what: str, make: Callable, match: str) -> None:
    with pytest.raises(hfmc.InputError, match=match):
        make()
