"""Link motion and inverse dynamics of the ankle robot (thesis §4.7).

The joint rates of each leg come from ``Omega_i = J_i^-1 V_O`` (4.46) and the
joint accelerations from ``J_i^-1 (A_O - $_L_i)`` (from 4.45). A rod is moved
by the first three joints of its chain (prismatic and the two axes of the
universal joint), so its twist and reduced acceleration state are

    V_rod = sum_{j<3} w_j $_j,  A_rod = sum_{j<3} a_j $_j + sum_{j<k<3} [w_j $_j, w_k $_k]

and a point r of the rod accelerates at
``a = D(A_rod) + omega x D(V_rod) + alpha x r + omega x (omega x r)``
(the printed a_G3 under (4.90) uses omega where alpha belongs and drops half of the Lie product,
deviation D20). The platform rotates about
the fixed point O with ``omega = T^omega psi'`` and
``alpha = T^alpha psi' + T^omega psi''``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.rotations import angular_velocity_map, angular_velocity_map_dot, rotation_from_angles
from rehabkit.core.screws import lie_acceleration_screw
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_mode, check_pose, check_rates
from rehabkit.mechanisms.ankle.kinematics import ROTATION_ORDER
from rehabkit.mechanisms.ankle.statics import MASSLESS, AnkleLoads, AnkleMassModel, JointForces, solve_joint_forces
from rehabkit.mechanisms.ankle.velocity import inverse_acceleration, passive_joint_rates, screw_state

__all__ = ["LinkMotion", "link_motion", "solve_inverse_dynamics"]


@dataclass(frozen=True)
class LinkMotion:
    """Velocities and accelerations of the five bodies at a batch of states (SI, global frame).

    Attributes
    ----------
    carriage_velocity, carriage_acceleration : ndarray, shape (..., 2, 3)
        Of carriages 1 and 2, along Z (m/s, m/s^2).
    rod_angular_velocity, rod_angular_acceleration : ndarray, shape (..., 2, 3)
        Of rods 3 and 4 (rad/s, rad/s^2).
    rod_cog_velocity, rod_cog_acceleration : ndarray, shape (..., 2, 3)
        Of the rods' centres of gravity (m/s, m/s^2).
    platform_angular_velocity, platform_angular_acceleration : ndarray, shape (..., 3)
        Of the platform (rad/s, rad/s^2).
    platform_cog_velocity, platform_cog_acceleration : ndarray, shape (..., 3)
        Of G5 (m/s, m/s^2).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> motion = link_motion(load_ankle("prototype"), 1, np.radians([20.0, 10.0, 0.0]), np.radians([60.0, -30.0, 0.0]),
    ...                      np.radians([200.0, 100.0, 0.0]), PROTOTYPE_MASSES)
    >>> (motion.carriage_acceleration[:, 2] * 1e3).round(4).tolist()  # q'' (mm/s^2), as inverse_acceleration
    [-114.4614, -526.7345]
    """

    carriage_velocity: NDArray  # (..., 2, 3)
    carriage_acceleration: NDArray  # (..., 2, 3)
    rod_angular_velocity: NDArray  # (..., 2, 3)
    rod_angular_acceleration: NDArray  # (..., 2, 3)
    rod_cog_velocity: NDArray  # (..., 2, 3)
    rod_cog_acceleration: NDArray  # (..., 2, 3)
    platform_angular_velocity: NDArray  # (..., 3)
    platform_angular_acceleration: NDArray  # (..., 3)
    platform_cog_velocity: NDArray  # (..., 3)
    platform_cog_acceleration: NDArray  # (..., 3)


def link_motion(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    angles: ArrayLike,
    rates: ArrayLike,
    accels: ArrayLike,
    masses: AnkleMassModel = MASSLESS,
    allow_beyond_range: bool = False,
) -> LinkMotion:
    """The motion of every body for platform angles, rates and accelerations ``(..., 3)`` (rad, rad/s, rad/s^2).

    The joint rates of each leg from (4.46), the joint accelerations from (4.45), the rods moved by
    their first three joint screws with the Lie products of (2.10) (deviation D20).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles, rates, accels : array_like, shape (..., 3)
        Platform angles (rad), rates (rad/s) and accelerations (rad/s^2).
    masses : AnkleMassModel
        Where the centres of gravity are (``rod_cog_fraction``, ``platform_cog``).
    allow_beyond_range : bool
        Skip the range-of-motion check of ``angles``.

    Returns
    -------
    LinkMotion

    Raises
    ------
    InvalidParameterError, LimitExceededError, UnreachablePoseError
        As :func:`~rehabkit.mechanisms.ankle.kinematics.solve_inverse_kinematics`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> motion = link_motion(load_ankle("prototype"), 1, np.radians([20.0, 10.0, 0.0]), np.radians([60.0, -30.0, 0.0]),
    ...                      np.zeros(3))
    >>> (motion.carriage_velocity[:, 2] * 1e3).round(4).tolist()  # q' (mm/s)
    [-156.3339, -36.2085]
    """
    m = check_mode(geometry, mode)
    a = check_pose(geometry, m, angles, allow_beyond_range)
    ad = check_rates(m, rates)
    add = check_rates(m, accels, order=2)
    state = screw_state(geometry, m, a, allow_beyond_range=True)
    omega = np.einsum("...ij,...j->...i", angular_velocity_map(a, ROTATION_ORDER), ad)
    alpha = np.einsum("...ij,...j->...i", angular_velocity_map_dot(a, ad, ROTATION_ORDER), ad) + np.einsum(
        "...ij,...j->...i", angular_velocity_map(a, ROTATION_ORDER), add
    )
    twist = np.concatenate([omega, np.zeros_like(omega)], axis=-1)
    acc_state = np.concatenate([alpha, np.zeros_like(alpha)], axis=-1)
    legs, _ = passive_joint_rates(state, twist)  # (..., 2, 6)
    lie = lie_acceleration_screw(legs, state.chains)  # (..., 2, 6)
    jac = np.swapaxes(state.chains, -1, -2)  # (..., 2, 6, 6), columns are screws
    joint_acc = np.linalg.solve(jac, (acc_state[..., None, :] - lie)[..., None])[..., 0]
    first3 = state.chains[..., :3, :]
    v_rod = np.einsum("...j,...jk->...k", legs[..., :3], first3)
    a_rod = np.einsum("...j,...jk->...k", joint_acc[..., :3], first3) + lie_acceleration_screw(legs[..., :3], first3)
    w_rod, v_o = v_rod[..., :3], v_rod[..., 3:]
    al_rod, a_red = a_rod[..., :3], a_rod[..., 3:]
    guide = geometry.guide_points(state.q)
    cog = guide + masses.rod_cog_fraction * (state.points - guide)
    v_cog = v_o + np.cross(w_rod, cog)
    a_cog = a_red + np.cross(w_rod, v_o) + np.cross(al_rod, cog) + np.cross(w_rod, np.cross(w_rod, cog))
    qdd = inverse_acceleration(geometry, m, a, ad, add, allow_beyond_range=True)
    carriage = np.zeros(qdd.shape + (3,))
    carriage[..., 2] = qdd
    carriage_v = np.zeros(qdd.shape + (3,))
    carriage_v[..., 2] = legs[..., 0]
    g5 = np.einsum("...ij,j->...i", rotation_from_angles(a, ROTATION_ORDER), masses.platform_cog)
    a5 = np.cross(alpha, g5) + np.cross(omega, np.cross(omega, g5))
    return LinkMotion(
        carriage_velocity=carriage_v,
        carriage_acceleration=carriage,
        rod_angular_velocity=w_rod,
        rod_angular_acceleration=al_rod,
        rod_cog_velocity=v_cog,
        rod_cog_acceleration=a_cog,
        platform_angular_velocity=omega,
        platform_angular_acceleration=alpha,
        platform_cog_velocity=np.cross(omega, g5),
        platform_cog_acceleration=a5,
    )


def solve_inverse_dynamics(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    angles: ArrayLike,
    rates: ArrayLike,
    accels: ArrayLike,
    masses: AnkleMassModel = MASSLESS,
    loads: AnkleLoads | None = None,
    *,
    allow_beyond_range: bool = False,
    lock_psi_y: bool = False,
) -> JointForces:
    """Joint forces for a motion (Newton-Euler, eqs. (4.83)-(4.90) of the ankle thesis with gravity, D17).

    The stacked system of :func:`rehabkit.mechanisms.ankle.statics.solve_joint_forces` with the link
    accelerations of :func:`link_motion` on its right (``lock_psi_y``: mode 2 as built, see there).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles, rates, accels : array_like, shape (..., 3)
        Platform angles (rad), rates (rad/s) and accelerations (rad/s^2).
    masses : AnkleMassModel
        :data:`~rehabkit.mechanisms.ankle.statics.MASSLESS` by default.
    loads : AnkleLoads, optional
        ``AnkleLoads()`` by default.
    allow_beyond_range : bool
        Skip the range-of-motion check of ``angles``.
    lock_psi_y : bool
        Mode 2 as built (deviation D21).

    Returns
    -------
    JointForces

    Raises
    ------
    InvalidParameterError, LimitExceededError, UnreachablePoseError, SingularConfigurationError
        As :func:`~rehabkit.mechanisms.ankle.statics.solve_joint_forces`.

    Examples
    --------
    The prototype's actuator forces while accelerating, and at rest at the same pose (the statics):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g, psi = load_ankle("prototype"), np.radians([20.0, 10.0, 0.0])
    >>> moving = solve_inverse_dynamics(g, 1, psi, np.radians([60.0, -30.0, 0.0]), np.radians([200.0, 100.0, 0.0]),
    ...                                 PROTOTYPE_MASSES)
    >>> at_rest = solve_inverse_dynamics(g, 1, psi, np.zeros(3), np.zeros(3), PROTOTYPE_MASSES)
    >>> moving.actuator_forces.round(4).tolist(), at_rest.actuator_forces.round(4).tolist()
    ([0.4839, 0.2597], [0.5716, 0.5657])
    """
    motion = link_motion(geometry, mode, angles, rates, accels, masses, allow_beyond_range)
    return solve_joint_forces(geometry, mode, angles, masses, loads, motion=motion,
                              allow_beyond_range=allow_beyond_range, lock_psi_y=lock_psi_y)  # fmt: skip
