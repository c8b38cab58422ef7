"""Tracking metrics of a recorded run."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["max_abs", "rms", "time_at_limit"]


def max_abs(signal: ArrayLike) -> float:
    """Largest absolute value over all samples and channels (0 for an empty signal)."""
    s = np.asarray(signal, dtype=float)
    return float(np.max(np.abs(s))) if s.size else 0.0


def rms(signal: ArrayLike, axis=None):
    """Root mean square (over all samples and channels unless ``axis``)."""
    s = np.asarray(signal, dtype=float)
    if s.size == 0:
        return 0.0
    return np.sqrt(np.mean(s * s, axis=axis))


def time_at_limit(signal: ArrayLike, limit: float, dt: float, tolerance: float = 1e-9) -> float:
    """Time (s) during which any channel of ``signal`` sits at ``|limit|`` (within ``tolerance``)."""
    s = np.abs(np.asarray(signal, dtype=float))
    if s.ndim == 1:
        s = s[:, None]
    return float(np.sum(np.any(s >= abs(limit) - tolerance, axis=1)) * dt)
