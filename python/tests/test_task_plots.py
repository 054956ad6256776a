"""``hfmc.plot.task_figures`` (figures for any task) and ``hfmc.log`` (the MCAP reader and
the typed ``hfmc.run`` metadata).

Sources: a synthetic result of a task that is not the paper's (n = 7, m = 1, with a path
and its reference), the same with fields missing or not recorded, the paper run
``hfmc.scenarios.polish_sphere(t_end=0.2).run()`` as a result and through its saved MCAP
log, and the Rust logger's golden ``synthetic.mcap``. Each PNG is checked for its
signature, its pixel size (``FIGURE_SIZES`` × ``DPI``) and for being a drawing: decoded,
a visible share of its pixels is not background.
"""

from __future__ import annotations

import math
import struct
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import List, Tuple

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("mcap")

import hfmc  # noqa: E402
import hfmc.log as hlog  # noqa: E402
import hfmc.plot as hplot  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SYNTHETIC = REPO / "crates" / "hfmc-sim" / "tests" / "data" / "synthetic.mcap"


def png_size(path: Path) -> Tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


def ink(path: Path) -> float:
    """Share of the pixels that are not the (white) background."""
    from matplotlib.image import imread

    img = imread(str(path))[..., :3]
    return float(np.mean(np.any(img < 0.95, axis=-1)))


def check_task_pngs(paths: List[Path], out_dir: Path) -> None:
    assert [p.name for p in paths] == list(hplot.TASK_FIGURE_FILES)
    for p in paths:
        assert p.parent == out_dir and p.is_file(), p
        w, h = hplot.FIGURE_SIZES[p.name]
        assert png_size(p) == (round(w * hplot.DPI), round(h * hplot.DPI)), p
        # axes, ticks, labels and lines: a few percent of the pixels at least
        assert ink(p) > 0.01, f"{p} is (nearly) blank"


def generic_result(k: int = 300, n: int = 7, m: int = 1) -> SimpleNamespace:
    """A task that is not the paper's: 7 joints, a point on a cylinder (m = 1)."""
    t = np.linspace(0.0, 4.0, k)
    j = np.arange(1, n + 1)
    tau_motion = np.cos(np.outer(t, j))
    tau_force = 0.3 * np.sin(np.outer(t, j))
    ref = np.stack([0.5 + 0.1 * np.cos(t), 0.1 * np.sin(t), 0.3 + 0.02 * t], axis=1)
    lam_ref = np.tile(np.linspace(5.0, 15.0, m), (k, 1)) * (1 - np.exp(-3 * t))[:, None]
    return SimpleNamespace(
        t=t,
        q=np.sin(np.outer(t, j) * 0.2),
        tau=tau_motion + tau_force,
        tau_motion=tau_motion,
        tau_force=tau_force,
        lam=lam_ref + 1e-9 * np.sin(7 * t)[:, None],
        lam_ref=lam_ref,
        force=np.stack([np.zeros(k), np.zeros(k), lam_ref[:, 0]], axis=1),
        torque=np.zeros((k, 3)),
        gap=1e-8 * np.sin(5 * t),
        axis_angle=np.zeros(k),
        position=ref + 1e-6 * np.sin(3 * t)[:, None],
        ref_position=ref,
        metadata={"constraint": "point_on_surface", "constraint.surface": "cylinder",
                  "constraint.radius": "0.3"},
    )


def test_import_is_cheap() -> None:
    """``import hfmc.log`` and ``hfmc.plot`` import neither matplotlib nor mcap."""
    code = "import sys, hfmc.log, hfmc.plot; print('matplotlib' in sys.modules, 'mcap' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False False"


def test_task_figures_of_any_task(tmp_path: Path) -> None:
    res = generic_result()
    paths = hplot.task_figures(res, tmp_path)
    check_task_pngs(paths, tmp_path)
    d = hplot._normalise(res)
    assert d.position_ref is not None and not d.sphere_known  # a cylinder: no sphere drawn


def test_task_figures_with_missing_and_unrecorded_fields(tmp_path: Path) -> None:
    res = generic_result(k=40)
    for name in ("ref_position", "torque", "lam_ref", "tau_force", "axis_angle"):
        delattr(res, name)
    res.gap = np.zeros(0)  # not recorded: 0 rows
    res.position = np.zeros((0, 3))
    check_task_pngs(hplot.task_figures(res, tmp_path), tmp_path)


def test_task_figures_no_samples_is_an_error(tmp_path: Path) -> None:
    res = generic_result()
    res.t = np.zeros(0)
    with pytest.raises(ValueError):
        hplot.task_figures(res, tmp_path)


def _paper_run(t_end: float) -> object:
    return hfmc.scenarios.polish_sphere(t_end=t_end).run()


def test_task_figures_of_the_paper_run(tmp_path: Path) -> None:
    res = _paper_run(0.2)
    check_task_pngs(hplot.task_figures(res, tmp_path / "res"), tmp_path / "res")
    d = hplot._normalise(res)
    # the reference position is there (as ref_position) and the run tracks it
    assert d.position_ref is not None and d.position_ref.shape == d.position.shape
    assert np.max(np.linalg.norm(d.position - d.position_ref, axis=1)) < 1e-3
    assert d.sphere_known
    log = tmp_path / "run.mcap"
    res.save_mcap(log)  # type: ignore[attr-defined]
    check_task_pngs(hplot.task_figures(log, tmp_path / "log"), tmp_path / "log")
    check_task_pngs(hplot.task_figures(str(log), tmp_path / "str"), tmp_path / "str")
    from_log = hplot._normalise(log)
    np.testing.assert_allclose(from_log.position_ref, d.position_ref, atol=1e-9)
    np.testing.assert_allclose(from_log.lam, d.lam, atol=1e-9)
    # paper_figures is unchanged by the split: the same six files from both sources
    for src, sub in ((res, "p_res"), (log, "p_log")):
        paths = hplot.paper_figures(src, tmp_path / sub)
        assert [p.name for p in paths] == list(hplot.FIGURE_FILES)
        assert all(ink(p) > 0.01 for p in paths)


def test_run_metadata_of_the_paper_run(tmp_path: Path) -> None:
    res = _paper_run(0.05)
    meta = hlog.RunMetadata.from_mapping(res.metadata)  # type: ignore[attr-defined]
    assert meta.scenario == "polish_sphere" and meta.robot == "paper_arm" and meta.frame == "ee"
    assert meta.kp == 10.0 and meta.t_end == 0.05 and meta.rtol == 1e-6
    assert meta.kd == pytest.approx(2 * np.sqrt(10.0))
    assert meta.constraint is not None and meta.constraint.kind == "disc_on_sphere"
    center, radius = meta.sphere()  # type: ignore[misc]
    np.testing.assert_array_equal(center, [1.0, 0.0, 0.2])
    assert radius == 0.4 and meta.constraint.number("rim_radius") == 0.02
    assert meta.extra["plant_disc_mass"] == 2.0
    assert meta.get("robot") == "paper_arm" and meta.get("nope") is None
    # the log's record reads back as the same typed record
    log = tmp_path / "run.mcap"
    res.save_mcap(log)  # type: ignore[attr-defined]
    assert hlog.read_metadata(log) == meta
    d = hlog.load_mcap(log)
    assert d.run == meta and d.metadata == meta.entries
    np.testing.assert_array_equal(d.sphere_center, [1.0, 0.0, 0.2])
    assert (d.sphere_radius, d.rim_radius) == (0.4, 0.02)


def test_run_metadata_of_the_golden_log() -> None:
    """The golden log spells its contact as a call: read with ast, not matched by regex."""
    if not SYNTHETIC.is_file():
        pytest.skip(f"{SYNTHETIC} does not exist")
    meta = hlog.read_metadata(SYNTHETIC)
    assert meta.robot == "paper_arm" and meta.gamma == 0.5 and meta.hfmc_version == "0.1.0"
    assert meta.constraint == hlog.ConstraintInfo(
        "disc_on_sphere", {"center": (1, 0, 0.2), "radius": 0.4, "rim_radius": 0.02}
    )
    assert hplot.load_mcap is hlog.load_mcap
    d = hplot.load_mcap(SYNTHETIC)
    np.testing.assert_allclose(d.sphere_center, [1.0, 0.0, 0.2])
    assert d.sphere_radius == pytest.approx(0.4) and d.rim_radius == pytest.approx(0.02)


def test_metadata_values_are_parsed_not_matched() -> None:
    p = hlog.parse_value
    assert p("0.4") == 0.4 and p("20") == 20 and p("true") is True
    assert p("[1.0, 0.0, 0.2]") == [1.0, 0.0, 0.2] and p("(1, 0, 0.2)") == (1, 0, 0.2)
    assert p("inf") == float("inf") and np.isnan(p("NaN"))
    assert p("computed_torque") == "computed_torque" and p("0.1.0") == "0.1.0"
    meta = hlog.RunMetadata.from_mapping({
        "kp": "abc",  # not a number: None, and still in entries
        "gamma": "5",
        "constraint": "point_on_surface",
        "constraint.surface": "sphere",
        "constraint.center": "[0.0, 0.0, 1.0]",
        "constraint.radius": "0.5",
        "wrench": "[0.0, 0.0, 15.0, 0.0, 0.0, 0.0]",
    })
    assert meta.kp is None and meta.entries["kp"] == "abc" and meta.gamma == 5.0
    assert meta.extra == {"wrench": [0.0, 0.0, 15.0, 0.0, 0.0, 0.0]}
    center, radius = meta.sphere()  # type: ignore[misc]
    np.testing.assert_array_equal(center, [0.0, 0.0, 1.0])
    assert radius == 0.5
    # a cylinder has a radius but is no sphere
    cyl = hlog.RunMetadata.from_mapping({"constraint": "point_on_surface",
                                         "constraint.surface": "cylinder",
                                         "constraint.point": "[0.0, 0.0, 0.0]",
                                         "constraint.radius": "0.3"})
    assert cyl.sphere() is None
    assert hlog.RunMetadata.from_mapping({}) == hlog.RunMetadata()
    assert hlog.RunMetadata().sphere() is None


def test_read_metadata_of_a_cut_log(tmp_path: Path) -> None:
    """A log cut part way (no summary) still gives its record, written before any message;
    one cut inside the header gives an empty record, not an exception."""
    if not SYNTHETIC.is_file():
        pytest.skip(f"{SYNTHETIC} does not exist")
    data = SYNTHETIC.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(0.6 * len(data))])
    full = hlog.read_metadata(SYNTHETIC)
    assert full.robot == "paper_arm"
    assert hlog.read_metadata(cut) == full
    assert hlog.load_mcap(cut).run == full
    cut.write_bytes(data[:10])
    assert hlog.read_metadata(cut) == hlog.RunMetadata()


def test_task_figures_of_a_ur5_task_with_tool_and_cylinder(tmp_path: Path) -> None:
    """A task that is not the paper's, built from the pieces of issue 8: the UR5 with a point
    tool mounted by ``Robot.with_tool``, on ``PointOnSurface.cylinder``, following waypoints
    (n = 6, m = 1). Its figures come from the result and from its log; and the run equals
    the one with the tool written into the URDF and the cylinder as a Python surface (the
    same model and ψ by other routes: the same numbers up to the integrator's round-off)."""
    from conftest import example_robot

    urdf = example_robot("ur_description/urdf/ur5_robot.urdf")
    if not hasattr(hfmc, "simulate"):
        pytest.skip("hfmc has no simulate yet")
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # rpy (π, 0, 0)
    flip[:3, 3] = (0, 0, 0.08)
    robot = hfmc.Robot.from_urdf(urdf).with_tool("tool0", "tip", flip, 0.2, (0, 0, 0.04),
                                                 np.diag([1e-4, 1e-4, 2e-5]))
    cyl = hfmc.PointOnSurface.cylinder((0.45, 0.0, 0.0), (0, 1, 0), 0.1)
    pts = [(0.42, -0.05, 0.1), (0.49, 0.0, 0.1), (0.44, 0.06, 0.1)]
    seed = [0.0, -1.9, 1.9, -1.57, -1.57, 0.0]

    def run(robot: "hfmc.Robot", surface: "hfmc.PointOnSurface") -> object:
        path = hfmc.paths.waypoints(surface, pts)
        task = hfmc.Task(robot, surface, path, frame="tip", wrench=(0, 0, 5, 0, 0, 0), q_seed=seed)
        return hfmc.simulate(task, rtol=1e-9, atol=1e-9, t_end=0.6)

    res = run(robot, cyl)
    d = hplot._normalise(res)
    assert d.q.shape[1] == 6 and d.lam.shape[1] == 1
    assert np.max(np.abs(d.gap)) < 1e-6
    assert np.max(np.linalg.norm(d.position - d.position_ref, axis=1)) < 1e-5
    check_task_pngs(hplot.task_figures(res, tmp_path / "res"), tmp_path / "res")
    log = tmp_path / "ur5.mcap"
    res.save_mcap(log)  # type: ignore[attr-defined]
    check_task_pngs(hplot.task_figures(log, tmp_path / "log"), tmp_path / "log")
    meta = hlog.read_metadata(log)
    assert meta.constraint is not None and meta.constraint.parameters.get("surface") == "cylinder"
    assert meta.sphere() is None

    class PyCylinder:
        c, r = np.array([0.45, 0.0, 0.0]), 0.1

        def value(self, a):
            dd = np.asarray(a) - self.c
            return (dd[0] ** 2 + dd[2] ** 2 - self.r**2) / (2 * self.r)

        def gradient(self, a):
            dd = np.asarray(a) - self.c
            return np.array([dd[0], 0.0, dd[2]]) / self.r

        def hessian(self, a):
            return np.diag([1.0, 0.0, 1.0]) / self.r

    xml = urdf.read_text()
    tool = ('<link name="tip"><inertial><origin xyz="0 0 0.04"/><mass value="0.2"/>'
            '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="2e-5"/></inertial></link>'
            '<joint name="tip_joint" type="fixed"><parent link="tool0"/><child link="tip"/>'
            f'<origin xyz="0 0 0.08" rpy="{math.pi!r} 0 0"/></joint></robot>')
    other = hfmc.Robot.from_urdf_string(xml[: xml.rindex("</robot>")] + tool)
    twin = run(other, hfmc.PointOnSurface(PyCylinder()))
    # same dynamics to ~1e-16 (rpy (π, 0, 0) vs the exact flip differ by sin π ≈ 1.2e-16),
    # integrated at rtol = atol = 1e-9: the runs agree far inside 1e-7
    np.testing.assert_allclose(twin.q, res.q, atol=1e-7)  # type: ignore[attr-defined]
    np.testing.assert_allclose(twin.lam, res.lam, atol=1e-6)  # type: ignore[attr-defined]
