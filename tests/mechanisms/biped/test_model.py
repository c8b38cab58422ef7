"""Biped parameters: Table 4.2 / P-A, lumped parameters, validation, TOML, joint limits."""

import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.biped.model import (
    BUILTIN_MODELS,
    JOINT_NAMES,
    BipedModel,
    JointLimits,
    Leg,
    Segment,
    check_joint_angles,
    load_biped,
)

PA = load_biped("p-a")


def test_p_a_is_table_4_2_with_the_spec_lengths():
    # Table 4.2 (g, cm, g cm^2) converted to SI; lengths of spec §1.6.
    t, s, f = PA.right.segments
    assert (t.mass, s.mass, f.mass) == pytest.approx((1.59103, 0.88747, 0.50461), rel=1e-12)
    assert (t.com, s.com, f.com) == pytest.approx((0.1284, 0.1140, 0.0361), rel=1e-12)
    assert (t.inertia, s.inertia, f.inertia) == pytest.approx((0.01918221, 0.007033891, 0.001618932), rel=1e-12)
    assert (t.length, s.length, f.length) == pytest.approx((0.2568, 0.2280, 0.08), rel=1e-12)
    assert PA.hip_half_width == 0.10 and PA.gravity == 9.81
    assert PA.pelvis_mass == pytest.approx(0.67478)
    assert PA.right.mass == pytest.approx(2.98311, abs=5e-6)  # spec §1.6 "leg mass"
    for a, b in zip(PA.right.segments, PA.left.segments):
        assert (a.length, a.mass, a.com, a.inertia) == (b.length, b.mass, b.com, b.inertia)
    assert load_biped("P-A") is BUILTIN_MODELS["p-a"] and load_biped(PA) is PA


# Table 4.2 as printed: mass (g), CoM y, z (cm), "I_x", "I_y", "I_z" (g cm^2) of the right thigh, shank, foot
TABLE_4_2 = [
    (1591.03, -12.840, -0.3300, 13746.49, 191822.10, 196618.02),
    (887.47, -11.400, -0.0400, 5663.12, 70338.91, 71252.64),
    (504.61, -3.610, -1.970, 5437.97, 16189.32, 18030.39),
]


def test_table_4_2_inertias_are_principal_moments_at_the_centre_of_mass_deviation_b11():
    for seg, (mass, y, z, ix, iy, iz) in zip(PA.right.segments, TABLE_4_2):
        # About the part origin, I_x >= m (y^2 + z^2) (parallel axes): the printed I_x is below, so the three
        # numbers are moments at the CoM, printed in ascending order (SolidWorks' principal moments Px <= Py <= Pz).
        assert ix < mass * (y**2 + z**2)
        assert ix < iy < iz
        # the model takes the middle one as the moment about the lateral (sagittal-plane) axis
        assert seg.inertia == pytest.approx(iy * 1e-7, rel=1e-12)
        assert seg.com == pytest.approx(abs(y) * 1e-2, rel=1e-12)


def test_lumped_parameters_are_those_of_spec_1_6():
    # theta = [pa+pb+pc, pd, pe, pf, pb+pc, pc, G1, G2, G3] (order of the derivation, see _generated.py)
    th = PA.lumped_parameters[0]
    pa, pb, pc = th[0] - th[4], th[4] - th[5], th[5]
    assert pa == pytest.approx(0.137215, abs=5e-7)
    assert pb == pytest.approx(0.0447991, abs=5e-8)
    # The spec rounds I3 to 0.0016189 (Table 4.2: 0.00161893), hence 3.4e-8 below ours.
    assert pc == pytest.approx(0.00227651, abs=5e-8)
    assert th[1:4] == pytest.approx([0.055526, 0.00467798, 0.00415334], abs=5e-7)
    assert th[6:9] == pytest.approx([5.51101, 2.12114, 0.178703], abs=5e-6)
    np.testing.assert_array_equal(PA.lumped_parameters[0], PA.lumped_parameters[1])
    with pytest.raises(ValueError):
        PA.lumped_parameters[0, 0] = 1.0  # read-only


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("mass", 0.0, r"right thigh mass must be positive, got 0 kg"),
        ("mass", -1.5, r"right thigh mass must be positive, got -1.5 kg"),
        ("length", -0.2, r"right thigh length must be positive, got -0.2 m"),
        ("inertia", 0.0, r"right thigh inertia must be positive, got 0 kg m\^2"),
        ("mass", math.nan, r"right thigh mass must be finite, got nan"),
        ("com", 0.3, r"right thigh centre-of-mass distance .* \[0, length = 0.2568 m\], got 0.3 m"),
        ("com", -0.01, r"centre-of-mass distance .* got -0.01 m"),
        ("mass", "heavy", r"right thigh mass must be a number, got 'heavy'"),
    ],
)
def test_bad_segment_values_name_quantity_and_value(field, value, message):
    values = {"length": 0.2568, "mass": 1.59, "com": 0.1284, "inertia": 0.019}
    values[field] = value
    with pytest.raises(InvalidParameterError, match=message):
        Segment(**values, name="right thigh")


def test_bad_model_values():
    with pytest.raises(InvalidParameterError, match=r"hip half-width L must be positive, got 0 m"):
        BipedModel(PA.right, PA.left, hip_half_width=0.0)
    with pytest.raises(InvalidParameterError, match=r"gravity must be >= 0 .* got -9.81"):
        BipedModel(PA.right, PA.left, gravity=-9.81)
    with pytest.raises(InvalidParameterError, match="left leg must be a Leg"):
        BipedModel(PA.right, None)
    with pytest.raises(InvalidParameterError, match="limits must be JointLimits"):
        BipedModel(PA.right, PA.left, limits=(0, 1))
    with pytest.raises(InvalidParameterError, match="leg foot must be a Segment"):
        Leg(PA.right.thigh, PA.right.shank, 1.0)


def test_from_segments_accepts_segments_mappings_and_tuples():
    # The form an anthropometric table gives: length, mass, COM from the proximal joint, inertia about the COM.
    thigh = {"length": 0.43, "mass": 7.0, "com": 0.19, "inertia": 0.11}
    shank = (0.42, 3.3, 0.18, 0.05)
    foot = Segment(0.2, 1.0, 0.1, 0.004)
    m = BipedModel.from_segments(thigh, shank, foot, hip_half_width=0.09, name="subject")
    assert m.right.thigh.name == "right thigh" and m.left.foot.name == "left foot"
    assert m.left.shank.mass == 3.3 and m.right.thigh.com == 0.19
    assert m.total_mass == pytest.approx(2 * 11.3)
    # theta_6 = g (m1 lc1 + (m2 + m3) l1)
    assert m.lumped_parameters[0, 6] == pytest.approx(9.81 * (7.0 * 0.19 + 4.3 * 0.43))
    asym = BipedModel.from_segments(thigh, shank, foot, left=(thigh, shank, (0.2, 1.5, 0.1, 0.004)))
    assert asym.lumped_parameters[1, 8] == pytest.approx(1.5 / 1.0 * asym.lumped_parameters[0, 8])
    with pytest.raises(InvalidParameterError, match=r"right shank: .* \(missing \['inertia'\], unknown \[\]\)"):
        BipedModel.from_segments(thigh, {"length": 0.4, "mass": 3.0, "com": 0.2}, foot)
    with pytest.raises(InvalidParameterError, match="right foot must be a Segment, a mapping"):
        BipedModel.from_segments(thigh, shank, 3.0)
    with pytest.raises(InvalidParameterError, match=r"left must be \(thigh, shank, foot\)"):
        BipedModel.from_segments(thigh, shank, foot, left=(thigh, shank))


def test_toml_round_trip_with_a_left_override(tmp_path):
    m = BipedModel.from_segments(PA.right.thigh, PA.right.shank, PA.right.foot,
                                 left=(PA.right.thigh, (0.25, 1.0, 0.1, 0.008), PA.right.foot),
                                 limits=JointLimits.table_5_2(), gravity=9.80665, name="brace")  # fmt: skip
    path = tmp_path / "m.toml"
    path.write_text(m.to_toml())
    again = load_biped(path)
    np.testing.assert_array_equal(again.raw_parameters, m.raw_parameters)
    np.testing.assert_array_equal(again.limits.lower, m.limits.lower)
    assert again.name == "brace" and again.hip_half_width == m.hip_half_width
    assert "[left.shank]" in m.to_toml() and "[left.thigh]" not in m.to_toml()


def test_toml_units_and_errors(tmp_path):
    text = (
        "[thigh]\nlength_mm = 256.8\nmass_kg = 1.59103\ncom_m = 0.1284\ninertia_kg_m2 = 0.0191822\n"
        "[shank]\nlength_cm = 22.8\nmass_g = 887.47\ncom_mm = 114\ninertia_g_cm2 = 70338.91\n"
        "[foot]\nlength_m = 0.08\nmass_g = 504.61\ncom_cm = 3.61\ninertia_g_cm2 = 16189.32\n"
        "[joint_limits]\nknee_rad = [-1.0, 0.0]\n"
    )
    path = tmp_path / "a.toml"
    path.write_text(text)
    m = BipedModel.from_toml(path)
    assert m.right.thigh.length == pytest.approx(0.2568) and m.right.shank.com == pytest.approx(0.114)
    assert m.limits.knee == (-1.0, 0.0) and m.limits.hip == JointLimits().hip
    assert m.hip_half_width == 0.10 and m.pelvis_mass == 0.0

    def bad(new_text, message):
        p = tmp_path / "bad.toml"
        p.write_text(new_text)
        with pytest.raises(InvalidParameterError, match=message):
            load_biped(p)

    bad(text.replace("mass_kg = 1.59103", "mass_kg = 1.59103\nmass_g = 1591.03"), r"give only one of .*mass_g")
    bad(text.replace("com_m = 0.1284\n", ""), r"\[thigh\] needs com with a unit suffix")
    bad(text.replace("[foot]", "[foot]\nwidth_m = 0.1"), r"unknown keys in \[foot\]: \['width_m'\]")
    bad(text.replace("[thigh]", "[hip]\nmass_kg = 1\n[thigh]"), r"unknown keys in the top level: \['hip'\]")
    bad(text.replace("mass_g = 887.47", "mass_g = -887.47"), r"right shank mass must be positive, got -0.88747 kg")
    bad(text.replace("knee_rad = [-1.0, 0.0]", "knee_rad = [0.5, 0.0]"), r"knee limits must satisfy")
    bad(text.split("[foot]")[0], r"missing \[foot\] table")
    bad("this is = = not toml", "not valid TOML")
    with pytest.raises(InvalidParameterError, match="cannot read biped file"):
        BipedModel.from_toml(tmp_path / "missing.toml")
    with pytest.raises(InvalidParameterError, match=r"must be one of \['p-a'\] or a TOML file"):
        load_biped("p-b")


def test_joint_limits_anatomical_and_table_5_2():
    deg = np.degrees
    a = JointLimits()
    np.testing.assert_allclose(deg(a.lower), [-15, -140, -55] * 2)
    np.testing.assert_allclose(deg(a.upper), [140, 10, 20] * 2)
    assert PA.limits == a
    t = JointLimits.table_5_2()
    np.testing.assert_allclose(deg(t.lower), [-15, -90, -25] * 2)
    np.testing.assert_allclose(deg(t.upper), [90, 0, 20] * 2)
    assert JointLimits.from_degrees(ankle=(-30, 30)).ankle == pytest.approx((math.radians(-30), math.radians(30)))
    with pytest.raises(InvalidParameterError, match="unknown joints"):
        JointLimits.from_degrees(wrist=(0, 1))
    with pytest.raises(InvalidParameterError, match="hip limits must be"):
        JointLimits(hip=1.0)


def test_check_joint_angles_names_joint_value_and_limit():
    # Experiment 1 set-points (Table 5.2 limits) are inside both ranges.
    q = np.radians([90, 0, 20, -15, -90, -25])
    np.testing.assert_array_equal(check_joint_angles(PA, q), q)
    assert check_joint_angles(PA.with_limits(JointLimits.table_5_2()), q).shape == (6,)
    assert PA.limits.contains(np.stack([q, q + 10.0])).tolist() == [True, False]
    with pytest.raises(LimitExceededError, match=r"left knee angle 20 deg is beyond its upper limit 10 deg"):
        check_joint_angles(PA, np.radians([0, 0, 0, 0, 20, 0]))
    message = r"right ankle angle -60 deg is beyond its lower limit -55 deg \(range \[-55, 20\] deg\)"
    with pytest.raises(LimitExceededError, match=message):
        check_joint_angles(PA, np.radians([[0, 0, 0, 0, 0, 0], [0, 0, -60, 0, 0, 0]]))
    with pytest.raises(LimitExceededError, match=r"right hip angle 95 deg .* upper limit 90 deg"):
        check_joint_angles(PA.with_limits(JointLimits.table_5_2()), np.radians([95, 0, 0, 0, 0, 0]))
    with pytest.raises(InvalidParameterError, match=r"shape \(\.\.\., 6\).* got shape \(3,\)"):
        check_joint_angles(PA, [0.0, 0.0, 0.0])
    with pytest.raises(InvalidParameterError, match=r"q \(right knee\) must be finite, got nan"):
        check_joint_angles(PA, [0.0, math.nan, 0.0, 0.0, 0.0, 0.0])
    assert JOINT_NAMES[3] == "left hip"
