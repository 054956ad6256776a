"""hfmc.sweep: a seeded study of a task on local threads, a Dask LocalCluster (2 worker
processes) and a local Ray (2 CPUs) gives the same metrics table bit for bit, and any row
replays alone."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hfmc
from hfmc import sweep

pd = pytest.importorskip("pandas")

# short runs (0.06 s of the paper's path, 10 ms output) so 3 × 32 of them stay fast
OPTIONS = {"t_end": 0.06, "output_dt": 1e-2}


def paper_task() -> hfmc.Task:
    sphere = hfmc.DiscOnSphere.paper()
    return hfmc.Task(hfmc.Robot.paper_arm(), sphere, hfmc.paths.great_circles(sphere),
                     frame="ee")


def study() -> sweep.Study:
    # 2 grid points × 16 seeds = 32 runs; kp drawn per run from its seed
    return sweep.Study(paper_task(), runs=16, base_seed=100, grid={"gamma": [5.0, 20.0]},
                       uniform={"kp": (5.0, 40.0)}, options=OPTIONS)


def comparable(table):
    """The table without the timing columns (they measure the machine, not the run)."""
    return table.drop(columns=list(sweep.TIMING))


@pytest.fixture(scope="module")
def local_table():
    return study().run("threads", workers=2)


def test_specs_are_seeded_and_cover_the_grid() -> None:
    s = study()
    specs = s.specs()
    assert len(specs) == 32 and [r.index for r in specs] == list(range(32))
    assert [r.seed for r in specs[:16]] == list(range(100, 116))
    assert {r.params["gamma"] for r in specs} == {5.0, 20.0}
    kps = [r.params["kp"] for r in specs]
    assert all(5.0 <= k <= 40.0 for k in kps) and len(set(kps[:16])) == 16
    # the draw depends on the seed only: the same on both grid points, the same next time
    assert kps[:16] == kps[16:] and [r.params for r in study().specs()] == [r.params
                                                                          for r in specs]


def test_local_table_has_the_metrics(local_table) -> None:
    t = local_table
    assert list(t["run"]) == list(range(32))
    assert set(sweep.METRICS) <= set(t.columns) and {"seed", "kp", "gamma", "wall_s"} <= set(
        t.columns)
    assert (t["status"] == "ok").all(), t["status"].tolist()
    # the exact plant: the normal force follows λ_d closely, the contact stays on the sphere
    assert (t["max_force_error"] < 1.0).all() and (t["max_gap"] < 1e-3).all()
    assert (t["lift_offs"] == 0).all()  # the exact (bilateral) model never lifts off
    # different gains make different runs
    assert t["rms_path_error"].nunique() > 16


def test_replay_of_a_row_is_bit_for_bit(local_table) -> None:
    s = study()
    row = local_table.iloc[21]
    res = s.replay(row)
    m = sweep.metrics(res)
    for k in sweep.METRICS:
        a, b = m[k], row[k]
        assert (math.isnan(a) and math.isnan(b)) or a == b, k
    again = sweep.replay(s, 21)
    assert again.tau.tobytes() == res.tau.tobytes()


def test_dask_local_cluster_gives_the_same_table(local_table) -> None:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            table = study().run("dask", client=client)
            # each run ran in a worker process with rayon capped
            env = client.run(lambda: __import__("os").environ.get("RAYON_NUM_THREADS"))
    assert set(env.values()) == {"1"}
    pd.testing.assert_frame_equal(comparable(table), comparable(local_table), check_exact=True)


def test_ray_local_gives_the_same_table(local_table) -> None:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        table = study().run("ray")
    finally:
        ray.shutdown()
    pd.testing.assert_frame_equal(comparable(table), comparable(local_table), check_exact=True)


def test_bad_study_arguments() -> None:
    task = paper_task()
    with pytest.raises(hfmc.InputError, match="unknown parameter 'kq'"):
        sweep.Study(task, grid={"kq": [1.0]})
    with pytest.raises(hfmc.InputError, match="uniform"):
        sweep.Study(task, uniform={"kp": (5.0, math.inf)})
    with pytest.raises(hfmc.InputError, match="backend"):
        sweep.Study(task, options=OPTIONS).run("mpi")
    with pytest.raises(hfmc.InputError, match="not in this study"):
        sweep.Study(task).replay(3)


def test_failed_runs_are_rows_not_crashes() -> None:
    t = sweep.run(paper_task(), "threads", runs=2, grid={"integrator": ["adams", "euler"]},
                  options=OPTIONS)
    assert list(t["status"][:2]) == ["ok", "ok"]
    assert all(s.startswith("InputError") for s in t["status"][2:])
    assert t.loc[2:, "rms_force_error"].isna().all()


def plant_study(runs: int = 4) -> sweep.Study:
    """Model error (±20 % masses and inertias), a unilateral contact with friction and a
    noisy F/T sensor under the PI force loop at 1 kHz: everything seeded by the run."""
    return sweep.Study(paper_task(), runs=runs, base_seed=7,
                       model_error={"mass": 0.2, "inertia": 0.2},
                       plant={"contact": "unilateral", "friction": 0.2, "ft_noise": 0.5},
                       options={"t_end": 0.05, "output_dt": 1e-2, "control_rate": 1000.0,
                                "controller": {"force": "pi"}})


def test_plant_study_is_seeded_and_replays() -> None:
    s = plant_study()
    t = s.run("threads", workers=2)
    assert (t["status"] == "ok").all(), t["status"].tolist()
    # the model error and the sensor noise differ per seed: so do the force errors
    assert t["rms_force_error"].nunique() == len(t)
    assert (t["rms_force_error"] > 0).all() and (t["lift_offs"] >= 0).all()
    again = s.run("threads", workers=1)
    pd.testing.assert_frame_equal(comparable(t), comparable(again), check_exact=True)
    res = s.replay(t.iloc[2])
    assert sweep.metrics(res)["rms_force_error"] == t["rms_force_error"][2]
    # the same seed's perturbed robot is the plant of that run: replaying it by hand agrees
    spec = s.spec(2)
    plant = hfmc.Plant(robot=s.task.robot.perturbed(seed=spec.seed, mass=0.2, inertia=0.2),
                       contact="unilateral", friction=0.2, ft_noise=0.5, seed=spec.seed)
    by_hand = hfmc.simulate(s.task, controller={"force": "pi"}, plant=plant,
                            t_end=0.05, output_dt=1e-2, control_rate=1000.0)
    assert by_hand.lam.tobytes() == res.lam.tobytes()


def test_plant_study_on_dask_matches_threads() -> None:
    distributed = pytest.importorskip("dask.distributed")
    s = plant_study()
    local = s.run("threads")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            remote = s.run("dask", client=client)
    pd.testing.assert_frame_equal(comparable(remote), comparable(local), check_exact=True)
