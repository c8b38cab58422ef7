"""Forward displacement of the ankle robot by Sylvester dialytic elimination.

This is the ankle thesis's own method (§4.2.1, eqs. 4.4-4.33):

1. The rod equations minus the platform-distance equations are linear in
   ``Z1`` and ``Z2`` (4.9)-(4.12); substituting them, multiplied through by
   ``2 q_i`` so that nothing is divided, leaves three quadratics (4.13)-(4.15)
   in ``X1, X2, Y1``.
2. ``X1`` is eliminated between (4.16) and (4.17) with the 4x4 dialytic matrix
   M1 (4.20)-(4.21); its determinant is a quartic in ``X2`` whose
   coefficients ``P7..P11`` are polynomials in ``Y1`` (4.22).
3. ``X2`` is eliminated between (4.22) and (4.23) with M2 (4.24)-(4.27), using
   the corrected ``P8 P14`` term of (4.26) (deviation D1); ``det M2 = 0`` is the
   degree-8 polynomial in ``Y1`` (4.28).
4. Each of its eight complex roots is back-substituted: ``X2`` from (4.23)
   (the root that also zeroes det M1), ``X1`` from the linear combination
   ``(4.16) - q2^2 (4.17)``, then ``Z1, Z2`` from (4.11)-(4.12). Each solution
   is then refined by Newton's method on the five original equations, which
   also removes the rounding that the elimination amplifies near double roots.

Mode 2 (``Y2 = -Y1``) runs the same steps with the signs of (4.29)-(4.33).

The elimination divides by ``q1`` and ``q2`` when it back-substitutes Z. At
``q_i = 0`` (inside the prototype's travel) that information is lost, so an
input with ``|q_i| < 1e-7 l`` is solved at ``q_i = 1e-7 l`` and the Newton
refinement moves every solution to the true input (deviation D8).

The compiled kernels work in lengths divided by the mean rod length, so that
the polynomial's coefficients are of order one.

Which real solution is the robot's (the working assembly mode) is decided by
:func:`decide_working_mode` from the branch invariants of each solution
(:func:`assembly_branch`: the sign of each rod's cosine to its guide and the
sign of det A), the aspects adjoining home (:func:`home_aspects`), the range of
motion and, for mode 2 as built, the psi_y lock. In mode 2 without the lock two
poses of the working branch share almost every q, and the decision says so
(``docs/ankle-kinematics.md``, "Which solution is the working one").

A solution counts as real when the imaginary parts of its coordinates are below
``REAL_TOLERANCE`` (1e-7) times the mean rod length; Newton refinement stops when every closure
residual is below ``REFINE_TOLERANCE`` (1e-12) times its square. Both are defined, with their
reasons, in the compiled kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core._polynomial_kernels import poly_roots_aberth
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle._fk_polynomial_kernels import (
    _DEGREE,
    REAL_TOLERANCE,
    REFINE_TOLERANCE,
    THESIS,
    X_FIRST,
    ZERO_Q_OFFSET,
    _eliminant,
    _solve_batch,
)
from rehabkit.mechanisms.ankle.geometry import SLIDER_BOUND, AnkleGeometry, OperatingMode, check_mode

__all__ = [
    "REAL_TOLERANCE",
    "REFINE_TOLERANCE",
    "FKPolynomial",
    "FKSolutions",
    "AssemblyMode",
    "AssemblyBranch",
    "WorkingDecision",
    "assembly_branch",
    "home_aspects",
    "decide_working_mode",
    "fk_polynomial",
    "solve_forward_displacement",
    "solve_forward_displacement_batch",
    "angles_from_platform_points",
]

def _scaled_params(geometry: AnkleGeometry) -> tuple[NDArray, float]:
    ell = geometry.characteristic_length
    g = geometry
    return np.array([g.b, g.c, g.d1, g.d2, g.e12, g.e13, g.e23]) / ell, ell


def _check_q(q: ArrayLike) -> NDArray:
    qq = np.asarray(q, dtype=float)
    if qq.shape[-1:] != (2,):
        raise InvalidParameterError(f"slider positions must be (q1, q2), got shape {qq.shape}")
    if not np.all(np.isfinite(qq)):
        raise InvalidParameterError(f"slider positions must be finite numbers, got {qq[~np.isfinite(qq)][0]}")
    beyond = ~SLIDER_BOUND.contains(qq)
    if np.any(beyond):
        SLIDER_BOUND.check(float(qq[beyond][0]))  # raises, naming the value and the limit
    return qq


@dataclass(frozen=True)
class FKPolynomial:
    """The eliminant (4.28) of the ankle thesis for one input: ``coefficients[k]`` multiplies ``Y1**k`` (Y1 in metres).

    Attributes
    ----------
    coefficients : ndarray, shape (9,)
        Ascending powers of Y1, defined up to a constant factor.
    roots : ndarray of complex, shape (8,)
        Its roots (m), sorted.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> p = fk_polynomial(load_ankle("table-4.1"), 1, [-67.0407e-3, -67.0407e-3])
    >>> p.coefficients.shape, p.roots.shape
    ((9,), (8,))
    """

    coefficients: NDArray
    roots: NDArray


_VARIANTS = {"thesis": THESIS, "x-first": X_FIRST}
_ELIMINANTS = {"dialytic": True, "reduced": False}


def _choice(table: dict, name: str, what: str):
    try:
        return table[name]
    except KeyError:
        raise InvalidParameterError(f"{what} must be one of {sorted(table)}, got {name!r}") from None


def _variant(name: str) -> int:
    return _choice(_VARIANTS, name, "elimination variant")


def _eliminant_method(name: str) -> bool:
    return _choice(_ELIMINANTS, name, "eliminant")


def fk_polynomial(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    q: ArrayLike,
    variant: str = "thesis",
    printed_typo: bool = False,
    eliminant: str = "dialytic",
) -> FKPolynomial:
    """The degree-8 polynomial in Y1 of eq. (4.28) and its roots, for one ``q = (q1, q2)`` in metres.

    ``variant="thesis"`` substitutes Z1, Z2 as in (4.11)-(4.12); ``"x-first"``
    substitutes X1, X2 instead (D8). ``printed_typo=True`` uses the "P9 P14"
    that (4.26) prints instead of "P8 P14", to show that it gives wrong roots (D1).
    ``eliminant="dialytic"`` expands det M2 (4.27); ``"reduced"`` computes the
    same polynomial by reducing (4.22) modulo (4.23)
    (:func:`rehabkit.core._polynomial_kernels.resultant_with_quadratic_into`). The
    polynomial is defined up to a constant factor.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
        Mode 2 uses the signs of (4.29)-(4.33).
    q : array_like, shape (2,)
        Slider positions (m). With ``variant="thesis"``, ``|q_i|`` below 1e-7 of the mean rod
        length is moved to that offset (deviation D8).
    variant : {"thesis", "x-first"}
        Which pair of coordinates the linear closure equations are solved for.
    printed_typo : bool
        Use the printed ``P9 P14`` term of (4.26) (deviation D1).
    eliminant : {"dialytic", "reduced"}
        How the degree-8 polynomial is computed.

    Returns
    -------
    FKPolynomial

    Raises
    ------
    InvalidParameterError
        An invalid mode, ``q`` that is not two finite numbers, or an unknown variant or eliminant.

    Examples
    --------
    Table 4.1, q1 = q2 = -67.0407 mm: the home root Y1 = 0 is there, and the printed typo of (4.26)
    loses it (D1):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> t, q = load_ankle("table-4.1"), [-67.0407e-3, -67.0407e-3]
    >>> round(float(np.min(np.abs(fk_polynomial(t, 1, q).roots))) * 1e3, 4)  # mm
    0.0
    >>> round(float(np.min(np.abs(fk_polynomial(t, 1, q, printed_typo=True).roots))) * 1e3, 4)
    0.9894
    """
    m = check_mode(geometry, mode)
    qq = _check_q(q).reshape(2)
    p, ell = _scaled_params(geometry)
    q1, q2 = qq / ell
    v = _variant(variant)
    if v == THESIS:
        q1 = q1 if abs(q1) >= ZERO_Q_OFFSET else ZERO_Q_OFFSET
        q2 = q2 if abs(q2) >= ZERO_Q_OFFSET else ZERO_Q_OFFSET
    poly = _eliminant(p, (q1, q2, m.sigma), (v, printed_typo, _eliminant_method(eliminant)))
    roots = np.empty(_DEGREE, dtype=np.complex128)
    poly_roots_aberth(poly, roots, 200, 1e-15)
    # back to metres: Y1 = ell * y, so the coefficient of y^k scales by ell^-k
    coefficients = poly * ell ** (-np.arange(_DEGREE + 1, dtype=float))
    return FKPolynomial(coefficients=coefficients, roots=np.sort_complex(roots * ell))


def angles_from_platform_points(points: ArrayLike, mode: OperatingMode | int) -> NDArray:
    """Platform angles ``(psi_x, psi_y, psi_z)`` (rad) from ``(..., 2, 3)`` points B1, B2.

    The thesis prints the angles of each solution (Tables 4.3, 4.5) but not how it extracts them;
    with ``m = (B1 + B2)/2`` and ``n = B2 - B1`` (unit):
    mode 1 (``R = R_y R_x``): ``psi_y = atan2(-n_z, n_x)``,
    ``psi_x = atan2(-m_y, m_x sin psi_y + m_z cos psi_y)``;
    mode 2 (``R = R_y R_z``): ``psi_y = atan2(m_x, m_z)``,
    ``psi_z = atan2(n_y, n_x cos psi_y - n_z sin psi_y)``. This reproduces Tables 4.3 and 4.5 up to
    the 360 deg wrap (``docs/deviations.md``, notes of the ankle).

    Parameters
    ----------
    points : array_like, shape (..., 2, 3)
        B1, B2 (m) of a pose of ``mode``.
    mode : OperatingMode or int

    Returns
    -------
    ndarray, shape (..., 3)
        The mode's locked angle is zero.

    Raises
    ------
    InvalidParameterError
        ``mode`` is not 1 or 2.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.kinematics import platform_points
    >>> g = load_ankle("prototype")
    >>> np.degrees(angles_from_platform_points(platform_points(g, np.radians([20.0, 10.0, 0.0])), 1)).round(9).tolist()
    [20.0, 10.0, 0.0]
    >>> np.degrees(angles_from_platform_points(platform_points(g, np.radians([0.0, 10.0, -5.0])), 2)).round(9).tolist()
    [0.0, 10.0, -5.0]
    """
    pts = np.asarray(points, dtype=float)
    mid = 0.5 * (pts[..., 0, :] + pts[..., 1, :])
    n = pts[..., 1, :] - pts[..., 0, :]
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    out = np.zeros(pts.shape[:-2] + (3,))
    if OperatingMode.parse(mode) is OperatingMode.MODE_1:
        psi_y = np.arctan2(-n[..., 2], n[..., 0])
        out[..., 1] = psi_y
        out[..., 0] = np.arctan2(-mid[..., 1], mid[..., 0] * np.sin(psi_y) + mid[..., 2] * np.cos(psi_y))
    else:
        psi_y = np.arctan2(mid[..., 0], mid[..., 2])
        out[..., 1] = psi_y
        out[..., 2] = np.arctan2(n[..., 1], n[..., 0] * np.cos(psi_y) - n[..., 2] * np.sin(psi_y))
    return out


DET_A_ZERO_TOLERANCE = 1e-9
"""A solution lies on the type-2 singular surface when |det A| is below this fraction of ``e13 e23 c``.

That is the scale of :mod:`.singularity`. The mode-2 home of the symmetric design is singular
analytically and evaluates to 1e-17 of the scale; in mode 2 of the prototype the fraction grows by
4e-3 per degree away from the singular curve, so this band is 4e-9 rad wide.
"""

SAME_POSE_TOLERANCE = 1e-5
"""Two working candidates whose angles differ by less than this (rad, in every angle) are one pose.

The two branches meet on the type-2 singular curve, and the elimination leaves a double root there
split by about 1e-8 rad. 1e-5 rad (2 arc seconds) is a sixth of the rotation one encoder count
(1/150 mm) gives at the prototype's stiffest lever (0.11 m/rad). The same margin is allowed at the
edges of the range of motion.
"""

LOCKED_PSI_Y_TOLERANCE = 1e-6
"""With psi_y locked (mode 2 as built), a candidate keeps the lock when |psi_y| is below this (rad).

That is 100 times the forward solver's error at the singular home (1e-8 rad). The pose across the
singular curve from a locked pose differs from it along the uncontrolled direction psi_y' : psi_z' =
a c : K (deviation D10, :func:`~rehabkit.mechanisms.ankle.singularity.uncontrolled_motion`); if it
passed the lock too it would lie within sqrt(1 + (K / a c)^2) x 1e-6 rad of the locked pose
(3.4e-6 rad for the prototype, 1.9e-6 for Table 4.1), below SAME_POSE_TOLERANCE: the same pose.
"""


@dataclass(frozen=True)
class AssemblyBranch:
    """The discrete invariants of one real solution: what changes only through a singularity.

    Attributes
    ----------
    leg_signs : tuple of int
        ``sign(u_iz)`` for legs 1 and 2, with ``u_iz = (Z_i - q_i) / d_i`` the
        cosine of rod i to its guide: +1 when carriage i is behind its
        platform point (the minus branch of (4.48), deviation D2, the way the
        robot is built), -1 in front. It changes only where a rod is
        perpendicular to its guide, a type-1 singularity (``det B = 0``).
    det_a_sign : int
        Sign of ``det A`` of the input-output equation (4.44) at this solution
        (its aspect: the side of the type-2 singular surface ``det A = 0``),
        0 when ``|det A| <= DET_A_ZERO_TOLERANCE e13 e23 c``.
    det_a : float
        ``det A`` (m^3).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> g = load_ankle("prototype")
    >>> branch = assembly_branch(g, 1, solve_inverse_kinematics(g, 1, [0.0, 0.0, 0.0]), g.home_points)
    >>> branch.leg_signs, branch.det_a_sign, round(branch.det_a * 1e9, 2)  # det A in mm^3
    ((1, 1), 1, 1487831.64)
    """

    leg_signs: tuple[int, int]
    det_a_sign: int
    det_a: float


@dataclass(frozen=True)
class AssemblyMode:
    """One real solution of the forward displacement problem (SI).

    Attributes
    ----------
    points : ndarray, shape (2, 3)
        B1, B2 (m).
    angles : ndarray, shape (3,)
        ``(psi_x, psi_y, psi_z)`` (rad), :func:`angles_from_platform_points`.
    residual : float
        Largest closure residual (m^2).
    branch : AssemblyBranch or None
        Its invariants (None if built without a geometry).

    Examples
    --------
    The four real solutions of Table 4.3 (Table 4.1 geometry, q1 = q2 = -67.0407 mm, mode 1); only
    home is on the working sheet:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> solutions = solve_forward_displacement(load_ankle("table-4.1"), 1, [-67.0407e-3, -67.0407e-3])
    >>> [(np.degrees(a.angles).round(4) + 0.0).tolist() for a in solutions.assembly_modes]
    [[141.6803, -180.0, 0.0], [-127.1822, 0.0, 0.0], [0.0, 0.0, 0.0], [-14.4981, -180.0, 0.0]]
    >>> [a.is_working_mode for a in solutions.assembly_modes]
    [False, False, True, False]
    """

    points: NDArray  # (2, 3): B1, B2
    angles: NDArray  # (3,): psi_x, psi_y, psi_z
    residual: float  # max |closure residual| in m^2
    branch: AssemblyBranch | None = None  # its invariants (None if built without a geometry)

    @property
    def is_working_mode(self) -> bool:
        """On the working sheet of the central joint (Table 4.3 #1 / 4.5 #3 family): |angles| < 90 deg.

        The RR joint at O is built as a universal joint (Table 5.1 lists three),
        whose cross cannot bend a right angle, so the built robot keeps both of
        its angles within (-90, 90) deg. This is one condition of :func:`decide_working_mode`,
        which decides the working label.
        """
        return bool(np.all(np.abs(self.angles) < math.pi / 2))


@dataclass(frozen=True)
class WorkingDecision:
    """Which real solution is the working one, and whether the actuator positions decide it.

    Attributes
    ----------
    working : AssemblyMode or None
        The working assembly mode; None when no solution is in the working
        branch or when two distinct ones are (``ambiguous``).
    candidates : tuple of AssemblyMode
        The distinct poses of the working branch that remained when the
        decision was made (one per pose; solutions within
        :data:`SAME_POSE_TOLERANCE` of each other are one pose).
    ambiguous : bool
        True when two or more distinct candidates remain: the robot may be in
        either for these actuator positions.
    reason : str
        How it was decided: ``"unique"`` (one pose in the working branch),
        ``"range of motion"`` (only one candidate within the geometry's range),
        ``"psi_y lock"`` (only one keeps psi_y = 0), ``"reference"`` (nearest
        the given previous pose), ``"ambiguous"`` or ``"none"`` (no candidate).

    Examples
    --------
    The pair of the defect report in ``docs/ankle-kinematics.md``: mode 2 of the prototype, psi_y
    free, two poses for the same q, mirror images across the singular curve:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> solutions = solve_forward_displacement(load_ankle("prototype"), 2, [-32.50401e-3, 17.61777e-3])
    >>> decision = solutions.working_decision()
    >>> decision.working, decision.ambiguous, decision.reason
    (None, True, 'ambiguous')
    >>> [np.degrees(c.angles).round(2).tolist() for c in decision.candidates]
    [[0.0, -13.55, -3.37], [0.0, -11.83, 2.31]]
    >>> [decision.undecided_between(a) for a in decision.candidates]
    [True, True]
    """

    working: AssemblyMode | None
    candidates: tuple[AssemblyMode, ...]
    ambiguous: bool
    reason: str

    def undecided_between(self, mode: AssemblyMode) -> bool:
        """True when ``mode`` is one of the poses the actuator positions cannot tell apart (``ambiguous``)."""
        return self.ambiguous and any(mode is c for c in self.candidates)


@dataclass(frozen=True)
class FKSolutions:
    """All solutions of the forward displacement for one ``q``.

    ``solutions`` is ``(n, 5)`` complex: ``X1, X2, Y1, Z1, Z2`` in metres, in
    the order of the polynomial's roots (n = 8 unless the leading coefficient
    vanishes). ``assembly_modes`` lists the real ones. ``geometry`` is the
    robot they were solved for (its range of motion and home aspect enter
    :func:`decide_working_mode`).

    Attributes
    ----------
    q : ndarray, shape (2,)
        The input (m).
    mode : OperatingMode
    solutions : ndarray of complex, shape (n, 5)
        ``X1, X2, Y1, Z1, Z2`` (m).
    residuals : ndarray, shape (n,)
        Largest closure residual of each (m^2).
    assembly_modes : tuple of AssemblyMode
        The real solutions.
    geometry : AnkleGeometry or None

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> solutions = solve_forward_displacement(load_ankle("table-4.1"), 1, [-67.0407e-3, -67.0407e-3])
    >>> solutions.solutions.shape, len(solutions.assembly_modes)
    ((8, 5), 4)
    >>> (np.degrees(solutions.working_mode().angles).round(4) + 0.0).tolist()  # home, q rounded to 0.1 um
    [0.0, 0.0, 0.0]
    """

    q: NDArray
    mode: OperatingMode
    solutions: NDArray
    residuals: NDArray
    assembly_modes: tuple[AssemblyMode, ...]
    geometry: AnkleGeometry | None = field(default=None, repr=False, compare=False)

    def working_mode(self, reference: ArrayLike | None = None, *, lock_psi_y: bool = False) -> AssemblyMode | None:
        """The working assembly mode, or None when there is none or the positions do not decide it.

        Parameters
        ----------
        reference : array_like, optional
            A previous pose ``(psi_x, psi_y, psi_z)`` (rad). When given, the
            working-branch candidate nearest it is returned (continuity, as
            the real-time solver uses it).
        lock_psi_y : bool
            Mode 2 as built, psi_y locked (thesis §5.4).

        Returns
        -------
        AssemblyMode or None
            ``decide_working_mode(self, reference, lock_psi_y).working``; see
            :func:`decide_working_mode` for the criterion.
        """
        return decide_working_mode(self, reference, lock_psi_y=lock_psi_y).working

    def working_decision(self, reference: ArrayLike | None = None, *, lock_psi_y: bool = False) -> WorkingDecision:
        """The full :class:`WorkingDecision` (candidates, ambiguity, reason); see :func:`decide_working_mode`.

        Parameters
        ----------
        reference : array_like, optional
            A previous pose ``(psi_x, psi_y, psi_z)`` (rad).
        lock_psi_y : bool
            Mode 2 as built, psi_y locked (thesis §5.4).

        Returns
        -------
        WorkingDecision
        """
        return decide_working_mode(self, reference, lock_psi_y=lock_psi_y)


def _points_from_solution(sol: NDArray, sigma: float) -> NDArray:
    x1, x2, y, z1, z2 = sol
    return np.array([[x1, y, z1], [x2, sigma * y, z2]])


def _det_a_scale(geometry: AnkleGeometry) -> float:
    return geometry.e13 * geometry.e23 * geometry.c


def _det_a(geometry: AnkleGeometry, mode: OperatingMode, points: NDArray, q: NDArray) -> float:
    """``det A`` of (4.44) from the platform points and slider positions (m^3).

    A's rows are ``[(B_i x u_i)^T, u_i^T]`` for the rods (i = 1, 2),
    ``[(s x c j)^T, s^T]`` for $mod and ``[0, I]`` for the three rows that fix
    O, so ``det A`` is the determinant of the 3x3 block of moment rows. The
    rods are the solution's own, ``u_i = (B_i - A_i) / d_i``, whichever branch
    its legs are in.
    """
    rods = points - geometry.guide_points(q)
    u = rods / geometry.rod_lengths[:, None]
    s = points[1] - points[0] if mode is OperatingMode.MODE_1 else points[0] + points[1]
    s = s / np.linalg.norm(s)
    block = np.array([np.cross(points[0], u[0]), np.cross(points[1], u[1]), geometry.c * np.cross(s, [0.0, 1.0, 0.0])])
    return float(np.linalg.det(block))


def _sign(value: float, zero: float) -> int:
    return 0 if abs(value) <= zero else (1 if value > 0 else -1)


def assembly_branch(
    geometry: AnkleGeometry, mode: OperatingMode | int, q: ArrayLike, points: ArrayLike
) -> AssemblyBranch:
    """The branch invariants of one configuration: leg signs and the aspect (sign of det A).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    q : array_like
        Slider positions ``(q1, q2)`` (m).
    points : array_like
        ``(2, 3)`` platform points B1, B2 (m) of a solution of the closure
        equations (4.4)-(4.8) / (4.29)-(4.33) for ``q``.

    Returns
    -------
    AssemblyBranch
        ``sign(Z_i - q_i)`` per leg (type-1 invariant) and the sign of
        ``det A`` of (4.44) (type-2 invariant).

    Raises
    ------
    InvalidParameterError
        ``mode`` is not 1 or 2.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> g = load_ankle("prototype")
    >>> assembly_branch(g, 1, solve_inverse_kinematics(g, 1, [0.0, 0.0, 0.0]), g.home_points).leg_signs
    (1, 1)
    """
    m = OperatingMode.parse(mode)
    qq = np.asarray(q, dtype=float).reshape(2)
    pts = np.asarray(points, dtype=float).reshape(2, 3)
    det = _det_a(geometry, m, pts, qq)
    legs = tuple(1 if dz > 0 else -1 for dz in pts[:, 2] - qq)
    return AssemblyBranch(leg_signs=legs, det_a_sign=_sign(det, DET_A_ZERO_TOLERANCE * _det_a_scale(geometry)),
                          det_a=det)  # fmt: skip


def home_aspects(geometry: AnkleGeometry, mode: OperatingMode | int) -> tuple[int, ...]:
    """The signs of ``det A`` of the aspects that adjoin the home pose.

    ``(sign det A(home),)`` when home is not type-2 singular (mode 1); both
    ``(-1, 1)`` when it is (mode 2 of a symmetric design, det A = 0 at home,
    deviation D10): the singular curve passes through home, and the robot
    leaves home into either side without crossing it.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int

    Returns
    -------
    tuple of int

    Raises
    ------
    InvalidParameterError
        An invalid mode, or mode 2 on a platform with e13 != e23.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> home_aspects(g, 1), home_aspects(g, 2)
    ((1,), (-1, 1))
    """
    m = check_mode(geometry, mode)
    home = geometry.home_points
    radicand = geometry.rod_lengths**2 - (home[:, 0] - geometry.guide_x) ** 2 - geometry.c**2
    q_home = home[:, 2] - np.sqrt(radicand)
    sign = _sign(_det_a(geometry, m, home, q_home), DET_A_ZERO_TOLERANCE * _det_a_scale(geometry))
    return (-1, 1) if sign == 0 else (sign,)


def _in_working_branch(a: AssemblyMode, aspects: tuple[int, ...]) -> bool:
    if not a.is_working_mode:
        return False
    if a.branch is None:  # built without a geometry: the sheet is all that can be checked
        return True
    return a.branch.leg_signs == (1, 1) and (a.branch.det_a_sign == 0 or a.branch.det_a_sign in aspects)


def _same_pose(a: AssemblyMode, b: AssemblyMode) -> bool:
    return float(np.max(np.abs(a.angles - b.angles))) <= SAME_POSE_TOLERANCE


def _distinct_poses(modes: list[AssemblyMode], lock_psi_y: bool = False) -> list[AssemblyMode]:
    """One representative per pose, in the order of first appearance.

    The representative is the member nearest home, or with the psi_y lock the one nearest psi_y = 0.
    """
    groups: list[list[AssemblyMode]] = []
    for a in modes:
        for grp in groups:
            if any(_same_pose(a, b) for b in grp):
                grp.append(a)
                break
        else:
            groups.append([a])
    if lock_psi_y:
        return [min(grp, key=lambda a: abs(float(a.angles[1]))) for grp in groups]
    return [min(grp, key=lambda a: float(np.linalg.norm(a.angles))) for grp in groups]


def _within_range(geometry: AnkleGeometry, a: AssemblyMode) -> bool:
    rom = geometry.range_of_motion
    return bool(np.all((a.angles >= rom.lower - SAME_POSE_TOLERANCE) & (a.angles <= rom.upper + SAME_POSE_TOLERANCE)))


def decide_working_mode(
    solutions: FKSolutions, reference: ArrayLike | None = None, *, lock_psi_y: bool = False
) -> WorkingDecision:
    """Which real solution the built robot is in, from the actuator positions alone where they decide it.

    The working branch is the set of configurations the built robot reaches
    from home without crossing a singularity. A real solution belongs to it
    when

    1. both legs are in the built branch, ``Z_i - q_i > 0`` (the minus branch
       of (4.48), D2): ``sign(u_iz)`` changes only through a type-1
       singularity;
    2. both angles of the central universal joint are within (-90, 90) deg
       (:attr:`AssemblyMode.is_working_mode`);
    3. its aspect adjoins home: ``sign det A`` equals the home's, or is either
       sign when ``det A(home) = 0`` (:func:`home_aspects`). In mode 1 det A
       keeps the home's sign over the whole range of motion, so this removes
       the solutions across a type-2 singularity. In mode 2 the singular
       curve passes through home (D10) and both sides are working.

    With ``lock_psi_y`` (mode 2 as built, thesis §5.4) a candidate must also
    keep ``|psi_y| <= LOCKED_PSI_Y_TOLERANCE``.

    Then, with solutions within :data:`SAME_POSE_TOLERANCE` counted as one pose:

    * one pose left: it is the working one (``"unique"``, or ``"psi_y lock"``
      when the lock removed the others);
    * with a ``reference`` (a previous pose): the candidate nearest it
      (``"reference"``);
    * several: if exactly one lies within the geometry's range of motion, it
      (``"range of motion"``); otherwise the positions do not decide it:
      ``working`` is None, ``ambiguous`` is True and ``candidates`` lists the
      poses (those within the range, or all if none is).

    In mode 2 without the lock the last case is the rule, not the exception:
    the actuation map folds along the singular curve, so each q has one pose
    on either side of it (mirror images along the uncontrolled direction
    ``psi_y' : psi_z' = a c : K``, deviation D10) and both lie in the range of
    motion except near its corners (docs ``ankle-kinematics.md``).

    Parameters
    ----------
    solutions : FKSolutions
        The output of :func:`solve_forward_displacement`.
    reference : array_like, optional
        A previous pose ``(psi_x, psi_y, psi_z)`` (rad).
    lock_psi_y : bool
        Mode 2 as built, with psi_y locked.

    Returns
    -------
    WorkingDecision

    Raises
    ------
    InvalidParameterError
        ``lock_psi_y`` in mode 1.

    Examples
    --------
    Mode 2 as built: with psi_y locked the positions decide the pose, and a previous pose decides
    between the two mirror poses of the unlocked robot:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> g = load_ankle("prototype")
    >>> locked = solve_forward_displacement(g, 2, solve_inverse_kinematics(g, 2, np.radians([0.0, 0.0, 10.0])))
    >>> decision = decide_working_mode(locked, lock_psi_y=True)
    >>> decision.reason, (np.degrees(decision.working.angles).round(6) + 0.0).tolist()
    ('psi_y lock', [0.0, 0.0, 10.0])
    >>> free = solve_forward_displacement(g, 2, [-32.50401e-3, 17.61777e-3])
    >>> decision = decide_working_mode(free, reference=np.radians([0.0, -13.0, -3.0]))
    >>> decision.reason, np.degrees(decision.working.angles).round(2).tolist()
    ('reference', [0.0, -13.55, -3.37])
    """
    mode = solutions.mode
    if lock_psi_y and mode is not OperatingMode.MODE_2:
        raise InvalidParameterError("the psi_y lock belongs to mode 2 (the built robot's inversion/eversion mode)")
    geometry = solutions.geometry
    aspects = home_aspects(geometry, mode) if geometry is not None else (-1, 1)
    branch = [a for a in solutions.assembly_modes if _in_working_branch(a, aspects)]
    reason = "unique"
    if lock_psi_y:
        kept = [a for a in branch if abs(a.angles[1]) <= LOCKED_PSI_Y_TOLERANCE]
        if len(_distinct_poses(kept)) < len(_distinct_poses(branch)):
            reason = "psi_y lock"
        branch = kept
    poses = _distinct_poses(branch, lock_psi_y)
    if not poses:
        return WorkingDecision(None, (), False, "none")
    if reference is not None:
        ref = np.asarray(reference, dtype=float).reshape(3)
        best = min(branch, key=lambda a: float(np.linalg.norm(a.angles - ref)))
        return WorkingDecision(best, tuple(poses), False, "reference" if len(poses) > 1 else reason)
    if len(poses) == 1:
        return WorkingDecision(poses[0], tuple(poses), False, reason)
    if geometry is not None:
        inside = [a for a in poses if _within_range(geometry, a)]
        if len(inside) == 1:
            return WorkingDecision(inside[0], tuple(poses), False, "range of motion")
        if inside:
            poses = inside
    return WorkingDecision(None, tuple(poses), True, "ambiguous")


def _assemble(geometry, mode, qq, sols, resid, count) -> FKSolutions:
    """The solutions of one input (SI) with its real assembly modes and their branches."""
    s, r = sols[:count], resid[:count]
    ell = geometry.characteristic_length
    modes = []
    for k in range(count):
        if np.max(np.abs(s[k].imag)) <= REAL_TOLERANCE * ell:
            pts = _points_from_solution(s[k].real, mode.sigma)
            modes.append(AssemblyMode(points=pts, angles=angles_from_platform_points(pts, mode), residual=float(r[k]),
                                      branch=assembly_branch(geometry, mode, qq, pts)))  # fmt: skip
    return FKSolutions(q=qq.copy(), mode=mode, solutions=s, residuals=r, assembly_modes=tuple(modes), geometry=geometry)


def solve_forward_displacement(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    q: ArrayLike,
    variant: str = "x-first",
    refine_steps: int = 20,
    printed_typo: bool = False,
    eliminant: str = "dialytic",
) -> FKSolutions:
    """All eight solutions of the forward displacement for ``q = (q1, q2)`` (m), thesis §4.2.1.

    ``variant="thesis"`` is the elimination exactly as printed (Z substituted,
    spurious factors of q1, q2); the default ``"x-first"`` is the same dialytic
    elimination with X substituted, which keeps its precision when a slider
    passes q_i = 0 (D8). ``refine_steps`` Newton steps on the closure equations
    polish each solution (at most; they stop at REFINE_TOLERANCE).
    ``eliminant`` is ``"dialytic"`` (det M2 of (4.27), the thesis's) or
    ``"reduced"`` (the same polynomial, see :func:`fk_polynomial`).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    q : array_like, shape (2,)
        Slider positions (m).
    variant : {"x-first", "thesis"}
    refine_steps : int
        Most Newton steps per solution.
    printed_typo : bool
        Eliminate with the printed ``P9 P14`` term of (4.26) (deviation D1).
    eliminant : {"dialytic", "reduced"}

    Returns
    -------
    FKSolutions

    Raises
    ------
    InvalidParameterError
        An invalid mode, ``q`` that is not two finite numbers, or an unknown variant or eliminant.

    Examples
    --------
    Table 4.2/4.3: four real solutions of eight, for q1 = q2 = -67.0407 mm on the Table 4.1 geometry:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> solutions = solve_forward_displacement(load_ankle("table-4.1"), 1, [-67.0407e-3, -67.0407e-3])
    >>> sorted(round(float(a.points[0, 1]) * 1e3, 4) + 0.0 for a in solutions.assembly_modes)  # Y1 (mm)
    [-53.6978, 0.0, 21.6808, 68.9978]
    """
    m = check_mode(geometry, mode)
    qq = _check_q(q).reshape(2)
    sols, resid, counts = _solve_scaled(geometry, m, qq[None, :], variant, printed_typo, eliminant, refine_steps,
                                        continuation=False)  # fmt: skip
    return _assemble(geometry, m, qq, sols[0], resid[0], int(counts[0]))


def _solve_scaled(geometry, mode, q, variant, printed_typo, eliminant, refine_steps, continuation):
    """Run the compiled solver on ``q`` (n, 2) in metres; solutions (m) and residuals (m^2) back in SI."""
    p, ell = _scaled_params(geometry)
    n = q.shape[0]
    sols = np.zeros((n, _DEGREE, 5), dtype=np.complex128)
    resid = np.zeros((n, _DEGREE))
    counts = np.zeros(n, dtype=np.int64)
    order = _snake_order(q) if continuation else np.arange(n, dtype=np.int64)
    method = (_variant(variant), printed_typo, _eliminant_method(eliminant), refine_steps)
    _solve_batch(p, q / ell, mode.sigma, method, continuation, (sols, resid, counts, order))
    sols *= ell  # in place: a second array of 640 bytes per input would cost more than the scaling
    resid *= ell**2
    return sols, resid, counts


def _snake_order(q: NDArray) -> NDArray:
    """An order of the inputs in which consecutive ones are close: rows of q1, alternating along q2."""
    n = q.shape[0]
    if n < 3:
        return np.arange(n, dtype=np.int64)
    rows = max(1, int(np.sqrt(n) / 2))
    span = np.ptp(q[:, 0]) or 1.0
    row = np.minimum(((q[:, 0] - q[:, 0].min()) / span * rows).astype(np.int64), rows - 1)
    along = (q[:, 1] - q[:, 1].min()) / ((np.ptp(q[:, 1]) or 1.0) * (1.0 + 1e-9))  # in [0, 1)
    along = np.where(row % 2 == 0, along, 1.0 - 1e-12 - along)
    return np.argsort(row + along).astype(np.int64)  # one sort on a single key: row, then along


def solve_forward_displacement_batch(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    q: ArrayLike,
    variant: str = "x-first",
    refine_steps: int = 20,
    continuation: bool = True,
    eliminant: str = "reduced",
) -> tuple[NDArray, NDArray, NDArray]:
    """All solutions for a batch ``q`` of shape ``(n, 2)`` (m), in one compiled loop.

    Returns ``(solutions, residuals, counts)``: ``(n, 8, 5)`` complex
    ``X1, X2, Y1, Z1, Z2`` in metres, ``(n, 8)`` max closure residuals in m^2
    and ``(n,)`` number of roots found per input (8 unless the eliminant's
    degree drops; unused rows are zero).

    With ``continuation`` the inputs are visited in an order where consecutive
    ones are close, and each input's root finder starts from its
    predecessor's roots; the solutions are the same as from a cold start (a
    test holds them together) and come in the input order. The eliminant is
    computed by the reduction of (4.22) modulo (4.23) unless
    ``eliminant="dialytic"``; it is the same polynomial as det M2.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    q : array_like, shape (n, 2)
        Slider positions (m).
    variant : {"x-first", "thesis"}
    refine_steps : int
        Most Newton steps per solution.
    continuation : bool
        Start each input's root finder from a neighbour's roots.
    eliminant : {"reduced", "dialytic"}

    Returns
    -------
    solutions : ndarray of complex, shape (n, 8, 5)
    residuals : ndarray, shape (n, 8)
    counts : ndarray of int, shape (n,)

    Raises
    ------
    InvalidParameterError
        An invalid mode, ``q`` that is not pairs of finite numbers, or an unknown variant or eliminant.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle import solve_inverse_kinematics
    >>> g = load_ankle("prototype")
    >>> q = solve_inverse_kinematics(g, 1, np.radians([[0.0, 0.0, 0.0], [20.0, 10.0, 0.0]]))
    >>> solutions, residuals, counts = solve_forward_displacement_batch(g, 1, q)
    >>> solutions.shape, counts.tolist(), bool(residuals.max() < 1e-12)
    ((2, 8, 5), [8, 8], True)
    """
    m = check_mode(geometry, mode)
    qq = np.ascontiguousarray(_check_q(q).reshape(-1, 2))
    sols, resid, counts = _solve_scaled(geometry, m, qq, variant, False, eliminant, refine_steps, continuation)
    return sols, resid, counts
