"""Long time series thinned for plotting without changing what the figure shows."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["envelope"]


def envelope(t: NDArray, y: NDArray, max_points: int = 4000) -> tuple[NDArray, NDArray]:
    """``(t, y)`` with at most about ``max_points`` samples, keeping each bucket's minimum and maximum.

    A figure 9 inches wide at 130 dpi has about 1,200 pixel columns; a 60-s record at 1 kHz has 60,000
    samples. Keeping the extremes of each of ``max_points / 2`` buckets, in time order, draws the same
    envelope (a chattering voltage still fills its band) at a fraction of the cost. NaN samples (a
    missing reading) stay NaN, so gaps stay gaps. Series shorter than ``max_points`` come back as they are.

    Examples
    --------
    >>> t = np.arange(10000) * 1e-3
    >>> tt, yy = envelope(t, np.sin(40 * t), 400)
    >>> len(tt) <= 400, float(yy.max()) == float(np.sin(40 * t).max())
    (True, True)
    """
    t = np.asarray(t)
    y = np.asarray(y, dtype=float)
    n = t.shape[0]
    if n <= max_points:
        return t, y
    width = -(-n // max(1, max_points // 2))  # samples per bucket
    rows = -(-n // width)
    padded = np.full(rows * width, np.nan)
    padded[:n] = y
    block = padded.reshape(rows, width)
    nan = np.isnan(block)
    start = np.arange(rows) * width
    low = start + np.argmin(np.where(nan, np.inf, block), axis=1)
    high = start + np.argmax(np.where(nan, -np.inf, block), axis=1)
    gaps = start + np.argmax(nan, axis=1)  # the first missing sample of a bucket that has one
    keep = np.concatenate([low, high, gaps[nan.any(axis=1)]])
    idx = np.unique(keep[keep < n])  # the padding after the last sample is not data
    return t[idx], y[idx]
