"""The thesis's data, link arcs and the validators (spec §6.2, §6.5, V1-V3)."""

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder.geometry import (
    A0,
    E1,
    PRECISION_POINTS,
    SCALE,
    ShoulderGeometry,
    check_precision_points,
    check_unit_axis,
    link_arcs,
    precision_points_from_definitions,
    thesis_kinematic_solutions,
    thesis_static_solutions,
)


def test_precision_points_equal_their_defining_rotations_v1():
    np.testing.assert_allclose(precision_points_from_definitions(), PRECISION_POINTS, atol=5e-7)
    np.testing.assert_array_equal(E1, PRECISION_POINTS[0])


def test_a0_is_cos_sin_15_degrees_v2():
    np.testing.assert_allclose(A0, [np.cos(np.radians(15)), 0.0, np.sin(np.radians(15))], atol=5e-7)
    assert SCALE == pytest.approx(18.181818, abs=1e-6)


# Spec V3: the static solutions' printed arcs (the third is printed "rho1"; it is rho3) from their b1, d1.
@pytest.mark.parametrize("index", range(4))
def test_link_arcs_of_the_static_solutions_v3(index):
    sol = thesis_static_solutions()[index]
    arcs = link_arcs(A0, sol.b1, sol.d1, E1)
    np.testing.assert_allclose(np.degrees(arcs), np.degrees(sol.rho), atol=5e-5)


def test_link_arcs_of_the_kinematic_solutions_spec_6_6():
    expected = {0: (66.5184, 83.7420, 39.9489), 1: (86.1212, 60.1953, 98.2307), 2: (55.1507, 81.1529, 74.2331)}
    for i, rho in expected.items():
        sol = thesis_kinematic_solutions()[i]
        np.testing.assert_allclose(np.degrees(link_arcs(A0, sol.b1, sol.d1)), rho, atol=1e-4)


def test_geometry_normalises_and_validates():
    g = ShoulderGeometry.thesis_static(4)
    for v in (g.a0, g.b1, g.d1, g.e1):
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(np.degrees(g.arcs), 90.0, atol=2e-5)
    with pytest.raises(InvalidParameterError, match=r"axis b1 must be a unit vector.*\|b1\| = 1\.1.*limit"):
        ShoulderGeometry(b1=[1.1, 0, 0], d1=[0, 1, 0])
    with pytest.raises(InvalidParameterError, match="axes a0 and b1 are parallel"):
        ShoulderGeometry(b1=A0, d1=[0, 1, 0])
    with pytest.raises(InvalidParameterError, match="finite"):
        ShoulderGeometry(b1=[np.nan, 0, 0], d1=[0, 1, 0])
    with pytest.raises(InvalidParameterError, match="1..4"):
        ShoulderGeometry.thesis_static(5)


def test_unit_checks_accept_the_printed_data_and_name_what_is_wrong():
    check_unit_axis("a0", A0)
    check_precision_points(PRECISION_POINTS)
    check_unit_axis("d1", thesis_kinematic_solutions()[1].d1)  # |d1| = 0.999996, printed
    bad = PRECISION_POINTS.copy()
    bad[2] *= 1.01
    with pytest.raises(
        InvalidParameterError, match=r"precision point e_13 .* off the unit sphere: \|e_13\| = 1\.00999\d* \(limit"
    ):
        check_precision_points(bad)
    with pytest.raises(InvalidParameterError, match=r"\(n, 3\)"):
        check_precision_points(PRECISION_POINTS[:1])
    with pytest.raises(InvalidParameterError, match="3 components"):
        check_unit_axis("a0", [1.0, 0.0])
