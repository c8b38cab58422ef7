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


def test_check_each_names_the_first_element_beyond_the_bound_its_value_and_the_limit():
    gain = Bound("proportional gain kp", "N m/rad", 0.0, 1e5)
    assert gain.check_each([90.0, 0.0, 1e5]).tolist() == [90.0, 0.0, 1e5]
    with pytest.raises(InvalidParameterError) as err:
        gain.check_each([1.0, 2e5, -1.0])  # the first bad element, in order
    assert (
        str(err.value)
        == "proportional gain kp[1] = 200000 N m/rad is beyond its physical bound (limit <= 100000 N m/rad)"
    )
    with pytest.raises(InvalidParameterError) as err:
        gain.check_each([1.0, 2.0, -1e9], "--kp", labels=("right hip", "right knee", "right ankle"))
    assert str(err.value) == "--kp (right ankle) = -1e+09 N m/rad is below its physical bound (limit >= 0 N m/rad)"
    rate = Bound("rate", "rep/min", 0.0, 60.0, open_lower=True)
    with pytest.raises(InvalidParameterError, match=r"^r\[0\] = 0 rep/min is below its physical bound \(limit > 0"):
        rate.check_each([0.0], "r")


@pytest.mark.parametrize(
    "values, size, message",
    [
        ([0.0, math.nan], None, "w[1] must be a finite number, got nan m"),
        ([-math.inf, 0.0], 2, "w[0] must be a finite number, got -inf m"),
        ([0.0, 0.0], 3, "w must have 3 components, got shape (2,)"),
        ([[0.0, 0.0, 0.0]], 3, "w must have 3 components, got shape (1, 3)"),
        (["a", 0.0, 0.0], 3, "w must be a vector of numbers, got ['a', 0.0, 0.0]"),
        ([1j, 0.0, 0.0], None, "w must be a vector of numbers, got [1j, 0.0, 0.0]"),
    ],
)
def test_check_each_refuses_what_is_not_a_vector_of_finite_numbers(values, size, message):
    with pytest.raises(InvalidParameterError) as err:
        Bound("length", "m", -1.0, 1.0).check_each(values, "w", size=size)
    assert str(err.value) == message


def test_check_each_takes_any_length_without_a_size_but_only_a_vector():
    b = Bound("x", "", -1.0, 1.0)
    assert b.check_each(np.zeros(7)).shape == (7,)
    assert b.check_each([]).shape == (0,)
    with pytest.raises(InvalidParameterError, match=r"^x must be a vector, got shape \(2, 2\)$"):
        b.check_each(np.zeros((2, 2)))
    with pytest.raises(InvalidParameterError, match=r"^x must be a vector, got shape \(\)$"):
        b.check_each(0.5)


def test_check_each_returns_a_float_array_and_agrees_with_check_element_by_element():
    given = np.array([0.25, -0.5, 1.0])
    b = Bound("x", "m", -1.0, 1.0, open_upper=True)
    assert b.check_each(given[:2]).dtype == float
    rng = np.random.default_rng(5)
    for _ in range(200):
        v = rng.uniform(-1.5, 1.5, 4)
        v[rng.integers(0, 4)] = rng.choice([math.nan, 1.0, -1.0, 0.0])
        try:
            expected = ("ok", [b.check(float(x), f"v[{k}]") for k, x in enumerate(v)])
        except InvalidParameterError as e:
            expected = ("error", str(e))
        try:
            got = ("ok", b.check_each(v, "v").tolist())
        except InvalidParameterError as e:
            got = ("error", str(e))
        assert got == expected
