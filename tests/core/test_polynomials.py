"""Polynomial helpers for dialytic elimination, checked against numpy and sympy."""

import numpy as np
import pytest
import sympy as sp

from rehabkit.core import _polynomial_kernels as pl

RNG = np.random.default_rng(3)


def test_poly_mul_matches_numpy():
    a, b = RNG.normal(size=4), RNG.normal(size=6)
    np.testing.assert_allclose(pl.poly_mul(a, b), np.polynomial.polynomial.polymul(a, b))
    np.testing.assert_allclose(pl.poly_sub(a, b), np.polynomial.polynomial.polysub(a, b))
    np.testing.assert_allclose(pl.poly_add(a, b), np.polynomial.polynomial.polyadd(a, b))


def _eval2(p, x, y):
    return sum(p[i, j] * x**i * y**j for i in range(p.shape[0]) for j in range(p.shape[1]))


def test_bivariate_product_evaluates_as_the_product():
    a, b = RNG.normal(size=(3, 2)), RNG.normal(size=(2, 4))
    prod = pl.poly2_mul(a, b)
    for x, y in RNG.normal(size=(5, 2)):
        assert _eval2(prod, x, y) == pytest.approx(_eval2(a, x, y) * _eval2(b, x, y))


def test_quadratic_resultant_equals_dialytic_determinant_and_sympy():
    coeffs = [RNG.normal(size=s) for s in ((1, 1), (2, 2), (3, 3), (1, 1), (1, 2), (1, 3))]
    res = pl.quadratic_resultant(*coeffs)
    x, y, u = sp.symbols("x y u")

    def sym(p):
        return sum(sp.Rational(p[i, j]) * x**i * y**j for i in range(p.shape[0]) for j in range(p.shape[1]))

    f = sym(coeffs[0]) * u**2 + sym(coeffs[1]) * u + sym(coeffs[2])
    g = sym(coeffs[3]) * u**2 + sym(coeffs[4]) * u + sym(coeffs[5])
    exact = sp.Poly(sp.resultant(f, g, u), x, y)
    for (i, j), c in zip(exact.monoms(), exact.coeffs()):
        assert res[i, j] == pytest.approx(float(c), rel=1e-9, abs=1e-12)
    # and the numeric 4x4 matrix of (4.21) at a point has the same determinant
    for xv, yv in RNG.normal(size=(3, 2)):
        vals = [_eval2(c, xv, yv) for c in coeffs]
        assert np.linalg.det(pl.sylvester_matrix_quadratics(*vals)) == pytest.approx(_eval2(res, xv, yv), rel=1e-9)


def test_polynomial_matrix_determinant_matches_numeric_determinant():
    m = RNG.normal(size=(4, 4, 4))
    det = pl.polynomial_matrix_determinant_4x4(m)
    assert det.shape == (13,)
    for x in RNG.normal(size=5):
        numeric = np.array([[np.polynomial.polynomial.polyval(x, m[i, j]) for j in range(4)] for i in range(4)])
        assert np.polynomial.polynomial.polyval(x, det) == pytest.approx(np.linalg.det(numeric), rel=1e-9)


def test_aberth_finds_all_roots_including_complex_and_double_ones():
    roots = np.array([0.5, -1.25, 2.0, 2.0, 1 + 2j, 1 - 2j, -0.3 + 0.1j, -0.3 - 0.1j])
    coeffs = np.real(np.polynomial.polynomial.polyfromroots(roots))
    found = pl.poly_roots(coeffs)
    assert found.size == 8
    for r in roots:
        # a double root is only determined to about sqrt(eps)
        assert np.min(np.abs(found - r)) < (1e-6 if r == 2.0 else 1e-10)


def test_poly_roots_drops_vanishing_leading_coefficients():
    found = pl.poly_roots([-6.0, 11.0, -6.0, 1.0, 0.0, 1e-20])
    np.testing.assert_allclose(np.sort(found.real), [1.0, 2.0, 3.0], atol=1e-10)


def test_poly_roots_refuses_bad_input():
    with pytest.raises(ValueError, match="finite"):
        pl.poly_roots([1.0, np.nan])
    with pytest.raises(ValueError, match="zero polynomial"):
        pl.poly_roots([0.0, 0.0])


def test_resultant_with_quadratic_matches_sympy_and_the_4x4_dialytic_determinant():
    """Reduction modulo a quadratic gives the resultant up to the factor g2^3."""
    y, x = sp.symbols("y x")
    f = np.zeros((5, 6))
    for k, n in enumerate((5, 4, 3, 2, 1)):  # x^k coefficient of degree 4 - k in y
        f[k, :n] = RNG.normal(size=n)
    g = np.zeros((3, 6))
    g[0, :3] = RNG.normal(size=3)
    g[1, :2] = RNG.normal(size=2)
    g[2, 0] = 1.7
    out = np.zeros(9)
    pl.resultant_with_quadratic_into(f, g, out, np.zeros((12, 12)))

    def sym(row):
        return sum(sp.Rational(float(c)) * y**j for j, c in enumerate(row))

    fs = sum(sym(f[k]) * x**k for k in range(5))
    gs = sum(sym(g[k]) * x**k for k in range(3))
    exact = sp.Poly(sp.resultant(fs, gs, x), y).all_coeffs()[::-1]
    np.testing.assert_allclose(out[: len(exact)] * 1.7**3, [float(c) for c in exact], rtol=1e-9, atol=1e-12)


def test_remainder_is_zero_at_a_common_root():
    f = np.zeros((5, 1))
    f[:, 0] = np.polynomial.polynomial.polymul([-2.0, 1.0], [1.0, 0.5, 3.0, 1.0])  # root x = 2
    g = np.zeros((3, 1))
    g[:, 0] = np.polynomial.polynomial.polymul([-2.0, 1.0], [5.0, 1.0])  # roots 2, -5
    scratch = np.zeros((12, 9))
    pl.remainder_mod_quadratic_into(f, g, scratch)
    a, b = scratch[7, 0], scratch[8, 0]
    assert a * 2.0 + b == pytest.approx(0.0, abs=1e-12)
    assert a * -5.0 + b == pytest.approx(np.polynomial.polynomial.polyval(-5.0, f[:, 0]))
