"""Leg segments from stature and body mass (de Leva 1996, Table 4): coefficients, scaling, validity range."""

import dataclasses
import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.biped.anthropometry import (
    DE_LEVA_TABLE_4,
    HEIGHT_RANGE_M,
    MASS_RANGE_KG,
    REFERENCE_STATURE_M,
    SEGMENTS,
    Segment,
    segments_from_person,
)


def test_coefficients_are_de_levas_table_4():
    """Spot checks of the typed table (mass %, CoM % from the proximal end, sagittal radius %)."""
    male = DE_LEVA_TABLE_4["male"]
    assert (male["thigh"].mass_pct, male["thigh"].com_pct, male["thigh"].r_sagittal_pct) == (14.16, 40.95, 32.9)
    assert (male["shank"].mass_pct, male["shank"].com_pct, male["shank"].r_sagittal_pct) == (4.33, 44.59, 25.5)
    assert (male["foot"].mass_pct, male["foot"].com_pct, male["foot"].r_sagittal_pct) == (1.37, 44.15, 25.7)
    assert [male[s].length_mm for s in SEGMENTS] == [422.2, 434.0, 258.1]
    female = DE_LEVA_TABLE_4["female"]
    assert [female[s].length_mm for s in SEGMENTS] == [368.5, 432.3, 228.3]
    assert [female[s].mass_pct for s in SEGMENTS] == [14.78, 4.81, 1.29]
    assert (male["thigh"].proximal, male["shank"].distal, male["foot"].proximal) == ("HJC", "LMAL", "HEEL")
    assert REFERENCE_STATURE_M == {"male": 1.741, "female": 1.735}


@pytest.mark.parametrize(("sex", "fraction"), [("male", 0.1986), ("female", 0.2088)])
def test_segment_masses_sum_to_the_leg_fraction(sex, fraction):
    """Thigh + shank + foot: 14.16 + 4.33 + 1.37 = 19.86 % (men), 14.78 + 4.81 + 1.29 = 20.88 % (women)."""
    for mass in (50.0, 70.0, 120.0):
        segs = segments_from_person(1.70, mass, sex)
        assert sum(s.mass_kg for s in segs.values()) == pytest.approx(fraction * mass, rel=1e-12)


def test_male_175_m_70_kg_hand_computed():
    """L = L_mm/1000 * 1.75/1.741, m = pct * 70 kg, com = pct * L, I = m (r L)^2, from the table by hand."""
    segs = segments_from_person(1.75, 70.0, "male")
    assert set(segs) == {"thigh", "shank", "foot"}
    thigh, shank, foot = segs["thigh"], segs["shank"], segs["foot"]
    # thigh: 422.2 mm * 1.75/1.741 = 424.38 mm; 0.1416 * 70 = 9.912 kg; 0.4095 * 0.42438 = 0.17378 m;
    # 9.912 * (0.329 * 0.42438)^2 = 0.19323 kg m^2; 9.912 * (0.149 * 0.42438)^2 = 0.039632 kg m^2
    assert thigh.length_m == pytest.approx(0.42438, rel=1e-4)
    assert thigh.mass_kg == pytest.approx(9.912, rel=1e-12)
    assert thigh.com_from_proximal_m == pytest.approx(0.17378, rel=1e-4)
    np.testing.assert_allclose(thigh.inertia, [0.19323, 0.19323, 0.039632], rtol=1e-4)
    # shank: 436.24 mm; 3.031 kg; 0.19452 m; 0.037508, 0.035764, 0.0061195 kg m^2
    assert shank.length_m == pytest.approx(0.43624, rel=1e-4)
    assert shank.mass_kg == pytest.approx(3.031, rel=1e-12)
    assert shank.com_from_proximal_m == pytest.approx(0.19452, rel=1e-4)
    np.testing.assert_allclose(shank.inertia, [0.037508, 0.035764, 0.0061195], rtol=1e-4)
    # foot: 259.43 mm; 0.959 kg; 0.11454 m from the heel; 0.0042632, 0.0038744, 0.00099247 kg m^2
    assert foot.length_m == pytest.approx(0.25943, rel=1e-4)
    assert foot.mass_kg == pytest.approx(0.959, rel=1e-12)
    assert foot.com_from_proximal_m == pytest.approx(0.11454, rel=1e-4)
    np.testing.assert_allclose(foot.inertia, [0.0042632, 0.0038744, 0.00099247], rtol=1e-4)
    assert "de Leva" in thigh.source and "Table 4" in thigh.source and "1.741 m" in thigh.source
    assert thigh.inertia_mediolateral == pytest.approx(thigh.inertia[1])


@pytest.mark.parametrize("sex", ["male", "female"])
def test_at_the_sample_stature_lengths_are_de_levas_mean_lengths(sex):
    segs = segments_from_person(REFERENCE_STATURE_M[sex], 65.0, sex)
    for name in SEGMENTS:
        assert segs[name].length_m == pytest.approx(DE_LEVA_TABLE_4[sex][name].length_mm / 1000, rel=1e-12)


@pytest.mark.parametrize("sex", ["male", "female"])
def test_inertia_scales_with_mass_times_length_squared(sex):
    base = segments_from_person(1.60, 55.0, sex)
    heavier = segments_from_person(1.60, 110.0, sex)
    taller = segments_from_person(1.60 * 1.25, 55.0, sex)
    for name in SEGMENTS:
        b, h, t = base[name], heavier[name], taller[name]
        np.testing.assert_allclose(h.inertia, 2.0 * b.inertia, rtol=1e-12)
        assert h.length_m == pytest.approx(b.length_m, rel=1e-12)
        np.testing.assert_allclose(t.inertia, 1.25**2 * b.inertia, rtol=1e-12)
        assert t.length_m == pytest.approx(1.25 * b.length_m, rel=1e-12)
        assert t.com_from_proximal_m == pytest.approx(1.25 * b.com_from_proximal_m, rel=1e-12)
        # I / (m L^2) is the squared radius-of-gyration fraction of the table, whatever the person
        c = DE_LEVA_TABLE_4[sex][name]
        expected = (np.array([c.r_sagittal_pct, c.r_transverse_pct, c.r_longitudinal_pct]) / 100) ** 2
        for s in (b, h, t):
            np.testing.assert_allclose(s.inertia / (s.mass_kg * s.length_m**2), expected, rtol=1e-12)
            np.testing.assert_allclose(s.radii_of_gyration_m / s.length_m, np.sqrt(expected), rtol=1e-12)


def test_female_table_differs_from_the_male_one():
    m = segments_from_person(1.70, 60.0, "male")
    f = segments_from_person(1.70, 60.0, "Female")
    assert f["thigh"].mass_kg == pytest.approx(0.1478 * 60.0)
    assert f["thigh"].com_from_proximal_m / f["thigh"].length_m == pytest.approx(0.3612)
    assert f["thigh"].length_m < m["thigh"].length_m  # 368.5/1735 vs 422.2/1741 of stature
    assert "females" in f["shank"].source


def test_segments_are_immutable_plain_numbers():
    thigh = segments_from_person(1.80, 80.0)["thigh"]
    assert isinstance(thigh.length_m, float) and isinstance(thigh.mass_kg, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        thigh.mass_kg = 1.0
    with pytest.raises(ValueError, match="read-only"):
        thigh.inertia[0] = 0.0
    with pytest.raises(InvalidParameterError, match="thigh inertia must be three finite principal moments"):
        Segment("thigh", 0.4, 10.0, 0.16, [1.0, 2.0], "test")


def test_range_limits_are_accepted():
    for h in HEIGHT_RANGE_M:
        for m in MASS_RANGE_KG:
            assert segments_from_person(h, m)["shank"].mass_kg == pytest.approx(0.0433 * m)


@pytest.mark.parametrize(
    ("height", "mass", "message"),
    [
        (1.2, 70.0, r"body height 1.2 m is below the limit 1.4 m"),
        (2.3, 70.0, r"body height 2.3 m is above the limit 2.1 m"),
        (175.0, 70.0, r"body height 175 m is above the limit 2.1 m"),  # centimetres by mistake
        (1.75, 20.0, r"body mass 20 kg is below the limit 35 kg"),
        (1.75, 180.0, r"body mass 180 kg is above the limit 150 kg"),
    ],
)
def test_person_outside_the_validity_range_is_refused(height, mass, message):
    with pytest.raises(LimitExceededError, match=message):
        segments_from_person(height, mass)


def test_bad_person_inputs_are_refused():
    with pytest.raises(InvalidParameterError, match="body height must be finite"):
        segments_from_person(math.nan, 70.0)
    with pytest.raises(InvalidParameterError, match="body mass must be a number in kg"):
        segments_from_person(1.75, "heavy")
    with pytest.raises(InvalidParameterError, match=r"sex must be one of \('male', 'female'\)"):
        segments_from_person(1.75, 70.0, "x")
