"""Forward displacement by Sylvester elimination: Tables 4.2-4.5 of the ankle thesis."""

import numpy as np
import pytest

from rehabkit.mechanisms.ankle.fk_polynomial import (
    REFINE_TOLERANCE,
    angles_from_platform_points,
    fk_polynomial,
    solve_forward_displacement,
    solve_forward_displacement_batch,
)
from rehabkit.mechanisms.ankle.kinematics import solve_inverse_kinematics

from .conftest import deg

Q_THESIS = np.array([-67.0407, -67.0407]) * 1e-3  # the input of Tables 4.2-4.5, mm -> m

j = 1j
# Table 4.2 (mode 1): X1, X2, Y1, Z1, Z2 in mm
TABLE_4_2 = np.array(
    [
        [-64.2096 + 31.7733 * j, 64.2096 + 31.7733 * j, 77.1027, -50.6431 - 40.2850 * j, -50.6431 + 40.2850 * j],
        [-64.2096 + 31.7733 * j, 64.2096 + 31.7733 * j, 77.1027, -50.6431 - 40.2850 * j, -50.6431 + 40.2850 * j],
        [-50.0000, 50.0000, 68.9978, -52.3384, -52.3384],
        [50.0000, -50.0000, 21.6808, -83.8448, -83.8448],
        [-50.0000, 50.0000, 0.0000, 86.6025, 86.6025],
        [50.0000, -50.0000, -53.6978, 67.9452, 67.9452],
        [86.7791 + 55.9410 * j, -86.7791 + 55.9410 * j, -77.1027, 68.4440 - 70.9269 * j, 68.4440 + 70.9269 * j],
        [86.7791 + 55.9410 * j, -86.7791 + 55.9410 * j, -77.1027, 68.4440 - 70.9269 * j, 68.4440 + 70.9269 * j],
    ]
)
# Table 4.3 (mode 1, real): B1, B2, (psi_x, psi_y, psi_z) deg
TABLE_4_3 = [
    ((-50, 0, 86.6025), (50, 0, 86.6025), (0, 0, 0)),
    ((50, -53.6978, 67.9452), (-50, -53.6978, 67.9452), (141.6802, 180, 0)),
    ((-50, 68.9978, -52.3384), (50, 68.9978, -52.3384), (232.8178, 0, 0)),
    ((50, 21.6808, -83.8448), (-50, 21.6808, -83.8448), (-14.4981, 180, 0)),
]
# Table 4.4 (mode 2)
TABLE_4_4 = np.array(
    [
        [-82.2972, -85.7189, 49.5016, 27.8703, 14.2078],
        [-79.2025, -91.1588, 37.4519, 48.2112, -16.9539],
        [
            101.4898 - 60.1979 * j,
            -101.4899 - 60.1979 * j,
            66.6686 * j,
            -105.4693 - 57.9265 * j,
            -105.4694 + 57.9266 * j,
        ],
        [
            101.4898 + 60.1979 * j,
            -101.4899 + 60.1979 * j,
            -66.6686 * j,
            -105.4693 + 57.9265 * j,
            -105.4694 - 57.9266 * j,
        ],
        [
            -50.0000 - 1.5857e-07 * j,
            50.0000 - 1.5857e-07 * j,
            1.4531e-07 * j,
            86.6025 - 9.1552e-08 * j,
            86.6025 + 9.1552e-08 * j,
        ],
        [
            -50.0000 + 1.5857e-07 * j,
            50.0000 + 1.5857e-07 * j,
            -1.4531e-07 * j,
            86.6025 + 9.1552e-08 * j,
            86.6025 - 9.1552e-08 * j,
        ],
        [91.1588, 79.2025, -37.4519, -16.9539, 48.2112],
        [85.7189, 82.2972, -49.5016, 14.2078, 27.8703],
    ]
)
TABLE_4_5 = [
    ((-82.2972, 49.5016, 27.8703), (-85.7189, -49.5016, 14.2078), (0, -75.9400, -98.0967)),
    ((-79.2025, 37.4519, 48.2112), (-91.1588, -37.4519, -16.9539), (0, -79.6032, -131.4929)),
    ((-50, 0, 86.6025), (50, 0, 86.6025), (0, 0, 0)),
    ((-50, 0, 86.6025), (50, 0, 86.6025), (0, 0, 0)),
    ((91.1588, -37.4519, -16.9539), (79.2025, 37.4519, 48.2112), (0, 79.6032, 131.4929)),
    ((85.7189, -49.5016, 14.2078), (82.2972, 49.5016, 27.8703), (0, 75.9400, 98.0967)),
]

# The tables print 4 decimals (rounding 5e-5 mm) and were computed from q
# rounded to 4 decimals, which moves Z by up to 1e-4 mm (27.8703 vs 27.8704).
TOL_MM = 1.6e-4
# Mode 2 near home: the exact double root splits with the rounded q (D11).
TOL_NEAR_HOME_MM = 0.1


def _match(rows, solutions_mm, tol):
    """Every row matches a computed solution and every solution matches a row."""
    dist = np.abs(rows[:, None, :] - solutions_mm[None, :, :]).max(axis=-1)
    return dist.min(axis=1), dist.min(axis=0)


@pytest.mark.parametrize("variant", ["thesis", "x-first"])
def test_table_4_2_mode_1_all_solutions(table41, variant):
    res = solve_forward_displacement(table41, 1, Q_THESIS, variant=variant)
    sols = res.solutions * 1e3
    assert sols.shape == (8, 5)
    row_err, _ = _match(TABLE_4_2, sols, TOL_MM)
    assert np.all(row_err < TOL_MM), row_err
    # residuals of the five closure equations (m^2), at the refinement tolerance
    assert np.max(res.residuals) < REFINE_TOLERANCE * table41.characteristic_length**2


def test_table_4_2_repeats_solutions_whose_conjugates_are_the_real_second_copies_deviation_d9(table41):
    """Y1 = +-77.1027 are double roots; each carries a solution and its complex conjugate."""
    res = solve_forward_displacement(table41, 1, Q_THESIS)
    sols = res.solutions * 1e3
    for thesis_row in (TABLE_4_2[0], TABLE_4_2[6]):
        conj = np.conj(thesis_row)
        conj[2] = thesis_row[2]
        assert np.min(np.abs(sols - thesis_row).max(axis=1)) < TOL_MM
        assert np.min(np.abs(sols - conj).max(axis=1)) < TOL_MM
    # the eight computed solutions are pairwise distinct
    dist = np.abs(sols[:, None] - sols[None, :]).max(axis=-1) + np.eye(8) * 1e9
    assert dist.min() > 1.0


@pytest.mark.parametrize("variant", ["thesis", "x-first"])
def test_table_4_3_mode_1_real_assembly_modes(table41, variant):
    res = solve_forward_displacement(table41, 1, Q_THESIS, variant=variant)
    assert len(res.assembly_modes) == 4
    for b1, b2, psi in TABLE_4_3:
        ok = False
        for a in res.assembly_modes:
            if np.allclose(a.points * 1e3, [b1, b2], atol=TOL_MM):
                # angles match up to the 360 deg wrap (232.8178 = -127.1822, 180 = -180)
                diff = (np.degrees(a.angles) - np.array(psi) + 180.0) % 360.0 - 180.0
                ok = bool(np.all(np.abs(diff) < 1e-3))
        assert ok, (b1, b2, psi)
    working = res.working_mode()
    # Table 4.3 #1, "the one of interest"; q rounded to 4 decimals moves it by 2e-7 rad
    np.testing.assert_allclose(working.angles, 0.0, atol=1e-6)


@pytest.mark.parametrize("variant", ["thesis", "x-first"])
def test_table_4_4_mode_2_all_solutions(table41, variant):
    res = solve_forward_displacement(table41, 2, Q_THESIS, variant=variant)
    sols = res.solutions * 1e3
    far = np.array([0, 1, 2, 3, 6, 7])
    row_err, _ = _match(TABLE_4_4[far], sols, TOL_MM)
    assert np.all(row_err < TOL_MM), row_err
    near_err, _ = _match(TABLE_4_4[[4, 5]], sols, TOL_NEAR_HOME_MM)
    assert np.all(near_err < TOL_NEAR_HOME_MM)


def test_table_4_5_mode_2_real_assembly_modes(table41):
    res = solve_forward_displacement(table41, 2, Q_THESIS)
    assert len(res.assembly_modes) == 6
    for b1, b2, psi in TABLE_4_5:
        tol = TOL_NEAR_HOME_MM if psi == (0, 0, 0) else TOL_MM
        best = min(res.assembly_modes, key=lambda a: np.abs(a.points * 1e3 - [b1, b2]).max())
        np.testing.assert_allclose(best.points * 1e3, [b1, b2], atol=tol)
        if psi != (0, 0, 0):
            np.testing.assert_allclose(np.degrees(best.angles), psi, atol=1e-3)


def test_mode_2_home_is_a_double_root_that_splits_with_rounded_q_deviation_d11(table41):
    """Thesis: Y1 = 0 +- 1.45e-7 i. Exact home q: a double root at 0. Rounded q: +-0.0568 mm, real."""
    rounded = fk_polynomial(table41, 2, Q_THESIS).roots * 1e3
    near = rounded[np.abs(rounded) < 1.0]
    np.testing.assert_allclose(np.sort(near.real), [-0.0568, 0.0568], atol=1e-4)
    assert np.all(np.abs(near.imag) < 1e-9)
    q_home = solve_inverse_kinematics(table41, 2, np.zeros(3))
    exact = fk_polynomial(table41, 2, q_home).roots * 1e3
    near = exact[np.abs(exact) < 1.0]
    assert near.size == 2 and np.all(np.abs(near) < 1e-5)  # double root: ~sqrt(eps) spread


@pytest.mark.parametrize("variant", ["thesis", "x-first"])
def test_eliminant_has_degree_8_and_the_thesis_roots(table41, variant):
    poly = fk_polynomial(table41, 1, Q_THESIS, variant=variant)
    assert poly.coefficients.shape == (9,)
    assert abs(poly.coefficients[8]) > 1e-6 * np.max(np.abs(poly.coefficients * 0.1 ** np.arange(9)))
    expected = np.array([77.1027, 77.1027, -77.1027, -77.1027, 68.9978, 21.6808, 0.0, -53.6978])
    found = np.sort(poly.roots.real * 1e3)
    np.testing.assert_allclose(found, np.sort(expected), atol=2e-4)


@pytest.mark.parametrize("mode", [1, 2])
@pytest.mark.parametrize("variant", ["thesis", "x-first"])
def test_reduced_eliminant_is_det_m2_up_to_a_constant(prototype, mode, variant):
    """The batch path's eliminant (reduction of (4.22) modulo (4.23)) against det M2 (4.27)."""
    rng = np.random.default_rng(9)
    for q in rng.uniform(-0.08, 0.04, (5, 2)):
        a = fk_polynomial(prototype, mode, q, variant=variant, eliminant="dialytic").coefficients
        b = fk_polynomial(prototype, mode, q, variant=variant, eliminant="reduced").coefficients
        k = np.argmax(np.abs(b))
        ratio = a[k] / b[k]
        np.testing.assert_allclose(a, ratio * b, rtol=1e-9, atol=1e-9 * np.max(np.abs(a)))


def test_printed_p9_p14_term_gives_wrong_roots_deviation_d1(table41):
    """(4.26) prints P9 P14 in M2's row 4; with it the home root Y1 = 0 disappears."""
    wrong = fk_polynomial(table41, 1, Q_THESIS, variant="thesis", printed_typo=True).roots * 1e3
    right = fk_polynomial(table41, 1, Q_THESIS, variant="thesis").roots * 1e3
    assert np.min(np.abs(right)) < 1e-3  # Y1 = 0, the home pose (Table 4.2 #5)
    assert np.min(np.abs(wrong)) > 0.5
    for y in (68.9978, 21.6808, -53.6978):
        assert np.min(np.abs(right - y)) < 2e-4
        assert np.min(np.abs(wrong - y)) > 0.2


def test_thesis_elimination_loses_precision_near_q_zero_deviation_d8(prototype):
    """Substituting Z (4.11)-(4.12) multiplies the eliminant by powers of q1, q2.

    At q2 = 0.657 mm (psi = (19.09, -21.05) deg on the prototype) every
    coefficient of the thesis's polynomial is at rounding level; substituting X
    instead keeps coefficients of order 1e3 or more and finds every solution.
    """
    psi = deg(19.08984724, -21.05143699, 0.0)
    q = solve_inverse_kinematics(prototype, 1, psi)
    assert abs(q[1]) < 1e-3
    thesis = fk_polynomial(prototype, 1, q, variant="thesis").coefficients
    x_first = fk_polynomial(prototype, 1, q, variant="x-first").coefficients
    # compare in scale-free form: largest coefficient of y^k with y = Y1 / l
    ell = prototype.characteristic_length
    scale = ell ** np.arange(9)
    assert np.max(np.abs(thesis * scale)) < 1e-10
    assert np.max(np.abs(x_first * scale)) > 1e3
    # the thesis's roots are noise: straight back-substitution misses by 0.02 m^2
    raw_t = solve_forward_displacement(prototype, 1, q, variant="thesis", refine_steps=0)
    raw_x = solve_forward_displacement(prototype, 1, q, variant="x-first", refine_steps=0)
    assert np.max(raw_t.residuals) > 1e-3
    assert np.max(raw_x.residuals) < 1e-12
    # and even after Newton refinement its solution set misses solutions
    res_x = solve_forward_displacement(prototype, 1, q, variant="x-first")
    res_t = solve_forward_displacement(prototype, 1, q, variant="thesis")
    assert np.max(res_x.residuals) < REFINE_TOLERANCE * prototype.characteristic_length**2
    missing = np.abs(res_x.solutions[:, None] - res_t.solutions[None]).max(axis=-1).min(axis=1)
    assert np.sum(missing > 1e-3) >= 1
    np.testing.assert_allclose(res_x.working_mode().angles, psi, atol=1e-12)


def test_q_exactly_zero_is_solved(prototype):
    q = np.array([0.0, -0.02])
    res = solve_forward_displacement(prototype, 1, q)
    a = res.working_mode()
    np.testing.assert_allclose(solve_inverse_kinematics(prototype, 1, a.angles, True), q, atol=1e-12)


def test_batch_agrees_with_single_solves(prototype):
    rng = np.random.default_rng(5)
    psi = np.zeros((50, 3))
    psi[:, 0] = rng.uniform(deg(-5), deg(40), 50)
    psi[:, 1] = rng.uniform(deg(-20), deg(20), 50)
    q = solve_inverse_kinematics(prototype, 1, psi)
    sols, resid, counts = solve_forward_displacement_batch(prototype, 1, q)
    assert np.all(counts == 8)
    assert np.max(resid) < REFINE_TOLERANCE * prototype.characteristic_length**2
    cold, _, _ = solve_forward_displacement_batch(prototype, 1, q, continuation=False, eliminant="dialytic")
    # same solution sets (continuation + reduced eliminant vs cold start + det M2)
    gap = np.abs(sols[:, :, None, :] - cold[:, None, :, :]).max(axis=-1).min(axis=-1)
    assert np.max(gap) < 1e-11
    for k in (0, 17, 49):
        single = solve_forward_displacement(prototype, 1, q[k])
        np.testing.assert_allclose(sols[k], single.solutions, atol=1e-12)
        np.testing.assert_allclose(single.working_mode(psi[k]).angles, psi[k], atol=1e-11)


def test_angles_from_points_inverts_the_rotation(table41):
    from rehabkit.mechanisms.ankle.kinematics import platform_points

    for mode, psi in ((1, deg(25, -12, 0)), (2, deg(0, 14, -9))):
        pts = platform_points(table41, psi)
        np.testing.assert_allclose(angles_from_platform_points(pts, mode), psi, atol=1e-14)


def test_bad_slider_input_is_refused(prototype):
    from rehabkit.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="finite"):
        solve_forward_displacement(prototype, 1, [np.nan, 0.0])
    with pytest.raises(InvalidParameterError, match="q1, q2"):
        solve_forward_displacement(prototype, 1, [0.0, 0.0, 0.0])
    with pytest.raises(InvalidParameterError, match="variant"):
        solve_forward_displacement(prototype, 1, [0.0, 0.0], variant="magic")
