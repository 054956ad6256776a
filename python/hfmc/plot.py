"""Figures of a run: of any task, and of the paper's polishing experiment (von Wattenwyl,
Clerici & Brauchli 2000, §11).

:func:`task_figures` draws what makes sense for any task (the path on the surface, force
tracking, the joint torques split, the drift); :func:`animate` writes a movie of the arm
on its surface (mp4 or gif); :func:`paper_figures` draws Figures 2–6 of
the paper, plus a picture of the arm on the sphere, as PNG files; :func:`arm_on_sphere`
draws that picture alone. :func:`load_mcap` (from :mod:`hfmc.log`, which reads logs and
their metadata) reads a run's MCAP log into the attributes of a ``SimResult``.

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

import math
import os
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._animate import WriterUnavailableError, animate
from .log import RunMetadata, load_mcap

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "DPI",
    "FIGURE_FILES",
    "FIGURE_SIZES",
    "TASK_FIGURE_FILES",
    "WriterUnavailableError",
    "animate",
    "arm_on_sphere",
    "load_mcap",
    "paper_figures",
    "task_figures",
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
    "task_path.png": (13.0, 5.5),
    "task_force.png": (8.0, 11.0),
    "task_torques.png": (8.0, 9.0),
    "task_drift.png": (8.0, 6.0),
}
#: File name of each figure of :func:`task_figures`, in the order it returns them.
TASK_FIGURE_FILES: Tuple[str, ...] = (
    "task_path.png",
    "task_force.png",
    "task_torques.png",
    "task_drift.png",
)

# The scenario of docs/polish-sphere.md, used where the data do not say otherwise.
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
        ("position_ref", ("position_ref", "ref_position")),
        ("twist_ref", ("twist_ref", "ref_twist")),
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
    run = getattr(raw, "run", None)
    if not isinstance(run, RunMetadata):
        meta = getattr(raw, "metadata", None)
        run = RunMetadata.from_mapping(meta) if isinstance(meta, Mapping) else RunMetadata()
    d.run = run
    sphere = run.sphere()
    if center is None and sphere is not None:
        center, radius = sphere[0], np.asarray(sphere[1])
    if rim is None and run.constraint is not None:
        r = run.constraint.number("rim_radius")
        rim = np.asarray(r) if r is not None else None
    # whether the data say the contact is on a sphere (else the paper's is assumed below)
    d.sphere_known = center is not None and center.size == 3 and radius is not None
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
# Figures of any task
# --------------------------------------------------------------------------------------


def _series(d: SimpleNamespace, name: str, width: Optional[int] = None) -> Optional[_Array]:
    """Field ``name`` of a normalised run if it has one row per sample (and ``width``
    columns), some of them finite; else None (absent, or not recorded: 0 rows)."""
    arr = getattr(d, name, None)
    if arr is None or arr.shape[:1] != d.t.shape:
        return None
    if width is not None and (arr.ndim != 2 or arr.shape[1] != width):
        return None
    if not np.isfinite(arr).any():
        return None
    return np.asarray(arr, dtype=float)


def _columns(ax: "Axes", t: _Array, arr: _Array, sym: str, ls: str = "-", **kw: Any) -> None:
    """One line per column of ``arr``, coloured by column, labelled ``sym`` with the index
    (``{i}`` in ``sym`` marks where it goes, else it is appended)."""
    for i in range(arr.shape[1]):
        label = sym.replace("{i}", str(i + 1)) if "{i}" in sym else f"{sym}{i + 1}"
        ax.plot(t, arr[:, i], ls, color=f"C{i % 10}", lw=1.1, label=label, **kw)


def _legend(ax: "Axes", count: int) -> None:
    ax.legend(loc="best", fontsize=8, ncol=max(1, (count + 3) // 4))


def _plot_task_path(d: SimpleNamespace, path: Path) -> Path:
    """(a) the tool's path in 3-D, the reference dashed; (b) the path error over time."""
    fig = _new_figure(path.name, "Path of the tool frame on the surface")
    t = d.t
    pos = _series(d, "position", 3)
    ref = _series(d, "position_ref", 3)
    if pos is not None or ref is not None:
        ax: Any = fig.add_subplot(1, 2, 1, projection="3d")
        pts = []
        if d.sphere_known:
            _sphere_wireframe(ax, d, alpha=0.35)
            pts.append(_sphere_points(d))
        if pos is not None:
            ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], "-", color="tab:blue", lw=2.2,
                    label="position (tool frame origin)")
            ax.scatter(*pos[0], color="k", s=20, label=f"t = {t[0]:g} s")
            pts.append(pos)
        if ref is not None:  # on top: the actual path hides it where they agree
            ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", lw=0.9, label="ref_position")
            pts.append(ref)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        _equal_3d(ax, np.vstack(pts))
        ax.legend(loc="upper right", fontsize=8)
    else:
        ax = fig.add_subplot(1, 2, 1)
        _note(ax, "no position of the tool frame in this result")
    ax.set_title("(a) path: position and ref_position")
    ax2 = fig.add_subplot(1, 2, 2)
    if pos is not None and ref is not None:
        err = pos - ref
        for i, axis in enumerate("xyz"):
            ax2.plot(t, err[:, i], "-", color=f"C{i}", lw=0.9, alpha=0.7, label=f"error {axis}")
        ax2.plot(t, np.linalg.norm(err, axis=1), "k-", lw=1.4, label="|position − ref_position|")
        ax2.set_ylabel("path error [m]")
        ax2.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
        ax2.legend(loc="best", fontsize=8)
    else:
        _note(ax2, "no reference position in this result" if pos is not None
              else "no position in this result")
    ax2.set_title("(b) path error position − ref_position")
    _time_axis(ax2, t)
    return _save(fig, path)


def _plot_task_force(d: SimpleNamespace, path: Path) -> Path:
    """(a) λ and λ_ref, (b) λ − λ_ref, (c) the contact force, (d) the contact torque."""
    fig = _new_figure(path.name, "Force tracking")
    axes = fig.subplots(4, 1, sharex=True)
    t = d.t
    lam = _series(d, "lam")
    lam_ref = _series(d, "lam_ref")
    if lam is not None and lam.ndim == 2:
        _columns(axes[0], t, lam, "λ")
        if lam_ref is not None and lam_ref.shape == lam.shape:
            for i in range(lam_ref.shape[1]):
                axes[0].plot(t, lam_ref[:, i], "--", color="k", lw=0.9,
                             label="λ_ref" if i == 0 else None)
            _columns(axes[1], t, lam - lam_ref, "λ{i} − λ_ref,{i}")
            axes[1].set_ylabel("λ − λ_ref")
            axes[1].ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
            _legend(axes[1], lam.shape[1])
        else:
            _note(axes[1], "no λ_ref in this result")
        axes[0].set_ylabel("λ")
        _legend(axes[0], lam.shape[1] + 1)
    else:
        _note(axes[0], "no contact parameters λ in this result")
        _note(axes[1], "no contact parameters λ in this result")
    axes[0].set_title("(a) contact parameters λ and the desired λ_ref (dashed)")
    axes[1].set_title("(b) force tracking error λ − λ_ref")
    for ax, name, sym, unit, title in (
        (axes[2], "force", "ρ", "N", "(c) contact force ρ in the tool frame"),
        (axes[3], "torque", "l", "N·m", "(d) contact torque l in the tool frame"),
    ):
        arr = _series(d, name, 3)
        if arr is not None:
            _columns(ax, t, arr, sym)
            ax.set_ylabel(f"{sym} [{unit}]")
            _legend(ax, 3)
        else:
            _note(ax, f"no contact {name} in this result")
        ax.set_title(title)
    for i, ax in enumerate(axes):
        _time_axis(ax, t, last=i == len(axes) - 1)
    return _save(fig, path)


def _plot_task_torques(d: SimpleNamespace, path: Path) -> Path:
    """(a) τ, (b) τ_motion, (c) τ_force of every joint."""
    fig = _new_figure(path.name, "Joint torques: τ = τ_motion + τ_force")
    axes = fig.subplots(3, 1, sharex=True)
    t = d.t
    for j, (ax, name, sym, title) in enumerate((
        (axes[0], "tau", "τ", "(a) total joint torques τ"),
        (axes[1], "tau_motion", "τ_motion", "(b) motion-control torques τ_motion"),
        (axes[2], "tau_force", "τ_force", "(c) force-control torques τ_force"),
    )):
        arr = _series(d, name)
        if arr is not None and arr.ndim == 2:
            for i in range(arr.shape[1]):
                ax.plot(t, arr[:, i], "-", color=f"C{i % 10}", lw=1.0, label=f"joint {i + 1}")
            ax.set_ylabel(f"{sym} [N·m]")
            _legend(ax, arr.shape[1])
        else:
            _note(ax, f"no {sym} in this result")
        ax.set_title(title)
        _time_axis(ax, t, last=j == 2)
    return _save(fig, path)


def _plot_task_drift(d: SimpleNamespace, path: Path) -> Path:
    """(a) the gap (distance of the contact from the surface), (b) the tilt of the tool axis."""
    fig = _new_figure(path.name, "Drift from the constraint manifold")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    t = d.t
    for ax, name, label, unit, title in (
        (ax1, "gap", "gap", "m", "(a) gap: distance of the contact from the surface"),
        (ax2, "axis_angle", "axis angle", "rad",
         "(b) axis_angle: tilt of the tool axis from the surface normal"),
    ):
        arr = _series(d, name)
        if arr is not None:
            ax.plot(t, arr.reshape(len(t), -1)[:, 0], "k-", lw=1.2, label=label)
            ax.set_ylabel(f"{label} [{unit}]")
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
            ax.legend(loc="best")
        else:
            _note(ax, f"no {name} in this result")
        ax.set_title(title)
        _time_axis(ax, t, last=ax is ax2)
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


def task_figures(res_or_mcap_path: Source, out_dir: PathLike) -> List[Path]:
    """Figures that make sense for any task, as PNG files in ``out_dir``.

    They use only what every result has (``t``, ``tau``, ``tau_motion``, ``tau_force``,
    ``lam``, ``lam_ref``, ``force``, ``torque``, ``gap``, ``axis_angle``; ``position`` and
    ``ref_position`` when present), whatever the robot (any n), the contact (any m) and
    the path. Writes, in this order (see :data:`TASK_FIGURE_FILES`, sizes
    :data:`FIGURE_SIZES` at :data:`DPI`):

    - ``task_path.png``: (a) the tool frame's path in 3-D (``position``), its reference
      dashed (``ref_position``), on the sphere when the run's contact is one; (b) the path
      error ``position − ref_position`` [m], per axis and its norm;
    - ``task_force.png``: (a) the contact parameters λ with λ_ref dashed, (b) λ − λ_ref,
      (c) the contact force ρ [N] and (d) torque l [N·m] in the tool frame;
    - ``task_torques.png``: (a) τ, (b) τ_motion, (c) τ_force of every joint [N·m];
    - ``task_drift.png``: (a) ``gap`` [m], (b) ``axis_angle`` [rad].

    A panel whose data the source lacks (or did not record) says so instead of failing.

    Args:
        res_or_mcap_path: an ``hfmc.SimResult`` (or an object with its attributes) or the
            path of a run's MCAP log.
        out_dir: folder for the PNG files (created if missing).

    Returns:
        The paths of the files written, in the order above.
    """
    d = _normalise(res_or_mcap_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fp, ff, ft, fd = (out / name for name in TASK_FIGURE_FILES)
    return [
        _plot_task_path(d, fp),
        _plot_task_force(d, ff),
        _plot_task_torques(d, ft),
        _plot_task_drift(d, fd),
    ]
