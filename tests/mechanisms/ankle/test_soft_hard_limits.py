"""Soft and hard limits of the ankle supervisor (issue 13, item 6): validation, each hard limit stopping a run
that exceeds it, each soft band slowing the programme, and the programme played at full rate bit for bit."""

import math
from dataclasses import replace

import numpy as np
import pytest
from numba import njit

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle.closed_loop import (
    STOP_CATEGORIES,
    ClosedLoopOptions,
    SupervisorLimits,
    build_closed_loop,
    limits_table,
    result_from_record,
    run_closed_loop,
)
from rehabkit.mechanisms.ankle.geometry import RangeOfMotion
from rehabkit.mechanisms.ankle.session import STOP_EXPLANATIONS, outcome_line, run_session
from rehabkit.mechanisms.ankle.signals import Aux, Ref
from rehabkit.reports.ankle_session import save_session
from rehabkit.sim._loop_kernels import reference_row
from rehabkit.sim.loop import reference_rows
from rehabkit.sim.safety import SoftLimit, StopCategory, StopReason
from rehabkit.trajectories.therapy import Movement, TherapyProgramme, named_profile

DT = 1e-3
MOTION_START = 1.25  # the flexion test rests at home until then (s)


def _programme(mode, movement, positive_deg, negative_deg, repetitions, rate):
    mv = Movement(movement, math.radians(positive_deg), math.radians(negative_deg))
    return TherapyProgramme(mode=mode, movements=(mv,), repetitions=repetitions, rate=rate).reference()


@pytest.fixture(scope="module")
def flexion_test():
    return named_profile("flexion-test")[1]


@pytest.fixture(scope="module")
def fast_flexion():
    """Flexion 30 / extension 20 deg at 10 rep/min: beyond the motor, it stops as it is (the command saturates)."""
    return _programme(1, "flexion-extension", 30, 20, 1, 10.0)


def _run(geometry, reference, mode=1, **limits):
    return run_closed_loop(geometry, mode, reference, ClosedLoopOptions(limits=SupervisorLimits(**limits)))


def _warned(result):
    return {w["limit"] for w in result.metrics["soft_limit_warnings"]}


# --- the limits object ---------------------------------------------------------------------------------


def test_the_new_reasons_and_aux_columns_keep_their_places():
    assert [(r.name, int(r)) for r in StopReason][10:] == [
        ("ACTUATOR_STALLED", 10), ("IMU_FAULT", 11), ("POSE_DISAGREES", 12), ("SPEED_LIMIT", 13),
        ("INTERACTION_LOAD", 14), ("OPERATOR_STOP", 15), ("DEVICE_LOST", 16), ("DEADLINE_MISSED", 17),
        ("DEVICE_FAULT", 18), ("INTERACTION_TORQUE", 19),
    ]  # fmt: skip
    assert [int(r) for r in StopReason] == list(range(len(StopReason)))  # stop_categories() indexes by position
    assert [(a.name, int(a)) for a in Aux][11:] == [
        ("LOOP_CLOSURE_ERROR", 11), ("PSI_X_IMU", 12), ("PSI_Y_IMU", 13), ("PSI_Z_IMU", 14),
        ("IMU_DISAGREEMENT", 15), ("REFERENCE_RATE", 16), ("SOFT_LIMITS", 17), ("PATIENT_X", 18),
        ("PATIENT_Y", 19), ("PATIENT_Z", 20), ("PATIENT_X_ESTIMATED", 21), ("PATIENT_Y_ESTIMATED", 22),
        ("PATIENT_Z_ESTIMATED", 23), ("PSI_X_COMMANDED", 24), ("PSI_Y_COMMANDED", 25), ("PSI_Z_COMMANDED", 26),
        ("ASSISTANCE_X", 27), ("ASSISTANCE_Y", 28), ("ASSISTANCE_Z", 29),
    ]  # fmt: skip
    for reason in StopReason:
        assert reason in STOP_CATEGORIES
        assert reason is StopReason.NONE or reason.label in STOP_EXPLANATIONS
    for reason in (StopReason.IMU_FAULT, StopReason.POSE_DISAGREES, StopReason.SPEED_LIMIT,
                   StopReason.INTERACTION_LOAD, StopReason.JOINT_LIMIT, StopReason.INTERACTION_TORQUE):  # fmt: skip
        assert STOP_CATEGORIES[reason] is StopCategory.STOP_1


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"soft_speed": 0.12}, "soft speed limit = 120 mm/s is not inside its hard limit (limit < 100 mm/s)"),
        ({"soft_speed": 0.1}, "soft speed limit = 100 mm/s is not inside its hard limit (limit < 100 mm/s)"),
        ({"speed": -0.05}, "hard speed limit = -50 mm/s must be positive (limit > 0 mm/s)"),
        ({"speed": math.inf}, "hard speed limit must be a finite number, got inf mm/s"),
        ({"soft_tracking_error": 6e-3}, "soft tracking-error limit = 6 mm is not inside its hard limit (limit < 5 mm)"),
        ({"soft_tracking_error": 0.0}, "soft tracking-error limit = 0 mm must be positive (limit > 0 mm)"),
        ({"soft_voltage": 1.0}, "soft voltage limit = 100 % of the supply is not inside its hard limit (limit < 100 %"),
        ({"soft_voltage": math.nan}, "soft voltage limit must be a finite number, got nan % of the supply"),
        ({"interaction_load": 0.0}, "hard interaction-load limit = 0 N must be positive (limit > 0 N)"),
        (
            {"interaction_load": 50.0, "soft_interaction_load": 80.0},
            "soft interaction-load limit = 80 N is not inside its hard limit (limit < 50 N)",
        ),
        (
            {"soft_range_margin": math.radians(95)},
            "soft range-of-motion margin = 95 deg is not narrower than its hard limit (limit < 90 deg)",
        ),
        (
            {"range_of_motion": RangeOfMotion.from_degrees(eversion=5.0), "soft_range_margin": math.radians(10)},
            "soft eversion margin = 10 deg is not narrower than its hard limit (limit < 5 deg)",
        ),
        ({"min_reference_rate": 0.0}, "min_reference_rate = 0.0 must be in (0, 1]"),
        ({"min_reference_rate": 1.5}, "min_reference_rate = 1.5 must be in (0, 1]"),
        ({"soft_speed": "fast"}, "soft speed limit must be a number, got 'fast'"),
    ],
)
def test_invalid_limits_are_refused_in_one_line_naming_the_quantity_the_value_and_the_limit(changes, message):
    with pytest.raises(InvalidParameterError) as err:
        SupervisorLimits(**changes)
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_a_soft_range_margin_wider_than_the_geometrys_range_is_refused_when_the_loop_is_built(prototype, flexion_test):
    limits = SupervisorLimits(soft_range_margin=math.radians(25.0))  # eversion's hard limit is 22 + 1 deg
    with pytest.raises(InvalidParameterError, match=r"^soft eversion margin = 25 deg is not narrower than its hard "
                                                     r"limit \(limit < 23 deg\)$"):  # fmt: skip
        build_closed_loop(prototype, 1, flexion_test, ClosedLoopOptions(limits=limits))


def test_valid_soft_bands_are_kept_and_listed():
    limits = SupervisorLimits(soft_speed=0.08, soft_voltage=0.9, soft_range_margin=math.radians(3))
    assert limits.soft_bands == [SoftLimit.RANGE_OF_MOTION, SoftLimit.SPEED, SoftLimit.VOLTAGE]
    rows = {r["quantity"]: r for r in limits_table(limits, RangeOfMotion(), 12.0)}
    assert rows["flexion"]["hard"] == pytest.approx(46.8) and rows["flexion"]["soft"] == pytest.approx(43.8)
    assert rows["speed"]["soft"] == pytest.approx(80.0) and rows["interaction load"]["soft"] is None
    assert [r["soft"] for r in rows.values() if r["unit"] == "V"] == [pytest.approx(10.8)]


# --- the defaults: the default session and the thesis's profiles reach no hard limit -----------------------


@pytest.mark.parametrize(
    "mode, reference",
    [
        (1, _programme(1, "flexion-extension", 30, 20, 3, 5.0)),  # the default session (rehabkit ankle therapy)
        named_profile("flexion-test"),
        named_profile("co-simulation", time_scale=7.18),  # the fastest the motor follows; 46 deg of flexion
        (2, _programme(2, "inversion-eversion", 15, 15, 2, 5.0)),
        (1, _programme(1, "abduction-adduction", 15, 15, 1, 5.0)),
    ],
)
def test_the_default_hard_limits_leave_the_default_session_and_the_thesiss_profiles_alone(prototype, mode, reference):
    r = run_closed_loop(prototype, mode, reference)
    assert r.stop_reason is StopReason.NONE
    assert r.metrics["soft_limit_warnings"] == [] and r.metrics["min_reference_rate"] == 1.0
    assert r.metrics["max_speed_mm_s"] < 0.6 * SupervisorLimits().speed * 1e3


# --- each hard limit stops a run that exceeds it -------------------------------------------------------------


def test_a_range_of_motion_inside_the_programmes_amplitude_stops_at_the_joint_limit(prototype, flexion_test):
    r = _run(prototype, flexion_test, range_of_motion=RangeOfMotion.from_degrees(flexion=25.0))
    assert r.stop_reason is StopReason.JOINT_LIMIT and r.record.stop_category is StopCategory.STOP_1
    k = r.record.stop_tick
    psi_x = np.degrees(r.estimated_angles[:, 0])
    assert psi_x[k] > 25.0 >= psi_x[:k].max()  # stopped on the first estimate beyond the limit
    assert r.metrics["ended_braked"] and r.metrics["standstill_s"] is not None
    assert "hard range-of-motion limit" in outcome_line(r.metrics)


def test_mode_2_stops_at_its_eversion_limit(prototype):
    reference = _programme(2, "inversion-eversion", 15, 15, 1, 10.0)
    r = _run(prototype, reference, mode=2, range_of_motion=RangeOfMotion.from_degrees(eversion=10.0))
    assert r.stop_reason is StopReason.JOINT_LIMIT
    assert np.degrees(r.estimated_angles[r.record.stop_tick, 2]) > 10.0


def test_a_speed_limit_below_the_programmes_speed_stops_the_run(prototype, flexion_test):
    limit = 0.035  # the flexion test reaches 41 mm/s
    r = _run(prototype, flexion_test, speed=limit)
    assert r.stop_reason is StopReason.SPEED_LIMIT and r.record.stop_category is StopCategory.STOP_1
    k = r.record.stop_tick
    assert run_closed_loop(prototype, 1, flexion_test).metrics["max_speed_mm_s"] > 1.1 * limit * 1e3  # it asks for more
    assert 0.9 * limit < np.abs(r.state[:k, 2:4]).max() < 1.1 * limit  # stopped as the carriage reached it
    assert r.metrics["ended_braked"]


def test_a_load_limit_below_the_foots_static_load_stops_the_run_before_it_moves(prototype, flexion_test):
    r = _run(prototype, flexion_test, interaction_load=20.0)  # each carriage carries 28 N at home
    assert r.stop_reason is StopReason.INTERACTION_LOAD and r.record.stop_category is StopCategory.STOP_1
    assert r.stop_time < MOTION_START
    assert np.abs(r.loads[r.record.stop_tick]).max() > 20.0  # the true load is beyond the limit too
    assert "interaction-load" in outcome_line(r.metrics)


# --- each soft band slows the programme ---------------------------------------------------------------------


def _check_slowed(r, limit):
    """A slowed run is consistent: the rate column below 1 where the band was active, the warning, the stretch."""
    m = r.metrics
    assert limit.label in _warned(r)
    warning = next(w for w in m["soft_limit_warnings"] if w["limit"] == limit.label)
    rate, mask = r.record["reference_rate"], r.record["soft_limits"].astype(int)
    active = (mask & limit.bit) != 0
    assert warning["first_s"] == pytest.approx(r.time[np.flatnonzero(active)[0]])
    assert warning["duration_s"] == pytest.approx(active.sum() * DT)
    assert 0.5 <= m["min_reference_rate"] == rate.min() < 1.0
    assert m["programme_stretch_s"] > 0.0
    assert np.allclose(np.diff(r.time), DT)  # the time column stays the ticks'
    assert "SLOWED by a soft limit" in outcome_line(m)


def test_a_soft_speed_band_keeps_the_carriages_below_the_hard_speed_limit(prototype, flexion_test):
    assert _run(prototype, flexion_test, speed=0.035).stop_reason is StopReason.SPEED_LIMIT
    r = _run(prototype, flexion_test, speed=0.035, soft_speed=0.02)
    assert r.stop_reason is StopReason.NONE
    assert np.abs(r.state[:, 2:4]).max() < 0.035
    _check_slowed(r, SoftLimit.SPEED)
    # the same path, played more slowly: it ends where the programme does, later by the stretch
    end = r.record.end_tick
    assert (end - len(flexion_test.time)) * DT == pytest.approx(r.metrics["programme_stretch_s"], abs=2 * DT)
    assert np.degrees(r.reference[:, Ref.PSI_X].max()) == pytest.approx(30.0, abs=1e-6)
    assert np.array_equal(r.reference[end], r.reference[-1])  # the tail holds the last pose


def test_a_soft_voltage_band_keeps_a_too_fast_programme_off_the_supply(prototype, fast_flexion):
    assert _run(prototype, fast_flexion).stop_reason is not StopReason.NONE  # it saturates and stops as it is
    r = _run(prototype, fast_flexion, soft_voltage=0.75)
    assert r.stop_reason is StopReason.NONE
    assert r.metrics["max_voltage_V"] < 12.0 and r.metrics["time_at_voltage_limit_s"] == 0.0
    _check_slowed(r, SoftLimit.VOLTAGE)


def test_a_soft_tracking_band_keeps_the_error_below_its_hard_limit(prototype, fast_flexion):
    assert _run(prototype, fast_flexion, tracking_error=1e-3).stop_reason is StopReason.TRACKING_ERROR
    r = _run(prototype, fast_flexion, tracking_error=1e-3, soft_tracking_error=2e-4)
    _check_slowed(r, SoftLimit.TRACKING_ERROR)
    assert r.stop_reason is not StopReason.TRACKING_ERROR and r.metrics["max_actuator_error_mm"] < 1.0
    # it comes late for a motor already saturated (the error grows once the command is at the supply): the
    # voltage then stops the run, unless its own band slows the programme first
    assert r.stop_reason is StopReason.VOLTAGE_SATURATED
    both = _run(prototype, fast_flexion, tracking_error=1e-3, soft_tracking_error=2e-4, soft_voltage=0.75)
    assert both.stop_reason is StopReason.NONE


def test_a_soft_load_band_warns_and_slows_but_cannot_lower_the_foots_load(prototype, flexion_test):
    r = _run(prototype, flexion_test, interaction_load=150.0, soft_interaction_load=60.0)
    assert r.stop_reason is StopReason.NONE
    _check_slowed(r, SoftLimit.INTERACTION_LOAD)
    # the foot's static load does not depend on the programme's speed: slowing does not keep it below the limit
    low = _run(prototype, flexion_test, interaction_load=20.0, soft_interaction_load=10.0)
    assert low.stop_reason is StopReason.INTERACTION_LOAD
    assert "interaction-load" in _warned(low)
    assert low.metrics["soft_limit_warnings"][0]["first_s"] < low.stop_time


def test_a_soft_range_band_slows_near_the_boundary_and_the_hard_one_still_stops(prototype, flexion_test):
    inside = _run(prototype, flexion_test, range_of_motion=RangeOfMotion.from_degrees(flexion=32.0),
                  soft_range_margin=math.radians(5.0))  # fmt: skip
    assert inside.stop_reason is StopReason.NONE
    _check_slowed(inside, SoftLimit.RANGE_OF_MOTION)
    first = next(w["first_s"] for w in inside.metrics["soft_limit_warnings"])
    k = int(round(first / DT))
    assert np.degrees(inside.estimated_angles[k, 0]) > 27.0 >= np.degrees(inside.estimated_angles[:k, 0]).max()
    assert np.degrees(inside.estimated_angles[:, 0].max()) == pytest.approx(30.0, abs=0.1)  # the amplitude kept
    # slowing does not change the amplitude: a programme beyond the hard limit still stops there
    beyond = _run(prototype, flexion_test, range_of_motion=RangeOfMotion.from_degrees(flexion=25.0),
                  soft_range_margin=math.radians(5.0))  # fmt: skip
    assert beyond.stop_reason is StopReason.JOINT_LIMIT
    assert beyond.metrics["soft_limit_warnings"][0]["first_s"] < beyond.stop_time
    assert beyond.record["reference_rate"][beyond.record.stop_tick] < 1.0


def test_mode_2_is_slowed_by_its_soft_bands_too(prototype):
    reference = _programme(2, "inversion-eversion", 15, 15, 1, 10.0)
    r = _run(prototype, reference, mode=2, soft_range_margin=math.radians(10.0))
    assert r.stop_reason is StopReason.NONE
    _check_slowed(r, SoftLimit.RANGE_OF_MOTION)


# --- at full rate, the same bits -------------------------------------------------------------------------------


def test_soft_bands_never_entered_leave_the_record_bit_identical(prototype, flexion_test):
    plain = run_closed_loop(prototype, 1, flexion_test)
    banded = _run(prototype, flexion_test, soft_speed=0.09, soft_voltage=0.95, soft_interaction_load=900.0)
    assert banded.metrics["soft_limit_warnings"] == [] and banded.metrics["programme_stretch_s"] == 0.0
    a, b = plain.record, banded.record
    assert len(a) == len(b) and a.end_tick == b.end_tick == len(flexion_test.time)
    for group in ("time", "state", "measured", "command", "aux", "reference", "status"):
        assert np.array_equal(getattr(a, group), getattr(b, group)), group
    assert np.all(b["reference_rate"] == 1.0) and np.all(b["soft_limits"] == 0.0)


@njit
def _rows_compiled(model, data, phases, rates, out):
    for n in range(phases.shape[0]):
        row = reference_row(model, data, phases[n], rates[n])
        for c in range(row.shape[0]):
            out[n, c] = row[c]


def test_the_compiled_reference_row_and_its_numpy_twin_give_the_same_bits(prototype, flexion_test):
    loop = build_closed_loop(prototype, 1, flexion_test)
    rng = np.random.default_rng(13)
    n_refs = loop.model.references.shape[0]
    phases = np.concatenate([rng.uniform(0.0, n_refs + 50.0, 500), np.arange(0.0, 20.0), [n_refs - 1.0, n_refs]])
    rates = np.concatenate([rng.uniform(0.5, 1.0, 500), np.ones(22)])
    out = np.zeros((phases.size, loop.model.references.shape[1]))
    _rows_compiled(loop.model, loop.data, phases, rates, out)
    twin = reference_rows(loop.model.references, phases, rates, loop.model.reference_scaling)
    assert np.array_equal(out, twin)
    assert np.array_equal(twin[500:520], loop.model.references[:20])  # whole phases at full rate: the rows


def test_a_slowed_record_advanced_in_pieces_is_the_same_as_in_one_call(prototype, flexion_test):
    options = ClosedLoopOptions(limits=SupervisorLimits(speed=0.035, soft_speed=0.02))
    whole = build_closed_loop(prototype, 1, flexion_test, options)
    whole.run()
    pieces = build_closed_loop(prototype, 1, flexion_test, options)
    while not pieces.finished:
        pieces.advance(777)
    a, b = result_from_record(whole).record, result_from_record(pieces).record
    assert np.array_equal(a.state, b.state) and np.array_equal(a.reference, b.reference)
    assert a.end_tick == b.end_tick > len(flexion_test.time)


# --- the report -------------------------------------------------------------------------------------------------


def test_the_report_shows_the_limits_and_says_the_session_was_slowed(prototype, flexion_test, tmp_path):
    limits = SupervisorLimits(speed=0.035, soft_speed=0.02)
    session = run_session(prototype, 1, flexion_test, options=ClosedLoopOptions(limits=limits))
    assert session.result.metrics["min_reference_rate"] < 1.0
    page = tmp_path / "report.html"
    save_session(session, tmp_path)
    text = page.read_text(encoding="utf-8")
    assert "Supervised limits" in text and "SLOWED by a soft limit: speed" in text
    assert "<td>speed</td><td>35</td><td>20</td><td>mm/s</td>" in text
    assert "<td>interaction load</td><td>1000</td><td>off</td><td>N</td>" in text
    plain = replace(session.result, metrics={**session.result.metrics, "soft_limit_warnings": []})
    assert "SLOWED" not in outcome_line(plain.metrics)
