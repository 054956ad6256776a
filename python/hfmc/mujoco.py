"""MuJoCo as an external plant: an MJCF of a robot and its task's surface, and a control
loop that runs a task's controller against ``mujoco.mj_step``.

Needs the optional dependency ``mujoco`` (``pip install mujoco``); :func:`to_mjcf` only
writes text and works without it. See ``docs/mujoco.md``.

- :func:`to_mjcf` ``(robot, task=None, ...)`` returns the MJCF text: every joint of the
  robot (hinge or slide, same axis, placement and order as hfmc's), every body's inertia as
  ``fullinertia`` about its centre of mass, bodies without mass merged into their only
  child (a MuJoCo body carries several joints, and MuJoCo refuses moving bodies without
  mass), one motor per joint (``ctrl`` = joint torque), and for a task the contact: the
  surface as a static geom and the tool as small spheres where the contact model of the
  constraint touches it (the inner rim of a disc, the tool point).
- :func:`load` compiles it: a :class:`MujocoModel` with ``model``, ``data`` and the index
  maps between hfmc's coordinates and MuJoCo's.
- :func:`simulate` ``(task, ...)`` steps MuJoCo with the task's controller and joint
  reference under a zero-order hold at ``control_rate`` and returns a :class:`MujocoResult`
  (``t``, ``q``, ``qd``, ``q_ref``, ``tau``, the contact ``force``/``torque`` MuJoCo
  reports in the tool frame, ``normal_force``, ``gap``, ``contacts``, ``events``).
"""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple
from xml.sax.saxutils import quoteattr

import numpy as np
import numpy.typing as npt

from ._errors import InputError, ModelError, SolverError

__all__ = [
    "DEFAULT_CONTACT",
    "RECOMMENDED_CONTACT",
    "MujocoModel",
    "MujocoResult",
    "load",
    "simulate",
    "to_mjcf",
]

#: MuJoCo's own defaults (``solref``, ``solimp``; frictionless point contacts): with them
#: the paper's rigid-contact controller loses contact (``docs/mujoco.md``).
DEFAULT_CONTACT: Dict[str, Any] = {
    "solref": (0.02, 1.0),
    "solimp": (0.9, 0.95, 0.001, 0.5, 2.0),
    "condim": 1,
    "friction": (0.0, 0.005, 0.0001),
    "margin": 0.0,
}

#: The contact parameters ``docs/mujoco.md`` recommends for a rigid-contact controller
#: (measured there and in ``python/tests/test_mujoco.py``).
RECOMMENDED_CONTACT: Dict[str, Any] = {
    # a stiff reference (time constant 2 ms, critically damped) with a LOW impedance
    # d = 0.05: MuJoCo then keeps 95 % of the unconstrained normal acceleration (the
    # controller's push into the surface), which outweighs the curvature term J̇q̇ its
    # contact model leaves out; needs timestep ≤ 1e-4 s (docs/mujoco.md)
    "solref": (0.002, 1.0),
    "solimp": (0.05, 0.05, 0.001, 0.5, 2.0),
    "condim": 1,
    "friction": (0.0, 0.005, 0.0001),
    "margin": 0.0,
}

#: Radius of the small spheres that stand for the tool's contact points [m].
TOOL_SPHERE_RADIUS = 1e-3


def _mujoco() -> Any:
    try:
        mujoco = importlib.import_module("mujoco")
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "hfmc.mujoco needs the optional dependency 'mujoco' (MuJoCo's Python bindings): "
            "pip install mujoco"
        ) from e
    return mujoco


def _f(x: float) -> str:
    """A float written so that it reads back bit for bit."""
    return repr(float(x))


def _vec(v: npt.ArrayLike) -> str:
    return " ".join(_f(x) for x in np.asarray(v, dtype=float).ravel())


def _quat(r: npt.NDArray[np.float64]) -> Tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix (Shepperd's method, stable for every rotation)."""
    t = np.trace(r)
    if t > max(r[0, 0], r[1, 1], r[2, 2]):
        s = math.sqrt(1.0 + t) * 2.0
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] >= r[1, 1] and r[0, 0] >= r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2.0
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] >= r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2.0
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2.0
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    return (w, x, y, z)


def _pose_attrs(x: npt.NDArray[np.float64]) -> str:
    return f'pos="{_vec(x[:3, 3])}" quat="{_vec(_quat(x[:3, :3]))}"'


def _inv(x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    out = np.eye(4)
    out[:3, :3] = x[:3, :3].T
    out[:3, 3] = -x[:3, :3].T @ x[:3, 3]
    return out


def _massless(j: Mapping[str, Any]) -> bool:
    return bool(j["mass"] == 0.0 and not np.any(j["inertia"]))


def _bodies(robot: Any, min_mass: Optional[float]) -> Tuple[List[List[int]], List[Optional[int]]]:
    """Groups hfmc's bodies into MuJoCo bodies: a chain `[i1, ..., ik]` whose first k − 1
    members are massless and each has exactly one child. Returns the groups (parents before
    children) and the parent group of each."""
    joints = robot.joints
    n = len(joints)
    children: List[List[int]] = [[] for _ in range(n)]
    for i, j in enumerate(joints):
        if j["parent"] is not None:
            children[j["parent"]].append(i)
    group_of = [-1] * n
    groups: List[List[int]] = []
    parents: List[Optional[int]] = []
    for i, j in enumerate(joints):
        if group_of[i] >= 0:
            continue
        chain = [i]
        while _massless(joints[chain[-1]]) and len(children[chain[-1]]) == 1:
            chain.append(children[chain[-1]][0])
        last = joints[chain[-1]]
        if _massless(last) and min_mass is None:
            raise ModelError(
                f"body '{last['body']}' (joint '{last['name']}') moves without mass and has "
                f"{len(children[chain[-1]])} child bodies, so it cannot be merged into one: "
                "MuJoCo refuses moving bodies without mass; pass min_mass= to give it one"
            )
        for k in chain:
            group_of[k] = len(groups)
        p = j["parent"]
        parents.append(None if p is None else group_of[p])
        groups.append(chain)
    return groups, parents


#: MuJoCo's ``mjMINVAL``: the least mass and principal moment of a moving body it accepts.
MJ_MINVAL = 1e-15


def _check_for_mujoco(joint: Mapping[str, Any], mass: float, inertia: npt.NDArray[np.float64]) -> None:
    """What MuJoCo's compiler refuses in a moving body's inertia, as a ModelError naming it
    (hfmc accepts these: its algorithms need only M(q) > 0)."""
    where = f"body '{joint['body']}' (joint '{joint['name']}')"
    if mass < MJ_MINVAL:
        raise ModelError(
            f"{where} has rotational inertia but mass {mass} kg: MuJoCo refuses moving bodies "
            "with less mass than 1e-15 kg"
        )
    moments = np.sort(np.linalg.eigvalsh(inertia))
    if moments[0] < MJ_MINVAL:
        raise ModelError(
            f"{where} has principal moments {moments.tolist()} kg·m²: MuJoCo needs them all "
            "positive (a point mass or a thin rod has a zero one)"
        )
    # MuJoCo's own test, with a relative slack for the round-off of rotated inertias
    if moments[2] > moments[0] + moments[1] + 1e-12 * moments[2]:
        raise ModelError(
            f"{where} has principal moments {moments.tolist()} kg·m² that break the triangle "
            "inequality (hfmc loads it with a warning): MuJoCo refuses it, and its "
            "balanceinertia option would change the dynamics"
        )


def _contact_attrs(contact: Mapping[str, Any]) -> str:
    unknown = set(contact) - set(DEFAULT_CONTACT)
    if unknown:
        raise InputError(
            f"contact has unknown keys {sorted(unknown)}; expected some of {sorted(DEFAULT_CONTACT)}"
        )
    c = {**DEFAULT_CONTACT, **contact}
    friction = list(c["friction"])
    if len(friction) == 3:  # a pair takes 5 coefficients: tangent, tangent, torsion, roll, roll
        friction = [friction[0], friction[0], friction[1], friction[2], friction[2]]
    condim = int(c["condim"])
    if condim not in (1, 3, 4, 6):
        raise InputError(f"contact condim is {condim}, expected 1, 3, 4 or 6")
    return (
        f'condim="{condim}" solref="{_vec(c["solref"])}" solimp="{_vec(c["solimp"])}" '
        f'friction="{_vec(friction)}" margin="{_f(c["margin"])}"'
    )


def _params(constraint: Any) -> Dict[str, Any]:
    import json

    out: Dict[str, Any] = {}
    for k, v in constraint.parameters.items():
        try:
            out[k] = json.loads(v)
        except ValueError:
            out[k] = v  # a word: the kind of surface
    return out


def _surface(constraint: Any, plane_size: float, cylinder_length: float) -> Tuple[str, List[npt.NDArray[np.float64]]]:
    """The surface geom and the tool's contact points (centres of the tool spheres, tool frame)."""
    name = constraint.name
    p = _params(constraint)
    s = TOOL_SPHERE_RADIUS
    attrs = 'name="surface" contype="0" conaffinity="0" rgba="0.6 0.6 0.7 0.5"'
    if name == "disc_on_sphere" or (name == "point_on_surface" and p.get("surface") == "sphere"):
        c, r = np.array(p["center"], float), float(p["radius"])
        geom = f'<geom {attrs} type="sphere" size="{_f(r)}" pos="{_vec(c)}"/>'
        if name == "disc_on_sphere":
            rho = float(p["rim_radius"])
            return geom, _rim(rho, r)
        return geom, [np.array([0.0, 0.0, s])]
    if name == "disc_on_plane":
        point, normal = np.array(p["point"], float), np.array(p["normal"], float)
        x = _frame_with_z(normal, point)
        geom = f'<geom {attrs} type="plane" size="{_f(plane_size)} {_f(plane_size)} 0.01" {_pose_attrs(x)}/>'
        return geom, _rim(float(p["rim_radius"]), None)
    if name == "point_on_surface" and p.get("surface") == "cylinder":
        point, axis, r = np.array(p["point"], float), np.array(p["axis"], float), float(p["radius"])
        x = _frame_with_z(axis, point)
        geom = (
            f'<geom {attrs} type="cylinder" size="{_f(r)} {_f(cylinder_length / 2)}" {_pose_attrs(x)}/>'
        )
        return geom, [np.array([0.0, 0.0, s])]
    raise InputError(
        f"hfmc.mujoco has no MuJoCo geometry for the constraint '{name}' ({constraint.parameters}): "
        "it exports disc_on_sphere, disc_on_plane and point_on_surface spheres and cylinders"
    )


RIM_POINTS = 8


def _rim(rho: float, sphere_radius: Optional[float]) -> List[npt.NDArray[np.float64]]:
    """Centres of the tool spheres on a disc's rim of radius `rho`, in the tool frame (z the
    outward normal, origin the contact point): on a sphere of radius r they touch it when
    the tool frame is on the constraint manifold, each pushing along the sphere's normal
    through its centre, the wrench cone of ``DiscOnSphere``."""
    s = TOOL_SPHERE_RADIUS
    out = []
    for k in range(RIM_POINTS):
        th = 2 * math.pi * k / RIM_POINTS
        if sphere_radius is None:
            out.append(np.array([rho * math.cos(th), rho * math.sin(th), s]))
        else:
            r = sphere_radius
            centre = np.array([0.0, 0.0, -r])
            rim = np.array([rho * math.cos(th), rho * math.sin(th), math.sqrt(r * r - rho * rho) - r])
            d = rim - centre
            out.append(centre + (r + s) * d / np.linalg.norm(d))
    return out


def _frame_with_z(z: npt.NDArray[np.float64], origin: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - z * (helper @ z)
    x /= np.linalg.norm(x)
    out = np.eye(4)
    out[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    out[:3, 3] = origin
    return out


def to_mjcf(
    robot: Any,
    task: Any = None,
    *,
    constraint: Any = None,
    frame: Optional[str] = None,
    timestep: float = 1e-4,
    integrator: str = "RK4",
    cone: str = "pyramidal",
    contact: Optional[Mapping[str, Any]] = None,
    min_mass: Optional[float] = None,
    joint_friction: bool = False,
    torque_limits: bool = False,
    plane_size: float = 2.0,
    cylinder_length: float = 2.0,
) -> str:
    """The MJCF text of `robot` (an :class:`hfmc.Robot`) and, with a `task`, of its contact.

    - Each hfmc joint becomes a MuJoCo joint of the same name (``hinge`` for revolute and
      continuous joints, ``slide`` for prismatic ones; limits as ``range`` on revolute and
      prismatic joints) and a motor of the same name with gear 1 (``ctrl`` is the joint
      torque or force, unlimited).
    - Each body's inertia (``Robot.joints``: mass, centre of mass, 3×3 about it; fixed
      links and a ``with_tool`` tool merged in) is written as ``<inertial fullinertia>``.
    - A body without mass (and without rotational inertia) with exactly one child body is
      merged into it: one MuJoCo body carries both joints (MuJoCo applies a body's joints in
      order, each about its axis through its anchor, both in the body frame), which is the
      same kinematics exactly, so M(q) and the bias forces are those of hfmc. The paper
      arm's massless links 4 and 5 become one body with the disc and joints 4, 5, 6. A
      massless body that cannot be merged (a leaf, or several children) raises
      :class:`hfmc.ModelError`, unless ``min_mass`` [kg] is given: it then gets that mass
      and ``min_mass · 1e-2`` kg·m² about each axis (a documented model error).
    - Frames (URDF links) become sites on their bodies; frames on a merged massless body
      are left out (they would move with the joints below them).
    - With a `task` (an :class:`hfmc.Task`; its constraint and tool frame are read from
      ``task.controller().sys``, which runs the task's IK), or with a `constraint` and the
      tool `frame` (default "ee") without a task, the constraint's surface is a static geom
      (``disc_on_sphere`` and ``point_on_surface`` spheres: a sphere; ``disc_on_plane``: a
      plane of half-size ``plane_size``; ``point_on_surface`` cylinders: a cylinder of length
      ``cylinder_length``) and the tool frame carries spheres of radius
      :data:`TOOL_SPHERE_RADIUS`: :data:`RIM_POINTS` on a disc's rim (on a sphere: the inner
      rim, which the spec's contact model touches), one at a tool point. Only explicit
      ``<pair>`` contacts tool sphere ↔ surface exist (every geom has contype = conaffinity
      = 0), with the settings `contact` (keys of :data:`DEFAULT_CONTACT`: ``solref``,
      ``solimp``, ``condim``, ``friction``, ``margin``; MuJoCo's defaults when None).
    - `joint_friction`: write the URDF ``<dynamics>`` coefficients as MuJoCo's joint
      ``damping`` and ``frictionloss`` (off by default: hfmc's model has no joint friction,
      as ``hfmc.Plant(joint_friction=False)``); `torque_limits`: limit each motor to
      ± the URDF effort limit (``ctrlrange``; joints without one stay unlimited).
    - ``<option>``: the robot's gravity, `timestep` [s], `integrator` ("Euler" | "RK4" |
      "implicit" | "implicitfast"), `cone` ("pyramidal" | "elliptic").
    """
    if timestep <= 0 or not math.isfinite(timestep):
        raise InputError(f"timestep is {timestep}, expected a positive finite number of seconds")
    if integrator not in ("Euler", "RK4", "implicit", "implicitfast"):
        raise InputError(f"integrator is '{integrator}', expected Euler, RK4, implicit or implicitfast")
    if cone not in ("pyramidal", "elliptic"):
        raise InputError(f"cone is '{cone}', expected 'pyramidal' or 'elliptic'")
    if min_mass is not None and not (min_mass > 0 and math.isfinite(min_mass)):
        raise InputError(f"min_mass is {min_mass}, expected a positive finite mass in kg")
    joints = robot.joints
    frames = robot.frames
    groups, group_parent = _bodies(robot, min_mass)
    tool_frame = None
    surface_geom = ""
    points: List[npt.NDArray[np.float64]] = []
    if task is not None and constraint is not None:
        raise InputError("give a task or a constraint (with its frame), not both")
    if task is not None:
        sys = task.controller().sys
        constraint, tool_frame = sys.constraint, sys.frame
    elif constraint is not None:
        tool_frame = frame or "ee"
        if tool_frame not in robot.frame_names:
            raise InputError(f"frame '{tool_frame}' is no frame of the robot {robot.frame_names}")
    if constraint is not None:
        surface_geom, points = _surface(constraint, plane_size, cylinder_length)
    contact_attrs = _contact_attrs(contact or {})

    # the frames per group (bodies merged away keep no frames), tool frame included
    frames_of: Dict[int, List[Tuple[str, npt.NDArray[np.float64]]]] = {}
    base_frames: List[Tuple[str, npt.NDArray[np.float64]]] = []
    last_of = {g[-1]: gi for gi, g in enumerate(groups)}
    tool_site: Optional[Tuple[Optional[int], npt.NDArray[np.float64]]] = None
    for f in frames:
        if f["body"] is None:
            base_frames.append((f["name"], f["placement"]))
            if f["name"] == tool_frame:
                tool_site = (None, f["placement"])
        elif f["body"] in last_of:
            frames_of.setdefault(last_of[f["body"]], []).append((f["name"], f["placement"]))
            if f["name"] == tool_frame:
                tool_site = (last_of[f["body"]], f["placement"])
        elif f["name"] == tool_frame:
            raise ModelError(
                f"the tool frame '{tool_frame}' is on the massless body '{joints[f['body']]['body']}', "
                "which the exporter merges into its child; mount the tool on a body with mass"
            )

    children: Dict[Optional[int], List[int]] = {}
    for gi, p in enumerate(group_parent):
        children.setdefault(p, []).append(gi)

    def site(name: str, x: npt.NDArray[np.float64], indent: str) -> str:
        return f'{indent}<site name={quoteattr(name)} {_pose_attrs(x)} size="0.005"/>\n'

    def tool_geoms(x: npt.NDArray[np.float64], indent: str) -> str:
        out = ""
        for k, c in enumerate(points):
            p = x[:3, :3] @ c + x[:3, 3]
            out += (
                f'{indent}<geom name="tool_contact_{k}" type="sphere" size="{_f(TOOL_SPHERE_RADIUS)}" '
                f'pos="{_vec(p)}" contype="0" conaffinity="0" rgba="0.9 0.4 0.1 1"/>\n'
            )
        return out

    def body(gi: int, indent: str) -> str:
        chain = groups[gi]
        # q = 0 frame of the chain's last body, in the parent group's body frame
        x = np.eye(4)
        for k in chain:
            x = x @ joints[k]["placement"]
        last = joints[chain[-1]]
        out = f"{indent}<body name={quoteattr(last['body'])} {_pose_attrs(x)}>\n"
        inner = indent + "  "
        mass = float(last["mass"])
        inertia = np.asarray(last["inertia"], float)
        com = last["com"]
        if _massless(last):
            assert min_mass is not None  # _bodies refused it otherwise
            mass, inertia, com = min_mass, np.eye(3) * min_mass * 1e-2, np.zeros(3)
        _check_for_mujoco(last, mass, inertia)
        full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
        out += f'{inner}<inertial pos="{_vec(com)}" mass="{_f(mass)}" fullinertia="{_vec(full)}"/>\n'
        # joint j's anchor and axis in the chain's last frame: Q_j⁻¹ with Q_j = P_{j+1}⋯P_k
        q_after = np.eye(4)
        specs = []
        for k in reversed(chain):
            inv = _inv(q_after)
            specs.append((k, inv[:3, 3], inv[:3, :3] @ joints[k]["axis"]))
            q_after = joints[k]["placement"] @ q_after
        for k, anchor, axis in reversed(specs):
            j = joints[k]
            kind = "slide" if j["type"] == "prismatic" else "hinge"
            limits = ""
            if j["type"] != "continuous" and j["limits"] is not None:
                lo, hi = j["limits"]["lower"], j["limits"]["upper"]
                if math.isfinite(lo) and math.isfinite(hi) and lo < hi:
                    limits = f' limited="true" range="{_f(lo)} {_f(hi)}"'
            friction = ""
            if joint_friction and (j["damping"] > 0 or j["friction"] > 0):
                friction = f' damping="{_f(j["damping"])}" frictionloss="{_f(j["friction"])}"'
            out += (
                f'{inner}<joint name={quoteattr(j["name"])} type="{kind}" pos="{_vec(anchor)}" '
                f'axis="{_vec(axis)}"{limits}{friction}/>\n'
            )
        for name, fx in frames_of.get(gi, []):
            out += site(name, fx, inner)
        if tool_site is not None and tool_site[0] == gi:
            out += tool_geoms(tool_site[1], inner)
        for c in children.get(gi, []):
            out += body(c, inner)
        out += f"{indent}</body>\n"
        return out

    g = robot.gravity_vector
    xml = f'<mujoco model={quoteattr(robot.name)}>\n'
    xml += '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>\n'
    xml += (
        f'  <option gravity="{_vec(g)}" timestep="{_f(timestep)}" integrator="{integrator}" '
        f'cone="{cone}"/>\n'
    )
    xml += "  <worldbody>\n"
    if surface_geom:
        xml += f"    {surface_geom}\n"
    for name, fx in base_frames:
        xml += site(name, fx, "    ")
    if tool_site is not None and tool_site[0] is None:
        xml += tool_geoms(tool_site[1], "    ")
    for gi in children.get(None, []):
        xml += body(gi, "    ")
    xml += "  </worldbody>\n"
    xml += "  <actuator>\n"
    for j in joints:
        limit = ""
        effort = j["limits"]["effort"] if j["limits"] is not None else math.inf
        if torque_limits and 0 < effort < math.inf:
            limit = f' ctrllimited="true" ctrlrange="{_f(-effort)} {_f(effort)}"'
        xml += f'    <motor name={quoteattr(j["name"])} joint={quoteattr(j["name"])} gear="1"{limit}/>\n'
    xml += "  </actuator>\n"
    if points:
        xml += "  <contact>\n"
        for k in range(len(points)):
            xml += f'    <pair geom1="surface" geom2="tool_contact_{k}" {contact_attrs}/>\n'
        xml += "  </contact>\n"
    xml += "</mujoco>\n"
    return xml


@dataclass
class MujocoModel:
    """A compiled export: MuJoCo's ``model`` and ``data``, and the index maps.

    ``qpos[qpos_index[i]]`` and ``qvel[dof_index[i]]`` hold hfmc's coordinate ``i``,
    ``ctrl[ctrl_index[i]]`` its torque; ``tool_site`` is the site id of the task's tool frame
    (or None), ``contact_geoms`` the geom ids of the tool spheres, ``surface_geom`` the
    surface's geom id (or None); ``xml`` the MJCF text.
    """

    model: Any
    data: Any
    xml: str
    qpos_index: npt.NDArray[np.int64]
    dof_index: npt.NDArray[np.int64]
    ctrl_index: npt.NDArray[np.int64]
    tool_site: Optional[int] = None
    contact_geoms: List[int] = field(default_factory=list)
    surface_geom: Optional[int] = None

    def set_state(self, q: npt.ArrayLike, qd: npt.ArrayLike) -> None:
        """Writes hfmc's (q, q̇) into ``data.qpos``/``data.qvel``."""
        self.data.qpos[self.qpos_index] = np.asarray(q, float)
        self.data.qvel[self.dof_index] = np.asarray(qd, float)

    def state(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(q, q̇) in hfmc's coordinate order."""
        return self.data.qpos[self.qpos_index].copy(), self.data.qvel[self.dof_index].copy()

    def mass_matrix(self) -> npt.NDArray[np.float64]:
        """MuJoCo's M (``mj_fullM`` of ``data.qM``) in hfmc's coordinate order; call
        ``mujoco.mj_forward`` (or ``mj_fwdPosition``) first."""
        mujoco = _mujoco()
        m = np.zeros((self.model.nv, self.model.nv))
        if hasattr(self.data, "qM"):  # MuJoCo < 4: mj_fullM(m, dst, qM)
            mujoco.mj_fullM(self.model, m, self.data.qM)
        else:  # MuJoCo 4: mj_fullM(m, d, dst)
            mujoco.mj_fullM(self.model, self.data, m)
        return m[np.ix_(self.dof_index, self.dof_index)]

    def bias(self) -> npt.NDArray[np.float64]:
        """MuJoCo's ``qfrc_bias`` (C q̇ + N) in hfmc's coordinate order."""
        return np.array(self.data.qfrc_bias[self.dof_index], dtype=np.float64)


def load(robot: Any, task: Any = None, **options: Any) -> MujocoModel:
    """Compiles :func:`to_mjcf` ``(robot, task, **options)`` with ``mujoco.MjModel.from_xml_string``."""
    mujoco = _mujoco()
    if task is not None:
        if options.get("constraint") is not None:
            raise InputError("give a task or a constraint (with its frame), not both")
        sys = task.controller().sys  # once: it runs the task's IK
        options = {**options, "constraint": sys.constraint, "frame": sys.frame}
    xml = to_mjcf(robot, **options)
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as e:  # how the bindings raise a compiler error
        raise ModelError(f"MuJoCo refuses the exported model: {e}") from e
    data = mujoco.MjData(model)
    names = robot.joint_names
    qpos = np.array([model.joint(n).qposadr[0] for n in names], dtype=np.int64)
    dof = np.array([model.joint(n).dofadr[0] for n in names], dtype=np.int64)
    ctrl = np.array([model.actuator(n).id for n in names], dtype=np.int64)
    out = MujocoModel(model, data, xml, qpos, dof, ctrl)
    if options.get("constraint") is not None:
        frame = options.get("frame") or "ee"
        out.tool_site = model.site(frame).id
        out.surface_geom = model.geom("surface").id
        out.contact_geoms = [
            model.geom(i).id for i in range(model.ngeom) if model.geom(i).name.startswith("tool_contact_")
        ]
    return out


@dataclass
class MujocoResult:
    """A MuJoCo run of a task (:func:`simulate`), sampled at each control instant.

    ``t`` (k,); ``q``, ``qd``, ``q_ref``, ``tau`` (k, n) in hfmc's order (``tau`` is the torque
    held from ``t`` to the next instant); ``force``, ``torque`` (k, 3): the sum of MuJoCo's
    contact forces on the tool (``mj_contactForce``), as a wrench in the tool frame about its
    origin (as ``SimResult.force``/``torque``; z is the normal, the surface pushes along +z);
    ``normal_force`` (k,) = ``force[:, 2]``; ``gap`` (k,): the constraint's normal residual at
    ``q`` (hfmc's Ψ₁, the distance from the surface to first order, as ``SimResult.gap``;
    < 0 is penetration); ``contacts`` (k,): the number of active MuJoCo contacts;
    ``contact_state`` (k,): 1 with at least one, else 0; ``events``: ``{"t", "kind":
    "lift_off" | "touch_down"}``; ``stats``: ``steps``, ``control_steps``, ``wall_s``;
    ``options``: what the model was built with.
    """

    t: npt.NDArray[np.float64]
    q: npt.NDArray[np.float64]
    qd: npt.NDArray[np.float64]
    q_ref: npt.NDArray[np.float64]
    tau: npt.NDArray[np.float64]
    force: npt.NDArray[np.float64]
    torque: npt.NDArray[np.float64]
    normal_force: npt.NDArray[np.float64]
    gap: npt.NDArray[np.float64]
    contacts: npt.NDArray[np.int64]
    contact_state: npt.NDArray[np.int64]
    events: List[Dict[str, Any]]
    stats: Dict[str, Any]
    options: Dict[str, Any]

    def first_lift_off(self) -> Optional[float]:
        """Time of the first lift-off event, or None if contact held."""
        for e in self.events:
            if e["kind"] == "lift_off":
                return float(e["t"])
        return None


def tool_wrench(mj: MujocoModel) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], int]:
    """(force, torque, count): the contact wrench on the tool in the tool frame about its
    origin, from ``data.contact`` as ``mj_forward`` left it."""
    mujoco = _mujoco()
    m, d = mj.model, mj.data
    assert mj.tool_site is not None
    r = d.site_xmat[mj.tool_site].reshape(3, 3)
    o = d.site_xpos[mj.tool_site]
    f6 = np.zeros(6)
    force = np.zeros(3)
    torque = np.zeros(3)
    count = 0
    tool = set(mj.contact_geoms)
    for i in range(d.ncon):
        c = d.contact[i]
        if c.geom1 in tool:
            sign = -1.0  # the force acts on geom1 along −normal (normal points geom1 → geom2)
        elif c.geom2 in tool:
            sign = 1.0
        else:
            continue
        if c.efc_address < 0:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        frame = c.frame.reshape(3, 3)  # rows: normal, tangent 1, tangent 2
        fw = sign * (frame.T @ f6[:3])
        force += fw
        torque += np.cross(c.pos - o, fw)
        count += 1
    return r.T @ force, r.T @ torque, count


def simulate(
    task: Any,
    controller: Any = None,
    *,
    control_rate: float = 1000.0,
    t_end: Optional[float] = None,
    q0: Optional[npt.ArrayLike] = None,
    qd0: Optional[npt.ArrayLike] = None,
    on_sample: Optional[Callable[[float, Dict[str, Any]], None]] = None,
    **options: Any,
) -> MujocoResult:
    """Runs `task` in MuJoCo: the task's controller and joint reference
    (``task.joint_reference()``) sampled at `control_rate` [Hz], the torque held
    (zero-order hold) over the ``mujoco.mj_step`` steps of each period. `controller` is an
    :class:`hfmc.HybridController` (``task.controller(force="pi", contact_loss=True)``,
    say), or a mapping of ``task.controller`` keywords, or None (its defaults).

    The contact wrench MuJoCo reports is the controller's force/torque sensor: at each
    instant it is handed to ``ctl.set_measured_wrench`` (force, torque in the tool frame),
    which the PI force law and its contact-loss mode use and the computed-torque law
    ignores.

    `options` go to :func:`to_mjcf` (``timestep`` — which must divide the control period —,
    ``integrator``, ``cone``, ``contact``, ...). The run starts at the reference
    (``q0``/``qd0`` override it) and ends at `t_end` (None: the path's duration). At each
    control instant ``mj_forward`` evaluates the contacts of the current state, the result
    records it, and the controller's torque is applied until the next one.

    ``on_sample(t, sample)``, if given, is called at each instant *before* the controller,
    with ``sample`` a dict of ``q``, ``qd``, ``force``, ``torque`` (the measured contact
    wrench in the tool frame) and ``contacts``: a force sensor for an outer loop, e.g. a
    force PI that feeds the task's ``wrench`` callable (docs/mujoco.md).
    """
    mujoco = _mujoco()
    if not (control_rate > 0 and math.isfinite(control_rate)):
        raise InputError(f"control_rate is {control_rate}, expected a positive finite rate in Hz")
    if t_end is not None and not (t_end >= 0 and math.isfinite(t_end)):
        raise InputError(f"t_end is {t_end}, expected a finite time ≥ 0 s or None")
    if "constraint" in options or "frame" in options:
        raise InputError("simulate takes the constraint and tool frame from the task")
    if controller is not None and hasattr(controller, "tau"):
        ctl = controller
    elif controller is None or isinstance(controller, Mapping):
        ctl = task.controller(**dict(controller or {}))
    else:
        raise InputError(
            f"controller is {type(controller).__name__}: expected an hfmc.HybridController, "
            "a mapping of task.controller keywords or None"
        )
    sensor = hasattr(ctl, "set_measured_wrench")
    ref = task.joint_reference()
    sys = ctl.sys
    robot = sys.robot
    mj = load(robot, constraint=sys.constraint, frame=sys.frame, **options)
    dt_ctl = 1.0 / control_rate
    h = mj.model.opt.timestep
    substeps = int(round(dt_ctl / h))
    if substeps < 1 or abs(substeps * h - dt_ctl) > 1e-9 * dt_ctl:
        raise InputError(
            f"the timestep {h} s does not divide the control period {dt_ctl} s (control_rate {control_rate} Hz)"
        )
    t_end = task.path.duration if t_end is None else float(t_end)
    k = int(math.floor(t_end / dt_ctl + 1e-9)) + 1
    q_d, qd_d, _ = ref.eval(0.0)
    n = robot.dof
    start_q = q_d if q0 is None else np.asarray(q0, dtype=float)
    start_qd = qd_d if qd0 is None else np.asarray(qd0, dtype=float)
    for name, x in (("q0", start_q), ("qd0", start_qd)):
        if x.shape != (n,) or not np.all(np.isfinite(x)):
            raise InputError(f"{name} must be {n} finite numbers, got shape {x.shape}")
    mj.set_state(start_q, start_qd)
    rec = {name: np.zeros((k, n)) for name in ("q", "qd", "q_ref", "tau")}
    force, torque = np.zeros((k, 3)), np.zeros((k, 3))
    gap, contacts = np.zeros(k), np.zeros(k, dtype=np.int64)
    t = np.arange(k, dtype=np.float64) * dt_ctl
    events: List[Dict[str, Any]] = []
    start = time.perf_counter()
    steps = 0
    for i in range(k):
        mujoco.mj_forward(mj.model, mj.data)
        q, qd = mj.state()
        f, l, cnt = tool_wrench(mj)
        if on_sample is not None:
            on_sample(float(t[i]), {"q": q.copy(), "qd": qd.copy(), "force": f.copy(),
                                    "torque": l.copy(), "contacts": cnt})
        q_d, qd_d, qdd_d = ref.eval(min(t[i], task.path.duration))
        if sensor:
            ctl.set_measured_wrench(np.concatenate([f, l]))
        tau = ctl.tau(t[i], q, qd, q_d, qd_d, qdd_d)
        rec["q"][i], rec["qd"][i], rec["q_ref"][i], rec["tau"][i] = q, qd, q_d, tau
        force[i], torque[i], contacts[i] = f, l, cnt
        gap[i] = sys.residual(q)[0]
        if i > 0 and (contacts[i] > 0) != (contacts[i - 1] > 0):
            events.append({"t": float(t[i]), "kind": "touch_down" if cnt > 0 else "lift_off"})
        if i == k - 1:
            break
        mj.data.ctrl[mj.ctrl_index] = tau
        for _ in range(substeps):
            mujoco.mj_step(mj.model, mj.data)
        steps += substeps
        if not np.all(np.isfinite(mj.data.qpos)):
            raise SolverError(
                f"MuJoCo's state is not finite at t = {t[i + 1]} s (the run diverged; a smaller "
                "timestep or a softer contact may help)"
            )
    wall = time.perf_counter() - start
    used = {"control_rate": control_rate, "timestep": h, **{k2: v for k2, v in options.items()}}
    return MujocoResult(
        t=t,
        q=rec["q"],
        qd=rec["qd"],
        q_ref=rec["q_ref"],
        tau=rec["tau"],
        force=force,
        torque=torque,
        normal_force=force[:, 2].copy(),
        gap=gap,
        contacts=contacts,
        contact_state=(contacts > 0).astype(np.int64),
        events=events,
        stats={"steps": steps, "control_steps": k, "wall_s": wall},
        options=used,
    )
