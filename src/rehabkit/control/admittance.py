"""Active therapy: an admittance law that turns the patient's torque into the pose a position-controlled robot follows.

A robot whose drive cannot be back-driven (the ankle robot's lead screws) renders compliance by admittance: the
patient's torque ``tau`` (estimated, :mod:`rehabkit.mechanisms.ankle.interaction`) drives a virtual object, and the
position controller makes the platform follow it. Per angle, the object is the deviation ``d`` from an anchor
``a(s)`` (the programme's pose at the loop's phase ``s``, or the first pose), with

    M d'' + B d' + K d = tau + A(s) + E(a + d, d'),

discretised semi-implicitly (``d' += d'' dt``, then ``d += d' dt``); the commanded pose is ``a + d`` with the
rate ``a' + d'`` and the acceleration ``a'' + d''``. The modes (:class:`TherapyMode`):

- **passive**: no admittance, the programme is followed (the thesis's therapy);
- **assistive** (assist as needed): ``K`` is a guiding spring to the programme and ``A(s)`` an assistive torque
  learnt over the repetitions by the error-based law with forgetting of Emken, Bobrow and Reinkensmeyer
  (ICORR 2005; Emken et al., IEEE TNSRE 2007): at each phase of the cycle,
  ``A_{r+1}(s) = f A_r(s) + g e_r(s)`` with ``e = -d`` the lag behind the programme. The assistance grows where the
  patient falls behind and decays (by ``f`` a repetition) where the patient follows on their own;
- **resistive**: ``K`` is the stiffness set for the patient, about the programme's pose, with the damper ``B``;
- **active** (patient-driven): ``K = 0`` about the first pose, the patient moves the platform; past the programme's
  range (``lower``, ``upper``) an edge spring and damper ``E`` resist.

In every mode the object stays within the robot's range of motion (``robot_lower``, ``robot_upper``, a rigid virtual
stop: the patient pushing on it raises the interaction torque, which the supervisor limits). When the session
ends the object returns to its anchor under a critically damped spring (``fade``), the patient's torque no longer
read.

The compiled step is :func:`rehabkit.control._kernels.admittance_step`; :func:`admittance_step` here is its
readable twin, which a test holds it against.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.errors import InvalidParameterError

__all__ = [
    "TherapyMode",
    "parse_therapy_mode",
    "THERAPY_MODE_NAMES",
    "INTERACTION_BOUNDS",
    "InteractionSettings",
    "AdmittanceParams",
    "AdmittanceState",
    "admittance_params",
    "admittance_state",
    "admittance_step",
    "RUN",
    "FADE",
    "AXES",
    "LOWER",
    "UPPER",
    "ROBOT_LOWER",
    "ROBOT_UPPER",
    "FIRST",
    "BYPASS",
]

AXES, LOWER, UPPER, ROBOT_LOWER, ROBOT_UPPER, FIRST = range(6)
"""The rows of :attr:`AdmittanceParams.bounds`."""

RUN, FADE, BYPASS = 0.0, 1.0, 2.0
"""The admittance's state flag (``state[0]``): following the patient; returning to the anchor (the session's end);
bypassed (a stop's planned motion, which the law follows as given)."""


class TherapyMode(enum.IntEnum):
    """How the robot moves the patient: the programme alone, or with the patient's torque (see the module)."""

    PASSIVE = 0
    ASSISTIVE = 1
    RESISTIVE = 2
    ACTIVE = 3

    @property
    def label(self) -> str:
        """The mode's name in programmes, the CLI and the console.

        Examples
        --------
        >>> TherapyMode.ASSISTIVE.label
        'assistive'
        """
        return self.name.lower()


THERAPY_MODE_NAMES = tuple(m.label for m in TherapyMode)
"""The modes' names: passive, assistive, resistive, active."""


def parse_therapy_mode(value: TherapyMode | str | int) -> TherapyMode:
    """The mode named ``value`` (its name, or its number).

    Examples
    --------
    >>> parse_therapy_mode("resistive"), parse_therapy_mode(3).label
    (<TherapyMode.RESISTIVE: 2>, 'active')
    >>> parse_therapy_mode("free")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: therapy mode 'free' is not one of passive, assistive, resistive, active
    """
    if isinstance(value, TherapyMode):
        return value
    if isinstance(value, int) and not isinstance(value, bool) and value in TherapyMode._value2member_map_:
        return TherapyMode(value)
    if isinstance(value, str) and value.strip().lower() in THERAPY_MODE_NAMES:
        return TherapyMode[value.strip().upper()]
    raise InvalidParameterError(f"therapy mode {value!r} is not one of {', '.join(THERAPY_MODE_NAMES)}")


INTERACTION_BOUNDS: dict[str, Bound] = {
    "stiffness": Bound("stiffness", "N m/rad", 0.0, 2000.0, open_lower=True),
    "damping": Bound("damping", "N m s/rad", 0.0, 200.0, open_lower=True),
    "inertia": Bound("virtual inertia", "kg m^2", 0.0, 10.0, open_lower=True),
    "guide_stiffness": Bound("guiding stiffness", "N m/rad", 0.0, 2000.0, open_lower=True),
    "forgetting": Bound("forgetting factor", "", 0.0, 1.0, open_upper=True),
    "learning_gain": Bound("learning gain", "N m/rad", 0.0, 2000.0),
    "edge_stiffness": Bound("edge stiffness", "N m/rad", 0.0, 5000.0, open_lower=True),
    "edge_damping": Bound("edge damping", "N m s/rad", 0.0, 500.0),
}
"""The bounds of :class:`InteractionSettings`' fields (SI)."""

_UNIT_KEYS = {"stiffness": "stiffness_nm_per_rad", "damping": "damping_nms_per_rad", "inertia": "inertia_kgm2",
              "guide_stiffness": "guide_stiffness_nm_per_rad", "forgetting": "forgetting",
              "learning_gain": "learning_gain_nm_per_rad", "edge_stiffness": "edge_stiffness_nm_per_rad",
              "edge_damping": "edge_damping_nms_per_rad"}  # fmt: skip


@dataclass(frozen=True)
class InteractionSettings:
    """An active mode and its admittance (SI; the defaults suit an adult ankle on the ankle robot).

    Parameters
    ----------
    mode : TherapyMode or str
        passive, assistive, resistive or active.
    stiffness : float
        Resistive: the spring the patient pushes against (N m/rad), set per patient.
    damping : float
        The virtual damper (N m s/rad); with ``inertia``, the object's time constant.
    inertia : float
        The virtual inertia (kg m^2). Below about 0.1 the admittance's loop, closed through the torque estimate's
        delay (about 35 ms) and the patient's own stiffness, rings.
    guide_stiffness : float
        Assistive: the spring that pulls the foot to the programme (N m/rad).
    forgetting : float
        Assistive: the assistance kept from one repetition to the next, ``f`` in [0, 1).
    learning_gain : float
        Assistive: ``g``, the assistance learnt per radian of lag in a repetition (N m/rad). The learning converges
        while ``|f - g/K_guide| < 1``; with the patient's stiffness it converges faster.
    edge_stiffness, edge_damping : float
        Active: the resistance past the programme's range.

    Examples
    --------
    >>> s = InteractionSettings("resistive", stiffness=30.0)
    >>> s.mode.label, s.stiffness
    ('resistive', 30.0)
    >>> InteractionSettings("assistive", forgetting=1.0)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: forgetting factor = 1 is beyond its physical bound (limit < 1)
    """

    mode: TherapyMode | str = TherapyMode.PASSIVE
    stiffness: float = 40.0
    damping: float = 8.0
    inertia: float = 0.3
    guide_stiffness: float = 60.0
    forgetting: float = 0.85
    learning_gain: float = 40.0
    edge_stiffness: float = 150.0
    edge_damping: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "mode", parse_therapy_mode(self.mode))
        for key, bound in INTERACTION_BOUNDS.items():
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidParameterError(f"{bound.name} must be a number, got {value!r}")
            object.__setattr__(self, key, bound.check(float(value)))

    @property
    def active(self) -> bool:
        """Whether the mode reads the patient's torque (every mode but passive)."""
        return self.mode is not TherapyMode.PASSIVE

    @classmethod
    def from_mapping(cls, data: dict[str, Any], source: str = "interaction") -> InteractionSettings:
        """Settings from a mapping with the units in the keys (``mode``, ``stiffness_nm_per_rad``, ...).

        Examples
        --------
        >>> InteractionSettings.from_mapping({"mode": "resistive", "stiffness_nm_per_rad": 25}).stiffness
        25.0
        >>> InteractionSettings.from_mapping({"mode": "resistive", "stiffnes": 25})
        Traceback (most recent call last):
        ...
        rehabkit.errors.InvalidParameterError: interaction: unknown key 'stiffnes' (known: damping_nms_per_rad, ...)
        """
        known = {"mode", *_UNIT_KEYS.values()}
        for key in data:
            if key not in known:
                raise InvalidParameterError(f"{source}: unknown key {key!r} (known: {', '.join(sorted(known))})")
        values = {field: data[key] for field, key in _UNIT_KEYS.items() if key in data}
        return cls(mode=data.get("mode", "passive"), **values)

    def to_mapping(self) -> dict[str, Any]:
        """The settings with the units in the keys (:meth:`from_mapping` reads them back).

        Examples
        --------
        >>> InteractionSettings("active").to_mapping()["mode"]
        'active'
        """
        out: dict[str, Any] = {"mode": self.mode.label}
        out.update({key: getattr(self, field) for field, key in _UNIT_KEYS.items()})
        return out


class AdmittanceParams(NamedTuple):
    """The admittance law in the form the compiled step takes (:func:`admittance_params`).

    Examples
    --------
    >>> p = admittance_params(InteractionSettings("resistive", stiffness=25.0), [0, 0, 1], np.zeros(3),
    ...                       -np.ones(3), np.ones(3), -np.ones(3), np.ones(3), cycle=(0.0, 10), end_tick=10.0, dt=1e-3)
    >>> p.mode, p.stiffness, p.bounds[AXES].tolist()
    (2, 25.0, [0.0, 0.0, 1.0])

    Attributes
    ----------
    mode : int
        The :class:`TherapyMode`.
    inertia, damping, stiffness : float
        ``M``, ``B``, ``K`` (the guide's in assistive, the set stiffness in resistive, 0 in active).
    forgetting, learning_gain : float
        ``f``, ``g`` (assistive).
    edge_stiffness, edge_damping : float
        Active: past ``lower``/``upper``.
    fade_stiffness, fade_damping : float
        The return to the anchor at the session's end (critically damped).
    bounds : ndarray, shape (6, 3)
        Per angle (columns), the rows :data:`AXES`: 1.0 for the angles the mode moves, 0.0 for the others (followed
        as the programme has them); :data:`LOWER`, :data:`UPPER`: the active mode's edges, the programme's range
        (rad); :data:`ROBOT_LOWER`, :data:`ROBOT_UPPER`: the object's rigid stops (rad); :data:`FIRST`: the active
        mode's anchor, the programme's first pose (rad). One array: the loop passes its parameters by value every
        tick.
    cycle_start : float
        The phase (ticks) where the first repetition begins.
    cycle_ticks : int
        Ticks per repetition (and its pause): the assistance's memory.
    end_tick : float
        The programme's last phase: no learning after it.
    dt : float
        The control period (s).
    """

    mode: int
    inertia: float
    damping: float
    stiffness: float
    forgetting: float
    learning_gain: float
    edge_stiffness: float
    edge_damping: float
    fade_stiffness: float
    fade_damping: float
    bounds: NDArray
    cycle_start: float
    cycle_ticks: int
    end_tick: float
    dt: float


class AdmittanceState(NamedTuple):
    """The admittance's mutable arrays (:func:`admittance_state`).

    Examples
    --------
    >>> p = admittance_params(None, np.ones(3), np.zeros(3), -np.ones(3), np.ones(3), -np.ones(3), np.ones(3),
    ...                       cycle=(0.0, 40), end_tick=100.0, dt=1e-3)
    >>> st = admittance_state(p)
    >>> st.state.shape, st.memory.shape, st.command.shape
    ((21,), (40, 3), (3, 3))

    Attributes
    ----------
    state : ndarray, shape (21,)
        The flag (:data:`RUN`, :data:`FADE`, :data:`BYPASS`), ``d`` (3), ``d'`` (3), ``d''`` (3), the memory's last
        index, the assistance ``A`` applied this tick (3, N m), the programme's last angles (3) and rates (3),
        how many of them it has seen (0 to 2).
    memory : ndarray, shape (cycle_ticks, 3)
        The assistive torque ``A(s)`` over a repetition (N m).
    command : ndarray, shape (3, 3)
        The commanded angles, rates and accelerations (rad, rad/s, rad/s^2).
    """

    state: NDArray
    memory: NDArray
    command: NDArray


FADE_FREQUENCY = 8.0
"""The natural frequency (rad/s) of the return to the anchor at the session's end: within 1 deg of it in about 0.8 s
from 10 deg."""


def admittance_params(
    settings: InteractionSettings | None,
    axes: ArrayLike,
    first: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    robot_lower: ArrayLike,
    robot_upper: ArrayLike,
    *,
    cycle: tuple[float, int],
    end_tick: float,
    dt: float,
) -> AdmittanceParams:
    """The compiled step's parameters for ``settings`` (None: passive) over a programme.

    Parameters
    ----------
    settings : InteractionSettings or None
    axes : array_like, shape (3,)
        The angles the mode moves (1.0) and those it does not (0.0).
    first : array_like, shape (3,)
        The programme's first pose (rad): the active mode's anchor.
    lower, upper : array_like, shape (3,)
        The programme's range (rad): the active mode's edges.
    robot_lower, robot_upper : array_like, shape (3,)
        The robot's range (rad): the object's rigid stops.
    cycle : (float, int)
        Where the first repetition begins (ticks) and a repetition's ticks.
    end_tick : float
        The programme's end (ticks).
    dt : float
        The control period (s).

    Examples
    --------
    >>> p = admittance_params(InteractionSettings("active"), [1, 1, 0], np.zeros(3), -np.ones(3), np.ones(3),
    ...                       -np.ones(3), np.ones(3), cycle=(1000.0, 12000), end_tick=40000.0, dt=1e-3)
    >>> p.mode, p.stiffness, round(p.fade_stiffness / p.inertia, 1)
    (3, 0.0, 64.0)
    """
    s = InteractionSettings() if settings is None else settings
    mode = s.mode
    k = {TherapyMode.ASSISTIVE: s.guide_stiffness, TherapyMode.RESISTIVE: s.stiffness}.get(mode, 0.0)
    fade_k = s.inertia * FADE_FREQUENCY**2
    bounds = np.array([np.asarray(v, dtype=float).reshape(3) for v in (axes, lower, upper, robot_lower, robot_upper,
                                                                        first)])  # fmt: skip
    return AdmittanceParams(int(mode), s.inertia, s.damping, float(k), s.forgetting, s.learning_gain,
                            s.edge_stiffness, s.edge_damping, fade_k, 2.0 * math.sqrt(fade_k * s.inertia), bounds,
                            float(cycle[0]), max(1, int(cycle[1])), float(end_tick), float(dt))  # fmt: skip


def admittance_state(params: AdmittanceParams) -> AdmittanceState:
    """Fresh arrays for the compiled step: at the anchor, at rest, nothing learnt.

    Examples
    --------
    >>> p = admittance_params(None, np.ones(3), np.zeros(3), -np.ones(3), np.ones(3), -np.ones(3), np.ones(3),
    ...                       cycle=(0.0, 500), end_tick=1000.0, dt=1e-3)
    >>> admittance_state(p).memory.shape
    (500, 3)
    """
    state = np.zeros(21)
    state[10] = -1.0
    return AdmittanceState(state, np.zeros((params.cycle_ticks, 3)), np.zeros((3, 3)))


def admittance_step(
    p: AdmittanceParams, st: AdmittanceState, angles: ArrayLike, phase: float, torque: ArrayLike
) -> NDArray:
    """One period of the admittance (readable form; the compiled one is in :mod:`rehabkit.control._kernels`).

    ``angles`` are the programme's at the loop's ``phase`` (ticks) and ``torque`` the patient's estimated torque on
    each angle; updates ``st`` and returns the commanded (angles, rates, accelerations), shape (3, 3). The
    programme's rate and acceleration are its angles' differences over the last periods (as played: a programme
    the supervisor slows moves the anchor slower).

    Examples
    --------
    >>> p = admittance_params(InteractionSettings("resistive", stiffness=50.0), [1, 0, 0], np.zeros(3),
    ...                       -np.ones(3), np.ones(3), -np.ones(3), np.ones(3), cycle=(0.0, 100), end_tick=1e6, dt=1e-3)
    >>> st = admittance_state(p)
    >>> for _ in range(5000):
    ...     cmd = admittance_step(p, st, np.zeros(3), 0.0, [5.0, 0.0, 0.0])
    >>> round(float(cmd[0, 0]), 4)  # 5 N m on 50 N m/rad: 0.1 rad
    0.1
    """
    a, tau = np.asarray(angles, dtype=float), np.asarray(torque, dtype=float)
    state, memory, command = st
    flag = state[0]
    mode = p.mode
    seen = state[20]
    idx = -1
    if mode == TherapyMode.ASSISTIVE and flag == RUN and p.cycle_start <= phase < p.end_tick:
        idx = int(phase - p.cycle_start) % p.cycle_ticks
    learn = idx >= 0 and idx != int(state[10])
    for i in range(3):
        rate = (a[i] - state[14 + i]) / p.dt if seen >= 1.0 else 0.0
        accel = (rate - state[17 + i]) / p.dt if seen >= 2.0 else 0.0
        state[14 + i], state[17 + i] = a[i], rate
        state[11 + i] = 0.0
        b = p.bounds[:, i]
        if b[AXES] == 0.0 or flag == BYPASS:
            command[:, i] = (a[i], rate, accel)
            continue
        anchor = (b[FIRST], 0.0, 0.0) if mode == TherapyMode.ACTIVE else (a[i], rate, accel)
        d, v = state[1 + i], state[4 + i]
        if flag == FADE:
            force = -p.fade_stiffness * d - p.fade_damping * v
        else:
            force = tau[i] - p.stiffness * d - p.damping * v
            if idx >= 0:
                assist = memory[idx, i]
                force += assist
                if learn:
                    memory[idx, i] = p.forgetting * assist - p.learning_gain * d
                state[11 + i] = assist
            if mode == TherapyMode.ACTIVE:
                psi = anchor[0] + d
                if psi > b[UPPER]:
                    force -= p.edge_stiffness * (psi - b[UPPER]) + p.edge_damping * max(v, 0.0)
                elif psi < b[LOWER]:
                    force -= p.edge_stiffness * (psi - b[LOWER]) + p.edge_damping * min(v, 0.0)
        acc = force / p.inertia
        v = v + acc * p.dt
        d = d + v * p.dt
        psi = anchor[0] + d
        if psi > b[ROBOT_UPPER] or psi < b[ROBOT_LOWER]:  # the rigid stop: the object halts there
            d = min(b[ROBOT_UPPER], max(b[ROBOT_LOWER], psi)) - anchor[0]
            v, acc = 0.0, 0.0
        state[1 + i], state[4 + i], state[7 + i] = d, v, acc
        command[:, i] = (anchor[0] + d, anchor[1] + v, anchor[2] + acc)
    state[20] = min(seen + 1.0, 2.0)
    if learn:
        state[10] = float(idx)
    return command
