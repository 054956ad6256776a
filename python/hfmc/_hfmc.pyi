"""Type stubs of the extension module hfmc._hfmc (checked by mypy.stubtest)."""

import os
from typing import (
    Any,
    Callable,
    ClassVar,
    Iterable,
    Literal,
    Mapping,
    Optional,
    Protocol,
    Sequence,
    TypedDict,
    Union,
    final,
    overload,
)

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
    "JointReference",
    "ModelError",
    "ModelWarning",
    "Path",
    "Plant",
    "PointOnSurface",
    "PolishSphere",
    "Robot",
    "SimResult",
    "SolverError",
    "Task",
    "__version__",
    "custom",
    "great_circles",
    "polish_sphere",
    "raster",
    "run_batch",
    "simulate",
    "solve_ivp",
    "task_defaults",
    "waypoints",
]

__version__: str

_Vector = npt.NDArray[np.float64]
_Matrix = npt.NDArray[np.float64]

class ModelWarning(UserWarning):
    """A robot description loaded although part of it is suspect (names the link and why)."""

@final
class Robot:
    """A robot manipulator: its kinematic tree and the workspace of the dynamics."""

    @staticmethod
    def from_urdf(
        path: Union[str, os.PathLike[str]],
        gravity: npt.ArrayLike = (0.0, 0.0, -9.81),
        mimic: str = "independent",
        lock_joints: Optional[Mapping[str, float]] = None,
        inertia: str = "warn",
    ) -> Robot: ...
    @staticmethod
    def from_urdf_string(
        xml: str,
        gravity: npt.ArrayLike = (0.0, 0.0, -9.81),
        mimic: str = "independent",
        lock_joints: Optional[Mapping[str, float]] = None,
        inertia: str = "warn",
    ) -> Robot: ...
    @staticmethod
    def paper_arm() -> Robot: ...
    def with_tool(
        self,
        parent: str,
        name: str,
        offset: npt.ArrayLike,
        mass: float,
        com: npt.ArrayLike,
        inertia: npt.ArrayLike,
    ) -> Robot: ...
    def perturbed(
        self,
        mass: Union[None, float, npt.ArrayLike] = None,
        com: Union[None, float, npt.ArrayLike] = None,
        inertia: Union[None, float, npt.ArrayLike] = None,
        seed: Optional[int] = None,
        links: Optional[Sequence[str]] = None,
    ) -> Robot: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
    @staticmethod
    def _from_state(state: Any) -> Robot: ...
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
    @property
    def model_warnings(self) -> list[str]: ...
    @property
    def joints(self) -> list[dict[str, Any]]: ...
    @property
    def frames(self) -> list[dict[str, Any]]: ...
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
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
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
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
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
    @staticmethod
    def cylinder(point: npt.ArrayLike, axis: npt.ArrayLike, radius: float) -> PointOnSurface: ...
    @staticmethod
    def torus(
        center: npt.ArrayLike, axis: npt.ArrayLike, major: float, minor: float
    ) -> PointOnSurface: ...
    @property
    def surface(self) -> Optional[_ImplicitSurface]: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...

@final
class ConstrainedRobot:
    """A robot whose frame `frame` is held on a contact `constraint`."""

    def __new__(
        cls,
        robot: Robot,
        constraint: Constraint,
        frame: str = "ee",
        *,
        rank_condition_limit: float = ...,
        mass_condition_limit: float = ...,
        constraint_condition_limit: float = ...,
    ) -> ConstrainedRobot: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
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
    def lambda_from_wrench(self, q: npt.ArrayLike, wrench: npt.ArrayLike) -> _Vector: ...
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
    q: _Vector
    q_dot: _Vector
    measured_wrench: Optional[_Vector]
    lambda_measured: Optional[_Vector]
    lambda_ref: _Vector
    residual: _Vector
    residual_rate: _Vector
    normal_row: Optional[int]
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
    lambda_command: _Vector
    tau_friction: _Vector
    force_mode: Literal["contact", "approach"]

_MotionLaw = Union[str, Callable[[_MotionContext], npt.ArrayLike]]
_ForceLaw = Union[str, Callable[[_ForceContext], npt.ArrayLike]]
_WrenchField = Union[npt.ArrayLike, Callable[[_Matrix], npt.ArrayLike]]
_ContactLoss = Union[None, bool, Mapping[str, float]]
_FrictionCompensation = Union[None, float, Mapping[str, float]]
_MotionObserver = Union[None, float, Mapping[str, float]]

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
        kf: Optional[float] = None,
        ki: Optional[float] = None,
        z_max: Optional[float] = None,
        contact_loss: _ContactLoss = None,
        friction_compensation: _FrictionCompensation = None,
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
    def set_measured_wrench(self, wrench: Optional[npt.ArrayLike]) -> None: ...
    @property
    def measured_wrench(self) -> Optional[_Vector]: ...
    @property
    def force_mode(self) -> Literal["contact", "approach"]: ...
    def step(
        self,
        t: float,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        q_ref: npt.ArrayLike,
        qd_ref: npt.ArrayLike,
        qdd_ref: npt.ArrayLike,
    ) -> _StepOutput: ...
    def tau(
        self,
        t: float,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        q_ref: npt.ArrayLike,
        qd_ref: npt.ArrayLike,
        qdd_ref: npt.ArrayLike,
    ) -> _Vector: ...

# --- scenarios (hfmc.scenarios) -----------------------------------------------------------

_Controller = Literal["computed_torque", "augmented_pd"]
_Integrator = Literal["adams", "rk45", "rk23"]
_Recording = Literal["full", "states"]

class _SolverTrace(TypedDict):
    step: _Vector
    order: _Vector
    rhs_evals: _Vector
    rejected: _Vector

class _RunStats(TypedDict):
    steps: int
    rejected: int
    rhs_evals: int
    restarts: int
    wall_s: float

class _PlantEvent(TypedDict):
    t: float
    kind: Literal["lift_off", "touch_down"]
    normal_rate_before: float
    normal_rate_after: float

class _ConeCheck(TypedDict):
    samples: int
    outside: int
    worst_margin: float
    worst_t: float

@final
class Plant:
    """A plant that differs from the controller's ideal (docs/tasks.md, "Plant")."""

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
    def __new__(
        cls,
        robot: Optional[Robot] = None,
        contact: Literal["bilateral", "unilateral"] = "bilateral",
        restitution: float = 0.0,
        friction: float = 0.0,
        viscous_friction: float = 0.0,
        sliding_velocity_scale: Optional[float] = None,
        joint_friction: bool = False,
        torque_limits: bool = False,
        ft_noise: Optional[Union[float, npt.ArrayLike]] = None,
        ft_bias: Optional[npt.ArrayLike] = None,
        ft_cutoff_hz: Optional[float] = None,
        seed: int = 0,
        disturbance: Optional[Callable[[float], npt.ArrayLike]] = None,
    ) -> Plant: ...
    @property
    def contact(self) -> str: ...
    @property
    def restitution(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def viscous_friction(self) -> float: ...
    @property
    def sliding_velocity_scale(self) -> float: ...

@final
class SimResult:
    """The record of a run: every quantity of docs/polish-sphere.md §6 at every sample."""

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
    @staticmethod
    def _from_state(state: Any) -> SimResult: ...
    @property
    def t(self) -> _Vector: ...
    @property
    def q(self) -> _Matrix: ...
    @property
    def qd(self) -> _Matrix: ...
    @property
    def q_ref(self) -> _Matrix: ...
    @property
    def qd_ref(self) -> _Matrix: ...
    @property
    def qdd_ref(self) -> _Matrix: ...
    @property
    def tau(self) -> _Matrix: ...
    @property
    def tau_motion(self) -> _Matrix: ...
    @property
    def tau_force(self) -> _Matrix: ...
    @property
    def lam(self) -> _Matrix: ...
    @property
    def lam_ref(self) -> _Matrix: ...
    @property
    def force(self) -> _Matrix: ...
    @property
    def torque(self) -> _Matrix: ...
    @property
    def gap(self) -> _Vector: ...
    @property
    def axis_angle(self) -> _Vector: ...
    @property
    def cone_margin(self) -> _Vector: ...
    @property
    def omega(self) -> _Matrix: ...
    @property
    def position(self) -> _Matrix: ...
    @property
    def e_u(self) -> _Matrix: ...
    @property
    def ed_u(self) -> _Matrix: ...
    @property
    def ref_position(self) -> _Matrix: ...
    @property
    def ref_rotation(self) -> npt.NDArray[np.float64]: ...
    @property
    def ref_twist(self) -> _Matrix: ...
    @property
    def solver(self) -> _SolverTrace: ...
    @property
    def partition_index(self) -> npt.NDArray[np.int64]: ...
    @property
    def contact_state(self) -> npt.NDArray[np.int64]: ...
    @property
    def force_mode(self) -> npt.NDArray[np.int64]: ...
    @property
    def events(self) -> list[_PlantEvent]: ...
    @property
    def measured_wrench(self) -> _Matrix: ...
    @property
    def tau_applied(self) -> _Matrix: ...
    @property
    def friction_force(self) -> _Matrix: ...
    @property
    def cone_check(self) -> _ConeCheck: ...
    @property
    def stats(self) -> _RunStats: ...
    @property
    def metadata(self) -> dict[str, str]: ...
    @property
    def recording(self) -> _Recording: ...
    @property
    def robot(self) -> Robot: ...
    @property
    def dof(self) -> int: ...
    @property
    def dim(self) -> int: ...
    def save_mcap(
        self,
        path: Union[str, os.PathLike[str]],
        *,
        compression: Literal["zstd", "lz4", "none"] = "zstd",
        chunk_bytes: int = ...,  # 1 MiB: DEFAULT_CHUNK_BYTES in Rust
    ) -> None: ...
    def __len__(self) -> int: ...

@final
class PolishSphere:
    """The paper's polishing run (§10–11, docs/polish-sphere.md) as a configuration."""

    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __new__(
        cls,
        *,
        controller: _Controller = "computed_torque",
        integrator: _Integrator = "adams",
        rtol: float = 1e-6,
        atol: float = 1e-6,
        gamma: float = 5.0,
        t_end: float = 3.0,
        output_dt: float = 1e-3,
        kp: float = 10.0,
        kd: Optional[float] = None,
        normal_force: float = 20.0,
        plant_disc_mass: float = 2.0,
        partition_dt: float = 0.3,
        ik_grid_step: float = 1e-2,
        recording: _Recording = "full",
    ) -> PolishSphere: ...
    @property
    def controller(self) -> _Controller: ...
    @property
    def integrator(self) -> _Integrator: ...
    @property
    def rtol(self) -> float: ...
    @property
    def atol(self) -> float: ...
    @property
    def gamma(self) -> float: ...
    @property
    def t_end(self) -> float: ...
    @property
    def output_dt(self) -> float: ...
    @property
    def kp(self) -> float: ...
    @property
    def kd(self) -> float: ...
    @property
    def normal_force(self) -> float: ...
    @property
    def plant_disc_mass(self) -> float: ...
    @property
    def partition_dt(self) -> float: ...
    @property
    def ik_grid_step(self) -> float: ...
    @property
    def recording(self) -> _Recording: ...
    @property
    def metadata(self) -> dict[str, str]: ...
    def replace(self, **changes: Any) -> PolishSphere: ...
    def run(self) -> SimResult: ...
    def __eq__(self, value: object, /) -> bool: ...

def polish_sphere(
    *,
    controller: _Controller = "computed_torque",
    integrator: _Integrator = "adams",
    rtol: float = 1e-6,
    atol: float = 1e-6,
    gamma: float = 5.0,
    t_end: float = 3.0,
    output_dt: float = 1e-3,
    kp: float = 10.0,
    kd: Optional[float] = None,
    normal_force: float = 20.0,
    plant_disc_mass: float = 2.0,
    partition_dt: float = 0.3,
    ik_grid_step: float = 1e-2,
    recording: _Recording = "full",
) -> PolishSphere: ...

_Progress = Union[bool, Callable[[int, int], object]]

_BatchItem = Union[PolishSphere, Task, tuple[Task, Mapping[str, Any]]]

@overload
def run_batch(
    scenarios: Iterable[_BatchItem],
    *,
    threads: Optional[int] = None,
    progress: _Progress = True,
    errors: Literal["raise"] = "raise",
) -> list[SimResult]: ...
@overload
def run_batch(
    scenarios: Iterable[_BatchItem],
    *,
    threads: Optional[int] = None,
    progress: _Progress = True,
    errors: Literal["return"],
) -> list[Union[SimResult, HfmcError]]: ...

def solve_ivp(
    fun: Callable[[float, _Vector], npt.ArrayLike],
    t_span: tuple[float, float],
    y0: npt.ArrayLike,
    method: str = "adams",
    rtol: float = 1e-6,
    atol: float = 1e-6,
    t_eval: npt.ArrayLike | None = None,
    discontinuities: npt.ArrayLike | None = None,
    max_steps: int | None = None,
) -> dict[str, Any]: ...

# --- tasks (docs/tasks.md) ---------------------------------------------------------------

class _PathSample(TypedDict):
    pose: _Matrix
    twist: _Vector
    twist_dot: _Vector

@final
class Path:
    """A path of the tool frame (made by hfmc.paths.*)."""

    @property
    def duration(self) -> float: ...
    @property
    def breakpoints(self) -> list[float]: ...
    def eval(self, t: float) -> _PathSample: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...

def waypoints(
    constraint: Constraint,
    points: npt.ArrayLike,
    speed: Optional[float] = None,
    spin_rate: Optional[float] = None,
    heading: Optional[npt.ArrayLike] = None,
    time_law: Optional[str] = None,
    dwell: Optional[float] = None,
) -> Path: ...
def raster(
    plane: Constraint,
    corner: npt.ArrayLike,
    along: npt.ArrayLike,
    across: npt.ArrayLike,
    length: float,
    width: float,
    spacing: float,
    speed: Optional[float] = None,
    spin_rate: Optional[float] = None,
    heading: Optional[npt.ArrayLike] = None,
    dwell: Optional[float] = None,
) -> Path: ...
def great_circles(
    sphere: Constraint,
    points: Optional[npt.ArrayLike] = None,
    arc_durations: Optional[Sequence[float]] = None,
    spin_rate: Optional[float] = None,
) -> Path: ...
def custom(
    fn_: Callable[[float], tuple[npt.ArrayLike, npt.ArrayLike, npt.ArrayLike]],
    duration: float,
    breakpoints: Sequence[float] = ...,
) -> Path: ...

@final
class JointReference:
    """IK of a task along its path: eval(t) -> (q_d, qd_d, qdd_d)."""

    def eval(self, t: float) -> tuple[_Vector, _Vector, _Vector]: ...
    def sigma_min(self) -> tuple[float, float]: ...

@final
class Task:
    """A robot's tool frame on a constraint, following a path with a wrench."""

    def __new__(
        cls,
        robot: Robot,
        constraint: Constraint,
        path: Path,
        frame: str = "ee",
        wrench: Union[None, npt.ArrayLike, Callable[[float], npt.ArrayLike]] = None,
        q_seed: Optional[npt.ArrayLike] = None,
        rest_posture: Optional[npt.ArrayLike] = None,
    ) -> Task: ...
    @property
    def path(self) -> Path: ...
    @property
    def robot(self) -> Robot: ...
    @property
    def constraint(self) -> Constraint: ...
    @property
    def frame(self) -> str: ...
    def joint_reference(self) -> JointReference: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
    def controller(
        self,
        motion: Optional[_MotionLaw] = None,
        force: Optional[_ForceLaw] = None,
        kp: Optional[float] = None,
        kd: Optional[float] = None,
        partition_dt: Optional[float] = None,
        cone: str = "report",
        kf: Optional[float] = None,
        ki: Optional[float] = None,
        z_max: Optional[float] = None,
        contact_loss: _ContactLoss = None,
        friction_compensation: _FrictionCompensation = None,
        motion_ki: Optional[float] = None,
        motion_observer: _MotionObserver = None,
    ) -> HybridController: ...

def simulate(
    task: Task,
    controller: Optional[Union[HybridController, Mapping[str, Any]]] = None,
    integrator: Optional[str] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    gamma: Optional[float] = None,
    t_end: Optional[float] = None,
    output_dt: Optional[float] = None,
    plant: Optional[Plant] = None,
    control_rate: Optional[float] = None,
    delay: int = 0,
) -> SimResult: ...
def task_defaults() -> dict[str, Any]: ...
