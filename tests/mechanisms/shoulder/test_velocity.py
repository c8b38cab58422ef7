"""Velocity analysis and influence coefficients k1..k6, thesis §2.3 (the worked examples of docs/shoulder.md)."""

import numpy as np
import pytest

from rehabkit.errors import SingularConfigurationError
from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
from rehabkit.mechanisms.shoulder.kinematics import (
    arm_angles_from_direction,
    arm_direction,
    chain_positions,
    solve_inverse_kinematics,
)
from rehabkit.mechanisms.shoulder.velocity import (
    arm_angle_rates,
    arm_angular_velocity,
    influence_coefficients,
    influence_coefficients_from_vectors,
    velocity_vectors,
)

SOL4 = ShoulderGeometry.thesis_static(4)
SOL1 = ShoulderGeometry.thesis_static(1)

# Spec V8: (geometry, (psi, alpha)) -> Det[J2], (k1, k2, k3), (k4, k5, k6)
K_CASES = [
    (SOL4, (0.3, -0.5), -0.081874, (2.097734, 0.404094, -0.378662), (-0.285451, -0.031234, -0.985473)),
    (SOL4, (-1.535890, -1.605703), -0.033710, (0.258819, 0.341957, -0.169832), (0.965338, -0.058932, -0.985473)),
    (SOL1, (0.3, -0.5), -0.081874, (2.097734, 0.414687, -1.490069), (-0.285451, 0.585132, -0.125242)),
    (SOL1, (-1.535890, -1.605703), -0.033710, (0.258819, -0.888064, -0.668306), (0.965338, 0.403316, -0.125242)),
]


def _arm_angles(g, q):
    return arm_angles_from_direction(arm_direction(g, *q), g.e1)


@pytest.mark.parametrize("geometry, arm, det, k123, k456", K_CASES)
def test_influence_coefficients_worked_examples_v8(geometry, arm, det, k123, k456):
    q = solve_inverse_kinematics(geometry, *arm)
    ic = influence_coefficients(geometry, *q, psi=arm[0])
    assert ic.det_j2 == pytest.approx(det, abs=1e-5)
    np.testing.assert_allclose(ic.k[:3], k123, atol=1e-5)
    np.testing.assert_allclose(ic.k[3:], k456, atol=1e-5)
    # row 3 of J2^-1 J1 is the tautology phi' = phi'
    np.testing.assert_allclose(ic.c[2] / ic.det_j2, [1.0, 0.0, 0.0], atol=1e-12)
    # Det[J2] = -(e . R_z(psi) i)(e . A)   (docs/shoulder.md)
    e = arm_direction(geometry, *q)
    zi = np.array([np.cos(arm[0]), np.sin(arm[0]), 0.0])
    assert ic.det_j2 == pytest.approx(-(e @ zi) * (e @ geometry.a0), abs=1e-12)


@pytest.mark.parametrize("geometry, arm", [(c[0], c[1]) for c in K_CASES])
def test_influence_coefficients_match_finite_differences_of_psi_and_alpha(geometry, arm):
    q = solve_inverse_kinematics(geometry, *arm)
    k = influence_coefficients(geometry, *q, psi=arm[0]).matrix
    h = 1e-6
    fd = np.empty((2, 3))
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = h
        fd[:, i] = (_arm_angles(geometry, q + dq) - _arm_angles(geometry, q - dq)) / (2 * h)
    np.testing.assert_allclose(k, fd, atol=1e-6)


def test_literal_matrices_equal_the_cross_product_form():
    g = SOL1
    q = np.array([0.4, -0.7, 1.1])
    psi = float(_arm_angles(g, q)[0])
    v = velocity_vectors(g, *q, psi)
    pos = chain_positions(g, *q)
    e = pos.e
    np.testing.assert_allclose(v.u1, np.cross(g.a0, e), atol=1e-14)  # (2.3.27) = a0 x e
    np.testing.assert_allclose(v.u2, np.cross(pos.b, e), atol=1e-14)  # (2.3.28) = b_j x e
    np.testing.assert_allclose(v.u3, np.cross(pos.d, e), atol=1e-14)  # (2.3.29) = d_j x e
    np.testing.assert_allclose(v.u4, np.cross([0, 0, 1], e), atol=1e-14)
    for u in (v.u1, v.u2, v.u3, v.u4, v.u5):
        assert u @ e == pytest.approx(0.0, abs=1e-14)  # tangent to the sphere at e
    a = influence_coefficients(g, *q, psi=psi).k
    b = influence_coefficients_from_vectors(g.a0, pos.b, pos.d, e, psi).k
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_coefficients_do_not_depend_on_a_or_on_the_sign_in_b():
    g = SOL4
    q = np.array([0.2, 0.9, -0.4])
    pos = chain_positions(g, *q)
    psi = float(_arm_angles(g, q)[0])
    ref = influence_coefficients(g, *q, psi=psi, b_sign=1.0).k  # B = U1 + A (2.3.33)
    np.testing.assert_allclose(influence_coefficients(g, *q, psi=psi, b_sign=-1.0).k, ref, atol=1e-12)  # (4.3.66)
    np.testing.assert_allclose(influence_coefficients_from_vectors(g.a0, pos.b, pos.d, pos.e, psi, a=pos.e).k, ref,
                               atol=1e-12)  # fmt: skip


def test_arm_angle_rates_and_angular_velocity():
    g = SOL1
    q = np.array([0.3, -0.2, 0.5])
    qd = np.array([0.7, -1.3, 0.4])
    h = 1e-6
    fd = (_arm_angles(g, q + h * qd) - _arm_angles(g, q - h * qd)) / (2 * h)
    np.testing.assert_allclose(arm_angle_rates(g, q, qd), fd, atol=1e-7)
    w = arm_angular_velocity(g, q, qd)
    e_dot = (arm_direction(g, *(q + h * qd)) - arm_direction(g, *(q - h * qd))) / (2 * h)
    np.testing.assert_allclose(np.cross(w, arm_direction(g, *q)), e_dot, atol=1e-8)


def test_the_pole_of_the_arm_angles_is_a_singularity():
    g = SOL4
    # alpha = -2 deg points the thesis's e1 (182 deg from k) straight down: psi is undefined there
    psi, alpha = arm_angles_from_direction([0.0, 0.0, -1.0], g.e1)
    assert np.degrees(alpha) == pytest.approx(-2.0, abs=1e-4)
    q = solve_inverse_kinematics(g, psi, alpha)
    with pytest.raises(SingularConfigurationError, match=r"Det\[J2\].*limit"):
        influence_coefficients(g, *q, psi=psi)


def test_printed_cofactor_gives_wrong_coefficients_deviation_s8():
    """(2.3.51)-(2.3.57) print the (2,1) cofactor as U5z Ax - U5x Ay; it is U5z Ax - U5x Az."""
    g = SOL1
    q = solve_inverse_kinematics(g, 0.3, -0.5)
    v = velocity_vectors(g, *q, 0.3)
    u4, u5, a = v.u4, v.u5, v.a
    j1 = np.column_stack([v.b, v.u2, v.u3])
    det = np.linalg.det(np.column_stack([u4, u5, a]))
    cof = np.array(
        [
            [u5[1] * a[2] - u5[2] * a[1], u4[2] * a[1] - u4[1] * a[2], u4[1] * u5[2] - u4[2] * u5[1]],
            [u5[2] * a[0] - u5[0] * a[1], u4[0] * a[2] - u4[2] * a[0], u4[2] * u5[0] - u4[0] * u5[2]],  # as printed
            [u5[0] * a[1] - u5[1] * a[0], u4[1] * a[0] - u4[0] * a[1], u4[0] * u5[1] - u4[1] * u5[0]],
        ]
    )
    printed = (cof.T @ j1) / det
    correct = influence_coefficients(g, *q, psi=0.3)
    np.testing.assert_allclose(
        correct.c / correct.det_j2, np.linalg.solve(np.column_stack([u4, u5, a]), j1), atol=1e-12
    )
    assert np.max(np.abs(printed[0] - correct.k[:3])) > 0.1  # the printed cofactor spoils psi' (row 1)
