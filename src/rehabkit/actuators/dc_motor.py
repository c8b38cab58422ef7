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

from rehabkit.errors import InvalidParameterError

__all__ = ["ScrewActuator", "TABLE_6_1", "encoder_counts_per_metre"]


@dataclass(frozen=True)
class ScrewActuator:
    """Parameters of one linear actuator (SI).

    ``lead`` is the screw lead per revolution (8 mm); ``transmission`` selects
    ``p``: ``"physical"`` (L/2 pi) or ``"thesis"`` (p = lead, Table 6.1).
    Defaults not given by the thesis (spec I25) are documented assumptions:
    ``back_emf`` = 0.2154 V s/rad from the motor's free-running point
    (12 V - 0.3 A x 2.4 Ohm at 500 RPM), so that the simulated motor cannot run
    faster than its datasheet allows (with k_e = k_m = 0.1186 it would reach
    965 RPM at 12 V); no viscous friction; +-12 V supply.
    :data:`TABLE_6_1` is the thesis's set with the literal p and k_e = k_m.
    """

    carriage_mass: float = 0.2824474643  # m, Table 6.1
    armature_resistance: float = 2.4  # R_a, Table 6.1
    torque_constant: float = 0.1186  # k_m, Table 6.1 (output shaft)
    back_emf: float = 0.2154  # k_e, from the Pololu free-running point (spec I25)
    rotor_inertia: float = 0.0005  # J_m, Table 6.1 (output shaft)
    motor_friction: float = 0.0  # b_m, assumption
    guide_friction: float = 0.0  # b_q, assumption
    lead: float = 8e-3  # m/rev, ACME 8 mm with 4 starts of 2 mm
    transmission: Literal["physical", "thesis"] = "physical"
    voltage_limit: float = 12.0  # V, the motor's nominal voltage
    encoder_counts_per_rev: float = 1200.0  # 64 CPR x 18.75 at the output shaft

    def __post_init__(self) -> None:
        for key in ("carriage_mass", "armature_resistance", "torque_constant", "back_emf", "rotor_inertia", "lead",
                    "voltage_limit", "encoder_counts_per_rev"):  # fmt: skip
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidParameterError(f"actuator {key} must be positive and finite, got {v!r}")
        for key in ("motor_friction", "guide_friction"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidParameterError(f"actuator {key} must be >= 0 and finite, got {v!r}")
        if self.transmission not in ("physical", "thesis"):
            raise InvalidParameterError(f"transmission must be 'physical' or 'thesis', got {self.transmission!r}")

    @property
    def p(self) -> float:
        """Transmission constant of (6.6), m/rad."""
        return self.lead / (2.0 * math.pi) if self.transmission == "physical" else self.lead

    @property
    def j_eq(self) -> float:
        """``J_eq = J_m/p + m p`` (6.7)."""
        return self.rotor_inertia / self.p + self.carriage_mass * self.p

    @property
    def alpha(self) -> float:
        """``alpha = k_m k_e/(R_a p) + b_m/p + b_q p`` (6.7)."""
        p = self.p
        return (self.torque_constant * self.back_emf / (self.armature_resistance * p) + self.motor_friction / p
                + self.guide_friction * p)  # fmt: skip

    @property
    def beta(self) -> float:
        """``beta = k_m / R_a`` (6.7)."""
        return self.torque_constant / self.armature_resistance

    @property
    def input_gain(self) -> float:
        """``beta / J_eq``, the known input gain of (6.9) that the observer uses."""
        return self.beta / self.j_eq

    def with_(self, **changes) -> ScrewActuator:
        return replace(self, **changes)

    def acceleration(self, speed: ArrayLike, voltage: ArrayLike, load: ArrayLike) -> NDArray:
        """``q'' = -(alpha/J_eq) q' - (p/J_eq) xi + (beta/J_eq) u`` (6.8); ``load`` is xi (N)."""
        return (-self.alpha * np.asarray(speed, float) - self.p * np.asarray(load, float)
                + self.beta * np.asarray(voltage, float)) / self.j_eq  # fmt: skip

    def voltage_for(self, speed: ArrayLike, accel: ArrayLike, load: ArrayLike) -> NDArray:
        """Voltage that produces ``accel`` at ``speed`` against ``load`` (6.7 solved for u)."""
        return (self.j_eq * np.asarray(accel, float) + self.alpha * np.asarray(speed, float)
                + self.p * np.asarray(load, float)) / self.beta  # fmt: skip

    def current(self, speed: ArrayLike, voltage: ArrayLike) -> NDArray:
        """Armature current (6.4) with ``theta' = q'/p``."""
        return (
            np.asarray(voltage, float) - self.back_emf * np.asarray(speed, float) / self.p
        ) / self.armature_resistance

    def shaft_torque(self, speed: ArrayLike, accel: ArrayLike, voltage: ArrayLike) -> NDArray:
        """Torque delivered to the screw, eq. (6.32): ``(k_m/R_a) u - (J_m/p) q'' - (k_m k_e/(R_a p) + b_m/p) q'``."""
        p = self.p
        return (self.beta * np.asarray(voltage, float) - self.rotor_inertia / p * np.asarray(accel, float)
                - (self.torque_constant * self.back_emf / (self.armature_resistance * p) + self.motor_friction / p)
                * np.asarray(speed, float))  # fmt: skip


#: Table 6.1 with the thesis's literal p = 0.008 m and k_e = k_m (an ideal SI motor).
TABLE_6_1 = ScrewActuator(transmission="thesis", back_emf=0.1186)


def encoder_counts_per_metre(actuator: ScrewActuator) -> float:
    """Carriage encoder resolution: counts per output revolution / lead (150 counts/mm for the prototype)."""
    return actuator.encoder_counts_per_rev / actuator.lead
