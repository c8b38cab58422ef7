"""Gear-reduced permanent-magnet DC motors driving revolute joints (biped thesis §2.2.3, App. B).

Armature control with the inductance neglected (B.38) and linear viscous rotor
friction (B.40). With the gear ratio ``r`` (motor angle ``q_m = r q``, B.28) and
the load-side joint torque ``tau``, one motor obeys (B.41) = (2.27):

    J_m q'' + (f_m + K_a K_b / R_a) q' + tau / r^2 = K_a / (r R_a) v,

so the joint sees (2.33)/(2.35), per joint,

    (M(q) + r^2 J_m) q'' + C q' + g + r^2 (f_m + K_a K_b/R_a) q' = r K_a / R_a v:

the reflected rotor inertia ``r^2 J_m``, the reflected damping ``r^2 B`` and the
input gain ``r K_a / R_a`` (N m per volt). :class:`GearedJoint` gives both uses
of the model in the thesis (§4.3.3, §5.2.1): the motor signals that a joint
motion and torque need (option M1, "supplementary" outputs) and the voltage
that makes the motor deliver a commanded torque (option M2, an actuated
plant).

The gear ratios are not in the thesis; the defaults of the biped (hip 10, knee 50, ankle
20) are placeholders, documented in ``docs/biped.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.errors import InvalidParameterError

__all__ = ["DCMotor", "GearedJoint", "MotorSignals", "MOTOR_BOUNDS", "GEAR_RATIO_BOUND"]

MOTOR_BOUNDS: dict[str, Bound] = {
    "voltage_limit": Bound("voltage_limit", "V", 0.0, 1000.0, open_lower=True),
    "torque_constant": Bound("torque_constant", "N m/A", 0.0, 100.0, open_lower=True),
    "back_emf_constant": Bound("back_emf_constant", "V s/rad", 0.0, 100.0, open_lower=True),
    "resistance": Bound("resistance", "Ohm", 0.0, 1e4, open_lower=True),
    "inductance": Bound("inductance", "H", 0.0, 10.0),
    "rotor_inertia": Bound("rotor_inertia", "kg m^2", 0.0, 10.0, open_lower=True),
    "viscous_friction": Bound("viscous_friction", "N m s/rad", 0.0, 100.0),
    "continuous_current": Bound("continuous_current", "A", 0.0, 1000.0, open_lower=True),
    "peak_current": Bound("peak_current", "A", 0.0, 5000.0, open_lower=True),
}
"""The fields of :class:`DCMotor` (SI): supply up to 1 kV, torque and back-EMF constants up to 100 N m/A and
V s/rad, resistance up to 10 kOhm, inductance up to 10 H, rotor inertia up to 10 kg m^2, viscous friction up to
100 N m s/rad, continuous current up to 1 kA, peak current up to 5 kA.

The catalogue's motors range from a 24-V, 0.05 N m/A, 14 g cm^2 Crouzet to a 96-V, 200-A, 268 kg cm^2 Motenergy;
each bound is at least ten times the largest of them, and beyond them a "motor" is a machine no rehabilitation
device carries.
"""

GEAR_RATIO_BOUND = Bound("gear ratio", "", 1.0, 1e4)
"""A gearbox's reduction (motor turns per joint turn): in [1, 10000] (the biped's are 19 to 100)."""


@dataclass(frozen=True)
class DCMotor:
    """An armature-controlled permanent-magnet DC motor's datasheet constants (SI, motor side), biped thesis App. B.

    ``viscous_friction`` f_m (N m s/rad) is rarely on a datasheet; the catalog
    estimates it from the no-load current, ``K_t I_nl / omega_nl`` (the friction that explains the
    no-load current at the no-load speed).

    Parameters
    ----------
    name : str
        The product.
    voltage_limit : float
        The largest supply voltage (V).
    torque_constant : float
        ``K_a = K_t`` (N m/A).
    back_emf_constant : float
        ``K_b`` (V s/rad).
    resistance : float
        ``R_a`` (Ohm).
    inductance : float
        ``L_a`` (H), >= 0: neglected by the model (B.38), kept for the time constant.
    rotor_inertia : float
        ``J_m`` (kg m^2).
    viscous_friction : float
        ``f_m`` (N m s/rad), >= 0.
    continuous_current : float
        The current the motor carries indefinitely (A).
    peak_current : float
        The largest current it tolerates briefly (A).

    Raises
    ------
    InvalidParameterError
        A constant is not finite or not positive (inductance and friction: negative).

    Examples
    --------
    >>> from rehabkit.actuators.catalog import CROUZET_82_850_002 as motor
    >>> round(motor.stall_torque, 4), motor.stall_current, round(motor.mechanical_time_constant, 4)
    (0.4992, 9.6, 0.0129)
    """

    name: str
    voltage_limit: float  # V, the largest supply voltage
    torque_constant: float  # K_a = K_t, N m/A
    back_emf_constant: float  # K_b, V s/rad
    resistance: float  # R_a, Ohm
    inductance: float  # L_a, H (neglected by the model, kept for the time constant)
    rotor_inertia: float  # J_m, kg m^2
    viscous_friction: float  # f_m, N m s/rad
    continuous_current: float  # A, the current the motor carries indefinitely
    peak_current: float  # A, the largest current it tolerates briefly

    def __post_init__(self) -> None:
        for key, bound in MOTOR_BOUNDS.items():
            object.__setattr__(self, key, bound.check(getattr(self, key), f"motor {self.name!r} {key}"))

    @property
    def damping(self) -> float:
        """``B = f_m + K_a K_b / R_a`` (N m s/rad), eq. (2.30) of the biped thesis."""
        return self.viscous_friction + self.torque_constant * self.back_emf_constant / self.resistance

    @property
    def stall_torque(self) -> float:
        """``K_t V / R_a`` (N m) at the voltage limit, eq. (B.23) of the biped thesis."""
        return self.torque_constant * self.voltage_limit / self.resistance

    @property
    def stall_current(self) -> float:
        """``V / R_a`` (A), the starting current at the voltage limit."""
        return self.voltage_limit / self.resistance

    @property
    def no_load_speed(self) -> float:
        """``V / K_b`` (rad/s), eq. (B.24) of the biped thesis, friction neglected."""
        return self.voltage_limit / self.back_emf_constant

    @property
    def electrical_time_constant(self) -> float:
        """``L_a / R_a`` (s)."""
        return self.inductance / self.resistance

    @property
    def mechanical_time_constant(self) -> float:
        """``J_m R_a / (K_t K_b)`` (s)."""
        return self.rotor_inertia * self.resistance / (self.torque_constant * self.back_emf_constant)


@dataclass(frozen=True)
class MotorSignals:
    """What a motor does while its joint follows a motion (arrays of one shape), :meth:`GearedJoint.signals`.

    Attributes
    ----------
    voltage : ndarray
        Armature voltage (V).
    current : ndarray
        Armature current (A).
    motor_torque : ndarray
        ``K_a i_a`` at the rotor (N m).
    motor_speed : ndarray
        ``r q'`` at the rotor (rad/s).
    electrical_power : ndarray
        ``v i_a`` (W).
    mechanical_power : ndarray
        Motor torque times rotor speed (W).

    Examples
    --------
    >>> from rehabkit.actuators.catalog import CROUZET_82_850_002
    >>> signals = GearedJoint(CROUZET_82_850_002, 20.0).signals(1.0, 0.0, 2.0)
    >>> round(float(signals.voltage), 4), round(float(signals.current), 4), float(signals.motor_speed)
    (5.8842, 1.9377, 20.0)
    """

    voltage: NDArray  # V
    current: NDArray  # A
    motor_torque: NDArray  # N m at the rotor, K_a i_a
    motor_speed: NDArray  # rad/s at the rotor, r q'
    electrical_power: NDArray  # W, v i_a
    mechanical_power: NDArray  # W, motor torque times rotor speed


@dataclass(frozen=True)
class GearedJoint:
    """A :class:`DCMotor` behind a gear train of ratio ``ratio`` (r >= 1) on one joint.

    Eqs. (2.27)-(2.35) and (B.41) of the biped thesis.

    Parameters
    ----------
    motor : DCMotor
    ratio : float
        ``r``, motor angle over joint angle (B.28), >= 1.

    Raises
    ------
    InvalidParameterError
        ``ratio`` is not finite or below 1.

    Examples
    --------
    >>> from rehabkit.actuators.catalog import CROUZET_82_850_002
    >>> joint = GearedJoint(CROUZET_82_850_002, 20.0)
    >>> round(joint.reflected_inertia, 6), round(joint.reflected_damping, 5), round(joint.torque_per_volt, 4)
    (0.0056, 0.44784, 0.416)
    """

    motor: DCMotor
    ratio: float

    def __post_init__(self) -> None:
        if not isinstance(self.motor, DCMotor):
            raise InvalidParameterError(f"a geared joint needs a DCMotor, got {self.motor!r}")
        object.__setattr__(self, "ratio", GEAR_RATIO_BOUND.check(self.ratio, f"gear ratio of {self.motor.name!r}"))

    @property
    def reflected_inertia(self) -> float:
        """``r^2 J_m`` (kg m^2) added to the joint's diagonal of M, eq. (2.35) of the biped thesis."""
        return self.ratio**2 * self.motor.rotor_inertia

    @property
    def reflected_damping(self) -> float:
        """``r^2 (f_m + K_a K_b/R_a)`` (N m s/rad), eq. (2.35) of the biped thesis."""
        return self.ratio**2 * self.motor.damping

    @property
    def torque_per_volt(self) -> float:
        """``r K_a / R_a`` (N m/V), the joint torque per armature volt at rest, eq. (2.35) of the biped thesis."""
        return self.ratio * self.motor.torque_constant / self.motor.resistance

    def voltage_for_torque(self, torque: ArrayLike) -> NDArray:
        """Option M2: the voltage with ``K v = R tau``, eq. (2.33) of the biped thesis: the motor delivers ``torque``.

        Parameters
        ----------
        torque : array_like
            The joint torque to deliver (N m).

        Returns
        -------
        ndarray
            ``tau / (r K_a / R_a)`` (V), unsaturated.

        Examples
        --------
        >>> from rehabkit.actuators.catalog import CROUZET_82_850_002
        >>> round(float(GearedJoint(CROUZET_82_850_002, 20.0).voltage_for_torque(1.0)), 4)
        2.4038
        """
        return np.asarray(torque, dtype=float) / self.torque_per_volt

    def signals(self, speed: ArrayLike, accel: ArrayLike, torque: ArrayLike) -> MotorSignals:
        """Option M1: motor signals for a joint moving at ``speed``, ``accel`` under the load torque ``torque``.

        (B.41) of the biped thesis: ``v = (r R_a / K_a) [J_m q'' + B q' + tau / r^2]``; ``i_a = (v - K_b r q') / R_a``;
        motor torque ``K_a i_a``; electrical power ``v i_a``; mechanical power ``K_a i_a r q'``.

        Parameters
        ----------
        speed, accel : array_like
            The joint's ``q'`` (rad/s) and ``q''`` (rad/s^2).
        torque : array_like
            The load-side joint torque ``tau`` (N m).

        Returns
        -------
        MotorSignals
            The arguments broadcast together.

        Examples
        --------
        >>> from rehabkit.actuators.catalog import CROUZET_82_850_002
        >>> signals = GearedJoint(CROUZET_82_850_002, 20.0).signals([0.0, 1.0], [0.0, 0.0], [2.0, 2.0])
        >>> signals.voltage.round(4).tolist(), signals.motor_speed.tolist()
        ([4.8077, 5.8842], [0.0, 20.0])
        """
        m, r = self.motor, self.ratio
        qd, qdd, tau = (np.asarray(a, dtype=float) for a in (speed, accel, torque))
        v = (r * m.resistance / m.torque_constant) * (m.rotor_inertia * qdd + m.damping * qd + tau / r**2)
        i = (v - m.back_emf_constant * r * qd) / m.resistance
        tm = m.torque_constant * i
        return MotorSignals(voltage=v, current=i, motor_torque=tm, motor_speed=r * qd, electrical_power=v * i,
                            mechanical_power=tm * r * qd)  # fmt: skip

    def violations(self, signals: MotorSignals) -> list[str]:
        """The motor's limits that ``signals`` break: supply voltage, peak current, no-load speed.

        Parameters
        ----------
        signals : MotorSignals

        Returns
        -------
        list of str
            One message per broken limit, naming the motor, the peak and the limit; empty if none.

        Examples
        --------
        >>> from rehabkit.actuators.catalog import CROUZET_82_850_002
        >>> joint = GearedJoint(CROUZET_82_850_002, 20.0)
        >>> joint.violations(joint.signals(30.0, 0.0, 0.0))
        ['Crouzet 82 850 002 (52 W): voltage 32.3 V beyond its 24 V supply',
         'Crouzet 82 850 002 (52 W): speed 5730 RPM beyond its 4407 RPM no-load speed']
        """
        m = self.motor
        out = []
        peak_v = float(np.max(np.abs(signals.voltage))) if signals.voltage.size else 0.0
        peak_i = float(np.max(np.abs(signals.current))) if signals.current.size else 0.0
        peak_w = float(np.max(np.abs(signals.motor_speed))) if signals.motor_speed.size else 0.0
        if peak_v > m.voltage_limit:
            out.append(f"{m.name}: voltage {peak_v:.4g} V beyond its {m.voltage_limit:g} V supply")
        if peak_i > m.peak_current:
            out.append(f"{m.name}: current {peak_i:.4g} A beyond its {m.peak_current:g} A peak")
        if peak_w > m.no_load_speed:
            out.append(f"{m.name}: speed {peak_w * 60 / (2 * math.pi):.4g} RPM beyond its "
                       f"{m.no_load_speed * 60 / (2 * math.pi):.0f} RPM no-load speed")  # fmt: skip
        return out
