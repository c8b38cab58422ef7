"""Joint reaction forces of the ankle robot by stacked Newton-Euler equations (thesis §4.6-4.7).

Five bodies (Fig. 4.9): carriages 1 and 2, rods 3 and 4, platform 5. The
unknowns are the seven joint forces of the thesis,
``F = [0F1, 0F2, 1F3, 2F4, 3F5, 4F5, 0F5]`` (iFj: the force body i exerts on
body j), plus the couple ``tau_c`` that the RR joint at O transmits about
``n = j x s / |j x s|``, the direction perpendicular to both of its axes
(deviation D16: without it the system is inconsistent at every pose with
psi_y != 0). The 24 equations are assembled in code, eqs. (4.72)-(4.79) for
statics and (4.83)-(4.90) for dynamics (with gravity, D17):

* carriage i: ``0Fi - iF(i+2) + W_i = m_i a_i``;
* rod: ``F_U - F_S + W = m a_G`` and, about its centre of gravity,
  ``(A - G) x F_U - (B - G) x F_S = I_G alpha + omega x I_G omega``
  (the lever arm is ``B - A``, D18);
* platform: ``3F5 + 4F5 + 0F5 + F_P + W5 = m5 a_G5`` and, about the fixed
  point O, ``B1 x 3F5 + B2 x 4F5 + tau_c n + M_P + G5 x W5 = I_O alpha + omega x I_O omega``.

Each rod's moment about its own axis is 0 = 0 (the rod may spin), so the 24
equations have rank 22; they are solved by least squares and the residual is
reported. Forces are in N, torques in N m, lengths in m, angles in rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.core.rotations import rotation_from_angles, skew
from rehabkit.errors import InvalidParameterError, SingularConfigurationError
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_locked_pose, check_mode, check_pose
from rehabkit.mechanisms.ankle.kinematics import ROTATION_ORDER, platform_points, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.velocity import second_rr_axis

if TYPE_CHECKING:  # dynamics imports this module
    from rehabkit.mechanisms.ankle.dynamics import LinkMotion

__all__ = [
    "GRAVITY",
    "LEG_LOAD",
    "PASSIVE_TORQUE_COEFFICIENTS",
    "passive_ankle_torque",
    "AnkleLoads",
    "AnkleMassModel",
    "MASSLESS",
    "PROTOTYPE_MASSES",
    "JointForces",
    "solve_joint_forces",
    "LOAD_BOUNDS",
    "MASS_BOUNDS",
]

LOAD_BOUNDS: dict[str, Bound] = {
    "leg_load": Bound("leg load", "N", 0.0, 5000.0),
    "gravity": Bound("gravity", "m/s^2", 0.0, 100.0),
}
"""The magnitudes of :class:`AnkleLoads` (SI): ``leg_load`` |F_P| in [0, 5000] N, ``gravity`` |g| in [0, 100] m/s^2.

The leg of an adult weighs about 157 N (:data:`LEG_LOAD`); a whole body of 150 kg standing on the platform with a
dynamic factor of 3 is 4400 N, so 5000 N bounds any load the device is for. Gravity is at most ten times the
Earth's (a test rig's acceleration, not a planet's surface).
"""

MASS_BOUNDS: dict[str, Bound] = {
    "carriage_mass": Bound("carriage_mass", "kg", 0.0, 10.0),
    "rod_mass": Bound("rod_mass", "kg", 0.0, 10.0),
    "platform_mass": Bound("platform_mass", "kg", 0.0, 10.0),
    "rod_transverse_inertia": Bound("rod_transverse_inertia", "kg m^2", 0.0, 10.0),
    "rod_cog_fraction": Bound("rod_cog_fraction", "", 0.0, 1.0),
    "platform_cog": Bound("platform_cog coordinate", "m", -2.0, 2.0),
    "platform_inertia": Bound("platform_inertia principal moment", "kg m^2", 0.0, 10.0),
}
"""The fields of :class:`AnkleMassModel` (SI): masses in [0, 10] kg, inertias (the rod's transverse one and each
principal moment of the platform's) in [0, 10] kg m^2, ``rod_cog_fraction`` in [0, 1], each coordinate of the
platform's centre of gravity in [-2, 2] m.

The prototype's parts weigh 5 g to 345 g; 10 kg is thirty times the heaviest. 10 kg m^2 is a 10 kg bar of 3.5 m
turning about its middle, beyond any link of an ankle device of at most 2 m (the length bound of the geometry),
and 2 m is that length bound.
"""

GRAVITY = np.array([0.0, -9.81, 0.0])
"""g = [0, -9.81, 0] m/s^2 (thesis §4.6: Y is up along the post)."""

LEG_LOAD = np.array([0.0, -157.0, 0.0])
"""F_P, the weight of an average leg (Plagenhoef et al. 1983), along -Y through O (N), thesis §4.6."""

PASSIVE_TORQUE_COEFFICIENTS = (4.2614e-6, -6.4331e-4, 0.0212, -0.4632, 4.9973)
"""M_P(psi_x) of eq. (4.79)/(6.31), psi_x in degrees, N m: 4th-order fit of Andrade et al. 2016, highest power first."""


def passive_ankle_torque(psi_x: ArrayLike) -> NDArray:
    """Passive ankle flexion/extension torque M_P (N m) at ``psi_x`` (rad), eq. (6.31).

    The polynomial takes degrees (the thesis does not give the unit of psi_x; only degrees give the
    30-65 N m scale of Fig. 4.11 and the 315 N / 70 N forces the thesis reports).

    Parameters
    ----------
    psi_x : array_like
        Flexion (+) / extension (-) angle (rad).

    Returns
    -------
    ndarray
        M_P (N m), positive about +X.

    Examples
    --------
    >>> passive_ankle_torque(np.radians([-30.0, 0.0, 46.0])).round(3).tolist()
    [58.794, 4.997, -14.988]
    """
    return np.polyval(PASSIVE_TORQUE_COEFFICIENTS, np.degrees(np.asarray(psi_x, dtype=float)))


@dataclass(frozen=True)
class AnkleLoads:
    """External loads on the platform.

    Parameters
    ----------
    leg_load : ndarray, shape (3,)
        F_P through O (N), :data:`LEG_LOAD` by default.
    passive_torque : bool
        Apply the passive ankle torque M_P(psi_x), eq. (4.79).
    passive_axis : {"global-x", "flexion-axis"}
        The thesis applies M_P about the global X axis even when psi_y != 0 (eq. (4.79),
        ``"global-x"``, the default); ``"flexion-axis"`` applies it about the rotated flexion axis
        ``R_y x``.
    gravity : ndarray, shape (3,)
        m/s^2, :data:`GRAVITY` by default; zero removes the weights (D17).

    Raises
    ------
    InvalidParameterError
        A load or gravity that is not a finite 3-vector or whose magnitude is beyond :data:`LOAD_BOUNDS`,
        or an unknown ``passive_axis``.

    Examples
    --------
    >>> loads = AnkleLoads()
    >>> loads.leg_load.tolist(), loads.passive_axis, loads.gravity.tolist()
    ([0.0, -157.0, 0.0], 'global-x', [0.0, -9.81, 0.0])
    """

    leg_load: NDArray = field(default_factory=lambda: LEG_LOAD.copy())
    passive_torque: bool = True
    passive_axis: Literal["global-x", "flexion-axis"] = "global-x"
    gravity: NDArray = field(default_factory=lambda: GRAVITY.copy())

    def __post_init__(self) -> None:
        for key in ("leg_load", "gravity"):
            try:
                v = np.asarray(getattr(self, key), dtype=float)
            except (TypeError, ValueError):
                raise InvalidParameterError(f"{key} must be a finite 3-vector, got {getattr(self, key)!r}") from None
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise InvalidParameterError(f"{key} must be a finite 3-vector, got {getattr(self, key)!r}")
            largest = float(np.max(np.abs(v)))  # |v| <= sqrt(3) largest: bounded first, so the norm cannot overflow
            magnitude = largest if largest > LOAD_BOUNDS[key].upper else float(np.linalg.norm(v))
            LOAD_BOUNDS[key].check(magnitude, f"{LOAD_BOUNDS[key].name} magnitude")
            object.__setattr__(self, key, v)
        if self.passive_axis not in ("global-x", "flexion-axis"):
            raise InvalidParameterError(f"passive_axis must be 'global-x' or 'flexion-axis', got {self.passive_axis!r}")


def _inertia_ok(name: str, tensor: NDArray) -> NDArray:
    t = np.asarray(tensor, dtype=float)
    if t.shape != (3, 3) or not np.all(np.isfinite(t)):
        raise InvalidParameterError(f"inertia {name} must be a finite symmetric 3x3 matrix")
    if np.max(np.abs(t)) > MASS_BOUNDS["platform_inertia"].upper:  # before any arithmetic on it (no overflow)
        MASS_BOUNDS["platform_inertia"].check(float(np.max(np.abs(t))), f"{name} entry")
    if not np.allclose(t, t.T, atol=1e-12):
        raise InvalidParameterError(f"inertia {name} must be a finite symmetric 3x3 matrix")
    eig = np.linalg.eigvalsh(t)
    MASS_BOUNDS["platform_inertia"].check(float(eig.max()), f"{name} principal moment")
    if eig.min() < -1e-15 or (eig.sum() > 0 and 2 * eig.max() > eig.sum() * (1 + 1e-9)):
        raise InvalidParameterError(f"inertia {name} is not physical: principal moments {eig} (kg m^2)")
    return t


@dataclass(frozen=True)
class AnkleMassModel:
    """Masses and inertias of the five bodies (SI).

    Inertia tensors are about the centres of gravity, in body coordinates; rods are slender along
    their axis (the axial component is ignored).

    Parameters
    ----------
    carriage_mass : float
        Each carriage (kg).
    rod_mass : float
        Each rod (kg).
    rod_cog_fraction : float
        l_G / d, the centre of gravity of each rod from its U joint, in [0, 1].
    rod_transverse_inertia : float
        Each rod's moment of inertia about a transverse axis through its centre of gravity (kg m^2).
    platform_mass : float
        kg.
    platform_cog : ndarray, shape (3,)
        G5 in platform coordinates (the frame that coincides with the global one at home), m.
    platform_inertia : ndarray, shape (3, 3)
        About G5, symmetric and physical (kg m^2).
    name : str
        A label.

    Raises
    ------
    InvalidParameterError
        A mass, inertia, fraction or coordinate that is not finite or beyond :data:`MASS_BOUNDS`, or an
        inertia tensor that is not symmetric or violates the triangle inequality of principal moments.

    Examples
    --------
    >>> m = PROTOTYPE_MASSES
    >>> m.name, round(m.platform_mass, 5), (m.platform_cog * 1e3).round(2).tolist()
    ('prototype-estimate', 0.3449, [0.0, 0.0, 108.39])
    """

    carriage_mass: float
    rod_mass: float
    rod_cog_fraction: float
    rod_transverse_inertia: float
    platform_mass: float
    platform_cog: NDArray
    platform_inertia: NDArray
    name: str = "custom"

    def __post_init__(self) -> None:
        for key in ("carriage_mass", "rod_mass", "platform_mass", "rod_transverse_inertia", "rod_cog_fraction"):
            object.__setattr__(self, key, MASS_BOUNDS[key].check(getattr(self, key)))
        cog = np.asarray(self.platform_cog, dtype=float)
        if cog.shape != (3,) or not np.all(np.isfinite(cog)):
            raise InvalidParameterError(f"platform_cog must be a finite 3-vector, got {self.platform_cog!r}")
        for value in cog:
            MASS_BOUNDS["platform_cog"].check(float(value))
        object.__setattr__(self, "platform_cog", cog)
        object.__setattr__(self, "platform_inertia", _inertia_ok("platform_inertia", self.platform_inertia))


MASSLESS = AnkleMassModel(0.0, 0.0, 0.5, 0.0, 0.0, np.zeros(3), np.zeros((3, 3)), name="massless")
"""Massless links: the static re-computation of the thesis's 315 N and 70 N (``docs/therapy.md``, "Forces")."""


def _prototype_masses() -> AnkleMassModel:
    """Documented estimates for the prototype (the thesis gives only the carriage mass).

    * carriage: 0.2824474643 kg (Table 6.1);
    * rod: 5.22 g, the "Varilla" drawing of the thesis's Annex A, centre of gravity at
      mid-length, slender-rod inertia m d^2 / 12 with d = 206 mm;
    * platform: 344.9 g = "Base Movil" 302.88 g + "BR" 37.67 g + "BP2" 4.35 g;
      its centre of gravity assumed at the centroid of the triangle O, B1, B2
      (0, 0, 2h/3) = (0, 0, 108.39) mm, inertia of a uniform 120 x 10 x 200 mm
      plate about it (X lateral, Y thickness, Z along the foot).
    """
    m5 = 0.30288 + 0.03767 + 0.00435
    a, t, length = 0.120, 0.010, 0.200
    inertia = (m5 / 12.0) * np.diag([t**2 + length**2, a**2 + length**2, a**2 + t**2])
    h = 0.16257983565
    return AnkleMassModel(
        carriage_mass=0.2824474643,
        rod_mass=0.00522,
        rod_cog_fraction=0.5,
        rod_transverse_inertia=0.00522 * 0.206**2 / 12.0,
        platform_mass=m5,
        platform_cog=np.array([0.0, 0.0, 2.0 * h / 3.0]),
        platform_inertia=inertia,
        name="prototype-estimate",
    )


PROTOTYPE_MASSES = _prototype_masses()
"""Documented estimates for the prototype: the thesis gives only the carriage mass (Table 6.1).

Carriage 0.2824474643 kg; rod 5.22 g (the "Varilla" drawing of Annex A), centre of gravity at
mid-length, slender-rod inertia m d^2 / 12; platform 344.9 g ("Base Movil" 302.88 g + "BR" 37.67 g +
"BP2" 4.35 g), centre of gravity at the centroid of O, B1, B2, inertia of a uniform 120 x 10 x 200 mm
plate.
"""


@dataclass(frozen=True)
class JointForces:
    """Joint reactions for a batch of poses (leading dimension ``...``).

    ``forces``: ``(..., 7, 3)`` in the thesis's order 0F1, 0F2, 1F3, 2F4, 3F5,
    4F5, 0F5 (N); ``couple``: ``(...)`` tau_c about ``couple_axis`` (N m);
    ``rod_forces``: axial force of each rod, compression positive (N);
    ``actuator_forces``: the Z component of 0F1, 0F2, the force each actuator
    applies to its carriage along its guide (N); ``residual``: max |A F - B|.

    Attributes
    ----------
    forces : ndarray, shape (..., 7, 3)
        The seven joint forces in the order of :attr:`NAMES` (N).
    couple : ndarray, shape (...)
        The RR joint's couple tau_c about :attr:`couple_axis` (N m), deviation D16.
    couple_axis : ndarray, shape (..., 3)
        ``n = j x s / |j x s|``.
    rod_forces : ndarray, shape (..., 2)
        Axial force of each rod on the platform, compression positive (N).
    actuator_forces : ndarray, shape (..., 2)
        Along each guide (N).
    residual : ndarray, shape (...)
        Largest residual of the 24 stacked equations (N or N m).
    lock_couple : ndarray or None
        The psi_y lock's couple about Y on the platform (N m), when locked.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> forces = solve_joint_forces(load_ankle("prototype"), 1, np.radians([-30.0, 0.0, 0.0]), allow_beyond_range=True)
    >>> forces.force("0F5").round(2).tolist()  # the reaction at O (N)
    [0.0, -400.46, -242.28]
    """

    forces: NDArray
    couple: NDArray
    couple_axis: NDArray
    rod_forces: NDArray
    actuator_forces: NDArray
    residual: NDArray
    lock_couple: NDArray | None = None  # the psi_y lock's couple about Y on the platform (N m), when locked

    NAMES = ("0F1", "0F2", "1F3", "2F4", "3F5", "4F5", "0F5")

    def force(self, name: str) -> NDArray:
        """One joint force by its name in :attr:`NAMES`, e.g. ``"1F3"`` (the force body 1 exerts on body 3).

        Parameters
        ----------
        name : str

        Returns
        -------
        ndarray, shape (..., 3)
            N.

        Raises
        ------
        ValueError
            ``name`` is not one of :attr:`NAMES`.
        """
        return self.forces[..., self.NAMES.index(name), :]


def _singular(ratio: NDArray, hint: str) -> SingularConfigurationError:
    return SingularConfigurationError(
        "the joint-force system has rank below 22 at this pose (a rod perpendicular to its guide or a "
        f"type-2 singularity): smallest kept singular value ratio {float(np.min(ratio)):.3g}, limit 1e-9{hint}"
    )


def _solve_stacked(mat: NDArray, rhs: NDArray, col: dict, lock_psi_y: bool, hint: str) -> NDArray:
    """The 24 stacked equations by least squares on their SVD (the two rods' spin rows are 0 = 0)."""
    u_sv, sv, vt = np.linalg.svd(mat, full_matrices=False)
    if np.any(sv[..., 21] < 1e-9 * sv[..., 0]):
        raise _singular(sv[..., 21] / sv[..., 0], hint)
    coef = np.einsum("...jk,...j->...k", u_sv[..., :22], rhs) / sv[..., :22]
    sol = np.einsum("...ki,...k->...i", vt[..., :22, :], coef)
    if lock_psi_y:  # the internal load: the null direction, scaled to least actuator forces
        null = vt[..., 22, :]
        act_cols = [col["0F1"] + 2, col["0F2"] + 2]
        na = null[..., act_cols]
        t = -np.sum(sol[..., act_cols] * na, axis=-1) / np.sum(na * na, axis=-1)
        sol = sol + t[..., None] * null
    return sol


def _solve_structured(
    pose: tuple[NDArray, NDArray, NDArray, NDArray, NDArray],
    system: tuple[NDArray, NDArray],
    masses: AnkleMassModel,
    lock_psi_y: bool,
    hint: str,
) -> NDArray:
    """The stacked equations eliminated link by link (see :func:`solve_joint_forces`); the same unknowns' order.

    Rod i: ``F_U = F_S + c`` with ``c = m (a_G - g)`` (its force balance); its moments about G give
    ``(A - B) x F_S = M - (A - G) x c``, so ``F_S = f u + P`` with ``P = u x R / d`` across the rod and
    the axial force f free. The platform's moments about O then read
    ``f1 (B1 x u1) + f2 (B2 x u2) + tau n [+ lambda y] = m_O - B1 x P1 - B2 x P2``.
    """
    pts, guide, u, rods, n = pose  # platform points, guide points, rod directions and lengths, RR axis
    mat, rhs = system
    # the right-hand sides as the stacked system holds them: carriage (rows 0-5), rods (6-17), platform (18-23)
    carriage = [rhs[..., 3 * i : 3 * i + 3] for i in range(2)]  # m_c (a_c - g)
    c = [rhs[..., 6 + 6 * i : 9 + 6 * i] for i in range(2)]  # m_r (a_G - g)
    rod_moment = [rhs[..., 9 + 6 * i : 12 + 6 * i] for i in range(2)]
    across = []
    for i in range(2):
        cog = guide[..., i, :] + masses.rod_cog_fraction * (pts[..., i, :] - guide[..., i, :])
        r = rod_moment[i] - np.cross(guide[..., i, :] - cog, c[i])
        across.append(np.cross(u[..., i, :], r) / rods[i])
    k = np.stack([np.cross(pts[..., 0, :], u[..., 0, :]), np.cross(pts[..., 1, :], u[..., 1, :]), n], axis=-1)
    if lock_psi_y:
        k = np.concatenate([k, np.broadcast_to([[0.0], [1.0], [0.0]], k.shape[:-1] + (1,))], axis=-1)
    r_o = rhs[..., 21:24] - np.cross(pts[..., 0, :], across[0]) - np.cross(pts[..., 1, :], across[1])
    unit = k / np.linalg.norm(k, axis=-2, keepdims=True)
    sv = np.linalg.svd(unit, compute_uv=False)
    if np.any(sv[..., 2] < 1e-9 * sv[..., 0]):
        raise _singular(sv[..., 2] / sv[..., 0], hint)
    uz = u[..., :, 2]
    # the actuator forces are f_i u_iz + (what does not depend on f_i)
    fixed = np.stack([across[i][..., 2] + c[i][..., 2] + carriage[i][..., 2] for i in range(2)], axis=-1)
    if lock_psi_y:  # a line of solutions: the least-norm one, moved along the null direction to least actuator forces
        x = np.einsum("...ji,...j->...i", k, np.linalg.solve(k @ np.swapaxes(k, -1, -2), r_o[..., None])[..., 0])
        null = np.stack([(-1.0) ** j * np.linalg.det(np.delete(k, j, axis=-1)) for j in range(4)], axis=-1)
        na = null[..., :2] * uz
        t = -np.sum((x[..., :2] * uz + fixed) * na, axis=-1) / np.sum(na * na, axis=-1)
        x = x + t[..., None] * null
    else:
        x = np.linalg.solve(k, r_o[..., None])[..., 0]
    f_s = [x[..., i, None] * u[..., i, :] + across[i] for i in range(2)]
    f_u = [f_s[i] + c[i] for i in range(2)]
    ground = [f_u[i] + carriage[i] for i in range(2)]
    post = rhs[..., 18:21] - f_s[0] - f_s[1]
    sol = np.zeros(mat.shape[:-1][:-1] + (mat.shape[-1],))
    for j, part in enumerate((ground[0], ground[1], f_u[0], f_u[1], f_s[0], f_s[1], post)):
        sol[..., 3 * j : 3 * j + 3] = part
    sol[..., 21] = x[..., 2]
    if lock_psi_y:
        sol[..., 22] = x[..., 3]
    return sol


def _rod_inertia_world(u: NDArray, transverse: float) -> NDArray:
    """Slender rod: ``I = I_t (1 - u u^T)`` in the global frame."""
    return transverse * (np.eye(3) - u[..., :, None] * u[..., None, :])


def solve_joint_forces(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    angles: ArrayLike,
    masses: AnkleMassModel = MASSLESS,
    loads: AnkleLoads | None = None,
    *,
    motion: LinkMotion | None = None,
    allow_beyond_range: bool = False,
    lock_psi_y: bool = False,
    method: Literal["structured", "stacked"] = "structured",
) -> JointForces:
    """All joint reaction forces at platform angles ``(..., 3)`` (rad).

    Without ``motion`` this is the statics of §4.6; with a
    :class:`rehabkit.mechanisms.ankle.dynamics.LinkMotion` it is the
    inverse dynamics of §4.7 (the link accelerations enter the right-hand side).

    ``lock_psi_y`` (mode 2 only) adds the locking piece of the built robot
    (thesis §5.4): the RR joint's first axis (Y, the post) is blocked, so the
    joint also transmits a couple about Y, one more unknown. The robot is then
    a 1-DOF mechanism (psi_z) driven by two actuators: one internal load (the
    actuators pushing against each other through the lock) is not fixed by the
    equations. It is chosen as the one with the least ``F1z^2 + F2z^2``, the
    split two identical actuators under the same control take (their commands
    are proportional to their own errors, which are ``dq_i/dpsi_z`` times the
    platform's). The lock also removes the mode-2 singularity at psi_z = 0.

    ``method``: the 24 stacked equations of §4.6 are assembled either way (the ``residual`` is that
    of the stacked system). ``"stacked"`` solves them as printed, by least squares on their SVD;
    ``"structured"`` (the default, about twenty times faster on long trajectories) eliminates them
    in the order the mechanism allows: each rod's force balance gives its universal-joint force
    from its spherical-joint force, its moment balance the part of that force across the rod, and
    the platform's moment balance about O the rods' axial forces and the RR couple (a 3x3 system,
    plus the lock's couple when locked). Both give the same forces to rounding (a test holds them
    together).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (..., 3)
        Platform angles (rad).
    masses : AnkleMassModel
        :data:`MASSLESS` by default (the thesis's static case); :data:`PROTOTYPE_MASSES` for the
        prototype's estimates.
    loads : AnkleLoads, optional
        ``AnkleLoads()`` by default: gravity, the 157 N leg load and M_P.
    motion : LinkMotion, optional
        The link accelerations of :func:`rehabkit.mechanisms.ankle.dynamics.link_motion`.
    allow_beyond_range : bool
        Skip the range-of-motion check.
    lock_psi_y : bool
        Mode 2 as built (deviation D21).
    method : {"structured", "stacked"}

    Returns
    -------
    JointForces

    Raises
    ------
    InvalidParameterError
        An invalid mode, pose or method; ``lock_psi_y`` in mode 1 or with psi_y != 0.
    LimitExceededError, UnreachablePoseError
        As :func:`~rehabkit.mechanisms.ankle.kinematics.solve_inverse_kinematics`.
    SingularConfigurationError
        The stacked system has rank below 22 (a rod perpendicular to its guide,
        or a type-2 singular pose, where no finite forces balance the load).

    Examples
    --------
    The thesis's 315 N (at -30 deg) and ~70 N (at 46 deg, in tension) rod forces, massless links
    (``docs/therapy.md``):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> forces = solve_joint_forces(g, 1, np.radians([[-30.0, 0.0, 0.0], [46.0, 0.0, 0.0]]), allow_beyond_range=True)
    >>> forces.rod_forces.round(2).tolist(), forces.actuator_forces.round(2).tolist()
    ([[315.94, 315.94], [-72.71, -72.71]], [[121.14, 121.14], [-69.7, -69.7]])

    With the prototype's masses at an asymmetric pose the RR couple is needed (D16); both methods agree:

    >>> pose = np.radians([10.0, 15.0, 0.0])
    >>> structured = solve_joint_forces(g, 1, pose, masses=PROTOTYPE_MASSES)
    >>> stacked = solve_joint_forces(g, 1, pose, masses=PROTOTYPE_MASSES, method="stacked")
    >>> structured.rod_forces.round(3).tolist(), round(float(structured.couple), 4)
    ([14.042, 12.886], 0.4504)
    >>> bool(np.abs(structured.forces - stacked.forces).max() < 1e-9)
    True
    """
    loads = AnkleLoads() if loads is None else loads
    if method not in ("structured", "stacked"):
        raise InvalidParameterError(f"method must be 'structured' or 'stacked', got {method!r}")
    m = check_mode(geometry, mode)
    if lock_psi_y:
        check_locked_pose(m, angles)
    a = check_pose(geometry, m, angles, allow_beyond_range)
    q = solve_inverse_kinematics(geometry, m, a, allow_beyond_range=True)  # raises the named error
    pts = platform_points(geometry, a)  # (..., 2, 3): B1, B2
    guide = geometry.guide_points(q)  # A1, A2
    shape = a.shape[:-1]
    rot = rotation_from_angles(a, ROTATION_ORDER)
    g = loads.gravity
    u = (pts - guide) / geometry.rod_lengths[:, None]  # rod directions A -> B

    unknowns = 23 if lock_psi_y else 22
    mat = np.zeros(shape + (24, unknowns))
    rhs = np.zeros(shape + (24,))
    eye = np.broadcast_to(np.eye(3), shape + (3, 3))
    col = {name: 3 * k for k, name in enumerate(JointForces.NAMES)}  # column of each force, tau_c at 21

    kin = motion
    # carriages (rows 0-5): 0Fi - iF(i+2) = m_i a_i - W_i
    for i, (own, rod_end) in enumerate((("0F1", "1F3"), ("0F2", "2F4"))):
        r0 = 3 * i
        mat[..., r0 : r0 + 3, col[own] : col[own] + 3] = eye
        mat[..., r0 : r0 + 3, col[rod_end] : col[rod_end] + 3] = -eye
        acc = np.zeros(shape + (3,)) if kin is None else kin.carriage_acceleration[..., i, :]
        rhs[..., r0 : r0 + 3] = masses.carriage_mass * (acc - g)
    # rods (rows 6-17): F_U - F_S = m a_G - W ; (A-G) x F_U - (B-G) x F_S = I alpha + w x I w
    for i, (f_u, f_s) in enumerate((("1F3", "3F5"), ("2F4", "4F5"))):
        r0 = 6 + 6 * i
        cog = guide[..., i, :] + masses.rod_cog_fraction * (pts[..., i, :] - guide[..., i, :])
        mat[..., r0 : r0 + 3, col[f_u] : col[f_u] + 3] = eye
        mat[..., r0 : r0 + 3, col[f_s] : col[f_s] + 3] = -eye
        mat[..., r0 + 3 : r0 + 6, col[f_u] : col[f_u] + 3] = skew(guide[..., i, :] - cog)
        mat[..., r0 + 3 : r0 + 6, col[f_s] : col[f_s] + 3] = -skew(pts[..., i, :] - cog)
        acc = np.zeros(shape + (3,)) if kin is None else kin.rod_cog_acceleration[..., i, :]
        rhs[..., r0 : r0 + 3] = masses.rod_mass * (acc - g)
        if kin is not None and masses.rod_transverse_inertia > 0:
            inertia = _rod_inertia_world(u[..., i, :], masses.rod_transverse_inertia)
            w, al = kin.rod_angular_velocity[..., i, :], kin.rod_angular_acceleration[..., i, :]
            iw = np.einsum("...ij,...j->...i", inertia, w)
            rhs[..., r0 + 3 : r0 + 6] = np.einsum("...ij,...j->...i", inertia, al) + np.cross(w, iw)
    # platform (rows 18-23), moments about the fixed point O
    mat[..., 18:21, col["3F5"] : col["3F5"] + 3] = eye
    mat[..., 18:21, col["4F5"] : col["4F5"] + 3] = eye
    mat[..., 18:21, col["0F5"] : col["0F5"] + 3] = eye
    mat[..., 21:24, col["3F5"] : col["3F5"] + 3] = skew(pts[..., 0, :])
    mat[..., 21:24, col["4F5"] : col["4F5"] + 3] = skew(pts[..., 1, :])
    s = second_rr_axis(pts, m)
    n = np.cross(np.broadcast_to([0.0, 1.0, 0.0], s.shape), s)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    mat[..., 21:24, 21] = n
    if lock_psi_y:
        mat[..., 22, 22] = 1.0  # the lock's couple on the platform, about Y (row 22: the Y moment)
    g5 = np.einsum("...ij,j->...i", rot, masses.platform_cog)  # G5 from O, rotated (D19)
    weight5 = masses.platform_mass * g
    acc5 = np.zeros(shape + (3,)) if kin is None else kin.platform_cog_acceleration
    rhs[..., 18:21] = masses.platform_mass * acc5 - weight5 - loads.leg_load
    moment = np.cross(g5, weight5)
    if loads.passive_torque:
        axis = np.array([1.0, 0.0, 0.0])
        if loads.passive_axis == "flexion-axis":
            axis = np.stack([np.cos(a[..., 1]), np.zeros(shape), -np.sin(a[..., 1])], axis=-1)
        moment = moment + passive_ankle_torque(a[..., 0])[..., None] * axis
    dyn = np.zeros(shape + (3,))
    if kin is not None and masses.platform_mass > 0:
        i_g = rot @ masses.platform_inertia @ np.swapaxes(rot, -1, -2)
        r2 = np.sum(g5 * g5, axis=-1)[..., None, None]
        i_o = i_g + masses.platform_mass * (r2 * np.eye(3) - g5[..., :, None] * g5[..., None, :])
        w, al = kin.platform_angular_velocity, kin.platform_angular_acceleration
        dyn = np.einsum("...ij,...j->...i", i_o, al) + np.cross(w, np.einsum("...ij,...j->...i", i_o, w))
    rhs[..., 21:24] = dyn - moment

    hint = (
        ""
        if lock_psi_y or m is not OperatingMode.MODE_2
        else "; the built robot locks psi_y in mode 2 (lock_psi_y, --lock-psi-y)"
    )
    if method == "stacked":
        sol = _solve_stacked(mat, rhs, col, lock_psi_y, hint)
    else:
        sol = _solve_structured((pts, guide, u, geometry.rod_lengths, n), (mat, rhs), masses, lock_psi_y, hint)
    residual = np.max(np.abs(np.einsum("...ij,...j->...i", mat, sol) - rhs), axis=-1)
    forces = sol[..., :21].reshape(shape + (7, 3))
    rod_forces = np.stack(
        [np.sum(forces[..., 4, :] * u[..., 0, :], axis=-1), np.sum(forces[..., 5, :] * u[..., 1, :], axis=-1)], axis=-1
    )
    return JointForces(
        forces=forces,
        couple=sol[..., 21],
        couple_axis=n,
        rod_forces=rod_forces,
        actuator_forces=np.stack([forces[..., 0, 2], forces[..., 1, 2]], axis=-1),
        residual=residual,
        lock_couple=sol[..., 22] if lock_psi_y else None,
    )
