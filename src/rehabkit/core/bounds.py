"""Physical bounds of parameters: one definition read by the library's validators, the CLI and the console.

A :class:`Bound` names a quantity, its SI unit and the closed or open interval a physical device can have. The
parameter objects check every field against their bounds where they are created, and the console's request models
derive their limits from the same objects (:meth:`Bound.scaled` gives the bound in a human unit), so that a value the
command line refuses is refused at the console's request too.

Examples
--------
>>> length = Bound("length 'e12'", "m", 1e-3, 2.0)
>>> length.check(0.1)
0.1
>>> length.check(1e-300)
Traceback (most recent call last):
...
rehabkit.errors.InvalidParameterError: length 'e12' = 1e-300 m is below its physical bound (limit >= 0.001 m)
>>> length.check(float("nan"))
Traceback (most recent call last):
...
rehabkit.errors.InvalidParameterError: length 'e12' must be a finite number, got nan m
>>> length.scaled(1e3, "mm").upper
2000.0
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rehabkit.errors import InvalidParameterError

__all__ = ["Bound", "check_finite"]


def _text(value: float) -> str:
    return f"{value:.6g}"


def check_finite(name: str, value: Any, unit: str = "") -> float:
    """``value`` as a float, refusing what is not a finite real number (bools included) with a message naming ``name``.

    Parameters
    ----------
    name : str
        The quantity, as a user knows it (``"rate"``, ``"length 'b'"``).
    value : Any
    unit : str
        Shown after the value in the message.

    Returns
    -------
    float

    Raises
    ------
    InvalidParameterError
        ``value`` is not a real number or is NaN or infinite.

    Examples
    --------
    >>> check_finite("rate", "5")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: rate must be a number, got '5'
    """
    suffix = f" {unit}" if unit else ""
    if isinstance(value, (bool, str, bytes)):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InvalidParameterError(f"{name} must be a finite number, got {v}{suffix}")
    return v


@dataclass(frozen=True)
class Bound:
    """The interval a physical quantity may take: ``lower <= value <= upper`` (``<`` where ``open_lower``/``upper``).

    Parameters
    ----------
    name : str
        The quantity as a user knows it, used in messages.
    unit : str
        Its unit (SI inside the library).
    lower, upper : float
        The limits.
    open_lower, open_upper : bool
        Whether the limit itself is excluded.

    Examples
    --------
    >>> rate = Bound("rate", "rep/min", 0.0, 60.0, open_lower=True)
    >>> rate.check(5), rate.contains(0.0), rate.field_limits()
    (5.0, False, {'gt': 0.0, 'le': 60.0})
    >>> rate.check(0.0)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: rate = 0 rep/min is below its physical bound (limit > 0 rep/min)
    """

    name: str
    unit: str
    lower: float
    upper: float
    open_lower: bool = False
    open_upper: bool = False

    def contains(self, value: Any) -> Any:
        """Whether the finite ``value`` lies within the bound (element-wise for a numpy array)."""
        above = value > self.lower if self.open_lower else value >= self.lower
        below = value < self.upper if self.open_upper else value <= self.upper
        return above & below

    def check(self, value: Any, name: str | None = None) -> float:
        """``value`` as a float if it is finite and within the bound; otherwise one clear error.

        Parameters
        ----------
        value : Any
        name : str, optional
            Overrides the bound's name in the message (e.g. the key of a file).

        Returns
        -------
        float

        Raises
        ------
        InvalidParameterError
            Not a number, not finite, or beyond a limit (the message names the quantity, its value and the limit).
        """
        label = self.name if name is None else name
        unit = f" {self.unit}" if self.unit else ""
        v = check_finite(label, value, self.unit)
        if not self.contains(v):
            if v < self.lower or (self.open_lower and v == self.lower):
                op = ">" if self.open_lower else ">="
                raise InvalidParameterError(
                    f"{label} = {_text(v)}{unit} is below its physical bound (limit {op} {_text(self.lower)}{unit})"
                )
            op = "<" if self.open_upper else "<="
            raise InvalidParameterError(
                f"{label} = {_text(v)}{unit} is beyond its physical bound (limit {op} {_text(self.upper)}{unit})"
            )
        return v

    def check_each(
        self, values: Any, name: str | None = None, size: int | None = None, labels: Sequence[str] | None = None
    ) -> NDArray:
        """``values`` as a float vector if every element is finite and within the bound; otherwise one clear error.

        The elements are checked in order; the first that is not finite or is beyond a limit raises the error that
        :meth:`check` raises for it, the element named ``name[k]`` (or ``name (labels[k])``).

        Parameters
        ----------
        values : array_like, shape (n,)
        name : str, optional
            The vector's name in the messages (default the bound's name).
        size : int, optional
            The number of elements the vector must have (default ``len(labels)``, or any).
        labels : sequence of str, optional
            The elements' names (e.g. the joints), used in the messages instead of their indices.

        Returns
        -------
        ndarray, shape (n,)
            ``numpy.asarray(values, dtype=float)`` (the input itself when it is a float array already).

        Raises
        ------
        InvalidParameterError
            Not a vector of numbers (of ``size`` elements), or an element not finite or beyond a limit (the message
            names the element, its value and the limit).

        Examples
        --------
        >>> offset = Bound("gyro offset", "rad/s", -4.0, 4.0)
        >>> offset.check_each([0.5, -0.25, 0.0], "offset", size=3).tolist()
        [0.5, -0.25, 0.0]
        >>> offset.check_each([0.5, 5.0, 0.0], "offset")
        Traceback (most recent call last):
        ...
        rehabkit.errors.InvalidParameterError: offset[1] = 5 rad/s is beyond its physical bound (limit <= 4 rad/s)
        >>> offset.check_each([0.5, -0.25], "offset", size=3)
        Traceback (most recent call last):
        ...
        rehabkit.errors.InvalidParameterError: offset must have 3 components, got shape (2,)
        >>> Bound("gain", "", 0.0, 1e5).check_each([90.0, -1.0], "kp", labels=("hip", "knee"))
        Traceback (most recent call last):
        ...
        rehabkit.errors.InvalidParameterError: kp (knee) = -1 is below its physical bound (limit >= 0)
        """
        label = self.name if name is None else name
        if size is None and labels is not None:
            size = len(labels)
        try:
            v = np.asarray(values, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise InvalidParameterError(f"{label} must be a vector of numbers, got {values!r}") from None
        if size is not None and v.shape != (size,):
            raise InvalidParameterError(f"{label} must have {size} components, got shape {v.shape}")
        if v.ndim != 1:
            raise InvalidParameterError(f"{label} must be a vector, got shape {v.shape}")
        with np.errstate(invalid="ignore"):
            bad = np.flatnonzero(~(np.isfinite(v) & self.contains(v)))
        if bad.size:
            k = int(bad[0])
            self.check(float(v[k]), f"{label}[{k}]" if labels is None else f"{label} ({labels[k]})")
        return v

    def scaled(self, factor: float, unit: str, name: str | None = None) -> Bound:
        """The same bound in another unit (``factor`` converts SI to it: 1e3 for m to mm)."""
        return replace(self, lower=self.lower * factor, upper=self.upper * factor, unit=unit,
                       name=self.name if name is None else name)  # fmt: skip

    def field_limits(self) -> dict[str, float]:
        """The bound as pydantic ``Field`` keywords (``ge``/``gt``, ``le``/``lt``)."""
        return {("gt" if self.open_lower else "ge"): self.lower, ("lt" if self.open_upper else "le"): self.upper}
