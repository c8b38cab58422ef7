"""Elementary rotations, their time derivatives and the angle-rate maps.

Angles are in radians. Every function broadcasts over leading dimensions:
scalar angles give a ``(3, 3)`` matrix, an array of shape ``(n,)`` gives
``(n, 3, 3)``.

A rotation built from three elementary rotations is named by its *order*, the
axes read left to right in the matrix product: ``order="yzx"`` is
``R = R_y(psi_y) R_z(psi_z) R_x(psi_x)``, eq. (4.51) of the ankle thesis.
Angle vectors are always ordered ``(psi_x, psi_y, psi_z)`` whatever the order.

The ankle thesis's angular-velocity map (4.65)-(4.66) belongs to the order
``"yxz"`` while its inverse kinematics (4.51) uses ``"yzx"``; within each of the
robot's operating modes one angle is zero and the two coincide. Use the same
order for both (``docs/deviations.md``, D5).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "rot_x_dot",
    "rot_y_dot",
    "rot_z_dot",
    "rot_x_ddot",
    "rot_y_ddot",
    "rot_z_ddot",
    "rotation_from_angles",
    "rotation_dot_from_angles",
    "rotation_ddot_from_angles",
    "angular_velocity_map",
    "angular_velocity_map_dot",
    "angle_rate_map",
    "angle_rate_map_dot",
    "angular_velocity_from_rotation_rate",
    "check_rotation_order",
]

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def _stack(entries: list[list[NDArray]], shape: tuple[int, ...]) -> NDArray:
    out = np.empty(shape + (3, 3))
    for i in range(3):
        for j in range(3):
            out[..., i, j] = entries[i][j]
    return out


def _elementary(axis: str, c: NDArray, s: NDArray, one: NDArray, zero: NDArray) -> NDArray:
    """Assemble the matrix pattern of an elementary rotation from c, s, 1, 0 fields."""
    shape = np.shape(c)
    if axis == "x":
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == "y":
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return _stack(rows, shape)


def _rot(axis: str, theta: ArrayLike) -> NDArray:
    t = np.asarray(theta, dtype=float)
    return _elementary(axis, np.cos(t), np.sin(t), np.ones_like(t), np.zeros_like(t))


def _rot_dot(axis: str, theta: ArrayLike, theta_dot: ArrayLike) -> NDArray:
    t, td = np.broadcast_arrays(np.asarray(theta, float), np.asarray(theta_dot, float))
    # d/dt cos = -td sin, d/dt sin = td cos, the constant 1 differentiates to 0.
    return _elementary(axis, -td * np.sin(t), td * np.cos(t), np.zeros_like(t), np.zeros_like(t))


def _rot_ddot(axis: str, theta: ArrayLike, theta_dot: ArrayLike, theta_ddot: ArrayLike) -> NDArray:
    t, td, tdd = np.broadcast_arrays(
        np.asarray(theta, float), np.asarray(theta_dot, float), np.asarray(theta_ddot, float)
    )
    c, s = np.cos(t), np.sin(t)
    cdd = -(td**2) * c - tdd * s
    sdd = tdd * c - td**2 * s
    return _elementary(axis, cdd, sdd, np.zeros_like(t), np.zeros_like(t))


def rot_x(theta: ArrayLike) -> NDArray:
    """Rotation about X, eq. (4.52) of the ankle thesis."""
    return _rot("x", theta)


def rot_y(theta: ArrayLike) -> NDArray:
    """Rotation about Y, eq. (4.52) of the ankle thesis."""
    return _rot("y", theta)


def rot_z(theta: ArrayLike) -> NDArray:
    """Rotation about Z, eq. (4.52) of the ankle thesis."""
    return _rot("z", theta)


def rot_x_dot(theta: ArrayLike, theta_dot: ArrayLike) -> NDArray:
    """Time derivative of :func:`rot_x`, eq. (4.58)."""
    return _rot_dot("x", theta, theta_dot)


def rot_y_dot(theta: ArrayLike, theta_dot: ArrayLike) -> NDArray:
    """Time derivative of :func:`rot_y`, eq. (4.58)."""
    return _rot_dot("y", theta, theta_dot)


def rot_z_dot(theta: ArrayLike, theta_dot: ArrayLike) -> NDArray:
    """Time derivative of :func:`rot_z`, eq. (4.58)."""
    return _rot_dot("z", theta, theta_dot)


def rot_x_ddot(theta: ArrayLike, theta_dot: ArrayLike, theta_ddot: ArrayLike) -> NDArray:
    """Second time derivative of :func:`rot_x`, eq. (4.64) with its (3,2) entry corrected."""
    return _rot_ddot("x", theta, theta_dot, theta_ddot)


def rot_y_ddot(theta: ArrayLike, theta_dot: ArrayLike, theta_ddot: ArrayLike) -> NDArray:
    """Second time derivative of :func:`rot_y`, eq. (4.64) with its (1,3) entry corrected."""
    return _rot_ddot("y", theta, theta_dot, theta_ddot)


def rot_z_ddot(theta: ArrayLike, theta_dot: ArrayLike, theta_ddot: ArrayLike) -> NDArray:
    """Second time derivative of :func:`rot_z`, eq. (4.64) with its (2,1) entry corrected."""
    return _rot_ddot("z", theta, theta_dot, theta_ddot)


def check_rotation_order(order: str) -> str:
    """Return ``order`` if it names three distinct axes, such as ``"yzx"``."""
    if not isinstance(order, str) or len(order) != 3 or sorted(order) != ["x", "y", "z"]:
        raise ValueError(f"rotation order must be a permutation of 'xyz', got {order!r}")
    return order


def _angles(angles: ArrayLike) -> NDArray:
    a = np.asarray(angles, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"angles must have a last dimension of 3 (psi_x, psi_y, psi_z), got shape {a.shape}")
    return a


def _factors(angles: NDArray, rates: NDArray | None, accels: NDArray | None, order: str):
    """The three elementary factors of ``order`` and their first and second derivatives."""
    rot = []
    for axis in order:
        k = _AXIS_INDEX[axis]
        r = _rot(axis, angles[..., k])
        rd = None if rates is None else _rot_dot(axis, angles[..., k], rates[..., k])
        rdd = None if accels is None else _rot_ddot(axis, angles[..., k], rates[..., k], accels[..., k])
        rot.append((r, rd, rdd))
    return rot


def rotation_from_angles(angles: ArrayLike, order: str = "yzx") -> NDArray:
    """Rotation matrix ``R = R_a R_b R_c`` for ``order = "abc"``; ``"yzx"`` is eq. (4.51)."""
    a = _angles(angles)
    (r1, _, _), (r2, _, _), (r3, _, _) = _factors(a, None, None, check_rotation_order(order))
    return r1 @ r2 @ r3


def rotation_dot_from_angles(angles: ArrayLike, rates: ArrayLike, order: str = "yzx") -> NDArray:
    """Time derivative of :func:`rotation_from_angles` by the product rule, eq. (4.57)."""
    a = _angles(angles)
    ad = np.broadcast_to(_angles(rates), a.shape)
    (r1, d1, _), (r2, d2, _), (r3, d3, _) = _factors(a, ad, None, check_rotation_order(order))
    return d1 @ r2 @ r3 + r1 @ d2 @ r3 + r1 @ r2 @ d3


def rotation_ddot_from_angles(angles: ArrayLike, rates: ArrayLike, accels: ArrayLike, order: str = "yzx") -> NDArray:
    """Second time derivative of :func:`rotation_from_angles`, eq. (4.63).

    The nine terms of (4.63) equal ``R1''R2R3 + R1R2''R3 + R1R2R3''`` plus twice
    the three mixed first-derivative products, which is what is computed here.
    """
    a = _angles(angles)
    ad = np.broadcast_to(_angles(rates), a.shape)
    add = np.broadcast_to(_angles(accels), a.shape)
    (r1, d1, dd1), (r2, d2, dd2), (r3, d3, dd3) = _factors(a, ad, add, check_rotation_order(order))
    return dd1 @ r2 @ r3 + r1 @ dd2 @ r3 + r1 @ r2 @ dd3 + 2.0 * (d1 @ d2 @ r3 + d1 @ r2 @ d3 + r1 @ d2 @ d3)


def _unit(axis: str, shape: tuple[int, ...]) -> NDArray:
    e = np.zeros(shape + (3,))
    e[..., _AXIS_INDEX[axis]] = 1.0
    return e


def angular_velocity_map(angles: ArrayLike, order: str = "yzx") -> NDArray:
    """The map ``T^omega`` with ``omega = T^omega @ psi_dot``, eqs. (4.65)-(4.66).

    For ``R = R_a R_b R_c`` the spatial angular velocity is
    ``omega = e_a psi_a' + R_a e_b psi_b' + R_a R_b e_c psi_c'``; the columns of the
    returned matrix are ordered ``(psi_x', psi_y', psi_z')``. ``order="yxz"``
    gives the matrix printed in (4.66); ``"yzx"`` is the one consistent with the
    inverse kinematics (4.51).
    """
    a = _angles(angles)
    order = check_rotation_order(order)
    (r1, _, _), (r2, _, _), _ = _factors(a, None, None, order)
    shape = a.shape[:-1]
    cols = [
        _unit(order[0], shape),
        np.einsum("...ij,...j->...i", r1, _unit(order[1], shape)),
        np.einsum("...ij,...j->...i", r1 @ r2, _unit(order[2], shape)),
    ]
    out = np.empty(shape + (3, 3))
    for col, axis in zip(cols, order):
        out[..., :, _AXIS_INDEX[axis]] = col
    return out


def angular_velocity_map_dot(angles: ArrayLike, rates: ArrayLike, order: str = "yzx") -> NDArray:
    """``T^alpha = d/dt T^omega``, so that ``alpha = T^alpha psi' + T^omega psi''`` (4.67)."""
    a = _angles(angles)
    ad = np.broadcast_to(_angles(rates), a.shape)
    order = check_rotation_order(order)
    (r1, d1, _), (r2, d2, _), _ = _factors(a, ad, None, order)
    shape = a.shape[:-1]
    cols = [
        np.zeros(shape + (3,)),
        np.einsum("...ij,...j->...i", d1, _unit(order[1], shape)),
        np.einsum("...ij,...j->...i", d1 @ r2 + r1 @ d2, _unit(order[2], shape)),
    ]
    out = np.empty(shape + (3, 3))
    for col, axis in zip(cols, order):
        out[..., :, _AXIS_INDEX[axis]] = col
    return out


def angle_rate_map(angles: ArrayLike, order: str = "yzx") -> NDArray:
    """``T^psi = (T^omega)^-1`` with ``psi' = T^psi omega``, eq. (4.68).

    Singular where the middle rotation of ``order`` reaches +-90 degrees (for
    ``"yxz"``, at psi_x = +-90 degrees, far outside the ankle's range).
    """
    return np.linalg.inv(angular_velocity_map(angles, order))


def angle_rate_map_dot(angles: ArrayLike, rates: ArrayLike, order: str = "yzx") -> NDArray:
    """``^alpha T^psi = d/dt T^psi = -T^psi T^alpha T^psi``.

    With it, ``psi'' = ^alpha T^psi omega + T^psi alpha``: eq. (4.69) with the
    ``omega`` that the thesis prints as ``omega-dot`` (D6).
    """
    t_psi = angle_rate_map(angles, order)
    return -t_psi @ angular_velocity_map_dot(angles, rates, order) @ t_psi


def angular_velocity_from_rotation_rate(rotation: ArrayLike, rotation_dot: ArrayLike) -> NDArray:
    """Spatial angular velocity ``omega`` from ``[omega]x = R' R^T``."""
    w = np.asarray(rotation_dot) @ np.swapaxes(np.asarray(rotation), -1, -2)
    return 0.5 * np.stack(
        [w[..., 2, 1] - w[..., 1, 2], w[..., 0, 2] - w[..., 2, 0], w[..., 1, 0] - w[..., 0, 1]], axis=-1
    )
