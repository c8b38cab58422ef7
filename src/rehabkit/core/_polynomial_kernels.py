"""Polynomial arithmetic for Sylvester dialytic elimination, and batched roots.

Polynomials are coefficient arrays in *ascending* powers (``c[k]`` multiplies
``x**k``, as in :mod:`numpy.polynomial`). A bivariate polynomial is a 2-D
array ``c[i, j]`` multiplying ``x**i * y**j``.

Dialytic elimination (Sylvester; Tsai, *Robot Analysis*, §3.x; ankle thesis
§4.2.1) turns two polynomial equations in ``x`` whose coefficients are
polynomials in other unknowns into the vanishing determinant of a matrix of
those coefficients. The helpers here build such matrices and expand their
determinants exactly in polynomial arithmetic, so that the eliminant's
coefficients are obtained without any symbolic algebra at run time.

The functions are compiled with numba (``cache=True``) because the ankle
robot's forward kinematics evaluates them for every actuator pair of a batch.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "complex_divide",
    "poly_mul",
    "poly_mul_into",
    "poly2_mul_into",
    "quadratic_resultant_into",
    "polynomial_matrix_determinant_4x4_into",
    "remainder_mod_quadratic_into",
    "resultant_with_quadratic_into",
    "poly_add",
    "poly_sub",
    "poly2_mul",
    "poly2_add",
    "poly2_sub",
    "quadratic_resultant",
    "sylvester_matrix_quadratics",
    "polynomial_matrix_determinant_4x4",
    "poly_roots_aberth",
    "poly_roots",
]


@njit(cache=True)
def poly_mul_into(a, b, out):
    """``out[:len(a)+len(b)-1] = a * b`` for univariate polynomials; no allocation."""
    n = a.shape[0] + b.shape[0] - 1
    for k in range(n):
        out[k] = 0.0
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            out[i + j] += a[i] * b[j]


@njit(cache=True)
def poly_mul(a, b):
    """Product of two univariate polynomials (float64 coefficients)."""
    out = np.zeros(a.shape[0] + b.shape[0] - 1)
    poly_mul_into(a, b, out)
    return out


@njit(cache=True)
def poly_add(a, b):
    """Sum of two univariate polynomials of any lengths."""
    out = np.zeros(max(a.shape[0], b.shape[0]))
    out[: a.shape[0]] += a
    out[: b.shape[0]] += b
    return out


@njit(cache=True)
def poly_sub(a, b):
    """Difference ``a - b`` of two univariate polynomials of any lengths."""
    out = np.zeros(max(a.shape[0], b.shape[0]))
    out[: a.shape[0]] += a
    out[: b.shape[0]] -= b
    return out


@njit(cache=True)
def poly2_mul_into(a, b, out, sign=1.0):
    """``out += sign * a * b`` for bivariate polynomials ``a[i, j] x^i y^j``; no allocation.

    ``out`` must be at least ``(a.shape[0] + b.shape[0] - 1, a.shape[1] + b.shape[1] - 1)``.
    """
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            aij = sign * a[i, j]
            if aij == 0.0:
                continue
            for k in range(b.shape[0]):
                for m in range(b.shape[1]):
                    out[i + k, j + m] += aij * b[k, m]


@njit(cache=True)
def poly2_mul(a, b):
    """Product of two bivariate polynomials ``a[i, j] x^i y^j``."""
    out = np.zeros((a.shape[0] + b.shape[0] - 1, a.shape[1] + b.shape[1] - 1))
    poly2_mul_into(a, b, out)
    return out


@njit(cache=True)
def poly2_add(a, b):
    """Sum of two bivariate polynomials of any shapes."""
    out = np.zeros((max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1])))
    out[: a.shape[0], : a.shape[1]] += a
    out[: b.shape[0], : b.shape[1]] += b
    return out


@njit(cache=True)
def poly2_sub(a, b):
    """Difference ``a - b`` of two bivariate polynomials of any shapes."""
    out = np.zeros((max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1])))
    out[: a.shape[0], : a.shape[1]] += a
    out[: b.shape[0], : b.shape[1]] -= b
    return out


@njit(cache=True)
def quadratic_resultant_into(a1, b1, c1, a2, b2, c2, out, scratch):
    """:func:`quadratic_resultant` writing into ``out`` with a ``(3, n, n)`` ``scratch``; no allocation.

    ``out`` and each ``scratch[k]`` must hold the products' shapes (``(5, 5)``
    suffices for quadratic coefficients in two variables of degree <= 2).
    """
    u, v, w = scratch[0], scratch[1], scratch[2]
    u[:, :] = 0.0
    v[:, :] = 0.0
    w[:, :] = 0.0
    out[:, :] = 0.0
    poly2_mul_into(a1, c2, u)
    poly2_mul_into(a2, c1, u, -1.0)
    poly2_mul_into(a1, b2, v)
    poly2_mul_into(a2, b1, v, -1.0)
    poly2_mul_into(b1, c2, w)
    poly2_mul_into(b2, c1, w, -1.0)
    # shapes of the three combinations from those of the products (no scan of the arrays)
    nu0 = max(a1.shape[0] + c2.shape[0], a2.shape[0] + c1.shape[0]) - 1
    nu1 = max(a1.shape[1] + c2.shape[1], a2.shape[1] + c1.shape[1]) - 1
    nv0 = max(a1.shape[0] + b2.shape[0], a2.shape[0] + b1.shape[0]) - 1
    nv1 = max(a1.shape[1] + b2.shape[1], a2.shape[1] + b1.shape[1]) - 1
    nw0 = max(b1.shape[0] + c2.shape[0], b2.shape[0] + c1.shape[0]) - 1
    nw1 = max(b1.shape[1] + c2.shape[1], b2.shape[1] + c1.shape[1]) - 1
    poly2_mul_into(u[:nu0, :nu1], u[:nu0, :nu1], out)
    poly2_mul_into(v[:nv0, :nv1], w[:nw0, :nw1], out, -1.0)


@njit(cache=True)
def quadratic_resultant(a1, b1, c1, a2, b2, c2):
    """Resultant in ``x`` of ``a1 x^2 + b1 x + c1`` and ``a2 x^2 + b2 x + c2``.

    The coefficients are bivariate polynomials (2-D arrays) in the remaining
    unknowns. The resultant equals the determinant of the 4x4 Sylvester matrix
    of :func:`sylvester_matrix_quadratics` (ankle thesis eqs. 4.20-4.22), here in
    its closed form ``(a1 c2 - a2 c1)^2 - (a1 b2 - a2 b1)(b1 c2 - b2 c1)``.
    """
    rows = 2 * (max(a1.shape[0], a2.shape[0]) + max(b1.shape[0], c1.shape[0], b2.shape[0], c2.shape[0])) - 3
    cols = 2 * (max(a1.shape[1], a2.shape[1]) + max(b1.shape[1], c1.shape[1], b2.shape[1], c2.shape[1])) - 3
    side = max(rows, cols)
    out = np.zeros((side, side))
    scratch = np.zeros((3, side, side))
    quadratic_resultant_into(a1, b1, c1, a2, b2, c2, out, scratch)
    return out


def sylvester_matrix_quadratics(a1, b1, c1, a2, b2, c2) -> np.ndarray:
    """The dialytic matrix of two quadratics in the thesis's row order, eq. (4.21).

    Rows are ``x*f, f, x*g, g`` written as ``[0, a, b, c]`` / ``[a, b, c, 0]`` against
    the monomial vector ``[x^3, x^2, x, 1]``. Scalars give a numeric matrix.
    """
    return np.array([[0.0, a1, b1, c1], [a1, b1, c1, 0.0], [0.0, a2, b2, c2], [a2, b2, c2, 0.0]], dtype=float)


@njit(cache=True)
def _length(p):
    """Number of coefficients up to the last non-zero one (at least 1)."""
    n = p.shape[0]
    while n > 1 and p[n - 1] == 0.0:
        n -= 1
    return n


@njit(cache=True)
def _minor_into(a, b, c, d, out, tmp):
    """``out = a d - b c`` for univariate polynomials; returns the length written."""
    la, lb, lc, ld = _length(a), _length(b), _length(c), _length(d)
    n = max(la + ld, lb + lc) - 1
    for k in range(n):
        out[k] = 0.0
    for i in range(la):
        for j in range(ld):
            out[i + j] += a[i] * d[j]
    for i in range(lb):
        for j in range(lc):
            out[i + j] -= b[i] * c[j]
    return n


@njit(cache=True)
def polynomial_matrix_determinant_4x4_into(m, out, scratch):
    """:func:`polynomial_matrix_determinant_4x4` into ``out`` (length >= 4(n-1)+1).

    ``scratch`` is a 1-D array of length >= ``3 * (2n - 1)``; no allocation.
    Trailing zero coefficients of the entries are skipped, so entries of low
    degree cost less.
    """
    n = m.shape[2]
    w = 2 * n - 1
    top = scratch[:w]
    bottom = scratch[w : 2 * w]
    tmp = scratch[2 * w : 3 * w]
    for k in range(4 * (n - 1) + 1):
        out[k] = 0.0
    for c1 in range(4):
        for c2 in range(c1 + 1, 4):
            r0 = -1
            r1 = -1
            for c in range(4):
                if c != c1 and c != c2:
                    if r0 < 0:
                        r0 = c
                    else:
                        r1 = c
            nt = _minor_into(m[0, c1], m[0, c2], m[1, c1], m[1, c2], top, tmp)
            nb = _minor_into(m[2, r0], m[2, r1], m[3, r0], m[3, r1], bottom, tmp)
            sign = 1.0 if (1 + c1 + c2) % 2 == 0 else -1.0
            for i in range(nt):
                ti = sign * top[i]
                if ti == 0.0:
                    continue
                for j in range(nb):
                    out[i + j] += ti * bottom[j]


@njit(cache=True)
def _acc_product(a, la, b, lb, sign, out):
    """``out[:la+lb-1] += sign * a[:la] * b[:lb]``."""
    for i in range(la):
        ai = sign * a[i]
        for j in range(lb):
            out[i + j] += ai * b[j]


@njit(cache=True)
def remainder_mod_quadratic_into(f, g, scratch):
    """Reduce a quartic ``f`` modulo a quadratic ``g`` with constant leading coefficient: ``f = A x + B``.

    ``f[k]`` (k = 0..4) and ``g[k]`` (k = 0..2) are the coefficients of ``x^k``,
    univariate polynomials in another unknown y (rows of 2-D arrays, ascending
    powers); ``g[2]`` must be a non-zero constant. With ``x^2 = alpha x + beta``
    (mod g), ``alpha = -g1/g2``, ``beta = -g0/g2``. ``A`` and ``B`` land in
    ``scratch[7]`` and ``scratch[8]``; ``scratch`` is ``(12, m)``, m >= 9.
    At a common root x of f and g, ``A(y) x + B(y) = 0``.
    """
    m = scratch.shape[1]
    for r in range(12):
        for k in range(m):
            scratch[r, k] = 0.0
    alpha, beta = scratch[0], scratch[1]
    lead = g[2, 0]
    la = _length(g[1])
    lb = _length(g[0])
    for k in range(la):
        alpha[k] = -g[1, k] / lead
    for k in range(lb):
        beta[k] = -g[0, k] / lead
    # x^3 = (alpha^2 + beta) x + alpha beta ; x^4 = (alpha^3 + 2 alpha beta) x + (alpha^2 beta + beta^2)
    a2, ab = scratch[2], scratch[3]
    _acc_product(alpha, la, alpha, la, 1.0, a2)
    _acc_product(alpha, la, beta, lb, 1.0, ab)
    la2 = 2 * la - 1
    lab = la + lb - 1
    c3x = scratch[4]  # alpha^2 + beta
    for k in range(max(la2, lb)):
        c3x[k] = a2[k] + beta[k]
    c4x, c4 = scratch[5], scratch[6]  # alpha^3 + 2 alpha beta, alpha^2 beta + beta^2
    _acc_product(a2, la2, alpha, la, 1.0, c4x)
    for k in range(lab):
        c4x[k] += 2.0 * ab[k]
    _acc_product(a2, la2, beta, lb, 1.0, c4)
    _acc_product(beta, lb, beta, lb, 1.0, c4)
    big_a, big_b = scratch[7], scratch[8]
    lf0, lf1, lf2, lf3, lf4 = _length(f[0]), _length(f[1]), _length(f[2]), _length(f[3]), _length(f[4])
    n3 = max(la2, lb)
    n4x = max(la2 + la - 1, lab)
    n4 = max(la2 + lb - 1, 2 * lb - 1)
    _acc_product(f[4], lf4, c4x, n4x, 1.0, big_a)
    _acc_product(f[3], lf3, c3x, n3, 1.0, big_a)
    _acc_product(f[2], lf2, alpha, la, 1.0, big_a)
    for k in range(lf1):
        big_a[k] += f[1, k]
    _acc_product(f[4], lf4, c4, n4, 1.0, big_b)
    _acc_product(f[3], lf3, ab, lab, 1.0, big_b)
    _acc_product(f[2], lf2, beta, lb, 1.0, big_b)
    for k in range(lf0):
        big_b[k] += f[0, k]


@njit(cache=True)
def resultant_with_quadratic_into(f, g, out, scratch):
    """Resultant in x of a quartic ``f`` and a quadratic ``g`` whose leading coefficient is constant.

    Arguments as for :func:`remainder_mod_quadratic_into`. With ``f = A x + B``
    (mod g), the resultant divided by ``g2^3`` is ``A^2 g0 - A B g1 + B^2 g2``
    (the product of f over the two roots of g, from their sum ``alpha`` and
    product ``-beta``). This is the polynomial that the 4x4 dialytic
    determinant of the ankle thesis's (4.27) expands to, up to a constant
    factor, at a fraction of the cost. ``out`` receives its coefficients in y.
    """
    remainder_mod_quadratic_into(f, g, scratch)
    big_a, big_b = scratch[7], scratch[8]
    na = _length(big_a)
    nb = _length(big_b)
    sq_a, prod, sq_b = scratch[9], scratch[10], scratch[11]
    _acc_product(big_a, na, big_a, na, 1.0, sq_a)
    _acc_product(big_a, na, big_b, nb, 1.0, prod)
    _acc_product(big_b, nb, big_b, nb, 1.0, sq_b)
    for k in range(out.shape[0]):
        out[k] = 0.0
    _acc_product(sq_a, 2 * na - 1, g[0], _length(g[0]), 1.0, out)
    _acc_product(prod, na + nb - 1, g[1], _length(g[1]), -1.0, out)
    _acc_product(sq_b, 2 * nb - 1, g[2], 1, 1.0, out)


@njit(cache=True)
def polynomial_matrix_determinant_4x4(m):
    """Determinant of a 4x4 matrix of univariate polynomials, ``m[i, j, :]``.

    Laplace expansion along the first two rows: the sum over the six column
    pairs of (2x2 minor of rows 0-1) times (complementary minor of rows 2-3)
    with sign ``(-1)^(1 + c1 + c2)`` (0-based columns). Exact in polynomial
    arithmetic; the result has length ``4 * (m.shape[2] - 1) + 1``.
    """
    n = m.shape[2]
    out = np.zeros(4 * (n - 1) + 1)
    scratch = np.zeros(3 * (2 * n - 1))
    polynomial_matrix_determinant_4x4_into(m, out, scratch)
    return out


@njit(cache=True, inline="always")
def complex_divide(a, b):
    """``a / b`` for complex numbers with one real division.

    Without the scaling of Smith's algorithm that ``a / b`` uses, so only for
    divisors whose squared modulus neither overflows nor underflows (true of
    the O(1) quantities of the scaled eliminants here).
    """
    inv = 1.0 / (b.real * b.real + b.imag * b.imag)
    return complex((a.real * b.real + a.imag * b.imag) * inv, (a.imag * b.real - a.real * b.imag) * inv)


@njit(cache=True)
def _initial_points(a, n, roots):
    """Start points of the Aberth iteration from the upper convex hull of ``(k, log|a_k|)``."""
    logs = np.empty(n + 1)
    for k in range(n + 1):
        logs[k] = np.log(abs(a[k])) if a[k] != 0 else -np.inf
    hull = np.empty(n + 1, dtype=np.int64)
    m = 0
    for k in range(n + 1):
        if logs[k] == -np.inf:
            continue
        while m >= 2:
            i, j = hull[m - 2], hull[m - 1]
            # keep j only if it lies above the segment from i to k
            if (logs[j] - logs[i]) * (k - i) <= (logs[k] - logs[i]) * (j - i):
                m -= 1
            else:
                break
        hull[m] = k
        m += 1
    filled = 0
    for e in range(m - 1):
        i, j = hull[e], hull[e + 1]
        radius = np.exp((logs[i] - logs[j]) / (j - i))
        count = j - i
        for t in range(count):
            angle = 2.0 * np.pi * t / count + 2.0 * np.pi * e / n + 0.4
            roots[filled] = radius * (np.cos(angle) + 1j * np.sin(angle))
            filled += 1
    for t in range(filled, n):  # zero low-order coefficients: roots at the origin
        roots[t] = 1e-3 * (np.cos(t + 0.4) + 1j * np.sin(t + 0.4))


@njit(cache=True)
def poly_roots_aberth(coeffs, roots, max_iterations=200, tolerance=1e-14, warm_start=False):
    """All complex roots of a polynomial by the Aberth-Ehrlich iteration.

    Parameters
    ----------
    coeffs : (n + 1,) float array, ascending powers, ``coeffs[n] != 0``.
    roots : (n,) complex array, filled in place. With ``warm_start`` its
        entries on entry are the start points (distinct; for instance the roots
        of a nearby polynomial, which makes the iteration converge in two or
        three sweeps).

    Returns
    -------
    int
        Number of sweeps used, or ``-1`` if some root did not converge.

    Notes
    -----
    Gauss-Seidel sweeps of ``z_k -= N_k / (1 - N_k sum_{j != k} 1/(z_k - z_j))``
    with ``N_k = p(z_k)/p'(z_k)`` (Aberth 1973; Bini 1996). A root stops moving
    when its step is below ``tolerance`` (relative) or when ``|p(z_k)|`` is
    within the rounding error of evaluating p there, ``4 eps sum |a_m| |z|^m``
    (Bini's stopping rule): past that point no iteration can improve it. The start points
    lie on a circle of radius ``|a_0/a_n|^(1/n)`` at angles offset from the real
    axis so that real and conjugate roots are approached from both sides; one
    circle per edge of the Newton polygon of ``log|a_k|`` (Bini 1996), so that
    roots of very different moduli start near their own modulus.
    Converges cubically to simple roots and linearly to multiple ones.
    """
    n = coeffs.shape[0] - 1
    lead = coeffs[n]
    a = np.empty(n + 1, dtype=np.complex128)
    for k in range(n + 1):
        a[k] = coeffs[k] / lead
    if not warm_start:
        _initial_points(a, n, roots)
    done = np.zeros(n, dtype=np.bool_)
    absa = np.empty(n + 1)
    for k in range(n + 1):
        absa[k] = abs(a[k])
    for sweep in range(max_iterations):
        all_done = True
        for k in range(n):
            if done[k]:
                continue
            z = roots[k]
            az = abs(z.real) + abs(z.imag)  # within sqrt(2) of |z|: enough for a rounding bound
            p = a[n]
            dp = 0.0 + 0.0j
            bound = absa[n]
            for m in range(n - 1, -1, -1):
                dp = dp * z + p
                p = p * z + a[m]
                bound = bound * az + absa[m]
            # |p(z)| at the level of its own rounding error: z is as good as it gets
            if abs(p.real) + abs(p.imag) <= 4.0 * 2.220446049250313e-16 * bound:
                done[k] = True
                continue
            ratio = complex_divide(p, dp) if dp != 0 else p
            sr = 0.0
            si = 0.0
            for j in range(n):
                if j != k:
                    dr = z.real - roots[j].real
                    di = z.imag - roots[j].imag
                    mag = dr * dr + di * di
                    if mag != 0.0:  # 1/diff = conj(diff)/|diff|^2: one real division
                        inv = 1.0 / mag
                        sr += dr * inv
                        si -= di * inv
            step = complex_divide(ratio, 1.0 - ratio * complex(sr, si))
            roots[k] = z - step
            if abs(step.real) + abs(step.imag) <= tolerance * (1.0 + az):
                done[k] = True
            else:
                all_done = False
        if all_done:
            return sweep + 1
    return -1


def poly_roots(coeffs) -> np.ndarray:
    """All complex roots of one polynomial (ascending coefficients), trailing zeros dropped.

    A leading coefficient smaller than ``1e-14`` times the largest lowers the
    degree: those roots are at infinity and are not returned.
    """
    c = np.asarray(coeffs, dtype=float)
    if not np.all(np.isfinite(c)):
        raise ValueError(f"polynomial coefficients must be finite, got {c}")
    scale = np.max(np.abs(c)) if c.size else 0.0
    if scale == 0.0:
        raise ValueError("the zero polynomial has no isolated roots")
    n = c.size - 1
    while n > 0 and abs(c[n]) <= 1e-14 * scale:
        n -= 1
    if n == 0:
        return np.empty(0, dtype=complex)
    roots = np.empty(n, dtype=complex)
    if poly_roots_aberth(c[: n + 1], roots) < 0:
        # Aberth stalls only on pathological inputs; the companion matrix always answers.
        roots = np.polynomial.polynomial.polyroots(c[: n + 1]).astype(complex)
    return roots
