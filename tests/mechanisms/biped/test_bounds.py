"""Physical bounds of the biped's model, runs and motors (issue 12): refused where they are created."""

import math

import numpy as np
import pytest

from rehabkit.actuators.dc_motor import SCREW_ACTUATOR_BOUNDS, ScrewActuator
from rehabkit.actuators.gearbox import GEAR_RATIO_BOUND, MOTOR_BOUNDS, GearedJoint
from rehabkit.actuators.lead_screw import SCREW_BOUNDS, LeadScrew
from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.biped.model import MODEL_BOUNDS, BipedModel, Segment, load_biped
from rehabkit.mechanisms.biped.simulation import (
    RUN_BOUNDS,
    BipedGains,
    JointReference,
    default_motors,
    gait_experiment,
    position_experiment,
    simulate,
)


@pytest.mark.parametrize("field, value, message", [
    ("mass", 1e308, "right thigh mass = 1e+308 kg is beyond its physical bound (limit <= 100 kg)"),
    ("length", 1e308, "right thigh length = 1e+308 m is beyond its physical bound (limit <= 2 m)"),
    ("length", 1e-300, "right thigh length = 1e-300 m is below its physical bound (limit >= 0.01 m)"),
    ("inertia", 1e9, "right thigh inertia = 1e+09 kg m^2 is beyond its physical bound (limit <= 10 kg m^2)"),
    ("mass", math.nan, "right thigh mass must be finite"),
])  # fmt: skip
def test_segments_are_physically_bounded(field, value, message):
    values = {"length": 0.2568, "mass": 1.59, "com": 0.1284, "inertia": 0.019}
    values[field] = value
    with pytest.raises(InvalidParameterError) as err:
        Segment(**values, name="right thigh")
    assert message in str(err.value)


def test_model_wide_values_are_bounded():
    thigh = (0.2568, 1.59, 0.1284, 0.019)
    legs = (thigh, thigh, thigh)
    with pytest.raises(InvalidParameterError, match=r"gravity = 1e\+308 m/s\^2 is beyond"):
        BipedModel.from_segments(*legs, gravity=1e308)
    with pytest.raises(InvalidParameterError, match=r"hip half-width L = 1e\+09 m is beyond"):
        BipedModel.from_segments(*legs, hip_half_width=1e9)
    with pytest.raises(InvalidParameterError, match=r"pelvis mass = 1e\+06 kg is beyond"):
        BipedModel.from_segments(*legs, pelvis_mass=1e6)
    m = load_biped()
    for seg in m.right.segments:
        assert MODEL_BOUNDS["mass"].contains(seg.mass) and MODEL_BOUNDS["length"].contains(seg.length)


def test_a_model_file_that_is_not_utf8_names_the_file(tmp_path):
    path = tmp_path / "legs.toml"
    path.write_bytes(b"name = 'x' # \xff\n")
    with pytest.raises(InvalidParameterError, match="legs.toml' is not UTF-8 text"):
        BipedModel.from_toml(path)


@pytest.mark.parametrize("kwargs, message", [
    (dict(kp=(-1e9, 1, 1, 1, 1, 1)), "gain kp must be six finite values >= 0"),
    (dict(kp=(1e9, 1, 1, 1, 1, 1)), "proportional gain kp of the right hip = 1e+09 N m/rad is beyond"),
    (dict(kv=(1, 1, 1, 1, 1, 1e308)), "derivative gain kv of the left ankle = 1e+308 N m s/rad is beyond"),
    (dict(period=math.nan), "control period must be a finite number, got nan s"),
    (dict(period=1.0), "control period = 1 s is beyond its physical bound (limit <= 0.01 s)"),
])  # fmt: skip
def test_biped_gains_are_bounded(kwargs, message):
    with pytest.raises(InvalidParameterError) as err:
        BipedGains(**kwargs)
    assert message in str(err.value)


def test_experiments_refuse_absurd_set_points_cycles_durations_and_rates():
    with pytest.raises(InvalidParameterError, match=r"set-point \(right hip\) = 1e\+308 deg is beyond its physical "
                                                    r"bound \(limit <= 180 deg\)"):  # fmt: skip
        position_experiment(set_points_deg=(1e308, 0, 0, 0, 0, 0), duration=0.01)
    with pytest.raises(LimitExceededError):  # within the physical bound, beyond the joint's limit
        position_experiment(set_points_deg=(170, 0, 0, 0, 0, 0), duration=0.01)
    with pytest.raises(InvalidParameterError, match=r"number of gait cycles = 1e-09 is below its physical bound"):
        gait_experiment(cycles=1e-9)
    with pytest.raises(InvalidParameterError, match="number of gait cycles must be a finite number"):
        gait_experiment(cycles=math.nan)
    with pytest.raises(InvalidParameterError, match=r"position experiment duration = 1e\+09 s is beyond"):
        position_experiment(duration=1e9)
    t = np.arange(0.0, 0.01, 1e-3)
    zeros = np.zeros((t.size, 6))
    with pytest.raises(InvalidParameterError, match=r"qd0 \(right hip\) = 1e\+308 rad/s is beyond its physical bound"):
        simulate(load_biped(), JointReference(t, zeros, zeros, zeros), qd0=[1e308, 0, 0, 0, 0, 0])
    with pytest.raises(InvalidParameterError, match=r"qd0 \(right knee\) must be finite"):
        simulate(load_biped(), JointReference(t, zeros, zeros, zeros), qd0=[0, math.nan, 0, 0, 0, 0])
    assert RUN_BOUNDS["cycles"].lower == pytest.approx(1 / 6000)


def test_motors_gears_and_screws_are_bounded():
    motor = default_motors()[0].motor
    with pytest.raises(InvalidParameterError, match=r"gear ratio of .* = 1e\+308 is beyond its physical bound"):
        GearedJoint(motor, 1e308)
    with pytest.raises(InvalidParameterError, match=r"gear ratio of .* = 0.5 is below its physical bound \(limit >= 1"):
        GearedJoint(motor, 0.5)
    import dataclasses

    with pytest.raises(InvalidParameterError, match=r"resistance = 1e\+300 Ohm is beyond"):
        dataclasses.replace(motor, resistance=1e300)
    with pytest.raises(InvalidParameterError, match="voltage_limit must be a finite number"):
        dataclasses.replace(motor, voltage_limit=math.inf)
    with pytest.raises(InvalidParameterError, match=r"actuator carriage_mass = 1e\+308 kg is beyond"):
        ScrewActuator(carriage_mass=1e308)
    with pytest.raises(InvalidParameterError, match="actuator lead = 0 m/rev is below"):
        ScrewActuator(lead=0.0)
    with pytest.raises(InvalidParameterError, match=r"screw mean_diameter = 1e\+100 m is beyond"):
        LeadScrew(lead=0.008, mean_diameter=1e100, friction=0.2, half_thread_angle=0.25)
    assert MOTOR_BOUNDS["voltage_limit"].contains(motor.voltage_limit) and GEAR_RATIO_BOUND.upper == 1e4
    assert SCREW_ACTUATOR_BOUNDS["lead"].contains(ScrewActuator().lead) and SCREW_BOUNDS["lead"].upper == 0.1
