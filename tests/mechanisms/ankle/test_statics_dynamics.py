"""Stacked Newton-Euler statics and dynamics (thesis §4.6-4.7, spec §7)."""

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError, SingularConfigurationError, UnreachablePoseError
from rehabkit.mechanisms.ankle.dynamics import link_motion, solve_inverse_dynamics
from rehabkit.mechanisms.ankle.kinematics import platform_points, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.statics import (
    MASSLESS,
    PROTOTYPE_MASSES,
    AnkleLoads,
    passive_ankle_torque,
    solve_joint_forces,
)

from .conftest import deg

# spec §7.5: massless links, mode 1, psi_y = 0, prototype, loads M_P and F_P
TABLE_7_5 = [  # psi_x, M_P, rod force (compression +), actuator F_z, |R_O|
    (-30, 58.794, 315.94, 121.14, 468.05),
    (-20, 28.570, 172.59, 102.32, 229.77),
    (-10, 12.435, 78.34, 57.31, 128.97),
    (0, 4.997, 31.52, 26.13, 136.65),
    (10, 1.885, 11.57, 10.37, 150.32),
    (20, -0.251, -1.47, -1.38, 157.67),
    (30, -3.736, -20.55, -19.67, 165.56),
    (40, -9.873, -50.35, -48.42, 182.78),
    (46, -14.988, -72.71, -69.70, 201.40),
]


def test_v18_passive_torque_polynomial():
    np.testing.assert_allclose(passive_ankle_torque(deg(-30, 0, 46)), [58.7944, 4.9973, -14.9877], atol=1e-4)
    assert passive_ankle_torque(deg(18.9687)) == pytest.approx(0.0, abs=1e-3)


@pytest.mark.parametrize("psi_x, m_p, rod, actuator, reaction", TABLE_7_5)
def test_v19_massless_statics_reproduces_the_315_and_70_newton_forces(prototype, psi_x, m_p, rod, actuator, reaction):
    f = solve_joint_forces(prototype, 1, deg(psi_x, 0, 0), allow_beyond_range=True)
    np.testing.assert_allclose(f.rod_forces, rod, atol=0.01)
    np.testing.assert_allclose(f.actuator_forces, actuator, atol=0.01)
    assert np.linalg.norm(f.force("0F5")) == pytest.approx(reaction, abs=0.01)
    assert abs(f.couple) < 1e-9  # symmetric pose: no couple needed
    assert f.residual < 1e-9


def test_thesis_bounds_on_rod_forces(prototype):
    """Thesis: max |4F5| = 315 N (extension), flexion needs at most ~70 N (ball pull-out 80 N)."""
    psi = np.zeros((77, 3))
    psi[:, 0] = deg(*np.linspace(-30, 46, 77))
    f = solve_joint_forces(prototype, 1, psi, allow_beyond_range=True)
    assert np.max(np.abs(f.rod_forces)) == pytest.approx(315, abs=5)
    assert -np.min(f.rod_forces) == pytest.approx(70, abs=5)  # tension in flexion


def test_rr_couple_is_needed_at_asymmetric_poses_deviation_d16(prototype):
    psi = deg(20, 15, 0)
    f = solve_joint_forces(prototype, 1, psi)
    assert f.residual < 1e-9
    assert abs(f.couple) > 1e-3
    # the thesis's 21 unknowns (no couple): the same equations have no solution
    from rehabkit.mechanisms.ankle import statics

    full = statics.solve_joint_forces(prototype, 1, psi)
    pts = platform_points(prototype, psi)
    # platform moment balance about O with only the rod forces: the load has a component along n
    moment = np.cross(pts[0], full.force("3F5")) + np.cross(pts[1], full.force("4F5"))
    load = np.array([passive_ankle_torque(psi[0]), 0.0, 0.0])
    assert abs(np.dot(moment + load, full.couple_axis)) > 1e-3
    np.testing.assert_allclose(moment + load + full.couple * full.couple_axis, 0.0, atol=1e-9)


def test_printed_lever_arm_of_4_75_is_wrong_deviation_d18(prototype):
    """(4.75) uses (3r1 + 3r5) as the arm from A1 to B1; it is 3r5 - 3r1 = B1 - A1."""
    psi = deg(10, 5, 0)
    q = solve_inverse_kinematics(prototype, 1, psi)
    a1 = prototype.guide_points(q)[0]
    b1 = platform_points(prototype, psi)[0]
    g3 = a1 + 0.3 * (b1 - a1)
    r31, r35 = a1 - g3, b1 - g3
    np.testing.assert_allclose(r35 - r31, b1 - a1, atol=1e-15)
    assert np.linalg.norm((r31 + r35) - (b1 - a1)) > 0.05


def test_gravity_and_masses_change_the_forces_deviation_d17(prototype):
    """The thesis's dynamic equations drop the weights; with the estimated masses they matter (~1 N)."""
    psi = deg(10, 0, 0)
    with_mass = solve_joint_forces(prototype, 1, psi, PROTOTYPE_MASSES)
    without = solve_joint_forces(prototype, 1, psi, MASSLESS)
    no_gravity = solve_joint_forces(prototype, 1, psi, PROTOTYPE_MASSES, AnkleLoads(gravity=np.zeros(3)))
    assert np.max(np.abs(with_mass.actuator_forces - without.actuator_forces)) > 0.3
    np.testing.assert_allclose(no_gravity.actuator_forces, without.actuator_forces, atol=1e-9)


def test_dynamics_at_rest_is_statics(prototype):
    psi = deg(15, -10, 0)
    zero = np.zeros(3)
    dyn = solve_inverse_dynamics(prototype, 1, psi, zero, zero, PROTOTYPE_MASSES)
    sta = solve_joint_forces(prototype, 1, psi, PROTOTYPE_MASSES)
    np.testing.assert_allclose(dyn.forces, sta.forces, atol=1e-9)


def _finite_difference_motion(prototype, mode, psi, rates, accels, masses, h=1e-4):
    def positions(t):
        p = psi + rates * t + 0.5 * accels * t * t
        q = solve_inverse_kinematics(prototype, mode, p, True)
        a = prototype.guide_points(q)
        b = platform_points(prototype, p)
        return q, a + masses.rod_cog_fraction * (b - a)

    (q_m, g_m), (q_0, g_0), (q_p, g_p) = positions(-h), positions(0.0), positions(h)
    return (g_p - g_m) / (2 * h), (g_p - 2 * g_0 + g_m) / h**2, (q_p - q_m) / (2 * h), (q_p - 2 * q_0 + q_m) / h**2


@pytest.mark.parametrize("mode, psi, rates, accels", [
    (1, (20, 10, 0), (60, -30, 0), (200, 100, 0)),
    (2, (0, 10, 8), (0, 40, -30), (0, -120, 180)),
])  # fmt: skip
def test_link_motion_matches_finite_differences(prototype, mode, psi, rates, accels):
    psi, rates, accels = deg(*psi), deg(*rates), deg(*accels)
    mo = link_motion(prototype, mode, psi, rates, accels, PROTOTYPE_MASSES)
    v_fd, a_fd, qd_fd, qdd_fd = _finite_difference_motion(prototype, mode, psi, rates, accels, PROTOTYPE_MASSES)
    np.testing.assert_allclose(mo.rod_cog_velocity, v_fd, atol=1e-7)
    np.testing.assert_allclose(mo.rod_cog_acceleration, a_fd, atol=1e-5)
    np.testing.assert_allclose(mo.carriage_velocity[..., 2], qd_fd, atol=1e-8)
    np.testing.assert_allclose(mo.carriage_acceleration[..., 2], qdd_fd, atol=1e-5)


@pytest.mark.parametrize("mode, psi, rates, accels, lock", [
    (1, (20, 10, 0), (60, -30, 0), (200, 100, 0), False),
    (1, (-15, -20, 0), (-90, 45, 0), (-300, 250, 0), False),
    (2, (0, 10, 8), (0, 40, -30), (0, -120, 180), False),
    (2, (0, 0, 0), (0, 0, 60), (0, 0, -400), True),  # the singular home, held by the psi_y lock
    (2, (0, 0, -14), (0, 0, -35), (0, 0, 250), True),
])  # fmt: skip
def test_actuator_power_equals_energy_rate_minus_load_power(prototype, mode, psi, rates, accels, lock):
    """An independent check of the whole Newton-Euler assembly: the power balance of the mechanism."""
    psi, rates, accels = deg(*psi), deg(*rates), deg(*accels)
    mm = PROTOTYPE_MASSES
    loads = AnkleLoads()
    f = solve_inverse_dynamics(prototype, mode, psi, rates, accels, mm, loads, lock_psi_y=lock)
    mo = link_motion(prototype, mode, psi, rates, accels, mm)
    g = loads.gravity
    power_in = np.sum(f.actuator_forces * mo.carriage_velocity[..., 2])
    # d/dt (kinetic + potential) of carriages, rods and platform
    rate = 0.0
    for i in range(2):
        v, a = mo.carriage_velocity[i], mo.carriage_acceleration[i]
        rate += mm.carriage_mass * (v @ a - g @ v)
        v, a = mo.rod_cog_velocity[i], mo.rod_cog_acceleration[i]
        rate += mm.rod_mass * (v @ a - g @ v)
        q = solve_inverse_kinematics(prototype, mode, psi, True)
        u = platform_points(prototype, psi)[i] - prototype.guide_points(q)[i]
        u /= np.linalg.norm(u)
        inertia = mm.rod_transverse_inertia * (np.eye(3) - np.outer(u, u))
        w, al = mo.rod_angular_velocity[i], mo.rod_angular_acceleration[i]
        rate += w @ (inertia @ al)  # slender rod: the gyroscopic term does no work
    from rehabkit.core.rotations import rotation_from_angles

    rot = rotation_from_angles(psi)
    g5 = rot @ mm.platform_cog
    i_o = rot @ mm.platform_inertia @ rot.T + mm.platform_mass * (g5 @ g5 * np.eye(3) - np.outer(g5, g5))
    w, al = mo.platform_angular_velocity, mo.platform_angular_acceleration
    rate += w @ (i_o @ al) - mm.platform_mass * g @ mo.platform_cog_velocity
    load_power = passive_ankle_torque(psi[0]) * w[0]  # M_P along X; F_P acts at the fixed point O
    assert power_in == pytest.approx(rate - load_power, rel=1e-8, abs=1e-10)


def test_forces_over_a_batch_and_unreachable_poses(prototype):
    psi = np.zeros((5, 3))
    psi[:, 0] = deg(*np.linspace(-20, 40, 5))
    f = solve_joint_forces(prototype, 1, psi, PROTOTYPE_MASSES)
    assert f.forces.shape == (5, 7, 3) and f.rod_forces.shape == (5, 2)
    with pytest.raises(UnreachablePoseError, match="leg 1"):
        solve_joint_forces(prototype, 1, deg(-29.8, 36, 0))


def test_psi_y_lock_holds_the_mode_2_home_and_splits_the_load_least_squares(prototype):
    """Mode 2 as built (thesis §5.4): without the lock the home pose is singular (D10); with it the
    forces exist, and the internal load between the two actuators is the least-squares split."""
    psi, rates, accels = deg(0, 0, 0), deg(0, 0, 40), deg(0, 0, 300)
    with pytest.raises(SingularConfigurationError, match="locks psi_y"):
        solve_inverse_dynamics(prototype, 2, psi, rates, accels, PROTOTYPE_MASSES)
    f = solve_inverse_dynamics(prototype, 2, psi, rates, accels, PROTOTYPE_MASSES, lock_psi_y=True)
    assert f.residual < 1e-9 and f.lock_couple is not None
    # another split adds internal forces w that do no work, w . dq/dpsi_z = 0; the least F1^2 + F2^2
    # is then the one parallel to dq/dpsi_z (the carriage velocities at psi_z' != 0)
    s = link_motion(prototype, 2, psi, rates, accels, PROTOTYPE_MASSES).carriage_velocity[..., 2]
    forces = f.actuator_forces
    assert np.linalg.norm(forces) > 0.1
    assert abs(forces @ s) / (np.linalg.norm(forces) * np.linalg.norm(s)) == pytest.approx(1.0, abs=1e-9)
    with pytest.raises(InvalidParameterError, match="psi_y is locked"):
        solve_joint_forces(prototype, 2, deg(0, 5, 3), lock_psi_y=True)
    with pytest.raises(InvalidParameterError, match="mode 2"):
        solve_joint_forces(prototype, 1, deg(5, 0, 0), lock_psi_y=True)


@pytest.mark.parametrize("mode, lock", [(1, False), (2, True)])
def test_structured_and_stacked_solutions_agree(prototype, mode, lock):
    """The link-by-link elimination (default) and the 24 stacked equations solved by SVD, with masses, the
    inertial terms of a motion and, in mode 2 as built, the psi_y lock's couple."""
    from rehabkit.mechanisms.ankle.dynamics import link_motion

    rng = np.random.default_rng(5)
    psi, rates, accels = (np.zeros((300, 3)) for _ in range(3))
    axes = (0, 1) if mode == 1 else (2,)
    for k in axes:
        psi[:, k] = rng.uniform(-0.35, 0.35, 300)
        rates[:, k] = rng.uniform(-2.0, 2.0, 300)
        accels[:, k] = rng.uniform(-20.0, 20.0, 300)
    motion = link_motion(prototype, mode, psi, rates, accels)
    kw = dict(masses=PROTOTYPE_MASSES, motion=motion, lock_psi_y=lock, allow_beyond_range=True)
    a = solve_joint_forces(prototype, mode, psi, method="stacked", **kw)
    b = solve_joint_forces(prototype, mode, psi, **kw)
    scale = np.max(np.abs(a.forces))
    np.testing.assert_allclose(b.forces, a.forces, atol=1e-12 * scale)
    np.testing.assert_allclose(b.couple, a.couple, atol=1e-12 * scale)
    if lock:
        np.testing.assert_allclose(b.lock_couple, a.lock_couple, atol=1e-12 * scale)
    assert np.max(b.residual) < 1e-12 * scale
