"""Linear transformations of the shoulder thesis §3.2: Phi matrix, homogeneous and displacement matrices."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rehabkit.core import rotations as rot

RNG = np.random.default_rng(20261213)
I, J, K = np.eye(3)


def _unit(v):
    return v / np.linalg.norm(v)


def test_phi_matrix_is_eq_3_2_13_entry_by_entry():
    u = _unit(np.array([0.3, -0.5, 0.8]))
    t = 0.7
    c, s, v = np.cos(t), np.sin(t), 1 - np.cos(t)
    ux, uy, uz = u
    printed = np.array(
        [
            [ux**2 * v + c, ux * uy * v - uz * s, ux * uz * v + uy * s],
            [ux * uy * v + uz * s, uy**2 * v + c, uy * uz * v - ux * s],
            [ux * uz * v - uy * s, uy * uz * v + ux * s, uz**2 * v + c],
        ]
    )
    np.testing.assert_allclose(rot.axis_angle_matrix(t, u), printed, atol=1e-15)


@pytest.mark.parametrize("axis, fn", [(I, rot.rot_x), (J, rot.rot_y), (K, rot.rot_z)])
def test_phi_matrix_about_the_frame_axes_is_the_elementary_rotation(axis, fn):
    for t in RNG.uniform(-4, 4, 5):
        np.testing.assert_allclose(rot.axis_angle_matrix(t, axis), fn(t), atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-10, 10),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1),
)
def test_phi_matrix_is_a_proper_rotation_that_fixes_its_axis_v1(angle, axis):
    u = _unit(np.array(axis))
    r = rot.axis_angle_matrix(angle, u)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(r @ u, u, atol=1e-12)
    # and it is exp(angle [u]x): its derivative is [u]x R
    h = 1e-6
    d = (rot.axis_angle_matrix(angle + h, u) - rot.axis_angle_matrix(angle - h, u)) / (2 * h)
    np.testing.assert_allclose(d, rot.skew(u) @ r, atol=1e-8)


def test_phi_matrix_broadcasts_and_checks_its_axis():
    angles = RNG.uniform(-3, 3, 4)
    axes = np.array([_unit(RNG.normal(size=3)) for _ in range(4)])
    stacked = rot.axis_angle_matrix(angles, axes)
    assert stacked.shape == (4, 3, 3)
    for t, u, m in zip(angles, axes, stacked):
        np.testing.assert_allclose(m, rot.axis_angle_matrix(t, u))
    with pytest.raises(ValueError, match="unit vector"):
        rot.axis_angle_matrix(0.3, [1.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="non-zero"):
        rot.axis_angle_matrix(0.3, [0.0, 0.0, 0.0], normalize=True)
    np.testing.assert_allclose(rot.axis_angle_matrix(0.3, [2.0, 0.0, 0.0], normalize=True), rot.rot_x(0.3))


def test_precision_point_definitions_of_section_6_2_v1():
    d = np.radians
    printed = {
        (182, "y", "z"): (-0.034899, 0, -0.999391),
        (-178, "z", "y"): (0.034899, -0.999391, 0),
        (-30, "x", "y"): (0, 0.866025, -0.5),
        (178, "z", "x"): (-0.999391, 0.034899, 0),
        (40, "y", "x"): (0.766044, 0, -0.642788),
        (130, "y", "x"): (-0.642788, 0, -0.766044),
        (130, "z", "y"): (-0.766044, -0.642788, 0),
    }
    axes = {"x": I, "y": J, "z": K}
    for (angle, axis, of), e in printed.items():
        np.testing.assert_allclose(rot.axis_angle_matrix(d(angle), axes[axis]) @ axes[of], e, atol=5e-7)


def test_skew_is_the_cross_product_matrix_of_2_3_9():
    for _ in range(5):
        v, x = RNG.normal(size=(2, 3))
        np.testing.assert_allclose(rot.skew(v) @ x, np.cross(v, x), atol=1e-15)
        np.testing.assert_allclose(rot.skew(v), -rot.skew(v).T)
    np.testing.assert_array_equal(rot.skew(K), [[0, -1, 0], [1, 0, 0], [0, 0, 0]])  # [E4]
    np.testing.assert_array_equal(rot.skew(J), [[0, 0, 1], [0, 0, 0], [-1, 0, 0]])  # [E5]


def test_homogeneous_matrices_of_3_2_17_to_3_2_24():
    t = 0.4
    c, s = np.cos(t), np.sin(t)
    np.testing.assert_allclose(rot.homogeneous_rot_z(t), [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(rot.homogeneous_rot_y(t), [[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(rot.homogeneous_rot_x(t), [[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])
    p = np.array([0.1, -0.2, 0.3])
    tp = rot.translation_matrix(p)
    np.testing.assert_allclose(tp, [[1, 0, 0, 0.1], [0, 1, 0, -0.2], [0, 0, 1, 0.3], [0, 0, 0, 1]])
    u = _unit(np.array([1.0, 2.0, 2.0]))
    tu = rot.homogeneous_axis_angle(t, u)
    np.testing.assert_allclose(tu[:3, :3], rot.axis_angle_matrix(t, u))
    np.testing.assert_allclose(tu[3], [0, 0, 0, 1])
    np.testing.assert_allclose(tu[:3, 3], 0)
    # (3.2.19): homogeneous coordinates compose like the rigid motions they stand for
    q = RNG.normal(size=(5, 3))
    np.testing.assert_allclose(rot.transform_points(tp @ tu, q), (rot.axis_angle_matrix(t, u) @ q.T).T + p)


def test_spatial_displacement_matrix_moves_every_point_rigidly_3_2_25_to_3_2_29():
    r = rot.axis_angle_matrix(1.1, _unit(np.array([0.2, -1.0, 0.4])))
    p1, p2 = RNG.normal(size=(2, 3))
    d12 = rot.spatial_displacement_matrix(r, p1, p2)
    np.testing.assert_allclose(d12[3], [0, 0, 0, 1])
    np.testing.assert_allclose(rot.transform_points(d12, p1), p2, atol=1e-14)
    q1 = RNG.normal(size=(6, 3))
    q2 = rot.transform_points(d12, q1)
    # (q2 - p2) = R (q1 - p1) and distances are preserved
    np.testing.assert_allclose(q2 - p2, (r @ (q1 - p1).T).T, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(q2[1:] - q2[:-1], axis=1), np.linalg.norm(q1[1:] - q1[:-1], axis=1))


def test_displacement_about_a_fixed_axis_through_the_centre_has_no_translation_3_3_10():
    a0 = np.array([0.965926, 0.0, 0.258819])
    r = rot.axis_angle_matrix(0.8, a0, normalize=True)
    d = rot.spatial_displacement_matrix(r, a0, a0)
    np.testing.assert_allclose(d[:3, 3], 0.0, atol=1e-15)
    b1 = _unit(RNG.normal(size=3))
    np.testing.assert_allclose(rot.transform_points(d, b1), r @ b1)


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError):
        rot.skew([1.0, 2.0])
    with pytest.raises(ValueError):
        rot.homogeneous_matrix(np.eye(2))
    with pytest.raises(ValueError):
        rot.spatial_displacement_matrix(np.eye(3), [0, 0], [0, 0, 0])
    with pytest.raises(ValueError):
        rot.transform_points(np.eye(3), [1.0, 2.0, 3.0])
