"""Type stubs of the extension module hfmc._hfmc (checked by mypy.stubtest)."""

import os
from typing import Any, Mapping, Optional, Union, final

import numpy as np
import numpy.typing as npt

from ._errors import HfmcError as HfmcError
from ._errors import InputError as InputError
from ._errors import ModelError as ModelError
from ._errors import SolverError as SolverError

__all__ = ["HfmcError", "InputError", "ModelError", "Robot", "SolverError", "__version__"]

__version__: str

_Vector = npt.NDArray[np.float64]
_Matrix = npt.NDArray[np.float64]

@final
class Robot:
    """A robot manipulator: its kinematic tree and the workspace of the dynamics."""

    @staticmethod
    def from_urdf(
        path: Union[str, os.PathLike[str]],
        gravity: npt.ArrayLike = (0.0, 0.0, -9.81),
        mimic: str = "independent",
        lock_joints: Optional[Mapping[str, float]] = None,
    ) -> Robot: ...
    @staticmethod
    def from_urdf_string(
        xml: str,
        gravity: npt.ArrayLike = (0.0, 0.0, -9.81),
        mimic: str = "independent",
        lock_joints: Optional[Mapping[str, float]] = None,
    ) -> Robot: ...
    @staticmethod
    def paper_arm() -> Robot: ...
    @property
    def name(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def frame_names(self) -> list[str]: ...
    @property
    def gravity_vector(self) -> _Vector: ...
    @property
    def ignored_mimics(self) -> list[dict[str, Any]]: ...
    def rnea(self, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike) -> _Vector: ...
    def mass_matrix(self, q: npt.ArrayLike) -> _Matrix: ...
    def coriolis_matrix(self, q: npt.ArrayLike, v: npt.ArrayLike) -> _Matrix: ...
    def gravity(self, q: npt.ArrayLike) -> _Vector: ...
    def nonlinear_effects(self, q: npt.ArrayLike, v: npt.ArrayLike) -> _Vector: ...
    def forward_dynamics(
        self, q: npt.ArrayLike, v: npt.ArrayLike, tau: npt.ArrayLike
    ) -> _Vector: ...
    def frame_pose(self, q: npt.ArrayLike, frame: str) -> _Matrix: ...
    def frame_jacobian(self, q: npt.ArrayLike, frame: str) -> _Matrix: ...
    def frame_jdot_qdot(self, q: npt.ArrayLike, v: npt.ArrayLike, frame: str) -> _Vector: ...
    def frame_velocity(self, q: npt.ArrayLike, v: npt.ArrayLike, frame: str) -> _Vector: ...
