"""The 3-D scene of the MCAP log: ``/scene``, ``/robot`` and ``/joint_states``
(docs/mcap-log.md, "Scene").

Every message of these channels (and of ``/tf``) is validated with ``jsonschema`` against
Foxglove's published schema, derived from PyPI's ``foxglove-sdk`` (``foxglove_schemas``),
for the paper run, each task example (examples/*.py, re-run for 1 s) and a task on a
Python implicit surface (the meshed case). Then what they draw is checked against the
record: the surface primitive of each kind, the force arrow (at the tool, along the world
force, 0.01 m/N), the paths, the 50 Hz decimation, the joint states against
``/hfmc/state``, the robot's frames against ``/tf`` and the embedded mesh files. Last, a
10 s run's log at the default output rate (zstd chunks) stays under 20 MB (its size is
printed).
"""

from __future__ import annotations

import base64
import json
import os
import runpy
import sys
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np
import pytest

pytest.importorskip("mcap")
jsonschema = pytest.importorskip("jsonschema")
pytest.importorskip("foxglove")
pytest.importorskip("google.protobuf")

import hfmc  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from foxglove_schemas import json_schema  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"
RUST_SCHEMAS = REPO / "crates" / "hfmc-sim" / "src" / "log" / "foxglove"
SCENE_TOPICS = {
    "/scene": "foxglove.SceneUpdate",
    "/robot": "foxglove.SceneUpdate",
    "/joint_states": "foxglove.JointStates",
    "/tf": "foxglove.FrameTransforms",
}


def read_log(path: Path) -> Tuple[Dict[str, List[Tuple[int, Any]]], Dict[str, str]]:
    """Messages by topic ((log time, decoded JSON)) and each topic's schema name."""
    from mcap.reader import make_reader

    by_topic: Dict[str, List[Tuple[int, Any]]] = {}
    schema_of: Dict[str, str] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            by_topic.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
            schema_of[channel.topic] = schema.name
    return by_topic, schema_of


_VALIDATORS: Dict[str, Any] = {}


def validate(schema_name: str, message: Any) -> None:
    if schema_name not in _VALIDATORS:
        schema = json_schema(schema_name.split(".", 1)[1])
        _VALIDATORS[schema_name] = jsonschema.Draft202012Validator(schema)
    errors = sorted(_VALIDATORS[schema_name].iter_errors(message), key=lambda e: list(e.path))
    assert not errors, f"{schema_name}: " + "; ".join(
        f"{list(e.path)}: {e.message[:200]}" for e in errors[:5]
    )


def check_log(path: Path, res: Any, robot: Any) -> Dict[str, List[Tuple[int, Any]]]:
    """Validates every scene message and checks what the log draws against `res`."""
    by_topic, schema_of = read_log(path)
    for topic, name in SCENE_TOPICS.items():
        assert schema_of.get(topic) == name, (topic, schema_of.get(topic))
        for _t, msg in by_topic[topic]:
            validate(name, msg)
    k = len(res.t)
    times = [round(t * 1e9) for t in res.t]
    # /joint_states: every sample, the robot's joints, q, q̇ and τ of the record
    js = by_topic["/joint_states"]
    assert [t for t, _ in js] == times
    names = list(robot.joint_names)
    for i in (0, k // 2, k - 1):
        joints = js[i][1]["joints"]
        assert [j["name"] for j in joints] == names
        assert [j["position"] for j in joints] == list(res.q[i])
        assert [j["velocity"] for j in joints] == list(res.qd[i])
        assert [j["effort"] for j in joints] == list(res.tau[i])
    # /robot: once, every entity locked to a /tf frame
    robot_msgs = by_topic["/robot"]
    assert len(robot_msgs) == 1 and robot_msgs[0][0] == times[0]
    tf_frames = {tr["child_frame_id"] for tr in by_topic["/tf"][0][1]["transforms"]} | {"world"}
    entities = robot_msgs[0][1]["entities"]
    assert entities, "the robot is drawn"
    for e in entities:
        assert e["frame_locked"] is True
        assert e["frame_id"] in tf_frames, e["frame_id"]
        assert e["lifetime"] == {"sec": 0, "nsec": 0}
    # /scene: at most 50 Hz, the first and the last sample
    scene = by_topic["/scene"]
    st = [t for t, _ in scene]
    assert st[0] == times[0] and st[-1] == times[-1]
    gaps = np.diff(st[:-1]) * 1e-9
    assert np.all(gaps >= 0.02 - 1e-9), gaps.min()
    assert len(scene) <= (res.t[-1] - res.t[0]) / 0.02 + 2
    # every message draws the travelled path up to its time and the force arrow
    for t_ns, msg in scene:
        ents = {e["id"]: e for e in msg["entities"]}
        i = times.index(t_ns)
        line = ents["travelled_path"]["lines"][0]
        last = line["points"][-1]
        # 1 µm: the scene's display rounding (SCENE_ROUNDING)
        assert np.allclose([last["x"], last["y"], last["z"]], res.position[i], atol=1e-6 + 1e-12)
        arrows = ents["contact_force"]["arrows"]
        # no arrow for no force (a ramp starts at 0 N)
        assert len(arrows) == (np.linalg.norm(res.force[i]) > 1e-9)
        if not arrows:
            continue
        a = arrows[0]
        length = a["shaft_length"] + a["head_length"]
        assert abs(length - 0.01 * np.linalg.norm(res.force[i])) < 1e-12
    # the first message carries the static entities: surface and reference path
    first = {e["id"]: e for e in scene[0][1]["entities"]}
    ref = first["reference_path"]["lines"][0]["points"]
    assert len(ref) <= 200
    assert np.allclose([ref[0]["x"], ref[0]["y"], ref[0]["z"]], res.ref_position[0], atol=1e-6 + 1e-12)
    assert np.allclose([ref[-1]["x"], ref[-1]["y"], ref[-1]["z"]], res.ref_position[-1], atol=1e-6 + 1e-12)
    return by_topic


def world_force_arrow_matches(by_topic: Dict[str, Any], res: Any, tool: str) -> None:
    """The arrow sits at the tool frame's origin and points along R ρ."""
    import hfmc.log as hlog

    tf = by_topic["/tf"]
    scene = by_topic["/scene"]
    times = [round(t * 1e9) for t in res.t]
    for t_ns, msg in scene[:: max(1, len(scene) // 5)]:
        i = times.index(t_ns)
        poses = hlog._world_poses(tf[i][1]["transforms"])
        x = poses[tool]
        arrows = {e["id"]: e for e in msg["entities"]}["contact_force"]["arrows"]
        if not arrows:
            continue
        a = arrows[0]
        p = a["pose"]["position"]
        assert np.allclose([p["x"], p["y"], p["z"]], x[:3, 3], atol=1e-9)
        q = a["pose"]["orientation"]
        qx, qy, qz, qw = q["x"], q["y"], q["z"], q["w"]
        # the arrow's +x axis: first column of R(q)
        ax = np.array([1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy)])
        f = x[:3, :3] @ res.force[i]
        assert np.allclose(ax, f / np.linalg.norm(f), atol=1e-9)


def run_example(name: str) -> Dict[str, Any]:
    """The example's globals (its `task`, `robot`, `res`), run without arguments (an
    argument would be a file to save the log to)."""
    old_path, old_argv = sys.path[:], sys.argv[:]
    sys.path.insert(0, str(EXAMPLES))
    sys.argv = [str(EXAMPLES / name)]
    try:
        return runpy.run_path(str(EXAMPLES / name), run_name="example")
    finally:
        sys.path[:], sys.argv[:] = old_path, old_argv


@pytest.fixture(scope="module")
def robots() -> Path:
    d = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    if d is None:
        pytest.skip("EXAMPLE_ROBOT_DATA_DIR is not set")
    return Path(d)


def test_embedded_schemas_are_the_published_ones() -> None:
    for name in ("SceneUpdate", "JointStates", "FrameTransforms"):
        shipped = json.loads((RUST_SCHEMAS / f"{name}.json").read_text())
        assert shipped == json_schema(name), f"{name}: regenerate with foxglove_schemas.py"
    # the validator is not vacuous: a wrong field, a wrong type, a missing field fail
    good = {"timestamp": {"sec": 0, "nsec": 1}, "joints": [{"name": "a", "position": 1.0}]}
    validate("foxglove.JointStates", good)
    for bad in (
        {**good, "extra": 1},
        {"timestamp": {"sec": 0, "nsec": 1}},
        {"timestamp": {"sec": 0, "nsec": 2e9}, "joints": []},
        {"timestamp": {"sec": 0, "nsec": 1}, "joints": [{"name": "a", "position": "1"}]},
    ):
        with pytest.raises(AssertionError):
            validate("foxglove.JointStates", bad)


def test_paper_run_draws_its_sphere(tmp_path: Path) -> None:
    from hfmc.scenarios import polish_sphere

    res = polish_sphere(t_end=0.3).run()
    path = tmp_path / "paper.mcap"
    res.save_mcap(str(path))
    by_topic = check_log(path, res, hfmc.Robot.paper_arm())
    first = {e["id"]: e for e in by_topic["/scene"][0][1]["entities"]}
    (sphere,) = first["surface"]["spheres"]
    c = sphere["pose"]["position"]
    assert [c["x"], c["y"], c["z"]] == [1.0, 0.0, 0.2]
    assert sphere["size"] == {"x": 0.8, "y": 0.8, "z": 0.8}
    # the paper arm has no visuals: a stick figure, and the disc on the tool frame
    robot = by_topic["/robot"][0][1]["entities"]
    assert sum(len(e["spheres"]) for e in robot) == 6
    assert any(e["cylinders"] and e["frame_id"] == res_tool(res) for e in robot)
    world_force_arrow_matches(by_topic, res, res_tool(res))


def res_tool(res: Any) -> str:
    return dict(res.metadata)["frame"]


@pytest.mark.parametrize(
    "example, surface",
    [("ur5_raster.py", "cubes"), ("panda_sphere.py", "spheres"), ("cylinder_point.py", "cylinders")],
)
def test_every_example_draws_its_task(robots: Path, tmp_path: Path, example: str, surface: str) -> None:
    g = run_example(example)
    task = g["task"]
    res = hfmc.simulate(task, t_end=1.0, output_dt=0.005)
    path = tmp_path / "run.mcap"
    res.save_mcap(str(path))
    by_topic = check_log(path, res, g["robot"])
    first = {e["id"]: e for e in by_topic["/scene"][0][1]["entities"]}
    prims = first["surface"]
    assert len(prims[surface]) == 1, {k: len(v) for k, v in prims.items() if isinstance(v, list)}
    world_force_arrow_matches(by_topic, res, res_tool(res))
    # URDF meshes are embedded with their media type and bytes (up to 32 MiB of files,
    # MESH_EMBED_BUDGET): the UR5's 6.7 MB and the Panda's 10.6 MB of COLLADA all are
    models = [m for e in by_topic["/robot"][0][1]["entities"] for m in e["models"]]
    assert len(models) >= 7
    embedded = 0
    for m in models:
        assert m["media_type"] == "model/vnd.collada+xml"
        assert m["url"] == "", "embedded, not linked by file:// URL"
        data = base64.b64decode(m["data"])
        assert data.lstrip().startswith(b"<?xml")
        embedded += len(data)
    assert {"ur5_raster.py": 6.0e6, "panda_sphere.py": 10.0e6}.get(example, 0) < embedded <= 32 << 20
    if surface == "cylinders":
        (cyl,) = prims["cylinders"]
        assert cyl["size"]["x"] == cyl["size"]["y"] == 0.2


class Cylinder:
    """ψ = |P (a − p)|² − r² (axis y): a Python surface, so the log has to mesh it."""

    def __init__(self) -> None:
        self.p = np.array([0.45, 0.0, 0.0])
        self.r = 0.1

    def value(self, a):  # type: ignore[no-untyped-def]
        d = np.asarray(a) - self.p
        return float(d[0] ** 2 + d[2] ** 2 - self.r**2)

    def gradient(self, a):  # type: ignore[no-untyped-def]
        d = np.asarray(a) - self.p
        return np.array([2 * d[0], 0.0, 2 * d[2]])

    def hessian(self, a):  # type: ignore[no-untyped-def]
        return np.diag([2.0, 0.0, 2.0])


def test_an_implicit_python_surface_is_meshed(robots: Path, tmp_path: Path) -> None:
    g = run_example("cylinder_point.py")
    surface = hfmc.PointOnSurface(Cylinder())
    path_ = hfmc.paths.waypoints(surface, [(0.42, -0.05, 0.1), (0.49, 0.0, 0.1), (0.44, 0.06, 0.1)])
    task = hfmc.Task(g["robot"], surface, path_, frame="tip", wrench=(0, 0, 5, 0, 0, 0),
                     q_seed=[0.0, -1.9, 1.9, -1.57, -1.57, 0.0])
    res = hfmc.simulate(task, t_end=0.5, output_dt=0.005)
    path = tmp_path / "mesh.mcap"
    res.save_mcap(str(path))
    by_topic = check_log(path, res, g["robot"])
    scene = by_topic["/scene"]
    first = {e["id"]: e for e in scene[0][1]["entities"]}
    (tri,) = first["surface"]["triangles"]
    pts = np.array([[p["x"], p["y"], p["z"]] for p in tri["points"]])
    idx = tri["indices"]
    assert len(idx) % 3 == 0 and len(idx) >= 300 and max(idx) < len(pts)
    # every vertex on the cylinder: the cut of a grid edge of at most √3 h, h = box/32, is
    # within (√3 h)²/(8 r) of the surface (the chord error of the linear cut)
    radial = np.hypot(pts[:, 0] - 0.45, pts[:, 2])
    box = 2 * 0.25 * 0.11 + 0.11  # the path box grown by 25 % a side (at least 0.05 m)
    h = max(box, 0.11 + 0.1) / 32
    assert np.max(np.abs(radial - 0.1)) < 3 * h * h / (8 * 0.1) + 1e-6
    # the mesh is a keyframe entity: in the first message, then about once a second
    with_surface = [t for t, m in scene if any(e["id"] == "surface" for e in m["entities"])]
    assert with_surface[0] == scene[0][0]
    assert len(with_surface) <= 0.5 / 1.0 + 1


def test_a_10_s_run_log_stays_under_20_mb(robots: Path, tmp_path: Path) -> None:
    """At the default output rate (1 ms: 10 001 samples) and the default zstd chunks."""
    from mcap.reader import make_reader

    g = run_example("ur5_raster.py")
    res = hfmc.simulate(g["task"], t_end=10.0)
    assert len(res.t) == 10001
    path = tmp_path / "ur5_10s.mcap"
    res.save_mcap(str(path))
    size = path.stat().st_size
    print(f"\n10 s UR5 raster log (output_dt = 1 ms, zstd, meshes embedded): {size / 1e6:.2f} MB")
    assert size < 20e6
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
    by_topic, _ = read_log(path)
    assert len(by_topic["/scene"]) == 501  # 50 Hz over 10 s, both ends
    assert len(by_topic["/hfmc/state"]) == len(by_topic["/joint_states"]) == 10001
