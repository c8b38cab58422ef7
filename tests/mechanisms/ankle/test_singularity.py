"""Singularity study of thesis §4.5, re-computed (spec §6.3), and the mode-2 home singularity."""

import numpy as np
import pytest

from rehabkit.mechanisms.ankle.kinematics import solve_inverse_kinematics
from rehabkit.mechanisms.ankle.singularity import (
    det_a_zero_curve,
    jacobian_determinants,
    singularity_map,
    uncontrolled_motion,
)

from .conftest import deg


@pytest.fixture(scope="module")
def maps(prototype):
    return {m: singularity_map(prototype, m, 153) for m in (1, 2)}


def test_v15_mode_1_has_no_type_2_singularity(maps):
    s = maps[1].summary()
    assert s["reachable_fraction"] == pytest.approx(0.934, abs=1e-3)
    assert s["min_abs_det_A_mm3"] == pytest.approx(1.14589e6, rel=1e-5)
    assert s["min_abs_det_A_at_deg"] == pytest.approx([-29.8, 0.0], abs=1e-9)
    assert s["max_abs_det_A_mm3"] == pytest.approx(1.86426e6, rel=1e-5)
    assert s["max_abs_det_A_at_deg"] == pytest.approx([-9.41, -36.0], abs=0.01)
    assert s["min_abs_det_B"] == pytest.approx(0.00769, abs=1e-5)
    assert abs(s["min_abs_det_B_at_deg"][0] + 21.84) < 0.01 and abs(abs(s["min_abs_det_B_at_deg"][1]) - 26.05) < 0.01
    assert s["max_abs_det_B"] == pytest.approx(0.925, abs=1e-3)
    assert s["type2_points"] == 0 and s["det_A_sign_changes"] == 0
    assert s["type1_points"] > 0  # near the unreachable corner: type 1 at the workspace boundary


def test_v15_v17_home_values(prototype, table41):
    for g, det_a, det_b in ((prototype, 1.48783e6, 0.687583), (table41, 785440.46, 0.548265)):
        da, db, ok = jacobian_determinants(g, 1, np.zeros(3))
        assert ok and da * 1e9 == pytest.approx(det_a, rel=1e-5) and db == pytest.approx(det_b, rel=1e-5)
        da2, _, _ = jacobian_determinants(g, 2, np.zeros(3))
        assert abs(da2 * 1e9) < 1e-6


@pytest.mark.parametrize(
    "psi, det_a, det_b",
    [
        ((45.8, 0), 1.81117e6, 0.919246),
        ((45.8, 36), 1.80889e6, 0.752378),
        ((45.8, -36), 1.80889e6, 0.752378),
        ((0, 36), 1.78852e6, 0.317041),
        ((-29.8, 0), 1.14589e6, 0.151231),
    ],
)
def test_mode_1_point_values(prototype, psi, det_a, det_b):
    da, db, _ = jacobian_determinants(prototype, 1, deg(*psi, 0))
    assert da * 1e9 == pytest.approx(det_a, rel=1e-5)
    assert db == pytest.approx(det_b, rel=1e-5)


def test_v16_mode_2_singular_curve(maps, prototype):
    s = maps[2].summary()
    assert s["min_abs_det_A_mm3"] == 0.0 and s["min_abs_det_A_at_deg"] == pytest.approx([0, 0], abs=1e-9)
    assert s["max_abs_det_A_mm3"] == pytest.approx(3.97265e5, rel=1e-5)
    assert abs(abs(s["max_abs_det_A_at_deg"][0]) - 35.53) < 0.01 and abs(s["max_abs_det_A_at_deg"][1]) == 22.0
    assert s["min_abs_det_B"] == pytest.approx(0.0277, abs=1e-4)
    assert s["reachable_fraction"] == pytest.approx(0.9997, abs=1e-4)
    assert s["type2_points"] > 0 and s["det_A_sign_changes"] > 100
    # every det A sign change lies within |psi_z| <= 0.64 deg
    crossings = np.degrees(maps[2].det_a_crossings)
    assert np.max(np.abs(crossings[:, 1])) < 0.64


def test_v16_zero_curve_table(prototype):
    psi_y = [-36, -30, -20, -10, -5, -1, 0, 1, 5, 10, 20, 28, 30, 36]
    expected = [
        0.6332,
        -0.2053,
        -0.6308,
        -0.4464,
        -0.2388,
        -0.0488,
        0,
        0.0488,
        0.2388,
        0.4464,
        0.6308,
        0.364,
        0.2053,
        -0.6332,
    ]
    got = np.degrees(det_a_zero_curve(prototype, np.radians(psi_y)))
    np.testing.assert_allclose(got, expected, atol=6e-4)


def test_mode_2_point_values(prototype):
    for psi, value in (((10, 0), 5408), ((20, 0), 8194), ((36, 0), -10470), ((0, 5), -5.909e4), ((0, 22), -2.489e5)):
        da, _, _ = jacobian_determinants(prototype, 2, deg(0, *psi))
        assert da * 1e9 == pytest.approx(value, rel=1e-3)


def test_mode_2_home_motion_with_locked_actuators(table41, prototype):
    """At the mode-2 home psi_y' : psi_z' = a c : K, K = (b - a) h + (h - q) a (spec §6.3)."""
    for g in (table41, prototype):
        direction, stiffness = uncontrolled_motion(g, 2, np.zeros(3))
        assert stiffness < 1e-12
        a = g.e12 / 2
        h = g.home_points[0, 2]
        q = solve_inverse_kinematics(g, 2, np.zeros(3))[0]
        k = (g.b - a) * h + (h - q) * a
        assert direction[0] / direction[1] == pytest.approx(a * g.c / k, rel=1e-9)
    direction, _ = uncontrolled_motion(table41, 2, np.zeros(3))
    assert direction[0] / direction[1] == pytest.approx(6750 / 10713, rel=1e-4)
    # mode 1 is not singular at home
    assert uncontrolled_motion(prototype, 1, np.zeros(3))[1] > 0.05


def test_classification_tolerances_are_validated(prototype):
    from rehabkit.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="type2_tolerance"):
        singularity_map(prototype, 1, 5, type2_tolerance=0.0)
    with pytest.raises(InvalidParameterError, match="grid"):
        singularity_map(prototype, 1, 1)
