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
    >>> to_mm, from_mm = (lambda m: m * 1e3), (lambda mm: mm * 1e-3)
    >>> shortest_text(from_mm(206.0), to_mm, from_mm)  # 206 mm is 0.20600000000000002 m
    '206.0'
    >>> shortest_text(0.206, to_mm, from_mm)  # no shorter number of mm gives 0.206 m exactly
    '205.99999999999997'
    """
    exact = to_unit(value)
    if not math.isfinite(exact):
        return repr(exact)
    # the conversion is rounded: when to_unit(value) itself does not convert back, a float a few ulps away may
    # (e.g. 0.11652529557779999 m is 116.52529557779998 mm, not 116.5252955778); nearest candidates first
    candidates, below, above = [exact], exact, exact
    for _ in range(_NEIGHBOURS):
        below, above = math.nextafter(below, -math.inf), math.nextafter(above, math.inf)
        candidates += [below, above]
    for digits in range(1, 18):
        for candidate in candidates:
            text = f"{candidate:.{digits}g}"
            if from_unit(float(text)) == value:
                return repr(float(text))
    return repr(exact)  # no number in that unit converts back exactly: the nearest one


#: How many floats on each side of ``to_unit(value)`` :func:`shortest_text` tries (a rounded product or
#: quotient is within a few ulps of the exact one).
_NEIGHBOURS = 4
