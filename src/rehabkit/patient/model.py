"""A simulated patient's ankle: passive moment, voluntary effort, spasticity and tremor (SI).

The patient acts on the ankle's three anatomical angles, the platform's ``(psi_x, psi_y, psi_z)``: the thesis's
flexion (+, a plantarflexion) / extension (-, a dorsiflexion) about X, adduction (+) / abduction (-) about the RR
joint's fixed axis Y, and eversion (+) / inversion (-) about Z (:data:`rehabkit.mechanisms.ankle.geometry.DIRECTIONS`).
Its torque on each angle is a generalised torque (N m): the power it puts
into the platform is ``tau . psi'``. It is the sum of

* the **passive moment** of each axis, a linear spring about a neutral angle between two exponential
  end-of-range walls, and a viscous term (the double-exponential shape of Riener and Edrich, *J. Biomech.*
  32 (1999) 539-544, with parameters a person can read):

      tau_p = -k (psi - psi_0) - T_w [exp((psi - psi_hi)/w) - exp((psi_lo - psi)/w)] - b psi';

* **voluntary torque**: a profile in time (constant, sine) or one triggered by the programme's phase
  (``follow``: the patient pushes the way the programme moves, ``T tanh(psi_ref'(s) / FOLLOW_RATE)``);
* **spasticity**, a velocity-dependent stretch reflex (Lance's definition): when the axis is stretched
  (moved in the stretch direction ``d``) past the catch angle ``psi_c`` faster than the speed threshold
  ``v_th``, a resistance ``-d G (d psi' - v_th)`` (no reflex delay: the reflex's few tens of
  milliseconds move the catch by less than 0.5 deg at the speeds this robot can stretch);
* optionally **tremor**, a sinusoidal torque.

The compiled form is :func:`rehabkit.patient._kernels.patient_torque_into`; :func:`patient_torque` is its
readable twin, and a test holds them together. A patient loads from TOML (:func:`load_patient`), human
units in the keys (``_deg``, ``_Nm``), and :func:`patient_toml` writes one back.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.errors import InvalidParameterError

__all__ = [
    "AXES",
    "FOLLOW_RATE",
    "EFFORT_KINDS",
    "PassiveJoint",
    "Effort",
    "Spasticity",
    "Tremor",
    "PatientModel",
    "PatientParams",
    "patient_params",
    "no_patient_params",
    "patient_torque",
    "passive_elastic_torque",
    "BUILTIN_PATIENTS",
    "load_patient",
    "patient_from_mapping",
    "patient_from_toml",
    "patient_toml",
]

AXES = ("flexion-extension", "abduction-adduction", "inversion-eversion")
"""The anatomical axes by index, named as the programmes name their movements: 0 psi_x, 1 psi_y, 2 psi_z."""

FOLLOW_RATE = math.radians(2.0)
"""A ``follow`` effort is at 76 % of its torque once the programme moves at 2 deg/s (tanh(1)): the patient
pushes fully on a moving programme and lets go where it turns (rad/s)."""

EFFORT_KINDS = ("constant", "sine", "follow", "compensate")
"""The voluntary-effort profiles."""

_FRACTION = Bound("effort fraction", "", 0.0, 1.0)

_DEG = math.pi / 180.0
_ANGLE = Bound("passive angle", "rad", -math.pi / 2, math.pi / 2)
_STIFFNESS = Bound("passive stiffness", "N m/rad", 0.0, 2000.0)
_WALL = Bound("end-of-range wall torque", "N m", 0.0, 200.0)
_WIDTH = Bound("end-of-range wall width", "rad", 0.0, 1.0, open_lower=True)
_DAMPING = Bound("passive damping", "N m s/rad", 0.0, 50.0)
_TORQUE = Bound("voluntary torque", "N m", -100.0, 100.0)
_FREQUENCY = Bound("frequency", "Hz", 0.0, 20.0)
_GAIN = Bound("spasticity gain", "N m s/rad", 0.0, 500.0)
_THRESHOLD = Bound("spasticity speed threshold", "rad/s", 0.0, 10.0)
_TREMOR = Bound("tremor amplitude", "N m", 0.0, 50.0)
_LIMIT = Bound("interaction-torque limit", "N m", 0.0, 200.0, open_lower=True)


def _axis(value: Any) -> int:
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 3:
        return value
    if value in AXES:
        return AXES.index(value)
    raise InvalidParameterError(f"axis must be one of {list(AXES)}, got {value!r}")


@dataclass(frozen=True)
class PassiveJoint:
    """The passive moment of one axis: a spring about ``neutral``, exponential walls at ``lower``/``upper``, damping.

    Parameters
    ----------
    neutral : float
        The angle of zero elastic moment without the walls (rad).
    stiffness : float
        The spring's stiffness ``k`` (N m/rad).
    lower, upper : float
        Where the walls rise (rad): the moment there is ``T_w`` beyond the spring's.
    wall_torque : float
        ``T_w`` (N m).
    wall_width : float
        ``w`` (rad): the walls' torque grows e-fold every ``w``.
    damping : float
        ``b`` (N m s/rad).

    Examples
    --------
    >>> j = PassiveJoint(stiffness=10.0, lower=math.radians(-20), upper=math.radians(30))
    >>> round(float(passive_elastic_torque(j, math.radians(30.0))), 3)  # spring and wall at the upper wall
    -7.236
    >>> PassiveJoint(lower=0.5, upper=0.1)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: passive upper wall = 0.1 rad must be above the lower wall 0.5 rad and ...
    """

    neutral: float = 0.0
    stiffness: float = 5.0
    lower: float = -0.5
    upper: float = 0.5
    wall_torque: float = 2.0
    wall_width: float = math.radians(4.0)
    damping: float = 0.2

    def __post_init__(self) -> None:
        for key, bound in (("neutral", _ANGLE), ("lower", _ANGLE), ("upper", _ANGLE), ("stiffness", _STIFFNESS),
                           ("wall_torque", _WALL), ("wall_width", _WIDTH), ("damping", _DAMPING)):  # fmt: skip
            object.__setattr__(self, key, bound.check(getattr(self, key)))
        if not self.lower < self.neutral < self.upper:
            raise InvalidParameterError(
                f"passive upper wall = {self.upper:g} rad must be above the lower wall {self.lower:g} rad "
                f"and the neutral angle {self.neutral:g} rad"
            )


@dataclass(frozen=True)
class Effort:
    """A voluntary torque on one axis.

    Parameters
    ----------
    axis : str or int
        ``"flexion-extension"``, ``"abduction-adduction"`` or ``"inversion-eversion"`` (or 0, 1, 2).
    kind : str
        ``"constant"`` (``torque``), ``"sine"`` (``torque sin(2 pi f t)``), ``"follow"`` (``torque`` times
        the direction the programme moves, ``tanh(psi_ref' / FOLLOW_RATE)``, read at the programme's phase) or
        ``"compensate"`` (the patient moves on their own: the voluntary torque cancels ``fraction`` of the
        axis's own passive moment, spring, walls and damping; 1: the joint moves as if it had none).
    torque : float
        N m (signed for ``constant``).
    frequency : float
        Hz, for ``sine``.
    start, stop : float
        When the patient pushes (s).
    fraction : float
        ``compensate``: the share of the passive moment cancelled, in [0, 1].

    Examples
    --------
    >>> Effort("flexion-extension", "follow", 6.0).axis
    0
    >>> Effort("flexion-extension", "push", 6.0)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: effort kind must be one of ['constant', ..., 'compensate'], got 'push'
    """

    axis: int | str = 0
    kind: str = "follow"
    torque: float = 0.0
    frequency: float = 0.0
    start: float = 0.0
    stop: float = math.inf
    fraction: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "axis", _axis(self.axis))
        object.__setattr__(self, "fraction", _FRACTION.check(self.fraction))
        if self.kind not in EFFORT_KINDS:
            raise InvalidParameterError(f"effort kind must be one of {list(EFFORT_KINDS)}, got {self.kind!r}")
        object.__setattr__(self, "torque", _TORQUE.check(self.torque))
        object.__setattr__(self, "frequency", _FREQUENCY.check(self.frequency))
        if not (math.isfinite(self.start) and self.start >= 0.0 and self.stop > self.start):
            raise InvalidParameterError(f"effort stop = {self.stop:g} s must be after its start {self.start:g} s >= 0")


@dataclass(frozen=True)
class Spasticity:
    """A velocity-dependent stretch reflex on one axis.

    Parameters
    ----------
    axis : str or int
    direction : int
        +1 when moving the angle up stretches the spastic muscles, -1 when moving it down.
    catch_angle : float
        The angle past which (in ``direction``) the reflex can fire (rad).
    speed_threshold : float
        The stretch speed above which it fires (rad/s).
    gain : float
        ``G``: the resistance per rad/s above the threshold (N m s/rad).

    Examples
    --------
    >>> s = Spasticity("flexion-extension", 1, math.radians(5.0), math.radians(4.0), 40.0)
    >>> round(float(s.torque(math.radians(10.0), math.radians(14.0))), 3)  # 10 deg/s above the threshold
    -6.981
    """

    axis: int | str = 0
    direction: int = 1
    catch_angle: float = 0.0
    speed_threshold: float = 0.1
    gain: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "axis", _axis(self.axis))
        if self.direction not in (1, -1):
            raise InvalidParameterError(f"spasticity direction must be +1 or -1, got {self.direction!r}")
        object.__setattr__(self, "catch_angle", _ANGLE.check(self.catch_angle))
        object.__setattr__(self, "speed_threshold", _THRESHOLD.check(self.speed_threshold))
        object.__setattr__(self, "gain", _GAIN.check(self.gain))

    def torque(self, angle: ArrayLike, rate: ArrayLike) -> NDArray:
        """The reflex's torque (N m) on its axis at ``angle`` (rad) and ``rate`` (rad/s)."""
        d = float(self.direction)
        a, r = np.asarray(angle, dtype=float), np.asarray(rate, dtype=float)
        over = d * r - self.speed_threshold
        firing = (d * (a - self.catch_angle) > 0.0) & (over > 0.0)
        return np.where(firing, -d * self.gain * over, 0.0)


@dataclass(frozen=True)
class Tremor:
    """A sinusoidal torque on one axis (N m, Hz).

    Examples
    --------
    >>> Tremor("flexion-extension", 0.5, 5.0).frequency
    5.0
    """

    axis: int | str = 0
    amplitude: float = 0.0
    frequency: float = 5.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "axis", _axis(self.axis))
        object.__setattr__(self, "amplitude", _TREMOR.check(self.amplitude))
        object.__setattr__(self, "frequency", _FREQUENCY.check(self.frequency))


def _default_joints() -> tuple[PassiveJoint, PassiveJoint, PassiveJoint]:
    return (PassiveJoint(), PassiveJoint(), PassiveJoint())


@dataclass(frozen=True)
class PatientModel:
    """A simulated patient: the passive moment of each axis, voluntary efforts, spasticity and tremor.

    Parameters
    ----------
    name : str
    joints : tuple of three PassiveJoint
        Flexion-extension (psi_x), abduction-adduction (psi_y), inversion-eversion (psi_z).
    efforts, spasticity, tremor : tuples
        Of :class:`Effort`, :class:`Spasticity`, :class:`Tremor`.
    description : str
    interaction_torque : float, optional
        The hard limit of the torque between this patient and the robot on each angle (N m): a session stops
        beyond it (category 1). None: the robot's own limit.
    soft_interaction_torque : float, optional
        Its soft band's edge (N m): above it the programme slows and a warning is recorded.

    Examples
    --------
    >>> p = load_patient("spastic")
    >>> p.name, len(p.spasticity), round(math.degrees(p.spasticity[0].catch_angle), 1)
    ('spastic', 1, -5.0)
    """

    name: str = "patient"
    joints: tuple[PassiveJoint, PassiveJoint, PassiveJoint] = field(default_factory=_default_joints)
    efforts: tuple[Effort, ...] = ()
    spasticity: tuple[Spasticity, ...] = ()
    tremor: tuple[Tremor, ...] = ()
    description: str = ""
    interaction_torque: float | None = None
    soft_interaction_torque: float | None = None

    def __post_init__(self) -> None:
        if len(self.joints) != 3 or not all(isinstance(j, PassiveJoint) for j in self.joints):
            raise InvalidParameterError(f"a patient needs three passive joints, got {len(self.joints)}")
        hard, soft = self.interaction_torque, self.soft_interaction_torque
        if hard is not None:
            hard = _LIMIT.check(hard)
            object.__setattr__(self, "interaction_torque", hard)
        if soft is not None:
            soft = _LIMIT.check(soft)
            object.__setattr__(self, "soft_interaction_torque", soft)
            if hard is None or not soft < hard:
                raise InvalidParameterError(
                    f"soft interaction-torque limit = {soft:g} N m is not inside its hard limit "
                    f"(limit < {'none' if hard is None else format(hard, 'g')} N m)"
                )

    def with_effort(self, *efforts: Effort) -> PatientModel:
        """The same patient with ``efforts`` instead of its own.

        Examples
        --------
        >>> len(load_patient("normal").with_effort(Effort("flexion-extension", "constant", 3.0)).efforts)
        1
        """
        return replace(self, efforts=tuple(efforts))


class PatientParams(NamedTuple):
    """The patient in a loop: its parameters as arrays, for :func:`rehabkit.patient._kernels.patient_torque_into`.

    Attributes
    ----------
    enabled : float
        1.0 with a patient, 0.0 without (the kernel then gives zero).
    passive : ndarray, shape (3, 7)
        Per axis: neutral, stiffness, lower, upper, wall torque, wall width, damping.
    effort : ndarray, shape (n, 6)
        Per effort: axis, kind (index of :data:`EFFORT_KINDS`), torque, frequency, start, stop, fraction.
    spastic : ndarray, shape (n, 5)
        Per reflex: axis, direction, catch angle, speed threshold, gain.
    tremor : ndarray, shape (n, 3)
        Per tremor: axis, amplitude, frequency.
    programme_rates : ndarray, shape (ticks, 3)
        The programme's angle rates per tick (rad/s), which a ``follow`` effort reads at the phase.
    phase : ndarray, shape (2,)
        The loop's phase and rate (:attr:`rehabkit.sim.loop.LoopData.phase`), shared.

    Examples
    --------
    >>> params = patient_params(load_patient("normal"))
    >>> params.enabled, params.passive.shape
    (1.0, (3, 7))
    """

    enabled: float
    passive: NDArray
    effort: NDArray
    spastic: NDArray
    tremor: NDArray
    programme_rates: NDArray
    phase: NDArray


def patient_params(patient: PatientModel, programme_rates: ArrayLike | None = None,
                   phase: NDArray | None = None) -> PatientParams:  # fmt: skip
    """``patient``'s :class:`PatientParams`, with the programme's angle rates and the loop's phase array.

    Parameters
    ----------
    patient : PatientModel
    programme_rates : array_like, shape (ticks, 3), optional
        The programme's angle rates (rad/s) per tick; none: a ``follow`` effort stays at zero.
    phase : ndarray, shape (2,), optional
        The loop's phase array (shared, not copied); ``[0, 1]`` by default.

    Returns
    -------
    PatientParams

    Examples
    --------
    >>> patient_params(load_patient("spastic")).spastic.shape
    (1, 5)
    """
    passive = np.array([[j.neutral, j.stiffness, j.lower, j.upper, j.wall_torque, j.wall_width, j.damping]
                        for j in patient.joints])  # fmt: skip
    effort = np.array([[e.axis, EFFORT_KINDS.index(e.kind), e.torque, e.frequency, e.start, e.stop, e.fraction]
                       for e in patient.efforts]).reshape(-1, 7)  # fmt: skip
    spastic = np.array([[s.axis, s.direction, s.catch_angle, s.speed_threshold, s.gain]
                        for s in patient.spasticity]).reshape(-1, 5)  # fmt: skip
    tremor = np.array([[t.axis, t.amplitude, t.frequency] for t in patient.tremor]).reshape(-1, 3)
    rates = np.zeros((1, 3)) if programme_rates is None else np.ascontiguousarray(programme_rates, dtype=float)
    if rates.ndim != 2 or rates.shape[1] != 3 or rates.shape[0] == 0:
        raise InvalidParameterError(f"programme rates must have shape (ticks, 3), got {rates.shape}")
    return PatientParams(1.0, passive, effort, spastic, tremor, rates,
                         np.array([0.0, 1.0]) if phase is None else phase)  # fmt: skip


def no_patient_params(phase: NDArray | None = None) -> PatientParams:
    """The :class:`PatientParams` of no patient (``enabled`` 0.0): a loop without one has the same compiled types.

    Examples
    --------
    >>> no_patient_params().enabled
    0.0
    """
    return patient_params(PatientModel(), phase=phase)._replace(enabled=0.0)


def passive_elastic_torque(joint: PassiveJoint, angle: ArrayLike) -> NDArray:
    """The elastic part of the passive moment (N m) at ``angle`` (rad): spring and walls, no damping.

    Examples
    --------
    >>> j = PassiveJoint(stiffness=10.0)
    >>> round(float(passive_elastic_torque(j, 0.1)), 4)  # the spring's -1 N m, the walls' pull toward the middle
    -1.0061
    """
    a = np.asarray(angle, dtype=float)
    walls = np.exp((a - joint.upper) / joint.wall_width) - np.exp((joint.lower - a) / joint.wall_width)
    return -joint.stiffness * (a - joint.neutral) - joint.wall_torque * walls


def _follow(params: PatientParams, axis: int) -> float:
    rows = params.programme_rates
    s = params.phase[0]
    k = min(max(int(s), 0), rows.shape[0] - 1)
    k1 = min(k + 1, rows.shape[0] - 1)
    frac = min(max(s - k, 0.0), 1.0)
    rate = (1.0 - frac) * rows[k, axis] + frac * rows[k1, axis]
    return math.tanh(rate / FOLLOW_RATE)


def patient_torque(params: PatientParams, t: float, angles: ArrayLike, rates: ArrayLike) -> NDArray:
    """The patient's torque (3,) on the three angles (N m) at time ``t``: the readable form of the kernel.

    Parameters
    ----------
    params : PatientParams
    t : float
        s.
    angles, rates : array_like, shape (3,)
        ``(psi_x, psi_y, psi_z)`` (rad) and their rates (rad/s).

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    >>> params = patient_params(load_patient("normal"))
    >>> patient_torque(params, 0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]).round(3).tolist()  # toward psi_x's neutral 5 deg
    [0.719, -0.0, 0.025]
    """
    out = np.zeros(3)
    if params.enabled == 0.0:
        return out
    psi, w = np.asarray(angles, dtype=float), np.asarray(rates, dtype=float)
    passive = np.zeros(3)
    for i in range(3):
        n, k, lo, hi, tw, width, b = params.passive[i]
        passive[i] = -k * (psi[i] - n) - tw * (math.exp((psi[i] - hi) / width) - math.exp((lo - psi[i]) / width))
        passive[i] -= b * w[i]
    out[:] = passive
    for axis, kind, torque, freq, start, stop, fraction in params.effort:
        if not start <= t < stop:
            continue
        i, kind_name = int(axis), EFFORT_KINDS[int(kind)]
        if kind_name == "constant":
            out[i] += torque
        elif kind_name == "sine":
            out[i] += torque * math.sin(2.0 * math.pi * freq * (t - start))
        elif kind_name == "follow":
            out[i] += torque * _follow(params, i)
        else:
            out[i] -= fraction * passive[i]
    for axis, d, catch, threshold, gain in params.spastic:
        i = int(axis)
        over = d * w[i] - threshold
        if d * (psi[i] - catch) > 0.0 and over > 0.0:
            out[i] -= d * gain * over
    for axis, amplitude, freq in params.tremor:
        out[int(axis)] += amplitude * math.sin(2.0 * math.pi * freq * t)
    return out


# --- TOML ------------------------------------------------------------------------------------------

BUILTIN_PATIENTS = ("normal", "stiff", "spastic")
"""The patients that ship with rehabkit (``src/rehabkit/data/patients``)."""

_JOINT_KEYS = {  # TOML key -> (field, factor to SI)
    "neutral_deg": ("neutral", _DEG), "stiffness_Nm_per_rad": ("stiffness", 1.0), "lower_deg": ("lower", _DEG),
    "upper_deg": ("upper", _DEG), "wall_torque_Nm": ("wall_torque", 1.0), "wall_width_deg": ("wall_width", _DEG),
    "damping_Nm_s_per_rad": ("damping", 1.0),
}  # fmt: skip
_EFFORT_KEYS = {"axis": ("axis", None), "kind": ("kind", None), "torque_Nm": ("torque", 1.0),
                "frequency_Hz": ("frequency", 1.0), "start_s": ("start", 1.0), "stop_s": ("stop", 1.0),
                "fraction": ("fraction", 1.0)}  # fmt: skip
_SPASTIC_KEYS = {"axis": ("axis", None), "direction": ("direction", None), "catch_deg": ("catch_angle", _DEG),
                 "speed_threshold_deg_s": ("speed_threshold", _DEG), "gain_Nm_s_per_rad": ("gain", 1.0)}  # fmt: skip
_TREMOR_KEYS = {"axis": ("axis", None), "amplitude_Nm": ("amplitude", 1.0), "frequency_Hz": ("frequency", 1.0)}
_LIMIT_KEYS = {"interaction_torque_Nm": ("interaction_torque", 1.0),
               "soft_interaction_torque_Nm": ("soft_interaction_torque", 1.0)}  # fmt: skip


def _fields(section: str, table: Any, keys: dict) -> dict:
    if not isinstance(table, dict):
        raise InvalidParameterError(f"patient [{section}] must be a table, got {table!r}")
    unknown = sorted(set(table) - set(keys))
    if unknown:
        raise InvalidParameterError(f"patient [{section}] has unknown keys {unknown}; known: {sorted(keys)}")
    out = {}
    for key, value in table.items():
        name, factor = keys[key]
        if factor is None:
            out[name] = value
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InvalidParameterError(f"patient {section}.{key} must be a number, got {value!r}")
        else:
            out[name] = float(value) * factor
    return out


def patient_from_mapping(data: dict, name: str = "patient") -> PatientModel:
    """A patient from a mapping as :func:`patient_toml` writes it (human units in the keys).

    Parameters
    ----------
    data : dict
    name : str
        Its name when the mapping has none.

    Returns
    -------
    PatientModel

    Raises
    ------
    InvalidParameterError
        An unknown key, a value of the wrong type or beyond its bound.

    Examples
    --------
    >>> p = patient_from_mapping({"passive": {"flexion-extension": {"stiffness_Nm_per_rad": 12.0}}}, "mine")
    >>> p.name, p.joints[0].stiffness, p.joints[1].stiffness
    ('mine', 12.0, 5.0)
    >>> patient_from_mapping({"passive": {"knee": {}}})
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: patient [passive] has unknown axes ['knee']; known: [...]
    """
    if not isinstance(data, dict):
        raise InvalidParameterError(f"a patient must be a table, got {data!r}")
    unknown = sorted(set(data) - {"name", "description", "passive", "effort", "spasticity", "tremor", "limits"})
    if unknown:
        raise InvalidParameterError(f"patient has unknown keys {unknown}")
    passive = data.get("passive", {})
    if not isinstance(passive, dict) or set(passive) - set(AXES):
        raise InvalidParameterError(
            f"patient [passive] has unknown axes {sorted(set(passive) - set(AXES))}; known: {sorted(AXES)}"
        )
    joints = tuple(PassiveJoint(**_fields(f"passive.{a}", passive.get(a, {}), _JOINT_KEYS)) for a in AXES)

    def many(key, keys, cls):
        items = data.get(key, [])
        if not isinstance(items, list):
            raise InvalidParameterError(f"patient [[{key}]] must be an array of tables, got {items!r}")
        return tuple(cls(**_fields(key, item, keys)) for item in items)

    limits = _fields("limits", data.get("limits", {}), _LIMIT_KEYS)
    return PatientModel(
        **limits,
        name=str(data.get("name", name)),
        joints=joints,  # type: ignore[arg-type]
        efforts=many("effort", _EFFORT_KEYS, Effort),
        spasticity=many("spasticity", _SPASTIC_KEYS, Spasticity),
        tremor=many("tremor", _TREMOR_KEYS, Tremor),
        description=str(data.get("description", "")),
    )


def load_patient(spec: str | Path | PatientModel) -> PatientModel:
    """A built-in patient by name (:data:`BUILTIN_PATIENTS`) or one loaded from a TOML file.

    Parameters
    ----------
    spec : str, Path or PatientModel

    Returns
    -------
    PatientModel

    Raises
    ------
    InvalidParameterError
        Neither a known name nor a readable, valid patient file.

    Examples
    --------
    >>> round(load_patient("stiff").joints[0].stiffness, 1)
    40.0
    >>> load_patient("nobody")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: patient must be one of ['normal', 'stiff', 'spastic'] or a TOML file, ...
    """
    if isinstance(spec, PatientModel):
        return spec
    key = str(spec).strip().lower()
    if key in BUILTIN_PATIENTS:
        text = resources.files("rehabkit.data.patients").joinpath(f"{key}.toml").read_text(encoding="utf-8")
        return patient_from_toml(text, key)
    path = Path(str(spec))
    if path.suffix.lower() != ".toml" or not path.is_file():
        names = list(BUILTIN_PATIENTS)
        raise InvalidParameterError(f"patient must be one of {names} or a TOML file, got {str(spec)!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidParameterError(f"patient file {path} cannot be read: {exc}") from None
    return patient_from_toml(text, path.stem, source=f"patient file {path}")


def patient_from_toml(text: str, name: str = "patient", source: str = "patient") -> PatientModel:
    """A patient from TOML text as :func:`patient_toml` writes it (a file's, the records', the console's).

    Parameters
    ----------
    text : str
    name : str
        Its name when the text has none.
    source : str
        Where it came from, for the message when it is not TOML.

    Raises
    ------
    InvalidParameterError
        Not TOML, or not a valid patient.

    Examples
    --------
    >>> patient_from_toml(patient_toml(load_patient("spastic"))).spasticity == load_patient("spastic").spasticity
    True
    >>> patient_from_toml("stiffness = ")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: patient cannot be read: Invalid value (at end of document)
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidParameterError(f"{source} cannot be read: {exc}") from None
    return patient_from_mapping(data, name)


def _number(v: float) -> str:
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(round(float(v), 10))


def patient_toml(patient: PatientModel) -> str:
    """``patient`` as TOML, human units in the keys; :func:`load_patient` reads it back.

    Examples
    --------
    >>> p = load_patient("spastic")
    >>> patient_from_mapping(tomllib.loads(patient_toml(p))) == p
    True
    """
    lines = [f'name = "{patient.name}"']
    if patient.description:
        lines.append(f"description = {patient.description!r}".replace("'", '"'))
    for axis, joint in zip(AXES, patient.joints):
        lines += ["", f"[passive.{axis}]"]
        for key, (name, factor) in _JOINT_KEYS.items():
            lines.append(f"{key} = {_number(getattr(joint, name) / factor)}")

    def tables(key, items, keys):
        for item in items:
            lines.extend(["", f"[[{key}]]"])
            for k, (name, factor) in keys.items():
                value = getattr(item, name)
                if k == "axis":
                    lines.append(f'axis = "{AXES[value]}"')
                elif factor is None:
                    lines.append(f'{k} = "{value}"' if isinstance(value, str) else f"{k} = {value}")
                else:
                    lines.append(f"{k} = {_number(value / factor)}")

    limits = [(k, getattr(patient, name)) for k, (name, _) in _LIMIT_KEYS.items()]
    if any(v is not None for _, v in limits):
        lines += ["", "[limits]"] + [f"{k} = {_number(v)}" for k, v in limits if v is not None]
    tables("effort", patient.efforts, _EFFORT_KEYS)
    tables("spasticity", patient.spasticity, _SPASTIC_KEYS)
    tables("tremor", patient.tremor, _TREMOR_KEYS)
    return "\n".join(lines) + "\n"
