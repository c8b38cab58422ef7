"""The small compiled helpers every kernel shares, against their NumPy forms."""

import numpy as np
from numba import njit

from rehabkit.core import _kernels as k
from rehabkit.core.rotations import skew


@njit(cache=False)
def _all(a, b, out):
    c = k.cross3(a[0], a[1], a[2], b[0], b[1], b[2])
    k.skew_into(a[0], a[1], a[2], out)
    return c, k.dot3(a[0], a[1], a[2], b[0], b[1], b[2]), k.norm3(a[0], a[1], a[2]), k.all_finite(a)


def test_cross_dot_norm_skew_and_finiteness_equal_numpy():
    rng = np.random.default_rng(1)
    out = np.zeros((3, 3))
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        c, d, n, finite = _all(a, b, out)
        np.testing.assert_allclose(c, np.cross(a, b), rtol=1e-15, atol=1e-15)
        assert abs(d - np.dot(a, b)) <= 1e-15 * (1 + abs(d)) and finite
        assert abs(n - np.linalg.norm(a)) <= 1e-15 * n
        np.testing.assert_array_equal(out, skew(a))
        np.testing.assert_allclose(out @ b, np.cross(a, b), atol=1e-15)
    a[1] = np.nan
    assert not _all(a, b, out)[3]
