"""Type stubs of the extension module hfmc._hfmc (checked by mypy.stubtest)."""

import os
from typing import Any, Callable, Mapping, Optional, Protocol, Sequence, TypedDict, Union, final

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

from ._errors import HfmcError as HfmcError
from ._errors import InputError as InputError
from ._errors import ModelError as ModelError
from ._errors import SolverError as SolverError

__all__ = [
    "ConstrainedRobot",
    "Constraint",
    "DiscOnPlane",
    "DiscOnSphere",
    "HfmcError",
    "HybridController",
    "InputError",
    "ModelError",
    "PointOnSurface",
    "Robot",
    "SolverError",
    "__version__",
]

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

class _ImplicitSurface(Protocol):
    """ψ(a) = 0, ψ > 0 outside; `a` is a (3,) float64 array (the tool position)."""

    def value(self, a: _Vector, /) -> float: ...
    def gradient(self, a: _Vector, /) -> npt.ArrayLike: ...
    def hessian(self, a: _Vector, /) -> npt.ArrayLike: ...

@disjoint_base
class Constraint:
    """A holonomic contact Ψ(g) = 0 of the tool frame: the base of the shipped contacts."""

    @property
    def name(self) -> str: ...
    @property
    def dim(self) -> int: ...
    @property
    def parameters(self) -> dict[str, str]: ...
    @property
    def cone(self) -> list[dict[str, Any]]: ...
    def residual(self, pose: npt.ArrayLike) -> _Vector: ...
    def jacobian(self, pose: npt.ArrayLike) -> _Matrix: ...
    def jacobian_dot(self, pose: npt.ArrayLike, twist: npt.ArrayLike) -> _Matrix: ...
    def cone_margin(self, lam: npt.ArrayLike) -> float: ...
    def lifts_off(self, lam: npt.ArrayLike) -> bool: ...
    def project_wrench(
        self,
        lam: npt.ArrayLike,
        *,
        max_iter: int = 50,
        time_limit: Optional[float] = None,
        tol: float = 1e-9,
        accept_almost_solved: bool = True,
    ) -> _Vector: ...
    def project_wrench_info(
        self,
        lam: npt.ArrayLike,
        *,
        max_iter: int = 50,
        time_limit: Optional[float] = None,
        tol: float = 1e-9,
        accept_almost_solved: bool = True,
    ) -> dict[str, Any]: ...

@final
class DiscOnSphere(Constraint):
    """An annular disc pressed on a sphere (paper (51)-(52)); defaults: the paper's sphere."""

    def __new__(
        cls,
        center: npt.ArrayLike = (1.0, 0.0, 0.2),
        radius: float = 0.4,
        rim_radius: float = 0.02,
    ) -> DiscOnSphere: ...
    @staticmethod
    def paper() -> DiscOnSphere: ...
    @property
    def center(self) -> _Vector: ...
    @property
    def radius(self) -> float: ...
    @property
    def rim_radius(self) -> float: ...
    @property
    def tan_alpha(self) -> float: ...

@final
class DiscOnPlane(Constraint):
    """A disc held flat on a plane."""

    def __new__(
        cls, point: npt.ArrayLike, normal: npt.ArrayLike, rim_radius: float
    ) -> DiscOnPlane: ...
    @property
    def point(self) -> _Vector: ...
    @property
    def normal(self) -> _Vector: ...
    @property
    def rim_radius(self) -> float: ...

@final
class PointOnSurface(Constraint):
    """The tool point on an implicit surface (m = 1, normal force λ ≥ 0)."""

    def __new__(cls, surface: _ImplicitSurface) -> PointOnSurface: ...
    @staticmethod
    def sphere(center: npt.ArrayLike, radius: float) -> PointOnSurface: ...
    @property
    def surface(self) -> Optional[_ImplicitSurface]: ...

@final
class ConstrainedRobot:
    """A robot whose frame `frame` is held on a contact `constraint`."""

    def __new__(cls, robot: Robot, constraint: Constraint, frame: str = "ee") -> ConstrainedRobot: ...
    @property
    def robot(self) -> Robot: ...
    @property
    def constraint(self) -> Constraint: ...
    @property
    def frame(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def free_dof(self) -> int: ...
    def residual(self, q: npt.ArrayLike) -> _Vector: ...
    def constraint_jacobian(self, q: npt.ArrayLike) -> _Matrix: ...
    def constraint_bias(self, q: npt.ArrayLike, v: npt.ArrayLike) -> _Vector: ...
    def forward_dynamics(
        self, q: npt.ArrayLike, v: npt.ArrayLike, tau: npt.ArrayLike
    ) -> tuple[_Vector, _Vector]: ...
    def split_torque(self, q: npt.ArrayLike, tau: npt.ArrayLike) -> tuple[_Vector, _Vector]: ...
    def lambda_desired(self, q: npt.ArrayLike, wrench: npt.ArrayLike) -> _Vector: ...
    def mass_lambda(self, q: npt.ArrayLike) -> _Matrix: ...
    def projectors(self, q: npt.ArrayLike) -> tuple[_Matrix, _Matrix]: ...
    def c_lambda_qdot_plus_n_lambda(self, q: npt.ArrayLike, v: npt.ArrayLike) -> _Vector: ...
    def contact_wrench(self, q: npt.ArrayLike, lam: npt.ArrayLike) -> _Vector: ...
    def contact_torques(self, q: npt.ArrayLike, lam: npt.ArrayLike) -> _Vector: ...
    def partition(self, q: npt.ArrayLike) -> _Matrix: ...
    def cone_margin(self, lam: npt.ArrayLike) -> float: ...
    def lifts_off(self, lam: npt.ArrayLike) -> bool: ...
    def project_wrench(
        self,
        lam: npt.ArrayLike,
        *,
        max_iter: int = 50,
        time_limit: Optional[float] = None,
        tol: float = 1e-9,
        accept_almost_solved: bool = True,
    ) -> _Vector: ...

class _MotionContext(TypedDict):
    t: float
    u: _Vector
    u_dot: _Vector
    u_ref: _Vector
    u_dot_ref: _Vector
    u_ddot_ref: _Vector
    e_u: _Vector
    e_u_dot: _Vector
    m_u: _Matrix
    n_u: _Vector
    c_u_u_dot_plus_n_u: _Vector
    c_u: Optional[_Matrix]

class _ForceContext(TypedDict):
    t: float
    lambda_ref: _Vector
    m_lambda: _Matrix
    c_lambda_q_dot_plus_n_lambda: _Vector

class _StepOutput(TypedDict):
    tau: _Vector
    tau_motion: _Vector
    tau_force: _Vector
    tau_u: _Vector
    tau_lambda: _Vector
    lambda_ref: _Vector
    lambda_ref_raw: _Vector
    cone_margin: float
    projected: bool
    lifts_off: bool
    e_u: _Vector
    ed_u: _Vector
    u_ref: _Vector
    u_dot_ref: _Vector
    u_ddot_ref: _Vector
    c_lambda_q_dot_plus_n_lambda: _Vector
    partition_index: int

_MotionLaw = Union[str, Callable[[_MotionContext], npt.ArrayLike]]
_ForceLaw = Union[str, Callable[[_ForceContext], npt.ArrayLike]]
_WrenchField = Union[npt.ArrayLike, Callable[[_Matrix], npt.ArrayLike]]

@final
class HybridController:
    """The hybrid force/motion controller (34) of the paper."""

    def __new__(
        cls,
        sys: ConstrainedRobot,
        motion: Optional[_MotionLaw] = "computed_torque",
        force: Optional[_ForceLaw] = "computed_torque",
        kp: Optional[npt.ArrayLike] = 10.0,
        kd: Optional[npt.ArrayLike] = None,
        partitions: Union[None, npt.ArrayLike, Sequence[tuple[float, npt.ArrayLike]]] = None,
        wrench: Optional[_WrenchField] = (0.0, 0.0, 20.0, 0.0, 0.0, 0.0),
        cone: str = "report",
        projector_options: Optional[dict[str, Any]] = None,
    ) -> HybridController: ...
    @property
    def sys(self) -> ConstrainedRobot: ...
    @property
    def motion(self) -> str: ...
    @property
    def force(self) -> str: ...
    @property
    def cone(self) -> str: ...
    @property
    def kp(self) -> _Matrix: ...
    @property
    def kd(self) -> _Matrix: ...
    @property
    def partitions(self) -> Optional[list[tuple[float, _Matrix]]]: ...
    def step(
        self,
        t: float,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        q_ref: npt.ArrayLike,
        qd_ref: npt.ArrayLike,
        qdd_ref: npt.ArrayLike,
    ) -> _StepOutput: ...
