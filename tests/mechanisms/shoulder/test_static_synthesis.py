"""Static synthesis, as printed (degenerate) and corrected (thesis §4.4-4.5, docs/shoulder.md, S4, S9-S11)."""

import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder import static_synthesis as ss
from rehabkit.mechanisms.shoulder.gears import gear_cones
from rehabkit.mechanisms.shoulder.geometry import A0, PRECISION_POINTS, thesis_static_solutions
from rehabkit.mechanisms.shoulder.statics import LoadCase, holding_torques, torque_sum_bound
from rehabkit.mechanisms.shoulder.synthesis import SynthesisConvergenceError, kinematic_objective


@pytest.fixture(scope="module")
def thesis_result():
    return ss.synthesize_static(seed=0, n_starts=3, formulation="thesis")


@pytest.fixture(scope="module")
def corrected_result():
    return ss.synthesize_static(seed=0, n_starts=3)


def test_compiled_and_numpy_thesis_objectives_agree():
    for sol in thesis_static_solutions():
        for right in (False, True):
            data = ss._thesis_data(np.array(A0), np.array(PRECISION_POINTS), "B", right, None, 0.01)
            x = ss._thesis_x(sol)
            np.testing.assert_allclose(ss._thesis_kernel(data)(x), ss._thesis_vector(x, data), atol=1e-12)


def test_solving_the_thesis_formulation_hangs_the_arm_vertically_deviation_s4(thesis_result):
    assert len(thesis_result) >= 1
    for s in thesis_result:
        assert s.objective < 1e-10
        terms = ss.thesis_static_objective(
            np.concatenate([s.b1, s.d1, s.psi[1:], s.alpha[1:], -s.phi[1:],
                            -s.phi[1:] - s.eta[1:] / (s.ratios.rn1 * s.ratios.rn2), np.zeros(4), s.raw_ratios])
        )  # fmt: skip
        assert terms.total < 1e-10  # the reported values solve the thesis's equations
        # the loaded positions j = 2, 3, 4: R_z(psi) R_y(alpha) e1 = (0, 0, +-1), alpha = -2 deg or 178 deg
        arm = s.arm_directions[1:4]
        np.testing.assert_allclose(np.abs(arm[:, 2]), 1.0, atol=1e-6)
        wrapped = np.degrees(np.mod(s.alpha[1:4] + np.radians(2.0) + np.pi / 2, np.pi) - np.pi / 2)
        np.testing.assert_allclose(wrapped, 0.0, atol=0.1)
        # while the mechanism really is at the precision points, where the real load needs tens of N m
        assert np.max(np.abs(s.holding_torques)) > 30.0
        assert s.spur_reductions.min() > 1000.0


def test_the_thesis_torque_equations_force_an_equal_split_of_the_load(thesis_result):
    """k8 = k10 = k12 at each loaded point: the three gears hold equal shares, a third of the moment about a0."""
    load = LoadCase()
    for s in thesis_result:
        for row, j in zip(s.holding_torques, s.loaded):
            total, bound = torque_sum_bound(A0, PRECISION_POINTS[j - 1], load)
            # to ~1e-5 relative: the thesis's k's use the 6-decimal point e_1j, the arm reaches it to ~1e-6
            np.testing.assert_allclose(row, total / 3.0, rtol=5e-5)


def test_corrected_synthesis_reaches_every_point_and_the_torque_bound(corrected_result):
    assert len(corrected_result) >= 1
    load = LoadCase()
    bound = max(torque_sum_bound(A0, PRECISION_POINTS[j - 1], load)[1] for j in (2, 4, 7))
    assert bound == pytest.approx(37.8798, abs=1e-4)
    for s in corrected_result:
        assert s.loaded == (2, 4, 7)
        assert s.objective < 1e-10
        assert kinematic_objective(s.b1, s.d1, s.phi, s.eta).total < 1e-10  # all seven precision points
        unit = PRECISION_POINTS / np.linalg.norm(PRECISION_POINTS, axis=1, keepdims=True)
        np.testing.assert_allclose(s.arm_directions, unit, atol=1e-6)  # psi, alpha tied to the points
        # holding torques recomputed from the reported mechanism, angles and ratios
        g = s.geometry
        again = np.array([holding_torques(g, (s.phi[j - 1], s.eta[j - 1], s.mu[j - 1]), s.ratios, load)
                          for j in s.loaded])  # fmt: skip
        np.testing.assert_allclose(s.holding_torques, again, atol=1e-9)
        assert np.max(np.abs(s.holding_torques)) == pytest.approx(bound, abs=1e-5)
        np.testing.assert_allclose(s.spur_reductions, np.max(np.abs(again), axis=0) / 0.01)
        # the ratios have gears: the cones fill the link arcs (FOG1 = FOG2 = 0) and none is below 5 deg
        cones = gear_cones(s.arcs[0], s.arcs[1], s.ratios).as_array()
        np.testing.assert_allclose(cones, s.cones.as_array(), atol=1e-9)
        assert cones.min() >= math.radians(5.0) - 1e-12
        assert math.radians(30) - 1e-9 <= s.arcs[0] <= math.radians(150) + 1e-9
        d = s.as_dict()
        assert len(d["holding_torques_N_m"]) == 3 and len(d["ratios"]) == 4


def test_thesis_geometries_need_more_than_the_bound(corrected_result):
    """At the abduction point the thesis's four geometries hold more than the corrected synthesis needs."""
    from rehabkit.mechanisms.shoulder.analysis import holding_torques_at_points
    from rehabkit.mechanisms.shoulder.gears import GearRatios
    from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry

    best = np.max(np.abs(corrected_result[0].holding_torques))
    for number in (1, 2, 3, 4):
        sol = thesis_static_solutions()[number - 1]
        g = ShoulderGeometry.thesis_static(number)
        tau = holding_torques_at_points(g, PRECISION_POINTS[1], GearRatios.from_sequence(sol.ratios))[0]
        if np.all(np.isfinite(tau)):
            assert np.max(np.abs(tau)) > best


def test_the_right_angle_variant_of_solution_4_has_no_exact_solution_deviation_s14():
    """With f7..f9 (90 deg links) the objective stalls at 1.9e-4: the E torque cannot be matched at j = 2, 3."""
    sol4 = thesis_static_solutions()[3]
    assert ss.thesis_static_objective(sol4, right_angle_links=True).f["f9"] == pytest.approx(2.108, abs=1e-3)
    with pytest.raises(SynthesisConvergenceError, match=r"static synthesis \(thesis\)") as info:
        ss.synthesize_static(seed=1, n_starts=2, formulation="thesis", right_angle_links=True)
    assert info.value.best_objective > 1.5e-4  # the lowest found from 30 starts and from the thesis point: 1.905e-4


def test_bad_static_input_and_no_convergence():
    with pytest.raises(InvalidParameterError, match="formulation"):
        ss.synthesize_static(formulation="other")
    with pytest.raises(InvalidParameterError, match="loaded positions"):
        ss.synthesize_static(loaded=(1, 9))
    with pytest.raises(InvalidParameterError, match="motor torque"):
        ss.synthesize_static(motor_torque=0.0)
    with pytest.raises(InvalidParameterError, match="arc limits"):
        ss.synthesize_static(min_cone=math.radians(20.0))
    with pytest.raises(SynthesisConvergenceError, match=r"static synthesis \(corrected\) did not converge") as info:
        ss.synthesize_static(seed=0, n_starts=1, tolerance=1e-40)
    assert info.value.best_objective > 1e-40


def test_the_corrected_synthesis_table_of_the_docs():
    """docs/shoulder.md: synthesize_static(seed=0, n_starts=6) converges from 4 starts, and every solution holds
    37.88 N m (a third of the 113.64 N m moment about a0 at e12) at its most loaded gear, the bound."""
    import numpy as np

    from rehabkit.mechanisms.shoulder.static_synthesis import synthesize_static

    res = synthesize_static(seed=0, n_starts=6)
    assert len(res.solutions) == 4
    for s in res.solutions:
        assert s.objective < 1e-10
        assert np.max(np.abs(s.holding_torques)) == pytest.approx(37.88, abs=0.01)
        np.testing.assert_allclose(s.holding_torques[0], 37.88, atol=0.01)  # at e12 every gear carries a third
        assert np.max(np.abs(s.spur_reductions)) == pytest.approx(3788, rel=1e-3)
