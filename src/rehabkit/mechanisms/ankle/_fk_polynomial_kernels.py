"""Compiled kernels of the forward displacement by Sylvester elimination (see :mod:`.fk_polynomial`).

The elimination (4.4)-(4.33), the back-substitution and Newton refinement, and the batched driver,
in lengths divided by the mean rod length. The public functions, their validation and the readable
statements of each step are in :mod:`rehabkit.mechanisms.ankle.fk_polynomial`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rehabkit.core._polynomial_kernels import (
    complex_divide,
    poly2_mul_into,
    poly_mul_into,
    poly_roots_aberth,
    polynomial_matrix_determinant_4x4_into,
    quadratic_resultant_into,
    resultant_with_quadratic_into,
)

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
def _elimination(geo, case, method, work):
    """The eliminant (4.28) by the dialytic steps (4.16)-(4.27), without allocating.

    Workspace: ``ws`` (11, 5, 5) receives, indexed ``[power of v, power of Y1]``
    with v = X2 (thesis) or Z2 (``X_FIRST``), G or H, P1..P6 and det M1 in
    ``ws[0..7]`` (8-10 are scratch); ``uni`` (7, 12) P12, P13, P14 in rows 0-2;
    ``m2`` (4, 4, 6) the matrix (4.27); ``poly`` (>= 21) the determinant, whose
    first nine entries are the coefficients of (4.28). Returns lambda with
    P1 = lambda P4. ``case`` = (q1, q2, sigma); ``method`` starts with (variant, printed_typo, dialytic);
    ``work`` is :func:`_make_workspace`'s tuple.
    """
    q1, q2, sigma = case
    variant, printed_typo, dialytic = method[0], method[1], method[2]
    ws, m2, uni, det_scratch, poly, red_scratch = work[0], work[1], work[2], work[3], work[4], work[10]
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
def _complete_solution(y, v, u, sub, polys):
    """Back-substitute Y1 = y and the second unknown v into ``u = (X1, X2, Y1, Z1, Z2)``.

    ``sub`` = (variant, lambda, b, c, k1, k2, q1, q2, q1e, q2e, sigma), ``polys`` = (P1, ..., P6).
    """
    variant, lam, b, c, k1, k2, q1, q2, q1e, q2e, sigma = sub
    p1, p2, p3, p4, p5, p6 = polys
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
def _solve_one(geo, case, method, out, resid, work, warm):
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
    ``case`` = (q1, q2, sigma); ``method`` = (variant, printed_typo, dialytic, refine_steps).
    """
    q1, q2, sigma = case
    variant, printed_typo, dialytic, refine_steps = method
    b, c, d1, d2, e13, e23 = geo[0], geo[1], geo[2], geo[3], geo[5], geo[6]
    ws, m2, uni, det_scratch, poly, roots, f, jac, cands, cand_res, red_scratch = work
    q1e, q2e = q1, q2
    if variant == THESIS:  # (4.11)-(4.12) divide by q_i
        q1e = q1 if abs(q1) >= ZERO_Q_OFFSET else ZERO_Q_OFFSET
        q2e = q2 if abs(q2) >= ZERO_Q_OFFSET else ZERO_Q_OFFSET
    lam = _elimination(geo, (q1e, q2e, sigma), method, work)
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
    sub = (variant, lam, b, c, k1, k2, q1, q2, q1e, q2e, sigma)
    polys = (p1, p2, p3, p4, p5, p6)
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
                _complete_solution(y, first, out[r], sub, polys)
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
            _complete_solution(y, first if idx == 0 else second, u, sub, polys)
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
def _solve_batch(params, q, sigma, method, continuation, results):
    """Every input ``q`` (n, 2) into ``results`` = (out, resid, counts, order); ``method`` as in :func:`_solve_one`."""
    out, resid, counts, order = results
    work = _make_workspace()
    last = -1
    for i in range(order.shape[0]):
        k = order[i]
        warm = False
        if continuation and last >= 0 and counts[last] == _DEGREE:
            warm = max(abs(q[k, 0] - q[last, 0]), abs(q[k, 1] - q[last, 1])) < WARM_START_RADIUS
        case = (q[k, 0], q[k, 1], sigma)
        found = _solve_one(params, case, method, out[k], resid[k], work, warm)
        if found < 0 and warm:  # a root was lost from the warm start: start cold
            found = _solve_one(params, case, method, out[k], resid[k], work, False)
        counts[k] = abs(found)
        last = k


@njit(cache=True)
def _eliminant(params, case, method):
    """The eliminant's coefficients for ``case`` = (q1, q2, sigma), ``method`` = (variant, printed_typo, dialytic)."""
    work = _make_workspace()
    _elimination(params, case, method, work)
    return work[4][: _DEGREE + 1].copy()
