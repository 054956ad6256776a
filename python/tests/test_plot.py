"""``hfmc.plot``: the paper's Figures 2–6 and the arm on the sphere as PNG files.

Three sources go through the same plotting code:

* a synthetic ``SimResult``-like ``SimpleNamespace`` (k = 200, n = 6, m = 3), with and
  without ``position`` (without: the disc's path comes from the link frames that
  ``hfmc.Robot.paper_arm()`` computes from ``q``), and with some fields missing (the
  panels say so instead of failing);
* the synthetic MCAP log ``crates/hfmc-sim/tests/data/synthetic.mcap`` of the Rust logger
  (4 samples, n = 6, m = 3), read by ``hfmc.plot.load_mcap``; also cut short;
* a real short run, ``hfmc.scenarios.polish_sphere(t_end=0.2).run()`` (skipped while
  ``hfmc`` has no ``scenarios``), as a result and through its saved log.

Each PNG is checked for its signature, a non-trivial size and the pixel size that
``FIGURE_SIZES`` × ``DPI`` gives.
"""

from __future__ import annotations

import io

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
import hfmc.plot as hplot  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SYNTHETIC = REPO / "crates" / "hfmc-sim" / "tests" / "data" / "synthetic.mcap"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> Tuple[int, int]:
    """(width, height) of a PNG from its IHDR chunk; asserts the file is a PNG."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert head[12:16] == b"IHDR"
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


def check_pngs(paths: List[Path], out_dir: Path) -> None:
    """The six files of paper_figures, in order, each a PNG of the expected pixel size."""
    assert [p.name for p in paths] == list(hplot.FIGURE_FILES)
    for p in paths:
        assert p.parent == out_dir
        assert p.is_file(), p
        assert p.stat().st_size > 10_000, f"{p} is suspiciously small"
        w, h = hplot.FIGURE_SIZES[p.name]
        assert png_size(p) == (round(w * hplot.DPI), round(h * hplot.DPI)), p


def synthetic_result(k: int = 200, n: int = 6, m: int = 3, position: bool = True) -> SimpleNamespace:
    """A SimResult-like namespace with plausible signals of the polishing run's shape."""
    t = np.linspace(0.0, 3.0, k)
    f = n - m
    rng = np.random.default_rng(0)
    q_ref = np.array([0.0, -1.05, 1.06, 0.3, 0.2, 0.1]) + 0.3 * np.sin(
        np.outer(t, np.arange(1, n + 1)) * 0.7
    )
    q = q_ref + 1e-3 * rng.standard_normal((k, n))
    tau_motion = np.cos(np.outer(t, np.arange(1, n + 1)))
    tau_force = 0.5 * np.sin(np.outer(t, np.arange(1, n + 1)))
    lam_ref = np.tile([20.0, 0.0, 0.0], (k, 1))
    a = math.sqrt(10.0)
    omega3 = 20 * math.pi * (1.0 - (1.0 - a * t) * np.exp(-a * t))
    ns = SimpleNamespace(
        t=t,
        q=q,
        qd=np.gradient(q, t, axis=0),
        q_ref=q_ref,
        tau=tau_motion + tau_force,
        tau_motion=tau_motion,
        tau_force=tau_force,
        lam=lam_ref.copy(),
        lam_ref=lam_ref,
        force=np.tile([0.0, 0.0, 20.0], (k, 1)),
        torque=np.zeros((k, 3)),
        gap=1e-7 * np.sin(5 * t),
        axis_angle=1e-7 * np.abs(np.cos(3 * t)),
        omega=np.stack([0.1 * np.sin(t), 0.1 * np.cos(t), omega3], axis=1),
        e_u=1e-3 * np.ones((k, f)),
        ed_u=1e-3 * np.ones((k, f)),
        stats={"steps": 100, "rejected": 1, "rhs_evals": 250, "wall_s": 0.01},
    )
    if position:
        # Three great-circle arcs on the paper's sphere: top -> a0 - r ex -> a0 - r ey -> top.
        a0, r = np.array([1.0, 0.0, 0.2]), 0.4
        s = np.pi / 2 * (t % 1.0)
        arc = np.minimum(t.astype(int), 2)
        ex, ey, ez = np.eye(3)
        starts, ends = (ez, -ex, -ey), (-ex, -ey, ez)
        dirs = np.array(
            [np.cos(si) * starts[j] + np.sin(si) * ends[j] for si, j in zip(s, arc)]
        )
        ns.position = a0 + r * dirs
    return ns


def test_import_is_cheap() -> None:
    """``import hfmc.plot`` does not import matplotlib (it is imported to draw)."""
    code = "import sys, hfmc.plot; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_paper_figures_from_result(tmp_path: Path) -> None:
    res = synthetic_result()
    paths = hplot.paper_figures(res, tmp_path)
    check_pngs(paths, tmp_path)


def test_paper_figures_without_position(tmp_path: Path) -> None:
    """No ``position``: the path comes from the frames of the paper arm's model at ``q``."""
    res = synthetic_result(position=False)
    d = hplot._normalise(res)
    assert d.position is not None and d.position.shape == (200, 3)
    ee = np.stack([hfmc.Robot.paper_arm().frame_pose(qi, "ee")[:3, 3] for qi in res.q[:3]])
    np.testing.assert_allclose(d.position[:3], ee, atol=1e-12)
    check_pngs(hplot.paper_figures(res, tmp_path), tmp_path)


def test_paper_figures_missing_fields(tmp_path: Path) -> None:
    """Fields a result lacks leave a note in their panel, not an exception."""
    res = synthetic_result(k=50)
    for name in ("omega", "torque", "tau_force", "axis_angle"):
        delattr(res, name)
    res.q = res.q[:, :4]  # no model fits: no frames, no arm, still a picture
    del res.position
    check_pngs(hplot.paper_figures(res, tmp_path), tmp_path)


def test_arm_on_sphere(tmp_path: Path) -> None:
    out = hplot.arm_on_sphere(synthetic_result(), tmp_path / "sub" / "arm_t0.png", t=0.0)
    assert out == tmp_path / "sub" / "arm_t0.png"
    w, h = hplot.FIGURE_SIZES["arm.png"]
    assert png_size(out) == (w * hplot.DPI, h * hplot.DPI)


def test_no_samples_is_an_error(tmp_path: Path) -> None:
    res = synthetic_result()
    res.t = np.zeros(0)
    with pytest.raises(ValueError):
        hplot.paper_figures(res, tmp_path)


def test_load_mcap_synthetic() -> None:
    if not SYNTHETIC.is_file():
        pytest.skip(f"{SYNTHETIC} does not exist")
    d = hplot.load_mcap(SYNTHETIC)
    k, n, m = 4, 6, 3
    assert d.t.shape == (k,)
    assert np.all(np.diff(d.t) > 0)
    for name in ("q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau", "tau_motion", "tau_force"):
        assert getattr(d, name).shape == (k, n), name
    for name in ("lam", "lam_ref", "e_u", "ed_u"):
        assert getattr(d, name).shape == (k, m), name
    for name in ("force", "torque", "omega", "position", "position_ref"):
        assert getattr(d, name).shape == (k, 3), name
    for name in ("gap", "axis_angle", "cone_margin", "step", "order"):
        assert getattr(d, name).shape == (k,), name
    assert d.rotation_ref.shape == (k, 3, 3)
    assert d.twist_ref.shape == (k, 6)
    for arr in vars(d).values():
        if isinstance(arr, np.ndarray):
            assert np.isfinite(arr).all()
    # The first sample, as the Rust logger wrote it.
    np.testing.assert_allclose(d.q[0], [0.5, 0.625, 0.75, 0.875, 1.0, 1.125])
    np.testing.assert_allclose(d.lam[0], [10.0, 10.125, 10.25])
    np.testing.assert_allclose(d.force[0], [0.0, 0.0, -10.0])
    np.testing.assert_allclose(
        d.rotation_ref[0], np.array([[0.8, -0.6, 0.0], [0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])
    )
    # /tf composed to world poses: link1 is the identity, link2 sits 0.125 up in it.
    assert {"link1", "link2", "link6", "ee"} <= set(d.frames)
    for pose in d.frames.values():
        assert pose.shape == (k, 4, 4)
        np.testing.assert_allclose(pose[:, :3, :3] @ pose[:, :3, :3].transpose(0, 2, 1),
                                   np.broadcast_to(np.eye(3), (k, 3, 3)), atol=1e-12)
    np.testing.assert_allclose(d.frames["link2"][0, :3, 3], [0.0, 0.0, 0.125])
    # link3 = link2 · (translation (0, 0, 0.25), quaternion z = 0.6, w = 0.8)
    rz = np.array([[0.28, -0.96, 0.0], [0.96, 0.28, 0.0], [0.0, 0.0, 1.0]])  # 2·atan(0.6/0.8)
    link2 = d.frames["link2"][0]
    np.testing.assert_allclose(d.frames["link3"][0, :3, 3], link2[:3, 3] + link2[:3, :3] @ [0, 0, 0.25],
                               atol=1e-12)
    np.testing.assert_allclose(link2[:3, :3], rz, atol=1e-12)
    assert d.metadata.get("robot") == "paper_arm"
    np.testing.assert_allclose(d.sphere_center, [1.0, 0.0, 0.2])
    assert d.sphere_radius == pytest.approx(0.4)
    assert d.rim_radius == pytest.approx(0.02)


def test_paper_figures_from_synthetic_mcap(tmp_path: Path) -> None:
    if not SYNTHETIC.is_file():
        pytest.skip(f"{SYNTHETIC} does not exist")
    check_pngs(hplot.paper_figures(SYNTHETIC, tmp_path), tmp_path)
    check_pngs(hplot.paper_figures(str(SYNTHETIC), tmp_path / "s"), tmp_path / "s")


def test_load_mcap_cut_short(tmp_path: Path) -> None:
    """A log cut part way is read up to its last complete chunk, without an exception."""
    if not SYNTHETIC.is_file():
        pytest.skip(f"{SYNTHETIC} does not exist")
    data = SYNTHETIC.read_bytes()
    cut = tmp_path / "cut.mcap"
    # in the middle of the third sample's chunk (zstd chunks; the summary after them holds
    # the schema texts uncompressed, so a cut at a fraction of the file may miss them all)
    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None and len(summary.chunk_indexes) == 5
    third = summary.chunk_indexes[3]
    cut.write_bytes(data[: third.chunk_start_offset + third.chunk_length // 2])
    d = hplot.load_mcap(cut)
    full = hplot.load_mcap(SYNTHETIC)
    k = d.t.shape[0]
    assert 1 <= k < full.t.shape[0]
    np.testing.assert_allclose(d.t, full.t[:k])
    np.testing.assert_allclose(d.q, full.q[:k])


def _scenario_result(t_end: float) -> object:
    if not hasattr(hfmc, "scenarios"):
        pytest.skip("hfmc has no 'scenarios' module yet: no real run to plot")
    scenarios = getattr(hfmc, "scenarios")
    return scenarios.polish_sphere(t_end=t_end).run()


def test_paper_figures_real_run(tmp_path: Path) -> None:
    res = _scenario_result(0.2)
    check_pngs(hplot.paper_figures(res, tmp_path / "res"), tmp_path / "res")
    d = hplot._normalise(res)
    assert d.position is not None
    # The run stays on the sphere and tracks the wrench: what Figures 2 and 4 show.
    assert np.max(np.abs(d.gap)) < 1e-4
    np.testing.assert_allclose(d.force[:, 2], 20.0, atol=1e-6)
    save = getattr(res, "save_mcap", None)
    if save is None:
        pytest.skip("the result has no save_mcap")
    log = tmp_path / "run.mcap"
    save(log)
    from_log = hplot.load_mcap(log)
    np.testing.assert_allclose(from_log.t, d.t)
    np.testing.assert_allclose(from_log.tau, d.tau, atol=1e-9)
    check_pngs(hplot.paper_figures(log, tmp_path / "log"), tmp_path / "log")
