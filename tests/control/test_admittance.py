"""The admittance law of the active therapy modes: its compiled step against the readable one, and what each mode
renders (a spring about the programme, edges, the rigid stop, the learnt assistance and its forgetting)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rehabkit.control import _kernels
from rehabkit.control.admittance import (
    BYPASS,
    FADE,
    InteractionSettings,
    TherapyMode,
    admittance_params,
    admittance_state,
    admittance_step,
    parse_therapy_mode,
)
from rehabkit.errors import InvalidParameterError
from rehabkit.trajectories.therapy import Movement, TherapyProgramme

DT = 1e-3
ONES = np.ones(3)


def _params(mode, axes=(1.0, 1.0, 0.0), cycle=(100.0, 400), end=5000.0, **settings):
    s = InteractionSettings(mode, **settings)
    return admittance_params(s, axes, [0.01, 0.0, 0.0], [-0.1, -0.1, -0.1], [0.1, 0.1, 0.1], -0.3 * ONES,
                             0.3 * ONES, cycle=cycle, end_tick=end, dt=DT)  # fmt: skip


def _compiled_step(p, st, angles, phase, tau):
    _kernels.admittance_step(p, st.state, st.memory, st.command, np.asarray(angles, float), phase,
                             np.asarray(tau, float))  # fmt: skip
    return st.command


@pytest.mark.parametrize("mode", ["assistive", "resistive", "active"])
def test_the_compiled_step_is_the_readable_one(mode):
    rng = np.random.default_rng(7)
    p = _params(mode)
    readable, compiled = admittance_state(p), admittance_state(p)
    for k in range(3000):
        if k == 2500:  # the session's end: both fade out
            readable.state[0] = compiled.state[0] = FADE
        angles = [0.2 * math.sin(k * DT * 2.0), 0.1 * math.cos(k * DT), 0.0]
        tau = rng.normal(0.0, 8.0, 3)
        phase = k * 0.9  # a slowed programme: a phase repeats its memory's index now and then
        a = admittance_step(p, readable, angles, phase, tau).copy()
        b = _compiled_step(p, compiled, angles, phase, tau)
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(compiled.state, readable.state, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(compiled.memory, readable.memory, rtol=1e-12, atol=1e-15)


def test_a_resistive_spring_deflects_by_the_torque_over_its_stiffness_about_the_moving_programme():
    p = _params("resistive", stiffness=50.0)
    st = admittance_state(p)
    for k in range(6000):
        anchor = 0.05 * k * DT / 6.0  # the programme moves slowly
        cmd = admittance_step(p, st, [anchor, 0.0, 0.0], float(k), [4.0, -2.0, 9.0])
    assert cmd[0, 0] - anchor == pytest.approx(4.0 / 50.0, rel=2e-2)
    assert cmd[1, 0] == pytest.approx(0.05 / 6.0, rel=2e-2)  # the programme's rate, as played
    assert cmd[0, 1] == pytest.approx(-2.0 / 50.0, rel=2e-2)
    assert cmd[0, 2] == 0.0  # an angle the mode does not move follows the programme


def test_the_active_mode_is_free_within_the_programmes_range_and_resists_past_it():
    p = _params("active", edge_stiffness=200.0)
    st = admittance_state(p)
    for _ in range(1000):
        cmd = admittance_step(p, st, [0.0, 0.0, 0.0], 0.0, [0.5, 0.0, 0.0])
    assert 0.01 < cmd[0, 0] < 0.1 and cmd[1, 0] > 0.0  # pushed, it moves, no spring pulls it back
    for _ in range(20000):
        cmd = admittance_step(p, st, [0.0, 0.0, 0.0], 0.0, [6.0, 0.0, 0.0])
    assert cmd[0, 0] == pytest.approx(0.1 + 6.0 / 200.0, rel=1e-2)  # the edge spring holds it past the edge


def test_the_object_never_leaves_the_robots_range():
    p = _params("active")
    st = admittance_state(p)
    for _ in range(20000):
        cmd = admittance_step(p, st, [0.0, 0.0, 0.0], 0.0, [-500.0, 0.0, 0.0])
    assert cmd[0, 0] == pytest.approx(-0.3) and cmd[0, 1] == 0.0


def test_the_assistance_grows_where_the_patient_lags_and_decays_where_they_follow():
    p = _params("assistive", cycle=(0.0, 400), end=1e9, guide_stiffness=60.0, learning_gain=30.0, forgetting=0.8)
    st = admittance_state(p)
    resisting = 3.0  # a patient who holds back with 3 N m: the foot lags behind the programme
    for k in range(400 * 12):
        admittance_step(p, st, [0.0, 0.0, 0.0], float(k), [-resisting, 0.0, 0.0])
    learnt = st.memory[:, 0].copy()
    assert np.all(learnt > 0.0)  # pushing the foot on
    assert learnt.mean() == pytest.approx(resisting * (30.0 / 0.2) / (60.0 + 30.0 / 0.2), rel=0.05)
    for k in range(400 * 12, 400 * 24):  # the patient now follows on their own: no lag
        admittance_step(p, st, [0.0, 0.0, 0.0], float(k), [0.0, 0.0, 0.0])
    assert np.abs(st.memory[:, 0]).max() < 0.05 * learnt.max()


def test_fading_returns_to_the_anchor_and_bypassing_follows_the_row():
    p = _params("resistive", stiffness=20.0)
    st = admittance_state(p)
    for _ in range(3000):
        admittance_step(p, st, [0.0, 0.0, 0.0], 0.0, [4.0, 0.0, 0.0])
    st.state[0] = FADE
    for _ in range(1500):
        cmd = admittance_step(p, st, [0.0, 0.0, 0.0], 0.0, [4.0, 0.0, 0.0])  # the torque is no longer read
    assert abs(cmd[0, 0]) < math.radians(0.05)
    st.state[0] = BYPASS
    cmd = admittance_step(p, st, [0.2, 0.0, 0.0], 0.0, [4.0, 0.0, 0.0])
    assert cmd[0, 0] == 0.2


def test_settings_are_checked_and_read_from_their_mapping():
    assert parse_therapy_mode("Assistive") is TherapyMode.ASSISTIVE
    s = InteractionSettings.from_mapping({"mode": "resistive", "stiffness_nm_per_rad": 25, "damping_nms_per_rad": 4})
    assert (s.mode, s.stiffness, s.damping) == (TherapyMode.RESISTIVE, 25.0, 4.0)
    assert InteractionSettings.from_mapping(s.to_mapping()) == s
    with pytest.raises(InvalidParameterError, match="stiffness = -1 N m/rad"):
        InteractionSettings("resistive", stiffness=-1.0)
    with pytest.raises(InvalidParameterError, match="virtual inertia must be a number"):
        InteractionSettings("active", inertia="heavy")


def test_a_programmes_therapy_mode_travels_through_its_file():
    mv = Movement("flexion-extension", math.radians(20.0))
    prog = TherapyProgramme(mode=1, movements=(mv,), repetitions=2, rate=6.0, therapy="resistive", stiffness=30.0)
    back = TherapyProgramme.from_mapping(__import__("tomllib").loads(prog.to_toml()))
    assert (back.therapy, back.stiffness) == ("resistive", 30.0)
    assert back.interaction() == InteractionSettings("resistive", stiffness=30.0)
    assert prog.cycle() == (1000.0, 10000)
    with pytest.raises(InvalidParameterError, match="therapy mode 'gentle'"):
        TherapyProgramme(mode=1, movements=(mv,), repetitions=2, rate=6.0, therapy="gentle")
