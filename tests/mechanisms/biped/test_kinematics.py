"""DH forward kinematics: spec §2.5 validation numbers, closed forms of §2.3, planar (5.1)-(5.2), batches."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.biped.kinematics import (
    com_positions,
    dh_transform,
    hip_transform,
    joint_positions,
    leg_frames,
    link_angles,
    sagittal_points,
)
from rehabkit.mechanisms.biped.model import load_biped

PA = load_biped("p-a")


def deg(*values):
    return np.radians(np.array(values, dtype=float))


def _rot_z(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rot_x(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _trans(x, y, z):
    out = np.eye(4)
    out[:3, 3] = x, y, z
    return out


def test_dh_matrix_is_the_product_of_elementary_transforms():
    # eq. (2.1): Rot(z, theta) Trans(0, 0, d) Trans(a, 0, 0) Rot(x, alpha), with (a, 0, 0) not "a(0, 0, a)".
    rng = np.random.default_rng(1)
    for theta, d, a, alpha in rng.uniform(-3, 3, (20, 4)):
        expected = _rot_z(theta) @ _trans(0, 0, d) @ _trans(a, 0, 0) @ _rot_x(alpha)
        np.testing.assert_allclose(dh_transform(theta, d, a, alpha), expected, atol=1e-15)
    batch = dh_transform(np.zeros((2, 3)), 0.0, [1.0, 2.0, 3.0])
    assert batch.shape == (2, 3, 4, 4) and batch[1, 2, 0, 3] == 3.0


def test_hip_transforms_are_3_7_and_3_17():
    right = [[0, 0, 1, 0.1], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    left = [[0, 0, 1, -0.1], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    np.testing.assert_array_equal(hip_transform(PA, "right"), right)
    np.testing.assert_array_equal(hip_transform(PA, "left"), left)
    with pytest.raises(InvalidParameterError, match="side must be 'right' or 'left'"):
        hip_transform(PA, "middle")


# spec §2.5 (P-A lengths, L = 0.10 m, l3 = 0.08 m): knee, ankle, foot end in (x0, y0, z0)
SPEC_2_5 = [
    ("right", (0, 0, 0), (0.1, 0, -0.2568), (0.1, 0, -0.4848), (0.1, 0, -0.5648)),
    ("right", (90, 0, 20), (0.1, 0.2568, 0), (0.1, 0.4848, 0), (0.1, 0.55998, 0.02736)),
    ("left", (-15, -90, -25), (-0.1, -0.06646, -0.24805), (-0.1, -0.28670, -0.18904), (-0.1, -0.34798, -0.13762)),
    ("right", (25, -10, -5), (0.1, 0.10853, -0.23274), (0.1, 0.16754, -0.45297), (0.1, 0.18143, -0.53176)),
]


@pytest.mark.parametrize(("side", "angles", "knee", "ankle", "foot"), SPEC_2_5)
def test_spec_2_5_validation_points(side, angles, knee, ankle, foot):
    q = np.zeros(6)
    leg = 0 if side == "right" else 1
    q[3 * leg : 3 * leg + 3] = deg(*angles)
    points = joint_positions(PA, q)[leg]
    np.testing.assert_allclose(points[0], [0.1 if leg == 0 else -0.1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(points[1:], [knee, ankle, foot], atol=5e-6)  # printed to 5 decimals


def test_spec_2_5_foot_orientation():
    frames = leg_frames(PA, deg(90, 0, 20, 0, 0, 0))
    expected = [[0, 0, 1], [0.93969, -0.34202, 0], [0.34202, 0.93969, 0]]
    np.testing.assert_allclose(frames[0, 3, :3, :3], expected, atol=5e-6)


def test_base_frame_matrices_equal_the_closed_forms_3_8_to_3_10():
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (50, 6))
    frames = leg_frames(PA, q)
    l1, l2, l3 = PA.right.lengths
    for leg, sign in ((0, 1.0), (1, -1.0)):
        t1, t2, t3 = (q[:, 3 * leg + j] for j in range(3))
        for f, angle, y, z in (
            (1, t1, l1 * np.sin(t1), -l1 * np.cos(t1)),
            (2, t1 + t2, l2 * np.sin(t1 + t2) + l1 * np.sin(t1), -l2 * np.cos(t1 + t2) - l1 * np.cos(t1)),
            (3, t1 + t2 + t3, l3 * np.sin(t1 + t2 + t3) + l2 * np.sin(t1 + t2) + l1 * np.sin(t1),
             -l3 * np.cos(t1 + t2 + t3) - l2 * np.cos(t1 + t2) - l1 * np.cos(t1)),
        ):  # fmt: skip
            expected = np.zeros((len(q), 4, 4))
            expected[:, 0, 2], expected[:, 0, 3], expected[:, 3, 3] = 1.0, sign * 0.1, 1.0
            expected[:, 1, 0], expected[:, 1, 1], expected[:, 1, 3] = np.sin(angle), np.cos(angle), y
            expected[:, 2, 0], expected[:, 2, 1], expected[:, 2, 3] = -np.cos(angle), np.sin(angle), z
            np.testing.assert_allclose(frames[:, leg, f], expected, atol=1e-14)


def test_centres_of_mass_are_3_25_3_29_3_33():
    rng = np.random.default_rng(8)
    q = rng.uniform(-np.pi, np.pi, (50, 6))
    com = com_positions(PA, q)
    l1, l2 = PA.right.thigh.length, PA.right.shank.length
    c1, c2, c3 = (s.com for s in PA.right.segments)
    for leg in range(2):
        a1, a12, a123 = (link_angles(q)[:, leg, j] for j in range(3))
        expected = np.stack(
            [
                np.stack([c1 * np.sin(a1), -c1 * np.cos(a1)], -1),
                np.stack([c2 * np.sin(a12) + l1 * np.sin(a1), -c2 * np.cos(a12) - l1 * np.cos(a1)], -1),
                np.stack(
                    [
                        c3 * np.sin(a123) + l2 * np.sin(a12) + l1 * np.sin(a1),
                        -c3 * np.cos(a123) - l2 * np.cos(a12) - l1 * np.cos(a1),
                    ],
                    -1,
                ),  # fmt: skip
            ],
            axis=1,
        )
        np.testing.assert_allclose(com[:, leg, :, 1:], expected, atol=1e-14)
        np.testing.assert_allclose(com[:, leg, :, 0], 0.1 * (1 - 2 * leg), atol=1e-15)


def test_planar_5_1_5_2_equals_the_sagittal_coordinates_of_the_dh_chain():
    rng = np.random.default_rng(9)
    q = rng.uniform(-np.pi, np.pi, (40, 6))
    planar = sagittal_points(PA, q)
    points = joint_positions(PA, q)
    np.testing.assert_allclose(planar, points[:, :, 1:3, 1:], atol=1e-14)


def test_v14_ankle_at_0_and_50_percent_of_the_gait_cycle():
    # Table 4.7 references (knee sign -1, spec §12.2 item 25): 0 % hip 25, knee 10, ankle -5;
    # 50 % hip -15, knee 19.963, ankle -0.5. Spec V14: (0.168, -0.453) m and (-0.197, -0.435) m.
    ankle = sagittal_points(PA, deg(25, -10, -5, -15, -19.963, -0.5))[:, 1]
    np.testing.assert_allclose(ankle, [[0.168, -0.453], [-0.197, -0.435]], atol=5e-4)


def test_batches_keep_leading_dimensions_and_match_single_calls():
    rng = np.random.default_rng(10)
    q = rng.uniform(-2, 2, (3, 4, 6))
    assert leg_frames(PA, q).shape == (3, 4, 2, 4, 4, 4)
    assert joint_positions(PA, q).shape == (3, 4, 2, 4, 3)
    assert com_positions(PA, q).shape == (3, 4, 2, 3, 3)
    assert sagittal_points(PA, q).shape == (3, 4, 2, 2, 2)
    np.testing.assert_array_equal(joint_positions(PA, q)[2, 1], joint_positions(PA, q[2, 1]))
    np.testing.assert_array_equal(com_positions(PA, q)[0, 3], com_positions(PA, q[0, 3]))


def test_bad_joint_arrays():
    with pytest.raises(InvalidParameterError, match=r"shape \(\.\.\., 6\)"):
        joint_positions(PA, np.zeros((2, 3)))
    with pytest.raises(InvalidParameterError, match=r"q \(left hip\) must be finite, got inf"):
        leg_frames(PA, [0, 0, 0, np.inf, 0, 0])
    with pytest.raises(InvalidParameterError, match="must be numeric"):
        sagittal_points(PA, ["a"] * 6)


angles = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(angles, min_size=6, max_size=6))
def test_links_keep_their_lengths_and_stay_in_their_sagittal_planes(q):
    points = joint_positions(PA, q)
    for leg in range(2):
        np.testing.assert_allclose(np.linalg.norm(np.diff(points[leg], axis=0), axis=1), PA.right.lengths, rtol=1e-12)
        np.testing.assert_allclose(points[leg, :, 0], 0.1 * (1 - 2 * leg), atol=1e-15)
        # the foot's absolute angle is the sum of the joint angles
        d = points[leg, 3] - points[leg, 2]
        angle = np.arctan2(d[1], -d[2])
        assert np.cos(angle - sum(q[3 * leg : 3 * leg + 3])) == pytest.approx(1.0, abs=1e-12)
