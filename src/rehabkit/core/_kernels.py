"""The small compiled helpers that every kernel shares: cross and dot products, norms, finiteness.

They take and return scalars (three components per vector) so that a kernel compiled without
numba's runtime (``_nrt=False``) allocates nothing; all are inlined into their callers. Their
readable NumPy forms are :func:`numpy.cross`, :func:`numpy.dot`, :func:`numpy.linalg.norm`,
:func:`numpy.isfinite` and :func:`rehabkit.core.rotations.skew`; ``tests/core/test_kernels.py``
holds each against its twin.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["cross3", "dot3", "norm3", "all_finite", "skew_into"]


@njit(cache=True, inline="always")
def cross3(a0, a1, a2, b0, b1, b2):
    """``a x b`` as three scalars."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, inline="always")
def dot3(a0, a1, a2, b0, b1, b2):
    """``a . b``."""
    return a0 * b0 + a1 * b1 + a2 * b2


@njit(cache=True, inline="always")
def norm3(a0, a1, a2):
    """``|a|``."""
    return math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)


@njit(cache=True, inline="always")
def all_finite(x):
    """True when every entry of the 1-D array ``x`` is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True, inline="always")
def skew_into(v0, v1, v2, out):
    """Fill ``out`` (3, 3) with the cross-product matrix ``[v]x`` (``[v]x w = v x w``)."""
    out[0, 0], out[0, 1], out[0, 2] = 0.0, -v2, v1
    out[1, 0], out[1, 1], out[1, 2] = v2, 0.0, -v0
    out[2, 0], out[2, 1], out[2, 2] = -v1, v0, 0.0
