"""Extended state (GPI) observer of the ankle thesis, eqs. (6.27)-(6.29).

For ``x1' = x2``, ``x2' = Phi + g u`` with measured x1 and known input gain
g = beta/J_eq, the fourth-order observer

    y1' = y2 + l3 e,   y2' = eta1 + g u + l2 e,   eta1' = eta2 + l1 e,   eta2' = l0 e,   e = x1 - y1

estimates x2 by y2 and the lumped disturbance Phi by eta1. Its error
polynomial is ``(s^2 + 2 zeta wn s + wn^2)^2`` (6.28), which gives (6.29):
``l0 = wn^4, l1 = 4 zeta wn^3, l2 = 4 zeta^2 wn^2 + 2 wn^2, l3 = 4 zeta wn``.
Table 6.1 uses zeta = 1 (the text of §6.3 asks for 0 < zeta < 1;
zeta = 1 is a critically damped double pair and is allowed).

The observer runs at the controller's rate. It is discretised exactly for
inputs held over a period (zero-order hold), so that its poles map to
``exp(s T)`` whatever the period.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from rehabkit.errors import InvalidParameterError

__all__ = [
    "eso_gains",
    "eso_matrices",
    "discretize_eso",
    "eso_step",
    "disturbance_observer_matrices",
    "discretize_disturbance_observer",
]


def eso_gains(zeta: float, omega_n: float) -> tuple[float, float, float, float]:
    """The observer gains ``(l0, l1, l2, l3)`` of eq. (6.29) of the ankle thesis.

    They place the four poles of the error dynamics at the roots of ``(s^2 + 2 zeta wn s + wn^2)^2`` (6.28).

    Parameters
    ----------
    zeta : float
        Damping of the double pair (> 0; Table 6.1: 1).
    omega_n : float
        Its natural frequency, rad/s (Table 6.1: 40).

    Returns
    -------
    tuple of float
        ``(wn^4, 4 zeta wn^3, 4 zeta^2 wn^2 + 2 wn^2, 4 zeta wn)``.

    Raises
    ------
    InvalidParameterError
        ``zeta`` or ``omega_n`` is not a positive finite number.

    Examples
    --------
    >>> eso_gains(1.0, 40.0)
    (2560000.0, 256000.0, 9600.0, 160.0)
    """
    if not (math.isfinite(zeta) and zeta > 0):
        raise InvalidParameterError(f"observer damping zeta must be positive, got {zeta}")
    if not (math.isfinite(omega_n) and omega_n > 0):
        raise InvalidParameterError(f"observer bandwidth omega_n must be positive, got {omega_n} rad/s")
    w = omega_n
    return w**4, 4 * zeta * w**3, 4 * zeta**2 * w**2 + 2 * w**2, 4 * zeta * w


def eso_matrices(zeta: float, omega_n: float, input_gain: float) -> tuple[np.ndarray, np.ndarray]:
    """The ESO (6.27) of the ankle thesis as ``z' = A z + B [x1, u]``, ``z = (y1, y2, eta1, eta2)``: ``(A, B)``.

    Parameters
    ----------
    zeta, omega_n : float
        The pole placement of :func:`eso_gains`.
    input_gain : float
        The known input gain ``g = beta / J_eq`` (m/s^2 per volt).

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 2)
        Columns for the measured position ``x1`` and the command ``u``.

    Raises
    ------
    InvalidParameterError
        ``zeta`` or ``omega_n`` is not a positive finite number.

    Examples
    --------
    The characteristic polynomial of A is ``(s + 40)^4`` for Table 6.1's zeta = 1, wn = 40 rad/s:

    >>> a, b = eso_matrices(1.0, 40.0, 0.126)
    >>> np.poly(a).round(3).tolist()
    [1.0, 160.0, 9600.0, 256000.0, 2560000.0]
    >>> b[:, 1].tolist()
    [0.0, 0.126, 0.0, 0.0]
    """
    l0, l1, l2, l3 = eso_gains(zeta, omega_n)
    a = np.array([[-l3, 1, 0, 0], [-l2, 0, 1, 0], [-l1, 0, 0, 1], [-l0, 0, 0, 0]], dtype=float)
    b = np.array([[l3, 0], [l2, input_gain], [l1, 0], [l0, 0]], dtype=float)
    return a, b


def discretize_eso(zeta: float, omega_n: float, input_gain: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation ``z[k+1] = Ad z[k] + Bd [x1[k], u[k]]`` of :func:`eso_matrices`.

    The inputs are held over each period, so the poles map to ``exp(s T)`` whatever the period.

    Parameters
    ----------
    zeta, omega_n : float
        The pole placement of :func:`eso_gains`.
    input_gain : float
        ``g = beta / J_eq`` (m/s^2 per volt).
    period : float
        The controller's period ``T`` (s).

    Returns
    -------
    Ad : ndarray, shape (4, 4)
    Bd : ndarray, shape (4, 2)

    Raises
    ------
    InvalidParameterError
        ``period`` is not positive, or ``zeta``, ``omega_n`` are not positive finite numbers.

    Examples
    --------
    The four poles land at ``exp(-40 rad/s x 1 ms)``:

    >>> ad, bd = discretize_eso(1.0, 40.0, 0.126, 1e-3)
    >>> bool(np.allclose(np.poly(ad), np.poly([np.exp(-0.04)] * 4)))
    True
    """
    if not (math.isfinite(period) and period > 0):
        raise InvalidParameterError(f"observer period must be positive, got {period} s")
    return _zero_order_hold(*eso_matrices(zeta, omega_n, input_gain), period)


def _zero_order_hold(a: NDArray, b: NDArray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Ad, Bd)`` of ``z' = A z + B v`` with ``v`` held over ``period``: the exponential of the augmented matrix."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    e = expm(aug * period)
    return e[:n, :n].copy(), e[:n, n:].copy()


def eso_step(z: ArrayLike, ad: NDArray, bd: NDArray, x1: float, u: float) -> NDArray:
    """One period of the discretised observer: ``z[k+1] = Ad z[k] + Bd [x1, u]`` (readable form).

    Parameters
    ----------
    z : array_like, shape (4,)
        ``(y1, y2, eta1, eta2)`` at the start of the period.
    ad, bd : ndarray
        :func:`discretize_eso`'s matrices.
    x1, u : float
        The measured position and the command, held over the period.

    Returns
    -------
    ndarray, shape (4,)
        The state at the end of the period. The loop runs the compiled, in-place twin
        :func:`rehabkit.control._kernels.eso_step`.

    Examples
    --------
    From rest, one period after the position reads 1 mm:

    >>> ad, bd = discretize_eso(1.0, 40.0, 0.126, 1e-3)
    >>> eso_step(np.zeros(4), ad, bd, 0.001, 0.0).round(6).tolist()
    [0.000152, 0.008979, 0.237403, 2.361892]
    """
    return ad @ np.asarray(z, dtype=float) + bd @ np.array([x1, u], dtype=float)


def disturbance_observer_matrices(omega: float, input_gain: float,
                                  damping: float = 0.0) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """A third-order extended state observer for estimation: ``z' = A z + B [x1, u]``, ``z = (x1, x2, d)``.

    For ``x1' = x2``, ``x2' = -a x2 + d + g u`` (the known damping ``a``) with a disturbance ``d`` modelled as
    constant,

        x1^' = x2^ + l1 e,   x2^' = -a x2^ + d^ + g u + l2 e,   d^' = w^3 e,   e = x1 - x1^,

    with ``l1 = 3w - a`` and ``l2 = 3w^2 - a l1``, places the error's poles at ``(s + w)^3``. The damping kept in
    the model matters: a drive whose back-EMF damping the observer had to learn as part of ``d`` would see it
    change with every change of speed, and the estimate's delay would turn the carriage's acceleration into a
    load (``a 3/w`` times the acceleration: on the ankle robot's drive, more than its own inertia).

    Its disturbance estimate follows the true one through ``w^3 / (s + w)^3``, without a zero: a step of the load
    is estimated without overshoot, after a delay of about ``3/w``. The control observer (6.27) of
    :func:`eso_matrices` follows a ramp without lag but its ``(4 zeta w^3 s + w^4) / (s^2 + 2 zeta w s + w^2)^2``
    overshoots a step by half at zeta = 1 and settles with the slow zero's 1/(w/4) time constant: good for the
    control law, not for measuring a patient's reflex.

    Parameters
    ----------
    omega : float
        ``w`` (rad/s), positive.
    input_gain : float
        ``g = beta / J_eq`` (m/s^2 per volt).
    damping : float
        ``a = alpha / J_eq`` (1/s), 0 by default.

    Returns
    -------
    A : ndarray, shape (3, 3)
    B : ndarray, shape (3, 2)

    Raises
    ------
    InvalidParameterError
        ``omega`` is not a positive finite number.

    Examples
    --------
    >>> a, b = disturbance_observer_matrices(80.0, 0.126)
    >>> np.poly(a).round(3).tolist()
    [1.0, 240.0, 19200.0, 512000.0]
    >>> np.poly(disturbance_observer_matrices(80.0, 0.126, damping=20.0)[0]).round(3).tolist()
    [1.0, 240.0, 19200.0, 512000.0]
    """
    if not (math.isfinite(omega) and omega > 0):
        raise InvalidParameterError(f"disturbance observer bandwidth omega must be positive, got {omega} rad/s")
    w, d = omega, damping
    l1 = 3 * w - d
    l2 = 3 * w**2 - d * l1
    a = np.array([[-l1, 1, 0], [-l2, -d, 1], [-(w**3), 0, 0]], dtype=float)
    b = np.array([[l1, 0], [l2, input_gain], [w**3, 0]], dtype=float)
    return a, b


def discretize_disturbance_observer(omega: float, input_gain: float, period: float,
                                    damping: float = 0.0) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Exact zero-order-hold discretisation of :func:`disturbance_observer_matrices` (inputs held over a period).

    Parameters
    ----------
    omega, input_gain : float
    period : float
        s, positive.
    damping : float
        The known damping (1/s).

    Returns
    -------
    Ad : ndarray, shape (3, 3)
    Bd : ndarray, shape (3, 2)

    Raises
    ------
    InvalidParameterError
        A period not positive, or ``omega`` not positive.

    Examples
    --------
    >>> ad, bd = discretize_disturbance_observer(80.0, 0.126, 1e-3)
    >>> bool(np.allclose(np.poly(ad), np.poly([np.exp(-0.08)] * 3)))
    True
    """
    if not (math.isfinite(period) and period > 0):
        raise InvalidParameterError(f"observer period must be positive, got {period} s")
    return _zero_order_hold(*disturbance_observer_matrices(omega, input_gain, damping), period)
