"""The platform IMU as a sensor of the ankle robot's closed loop: the MPU-6050, its attitude filter, its mount.

The built robot carries an InvenSense MPU-6050 on its platform (thesis §5.6). In the loop:

* the plant tells the sensor the platform's true motion (:class:`~rehabkit.mechanisms.ankle.signals.Platform`):
  the analytic plants their pose, which the sensor differentiates over the IMU's sample period (the angular
  velocity from two orientations, the IMU point's acceleration from three); MuJoCo its own gyro and
  accelerometer sensors at the IMU's site;
* the registers are the MPU-6050's (:mod:`rehabkit.sensors.imu`: offsets, the DLPF's low-pass, the
  datasheet's noise, 16-bit counts), read every :data:`IMU_SAMPLE_PERIOD` (the TMS570 reads the 14 bytes
  over I2C at 400 kHz in about 0.4 ms, so every fifth 1-ms period), with the DLPF at 42 Hz (DLPF_CFG 3),
  below that rate's 100-Hz Nyquist frequency;
* before the programme the platform rests at its first pose for :data:`CALIBRATION_TIME`, where the encoders
  (just homed) give its orientation: the host averages the IMU there and takes the gyroscope's mean as its
  bias and the accelerometer's mean less gravity as its offset;
* the attitude is Mahony's explicit complementary filter (:mod:`rehabkit.sensors.attitude`), started at the
  first pose; gravity corrects its tilt, and the encoders' forward kinematics, at 0.1 1/s, the one axis
  gravity does not show (mode 1's psi_y turns the platform about the vertical), so that the gyroscope's
  residual drift stays bounded over a long session while a sudden disagreement shows in full;
* the supervisor cross-checks the two orientations (``SupervisorLimits.pose_disagreement``), and with one
  encoder lost the other encoder and the IMU determine the lost carriage through the kinematics.

Everything inside is SI; the parameter and work types are here, the kernels in
:mod:`rehabkit.mechanisms.ankle._loop_kernels` and :mod:`rehabkit.sensors._imu_kernels`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from rehabkit.core.lazy import lazy_import
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, KinematicParams, OperatingMode
from rehabkit.mechanisms.ankle.statics import GRAVITY
from rehabkit.sensors.attitude import ComplementaryFilter, FilterParams
from rehabkit.sensors.imu import ImuParams, Mpu6050
from rehabkit.sim.loop import Component

_imu_kernels = lazy_import("rehabkit.sensors._imu_kernels")

__all__ = [
    "IMU_SAMPLE_PERIOD",
    "CALIBRATION_TIME",
    "STUCK_SAMPLES",
    "SLIP_SIZE",
    "PLATFORM_IMU",
    "ImuState",
    "PlatformImuParams",
    "PlatformImuWork",
    "imu_mount",
    "make_platform_imu",
    "mode_angles",
]

IMU_SAMPLE_PERIOD = 5e-3
"""The period at which the DAQ reads the IMU (s): 200 Hz."""

CALIBRATION_TIME = 1.0
"""How long the platform rests at its first pose while the host calibrates the IMU (s)."""

STUCK_SAMPLES = 3
"""Samples in a row with all six registers unchanged that show the IMU stuck. With the datasheet's noise
(about 5 counts of the gyroscope's, 50 of the accelerometer's) two equal samples have a probability near
1e-11: three are a frozen device, not a still platform."""

SLIP_SIZE = 2e-3
"""A slipped encoder coupling (fault ``coupling-slip``): the encoder reads 2 mm off its carriage from then on,
a quarter turn of the 8-mm lead screw. Below the sensor-jump limit (5 mm): the encoders alone do not see it."""

PLATFORM_IMU = Mpu6050(
    sample_rate=1.0 / IMU_SAMPLE_PERIOD,
    dlpf_cfg=3,
    gyro_offset=np.radians([2.5, -1.8, 1.2]),
    accel_offset=np.array([0.25, -0.35, 0.45]),
)
"""The platform's MPU-6050 as the loop uses it: 200 Hz, 42 Hz low-pass, and offsets well within the datasheet's
tolerances (±20 °/s, ±50/80 mg), which the calibration at rest removes."""


class ImuState(enum.IntEnum):
    """Columns of :attr:`PlatformImuWork.state`.

    ``WAIT``: periods until the next sample; ``STATUS``: 0 valid, 1 no sample (a motion that is not a
    number), 5 stuck; ``SAME``: samples in a row with unchanged registers; ``FRESH``: 1.0 in a period with a
    new estimate; ``SAMPLES``: valid samples so far; ``INVALID``: periods in a row without a valid sample
    (the supervisor's count); ``DISTRUSTED``: 1 + the encoder the cross-check found off the IMU's pose at a
    pose-disagrees stop (0: none), whose readings are no longer used: the fill replaces them.

    Examples
    --------
    >>> int(ImuState.STATUS), len(ImuState)
    (1, 7)
    """

    WAIT = 0
    STATUS = 1
    SAME = 2
    FRESH = 3
    SAMPLES = 4
    INVALID = 5
    DISTRUSTED = 6


class PlatformImuParams(NamedTuple):
    """The platform IMU in the loop: the device, the filter, the mount, the sampling, the mechanism (SI).

    Attributes
    ----------
    device : ImuParams
    attitude : FilterParams
    every : float
        Control periods per sample.
    h : float
        The sample period (s).
    point : ndarray, shape (3,)
        The IMU's position in the platform frame (m).
    gravity : ndarray, shape (3,)
        The world's gravity (m/s^2).
    up : ndarray, shape (3,)
        The world's up, a unit vector.
    stuck_time : float
        When the registers freeze (fault ``imu-stuck``; inf: never).
    stuck_samples : float
        :data:`STUCK_SAMPLES`.
    mode : int
        1, or 2 (psi_y locked).
    kin : KinematicParams
    enabled : float
        1.0 with an IMU, 0.0 without (the loop of the thesis, encoders only).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> imu = make_platform_imu(load_ankle("prototype"), OperatingMode.MODE_1, PLATFORM_IMU, ComplementaryFilter(),
    ...                         np.zeros(3), 1e-3)
    >>> imu.params.every, imu.params.h
    (5.0, 0.005)
    """

    device: ImuParams
    attitude: FilterParams
    every: float
    h: float
    point: NDArray
    gravity: NDArray
    up: NDArray
    stuck_time: float
    stuck_samples: float
    mode: int
    kin: KinematicParams
    enabled: float


class PlatformImuWork(NamedTuple):
    """The platform IMU's arrays: the device's, the filter's, and what the supervisor and the controller share.

    Attributes
    ----------
    filt : ndarray, shape (6,)
        The DLPF's state (gyro then accel, SI).
    rng : ndarray of uint64, shape (1,)
        The noise generator's state.
    counts, last : ndarray, shape (6,)
        The registers of this sample and the one before.
    q : ndarray, shape (4,)
        The attitude estimate (w, x, y, z), platform to world.
    rot : ndarray, shape (3, 3)
        Its rotation matrix.
    enc : ndarray, shape (3, 3)
        The encoders' orientation (the supervisor's scratch).
    poses : ndarray, shape (3, 3, 3)
        The true orientations at the last three samples (the analytic plants' motion).
    omega, force : ndarray, shape (3,)
        The true motion at the IMU this sample.
    rates, spec : ndarray, shape (3,)
        The calibrated rate (rad/s) and specific force (m/s^2) of this sample.
    mean_rates : ndarray, shape (3,)
        The mean of this sample's rate and the last one's, which the attitude integrates (rad/s).
    bias : ndarray, shape (6,)
        The calibration: the gyroscope's bias and the accelerometer's offset (SI).
    correction : ndarray, shape (3,)
        The encoders' correction of the estimate, world frame (rad), from the supervisor.
    d : ndarray, shape (6, 3)
        Scratch of the locked kinematics.
    qs : ndarray, shape (6,)
        Scratch of the locked kinematics.
    fill : ndarray, shape (4,)
        A lost carriage's position from the other encoder and the IMU (m; NaN: none), held between the IMU's
        samples; 1.0 in ``fill[2]`` at a sample (fresh); ``fill[3]`` the ``DISTRUSTED`` state. Shared with the
        controller and the stopper.
    raw : ndarray, shape (2,)
        The encoders' readings of this tick as they came (m; mode 2 projects them afterwards).
    state : ndarray, shape (7,)
        :class:`ImuState`.

    Examples
    --------
    >>> PlatformImuWork._fields[:3]
    ('filt', 'rng', 'counts')
    """

    filt: NDArray
    rng: NDArray
    counts: NDArray
    last: NDArray
    q: NDArray
    rot: NDArray
    enc: NDArray
    poses: NDArray
    omega: NDArray
    force: NDArray
    rates: NDArray
    spec: NDArray
    mean_rates: NDArray
    bias: NDArray
    correction: NDArray
    d: NDArray
    qs: NDArray
    fill: NDArray
    raw: NDArray
    state: NDArray


def imu_mount(geometry: AnkleGeometry) -> NDArray:
    """Where the IMU sits on the platform, in its frame (m): on the plate, halfway out along its axis.

    The thesis does not give the position (§5.6 shows the board on the platform); this is the plate's top
    (10 mm above the RR centre) halfway to the rod attachments, where the board clears the foot. The
    accelerations there are the platform's rotation at that lever, a few tenths of a m/s^2 at the
    programmes' speeds.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> (imu_mount(load_ankle("prototype")) * 1e3).round(2).tolist()
    [0.0, 10.0, 81.29]
    """
    return np.array([0.0, 0.01, 0.5 * float(geometry.home_points[0, 2])])


def mode_angles(mode: OperatingMode, pose: NDArray) -> tuple[float, float]:
    """The two angles of the mode's rotation (:func:`~rehabkit.sensors._imu_kernels.rotation_into`).

    Examples
    --------
    >>> mode_angles(OperatingMode.MODE_2, np.array([0.0, 0.1, 0.2]))
    (0.1, 0.2)
    """
    if mode is OperatingMode.MODE_2:
        return float(pose[1]), float(pose[2])
    return float(pose[0]), float(pose[1])


def make_platform_imu(
    geometry: AnkleGeometry,
    mode: OperatingMode,
    device: Mpu6050 | None,
    attitude: ComplementaryFilter,
    first_pose: NDArray,
    dt: float,
    *,
    stuck_time: float = math.inf,
    seed: int = 0,
    point: NDArray | None = None,
) -> Component:
    """The platform IMU, calibrated at rest at ``first_pose`` and its filter started there.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode
    device : Mpu6050 or None
        None: no IMU (its columns NaN, no cross-check).
    attitude : ComplementaryFilter
    first_pose : ndarray, shape (3,)
        Where the platform rests before the programme (rad).
    dt : float
        The control period (s). The DAQ reads the IMU every whole number of control periods nearest its sample
        period (at least one), and sets the device's sample-rate divider to match.
    stuck_time : float
        When its registers freeze (s).
    seed : int
        The noise generator's seed.
    point : ndarray, shape (3,), optional
        The mount (:func:`imu_mount` by default).

    Returns
    -------
    Component
        :class:`PlatformImuParams` and :class:`PlatformImuWork`.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> imu = make_platform_imu(load_ankle("prototype"), OperatingMode.MODE_1, PLATFORM_IMU, ComplementaryFilter(),
    ...                         np.zeros(3), 1e-3)
    >>> np.degrees(imu.work.bias[:3]).round(1).tolist()  # the calibration at rest found the gyroscope's offsets
    [2.5, -1.8, 1.2]
    >>> make_platform_imu(load_ankle("prototype"), OperatingMode.MODE_1, PLATFORM_IMU, ComplementaryFilter(),
    ...                   np.zeros(3), 4e-3).params.h  # a 4-ms loop reads it every 4 ms (250 Hz)
    0.004
    """
    dev = PLATFORM_IMU if device is None else device
    every = max(1, round(1.0 / (dev.sample_rate * dt)))  # the DAQ reads it every so many periods
    h = every * dt
    if abs(h * dev.sample_rate - 1.0) > 1e-9:  # its sample-rate divider set to that period
        dev = replace(dev, sample_rate=1.0 / h)
    kp = dev.kernel_params()
    params = PlatformImuParams(
        device=kp,
        attitude=attitude.params(),
        every=float(every),
        h=float(h),
        point=np.asarray(imu_mount(geometry) if point is None else point, dtype=float),
        gravity=GRAVITY.astype(float),
        up=-GRAVITY / np.linalg.norm(GRAVITY),
        stuck_time=float(stuck_time),
        stuck_samples=float(STUCK_SAMPLES),
        mode=int(mode),
        kin=geometry.kinematic_params(mode),
        enabled=0.0 if device is None else 1.0,
    )
    work = PlatformImuWork(
        filt=np.full(6, np.nan), rng=np.array([seed & 0xFFFFFFFFFFFFFFFF], dtype=np.uint64), counts=np.zeros(6),
        last=np.full(6, np.nan), q=np.zeros(4), rot=np.eye(3), enc=np.eye(3), poses=np.zeros((3, 3, 3)),
        omega=np.zeros(3), force=np.zeros(3), rates=np.zeros(3), spec=np.zeros(3), mean_rates=np.zeros(3),
        bias=np.zeros(6), correction=np.zeros(3), d=np.zeros((6, 3)), qs=np.zeros(6),
        fill=np.array([np.nan, np.nan, 0.0, 0.0]), raw=np.full(2, np.nan), state=np.zeros(len(ImuState)),
    )  # fmt: skip
    a, b = mode_angles(mode, first_pose)
    for i in range(3):
        _imu_kernels.rotation_into(int(mode), a, b, work.poses[i])
    work.rot[:] = work.poses[2]
    work.q[:] = _quaternion(work.rot)
    if device is not None:
        n = max(1, round(CALIBRATION_TIME / h))
        _imu_kernels.imu_calibrate(kp, work.filt, work.rng, work.counts, work.poses[2], params.gravity, n, work.bias)
    return Component(params, work)


def _quaternion(r: NDArray) -> NDArray:
    """The unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, the largest pivot)."""
    tr = np.trace(r)
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0] * 4
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    out = np.array(q)
    return out / np.linalg.norm(out)
