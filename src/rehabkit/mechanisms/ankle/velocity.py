"""Velocity and acceleration of the ankle robot by screw theory (thesis §4.2.2-4.2.3).

The joint screws of each chain (Fig. 4.5, eq. 4.34-4.37) are referred to the
global pole O. Taking Klein forms of the platform twist with the screws
reciprocal to the passive joints gives the input-output equation
``A V_O = B Q'`` (4.44), with ``A = J^T Delta`` for
``J = [$34_1, $34_2, $mod, $1r, $2r, $3r]`` and
``B = diag({$01_1 $34_1}, {$01_2 $34_2}, 1, 1, 1, 1)``. Differentiating the
chain equations gives ``A A_O = B Q'' + C_a`` (4.47), whose complementary term
holds the Lie screws of acceleration (2.10) of each chain.

The angle-rate maps use the rotation order of the inverse kinematics (4.51),
``R_y R_z R_x`` (D5). Everything is SI.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.rotations import angle_rate_map, angular_velocity_map, angular_velocity_map_dot
from rehabkit.core.screws import POLARITY, klein_form, lie_acceleration_screw
from rehabkit.errors import SingularConfigurationError
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_mode, check_pose, check_rates
from rehabkit.mechanisms.ankle.kinematics import (
    ROTATION_ORDER,
    _check_reachable,
    leg_radicands,
    platform_points,
)

__all__ = [
    "ScrewState",
    "screw_state",
    "second_rr_axis",
    "input_output_matrices",
    "inverse_velocity",
    "forward_velocity",
    "passive_joint_rates",
    "complementary_acceleration",
    "inverse_acceleration",
    "forward_acceleration",
]

_K = np.array([0.0, 0.0, 1.0])
_J = np.array([0.0, 1.0, 0.0])


def _unit(v: NDArray) -> NDArray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _line(axis: NDArray, point: NDArray) -> NDArray:
    """Zero-pitch screw ``[s; -s x P]`` (2.6), broadcasting."""
    return np.concatenate([axis, -np.cross(axis, point)], axis=-1)


def second_rr_axis(points: ArrayLike, mode: OperatingMode | int) -> NDArray:
    """Second axis of the RR joint: ``(B2 - B1)/e12`` (mode 1) or ``(B1 + B2)/|B1 + B2|`` (mode 2), thesis §3.3.

    Parameters
    ----------
    points : array_like, shape (..., 2, 3)
        B1, B2 (m).
    mode : OperatingMode or int

    Returns
    -------
    ndarray, shape (..., 3)
        The unit axis ``s``.

    Raises
    ------
    InvalidParameterError
        ``mode`` is not 1 or 2.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> second_rr_axis(g.home_points, 1).round(6).tolist(), second_rr_axis(g.home_points, 2).round(6).tolist()
    ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    """
    pts = np.asarray(points, dtype=float)
    if OperatingMode.parse(mode) is OperatingMode.MODE_1:
        return _unit(pts[..., 1, :] - pts[..., 0, :])
    return _unit(pts[..., 0, :] + pts[..., 1, :])


@dataclass(frozen=True)
class ScrewState:
    """The joint screws of a pose (arrays broadcast over leading pose dimensions).

    Attributes
    ----------
    points : ndarray, shape (..., 2, 3)
        B1, B2 (m).
    q : ndarray, shape (..., 2)
        The slider positions of the pose (m), the minus branch of (4.48)-(4.49).
    chains : ndarray, shape (..., 2, 6, 6)
        Screws ``$01, $12, $23, $34, $45, $56`` of legs 1 and 2 (per-chain numbering of §4.2.2,
        eqs. (4.34)-(4.37), Fig. 4.5), referred to O.
    rr : ndarray, shape (..., 2, 6)
        The RR joint's ``[j; 0]`` and ``[s; 0]``.
    mode_screw : ndarray, shape (..., 6)
        ``$mod = [s; s x c j]``.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> state = screw_state(load_ankle("prototype"), 1, np.radians([20.0, 10.0, 0.0]))
    >>> state.chains.shape, state.rr.shape, (state.q * 1e3).round(4).tolist()
    ((2, 6, 6), (2, 6), [-22.0909, -58.5168])
    """

    points: NDArray
    q: NDArray
    chains: NDArray
    rr: NDArray
    mode_screw: NDArray


def screw_state(
    geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike, allow_beyond_range: bool = False
) -> ScrewState:
    """Joint screws of both legs and of the RR chain at platform angles ``angles`` (rad), thesis §4.2.2.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad).
    allow_beyond_range : bool
        Skip the range-of-motion check.

    Returns
    -------
    ScrewState

    Raises
    ------
    InvalidParameterError, LimitExceededError, UnreachablePoseError
        As :func:`~rehabkit.mechanisms.ankle.kinematics.solve_inverse_kinematics`.

    Examples
    --------
    The rod of leg 1 at the prototype's home, ``$34 = [u1; B1 x u1]`` (direction, then moment about O):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> state = screw_state(load_ankle("prototype"), 1, [0.0, 0.0, 0.0])
    >>> state.chains[0, 3].round(6).tolist()
    [0.273207, 0.487622, 0.829206, -0.079277, 0.093417, -0.028814]
    """
    m = check_mode(geometry, mode)
    a = check_pose(geometry, m, angles, allow_beyond_range)
    pts = platform_points(geometry, a)
    radicand = leg_radicands(geometry, pts)
    _check_reachable(radicand, a)
    q = pts[..., :, 2] - np.sqrt(radicand)  # the IK's minus branch (4.48)-(4.49)
    guide = geometry.guide_points(q)  # A_i
    u = (pts - guide) / geometry.rod_lengths[:, None]  # $34 direction, along the rod
    k = np.broadcast_to(_K, u.shape)
    s23 = _unit(np.cross(u, k))
    s56 = _unit(np.cross(u, s23))
    chains = np.stack(
        [
            np.concatenate([np.zeros_like(k), k], axis=-1),  # $01 = [0; k], prismatic
            _line(k, guide),  # $12
            _line(s23, guide),  # $23
            _line(u, pts),  # $34
            _line(s23, pts),  # $45
            _line(s56, pts),  # $56
        ],
        axis=-2,
    )
    s = second_rr_axis(pts, m)
    zero = np.zeros_like(s)
    rr = np.stack(
        [np.concatenate([np.broadcast_to(_J, s.shape), zero], axis=-1), np.concatenate([s, zero], axis=-1)], axis=-2
    )
    mode_screw = np.concatenate([s, np.cross(s, geometry.c * np.broadcast_to(_J, s.shape))], axis=-1)
    return ScrewState(points=pts, q=q, chains=chains, rr=rr, mode_screw=mode_screw)


def input_output_matrices(state: ScrewState) -> tuple[NDArray, NDArray]:
    """``A = J^T Delta`` and ``B`` of the input-output equation ``A V_O = B Q'``, eq. (4.44) of the ankle thesis.

    ``J = [$34_1, $34_2, $mod, $1r, $2r, $3r]`` and ``B = diag({$01_1 $34_1}, {$01_2 $34_2}, 1, 1, 1, 1)``.

    Parameters
    ----------
    state : ScrewState

    Returns
    -------
    A, B : ndarray, shape (..., 6, 6)
        ``det A`` is in m^3 (three moment rows); ``B``'s first two entries are the rods' cosines
        to their guides, ``u_iz``.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> a, b = input_output_matrices(screw_state(load_ankle("prototype"), 1, np.radians([20.0, 10.0, 0.0])))
    >>> round(float(np.linalg.det(a)) * 1e9, 3), np.diag(b).round(6).tolist()  # det A in mm^3
    (1678055.316, [0.887408, 0.964611, 1.0, 1.0, 1.0, 1.0])
    """
    shape = state.mode_screw.shape[:-1]
    j = np.empty(shape + (6, 6))
    j[..., :, 0] = state.chains[..., 0, 3, :]
    j[..., :, 1] = state.chains[..., 1, 3, :]
    j[..., :, 2] = state.mode_screw
    j[..., :, 3:] = 0.0
    j[..., 0, 3] = j[..., 1, 4] = j[..., 2, 5] = 1.0  # $1r, $2r, $3r = [i; 0], [j; 0], [k; 0]
    a = np.swapaxes(j, -1, -2) @ POLARITY
    b = np.zeros(shape + (6, 6))
    b[..., 0, 0] = klein_form(state.chains[..., 0, 0, :], state.chains[..., 0, 3, :])
    b[..., 1, 1] = klein_form(state.chains[..., 1, 0, :], state.chains[..., 1, 3, :])
    b[..., 2, 2] = b[..., 3, 3] = b[..., 4, 4] = b[..., 5, 5] = 1.0
    return a, b


def _twist(geometry: AnkleGeometry, mode: OperatingMode, angles: NDArray, rates: NDArray) -> NDArray:
    omega = np.einsum("...ij,...j->...i", angular_velocity_map(angles, ROTATION_ORDER), rates)
    return np.concatenate([omega, np.zeros_like(omega)], axis=-1)


def inverse_velocity(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    angles: ArrayLike,
    rates: ArrayLike,
    allow_beyond_range: bool = False,
) -> NDArray:
    """Slider rates ``q'`` (m/s) from angle rates (rad/s): ``Q' = B^-1 A V_O``, eq. (4.53) of the ankle thesis.

    ``V_O = [omega; 0]`` with ``omega = T^omega psi'`` (4.66), in the rotation order of the inverse
    kinematics (D5).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles, rates : array_like, shape (..., 3)
        Platform angles (rad) and their rates (rad/s).
    allow_beyond_range : bool
        Skip the range-of-motion check of ``angles``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(q1', q2')`` (m/s).

    Raises
    ------
    InvalidParameterError, LimitExceededError, UnreachablePoseError
        As :func:`~rehabkit.mechanisms.ankle.kinematics.solve_inverse_kinematics`.

    Examples
    --------
    The same numbers as the derivative route (``docs/ankle-kinematics.md``):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> qd = inverse_velocity(load_ankle("prototype"), 1, np.radians([20.0, 10.0, 0.0]), np.radians([100.0, 50.0, 0.0]))
    >>> (qd * 1e3).round(6).tolist()  # mm/s
    [-76.849886, -245.956079]
    """
    m = check_mode(geometry, mode)
    state = screw_state(geometry, m, angles, allow_beyond_range)
    ad = check_rates(m, rates)
    a, b = input_output_matrices(state)
    av = np.einsum("...ij,...j->...i", a, _twist(geometry, m, np.asarray(angles, float), ad))
    return av[..., :2] / np.stack([b[..., 0, 0], b[..., 1, 1]], axis=-1)


def forward_velocity(
    geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike, q_rates: ArrayLike
) -> tuple[NDArray, NDArray]:
    """Platform twist and angle rates from slider rates: ``V_O = A^-1 B Q'``, eq. (4.44) solved for ``V_O``.

    The angle rates are ``psi' = T^psi omega`` (4.68).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (..., 3)
        The current platform angles (rad); not checked against the range of motion.
    q_rates : array_like, shape (..., 2)
        ``(q1', q2')`` (m/s).

    Returns
    -------
    twist : ndarray, shape (..., 6)
        ``V_O = [omega; 0]`` (rad/s; the point of the platform at O does not move).
    angle_rates : ndarray, shape (..., 3)
        ``psi'`` (rad/s).

    Raises
    ------
    SingularConfigurationError
        ``A`` is singular (type-2 singularity).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> psi = np.radians([20.0, 10.0, 0.0])
    >>> twist, rates = forward_velocity(g, 1, psi, inverse_velocity(g, 1, psi, np.radians([100.0, 50.0, 0.0])))
    >>> (np.degrees(rates).round(6) + 0.0).tolist()
    [100.0, 50.0, 0.0]
    """
    m = check_mode(geometry, mode)
    state = screw_state(geometry, m, angles, allow_beyond_range=True)
    a, b = input_output_matrices(state)
    qd = np.zeros(np.shape(q_rates)[:-1] + (6,))
    qd[..., :2] = q_rates
    _check_nonsingular(a)
    twist = np.linalg.solve(a, (b @ qd[..., None])[..., 0])
    rates = np.einsum("...ij,...j->...i", angle_rate_map(angles, ROTATION_ORDER), twist[..., :3])
    return twist, rates


def _check_nonsingular(a: NDArray) -> None:
    sv = np.linalg.svd(a, compute_uv=False)
    ratio = sv[..., -1] / sv[..., 0]
    if np.any(ratio < 1e-12):
        raise SingularConfigurationError(
            f"matrix A of (4.44) is singular (type-2 singularity): reciprocal condition {float(np.min(ratio)):.3g}, "
            "limit 1e-12"
        )


def passive_joint_rates(state: ScrewState, twist: ArrayLike) -> tuple[NDArray, NDArray]:
    """Joint rates of each chain: ``Omega_i = J_i^-1 V_O``, eq. (4.46) of the ankle thesis.

    Parameters
    ----------
    state : ScrewState
    twist : array_like, shape (..., 6)
        The platform's ``V_O``.

    Returns
    -------
    legs : ndarray, shape (..., 2, 6)
        For each leg the rates of ``$01..$56`` (the first is ``q_i'``, m/s; the others rad/s).
    rr : ndarray, shape (..., 2)
        The RR joint's two rates (rad/s), found by least squares on the primary parts (exact: the
        platform's angular velocity lies in the plane of the two axes).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> psi = np.radians([20.0, 10.0, 0.0])
    >>> twist, _ = forward_velocity(g, 1, psi, inverse_velocity(g, 1, psi, np.radians([100.0, 50.0, 0.0])))
    >>> legs, rr = passive_joint_rates(screw_state(g, 1, psi), twist)
    >>> (legs[:, 0] * 1e3).round(6).tolist(), np.degrees(rr).round(4).tolist()  # q' (mm/s); psi_y', psi_x'
    ([-76.849886, -245.956079], [50.0, 100.0])
    """
    v = np.asarray(twist, dtype=float)
    jac = np.swapaxes(state.chains, -1, -2)  # columns are screws
    legs = np.linalg.solve(jac, np.broadcast_to(v[..., None, :], jac.shape[:-1])[..., None])[..., 0]
    axes = np.swapaxes(state.rr[..., :, :3], -1, -2)  # (..., 3, 2)
    normal = np.swapaxes(axes, -1, -2) @ axes
    rr = np.linalg.solve(normal, (np.swapaxes(axes, -1, -2) @ v[..., :3, None]))[..., 0]
    return legs, rr


def complementary_acceleration(state: ScrewState, twist: ArrayLike) -> NDArray:
    """``C_a`` of (4.47): ``[{$L1 $34_1}, {$L2 $34_2}, {$L3 $mod}, 0, 0, 0]``.

    The Lie screws are (2.10), one Lie product per joint pair j < k of each
    chain (D7); for the RR chain ``$L3 = [w1 j, w2 s]`` (D7, the thesis uses
    $mod as if it were a joint screw).

    Parameters
    ----------
    state : ScrewState
    twist : array_like, shape (..., 6)
        The platform's ``V_O``.

    Returns
    -------
    ndarray, shape (..., 6)
        ``C_a`` (m/s^2 in the first two entries).

    Examples
    --------
    Mode 1 at (20, 10) deg with rates (60, -30) deg/s (``docs/ankle-kinematics.md``):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.core.rotations import angular_velocity_map
    >>> psi = np.radians([20.0, 10.0, 0.0])
    >>> twist = np.concatenate([angular_velocity_map(psi) @ np.radians([60.0, -30.0, 0.0]), np.zeros(3)])
    >>> (complementary_acceleration(screw_state(load_ankle("prototype"), 1, psi), twist) * 1e3).round(6).tolist()
    [-34.370994, 31.068957, 55.077922, 0.0, 0.0, 0.0]
    """
    legs, rr = passive_joint_rates(state, twist)
    lie_legs = lie_acceleration_screw(legs, state.chains)  # (..., 2, 6)
    lie_rr = lie_acceleration_screw(rr, state.rr)  # (..., 6)
    out = np.zeros(np.shape(state.mode_screw)[:-1] + (6,))
    out[..., 0] = klein_form(lie_legs[..., 0, :], state.chains[..., 0, 3, :])
    out[..., 1] = klein_form(lie_legs[..., 1, :], state.chains[..., 1, 3, :])
    out[..., 2] = klein_form(lie_rr, state.mode_screw)
    return out


def _acceleration_state(geometry, m, angles, rates, accels):
    a_ = np.asarray(angles, dtype=float)
    rd = check_rates(m, rates)
    rdd = check_rates(m, accels, order=2)
    alpha = np.einsum("...ij,...j->...i", angular_velocity_map_dot(a_, rd, ROTATION_ORDER), rd) + np.einsum(
        "...ij,...j->...i", angular_velocity_map(a_, ROTATION_ORDER), rdd
    )
    return np.concatenate([alpha, np.zeros_like(alpha)], axis=-1)


def inverse_acceleration(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    angles: ArrayLike,
    rates: ArrayLike,
    accels: ArrayLike,
    allow_beyond_range: bool = False,
) -> NDArray:
    """Slider accelerations ``q''`` (m/s^2): ``Q'' = B^-1 (A A_O - C_a)``, eq. (4.59) of the ankle thesis.

    ``A_O = [alpha; 0]`` with ``alpha = T^alpha psi' + T^omega psi''`` (4.67).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles, rates, accels : array_like, shape (..., 3)
        Platform angles (rad), rates (rad/s) and accelerations (rad/s^2).
    allow_beyond_range : bool
        Skip the range-of-motion check of ``angles``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(q1'', q2'')`` (m/s^2).

    Raises
    ------
    InvalidParameterError, LimitExceededError, UnreachablePoseError
        As :func:`~rehabkit.mechanisms.ankle.kinematics.solve_inverse_kinematics`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> qdd = inverse_acceleration(load_ankle("prototype"), 1, np.radians([20.0, 10.0, 0.0]),
    ...                            np.radians([60.0, -30.0, 0.0]), np.radians([200.0, 100.0, 0.0]))
    >>> (qdd * 1e3).round(4).tolist()  # mm/s^2
    [-114.4614, -526.7345]
    """
    m = check_mode(geometry, mode)
    state = screw_state(geometry, m, angles, allow_beyond_range)
    twist = _twist(geometry, m, np.asarray(angles, float), check_rates(m, rates))
    acc = _acceleration_state(geometry, m, angles, rates, accels)
    a, b = input_output_matrices(state)
    rhs = np.einsum("...ij,...j->...i", a, acc) - complementary_acceleration(state, twist)
    return rhs[..., :2] / np.stack([b[..., 0, 0], b[..., 1, 1]], axis=-1)


def forward_acceleration(
    geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike, rates: ArrayLike, q_accels: ArrayLike
) -> NDArray:
    """Platform angular acceleration from slider accelerations: ``A_O = A^-1 (B Q'' + C_a)``.

    Eq. (4.47) of the ankle thesis solved for ``A_O``.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles, rates : array_like, shape (..., 3)
        The current platform angles (rad) and angle rates (rad/s).
    q_accels : array_like, shape (..., 2)
        ``(q1'', q2'')`` (m/s^2).

    Returns
    -------
    ndarray, shape (..., 6)
        The reduced acceleration state ``A_O = [alpha; 0]`` (rad/s^2).

    Raises
    ------
    SingularConfigurationError
        ``A`` is singular (type-2 singularity).

    Examples
    --------
    Back from the slider accelerations of :func:`inverse_acceleration` to ``alpha``:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> psi, rates = np.radians([20.0, 10.0, 0.0]), np.radians([60.0, -30.0, 0.0])
    >>> qdd = inverse_acceleration(g, 1, psi, rates, np.radians([200.0, 100.0, 0.0]))
    >>> forward_acceleration(g, 1, psi, rates, qdd).round(6).tolist()
    [3.532841, 1.745329, -0.066165, 0.0, 0.0, 0.0]
    """
    m = check_mode(geometry, mode)
    state = screw_state(geometry, m, angles, allow_beyond_range=True)
    twist = _twist(geometry, m, np.asarray(angles, float), check_rates(m, rates))
    a, b = input_output_matrices(state)
    _check_nonsingular(a)
    qdd = np.zeros(np.shape(q_accels)[:-1] + (6,))
    qdd[..., :2] = q_accels
    rhs = (b @ qdd[..., None])[..., 0] + complementary_acceleration(state, twist)
    return np.linalg.solve(a, rhs)
