"""The bevel planetary gear trains of links 1-3, shoulder thesis §1.5, §2.4 and §4.4 (``docs/shoulder.md``).

Three ground-mounted bevel gears A, C, E are driven by the motors (through spur reductions):

* A drives link 1 through A-B (1:1, B on link 1, axis a0): ``theta_A = -phi`` (2.4.67);
* C drives link 2 through C-D1 (1:1), D1=D2 on a0, D2-G (G an idler on link 1, ratio ``R_n1``), G-H (H on link 2,
  axis b, ratio ``R_n2``): ``theta_C = -eta/(R_n1 R_n2) - phi`` (2.4.75);
* E drives link 3 through E-F1 (1:1), F1=F2 on a0, F2-I (idler on link 1, ``R_n3``), I-J1 (``R_n4``), J1=J2 on b,
  J2-K (idler on link 2, ``R_n5``), K-L (L on link 3, axis d, ``R_n6``):
  ``theta_E = -mu/R_31 - eta/R_32 - phi`` with ``R_31 = R_n3 R_n4 R_n5 R_n6`` and ``R_32 = R_n3 R_n4`` (2.4.84).

Each mesh obeys the bevel-planetary (Willis) relation (1.5.6)

    (w_out - w_carrier) / (w_in - w_carrier) = -sin(rho_in) / sin(rho_out) = -R_n,

with ``rho`` the pitch-cone half-angles on the common sphere (the number of teeth is proportional to sin rho).
The thesis's prose swaps the C and E chains relative to its equations (``docs/deviations.md`` S11); the equations
are followed.
The cone angles of the three gears on a link fill its arc, ``rho_D2 + 2 rho_G + rho_H = rho1`` (4.4.62) and
``rho_J + 2 rho_K + rho_L = rho2`` (4.4.63); given the link arc and the two ratios they are the unique solution of
the thesis's FOG1/FOG2 problems (4.4.65)-(4.4.66), found here as a 1-D root in the idler's cone angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.errors import InvalidParameterError, LimitExceededError

__all__ = [
    "GearRatios",
    "GEAR_RATIO_BOUNDS",
    "GearCones",
    "willis_output_rate",
    "ratio_from_cone_angles",
    "actuator_angles",
    "joint_angles_from_actuator_angles",
    "actuator_matrix",
    "gear_train_angles",
    "cone_angles_from_ratios",
    "gear_cones",
    "fog_residuals",
    "equal_cone_angle",
]


def _positive_ratio(name: str, value: object) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"gear ratio {name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidParameterError(f"gear ratio {name} must be finite and positive, got {v} (limit > 0)")
    return GEAR_RATIO_BOUNDS.check(v, f"gear ratio {name}")


GEAR_RATIO_BOUNDS = Bound("gear ratio", "", 1e-2, 1e2)
"""Each bevel-gear ratio ``R_n = N_driver / N_driven`` of :class:`GearRatios`: in [0.01, 100].

A bevel gear has from about 10 to about 1000 teeth, so no pair of one mesh is beyond 1:100; the thesis's
ratios are 0.4 to 1.2.
"""


@dataclass(frozen=True)
class GearRatios:
    """Bevel-gear ratios ``R_n = sin(rho_driver)/sin(rho_driven) = N_driver/N_driven`` (4.4.64).

    Parameters
    ----------
    rn1, rn2 : float
        D2-G and G-H, the train of link 2 on link 1.
    rn5, rn6 : float
        J2-K and K-L, the last two meshes of the train of link 3, on link 2.
    rn3, rn4 : float, optional
        F2-I and I-J1, the train of link 3 on link 1; default ``rn1`` and ``rn2``, the tie the thesis's static
        synthesis uses (4.4.64): the F2-I-J1 train then copies D2-G-H.

    Raises
    ------
    InvalidParameterError
        A ratio is not a finite positive number.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.gears import GearRatios
    >>> ratios = GearRatios(1.020206, 1.160881, 0.581163, 0.603098)  # the thesis's static solution 1
    >>> round(ratios.r32, 6), round(ratios.r31, 6)
    (1.184338, 0.415108)
    """

    rn1: float = 1.0
    rn2: float = 1.0
    rn5: float = 1.0
    rn6: float = 1.0
    rn3: float | None = None
    rn4: float | None = None

    def __post_init__(self) -> None:
        for key in ("rn1", "rn2", "rn5", "rn6"):
            object.__setattr__(self, key, _positive_ratio(key, getattr(self, key)))
        object.__setattr__(self, "rn3", _positive_ratio("rn3", self.rn1 if self.rn3 is None else self.rn3))
        object.__setattr__(self, "rn4", _positive_ratio("rn4", self.rn2 if self.rn4 is None else self.rn4))

    @classmethod
    def from_sequence(cls, values: ArrayLike) -> GearRatios:
        """From ``(R_n1, R_n2, R_n5, R_n6)`` as the thesis lists them (§4.5).

        Parameters
        ----------
        values : array_like, shape (4,)

        Returns
        -------
        GearRatios

        Raises
        ------
        InvalidParameterError
            Not four values, or one is not positive.

        Examples
        --------
        >>> from rehabkit.mechanisms.shoulder.gears import GearRatios
        >>> GearRatios.from_sequence([1, 1, 1, 1]) == GearRatios()
        True
        """
        v = np.asarray(values, dtype=float)
        if v.shape != (4,):
            raise InvalidParameterError(f"expected the four ratios (R_n1, R_n2, R_n5, R_n6), got shape {v.shape}")
        return cls(*map(float, v))

    @property
    def r21(self) -> float:
        """``R_n1 R_n2``: link 2's ratio in (2.4.75)."""
        return self.rn1 * self.rn2

    @property
    def r32(self) -> float:
        """``R_32 = R_n3 R_n4``, eq. (2.4.52)."""
        return self.rn3 * self.rn4

    @property
    def r31(self) -> float:
        """``R_31 = R_n3 R_n4 R_n5 R_n6``, eq. (2.4.51)."""
        return self.rn3 * self.rn4 * self.rn5 * self.rn6

    def as_array(self) -> NDArray:
        """``(R_n1, R_n2, R_n5, R_n6)``, the thesis's order (§4.5).

        Returns
        -------
        ndarray, shape (4,)
        """
        return np.array([self.rn1, self.rn2, self.rn5, self.rn6])


def willis_output_rate(rate_in: ArrayLike, rate_carrier: ArrayLike, rho_in: ArrayLike, rho_out: ArrayLike) -> NDArray:
    """Absolute rate of the output gear of a bevel planetary mesh, eq. (1.5.7).

    ``w_{k+1} = -(sin rho_{k-1} / sin rho_{k+1}) (w_{k-1} - w_k) + w_k`` for input gear k-1, carrier (arm) k and
    output gear k+1; with the carrier fixed it is the ordinary ratio ``-sin rho_in / sin rho_out``.

    Parameters
    ----------
    rate_in, rate_carrier : array_like
        Absolute rates of the input gear and of the carrier (rad/s).
    rho_in, rho_out : array_like
        Pitch-cone half-angles of the input and output gears (rad).

    Returns
    -------
    ndarray
        The output gear's absolute rate (rad/s).

    Examples
    --------
    >>> import math
    >>> from rehabkit.mechanisms.shoulder.gears import willis_output_rate
    >>> float(willis_output_rate(1.0, 0.0, math.radians(30), math.radians(30)))  # carrier fixed, 1:1
    -1.0
    >>> float(willis_output_rate(1.0, 1.0, 0.3, 0.5))  # input turning with the carrier: the mesh is locked
    1.0
    """
    r = np.sin(rho_in) / np.sin(rho_out)
    return -r * (np.asarray(rate_in, float) - rate_carrier) + np.asarray(rate_carrier, float)


def ratio_from_cone_angles(rho_driver: ArrayLike, rho_driven: ArrayLike) -> NDArray:
    """``R_n = sin(rho_driver) / sin(rho_driven)``, eq. (4.4.64) (the number-of-teeth ratio on one sphere).

    Parameters
    ----------
    rho_driver, rho_driven : array_like
        Pitch-cone half-angles (rad).

    Returns
    -------
    ndarray

    Examples
    --------
    >>> import math
    >>> from rehabkit.mechanisms.shoulder.gears import ratio_from_cone_angles
    >>> round(float(ratio_from_cone_angles(math.radians(30), math.radians(90))), 12)
    0.5
    """
    return np.sin(rho_driver) / np.sin(rho_driven)


def actuator_angles(phi: ArrayLike, eta: ArrayLike, mu: ArrayLike, ratios: GearRatios) -> NDArray:
    """Rotations ``(theta_A, theta_C, theta_E)`` of the actuated gears (rad), eqs. (2.4.67), (2.4.75), (2.4.84).

    Zero initial displacements (2.4.61); the same linear map holds for rates (2.4.6), (2.4.25), (2.4.60) and for
    virtual displacements (4.3.30)-(4.3.32). (2.4.75) is printed without the subscript j on eta.

    Parameters
    ----------
    phi, eta, mu : array_like
        Joint angles (rad), broadcast.
    ratios : GearRatios

    Returns
    -------
    ndarray, shape (..., 3)
        ``(theta_A, theta_C, theta_E)`` (rad).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.gears import actuator_angles
    >>> from rehabkit.mechanisms.shoulder.gears import GearRatios
    >>> ratios = GearRatios(1.020206, 1.160881, 0.581163, 0.603098)  # the thesis's static solution 1
    >>> np.round(actuator_angles(0.1, 0.2, 0.3, ratios), 6).tolist()
    [-0.1, -0.268871, -0.991574]
    """
    phi, eta, mu = (np.asarray(x, dtype=float) for x in (phi, eta, mu))
    theta_a = -phi
    theta_c = -eta / ratios.r21 - phi
    theta_e = -mu / ratios.r31 - eta / ratios.r32 - phi
    return np.stack(np.broadcast_arrays(theta_a, theta_c, theta_e), axis=-1)


def joint_angles_from_actuator_angles(
    theta_a: ArrayLike, theta_c: ArrayLike, theta_e: ArrayLike, ratios: GearRatios
) -> NDArray:
    """Joint angles ``(phi, eta, mu)`` from the actuated gears' rotations, eqs. (4.3.33)-(4.3.35).

    ``phi = -theta_A``, ``eta = R_n1 R_n2 (theta_A - theta_C)``,
    ``mu = R_31 (theta_A - ((R_n1 R_n2 / R_32)(theta_A - theta_C) + theta_E))``; with ``R_n3 = R_n1`` and
    ``R_n4 = R_n2`` the last is ``R_31 (theta_C - theta_E)``.

    Parameters
    ----------
    theta_a, theta_c, theta_e : array_like
        Rotations of the actuated gears A, C, E (rad), broadcast.
    ratios : GearRatios

    Returns
    -------
    ndarray, shape (..., 3)
        ``(phi, eta, mu)`` (rad).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.gears import actuator_angles, joint_angles_from_actuator_angles
    >>> from rehabkit.mechanisms.shoulder.gears import GearRatios
    >>> ratios = GearRatios(1.020206, 1.160881, 0.581163, 0.603098)  # the thesis's static solution 1
    >>> theta = actuator_angles(0.1, 0.2, 0.3, ratios)
    >>> np.round(joint_angles_from_actuator_angles(*theta, ratios), 12).tolist()
    [0.1, 0.2, 0.3]
    """
    ta, tc, te = (np.asarray(x, dtype=float) for x in (theta_a, theta_c, theta_e))
    phi = -ta
    eta = ratios.r21 * (ta - tc)
    mu = ratios.r31 * (ta - ((ratios.r21 / ratios.r32) * (ta - tc) + te))
    return np.stack(np.broadcast_arrays(phi, eta, mu), axis=-1)


def actuator_matrix(ratios: GearRatios) -> NDArray:
    """The 3x3 matrix ``M`` with ``(theta_A, theta_C, theta_E) = M (phi, eta, mu)``, from (2.4.67)-(2.4.84).

    By virtual work the holding torques at the actuated gears and at the joints are related by
    ``tau_joint = M^T tau_gear``; :mod:`rehabkit.mechanisms.shoulder.statics` uses its inverse.

    Parameters
    ----------
    ratios : GearRatios

    Returns
    -------
    ndarray, shape (3, 3)

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.gears import GearRatios, actuator_matrix
    >>> actuator_matrix(GearRatios()).tolist()
    [[-1.0, 0.0, 0.0], [-1.0, -1.0, 0.0], [-1.0, -1.0, -1.0]]
    """
    return np.array(
        [
            [-1.0, 0.0, 0.0],
            [-1.0, -1.0 / ratios.r21, 0.0],
            [-1.0, -1.0 / ratios.r32, -1.0 / ratios.r31],
        ]
    )


def gear_train_angles(phi: float, eta: float, mu: float, ratios: GearRatios) -> dict[str, float]:
    """Rotation of every gear of the three trains (rad), eqs. (2.4.85)-(2.4.95).

    Keys: ``"A", "C", "E"`` (actuated, relative to ground); ``"B0"`` (= phi), ``"D10"`` (D1 = D2 relative to
    ground), ``"F10"`` (F1 = F2 relative to ground); ``"G1", "I1", "J1"`` relative to link 1; ``"H1"`` (= eta,
    H is fixed to link 2); ``"J2"`` (J relative to link 2); ``"K2"`` relative to link 2; ``"L2"`` (= mu).

    Parameters
    ----------
    phi, eta, mu : float
        Joint angles (rad).
    ratios : GearRatios

    Returns
    -------
    dict of str to float
        Angles (rad) by gear.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.gears import gear_train_angles
    >>> from rehabkit.mechanisms.shoulder.gears import GearRatios
    >>> ratios = GearRatios(1.020206, 1.160881, 0.581163, 0.603098)  # the thesis's static solution 1
    >>> angles = gear_train_angles(0.1, 0.2, 0.3, ratios)
    >>> round(angles["G1"], 6), round(angles["J1"], 6), round(angles["K2"], 6), round(angles["L2"], 12)
    (-0.172283, 1.055924, -0.497432, 0.3)
    """
    ta, tc, te = actuator_angles(phi, eta, mu, ratios)
    d10 = eta / ratios.r21 + phi  # (2.4.86)
    f10 = mu / ratios.r31 + eta / ratios.r32 + phi  # (2.4.87)
    g1 = -ratios.rn1 * (d10 - phi)  # (2.4.88) = -eta/R_n2 (2.4.92)
    i1 = -ratios.rn3 * (f10 - phi)  # (2.4.89), (2.4.93)
    j1 = ratios.rn3 * ratios.rn4 * (f10 - phi)  # (2.4.90), (2.4.94)
    k2 = -ratios.rn5 * (j1 - eta)  # (2.4.91), (2.4.95)
    return {
        "A": float(ta),
        "C": float(tc),
        "E": float(te),
        "B0": float(phi),
        "D10": float(d10),
        "F10": float(f10),
        "G1": float(g1),
        "H1": float(-g1 * ratios.rn2),  # (2.4.13): H1 = -R_n2 G1 = eta
        "I1": float(i1),
        "J1": float(j1),
        "J2": float(j1 - eta),  # (2.4.39)
        "K2": float(k2),
        "L2": float(-ratios.rn6 * k2),  # (2.4.42): L2 = -R_n6 K2 = mu
    }


@dataclass(frozen=True)
class GearCones:
    """Pitch-cone half-angles (rad) of the gears on link 1 ``(D2, G, H)`` and on link 2 ``(J, K, L)``, §4.4.

    Parameters
    ----------
    rho_d2, rho_g, rho_h : float
        Link 1: D2 (on a0), the idler G, H (on b); ``rho_d2 + 2 rho_g + rho_h = rho1`` (4.4.62).
    rho_j, rho_k, rho_l : float
        Link 2: J2 (on b), the idler K, L (on d); ``rho_j + 2 rho_k + rho_l = rho2`` (4.4.63).

    Examples
    --------
    >>> import math
    >>> from rehabkit.mechanisms.shoulder.gears import GearCones
    >>> GearCones(*[math.radians(22.5)] * 6).ratios.as_array().tolist()  # the thesis's solution 4: all 1:1
    [1.0, 1.0, 1.0, 1.0]
    """

    rho_d2: float
    rho_g: float
    rho_h: float
    rho_j: float
    rho_k: float
    rho_l: float

    def as_array(self) -> NDArray:
        """``(rho_D2, rho_G, rho_H, rho_J, rho_K, rho_L)`` (rad).

        Returns
        -------
        ndarray, shape (6,)
        """
        return np.array([self.rho_d2, self.rho_g, self.rho_h, self.rho_j, self.rho_k, self.rho_l])

    @property
    def ratios(self) -> GearRatios:
        """The ratios these cones give, eq. (4.4.64)."""
        return GearRatios(
            float(ratio_from_cone_angles(self.rho_d2, self.rho_g)),
            float(ratio_from_cone_angles(self.rho_g, self.rho_h)),
            float(ratio_from_cone_angles(self.rho_j, self.rho_k)),
            float(ratio_from_cone_angles(self.rho_k, self.rho_l)),
        )


def _cones(rho_mid: float, r_first: float, r_second: float) -> tuple[float, float, float]:
    first = math.asin(min(1.0, r_first * math.sin(rho_mid)))
    last = math.asin(min(1.0, math.sin(rho_mid) / r_second))
    return first, rho_mid, last


def cone_angles_from_ratios(
    rho_link: float, r_first: float, r_second: float, names: tuple[str, str, str] = ("rho1", "R_n1", "R_n2")
) -> tuple[float, float, float]:
    """Cone angles ``(rho_first, rho_mid, rho_last)`` (rad) of a link's three gears, the root of FOG1/FOG2.

    Solves (4.4.62)-(4.4.66): ``rho_first + 2 rho_mid + rho_last = rho_link``,
    ``sin rho_first = r_first sin rho_mid``, ``sin rho_mid = r_second sin rho_last``. The sum is increasing in the
    idler's angle ``rho_mid`` over the range where both arcsines exist (all cones acute), so the root is unique;
    FOG1 = FOG2 = 0 there (the thesis minimised them with FindMinimum).

    Parameters
    ----------
    rho_link : float
        The link's arc (rad), in (0, pi).
    r_first, r_second : float
        ``(R_n1, R_n2)`` for link 1 (gears D2, G, H) or ``(R_n5, R_n6)`` for link 2 (gears J, K, L).
    names : tuple of str
        Names for error messages: the arc and the two ratios.

    Returns
    -------
    tuple of float
        ``(rho_first, rho_mid, rho_last)`` (rad).

    Raises
    ------
    InvalidParameterError
        The arc is not in (0, pi) or a ratio is not positive.
    LimitExceededError
        The ratios are infeasible on this arc: even with the largest idler cone they allow, the three cones fill
        less than the arc. The message names the ratios, the largest fill and the arc.

    Examples
    --------
    >>> import math
    >>> from rehabkit.mechanisms.shoulder.gears import cone_angles_from_ratios
    >>> cones = cone_angles_from_ratios(math.radians(81.254221), 1.020206, 1.160881)  # solution 1, link 1
    >>> [round(math.degrees(c), 5) for c in cones]  # printed: 21.399587, 20.955555, 17.943529
    [21.39959, 20.95555, 17.94353]
    """
    arc_name, n1, n2 = names
    r1, r2 = _positive_ratio(n1, r_first), _positive_ratio(n2, r_second)
    if not (math.isfinite(rho_link) and 0.0 < rho_link < math.pi):
        raise InvalidParameterError(
            f"link arc {arc_name} must be in (0, 180) deg, got {math.degrees(rho_link):.6g} deg"
        )
    # The idler's largest cone: both arcsines defined, and at most a right angle.
    mid_max = math.pi / 2
    if r1 > 1.0:
        mid_max = min(mid_max, math.asin(1.0 / r1))
    if r2 < 1.0:
        mid_max = min(mid_max, math.asin(r2))

    def excess(mid: float) -> float:
        a, b, c = _cones(mid, r1, r2)
        return a + 2.0 * b + c - rho_link

    top = excess(mid_max)
    if top < 0.0:
        raise LimitExceededError(
            f"gear ratios {n1} = {r1:.6g}, {n2} = {r2:.6g} are infeasible on a link of arc {arc_name} = "
            f"{math.degrees(rho_link):.6g} deg: with acute cones the three gears fill at most "
            f"{math.degrees(top + rho_link):.6g} deg (limit: the arc, {math.degrees(rho_link):.6g} deg)"
        )
    from scipy.optimize import brentq  # here, not at import: the package loads no optimiser

    mid = brentq(excess, 0.0, mid_max, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    return _cones(mid, r1, r2)


def gear_cones(rho1: float, rho2: float, ratios: GearRatios) -> GearCones:
    """All six cone angles from the link arcs and the ratios: FOG1 for link 1, FOG2 for link 2 (4.4.65)-(4.4.66).

    Uses ``(R_n1, R_n2)`` on link 1 and ``(R_n5, R_n6)`` on link 2; gear J here is J2, the face that meshes with K
    (its other face J1 meshes with I and copies H when ``R_n3 = R_n1, R_n4 = R_n2``; the thesis writes
    rho_J for both faces).

    Parameters
    ----------
    rho1, rho2 : float
        The arcs of links 1 and 2 (rad).
    ratios : GearRatios

    Returns
    -------
    GearCones

    Raises
    ------
    InvalidParameterError, LimitExceededError
        As :func:`cone_angles_from_ratios`.

    Examples
    --------
    >>> import math
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.gears import GearRatios, gear_cones
    >>> ratios = GearRatios(1.363673, 0.659352, 0.493535, 0.505871)  # the thesis's static solution 3
    >>> cones = gear_cones(math.radians(95.128963), math.radians(54.674496), ratios)
    >>> np.round(np.degrees(cones.as_array()), 4).tolist()  # rho_L: 24.5058, printed 4.505851 (S7)
    [26.692, 19.2324, 29.9723, 5.9441, 12.1123, 24.5058]
    """
    d2, g, h = cone_angles_from_ratios(rho1, ratios.rn1, ratios.rn2, ("rho1", "R_n1", "R_n2"))
    j, k, m = cone_angles_from_ratios(rho2, ratios.rn5, ratios.rn6, ("rho2", "R_n5", "R_n6"))
    return GearCones(d2, g, h, j, k, m)


def fog_residuals(rho_link: float, r_first: float, r_second: float, cones: ArrayLike) -> NDArray:
    """The three terms of FOG1 (4.4.65) or FOG2 (4.4.66) at cone angles ``(rho_first, rho_mid, rho_last)``.

    ``(rho_first + 2 rho_mid + rho_last - rho_link, R_first - sin rho_first / sin rho_mid,
    R_second - sin rho_mid / sin rho_last)``; FOG is the sum of their squares.

    Parameters
    ----------
    rho_link : float
        The link's arc (rad).
    r_first, r_second : float
        The two ratios of the link's train.
    cones : array_like, shape (3,)
        ``(rho_first, rho_mid, rho_last)`` (rad).

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.gears import fog_residuals
    >>> bool(np.allclose(fog_residuals(np.radians(90.0), 1.0, 1.0, np.radians([22.5, 22.5, 22.5])), 0.0))
    True
    """
    a, b, c = np.asarray(cones, dtype=float)
    return np.array([a + 2 * b + c - rho_link, r_first - np.sin(a) / np.sin(b), r_second - np.sin(b) / np.sin(c)])


def equal_cone_angle(rho_link: ArrayLike, n_axes: int = 3) -> NDArray:
    """The equal-cone rule ``rho_ec = rho_n / (2 n_e - 2)``, eqs. (5.3.1)-(5.3.2): all ratios 1:1.

    With three gear axes per link (first gear, idler counted twice, last gear) it is ``rho_n / 4``: 22.5 deg for the
    90 deg links of the thesis's solution 4.

    Parameters
    ----------
    rho_link : array_like
        Link arc(s) (rad).
    n_axes : int
        Gear axes on the link (at least 2).

    Returns
    -------
    ndarray
        The common cone half-angle (rad).

    Raises
    ------
    InvalidParameterError
        ``n_axes < 2``.

    Examples
    --------
    >>> import math
    >>> from rehabkit.mechanisms.shoulder.gears import equal_cone_angle
    >>> round(math.degrees(float(equal_cone_angle(math.radians(90.0)))), 12)
    22.5
    """
    if n_axes < 2:
        raise InvalidParameterError(f"a link carries at least 2 gear axes, got n_axes = {n_axes}")
    return np.asarray(rho_link, dtype=float) / (2 * n_axes - 2)
