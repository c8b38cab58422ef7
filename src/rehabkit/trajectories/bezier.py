"""Rest-to-rest profiles: the degree-10 "Bezier" polynomial of the ankle thesis.

Eqs. (4.92)-(4.94) and (6.30) (after Sira-Ramirez & Agrawal, *Differentially
Flat Systems*): with ``rho = (t - t0)/(tf - t0)``,

    phi(rho) = rho^5 (252 - 1050 rho + 1800 rho^2 - 1575 rho^3 + 700 rho^4 - 126 rho^5)

rises from 0 to 1 with its first four derivatives zero at both ends, and
``psi(t) = psi0 + (psif - psi0) phi(rho)``. Its derivatives simplify to
``dphi/drho = 1260 rho^4 (1 - rho)^5`` and
``d2phi/drho2 = 1260 rho^3 (1 - rho)^4 (4 - 9 rho)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError

__all__ = ["SIGMA", "bezier_profile", "RestToRest", "PiecewiseProfile"]

SIGMA = (252.0, 1050.0, 1800.0, 1575.0, 700.0, 126.0)
"""sigma_0..sigma_5 of eq. (6.30) of the ankle thesis, the gamma_1..gamma_6 of (4.92)."""


def bezier_profile(rho: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """``(phi, dphi/drho, d2phi/drho2)`` at ``rho``, eqs. (4.92)-(4.94) and (6.30) of the ankle thesis.

    ``rho`` is clamped to [0, 1], so outside it the profile rests (0 or 1, zero derivatives).

    Parameters
    ----------
    rho : array_like
        Normalised time ``(t - t0) / (tf - t0)``.

    Returns
    -------
    phi, dphi, ddphi : ndarray
        The profile and its first and second derivatives with respect to ``rho``.

    Examples
    --------
    >>> [round(float(v), 6) for v in bezier_profile(0.5)]
    [0.623047, 2.460938, -4.921875]
    >>> bezier_profile([0.0, 1.0, 1.5])[0].tolist()
    [0.0, 1.0, 1.0]
    """
    r = np.clip(np.asarray(rho, dtype=float), 0.0, 1.0)
    poly = sum(((-1) ** i) * s * r**i for i, s in enumerate(SIGMA))
    phi = r**5 * poly
    dphi = 1260.0 * r**4 * (1.0 - r) ** 5
    ddphi = 1260.0 * r**3 * (1.0 - r) ** 4 * (4.0 - 9.0 * r)
    return phi, dphi, ddphi


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise InvalidParameterError(f"{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class RestToRest:
    """One rest-to-rest segment from ``start`` at ``t0`` to ``end`` at ``tf``, eq. (6.30) of the ankle thesis.

    Values are in the SI unit of the quantity (rad for an angle).

    Parameters
    ----------
    start, end : float
        The values at rest before and after the motion (rad for an angle).
    t0, tf : float
        When the motion starts and ends (s), ``tf > t0``.

    Raises
    ------
    InvalidParameterError
        A value is not finite, or ``tf <= t0``.

    Examples
    --------
    >>> seg = RestToRest(0.0, 0.5, 1.0, 3.0)
    >>> [round(float(v), 6) for v in seg.evaluate(2.0)]  # half way: value, rate, acceleration
    [0.311523, 0.615234, -0.615234]
    >>> seg.evaluate([0.0, 4.0])[0].tolist()
    [0.0, 0.5]
    """

    start: float
    end: float
    t0: float
    tf: float

    def __post_init__(self) -> None:
        for name in ("start", "end", "t0", "tf"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if not self.tf > self.t0:
            raise InvalidParameterError(f"segment end time tf={self.tf} s must be after t0={self.t0} s")

    @property
    def duration(self) -> float:
        """``tf - t0`` (s)."""
        return self.tf - self.t0

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Value, first and second time derivatives at ``t`` (held at the ends outside [t0, tf]).

        Parameters
        ----------
        t : array_like
            Times (s).

        Returns
        -------
        value, rate, acceleration : ndarray
            ``start + (end - start) phi(rho)`` and its time derivatives, shaped like ``t``.
        """
        tt = np.asarray(t, dtype=float)
        rho_dot = 1.0 / self.duration
        phi, dphi, ddphi = bezier_profile((tt - self.t0) * rho_dot)
        span = self.end - self.start
        return self.start + span * phi, span * dphi * rho_dot, span * ddphi * rho_dot**2

    def peak_rate(self) -> float:
        """Largest |first derivative|: ``|end - start| * 2.60182419 / duration`` (at rho = 4/9).

        Returns
        -------
        float
            In the quantity's unit per second.

        Examples
        --------
        >>> round(RestToRest(0.0, 0.5, 1.0, 3.0).peak_rate(), 6)
        0.650456
        """
        return abs(self.end - self.start) * float(bezier_profile(4.0 / 9.0)[1]) / self.duration


@dataclass(frozen=True)
class PiecewiseProfile:
    """Consecutive rest-to-rest segments of one quantity, held constant between and after them.

    Segments must not overlap; each one starts from where the previous ended.

    Parameters
    ----------
    segments : tuple of RestToRest
        In time order.

    Raises
    ------
    InvalidParameterError
        No segment, overlapping segments, or a segment that does not start where the previous ended.

    Examples
    --------
    Flexion to 0.8 rad in 1 s, then to -0.5 rad in the next (the thesis's co-simulation shape):

    >>> prof = PiecewiseProfile.through([0.0, 0.8, -0.5], [0.0, 1.0, 2.0])
    >>> prof.start_time, prof.end_time
    (0.0, 2.0)
    >>> prof.evaluate([0.5, 1.0, 1.5, 3.0])[0].round(6).tolist()
    [0.498438, 0.8, -0.009961, -0.5]
    """

    segments: tuple[RestToRest, ...]

    def __post_init__(self) -> None:
        segs = tuple(self.segments)
        if not segs:
            raise InvalidParameterError("a profile needs at least one segment")
        for a, b in zip(segs, segs[1:]):
            if b.t0 < a.tf - 1e-12:
                raise InvalidParameterError(f"segments overlap: one ends at {a.tf} s, the next starts at {b.t0} s")
            if abs(b.start - a.end) > 1e-12 * max(1.0, abs(a.end)):
                raise InvalidParameterError(
                    f"segment starting at {b.t0} s begins at {b.start}, but the previous one ended at {a.end}"
                )
        object.__setattr__(self, "segments", segs)

    @classmethod
    def through(cls, values: list[float], times: list[float]) -> PiecewiseProfile:
        """Segments between consecutive ``values`` over consecutive ``times`` (len(times) = len(values)).

        Parameters
        ----------
        values : list of float
            At least two values, reached one after the other.
        times : list of float
            The time (s) at which each value is reached, increasing.

        Returns
        -------
        PiecewiseProfile

        Raises
        ------
        InvalidParameterError
            Fewer than two values, or not one time per value, or times that do not increase.
        """
        if len(values) != len(times) or len(values) < 2:
            raise InvalidParameterError("give at least two values and one time per value")
        return cls(tuple(RestToRest(values[i], values[i + 1], times[i], times[i + 1]) for i in range(len(values) - 1)))

    @property
    def start_time(self) -> float:
        """When the first segment starts (s)."""
        return self.segments[0].t0

    @property
    def end_time(self) -> float:
        """When the last segment ends (s)."""
        return self.segments[-1].tf

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Value and derivatives at ``t``: the last segment started (held at its end until the next).

        Rates are zero outside the segments. One pass over the samples whatever the number of segments.

        Parameters
        ----------
        t : array_like
            Times (s).

        Returns
        -------
        value, rate, acceleration : ndarray
            Shaped like ``t``; before the first segment the value is its start.
        """
        tt = np.asarray(t, dtype=float)
        segs = self.segments
        starts = np.array([s.t0 for s in segs])
        k = np.searchsorted(starts, tt, side="right") - 1  # the segment each sample is in or after; -1 before all
        kk = np.maximum(k, 0)
        t0 = starts[kk]
        dur = np.array([s.duration for s in segs])[kk]
        first = np.array([s.start for s in segs])[kk]
        span = np.array([s.end - s.start for s in segs])[kk]
        rho = np.clip((tt - t0) / dur, 0.0, 1.0)
        phi, dphi, ddphi = bezier_profile(rho)
        inside = (k >= 0) & (tt <= t0 + dur)
        pos = np.where(k >= 0, first + span * phi, segs[0].start)
        vel = np.where(inside, span * dphi / dur, 0.0)
        acc = np.where(inside, span * ddphi / dur**2, 0.0)
        return pos, vel, acc
