"""The experiments of biped thesis chapter 5 on the equations model, through the fixed-rate loop."""

import numpy as np
import pytest

from rehabkit.actuators.catalog import CROUZET_82_830_502, CROUZET_82_850_002, MOTENERGY_ME1003
from rehabkit.actuators.gearbox import GearedJoint
from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.biped.dynamics import mass_matrix
from rehabkit.mechanisms.biped.model import load_biped
from rehabkit.mechanisms.biped.simulation import (
    BipedGains,
    JointReference,
    gait_experiment,
    position_experiment,
    simulate,
)
from rehabkit.sim.safety import StopReason

NAMES = ("right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle")


@pytest.fixture(scope="module")
def position_run():
    return position_experiment()


def test_position_experiment_initial_torques_v8(position_run):
    """Spec V8: tau(0) = Kp q_d + g(0) = Kp q_d (the legs hang, g(0) = 0)."""
    tau0 = position_run.torque[0]
    np.testing.assert_allclose(tau0, [141.3717, 0.0, 0.4538, -23.5619, -18.8496, -0.5672], atol=1e-4)


def test_position_experiment_settles_as_the_continuous_loop_does(position_run):
    """Settling within max(2 % of the step, 0.5 deg): spec §12.1's continuous-time regression numbers
    (Radau, rtol 1e-8) against our 1-kHz zero-order-hold loop; the thesis's equations model reports hips and
    knees in about 1 s, ankles in about 3 s (V10)."""
    s = position_run.metrics["settling_time_s"]
    expected = {"right_hip": 0.39, "right_knee": 0.73, "right_ankle": 2.45, "left_hip": 0.26, "left_knee": 0.34,
                "left_ankle": 2.68}  # fmt: skip
    for name, value in expected.items():
        assert s[name] == pytest.approx(value, abs=0.015), name
    assert max(s[n] for n in NAMES if "ankle" not in n) < 1.0 < min(s[n] for n in NAMES if "ankle" in n) < 3.0
    err3 = np.degrees(position_run.error[3000])  # t = 3 s
    np.testing.assert_allclose(err3[[2, 5]], [0.23, -0.31], atol=0.01)
    assert np.all(np.abs(err3[[0, 1, 3, 4]]) < 1e-3)


@pytest.mark.parametrize("period, rel", [(1e-3, 1e-2), (1e-4, 1e-3)])
def test_position_control_is_globally_asymptotically_stable_v9(position_run, period, rel):
    """V = q'^T M q' / 2 + q~^T Kp q~ / 2 decreases (up to the hold's rounding) and V(0) - V(T) = int q'^T Kv q'
    (2.90)-(2.91), to within what holding the damping torque over a period costs: it shrinks with the period."""
    r = position_run if period == 1e-3 else position_experiment(gains=BipedGains(period=period))
    M = mass_matrix(r.model, r.q)
    kp, kv = np.array(BipedGains().kp), np.array(BipedGains().kv)
    V = 0.5 * np.einsum("ni,nij,nj->n", r.qd, M, r.qd) + 0.5 * np.sum(kp * r.error**2, axis=1)
    assert np.max(np.diff(V)) < 1e-6 * V[0]
    assert V[-1] < 1e-9 * V[0]
    dissipated = np.trapezoid(np.sum(kv * r.qd**2, axis=1), r.time)
    assert V[0] - V[-1] == pytest.approx(dissipated, rel=rel)
    assert np.all(np.abs(np.degrees(r.error[-1])) < 1e-3)


@pytest.mark.parametrize("law, expected, torques", [
    ("4.3", (3.26, 3.80, 12.08), (2.93, 1.94, 0.164)),  # damping on q': the velocity lag of about (Kv/Kp) q_d'
    ("2.79", (0.08, 0.21, 0.15), (2.95, 1.95, 0.168)),  # damping on the error
])  # fmt: skip
def test_gait_tracking_errors_of_both_printed_laws(law, expected, torques):
    """Max |error| over the 2nd cycle (spec §12.1 regression numbers of the continuous loop). The thesis's block
    model reports a max of about 4 deg and a min of about 0.2 deg (V13): law (4.3) has the 4-deg hip/knee level."""
    run = gait_experiment(cycles=2, gains=BipedGains(law=law))
    assert not run.metrics["stopped"]
    worst = run.metrics["last_cycle_max_abs_error_deg"]
    for joint, value in zip(("right_hip", "right_knee", "right_ankle"), expected):
        assert worst[joint] == pytest.approx(value, rel=0.05, abs=0.01), joint
    peak = run.metrics["peak_torque_Nm"]
    for joint, value in zip(("right_hip", "right_knee", "right_ankle"), torques):  # spec §12.1: 2.93-2.95 etc.
        assert peak[joint] == pytest.approx(value, rel=0.01), joint


def test_gait_legs_are_half_a_cycle_apart():
    run = gait_experiment(cycles=2)
    half = 6000
    np.testing.assert_allclose(run.q[12000:18000, 3:], run.q[12000 - half : 18000 - half, :3], atol=2e-3)


def test_rk4_substeps_converge():
    model = load_biped()
    t = np.arange(0.0, 2.0, 1e-3)
    target = np.radians([40.0, -30.0, 10.0, -10.0, -60.0, 15.0])
    ref = np.broadcast_to(target, (t.size, 6))
    z = np.zeros((t.size, 6))
    a = simulate(model, JointReference(t, ref, z, z), q0=np.zeros(6), substeps=2)
    b = simulate(model, JointReference(t, ref, z, z), q0=np.zeros(6), substeps=8)
    assert np.max(np.abs(a.q - b.q)) < 1e-7


def test_motor_signals_obey_the_motor_equation():
    """Option M1: K_a i_a = r J_m q'' + r f_m q' + tau / r (B.41 rearranged), at every sample."""
    run = gait_experiment(cycles=0.5)
    qdd = run.accelerations()
    for j, (gj, s) in enumerate(zip(run.motors, run.motor_signals())):
        m, r = gj.motor, gj.ratio
        expected = r * m.rotor_inertia * qdd[:, j] + r * m.viscous_friction * run.qd[:, j] + run.torque[:, j] / r
        np.testing.assert_allclose(s.motor_torque, expected, rtol=1e-9, atol=1e-12)
    assert run.motors[0].motor is MOTENERGY_ME1003 and run.motors[4].motor is CROUZET_82_830_502
    assert run.motors[5].motor is CROUZET_82_850_002


def test_actuated_motors_slow_the_hips_and_respect_the_supply():
    """Option M2: reflected rotor inertia and back-emf damping r^2 (f_m + K K_b / R) in the loop; the hips
    (ME1003, r = 10: 382 N m s/rad against Kp = 90) become far slower than the equations model's."""
    run = position_experiment(duration=4.0, motor_mode="actuated")
    volts = np.abs(run.command)
    limits = np.array([gj.motor.voltage_limit for gj in run.motors])
    assert np.all(volts <= limits + 1e-12)
    assert run.metrics["settling_time_s"]["right_hip"] is None  # not within 4 s
    assert abs(run.metrics["final_error_deg"]["right_hip"]) > 10.0
    assert run.motors[0].reflected_damping == pytest.approx(100 * MOTENERGY_ME1003.damping)


def test_equations_model_motion_is_beyond_the_motors_with_the_placeholder_ratios(position_run):
    """The thesis says its motors stayed within their ratings; with the spec's placeholder gear ratios the
    equations model's fast set-point motion would need hundreds of volts at the knee."""
    assert any("right_knee" in v and "voltage" in v for v in position_run.metrics["motor_limit_violations"])


def test_unstable_gains_stop_the_run_with_a_complete_record():
    """A derivative gain beyond the 1-kHz hold's stability limit (Kv dt / M33 > 2) makes the ankle diverge:
    the supervisor stops at the joint limit and the record ends there, finite."""
    kv = list(BipedGains().kv)
    kv[2] = 12.0
    run = position_experiment(duration=2.0, gains=BipedGains(kv=tuple(kv)))
    assert run.stop_reason is StopReason.JOINT_LIMIT
    assert run.metrics["stopped"] and run.metrics["stop_reason"] == "joint-limit"
    assert run.time[-1] == pytest.approx(run.stop_time + 1e-3) and np.all(np.isfinite(run.state))


def test_bad_input_is_refused():
    with pytest.raises(LimitExceededError, match="right hip angle 150 deg"):
        position_experiment(set_points_deg=(150, 0, 0, 0, 0, 0))
    with pytest.raises(InvalidParameterError, match="gain kp"):
        BipedGains(kp=(1, 2, 3))
    with pytest.raises(InvalidParameterError, match="PD law"):
        BipedGains(law="pid")
    with pytest.raises(InvalidParameterError, match="gait cycles"):
        gait_experiment(cycles=0)
    with pytest.raises(InvalidParameterError, match="gear ratio"):
        GearedJoint(MOTENERGY_ME1003, 0.5)
