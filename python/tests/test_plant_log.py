"""The MCAP log of a plant run with a lift-off (docs/mcap-log.md, "A run with a plant"):
``/hfmc/events``, the plant's fields on ``/hfmc/contact`` and ``/hfmc/torque``, read with
the ``mcap`` package and with ``hfmc.log.load_mcap``."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hfmc
from hfmc.log import LogEvent, load_mcap

from test_plant import cartesian_task

mcap_reader = pytest.importorskip("mcap.reader")


def pull_force(t):
    # 20 N, then −5 N on [0.1, 0.2) s: the tool lifts off and lands again
    return (0, 0, -5.0 if 0.1 <= t < 0.2 else 20.0, 0, 0, 0)


@pytest.fixture(scope="module")
def plant_log(tmp_path_factory):
    res = hfmc.simulate(cartesian_task(pull_force), plant=hfmc.Plant(contact="unilateral"),
                        control_rate=1000.0, t_end=0.6, output_dt=0.01)
    path = tmp_path_factory.mktemp("plant_log") / "plant.mcap"
    res.save_mcap(str(path))
    return res, path


def test_events_channel_holds_each_event_at_its_time(plant_log):
    res, path = plant_log
    assert [e["kind"] for e in res.events] == ["lift_off", "touch_down"]
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        assert summary.schemas[topics["/hfmc/events"].schema_id].name == "hfmc.Event"
        msgs = [(ch.topic, m.log_time, json.loads(m.data))
                for _, ch, m in reader.iter_messages(topics=["/hfmc/events", "/hfmc/contact"])]
    events = [(lt, d) for topic, lt, d in msgs if topic == "/hfmc/events"]
    contact = [d for topic, _, d in msgs if topic == "/hfmc/contact"]
    plant_events = [(lt, d) for lt, d in events if d["kind"] != "mode"]
    assert len(plant_events) == 2
    for (lt, d), e in zip(plant_events, res.events):
        assert d["kind"] == e["kind"]
        assert d["t"] == e["t"]
        assert lt == round(e["t"] * 1e9)
        assert set(d) == {"t", "kind", "normal_rate_before", "normal_rate_after"}
    assert len(contact) == len(res.t)
    state = np.array([c["state"] for c in contact])
    np.testing.assert_array_equal(state, np.asarray(res.contact_state))
    assert (state == 0).any() and (state == 1).any()
    for c in contact:
        assert len(c["measured_wrench"]) == 6 and len(c["friction"]) == 3
        assert (c["cone_margin"] is None) == (c["state"] == 0)


def test_load_mcap_reads_the_plant_fields_as_typed_records(plant_log):
    res, path = plant_log
    log = load_mcap(path)
    np.testing.assert_array_equal(log.contact_state, np.asarray(res.contact_state))
    np.testing.assert_array_equal(log.force_mode, np.asarray(res.force_mode))
    np.testing.assert_array_equal(log.measured_wrench, np.asarray(res.measured_wrench))
    np.testing.assert_array_equal(log.tau_applied, np.asarray(res.tau_applied))
    np.testing.assert_array_equal(log.friction_force, np.asarray(res.friction_force))
    kinds = [e.kind for e in log.events if e.kind != "mode"]
    assert kinds == ["lift_off", "touch_down"]
    assert all(isinstance(e, LogEvent) for e in log.events)
    lo = next(e for e in log.events if e.kind == "lift_off")
    assert lo.t == res.events[0]["t"]
    assert lo.normal_rate_before is not None and lo.from_mode is None
    # in flight the cone margin is null in the log, NaN here
    flight = log.contact_state == 0
    assert np.isnan(log.cone_margin[flight]).all()
    assert np.isfinite(log.cone_margin[~flight]).all()


def test_ideal_run_log_has_no_plant_fields(tmp_path):
    res = hfmc.simulate(cartesian_task(), t_end=0.05, output_dt=0.01)
    path = tmp_path / "ideal.mcap"
    res.save_mcap(str(path))
    log = load_mcap(path)
    assert log.contact_state is None and log.measured_wrench is None
    assert log.tau_applied is None and log.events == []


@pytest.mark.parametrize("source", ["result", "log"])
def test_task_figures_mark_events_flight_and_measured_force(plant_log, tmp_path, monkeypatch,
                                                            source):
    pytest.importorskip("matplotlib")
    import hfmc.plot as plot

    res, path = plant_log
    figures = []
    real_save = plot._save

    def keep(fig, out):
        figures.append(fig)
        return real_save(fig, out)

    monkeypatch.setattr(plot, "_save", keep)
    plot.task_figures(res if source == "result" else path, tmp_path)
    assert len(figures) == 4
    force = figures[1]
    gids = [a.get_gid() for ax in force.axes for a in ax.get_children()]
    assert gids.count("lift_off") == len(force.axes)
    assert gids.count("touch_down") == len(force.axes)
    assert "flight" in gids
    lines = [ln for ax in force.axes for ln in ax.get_lines() if ln.get_gid() == "measured_normal"]
    assert len(lines) == 1
    np.testing.assert_array_equal(lines[0].get_ydata(), np.asarray(res.measured_wrench)[:, 2])
    # the flight span covers the lift-off to touch-down interval on the sample grid
    lo, td = res.events[0]["t"], res.events[1]["t"]
    spans = [a for ax in force.axes[:1] for a in ax.patches if a.get_gid() == "flight"]
    assert spans
    # (output_dt = 0.01 s: the span runs from the first sample in flight to the next one
    # in contact)
    x0 = min(p.get_x() for p in spans)
    x1 = max(p.get_x() + p.get_width() for p in spans)
    assert lo <= x0 <= lo + 0.01
    assert td <= x1 <= td + 0.01
    for fig in figures[2:]:
        fig_gids = [a.get_gid() for ax in fig.axes for a in ax.get_children()]
        assert "lift_off" in fig_gids and "flight" in fig_gids
