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
    """Rotation about X, eq. (4.52) of the ankle thesis; (3.2.12) of the shoulder thesis.

    Parameters
    ----------
    theta : array_like
        Angle(s) (rad), shape ``(...)``.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> rot_x(np.pi / 2).round(6).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    >>> rot_x(np.zeros(4)).shape
    (4, 3, 3)
    """
    return _rot("x", theta)


def rot_y(theta: ArrayLike) -> NDArray:
    """Rotation about Y, eq. (4.52) of the ankle thesis; (3.2.11) of the shoulder thesis.

    Parameters
    ----------
    theta : array_like
        Angle(s) (rad), shape ``(...)``.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> rot_y(np.pi / 2).round(6).tolist()
    [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    """
    return _rot("y", theta)


def rot_z(theta: ArrayLike) -> NDArray:
    """Rotation about Z, eq. (4.52) of the ankle thesis; (3.2.10) of the shoulder thesis.

    Parameters
    ----------
    theta : array_like
        Angle(s) (rad), shape ``(...)``.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> rot_z(np.pi / 2).round(6).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    return _rot("z", theta)


def rot_x_dot(theta: ArrayLike, theta_dot: ArrayLike) -> NDArray:
    """Time derivative of :func:`rot_x`, eq. (4.58) of the ankle thesis.

    Parameters
    ----------
    theta, theta_dot : array_like
        Angle(s) (rad) and rate(s) (rad/s), broadcast together.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> (rot_x_dot(0.0, 2.0) + 0.0).tolist()
    [[0.0, 0.0, 0.0], [0.0, 0.0, -2.0], [0.0, 2.0, 0.0]]
    """
    return _rot_dot("x", theta, theta_dot)


def rot_y_dot(theta: ArrayLike, theta_dot: ArrayLike) -> NDArray:
    """Time derivative of :func:`rot_y`, eq. (4.58) of the ankle thesis.

    Parameters
    ----------
    theta, theta_dot : array_like
        Angle(s) (rad) and rate(s) (rad/s), broadcast together.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> (rot_y_dot(0.0, 2.0) + 0.0).tolist()
    [[0.0, 0.0, 2.0], [0.0, 0.0, 0.0], [-2.0, 0.0, 0.0]]
    """
    return _rot_dot("y", theta, theta_dot)


def rot_z_dot(theta: ArrayLike, theta_dot: ArrayLike) -> NDArray:
    """Time derivative of :func:`rot_z`, eq. (4.58) of the ankle thesis.

    Parameters
    ----------
    theta, theta_dot : array_like
        Angle(s) (rad) and rate(s) (rad/s), broadcast together.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> (rot_z_dot(0.0, 2.0) + 0.0).tolist()
    [[0.0, -2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    """
    return _rot_dot("z", theta, theta_dot)


def rot_x_ddot(theta: ArrayLike, theta_dot: ArrayLike, theta_ddot: ArrayLike) -> NDArray:
    """Second time derivative of :func:`rot_x`, eq. (4.64) of the ankle thesis with its (3,2) entry corrected.

    The thesis prints ``psi' cos psi - psi'^2 sin psi`` in that entry, where ``psi''`` belongs
    (deviation D3 of ``docs/deviations.md``).

    Parameters
    ----------
    theta, theta_dot, theta_ddot : array_like
        Angle(s) (rad), rate(s) (rad/s) and acceleration(s) (rad/s^2), broadcast together.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> (rot_x_ddot(0.0, 1.0, 2.0) + 0.0).tolist()
    [[0.0, 0.0, 0.0], [0.0, -1.0, -2.0], [0.0, 2.0, -1.0]]
    """
    return _rot_ddot("x", theta, theta_dot, theta_ddot)


def rot_y_ddot(theta: ArrayLike, theta_dot: ArrayLike, theta_ddot: ArrayLike) -> NDArray:
    """Second time derivative of :func:`rot_y`, eq. (4.64) of the ankle thesis with its (1,3) entry corrected.

    The thesis prints ``psi' cos psi - psi'^2 sin psi`` in that entry, where ``psi''`` belongs
    (deviation D3 of ``docs/deviations.md``).

    Parameters
    ----------
    theta, theta_dot, theta_ddot : array_like
        Angle(s) (rad), rate(s) (rad/s) and acceleration(s) (rad/s^2), broadcast together.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> (rot_y_ddot(0.0, 1.0, 2.0) + 0.0).tolist()
    [[-1.0, 0.0, 2.0], [0.0, 0.0, 0.0], [-2.0, 0.0, -1.0]]
    """
    return _rot_ddot("y", theta, theta_dot, theta_ddot)


def rot_z_ddot(theta: ArrayLike, theta_dot: ArrayLike, theta_ddot: ArrayLike) -> NDArray:
    """Second time derivative of :func:`rot_z`, eq. (4.64) of the ankle thesis with its (2,1) entry corrected.

    The thesis prints ``psi' cos psi - psi'^2 sin psi`` in that entry, where ``psi''`` belongs
    (deviation D3 of ``docs/deviations.md``).

    Parameters
    ----------
    theta, theta_dot, theta_ddot : array_like
        Angle(s) (rad), rate(s) (rad/s) and acceleration(s) (rad/s^2), broadcast together.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> (rot_z_ddot(0.0, 1.0, 2.0) + 0.0).tolist()
    [[-1.0, -2.0, 0.0], [2.0, -1.0, 0.0], [0.0, 0.0, 0.0]]
    """
    return _rot_ddot("z", theta, theta_dot, theta_ddot)


def check_rotation_order(order: str) -> str:
    """Return ``order`` if it names three distinct axes, such as ``"yzx"``.

    Parameters
    ----------
    order : str
        A permutation of ``"xyz"``: the axes of ``R = R_a R_b R_c`` read left to right.

    Returns
    -------
    str
        ``order``.

    Raises
    ------
    ValueError
        ``order`` is not a permutation of ``"xyz"``.

    Examples
    --------
    >>> check_rotation_order("yzx")
    'yzx'
    >>> check_rotation_order("xxy")
    Traceback (most recent call last):
    ...
    ValueError: rotation order must be a permutation of 'xyz', got 'xxy'
    """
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
    """Rotation matrix ``R = R_a R_b R_c`` for ``order = "abc"``; ``"yzx"`` is eq. (4.51) of the ankle thesis.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad), in this order whatever ``order`` is.
    order : str
        The axes of the product, left to right (:func:`check_rotation_order`).

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        ``angles`` does not end in 3, or ``order`` is not a permutation of ``"xyz"``.

    Examples
    --------
    >>> angles = [0.1, 0.2, 0.3]
    >>> bool(np.allclose(rotation_from_angles(angles), rot_y(0.2) @ rot_z(0.3) @ rot_x(0.1)))
    True
    >>> rotation_from_angles(np.radians([20.0, 10.0, 0.0])).round(6).tolist()
    [[0.984808, 0.059391, 0.163176], [0.0, 0.939693, -0.34202], [-0.173648, 0.336824, 0.925417]]
    """
    a = _angles(angles)
    (r1, _, _), (r2, _, _), (r3, _, _) = _factors(a, None, None, check_rotation_order(order))
    return r1 @ r2 @ r3


def rotation_dot_from_angles(angles: ArrayLike, rates: ArrayLike, order: str = "yzx") -> NDArray:
    """Time derivative of :func:`rotation_from_angles` by the product rule, eq. (4.57) of the ankle thesis.

    Parameters
    ----------
    angles, rates : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad) and their rates (rad/s).
    order : str
        The axes of the product, left to right.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        ``angles`` or ``rates`` does not end in 3, or ``order`` is not a permutation of ``"xyz"``.

    Examples
    --------
    >>> rotation_dot_from_angles([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]).tolist()
    [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    """
    a = _angles(angles)
    ad = np.broadcast_to(_angles(rates), a.shape)
    (r1, d1, _), (r2, d2, _), (r3, d3, _) = _factors(a, ad, None, check_rotation_order(order))
    return d1 @ r2 @ r3 + r1 @ d2 @ r3 + r1 @ r2 @ d3


def rotation_ddot_from_angles(angles: ArrayLike, rates: ArrayLike, accels: ArrayLike, order: str = "yzx") -> NDArray:
    """Second time derivative of :func:`rotation_from_angles`, eq. (4.63) of the ankle thesis.

    The nine terms of (4.63) equal ``R1''R2R3 + R1R2''R3 + R1R2R3''`` plus twice
    the three mixed first-derivative products, which is what is computed here.

    Parameters
    ----------
    angles, rates, accels : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad), their rates (rad/s) and accelerations (rad/s^2).
    order : str
        The axes of the product, left to right.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        An argument does not end in 3, or ``order`` is not a permutation of ``"xyz"``.

    Examples
    --------
    >>> (rotation_ddot_from_angles([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]) + 0.0).tolist()
    [[0.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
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
    """The map ``T^omega`` with ``omega = T^omega @ psi_dot``, eqs. (4.65)-(4.66) of the ankle thesis.

    For ``R = R_a R_b R_c`` the spatial angular velocity is
    ``omega = e_a psi_a' + R_a e_b psi_b' + R_a R_b e_c psi_c'``; the columns of the
    returned matrix are ordered ``(psi_x', psi_y', psi_z')``. ``order="yxz"``
    gives the matrix printed in (4.66); ``"yzx"`` is the one consistent with the
    inverse kinematics (4.51) (deviation D5).

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad).
    order : str
        The axes of the product, left to right.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        ``angles`` does not end in 3, or ``order`` is not a permutation of ``"xyz"``.

    Examples
    --------
    With psi_y = 0.3 rad, a unit rate of psi_x turns the platform about ``R_y x``:

    >>> (angular_velocity_map([0.2, 0.3, 0.0]) @ [1.0, 0.0, 0.0]).round(6).tolist()
    [0.955336, 0.0, -0.29552]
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
    """``T^alpha = d/dt T^omega``, so that ``alpha = T^alpha psi' + T^omega psi''``, eq. (4.67) of the ankle thesis.

    Parameters
    ----------
    angles, rates : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad) and their rates (rad/s).
    order : str
        The axes of the product, left to right.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        ``angles`` or ``rates`` does not end in 3, or ``order`` is not a permutation of ``"xyz"``.

    Examples
    --------
    >>> (angular_velocity_map_dot([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]) + 0.0).tolist()
    [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]
    """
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
    """``T^psi = (T^omega)^-1`` with ``psi' = T^psi omega``, eq. (4.68) of the ankle thesis.

    Singular where the middle rotation of ``order`` reaches +-90 degrees (for
    ``"yxz"``, at psi_x = +-90 degrees, far outside the ankle's range).

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad).
    order : str
        The axes of the product, left to right.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    numpy.linalg.LinAlgError
        ``T^omega`` is singular at ``angles``.

    Examples
    --------
    >>> t = angular_velocity_map([0.2, 0.3, 0.1])
    >>> bool(np.allclose(angle_rate_map([0.2, 0.3, 0.1]) @ t, np.eye(3)))
    True
    """
    return np.linalg.inv(angular_velocity_map(angles, order))


def angle_rate_map_dot(angles: ArrayLike, rates: ArrayLike, order: str = "yzx") -> NDArray:
    """``^alpha T^psi = d/dt T^psi = -T^psi T^alpha T^psi``, for eq. (4.69) of the ankle thesis.

    With it, ``psi'' = ^alpha T^psi omega + T^psi alpha``: eq. (4.69) with the
    ``omega`` that the thesis prints as ``omega-dot`` (deviation D6).

    Parameters
    ----------
    angles, rates : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad) and their rates (rad/s).
    order : str
        The axes of the product, left to right.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    numpy.linalg.LinAlgError
        ``T^omega`` is singular at ``angles``.

    Examples
    --------
    >>> (angle_rate_map_dot([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]) + 0.0).tolist()
    [[0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    """
    t_psi = angle_rate_map(angles, order)
    return -t_psi @ angular_velocity_map_dot(angles, rates, order) @ t_psi


def angular_velocity_from_rotation_rate(rotation: ArrayLike, rotation_dot: ArrayLike) -> NDArray:
    """Spatial angular velocity ``omega`` from ``[omega]x = R' R^T``.

    Parameters
    ----------
    rotation, rotation_dot : array_like, shape (..., 3, 3)
        A rotation matrix and its time derivative.

    Returns
    -------
    ndarray, shape (..., 3)
        ``omega`` (rad/s), from the skew-symmetric part of ``R' R^T``.

    Examples
    --------
    >>> angular_velocity_from_rotation_rate(rot_z(0.5), rot_z_dot(0.5, 2.0)).round(12).tolist()
    [0.0, 0.0, 2.0]
    """
    w = np.asarray(rotation_dot) @ np.swapaxes(np.asarray(rotation), -1, -2)
    return 0.5 * np.stack(
        [w[..., 2, 1] - w[..., 1, 2], w[..., 0, 2] - w[..., 2, 0], w[..., 1, 0] - w[..., 0, 1]], axis=-1
    )


# --- Linear transformations of the shoulder thesis, §3.2 ----------------------------------------------------------
#
# The shoulder thesis (§3.2, "linear transformations") writes every displacement with four matrices: the elementary
# rotations (3.2.10)-(3.2.12), which are :func:`rot_z`, :func:`rot_y` and :func:`rot_x` above; the axis-angle "Phi"
# matrix (3.2.13); the 4x4 homogeneous matrix (3.2.17)-(3.2.24); and Suh & Radcliffe's spatial displacement matrix
# (3.2.25)-(3.2.29). They follow; like the functions above they broadcast over leading dimensions.

__all__ += [
    "skew",
    "axis_angle_matrix",
    "homogeneous_matrix",
    "translation_matrix",
    "homogeneous_rot_x",
    "homogeneous_rot_y",
    "homogeneous_rot_z",
    "homogeneous_axis_angle",
    "spatial_displacement_matrix",
    "transform_points",
]


def skew(vector: ArrayLike) -> NDArray:
    """The cross-product matrix ``[v]x`` with ``skew(v) @ x = v x x``, eq. (2.3.9) of the shoulder thesis.

    ``skew(a0)``, ``skew(b1)``, ``skew(d1)``, ``skew(k)`` and ``skew(j)`` are the thesis's ``[E1]`` ... ``[E5]``.

    Parameters
    ----------
    vector : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        The last dimension is not 3.

    Examples
    --------
    >>> skew([1.0, 2.0, 3.0]).tolist()
    [[0.0, -3.0, 2.0], [3.0, 0.0, -1.0], [-2.0, 1.0, 0.0]]
    >>> (skew([1.0, 2.0, 3.0]) @ [4.0, 5.0, 6.0]).tolist() == np.cross([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]).tolist()
    True
    """
    v = np.asarray(vector, dtype=float)
    if v.shape[-1:] != (3,):
        raise ValueError(f"vector must have a last dimension of 3, got shape {v.shape}")
    zero = np.zeros_like(v[..., 0])
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return _stack([[zero, -z, y], [z, zero, -x], [-y, x, zero]], v.shape[:-1])


def axis_angle_matrix(angle: ArrayLike, axis: ArrayLike, normalize: bool = False) -> NDArray:
    """The "Phi" matrix ``[R_{phi,u}]``: rotation by ``angle`` about ``u``, eq. (3.2.13) of the shoulder thesis.

    ``R = c I + s [u]x + V u u^T`` with ``c = cos phi``, ``s = sin phi`` and ``V = vers phi = 1 - cos phi``
    (3.2.14)-(3.2.16), Rodrigues' formula, right-hand rule.

    Parameters
    ----------
    angle : array_like
        Rotation angle(s) (rad), shape ``(...)``.
    axis : array_like
        Axis direction(s), shape ``(..., 3)``; broadcast against ``angle``.
    normalize : bool
        Divide the axis by its norm first, as Mathematica's ``RotationMatrix[phi, u]`` does. Without it the axis
        must be a unit vector (to ``1e-6``), because (3.2.13) is a rotation only for ``|u| = 1``.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        The axis is zero, not finite, or (without ``normalize``) not a unit vector.

    Examples
    --------
    >>> axis_angle_matrix(np.pi / 2, [0.0, 0.0, 1.0]).round(6).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    >>> bool(np.allclose(axis_angle_matrix(0.7, [0.0, 0.0, 2.0], normalize=True), rot_z(0.7)))
    True
    """
    u = np.asarray(axis, dtype=float)
    if u.shape[-1:] != (3,):
        raise ValueError(f"axis must have a last dimension of 3, got shape {u.shape}")
    norm = np.linalg.norm(u, axis=-1)
    if not np.all(np.isfinite(norm)) or np.any(norm == 0.0):
        raise ValueError(f"axis must be finite and non-zero, got norm {norm}")
    if normalize:
        u = u / norm[..., None]
    elif not np.all(np.abs(norm - 1.0) <= 1e-6):
        raise ValueError(f"axis must be a unit vector: its norm is {norm}, limit |norm - 1| <= 1e-06")
    t = np.asarray(angle, dtype=float)
    shape = np.broadcast_shapes(t.shape, u.shape[:-1])
    t = np.broadcast_to(t, shape)
    u = np.broadcast_to(u, shape + (3,))
    c, s = np.cos(t), np.sin(t)
    v = 1.0 - c
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    return _stack(
        [
            [ux * ux * v + c, ux * uy * v - uz * s, ux * uz * v + uy * s],
            [ux * uy * v + uz * s, uy * uy * v + c, uy * uz * v - ux * s],
            [ux * uz * v - uy * s, uy * uz * v + ux * s, uz * uz * v + c],
        ],
        shape,
    )


def homogeneous_matrix(rotation: ArrayLike, translation: ArrayLike | None = None) -> NDArray:
    """The 4x4 homogeneous matrix ``[[R, P], [0 0 0, 1]]``, eqs. (3.2.17)-(3.2.18) of the shoulder thesis.

    The perspective row is ``F = (0, 0, 0)`` and the scale ``W = 1``, as (3.2.18) sets for mechanisms; ``P`` is a
    3x1 column (the "P_{3x3}" of (3.2.17) is a typo, listed with the shoulder's cosmetic notes in
    ``docs/deviations.md``). Without ``translation`` the matrix is a pure rotation, (3.2.21)-(3.2.24).

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3)
        ``R``.
    translation : array_like, shape (..., 3), optional
        ``P`` (m); zero if omitted.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``rotation`` and ``translation`` broadcast together.

    Raises
    ------
    ValueError
        ``rotation`` does not end in (3, 3) or ``translation`` in 3.

    Examples
    --------
    >>> homogeneous_matrix(np.eye(3), [1.0, 2.0, 3.0]).tolist()
    [[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 2.0], [0.0, 0.0, 1.0, 3.0], [0.0, 0.0, 0.0, 1.0]]
    """
    r = np.asarray(rotation, dtype=float)
    if r.shape[-2:] != (3, 3):
        raise ValueError(f"rotation must have trailing shape (3, 3), got {r.shape}")
    p = np.zeros(r.shape[:-2] + (3,)) if translation is None else np.asarray(translation, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"translation must have a last dimension of 3, got shape {p.shape}")
    shape = np.broadcast_shapes(r.shape[:-2], p.shape[:-1])
    out = np.zeros(shape + (4, 4))
    out[..., :3, :3] = r
    out[..., :3, 3] = p
    out[..., 3, 3] = 1.0
    return out


def translation_matrix(translation: ArrayLike) -> NDArray:
    """``T(p)``: the homogeneous matrix of a pure translation by ``p``, eq. (3.2.20) of the shoulder thesis.

    Parameters
    ----------
    translation : array_like, shape (..., 3)
        ``p`` (m).

    Returns
    -------
    ndarray, shape (..., 4, 4)

    Examples
    --------
    >>> translation_matrix([1.0, 2.0, 3.0])[:3, 3].tolist()
    [1.0, 2.0, 3.0]
    """
    p = np.asarray(translation, dtype=float)
    return homogeneous_matrix(np.broadcast_to(np.eye(3), p.shape[:-1] + (3, 3)), p)


def homogeneous_rot_x(theta: ArrayLike) -> NDArray:
    """``[T_{gamma,x}]``, the homogeneous form of :func:`rot_x`, eq. (3.2.23) of the shoulder thesis.

    Parameters
    ----------
    theta : array_like
        Angle(s) (rad), shape ``(...)``.

    Returns
    -------
    ndarray, shape (..., 4, 4)

    Examples
    --------
    >>> homogeneous_rot_x(np.pi / 2).round(6).tolist()
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    """
    return homogeneous_matrix(rot_x(theta))


def homogeneous_rot_y(theta: ArrayLike) -> NDArray:
    """``[T_{beta,y}]``, the homogeneous form of :func:`rot_y`, eq. (3.2.22) of the shoulder thesis.

    Parameters
    ----------
    theta : array_like
        Angle(s) (rad), shape ``(...)``.

    Returns
    -------
    ndarray, shape (..., 4, 4)

    Examples
    --------
    >>> homogeneous_rot_y(np.pi / 2).round(6).tolist()
    [[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    """
    return homogeneous_matrix(rot_y(theta))


def homogeneous_rot_z(theta: ArrayLike) -> NDArray:
    """``[T_{alpha,z}]``, the homogeneous form of :func:`rot_z`, eq. (3.2.21) of the shoulder thesis.

    Parameters
    ----------
    theta : array_like
        Angle(s) (rad), shape ``(...)``.

    Returns
    -------
    ndarray, shape (..., 4, 4)

    Examples
    --------
    >>> homogeneous_rot_z(np.pi / 2).round(6).tolist()
    [[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    """
    return homogeneous_matrix(rot_z(theta))


def homogeneous_axis_angle(angle: ArrayLike, axis: ArrayLike, normalize: bool = False) -> NDArray:
    """``[T_{phi,u}]``, the Phi matrix (3.2.13) embedded in a 4x4 matrix, eq. (3.2.24) of the shoulder thesis.

    Parameters
    ----------
    angle : array_like
        Rotation angle(s) (rad).
    axis : array_like, shape (..., 3)
        Axis direction(s).
    normalize : bool
        Divide the axis by its norm first (see :func:`axis_angle_matrix`).

    Returns
    -------
    ndarray, shape (..., 4, 4)

    Raises
    ------
    ValueError
        The axis is zero, not finite, or (without ``normalize``) not a unit vector.

    Examples
    --------
    >>> bool(np.allclose(homogeneous_axis_angle(0.4, [1.0, 0.0, 0.0]), homogeneous_rot_x(0.4)))
    True
    """
    return homogeneous_matrix(axis_angle_matrix(angle, axis, normalize))


def spatial_displacement_matrix(rotation: ArrayLike, p1: ArrayLike, p2: ArrayLike) -> NDArray:
    """Suh & Radcliffe's displacement matrix ``[D12] = [[R, p2 - R p1], [0, 1]]``, shoulder thesis (3.2.26).

    A rigid body that rotates by ``R`` and carries its reference point from ``p1`` to ``p2`` moves every point
    ``q1`` to ``q2 = R q1 + (p2 - R p1)``, (3.2.25); in homogeneous coordinates ``(q2, 1) = [D12] (q1, 1)``,
    (3.2.27)-(3.2.29). For a spherical mechanism with the reference point on a fixed axis through the centre
    (``p2 = p1``, ``R p1 = p1``) the translation column vanishes, which is why the thesis's ``[D_1j]`` (3.3.10)
    reduces to a rotation.

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3)
        The body's rotation ``R``.
    p1, p2 : array_like, shape (..., 3)
        Its reference point before and after the displacement (m).

    Returns
    -------
    ndarray, shape (..., 4, 4)

    Raises
    ------
    ValueError
        ``rotation`` does not end in (3, 3), or ``p1``, ``p2`` do not end in 3.

    Examples
    --------
    A quarter turn about Z that carries (1, 0, 0) to (1, 0, 1):

    >>> d12 = spatial_displacement_matrix(rot_z(np.pi / 2), [1.0, 0.0, 0.0], [1.0, 0.0, 1.0])
    >>> transform_points(d12, [[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]).round(6).tolist()
    [[1.0, 0.0, 1.0], [1.0, 1.0, 1.0]]
    """
    r = np.asarray(rotation, dtype=float)
    if r.shape[-2:] != (3, 3):
        raise ValueError(f"rotation must have trailing shape (3, 3), got {r.shape}")
    a, b = np.asarray(p1, dtype=float), np.asarray(p2, dtype=float)
    if a.shape[-1:] != (3,) or b.shape[-1:] != (3,):
        raise ValueError(f"p1 and p2 must have a last dimension of 3, got shapes {a.shape} and {b.shape}")
    return homogeneous_matrix(r, b - np.einsum("...ij,...j->...i", r, a))


def transform_points(matrix: ArrayLike, points: ArrayLike) -> NDArray:
    """Apply a 4x4 homogeneous matrix to 3D points: ``(q2, 1) = T (q1, 1)``, eq. (3.2.19) of the shoulder thesis.

    Parameters
    ----------
    matrix : array_like, shape (..., 4, 4)
        Homogeneous matrices with ``F = 0`` and ``W = 1``.
    points : array_like, shape (..., 3)
        Points (m), broadcast against ``matrix``.

    Returns
    -------
    ndarray, shape (..., 3)

    Raises
    ------
    ValueError
        ``matrix`` does not end in (4, 4) or ``points`` in 3.

    Examples
    --------
    >>> transform_points(translation_matrix([1.0, 2.0, 3.0]), [1.0, 1.0, 1.0]).tolist()
    [2.0, 3.0, 4.0]
    """
    t = np.asarray(matrix, dtype=float)
    q = np.asarray(points, dtype=float)
    if t.shape[-2:] != (4, 4) or q.shape[-1:] != (3,):
        raise ValueError(f"expected a (..., 4, 4) matrix and (..., 3) points, got {t.shape} and {q.shape}")
    return np.einsum("...ij,...j->...i", t[..., :3, :3], q) + t[..., :3, 3]
