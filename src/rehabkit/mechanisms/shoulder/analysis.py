"""One call for the whole analysis of a configuration: positions, arm angles, influence coefficients, gears, torques.

:func:`analyze` takes joint angles, :func:`analyze_arm_angles` takes arm angles (through the inverse kinematics),
and :func:`holding_torques_at_points` evaluates the holding torques of a geometry with the arm at given
directions (e.g. the thesis's precision points), which is how the thesis's reported geometries are checked
against the real load (``docs/shoulder.md``, "The corrected static synthesis").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import SingularConfigurationError, UnreachablePoseError
from rehabkit.mechanisms.shoulder.gears import GearRatios, actuator_angles
from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
from rehabkit.mechanisms.shoulder.kinematics import (
    arm_angles_from_direction,
    chain_positions,
    solve_inverse_kinematics,
)
from rehabkit.mechanisms.shoulder.statics import LoadCase, holding_torques, joint_holding_torques, torque_sum_bound
from rehabkit.mechanisms.shoulder.velocity import influence_coefficients

__all__ = ["ShoulderAnalysis", "analyze", "analyze_arm_angles", "holding_torques_at_points"]


@dataclass(frozen=True, eq=False)
class ShoulderAnalysis:
    """Everything about one configuration (SI units: rad, N m).

    Attributes
    ----------
    angles : ndarray (3,)
        Joint angles ``(phi, eta, mu)``.
    a0, b, d, e : ndarray (3,)
        The axis directions at this configuration and the arm direction.
    psi, alpha : float
        Arm direction angles (branch 1 of (2.2.5), or those given to :func:`analyze_arm_angles`).
    influence : ndarray (6,) or None
        ``k1..k6`` (2.3.73); ``None`` at a pole of the (psi, alpha) parametrisation.
    det_j2 : float
        ``Det[J2]`` (2.3.49), zero at the poles.
    actuator_angles : ndarray (3,)
        ``(theta_A, theta_C, theta_E)`` (2.4.67)-(2.4.84).
    joint_torques : ndarray (3,)
        Holding torques at the joints ``(tau_phi, tau_eta, tau_mu)``.
    holding_torques : ndarray (3,)
        Holding torques at the actuated gears ``(tau_A, tau_C, tau_E)``.
    torque_bound : float
        ``|tau_A + tau_C + tau_E| / 3``, the least the most loaded gear can hold here, whatever the design.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.analysis import analyze
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> result = analyze(load_shoulder("thesis-static-4"), 0.1, 0.2, 0.3)
    >>> round(result.psi, 6), round(result.alpha, 6)
    (0.190163, -0.300454)
    """

    angles: NDArray
    a0: NDArray
    b: NDArray
    d: NDArray
    e: NDArray
    psi: float
    alpha: float
    influence: NDArray | None
    det_j2: float
    actuator_angles: NDArray
    joint_torques: NDArray
    holding_torques: NDArray
    torque_bound: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values with units in the keys (angles in degrees, torques in N m).

        Returns
        -------
        dict
            ``angles_deg``, ``a0``, ``b``, ``d``, ``e``, ``psi_deg``, ``alpha_deg``, ``influence_coefficients``,
            ``det_j2``, ``actuator_angles_deg``, ``joint_torques_N_m``, ``holding_torques_N_m``,
            ``torque_bound_N_m``.
        """
        return {
            "angles_deg": np.degrees(self.angles).tolist(),
            "a0": self.a0.tolist(),
            "b": self.b.tolist(),
            "d": self.d.tolist(),
            "e": self.e.tolist(),
            "psi_deg": float(np.degrees(self.psi)),
            "alpha_deg": float(np.degrees(self.alpha)),
            "influence_coefficients": None if self.influence is None else self.influence.tolist(),
            "det_j2": float(self.det_j2),
            "actuator_angles_deg": np.degrees(self.actuator_angles).tolist(),
            "joint_torques_N_m": self.joint_torques.tolist(),
            "holding_torques_N_m": self.holding_torques.tolist(),
            "torque_bound_N_m": float(self.torque_bound),
        }


def analyze(
    geometry: ShoulderGeometry,
    phi: float,
    eta: float,
    mu: float,
    *,
    ratios: GearRatios | None = None,
    load: LoadCase | None = None,
    psi: float | None = None,
    alpha: float | None = None,
) -> ShoulderAnalysis:
    """Analyse the configuration ``(phi, eta, mu)`` (rad) of ``geometry``.

    Positions (2.2.14)-(2.2.22), arm angles (2.2.5) (branch 1 unless ``psi``/``alpha`` are given), influence
    coefficients (2.3.73), gear rotations (2.4.67)-(2.4.84) and holding torques by virtual work (§4.3).

    Parameters
    ----------
    geometry : ShoulderGeometry
    phi, eta, mu : float
        Joint angles (rad).
    ratios : GearRatios, optional
        Default the geometry's ratios, else all 1:1.
    load : LoadCase, optional
        Default 15 kg at 0.8 m, weight down.
    psi, alpha : float, optional
        The arm angles (rad), if known; default from the arm direction (branch 1).

    Returns
    -------
    ShoulderAnalysis
        With ``influence = None`` at a pole of the (psi, alpha) parametrisation.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.analysis import analyze
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> result = analyze(load_shoulder("thesis-static-4"), 0.162831, 0.284953, 0.485785)
    >>> np.round(result.holding_torques, 3).tolist()
    [-13.422, 50.382, -52.031]
    """
    ratios = ratios if ratios is not None else (geometry.ratios or GearRatios())
    load = LoadCase() if load is None else load
    q = np.array([phi, eta, mu], dtype=float)
    pos = chain_positions(geometry, *q)
    if psi is None or alpha is None:
        psi_alpha = arm_angles_from_direction(pos.e, geometry.e1)
        psi = float(psi_alpha[0]) if psi is None else float(psi)
        alpha = float(psi_alpha[1]) if alpha is None else float(alpha)
    try:
        ic = influence_coefficients(geometry, *q, psi=psi)
        k, det = ic.k, float(ic.det_j2)
    except SingularConfigurationError:
        k, det = None, 0.0
    return ShoulderAnalysis(
        angles=q,
        a0=geometry.a0.copy(),
        b=pos.b,
        d=pos.d,
        e=pos.e,
        psi=float(psi),
        alpha=float(alpha),
        influence=k,
        det_j2=det,
        actuator_angles=actuator_angles(*q, ratios),
        joint_torques=joint_holding_torques(geometry, q, load),
        holding_torques=holding_torques(geometry, q, ratios, load),
        torque_bound=float(torque_sum_bound(geometry.a0, pos.e, load)[1]),
    )


def analyze_arm_angles(
    geometry: ShoulderGeometry,
    psi: float,
    alpha: float,
    *,
    assembly: int | None = None,
    ratios: GearRatios | None = None,
    load: LoadCase | None = None,
) -> ShoulderAnalysis:
    """:func:`analyze` at the joint angles that point the arm at ``(psi, alpha)`` (inverse kinematics, §2.2).

    Parameters
    ----------
    geometry : ShoulderGeometry
    psi, alpha : float
        Arm direction angles (rad).
    assembly : {+1, -1}, optional
        The inverse-kinematics branch; default the home one.
    ratios : GearRatios, optional
        Default the geometry's ratios, else all 1:1.
    load : LoadCase, optional
        Default 15 kg at 0.8 m, weight down.

    Returns
    -------
    ShoulderAnalysis

    Raises
    ------
    UnreachablePoseError
        The arm angles are out of reach of the geometry.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.analysis import analyze_arm_angles
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> result = analyze_arm_angles(load_shoulder("thesis-static-4"), 0.3, -0.5)
    >>> np.round(result.angles, 6).tolist(), np.round(result.holding_torques, 4).tolist()
    ([0.162831, 0.284953, 0.485785], [-13.4222, 50.3821, -52.0312])
    """
    q = solve_inverse_kinematics(geometry, psi, alpha, assembly)
    return analyze(geometry, *q, ratios=ratios, load=load, psi=psi, alpha=alpha)


def holding_torques_at_points(
    geometry: ShoulderGeometry,
    points: ArrayLike,
    ratios: GearRatios | None = None,
    load: LoadCase | None = None,
    assembly: int | None = None,
) -> NDArray:
    """Holding torques ``(tau_A, tau_C, tau_E)`` (N m) with the arm at each direction of ``points`` (m, 3).

    Each point is reached by the inverse kinematics with the no-twist arm rotation ``R_z(psi) R_y(alpha)``
    (branch 1 arm angles, home assembly mode unless ``assembly`` is given). Rows of NaN mark points the geometry
    cannot reach.

    Parameters
    ----------
    geometry : ShoulderGeometry
    points : array_like, shape (m, 3) or (3,)
        Arm directions.
    ratios : GearRatios, optional
        Default the geometry's ratios, else all 1:1.
    load : LoadCase, optional
        Default 15 kg at 0.8 m, weight down.
    assembly : {+1, -1}, optional
        The inverse-kinematics branch.

    Returns
    -------
    ndarray, shape (m, 3)
        ``(tau_A, tau_C, tau_E)`` (N m) per point.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.analysis import holding_torques_at_points
    >>> from rehabkit.mechanisms.shoulder.geometry import PRECISION_POINTS, load_shoulder
    >>> tau = holding_torques_at_points(load_shoulder("thesis-static-2"), PRECISION_POINTS[[1, 3]])
    >>> np.round(tau, 2).tolist()  # e_12 is out of reach of solution 2 with the no-twist arm
    [[nan, nan, nan], [11.94, -11.24, -4.66]]
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    out = np.full((pts.shape[0], 3), np.nan)
    for i, e in enumerate(pts):
        psi, alpha = arm_angles_from_direction(e, geometry.e1)
        try:
            q = solve_inverse_kinematics(geometry, psi, alpha, assembly)
        except UnreachablePoseError:
            continue
        out[i] = holding_torques(geometry, q, ratios, load)
    return out
