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

#: The polarity operator Delta = [[0, I], [I, 0]]: ``{$1 $2} = $1^T Delta $2``.
POLARITY: NDArray = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
POLARITY.setflags(write=False)

#: How far from 1 the norm of a "unit" axis may be. Axes built from measured
#: or rounded coordinates (the thesis prints 8 significant digits) carry about
#: 1e-8 of relative error; 1e-6 accepts those and still rejects a wrong axis.
UNIT_TOLERANCE = 1e-6


def check_screw(screw: ArrayLike, name: str = "screw") -> NDArray:
    """Return ``screw`` as a float array with last dimension 6, or raise ``ValueError``."""
    s = np.asarray(screw, dtype=float)
    if s.shape[-1:] != (6,):
        raise ValueError(f"{name} must have a last dimension of 6 ([s; s_O]), got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        raise ValueError(f"{name} has a non-finite entry: {s}")
    return s


def check_unit_vector(vector: ArrayLike, name: str = "axis", tolerance: float = UNIT_TOLERANCE) -> NDArray:
    """Return ``vector`` if its norm is 1 within ``tolerance``, else raise ``ValueError``."""
    v = np.asarray(vector, dtype=float)
    if v.shape[-1:] != (3,):
        raise ValueError(f"{name} must have a last dimension of 3, got shape {v.shape}")
    norm = np.linalg.norm(v, axis=-1)
    if not np.all(np.abs(norm - 1.0) <= tolerance):
        raise ValueError(f"{name} must be a unit vector: its norm is {norm}, limit |norm - 1| <= {tolerance}")
    return v


def screw_from_axis(axis: ArrayLike, point: ArrayLike, pitch: ArrayLike = 0.0) -> NDArray:
    """Screw of an axis through ``point`` with ``pitch``, eq. (2.2): ``s_O = h s + s x r_{O/P}``.

    With O the origin, ``r_{O/P} = -point``.
    """
    s = check_unit_vector(axis)
    p = np.asarray(point, dtype=float)
    h = np.asarray(pitch, dtype=float)[..., None]
    s, p = np.broadcast_arrays(s, p)
    return np.concatenate([s, h * s - np.cross(s, p)], axis=-1)


def revolute_screw(axis: ArrayLike, point: ArrayLike) -> NDArray:
    """Zero-pitch screw of a revolute joint, eq. (2.6): ``[s; -s x P]``."""
    return screw_from_axis(axis, point, 0.0)


def prismatic_screw(axis: ArrayLike) -> NDArray:
    """Screw of a prismatic joint, eq. (2.7): ``[0; s]``."""
    s = check_unit_vector(axis)
    return np.concatenate([np.zeros_like(s), s], axis=-1)


def klein_form(screw_1: ArrayLike, screw_2: ArrayLike) -> NDArray:
    """Klein form ``{$1 $2} = s1 . s_O2 + s2 . s_O1``, eq. (2.14)."""
    a = np.asarray(screw_1, dtype=float)
    b = np.asarray(screw_2, dtype=float)
    return np.sum(a[..., :3] * b[..., 3:] + b[..., :3] * a[..., 3:], axis=-1)


def lie_product(screw_1: ArrayLike, screw_2: ArrayLike) -> NDArray:
    """Lie product ``[$1 $2] = [s1 x s2; s1 x s_O2 - s2 x s_O1]``, eq. (2.13)."""
    a = np.asarray(screw_1, dtype=float)
    b = np.asarray(screw_2, dtype=float)
    a, b = np.broadcast_arrays(a, b)
    return np.concatenate(
        [np.cross(a[..., :3], b[..., :3]), np.cross(a[..., :3], b[..., 3:]) - np.cross(b[..., :3], a[..., 3:])],
        axis=-1,
    )


def are_reciprocal(screw_1: ArrayLike, screw_2: ArrayLike, tolerance: float = 1e-9) -> NDArray:
    """True where the Klein form of the two screws is zero within ``tolerance``.

    The Klein form carries the unit of the dual parts (a length for unit line
    screws), so ``tolerance`` is in that unit.
    """
    return np.abs(klein_form(screw_1, screw_2)) <= tolerance


def lie_acceleration_screw(rates: ArrayLike, screws: ArrayLike) -> NDArray:
    """Lie screw of acceleration of a serial chain, eq. (2.10).

    ``$_L = sum_{j<k} [omega_j $_j, omega_k $_k]``, one Lie product per pair of
    joints j < k. ``rates`` has shape ``(..., n)`` and ``screws`` ``(..., n, 6)``
    (joint screws in chain order).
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
    """Reorder ``[omega; v]`` (rehabkit, the ankle thesis) to ``[v; omega]`` (Pinocchio, MuJoCo)."""
    t = check_screw(twist, "twist")
    return np.concatenate([t[..., 3:], t[..., :3]], axis=-1)


def wv_from_vw(twist: ArrayLike) -> NDArray:
    """Reorder ``[v; omega]`` (Pinocchio, MuJoCo) to ``[omega; v]`` (rehabkit)."""
    t = check_screw(twist, "twist")
    return np.concatenate([t[..., 3:], t[..., :3]], axis=-1)
