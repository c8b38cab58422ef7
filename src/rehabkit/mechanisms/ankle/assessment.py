"""Assessment on the ankle robot: passive range of motion, joint stiffness and spasticity, without a force sensor.

The procedure is a clinician's, run by the robot on the patient's torque as the supervisor estimates it
(:mod:`rehabkit.mechanisms.ankle.interaction`):

* **passive range of motion and stiffness**, per direction: a slow ramp (:data:`ROM_SPEED`, 2 deg/s: below any
  stretch reflex's threshold) from the neutral pose until the estimated torque reaches the threshold
  (:data:`ROM_THRESHOLD`). The ramp ends by the interaction-torque limit, set to the threshold: a category-1 stop,
  the drive decelerating under control, as every limit does. The range of motion is the encoders' angle at that
  tick; the stiffness the least-squares slope of the resisting torque against the angle moved, over the ramp's
  constant-speed part (the L-ROM and L-STIFF of the Lokomat measure the same quantities with a force sensor);
* **spasticity**, per direction: ramps at several speeds (:data:`SPASTICITY_SPEEDS`) over the range just
  measured. The velocity-dependent resistance is the torque beyond the slow ramp's at the same angle; a catch is
  where it first exceeds :data:`CATCH_TORQUE` for :data:`CATCH_TIME`. The resistance past the catch grows with the
  speed above the reflex's threshold, ``R = b v + G (v - v_th)``: a line through the speeds with a catch gives the
  gain ``G`` and the speed threshold ``v_th`` (``b``, the joint's damping, from the speeds without one).

The robot's drive limits the stretch speeds to what its screws give (about 36 deg/s unloaded at the built ratio):
a reflex whose threshold lies beyond the fastest ramp cannot be found on it; the report says so.

Nothing here reads the simulated patient's parameters: :func:`assess_patient` measures, and
:func:`rehabkit.patient.truth` gives the true values the tests compare with.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle.closed_loop import AnklePlant, ClosedLoopOptions, ClosedLoopResult, run_closed_loop
from rehabkit.mechanisms.ankle.geometry import DIRECTIONS, AnkleGeometry, OperatingMode, check_mode
from rehabkit.mechanisms.ankle.signals import Aux
from rehabkit.patient.model import AXES, PatientModel
from rehabkit.sim.safety import StopReason
from rehabkit.trajectories.therapy import AngleReference

__all__ = [
    "ROM_THRESHOLD",
    "ROM_SPEED",
    "SPASTICITY_SPEEDS",
    "CATCH_TORQUE",
    "CATCH_TIME",
    "AssessmentOptions",
    "DirectionResult",
    "SpasticityResult",
    "Assessment",
    "direction_name",
    "ramp_reference",
    "assess_patient",
    "MODE_AXES",
]

ROM_THRESHOLD = 8.0
"""The torque (N m) at which a slow ramp ends: the passive range of motion's end (clinical protocols use 5-10 N m)."""

ROM_SPEED = math.radians(2.0)
"""The slow ramp's speed (rad/s): below the stretch reflex's threshold of any patient the robot can assess."""

SPASTICITY_SPEEDS = tuple(math.radians(v) for v in (3.0, 6.0, 9.0, 12.0, 15.0))
"""The stretch speeds (rad/s) of the spasticity ramps: up to 15 deg/s, within the drive's 36 deg/s with the
patient's torque and the margin the supervisor's speed limit needs."""

CATCH_TORQUE = 0.5
"""The velocity-dependent resistance (N m) beyond the slow ramp's that counts as a catch: twice the estimate's
scatter on a constant-speed ramp."""

CATCH_TIME = 0.02
"""How long (s) the resistance must stay above :data:`CATCH_TORQUE` to count as a catch."""

SETTLE_TIME = 0.1
"""The resistance past a catch is read from this long (s) after it: the estimation observer follows a step of the
load within about 3/w (:data:`~rehabkit.mechanisms.ankle.interaction.OBSERVER_BANDWIDTH`: 38 ms) without
overshoot, and is settled to 1 % after 0.1 s."""

ACCELERATION_TIME = 0.3
"""The ramps' smooth start and end (s): the speed follows a quintic smoothstep to and from its constant value."""

DWELL_TIME = 0.5
"""The ramps' rest at their start and end (s)."""

SPASTICITY_START = math.radians(5.0)
"""The spasticity ramps begin this far (rad) on the other side of neutral, so that they are at speed past it."""

RANGE_MARGIN = math.radians(2.0)
"""The spasticity ramps end this far (rad) inside the measured range of motion."""

MODE_AXES = {OperatingMode.MODE_1: (0, 1), OperatingMode.MODE_2: (2,)}
"""The anatomical axes each mode can assess: flexion and abduction (mode 1), inversion (mode 2, psi_y locked)."""


def direction_name(axis: int, direction: int) -> str:
    """The anatomical name of moving ``axis`` (0 psi_x, 1 psi_y, 2 psi_z) in ``direction`` (+-1).

    Examples
    --------
    >>> direction_name(0, -1), direction_name(2, -1)
    ('dorsiflexion', 'inversion')
    """
    return next(d.name for d in DIRECTIONS if d.axis == axis and d.sign == direction)


def ramp_reference(axis: int, start: float, end: float, speed: float, dt: float = 1e-3) -> AngleReference:
    """A ramp of one angle from ``start`` to ``end`` (rad) at ``speed`` (rad/s), with rests and smooth ends.

    The speed rises along a quintic smoothstep over :data:`ACCELERATION_TIME`, stays constant, and falls the same
    way; the ramp rests :data:`DWELL_TIME` at each end.

    Parameters
    ----------
    axis : int
        0 psi_x, 1 psi_y, 2 psi_z.
    start, end : float
        rad.
    speed : float
        rad/s, positive.
    dt : float
        The control period (s).

    Returns
    -------
    AngleReference

    Raises
    ------
    InvalidParameterError
        A speed not positive, or a ramp too short for its smooth ends.

    Examples
    --------
    >>> ref = ramp_reference(0, 0.0, math.radians(20.0), math.radians(2.0))
    >>> end, peak = math.degrees(ref.angles[-1, 0]), math.degrees(ref.rates.max())
    >>> round(float(ref.time[-1]), 3), round(end, 6), round(peak, 6)
    (11.3, 20.0, 2.0)
    """
    if not (math.isfinite(speed) and speed > 0.0):
        raise InvalidParameterError(f"ramp speed = {speed!r} rad/s must be positive (limit > 0 rad/s)")
    distance = abs(end - start)
    ta = ACCELERATION_TIME
    if distance < speed * ta:
        raise InvalidParameterError(
            f"ramp distance = {math.degrees(distance):.3g} deg is too short for its speed (limit >= "
            f"{math.degrees(speed * ta):.3g} deg)"
        )
    d = 1.0 if end > start else -1.0
    cruise = (distance - speed * ta) / speed  # the smooth ends each cover speed * ta / 2
    total = 2 * DWELL_TIME + 2 * ta + cruise
    t = np.arange(0.0, total + 0.5 * dt, dt)
    n = t.size

    def smooth(tau):  # position, speed and acceleration of the smoothstep's speed profile, per unit speed
        s = np.clip(tau / ta, 0.0, 1.0)
        pos = ta * (2.5 * s**4 - 3.0 * s**5 + s**6)
        vel = 10 * s**3 - 15 * s**4 + 6 * s**5
        acc = (30 * s**2 - 60 * s**3 + 30 * s**4) / ta * ((tau >= 0) & (tau <= ta))
        return pos, vel, acc

    t1 = t - DWELL_TIME
    p1, v1, a1 = smooth(t1)
    t2 = t - (DWELL_TIME + ta + cruise)
    p2, v2, a2 = smooth(t2)
    moved = speed * (p1 + np.maximum(t1 - ta, 0.0) - p2 - np.maximum(t2 - ta, 0.0))
    rate = speed * (v1 - v2)
    accel = speed * (a1 - a2)
    angles, rates, accels = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    angles[:, axis] = start + d * moved
    rates[:, axis] = d * rate
    accels[:, axis] = d * accel
    angles[-1, axis] = end
    return AngleReference(t, angles, rates, accels)


@dataclass(frozen=True)
class AssessmentOptions:
    """How an assessment is run.

    Parameters
    ----------
    threshold : float
        :data:`ROM_THRESHOLD` (N m).
    rom_speed : float
        :data:`ROM_SPEED` (rad/s).
    speeds : tuple of float
        :data:`SPASTICITY_SPEEDS` (rad/s).
    axes : tuple of int, optional
        The anatomical axes to assess (default: all the mode allows, :data:`MODE_AXES`).
    spasticity : bool
        Run the spasticity ramps.
    loop : ClosedLoopOptions
        The closed loop's options; its patient is replaced by the one assessed.

    Examples
    --------
    >>> AssessmentOptions().threshold, len(AssessmentOptions().speeds)
    (8.0, 5)
    """

    threshold: float = ROM_THRESHOLD
    rom_speed: float = ROM_SPEED
    speeds: tuple[float, ...] = SPASTICITY_SPEEDS
    axes: tuple[int, ...] | None = None
    spasticity: bool = True
    loop: ClosedLoopOptions = field(default_factory=ClosedLoopOptions)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.threshold) and 0.0 < self.threshold < 100.0):
            raise InvalidParameterError(f"assessment threshold = {self.threshold!r} N m must be in (0, 100) N m")
        if not self.speeds or any(not (math.isfinite(v) and v > 0.0) for v in self.speeds):
            raise InvalidParameterError(f"spasticity speeds must be positive, got {self.speeds!r}")


@dataclass(frozen=True)
class DirectionResult:
    """The slow ramp of one direction: its range of motion and stiffness, and the samples they come from.

    Attributes
    ----------
    axis, direction : int
    rom : float
        The range of motion's end (rad), or NaN when the ramp reached the robot's range first.
    stiffness : float
        N m/rad.
    start : float
        Where the constant-speed part began (rad).
    reached_threshold : bool
    angles, torques, true_torques : ndarray
        The encoders' angle and the estimated and true resisting torques over the constant-speed part.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.patient import load_patient
    >>> options = AssessmentOptions(axes=(0,), spasticity=False)
    >>> d = assess_patient(load_ankle("prototype"), 1, load_patient("stiff"), options).directions[0]
    >>> d.name, round(math.degrees(d.rom), 1), round(d.stiffness)
    ('plantarflexion', 14.9, 44)
    """

    axis: int
    direction: int
    rom: float
    stiffness: float
    start: float
    reached_threshold: bool
    angles: NDArray = field(repr=False)
    torques: NDArray = field(repr=False)
    true_torques: NDArray = field(repr=False)

    @property
    def name(self) -> str:
        """The direction as a clinician names it: ``"plantarflexion"``, ``"dorsiflexion"``, ..."""
        return direction_name(self.axis, self.direction)


@dataclass(frozen=True)
class SpasticityResult:
    """The spasticity ramps of one direction.

    Attributes
    ----------
    axis, direction : int
    speeds : ndarray
        rad/s.
    resistance : ndarray
        The velocity-dependent resistance per speed (N m): past the catch where there was one.
    catch_angles : ndarray
        Per speed, the catch's angle (rad; NaN: none).
    speed_threshold, gain, catch_angle, damping : float
        The fitted reflex (rad/s, N m s/rad, rad, N m s/rad); NaN when fewer than two speeds caught.
    curves : list of (angles, resistance)
        The resistance against the angle of each ramp, for the report's plot.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.patient import load_patient
    >>> a = assess_patient(load_ankle("prototype"), 1, load_patient("spastic"), AssessmentOptions(axes=(0,)))
    >>> s = a.spasticity[1]
    >>> s.name, s.found, round(math.degrees(s.speed_threshold), 1), round(math.degrees(s.catch_angle), 1)
    ('dorsiflexion', True, 3.9, -5.2)
    """

    axis: int
    direction: int
    speeds: NDArray
    resistance: NDArray
    catch_angles: NDArray
    speed_threshold: float
    gain: float
    catch_angle: float
    damping: float
    curves: list = field(repr=False, default_factory=list)

    @property
    def name(self) -> str:
        """The stretching direction as a clinician names it."""
        return direction_name(self.axis, self.direction)

    @property
    def found(self) -> bool:
        """Whether a reflex was found (two speeds or more caught)."""
        return math.isfinite(self.speed_threshold)


@dataclass(frozen=True)
class Assessment:
    """An assessment's results: per direction the range of motion and stiffness, and the spasticity found.

    Attributes
    ----------
    patient : str
    plant : str
    threshold : float
        N m.
    directions : tuple of DirectionResult
    spasticity : tuple of SpasticityResult
    """

    patient: str
    plant: str
    threshold: float
    directions: tuple[DirectionResult, ...]
    spasticity: tuple[SpasticityResult, ...]

    def to_dict(self) -> dict[str, Any]:
        """The results in human units (deg, N m/rad, deg/s), for JSON, records and reports.

        Examples
        --------
        >>> a = Assessment("p", "model", 8.0, (), ())
        >>> a.to_dict()["threshold_Nm"]
        8.0
        """

        def deg(v):
            return None if not math.isfinite(v) else round(math.degrees(v), 4)

        def num(v, nd=4):
            return None if not math.isfinite(v) else round(float(v), nd)

        return {
            "patient": self.patient,
            "plant": self.plant,
            "threshold_Nm": self.threshold,
            "directions": [
                {"direction": d.name, "axis": AXES[d.axis], "sign": d.direction, "rom_deg": deg(d.rom),
                 "stiffness_Nm_per_rad": num(d.stiffness), "reached_threshold": d.reached_threshold}
                for d in self.directions
            ],  # fmt: skip
            "spasticity": [
                {"stretch": s.name, "axis": AXES[s.axis], "sign": s.direction, "found": s.found,
                 "speeds_deg_s": [deg(v) for v in s.speeds], "resistance_Nm": [num(v) for v in s.resistance],
                 "catch_deg": [deg(v) for v in s.catch_angles], "speed_threshold_deg_s": deg(s.speed_threshold),
                 "gain_Nm_s_per_rad": num(s.gain), "catch_angle_deg": deg(s.catch_angle),
                 "damping_Nm_s_per_rad": num(s.damping)}
                for s in self.spasticity
            ],  # fmt: skip
        }


def _run(geometry, mode, reference, options, patient, limit, plant) -> ClosedLoopResult:
    limits = dataclasses.replace(options.limits, interaction_torque=limit, soft_interaction_torque=None)
    patient = dataclasses.replace(patient, interaction_torque=None, soft_interaction_torque=None)
    return run_closed_loop(geometry, mode, reference, dataclasses.replace(options, limits=limits, patient=patient),
                           plant=plant)  # fmt: skip


def _cruise(reference: AngleReference, axis: int, n: int) -> NDArray:
    """The ticks (of the first ``n``) in the ramp's constant-speed part."""
    r = np.abs(reference.rates[:n, axis])
    return np.flatnonzero(r >= 0.999 * r.max())


def _slow_ramp(geometry, mode, patient, axis, d, opts, plant, edge) -> DirectionResult:
    ref = ramp_reference(axis, 0.0, d * edge, opts.rom_speed, opts.loop.gains.period)
    r = _run(geometry, mode, ref, opts.loop, patient, opts.threshold, plant)
    reached = r.stop_reason is StopReason.INTERACTION_TORQUE
    end = r.record.stop_tick if reached else len(ref.time)
    ticks = _cruise(ref, axis, end)
    angles = r.aux[ticks, Aux.PSI_X_ESTIMATED + axis]
    torques = -d * r.aux[ticks, Aux.PATIENT_X_ESTIMATED + axis]
    true = -d * r.aux[ticks, Aux.PATIENT_X + axis]
    start = float(ref.angles[ticks[0], axis])
    rom = float(r.aux[end, Aux.PSI_X_ESTIMATED + axis]) if reached else math.nan
    moved = d * (angles - start)
    stiffness = float(np.polyfit(moved, torques, 1)[0]) if ticks.size > 10 else math.nan
    return DirectionResult(axis, d, rom, stiffness, start, reached, angles, torques, true)


def _catch(angles, resistance, dt) -> int:
    need = max(1, int(round(CATCH_TIME / dt)))
    above = resistance > CATCH_TORQUE
    run = 0
    for k, a in enumerate(above):
        run = run + 1 if a else 0
        if run >= need:
            return k - need + 1
    return -1


def _spastic_ramps(geometry, mode, patient, slow: DirectionResult, opts, plant, edge) -> SpasticityResult:
    axis, d = slow.axis, slow.direction
    end = (slow.rom if slow.reached_threshold else d * edge) - d * RANGE_MARGIN
    start = -d * SPASTICITY_START
    order = np.argsort(d * slow.angles)
    base_angles, base_torques = d * slow.angles[order], slow.torques[order]
    dt = opts.loop.gains.period
    speeds, resist, catches, curves = [], [], [], []
    for v in opts.speeds:
        ref = ramp_reference(axis, start, end, v, dt)
        r = _run(geometry, mode, ref, opts.loop, patient, 3.0 * opts.threshold, plant)
        n = r.record.stop_tick if r.record.stop_tick is not None else len(ref.time)
        ticks = _cruise(ref, axis, n)
        a = r.aux[ticks, Aux.PSI_X_ESTIMATED + axis]
        inside = (d * a >= base_angles[0]) & (d * a <= base_angles[-1])
        a = a[inside]
        tau = -d * r.aux[ticks[inside], Aux.PATIENT_X_ESTIMATED + axis]
        excess = tau - np.interp(d * a, base_angles, base_torques)
        k = _catch(a, excess, dt)
        settled = k + int(round(SETTLE_TIME / dt))
        if k >= 0 and settled < excess.size and np.median(excess[settled:]) < CATCH_TORQUE:
            k = -1  # a blip, not a reflex: the resistance does not stay
        part = slice(min(settled, excess.size - 1), None) if k >= 0 else slice(None)
        rate = np.gradient(a, dt) if a.size > 1 else np.zeros(1)
        speeds.append(float(np.median(d * rate[part])))  # the stretch speed as the encoders measured it
        catches.append(float(a[k]) if k >= 0 else math.nan)
        resist.append(float(np.median(excess[part])) if excess.size else math.nan)
        curves.append((a, excess))
    speeds_a, resist_a, catch_a = np.array(speeds), np.array(resist), np.array(catches)
    caught = np.isfinite(catch_a)
    # the resistance is beyond the slow ramp's, whose damping share b v_slow it already holds: R = b (v - v_slow)
    # + G (v - v_th) past a catch, b (v - v_slow) without one
    slow_speed = opts.rom_speed
    extra = speeds_a - slow_speed
    free = ~caught & (extra > 0.0)
    damping = max(float(np.mean(resist_a[free] / extra[free])), 0.0) if free.any() else 0.0
    threshold = gain = catch_angle = math.nan
    if caught.sum() >= 2:
        slope, intercept = np.polyfit(speeds_a[caught], resist_a[caught], 1)
        gain = float(slope - damping)
        if gain > 0.0:
            threshold = float(-(intercept + damping * slow_speed) / gain)
            catch_angle = float(np.mean(catch_a[caught]))
    return SpasticityResult(axis, d, speeds_a, resist_a, catch_a, threshold, gain, catch_angle, damping, curves)


def assess_patient(geometry: AnkleGeometry, mode: OperatingMode | int, patient: PatientModel,
                   options: AssessmentOptions | None = None, plant: AnklePlant | None = None,
                   progress: Any = None) -> Assessment:  # fmt: skip
    """Assess ``patient`` on the robot: range of motion and stiffness per direction, and spasticity.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
        Mode 1 assesses flexion-extension and abduction-adduction, mode 2 inversion-eversion.
    patient : PatientModel
        The simulated patient on the platform (the measurement does not read its parameters).
    options : AssessmentOptions, optional
    plant : AnklePlant, optional
        The model plant by default, or :class:`rehabkit.multibody.ankle.MujocoPlant`.
    progress : callable, optional
        Called with ``(done, total)`` after each ramp.

    Returns
    -------
    Assessment

    Raises
    ------
    InvalidParameterError
        An axis the mode cannot move.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.patient import load_patient
    >>> options = AssessmentOptions(axes=(0,), spasticity=False)
    >>> a = assess_patient(load_ankle("prototype"), 1, load_patient("stiff"), options)
    >>> [d.name for d in a.directions], all(d.reached_threshold for d in a.directions)
    (['plantarflexion', 'dorsiflexion'], True)
    """
    m = check_mode(geometry, mode)
    opts = AssessmentOptions() if options is None else options
    axes = MODE_AXES[m] if opts.axes is None else opts.axes
    for axis in axes:
        if axis not in MODE_AXES[m]:
            raise InvalidParameterError(
                f"axis {AXES[axis] if 0 <= axis < 3 else axis!r} cannot be assessed in mode {int(m)} "
                f"(it moves {[AXES[a] for a in MODE_AXES[m]]})"
            )
    rom = geometry.range_of_motion
    total = len(axes) * 2 * (1 + (len(opts.speeds) if opts.spasticity else 0))
    done = 0
    directions, spasticity = [], []
    for axis in axes:
        for d in (1, -1):
            edge = (float(rom.upper[axis]) if d > 0 else -float(rom.lower[axis])) - math.radians(0.5)
            slow = _slow_ramp(geometry, m, patient, axis, d, opts, plant, edge)
            directions.append(slow)
            done += 1
            if progress is not None:
                progress(done, total)
            if opts.spasticity:
                spasticity.append(_spastic_ramps(geometry, m, patient, slow, opts, plant, edge))
                done += len(opts.speeds)
                if progress is not None:
                    progress(done, total)
    name = getattr(plant, "name", "model") if plant is not None else "model"
    return Assessment(patient.name, name, opts.threshold, tuple(directions), tuple(spasticity))
