"""Closed-loop simulation of the fixed-hip biped: PD + gravity compensation at a fixed rate.

The experiments of biped thesis chapter 5 on the equations model (M, C, g of
:mod:`rehabkit.mechanisms.biped.dynamics`), run by the same fixed-rate
zero-order-hold loop as the ankle robot (:func:`rehabkit.sim.loop.run_fixed_rate`):

* the **sensor** reads the joint angles and rates;
* the **controller** is PD + gravity compensation (:mod:`rehabkit.control.pd`),
  law (4.3) or (2.79), gains Table 4.4; with ``motor_mode="actuated"`` it
  sends each motor the voltage ``v = R_a tau / (r K_a)``, the ``K v = R tau``
  of the robot–actuator model (2.33)/(4.1), clamped to the motor's supply;
* the **supervisor** stops the run when the state stops being finite or a
  joint goes beyond its anatomical limit by more than a margin;
* the **plant** is ``(M(q) + D_J) q'' + C q' + g + D_B q' = tau`` integrated by
  classical Runge-Kutta (the thesis's block model used RK4, §4.5) over each
  control period with the command held. ``D_J = diag(r^2 J_m)`` and
  ``D_B = diag(r^2 B)`` are the motors' reflected inertia and damping of
  (2.35) with ``motor_mode="actuated"``, zero otherwise (``"post"``: the
  thesis's equations model, where the motors' signals are computed afterwards
  from the motion by (B.41)).

Experiment 1 (position control, §5.2.1): from the hanging pose q = 0, the
right leg to flexion (hip 90°, knee 0°, ankle 20°), the left to extension
(hip -15°, knee -90°, ankle -25°). Experiment 2 (motion control, §5.2.2):
the gait references of :mod:`rehabkit.trajectories.gait`, 12-s cycles, left
leg half a cycle behind, starting on the reference (angles and rates).
docs/biped.md compares both experiments with the thesis.

Examples
--------
>>> from rehabkit.mechanisms.biped.simulation import position_experiment
>>> run = position_experiment(duration=1.0)
>>> run.stop_reason.label, run.metrics["settling_time_s"]["right_hip"]
('none', 0.392)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.actuators.catalog import CROUZET_82_830_502, CROUZET_82_850_002, MOTENERGY_ME1003
from rehabkit.actuators.gearbox import GearedJoint, MotorSignals
from rehabkit.control.pd import TABLE_4_4, PDLaw
from rehabkit.core.bounds import Bound
from rehabkit.core.lazy import lazy_import
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.biped.model import JOINT_NAMES, BipedModel, as_joint_array, check_joint_angles, load_biped
from rehabkit.sim.loop import Component, NoWork, PlantBuild, make_loop
from rehabkit.sim.record import Record, RecordedRun, SignalNames
from rehabkit.sim.safety import StopReason
from rehabkit.trajectories.gait import gait_reference

_kernels = lazy_import("rehabkit.mechanisms.biped._loop_kernels")

__all__ = [
    "BipedGains",
    "JointReference",
    "BipedPlant",
    "BipedPlantStart",
    "ModelPlant",
    "BipedPlantParams",
    "BipedPlantWork",
    "DynamicsWork",
    "PDParams",
    "PDWork",
    "JointLimitParams",
    "BIPED_SIGNALS",
    "default_motors",
    "BipedRun",
    "simulate",
    "position_experiment",
    "gait_experiment",
    "POSITION_SET_POINTS_DEG",
    "settling_times",
    "JOINT_KEYS",
    "RUN_BOUNDS",
]

RUN_BOUNDS: dict[str, Bound] = {
    "kp": Bound("proportional gain kp", "N m/rad", 0.0, 1e5),
    "kv": Bound("derivative gain kv", "N m s/rad", 0.0, 1e4),
    "period": Bound("control period", "s", 0.0, 0.01, open_lower=True),
    "set_point": Bound("set-point", "rad", -math.pi, math.pi),
    "joint_rate": Bound("joint rate", "rad/s", -1000.0, 1000.0),
    "cycles": Bound("number of gait cycles", "", 1.0 / 6000.0, 50.0),
    "duration": Bound("position experiment duration", "s", 0.002, 600.0),
}
"""The inputs of a biped run (SI): the bounds of :class:`BipedGains`, :func:`position_experiment`,
:func:`gait_experiment` and of ``qd0`` in :func:`simulate`.

* ``kp``: each proportional gain, [0, 1e5] N m/rad; ``kv``: each derivative gain, [0, 1e4] N m s/rad (Table 4.4's
  are at most 90 and 12; beyond these bounds the discrete loop at 1 ms is unstable for any link of
  :data:`~rehabkit.mechanisms.biped.model.MODEL_BOUNDS`);
* ``period``: the control period, (0, 10 ms];
* ``set_point``: each position set-point, [-180, 180] deg (as rad; the joint limits narrow it further);
* ``joint_rate``: each initial joint rate, [-1000, 1000] rad/s;
* ``cycles``: 12-s gait cycles, [1/6000, 50] (at least 2 ms, two control periods);
* ``duration``: the position experiment, [0.002, 600] s.
"""

#: The joints as metric keys: right_hip, right_knee, ... left_ankle.
JOINT_KEYS = tuple(n.replace(" ", "_") for n in JOINT_NAMES)

#: Experiment 1 set-points (deg): right leg to flexion, left leg to extension (thesis §5.2.1, Table 5.2).
POSITION_SET_POINTS_DEG = (90.0, 0.0, 20.0, -15.0, -90.0, -25.0)

#: Gear ratios (hip, knee, ankle): not in the thesis; documented placeholders (docs/biped.md, Motors).
DEFAULT_GEAR_RATIOS = (10.0, 50.0, 20.0)


def default_motors(ratios: tuple[float, float, float] = DEFAULT_GEAR_RATIOS) -> tuple[GearedJoint, ...]:
    """The thesis's motors (§4.3.3) on the six joints: ME1003 hips, 82 830 502 knees, 82 850 002 ankles.

    Parameters
    ----------
    ratios : tuple of float, optional
        Gear ratios ``r`` of hip, knee and ankle, the same on both legs
        (default :data:`DEFAULT_GEAR_RATIOS`; the thesis gives none).

    Returns
    -------
    tuple of GearedJoint
        Six geared motors in the order of the joint vector.

    Examples
    --------
    >>> [(j.motor.name, j.ratio) for j in default_motors()[:3]]
    [('Motenergy ME1003', 10.0), ('Crouzet 82 830 502 (67 W)', 50.0), ('Crouzet 82 850 002 (52 W)', 20.0)]
    """
    motors = (MOTENERGY_ME1003, CROUZET_82_830_502, CROUZET_82_850_002)
    return tuple(GearedJoint(m, r) for m, r in zip(motors * 2, tuple(ratios) * 2))


@dataclass(frozen=True)
class BipedGains:
    """PD gains per joint (N m/rad, N m s/rad), the law, and the control period (s). Default: Table 4.4, (4.3).

    Parameters
    ----------
    kp, kv : tuple of float, optional
        Six proportional (N m/rad) and derivative (N m s/rad) gains, >= 0, in
        the order of the joint vector (default Table 4.4, the same for both legs).
    law : PDLaw or str, optional
        ``PDLaw.VELOCITY_DAMPING`` (``"4.3"``, ``"velocity"``):
        ``tau = Kp (q_d - q) - Kv q' + g(q)``, eq. (4.3), the default; or
        ``PDLaw.ERROR_DAMPING`` (``"2.79"``, ``"4.11"``, ``"error"``):
        ``tau = Kp (q_d - q) + Kv (q_d' - q') + g(q)``, eq. (2.79).
    period : float, optional
        Control period (s), in (0, 10 ms].

    Raises
    ------
    InvalidParameterError
        Gains that are not six finite values >= 0, an unknown law or a period out of range.

    Examples
    --------
    >>> gains = BipedGains(law="2.79")
    >>> gains.law.name, gains.kp[:3], gains.kv[:3]
    ('ERROR_DAMPING', (90.0, 12.0, 1.3), (12.0, 1.6, 0.9))
    """

    kp: tuple[float, ...] = tuple(TABLE_4_4["kp"])
    kv: tuple[float, ...] = tuple(TABLE_4_4["kv"])
    law: PDLaw = PDLaw.VELOCITY_DAMPING
    period: float = 1e-3

    def __post_init__(self) -> None:
        object.__setattr__(self, "law", PDLaw.parse(self.law))
        for key in ("kp", "kv"):
            try:
                v = np.asarray(getattr(self, key), dtype=float)
            except (TypeError, ValueError):
                raise InvalidParameterError(f"gain {key} must be six numbers, got {getattr(self, key)!r}") from None
            if v.shape != (6,) or not np.all(np.isfinite(v)) or np.any(v < 0):
                shown = ", ".join(f"{x:g}" for x in np.ravel(v))
                raise InvalidParameterError(f"gain {key} must be six finite values >= 0, got ({shown})")
            for joint, x in zip(JOINT_NAMES, v):
                RUN_BOUNDS[key].check(float(x), f"{RUN_BOUNDS[key].name} of the {joint}")
            object.__setattr__(self, key, tuple(float(x) for x in v))
        object.__setattr__(self, "period", RUN_BOUNDS["period"].check(self.period))


# --- component types -------------------------------------------------------------------------


class DynamicsWork(NamedTuple):
    """Scratch of the equations model: M(q) (6, 6), C(q, q') q' (6,), g(q) (6,).

    Attributes
    ----------
    M : ndarray, shape (6, 6)
        Inertia matrix (kg m^2).
    h : ndarray, shape (6,)
        ``C(q, q') q'`` (N m).
    g : ndarray, shape (6,)
        Gravity torques (N m).

    Examples
    --------
    >>> import numpy as np
    >>> DynamicsWork(np.zeros((6, 6)), np.zeros(6), np.zeros(6))._fields
    ('M', 'h', 'g')
    """

    M: NDArray
    h: NDArray
    g: NDArray


class BipedPlantParams(NamedTuple):
    """The equations plant ``(M(q) + D_J) q'' + C q' + g + D_B q' = input_gain * u``, RK4 per period.

    With the motors in the loop this is the robot–actuator model (2.35) of the
    biped thesis; without, (2.23).

    Attributes
    ----------
    theta : ndarray, shape (2, 9)
        Lumped parameters per leg (:attr:`BipedModel.lumped_parameters`).
    extra_inertia : ndarray, shape (6,)
        ``D_J``: the motors' reflected inertia ``r^2 J_m`` (actuated), else 0 (kg m^2).
    extra_damping : ndarray, shape (6,)
        ``D_B``: their reflected damping ``r^2 B``, else 0 (N m s/rad).
    input_gain : ndarray, shape (6,)
        N m per unit of command: 1 for torques, ``r K_a / R_a`` per volt.
    substeps : int
        RK4 steps per control period.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> start = BipedPlantStart(load_biped(), 1e-3, np.zeros(12), 2, np.zeros(6), np.zeros(6), np.ones(6))
    >>> params = ModelPlant().build(start).component.params
    >>> type(params).__name__, params.substeps, params.input_gain.tolist()
    ('BipedPlantParams', 2, [1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    """

    theta: NDArray  # (2, 9) lumped parameters per leg
    extra_inertia: NDArray  # (6,) the motors' reflected inertia r^2 J_m (actuated), else 0
    extra_damping: NDArray  # (6,) their reflected damping r^2 B, else 0
    input_gain: NDArray  # (6,) N m per unit of command (1 for torques, r K_a / R_a per volt)
    substeps: int  # RK4 steps per control period


class BipedPlantWork(NamedTuple):
    """Scratch of :class:`ModelPlant` in the loop.

    Attributes
    ----------
    dyn : DynamicsWork
        M, C q', g at the current stage.
    tau : ndarray, shape (6,)
        Joint torques of the held command (N m).
    stages : ndarray, shape (4, 12)
        The RK4 stages.
    scratch : ndarray, shape (12,)
        The state at a stage.

    Examples
    --------
    >>> BipedPlantWork._fields
    ('dyn', 'tau', 'stages', 'scratch')
    """

    dyn: DynamicsWork
    tau: NDArray  # (6,) joint torques of the held command
    stages: NDArray  # (4, 12) RK4 stages
    scratch: NDArray  # (12,)


class PDParams(NamedTuple):
    """PD + gravity compensation per joint (Table 4.4) and the command it sends.

    Attributes
    ----------
    kp, kv : ndarray, shape (6,)
        Gains (N m/rad, N m s/rad).
    law : int
        A :class:`~rehabkit.control.pd.PDLaw`: (2.79) or (4.3).
    theta : ndarray, shape (2, 9)
        Lumped parameters, for g(q).
    out_gain : ndarray, shape (6,)
        Command per N m (1 for torques, ``1 / torque_per_volt`` for volts).
    u_limit : ndarray, shape (6,)
        The command's limit per joint (inf for torques, the motor's supply voltage).

    Examples
    --------
    >>> PDParams._fields
    ('kp', 'kv', 'law', 'theta', 'out_gain', 'u_limit')
    """

    kp: NDArray
    kv: NDArray
    law: int  # PDLaw
    theta: NDArray  # lumped parameters, for g(q)
    out_gain: NDArray  # command per N m (1 for torques, 1 / torque_per_volt for volts)
    u_limit: NDArray  # the command's limit per joint (inf for torques, the motor's supply voltage)


class PDWork(NamedTuple):
    """Scratch of the PD controller: g(q) and the torque it asks for (N m), each (6,).

    Examples
    --------
    >>> PDWork._fields
    ('g', 'tau')
    """

    g: NDArray
    tau: NDArray


class JointLimitParams(NamedTuple):
    """The supervisor's limits: it stops the run when a joint leaves ``[lower, upper]``.

    Attributes
    ----------
    lower, upper : ndarray, shape (6,)
        The anatomical limits widened by the margin (rad).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> limits, margin = load_biped().limits, np.radians(5.0)
    >>> np.degrees(JointLimitParams(limits.lower - margin, limits.upper + margin).upper[:3]).round(6)
    array([145.,  15.,  25.])
    """

    lower: NDArray  # (6,) rad, the anatomical limits widened by the margin
    upper: NDArray


class BipedPlantStart(NamedTuple):
    """What :func:`simulate` tells its plant factory.

    Attributes
    ----------
    model : BipedModel
        The biped.
    dt : float
        Control period (s).
    x0 : ndarray, shape (12,)
        ``(q, q')`` at the start (rad, rad/s).
    substeps : int
        Integration steps per control period.
    extra_inertia, extra_damping, input_gain : ndarray, shape (6,)
        As in :class:`BipedPlantParams`.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> start = BipedPlantStart(load_biped(), dt=1e-3, x0=np.zeros(12), substeps=2, extra_inertia=np.zeros(6),
    ...                         extra_damping=np.zeros(6), input_gain=np.ones(6))
    >>> start.model.name, start.dt
    ('P-A', 0.001)
    """

    model: BipedModel
    dt: float
    x0: NDArray  # (12,) (q, q') at the start
    substeps: int
    extra_inertia: NDArray
    extra_damping: NDArray
    input_gain: NDArray


class BipedPlant(Protocol):
    """What :func:`simulate` is handed as its plant (:class:`ModelPlant`, or
    :class:`rehabkit.multibody.biped.MujocoBipedPlant`).

    Attributes
    ----------
    name : str
        The plant's label.

    Examples
    --------
    Any object with a ``name`` and a ``build`` method is a plant; this one runs the equations model
    under another name:

    >>> class RenamedPlant:
    ...     name = "renamed"
    ...     def build(self, start):
    ...         built = ModelPlant().build(start)
    ...         return PlantBuild(self.name, built.kernel, built.component)
    >>> position_experiment(duration=0.1, plant=RenamedPlant()).plant
    'renamed'
    """

    name: str

    def build(self, start: BipedPlantStart) -> PlantBuild:
        """Build the plant for one run.

        Parameters
        ----------
        start : BipedPlantStart
            The model, period, initial state and motor terms of the run.

        Returns
        -------
        PlantBuild

        Examples
        --------
        See the class docstring.
        """
        ...


class ModelPlant:
    """The equations model (M, C, g of :mod:`rehabkit.mechanisms.biped.dynamics`), RK4 in the loop.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> start = BipedPlantStart(load_biped(), 1e-3, np.zeros(12), 2, np.zeros(6), np.zeros(6), np.ones(6))
    >>> ModelPlant().build(start).name
    'model'
    """

    name = "model"

    def build(self, start: BipedPlantStart) -> PlantBuild:
        """The loop kernel and component of the equations plant for ``start``.

        Parameters
        ----------
        start : BipedPlantStart
            The model, period, substeps and motor terms of the run.

        Returns
        -------
        PlantBuild

        Examples
        --------
        >>> import numpy as np
        >>> from rehabkit.mechanisms.biped import load_biped
        >>> start = BipedPlantStart(load_biped(), 1e-3, np.zeros(12), 4, np.zeros(6), np.zeros(6), np.ones(6))
        >>> ModelPlant().build(start).component.params.substeps
        4
        """
        params = BipedPlantParams(np.ascontiguousarray(start.model.lumped_parameters), start.extra_inertia,
                                  start.extra_damping, start.input_gain, int(start.substeps))  # fmt: skip
        work = BipedPlantWork(_dynamics_work(), np.zeros(6), np.zeros((4, 12)), np.zeros(12))
        return PlantBuild(self.name, _kernels.advance_biped, Component(params, work))


def _dynamics_work() -> DynamicsWork:
    return DynamicsWork(np.zeros((6, 6)), np.zeros(6), np.zeros(6))


#: The column names of the biped loop's record: joint angles (rad) and rates, their readings, the commands,
#: the plant's status, and the references.
BIPED_SIGNALS = SignalNames(
    state=JOINT_KEYS + tuple(f"{j}_rate" for j in JOINT_KEYS),
    measured=tuple(f"{j}_measured" for j in JOINT_KEYS) + tuple(f"{j}_rate_measured" for j in JOINT_KEYS),
    command=tuple(f"{j}_command" for j in JOINT_KEYS),
    aux=("plant_status",),
    reference=tuple(f"{j}_ref" for j in JOINT_KEYS) + tuple(f"{j}_rate_ref" for j in JOINT_KEYS)
    + tuple(f"{j}_accel_ref" for j in JOINT_KEYS),
)


# --- running ----------------------------------------------------------------------------------


class JointReference(NamedTuple):
    """Joint references sampled at the control period: time (n,) and q_d, q_d', q_d'' (n, 6), SI.

    Attributes
    ----------
    time : ndarray, shape (n,)
        A grid at the control period (s).
    q, qd, qdd : ndarray, shape (n, 6)
        Desired angles (rad), rates (rad/s) and accelerations (rad/s^2).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.trajectories.gait import gait_reference
    >>> t = np.arange(0.0, 12.0, 1e-3)
    >>> ref = JointReference(t, *gait_reference(t))
    >>> ref.q.shape
    (12000, 6)
    """

    time: NDArray
    q: NDArray
    qd: NDArray
    qdd: NDArray


@dataclass
class BipedRun(RecordedRun):
    """A recorded run (SI; columns by name in :attr:`record`) and its metrics (human units, unit-suffixed keys).

    The arrays (:class:`~rehabkit.sim.record.RecordedRun`): ``time`` (n,); ``reference`` (n, 18), q_d, q_d',
    q_d''; ``state`` (n, 12), q and q'; ``command`` (n, 6), joint torques (N m) or, with actuated motors,
    motor voltages (V).

    Parameters
    ----------
    model : BipedModel
        The biped that ran.
    record : Record
        The loop's record; its columns are named by :data:`BIPED_SIGNALS`.
    torque : ndarray, shape (n, 6)
        The controller's joint torque (N m).
    motors : tuple of GearedJoint
        One geared motor per joint.
    motor_mode : {"post", "actuated"}
        As in :func:`simulate`.
    experiment : str, optional
        A label.
    plant : str, optional
        The plant's name (``"model"`` or ``"mujoco"``).
    metrics : dict, optional
        :func:`run_metrics` and the experiment's own metrics.

    Examples
    --------
    >>> run = position_experiment(duration=0.2)
    >>> run.q.shape, run.reference.shape, run.motor_mode, run.plant
    ((200, 6), (200, 18), 'post', 'model')
    """

    model: BipedModel
    record: Record
    torque: NDArray  # (n, 6): the controller's joint torque (N m)
    motors: tuple[GearedJoint, ...]
    motor_mode: str
    experiment: str = "custom"
    plant: str = "model"
    metrics: dict = field(default_factory=dict)







    @property
    def q(self) -> NDArray:
        """(n, 6): joint angles (rad)."""
        return self.state[:, :6]

    @property
    def qd(self) -> NDArray:
        """(n, 6): joint rates (rad/s)."""
        return self.state[:, 6:]

    @property
    def error(self) -> NDArray:
        """``q_d - q`` (rad), as the thesis plots it."""
        return self.reference[:, :6] - self.q

    def accelerations(self) -> NDArray:
        """q'' (n, 6) of the plant at each recorded tick under that tick's command (for the motor signals).

        The accelerations of the equations plant (2.23), or (2.35) with the
        motors in the loop, in rad/s^2.

        Returns
        -------
        ndarray, shape (n, 6)

        Examples
        --------
        >>> run = position_experiment(duration=0.1)
        >>> run.accelerations()[0, :3].round(1)  # the set-point step at t = 0
        array([ 2080.6, -4741.7,  3440.1])
        """
        m = self.model
        extra_j, extra_b, gain = _motor_terms(self.motors, self.motor_mode)
        out = np.zeros((self.time.size, 12))
        _kernels.accelerations_batch(self.state, self.command * gain, m.lumped_parameters, extra_j, extra_b,
                                     _dynamics_work(), out)  # fmt: skip
        return out[:, 6:]

    def motor_signals(self) -> list[MotorSignals]:
        """Per joint: voltage, current, motor torque and speed, electrical and mechanical power.

        With ``motor_mode="post"``, from the motion by (B.41) of the biped
        thesis (:meth:`~rehabkit.actuators.gearbox.GearedJoint.signals`); with
        ``"actuated"``, from the voltage the controller sent, ``i_a = (v - K_b r q') / R_a``
        ((B.26)–(B.28) with ``L_a = 0``) and ``tau_m = K_a i_a`` (B.25).

        Returns
        -------
        list of MotorSignals
            Six, in the order of the joint vector; each field is an (n,) array, SI.

        Examples
        --------
        >>> run = position_experiment(duration=0.1)
        >>> round(float(run.motor_signals()[0].current[0]), 1)  # right hip (A), far beyond the motor: docs/biped.md
        2858.7
        """
        with np.errstate(over="ignore", invalid="ignore"):
            return self._motor_signals()

    def _motor_signals(self) -> list[MotorSignals]:
        qdd = self.accelerations()
        if self.motor_mode == "actuated":  # the motor's own equation (B.42) with the voltage the controller sent
            out = []
            for j, gj in enumerate(self.motors):
                mot, r = gj.motor, gj.ratio
                v = self.command[:, j]
                i = (v - mot.back_emf_constant * r * self.qd[:, j]) / mot.resistance
                tm = mot.torque_constant * i
                w = r * self.qd[:, j]
                out.append(MotorSignals(voltage=v, current=i, motor_torque=tm, motor_speed=w,
                                        electrical_power=v * i, mechanical_power=tm * w))  # fmt: skip
            return out
        return [gj.signals(self.qd[:, j], qdd[:, j], self.torque[:, j]) for j, gj in enumerate(self.motors)]


def _motor_terms(motors, motor_mode):
    if motor_mode == "actuated":
        return (np.array([m.reflected_inertia for m in motors]), np.array([m.reflected_damping for m in motors]),
                np.array([m.torque_per_volt for m in motors]))  # fmt: skip
    return np.zeros(6), np.zeros(6), np.ones(6)


def _joint_rates(qd0: ArrayLike) -> NDArray:
    """``qd0`` as six finite joint rates within ``RUN_BOUNDS["joint_rate"]`` (rad/s)."""
    rates = as_joint_array(qd0, "qd0")
    if rates.shape != (6,):
        raise InvalidParameterError(f"qd0 must be six joint rates (rad/s), got shape {rates.shape}")
    for joint, value in zip(JOINT_NAMES, rates):
        RUN_BOUNDS["joint_rate"].check(float(value), f"qd0 ({joint})")
    return rates


def simulate(
    model: BipedModel,
    reference: JointReference,
    *,
    q0: ArrayLike | None = None,
    qd0: ArrayLike | None = None,
    gains: BipedGains | None = None,
    motors: tuple[GearedJoint, ...] | None = None,
    motor_mode: Literal["post", "actuated"] = "post",
    limit_margin_deg: float = 5.0,
    substeps: int = 2,
    experiment: str = "custom",
    plant: BipedPlant | None = None,
) -> BipedRun:
    """Run the closed loop over the joint ``reference`` (sampled at the control period).

    Parameters
    ----------
    model : BipedModel
        The biped.
    reference : JointReference
        Time and ``(q_d, q_d', q_d'')``, each (n, 6), rad.
    q0, qd0 : array_like, optional
        The start (default: the reference's first sample, at rest).
    gains : BipedGains, optional
        PD gains, law and period (default Table 4.4, law (4.3), 1 ms).
    motors : tuple of GearedJoint, optional
        One geared motor per joint (default :func:`default_motors`).
    motor_mode : {"post", "actuated"}, optional
        ``"post"`` simulates the equations model (2.23) and computes the motor signals from the
        motion by (B.41); ``"actuated"`` puts the motors in the loop, the robot–actuator model
        (2.33)/(2.35), with the voltage limited to each motor's supply.
    limit_margin_deg : float, optional
        How far beyond its anatomical limit a joint may go before the supervisor stops the run (deg).
    substeps : int, optional
        RK4 steps per control period, in [1, 100].
    experiment : str, optional
        A label kept with the run.
    plant : BipedPlant, optional
        :class:`ModelPlant` (the equations model, default) or
        :class:`rehabkit.multibody.biped.MujocoBipedPlant` (MuJoCo's RK4 at the same step).

    Returns
    -------
    BipedRun
        With :func:`run_metrics` in ``metrics``.

    Raises
    ------
    InvalidParameterError
        A bad option, not six motors, a time grid not at the control period, or non-finite references.
    LimitExceededError
        References or ``q0`` beyond the joint limits.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> t = np.arange(0.0, 1.0, 1e-3)
    >>> q_ref = np.broadcast_to(np.radians([20, -20, 10, 0, 0, 0]), (t.size, 6))
    >>> zeros = np.zeros((t.size, 6))
    >>> run = simulate(load_biped(), JointReference(t, q_ref, zeros, zeros), q0=np.zeros(6))
    >>> run.stop_reason.label, np.degrees(run.q[-1, :3]).round(1)  # the ankle is the slow joint
    ('none', array([ 20. , -20. ,   7.7]))
    """
    gains = BipedGains() if gains is None else gains
    motors = default_motors() if motors is None else tuple(motors)
    plant = ModelPlant() if plant is None else plant
    if len(motors) != 6:
        raise InvalidParameterError(f"six geared motors are needed (one per joint), got {len(motors)}")
    if motor_mode not in ("post", "actuated"):
        raise InvalidParameterError(f"motor_mode must be 'post' or 'actuated', got {motor_mode!r}")
    if not (isinstance(substeps, int) and 1 <= substeps <= 100):
        raise InvalidParameterError(f"substeps must be an integer in [1, 100], got {substeps!r}")
    if not (math.isfinite(limit_margin_deg) and limit_margin_deg >= 0):
        raise InvalidParameterError(f"joint-limit margin must be finite and >= 0 deg, got {limit_margin_deg!r}")
    t = np.asarray(reference.time, dtype=float)
    dt = gains.period
    if t.ndim != 1 or t.size < 2 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise InvalidParameterError(f"time must be a grid with the control period {dt} s")
    ref = np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float).reshape(t.size, 6)
                                               for a in (reference.q, reference.qd, reference.qdd)],
                                              axis=1))  # fmt: skip
    if not np.all(np.isfinite(ref)):
        raise InvalidParameterError("the references must be finite")
    check_joint_angles(model, ref[:, :6])
    x = np.zeros(12)
    x[:6] = ref[0, :6] if q0 is None else check_joint_angles(model, q0)
    if qd0 is not None:
        x[6:] = _joint_rates(qd0)
    theta = np.ascontiguousarray(model.lumped_parameters)
    extra_j, extra_b, gain = _motor_terms(motors, motor_mode)
    if motor_mode == "actuated":
        out_gain, u_limit = 1.0 / gain, np.array([m.motor.voltage_limit for m in motors])
    else:
        out_gain, u_limit = np.ones(6), np.full(6, np.inf)
    margin = math.radians(limit_margin_deg)
    built = plant.build(BipedPlantStart(model, dt, x.copy(), int(substeps), extra_j, extra_b, gain))
    controller = Component(PDParams(np.array(gains.kp), np.array(gains.kv), int(gains.law), theta, out_gain, u_limit),
                           PDWork(np.zeros(6), np.zeros(6)))  # fmt: skip
    supervisor = Component(JointLimitParams(model.limits.lower - margin, model.limits.upper + margin), NoWork())
    loop = make_loop(built.kernel, ref, dt, plant=built.component, sensor=Component(NoWork(), NoWork()),
                     controller=controller, supervisor=supervisor, x0=x, aux0=np.zeros(1), names=BIPED_SIGNALS,
                     time=t, keepalive=built.keepalive)  # fmt: skip
    record = loop.run()
    command = record.command
    run = BipedRun(
        model=model, record=record, torque=command * gain if motor_mode == "actuated" else command.copy(),
        motors=motors, motor_mode=motor_mode, experiment=experiment, plant=built.name,
    )  # fmt: skip
    del loop, built  # the run is over: MuJoCo's model and data may go
    run.metrics = run_metrics(run)
    return run


def settling_times(time: NDArray, q: NDArray, target: NDArray, start: NDArray, band_deg: float = 0.5,
                   fraction: float = 0.02) -> NDArray:  # fmt: skip
    """Time after which each joint stays within ``max(fraction |step|, band)`` of its target (s; NaN if never).

    The thesis gives no criterion for its settling times (§5.2.1); this is the
    one docs/biped.md uses for Experiment 1.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Tick times (s).
    q : ndarray, shape (n, m)
        Joint angles (rad).
    target, start : ndarray, shape (m,)
        Set-points and initial angles (rad); the step is ``target - start``.
    band_deg : float, optional
        The smallest band (deg).
    fraction : float, optional
        The band as a fraction of the step.

    Returns
    -------
    ndarray, shape (m,)
        Measured from ``time[0]``; NaN for a joint still outside its band at the last tick.

    Examples
    --------
    >>> import numpy as np
    >>> q = np.array([[0.0], [0.5], [0.99], [1.0], [1.0]])
    >>> settling_times(np.arange(5.0), q, np.array([1.0]), np.array([0.0]))
    array([2.])
    """
    band = np.maximum(fraction * np.abs(target - start), math.radians(band_deg))
    outside = np.abs(q - target) > band
    out = np.full(q.shape[1], np.nan)
    for j in range(q.shape[1]):
        idx = np.flatnonzero(outside[:, j])
        if idx.size == 0:
            out[j] = time[0]
        elif idx[-1] < time.size - 1:
            out[j] = time[idx[-1] + 1]
    return out - time[0]


def _finite_only(value, found: list):
    """``value`` with every non-finite number replaced by None (noted in ``found``)."""
    if isinstance(value, dict):
        return {k: _finite_only(v, found) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_only(v, found) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        found.append(True)
        return None
    return value


def _checked(metrics: dict) -> dict:
    """A run that diverged (the supervisor stopped it) may leave overflowing numbers: they become null, and
    ``diverged`` says so, rather than NaN in a report."""
    found: list = []
    out = _finite_only(metrics, found)
    out["diverged"] = bool(found) or bool(metrics.get("diverged", False))
    return out


def run_metrics(run: BipedRun) -> dict:
    """Per-joint metrics in degrees, seconds, N m, V, A (keys carry their unit).

    Parameters
    ----------
    run : BipedRun
        A finished run.

    Returns
    -------
    dict
        Tracking errors, peak torques, motor voltages and currents per joint,
        the motor limits violated, the stop reason; non-finite numbers of a
        diverged run become None and ``diverged`` is True.

    Examples
    --------
    >>> run = position_experiment(duration=0.2)
    >>> m = run_metrics(run)
    >>> m["stopped"], m["diverged"], round(m["peak_torque_Nm"]["right_hip"], 2)
    (False, False, 141.37)
    """
    with np.errstate(over="ignore", invalid="ignore"):
        return _checked(_run_metrics(run))


def _run_metrics(run: BipedRun) -> dict:
    err = np.degrees(run.error)
    names = JOINT_KEYS
    out: dict = {
        "experiment": run.experiment,
        "duration_s": float(run.time[-1] - run.time[0] + (run.time[1] - run.time[0])) if run.time.size > 1 else 0.0,
        "stopped": run.stop_reason is not StopReason.NONE,
        "stop_reason": None if run.stop_reason is StopReason.NONE else run.stop_reason.label,
        "stop_time_s": run.stop_time,
        "motors": run.motor_mode,
        "plant": run.plant,
        "max_abs_error_deg": dict(zip(names, np.max(np.abs(err), axis=0).tolist())),
        "final_error_deg": dict(zip(names, err[-1].tolist())),
        "peak_torque_Nm": dict(zip(names, np.max(np.abs(run.torque), axis=0).tolist())),
    }
    signals = run.motor_signals()
    out["peak_motor_voltage_V"] = dict(zip(names, [float(np.max(np.abs(s.voltage))) for s in signals]))
    out["peak_motor_current_A"] = dict(zip(names, [float(np.max(np.abs(s.current))) for s in signals]))
    out["motor_limit_violations"] = [f"{n}: {v}" for n, gj, s in zip(names, run.motors, signals)
                                     for v in gj.violations(s)]  # fmt: skip
    return out


def position_experiment(
    model: BipedModel | None = None,
    set_points_deg: ArrayLike = POSITION_SET_POINTS_DEG,
    duration: float = 8.0,
    **kwargs: Any,
) -> BipedRun:
    """Experiment 1 (thesis §5.2.1): from the hanging pose, constant set-points (deg), ``duration`` s.

    Parameters
    ----------
    model : BipedModel, optional
        Default: :func:`~rehabkit.mechanisms.biped.model.load_biped` (P-A).
    set_points_deg : array_like, shape (6,), optional
        Set-points (deg); default :data:`POSITION_SET_POINTS_DEG`, the flexion and extension of Table 5.2.
    duration : float, optional
        Seconds, in (0, 600].
    **kwargs : Any
        Passed to :func:`simulate` (``gains``, ``motors``, ``motor_mode``, ``plant``, ...).

    Returns
    -------
    BipedRun
        Its metrics add ``settling_time_s`` (:func:`settling_times`), ``overshoot_deg`` and
        ``initial_torque_Nm``.

    Raises
    ------
    InvalidParameterError
        Not six set-points, or a duration out of range.
    LimitExceededError
        A set-point beyond the joint limits.

    Examples
    --------
    >>> run = position_experiment(duration=0.5)
    >>> [round(v, 2) for v in run.metrics["initial_torque_Nm"].values()]  # Kp q_d at q = 0, right leg first
    [141.37, 0.0, 0.45, -23.56, -18.85, -0.57]
    """
    model = load_biped() if model is None else model
    gains = kwargs.get("gains") or BipedGains()
    target = np.radians(np.asarray(set_points_deg, dtype=float))
    if target.shape != (6,):
        raise InvalidParameterError(f"six set-points are needed, got {set_points_deg!r}")
    if not np.all(np.isfinite(target)):
        raise InvalidParameterError(f"set-points must be finite numbers, got {set_points_deg!r}")
    for joint, value in zip(JOINT_NAMES, target):
        RUN_BOUNDS["set_point"].scaled(180.0 / math.pi, "deg").check(math.degrees(value), f"set-point ({joint})")
    check_joint_angles(model, target)
    RUN_BOUNDS["duration"].check(duration)
    if duration < 2 * gains.period:
        raise InvalidParameterError(
            f"position experiment duration = {duration:g} s is shorter than two control periods "
            f"(limit >= {2 * gains.period:g} s)"
        )
    t = np.arange(0.0, duration, gains.period)
    q_ref = np.broadcast_to(target, (t.size, 6))
    zeros = np.zeros((t.size, 6))
    run = simulate(model, JointReference(t, q_ref, zeros, zeros), q0=np.zeros(6), experiment="position", **kwargs)
    settle = settling_times(run.time, run.q, target, np.zeros(6))
    names = JOINT_KEYS
    run.metrics["settling_time_s"] = dict(zip(names, [None if math.isnan(s) else float(s) for s in settle]))
    with np.errstate(over="ignore", invalid="ignore"):
        overshoot = np.degrees(np.max(np.sign(target - 0.0)[None, :] * (run.q - target), axis=0))
    run.metrics["overshoot_deg"] = dict(zip(names, np.maximum(overshoot, 0.0).tolist()))
    run.metrics["initial_torque_Nm"] = dict(zip(names, run.torque[0].tolist()))
    run.metrics = _checked(run.metrics)
    return run


def gait_experiment(model: BipedModel | None = None, cycles: float = 2.0, **kwargs: Any) -> BipedRun:
    """Experiment 2 (thesis §5.2.2): ``cycles`` 12-s gait cycles starting on the reference (pose and rates:
    the left leg starts at 50 %, between two of the ankle's via points, where its reference moves).

    The references are :func:`rehabkit.trajectories.gait.gait_reference` (Tables 4.5–4.7).
    ``max_abs_error_deg`` covers the whole run; ``last_cycle_max_abs_error_deg`` the last full cycle.

    Parameters
    ----------
    model : BipedModel, optional
        Default: :func:`~rehabkit.mechanisms.biped.model.load_biped` (P-A).
    cycles : float, optional
        Number of gait cycles, in (0, 50].
    **kwargs : Any
        Passed to :func:`simulate`.

    Returns
    -------
    BipedRun
        Its metrics add ``last_cycle_max_abs_error_deg`` and ``last_cycle_rms_error_deg``.

    Raises
    ------
    InvalidParameterError
        ``cycles`` out of range, or a bad option of :func:`simulate`.

    Examples
    --------
    >>> errors = gait_experiment(cycles=1.0).metrics["last_cycle_max_abs_error_deg"]  # law (4.3)
    >>> [round(errors[k], 2) for k in ("right_hip", "right_knee", "right_ankle")]
    [3.26, 3.8, 12.08]
    >>> errors = gait_experiment(cycles=1.0, gains=BipedGains(law="2.79")).metrics["last_cycle_max_abs_error_deg"]
    >>> [round(errors[k], 2) for k in ("right_hip", "right_knee", "right_ankle")]
    [0.08, 0.21, 0.15]
    """
    model = load_biped() if model is None else model
    gains = kwargs.get("gains") or BipedGains()
    RUN_BOUNDS["cycles"].check(cycles)
    if 12.0 * cycles < 2 * gains.period:
        raise InvalidParameterError(
            f"number of gait cycles = {cycles:g} is shorter than two control periods "
            f"(limit >= {2 * gains.period / 12.0:g})"
        )
    t = np.arange(0.0, 12.0 * cycles, gains.period)
    q, qd, qdd = gait_reference(t)
    run = simulate(model, JointReference(t, q, qd, qdd), qd0=qd[0], experiment="gait", **kwargs)
    names = JOINT_KEYS
    last = run.time >= max(0.0, run.time[-1] - 12.0 + 1e-9)
    with np.errstate(over="ignore", invalid="ignore"):
        err = np.degrees(np.abs(run.error[last]))
        run.metrics["last_cycle_max_abs_error_deg"] = dict(zip(names, err.max(axis=0).tolist()))
        run.metrics["last_cycle_rms_error_deg"] = dict(zip(names, np.sqrt(np.mean(err**2, axis=0)).tolist()))
    run.metrics = _checked(run.metrics)
    return run
