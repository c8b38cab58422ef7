"""Therapy programmes of ankle rehabilitation: movements, amplitudes, repetitions, rate, pauses.

A repetition of a movement goes ``0 -> +A -> -B -> 0`` (or ``0 -> +A -> 0``
when it has one direction) in equal rest-to-rest segments of the degree-10
profile (:mod:`rehabkit.trajectories.bezier`); its period is ``60 / rate``
seconds; ``pause`` seconds of rest follow each repetition. Two movements of
the same operating mode run together with the same timing (ankle thesis §5.5:
its console takes the operating mode, the movement, the angles, the duration,
the number of repetitions and their speed).

Angles are radians here; programme files (TOML) use degrees with ``_deg``
keys. The requirement of the thesis is 20-30 repetitions per minute (Table 3.1).

A programme knows the ankle's anatomy (which angle each movement moves and the names of its
directions), not the robot: which movements an operating mode of a robot can perform, and whether
a programme fits a robot's range of motion, the mechanism checks
(:func:`rehabkit.mechanisms.ankle.session.check_programme`).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rehabkit.control.admittance import INTERACTION_BOUNDS, InteractionSettings, parse_therapy_mode
from rehabkit.core.bounds import Bound, check_finite
from rehabkit.core.numbers import shortest_text
from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.trajectories.bezier import PiecewiseProfile, RestToRest

__all__ = [
    "MOVEMENTS",
    "Movement",
    "TherapyProgramme",
    "AngleReference",
    "BUILTIN_PROGRAMMES",
    "load_programme",
    "named_profile",
    "PROFILES",
    "parse_mode",
    "degrees_text",
    "PROGRAMME_BOUNDS",
    "MAX_SESSION_S",
]

MOVEMENTS: dict[str, tuple[int, str, str]] = {
    "flexion-extension": (0, "flexion", "extension"),
    "abduction-adduction": (1, "adduction", "abduction"),
    "inversion-eversion": (2, "eversion", "inversion"),
}
"""Movement name -> (index of its angle in (psi_x, psi_y, psi_z), name of the + direction, of the - direction)."""


MAX_SESSION_S = 7200.0
"""The longest session a programme may describe (s): two hours, 7.2 million 1-kHz samples."""

PROGRAMME_BOUNDS: dict[str, Bound] = {
    "rate": Bound("rate", "rep/min", 0.0, 60.0, open_lower=True),
    "amplitude": Bound("amplitude", "rad", 0.0, math.pi / 2, open_upper=True),
    "repetitions": Bound("repetitions", "", 1, 10_000),
    "pause": Bound("pause", "s", 0.0, 3600.0),
    "start_delay": Bound("start_delay", "s", 0.0, 3600.0),
    "duration": Bound("duration (session length)", "s", 0.0, MAX_SESSION_S, open_lower=True),
}
"""The fields of :class:`TherapyProgramme` and :class:`Movement` and their intervals.

* ``rate``: repetitions per minute, in (0, 60] (one repetition a second is far beyond the thesis's 20-30);
* ``amplitude``: each amplitude of a movement (rad), in [0, 90) deg (every range of motion is below 90 deg);
* ``repetitions``: a whole number in [1, 10000] (bools are not numbers here);
* ``pause``, ``start_delay``: seconds of rest, in [0, 3600];
* ``duration``: the session length (s), in (0, :data:`MAX_SESSION_S`] (two hours).
"""


def parse_mode(value: int | str) -> int:
    """A device's operating mode number, 1 or 2, from 1, 2, "1", "2", "mode-1" or an ``IntEnum`` member.

    Parameters
    ----------
    value : int or str
        The mode (an ``OperatingMode`` is an int).

    Returns
    -------
    int
        1 or 2.

    Raises
    ------
    InvalidParameterError
        ``value`` is not mode 1 or 2.

    Examples
    --------
    >>> parse_mode("mode-2"), parse_mode(1)
    (2, 1)
    """
    if isinstance(value, bool):
        raise InvalidParameterError(f"operating mode must be 1 or 2, got {value!r}")
    if isinstance(value, (int, np.integer)):
        if int(value) in (1, 2):
            return int(value)
    elif isinstance(value, str):
        match = re.fullmatch(r"(?:mode[-_ ]?)?([12])", value.strip().lower())  # a sign is no mode: "-1" is refused
        if match:
            return int(match.group(1))
    raise InvalidParameterError(f"operating mode must be 1 or 2, got {value!r}")


@dataclass(frozen=True)
class Movement:
    """One movement with its amplitudes (rad, >= 0) in the + and - directions.

    Parameters
    ----------
    name : str
        A key of :data:`MOVEMENTS`.
    positive : float
        Amplitude in the + direction (flexion, adduction, eversion), rad.
    negative : float
        Amplitude in the - direction (extension, abduction, inversion), rad.

    Raises
    ------
    InvalidParameterError
        An unknown movement, an amplitude that is negative or not finite, or both zero.

    Examples
    --------
    >>> mv = Movement("flexion-extension", math.radians(30.0), math.radians(20.0))
    >>> mv.axis, [round(math.degrees(w), 6) for w in mv.waypoints()]
    (0, [0.0, 30.0, -20.0, 0.0])
    """

    name: str
    positive: float
    negative: float = 0.0

    def __post_init__(self) -> None:
        if self.name not in MOVEMENTS:
            raise InvalidParameterError(f"movement must be one of {sorted(MOVEMENTS)}, got {self.name!r}")
        bound = PROGRAMME_BOUNDS["amplitude"].scaled(180.0 / math.pi, "deg")
        for key in ("positive", "negative"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise InvalidParameterError(f"{self.name} amplitude '{key}' must be a number, got {v!r}")
            if not math.isfinite(v):
                raise InvalidParameterError(f"{self.name} amplitude '{key}' must be a finite number, got {v}")
            bound.check(math.degrees(v), f"{self.name} amplitude '{key}'")
            object.__setattr__(self, key, float(v))
        if self.positive == 0 and self.negative == 0:
            raise InvalidParameterError(f"{self.name}: both amplitudes are zero")

    @property
    def axis(self) -> int:
        """Index of the angle it moves in ``(psi_x, psi_y, psi_z)``."""
        return MOVEMENTS[self.name][0]

    def waypoints(self) -> list[float]:
        """One repetition's angles: ``0, +positive, -negative, 0`` (rad), without a zero amplitude.

        Returns
        -------
        list of float
        """
        pts = [0.0]
        if self.positive > 0:
            pts.append(self.positive)
        if self.negative > 0:
            pts.append(-self.negative)
        pts.append(0.0)
        return pts


@dataclass(frozen=True)
class AngleReference:
    """Platform angle references on a time grid: ``angles``, ``rates``, ``accels`` are (n, 3).

    Attributes
    ----------
    time : ndarray, shape (n,)
        s, one row per control period.
    angles, rates, accels : ndarray, shape (n, 3)
        ``(psi_x, psi_y, psi_z)`` (rad), their rates (rad/s) and accelerations (rad/s^2).

    Examples
    --------
    >>> mode, ref = named_profile("co-simulation")
    >>> ref.time.shape, ref.angles.shape, round(float(np.degrees(ref.angles[1000, 0])), 4)
    ((2500,), (2500, 3), 46.0)
    """

    time: NDArray
    angles: NDArray
    rates: NDArray
    accels: NDArray


def _reference_from_profiles(profiles: dict[int, PiecewiseProfile], duration: float, dt: float) -> AngleReference:
    n = int(round(duration / dt))
    t = np.arange(n) * dt
    angles, rates, accels = (np.zeros((n, 3)) for _ in range(3))
    for axis, prof in profiles.items():
        angles[:, axis], rates[:, axis], accels[:, axis] = prof.evaluate(t)
    return AngleReference(t, angles, rates, accels)


@dataclass(frozen=True)
class TherapyProgramme:
    """A passive-mobilisation programme: movements, amplitudes, repetitions, rate, pauses.

    ``rate`` is in repetitions per minute, ``pause`` and ``start_delay`` in
    seconds; ``duration`` (s), when given, is the session length (it must hold
    every repetition; the robot rests at home for the remainder).

    Parameters
    ----------
    mode : int
        The operating mode, 1 or 2 (see :func:`parse_mode`).
    movements : tuple of Movement
        One or more movements, each at most once; they run together.
    repetitions : int
        1 to 10000 (a bool is refused). The bounds of every field are :data:`PROGRAMME_BOUNDS`.
    rate : float
        Repetitions per minute, in (0, 60].
    pause : float
        Rest after each repetition (s), in [0, 3600].
    start_delay : float
        Rest before the first repetition (s), in [0, 3600].
    duration : float, optional
        The session length (s); by default the repetitions and pauses plus 0.5 s.
    name : str
        A label.
    allow_mode2_abduction : bool
        Let abduction/adduction run in mode 2 (the mechanism refuses it otherwise, deviation D10).
    therapy : str
        How the robot moves the patient (:mod:`rehabkit.control.admittance`): passive (the programme, as the
        thesis), assistive (assist as needed), resistive (a spring the patient pushes against) or active (the
        patient moves, the robot resists past the programme's range).
    stiffness : float, optional
        The resistive mode's spring (N m/rad), set per patient; the default of
        :class:`~rehabkit.control.admittance.InteractionSettings` when not given.
    extra : dict
        Anything else the caller keeps with the programme.

    Raises
    ------
    InvalidParameterError
        A value out of its domain, no movement, or a movement listed twice.
    LimitExceededError
        Too many repetitions, a ``duration`` shorter than the repetitions need, or a session
        longer than :data:`MAX_SESSION_S`.

    Examples
    --------
    >>> mv = Movement("flexion-extension", math.radians(30.0), math.radians(20.0))
    >>> programme = TherapyProgramme(mode=1, movements=(mv,), repetitions=3, rate=5.0)
    >>> programme.period, programme.active_time, programme.total_duration
    (12.0, 37.0, 37.5)
    >>> TherapyProgramme(mode=1, movements=(mv,), repetitions=3, rate=5.0, duration=10.0)
    Traceback (most recent call last):
    ...
    rehabkit.errors.LimitExceededError: duration 10 s is shorter than the 37 s the repetitions need
    (3 x 12 s + pauses + start delay)
    """

    mode: int
    movements: tuple[Movement, ...]
    repetitions: int
    rate: float
    pause: float = 0.0
    start_delay: float = 1.0
    duration: float | None = None
    name: str = "programme"
    allow_mode2_abduction: bool = False
    therapy: str = "passive"
    stiffness: float | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mode", parse_mode(self.mode))
        object.__setattr__(self, "therapy", parse_therapy_mode(self.therapy).label)
        if self.stiffness is not None:
            object.__setattr__(self, "stiffness", INTERACTION_BOUNDS["stiffness"].check(self.stiffness))
        movements = tuple(self.movements)
        if not movements:
            raise InvalidParameterError("a programme needs at least one movement")
        names = [m.name for m in movements]
        if len(set(names)) != len(names):
            raise InvalidParameterError(f"movement listed twice: {names}")
        object.__setattr__(self, "movements", movements)
        reps = self.repetitions
        if isinstance(reps, bool) or not isinstance(reps, (int, np.integer)) or reps < 1:
            raise InvalidParameterError(f"repetitions must be a whole number >= 1, got {reps!r}")
        if reps > PROGRAMME_BOUNDS["repetitions"].upper:
            raise LimitExceededError(
                f"repetitions = {reps} is beyond the limit of {PROGRAMME_BOUNDS['repetitions'].upper:g}"
            )
        object.__setattr__(self, "repetitions", int(reps))
        for key in ("rate", "pause", "start_delay"):
            object.__setattr__(self, key, PROGRAMME_BOUNDS[key].check(getattr(self, key)))
        needed = self.active_time
        if self.duration is not None:
            object.__setattr__(self, "duration", PROGRAMME_BOUNDS["duration"].check(self.duration))
            if self.duration + 1e-9 < needed:
                raise LimitExceededError(
                    f"duration {self.duration:g} s is shorter than the {needed:g} s the repetitions need "
                    f"({self.repetitions} x {self.period:g} s + pauses + start delay)"
                )
        if self.total_duration > MAX_SESSION_S:
            raise LimitExceededError(
                f"session length {self.total_duration:.6g} s is beyond the limit of {MAX_SESSION_S:g} s (2 h): "
                f"{self.repetitions} repetitions at {self.rate:g} rep/min"
                + (f", duration {self.duration:g} s" if self.duration is not None else "")
            )

    @property
    def period(self) -> float:
        """Seconds per repetition: 60 / rate."""
        return 60.0 / self.rate

    @property
    def active_time(self) -> float:
        """Seconds until the last repetition and its pause end: start delay + repetitions x (period + pause)."""
        return self.start_delay + self.repetitions * (self.period + self.pause)

    @property
    def total_duration(self) -> float:
        """The session length (s): ``duration``, or the active time plus 0.5 s at rest."""
        return self.duration if self.duration is not None else self.active_time + 0.5

    def cycle(self, dt: float = 1e-3) -> tuple[float, int]:
        """Where the first repetition begins and the ticks of a repetition with its pause, at the period ``dt``
        (an active mode's memory of a repetition).

        Examples
        --------
        >>> mv = Movement("flexion-extension", math.radians(30.0))
        >>> TherapyProgramme(mode=1, movements=(mv,), repetitions=3, rate=5.0, pause=1.0).cycle()
        (1000.0, 13000)
        """
        return float(round(self.start_delay / dt)), int(round((self.period + self.pause) / dt))

    def interaction(self) -> InteractionSettings | None:
        """The programme's active mode as :class:`~rehabkit.control.admittance.InteractionSettings` (None: passive).

        Examples
        --------
        >>> mv = Movement("flexion-extension", math.radians(30.0))
        >>> p = TherapyProgramme(mode=1, movements=(mv,), repetitions=3, rate=5.0, therapy="resistive", stiffness=25)
        >>> p.interaction().stiffness, TherapyProgramme(mode=1, movements=(mv,), repetitions=1, rate=5.0).interaction()
        (25.0, None)
        """
        if self.therapy == "passive":
            return None
        if self.stiffness is None:
            return InteractionSettings(self.therapy)
        return InteractionSettings(self.therapy, stiffness=self.stiffness)

    def profiles(self) -> dict[int, PiecewiseProfile]:
        """One piecewise rest-to-rest profile per moving axis.

        Each repetition of a movement is its :meth:`Movement.waypoints` in equal segments of the
        period, eq. (6.30) of the ankle thesis.

        Returns
        -------
        dict of int to PiecewiseProfile
            Angle index -> its profile.
        """
        out = {}
        for mv in self.movements:
            pts = mv.waypoints()
            seg = self.period / (len(pts) - 1)
            segments = []
            for r in range(self.repetitions):
                t0 = self.start_delay + r * (self.period + self.pause)
                for i in range(len(pts) - 1):
                    segments.append(RestToRest(pts[i], pts[i + 1], t0 + i * seg, t0 + (i + 1) * seg))
            out[mv.axis] = PiecewiseProfile(tuple(segments))
        return out

    def reference(self, dt: float = 1e-3) -> AngleReference:
        """The platform references sampled at ``dt`` over :attr:`total_duration`.

        Parameters
        ----------
        dt : float
            The sampling period (s), the control period of the loop that will run it.

        Returns
        -------
        AngleReference
            Angles that do not move are zero.

        Examples
        --------
        >>> mv = Movement("flexion-extension", math.radians(30.0), math.radians(20.0))
        >>> ref = TherapyProgramme(mode=1, movements=(mv,), repetitions=3, rate=5.0).reference()
        >>> ref.angles.shape, round(float(np.degrees(ref.angles[:, 0].max())), 6)
        ((37500, 3), 30.0)
        """
        return _reference_from_profiles(self.profiles(), self.total_duration, dt)

    # -- I/O -------------------------------------------------------------

    @classmethod
    def from_mapping(cls, data: dict[str, Any], source: str = "programme") -> TherapyProgramme:
        """Read the TOML layout documented in ``docs/therapy.md`` ("Programme files"), already parsed.

        Parameters
        ----------
        data : dict
            The document: ``mode``, ``repetitions``, ``rate_rep_per_min``, optional ``pause_s``,
            ``start_delay_s``, ``duration_s``, ``name``, ``allow_mode2_abduction``, ``therapy``,
            ``stiffness_nm_per_rad`` and a list of ``movement`` tables with ``name``, ``positive_deg``,
            ``negative_deg``.
        source : str
            Where it came from, for messages (and the default name).

        Returns
        -------
        TherapyProgramme

        Raises
        ------
        InvalidParameterError
            An unknown or missing key, a value of the wrong type, or an invalid programme.
        LimitExceededError
            See the class.

        Examples
        --------
        >>> programme = TherapyProgramme.from_mapping({"mode": 1, "repetitions": 2, "rate_rep_per_min": 10,
        ...     "movement": [{"name": "flexion-extension", "positive_deg": 20}]})
        >>> programme.name, programme.period, round(math.degrees(programme.movements[0].positive), 6)
        ('programme', 6.0, 20.0)
        """
        known = {"name", "mode", "repetitions", "rate_rep_per_min", "pause_s", "start_delay_s", "duration_s",
                 "allow_mode2_abduction", "movement", "therapy", "stiffness_nm_per_rad"}  # fmt: skip
        unknown = set(data) - known
        if unknown:
            raise InvalidParameterError(f"{source}: unknown keys {sorted(unknown)}")
        try:
            movements = []
            for entry in data.get("movement", []):
                extra = set(entry) - {"name", "positive_deg", "negative_deg"}
                if extra:
                    raise InvalidParameterError(f"{source}: unknown keys in a [[movement]]: {sorted(extra)}")
                name = str(entry["name"])
                movements.append(
                    Movement(
                        name,
                        math.radians(check_finite(f"{name} 'positive_deg'", entry.get("positive_deg", 0.0), "deg")),
                        math.radians(check_finite(f"{name} 'negative_deg'", entry.get("negative_deg", 0.0), "deg")),
                    )
                )
            allow = data.get("allow_mode2_abduction", False)
            if not isinstance(allow, bool):
                raise InvalidParameterError(f"allow_mode2_abduction must be true or false, got {allow!r}")
            return cls(
                mode=parse_mode(data["mode"]),
                movements=tuple(movements),
                repetitions=data["repetitions"],
                rate=check_finite("rate", data["rate_rep_per_min"], "rep/min"),
                pause=check_finite("pause", data.get("pause_s", 0.0), "s"),
                start_delay=check_finite("start_delay", data.get("start_delay_s", 1.0), "s"),
                duration=None if data.get("duration_s") is None else check_finite("duration", data["duration_s"], "s"),
                name=str(data.get("name", source)),
                allow_mode2_abduction=allow,
                therapy=str(data.get("therapy", "passive")),
                stiffness=None
                if data.get("stiffness_nm_per_rad") is None
                else check_finite("stiffness", data["stiffness_nm_per_rad"], "N m/rad"),
            )
        except KeyError as exc:
            raise InvalidParameterError(f"{source}: missing key {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            if isinstance(exc, InvalidParameterError):
                raise
            raise InvalidParameterError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> TherapyProgramme:
        """Load and validate a programme file (the layout of :meth:`from_mapping`).

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        TherapyProgramme
            Named after the file unless it gives a ``name``.

        Raises
        ------
        InvalidParameterError
            The file cannot be read, is not UTF-8 text, is not valid TOML, or is not a valid programme.
        LimitExceededError
            See the class.
        """
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except OSError as exc:
            raise InvalidParameterError(f"cannot read programme file '{p}': {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise InvalidParameterError(
                f"programme file '{p}' is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset {exc.start})"
            ) from None
        except tomllib.TOMLDecodeError as exc:
            raise InvalidParameterError(f"programme file '{p}' is not valid TOML: {exc}") from None
        return cls.from_mapping(data, source=str(p))

    def to_toml(self) -> str:
        """The programme as a TOML file that :meth:`from_toml` reads back to the same programme.

        Angles are written as the shortest decimal number of degrees that converts back to the same
        radians, so a programme given in whole degrees is saved in whole degrees.

        Returns
        -------
        str

        Examples
        --------
        >>> mv = Movement("flexion-extension", math.radians(30.0), math.radians(20.0))
        >>> print(TherapyProgramme(mode=1, movements=(mv,), repetitions=3, rate=5.0).to_toml(), end="")
        name = "programme"
        mode = 1
        repetitions = 3
        rate_rep_per_min = 5.0
        pause_s = 0.0
        start_delay_s = 1.0
        <BLANKLINE>
        [[movement]]
        name = "flexion-extension"
        positive_deg = 30.0
        negative_deg = 20.0
        """
        import tomli_w  # the TOML writer: any name (quotes, newlines, control characters) stays valid TOML

        top: dict[str, Any] = {"name": str(self.name), "mode": int(self.mode), "repetitions": int(self.repetitions),
                               "rate_rep_per_min": float(self.rate), "pause_s": float(self.pause),
                               "start_delay_s": float(self.start_delay)}  # fmt: skip
        if self.duration is not None:
            top["duration_s"] = float(self.duration)
        if self.allow_mode2_abduction:
            top["allow_mode2_abduction"] = True
        if self.therapy != "passive":
            top["therapy"] = self.therapy
        if self.stiffness is not None:
            top["stiffness_nm_per_rad"] = float(self.stiffness)
        text = tomli_w.dumps(top)
        for mv in self.movements:  # each movement as a [[movement]] table, not an inline one: easier to read
            text += "\n[[movement]]\n" + tomli_w.dumps({"name": str(mv.name),
                                                        "positive_deg": float(degrees_text(mv.positive)),
                                                        "negative_deg": float(degrees_text(mv.negative))})  # fmt: skip
        return text


BUILTIN_PROGRAMMES = ("flexion-extension", "inversion-eversion", "flexion-and-abduction")
"""The example programmes shipped with rehabkit (``rehabkit/data/programmes/NAME.toml``)."""


def load_programme(spec: str | Path) -> TherapyProgramme:
    """An example programme by name (:data:`BUILTIN_PROGRAMMES`) or a programme TOML file.

    Parameters
    ----------
    spec : str or Path
        A name of :data:`BUILTIN_PROGRAMMES`, or the path of a ``.toml`` file.

    Returns
    -------
    TherapyProgramme

    Raises
    ------
    InvalidParameterError
        Neither a known name nor a readable, valid programme file.

    Examples
    --------
    >>> load_programme("flexion-extension").repetitions
    3
    """
    key = str(spec).strip()
    if key in BUILTIN_PROGRAMMES:
        text = resources.files("rehabkit.data.programmes").joinpath(f"{key}.toml").read_text(encoding="utf-8")
        return TherapyProgramme.from_mapping(tomllib.loads(text), source=key)
    path = Path(key)
    if path.suffix.lower() == ".toml" or path.exists():
        return TherapyProgramme.from_toml(path)
    raise InvalidParameterError(f"programme must be one of {list(BUILTIN_PROGRAMMES)} or a TOML file, got {key!r}")


def degrees_text(radians: float) -> str:
    """The shortest decimal number of degrees whose conversion to radians gives ``radians`` exactly.

    Examples
    --------
    >>> degrees_text(math.radians(30.0)), repr(math.degrees(math.radians(30.0)))
    ('30.0', '29.999999999999996')
    """
    return shortest_text(radians, math.degrees, math.radians)


def _co_simulation(s: float = 1.0) -> tuple[int, dict[int, PiecewiseProfile], float]:
    """Ankle thesis §6.5 (Fig. 6.6): psi_x 0 -> 46 -> -30 deg over [0, 1, 2] s; psi_y 0 -> 15 deg over [0, 2] s."""
    d = math.radians
    flexion = PiecewiseProfile.through([0.0, d(46), d(-30)], [0.0, 1.0 * s, 2.0 * s])
    abduction = PiecewiseProfile.through([0.0, d(15)], [0.0, 2.0 * s])
    return 1, {0: flexion, 1: abduction}, 2.0 * s + 0.5


def _flexion_test(s: float = 1.0) -> tuple[int, dict[int, PiecewiseProfile], float]:
    """Ankle thesis §6.6: psi_x 0 -> 30 deg on [1.25, 4.25] s, then back to 0 on [4.25, 7.25] s."""
    times = [1.25, 1.25 + 3.0 * s, 1.25 + 6.0 * s]
    return 1, {0: PiecewiseProfile.through([0.0, math.radians(30), 0.0], times)}, times[-1] + 0.75


PROFILES = {"co-simulation": _co_simulation, "flexion-test": _flexion_test}
"""The ankle thesis's reference motions by name (see :func:`named_profile`)."""


def named_profile(name: str, dt: float = 1e-3, time_scale: float = 1.0) -> tuple[int, AngleReference]:
    """One of the ankle thesis's reference motions, ``co-simulation`` or ``flexion-test``, and its mode (1).

    ``co-simulation`` is the profile of the thesis's co-simulation (§6.5, Fig. 6.6): psi_x 0 -> 46 ->
    -30 deg over [0, 1, 2] s with psi_y 0 -> 15 deg over [0, 2] s. ``flexion-test`` is its physical
    test (§6.6): psi_x 0 -> 30 deg on [1.25, 4.25] s and back on [4.25, 7.25] s. Both are degree-10
    rest-to-rest segments (6.30).

    Parameters
    ----------
    name : {"co-simulation", "flexion-test"}
    dt : float
        The sampling period (s).
    time_scale : float
        > 1 plays the motion that many times slower (the same angles; rates divided by it,
        accelerations by its square); in [0.001, 1000].

    Returns
    -------
    mode : int
        The operating mode, 1 for both.
    reference : AngleReference

    Raises
    ------
    InvalidParameterError
        An unknown name, or ``time_scale`` out of range.

    Examples
    --------
    >>> mode, ref = named_profile("flexion-test", time_scale=2.0)
    >>> mode, round(float(ref.time[-1]), 3), round(float(np.degrees(ref.angles[:, 0].max())), 6)
    (1, 13.999, 30.0)
    """
    if not (math.isfinite(time_scale) and 1e-3 <= time_scale <= 1e3):
        raise InvalidParameterError(f"time_scale must be in [0.001, 1000], got {time_scale!r}")
    if name not in PROFILES:
        raise InvalidParameterError(f"profile must be one of {sorted(PROFILES)}, got {name!r}")
    mode, profiles, duration = PROFILES[name](time_scale)
    return mode, _reference_from_profiles(profiles, duration, dt)
