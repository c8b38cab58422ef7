"""The degree-10 rest-to-rest profile (4.92)-(4.94): spec V20 and finite differences."""

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.trajectories.bezier import PiecewiseProfile, RestToRest, bezier_profile


def test_v20_values():
    phi, dphi, _ = bezier_profile(0.5)
    assert phi == pytest.approx(0.623046875, abs=1e-12)
    assert dphi == pytest.approx(2.4609375, abs=1e-12)
    rho = np.linspace(0, 1, 200001)
    _, d1, d2 = bezier_profile(rho)
    assert d1.max() == pytest.approx(2.60182419, abs=1e-8)
    assert rho[np.argmax(d1)] == pytest.approx(4 / 9, abs=1e-5)
    assert d2.max() == pytest.approx(11.05809, abs=1e-5)
    assert d2.min() == pytest.approx(-9.89321, abs=1e-5)


def test_rest_to_rest_boundary_conditions_and_simplified_derivatives():
    phi, dphi, ddphi = bezier_profile(np.array([0.0, 1.0]))
    np.testing.assert_allclose(phi, [0.0, 1.0], atol=1e-14)
    np.testing.assert_allclose(dphi, 0.0, atol=1e-14)
    np.testing.assert_allclose(ddphi, 0.0, atol=1e-14)
    # the printed forms of (4.93)-(4.94), with (rho - 1), agree with the simplified ones
    rho = np.linspace(0.01, 0.99, 50)
    _, d1, d2 = bezier_profile(rho)
    np.testing.assert_allclose(-1260 * rho**4 * (rho - 1) ** 5, d1, rtol=1e-12)
    np.testing.assert_allclose(1260 * rho**3 * (9 * rho - 4) * (rho - 1) ** 4, -d2, rtol=1e-12)


def test_segment_derivatives_match_finite_differences():
    seg = RestToRest(start=0.0, end=np.radians(46), t0=0.0, tf=1.0)
    t = np.linspace(0.05, 0.95, 19)
    h = 1e-4  # phi sums terms of order 1e3: rounding / h and truncation h^2 both stay below 1e-6
    p, v, a = seg.evaluate(t)
    np.testing.assert_allclose(v, (seg.evaluate(t + h)[0] - seg.evaluate(t - h)[0]) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(a, (seg.evaluate(t + h)[1] - seg.evaluate(t - h)[1]) / (2 * h), rtol=1e-5, atol=1e-5)
    assert seg.peak_rate() == pytest.approx(np.radians(46) * 2.60182419, rel=1e-8)


def test_co_simulation_profile_of_spec_10_5():
    """psi_x: 0 -> 46 deg on [0, 1] s, then 46 -> -30 deg on [1, 2] s; max |psi_x'| = 197.74 deg/s."""
    prof = PiecewiseProfile.through(list(np.radians([0.0, 46.0, -30.0])), [0.0, 1.0, 2.0])
    t = np.linspace(0, 2, 20001)
    p, v, _ = prof.evaluate(t)
    assert np.degrees(p[t == 0.5][0]) == pytest.approx(46 * 0.623046875)
    assert np.degrees(np.max(np.abs(v))) == pytest.approx(197.74, abs=0.01)
    assert np.degrees(prof.evaluate(3.0)[0]) == pytest.approx(-30.0)


def test_bad_segments_are_refused():
    with pytest.raises(InvalidParameterError, match="must be after"):
        RestToRest(0.0, 1.0, 2.0, 1.0)
    with pytest.raises(InvalidParameterError, match="finite"):
        RestToRest(0.0, np.nan, 0.0, 1.0)
    with pytest.raises(InvalidParameterError, match="overlap"):
        PiecewiseProfile((RestToRest(0, 1, 0, 2), RestToRest(1, 0, 1, 3)))
    with pytest.raises(InvalidParameterError, match="previous one ended"):
        PiecewiseProfile((RestToRest(0, 1, 0, 1), RestToRest(0.5, 0, 1, 2)))
