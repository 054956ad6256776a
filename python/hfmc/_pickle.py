"""Pickle support of the extension classes (``crates/hfmc-py/src/pickling.rs``).

pyo3 classes cannot pickle themselves: each one's ``__reduce__`` returns a call of
:func:`_rebuild`, a plain module-level function that ``pickle``, ``cloudpickle``, Dask and
Ray all find by name.
"""

from __future__ import annotations

import importlib
from typing import Any, Dict, Optional, Tuple


def _rebuild(
    owner: Any, name: Optional[str], args: Tuple[Any, ...], kwargs: Optional[Dict[str, Any]]
) -> Any:
    """``owner.name(*args, **kwargs)`` (``owner(*args, **kwargs)`` when ``name`` is None);
    ``owner`` a class or the name of a module."""
    if isinstance(owner, str):
        owner = importlib.import_module(owner)
    target = owner if name is None else getattr(owner, name)
    return target(*args, **(kwargs or {}))
