"""A therapy session: check the programme against the robot, validate the reference, run the closed loop.

Validation happens before anything runs (the inputs of the thesis's console, §5.5, checked): the
movements against the operating mode, the amplitudes against the range of motion, the reference
against the workspace (every pose reachable), the carriage travel, and the motor's speed, torque
and voltage (:mod:`rehabkit.mechanisms.ankle.sizing`). A violation raises
:class:`rehabkit.errors.LimitExceededError` (or ``InvalidParameterError``) naming the limit; the
motor checks can be waived explicitly (``ignore_motor_limits``), the travel cannot.

Nothing here writes files: :mod:`rehabkit.reports.ankle_session` saves a session's record, plots
and report.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.ankle.closed_loop import AnklePlant, ClosedLoopOptions, ClosedLoopResult, run_closed_loop
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_locked_pose, check_mode, check_pose
from rehabkit.mechanisms.ankle.signals import Aux, Ref
from rehabkit.mechanisms.ankle.sizing import SizingReport, size_actuators
from rehabkit.sim.safety import Fault, check_faults
from rehabkit.trajectories.therapy import MOVEMENTS, AngleReference, TherapyProgramme, named_profile

__all__ = [
    "STOP_EXPLANATIONS",
    "outcome_line",
    "slowed_line",
    "MODE_MOVEMENTS",
    "Session",
    "check_programme",
    "validate_session",
    "run_session",
    "programme_options",
    "session_length",
    "fastest_feasible_profile",
    "result_columns",
]

MODE_MOVEMENTS = {
    OperatingMode.MODE_1: ("flexion-extension", "abduction-adduction"),
    OperatingMode.MODE_2: ("inversion-eversion", "abduction-adduction"),
}
"""The movements each operating mode of the robot can perform (thesis §3.3, Fig. 3.5)."""


def check_programme(geometry: AnkleGeometry, programme: TherapyProgramme, allow_beyond_range: bool = False) -> None:
    """Can this robot perform ``programme``: its movements in the programme's mode, within the range of motion?

    Parameters
    ----------
    geometry : AnkleGeometry
    programme : TherapyProgramme
    allow_beyond_range : bool
        Skip the range-of-motion check of the amplitudes.

    Returns
    -------
    None
        It returns only when the robot can.

    Raises
    ------
    InvalidParameterError
        A movement the mode cannot perform, or abduction/adduction in mode 2 (which crosses its
        type-2 singularity at psi_z = 0) unless the programme allows it.
    LimitExceededError
        An amplitude beyond the geometry's range of motion (unless ``allow_beyond_range``).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> g = load_ankle("prototype")
    >>> check_programme(g, TherapyProgramme(mode=1, movements=(Movement("inversion-eversion", 0.2),), repetitions=1,
    ...                                     rate=5.0))
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: mode 1 cannot perform inversion-eversion; it allows ['flexion-extension',
    'abduction-adduction']
    >>> check_programme(g, TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(60)),),
    ...                                     repetitions=1, rate=5.0))
    Traceback (most recent call last):
    ...
    rehabkit.errors.LimitExceededError: flexion amplitude 60 deg is beyond the range of motion (limit 45.8 deg)
    """
    mode = check_mode(geometry, programme.mode)
    allowed = MODE_MOVEMENTS[mode]
    for mv in programme.movements:
        if mv.name not in allowed:
            raise InvalidParameterError(f"mode {int(mode)} cannot perform {mv.name}; it allows {list(allowed)}")
        if mode is OperatingMode.MODE_2 and mv.name == "abduction-adduction" and not programme.allow_mode2_abduction:
            raise InvalidParameterError(
                "abduction/adduction in mode 2 crosses the type-2 singularity at psi_z = 0 (docs/deviations.md "
                "D10), and the robot as built locks psi_y in mode 2, so a mode-2 session cannot run it; "
                "run abduction/adduction in mode 1 (mode = 1 in the programme file, or --mode 1)"
            )
    if allow_beyond_range:
        return
    rom = geometry.range_of_motion
    for mv in programme.movements:
        _, plus, minus = MOVEMENTS[mv.name]
        for value, direction in ((mv.positive, plus), (mv.negative, minus)):
            limit = getattr(rom, direction)
            if value > limit + 1e-12:
                raise LimitExceededError(
                    f"{direction} amplitude {math.degrees(value):.4g} deg is beyond the range of motion "
                    f"(limit {math.degrees(limit):.4g} deg)"
                )


@dataclass
class Session:
    """A validated and simulated session: the reference, the sizing verdict and the closed-loop result.

    Attributes
    ----------
    mode : OperatingMode
    reference : AngleReference
    sizing : SizingReport
    result : ClosedLoopResult or None
        None before the run.
    programme : TherapyProgramme or None
    geometry : AnkleGeometry or None

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> flexion = Movement("flexion-extension", math.radians(30), math.radians(20))
    >>> programme = TherapyProgramme(mode=1, movements=(flexion,), repetitions=1, rate=5.0)
    >>> session = run_session(load_ankle("prototype"), 1, programme.reference(), programme=programme)
    >>> session.mode, session.result.stop_reason.label, session.sizing.ok
    (<OperatingMode.MODE_1: 1>, 'none', True)
    """

    mode: OperatingMode
    reference: AngleReference
    sizing: SizingReport
    result: ClosedLoopResult | None = None
    programme: TherapyProgramme | None = None
    geometry: AnkleGeometry | None = None

    def summary(self) -> dict:
        """The run's metrics with the motor verdict (``motor_limits_ok``, ``motor_limit_violations``).

        Returns
        -------
        dict
            :attr:`ClosedLoopResult.metrics` (empty before the run) and the two motor keys.
        """
        out = dict(self.result.metrics) if self.result is not None else {}
        out["motor_limits_ok"] = self.sizing.ok
        out["motor_limit_violations"] = self.sizing.violations
        return out


STOP_EXPLANATIONS: dict[str, str] = {
    "tracking-error": "an encoder read the carriage farther from its reference than the tracking limit",
    "voltage-saturated": "a motor was at its voltage limit for longer than allowed: it could not follow",
    "near-singularity": "the platform came too close to a singular pose",
    "sensor-missing": "an encoder stopped answering",
    "sensor-absurd": "an encoder's readings jumped more than a carriage can move",
    "pose-unsolvable": "no platform pose explains the encoders' readings",
    "joint-limit": "the platform's pose, estimated from the encoders, went beyond the hard range-of-motion limit",
    "state-invalid": "the drive's signals became invalid",
    "emergency-stop": "the emergency stop was pressed",
    "actuator-stalled": "a carriage did not move although its motor pushed hard: the actuator stalled",
    "imu-fault": "the platform IMU failed",
    "pose-disagrees": "the IMU and the encoders disagree about the platform's pose (an encoder's coupling may have "
    "slipped)",
    "speed-limit": "a carriage moved faster than the hard speed limit",
    "interaction-load": "the load estimated on a carriage exceeded the hard interaction-load limit",
    "operator-stop": "the therapist stopped the session",
    "device-lost": "the device stopped sending samples: it braked by its own watchdog",
    "deadline-missed": "the host missed its control deadlines beyond the budget",
    "device-fault": "the device braked on its own (its watchdog, an emergency stop or a bridge fault)",
    "interaction-torque": "the torque estimated between the patient and the platform exceeded the patient's hard "
    "interaction-torque limit",
}
"""What each stop reason means, in words, for the report's headline and the console's banner."""


def outcome_line(metrics: dict) -> str:
    """One sentence on how a session ended, for the report's headline, the console and the command line.

    Parameters
    ----------
    metrics : dict
        :attr:`~rehabkit.mechanisms.ankle.closed_loop.ClosedLoopResult.metrics`.

    Returns
    -------
    str

    Examples
    --------
    >>> outcome_line({"stopped": True, "stop_time_s": 2.0, "stop_reason": "emergency-stop",
    ...               "stop_category": "category 1", "standstill_s": 0.07, "travel_after_halt_mm": 0.6})
    'STOPPED at 2.000 s (category 1): the emergency stop was pressed. The drive was brought to rest 0.070 s ...'
    >>> outcome_line({"stopped": False, "standstill_s": 0.02, "travel_after_halt_mm": 0.001})
    'Completed: the programme ran to its end and the drive came to rest on its last pose.'

    A session that a soft band slowed says so:

    >>> outcome_line({"stopped": False, "standstill_s": 0.02, "min_reference_rate": 0.8, "programme_stretch_s": 0.35,
    ...               "soft_limit_warnings": [{"limit": "speed", "first_s": 2.1, "duration_s": 2.2}]})
    'Completed: ... SLOWED by a soft limit: speed from 2.100 s for 2.200 s; the programme ran at 80 % of its rate ...'
    """
    return _ending(metrics) + slowed_line(metrics)


def slowed_line(metrics: dict) -> str:
    """The sentence on the soft bands a session entered (with a leading space), or ``""`` when it entered none.

    Parameters
    ----------
    metrics : dict
        :attr:`~rehabkit.mechanisms.ankle.closed_loop.ClosedLoopResult.metrics`.

    Returns
    -------
    str

    Examples
    --------
    >>> slowed_line({"soft_limit_warnings": []})
    ''
    """
    warnings = metrics.get("soft_limit_warnings") or []
    if not warnings:
        return ""
    which = "; ".join(f"{w['limit']} from {w['first_s']:.3f} s for {w['duration_s']:.3f} s" for w in warnings)
    rate = metrics.get("min_reference_rate", 1.0)
    if rate >= 1.0:
        return f" WARNED by a soft limit: {which} (the programme was not slowed)."
    return (f" SLOWED by a soft limit: {which}; the programme ran at {100.0 * rate:.0f} % of its rate at the least "
            f"and took {metrics.get('programme_stretch_s', 0.0):.3f} s longer.")  # fmt: skip


def _ending(metrics: dict) -> str:
    if not metrics.get("stopped"):
        if metrics.get("standstill_s", 0.0) is None:
            return "Completed: the programme ran to its end; the record ends before the drive was at rest."
        if metrics.get("ended_braked") is False:
            return ("Completed: the programme ran to its end; the brake does not hold the last pose, so the drive "
                    "holds it under control.")  # fmt: skip
        return "Completed: the programme ran to its end and the drive came to rest on its last pose."
    reason = metrics.get("stop_reason") or "unknown"
    what = STOP_EXPLANATIONS.get(reason, reason)
    line = f"STOPPED at {metrics.get('stop_time_s', 0.0):.3f} s ({metrics.get('stop_category')}): {what}."
    still = metrics.get("standstill_s")
    if still is None:
        return line + " The record ends before the drive was at rest."
    return line + (f" The drive was brought to rest {still:.3f} s later, the carriages "
                   f"{metrics.get('travel_after_halt_mm', 0.0):.2f} mm on.")  # fmt: skip


def session_length(reference: AngleReference) -> float:
    """The length (s) of a session over ``reference``: the time of its last sample (0 for an empty one).

    Parameters
    ----------
    reference : AngleReference

    Returns
    -------
    float

    Examples
    --------
    >>> session_length(named_profile("co-simulation")[1])
    2.499
    """
    return float(reference.time[-1]) if len(reference.time) else 0.0


def validate_session(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    reference: AngleReference,
    *,
    programme: TherapyProgramme | None = None,
    actuator: ScrewActuator | None = None,
    ignore_motor_limits: bool = False,
    allow_beyond_range: bool = False,
    faults: Iterable[Fault] = (),
) -> SizingReport:
    """Check everything before a run; returns the sizing report (raises on a violation).

    In mode 2 the session runs the robot as built, psi_y locked (thesis §5.4, D21). The programme's
    movements and amplitudes, the reference's poses and the actuators' travel, speed, torque and
    voltage (:func:`~rehabkit.mechanisms.ankle.sizing.size_actuators`) are checked.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    reference : AngleReference
    programme : TherapyProgramme, optional
        Checked with :func:`check_programme` when given.
    actuator : ScrewActuator, optional
    ignore_motor_limits : bool
        Waive the speed, torque and voltage checks (never the travel).
    allow_beyond_range : bool
        Skip the range-of-motion checks.
    faults : iterable of Fault
        Faults to inject; each must fall within the session (:func:`~rehabkit.sim.safety.check_faults`).

    Returns
    -------
    SizingReport

    Raises
    ------
    InvalidParameterError
        An invalid mode or programme, psi_y moving in mode 2, or a fault after the end of the session.
    LimitExceededError
        A pose beyond the range of motion, the actuator travel left, or a motor limit broken.
    UnreachablePoseError
        A reference pose cannot be assembled.

    Examples
    --------
    Twenty repetitions per minute at full amplitude are beyond the Pololu 37D (``docs/therapy.md``):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> fast = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(30), math.radians(20)),),
    ...                         repetitions=1, rate=20.0)
    >>> validate_session(load_ankle("prototype"), 1, fast.reference(), programme=fast)
    Traceback (most recent call last):
    ...
    rehabkit.errors.LimitExceededError: the programme is beyond the motor: actuator 1: speed 1578 RPM beyond the
    motor's 500 RPM free speed (and 5 more); slow it down or pass ignore_motor_limits (--ignore-motor-limits)
    """
    m = check_mode(geometry, mode)
    check_faults(faults, session_length(reference))
    if m is OperatingMode.MODE_2:  # sessions run the robot as built: psi_y locked (thesis §5.4, D21)
        check_locked_pose(m, reference.angles)
    if programme is not None:
        check_programme(geometry, programme, allow_beyond_range)
    check_pose(geometry, m, reference.angles, allow_beyond_range)  # the reference itself
    report = size_actuators(geometry, m, reference, actuator)
    travel = [v for v in report.violations if "travel" in v]
    if travel:
        raise LimitExceededError(f"the programme leaves the actuator travel: {travel[0]}")
    if report.violations and not ignore_motor_limits:
        raise LimitExceededError(
            f"the programme is beyond the motor: {report.violations[0]} (and {len(report.violations) - 1} more); "
            "slow it down or pass ignore_motor_limits (--ignore-motor-limits)"
        )
    return report


def run_session(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    reference: AngleReference,
    *,
    programme: TherapyProgramme | None = None,
    options: ClosedLoopOptions | None = None,
    ignore_motor_limits: bool = False,
    allow_beyond_range: bool = False,
    plant: AnklePlant | None = None,
    validated: SizingReport | None = None,
) -> Session:
    """Validate (:func:`validate_session`), then simulate the closed loop over ``reference`` on ``plant``.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    reference : AngleReference
    programme : TherapyProgramme, optional
    options : ClosedLoopOptions, optional
    ignore_motor_limits, allow_beyond_range : bool
        As :func:`validate_session`.
    plant : AnklePlant, optional
        The analytic model by default.
    validated : SizingReport, optional
        :func:`validate_session`'s report on these same inputs, when the caller validated them already (a patient's
        session is checked against the patient's limits with it first): not validated again.

    Returns
    -------
    Session

    Raises
    ------
    InvalidParameterError, LimitExceededError, UnreachablePoseError
        As :func:`validate_session`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> flexion = Movement("flexion-extension", math.radians(30), math.radians(20))
    >>> programme = TherapyProgramme(mode=1, movements=(flexion,), repetitions=1, rate=5.0)
    >>> session = run_session(load_ankle("prototype"), 1, programme.reference(), programme=programme)
    >>> session.summary()["motor_limits_ok"], round(session.summary()["max_actuator_error_mm"], 3) < 0.1
    (True, True)
    """
    opts = programme_options(ClosedLoopOptions() if options is None else options, programme)
    report = validated if validated is not None else validate_session(
        geometry,
        mode,
        reference,
        programme=programme,
        actuator=opts.actuator,
        ignore_motor_limits=ignore_motor_limits,
        allow_beyond_range=allow_beyond_range,
        faults=opts.faults,
    )
    result = run_closed_loop(geometry, mode, reference, opts, plant)
    return Session(mode=check_mode(geometry, mode), reference=reference, sizing=report, result=result,
                   programme=programme, geometry=geometry)  # fmt: skip


def programme_options(options: ClosedLoopOptions, programme: TherapyProgramme | None,
                      dt: float | None = None) -> ClosedLoopOptions:  # fmt: skip
    """``options`` with the programme's therapy mode (unless ``options`` already has one) and its repetitions.

    Parameters
    ----------
    options : ClosedLoopOptions
    programme : TherapyProgramme or None
        None leaves ``options`` as they are.
    dt : float, optional
        The control period (``options.gains.period`` by default).

    Returns
    -------
    ClosedLoopOptions

    Examples
    --------
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.2),), repetitions=2, rate=6.0,
    ...                         therapy="assistive")
    >>> opts = programme_options(ClosedLoopOptions(), prog)
    >>> opts.interaction.mode.label, opts.repetition
    ('assistive', (1000.0, 10000))
    """
    if programme is None:
        return options
    interaction = options.interaction if options.interaction is not None else programme.interaction()
    return dataclasses.replace(options, interaction=interaction,
                               repetition=programme.cycle(options.gains.period if dt is None else dt))  # fmt: skip


def fastest_feasible_profile(
    geometry: AnkleGeometry,
    name: str,
    actuator: ScrewActuator | None = None,
    dt: float = 1e-3,
    max_scale: float = 50.0,
) -> tuple[float, int, AngleReference, SizingReport]:
    """The fastest playback of the thesis profile ``name`` that the motor can follow.

    The smallest ``time_scale`` >= 1 (to 1 %) at which :func:`rehabkit.mechanisms.ankle.sizing.size_actuators`
    finds no violated motor limit (speed, torque, voltage): the same angles, played ``time_scale``
    times slower (:func:`~rehabkit.trajectories.therapy.named_profile`).

    Parameters
    ----------
    geometry : AnkleGeometry
    name : {"co-simulation", "flexion-test"}
    actuator : ScrewActuator, optional
    dt : float
        The sampling period (s).
    max_scale : float
        The slowest playback tried.

    Returns
    -------
    time_scale : float
        Rounded up to 0.01.
    mode : int
        The profile's operating mode (1), as :func:`~rehabkit.trajectories.therapy.named_profile` gives it.
    reference : AngleReference
    sizing : SizingReport

    Raises
    ------
    InvalidParameterError
        An unknown profile.
    LimitExceededError
        Even ``max_scale`` is too fast.

    Examples
    --------
    The co-simulation profile on the prototype's motor, 7.18 times slower (``docs/multibody.md``):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> scale, mode, reference, sizing = fastest_feasible_profile(load_ankle("prototype"), "co-simulation")
    >>> scale, mode, sizing.ok
    (7.18, 1, True)
    """

    def sized(scale):
        mode, ref = named_profile(name, dt, scale)
        return mode, ref, size_actuators(geometry, mode, ref, actuator)

    mode, ref, report = sized(1.0)
    if report.ok:
        return 1.0, mode, ref, report
    if not sized(max_scale)[2].ok:
        raise LimitExceededError(f"profile {name!r} is beyond the motor even {max_scale:g} times slower")
    lo, hi = 1.0, max_scale
    while hi / lo > 1.01:
        mid = math.sqrt(lo * hi)
        if sized(mid)[2].ok:
            hi = mid
        else:
            lo = mid
    scale = math.ceil(hi * 100.0) / 100.0
    mode, ref, report = sized(scale)
    return scale, mode, ref, report


def result_columns(result: ClosedLoopResult) -> dict:
    """A closed-loop run's record as columns in human units (mm, deg, V, N; the names carry them): what the
    session's CSV holds (:func:`rehabkit.reports.ankle_session.session_columns`) and an export writes.

    Parameters
    ----------
    result : ClosedLoopResult

    Returns
    -------
    dict of str to ndarray
        ``time_s``; per actuator its reference, encoder reading, true position (mm), rate (mm/s),
        voltage (V) and load (N); per platform angle its reference, true value, forward-kinematics and IMU
        estimates (deg); ``imu_disagreement_deg``, ``sensor_status``; ``loop_closure_error_m`` on the MuJoCo plant.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.2, 0.1),), repetitions=1,
    ...                         rate=10.0)
    >>> columns = result_columns(run_session(load_ankle("prototype"), 1, prog.reference(), programme=prog).result)
    >>> list(columns)[-3:], round(float(columns["psi_x_ref_deg"].max()), 2)
    (['psi_z_imu_deg', 'imu_disagreement_deg', 'sensor_status'], 11.46)
    """
    r = result
    deg = np.degrees
    cols = {"time_s": r.time}
    for j in (0, 1):
        cols[f"q{j + 1}_ref_mm"] = r.reference[:, Ref.Q1 + j] * 1e3
        cols[f"q{j + 1}_encoder_mm"] = r.measured[:, j] * 1e3
        cols[f"q{j + 1}_true_mm"] = r.state[:, j] * 1e3
        cols[f"q{j + 1}_dot_mm_s"] = r.state[:, 2 + j] * 1e3
        cols[f"u{j + 1}_V"] = r.voltage[:, j]
        cols[f"load{j + 1}_N"] = r.loads[:, j]
    for k, name in enumerate(("psi_x", "psi_y", "psi_z")):
        cols[f"{name}_ref_deg"] = deg(r.reference[:, Ref.PSI_X + k])
        cols[f"{name}_true_deg"] = deg(r.platform_angles[:, k])
        cols[f"{name}_fk_deg"] = deg(r.estimated_angles[:, k])
        cols[f"{name}_imu_deg"] = deg(r.imu_angles[:, k])
    cols["imu_disagreement_deg"] = deg(r.aux[:, Aux.IMU_DISAGREEMENT])
    cols["sensor_status"] = r.status
    if r.plant == "mujoco":
        cols["loop_closure_error_m"] = r.constraint_violation
    return cols
