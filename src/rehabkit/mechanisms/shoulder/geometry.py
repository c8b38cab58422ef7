"""Geometry, data and validators of the spherical geared shoulder prosthesis.

The mechanism (shoulder thesis §1.7, §2.2; spec ``shoulder.md`` §1.6) is a spherical serial chain of three
revolute joints whose unit axes all pass through the centre O of a sphere:

* ``a0``: ground to link 1, joint angle ``phi``;
* ``b1``: link 1 to link 2, joint angle ``eta``;
* ``d1``: link 2 to link 3, joint angle ``mu``;

and link 3 carries the arm point ``e1`` (the humerus direction). Vectors with the suffix ``1`` are the home
(initial, "position 1") directions; ``b_j``, ``d_j``, ``e_j`` are their images at position ``j``. The link arcs
are ``rho1 = angle(a0, b1)``, ``rho2 = angle(b1, d1)`` and ``rho3 = angle(d1, e1)``, eqs. (4.4.59)-(4.4.61).

Frame (inferred, spec §1.6 and §11 #29): +z cranial (up), -y lateral, -x anterior; the arm hangs along -z.

Everything is SI; the mechanism itself lives on the unit sphere (its physical radius is 0.055 m, §4.4).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.rotations import axis_angle_matrix
from rehabkit.errors import InvalidParameterError

__all__ = [
    "UNIT_TOLERANCE",
    "A0",
    "E1",
    "PRECISION_POINTS",
    "PRECISION_POINT_LABELS",
    "SPHERE_RADIUS",
    "ARM_LENGTH",
    "LOAD_MASS",
    "GRAVITY",
    "MOTOR_TORQUE",
    "SCALE",
    "ShoulderGeometry",
    "ThesisKinematicSolution",
    "ThesisStaticSolution",
    "check_unit_axis",
    "check_precision_points",
    "link_arcs",
    "precision_points_from_definitions",
    "thesis_kinematic_solutions",
    "thesis_static_solutions",
]

#: How far from 1 the norm of a "unit" axis or precision point may be. The thesis prints 6 decimals: its a0 and
#: e_1j have norms within 2e-7 of 1, and the d1 of its kinematic solution 2 has norm 0.999996. 1e-5 accepts all of
#: them (it is 0.55 micrometre at the 55 mm sphere radius) and rejects any real mistake, which is far larger.
UNIT_TOLERANCE = 1e-5


@cache
def _data() -> dict[str, Any]:
    text = resources.files("rehabkit.data.shoulder").joinpath("thesis.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def _frozen(values: ArrayLike) -> NDArray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


#: The fixed ground axis a0 = (0.965926, 0, 0.258819) as printed (spec §6.5), (cos 15 deg, 0, sin 15 deg).
A0: NDArray = _frozen(_data()["data"]["a0"])
#: The seven precision points e_1j, j = 1..7 (rows), as printed in §6.2 and §4.5 (6 decimals).
PRECISION_POINTS: NDArray = _frozen([p["e"] for p in _data()["precision_point"]])
#: The anatomical labels of the precision points (§6.2).
PRECISION_POINT_LABELS: tuple[str, ...] = tuple(p["label"] for p in _data()["precision_point"])
#: The home arm direction e1 = e_11 = R_{182 deg, j} k.
E1: NDArray = PRECISION_POINTS[0]
#: Physical radius of the mechanism's sphere (m), §4.4.
SPHERE_RADIUS: float = float(_data()["data"]["sphere_radius_m"])
#: Human arm length, the lever of the load (m), §4.5.
ARM_LENGTH: float = float(_data()["data"]["arm_length_m"])
#: The payload (kg), §1.3 objective 5 and §4.5.
LOAD_MASS: float = float(_data()["data"]["load_mass_kg"])
#: Gravity (m/s^2), §4.5.
GRAVITY: float = float(_data()["data"]["gravity_m_per_s2"])
#: Rated torque of the stepper ROB-10551 (N m), §4.5.
MOTOR_TORQUE: float = float(_data()["data"]["motor_torque_N_m"])
#: The thesis's scale factor s = 1/0.055 (4.4.1): unit-sphere lengths per metre.
SCALE: float = 1.0 / SPHERE_RADIUS

_AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


def precision_points_from_definitions() -> NDArray:
    """The precision points computed from their defining rotations, e.g. ``e_11 = [R_{182 deg, j}] k`` (§6.2).

    They agree with the printed :data:`PRECISION_POINTS` to 5e-7 (spec V1); the printed values are what the thesis
    computed with, so they are the default everywhere.
    """
    rows = []
    for p in _data()["precision_point"]:
        r = axis_angle_matrix(math.radians(p["angle_deg"]), _AXES[p["axis"]])
        rows.append(r @ _AXES[p["of"]])
    return np.array(rows)


def check_unit_axis(name: str, vector: ArrayLike, tolerance: float = UNIT_TOLERANCE) -> NDArray:
    """Return ``vector`` as a float ``(3,)`` array if it is a finite unit vector, else raise.

    Raises
    ------
    InvalidParameterError
        Wrong shape, non-finite entries, or ``| |v| - 1 | > tolerance``; the message names the axis, its norm and
        the limit.
    """
    v = np.asarray(vector, dtype=float)
    if v.shape != (3,):
        raise InvalidParameterError(f"axis {name} must have 3 components, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidParameterError(f"axis {name} must be finite, got {v.tolist()}")
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) > tolerance:
        raise InvalidParameterError(
            f"axis {name} must be a unit vector through the centre: |{name}| = {norm:.9g} "
            f"(limit | |{name}| - 1 | <= {tolerance:g})"
        )
    return v


def check_precision_points(points: ArrayLike, tolerance: float = UNIT_TOLERANCE) -> NDArray:
    """Return ``points`` as an ``(n, 3)`` array (n >= 2) of finite points on the unit sphere, else raise.

    Raises
    ------
    InvalidParameterError
        The message names the first bad point ``e_1j``, its norm and the limit.
    """
    e = np.asarray(points, dtype=float)
    if e.ndim != 2 or e.shape[1] != 3 or e.shape[0] < 2:
        raise InvalidParameterError(f"precision points must be an (n, 3) array with n >= 2, got shape {e.shape}")
    if not np.all(np.isfinite(e)):
        raise InvalidParameterError("precision points must be finite")
    norms = np.linalg.norm(e, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > tolerance)
    if bad.size:
        j = int(bad[0])
        raise InvalidParameterError(
            f"precision point e_1{j + 1} = {e[j].tolist()} is off the unit sphere: |e_1{j + 1}| = {norms[j]:.9g} "
            f"(limit | |e| - 1 | <= {tolerance:g})"
        )
    return e


def _unit(v: NDArray) -> NDArray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _arc(u: NDArray, v: NDArray) -> NDArray:
    """Angle between directions (rad), robust near 0 and pi (atan2 of |u x v| and u.v)."""
    u, v = _unit(np.asarray(u, float)), _unit(np.asarray(v, float))
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))


def link_arcs(a0: ArrayLike, b1: ArrayLike, d1: ArrayLike, e1: ArrayLike = E1) -> NDArray:
    """The link arcs ``(rho1, rho2, rho3)`` (rad), eqs. (4.4.59)-(4.4.61).

    ``rho1 = arccos(a0.b1)``, ``rho2 = arccos(b1.d1)``, ``rho3 = arccos(d1.e1)`` with the vectors normalised
    first (the thesis's 6-decimal vectors are unit only to ~1e-6). Broadcasts over leading dimensions.
    """
    return np.stack([_arc(a0, b1), _arc(b1, d1), _arc(d1, e1)], axis=-1)


@dataclass(frozen=True, eq=False)
class ShoulderGeometry:
    """The home directions of the spherical chain: axes ``a0``, ``b1``, ``d1`` and the arm point ``e1``.

    All four are unit vectors through the sphere's centre (checked to :data:`UNIT_TOLERANCE`; stored normalised).
    The axes must not coincide: two parallel successive axes merge two joints.

    Parameters
    ----------
    b1, d1 : array_like
        The moving axes at the home position (position 1).
    a0 : array_like
        The ground axis; default the thesis's :data:`A0`.
    e1 : array_like
        The arm direction at home; default the thesis's ``e_11 = R_{182 deg, j} k``.
    name : str
        A label for reports.
    """

    b1: NDArray
    d1: NDArray
    a0: NDArray = field(default_factory=lambda: A0)
    e1: NDArray = field(default_factory=lambda: E1)
    name: str = "custom"

    def __post_init__(self) -> None:
        for key in ("a0", "b1", "d1", "e1"):
            v = check_unit_axis(key, getattr(self, key))
            object.__setattr__(self, key, _frozen(v / np.linalg.norm(v)))
        for (na, va), (nb, vb) in ((("a0", self.a0), ("b1", self.b1)), (("b1", self.b1), ("d1", self.d1))):
            if np.linalg.norm(np.cross(va, vb)) < 1e-9:
                raise InvalidParameterError(
                    f"axes {na} and {nb} are parallel: |{na} x {nb}| = {np.linalg.norm(np.cross(va, vb)):.3g} "
                    "(limit > 1e-09); the two joints would merge"
                )

    @property
    def arcs(self) -> NDArray:
        """Link arcs ``(rho1, rho2, rho3)`` (rad), eqs. (4.4.59)-(4.4.61)."""
        return link_arcs(self.a0, self.b1, self.d1, self.e1)

    @classmethod
    def thesis_static(cls, number: int) -> ShoulderGeometry:
        """The geometry of the thesis's static-synthesis solution ``number`` (1-4), §4.5."""
        sol = thesis_static_solutions()[_index(number, 4)]
        return cls(b1=sol.b1, d1=sol.d1, name=f"thesis static {sol.name}")

    @classmethod
    def thesis_kinematic(cls, number: int) -> ShoulderGeometry:
        """The geometry of the thesis's kinematic-synthesis solution ``number`` (1-3), §3.3.2."""
        sol = thesis_kinematic_solutions()[_index(number, 3)]
        return cls(b1=sol.b1, d1=sol.d1, name=f"thesis kinematic {sol.name}")


def _index(number: int, count: int) -> int:
    if not isinstance(number, (int, np.integer)) or not 1 <= number <= count:
        raise InvalidParameterError(f"thesis solution number must be 1..{count}, got {number!r}")
    return int(number) - 1


@dataclass(frozen=True, eq=False)
class ThesisKinematicSolution:
    """A kinematic-synthesis solution as the thesis prints it (§3.3.2): ``phi``, ``eta`` for j = 2..7 (rad)."""

    name: str
    b1: NDArray
    d1: NDArray
    phi: NDArray
    eta: NDArray


@dataclass(frozen=True, eq=False)
class ThesisStaticSolution:
    """A static-synthesis solution as the thesis prints it (§4.5); angles for j = 2..5 (rad).

    ``ratios`` are ``(R_n1, R_n2, R_n5, R_n6)``; ``rho`` the printed link arcs (rad); ``cones`` the printed cone
    angles ``(rho_D2, rho_G, rho_H, rho_J, rho_K, rho_L)`` (rad), with solution 3's ``rho_L`` as printed (a typo:
    see :func:`rehabkit.mechanisms.shoulder.gears.cone_angles_from_ratios`).
    """

    name: str
    b1: NDArray
    d1: NDArray
    psi: NDArray
    alpha: NDArray
    theta_a: NDArray
    theta_c: NDArray
    theta_e: NDArray
    ratios: NDArray
    rho: NDArray
    cones: NDArray


@cache
def thesis_kinematic_solutions() -> tuple[ThesisKinematicSolution, ...]:
    """The three kinematic-synthesis solutions of §3.3.2 as printed (spec §6.6)."""
    return tuple(
        ThesisKinematicSolution(
            name=s["name"],
            b1=_frozen(s["b1"]),
            d1=_frozen(s["d1"]),
            phi=_frozen(s["phi_rad"]),
            eta=_frozen(s["eta_rad"]),
        )
        for s in _data()["kinematic_solution"]
    )


@cache
def thesis_static_solutions() -> tuple[ThesisStaticSolution, ...]:
    """The four static-synthesis solutions of §4.5 as printed (spec §8.6)."""
    return tuple(
        ThesisStaticSolution(
            name=s["name"],
            b1=_frozen(s["b1"]),
            d1=_frozen(s["d1"]),
            psi=_frozen(s["psi_rad"]),
            alpha=_frozen(s["alpha_rad"]),
            theta_a=_frozen(s["theta_A_rad"]),
            theta_c=_frozen(s["theta_C_rad"]),
            theta_e=_frozen(s["theta_E_rad"]),
            ratios=_frozen(s["ratios"]),
            rho=_frozen(np.radians(s["rho_deg"])),
            cones=_frozen(np.radians(s["cones_deg"])),
        )
        for s in _data()["static_solution"]
    )
