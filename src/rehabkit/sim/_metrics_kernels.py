"""Compiled one-pass statistics of a recorded run's columns (the readable forms: :mod:`rehabkit.sim.metrics`).

A run's record holds its signals as columns of wide arrays; the NumPy forms of these statistics each make a
temporary of the column and walk it once per statistic. These walk the rows once. ``tests/sim/test_metrics.py``
holds each against its NumPy form.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["command_statistics", "columns_abs_max"]


@njit(cache=True)
def command_statistics(u, currents, n, limit, limit_all):
    """Over the first ``n`` rows of the commands ``u`` (rows, channels): the sign changes summed over the
    channels and the rows where any channel is at ``limit`` or beyond; over all rows: those where any channel is
    at ``limit_all`` or beyond, and the sum of the squares of ``currents``. NaN is at no limit and changes no
    sign."""
    changes = 0
    at_limit = 0
    at_limit_all = 0
    for k in range(u.shape[0]):
        hit = False
        hit_all = False
        for j in range(u.shape[1]):
            v = abs(u[k, j])
            if v >= limit:
                hit = True
            if v >= limit_all:
                hit_all = True
            if 0 < k < n and u[k, j] * u[k - 1, j] < 0.0:
                changes += 1
        if hit and k < n:
            at_limit += 1
        if hit_all:
            at_limit_all += 1
    square = 0.0
    for k in range(currents.shape[0]):
        for j in range(currents.shape[1]):
            square += currents[k, j] * currents[k, j]
    return changes, at_limit, at_limit_all, square


@njit(cache=True)
def columns_abs_max(a, first, last, n):
    """The largest ``|a[k, j]|`` over rows ``k < n`` and columns ``first <= j < last`` (NaN if one is NaN, as
    :func:`numpy.max`; 0 with no rows)."""
    peak = 0.0
    for k in range(n):
        for j in range(first, last):
            v = abs(a[k, j])
            if math.isnan(v):
                return math.nan
            if v > peak:
                peak = v
    return peak
