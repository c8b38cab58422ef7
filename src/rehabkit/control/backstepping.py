"""Backstepping position control of a second-order actuator, eq. (6.23) of the ankle thesis.

For ``x1' = x2``, ``x2' = Phi + g u`` (g = beta/J_eq) and a reference ``(r, r', r'')``:
``z1 = x1 - r``, virtual control ``gamma = -k1 z1 + r'`` (6.18), ``z2 = x2 - gamma``, and

    u = -(1/g) [k2 z2 + z1 + Phi_hat + k1 z1' - r'']                      (6.23)

which makes ``z1' = -k1 z1 + z2``, ``z2' = -z1 - k2 z2 + (Phi - Phi_hat)``. With the extended state
observer, x2 is replaced by its estimate y2 and Phi by eta1 (thesis §6.3): ``z1' = y2 - r'``,
``z2 = y2 + k1 z1 - r'``.

The functions here are the readable NumPy forms (they broadcast over arrays); the loop runs their
compiled twins in :mod:`rehabkit.control._kernels`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["backstepping_voltage", "saturate"]


def backstepping_voltage(
    x1: ArrayLike,
    x2_hat: ArrayLike,
    phi_hat: ArrayLike,
    r: ArrayLike,
    r_dot: ArrayLike,
    r_ddot: ArrayLike,
    k1: float,
    k2: float,
    input_gain: float,
) -> NDArray:
    """The command of eq. (6.23) of the ankle thesis (unsaturated), from the measured position and the ESO's estimates.

    Parameters
    ----------
    x1 : array_like
        Measured position (m).
    x2_hat, phi_hat : array_like
        Estimated rate (m/s) and lumped disturbance (m/s^2), the ESO's ``y2`` and ``eta1``.
    r, r_dot, r_ddot : array_like
        Reference position, rate and acceleration.
    k1, k2 : float
        Backstepping gains (1/s), Table 6.1: 600 and 580.
    input_gain : float
        ``g = beta / J_eq`` (m/s^2 per volt).

    Returns
    -------
    ndarray
        The voltage (V).

    Examples
    --------
    At rest 1 mm behind a still reference the command is ``(k1 k2 + 1) (r - x1) / g``:

    >>> float(backstepping_voltage(0.0, 0.0, 0.0, 0.001, 0.0, 0.0, 600.0, 580.0, 1.0))
    348.001
    """
    z1 = np.asarray(x1, dtype=float) - r
    z1_dot = np.asarray(x2_hat, dtype=float) - r_dot
    z2 = x2_hat + k1 * z1 - np.asarray(r_dot, dtype=float)
    return -(k2 * z2 + z1 + np.asarray(phi_hat, dtype=float) + k1 * z1_dot - r_ddot) / input_gain


def saturate(value: ArrayLike, limit: float) -> NDArray:
    """``value`` clamped to ``[-limit, limit]`` (the supply voltage of the actuators).

    Parameters
    ----------
    value : array_like
        Commands.
    limit : float
        The largest magnitude (>= 0).

    Returns
    -------
    ndarray

    Examples
    --------
    >>> saturate([-20.0, 3.0, 20.0], 12.0).tolist()
    [-12.0, 3.0, 12.0]
    """
    return np.clip(np.asarray(value, dtype=float), -limit, limit)
