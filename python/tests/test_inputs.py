"""The Python boundary: argument conversion and checking, exceptions, URDF options, stubs.

Every array argument of every method is taken as ``numpy.asarray(x, dtype=float64)`` takes
it; a wrong shape raises ``hfmc.InputError`` naming the argument and both shapes, a NaN or
infinity ``hfmc.InputError`` naming the argument and the index. A bad or unreadable robot
description is ``hfmc.ModelError`` (a missing file too: it is a bad robot description, not
an ``OSError``); unknown frame/joint names and bad option values are ``hfmc.InputError``.
"""

from __future__ import annotations

import importlib.util
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import hfmc

N = 6  # the paper arm
FRAME = "ee"

# method -> its arguments; "frame" is the frame name, the others arrays of shape (n,)
METHODS = {
    "rnea": ("q", "v", "a"),
    "mass_matrix": ("q",),
    "coriolis_matrix": ("q", "v"),
    "gravity": ("q",),
    "nonlinear_effects": ("q", "v"),
    "forward_dynamics": ("q", "v", "tau"),
    "frame_pose": ("q", "frame"),
    "frame_jacobian": ("q", "frame"),
    "frame_jdot_qdot": ("q", "v", "frame"),
    "frame_velocity": ("q", "v", "frame"),
}
OUT_SHAPES = {
    "rnea": (N,),
    "mass_matrix": (N, N),
    "coriolis_matrix": (N, N),
    "gravity": (N,),
    "nonlinear_effects": (N,),
    "forward_dynamics": (N,),
    "frame_pose": (4, 4),
    "frame_jacobian": (6, N),
    "frame_jdot_qdot": (6,),
    "frame_velocity": (6,),
}
ARRAY_ARGS = [(m, a) for m, args in METHODS.items() for a in args if a != "frame"]

SIMPLE_URDF = """<robot name="pendulum">
  <link name="base"/>
  <link name="bob">
    <inertial><origin xyz="0 0 -1"/><mass value="2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="swing" type="continuous">
    <parent link="base"/><child link="bob"/><axis xyz="0 1 0"/>
  </joint>
</robot>"""


@pytest.fixture(scope="module")
def robot() -> hfmc.Robot:
    return hfmc.Robot.paper_arm()


def valid_args(method: str) -> dict:
    values = {
        "q": np.linspace(-1.0, 1.2, N),
        "v": np.linspace(0.5, -0.7, N),
        "a": np.linspace(0.3, 0.9, N),
        "tau": np.linspace(-2.0, 3.0, N),
        "frame": FRAME,
    }
    return {name: values[name] for name in METHODS[method]}


def call(robot: hfmc.Robot, method: str, **override):
    args = valid_args(method)
    args.update(override)
    return getattr(robot, method)(*[args[a] for a in METHODS[method]])


# --- outputs ------------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_returns_new_float64_arrays(robot, method) -> None:
    out = call(robot, method)
    assert isinstance(out, np.ndarray)
    assert out.dtype == np.float64
    assert out.shape == OUT_SHAPES[method]
    assert out.flags.c_contiguous and out.flags.writeable
    assert np.all(np.isfinite(out))
    again = call(robot, method)
    assert again is not out and not np.shares_memory(again, out)
    out[...] = 1e300  # writing into one result changes nothing else
    np.testing.assert_array_equal(call(robot, method), again)


# --- accepted inputs ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "convert",
    [
        list,
        tuple,
        lambda x: [float(t) for t in x],
        lambda x: np.asarray(x, dtype=np.float32),
        lambda x: np.repeat(x, 2)[::2],  # not contiguous
        lambda x: np.asarray(x).reshape(1, -1)[0],
        lambda x: np.asfortranarray(x),
    ],
    ids=["list", "tuple", "list-of-float", "float32", "strided", "view", "fortran"],
)
@pytest.mark.parametrize("method,arg", ARRAY_ARGS)
def test_array_likes_accepted(robot, method, arg, convert) -> None:
    converted = convert(valid_args(method)[arg])
    expected = call(robot, method, **{arg: np.asarray(converted, dtype=np.float64)})
    np.testing.assert_array_equal(call(robot, method, **{arg: converted}), expected)


@pytest.mark.parametrize("method,arg", ARRAY_ARGS)
def test_ints_accepted(robot, method, arg) -> None:
    ints = [1, 0, -1, 2, 0, 1]
    expected = call(robot, method, **{arg: np.array(ints, dtype=np.float64)})
    for x in (ints, tuple(ints), np.array(ints, dtype=np.int64), np.array(ints, dtype=np.int8)):
        np.testing.assert_array_equal(call(robot, method, **{arg: x}), expected)
    zeros = call(robot, method, **{arg: [0] * N})
    np.testing.assert_array_equal(zeros, call(robot, method, **{arg: np.zeros(N)}))


# --- rejected inputs ----------------------------------------------------------------------

BAD_SHAPES = [
    (np.zeros(N - 1), rf"\({N - 1},\)"),
    (np.zeros(N + 1), rf"\({N + 1},\)"),
    (np.zeros((N, 1)), rf"\({N}, 1\)"),
    (np.zeros((1, N)), rf"\(1, {N}\)"),
    (np.zeros((2, N)), rf"\(2, {N}\)"),
    (np.zeros(0), r"\(0,\)"),
    (1.0, r"\(\)"),
    ([[0.0] * N], rf"\(1, {N}\)"),
]


@pytest.mark.parametrize("bad,shape", BAD_SHAPES, ids=[str(i) for i in range(len(BAD_SHAPES))])
@pytest.mark.parametrize("method,arg", ARRAY_ARGS)
def test_wrong_shape(robot, method, arg, bad, shape) -> None:
    pattern = rf"^{arg} has shape {shape}, expected \({N},\)$"
    with pytest.raises(hfmc.InputError, match=pattern):
        call(robot, method, **{arg: bad})


@pytest.mark.parametrize("value,text", [(np.nan, "nan"), (np.inf, "inf"), (-np.inf, "-inf")])
@pytest.mark.parametrize("method,arg", ARRAY_ARGS)
def test_non_finite(robot, method, arg, value, text) -> None:
    for index in (0, 3, N - 1):
        x = np.array(valid_args(method)[arg], dtype=float)
        x[index] = value
        with pytest.raises(hfmc.InputError, match=rf"^{arg}\[{index}\] is not finite \({text}\)$"):
            call(robot, method, **{arg: x})
        with pytest.raises(ValueError):  # InputError is a ValueError, also for lists
            call(robot, method, **{arg: list(x)})


@pytest.mark.parametrize("method,arg", ARRAY_ARGS)
def test_unconvertible(robot, method, arg) -> None:
    for bad in ("abc", [1.0, "x", 0, 0, 0, 0], [[1.0, 2.0], [3.0]], object(), {"a": 1}):
        with pytest.raises(hfmc.InputError, match=rf"^{arg}"):
            call(robot, method, **{arg: bad})
    with pytest.raises(hfmc.InputError, match=rf"^{arg} has shape \(\)"):
        call(robot, method, **{arg: None})


@pytest.mark.parametrize("method", [m for m, args in METHODS.items() if "frame" in args])
def test_unknown_frame(robot, method) -> None:
    with pytest.raises(hfmc.InputError, match=r"^no frame named 'no_such_frame'$"):
        call(robot, method, frame="no_such_frame")
    with pytest.raises(ValueError):
        call(robot, method, frame="")
    with pytest.raises(TypeError):
        call(robot, method, frame=3)


def test_wrong_argument_count(robot) -> None:
    with pytest.raises(TypeError):
        robot.rnea(np.zeros(N), np.zeros(N))
    with pytest.raises(TypeError):
        robot.gravity()


# --- robots -------------------------------------------------------------------------------


def test_paper_arm(robot) -> None:
    assert robot.dof == N
    assert robot.joint_names == [f"joint{i}" for i in range(1, 7)]
    assert "ee" in robot.frame_names and "base_link" in robot.frame_names
    assert robot.ignored_mimics == []
    assert repr(robot) == "Robot(name='paper_arm', dof=6, frames=8)"
    np.testing.assert_array_equal(robot.gravity_vector, [0.0, 0.0, -9.81])


def test_from_urdf_string_and_options() -> None:
    r = hfmc.Robot.from_urdf_string(SIMPLE_URDF)
    assert (r.dof, r.joint_names, r.frame_names, r.name) == (1, ["swing"], ["base", "bob"], "pendulum")
    # pendulum hanging at angle 0.3 about y: N = m g l sin(0.3) with the default gravity
    assert r.gravity([0.3])[0] == pytest.approx(2 * 9.81 * np.sin(0.3), rel=1e-12)
    for g in ([0, 0, -1], (0, 0, -1), np.array([0.0, 0.0, -1.0], dtype=np.float32)):
        r1 = hfmc.Robot.from_urdf_string(SIMPLE_URDF, gravity=g)
        assert r1.gravity([0.3])[0] == pytest.approx(2 * np.sin(0.3), rel=1e-12)
        np.testing.assert_array_equal(r1.gravity_vector, [0.0, 0.0, -1.0])


@pytest.mark.parametrize("bad,pattern", [
    ([0, 0], r"^gravity has shape \(2,\), expected \(3,\)$"),
    (np.zeros((3, 1)), r"^gravity has shape \(3, 1\), expected \(3,\)$"),
    ([0, np.nan, 0], r"^gravity\[1\] is not finite \(nan\)$"),
    ([0, 0, -np.inf], r"^gravity\[2\] is not finite \(-inf\)$"),
    ("down", r"^gravity"),
])
def test_bad_gravity(bad, pattern) -> None:
    with pytest.raises(hfmc.InputError, match=pattern):
        hfmc.Robot.from_urdf_string(SIMPLE_URDF, gravity=bad)


def test_bad_urdf_string() -> None:
    for xml in ("", "<robot", "not xml at all", "<robot name='x'></robot>",
                SIMPLE_URDF.replace('<mass value="2"/>', '<mass value="-2"/>'),
                SIMPLE_URDF.replace('xyz="0 1 0"', 'xyz="0 0 0"'),
                SIMPLE_URDF.replace('type="continuous"', 'type="floating"'),
                SIMPLE_URDF.replace('xyz="0 0 -1"', 'xyz="0 nan -1"'),
                SIMPLE_URDF.replace('<child link="bob"/>', '<child link="bobby"/>')):
        with pytest.raises(hfmc.ModelError) as info:
            hfmc.Robot.from_urdf_string(xml)
        assert isinstance(info.value, ValueError) and str(info.value)


def test_missing_file(tmp_path) -> None:
    missing = tmp_path / "nope.urdf"
    with pytest.raises(hfmc.ModelError, match="nope.urdf"):
        hfmc.Robot.from_urdf(missing)
    with pytest.raises(hfmc.ModelError):
        hfmc.Robot.from_urdf(str(missing))
    with pytest.raises(hfmc.ModelError):  # a directory is not a URDF file either
        hfmc.Robot.from_urdf(tmp_path)
    with pytest.raises(TypeError):
        hfmc.Robot.from_urdf(42)


def test_path_types(tmp_path) -> None:
    path = tmp_path / "pendulum.urdf"
    path.write_text(SIMPLE_URDF)

    class FsPath(os.PathLike):
        def __fspath__(self) -> str:
            return str(path)

    for p in (path, str(path), FsPath()):
        assert hfmc.Robot.from_urdf(p).joint_names == ["swing"]
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot")
    with pytest.raises(hfmc.ModelError):
        hfmc.Robot.from_urdf(bad)


def test_bad_mimic_option() -> None:
    for mimic in ("ignore", "", "Error"):
        with pytest.raises(hfmc.InputError, match="mimic"):
            hfmc.Robot.from_urdf_string(SIMPLE_URDF, mimic=mimic)
    with pytest.raises(TypeError):
        hfmc.Robot.from_urdf_string(SIMPLE_URDF, mimic=None)


def test_panda_mimic(panda_urdf) -> None:
    robot = hfmc.Robot.from_urdf(panda_urdf)
    assert robot.dof == 9
    assert robot.ignored_mimics == [{"joint": "panda_finger_joint2", "mimicked": "panda_finger_joint1",
                                     "multiplier": 1.0, "offset": 0.0}]
    assert robot.dof == hfmc.Robot.from_urdf(panda_urdf, mimic="independent").dof
    with pytest.raises(hfmc.ModelError, match="panda_finger_joint2"):
        hfmc.Robot.from_urdf(panda_urdf, mimic="error")


def test_panda_lock_fingers(panda_urdf) -> None:
    fingers = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
    for locks in (fingers, list(fingers.items()), {k: int(0) for k in fingers}):
        robot = hfmc.Robot.from_urdf(panda_urdf, lock_joints=locks)
        assert robot.dof == 7
        assert robot.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
        assert "panda_leftfinger" in robot.frame_names
    # with the mimic joint locked, refusing mimic joints refuses nothing
    assert hfmc.Robot.from_urdf(panda_urdf, mimic="error", lock_joints=fingers).dof == 7
    assert hfmc.Robot.from_urdf(panda_urdf, lock_joints={}).dof == 9
    # the finger position moves the finger frame
    q = np.zeros(7)
    a = hfmc.Robot.from_urdf(panda_urdf, lock_joints=fingers).frame_pose(q, "panda_leftfinger")
    b = hfmc.Robot.from_urdf(panda_urdf, lock_joints={**fingers, "panda_finger_joint1": 0.03})
    assert abs(np.linalg.norm(b.frame_pose(q, "panda_leftfinger")[:3, 3] - a[:3, 3]) - 0.01) < 1e-12


def test_bad_lock_joints(panda_urdf) -> None:
    with pytest.raises(hfmc.InputError, match="no_such_joint"):
        hfmc.Robot.from_urdf(panda_urdf, lock_joints={"no_such_joint": 0.0})
    for bad in (np.nan, np.inf, "x"):
        with pytest.raises(hfmc.InputError, match="panda_finger_joint1"):
            hfmc.Robot.from_urdf(panda_urdf, lock_joints={"panda_finger_joint1": bad})
    for bad in (3, [1, 2], ["panda_finger_joint1"], {1: 0.0}):
        with pytest.raises(hfmc.InputError, match="lock_joints"):
            hfmc.Robot.from_urdf(panda_urdf, lock_joints=bad)


# --- exceptions ---------------------------------------------------------------------------


def test_exception_tree() -> None:
    assert issubclass(hfmc.HfmcError, Exception)
    for cls in (hfmc.ModelError, hfmc.InputError, hfmc.SolverError):
        assert issubclass(cls, hfmc.HfmcError)
    assert issubclass(hfmc.ModelError, ValueError)
    assert issubclass(hfmc.InputError, ValueError)
    assert issubclass(hfmc.SolverError, RuntimeError)
    assert not issubclass(hfmc.SolverError, ValueError)
    assert not issubclass(hfmc.ModelError, hfmc.InputError)
    assert not issubclass(hfmc.InputError, hfmc.ModelError)
    from hfmc import _hfmc

    for name in ("HfmcError", "ModelError", "InputError", "SolverError"):
        assert getattr(_hfmc, name) is getattr(hfmc, name)
        assert getattr(hfmc, name).__module__ == "hfmc"


def test_errors_carry_the_rust_message(robot) -> None:
    with pytest.raises(hfmc.HfmcError) as info:
        robot.gravity(np.zeros(3))
    assert str(info.value) == "q has shape (3,), expected (6,)"
    assert info.value.args == ("q has shape (3,), expected (6,)",)


# --- stubs --------------------------------------------------------------------------------


def test_stubs_match_module(tmp_path) -> None:
    # the one run of stubtest in scripts/test-all.sh: under CI a missing mypy fails
    if importlib.util.find_spec("mypy") is None:
        from conftest import running_in_ci

        reason = "mypy is not installed: pip install mypy to check _hfmc.pyi with mypy.stubtest"
        if running_in_ci():
            pytest.fail(f"CI=true and {reason}", pytrace=False)
        pytest.skip(reason)
    env = dict(os.environ, MYPY_CACHE_DIR=str(tmp_path / "mypy_cache"))
    result = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "hfmc"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_version() -> None:
    assert isinstance(hfmc.__version__, str) and hfmc.__version__.count(".") == 2


def test_py_typed_shipped() -> None:
    assert (pathlib.Path(hfmc.__file__).parent / "py.typed").is_file()
    assert (pathlib.Path(hfmc.__file__).parent / "_hfmc.pyi").is_file()
