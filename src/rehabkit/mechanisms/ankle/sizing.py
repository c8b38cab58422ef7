"""Actuator sizing for a trajectory (ankle thesis §5.3; ``docs/therapy.md``, "Actuators and sizing").

For every sample of a platform trajectory: slider speed and acceleration
(derivative route), the axial load on each carriage from the stacked
Newton-Euler inverse dynamics, the screw torque by Shigley's (5.1), the motor
speed ``60 q'/L`` RPM (5.2 corrected, D15) and the voltage the actuator model
(6.7) needs. They are compared with the gear motor's datasheet: free speed,
the linear torque-speed line at the supply voltage, and the voltage limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rehabkit.actuators.catalog import POLOLU_37D_19, GearMotor
from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.actuators.lead_screw import ACME_8MM, LeadScrew
from rehabkit.mechanisms.ankle.dynamics import solve_inverse_dynamics
from rehabkit.mechanisms.ankle.geometry import LOCK_TOLERANCE, AnkleGeometry, OperatingMode, check_mode
from rehabkit.mechanisms.ankle.kinematics import slider_motion
from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES, AnkleLoads, AnkleMassModel
from rehabkit.trajectories.therapy import AngleReference

__all__ = ["TRAVEL", "ActuatorDemand", "SizingReport", "size_actuators"]

TRAVEL = (-0.150, 0.160)
"""Usable carriage travel (m): about -150 to +160 mm on the prototype.

An estimate: the thesis gives the 400-mm screw of Table 5.1, not the travel its carriages can use.
"""


@dataclass(frozen=True)
class ActuatorDemand:
    """Peaks one actuator needs over the trajectory and the datasheet limits they break (human units).

    Attributes
    ----------
    travel_mm : (float, float)
        The slider's smallest and largest position (mm).
    peak_speed_mm_s : float
    peak_motor_speed_rpm : float
        ``60 q' / L``, eq. (5.2) corrected (D15).
    peak_force_N : float
        The axial force the screw delivers: the carriage's inertia and friction plus the load.
    peak_screw_torque_Nm : float
        Shigley's (5.1) for that force.
    peak_voltage_V : float
        The voltage the actuator model (6.7) needs.
    violations : tuple of str
        One message per broken limit (travel, free speed, torque-speed line, voltage).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import named_profile
    >>> mode, reference = named_profile("flexion-test")
    >>> demand = size_actuators(load_ankle("prototype"), mode, reference).actuators[0]
    >>> round(demand.peak_speed_mm_s, 1), round(demand.peak_motor_speed_rpm), demand.ok
    (41.1, 308, True)
    """

    travel_mm: tuple[float, float]
    peak_speed_mm_s: float
    peak_motor_speed_rpm: float
    peak_force_N: float
    peak_screw_torque_Nm: float
    peak_voltage_V: float
    violations: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """True when no limit is broken."""
        return not self.violations


@dataclass(frozen=True)
class SizingReport:
    """Both actuators' demands for a trajectory against a motor: :func:`size_actuators`' verdict.

    Attributes
    ----------
    motor : str
        The gear motor's name.
    actuators : (ActuatorDemand, ActuatorDemand)
    notes : tuple of str
        Remarks for the reader.

    Examples
    --------
    The thesis's co-simulation profile is beyond the Pololu 37D (``docs/therapy.md``):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import named_profile
    >>> mode, reference = named_profile("co-simulation")
    >>> report = size_actuators(load_ankle("prototype"), mode, reference)
    >>> report.ok, report.violations[0]
    (False, "actuator 1: speed 2796 RPM beyond the motor's 500 RPM free speed")
    >>> list(report.as_dict())
    ['motor', 'ok', 'actuators', 'violations']
    """

    motor: str
    actuators: tuple[ActuatorDemand, ActuatorDemand]
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        """True when neither actuator breaks a limit."""
        return all(a.ok for a in self.actuators)

    @property
    def violations(self) -> list[str]:
        """Every broken limit, prefixed with its actuator (``"actuator 1: ..."``)."""
        return [f"actuator {i + 1}: {v}" for i, a in enumerate(self.actuators) for v in a.violations]

    def as_dict(self) -> dict:
        """The report as JSON-ready data (the ``--json`` output of ``rehabkit ankle sizing``).

        Returns
        -------
        dict
            ``motor``, ``ok``, ``actuators`` (each demand's fields and ``ok``) and ``violations``.
        """
        return {
            "motor": self.motor,
            "ok": self.ok,
            "actuators": [{**a.__dict__, "violations": list(a.violations), "ok": a.ok} for a in self.actuators],
            "violations": self.violations,
        }


def size_actuators(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    reference: AngleReference,
    actuator: ScrewActuator | None = None,
    *,
    screw: LeadScrew = ACME_8MM,
    motor: GearMotor = POLOLU_37D_19,
    masses: AnkleMassModel = PROTOTYPE_MASSES,
    loads: AnkleLoads | None = None,
    travel: tuple[float, float] = TRAVEL,
    max_samples: int = 4000,
    lock_psi_y: bool | None = None,
) -> SizingReport:
    """Speed, force, torque and voltage each actuator needs for ``reference``, against ``motor``.

    For every sample: slider speed and acceleration (derivative route, (4.54)-(4.64)), the axial
    load on each carriage from the stacked Newton-Euler inverse dynamics ((4.83)-(4.90)), the screw
    torque by Shigley's (5.1), the motor speed ``60 q'/L`` ((5.2) corrected, D15) and the voltage
    of the actuator model (6.7); then the datasheet's free speed, linear torque-speed line and the
    voltage limit. The inverse dynamics is evaluated on at most ``max_samples`` evenly spaced
    samples (the slider speeds on all of them).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    reference : AngleReference
        The platform trajectory.
    actuator : ScrewActuator, optional
        ``ScrewActuator()`` by default.
    screw : LeadScrew
        For the torque (5.1).
    motor : GearMotor
        The datasheet to compare with.
    masses : AnkleMassModel
        The prototype's estimates by default.
    loads : AnkleLoads, optional
        ``AnkleLoads()`` by default.
    travel : (float, float)
        The usable carriage travel (m).
    max_samples : int
        Samples of the inverse dynamics at most.
    lock_psi_y : bool, optional
        Mode 2 with the built robot's psi_y lock (see
        :func:`rehabkit.mechanisms.ankle.statics.solve_joint_forces`); by default, mode-2
        references without abduction/adduction (psi_y = 0 throughout) are sized as built, locked,
        and others as the thesis's 2-DOF design.

    Returns
    -------
    SizingReport

    Raises
    ------
    InvalidParameterError, UnreachablePoseError, SingularConfigurationError
        An invalid mode, an unreachable reference pose, or a singular one.

    Examples
    --------
    The physical flexion test needs 308 RPM of the motor's 500:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import named_profile
    >>> mode, reference = named_profile("flexion-test")
    >>> report = size_actuators(load_ankle("prototype"), mode, reference)
    >>> report.ok, round(report.actuators[0].peak_motor_speed_rpm, 1)
    (True, 308.2)
    """
    act = ScrewActuator() if actuator is None else actuator
    m = check_mode(geometry, mode)
    if lock_psi_y is None:
        lock_psi_y = m is OperatingMode.MODE_2 and bool(np.all(np.abs(reference.angles[:, 1]) <= LOCK_TOLERANCE))
    motion = slider_motion(geometry, m, reference.angles, reference.rates, reference.accels)
    step = max(1, int(math.ceil(reference.time.size / max_samples)))
    idx = np.arange(0, reference.time.size, step)
    forces = solve_inverse_dynamics(
        geometry, m, reference.angles[idx], reference.rates[idx], reference.accels[idx], masses, loads,
        allow_beyond_range=True, lock_psi_y=lock_psi_y,
    )  # fmt: skip
    # the load on the carriage is the force it exerts on its rod (1F3, 2F4): the carriage's own
    # inertia is part of the actuator model
    xi = np.stack([forces.force("1F3")[:, 2], forces.force("2F4")[:, 2]], axis=1)
    qd, qdd = motion[idx, 2:4], motion[idx, 4:6]
    pushed = act.carriage_mass * qdd + act.guide_friction * qd + xi  # axial force the screw delivers
    torque = screw.torque_to_move(np.abs(pushed))
    volts = act.voltage_for(qd, qdd, xi)
    omega = screw.angular_speed_from_speed(np.abs(qd))
    available = motor.stall_torque * (1.0 - omega / motor.free_speed)
    demands = []
    for j in range(2):
        q = motion[:, j]
        speed = np.abs(motion[:, 2 + j])
        rpm = float(np.max(screw.rpm_from_speed(speed)))
        v = []
        if q.min() < travel[0] - 1e-12 or q.max() > travel[1] + 1e-12:
            v.append(
                f"travel {q.min() * 1e3:.1f}..{q.max() * 1e3:.1f} mm beyond {travel[0] * 1e3:g}..{travel[1] * 1e3:g} mm"
            )
        if rpm > motor.free_speed_rpm:
            v.append(f"speed {rpm:.0f} RPM beyond the motor's {motor.free_speed_rpm:.0f} RPM free speed")
        short = torque[:, j] > available[:, j]
        if np.any(short):
            k = int(np.argmax(torque[:, j] - available[:, j]))
            v.append(f"torque {torque[k, j]:.3f} N m at {omega[k, j] * 60 / (2 * math.pi):.0f} RPM beyond the "
                     f"{max(available[k, j], 0.0):.3f} N m the motor gives there")  # fmt: skip
        peak_v = float(np.max(np.abs(volts[:, j])))
        if peak_v > act.voltage_limit:
            v.append(f"voltage {peak_v:.1f} V beyond the {act.voltage_limit:g} V limit")
        demands.append(
            ActuatorDemand(
                travel_mm=(float(q.min() * 1e3), float(q.max() * 1e3)),
                peak_speed_mm_s=float(speed.max() * 1e3),
                peak_motor_speed_rpm=rpm,
                peak_force_N=float(np.max(np.abs(pushed[:, j]))),
                peak_screw_torque_Nm=float(np.max(torque[:, j])),
                peak_voltage_V=peak_v,
                violations=tuple(v),
            )
        )
    return SizingReport(motor=motor.name, actuators=tuple(demands))
