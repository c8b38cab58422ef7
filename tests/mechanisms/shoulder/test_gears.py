"""Bevel planetary gear trains and cone angles, thesis §1.5, §2.4, §4.4 (the gear tables of docs/shoulder.md)."""

import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.shoulder.gears import (
    GearCones,
    GearRatios,
    actuator_angles,
    actuator_matrix,
    cone_angles_from_ratios,
    equal_cone_angle,
    fog_residuals,
    gear_cones,
    gear_train_angles,
    joint_angles_from_actuator_angles,
    ratio_from_cone_angles,
    willis_output_rate,
)
from rehabkit.mechanisms.shoulder.geometry import thesis_static_solutions

SOL1_RATIOS = GearRatios(1.020206, 1.160881, 0.581163, 0.603098)
# Spec V5: cone angles computed from (rho, R_n) for the four static solutions (deg); Sol 3's rho_L is 24.505849
V5 = [
    (21.399591, 20.955551, 17.943528, 9.111092, 15.811272, 26.858149),
    (4.985195, 19.873659, 24.594400, 4.255797, 7.811527, 21.467326),
    (26.691963, 19.232353, 29.972295, 5.944070, 12.112289, 24.505849),
    (22.5, 22.5, 22.5, 22.5, 22.5, 22.5),
]


def test_gear_trains_round_trip_v7():
    r = SOL1_RATIOS
    assert r.r32 == pytest.approx(1.184338, abs=1e-6)
    assert r.r31 == pytest.approx(0.415108, abs=1e-6)
    np.testing.assert_allclose(actuator_angles(0.1, 0.2, 0.3, r), (-0.1, -0.268871, -0.991574), atol=1e-6)
    g = gear_train_angles(0.1, 0.2, 0.3, r)
    expected = {"B0": 0.1, "D10": 0.268871, "F10": 0.991574, "G1": -0.172283, "I1": -0.909589, "J1": 1.055924,
                "K2": -0.497432, "H1": 0.2, "L2": 0.3}  # fmt: skip
    for key, value in expected.items():
        assert g[key] == pytest.approx(value, abs=1e-6), key
    assert g["G1"] == pytest.approx(-0.2 / r.rn2)  # (2.4.92)
    assert g["K2"] == pytest.approx(-0.3 / r.rn6)
    np.testing.assert_allclose(
        joint_angles_from_actuator_angles(*actuator_angles(0.1, 0.2, 0.3, r), r), (0.1, 0.2, 0.3)
    )


def test_every_mesh_obeys_the_willis_relation_1_5_6():
    """Rates of the whole train, checked mesh by mesh against (1.5.6) with cones of the right ratios."""
    r = GearRatios(1.3, 0.8, 0.6, 1.7, rn3=0.9, rn4=1.2)
    phi_d, eta_d, mu_d = 0.7, -0.4, 1.1  # rates are the same linear map as angles (2.4.6), (2.4.25), (2.4.60)
    g = gear_train_angles(phi_d, eta_d, mu_d, r)
    link1, link2 = phi_d, phi_d + eta_d  # absolute rates of the carriers (about their own axes, planar analogue)

    def check(w_in_rel, w_out_rel, ratio):  # rates relative to the carrier
        assert w_out_rel / w_in_rel == pytest.approx(-ratio)

    check(g["D10"] - link1, g["G1"], r.rn1)  # D2 -> G on link 1, (2.4.7)
    check(g["G1"], g["H1"], r.rn2)  # G -> H, (2.4.13)
    check(g["F10"] - link1, g["I1"], r.rn3)  # F2 -> I, (2.4.26)
    check(g["I1"], g["J1"], r.rn4)  # I -> J1, (2.4.32)
    check(g["J2"], g["K2"], r.rn5)  # J2 -> K on link 2, (2.4.35)
    check(g["K2"], g["L2"], r.rn6)  # K -> L, (2.4.42)
    assert g["A"] == pytest.approx(-phi_d)  # A -> B 1:1, (2.4.6)
    assert g["C"] == pytest.approx(-g["D10"])  # C -> D1 1:1, (2.4.22)
    assert g["E"] == pytest.approx(-g["F10"])  # E -> F1 1:1, (2.4.57)
    assert link2 - link1 == pytest.approx(g["H1"])
    # and (1.5.7) with the carrier moving
    rho_in, rho_out = math.radians(20), math.radians(35)
    w = willis_output_rate(2.0, 0.5, rho_in, rho_out)
    assert (w - 0.5) / (2.0 - 0.5) == pytest.approx(-math.sin(rho_in) / math.sin(rho_out))


def test_actuator_matrix_maps_joint_angles_to_gear_angles():
    r = GearRatios(1.3, 0.8, 0.6, 1.7, rn3=0.9, rn4=1.2)
    q = np.array([0.3, -0.8, 1.4])
    np.testing.assert_allclose(actuator_matrix(r) @ q, actuator_angles(*q, r))
    np.testing.assert_allclose(joint_angles_from_actuator_angles(*(actuator_matrix(r) @ q), r), q)


@pytest.mark.parametrize("index", range(4))
def test_ratios_from_the_printed_cone_angles_v4(index):
    sol = thesis_static_solutions()[index]
    cones = np.array(np.degrees(sol.cones))
    if index == 2:
        cones[5] = 24.505851  # the corrected rho_L (deviation S7)
    got = GearCones(*np.radians(cones)).ratios.as_array()
    np.testing.assert_allclose(got, sol.ratios, atol=2e-6)


def test_printed_rho_l_of_solution_3_is_a_typo_deviation_s7():
    sol = thesis_static_solutions()[2]
    printed = sol.cones
    # as printed: the ratio comes out 2.67 instead of 0.505871, and link 2's cones fall 20 deg short of its arc
    assert ratio_from_cone_angles(printed[4], printed[5]) == pytest.approx(2.6709, abs=1e-4)
    assert math.degrees(printed[3] + 2 * printed[4] + printed[5]) == pytest.approx(34.674496, abs=1e-5)
    assert math.degrees(sol.rho[1]) == pytest.approx(54.674496, abs=1e-6)
    # FOG2's unique root has rho_L = 24.505849 deg
    _, _, rho_l = cone_angles_from_ratios(sol.rho[1], *sol.ratios[2:])
    assert math.degrees(rho_l) == pytest.approx(24.505851, abs=2e-5)


@pytest.mark.parametrize("index", range(4))
def test_cone_angles_from_ratios_fog1_fog2_v5(index):
    sol = thesis_static_solutions()[index]
    cones = gear_cones(sol.rho[0], sol.rho[1], GearRatios.from_sequence(sol.ratios))
    np.testing.assert_allclose(np.degrees(cones.as_array()), V5[index], atol=2e-5)
    c = cones.as_array()
    np.testing.assert_allclose(fog_residuals(sol.rho[0], sol.ratios[0], sol.ratios[1], c[:3]), 0.0, atol=1e-12)
    np.testing.assert_allclose(fog_residuals(sol.rho[1], sol.ratios[2], sol.ratios[3], c[3:]), 0.0, atol=1e-12)
    printed = np.degrees(sol.cones)
    if index == 2:
        printed[5] += 20.0
    np.testing.assert_allclose(np.degrees(c), printed, atol=2e-5)


def test_equal_cone_rule_v6():
    assert math.degrees(equal_cone_angle(math.radians(90))) == pytest.approx(22.5)
    a, b, c = cone_angles_from_ratios(math.radians(90), 1.0, 1.0)
    np.testing.assert_allclose(np.degrees([a, b, c]), 22.5, atol=1e-12)
    assert math.degrees(equal_cone_angle(math.radians(120), n_axes=4)) == pytest.approx(20.0)


def test_infeasible_and_invalid_ratios_are_refused_with_the_numbers():
    # with R_n1 = 20 the idler's cone is at most asin(1/20): the three cones fill at most ~96 deg
    with pytest.raises(
        LimitExceededError, match=r"R_n1 = 20, R_n2 = 20 are infeasible .* rho1 = 150 deg.* at most 95\.87"
    ):
        cone_angles_from_ratios(math.radians(150), 20.0, 20.0)
    with pytest.raises(InvalidParameterError, match=r"R_n2 must be finite and positive, got -1"):
        cone_angles_from_ratios(math.radians(60), 1.0, -1.0)
    with pytest.raises(InvalidParameterError, match=r"rn5 must be finite and positive"):
        GearRatios(1.0, 1.0, 0.0, 1.0)
    with pytest.raises(InvalidParameterError, match="link arc rho1"):
        cone_angles_from_ratios(math.radians(190), 1.0, 1.0)
    with pytest.raises(LimitExceededError, match="rho2"):
        gear_cones(math.radians(80), math.radians(170), GearRatios(1.0, 1.0, 30.0, 30.0))
