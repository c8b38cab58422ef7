"""Stop reasons and injectable faults of the closed-loop supervisor."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from rehabkit.errors import InvalidParameterError

__all__ = ["StopReason", "FaultKind", "Fault", "parse_fault"]


class StopReason(enum.IntEnum):
    """Why the supervisor stopped a run (0: it did not)."""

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
        return self.name.lower().replace("_", "-")


class FaultKind(enum.StrEnum):
    ENCODER_DROPOUT = "encoder-dropout"  # the encoder of actuator 1 stops answering
    ACTUATOR_STALL = "actuator-stall"  # actuator 1 seizes: its carriage stops
    SENSOR_SPIKE = "sensor-spike"  # one absurd reading of encoder 1 (a 50 mm jump)


@dataclass(frozen=True)
class Fault:
    """A fault injected at ``time`` (s) on actuator/encoder ``channel`` (0 or 1)."""

    kind: FaultKind
    time: float
    channel: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time) and self.time >= 0):
            raise InvalidParameterError(f"fault time must be a finite number of seconds >= 0, got {self.time}")
        if self.channel not in (0, 1):
            raise InvalidParameterError(f"fault channel must be 0 or 1, got {self.channel}")


def parse_fault(text: str) -> Fault:
    """Parse ``KIND@SECONDS``, e.g. ``encoder-dropout@2.5``."""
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
