"""Static analysis by virtual work, thesis §4.1-4.3 (the holding-torque tables of docs/shoulder.md)."""

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder.analysis import analyze, analyze_arm_angles, holding_torques_at_points
from rehabkit.mechanisms.shoulder.gears import GearRatios, actuator_matrix
from rehabkit.mechanisms.shoulder.geometry import (
    E1,
    PRECISION_POINTS,
    SCALE,
    ShoulderGeometry,
    thesis_static_solutions,
)
from rehabkit.mechanisms.shoulder.kinematics import arm_direction, solve_inverse_kinematics
from rehabkit.mechanisms.shoulder.static_synthesis import thesis_static_objective
from rehabkit.mechanisms.shoulder.statics import (
    LoadCase,
    generalized_loads,
    holding_torques,
    holding_torques_from_coefficients,
    joint_holding_torques,
    torque_sum_bound,
)
from rehabkit.mechanisms.shoulder.velocity import influence_coefficients

E12 = (-1.535890, -1.605703)
# Spec V9: physical holding torques, 15 kg at 0.8 m, weight down (N m)
V9 = [
    (4, (0.3, -0.5), (-13.4222, 50.3821, -52.0312), 52.7982),
    (4, E12, (120.5770, 109.0725, -116.0099), 117.7200),
    (1, (0.3, -0.5), (-51.6601, 39.3337, -2.7449), 52.7982),
    (1, E12, (57.4091, 62.3506, -6.1201), 117.7200),
]


def _solution(number):
    sol = thesis_static_solutions()[number - 1]
    return ShoulderGeometry.thesis_static(number), GearRatios.from_sequence(sol.ratios)


@pytest.mark.parametrize("number, arm, tau, moment", V9)
def test_holding_torques_by_both_routes_v9(number, arm, tau, moment):
    g, ratios = _solution(number)
    q = solve_inverse_kinematics(g, *arm)
    load = LoadCase()
    direct = holding_torques(g, q, ratios, load)
    k = influence_coefficients(g, *q, psi=arm[0]).k
    by_k = holding_torques_from_coefficients(k, ratios, load.weight, arm[0], arm[1], load.lever * g.e1)
    np.testing.assert_allclose(direct, tau, atol=1e-3)
    np.testing.assert_allclose(by_k, direct, atol=1e-9)
    e = arm_direction(g, *q)
    assert np.linalg.norm(np.cross(load.lever * e, load.weight)) == pytest.approx(moment, abs=1e-3)


def test_holding_torques_equal_the_derivative_of_the_load_potential():
    """Virtual work: tau_q = dV/dq with V = -W . (L e(q)), and tau_gear = M^-T tau_q for any ratios."""
    g = ShoulderGeometry.thesis_static(1)
    ratios = GearRatios(1.3, 0.8, 0.6, 1.7, rn3=0.9, rn4=1.2)
    load = LoadCase(mass=7.0, lever=0.6, direction=np.array([0.6, 0.0, -0.8]))
    q = np.array([0.2, -0.5, 0.9])

    def potential(qq):
        return -load.weight @ (load.lever * arm_direction(g, *qq))

    h = 1e-6
    fd = np.array([(potential(q + h * np.eye(3)[i]) - potential(q - h * np.eye(3)[i])) / (2 * h) for i in range(3)])
    np.testing.assert_allclose(joint_holding_torques(g, q, load), fd, atol=1e-7)
    tau = holding_torques(g, q, ratios, load)
    np.testing.assert_allclose(actuator_matrix(ratios).T @ tau, fd, atol=1e-7)
    # the thesis's k7..k12 route agrees for R_n3 != R_n1 too (4.3.42)-(4.3.47)
    pa = analyze(g, *q, ratios=ratios, load=load)
    by_k = holding_torques_from_coefficients(pa.influence, ratios, load.weight, pa.psi, pa.alpha, load.lever * g.e1)
    np.testing.assert_allclose(by_k, tau, atol=1e-9)


def test_the_three_holding_torques_always_sum_to_the_moment_about_a0():
    rng = np.random.default_rng(3)
    load = LoadCase()
    for number in (1, 2, 3, 4):
        g, _ = _solution(number)
        for _ in range(5):
            q = rng.uniform(-2, 2, 3)
            ratios = GearRatios(*np.exp(rng.uniform(-1, 1, 4)))
            tau = holding_torques(g, q, ratios, load)
            total, bound = torque_sum_bound(g.a0, arm_direction(g, *q), load)
            assert tau.sum() == pytest.approx(total, abs=1e-9)
            assert np.max(np.abs(tau)) >= bound - 1e-12
    # at the abduction point the bound is a third of the gravity moment about a0: 37.88 N m
    assert torque_sum_bound(g.a0, PRECISION_POINTS[1], load)[1] == pytest.approx(37.8798, abs=1e-4)


def test_vertical_load_does_no_work_through_psi():
    q = generalized_loads([0, 0, -147.15], np.array([0.3, 1.2]), np.array([-0.5, 0.4]), 0.8 * E1)
    np.testing.assert_allclose(q[:, 0], 0.0, atol=1e-12)
    # Q_G = W_z l sin(alpha + 2 deg) for e1 = R_y(182 deg) k, from (4.3.15)-(4.3.17)
    np.testing.assert_allclose(q[:, 1], -147.15 * 0.8 * np.sin(np.array([-0.5, 0.4]) + np.radians(2)), atol=2e-4)


# Spec V12: the thesis's static objective at its reported solutions (model B, r_m = s l e1, W = +m g k).
V12 = [
    (1, 1.8255, (1.6e-4, 1.4e-4, 2.6e-4), (-0.2808, 1.3172, 0.0673, 0.0844)),
    (2, 5.0155, (8.7e-5, 2.9e-4, 3.1e-4), (-1.1827, 1.8637, -0.1680, 0.3397)),
    (3, 1.8229, (1.4e-4, 2.5e-4, 3.3e-4), (0.0833, 1.3410, -0.0365, 0.1282)),
    (4, 5.1422, (2.4e-4, 0.0469, 0.0518), (0.9058, -0.7566, -0.0014, -1.9363)),
]
# Spec V13: implied torques (thesis units) at j = 2, 3, 4; rows A, C, E.
V13 = {
    1: [(0.01326, 0.00365, -0.00053), (0.01016, 0.00318, 0.00052), (0.00292, -0.00034, 0.00009)],
    2: [(0.00824, 0.01055, 0.00085), (0.00046, 0.00050, -0.00054), (-0.00019, -0.00023, -0.00016)],
    3: [(0.00405, 0.00716, 0.00016), (0.00119, 0.00186, -0.00011), (-0.00075, -0.00057, -0.00004)],
    4: [(0.00557, 0.00050, -0.00151), (-0.00127, 0.00001, 0.22601), (0.00248, 0.00001, -0.21717)],
}


@pytest.mark.parametrize("number, f1, f456, design", V12)
def test_thesis_static_objective_at_its_reported_solutions_v12_v13(number, f1, f456, design):
    sol = thesis_static_solutions()[number - 1]
    terms = thesis_static_objective(sol, right_angle_links=number == 4)
    assert terms.f["f1"] == pytest.approx(f1, abs=2e-3)
    assert terms.f["f2"] < 1e-10 and terms.f["f3"] < 1e-10
    for got, want in zip((terms.f["f4"], terms.f["f5"], terms.f["f6"]), f456):
        assert want / 3 < got < 3 * want  # order of magnitude: they hinge on the 6th decimal of alpha
    np.testing.assert_allclose(terms.design, design, atol=1e-4)
    np.testing.assert_allclose(terms.torques.T, V13[number], atol=1e-5)
    # under model A the design equations fail as well (docs/shoulder.md)
    f1_a = {1: 1.20, 2: 5.02, 3: 1.22, 4: 5.65}[number]
    assert thesis_static_objective(sol, model="A").f["f1"] == pytest.approx(f1_a, abs=0.01)


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_every_reported_static_solution_hangs_the_arm_straight_down_v10(number):
    sol = thesis_static_solutions()[number - 1]
    terms = thesis_static_objective(sol)
    np.testing.assert_allclose(terms.arm, np.tile([0, 0, -1.0], (3, 1)), atol=2e-5)
    np.testing.assert_allclose(sol.alpha[:3], -np.radians(2.0), atol=1.5e-5)


def test_thesis_units_scale_the_torques_by_s_deviation_s5():
    g, ratios = _solution(4)
    q = solve_inverse_kinematics(g, *E12)
    si = holding_torques(g, q, ratios, LoadCase())
    thesis = holding_torques(g, q, ratios, LoadCase.thesis())
    np.testing.assert_allclose(thesis, -SCALE * si, rtol=1e-12)  # lever s l and the weight's sign flipped


def test_holding_torques_of_the_thesis_geometries_at_the_horizontal_points():
    load = LoadCase()
    for number in (1, 2, 3, 4):
        g, ratios = _solution(number)
        tau = holding_torques_at_points(g, PRECISION_POINTS[[1, 3, 6]], ratios, load)
        for row, j in zip(tau, (2, 4, 7)):
            if np.all(np.isfinite(row)):
                total, _ = torque_sum_bound(g.a0, PRECISION_POINTS[j - 1], load)
                assert row.sum() == pytest.approx(total, abs=1e-6)
    g, ratios = _solution(4)
    np.testing.assert_allclose(holding_torques_at_points(g, PRECISION_POINTS[1], ratios, load)[0],
                               V9[1][2], atol=1e-3)  # fmt: skip


def test_analysis_bundles_everything_and_loads_are_validated():
    g, ratios = _solution(4)
    a = analyze_arm_angles(g, 0.3, -0.5, ratios=ratios)
    np.testing.assert_allclose(a.angles, (0.162831, 0.284953, 0.485785), atol=1e-5)
    np.testing.assert_allclose(a.holding_torques, V9[0][2], atol=1e-3)
    assert a.torque_bound == pytest.approx(abs(a.holding_torques.sum()) / 3)
    d = a.as_dict()
    assert d["psi_deg"] == pytest.approx(np.degrees(0.3))
    assert len(d["holding_torques_N_m"]) == 3
    with pytest.raises(InvalidParameterError, match="load mass"):
        LoadCase(mass=-1.0)
    with pytest.raises(InvalidParameterError, match="direction"):
        LoadCase(direction=np.array([0.0, 0.0, -2.0]))
