"""Inverse kinematics and the real-time forward kinematics of the ankle robot.

* Inverse displacement, eqs. (4.48)-(4.52): ``q_i = Z_i - sqrt(radicand_i)``
  (minus branch, deviation D2) with ``B_i = R B_i(home)`` and
  ``R = R_y R_z R_x``.
* Inverse velocity and acceleration by differentiating the closed form,
  eqs. (4.54)-(4.64). The screw-theory route is in
  :mod:`rehabkit.mechanisms.ankle.velocity`; tests hold the two together.
* Forward kinematics for real-time use: Newton's method in the mode's two
  platform angles with the residual ``IK(psi) - q`` and the analytic Jacobian
  ``dq/dpsi``, seeded from the previous pose (spec §2.8). It falls back to the
  polynomial solver of :mod:`~rehabkit.mechanisms.ankle.fk_polynomial` and
  takes its working assembly mode nearest the seed when Newton does not
  converge (at or near the mode-2 home singularity, for instance).

All quantities are SI: metres, radians, seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.rotations import (
    rotation_ddot_from_angles,
    rotation_dot_from_angles,
    rotation_from_angles,
)
from rehabkit.errors import ConvergenceError, InvalidParameterError, UnreachablePoseError
from rehabkit.mechanisms.ankle.geometry import (
    ANGLE_NAMES,
    AnkleGeometry,
    check_mode,
    check_pose,
)

__all__ = [
    "ROTATION_ORDER",
    "platform_points",
    "platform_outline",
    "leg_radicands",
    "solve_inverse_kinematics",
    "inverse_velocity_by_derivative",
    "inverse_acceleration_by_derivative",
    "actuation_jacobian",
    "ForwardKinematicsResult",
    "solve_forward_kinematics",
    "slider_motion",
]

#: The rotation of the platform, eq. (4.51): R = R_y(psi_y) R_z(psi_z) R_x(psi_x).
ROTATION_ORDER = "yzx"

#: Newton stops when every |IK(psi) - q| is below this (m). One picometre is
#: about a thousand times the rounding of q in double precision.
NEWTON_TOLERANCE = 1e-12


def platform_points(geometry: AnkleGeometry, angles: ArrayLike) -> NDArray:
    """``(..., 2, 3)`` platform points ``B_i = R(psi) B_i(home)``, eq. (4.50)."""
    r = rotation_from_angles(angles, ROTATION_ORDER)
    return np.einsum("...ij,kj->...ki", r, geometry.home_points)


def platform_outline(geometry: AnkleGeometry, angles: ArrayLike) -> NDArray:
    """``(..., 4, 3)`` corners of the foot plate, for drawing: a rectangle in the platform's plane (Y = 0 at
    home) from O forward past the platform points, 15 % wider and longer than they span, rotated by R(psi)."""
    half_x, length = abs(geometry.home_points[0, 0]) * 1.15, geometry.home_points[0, 2] * 1.15
    corners = np.array([[-half_x, 0, 0], [half_x, 0, 0], [half_x, 0, length], [-half_x, 0, length]])
    return np.einsum("...ij,kj->...ki", rotation_from_angles(angles, ROTATION_ORDER), corners)


def _offsets(geometry: AnkleGeometry, points: NDArray) -> tuple[NDArray, NDArray]:
    """``(X_i - X_Ai, Y_i + c)`` for both legs."""
    dx = points[..., :, 0] - geometry.guide_x
    dy = points[..., :, 1] + geometry.c
    return dx, dy


def leg_radicands(geometry: AnkleGeometry, points: ArrayLike) -> NDArray:
    """``d_i^2 - (X_i - X_Ai)^2 - (Y_i + c)^2`` for both legs (m^2), eqs. (4.48)-(4.49).

    Negative: leg i cannot reach B_i. Zero: the rod is perpendicular to its
    guide, a type-1 singularity.
    """
    pts = np.asarray(points, dtype=float)
    dx, dy = _offsets(geometry, pts)
    return geometry.rod_lengths**2 - dx**2 - dy**2


def _check_reachable(radicand: NDArray, angles: NDArray) -> None:
    if np.all(radicand >= 0.0):
        return
    idx = np.argwhere(radicand < 0.0)[0]
    leg = int(idx[-1]) + 1
    value = float(radicand[tuple(idx)])
    pose = angles[tuple(idx[:-1])] if angles.ndim > 1 else angles
    deg = ", ".join(f"{n}={math.degrees(v):.4g}" for n, v in zip(ANGLE_NAMES, pose))
    raise UnreachablePoseError(
        f"leg {leg} cannot reach the pose ({deg}) deg: radicand d{leg}^2-(X{leg}-XA{leg})^2-(Y{leg}+c)^2 = "
        f"{value * 1e6:.6g} mm^2 (limit >= 0)"
    )


def solve_inverse_kinematics(
    geometry: AnkleGeometry, mode, angles: ArrayLike, allow_beyond_range: bool = False
) -> NDArray:
    """Slider positions ``q = (q1, q2)`` (m) for platform angles ``(..., 3)`` (rad), eqs. (4.48)-(4.52).

    Raises
    ------
    LimitExceededError
        An angle is beyond the range of motion (unless ``allow_beyond_range``).
    UnreachablePoseError
        A leg's radicand is negative; the message names the leg and the value.
    """
    m = check_mode(geometry, mode)
    a = check_pose(geometry, m, angles, allow_beyond_range)
    pts = platform_points(geometry, a)
    radicand = leg_radicands(geometry, pts)
    _check_reachable(radicand, a)
    return pts[..., :, 2] - np.sqrt(radicand)


def _point_rates(geometry: AnkleGeometry, angles: NDArray, rates: NDArray) -> NDArray:
    rd = rotation_dot_from_angles(angles, rates, ROTATION_ORDER)
    return np.einsum("...ij,kj->...ki", rd, geometry.home_points)


def inverse_velocity_by_derivative(
    geometry: AnkleGeometry, mode, angles: ArrayLike, rates: ArrayLike, allow_beyond_range: bool = False
) -> NDArray:
    """Slider rates ``q'`` (m/s) by differentiating the closed-form IK, eqs. (4.54)-(4.58)."""
    m = check_mode(geometry, mode)
    a = check_pose(geometry, m, angles, allow_beyond_range)
    ad = check_pose(geometry, m, rates, allow_beyond_range=True)
    pts = platform_points(geometry, a)
    radicand = leg_radicands(geometry, pts)
    _check_reachable(radicand, a)
    v = _point_rates(geometry, a, ad)
    dx, dy = _offsets(geometry, pts)
    return v[..., :, 2] + (dx * v[..., :, 0] + dy * v[..., :, 1]) / np.sqrt(radicand)


def inverse_acceleration_by_derivative(
    geometry: AnkleGeometry,
    mode,
    angles: ArrayLike,
    rates: ArrayLike,
    accels: ArrayLike,
    allow_beyond_range: bool = False,
) -> NDArray:
    """Slider accelerations ``q''`` (m/s^2) by differentiating twice, eqs. (4.60)-(4.64).

    Uses the rod lengths d_i where (4.60)-(4.61) print "d" (D4) and the
    corrected second-derivative matrices (4.64) (D3).
    """
    m = check_mode(geometry, mode)
    a = check_pose(geometry, m, angles, allow_beyond_range)
    ad = check_pose(geometry, m, rates, allow_beyond_range=True)
    add = check_pose(geometry, m, accels, allow_beyond_range=True)
    pts = platform_points(geometry, a)
    radicand = leg_radicands(geometry, pts)
    _check_reachable(radicand, a)
    v = _point_rates(geometry, a, ad)
    rdd = rotation_ddot_from_angles(a, ad, add, ROTATION_ORDER)
    acc = np.einsum("...ij,kj->...ki", rdd, geometry.home_points)
    dx, dy = _offsets(geometry, pts)
    root = np.sqrt(radicand)
    first = dx * v[..., :, 0] + dy * v[..., :, 1]
    second = dx * acc[..., :, 0] + v[..., :, 0] ** 2 + dy * acc[..., :, 1] + v[..., :, 1] ** 2
    return acc[..., :, 2] + second / root + first**2 / root**3


def actuation_jacobian(geometry: AnkleGeometry, mode, angles: ArrayLike) -> NDArray:
    """``(..., 2, 2)`` Jacobian ``dq/dpsi`` over the mode's two active angles (m/rad).

    Column k is ``q'`` for a unit rate of the k-th active angle. Its
    determinant vanishes at a type-2 singularity of the mode.
    """
    m = check_mode(geometry, mode)
    a = check_pose(geometry, m, angles, allow_beyond_range=True)
    cols = []
    for k in m.active_axes:
        e = np.zeros(a.shape)
        e[..., k] = 1.0
        cols.append(inverse_velocity_by_derivative(geometry, m, a, e, allow_beyond_range=True))
    return np.stack(cols, axis=-1)


@dataclass(frozen=True)
class ForwardKinematicsResult:
    """Platform pose for given slider positions.

    ``angles`` are ``(psi_x, psi_y, psi_z)`` (rad), ``points`` B1 and B2 (m),
    ``method`` is ``"newton"`` or ``"polynomial"``.
    """

    angles: NDArray
    points: NDArray
    iterations: int
    residual: float
    method: str


def solve_forward_kinematics(
    geometry: AnkleGeometry,
    mode,
    q: ArrayLike,
    seed: ArrayLike | None = None,
    tolerance: float = NEWTON_TOLERANCE,
    max_iterations: int = 50,
) -> ForwardKinematicsResult:
    """Platform angles for slider positions ``q`` (m), by Newton's method from ``seed``.

    ``seed`` is the previous pose ``(psi_x, psi_y, psi_z)`` (home if omitted).
    The result is the working assembly mode reached continuously from it; when
    Newton fails, the polynomial solver's working mode nearest the seed is
    returned instead (``method="polynomial"``).

    Raises
    ------
    UnreachablePoseError
        No working assembly mode exists for ``q``.
    """
    m = check_mode(geometry, mode)
    qq = np.asarray(q, dtype=float).reshape(-1)
    if qq.shape != (2,) or not np.all(np.isfinite(qq)):
        raise InvalidParameterError(f"slider positions must be two finite numbers (q1, q2), got {q!r}")
    psi = np.zeros(3) if seed is None else np.array(seed, dtype=float).reshape(3)
    if not np.all(np.isfinite(psi)):
        raise InvalidParameterError(f"seed angles must be finite, got {psi}")
    psi[m.locked_axis] = 0.0
    k1, k2 = m.active_axes
    out = np.empty(3)
    pts = np.empty((2, 3))
    iterations, residual = _newton_kernel(
        geometry.home_points, geometry.guide_x, geometry.c, geometry.rod_lengths,
        k1, k2, qq, psi, tolerance, max_iterations, out, pts,
    )  # fmt: skip
    if iterations >= 0:
        return ForwardKinematicsResult(out, pts, int(iterations), float(residual), "newton")
    return _polynomial_fallback(geometry, m, qq, psi)


@njit(cache=True, inline="always")
def _ry(c, s, w0, w1, w2):
    return c * w0 + s * w2, w1, -s * w0 + c * w2


@njit(cache=True, inline="always")
def _ry1(c, s, w0, w1, w2):  # dR_y/dangle w
    return -s * w0 + c * w2, 0.0, -c * w0 - s * w2


@njit(cache=True, inline="always")
def _ry2(c, s, w0, w1, w2):  # d2R_y/dangle2 w
    return -c * w0 - s * w2, 0.0, s * w0 - c * w2


@njit(cache=True, inline="always")
def _rotate_mode(k1, ca, sa, cb, sb, v0, v1, v2):
    """``R v``, ``dR/da v`` and ``dR/db v`` for the two-angle rotation of a mode (9 numbers).

    Mode 1 (``k1 = 0``): ``R = R_y(b) R_x(a)`` with a = psi_x, b = psi_y.
    Mode 2 (``k1 = 1``): ``R = R_y(a) R_z(b)`` with a = psi_y, b = psi_z.
    These are (4.51) with the mode's locked angle at zero, in closed form.
    """
    if k1 == 0:
        w0, w1, w2 = v0, ca * v1 - sa * v2, sa * v1 + ca * v2  # R_x v
        d0, d1, d2 = 0.0, -sa * v1 - ca * v2, ca * v1 - sa * v2  # R_x' v
        x, y, z = cb * w0 + sb * w2, w1, -sb * w0 + cb * w2
        xa, ya, za = cb * d0 + sb * d2, d1, -sb * d0 + cb * d2
        xb, yb, zb = -sb * w0 + cb * w2, 0.0, -cb * w0 - sb * w2
    else:
        w0, w1, w2 = cb * v0 - sb * v1, sb * v0 + cb * v1, v2  # R_z v
        d0, d1, d2 = -sb * v0 - cb * v1, cb * v0 - sb * v1, 0.0  # R_z' v
        x, y, z = ca * w0 + sa * w2, w1, -sa * w0 + ca * w2
        xa, ya, za = -sa * w0 + ca * w2, 0.0, -ca * w0 - sa * w2
        xb, yb, zb = ca * d0 + sa * d2, d1, -sa * d0 + ca * d2
    return x, y, z, xa, ya, za, xb, yb, zb


@njit(cache=True, inline="always")
def _newton_kernel(home, guide_x, c, rods, k1, k2, q, seed, tolerance, max_iterations, out, pts):
    """Compiled Newton iteration of :func:`solve_forward_kinematics` (same equations as the NumPy IK).

    The residual is ``IK(psi) - q`` with the minus branch (4.48)-(4.49) and the
    Jacobian the derivative route (4.54) for unit rates of the mode's two
    angles, both from :func:`_rotate_mode`. Steps are least squares with a
    singular-value cut-off and never rotate more than 0.2 rad. Returns
    ``(iterations, residual)``, iterations -1 on failure.
    """
    a = seed[k1]
    b = seed[k2]
    residual = np.inf
    for iteration in range(max_iterations + 1):
        ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
        residual = 0.0
        res0 = res1 = 0.0
        j00 = j01 = j10 = j11 = 0.0
        for i in range(2):
            x, y, z, xa, ya, za, xb, yb, zb = _rotate_mode(k1, ca, sa, cb, sb, home[i, 0], home[i, 1], home[i, 2])
            pts[i, 0], pts[i, 1], pts[i, 2] = x, y, z
            dx, dy = x - guide_x[i], y + c
            rad = rods[i] ** 2 - dx * dx - dy * dy
            if not rad > 0.0:
                return -1, np.inf
            sq = np.sqrt(rad)
            r = z - sq - q[i]
            ja = za + (dx * xa + dy * ya) / sq
            jb = zb + (dx * xb + dy * yb) / sq
            if i == 0:
                res0, j00, j01 = r, ja, jb
            else:
                res1, j10, j11 = r, ja, jb
            residual = max(residual, abs(r))
        if residual <= tolerance:
            out[0] = out[1] = out[2] = 0.0
            out[k1] = a
            out[k2] = b
            return iteration, residual
        if iteration == max_iterations:
            break
        # least squares through the eigen-decomposition of J^T J, dropping a
        # direction whose singular value is below 1e-10 of the largest (the
        # mode-2 home singularity): the step stays along what the actuators control
        a11 = j00 * j00 + j10 * j10
        a22 = j01 * j01 + j11 * j11
        a12 = j00 * j01 + j10 * j11
        b1 = j00 * res0 + j10 * res1
        b2 = j01 * res0 + j11 * res1
        mean = 0.5 * (a11 + a22)
        spread = np.sqrt(0.25 * (a11 - a22) ** 2 + a12 * a12)
        big, small = mean + spread, mean - spread
        if not big > 0.0:
            return -1, residual
        if small > 1e-20 * big:
            det = a11 * a22 - a12 * a12
            s1 = (a22 * b1 - a12 * b2) / det
            s2 = (a11 * b2 - a12 * b1) / det
        else:
            if abs(a12) > 0.0:
                e1, e2 = big - a22, a12
            elif a11 >= a22:
                e1, e2 = 1.0, 0.0
            else:
                e1, e2 = 0.0, 1.0
            norm = np.sqrt(e1 * e1 + e2 * e2)
            e1, e2 = e1 / norm, e2 / norm
            t = (e1 * b1 + e2 * b2) / big
            s1, s2 = t * e1, t * e2
        largest = max(abs(s1), abs(s2))
        if not largest < np.inf:
            return -1, np.inf
        if largest > 0.2:
            s1 *= 0.2 / largest
            s2 *= 0.2 / largest
        a -= s1
        b -= s2
    return -1, residual


@njit(cache=True, inline="always")
def _put_row(out, r, v):
    out[r, 0], out[r, 1], out[r, 2] = v[0], v[1], v[2]


@njit(cache=True, inline="always")
def _rotate_mode2(k1, ca, sa, cb, sb, v0, v1, v2, out):
    """``out[0..5] = (R v, dR/da v, dR/db v, d2R/da2 v, d2R/dadb v, d2R/db2 v)`` for the mode's rotation.

    The angles (a, b) are as in :func:`_rotate_mode`; ``out`` is (6, 3).
    """
    if k1 == 0:  # R_y(b) R_x(a): differentiate R_x by a, R_y by b
        w0, w1, w2 = v0, ca * v1 - sa * v2, sa * v1 + ca * v2
        a0, a1, a2 = 0.0, -sa * v1 - ca * v2, ca * v1 - sa * v2
        aa0, aa1, aa2 = 0.0, -ca * v1 + sa * v2, -sa * v1 - ca * v2
        _put_row(out, 0, _ry(cb, sb, w0, w1, w2))
        _put_row(out, 1, _ry(cb, sb, a0, a1, a2))
        _put_row(out, 2, _ry1(cb, sb, w0, w1, w2))
        _put_row(out, 3, _ry(cb, sb, aa0, aa1, aa2))
        _put_row(out, 4, _ry1(cb, sb, a0, a1, a2))
        _put_row(out, 5, _ry2(cb, sb, w0, w1, w2))
    else:  # R_y(a) R_z(b): differentiate R_y by a, R_z by b
        w0, w1, w2 = cb * v0 - sb * v1, sb * v0 + cb * v1, v2
        b0, b1, b2 = -sb * v0 - cb * v1, cb * v0 - sb * v1, 0.0
        bb0, bb1, bb2 = -cb * v0 + sb * v1, -sb * v0 - cb * v1, 0.0
        _put_row(out, 0, _ry(ca, sa, w0, w1, w2))
        _put_row(out, 1, _ry1(ca, sa, w0, w1, w2))
        _put_row(out, 2, _ry(ca, sa, b0, b1, b2))
        _put_row(out, 3, _ry2(ca, sa, w0, w1, w2))
        _put_row(out, 4, _ry1(ca, sa, b0, b1, b2))
        _put_row(out, 5, _ry(ca, sa, bb0, bb1, bb2))


@njit(cache=True)
def _slider_motion_kernel(home, guide_x, c, rods, k1, k2, angles, rates, accels, out):
    """Compiled inverse kinematics with derivatives: ``out[n] = (q1, q2, q1', q2', q1'', q2'')``.

    The derivative route (4.54)-(4.64) for the mode's two angles (a, b):
    ``B' = B_a a' + B_b b'``, ``B'' = B_a a'' + B_b b'' + B_aa a'^2 + 2 B_ab a' b' + B_bb b'^2``.
    Returns the index of the first unreachable sample, or -1.
    """
    d = np.empty((6, 3))
    for n in range(angles.shape[0]):
        a, b = angles[n, k1], angles[n, k2]
        ad, bd = rates[n, k1], rates[n, k2]
        add, bdd = accels[n, k1], accels[n, k2]
        ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
        for leg in range(2):
            _rotate_mode2(k1, ca, sa, cb, sb, home[leg, 0], home[leg, 1], home[leg, 2], d)
            x, y, z = d[0, 0], d[0, 1], d[0, 2]
            xd = d[1, 0] * ad + d[2, 0] * bd
            yd = d[1, 1] * ad + d[2, 1] * bd
            zd = d[1, 2] * ad + d[2, 2] * bd
            xdd = d[1, 0] * add + d[2, 0] * bdd + d[3, 0] * ad * ad + 2 * d[4, 0] * ad * bd + d[5, 0] * bd * bd
            ydd = d[1, 1] * add + d[2, 1] * bdd + d[3, 1] * ad * ad + 2 * d[4, 1] * ad * bd + d[5, 1] * bd * bd
            zdd = d[1, 2] * add + d[2, 2] * bdd + d[3, 2] * ad * ad + 2 * d[4, 2] * ad * bd + d[5, 2] * bd * bd
            ok, q, qd, qdd = _slider_from_point(x, y, z, xd, yd, zd, xdd, ydd, zdd, guide_x[leg], c, rods[leg])
            if not ok:
                return n
            out[n, leg] = q
            out[n, 2 + leg] = qd
            out[n, 4 + leg] = qdd
    return -1


@njit(cache=True, inline="always")
def _slider_from_point(x, y, z, xd, yd, zd, xdd, ydd, zdd, guide_x, c, rod):
    """Slider position, rate and acceleration (minus branch, 4.48) of a platform point moving as given.

    ``q = z - sqrt(L^2 - (x - x_A)^2 - (y + c)^2)`` differentiated twice; ``ok`` is False when the
    point is out of the rod's reach.
    """
    dx, dy = x - guide_x, y + c
    rad = rod * rod - dx * dx - dy * dy
    if not rad > 0.0:
        return False, np.nan, np.nan, np.nan
    root = np.sqrt(rad)
    first = dx * xd + dy * yd
    return (True, z - root, zd + first / root,
            zdd + (dx * xdd + xd * xd + dy * ydd + yd * yd) / root + first * first / root**3)  # fmt: skip


@njit(cache=True, inline="always")
def locked_slider_motion(home, guide_x, c, rods, theta, d, out):
    """Mode 2 with psi_y locked at 0 (the built robot): the sliders as functions of psi_z = ``theta``.

    ``out`` (6,) = (q1, q2, dq1/dtheta, dq2/dtheta, d2q1/dtheta2, d2q2/dtheta2): the derivative route of
    :func:`_slider_motion_kernel` for a unit rate of psi_z; ``d`` is (6, 3) scratch. Returns False when
    a leg cannot reach.
    """
    ct, st = np.cos(theta), np.sin(theta)
    for leg in range(2):
        _rotate_mode2(1, 1.0, 0.0, ct, st, home[leg, 0], home[leg, 1], home[leg, 2], d)
        ok, q, qd, qdd = _slider_from_point(d[0, 0], d[0, 1], d[0, 2], d[2, 0], d[2, 1], d[2, 2],
                                            d[5, 0], d[5, 1], d[5, 2], guide_x[leg], c, rods[leg])  # fmt: skip
        if not ok:
            return False
        out[leg] = q
        out[2 + leg] = qd
        out[4 + leg] = qdd
    return True


def slider_motion(geometry: AnkleGeometry, mode, angles: ArrayLike, rates: ArrayLike, accels: ArrayLike) -> NDArray:
    """``(n, 6)``: q1, q2, q1', q2', q1'', q2'' for angle samples ``(n, 3)`` (compiled derivative route).

    Raises the named :class:`UnreachablePoseError` of the first unreachable sample.
    """
    m = check_mode(geometry, mode)
    k1, k2 = m.active_axes
    a = np.ascontiguousarray(angles, dtype=float)
    out = np.zeros((a.shape[0], 6))
    bad = _slider_motion_kernel(
        geometry.home_points, geometry.guide_x, geometry.c, geometry.rod_lengths, k1, k2, a,
        np.ascontiguousarray(rates, dtype=float), np.ascontiguousarray(accels, dtype=float), out,
    )  # fmt: skip
    if bad >= 0:
        solve_inverse_kinematics(geometry, m, a[bad], allow_beyond_range=True)  # raises, naming the leg
    return out


def _polynomial_fallback(geometry, mode, q, seed) -> ForwardKinematicsResult:
    from rehabkit.mechanisms.ankle.fk_polynomial import solve_forward_displacement

    solutions = solve_forward_displacement(geometry, mode, q)
    best = solutions.working_mode(reference=seed)
    if best is None:
        raise UnreachablePoseError(
            f"no working assembly mode for q1={q[0] * 1e3:.6g} mm, q2={q[1] * 1e3:.6g} mm "
            f"({len(solutions.assembly_modes)} real solutions, none with |angles| < 90 deg)"
        )
    residual = float(np.max(np.abs(solve_inverse_kinematics(geometry, mode, best.angles, True) - q)))
    if residual > 1e-9:
        raise ConvergenceError(
            f"forward kinematics for q1={q[0] * 1e3:.6g} mm, q2={q[1] * 1e3:.6g} mm reached a residual of "
            f"{residual * 1e3:.3g} mm (limit 1e-6 mm)"
        )
    return ForwardKinematicsResult(best.angles, best.points, 0, residual, "polynomial")
