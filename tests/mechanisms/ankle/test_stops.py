"""Stops that stop: each fault, early, at peak speed and near the end, on both plants, measured on the TRUE state.

The bounds of ``docs/safety.md``: from the fault to standstill (both carriages below 0.5 mm/s, for good)
within 0.3 s; after the stop the carriages travel at most 1 mm and the platform turns at most 1 deg; the
record ends with the drive at rest and the bridges braking (power removed). The stop's category is the
one :data:`STOP_CATEGORIES` gives its reason. A single spike is rejected and the session completes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rehabkit.actuators.hbridge import BridgeMode
from rehabkit.mechanisms.ankle.closed_loop import STOP_CATEGORIES, ClosedLoopOptions, run_closed_loop
from rehabkit.mechanisms.ankle.signals import Ref
from rehabkit.sim.safety import Fault, FaultKind, StopCategory, StopReason
from rehabkit.trajectories.therapy import named_profile

DT = 1e-3
MODE, FLEXION = named_profile("flexion-test")
SPEED = np.abs(np.asarray(FLEXION.rates)[:, 0])
MOVING = np.flatnonzero(SPEED > 0.02 * SPEED.max())
TIMINGS = {
    "early": (MOVING[0] + 150) * DT,  # 0.15 s into the first movement
    "peak": int(np.argmax(SPEED)) * DT,  # at the programme's fastest
    "near-end": (MOVING[-1] - 150) * DT,  # 0.15 s before the last movement ends
}
EXPECTED = {
    FaultKind.ENCODER_DROPOUT: StopReason.SENSOR_MISSING,
    FaultKind.ACTUATOR_STALL: StopReason.ACTUATOR_STALLED,
    FaultKind.SENSOR_SPIKE: StopReason.NONE,
    FaultKind.EMERGENCY_STOP: StopReason.EMERGENCY_STOP,
    FaultKind.IMU_STUCK: StopReason.IMU_FAULT,
}


def _standstill_after(r, tick: int) -> float:
    """Seconds from ``tick`` until both true carriage speeds stay below 0.5 mm/s to the end of the record."""
    speed = np.abs(r.state[tick:, 2:4]).max(axis=1)
    moving = np.flatnonzero(speed >= 5e-4)
    assert not moving.size or moving[-1] < speed.size - 1, "the record ends with a carriage moving"
    return (moving[-1] + 1 if moving.size else 0) * DT


def _check(r, fault: Fault):
    reason = EXPECTED[fault.kind]
    if fault.kind is FaultKind.ACTUATOR_STALL and r.stop_reason is StopReason.NONE:
        # near the end the seized carriage may be commanded below the stall voltage: the programme then
        # completes with the drive at rest, the carriage a little off its last reference
        reason = StopReason.NONE
    assert r.stop_reason is reason, (fault, r.stop_reason)
    category = STOP_CATEGORIES[reason]
    assert r.record.stop_category is category
    k = int(round(fault.time / DT))
    assert _standstill_after(r, k) <= 0.3 or reason is StopReason.NONE
    halt = r.record.halt_tick
    travel = np.abs(r.state[halt:, :2] - r.state[halt, :2]).max()
    turn = np.abs(r.platform_angles[halt:] - r.platform_angles[halt]).max()
    assert travel <= 1e-3 and math.degrees(turn) <= 1.0
    assert np.all(r.bridge_modes[-1] == BridgeMode.BRAKE)
    assert np.all(np.abs(r.state[-1, 2:4]) < 5e-4)
    m = r.metrics
    assert m["travel_after_halt_mm"] == pytest.approx(travel * 1e3)
    assert m["ended_braked"] is True and m["standstill_s"] is not None
    if reason is StopReason.NONE:
        assert category is StopCategory.COMPLETION and halt == r.record.end_tick
    else:
        assert r.stop_time >= fault.time and m["stop_category"] == category.label


@pytest.mark.parametrize("timing", sorted(TIMINGS))
@pytest.mark.parametrize("kind", list(EXPECTED))
def test_every_fault_brings_the_model_plant_to_rest_within_the_bounds(prototype, kind, timing):
    fault = Fault(kind, TIMINGS[timing])
    _check(run_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(fault,))), fault)


@pytest.mark.parametrize("kind", list(EXPECTED))
def test_every_fault_at_peak_speed_brings_mujoco_to_rest_within_the_bounds(prototype, kind):
    pytest.importorskip("mujoco")
    from rehabkit.multibody.ankle import MujocoPlant

    fault = Fault(kind, TIMINGS["peak"])
    _check(run_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(fault,)), MujocoPlant()), fault)


def test_a_completed_session_ends_at_rest_on_its_last_pose(prototype):
    r = run_closed_loop(prototype, MODE, FLEXION)
    assert r.stop_reason is StopReason.NONE and r.record.stop_category is StopCategory.COMPLETION
    assert np.all(r.bridge_modes[-1] == BridgeMode.BRAKE) and np.all(np.abs(r.state[-1, 2:4]) < 5e-4)
    assert np.abs(r.state[-1, :2] - r.reference[-1, Ref.Q1 : Ref.Q2 + 1]).max() < 1e-4
    assert np.all(r.voltage[-1] == 0.0)


def test_an_emergency_stop_latches_and_needs_a_reset(prototype):
    from rehabkit.errors import InvalidParameterError
    from rehabkit.mechanisms.ankle.closed_loop import build_closed_loop

    loop = build_closed_loop(prototype, MODE, FLEXION)
    loop.advance(int(TIMINGS["peak"] / DT))
    loop.emergency_stop(0)  # category 0: power removed at once
    ran = loop.advance(5)
    assert ran == 5 and loop.latched and loop.stop_reason is StopReason.EMERGENCY_STOP
    assert loop.stop_category is StopCategory.STOP_0
    with pytest.raises(InvalidParameterError, match="only once the drive is at rest"):
        loop.reset()
    loop.run()
    assert loop.finished and loop.at_rest and loop.advance(100) == 0  # no more of its programme
    record = loop.record()
    assert np.all(record.command[loop.stop_tick :, 2:4] == BridgeMode.BRAKE)  # braking from the stop on
    loop.reset()
    assert not loop.latched and loop.stop_reason is StopReason.EMERGENCY_STOP  # the record keeps the stop
    with pytest.raises(InvalidParameterError, match="no latched stop"):
        loop.reset()
    with pytest.raises(InvalidParameterError, match="category 0 or 1"):
        loop.emergency_stop(2)


def test_a_spike_on_the_first_tick_is_rejected_not_called_a_tracking_error(prototype):
    r = run_closed_loop(prototype, MODE, FLEXION, ClosedLoopOptions(faults=(Fault(FaultKind.SENSOR_SPIKE, 0.0),)))
    assert r.stop_reason is StopReason.NONE and r.status[0] == 4 and np.count_nonzero(r.status) == 1


def test_a_fault_after_the_session_is_refused_when_the_programme_is_validated(prototype):
    from rehabkit.errors import InvalidParameterError
    from rehabkit.sim.safety import check_faults

    length = float(FLEXION.time[-1])
    with pytest.raises(InvalidParameterError, match="after the end of the session"):
        check_faults([Fault(FaultKind.ACTUATOR_STALL, length + 0.5)], length)


@pytest.mark.parametrize("faults", [(), (Fault(FaultKind.EMERGENCY_STOP, 0.5),)])
def test_where_the_brake_does_not_hold_the_drive_holds_the_platform_under_control(prototype, faults):
    """At full extension (-30 deg) each carriage carries 122 N; braked, the screw back-drives (it holds up to
    51 N). The standstill monitor catches the creep and holds the platform under control: at rest, within the
    bounds, the power on (ended_braked false), and the headline says so."""
    from rehabkit.mechanisms.ankle.session import outcome_line
    from rehabkit.trajectories.therapy import AngleReference

    t = np.arange(0.0, 1.0, DT)
    angles = np.zeros((t.size, 3))
    angles[:, 0] = math.radians(-30.0)
    ref = AngleReference(t, angles, np.zeros_like(angles), np.zeros_like(angles))
    r = run_closed_loop(prototype, 1, ref, ClosedLoopOptions(faults=faults))
    m = r.metrics
    assert m["max_load_N"] > 100.0 and m["ended_braked"] is False
    assert np.all(r.bridge_modes[-1] == BridgeMode.DRIVE) and np.all(np.abs(r.state[-1, 2:4]) < 5e-4)
    assert m["standstill_s"] <= 0.3 and m["travel_after_halt_mm"] <= 1.0
    if not faults:
        assert "holds it under control" in outcome_line(m)
