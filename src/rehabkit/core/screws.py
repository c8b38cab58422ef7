"""Screws in Plücker coordinates ``[s; s_O]`` and the algebra of e(3).

A screw is a length-6 array whose *primary part* ``s`` (first three entries)
is the direction of its axis and whose *dual part* ``s_O`` (last three) is its
moment about the reference pole O, eq. (2.1)-(2.2) of the ankle thesis
(after Gallardo, 2016). A twist is ``[omega; v_O]``: angular velocity first,
then the velocity of the body point that coincides with O. Pinocchio and MuJoCo
order spatial velocities ``[v; omega]``; :func:`vw_from_wv` and
:func:`wv_from_vw` convert.

All functions broadcast over leading dimensions.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "POLARITY",
    "UNIT_TOLERANCE",
    "check_screw",
    "check_unit_vector",
    "revolute_screw",
    "prismatic_screw",
    "screw_from_axis",
    "klein_form",
    "lie_product",
    "are_reciprocal",
    "lie_acceleration_screw",
    "vw_from_wv",
    "wv_from_vw",
]

POLARITY: NDArray = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
"""The polarity operator ``Delta = [[0, I], [I, 0]]`` (read-only): ``{$1 $2} = $1^T Delta $2``, eq. (2.14)."""
POLARITY.setflags(write=False)

UNIT_TOLERANCE = 1e-6
"""How far from 1 the norm of a "unit" axis may be.

Axes built from measured or rounded coordinates (the thesis prints 8 significant digits) carry about
1e-8 of relative error; 1e-6 accepts those and still rejects a wrong axis.
"""


def check_screw(screw: ArrayLike, name: str = "screw") -> NDArray:
    """Return ``screw`` as a float array with last dimension 6, or raise ``ValueError``.

    Parameters
    ----------
    screw : array_like, shape (..., 6)
        Screws ``[s; s_O]``.
    name : str
        What to call the screw in the error message.

    Returns
    -------
    ndarray, shape (..., 6)
        ``screw`` as float64.

    Raises
    ------
    ValueError
        The last dimension is not 6, or an entry is not finite.

    Examples
    --------
    >>> check_screw([0, 0, 1, 0, -1, 0]).tolist()
    [0.0, 0.0, 1.0, 0.0, -1.0, 0.0]
    >>> check_screw([1, 2, 3])
    Traceback (most recent call last):
    ...
    ValueError: screw must have a last dimension of 6 ([s; s_O]), got shape (3,)
    """
    s = np.asarray(screw, dtype=float)
    if s.shape[-1:] != (6,):
        raise ValueError(f"{name} must have a last dimension of 6 ([s; s_O]), got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        raise ValueError(f"{name} has a non-finite entry: {s}")
    return s


def check_unit_vector(vector: ArrayLike, name: str = "axis", tolerance: float = UNIT_TOLERANCE) -> NDArray:
    """Return ``vector`` if its norm is 1 within ``tolerance``, else raise ``ValueError``.

    Parameters
    ----------
    vector : array_like, shape (..., 3)
        Axis directions.
    name : str
        What to call the vector in the error message.
    tolerance : float
        Largest accepted ``|norm - 1|`` (:data:`UNIT_TOLERANCE` by default).

    Returns
    -------
    ndarray, shape (..., 3)
        ``vector`` as float64, not normalised.

    Raises
    ------
    ValueError
        The last dimension is not 3, or a norm differs from 1 by more than ``tolerance``.

    Examples
    --------
    >>> check_unit_vector([0.0, 0.6, 0.8]).tolist()
    [0.0, 0.6, 0.8]
    >>> check_unit_vector([1.0, 1.0, 0.0])
    Traceback (most recent call last):
    ...
    ValueError: axis must be a unit vector: its norm is 1.4142135623730951, limit |norm - 1| <= 1e-06
    """
    v = np.asarray(vector, dtype=float)
    if v.shape[-1:] != (3,):
        raise ValueError(f"{name} must have a last dimension of 3, got shape {v.shape}")
    norm = np.linalg.norm(v, axis=-1)
    if not np.all(np.abs(norm - 1.0) <= tolerance):
        raise ValueError(f"{name} must be a unit vector: its norm is {norm}, limit |norm - 1| <= {tolerance}")
    return v


def screw_from_axis(axis: ArrayLike, point: ArrayLike, pitch: ArrayLike = 0.0) -> NDArray:
    """Screw of an axis through ``point`` with ``pitch``, eq. (2.2) of the ankle thesis: ``s_O = h s + s x r_{O/P}``.

    With O the origin, ``r_{O/P} = -point``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Unit direction ``s`` of the axis.
    point : array_like, shape (..., 3)
        Any point P of the axis (m).
    pitch : array_like
        Pitch ``h`` (m/rad), shape ``(...)``; 0 for a line.

    Returns
    -------
    ndarray, shape (..., 6)
        ``[s; h s - s x P]``.

    Raises
    ------
    ValueError
        ``axis`` is not a unit vector (:func:`check_unit_vector`).

    Examples
    --------
    The Z axis through (1, 0, 0) m, as a line and with a pitch of 0.5 m/rad:

    >>> screw_from_axis([0, 0, 1], [1, 0, 0]).tolist()
    [0.0, 0.0, 1.0, 0.0, -1.0, 0.0]
    >>> screw_from_axis([0, 0, 1], [1, 0, 0], pitch=0.5).tolist()
    [0.0, 0.0, 1.0, 0.0, -1.0, 0.5]
    """
    s = check_unit_vector(axis)
    p = np.asarray(point, dtype=float)
    h = np.asarray(pitch, dtype=float)[..., None]
    s, p = np.broadcast_arrays(s, p)
    return np.concatenate([s, h * s - np.cross(s, p)], axis=-1)


def revolute_screw(axis: ArrayLike, point: ArrayLike) -> NDArray:
    """Zero-pitch screw of a revolute joint, eq. (2.6) of the ankle thesis: ``[s; -s x P]``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Unit direction of the joint axis.
    point : array_like, shape (..., 3)
        A point of the axis (m).

    Returns
    -------
    ndarray, shape (..., 6)

    Raises
    ------
    ValueError
        ``axis`` is not a unit vector.

    Examples
    --------
    >>> revolute_screw([0, 1, 0], [0, 0, 2]).tolist()
    [0.0, 1.0, 0.0, -2.0, 0.0, 0.0]
    """
    return screw_from_axis(axis, point, 0.0)


def prismatic_screw(axis: ArrayLike) -> NDArray:
    """Screw of a prismatic joint, eq. (2.7) of the ankle thesis: ``[0; s]``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Unit direction of the sliding.

    Returns
    -------
    ndarray, shape (..., 6)

    Raises
    ------
    ValueError
        ``axis`` is not a unit vector.

    Examples
    --------
    >>> prismatic_screw([1, 0, 0]).tolist()
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]
    """
    s = check_unit_vector(axis)
    return np.concatenate([np.zeros_like(s), s], axis=-1)


def klein_form(screw_1: ArrayLike, screw_2: ArrayLike) -> NDArray:
    """Klein form ``{$1 $2} = s1 . s_O2 + s2 . s_O1``, eq. (2.14) of the ankle thesis.

    Parameters
    ----------
    screw_1, screw_2 : array_like, shape (..., 6)
        Screws ``[s; s_O]``, broadcast together.

    Returns
    -------
    ndarray, shape (...)
        The Klein form, in the unit of the dual parts (m for unit line screws); zero when the two
        screws are reciprocal.

    Examples
    --------
    The Z axis through (1, 0, 0) and the X axis through O intersect, so their Klein form is zero;
    moving the Z axis to (0, 1, 0) gives two skew lines 1 m apart:

    >>> x_axis = revolute_screw([1, 0, 0], [0, 0, 0])
    >>> float(klein_form(revolute_screw([0, 0, 1], [1, 0, 0]), x_axis))
    0.0
    >>> float(klein_form(revolute_screw([0, 0, 1], [0, 1, 0]), x_axis))
    1.0
    """
    a = np.asarray(screw_1, dtype=float)
    b = np.asarray(screw_2, dtype=float)
    return np.sum(a[..., :3] * b[..., 3:] + b[..., :3] * a[..., 3:], axis=-1)


def lie_product(screw_1: ArrayLike, screw_2: ArrayLike) -> NDArray:
    """Lie product ``[$1 $2] = [s1 x s2; s1 x s_O2 - s2 x s_O1]``, eq. (2.13) of the ankle thesis.

    Parameters
    ----------
    screw_1, screw_2 : array_like, shape (..., 6)
        Screws ``[s; s_O]``, broadcast together.

    Returns
    -------
    ndarray, shape (..., 6)

    Examples
    --------
    >>> lie_product(revolute_screw([0, 0, 1], [1, 0, 0]), revolute_screw([1, 0, 0], [0, 0, 0])).tolist()
    [0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    """
    a = np.asarray(screw_1, dtype=float)
    b = np.asarray(screw_2, dtype=float)
    a, b = np.broadcast_arrays(a, b)
    return np.concatenate(
        [np.cross(a[..., :3], b[..., :3]), np.cross(a[..., :3], b[..., 3:]) - np.cross(b[..., :3], a[..., 3:])],
        axis=-1,
    )


def are_reciprocal(screw_1: ArrayLike, screw_2: ArrayLike, tolerance: float = 1e-9) -> NDArray:
    """True where the Klein form of the two screws is zero within ``tolerance`` (reciprocal screws).

    Parameters
    ----------
    screw_1, screw_2 : array_like, shape (..., 6)
        Screws ``[s; s_O]``, broadcast together.
    tolerance : float
        Largest ``|{$1 $2}|`` counted as zero. The Klein form (2.14) carries the unit of the dual
        parts (a length for unit line screws), so ``tolerance`` is in that unit.

    Returns
    -------
    ndarray of bool, shape (...)

    Examples
    --------
    >>> bool(are_reciprocal(revolute_screw([0, 0, 1], [0, 0, 0]), revolute_screw([1, 0, 0], [0, 0, 0])))
    True
    """
    return np.abs(klein_form(screw_1, screw_2)) <= tolerance


def lie_acceleration_screw(rates: ArrayLike, screws: ArrayLike) -> NDArray:
    """Lie screw of acceleration of a serial chain, eq. (2.10) of the ankle thesis.

    ``$_L = sum_{j<k} [omega_j $_j, omega_k $_k]``, one Lie product per pair of
    joints j < k.

    Parameters
    ----------
    rates : array_like, shape (..., n)
        Joint rates ``omega_j`` (rad/s or m/s), in chain order.
    screws : array_like, shape (..., n, 6)
        Joint screws in chain order, referred to the same pole.

    Returns
    -------
    ndarray, shape (..., 6)

    Examples
    --------
    A revolute joint about Z at O at 1 rad/s followed by one about X through (0, 0, 1) m at 2 rad/s:

    >>> chain = [revolute_screw([0, 0, 1], [0, 0, 0]), revolute_screw([1, 0, 0], [0, 0, 1])]
    >>> lie_acceleration_screw([1.0, 2.0], chain).tolist()
    [0.0, 2.0, 0.0, -2.0, 0.0, 0.0]
    """
    w = np.asarray(rates, dtype=float)
    s = np.asarray(screws, dtype=float)
    scaled = w[..., :, None] * s
    # cumulative sums from the far end: tail[j] = sum_{k>j} omega_k $_k
    tail = np.flip(np.cumsum(np.flip(scaled, axis=-2), axis=-2), axis=-2)
    n = s.shape[-2]
    total = np.zeros(np.broadcast_shapes(w.shape[:-1], s.shape[:-2]) + (6,))
    for j in range(n - 1):
        total = total + lie_product(scaled[..., j, :], tail[..., j + 1, :])
    return total


def vw_from_wv(twist: ArrayLike) -> NDArray:
    """Reorder ``[omega; v]`` (rehabkit, the ankle thesis) to ``[v; omega]`` (Pinocchio, MuJoCo).

    Parameters
    ----------
    twist : array_like, shape (..., 6)
        Twists ``[omega; v_O]``.

    Returns
    -------
    ndarray, shape (..., 6)
        ``[v_O; omega]``.

    Raises
    ------
    ValueError
        The last dimension is not 6, or an entry is not finite.

    Examples
    --------
    >>> vw_from_wv([1, 2, 3, 4, 5, 6]).tolist()
    [4.0, 5.0, 6.0, 1.0, 2.0, 3.0]
    """
    t = check_screw(twist, "twist")
    return np.concatenate([t[..., 3:], t[..., :3]], axis=-1)


def wv_from_vw(twist: ArrayLike) -> NDArray:
    """Reorder ``[v; omega]`` (Pinocchio, MuJoCo) to ``[omega; v]`` (rehabkit), the inverse of :func:`vw_from_wv`.

    Parameters
    ----------
    twist : array_like, shape (..., 6)
        Twists ``[v_O; omega]``.

    Returns
    -------
    ndarray, shape (..., 6)
        ``[omega; v_O]``.

    Raises
    ------
    ValueError
        The last dimension is not 6, or an entry is not finite.

    Examples
    --------
    >>> wv_from_vw(vw_from_wv([1, 2, 3, 4, 5, 6])).tolist()
    [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    """
    t = check_screw(twist, "twist")
    return np.concatenate([t[..., 3:], t[..., :3]], axis=-1)
