"""Power screws: torque to move a load and speed conversions (ankle thesis §5.3).

The torque to raise a load ``F`` with a screw of mean diameter ``d_m``, lead
``l``, friction coefficient ``f`` and half thread angle ``phi`` is Shigley's
(5.1):

    tau = (F d_m / 2) (l + pi f d_m sec(phi)) / (pi d_m - f l sec(phi))

The thesis gives neither ``d_m``, ``f`` nor ``phi``; the defaults of
:data:`ACME_8MM` are documented assumptions (spec §8.2): an ACME 8 mm screw with
4 starts of 2 mm pitch (lead 8 mm), ``d_m = d - p/2 = 7 mm``, 29 deg thread
(``phi = 14.5 deg``), ``f = 0.15`` (lubricated steel on bronze/polymer nut).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError

__all__ = ["LeadScrew", "ACME_8MM"]


@dataclass(frozen=True)
class LeadScrew:
    """A power screw (SI): ``lead`` per revolution, ``mean_diameter``, ``friction``, ``half_thread_angle``."""

    lead: float
    mean_diameter: float
    friction: float
    half_thread_angle: float
    name: str = "screw"

    def __post_init__(self) -> None:
        for key in ("lead", "mean_diameter"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise InvalidParameterError(f"screw {key} must be positive and finite, got {v} m")
        if not (math.isfinite(self.friction) and 0 <= self.friction < 1):
            raise InvalidParameterError(f"screw friction coefficient must be in [0, 1), got {self.friction}")
        if not (math.isfinite(self.half_thread_angle) and 0 <= self.half_thread_angle < math.pi / 2):
            raise InvalidParameterError(
                f"half thread angle must be in [0, 90) deg, got {math.degrees(self.half_thread_angle)} deg"
            )
        if math.pi * self.mean_diameter <= self.friction * self.lead / math.cos(self.half_thread_angle):
            raise InvalidParameterError("screw geometry and friction give a non-positive denominator in (5.1)")

    @property
    def radius_per_radian(self) -> float:
        """``L / 2 pi`` (m/rad): the physical transmission constant p of (6.6) (deviation D14)."""
        return self.lead / (2.0 * math.pi)

    def torque_to_move(self, force: ArrayLike) -> NDArray:
        """Torque (N m) to move an opposing axial load ``force`` (N), eq. (5.1), for either sign of load.

        The magnitude of the load enters (5.1); the sign of the torque follows the load.
        """
        f = np.asarray(force, dtype=float)
        sec = 1.0 / math.cos(self.half_thread_angle)
        dm, lead, mu = self.mean_diameter, self.lead, self.friction
        factor = (dm / 2.0) * (lead + math.pi * mu * dm * sec) / (math.pi * dm - mu * lead * sec)
        return factor * f

    def efficiency(self) -> float:
        """Raising efficiency ``F l / (2 pi tau)``."""
        return float(self.lead / (2.0 * math.pi * self.torque_to_move(1.0)))

    def rpm_from_speed(self, speed: ArrayLike) -> NDArray:
        """Screw speed in rev/min for a carriage speed (m/s): ``60 v / L`` (eq. 5.2 corrected, D15)."""
        return 60.0 * np.asarray(speed, dtype=float) / self.lead

    def angular_speed_from_speed(self, speed: ArrayLike) -> NDArray:
        """Screw speed in rad/s for a carriage speed (m/s): ``2 pi v / L``."""
        return 2.0 * math.pi * np.asarray(speed, dtype=float) / self.lead


#: The prototype's screw (thesis §5.3, Table 5.1) with the assumed d_m, f, phi.
ACME_8MM = LeadScrew(
    lead=8e-3, mean_diameter=7e-3, friction=0.15, half_thread_angle=math.radians(14.5), name="ACME 8 mm, 4 starts"
)
