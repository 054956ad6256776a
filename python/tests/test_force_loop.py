"""The force loop from Python: ``sys.lambda_from_wrench``, ``force="pi"`` (in
``HybridController`` and ``task.controller``) fed by ``ctl.set_measured_wrench``, its
contact-loss mode and the friction feedforward.

The plant of the sampled loop is ``sys.forward_dynamics`` at a fixed state under the
controller's torque plus an unmodelled ``E_qᵀ δ`` (a model error along the constraint), so
its λ is λ_cmd − δ; each sample measures the previous sample's λ (the Rust tests derive
the recurrence; here the end points are checked).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hfmc

Q = np.array([0.1, 0.5, -1.0, 0.3, 0.2, 0.0])


@pytest.fixture(scope="module")
def sys() -> hfmc.ConstrainedRobot:
    robot = hfmc.Robot.paper_arm()
    pose = robot.frame_pose(Q, "ee")
    sphere = hfmc.DiscOnSphere(center=pose[:3, 3] - 0.4 * pose[:3, 2], radius=0.4, rim_radius=0.02)
    return hfmc.ConstrainedRobot(robot, sphere, frame="ee")


def test_lambda_from_wrench_inverts_contact_wrench(sys) -> None:
    rng = np.random.default_rng(9)
    for _ in range(20):
        lam = rng.uniform(-30, 30, 3)
        w = sys.contact_wrench(Q, lam)
        # round-off times the conditioning of E_g E_gᵀ (rows in N and N·m, cond ≲ 1e2)
        np.testing.assert_allclose(sys.lambda_from_wrench(Q, w), lam, rtol=0, atol=1e-12 * 30)
    with pytest.raises(hfmc.InputError):
        sys.lambda_from_wrench(Q, [0, 0, 1.0, 0, 0])
    with pytest.raises(hfmc.InputError):
        sys.lambda_from_wrench(Q, [0, 0, math.nan, 0, 0, 0])


def sampled_loop(sys, ctl, delta, samples, h=1e-3):
    """λ − λ_d per sample, the plant's λ fed back one sample later."""
    z = np.zeros(6)
    e_q = sys.constraint_jacobian(Q)
    errors = []
    for k in range(samples):
        out = ctl.step(k * h, Q, z, Q, z, z)
        _, lam = sys.forward_dynamics(Q, z, out["tau"] + e_q.T @ delta)
        errors.append(lam - out["lambda_ref"])
        ctl.set_measured_wrench(sys.contact_wrench(Q, lam))
    return np.array(errors)


def test_pi_removes_a_bias_that_the_feedforward_keeps(sys) -> None:
    delta = np.array([4.9, -0.7, 0.3])
    a = sys.partition(Q)
    ff = hfmc.HybridController(sys, partitions=a)
    e_ff = sampled_loop(sys, ff, delta, 200)
    # (38) leaves λ − λ_d = −δ for ever (round-off of (26) on 20 N)
    np.testing.assert_allclose(e_ff, np.tile(-delta, (200, 1)), atol=1e-9)
    pi = hfmc.HybridController(sys, partitions=a, force="pi")
    assert pi.force == "pi" and pi.measured_wrench is None
    e_pi = sampled_loop(sys, pi, delta, 200)
    # the default gains at 1 kHz: slowest root 0.878, 0.878^200 · 5 N ≈ 3e-11 N
    assert np.abs(e_pi[-1]).max() < 1e-8
    out = pi.step(0.2, Q, np.zeros(6), Q, np.zeros(6), np.zeros(6))
    # the command carries the model error: λ_cmd = λ_d + δ at convergence
    np.testing.assert_allclose(out["lambda_command"], out["lambda_ref"] + delta, atol=1e-7)
    assert out["force_mode"] == "contact" and pi.force_mode == "contact"
    lam_last = e_pi[-1] + out["lambda_ref"]
    np.testing.assert_allclose(pi.measured_wrench, sys.contact_wrench(Q, lam_last), atol=1e-12)
    # without a reading the PI law is (38) again
    pi.set_measured_wrench(None)
    assert pi.measured_wrench is None


def test_contact_loss_switches_to_approach_and_back(sys) -> None:
    a = sys.partition(Q)
    ctl = hfmc.HybridController(sys, partitions=a, force="pi", contact_loss={"dwell": 0.004})
    z = np.zeros(6)
    ctl.set_measured_wrench([0, 0, 20.0, 0, 0, 0])
    ctl.step(0.0, Q, z, Q, z, z)
    ctl.set_measured_wrench(np.zeros(6))
    modes = [ctl.step(k * 1e-3, Q, z, Q, z, z)["force_mode"] for k in range(1, 8)]
    # below 5 N from t = 1 ms: the switch at the first sample ≥ 4 ms later (t = 5 ms)
    assert modes == ["contact"] * 4 + ["approach"] * 3, modes
    out = ctl.step(0.008, Q, z, Q, z, z)
    # on the surface at rest: the approach pushes, at most with λ_d
    assert 0 < out["lambda_command"][0] <= out["lambda_ref"][0]
    ctl.set_measured_wrench([0, 0, 6.0, 0, 0, 0])
    assert ctl.step(0.009, Q, z, Q, z, z)["force_mode"] == "contact"


def test_callable_force_law_sees_the_new_context(sys) -> None:
    seen = {}

    def law(ctx):
        seen.update(ctx)
        return ctx["c_lambda_q_dot_plus_n_lambda"] - ctx["lambda_ref"]

    ctl = hfmc.HybridController(sys, partitions=sys.partition(Q), force=law)
    v = sys.partition(Q).T @ np.array([0.1, -0.2, 0.3])
    ctl.step(0.0, Q, v, Q, v, np.zeros(6))
    assert seen["normal_row"] == 0
    np.testing.assert_allclose(seen["residual"], sys.residual(Q), atol=1e-15)
    np.testing.assert_allclose(seen["residual_rate"], sys.constraint_jacobian(Q) @ v, atol=1e-12)


def test_bad_force_options_are_input_errors_naming_them(sys) -> None:
    a = sys.partition(Q)
    with pytest.raises(hfmc.InputError, match="kf"):
        hfmc.HybridController(sys, partitions=a, force="pi", kf=1.0)
    with pytest.raises(hfmc.InputError, match="ki"):
        hfmc.HybridController(sys, partitions=a, force="pi", ki=-3.0)
    with pytest.raises(hfmc.InputError, match="force='pi'"):
        hfmc.HybridController(sys, partitions=a, kf=0.1)
    with pytest.raises(hfmc.InputError, match="contact_loss.speed"):
        hfmc.HybridController(sys, partitions=a, force="pi", contact_loss={"speed": 0.0})
    with pytest.raises(hfmc.InputError, match="unknown contact_loss key"):
        hfmc.HybridController(sys, partitions=a, force="pi", contact_loss={"speeed": 0.1})
    with pytest.raises(hfmc.InputError, match="friction_compensation.mu"):
        hfmc.HybridController(sys, partitions=a, friction_compensation=-0.3)
    with pytest.raises(hfmc.InputError, match="force"):
        hfmc.HybridController(sys, partitions=a, force="pid")
    ctl = hfmc.HybridController(sys, partitions=a)
    with pytest.raises(hfmc.InputError):
        ctl.set_measured_wrench([0, 0, math.inf, 0, 0, 0])


@pytest.fixture(scope="module")
def task() -> hfmc.Task:
    sphere = hfmc.DiscOnSphere(center=(1, 0, 0.2), radius=0.4, rim_radius=0.02)
    return hfmc.Task(hfmc.Robot.paper_arm(), sphere, hfmc.paths.great_circles(sphere), frame="ee")


def test_task_controller_force_pi(task) -> None:
    d = hfmc._hfmc.task_defaults()
    assert (d["kf"], d["ki"], d["z_max"]) == (0.2, 150.0, 0.4)
    ctl = task.controller(force="pi", contact_loss=True, friction_compensation=0.3)
    assert ctl.force == "pi"
    ref = task.joint_reference()
    q, qd, qdd = ref.eval(0.5)
    out = ctl.step(0.5, q, qd, q, qd, qdd)
    # no reading yet: (38) exactly, λ_cmd = λ_d
    np.testing.assert_allclose(out["lambda_command"], out["lambda_ref"], atol=1e-9)
    # the friction feedforward pushes along the sliding direction: positive power
    assert float(out["tau_friction"] @ qd) > 0
    plain = task.controller().step(0.5, q, qd, q, qd, qdd)
    np.testing.assert_allclose(out["tau"] - out["tau_friction"], plain["tau"], rtol=0, atol=1e-9)
    with pytest.raises(hfmc.InputError, match="kf"):
        task.controller(force="pi", kf=-1.0)
    with pytest.raises(hfmc.InputError, match="force='pi'"):
        task.controller(ki=10.0)
    with pytest.raises(hfmc.InputError, match="pi"):
        task.controller(force="pd")
    # simulate takes the same keywords; without a sensor the PI law is (38) exactly
    res = hfmc.simulate(task, controller={"force": "pi"}, t_end=0.05)
    ref_run = hfmc.simulate(task, t_end=0.05)
    np.testing.assert_array_equal(res.tau, ref_run.tau)


def test_simulate_records_the_force_mode_through_a_pull(task) -> None:
    # a 20 ms pull of 60 N away from the sphere (the tool's z axis is the outward normal)
    def pull(t: float):
        return (0, 0, 60.0 if 0.5 <= t < 0.52 else 0.0, 0, 0, 0)

    plant = hfmc.Plant(contact="unilateral", disturbance=pull)
    ctl = task.controller(force="pi", kp=400.0, kd=40.0, contact_loss=True)
    res = hfmc.simulate(task, controller=ctl, plant=plant, control_rate=1000.0, t_end=1.0)
    kinds = [e["kind"] for e in res.events]
    assert kinds[0] == "lift_off" and "touch_down" in kinds, res.events
    mode = res.force_mode
    assert mode.shape == res.t.shape and set(np.unique(mode)) == {0, 1}
    # the approach mode only while the tool is off the surface or just touching down
    t_app = res.t[mode == 1]
    touch = max(e["t"] for e in res.events if e["kind"] == "touch_down")
    assert 0.5 < t_app[0] < 0.52 + 1e-3 and t_app[-1] <= touch + 2e-3, (t_app[0], t_app[-1], touch)
    # contact back within 0.2 s of the pull's end, no force spike above 2 λ_d afterwards
    assert touch - 0.52 <= 0.2
    after = res.t >= touch
    assert res.lam[after, 0].max() <= 40.0
    assert mode[-1] == 0 and res.contact_state[-1] == 1


def test_motion_integral_needs_sampled_control(task) -> None:
    with pytest.raises(hfmc.InputError, match="motion_ki"):
        task.controller(motion_ki=-1.0)
    with pytest.raises(hfmc.InputError, match="motion_integral"):
        hfmc.simulate(task, controller={"motion_ki": 100.0}, t_end=0.01)
    res = hfmc.simulate(task, controller={"motion_ki": 100.0}, control_rate=1000.0, t_end=0.05)
    assert len(res.t) == 51
    # the PI gains are checked against the rate: K_I h = 1.5 with two samples of delay
    with pytest.raises(hfmc.InputError, match="K_I"):
        hfmc.simulate(task, controller={"force": "pi"}, control_rate=100.0, delay=2, t_end=0.05)


def test_motion_observer_option(task) -> None:
    with pytest.raises(hfmc.InputError, match="motion_observer"):
        task.controller(motion_observer=-1.0)
    with pytest.raises(hfmc.InputError, match="motion_observer"):
        task.controller(motion_observer={"bandwidth": 250.0, "delay": 0.5})
    with pytest.raises(hfmc.InputError, match="motion_observer"):
        task.controller(motion_observer={"delay": 1})
    task.controller(motion_observer={"bandwidth": 250.0, "delay": 1})
    with pytest.raises(hfmc.InputError, match="motion_observer"):
        hfmc.simulate(task, controller={"motion_observer": 250.0}, t_end=0.01)
    res = hfmc.simulate(
        task, controller={"motion_observer": 250.0}, control_rate=1000.0, delay=1, t_end=0.05
    )
    assert res.t[-1] == pytest.approx(0.05)
