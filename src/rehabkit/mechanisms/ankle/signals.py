"""The named signals of the ankle robot's closed loop: what each column of its record means.

The loop (:mod:`rehabkit.sim.loop`) moves five vectors per tick; their layouts are:

* state ``x`` = (q1, q2, q1', q2', i1, i2): the true slider positions (m) and rates (m/s), and the
  motors' armature currents (A);
* measurement ``y`` = (q1, q2) as the encoders read them (m; NaN when a reading is missing or rejected),
  then the platform IMU's gyroscope (rad/s) and accelerometer (m/s^2) on its X, Y, Z, converted from its
  registers (held between its samples; NaN when it gives none);
* command ``u`` = (u1, u2, bridge1, bridge2): the motor voltages the controller asks for (V), and each
  H-bridge's :class:`~rehabkit.actuators.hbridge.BridgeMode` (0 drive, 1 brake, 2 coast);
* auxiliary ``aux``: :class:`Aux`, written by the plant (true pose, loads, det A, the multibody
  plant's loop-closure error) and by the supervisor (the pose estimated from the encoders);
* reference row = (q1*, q2*, q1*', q2*', q1*'', q2*'', psi_x*, psi_y*, psi_z*): the slider
  references and the platform angles they come from (:class:`Ref`).
"""

from __future__ import annotations

import enum

from rehabkit.sim.record import SignalNames

__all__ = ["Aux", "Ref", "Estimate", "Platform", "AUX_SIZE", "PLATFORM_SIZE", "ANKLE_SIGNALS"]


class Aux(enum.IntEnum):
    """Columns of the ankle loop's auxiliary signals (SI); the record names them in lower case.

    ``PSI_X``, ``PSI_Y``, ``PSI_Z``: the true platform angles (rad), from the plant; ``LOAD_1``,
    ``LOAD_2``: the carriage loads xi_i (N) held over the period; ``DET_A``: det A / (e13 e23 c) of
    the true pose (mode 2 locked: |dq/dpsi_z| relative to home); ``FK_FAILED``: 1.0 when the true
    sliders cannot be assembled; ``PSI_X_ESTIMATED`` ... ``PSI_Z_ESTIMATED``: the pose the supervisor
    estimates from the encoder readings (rad); ``DET_A_ESTIMATED``: the supervisor's singularity
    measure there; ``LOOP_CLOSURE_ERROR``: a multibody plant's largest loop-closure error (m), 0 for
    the model; ``PSI_X_IMU`` ... ``PSI_Z_IMU``: the pose of the platform IMU's attitude estimate in the
    mode's angles (rad; NaN before its first sample); ``IMU_DISAGREEMENT``: the angle between that
    orientation and the one of the encoders' forward kinematics (rad), the supervisor's cross-check;
    ``REFERENCE_RATE``: kappa, the rate at which the supervisor let the programme advance this tick (1: as
    programmed, less while a soft band slows it); ``SOFT_LIMITS``: the soft bands active this tick, a
    bitmask of :class:`~rehabkit.sim.safety.SoftLimit` (bit ``1 << limit``; 0: none); ``PATIENT_X`` ...
    ``PATIENT_Z``: the torque the plant applies to the platform besides gravity, as generalised torques on
    the three angles (N m): the simulated patient's (:mod:`rehabkit.patient`), or M_P without one; the
    plant knows it, a robot does not; ``PATIENT_X_ESTIMATED`` ...: the supervisor's estimate of that torque
    from the observers' disturbances, without a force sensor (:mod:`rehabkit.mechanisms.ankle.interaction`);
    ``PSI_X_COMMANDED`` ...: the pose the controller followed, the programme's or, in an active therapy mode, the
    admittance's (:mod:`rehabkit.control.admittance`); ``ASSISTANCE_X`` ...: the assistive torque the
    assist-as-needed mode has learnt for this phase of the repetition (N m; 0 in the other modes).

    Examples
    --------
    >>> int(Aux.DET_A), ANKLE_SIGNALS.aux[Aux.DET_A]
    (5, 'det_a')
    """

    PSI_X = 0  # true platform angles (rad), from the plant
    PSI_Y = 1
    PSI_Z = 2
    LOAD_1 = 3  # carriage loads xi_i (N) held over the period
    LOAD_2 = 4
    DET_A = 5  # det A / (e13 e23 c) of the true pose; mode 2 locked: |dq/dpsi_z| relative to home
    FK_FAILED = 6  # 1.0 when the true sliders cannot be assembled
    PSI_X_ESTIMATED = 7  # the pose the supervisor estimates from the encoder readings (rad)
    PSI_Y_ESTIMATED = 8
    PSI_Z_ESTIMATED = 9
    DET_A_ESTIMATED = 10  # the supervisor's singularity measure at the estimated pose
    LOOP_CLOSURE_ERROR = 11  # a multibody plant's largest loop-closure error (m); 0 for the model
    PSI_X_IMU = 12  # the pose the platform IMU's attitude filter estimates (rad), in the mode's angles
    PSI_Y_IMU = 13
    PSI_Z_IMU = 14
    IMU_DISAGREEMENT = 15  # the angle between the IMU's orientation and the encoders' (rad)
    REFERENCE_RATE = 16  # kappa: the rate at which the programme advances this tick (1: as programmed)
    SOFT_LIMITS = 17  # the soft bands active this tick: a bitmask of SoftLimit (0: none)
    PATIENT_X = 18  # the patient's (or M_P's) true torque on psi_x, psi_y, psi_z (N m), from the plant
    PATIENT_Y = 19
    PATIENT_Z = 20
    PATIENT_X_ESTIMATED = 21  # the supervisor's sensorless estimate of that torque (N m)
    PATIENT_Y_ESTIMATED = 22
    PATIENT_Z_ESTIMATED = 23
    PSI_X_COMMANDED = 24  # the pose the controller followed (rad): an active mode's admittance, else the programme's
    PSI_Y_COMMANDED = 25
    PSI_Z_COMMANDED = 26
    ASSISTANCE_X = 27  # the assist-as-needed mode's learnt assistive torque this tick (N m), 0 in the other modes
    ASSISTANCE_Y = 28
    ASSISTANCE_Z = 29


class Ref(enum.IntEnum):
    """Columns of a reference row: the slider references, their rates and accelerations, and the platform angles.

    Examples
    --------
    >>> ANKLE_SIGNALS.reference[Ref.PSI_X]
    'psi_x_ref'
    """

    Q1 = 0
    Q2 = 1
    Q1_DOT = 2
    Q2_DOT = 3
    Q1_DDOT = 4
    Q2_DDOT = 5
    PSI_X = 6
    PSI_Y = 7
    PSI_Z = 8


class Estimate(enum.IntEnum):
    """Mode 2 with psi_y locked: the one-DOF estimate the encoder sensor shares with controller and supervisor.

    ``PREVIOUS``: psi_z two readings ago (NaN before the second reading), rad; ``LAST``: psi_z at the
    last reading, rad; ``TRANSMISSION``: |dq/dpsi_z| there, m/rad; ``SLOPE_1``, ``SLOPE_2``:
    dq1/dpsi_z and dq2/dpsi_z, m/rad.

    Examples
    --------
    >>> len(Estimate), int(Estimate.LAST)
    (5, 1)
    """

    PREVIOUS = 0  # psi_z two readings ago (NaN before the second reading), rad
    LAST = 1  # psi_z at the last reading, rad
    TRANSMISSION = 2  # |dq/dpsi_z| there, m/rad
    SLOPE_1 = 3  # dq1/dpsi_z, m/rad
    SLOPE_2 = 4  # dq2/dpsi_z, m/rad


class Platform(enum.IntEnum):
    """The platform's true motion as a plant tells the IMU model: an array the plant writes every period.

    ``PSI_X`` ... ``PSI_Z``: the true pose (rad), which the analytic plants write (the IMU model
    differentiates it); ``OMEGA_X`` ... and ``FORCE_X`` ...: the angular velocity (rad/s) and specific force
    (m/s^2) at the IMU in the platform's frame, which a multibody plant's own sensors give, with ``SENSED``
    1.0 then (0.0: differentiate the pose); 2.0: ``OMEGA_*`` and ``FORCE_*`` hold a device's raw gyroscope and
    accelerometer registers as it read them (a live session's host).

    Examples
    --------
    >>> PLATFORM_SIZE, int(Platform.SENSED)
    (10, 9)
    """

    PSI_X = 0
    PSI_Y = 1
    PSI_Z = 2
    OMEGA_X = 3
    OMEGA_Y = 4
    OMEGA_Z = 5
    FORCE_X = 6
    FORCE_Y = 7
    FORCE_Z = 8
    SENSED = 9


PLATFORM_SIZE = len(Platform)
"""The length of the platform-motion array (10)."""

AUX_SIZE = len(Aux)
"""The number of auxiliary signals (30)."""

ANKLE_SIGNALS = SignalNames(
    state=("q1", "q2", "q1_dot", "q2_dot", "i1", "i2"),
    measured=("q1_encoder", "q2_encoder", "gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"),
    command=("u1", "u2", "bridge1", "bridge2"),
    aux=tuple(a.name.lower() for a in Aux),
    reference=tuple(f"{r.name.lower()}_ref" for r in Ref),
)
"""The column names of the ankle loop's record: ``q1``, ``q1_encoder``, ``u1``, ``det_a``, ``psi_x_ref``, ..."""
