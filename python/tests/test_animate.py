"""``hfmc.plot.animate`` (a movie of the arm on its surface) and the task plots in a
Jupyter notebook.

animate: a short paper run as a gif (Pillow) is checked for its frame count (one per
1/fps s of simulated time), its size and for the arm moving between the first and the
last frame; the same from the run's MCAP log (link frames from /tf); an mp4 through ffmpeg
when ffmpeg is installed, else the typed ``WriterUnavailableError``; another suffix an
``InputError``. Notebook: a small notebook calling ``hfmc.plot.task_figures`` on a short
run is executed by nbclient in an ipykernel kernel, and its output holds the four PNGs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import hfmc  # noqa: E402
import hfmc.plot as hplot  # noqa: E402


@pytest.fixture(scope="module")
def run() -> Any:
    from hfmc.scenarios import polish_sphere

    return polish_sphere(t_end=0.5).run()


def gif_frames(path: Path) -> list:
    from PIL import Image

    frames = []
    with Image.open(path) as im:
        assert im.format == "GIF"
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=float))
    return frames


def check_gif(path: Path, count: int, dpi: int) -> None:
    frames = gif_frames(path)
    assert len(frames) == count
    assert frames[0].shape == (round(4.8 * dpi), round(6.4 * dpi), 3)
    # a drawing, and a moving one: the arm and the title change between first and last
    assert np.mean(np.any(frames[0] < 240, axis=-1)) > 0.02
    assert np.mean(np.any(np.abs(frames[0] - frames[-1]) > 30, axis=-1)) > 0.001


def test_gif_of_a_run(run: Any, tmp_path: Path) -> None:
    out = hplot.animate(run, tmp_path / "arm.gif", fps=20, dpi=50)
    assert out == tmp_path / "arm.gif"
    # 0.5 s at 20 frames per simulated second: 11 frames, both ends included
    check_gif(out, 11, 50)


def test_gif_from_a_log(run: Any, tmp_path: Path) -> None:
    pytest.importorskip("mcap")
    log = tmp_path / "run.mcap"
    run.save_mcap(str(log))
    out = hplot.animate(log, tmp_path / "log.gif", fps=10, max_frames=4, dpi=40)
    # max_frames caps the 6 frames of 10 fps
    check_gif(out, 4, 40)


def test_mp4_or_a_typed_error(run: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from matplotlib import animation

    if animation.FFMpegWriter.isAvailable():
        out = hplot.animate(run, tmp_path / "arm.mp4", fps=10, dpi=40)
        head = out.read_bytes()[:12]
        assert head[4:8] == b"ftyp", head
    else:
        with pytest.raises(hplot.WriterUnavailableError, match="ffmpeg"):
            hplot.animate(run, tmp_path / "arm.mp4")
        assert not (tmp_path / "arm.mp4").exists()
    # without ffmpeg (forced): the typed error, which is an HfmcError
    monkeypatch.setattr(animation.FFMpegWriter, "isAvailable", classmethod(lambda cls: False))
    with pytest.raises(hfmc.HfmcError):
        hplot.animate(run, tmp_path / "forced.mp4")


def test_bad_arguments_are_input_errors(run: Any, tmp_path: Path) -> None:
    with pytest.raises(hfmc.InputError, match="suffix"):
        hplot.animate(run, tmp_path / "arm.avi")
    with pytest.raises(hfmc.InputError):
        hplot.animate(run, tmp_path / "arm.gif", fps=0)


def test_task_figures_in_a_notebook(tmp_path: Path) -> None:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    cells = [
        "import hfmc, hfmc.plot\n"
        "from IPython.display import Image, display\n"
        "res = hfmc.scenarios.polish_sphere(t_end=0.1).run()",
        f"paths = hfmc.plot.task_figures(res, {str(tmp_path / 'figs')!r})\n"
        "for p in paths:\n"
        "    display(Image(filename=str(p)))\n"
        "[p.name for p in paths]",
    ]
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = nb.cells[1].outputs
    pngs = [o for o in outputs if o.get("output_type") == "display_data" and "image/png" in o["data"]]
    assert len(pngs) == len(hplot.TASK_FIGURE_FILES)
    result = [o for o in outputs if o.get("output_type") == "execute_result"]
    assert result and eval(result[0]["data"]["text/plain"]) == list(hplot.TASK_FIGURE_FILES)
    assert not [o for o in outputs if o.get("output_type") == "error"]
