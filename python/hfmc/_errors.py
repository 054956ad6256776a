"""The exception tree of hfmc: every error hfmc raises is an :class:`HfmcError`.

- :class:`ModelError` (also a ``ValueError``): a bad robot description — a URDF that does
  not parse, cannot be read (a missing file is a ``ModelError`` too, not an ``OSError``),
  or describes something hfmc cannot model (unsupported joint, loop, invalid inertia,
  massless subtree, a mimic joint with ``mimic="error"``, ...).
- :class:`InputError` (also a ``ValueError``): a bad argument — an array of the wrong shape,
  a NaN or infinity, an unknown frame or joint name, an invalid option value.
- :class:`SolverError` (a ``RuntimeError``): a numerical solve failed on valid input — an
  integrator or the conic solver, or the factorisation of a mass matrix that is not
  numerically positive definite.
"""

from __future__ import annotations

from typing import Any

__all__ = ["HfmcError", "InputError", "ModelError", "SolverError"]


class HfmcError(Exception):
    """Root of every exception hfmc raises."""

    __module__ = "hfmc"


class ModelError(HfmcError, ValueError):
    """A bad robot description (URDF parse error, unreadable file, unsupported model)."""

    __module__ = "hfmc"


class InputError(HfmcError, ValueError):
    """A bad argument: wrong shape, NaN or infinity, unknown name, invalid option."""

    __module__ = "hfmc"


class SolverError(HfmcError, RuntimeError):
    """A numerical solve failed (integrator, conic solver, mass-matrix factorisation).

    When a simulation aborts part way, ``partial`` holds the :class:`hfmc.SimResult` of
    everything recorded before the failure (``None`` otherwise).
    """

    __module__ = "hfmc"
    partial: Any = None
