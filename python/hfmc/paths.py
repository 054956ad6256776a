"""Paths of the tool frame (``docs/tasks.md``): the contact's pose over time.

Each function returns an :class:`hfmc.Path` (``duration``, ``breakpoints``, ``eval(t)`` ->
``{"pose": (4, 4), "twist": (6,), "twist_dot": (6,)}``, body frame) whose pose stays on the
constraint's manifold and whose twists are exact derivatives:

- :func:`waypoints` -- through points projected on the surface, rest to rest (quintic time
  law, peak speed ``speed``): geodesics on planes and spheres, projected chords otherwise;
- :func:`raster` -- back-and-forth strokes on a plane;
- :func:`great_circles` -- arcs on a sphere with the orientation transported (the paper's
  reference without points);
- :func:`custom` -- ``fn(t) -> (pose, twist, twist_dot)``.

Keywords left at ``None`` take the defaults Rust defines once (``hfmc._hfmc.task_defaults()``).
"""

from __future__ import annotations

from ._hfmc import Path, custom, great_circles, raster, waypoints

__all__ = ["Path", "custom", "great_circles", "raster", "waypoints"]
