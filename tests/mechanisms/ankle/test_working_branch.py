"""The working assembly mode: which real forward solution the built robot is in.

The criterion (``fk_polynomial.decide_working_mode``): legs behind their platform points, the central joint
within 90 deg, the aspect (sign of det A) of home; one pose left decides it, otherwise the range of motion, the
psi_y lock or a previous pose may, and where none does the positions are reported as ambiguous.
"""

import numpy as np
import pytest
from hypothesis import example, given, seed, settings
from hypothesis import strategies as st
from scipy import ndimage

from rehabkit.mechanisms.ankle.fk_polynomial import (
    LOCKED_PSI_Y_TOLERANCE,
    SAME_POSE_TOLERANCE,
    assembly_branch,
    home_aspects,
    solve_forward_displacement,
)
from rehabkit.mechanisms.ankle.geometry import load_ankle
from rehabkit.mechanisms.ankle.kinematics import leg_radicands, platform_points, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.singularity import jacobian_determinants

from .conftest import deg

PROTO = load_ankle("prototype")
T41 = load_ankle("table-4.1")

#: The defect report: `rehabkit ankle ik -m 2 --psi-y -13.548 --psi-z -3.374` and the q it prints.
EXAMPLE_PSI = deg(0.0, -13.548, -3.374)
EXAMPLE_Q = np.array([-32.50401440355585, 17.61776775242613]) * 1e-3
#: The pose across the singular curve with the same q (what the nearest-home rule flagged).
EXAMPLE_MIRROR_DEG = (0.0, -11.8277, 2.3145)


def _nearest_home_rule(res):
    """The rule before: the real solution with |angles| < 90 deg nearest home."""
    sheet = [a for a in res.assembly_modes if a.is_working_mode]
    return min(sheet, key=lambda a: float(np.linalg.norm(a.angles))) if sheet else None


def _reachable(g, psi):
    return bool(np.all(leg_radicands(g, platform_points(g, psi)) > 1e-6))


def _gap(a, psi):
    return float(np.max(np.abs(a.angles - psi)))


# -- the defect --------------------------------------------------------------


def test_defect_example_two_poses_share_q_one_on_either_side_of_the_singular_curve():
    res = solve_forward_displacement(PROTO, 2, EXAMPLE_Q)
    # before: the nearest-home rule flagged the mirror pose
    np.testing.assert_allclose(np.degrees(_nearest_home_rule(res).angles), EXAMPLE_MIRROR_DEG, atol=1e-4)
    decision = res.working_decision()
    assert decision.ambiguous and decision.reason == "ambiguous"
    assert res.working_mode() is None  # nothing is flagged that the positions cannot decide
    original, mirror = sorted(decision.candidates, key=lambda a: _gap(a, EXAMPLE_PSI))
    assert _gap(original, EXAMPLE_PSI) < 1e-9
    np.testing.assert_allclose(np.degrees(mirror.angles), EXAMPLE_MIRROR_DEG, atol=1e-4)
    # both are poses of the built robot for the same actuator positions ...
    for a in (original, mirror):
        np.testing.assert_allclose(solve_inverse_kinematics(PROTO, 2, a.angles), EXAMPLE_Q, atol=1e-12)
        assert a.branch.leg_signs == (1, 1)
        assert bool(PROTO.range_of_motion.contains(a.angles))
    # ... on opposite sides of the type-2 singular curve (det A = 0), both of which adjoin home
    assert {original.branch.det_a_sign, mirror.branch.det_a_sign} == {-1, 1}
    assert home_aspects(PROTO, 2) == (-1, 1)


def test_defect_example_is_flagged_from_the_previous_pose():
    res = solve_forward_displacement(PROTO, 2, EXAMPLE_Q)
    # the previous sample of a motion that reached the pose (0.5 deg earlier on each angle)
    previous = EXAMPLE_PSI + deg(0.0, 0.5, 0.5)
    decision = res.working_decision(previous)
    assert decision.reason == "reference" and not decision.ambiguous
    assert _gap(decision.working, EXAMPLE_PSI) < 1e-9
    assert res.working_mode(reference=previous) is decision.working
    # the robot as built (psi_y locked) cannot be at either pose
    locked = res.working_decision(lock_psi_y=True)
    assert locked.working is None and locked.reason == "none" and not locked.ambiguous


def test_locked_robot_at_the_example_inversion_is_decided():
    psi = deg(0.0, 0.0, -3.374)
    res = solve_forward_displacement(PROTO, 2, solve_inverse_kinematics(PROTO, 2, psi))
    assert res.working_decision().ambiguous  # without the lock the mirror pose is as good
    decision = res.working_decision(lock_psi_y=True)
    assert decision.reason == "psi_y lock"
    assert _gap(decision.working, psi) < 1e-9


def test_lock_belongs_to_mode_2():
    from rehabkit.errors import InvalidParameterError

    res = solve_forward_displacement(PROTO, 1, solve_inverse_kinematics(PROTO, 1, np.zeros(3)))
    with pytest.raises(InvalidParameterError, match="psi_y lock belongs to mode 2"):
        res.working_mode(lock_psi_y=True)


# -- the invariants ------------------------------------------------------------


@pytest.mark.parametrize("geometry", [PROTO, T41], ids=["prototype", "table-4.1"])
def test_det_a_of_a_solution_equals_the_screw_theory_route(geometry):
    rng = np.random.default_rng(11)
    for mode, axes in ((1, (0, 1)), (2, (1, 2))):
        for _ in range(20):
            psi = np.zeros(3)
            psi[list(axes)] = rng.uniform(-0.5, 0.5, 2)
            if not _reachable(geometry, psi):
                continue
            q = solve_inverse_kinematics(geometry, mode, psi, allow_beyond_range=True)
            branch = assembly_branch(geometry, mode, q, platform_points(geometry, psi))
            det_a = float(jacobian_determinants(geometry, mode, psi)[0])
            assert branch.det_a == pytest.approx(det_a, rel=1e-9, abs=1e-15)
            assert branch.leg_signs == (1, 1)


def test_home_aspects():
    for g in (PROTO, T41):
        assert home_aspects(g, 1) == (1,)
        assert home_aspects(g, 2) == (-1, 1)  # det A = 0 at the mode-2 home (D10)
    # V15: det A at the prototype's mode-1 home
    q = solve_inverse_kinematics(PROTO, 1, np.zeros(3))
    assert assembly_branch(PROTO, 1, q, PROTO.home_points).det_a * 1e9 == pytest.approx(1.48783e6, rel=1e-5)


@pytest.mark.parametrize("geometry", [PROTO, T41], ids=["prototype", "table-4.1"])
@pytest.mark.parametrize("mode", [1, 2])
def test_the_aspects_of_home_are_its_connected_regions(geometry, mode):
    """Sign of det A = home's stands for 'connected to home without crossing det A = 0' on the 90-deg sheet."""
    axes = (0, 1) if mode == 1 else (1, 2)
    a = np.radians(np.linspace(-89.0, 89.0, 179))  # 1-deg cells, home at [89, 89]
    g1, g2 = np.meshgrid(a, a, indexing="ij")
    psi = np.zeros(g1.shape + (3,))
    psi[..., axes[0]], psi[..., axes[1]] = g1, g2
    det_a, _, reachable = jacobian_determinants(geometry, mode, psi)
    det_a = np.where(np.abs(det_a) < 1e-9 * geometry.e13 * geometry.e23 * geometry.c, 0.0, det_a)
    rom = geometry.range_of_motion
    inside = np.all((psi >= rom.lower) & (psi <= rom.upper), axis=-1)
    near_home = (slice(88, 91), slice(88, 91))
    for sign in (1, -1):
        labels, _ = ndimage.label(reachable & (np.sign(det_a) == sign))
        sizes = np.bincount(labels.ravel())[1:]
        touching = set(labels[near_home].ravel()) - {0}
        if sign in home_aspects(geometry, mode):
            # one region of this sign, adjoining home; at most single cells elsewhere, where a grid node
            # falls on the singular curve and rounding picks its sign
            assert len(touching) == 1
            (main,) = touching
            assert np.all(np.delete(sizes, main - 1) <= 2), sizes
        else:
            # mode 1: the regions with det A < 0 are away from home and outside the range of motion
            assert not touching
            assert not np.any(inside & (labels > 0))


# -- round trips over the range of motion (hypothesis, seeded) ---------------

mode1 = st.tuples(st.floats(-29.8, 45.8), st.floats(-36.0, 36.0))
mode2 = st.tuples(st.floats(-36.0, 36.0), st.floats(-22.0, 22.0))


@seed(20191105)
@settings(max_examples=150, deadline=None, database=None)
@given(geometry=st.sampled_from([PROTO, T41]), angles=mode1)
def test_mode_1_is_decided_everywhere_and_flags_the_pose(geometry, angles):
    psi = deg(angles[0], angles[1], 0.0)
    if not _reachable(geometry, psi):
        return
    res = solve_forward_displacement(geometry, 1, solve_inverse_kinematics(geometry, 1, psi))
    decision = res.working_decision()
    assert decision.reason == "unique" and len(decision.candidates) == 1
    assert _gap(decision.working, psi) < 1e-9


@seed(20191105)
@settings(max_examples=150, deadline=None, database=None)
@given(geometry=st.sampled_from([PROTO, T41]), psi_z=st.floats(-22.0, 22.0))
@example(geometry=PROTO, psi_z=0.0)
@example(geometry=PROTO, psi_z=1e-7)
@example(geometry=PROTO, psi_z=-1e-4)
@example(geometry=PROTO, psi_z=0.01)
@example(geometry=T41, psi_z=-1e-5)
@example(geometry=PROTO, psi_z=5e-5)
@example(geometry=T41, psi_z=-1e-4)
def test_mode_2_as_built_is_decided_everywhere_and_flags_the_pose(geometry, psi_z):
    """psi_y locked (thesis §5.4): the 1-DOF robot crosses psi_z = 0 without a singularity of its own."""
    psi = deg(0.0, 0.0, psi_z)
    res = solve_forward_displacement(geometry, 2, solve_inverse_kinematics(geometry, 2, psi))
    decision = res.working_decision(lock_psi_y=True)
    assert not decision.ambiguous and decision.reason in ("unique", "psi_y lock")
    assert _gap(decision.working, psi) < 1e-7  # at home the double root leaves 1e-8 rad
    assert abs(decision.working.angles[1]) <= LOCKED_PSI_Y_TOLERANCE


@seed(20191105)
@settings(max_examples=200, deadline=None, database=None)
@given(geometry=st.sampled_from([PROTO, T41]), angles=mode2)
@example(geometry=PROTO, angles=(-13.548, -3.374))
@example(geometry=PROTO, angles=(1e-5, 1e-5))
@example(geometry=T41, angles=(-1e-4, 2e-4))
def test_mode_2_never_flags_a_wrong_pose(geometry, angles):
    psi = deg(0.0, *angles)
    if not _reachable(geometry, psi):
        return
    q = solve_inverse_kinematics(geometry, 2, psi)
    decision = solve_forward_displacement(geometry, 2, q).working_decision()
    if not decision.ambiguous:
        assert decision.reason in ("unique", "range of motion")
        # the pose itself, or within SAME_POSE_TOLERANCE of it where the two branches meet (at the curve)
        assert _gap(decision.working, psi) < 1e-7 or (
            decision.reason == "unique" and _gap(decision.working, psi) <= SAME_POSE_TOLERANCE
        )
        np.testing.assert_allclose(solve_inverse_kinematics(geometry, 2, decision.working.angles), q, atol=1e-11)
        return
    # undecidable: the pose is one of the candidates; the others share q, lie in the range of motion and
    # are across the singular curve from it
    assert decision.working is None and len(decision.candidates) >= 2
    gaps = [_gap(a, psi) for a in decision.candidates]
    original = decision.candidates[int(np.argmin(gaps))]
    assert min(gaps) < 1e-7
    for a in decision.candidates:
        assert a.branch.leg_signs == (1, 1) and bool(geometry.range_of_motion.contains(a.angles))
        np.testing.assert_allclose(solve_inverse_kinematics(geometry, 2, a.angles), q, atol=1e-11)
        if a is not original:
            assert _gap(a, psi) > SAME_POSE_TOLERANCE
            assert a.branch.det_a_sign == -original.branch.det_a_sign


# -- where the positions decide it: measured on grids --------------------------


def _grid_decisions(geometry, mode, angles, lock_psi_y=False):
    """(old rule wrong, decided, new rule wrong) per reachable pose."""
    keep = np.array([_reachable(geometry, a) for a in angles])
    angles = angles[keep]
    q = solve_inverse_kinematics(geometry, mode, angles)
    old_wrong, decided, new_wrong, reasons = [], [], [], []
    for a, qq in zip(angles, q):
        res = solve_forward_displacement(geometry, mode, qq)
        old_wrong.append(_gap(_nearest_home_rule(res), a) > 1e-7)
        d = res.working_decision(lock_psi_y=lock_psi_y)
        decided.append(not d.ambiguous)
        new_wrong.append(d.working is not None and _gap(d.working, a) > 1e-7)
        reasons.append(d.reason)
    return angles, np.array(old_wrong), np.array(decided), np.array(new_wrong), reasons


def _rectangle(axes, range_1, range_2, step):
    a1 = np.arange(range_1[0], range_1[1] + 1e-9, step)
    a2 = np.arange(range_2[0], range_2[1] + 1e-9, step)
    g1, g2 = np.meshgrid(a1, a2, indexing="ij")
    psi = np.zeros(g1.shape + (3,))
    psi[..., axes[0]], psi[..., axes[1]] = np.radians(g1), np.radians(g2)
    return psi.reshape(-1, 3)


def test_mode_2_without_the_lock_undecidable_set_measured_on_the_prototype():
    """1-deg grid over psi_y in [-36, 36] x psi_z in [-22, 22] (3285 poses)."""
    grid = _rectangle((1, 2), (-36, 36), (-22, 22), 1.0)
    angles, old_wrong, decided, new_wrong, reasons = _grid_decisions(PROTO, 2, grid)
    assert angles.shape[0] > 3270  # all but the two unreachable corners
    # before: about half the range flagged the mirror pose; after: never a wrong pose
    assert 0.40 < np.mean(old_wrong) < 0.50
    assert not np.any(new_wrong)
    # the positions decide it on 9.5 % of the range only ...
    assert 0.07 < np.mean(decided) < 0.12
    psi_y, psi_z = np.degrees(angles[:, 1]), np.degrees(angles[:, 2])
    home = (psi_y == 0) & (psi_z == 0)
    assert reasons[int(np.argmax(home))] == "unique"
    # ... where the mirror pose leaves the range of motion: the corners psi_y -> +-36 deg and the
    # edges psi_z = +-22 deg; everywhere else (but home) two poses of the range share q
    rim = (np.abs(psi_y) >= 26.0) | (np.abs(psi_z) >= 21.0)
    assert np.all(rim[decided & ~home])
    assert all(r == "range of motion" for r, d, h in zip(reasons, decided, home) if d and not h)
    assert np.all(~decided[~rim & ~home])


def test_mode_1_and_mode_2_as_built_have_no_undecidable_pose():
    for g in (PROTO, T41):
        rom = g.range_of_motion
        grid = _rectangle((0, 1), np.degrees([rom.lower[0], rom.upper[0]]), np.degrees([rom.lower[1], rom.upper[1]]),
                          3.0)  # fmt: skip
        _, old_wrong, decided, new_wrong, _ = _grid_decisions(g, 1, grid)
        assert np.all(decided) and not np.any(new_wrong) and not np.any(old_wrong)
        line = np.zeros((177, 3))
        line[:, 2] = np.radians(np.linspace(-22.0, 22.0, 177))
        _, old_wrong, decided, new_wrong, _ = _grid_decisions(g, 2, line, lock_psi_y=True)
        assert np.all(decided) and not np.any(new_wrong)
        assert not np.any(old_wrong)  # the nearest-home rule was right on the locked line: the mirror is farther


def test_coincident_branches_at_the_singular_home_are_one_pose():
    """At the mode-2 home the two branches meet: a double root, one pose, decided."""
    for g in (PROTO, T41):
        res = solve_forward_displacement(g, 2, solve_inverse_kinematics(g, 2, np.zeros(3)))
        near = [a for a in res.assembly_modes if a.is_working_mode]
        assert len(near) == 2 and _gap(near[0], near[1].angles) < 1e-7
        decision = res.working_decision()
        assert decision.reason == "unique" and _gap(decision.working, np.zeros(3)) < 1e-7
