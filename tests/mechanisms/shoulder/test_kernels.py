"""Every compiled kernel of the shoulder against its readable NumPy twin (and the analytic Jacobian against finite
differences of the twin)."""

import math

import numpy as np
import pytest

from rehabkit.core.rotations import axis_angle_matrix
from rehabkit.mechanisms.shoulder import _static_synthesis_kernels as sk
from rehabkit.mechanisms.shoulder import _synthesis_kernels as kk
from rehabkit.mechanisms.shoulder import static_synthesis as ss
from rehabkit.mechanisms.shoulder.geometry import A0, PRECISION_POINTS, link_arcs, thesis_static_solutions
from rehabkit.mechanisms.shoulder.statics import LoadCase
from rehabkit.mechanisms.shoulder.synthesis import _F_STOP, kinematic_objective

A0C = np.array(A0, dtype=float)
PTS = np.array(PRECISION_POINTS, dtype=float)
N = PTS.shape[0]


def _random_x(rng, n=N):
    return np.concatenate([rng.normal(size=6), rng.uniform(-math.pi, math.pi, 2 * (n - 1))])


def _twin_residuals(x, model):
    b1, d1, phi, eta = x[0:3], x[3:6], x[6 : 6 + N - 1], x[6 + N - 1 :]
    return kinematic_objective(b1, d1, phi, eta, A0C, PTS, model).residuals


def _kernel(x, model, want_jac=True):
    r, jac = np.empty(3 * N - 1), np.empty((3 * N - 1, 2 * N + 4))
    f = kk.residual_jacobian(np.ascontiguousarray(x), A0C, PTS, {"B": 0, "A": 1}[model], r, jac, want_jac)
    return f, r, jac


def _numerical_jacobian(fun, x, h=1e-6):
    return np.column_stack([(fun(x + h * e) - fun(x - h * e)) / (2 * h) for e in np.eye(x.size)])


def test_rotation_and_its_axis_derivative_are_the_phi_matrix():
    rng = np.random.default_rng(1)
    for _ in range(20):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        t = rng.uniform(-4, 4)
        v, w, g = rng.normal(size=(3, 3))
        c, s = math.cos(t), math.sin(t)
        np.testing.assert_allclose(kk._rotate(*u, c, s, *v), axis_angle_matrix(t, u) @ v, atol=1e-14)
        jac = _numerical_jacobian(lambda uu: axis_angle_matrix(t, uu, normalize=False) @ w, u)
        np.testing.assert_allclose(kk._daxis(tuple(u), c, s, tuple(w), tuple(g)), g @ jac, atol=1e-8)


@pytest.mark.parametrize("model", ["B", "A"])
def test_residuals_equal_the_numpy_objective_and_the_jacobian_its_finite_differences(model):
    rng = np.random.default_rng(2)
    for _ in range(10):
        x = _random_x(rng)
        f, r, jac = _kernel(x, model)
        twin = _twin_residuals(x, model)
        np.testing.assert_allclose(r, twin, rtol=1e-12, atol=1e-13)
        assert f == pytest.approx(twin @ twin, rel=1e-12)
        np.testing.assert_allclose(jac, _numerical_jacobian(lambda y: _twin_residuals(y, model), x), atol=2e-7)
    # without the Jacobian: the same residuals
    _, r2, _ = _kernel(x, model, want_jac=False)
    np.testing.assert_array_equal(r2, r)


def test_normal_equations_and_the_damped_solve():
    rng = np.random.default_rng(3)
    jac, r = rng.normal(size=(20, 18)), rng.normal(size=20)
    a, g = np.empty((18, 18)), np.empty(18)
    kk._normal_equations(jac, r, a, g)
    np.testing.assert_allclose(a, jac.T @ jac, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(g, jac.T @ r, rtol=1e-13, atol=1e-12)
    chol, h = np.empty((18, 18)), np.empty(18)
    assert kk._damped_solve(a, g, 0.3, chol, h)
    np.testing.assert_allclose(h, np.linalg.solve(a + 0.3 * np.eye(18), -g), rtol=1e-10, atol=1e-12)
    assert not kk._damped_solve(-np.eye(18), g, 0.0, chol, h)  # not positive definite


def test_one_levenberg_marquardt_step_is_the_damped_gauss_newton_step_of_the_twin():
    rng = np.random.default_rng(4)
    p, m = 2 * N + 4, 3 * N - 1
    work = [np.empty(m), np.empty((m, p)), np.empty(m), np.empty((m, p)), np.empty((p, p)), np.empty(p),
            np.empty((p, p)), np.empty(p), np.empty(p)]  # fmt: skip
    taken = 0
    for _ in range(10):
        x0 = _random_x(rng)
        r = _twin_residuals(x0, "B")
        jac = _numerical_jacobian(lambda y: _twin_residuals(y, "B"), x0)
        a = jac.T @ jac
        mu = 1e-3 * np.max(np.diag(a))  # the solver's first damping
        candidate = x0 + np.linalg.solve(a + mu * np.eye(p), -jac.T @ r)
        better = _twin_residuals(candidate, "B") @ _twin_residuals(candidate, "B") < r @ r
        x = x0.copy()
        f, it, status = kk.lm_solve(x, A0C, PTS, 0, 1, _F_STOP, tuple(work))
        assert it == 1
        if better:
            taken += 1
            np.testing.assert_allclose(x, candidate, rtol=1e-6, atol=1e-7)
            assert f == pytest.approx(_twin_residuals(candidate, "B") @ _twin_residuals(candidate, "B"), rel=1e-6)
        else:
            np.testing.assert_array_equal(x, x0)
    assert taken >= 5


def test_arc_and_cone_set_are_their_numpy_twins():
    rng = np.random.default_rng(5)
    for _ in range(20):
        u, v = rng.normal(size=(2, 3))
        assert sk._arc(*u, *v) == pytest.approx(float(link_arcs(u, v, v, v)[0]), abs=1e-12)
        rho, u1, u2 = rng.uniform(0.6, 2.5), *rng.normal(size=2)
        np.testing.assert_allclose(sk._cone_set(rho, u1, u2, 0.05), ss._cones_from_parameters(rho, u1, u2, 0.05),
                                   rtol=1e-14)  # fmt: skip


@pytest.mark.parametrize("model", ["B", "A"])
@pytest.mark.parametrize("right", [False, True])
def test_thesis_residuals_equal_the_numpy_formulation(model, right):
    data = ss._thesis_data(A0C, PTS, model, right, None, 0.01)
    fun = ss._thesis_kernel(data)
    rng = np.random.default_rng(6)
    xs = [ss._thesis_x(sol) for sol in thesis_static_solutions()]
    for _ in range(10):
        x = np.concatenate([rng.normal(size=6), rng.uniform(-math.pi, math.pi, 20), rng.uniform(0.3, 2.0, 4)])
        xs.append(x)
    for x in xs:
        np.testing.assert_allclose(fun(x), ss._thesis_vector(x, data), rtol=1e-10, atol=1e-10)
    # and the sum of squares is the objective the thesis writes (4.4.58)
    terms = ss.thesis_static_objective(xs[-1], model=model, right_angle_links=right)
    assert fun(xs[-1]) @ fun(xs[-1]) == pytest.approx(terms.total, rel=1e-10)


def test_corrected_model_equals_the_numpy_model():
    load = LoadCase()
    data = ss._CorrectedData(a0=A0C, pts=PTS, loaded=(2, 4, 7), weight=load.weight, lever=load.lever,
                             min_cone=math.radians(5.0), arc_limits=(0.5, 2.6))  # fmt: skip
    memo = ss._Memo(data)
    rng = np.random.default_rng(7)
    for _ in range(10):
        x = np.concatenate([_random_x(rng), rng.normal(0.0, 0.5, 4)])
        eq, tau, arcs = memo(x)
        eq_np, tau_np, arcs_np, ratios_np, cones_np = ss._corrected_model(x, data)
        np.testing.assert_allclose(eq, eq_np, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(tau, tau_np, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(arcs, arcs_np, atol=1e-10)
        np.testing.assert_allclose(memo.gears[:4], ratios_np, rtol=1e-10)
        np.testing.assert_allclose(memo.gears[4:], cones_np, atol=1e-10)
