"""Monte Carlo studies of a task (``docs/sweep.md``): seeded random draws and explicit grids
of parameters, run on local threads, a Dask cluster or Ray, returned as a pandas DataFrame
of per-run metrics with the seed of each run so any run replays alone, bit for bit.

::

    study = hfmc.sweep.Study(task, runs=16, base_seed=0,
                             grid={"gamma": [5.0, 10.0]},      # every combination
                             uniform={"kp": (5.0, 20.0)},      # a seeded draw per run
                             options={"t_end": 0.2})           # fixed simulate keywords
    table = study.run(backend="threads")                       # | "dask" | "ray"
    res = study.replay(table.iloc[3])                          # that run alone: a SimResult

A run is its :class:`RunSpec` (index, seed and the parameter values drawn or taken from the
grid) plus the study's fixed part; the task is pickled once per worker (``Task.__reduce__``)
and every spec ships alone. Metrics are computed in the worker, so only a row travels back.
"""

from __future__ import annotations

import itertools
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from . import _hfmc

__all__ = [
    "CONTROLLER_KEYS",
    "METRICS",
    "SIMULATE_KEYS",
    "RunSpec",
    "Study",
    "metrics",
    "replay",
    "run",
]

#: Parameters that go to the task's controller (``hfmc.simulate(controller={...})``).
CONTROLLER_KEYS = (
    "motion",
    "force",
    "kp",
    "kd",
    "partition_dt",
    "cone",
    "kf",
    "ki",
    "z_max",
    "contact_loss",
    "friction_compensation",
    "motion_ki",
    "motion_observer",
)
#: Parameters that go to ``hfmc.simulate`` itself.
SIMULATE_KEYS = (
    "integrator",
    "rtol",
    "atol",
    "gamma",
    "t_end",
    "output_dt",
    "control_rate",
    "delay",
)
#: The metric columns of a study's table (see :func:`metrics`).
METRICS = (
    "rms_force_error",
    "max_force_error",
    "rms_path_error",
    "max_path_error",
    "max_gap",
    "max_axis_angle",
    "lift_offs",
    "steps",
    "rhs_evals",
    "samples",
)
#: Columns that measure time and so differ from run to run (left out of replay checks).
TIMING = ("wall_s",)


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: its position, its seed and its parameter values."""

    index: int
    seed: int
    params: Dict[str, Any] = field(default_factory=dict)


def metrics(res: Any) -> Dict[str, float]:
    """The per-run metrics of a :class:`hfmc.SimResult`:

    - ``rms_force_error``, ``max_force_error`` (N): RMS and max of ``|λ_1 − λ_d,1|``, the
      normal-force row of the contact (row 0 of every hfmc constraint), plant against
      controller;
    - ``rms_path_error``, ``max_path_error`` (m): of ``|position − ref_position|``, the tool
      frame against its path;
    - ``max_gap`` (m), ``max_axis_angle`` (rad): the drift off the constraint;
    - ``lift_offs``: the number of ``"lift_off"`` events when the result reports events (a
      unilateral plant), NaN otherwise;
    - ``steps``, ``rhs_evals``: the integrator's accepted steps and right-hand sides;
      ``samples``: output samples.
    """
    lam = res.lam
    lam_ref = res.lam_ref
    ef = np.abs(lam[:, 0] - lam_ref[:, 0]) if lam.shape[0] else np.zeros(0)
    ep = np.linalg.norm(res.position - res.ref_position, axis=1)
    gap = np.abs(res.gap)
    angle = np.abs(res.axis_angle)

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x * x))) if x.size else math.nan

    def peak(x: np.ndarray) -> float:
        return float(np.max(x)) if x.size else math.nan

    events = getattr(res, "events", None)
    lift_offs = (
        float(sum(1 for e in events if e.get("kind") == "lift_off"))
        if events is not None
        else math.nan
    )
    stats = res.stats
    return {
        "rms_force_error": rms(ef),
        "max_force_error": peak(ef),
        "rms_path_error": rms(ep),
        "max_path_error": peak(ep),
        "max_gap": peak(gap),
        "max_axis_angle": peak(angle),
        "lift_offs": lift_offs,
        "steps": float(stats["steps"]),
        "rhs_evals": float(stats["rhs_evals"]),
        "samples": float(len(res.t)),
    }


def _check_keys(what: str, keys: Sequence[str], allowed: Sequence[str]) -> None:
    for k in keys:
        if k not in allowed:
            raise _hfmc_input_error(
                f"{what}: unknown parameter '{k}' (expected one of {', '.join(allowed)})"
            )


def _hfmc_input_error(msg: str) -> Exception:
    from ._errors import InputError

    return InputError(msg)


@dataclass(frozen=True)
class _Fixed:
    """What every run of a study shares (pickled with each spec: small)."""

    options: Dict[str, Any]
    model_error: Optional[Dict[str, Any]]
    plant: Optional[Dict[str, Any]]


def _simulate(task: Any, fixed: _Fixed, spec: RunSpec) -> Any:
    """The run ``spec`` of a study, alone: the SimResult."""
    kw: Dict[str, Any] = dict(fixed.options)
    ctl: Dict[str, Any] = dict(kw.pop("controller", None) or {})
    for k, v in spec.params.items():
        if k in CONTROLLER_KEYS:
            ctl[k] = v
        else:
            kw[k] = v
    if fixed.model_error is not None or fixed.plant is not None:
        plant_cls = getattr(_hfmc, "Plant", None)
        if plant_cls is None:
            raise _hfmc_input_error(
                "model_error and plant need hfmc.Plant (the plant issue), which this build "
                "of hfmc does not have yet"
            )
        pkw: Dict[str, Any] = dict(fixed.plant or {})
        if fixed.model_error is not None:
            me = dict(fixed.model_error)
            pkw["robot"] = task.robot.perturbed(seed=spec.seed, **me)
        pkw.setdefault("seed", spec.seed)
        kw["plant"] = plant_cls(**pkw)
    return _hfmc.simulate(task, controller=ctl or None, **kw)


def _run_one(task: Any, fixed: _Fixed, spec: RunSpec) -> Dict[str, Any]:
    """The table row of one run: index, seed, parameters, metrics, wall time, status."""
    row: Dict[str, Any] = {"run": spec.index, "seed": spec.seed}
    row.update(spec.params)
    t0 = time.perf_counter()
    try:
        res = _simulate(task, fixed, spec)
        row.update(metrics(res))
        row["status"] = "ok"
    except Exception as e:  # noqa: BLE001 -- a failed run is a row of the study
        row.update({m: math.nan for m in METRICS})
        row["status"] = f"{type(e).__name__}: {e}"
    row["wall_s"] = time.perf_counter() - t0
    return row


def _run_one_remote(task: Any, fixed: _Fixed, spec: RunSpec) -> Dict[str, Any]:
    """:func:`_run_one` inside a distributed worker: rayon capped to one thread first.

    A single task run uses no rayon pool (only the batch runners do, with pools of their
    own); ``RAYON_NUM_THREADS=1`` caps rayon's global pool should anything in the worker
    process start it, since the worker already runs one task per core.
    """
    os.environ["RAYON_NUM_THREADS"] = "1"
    return _run_one(task, fixed, spec)


class Study:
    """A study of ``task``: ``runs`` seeded repeats (or the explicit ``seeds``) of every
    combination of ``grid``.

    - ``grid``: ``{parameter: [values]}``, the Cartesian product of the lists, in key order;
    - ``uniform``: ``{parameter: (low, high)}``, a uniform draw per run from the run's seed
      (``numpy.random.default_rng(seed)``, keys in sorted order);
    - parameters are controller keywords (``CONTROLLER_KEYS``: kp, kd, partition_dt, motion,
      cone, force and the PI force loop's kf, ki, z_max, contact_loss,
      friction_compensation) or ``hfmc.simulate`` keywords (``SIMULATE_KEYS``: integrator,
      rtol, atol, gamma, t_end, output_dt, control_rate, delay); ``options`` fixes simulate keywords for every run (``controller``: a
      dict of controller keywords);
    - ``model_error``: half-widths ``{"mass": a, "com": a, "inertia": a, "links": [...]}``
      of ``task.robot.perturbed(seed=run seed)``, the plant's robot (the controller keeps
      the task's model), and ``plant``: keywords of ``hfmc.Plant`` (contact, friction,
      ft_noise, ...; its ``seed``, the sensor noise's, is the run's unless given);
    - run ``i``'s seed is ``base_seed + i`` unless ``seeds`` lists them (one per repeat).
    """

    def __init__(
        self,
        task: Any,
        *,
        runs: int = 1,
        seeds: Optional[Sequence[int]] = None,
        base_seed: int = 0,
        grid: Optional[Mapping[str, Sequence[Any]]] = None,
        uniform: Optional[Mapping[str, Tuple[float, float]]] = None,
        options: Optional[Mapping[str, Any]] = None,
        model_error: Optional[Mapping[str, Any]] = None,
        plant: Optional[Mapping[str, Any]] = None,
    ) -> None:
        params = list((grid or {}).keys()) + list((uniform or {}).keys())
        _check_keys("grid/uniform", params, CONTROLLER_KEYS + SIMULATE_KEYS)
        _check_keys(
            "options", list((options or {}).keys()), SIMULATE_KEYS + ("controller",)
        )
        if len(set(params)) != len(params):
            raise _hfmc_input_error("a parameter is both in grid and in uniform")
        for k, bounds in (uniform or {}).items():
            lo, hi = (float(b) for b in bounds)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise _hfmc_input_error(
                    f"uniform['{k}'] = {bounds!r}: needs finite (low, high), low <= high"
                )
        if seeds is None:
            if runs < 1:
                raise _hfmc_input_error(f"runs is {runs}, needs at least 1")
            seeds = [base_seed + i for i in range(runs)]
        if any(int(s) < 0 for s in seeds):
            raise _hfmc_input_error("seeds must be non-negative integers")
        self.task = task
        self.seeds = [int(s) for s in seeds]
        self.grid = {k: list(v) for k, v in (grid or {}).items()}
        self.uniform = {k: (float(a), float(b)) for k, (a, b) in (uniform or {}).items()}
        self.fixed = _Fixed(
            options=dict(options or {}),
            model_error=dict(model_error) if model_error is not None else None,
            plant=dict(plant) if plant is not None else None,
        )

    def specs(self) -> List[RunSpec]:
        """Every run: for each grid point (in order), each seed; the uniform draws made from
        the run's seed, so a spec is the same whoever builds it."""
        keys = list(self.grid)
        points = list(itertools.product(*(self.grid[k] for k in keys))) or [()]
        out: List[RunSpec] = []
        for point in points:
            for seed in self.seeds:
                params: Dict[str, Any] = dict(zip(keys, point))
                rng = np.random.default_rng(seed)
                for k in sorted(self.uniform):
                    lo, hi = self.uniform[k]
                    params[k] = float(rng.uniform(lo, hi))
                out.append(RunSpec(index=len(out), seed=seed, params=params))
        return out

    def run(
        self,
        backend: str = "threads",
        *,
        client: Any = None,
        address: Optional[str] = None,
        workers: Optional[int] = None,
    ) -> Any:
        """Runs every spec and returns the table (one row per run, in ``run`` order):
        ``run``, ``seed``, the parameters, :data:`METRICS`, ``wall_s`` (the worker's wall
        time of the run) and ``status`` ("ok" or the error of a failed run).

        ``backend``: "threads" (a local thread pool of ``workers`` threads, default the CPU
        count; a run releases the GIL while it integrates), "dask" (``client``: a
        ``dask.distributed.Client``, or ``address``: a scheduler address to connect to) or
        "ray" (``address`` for ``ray.init`` when Ray is not initialised yet; ``None``: a
        local Ray). ``study.replay(row)`` runs one row again alone.
        """
        import pandas as pd  # type: ignore[import-untyped, unused-ignore]

        specs = self.specs()
        if backend == "threads":
            rows = self._threads(specs, workers)
        elif backend == "dask":
            rows = self._dask(specs, client, address)
        elif backend == "ray":
            rows = self._ray(specs, address)
        else:
            raise _hfmc_input_error(
                f"backend is '{backend}', expected 'threads', 'dask' or 'ray'"
            )
        return pd.DataFrame(rows).sort_values("run", kind="stable").reset_index(drop=True)

    def _threads(self, specs: List[RunSpec], workers: Optional[int]) -> List[Dict[str, Any]]:
        n = workers or os.cpu_count() or 1
        with ThreadPoolExecutor(max_workers=n) as pool:
            return list(pool.map(lambda s: _run_one(self.task, self.fixed, s), specs))

    def _dask(
        self, specs: List[RunSpec], client: Any, address: Optional[str]
    ) -> List[Dict[str, Any]]:
        from dask.distributed import Client  # type: ignore[import-untyped, unused-ignore]

        own = client is None
        if own:
            client = Client(address) if address is not None else Client()
        try:
            # the task pickled once, sent to every worker; each spec ships alone
            task = client.scatter(self.task, broadcast=True)
            futures = [
                client.submit(_run_one_remote, task, self.fixed, s, pure=False) for s in specs
            ]
            return list(client.gather(futures))
        finally:
            if own:
                client.close()

    def _ray(self, specs: List[RunSpec], address: Optional[str]) -> List[Dict[str, Any]]:
        import ray  # type: ignore[import-untyped, unused-ignore]

        if not ray.is_initialized():
            ray.init(address=address)
        remote = ray.remote(num_cpus=1)(_run_one_remote).options(
            runtime_env={"env_vars": {"RAYON_NUM_THREADS": "1"}}
        )
        task = ray.put(self.task)
        return list(ray.get([remote.remote(task, self.fixed, s) for s in specs]))

    def spec(self, row: Any) -> RunSpec:
        """The spec of a table row (a pandas row, a mapping with ``run``, or a run index)."""
        index = int(row if isinstance(row, (int, np.integer)) else row["run"])
        specs = self.specs()
        if not 0 <= index < len(specs):
            raise _hfmc_input_error(f"run {index} is not in this study ({len(specs)} runs)")
        return specs[index]

    def replay(self, row: Any) -> Any:
        """That run alone, in this process: its :class:`hfmc.SimResult` (the same, bit for
        bit, as the run the table's row came from)."""
        return _simulate(self.task, self.fixed, self.spec(row))


def run(task: Any, backend: str = "threads", **kwargs: Any) -> Any:
    """``Study(task, **study keywords).run(backend, client=, address=, workers=)``."""
    run_kw = {k: kwargs.pop(k) for k in ("client", "address", "workers") if k in kwargs}
    return Study(task, **kwargs).run(backend, **run_kw)


def replay(study: Study, row: Any) -> Any:
    """Run ``row`` (a row of ``study``'s table, or a run index) alone: ``study.replay(row)``."""
    return study.replay(row)
