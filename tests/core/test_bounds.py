"""core.bounds: one Bound type whose messages name the quantity, its value and the limit."""

import math

import numpy as np
import pytest

from rehabkit.core.bounds import Bound, check_finite
from rehabkit.errors import InvalidParameterError


def test_check_names_quantity_value_and_limit():
    length = Bound("length 'e12'", "m", 1e-3, 2.0)
    assert length.check(0.1) == 0.1
    with pytest.raises(InvalidParameterError) as err:
        length.check(1e-300)
    assert str(err.value) == "length 'e12' = 1e-300 m is below its physical bound (limit >= 0.001 m)"
    with pytest.raises(InvalidParameterError) as err:
        length.check(1e308, "e12_mm")
    assert str(err.value) == "e12_mm = 1e+308 m is beyond its physical bound (limit <= 2 m)"


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, True, "5", None, [1.0]])
def test_non_numbers_and_non_finite_values_are_refused(value):
    with pytest.raises(InvalidParameterError, match="rate must be a (finite )?number"):
        Bound("rate", "rep/min", 0.0, 60.0, open_lower=True).check(value)
    with pytest.raises(InvalidParameterError, match="rate must be a"):
        check_finite("rate", value)


def test_open_limits_exclude_the_limit_itself():
    rate = Bound("rate", "rep/min", 0.0, 60.0, open_lower=True)
    with pytest.raises(InvalidParameterError, match=r"rate = 0 rep/min is below its physical bound \(limit > 0"):
        rate.check(0.0)
    assert rate.check(60.0) == 60.0
    angle = Bound("angle", "rad", -1.0, 1.0, open_upper=True)
    with pytest.raises(InvalidParameterError, match=r"limit < 1 rad"):
        angle.check(1.0)


def test_contains_is_element_wise_and_scaled_keeps_the_interval():
    b = Bound("angle", "rad", -math.pi / 2, math.pi / 2, open_lower=True, open_upper=True)
    assert b.contains(np.array([-2.0, 0.0, 1.5, math.pi / 2])).tolist() == [False, True, True, False]
    deg = b.scaled(180 / math.pi, "deg")
    assert deg.unit == "deg" and deg.upper == pytest.approx(90.0) and deg.open_upper
    assert b.field_limits() == {"gt": -math.pi / 2, "lt": math.pi / 2}
    assert Bound("x", "m", 0.0, 1.0).field_limits() == {"ge": 0.0, "le": 1.0}
