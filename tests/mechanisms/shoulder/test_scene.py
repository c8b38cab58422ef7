"""Drawing data: axes, arm and link arcs on the unit sphere."""

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder.geometry import PRECISION_POINTS, ShoulderGeometry, link_arcs
from rehabkit.mechanisms.shoulder.scene import great_circle_arc, mechanism_scene, scene_from_angles
from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic


def test_great_circle_arcs_stay_on_the_sphere_and_join_their_ends():
    rng = np.random.default_rng(5)
    for _ in range(5):
        u, v = rng.normal(size=(2, 3))
        arc = great_circle_arc(u, v, 17)
        np.testing.assert_allclose(np.linalg.norm(arc, axis=1), 1.0, atol=1e-14)
        np.testing.assert_allclose(arc[0], u / np.linalg.norm(u), atol=1e-14)
        np.testing.assert_allclose(arc[-1], v / np.linalg.norm(v), atol=1e-14)
        steps = np.linalg.norm(np.diff(arc, axis=0), axis=1)
        np.testing.assert_allclose(steps, steps[0], rtol=1e-9)  # evenly spaced
    half = great_circle_arc([0, 0, 1], [0, 0, -1], 9)
    np.testing.assert_allclose(np.linalg.norm(half, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(half[-1], [0, 0, -1], atol=1e-14)


def test_scene_of_a_kinematic_solution_shows_the_arm_on_every_precision_point():
    sol = synthesize_kinematic(seed=2, n_solutions=1)[0]
    scene = mechanism_scene(sol, n_points=9)
    assert len(scene.frames) == 7
    assert scene.radius == 1.0
    np.testing.assert_array_equal(scene.centre, 0.0)
    pos = sol.positions()
    for j, frame in enumerate(scene.frames):
        assert frame.label.startswith(f"e_1{j + 1}")
        np.testing.assert_allclose(frame.e, frame.target, atol=5e-6)
        np.testing.assert_allclose(frame.b, pos.b[j])
        first, second, third = frame.link_arcs
        np.testing.assert_allclose(first[0], sol.a0 / np.linalg.norm(sol.a0), atol=1e-15)
        np.testing.assert_allclose(first[-1], frame.b, atol=1e-14)
        np.testing.assert_allclose(second[-1], frame.d, atol=1e-14)
        np.testing.assert_allclose(third[-1], frame.e / np.linalg.norm(frame.e), atol=1e-14)
        # the arcs keep the links' lengths in every position
        lengths = [np.arccos(np.clip(a[0] @ a[-1], -1, 1)) for a in frame.link_arcs]
        np.testing.assert_allclose(lengths, link_arcs(sol.a0, sol.b1, sol.d1, sol.precision_points[0]), atol=1e-6)
    d = scene.as_dict()
    assert len(d["frames"][0]["link_arcs"]) == 3 and len(d["frames"][0]["link_arcs"][0]) == 9


def test_scene_from_angles_checks_its_input():
    g = ShoulderGeometry.thesis_static(4)
    scene = scene_from_angles(g, [[0.1, 0.2, 0.3]], targets=[PRECISION_POINTS[0]])
    assert scene.frames[0].label == "configuration 1"
    with pytest.raises(InvalidParameterError, match=r"\(m, 3\)"):
        scene_from_angles(g, [[0.1, 0.2]])
    with pytest.raises(InvalidParameterError, match="n_points"):
        scene_from_angles(g, [[0.1, 0.2, 0.3]], n_points=1)
