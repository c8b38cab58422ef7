"""A run's record: every signal of every tick, as columns looked up by name."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rehabkit.errors import InvalidParameterError
from rehabkit.sim.safety import StopCategory, StopReason

__all__ = ["SignalNames", "Record", "RecordedRun"]

_GROUPS = ("state", "measured", "command", "aux", "reference")


@dataclass(frozen=True)
class SignalNames:
    """The column names of a loop's signals: plant state, measurement, command, auxiliary, reference.

    Names are unique across the five groups (``q1`` is the true slider position, ``q1_encoder`` its
    reading, ``q1_ref`` its reference); SI units unless the name says otherwise. Their lengths fix
    the sizes of the loop's signals (:func:`rehabkit.sim.loop.make_loop`).

    Parameters
    ----------
    state, measured, command, aux, reference : tuple of str
        The names of each group's columns, in order.

    Raises
    ------
    InvalidParameterError
        A name appears twice.

    Examples
    --------
    >>> names = SignalNames(state=("q", "q_dot"), measured=("q_encoder",), command=("u",), aux=(),
    ...                     reference=("q_ref",))
    >>> names.locate("q_dot"), names.all()
    (('state', 1), ('q', 'q_dot', 'q_encoder', 'u', 'q_ref'))
    >>> SignalNames(state=("q",), measured=("q",), command=(), aux=(), reference=())
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: signal name 'q' appears twice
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
        """``(group, column)`` of the signal ``name``.

        Parameters
        ----------
        name : str
            A signal's name.

        Returns
        -------
        tuple of (str, int)
            The group (``"state"``, ``"measured"``, ``"command"``, ``"aux"`` or ``"reference"``) and
            the column in it.

        Raises
        ------
        KeyError
            There is no signal ``name``; the message lists the signals.
        """
        for group in _GROUPS:
            names = getattr(self, group)
            if name in names:
                return group, names.index(name)
        raise KeyError(f"no signal named {name!r}; the signals are {', '.join(self.all())}")

    def all(self) -> tuple[str, ...]:
        """Every name, group by group (state, measured, command, aux, reference).

        Returns
        -------
        tuple of str
        """
        return tuple(n for group in _GROUPS for n in getattr(self, group))


@dataclass(frozen=True)
class Record:
    """The recorded ticks of a run (SI): one row per tick, columns by name.

    ``record["q1"]`` is a column, ``record.columns("psi_x", "psi_y")`` an ``(n, 2)`` array. The five
    arrays ``state``, ``measured``, ``command``, ``aux`` and ``reference`` hold the columns in the
    order of :class:`SignalNames`; ``status`` is the sensor's status per tick.
    :meth:`rehabkit.sim.loop.Loop.record` builds it.

    Attributes
    ----------
    time : ndarray, shape (n,)
        The time of each tick (s).
    state, measured, command, aux, reference : ndarray, shape (n, ...)
        Each group's columns.
    status : ndarray of int, shape (n,)
        The sensor's status per tick (0: valid).
    names : SignalNames
        The columns' names.
    stop_reason : StopReason
        Why the supervisor stopped the run (``StopReason.NONE`` if it did not).
    stop_tick : int or None
        The tick of the stop, or None.
    dt : float
        The control period (s).
    stop_category : StopCategory or None
        How the drive was brought to rest: the stop's category, ``COMPLETION`` at the programme's end,
        or None if the record ends before either.
    halt_tick : int or None
        The tick at which the drive began coming to rest (the stop, or the programme's end).
    end_tick : int or None
        The programme's end: the rows from here on are the tail in which the drive came to rest (a record
        that stopped before it: its length).

    Examples
    --------
    >>> import numpy as np
    >>> names = SignalNames(state=("q",), measured=("q_encoder",), command=("u",), aux=(), reference=("q_ref",))
    >>> rec = Record(time=np.array([0.0, 0.1]), state=np.array([[0.0], [0.5]]), measured=np.array([[0.0], [0.4]]),
    ...              command=np.array([[1.0], [0.5]]), aux=np.zeros((2, 0)), reference=np.ones((2, 1)),
    ...              status=np.zeros(2, dtype=int), names=names, stop_reason=StopReason.NONE, stop_tick=None, dt=0.1)
    >>> len(rec), rec["q_encoder"].tolist(), rec.columns("q", "u").tolist()
    (2, [0.0, 0.4], [[0.0, 1.0], [0.5, 0.5]])
    >>> list(rec.as_columns())
    ['time', 'q', 'q_encoder', 'u', 'q_ref', 'sensor_status']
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
    stop_category: StopCategory | None = None
    halt_tick: int | None = None
    end_tick: int | None = None

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def __getitem__(self, name: str) -> NDArray:
        group, column = self.names.locate(name)
        return getattr(self, group)[:, column]

    def columns(self, *names: str) -> NDArray:
        """The named columns side by side, ``(n, len(names))``.

        Parameters
        ----------
        *names : str
            Signal names, of any groups.

        Returns
        -------
        ndarray, shape (n, len(names))

        Raises
        ------
        KeyError
            A name is not a signal.
        """
        return np.column_stack([self[n] for n in names]) if names else np.zeros((len(self), 0))

    @property
    def stop_time(self) -> float | None:
        """The time of the tick at which the supervisor stopped the run (s), or None."""
        return None if self.stop_tick is None else float(self.time[self.stop_tick])

    def as_columns(self) -> dict[str, NDArray]:
        """Every signal by name (``time`` first, ``sensor_status`` last), for writing a table.

        Returns
        -------
        dict of str to ndarray
            Columns of length n, in the order of :meth:`SignalNames.all`.
        """
        out = {"time": self.time}
        for name in self.names.all():
            out[name] = self[name]
        out["sensor_status"] = self.status
        return out


class RecordedRun:
    """The columns of a run's :class:`Record` as attributes, for the result types built around one.

    A subclass has a ``record`` attribute; its class docstring says what each array holds for its
    mechanism (the ankle's :class:`~rehabkit.mechanisms.ankle.closed_loop.ClosedLoopResult`, the
    biped's :class:`~rehabkit.mechanisms.biped.simulation.BipedRun`).

    Examples
    --------
    >>> import numpy as np
    >>> from dataclasses import dataclass
    >>> names = SignalNames(state=("x",), measured=("x_read",), command=("u",), aux=(), reference=("x_ref",))
    >>> column = np.zeros((3, 1))
    >>> record = Record(time=np.arange(3) * 0.1, state=column, measured=column, command=column,
    ...                 aux=np.zeros((3, 0)), reference=column, status=np.zeros(3, dtype=int), names=names,
    ...                 stop_reason=StopReason.NONE, stop_tick=None, dt=0.1)
    >>> @dataclass
    ... class Run(RecordedRun):
    ...     record: Record
    >>> Run(record).time.tolist(), Run(record).stop_time
    ([0.0, 0.1, 0.2], None)
    """

    record: Record

    @property
    def time(self) -> NDArray:
        """(n,): the time of each tick (s)."""
        return self.record.time

    @property
    def reference(self) -> NDArray:
        """(n, r): the reference rows."""
        return self.record.reference

    @property
    def state(self) -> NDArray:
        """(n, s): the plant's state."""
        return self.record.state

    @property
    def measured(self) -> NDArray:
        """(n, m): the sensor's readings."""
        return self.record.measured

    @property
    def command(self) -> NDArray:
        """(n, c): the commands."""
        return self.record.command

    @property
    def aux(self) -> NDArray:
        """(n, a): the auxiliary signals."""
        return self.record.aux

    @property
    def status(self) -> NDArray:
        """(n,): the sensor's status per tick (0: valid)."""
        return self.record.status

    @property
    def stop_reason(self) -> StopReason:
        """Why the supervisor stopped the run (``StopReason.NONE`` if it did not)."""
        return self.record.stop_reason

    @property
    def stop_time(self) -> float | None:
        """When the supervisor stopped the run (s), or None."""
        return self.record.stop_time
