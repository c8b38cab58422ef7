"""The ankle robot as a plant for closed-loop simulation: parameters, work and the analytic model.

State ``x = (q1, q2, q1', q2', i1, i2)``. Each actuator follows the screw-driven DC model
(6.1)-(6.3) with its armature inductance, the drive train's Coulomb friction and the thread's
friction (:class:`DriveParams`); with ``L_a = 0`` and no friction it is (6.8),
``q'' = -(alpha/J_eq) q' - (p/J_eq) xi + (beta/J_eq) u``, integrated exactly over a control period
with the voltage and the load xi held. The H-bridge applies the duty cycle's average (or brakes, or
coasts: :mod:`rehabkit.actuators.hbridge`). The load xi_i on each
carriage comes from the mechanism: at the start of every period the platform pose is found from
the true slider positions (compiled Newton forward kinematics, seeded by the previous pose), and
the platform's moment balance about O,

    [B1 x u1 | B2 x u2 | n] (f1, f2, tau_c) = -(M_P(psi_x) x_hat + G5 x W5),

gives the rod forces f_i and xi_i = f_i u_iz. This is the stacked Newton-Euler statics of
:mod:`rehabkit.mechanisms.ankle.statics` with massless rods (5 g each, 1.5 % of the platform) and
without the platform's inertial moment (at most 0.07 N m on the co-simulation profile against M_P
up to 59 N m); a test holds the two together. F_P passes through O and loads no actuator.

Mode 2 as built (psi_y locked, thesis §5.4) is a one-DOF plant driven by both actuators; its
equations are in :mod:`rehabkit.mechanisms.ankle._loop_kernels`.

The plant writes the auxiliary signals of :class:`~rehabkit.mechanisms.ankle.signals.Aux`: the
true pose, the loads, det A and the forward-kinematics flag. The compiled steps are in
:mod:`rehabkit.mechanisms.ankle._loop_kernels`; this module holds their named parameters and work
(Pinocchio's model and data), the ``make_*`` functions, and :class:`ModelPlant`, the factory a
closed loop is handed (the MuJoCo plant, :class:`rehabkit.multibody.ankle.MujocoPlant`, is the other).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.actuators.hbridge import VNH2SP30, HBridge
from rehabkit.core.lazy import lazy_import
from rehabkit.core.rotations import rotation_from_angles
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, KinematicParams, OperatingMode, check_mode
from rehabkit.mechanisms.ankle.kinematics import ROTATION_ORDER, platform_points, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.signals import AUX_SIZE, PLATFORM_SIZE, Aux
from rehabkit.mechanisms.ankle.statics import (
    GRAVITY,
    PASSIVE_TORQUE_COEFFICIENTS,
    AnkleMassModel,
    passive_ankle_torque,
)
from rehabkit.patient.model import PatientParams, no_patient_params
from rehabkit.sim.loop import Component, PlantBuild

# compiled on first use (building a loop), so that importing this module needs no numba
_kernels = lazy_import("rehabkit.mechanisms.ankle._loop_kernels")
_kin_kernels = lazy_import("rehabkit.mechanisms.ankle._kinematics_kernels")

__all__ = [
    "PlatformLoad",
    "DriveParams",
    "make_drive",
    "PlantParams",
    "PlantWork",
    "LockedPlantParams",
    "LockedPlantWork",
    "PlantStart",
    "start_patient",
    "ModelPlant",
    "DevicePlant",
    "make_plant",
    "make_locked_plant",
    "analytic_start",
    "platform_load_params",
    "carriage_loads",
    "zoh_coefficients",
    "cog_coordinates",
    "pose_history",
    "locked_transmission_scale",
]


class PlatformLoad(NamedTuple):
    """What loads the platform besides the rods: the passive ankle torque and the platform's weight (SI).

    Attributes
    ----------
    mp_coeffs : ndarray, shape (5,)
        The M_P(psi_x) polynomial of eq. (4.79), highest power first, degrees -> N m.
    passive : float
        1.0 to apply M_P, 0.0 not to.
    g5_local : ndarray, shape (3,)
        The platform's centre of gravity in the basis of :func:`cog_coordinates`.
    m5 : float
        Platform mass (kg).
    gravity : ndarray, shape (3,)
        m/s^2.
    patient : PatientParams
        The simulated patient (:mod:`rehabkit.patient`), whose torque replaces M_P when it is enabled.
    dt : float
        The control period (s): the plant differentiates the pose over it for the patient's angle rates.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> load = platform_load_params(load_ankle("prototype"), PROTOTYPE_MASSES)
    >>> load.passive, round(load.m5, 4), load.g5_local.round(6).tolist(), load.patient.enabled
    (1.0, 0.3449, [0.333333, 0.333333, 0.0], 0.0)
    """

    mp_coeffs: NDArray  # M_P(psi_x) polynomial, eq. (4.79), highest power first, in degrees -> N m
    passive: float  # 1.0 to apply M_P, 0.0 not to
    g5_local: NDArray  # (3,) the platform's centre of gravity in the basis of cog_coordinates
    m5: float  # platform mass (kg)
    gravity: NDArray  # (3,) m/s^2
    patient: PatientParams  # the simulated patient (enabled 0.0: none); with one, M_P is off
    dt: float = 1e-3  # the control period (s), over which the pose is differentiated for the patient's rates


class DriveParams(NamedTuple):
    """The two actuators' motors and H-bridges over a control period (SI, accelerations of the carriage).

    Each motor has ``L_a di/dt = u - R_a i - k_e q'/p`` and ``J_eq q'' = -b q' + k_m i - p xi - tau_f``
    (the (6.1)-(6.3) of the ankle thesis with the inductance kept and Coulomb friction ``tau_f``). Over a
    period the current relaxes with ``exp(-R_a dt/L_a)``; its average drives the carriage, whose motion
    is integrated exactly (:func:`zoh_coefficients`) with the back-EMF part of that average as damping.
    With ``L_a = 0`` this is the thesis's (6.8) exactly. The bridge applies the duty cycle's average
    voltage (quantised), shorts the motor (brake) or opens it (coast): :class:`~rehabkit.actuators.hbridge.BridgeMode`.

    Attributes
    ----------
    zoh : ndarray, shape (2, 2, 3)
        Per actuator, :func:`zoh_coefficients` with the circuit closed (drive, brake) and open (coast).
    rate : ndarray, shape (2, 2)
        The damping rates (1/s) behind them.
    gain_u : ndarray, shape (2,)
        Carriage acceleration per volt of the period's average (m/s^2/V).
    gain_i : ndarray, shape (2,)
        Per ampere of the current at the period's start (m/s^2/A); 0 when ``L_a = 0``.
    gain_xi : ndarray, shape (2,)
        ``p / J_eq`` (m/s^2 per N of load).
    decay : ndarray, shape (2,)
        ``exp(-R_a dt / L_a)`` (0 when ``L_a = 0``).
    inv_r : ndarray, shape (2,)
        ``1 / R_a`` (1/Ohm).
    ke_p : ndarray, shape (2,)
        ``k_e / p`` (V per m/s).
    friction : ndarray, shape (2,)
        The drive train's Coulomb friction ``k_m i_0 / J_eq`` (m/s^2).
    raising, lowering : ndarray, shape (2,)
        The thread's friction per newton of load, moving against it and with it (m/s^2/N).
    supply : float
        V.
    duty_steps : float
        The PWM's duty resolution (0: continuous).

    Examples
    --------
    >>> from rehabkit.actuators.hbridge import VNH2SP30
    >>> drive = make_drive(ScrewActuator(), VNH2SP30, 1e-3)
    >>> round(float(drive.decay[0]), 4), drive.zoh.shape, round(float(drive.friction[0]), 4)
    (0.0907, (2, 2, 3), 0.0905)
    """

    zoh: NDArray  # (2, 2, 3) circuit closed / open
    rate: NDArray  # (2, 2) 1/s
    gain_u: NDArray  # (2,) m/s^2 per V of the period's average
    gain_i: NDArray  # (2,) m/s^2 per A at the period's start
    gain_xi: NDArray  # (2,) p/J_eq
    decay: NDArray  # (2,) exp(-R dt/L)
    inv_r: NDArray  # (2,) 1/R
    ke_p: NDArray  # (2,) k_e/p
    friction: NDArray  # (2,) k_m i_0 / J_eq
    raising: NDArray  # (2,) thread friction per N of load, against it
    lowering: NDArray  # (2,) with it
    supply: float
    duty_steps: float


def make_drive(actuator: ScrewActuator, bridge: HBridge, dt: float) -> DriveParams:
    """The drive parameters of both actuators (identical) for the period ``dt`` (:class:`DriveParams`).

    Parameters
    ----------
    actuator : ScrewActuator
    bridge : HBridge
    dt : float
        The control period (s).

    Returns
    -------
    DriveParams

    Examples
    --------
    With the thesis's ideal motor (no inductance, no friction) the closed-circuit step is (6.8)'s:

    >>> from rehabkit.actuators.hbridge import IDEAL_BRIDGE
    >>> act = ScrewActuator().ideal()
    >>> drive = make_drive(act, IDEAL_BRIDGE, 1e-3)
    >>> bool(drive.rate[0, 0] == act.alpha / act.j_eq), bool(drive.gain_u[0] == act.input_gain)
    (True, True)
    """
    act = actuator
    j, p, r, km = act.j_eq, act.p, act.armature_resistance, act.torque_constant
    mechanical = act.motor_friction / p + act.guide_friction * p
    if act.armature_inductance > 0.0:
        lam = r / act.armature_inductance
        decay = math.exp(-lam * dt)
        weight = (1.0 - decay) / (lam * dt)  # the start current's weight in the period's average
        closed = (mechanical + (1.0 - weight) * km * act.back_emf / (r * p)) / j
        gain_u = (1.0 - weight) * act.beta / j
    else:
        decay = weight = 0.0
        closed = act.alpha / j
        gain_u = act.input_gain
    rates = np.array([closed, mechanical / j])
    return DriveParams(
        zoh=np.stack([np.stack([zoh_coefficients(float(c), dt) for c in rates])] * 2),
        rate=np.stack([rates] * 2),
        gain_u=np.full(2, gain_u),
        gain_i=np.full(2, weight * km / j),
        gain_xi=np.full(2, p / j),
        decay=np.full(2, decay),
        inv_r=np.full(2, 1.0 / r),
        ke_p=np.full(2, act.back_emf / p),
        friction=np.full(2, act.friction_torque / j),
        raising=np.full(2, act.raising_friction * p / j),
        lowering=np.full(2, act.lowering_friction * p / j),
        supply=float(act.voltage_limit),
        duty_steps=float(bridge.duty_steps),
    )


class PlantParams(NamedTuple):
    """The analytic plant of mode 1 (and unlocked mode 2): its parameters in the loop (:func:`make_plant`).

    Attributes
    ----------
    kin : KinematicParams
        The geometry for the compiled forward kinematics.
    load : PlatformLoad
    drive : DriveParams
        The two motors and their bridges (:func:`make_drive`).
    stall_time : ndarray, shape (2,)
        When each actuator seizes (s; inf: never), an injected fault.
    det_scale : float
        ``e13 e23 c`` (m^3): det A is reported relative to it.
    measured : float
        1.0 when the plant is the robot itself (:class:`DevicePlant`): its state is what the device measured,
        written by the host each tick, and the plant step only computes its outputs; 0.0 for the model.

    Examples
    --------
    >>> PlantParams._fields
    ('kin', 'load', 'drive', 'stall_time', 'det_scale', 'measured')
    """

    kin: KinematicParams
    load: PlatformLoad
    drive: DriveParams  # the two motors and their bridges
    stall_time: NDArray  # (2,) when each actuator seizes (s; inf: never)
    det_scale: float  # e13 e23 c (m^3): det A is reported relative to it
    measured: float = 0.0  # 1.0: the robot itself, its state measured (DevicePlant)


class PlantWork(NamedTuple):
    """The analytic plant's mutable arrays.

    Attributes
    ----------
    history : ndarray, shape (3, 3)
        :func:`pose_history` of the forward kinematics along the run.
    pts : ndarray, shape (2, 3)
        Platform points of the current pose (m).
    psi : ndarray, shape (3,)
        The current pose (rad).
    xi : ndarray, shape (2,)
        Carriage loads held over the next period (N).
    platform : ndarray, shape (10,)
        The platform's true motion for the IMU (:class:`~rehabkit.mechanisms.ankle.signals.Platform`).
    patient : ndarray, shape (4,)
        The time of the outputs (s) and the patient's torque on ``(psi_x, psi_y, psi_z)`` there (N m).

    Examples
    --------
    >>> PlantWork._fields
    ('history', 'pts', 'psi', 'xi', 'platform', 'patient')
    """

    history: NDArray  # (3, 3) pose_history of the forward kinematics along the run
    pts: NDArray  # (2, 3) platform points of the current pose
    psi: NDArray  # (3,) the current pose
    xi: NDArray  # (2,) carriage loads held over the next period (N)
    platform: NDArray  # (10,) the platform's true motion for the IMU (signals.Platform)
    patient: NDArray  # (4,) the outputs' time (s) and the patient's torque on the three angles there (N m)


class LockedPlantParams(NamedTuple):
    """The one-DOF plant of mode 2 with psi_y locked (deviation D21): its parameters (:func:`make_locked_plant`).

    Attributes
    ----------
    kin : KinematicParams
    cog : ndarray, shape (3,)
        Platform centre of gravity in the home platform frame (m).
    m5 : float
        Platform mass (kg).
    gravity : ndarray, shape (3,)
    drive : DriveParams
        As :class:`PlantParams`.
    stall_time : ndarray, shape (2,)
    trans_scale : float
        ``|dq/dpsi_z|`` at home (m/rad): the transmission is reported relative to it.
    measured : float
        As :class:`PlantParams`.
    patient : PatientParams
        The simulated patient (:mod:`rehabkit.patient`; enabled 0.0: none): its torque on psi_z loads the platform.

    Examples
    --------
    >>> LockedPlantParams._fields[-3:]
    ('trans_scale', 'measured', 'patient')
    """

    kin: KinematicParams
    cog: NDArray  # (3,) platform centre of gravity in the home platform frame (m)
    m5: float
    gravity: NDArray
    drive: DriveParams
    stall_time: NDArray
    trans_scale: float  # |dq/dpsi_z| at home (m/rad): the transmission is reported relative to it
    measured: float = 0.0  # 1.0: the robot itself, its state measured (DevicePlant)
    patient: PatientParams | None = None  # the simulated patient (enabled 0.0: none)


class LockedPlantWork(NamedTuple):
    """The locked plant's mutable arrays.

    Attributes
    ----------
    motion : ndarray, shape (2,)
        ``(psi_z, psi_z')`` (rad, rad/s).
    d : ndarray, shape (6, 3)
        Scratch of the compiled slider motion.
    qs : ndarray, shape (6,)
        Sliders and their first two derivatives with respect to psi_z.
    xi : ndarray, shape (2,)
        Carriage loads (N).
    platform : ndarray, shape (10,)
        The platform's true motion for the IMU (:class:`~rehabkit.mechanisms.ankle.signals.Platform`).
    patient : ndarray, shape (4,)
        As :attr:`PlantWork.patient`.

    Examples
    --------
    >>> LockedPlantWork._fields
    ('motion', 'd', 'qs', 'xi', 'platform', 'patient')
    """

    motion: NDArray  # (theta, theta') = (psi_z, psi_z')
    d: NDArray  # (6, 3) scratch of locked_slider_motion
    qs: NDArray  # (6,) sliders and their derivatives with respect to psi_z
    xi: NDArray  # (2,) carriage loads (N)
    platform: NDArray  # (10,) the platform's true motion for the IMU (signals.Platform)
    patient: NDArray  # (4,) the time (s) and the patient's torque on the three angles (N m)


class PlantStart(NamedTuple):
    """What a closed loop tells its plant factory: the mechanism, the run's period, faults and first pose.

    Attributes
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode
    masses : AnkleMassModel
    actuator : ScrewActuator
    dt : float
        The control period (s).
    first_pose : ndarray, shape (3,)
        Platform angles of the reference's first row (rad).
    stall_time : ndarray, shape (2,)
        When each actuator seizes (s; inf: never).
    passive_torque : bool
        Apply M_P.
    det_scale : float
        The singularity measure's unit (see :attr:`PlantParams.det_scale`,
        :attr:`LockedPlantParams.trans_scale`).
    first_sliders : ndarray, shape (2,)
        Slider positions of the reference's first row (m).
    bridge : HBridge
        The motor drivers (the VNH2SP30 by default).
    platform : ndarray, shape (10,), optional
        The platform's true motion (:class:`~rehabkit.mechanisms.ankle.signals.Platform`), which the plant
        writes every period and the IMU model reads; a new one by default.
    patient : PatientParams, optional
        The simulated patient (:func:`rehabkit.patient.patient_params`); none by default (M_P loads the platform).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.actuators.dc_motor import ScrewActuator
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g = load_ankle("prototype")
    >>> start = PlantStart(geometry=g, mode=OperatingMode.MODE_1, masses=PROTOTYPE_MASSES, actuator=ScrewActuator(),
    ...                    dt=1e-3, first_pose=np.zeros(3), stall_time=np.full(2, np.inf), passive_torque=True,
    ...                    det_scale=g.e13 * g.e23 * g.c, first_sliders=solve_inverse_kinematics(g, 1, [0.0, 0.0, 0.0]))
    >>> start.mode, start.first_sliders.round(7).tolist()
    (<OperatingMode.MODE_1: 1>, [-0.0082367, -0.0082367])
    """

    geometry: AnkleGeometry
    mode: OperatingMode
    masses: AnkleMassModel
    actuator: ScrewActuator
    dt: float
    first_pose: NDArray  # (3,) platform angles of the reference's first row (rad)
    stall_time: NDArray  # (2,)
    passive_torque: bool
    det_scale: float  # the singularity measure's unit (see PlantParams.det_scale, LockedPlantParams.trans_scale)
    first_sliders: NDArray  # (2,) slider positions of the reference's first row (m)
    bridge: HBridge = VNH2SP30
    platform: NDArray | None = None
    patient: PatientParams | None = None


def start_patient(start: PlantStart) -> PatientParams:
    """The patient of ``start``: its own, or :func:`~rehabkit.patient.no_patient_params` when it has none.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g = load_ankle("prototype")
    >>> start = PlantStart(g, OperatingMode.MODE_1, PROTOTYPE_MASSES, ScrewActuator(), 1e-3, np.zeros(3),
    ...                    np.full(2, np.inf), True, 1.0, np.zeros(2))
    >>> start_patient(start).enabled
    0.0
    """
    return no_patient_params() if start.patient is None else start.patient


def platform_motion(start: PlantStart) -> NDArray:
    """The platform-motion array of ``start`` (a new one, zeros, when it has none).

    Examples
    --------
    >>> platform_motion(PlantStart(*([None] * 10))).shape
    (10,)
    """
    return np.zeros(PLATFORM_SIZE) if start.platform is None else start.platform


def zoh_coefficients(rate: float, dt: float) -> NDArray:
    """``(e, f, g)`` such that ``q'' = -rate q' + drive`` held over ``dt`` gives ``q+ = q + f v + g drive`` and
    ``v+ = e v + f drive`` exactly.

    The exact discretisation of the actuator model (6.8) with the voltage and the load held.

    Parameters
    ----------
    rate : float
        ``alpha / J_eq`` (1/s), >= 0.
    dt : float
        The period (s).

    Returns
    -------
    ndarray, shape (3,)
        ``(e, f, g)``; below ``rate dt = 1e-9`` the limits ``(1, dt, dt^2/2)``.

    Examples
    --------
    >>> zoh_coefficients(0.0, 1e-3).tolist()
    [1.0, 0.001, 5e-07]
    """
    if rate * dt < 1e-9:
        return np.array([1.0, dt, 0.5 * dt * dt])
    e = math.exp(-rate * dt)
    f = (1.0 - e) / rate
    return np.array([e, f, (dt - f) / rate])


def cog_coordinates(home_points: NDArray, cog: NDArray) -> NDArray:
    """Coordinates of ``cog`` in the basis (b1, b2, b1 x b2) of the home points, for the compiled load balance.

    Parameters
    ----------
    home_points : ndarray, shape (2, 3)
        B1, B2 at home (m).
    cog : ndarray, shape (3,)
        A point in the home platform frame (m).

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    The prototype's G5, the centroid of O, B1, B2:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g = load_ankle("prototype")
    >>> cog_coordinates(g.home_points, PROTOTYPE_MASSES.platform_cog).round(6).tolist()
    [0.333333, 0.333333, 0.0]
    """
    b1, b2 = home_points
    basis = np.column_stack([b1, b2, np.cross(b1, b2)])
    return np.linalg.solve(basis, cog)


def pose_history(start: ArrayLike) -> NDArray:
    """History array for tracking the pose along a run, starting at the pose ``start`` (3,).

    The compiled forward kinematics extrapolates its seed from the last poses kept here.

    Parameters
    ----------
    start : array_like, shape (3,)
        The first pose (rad).

    Returns
    -------
    ndarray, shape (3, 3)
        ``start`` in the middle row, NaN elsewhere.

    Examples
    --------
    >>> pose_history([0.1, 0.0, 0.0]).tolist()
    [[nan, nan, nan], [0.1, 0.0, 0.0], [nan, nan, nan]]
    """
    h = np.full((3, 3), np.nan)
    h[1] = start
    return h


def platform_load_params(geometry: AnkleGeometry, masses: AnkleMassModel, passive_torque: bool = True,
                         patient: PatientParams | None = None, dt: float = 1e-3) -> PlatformLoad:  # fmt: skip
    """The platform's loads for the compiled balance: M_P and the platform's weight, eq. (4.79) of the ankle thesis.

    Parameters
    ----------
    geometry : AnkleGeometry
    masses : AnkleMassModel
    passive_torque : bool
        Apply M_P (ignored with an enabled ``patient``, whose own passive moment replaces it).
    patient : PatientParams, optional
        The simulated patient; none by default.
    dt : float
        The control period (s).

    Returns
    -------
    PlatformLoad

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import MASSLESS
    >>> platform_load_params(load_ankle("prototype"), MASSLESS, passive_torque=False).passive
    0.0
    """
    patient = no_patient_params() if patient is None else patient
    return PlatformLoad(
        mp_coeffs=np.array(PASSIVE_TORQUE_COEFFICIENTS),
        passive=1.0 if (passive_torque and patient.enabled == 0.0) else 0.0,
        g5_local=cog_coordinates(geometry.home_points, masses.platform_cog),
        m5=masses.platform_mass,
        gravity=GRAVITY.copy(),
        patient=patient,
        dt=float(dt),
    )


def carriage_loads(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    angles: ArrayLike,
    masses: AnkleMassModel,
    passive_torque: bool = True,
) -> tuple[NDArray, float]:
    """The carriage loads xi (2,) (N) and det A (m^3) at platform ``angles``: the readable form of the plant's balance.

    Builds ``A = [B1 x u1 | B2 x u2 | n]`` and solves ``A (f1, f2, tau_c) = -(M_P x_hat + G5 x W5)`` with
    :func:`numpy.linalg.solve`; ``xi_i = f_i u_iz``. The compiled plant solves the same balance by
    Cramer's rule (:func:`rehabkit.mechanisms.ankle._loop_kernels.platform_load`); a test holds the two
    together. It is the massless-rod form of the platform's moment equation (4.79), with the RR
    couple (D16).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (3,)
        One pose (rad).
    masses : AnkleMassModel
        The platform's mass and centre of gravity (the rods are taken as massless).
    passive_torque : bool
        Apply M_P.

    Returns
    -------
    xi : ndarray, shape (2,)
        The carriage loads (N).
    det_a : float
        ``det A`` of (4.44) (m^3).

    Raises
    ------
    InvalidParameterError, UnreachablePoseError
        As :func:`~rehabkit.mechanisms.ankle.kinematics.solve_inverse_kinematics`.
    numpy.linalg.LinAlgError
        The balance is singular at the pose.

    Examples
    --------
    The statics's 121.14 N at full extension (massless links):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.statics import MASSLESS
    >>> xi, det_a = carriage_loads(load_ankle("prototype"), 1, np.radians([-30.0, 0.0, 0.0]), MASSLESS)
    >>> xi.round(2).tolist(), round(det_a * 1e9, 1)  # det A in mm^3
    ([121.14, 121.14], 1142617.7)
    """
    m = check_mode(geometry, mode)
    psi = np.asarray(angles, dtype=float)
    pts = platform_points(geometry, psi)
    q = solve_inverse_kinematics(geometry, m, psi, allow_beyond_range=True)
    rods = geometry.guide_points(q)
    u = (pts - rods) / geometry.rod_lengths[:, None]  # unit rod directions A_i -> B_i
    s = pts[1] - pts[0] if m is OperatingMode.MODE_1 else pts[1] + pts[0]
    s = s / np.linalg.norm(s)
    n = np.cross([0.0, 1.0, 0.0], s)
    n /= np.linalg.norm(n)
    a = np.column_stack([np.cross(pts[0], u[0]), np.cross(pts[1], u[1]), n])
    cog = rotation_from_angles(psi, ROTATION_ORDER) @ masses.platform_cog
    weight = np.cross(cog, masses.platform_mass * GRAVITY)
    passive = passive_ankle_torque(psi[0]) if passive_torque else 0.0
    f1, f2, _ = np.linalg.solve(a, -(np.array([passive, 0.0, 0.0]) + weight))
    moment_rows = [np.cross(pts[0], u[0]), np.cross(pts[1], u[1]), np.cross(s, [0.0, geometry.c, 0.0])]
    det_a = np.linalg.det(np.stack(moment_rows))
    return np.array([f1 * u[0, 2], f2 * u[1, 2]]), float(det_a)


def locked_transmission_scale(geometry: AnkleGeometry) -> float:
    """|dq/dpsi_z| (m/rad) at the home pose of mode 2 with psi_y locked: the unit of its transmission ratio.

    Parameters
    ----------
    geometry : AnkleGeometry
        A symmetric platform.

    Returns
    -------
    float

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> round(locked_transmission_scale(load_ankle("prototype")) * 1e3, 5)  # mm/rad
    49.14244
    """
    qs = np.zeros(6)
    _kin_kernels.locked_slider_motion(geometry.kinematic_params(OperatingMode.MODE_2), 0.0, np.zeros((6, 3)), qs)
    return float(math.hypot(qs[2], qs[3]))


def make_plant(start: PlantStart) -> Component:
    """The analytic plant of mode 1 at ``start``: its parameters and work.

    The loads and the pose are computed by :func:`analytic_start`, which every plant starts from.

    Parameters
    ----------
    start : PlantStart

    Returns
    -------
    Component
        :class:`PlantParams` and :class:`PlantWork`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.actuators.dc_motor import ScrewActuator
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g = load_ankle("prototype")
    >>> start = PlantStart(geometry=g, mode=OperatingMode.MODE_1, masses=PROTOTYPE_MASSES, actuator=ScrewActuator(),
    ...                    dt=1e-3, first_pose=np.zeros(3), stall_time=np.full(2, np.inf), passive_torque=True,
    ...                    det_scale=g.e13 * g.e23 * g.c, first_sliders=solve_inverse_kinematics(g, 1, [0.0, 0.0, 0.0]))
    >>> plant = make_plant(start)
    >>> type(plant.params).__name__, plant.params.drive.gain_xi.round(4).tolist()  # p/J_eq (m/s^2 per N)
    ('PlantParams', [0.0032, 0.0032])
    """
    act, dt = start.actuator, start.dt
    params = PlantParams(
        kin=start.geometry.kinematic_params(start.mode),
        load=platform_load_params(start.geometry, start.masses, start.passive_torque, start_patient(start), dt),
        drive=make_drive(act, start.bridge, dt),
        stall_time=np.asarray(start.stall_time, dtype=float),
        det_scale=float(start.det_scale),
    )
    work = PlantWork(pose_history(start.first_pose), np.zeros((2, 3)), np.zeros(3), np.zeros(2), platform_motion(start),
                     np.zeros(4))  # fmt: skip
    return Component(params, work)


def make_locked_plant(start: PlantStart) -> Component:
    """The one-DOF plant of mode 2 with psi_y locked, at rest at ``start.first_pose`` (deviation D21).

    Parameters
    ----------
    start : PlantStart
        Of mode 2; ``det_scale`` is :func:`locked_transmission_scale`.

    Returns
    -------
    Component
        :class:`LockedPlantParams` and :class:`LockedPlantWork`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.actuators.dc_motor import ScrewActuator
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g = load_ankle("prototype")
    >>> q0 = solve_inverse_kinematics(g, 2, [0.0, 0.0, 0.0])
    >>> start = PlantStart(geometry=g, mode=OperatingMode.MODE_2, masses=PROTOTYPE_MASSES, actuator=ScrewActuator(),
    ...                    dt=1e-3, first_pose=np.zeros(3), stall_time=np.full(2, np.inf), passive_torque=True,
    ...                    det_scale=locked_transmission_scale(g), first_sliders=q0)
    >>> plant = make_locked_plant(start)
    >>> type(plant.params).__name__, plant.work.motion.tolist()
    ('LockedPlantParams', [0.0, 0.0])
    """
    act = start.actuator
    params = LockedPlantParams(
        kin=start.geometry.kinematic_params(OperatingMode.MODE_2),
        cog=start.masses.platform_cog,
        m5=start.masses.platform_mass,
        gravity=GRAVITY.copy(),
        drive=make_drive(act, start.bridge, start.dt),
        stall_time=np.asarray(start.stall_time, dtype=float),
        trans_scale=float(start.det_scale),
        patient=start_patient(start),
    )
    work = LockedPlantWork(np.array([start.first_pose[2], 0.0]), np.zeros((6, 3)), np.zeros(6), np.zeros(2),
                           platform_motion(start), np.zeros(4))  # fmt: skip
    return Component(params, work)


def analytic_start(start: PlantStart) -> tuple[Component, NDArray, NDArray]:
    """The analytic plant for ``start`` with its state and auxiliary signals at the first pose, at rest.

    The sliders start at the reference's first row; the plant's outputs (pose, loads, det A) are
    computed here. Every plant starts from these signals (the MuJoCo plant too).

    Parameters
    ----------
    start : PlantStart

    Returns
    -------
    component : Component
        The plant of the mode (:func:`make_plant` or :func:`make_locked_plant`).
    x : ndarray, shape (6,)
        ``(q1, q2, q1', q2', i1, i2)``: at rest, no current (the friction holds the first pose, or the
        first command takes over).
    aux : ndarray, shape (12,)
        :class:`~rehabkit.mechanisms.ankle.signals.Aux`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.actuators.dc_motor import ScrewActuator
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g = load_ankle("prototype")
    >>> start = PlantStart(geometry=g, mode=OperatingMode.MODE_1, masses=PROTOTYPE_MASSES, actuator=ScrewActuator(),
    ...                    dt=1e-3, first_pose=np.zeros(3), stall_time=np.full(2, np.inf), passive_torque=True,
    ...                    det_scale=g.e13 * g.e23 * g.c, first_sliders=solve_inverse_kinematics(g, 1, [0.0, 0.0, 0.0]))
    >>> component, x, aux = analytic_start(start)
    >>> (x[:4] * 1e3).round(4).tolist(), aux[3:5].round(4).tolist()  # sliders (mm), carriage loads (N)
    ([-8.2367, -8.2367, 0.0, 0.0], [28.0526, 28.0526])
    """
    x = np.zeros(6)
    x[:2] = start.first_sliders
    aux = np.zeros(AUX_SIZE)
    if start.mode is OperatingMode.MODE_2:
        component = make_locked_plant(start)
        _kernels.locked_plant_start(x, component.params, component.work, aux)
    else:
        component = make_plant(start)
        _kernels.plant_output(x, component.params, component.work, aux)
    return component, x, aux


class ModelPlant:
    """rehabkit's analytic plant (this module): the factory a closed loop is handed by default.

    It satisfies :class:`~rehabkit.mechanisms.ankle.closed_loop.AnklePlant`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.actuators.dc_motor import ScrewActuator
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g = load_ankle("prototype")
    >>> start = PlantStart(geometry=g, mode=OperatingMode.MODE_1, masses=PROTOTYPE_MASSES, actuator=ScrewActuator(),
    ...                    dt=1e-3, first_pose=np.zeros(3), stall_time=np.full(2, np.inf), passive_torque=True,
    ...                    det_scale=g.e13 * g.e23 * g.c, first_sliders=solve_inverse_kinematics(g, 1, [0.0, 0.0, 0.0]))
    >>> ModelPlant().build(start).name
    'model'
    """

    name = "model"

    def build(self, start: PlantStart) -> PlantBuild:
        """The analytic plant and the loop kernel of its mode, starting at ``start``.

        Parameters
        ----------
        start : PlantStart

        Returns
        -------
        PlantBuild
        """
        component, x0, aux0 = analytic_start(start)
        kernel = _kernels.advance_mode_2_locked if start.mode is OperatingMode.MODE_2 else _kernels.advance_mode_1
        return PlantBuild(self.name, kernel, component, x0, aux0)


class DevicePlant(ModelPlant):
    """The robot itself as a closed loop's plant, for the host of a live session (:mod:`rehabkit.devices.host`).

    Its state is what the device measured: the host writes each tick's readings into the loop's ``x`` and the
    IMU's registers into the platform array before the tick, and the plant step computes only the outputs of
    that state (the pose by forward kinematics, the model's carriage loads). ``start.first_sliders`` are the
    first readings. The sensor, controller, supervisor and stopper are the offline loop's.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.actuators.dc_motor import ScrewActuator
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
    >>> g = load_ankle("prototype")
    >>> start = PlantStart(geometry=g, mode=OperatingMode.MODE_1, masses=PROTOTYPE_MASSES, actuator=ScrewActuator(),
    ...                    dt=1e-3, first_pose=np.zeros(3), stall_time=np.full(2, np.inf), passive_torque=True,
    ...                    det_scale=g.e13 * g.e23 * g.c, first_sliders=solve_inverse_kinematics(g, 1, [0.0, 0.0, 0.0]))
    >>> build = DevicePlant(first_readings=[-8.24e-3, -8.23e-3]).build(start)
    >>> build.name, build.kernel.__name__, build.component.params.measured, (build.x0[:2] * 1e3).round(3).tolist()
    ('device', 'advance_mode_1', 1.0, [-8.24, -8.23])
    """

    name = "device"

    def __init__(self, first_readings: ArrayLike | None = None) -> None:
        self.first_readings = None if first_readings is None else np.asarray(first_readings, dtype=float).copy()

    def build(self, start: PlantStart) -> PlantBuild:
        """The measured plant and the device loop kernel of its mode, its state the first readings.

        Parameters
        ----------
        start : PlantStart
            Its ``first_sliders`` are replaced by the device's first readings when they were given.

        Returns
        -------
        PlantBuild
        """
        if self.first_readings is not None:
            start = start._replace(first_sliders=self.first_readings)
        # the model's own build and loop kernel, its plant step told that the state is measured (it then only
        # computes the outputs): a live session compiles nothing the offline loop has not compiled already
        build = super().build(start)
        build.component = Component(build.component.params._replace(measured=1.0), build.component.work)
        build.name = self.name
        return build


assert len(Aux) == AUX_SIZE
