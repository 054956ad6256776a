"""hfmc: hybrid force/motion control of robot manipulators.

The dynamics run in Rust (``hfmc._hfmc``); every function takes array-likes and returns
new float64 numpy arrays. See ``specs/python-api.md`` for the surface.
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
    PointOnSurface,
    Robot,
    SimResult,
    __version__,
    solve_ivp,
)
from . import plot, scenarios

__all__ = [
    "ConstrainedRobot",
    "Constraint",
    "DiscOnPlane",
    "DiscOnSphere",
    "HfmcError",
    "HybridController",
    "InputError",
    "ModelError",
    "ModelWarning",
    "PointOnSurface",
    "Robot",
    "SimResult",
    "SolverError",
    "__version__",
    "plot",
    "scenarios",
    "solve_ivp",
]
