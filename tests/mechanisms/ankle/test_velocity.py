"""Screw-theory velocity and acceleration (thesis §4.2.2-4.2.3) against the derivative route."""

import numpy as np
import pytest

from rehabkit.core.rotations import angular_velocity_map
from rehabkit.core.screws import are_reciprocal, klein_form
from rehabkit.errors import SingularConfigurationError
from rehabkit.mechanisms.ankle.kinematics import inverse_acceleration_by_derivative, inverse_velocity_by_derivative
from rehabkit.mechanisms.ankle.velocity import (
    complementary_acceleration,
    forward_acceleration,
    forward_velocity,
    input_output_matrices,
    inverse_acceleration,
    inverse_velocity,
    passive_joint_rates,
    screw_state,
)

from .conftest import deg


def test_v10_v11_inverse_velocity_both_routes(prototype):
    for mode, psi, rates, expected in (
        (1, deg(20, 10, 0), deg(100, 50, 0), (-76.849886, -245.956079)),
        (2, deg(0, 10, 15), deg(0, 50, -80), (136.065485, -160.515008)),
    ):
        screw = inverse_velocity(prototype, mode, psi, rates) * 1e3
        deriv = inverse_velocity_by_derivative(prototype, mode, psi, rates) * 1e3
        np.testing.assert_allclose(screw, expected, rtol=1e-6)
        np.testing.assert_allclose(screw, deriv, rtol=1e-12)


def test_v12_acceleration_with_lie_screws_mode_1(prototype):
    psi, rates, accels = deg(20, 10, 0), deg(60, -30, 0), deg(200, 100, 0)
    state = screw_state(prototype, 1, psi)
    omega = angular_velocity_map(psi) @ rates
    np.testing.assert_allclose(omega, [1.031288, -0.523599, -0.181844], atol=1e-6)
    twist = np.r_[omega, 0, 0, 0]
    ca = complementary_acceleration(state, twist) * 1e3
    np.testing.assert_allclose(ca, [-34.370994, 31.068957, 55.077922, 0, 0, 0], rtol=1e-6, atol=1e-9)
    qdd = inverse_acceleration(prototype, 1, psi, rates, accels)
    np.testing.assert_allclose(qdd * 1e3, [-114.4614, -526.7345], rtol=1e-6)
    np.testing.assert_allclose(qdd, inverse_acceleration_by_derivative(prototype, 1, psi, rates, accels), rtol=1e-10)
    # A A_O = B Q'' + C_a (4.47), all six rows
    a, b = input_output_matrices(state)
    alpha = np.array([3.532841, 1.745329, -0.066165])
    lhs = a @ np.r_[alpha, 0, 0, 0]
    rhs = b @ np.r_[qdd, 0, 0, 0, 0] + ca * 1e-3
    np.testing.assert_allclose(lhs * 1e3, [-135.944967, -477.024888, 55.077922, 0, 0, 0], rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-5, atol=1e-12)


def test_v13_acceleration_mode_2(prototype):
    psi, rates, accels = deg(0, 10, 8), deg(0, 40, -30), deg(0, -120, 180)
    state = screw_state(prototype, 2, psi)
    twist = np.r_[angular_velocity_map(psi) @ rates, 0, 0, 0]
    np.testing.assert_allclose(twist[:3], [-0.090922, 0.698132, -0.515644], atol=1e-6)
    np.testing.assert_allclose(
        complementary_acceleration(state, twist) * 1e3,
        [-19.465319, 16.411827, 36.718615, 0, 0, 0],
        rtol=1e-6,
        atol=1e-9,
    )
    qdd = inverse_acceleration(prototype, 2, psi, rates, accels)
    np.testing.assert_allclose(qdd * 1e3, [-283.4109, 373.1804], rtol=1e-6)
    np.testing.assert_allclose(qdd, inverse_acceleration_by_derivative(prototype, 2, psi, rates, accels), rtol=1e-10)


def test_passive_rates_of_chain_1(prototype):
    psi, rates = deg(20, 10, 0), deg(60, -30, 0)
    state = screw_state(prototype, 1, psi)
    twist = np.r_[angular_velocity_map(psi) @ rates, 0, 0, 0]
    legs, rr = passive_joint_rates(state, twist)
    np.testing.assert_allclose(legs[0, 0] * 1e3, -156.3339, atol=1e-4)  # q1' in mm/s
    np.testing.assert_allclose(legs[0, 1:], [-1.01629, 0.867803, 1.045572, 0.080743, 0.202614], atol=1e-6)
    # the chain reproduces the twist, and the RR rates rebuild omega exactly
    np.testing.assert_allclose(np.swapaxes(state.chains[0], 0, 1) @ legs[0], twist, atol=1e-12)
    np.testing.assert_allclose(rr @ state.rr[:, :3], twist[:3], atol=1e-12)


def test_reciprocal_screws_of_the_thesis(prototype):
    """$34_i is reciprocal to every joint of chain i but the prismatic one; $mod to the RR joints."""
    state = screw_state(prototype, 1, deg(15, -10, 0))
    for leg in range(2):
        rod = state.chains[leg, 3]
        for k in range(1, 6):
            assert are_reciprocal(rod, state.chains[leg, k], 1e-12)
        assert not are_reciprocal(rod, state.chains[leg, 0], 1e-3)
    for screw in state.rr:
        assert abs(klein_form(screw, state.mode_screw)) < 1e-15


def test_rows_3_to_6_hold_for_the_mode_twists(prototype):
    """V_O = [omega; 0] with omega from T^omega satisfies the constraint rows of (4.44)."""
    for mode, psi, rates in ((1, deg(30, -20, 0), deg(40, 70, 0)), (2, deg(0, 25, -12), deg(0, -60, 90))):
        a, _ = input_output_matrices(screw_state(prototype, mode, psi))
        av = a @ np.r_[angular_velocity_map(psi) @ rates, 0, 0, 0]
        np.testing.assert_allclose(av[2:], 0.0, atol=1e-14)


def test_forward_velocity_and_acceleration_invert_the_inverse_ones(prototype):
    psi, rates, accels = deg(20, 10, 0), deg(100, 50, 0), deg(-300, 150, 0)
    qd = inverse_velocity(prototype, 1, psi, rates)
    twist, back = forward_velocity(prototype, 1, psi, qd)
    np.testing.assert_allclose(back, rates, atol=1e-12)
    np.testing.assert_allclose(twist[3:], 0.0, atol=1e-15)
    qdd = inverse_acceleration(prototype, 1, psi, rates, accels)
    acc = forward_acceleration(prototype, 1, psi, rates, qdd)
    from rehabkit.core.rotations import angular_velocity_map_dot

    expected = angular_velocity_map_dot(psi, rates) @ rates + angular_velocity_map(psi) @ accels
    np.testing.assert_allclose(acc[:3], expected, atol=1e-10)


def test_forward_velocity_refuses_the_mode_2_home_singularity(prototype):
    with pytest.raises(SingularConfigurationError, match="type-2 singularity"):
        forward_velocity(prototype, 2, np.zeros(3), [1e-3, 1e-3])


def test_b_entries_are_rod_cosines(prototype):
    state = screw_state(prototype, 1, np.zeros(3))
    _, b = input_output_matrices(state)
    np.testing.assert_allclose(np.diag(b)[:2], [0.829206, 0.829206], atol=1e-6)
    assert b[0, 0] * b[1, 1] == pytest.approx(0.687583, abs=1e-6)
