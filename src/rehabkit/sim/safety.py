"""Stop reasons and injectable faults of the closed-loop supervisor."""

from __future__ import annotations

import enum
import re
from collections.abc import Iterable
from dataclasses import dataclass

from rehabkit.core.bounds import Bound, check_finite
from rehabkit.errors import InvalidParameterError

__all__ = ["StopReason", "StopCategory", "FaultKind", "Fault", "parse_fault", "check_faults", "FAULT_TIME_BOUND"]

FAULT_TIME_BOUND = Bound("fault time", "s", 0.0, 7200.0)
"""When a fault may be injected (s from the start of a run): in [0, 7200] s, the longest session a programme may
describe (:data:`rehabkit.trajectories.therapy.MAX_SESSION_S`); :func:`check_faults` narrows it to the length of
the run at hand."""

_SECONDS = re.compile(r"[+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
"""A plain decimal number of seconds (no sign but +, no nan/inf, no ``_`` separators)."""


class StopReason(enum.IntEnum):
    """Why the supervisor stopped a run (0: it did not).

    An ``IntEnum``, so that compiled supervisors return it as an integer. The limits behind each
    reason are the mechanism's (for the ankle robot, :class:`rehabkit.mechanisms.ankle.closed_loop.SupervisorLimits`
    and the table of ``docs/therapy.md``).

    Examples
    --------
    >>> StopReason(1), StopReason.TRACKING_ERROR.label
    (<StopReason.TRACKING_ERROR: 1>, 'tracking-error')
    """

    NONE = 0
    TRACKING_ERROR = 1
    VOLTAGE_SATURATED = 2
    NEAR_SINGULARITY = 3
    SENSOR_MISSING = 4
    SENSOR_ABSURD = 5
    POSE_UNSOLVABLE = 6
    JOINT_LIMIT = 7
    STATE_INVALID = 8
    EMERGENCY_STOP = 9
    ACTUATOR_STALLED = 10
    IMU_FAULT = 11
    POSE_DISAGREES = 12

    @property
    def label(self) -> str:
        """The reason as records, reports and the command line print it: ``"voltage-saturated"``, ``"none"``."""
        return self.name.lower().replace("_", "-")


class StopCategory(enum.IntEnum):
    """How a run is brought to rest: the stop categories of IEC 60204-1 (9.2.2), and the programme's end.

    * ``STOP_0``: an uncontrolled stop, power removed at once (on the ankle robot the H-bridges short the
      motors: dynamic braking through the armature resistance);
    * ``STOP_1``: a controlled stop, power kept to decelerate under closed loop on the signals still
      valid, and removed (the bridges braking) once at standstill;
    * ``STOP_2``: a controlled stop with power left on, the position held under control (a pause that
      can be resumed);
    * ``COMPLETION``: not a stop: the programme ended, and the drive settles at its last pose under
      control and then brakes, as a category-1 stop without a fault.

    Which cause gets which category is the mechanism's design (for the ankle robot, ``docs/safety.md``).

    Examples
    --------
    >>> StopCategory(1).label, StopCategory.COMPLETION.label
    ('category 1', 'completion')
    """

    STOP_0 = 0
    STOP_1 = 1
    STOP_2 = 2
    COMPLETION = 3

    @property
    def label(self) -> str:
        """``"category 0"`` ... ``"category 2"``, or ``"completion"``."""
        return "completion" if self is StopCategory.COMPLETION else f"category {int(self)}"


class FaultKind(enum.StrEnum):
    """The faults a simulated run can be given (``--inject-fault KIND@SECONDS``), to exercise the supervisor.

    Examples
    --------
    >>> FaultKind("sensor-spike"), [k.value for k in FaultKind]
    (<FaultKind.SENSOR_SPIKE: 'sensor-spike'>, ['encoder-dropout', 'actuator-stall', 'sensor-spike', 'emergency-stop',
    'coupling-slip', 'imu-stuck'])
    """

    ENCODER_DROPOUT = "encoder-dropout"  # the encoder of actuator 1 stops answering
    ACTUATOR_STALL = "actuator-stall"  # actuator 1 seizes: its carriage stops
    SENSOR_SPIKE = "sensor-spike"  # one absurd reading of encoder 1 (a 50 mm jump)
    EMERGENCY_STOP = "emergency-stop"  # the emergency-stop input is pressed (a category-1 stop)
    COUPLING_SLIP = "coupling-slip"  # encoder 1's coupling slips a quarter turn: it reads 2 mm off the carriage
    IMU_STUCK = "imu-stuck"  # the platform IMU's output registers freeze at their last values


@dataclass(frozen=True)
class Fault:
    """A fault injected at ``time`` (s) on actuator/encoder ``channel`` (0 or 1).

    Parameters
    ----------
    kind : FaultKind
        What goes wrong.
    time : float
        When (s from the start of the run, >= 0).
    channel : int
        Which actuator or encoder: 0 or 1.

    Raises
    ------
    InvalidParameterError
        An unknown kind, a ``time`` that is not finite or outside :data:`FAULT_TIME_BOUND`, or a ``channel``
        that is not 0 or 1.

    Examples
    --------
    >>> Fault(FaultKind.ACTUATOR_STALL, 1.5, channel=1)
    Fault(kind=<FaultKind.ACTUATOR_STALL: 'actuator-stall'>, time=1.5, channel=1)
    """

    kind: FaultKind
    time: float
    channel: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.kind, FaultKind):
            try:
                object.__setattr__(self, "kind", FaultKind(self.kind))
            except ValueError:
                raise InvalidParameterError(
                    f"fault kind must be one of {[k.value for k in FaultKind]}, got {self.kind!r}"
                ) from None
        object.__setattr__(self, "time", FAULT_TIME_BOUND.check(self.time))
        if isinstance(self.channel, bool) or self.channel not in (0, 1):
            raise InvalidParameterError(f"fault channel must be 0 or 1, got {self.channel!r}")


def parse_fault(text: str) -> Fault:
    """Parse ``KIND@SECONDS``, e.g. ``encoder-dropout@2.5``, into a fault on channel 0.

    Parameters
    ----------
    text : str
        A :class:`FaultKind` value, ``@`` and the time in seconds.

    Returns
    -------
    Fault

    Raises
    ------
    InvalidParameterError
        No ``@``, an unknown kind, or a time that is not a number of seconds >= 0.

    Examples
    --------
    >>> parse_fault("encoder-dropout@2.5")
    Fault(kind=<FaultKind.ENCODER_DROPOUT: 'encoder-dropout'>, time=2.5, channel=0)
    >>> parse_fault("brownout@1")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: fault kind must be one of ['encoder-dropout', 'actuator-stall',
    'sensor-spike', 'emergency-stop', 'coupling-slip', 'imu-stuck'], got 'brownout' (a fault is KIND@SECONDS)
    """
    kind, sep, when = str(text).partition("@")
    if not sep:
        raise InvalidParameterError(f"a fault is KIND@SECONDS, got {text!r}")
    try:
        fault_kind = FaultKind(kind.strip())
    except ValueError:
        raise InvalidParameterError(
            f"fault kind must be one of {[k.value for k in FaultKind]}, got {kind.strip()!r} (a fault is KIND@SECONDS)"
        ) from None
    if not _SECONDS.fullmatch(when.strip()):
        raise InvalidParameterError(f"fault time must be a number of seconds >= 0, got {when!r} in {text!r}")
    return Fault(fault_kind, FAULT_TIME_BOUND.check(float(when), "fault time"))


def check_faults(faults: Iterable[Fault], run_length: float) -> tuple[Fault, ...]:
    """The faults, each checked to fall within the run: ``0 <= time <= run_length`` (s).

    A fault after the end of a run would never be applied; it is refused with the run's length named.

    Parameters
    ----------
    faults : iterable of Fault
    run_length : float
        The length of the run (s), e.g. the last time of the reference.

    Returns
    -------
    tuple of Fault

    Raises
    ------
    InvalidParameterError
        A fault after the end of the run, or something that is not a :class:`Fault`.

    Examples
    --------
    >>> check_faults([parse_fault("encoder-dropout@1e9")], 37.5)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: fault time = 1e+09 s is beyond its physical bound (limit <= 7200 s)
    >>> check_faults([Fault(FaultKind.SENSOR_SPIKE, 40.0)], 37.5)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: fault sensor-spike@40 s is after the end of the session (session length
    37.5 s); it would never be applied (limit <= 37.5 s)
    """
    length = check_finite("session length", run_length, "s")
    out = []
    for fault in faults:
        if not isinstance(fault, Fault):
            raise InvalidParameterError(f"a fault must be a Fault (KIND@SECONDS), got {fault!r}")
        if fault.time > length:
            raise InvalidParameterError(
                f"fault {fault.kind.value}@{fault.time:g} s is after the end of the session (session length "
                f"{length:g} s); it would never be applied (limit <= {length:g} s)"
            )
        out.append(fault)
    return tuple(out)
