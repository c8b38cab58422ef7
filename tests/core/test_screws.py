"""Plücker screws, the Klein form, the Lie product and reciprocity (ankle thesis §2.5)."""

import numpy as np
import pytest

from rehabkit.core import screws as sc

RNG = np.random.default_rng(7)


def _unit(v):
    return v / np.linalg.norm(v)


def _random_line():
    return sc.revolute_screw(_unit(RNG.normal(size=3)), RNG.normal(size=3))


def test_revolute_screw_dual_part_is_moment_about_origin():
    s = _unit(np.array([1.0, 2.0, -0.5]))
    p = np.array([0.3, -0.1, 0.7])
    screw = sc.revolute_screw(s, p)
    np.testing.assert_allclose(screw[:3], s)
    np.testing.assert_allclose(screw[3:], np.cross(p, s))  # -s x P = P x s


def test_screw_with_pitch():
    s = np.array([0.0, 0.0, 1.0])
    screw = sc.screw_from_axis(s, [1.0, 0.0, 0.0], pitch=0.2)
    np.testing.assert_allclose(screw, [0, 0, 1, 0, -1, 0.2])


def test_klein_form_is_polarity_quadratic_form_and_symmetric():
    for _ in range(10):
        a, b = RNG.normal(size=6), RNG.normal(size=6)
        assert sc.klein_form(a, b) == pytest.approx(a @ sc.POLARITY @ b)
        assert sc.klein_form(a, b) == pytest.approx(sc.klein_form(b, a))


def test_reciprocity_special_cases_of_the_thesis():
    o = np.zeros(3)
    # (I) two revolutes through the same point, taken as the pole
    assert sc.are_reciprocal(sc.revolute_screw([1, 0, 0], o), sc.revolute_screw(_unit([0, 1, 1]), o))
    # (II) two prismatic joints
    assert sc.are_reciprocal(sc.prismatic_screw([1, 0, 0]), sc.prismatic_screw(_unit([1, 1, 0])))
    # (III) a revolute and a perpendicular prismatic joint
    assert sc.are_reciprocal(sc.revolute_screw([0, 0, 1], [1, 2, 3]), sc.prismatic_screw([1, 0, 0]))
    # and a counter-example: skew revolutes at a distance are not reciprocal
    assert not sc.are_reciprocal(sc.revolute_screw([1, 0, 0], o), sc.revolute_screw([0, 1, 0], [0, 0, 1]))


def test_klein_form_of_two_lines_is_minus_distance_times_sine():
    d, angle = 0.7, 0.4
    a = sc.revolute_screw([1, 0, 0], [0, 0, 0])
    b = sc.revolute_screw([np.cos(angle), np.sin(angle), 0], [0, 0, d])
    assert sc.klein_form(a, b) == pytest.approx(-d * np.sin(angle))


def test_lie_product_antisymmetry_and_jacobi_identity():
    for _ in range(10):
        a, b, c = RNG.normal(size=(3, 6))
        np.testing.assert_allclose(sc.lie_product(a, b), -sc.lie_product(b, a), atol=1e-14)
        jacobi = (
            sc.lie_product(a, sc.lie_product(b, c))
            + sc.lie_product(b, sc.lie_product(c, a))
            + sc.lie_product(c, sc.lie_product(a, b))
        )
        np.testing.assert_allclose(jacobi, 0.0, atol=1e-12)


def test_lie_product_is_the_matrix_commutator_of_twists():
    def hat(t):
        w, v = t[:3], t[3:]
        m = np.zeros((4, 4))
        m[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
        m[:3, 3] = v
        return m

    a, b = RNG.normal(size=(2, 6))
    np.testing.assert_allclose(hat(sc.lie_product(a, b)), hat(a) @ hat(b) - hat(b) @ hat(a), atol=1e-13)


def test_lie_acceleration_screw_is_one_bracket_per_joint_pair():
    screws = np.array([_random_line() for _ in range(5)])
    rates = RNG.normal(size=5)
    expected = np.zeros(6)
    for j in range(5):
        for k in range(j + 1, 5):
            expected += sc.lie_product(rates[j] * screws[j], rates[k] * screws[k])
    np.testing.assert_allclose(sc.lie_acceleration_screw(rates, screws), expected, atol=1e-13)


def test_reordering_for_pinocchio_round_trips():
    t = RNG.normal(size=6)
    np.testing.assert_allclose(sc.vw_from_wv(t), np.r_[t[3:], t[:3]])
    np.testing.assert_allclose(sc.wv_from_vw(sc.vw_from_wv(t)), t)


def test_bad_screws_are_refused():
    with pytest.raises(ValueError, match="unit vector"):
        sc.revolute_screw([1.0, 1.0, 0.0], [0, 0, 0])
    with pytest.raises(ValueError, match="last dimension of 6"):
        sc.check_screw([1, 2, 3])
    with pytest.raises(ValueError, match="non-finite"):
        sc.check_screw([0, 0, np.nan, 0, 0, 0])
