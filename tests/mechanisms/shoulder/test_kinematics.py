"""Position analysis: chain positions, arm angles, closed-form inverse kinematics (thesis §2.2, docs/shoulder.md)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rehabkit.errors import UnreachablePoseError
from rehabkit.mechanisms.shoulder.geometry import PRECISION_POINTS, ShoulderGeometry
from rehabkit.mechanisms.shoulder.kinematics import (
    arm_angles_from_direction,
    arm_direction,
    arm_direction_from_angles,
    arm_rotation,
    chain_positions,
    home_assembly,
    inverse_kinematics_branches,
    link3_angle_to_reach,
    loop_closure_residuals,
    rotation,
    solve_inverse_kinematics,
)

SOL4 = ShoulderGeometry.thesis_static(4)
SOL1 = ShoulderGeometry.thesis_static(1)

# Spec §2.4 worked examples (V8): geometry, (psi, alpha) -> (phi, eta, mu), e
IK_CASES = [
    (SOL4, (0.3, -0.5), (0.162831, 0.284953, 0.485785), (0.428475, 0.132543, -0.893780)),
    (SOL4, (-1.535890, -1.605703), (-1.158588, -1.310359, 0.655189), (0.034900, -0.999391, 0.0)),
    (SOL1, (0.3, -0.5), (0.922310, -0.898416, 0.835165), (0.428475, 0.132543, -0.893780)),
    (SOL1, (-1.535890, -1.605703), (0.356502, -1.133878, 2.701149), (0.034900, -0.999391, 0.0)),
]


@pytest.mark.parametrize("geometry, arm, joints, e", IK_CASES)
def test_inverse_kinematics_worked_examples_v8(geometry, arm, joints, e):
    q = solve_inverse_kinematics(geometry, *arm)
    np.testing.assert_allclose(q, joints, atol=1e-5)
    np.testing.assert_allclose(arm_direction(geometry, *q), e, atol=1e-5)
    r = rotation(q[0], geometry.a0) @ rotation(q[1], geometry.b1) @ rotation(q[2], geometry.d1)
    np.testing.assert_allclose(r, arm_rotation(*arm), atol=1e-12)
    loop1, loop2 = loop_closure_residuals(geometry, *q, *arm)
    np.testing.assert_allclose(loop1, 0.0, atol=1e-12)  # (2.2.12)
    np.testing.assert_allclose(loop2, 0.0, atol=1e-12)  # (2.2.21)


def test_the_home_assembly_is_the_branch_that_continuation_from_home_follows():
    for g in (SOL1, SOL4):
        branches = inverse_kinematics_branches(g, 0.0, 0.0)
        np.testing.assert_allclose(branches[home_assembly(g)], 0.0, atol=1e-12)
        assert np.linalg.norm(branches[-home_assembly(g)]) > 0.1
        # follow a path to the abduction point in small steps, always taking the branch nearest the last one
        q = np.zeros(3)
        for s in np.linspace(0, 1, 200)[1:]:
            cands = inverse_kinematics_branches(g, -1.535890 * s, -1.605703 * s).values()
            q = min(cands, key=lambda c: np.linalg.norm(np.angle(np.exp(1j * (c - q)))))
        np.testing.assert_allclose(q, solve_inverse_kinematics(g, -1.535890, -1.605703), atol=1e-9)


@settings(max_examples=80, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_forward_then_inverse_kinematics_round_trip(phi, eta, mu):
    g = SOL4
    r = rotation(phi, g.a0) @ rotation(eta, g.b1) @ rotation(mu, g.d1)
    e = r @ g.e1
    psi, alpha = arm_angles_from_direction(e, g.e1)
    np.testing.assert_allclose(arm_direction_from_angles(psi, alpha, g.e1), e, atol=1e-9)
    for q in inverse_kinematics_branches(g, psi, alpha).values():
        np.testing.assert_allclose(arm_direction(g, *q), e, atol=1e-8)


def test_arm_angles_of_the_precision_points_spec_6_2():
    branch1 = [(np.pi, -0.06981), (-1.535890, -1.605703), (1.570796, -1.082104), (3.106687, -1.605703),
               (0.0, -0.907571), (np.pi, -0.733039), (-2.443461, -1.605703)]  # fmt: skip
    branch2 = [(0.0, 0.0), (1.605702, 1.535890), (-1.570796, 1.012291), (-0.034906, 1.535890),
               (-np.pi, 0.837758), (0.0, 0.663226), (0.698132, 1.535890)]  # fmt: skip
    for e, b1, b2 in zip(PRECISION_POINTS, branch1, branch2):
        for branch, expected in ((1, b1), (2, b2)):
            psi, alpha = arm_angles_from_direction(e, branch=branch)
            np.testing.assert_allclose(np.angle(np.exp(1j * (np.array([psi, alpha]) - expected))), 0, atol=2e-5)
            got = arm_direction_from_angles(psi, alpha)
            np.testing.assert_allclose(got / np.linalg.norm(got), e / np.linalg.norm(e), atol=1e-12)


def test_unreachable_arm_angles_are_refused():
    # b1 close to a0 and d1 close to b1: the d axis stays near a0, the arm cannot turn far
    b1 = np.array([0.99, 0.0, 0.141067])
    d1 = np.array([0.98, 0.19, 0.0583])
    g = ShoulderGeometry(b1=b1 / np.linalg.norm(b1), d1=d1 / np.linalg.norm(d1))
    with pytest.raises(UnreachablePoseError, match="out of reach.*radicand.*limit >= 0"):
        solve_inverse_kinematics(g, 2.5, 1.0)
    e1_tilted = np.array([0.0, 0.6, -0.8])
    with pytest.raises(UnreachablePoseError, match="e_z"):
        arm_angles_from_direction([0.0, 0.0, 1.0], e1_tilted)


def test_chain_positions_broadcast_and_link3_angle_reaches_a_design_point():
    g = SOL1
    phi, eta, mu = np.array([0.1, 0.5]), np.array([-0.3, 0.2]), np.array([0.7, -1.0])
    pos = chain_positions(g, phi, eta, mu)
    assert pos.e.shape == (2, 3)
    for i in range(2):
        one = chain_positions(g, phi[i], eta[i], mu[i])
        np.testing.assert_allclose(pos.e[i], one.e)
        # b_j = R_phi b1, d_j = R_phi R_eta d1 = R_{eta, b_j} R_phi d1 (model B, (2.2.14)-(2.2.15))
        np.testing.assert_allclose(one.b, rotation(phi[i], g.a0) @ g.b1)
        np.testing.assert_allclose(one.d, rotation(eta[i], one.b) @ rotation(phi[i], g.a0) @ g.d1, atol=1e-15)
        assert link3_angle_to_reach(g, phi[i], eta[i], one.e) == pytest.approx(mu[i], abs=1e-12)
