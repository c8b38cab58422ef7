"""app.limits: the console's Field limits, derived from the library's bounds."""

import math

from rehabkit.app.limits import FIELD_LIMITS, limits
from rehabkit.mechanisms.ankle.geometry import LENGTH_BOUNDS, SLIDER_BOUND
from rehabkit.trajectories.therapy import PROGRAMME_BOUNDS


def test_the_slider_limit_is_the_consoles_travel_within_the_librarys_bound():
    assert FIELD_LIMITS["slider_mm"] == {"ge": -1000.0, "le": 1000.0}
    assert list(FIELD_LIMITS["slider_mm"]) == ["ge", "le"]
    assert SLIDER_BOUND.lower * 1e3 < -1000.0 and SLIDER_BOUND.upper * 1e3 > 1000.0  # the console is tighter


def test_limits_derived_from_bounds_keep_the_bounds_where_the_console_is_not_tighter():
    assert FIELD_LIMITS["length_mm"] == {"ge": LENGTH_BOUNDS["b"].lower * 1e3, "le": LENGTH_BOUNDS["b"].upper * 1e3}
    assert FIELD_LIMITS["amplitude_deg"] == {"ge": 0.0, "lt": PROGRAMME_BOUNDS["amplitude"].upper * 180.0 / math.pi}
    assert FIELD_LIMITS["repetitions"] == {"ge": 1.0, "le": 500}
    assert FIELD_LIMITS["pause_s"] == {"ge": 0.0, "le": 600.0}
    assert FIELD_LIMITS["session_duration_s"] == {"gt": 0.0, "le": 3600.0}
    assert FIELD_LIMITS["rate_rep_per_min"] == {"gt": 0.0, "le": 60.0}


def test_limits_returns_a_copy():
    got = limits("slider_mm")
    got["ge"] = 0.0
    assert FIELD_LIMITS["slider_mm"]["ge"] == -1000.0


def test_the_console_only_narrows_a_bound_and_its_own_limits_are_closed():
    from rehabkit.app.limits import _field
    from rehabkit.core.bounds import Bound

    b = Bound("x", "m", -4.0, 4.0, open_lower=True, open_upper=True)
    assert _field(b, 1e3) == {"gt": -4000.0, "lt": 4000.0}
    assert _field(b, 1e3, lower=-1000.0, upper=1000.0) == {"ge": -1000.0, "le": 1000.0}
    assert _field(b, 1e3, lower=-5000.0, upper=5000.0) == {"gt": -4000.0, "lt": 4000.0}  # never wider
    assert _field(b, lower=0.0) == {"ge": 0.0, "lt": 4.0}
