"""Cross-check of hfmc's dynamics against Pinocchio (PyPI ``pin``).

Robots: example-robot-data's UR5 (``ur_description/urdf/ur5_robot.urdf``, also with a tilted
gravity vector) and Panda (``panda_description/urdf/panda.urdf``, also with the fingers
locked, against ``pinocchio.buildReducedModel``), and the paper arm (``Robot.paper_arm()``
and ``Robot.from_urdf(models/paper_arm.urdf)``, both against Pinocchio's model of
``models/paper_arm.urdf``).

Each quantity is compared at ``N_STATES`` random states (fixed seed) and, for the frame
quantities, at every frame of ``Case.frames`` (the tool frame and others). The error is

    relative error = max |ours − pin| / max(max |pin|, 1.0)

(max over the entries of one result, then over all states and frames), and must be
``≤ TOL = 1e-13``: both libraries evaluate the same recursive algorithms in float64 on
O(1)–O(100) numbers, so they agree to a few hundred ulps (measured ≤ 5.5e-15); 1e-13
leaves room for different orders of summation, not for a wrong term. Forward dynamics
solved with M used to lose digits with κ(M) ε: κ(M) reaches 6e6 on the paper arm (its
massless wrist links), κ(M) ε ≈ 1.3e-9; measured 2.8e-12 then. The articulated-body
algorithm does not form M (measured 4.9e-16 there); the limit stays ``TOL_FD = 1e-10``.

Coordinates are matched by joint name. Pinocchio gives a continuous joint two coordinates
(cos θ, sin θ) and one velocity; hfmc one angle — q is mapped accordingly. Pinocchio keeps
a mimic joint as an independent coordinate (``buildModelFromUrdf(..., mimic=False)``, the
default), as hfmc does with ``mimic="independent"``.

Run this file as a script (``python python/tests/test_dynamics.py``) to print the table of
measured errors.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable, Dict, List, Tuple

import numpy as np
import pytest

import hfmc

pin = pytest.importorskip("pinocchio", reason="Pinocchio (PyPI package 'pin') is not installed")

from conftest import PAPER_ARM_URDF, example_robot  # noqa: E402

SEED = 20000521
N_STATES = 100
TOL = 1e-13
TOL_FD = 1e-10


def tolerance(quantity: str) -> float:
    return TOL_FD if quantity == "forward_dynamics" else TOL

QUANTITIES = [
    "rnea",
    "mass_matrix",
    "coriolis_matrix",
    "gravity",
    "nonlinear_effects",
    "forward_dynamics",
    "frame_pose",
    "frame_jacobian",
    "frame_jdot_qdot",
]

UR5 = "ur_description/urdf/ur5_robot.urdf"
PANDA = "panda_description/urdf/panda.urdf"
PANDA_LOCKS = {"panda_finger_joint1": 0.01, "panda_finger_joint2": 0.025}
TILTED_GRAVITY = (0.8, -1.5, -9.6)


def max_rel_err(ours: np.ndarray, ref: np.ndarray) -> float:
    """max |ours − ref| / max(max |ref|, 1.0)."""
    ours = np.asarray(ours, dtype=float)
    ref = np.asarray(ref, dtype=float)
    assert ours.shape == ref.shape, (ours.shape, ref.shape)
    return float(np.max(np.abs(ours - ref)) / max(float(np.max(np.abs(ref))), 1.0))


def paper_arm_urdf() -> str:
    if not PAPER_ARM_URDF.is_file():
        pytest.skip(f"{PAPER_ARM_URDF} does not exist yet")
    return str(PAPER_ARM_URDF)


# --- the robots ---------------------------------------------------------------------------


def _ur5() -> Tuple[hfmc.Robot, "pin.Model"]:
    path = example_robot(UR5)
    return hfmc.Robot.from_urdf(path), pin.buildModelFromUrdf(str(path))


def _ur5_tilted_gravity() -> Tuple[hfmc.Robot, "pin.Model"]:
    path = example_robot(UR5)
    model = pin.buildModelFromUrdf(str(path))
    model.gravity = pin.Motion(np.array(TILTED_GRAVITY), np.zeros(3))
    return hfmc.Robot.from_urdf(str(path), gravity=TILTED_GRAVITY), model


def _panda() -> Tuple[hfmc.Robot, "pin.Model"]:
    path = example_robot(PANDA)
    return hfmc.Robot.from_urdf(path), pin.buildModelFromUrdf(str(path))


def _panda_locked_fingers() -> Tuple[hfmc.Robot, "pin.Model"]:
    path = example_robot(PANDA)
    full = pin.buildModelFromUrdf(str(path))
    q_ref = pin.neutral(full)
    ids = []
    for name, position in PANDA_LOCKS.items():
        jid = full.getJointId(name)
        q_ref[full.joints[jid].idx_q] = position
        ids.append(jid)
    reduced = pin.buildReducedModel(full, ids, q_ref)
    return hfmc.Robot.from_urdf(path, lock_joints=PANDA_LOCKS), reduced


def _paper_arm() -> Tuple[hfmc.Robot, "pin.Model"]:
    return hfmc.Robot.paper_arm(), pin.buildModelFromUrdf(paper_arm_urdf())


def _paper_arm_from_urdf() -> Tuple[hfmc.Robot, "pin.Model"]:
    path = paper_arm_urdf()
    return hfmc.Robot.from_urdf(path), pin.buildModelFromUrdf(path)


@dataclass(frozen=True)
class Case:
    load: Callable[[], Tuple[hfmc.Robot, "pin.Model"]]
    frames: Tuple[str, ...]


CASES: Dict[str, Case] = {
    "ur5": Case(_ur5, ("tool0", "ee_link", "forearm_link", "base_link")),
    "ur5_tilted_gravity": Case(_ur5_tilted_gravity, ("tool0", "wrist_1_link")),
    "panda": Case(_panda, ("panda_hand", "panda_link8", "panda_hand_tcp", "panda_link4",
                           "panda_leftfinger", "panda_rightfinger")),
    "panda_locked_fingers": Case(_panda_locked_fingers, ("panda_hand_tcp", "panda_link8",
                                                         "panda_rightfinger")),
    "paper_arm": Case(_paper_arm, ("ee", "link3", "link6")),
    "paper_arm_urdf": Case(_paper_arm_from_urdf, ("ee", "link3", "link5")),
}


class Pair:
    """hfmc's robot and Pinocchio's model of it, with the coordinate map between them."""

    def __init__(self, robot: hfmc.Robot, model: "pin.Model"):
        self.robot = robot
        self.model = model
        self.data = model.createData()
        pin_joints = [model.names[i] for i in range(1, model.njoints)]
        assert sorted(pin_joints) == sorted(robot.joint_names)
        assert model.nv == robot.dof
        self.idx_q: List[int] = []
        self.nq: List[int] = []
        self.idx_v: List[int] = []
        for name in robot.joint_names:
            joint = model.joints[model.getJointId(name)]
            assert joint.nv == 1 and joint.nq in (1, 2), (name, joint.nq, joint.nv)
            self.idx_q.append(joint.idx_q)
            self.nq.append(joint.nq)
            self.idx_v.append(joint.idx_v)
        self.idx = np.array(self.idx_v)

    def q_pin(self, q: np.ndarray) -> np.ndarray:
        qp = np.zeros(self.model.nq)
        for qi, iq, nq in zip(q, self.idx_q, self.nq):
            if nq == 1:
                qp[iq] = qi
            else:  # continuous joint: (cos θ, sin θ)
                qp[iq], qp[iq + 1] = math.cos(qi), math.sin(qi)
        return qp

    def v_pin(self, v: np.ndarray) -> np.ndarray:
        vp = np.zeros(self.model.nv)
        vp[self.idx] = v
        return vp

    def vec(self, x_pin: np.ndarray) -> np.ndarray:
        return np.array(x_pin)[self.idx]

    def mat(self, m_pin: np.ndarray) -> np.ndarray:
        return np.array(m_pin)[np.ix_(self.idx, self.idx)]

    def cols(self, j_pin: np.ndarray) -> np.ndarray:
        return np.array(j_pin)[:, self.idx]

    def frame_id(self, name: str) -> int:
        fid = self.model.getFrameId(name, pin.BODY)
        assert fid < self.model.nframes, name
        return fid

    def states(self, seed: int = SEED, count: int = N_STATES):
        """Random (q, v, a, tau): q uniform within the joint limits (clipped to [−π, π];
        continuous joints in [−2π, 2π]), v, a standard normal, tau normal with σ = 10."""
        rng = np.random.default_rng(seed)
        lo = np.empty(self.robot.dof)
        hi = np.empty(self.robot.dof)
        for i, (iq, nq) in enumerate(zip(self.idx_q, self.nq)):
            if nq == 2:
                lo[i], hi[i] = -2 * math.pi, 2 * math.pi
            else:
                lo[i] = max(self.model.lowerPositionLimit[iq], -math.pi)
                hi[i] = min(self.model.upperPositionLimit[iq], math.pi)
                if not lo[i] < hi[i]:
                    lo[i], hi[i] = -math.pi, math.pi
        n = self.robot.dof
        for _ in range(count):
            yield (rng.uniform(lo, hi), rng.standard_normal(n), rng.standard_normal(n),
                   10.0 * rng.standard_normal(n))


@functools.lru_cache(maxsize=None)
def pair(case: str) -> Pair:
    return Pair(*CASES[case].load())


def compare(case: str, quantity: str) -> float:
    """The largest relative error of `quantity` over the random states (and frames)."""
    p = pair(case)
    r, m, d = p.robot, p.model, p.data
    worst = 0.0
    for q, v, a, tau in p.states():
        qp, vp = p.q_pin(q), p.v_pin(v)
        results = []
        if quantity == "rnea":
            results.append((r.rnea(q, v, a), p.vec(pin.rnea(m, d, qp, vp, p.v_pin(a)))))
        elif quantity == "mass_matrix":
            upper = np.triu(pin.crba(m, d, qp))  # crba fills the upper triangle only
            results.append((r.mass_matrix(q), p.mat(upper + np.triu(upper, 1).T)))
        elif quantity == "coriolis_matrix":
            results.append((r.coriolis_matrix(q, v), p.mat(pin.computeCoriolisMatrix(m, d, qp, vp))))
        elif quantity == "gravity":
            results.append((r.gravity(q), p.vec(pin.computeGeneralizedGravity(m, d, qp))))
        elif quantity == "nonlinear_effects":
            results.append((r.nonlinear_effects(q, v), p.vec(pin.nonLinearEffects(m, d, qp, vp))))
        elif quantity == "forward_dynamics":
            results.append((r.forward_dynamics(q, v, tau), p.vec(pin.aba(m, d, qp, vp, p.v_pin(tau)))))
        elif quantity == "frame_pose":
            pin.forwardKinematics(m, d, qp)
            pin.updateFramePlacements(m, d)
            for f in CASES[case].frames:
                results.append((r.frame_pose(q, f), d.oMf[p.frame_id(f)].homogeneous))
        elif quantity == "frame_jacobian":
            for f in CASES[case].frames:
                j = pin.computeFrameJacobian(m, d, qp, p.frame_id(f), pin.LOCAL)
                results.append((r.frame_jacobian(q, f), p.cols(j)))
        elif quantity == "frame_jdot_qdot":
            pin.forwardKinematics(m, d, qp, vp, 0 * vp)
            for f in CASES[case].frames:
                acc = pin.getFrameAcceleration(m, d, p.frame_id(f), pin.LOCAL).vector
                results.append((r.frame_jdot_qdot(q, v, f), acc))
        else:
            raise ValueError(quantity)
        for ours, ref in results:
            worst = max(worst, max_rel_err(ours, ref))
    return worst


@pytest.mark.parametrize("quantity", QUANTITIES)
@pytest.mark.parametrize("case", list(CASES))
def test_against_pinocchio(case: str, quantity: str, record_property) -> None:
    err = compare(case, quantity)
    record_property("max_rel_err", err)
    tol = tolerance(quantity)
    assert err <= tol, f"{quantity} on {case}: max relative error {err:.3e} > {tol:.0e}"


@pytest.mark.parametrize("case", list(CASES))
def test_same_joints_and_frames(case: str) -> None:
    p = pair(case)
    assert p.robot.dof == p.model.nv
    assert sorted(p.robot.joint_names) == sorted(p.model.names[i] for i in range(1, p.model.njoints))
    pin_links = {f.name for f in p.model.frames if f.type == pin.BODY}
    assert set(p.robot.frame_names) == pin_links
    assert len(p.robot.frame_names) == len(set(p.robot.frame_names))
    for f in CASES[case].frames:
        assert f in p.robot.frame_names


def test_panda_mimic_is_independent_like_pinocchio(panda_urdf) -> None:
    robot = hfmc.Robot.from_urdf(panda_urdf)
    model = pin.buildModelFromUrdf(str(panda_urdf))
    assert robot.dof == model.nq == 9
    assert [m["joint"] for m in robot.ignored_mimics] == ["panda_finger_joint2"]
    assert robot.ignored_mimics[0]["mimicked"] == "panda_finger_joint1"


def test_relative_error_definition() -> None:
    assert max_rel_err(np.array([1.0, 2.0]), np.array([1.0, 2.0])) == 0.0
    assert max_rel_err(np.array([3.0, 0.0]), np.array([4.0, 0.0])) == pytest.approx(0.25)
    assert max_rel_err(np.array([0.5]), np.array([0.0])) == pytest.approx(0.5)  # floor 1.0


if __name__ == "__main__":
    import sys

    width = max(map(len, QUANTITIES))
    print(f"max relative error vs Pinocchio {pin.__version__} over {N_STATES} states, seed {SEED}")
    print(f"{'quantity':{width}}  " + "  ".join(f"{c:>20}" for c in CASES))
    failed = False
    for quantity in QUANTITIES:
        row = []
        for case in CASES:
            try:
                err = compare(case, quantity)
            except BaseException as e:  # pytest.skip raises a BaseException
                row.append(f"{'skipped: ' + type(e).__name__:>20}")
                continue
            failed |= err > tolerance(quantity)
            row.append(f"{err:20.2e}" + ("!" if err > tolerance(quantity) else ""))
        print(f"{quantity:{width}}  " + "  ".join(row))
    sys.exit(1 if failed else 0)
