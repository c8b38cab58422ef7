"""Inverse kinematics and the real-time forward kinematics of the ankle robot.

* Inverse displacement, eqs. (4.48)-(4.52): ``q_i = Z_i - sqrt(radicand_i)``
  (minus branch, deviation D2) with ``B_i = R B_i(home)`` and
  ``R = R_y R_z R_x``.
* Inverse velocity and acceleration by differentiating the closed form,
  eqs. (4.54)-(4.64). The screw-theory route is in
  :mod:`rehabkit.mechanisms.ankle.velocity`; tests hold the two together.
* Forward kinematics for real-time use: Newton's method in the mode's two
  platform angles with the residual ``IK(psi) - q`` and the analytic Jacobian
  ``dq/dpsi``, seeded from the previous pose (the thesis computes the platform
  pose from the encoders in real time, §6.6). It falls back to the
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
    check_rates,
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

ROTATION_ORDER = "yzx"
"""The rotation of the platform, eq. (4.51): R = R_y(psi_y) R_z(psi_z) R_x(psi_x)."""

NEWTON_TOLERANCE = 1e-12
"""Newton stops when every |IK(psi) - q| is below this (m).

One picometre is about a thousand times the rounding of q in double precision.
"""


def platform_points(geometry: AnkleGeometry, angles: ArrayLike) -> NDArray:
    """``(..., 2, 3)`` platform points ``B_i = R(psi) B_i(home)``, eq. (4.50) of the ankle thesis.

    Parameters
    ----------
    geometry : AnkleGeometry
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad), not validated.

    Returns
    -------
    ndarray, shape (..., 2, 3)
        B1 and B2 (m).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> (platform_points(g, np.radians([20.0, 10.0, 0.0])) * 1e3).round(4).tolist()
    [[-31.6641, -55.6056, 160.7151], [84.7224, -55.6056, 140.193]]
    """
    r = rotation_from_angles(angles, ROTATION_ORDER)
    return np.einsum("...ij,kj->...ki", r, geometry.home_points)


def platform_outline(geometry: AnkleGeometry, angles: ArrayLike) -> NDArray:
    """``(..., 4, 3)`` corners of the foot plate, for drawing.

    A rectangle in the platform's plane (Y = 0 at home) from O forward past the platform points,
    15 % wider and longer than they span, rotated by R(psi).

    Parameters
    ----------
    geometry : AnkleGeometry
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad).

    Returns
    -------
    ndarray, shape (..., 4, 3)
        The corners (m), in order around the plate.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> (platform_outline(load_ankle("prototype"), [0.0, 0.0, 0.0]) * 1e3).round(4).tolist()
    [[-67.9546, 0.0, 0.0], [67.9546, 0.0, 0.0], [67.9546, 0.0, 186.9668], [-67.9546, 0.0, 186.9668]]
    """
    half_x, length = abs(geometry.home_points[0, 0]) * 1.15, geometry.home_points[0, 2] * 1.15
    corners = np.array([[-half_x, 0, 0], [half_x, 0, 0], [half_x, 0, length], [-half_x, 0, length]])
    return np.einsum("...ij,kj->...ki", rotation_from_angles(angles, ROTATION_ORDER), corners)


def _offsets(geometry: AnkleGeometry, points: NDArray) -> tuple[NDArray, NDArray]:
    """``(X_i - X_Ai, Y_i + c)`` for both legs."""
    dx = points[..., :, 0] - geometry.guide_x
    dy = points[..., :, 1] + geometry.c
    return dx, dy


def leg_radicands(geometry: AnkleGeometry, points: ArrayLike) -> NDArray:
    """``d_i^2 - (X_i - X_Ai)^2 - (Y_i + c)^2`` for both legs (m^2), eqs. (4.48)-(4.49) of the ankle thesis.

    Negative: leg i cannot reach B_i. Zero: the rod is perpendicular to its
    guide, a type-1 singularity.

    Parameters
    ----------
    geometry : AnkleGeometry
    points : array_like, shape (..., 2, 3)
        B1, B2 (m).

    Returns
    -------
    ndarray, shape (..., 2)
        m^2.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> (leg_radicands(g, g.home_points) * 1e6).round(4).tolist()  # mm^2
    [29178.2742, 29178.2742]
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
    """Slider positions ``q = (q1, q2)`` (m) for platform angles (rad), eqs. (4.48)-(4.52) of the ankle thesis.

    ``q_i = Z_i - sqrt(radicand_i)``: the minus branch of (4.48)-(4.49), the carriage behind its
    platform point (deviation D2).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
        The angle the mode does not move must be zero.
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad).
    allow_beyond_range : bool
        Skip the range-of-motion check.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(q1, q2)`` (m).

    Raises
    ------
    InvalidParameterError
        An invalid mode, a non-finite angle, or a non-zero angle the mode does not move.
    LimitExceededError
        An angle is beyond the range of motion (unless ``allow_beyond_range``).
    UnreachablePoseError
        A leg's radicand is negative; the message names the leg and the value.

    Examples
    --------
    The prototype at home and at 30 deg of flexion (the physical test's peak):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> (solve_inverse_kinematics(g, 1, np.radians([[0.0, 0.0, 0.0], [30.0, 0.0, 0.0]])) * 1e3).round(4).tolist()
    [[-8.2367, -8.2367], [-56.4361, -56.4361]]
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
    """Slider rates ``q'`` (m/s) by differentiating the closed-form IK, eqs. (4.54)-(4.58) of the ankle thesis.

    The derivative route; :func:`rehabkit.mechanisms.ankle.velocity.inverse_velocity` is the
    screw-theory route, and a test holds the two together.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad).
    rates : array_like, shape (..., 3)
        Their rates (rad/s); the angle the mode does not move must have zero rate.
    allow_beyond_range : bool
        Skip the range-of-motion check of ``angles``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(q1', q2')`` (m/s).

    Raises
    ------
    InvalidParameterError, LimitExceededError, UnreachablePoseError
        As :func:`solve_inverse_kinematics`.

    Examples
    --------
    Mode 1 at (20, 10) deg with rates (100, 50) deg/s (``docs/ankle-kinematics.md``):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> qd = inverse_velocity_by_derivative(g, 1, np.radians([20.0, 10.0, 0.0]), np.radians([100.0, 50.0, 0.0]))
    >>> (qd * 1e3).round(6).tolist()  # mm/s
    [-76.849886, -245.956079]
    """
    m = check_mode(geometry, mode)
    a = check_pose(geometry, m, angles, allow_beyond_range)
    ad = check_rates(m, rates)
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
    """Slider accelerations ``q''`` (m/s^2) by differentiating twice, eqs. (4.60)-(4.64) of the ankle thesis.

    Uses the rod lengths d_i where (4.60)-(4.61) print "d" (D4) and the
    corrected second-derivative matrices (4.64) (D3).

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
        As :func:`solve_inverse_kinematics`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> qdd = inverse_acceleration_by_derivative(g, 1, np.radians([20.0, 10.0, 0.0]), np.radians([60.0, -30.0, 0.0]),
    ...                                          np.radians([200.0, 100.0, 0.0]))
    >>> (qdd * 1e3).round(4).tolist()  # mm/s^2
    [-114.4614, -526.7345]
    """
    m = check_mode(geometry, mode)
    a = check_pose(geometry, m, angles, allow_beyond_range)
    ad = check_rates(m, rates)
    add = check_rates(m, accels, order=2)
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

    Column k is ``q'`` for a unit rate of the k-th active angle (the derivative route,
    eqs. (4.54)-(4.58)). Its determinant vanishes at a type-2 singularity of the mode.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad); not checked against the range of motion.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        Rows: q1, q2; columns: the mode's two angles (m/rad).

    Raises
    ------
    InvalidParameterError, UnreachablePoseError
        As :func:`solve_inverse_kinematics`.

    Examples
    --------
    At home the mode-1 Jacobian is regular; the mode-2 one has rank 1 (the type-2 singularity of D10):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> (actuation_jacobian(g, 1, [0.0, 0.0, 0.0]) * 1e3).round(5).tolist()  # mm/rad
    [[-95.60645, 112.65777], [-95.60645, -112.65777]]
    >>> (actuation_jacobian(g, 2, [0.0, 0.0, 0.0]) * 1e3).round(5).tolist()
    [[112.65777, -34.74895], [-112.65777, 34.74895]]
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

    Attributes
    ----------
    angles : ndarray, shape (3,)
        ``(psi_x, psi_y, psi_z)`` (rad).
    points : ndarray, shape (2, 3)
        B1 and B2 (m).
    iterations : int
        Newton iterations (0 from the polynomial fallback).
    residual : float
        Largest ``|IK(angles) - q|`` (m).
    method : str
        ``"newton"`` or ``"polynomial"``.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> result = solve_forward_kinematics(g, 2, solve_inverse_kinematics(g, 2, [0.0, 0.0, 0.0]))
    >>> result.angles.tolist(), result.method, result.iterations
    ([0.0, 0.0, 0.0], 'newton', 0)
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
    returned instead (``method="polynomial"``, :mod:`~rehabkit.mechanisms.ankle.fk_polynomial`).
    The residual is ``IK(psi) - q``, eqs. (4.48)-(4.52), and the Jacobian ``dq/dpsi`` (4.54).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    q : array_like, shape (2,)
        Slider positions (m).
    seed : array_like, shape (3,), optional
        The previous pose (rad); the mode's locked angle is set to zero.
    tolerance : float
        Newton stops when every ``|IK(psi) - q|`` is below this (m).
    max_iterations : int
        Newton's iteration limit before the fallback.

    Returns
    -------
    ForwardKinematicsResult

    Raises
    ------
    InvalidParameterError
        ``q`` is not two finite numbers, or ``seed`` is not finite.
    UnreachablePoseError
        No working assembly mode exists for ``q``.
    ConvergenceError
        The polynomial fallback's pose misses ``q`` by more than 1e-9 m.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> q = solve_inverse_kinematics(g, 1, np.radians([20.0, 10.0, 0.0]))
    >>> result = solve_forward_kinematics(g, 1, q, seed=[0.3, 0.2, 0.0])
    >>> np.degrees(result.angles).round(9).tolist(), result.method, result.residual < 1e-12
    ([20.0, 10.0, 0.0], 'newton', True)
    >>> solve_forward_kinematics(g, 1, [0.3, 0.3])
    Traceback (most recent call last):
    ...
    rehabkit.errors.UnreachablePoseError: no working assembly mode for q1=300 mm, q2=300 mm (4 real solutions, none
    with |angles| < 90 deg)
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

    The compiled twin of :func:`solve_inverse_kinematics`, :func:`inverse_velocity_by_derivative` and
    :func:`inverse_acceleration_by_derivative` (eqs. (4.48)-(4.64)) over a trajectory; the angles are
    not checked against the mode or the range of motion.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles, rates, accels : array_like, shape (n, 3)
        Platform angles (rad), rates (rad/s) and accelerations (rad/s^2).

    Returns
    -------
    ndarray, shape (n, 6)
        m, m/s, m/s^2.

    Raises
    ------
    UnreachablePoseError
        The named error of the first unreachable sample.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> angles = np.zeros((3, 3))
    >>> angles[:, 0] = np.radians([0.0, 10.0, 20.0])
    >>> (slider_motion(g, 1, angles, np.zeros((3, 3)), np.zeros((3, 3)))[:, :2] * 1e3).round(4).tolist()
    [[-8.2367, -8.2367], [-24.4247, -24.4247], [-40.2469, -40.2469]]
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
