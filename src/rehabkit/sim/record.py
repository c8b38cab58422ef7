"""A run's record: every signal of every tick, as columns looked up by name."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rehabkit.errors import InvalidParameterError
from rehabkit.sim.safety import StopReason

__all__ = ["SignalNames", "Record"]

_GROUPS = ("state", "measured", "command", "aux", "reference")


@dataclass(frozen=True)
class SignalNames:
    """The column names of a loop's signals: plant state, measurement, command, auxiliary, reference.

    Names are unique across the five groups (``q1`` is the true slider position, ``q1_encoder`` its
    reading, ``q1_ref`` its reference); SI units unless the name says otherwise.
    """

    state: tuple[str, ...]
    measured: tuple[str, ...]
    command: tuple[str, ...]
    aux: tuple[str, ...]
    reference: tuple[str, ...]

    def __post_init__(self) -> None:
        seen: set[str] = set()
        for group in _GROUPS:
            for name in getattr(self, group):
                if name in seen:
                    raise InvalidParameterError(f"signal name {name!r} appears twice")
                seen.add(name)

    def locate(self, name: str) -> tuple[str, int]:
        """``(group, column)`` of the signal ``name``."""
        for group in _GROUPS:
            names = getattr(self, group)
            if name in names:
                return group, names.index(name)
        raise KeyError(f"no signal named {name!r}; the signals are {', '.join(self.all())}")

    def all(self) -> tuple[str, ...]:
        """Every name, group by group."""
        return tuple(n for group in _GROUPS for n in getattr(self, group))


@dataclass(frozen=True)
class Record:
    """The recorded ticks of a run (SI): one row per tick, columns by name.

    ``record["q1"]`` is a column, ``record.columns("psi_x", "psi_y")`` an ``(n, 2)`` array. The five
    arrays ``state``, ``measured``, ``command``, ``aux`` and ``reference`` hold the columns in the
    order of :class:`SignalNames`; ``status`` is the sensor's status per tick.
    """

    time: NDArray
    state: NDArray
    measured: NDArray
    command: NDArray
    aux: NDArray
    reference: NDArray
    status: NDArray
    names: SignalNames
    stop_reason: StopReason
    stop_tick: int | None
    dt: float

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def __getitem__(self, name: str) -> NDArray:
        group, column = self.names.locate(name)
        return getattr(self, group)[:, column]

    def columns(self, *names: str) -> NDArray:
        """The named columns side by side, ``(n, len(names))``."""
        return np.column_stack([self[n] for n in names]) if names else np.zeros((len(self), 0))

    @property
    def stop_time(self) -> float | None:
        """The time of the tick at which the supervisor stopped the run (s), or None."""
        return None if self.stop_tick is None else float(self.time[self.stop_tick])

    def as_columns(self) -> dict[str, NDArray]:
        """Every signal by name (``time`` first), for writing a table."""
        out = {"time": self.time}
        for name in self.names.all():
            out[name] = self[name]
        out["sensor_status"] = self.status
        return out
