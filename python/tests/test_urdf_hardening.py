"""Hostile and real-world URDFs through ``hfmc.Robot.from_urdf*``.

- Hostile documents (10⁵ and 10⁶ nested elements, a 50 MB attribute, 10⁵-link chains) are
  loaded in a **child process** (:func:`run_child`): a stack overflow there kills the child,
  not pytest, and the test asserts the child's exit status and what it printed. The child
  runs the load on a thread with a 256 KiB stack (``threading.stack_size``), a thirty-second
  of a main thread's: a recursion that grows with the input would overflow it at once.
  Before the loader's limits, 10⁵ nested elements (and 10⁵ hidden in a ``<!DOCTYPE>``)
  killed the interpreter with SIGSEGV.
- Inertias that break the triangle inequality while positive definite (example-robot-data's
  Allegro hand, ``link_3.0``): ``inertia="warn"`` (the default) loads them with an
  ``hfmc.ModelWarning`` per link and lists them in ``robot.model_warnings``;
  ``inertia="strict"`` refuses them; an inertia that is not positive semidefinite is refused
  in both. The Allegro hand's dynamics are checked against Pinocchio with the helpers and
  tolerance of ``test_dynamics.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

import hfmc

from conftest import example_robot

ALLEGRO = "allegro_hand_description/urdf/allegro_right_hand.urdf"
#: The Allegro links whose principal moments break the triangle inequality (largest −
#: sum of the others = 1.5e-6 of 7.3e-6 for the first three, 8.4e-6 of 4.4e-5 for link_15.0).
ALLEGRO_WARNED = ["link_3.0", "link_7.0", "link_11.0", "link_15.0"]

# --- hostile documents, each in a child process --------------------------------------------

#: Loads the URDF that `make_xml()` returns on a thread with a 256 KiB stack and prints one
#: JSON line: {"ok": dof} or {"error": class name, "message": text}; then runs `after(robot)`
#: (if given) and prints what it returns.
CHILD = """
import json, sys, threading
import numpy as np
import hfmc

{setup}

result = {{}}
def main():
    try:
        robot = hfmc.Robot.from_urdf_string(make_xml())
    except hfmc.HfmcError as e:
        result["error"] = type(e).__name__
        result["message"] = str(e)[:2000]
        return
    result["ok"] = robot.dof
    result["after"] = after(robot)

threading.stack_size(256 * 1024)
t = threading.Thread(target=main)
t.start()
t.join()
print(json.dumps(result))
"""

NO_AFTER = "def after(robot):\n    return None\n"


def run_child(setup: str, timeout: float = 600.0) -> dict:
    """Runs CHILD with `setup` (defining make_xml and after) in a fresh interpreter; the
    child must exit 0 (a crash is a negative status: the signal) and print its JSON line."""
    code = CHILD.format(setup=textwrap.dedent(setup))
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout
    )
    assert proc.returncode == 0, (
        f"the child process died with status {proc.returncode} "
        f"(negative: killed by signal {-proc.returncode}); stderr:\n{proc.stderr[-3000:]}"
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def nested_setup(n: int) -> str:
    return f"""
def make_xml():
    n = {n}
    return '<robot name="x"><link name="l"/>' + "<a>" * n + "</a>" * n + "</robot>"
{NO_AFTER}"""


def test_child_process_reports_a_crash() -> None:
    # the harness itself: a child that dies by a signal fails the assertion, naming it
    with pytest.raises(AssertionError, match="killed by signal"):
        run_child("import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)\n" + NO_AFTER
                  + "def make_xml():\n    return ''\n")


@pytest.mark.parametrize("n", [100_000, 1_000_000])
def test_deep_nesting_is_a_model_error(n: int) -> None:
    out = run_child(nested_setup(n))
    assert out["error"] == "ModelError", out
    assert f"nesting depth is {n + 1}, the limit is 64" in out["message"], out


def test_markup_hidden_in_a_doctype_does_not_crash() -> None:
    """10⁵ nested elements inside an (unused) entity of the internal DTD subset: text to the
    strict parser, elements to urdf-rs's own (it ends a DOCTYPE at the first '>'). A limit
    checked on the strict parser's view alone let this through to urdf-rs's recursion
    (SIGSEGV before); urdf-rs now reads a copy of the checked tree."""
    setup = f"""
def make_xml():
    hidden = "<a>" * 100_000 + "</a>" * 100_000
    return (f'<!DOCTYPE robot [<!ENTITY hidden "{{hidden}}">]>'
            '<robot name="p"><link name="base"/><link name="arm"><inertial><mass value="2"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>'
            '</link><joint name="j" type="continuous"><parent link="base"/>'
            '<child link="arm"/><axis xyz="0 1 0"/></joint></robot>')
{NO_AFTER}"""
    assert run_child(setup) == {"ok": 1, "after": None}


def test_50mb_attribute_is_a_model_error() -> None:
    setup = f"""
def make_xml():
    return ('<robot name="p"><link name="base"/><gazebo reference="' + "x" * 50_000_000
            + '"/></robot>')
{NO_AFTER}"""
    out = run_child(setup)
    assert out["error"] == "ModelError", out
    assert "document size in bytes" in out["message"] and "the limit is 33554432" in out["message"]


CHAIN = 100_000
DX = 1e-3
MASS = 0.01
I0 = 1e-6

CHAIN_SETUP = f"""
CHAIN, DX, MASS, I0 = {CHAIN}, {DX}, {MASS}, {I0}
def make_xml(kind=KIND):
    parts = ['<robot name="chain"><link name="base"/>']
    for k in range(CHAIN + 1):
        parts.append(f'<link name="l{{k}}"><inertial><mass value="{{MASS}}"/><inertia ixx="{{I0}}" '
                     f'ixy="0" ixz="0" iyy="{{I0}}" iyz="0" izz="{{I0}}"/></inertial></link>')
    parts.append('<joint name="j0" type="revolute"><parent link="base"/><child link="l0"/>'
                 '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')
    axis = "" if kind == "fixed" else '<axis xyz="0 1 0"/>'
    for k in range(1, CHAIN + 1):
        parts.append(f'<joint name="j{{k}}" type="{{kind}}"><origin xyz="{{DX}} 0 0"/>'
                     f'<parent link="l{{k - 1}}"/><child link="l{{k}}"/>{{axis}}</joint>')
    parts.append("</robot>")
    return "".join(parts)

def after(robot):
    q, v, a, tau = [0.3], [0.7], [0.2], [1.5]
    tip = f"l{{CHAIN}}"
    return {{
        "frames": len(robot.frame_names),
        "mass_matrix": robot.mass_matrix(q).tolist(),
        "gravity": robot.gravity(q).tolist(),
        "rnea": robot.rnea(q, v, a).tolist(),
        "nonlinear_effects": robot.nonlinear_effects(q, v).tolist(),
        "coriolis_matrix": robot.coriolis_matrix(q, v).tolist(),
        "forward_dynamics": robot.forward_dynamics(q, v, tau).tolist(),
        "frame_pose": robot.frame_pose(q, tip).tolist(),
        "frame_jacobian": robot.frame_jacobian(q, tip).tolist(),
        "frame_jdot_qdot": robot.frame_jdot_qdot(q, v, tip).tolist(),
        "frame_velocity": robot.frame_velocity(q, v, tip).tolist(),
    }}
"""


def test_fixed_chain_of_1e5_links_loads_and_every_algorithm_runs() -> None:
    """10⁵ links fixed in a chain on one revolute joint about y: balls of mass m, inertia I₀
    at x_k = k·dx. Closed form: M = m dx² Σk² + (n + 1) I₀, N(q) = −m g dx Σk cos q, the tip
    at (n dx cos q, 0, −n dx sin q)."""
    out = run_child("KIND = 'fixed'\n" + CHAIN_SETUP)
    assert out.get("ok") == 1, out
    r = out["after"]
    assert r["frames"] == CHAIN + 2
    n, g, q, v = float(CHAIN), 9.81, 0.3, 0.7
    m_exact = MASS * DX**2 * n * (n + 1) * (2 * n + 1) / 6 + (n + 1) * I0
    n_exact = -MASS * g * DX * n * (n + 1) / 2 * np.cos(q)
    reach = n * DX
    # 10⁵ placements composed one after another: round-off grows like n·ε ≈ 2e-11
    rtol = 1e-9
    assert r["mass_matrix"][0][0] == pytest.approx(m_exact, rel=rtol)
    assert r["gravity"][0] == pytest.approx(n_exact, rel=rtol)
    assert r["rnea"][0] == pytest.approx(m_exact * 0.2 + n_exact, rel=rtol)
    assert r["nonlinear_effects"][0] == pytest.approx(n_exact, rel=rtol)
    assert abs(r["coriolis_matrix"][0][0]) <= rtol * m_exact  # one coordinate: M constant
    assert r["forward_dynamics"][0] == pytest.approx((1.5 - n_exact) / m_exact, rel=rtol)
    pose = np.array(r["frame_pose"])
    assert np.allclose(pose[:3, 3], [reach * np.cos(q), 0, -reach * np.sin(q)], rtol=0,
                       atol=rtol * reach)
    # in the tip's frame: v = ω × r = (0, 0, −ω n dx), ω = (0, 0.7, 0); J = twist / q̇
    assert np.allclose(r["frame_velocity"], [0, 0, -v * reach, 0, v, 0], rtol=0,
                       atol=rtol * reach)
    assert np.allclose(np.array(r["frame_jacobian"])[:, 0], [0, 0, -reach, 0, 1, 0], rtol=0,
                       atol=rtol * reach)
    # one joint: the tip's twist in its own frame does not depend on q, so J̇ q̇ = 0
    assert np.allclose(r["frame_jdot_qdot"], 0, rtol=0, atol=rtol * reach)


def test_moving_chain_of_1e5_links_is_a_model_error_naming_the_dof_limit() -> None:
    out = run_child("KIND = 'continuous'\n" + CHAIN_SETUP)
    assert out["error"] == "ModelError", out
    assert f"degrees of freedom is {CHAIN + 1}, the limit is 1000" in out["message"], out


# --- inertias ------------------------------------------------------------------------------

GOOD = 'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"'
TRIANGLE = 'ixx="1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"'  # PD, 1 > 0.1 + 0.1
NOT_PSD = 'ixx="0.1" ixy="0" ixz="0" iyy="-0.1" iyz="0" izz="0.1"'


def arm(a: str, tip: str) -> str:
    """base → (continuous j1) → a → (fixed f) → tip."""
    return f"""<robot name="r"><link name="base"/>
      <link name="a"><inertial><mass value="1"/><inertia {a}/></inertial></link>
      <link name="tip"><inertial><origin xyz="0.2 0 0"/><mass value="0.5"/><inertia {tip}/>
      </inertial></link>
      <joint name="j1" type="continuous"><parent link="base"/><child link="a"/>
        <axis xyz="0 0 1"/></joint>
      <joint name="f" type="fixed"><origin xyz="0.3 0 0"/><parent link="a"/>
        <child link="tip"/></joint></robot>"""


def test_model_warning_is_a_user_warning_exported_from_hfmc() -> None:
    assert issubclass(hfmc.ModelWarning, UserWarning)
    assert "ModelWarning" in hfmc.__all__
    assert hfmc.ModelWarning is hfmc._hfmc.ModelWarning


@pytest.mark.parametrize("a, tip, link", [(TRIANGLE, GOOD, "a"), (GOOD, TRIANGLE, "tip")])
def test_triangle_inequality_warns_by_default(a: str, tip: str, link: str) -> None:
    with pytest.warns(hfmc.ModelWarning, match=f"^link '{link}': .*triangle inequality") as rec:
        robot = hfmc.Robot.from_urdf_string(arm(a, tip))
    assert len([w for w in rec if issubclass(w.category, hfmc.ModelWarning)]) == 1
    assert rec[0].filename == __file__  # points at the caller's line
    assert len(robot.model_warnings) == 1
    assert robot.model_warnings[0] == str(rec[0].message)
    # same warnings with inertia="warn" spelled out
    with pytest.warns(hfmc.ModelWarning):
        assert hfmc.Robot.from_urdf_string(arm(a, tip), inertia="warn").model_warnings == \
            robot.model_warnings


def test_triangle_inequality_keeps_the_values() -> None:
    """The inertia is used as written: about the joint axis z, a's own izz counts."""
    with pytest.warns(hfmc.ModelWarning):
        warned = hfmc.Robot.from_urdf_string(arm(TRIANGLE, GOOD))
    clean = hfmc.Robot.from_urdf_string(arm(GOOD, GOOD))
    # izz: 0.1 (TRIANGLE) vs 0.01 (GOOD), everything else equal
    diff = warned.mass_matrix([0.0])[0, 0] - clean.mass_matrix([0.0])[0, 0]
    assert diff == pytest.approx(0.09, rel=1e-12)


@pytest.mark.parametrize("a, tip, link", [(TRIANGLE, GOOD, "a"), (GOOD, TRIANGLE, "tip")])
def test_triangle_inequality_refused_when_strict(a: str, tip: str, link: str) -> None:
    with pytest.raises(hfmc.ModelError, match=f"link '{link}'.*triangle inequality"):
        hfmc.Robot.from_urdf_string(arm(a, tip), inertia="strict")


@pytest.mark.parametrize("inertia", ["warn", "strict"])
@pytest.mark.parametrize("a, tip, link", [(NOT_PSD, GOOD, "a"), (GOOD, NOT_PSD, "tip")])
def test_not_positive_semidefinite_refused_in_both_modes(a, tip, link, inertia) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no warning on the way
        with pytest.raises(hfmc.ModelError, match=f"link '{link}'.*not positive semidefinite"):
            hfmc.Robot.from_urdf_string(arm(a, tip), inertia=inertia)


def test_clean_model_has_no_warnings() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert hfmc.Robot.from_urdf_string(arm(GOOD, GOOD)).model_warnings == []
    assert hfmc.Robot.paper_arm().model_warnings == []


def test_warnings_as_errors_raise_the_model_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", hfmc.ModelWarning)
        with pytest.raises(hfmc.ModelWarning, match="link 'a'"):
            hfmc.Robot.from_urdf_string(arm(TRIANGLE, GOOD))


@pytest.mark.parametrize("bad", ["Warn", "", "error", "ignore"])
def test_bad_inertia_option(bad: str) -> None:
    with pytest.raises(hfmc.InputError, match="inertia"):
        hfmc.Robot.from_urdf_string(arm(GOOD, GOOD), inertia=bad)


# --- example-robot-data's Allegro hand -------------------------------------------------------


def test_allegro_hand_loads_with_warnings_naming_each_link() -> None:
    path = example_robot(ALLEGRO)
    with pytest.warns(hfmc.ModelWarning) as rec:
        robot = hfmc.Robot.from_urdf(path)
    assert robot.dof == 16
    named = [w.split("'")[1] for w in robot.model_warnings]
    assert named == ALLEGRO_WARNED
    assert [str(w.message) for w in rec if issubclass(w.category, hfmc.ModelWarning)] == \
        robot.model_warnings
    assert all("triangle inequality" in w for w in robot.model_warnings)


def test_allegro_hand_strict_is_refused_naming_link_3_0() -> None:
    path = example_robot(ALLEGRO)
    with pytest.raises(hfmc.ModelError, match=r"link 'link_3\.0'.*triangle inequality"):
        hfmc.Robot.from_urdf(path, inertia="strict")


def _allegro():
    import pinocchio as pin

    path = example_robot(ALLEGRO)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hfmc.ModelWarning)  # asserted above
        robot = hfmc.Robot.from_urdf(path)
    return robot, pin.buildModelFromUrdf(str(path))


ALLEGRO_FRAMES = ("link_3.0_tip", "link_7.0_tip", "link_15.0_tip", "link_13.0", "palm_link")


@pytest.fixture(scope="module")
def dynamics():
    """test_dynamics.py's comparison, with the Allegro hand registered as one more case."""
    pytest.importorskip("pinocchio", reason="Pinocchio (PyPI package 'pin') is not installed")
    import test_dynamics as td

    td.CASES.setdefault("allegro_right_hand", td.Case(_allegro, ALLEGRO_FRAMES))
    return td


QUANTITIES = ["rnea", "mass_matrix", "coriolis_matrix", "gravity", "nonlinear_effects",
              "forward_dynamics", "frame_pose", "frame_jacobian", "frame_jdot_qdot"]


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_allegro_hand_dynamics_agree_with_pinocchio(dynamics, quantity: str,
                                                     record_property) -> None:
    assert QUANTITIES == dynamics.QUANTITIES
    err = dynamics.compare("allegro_right_hand", quantity)
    record_property("max_rel_err", err)
    # same tolerance and reason as test_dynamics.py: float64 round-off of the same recursions
    assert err <= dynamics.TOL, f"{quantity}: max relative error {err:.3e} > {dynamics.TOL:.0e}"


def test_allegro_hand_same_joints_and_frames_as_pinocchio(dynamics) -> None:
    p = dynamics.pair("allegro_right_hand")
    pin = dynamics.pin
    assert p.robot.dof == p.model.nv == 16
    assert set(p.robot.frame_names) == {f.name for f in p.model.frames if f.type == pin.BODY}


def test_allegro_hand_dynamics_agree_relative_to_their_own_scale(dynamics) -> None:
    """test_dynamics.py's error measure divides by max(max |pin|, 1.0); the hand's M is
    ~1e-3 kg m² and its torques ~0.04 N m, so there 1e-10 would bound the absolute error
    only. Here the same 1e-10 is relative to each result's own largest entry (float64
    round-off of the same recursions; measured ≤ 1.5e-15)."""
    p = dynamics.pair("allegro_right_hand")
    pin = dynamics.pin
    r, m, d = p.robot, p.model, p.data
    worst = {}
    for q, v, a, tau in p.states():
        qp, vp = p.q_pin(q), p.v_pin(v)
        upper = np.triu(pin.crba(m, d, qp))
        results = {
            "mass_matrix": (r.mass_matrix(q), p.mat(upper + np.triu(upper, 1).T)),
            "coriolis_matrix": (r.coriolis_matrix(q, v),
                                p.mat(pin.computeCoriolisMatrix(m, d, qp, vp))),
            "rnea": (r.rnea(q, v, a), p.vec(pin.rnea(m, d, qp, vp, p.v_pin(a)))),
            "gravity": (r.gravity(q), p.vec(pin.computeGeneralizedGravity(m, d, qp))),
            "forward_dynamics": (r.forward_dynamics(q, v, tau),
                                 p.vec(pin.aba(m, d, qp, vp, p.v_pin(tau)))),
        }
        for name, (ours, ref) in results.items():
            err = float(np.max(np.abs(ours - ref)) / np.max(np.abs(ref)))
            worst[name] = max(worst.get(name, 0.0), err)
    assert max(worst.values()) <= dynamics.TOL, worst
