"""Gait reference of the biped thesis (§4.3.5; spec §7.5-7.7, V1, V2): Table 4.7, phasing, signs, bad input."""

import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.trajectories.gait import (
    GAIT_CYCLE_S,
    JOINTS,
    TABLE_4_5_DEG,
    THESIS_GAIT,
    GaitPattern,
    JointViaPoints,
    anatomical_angles_at_percent,
    gait_angles_at_percent,
    gait_reference,
)

PERCENT = np.arange(0, 101, 10)

#: Table 4.7 of the thesis as printed (deg), anatomical angles every 10 % of the cycle.
TABLE_4_7_DEG = {
    "hip": (25, 22.6, 12.3, -2.3, -12.6, -15, -5.1, 22.1, 32, 28.5, 25),
    "knee": (10, 21, 18.2, 10.7, 8, 19.9, 53, 65, 53.4, 21.5, 10),
    "ankle": (-5, 1, 7, 11, 15, -0.5, -16, -4, 8, 1.5, -5),
}

#: Spec §7.5 [D]: the same entries recomputed, three decimals.
EXACT_DEG = {
    "hip": (25, 22.683, 12.302, -2.302, -12.683, -15, -5.136, 22.136, 32, 28.5, 25),
    "knee": (10, 21, 18.272, 10.728, 8, 19.963, 53.037, 65, 53.457, 21.543, 10),
    "ankle": (-5, 1, 7, 11, 15, -0.5, -16, -4, 8, 1.5, -5),
}

#: Table 4.6 via points as (percent, deg) pairs, read back from the thesis pattern.
THESIS_GAIT_POINTS = {
    j: list(zip(getattr(THESIS_GAIT, j).percent, np.degrees(getattr(THESIS_GAIT, j).angle))) for j in JOINTS
}


def _truncated(x, decimals=1):
    """Cut (towards zero) to ``decimals``, after dropping rounding noise below 1e-9 deg."""
    scale = 10**decimals
    return math.trunc(round(x, 9) * scale) / scale


@pytest.mark.parametrize("column", range(11))
@pytest.mark.parametrize("joint", JOINTS)
def test_table_4_7_exactly(joint, column):
    """Every entry of Table 4.7 at its printed precision (the thesis truncates to 0.1 deg)."""
    got = math.degrees(float(anatomical_angles_at_percent(PERCENT[column])[JOINTS.index(joint)]))
    assert _truncated(got) == pytest.approx(TABLE_4_7_DEG[joint][column], abs=1e-12)
    assert got == pytest.approx(EXACT_DEG[joint][column], abs=5e-4)


def test_table_4_7_is_truncated_not_rounded():
    got = np.degrees(anatomical_angles_at_percent(PERCENT))
    hip = got[:, 0]
    assert round(hip[1], 1) == pytest.approx(22.7)  # 22.683 rounds up ...
    assert TABLE_4_7_DEG["hip"][1] == 22.6  # ... but the thesis prints 22.6
    rounded = [round(float(x), 1) for x in got[:, 1]]
    assert rounded != list(map(float, TABLE_4_7_DEG["knee"]))


def test_via_points_of_table_4_6_are_met_at_rest():
    """Spec V2: the angles of Table 4.6 at their percentages, with zero velocity and acceleration."""
    for j, joint in enumerate(JOINTS):
        vp = getattr(THESIS_GAIT, joint)
        q, qd, qdd = THESIS_GAIT.anatomical_at_percent(np.array(vp.percent))
        np.testing.assert_allclose(q[:, j], vp.angle, atol=1e-15)
        np.testing.assert_allclose(qd[:, j], 0.0, atol=1e-15)
        np.testing.assert_allclose(qdd[:, j], 0.0, atol=1e-15)
    # the hip at 10 % is not a via point: 22.68 deg, not Table 4.5's proposed 20 deg
    assert math.degrees(float(anatomical_angles_at_percent(10.0)[0])) != pytest.approx(TABLE_4_5_DEG["hip"][1], abs=1)


def test_v2_peak_reference_speeds():
    t = np.linspace(0.0, GAIT_CYCLE_S, 120001)
    _, qd, _ = gait_reference(t)
    peak = np.degrees(np.abs(qd[:, :3]).max(axis=0))
    np.testing.assert_allclose(peak, [24.48, 29.69, 24.22], atol=0.005)
    # hip -15 -> 32 deg in 3.6 s, knee 8 -> 65 in 3.6 s, ankle 15 -> -16 in 2.4 s: 1.875 |dq| / T
    np.testing.assert_allclose(peak, [1.875 * 47 / 3.6, 1.875 * 57 / 3.6, 1.875 * 31 / 2.4], rtol=1e-6)


def test_timing_10_percent_is_1_2_seconds_and_the_cycle_repeats():
    t = 1.2 * np.arange(11)
    q, _, _ = gait_reference(t)
    right = np.degrees(q[:, :3]) * np.array([1, -1, 1])
    np.testing.assert_allclose(right, np.degrees(anatomical_angles_at_percent(PERCENT)), atol=1e-9)
    s = np.linspace(0.0, 12.0, 97)
    for a, b in zip(gait_reference(s), gait_reference(s + 3 * GAIT_CYCLE_S)):
        np.testing.assert_allclose(a, b, atol=1e-9)


def test_left_leg_runs_half_a_cycle_behind():
    t = np.linspace(0.0, 24.0, 481)
    q, qd, qdd = gait_reference(t)
    for now in (q, qd, qdd):
        assert now.shape == (481, 6)
    q_behind, qd_behind, qdd_behind = gait_reference(t - 6.0)
    q_ahead, _, _ = gait_reference(t + 6.0)
    np.testing.assert_allclose(q[:, 3:], q_behind[:, :3], atol=1e-12)
    np.testing.assert_allclose(qd[:, 3:], qd_behind[:, :3], atol=1e-12)
    np.testing.assert_allclose(qdd[:, 3:], qdd_behind[:, :3], atol=1e-12)
    np.testing.assert_allclose(q[:, 3:], q_ahead[:, :3], atol=1e-12)
    # at t = 0 the left leg starts at the 50 % column: hip -15, knee 19.963 (robot -19.963), ankle -0.5 deg
    np.testing.assert_allclose(np.degrees(q[0, 3:]), [-15.0, -19.962963, -0.5], atol=1e-6)
    assert not np.allclose(q[:, :3], q[:, 3:])


def test_sign_mapping_keeps_the_gait_inside_table_5_2():
    """Robot = (+hip, -knee, +ankle): every reference angle within Table 5.2's ranges, knee in [-90, 0] deg."""
    q, _, _ = gait_reference(np.linspace(0.0, 12.0, 12001))
    deg = np.degrees(q)
    for leg in (slice(0, 3), slice(3, 6)):
        hip, knee, ankle = deg[:, leg].T
        assert hip.min() >= -15 - 1e-9 and hip.max() <= 90
        assert knee.min() >= -90 and knee.max() <= 0
        assert ankle.min() >= -25 and ankle.max() <= 20
    assert np.degrees(gait_angles_at_percent(70.0))[1] == pytest.approx(-65.0)  # spec §7.6 example
    anatomical = GaitPattern.from_degrees(
        THESIS_GAIT_POINTS["hip"], THESIS_GAIT_POINTS["knee"], THESIS_GAIT_POINTS["ankle"], robot_sign=(1, 1, 1)
    )
    assert np.degrees(anatomical.angles_at_percent(70.0))[1] == pytest.approx(65.0)


def test_gait_angles_at_percent_gives_the_six_cli_angles():
    q = np.degrees(gait_angles_at_percent(20.0))
    assert q.shape == (6,)
    table = {j: TABLE_4_7_DEG[j] for j in JOINTS}
    # right leg at 20 %, left leg at 70 %
    assert [_truncated(x) for x in q[:3] * [1, -1, 1]] == [table["hip"][2], table["knee"][2], table["ankle"][2]]
    assert [_truncated(x) for x in q[3:] * [1, -1, 1]] == [table["hip"][7], table["knee"][7], table["ankle"][7]]
    np.testing.assert_allclose(gait_angles_at_percent([0.0, 100.0])[0], gait_angles_at_percent([0.0, 100.0])[1])
    assert gait_angles_at_percent(np.zeros((2, 4))).shape == (2, 4, 6)


def test_rates_match_finite_differences_of_the_angles():
    t = np.linspace(0.1, 11.9, 60)
    h = 1e-5
    q, qd, qdd = gait_reference(t)
    np.testing.assert_allclose(qd, (gait_reference(t + h)[0] - gait_reference(t - h)[0]) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(qdd, (gait_reference(t + h)[1] - gait_reference(t - h)[1]) / (2 * h), atol=1e-6)


def test_a_pattern_through_every_column_of_table_4_5():
    pts = {j: list(zip(PERCENT, TABLE_4_5_DEG[j])) for j in JOINTS}
    pattern = GaitPattern.from_degrees(pts["hip"], pts["knee"], pts["ankle"], cycle_s=10.0)
    got = np.degrees(anatomical_angles_at_percent(PERCENT, pattern))
    np.testing.assert_allclose(got, np.array([TABLE_4_5_DEG[j] for j in JOINTS]).T, atol=1e-12)
    q, _, _ = gait_reference(np.arange(11.0), pattern)  # 10-s cycle: 1 s per 10 %
    np.testing.assert_allclose(np.degrees(q[:, 0]), TABLE_4_5_DEG["hip"], atol=1e-9)


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (
            [(0, 10), (40, 8), (10, 21), (100, 10)],
            r"knee via-point percentages must increase strictly: 10 % follows 40 %",
        ),
        (
            [(0, 10), (40, 8), (40, 21), (100, 10)],
            r"knee via-point percentages must increase strictly: 40 % follows 40 %",
        ),
        ([(0, 10), (50, 8), (120, 10)], r"knee via-point percentage 120 % is outside \[0, 100\] %"),
        ([(-10, 10), (50, 8), (100, 10)], r"knee via-point percentage -10 % is outside"),
        ([(10, 10), (50, 8), (100, 10)], r"knee via-point percentages must run from 0 % to 100 %"),
        ([(0, 10), (50, 8), (90, 10)], r"knee via-point percentages must run from 0 % to 100 %"),
        ([(0, 10), (50, 8), (100, 12)], r"knee via-point angle at 100 % \(12 deg\) must equal the angle at 0 %"),
        ([(0, 10)], r"knee via points: give at least two percentages"),
        ([(0, 10), (math.nan, 8), (100, 10)], r"knee via-point percentages must be finite"),
        ([(0, 10), (50, math.inf), (100, 10)], r"knee via-point angles must be finite"),
    ],
)
def test_bad_via_points_are_refused(points, message):
    with pytest.raises(InvalidParameterError, match=message):
        JointViaPoints.from_degrees("knee", points)


def test_bad_percent_time_and_pattern_parameters_are_refused():
    with pytest.raises(InvalidParameterError, match=r"gait-cycle percentage must lie in \[0, 100\] %, got 105 %"):
        gait_angles_at_percent(105.0)
    with pytest.raises(InvalidParameterError, match=r"gait-cycle percentage must lie in \[0, 100\] %, got -0.5 %"):
        anatomical_angles_at_percent([10.0, -0.5])
    with pytest.raises(InvalidParameterError, match="gait-cycle percentage must be finite"):
        gait_angles_at_percent(math.nan)
    with pytest.raises(InvalidParameterError, match="time t must be finite"):
        gait_reference([0.0, math.inf])
    hip, knee, ankle = (getattr(THESIS_GAIT, j) for j in JOINTS)
    with pytest.raises(InvalidParameterError, match="gait cycle duration must be a finite time > 0 s"):
        GaitPattern(hip, knee, ankle, cycle_s=0.0)
    with pytest.raises(InvalidParameterError, match=r"left-leg phase must be a fraction of the cycle in \[0, 1\)"):
        GaitPattern(hip, knee, ankle, left_phase=1.5)
    with pytest.raises(InvalidParameterError, match=r"robot sign of \(hip, knee, ankle\)"):
        GaitPattern(hip, knee, ankle, robot_sign=(1, 0, 1))
    with pytest.raises(InvalidParameterError, match="knee via points must be JointViaPoints"):
        GaitPattern(hip, [(0, 10), (100, 10)], ankle)
