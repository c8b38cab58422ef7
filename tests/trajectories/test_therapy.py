"""Therapy programmes: timing, validation before running, TOML round trip."""

import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.ankle.geometry import load_ankle
from rehabkit.mechanisms.ankle.session import check_programme, validate_session
from rehabkit.trajectories.therapy import Movement, TherapyProgramme, named_profile

d = math.radians


def _prog(**kw):
    base = dict(mode=1, movements=(Movement("flexion-extension", d(30), d(20)),), repetitions=3, rate=5.0)
    return TherapyProgramme(**{**base, **kw})


def test_repetition_timing_and_waypoints():
    p = _prog(pause=2.0, start_delay=1.0)
    assert p.period == pytest.approx(12.0)
    assert p.active_time == pytest.approx(1.0 + 3 * 14.0)
    ref = p.reference()
    t = ref.time
    x = np.degrees(ref.angles[:, 0])
    # 0 -> +30 -> -20 -> 0 in 4-s segments starting at 1 s
    assert x[np.searchsorted(t, 5.0)] == pytest.approx(30.0, abs=1e-6)
    assert x[np.searchsorted(t, 9.0)] == pytest.approx(-20.0, abs=1e-6)
    assert x[np.searchsorted(t, 13.0)] == pytest.approx(0.0, abs=1e-6)
    assert np.all(ref.angles[:, 1:] == 0.0)
    assert np.max(np.abs(ref.rates[:, 0])) == pytest.approx(d(50) * 2.60182419 / 4.0, rel=1e-4)


def test_combined_movements_share_the_timing():
    p = _prog(movements=(Movement("flexion-extension", d(20)), Movement("abduction-adduction", d(10), d(10))))
    ref = p.reference()
    assert np.max(ref.angles[:, 0]) == pytest.approx(d(20), rel=1e-6)
    assert np.min(ref.angles[:, 1]) == pytest.approx(-d(10), rel=1e-6)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(mode=3), InvalidParameterError, "operating mode must be 1 or 2"),
        (dict(repetitions=0), InvalidParameterError, "repetitions"),
        (dict(repetitions=2.5), InvalidParameterError, "repetitions"),
        (dict(rate=-3.0), InvalidParameterError, "rate"),
        (dict(rate=100.0), InvalidParameterError, "rate"),
        (dict(pause=math.nan), InvalidParameterError, "pause"),
        (dict(duration=5.0), LimitExceededError, "shorter than"),
    ],
)
def test_bad_programmes(kwargs, error, message):
    with pytest.raises(error, match=message):
        _prog(**kwargs)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(movements=(Movement("inversion-eversion", d(10)),)), "mode 1 cannot perform"),
        (dict(mode=2, movements=(Movement("abduction-adduction", d(10)),)), "singularity"),
    ],
)
def test_the_robot_refuses_movements_its_mode_cannot_perform(kwargs, message):
    """A programme knows the anatomy; the robot checks which movements each of its modes can perform."""
    prog = _prog(**kwargs)  # a valid programme in itself
    with pytest.raises(InvalidParameterError, match=message):
        check_programme(load_ankle("prototype"), prog)


def test_saved_programmes_keep_the_users_numbers(tmp_path):
    """30 deg is saved as 30.0, not 29.999999999999996, and reads back to the same radians; names with quotes
    and newlines stay valid TOML."""
    p = _prog(movements=(Movement("flexion-extension", d(30), d(20.7)),), name='left "ankle"\nweek 2')
    text = p.to_toml()
    assert "positive_deg = 30.0" in text and "negative_deg = 20.7" in text
    path = tmp_path / "p.toml"
    path.write_text(text)
    assert TherapyProgramme.from_toml(path) == p


def test_bad_movement():
    with pytest.raises(InvalidParameterError, match="movement must be one of"):
        Movement("pirouette", 0.1)
    with pytest.raises(InvalidParameterError, match="both amplitudes are zero"):
        Movement("flexion-extension", 0.0)


def test_validation_before_running_names_the_limit():
    g = load_ankle("prototype")
    fast = _prog(rate=20.0)  # the thesis's 20 rep/min at 30/20 deg: too fast for the Pololu 37D
    with pytest.raises(LimitExceededError, match="RPM beyond the motor's 500 RPM free speed"):
        validate_session(g, 1, fast.reference(), programme=fast)
    validate_session(g, 1, fast.reference(), programme=fast, ignore_motor_limits=True)  # waived explicitly
    wide = _prog(movements=(Movement("flexion-extension", d(50)),))
    with pytest.raises(LimitExceededError, match="flexion amplitude 50 deg is beyond the range of motion"):
        validate_session(g, 1, wide.reference(), programme=wide)
    ok = _prog()
    report = validate_session(g, 1, ok.reference(), programme=ok)
    assert report.ok


def test_sizing_flags_the_co_simulation_profile_spec_i30():
    g = load_ankle("prototype")
    mode, ref = named_profile("co-simulation")
    with pytest.raises(LimitExceededError, match="2796 RPM"):
        validate_session(g, mode, ref, allow_beyond_range=True)
    mode, ref = named_profile("flexion-test")
    assert validate_session(g, mode, ref).actuators[0].peak_motor_speed_rpm == pytest.approx(308.25, abs=0.1)


def test_programme_toml_round_trip(tmp_path):
    p = _prog(pause=1.5, duration=60.0, movements=(Movement("flexion-extension", d(25), d(15)),))
    path = tmp_path / "p.toml"
    path.write_text(p.to_toml())
    q = TherapyProgramme.from_toml(path)
    assert q.repetitions == p.repetitions and q.rate == p.rate and q.pause == p.pause and q.duration == 60.0
    assert q.movements[0].positive == pytest.approx(d(25))
    path.write_text("mode = 1\nrepetitions = 2\nrate_rep_per_min = 5\nspeed = 3\n")
    with pytest.raises(InvalidParameterError, match="unknown keys"):
        TherapyProgramme.from_toml(path)
    path.write_text('mode = 1\nrate_rep_per_min = 5\n[[movement]]\nname = "flexion-extension"\npositive_deg = 10\n')
    with pytest.raises(InvalidParameterError, match="missing key 'repetitions'"):
        TherapyProgramme.from_toml(path)
