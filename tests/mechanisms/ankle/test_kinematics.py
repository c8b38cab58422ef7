"""Inverse kinematics, the derivative route, and the real-time forward kinematics."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rehabkit.errors import LimitExceededError, UnreachablePoseError
from rehabkit.mechanisms.ankle.fk_polynomial import solve_forward_displacement
from rehabkit.mechanisms.ankle.geometry import load_ankle
from rehabkit.mechanisms.ankle.kinematics import (
    actuation_jacobian,
    inverse_acceleration_by_derivative,
    inverse_velocity_by_derivative,
    leg_radicands,
    platform_points,
    solve_forward_kinematics,
    solve_inverse_kinematics,
)

from .conftest import deg

PROTOTYPE_IK = [  # spec §4.1 (psi in deg) -> q (mm)
    ((0, 0, 0), (-8.2367, -8.2367)),
    ((46, 0, 0), (-84.5372, -84.5372)),
    ((45.8, 0, 0), (-84.1623, -84.1623)),
    ((30, 0, 0), (-56.4361, -56.4361)),
    ((-30, 0, 0), (61.8105, 61.8105)),
    ((-29.8, 0, 0), (60.9710, 60.9710)),
    ((0, 36, 0), (90.5326, -80.8599)),
    ((0, -36, 0), (-80.8599, 90.5326)),
    ((0, 15, 0), (23.0990, -37.3707)),
    ((0, 0, 22), (-18.0649, 8.5073)),
    ((0, 0, -22), (8.5073, -18.0649)),
    ((0, 0, 17), (-16.4547, 4.1133)),
    ((0, 0, -17), (4.1133, -16.4547)),
    ((46, 15, 0), (-61.3674, -109.4756)),
    ((20, 10, 0), (-22.0909, -58.5168)),
]
TABLE41_IK = [
    ((10, 0, 0), (-80.3648, -80.3648)),
    ((0, 10, 0), (-55.1978, -79.6066)),
    ((0, 0, 10), (-74.0877, -58.7689)),
    ((20, 15, 0), (-77.6099, -112.3977)),
    ((0, 15, 10), (-56.9594, -78.0421)),
]


def _mode(psi):
    return 2 if psi[2] != 0 else 1


@pytest.mark.parametrize("psi, q", PROTOTYPE_IK)
def test_inverse_kinematics_prototype(prototype, psi, q):
    if psi[0] != 0 and psi[2] != 0:
        pytest.skip("three-angle pose")
    got = solve_inverse_kinematics(prototype, _mode(psi), deg(*psi), allow_beyond_range=True)
    np.testing.assert_allclose(got * 1e3, q, atol=1e-4)


@pytest.mark.parametrize("psi, q", TABLE41_IK)
def test_inverse_kinematics_table_4_1(table41, psi, q):
    # (0, 15, 10) moves psi_y and psi_z: mode 2
    got = solve_inverse_kinematics(table41, _mode(psi), deg(*psi))
    np.testing.assert_allclose(got * 1e3, q, atol=1e-4)


def test_flexion_moves_the_actuators_backward(prototype):
    """§5.4: flexion (+psi_x) moves both carriages backward (q decreases); extension forward."""
    home = solve_inverse_kinematics(prototype, 1, np.zeros(3))
    assert np.all(solve_inverse_kinematics(prototype, 1, deg(30, 0, 0)) < home)
    assert np.all(solve_inverse_kinematics(prototype, 1, deg(-20, 0, 0)) > home)


def test_unreachable_pose_names_the_leg_and_radicand(prototype):
    psi = deg(-29.8, 36, 0)
    assert np.any(leg_radicands(prototype, platform_points(prototype, psi)) < 0)
    with pytest.raises(
        UnreachablePoseError,
        match=r"leg 1 cannot reach the pose \(psi_x=-29.8, psi_y=36, psi_z=0\) deg: "
        r"radicand .* = -13062.5 mm\^2 \(limit >= 0\)",
    ):
        solve_inverse_kinematics(prototype, 1, psi)


def test_range_of_motion_is_enforced_unless_allowed(prototype):
    with pytest.raises(LimitExceededError, match="psi_y"):
        solve_inverse_kinematics(prototype, 1, deg(0, 40, 0))
    q = solve_inverse_kinematics(prototype, 1, deg(0, 40, 0), allow_beyond_range=True)
    assert np.all(np.isfinite(q))


def test_batched_inverse_kinematics(prototype):
    psi = np.zeros((7, 3))
    psi[:, 0] = np.linspace(-0.3, 0.7, 7)
    q = solve_inverse_kinematics(prototype, 1, psi)
    assert q.shape == (7, 2)
    np.testing.assert_allclose(q[3], solve_inverse_kinematics(prototype, 1, psi[3]))


def test_jacobian_at_home_v14(prototype):
    j1 = actuation_jacobian(prototype, 1, np.zeros(3)) * 1e3
    j2 = actuation_jacobian(prototype, 2, np.zeros(3)) * 1e3
    np.testing.assert_allclose(j1, [[-95.60645, 112.65777], [-95.60645, -112.65777]], atol=1e-5)
    np.testing.assert_allclose(j2, [[112.65777, -34.74895], [-112.65777, 34.74895]], atol=1e-5)


def test_derivative_route_matches_finite_differences(prototype):
    rng = np.random.default_rng(11)
    for mode in (1, 2):
        for _ in range(10):
            psi = np.zeros(3)
            rates = np.zeros(3)
            accels = np.zeros(3)
            k = [0, 1] if mode == 1 else [1, 2]
            psi[k] = rng.uniform(-0.3, 0.3, 2)
            rates[k] = rng.uniform(-2, 2, 2)
            accels[k] = rng.uniform(-5, 5, 2)

            def q_of(t):
                return solve_inverse_kinematics(prototype, mode, psi + rates * t + 0.5 * accels * t * t, True)

            h = 1e-5
            fd_v = (q_of(h) - q_of(-h)) / (2 * h)
            fd_a = (q_of(h) - 2 * q_of(0) + q_of(-h)) / h**2
            np.testing.assert_allclose(inverse_velocity_by_derivative(prototype, mode, psi, rates), fd_v, atol=1e-8)
            np.testing.assert_allclose(
                inverse_acceleration_by_derivative(prototype, mode, psi, rates, accels), fd_a, atol=2e-5
            )


# -- round trips over the whole range of motion (hypothesis) ----------------

PROTO = load_ankle("prototype")
T41 = load_ankle("table-4.1")


def _active_angles(mode, a, b):
    psi = np.zeros(3)
    psi[list((0, 1) if mode == 1 else (1, 2))] = [a, b]
    return psi


def _reachable(g, psi):
    return bool(np.all(leg_radicands(g, platform_points(g, psi)) > 1e-6))


mode1 = st.tuples(st.floats(-29.8, 45.8), st.floats(-36.0, 36.0))
mode2 = st.tuples(st.floats(-36.0, 36.0), st.floats(-22.0, 22.0))


@settings(max_examples=150, deadline=None)
@given(geometry=st.sampled_from([PROTO, T41]), angles=mode1)
def test_ik_fk_round_trip_mode_1(geometry, angles):
    psi = _active_angles(1, *np.radians(angles))
    if not _reachable(geometry, psi):
        return
    q = solve_inverse_kinematics(geometry, 1, psi)
    # real-time Newton from a seed near the pose (the previous sample of a trajectory)
    fk = solve_forward_kinematics(geometry, 1, q, seed=psi + np.radians([1.0, -1.0, 0.0]))
    np.testing.assert_allclose(fk.angles, psi, atol=1e-10)
    # and the polynomial solver has the same pose among its working assembly modes
    poly = solve_forward_displacement(geometry, 1, q).working_mode(reference=psi)
    np.testing.assert_allclose(poly.angles, psi, atol=1e-9)


@settings(max_examples=150, deadline=None)
@given(geometry=st.sampled_from([PROTO, T41]), angles=mode2)
def test_ik_fk_round_trip_mode_2(geometry, angles):
    psi = _active_angles(2, *np.radians(angles))
    if not _reachable(geometry, psi):
        return
    q = solve_inverse_kinematics(geometry, 2, psi)
    fk = solve_forward_kinematics(geometry, 2, q, seed=psi + np.radians([0.0, 0.5, 0.5]))
    # near a type-2 singular curve (psi_z ~ 0 on both geometries, and another one of
    # Table 4.1's) two working poses share q: accept either, but it must map to q
    np.testing.assert_allclose(solve_inverse_kinematics(geometry, 2, fk.angles, True), q, atol=1e-10)
    if np.max(np.abs(fk.angles - psi)) > 1e-9:
        jac = actuation_jacobian(geometry, 2, psi)
        sine = abs(np.linalg.det(jac)) / np.prod(np.linalg.norm(jac, axis=0))
        assert sine < 0.05, (angles, sine)  # the columns of dq/dpsi are nearly parallel: a fold
    poly = solve_forward_displacement(geometry, 2, q)
    assert min(np.max(np.abs(a.angles - psi)) for a in poly.assembly_modes) < 1e-7


def test_newton_tracks_a_trajectory_from_the_previous_pose(prototype):
    t = np.linspace(0, 2, 201)
    path = np.zeros((t.size, 3))
    path[:, 0] = np.radians(28) * np.sin(np.pi * t)
    path[:, 1] = np.radians(20) * np.sin(2 * np.pi * t)
    q = solve_inverse_kinematics(prototype, 1, path)
    seed = np.zeros(3)
    iterations = []
    for qk, expected in zip(q, path):
        fk = solve_forward_kinematics(prototype, 1, qk, seed=seed)
        np.testing.assert_allclose(fk.angles, expected, atol=1e-10)
        assert fk.method == "newton"
        iterations.append(fk.iterations)
        seed = fk.angles
    assert max(iterations) <= 4


def test_forward_kinematics_refuses_unassemblable_sliders(prototype):
    with pytest.raises(UnreachablePoseError, match="no working assembly mode"):
        solve_forward_kinematics(prototype, 1, [0.5, -0.5])


def test_acceleration_uses_each_rods_length_deviation_d4():
    """(4.60)-(4.61) print "d"; with unequal rods only d_i matches the motion."""
    from rehabkit.mechanisms.ankle.geometry import AnkleGeometry
    from rehabkit.mechanisms.ankle.velocity import inverse_acceleration

    g = AnkleGeometry(b=0.085, c=0.135, d1=0.2075, d2=0.2175, e12=0.1, e13=0.1, e23=0.1)
    psi, rates, accels = deg(15, -10, 0), deg(50, 30, 0), deg(-100, 200, 0)

    def q_of(t):
        return solve_inverse_kinematics(g, 1, psi + rates * t + 0.5 * accels * t * t)

    h = 1e-5
    fd = (q_of(h) - 2 * q_of(0) + q_of(-h)) / h**2
    ours = inverse_acceleration_by_derivative(g, 1, psi, rates, accels)
    np.testing.assert_allclose(ours, fd, atol=2e-5)
    np.testing.assert_allclose(inverse_acceleration(g, 1, psi, rates, accels), ours, rtol=1e-10)
    # the printed form with d = d1 in both legs: S2 = -X2^2 + ... + d1^2
    pts = platform_points(g, psi)
    s2_printed = g.d1**2 - (pts[1, 0] - g.b) ** 2 - (pts[1, 1] + g.c) ** 2
    s2_true = leg_radicands(g, pts)[1]
    assert abs(np.sqrt(s2_printed) - np.sqrt(s2_true)) > 1e-3  # a different leg geometry altogether
