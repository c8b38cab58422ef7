"""Kinematic synthesis by displacement matrices, thesis §3.3 (docs/shoulder.md, S1-S3)."""

import math

import numpy as np
import pytest

from rehabkit.errors import ConvergenceError, InvalidParameterError
from rehabkit.mechanisms.shoulder.geometry import A0, PRECISION_POINTS, link_arcs, thesis_kinematic_solutions
from rehabkit.mechanisms.shoulder.kinematics import arm_direction
from rehabkit.mechanisms.shoulder.synthesis import (
    DISTINCT_TOLERANCE,
    SynthesisConvergenceError,
    kinematic_jacobian,
    kinematic_objective,
    kinematic_residuals,
    refine_kinematic_solution,
    synthesize_kinematic,
)

# Spec V11(a): FO at the thesis's reported solutions (model B; model A).
V11_FO = {0: (0.6820, 1.578), 1: (2.646, 24.24), 2: (0.2148, 3.619)}
# Spec V11(b): solutions re-solved from the thesis's (model B), FO < 1e-12, with their arcs (deg).
K_SETS = [
    ((0.417964069, 0.809466038, -0.412396293), (-0.750082641, -0.063843051, -0.658255305),
     (-0.050537232, 0.791211776, 0.708335463, 0.49695411, 0.401295315, 0.737413651),
     (-1.87738401, -0.746454672, -0.136882429, -0.966230418, -1.010354189, 0.972382315),
     (72.72331, 95.3779, 46.84051)),
    ((-0.19072399, 0.768522941, -0.610734633), (0.876682392, 0.438175343, 0.198570716),
     (0.578381649, -0.521960586, 0.459462574, 0.503590396, -0.444987365, 0.3691978),
     (-0.85919065, 0.94566565, 1.81380518, -0.612077612, -1.371583245, -1.075038732),
     (110.01676, 87.23329, 103.24086)),
    ((0.835880619, 0.044710369, -0.547087277), (0.06213219, 0.957634591, -0.281203734),
     (-0.839225333, 0.587991043, -0.710944218, -0.175696915, 0.33574853, -0.544207092),
     (-0.932907982, 0.597094919, -0.99032593, 0.710457235, -0.31290013, -0.997114331),
     (48.2561, 75.60566, 73.80758)),
]  # fmt: skip


@pytest.fixture(scope="module")
def result():
    return synthesize_kinematic(seed=7, n_starts=48)


@pytest.mark.parametrize("index", range(3))
def test_objective_at_the_thesis_solutions_is_far_from_zero_v11a_deviation_s2(index):
    sol = thesis_kinematic_solutions()[index]
    fo_b, fo_a = V11_FO[index]
    terms = kinematic_objective(sol.b1, sol.d1, sol.phi, sol.eta)
    assert terms.total == pytest.approx(fo_b, abs=1e-3)
    assert terms.f2 < 1e-10 and terms.f3 < 1e-9  # under model B only the design equations fail
    assert kinematic_objective(sol.b1, sol.d1, sol.phi, sol.eta, model="A").total == pytest.approx(fo_a, rel=1e-3)
    # the compiled residual vector gives the same FO
    x = np.concatenate([sol.b1, sol.d1, sol.phi, sol.eta])
    r = kinematic_residuals(x)
    assert r @ r == pytest.approx(terms.total, rel=1e-12)


@pytest.mark.parametrize("b1, d1, phi, eta, arcs", K_SETS)
def test_known_good_sets_satisfy_the_design_equations_v11b(b1, d1, phi, eta, arcs):
    assert kinematic_objective(b1, d1, phi, eta).total < 1e-12
    np.testing.assert_allclose(np.degrees(link_arcs(A0, b1, d1)), arcs, atol=1e-4)


@pytest.mark.parametrize("model", ["B", "A"])
def test_analytic_jacobian_matches_finite_differences(model):
    rng = np.random.default_rng(11)
    for _ in range(3):
        x = np.concatenate([rng.normal(size=6), rng.uniform(-3, 3, 12)])
        jac = kinematic_jacobian(x, model=model)
        h = 1e-6
        fd = np.column_stack(
            [(kinematic_residuals(x + h * e, model=model) - kinematic_residuals(x - h * e, model=model)) / (2 * h)
             for e in np.eye(18)]
        )  # fmt: skip
        np.testing.assert_allclose(jac, fd, atol=1e-7)


def test_every_reported_solution_solves_the_design_equations(result):
    assert len(result) >= 40
    assert result.n_converged == result.n_starts  # every start converged in this run
    for s in result:
        terms = kinematic_objective(s.b1, s.d1, s.phi, s.eta)  # independent (numpy) evaluation
        assert terms.total < 1e-10
        assert s.objective == pytest.approx(terms.total, abs=1e-20)
        np.testing.assert_allclose(np.linalg.norm(s.b1), 1.0, atol=1e-14)
        assert s.b1 @ A0 >= 0.0  # normalised: b1 on a0's side, rho1 <= 90 deg
        assert s.phi[0] == s.eta[0] == s.mu[0] == 0.0
        assert np.all(np.abs(s.phi) <= math.pi) and np.all(np.abs(s.eta) <= math.pi)
        # with mu the arm reaches every precision point
        e = np.array([arm_direction(s.geometry, *q) for q in zip(s.phi, s.eta, s.mu)])
        unit = PRECISION_POINTS / np.linalg.norm(PRECISION_POINTS, axis=1, keepdims=True)
        np.testing.assert_allclose(e, unit, atol=5e-6)  # the printed points are unit to ~2e-7
        np.testing.assert_allclose(s.arcs, link_arcs(A0, s.b1, s.d1))
        d = s.as_dict()
        assert set(d) >= {"objective", "b1", "d1", "phi_deg", "eta_deg", "arcs_deg"}
        assert len(d["phi_deg"]) == 7


def test_solutions_are_distinct_mechanisms(result):
    keys = np.array([np.concatenate([s.b1, s.d1 * np.sign(s.b1 @ s.d1)]) for s in result])
    diff = np.max(np.abs(keys[:, None, :] - keys[None, :, :]), axis=-1)
    np.fill_diagonal(diff, np.inf)
    assert diff.min() > DISTINCT_TOLERANCE


def test_the_design_equations_are_under_determined_deviation_s3(result):
    """20 equations in 18 unknowns, but under model B only 8 are independent: a 10-dimensional family."""
    for s in result[:5]:
        x = np.concatenate([s.b1, s.d1, s.phi[1:], s.eta[1:]])
        sv = np.linalg.svd(kinematic_jacobian(x), compute_uv=False)
        assert np.sum(sv > 1e-8 * sv[0]) == 8
    # every |b_1j| equals |b1| and every |d_1j| equals |d1| whatever the angles
    r = kinematic_residuals(np.concatenate([[1.1, 0.2, 0.0, 0.1, 0.9, 0.3], np.linspace(-2, 2, 12)]))
    np.testing.assert_allclose(r[6:13], r[6], rtol=1e-12)
    np.testing.assert_allclose(r[13:20], r[13], rtol=1e-12)


def test_same_seed_same_solutions_and_early_stop(result):
    again = synthesize_kinematic(seed=7, n_starts=48)
    assert len(again) == len(result)
    for a, b in zip(result, again):
        np.testing.assert_array_equal(a.b1, b.b1)
        np.testing.assert_array_equal(a.phi, b.phi)
    first = synthesize_kinematic(seed=7, n_solutions=3)
    assert len(first) == 3
    np.testing.assert_array_equal(first[0].d1, result[0].d1)
    other = synthesize_kinematic(seed=8, n_solutions=1)
    assert np.max(np.abs(other[0].b1 - result[0].b1)) > 1e-3


def test_duplicates_are_recognised_across_the_axis_sign_ambiguities():
    # the same start twice, and once with (b1, eta) -> (-b1, -eta): one mechanism
    sol = thesis_kinematic_solutions()[2]
    a = refine_kinematic_solution(sol.b1, sol.d1, sol.phi, sol.eta)
    b = refine_kinematic_solution(-sol.b1, sol.d1, sol.phi, -sol.eta)
    np.testing.assert_allclose(a.b1, b.b1, atol=1e-9)
    np.testing.assert_allclose(a.eta, b.eta, atol=1e-9)
    # flipping b1 with eta is an exact symmetry of the objective
    assert kinematic_objective(-a.b1, a.d1, a.phi, -a.eta).total == pytest.approx(a.objective, abs=1e-25)


def test_arc_limits_select_the_thesis_preferred_links():
    lo, hi = math.radians(45), math.radians(90)
    res = synthesize_kinematic(seed=3, n_starts=200, arc_limits=(lo, hi))
    assert len(res) >= 1
    assert res.n_rejected > 0
    for s in res:
        assert np.all((s.arcs >= lo) & (s.arcs <= hi))


def test_thesis_solutions_refine_to_nearby_exact_solutions():
    for sol in thesis_kinematic_solutions():
        s = refine_kinematic_solution(sol.b1, sol.d1, sol.phi, sol.eta)
        assert s.objective < 1e-10
        assert kinematic_objective(s.b1, s.d1, s.phi, s.eta).total < 1e-10


def test_model_a_forces_link_2_into_a_special_family_deviation_s1():
    """Under the literal (3.3.11) |d_1j| = 1 needs (b_1j - b1) . (d1 - b1) = 0 for every j."""
    res = synthesize_kinematic(seed=1, n_starts=16, model="A")
    assert len(res) > 0
    for s in res:
        assert s.objective < 1e-10
        pos = s.positions()  # (rigid, model-B positions of b)
        np.testing.assert_allclose((pos.b - s.b1) @ (s.d1 - s.b1), 0.0, atol=1e-6)
    # the thesis's static solution 2 is of that family: d1 - b1 is parallel to a0 (to its 6 decimals)
    from rehabkit.mechanisms.shoulder.geometry import thesis_static_solutions

    st2 = thesis_static_solutions()[1]
    w = st2.d1 - st2.b1
    assert np.linalg.norm(np.cross(w / np.linalg.norm(w), A0)) < 5e-6


def test_bad_input_is_refused_with_the_quantity_value_and_limit():
    with pytest.raises(InvalidParameterError, match=r"axis a0 must be a unit vector.*\|a0\| = 2.*limit"):
        synthesize_kinematic(a0=[2.0, 0.0, 0.0])
    pts = PRECISION_POINTS.copy()
    pts[4] = [0.5, 0.0, 0.0]
    with pytest.raises(InvalidParameterError, match=r"precision point e_15 .* \|e_15\| = 0\.5"):
        synthesize_kinematic(precision_points=pts)
    with pytest.raises(InvalidParameterError, match="model"):
        synthesize_kinematic(model="C")
    with pytest.raises(InvalidParameterError, match="n_starts"):
        synthesize_kinematic(n_starts=0)
    with pytest.raises(InvalidParameterError, match="arc limits"):
        synthesize_kinematic(arc_limits=(1.0, 0.5))


def test_no_convergence_is_an_error_with_the_best_objective():
    with pytest.raises(
        SynthesisConvergenceError, match=r"did not converge: best objective FO = .* \(limit FO < 1e-10\)"
    ) as info:
        synthesize_kinematic(seed=0, n_starts=3, max_iterations=1)
    assert isinstance(info.value, ConvergenceError)
    assert info.value.best_objective > 1e-10
    assert info.value.n_starts == 3


def test_direct_and_tree_duplicate_searches_decide_alike(monkeypatch):
    """Small batches compare every pair with numpy, large ones use k-d trees: the same mechanisms are new."""
    from rehabkit.mechanisms.shoulder import synthesis

    rng = np.random.default_rng(9)
    keys = rng.uniform(-1, 1, (40, 6))
    near = keys[rng.integers(0, 40, 10)] + rng.uniform(-0.5, 0.5, (10, 6)) * DISTINCT_TOLERANCE
    far = rng.uniform(-1, 1, (10, 6))
    twins = far[:3] + 0.3 * DISTINCT_TOLERANCE  # duplicates within the batch
    batch = np.vstack([near, far, twins])[rng.permutation(23)]
    direct = synthesis._fresh(keys, batch, DISTINCT_TOLERANCE)
    monkeypatch.setattr(synthesis, "_DIRECT_PAIRS", 0)
    tree = synthesis._fresh(keys, batch, DISTINCT_TOLERANCE)
    np.testing.assert_array_equal(direct, tree)
    assert direct.sum() == 10  # the far ones; their twins and the near ones are duplicates
