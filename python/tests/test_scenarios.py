"""``hfmc.scenarios``: the paper's polishing run, its ``SimResult``, and batches.

The names are those of the Python API (``python/hfmc/_hfmc.pyi``); the numbers are what
``docs/polish-sphere.md`` ("What comes out") says must come out of the paper's run.
"""

from __future__ import annotations

import math
import os
import pathlib
import signal
import threading
import time
from typing import Any, List, Tuple

import numpy as np
import pytest

import hfmc
from hfmc import scenarios

N, M = 6, 3
F = N - M

# attribute -> shape with k samples
SHAPES = {
    "t": ("k",),
    "q": ("k", N),
    "qd": ("k", N),
    "q_ref": ("k", N),
    "qd_ref": ("k", N),
    "qdd_ref": ("k", N),
    "tau": ("k", N),
    "tau_motion": ("k", N),
    "tau_force": ("k", N),
    "lam": ("k", M),
    "lam_ref": ("k", M),
    "force": ("k", 3),
    "torque": ("k", 3),
    "gap": ("k",),
    "axis_angle": ("k",),
    "cone_margin": ("k",),
    "omega": ("k", 3),
    "position": ("k", 3),
    "e_u": ("k", F),
    "ed_u": ("k", F),
    "ref_position": ("k", 3),
    "ref_rotation": ("k", 3, 3),
    "ref_twist": ("k", 6),
}
STATE_ARRAYS = {"t", "q", "qd"}


def shape(spec: Tuple[Any, ...], k: int) -> Tuple[int, ...]:
    return tuple(k if d == "k" else d for d in spec)


@pytest.fixture(scope="module")
def paper_run() -> hfmc.SimResult:
    """The paper's run, default options (t ∈ [0, 3] s)."""
    return scenarios.polish_sphere().run()


@pytest.fixture(scope="module")
def short_run() -> hfmc.SimResult:
    return scenarios.polish_sphere(t_end=0.1).run()


# --- the namespace -------------------------------------------------------------------------


def test_namespace() -> None:
    assert hfmc.scenarios is scenarios
    assert hfmc.plot.__name__ == "hfmc.plot"
    assert scenarios.SimResult is hfmc.SimResult
    assert {"polish_sphere", "run_batch", "PolishSphere", "SimResult"} <= set(scenarios.__all__)
    assert "SimResult" in hfmc.__all__ and "scenarios" in hfmc.__all__


def test_configuration_defaults_and_repr() -> None:
    s = scenarios.polish_sphere()
    assert isinstance(s, scenarios.PolishSphere)
    assert (s.controller, s.integrator, s.recording) == ("computed_torque", "adams", "full")
    assert (s.rtol, s.atol, s.gamma, s.t_end, s.output_dt) == (1e-6, 1e-6, 5.0, 3.0, 1e-3)
    assert (s.kp, s.normal_force, s.plant_disc_mass, s.partition_dt) == (10.0, 20.0, 2.0, 0.3)
    assert s.kd == pytest.approx(2 * math.sqrt(10), rel=1e-15)
    assert s == scenarios.PolishSphere()
    r = repr(s)
    assert r.startswith("PolishSphere(controller='computed_torque', integrator='adams'")
    assert "rtol=1e-06" in r and "gamma=5.0" in r
    assert s.metadata["scenario"] == "polish_sphere"
    assert s.metadata["gamma"] == "5"


def test_configuration_overrides_and_replace() -> None:
    s = scenarios.polish_sphere(
        controller="augmented_pd", integrator="rk45", rtol=1e-7, atol=1e-8, gamma=3,
        t_end=1.5, output_dt=0.01, kp=16.0, normal_force=10.0, plant_disc_mass=2.5,
        recording="states",
    )
    assert (s.controller, s.integrator, s.recording) == ("augmented_pd", "rk45", "states")
    assert (s.rtol, s.atol, s.gamma, s.t_end, s.output_dt) == (1e-7, 1e-8, 3.0, 1.5, 0.01)
    assert (s.kp, s.kd, s.normal_force, s.plant_disc_mass) == (16.0, 8.0, 10.0, 2.5)
    # kd follows kp unless given
    assert s.replace(kp=25.0).kd == 10.0
    explicit = scenarios.polish_sphere(kp=4.0, kd=1.0)
    assert explicit.kd == 1.0 and explicit.replace(kp=9.0).kd == 1.0
    assert explicit.replace(kp=9.0, kd=None).kd == 6.0
    assert s.replace() == s and s.replace(gamma=4.0) != s
    assert s.replace(gamma=4.0).gamma == 4.0 and s.gamma == 3.0
    with pytest.raises(TypeError):
        s.replace(gama=4.0)
    with pytest.raises(hfmc.InputError):
        s.replace(rtol=0.0)


@pytest.mark.parametrize(
    "options",
    [
        {"controller": "pid"},
        {"integrator": "euler"},
        {"recording": "some"},
        {"rtol": -1.0},
        {"rtol": 0.0},
        {"atol": float("nan")},
        {"gamma": -1.0},
        {"gamma": float("inf")},
        {"t_end": 0.0},
        {"t_end": 3.5},
        {"output_dt": 0.0},
        {"kp": -10.0},
        {"kd": float("nan")},
        {"normal_force": float("nan")},
        {"plant_disc_mass": 0.0},
    ],
)
def test_invalid_options_raise_input_error(options: dict) -> None:
    with pytest.raises(hfmc.InputError) as info:
        scenarios.polish_sphere(**options)
    assert isinstance(info.value, ValueError)
    name = next(iter(options))
    assert name in str(info.value) or str(options[name]) in str(info.value)


def test_options_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        scenarios.polish_sphere("augmented_pd")  # type: ignore[misc]
    with pytest.raises(TypeError):
        scenarios.polish_sphere(tend=1.0)  # type: ignore[call-arg]


# --- a short run: names and shapes ----------------------------------------------------------


def test_short_run_arrays(short_run: hfmc.SimResult) -> None:
    r = short_run
    k = len(r)
    assert k == 101
    assert r.dof == N and r.dim == M and r.recording == "full"
    for name, spec in SHAPES.items():
        a = getattr(r, name)
        assert isinstance(a, np.ndarray), name
        assert a.dtype == np.float64, name
        assert a.shape == shape(spec, k), name
        assert np.all(np.isfinite(a)), name
    np.testing.assert_allclose(r.t, np.arange(k) * 1e-3, atol=1e-15)
    # a new array at each access
    a = r.q
    a[:] = 0.0
    assert not np.array_equal(r.q, a)
    assert set(r.solver) == {"step", "order", "rhs_evals", "rejected"}
    for name, value in r.solver.items():
        a = np.asarray(value)
        assert a.dtype == np.float64 and a.shape == (k,), name
    assert np.all(np.diff(r.solver["rhs_evals"]) >= 0)
    assert r.partition_index.dtype == np.int64 and r.partition_index.shape == (k,)
    assert set(r.stats) >= {"steps", "rejected", "rhs_evals", "wall_s", "restarts"}
    assert r.stats["steps"] > 0 and r.stats["rhs_evals"] > r.stats["steps"]
    assert isinstance(r.stats["wall_s"], float) and r.stats["wall_s"] >= 0
    assert r.metadata["controller"] == "computed_torque" and r.metadata["t_end"] == "0.1"
    assert isinstance(r.robot, hfmc.Robot) and r.robot.dof == N
    # the tool position agrees with the robot's forward kinematics
    pose = r.robot.frame_pose(r.q[50], "ee")
    np.testing.assert_allclose(r.position[50], pose[:3, 3], atol=1e-12)
    # rotations are rotations
    R = r.ref_rotation
    np.testing.assert_allclose(R[7] @ R[7].T, np.eye(3), atol=1e-12)
    assert repr(r).startswith("SimResult(samples=101, t=[0.0, 0.1], n=6, m=3")


def test_states_recording_leaves_the_rest_empty(short_run: hfmc.SimResult, tmp_path) -> None:
    r = scenarios.polish_sphere(t_end=0.1, recording="states").run()
    k = len(r)
    assert k == 101 and r.recording == "states"
    for name, spec in SHAPES.items():
        expected = shape(spec, k if name in STATE_ARRAYS else 0)
        assert getattr(r, name).shape == expected, name
    assert r.solver["step"].shape == (k,)
    assert r.partition_index.shape == (0,)
    # the states are those of the full recording
    assert np.array_equal(r.q, short_run.q) and np.array_equal(r.qd, short_run.qd)
    with pytest.raises(hfmc.InputError, match="states"):
        r.save_mcap(tmp_path / "states.mcap")
    assert not (tmp_path / "states.mcap").exists()


# --- the paper's run --------------------------------------------------------------------


def test_paper_run_is_quick() -> None:
    start = time.perf_counter()
    r = scenarios.polish_sphere().run()
    wall = time.perf_counter() - start
    assert len(r) == 3001
    # "well under a few seconds" (a release build takes some tens of milliseconds)
    assert wall < 2.0, wall


# λ = λ_d is an algebraic identity of (38) in (34) with (18) on the exact model: round-off
# only (20 N times a few hundred ε; measured 3.2e-14 N). It holds whatever the accuracy of
# the run, so it does not validate the dynamics (tests/polish_sphere.rs shows it at
# rtol = 1 with the disc 14 cm off the sphere).
LAMBDA_ROUND_OFF = 5e-12
# RK45 and Adams at rtol = atol = 1e-6 each follow the same solution to their global error
# (measured max |Δq| = 1.06e-6 rad)
RK45_VS_ADAMS = 5e-6


def test_paper_run_tracks_the_wrench(paper_run: hfmc.SimResult) -> None:
    r = paper_run
    assert len(r) == 3001 and r.t[-1] == 3.0
    # λ = λ_d identically (computed torque on the exact model)
    assert np.max(np.abs(r.lam - r.lam_ref)) <= LAMBDA_ROUND_OFF
    # ρ = (0, 0, 20) N, l = 0 from t = 0 on
    assert np.max(np.abs(r.force - [0.0, 0.0, 20.0])) <= LAMBDA_ROUND_OFF
    assert np.max(np.abs(r.torque)) <= LAMBDA_ROUND_OFF
    # drift-off below the integrator's tolerance 1e-6 (measured 1.8e-7 m, 2.7e-7 rad)
    assert np.max(np.abs(r.gap)) <= 1e-6
    assert np.max(np.abs(r.axis_angle)) <= 1e-6
    # ω3 converges to 20π rad/s like the critically damped closed form (ω_n = √10):
    # ω3(3) − 20π = 20π (3√10 − 1) e^{−3√10} = 0.0404 rad/s, to rtol · 20π
    assert r.omega[0, 2] == 0.0
    w = math.sqrt(10.0)
    overshoot = 20 * math.pi * (3 * w - 1) * math.exp(-3 * w)
    assert abs(r.omega[-1, 2] - 20 * math.pi - overshoot) < 1e-6 * 20 * math.pi
    assert abs(r.omega[-1, 2] - 20 * math.pi) < abs(r.omega[1500, 2] - 20 * math.pi)
    # inside the wrench cone all along
    assert np.all(r.cone_margin > 0)
    assert r.stats["restarts"] >= 2
    assert set(np.unique(r.partition_index)) == set(range(10))


def test_paper_run_torque_parts_are_what_the_split_says(paper_run: hfmc.SimResult) -> None:
    """τ_motion and τ_force as recorded (built separately by the controller (34)), checked
    without their sum: τ_force ∈ σ° = range(E_qᵀ), E_q M⁻¹ τ_motion = 0, both equal the
    projection (25) of the recorded τ, and τ_force alone gives the recorded λ in (18)/(26)
    (Note 6.2: τ_motion does not change λ)."""
    r = paper_run
    robot = hfmc.Robot.paper_arm()
    sys = hfmc.ConstrainedRobot(
        robot, hfmc.DiscOnSphere(center=(1, 0, 0.2), radius=0.4, rim_radius=0.02)
    )
    worst_sub = worst_split = worst_lam = 0.0
    for i in range(0, len(r), 50):
        q, qd, tm, tf = r.q[i], r.qd[i], r.tau_motion[i], r.tau_force[i]
        scale = max(1.0, float(np.max(np.abs(r.tau[i]))))
        e_q = sys.constraint_jacobian(q)
        minv = np.linalg.inv(robot.mass_matrix(q))
        mu, *_ = np.linalg.lstsq(e_q.T, tf, rcond=None)
        worst_sub = max(
            worst_sub,
            float(np.max(np.abs(e_q.T @ mu - tf))) / scale,
            float(np.max(np.abs(e_q @ minv @ tm)))
            / (np.max(np.abs(e_q)) * np.max(np.abs(minv)) * scale),
        )
        sm, sf = sys.split_torque(q, r.tau[i])
        worst_split = max(worst_split, float(np.max(np.abs(sm - tm))) / scale,
                          float(np.max(np.abs(sf - tf))) / scale)
        _, lam_f = sys.forward_dynamics(q, qd, tf)
        worst_lam = max(worst_lam, float(np.max(np.abs(lam_f - r.lam[i]))))
    # round-off (measured ≈ 1e-15 relative, 3e-14 N in the Rust test of the same run)
    assert worst_sub < 5e-14, worst_sub
    assert worst_split < 5e-14, worst_split
    assert worst_lam < 1e-12, worst_lam


def test_save_mcap_has_every_channel_at_every_sample(tmp_path) -> None:
    reader_mod = pytest.importorskip("mcap.reader")
    r = scenarios.polish_sphere(t_end=0.2, output_dt=0.01).run()
    path = tmp_path / "run.mcap"
    r.save_mcap(path)  # os.PathLike
    r.save_mcap(str(tmp_path / "run2.mcap"))  # str
    assert path.stat().st_size > 0
    expected_ns = [round(t * 1e9) for t in r.t]
    with open(path, "rb") as f:
        reader = reader_mod.make_reader(f, validate_crcs=True)
        times: dict = {}
        for schema, channel, message in reader.iter_messages():
            times.setdefault(channel.topic, []).append(message.log_time)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    per_sample = {
        "/hfmc/state", "/hfmc/reference", "/hfmc/torque", "/hfmc/contact",
        "/hfmc/tracking", "/hfmc/solver", "/tf", "/joint_states",
    }
    # the 3-D scene (docs/mcap-log.md): /robot once at the first sample, /scene decimated
    # to 50 Hz (every other sample of this 100 Hz grid)
    assert set(times) == per_sample | {"/scene", "/robot"}
    for topic in per_sample:
        assert sorted(times[topic]) == expected_ns, topic
    assert times["/robot"] == expected_ns[:1]
    assert set(times["/scene"]) <= set(expected_ns)
    assert len(times["/scene"]) in (len(expected_ns[::2]), len(expected_ns[::2]) + 1)
    assert meta["hfmc.run"]["scenario"] == "polish_sphere"
    assert meta["hfmc.run"]["t_end"] == "0.2"


def test_save_mcap_to_an_impossible_path(short_run: hfmc.SimResult, tmp_path) -> None:
    with pytest.raises(hfmc.HfmcError) as info:
        short_run.save_mcap(tmp_path / "no" / "such" / "dir" / "run.mcap")
    assert "run.mcap" in str(info.value)
    assert not isinstance(info.value, (hfmc.InputError, hfmc.SolverError))


@pytest.mark.parametrize(
    "options", [{"controller": "augmented_pd"}, {"integrator": "rk45"}], ids=["apd", "rk45"]
)
def test_variants_run(options: dict, paper_run: hfmc.SimResult) -> None:
    r = scenarios.polish_sphere(**options).run()
    assert len(r) == 3001
    assert r.metadata[next(iter(options))] == next(iter(options.values()))
    # below the tolerance 1e-6 (measured ≤ 4.6e-8 m)
    assert np.max(np.abs(r.gap)) <= 1e-6 and np.max(np.abs(r.axis_angle)) <= 1e-6
    # measured 8.3e-4 (augmented PD) and 0.0404 rad/s (computed torque's closed form)
    assert abs(r.omega[-1, 2] - 20 * math.pi) < 0.05
    assert not np.array_equal(r.q, paper_run.q)
    # the rk45 run agrees with the Adams run to the tolerances
    if options.get("integrator") == "rk45":
        dq = np.max(np.abs(r.q - paper_run.q))
        print(f"rk45 vs adams: max |Δq| = {dq:.2e} rad")
        # both within a few times the tolerance 1e-6 of the same solution
        assert dq < RK45_VS_ADAMS


def test_model_error_changes_the_wrench(paper_run: hfmc.SimResult) -> None:
    r = scenarios.polish_sphere(plant_disc_mass=2.2, t_end=1.0).run()
    # With a plant disc Δm = 0.2 kg heavier than the model's, the controller does not
    # compensate the extra weight Δm g. At t = 0 the state is at rest (q̇ = 0, s̈(0) = 0,
    # the spin acceleration loads no λ), the normal is vertical and the disc's centre is
    # the contact point: the extra weight is a force −Δm g n through the contact, a wrench
    # in σ°, which by Note 6.1 changes λ by exactly (Δm g, 0, 0) = (1.962, 0, 0) N. Later
    # the normal tilts (cos of the arc angle) and inertial terms Δm·a add; over the run
    # the largest error is the one at t = 0 (measured; with 2.5 kg: 4.905 N, the README's
    # figure).
    dm_g = (2.2 - 2.0) * 9.81
    err = r.lam - r.lam_ref
    np.testing.assert_allclose(err[0], [dm_g, 0.0, 0.0], rtol=0, atol=1e-12)
    worst = float(np.max(np.abs(err)))
    assert dm_g - 1e-12 <= worst <= dm_g * (1 + 1e-9), worst
    # and it never vanishes (the force loop does not correct a model error): measured
    # min_t max_k |λ_k − λ_d,k| = 0.10 N (= 0.05 Δm g), −0.73 N in λ1 at t = 1 s where
    # the normal is horizontal
    assert float(np.min(np.max(np.abs(err), axis=1))) > 0.025 * dm_g
    assert r.metadata["plant_disc_mass"] == "2.2"


# --- an aborted run ----------------------------------------------------------------------


def test_aborted_run_raises_solver_error_with_the_partial_record(tmp_path) -> None:
    # γ = 1e300 makes the stabilised system so stiff that the step size underflows at once
    s = scenarios.polish_sphere(gamma=1e300)
    with pytest.raises(hfmc.SolverError) as info:
        s.run()
    err = info.value
    assert isinstance(err, RuntimeError)
    assert "aborted at t = 0" in str(err) and "step size" in str(err)
    partial = err.partial  # type: ignore[attr-defined]
    assert isinstance(partial, hfmc.SimResult)
    assert len(partial) >= 1 and partial.recording == "full"
    assert partial.t[0] == 0.0
    np.testing.assert_array_equal(partial.q[0], partial.q_ref[0])
    partial.save_mcap(tmp_path / "partial.mcap")
    assert (tmp_path / "partial.mcap").stat().st_size > 0


# --- batches -------------------------------------------------------------------------------


def test_batch_equals_the_runs_alone() -> None:
    variants = [
        scenarios.polish_sphere(t_end=0.5),
        scenarios.polish_sphere(t_end=0.5, kp=20.0, gamma=2.0),
        scenarios.polish_sphere(t_end=0.5, controller="augmented_pd", plant_disc_mass=2.1),
    ]
    results = scenarios.run_batch(variants, progress=False)
    assert len(results) == 3
    for v, r in zip(variants, results):
        alone = v.run()
        assert isinstance(r, hfmc.SimResult)
        assert np.array_equal(r.q, alone.q)
        assert np.array_equal(r.tau, alone.tau)
        assert r.metadata == alone.metadata
    assert not np.array_equal(results[0].q, results[1].q)


def test_batch_progress_bar_and_callback(capsys) -> None:
    variants = [scenarios.polish_sphere(t_end=0.05, recording="states")] * 4
    scenarios.run_batch(variants, threads=2)
    err = capsys.readouterr().err
    assert "\rrun_batch [" in err and "] 0/4" in err and "] 4/4" in err
    assert err.endswith("\n")
    scenarios.run_batch(variants, progress=False)
    assert capsys.readouterr().err == ""
    calls: List[Tuple[int, int]] = []
    threads: set = set()

    def progress(done: int, total: int) -> None:
        calls.append((done, total))
        threads.add(threading.get_ident())

    results = scenarios.run_batch(variants, threads=2, progress=progress)
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert threading.get_ident() not in threads  # called from the worker threads
    assert capsys.readouterr().err == ""
    assert all(np.array_equal(r.q, results[0].q) for r in results)


def test_batch_progress_callback_exception() -> None:
    variants = [scenarios.polish_sphere(t_end=0.02, recording="states")] * 3

    def progress(done: int, total: int) -> None:
        raise KeyError("boom")

    with pytest.raises(KeyError, match="boom"):
        scenarios.run_batch(variants, threads=1, progress=progress)


def test_batch_failures() -> None:
    good = scenarios.polish_sphere(t_end=0.05, recording="states")
    bad = good.replace(gamma=1e300)
    results = scenarios.run_batch([good, bad, good], progress=False, errors="return")
    assert isinstance(results[0], hfmc.SimResult) and isinstance(results[2], hfmc.SimResult)
    assert isinstance(results[1], hfmc.SolverError)
    assert isinstance(results[1].partial, hfmc.SimResult)  # type: ignore[attr-defined]
    assert np.array_equal(results[0].q, results[2].q)  # type: ignore[union-attr]
    with pytest.raises(hfmc.SolverError) as info:
        scenarios.run_batch([good, bad], progress=False)
    if hasattr(info.value, "__notes__"):
        assert any("scenarios[1]" in n for n in info.value.__notes__)


def test_batch_arguments() -> None:
    good = scenarios.polish_sphere(t_end=0.02, recording="states")
    assert scenarios.run_batch([], progress=True) == []
    assert len(scenarios.run_batch((good for _ in range(2)), progress=False)) == 2
    with pytest.raises(hfmc.InputError, match="threads"):
        scenarios.run_batch([good], threads=0)
    with pytest.raises(hfmc.InputError, match="errors"):
        scenarios.run_batch([good], errors="ignore")  # type: ignore[call-overload]
    with pytest.raises(hfmc.InputError, match=r"scenarios\[1\]"):
        scenarios.run_batch([good, "polish_sphere"])  # type: ignore[list-item]
    with pytest.raises(hfmc.InputError, match="progress"):
        scenarios.run_batch([good], progress=3)  # type: ignore[call-overload]
    with pytest.raises(TypeError):
        scenarios.run_batch(42)  # type: ignore[call-overload]


class _Interrupted(Exception):
    pass


def test_batch_stops_on_a_signal() -> None:
    """A signal handler's exception (Ctrl-C's KeyboardInterrupt) stops the batch early."""
    s = scenarios.polish_sphere(integrator="rk45", rtol=1e-12, atol=1e-12, recording="states")
    start = time.perf_counter()
    s.run()
    one = time.perf_counter() - start

    def handler(signum: int, frame: Any) -> None:
        raise _Interrupted()

    previous = signal.signal(signal.SIGINT, handler)
    timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
    try:
        timer.start()
        start = time.perf_counter()
        with pytest.raises(_Interrupted):
            # far longer than 0.2 s if it ran to the end
            scenarios.run_batch([s] * max(8, int(3.0 / one)), threads=1, progress=False)
        elapsed = time.perf_counter() - start
    finally:
        timer.join()
        signal.signal(signal.SIGINT, previous)
    # stopped after the variant running at the signal (plus the 0.1 s polling)
    assert elapsed < 0.2 + 2 * one + 0.5, (elapsed, one)


def test_run_releases_the_gil() -> None:
    """Another Python thread keeps running while a run integrates."""
    # ~0.1 s in a release build: RK45 at tight tolerances, states only
    s = scenarios.polish_sphere(integrator="rk45", rtol=1e-12, atol=1e-12, recording="states")
    ticks = 0
    done = threading.Event()

    def ticker() -> None:
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.0005)

    t = threading.Thread(target=ticker)
    t.start()
    try:
        time.sleep(0.01)
        before = ticks
        start = time.perf_counter()
        s.run()
        elapsed = time.perf_counter() - start
        during = ticks - before
    finally:
        done.set()
        t.join()
    # with the GIL held the ticker could not tick at all during the run
    assert elapsed > 0.02, elapsed
    assert during >= 5, (during, elapsed)


def test_plot_accepts_a_result(tmp_path, short_run: hfmc.SimResult) -> None:
    pytest.importorskip("matplotlib")
    paths = hfmc.plot.paper_figures(short_run, tmp_path)
    assert paths and all(pathlib.Path(p).is_file() for p in paths)
    assert all(os.path.getsize(p) > 0 for p in paths)
