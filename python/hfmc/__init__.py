"""hfmc: hybrid force/motion control of robot manipulators.

The dynamics run in Rust (``hfmc._hfmc``); every function takes array-likes and returns
new float64 numpy arrays. The surface is in the README, in
``docs/tasks.md`` and in the typed stubs (``_hfmc.pyi``).
"""

from __future__ import annotations

# _errors first: the extension module imports the exception classes from it at init.
from ._errors import HfmcError, InputError, ModelError, SolverError
from ._hfmc import (
    ConstrainedRobot,
    Constraint,
    DiscOnPlane,
    DiscOnSphere,
    HybridController,
    ModelWarning,
    JointReference,
    Path,
    Plant,
    PointOnSurface,
    Robot,
    SimResult,
    Task,
    __version__,
    run_batch,
    simulate,
    solve_ivp,
)
from . import paths, plot, scenarios, sweep

__all__ = [
    "ConstrainedRobot",
    "Constraint",
    "DiscOnPlane",
    "DiscOnSphere",
    "HfmcError",
    "HybridController",
    "InputError",
    "JointReference",
    "ModelError",
    "ModelWarning",
    "Path",
    "Plant",
    "PointOnSurface",
    "Robot",
    "SimResult",
    "SolverError",
    "Task",
    "__version__",
    "paths",
    "plot",
    "run_batch",
    "scenarios",
    "simulate",
    "solve_ivp",
    "sweep",
]
