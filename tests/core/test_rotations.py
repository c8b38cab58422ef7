"""Rotations, their derivatives and the angle-rate maps of ankle thesis §4.4."""

import numpy as np
import pytest

from rehabkit.core import rotations as rot

RNG = np.random.default_rng(20261213)
H = 1e-6  # central-difference step (rad or s); truncation error ~ H^2 = 1e-12


def _cases(n=20):
    return RNG.uniform(-1.2, 1.2, (n, 3)), RNG.uniform(-2, 2, (n, 3)), RNG.uniform(-5, 5, (n, 3))


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_elementary_rotations_are_proper_and_derivatives_match_finite_differences(axis):
    r = getattr(rot, f"rot_{axis}")
    rd = getattr(rot, f"rot_{axis}_dot")
    rdd = getattr(rot, f"rot_{axis}_ddot")
    for t, td, tdd in zip(*[RNG.uniform(-3, 3, 10) for _ in range(3)]):
        m = r(t)
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(m) == pytest.approx(1.0)
        # theta(s) = t + td s + tdd s^2 / 2 around s = 0
        f = lambda s: r(t + td * s + 0.5 * tdd * s * s)  # noqa: E731
        np.testing.assert_allclose(rd(t, td), (f(H) - f(-H)) / (2 * H), atol=1e-8)
        np.testing.assert_allclose(rdd(t, td, tdd), (f(1e-4) - 2 * f(0) + f(-1e-4)) / 1e-8, atol=1e-5)


def test_rot_x_matches_eq_4_52():
    t = 0.3
    c, s = np.cos(t), np.sin(t)
    np.testing.assert_allclose(rot.rot_x(t), [[1, 0, 0], [0, c, -s], [0, s, c]])
    np.testing.assert_allclose(rot.rot_y(t), [[c, 0, s], [0, 1, 0], [-s, 0, c]])
    np.testing.assert_allclose(rot.rot_z(t), [[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_printed_second_derivative_entries_are_wrong_deviation_d3():
    """(4.64) prints psi' where psi'' belongs in R''_x(3,2), R''_y(1,3), R''_z(2,1)."""
    t, td, tdd = 0.4, 1.3, -2.0
    c, s = np.cos(t), np.sin(t)
    printed_entry = td * c - td**2 * s  # the thesis's "psi' cos - psi'^2 sin"
    correct_entry = tdd * c - td**2 * s
    for fn, idx in ((rot.rot_x_ddot, (2, 1)), (rot.rot_y_ddot, (0, 2)), (rot.rot_z_ddot, (1, 0))):
        value = fn(t, td, tdd)[idx]
        assert value == pytest.approx(correct_entry, rel=1e-12)
        assert abs(value - printed_entry) > 0.5


@pytest.mark.parametrize("order", ["yzx", "yxz", "xyz", "zyx"])
def test_composite_rotation_derivatives_match_finite_differences(order):
    angles, rates, accels = _cases()
    for a, ad, add in zip(angles, rates, accels):
        f = lambda s: rot.rotation_from_angles(a + ad * s + 0.5 * add * s * s, order)  # noqa: E731
        np.testing.assert_allclose(rot.rotation_dot_from_angles(a, ad, order), (f(H) - f(-H)) / (2 * H), atol=1e-8)
        np.testing.assert_allclose(
            rot.rotation_ddot_from_angles(a, ad, add, order), (f(1e-4) - 2 * f(0) + f(-1e-4)) / 1e-8, atol=1e-5
        )


def test_rotation_yzx_is_eq_4_51():
    a = np.array([0.2, -0.5, 0.7])
    np.testing.assert_allclose(
        rot.rotation_from_angles(a, "yzx"), rot.rot_y(a[1]) @ rot.rot_z(a[2]) @ rot.rot_x(a[0]), atol=1e-15
    )


def _printed_t_omega(a):
    """T^omega as printed in (4.66)."""
    px, py, _ = a
    return np.array(
        [[np.cos(py), 0, np.cos(px) * np.sin(py)], [0, 1, -np.sin(px)], [-np.sin(py), 0, np.cos(px) * np.cos(py)]]
    )


def _printed_t_omega_dot(a, ad):
    px, py, _ = a
    dx, dy, _ = ad
    return np.array(
        [
            [-dy * np.sin(py), 0, dy * np.cos(px) * np.cos(py) - dx * np.sin(px) * np.sin(py)],
            [0, 0, -dx * np.cos(px)],
            [-dy * np.cos(py), 0, -dx * np.cos(py) * np.sin(px) - dy * np.cos(px) * np.sin(py)],
        ]
    )


def _printed_t_psi(a):
    px, py, _ = a
    sec = 1 / np.cos(px)
    return np.array(
        [
            [np.cos(py), 0, -np.sin(py)],
            [np.tan(px) * np.sin(py), 1, np.tan(px) * np.cos(py)],
            [np.sin(py) * sec, 0, np.cos(py) * sec],
        ]
    )


def _reconstructed_alpha_t_psi(a, ad):
    """^alpha T^psi as reconstructed in spec §5.1 from the OCR-split matrix."""
    px, py, _ = a
    dx, dy, _ = ad
    s2 = 1 / np.cos(px) ** 2
    return np.array(
        [
            [-dy * np.sin(py), 0, -dy * np.cos(py)],
            [
                (dx * np.sin(py) + dy * np.cos(px) * np.cos(py) * np.sin(px)) * s2,
                0,
                (dx * np.cos(py) - dy * np.cos(px) * np.sin(px) * np.sin(py)) * s2,
            ],
            [
                (dy * np.cos(px) * np.cos(py) + dx * np.sin(px) * np.sin(py)) * s2,
                0,
                (dx * np.cos(py) * np.sin(px) - dy * np.cos(px) * np.sin(py)) * s2,
            ],
        ]
    )


def test_printed_angle_rate_maps_are_the_yxz_order():
    angles, rates, _ = _cases()
    for a, ad in zip(angles, rates):
        np.testing.assert_allclose(rot.angular_velocity_map(a, "yxz"), _printed_t_omega(a), atol=1e-14)
        np.testing.assert_allclose(rot.angular_velocity_map_dot(a, ad, "yxz"), _printed_t_omega_dot(a, ad), atol=1e-13)
        np.testing.assert_allclose(rot.angle_rate_map(a, "yxz"), _printed_t_psi(a), atol=1e-12)
        np.testing.assert_allclose(rot.angle_rate_map_dot(a, ad, "yxz"), _reconstructed_alpha_t_psi(a, ad), atol=1e-11)


@pytest.mark.parametrize("order", ["yzx", "yxz"])
def test_angular_velocity_map_matches_rotation_rate(order):
    angles, rates, accels = _cases()
    for a, ad, add in zip(angles, rates, accels):
        omega = rot.angular_velocity_from_rotation_rate(
            rot.rotation_from_angles(a, order), rot.rotation_dot_from_angles(a, ad, order)
        )
        np.testing.assert_allclose(rot.angular_velocity_map(a, order) @ ad, omega, atol=1e-12)
        # alpha = T^alpha psi' + T^omega psi'' against a finite difference of omega(t)
        w = lambda s: rot.angular_velocity_map(a + ad * s + 0.5 * add * s * s, order) @ (ad + add * s)  # noqa: E731
        alpha = rot.angular_velocity_map_dot(a, ad, order) @ ad + rot.angular_velocity_map(a, order) @ add
        np.testing.assert_allclose(alpha, (w(H) - w(-H)) / (2 * H), atol=1e-7)
        # psi'' = ^alpha T^psi omega + T^psi alpha  (4.69 with omega, not omega-dot)
        psi_dd = rot.angle_rate_map_dot(a, ad, order) @ omega + rot.angle_rate_map(a, order) @ alpha
        np.testing.assert_allclose(psi_dd, add, atol=1e-9)
        # (4.69) as printed, with omega-dot (= alpha) in the first term, is wrong (D6)
        printed = rot.angle_rate_map_dot(a, ad, order) @ alpha + rot.angle_rate_map(a, order) @ alpha
        assert np.linalg.norm(printed - add) > 1e-3


def test_printed_t_omega_is_wrong_for_the_ik_rotation_with_three_angles_deviation_d5():
    """(4.66) belongs to R_y R_x R_z; the IK (4.51) uses R_y R_z R_x. They agree when psi_x or psi_z is 0."""
    a = np.array([0.3, -0.4, 0.25])
    ad = np.array([1.0, 0.5, -0.8])
    omega_ik = rot.angular_velocity_from_rotation_rate(
        rot.rotation_from_angles(a, "yzx"), rot.rotation_dot_from_angles(a, ad, "yzx")
    )
    assert np.linalg.norm(_printed_t_omega(a) @ ad - omega_ik) > 0.02  # 3 % of |omega|, not rounding
    np.testing.assert_allclose(rot.angular_velocity_map(a, "yzx") @ ad, omega_ik, atol=1e-13)
    for locked in (0, 2):  # mode 2 (psi_x = 0) and mode 1 (psi_z = 0)
        b = a.copy()
        b[locked] = 0.0
        bd = ad.copy()
        bd[locked] = 0.0
        np.testing.assert_allclose(_printed_t_omega(b) @ bd, rot.angular_velocity_map(b, "yzx") @ bd, atol=1e-14)


def test_bad_order_and_shape_are_refused():
    with pytest.raises(ValueError, match="permutation"):
        rot.rotation_from_angles([0, 0, 0], "xxy")
    with pytest.raises(ValueError, match="last dimension of 3"):
        rot.rotation_from_angles([0, 0], "yzx")


def test_batched_shapes():
    a = RNG.uniform(-1, 1, (4, 5, 3))
    assert rot.rotation_from_angles(a).shape == (4, 5, 3, 3)
    assert rot.angular_velocity_map(a).shape == (4, 5, 3, 3)
    np.testing.assert_allclose(rot.rotation_from_angles(a)[2, 3], rot.rotation_from_angles(a[2, 3]))
