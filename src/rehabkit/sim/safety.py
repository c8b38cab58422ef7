"""Stop reasons and injectable faults of the closed-loop supervisor."""

from __future__ import annotations

import enum
import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from rehabkit.core.bounds import Bound, check_finite
from rehabkit.errors import InvalidParameterError

__all__ = [
    "StopReason",
    "StopCategory",
    "SoftLimit",
    "check_limit_pair",
    "FaultKind",
    "Fault",
    "parse_fault",
    "parse_timed",
    "check_faults",
    "FAULT_TIME_BOUND",
]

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
    SPEED_LIMIT = 13
    INTERACTION_LOAD = 14
    OPERATOR_STOP = 15
    DEVICE_LOST = 16
    DEADLINE_MISSED = 17
    DEVICE_FAULT = 18
    INTERACTION_TORQUE = 19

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


class SoftLimit(enum.IntEnum):
    """The supervised quantities that have a soft band inside their hard limit; the bit ``1 << value`` of a mask.

    Inside its soft band a quantity slows the programme and is warned about; beyond its hard limit it stops
    the run (``docs/safety.md``, "Soft and hard limits").

    Examples
    --------
    >>> SoftLimit.SPEED.label, SoftLimit.SPEED.bit, SoftLimit.from_mask(0b10001)
    ('speed', 2, [<SoftLimit.RANGE_OF_MOTION: 0>, <SoftLimit.INTERACTION_LOAD: 4>])
    """

    RANGE_OF_MOTION = 0
    SPEED = 1
    TRACKING_ERROR = 2
    VOLTAGE = 3
    INTERACTION_LOAD = 4
    INTERACTION_TORQUE = 5

    @property
    def label(self) -> str:
        """The quantity as metrics and reports print it: ``"range-of-motion"``, ``"speed"``."""
        return self.name.lower().replace("_", "-")

    @property
    def bit(self) -> int:
        """This limit's bit in a mask of active soft bands."""
        return 1 << int(self)

    @classmethod
    def from_mask(cls, mask: int) -> list[SoftLimit]:
        """The limits whose bits are set in ``mask``, in order."""
        return [limit for limit in cls if int(mask) & limit.bit]


def check_limit_pair(
    name: str, unit: str, hard: Any, soft: Any, *, scale: float = 1.0, soft_is_margin: bool = False
) -> tuple[float, float | None]:
    """A hard limit and its optional soft band, validated: both positive and finite, the soft one strictly inside.

    Parameters
    ----------
    name : str
        The quantity, as a user knows it (``"speed"``).
    unit : str
        The unit in which the message shows the values.
    hard : float
        The hard limit (SI).
    soft : float or None
        The soft band's edge (SI; None: no soft band): below ``hard``; with ``soft_is_margin``, a margin
        inside ``hard`` (``0 < soft < hard``: the band begins at ``hard - soft``).
    scale : float
        SI to ``unit`` (1e3 for mm from m).
    soft_is_margin : bool
        Whether ``soft`` is a margin inside the hard limit rather than the band's edge.

    Returns
    -------
    tuple
        ``(hard, soft)`` as floats (``soft`` None when disabled).

    Raises
    ------
    InvalidParameterError
        One line naming the quantity, the value and the limit it breaks.

    Examples
    --------
    >>> check_limit_pair("speed", "mm/s", 0.1, 0.08, scale=1e3)
    (0.1, 0.08)
    >>> check_limit_pair("speed", "mm/s", 0.1, 0.12, scale=1e3)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: soft speed limit = 120 mm/s is not inside its hard limit (limit < 100 mm/s)
    """
    h = check_finite(f"hard {name} limit", hard, unit)
    if not h > 0.0:
        raise InvalidParameterError(f"hard {name} limit = {h * scale:.6g} {unit} must be positive (limit > 0 {unit})")
    if soft is None:
        return h, None
    what = f"soft {name} margin" if soft_is_margin else f"soft {name} limit"
    v = check_finite(what, soft, unit)
    if not v > 0.0:
        raise InvalidParameterError(f"{what} = {v * scale:.6g} {unit} must be positive (limit > 0 {unit})")
    if not v < h:
        where = "narrower than" if soft_is_margin else "inside"
        raise InvalidParameterError(
            f"{what} = {v * scale:.6g} {unit} is not {where} its hard limit (limit < {h * scale:.6g} {unit})"
        )
    return h, v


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
    fault_kind, when = parse_timed(text, FaultKind, "fault")
    return Fault(fault_kind, when)


def parse_timed(text: str, kinds: type[enum.Enum], what: str) -> tuple[enum.Enum, float]:
    """``KIND@SECONDS`` into the member of ``kinds`` named ``KIND`` and the time (s, checked by
    :data:`FAULT_TIME_BOUND`); ``what`` names the thing in the error (``"fault"``, ``"device fault"``).

    Raises
    ------
    InvalidParameterError
        No ``@``, an unknown kind, or a time that is not a number of seconds in the bound.

    Examples
    --------
    >>> parse_timed("imu-stuck@0.5", FaultKind, "fault")
    (<FaultKind.IMU_STUCK: 'imu-stuck'>, 0.5)
    """
    kind, sep, when = str(text).partition("@")
    if not sep:
        raise InvalidParameterError(f"a {what} is KIND@SECONDS, got {text!r}")
    try:
        member = kinds(kind.strip())
    except ValueError:
        raise InvalidParameterError(
            f"{what} kind must be one of {[k.value for k in kinds]}, got {kind.strip()!r} (a {what} is KIND@SECONDS)"
        ) from None
    if not _SECONDS.fullmatch(when.strip()):
        raise InvalidParameterError(f"{what} time must be a number of seconds >= 0, got {when!r} in {text!r}")
    return member, FAULT_TIME_BOUND.check(float(when), f"{what} time")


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
