"""Figures of the paper's polishing experiment (von Wattenwyl, Clerici & Brauchli 2000, §11).

:func:`paper_figures` draws Figures 2–6 of the paper, plus a picture of the arm on the
sphere, as PNG files; :func:`arm_on_sphere` draws that picture alone; :func:`load_mcap`
reads a run's MCAP log (``specs/mcap-log.md``) into the attributes of a ``SimResult``.

Every function takes either a result object with the attributes of ``hfmc.SimResult``
(``t``, ``q``, ``qd``, ``q_ref``, ``tau``, ``tau_motion``, ``tau_force``, ``lam``,
``lam_ref``, ``force``, ``torque``, ``gap``, ``axis_angle``, ``omega``, ``e_u``, ``ed_u``,
``stats``, optionally ``position``) or the path of an MCAP log. Both go through the same
plotting code: a log is read by :func:`load_mcap` first.

matplotlib is imported only when a figure is drawn, and figures are rendered on the Agg
canvas directly: pyplot is never imported, so no display is needed and the caller's
backend is left alone. The Rust extension is imported only to compute link frames from
``q`` when a result object carries none. So ``import hfmc.plot`` is cheap.
"""

from __future__ import annotations

import json
import math
import os
import re
import struct
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "DPI",
    "FIGURE_FILES",
    "FIGURE_SIZES",
    "arm_on_sphere",
    "load_mcap",
    "paper_figures",
]

PathLike = Union[str, "os.PathLike[str]"]
Source = Union[PathLike, Any]
_Array = npt.NDArray[np.float64]

#: Resolution of every PNG, dots per inch.
DPI = 100
#: File name of each figure, in the order :func:`paper_figures` returns them.
FIGURE_FILES: Tuple[str, ...] = (
    "fig2_drift.png",
    "fig3_motion.png",
    "fig4_force.png",
    "fig5_joints123.png",
    "fig6_joints456.png",
    "arm.png",
)
#: Size of each figure in inches (width, height); the PNG is ``DPI`` times that in pixels.
FIGURE_SIZES: Dict[str, Tuple[float, float]] = {
    "fig2_drift.png": (8.0, 6.0),
    "fig3_motion.png": (13.0, 5.5),
    "fig4_force.png": (8.0, 6.0),
    "fig5_joints123.png": (8.0, 9.0),
    "fig6_joints456.png": (8.0, 9.0),
    "arm.png": (8.0, 8.0),
}

# The scenario of specs/polish-sphere.md, used where the data do not say otherwise.
_SPHERE_CENTER = (1.0, 0.0, 0.2)
_SPHERE_RADIUS = 0.4
_DISC_INNER = 0.02
_DISC_OUTER = 0.05
_OMEGA3_REF = 20.0 * math.pi
_ARC_CORNERS = (1.0, 2.0)
# The frames whose origins draw the arm, base to tip (the paper arm's frame names).
_ARM_FRAMES = ("base_link", "link1", "link2", "link3", "link4", "link5", "link6", "ee")
# Line styles of the paper's figures: Figure 4 (--- 1, -.- 2, — 3), Figures 5, 6 (— 1, --- 2, -.- 3).
_STYLES_WRENCH = ("--", "-.", "-")
_STYLES_JOINTS = ("-", "--", "-.")


# --------------------------------------------------------------------------------------
# Reading a log
# --------------------------------------------------------------------------------------


def _iter_json_messages(path: Path) -> Iterator[Tuple[str, int, Dict[str, Any]]]:
    """(topic, log time [ns], decoded JSON) of every message of an MCAP file.

    A complete log is read with the seeking reader; one that a run aborted part way (no
    summary, no footer) is streamed, yielding every message of every complete chunk.
    """
    from mcap.reader import NonSeekingReader, make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            msgs = [
                (ch.topic, int(msg.log_time), json.loads(msg.data))
                for _sch, ch, msg in reader.iter_messages(log_time_order=True)
            ]
    except Exception:  # noqa: BLE001 - a truncated log: stream what is there
        msgs = []
        with open(path, "rb") as f:
            try:
                stream = NonSeekingReader(f)
                for _sch, ch, msg in stream.iter_messages(log_time_order=False):
                    msgs.append((ch.topic, int(msg.log_time), json.loads(msg.data)))
            except (struct.error, Exception):  # noqa: BLE001 - the cut
                pass
        msgs.sort(key=lambda m: m[1])
    yield from msgs


def _read_metadata(path: Path) -> Dict[str, str]:
    """The ``hfmc.run`` metadata record of a log (empty if there is none or it is cut)."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            for rec in make_reader(f).iter_metadata():
                if rec.name == "hfmc.run":
                    return dict(rec.metadata)
    except Exception:  # noqa: BLE001 - truncated log without a summary
        pass
    return {}


def _quat_to_matrix(x: float, y: float, z: float, w: float) -> _Array:
    """Rotation matrix of a (not necessarily normalised) quaternion."""
    nrm = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / nrm, y / nrm, z / nrm, w / nrm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _world_poses(transforms: Sequence[Dict[str, Any]]) -> Dict[str, _Array]:
    """World ← frame homogeneous transforms from one ``foxglove.FrameTransforms`` message.

    Each transform gives the child frame's pose in its parent; poses are composed up to
    the root (a frame with no parent in the message, normally ``world``, is the identity).
    """
    local: Dict[str, Tuple[str, _Array]] = {}
    order: List[str] = []
    for tr in transforms:
        tt, rr = tr["translation"], tr["rotation"]
        m = np.eye(4)
        m[:3, :3] = _quat_to_matrix(rr["x"], rr["y"], rr["z"], rr["w"])
        m[:3, 3] = (tt["x"], tt["y"], tt["z"])
        child = str(tr["child_frame_id"])
        local[child] = (str(tr["parent_frame_id"]), m)
        order.append(child)
    world: Dict[str, _Array] = {}

    def pose(name: str, depth: int = 0) -> _Array:
        if name in world:
            return world[name]
        if name not in local or depth > len(local):
            return np.eye(4)
        parent, m = local[name]
        out = pose(parent, depth + 1) @ m
        world[name] = out
        return out

    return {name: pose(name) for name in order}


def _parse_sphere(meta: Dict[str, str]) -> Tuple[Optional[_Array], Optional[float], Optional[float]]:
    """Sphere centre, radius and rim radius from a log's ``hfmc.run`` metadata, if given.

    Two spellings are understood: keys ``constraint.center`` ("[1.0, 0.0, 0.2]"),
    ``constraint.radius``, ``constraint.rim_radius``; or one string
    ``constraint = "DiscOnSphere(center=(1, 0, 0.2), radius=0.4, rim_radius=0.02)"``.
    """
    num = r"[-+0-9.eE]+"

    def floats(text: str) -> List[float]:
        return [float(v) for v in re.findall(num, text)]

    center: Optional[_Array] = None
    radius: Optional[float] = None
    rim: Optional[float] = None
    try:
        if "constraint.center" in meta:
            c = floats(meta["constraint.center"])
            if len(c) == 3:
                center = np.array(c)
        if "constraint.radius" in meta:
            radius = float(meta["constraint.radius"])
        if "constraint.rim_radius" in meta:
            rim = float(meta["constraint.rim_radius"])
        text = meta.get("constraint", "")
        if center is None:
            mc = re.search(r"center\s*=\s*[\(\[]([^\)\]]*)[\)\]]", text)
            if mc and len(floats(mc.group(1))) == 3:
                center = np.array(floats(mc.group(1)))
        if radius is None:
            mr = re.search(r"(?<![_a-z])radius\s*=\s*(" + num + ")", text)
            if mr:
                radius = float(mr.group(1))
        if rim is None:
            mm = re.search(r"rim_radius\s*=\s*(" + num + ")", text)
            if mm:
                rim = float(mm.group(1))
    except ValueError:
        pass
    return center, radius, rim


def load_mcap(path: PathLike) -> SimpleNamespace:
    """Read a run's MCAP log (``specs/mcap-log.md``) into numpy arrays.

    Returns a ``SimpleNamespace`` with the attributes of ``hfmc.SimResult`` — ``t`` (k,);
    ``q``, ``qd``, ``q_ref``, ``qd_ref``, ``qdd_ref``, ``tau``, ``tau_motion``, ``tau_force``
    (k, n); ``lam``, ``lam_ref`` (k, m); ``force``, ``torque``, ``omega``, ``position``,
    ``position_ref`` (k, 3); ``rotation_ref`` (k, 3, 3); ``twist_ref`` (k, 6); ``gap``,
    ``axis_angle``, ``cone_margin`` (k,); ``e_u``, ``ed_u`` (k, f); ``step``, ``order``,
    ``rhs_evals``, ``rejected`` (k,); ``stats`` (dict: steps, rejected, rhs_evals) —
    and besides: ``frames`` (dict: frame name → (k, 4, 4) world ← frame transforms from
    ``/tf``), ``metadata`` (the ``hfmc.run`` record) and ``sphere_center``,
    ``sphere_radius``, ``rim_radius`` when the metadata give them.

    Samples are the log times of ``/hfmc/state``; a value that another channel lacks at
    one of them (a log cut short) is NaN. A log that a run aborted part way is read up to
    its last complete chunk.
    """
    path = Path(path)
    by_topic: Dict[str, Dict[int, Dict[str, Any]]] = {}
    for topic, log_time, data in _iter_json_messages(path):
        by_topic.setdefault(topic, {})[log_time] = data
    state = by_topic.get("/hfmc/state", {})
    if not state:
        # No state channel: take the times of whatever channel there is.
        times = sorted({lt for msgs in by_topic.values() for lt in msgs})
    else:
        times = sorted(state)
    k = len(times)

    def column(topic: str, field: str, shape: Tuple[int, ...] = ()) -> Optional[_Array]:
        msgs = by_topic.get(topic, {})
        first = next((m[field] for m in msgs.values() if field in m), None)
        if first is None:
            return None
        width = np.asarray(first, dtype=float).shape
        out = np.full((k,) + width, np.nan)
        for i, lt in enumerate(times):
            m = msgs.get(lt)
            if m is not None and field in m:
                out[i] = np.asarray(m[field], dtype=float)
        if shape:
            out = out.reshape((k,) + shape)
        return out

    ns = SimpleNamespace()
    t = column("/hfmc/state", "t")
    ns.t = t if t is not None else np.asarray(times, dtype=float) * 1e-9
    ns.q = column("/hfmc/state", "q")
    ns.qd = column("/hfmc/state", "qd")
    ns.q_ref = column("/hfmc/reference", "q")
    ns.qd_ref = column("/hfmc/reference", "qd")
    ns.qdd_ref = column("/hfmc/reference", "qdd")
    ns.position_ref = column("/hfmc/reference", "position")
    ns.rotation_ref = column("/hfmc/reference", "rotation", (3, 3))
    ns.twist_ref = column("/hfmc/reference", "twist")
    ns.tau = column("/hfmc/torque", "total")
    ns.tau_motion = column("/hfmc/torque", "motion")
    ns.tau_force = column("/hfmc/torque", "force")
    ns.lam = column("/hfmc/contact", "lambda")
    ns.lam_ref = column("/hfmc/contact", "lambda_ref")
    ns.force = column("/hfmc/contact", "force")
    ns.torque = column("/hfmc/contact", "torque")
    ns.gap = column("/hfmc/contact", "gap")
    ns.axis_angle = column("/hfmc/contact", "axis_angle")
    ns.cone_margin = column("/hfmc/contact", "cone_margin")
    ns.e_u = column("/hfmc/tracking", "e_u")
    ns.ed_u = column("/hfmc/tracking", "ed_u")
    ns.position = column("/hfmc/tracking", "position")
    ns.omega = column("/hfmc/tracking", "omega")
    ns.step = column("/hfmc/solver", "step")
    ns.order = column("/hfmc/solver", "order")
    ns.rhs_evals = column("/hfmc/solver", "rhs_evals")
    ns.rejected = column("/hfmc/solver", "rejected")

    stats: Dict[str, Any] = {"samples": k}
    for key, arr in (("rhs_evals", ns.rhs_evals), ("rejected", ns.rejected)):
        if arr is not None and np.isfinite(arr).any():
            stats[key] = int(np.nanmax(arr))
    ns.stats = stats

    frames: Dict[str, _Array] = {}
    tf = by_topic.get("/tf", {})
    for i, lt in enumerate(times):
        msg = tf.get(lt)
        if msg is None:
            continue
        for name, pose in _world_poses(msg.get("transforms", [])).items():
            if name not in frames:
                frames[name] = np.full((k, 4, 4), np.nan)
            frames[name][i] = pose
    ns.frames = frames

    meta = _read_metadata(path)
    ns.metadata = meta
    center, radius, rim = _parse_sphere(meta)
    if center is not None:
        ns.sphere_center = center
    if radius is not None:
        ns.sphere_radius = radius
    if rim is not None:
        ns.rim_radius = rim
    return ns


# --------------------------------------------------------------------------------------
# One view of a run, whatever its source
# --------------------------------------------------------------------------------------


def _get(obj: Any, *names: str) -> Optional[_Array]:
    """The first of ``names`` that ``obj`` has and that is not None, as a float array."""
    for name in names:
        val = getattr(obj, name, None)
        if val is None:
            continue
        if callable(val):
            try:
                val = val()
            except TypeError:
                continue
        try:
            return np.asarray(val, dtype=float)
        except (TypeError, ValueError):
            continue
    return None


def _is_path(src: Any) -> bool:
    return isinstance(src, (str, os.PathLike))


def _frames_from_model(data: SimpleNamespace, robot: Any = None) -> Dict[str, _Array]:
    """World ← frame transforms of the arm's frames at every sample, from ``q``.

    Uses ``robot`` (an ``hfmc.Robot``) if given, else ``hfmc.Robot.paper_arm()`` when the
    result has six joints. Returns {} when neither applies or the extension is missing.
    """
    q = data.q
    if q is None or q.ndim != 2 or not np.isfinite(q).all():
        return {}
    try:
        if robot is None:
            if q.shape[1] != 6:
                return {}
            import hfmc

            robot = hfmc.Robot.paper_arm()
        names = [str(f) for f in robot.frame_names]
        out: Dict[str, _Array] = {}
        for name in names:
            out[name] = np.stack([np.asarray(robot.frame_pose(qi, name), dtype=float) for qi in q])
        return out
    except Exception:  # noqa: BLE001 - no extension or a model that does not fit q
        return {}


def _normalise(src: Source) -> SimpleNamespace:
    """The data of a run, as arrays (missing ones None), from a result or an MCAP path."""
    if _is_path(src):
        raw: Any = load_mcap(src)
    else:
        raw = src
    d = SimpleNamespace()
    d.t = _get(raw, "t")
    if d.t is None:
        raise ValueError("the result has no time axis 't'")
    d.t = d.t.reshape(-1)
    if d.t.size == 0:
        raise ValueError("the result has no samples")
    for name, alts in (
        ("q", ("q",)),
        ("qd", ("qd",)),
        ("q_ref", ("q_ref",)),
        ("tau", ("tau", "tau_total")),
        ("tau_motion", ("tau_motion",)),
        ("tau_force", ("tau_force",)),
        ("lam", ("lam", "lambda_")),
        ("lam_ref", ("lam_ref", "lambda_ref")),
        ("force", ("force", "rho")),
        ("torque", ("torque",)),
        ("gap", ("gap",)),
        ("axis_angle", ("axis_angle",)),
        ("omega", ("omega",)),
        ("e_u", ("e_u",)),
        ("ed_u", ("ed_u",)),
        ("position", ("position", "ee_position")),
        ("position_ref", ("position_ref",)),
        ("twist_ref", ("twist_ref",)),
    ):
        d.__dict__[name] = _get(raw, *alts)
    center = _get(raw, "sphere_center")
    radius = _get(raw, "sphere_radius")
    rim = _get(raw, "rim_radius")
    constraint = getattr(raw, "constraint", None)
    if constraint is not None and center is None:
        center = _get(constraint, "center")
        radius = _get(constraint, "radius") if radius is None else radius
        rim = _get(constraint, "rim_radius") if rim is None else rim
    d.sphere_center = (
        center.reshape(3) if center is not None and center.size == 3 else np.array(_SPHERE_CENTER)
    )
    d.sphere_radius = float(radius) if radius is not None and radius.size == 1 else _SPHERE_RADIUS
    d.rim_radius = float(rim) if rim is not None and rim.size == 1 else _DISC_INNER
    d.disc_radius = _DISC_OUTER
    stats = getattr(raw, "stats", None)
    d.stats = dict(stats) if isinstance(stats, dict) else {}

    frames = getattr(raw, "frames", None)
    d._frames = dict(frames) if isinstance(frames, dict) and frames else None
    d._robot = getattr(raw, "robot", None)

    # Fill what can be derived from present data.
    if d.position is None:
        f = _frames_of(d)
        if "ee" in f:
            d.position = f["ee"][:, :3, 3]
    if d.gap is None and d.position is not None:
        d.gap = np.linalg.norm(d.position - d.sphere_center, axis=1) - d.sphere_radius
    if d.axis_angle is None and d.position is not None:
        f = _frames_of(d)
        if "ee" in f:
            nrm = d.position - d.sphere_center
            nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
            cosang = np.clip(np.einsum("ij,ij->i", f["ee"][:, :3, 2], nrm), -1.0, 1.0)
            d.axis_angle = np.arccos(cosang)
    if d.tau is None and d.tau_motion is not None and d.tau_force is not None:
        d.tau = d.tau_motion + d.tau_force
    return d


def _frames_of(d: SimpleNamespace) -> Dict[str, _Array]:
    """World ← frame transforms (k, 4, 4) per frame of a normalised run (computed once)."""
    if d._frames is None:
        d._frames = _frames_from_model(d, d._robot)
    frames: Dict[str, _Array] = d._frames
    return frames


# --------------------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------------------


def _new_figure(name: str, title: str) -> "Figure":
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGURE_SIZES[name], dpi=DPI, layout="constrained")
    fig.suptitle(title, fontsize=12)
    return fig


def _save(fig: "Figure", path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, format="png")
    return path


def _note(ax: "Axes", text: str) -> None:
    """A panel that has nothing to show says why."""
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def _corners(ax: "Axes", t: _Array) -> None:
    """Faint vertical lines at the arc corners of the reference (t = 1 s, 2 s)."""
    if t.size == 0:
        return
    for tc in _ARC_CORNERS:
        if t[0] < tc < t[-1]:
            ax.axvline(tc, color="0.75", lw=0.8, ls=":", zorder=0)


def _time_axis(ax: "Axes", t: _Array, last: bool = True) -> None:
    if t.size > 1 and t[-1] > t[0]:
        ax.set_xlim(t[0], t[-1])
    if last:
        ax.set_xlabel("t [s]")
    ax.grid(True, alpha=0.3)


def _plot_drift(d: SimpleNamespace, path: Path) -> Path:
    name = path.name
    fig = _new_figure(name, "Figure 2. Numerical drift-off")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    t = d.t
    if d.gap is not None:
        ax1.plot(t, d.gap, "k-", lw=1.2, label="|a − a0| − r")
        ax1.set_ylabel("|a − a0| − r [m]")
        ax1.legend(loc="best")
        ax1.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    else:
        _note(ax1, "no position-constraint data in this result")
    ax1.set_title("(a) position constraint: distance from the disc's origin to the sphere")
    _time_axis(ax1, t, last=False)
    if d.axis_angle is not None:
        ax2.plot(t, d.axis_angle, "k-", lw=1.2, label="∠(z_E, sphere normal)")
        ax2.set_ylabel("angle [rad]")
        ax2.legend(loc="best")
        ax2.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    else:
        _note(ax2, "no orientation-constraint data in this result")
    ax2.set_title("(b) orientation constraint: angle between the disc's axis and the sphere normal")
    _time_axis(ax2, t)
    return _save(fig, path)


def _sphere_wireframe(ax: Any, d: SimpleNamespace, **kw: Any) -> None:
    c, r = d.sphere_center, d.sphere_radius
    u = np.linspace(0.0, 2.0 * np.pi, 25)
    v = np.linspace(0.0, np.pi, 13)
    x = c[0] + r * np.outer(np.cos(u), np.sin(v))
    y = c[1] + r * np.outer(np.sin(u), np.sin(v))
    z = c[2] + r * np.outer(np.ones_like(u), np.cos(v))
    style = {"color": "0.7", "lw": 0.5, "alpha": 0.8}
    style.update(kw)
    ax.plot_wireframe(x, y, z, **style)


def _equal_3d(ax: Any, pts: _Array) -> None:
    """Equal scales on the three axes, around the given points."""
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.size == 0:
        return
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo)) * 1.05 or 0.5
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def _sphere_points(d: SimpleNamespace) -> _Array:
    c, r = d.sphere_center, d.sphere_radius
    return np.array([c - r, c + r])


def _plot_path_on_sphere(ax: Any, d: SimpleNamespace) -> None:
    """The disc's path on the sphere, its three arcs coloured, the reference dashed."""
    _sphere_wireframe(ax, d, alpha=0.5)
    pos, t = d.position, d.t
    if d.position_ref is not None and np.isfinite(d.position_ref).any():
        pr = d.position_ref
        ax.plot(pr[:, 0], pr[:, 1], pr[:, 2], "k--", lw=1.0, label="reference a_d")
    edges = [t[0] - 1.0, *_ARC_CORNERS, t[-1] + 1.0]
    colours = ("tab:blue", "tab:orange", "tab:green")
    for i in range(3):
        sel = (t >= edges[i]) & (t <= edges[i + 1])
        if sel.sum() < 1:
            continue
        ax.plot(pos[sel, 0], pos[sel, 1], pos[sel, 2], "-", color=colours[i], lw=2.0,
                label=f"arc {i + 1}: t ∈ [{max(edges[i], t[0]):g}, {min(edges[i + 1], t[-1]):g}] s")
    ax.scatter(*pos[0], color="k", s=25, label=f"a(t = {t[0]:g} s)")
    ax.scatter(*d.sphere_center, color="0.4", marker="+", s=40)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    _equal_3d(ax, np.vstack([_sphere_points(d), pos]))
    ax.view_init(elev=25.0, azim=-125.0)
    ax.legend(loc="upper right", bbox_to_anchor=(1.12, 1.02), fontsize=8, framealpha=0.9)


def _plot_motion(d: SimpleNamespace, path: Path) -> Path:
    name = path.name
    fig = _new_figure(name, "Figure 3. Motion tracking")
    ax1 = fig.add_subplot(1, 2, 1)
    t = d.t
    if d.omega is not None:
        ax1.plot(t, d.omega[:, 2], "k-", lw=1.4, label="ω3")
        if d.twist_ref is not None and np.isfinite(d.twist_ref[:, 5]).all():
            ref = d.twist_ref[:, 5]
        else:
            ref = np.full_like(t, _OMEGA3_REF)
        ax1.plot(t, ref, "k--", lw=1.0, label="reference ω3,d = 20π")
        ax1.set_ylabel("ω3 [rad/s]")
        ax1.legend(loc="lower right")
    else:
        _note(ax1, "no angular velocity in this result")
    ax1.set_title("(a) angular velocity ω3 of the disc")
    _time_axis(ax1, t)
    if d.position is not None and np.isfinite(d.position).all():
        ax2 = fig.add_subplot(1, 2, 2, projection="3d")
        _plot_path_on_sphere(ax2, d)
    else:
        ax2 = fig.add_subplot(1, 2, 2)
        _note(ax2, "no position of the disc in this result\n(neither 'position' nor link frames)")
    ax2.set_title("(b) position on the sphere")
    return _save(fig, path)


def _plot_wrench(d: SimpleNamespace, path: Path) -> Path:
    name = path.name
    fig = _new_figure(name, "Figure 4. Force tracking (contact wrench in K_E)")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    t = d.t
    for ax, arr, sym, unit, title in (
        (ax1, d.force, "ρ", "N", "(a) contact force ρ"),
        (ax2, d.torque, "l", "N·m", "(b) contact torque l"),
    ):
        if arr is not None:
            for i in range(min(3, arr.shape[1])):
                ax.plot(t, arr[:, i], _STYLES_WRENCH[i], color="k", lw=1.2, label=f"{sym}{i + 1}")
            ax.set_ylabel(f"{sym} [{unit}]")
            ax.legend(loc="best")
            lo, hi = float(np.nanmin(arr)), float(np.nanmax(arr))
            pad = max(0.1 * (hi - lo), 1.0 if unit == "N" else 0.05)
            ax.set_ylim(lo - pad, hi + pad)
        else:
            _note(ax, f"no contact {'force' if unit == 'N' else 'torque'} in this result")
        ax.set_title(title)
        _time_axis(ax, t, last=ax is ax2)
    return _save(fig, path)


def _plot_joints(d: SimpleNamespace, path: Path, joints: Sequence[int], fig_no: int) -> Path:
    name = path.name
    label = f"{joints[0] + 1}–{joints[-1] + 1}"
    fig = _new_figure(name, f"Figure {fig_no}. Actuation of joints {label}")
    axes = fig.subplots(3, 1, sharex=True)
    t = d.t
    panels = (
        (d.tau, "τ", "(a) total joint torques τ"),
        (d.tau_motion, "τ_motion", "(b) joint torques for motion control τ_motion"),
        (d.tau_force, "τ_force", "(c) joint torques for force control τ_force"),
    )
    for j, (ax, (arr, sym, title)) in enumerate(zip(axes, panels)):
        present = [i for i in joints if arr is not None and arr.ndim == 2 and i < arr.shape[1]]
        if present:
            for s, i in enumerate(present):
                ax.plot(t, arr[:, i], _STYLES_JOINTS[s % 3], color="k", lw=1.1,
                        label=f"joint {i + 1}")
            ax.set_ylabel(f"{sym} [N·m]")
            ax.legend(loc="best", fontsize=8)
            _corners(ax, t)
        else:
            _note(ax, f"no {sym} for joints {label} in this result")
        ax.set_title(title)
        _time_axis(ax, t, last=j == 2)
    return _save(fig, path)


def _circle(center: _Array, rot: _Array, radius: float, n: int = 60) -> _Array:
    """Points of a circle of the given radius in the x–y plane of a frame (rot: 3×3)."""
    a = np.linspace(0.0, 2.0 * np.pi, n)
    local = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros_like(a)], axis=1)
    return center + local @ rot.T


def _draw_arm(d: SimpleNamespace, path: Path, t: Optional[float]) -> Path:
    name = "arm.png"
    ts = d.t
    if t is None:
        t = 0.5 * (float(ts[0]) + float(ts[-1]))
    i = int(np.argmin(np.abs(ts - t)))
    fig = _new_figure(name, f"The arm on the sphere at t = {ts[i]:.3f} s")
    ax: Any = fig.add_subplot(1, 1, 1, projection="3d")
    _sphere_wireframe(ax, d)
    pts = [_sphere_points(d)]
    frames = _frames_of(d)
    notes: List[str] = []

    # The path of the disc: traced (up to t) solid, the rest dotted.
    if d.position is not None:
        pos = d.position
        ax.plot(pos[: i + 1, 0], pos[: i + 1, 1], pos[: i + 1, 2], "-", color="tab:blue", lw=1.8,
                label="path of the disc (traced)")
        ax.plot(pos[i:, 0], pos[i:, 1], pos[i:, 2], ":", color="tab:blue", lw=1.0,
                label="path of the disc (to come)")
        pts.append(pos)

    # The links: polyline through the frames' origins, base to tip.
    chain = [f for f in _ARM_FRAMES if f in frames] or list(frames)
    if chain:
        org = np.array([frames[f][i, :3, 3] for f in chain])
        if "world" not in frames and "base_link" not in frames:
            org = np.vstack([np.zeros(3), org])
        ax.plot(org[:, 0], org[:, 1], org[:, 2], "-", color="k", lw=3.0, label="links")
        ax.scatter(org[:, 0], org[:, 1], org[:, 2], color="tab:red", s=30, depthshade=False,
                   label="frame origins (joints)")
        pts.append(org)
    else:
        notes.append("no link frames: neither /tf nor a model for q")

    # The disc: annulus in the x–y plane of the end-effector frame, its axis z_E.
    tip = "ee" if "ee" in frames else ("link6" if "link6" in frames else None)
    if tip is not None:
        pose = frames[tip][i]
        c, rot = pose[:3, 3], pose[:3, :3]
        for rad, lw in ((d.disc_radius, 2.0), (d.rim_radius, 1.2)):
            circ = _circle(c, rot, rad)
            ax.plot(circ[:, 0], circ[:, 1], circ[:, 2], "-", color="tab:purple", lw=lw)
        ax.plot([], [], "-", color="tab:purple", label="disc")
        xe = c + d.disc_radius * rot[:, 0]
        ax.plot([c[0], xe[0]], [c[1], xe[1]], [c[2], xe[2]], "-", color="tab:purple", lw=1.0)
        ze = c + 0.15 * rot[:, 2]
        ax.plot([c[0], ze[0]], [c[1], ze[1]], [c[2], ze[2]], "-", color="tab:green", lw=1.5,
                label="disc axis z_E")
    elif d.position is not None:
        ax.scatter(*d.position[i], color="tab:purple", s=40, label="disc (origin)")
        notes.append("disc orientation unknown: drawn as its origin")
    ax.scatter(*d.sphere_center, color="0.4", marker="+", s=40)
    # The base: a square plate on z = 0 around the world origin.
    b = 0.08
    plate = np.array([[-b, -b, 0.0], [b, -b, 0.0], [b, b, 0.0], [-b, b, 0.0], [-b, -b, 0.0]])
    ax.plot(plate[:, 0], plate[:, 1], plate[:, 2], "-", color="0.3", lw=1.5, label="base")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    _equal_3d(ax, np.vstack(pts + [plate]))
    ax.view_init(elev=20.0, azim=-60.0)
    ax.legend(loc="upper left", fontsize=8)
    if notes:
        fig.text(0.5, 0.01, "; ".join(notes), ha="center", color="0.4")
    return _save(fig, path)


# --------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------


def arm_on_sphere(res_or_mcap_path: Source, path: PathLike, t: Optional[float] = None) -> Path:
    """Draw the arm on the sphere at time ``t`` as a PNG; returns the file's path.

    A 3-D line drawing: the links as a polyline through the link frames' origins (from
    the log's ``/tf``, or for a result object from ``q`` through ``hfmc.Robot.paper_arm()``
    — or ``res.robot`` if it has one), the sphere as a wireframe, the path of the disc
    (solid up to ``t``, dotted after), the disc as its outer and inner rim in the
    end-effector frame's x–y plane, and its axis z_E.

    Args:
        res_or_mcap_path: an ``hfmc.SimResult`` (or an object with its attributes) or the
            path of a run's MCAP log.
        path: the PNG file to write (its folder is created).
        t: the time to draw [s]; the nearest sample is taken. Default: mid-run.
    """
    d = _normalise(res_or_mcap_path)
    return _draw_arm(d, Path(path), t)


def paper_figures(
    res_or_mcap_path: Source, out_dir: PathLike, arm_t: Optional[float] = None
) -> List[Path]:
    """Figures 2–6 of the paper, and the arm on the sphere, as PNG files in ``out_dir``.

    Writes, in this order (see :data:`FIGURE_FILES`, sizes :data:`FIGURE_SIZES` at
    :data:`DPI`):

    - ``fig2_drift.png``: drift-off, (a) |a − a0| − r [m], (b) angle between the disc's
      axis z_E and the sphere normal [rad];
    - ``fig3_motion.png``: (a) ω3 [rad/s] with the reference 20π dashed, (b) the disc's
      path on the sphere in 3-D, the three arcs coloured, the reference dashed;
    - ``fig4_force.png``: contact wrench in K_E, (a) force ρ1, ρ2, ρ3 [N] (--, -., —),
      (b) torque l1, l2, l3 [N·m];
    - ``fig5_joints123.png``, ``fig6_joints456.png``: joints 1–3 and 4–6 (—, --, -.),
      (a) τ, (b) τ_motion, (c) τ_force [N·m];
    - ``arm.png``: :func:`arm_on_sphere` at ``arm_t`` (default mid-run).

    A panel whose data the source lacks says so instead of failing.

    Args:
        res_or_mcap_path: an ``hfmc.SimResult`` (or an object with its attributes) or the
            path of a run's MCAP log.
        out_dir: folder for the PNG files (created if missing).
        arm_t: time of the arm picture [s].

    Returns:
        The paths of the files written, in the order above.
    """
    d = _normalise(res_or_mcap_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    f2, f3, f4, f5, f6, farm = (out / name for name in FIGURE_FILES)
    return [
        _plot_drift(d, f2),
        _plot_motion(d, f3),
        _plot_wrench(d, f4),
        _plot_joints(d, f5, (0, 1, 2), 5),
        _plot_joints(d, f6, (3, 4, 5), 6),
        _draw_arm(d, farm, arm_t),
    ]
