"""Parameter sets, home pose, TOML round trip and validation."""

import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.ankle.geometry import (
    AnkleGeometry,
    OperatingMode,
    RangeOfMotion,
    check_mode,
    check_pose,
    load_ankle,
)
from rehabkit.mechanisms.ankle.kinematics import solve_inverse_kinematics


def test_table_4_1_home_pose_v1(table41):
    np.testing.assert_allclose(table41.home_points * 1e3, [[-50, 0, 86.60254038], [50, 0, 86.60254038]], atol=1e-8)
    q = solve_inverse_kinematics(table41, 1, np.zeros(3))
    np.testing.assert_allclose(q * 1e3, [-67.04071525, -67.04071525], atol=1e-8)


def test_prototype_home_pose_v2_matches_table_6_1(prototype):
    np.testing.assert_allclose(
        prototype.home_points * 1e3, [[-59.09097697, 0, 162.57983565], [59.09097697, 0, 162.57983565]], atol=1e-6
    )
    q = solve_inverse_kinematics(prototype, 1, np.zeros(3))
    np.testing.assert_allclose(q * 1e3, [-8.23665716, -8.23665716], atol=1e-7)


def test_asymmetric_platform_has_a_home_pose_but_no_mode_2():
    g = AnkleGeometry(b=0.085, c=0.135, d1=0.2075, d2=0.2075, e12=0.1, e13=0.1, e23=0.11)
    b1, b2 = g.home_points
    assert np.linalg.norm(b1) == pytest.approx(0.1)
    assert np.linalg.norm(b2) == pytest.approx(0.11)
    assert np.linalg.norm(b2 - b1) == pytest.approx(0.1)
    assert b1[1] == b2[1] == 0.0 and b1[2] == pytest.approx(b2[2])
    with pytest.raises(InvalidParameterError, match="mode 2 needs a symmetric platform"):
        check_mode(g, 2)
    assert check_mode(g, 1) is OperatingMode.MODE_1


def test_toml_round_trip(tmp_path, prototype):
    path = tmp_path / "g.toml"
    path.write_text(prototype.to_toml())
    again = AnkleGeometry.from_toml(path)
    for key in ("b", "c", "d1", "d2", "e12", "e13", "e23"):
        assert getattr(again, key) == pytest.approx(getattr(prototype, key), rel=1e-15)
    np.testing.assert_allclose(again.range_of_motion.upper, prototype.range_of_motion.upper)
    assert load_ankle(str(path)).name == "prototype"


def test_toml_in_metres_and_with_range_of_motion(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text(
        "[lengths]\nb_m=0.085\nc_m=0.135\nd1_m=0.2075\nd2_mm=207.5\ne12_m=0.1\ne13_m=0.1\ne23_m=0.1\n"
        "[range_of_motion]\nflexion_deg = 30.0\n"
    )
    g = AnkleGeometry.from_toml(path)
    assert g.d2 == pytest.approx(0.2075)
    assert g.range_of_motion.flexion == pytest.approx(math.radians(30))


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "[lengths]\nb_mm = nan\nc_mm=1\nd1_mm=1\nd2_mm=1\ne12_mm=1\ne13_mm=1\ne23_mm=1\n",
            "length 'b_mm' must be a finite number",
        ),
        (
            "[lengths]\nb_mm = -85\nc_mm=1\nd1_mm=1\nd2_mm=1\ne12_mm=1\ne13_mm=1\ne23_mm=1\n",
            "length 'b_mm' = -85 mm is below its physical bound",
        ),
        ("[lengths]\nb_mm = 85\n", "exactly one of 'c_mm' or 'c_m'"),
        ("[lengths]\nb_mm = 85\nb_m = 0.085\n", "exactly one of 'b_mm' or 'b_m'"),
        ("[lengths]\nb_mm = 'x'\n", "must be a number"),
        ("name = 'x'\n", "missing \\[lengths\\]"),
        ("[lengths\n", "not valid TOML"),
        (
            "[lengths]\nb_mm=85\nc_mm=135\nd1_mm=207.5\nd2_mm=207.5\ne12_mm=100\ne13_mm=100\ne23_mm=100\nf_mm=3\n",
            "unknown keys",
        ),
        (
            "[lengths]\nb_mm=85\nc_mm=135\nd1_mm=207.5\nd2_mm=207.5\ne12_mm=300\ne13_mm=100\ne23_mm=100\n",
            "no home pose",
        ),
        (
            "[lengths]\nb_mm=85\nc_mm=135\nd1_mm=100\nd2_mm=207.5\ne12_mm=100\ne13_mm=100\ne23_mm=100\n",
            "rod d1=0.1 m cannot reach B1 at home",
        ),
    ],
)
def test_bad_geometry_files_are_refused_with_the_field_named(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InvalidParameterError, match=message):
        AnkleGeometry.from_toml(path)


def test_infinite_and_non_positive_lengths_are_refused():
    base = dict(b=0.085, c=0.135, d1=0.2075, d2=0.2075, e12=0.1, e13=0.1, e23=0.1)
    for key, value in (("c", math.inf), ("d1", 0.0), ("e12", -1.0)):
        with pytest.raises(InvalidParameterError, match=f"length '{key}'"):
            AnkleGeometry(**{**base, key: value})


def test_unknown_geometry_name():
    with pytest.raises(InvalidParameterError, match="table-4.1"):
        load_ankle("table-9")


def test_range_of_motion_defaults_and_table_2_1():
    rom = RangeOfMotion()
    np.testing.assert_allclose(np.degrees(rom.lower), [-29.8, -36, -22])
    np.testing.assert_allclose(np.degrees(rom.upper), [45.8, 36, 22])
    anat = RangeOfMotion.table_2_1()
    np.testing.assert_allclose(np.degrees(anat.lower), [-29.8, -25.9, -22.0])
    np.testing.assert_allclose(np.degrees(anat.upper), [45.8, 36.0, 17.0])
    with pytest.raises(InvalidParameterError, match="flexion"):
        RangeOfMotion(flexion=math.nan)


def test_check_pose_refuses_locked_and_out_of_range_angles(prototype):
    m1 = OperatingMode.MODE_1
    with pytest.raises(InvalidParameterError, match="mode 1 does not move psi_z"):
        check_pose(prototype, m1, np.radians([0, 0, 5]))
    with pytest.raises(LimitExceededError, match="psi_x = 46 deg is beyond the range of motion \\(limit 45.8 deg\\)"):
        check_pose(prototype, m1, np.radians([46, 0, 0]))
    check_pose(prototype, m1, np.radians([46, 0, 0]), allow_beyond_range=True)
    with pytest.raises(InvalidParameterError, match="psi_y must be a finite number"):
        check_pose(prototype, m1, [0, np.inf, 0])
    with pytest.raises(InvalidParameterError, match="operating mode must be 1 or 2"):
        check_mode(prototype, 3)


@pytest.mark.parametrize("name", ["prototype", "table-4.1"])
def test_geometry_files_read_back_to_the_same_geometry(name, tmp_path):
    """Lengths in mm and limits in degrees as the shortest decimals that give the same SI values back."""
    from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, load_ankle

    g = load_ankle(name)
    path = tmp_path / "g.toml"
    path.write_text(g.to_toml())
    back = AnkleGeometry.from_toml(path)
    for key in ("b", "c", "d1", "d2", "e12", "e13", "e23"):
        assert getattr(back, key) == getattr(g, key), key
    assert back.range_of_motion == g.range_of_motion
    assert "00000000" not in g.to_toml()  # no 206.00000000000003


def test_check_pose_takes_the_mode_as_a_number():
    from rehabkit.mechanisms.ankle.geometry import check_pose, load_ankle

    np.testing.assert_array_equal(check_pose(load_ankle("prototype"), 1, [0.1, 0.05, 0.0]), [0.1, 0.05, 0.0])
