"""hfmc.Plant and hfmc.simulate(plant=..., control_rate=..., delay=...) (docs/tasks.md, "Plant")."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import hfmc

# models/cartesian_xyz.urdf (the Rust plant tests' robot too), with joint friction on y
CARTESIAN = (
    (Path(__file__).resolve().parents[2] / "models" / "cartesian_xyz.urdf")
    .read_text()
    .replace(
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1000" velocity="1"/>',
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1000" velocity="1"/>\n'
        '    <dynamics damping="2.0" friction="0.5"/>',
        1,
    )
)
assert "<dynamics" in CARTESIAN


class Floor:
    """The plane z = 0."""

    def value(self, a):
        return float(a[2])

    def gradient(self, a):
        return np.array([0.0, 0.0, 1.0])

    def hessian(self, a):
        return np.zeros((3, 3))


def cartesian_task(wrench=(0, 0, 20, 0, 0, 0)):
    robot = hfmc.Robot.from_urdf_string(CARTESIAN)
    floor = hfmc.PointOnSurface(Floor())
    path = hfmc.paths.waypoints(floor, [(0.0, 0.0, 0.0), (0.04, 0.02, 0.0)])
    return hfmc.Task(robot, floor, path, frame="tool", wrench=wrench)


def step_force(t):
    return (0, 0, -5.0 if 0.3 <= t < 0.5 else 20.0, 0, 0, 0)


def test_lift_off_and_touch_down_match_the_closed_form():
    task = cartesian_task(step_force)
    plant = hfmc.Plant(contact="unilateral")
    res = hfmc.simulate(task, plant=plant, control_rate=1000.0, rtol=1e-10, atol=1e-12,
                        t_end=1.0)
    # z̈ = −λ_d / m_z in flight (m_z = 1.5 kg): see crates/hfmc-sim/tests/plant_liftoff.rs
    t1, t2 = 300 * 1e-3, 500 * 1e-3
    a1, a2 = 5 / 1.5, 20 / 1.5
    z2, v2 = 0.5 * a1 * (t2 - t1) ** 2, a1 * (t2 - t1)
    s = (v2 + math.sqrt(v2 * v2 + 2 * a2 * z2)) / a2
    kinds = [e["kind"] for e in res.events]
    assert kinds == ["lift_off", "touch_down"]
    lo, td = res.events
    assert abs(lo["t"] - t1) < 1e-6
    assert abs(td["t"] - (t2 + s)) < 1e-6
    assert abs(td["normal_rate_before"] - (v2 - a2 * s)) < 1e-6
    k = len(res)
    assert res.contact_state.shape == (k,)
    # an output on the lift-off sample is recorded after it
    flying = (res.t >= lo["t"] - 1e-12) & (res.t < td["t"])
    assert np.all(res.contact_state[flying] == 0) and np.all(res.contact_state[~flying] == 1)
    assert res.measured_wrench.shape == (k, 6) and res.tau_applied.shape == (k, 3)
    assert res.friction_force.shape == (k, 3)
    # λ_n ≥ 0 in contact, no penetration
    assert res.force[~flying, 2].min() >= -1e-9
    assert res.gap.min() >= -1e-9


def test_the_task_controller_is_the_one_simulate_uses():
    task = cartesian_task()
    ctl = task.controller(kp=400.0, kd=40.0)
    a = hfmc.simulate(task, controller=ctl, plant=hfmc.Plant(), control_rate=500.0, t_end=0.3)
    b = hfmc.simulate(task, controller={"kp": 400.0, "kd": 40.0}, plant=hfmc.Plant(),
                      control_rate=500.0, t_end=0.3)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    # and its torque at a recorded sample is what simulate applied (no delay, no limits)
    i = 100  # t = 0.1 s, a control sample at 500 Hz
    q_d, qd_d, qdd_d = task.joint_reference().eval(a.t[i])
    out = ctl.step(a.t[i], a.q[i], a.qd[i], q_d, qd_d, qdd_d)
    assert np.allclose(out["tau"], a.tau_applied[i], rtol=0, atol=1e-9)


def test_delay_shifts_the_applied_torque_by_whole_samples():
    task = cartesian_task()
    res = hfmc.simulate(task, plant=hfmc.Plant(), control_rate=1000.0, delay=2, t_end=0.1)
    # output_dt = 1 ms = one sample: the torque applied at sample k is the command of k − 2
    # (t_end = 0.1 s itself is no sample: the last row repeats the one before)
    assert np.allclose(res.tau_applied[10:-1], res.tau[8:-3], rtol=0, atol=1e-12)
    assert np.array_equal(res.tau_applied[-1], res.tau_applied[-2])


def test_sensor_noise_is_seeded_and_has_its_sigma():
    task = cartesian_task()
    runs = [hfmc.simulate(task, plant=hfmc.Plant(ft_noise=0.5, seed=s), control_rate=1000.0,
                          t_end=1.0) for s in (7, 7, 8)]
    assert np.array_equal(runs[0].measured_wrench, runs[1].measured_wrench)
    assert not np.array_equal(runs[0].measured_wrench, runs[2].measured_wrench)
    err = runs[0].measured_wrench[:, 2] - runs[0].force[:, 2]
    # the controller reacts to nothing measured (feedforward law): the error is the noise;
    # 1001 samples of σ = 0.5 give the sample σ within ~5 % (3 standard errors)
    assert abs(err.std() - 0.5) < 0.05


def test_coulomb_friction_opposes_sliding_with_mu_lambda():
    task = cartesian_task()
    plant = hfmc.Plant(friction=0.3)
    # stiff motion gains: with K_P = 10 the 6 N of friction would hold the tool (sticking)
    res = hfmc.simulate(task, controller={"kp": 400.0, "kd": 40.0}, plant=plant,
                        control_rate=1000.0, t_end=1.0)
    speed = np.linalg.norm(res.qd[:, :2], axis=1)  # the tool frame is the world's (Cartesian)
    sliding = np.flatnonzero(speed > 0.01)  # ≫ v_s = 1e-3 m/s: v/√(v² + v_s²) > 1 − 5e-3
    assert len(sliding) > 200
    vs = plant.sliding_velocity_scale
    for i in sliding:
        f, lam_n, v = res.friction_force[i], res.force[i, 2], res.qd[i, :2]
        # the regularised Coulomb law, |f_t| = μ λ_n |v_t| / √(|v_t|² + v_s²), to round-off
        s = np.linalg.norm(v)
        assert abs(np.linalg.norm(f) - 0.3 * lam_n * s / np.hypot(s, vs)) < 1e-9 * lam_n
        assert abs(np.linalg.norm(f) - 0.3 * lam_n) < 5e-3 * lam_n
        assert np.dot(f[:2], v) < 0 and abs(f[2]) < 1e-12
    # another scale is the user's to choose, and pickles
    p2 = pickle.loads(pickle.dumps(hfmc.Plant(friction=0.3, sliding_velocity_scale=1e-4)))
    assert p2.sliding_velocity_scale == 1e-4
    # a perfect sensor reads the whole contact force, friction included (under sampled
    # control: the reading at the sample, recorded after it)
    i = sliding[len(sliding) // 2]
    assert np.allclose(res.measured_wrench[i, :3], res.force[i], atol=1e-9)


def test_disturbance_and_joint_friction_act_and_exceptions_propagate():
    task = cartesian_task()
    pull = hfmc.Plant(contact="unilateral",
                      disturbance=lambda t: (0, 0, 60.0 if 0.2 <= t < 0.22 else 0.0, 0, 0, 0))
    res = hfmc.simulate(task, plant=pull, control_rate=1000.0, t_end=0.5)
    assert res.events and res.events[0]["kind"] == "lift_off"
    assert 0.2 <= res.events[0]["t"] <= 0.22

    class Boom(Exception):
        pass

    def bad(t):
        if t > 0.05:
            raise Boom("disturbance failed")
        return np.zeros(6)

    with pytest.raises(Boom, match="disturbance failed"):
        hfmc.simulate(task, plant=hfmc.Plant(disturbance=bad), control_rate=1000.0, t_end=0.1)
    # joint friction from the URDF slows the y joint: the y tracking error grows
    free = hfmc.simulate(task, plant=hfmc.Plant(), control_rate=1000.0, t_end=1.0)
    rubbing = hfmc.simulate(task, plant=hfmc.Plant(joint_friction=True), control_rate=1000.0,
                            t_end=1.0)
    e_free = np.abs(free.position[:, 1] - free.ref_position[:, 1]).max()
    e_rub = np.abs(rubbing.position[:, 1] - rubbing.ref_position[:, 1]).max()
    assert e_rub > 10 * e_free


def test_bad_plant_options_are_input_errors():
    for kw in [dict(contact="sticky"), dict(restitution=1.5), dict(friction=-0.1),
               dict(viscous_friction=math.nan), dict(ft_noise=(1.0, 2.0)),
               dict(ft_cutoff_hz=0.0), dict(disturbance=3)]:
        with pytest.raises(hfmc.InputError):
            hfmc.Plant(**kw)
    task = cartesian_task()
    with pytest.raises(hfmc.InputError, match="control_rate"):
        hfmc.simulate(task, plant=hfmc.Plant(), delay=1)
    with pytest.raises(hfmc.InputError, match="control_rate"):
        hfmc.simulate(task, control_rate=-5.0)
    with pytest.raises(hfmc.InputError, match="robot"):
        hfmc.simulate(task, plant=hfmc.Plant(robot=hfmc.Robot.paper_arm()))
    with pytest.raises(hfmc.InputError, match="plant"):
        hfmc.simulate(task, plant=object())
    assert "unilateral" in repr(hfmc.Plant(contact="unilateral"))
