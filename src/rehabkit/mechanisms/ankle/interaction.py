"""The patient's torque on the ankle robot, estimated without a force sensor.

An extended state observer per actuator estimates the lumped disturbance ``Phi`` of its carriage,
``q'' = Phi + (beta/J_eq) u``: not the control law's (6.27), whose estimate overshoots a step of the load by half,
but a third-order one of its own (:data:`OBSERVER_BANDWIDTH`), on the same readings and commands. With the drive's
model of :mod:`rehabkit.mechanisms.ankle.plant`,

    Phi = -(alpha/J_eq) q' - (p/J_eq) (xi + sgn(q') F_c(xi)),

where ``xi`` is the load the mechanism puts on the carriage and ``F_c`` the Coulomb friction of the drive train
(``k_m i_0 / p``) and of the thread (Shigley's raising or lowering share of ``|xi|``, by whether the load opposes
or drives the motion). The estimate removes what the model knows, in four steps:

1. the observer's load ``L = -(J_eq d + alpha x2)/p = xi + sgn(q') F_c(xi)`` (the back-EMF and viscous terms
   removed with the observer's speed ``y2``);
2. the friction, inverted: moving in direction ``d`` (the encoder's travel over the last :data:`TRAIL_TICKS`),
   ``xi = (L - d F_0) / (1 + r)`` when the load opposes the
   motion and ``/ (1 - l)`` when it drives it; sticking, the load is anywhere within the band the static friction
   allows, and the estimate holds its last value within that band (a change of the patient's torque that the
   static friction absorbs moves no motor: no estimate without a force sensor can see it);
3. the mechanism's statics at the pose the encoders give: the rods' forces ``f_i = xi_i / u_iz`` and the moment
   about O they put on the platform;
4. the platform's weight at that pose removed, and the moment projected on the two joint axes: the patient's
   generalised torques on the mode's angles (mode 1: ``e_x = R_y(psi_y) x`` and ``y``; mode 2 with psi_y
   locked: ``tau_z = -sum(xi_i dq_i/dpsi_z) - M_z``, the virtual work of the one DOF).

The platform's and the rods' inertia are not removed (the model plant has none; on MuJoCo's platform they are
below 0.1 N m on the therapy programmes). The compiled form is in
:mod:`rehabkit.mechanisms.ankle._loop_kernels` (``estimate_patient_torque``, ``locked_estimate_patient_torque``),
run by the supervisor every tick, which writes the estimate to the record
(:attr:`~rehabkit.mechanisms.ankle.signals.Aux.PATIENT_X_ESTIMATED`) and checks the patient's
interaction-torque limit on it. :func:`carriage_loads_from_observer` and :func:`patient_torque_from_loads` are the
readable forms, which a test holds against the kernels.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.actuators.dc_motor import ScrewActuator, encoder_counts_per_metre
from rehabkit.control.observers import discretize_disturbance_observer
from rehabkit.core.rotations import rotation_from_angles
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_mode
from rehabkit.mechanisms.ankle.kinematics import ROTATION_ORDER, slider_motion
from rehabkit.mechanisms.ankle.plant import PlatformLoad, platform_load_params
from rehabkit.mechanisms.ankle.statics import GRAVITY, AnkleMassModel

__all__ = [
    "OBSERVER_BANDWIDTH",
    "EstimatorParams",
    "make_estimator",
    "TRAIL_TICKS",
    "TRAIL_COUNTS",
    "SETTLE_TICKS",
    "carriage_loads_from_observer",
    "patient_torque_from_loads",
    "unloaded_carriage_loads",
    "MAX_LAG",
    "estimate_accuracy",
]

TRAIL_TICKS = 20
"""A carriage whose encoder moved :data:`TRAIL_COUNTS` or more over the last this many ticks moves that way (kinetic
friction); otherwise it is taken as sticking, its load within the static friction's band. The encoder decides, not
the observer's speed: a motor pushing against the static friction makes the observer believe in a motion (1 mm/s
and more) the carriage does not make, until its disturbance has learnt the friction. 20 ticks: a carriage at
0.7 mm/s (0.4 deg/s of the platform) shows its motion within them."""

SETTLE_TICKS = 100
"""A carriage that has just broken away is taken as sticking for this many more ticks (0.1 s): the force that broke it
away rose faster than the observer follows, and its lagging estimate would read as a step of the load. The
estimation observer's delay, 3/w, is 38 ms; on the MuJoCo plant, where the platform has its inertia, the breakaway's
transient lasts longer (with 40 ticks, a stiff patient's slow ramp read 8 N m at its start)."""

TRAIL_COUNTS = 2
"""The encoder counts of travel that show a slow carriage moving (two: one count can be the quantisation's edge)."""


OBSERVER_BANDWIDTH = 80.0
"""The estimation observer's bandwidth (rad/s): its disturbance estimate follows the load through
``w^3 / (s + w)^3``, a delay of about 3/w = 38 ms without overshoot
(:func:`rehabkit.control.observers.disturbance_observer_matrices`). The control law's observer (6.27) stays at its
40 rad/s: its estimate overshoots a load step by half, and a reflex is such a step."""


class EstimatorParams(NamedTuple):
    """What the supervisor needs to estimate the patient's torque (SI).

    Attributes
    ----------
    load_eta, load_speed : float
        The observer's load is ``-(load_eta eta1 + load_speed y2)``: ``J_eq/p`` (kg) and ``alpha/p`` (kg/s).
    friction : float
        The drive train's Coulomb friction at the carriage, ``k_m i_0 / p`` (N).
    raising, lowering : float
        The thread's friction as a fraction of ``|xi|`` when the load opposes the motion and when it drives it.
    settle_ticks : float
        :data:`SETTLE_TICKS`.
    trail_travel : float
        :data:`TRAIL_COUNTS` encoder counts (m): the travel over :data:`TRAIL_TICKS` that shows a slow carriage moving.
    load : PlatformLoad
        The platform's weight (its patient disabled).
    cog : ndarray, shape (3,)
        The platform's centre of gravity in its home frame (m), for mode 2's weight moment.
    torque_limit, soft_torque : float
        The patient's interaction-torque hard limit and soft edge on each angle (N m; the soft one inf when
        disabled).
    ad, bd : ndarray
        The estimation observer's discrete matrices (3, 3) and (3, 2) at :data:`OBSERVER_BANDWIDTH`.
    input_gain : float
        ``beta / J_eq`` (m/s^2 per V).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> est = make_estimator(load_ankle("prototype"), ScrewActuator(), PROTOTYPE_MASSES)
    >>> round(est.friction, 2), round(est.raising, 4), est.torque_limit
    (27.94, 0.5111, inf)
    """

    load_eta: float
    load_speed: float
    friction: float
    raising: float
    lowering: float
    trail_travel: float
    settle_ticks: float
    load: PlatformLoad
    cog: NDArray
    torque_limit: float
    soft_torque: float
    ad: NDArray
    bd: NDArray
    input_gain: float


def make_estimator(geometry: AnkleGeometry, actuator: ScrewActuator, masses: AnkleMassModel,
                   torque_limit: float = math.inf, soft_torque: float | None = None,
                   period: float = 1e-3) -> EstimatorParams:  # fmt: skip
    """The estimator's parameters for the drive ``actuator`` and the platform of ``masses``.

    Parameters
    ----------
    geometry : AnkleGeometry
    actuator : ScrewActuator
    masses : AnkleMassModel
    torque_limit : float
        The interaction-torque hard limit (N m; inf: none).
    soft_torque : float, optional
        Its soft edge (N m).
    period : float
        The control period (s).

    Returns
    -------
    EstimatorParams

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> make_estimator(load_ankle("prototype"), ScrewActuator().ideal(), PROTOTYPE_MASSES).friction
    0.0
    """
    act = actuator
    ad, bd = discretize_disturbance_observer(OBSERVER_BANDWIDTH, act.input_gain, period, act.alpha / act.j_eq)
    return EstimatorParams(
        load_eta=act.j_eq / act.p,
        load_speed=0.0,  # the back-EMF damping is in the observer's model
        friction=act.friction_torque / act.p,
        raising=act.raising_friction,
        lowering=act.lowering_friction,
        trail_travel=TRAIL_COUNTS / encoder_counts_per_metre(act),
        settle_ticks=float(SETTLE_TICKS),
        load=platform_load_params(geometry, masses, passive_torque=False),
        cog=np.asarray(masses.platform_cog, dtype=float).copy(),
        torque_limit=float(torque_limit),
        soft_torque=math.inf if soft_torque is None else float(soft_torque),
        ad=ad,
        bd=bd,
        input_gain=act.input_gain,
    )


def _load_moving(total: float, d: float, params: EstimatorParams) -> float:
    s = total - d * params.friction
    return s / (1.0 + params.raising) if d * s >= 0.0 else s / (1.0 - params.lowering)


def carriage_loads_from_observer(eta1: ArrayLike, speed: ArrayLike, readings: ArrayLike,
                                 params: EstimatorParams) -> NDArray:  # fmt: skip
    """One carriage's load ``xi`` (N) tick by tick from its observer's ``eta1`` (m/s^2) and ``y2`` (m/s) and its
    encoder's ``readings`` (m): steps 1 and 2 of the module's description, the readable form of the kernel.

    Moving (the encoder :data:`TRAIL_COUNTS` or more away from its reading :data:`TRAIL_TICKS` before, for more
    than :data:`SETTLE_TICKS`), the friction is kinetic against the motion. Otherwise the carriage is taken as
    sticking: its load is the last estimate, held within the band the static friction allows (the loads at which
    it would break away either way).

    Parameters
    ----------
    eta1, speed, readings : array_like, shape (n,)
    params : EstimatorParams

    Returns
    -------
    ndarray, shape (n,)

    Examples
    --------
    A carriage held still, its observer's load rising from 0 to 40 N: the estimate stays where it began (the band's
    middle, no load) until the band's lower edge, the load the static friction can no longer hide, passes it:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> est = make_estimator(load_ankle("prototype"), ScrewActuator(), PROTOTYPE_MASSES)
    >>> total = np.linspace(0.0, 40.0, 5)
    >>> carriage_loads_from_observer(-total / est.load_eta, np.zeros(5), np.zeros(5), est).round(2).tolist()
    [0.0, 0.0, 0.0, 1.36, 7.98]
    """
    e, v, y = (np.asarray(a, dtype=float) for a in (eta1, speed, readings))
    out = np.empty(e.shape)
    held = math.nan
    moving = 0
    n = TRAIL_TICKS
    for k in range(e.size):
        total = -(params.load_eta * e[k] + params.load_speed * v[k])
        travel = y[k] - y[k - n] if k >= n else math.nan
        d = 1.0 if travel >= params.trail_travel else (-1.0 if travel <= -params.trail_travel else 0.0)
        moving = moving + 1 if d != 0.0 else 0
        if d != 0.0 and moving > params.settle_ticks:
            xi = _load_moving(total, d, params)
        else:
            a, b = _load_moving(total, 1.0, params), _load_moving(total, -1.0, params)
            lo, hi = min(a, b), max(a, b)
            xi = 0.5 * (lo + hi) if math.isnan(held) else held
            xi = min(hi, max(lo, xi))
        held = out[k] = xi
    return out


def _axes(mode: OperatingMode, angles: NDArray) -> NDArray:
    """The unit axes (3, 3) whose moments are the generalised torques on ``(psi_x, psi_y, psi_z)``."""
    axes = np.zeros((3, 3))
    if mode is OperatingMode.MODE_1:  # R = R_y(psi_y) R_x(psi_x)
        axes[0] = [math.cos(angles[1]), 0.0, -math.sin(angles[1])]
        axes[1] = [0.0, 1.0, 0.0]
    else:  # psi_y locked at 0: R = R_z(psi_z)
        axes[2] = [0.0, 0.0, 1.0]
    return axes


def patient_torque_from_loads(geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike,
                              loads: ArrayLike, masses: AnkleMassModel) -> NDArray:  # fmt: skip
    """The patient's generalised torques (3,) (N m) on ``(psi_x, psi_y, psi_z)`` from the carriage loads ``xi``.

    Steps 3 and 4 of the module's description, by virtual work: the carriages' forces ``xi_i`` on the
    mechanism do the work ``xi . dq``, the weight and the patient the rest, so
    ``tau_k = -sum_i xi_i dq_i/dpsi_k - (G5 x W5) . e_k`` on the mode's free angles (zero on the locked one).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (3,)
        The pose (rad).
    loads : array_like, shape (2,)
        ``xi`` (N).
    masses : AnkleMassModel

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.plant import carriage_loads
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g, pose = load_ankle("prototype"), np.radians([10.0, 5.0, 0.0])
    >>> xi, _ = carriage_loads(g, 1, pose, PROTOTYPE_MASSES)  # the loads of M_P and the weight
    >>> from rehabkit.mechanisms.ankle.statics import passive_ankle_torque
    >>> tau = patient_torque_from_loads(g, 1, pose, xi, PROTOTYPE_MASSES)
    >>> bool(np.isclose(tau[0], passive_ankle_torque(pose[0]) * np.cos(pose[1])))
    True
    """
    m = check_mode(geometry, mode)
    a = np.asarray(angles, dtype=float)
    xi = np.asarray(loads, dtype=float)
    axes = _axes(m, a)
    tau = np.zeros(3)
    r = rotation_from_angles(a, ROTATION_ORDER)
    weight = np.cross(r @ masses.platform_cog, masses.platform_mass * np.asarray(GRAVITY, dtype=float))
    for k in range(3):
        if not axes[k].any():
            continue
        rates = np.zeros(3)
        rates[k] = 1.0
        dq = slider_motion(geometry, m, a[None, :], rates[None, :], np.zeros((1, 3)))[0][2:4]
        tau[k] = -float(xi @ dq) - float(weight @ axes[k])
    return tau


MAX_LAG = 0.2
"""The longest lag (s) :func:`estimate_accuracy` looks for."""


def estimate_accuracy(true: ArrayLike, estimated: ArrayLike, dt: float) -> dict[str, float]:
    """How well ``estimated`` follows ``true`` (one angle's torque, N m, sampled every ``dt``).

    Parameters
    ----------
    true, estimated : array_like, shape (n,)
    dt : float
        s.

    Returns
    -------
    dict
        ``rms_error_Nm``, ``peak_Nm`` (the largest true magnitude), ``relative_rms`` (their ratio), ``lag_s`` (the
        delay, 0 to :data:`MAX_LAG`, that best aligns the estimate with the truth: the least RMS error between the
        estimate and the truth shifted by it) and ``rms_error_at_lag_Nm`` (that error). The least-squares delay,
        not the peak of a cross-correlation: the torques of a therapy programme change slowly, and their
        correlation is flat over tens of milliseconds.

    Examples
    --------
    >>> t = np.arange(0.0, 10.0, 1e-3)
    >>> true = 5.0 * np.sin(t)
    >>> m = estimate_accuracy(true, 5.0 * np.sin(t - 0.03), 1e-3)
    >>> m["lag_s"], round(m["relative_rms"], 3)
    (0.03, 0.022)
    """
    a, b = np.asarray(true, dtype=float), np.asarray(estimated, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or a.size < 10:
        raise InvalidParameterError(f"torque series must be equal 1-D arrays of 10 or more, got {a.shape}, {b.shape}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise InvalidParameterError("torque series must be finite")
    err = b - a
    peak = float(np.abs(a).max())
    n = a.size
    lags = np.arange(0, min(int(round(MAX_LAG / dt)), n - 2) + 1)
    # mean((b[k:] - a[:n-k])^2) for every lag at once: the squares' running sums and the cross terms by FFT
    size = 1 << int(2 * n - 1).bit_length()
    cross = np.fft.irfft(np.fft.rfft(b, size) * np.conj(np.fft.rfft(a, size)), size)[lags]
    a2 = np.concatenate([[0.0], np.cumsum(a * a)])
    b2 = np.concatenate([[0.0], np.cumsum((b * b)[::-1])])
    scores = (b2[n - lags] + a2[n - lags] - 2.0 * cross) / (n - lags)
    best = int(np.argmin(scores))
    shifted = b[best:] - a[: a.size - best]
    rms = float(np.sqrt(np.mean(err**2)))
    return {
        "rms_error_Nm": rms,
        "peak_Nm": peak,
        "relative_rms": rms / peak if peak > 0 else math.inf,
        "lag_s": round(best * dt, 9),
        "rms_error_at_lag_Nm": float(np.sqrt(np.mean(shifted**2))),
    }


def unloaded_carriage_loads(geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike,
                            masses: AnkleMassModel) -> NDArray:  # fmt: skip
    """The carriage loads ``xi`` (2,) (N) at the pose ``angles`` with no patient torque: the platform's weight alone.

    The estimate starts from them (a carriage sticking at the first reading holds its load anywhere within the
    static friction's band; the patient's torque is taken as nothing until the loads leave it). Solved from the
    linear :func:`patient_torque_from_loads` by least squares (mode 2's one DOF: the least-norm pair).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g, pose = load_ankle("prototype"), np.radians([10.0, 5.0, 0.0])
    >>> xi = unloaded_carriage_loads(g, 1, pose, PROTOTYPE_MASSES)
    >>> bool(np.allclose(patient_torque_from_loads(g, 1, pose, xi, PROTOTYPE_MASSES), 0.0, atol=1e-9))
    True
    """
    c = patient_torque_from_loads(geometry, mode, angles, np.zeros(2), masses)
    a = np.column_stack([patient_torque_from_loads(geometry, mode, angles, e, masses) - c for e in np.eye(2)])
    return np.linalg.lstsq(a, -c, rcond=None)[0]
