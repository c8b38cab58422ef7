"""Joint-space polynomial trajectories of the biped thesis (§2.6): cubic, cubic through a via point, quintic.

Each generator returns position, velocity and acceleration ``(q, qd, qdd)`` at
the given times. Coefficients are kept in ascending powers of the *local*
time ``tau = t - t0`` (the thesis's closed forms assume ``t0 = 0``: eqs.
(2.103)-(2.123), (2.137)-(2.150), (2.177)-(2.188)); the general-``t0`` matrix
forms (2.136) and (2.176) are available in :func:`boundary_value_matrix` and
:func:`boundary_value_coefficients`, which work in absolute time as the thesis
writes them and serve as an independent second route.

Boundary values (positions, velocities, accelerations) may be arrays, for
several joints at once; results then have the shape ``t.shape + value.shape``.

Corrections of the thesis implemented here (see the G rows of the deviation
notes):

* (2.110) prints ``a3 = -2(pf - p0)/lf^3 + (p'f - p'0)/lf^2``; the end-velocity
  condition (2.106) needs ``(p'f + p'0)``, which the thesis itself prints in
  (2.150).
* (2.160) prints the acceleration continuity at the via point as
  ``2 a12 + 6 a13 tf1 = a22``; the second segment's initial acceleration is
  ``2 a22``. The printed solution (2.161)-(2.168) satisfies the corrected
  equation (and not the printed one), so it is used as printed.
* (4.8)-(4.9) swap the roles of the initial and final accelerations
  (``3 alpha_f - alpha_i``, ``3 alpha_f - 2 alpha_i``); (2.186)-(2.187) are the
  correct ones and are used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError

__all__ = [
    "KINDS",
    "TIME_TOLERANCE",
    "PolynomialSegment",
    "PointToPoint",
    "boundary_value_matrix",
    "boundary_value_coefficients",
    "cubic",
    "cubic_coefficients",
    "cubic_segment",
    "cubic_via",
    "cubic_via_coefficients",
    "cubic_via_segments",
    "point_to_point",
    "polynomial_derivatives",
    "quintic",
    "quintic_coefficients",
    "quintic_segment",
    "rest_to_rest_profile",
]

KINDS = ("cubic", "quintic")
"""Rest-to-rest profiles offered by :class:`PointToPoint`."""

TIME_TOLERANCE = 1e-9
"""Slack (s, relative to max(1, |t|)) on a segment's time window.

Times built by summing sampled steps carry rounding of order 1e-15 relative; 1e-9 is far below any
control period and far above that rounding.
"""


def _finite_array(name: str, value: ArrayLike) -> NDArray:
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise InvalidParameterError(f"{name} must be finite, got {value!r}")
    return a


def _duration(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number of seconds, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidParameterError(f"{name} must be a finite duration > 0 s, got {value!r}")
    return v


def _time(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise InvalidParameterError(f"{name} must be finite, got {value!r}")
    return v


def _check_window(tt: NDArray, t0: float, tf: float) -> None:
    """Refuse times outside ``[t0, tf]`` beyond :data:`TIME_TOLERANCE`."""
    if not tt.size:
        return
    slack = TIME_TOLERANCE * max(1.0, abs(t0), abs(tf))
    lo, hi = float(tt.min()), float(tt.max())
    if lo < t0 - slack or hi > tf + slack:
        bad = lo if lo < t0 - slack else hi
        raise InvalidParameterError(
            f"time t = {bad} s is outside the trajectory's interval [{t0}, {tf}] s (pass extrapolate=True)"
        )


def _horner(c: NDArray, x: NDArray, shape: tuple[int, ...]) -> NDArray:
    """``sum_k c[k] x^k`` by Horner's rule, broadcast to ``shape``."""
    out = np.broadcast_to(c[-1], shape).astype(float)
    for ck in c[-2::-1]:
        out = out * x + ck
    return out


def polynomial_derivatives(coefficients: ArrayLike, tau: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Value and first two derivatives of ``q(tau) = sum_k a_k tau^k``.

    The cubic and its derivatives are eqs. (2.100)-(2.102) / (2.130)-(2.131) of the biped thesis;
    the quintic is (2.111) / (2.169) / (4.4).

    Parameters
    ----------
    coefficients : array_like, shape (k + 1, ...)
        ``a_0 ... a_k`` in ascending powers; trailing axes are value axes (joints).
    tau : array_like
        Parameter (local time) values.

    Returns
    -------
    q, qd, qdd : ndarray, shape ``tau.shape + coefficients.shape[1:]``

    Raises
    ------
    InvalidParameterError
        No coefficient.

    Examples
    --------
    ``q = 1 + 2 tau + 3 tau^2`` at tau = 0 and 1:

    >>> [v.tolist() for v in polynomial_derivatives([1.0, 2.0, 3.0], [0.0, 1.0])]
    [[1.0, 6.0], [2.0, 8.0], [6.0, 6.0]]
    """
    c = np.asarray(coefficients, dtype=float)
    if c.ndim == 0 or c.shape[0] == 0:
        raise InvalidParameterError("polynomial coefficients need at least one entry a_0")
    tt = np.asarray(tau, dtype=float)
    vshape = c.shape[1:]
    shape = tt.shape + vshape
    x = tt.reshape(tt.shape + (1,) * len(vshape))
    k = np.arange(c.shape[0], dtype=float).reshape((-1,) + (1,) * len(vshape))
    d1 = k[1:] * c[1:]  # d1[j] = (j + 1) a_{j+1}
    d2 = k[1:-1] * d1[1:]  # d2[j] = (j + 1)(j + 2) a_{j+2}
    none = np.zeros((1,) + vshape)
    return (
        _horner(c, x, shape),
        _horner(d1 if d1.shape[0] else none, x, shape),
        _horner(d2 if d2.shape[0] else none, x, shape),
    )


def cubic_coefficients(
    q0: ArrayLike, qf: ArrayLike, duration: float, *, v0: ArrayLike = 0.0, vf: ArrayLike = 0.0
) -> NDArray:
    """Coefficients of the cubic with given end positions and velocities, eqs. (2.147)-(2.150) of the biped thesis.

    ``a0 = q0``, ``a1 = v0``, ``a2 = 3(qf - q0)/T^2 - 2 v0/T - vf/T``,
    ``a3 = -2(qf - q0)/T^3 + (vf + v0)/T^2``, the same as (2.107)-(2.110) with
    the sign of (2.110) corrected (deviation G1); with ``v0 = vf = 0`` they are
    the rest-to-rest (2.141)-(2.144).

    Parameters
    ----------
    q0, qf : array_like
        Start and end positions (broadcast together with ``v0``, ``vf``).
    duration : float
        ``T = tf - t0 > 0`` (s).
    v0, vf : array_like
        Start and end velocities.

    Returns
    -------
    ndarray, shape (4, ...)
        ``a0 .. a3`` in ascending powers of ``t - t0``.

    Raises
    ------
    InvalidParameterError
        ``duration`` is not a finite time > 0, or a boundary value is not finite.

    Examples
    --------
    >>> cubic_coefficients(0.0, 1.0, 2.0).tolist()
    [0.0, 0.0, 0.75, -0.25]
    >>> cubic_coefficients(0.0, 1.0, 2.0, v0=0.5).tolist()
    [0.0, 0.5, 0.25, -0.125]
    """
    T = _duration("cubic duration tf - t0", duration)
    q0, qf, v0, vf = np.broadcast_arrays(
        _finite_array("q0", q0), _finite_array("qf", qf), _finite_array("v0", v0), _finite_array("vf", vf)
    )
    dq = qf - q0
    a2 = 3.0 * dq / T**2 - 2.0 * v0 / T - vf / T
    a3 = -2.0 * dq / T**3 + (vf + v0) / T**2
    return np.stack([q0, v0, a2, a3]).astype(float)


def quintic_coefficients(
    q0: ArrayLike,
    qf: ArrayLike,
    duration: float,
    *,
    v0: ArrayLike = 0.0,
    vf: ArrayLike = 0.0,
    alpha0: ArrayLike = 0.0,
    alphaf: ArrayLike = 0.0,
) -> NDArray:
    """Coefficients of the quintic with given end positions, velocities and accelerations.

    Eqs. (2.183)-(2.188) of the biped thesis.

    With ``T = tf - t0``::

        a0 = q0,  a1 = v0,  a2 = alpha0 / 2
        a3 = [20 qf - 20 q0 - (8 vf + 12 v0) T - (3 alpha0 - alphaf) T^2] / (2 T^3)
        a4 = [30 q0 - 30 qf + (14 vf + 16 v0) T + (3 alpha0 - 2 alphaf) T^2] / (2 T^4)
        a5 = [12 qf - 12 q0 - (6 vf + 6 v0) T - (alpha0 - alphaf) T^2] / (2 T^5)

    These equal (2.118)-(2.123). The chapter-4 restatement (4.5)-(4.10) swaps
    the accelerations in a3 and a4 (deviation G2); it is not used.

    Parameters
    ----------
    q0, qf : array_like
        Start and end positions (broadcast together with the other boundary values).
    duration : float
        ``T = tf - t0 > 0`` (s).
    v0, vf : array_like
        Start and end velocities.
    alpha0, alphaf : array_like
        Start and end accelerations.

    Returns
    -------
    ndarray, shape (6, ...)
        ``a0 .. a5`` in ascending powers of ``t - t0``.

    Raises
    ------
    InvalidParameterError
        ``duration`` is not a finite time > 0, or a boundary value is not finite.

    Examples
    --------
    The rest-to-rest quintic over 1 s is ``10 t^3 - 15 t^4 + 6 t^5``:

    >>> quintic_coefficients(0.0, 1.0, 1.0).tolist()
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0]
    """
    T = _duration("quintic duration tf - t0", duration)
    q0, qf, v0, vf, al0, alf = np.broadcast_arrays(
        _finite_array("q0", q0),
        _finite_array("qf", qf),
        _finite_array("v0", v0),
        _finite_array("vf", vf),
        _finite_array("alpha0", alpha0),
        _finite_array("alphaf", alphaf),
    )
    a3 = (20.0 * qf - 20.0 * q0 - (8.0 * vf + 12.0 * v0) * T - (3.0 * al0 - alf) * T**2) / (2.0 * T**3)
    a4 = (30.0 * q0 - 30.0 * qf + (14.0 * vf + 16.0 * v0) * T + (3.0 * al0 - 2.0 * alf) * T**2) / (2.0 * T**4)
    a5 = (12.0 * qf - 12.0 * q0 - (6.0 * vf + 6.0 * v0) * T - (al0 - alf) * T**2) / (2.0 * T**5)
    return np.stack([q0, v0, al0 / 2.0, a3, a4, a5]).astype(float)


def cubic_via_coefficients(
    q0: ArrayLike, qv: ArrayLike, qf: ArrayLike, tf1: float, tf2: float | None = None
) -> tuple[NDArray, NDArray]:
    """Two cubic segments ``q0 -> qv -> qf``, at rest at both ends, C2 at the via point.

    Eqs. (2.151)-(2.168) of the biped thesis.

    Conditions (2.153)-(2.160): positions at the three points, zero velocity at
    the start and the end, equal velocity and equal acceleration at the via
    point; the acceleration condition is ``2 a12 + 6 a13 tf1 = 2 a22`` (the
    thesis prints ``= a22``, deviation G3). For ``tf1 = tf2 = tf`` this is the
    thesis's solution (2.161)-(2.168)::

        a10 = q0,  a11 = 0,  a12 = (12 qv - 3 qf - 9 q0)/(4 tf^2),  a13 = (-8 qv + 3 qf + 5 q0)/(4 tf^3)
        a20 = qv,  a21 = (3 qf - 3 q0)/(4 tf),  a22 = (-12 qv + 6 qf + 6 q0)/(4 tf^2),
        a23 = (8 qv - 5 qf - 3 q0)/(4 tf^3)

    For ``tf1 != tf2`` the thesis gives no solution; the same eight equations
    solved symbolically give, with ``d0 = qv - q0``, ``df = qf - qv``,
    ``S = tf1 + tf2``::

        a12 = 3 [d0 (2 tf1 tf2 + tf2^2) - df tf1^2] / (2 tf1^2 tf2 S)
        a13 = [3 df tf1^2 - d0 (4 tf1 tf2 + tf2^2)] / (2 tf1^3 tf2 S)
        a21 = 3 (d0 tf2^2 + df tf1^2) / (2 tf1 tf2 S)
        a22 = 3 (df tf1 - d0 tf2) / (tf1 tf2 S)
        a23 = [3 d0 tf2^2 - df (tf1^2 + 4 tf1 tf2)] / (2 tf1 tf2^3 S)

    Parameters
    ----------
    q0, qv, qf : array_like
        Start, via and end positions.
    tf1, tf2 : float
        Durations (s) of the two segments, each in its own local time; ``tf2``
        defaults to ``tf1``.

    Returns
    -------
    (ndarray, ndarray), each shape (4, ...)
        Coefficients of segment 1 (local time ``t - t0``) and of segment 2
        (local time ``t - t0 - tf1``).

    Raises
    ------
    InvalidParameterError
        A duration is not a finite time > 0, or a position is not finite.

    Examples
    --------
    >>> first, second = cubic_via_coefficients(0.0, 1.0, 0.5, 1.0)
    >>> first.tolist(), second.tolist()
    ([0.0, 0.0, 2.625, -1.625], [1.0, 0.375, -2.25, 1.375])
    """
    t1 = _duration("first segment duration tf1", tf1)
    t2 = t1 if tf2 is None else _duration("second segment duration tf2", tf2)
    q0, qv, qf = np.broadcast_arrays(_finite_array("q0", q0), _finite_array("qv", qv), _finite_array("qf", qf))
    zero = np.zeros_like(q0, dtype=float)
    if tf2 is None or t1 == t2:
        tf = t1
        seg1 = [q0, zero, (12 * qv - 3 * qf - 9 * q0) / (4 * tf**2), (-8 * qv + 3 * qf + 5 * q0) / (4 * tf**3)]
        seg2 = [
            qv,
            (3 * qf - 3 * q0) / (4 * tf),
            (-12 * qv + 6 * qf + 6 * q0) / (4 * tf**2),
            (8 * qv - 5 * qf - 3 * q0) / (4 * tf**3),
        ]
    else:
        d0, df, s = qv - q0, qf - qv, t1 + t2
        seg1 = [
            q0,
            zero,
            3 * (d0 * (2 * t1 * t2 + t2**2) - df * t1**2) / (2 * t1**2 * t2 * s),
            (3 * df * t1**2 - d0 * (4 * t1 * t2 + t2**2)) / (2 * t1**3 * t2 * s),
        ]
        seg2 = [
            qv,
            3 * (d0 * t2**2 + df * t1**2) / (2 * t1 * t2 * s),
            3 * (df * t1 - d0 * t2) / (t1 * t2 * s),
            (3 * d0 * t2**2 - df * (t1**2 + 4 * t1 * t2)) / (2 * t1 * t2**3 * s),
        ]
    return np.stack(seg1).astype(float), np.stack(seg2).astype(float)


def boundary_value_matrix(t0: float, tf: float, order: int) -> NDArray:
    """The boundary-condition matrix of (2.136) (``order = 2``, cubic) or (2.176) (``order = 3``) of the biped thesis.

    Rows: derivatives ``0 .. order-1`` at ``t0``, then the same at ``tf``;
    columns: the coefficients ``a_0 .. a_{2 order - 1}`` of the polynomial in
    *absolute* time ``t``. For example, ``order = 2`` gives
    ``[[1, t0, t0^2, t0^3], [0, 1, 2 t0, 3 t0^2], [1, tf, tf^2, tf^3], [0, 1, 2 tf, 3 tf^2]]``.
    The system has a unique solution when ``tf != t0``.

    Parameters
    ----------
    t0, tf : float
        Start and end times (s).
    order : int
        How many derivatives are given at each end, 1 to 4 (2: cubic, 3: quintic).

    Returns
    -------
    ndarray, shape (2 order, 2 order)

    Raises
    ------
    InvalidParameterError
        ``order`` is not 1..4, a time is not finite, or ``tf == t0``.

    Examples
    --------
    >>> boundary_value_matrix(1.0, 2.0, 2).tolist()
    [[1.0, 1.0, 1.0, 1.0], [0.0, 1.0, 2.0, 3.0], [1.0, 2.0, 4.0, 8.0], [0.0, 1.0, 4.0, 12.0]]
    """
    if order not in (1, 2, 3, 4):
        raise InvalidParameterError(f"boundary-condition order must be 1..4, got {order!r}")
    a, b = _time("t0", t0), _time("tf", tf)
    if b == a:
        raise InvalidParameterError(f"tf = {tf} s must differ from t0 = {t0} s")
    n = 2 * order
    rows = []
    for tau in (a, b):
        for d in range(order):
            row = np.zeros(n)
            for k in range(d, n):
                row[k] = math.perm(k, d) * tau ** (k - d)
            rows.append(row)
    return np.array(rows)


def boundary_value_coefficients(t0: float, tf: float, start: tuple[float, ...], end: tuple[float, ...]) -> NDArray:
    """Solve (2.136) / (2.176) of the biped thesis for the polynomial in absolute time that meets the boundary values.

    Parameters
    ----------
    t0, tf : float
        Start and end times (s).
    start, end : tuple of float
        ``(q, qd)`` for a cubic, ``(q, qd, qdd)`` for a quintic, at ``t0`` and ``tf``.

    Returns
    -------
    ndarray, shape (2 len(start),)
        Coefficients in ascending powers of ``t`` (not ``t - t0``). Far from
        ``t = 0`` this basis is ill-conditioned; the closed forms in local time
        (:func:`cubic_coefficients`, :func:`quintic_coefficients`) are preferred.

    Raises
    ------
    InvalidParameterError
        ``start`` and ``end`` differ in length or are empty, a value is not finite, or the times
        are not valid (:func:`boundary_value_matrix`).

    Examples
    --------
    The rest-to-rest cubic from 0 at t = 1 s to 1 at t = 2 s, in absolute time, ``5 - 12 t + 9 t^2 - 2 t^3``:

    >>> boundary_value_coefficients(1.0, 2.0, (0.0, 0.0), (1.0, 0.0)).round(9).tolist()
    [5.0, -12.0, 9.0, -2.0]
    """
    if len(start) != len(end) or len(start) == 0:
        raise InvalidParameterError(
            f"give as many start as end conditions (q, qd[, qdd]); got {len(start)} and {len(end)}"
        )
    rhs = np.concatenate([_finite_array("start conditions", start), _finite_array("end conditions", end)])
    return np.linalg.solve(boundary_value_matrix(t0, tf, len(start)), rhs)


@dataclass(frozen=True, eq=False)
class PolynomialSegment:
    """A polynomial ``q(t) = sum_k a_k (t - t0)^k`` valid on ``[t0, tf]``.

    Parameters
    ----------
    coefficients : ndarray, shape (k + 1, ...)
        ``a_0 .. a_k`` in ascending powers of ``t - t0``; trailing axes are value axes (joints).
        Copied and made read-only.
    t0, tf : float
        The window (s), ``tf > t0``.

    Raises
    ------
    InvalidParameterError
        A coefficient or time is not finite, there is no power axis, or ``tf <= t0``.

    Examples
    --------
    >>> seg = PolynomialSegment(np.array([0.0, 0.0, 0.75, -0.25]), 1.0, 3.0)
    >>> seg.degree, seg.duration, [float(v) for v in seg.evaluate(2.0)]
    (3, 2.0, [0.5, 0.75, 0.0])
    """

    coefficients: NDArray
    t0: float
    tf: float

    def __post_init__(self) -> None:
        c = _finite_array("polynomial coefficients", self.coefficients).copy()
        if c.ndim == 0:
            raise InvalidParameterError("polynomial coefficients must have a leading power axis")
        c.setflags(write=False)
        object.__setattr__(self, "coefficients", c)
        object.__setattr__(self, "t0", _time("t0", self.t0))
        object.__setattr__(self, "tf", _time("tf", self.tf))
        if not self.tf > self.t0:
            raise InvalidParameterError(f"segment end time tf = {self.tf} s must be after t0 = {self.t0} s")

    @property
    def duration(self) -> float:
        """``tf - t0`` (s)."""
        return self.tf - self.t0

    @property
    def degree(self) -> int:
        """The polynomial's degree k."""
        return self.coefficients.shape[0] - 1

    def evaluate(self, t: ArrayLike, *, extrapolate: bool = False) -> tuple[NDArray, NDArray, NDArray]:
        """``(q, qd, qdd)`` at times ``t`` (shape ``t.shape + value shape``).

        Times outside ``[t0, tf]`` (beyond :data:`TIME_TOLERANCE`) raise
        :class:`~rehabkit.errors.InvalidParameterError` unless ``extrapolate``.

        Parameters
        ----------
        t : array_like
            Times (s).
        extrapolate : bool
            Evaluate the polynomial outside its window too.

        Returns
        -------
        q, qd, qdd : ndarray

        Raises
        ------
        InvalidParameterError
            A time is not finite, or outside the window without ``extrapolate``.

        Examples
        --------
        >>> seg = cubic_segment(0.0, 1.0, 3.0, t0=1.0)
        >>> seg.evaluate(4.0)
        Traceback (most recent call last):
        ...
        rehabkit.errors.InvalidParameterError: time t = 4.0 s is outside the trajectory's interval [1.0, 3.0] s
        (pass extrapolate=True)
        >>> [float(v) for v in seg.evaluate(4.0, extrapolate=True)]
        [0.0, -2.25, -3.0]
        """
        tt = _finite_array("time t", t)
        if not extrapolate:
            _check_window(tt, self.t0, self.tf)
        return polynomial_derivatives(self.coefficients, tt - self.t0)


def cubic_segment(
    q0: ArrayLike, qf: ArrayLike, tf: float, *, v0: ArrayLike = 0.0, vf: ArrayLike = 0.0, t0: float = 0.0
) -> PolynomialSegment:
    """The cubic (2.124)-(2.127), (2.147)-(2.150) of the biped thesis from ``(q0, v0)`` at t0 to ``(qf, vf)`` at tf.

    Parameters
    ----------
    q0, qf : array_like
        Positions at ``t0`` and ``tf``.
    tf : float
        End time (s), after ``t0``.
    v0, vf : array_like
        Velocities at ``t0`` and ``tf``.
    t0 : float
        Start time (s).

    Returns
    -------
    PolynomialSegment
        Degree 3, on ``[t0, tf]``.

    Raises
    ------
    InvalidParameterError
        ``tf <= t0``, or a value is not finite.

    Examples
    --------
    >>> seg = cubic_segment(0.0, 1.0, 3.0, t0=1.0)
    >>> seg.coefficients.tolist(), (seg.t0, seg.tf)
    ([0.0, 0.0, 0.75, -0.25], (1.0, 3.0))
    """
    t0 = _time("t0", t0)
    tf = _time("tf", tf)
    return PolynomialSegment(cubic_coefficients(q0, qf, tf - t0, v0=v0, vf=vf), t0, tf)


def cubic(
    t: ArrayLike,
    q0: ArrayLike,
    qf: ArrayLike,
    tf: float,
    *,
    v0: ArrayLike = 0.0,
    vf: ArrayLike = 0.0,
    t0: float = 0.0,
) -> tuple[NDArray, NDArray, NDArray]:
    """Position, velocity and acceleration at times ``t`` of the cubic (2.130)-(2.131), (2.147)-(2.150), biped thesis.

    Parameters
    ----------
    t : array_like
        Times (s) within ``[t0, tf]``.
    q0, qf : array_like
        Positions at ``t0`` and ``tf``.
    tf : float
        End time (s); the duration is ``tf - t0``.
    v0, vf : array_like
        Velocities at ``t0`` and ``tf`` (zero: the rest-to-rest cubic (2.141)-(2.144)).
    t0 : float
        Start time (s).

    Returns
    -------
    q, qd, qdd : ndarray, shape ``t.shape + broadcast(q0, qf, v0, vf).shape``

    Raises
    ------
    InvalidParameterError
        ``tf <= t0``, a value is not finite, or a time is outside ``[t0, tf]``.

    Examples
    --------
    >>> [v.round(6).tolist() for v in cubic([0.0, 1.0, 2.0], 0.0, 1.0, 2.0)]
    [[0.0, 0.5, 1.0], [0.0, 0.75, 0.0], [1.5, 0.0, -1.5]]
    """
    return cubic_segment(q0, qf, tf, v0=v0, vf=vf, t0=t0).evaluate(t)


def quintic_segment(
    q0: ArrayLike,
    qf: ArrayLike,
    tf: float,
    *,
    v0: ArrayLike = 0.0,
    vf: ArrayLike = 0.0,
    alpha0: ArrayLike = 0.0,
    alphaf: ArrayLike = 0.0,
    t0: float = 0.0,
) -> PolynomialSegment:
    """The quintic of eqs. (2.124)-(2.129), (2.183)-(2.188) of the biped thesis between ``t0`` and ``tf``.

    Parameters
    ----------
    q0, qf : array_like
        Positions at ``t0`` and ``tf``.
    tf : float
        End time (s), after ``t0``.
    v0, vf, alpha0, alphaf : array_like
        End velocities and accelerations.
    t0 : float
        Start time (s).

    Returns
    -------
    PolynomialSegment
        Degree 5, on ``[t0, tf]``.

    Raises
    ------
    InvalidParameterError
        ``tf <= t0``, or a value is not finite.

    Examples
    --------
    >>> quintic_segment(0.0, 1.0, 1.0).coefficients.tolist()
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0]
    """
    t0 = _time("t0", t0)
    tf = _time("tf", tf)
    coeffs = quintic_coefficients(q0, qf, tf - t0, v0=v0, vf=vf, alpha0=alpha0, alphaf=alphaf)
    return PolynomialSegment(coeffs, t0, tf)


def quintic(
    t: ArrayLike,
    q0: ArrayLike,
    qf: ArrayLike,
    tf: float,
    *,
    v0: ArrayLike = 0.0,
    vf: ArrayLike = 0.0,
    alpha0: ArrayLike = 0.0,
    alphaf: ArrayLike = 0.0,
    t0: float = 0.0,
) -> tuple[NDArray, NDArray, NDArray]:
    """Position, velocity and acceleration of the quintic (2.169), (2.183)-(2.188) (= (4.4)-(4.10) fixed) at ``t``.

    Parameters
    ----------
    t : array_like
        Times (s) within ``[t0, tf]``.
    q0, qf : array_like
        Positions at ``t0`` and ``tf``.
    tf : float
        End time (s); ``T = tf - t0`` as in (4.4).
    v0, vf, alpha0, alphaf : array_like
        End velocities and accelerations; all zero gives the minimum-jerk
        rest-to-rest blend the thesis uses for the gait (§4.3.5).
    t0 : float
        Start time (s).

    Returns
    -------
    q, qd, qdd : ndarray, shape ``t.shape + value shape``

    Raises
    ------
    InvalidParameterError
        ``tf <= t0``, a value is not finite, or a time is outside ``[t0, tf]``.

    Examples
    --------
    >>> [(v.round(6) + 0.0).tolist() for v in quintic([0.0, 0.5, 1.0], 0.0, 1.0, 1.0)]
    [[0.0, 0.5, 1.0], [0.0, 1.875, 0.0], [0.0, 0.0, 0.0]]
    """
    return quintic_segment(q0, qf, tf, v0=v0, vf=vf, alpha0=alpha0, alphaf=alphaf, t0=t0).evaluate(t)


def cubic_via_segments(
    q0: ArrayLike, qv: ArrayLike, qf: ArrayLike, tf1: float, tf2: float | None = None, *, t0: float = 0.0
) -> tuple[PolynomialSegment, PolynomialSegment]:
    """The two segments of (2.151)-(2.152) of the biped thesis on ``[t0, t0 + tf1]`` and ``[t0 + tf1, t0 + tf1 + tf2]``.

    Parameters
    ----------
    q0, qv, qf : array_like
        Start, via and end positions.
    tf1, tf2 : float
        Segment durations (s); ``tf2`` defaults to ``tf1``.
    t0 : float
        Start time (s).

    Returns
    -------
    (PolynomialSegment, PolynomialSegment)
        The coefficients of :func:`cubic_via_coefficients` on their windows.

    Raises
    ------
    InvalidParameterError
        A duration is not a finite time > 0, or a value is not finite.

    Examples
    --------
    >>> first, second = cubic_via_segments(0.0, 1.0, 0.5, 1.0, t0=2.0)
    >>> (first.t0, first.tf), (second.t0, second.tf)
    ((2.0, 3.0), (3.0, 4.0))
    """
    t0 = _time("t0", t0)
    c1, c2 = cubic_via_coefficients(q0, qv, qf, tf1, tf2)
    t1 = t0 + float(tf1)
    t2 = t1 + float(tf1 if tf2 is None else tf2)
    return PolynomialSegment(c1, t0, t1), PolynomialSegment(c2, t1, t2)


def cubic_via(
    t: ArrayLike,
    q0: ArrayLike,
    qv: ArrayLike,
    qf: ArrayLike,
    tf1: float,
    tf2: float | None = None,
    *,
    t0: float = 0.0,
) -> tuple[NDArray, NDArray, NDArray]:
    """Position, velocity and acceleration of the two-segment cubic through a via point, eqs. (2.151)-(2.168).

    Parameters
    ----------
    t : array_like
        Times (s) within ``[t0, t0 + tf1 + tf2]``.
    q0, qv, qf : array_like
        Start, via and end positions (at rest at the start and the end).
    tf1, tf2 : float
        Segment durations (s); ``tf2`` defaults to ``tf1`` (the thesis's case).
    t0 : float
        Start time (s).

    Returns
    -------
    q, qd, qdd : ndarray, shape ``t.shape + value shape``
        The via point (``t = t0 + tf1``) belongs to the second segment; both
        give the same q, qd and qdd there.

    Raises
    ------
    InvalidParameterError
        A duration is not a finite time > 0, a value is not finite, or a time is outside the two segments.

    Examples
    --------
    >>> [v.round(6).tolist() for v in cubic_via([0.0, 1.0, 2.0], 0.0, 1.0, 0.5, 1.0)]
    [[0.0, 1.0, 0.5], [0.0, 0.375, 0.0], [5.25, -4.5, 3.75]]
    """
    s1, s2 = cubic_via_segments(q0, qv, qf, tf1, tf2, t0=t0)
    tt = _finite_array("time t", t)
    _check_window(tt, s1.t0, s2.tf)
    first = tt < s1.tf
    p1 = s1.evaluate(np.where(first, tt, s1.t0), extrapolate=True)
    p2 = s2.evaluate(np.where(first, s2.t0, tt), extrapolate=True)
    mask = first.reshape(first.shape + (1,) * (p1[0].ndim - first.ndim))
    return tuple(np.where(mask, a, b) for a, b in zip(p1, p2))  # type: ignore[return-value]


def rest_to_rest_profile(u: ArrayLike, kind: str = "quintic") -> tuple[NDArray, NDArray, NDArray]:
    """Normalised rest-to-rest shape ``s(u)`` and its derivatives ``ds/du``, ``d2s/du2`` on ``u`` in [0, 1].

    * ``"cubic"``: ``s = 3u^2 - 2u^3``, the rest-to-rest cubic (2.141)-(2.144);
    * ``"quintic"``: ``s = 10u^3 - 15u^4 + 6u^5``, the quintic (2.183)-(2.188)
      with zero end velocities and accelerations, which the thesis uses between
      consecutive gait via points (§4.3.5).

    ``u`` is clamped to [0, 1].

    Parameters
    ----------
    u : array_like
        Normalised time.
    kind : {"quintic", "cubic"}

    Returns
    -------
    s, ds, dds : ndarray
        Shaped like ``u``.

    Raises
    ------
    InvalidParameterError
        ``kind`` is not one of :data:`KINDS`.

    Examples
    --------
    >>> [(v + 0.0).tolist() for v in rest_to_rest_profile([0.0, 0.5, 1.0])]
    [[0.0, 0.5, 1.0], [0.0, 1.875, 0.0], [0.0, 0.0, 0.0]]
    >>> [v.tolist() for v in rest_to_rest_profile([0.5], "cubic")]
    [[0.5], [1.5], [0.0]]
    """
    if kind not in KINDS:
        raise InvalidParameterError(f"trajectory kind must be one of {KINDS}, got {kind!r}")
    x = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    if kind == "cubic":
        return x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x), 6.0 - 12.0 * x
    return (
        x**3 * (10.0 - 15.0 * x + 6.0 * x * x),
        30.0 * x * x * (1.0 - x) ** 2,
        60.0 * x * (1.0 - x) * (1.0 - 2.0 * x),
    )


@dataclass(frozen=True, eq=False)
class PointToPoint:
    """Rest-to-rest motion through a sequence of set-points (thesis §2.6.3, point-to-point).

    Between consecutive set-points the motion is the cubic (2.141)-(2.144) or
    the quintic (2.183)-(2.188) with zero velocity (and, for the quintic, zero
    acceleration) at both ends: "the final conditions of one pair become the
    initial conditions of the next" (§4.3.5). Before the first time the motion
    rests at the first set-point, after the last at the last one.

    Parameters
    ----------
    setpoints : array_like, shape (n, ...)
        ``n >= 2`` set-points; trailing axes are value axes (joints).
    times : array_like, shape (n,)
        Strictly increasing times (s) at which the set-points are reached. Any
        monotonic parameter works (the gait generator uses % of the cycle).
    kind : {"quintic", "cubic"}

    Raises
    ------
    InvalidParameterError
        An unknown ``kind``, fewer than two set-points, not one time per set-point, times that do
        not increase strictly, or a value that is not finite.

    Examples
    --------
    >>> motion = PointToPoint(np.array([0.0, 1.0, 0.5]), np.array([0.0, 1.0, 3.0]))
    >>> [(v.round(6) + 0.0).tolist() for v in motion.evaluate([0.5, 1.0, 2.0, 4.0])]
    [[0.5, 1.0, 0.75, 0.5], [1.875, 0.0, -0.46875, 0.0], [0.0, 0.0, 0.0, 0.0]]
    """

    setpoints: NDArray
    times: NDArray
    kind: str = "quintic"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InvalidParameterError(f"trajectory kind must be one of {KINDS}, got {self.kind!r}")
        q = _finite_array("set-points", self.setpoints).copy()
        t = _finite_array("set-point times", self.times).copy()
        if q.ndim == 0 or q.shape[0] < 2:
            raise InvalidParameterError(f"give at least two set-points, got {q.shape[0] if q.ndim else 0}")
        if t.shape != (q.shape[0],):
            raise InvalidParameterError(
                f"give one time per set-point: {q.shape[0]} set-points, times of shape {t.shape}"
            )
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise InvalidParameterError(
                f"set-point times must increase strictly: times[{i + 1}] = {t[i + 1]} s follows times[{i}] = {t[i]} s"
            )
        q.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "setpoints", q)
        object.__setattr__(self, "times", t)

    @classmethod
    def from_durations(
        cls, setpoints: ArrayLike, durations: ArrayLike, *, kind: str = "quintic", t_start: float = 0.0
    ) -> PointToPoint:
        """Set-points reached one after the other, ``durations[i]`` seconds from set-point i to i + 1.

        Parameters
        ----------
        setpoints : array_like, shape (n, ...)
            The set-points.
        durations : array_like, shape (n - 1,)
            Seconds (> 0) from each set-point to the next.
        kind : {"quintic", "cubic"}
        t_start : float
            When the first set-point is left (s).

        Returns
        -------
        PointToPoint

        Raises
        ------
        InvalidParameterError
            A duration is not positive, or the set-points are not valid (see the class).

        Examples
        --------
        >>> motion = PointToPoint.from_durations([[0.0, 0.0], [1.0, -1.0]], [2.0], kind="cubic", t_start=1.0)
        >>> motion.times.tolist(), motion.evaluate(2.0)[0].tolist()
        ([1.0, 3.0], [0.5, -0.5])
        """
        d = _finite_array("durations", durations)
        if d.ndim != 1 or np.any(d <= 0.0):
            raise InvalidParameterError(f"durations must be a sequence of times > 0 s, got {durations!r}")
        t0 = _time("t_start", t_start)
        return cls(np.asarray(setpoints, dtype=float), t0 + np.concatenate([[0.0], np.cumsum(d)]), kind)

    @property
    def start_time(self) -> float:
        """When the first set-point is left (s)."""
        return float(self.times[0])

    @property
    def end_time(self) -> float:
        """When the last set-point is reached (s)."""
        return float(self.times[-1])

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """``(q, qd, qdd)`` at ``t``, shape ``t.shape + setpoints.shape[1:]``.

        A set-point time belongs to the segment that starts there (the last one
        to the segment that ends there).

        Parameters
        ----------
        t : array_like
            Times (s); before the first and after the last the motion rests.

        Returns
        -------
        q, qd, qdd : ndarray

        Raises
        ------
        InvalidParameterError
            A time is not finite.
        """
        tt = _finite_array("time t", t)
        times, q = self.times, self.setpoints
        idx = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, len(times) - 2)
        duration = times[idx + 1] - times[idx]
        u = (tt - times[idx]) / duration
        s, ds, dds = rest_to_rest_profile(u, self.kind)
        moving = (tt >= times[0]) & (tt <= times[-1])
        ds = np.where(moving, ds / duration, 0.0)
        dds = np.where(moving, dds / duration**2, 0.0)
        extra = (1,) * (q.ndim - 1)
        start = q[idx]
        span = q[idx + 1] - start
        return (
            start + span * s.reshape(s.shape + extra),
            span * ds.reshape(ds.shape + extra),
            span * dds.reshape(dds.shape + extra),
        )


def point_to_point(
    t: ArrayLike,
    q_start: ArrayLike,
    q_end: ArrayLike,
    duration: float,
    *,
    kind: str = "quintic",
    t_start: float = 0.0,
) -> tuple[NDArray, NDArray, NDArray]:
    """Rest-to-rest motion from ``q_start`` to ``q_end`` over ``duration`` seconds starting at ``t_start``.

    The cubic (2.141)-(2.144) or the quintic (2.183)-(2.188) of the biped thesis with zero end
    velocities and accelerations; the motion rests at ``q_start`` before
    ``t_start`` and at ``q_end`` after ``t_start + duration``.

    Parameters
    ----------
    t : array_like
        Times (s).
    q_start, q_end : array_like
        The two set-points, broadcast together.
    duration : float
        Seconds (> 0) from one to the other.
    kind : {"quintic", "cubic"}
    t_start : float
        When the motion starts (s).

    Returns
    -------
    q, qd, qdd : ndarray, shape ``t.shape + broadcast(q_start, q_end).shape``

    Raises
    ------
    InvalidParameterError
        ``duration`` is not a finite time > 0, or a value is not finite.

    Examples
    --------
    >>> [(v.round(6) + 0.0).tolist() for v in point_to_point([0.0, 1.0, 2.0], 0.0, 0.3, 2.0)]
    [[0.0, 0.15, 0.3], [0.0, 0.28125, 0.0], [0.0, 0.0, 0.0]]
    """
    T = _duration("point-to-point duration", duration)
    a, b = np.broadcast_arrays(_finite_array("q_start", q_start), _finite_array("q_end", q_end))
    return PointToPoint.from_durations(np.stack([a, b]), [T], kind=kind, t_start=t_start).evaluate(t)
