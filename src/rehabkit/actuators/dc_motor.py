"""The screw-driven DC actuator of the ankle robot, eqs. (6.1)-(6.9) of the ankle thesis.

Carriage (6.1) ``m q'' = -b_q q' - xi + F_q``; armature (6.2) with ``L_a ~ 0``
(6.4) ``i = (u - k_e theta')/R_a``; rotor (6.3) ``J_m theta'' = -b_m theta' - tau_L
+ k_m i``; screw (6.6) ``theta = q / p``, ``tau_L = p F_q``. Together (6.7)-(6.8):

    J_eq q'' = -alpha q' + beta u - p xi,
    J_eq = J_m/p + m p,  alpha = k_m k_e/(R_a p) + b_m/p + b_q p,  beta = k_m/R_a

The transmission constant ``p`` is a switch (deviation D14): the thesis's
Table 6.1 uses ``p = 0.008``, the screw's lead per *revolution*, with theta in
radians; physically ``p = L/(2 pi) = 1.27324e-3 m/rad``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.actuators.lead_screw import ACME_8MM, LeadScrew
from rehabkit.core.bounds import Bound
from rehabkit.errors import InvalidParameterError

__all__ = ["ScrewActuator", "TABLE_6_1", "encoder_counts_per_metre", "SCREW_ACTUATOR_BOUNDS"]

SCREW_ACTUATOR_BOUNDS: dict[str, Bound] = {
    "carriage_mass": Bound("actuator carriage_mass", "kg", 0.0, 10.0, open_lower=True),
    "armature_resistance": Bound("actuator armature_resistance", "Ohm", 0.0, 1e4, open_lower=True),
    "torque_constant": Bound("actuator torque_constant", "N m/A", 0.0, 100.0, open_lower=True),
    "back_emf": Bound("actuator back_emf", "V s/rad", 0.0, 100.0, open_lower=True),
    "rotor_inertia": Bound("actuator rotor_inertia", "kg m^2", 0.0, 10.0, open_lower=True),
    "motor_friction": Bound("actuator motor_friction", "N m s/rad", 0.0, 100.0),
    "guide_friction": Bound("actuator guide_friction", "N s/m", 0.0, 1e4),
    "lead": Bound("actuator lead", "m/rev", 0.0, 0.1, open_lower=True),
    "voltage_limit": Bound("actuator voltage_limit", "V", 0.0, 1000.0, open_lower=True),
    "encoder_counts_per_rev": Bound("actuator encoder_counts_per_rev", "counts/rev", 0.0, 1e7, open_lower=True),
    "armature_inductance": Bound("actuator armature_inductance", "H", 0.0, 1.0),
    "no_load_current": Bound("actuator no_load_current", "A", 0.0, 100.0),
    "thread_friction": Bound("actuator thread_friction", "", 0.0, 1.0, open_upper=True),
    "screw_mean_diameter": Bound("actuator screw_mean_diameter", "m", 0.0, 0.2, open_lower=True),
}
"""The fields of :class:`ScrewActuator` (SI): carriage up to 10 kg, the motor's constants as
:data:`rehabkit.actuators.gearbox.MOTOR_BOUNDS`, guide friction up to 1e4 N s/m, lead up to 0.1 m/rev (the
prototype's is 8 mm), encoders up to 1e7 counts per output revolution, an armature inductance up to 1 H (0: the
thesis's L_a ~ 0), a no-load current up to 100 A, a thread friction coefficient in [0, 1) and a screw mean diameter
as :data:`rehabkit.actuators.lead_screw.SCREW_BOUNDS`."""


@dataclass(frozen=True)
class ScrewActuator:
    """Parameters of one linear actuator (SI), eqs. (6.1)-(6.9) of the ankle thesis.

    ``lead`` is the screw lead per revolution (8 mm); ``transmission`` selects
    ``p``: ``"physical"`` (L/2 pi) or ``"thesis"`` (p = lead, Table 6.1; deviation D14).
    Table 6.1 gives neither k_e, b_m, b_q nor the supply voltage; the defaults are documented
    assumptions (``docs/therapy.md``, "Actuators and sizing"):
    ``back_emf`` = 0.2154 V s/rad from the motor's free-running point
    (12 V - 0.3 A x 2.4 Ohm at 500 RPM), so that the simulated motor cannot run
    faster than its datasheet allows (with k_e = k_m = 0.1186 it would reach
    965 RPM at 12 V); no viscous friction; +-12 V supply.
    :data:`TABLE_6_1` is the thesis's set with the literal p and k_e = k_m.

    Parameters
    ----------
    carriage_mass : float
        ``m``, the carriage's moving mass (kg), Table 6.1.
    armature_resistance : float
        ``R_a`` (Ohm), Table 6.1.
    torque_constant : float
        ``k_m`` at the output shaft (N m/A), Table 6.1.
    back_emf : float
        ``k_e`` at the output shaft (V s/rad).
    rotor_inertia : float
        ``J_m`` at the output shaft (kg m^2), Table 6.1.
    motor_friction : float
        ``b_m``, the rotor's viscous friction (N m s/rad), >= 0.
    guide_friction : float
        ``b_q``, the carriage's viscous friction (N s/m), >= 0.
    lead : float
        The screw's lead per revolution (m): ACME 8 mm with 4 starts of 2 mm.
    transmission : {"physical", "thesis"}
        Which transmission constant ``p`` of (6.6) to use.
    voltage_limit : float
        The supply (V): commands are saturated at +-``voltage_limit``.
    encoder_counts_per_rev : float
        Encoder counts per output revolution (64 CPR x 18.75).
    armature_inductance : float
        ``L_a`` (H). Pololu does not publish it; 1 mH is a documented assumption for a 37 mm can motor of
        2.4 Ohm (electrical time constant 0.42 ms, ``docs/therapy.md``). 0 is the thesis's ``L_a ~ 0`` (6.4).
    no_load_current : float
        The datasheet's free-running current (A): the drive train's Coulomb friction is ``k_m i_0`` at the
        output shaft (0.0356 N m, 28 N at the carriage), the torque that current holds against at 500 RPM.
    thread_friction : float
        ``f`` of the screw-nut pair (Shigley's (5.1), :class:`~rehabkit.actuators.lead_screw.LeadScrew`):
        0.15 as :data:`~rehabkit.actuators.lead_screw.ACME_8MM`; it adds a friction proportional to the axial
        load, larger when the motor raises the load than when the load back-drives the screw.
    screw_mean_diameter : float
        ``d_m`` (m), 7 mm.

    Raises
    ------
    InvalidParameterError
        A parameter is not finite, not positive (frictions: negative), or ``transmission`` is unknown.

    Examples
    --------
    >>> act = ScrewActuator()
    >>> round(act.p, 9), round(act.j_eq, 4), round(act.input_gain, 4)
    (0.00127324, 0.3931, 0.1257)
    >>> round(TABLE_6_1.j_eq, 4), round(TABLE_6_1.input_gain, 4)  # the thesis's literal p = 0.008
    (0.0648, 0.7631)
    """

    carriage_mass: float = 0.2824474643  # m, Table 6.1
    armature_resistance: float = 2.4  # R_a, Table 6.1
    torque_constant: float = 0.1186  # k_m, Table 6.1 (output shaft)
    back_emf: float = 0.2154  # k_e, from the Pololu free-running point (not in Table 6.1)
    rotor_inertia: float = 0.0005  # J_m, Table 6.1 (output shaft)
    motor_friction: float = 0.0  # b_m, assumption
    guide_friction: float = 0.0  # b_q, assumption
    lead: float = 8e-3  # m/rev, ACME 8 mm with 4 starts of 2 mm
    transmission: Literal["physical", "thesis"] = "physical"
    voltage_limit: float = 12.0  # V, the motor's nominal voltage
    encoder_counts_per_rev: float = 1200.0  # 64 CPR x 18.75 at the output shaft
    armature_inductance: float = 1.0e-3  # L_a (H), assumption: not published for the Pololu 37D
    no_load_current: float = 0.3  # A, the Pololu 37D's free-running current: Coulomb friction k_m i_0
    thread_friction: float = 0.15  # f of the ACME screw and its nut, as ACME_8MM
    screw_mean_diameter: float = 7e-3  # d_m (m), as ACME_8MM

    def __post_init__(self) -> None:
        for key, bound in SCREW_ACTUATOR_BOUNDS.items():
            object.__setattr__(self, key, bound.check(getattr(self, key)))
        if self.transmission not in ("physical", "thesis"):
            raise InvalidParameterError(f"transmission must be 'physical' or 'thesis', got {self.transmission!r}")

    @property
    def p(self) -> float:
        """Transmission constant ``p`` of (6.6), m/rad: ``lead / 2 pi`` (physical) or ``lead`` (thesis)."""
        return self.lead / (2.0 * math.pi) if self.transmission == "physical" else self.lead

    @property
    def j_eq(self) -> float:
        """``J_eq = J_m/p + m p``, eq. (6.7) of the ankle thesis (kg m)."""
        return self.rotor_inertia / self.p + self.carriage_mass * self.p

    @property
    def alpha(self) -> float:
        """``alpha = k_m k_e/(R_a p) + b_m/p + b_q p``, eq. (6.7) of the ankle thesis (kg m/s)."""
        p = self.p
        return (self.torque_constant * self.back_emf / (self.armature_resistance * p) + self.motor_friction / p
                + self.guide_friction * p)  # fmt: skip

    @property
    def beta(self) -> float:
        """``beta = k_m / R_a``, eq. (6.7) of the ankle thesis (N m/V)."""
        return self.torque_constant / self.armature_resistance

    @property
    def input_gain(self) -> float:
        """``beta / J_eq`` (m/s^2 per V), the known input gain of eq. (6.9) of the ankle thesis (the observer's)."""
        return self.beta / self.j_eq

    @property
    def lead_screw(self) -> LeadScrew:
        """The power screw of this actuator: lead, mean diameter and thread friction, ACME's 29 deg thread."""
        return LeadScrew(self.lead, self.screw_mean_diameter, self.thread_friction, ACME_8MM.half_thread_angle)

    @property
    def friction_torque(self) -> float:
        """The drive train's Coulomb friction at the output shaft, ``k_m i_0`` (N m): 0.0356 N m for the prototype."""
        return self.torque_constant * self.no_load_current

    @property
    def raising_friction(self) -> float:
        """The screw's friction when the motor moves against the load, as a fraction of ``p |xi|``: ``1/eta - 1``.

        Examples
        --------
        >>> round(ScrewActuator().raising_friction, 4), round(ScrewActuator().lowering_friction, 4)
        (0.5111, 0.4565)
        """
        return 1.0 / self.lead_screw.efficiency() - 1.0

    @property
    def lowering_friction(self) -> float:
        """The screw's friction when the load drives the motion, as a fraction of ``p |xi|``: ``1 - eta_lowering``.

        At 1 or more the screw is self-locking.
        """
        return 1.0 - self.lead_screw.lowering_efficiency()

    def ideal(self) -> ScrewActuator:
        """This actuator as the thesis models it, (6.8): no armature inductance, no Coulomb or thread friction.

        Returns
        -------
        ScrewActuator

        Examples
        --------
        >>> ideal = ScrewActuator().ideal()
        >>> ideal.armature_inductance, ideal.friction_torque, ideal.raising_friction
        (0.0, 0.0, 0.0)
        """
        return replace(self, armature_inductance=0.0, no_load_current=0.0, thread_friction=0.0)

    def with_(self, **changes: object) -> ScrewActuator:
        """A copy with some parameters changed (validated again).

        Parameters
        ----------
        **changes
            Field names and their new values.

        Returns
        -------
        ScrewActuator

        Raises
        ------
        InvalidParameterError
            A new value is out of its domain.

        Examples
        --------
        >>> ScrewActuator().with_(transmission="thesis").p
        0.008
        """
        return replace(self, **changes)

    def acceleration(self, speed: ArrayLike, voltage: ArrayLike, load: ArrayLike) -> NDArray:
        """Carriage acceleration, eq. (6.8) of the ankle thesis: ``q'' = (-alpha q' - p xi + beta u) / J_eq``.

        Parameters
        ----------
        speed : array_like
            ``q'`` (m/s).
        voltage : array_like
            ``u`` (V).
        load : array_like
            ``xi``, the axial load opposing the carriage (N).

        Returns
        -------
        ndarray
            ``q''`` (m/s^2), the arguments broadcast together.

        Examples
        --------
        >>> round(float(ScrewActuator().acceleration(0.0, 12.0, 0.0)), 3)
        1.509
        """
        return (-self.alpha * np.asarray(speed, float) - self.p * np.asarray(load, float)
                + self.beta * np.asarray(voltage, float)) / self.j_eq  # fmt: skip

    def voltage_for(self, speed: ArrayLike, accel: ArrayLike, load: ArrayLike) -> NDArray:
        """Voltage that produces ``accel`` at ``speed`` against ``load``: eq. (6.7) of the ankle thesis solved for u.

        Parameters
        ----------
        speed, accel : array_like
            ``q'`` (m/s) and ``q''`` (m/s^2).
        load : array_like
            ``xi`` (N).

        Returns
        -------
        ndarray
            ``u`` (V), unsaturated.

        Examples
        --------
        Holding 100 N at rest:

        >>> round(float(ScrewActuator().voltage_for(0.0, 0.0, 100.0)), 4)
        2.5765
        """
        return (self.j_eq * np.asarray(accel, float) + self.alpha * np.asarray(speed, float)
                + self.p * np.asarray(load, float)) / self.beta  # fmt: skip

    def current(self, speed: ArrayLike, voltage: ArrayLike) -> NDArray:
        """Armature current, eq. (6.4) of the ankle thesis with ``theta' = q'/p``: ``(u - k_e q'/p) / R_a``.

        Parameters
        ----------
        speed : array_like
            ``q'`` (m/s).
        voltage : array_like
            ``u`` (V).

        Returns
        -------
        ndarray
            The current (A).

        Examples
        --------
        Stalled, and at the motor's free speed of 500 RPM (its datasheet's 0.3 A):

        >>> act = ScrewActuator()
        >>> round(float(act.current(0.0, 12.0)), 4), round(float(act.current(500 * act.lead / 60, 12.0)), 4)
        (5.0, 0.3007)
        """
        return (
            np.asarray(voltage, float) - self.back_emf * np.asarray(speed, float) / self.p
        ) / self.armature_resistance

    def shaft_torque(self, speed: ArrayLike, accel: ArrayLike, voltage: ArrayLike) -> NDArray:
        """Torque delivered to the screw, eq. (6.32) of the ankle thesis.

        ``tau_L = (k_m/R_a) u - (J_m/p) q'' - (k_m k_e/(R_a p) + b_m/p) q'``.

        Parameters
        ----------
        speed, accel : array_like
            ``q'`` (m/s) and ``q''`` (m/s^2).
        voltage : array_like
            ``u`` (V).

        Returns
        -------
        ndarray
            ``tau_L`` (N m).

        Examples
        --------
        >>> round(float(ScrewActuator().shaft_torque(0.0, 0.0, 12.0)), 4)  # the stall torque
        0.593
        """
        p = self.p
        return (self.beta * np.asarray(voltage, float) - self.rotor_inertia / p * np.asarray(accel, float)
                - (self.torque_constant * self.back_emf / (self.armature_resistance * p) + self.motor_friction / p)
                * np.asarray(speed, float))  # fmt: skip


TABLE_6_1 = ScrewActuator(transmission="thesis", back_emf=0.1186)
"""Table 6.1 of the ankle thesis with its literal p = 0.008 m and k_e = k_m (an ideal SI motor)."""


def encoder_counts_per_metre(actuator: ScrewActuator) -> float:
    """Carriage encoder resolution: counts per output revolution / lead (150 counts/mm for the prototype).

    Parameters
    ----------
    actuator : ScrewActuator

    Returns
    -------
    float
        Counts per metre of carriage travel.

    Examples
    --------
    >>> encoder_counts_per_metre(ScrewActuator())
    150000.0
    """
    return actuator.encoder_counts_per_rev / actuator.lead
