"""Reading a run's MCAP log (``docs/mcap-log.md``) and its ``hfmc.run`` metadata.

- :func:`load_mcap` reads every channel of a log into numpy arrays named as the attributes
  of ``hfmc.SimResult``, so that the plots take a log or a result alike;
- :class:`RunMetadata` is the ``hfmc.run`` record (or ``SimResult.metadata``) as a typed
  record: each value is parsed once, by :func:`parse_value` (JSON, Python literals), and
  the contact by :class:`ConstraintInfo` — nothing is matched by regular expressions;
- :func:`read_metadata` reads that record alone.

The ``mcap`` package is imported only when a file is read, so ``import hfmc.log`` is cheap.
A log's chunks are zstd compressed by default (``SimResult.save_mcap``), which ``mcap``
reads with ``zstandard`` (lz4 chunks with ``lz4``; both are dependencies of ``hfmc``);
without the package a read raises ``ImportError`` naming it.
"""

from __future__ import annotations

import ast
import json
import math
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__all__ = [
    "METADATA_NAME",
    "ConstraintInfo",
    "LogEvent",
    "RunMetadata",
    "load_mcap",
    "parse_value",
    "read_metadata",
]

PathLike = Union[str, "os.PathLike[str]"]
_Array = npt.NDArray[np.float64]

#: Name of the MCAP metadata record that holds a run's parameters.
METADATA_NAME = "hfmc.run"


# --------------------------------------------------------------------------------------
# The run's metadata as a typed record
# --------------------------------------------------------------------------------------


def parse_value(text: str) -> Any:
    """One metadata value as the number, list or string it spells.

    Tried in order: JSON (``"0.4"`` → 0.4, ``"[1.0, 0.0, 0.2]"`` → [1.0, 0.0, 0.2],
    ``"true"`` → True), a Python literal (``"(1, 0, 0.2)"`` → (1, 0, 0.2)), Rust's spelling
    of the non-finite floats (``"inf"``, ``"-inf"``, ``"NaN"``); anything else is the string
    itself.
    """
    s = text.strip()
    try:
        return json.loads(s)
    except ValueError:
        pass
    try:
        return ast.literal_eval(s)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        pass
    if s.lower() in ("inf", "+inf", "-inf", "nan"):
        return float(s)
    return text


def _snake(name: str) -> str:
    """``DiscOnSphere`` → ``disc_on_sphere`` (a name already in snake case is kept)."""
    out: List[str] = []
    for i, ch in enumerate(name):
        if ch.isupper():
            if i > 0 and out[-1] != "_":
                out.append("_")
            out.append(ch.lower())
        else:
            out.append(ch)
    return "".join(out)


def _float(x: Any) -> Optional[float]:
    if isinstance(x, bool):
        return None
    if isinstance(x, (int, float)):
        return float(x)
    return None


def _vec3(x: Any) -> Optional[_Array]:
    if isinstance(x, (list, tuple)) and len(x) == 3 and all(_float(v) is not None for v in x):
        return np.array([float(v) for v in x])
    return None


@dataclass(frozen=True)
class LogEvent:
    """One message of ``/hfmc/events`` (a run with a plant, ``docs/mcap-log.md``).

    ``kind`` is ``"lift_off"``, ``"touch_down"`` (with ``normal_rate_before`` and
    ``normal_rate_after``, m/s) or ``"mode"`` (a change of the force law's mode, with
    ``from_mode`` and ``to_mode``: ``"contact"`` or ``"approach"``); ``t`` in s.
    """

    t: float
    kind: str
    normal_rate_before: Optional[float] = None
    normal_rate_after: Optional[float] = None
    from_mode: Optional[str] = None
    to_mode: Optional[str] = None

    @classmethod
    def from_message(cls, msg: Mapping[str, Any]) -> "LogEvent":
        """From the decoded JSON of one ``/hfmc/events`` message."""
        return cls(
            t=float(msg["t"]),
            kind=str(msg["kind"]),
            normal_rate_before=_float(msg.get("normal_rate_before")),
            normal_rate_after=_float(msg.get("normal_rate_after")),
            from_mode=msg.get("from"),
            to_mode=msg.get("to"),
        )


@dataclass(frozen=True)
class ConstraintInfo:
    """The contact a run used: its kind and its parameters, parsed.

    ``kind`` is the constraint's name as hfmc's constraints give it (``"disc_on_sphere"``,
    ``"disc_on_plane"``, ``"point_on_surface"``, or a user constraint's name); a call
    spelling such as ``DiscOnSphere(center=(1, 0, 0.2), radius=0.4)`` is read with
    :mod:`ast` into ``kind = "disc_on_sphere"`` and its keyword arguments. ``parameters``
    maps each parameter to its parsed value (``center`` → [1.0, 0.0, 0.2]).
    """

    kind: str
    parameters: Dict[str, Any] = field(default_factory=dict)

    @classmethod
    def parse(cls, spelled: str, parameters: Optional[Mapping[str, str]] = None) -> "ConstraintInfo":
        """From the ``constraint`` value and the ``constraint.<name>`` values (as strings)."""
        params: Dict[str, Any] = {}
        kind = spelled.strip()
        try:
            node = ast.parse(kind, mode="eval").body
        except SyntaxError:
            node = None
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            kind = _snake(node.func.id)
            for kw in node.keywords:
                if kw.arg is None:
                    continue
                try:
                    params[kw.arg] = ast.literal_eval(kw.value)
                except ValueError:
                    params[kw.arg] = ast.unparse(kw.value)
        for key, value in (parameters or {}).items():
            params[key] = parse_value(value)
        return cls(kind=kind, parameters=params)

    def vector(self, name: str) -> Optional[_Array]:
        """Parameter ``name`` as a (3,) array, if it is three numbers."""
        return _vec3(self.parameters.get(name))

    def number(self, name: str) -> Optional[float]:
        """Parameter ``name`` as a float, if it is a number."""
        return _float(self.parameters.get(name))

    def sphere(self) -> Optional[Tuple[_Array, float]]:
        """(centre, radius) if the contact is on a sphere (a disc on a sphere, or a point on
        ``PointOnSurface.sphere``), else None."""
        on_sphere = self.kind == "disc_on_sphere" or (
            self.kind == "point_on_surface" and self.parameters.get("surface") == "sphere"
        )
        center, radius = self.vector("center"), self.number("radius")
        if on_sphere and center is not None and radius is not None:
            return center, radius
        return None


# The keys of ``hfmc.run`` read into typed fields (every other key goes to ``extra``).
_STR_KEYS = ("scenario", "hfmc_version", "robot", "frame", "controller", "force_law", "integrator")
_FLOAT_KEYS = (
    "kp",
    "kd",
    "normal_force",
    "partition_dt",
    "rtol",
    "atol",
    "gamma",
    "t_end",
    "output_dt",
)


@dataclass(frozen=True)
class RunMetadata:
    """The ``hfmc.run`` record of a log (or ``SimResult.metadata``), typed.

    Each field is None when the record does not give it (or gives something that is not of
    its type: the text is still in ``entries``). ``constraint`` gathers the
    ``constraint`` and ``constraint.<name>`` keys; ``extra`` holds every other key with its
    value parsed by :func:`parse_value`; ``entries`` the record as written (strings).
    """

    entries: Dict[str, str] = field(default_factory=dict)
    scenario: Optional[str] = None
    hfmc_version: Optional[str] = None
    robot: Optional[str] = None
    frame: Optional[str] = None
    controller: Optional[str] = None
    force_law: Optional[str] = None
    integrator: Optional[str] = None
    kp: Optional[float] = None
    kd: Optional[float] = None
    normal_force: Optional[float] = None
    partition_dt: Optional[float] = None
    rtol: Optional[float] = None
    atol: Optional[float] = None
    gamma: Optional[float] = None
    t_end: Optional[float] = None
    output_dt: Optional[float] = None
    constraint: Optional[ConstraintInfo] = None
    extra: Dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_mapping(cls, entries: Mapping[str, str]) -> "RunMetadata":
        """Parse a record given as {key: value text}."""
        raw = {str(k): str(v) for k, v in entries.items()}
        typed: Dict[str, Any] = {}
        extra: Dict[str, Any] = {}
        constraint_params: Dict[str, str] = {}
        for key, text in raw.items():
            if key in _STR_KEYS:
                typed[key] = text
            elif key in _FLOAT_KEYS:
                typed[key] = _float(parse_value(text))
            elif key.startswith("constraint."):
                constraint_params[key[len("constraint."):]] = text
            elif key != "constraint":
                extra[key] = parse_value(text)
        constraint = None
        if "constraint" in raw or constraint_params:
            constraint = ConstraintInfo.parse(raw.get("constraint", ""), constraint_params)
        return cls(entries=raw, constraint=constraint, extra=extra, **typed)

    def get(self, key: str, default: Optional[str] = None) -> Optional[str]:
        """The value of ``key`` as written (a string), or ``default``."""
        return self.entries.get(key, default)

    def sphere(self) -> Optional[Tuple[_Array, float]]:
        """(centre, radius) of the run's sphere, if its contact is on one."""
        return self.constraint.sphere() if self.constraint is not None else None


def read_metadata(path: PathLike) -> RunMetadata:
    """The ``hfmc.run`` record of a log (empty if there is none).

    A complete log is read through its summary; one that a run aborted part way (no
    summary) is streamed from the start, where the record is written before any message.
    """
    from mcap.exceptions import UnsupportedCompressionError
    from mcap.reader import NonSeekingReader, make_reader

    try:
        with open(path, "rb") as f:
            for rec in make_reader(f).iter_metadata():
                if rec.name == METADATA_NAME:
                    return RunMetadata.from_mapping(dict(rec.metadata))
        return RunMetadata()
    except UnsupportedCompressionError as e:
        raise _missing_decompressor(path, e) from e
    except Exception:  # noqa: BLE001 - truncated log without a summary: stream it
        pass
    try:
        with open(path, "rb") as f:
            for rec in NonSeekingReader(f).iter_metadata():
                if rec.name == METADATA_NAME:
                    return RunMetadata.from_mapping(dict(rec.metadata))
    except UnsupportedCompressionError as e:
        raise _missing_decompressor(path, e) from e
    except Exception:  # noqa: BLE001 - the cut
        pass
    return RunMetadata()


def _missing_decompressor(path: PathLike, e: Exception) -> ImportError:
    """The error for a log whose chunks need a package that is not installed (mcap says
    ``unsupported compression type zstandard`` or ``… lz4``)."""
    package = str(e).rsplit(" ", 1)[-1]
    return ImportError(
        f"{os.fspath(path)}: its chunks are compressed and reading them needs the "
        f"{package!r} package (a dependency of hfmc: pip install {package})"
    )


# --------------------------------------------------------------------------------------
# The channels
# --------------------------------------------------------------------------------------


def _iter_json_messages(path: Path) -> Iterator[Tuple[str, int, Dict[str, Any]]]:
    """(topic, log time [ns], decoded JSON) of every message of an MCAP file.

    A complete log is read with the seeking reader; one that a run aborted part way (no
    summary, no footer) is streamed, yielding every message of every complete chunk.
    """
    from mcap.exceptions import UnsupportedCompressionError
    from mcap.reader import NonSeekingReader, make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            msgs = [
                (ch.topic, int(msg.log_time), json.loads(msg.data))
                for _sch, ch, msg in reader.iter_messages(log_time_order=True)
            ]
    except UnsupportedCompressionError as e:
        raise _missing_decompressor(path, e) from e
    except Exception:  # noqa: BLE001 - a truncated log: stream what is there
        msgs = []
        with open(path, "rb") as f:
            try:
                stream = NonSeekingReader(f)
                for _sch, ch, msg in stream.iter_messages(log_time_order=False):
                    msgs.append((ch.topic, int(msg.log_time), json.loads(msg.data)))
            except UnsupportedCompressionError as e:
                raise _missing_decompressor(path, e) from e
            except (struct.error, Exception):  # noqa: BLE001 - the cut
                pass
        msgs.sort(key=lambda m: m[1])
    yield from msgs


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


def load_mcap(path: PathLike) -> SimpleNamespace:
    """Read a run's MCAP log (``docs/mcap-log.md``) into numpy arrays.

    Returns a ``SimpleNamespace`` with the attributes of ``hfmc.SimResult`` — ``t`` (k,);
    ``q``, ``qd``, ``q_ref``, ``qd_ref``, ``qdd_ref``, ``tau``, ``tau_motion``, ``tau_force``
    (k, n); ``lam``, ``lam_ref`` (k, m); ``force``, ``torque``, ``omega``, ``position``,
    ``position_ref`` (k, 3) (also as ``ref_position``); ``rotation_ref`` (k, 3, 3);
    ``twist_ref`` (k, 6); ``gap``, ``axis_angle``, ``cone_margin`` (k,); ``e_u``, ``ed_u``
    (k, f); ``step``, ``order``, ``rhs_evals``, ``rejected`` (k,); ``stats`` (dict: steps,
    rejected, rhs_evals) — and besides: ``frames`` (dict: frame name → (k, 4, 4) world ←
    frame transforms from ``/tf``), for a run with a plant ``contact_state``, ``force_mode``
    (k,) uint8, ``measured_wrench`` (k, 6), ``tau_applied`` (k, n), ``friction_force``
    (k, 3) (None without them) and ``events`` (a list of :class:`LogEvent`, in time order;
    empty without ``/hfmc/events``), ``metadata`` (the ``hfmc.run`` record as written,
    {key: text}), ``run`` (the same as a :class:`RunMetadata`) and ``sphere_center``,
    ``sphere_radius``, ``rim_radius`` when the run's contact is on a sphere. A channel the
    log lacks is None.

    Samples are the log times of ``/hfmc/state``; a value that another channel lacks at
    one of them (a log cut short) is NaN. A log that a run aborted part way is read up to
    its last complete chunk.
    """
    path = Path(path)
    by_topic: Dict[str, Dict[int, Dict[str, Any]]] = {}
    events: List[LogEvent] = []
    for topic, log_time, data in _iter_json_messages(path):
        if topic == "/hfmc/events":
            # several events may share a time: kept as a list, in file order
            events.append(LogEvent.from_message(data))
            continue
        by_topic.setdefault(topic, {})[log_time] = data
    state = by_topic.get("/hfmc/state", {})
    if not state:
        # No state channel: take the times of whatever channel there is.
        times = sorted({lt for msgs in by_topic.values() for lt in msgs})
    else:
        times = sorted(state)
    k = len(times)

    def column(topic: str, name: str, shape: Tuple[int, ...] = ()) -> Optional[_Array]:
        msgs = by_topic.get(topic, {})
        # null (the cone margin in flight) reads as NaN
        first = next((m[name] for m in msgs.values() if m.get(name) is not None), None)
        if first is None:
            return None
        width = np.asarray(first, dtype=float).shape
        out = np.full((k,) + width, np.nan)
        for i, lt in enumerate(times):
            m = msgs.get(lt)
            if m is not None and m.get(name) is not None:
                out[i] = np.asarray(m[name], dtype=float)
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
    ns.ref_position = ns.position_ref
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
    # a run with a plant: None in a log without them
    ns.tau_applied = column("/hfmc/torque", "applied")
    ns.measured_wrench = column("/hfmc/contact", "measured_wrench")
    ns.friction_force = column("/hfmc/contact", "friction")

    def codes(name: str) -> Optional[npt.NDArray[np.uint8]]:
        col = column("/hfmc/contact", name)
        if col is None or not np.isfinite(col).all():
            return None
        return col.astype(np.uint8)

    ns.contact_state = codes("state")
    ns.force_mode = codes("force_mode")
    events.sort(key=lambda e: e.t)
    ns.events = events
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

    run = read_metadata(path)
    ns.run = run
    ns.metadata = dict(run.entries)
    sphere = run.sphere()
    if sphere is not None:
        ns.sphere_center, ns.sphere_radius = sphere
    rim = run.constraint.number("rim_radius") if run.constraint is not None else None
    if rim is not None:
        ns.rim_radius = rim
    return ns
