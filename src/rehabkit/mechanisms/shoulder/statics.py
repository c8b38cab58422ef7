"""Static analysis by virtual work, shoulder thesis §4.1-4.3 (validation: ``docs/shoulder.md``).

The only load is the payload W at the end of the arm, ``R_m = [R_{psi,k}][R_{alpha,j}] r_m`` (4.3.3). In
equilibrium the virtual work of the load and of the three actuator torques vanishes (4.3.1):

    W^T delta R_m + tau_A delta theta_A + tau_C delta theta_C + tau_E delta theta_E = 0.

With ``delta R_m = ([F] delta psi + [G] delta alpha) r_m``, ``[F] = [E4] R_z R_y``, ``[G] = R_z [E5] R_y``
(4.3.15)-(4.3.17), the influence coefficients (2.3.73) and the gear relations (4.3.33)-(4.3.35) this gives, for
each position separately (the sum over j in (4.3.48)-(4.3.53) is not meaningful: every position is its own
equilibrium, ``docs/deviations.md`` S6),

    tau_A = -(k7 Q_F + k8 Q_G),   tau_C = -(k9 Q_F + k10 Q_G),   tau_E = -(k11 Q_F + k12 Q_G),

``Q_F = W^T [F] r_m``, ``Q_G = W^T [G] r_m``, with k7..k12 of (4.3.42)-(4.3.47). ``tau_X`` is the torque actuator
gear X must apply to hold the load (before the spur reduction from its motor).

The direct route (``docs/shoulder.md``, "Static analysis by virtual work") differentiates the arm point: with
``q = (phi, eta, mu)`` and the gear map ``theta = M q`` (:func:`~rehabkit.mechanisms.shoulder.gears.actuator_matrix`),
the joint holding torques are ``tau_q = -W^T L de/dq`` (``de/dphi = a0 x e``, ``de/deta = b_j x e``,
``de/dmu = d_j x e``) and ``tau_gear = M^-T tau_q``. Since the first column of M is ``(-1, -1, -1)``,

    tau_A + tau_C + tau_E = -tau_phi = W^T L (a0 x e),

whatever the geometry and the bevel ratios: turning all three gears together turns the whole chain about a0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder.gears import GearRatios, actuator_matrix
from rehabkit.mechanisms.shoulder.geometry import ARM_LENGTH, GRAVITY, LOAD_MASS, SCALE, ShoulderGeometry
from rehabkit.mechanisms.shoulder.kinematics import arm_rotation, chain_positions

__all__ = [
    "LoadCase",
    "virtual_work_coefficients",
    "generalized_loads",
    "holding_torques_from_coefficients",
    "joint_holding_torques",
    "holding_torques",
    "torque_sum_bound",
]

_K = np.array([0.0, 0.0, 1.0])
_J = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True, eq=False)
class LoadCase:
    """A payload of ``mass`` (kg) at distance ``lever`` from the centre along the arm, weight along ``direction``.

    The default is the thesis's load (§4.5) in SI: 15 kg at 0.8 m, gravity 9.81 m/s^2 down (-z, with +z
    cranial). :meth:`thesis` is the load as the thesis's tables use it (§4.4-4.5; ``docs/deviations.md`` S5).

    Parameters
    ----------
    mass : float
        The payload (kg).
    lever : float
        Its distance from the centre along the arm (m).
    gravity : float
        (m/s^2).
    direction : array_like, shape (3,)
        Unit vector of the weight.

    Raises
    ------
    InvalidParameterError
        A negative or non-finite number, or a direction that is not a unit 3-vector.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.statics import LoadCase
    >>> load = LoadCase()
    >>> load.weight.tolist(), round(load.moment_scale, 4)
    ([0.0, 0.0, -147.15], 117.72)
    """

    mass: float = LOAD_MASS
    lever: float = ARM_LENGTH
    gravity: float = GRAVITY
    direction: NDArray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))

    def __post_init__(self) -> None:
        for key in ("mass", "lever", "gravity"):
            v = float(getattr(self, key))
            if not math.isfinite(v) or v < 0.0:
                raise InvalidParameterError(f"load {key} must be finite and >= 0, got {v}")
            object.__setattr__(self, key, v)
        d = np.asarray(self.direction, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or abs(np.linalg.norm(d) - 1.0) > 1e-9:
            raise InvalidParameterError(f"load direction must be a unit 3-vector, got {d.tolist()}")
        object.__setattr__(self, "direction", d)

    @classmethod
    def thesis(cls) -> LoadCase:
        """The load of the thesis's static synthesis: ``W = (0, 0, +m g)`` and ``r_m = s l e1`` (4.5.1).

        The lever is ``s l = 0.8/0.055 = 14.545`` unit-sphere radii, so torques come out in N times sphere
        radii, ``s = 18.18`` times N m; the weight points up although the text says the load acts in -z.

        Returns
        -------
        LoadCase

        Examples
        --------
        >>> from rehabkit.mechanisms.shoulder.statics import LoadCase
        >>> round(LoadCase.thesis().lever, 6), LoadCase.thesis().weight.tolist()
        (14.545455, [0.0, 0.0, 147.15])
        """
        return cls(lever=SCALE * ARM_LENGTH, direction=np.array([0.0, 0.0, 1.0]))

    @property
    def weight(self) -> NDArray:
        """The load vector ``W_m`` (N)."""
        return self.mass * self.gravity * self.direction

    @property
    def moment_scale(self) -> float:
        """``m g l``: the load's moment with the arm normal to the weight (N m; 117.72 for the default)."""
        return self.mass * self.gravity * self.lever


def virtual_work_coefficients(k: ArrayLike, ratios: GearRatios) -> NDArray:
    """``(k7, ..., k12)`` from ``(k1, ..., k6)`` and the gear ratios, eqs. (4.3.42)-(4.3.47) (vectorised).

    Parameters
    ----------
    k : array_like, shape (..., 6)
        ``(k1, ..., k6)`` of (2.3.73).
    ratios : GearRatios

    Returns
    -------
    ndarray, shape (..., 6)

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.gears import GearRatios
    >>> from rehabkit.mechanisms.shoulder.statics import virtual_work_coefficients
    >>> from rehabkit.mechanisms.shoulder.velocity import influence_coefficients
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import solve_inverse_kinematics
    >>> g = load_shoulder("thesis-static-4")  # all ratios 1:1
    >>> q = solve_inverse_kinematics(g, 0.3, -0.5)
    >>> k = influence_coefficients(g, *q, psi=0.3).k
    >>> np.round(virtual_work_coefficients(k, GearRatios()), 4).tolist()
    [-1.6936, 0.2542, -0.7828, -0.9542, 0.3787, 0.9855]
    """
    return _coefficients_7_12(k, ratios.r21, ratios.r31, ratios.r32)


def _coefficients_7_12(k: ArrayLike, r21: float, r31: float, r32: float) -> NDArray:
    """(4.3.42)-(4.3.47) with ``r21 = R_n1 R_n2``, ``R_31`` and ``R_32`` as plain numbers (any sign)."""
    k = np.asarray(k, dtype=float)
    k1, k2, k3, k4, k5, k6 = (k[..., i] for i in range(6))
    n = r21
    k7 = -k1 + k2 * n + k3 * r31 - k3 * r31 * n / r32
    k8 = -k4 + k5 * n + k6 * r31 - k6 * r31 * n / r32
    k9 = -k2 * n + k3 * r31 * n / r32
    k10 = -k5 * n + k6 * r31 * n / r32
    k11 = -k3 * r31
    k12 = -k6 * r31
    return np.stack(np.broadcast_arrays(k7, k8, k9, k10, k11, k12), axis=-1)


def generalized_loads(weight: ArrayLike, psi: ArrayLike, alpha: ArrayLike, r_m: ArrayLike) -> NDArray:
    """``(Q_F, Q_G) = (W^T [F] r_m, W^T [G] r_m)``, eqs. (4.3.15)-(4.3.17), vectorised over psi and alpha.

    ``[F] = [E4][R_{psi,k}][R_{alpha,j}]`` and ``[G] = [R_{psi,k}][E5][R_{alpha,j}]``: the load's generalised
    forces conjugate to ``psi`` and ``alpha``. For a vertical W, ``Q_F = 0`` (a rotation about k does no work
    against it).

    Parameters
    ----------
    weight : array_like, shape (3,)
        The load ``W`` (N).
    psi, alpha : array_like
        Arm direction angles (rad), broadcast.
    r_m : array_like, shape (3,)
        The load's position at home (m): ``lever * e1``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(Q_F, Q_G)`` (N m).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import E1
    >>> from rehabkit.mechanisms.shoulder.statics import LoadCase, generalized_loads
    >>> load = LoadCase()
    >>> np.round(generalized_loads(load.weight, 0.3, -0.5, load.lever * E1), 4).tolist()
    [0.0, 52.7982]
    """
    w = np.asarray(weight, dtype=float)
    psi, alpha = np.broadcast_arrays(np.asarray(psi, dtype=float), np.asarray(alpha, dtype=float))
    rm = np.asarray(r_m, dtype=float)
    big_r = np.einsum("...ij,j->...i", arm_rotation(psi, alpha), rm)  # R_m (4.3.3)
    q_f = np.sum(w * np.cross(_K, big_r), axis=-1)
    # [G] r_m = R_z [j]x R_y r_m = (R_z j) x (R_z R_y r_m)
    zj = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=-1)
    q_g = np.sum(w * np.cross(zj, big_r), axis=-1)
    return np.stack([q_f, q_g], axis=-1)


def holding_torques_from_coefficients(
    k: ArrayLike, ratios: GearRatios, weight: ArrayLike, psi: ArrayLike, alpha: ArrayLike, r_m: ArrayLike
) -> NDArray:
    """``(tau_A, tau_C, tau_E)`` by the thesis's route: k7..k12 times the generalised loads, eqs. (4.3.41)-(4.3.53).

    Per position: ``tau_A = -(k7 Q_F + k8 Q_G)``, ``tau_C = -(k9 Q_F + k10 Q_G)``, ``tau_E = -(k11 Q_F + k12 Q_G)``
    (the thesis's ``T^T k`` terms with ``T = (0, 0, tau)``, (4.3.9)-(4.3.14)).

    Parameters
    ----------
    k : array_like, shape (..., 6)
        ``(k1, ..., k6)``.
    ratios : GearRatios
    weight : array_like, shape (3,)
        The load (N).
    psi, alpha : array_like
        Arm direction angles (rad).
    r_m : array_like, shape (3,)
        The load's position at home (m).

    Returns
    -------
    ndarray, shape (..., 3)
        ``(tau_A, tau_C, tau_E)`` (N m).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.gears import GearRatios
    >>> from rehabkit.mechanisms.shoulder.statics import LoadCase, holding_torques_from_coefficients
    >>> from rehabkit.mechanisms.shoulder.velocity import influence_coefficients
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import solve_inverse_kinematics
    >>> g = load_shoulder("thesis-static-4")  # all ratios 1:1
    >>> q = solve_inverse_kinematics(g, 0.3, -0.5)
    >>> k, load = influence_coefficients(g, *q, psi=0.3).k, LoadCase()
    >>> tau = holding_torques_from_coefficients(k, GearRatios(), load.weight, 0.3, -0.5, load.lever * g.e1)
    >>> np.round(tau, 4).tolist()  # the same as holding_torques, by the direct route
    [-13.4222, 50.3821, -52.0312]
    """
    return _torques_from_coefficients(virtual_work_coefficients(k, ratios), weight, psi, alpha, r_m)


def _torques_from_coefficients(
    kk: NDArray, weight: ArrayLike, psi: ArrayLike, alpha: ArrayLike, r_m: ArrayLike
) -> NDArray:
    q = generalized_loads(weight, psi, alpha, r_m)
    qf, qg = q[..., 0], q[..., 1]
    return -np.stack(
        [kk[..., 0] * qf + kk[..., 1] * qg, kk[..., 2] * qf + kk[..., 3] * qg, kk[..., 4] * qf + kk[..., 5] * qg],
        axis=-1,
    )


def joint_holding_torques(geometry: ShoulderGeometry, angles: ArrayLike, load: LoadCase | None = None) -> NDArray:
    """Torques ``(tau_phi, tau_eta, tau_mu)`` (N m) the three joints must apply to hold the load.

    ``tau_q = -W^T L de/dq`` with ``de/dphi = a0 x e``, ``de/deta = b_j x e``, ``de/dmu = d_j x e``: the
    derivative of the load's potential ``-W . (L e(q))``.

    Parameters
    ----------
    geometry : ShoulderGeometry
    angles : array_like, shape (3,)
        ``(phi, eta, mu)`` (rad).
    load : LoadCase, optional
        Default :class:`LoadCase` (15 kg at 0.8 m, weight down).

    Returns
    -------
    ndarray, shape (3,)
        ``(tau_phi, tau_eta, tau_mu)`` (N m).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.statics import joint_holding_torques
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import solve_inverse_kinematics
    >>> g = load_shoulder("thesis-static-4")  # all ratios 1:1
    >>> q = solve_inverse_kinematics(g, 0.3, -0.5)
    >>> np.round(joint_holding_torques(g, q), 4).tolist()
    [15.0713, 1.6491, 52.0312]
    """
    load = LoadCase() if load is None else load
    phi, eta, mu = np.asarray(angles, dtype=float)
    pos = chain_positions(geometry, phi, eta, mu)
    w, lever, e = load.weight, load.lever, pos.e
    return -lever * np.array([w @ np.cross(geometry.a0, e), w @ np.cross(pos.b, e), w @ np.cross(pos.d, e)])


def holding_torques(
    geometry: ShoulderGeometry, angles: ArrayLike, ratios: GearRatios | None = None, load: LoadCase | None = None
) -> NDArray:
    """Holding torques ``(tau_A, tau_C, tau_E)`` (N m) at the actuated gears, by the direct route.

    ``tau_gear = M^-T tau_q`` with ``M`` the gear map (2.4.67)-(2.4.84) and ``tau_q`` the joint torques of
    :func:`joint_holding_torques`. Agrees with :func:`holding_torques_from_coefficients` wherever
    ``(psi, alpha)`` is defined; the motors see these divided by their spur reductions.

    Parameters
    ----------
    geometry : ShoulderGeometry
    angles : array_like, shape (3,)
        ``(phi, eta, mu)`` (rad).
    ratios : GearRatios, optional
        Default the geometry's ratios, else all 1:1.
    load : LoadCase, optional
        Default :class:`LoadCase` (15 kg at 0.8 m, weight down).

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.statics import holding_torques
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import solve_inverse_kinematics
    >>> g = load_shoulder("thesis-static-4")  # all ratios 1:1
    >>> q = solve_inverse_kinematics(g, 0.3, -0.5)
    >>> np.round(holding_torques(g, q), 4).tolist()
    [-13.4222, 50.3821, -52.0312]
    """
    ratios = ratios if ratios is not None else (geometry.ratios or GearRatios())
    tau_q = joint_holding_torques(geometry, angles, load)
    return np.linalg.solve(actuator_matrix(ratios).T, tau_q)


def torque_sum_bound(geometry_a0: ArrayLike, e: ArrayLike, load: LoadCase | None = None) -> NDArray:
    """The design-independent sum ``tau_A + tau_C + tau_E = W^T L (a0 x e)`` and the bound it implies.

    Returns ``(sum, bound)`` with ``bound = |sum| / 3``: at arm direction ``e`` at least one actuated gear must
    hold ``|sum|/3``, whatever ``b1``, ``d1`` and the bevel ratios. For the thesis's abduction point e_12 and the
    15 kg, 0.8 m load this is 37.88 N m.

    Parameters
    ----------
    geometry_a0 : array_like, shape (3,)
        The ground axis.
    e : array_like, shape (..., 3)
        Arm direction(s).
    load : LoadCase, optional
        Default :class:`LoadCase`.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(sum, bound)`` (N m).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import A0, PRECISION_POINTS
    >>> from rehabkit.mechanisms.shoulder.statics import torque_sum_bound
    >>> np.round(torque_sum_bound(A0, PRECISION_POINTS[1]), 4).tolist()
    [113.6395, 37.8798]
    """
    load = LoadCase() if load is None else load
    e = np.asarray(e, dtype=float)
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    a0 = np.asarray(geometry_a0, dtype=float)
    s = load.lever * np.sum(load.weight * np.cross(a0 / np.linalg.norm(a0), e), axis=-1)
    return np.stack([s, np.abs(s) / 3.0], axis=-1)
