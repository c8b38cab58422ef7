"""Tracking metrics of a recorded run."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["max_abs", "rms", "time_at_limit"]


def max_abs(signal: ArrayLike) -> float:
    """Largest absolute value over all samples and channels (0 for an empty signal).

    Parameters
    ----------
    signal : array_like
        Samples, of any shape.

    Returns
    -------
    float

    Examples
    --------
    >>> max_abs([[0.1, -0.3], [0.2, 0.0]]), max_abs([])
    (0.3, 0.0)
    """
    s = np.asarray(signal, dtype=float)
    return float(np.max(np.abs(s))) if s.size else 0.0


def rms(signal: ArrayLike, axis: int | tuple[int, ...] | None = None) -> float | NDArray:
    """Root mean square (over all samples and channels unless ``axis``).

    Parameters
    ----------
    signal : array_like
        Samples, of any shape.
    axis : int or tuple of int, optional
        The axes to average over (all by default).

    Returns
    -------
    float or ndarray
        A NumPy float over all samples (0.0 for an empty signal), an array with ``axis``.

    Examples
    --------
    >>> round(float(rms([3.0, -4.0])), 6)
    3.535534
    >>> rms([[3.0, 1.0], [-4.0, 1.0]], axis=0).round(6).tolist()
    [3.535534, 1.0]
    """
    s = np.asarray(signal, dtype=float)
    if s.size == 0:
        return 0.0
    return np.sqrt(np.mean(s * s, axis=axis))


def time_at_limit(signal: ArrayLike, limit: float, dt: float, tolerance: float = 1e-9) -> float:
    """Time (s) during which any channel of ``signal`` sits at ``|limit|`` (within ``tolerance``).

    Parameters
    ----------
    signal : array_like, shape (n,) or (n, channels)
        Samples at the period ``dt``, e.g. the commanded voltages.
    limit : float
        The saturation level (either sign).
    dt : float
        The sampling period (s).
    tolerance : float
        How far below ``|limit|`` a sample still counts as at the limit.

    Returns
    -------
    float
        ``dt`` times the number of samples at which some channel has ``|value| >= |limit| - tolerance``.

    Examples
    --------
    >>> time_at_limit([[12.0, 0.0], [3.0, -12.0], [0.0, 0.0]], 12.0, 1e-3)
    0.002
    """
    s = np.abs(np.asarray(signal, dtype=float))
    if s.ndim == 1:
        s = s[:, None]
    return float(np.sum(np.any(s >= abs(limit) - tolerance, axis=1)) * dt)
