"""Singularities of the ankle robot (thesis §4.5; the re-computation in ``docs/ankle-kinematics.md``).

Merlet's classification applied to ``A V_O = B Q'`` (4.44):

* **type 1** (``det B = 0``): a rod is perpendicular to its guide
  (``u_iz = 0``); the platform does not move for some non-zero ``Q'``. It
  coincides with the boundary of the reachable workspace (zero radicand).
* **type 2** (``det A = 0``): the platform can move with the actuators
  locked; some degree of freedom is uncontrolled.
* **type 3**: both at once.

``det A`` has the unit m^3 (three moment rows); it is compared with the
scale ``e13 e23 c``, its largest possible magnitude, so that the type-2
tolerance is dimensionless. ``det B = u1z u2z`` is already dimensionless;
the type-1 tolerance applies to each ``|u_iz|``.

The thesis concludes that the robot has no singularities; its own §5.4
reports a type-2 singularity observed in mode 2. The mode-2 home pose is
exactly singular for the symmetric design (D10): see
:func:`uncontrolled_motion` and :func:`det_a_zero_curve`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle.geometry import ANGLE_NAMES, AnkleGeometry, OperatingMode, check_mode
from rehabkit.mechanisms.ankle.kinematics import actuation_jacobian, leg_radicands, platform_points
from rehabkit.mechanisms.ankle.velocity import input_output_matrices, screw_state

__all__ = [
    "TYPE1_TOLERANCE",
    "TYPE2_TOLERANCE",
    "jacobian_determinants",
    "SingularityMap",
    "singularity_map",
    "det_a_zero_curve",
    "uncontrolled_motion",
]

TYPE1_TOLERANCE = 0.05
"""A leg is type-1 singular when |u_iz| (cosine of the rod's angle to its guide) is below this.

That is within 2.9 deg of perpendicular, where the actuator force needed for a given platform load
grows 20-fold over its axial value.
"""

TYPE2_TOLERANCE = 1e-2
"""Type-2 singular when |det A| / (e13 e23 c) is below this: 1 % of the largest magnitude det A can take."""


def _det_a_scale(geometry: AnkleGeometry) -> float:
    return geometry.e13 * geometry.e23 * geometry.c


def jacobian_determinants(
    geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike
) -> tuple[NDArray, NDArray, NDArray]:
    """``(det A [m^3], det B, reachable)`` at platform angles ``(..., 3)`` (rad).

    ``A`` and ``B`` are the matrices of the input-output equation (4.44) of the ankle thesis.
    Unreachable poses (a negative radicand) get ``det A = det B = nan`` and
    ``reachable = False``; callers must use the mask.

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (..., 3)
        ``(psi_x, psi_y, psi_z)`` (rad); not checked against the range of motion.

    Returns
    -------
    det_a : ndarray, shape (...)
        m^3.
    det_b : ndarray, shape (...)
        ``u_1z u_2z``, dimensionless.
    reachable : ndarray of bool, shape (...)

    Raises
    ------
    InvalidParameterError
        An invalid mode, or mode 2 on a platform with e13 != e23.

    Examples
    --------
    The prototype's home (the values of ``docs/ankle-kinematics.md``) and an unreachable corner:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> g = load_ankle("prototype")
    >>> det_a, det_b, reachable = jacobian_determinants(g, 1, [[0.0, 0.0, 0.0], np.radians([-29.8, 36.0, 0.0])])
    >>> (det_a * 1e9).round(2).tolist(), det_b.round(6).tolist(), reachable.tolist()  # det A in mm^3
    ([1487831.64, nan], [0.687583, nan], [True, False])
    """
    m = check_mode(geometry, mode)
    a = np.asarray(angles, dtype=float)
    shape = a.shape[:-1]
    flat = a.reshape(-1, 3)
    reachable = np.all(leg_radicands(geometry, platform_points(geometry, flat)) > 0.0, axis=-1)
    det_a = np.full(flat.shape[0], np.nan)
    det_b = np.full(flat.shape[0], np.nan)
    if np.any(reachable):
        state = screw_state(geometry, m, flat[reachable], allow_beyond_range=True)
        mat_a, mat_b = input_output_matrices(state)
        det_a[reachable] = np.linalg.det(mat_a)
        det_b[reachable] = mat_b[:, 0, 0] * mat_b[:, 1, 1]
    return det_a.reshape(shape), det_b.reshape(shape), reachable.reshape(shape)


@dataclass(frozen=True)
class SingularityMap:
    """``det A`` and ``det B`` over a grid of the mode's two active angles.

    Arrays are indexed ``[i2, i1]`` (rows: second angle, columns: first),
    angles in radians, ``det_a`` in m^3, ``nan`` where unreachable. :func:`singularity_map` builds it.

    Attributes
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode
    axis_names : tuple of str
        The names of the two angles, e.g. ``("psi_y", "psi_z")``.
    angles_1, angles_2 : ndarray
        The grid of each angle (rad).
    det_a : ndarray, shape (n2, n1)
        m^3.
    det_b : ndarray, shape (n2, n1)
    reachable : ndarray of bool, shape (n2, n1)
    leg_cosines : ndarray, shape (n2, n1, 2)
        ``u_1z, u_2z``, each rod's cosine to its guide.
    type1_tolerance, type2_tolerance : float
        See :data:`TYPE1_TOLERANCE`, :data:`TYPE2_TOLERANCE`.
    det_a_crossings : ndarray, shape (k, 2)
        Points (rad) where det A changes sign between grid neighbours, or is zero on a node.

    Examples
    --------
    Mode 2 of the prototype on a coarse grid: the type-2 points lie along psi_z = 0 (deviation D10):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> smap = singularity_map(load_ankle("prototype"), 2, points=21)
    >>> smap.axis_names, smap.det_a.shape, int(smap.type2.sum()), int(smap.type1.sum())
    (('psi_y', 'psi_z'), (21, 21), 43, 0)
    >>> sorted(set(np.degrees(smap.angles_2[np.nonzero(smap.type2)[0]]).round(1).tolist()))
    [-2.2, 0.0, 2.2]
    """

    geometry: AnkleGeometry
    mode: OperatingMode
    axis_names: tuple[str, str]
    angles_1: NDArray
    angles_2: NDArray
    det_a: NDArray
    det_b: NDArray
    reachable: NDArray
    leg_cosines: NDArray  # (n2, n1, 2): u_1z, u_2z
    type1_tolerance: float = TYPE1_TOLERANCE
    type2_tolerance: float = TYPE2_TOLERANCE
    det_a_crossings: NDArray = field(default_factory=lambda: np.empty((0, 2)))

    @property
    def normalized_det_a(self) -> NDArray:
        """``det A / (e13 e23 c)``, dimensionless, at most 1 in magnitude."""
        return self.det_a / _det_a_scale(self.geometry)

    @property
    def type1(self) -> NDArray:
        """Grid points where a rod is within tolerance of perpendicular to its guide."""
        with np.errstate(invalid="ignore"):
            return self.reachable & (np.min(np.abs(self.leg_cosines), axis=-1) < self.type1_tolerance)

    @property
    def type2(self) -> NDArray:
        """Grid points where ``|det A| / (e13 e23 c)`` is below the type-2 tolerance."""
        with np.errstate(invalid="ignore"):
            return self.reachable & (np.abs(self.normalized_det_a) < self.type2_tolerance)

    @property
    def type3(self) -> NDArray:
        """Grid points that are type-1 and type-2 singular at once."""
        return self.type1 & self.type2

    def _extreme(self, values: NDArray, pick) -> tuple[float, float, float]:
        v = np.where(self.reachable, np.abs(values), np.nan)
        idx = np.unravel_index(pick(v), v.shape)
        return float(v[idx]), float(self.angles_1[idx[1]]), float(self.angles_2[idx[0]])

    def summary(self) -> dict:
        """Grid statistics in human units (mm^3, degrees), with unit-suffixed keys.

        Returns
        -------
        dict
            The grid, the reachable fraction and count, the smallest and largest ``|det A|`` and ``|det B|``
            with where they are, the counts of type-1/2/3 points and of det A sign changes, the
            first 50 crossings and the tolerances (the JSON of ``rehabkit ankle singularity``).
            Every number is finite: the extremes are taken over the reachable points only, and where no
            point of the grid assembles they are ``None`` (with ``reachable_points = 0`` and zero counts).

        Examples
        --------
        >>> from rehabkit.mechanisms.ankle import load_ankle
        >>> s = singularity_map(load_ankle("prototype"), 1, points=21).summary()
        >>> s["type2_points"], round(s["min_abs_det_A_mm3"]), [round(a, 6) for a in s["min_abs_det_A_at_deg"]]
        (0, 1145892, [-29.8, 0.0])
        """
        n1, n2 = self.axis_names
        out: dict = {
            "geometry": self.geometry.name,
            "mode": int(self.mode),
            "grid": [int(self.angles_1.size), int(self.angles_2.size)],
            f"{n1}_range_deg": [math.degrees(self.angles_1[0]), math.degrees(self.angles_1[-1])],
            f"{n2}_range_deg": [math.degrees(self.angles_2[0]), math.degrees(self.angles_2[-1])],
            "reachable_fraction": float(np.mean(self.reachable)),
            "reachable_points": int(np.sum(self.reachable)),
        }
        if not np.any(self.reachable):
            for name, unit in (("det_A", "_mm3"), ("det_B", "")):
                for label in ("min", "max"):
                    out[f"{label}_abs_{name}{unit}"] = None
                    out[f"{label}_abs_{name}_at_deg"] = None
            out.update(type1_points=0, type2_points=0, type3_points=0, det_A_sign_changes=0, singular_points_found=0,
                       det_A_zero_crossings_deg=[])  # fmt: skip
            out["type1_tolerance_u_z"] = self.type1_tolerance
            out["type2_tolerance_det_A_over_e13_e23_c"] = self.type2_tolerance
            return out
        for name, values, unit, scale in (("det_A", self.det_a, "mm3", 1e9), ("det_B", self.det_b, "", 1.0)):
            for label, pick in (("min", np.nanargmin), ("max", np.nanargmax)):
                value, a1, a2 = self._extreme(values, pick)
                key = f"{label}_abs_{name}" + (f"_{unit}" if unit else "")
                out[key] = value * scale
                out[f"{label}_abs_{name}_at_deg"] = [math.degrees(a1), math.degrees(a2)]
        out["type1_points"] = int(np.sum(self.type1))
        out["type2_points"] = int(np.sum(self.type2))
        out["type3_points"] = int(np.sum(self.type3))
        out["det_A_sign_changes"] = int(self.det_a_crossings.shape[0])
        out["singular_points_found"] = int(np.sum(self.type1 | self.type2) + self.det_a_crossings.shape[0])
        out["det_A_zero_crossings_deg"] = np.degrees(self.det_a_crossings[:50]).tolist()
        out["type1_tolerance_u_z"] = self.type1_tolerance
        out["type2_tolerance_det_A_over_e13_e23_c"] = self.type2_tolerance
        return out


def _crossings(det_a: NDArray, a1: NDArray, a2: NDArray) -> NDArray:
    """Points where det A changes sign between two reachable grid neighbours (linear interpolation)."""
    pts = []
    for axis in (0, 1):
        d0 = det_a if axis == 1 else det_a
        lo = np.take(d0, range(d0.shape[axis] - 1), axis=axis)
        hi = np.take(d0, range(1, d0.shape[axis]), axis=axis)
        # only between two assembled neighbours: an unreachable node (nan) bounds no crossing
        both = np.isfinite(lo) & np.isfinite(hi)
        with np.errstate(invalid="ignore"):
            mask = both & ((np.sign(lo) * np.sign(hi) < 0) | ((lo == 0) & (hi != 0)))
        for i, j in np.argwhere(mask):
            t = lo[i, j] / (lo[i, j] - hi[i, j])
            if axis == 1:
                pts.append((a1[j] + t * (a1[j + 1] - a1[j]), a2[i]))
            else:
                pts.append((a1[j], a2[i] + t * (a2[i + 1] - a2[i])))
    # an exact zero on a grid node (the mode-2 home) is a singular point too
    for i, j in np.argwhere(det_a == 0.0):
        pts.append((a1[j], a2[i]))
    return np.array(sorted(set(pts))) if pts else np.empty((0, 2))


def singularity_map(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    points: int | tuple[int, int] = 153,
    range_1: tuple[float, float] | None = None,
    range_2: tuple[float, float] | None = None,
    type1_tolerance: float = TYPE1_TOLERANCE,
    type2_tolerance: float = TYPE2_TOLERANCE,
) -> SingularityMap:
    """det A and det B over a grid, thesis Figs. 4.7 (mode 1) and 4.8 (mode 2).

    The default ranges are the geometry's range of motion for the mode's two
    angles: for the default range, psi_x in [-29.8, 45.8] x psi_y in [-36, 36]
    deg (mode 1) and psi_y in [-36, 36] x psi_z in [-22, 22] deg (mode 2), as in
    the thesis. ``points`` is the grid size per axis (153 in the re-computation of
    ``docs/ankle-kinematics.md``; the figures of the thesis are lost).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    points : int or (int, int)
        Grid points per axis, 2 to 2000 (at most 4 million in all).
    range_1, range_2 : (float, float), optional
        The ranges (rad) of the mode's first and second angles.
    type1_tolerance, type2_tolerance : float
        In (0, 1).

    Returns
    -------
    SingularityMap

    Raises
    ------
    InvalidParameterError
        An invalid mode, grid or tolerance.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> smap = singularity_map(load_ankle("prototype"), 1, points=21)
    >>> round(smap.summary()["reachable_fraction"], 4), int(smap.type2.sum())
    (0.9138, 0)
    """
    m = check_mode(geometry, mode)
    n1, n2 = (points, points) if isinstance(points, int) else points
    if n1 < 2 or n2 < 2 or n1 * n2 > 4_000_000:
        raise InvalidParameterError(f"grid must have 2..2000 points per axis, got {n1} x {n2}")
    for tol, name in ((type1_tolerance, "type1_tolerance"), (type2_tolerance, "type2_tolerance")):
        if not (math.isfinite(tol) and 0 < tol < 1):
            raise InvalidParameterError(f"{name} must be in (0, 1), got {tol}")
    k1, k2 = m.active_axes
    rom = geometry.range_of_motion
    r1 = range_1 or (rom.lower[k1], rom.upper[k1])
    r2 = range_2 or (rom.lower[k2], rom.upper[k2])
    a1 = np.linspace(r1[0], r1[1], n1)
    a2 = np.linspace(r2[0], r2[1], n2)
    for axis in (a1, a2):  # a node that should be the home angle is exactly 0, not 6e-15
        axis[np.abs(axis) < 1e-12 * max(1.0, float(np.max(np.abs(axis))))] = 0.0
    g1, g2 = np.meshgrid(a1, a2)
    angles = np.zeros(g1.shape + (3,))
    angles[..., k1] = g1
    angles[..., k2] = g2
    det_a, det_b, reachable = jacobian_determinants(geometry, m, angles)
    # exact zeros of det A at grid nodes need exact symmetric arithmetic: snap
    # |det A| below 1e-12 of its scale (rounding of a 6x6 determinant) to 0
    scale = _det_a_scale(geometry)
    det_a = np.where(np.abs(det_a) < 1e-12 * scale, 0.0, det_a)
    pts = platform_points(geometry, angles)
    q = np.where(reachable[..., None], pts[..., 2] - np.sqrt(np.maximum(leg_radicands(geometry, pts), 0.0)), np.nan)
    cos = (pts[..., 2] - q) / geometry.rod_lengths
    return SingularityMap(
        geometry=geometry,
        mode=m,
        axis_names=(ANGLE_NAMES[k1], ANGLE_NAMES[k2]),
        angles_1=a1,
        angles_2=a2,
        det_a=det_a,
        det_b=det_b,
        reachable=reachable,
        leg_cosines=cos,
        type1_tolerance=type1_tolerance,
        type2_tolerance=type2_tolerance,
        det_a_crossings=_crossings(det_a, a1, a2),
    )


def det_a_zero_curve(
    geometry: AnkleGeometry,
    psi_y: ArrayLike,
    psi_z_window: tuple[float, float] = (math.radians(-3.0), math.radians(3.0)),
    scan_points: int = 121,
) -> NDArray:
    """For each psi_y, the psi_z nearest 0 where det A vanishes in mode 2 (rad).

    The zero is bracketed on a scan of ``psi_z_window`` and refined with
    Brent's method (deviation D10).

    Parameters
    ----------
    geometry : AnkleGeometry
        A symmetric platform (mode 2).
    psi_y : array_like
        Abduction/adduction angles (rad).
    psi_z_window : (float, float)
        The window of psi_z (rad) to scan.
    scan_points : int
        Scan points in the window.

    Returns
    -------
    ndarray, shape (len(psi_y),)
        psi_z (rad), ``nan`` for a psi_y with no sign change in the window.

    Raises
    ------
    InvalidParameterError
        The platform has e13 != e23.

    Examples
    --------
    The singular curve of the prototype's mode 2 (``docs/ankle-kinematics.md``):

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> curve = det_a_zero_curve(load_ankle("prototype"), np.radians([-36.0, -10.0, 0.0, 10.0, 36.0]))
    >>> (np.degrees(curve).round(4) + 0.0).tolist()
    [0.6332, -0.4464, 0.0, 0.4464, -0.6332]
    """
    m = check_mode(geometry, OperatingMode.MODE_2)
    zs = np.linspace(psi_z_window[0], psi_z_window[1], scan_points)

    def det(py: float, pz: float) -> float:
        return float(jacobian_determinants(geometry, m, np.array([0.0, py, pz]))[0])

    out = []
    for py in np.atleast_1d(np.asarray(psi_y, dtype=float)):
        grid = np.zeros((zs.size, 3))
        grid[:, 1] = py
        grid[:, 2] = zs
        d = jacobian_determinants(geometry, m, grid)[0]
        d = np.where(np.abs(d) < 1e-12 * _det_a_scale(geometry), 0.0, d)
        roots = []
        for i in range(zs.size - 1):
            if d[i] == 0.0:
                roots.append(zs[i])
            elif d[i] * d[i + 1] < 0:
                roots.append(brentq(lambda z, py=py: det(py, z), zs[i], zs[i + 1], xtol=1e-14))
        out.append(min(roots, key=abs) if roots else np.nan)
    return np.array(out)


def uncontrolled_motion(geometry: AnkleGeometry, mode: OperatingMode | int, angles: ArrayLike) -> tuple[NDArray, float]:
    """The platform motion that the locked actuators resist least.

    At a type-2 singularity the stiffness is zero and the direction moves the platform with both
    actuators locked: at the mode-2 home, ``psi_y' : psi_z' = a c : K`` with ``a = e12/2``,
    ``K = (b - a) h + (h - q) a`` (deviation D10).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    angles : array_like, shape (3,)
        One pose (rad).

    Returns
    -------
    direction : ndarray, shape (2,)
        The unit vector of active-angle rates (the mode's two angles) along the smallest singular
        value of ``dq/dpsi``, first component >= 0.
    stiffness : float
        That singular value (m/rad).

    Raises
    ------
    InvalidParameterError, UnreachablePoseError
        As :func:`~rehabkit.mechanisms.ankle.kinematics.actuation_jacobian`.

    Examples
    --------
    At the mode-2 home of the prototype, ``a c / K = 0.3084``:

    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> direction, stiffness = uncontrolled_motion(load_ankle("prototype"), 2, [0.0, 0.0, 0.0])
    >>> direction.round(6).tolist(), round(float(direction[0] / direction[1]), 4), stiffness < 1e-12
    ([0.294745, 0.955576], 0.3084, True)
    """
    jac = actuation_jacobian(geometry, mode, angles)
    _, s, vt = np.linalg.svd(jac)
    v = vt[..., -1, :]
    v = v * np.sign(v[..., :1] + (v[..., :1] == 0))
    return v, float(s[..., -1])
