"""The biped's gear-reduced DC motors (biped thesis App. B, D; spec biped §4.4, V5-V7)."""

import math

import numpy as np
import pytest

from rehabkit.actuators.catalog import CROUZET_82_830_502, CROUZET_82_850_002, MOTENERGY_ME1003
from rehabkit.actuators.gearbox import DCMotor, GearedJoint
from rehabkit.errors import InvalidParameterError

RPM = 2 * math.pi / 60


def test_crouzet_52w_datasheet_consistency_v5():
    m = CROUZET_82_850_002
    assert m.stall_torque == pytest.approx(0.499, abs=1e-3)  # sheet: 490 mN m
    assert m.stall_current == pytest.approx(9.6)
    assert m.electrical_time_constant == pytest.approx(1.0e-3)
    assert m.mechanical_time_constant == pytest.approx(12.9e-3, abs=1e-4)  # sheet: 13 ms
    assert m.no_load_speed / RPM == pytest.approx(4407, abs=1)  # sheet 4050 rpm: friction


def test_crouzet_67w_datasheet_consistency_v6():
    m = CROUZET_82_830_502
    assert m.stall_torque == pytest.approx(0.732, abs=1e-3)
    assert m.stall_current == pytest.approx(11.8, abs=0.05)
    assert m.electrical_time_constant == pytest.approx(2.3e-3, abs=1e-5)
    assert m.mechanical_time_constant == pytest.approx(26.5e-3, abs=1e-4)  # sheet: 33 ms
    assert m.no_load_speed / RPM == pytest.approx(3702, abs=1)


def test_me1003_voltage_and_torque_constants_agree_v7():
    """(B.19) K_b = K_t: the ME1003's 0.02 V/rpm is 0.191 V s/rad against its 0.2 N m/A (within 5 %)."""
    m = MOTENERGY_ME1003
    assert m.back_emf_constant == pytest.approx(0.19099, abs=1e-5)
    assert abs(m.back_emf_constant / m.torque_constant - 1) < 0.05


def test_geared_joint_round_trips_torque_and_voltage():
    j = GearedJoint(CROUZET_82_830_502, 50.0)
    assert j.reflected_inertia == pytest.approx(2500 * 500e-7)
    tau = np.array([-1.5, 0.0, 2.0])
    v = j.voltage_for_torque(tau)
    np.testing.assert_allclose(v * j.torque_per_volt, tau)
    # at rest the motor signals of option M1 need exactly that voltage, and the current K_t i r = tau
    s = j.signals(np.zeros(3), np.zeros(3), tau)
    np.testing.assert_allclose(s.voltage, v)
    np.testing.assert_allclose(s.motor_torque * j.ratio, tau)
    assert np.all(s.mechanical_power == 0)
    # moving: electrical power = copper loss + mechanical power + the friction that the voltage overcomes
    qd, qdd = np.array([1.0, -0.5, 0.2]), np.array([3.0, 0.0, -2.0])
    s = j.signals(qd, qdd, tau)
    m = j.motor
    np.testing.assert_allclose(s.electrical_power, s.current**2 * m.resistance + m.back_emf_constant * s.current
                               * s.motor_speed)  # fmt: skip
    assert j.violations(s) == []
    fast = j.signals(np.array([10.0]), np.zeros(1), np.zeros(1))  # 10 rad/s x 50 = 4775 rpm > no-load speed
    assert any("no-load speed" in v for v in j.violations(fast))


def test_bad_motor_numbers_are_refused():
    with pytest.raises(InvalidParameterError, match="resistance"):
        DCMotor("m", 24, 0.05, 0.05, -1.0, 0, 1e-5, 0, 2, 9)
    with pytest.raises(InvalidParameterError, match="gear ratio"):
        GearedJoint(CROUZET_82_850_002, float("nan"))
