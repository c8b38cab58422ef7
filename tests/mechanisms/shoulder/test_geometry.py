"""The thesis's data (§3.3.1-3.3.2, §4.5), link arcs, the validators, and the loader of geometry files."""

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder.gears import GearRatios
from rehabkit.mechanisms.shoulder.geometry import (
    A0,
    BUILTIN_GEOMETRIES,
    E1,
    PRECISION_POINTS,
    SCALE,
    ShoulderGeometry,
    check_precision_points,
    check_unit_axis,
    link_arcs,
    load_shoulder,
    precision_points_from_definitions,
    thesis_kinematic_solutions,
    thesis_static_solutions,
)


def test_precision_points_equal_their_defining_rotations_v1():
    np.testing.assert_allclose(precision_points_from_definitions(), PRECISION_POINTS, atol=5e-7)
    np.testing.assert_array_equal(E1, PRECISION_POINTS[0])


def test_a0_is_cos_sin_15_degrees_v2():
    np.testing.assert_allclose(A0, [np.cos(np.radians(15)), 0.0, np.sin(np.radians(15))], atol=5e-7)
    assert SCALE == pytest.approx(18.181818, abs=1e-6)


# Spec V3: the static solutions' printed arcs (the third is printed "rho1"; it is rho3) from their b1, d1.
@pytest.mark.parametrize("index", range(4))
def test_link_arcs_of_the_static_solutions_v3(index):
    sol = thesis_static_solutions()[index]
    arcs = link_arcs(A0, sol.b1, sol.d1, E1)
    np.testing.assert_allclose(np.degrees(arcs), np.degrees(sol.rho), atol=5e-5)


def test_link_arcs_of_the_kinematic_solutions_spec_6_6():
    expected = {0: (66.5184, 83.7420, 39.9489), 1: (86.1212, 60.1953, 98.2307), 2: (55.1507, 81.1529, 74.2331)}
    for i, rho in expected.items():
        sol = thesis_kinematic_solutions()[i]
        np.testing.assert_allclose(np.degrees(link_arcs(A0, sol.b1, sol.d1)), rho, atol=1e-4)


def test_geometry_normalises_and_validates():
    g = ShoulderGeometry.thesis_static(4)
    for v in (g.a0, g.b1, g.d1, g.e1):
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(np.degrees(g.arcs), 90.0, atol=2e-5)
    with pytest.raises(InvalidParameterError, match=r"axis b1 must be a unit vector.*\|b1\| = 1\.1.*limit"):
        ShoulderGeometry(b1=[1.1, 0, 0], d1=[0, 1, 0])
    with pytest.raises(InvalidParameterError, match="axes a0 and b1 are parallel"):
        ShoulderGeometry(b1=A0, d1=[0, 1, 0])
    with pytest.raises(InvalidParameterError, match="finite"):
        ShoulderGeometry(b1=[np.nan, 0, 0], d1=[0, 1, 0])
    with pytest.raises(InvalidParameterError, match="1..4"):
        ShoulderGeometry.thesis_static(5)


def test_unit_checks_accept_the_printed_data_and_name_what_is_wrong():
    check_unit_axis("a0", A0)
    check_precision_points(PRECISION_POINTS)
    check_unit_axis("d1", thesis_kinematic_solutions()[1].d1)  # |d1| = 0.999996, printed
    bad = PRECISION_POINTS.copy()
    bad[2] *= 1.01
    with pytest.raises(
        InvalidParameterError, match=r"precision point e_13 .* off the unit sphere: \|e_13\| = 1\.00999\d* \(limit"
    ):
        check_precision_points(bad)
    with pytest.raises(InvalidParameterError, match=r"\(n, 3\)"):
        check_precision_points(PRECISION_POINTS[:1])
    with pytest.raises(InvalidParameterError, match="3 components"):
        check_unit_axis("a0", [1.0, 0.0])


@pytest.mark.parametrize(
    "vector, message",
    [
        ([1.0, 0.0], "axis b1 must have 3 components, got shape (2,)"),
        ([[1.0, 0.0, 0.0]], "axis b1 must have 3 components, got shape (1, 3)"),
        ([1.1, 0.0, 0.0], "axis b1 must be a unit vector through the centre: |b1| = 1.1 (limit | |b1| - 1 | <= 1e-05)"),
        ([0.0, 0.0, 0.5], "axis b1 must be a unit vector through the centre: |b1| = 0.5 (limit | |b1| - 1 | <= 1e-05)"),
        ([np.nan, 0.0, 0.0], "axis b1[0] must be a finite number, got nan"),
        ([0.0, -np.inf, 0.0], "axis b1[1] must be a finite number, got -inf"),
        (["x", 0.0, 0.0], "axis b1 must be a vector of numbers, got ['x', 0.0, 0.0]"),
    ],
)
def test_a_bad_axis_is_one_line_naming_the_axis(vector, message):
    with pytest.raises(InvalidParameterError) as err:
        check_unit_axis("b1", vector)
    assert str(err.value) == message


# --- the loader: built-in names and TOML files -------------------------------------------------------------------

CLI_NAMES = [f"thesis-kinematic-{n}" for n in (1, 2, 3)] + [f"thesis-static-{n}" for n in (1, 2, 3, 4)]


def _same(a: ShoulderGeometry, b: ShoulderGeometry) -> None:
    assert a.name == b.name
    for key in ("a0", "b1", "d1", "e1"):
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=0, atol=1e-15)  # the renormalisation
    assert a.ratios == b.ratios


def test_builtin_geometries_are_the_thesis_solutions_by_their_command_line_names():
    assert list(BUILTIN_GEOMETRIES) == CLI_NAMES
    for n, sol in enumerate(thesis_static_solutions(), start=1):
        g = load_shoulder(f"thesis-static-{n}")
        assert g is ShoulderGeometry.thesis_static(n) and g.name == f"thesis-static-{n}"
        np.testing.assert_allclose(g.b1, sol.b1 / np.linalg.norm(sol.b1))
        assert g.ratios == GearRatios.from_sequence(sol.ratios)
    for n, sol in enumerate(thesis_kinematic_solutions(), start=1):
        g = load_shoulder(f"thesis-kinematic-{n}")
        np.testing.assert_allclose(g.d1, sol.d1 / np.linalg.norm(sol.d1))
        assert g.ratios is None
    assert load_shoulder("  Thesis-Static-2 ") is BUILTIN_GEOMETRIES["thesis-static-2"]


@pytest.mark.parametrize("name", CLI_NAMES)
def test_every_builtin_geometry_round_trips_through_its_toml_file(tmp_path, name):
    g = load_shoulder(name)
    path = tmp_path / f"{name}.toml"
    path.write_text(g.to_toml(), encoding="utf-8")
    back = load_shoulder(path)
    _same(back, g)
    _same(load_shoulder(str(path)), g)
    np.testing.assert_allclose(back.arcs, g.arcs, rtol=0, atol=1e-15)
    assert tomllib.loads(g.to_toml())["arcs"]["rho1_deg"] == pytest.approx(np.degrees(g.arcs[0]), abs=1e-12)


def test_a_synthesised_solution_saves_and_loads_back(tmp_path):
    from rehabkit.mechanisms.shoulder.kinematics import arm_direction
    from rehabkit.mechanisms.shoulder.static_synthesis import synthesize_static
    from rehabkit.mechanisms.shoulder.statics import holding_torques
    from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic

    sol = synthesize_kinematic(seed=4, n_solutions=1)[0]
    path = tmp_path / "kinematic.toml"
    path.write_text(sol.geometry.to_toml(), encoding="utf-8")
    g = load_shoulder(path)
    _same(g, sol.geometry)
    unit = PRECISION_POINTS / np.linalg.norm(PRECISION_POINTS, axis=1, keepdims=True)
    reached = np.array([arm_direction(g, *q) for q in zip(sol.phi, sol.eta, sol.mu)])
    np.testing.assert_allclose(reached, unit, atol=5e-6)  # the loaded mechanism passes through the points
    static = synthesize_static(seed=0, n_starts=1)[0]
    path = tmp_path / "static.toml"
    path.write_text(static.geometry.to_toml(), encoding="utf-8")
    g = load_shoulder(path)
    assert g.ratios == static.ratios
    for row, j in zip(static.holding_torques, static.loaded):
        q = (static.phi[j - 1], static.eta[j - 1], static.mu[j - 1])
        np.testing.assert_allclose(holding_torques(g, q), row, atol=1e-9)  # the file's ratios are used


def test_a_bad_name_is_one_line_naming_it_and_the_builtin_names():
    with pytest.raises(InvalidParameterError) as info:
        load_shoulder("thesis-static-9")
    message = str(info.value)
    assert "\n" not in message and "'thesis-static-9'" in message
    assert all(name in message for name in CLI_NAMES) and "TOML file" in message
    with pytest.raises(InvalidParameterError, match=r"one of thesis-kinematic-1.*got '/etc/passwd'") as info:
        load_shoulder("/etc/passwd", files=False)  # a server: built-in names only
    assert "TOML" not in str(info.value)


_GOOD = """name = "mine"
[axes]
b1 = [0.0, 0.0, 1.0]
d1 = [0.0, -1.0, 0.0]
"""


@pytest.mark.parametrize("text, words", [
    (None, ("cannot be read", "thesis-static-1")),
    ("name = ", ("not valid TOML",)),
    (_GOOD.replace('name = "mine"', ""), ("needs a name",)),
    (_GOOD + "[gearz]\n", ("unknown key 'gearz'", "allowed: name, description, axes, arcs, gears")),
    (_GOOD.replace("b1", "c1"), ("unknown key 'c1' in [axes]", "allowed: a0, b1, d1, e1")),
    (_GOOD.replace("b1 = [0.0, 0.0, 1.0]\n", ""), ("[axes] needs b1",)),
    (_GOOD.replace("[0.0, 0.0, 1.0]", "[0.0, 1.0]"), ("[axes] b1 must be a list of 3 numbers",)),
    (_GOOD.replace("[0.0, 0.0, 1.0]", "[0.0, 0.0, 1.5]"), ("axis b1 must be a unit vector", "|b1| = 1.5")),
    (_GOOD.replace("[0.0, 0.0, 1.0]", '[0.0, 0.0, "one"]'), ("[axes] b1 must be a finite number", "'one'")),
    (_GOOD + "[arcs]\nrho2_deg = 80.0\n", ("[arcs] rho2_deg = 80", "the axes give 90", "limit")),
    (_GOOD + "[gears]\nrn1 = 1.0\nrn2 = 1.0\nrn5 = 1.0\n", ("[gears] needs rn6",)),
    (_GOOD + "[gears]\nrn1 = -1.0\nrn2 = 1.0\nrn5 = 1.0\nrn6 = 1.0\n", ("gear ratio rn1", "positive")),
])  # fmt: skip
def test_a_bad_file_is_one_line_naming_the_file_and_what_is_wrong(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    if text is not None:
        path.write_text(text, encoding="utf-8")
    with pytest.raises(InvalidParameterError) as info:
        load_shoulder(path)
    message = str(info.value)
    assert "\n" not in message and "bad.toml" in message, message
    for w in words:
        assert w in message, (w, message)


def test_a_file_without_gears_has_one_to_one_trains_and_its_arcs_are_checked(tmp_path):
    path = tmp_path / "gimbal.toml"
    path.write_text(_GOOD + "[arcs]\nrho1_deg = 75.0\nrho2_deg = 90.00005\n", encoding="utf-8")
    g = load_shoulder(path)
    assert g.name == "mine" and g.ratios is None
    np.testing.assert_array_equal(g.a0, ShoulderGeometry(b1=[0, 0, 1], d1=[0, -1, 0]).a0)  # a0, e1: the thesis's


def test_the_geometry_file_of_the_docs_is_the_builtin_it_says():
    docs = Path(__file__).parents[3] / "docs" / "shoulder.md"
    block = re.search(r"```toml\n(.*?)```", docs.read_text(encoding="utf-8"), re.S).group(1)
    data = tomllib.loads(block)
    _same(ShoulderGeometry.from_mapping(data), load_shoulder(data["name"]))
    assert block == load_shoulder(data["name"]).to_toml()  # regenerated from the code
