"""Stop reasons and injectable faults of the closed-loop supervisor."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from rehabkit.errors import InvalidParameterError

__all__ = ["StopReason", "FaultKind", "Fault", "parse_fault"]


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

    @property
    def label(self) -> str:
        """The reason as records, reports and the command line print it: ``"voltage-saturated"``, ``"none"``."""
        return self.name.lower().replace("_", "-")


class FaultKind(enum.StrEnum):
    """The faults a simulated run can be given (``--inject-fault KIND@SECONDS``), to exercise the supervisor.

    Examples
    --------
    >>> FaultKind("sensor-spike"), [k.value for k in FaultKind]
    (<FaultKind.SENSOR_SPIKE: 'sensor-spike'>, ['encoder-dropout', 'actuator-stall', 'sensor-spike'])
    """

    ENCODER_DROPOUT = "encoder-dropout"  # the encoder of actuator 1 stops answering
    ACTUATOR_STALL = "actuator-stall"  # actuator 1 seizes: its carriage stops
    SENSOR_SPIKE = "sensor-spike"  # one absurd reading of encoder 1 (a 50 mm jump)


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
        ``time`` is negative or not finite, or ``channel`` is not 0 or 1.

    Examples
    --------
    >>> Fault(FaultKind.ACTUATOR_STALL, 1.5, channel=1)
    Fault(kind=<FaultKind.ACTUATOR_STALL: 'actuator-stall'>, time=1.5, channel=1)
    """

    kind: FaultKind
    time: float
    channel: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time) and self.time >= 0):
            raise InvalidParameterError(f"fault time must be a finite number of seconds >= 0, got {self.time}")
        if self.channel not in (0, 1):
            raise InvalidParameterError(f"fault channel must be 0 or 1, got {self.channel}")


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
    'sensor-spike'], got 'brownout'
    """
    kind, sep, when = str(text).partition("@")
    if not sep:
        raise InvalidParameterError(f"a fault is KIND@SECONDS, got {text!r}")
    try:
        fault_kind = FaultKind(kind.strip())
    except ValueError:
        raise InvalidParameterError(
            f"fault kind must be one of {[k.value for k in FaultKind]}, got {kind.strip()!r}"
        ) from None
    try:
        seconds = float(when)
    except ValueError:
        raise InvalidParameterError(f"fault time must be a number of seconds, got {when!r}") from None
    return Fault(fault_kind, seconds)
