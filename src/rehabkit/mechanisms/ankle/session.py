"""A therapy session: check the programme against the robot, validate the reference, run the closed loop.

Validation happens before anything runs (thesis §11.3): the movements against the operating mode,
the amplitudes against the range of motion, the reference against the workspace (every pose
reachable), the carriage travel, and the motor's speed, torque and voltage
(:mod:`rehabkit.mechanisms.ankle.sizing`). A violation raises
:class:`rehabkit.errors.LimitExceededError` (or ``InvalidParameterError``) naming the limit; the
motor checks can be waived explicitly (``ignore_motor_limits``), the travel cannot.

Nothing here writes files: :mod:`rehabkit.reports.ankle_session` saves a session's record, plots
and report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.ankle.closed_loop import AnklePlant, ClosedLoopOptions, ClosedLoopResult, run_closed_loop
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_locked_pose, check_mode, check_pose
from rehabkit.mechanisms.ankle.sizing import SizingReport, size_actuators
from rehabkit.trajectories.therapy import MOVEMENTS, AngleReference, TherapyProgramme, named_profile

__all__ = [
    "MODE_MOVEMENTS",
    "Session",
    "check_programme",
    "validate_session",
    "run_session",
    "fastest_feasible_profile",
]

#: The movements each operating mode of the robot can perform (thesis §3.3, Fig. 3.5).
MODE_MOVEMENTS = {
    OperatingMode.MODE_1: ("flexion-extension", "abduction-adduction"),
    OperatingMode.MODE_2: ("inversion-eversion", "abduction-adduction"),
}


def check_programme(geometry: AnkleGeometry, programme: TherapyProgramme, allow_beyond_range: bool = False) -> None:
    """Can this robot perform ``programme``: its movements in the programme's mode, within the range of motion?

    Raises
    ------
    InvalidParameterError
        A movement the mode cannot perform, or abduction/adduction in mode 2 (which crosses its
        type-2 singularity at psi_z = 0) unless the programme allows it.
    LimitExceededError
        An amplitude beyond the geometry's range of motion (unless ``allow_beyond_range``).
    """
    mode = check_mode(geometry, programme.mode)
    allowed = MODE_MOVEMENTS[mode]
    for mv in programme.movements:
        if mv.name not in allowed:
            raise InvalidParameterError(f"mode {int(mode)} cannot perform {mv.name}; it allows {list(allowed)}")
        if mode is OperatingMode.MODE_2 and mv.name == "abduction-adduction" and not programme.allow_mode2_abduction:
            raise InvalidParameterError(
                "abduction/adduction in mode 2 crosses the type-2 singularity at psi_z = 0 (docs/deviations.md "
                "D10); the prototype locks psi_y in mode 2. Set allow_mode2_abduction to override"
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
    """A validated and simulated session: the reference, the sizing verdict and the closed-loop result."""

    mode: OperatingMode
    reference: AngleReference
    sizing: SizingReport
    result: ClosedLoopResult | None = None
    programme: TherapyProgramme | None = None
    geometry: AnkleGeometry | None = None

    def summary(self) -> dict:
        out = dict(self.result.metrics) if self.result is not None else {}
        out["motor_limits_ok"] = self.sizing.ok
        out["motor_limit_violations"] = self.sizing.violations
        return out


def validate_session(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    reference: AngleReference,
    *,
    programme: TherapyProgramme | None = None,
    actuator: ScrewActuator | None = None,
    ignore_motor_limits: bool = False,
    allow_beyond_range: bool = False,
) -> SizingReport:
    """Check everything before a run; returns the sizing report (raises on a violation)."""
    m = check_mode(geometry, mode)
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
) -> Session:
    """Validate (:func:`validate_session`), then simulate the closed loop over ``reference`` on ``plant``
    (the analytic model by default)."""
    opts = ClosedLoopOptions() if options is None else options
    report = validate_session(
        geometry,
        mode,
        reference,
        programme=programme,
        actuator=opts.actuator,
        ignore_motor_limits=ignore_motor_limits,
        allow_beyond_range=allow_beyond_range,
    )
    result = run_closed_loop(geometry, mode, reference, opts, plant)
    return Session(mode=check_mode(geometry, mode), reference=reference, sizing=report, result=result,
                   programme=programme, geometry=geometry)  # fmt: skip


def fastest_feasible_profile(
    geometry: AnkleGeometry,
    name: str,
    actuator: ScrewActuator | None = None,
    dt: float = 1e-3,
    max_scale: float = 50.0,
) -> tuple[float, OperatingMode, AngleReference, SizingReport]:
    """The fastest playback of the thesis profile ``name`` that the motor can follow.

    Returns ``(time_scale, mode, reference, sizing)`` with the smallest ``time_scale`` >= 1 (to 1 %) at
    which :func:`rehabkit.mechanisms.ankle.sizing.size_actuators` finds no violated motor limit (speed,
    torque, voltage): the same angles, played ``time_scale`` times slower. Raises
    :class:`~rehabkit.errors.LimitExceededError` if even ``max_scale`` is too fast.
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
