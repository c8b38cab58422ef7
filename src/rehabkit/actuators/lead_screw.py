"""Power screws: torque to move a load and speed conversions (ankle thesis §5.3).

The torque to raise a load ``F`` with a screw of mean diameter ``d_m``, lead
``l``, friction coefficient ``f`` and half thread angle ``phi`` is Shigley's
(5.1):

    tau = (F d_m / 2) (l + pi f d_m sec(phi)) / (pi d_m - f l sec(phi))

The thesis gives neither ``d_m``, ``f`` nor ``phi``; the defaults of
:data:`ACME_8MM` are documented assumptions (``docs/therapy.md``): an ACME 8 mm screw with
4 starts of 2 mm pitch (lead 8 mm), ``d_m = d - p/2 = 7 mm``, 29 deg thread
(``phi = 14.5 deg``), ``f = 0.15`` (lubricated steel on bronze/polymer nut).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.errors import InvalidParameterError

__all__ = ["LeadScrew", "ACME_8MM", "SCREW_BOUNDS"]

SCREW_BOUNDS: dict[str, Bound] = {
    "lead": Bound("screw lead", "m", 0.0, 0.1, open_lower=True),
    "mean_diameter": Bound("screw mean_diameter", "m", 0.0, 0.2, open_lower=True),
    "friction": Bound("screw friction coefficient", "", 0.0, 1.0, open_upper=True),
}
"""The fields of :class:`LeadScrew` (SI): lead in (0, 0.1] m, mean diameter in (0, 0.2] m (ten and twenty-five
times the prototype's 8 mm screw), friction coefficient in [0, 1)."""


@dataclass(frozen=True)
class LeadScrew:
    """A power screw (SI): ``lead`` per revolution, ``mean_diameter``, ``friction``, ``half_thread_angle``.

    Parameters
    ----------
    lead : float
        ``l``, the advance per revolution (m): pitch times the number of starts.
    mean_diameter : float
        ``d_m`` (m).
    friction : float
        ``f``, the screw-nut friction coefficient, in [0, 1).
    half_thread_angle : float
        ``phi`` (rad), half the thread angle (14.5 deg for ACME), in [0, 90) deg.
    name : str
        A label.

    Raises
    ------
    InvalidParameterError
        A value out of its domain, or a geometry for which (5.1) has no positive denominator
        (the screw locks).

    Examples
    --------
    >>> screw = LeadScrew(lead=8e-3, mean_diameter=7e-3, friction=0.15, half_thread_angle=np.radians(14.5))
    >>> round(float(screw.torque_to_move(315.0)), 4), round(screw.efficiency(), 4)
    (0.606, 0.6618)
    """

    lead: float
    mean_diameter: float
    friction: float
    half_thread_angle: float
    name: str = "screw"

    def __post_init__(self) -> None:
        for key, bound in SCREW_BOUNDS.items():
            object.__setattr__(self, key, bound.check(getattr(self, key)))
        if not (math.isfinite(self.half_thread_angle) and 0 <= self.half_thread_angle < math.pi / 2):
            raise InvalidParameterError(
                f"half thread angle must be in [0, 90) deg, got {math.degrees(self.half_thread_angle)} deg"
            )
        if math.pi * self.mean_diameter <= self.friction * self.lead / math.cos(self.half_thread_angle):
            raise InvalidParameterError("screw geometry and friction give a non-positive denominator in (5.1)")

    @property
    def radius_per_radian(self) -> float:
        """``L / 2 pi`` (m/rad): the physical transmission constant p of (6.6) of the ankle thesis (deviation D14)."""
        return self.lead / (2.0 * math.pi)

    def torque_to_move(self, force: ArrayLike) -> NDArray:
        """Torque (N m) to move an opposing axial load ``force`` (N), eq. (5.1) of the ankle thesis, for either sign.

        The magnitude of the load enters (5.1); the sign of the torque follows the load.

        Parameters
        ----------
        force : array_like
            ``F``, the axial load opposing the motion (N).

        Returns
        -------
        ndarray
            ``tau = (F d_m / 2) (l + pi f d_m sec phi) / (pi d_m - f l sec phi)`` (N m).

        Examples
        --------
        The thesis's 315 N peak rod force and its ~70 N in flexion, with the assumed ACME 8 mm screw:

        >>> ACME_8MM.torque_to_move([315.0, -70.0]).round(4).tolist()
        [0.606, -0.1347]
        """
        f = np.asarray(force, dtype=float)
        sec = 1.0 / math.cos(self.half_thread_angle)
        dm, lead, mu = self.mean_diameter, self.lead, self.friction
        factor = (dm / 2.0) * (lead + math.pi * mu * dm * sec) / (math.pi * dm - mu * lead * sec)
        return factor * f

    def efficiency(self) -> float:
        """Raising efficiency ``F l / (2 pi tau)`` (dimensionless, < 1).

        Returns
        -------
        float

        Examples
        --------
        >>> round(ACME_8MM.efficiency(), 4)
        0.6618
        """
        return float(self.lead / (2.0 * math.pi * self.torque_to_move(1.0)))

    def lowering_efficiency(self) -> float:
        """Back-driving efficiency: the torque an axial load ``F`` drives the screw with, over ``F l / (2 pi)``.

        Shigley's torque to lower a load, ``tau_L = (F d_m / 2) (pi f d_m sec phi - l) / (pi d_m + f l sec phi)``,
        is negative when the load drives the screw by itself; the efficiency is ``-2 pi tau_L / (F l)``. At or below
        zero the screw is self-locking: no load back-drives it.

        Returns
        -------
        float

        Examples
        --------
        The prototype's screw (lead angle 20 deg, friction angle 8.8 deg) is back-drivable:

        >>> round(ACME_8MM.lowering_efficiency(), 4)
        0.5435
        """
        sec = 1.0 / math.cos(self.half_thread_angle)
        dm, lead, mu = self.mean_diameter, self.lead, self.friction
        tau = (dm / 2.0) * (math.pi * mu * dm * sec - lead) / (math.pi * dm + mu * lead * sec)
        return float(-2.0 * math.pi * tau / lead)

    def rpm_from_speed(self, speed: ArrayLike) -> NDArray:
        """Screw speed (rev/min) for a carriage speed (m/s): ``60 v / L``, eq. (5.2) of the ankle thesis fixed (D15).

        Parameters
        ----------
        speed : array_like
            Carriage speed ``v`` (m/s).

        Returns
        -------
        ndarray
            rev/min.

        Examples
        --------
        The physical flexion test's peak of 41.1 mm/s:

        >>> round(float(ACME_8MM.rpm_from_speed(0.0411)), 2)
        308.25
        """
        return 60.0 * np.asarray(speed, dtype=float) / self.lead

    def angular_speed_from_speed(self, speed: ArrayLike) -> NDArray:
        """Screw speed in rad/s for a carriage speed (m/s): ``2 pi v / L`` (deviation D15).

        Parameters
        ----------
        speed : array_like
            Carriage speed ``v`` (m/s).

        Returns
        -------
        ndarray
            rad/s.

        Examples
        --------
        >>> round(float(ACME_8MM.angular_speed_from_speed(0.0411)), 4)
        32.2799
        """
        return 2.0 * math.pi * np.asarray(speed, dtype=float) / self.lead


ACME_8MM = LeadScrew(
    lead=8e-3, mean_diameter=7e-3, friction=0.15, half_thread_angle=math.radians(14.5), name="ACME 8 mm, 4 starts"
)
"""The prototype's screw (ankle thesis §5.3, Table 5.1) with the assumed d_m, f, phi."""
