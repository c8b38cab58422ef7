"""The thesis's printed M, C and g (eqs. 3.59–3.60, 3.96–3.97, 3.101), typos included.

These are transcriptions, kept to show what the typos do (spec §3.4, §12.2
items 7–10); the model rehabkit uses is the one :mod:`.derive` derives. Two
forms are available:

* ``fixed = False``, *printed*: exactly as printed. ``M11`` has
  ``2 m3 l_c2 l1 cos(theta2 + theta3)`` where the derivation gives ``l_c3``,
  ``M12`` has ``m2 l_c2`` where ``M21`` (and the derivation) have
  ``m2 l_c2^2`` (so the printed M is not symmetric), and row 1 of C lacks the
  centrifugal term ``-(m2 l_c2 + m3 l2) l1 sin(theta2) thetadot2^2``.
* ``fixed = True``, *printed-fixed*: the smallest corrections: ``l_c3`` in
  ``M11``, ``m2 l_c2^2`` in ``M12``, and ``-a thetadot2`` added to ``C12``.
  Then M and ``C qd`` equal the derivation's, but C is still not the
  Christoffel matrix, so ``Mdot - 2C`` is not skew-symmetric.

The gravity vector is printed correctly. Both legs use the same formulas,
the left leg with theta4..6 (the thesis reuses the names M11.., spec §3.5).
``raw`` is the (2, 12) array of raw parameters per leg in the order of
:data:`rehabkit.mechanisms.biped.derive.RAW_PARAMETER_NAMES`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "printed_terms_batch",
    "printed_mass_matrix_batch",
    "printed_coriolis_matrix_batch",
    "printed_forward_dynamics_batch",
]


@njit(cache=True, _nrt=False)
def _all_finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True, _nrt=False)
def _leg_mass(q, raw, leg, fixed, M):
    """The printed inertia matrix (3.60) of one leg into its block of M."""
    k = 3 * leg
    l1, l2, lc1, lc2, lc3 = raw[leg, 0], raw[leg, 1], raw[leg, 2], raw[leg, 3], raw[leg, 4]
    m1, m2, m3, i1, i2, i3 = raw[leg, 5], raw[leg, 6], raw[leg, 7], raw[leg, 8], raw[leg, 9], raw[leg, 10]
    c2 = math.cos(q[k + 1])
    c3 = math.cos(q[k + 2])
    c23 = math.cos(q[k + 1] + q[k + 2])
    lc_m11 = lc3 if fixed else lc2  # printed: "2 m3 l_c2 l1 cos(theta2 + theta3)"
    m2_m12 = m2 * lc2 * lc2 if fixed else m2 * lc2  # printed: "m2 l_c2"
    M[k, k] = (m1 * lc1**2 + m2 * l1**2 + m3 * l1**2 + m2 * lc2**2 + m3 * l2**2
               + 2.0 * (m2 * lc2 * l1 + m3 * l2 * l1) * c2 + m3 * lc3**2 + 2.0 * m3 * lc3 * l2 * c3
               + 2.0 * m3 * lc_m11 * l1 * c23 + i1 + i2 + i3)  # fmt: skip
    M[k, k + 1] = (m2_m12 + m3 * l2**2 + (m2 * lc2 * l1 + m3 * l2 * l1) * c2 + m3 * lc3**2
                   + 2.0 * m3 * lc3 * l2 * c3 + m3 * lc3 * l1 * c23 + i2 + i3)  # fmt: skip
    M[k, k + 2] = m3 * lc3**2 + m3 * lc3 * l2 * c3 + m3 * lc3 * l1 * c23 + i3
    M[k + 1, k] = (m2 * lc2**2 + m3 * l2**2 + (m2 * lc2 + m3 * l2) * l1 * c2 + m3 * lc3**2
                   + 2.0 * m3 * lc3 * l2 * c3 + m3 * lc3 * l1 * c23 + i2 + i3)  # fmt: skip
    M[k + 1, k + 1] = m2 * lc2**2 + m3 * l2**2 + m3 * lc3**2 + 2.0 * m3 * lc3 * l2 * c3 + i2 + i3
    M[k + 1, k + 2] = m3 * lc3**2 + m3 * lc3 * l2 * c3 + i3
    M[k + 2, k] = m3 * lc3**2 + m3 * lc3 * l2 * c3 + m3 * lc3 * l1 * c23 + i3
    M[k + 2, k + 1] = m3 * lc3**2 + m3 * lc3 * l2 * c3 + i3
    M[k + 2, k + 2] = m3 * lc3**2 + i3


@njit(cache=True, _nrt=False)
def _leg_coriolis(q, qd, raw, leg, fixed, C):
    """The printed Coriolis matrix (3.60) of one leg, with ``a, b, c`` as in spec §3.4."""
    k = 3 * leg
    l1, l2, lc2, lc3 = raw[leg, 0], raw[leg, 1], raw[leg, 3], raw[leg, 4]
    m2, m3 = raw[leg, 6], raw[leg, 7]
    d1, d2, d3 = qd[k], qd[k + 1], qd[k + 2]
    a = (m2 * lc2 + m3 * l2) * l1 * math.sin(q[k + 1])
    b = m3 * lc3 * l1 * math.sin(q[k + 1] + q[k + 2])
    c = m3 * lc3 * l2 * math.sin(q[k + 2])
    C[k, k] = -(2.0 * a * d2 + 2.0 * c * d3 + 2.0 * b * (d2 + d3))
    C[k, k + 1] = -(2.0 * c * d3 + b * (d2 + d3))
    if fixed:  # the centrifugal term -a thetadot2^2 lost between (3.46) and (3.47)
        C[k, k + 1] -= a * d2
    C[k, k + 2] = -(c * d3 + b * (d2 + d3))
    C[k + 1, k] = (a + b) * d1 - 2.0 * c * d3
    C[k + 1, k + 1] = -2.0 * c * d3
    C[k + 1, k + 2] = -c * d3
    C[k + 2, k] = (b + c) * d1 + 2.0 * c * d2
    C[k + 2, k + 1] = c * d2
    C[k + 2, k + 2] = 0.0


@njit(cache=True, _nrt=False)
def _leg_gravity(q, raw, leg, g):
    """The printed gravity vector (3.60) of one leg (correct as printed)."""
    k = 3 * leg
    l1, l2, lc1, lc2, lc3 = raw[leg, 0], raw[leg, 1], raw[leg, 2], raw[leg, 3], raw[leg, 4]
    m1, m2, m3, grav = raw[leg, 5], raw[leg, 6], raw[leg, 7], raw[leg, 11]
    s1 = math.sin(q[k])
    s12 = math.sin(q[k] + q[k + 1])
    s123 = math.sin(q[k] + q[k + 1] + q[k + 2])
    g[k] = (m1 * lc1 + m2 * l1 + m3 * l1) * grav * s1 + (m2 * lc2 + m3 * l2) * grav * s12 + m3 * lc3 * grav * s123
    g[k + 1] = (m2 * lc2 + m3 * l2) * grav * s12 + m3 * lc3 * grav * s123
    g[k + 2] = m3 * lc3 * grav * s123


@njit(cache=True, _nrt=False)
def _clear(A):
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            A[i, j] = 0.0


@njit(cache=True, _nrt=False)
def printed_terms_into(q, qd, raw, fixed, M, C, h, g):
    """Printed M, C (work array), C qd and g of both legs; returns 0, or 1 if q, qd not finite."""
    if not (_all_finite(q) and _all_finite(qd)):
        return 1
    _clear(M)
    _clear(C)
    for leg in range(2):
        _leg_mass(q, raw, leg, fixed, M)
        _leg_coriolis(q, qd, raw, leg, fixed, C)
        _leg_gravity(q, raw, leg, g)
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += C[i, j] * qd[j]
        h[i] = s
    return 0


@njit(cache=True, _nrt=False)
def _solve3(M, k, b, x):
    """Solve the (not necessarily symmetric) block ``M[k:k+3, k:k+3] x = b`` by Cramer's rule; False if singular."""
    a, bb, c = M[k, k], M[k, k + 1], M[k, k + 2]
    d, e, f = M[k + 1, k], M[k + 1, k + 1], M[k + 1, k + 2]
    p, r, s = M[k + 2, k], M[k + 2, k + 1], M[k + 2, k + 2]
    det = a * (e * s - f * r) - bb * (d * s - f * p) + c * (d * r - e * p)
    if det == 0.0 or not math.isfinite(det):
        return False
    y0, y1, y2 = b[k], b[k + 1], b[k + 2]
    x[k] = (y0 * (e * s - f * r) - bb * (y1 * s - f * y2) + c * (y1 * r - e * y2)) / det
    x[k + 1] = (a * (y1 * s - f * y2) - y0 * (d * s - f * p) + c * (d * y2 - y1 * p)) / det
    x[k + 2] = (a * (e * y2 - y1 * r) - bb * (d * y2 - y1 * p) + y0 * (d * r - e * p)) / det
    return True


@njit(cache=True)
def printed_terms_batch(q, qd, raw, fixed, M, h, g):
    """Fill M (n, 6, 6), h = C qd (n, 6), g (n, 6); returns the first row with a non-finite input, or -1."""
    C = np.empty((6, 6))
    for i in range(q.shape[0]):
        if printed_terms_into(q[i], qd[i], raw, fixed, M[i], C, h[i], g[i]) != 0:
            return i
    return -1


@njit(cache=True)
def printed_mass_matrix_batch(q, raw, fixed, M):
    """Fill M (n, 6, 6) with the printed inertia matrix; returns the first non-finite row, or -1."""
    for i in range(q.shape[0]):
        if not _all_finite(q[i]):
            return i
        _clear(M[i])
        _leg_mass(q[i], raw, 0, fixed, M[i])
        _leg_mass(q[i], raw, 1, fixed, M[i])
    return -1


@njit(cache=True)
def printed_coriolis_matrix_batch(q, qd, raw, fixed, C):
    """Fill C (n, 6, 6) with the printed Coriolis matrix; returns the first non-finite row, or -1."""
    for i in range(q.shape[0]):
        if not (_all_finite(q[i]) and _all_finite(qd[i])):
            return i
        _clear(C[i])
        _leg_coriolis(q[i], qd[i], raw, 0, fixed, C[i])
        _leg_coriolis(q[i], qd[i], raw, 1, fixed, C[i])
    return -1


@njit(cache=True)
def printed_forward_dynamics_batch(q, qd, tau, raw, fixed, qdd):
    """qdd = M^-1 (tau - C qd - g) with the printed matrices (4.11); returns (-1, 0) or (row, status)."""
    M = np.empty((6, 6))
    C = np.empty((6, 6))
    h = np.empty(6)
    g = np.empty(6)
    for i in range(q.shape[0]):
        if not _all_finite(tau[i]):
            return i, 1
        if printed_terms_into(q[i], qd[i], raw, fixed, M, C, h, g) != 0:
            return i, 1
        out = qdd[i]
        for j in range(6):
            out[j] = tau[i, j] - h[j] - g[j]
        if not (_solve3(M, 0, out, out) and _solve3(M, 3, out, out)):
            return i, 2
    return -1, 0
