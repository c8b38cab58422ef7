"""Position analysis of the spherical 3R chain, shoulder thesis §2.2 (validation: ``docs/shoulder.md``).

Joint rotations act about the *home* axes and compose as ``[R_{phi,a0}][R_{eta,b1}][R_{mu,d1}]`` (§2.2), so at
position j

* ``b_j = R_{phi,a0} b1``, eq. (2.2.14) / (3.3.2);
* ``d_j = R_{phi,a0} R_{eta,b1} d1``, eq. (2.2.15) ("model B" of the synthesis, :mod:`.synthesis`);
* ``e_j = R_{phi,a0} R_{eta,b1} R_{mu,d1} e1``, eq. (2.2.22).

The arm direction is also written ``e = [R_{psi,z}][R_{alpha,y}] e1`` (2.2.5): ``psi`` about the fixed z axis,
``alpha`` about the fixed y axis. The thesis's two-loop model (2.2.12)-(2.2.27) is equivalent to the orientation
equation ``R_{phi,a0} R_{eta,b1} R_{mu,d1} = R_z(psi) R_y(alpha)`` (loop 1 carries d1, loop 2 then e1): the
arm's spin is the "no-twist" one of ``R_z R_y``. :func:`solve_inverse_kinematics` solves it in closed form
(Paden-Kahan subproblems 2 and 1); the thesis does not say how it solved it (it used Mathematica) and prints no
example (``docs/shoulder.md`` has worked ones).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.rotations import axis_angle_matrix, rot_y, rot_z
from rehabkit.errors import InvalidParameterError, UnreachablePoseError
from rehabkit.mechanisms.shoulder.geometry import E1, ShoulderGeometry

__all__ = [
    "ChainPositions",
    "rotation",
    "chain_positions",
    "arm_direction",
    "arm_direction_from_angles",
    "arm_angles_from_direction",
    "arm_rotation",
    "home_assembly",
    "inverse_kinematics_branches",
    "solve_inverse_kinematics",
    "link3_angle_to_reach",
    "loop_closure_residuals",
]

#: Below this |sin| of the angle between an axis and a target the subproblems are degenerate (the rotation does not
#: move the vector). Double-precision rounding of unit vectors is ~1e-16; 1e-12 leaves margin for 6-decimal data.
_DEGENERATE = 1e-12


def rotation(angle: ArrayLike, axis: ArrayLike) -> NDArray:
    """``[R_{angle,axis}]``, the Phi matrix (3.2.13) with the axis normalised (as Mathematica's ``RotationMatrix``).

    Parameters
    ----------
    angle : array_like
        Rotation angle(s) (rad), right-hand rule.
    axis : array_like, shape (..., 3)
        Axis direction(s), any non-zero length; broadcast against ``angle``.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        The axis is zero or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.kinematics import rotation
    >>> np.round(rotation(np.pi / 2, [0.0, 0.0, 2.0]) @ [1.0, 0.0, 0.0], 12).tolist()
    [0.0, 1.0, 0.0]
    """
    return axis_angle_matrix(angle, axis, normalize=True)


@dataclass(frozen=True, eq=False)
class ChainPositions:
    """Directions of the moving axes and of the arm at one or more positions, eqs. (2.2.14)-(2.2.22).

    Attributes
    ----------
    b, d : ndarray, shape (..., 3)
        The axes ``b_j = R_phi b1`` and ``d_j = R_phi R_eta d1``.
    e : ndarray, shape (..., 3)
        The arm direction ``e_j = R_phi R_eta R_mu e1``.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import chain_positions
    >>> chain_positions(load_shoulder("thesis-static-4"), [0.0, 0.1], [0.0, 0.2]).e.shape
    (2, 3)
    """

    b: NDArray
    d: NDArray
    e: NDArray


def _mv(m: NDArray, v: NDArray) -> NDArray:
    return np.einsum("...ij,...j->...i", m, v)


def chain_positions(geometry: ShoulderGeometry, phi: ArrayLike, eta: ArrayLike, mu: ArrayLike = 0.0) -> ChainPositions:
    """``b_j``, ``d_j``, ``e_j`` for joint angles ``(phi, eta, mu)``, eqs. (2.2.14)-(2.2.22).

    Parameters
    ----------
    geometry : ShoulderGeometry
    phi, eta, mu : array_like
        Joint angles (rad) about a0, b and d; broadcast against each other.

    Returns
    -------
    ChainPositions
        Arrays of shape ``broadcast(phi, eta, mu).shape + (3,)``.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import chain_positions
    >>> pos = chain_positions(load_shoulder("thesis-static-4"), 0.1, 0.2, 0.3)
    >>> np.round(pos.e, 6).tolist()
    [0.257707, 0.049606, -0.964949]
    """
    phi, eta, mu = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (phi, eta, mu)))
    r_phi = rotation(phi, np.broadcast_to(geometry.a0, phi.shape + (3,)))
    r_phi_eta = r_phi @ rotation(eta, np.broadcast_to(geometry.b1, eta.shape + (3,)))
    r_all = r_phi_eta @ rotation(mu, np.broadcast_to(geometry.d1, mu.shape + (3,)))
    return ChainPositions(b=_mv(r_phi, geometry.b1), d=_mv(r_phi_eta, geometry.d1), e=_mv(r_all, geometry.e1))


def arm_direction(geometry: ShoulderGeometry, phi: ArrayLike, eta: ArrayLike, mu: ArrayLike) -> NDArray:
    """The arm direction ``e = R_{phi,a0} R_{eta,b1} R_{mu,d1} e1``, eq. (2.2.22).

    Parameters
    ----------
    geometry : ShoulderGeometry
    phi, eta, mu : array_like
        Joint angles (rad), broadcast.

    Returns
    -------
    ndarray, shape (..., 3)
        Unit vectors.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import arm_direction
    >>> g = load_shoulder("thesis-static-4")
    >>> np.round(arm_direction(g, 0.162831, 0.284953, 0.485785), 5).tolist()
    [0.42847, 0.13254, -0.89378]
    """
    return chain_positions(geometry, phi, eta, mu).e


def arm_rotation(psi: ArrayLike, alpha: ArrayLike) -> NDArray:
    """``[R_{psi,z}][R_{alpha,y}]``, the arm's orientation in terms of its direction angles, eq. (2.2.5).

    Parameters
    ----------
    psi, alpha : array_like
        Rotation about the fixed z axis and about the fixed y axis (rad), broadcast; alpha is applied first.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.kinematics import arm_rotation
    >>> np.allclose(arm_rotation(0.0, 0.0), np.eye(3))
    True
    """
    return rot_z(psi) @ rot_y(alpha)


def arm_direction_from_angles(psi: ArrayLike, alpha: ArrayLike, e1: ArrayLike = E1) -> NDArray:
    """``e = [R_{psi,z}][R_{alpha,y}] e1``, eq. (2.2.5) / (4.3.3).

    Parameters
    ----------
    psi, alpha : array_like
        Arm direction angles (rad), broadcast.
    e1 : array_like, shape (3,)
        The home arm direction; default the thesis's ``e_11``.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.kinematics import arm_direction_from_angles
    >>> np.round(arm_direction_from_angles(0.0, np.radians(-2.0)), 5).tolist()  # alpha = -2 deg: straight down
    [0.0, 0.0, -1.0]
    """
    return _mv(arm_rotation(psi, alpha), np.asarray(e1, dtype=float))


def _wrap(angle: NDArray) -> NDArray:
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def arm_angles_from_direction(e: ArrayLike, e1: ArrayLike = E1, branch: int = 1) -> NDArray:
    """``(psi, alpha)`` (rad) with ``R_z(psi) R_y(alpha) e1 = e``, both wrapped to (-pi, pi].

    ``R_y(alpha) e1`` keeps its y component and turns in the x-z plane: with ``e1 = (r sin d, e1_y, r cos d)`` the
    z component gives ``alpha = -d +- arccos(e_z / r)``, and then ``psi`` turns ``R_y(alpha) e1`` into ``e`` about
    z. Branch 1 takes ``+``: for the thesis's ``e1 = R_y(182 deg) k`` it is ``alpha = arccos(e_z) - 182 deg``,
    ``psi = atan2(e_y, e_x)``; branch 2 takes ``-``.

    At the poles ``e_z = +-r`` (the arm along +-z for the thesis's e1, ``alpha = -2 deg`` or ``178 deg``) ``psi``
    is undefined; it is returned as the value the formula gives there.

    Parameters
    ----------
    e : array_like, shape (..., 3)
        Arm direction(s), any non-zero length.
    e1 : array_like, shape (3,)
        The home arm direction; default the thesis's ``e_11``.
    branch : {1, 2}
        Which of the two solutions.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(psi, alpha)`` (rad).

    Raises
    ------
    InvalidParameterError
        ``branch`` is not 1 or 2.
    UnreachablePoseError
        ``|e_z| > r``: no rotation ``R_z R_y`` carries ``e1`` to ``e`` (possible only when ``e1_y != 0``).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import PRECISION_POINTS
    >>> from rehabkit.mechanisms.shoulder.kinematics import arm_angles_from_direction
    >>> np.round(arm_angles_from_direction(PRECISION_POINTS[1]), 5).tolist()  # the abduction point e_12
    [-1.53589, -1.6057]
    >>> np.round(arm_angles_from_direction(PRECISION_POINTS[1], branch=2), 5).tolist()
    [1.6057, 1.53589]
    """
    if branch not in (1, 2):
        raise InvalidParameterError(f"arm-angle branch must be 1 or 2, got {branch!r}")
    e = np.asarray(e, dtype=float)
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    e1 = np.asarray(e1, dtype=float)
    e1 = e1 / np.linalg.norm(e1)
    r = float(np.hypot(e1[0], e1[2]))
    if np.any(np.abs(e[..., 2]) > r + 1e-12):
        raise UnreachablePoseError(
            f"arm direction with e_z = {np.max(np.abs(e[..., 2])):.6g} cannot be reached by R_z(psi) R_y(alpha) e1: "
            f"limit |e_z| <= {r:.6g}"
        )
    delta = np.arctan2(e1[0], e1[2])
    acos = np.arccos(np.clip(e[..., 2] / r, -1.0, 1.0))
    alpha = -delta + (acos if branch == 1 else -acos)
    c, s = np.cos(alpha), np.sin(alpha)
    w = np.stack([c * e1[0] + s * e1[2], np.broadcast_to(e1[1], c.shape), -s * e1[0] + c * e1[2]], axis=-1)
    psi = np.arctan2(e[..., 1], e[..., 0]) - np.arctan2(w[..., 1], w[..., 0])
    return np.stack([_wrap(psi), _wrap(alpha)], axis=-1)


def _angle_about(u: NDArray, x: NDArray, z: NDArray) -> float:
    """Paden-Kahan subproblem 1: the angle about unit ``u`` that turns ``x`` into ``z`` (their parts normal to u)."""
    xp = x - u * (u @ x)
    zp = z - u * (u @ z)
    return float(np.arctan2(u @ np.cross(xp, zp), xp @ zp))


def home_assembly(geometry: ShoulderGeometry) -> int:
    """The assembly mode (+1 or -1) of the home configuration: the sign of ``d1 . (a0 x b1)``.

    The inverse kinematics has two branches; along a path that avoids their meeting points (where ``d_j`` lies in
    the plane of ``a0`` and ``b_j``) each keeps this sign, so the home sign selects the branch reached by
    continuation from ``phi = eta = mu = 0`` (the branch of the worked examples in ``docs/shoulder.md``).

    Parameters
    ----------
    geometry : ShoulderGeometry

    Returns
    -------
    int
        +1 or -1.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import home_assembly
    >>> home_assembly(load_shoulder("thesis-static-4"))
    1
    """
    return 1 if float(geometry.d1 @ np.cross(geometry.a0, geometry.b1)) >= 0.0 else -1


def inverse_kinematics_branches(geometry: ShoulderGeometry, psi: float, alpha: float) -> dict[int, NDArray]:
    """All solutions ``(phi, eta, mu)`` of ``R_{phi,a0} R_{eta,b1} R_{mu,d1} = R_z(psi) R_y(alpha)``, by branch.

    Because ``R_{mu,d1} d1 = d1``, the orientation equation applied to ``d1`` is Paden-Kahan subproblem 2,
    ``R_{phi,a0} R_{eta,b1} d1 = y`` with ``y = R_z R_y d1``: the intermediate ``z = R_{eta,b1} d1`` is
    ``z = p a0 + q b1 + sigma g (a0 x b1)`` with ``a0.z = a0.y``, ``b1.z = b1.d1`` and ``|z| = 1``, two solutions
    ``sigma = +-1`` (the keys of the result). Then ``eta`` turns ``d1`` into ``z`` about ``b1``, ``phi`` turns ``z``
    into ``y`` about ``a0``, and ``mu`` follows from ``R_{mu,d1} = R_{eta,b1}^T R_{phi,a0}^T R_z R_y``.

    Parameters
    ----------
    geometry : ShoulderGeometry
    psi, alpha : float
        Arm direction angles (rad).

    Returns
    -------
    dict of int to ndarray
        ``{+1: (phi, eta, mu), -1: (phi, eta, mu)}`` (rad); the two coincide where ``g = 0``.

    Raises
    ------
    UnreachablePoseError
        ``g^2 < 0``: the circle of ``d_j`` directions reachable by the first two joints misses ``y``.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import inverse_kinematics_branches
    >>> branches = inverse_kinematics_branches(load_shoulder("thesis-static-4"), 0.3, -0.5)
    >>> {k: np.round(v, 6).tolist() for k, v in branches.items()}
    {1: [0.162831, 0.284953, 0.485785], -1: [-2.978762, -3.100277, -2.655807]}
    """
    a, b, d = geometry.a0, geometry.b1, geometry.d1
    target = arm_rotation(psi, alpha)
    y = target @ d
    c = float(a @ b)
    n = np.cross(a, b)
    nn = float(n @ n)
    p = (a @ y - c * (b @ d)) / (1.0 - c * c)
    q = (b @ d - c * (a @ y)) / (1.0 - c * c)
    g2 = (1.0 - p * p - q * q - 2.0 * p * q * c) / nn
    if g2 < -1e-12:
        raise UnreachablePoseError(
            f"arm angles psi={psi:.6g} rad, alpha={alpha:.6g} rad are out of reach of this geometry: the radicand of "
            f"the d-axis circle intersection is {g2:.6g} (limit >= 0)"
        )
    g = np.sqrt(max(g2, 0.0))
    v = np.cross(d, a if abs(d @ a) < 0.9 else b)
    v /= np.linalg.norm(v)
    out = {}
    for sigma in (1, -1):
        z = p * a + q * b + sigma * g * n
        eta = _angle_about(b, d, z)
        phi = _angle_about(a, z, y)
        m = rotation(-eta, b) @ rotation(-phi, a) @ target
        mu = _angle_about(d, v, m @ v)
        out[sigma] = np.array([phi, eta, mu])
    return out


def solve_inverse_kinematics(
    geometry: ShoulderGeometry, psi: float, alpha: float, assembly: int | None = None
) -> NDArray:
    """Joint angles ``(phi, eta, mu)`` (rad) that point the arm at ``(psi, alpha)``, thesis §2.2.

    Parameters
    ----------
    geometry : ShoulderGeometry
    psi, alpha : float
        Arm direction angles (rad): ``e = R_z(psi) R_y(alpha) e1``.
    assembly : {+1, -1}, optional
        The branch (see :func:`inverse_kinematics_branches`); default :func:`home_assembly`, the branch that
        continuation from the home pose follows.

    Returns
    -------
    ndarray, shape (3,)
        ``(phi, eta, mu)`` (rad).

    Raises
    ------
    InvalidParameterError
        ``assembly`` is not +1 or -1.
    UnreachablePoseError
        The arm angles are out of the geometry's reach.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import solve_inverse_kinematics
    >>> np.round(solve_inverse_kinematics(load_shoulder("thesis-static-4"), 0.3, -0.5), 6).tolist()
    [0.162831, 0.284953, 0.485785]
    """
    branch = home_assembly(geometry) if assembly is None else assembly
    if branch not in (1, -1):
        raise InvalidParameterError(f"assembly mode must be +1 or -1, got {assembly!r}")
    return inverse_kinematics_branches(geometry, float(psi), float(alpha))[branch]


def link3_angle_to_reach(geometry: ShoulderGeometry, phi: float, eta: float, e: ArrayLike) -> float:
    """The joint angle ``mu`` (rad) about ``d_j`` that carries the arm from ``R_phi R_eta e1`` to ``e``.

    This exists when ``d_j . e = d1 . e1`` (the design equation (3.3.1)); otherwise the angle between the two
    projections onto the plane normal to ``d_j`` is returned.

    Parameters
    ----------
    geometry : ShoulderGeometry
    phi, eta : float
        The first two joint angles (rad).
    e : array_like, shape (3,)
        The arm direction to reach.

    Returns
    -------
    float
        ``mu`` (rad), in (-pi, pi].

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import arm_direction, link3_angle_to_reach
    >>> g = load_shoulder("thesis-static-4")
    >>> round(link3_angle_to_reach(g, 0.1, 0.2, arm_direction(g, 0.1, 0.2, 0.3)), 12)
    0.3
    """
    pos = chain_positions(geometry, phi, eta, 0.0)
    dj = pos.d / np.linalg.norm(pos.d)
    return _angle_about(dj, pos.e, np.asarray(e, dtype=float))


def loop_closure_residuals(
    geometry: ShoulderGeometry, phi: float, eta: float, mu: float, psi: float, alpha: float
) -> tuple[NDArray, NDArray]:
    """The two vector loops of the final position model, eqs. (2.2.12) and (2.2.21).

    Loop 1: ``R0 + R1 + R2 - R4 = 0`` with ``R0 = a0``, ``R1 = R_phi (b1 - a0)``, ``R2 = R_phi R_eta (d1 - b1)``,
    ``R4 = R_z R_y d1``. Loop 2: ``R4 + R3 - R5 = 0`` with ``R3 = R_phi R_eta R_mu (e1 - d1)``,
    ``R5 = R_z R_y e1``. Both vanish at a solution of the inverse kinematics.

    Parameters
    ----------
    geometry : ShoulderGeometry
    phi, eta, mu : float
        Joint angles (rad).
    psi, alpha : float
        Arm direction angles (rad).

    Returns
    -------
    (ndarray, ndarray)
        The two loop residuals, shape (3,) each.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.kinematics import loop_closure_residuals, solve_inverse_kinematics
    >>> g = load_shoulder("thesis-static-1")
    >>> q = solve_inverse_kinematics(g, 0.3, -0.5)
    >>> [bool(np.abs(r).max() < 1e-12) for r in loop_closure_residuals(g, *q, 0.3, -0.5)]
    [True, True]
    """
    a0, b1, d1, e1 = geometry.a0, geometry.b1, geometry.d1, geometry.e1
    r_phi = rotation(phi, a0)
    r_eta = rotation(eta, b1)
    r_mu = rotation(mu, d1)
    arm = arm_rotation(psi, alpha)
    r0 = a0
    r1 = r_phi @ (b1 - a0)
    r2 = r_phi @ r_eta @ (d1 - b1)
    r3 = r_phi @ r_eta @ r_mu @ (e1 - d1)
    r4 = arm @ d1
    r5 = arm @ e1
    return r0 + r1 + r2 - r4, r4 + r3 - r5
