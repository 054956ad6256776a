"""Ready-made simulations: the paper's polishing experiment and batches of its variants.

- :func:`polish_sphere` (``**options``) makes a :class:`PolishSphere`, the configuration of
  the run of ``docs/polish-sphere.md`` (von Wattenwyl, Clerici & Brauchli 2000, §10–11):
  ``controller="computed_torque" | "augmented_pd"``, ``integrator="adams" | "rk45" | "rk23"``,
  ``rtol=1e-6``, ``atol=1e-6``, ``gamma=5.0`` (stabilisation), ``t_end=3.0`` (≤ 3 s, the
  length of the path), ``output_dt=1e-3``, ``kp=10.0``, ``kd=None`` (``2·sqrt(kp)``,
  critically damped), ``normal_force=20.0`` (N), ``plant_disc_mass=2.0`` (kg; another
  value makes the plant's disc differ from the controller's model), ``partition_dt=0.3``
  (s between recomputed partitions), ``ik_grid_step=1e-2`` and ``recording="full" |
  "states"``. Every option is keyword-only; a bad value (unknown name, NaN, ``rtol <= 0``,
  ``t_end > 3``, ...) raises :class:`hfmc.InputError`.
- :meth:`PolishSphere.run` integrates it with the GIL released and returns an
  :class:`hfmc.SimResult`. If the integrator gives up part way it raises
  :class:`hfmc.SolverError` whose attribute ``partial`` is the ``SimResult`` recorded up to
  the failure (``err.partial.save_mcap(path)`` still works).
- :func:`run_batch` (also ``hfmc.run_batch``) runs many configurations in parallel — paper
  runs, and tasks (``hfmc.Task``) or ``(task, dict of hfmc.simulate's keywords)`` pairs
  (``docs/tasks.md``) — (a local thread pool,
  ``threads=None`` for one thread per core, the GIL released) and returns their results in
  input order, each bit for bit equal to the same configuration run alone.
  ``progress=True`` draws a text bar on ``sys.stderr``, ``False`` none, and a callable is
  called as ``progress(done, total)`` after each finished variant (from a worker thread,
  holding the GIL, one call at a time; an exception it raises stops the batch from
  starting further variants and is re-raised). ``errors="raise"`` (default) raises the
  exception of the first failing variant in input order once all have finished (with a
  note naming its index); ``errors="return"`` puts the exception objects in the list in
  place of the failed results. Ctrl-C stops the batch from starting further variants and
  raises ``KeyboardInterrupt`` once the running ones are done (a single ``run()`` cannot be
  interrupted).

A ``SimResult`` recorded with ``recording="states"`` has only ``t``, ``q``, ``qd``,
``solver``, ``stats`` and ``metadata``; its other arrays have 0 rows, and ``save_mcap``
refuses it (``InputError``). ``recording="states"`` is for quick batches.
"""

from __future__ import annotations

from ._hfmc import PolishSphere, SimResult, polish_sphere, run_batch

__all__ = ["PolishSphere", "SimResult", "polish_sphere", "run_batch"]
