"""Geometry, data and validators of the spherical geared shoulder prosthesis.

The mechanism (shoulder thesis §1.7, §2.2; ``docs/shoulder.md``) is a spherical serial chain of three
revolute joints whose unit axes all pass through the centre O of a sphere:

* ``a0``: ground to link 1, joint angle ``phi``;
* ``b1``: link 1 to link 2, joint angle ``eta``;
* ``d1``: link 2 to link 3, joint angle ``mu``;

and link 3 carries the arm point ``e1`` (the humerus direction). Vectors with the suffix ``1`` are the home
(initial, "position 1") directions; ``b_j``, ``d_j``, ``e_j`` are their images at position ``j``. The link arcs
are ``rho1 = angle(a0, b1)``, ``rho2 = angle(b1, d1)`` and ``rho3 = angle(d1, e1)``, eqs. (4.4.59)-(4.4.61).

Frame (never stated by the thesis; inferred from its precision points, §3.3.1): +z cranial (up), -y lateral,
-x anterior; the arm hangs along -z.

Everything is SI; the mechanism itself lives on the unit sphere (its physical radius is 0.055 m, §4.4). A geometry is
a built-in name (:data:`BUILTIN_GEOMETRIES`, the thesis's printed solutions) or a TOML file: :func:`load_shoulder`.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.core.rotations import axis_angle_matrix
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder.gears import GearRatios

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
    "FILE_ARC_TOLERANCE_DEG",
    "BUILTIN_GEOMETRIES",
    "ShoulderGeometry",
    "load_shoulder",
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

#: A component of an axis: any finite number (the axis's norm is checked against 1 by :func:`check_unit_axis`).
_AXIS_COMPONENT = Bound("axis component", "", -math.inf, math.inf)


@cache
def _data() -> dict[str, Any]:
    text = resources.files("rehabkit.data.shoulder").joinpath("thesis.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def _frozen(values: ArrayLike) -> NDArray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


#: The fixed ground axis a0 = (0.965926, 0, 0.258819) as printed (§3.3.2), (cos 15 deg, 0, sin 15 deg).
A0: NDArray = _frozen(_data()["data"]["a0"])
#: The seven precision points e_1j, j = 1..7 (rows), as printed in §3.3.1 and §4.5 (6 decimals).
PRECISION_POINTS: NDArray = _frozen([p["e"] for p in _data()["precision_point"]])
#: The anatomical labels of the precision points (§3.3.1).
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
    """The precision points computed from their defining rotations, e.g. ``e_11 = [R_{182 deg, j}] k`` (§3.3.1).

    They agree with the printed :data:`PRECISION_POINTS` to 5e-7; the printed values are what the thesis computed
    with, so they are the default everywhere.

    Returns
    -------
    ndarray, shape (7, 3)

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import PRECISION_POINTS, precision_points_from_definitions
    >>> bool(np.abs(precision_points_from_definitions() - PRECISION_POINTS).max() < 5e-7)
    True
    """
    rows = []
    for p in _data()["precision_point"]:
        r = axis_angle_matrix(math.radians(p["angle_deg"]), _AXES[p["axis"]])
        rows.append(r @ _AXES[p["of"]])
    return np.array(rows)


def check_unit_axis(name: str, vector: ArrayLike, tolerance: float = UNIT_TOLERANCE) -> NDArray:
    """Return ``vector`` as a float ``(3,)`` array if it is a finite unit vector, else raise.

    Parameters
    ----------
    name : str
        The axis's name, for the message.
    vector : array_like, shape (3,)
    tolerance : float
        Largest accepted ``| |v| - 1 |``; default :data:`UNIT_TOLERANCE`.

    Returns
    -------
    ndarray, shape (3,)
        The vector as given (not normalised).

    Raises
    ------
    InvalidParameterError
        Wrong shape, a non-finite component (:meth:`~rehabkit.core.bounds.Bound.check_each`, naming it), or
        ``| |v| - 1 | > tolerance``; the message names the axis, its norm and the limit.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import A0, check_unit_axis
    >>> check_unit_axis("a0", A0).tolist()
    [0.965926, 0.0, 0.258819]
    >>> check_unit_axis("b1", [1.1, 0.0, 0.0])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    rehabkit.errors.InvalidParameterError: axis b1 must be a unit vector through the centre: |b1| = 1.1 (limit ...)
    """
    v = _AXIS_COMPONENT.check_each(vector, f"axis {name}", size=3)
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) > tolerance:
        raise InvalidParameterError(
            f"axis {name} must be a unit vector through the centre: |{name}| = {norm:.9g} "
            f"(limit | |{name}| - 1 | <= {tolerance:g})"
        )
    return v


def check_precision_points(points: ArrayLike, tolerance: float = UNIT_TOLERANCE) -> NDArray:
    """Return ``points`` as an ``(n, 3)`` array (n >= 2) of finite points on the unit sphere, else raise.

    Parameters
    ----------
    points : array_like, shape (n, 3)
    tolerance : float
        Largest accepted ``| |e| - 1 |``; default :data:`UNIT_TOLERANCE`.

    Returns
    -------
    ndarray, shape (n, 3)

    Raises
    ------
    InvalidParameterError
        The message names the first bad point ``e_1j``, its norm and the limit.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import PRECISION_POINTS, check_precision_points
    >>> check_precision_points(PRECISION_POINTS).shape
    (7, 3)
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

    Parameters
    ----------
    a0, b1, d1 : array_like, shape (..., 3)
        The axes at home.
    e1 : array_like, shape (..., 3)
        The home arm direction; default the thesis's ``e_11``.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import A0, link_arcs
    >>> np.round(np.degrees(link_arcs(A0, [0.0, 0.0, 1.0], [0.0, -1.0, 0.0])), 4).tolist()
    [75.0, 90.0, 90.0]
    """
    return np.stack([_arc(a0, b1), _arc(b1, d1), _arc(d1, e1)], axis=-1)


@dataclass(frozen=True, eq=False)
class ShoulderGeometry:
    """The home directions of the spherical chain (axes ``a0``, ``b1``, ``d1``, arm point ``e1``) and its gears.

    All four directions are unit vectors through the sphere's centre (checked to :data:`UNIT_TOLERANCE`; stored
    normalised). The axes must not coincide: two parallel successive axes merge two joints. A geometry loads
    from a TOML file and saves to one (:func:`load_shoulder`, :meth:`to_toml`; the format is in
    ``docs/shoulder.md``, "Geometry files").

    Parameters
    ----------
    b1, d1 : array_like, shape (3,)
        The moving axes at the home position (position 1).
    a0 : array_like, shape (3,)
        The ground axis; default the thesis's :data:`A0`.
    e1 : array_like, shape (3,)
        The arm direction at home; default the thesis's ``e_11 = R_{182 deg, j} k``.
    name : str
        A label for reports; the built-in geometries carry their names in :data:`BUILTIN_GEOMETRIES`.
    ratios : GearRatios, optional
        The bevel-gear ratios of the trains, if the design has them (the thesis's static solutions do). The
        analyses use them when they are given no ratios of their own; without them the trains are 1:1.

    Raises
    ------
    InvalidParameterError
        A direction is not a finite unit 3-vector, two successive axes are parallel, or ``ratios`` is not a
        :class:`~rehabkit.mechanisms.shoulder.gears.GearRatios`.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
    >>> g = ShoulderGeometry(b1=[0.0, 0.0, 1.0], d1=[0.0, -1.0, 0.0], name="gimbal")
    >>> np.round(np.degrees(g.arcs), 3).tolist()
    [75.0, 90.0, 90.0]
    """

    b1: NDArray
    d1: NDArray
    a0: NDArray = field(default_factory=lambda: A0)
    e1: NDArray = field(default_factory=lambda: E1)
    name: str = "custom"
    ratios: GearRatios | None = None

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
        if self.ratios is not None and not isinstance(self.ratios, GearRatios):
            raise InvalidParameterError(f"gear ratios must be a GearRatios or None, got {self.ratios!r}")

    @property
    def arcs(self) -> NDArray:
        """Link arcs ``(rho1, rho2, rho3)`` (rad), eqs. (4.4.59)-(4.4.61)."""
        return link_arcs(self.a0, self.b1, self.d1, self.e1)

    @classmethod
    def thesis_static(cls, number: int) -> ShoulderGeometry:
        """The geometry of the thesis's static-synthesis solution ``number`` (1-4), thesis §4.5, with its ratios.

        Parameters
        ----------
        number : int
            1, 2, 3 or 4.

        Returns
        -------
        ShoulderGeometry
            ``BUILTIN_GEOMETRIES[f"thesis-static-{number}"]``.

        Raises
        ------
        InvalidParameterError
            ``number`` is not 1..4.

        Examples
        --------
        >>> from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
        >>> g = ShoulderGeometry.thesis_static(1)
        >>> g.name, g.ratios.rn1
        ('thesis-static-1', 1.020206)
        """
        return BUILTIN_GEOMETRIES[f"thesis-static-{_index(number, 4) + 1}"]

    @classmethod
    def thesis_kinematic(cls, number: int) -> ShoulderGeometry:
        """The geometry of the thesis's kinematic-synthesis solution ``number`` (1-3), thesis §3.3.2.

        Parameters
        ----------
        number : int
            1, 2 or 3.

        Returns
        -------
        ShoulderGeometry
            ``BUILTIN_GEOMETRIES[f"thesis-kinematic-{number}"]`` (no gear ratios: the kinematic synthesis has none).

        Raises
        ------
        InvalidParameterError
            ``number`` is not 1..3.

        Examples
        --------
        >>> from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
        >>> ShoulderGeometry.thesis_kinematic(2).name
        'thesis-kinematic-2'
        """
        return BUILTIN_GEOMETRIES[f"thesis-kinematic-{_index(number, 3) + 1}"]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values: the name, the four directions, the link arcs (deg) and the ratios (or ``None``).

        Returns
        -------
        dict
            Keys ``name``, ``a0``, ``b1``, ``d1``, ``e1``, ``arcs_deg`` and ``ratios`` (``(R_n1, R_n2, R_n5, R_n6)``).

        Examples
        --------
        >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
        >>> d = load_shoulder("thesis-static-4").as_dict()
        >>> d["ratios"], [round(a, 4) for a in d["arcs_deg"]]
        ([1.0, 1.0, 1.0, 1.0], [90.0, 90.0, 90.0])
        """
        return {
            "name": self.name,
            "a0": self.a0.tolist(),
            "b1": self.b1.tolist(),
            "d1": self.d1.tolist(),
            "e1": self.e1.tolist(),
            "arcs_deg": np.degrees(self.arcs).tolist(),
            "ratios": None if self.ratios is None else self.ratios.as_array().tolist(),
        }

    def to_toml(self) -> str:
        """The geometry as a TOML document that :func:`load_shoulder` reads back (``docs/shoulder.md``).

        The directions are written with every digit (``repr``), so a saved geometry loads back to the same
        vectors up to the rounding of their renormalisation (1e-15); the link arcs are written in degrees as a check
        (:data:`FILE_ARC_TOLERANCE_DEG`), and the ratios, if any, in ``[gears]`` (``rn3``, ``rn4`` only when they
        differ from ``rn1``, ``rn2``).

        Returns
        -------
        str
            The TOML document.

        Examples
        --------
        >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
        >>> text = load_shoulder("thesis-static-4").to_toml()
        >>> print(text.splitlines()[1])
        name = "thesis-static-4"
        >>> "[gears]" in text
        True
        """
        import tomli_w  # the TOML writer: every value (the name above all) is written by it, valid whatever it holds

        rho = np.degrees(self.arcs)
        doc: dict[str, Any] = {
            "name": str(self.name),
            "axes": {key: [float(x) for x in getattr(self, key)] for key in ("a0", "b1", "d1", "e1")},
            "arcs": {f"rho{i + 1}_deg": float(rho[i]) for i in range(3)},
        }
        if self.ratios is not None:
            r = self.ratios
            gears = {key: float(getattr(r, key)) for key in ("rn1", "rn2", "rn5", "rn6")}
            gears |= {key: float(getattr(r, key)) for key, tie in (("rn3", r.rn1), ("rn4", r.rn2))
                      if getattr(r, key) != tie}  # fmt: skip
            doc["gears"] = gears
        comments = {  # after each table's header; a string value never holds a raw newline, so "\n[axes]\n" is one
            "axes": "# Unit vectors through the centre of the sphere at the home position.",
            "arcs": f"# The link arcs of these axes, a check on loading (to {FILE_ARC_TOLERANCE_DEG:g} deg).",
            "gears": "# Bevel-gear ratios R_n = sin(rho_driver) / sin(rho_driven), eq. (4.4.64).",
        }
        text = tomli_w.dumps(doc)
        for table, comment in comments.items():
            text = text.replace(f"\n[{table}]\n", f"\n[{table}]\n{comment}\n", 1)
        return '# A shoulder-prosthesis geometry (rehabkit; format in docs/shoulder.md, "Geometry files").\n' + text

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "geometry") -> ShoulderGeometry:
        """Build from a parsed TOML document (the format of :meth:`to_toml`, ``docs/shoulder.md``).

        Parameters
        ----------
        data : mapping
            ``name`` (str), ``[axes]`` with ``b1``, ``d1`` and optionally ``a0``, ``e1`` (three numbers each),
            optionally ``[arcs]`` with ``rho1_deg``, ``rho2_deg``, ``rho3_deg`` (checked against the axes) and
            ``[gears]`` with ``rn1``, ``rn2``, ``rn5``, ``rn6`` and optionally ``rn3``, ``rn4``; ``description``
            is allowed and ignored.
        source : str
            Where the data came from, for error messages.

        Returns
        -------
        ShoulderGeometry

        Raises
        ------
        InvalidParameterError
            One line naming the source, the key and what is wrong with it (unknown keys are named with the allowed
            ones).

        Examples
        --------
        >>> from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
        >>> g = ShoulderGeometry.from_mapping({"name": "flat", "axes": {"b1": [0, 0, 1], "d1": [0, -1, 0]}})
        >>> g.name, g.ratios is None
        ('flat', True)
        """
        where = f"shoulder geometry {source}"
        _check_keys(where, "the file", data, _FILE_KEYS)
        name = data.get("name")
        if not isinstance(name, str) or not name.strip():
            raise InvalidParameterError(f"{where}: needs a name (a non-empty string), got {name!r}")
        axes = _table(where, data, "axes", required=True)
        _check_keys(where, "[axes]", axes, ("a0", "b1", "d1", "e1"))
        vectors = {}
        for key in ("a0", "b1", "d1", "e1"):
            if key in axes:
                vectors[key] = _numbers(where, f"[axes] {key}", axes[key], 3)
            elif key in ("b1", "d1"):
                raise InvalidParameterError(f"{where}: [axes] needs {key} (three numbers)")
        ratios = None
        gears = _table(where, data, "gears", required=False)
        if gears is not None:
            _check_keys(where, "[gears]", gears, ("rn1", "rn2", "rn5", "rn6", "rn3", "rn4"))
            for key in ("rn1", "rn2", "rn5", "rn6"):
                if key not in gears:
                    raise InvalidParameterError(f"{where}: [gears] needs {key} (a positive number)")
            values = {key: _number(where, f"[gears] {key}", gears[key]) for key in gears}
            try:
                ratios = GearRatios(**values)
            except InvalidParameterError as exc:
                raise InvalidParameterError(f"{where}: [gears] {exc}") from None
        try:
            geometry = cls(**vectors, name=name, ratios=ratios)
        except InvalidParameterError as exc:
            raise InvalidParameterError(f"{where}: {exc}") from None
        arcs = _table(where, data, "arcs", required=False)
        if arcs is not None:
            keys = ("rho1_deg", "rho2_deg", "rho3_deg")
            _check_keys(where, "[arcs]", arcs, keys)
            have = np.degrees(geometry.arcs)
            for i, key in enumerate(keys):
                if key in arcs:
                    given = _number(where, f"[arcs] {key}", arcs[key])
                    if not abs(given - have[i]) <= FILE_ARC_TOLERANCE_DEG:
                        raise InvalidParameterError(
                            f"{where}: [arcs] {key} = {given:.9g} but the axes give {have[i]:.9g} deg "
                            f"(limit: within {FILE_ARC_TOLERANCE_DEG:g} deg)"
                        )
        return geometry

    @classmethod
    def from_toml(cls, path: str | Path) -> ShoulderGeometry:
        """Load and validate a geometry TOML file (see :meth:`from_mapping`).

        Parameters
        ----------
        path : str or Path
            The file.

        Returns
        -------
        ShoulderGeometry

        Raises
        ------
        InvalidParameterError
            The file cannot be read, is not TOML, or its content is wrong: one line naming the file and the reason
            (for an unreadable file, also the built-in names :func:`load_shoulder` accepts instead).

        Examples
        --------
        >>> import pathlib, tempfile
        >>> from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry, load_shoulder
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "mine.toml"
        >>> _ = path.write_text(load_shoulder("thesis-static-2").to_toml())
        >>> ShoulderGeometry.from_toml(path).name
        'thesis-static-2'
        """
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise InvalidParameterError(
                f"shoulder geometry {str(p)!r} is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
                f"{exc.start})"
            ) from None
        except OSError as exc:
            reason = exc.strerror if exc.strerror else str(exc)
            raise InvalidParameterError(
                f"shoulder geometry {str(p)!r} cannot be read ({reason}); give a TOML file or one of "
                f"{', '.join(BUILTIN_GEOMETRIES)}"
            ) from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InvalidParameterError(f"shoulder geometry {str(p)!r} is not valid TOML: {exc}") from None
        return cls.from_mapping(data, source=repr(str(p)))


#: How far the link arcs written in a geometry file (``[arcs]``, degrees) may be from those of its axes. The thesis
#: prints its arcs to 6 decimals, and its 6-decimal axes reproduce them to 5e-5 deg; 1e-4 deg accepts them and
#: catches an edited axis.
FILE_ARC_TOLERANCE_DEG = 1e-4

_FILE_KEYS = ("name", "description", "axes", "arcs", "gears")


def _check_keys(where: str, table: str, data: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    unknown = [k for k in data if k not in allowed]
    if unknown:
        raise InvalidParameterError(f"{where}: unknown key {unknown[0]!r} in {table} (allowed: {', '.join(allowed)})")


def _table(where: str, data: Mapping[str, Any], key: str, required: bool) -> Mapping[str, Any] | None:
    value = data.get(key)
    if value is None and not required:
        return None
    if not isinstance(value, Mapping):
        raise InvalidParameterError(f"{where}: needs a [{key}] table, got {value!r}")
    return value


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidParameterError(f"{where}: {key} must be a finite number, got {value!r}")
    return float(value)


def _numbers(where: str, key: str, value: Any, count: int) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != count:
        raise InvalidParameterError(f"{where}: {key} must be a list of {count} numbers, got {value!r}")
    return [_number(where, key, v) for v in value]


def _index(number: int, count: int) -> int:
    if isinstance(number, bool) or not isinstance(number, (int, np.integer)) or not 1 <= number <= count:
        raise InvalidParameterError(f"thesis solution number must be 1..{count}, got {number!r}")
    return int(number) - 1


@dataclass(frozen=True, eq=False)
class ThesisKinematicSolution:
    """A kinematic-synthesis solution as the thesis prints it (§3.3.2): ``phi``, ``eta`` for j = 2..7 (rad).

    Attributes
    ----------
    name : str
    b1, d1 : ndarray, shape (3,)
        As printed (6 decimals, not normalised).
    phi, eta : ndarray, shape (6,)

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_kinematic_solutions
    >>> thesis_kinematic_solutions()[0].b1.tolist()
    [0.596453, 0.415912, -0.686484]
    """

    name: str
    b1: NDArray
    d1: NDArray
    phi: NDArray
    eta: NDArray


@dataclass(frozen=True, eq=False)
class ThesisStaticSolution:
    """A static-synthesis solution as the thesis prints it (§4.5); angles for j = 2..5 (rad).

    Attributes
    ----------
    name : str
    b1, d1 : ndarray, shape (3,)
        As printed.
    psi, alpha, theta_a, theta_c, theta_e : ndarray, shape (4,)
        The arm and gear angles for j = 2..5 (rad).
    ratios : ndarray, shape (4,)
        ``(R_n1, R_n2, R_n5, R_n6)``.
    rho : ndarray, shape (3,)
        The printed link arcs (rad).
    cones : ndarray, shape (6,)
        The printed cone angles ``(rho_D2, rho_G, rho_H, rho_J, rho_K, rho_L)`` (rad), with solution 3's ``rho_L``
        as printed (a typo for 24.505851 deg: ``docs/deviations.md`` S7).

    Examples
    --------
    >>> import math
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_static_solutions
    >>> round(math.degrees(thesis_static_solutions()[2].cones[-1]), 6)
    4.505851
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
    """The three kinematic-synthesis solutions of §3.3.2 as printed.

    Returns
    -------
    tuple of ThesisKinematicSolution

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_kinematic_solutions
    >>> [s.name for s in thesis_kinematic_solutions()]
    ['solution 1', 'solution 2', 'solution 3']
    """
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
    """The four static-synthesis solutions of §4.5 as printed.

    Returns
    -------
    tuple of ThesisStaticSolution

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_static_solutions
    >>> thesis_static_solutions()[3].ratios.tolist()
    [1.0, 1.0, 1.0, 1.0]
    """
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


def _builtins() -> dict[str, ShoulderGeometry]:
    out = {}
    for i, sol in enumerate(thesis_kinematic_solutions(), start=1):
        out[f"thesis-kinematic-{i}"] = ShoulderGeometry(b1=sol.b1, d1=sol.d1, name=f"thesis-kinematic-{i}")
    for i, sol in enumerate(thesis_static_solutions(), start=1):
        out[f"thesis-static-{i}"] = ShoulderGeometry(
            b1=sol.b1, d1=sol.d1, name=f"thesis-static-{i}", ratios=GearRatios.from_sequence(sol.ratios)
        )
    return out


#: The thesis's geometries by name: its kinematic-synthesis solutions ``thesis-kinematic-1..3`` (§3.3.2, no gears)
#: and its static-synthesis solutions ``thesis-static-1..4`` (§4.5, with their bevel ratios), a0 and e1 its own.
BUILTIN_GEOMETRIES: dict[str, ShoulderGeometry] = _builtins()


def load_shoulder(name_or_path: str | Path, *, files: bool = True) -> ShoulderGeometry:
    """A built-in geometry by name (:data:`BUILTIN_GEOMETRIES`) or one loaded from a TOML file.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in name such as ``"thesis-static-1"`` (case and surrounding blanks ignored), or the path of a TOML
        file in the format of :meth:`ShoulderGeometry.to_toml` (``docs/shoulder.md``, "Geometry files").
    files : bool
        Whether a path may be read; ``False`` accepts built-in names only (for a server, which must not open a
        file that a client names).

    Returns
    -------
    ShoulderGeometry

    Raises
    ------
    InvalidParameterError
        One line: an unknown name (naming it and the built-in names), or a file that cannot be read or is wrong
        (see :meth:`ShoulderGeometry.from_toml`).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> g = load_shoulder("thesis-static-3")
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "saved.toml"
    >>> _ = path.write_text(g.to_toml())
    >>> back = load_shoulder(path)
    >>> back.name, bool(abs(back.b1 - g.b1).max() < 1e-15), back.ratios == g.ratios
    ('thesis-static-3', True, True)
    >>> load_shoulder("thesis-static-9")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    rehabkit.errors.InvalidParameterError: shoulder geometry must be one of thesis-kinematic-1, ... 'thesis-static-9'
    """
    if isinstance(name_or_path, str) and name_or_path.strip().lower() in BUILTIN_GEOMETRIES:
        return BUILTIN_GEOMETRIES[name_or_path.strip().lower()]
    if not isinstance(name_or_path, (str, Path)):
        raise InvalidParameterError(f"shoulder geometry must be a name or a path, got {name_or_path!r}")
    path = Path(name_or_path)
    if files and (path.suffix.lower() == ".toml" or path.exists()):
        return ShoulderGeometry.from_toml(path)
    allowed = ", ".join(BUILTIN_GEOMETRIES)
    raise InvalidParameterError(
        f"shoulder geometry must be one of {allowed}{' or a TOML file' if files else ''}, got {str(name_or_path)!r}"
    )
