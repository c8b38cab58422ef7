"""Numbers written for people: the shortest decimal that reads back to the very same value."""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["shortest_text"]


def shortest_text(value: float, to_unit: Callable[[float], float], from_unit: Callable[[float], float]) -> str:
    """The shortest decimal, in a human unit, that converts back to ``value`` (SI) exactly.

    ``to_unit`` converts SI to the unit (e.g. ``math.degrees``), ``from_unit`` back (``math.radians``).
    ``math.radians(30.0)`` is written ``30.0``, not ``29.999999999999996``; a value the unit cannot
    represent more briefly keeps all its digits.

    Examples
    --------
    >>> shortest_text(math.radians(30.0), math.degrees, math.radians)
    '30.0'
    >>> shortest_text(0.206, lambda m: m * 1e3, lambda mm: mm * 1e-3)
    '206.0'
    """
    exact = to_unit(value)
    if not math.isfinite(exact):
        return repr(exact)
    for digits in range(1, 18):
        text = f"{exact:.{digits}g}"
        if from_unit(float(text)) == value:
            return repr(float(text))
    return repr(exact)
