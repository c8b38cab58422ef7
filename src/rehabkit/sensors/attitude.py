"""Orientation from an IMU: the explicit complementary filter of Mahony, Hamel and Pflimlin.

R. Mahony, T. Hamel, J.-M. Pflimlin, "Nonlinear complementary filters on the special orthogonal group",
IEEE Trans. Automatic Control 53(5), 2008, eq. (32) without the bias integrator: the gyroscope's rate is
integrated on a unit quaternion, and the accelerometer's measured gravity pulls the estimated "up" toward
it with the gain ``kp`` (a low-pass of the tilt from the accelerometer and a high-pass of the gyroscope's,
crossing over at ``kp`` rad/s). Gravity shows the tilt only: the rotation about the vertical is the
gyroscope's integral, corrected by an external reference when one is given (on the ankle robot, the
encoders' forward kinematics, at the slow gain ``k_reference``). The gyroscope's bias is calibrated at
rest before the run instead of estimated on line (``rehabkit.mechanisms.ankle.closed_loop``).

The compiled step is :func:`rehabkit.sensors._imu_kernels.attitude_update`; :meth:`ComplementaryFilter.run`
runs it over a recorded series.

Examples
--------
>>> import numpy as np
>>> f = ComplementaryFilter(kp=5.0)
>>> tilt = np.radians(10.0)  # at rest, tilted 10 deg about X: the accelerometer reads gravity in the body
>>> force = np.tile([0.0, 9.81 * np.cos(tilt), 9.81 * np.sin(tilt)], (2000, 1))
>>> q = f.run(np.zeros((2000, 3)), force, 1e-3)
>>> round(float(np.degrees(2 * np.arctan2(q[-1, 1], q[-1, 0]))), 3)  # the estimate has turned to -10 deg
-10.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.core.lazy import lazy_import
from rehabkit.errors import InvalidParameterError

_kernels = lazy_import("rehabkit.sensors._imu_kernels")

__all__ = ["ComplementaryFilter", "FilterParams", "FILTER_BOUNDS"]

FILTER_BOUNDS: dict[str, Bound] = {
    "kp": Bound("attitude filter gain kp", "rad/s", 0.0, 100.0),
    "k_reference": Bound("attitude filter reference gain", "1/s", 0.0, 100.0),
    "gate": Bound("accelerometer gate", "", 0.0, 1.0, open_lower=True),
    "gravity": Bound("gravity", "m/s^2", 0.0, 100.0, open_lower=True),
}
"""Gains from 0 (no correction) to 100 1/s (a filter crossing over faster than any IMU's low-pass); the gate a
fraction of gravity in (0, 1]."""


class FilterParams(NamedTuple):
    """The filter as the kernel takes it: ``kp``, ``k_reference`` (1/s), ``gravity`` (m/s^2), ``gate``.

    Examples
    --------
    >>> ComplementaryFilter().params().kp
    1.0
    """

    kp: float
    k_reference: float
    gravity: float
    gate: float


@dataclass(frozen=True)
class ComplementaryFilter:
    """Mahony's explicit complementary filter (SI).

    Parameters
    ----------
    kp : float
        Gravity's correction gain (rad/s): the crossover between the accelerometer's tilt and the gyroscope's.
        1 rad/s by default, a time constant of 1 s: the platform's own accelerations, a few tenths of a
        m/s^2 at the IMU for a few hundred milliseconds, average out, and a calibrated gyroscope drifts
        thousandths of a degree in a second.
    k_reference : float
        The external reference's gain about the vertical (1/s); 0.1 by default (10 s).
    gravity : float
        The magnitude the accelerometer reads at rest (m/s^2).
    gate : float
        The accelerometer corrects only while its force is within this fraction of ``gravity``.

    Raises
    ------
    InvalidParameterError
        A value beyond :data:`FILTER_BOUNDS`.

    Examples
    --------
    >>> ComplementaryFilter().gate
    0.1
    """

    kp: float = 1.0
    k_reference: float = 0.1
    gravity: float = 9.81
    gate: float = 0.1

    def __post_init__(self) -> None:
        for key, bound in FILTER_BOUNDS.items():
            object.__setattr__(self, key, bound.check(getattr(self, key)))

    def params(self) -> FilterParams:
        """The kernel's form."""
        return FilterParams(float(self.kp), float(self.k_reference), float(self.gravity), float(self.gate))

    def run(self, gyro: ArrayLike, force: ArrayLike, dt: float, q0: ArrayLike | None = None,
            up: ArrayLike = (0.0, 1.0, 0.0)) -> NDArray:  # fmt: skip
        """The quaternions (w, x, y, z) over a series of bias-free rates and specific forces (n, 3), SI.

        Parameters
        ----------
        gyro, force : array_like, shape (n, 3)
            The body's rates (rad/s) and specific forces (m/s^2).
        dt : float
            The sample period (s).
        q0 : array_like, shape (4,), optional
            The first estimate (identity by default).
        up : array_like, shape (3,)
            The world's up (the ankle robot's +Y).

        Returns
        -------
        ndarray, shape (n, 4)
            The estimate after each sample.
        """
        w, f = np.asarray(gyro, dtype=float), np.asarray(force, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or f.shape != w.shape:
            raise InvalidParameterError(f"gyro and force must be (n, 3) each, got {w.shape} and {f.shape}")
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidParameterError(f"sample period must be positive, got {dt!r}")
        q = np.array([1.0, 0.0, 0.0, 0.0] if q0 is None else q0, dtype=float)
        out = np.empty((w.shape[0], 4))
        w, f, up_vector = np.ascontiguousarray(w), np.ascontiguousarray(f), np.asarray(up, dtype=float)
        _kernels.attitude_series(q, w, f, up_vector, self.params(), float(dt), out)
        return out
