"""``hfmc.plot.animate``: a movie of the arm on its surface (mp4 through ffmpeg, gif
through Pillow), drawn with matplotlib on the Agg canvas (no pyplot, no display)."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Dict, List, Optional, Union

import numpy as np
import numpy.typing as npt

from ._errors import HfmcError, InputError

_Array = npt.NDArray[np.float64]
PathLike = Union[str, "os.PathLike[str]"]

#: File suffixes :func:`animate` writes, and the matplotlib writer of each.
WRITERS = {".mp4": "ffmpeg", ".gif": "pillow"}


class WriterUnavailableError(HfmcError, RuntimeError):
    """The movie writer a file suffix needs is not installed (``ffmpeg`` for ``.mp4``,
    Pillow for ``.gif``)."""

    __module__ = "hfmc.plot"


def _writer(suffix: str, fps: int) -> Any:
    from matplotlib import animation

    if suffix not in WRITERS:
        raise InputError(
            f"animate writes {', '.join(sorted(WRITERS))} files, got the suffix {suffix!r}"
        )
    if suffix == ".mp4":
        if not animation.FFMpegWriter.isAvailable():
            raise WriterUnavailableError(
                "an .mp4 needs ffmpeg on the PATH (matplotlib's FFMpegWriter); install it "
                "or write a .gif (Pillow)"
            )
        return animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    try:
        import PIL  # noqa: F401
    except ImportError as e:  # pragma: no cover - matplotlib depends on Pillow
        raise WriterUnavailableError("a .gif needs Pillow (pip install pillow)") from e
    if not animation.PillowWriter.isAvailable():  # pragma: no cover
        raise WriterUnavailableError("matplotlib's PillowWriter is not available")
    return animation.PillowWriter(fps=fps)


def _frame_times(t: _Array, fps: float, max_frames: int) -> List[int]:
    """Sample indices of the frames: one per 1/fps s of simulated time, at most
    ``max_frames`` (evenly spread), the first and last sample included."""
    span = float(t[-1] - t[0])
    count = int(min(max_frames, max(2, round(span * fps) + 1)))
    want = np.linspace(float(t[0]), float(t[-1]), count)
    idx = np.searchsorted(t, want).clip(0, len(t) - 1)
    return sorted(set(int(i) for i in idx))


def _chain_poses(d: SimpleNamespace, robot: Any, idx: List[int]) -> Dict[str, _Array]:
    """World ← frame (len(idx), 4, 4) of every frame of the robot at the frame samples."""
    frames = getattr(d, "_frames", None)
    if frames:
        return {name: np.asarray(p)[idx] for name, p in frames.items()}
    if robot is None or d.q is None:
        return {}
    names = [str(f) for f in robot.frame_names]
    return {
        name: np.stack([np.asarray(robot.frame_pose(d.q[i], name), dtype=float) for i in idx])
        for name in names
    }


def _links(robot: Any, names: List[str], q0: _Array) -> List[Any]:
    """(child, parent) index pairs of the frame tree, from which joints move each frame:
    a frame's parent is the latest earlier frame (frames come in depth-first order) moved
    by the most joints among those moved by no joint that does not move it. Frames moved
    by no joint hang from the first frame (the base)."""
    supports = []
    for name in names:
        jac = np.asarray(robot.frame_jacobian(q0, name), dtype=float)
        supports.append(frozenset(np.flatnonzero(np.any(np.abs(jac) > 0.0, axis=0)).tolist()))
    pairs = []
    for k in range(1, len(names)):
        best, size = 0, -1
        for g in range(k):
            if supports[g] <= supports[k] and len(supports[g]) >= size:
                best, size = g, len(supports[g])
        pairs.append((k, best))
    return pairs


def _surface(ax: Any, d: SimpleNamespace, lo: _Array, hi: _Array) -> None:
    """The task's surface from the run's metadata: sphere, plane patch or cylinder."""
    c = d.run.constraint
    color = dict(color="0.45", lw=0.6, alpha=0.6)
    if d.sphere_known:
        u, v = np.mgrid[0 : 2 * np.pi : 25j, 0 : np.pi : 13j]
        r, cc = d.sphere_radius, d.sphere_center
        ax.plot_wireframe(cc[0] + r * np.cos(u) * np.sin(v), cc[1] + r * np.sin(u) * np.sin(v),
                          cc[2] + r * np.cos(v), **color)
        return
    if c is None:
        return
    point, normal = c.vector("point"), c.vector("normal")
    axis, radius = c.vector("axis"), c.number("radius")
    mid = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo))
    if point is not None and normal is not None:
        n = normal / np.linalg.norm(normal)
        e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        centre = mid - n * np.dot(mid - point, n)
        s = np.linspace(-half, half, 9)
        a, b = np.meshgrid(s, s)
        pts = centre[:, None, None] + e1[:, None, None] * a + e2[:, None, None] * b
        ax.plot_wireframe(pts[0], pts[1], pts[2], **color)
    elif point is not None and axis is not None and radius is not None:
        u = axis / np.linalg.norm(axis)
        e1 = np.cross(u, [1.0, 0, 0] if abs(u[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)
        along = np.dot(mid - point, u)
        th, h = np.mgrid[0 : 2 * np.pi : 25j, -half : half : 7j]
        pts = (point + u * along)[:, None, None] + radius * (
            e1[:, None, None] * np.cos(th) + e2[:, None, None] * np.sin(th)
        ) + u[:, None, None] * h
        ax.plot_wireframe(pts[0], pts[1], pts[2], **color)


def animate(
    res_or_mcap_path: Any,
    path: PathLike,
    *,
    robot: Any = None,
    fps: int = 20,
    max_frames: int = 200,
    dpi: int = 80,
) -> Path:
    """Writes a movie of the run: the arm (its link frames joined base to tip, the frame
    origins marked) moving on the task's surface (sphere, plane patch or cylinder, from the
    run's metadata), the reference path dashed, the travelled path growing, the contact
    force as an arrow at the tool.

    The file type follows the suffix of ``path``: ``.mp4`` through ffmpeg
    (matplotlib's ``FFMpegWriter``), ``.gif`` through Pillow. One frame per ``1/fps`` s of
    simulated time, at most ``max_frames`` (spread evenly over the run).

    Args:
        res_or_mcap_path: an ``hfmc.SimResult`` (its ``robot`` gives the link frames) or
            the path of a run's MCAP log (its ``/tf`` gives them).
        path: the movie file (``.mp4`` or ``.gif``).
        robot: the ``hfmc.Robot`` for the link frames, when the source has none.
        fps: frames per second of simulated time (and of the movie).
        max_frames: most frames.
        dpi: resolution of the 6.4 × 4.8 in frames.

    Returns:
        The path written.

    Raises:
        InputError: another suffix, ``fps`` not a positive integer, ``max_frames`` < 2.
        WriterUnavailableError: ``.mp4`` without ffmpeg (or ``.gif`` without Pillow).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .plot import _equal_3d, _normalise

    out = Path(path)
    if not (isinstance(fps, int) and fps > 0 and max_frames >= 2):
        raise InputError(f"fps must be > 0 and max_frames ≥ 2, got {fps} and {max_frames}")
    writer = _writer(out.suffix.lower(), fps)
    d = _normalise(res_or_mcap_path)
    if robot is None:
        robot = d._robot
    t = d.t
    idx = _frame_times(t, fps, max_frames)
    poses = _chain_poses(d, robot, idx)
    pos = d.position if d.position is not None and d.position.shape[:1] == t.shape else None
    ref = d.position_ref if d.position_ref is not None and d.position_ref.shape[:1] == t.shape else None
    chain = list(poses)
    pts = [p[:, :3, 3] for p in poses.values()]
    for arr in (pos, ref):
        if arr is not None:
            pts.append(arr)
    if not pts:
        raise InputError("nothing to draw: the source has neither link frames nor a position")
    allpts = np.vstack(pts)
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)

    fig = Figure(figsize=(6.4, 4.8), dpi=dpi)
    FigureCanvasAgg(fig)
    ax: Any = fig.add_subplot(1, 1, 1, projection="3d")
    _surface(ax, d, lo, hi)
    if ref is not None:
        ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", lw=0.9, label="reference path")
    (travelled,) = ax.plot([], [], [], "-", color="tab:orange", lw=2.0, label="travelled path")
    pairs: List[Any] = []
    if chain and robot is not None and d.q is not None and not getattr(d, "_frames", None):
        pairs = _links(robot, chain, d.q[0])
    # the links: each frame joined to its parent frame (a polyline in frame order when the
    # tree is unknown), NaN-separated segments of one line
    (links,) = ax.plot([], [], [], "-", color="0.15", lw=3.0, label="links")
    (joints,) = ax.plot([], [], [], "o", color="tab:red", ms=4, label="frame origins")
    arrow: List[Any] = []
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    _equal_3d(ax, np.vstack([allpts, np.zeros((1, 3))]))
    ax.view_init(elev=20.0, azim=-60.0)
    ax.legend(loc="upper left", fontsize=7)
    title = fig.suptitle("")
    tool = d.run.get("frame")
    out.parent.mkdir(parents=True, exist_ok=True)
    with writer.saving(fig, str(out), dpi):
        for k, i in enumerate(idx):
            if chain:
                org = np.array([poses[f][k, :3, 3] for f in chain])
                if pairs:
                    gap = np.full(3, np.nan)
                    seg = np.array([p for c, pa in pairs for p in (org[pa], org[c], gap)])
                else:
                    seg = org
                links.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
                joints.set_data_3d(org[:, 0], org[:, 1], org[:, 2])
            if pos is not None:
                travelled.set_data_3d(pos[: i + 1, 0], pos[: i + 1, 1], pos[: i + 1, 2])
            for a in arrow:
                a.remove()
            arrow.clear()
            if d.force is not None and tool in poses:
                x = poses[tool][k]
                f = x[:3, :3] @ d.force[i]
                if np.linalg.norm(f) > 1e-9:
                    s = 0.01  # m per N, as in the log's /scene
                    arrow.append(ax.quiver(*x[:3, 3], *(f * s), color="tab:red", lw=1.5))
            title.set_text(f"t = {t[i]:.3f} s")
            writer.grab_frame()
    return out
