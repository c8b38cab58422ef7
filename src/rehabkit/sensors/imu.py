"""The MPU-6050 inertial measurement unit on the ankle robot's platform: what its registers read.

The ankle thesis mounts an InvenSense MPU-6050 on the moving platform (§5.6) to measure its angular velocity and,
from it, its angular position and acceleration. This module models what the device reports for a given motion of
the body it is fixed to, from the datasheet (MPU-6000/MPU-6050 Product Specification, rev. 3.4):

* gyroscope, full scale ±250 °/s: sensitivity 131 LSB/(°/s), rate noise spectral density 0.005 °/s/√Hz, initial
  zero-rate output (ZRO) tolerance ±20 °/s (an offset of the device, constant over a session);
* accelerometer, full scale ±2 g: sensitivity 16384 LSB/g, noise power spectral density 400 µg/√Hz, initial
  zero-g output tolerance ±50 mg (X, Y), ±80 mg (Z);
* the digital low-pass filter (register CONFIG, DLPF_CFG), modelled as a first-order low-pass at the configured
  bandwidth, and the 16-bit two's-complement output registers (saturating at -32768 and 32767).

The accelerometer measures the *specific force* ``a - g`` in the sensor's frame (at rest on a level table it reads
+1 g on the axis pointing up). Noise is white with the datasheet's density, band-limited by the low-pass: its
standard deviation per sample is ``density * sqrt(pi/2 * bandwidth)`` (the noise bandwidth of a first-order
filter is pi/2 times its -3 dB bandwidth).

Everything inside is SI (rad/s, m/s^2); the datasheet's units appear only in :data:`MPU6050_DATASHEET`.

Examples
--------
>>> import numpy as np
>>> imu = Mpu6050(noise=False)  # an ideal, quantised sensor; pass rng= to a noisy one
>>> reading = imu.counts_from_motion(np.array([0.0, 0.0, np.radians(10.0)]), np.array([0.0, 0.0, 9.80665]))
>>> reading.gyro.tolist(), reading.accel.tolist()
([0, 0, 1310], [0, 0, 16384])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.errors import InvalidParameterError

__all__ = [
    "Mpu6050",
    "ImuParams",
    "ImuCounts",
    "MPU6050_DATASHEET",
    "IMU_BOUNDS",
    "STANDARD_GRAVITY",
    "DLPF_BANDWIDTH_HZ",
]

#: Standard gravity (m/s^2): the datasheet's g.
STANDARD_GRAVITY = 9.80665

#: The datasheet's figures in its own units (MPU-6000/MPU-6050 Product Specification rev. 3.4, tables 6.1, 6.2).
MPU6050_DATASHEET = {
    "gyro_full_scale_dps": 250.0,
    "gyro_sensitivity_lsb_per_dps": 131.0,
    "gyro_noise_density_dps_per_rthz": 0.005,
    "gyro_zro_tolerance_dps": 20.0,
    "accel_full_scale_g": 2.0,
    "accel_sensitivity_lsb_per_g": 16384.0,
    "accel_noise_density_ug_per_rthz": 400.0,
    "accel_zero_g_tolerance_mg": (50.0, 50.0, 80.0),
}

#: The digital low-pass filter's bandwidths by DLPF_CFG (register 26), gyroscope column (Hz); 0 is the widest.
DLPF_BANDWIDTH_HZ = {0: 256.0, 1: 188.0, 2: 98.0, 3: 42.0, 4: 20.0, 5: 10.0, 6: 5.0}

_DEG = math.pi / 180.0

#: Physical bounds of the model's parameters (SI).
IMU_BOUNDS: dict[str, Bound] = {
    "sample_rate": Bound("IMU sample rate", "Hz", 4.0, 8000.0),
    "gyro_offset": Bound("gyro zero-rate offset", "rad/s", -250.0 * _DEG, 250.0 * _DEG),
    "accel_offset": Bound("accelerometer zero-g offset", "m/s^2", -2.0 * STANDARD_GRAVITY, 2.0 * STANDARD_GRAVITY),
}
"""Sample rates from 4 Hz to the gyroscope's 8 kHz; offsets within the full scales (the datasheet's tolerances are
±20 °/s and ±80 mg, an offset beyond the full scale would saturate the output)."""


class ImuParams(NamedTuple):
    """An :class:`Mpu6050` as the compiled kernels take it (:func:`rehabkit.sensors._imu_kernels.imu_sample`).

    Attributes
    ----------
    gyro_lsb, accel_lsb : float
        One count (rad/s, m/s^2).
    gyro_noise_std, accel_noise_std : float
        The noise per sample (rad/s, m/s^2).
    filter_coefficient : float
        The low-pass's weight of a new sample.
    gyro_offset, accel_offset : ndarray, shape (3,)
        The device's offsets (rad/s, m/s^2).
    noise : float
        1.0 to add the noise, 0.0 not to.

    Examples
    --------
    >>> Mpu6050(noise=False).kernel_params().noise
    0.0
    """

    gyro_lsb: float
    accel_lsb: float
    gyro_noise_std: float
    accel_noise_std: float
    filter_coefficient: float
    gyro_offset: NDArray
    accel_offset: NDArray
    noise: float


class ImuCounts(NamedTuple):
    """One sample of the output registers: ``gyro`` and ``accel``, int16 counts on the sensor's X, Y, Z.

    Examples
    --------
    >>> ImuCounts(np.array([0, 0, 131], dtype=np.int16), np.array([0, 0, 16384], dtype=np.int16)).gyro.tolist()
    [0, 0, 131]
    """

    gyro: NDArray
    accel: NDArray


@dataclass(frozen=True)
class Mpu6050:
    """An MPU-6050 at ±250 °/s and ±2 g, sampled at ``sample_rate`` with its low-pass filter at ``dlpf_cfg``.

    Parameters
    ----------
    sample_rate : float
        Output data rate (Hz); the control loop's rate when the device is read every tick.
    dlpf_cfg : int
        The DLPF_CFG setting, 0..6 (:data:`DLPF_BANDWIDTH_HZ`); default 2 (98 Hz), well above the platform's
        motion and below the Nyquist rate of a 1 kHz loop.
    gyro_offset : array_like, shape (3,)
        The device's zero-rate output (rad/s), constant over a session.
    accel_offset : array_like, shape (3,)
        The zero-g output (m/s^2).
    noise : bool
        Add the datasheet's white noise (False: an ideal, quantised sensor).

    Raises
    ------
    InvalidParameterError
        A parameter beyond :data:`IMU_BOUNDS`, or an unknown ``dlpf_cfg``.

    Examples
    --------
    >>> imu = Mpu6050()
    >>> round(imu.gyro_lsb, 6), round(imu.accel_lsb, 8)  # rad/s and m/s^2 per count
    (0.000133, 0.00059855)
    >>> round(math.degrees(imu.gyro_noise_std), 4)  # deg/s per sample at the 98-Hz bandwidth
    0.062
    """

    sample_rate: float = 1000.0
    dlpf_cfg: int = 2
    gyro_offset: NDArray = field(default_factory=lambda: np.zeros(3))
    accel_offset: NDArray = field(default_factory=lambda: np.zeros(3))
    noise: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "sample_rate", IMU_BOUNDS["sample_rate"].check(self.sample_rate))
        if isinstance(self.dlpf_cfg, bool) or self.dlpf_cfg not in DLPF_BANDWIDTH_HZ:
            raise InvalidParameterError(f"dlpf_cfg must be one of {sorted(DLPF_BANDWIDTH_HZ)}, got {self.dlpf_cfg!r}")
        for key in ("gyro_offset", "accel_offset"):
            object.__setattr__(self, key, IMU_BOUNDS[key].check_each(getattr(self, key), key, size=3))

    # -- datasheet figures in SI ------------------------------------------------------------------------------

    @property
    def gyro_lsb(self) -> float:
        """One gyroscope count (rad/s): 1/131 °/s."""
        return _DEG / MPU6050_DATASHEET["gyro_sensitivity_lsb_per_dps"]

    @property
    def accel_lsb(self) -> float:
        """One accelerometer count (m/s^2): 1/16384 g."""
        return STANDARD_GRAVITY / MPU6050_DATASHEET["accel_sensitivity_lsb_per_g"]

    @property
    def bandwidth(self) -> float:
        """The low-pass filter's -3 dB bandwidth (Hz)."""
        return DLPF_BANDWIDTH_HZ[self.dlpf_cfg]

    @property
    def gyro_noise_std(self) -> float:
        """Standard deviation of the gyroscope's noise per sample (rad/s): density x sqrt(noise bandwidth)."""
        return MPU6050_DATASHEET["gyro_noise_density_dps_per_rthz"] * _DEG * math.sqrt(0.5 * math.pi * self.bandwidth)

    @property
    def accel_noise_std(self) -> float:
        """Standard deviation of the accelerometer's noise per sample (m/s^2)."""
        density = MPU6050_DATASHEET["accel_noise_density_ug_per_rthz"] * 1e-6 * STANDARD_GRAVITY
        return density * math.sqrt(0.5 * math.pi * self.bandwidth)

    @property
    def filter_coefficient(self) -> float:
        """The first-order low-pass's weight of a new sample, ``1 - exp(-2 pi f_c / f_s)``."""
        return 1.0 - math.exp(-2.0 * math.pi * self.bandwidth / self.sample_rate)

    def kernel_params(self) -> ImuParams:
        """This device as the compiled kernels take it.

        Returns
        -------
        ImuParams

        Examples
        --------
        >>> round(Mpu6050(dlpf_cfg=3, sample_rate=200.0).kernel_params().filter_coefficient, 4)
        0.7327
        """
        return ImuParams(self.gyro_lsb, self.accel_lsb, self.gyro_noise_std, self.accel_noise_std,
                         self.filter_coefficient, np.array(self.gyro_offset, dtype=float),
                         np.array(self.accel_offset, dtype=float), 1.0 if self.noise else 0.0)  # fmt: skip

    # -- what the registers read --------------------------------------------------------------------------------

    def counts_from_motion(
        self,
        angular_velocity: ArrayLike,
        specific_force: ArrayLike,
        rng: np.random.Generator | None = None,
    ) -> ImuCounts:
        """The registers for one sample of a motion, without the low-pass (a steady motion, or one far below it).

        Parameters
        ----------
        angular_velocity : array_like, shape (3,)
            The body's angular velocity in the sensor's frame (rad/s).
        specific_force : array_like, shape (3,)
            ``a - g`` in the sensor's frame (m/s^2); +9.80665 on the up axis at rest.
        rng : numpy.random.Generator, optional
            The noise source (required when :attr:`noise` is True).

        Returns
        -------
        ImuCounts
        """
        return self._registers(angular_velocity, specific_force, rng)

    def counts_from_series(
        self,
        angular_velocity: ArrayLike,
        specific_force: ArrayLike,
        rng: np.random.Generator | None = None,
    ) -> ImuCounts:
        """The registers over a motion sampled at :attr:`sample_rate`, through the low-pass filter.

        Parameters
        ----------
        angular_velocity, specific_force : array_like, shape (n, 3)
            As in :meth:`counts_from_motion`, one row per sample; the filter starts settled on the first row.
        rng : numpy.random.Generator, optional

        Returns
        -------
        ImuCounts
            ``gyro`` and ``accel`` of shape (n, 3).

        Examples
        --------
        >>> imu = Mpu6050(noise=False)
        >>> step = np.zeros((50, 3)); step[10:, 2] = math.radians(100.0)  # a 100 deg/s step at sample 10
        >>> counts = imu.counts_from_series(step, np.tile([0.0, 0.0, 9.80665], (50, 1)))
        >>> int(counts.gyro[10, 2]), int(counts.gyro[-1, 2])  # the filter's first sample, and settled
        (6023, 13100)
        """
        w, f = np.asarray(angular_velocity, dtype=float), np.asarray(specific_force, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or f.shape != w.shape:
            raise InvalidParameterError(f"motion series must be (n, 3) each, got {w.shape} and {f.shape}")
        return self._registers(w, f, rng, low_pass=True)

    def _registers(
        self,
        angular_velocity: ArrayLike,
        specific_force: ArrayLike,
        rng: np.random.Generator | None,
        low_pass: bool = False,
    ) -> ImuCounts:
        """What the registers read of a motion: the offsets, the low-pass (a series), the noise, the int16 counts.

        The noise is drawn after the filter, gyroscope first, one value per element, so that a seed gives the same
        registers whatever reads them.
        """
        w = np.asarray(angular_velocity, dtype=float) + self.gyro_offset
        f = np.asarray(specific_force, dtype=float) + self.accel_offset
        if low_pass:
            w, f = _low_pass(w, self.filter_coefficient), _low_pass(f, self.filter_coefficient)
        if self.noise:
            if rng is None:
                raise InvalidParameterError("a noisy IMU needs a random generator (rng), so that runs reproduce")
            w = w + rng.normal(0.0, self.gyro_noise_std, w.shape)
            f = f + rng.normal(0.0, self.accel_noise_std, f.shape)
        return ImuCounts(_int16(w / self.gyro_lsb), _int16(f / self.accel_lsb))

    def rates_from_counts(self, gyro: ArrayLike) -> NDArray:
        """Angular velocity (rad/s) from gyroscope counts (the host's conversion: counts x 1/131 °/s)."""
        return np.asarray(gyro, dtype=float) * self.gyro_lsb

    def specific_force_from_counts(self, accel: ArrayLike) -> NDArray:
        """Specific force (m/s^2) from accelerometer counts (counts x 1/16384 g)."""
        return np.asarray(accel, dtype=float) * self.accel_lsb


def _low_pass(x: NDArray, a: float) -> NDArray:
    """The first-order low-pass ``y[k] = y[k-1] + a (x[k] - y[k-1])`` over the rows of ``x``, settled on the first."""
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(1, x.shape[0]):
        y[k] = y[k - 1] + a * (x[k] - y[k - 1])
    return y


def _int16(x: NDArray) -> NDArray:
    """Round to the nearest count and saturate like the 16-bit output registers."""
    return np.clip(np.rint(x), -32768, 32767).astype(np.int16)
