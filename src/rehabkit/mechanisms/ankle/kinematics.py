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
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.lazy import lazy_import
from rehabkit.core.rotations import (
    rotation_ddot_from_angles,
    rotation_dot_from_angles,
    rotation_from_angles,
)
from rehabkit.errors import ConvergenceError, InvalidParameterError, UnreachablePoseError
from rehabkit.mechanisms.ankle.geometry import (
    ANGLE_NAMES,
    AnkleGeometry,
    OperatingMode,
    check_mode,
    check_pose,
)

# compiled on first use: inverse kinematics alone never needs numba
_kernels = lazy_import("rehabkit.mechanisms.ankle._kinematics_kernels")
_fk_polynomial = lazy_import("rehabkit.mechanisms.ankle.fk_polynomial")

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
    geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike, allow_beyond_range: bool = False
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
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    angles: ArrayLike,
    rates: ArrayLike,
    allow_beyond_range: bool = False,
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
    mode: OperatingMode | int,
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


def actuation_jacobian(geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike) -> NDArray:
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
    mode: OperatingMode | int,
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
    out = np.empty(3)
    pts = np.empty((2, 3))
    iterations, residual = _kernels.newton_kernel(
        geometry.kinematic_params(m), qq, psi, tolerance, max_iterations, out, pts
    )
    if iterations >= 0:
        return ForwardKinematicsResult(out, pts, int(iterations), float(residual), "newton")
    return _polynomial_fallback(geometry, m, qq, psi)


def slider_motion(
    geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike, rates: ArrayLike, accels: ArrayLike
) -> NDArray:
    """``(n, 6)``: q1, q2, q1', q2', q1'', q2'' for angle samples ``(n, 3)`` (compiled derivative route).

    Raises the named :class:`UnreachablePoseError` of the first unreachable sample.
    """
    m = check_mode(geometry, mode)
    a = np.ascontiguousarray(angles, dtype=float)
    out = np.zeros((a.shape[0], 6))
    bad = _kernels.slider_motion_kernel(
        geometry.kinematic_params(m), a, np.ascontiguousarray(rates, dtype=float),
        np.ascontiguousarray(accels, dtype=float), out,
    )
    if bad >= 0:
        solve_inverse_kinematics(geometry, m, a[bad], allow_beyond_range=True)  # raises, naming the leg
    return out


def _polynomial_fallback(geometry, mode, q, seed) -> ForwardKinematicsResult:
    solutions = _fk_polynomial.solve_forward_displacement(geometry, mode, q)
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
