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
    "leg_radicands",
    "solve_inverse_kinematics",
    "inverse_velocity_by_derivative",
    "inverse_acceleration_by_derivative",
    "actuation_jacobian",
    "ForwardKinematicsResult",
    "solve_forward_kinematics",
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


@njit(cache=True)
def _rotation_factors(psi, r):
    """``r[0..2]`` = R_x, R_y, R_z and ``r[3..5]`` their derivatives by their own angle."""
    for k in range(6):
        for i in range(3):
            for j in range(3):
                r[k, i, j] = 0.0
    cx, sx = np.cos(psi[0]), np.sin(psi[0])
    cy, sy = np.cos(psi[1]), np.sin(psi[1])
    cz, sz = np.cos(psi[2]), np.sin(psi[2])
    r[0, 0, 0], r[0, 1, 1], r[0, 1, 2], r[0, 2, 1], r[0, 2, 2] = 1.0, cx, -sx, sx, cx
    r[1, 1, 1], r[1, 0, 0], r[1, 0, 2], r[1, 2, 0], r[1, 2, 2] = 1.0, cy, sy, -sy, cy
    r[2, 2, 2], r[2, 0, 0], r[2, 0, 1], r[2, 1, 0], r[2, 1, 1] = 1.0, cz, -sz, sz, cz
    r[3, 1, 1], r[3, 1, 2], r[3, 2, 1], r[3, 2, 2] = -sx, -cx, cx, -sx
    r[4, 0, 0], r[4, 0, 2], r[4, 2, 0], r[4, 2, 2] = -sy, cy, -cy, -sy
    r[5, 0, 0], r[5, 0, 1], r[5, 1, 0], r[5, 1, 1] = -sz, -cz, cz, -sz


@njit(cache=True)
def _newton_kernel(home, guide_x, c, rods, k1, k2, q, seed, tolerance, max_iterations, out, pts):
    """Compiled Newton iteration of :func:`solve_forward_kinematics` (same equations as the NumPy IK).

    ``R = R_y R_z R_x`` (4.51); the residual is ``IK(psi) - q`` and the
    Jacobian the derivative route (4.54) for unit rates of the two active
    angles. Steps are least squares with a singular-value cut-off and never
    rotate more than 0.2 rad. Returns
    ``(iterations, residual)``, iterations -1 on failure.
    """
    psi = seed.copy()
    r = np.empty((6, 3, 3))
    order = (1, 2, 0)  # R = R_y R_z R_x: factor indices into r
    jac = np.empty((2, 2))
    res = np.empty(2)
    for iteration in range(max_iterations + 1):
        _rotation_factors(psi, r)
        rot = r[1] @ r[2] @ r[0]
        ok = True
        residual = 0.0
        sq = np.empty(2)
        for i in range(2):
            for a in range(3):
                pts[i, a] = rot[a, 0] * home[i, 0] + rot[a, 1] * home[i, 1] + rot[a, 2] * home[i, 2]
            rad = rods[i] ** 2 - (pts[i, 0] - guide_x[i]) ** 2 - (pts[i, 1] + c) ** 2
            if not rad > 0.0:
                ok = False
                break
            sq[i] = np.sqrt(rad)
            res[i] = pts[i, 2] - sq[i] - q[i]
            residual = max(residual, abs(res[i]))
        if not ok:
            return -1, np.inf
        if residual <= tolerance:
            for a in range(3):
                out[a] = psi[a]
            return iteration, residual
        if iteration == max_iterations:
            break
        for col in range(2):
            k = k1 if col == 0 else k2
            # dR/dpsi_k: replace factor k of R_y R_z R_x by its derivative
            f0 = r[order[0] + 3] if order[0] == k else r[order[0]]
            f1 = r[order[1] + 3] if order[1] == k else r[order[1]]
            f2 = r[order[2] + 3] if order[2] == k else r[order[2]]
            drot = f0 @ f1 @ f2
            for i in range(2):
                vx = drot[0, 0] * home[i, 0] + drot[0, 1] * home[i, 1] + drot[0, 2] * home[i, 2]
                vy = drot[1, 0] * home[i, 0] + drot[1, 1] * home[i, 1] + drot[1, 2] * home[i, 2]
                vz = drot[2, 0] * home[i, 0] + drot[2, 1] * home[i, 1] + drot[2, 2] * home[i, 2]
                jac[i, col] = vz + ((pts[i, 0] - guide_x[i]) * vx + (pts[i, 1] + c) * vy) / sq[i]
        # least squares through the eigen-decomposition of J^T J, dropping a
        # direction whose singular value is below 1e-10 of the largest (the
        # mode-2 home singularity): the step stays along what the actuators control
        a11 = jac[0, 0] ** 2 + jac[1, 0] ** 2
        a22 = jac[0, 1] ** 2 + jac[1, 1] ** 2
        a12 = jac[0, 0] * jac[0, 1] + jac[1, 0] * jac[1, 1]
        b1 = jac[0, 0] * res[0] + jac[1, 0] * res[1]
        b2 = jac[0, 1] * res[0] + jac[1, 1] * res[1]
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
            # eigenvector of the large eigenvalue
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
        psi[k1] -= s1
        psi[k2] -= s2
    return -1, residual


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
