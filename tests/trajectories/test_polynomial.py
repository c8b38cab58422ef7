"""Cubic, cubic through a via point, quintic and point-to-point profiles (biped thesis §2.6, spec §7.2-7.4)."""

import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.trajectories.polynomial import (
    PointToPoint,
    PolynomialSegment,
    boundary_value_coefficients,
    boundary_value_matrix,
    cubic,
    cubic_coefficients,
    cubic_via,
    cubic_via_coefficients,
    point_to_point,
    polynomial_derivatives,
    quintic,
    quintic_coefficients,
    rest_to_rest_profile,
)

# Boundary values are O(1) and durations O(1) s: the closed forms are exact up
# to a few ulps of the largest term, so 1e-12 absolute is ample.
TOL = 1e-12


def _random_boundaries(rng, n):
    return rng.uniform(-2, 2, size=(n,))


def test_cubic_meets_its_four_boundary_conditions():
    rng = np.random.default_rng(7)
    for _ in range(20):
        q0, qf, v0, vf = _random_boundaries(rng, 4)
        t0 = rng.uniform(-3, 3)
        tf = t0 + rng.uniform(0.2, 5)
        q, qd, qdd = cubic([t0, tf], q0, qf, tf, v0=v0, vf=vf, t0=t0)
        np.testing.assert_allclose(q, [q0, qf], atol=TOL)
        np.testing.assert_allclose(qd, [v0, vf], atol=TOL)
        # accelerations at the ends are 2 a2 and 2 a2 + 6 a3 T (2.102)
        a = cubic_coefficients(q0, qf, tf - t0, v0=v0, vf=vf)
        np.testing.assert_allclose(qdd, [2 * a[2], 2 * a[2] + 6 * a[3] * (tf - t0)], atol=TOL)


def test_cubic_closed_form_agrees_with_the_matrix_form_2_136():
    rng = np.random.default_rng(11)
    for _ in range(20):
        q0, qf, v0, vf = _random_boundaries(rng, 4)
        t0 = rng.uniform(-2, 2)
        tf = t0 + rng.uniform(0.5, 3)
        absolute = boundary_value_coefficients(t0, tf, (q0, v0), (qf, vf))
        t = np.linspace(t0, tf, 7)
        q_matrix, qd_matrix, qdd_matrix = polynomial_derivatives(absolute, t)
        q, qd, qdd = cubic(t, q0, qf, tf, v0=v0, vf=vf, t0=t0)
        np.testing.assert_allclose(q, q_matrix, atol=1e-10)
        np.testing.assert_allclose(qd, qd_matrix, atol=1e-10)
        np.testing.assert_allclose(qdd, qdd_matrix, atol=1e-10)


def test_boundary_value_matrix_is_2_136_and_2_176():
    t0, tf = 0.5, 2.0
    expected_cubic = [
        [1, t0, t0**2, t0**3],
        [0, 1, 2 * t0, 3 * t0**2],
        [1, tf, tf**2, tf**3],
        [0, 1, 2 * tf, 3 * tf**2],
    ]
    np.testing.assert_array_equal(boundary_value_matrix(t0, tf, 2), expected_cubic)
    m = boundary_value_matrix(t0, tf, 3)
    np.testing.assert_array_equal(m[2], [0, 0, 2, 6 * t0, 12 * t0**2, 20 * t0**3])
    np.testing.assert_array_equal(m[4], [0, 1, 2 * tf, 3 * tf**2, 4 * tf**3, 5 * tf**4])


def test_rest_to_rest_cubic_is_2_141_to_2_144():
    a = cubic_coefficients(0.3, 1.1, 2.0)
    np.testing.assert_allclose(a, [0.3, 0.0, 3 * 0.8 / 4.0, -2 * 0.8 / 8.0], atol=TOL)


def test_printed_2_110_misses_the_end_velocity_deviation_g1():
    """(2.110) prints (p'f - p'0); with p'0 != 0 its cubic does not end with velocity p'f."""
    q0, qf, v0, vf, T = 0.0, 1.0, 0.5, -0.25, 2.0
    ours = cubic_coefficients(q0, qf, T, v0=v0, vf=vf)
    printed = ours.copy()
    printed[3] = -2 * (qf - q0) / T**3 + (vf - v0) / T**2

    def end_position(a):  # (2.104)
        return a[0] + a[1] * T + a[2] * T**2 + a[3] * T**3

    def end_velocity(a):  # (2.106)
        return a[1] + 2 * a[2] * T + 3 * a[3] * T**2

    assert end_velocity(ours) == pytest.approx(vf, abs=TOL)
    assert end_position(ours) == pytest.approx(qf, abs=TOL)
    # the printed a3 is smaller by 2 p'0 / T^2: the end velocity misses by 6 p'0, the end position by 2 p'0 T
    assert end_velocity(printed) == pytest.approx(vf - 6 * v0, abs=TOL)
    assert end_position(printed) == pytest.approx(qf - 2 * v0 * T, abs=TOL)
    # (2.150), the thesis's second statement of the same coefficient, is the one implemented
    assert ours[3] == pytest.approx(-2 * (qf - q0) / T**3 + (vf + v0) / T**2, abs=TOL)


def test_quintic_meets_its_six_boundary_conditions():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q0, qf, v0, vf, al0, alf = _random_boundaries(rng, 6)
        t0 = rng.uniform(-3, 3)
        tf = t0 + rng.uniform(0.3, 4)
        q, qd, qdd = quintic([t0, tf], q0, qf, tf, v0=v0, vf=vf, alpha0=al0, alphaf=alf, t0=t0)
        np.testing.assert_allclose(q, [q0, qf], atol=1e-11)
        np.testing.assert_allclose(qd, [v0, vf], atol=1e-11)
        np.testing.assert_allclose(qdd, [al0, alf], atol=1e-11)


def test_quintic_closed_form_agrees_with_the_matrix_form_2_176():
    rng = np.random.default_rng(5)
    for _ in range(20):
        q0, qf, v0, vf, al0, alf = _random_boundaries(rng, 6)
        t0 = rng.uniform(-1, 1)
        tf = t0 + rng.uniform(0.5, 2)
        absolute = boundary_value_coefficients(t0, tf, (q0, v0, al0), (qf, vf, alf))
        t = np.linspace(t0, tf, 9)
        expected = polynomial_derivatives(absolute, t)
        got = quintic(t, q0, qf, tf, v0=v0, vf=vf, alpha0=al0, alphaf=alf, t0=t0)
        for g, e in zip(got, expected):
            np.testing.assert_allclose(g, e, atol=1e-9)


def test_printed_4_8_and_4_9_swap_the_accelerations_deviation_g2():
    """(4.8)-(4.9) print (3 af - ai) and (3 af - 2 ai); with ai != af the quintic misses its end conditions."""
    qi, qf, vi, vf, ai, af, T = 0.0, 1.0, 0.0, 0.0, 2.0, -1.0, 1.5
    ours = quintic_coefficients(qi, qf, T, v0=vi, vf=vf, alpha0=ai, alphaf=af)
    printed = ours.copy()
    printed[3] = (20 * qf - 20 * qi - (8 * vf + 12 * vi) * T - (3 * af - ai) * T**2) / (2 * T**3)
    printed[4] = (30 * qi - 30 * qf + (14 * vf + 16 * vi) * T + (3 * af - 2 * ai) * T**2) / (2 * T**4)
    for a, ok in ((ours, True), (printed, False)):
        q, qd, qdd = polynomial_derivatives(a, T)
        hits = np.allclose([q, qd, qdd], [qf, vf, af], atol=1e-12)
        assert hits is ok
    q, _, _ = polynomial_derivatives(printed, T)
    assert abs(q - qf) > 0.1
    # with zero accelerations (all the thesis's gait blends) both forms coincide
    zero = quintic_coefficients(qi, qf, T)
    printed_zero = zero.copy()
    printed_zero[3] = (20 * qf - 20 * qi) / (2 * T**3)
    printed_zero[4] = (30 * qi - 30 * qf) / (2 * T**4)
    np.testing.assert_allclose(zero, printed_zero, atol=TOL)


def test_rest_to_rest_quintic_is_minimum_jerk_with_spec_peaks():
    dq, T = 0.8, 2.0
    t = np.linspace(0, T, 200001)
    q, qd, qdd = quintic(t, 0.0, dq, T)
    u = t / T
    np.testing.assert_allclose(q, dq * (10 * u**3 - 15 * u**4 + 6 * u**5), atol=TOL)
    assert qd.max() == pytest.approx(1.875 * dq / T, rel=1e-9)
    assert u[np.argmax(qd)] == pytest.approx(0.5, abs=1e-5)
    assert np.abs(qdd).max() == pytest.approx(5.7735027 * dq / T**2, rel=1e-7)
    assert u[np.argmax(qdd)] == pytest.approx(0.5 - math.sqrt(3) / 6, abs=1e-5)
    assert u[np.argmin(qdd)] == pytest.approx(0.5 + math.sqrt(3) / 6, abs=1e-5)


def test_v3_two_cubics_through_a_via_point():
    """Spec V3: q0 = 0, qv = 1, qf = 0, tf = 1 -> a12 = 3, a13 = -2, a21 = 0, a22 = -3, a23 = 2."""
    c1, c2 = cubic_via_coefficients(0.0, 1.0, 0.0, 1.0)
    np.testing.assert_allclose(c1, [0, 0, 3, -2], atol=TOL)
    np.testing.assert_allclose(c2, [1, 0, -3, 2], atol=TOL)
    q, qd, qdd = cubic_via([0.0, 1.0 - 1e-12, 1.0, 2.0], 0.0, 1.0, 0.0, 1.0)
    np.testing.assert_allclose(q, [0, 1, 1, 0], atol=1e-10)
    np.testing.assert_allclose(qd, [0, 0, 0, 0], atol=1e-10)
    np.testing.assert_allclose(qdd[1:3], [-6, -6], atol=1e-9)  # continuous through the via point


def test_via_point_continuity_of_position_velocity_acceleration():
    rng = np.random.default_rng(13)
    for _ in range(20):
        q0, qv, qf = rng.uniform(-2, 2, 3)
        tf1, tf2 = rng.uniform(0.3, 3, 2)
        for durations in ((tf1, tf1), (tf1, tf2)):
            a1, a2 = cubic_via_coefficients(q0, qv, qf, *durations)
            end1 = polynomial_derivatives(a1, durations[0])
            start2 = polynomial_derivatives(a2, 0.0)
            np.testing.assert_allclose(end1, start2, atol=1e-10)
            assert float(end1[0]) == pytest.approx(qv, abs=1e-12)
            np.testing.assert_allclose(polynomial_derivatives(a1, 0.0)[:2], [q0, 0.0], atol=1e-12)
            np.testing.assert_allclose(polynomial_derivatives(a2, durations[1])[:2], [qf, 0.0], atol=1e-10)


def _solve_via_equations(q0, qv, qf, t1, t2, printed_2_160=False):
    """The eight conditions (2.153)-(2.160) as a linear system in (a10..a13, a20..a23)."""
    A = np.zeros((8, 8))
    b = np.zeros(8)
    A[0, 0] = 1
    b[0] = q0  # (2.153)
    A[1, :4] = [1, t1, t1**2, t1**3]
    b[1] = qv  # (2.154)
    A[2, 4] = 1
    b[2] = qv  # (2.155)
    A[3, 4:] = [1, t2, t2**2, t2**3]
    b[3] = qf  # (2.156)
    A[4, 1] = 1  # (2.157)
    A[5, 4:] = [0, 1, 2 * t2, 3 * t2**2]  # (2.158)
    A[6, :4] = [0, 1, 2 * t1, 3 * t1**2]
    A[6, 5] = -1  # (2.159)
    A[7, :4] = [0, 0, 2, 6 * t1]
    A[7, 6] = -1 if printed_2_160 else -2  # (2.160): printed "= a22", physically "= 2 a22"
    x = np.linalg.solve(A, b)
    return x[:4], x[4:]


def test_closed_forms_solve_the_eight_via_equations():
    rng = np.random.default_rng(17)
    for _ in range(20):
        q0, qv, qf = rng.uniform(-2, 2, 3)
        tf1, tf2 = rng.uniform(0.3, 3, 2)
        for durations in ((tf1, tf1), (tf1, tf2)):
            got = cubic_via_coefficients(q0, qv, qf, *durations)
            want = _solve_via_equations(q0, qv, qf, *durations)
            for g, w in zip(got, want):
                np.testing.assert_allclose(g, w, atol=1e-9)


def test_printed_2_160_is_not_what_2_161_to_2_168_solve_deviation_g3():
    """The printed solution satisfies 2 a12 + 6 a13 tf = 2 a22, not the printed '= a22'."""
    q0, qv, qf, tf = 0.0, 1.0, 0.0, 1.0
    (a10, a11, a12, a13), (a20, a21, a22, a23) = cubic_via_coefficients(q0, qv, qf, tf)
    assert 2 * a12 + 6 * a13 * tf == pytest.approx(2 * a22, abs=TOL)  # -6 = -6
    assert 2 * a12 + 6 * a13 * tf != pytest.approx(a22, abs=1.0)  # -6 vs -3
    # solving the system as printed gives another, acceleration-discontinuous pair of cubics
    printed1, printed2 = _solve_via_equations(q0, qv, qf, tf, tf, printed_2_160=True)
    assert printed1[2] == pytest.approx(2.5, abs=1e-12)  # not the printed a12 = 3
    acc_jump = (2 * printed1[2] + 6 * printed1[3] * tf) - 2 * printed2[2]
    assert abs(acc_jump) > 1.0


def test_boundary_values_broadcast_over_joints():
    q0 = np.array([0.0, 0.5, -1.0])
    qf = np.array([1.0, -0.5, 2.0])
    t = np.linspace(0, 2, 5)
    q, qd, qdd = quintic(t, q0, qf, 2.0, v0=0.1)
    assert q.shape == qd.shape == qdd.shape == (5, 3)
    for j in range(3):
        qj, qdj, qddj = quintic(t, q0[j], qf[j], 2.0, v0=0.1)
        np.testing.assert_allclose(q[:, j], qj, atol=TOL)
        np.testing.assert_allclose(qd[:, j], qdj, atol=TOL)
        np.testing.assert_allclose(qdd[:, j], qddj, atol=TOL)
    assert cubic(0.5, q0, qf, 1.0)[0].shape == (3,)
    assert cubic_via(np.zeros((2, 2)), q0, qf, q0, 1.0)[0].shape == (2, 2, 3)


def test_polynomial_derivatives_agree_with_numpy_polynomial():
    rng = np.random.default_rng(19)
    c = rng.normal(size=6)
    x = np.linspace(-1.5, 1.5, 31)
    p = np.polynomial.Polynomial(c)
    q, qd, qdd = polynomial_derivatives(c, x)
    np.testing.assert_allclose(q, p(x), atol=1e-12)
    np.testing.assert_allclose(qd, p.deriv()(x), atol=1e-12)
    np.testing.assert_allclose(qdd, p.deriv(2)(x), atol=1e-12)
    # a constant and a straight line have zero higher derivatives
    np.testing.assert_array_equal(polynomial_derivatives([2.0], x)[1], 0.0)
    np.testing.assert_array_equal(polynomial_derivatives([2.0, 3.0], x)[2], 0.0)


@pytest.mark.parametrize("kind", ["cubic", "quintic"])
def test_point_to_point_rests_at_every_set_point(kind):
    prof = PointToPoint.from_durations([0.0, 1.0, -0.5, -0.5, 2.0], [1.0, 2.0, 0.5, 1.5], kind=kind, t_start=1.0)
    np.testing.assert_allclose(prof.times, [1.0, 2.0, 4.0, 4.5, 6.0])
    q, qd, qdd = prof.evaluate(prof.times)
    np.testing.assert_allclose(q, [0.0, 1.0, -0.5, -0.5, 2.0], atol=TOL)
    np.testing.assert_allclose(qd, 0.0, atol=TOL)
    if kind == "quintic":
        np.testing.assert_allclose(qdd, 0.0, atol=TOL)
    else:  # the rest-to-rest cubic starts each segment with acceleration 6 dq / T^2 (2.143)
        assert qdd[0] == pytest.approx(6 * 1.0 / 1.0**2)
    # at rest before the start and after the end
    q, qd, qdd = prof.evaluate([0.0, 0.99, 6.01, 100.0])
    np.testing.assert_allclose(q, [0.0, 0.0, 2.0, 2.0])
    np.testing.assert_array_equal(qd, 0.0)
    np.testing.assert_array_equal(qdd, 0.0)


@pytest.mark.parametrize("kind", ["cubic", "quintic"])
def test_point_to_point_matches_the_single_segment_polynomial(kind):
    t = np.linspace(0.5, 3.0, 26)
    got = point_to_point(t, 0.2, -0.7, 2.5, kind=kind, t_start=0.5)
    want = (cubic if kind == "cubic" else quintic)(t, 0.2, -0.7, 3.0, t0=0.5)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, atol=1e-12)


def test_point_to_point_derivatives_match_finite_differences():
    prof = PointToPoint([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]], [0.0, 1.0, 3.0])
    t = np.linspace(0.05, 2.95, 30)
    t = t[np.abs(t - 1.0) > 0.01]
    h = 1e-5
    q, qd, qdd = prof.evaluate(t)
    np.testing.assert_allclose(qd, (prof.evaluate(t + h)[0] - prof.evaluate(t - h)[0]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(qdd, (prof.evaluate(t + h)[1] - prof.evaluate(t - h)[1]) / (2 * h), atol=1e-6)
    assert q.shape == (len(t), 2)


def test_rest_to_rest_profiles_end_at_rest():
    s, ds, dds = rest_to_rest_profile(np.array([0.0, 1.0]), "quintic")
    np.testing.assert_array_equal(s, [0.0, 1.0])
    np.testing.assert_array_equal(ds, [0.0, 0.0])
    np.testing.assert_array_equal(dds, [0.0, 0.0])
    s, ds, dds = rest_to_rest_profile(np.array([0.0, 0.5, 1.0]), "cubic")
    np.testing.assert_array_equal(s, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(ds, [0.0, 1.5, 0.0])
    np.testing.assert_array_equal(dds, [6.0, 0.0, -6.0])


def test_segment_refuses_times_outside_unless_extrapolating():
    seg = PolynomialSegment(quintic_coefficients(0.0, 1.0, 2.0), 1.0, 3.0)
    with pytest.raises(InvalidParameterError, match=r"time t = 3.5 s is outside .*\[1.0, 3.0\] s"):
        seg.evaluate([2.0, 3.5])
    with pytest.raises(InvalidParameterError, match=r"time t = 0.0 s is outside"):
        quintic(0.0, 0.0, 1.0, 3.0, t0=1.0)
    with pytest.raises(InvalidParameterError, match=r"time t = 2.5 s is outside"):
        cubic_via(2.5, 0.0, 1.0, 0.0, 1.0)
    q, _, _ = seg.evaluate(3.5, extrapolate=True)
    assert float(q) != pytest.approx(1.0, abs=1e-3)
    # rounding-level excursions are accepted
    assert float(seg.evaluate(3.0 + 1e-13)[0]) == pytest.approx(1.0)


def test_bad_parameters_name_the_quantity():
    with pytest.raises(InvalidParameterError, match="cubic duration tf - t0 must be a finite duration > 0 s"):
        cubic(0.0, 0.0, 1.0, 0.0)
    with pytest.raises(InvalidParameterError, match="quintic duration"):
        quintic(0.0, 0.0, 1.0, -1.0)
    with pytest.raises(InvalidParameterError, match="second segment duration tf2"):
        cubic_via_coefficients(0.0, 1.0, 0.0, 1.0, 0.0)
    with pytest.raises(InvalidParameterError, match="first segment duration tf1"):
        cubic_via_coefficients(0.0, 1.0, 0.0, math.nan)
    with pytest.raises(InvalidParameterError, match="qf must be finite"):
        cubic_coefficients(0.0, math.inf, 1.0)
    with pytest.raises(InvalidParameterError, match="alphaf must be finite"):
        quintic_coefficients(0.0, 1.0, 1.0, alphaf=math.nan)
    with pytest.raises(InvalidParameterError, match="time t must be finite"):
        cubic(math.nan, 0.0, 1.0, 1.0)
    with pytest.raises(InvalidParameterError, match=r"set-point times must increase strictly: times\[2\] = 1.0 s"):
        PointToPoint([0.0, 1.0, 2.0], [0.0, 1.0, 1.0])
    with pytest.raises(InvalidParameterError, match="at least two set-points"):
        PointToPoint([0.0], [0.0])
    with pytest.raises(InvalidParameterError, match="one time per set-point"):
        PointToPoint([0.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(InvalidParameterError, match="trajectory kind must be one of"):
        PointToPoint([0.0, 1.0], [0.0, 1.0], kind="trapezoidal")
    with pytest.raises(InvalidParameterError, match="durations must be a sequence of times > 0 s"):
        PointToPoint.from_durations([0.0, 1.0, 2.0], [1.0, 0.0])
    with pytest.raises(InvalidParameterError, match="point-to-point duration"):
        point_to_point(0.0, 0.0, 1.0, 0.0)
    with pytest.raises(InvalidParameterError, match="must be after t0"):
        PolynomialSegment([0.0, 1.0], 1.0, 1.0)
    with pytest.raises(InvalidParameterError, match="tf = 1.0 s must differ from t0 = 1.0 s"):
        boundary_value_matrix(1.0, 1.0, 2)
    with pytest.raises(InvalidParameterError, match="as many start as end conditions"):
        boundary_value_coefficients(0.0, 1.0, (0.0, 0.0), (1.0,))
