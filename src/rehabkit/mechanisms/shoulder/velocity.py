"""Velocity analysis and influence coefficients, shoulder thesis §2.3 (validation: ``docs/shoulder.md``).

Differentiating the two vector loops gives (2.3.22)-(2.3.23)

    phi' U1 + eta' U2 + mu' U3 = psi' U4 + alpha' U5,

with ``U1 = [E1](R1 + R2 + R3)``, ``U2 = R_phi [E2] R_phi^T (R2 + R3)``, ``U3 = R_phi R_eta [E3] R_eta^T R_phi^T R3``,
``U4 = [E4] R5``, ``U5 = R_z(psi) [E5] R_z(psi)^T R5`` (2.3.27)-(2.3.31), where ``[E1]..[E5]`` are the skew
matrices of ``a0, b1, d1, k, j`` (2.3.9). The thesis completes the system with ``A = a0`` and ``B = U1 + A``
(2.3.32)-(2.3.35), ``[J1] = [B U2 U3]``, ``[J2] = [U4 U5 A]``, and writes ``q2 = J2^-1 J1 q1`` with the adjugate
(2.3.49)-(2.3.64). The influence coefficients are (2.3.73)

    psi'   = k1 phi' + k2 eta' + k3 mu',      alpha' = k4 phi' + k5 eta' + k6 mu'.

For a consistent configuration ``U1 = a0 x e``, ``U2 = b_j x e``, ``U3 = d_j x e``, ``U4 = k x e``,
``U5 = (R_z(psi) j) x e``; all are tangent to the sphere at e, so the coefficients do not depend on ``A`` (as long
as ``A . e != 0``) nor on the sign in ``B = U1 +- A`` ((2.3.33) prints +, (4.3.66) prints -); and
``Det[J2] = -(e . R_z(psi) i)(e . A)``, zero only at the poles of the (psi, alpha) parametrisation (a test checks
it). Row 3 of ``J2^-1 J1`` is ``(1, 0, 0)``: the completed system only restates ``phi' = phi'``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.rotations import rot_z, skew
from rehabkit.errors import SingularConfigurationError
from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
from rehabkit.mechanisms.shoulder.kinematics import arm_angles_from_direction, chain_positions, rotation

__all__ = [
    "VelocityVectors",
    "InfluenceCoefficients",
    "velocity_vectors",
    "influence_coefficients",
    "influence_coefficients_from_vectors",
    "arm_angle_rates",
    "arm_angular_velocity",
]

_K = np.array([0.0, 0.0, 1.0])
_J = np.array([0.0, 1.0, 0.0])

#: |Det[J2]| below this is a singularity of the (psi, alpha) parametrisation (the arm within ~1e-6 rad of a pole).
SINGULAR_DET = 1e-12


@dataclass(frozen=True, eq=False)
class VelocityVectors:
    """The vectors U1..U5, A, B of eqs. (2.3.27)-(2.3.33) at one configuration.

    Attributes
    ----------
    u1, u2, u3 : ndarray, shape (3,)
        The rate vectors of phi, eta and mu (2.3.27)-(2.3.29).
    u4, u5 : ndarray, shape (3,)
        The rate vectors of psi and alpha (2.3.30)-(2.3.31).
    a, b : ndarray, shape (3,)
        The completing vector ``A = a0`` (2.3.32) and ``B = U1 +- A`` (2.3.33) / (4.3.66).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.velocity import velocity_vectors
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> g = load_shoulder("thesis-static-4")
    >>> q = (0.162831, 0.284953, 0.485785)  # the arm at psi = 0.3, alpha = -0.5 (docs/shoulder.md)
    >>> np.round(velocity_vectors(g, *q, psi=0.3).u4, 6).tolist()  # k x e
    [-0.132543, 0.428475, 0.0]
    """

    u1: NDArray
    u2: NDArray
    u3: NDArray
    u4: NDArray
    u5: NDArray
    a: NDArray
    b: NDArray


@dataclass(frozen=True, eq=False)
class InfluenceCoefficients:
    """``k1..k6`` of eq. (2.3.73) and the matrices they come from.

    Attributes
    ----------
    k : ndarray, shape (..., 6)
        ``(k1, k2, k3, k4, k5, k6)``: ``psi' = k1 phi' + k2 eta' + k3 mu'``, ``alpha' = k4 phi' + k5 eta' + k6 mu'``.
    det_j2 : ndarray
        ``Det[J2]``, eq. (2.3.49).
    c : ndarray, shape (..., 3, 3)
        ``[C] = adj[J2] [J1]``, eqs. (2.3.53)-(2.3.64); its third row over ``Det[J2]`` is ``(1, 0, 0)``.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.velocity import influence_coefficients
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> g = load_shoulder("thesis-static-4")
    >>> q = (0.162831, 0.284953, 0.485785)  # the arm at psi = 0.3, alpha = -0.5 (docs/shoulder.md)
    >>> ic = influence_coefficients(g, *q, psi=0.3)
    >>> np.round(ic.matrix, 4).tolist()
    [[2.0977, 0.4041, -0.3787], [-0.2855, -0.0312, -0.9855]]
    >>> bool(np.allclose(ic.c[2] / ic.det_j2, [1.0, 0.0, 0.0]))  # row 3: phi' = phi'
    True
    """

    k: NDArray
    det_j2: NDArray
    c: NDArray

    @property
    def matrix(self) -> NDArray:
        """``[[k1, k2, k3], [k4, k5, k6]]``: ``(psi', alpha') = matrix @ (phi', eta', mu')``, shape (..., 2, 3)."""
        return self.k.reshape(self.k.shape[:-1] + (2, 3))


def velocity_vectors(
    geometry: ShoulderGeometry,
    phi: float,
    eta: float,
    mu: float,
    psi: float | None = None,
    b_sign: float = 1.0,
) -> VelocityVectors:
    """U1..U5, A and B at joint angles ``(phi, eta, mu)``, literally as eqs. (2.3.27)-(2.3.33) write them.

    ``R1 = b_j - a0``, ``R2 = d_j - b_j``, ``R3 = e_j - d_j``, ``R5 = e_j`` (the loop vectors at position j);
    ``psi`` defaults to branch 1 of :func:`~rehabkit.mechanisms.shoulder.kinematics.arm_angles_from_direction`.
    ``b_sign = -1`` gives ``B = U1 - A`` of (4.3.66).

    Parameters
    ----------
    geometry : ShoulderGeometry
    phi, eta, mu : float
        Joint angles (rad).
    psi : float, optional
        The arm's angle about z (rad); default from the arm direction.
    b_sign : float
        +1 for (2.3.33), -1 for (4.3.66).

    Returns
    -------
    VelocityVectors

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.velocity import velocity_vectors
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> g = load_shoulder("thesis-static-4")
    >>> q = (0.162831, 0.284953, 0.485785)  # the arm at psi = 0.3, alpha = -0.5 (docs/shoulder.md)
    >>> v = velocity_vectors(g, *q)
    >>> bool(np.allclose(v.b, v.u1 + v.a))
    True
    """
    a0, b1, d1 = geometry.a0, geometry.b1, geometry.d1
    pos = chain_positions(geometry, phi, eta, mu)
    if psi is None:
        psi = float(arm_angles_from_direction(pos.e, geometry.e1)[0])
    r_phi, r_eta = rotation(phi, a0), rotation(eta, b1)
    e1m, e2m, e3m, e4m, e5m = skew(a0), skew(b1), skew(d1), skew(_K), skew(_J)
    big_r1, big_r2, big_r3, big_r5 = pos.b - a0, pos.d - pos.b, pos.e - pos.d, pos.e
    rz = rot_z(psi)
    u1 = e1m @ big_r1 + e1m @ big_r2 + e1m @ big_r3
    u2 = r_phi @ e2m @ r_phi.T @ big_r2 + r_phi @ e2m @ r_phi.T @ big_r3
    u3 = r_phi @ r_eta @ e3m @ r_eta.T @ r_phi.T @ big_r3
    u4 = e4m @ big_r5
    u5 = rz @ e5m @ rz.T @ big_r5
    a = a0.copy()
    return VelocityVectors(u1=u1, u2=u2, u3=u3, u4=u4, u5=u5, a=a, b=u1 + b_sign * a)


def _coefficients(b: NDArray, u2: NDArray, u3: NDArray, u4: NDArray, u5: NDArray, a: NDArray) -> InfluenceCoefficients:
    """k1..k6 from the explicit adjugate, eqs. (2.3.49)-(2.3.73), vectorised over leading dimensions."""
    det = np.sum(u4 * np.cross(u5, a), axis=-1)  # (2.3.49): U4 . (U5 x A)
    # Rows of adj[J2] (2.3.51) with the (2,1) cofactor corrected to U5z Ax - U5x Az (printed U5z Ax - U5x Ay, S8):
    rows = (np.cross(u5, a), np.cross(a, u4), np.cross(u4, u5))
    cols = (b, u2, u3)
    c = np.stack([np.stack([np.sum(r * col, axis=-1) for col in cols], axis=-1) for r in rows], axis=-2)
    if np.any(np.abs(det) < SINGULAR_DET):
        raise SingularConfigurationError(
            f"Det[J2] = {np.min(np.abs(det)):.3g} (limit |Det[J2]| >= {SINGULAR_DET:g}): the arm is at a pole of the "
            "(psi, alpha) parametrisation, where psi is undefined"
        )
    k = np.concatenate([c[..., 0, :], c[..., 1, :]], axis=-1) / det[..., None]
    return InfluenceCoefficients(k=k, det_j2=det, c=c)


def influence_coefficients(
    geometry: ShoulderGeometry,
    phi: float,
    eta: float,
    mu: float,
    psi: float | None = None,
    b_sign: float = 1.0,
) -> InfluenceCoefficients:
    """Influence coefficients k1..k6 at joint angles ``(phi, eta, mu)`` (rad), eqs. (2.3.65)-(2.3.73).

    Built from :func:`velocity_vectors` (the literal matrices of (2.3.27)-(2.3.33)) and the adjugate of ``[J2]``
    (2.3.51) with its misprinted cofactor corrected (``docs/deviations.md`` S8).

    Parameters
    ----------
    geometry : ShoulderGeometry
    phi, eta, mu : float
        Joint angles (rad).
    psi : float, optional
        The arm's angle about z (rad); default from the arm direction (branch 1).
    b_sign : float
        +1 for ``B = U1 + A`` (2.3.33), -1 for ``B = U1 - A`` (4.3.66); the coefficients do not depend on it.

    Returns
    -------
    InfluenceCoefficients

    Raises
    ------
    SingularConfigurationError
        ``Det[J2] = 0``: the arm points at a pole (``alpha = -2 deg`` or ``178 deg`` for the thesis's e1).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.velocity import influence_coefficients
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> g = load_shoulder("thesis-static-4")
    >>> q = (0.162831, 0.284953, 0.485785)  # the arm at psi = 0.3, alpha = -0.5 (docs/shoulder.md)
    >>> np.round(influence_coefficients(g, *q, psi=0.3).k, 4).tolist()
    [2.0977, 0.4041, -0.3787, -0.2855, -0.0312, -0.9855]
    """
    v = velocity_vectors(geometry, phi, eta, mu, psi, b_sign)
    return _coefficients(v.b, v.u2, v.u3, v.u4, v.u5, v.a)


def influence_coefficients_from_vectors(
    a0: ArrayLike,
    b: ArrayLike,
    d: ArrayLike,
    e: ArrayLike,
    psi: ArrayLike,
    a: ArrayLike | None = None,
    b_sign: float = 1.0,
) -> InfluenceCoefficients:
    """k1..k6 from the axis directions ``a0, b_j, d_j``, the arm point ``e`` and ``psi`` (vectorised over j).

    The same equations as :func:`influence_coefficients` with ``R_phi [E2] R_phi^T = [b_j]x`` and
    ``R_phi R_eta [E3] R_eta^T R_phi^T = [d_j]x``, which hold because ``b_j = R_phi b1`` and
    ``d_j = R_phi R_eta d1``. ``e`` need not be the arm direction the joint angles produce: the thesis's static
    synthesis evaluates the vectors at the precision point e_1j (4.3.57)-(4.3.64).

    Parameters
    ----------
    a0 : array_like, shape (3,)
        The ground axis.
    b, d, e : array_like, shape (..., 3)
        The axes ``b_j``, ``d_j`` and the arm point ``e`` at each configuration.
    psi : array_like, shape (...)
        The arm's angle about z (rad) at each configuration.
    a : array_like, optional
        The completing vector; default ``a0`` (2.3.32).
    b_sign : float
        +1 for ``B = U1 + A`` (2.3.33), -1 for ``B = U1 - A`` (4.3.66).

    Returns
    -------
    InfluenceCoefficients

    Raises
    ------
    SingularConfigurationError
        ``Det[J2] = 0`` at some configuration.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.kinematics import chain_positions
    >>> from rehabkit.mechanisms.shoulder.velocity import influence_coefficients_from_vectors
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> g = load_shoulder("thesis-static-4")
    >>> q = (0.162831, 0.284953, 0.485785)  # the arm at psi = 0.3, alpha = -0.5 (docs/shoulder.md)
    >>> pos = chain_positions(g, *q)
    >>> np.round(influence_coefficients_from_vectors(g.a0, pos.b, pos.d, pos.e, 0.3).k, 4).tolist()
    [2.0977, 0.4041, -0.3787, -0.2855, -0.0312, -0.9855]
    """
    a0 = np.asarray(a0, dtype=float)
    b, d, e = (np.asarray(x, dtype=float) for x in (b, d, e))
    psi = np.asarray(psi, dtype=float)
    a = np.broadcast_to(a0 if a is None else np.asarray(a, dtype=float), e.shape)
    a0b = np.broadcast_to(a0, e.shape)
    u1 = np.cross(a0b, (b - a0b) + (d - b) + (e - d))
    u2 = np.cross(b, (d - b) + (e - d))
    u3 = np.cross(d, e - d)
    u4 = np.cross(np.broadcast_to(_K, e.shape), e)
    zj = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=-1)  # R_z(psi) j
    u5 = np.cross(zj, e)
    return _coefficients(u1 + b_sign * a, u2, u3, u4, u5, a)


def arm_angle_rates(geometry: ShoulderGeometry, angles: ArrayLike, rates: ArrayLike) -> NDArray:
    """``(psi', alpha')`` (rad/s) for joint angles and rates ``(phi, eta, mu)``, eqs. (2.3.69) and (2.3.72).

    Parameters
    ----------
    geometry : ShoulderGeometry
    angles : array_like, shape (3,)
        ``(phi, eta, mu)`` (rad).
    rates : array_like, shape (3,)
        ``(phi', eta', mu')`` (rad/s).

    Returns
    -------
    ndarray, shape (2,)

    Raises
    ------
    SingularConfigurationError
        The arm points at a pole of the (psi, alpha) parametrisation.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.velocity import arm_angle_rates
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> g = load_shoulder("thesis-static-4")
    >>> q = (0.162831, 0.284953, 0.485785)  # the arm at psi = 0.3, alpha = -0.5 (docs/shoulder.md)
    >>> np.round(arm_angle_rates(g, q, [0.1, 0.0, 0.0]), 6).tolist()  # 0.1 rad/s about a0: 0.1 (k1, k4)
    [0.209773, -0.028545]
    """
    q = np.asarray(angles, dtype=float)
    qd = np.asarray(rates, dtype=float)
    return influence_coefficients(geometry, *q).matrix @ qd


def arm_angular_velocity(geometry: ShoulderGeometry, angles: ArrayLike, rates: ArrayLike) -> NDArray:
    """Angular velocity of link 3 (rad/s): ``omega = phi' a0 + eta' b_j + mu' d_j`` (the sum in (2.3.18)).

    The arm point moves with ``e' = omega x e``; its pointing part is what k1..k6 map to ``(psi', alpha')``.

    Parameters
    ----------
    geometry : ShoulderGeometry
    angles : array_like, shape (3,)
        ``(phi, eta, mu)`` (rad).
    rates : array_like, shape (3,)
        ``(phi', eta', mu')`` (rad/s).

    Returns
    -------
    ndarray, shape (3,)
        ``omega`` (rad/s).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.velocity import arm_angular_velocity
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> g = load_shoulder("thesis-static-4")
    >>> q = (0.162831, 0.284953, 0.485785)  # the arm at psi = 0.3, alpha = -0.5 (docs/shoulder.md)
    >>> bool(np.allclose(arm_angular_velocity(g, q, [1.0, 0.0, 0.0]), g.a0))
    True
    """
    phi, eta, mu = np.asarray(angles, dtype=float)
    pos = chain_positions(geometry, phi, eta, mu)
    w = np.asarray(rates, dtype=float)
    return w[0] * geometry.a0 + w[1] * pos.b + w[2] * pos.d
