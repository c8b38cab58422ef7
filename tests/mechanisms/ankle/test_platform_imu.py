"""The platform IMU in the ankle loop: its estimate against the true platform, the cross-check, its faults, the fill.

Measured on the true plant state. The bounds are those of ``docs/safety.md`` ("The platform IMU"): the estimate
within 0.25 deg of the true platform (its largest error over the sessions here is about 0.1 deg), a slipped
coupling stopped by the cross-check within one IMU sample of the slip, a frozen IMU within four samples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, SupervisorLimits, run_closed_loop
from rehabkit.mechanisms.ankle.platform_imu import IMU_SAMPLE_PERIOD, SLIP_SIZE, STUCK_SAMPLES
from rehabkit.sim.safety import Fault, FaultKind, StopCategory, StopReason
from rehabkit.trajectories.therapy import Movement, TherapyProgramme, named_profile

DT = 1e-3
MODE, FLEXION = named_profile("flexion-test")
SPEED = np.abs(np.asarray(FLEXION.rates)[:, 0])
PEAK = int(np.argmax(SPEED)) * DT
MODE_2 = TherapyProgramme(mode=2, movements=(Movement("inversion-eversion", math.radians(15), math.radians(15)),),
                          repetitions=1, rate=10.0).reference(DT)  # fmt: skip


def _mujoco():
    pytest.importorskip("mujoco")
    from rehabkit.multibody.ankle import MujocoPlant

    return MujocoPlant()


@pytest.fixture(scope="module")
def flexion(prototype):
    return run_closed_loop(prototype, MODE, FLEXION)


@pytest.mark.parametrize("plant", ["model", "mujoco"])
@pytest.mark.parametrize("mode", [1, 2])
def test_the_estimate_follows_the_true_platform_on_both_plants(prototype, flexion, plant, mode):
    if mode == 1 and plant == "model":
        r = flexion
    else:
        r = run_closed_loop(prototype, mode, FLEXION if mode == 1 else MODE_2, None,
                            _mujoco() if plant == "mujoco" else None)  # fmt: skip
    m = r.metrics
    assert r.stop_reason is StopReason.NONE
    assert m["imu_orientation_error_max_deg"] < 0.25 and m["imu_orientation_error_rms_deg"] < 0.1
    assert m["max_imu_disagreement_deg"] < 0.25  # half the cross-check's limit at most
    # the estimate is the IMU's own: the samples' errors against the truth, computed here
    rows = np.arange(0, r.record.end_tick, round(IMU_SAMPLE_PERIOD / DT))
    err = np.abs(r.imu_angles[rows] - r.platform_angles[rows]).max()
    assert 1e-4 < math.degrees(err) < 0.25  # not a copy of the truth, and close to it


def test_mujocos_sensors_and_the_models_differentiated_pose_agree(prototype, flexion):
    """Two ways of sensing the same motion: MuJoCo's gyro and accelerometer, and the pose differentiated."""
    r = run_closed_loop(prototype, MODE, FLEXION, plant=_mujoco())
    n = r.record.end_tick
    gyro_model, gyro_mujoco = flexion.imu_readings[:n, :3], r.imu_readings[:n, :3]
    accel_model, accel_mujoco = flexion.imu_readings[:n, 3:], r.imu_readings[:n, 3:]
    assert np.abs(gyro_model).max() > math.radians(20.0)  # the platform turns
    assert math.degrees(np.abs(gyro_model - gyro_mujoco).max()) < 3.0  # of 40 deg/s, the trajectories differ a little
    assert np.abs(accel_model - accel_mujoco).max() < 0.15  # m/s^2 of 9.81
    # the IMU sees gravity turn with psi_x: its Z axis reads -g sin(psi_x) ... at a still moment
    assert np.abs(accel_model.mean(axis=0)).max() < 9.81


@pytest.mark.parametrize("plant", ["model", "mujoco"])
@pytest.mark.parametrize("when", [PEAK, PEAK + 0.002])  # at a sample, and between two
def test_a_slipped_coupling_is_stopped_by_the_cross_check_within_one_sample(prototype, plant, when):
    fault = Fault(FaultKind.COUPLING_SLIP, when)
    r = run_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(fault,)),
                        _mujoco() if plant == "mujoco" else None)  # fmt: skip
    assert r.stop_reason is StopReason.POSE_DISAGREES and r.record.stop_category is StopCategory.STOP_1
    assert when <= r.stop_time <= when + IMU_SAMPLE_PERIOD
    m = r.metrics
    assert m["standstill_s"] is not None and m["ended_braked"]
    assert m["travel_after_halt_mm"] < 1.0 and m["platform_travel_after_halt_deg"] < 1.0


def test_without_the_imu_a_slipped_coupling_is_not_seen_for_what_it_is(prototype):
    """The encoders alone: the 2-mm slip is below every encoder check. The session completes with the carriage
    2 mm off where its encoder says, or the observer takes the false step for a load on the carriage
    (interaction-load), no sooner than the IMU's cross-check, and the stop on the slipped encoder travels
    farther than the IMU's, which distrusts it."""
    fault = Fault(FaultKind.COUPLING_SLIP, PEAK)
    seen = run_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(fault,)))
    blind = run_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(fault,), imu=None))
    assert seen.stop_reason is StopReason.POSE_DISAGREES
    assert blind.stop_reason in (StopReason.NONE, StopReason.INTERACTION_LOAD)
    assert blind.metrics["imu_orientation_error_max_deg"] is None
    if blind.stop_reason is StopReason.NONE:
        end = blind.record.end_tick - 1
        assert np.abs(blind.state[end, 0] - blind.reference[end, 0]) == pytest.approx(SLIP_SIZE, rel=0.1)
    else:
        assert blind.stop_time >= seen.stop_time
        assert blind.metrics["travel_after_halt_mm"] > seen.metrics["travel_after_halt_mm"]


@pytest.mark.parametrize("when", [0.0, PEAK])
def test_a_frozen_imu_stops_the_session_within_four_samples(prototype, when):
    fault = Fault(FaultKind.IMU_STUCK, when)
    r = run_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(fault,)))
    assert r.stop_reason is StopReason.IMU_FAULT and r.record.stop_category is StopCategory.STOP_1
    assert when < r.stop_time <= when + (STUCK_SAMPLES + 1) * IMU_SAMPLE_PERIOD
    assert r.metrics["travel_after_halt_mm"] < 1.0 and r.metrics["ended_braked"]


def test_the_lost_carriage_is_filled_from_the_other_encoder_and_the_imu(prototype):
    """An encoder lost at peak speed: at each IMU sample the fill is within 0.25 mm of the true carriage (the
    IMU's tilt, a few hundredths of a degree off, through the kinematics), and the platform turns less in the
    stop than with dead reckoning on the observer alone (the same stop without the IMU: the lost carriage then
    moves on its own, twisting the platform). Over a stop this short the carriage's own travel is about the
    same either way (``docs/safety.md``)."""
    from rehabkit.mechanisms.ankle.closed_loop import build_closed_loop, result_from_record

    fault = Fault(FaultKind.ENCODER_DROPOUT, PEAK)
    loop = build_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(fault,)))
    loop.advance(int(round(PEAK / DT)))
    errors = []
    for _ in range(10):  # the 5 ms the supervisor bridges the lost reading
        loop.advance(1)
        fill = loop.data.controller.fill  # the sensor's fill, which the law uses for the lost reading
        record = loop.record()
        assert math.isnan(record.measured[-1, 0]) and math.isnan(fill[1])
        if fill[2] == 1.0:  # a fresh fill, at an IMU sample
            errors.append(abs(fill[0] - record.state[-1, 0]))
    assert len(errors) == 2 and max(errors) < 2.5e-4 and min(errors) > 0.0
    loop.run()
    with_imu = result_from_record(loop).metrics
    blind = run_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(fault,), imu=None)).metrics
    assert with_imu["stop_reason"] == blind["stop_reason"] == "sensor-missing"
    assert with_imu["platform_travel_after_halt_deg"] < blind["platform_travel_after_halt_deg"]
    assert with_imu["travel_after_halt_mm"] < 1.0


def test_the_imu_runs_reproduce_bit_for_bit_and_its_seed_matters(prototype):
    a = run_closed_loop(prototype, MODE_2 and 2, MODE_2)
    b = run_closed_loop(prototype, 2, MODE_2)
    c = run_closed_loop(prototype, 2, MODE_2, ClosedLoopOptions(imu_seed=1))
    np.testing.assert_array_equal(a.imu_readings, b.imu_readings)
    assert not np.array_equal(a.imu_readings, c.imu_readings)
    np.testing.assert_array_equal(a.state[:, :2], c.state[:, :2])  # the IMU does not act on the drive


def test_the_imu_options_and_limit_are_checked():
    from rehabkit.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="imu must be an Mpu6050 or None"):
        ClosedLoopOptions(imu="mpu")
    with pytest.raises(InvalidParameterError, match="imu_seed"):
        ClosedLoopOptions(imu_seed=-1)
    with pytest.raises(InvalidParameterError, match="pose_disagreement"):
        SupervisorLimits(pose_disagreement=0.0)
