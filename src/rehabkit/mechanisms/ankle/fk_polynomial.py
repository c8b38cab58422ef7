"""Forward displacement of the ankle robot by Sylvester dialytic elimination.

This is the thesis's own method (§4.2.1, eqs. 4.4-4.33; spec ``ankle.md`` §2):

1. The rod equations minus the platform-distance equations are linear in
   ``Z1`` and ``Z2`` (4.9)-(4.12); substituting them, multiplied through by
   ``2 q_i`` so that nothing is divided, leaves three quadratics (4.13)-(4.15)
   in ``X1, X2, Y1``.
2. ``X1`` is eliminated between (4.16) and (4.17) with the 4x4 dialytic matrix
   M1 (4.20)-(4.21); its determinant is a quartic in ``X2`` whose
   coefficients ``P7..P11`` are polynomials in ``Y1`` (4.22).
3. ``X2`` is eliminated between (4.22) and (4.23) with M2 (4.24)-(4.27), using
   the corrected ``P8 P14`` term of (4.26) (deviation D1); ``det M2 = 0`` is the
   degree-8 polynomial in ``Y1`` (4.28).
4. Each of its eight complex roots is back-substituted: ``X2`` from (4.23)
   (the root that also zeroes det M1), ``X1`` from the linear combination
   ``(4.16) - q2^2 (4.17)``, then ``Z1, Z2`` from (4.11)-(4.12). Each solution
   is then refined by Newton's method on the five original equations, which
   also removes the rounding that the elimination amplifies near double roots.

Mode 2 (``Y2 = -Y1``) runs the same steps with the signs of (4.29)-(4.33).

The elimination divides by ``q1`` and ``q2`` when it back-substitutes Z. At
``q_i = 0`` (inside the prototype's travel) that information is lost, so an
input with ``|q_i| < 1e-7 l`` is solved at ``q_i = 1e-7 l`` and the Newton
refinement moves every solution to the true input (deviation D8).

The compiled kernels work in lengths divided by the mean rod length, so that
the polynomial's coefficients are of order one.

Which real solution is the robot's (the working assembly mode) is decided by
:func:`decide_working_mode` from the branch invariants of each solution
(:func:`assembly_branch`: the sign of each rod's cosine to its guide and the
sign of det A), the aspects adjoining home (:func:`home_aspects`), the range of
motion and, for mode 2 as built, the psi_y lock. In mode 2 without the lock two
poses of the working branch share almost every q, and the decision says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from rehabkit.core._polynomial_kernels import (
    complex_divide,
    poly2_mul_into,
    poly_mul_into,
    poly_roots_aberth,
    polynomial_matrix_determinant_4x4_into,
    quadratic_resultant_into,
    resultant_with_quadratic_into,
)
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_mode

__all__ = [
    "FKPolynomial",
    "FKSolutions",
    "AssemblyMode",
    "AssemblyBranch",
    "WorkingDecision",
    "assembly_branch",
    "home_aspects",
    "decide_working_mode",
    "fk_polynomial",
    "solve_forward_displacement",
    "solve_forward_displacement_batch",
    "angles_from_platform_points",
]

#: A solution counts as real when every coordinate's imaginary part is below
#: this fraction of the mean rod length. Exact double roots (the mode-2 home,
#: Table 4.4 #5/#6) keep imaginary parts near sqrt(eps) ~ 1e-8 after the
#: elimination; 1e-7 accepts those and rejects every genuinely complex pair of
#: the thesis's examples (smallest: 31.8 mm = 0.15 l).
REAL_TOLERANCE = 1e-7

#: Inputs with |q_i| below this (fraction of l) are solved at this offset and
#: refined back to the true q_i (see the module notes).
ZERO_Q_OFFSET = 1e-7

_DEGREE = 8

#: Newton refinement stops when every closure residual is below this
#: (lengths scaled by the mean rod length l, so residuals are fractions of
#: l^2). A residual r moves a point by about r l / 2: 1e-12 is 0.1 pm on the
#: prototype, 1e-7 of its encoder's resolution.
REFINE_TOLERANCE = 1e-12

#: A refined solution whose residual stays above this sends the input to the
#: slow path that tries both choices of the second unknown for every root.
ACCEPT_RESIDUAL = 1e-11

#: Two roots are a conjugate pair when y2 is within this (relative) of conj(y1).
CONJUGATE_TOLERANCE = 1e-10

#: Two solutions closer than this (relative, per coordinate) are the same.
DUPLICATE_TOLERANCE = 1e-9


#: Elimination variants. ``THESIS`` solves the linear closure equations
#: (4.9)-(4.10) for Z1, Z2 as printed (4.11)-(4.12); ``X_FIRST`` solves them for
#: X1, X2 instead (dividing by 2b, never zero) and eliminates Z1 then Z2.
THESIS = 0
X_FIRST = 1


@njit(cache=True)
def _thesis_coefficients(geo, q1, q2, sigma, ws, uni):
    """P1..P6 (bivariate in X2, Y1) and P12..P14 (in Y1) as in (4.13)-(4.23), multiplied out.

    (4.16) is (4.13) times 4 q1^2 q2^2, (4.17) is (4.14) times 4 q1^2, (4.23) is
    (4.15) times 4 q2^2; so P1 = q2^2 P4 and the eliminant carries a spurious
    factor in powers of q1 and q2 (deviation D8).
    """
    b, c, d1, d2, e12, e13, e23 = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6]
    kappa = (1.0 - sigma) ** 2  # (Y1 - Y2)^2 = kappa Y1^2
    k1 = b * b + c * c + q1 * q1 + e13 * e13 - d1 * d1
    k2 = b * b + c * c + q2 * q2 + e23 * e23 - d2 * d2
    # G = q2 (K1 + 2 c Y) - q1 (K2 - 2 b X2 + 2 sigma c Y) = 2 q1 q2 (Z1 - Z2) - 2 b q2 X1
    g = ws[0, :2, :2]
    g[0, 0] = q2 * k1 - q1 * k2
    g[0, 1] = 2.0 * c * (q2 - sigma * q1)
    g[1, 0] = 2.0 * b * q1
    qq = 4.0 * q1 * q1 * q2 * q2
    ws[1, 0, 0] = 4.0 * q2 * q2 * (q1 * q1 + b * b)  # P1
    for i in range(2):
        for j in range(2):
            ws[2, i, j] = 4.0 * b * q2 * g[i, j]  # P2
    ws[2, 1, 0] += -8.0 * q1 * q1 * q2 * q2
    poly2_mul_into(g, g, ws[3, :3, :3])  # P3
    ws[3, 2, 0] += qq
    ws[3, 0, 2] += qq * kappa
    ws[3, 0, 0] -= qq * e12 * e12
    ws[4, 0, 0] = 4.0 * (q1 * q1 + b * b)  # P4
    ws[5, 0, 0] = 4.0 * b * k1  # P5
    ws[5, 0, 1] = 8.0 * b * c
    ws[6, 0, 0] = k1 * k1 - 4.0 * q1 * q1 * e13 * e13  # P6
    ws[6, 0, 1] = 4.0 * c * k1
    ws[6, 0, 2] = 4.0 * c * c + 4.0 * q1 * q1
    uni[0, 0] = 4.0 * (q2 * q2 + b * b)  # P12
    uni[1, 0] = -4.0 * b * k2  # P13
    uni[1, 1] = -8.0 * b * sigma * c
    uni[2, 0] = k2 * k2 - 4.0 * q2 * q2 * e23 * e23  # P14
    uni[2, 1] = 4.0 * sigma * c * k2
    uni[2, 2] = 4.0 * c * c + 4.0 * q2 * q2
    return q2 * q2  # P1 = lambda P4


@njit(cache=True)
def _x_first_coefficients(geo, q1, q2, sigma, ws, uni):
    """The same quadratics with X1, X2 substituted from (4.9)-(4.10): unknowns Z1, Z2, Y1.

    ``2b X1 = 2 q1 Z1 - 2 c Y1 - K1`` and ``2b X2 = K2 + 2 sigma c Y1 - 2 q2 Z2``;
    (4.13), (4.14), (4.15) are multiplied by the constant 4 b^2. P1 = P4.
    """
    b, c, d1, d2, e12, e13, e23 = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6]
    kappa = (1.0 - sigma) ** 2
    k1 = b * b + c * c + q1 * q1 + e13 * e13 - d1 * d1
    k2 = b * b + c * c + q2 * q2 + e23 * e23 - d2 * d2
    bb = 4.0 * b * b
    # H = 2 b (X1 - X2) - 2 q1 Z1 = 2 q2 Z2 - (K1 + K2) - 2 c (1 + sigma) Y1
    h = ws[0, :2, :2]
    h[0, 0] = -(k1 + k2)
    h[1, 0] = 2.0 * q2
    h[0, 1] = -2.0 * c * (1.0 + sigma)
    ws[1, 0, 0] = 4.0 * (q1 * q1 + b * b)  # Z1^2 in 4b^2 (4.13)
    for i in range(2):
        for j in range(2):
            ws[2, i, j] = 4.0 * q1 * h[i, j]  # Z1^1
    ws[2, 1, 0] -= 2.0 * bb
    poly2_mul_into(h, h, ws[3, :3, :3])  # Z1^0
    ws[3, 2, 0] += bb
    ws[3, 0, 2] += bb * kappa
    ws[3, 0, 0] -= bb * e12 * e12
    ws[4, 0, 0] = 4.0 * (q1 * q1 + b * b)  # 4b^2 (4.14)
    ws[5, 0, 0] = -4.0 * q1 * k1
    ws[5, 0, 1] = -8.0 * q1 * c
    ws[6, 0, 0] = k1 * k1 - bb * e13 * e13
    ws[6, 0, 1] = 4.0 * c * k1
    ws[6, 0, 2] = 4.0 * c * c + bb
    uni[0, 0] = 4.0 * (q2 * q2 + b * b)  # 4b^2 (4.15)
    uni[1, 0] = -4.0 * q2 * k2
    uni[1, 1] = -8.0 * sigma * c * q2
    uni[2, 0] = k2 * k2 - bb * e23 * e23
    uni[2, 1] = 4.0 * sigma * c * k2
    uni[2, 2] = 4.0 * c * c + bb
    return 1.0


@njit(cache=True)
def _elimination(geo, q1, q2, sigma, variant, printed_typo, ws, m2, uni, det_scratch, poly, dialytic, red_scratch):
    """The eliminant (4.28) by the dialytic steps (4.16)-(4.27), without allocating.

    Workspace: ``ws`` (11, 5, 5) receives, indexed ``[power of v, power of Y1]``
    with v = X2 (thesis) or Z2 (``X_FIRST``), G or H, P1..P6 and det M1 in
    ``ws[0..7]`` (8-10 are scratch); ``uni`` (7, 12) P12, P13, P14 in rows 0-2;
    ``m2`` (4, 4, 6) the matrix (4.27); ``poly`` (>= 21) the determinant, whose
    first nine entries are the coefficients of (4.28). Returns lambda with
    P1 = lambda P4.
    """
    ws[:, :, :] = 0.0
    uni[:, :] = 0.0
    if variant == THESIS:
        lam = _thesis_coefficients(geo, q1, q2, sigma, ws, uni)
    else:
        lam = _x_first_coefficients(geo, q1, q2, sigma, ws, uni)
    p1, p2, p3 = ws[1, :1, :1], ws[2, :2, :2], ws[3, :3, :3]
    p4, p5, p6 = ws[4, :1, :1], ws[5, :1, :2], ws[6, :1, :3]
    # det M1 = resultant in the first unknown (4.20)-(4.22): row 4-k of ws[7] is P(7+k)(Y1)
    m1 = ws[7]
    quadratic_resultant_into(p1, p2, p3, p4, p5, p6, m1, ws[8:11])
    # det M1 has total degree <= 4 in (v, Y1), so P(7+k) has degree <= k in Y1
    p7, p8, p9, p10, p11 = m1[4, :1], m1[3, :2], m1[2, :3], m1[1, :4], m1[0, :5]
    p12, p13, p14 = uni[0, :1], uni[1, :2], uni[2, :3]
    if not dialytic and not printed_typo:
        # the same eliminant as det M2, as the resultant of (4.22) and (4.23)
        g = uni[3:6]  # (4.23) by powers of the second unknown: P14, P13, P12
        g[0, :3] = p14
        g[1, :2] = p13
        g[2, :1] = p12
        resultant_with_quadratic_into(m1, g, poly[: _DEGREE + 1], red_scratch)
        return lam
    # M2 (4.27); its entries are polynomials in Y1 of degree <= 5
    t1 = uni[6]
    m2[:, :, :] = 0.0
    _put(m2, 0, 1, p12, 1.0)
    _put(m2, 0, 2, p13, 1.0)
    _put(m2, 0, 3, p14, 1.0)
    _put(m2, 2, 0, p12, 1.0)
    _put(m2, 2, 1, p13, 1.0)
    _put(m2, 2, 2, p14, 1.0)
    # row 2, (4.24): (P13P7 - P12P8), (P14P7 - P12P9), -P12P10, -P12P11
    _put_product(m2, 1, 0, p13, p7, 1.0, t1)
    _put_product(m2, 1, 0, p12, p8, -1.0, t1)
    _put_product(m2, 1, 1, p14, p7, 1.0, t1)
    _put_product(m2, 1, 1, p12, p9, -1.0, t1)
    _put_product(m2, 1, 2, p12, p10, -1.0, t1)
    _put_product(m2, 1, 3, p12, p11, -1.0, t1)
    # row 4, (4.26): (P12P9 - P7P14), (P12P10 + P13P9 - P8P14), (P12P11 + P13P10), P13P11
    _put_product(m2, 3, 0, p12, p9, 1.0, t1)
    _put_product(m2, 3, 0, p7, p14, -1.0, t1)
    _put_product(m2, 3, 1, p12, p10, 1.0, t1)
    _put_product(m2, 3, 1, p13, p9, 1.0, t1)
    # (4.26) as printed has P9 P14 here; P8 P14 is correct (deviation D1)
    _put_product(m2, 3, 1, p9 if printed_typo else p8, p14, -1.0, t1)
    _put_product(m2, 3, 2, p12, p11, 1.0, t1)
    _put_product(m2, 3, 2, p13, p10, 1.0, t1)
    _put_product(m2, 3, 3, p13, p11, 1.0, t1)
    polynomial_matrix_determinant_4x4_into(m2, poly, det_scratch)
    return lam


@njit(cache=True)
def _put(m, i, j, p, sign):
    """``m[i, j] += sign * p`` for a polynomial entry of a polynomial matrix."""
    for k in range(min(p.shape[0], m.shape[2])):
        m[i, j, k] += sign * p[k]


@njit(cache=True)
def _put_product(m, i, j, a, b, sign, tmp):
    """``m[i, j] += sign * a * b``, using ``tmp`` for the product."""
    n = a.shape[0] + b.shape[0] - 1
    poly_mul_into(a, b, tmp)
    for k in range(min(n, m.shape[2])):
        m[i, j, k] += sign * tmp[k]


@njit(cache=True, inline="always")
def _eval2(p, x, y):
    """Evaluate a bivariate polynomial ``p[i, j] x^i y^j`` (Horner in y, then in x)."""
    total = 0.0 + 0.0j
    for i in range(p.shape[0] - 1, -1, -1):
        row = 0.0 + 0.0j
        for j in range(p.shape[1] - 1, -1, -1):
            row = row * y + p[i, j]
        total = total * x + row
    return total


@njit(cache=True, inline="always")
def _l1(z):
    """|Re z| + |Im z|: a magnitude within a factor sqrt(2) of |z|, without a square root."""
    return abs(z.real) + abs(z.imag)


@njit(cache=True, inline="always")
def _eval1(p, y):
    total = 0.0 + 0.0j
    for k in range(p.shape[0] - 1, -1, -1):
        total = total * y + p[k]
    return total


@njit(cache=True)
def _residuals(u, geo, q1, q2, sigma, f):
    """The five closure equations (4.4)-(4.8) / (4.29)-(4.33) at ``u = (X1, X2, Y1, Z1, Z2)``."""
    b, c, d1, d2, e12, e13, e23 = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6]
    x1, x2, y, z1, z2 = u[0], u[1], u[2], u[3], u[4]
    dy2 = (1.0 - sigma) * (1.0 - sigma)  # (Y1 - Y2)^2 = dy2 * Y^2
    f[0] = (x1 + b) ** 2 + (y + c) ** 2 + (z1 - q1) ** 2 - d1 * d1
    f[1] = (x2 - b) ** 2 + (sigma * y + c) ** 2 + (z2 - q2) ** 2 - d2 * d2
    f[2] = (x1 - x2) ** 2 + dy2 * y * y + (z1 - z2) ** 2 - e12 * e12
    f[3] = x1 * x1 + y * y + z1 * z1 - e13 * e13
    f[4] = x2 * x2 + y * y + z2 * z2 - e23 * e23


@njit(cache=True)
def _jacobian(u, geo, q1, q2, sigma, jac):
    """Jacobian of :func:`_residuals` with respect to ``u``."""
    b, c = geo[0], geo[1]
    x1, x2, y, z1, z2 = u[0], u[1], u[2], u[3], u[4]
    dy2 = (1.0 - sigma) * (1.0 - sigma)
    for i in range(5):
        for j in range(5):
            jac[i, j] = 0.0
    jac[0, 0] = 2 * (x1 + b)
    jac[0, 2] = 2 * (y + c)
    jac[0, 3] = 2 * (z1 - q1)
    jac[1, 1] = 2 * (x2 - b)
    jac[1, 2] = 2 * sigma * (sigma * y + c)
    jac[1, 4] = 2 * (z2 - q2)
    jac[2, 0] = 2 * (x1 - x2)
    jac[2, 1] = -2 * (x1 - x2)
    jac[2, 2] = 2 * dy2 * y
    jac[2, 3] = 2 * (z1 - z2)
    jac[2, 4] = -2 * (z1 - z2)
    jac[3, 0] = 2 * x1
    jac[3, 2] = 2 * y
    jac[3, 3] = 2 * z1
    jac[4, 1] = 2 * x2
    jac[4, 2] = 2 * y
    jac[4, 4] = 2 * z2


@njit(cache=True)
def _solve5(a, rhs):
    """Gaussian elimination with partial pivoting on a complex 5x5 system (in place).

    One complex division per pivot (its reciprocal); returns False if a pivot vanishes.
    """
    n = 5
    for k in range(n):
        piv = k
        best = abs(a[k, k].real) + abs(a[k, k].imag)
        for i in range(k + 1, n):
            size = abs(a[i, k].real) + abs(a[i, k].imag)
            if size > best:
                best = size
                piv = i
        if best < 1e-300:
            return False
        if piv != k:
            for j in range(n):
                a[k, j], a[piv, j] = a[piv, j], a[k, j]
            rhs[k], rhs[piv] = rhs[piv], rhs[k]
        inv = complex_divide(1.0 + 0.0j, a[k, k])
        a[k, k] = inv
        for i in range(k + 1, n):
            factor = a[i, k] * inv
            if factor == 0:
                continue
            for j in range(k + 1, n):
                a[i, j] -= factor * a[k, j]
            rhs[i] -= factor * rhs[k]
    for i in range(n - 1, -1, -1):
        acc = rhs[i]
        for j in range(i + 1, n):
            acc -= a[i, j] * rhs[j]
        rhs[i] = acc * a[i, i]  # a[i, i] holds the pivot's reciprocal
    return True


@njit(cache=True)
def _refine(u, geo, q1, q2, sigma, max_steps, f, jac):
    """Newton on the five closure equations; returns the final max |residual|.

    Stops at ``REFINE_TOLERANCE`` (scaled lengths squared); a residual is
    ``|Re| + |Im|`` of the equation's value.
    """
    res = 0.0
    for step in range(max_steps + 1):
        _residuals(u, geo, q1, q2, sigma, f)
        res = 0.0
        for i in range(5):
            res = max(res, _l1(f[i]))
        if res < REFINE_TOLERANCE or step == max_steps:
            break
        _jacobian(u, geo, q1, q2, sigma, jac)
        for i in range(5):
            f[i] = -f[i]
        if not _solve5(jac, f):
            break
        for i in range(5):
            u[i] += f[i]
    return res


@njit(cache=True)
def _make_workspace():
    return (
        np.zeros((11, 5, 5)),  # bivariate P's and det M1
        np.zeros((4, 4, 6)),  # M2
        np.zeros((7, 12)),  # univariate P's and scratch
        np.zeros(33),  # determinant scratch
        np.zeros(21),  # the eliminant
        np.zeros(_DEGREE, dtype=np.complex128),  # its roots
        np.zeros(5, dtype=np.complex128),  # Newton residual
        np.zeros((5, 5), dtype=np.complex128),  # Newton Jacobian
        np.zeros((2 * _DEGREE, 5), dtype=np.complex128),  # candidate solutions
        np.zeros(2 * _DEGREE),  # their residuals
        np.zeros((12, 12)),  # reduction scratch
    )


@njit(cache=True)
def _second_unknown_candidates(y, m1, p12, p13, p14):
    """Both roots of (4.23) at Y1 = y, ordered by how well they satisfy (4.22), det M1 = 0."""
    a_ = p12[0]
    b_ = _eval1(p13, y)
    c_ = _eval1(p14, y)
    disc = np.sqrt(b_ * b_ - 4.0 * a_ * c_)
    t = -0.5 * (b_ + disc) if (b_.real * disc.real + b_.imag * disc.imag) >= 0 else -0.5 * (b_ - disc)
    xa = t * (1.0 / a_)
    xb = complex_divide(c_, t) if t != 0 else xa
    # det M1 = P7 v^4 + ... + P11 with P(7+k) = m1[4 - k](y)
    # det M1 has total degree <= 4: the coefficient of v^k has degree <= 4 - k in y
    c0, c1, c2 = _eval1(m1[0, :5], y), _eval1(m1[1, :4], y), _eval1(m1[2, :3], y)
    c3, c4 = _eval1(m1[3, :2], y), m1[4, 0] + 0.0j
    errors = np.empty(2)
    for idx in range(2):
        v = xa if idx == 0 else xb
        av = _l1(v)
        total = (((c4 * v + c3) * v + c2) * v + c1) * v + c0
        size = (((_l1(c4) * av + _l1(c3)) * av + _l1(c2)) * av + _l1(c1)) * av + _l1(c0)
        errors[idx] = _l1(total) / (size + 1e-300)
    if abs(errors[0] - errors[1]) <= 1e-6 * max(errors[0], errors[1], 1e-12):
        # a tie is a conjugate pair (real y, complex v): positive imaginary part first
        return (xa, xb) if xa.imag >= xb.imag else (xb, xa)
    return (xa, xb) if errors[0] < errors[1] else (xb, xa)


@njit(cache=True)
def _complete_solution(y, v, u, variant, lam, b, c, k1, k2, q1, q2, q1e, q2e, sigma, p1, p2, p3, p4, p5, p6):
    """Back-substitute Y1 = y and the second unknown v into ``u = (X1, X2, Y1, Z1, Z2)``."""
    # the first unknown (X1, or Z1) from (4.16) - lambda (4.17), linear because P1 = lambda P4
    v2 = _eval2(p2, v, y)
    v3 = _eval2(p3, v, y)
    v5 = _eval2(p5, v, y)
    v6 = _eval2(p6, v, y)
    den = v2 - lam * v5
    if _l1(den) > 1e-12 * (_l1(v2) + lam * _l1(v5) + 1e-300):
        w = -complex_divide(v3 - lam * v6, den)
    else:  # fall back to the root of (4.17) that best satisfies (4.16)
        s4 = p4[0, 0]
        dd = np.sqrt(v5 * v5 - 4.0 * s4 * v6 + 0j)
        best = 1e300
        w = 0.0 + 0.0j
        for sgn in (-1.0, 1.0):
            cand = (-v5 + sgn * dd) / (2.0 * s4)
            err = abs(p1[0, 0] * cand * cand + v2 * cand + v3)
            if err < best:
                best = err
                w = cand
    u[2] = y
    if variant == THESIS:
        u[0] = w
        u[1] = v
        u[3] = (k1 + 2.0 * b * w + 2.0 * c * y) / (2.0 * q1e)  # (4.11)
        u[4] = (k2 - 2.0 * b * v + 2.0 * sigma * c * y) / (2.0 * q2e)  # (4.12) / mode 2
    else:
        u[3] = w
        u[4] = v
        u[0] = (2.0 * q1 * w - 2.0 * c * y - k1) / (2.0 * b)  # (4.9) solved for X1
        u[1] = (k2 + 2.0 * sigma * c * y - 2.0 * q2 * v) / (2.0 * b)  # (4.10) solved for X2


@njit(cache=True, inline="always")
def _same_solution(a, b):
    for i in range(5):
        if _l1(a[i] - b[i]) > DUPLICATE_TOLERANCE * (1.0 + _l1(a[i])):
            return False
    return True


@njit(cache=True)
def _solve_one(geo, q1, q2, sigma, variant, printed_typo, dialytic, out, resid, refine_steps, work, warm):
    """All solutions for one actuator pair (scaled lengths) into ``out``; returns how many.

    Each root Y1 is back-substituted with the root of (4.23) that best
    satisfies (4.22) and refined by Newton. Near-multiple roots can pair the
    same second unknown with two roots (a double real Y1 whose solutions are
    complex conjugates, Table 4.2 #1/#2 (D9); clusters of roots near Y1 = +-h),
    and Newton can then return one solution twice. When that happens, or a
    residual stays large, both choices of (4.23) are refined for every root and
    the distinct solutions with the smallest residuals are kept.

    With ``warm``, ``work``'s root array holds the roots of a nearby input on
    entry and seeds the root finder.

    Returns the number of solutions, negated if two of them coincide (a root
    lost in a cluster; the batch driver then retries from a cold start).
    """
    b, c, d1, d2, e13, e23 = geo[0], geo[1], geo[2], geo[3], geo[5], geo[6]
    ws, m2, uni, det_scratch, poly, roots, f, jac, cands, cand_res, red_scratch = work
    q1e, q2e = q1, q2
    if variant == THESIS:  # (4.11)-(4.12) divide by q_i
        q1e = q1 if abs(q1) >= ZERO_Q_OFFSET else ZERO_Q_OFFSET
        q2e = q2 if abs(q2) >= ZERO_Q_OFFSET else ZERO_Q_OFFSET
    lam = _elimination(
        geo, q1e, q2e, sigma, variant, printed_typo, ws, m2, uni, det_scratch, poly, dialytic, red_scratch
    )
    scale = 0.0
    for k in range(_DEGREE + 1):
        scale = max(scale, abs(poly[k]))
    n = _DEGREE
    while n > 0 and abs(poly[n]) <= 1e-13 * scale:
        n -= 1
    if n == 0:
        return 0
    if poly_roots_aberth(poly[: n + 1], roots[:n], 200, 1e-15, warm and n == _DEGREE) < 0 and warm:
        poly_roots_aberth(poly[: n + 1], roots[:n], 200, 1e-15, False)
    m1 = ws[7]
    p1, p2, p3 = ws[1, :1, :1], ws[2, :2, :2], ws[3, :3, :3]
    p4, p5, p6 = ws[4, :1, :1], ws[5, :1, :2], ws[6, :1, :3]
    p12, p13, p14 = uni[0, :1], uni[1, :2], uni[2, :3]
    k1 = b * b + c * c + q1e * q1e + e13 * e13 - d1 * d1
    k2 = b * b + c * c + q2e * q2e + e23 * e23 - d2 * d2
    clean = True
    # The closure equations are real: the solution of a root in the lower half
    # plane is the conjugate of its partner's. Solve the upper half first.
    for half in range(2):
        for r in range(n):
            y = roots[r]
            lower = y.imag < -CONJUGATE_TOLERANCE * (1.0 + _l1(y))
            if lower != (half == 1):
                continue
            partner = -1
            if lower:
                for s_ in range(n):
                    if roots[s_].imag > 0 and _l1(roots[s_] - np.conj(y)) < CONJUGATE_TOLERANCE * (1.0 + _l1(y)):
                        partner = s_
                        break
            if partner >= 0:
                for i in range(5):
                    out[r, i] = np.conj(out[partner, i])
                resid[r] = resid[partner]
            else:
                first, second = _second_unknown_candidates(y, m1, p12, p13, p14)
                _complete_solution(
                    y, first, out[r], variant, lam, b, c, k1, k2, q1, q2, q1e, q2e, sigma, p1, p2, p3, p4, p5, p6
                )  # fmt: skip
                resid[r] = _refine(out[r], geo, q1, q2, sigma, refine_steps, f, jac)
            if resid[r] > ACCEPT_RESIDUAL:
                clean = False
    for r in range(n):
        for s_ in range(r):
            if _same_solution(out[r], out[s_]):
                clean = False
    if clean:
        return n
    # slow path: both choices for every root, keep the best distinct ones
    for r in range(n):
        y = roots[r]
        first, second = _second_unknown_candidates(y, m1, p12, p13, p14)
        for idx in range(2):
            u = cands[2 * r + idx]
            _complete_solution(
                y, first if idx == 0 else second, u, variant, lam, b, c, k1, k2, q1, q2, q1e, q2e, sigma,
                p1, p2, p3, p4, p5, p6,
            )  # fmt: skip
            cand_res[2 * r + idx] = _refine(u, geo, q1, q2, sigma, refine_steps, f, jac)
    taken = np.zeros(2 * n, dtype=np.bool_)
    distinct = True
    for r in range(n):
        pick = -1
        for k in range(2 * n):
            if taken[k] or (pick >= 0 and cand_res[k] >= cand_res[pick]):
                continue
            duplicate = False
            for s_ in range(r):
                if _same_solution(cands[k], out[s_]):
                    duplicate = True
                    break
            if not duplicate:
                pick = k
        if pick < 0:  # fewer distinct solutions than roots: keep the root's own best candidate
            pick = 2 * r
            distinct = False
        taken[pick] = True
        for i in range(5):
            out[r, i] = cands[pick, i]
        resid[r] = cand_res[pick]
    return n if distinct else -n


#: Consecutive inputs of a batch closer than this (scaled) reuse the previous
#: roots as start points of the root finder (continuation).
WARM_START_RADIUS = 0.05


@njit(cache=True)
def _solve_batch(
    params, q, sigma, variant, printed_typo, dialytic, refine_steps, out, resid, counts, order, continuation
):
    work = _make_workspace()
    last = -1
    for i in range(order.shape[0]):
        k = order[i]
        warm = False
        if continuation and last >= 0 and counts[last] == _DEGREE:
            warm = max(abs(q[k, 0] - q[last, 0]), abs(q[k, 1] - q[last, 1])) < WARM_START_RADIUS
        q1, q2 = q[k, 0], q[k, 1]
        args = (params, q1, q2, sigma, variant, printed_typo, dialytic)
        found = _solve_one(*args, out[k], resid[k], refine_steps, work, warm)
        if found < 0 and warm:  # a root was lost from the warm start: start cold
            found = _solve_one(*args, out[k], resid[k], refine_steps, work, False)
        counts[k] = abs(found)
        last = k


@njit(cache=True)
def _eliminant(params, q1, q2, sigma, variant, printed_typo, dialytic):
    ws, m2, uni, det_scratch, poly, _, _, _, _, _, red = _make_workspace()
    _elimination(params, q1, q2, sigma, variant, printed_typo, ws, m2, uni, det_scratch, poly, dialytic, red)
    return poly[: _DEGREE + 1].copy()


def _scaled_params(geometry: AnkleGeometry) -> tuple[NDArray, float]:
    ell = geometry.characteristic_length
    g = geometry
    return np.array([g.b, g.c, g.d1, g.d2, g.e12, g.e13, g.e23]) / ell, ell


def _check_q(q: ArrayLike) -> NDArray:
    qq = np.asarray(q, dtype=float)
    if qq.shape[-1:] != (2,):
        raise InvalidParameterError(f"slider positions must be (q1, q2), got shape {qq.shape}")
    if not np.all(np.isfinite(qq)):
        raise InvalidParameterError(f"slider positions must be finite, got {qq[~np.isfinite(qq)][0]}")
    return qq


@dataclass(frozen=True)
class FKPolynomial:
    """The eliminant (4.28) for one input: ``coefficients[k]`` multiplies ``Y1**k`` (Y1 in metres)."""

    coefficients: NDArray
    roots: NDArray


_VARIANTS = {"thesis": THESIS, "x-first": X_FIRST}
_ELIMINANTS = {"dialytic": True, "reduced": False}


def _choice(table: dict, name: str, what: str):
    try:
        return table[name]
    except KeyError:
        raise InvalidParameterError(f"{what} must be one of {sorted(table)}, got {name!r}") from None


def _variant(name: str) -> int:
    return _choice(_VARIANTS, name, "elimination variant")


def _eliminant_method(name: str) -> bool:
    return _choice(_ELIMINANTS, name, "eliminant")


def fk_polynomial(
    geometry: AnkleGeometry,
    mode,
    q: ArrayLike,
    variant: str = "thesis",
    printed_typo: bool = False,
    eliminant: str = "dialytic",
) -> FKPolynomial:
    """The degree-8 polynomial in Y1 of eq. (4.28) and its roots, for one ``q = (q1, q2)`` in metres.

    ``variant="thesis"`` substitutes Z1, Z2 as in (4.11)-(4.12); ``"x-first"``
    substitutes X1, X2 instead (D8). ``printed_typo=True`` uses the "P9 P14"
    that (4.26) prints instead of "P8 P14", to show that it gives wrong roots (D1).
    ``eliminant="dialytic"`` expands det M2 (4.27); ``"reduced"`` computes the
    same polynomial by reducing (4.22) modulo (4.23)
    (:func:`rehabkit.core._polynomial_kernels.resultant_with_quadratic_into`). The
    polynomial is defined up to a constant factor.
    """
    m = check_mode(geometry, mode)
    qq = _check_q(q).reshape(2)
    p, ell = _scaled_params(geometry)
    q1, q2 = qq / ell
    v = _variant(variant)
    if v == THESIS:
        q1 = q1 if abs(q1) >= ZERO_Q_OFFSET else ZERO_Q_OFFSET
        q2 = q2 if abs(q2) >= ZERO_Q_OFFSET else ZERO_Q_OFFSET
    poly = _eliminant(p, q1, q2, m.sigma, v, printed_typo, _eliminant_method(eliminant))
    roots = np.empty(_DEGREE, dtype=np.complex128)
    poly_roots_aberth(poly, roots, 200, 1e-15)
    # back to metres: Y1 = ell * y, so the coefficient of y^k scales by ell^-k
    coefficients = poly * ell ** (-np.arange(_DEGREE + 1, dtype=float))
    return FKPolynomial(coefficients=coefficients, roots=np.sort_complex(roots * ell))


def angles_from_platform_points(points: ArrayLike, mode) -> NDArray:
    """Platform angles ``(psi_x, psi_y, psi_z)`` (rad) from ``(..., 2, 3)`` points B1, B2.

    Spec ``ankle.md`` §2.6, with ``m = (B1 + B2)/2`` and ``n = B2 - B1`` (unit):
    mode 1 (``R = R_y R_x``): ``psi_y = atan2(-n_z, n_x)``,
    ``psi_x = atan2(-m_y, m_x sin psi_y + m_z cos psi_y)``;
    mode 2 (``R = R_y R_z``): ``psi_y = atan2(m_x, m_z)``,
    ``psi_z = atan2(n_y, n_x cos psi_y - n_z sin psi_y)``.
    """
    pts = np.asarray(points, dtype=float)
    mid = 0.5 * (pts[..., 0, :] + pts[..., 1, :])
    n = pts[..., 1, :] - pts[..., 0, :]
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    out = np.zeros(pts.shape[:-2] + (3,))
    if OperatingMode.parse(mode) is OperatingMode.MODE_1:
        psi_y = np.arctan2(-n[..., 2], n[..., 0])
        out[..., 1] = psi_y
        out[..., 0] = np.arctan2(-mid[..., 1], mid[..., 0] * np.sin(psi_y) + mid[..., 2] * np.cos(psi_y))
    else:
        psi_y = np.arctan2(mid[..., 0], mid[..., 2])
        out[..., 1] = psi_y
        out[..., 2] = np.arctan2(n[..., 1], n[..., 0] * np.cos(psi_y) - n[..., 2] * np.sin(psi_y))
    return out


#: A solution lies on the type-2 singular surface when |det A| is below this
#: fraction of ``e13 e23 c`` (the scale of :mod:`.singularity`). The mode-2
#: home of the symmetric design is singular analytically and evaluates to
#: 1e-17 of the scale; in mode 2 of the prototype the fraction grows by 4e-3
#: per degree away from the singular curve, so this band is 4e-9 rad wide.
DET_A_ZERO_TOLERANCE = 1e-9

#: Two working candidates whose angles differ by less than this (rad, in every
#: angle) are one pose: the two branches meet on the type-2 singular curve, and
#: the elimination leaves a double root there split by about 1e-8 rad. 1e-5 rad
#: (2 arc seconds) is a sixth of the rotation one encoder count (1/150 mm) gives
#: at the prototype's stiffest lever (0.11 m/rad). The same margin is allowed
#: at the edges of the range of motion.
SAME_POSE_TOLERANCE = 1e-5

#: With psi_y locked (mode 2 as built), a candidate keeps the lock when
#: |psi_y| is below this (rad): 100 times the forward solver's error at the
#: singular home (1e-8 rad). The pose across the singular curve from a locked
#: pose differs from it along the uncontrolled direction psi_y' : psi_z' =
#: a c : K (spec §6.3); if it passed the lock too it would lie within
#: sqrt(1 + (K / a c)^2) x 1e-6 rad of the locked pose (3.4e-6 rad for the
#: prototype, 1.9e-6 for Table 4.1), below SAME_POSE_TOLERANCE: the same pose.
LOCKED_PSI_Y_TOLERANCE = 1e-6


@dataclass(frozen=True)
class AssemblyBranch:
    """The discrete invariants of one real solution: what changes only through a singularity.

    Attributes
    ----------
    leg_signs : tuple of int
        ``sign(u_iz)`` for legs 1 and 2, with ``u_iz = (Z_i - q_i) / d_i`` the
        cosine of rod i to its guide: +1 when carriage i is behind its
        platform point (the minus branch of (4.48), deviation D2, the way the
        robot is built), -1 in front. It changes only where a rod is
        perpendicular to its guide, a type-1 singularity (``det B = 0``).
    det_a_sign : int
        Sign of ``det A`` of the input-output equation (4.44) at this solution
        (its aspect: the side of the type-2 singular surface ``det A = 0``),
        0 when ``|det A| <= DET_A_ZERO_TOLERANCE e13 e23 c``.
    det_a : float
        ``det A`` (m^3).
    """

    leg_signs: tuple[int, int]
    det_a_sign: int
    det_a: float


@dataclass(frozen=True)
class AssemblyMode:
    """One real solution of the forward displacement problem (SI)."""

    points: NDArray  # (2, 3): B1, B2
    angles: NDArray  # (3,): psi_x, psi_y, psi_z
    residual: float  # max |closure residual| in m^2
    branch: AssemblyBranch | None = None  # its invariants (None if built without a geometry)

    @property
    def is_working_mode(self) -> bool:
        """On the working sheet of the central joint (Table 4.3 #1 / 4.5 #3 family): |angles| < 90 deg.

        The RR joint at O is built as a universal joint (Table 5.1 lists three),
        whose cross cannot bend a right angle, so the built robot keeps both of
        its angles within (-90, 90) deg. This is one condition of :func:`decide_working_mode`,
        which decides the working label.
        """
        return bool(np.all(np.abs(self.angles) < math.pi / 2))


@dataclass(frozen=True)
class WorkingDecision:
    """Which real solution is the working one, and whether the actuator positions decide it.

    Attributes
    ----------
    working : AssemblyMode or None
        The working assembly mode; None when no solution is in the working
        branch or when two distinct ones are (``ambiguous``).
    candidates : tuple of AssemblyMode
        The distinct poses of the working branch that remained when the
        decision was made (one per pose; solutions within
        :data:`SAME_POSE_TOLERANCE` of each other are one pose).
    ambiguous : bool
        True when two or more distinct candidates remain: the robot may be in
        either for these actuator positions.
    reason : str
        How it was decided: ``"unique"`` (one pose in the working branch),
        ``"range of motion"`` (only one candidate within the geometry's range),
        ``"psi_y lock"`` (only one keeps psi_y = 0), ``"reference"`` (nearest
        the given previous pose), ``"ambiguous"`` or ``"none"`` (no candidate).
    """

    working: AssemblyMode | None
    candidates: tuple[AssemblyMode, ...]
    ambiguous: bool
    reason: str


@dataclass(frozen=True)
class FKSolutions:
    """All solutions of the forward displacement for one ``q``.

    ``solutions`` is ``(n, 5)`` complex: ``X1, X2, Y1, Z1, Z2`` in metres, in
    the order of the polynomial's roots (n = 8 unless the leading coefficient
    vanishes). ``assembly_modes`` lists the real ones. ``geometry`` is the
    robot they were solved for (its range of motion and home aspect enter
    :func:`decide_working_mode`).
    """

    q: NDArray
    mode: OperatingMode
    solutions: NDArray
    residuals: NDArray
    assembly_modes: tuple[AssemblyMode, ...]
    geometry: AnkleGeometry | None = field(default=None, repr=False, compare=False)

    def working_mode(self, reference: ArrayLike | None = None, *, lock_psi_y: bool = False) -> AssemblyMode | None:
        """The working assembly mode, or None when there is none or the positions do not decide it.

        Parameters
        ----------
        reference : array_like, optional
            A previous pose ``(psi_x, psi_y, psi_z)`` (rad). When given, the
            working-branch candidate nearest it is returned (continuity, as
            the real-time solver uses it).
        lock_psi_y : bool
            Mode 2 as built, psi_y locked (thesis §5.4).

        Returns
        -------
        AssemblyMode or None
            ``decide_working_mode(self, reference, lock_psi_y).working``; see
            :func:`decide_working_mode` for the criterion.
        """
        return decide_working_mode(self, reference, lock_psi_y=lock_psi_y).working

    def working_decision(self, reference: ArrayLike | None = None, *, lock_psi_y: bool = False) -> WorkingDecision:
        """The full :class:`WorkingDecision` (candidates, ambiguity, reason); see :func:`decide_working_mode`."""
        return decide_working_mode(self, reference, lock_psi_y=lock_psi_y)


def _points_from_solution(sol: NDArray, sigma: float) -> NDArray:
    x1, x2, y, z1, z2 = sol
    return np.array([[x1, y, z1], [x2, sigma * y, z2]])


def _det_a_scale(geometry: AnkleGeometry) -> float:
    return geometry.e13 * geometry.e23 * geometry.c


def _det_a(geometry: AnkleGeometry, mode: OperatingMode, points: NDArray, q: NDArray) -> float:
    """``det A`` of (4.44) from the platform points and slider positions (m^3).

    A's rows are ``[(B_i x u_i)^T, u_i^T]`` for the rods (i = 1, 2),
    ``[(s x c j)^T, s^T]`` for $mod and ``[0, I]`` for the three rows that fix
    O, so ``det A`` is the determinant of the 3x3 block of moment rows. The
    rods are the solution's own, ``u_i = (B_i - A_i) / d_i``, whichever branch
    its legs are in.
    """
    rods = points - geometry.guide_points(q)
    u = rods / geometry.rod_lengths[:, None]
    s = points[1] - points[0] if mode is OperatingMode.MODE_1 else points[0] + points[1]
    s = s / np.linalg.norm(s)
    block = np.array([np.cross(points[0], u[0]), np.cross(points[1], u[1]), geometry.c * np.cross(s, [0.0, 1.0, 0.0])])
    return float(np.linalg.det(block))


def _sign(value: float, zero: float) -> int:
    return 0 if abs(value) <= zero else (1 if value > 0 else -1)


def assembly_branch(geometry: AnkleGeometry, mode, q: ArrayLike, points: ArrayLike) -> AssemblyBranch:
    """The branch invariants of one configuration: leg signs and the aspect (sign of det A).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    q : array_like
        Slider positions ``(q1, q2)`` (m).
    points : array_like
        ``(2, 3)`` platform points B1, B2 (m) of a solution of the closure
        equations (4.4)-(4.8) / (4.29)-(4.33) for ``q``.

    Returns
    -------
    AssemblyBranch
        ``sign(Z_i - q_i)`` per leg (type-1 invariant) and the sign of
        ``det A`` of (4.44) (type-2 invariant).
    """
    m = OperatingMode.parse(mode)
    qq = np.asarray(q, dtype=float).reshape(2)
    pts = np.asarray(points, dtype=float).reshape(2, 3)
    det = _det_a(geometry, m, pts, qq)
    legs = tuple(1 if dz > 0 else -1 for dz in pts[:, 2] - qq)
    return AssemblyBranch(leg_signs=legs, det_a_sign=_sign(det, DET_A_ZERO_TOLERANCE * _det_a_scale(geometry)),
                          det_a=det)  # fmt: skip


def home_aspects(geometry: AnkleGeometry, mode) -> tuple[int, ...]:
    """The signs of ``det A`` of the aspects that adjoin the home pose.

    ``(sign det A(home),)`` when home is not type-2 singular (mode 1); both
    ``(-1, 1)`` when it is (mode 2 of a symmetric design, det A = 0 at home,
    deviation D10): the singular curve passes through home, and the robot
    leaves home into either side without crossing it.
    """
    m = check_mode(geometry, mode)
    home = geometry.home_points
    radicand = geometry.rod_lengths**2 - (home[:, 0] - geometry.guide_x) ** 2 - geometry.c**2
    q_home = home[:, 2] - np.sqrt(radicand)
    sign = _sign(_det_a(geometry, m, home, q_home), DET_A_ZERO_TOLERANCE * _det_a_scale(geometry))
    return (-1, 1) if sign == 0 else (sign,)


def _in_working_branch(a: AssemblyMode, aspects: tuple[int, ...]) -> bool:
    if not a.is_working_mode:
        return False
    if a.branch is None:  # built without a geometry: the sheet is all that can be checked
        return True
    return a.branch.leg_signs == (1, 1) and (a.branch.det_a_sign == 0 or a.branch.det_a_sign in aspects)


def _same_pose(a: AssemblyMode, b: AssemblyMode) -> bool:
    return float(np.max(np.abs(a.angles - b.angles))) <= SAME_POSE_TOLERANCE


def _distinct_poses(modes: list[AssemblyMode], lock_psi_y: bool = False) -> list[AssemblyMode]:
    """One representative per pose, in the order of first appearance.

    The representative is the member nearest home, or with the psi_y lock the one nearest psi_y = 0.
    """
    groups: list[list[AssemblyMode]] = []
    for a in modes:
        for grp in groups:
            if any(_same_pose(a, b) for b in grp):
                grp.append(a)
                break
        else:
            groups.append([a])
    if lock_psi_y:
        return [min(grp, key=lambda a: abs(float(a.angles[1]))) for grp in groups]
    return [min(grp, key=lambda a: float(np.linalg.norm(a.angles))) for grp in groups]


def _within_range(geometry: AnkleGeometry, a: AssemblyMode) -> bool:
    rom = geometry.range_of_motion
    return bool(np.all((a.angles >= rom.lower - SAME_POSE_TOLERANCE) & (a.angles <= rom.upper + SAME_POSE_TOLERANCE)))


def decide_working_mode(
    solutions: FKSolutions, reference: ArrayLike | None = None, *, lock_psi_y: bool = False
) -> WorkingDecision:
    """Which real solution the built robot is in, from the actuator positions alone where they decide it.

    The working branch is the set of configurations the built robot reaches
    from home without crossing a singularity. A real solution belongs to it
    when

    1. both legs are in the built branch, ``Z_i - q_i > 0`` (the minus branch
       of (4.48), D2): ``sign(u_iz)`` changes only through a type-1
       singularity;
    2. both angles of the central universal joint are within (-90, 90) deg
       (:attr:`AssemblyMode.is_working_mode`);
    3. its aspect adjoins home: ``sign det A`` equals the home's, or is either
       sign when ``det A(home) = 0`` (:func:`home_aspects`). In mode 1 det A
       keeps the home's sign over the whole range of motion, so this removes
       the solutions across a type-2 singularity. In mode 2 the singular
       curve passes through home (D10) and both sides are working.

    With ``lock_psi_y`` (mode 2 as built, thesis §5.4) a candidate must also
    keep ``|psi_y| <= LOCKED_PSI_Y_TOLERANCE``.

    Then, with solutions within :data:`SAME_POSE_TOLERANCE` counted as one pose:

    * one pose left: it is the working one (``"unique"``, or ``"psi_y lock"``
      when the lock removed the others);
    * with a ``reference`` (a previous pose): the candidate nearest it
      (``"reference"``);
    * several: if exactly one lies within the geometry's range of motion, it
      (``"range of motion"``); otherwise the positions do not decide it:
      ``working`` is None, ``ambiguous`` is True and ``candidates`` lists the
      poses (those within the range, or all if none is).

    In mode 2 without the lock the last case is the rule, not the exception:
    the actuation map folds along the singular curve, so each q has one pose
    on either side of it (mirror images along the uncontrolled direction
    ``psi_y' : psi_z' = a c : K``, spec §6.3) and both lie in the range of
    motion except near its corners (docs ``ankle-kinematics.md``).

    Parameters
    ----------
    solutions : FKSolutions
        The output of :func:`solve_forward_displacement`.
    reference : array_like, optional
        A previous pose ``(psi_x, psi_y, psi_z)`` (rad).
    lock_psi_y : bool
        Mode 2 as built, with psi_y locked.

    Returns
    -------
    WorkingDecision

    Raises
    ------
    InvalidParameterError
        ``lock_psi_y`` in mode 1.
    """
    mode = solutions.mode
    if lock_psi_y and mode is not OperatingMode.MODE_2:
        raise InvalidParameterError("the psi_y lock belongs to mode 2 (the built robot's inversion/eversion mode)")
    geometry = solutions.geometry
    aspects = home_aspects(geometry, mode) if geometry is not None else (-1, 1)
    branch = [a for a in solutions.assembly_modes if _in_working_branch(a, aspects)]
    reason = "unique"
    if lock_psi_y:
        kept = [a for a in branch if abs(a.angles[1]) <= LOCKED_PSI_Y_TOLERANCE]
        if len(_distinct_poses(kept)) < len(_distinct_poses(branch)):
            reason = "psi_y lock"
        branch = kept
    poses = _distinct_poses(branch, lock_psi_y)
    if not poses:
        return WorkingDecision(None, (), False, "none")
    if reference is not None:
        ref = np.asarray(reference, dtype=float).reshape(3)
        best = min(branch, key=lambda a: float(np.linalg.norm(a.angles - ref)))
        return WorkingDecision(best, tuple(poses), False, "reference" if len(poses) > 1 else reason)
    if len(poses) == 1:
        return WorkingDecision(poses[0], tuple(poses), False, reason)
    if geometry is not None:
        inside = [a for a in poses if _within_range(geometry, a)]
        if len(inside) == 1:
            return WorkingDecision(inside[0], tuple(poses), False, "range of motion")
        if inside:
            poses = inside
    return WorkingDecision(None, tuple(poses), True, "ambiguous")


def _assemble(geometry, mode, qq, sols, resid, count) -> FKSolutions:
    """The solutions of one input (SI) with its real assembly modes and their branches."""
    s, r = sols[:count], resid[:count]
    ell = geometry.characteristic_length
    modes = []
    for k in range(count):
        if np.max(np.abs(s[k].imag)) <= REAL_TOLERANCE * ell:
            pts = _points_from_solution(s[k].real, mode.sigma)
            modes.append(AssemblyMode(points=pts, angles=angles_from_platform_points(pts, mode), residual=float(r[k]),
                                      branch=assembly_branch(geometry, mode, qq, pts)))  # fmt: skip
    return FKSolutions(q=qq.copy(), mode=mode, solutions=s, residuals=r, assembly_modes=tuple(modes), geometry=geometry)


def solve_forward_displacement(
    geometry: AnkleGeometry,
    mode,
    q: ArrayLike,
    variant: str = "x-first",
    refine_steps: int = 20,
    printed_typo: bool = False,
    eliminant: str = "dialytic",
) -> FKSolutions:
    """All eight solutions of the forward displacement for ``q = (q1, q2)`` (m), thesis §4.2.1.

    ``variant="thesis"`` is the elimination exactly as printed (Z substituted,
    spurious factors of q1, q2); the default ``"x-first"`` is the same dialytic
    elimination with X substituted, which keeps its precision when a slider
    passes q_i = 0 (D8). ``refine_steps`` Newton steps on the closure equations
    polish each solution (at most; they stop at REFINE_TOLERANCE).
    ``eliminant`` is ``"dialytic"`` (det M2 of (4.27), the thesis's) or
    ``"reduced"`` (the same polynomial, see :func:`fk_polynomial`).
    """
    m = check_mode(geometry, mode)
    qq = _check_q(q).reshape(2)
    sols, resid, counts = _solve_scaled(geometry, m, qq[None, :], variant, printed_typo, eliminant, refine_steps,
                                        continuation=False)  # fmt: skip
    return _assemble(geometry, m, qq, sols[0], resid[0], int(counts[0]))


def _solve_scaled(geometry, mode, q, variant, printed_typo, eliminant, refine_steps, continuation):
    """Run the compiled solver on ``q`` (n, 2) in metres; solutions (m) and residuals (m^2) back in SI."""
    p, ell = _scaled_params(geometry)
    n = q.shape[0]
    sols = np.zeros((n, _DEGREE, 5), dtype=np.complex128)
    resid = np.zeros((n, _DEGREE))
    counts = np.zeros(n, dtype=np.int64)
    order = _snake_order(q) if continuation else np.arange(n, dtype=np.int64)
    args = (p, q / ell, mode.sigma, _variant(variant), printed_typo, _eliminant_method(eliminant))
    _solve_batch(*args, refine_steps, sols, resid, counts, order, continuation)
    sols *= ell  # in place: a second array of 640 bytes per input would cost more than the scaling
    resid *= ell**2
    return sols, resid, counts


def _snake_order(q: NDArray) -> NDArray:
    """An order of the inputs in which consecutive ones are close: rows of q1, alternating along q2."""
    n = q.shape[0]
    if n < 3:
        return np.arange(n, dtype=np.int64)
    rows = max(1, int(np.sqrt(n) / 2))
    span = np.ptp(q[:, 0]) or 1.0
    row = np.minimum(((q[:, 0] - q[:, 0].min()) / span * rows).astype(np.int64), rows - 1)
    along = (q[:, 1] - q[:, 1].min()) / ((np.ptp(q[:, 1]) or 1.0) * (1.0 + 1e-9))  # in [0, 1)
    along = np.where(row % 2 == 0, along, 1.0 - 1e-12 - along)
    return np.argsort(row + along).astype(np.int64)  # one sort on a single key: row, then along


def solve_forward_displacement_batch(
    geometry: AnkleGeometry,
    mode,
    q: ArrayLike,
    variant: str = "x-first",
    refine_steps: int = 20,
    continuation: bool = True,
    eliminant: str = "reduced",
) -> tuple[NDArray, NDArray, NDArray]:
    """All solutions for a batch ``q`` of shape ``(n, 2)`` (m), in one compiled loop.

    Returns ``(solutions, residuals, counts)``: ``(n, 8, 5)`` complex
    ``X1, X2, Y1, Z1, Z2`` in metres, ``(n, 8)`` max closure residuals in m^2
    and ``(n,)`` number of roots found per input (8 unless the eliminant's
    degree drops; unused rows are zero).

    With ``continuation`` the inputs are visited in an order where consecutive
    ones are close, and each input's root finder starts from its
    predecessor's roots; the solutions are the same as from a cold start (a
    test holds them together) and come in the input order. The eliminant is
    computed by the reduction of (4.22) modulo (4.23) unless
    ``eliminant="dialytic"``; it is the same polynomial as det M2.
    """
    m = check_mode(geometry, mode)
    qq = np.ascontiguousarray(_check_q(q).reshape(-1, 2))
    sols, resid, counts = _solve_scaled(geometry, m, qq, variant, False, eliminant, refine_steps, continuation)
    return sols, resid, counts
