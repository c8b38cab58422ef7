"""Closed-loop simulation of the ankle robot: encoders, backstepping + ESO per actuator, supervisor.

The control structure of thesis Ch. 6: platform angle references go through the inverse
kinematics to slider references ``(q*, q*', q*'')``; each actuator is controlled independently by
backstepping (6.23) with the extended state observer (6.27) estimating its velocity and the lumped
disturbance; encoders quantise the slider positions at 150 counts/mm; a supervisor stops the run
when something is wrong, and a stopper brings the drive to rest in the stop's category (IEC 60204-1,
``docs/safety.md``), as it does at the programme's end. The loop is :mod:`rehabkit.sim.loop`; the plant
is handed in (:class:`~rehabkit.mechanisms.ankle.plant.ModelPlant` by default, or the MuJoCo
multibody plant :class:`rehabkit.multibody.ankle.MujocoPlant`).

Mode 2 runs the robot as built, psi_y locked (thesis §5.4, deviation D21): a one-DOF plant driven by
both actuators, whose readings and commands are projected onto that DOF.

Each component has named parameters and work (the types below) built by a ``make_*`` function;
the compiled components are in :mod:`rehabkit.mechanisms.ankle._loop_kernels`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from rehabkit.actuators.dc_motor import ScrewActuator, encoder_counts_per_metre
from rehabkit.actuators.hbridge import VNH2SP30, HBridge
from rehabkit.control.admittance import (
    AdmittanceParams,
    InteractionSettings,
    admittance_params,
    admittance_state,
)
from rehabkit.control.observers import discretize_eso
from rehabkit.core.bounds import Bound
from rehabkit.core.lazy import lazy_import
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle.geometry import (
    AnkleGeometry,
    KinematicParams,
    OperatingMode,
    RangeOfMotion,
    check_locked_pose,
    check_mode,
)
from rehabkit.mechanisms.ankle.interaction import (
    TRAIL_TICKS,
    EstimatorParams,
    estimate_accuracy,
    make_estimator,
    unloaded_carriage_loads,
)
from rehabkit.mechanisms.ankle.kinematics import slider_motion, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.plant import ModelPlant, PlantStart, locked_transmission_scale, pose_history
from rehabkit.mechanisms.ankle.platform_imu import (
    PLATFORM_IMU,
    SLIP_SIZE,
    PlatformImuParams,
    PlatformImuWork,
    make_platform_imu,
)
from rehabkit.mechanisms.ankle.signals import ANKLE_SIGNALS, PLATFORM_SIZE, Aux, Ref
from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES, AnkleMassModel
from rehabkit.patient.model import PatientModel, patient_params
from rehabkit.sensors.attitude import ComplementaryFilter
from rehabkit.sensors.imu import Mpu6050
from rehabkit.sim.loop import Component, Loop, PlantBuild, make_loop
from rehabkit.sim.metrics import max_abs, rms
from rehabkit.sim.record import Record, RecordedRun
from rehabkit.sim.safety import Fault, FaultKind, SoftLimit, StopCategory, StopReason, check_limit_pair
from rehabkit.trajectories.therapy import AngleReference

_kin_kernels = lazy_import("rehabkit.mechanisms.ankle._kinematics_kernels")
_imu_kernels = lazy_import("rehabkit.sensors._imu_kernels")
_metric_kernels = lazy_import("rehabkit.sim._metrics_kernels")

__all__ = [
    "ControllerGains",
    "THESIS_GAINS",
    "GAIN_BOUNDS",
    "SupervisorLimits",
    "limits_table",
    "interaction_torque_limits",
    "InteractionParams",
    "INTERACTION_SIZE",
    "passive_interaction",
    "make_interaction",
    "soft_limit_warnings",
    "ClosedLoopOptions",
    "ClosedLoopResult",
    "AnklePlant",
    "EncoderParams",
    "SensorParams",
    "LockedEncoderParams",
    "LockedEncoderWork",
    "ControllerParams",
    "ObserverWork",
    "LockedControllerParams",
    "SupervisorParams",
    "SupervisorWork",
    "LockedSupervisorWork",
    "EncoderWork",
    "StopperParams",
    "StopperWork",
    "STOP_CATEGORIES",
    "stop_categories",
    "make_stopper",
    "time_to_standstill",
    "STANDSTILL_SPEED",
    "make_encoder",
    "make_controller",
    "make_supervisor",
    "rotation_between",
    "build_closed_loop",
    "run_closed_loop",
    "result_from_record",
    "patient_torque_metrics",
    "interaction_metrics",
    "OperatingMode",
]

SPIKE_SIZE = 0.05
"""The absurd jump of a "sensor-spike" fault (m)."""

STALL_ERROR = 2e-4
"""How far from its reference a carriage that does not move, pushed hard, must be to count as stalled (m)."""

SETTLE_TIME = 0.005
"""How long both carriages must be below the rest speed before the bridges brake (s)."""

BRAKE_HOLD_TIME = 0.02
"""How long a stop records with the bridges braking at least (s)."""

STILL_TIME = 0.02
"""How long the valid readings must not change, the bridges braking, for the carriages to count as still (s)."""

MAX_BRAKE_TIME = 0.3
"""How long the bridges may brake without the carriages coming still before the brake counts as not holding (s)."""

SLOWDOWN_TIME = 0.1
"""The shortest time in which a soft band may take the programme's rate from 1 down to its least (s): quick
enough to act within a repetition, slow enough that the reference's rates change smoothly (the acceleration the
change of rate adds, ``kappa' q*'``, is at most 5 1/s times the programme's rate, which the law's feedback
absorbs)."""

RECOVERY_TIME = 0.2
"""The time constant with which the programme's rate recovers toward 1 once out of the soft bands (s)."""

RATE_SNAP = 1e-3
"""A rate this close to its target (1 - kappa below this) is the target: the programme runs as programmed again."""

VOLTAGE_SMOOTHING_TIME = 0.02
"""The time constant of the command's magnitude that the voltage's soft band watches (s): the PWM steps and
the encoder counts' chatter filtered out, the programme's demand kept."""

RANGE_OVERTRAVEL = math.radians(1.0)
"""By default the hard range-of-motion limit lies this far beyond the geometry's range of motion (rad): the
programme is validated against the range itself, and the estimated pose of a programme that ends on the boundary
passes it by the tracking error (hundredths of a degree); the thesis's co-simulation profile asks for 46 deg of
flexion against the 45.8 deg of the range."""

TAIL_TIME = 1.0
"""The record's tail after the programme's end, in which the drive comes to rest (s), at least: the longest stop
(:attr:`SupervisorLimits.max_stop_time`) with its braking and 0.2 s to spare, when that is longer."""


GAIN_BOUNDS: dict[str, Bound] = {
    "k1": Bound("controller gain k1", "1/s", 0.0, 1e5, open_lower=True),
    "k2": Bound("controller gain k2", "1/s", 0.0, 1e5, open_lower=True),
    "zeta": Bound("observer damping zeta", "", 0.0, 10.0, open_lower=True),
    "omega_n": Bound("observer natural frequency omega_n", "rad/s", 0.0, 1e5, open_lower=True),
    "period": Bound("control period", "s", 1e-4, 0.05),
}
"""The fields of :class:`ControllerGains` (SI): ``k1``, ``k2`` in (0, 1e5] 1/s, ``zeta`` in (0, 10],
``omega_n`` in (0, 1e5] rad/s, ``period`` in [0.1, 50] ms (as s).

The thesis's gains are 600 and 580 1/s and 40 rad/s (Table 6.1); a loop can act no faster than its rate, and
1e5 1/s is a hundred times the fastest control rate allowed (10 kHz, the shortest period). A damping above 10 is
an observer that no longer tracks. The period is bounded by the 10 kHz the loop can run in real time and by
50 ms, beyond which the discrete backstepping law no longer holds the programme's rates.
"""


@dataclass(frozen=True)
class ControllerGains:
    """Backstepping and observer gains and the control period: rehabkit's default, or Table 6.1's (``THESIS_GAINS``).

    The default is designed against the encoder's resolution (deviation D23): with ``k1 = k2 = k`` the error
    dynamics of (6.23) are ``e'' + 2k e' + (1 + k^2) e = 0``, critically damped at about ``k`` rad/s, and one
    encoder count (6.7 um) of error is worth ``(1 + k^2) 6.7e-6 / (beta/J_eq)`` volts: 18 V at Table 6.1's
    600/580, 0.19 V at 60. The observer's bandwidth stays at the thesis's 40 rad/s (6 Hz, well above the
    programmes' loads, which change at the repetition rate): a faster observer differentiates the quantisation
    into the disturbance estimate (at 180 rad/s the command's content above 50 Hz grows tenfold).

    Parameters
    ----------
    k1, k2 : float
        Backstepping gains of (6.23) (1/s).
    zeta, omega_n : float
        The observer's pole placement (6.28)-(6.29): damping and natural frequency (rad/s).
    period : float
        The control period (s), at most 50 ms; the thesis does not give it (1 ms assumed).

    Raises
    ------
    InvalidParameterError
        A gain or the period is not a finite number within :data:`GAIN_BOUNDS` (the period: 0.1 to 50 ms).

    Examples
    --------
    >>> ControllerGains()
    ControllerGains(k1=60.0, k2=60.0, zeta=1.0, omega_n=40.0, period=0.001)
    >>> ControllerGains(period=0.1)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: control period = 0.1 s is beyond its physical bound (limit <= 0.05 s)
    """

    k1: float = 60.0
    k2: float = 60.0
    zeta: float = 1.0
    omega_n: float = 40.0
    period: float = 1e-3

    def __post_init__(self) -> None:
        for key in ("k1", "k2", "zeta", "omega_n", "period"):
            object.__setattr__(self, key, GAIN_BOUNDS[key].check(getattr(self, key)))

    @classmethod
    def named(cls, name: str, period: float = 1e-3) -> ControllerGains:
        """The gains by name: ``"default"`` (rehabkit's, deviation D23) or ``"thesis"`` (Table 6.1).

        Parameters
        ----------
        name : str
        period : float
            The control period (s).

        Returns
        -------
        ControllerGains

        Raises
        ------
        InvalidParameterError
            Another name.

        Examples
        --------
        >>> ControllerGains.named("thesis").k1, ControllerGains.named("default").k1
        (600.0, 60.0)
        """
        if name == "thesis":
            return cls(600.0, 580.0, 1.0, 40.0, period)
        if name == "default":
            return cls(period=period)
        raise InvalidParameterError(f"gains must be 'default' or 'thesis', got {name!r}")


THESIS_GAINS = ControllerGains(600.0, 580.0, 1.0, 40.0)
"""Table 6.1's gains: k1 = 600, k2 = 580 1/s, the observer at zeta = 1, omega_n = 40 rad/s, with a 1-ms period.

With the 150 counts/mm encoders one count of position error is worth 18 V of command: the voltage chatters between
the supply's limits (deviation D23)."""


@dataclass(frozen=True)
class SupervisorLimits:
    """When the supervisor stops a run, and when it slows the programme and warns (SI).

    Every supervised quantity has a hard limit that stops the run (category 1) and an optional soft band inside
    it (None: none) in which the programme is slowed (its phase advances at a rate kappa in
    ``[min_reference_rate, 1]`` per tick instead of 1) and a warning recorded. The table of ``docs/therapy.md``
    ("Closed loop") lists them with their defaults; ``docs/safety.md`` ("Soft and hard limits") gives the
    reasoning.

    Parameters
    ----------
    tracking_error : float
        Largest encoder - reference distance (m).
    saturation_time : float
        Longest time a command may stay at the voltage limit (s): the voltage's hard limit.
    det_a : float
        The near-singularity limit, in [0, 1): of |det A| / (e13 e23 c) in mode 1, of the transmission
        |dq/dpsi_z| relative to home in mode 2 with psi_y locked; 0 disables that check.
    sensor_jump : float
        Largest credible change of a reading between ticks (m): a larger one is rejected.
    reject_time : float
        Longest time a channel may go without a valid reading (rejected or missing) before the run
        stops (s); shorter gaps are bridged by the observer's prediction and counted.
    stall_time : float
        How long a carriage commanded at half the supply or more, in one direction, 0.2 mm or more from
        its reference, may move less than two encoder counts before it counts as stalled (s).
    stop_deceleration : float
        The carriages' deceleration in a controlled stop (m/s^2): 2.5, about what the motor gives at the
        flexion test's top speed (41 mm/s: 12 V with the back-EMF's 6.9 V, 2.4 m/s^2), so that a stop
        from there takes 16 ms and 0.34 mm of reference (the command at its limit for a few ms).
    rest_speed : float
        Below this speed (the observers', m/s) a carriage is at rest and its bridge may brake: the shorted
        motor and the drive train's friction stop it from there within a few milliseconds.
    max_stop_time : float
        Longest a controlled stop may take before the bridges brake regardless (s).
    range_of_motion : RangeOfMotion, optional
        The hard range-of-motion limit per direction, on the pose estimated from the encoders; by default the
        geometry's range of motion widened by :data:`RANGE_OVERTRAVEL` (1 deg).
    soft_range_margin : float, optional
        The soft band of the range of motion: this far (rad) inside the hard limit of each direction.
    speed : float
        Largest carriage speed, the observers' estimate (m/s).
    soft_speed : float, optional
        The speed above which the programme slows (m/s).
    soft_tracking_error : float, optional
        The tracking error above which the programme slows (m).
    soft_voltage : float, optional
        The fraction of the supply that the command's magnitude (smoothed over
        :data:`VOLTAGE_SMOOTHING_TIME`) may reach before the programme slows, in (0, 1).
    interaction_load : float
        Largest load estimated on a carriage (N): the extended state observer's disturbance as a force,
        ``-(J_eq eta1 + alpha y2)/p``, the load of (6.8) with the drive train's friction in it.
    soft_interaction_load : float, optional
        The estimated load above which the programme slows (N).
    interaction_torque : float, optional
        Largest torque estimated between the patient and the platform on any of the three angles (N m), without
        a force sensor (:mod:`rehabkit.mechanisms.ankle.interaction`). None (the default): no limit of the robot's
        own; a patient's limit (:attr:`rehabkit.patient.PatientModel.interaction_torque`) applies, and the tighter
        of the two when both are given. The carriages' ``interaction_load`` guards the robot itself.
    soft_interaction_torque : float, optional
        The estimated torque above which the programme slows (N m).
    min_reference_rate : float
        The least rate kappa a soft band may slow the programme to, in (0, 1] (1: warn, never slow).
    pose_disagreement : float
        Largest angle between the platform IMU's orientation and the encoders' forward kinematics (rad):
        beyond it the encoders no longer describe the platform (a slipped coupling, a broken encoder, a foot
        that moved the platform against a dead actuator) and the run stops. ``docs/safety.md`` gives how it
        was chosen.

    Raises
    ------
    InvalidParameterError
        A limit is not positive and finite (``det_a``: outside [0, 1)), or a soft band is not strictly inside
        its hard limit; the message names the quantity, its value and the limit.

    Examples
    --------
    >>> SupervisorLimits().reject_time, SupervisorLimits().stop_deceleration, SupervisorLimits().soft_speed
    (0.005, 2.5, None)
    >>> SupervisorLimits(soft_speed=0.12)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: soft speed limit = 120 mm/s is not inside its hard limit (limit < 100 mm/s)
    """

    tracking_error: float = 5e-3
    saturation_time: float = 0.5
    det_a: float = 1e-2
    sensor_jump: float = 5e-3
    reject_time: float = 5e-3
    stall_time: float = 0.1
    stop_deceleration: float = 2.5
    rest_speed: float = 2e-3
    max_stop_time: float = 0.5
    range_of_motion: RangeOfMotion | None = None
    soft_range_margin: float | None = None
    speed: float = 0.1
    soft_speed: float | None = None
    soft_tracking_error: float | None = None
    soft_voltage: float | None = None
    interaction_load: float = 1000.0
    soft_interaction_load: float | None = None
    interaction_torque: float | None = None
    soft_interaction_torque: float | None = None
    min_reference_rate: float = 0.5
    pose_disagreement: float = math.radians(0.5)

    def __post_init__(self) -> None:
        for key in ("tracking_error", "saturation_time", "sensor_jump", "reject_time", "stall_time",
                    "stop_deceleration", "rest_speed", "max_stop_time", "pose_disagreement"):  # fmt: skip
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise InvalidParameterError(f"supervisor limit {key} must be positive and finite, got {v!r}")
        if not (math.isfinite(self.det_a) and 0 <= self.det_a < 1):
            raise InvalidParameterError(f"supervisor det_a limit must be in [0, 1), got {self.det_a}")
        if self.range_of_motion is not None and not isinstance(self.range_of_motion, RangeOfMotion):
            raise InvalidParameterError(f"range_of_motion must be a RangeOfMotion, got {self.range_of_motion!r}")
        pairs = (
            ("tracking_error", "soft_tracking_error", "tracking-error", "mm", 1e3),
            ("speed", "soft_speed", "speed", "mm/s", 1e3),
            ("interaction_load", "soft_interaction_load", "interaction-load", "N", 1.0),
        )
        if self.interaction_torque is not None or self.soft_interaction_torque is not None:
            pairs += (("interaction_torque", "soft_interaction_torque", "interaction-torque", "N m", 1.0),)
        for hard, soft, name, unit, scale in pairs:
            h, v = check_limit_pair(name, unit, getattr(self, hard), getattr(self, soft), scale=scale)
            object.__setattr__(self, hard, h)
            object.__setattr__(self, soft, v)
        _, v = check_limit_pair("voltage", "% of the supply", 1.0, self.soft_voltage, scale=100.0)
        object.__setattr__(self, "soft_voltage", v)
        if self.soft_range_margin is not None:
            m = check_limit_pair("range-of-motion", "deg", math.pi / 2, self.soft_range_margin,
                                 scale=180.0 / math.pi, soft_is_margin=True)[1]  # fmt: skip
            object.__setattr__(self, "soft_range_margin", m)
            if self.range_of_motion is not None:
                self.range_limits(self.range_of_motion)
        rate = self.min_reference_rate
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (math.isfinite(rate) and 0 < rate <= 1):
            raise InvalidParameterError(f"min_reference_rate = {rate!r} must be in (0, 1] (limit 0 < rate <= 1)")
        object.__setattr__(self, "min_reference_rate", float(rate))

    @property
    def soft_bands(self) -> list[SoftLimit]:
        """The quantities whose soft band is enabled."""
        values = {SoftLimit.RANGE_OF_MOTION: self.soft_range_margin, SoftLimit.SPEED: self.soft_speed,
                  SoftLimit.TRACKING_ERROR: self.soft_tracking_error, SoftLimit.VOLTAGE: self.soft_voltage,
                  SoftLimit.INTERACTION_LOAD: self.soft_interaction_load,
                  SoftLimit.INTERACTION_TORQUE: self.soft_interaction_torque}  # fmt: skip
        return [limit for limit, v in values.items() if v is not None]

    def range_limits(self, geometry_range: RangeOfMotion) -> tuple[NDArray, NDArray]:
        """The hard range-of-motion limits of ``(psi_x, psi_y, psi_z)`` (rad): lower (<= 0) and upper (>= 0).

        ``range_of_motion`` when given, else ``geometry_range`` widened by :data:`RANGE_OVERTRAVEL`.

        Parameters
        ----------
        geometry_range : RangeOfMotion
            The geometry's.

        Returns
        -------
        lower, upper : ndarray, shape (3,)

        Raises
        ------
        InvalidParameterError
            ``soft_range_margin`` is not narrower than a direction's hard limit.

        Examples
        --------
        >>> lower, upper = SupervisorLimits().range_limits(RangeOfMotion())
        >>> np.degrees(upper).round(6).tolist()
        [46.8, 37.0, 23.0]
        """
        rom = self.range_of_motion
        extra = 0.0 if rom is not None else RANGE_OVERTRAVEL
        rom = geometry_range if rom is None else rom
        upper = rom.upper + extra
        lower = rom.lower - extra
        if self.soft_range_margin is not None:
            names = (("flexion", "adduction", "eversion"), ("extension", "abduction", "inversion"))
            for limits, directions in ((upper, names[0]), (-lower, names[1])):
                for value, direction in zip(limits, directions, strict=True):
                    check_limit_pair(direction, "deg", float(value), self.soft_range_margin,
                                     scale=180.0 / math.pi, soft_is_margin=True)  # fmt: skip
        return lower, upper


def interaction_torque_limits(options: ClosedLoopOptions) -> tuple[float, float | None]:
    """The interaction-torque limits a run supervises: the tighter of ``options.limits``' and its patient's (N m).

    Parameters
    ----------
    options : ClosedLoopOptions

    Returns
    -------
    hard : float
    soft : float or None

    Examples
    --------
    >>> from rehabkit.patient import load_patient
    >>> interaction_torque_limits(ClosedLoopOptions(patient=load_patient("spastic")))
    (25.0, 20.0)
    >>> interaction_torque_limits(ClosedLoopOptions())
    (inf, None)
    """
    lim, patient = options.limits, options.patient
    hard = math.inf if lim.interaction_torque is None else lim.interaction_torque
    softs = [lim.soft_interaction_torque]
    if patient is not None and patient.interaction_torque is not None:
        hard = min(hard, patient.interaction_torque)
        softs.append(patient.soft_interaction_torque)
    given = [v for v in softs if v is not None]
    soft = min(given) if given else None
    if soft is not None and not soft < hard:
        raise InvalidParameterError(
            f"soft interaction-torque limit = {soft:g} N m is not inside its hard limit (limit < {hard:g} N m)"
        )
    return hard, soft


def limits_table(limits: SupervisorLimits, geometry_range: RangeOfMotion, supply: float) -> list[dict]:
    """The supervised quantities with their hard and soft limits, in human units, for reports and the console.

    Parameters
    ----------
    limits : SupervisorLimits
    geometry_range : RangeOfMotion
        The geometry's range of motion (the default hard limit of the angles).
    supply : float
        The voltage limit (V).

    Returns
    -------
    list of dict
        ``{"quantity", "hard", "soft", "unit"}`` per row; ``soft`` is None without a soft band.

    Examples
    --------
    >>> rows = limits_table(SupervisorLimits(soft_speed=0.08), RangeOfMotion(), 12.0)
    >>> [(r["quantity"], r["hard"], r["soft"]) for r in rows][:2]
    [('flexion', 46.8, None), ('extension', 30.8, None)]
    >>> [r for r in rows if r["quantity"] == "speed"]
    [{'quantity': 'speed', 'hard': 100.0, 'soft': 80.0, 'unit': 'mm/s'}]
    """
    lower, upper = limits.range_limits(geometry_range)
    margin = limits.soft_range_margin
    rows = []
    for i, (plus, minus) in enumerate(
        (("flexion", "extension"), ("adduction", "abduction"), ("eversion", "inversion"))
    ):
        for name, value in ((plus, upper[i]), (minus, -lower[i])):
            deg = round(math.degrees(float(value)), 6)
            soft = None if margin is None else round(math.degrees(float(value) - margin), 6)
            rows.append({"quantity": name, "hard": deg, "soft": soft, "unit": "deg"})

    def mm(v):
        return None if v is None else round(v * 1e3, 6)

    rows.append({"quantity": "speed", "hard": mm(limits.speed), "soft": mm(limits.soft_speed), "unit": "mm/s"})
    tracking = {"hard": mm(limits.tracking_error), "soft": mm(limits.soft_tracking_error), "unit": "mm"}
    rows.append({"quantity": "tracking error", **tracking})
    soft_v = None if limits.soft_voltage is None else round(limits.soft_voltage * supply, 6)
    rows.append({"quantity": f"voltage (hard: at the limit for {limits.saturation_time:g} s)", "hard": supply,
                 "soft": soft_v, "unit": "V"})  # fmt: skip
    rows.append({"quantity": "interaction load", "hard": limits.interaction_load, "soft": limits.soft_interaction_load,
                 "unit": "N"})  # fmt: skip
    if limits.interaction_torque is not None:
        rows.append({"quantity": "interaction torque (estimated, each angle)", "hard": limits.interaction_torque,
                     "soft": limits.soft_interaction_torque, "unit": "N m"})  # fmt: skip
    return rows


@dataclass(frozen=True)
class ClosedLoopOptions:
    """How a closed loop is set up, besides the geometry, mode, reference and plant.

    Parameters
    ----------
    actuator : ScrewActuator
        Both actuators' model (the prototype's by default).
    gains : ControllerGains
    limits : SupervisorLimits
    masses : AnkleMassModel
        The plant's masses (the prototype's estimates by default).
    passive_torque : bool
        Load the platform with the passive ankle torque M_P.
    quantize : bool
        ``False`` reads the sliders exactly (no encoder counts).
    faults : tuple of Fault
        Faults to inject (:mod:`rehabkit.sim.safety`).
    coordinate_locked : bool
        ``False`` runs mode 2's two actuators independently, as the thesis did, instead of
        projecting their commands onto the one DOF (for comparison, deviation D21).
    bridge : HBridge
        The motor drivers (:data:`~rehabkit.actuators.hbridge.VNH2SP30`; ``IDEAL_BRIDGE`` applies any
        voltage exactly).
    imu : Mpu6050 or None
        The platform IMU (:data:`~rehabkit.mechanisms.ankle.platform_imu.PLATFORM_IMU`); None runs the
        encoders alone, without the cross-check.
    attitude : ComplementaryFilter
        The IMU's attitude filter.
    imu_seed : int
        The seed of the IMU's noise (a run reproduces bit for bit).
    patient : PatientModel or None
        A simulated patient (:mod:`rehabkit.patient`) whose torque loads the platform instead of M_P; its
        interaction-torque limits tighten ``limits``'.
    interaction : InteractionSettings or None
        An active therapy mode (:mod:`rehabkit.control.admittance`): assistive, resistive or active; None or
        passive follows the programme.
    repetition : (float, int) or None
        The programme's repetitions for an active mode: where the first begins and a repetition's ticks
        (``TherapyProgramme.cycle``), the assistance's memory; None: the whole reference is one.

    Examples
    --------
    >>> from rehabkit.sim.safety import parse_fault
    >>> options = ClosedLoopOptions(faults=(parse_fault("encoder-dropout@2"),))
    >>> options.gains.period, options.actuator.voltage_limit, options.faults[0].time
    (0.001, 12.0, 2.0)
    """

    actuator: ScrewActuator = field(default_factory=ScrewActuator)
    gains: ControllerGains = field(default_factory=ControllerGains)
    limits: SupervisorLimits = field(default_factory=SupervisorLimits)
    masses: AnkleMassModel = PROTOTYPE_MASSES
    passive_torque: bool = True
    quantize: bool = True
    faults: tuple[Fault, ...] = ()
    coordinate_locked: bool = True
    bridge: HBridge = VNH2SP30
    imu: Mpu6050 | None = PLATFORM_IMU
    attitude: ComplementaryFilter = field(default_factory=ComplementaryFilter)
    imu_seed: int = 0
    patient: PatientModel | None = None
    interaction: InteractionSettings | None = None
    repetition: tuple[float, int] | None = None

    def __post_init__(self) -> None:
        if self.interaction is not None and not isinstance(self.interaction, InteractionSettings):
            raise InvalidParameterError(f"interaction must be InteractionSettings or None, got {self.interaction!r}")
        if self.patient is not None and not isinstance(self.patient, PatientModel):
            raise InvalidParameterError(f"patient must be a PatientModel or None, got {self.patient!r}")
        if self.imu is not None and not isinstance(self.imu, Mpu6050):
            raise InvalidParameterError(f"imu must be an Mpu6050 or None, got {self.imu!r}")
        if isinstance(self.imu_seed, bool) or not isinstance(self.imu_seed, int) or self.imu_seed < 0:
            raise InvalidParameterError(f"imu_seed must be an integer >= 0, got {self.imu_seed!r}")


class AnklePlant(Protocol):
    """What a closed loop is handed as its plant: a factory of the plant component and its loop kernel.

    :class:`~rehabkit.mechanisms.ankle.plant.ModelPlant` (rehabkit's model) and
    :class:`rehabkit.multibody.ankle.MujocoPlant` (MuJoCo) are the two.

    Attributes
    ----------
    name : str
        The plant's name, kept in the metrics (``"model"``, ``"mujoco"``).

    Examples
    --------
    >>> plant: AnklePlant = ModelPlant()
    >>> plant.name
    'model'
    """

    name: str

    def build(self, start: PlantStart) -> PlantBuild:
        """The plant component for ``start``, the loop kernel that steps it, and its initial signals.

        Parameters
        ----------
        start : PlantStart

        Returns
        -------
        PlantBuild
        """
        ...


# --- component types -----------------------------------------------------------------------------------


class EncoderParams(NamedTuple):
    """The two encoders and their injected faults (the sensor's parameters).

    Attributes
    ----------
    counts : float
        Counts per metre of slider travel (1e15: effectively exact).
    dropout_time : ndarray, shape (2,)
        When each encoder stops answering (s; inf: never).
    spike_time : ndarray, shape (2,)
        When each encoder gives one absurd reading (s; inf: never).
    spike_size : float
        That reading's error (m).
    dt : float
        The control period (s).
    jump : float
        A change from the last accepted reading beyond which a reading is rejected (m).
    slip_time : ndarray, shape (2,)
        When each encoder's coupling slips (s; inf: never).
    slip_size : float
        How far off its carriage a slipped encoder reads from then on (m).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> sensor, estimate = make_encoder(load_ankle("prototype"), OperatingMode.MODE_1, ClosedLoopOptions(),
    ...                                 np.zeros(3))
    >>> sensor.params.encoder.counts, estimate is None
    (150000.0, True)
    """

    counts: float  # counts per metre of slider travel (1e15: effectively exact)
    dropout_time: NDArray  # (2,) when each encoder stops answering (s; inf: never)
    spike_time: NDArray  # (2,) when each encoder gives one absurd reading
    spike_size: float  # that reading's error (m)
    dt: float  # the control period (s)
    jump: float  # a change from the last accepted reading beyond which a reading is rejected (m)
    slip_time: NDArray  # (2,) when each encoder's coupling slips (s; inf: never)
    slip_size: float  # how far off its carriage a slipped encoder reads (m)


class SensorParams(NamedTuple):
    """Mode 1's sensor: the encoders, the platform IMU, and the platform's true motion the plant writes.

    Attributes
    ----------
    encoder : EncoderParams
    imu : PlatformImuParams
    platform : ndarray, shape (10,)
        :class:`~rehabkit.mechanisms.ankle.signals.Platform`, shared with the plant.

    Examples
    --------
    >>> SensorParams._fields
    ('encoder', 'imu', 'platform')
    """

    encoder: EncoderParams
    imu: PlatformImuParams
    platform: NDArray


class EncoderWork(NamedTuple):
    """The sensor's mutable arrays: the last accepted readings (m), starting at the first reference; the IMU's
    work; and the kinematic fill of a missing reading (m; NaN), shared with the controller.

    Examples
    --------
    >>> EncoderWork._fields
    ('last', 'imu', 'fill')
    """

    last: NDArray  # (2,) the last accepted readings
    imu: PlatformImuWork  # the platform IMU's arrays, shared with the supervisor
    fill: NDArray  # (4,) the lost carriage's position from the other encoder and the IMU (NaN: none), ...


class LockedEncoderParams(NamedTuple):
    """Mode 2 with psi_y locked: the encoders and the one-DOF projection of their readings.

    Attributes
    ----------
    encoder : EncoderParams
    kin : KinematicParams
    limit : float
        Largest reading a psi_z may leave unexplained (m).
    imu : PlatformImuParams
    platform : ndarray, shape (10,)
        As :class:`SensorParams`.

    Examples
    --------
    >>> LockedEncoderParams._fields
    ('encoder', 'kin', 'limit', 'imu', 'platform')
    """

    encoder: EncoderParams
    kin: KinematicParams
    limit: float  # largest reading a psi_z may leave unexplained (m)
    imu: PlatformImuParams
    platform: NDArray


class LockedEncoderWork(NamedTuple):
    """The locked encoder sensor's mutable arrays.

    Attributes
    ----------
    estimate : ndarray, shape (5,)
        :class:`~rehabkit.mechanisms.ankle.signals.Estimate`, shared with the controller and the
        supervisor.
    d : ndarray, shape (6, 3)
        Scratch.
    qs : ndarray, shape (6,)
        Scratch.
    last : ndarray, shape (2,)
        The last accepted readings (m).
    imu : PlatformImuWork
    fill : ndarray, shape (4,)
        As :class:`EncoderWork`.

    Examples
    --------
    >>> LockedEncoderWork._fields
    ('estimate', 'd', 'qs', 'last', 'imu', 'fill')
    """

    estimate: NDArray  # (5,) Estimate, shared with the controller and the supervisor
    d: NDArray  # (6, 3) scratch
    qs: NDArray  # (6,) scratch
    last: NDArray  # (2,) the last accepted readings
    imu: PlatformImuWork
    fill: NDArray


class ControllerParams(NamedTuple):
    """Backstepping (6.23) with the ESO (6.27) of the ankle thesis, per actuator: the controller's parameters.

    Attributes
    ----------
    ad : ndarray, shape (4, 4)
        The observer's discrete state matrix (:func:`rehabkit.control.observers.discretize_eso`).
    bd : ndarray, shape (4, 2)
        Its input matrix for ``(x1, u)``.
    k1, k2 : float
        Backstepping gains (1/s).
    gain : float
        ``beta/J_eq`` (m/s^2 per V).
    vmax : float
        Supply voltage limit (V).
    interaction : InteractionParams
        The active therapy mode's admittance (passive: the programme's row is followed).

    Examples
    --------
    >>> controller = make_controller(ClosedLoopOptions())
    >>> controller.params.k1, controller.params.vmax, controller.params.ad.shape
    (60.0, 12.0, (4, 4))
    """

    ad: NDArray  # (4, 4) the observer's discrete state matrix
    bd: NDArray  # (4, 2) its input matrix for (x1, u)
    k1: float
    k2: float
    gain: float  # beta/J_eq (m/s^2 per V)
    vmax: float  # supply voltage limit (V)
    interaction: InteractionParams  # the active therapy mode's admittance


class InteractionParams(NamedTuple):
    """An active therapy mode in the controller: the admittance and the kinematics that turn its pose into sliders.

    Attributes
    ----------
    admittance : AdmittanceParams
        :mod:`rehabkit.control.admittance` (mode 0: passive).
    kin : KinematicParams
        The mode's kinematics (placeholder zeros when passive).

    Examples
    --------
    >>> passive_interaction().admittance.mode
    0
    """

    admittance: AdmittanceParams
    kin: KinematicParams


class ObserverWork(NamedTuple):
    """The controller's mutable arrays: the observers' states.

    Attributes
    ----------
    z : ndarray, shape (2, 4)
        Each actuator's observer state ``(y1, y2, eta1, eta2)``.
    started : ndarray, shape (1,)
        1.0 once the observers have been initialised.
    fill : ndarray, shape (4,)
        The sensor's kinematic fill of a missing reading (m; NaN: none), which the law uses instead of the
        observer's prediction.
    interaction : ndarray, shape (INTERACTION_SIZE,)
        Shared with the supervisor: the row the law followed this tick in an active therapy mode (``[0:9]``, which
        the supervisor checks), the admittance's state (``[9:30]``,
        :class:`~rehabkit.control.admittance.AdmittanceState`) and the patient's torque the supervisor estimated the
        tick before (``[30:33]``, N m). One array: the loop passes the components' work by value every tick.
    memory, command : ndarray
        The admittance's memory and command (:class:`~rehabkit.control.admittance.AdmittanceState`).
    phase : ndarray, shape (2,)
        The loop's phase and rate.
    sliders, scratch : ndarray
        Scratch of the kinematics.

    Examples
    --------
    >>> make_controller(ClosedLoopOptions()).work.z.shape
    (2, 4)
    """

    z: NDArray  # (2, 4) each actuator's observer state (y1, y2, eta1, eta2)
    started: NDArray  # (1,) 1.0 once the observers have been initialised
    fill: NDArray  # (4,) the sensor's kinematic fill of a missing reading (PlatformImuWork.fill)
    interaction: NDArray  # (INTERACTION_SIZE,) the row followed, the admittance's state, the patient's torque (shared)
    memory: NDArray  # (cycle, 3) AdmittanceState.memory: the assistance over a repetition (N m)
    command: NDArray  # (3, 3) AdmittanceState.command: the commanded angles, rates, accelerations
    phase: NDArray  # (2,) the loop's phase and rate (shared)
    sliders: NDArray  # (1, 6) scratch: the commanded sliders
    scratch: NDArray  # (6, 3) scratch of the locked kinematics


class LockedControllerParams(NamedTuple):
    """Mode 2 with psi_y locked: the per-actuator law and the projection of its commands onto the DOF (D21).

    Attributes
    ----------
    law : ControllerParams
    estimate : ndarray, shape (5,)
        The sensor's :class:`~rehabkit.mechanisms.ankle.signals.Estimate` (read here).
    project : float
        1.0 to project the commands onto the DOF, 0.0 not to.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> _, estimate = make_encoder(load_ankle("prototype"), OperatingMode.MODE_2, ClosedLoopOptions(), np.zeros(3))
    >>> make_controller(ClosedLoopOptions(), estimate).params.project
    1.0
    """

    law: ControllerParams
    estimate: NDArray  # the sensor's Estimate (read here)
    project: float  # 1.0 to project the commands onto the DOF, 0.0 not to


class SupervisorParams(NamedTuple):
    """The supervisor's limits (SI) and what it needs to estimate the pose.

    Attributes
    ----------
    tracking_error : float
        m.
    vmax : float
        V.
    saturation_time : float
        Longest time at the voltage limit (s).
    det_limit : float
        Singularity measure below which the run stops.
    reject_ticks : float
        Ticks a channel may go without a valid reading.
    stall_voltage : float
        A command at or above which a carriage that does not move is stalling (V).
    stall_travel : float
        Travel below which it does not move (m): two encoder counts.
    stall_error : float
        Distance from the reference from which a carriage that does not move is stalling (m): 0.2 mm.
    stall_ticks : float
        Ticks a stall lasts before the run stops.
    dt : float
        The control period (s).
    kin : KinematicParams
    det_scale : float
        The singularity measure's unit.
    rom_lower, rom_upper : ndarray, shape (3,)
        The hard range-of-motion limits of (psi_x, psi_y, psi_z) (rad).
    rom_margin : float
        The soft band's margin inside them (rad; inf: no soft band).
    speed_limit, soft_speed : float
        The carriage speed's hard limit and soft edge (m/s; the soft one inf when disabled).
    load_limit, soft_load : float
        The estimated load's (N).
    load_eta, load_speed : float
        The estimated load is ``-(load_eta eta1 + load_speed y2)``: ``J_eq/p`` (kg) and ``alpha/p`` (kg/s).
    soft_tracking : float
        The tracking error's soft edge (m).
    soft_voltage : float
        The smoothed command's soft edge (V).
    soft_enabled : int
        1 when any soft band is enabled.
    min_rate : float
        The least rate kappa.
    rate_fall : float
        The most kappa may fall in a tick.
    rate_rise : float
        ``dt / RECOVERY_TIME``: kappa's first-order recovery per tick.
    voltage_smoothing : float
        ``dt / VOLTAGE_SMOOTHING_TIME``.
    imu : PlatformImuParams
        The platform IMU (its mode and whether there is one).
    pose_disagreement : float
        The largest angle between the IMU's orientation and the encoders' (rad).
    estimator : EstimatorParams
        The patient's torque estimate and its limits (:mod:`rehabkit.mechanisms.ankle.interaction`).
    interactive : int
        1 in an active therapy mode: the tracking is checked on the row the controller followed
        (:attr:`ObserverWork.row`), and the patient's estimated torque is handed to it.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> supervisor = make_supervisor(g, OperatingMode.MODE_1, ClosedLoopOptions(), g.e13 * g.e23 * g.c, np.zeros(3))
    >>> supervisor.params.tracking_error, supervisor.params.det_limit, supervisor.params.reject_ticks
    (0.005, 0.01, 5.0)
    """

    tracking_error: float  # m
    vmax: float  # V
    saturation_time: float  # s at the voltage limit
    det_limit: float  # singularity measure below which the run stops
    reject_ticks: float  # ticks a channel may go without a valid reading
    stall_voltage: float  # V
    stall_travel: float  # m
    stall_error: float  # m
    stall_ticks: float
    dt: float
    kin: KinematicParams
    det_scale: float
    rom_lower: NDArray
    rom_upper: NDArray
    rom_margin: float
    speed_limit: float
    soft_speed: float
    load_limit: float
    soft_load: float
    load_eta: float
    load_speed: float
    soft_tracking: float
    soft_voltage: float
    soft_enabled: int
    min_rate: float
    rate_fall: float
    rate_rise: float
    voltage_smoothing: float
    imu: PlatformImuParams
    pose_disagreement: float  # rad
    estimator: EstimatorParams  # the patient's torque estimate and its limits
    interactive: int  # 1 in an active therapy mode: the row checked is the controller's


class SupervisorWork(NamedTuple):
    """The supervisor's mutable arrays (mode 1).

    Attributes
    ----------
    invalid : ndarray, shape (2,)
        Ticks in a row without a valid reading, per channel.
    sat_time : ndarray, shape (1,)
        Time at the voltage limit so far (s).
    stall : ndarray, shape (2, 3)
        Per carriage: ticks stalling, the reading where it began, the command's sign.
    history : ndarray, shape (3, 3)
        :func:`~rehabkit.mechanisms.ankle.plant.pose_history` of the estimated pose.
    pts : ndarray, shape (2, 3)
        Scratch.
    psi : ndarray, shape (3,)
        The estimated pose (rad).
    observers : ndarray, shape (2, 4)
        The controller's observer states (:attr:`ObserverWork.z`, shared, read here): speed and load estimates.
    phase : ndarray, shape (2,)
        The loop's phase and rate (:attr:`rehabkit.sim.loop.LoopData.phase`, shared): the supervisor sets the rate.
    soft : ndarray, shape (6,)
        The soft bands' tally this tick: the depth into the deepest (0 to 1) and the mask of those active; the
        command's smoothed magnitude (V); scratch (3).
    imu : PlatformImuWork
        The sensor's platform IMU (shared).
    loads : ndarray, shape (2, 2)
        Per carriage, the load the patient's torque was last estimated from (N; NaN before the first) and the
        ticks it has moved in a row.
    trail : ndarray, shape (2, TRAIL_TICKS + 1)
        The readings of the last ticks, a ring (the last column of row 0 counts them), which show a slow carriage
        moving (:data:`~rehabkit.mechanisms.ankle.interaction.TRAIL_TICKS`).
    torque_observer : ndarray, shape (2, 4)
        Each carriage's estimation observer: position, speed, disturbance and a started flag.
    interaction : ndarray
        The controller's :attr:`ObserverWork.interaction` (shared).

    Examples
    --------
    >>> SupervisorWork._fields[-3:]
    ('trail', 'torque_observer', 'interaction')
    """

    invalid: NDArray  # (2,) ticks in a row without a valid reading
    sat_time: NDArray  # (1,) time at the voltage limit so far
    stall: NDArray  # (2, 3) ticks stalling, the reading where it began, the command's sign
    history: NDArray  # (3, 3) pose_history of the estimated pose
    pts: NDArray  # (2, 3) scratch
    psi: NDArray  # (3,) the estimated pose
    observers: NDArray  # (2, 4) the controller's observer states (shared)
    phase: NDArray  # (2,) the loop's phase and rate (shared)
    soft: NDArray  # (6,) the soft bands' depth and mask, the smoothed command's magnitude, scratch
    imu: PlatformImuWork  # the sensor's platform IMU (shared)
    loads: NDArray  # (2, 2) the carriage loads of the last torque estimate (N; NaN before), ticks moving
    trail: NDArray  # (2, TRAIL_TICKS + 1) the last readings, a ring; row 0's last column counts them
    torque_observer: NDArray  # (2, 4) each carriage's estimation observer (x1, x2, d) and a started flag
    interaction: NDArray  # the controller's ObserverWork.interaction (shared): the row it followed, the torque


class LockedSupervisorWork(NamedTuple):
    """The supervisor's mutable arrays in mode 2 with psi_y locked.

    Attributes
    ----------
    invalid : ndarray, shape (2,)
    sat_time : ndarray, shape (1,)
    stall : ndarray, shape (2, 3)
        As :class:`SupervisorWork`.
    estimate : ndarray, shape (5,)
        The sensor's :class:`~rehabkit.mechanisms.ankle.signals.Estimate` (read here).
    observers, phase, soft : ndarray
        As :class:`SupervisorWork`.
    imu : PlatformImuWork
        The sensor's platform IMU (shared).
    loads, trail, torque_observer : ndarray
    interaction : ndarray
        The controller's :attr:`ObserverWork.interaction` (shared).
        As :class:`SupervisorWork`.

    Examples
    --------
    >>> LockedSupervisorWork._fields[-4:]
    ('loads', 'trail', 'torque_observer', 'interaction')
    """

    invalid: NDArray
    sat_time: NDArray
    stall: NDArray
    estimate: NDArray  # the sensor's Estimate (read here)
    observers: NDArray  # (2, 4) the controller's observer states (shared)
    phase: NDArray  # (2,) the loop's phase and rate (shared)
    soft: NDArray  # (6,) the soft bands' depth and mask, the smoothed command's magnitude, scratch
    imu: PlatformImuWork  # the sensor's platform IMU (shared)
    loads: NDArray  # (2, 2) the carriage loads of the last torque estimate (N; NaN before), ticks moving
    trail: NDArray  # (2, TRAIL_TICKS + 1) the last readings, a ring; row 0's last column counts them
    torque_observer: NDArray  # (2, 4) each carriage's estimation observer (x1, x2, d) and a started flag
    interaction: NDArray  # the controller's ObserverWork.interaction (shared): the row it followed, the torque


class StopperParams(NamedTuple):
    """How the ankle's stopper brings the drive to rest (:func:`~rehabkit.mechanisms.ankle._loop_kernels.ankle_stop`).

    Attributes
    ----------
    law : ControllerParams or LockedControllerParams
        The controller's parameters (the stopper drives the same law on its own reference).
    deceleration : float
        m/s^2.
    rest_speed : float
        m/s.
    settle_ticks : float
        Ticks at rest before the bridges brake.
    brake_ticks : float
        Ticks braked at least before the stop is complete.
    max_brake_ticks : float
        Ticks braked after which, the carriages still not still, the brake does not hold: the drive holds
        them under control (category 1 and completion), or the stop is complete as it is (category 0, or
        a reading missing).
    still_ticks : float
        Ticks without a change of the valid readings that show the braked carriages still (20 ms: one
        encoder count in 20 ms is 0.33 mm/s).
    still_tolerance : float
        A change of a reading below which it has not moved (m): half a count.
    creep : float
        Travel of a braked carriage, after twice ``brake_ticks``, beyond which the brake does not hold (m):
        five counts.
    max_ticks : float
        Ticks after which a stop brakes regardless.
    dt : float
        s.

    Examples
    --------
    >>> make_stopper(ClosedLoopOptions(), make_controller(ClosedLoopOptions())).params.max_ticks
    500.0
    """

    law: object
    deceleration: float
    rest_speed: float
    settle_ticks: float
    brake_ticks: float
    max_brake_ticks: float
    still_ticks: float
    still_tolerance: float
    creep: float
    max_ticks: float
    dt: float


class StopperWork(NamedTuple):
    """The stopper's arrays: the controller's work (shared), its deceleration plan and reference row, its phase.

    Examples
    --------
    >>> StopperWork._fields
    ('control', 'plan', 'row', 'phase', 'last')
    """

    control: ObserverWork  # the controller's, shared
    plan: NDArray  # (2, 3) per carriage: position and speed at the stop, time to standstill
    row: NDArray  # (9,) the reference row the stopper drives the law on
    phase: NDArray  # (6,) ticks at rest, braked, still; holding after a brake that slipped; where it began
    last: NDArray  # (2,) the readings of the tick before


STOP_CATEGORIES: dict[StopReason, StopCategory] = {
    StopReason.NONE: StopCategory.COMPLETION,
    StopReason.TRACKING_ERROR: StopCategory.STOP_1,
    StopReason.VOLTAGE_SATURATED: StopCategory.STOP_1,
    StopReason.NEAR_SINGULARITY: StopCategory.STOP_1,
    StopReason.SENSOR_MISSING: StopCategory.STOP_1,
    StopReason.SENSOR_ABSURD: StopCategory.STOP_1,
    StopReason.POSE_UNSOLVABLE: StopCategory.STOP_1,
    StopReason.JOINT_LIMIT: StopCategory.STOP_1,
    StopReason.STATE_INVALID: StopCategory.STOP_0,
    StopReason.EMERGENCY_STOP: StopCategory.STOP_1,
    StopReason.ACTUATOR_STALLED: StopCategory.STOP_1,
    StopReason.IMU_FAULT: StopCategory.STOP_1,
    StopReason.POSE_DISAGREES: StopCategory.STOP_1,
    StopReason.SPEED_LIMIT: StopCategory.STOP_1,
    StopReason.INTERACTION_LOAD: StopCategory.STOP_1,
    StopReason.OPERATOR_STOP: StopCategory.STOP_1,
    StopReason.DEVICE_LOST: StopCategory.STOP_0,
    StopReason.DEADLINE_MISSED: StopCategory.STOP_1,
    StopReason.DEVICE_FAULT: StopCategory.STOP_0,
    StopReason.INTERACTION_TORQUE: StopCategory.STOP_1,
}
"""The category of the ankle robot's stop for each reason; ``docs/safety.md`` gives the reasoning.

Every stop is category 1 but an invalid state (NaN in the plant's signals: nothing can be trusted, power off):
the per-actuator loop works in actuator space and decelerates each carriage to standstill on its encoder (a
carriage that lost its reading on its observer's prediction), which stops the platform sooner and closer than
the shorted motors' braking (47 ms time constant) would. A stalled actuator is category 1 too: its carriage
is already still, and decelerating the other one under control is what stops the platform twisting about the
seized one. The emergency-stop input is category 1 unless it asks for 0. The hard limits of the range of motion
(joint-limit), the speed, the interaction load and the patient's interaction torque are category 1: the signals are
valid, and a controlled
deceleration ends the motion soonest. A failed IMU and an IMU that
disagrees with the encoders are category 1 on the encoders: the one leaves them valid, and the other's likely
cause, a slipped coupling, leaves the slipped encoder reading the carriage's motion at an offset, which does not
change the speeds a deceleration works on.
"""


# --- make_* ------------------------------------------------------------------------------------------------


def _fault_times(faults: tuple[Fault, ...]) -> dict[FaultKind, NDArray]:
    times = {kind: np.full(2, np.inf) for kind in FaultKind}
    for f in faults:
        times[f.kind][f.channel] = f.time
    return times


def make_encoder(
    geometry: AnkleGeometry,
    mode: OperatingMode,
    options: ClosedLoopOptions,
    first_pose: NDArray,
    first_sliders: NDArray | None = None,
    platform: NDArray | None = None,
) -> tuple[Component, NDArray | None]:
    """The encoder sensor; in mode 2 locked also the shared one-DOF estimate (else None).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode
        A parsed mode.
    options : ClosedLoopOptions
        The actuator (encoder resolution), the period, the faults, ``quantize``.
    first_pose : ndarray, shape (3,)
        The first pose (rad).
    first_sliders : ndarray, shape (2,), optional
        The sliders there (m), which the first readings are checked against (by default from ``first_pose``).
    platform : ndarray, shape (10,), optional
        The platform's true motion, which the plant writes (a new array by default).

    Returns
    -------
    sensor : Component
        :class:`SensorParams` (mode 1) or :class:`LockedEncoderParams` with their work: the encoders and
        the platform IMU.
    estimate : ndarray or None
        Mode 2: the :class:`~rehabkit.mechanisms.ankle.signals.Estimate` array that the controller
        and the supervisor read.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> sensor, estimate = make_encoder(load_ankle("prototype"), OperatingMode.MODE_2, ClosedLoopOptions(), np.zeros(3))
    >>> type(sensor.params).__name__, estimate.round(6).tolist()
    ('LockedEncoderParams', [nan, 0.0, 0.049142, -0.034749, 0.034749])
    """
    if first_sliders is None:
        first_sliders = solve_inverse_kinematics(geometry, mode, first_pose)
    if platform is None:
        platform = np.zeros(PLATFORM_SIZE)
    times = _fault_times(options.faults)
    dt = options.gains.period
    counts = encoder_counts_per_metre(options.actuator) if options.quantize else 1e15
    encoder = EncoderParams(counts, times[FaultKind.ENCODER_DROPOUT], times[FaultKind.SENSOR_SPIKE], SPIKE_SIZE, dt,
                            options.limits.sensor_jump, times[FaultKind.COUPLING_SLIP], SLIP_SIZE)  # fmt: skip
    imu = make_platform_imu(geometry, mode, options.imu, options.attitude, first_pose, dt,
                            stuck_time=float(times[FaultKind.IMU_STUCK].min()), seed=options.imu_seed)  # fmt: skip
    fill = imu.work.fill
    last = np.array(first_sliders, dtype=float)
    if mode is not OperatingMode.MODE_2:
        return Component(SensorParams(encoder, imu.params, platform), EncoderWork(last, imu.work, fill)), None
    kin = geometry.kinematic_params(mode)
    qs0 = np.zeros(6)
    _kin_kernels.locked_slider_motion(kin, first_pose[2], np.zeros((6, 3)), qs0)
    estimate = np.array([np.nan, first_pose[2], math.hypot(qs0[2], qs0[3]), qs0[2], qs0[3]])
    params = LockedEncoderParams(encoder, kin, options.limits.sensor_jump, imu.params, platform)
    work = LockedEncoderWork(estimate, np.zeros((6, 3)), np.zeros(6), last, imu.work, fill)
    return Component(params, work), estimate


def passive_interaction() -> InteractionParams:
    """The passive mode's :class:`InteractionParams`: no admittance (the programme is followed).

    Examples
    --------
    >>> passive_interaction().admittance.cycle_ticks
    1
    """
    zeros = np.zeros(3)
    adm = admittance_params(None, zeros, zeros, zeros, zeros, zeros, zeros, cycle=(0.0, 1), end_tick=0.0, dt=1e-3)
    kin = KinematicParams(np.zeros((2, 3)), np.zeros(2), 0.0, np.zeros(2), 0, 1, 1)
    return InteractionParams(adm, kin)


def make_interaction(
    geometry: AnkleGeometry,
    mode: OperatingMode,
    options: ClosedLoopOptions,
    reference: AngleReference,
    cycle: tuple[float, int] | None,
    end_tick: int,
) -> InteractionParams:
    """The controller's admittance for ``options.interaction`` over ``reference`` (passive when None or passive).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode
    options : ClosedLoopOptions
    reference : AngleReference
        The programme's: its first pose anchors the active mode, its range is the active mode's edges.
    cycle : (float, int) or None
        Where the first repetition begins and its ticks (``TherapyProgramme.cycle``); None: the whole
        reference is one repetition.
    end_tick : int
        The programme's end.

    Returns
    -------
    InteractionParams

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.2),), repetitions=2, rate=10.0)
    >>> opts = ClosedLoopOptions(interaction=InteractionSettings("active"))
    >>> p = make_interaction(load_ankle("prototype"), OperatingMode.MODE_1, opts, prog.reference(), prog.cycle(), 1)
    >>> p.admittance.bounds[0].tolist(), round(float(np.degrees(p.admittance.bounds[2, 0])), 3)
    ([1.0, 1.0, 0.0], 11.459)
    """
    settings = options.interaction
    if settings is None or not settings.active:
        return passive_interaction()
    a = np.asarray(reference.angles, dtype=float)
    axes = np.zeros(3)
    if mode is OperatingMode.MODE_2:
        axes[2] = 1.0
    else:
        axes[:2] = 1.0
    lower, upper = options.limits.range_limits(geometry.range_of_motion)
    margin = options.limits.soft_range_margin
    inset = RANGE_OVERTRAVEL if margin is None else max(RANGE_OVERTRAVEL, margin)
    dt = options.gains.period
    if cycle is None:
        cycle = (0.0, a.shape[0])
    adm = admittance_params(settings, axes, a[0], a.min(axis=0), a.max(axis=0), lower + inset, upper - inset,
                            cycle=cycle, end_tick=float(end_tick), dt=dt)  # fmt: skip
    return InteractionParams(adm, geometry.kinematic_params(mode))


def make_controller(options: ClosedLoopOptions, estimate: NDArray | None = None,
                    fill: NDArray | None = None, interaction: InteractionParams | None = None,
                    phase: NDArray | None = None) -> Component:  # fmt: skip
    """Backstepping (6.23) + ESO (6.27) of the ankle thesis for both actuators; with mode 2's estimate, locked.

    Parameters
    ----------
    options : ClosedLoopOptions
        The gains and the actuator (its input gain and voltage limit).
    estimate : ndarray, optional
        Mode 2's shared estimate (:func:`make_encoder`).
    fill : ndarray, shape (4,), optional
        The sensor's kinematic fill (``sensor.work.fill``; by default none: NaN).
    interaction : InteractionParams, optional
        An active therapy mode (:func:`make_interaction`); passive by default.
    phase : ndarray, shape (2,), optional
        The loop's phase and rate (the assistance's memory is indexed by it); a private one by default.

    Returns
    -------
    Component
        :class:`ControllerParams` or :class:`LockedControllerParams`, with :class:`ObserverWork`.

    Examples
    --------
    >>> type(make_controller(ClosedLoopOptions()).params).__name__
    'ControllerParams'
    """
    act, gains = options.actuator, options.gains
    ad, bd = discretize_eso(gains.zeta, gains.omega_n, act.input_gain, gains.period)
    interaction = passive_interaction() if interaction is None else interaction
    law = ControllerParams(ad, bd, gains.k1, gains.k2, act.input_gain, act.voltage_limit, interaction)
    adm = admittance_state(interaction.admittance)
    shared = np.zeros(INTERACTION_SIZE)
    shared[len(Ref) : len(Ref) + adm.state.size] = adm.state
    work = ObserverWork(
        np.zeros((2, 4)),
        np.zeros(1),
        np.array([np.nan, np.nan, 0.0, 0.0]) if fill is None else fill,
        shared,
        adm.memory,
        adm.command,
        np.array([0.0, 1.0]) if phase is None else phase,
        np.zeros((1, 6)),
        np.zeros((6, 3)),
    )
    if estimate is None:
        return Component(law, work)
    return Component(LockedControllerParams(law, estimate, 1.0 if options.coordinate_locked else 0.0), work)


def make_supervisor(
    geometry: AnkleGeometry,
    mode: OperatingMode,
    options: ClosedLoopOptions,
    det_scale: float,
    first_pose: NDArray,
    estimate: NDArray | None = None,
    observers: NDArray | None = None,
    phase: NDArray | None = None,
    *,
    imu: Component | None = None,
    control: ObserverWork | None = None,
) -> Component:
    """The supervisor of ``options.limits``; with mode 2's ``estimate``, the locked form.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode
        A parsed mode.
    options : ClosedLoopOptions
    det_scale : float
        The singularity measure's unit: ``e13 e23 c`` (mode 1) or
        :func:`~rehabkit.mechanisms.ankle.plant.locked_transmission_scale` (mode 2).
    first_pose : ndarray, shape (3,)
        The first pose (rad).
    estimate : ndarray, optional
        Mode 2's shared estimate (:func:`make_encoder`).
    observers : ndarray, shape (2, 4), optional
        The controller's observer states (:attr:`ObserverWork.z`), from which the speed and the load are
        estimated; zeros (nothing estimated) by default.
    phase : ndarray, shape (2,), optional
        The loop's phase and rate (``make_loop(phase=...)``), which the soft bands slow; a private one by default.
    imu : Component, optional
        The sensor's platform IMU (``Component(sensor.params.imu, sensor.work.imu)``); by default one
        without a device (no IMU checks).
    control : ObserverWork, optional
        The controller's work (shared: the row it followed, the patient's torque handed to it); its observers are
        the ``observers`` when those are not given. A passive controller's by default.

    Returns
    -------
    Component
        :class:`SupervisorParams` with :class:`SupervisorWork` or :class:`LockedSupervisorWork`.

    Raises
    ------
    InvalidParameterError
        The soft range-of-motion margin is not narrower than a direction's hard limit.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> _, estimate = make_encoder(g, OperatingMode.MODE_2, ClosedLoopOptions(), np.zeros(3))
    >>> supervisor = make_supervisor(g, OperatingMode.MODE_2, ClosedLoopOptions(), 0.049, np.zeros(3), estimate)
    >>> type(supervisor.work).__name__
    'LockedSupervisorWork'
    """
    lim = options.limits
    dt = options.gains.period
    act = options.actuator
    rom_lower, rom_upper = lim.range_limits(geometry.range_of_motion)

    def edge(v, scale=1.0):
        return math.inf if v is None else float(v) * scale

    if imu is None:
        imu = make_platform_imu(geometry, mode, None, options.attitude, first_pose, dt)
    torque_limit, soft_torque = interaction_torque_limits(options)
    params = SupervisorParams(
        tracking_error=lim.tracking_error,
        vmax=options.actuator.voltage_limit,
        saturation_time=lim.saturation_time,
        det_limit=lim.det_a,
        reject_ticks=float(round(lim.reject_time / dt)),
        stall_voltage=0.5 * options.actuator.voltage_limit,
        stall_travel=2.0 / encoder_counts_per_metre(options.actuator),
        stall_error=STALL_ERROR,
        stall_ticks=float(max(1, round(lim.stall_time / dt))),
        dt=dt,
        kin=geometry.kinematic_params(mode),
        det_scale=det_scale,
        rom_lower=rom_lower,
        rom_upper=rom_upper,
        rom_margin=edge(lim.soft_range_margin),
        speed_limit=lim.speed,
        soft_speed=edge(lim.soft_speed),
        load_limit=lim.interaction_load,
        soft_load=edge(lim.soft_interaction_load),
        load_eta=act.j_eq / act.p,
        load_speed=act.alpha / act.p,
        soft_tracking=edge(lim.soft_tracking_error),
        soft_voltage=edge(lim.soft_voltage, act.voltage_limit),
        soft_enabled=1 if (lim.soft_bands or soft_torque is not None) else 0,
        min_rate=lim.min_reference_rate,
        rate_fall=(1.0 - lim.min_reference_rate) * dt / SLOWDOWN_TIME,
        rate_rise=min(1.0, dt / RECOVERY_TIME),
        voltage_smoothing=min(1.0, dt / VOLTAGE_SMOOTHING_TIME),
        imu=imu.params,
        pose_disagreement=lim.pose_disagreement,
        estimator=make_estimator(geometry, act, options.masses, torque_limit, soft_torque, dt),
        interactive=1 if (options.interaction is not None and options.interaction.active) else 0,
    )
    stall = np.zeros((2, 3))
    if control is None:
        control = make_controller(options).work
    z = control.z if observers is None else observers
    ph = np.array([0.0, 1.0]) if phase is None else phase
    first_loads = _first_loads(unloaded_carriage_loads(geometry, mode, first_pose, options.masses))
    if estimate is not None:
        return Component(params, LockedSupervisorWork(np.zeros(2), np.zeros(1), stall, estimate, z, ph, np.zeros(6),
                                                       imu.work, first_loads, np.zeros((2, TRAIL_TICKS + 1)),
                                                       np.zeros((2, 4)), control.interaction))  # fmt: skip
    work = SupervisorWork(np.zeros(2), np.zeros(1), stall, pose_history(first_pose), np.zeros((2, 3)), np.zeros(3),
                          z, ph, np.zeros(6), imu.work, first_loads, np.zeros((2, TRAIL_TICKS + 1)),
                          np.zeros((2, 4)), control.interaction)  # fmt: skip
    return Component(params, work)


def _first_loads(unloaded: NDArray) -> NDArray:
    """The estimate's carriage loads before the first: those of no patient (held within the first band), not
    moving."""
    return np.array([[unloaded[0], 0.0], [unloaded[1], 0.0]])


def make_stopper(options: ClosedLoopOptions, controller: Component) -> Component:
    """The stopper that brings the drive to rest, driving ``controller``'s law (and sharing its observers).

    Parameters
    ----------
    options : ClosedLoopOptions
        Its limits: the deceleration, the rest speed, the longest stop.
    controller : Component
        From :func:`make_controller`.

    Returns
    -------
    Component
        :class:`StopperParams` and :class:`StopperWork`.

    Examples
    --------
    >>> make_stopper(ClosedLoopOptions(), make_controller(ClosedLoopOptions())).params.deceleration
    2.5
    """
    lim, dt = options.limits, options.gains.period
    params = StopperParams(
        law=controller.params,
        deceleration=lim.stop_deceleration,
        rest_speed=lim.rest_speed,
        settle_ticks=float(max(1, round(SETTLE_TIME / dt))),
        brake_ticks=float(max(1, round(BRAKE_HOLD_TIME / dt))),
        max_brake_ticks=float(max(1, round(MAX_BRAKE_TIME / dt))),
        still_ticks=float(max(1, round(STILL_TIME / dt))),
        still_tolerance=0.5 / encoder_counts_per_metre(options.actuator),
        creep=5.0 / encoder_counts_per_metre(options.actuator),
        max_ticks=float(max(1, round(lim.max_stop_time / dt))),
        dt=dt,
    )
    work = StopperWork(controller.work, np.zeros((2, 3)), np.zeros(len(Ref)), np.zeros(6), np.full(2, np.nan))
    return Component(params, work)


def stop_categories() -> NDArray:
    """:data:`STOP_CATEGORIES` as the loop takes them: one category per :class:`~rehabkit.sim.safety.StopReason`.

    Returns
    -------
    ndarray of int64

    Examples
    --------
    >>> stop_categories()[[StopReason.ACTUATOR_STALLED, StopReason.STATE_INVALID]].tolist()
    [1, 0]
    """
    return np.array([int(STOP_CATEGORIES[r]) for r in StopReason], dtype=np.int64)


INTERACTION_SIZE = len(Ref) + 21 + 3
"""The length of :attr:`ObserverWork.interaction`: the row followed (``len(Ref)``), the admittance's state (21), the
patient's torque handed to the controller (3)."""


# --- building and running ----------------------------------------------------------------------------


def _references(geometry: AnkleGeometry, mode: OperatingMode, reference: AngleReference, tail: int) -> NDArray:
    """Slider references (q*, q*', q*'') and the platform references, one row per tick (n, 9), and ``tail``
    rows holding the last pose at rest."""
    a = np.asarray(reference.angles, dtype=float)
    motion = slider_motion(geometry, mode, a, reference.rates, reference.accels)
    n = a.shape[0]
    rows = np.empty((n + tail, len(Ref)))
    rows[:n, : Ref.PSI_X] = motion
    rows[:n, Ref.PSI_X :] = a
    rows[n:] = rows[n - 1]
    rows[n:, Ref.Q1_DOT : Ref.Q2_DDOT + 1] = 0.0
    return rows


def build_closed_loop(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    reference: AngleReference,
    options: ClosedLoopOptions | None = None,
    plant: AnklePlant | None = None,
) -> Loop:
    """A ready-to-run closed loop over the platform-angle ``reference`` (rad, sampled at the control period).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
        1, or 2 (the robot as built: psi_y locked).
    reference : AngleReference
        Time, angles, rates and accelerations, one row per control period.
    options : ClosedLoopOptions, optional
        Actuator, gains, supervisor limits, masses, faults; the defaults are the thesis's prototype.
    plant : AnklePlant, optional
        The plant factory: :class:`~rehabkit.mechanisms.ankle.plant.ModelPlant` by default.
    Returns
    -------
    Loop
        Run it with :meth:`~rehabkit.sim.loop.Loop.run`, or tick by tick with
        :meth:`~rehabkit.sim.loop.Loop.advance`; then :func:`result_from_record`.

    Raises
    ------
    InvalidParameterError
        The time grid is not at the control period, or a mode-2 reference moves psi_y.
    UnreachablePoseError
        A reference pose cannot be assembled.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> programme = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3),), repetitions=1, rate=10.0)
    >>> loop = build_closed_loop(load_ankle("prototype"), 1, programme.reference())
    >>> loop.advance(3000), loop.finished
    (3000, False)
    >>> result = result_from_record(loop)  # the first 3 s
    >>> len(result.record), result.metrics["duration_s"]
    (3000, 3.0)
    """
    m = check_mode(geometry, mode)
    opts = ClosedLoopOptions() if options is None else options
    plant = ModelPlant() if plant is None else plant
    t = np.asarray(reference.time, dtype=float)
    dt = opts.gains.period
    if t.ndim != 1 or t.size < 2 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise InvalidParameterError(f"time must be a grid with the control period {dt} s")
    tail = int(round(max(TAIL_TIME, opts.limits.max_stop_time + MAX_BRAKE_TIME + 0.2) / dt))
    ref = _references(geometry, m, reference, tail)
    end_tick = ref.shape[0] - tail
    if m is OperatingMode.MODE_2:  # the built robot: psi_y locked, one DOF (D21)
        check_locked_pose(m, ref[:, Ref.PSI_X : Ref.PSI_Z + 1])
        det_scale = locked_transmission_scale(geometry)
    else:
        det_scale = geometry.e13 * geometry.e23 * geometry.c
    first_pose = ref[0, Ref.PSI_X : Ref.PSI_Z + 1].copy()
    platform = np.zeros(PLATFORM_SIZE)  # the plant writes the platform's motion, the IMU reads it
    phase = np.array([0.0, 1.0])  # the loop's phase and rate: the supervisor slows it, a patient follows it
    patient = None
    if opts.patient is not None:  # the programme's angle rates, which a patient's "follow" effort reads at the phase
        rates = np.zeros((ref.shape[0], 3))
        rates[: len(t)] = np.asarray(reference.rates, dtype=float)
        patient = patient_params(opts.patient, rates, phase)
    start = PlantStart(
        geometry=geometry,
        mode=m,
        masses=opts.masses,
        actuator=opts.actuator,
        dt=dt,
        first_pose=first_pose,
        stall_time=_fault_times(opts.faults)[FaultKind.ACTUATOR_STALL],
        passive_torque=opts.passive_torque,
        det_scale=det_scale,
        first_sliders=ref[0, Ref.Q1 : Ref.Q2 + 1].copy(),
        bridge=opts.bridge,
        platform=platform,
        patient=patient,
    )
    built = plant.build(start)
    sensor, estimate = make_encoder(geometry, m, opts, first_pose, ref[0, Ref.Q1 : Ref.Q2 + 1], platform)
    interaction = make_interaction(geometry, m, opts, reference, opts.repetition, end_tick)
    controller = make_controller(opts, estimate, sensor.work.fill, interaction, phase)
    imu = Component(sensor.params.imu, sensor.work.imu)
    supervisor = make_supervisor(geometry, m, opts, det_scale, first_pose, estimate, controller.work.z, phase,
                                 imu=imu, control=controller.work)  # fmt: skip
    # a programme the soft bands may slow takes up to 1/min_reference_rate times its ticks: the record has room
    slowed = int(math.ceil(end_tick / opts.limits.min_reference_rate)) - end_tick if opts.limits.soft_bands else 0
    n_record = ref.shape[0] + slowed
    scaling = np.zeros(len(Ref), np.int64)
    scaling[Ref.Q1_DOT : Ref.Q2_DOT + 1] = 1
    scaling[Ref.Q1_DDOT : Ref.Q2_DDOT + 1] = 2
    loop = make_loop(
        built.kernel,
        ref,
        dt,
        plant=built.component,
        sensor=sensor,
        controller=controller,
        supervisor=supervisor,
        x0=built.x0,
        aux0=built.aux0,
        names=ANKLE_SIGNALS,
        stopper=make_stopper(opts, controller),
        categories=stop_categories(),
        end_tick=end_tick,
        time=np.concatenate([t, t[-1] + dt * np.arange(1, tail + slowed + 1)]),
        keepalive=tuple(built.keepalive),
        meta={
            "plant": built.name,
            "actuator": opts.actuator,
            "limits": opts.limits,
            "range_of_motion": geometry.range_of_motion,
            "imu_every": int(sensor.params.imu.every),
            "patient": None if opts.patient is None else opts.patient.name,
            "therapy_mode": "passive" if opts.interaction is None else opts.interaction.mode.label,
        },  # fmt: skip
        record_ticks=n_record,
        phase=phase,
        reference_scaling=scaling,
    )
    for fault in opts.faults:  # the emergency-stop input, pressed at its time (a category-1 stop)
        if fault.kind is FaultKind.EMERGENCY_STOP:
            loop.data.inputs[:] = (float(StopCategory.STOP_1) + 1.0, fault.time, 0.0)
    return loop


def run_closed_loop(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    reference: AngleReference,
    options: ClosedLoopOptions | None = None,
    plant: AnklePlant | None = None,
) -> ClosedLoopResult:
    """Simulate the closed loop over ``reference`` and compute its metrics (see :func:`build_closed_loop`).

    The plant starts at rest at the reference's first pose.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
        1, or 2 (the robot as built: psi_y locked).
    reference : AngleReference
        One row per control period.
    options : ClosedLoopOptions, optional
    plant : AnklePlant, optional
        :class:`~rehabkit.mechanisms.ankle.plant.ModelPlant` by default.

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    InvalidParameterError, UnreachablePoseError
        As :func:`build_closed_loop`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3, 0.2),), repetitions=1,
    ...                         rate=10.0)
    >>> result = run_closed_loop(load_ankle("prototype"), 1, prog.reference())
    >>> result.stop_reason.label, round(result.metrics["max_actuator_error_mm"], 3) < 0.1
    ('none', True)

    An encoder that stops answering at 2 s is bridged for 5 ms, then stops the run (category 1): the drive
    decelerates to rest and the bridges brake:

    >>> from rehabkit.sim.safety import parse_fault
    >>> faulty = ClosedLoopOptions(faults=(parse_fault("encoder-dropout@2"),))
    >>> result = run_closed_loop(load_ankle("prototype"), 1, prog.reference(), faulty)
    >>> result.stop_reason.label, result.stop_time, result.metrics["stop_category"], result.metrics["ended_braked"]
    ('sensor-missing', 2.005, 'category 1', True)
    """
    loop = build_closed_loop(geometry, mode, reference, options, plant)
    loop.run()
    return result_from_record(loop)


@dataclass
class ClosedLoopResult(RecordedRun):
    """Everything a run recorded (SI; columns by name in :attr:`record`) and its metrics (human units).

    The arrays (:class:`~rehabkit.sim.record.RecordedRun`): ``time`` (n,); ``reference`` (n, 9), the slider
    references q*, q*', q*'' (two each) and the desired angles (:class:`~rehabkit.mechanisms.ankle.signals.Ref`);
    ``state`` (n, 6) q1, q2, q1', q2', i1, i2; ``measured`` (n, 2) the encoder readings; ``command`` (n, 4)
    the voltages (``voltage``) and the bridges' modes (``bridge_modes``); ``aux`` (n, 24)
    (:class:`~rehabkit.mechanisms.ankle.signals.Aux`); ``status``. The rows after ``record.end_tick`` are
    the tail in which the drive came to rest.

    Attributes
    ----------
    record : Record
        Every signal of every tick (:data:`~rehabkit.mechanisms.ankle.signals.ANKLE_SIGNALS`).
    metrics : dict
        ``duration_s``, ``max_actuator_error_mm``, ``rms_actuator_error_mm``,
        ``max_true_actuator_error_mm``, ``max_platform_error_deg`` (forward kinematics of the
        encoders, thesis Fig. 6.10c), ``max_voltage_V``, ``max_load_N``, ``time_at_voltage_limit_s``,
        ``max_speed_mm_s``, ``max_motor_speed_rpm``, ``stopped``, ``stop_reason``, ``stop_time_s``,
        ``stop_category``, ``ended_braked``, ``programme_s`` (the tracking figures are over it), ``standstill_s``,
        ``travel_after_halt_mm``, ``platform_travel_after_halt_deg`` (from the halt, on the true state),
        ``time_at_voltage_limit_pct``, ``voltage_sign_changes_per_s``, ``voltage_rms_above_50hz_V`` (over the
        programme), ``copper_loss_J`` (over the record), ``imu_orientation_error_rms_deg``,
        ``imu_orientation_error_max_deg`` (the IMU's estimate against the true platform) and
        ``max_imu_disagreement_deg`` (against the encoders) over the programme (None without an IMU),
        ``soft_limit_warnings`` (the soft bands the run entered:
        ``{"limit", "first_s", "duration_s"}`` each), ``min_reference_rate`` (the least rate kappa the programme
        was played at, 1 when never slowed), ``programme_stretch_s`` (how much longer the programme took than
        programmed), ``plant``, and ``max_constraint_violation_m`` on the MuJoCo plant.
    plant : str
        The plant's name.
    limits : list of dict
        The supervised quantities' hard and soft limits the run used (:func:`limits_table`; empty when not known).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> programme = TherapyProgramme(mode=2, movements=(Movement("inversion-eversion", 0.2, 0.2),), repetitions=1,
    ...                              rate=10.0)
    >>> result = run_closed_loop(load_ankle("prototype"), 2, programme.reference())  # mode 2 as built
    >>> result.stop_reason.label, result.record.end_tick, result.state.shape[1], result.voltage.shape[1]
    ('none', 7500, 6, 2)
    >>> metrics = result.metrics  # the programme's 7500 ticks, then the drive coming to rest
    >>> metrics["max_actuator_error_mm"] < 1.0, metrics["max_platform_error_deg"] < 0.5, metrics["stop_category"]
    (True, True, 'completion')
    """

    record: Record
    metrics: dict = field(default_factory=dict)
    plant: str = "model"
    limits: list = field(default_factory=list)

    @property
    def voltage(self) -> NDArray:
        """(n, 2): the motor voltages the controller commands (0 while a bridge brakes)."""
        return self.record.command[:, :2]

    @property
    def bridge_modes(self) -> NDArray:
        """(n, 2): each H-bridge's :class:`~rehabkit.actuators.hbridge.BridgeMode` (0 drive, 1 brake, 2 coast)."""
        return self.record.command[:, 2:4]

    @property
    def currents(self) -> NDArray:
        """(n, 2): the motors' armature currents (A)."""
        return self.record.state[:, 4:6]

    @property
    def platform_angles(self) -> NDArray:
        """(n, 3) true platform angles."""
        return self.aux[:, Aux.PSI_X : Aux.PSI_Z + 1]

    @property
    def estimated_angles(self) -> NDArray:
        """(n, 3) the pose estimated from the encoders."""
        return self.aux[:, Aux.PSI_X_ESTIMATED : Aux.PSI_Z_ESTIMATED + 1]

    @property
    def encoders(self) -> NDArray:
        """(n, 2): the encoders' readings (m; NaN when missing or rejected)."""
        return self.record.measured[:, :2]

    @property
    def imu_readings(self) -> NDArray:
        """(n, 6): the platform IMU's gyroscope (rad/s) and accelerometer (m/s^2) readings, X, Y, Z each."""
        return self.record.measured[:, 2:8]

    @property
    def imu_angles(self) -> NDArray:
        """(n, 3): the platform pose of the IMU's attitude estimate (rad)."""
        return self.aux[:, Aux.PSI_X_IMU : Aux.PSI_Z_IMU + 1]

    @property
    def imu_orientation_error(self) -> NDArray:
        """(n,): the angle between the IMU's orientation estimate and the true platform's (rad)."""
        return rotation_between(self.platform_angles, self.imu_angles)

    @property
    def loads(self) -> NDArray:
        """(n, 2) carriage loads (N)."""
        return self.aux[:, Aux.LOAD_1 : Aux.LOAD_2 + 1]

    @property
    def constraint_violation(self) -> NDArray:
        """Loop-closure error of the plant (m): 0 for the analytic model, MuJoCo's for the multibody plant."""
        return self.record["loop_closure_error"]


def result_from_record(loop: Loop) -> ClosedLoopResult:
    """The record of a loop built by :func:`build_closed_loop`, as far as it has run, and its metrics.

    Parameters
    ----------
    loop : Loop
        Built by :func:`build_closed_loop` (its ``meta`` names the plant and the actuator).

    Returns
    -------
    ClosedLoopResult

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import named_profile
    >>> mode, reference = named_profile("flexion-test")
    >>> loop = build_closed_loop(load_ankle("prototype"), mode, reference)
    >>> loop.advance(2000), result_from_record(loop).metrics["duration_s"]  # the first 2 s of the physical test
    (2000, 2.0)
    """
    act = loop.meta.get("actuator") or ScrewActuator()
    result = ClosedLoopResult(record=loop.record(), plant=loop.meta.get("plant", "model"))
    if loop.meta.get("limits") is not None:
        result.limits = limits_table(loop.meta["limits"], loop.meta["range_of_motion"], act.voltage_limit)
    result.metrics = _metrics(result, act, float(loop.model.dt), int(loop.meta.get("imu_every", 1)))
    if loop.meta.get("patient") is not None:
        result.metrics["simulated_patient"] = loop.meta["patient"]
        result.metrics.update(patient_torque_metrics(result))
    mode = loop.meta.get("therapy_mode", "passive")
    result.metrics["therapy_mode"] = mode
    if mode != "passive":
        result.metrics.update(interaction_metrics(result))
    return result


def _programme_ticks(rec: Record) -> int:
    """The ticks of the programme a record ran: to its stop if it stopped, else to the programme's end."""
    n = rec.end_tick if rec.stop_tick is None else rec.stop_tick
    return len(rec.time) if n is None else n


def interaction_metrics(result: ClosedLoopResult) -> dict:
    """What an active therapy mode did, per angle the mode moves (human units).

    Over the programme (to the stop, if it stopped): ``psi_x_deviation_rms_deg`` and ``..._max_deg``, the platform's
    deviation from the programme's pose (the freedom the admittance gave the patient);
    ``psi_x_robot_torque_mean_Nm``, the mean magnitude of the robot's torque on the foot (the patient's torque on the
    platform, reversed) while the programme moves; ``psi_x_assistance_mean_Nm``, the mean magnitude of the assistive
    torque the assist-as-needed mode learnt (0 in the other modes); and with a simulated patient (whose torque the
    record knows) ``psi_x_felt_stiffness_Nm_per_rad``: the slope of the patient's torque against the deviation, by
    least squares with the deviation's rate and a constant (the stiffness the patient feels in the resistive mode).

    Parameters
    ----------
    result : ClosedLoopResult

    Returns
    -------
    dict

    Examples
    --------
    >>> from rehabkit.control.admittance import InteractionSettings
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.patient import load_patient
    >>> from rehabkit.patient.model import Effort
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.05, 0.05),), repetitions=1,
    ...                         rate=3.0)
    >>> pushing = load_patient("normal").with_effort(Effort("flexion-extension", "sine", 6.0, frequency=0.2))
    >>> options = ClosedLoopOptions(patient=pushing, interaction=InteractionSettings("resistive", stiffness=40.0))
    >>> r = run_closed_loop(load_ankle("prototype"), 1, prog.reference(), options)
    >>> r.metrics["therapy_mode"], 36.0 < r.metrics["psi_x_felt_stiffness_Nm_per_rad"] < 44.0
    ('resistive', True)
    """
    rec = result.record
    n = _programme_ticks(rec)
    aux, ref = result.aux[:n], result.reference[:n]
    moving_axes = [i for i in range(3) if np.ptp(ref[:, Ref.PSI_X + i]) > 0.0
                   or max_abs(aux[:, Aux.PSI_X + i] - ref[:, Ref.PSI_X + i]) > 1e-4]  # fmt: skip
    out = {}
    dt = rec.dt
    for i in moving_axes:
        name = ("psi_x", "psi_y", "psi_z")[i]
        dev = aux[:, Aux.PSI_X + i] - ref[:, Ref.PSI_X + i]
        rate = np.gradient(ref[:, Ref.PSI_X + i], dt) if n > 1 else np.zeros(n)
        moving = np.abs(rate) > 1e-3
        robot = -aux[:, Aux.PATIENT_X + i]
        out[f"{name}_deviation_rms_deg"] = round(math.degrees(rms(dev)), 3)
        out[f"{name}_deviation_max_deg"] = round(math.degrees(max_abs(dev)), 3)
        out[f"{name}_robot_torque_mean_Nm"] = round(float(np.mean(np.abs(robot[moving]))) if moving.any() else 0.0, 3)
        assist = aux[:, Aux.ASSISTANCE_X + i]
        out[f"{name}_assistance_mean_Nm"] = round(float(np.mean(np.abs(assist[moving]))) if moving.any() else 0.0, 3)
        if result.metrics.get("simulated_patient") is not None and n > 10 and np.ptp(dev) > 0.0:
            x = np.column_stack([dev, np.gradient(dev, dt), np.ones(n)])
            coef = np.linalg.lstsq(x, aux[:, Aux.PATIENT_X + i], rcond=None)[0]
            out[f"{name}_felt_stiffness_Nm_per_rad"] = round(float(coef[0]), 2)
    return out


def patient_torque_metrics(result: ClosedLoopResult) -> dict:
    """How the sensorless estimate of a simulated patient's torque followed the true one, per moving angle.

    Over the programme (to the stop, if it stopped) from its first second, the observers' start: per angle whose
    true torque is not zero, ``patient_torque_psi_x_peak_Nm``, ``..._estimate_rms_error_Nm`` and
    ``..._estimate_lag_ms`` (:func:`rehabkit.mechanisms.ankle.interaction.estimate_accuracy`).

    Parameters
    ----------
    result : ClosedLoopResult

    Returns
    -------
    dict

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.patient import load_patient
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3, 0.2),), repetitions=1, rate=5.0)
    >>> options = ClosedLoopOptions(patient=load_patient("normal"))
    >>> r = run_closed_loop(load_ankle("prototype"), 1, prog.reference(), options)
    >>> r.metrics["simulated_patient"], sorted(patient_torque_metrics(r))[:2]
    ('normal', ['patient_torque_psi_x_estimate_lag_ms', 'patient_torque_psi_x_estimate_rms_error_Nm'])
    """
    rec = result.record
    n = _programme_ticks(rec)
    start = min(int(round(1.0 / rec.dt)), max(0, n - 20))
    out = {}
    for axis, name in ((0, "psi_x"), (1, "psi_y"), (2, "psi_z")):
        true = result.aux[start:n, Aux.PATIENT_X + axis]
        if n - start < 20 or not np.abs(true).max() > 0.0:
            continue
        m = estimate_accuracy(true, result.aux[start:n, Aux.PATIENT_X_ESTIMATED + axis], rec.dt)
        out[f"patient_torque_{name}_peak_Nm"] = round(m["peak_Nm"], 4)
        out[f"patient_torque_{name}_estimate_rms_error_Nm"] = round(m["rms_error_Nm"], 4)
        out[f"patient_torque_{name}_estimate_lag_ms"] = round(m["lag_s"] * 1e3, 1)
    return out


def soft_limit_warnings(mask: NDArray, dt: float, t0: float = 0.0) -> list[dict]:
    """The soft bands a run entered, from its record's ``soft_limits`` column: which, when first, for how long.

    Parameters
    ----------
    mask : ndarray, shape (n,)
        :attr:`~rehabkit.mechanisms.ankle.signals.Aux.SOFT_LIMITS` per tick (a bitmask of
        :class:`~rehabkit.sim.safety.SoftLimit`).
    dt : float
        The control period (s).
    t0 : float
        The time of the first tick (s).

    Returns
    -------
    list of dict
        ``{"limit": label, "first_s": s, "duration_s": s}`` per band entered, in :class:`SoftLimit` order.

    Examples
    --------
    >>> soft_limit_warnings(np.array([0, 2, 2, 3, 0, 2.0]), 0.001)
    [{'limit': 'range-of-motion', 'first_s': 0.003, 'duration_s': 0.001}, {'limit': 'speed', 'first_s': 0.001, \
'duration_s': 0.004}]
    """
    bits = np.nan_to_num(np.asarray(mask, dtype=float)).astype(np.int64)
    out = []
    if not bits.any():
        return out
    for limit in SoftLimit:
        on = np.flatnonzero(bits & limit.bit)
        if on.size:
            out.append({"limit": limit.label, "first_s": round(t0 + float(on[0]) * dt, 9),
                        "duration_s": round(float(on.size) * dt, 9)})  # fmt: skip
    return out


def rotation_between(a: NDArray, b: NDArray) -> NDArray:
    """(n,): the angle (rad) of the rotation between the platform poses ``a`` and ``b`` (n, 3) of either mode.

    Examples
    --------
    >>> round(float(np.degrees(rotation_between(np.zeros((1, 3)), np.radians([[3.0, 4.0, 0.0]]))[0])), 4)
    4.9996
    """
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or b.shape != a.shape:
        raise InvalidParameterError(f"poses must be (n, 3) each, got {a.shape} and {b.shape}")
    out = np.empty(a.shape[0])
    _imu_kernels.rotation_errors(a, b, out)
    return out


def _imu_metrics(r: ClosedLoopResult, n: int, every: int) -> dict:
    """The IMU's orientation error against the true platform, at its samples (every ``every`` ticks: the
    estimate is held between them), and its disagreement with the encoders, over the programme (its first
    ``n`` ticks); None without an IMU."""
    angles = r.imu_angles[0:n:every]
    ok = np.isfinite(angles).all(axis=1) & np.isfinite(r.imu_readings[0:n:every]).all(axis=1)
    if not ok.any():
        return {"imu_orientation_error_rms_deg": None, "imu_orientation_error_max_deg": None,
                "max_imu_disagreement_deg": None}  # fmt: skip
    truth = r.platform_angles[0:n:every]
    err = rotation_between(truth, angles) if ok.all() else rotation_between(truth[ok], angles[ok])
    return {
        "imu_orientation_error_rms_deg": math.degrees(float(np.sqrt(np.mean(err**2)))),
        "imu_orientation_error_max_deg": math.degrees(float(err.max())),
        "max_imu_disagreement_deg": math.degrees(float(np.nanmax(r.aux[:n, Aux.IMU_DISAGREEMENT]))),
    }


STANDSTILL_SPEED = 5e-4
"""Both carriages below this speed (m/s, 0.5 mm/s) on the true plant: the drive is at standstill."""


def time_to_standstill(result: ClosedLoopResult, tick: int) -> float | None:
    """Seconds from ``tick`` until both TRUE carriage speeds stay below :data:`STANDSTILL_SPEED` to the record's end.

    Parameters
    ----------
    result : ClosedLoopResult
    tick : int
        Where to count from (a fault's tick, the halt).

    Returns
    -------
    float or None
        None when the record ends with a carriage still moving.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.sim.safety import parse_fault
    >>> from rehabkit.trajectories.therapy import named_profile
    >>> mode, reference = named_profile("flexion-test")
    >>> faulty = ClosedLoopOptions(faults=(parse_fault("emergency-stop@2.5"),))
    >>> result = run_closed_loop(load_ankle("prototype"), mode, reference, faulty)
    >>> time_to_standstill(result, 2500) <= 0.3
    True
    """
    speed = np.abs(result.state[tick:, 2:4]).max(axis=1)
    moving = np.flatnonzero(~(speed < STANDSTILL_SPEED))  # NaN counts as moving
    if moving.size and moving[-1] == speed.size - 1:
        return None
    return float((moving[-1] + 1 if moving.size else 0) * result.record.dt)


def _rest_metrics(r: ClosedLoopResult) -> dict:
    """How the drive came to rest from the halt (a stop, or the programme's end), on the TRUE plant state."""
    halt = r.record.halt_tick
    after = r.state[halt:] if halt is not None else r.state[:0]
    if halt is None or not (np.isfinite(after).all() and np.isfinite(r.platform_angles[halt:]).all()):
        return {"standstill_s": None, "travel_after_halt_mm": None, "platform_travel_after_halt_deg": None}
    still = time_to_standstill(r, halt)
    travel = np.abs(r.state[halt:, :2] - r.state[halt, :2]).max()
    turn = np.abs(r.platform_angles[halt:] - r.platform_angles[halt]).max()
    return {"standstill_s": still, "travel_after_halt_mm": float(travel) * 1e3,
            "platform_travel_after_halt_deg": math.degrees(float(turn))}  # fmt: skip


def _drive_metrics(r: ClosedLoopResult, act: ScrewActuator, dt: float, n: int) -> dict:
    """What the motors see: the command's chatter over the programme (its first ``n`` ticks), the copper losses
    over the whole record."""
    u = r.voltage[:n]
    vmax = act.voltage_limit
    changes, at_limit, at_limit_all, square = _metric_kernels.command_statistics(
        r.voltage, r.currents, n, vmax * (1 - 1e-9), vmax - 1e-9
    )
    changes /= u.shape[1]  # per channel
    # the mean square above 50 Hz from the one-sided spectrum (Parseval): each bin but 0 and Nyquist counts twice
    power = np.abs(np.fft.rfft(u - u.mean(axis=0), axis=0)) ** 2
    weight = np.full(power.shape[0], 2.0)
    weight[0] = 1.0
    if n % 2 == 0:
        weight[-1] = 1.0
    weight[np.fft.rfftfreq(n, dt) <= 50.0] = 0.0
    high_ms = float((weight @ power).sum()) / (n * n * u.shape[1])
    return {
        "time_at_voltage_limit_s": at_limit_all * dt,  # over the whole record (sim.metrics.time_at_limit)
        "time_at_voltage_limit_pct": 100.0 * at_limit / n,
        "voltage_sign_changes_per_s": float(changes / (n * dt)),
        "voltage_rms_above_50hz_V": math.sqrt(high_ms),
        "copper_loss_J": float(square * act.armature_resistance * dt),
    }


def _metrics(r: ClosedLoopResult, act: ScrewActuator, dt: float, every: int = 1) -> dict:
    rec = r.record
    # tracking is measured over the programme, before the drive began coming to rest (a stop's own
    # reference, and the tail after the programme's end, are not the programme's)
    n = min(len(rec), rec.end_tick if rec.end_tick is not None else len(rec))
    if rec.halt_tick is not None:
        n = max(1, min(n, rec.halt_tick))
    measured, reference = r.encoders[:n], r.reference[:n]
    valid = ~np.isnan(measured).any(axis=1)
    err = measured - reference[:, :2]
    true_err = r.state[:n, :2] - reference[:, :2]
    # platform error from the forward kinematics of the encoder readings (thesis Fig. 6.10c), while
    # the supervisor was estimating the pose
    perr = r.estimated_angles[:n] - reference[:, Ref.PSI_X : Ref.PSI_Z + 1]
    if not valid.all():  # masks copy: only when a reading was missing
        err = err[valid]
        perr = perr[valid]
    category = rec.stop_category
    aux = r.aux
    rate = aux[: len(rec), Aux.REFERENCE_RATE] if aux.shape[1] > Aux.SOFT_LIMITS else np.ones(len(rec))
    mask = aux[: len(rec), Aux.SOFT_LIMITS] if aux.shape[1] > Aux.SOFT_LIMITS else np.zeros(len(rec))
    played = rate[:n]
    slowed = bool(np.any(played < 1.0))
    speed = _metric_kernels.columns_abs_max(rec.state, 2, 4, len(rec))
    return {
        "duration_s": float(r.time[-1] + dt - r.time[0]),
        "programme_s": float(n * dt),
        "max_actuator_error_mm": max_abs(err) * 1e3,
        "rms_actuator_error_mm": float(rms(err)) * 1e3,
        "max_true_actuator_error_mm": max_abs(true_err) * 1e3,
        "max_platform_error_deg": math.degrees(max_abs(perr)),
        "max_voltage_V": _metric_kernels.columns_abs_max(rec.command, 0, 2, len(rec)),
        "max_load_N": _metric_kernels.columns_abs_max(rec.aux, Aux.LOAD_1, Aux.LOAD_2 + 1, len(rec)),
        "max_speed_mm_s": speed * 1e3,
        "max_motor_speed_rpm": speed * 60.0 / act.lead,
        "stopped": r.stop_reason is not StopReason.NONE,
        "stop_reason": None if r.stop_reason is StopReason.NONE else r.stop_reason.label,
        "stop_time_s": r.stop_time,
        "stop_category": None if category is None else category.label,
        "ended_braked": bool(np.all(r.bridge_modes[-1] == 1.0)),
        **_rest_metrics(r),
        **_drive_metrics(r, act, dt, n),
        **_imu_metrics(r, n, every),
        "soft_limit_warnings": soft_limit_warnings(mask, dt, float(r.time[0])),
        "min_reference_rate": float(played.min()) if slowed else 1.0,
        "programme_stretch_s": float(np.sum(1.0 - played) * dt) if slowed else 0.0,
        "plant": r.plant,
    } | ({"max_constraint_violation_m": max_abs(r.constraint_violation)} if r.plant == "mujoco" else {})
