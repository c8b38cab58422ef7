"""Parameters of the fixed-hip biped: segments, legs, joint limits (biped thesis §3.2, Tables 3.3, 4.2, 5.2).

The biped is link 0, the hip (pelvis, length 2L), welded to the world, and two
planar 3-link legs hanging from it: the right leg (SPD, joints 1–3, hip joint
at x0 = +L) and the left leg (SPI, joints 4–6, at x0 = -L). Each leg is
thigh, shank and foot with revolute hip, knee and ankle joints whose axes are
all lateral (x0), so the legs move in the sagittal plane (thesis §3.1–3.3,
Figs. 3.1–3.3).

Conventions (the DH parameters of Tables 3.1–3.2 and the base-to-hip
transforms (3.7), (3.17) of the thesis; docs/biped.md), used by every module
of this package:

* joint vector ``q = [right hip, right knee, right ankle, left hip, left knee,
  left ankle]`` = ``[theta1 .. theta6]``, in rad; knee and ankle angles are
  relative to the proximal link;
* base frame {0}: x0 lateral towards the right leg, y0 forward, z0 up;
  gravity along -z0;
* ``q = 0``: both legs hang straight down, all links collinear along -z0;
  a positive angle swings the distal link forward (+y0), so hip flexion and
  ankle dorsiflexion (toes up) are positive and anatomical knee flexion is a
  *negative* knee angle.

A segment's ``com`` is the distance of its centre of mass from the proximal
joint along the link (the thesis's ``l_ci``), and ``inertia`` its moment of
inertia about the lateral axis through the centre of mass (``I_i``, footnote 7).
These are the numbers anthropometric tables give per segment, so a model for a
person is ``BipedModel.from_segments(thigh, shank, foot, ...)``.

Examples
--------
>>> from rehabkit.mechanisms.biped.model import load_biped
>>> model = load_biped("p-a")
>>> model.name, round(model.right.mass, 5), model.right.thigh.length
('P-A', 2.98311, 0.2568)
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.bounds import Bound
from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.biped import _lumped_parameters

__all__ = [
    "SEGMENT_NAMES",
    "JOINT_NAMES",
    "Segment",
    "Leg",
    "JointLimits",
    "BipedModel",
    "BUILTIN_MODELS",
    "load_biped",
    "check_joint_angles",
    "as_joint_array",
    "MODEL_BOUNDS",
]

MODEL_BOUNDS: dict[str, Bound] = {
    "length": Bound("segment length", "m", 0.01, 2.0),
    "mass": Bound("segment mass", "kg", 0.0, 100.0, open_lower=True),
    "inertia": Bound("segment inertia", "kg m^2", 0.0, 10.0, open_lower=True),
    "hip_half_width": Bound("hip half-width L", "m", 0.0, 1.0, open_lower=True),
    "gravity": Bound("gravity", "m/s^2", 0.0, 100.0),
    "pelvis_mass": Bound("pelvis mass", "kg", 0.0, 200.0),
}
"""The physical intervals of :class:`Segment` and :class:`BipedModel` (SI).

* ``length``: each link, 1 cm to 2 m (the thesis's 8 to 26 cm; de Leva's thigh of a 2.1-m adult is 0.51 m);
* ``mass``: each link, (0, 100] kg (the thesis's thigh is 1.6 kg, the thigh of a 150-kg adult 21 kg);
* ``inertia``: each link about its centre of mass, (0, 10] kg m^2 (a 100-kg, 1-m bar is 8.3 kg m^2);
* ``hip_half_width``: (0, 1] m; ``gravity``: [0, 100] m/s^2 (up to ten times the Earth's);
* ``pelvis_mass``: [0, 200] kg.
"""

#: The three links of a leg, proximal first.
SEGMENT_NAMES = ("thigh", "shank", "foot")
#: The six joints in the order of the joint vector ``q``.
JOINT_NAMES = ("right hip", "right knee", "right ankle", "left hip", "left knee", "left ankle")

#: Angles this close beyond a limit (rad) are accepted: a limit written in
#: degrees and converted back and forth must not reject itself.
LIMIT_TOLERANCE = 1e-12

# unit suffix -> factor to SI, per quantity (TOML keys carry their unit)
_LENGTH_UNITS = {"_m": 1.0, "_cm": 1e-2, "_mm": 1e-3}
_MASS_UNITS = {"_kg": 1.0, "_g": 1e-3}
_INERTIA_UNITS = {"_kg_m2": 1.0, "_g_cm2": 1e-7}
_ANGLE_UNITS = {"_deg": math.pi / 180.0, "_rad": 1.0}


def _number(quantity: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidParameterError(f"{quantity} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidParameterError(f"{quantity} must be finite, got {v}")
    return v


def _positive(quantity: str, value: Any, unit: str) -> float:
    v = _number(quantity, value)
    if v <= 0.0:
        raise InvalidParameterError(f"{quantity} must be positive, got {v:.6g} {unit} (limit > 0)")
    return v


def _bounded(key: str, quantity: str, value: Any) -> float:
    """``value`` as a number within ``MODEL_BOUNDS[key]``, the message naming ``quantity``."""
    bound = MODEL_BOUNDS[key]
    v = _number(quantity, value)
    if v <= 0.0:  # a sign error says so
        raise InvalidParameterError(f"{quantity} must be positive, got {v:.6g} {bound.unit} (limit > 0)")
    return bound.check(v, quantity)


@dataclass(frozen=True)
class Segment:
    """One link of a leg (thesis Table 3.3), SI units.

    Parameters
    ----------
    length : float
        Joint-to-joint length, the DH ``a_i`` (m): thigh hip→knee ``l1``,
        shank knee→ankle ``l2``, foot ankle→foot end ``l3``. Positive.
    mass : float
        Mass ``m_i`` (kg), positive.
    com : float
        Distance ``l_ci`` of the centre of mass from the proximal joint along
        the link (m), in ``[0, length]``.
    inertia : float
        Moment of inertia ``I_i`` about the lateral axis through the centre of
        mass (kg m^2), positive.
    name : str, optional
        Used in messages ("right thigh").

    Raises
    ------
    InvalidParameterError
        A value that is not a finite number, a length, mass or inertia that is not positive or beyond
        :data:`MODEL_BOUNDS`, or a centre of mass outside ``[0, length]``.

    Examples
    --------
    >>> thigh = Segment(length=0.2568, mass=1.59103, com=0.1284, inertia=0.0191822, name="thigh")
    >>> thigh.com / thigh.length
    0.5
    >>> Segment(0.2568, 1.59103, 0.3, 0.0191822, name="thigh")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: thigh centre-of-mass distance ... [0, length = 0.2568 m], got 0.3 m
    """

    length: float
    mass: float
    com: float
    inertia: float
    name: str = "segment"

    def __post_init__(self) -> None:
        n = self.name
        object.__setattr__(self, "length", _bounded("length", f"{n} length", self.length))
        object.__setattr__(self, "mass", _bounded("mass", f"{n} mass", self.mass))
        object.__setattr__(self, "inertia", _bounded("inertia", f"{n} inertia", self.inertia))
        com = _number(f"{n} centre-of-mass distance", self.com)
        if not 0.0 <= com <= self.length:
            raise InvalidParameterError(
                f"{n} centre-of-mass distance from the proximal joint must be in [0, length = {self.length:.6g} m], "
                f"got {com:.6g} m"
            )
        object.__setattr__(self, "com", com)

    @classmethod
    def coerce(cls, value: Any, name: str) -> Segment:
        """A :class:`Segment` from a Segment, a mapping (length, mass, com, inertia) or a 4-sequence.

        Parameters
        ----------
        value : Segment, mapping or sequence
            A :class:`Segment` (renamed to ``name`` if needed), a mapping with exactly the keys
            ``length``, ``mass``, ``com`` and ``inertia``, or ``(length, mass, com, inertia)``, SI.
        name : str
            The segment's name, used in messages.

        Returns
        -------
        Segment

        Raises
        ------
        InvalidParameterError
            ``value`` has another form, missing or unknown keys, or invalid numbers.

        Examples
        --------
        >>> Segment.coerce((0.228, 0.88747, 0.114, 0.0070339), "right shank")
        Segment(length=0.228, mass=0.88747, com=0.114, inertia=0.0070339, name='right shank')
        """
        if isinstance(value, Segment):
            return value if value.name == name else replace(value, name=name)
        if isinstance(value, Mapping):
            unknown = set(value) - {"length", "mass", "com", "inertia"}
            missing = {"length", "mass", "com", "inertia"} - set(value)
            if unknown or missing:
                raise InvalidParameterError(
                    f"{name}: a segment mapping needs exactly length, mass, com, inertia "
                    f"(missing {sorted(missing)}, unknown {sorted(unknown)})"
                )
            return cls(**value, name=name)
        if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, str) and len(value) == 4:
            return cls(*(v.item() if isinstance(v, np.generic) else v for v in value), name=name)
        raise InvalidParameterError(
            f"{name} must be a Segment, a mapping or (length, mass, com, inertia), got {value!r}"
        )


@dataclass(frozen=True)
class Leg:
    """Thigh, shank and foot of one leg (links 1–3 or 4–6 of thesis Table 3.3).

    Parameters
    ----------
    thigh, shank, foot : Segment
        The links from the hip down.

    Raises
    ------
    InvalidParameterError
        A link that is not a :class:`Segment`.

    Examples
    --------
    >>> leg = load_biped().right
    >>> round(leg.mass, 5), leg.lengths.tolist()
    (2.98311, [0.2568, 0.228, 0.08])
    """

    thigh: Segment
    shank: Segment
    foot: Segment

    def __post_init__(self) -> None:
        for name in SEGMENT_NAMES:
            if not isinstance(getattr(self, name), Segment):
                raise InvalidParameterError(f"leg {name} must be a Segment, got {getattr(self, name)!r}")

    @property
    def segments(self) -> tuple[Segment, Segment, Segment]:
        """``(thigh, shank, foot)``, proximal first."""
        return (self.thigh, self.shank, self.foot)

    @property
    def mass(self) -> float:
        """``m1 + m2 + m3`` (kg)."""
        return self.thigh.mass + self.shank.mass + self.foot.mass

    @property
    def lengths(self) -> NDArray:
        """``(l1, l2, l3)`` (m)."""
        return np.array([s.length for s in self.segments])

    def raw_parameters(self, gravity: float) -> tuple[float, ...]:
        """The parameters of the leg's dynamics in the order of ``derive.RAW_PARAMETER_NAMES``.

        Parameters
        ----------
        gravity : float
            Magnitude ``g`` of gravity (m/s^2).

        Returns
        -------
        tuple of float
            ``(l1, l2, lc1, lc2, lc3, m1, m2, m3, I1, I2, I3, g)``, the symbols of thesis
            Table 3.3 that enter M, C and g (the foot length ``l3`` does not).

        Examples
        --------
        >>> [round(x, 6) for x in load_biped().right.raw_parameters(9.81)[:5]]
        [0.2568, 0.228, 0.1284, 0.114, 0.0361]
        """
        t, s, f = self.segments
        return (t.length, s.length, t.com, s.com, f.com, t.mass, s.mass, f.mass,
                t.inertia, s.inertia, f.inertia, gravity)  # fmt: skip


def _interval(quantity: str, value: Any) -> tuple[float, float]:
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
        raise InvalidParameterError(f"{quantity} limits must be (lower, upper) in rad, got {value!r}")
    lo, hi = _number(f"{quantity} lower limit", value[0]), _number(f"{quantity} upper limit", value[1])
    if not -math.pi <= lo < hi <= math.pi:
        raise InvalidParameterError(
            f"{quantity} limits must satisfy -180 <= lower < upper <= 180 deg, got "
            f"[{math.degrees(lo):.6g}, {math.degrees(hi):.6g}] deg"
        )
    return (lo, hi)


@dataclass(frozen=True)
class JointLimits:
    """Allowed joint angles ``(lower, upper)`` in rad, the same for both legs.

    The default is the anatomical range of motion of thesis §2.7.1
    (Figs. 2.16–2.18) in the robot's sign convention: hip extension 15° to
    flexion 140° (``[-15°, 140°]``); knee hyper-extension 10° to flexion 140°
    (flexion is a negative angle: ``[-140°, 10°]``); ankle plantar flexion 55°
    to dorsiflexion 20° (``[-55°, 20°]``, the largest values of the quoted
    ranges). :meth:`table_5_2` gives the narrower simulator input ranges of
    Table 5.2 (docs/deviations.md, B12).

    Parameters
    ----------
    hip, knee, ankle : tuple of float, optional
        ``(lower, upper)`` of the joint (rad), ``-pi <= lower < upper <= pi``.

    Raises
    ------
    InvalidParameterError
        A limit that is not a pair of finite numbers in that order and range.

    Examples
    --------
    >>> import numpy as np
    >>> limits = JointLimits()
    >>> np.degrees(limits.knee).round(6).tolist()
    [-140.0, 10.0]
    >>> bool(limits.contains(np.radians([90, -90, 0, -15, 0, 20])))
    True
    """

    hip: tuple[float, float] = (math.radians(-15.0), math.radians(140.0))
    knee: tuple[float, float] = (math.radians(-140.0), math.radians(10.0))
    ankle: tuple[float, float] = (math.radians(-55.0), math.radians(20.0))

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _interval(f.name, getattr(self, f.name)))

    @classmethod
    def anatomical(cls) -> JointLimits:
        """The anatomical ranges of thesis §2.7.1 (the default).

        Returns
        -------
        JointLimits

        Examples
        --------
        >>> JointLimits.anatomical() == JointLimits()
        True
        """
        return cls()

    @classmethod
    def table_5_2(cls) -> JointLimits:
        """Table 5.2, the simulator's input ranges: hip [-15°, 90°], knee [-90°, 0°], ankle [-25°, 20°].

        Returns
        -------
        JointLimits

        Examples
        --------
        >>> import numpy as np
        >>> np.degrees(JointLimits.table_5_2().upper).round(6).tolist()
        [90.0, 0.0, 20.0, 90.0, 0.0, 20.0]
        """
        return cls.from_degrees(hip=(-15.0, 90.0), knee=(-90.0, 0.0), ankle=(-25.0, 20.0))

    @classmethod
    def from_degrees(cls, **limits_deg: tuple[float, float]) -> JointLimits:
        """Build from ``hip=(lo, hi)``, ``knee=...``, ``ankle=...`` in degrees; omitted joints keep the default.

        Parameters
        ----------
        **limits_deg : tuple of float
            ``(lower, upper)`` per joint (deg), keyed ``hip``, ``knee`` or ``ankle``.

        Returns
        -------
        JointLimits

        Raises
        ------
        InvalidParameterError
            An unknown joint or an invalid limit.

        Examples
        --------
        >>> import math
        >>> JointLimits.from_degrees(hip=(-10, 100)).hip == (math.radians(-10), math.radians(100))
        True
        """
        unknown = set(limits_deg) - {f.name for f in fields(cls)}
        if unknown:
            raise InvalidParameterError(f"unknown joints {sorted(unknown)}; use hip, knee, ankle")
        return cls(**{k: tuple(math.radians(_number(f"{k} limit", x)) for x in _pair(k, v))
                      for k, v in limits_deg.items()})  # fmt: skip

    @property
    def lower(self) -> NDArray:
        """Lower limits of the 6 joints ``[right hip, knee, ankle, left hip, knee, ankle]`` (rad)."""
        lo = [self.hip[0], self.knee[0], self.ankle[0]]
        return np.array(lo + lo)

    @property
    def upper(self) -> NDArray:
        """Upper limits of the 6 joints (rad)."""
        hi = [self.hip[1], self.knee[1], self.ankle[1]]
        return np.array(hi + hi)

    def contains(self, q: ArrayLike) -> NDArray:
        """True where every angle of ``q`` (..., 6) is within the limits.

        Parameters
        ----------
        q : array_like, shape (..., 6)
            Joint angles (rad), ordered as :data:`JOINT_NAMES`.

        Returns
        -------
        ndarray of bool, shape (...)
            One value per joint vector; an angle within 1e-12 rad beyond a limit counts as inside.

        Raises
        ------
        InvalidParameterError
            ``q`` is not (..., 6) or not finite.

        Examples
        --------
        >>> import numpy as np
        >>> JointLimits().contains(np.radians([[0, 0, 0, 0, 0, 0], [150, 0, 0, 0, 0, 0]])).tolist()
        [True, False]
        """
        a = as_joint_array(q, "q")
        return np.all((a >= self.lower - LIMIT_TOLERANCE) & (a <= self.upper + LIMIT_TOLERANCE), axis=-1)


def _pair(name: str, value: Any) -> tuple[Any, Any]:
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
        raise InvalidParameterError(f"{name} limits must be (lower, upper), got {value!r}")
    return value[0], value[1]


@dataclass(frozen=True)
class BipedModel:
    """The fixed-hip biped: two legs, hip half-width, gravity, joint limits (SI, model only: no state).

    Parameters
    ----------
    right, left : Leg
        The legs (SPD, SPI). The thesis uses the same parameters for both;
        they may differ (a brace, a prosthesis).
    hip_half_width : float, optional
        ``L`` (m), the hip joints sit at x0 = +-L. It does not enter the
        dynamics; the thesis never prints it, and 0.10 m is a placeholder
        (docs/biped.md).
    gravity : float, optional
        Magnitude ``g`` of gravity along -z0 (m/s^2), >= 0.
    limits : JointLimits, optional
        Joint limits (default: the anatomical ranges of thesis §2.7.1).
    pelvis_mass : float, optional
        ``m0`` (kg), reported only: the hip is fixed, K0 = U0 = 0
        (eqs. 3.24, 3.37). 0 when unknown.
    name, description : str, optional
        Labels.

    Raises
    ------
    InvalidParameterError
        A leg that is not a :class:`Leg`, limits that are not
        :class:`JointLimits`, a non-positive half-width, negative gravity or
        pelvis mass.

    Notes
    -----
    The lumped parameters (Property 1, eq. 2.38 of the biped thesis: M, C and
    g are linear in them) that the dynamics kernels use are computed once on
    creation (:attr:`lumped_parameters`).

    Examples
    --------
    >>> model = BipedModel.from_segments((0.2568, 1.59103, 0.1284, 0.0191822), (0.228, 0.88747, 0.114, 0.0070339),
    ...                                  (0.08, 0.50461, 0.0361, 0.0016189))
    >>> model.lumped_parameters.shape, round(model.total_mass, 5)
    ((2, 9), 5.96622)
    """

    right: Leg
    left: Leg
    hip_half_width: float = 0.10
    gravity: float = 9.81
    limits: JointLimits = field(default_factory=JointLimits)
    pelvis_mass: float = 0.0
    name: str = "custom"
    description: str = ""

    def __post_init__(self) -> None:
        for side in ("right", "left"):
            if not isinstance(getattr(self, side), Leg):
                raise InvalidParameterError(f"{side} leg must be a Leg, got {getattr(self, side)!r}")
        if not isinstance(self.limits, JointLimits):
            raise InvalidParameterError(f"limits must be JointLimits, got {self.limits!r}")
        object.__setattr__(self, "hip_half_width", _bounded("hip_half_width", "hip half-width L", self.hip_half_width))
        gravity = _number("gravity", self.gravity)
        if gravity < 0.0:
            raise InvalidParameterError(f"gravity must be >= 0 (it acts along -z0), got {gravity:.6g} m/s^2")
        object.__setattr__(self, "gravity", MODEL_BOUNDS["gravity"].check(gravity))
        pelvis = _number("pelvis mass", self.pelvis_mass)
        if pelvis < 0.0:
            raise InvalidParameterError(f"pelvis mass must be >= 0, got {pelvis:.6g} kg")
        object.__setattr__(self, "pelvis_mass", MODEL_BOUNDS["pelvis_mass"].check(pelvis))
        raw = np.array([leg.raw_parameters(gravity) for leg in self.legs])
        theta = np.array([_lumped_parameters.lumped_parameters(*row) for row in raw])
        raw.flags.writeable = False
        theta.flags.writeable = False
        object.__setattr__(self, "_raw", raw)
        object.__setattr__(self, "_theta", theta)

    # -- derived quantities -------------------------------------------------

    @property
    def legs(self) -> tuple[Leg, Leg]:
        """``(right, left)``, in the order of the joint vector.

        Examples
        --------
        >>> [leg.thigh.name for leg in load_biped().legs]
        ['right thigh', 'left thigh']
        """
        return (self.right, self.left)

    @property
    def raw_parameters(self) -> NDArray:
        """(2, 12) raw parameters per leg, columns as ``derive.RAW_PARAMETER_NAMES`` (read-only).

        Row 0 is the right leg, row 1 the left (:meth:`Leg.raw_parameters`).
        """
        return self._raw  # type: ignore[attr-defined]

    @property
    def lumped_parameters(self) -> NDArray:
        """(2, 9) lumped parameters ``theta_k`` per leg (read-only).

        Their expressions are ``_lumped_parameters.LUMPED_PARAMETER_EXPRESSIONS``:
        the parameter combinations in which M, C and g are linear (Property 1,
        eq. 2.38 of the biped thesis), derived by :mod:`.derive`.

        Examples
        --------
        >>> load_biped().lumped_parameters[0, -3:].round(4).tolist()  # the gravity terms G1, G2, G3 (N m)
        [5.511, 2.1211, 0.1787]
        """
        return self._theta  # type: ignore[attr-defined]

    @property
    def total_mass(self) -> float:
        """Both legs and the pelvis (kg).

        Examples
        --------
        >>> round(load_biped().total_mass, 5)
        6.641
        """
        return self.right.mass + self.left.mass + self.pelvis_mass

    # -- construction -------------------------------------------------------

    @classmethod
    def from_segments(
        cls,
        thigh: Any,
        shank: Any,
        foot: Any,
        *,
        left: tuple[Any, Any, Any] | None = None,
        hip_half_width: float = 0.10,
        gravity: float = 9.81,
        limits: JointLimits | None = None,
        pelvis_mass: float = 0.0,
        name: str = "custom",
        description: str = "",
    ) -> BipedModel:
        """A model from per-segment numbers, e.g. those of an anthropometric table.

        Each segment is a :class:`Segment`, a mapping with keys ``length``,
        ``mass``, ``com`` (from the proximal joint) and ``inertia`` (about the
        centre of mass), or the 4-tuple ``(length, mass, com, inertia)``, SI.
        Both legs get the same segments unless ``left = (thigh, shank, foot)``.

        Parameters
        ----------
        thigh, shank, foot : Segment, mapping or sequence
            The right leg's links (and the left's unless ``left`` is given).
        left : tuple, optional
            ``(thigh, shank, foot)`` of the left leg, in the same forms.
        hip_half_width, gravity, pelvis_mass, name, description
            As in :class:`BipedModel`.
        limits : JointLimits, optional
            Default: the anatomical ranges (:class:`JointLimits`).

        Returns
        -------
        BipedModel

        Raises
        ------
        InvalidParameterError
            Any invalid segment (:meth:`Segment.coerce`) or model parameter.

        Examples
        --------
        >>> thigh = {"length": 0.42, "mass": 10.6, "com": 0.17, "inertia": 0.2}
        >>> model = BipedModel.from_segments(thigh, (0.43, 3.2, 0.19, 0.04), (0.1, 1.0, 0.04, 0.004), name="adult")
        >>> model.left.thigh
        Segment(length=0.42, mass=10.6, com=0.17, inertia=0.2, name='left thigh')
        """
        right = Leg(*(Segment.coerce(s, f"right {n}") for s, n in zip((thigh, shank, foot), SEGMENT_NAMES)))
        left_segments = (thigh, shank, foot) if left is None else left
        if len(left_segments) != 3:
            raise InvalidParameterError(f"left must be (thigh, shank, foot), got {len(left_segments)} items")
        left_leg = Leg(*(Segment.coerce(s, f"left {n}") for s, n in zip(left_segments, SEGMENT_NAMES)))
        return cls(
            right=right,
            left=left_leg,
            hip_half_width=hip_half_width,
            gravity=gravity,
            limits=JointLimits() if limits is None else limits,
            pelvis_mass=pelvis_mass,
            name=name,
            description=description,
        )

    def with_limits(self, limits: JointLimits) -> BipedModel:
        """The same model with other joint limits.

        Parameters
        ----------
        limits : JointLimits
            The new limits.

        Returns
        -------
        BipedModel
            A copy; the model itself is frozen.

        Examples
        --------
        >>> narrow = load_biped().with_limits(JointLimits.table_5_2())
        >>> narrow.limits == JointLimits.table_5_2(), narrow.right == load_biped().right
        (True, True)
        """
        return replace(self, limits=limits)

    # -- I/O ----------------------------------------------------------------

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "biped") -> BipedModel:
        """Build from a parsed TOML document (see ``rehabkit/data/biped/*.toml``).

        Tables ``[thigh]``, ``[shank]``, ``[foot]`` hold ``length``, ``mass``,
        ``com`` and ``inertia`` with a unit suffix (``_m``/``_cm``/``_mm``,
        ``_kg``/``_g``, ``_kg_m2``/``_g_cm2``); ``[left.thigh]`` etc. override
        entries for the left leg. ``[pelvis]`` has ``half_width`` and ``mass``,
        ``[joint_limits]`` ``hip``, ``knee``, ``ankle`` as ``[lower, upper]``
        with ``_deg`` or ``_rad``; ``gravity_m_s2`` is top level.

        Parameters
        ----------
        data : mapping
            The parsed document.
        source : str, optional
            Named in error messages (a file name) and the default model name.

        Returns
        -------
        BipedModel

        Raises
        ------
        InvalidParameterError
            A missing table, an unknown key, a key without a unit suffix, two
            units for one quantity, or an invalid value.

        Examples
        --------
        >>> data = {"thigh": {"length_m": 0.42, "mass_kg": 10.6, "com_m": 0.17, "inertia_kg_m2": 0.2},
        ...         "shank": {"length_cm": 43, "mass_kg": 3.2, "com_cm": 19, "inertia_kg_m2": 0.04},
        ...         "foot": {"length_mm": 100, "mass_g": 1000, "com_mm": 40, "inertia_g_cm2": 40000},
        ...         "left": {"foot": {"mass_kg": 1.2}}, "joint_limits": {"knee_deg": [-120, 0]}}
        >>> model = BipedModel.from_mapping(data, source="example")
        >>> model.right.shank.length, model.left.foot.mass, model.name
        (0.43, 1.2, 'example')
        >>> BipedModel.from_mapping({**data, "foot": {"length": 0.1}})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        rehabkit.errors.InvalidParameterError: biped: unknown keys in [foot]: ['length'] ...
        """
        if not isinstance(data, Mapping):
            raise InvalidParameterError(f"{source}: expected a TOML table, got {type(data).__name__}")
        known = {"name", "description", "gravity_m_s2", "pelvis", "joint_limits", "left", *SEGMENT_NAMES}
        _reject_unknown(source, "the top level", data, known)
        right = []
        for seg in SEGMENT_NAMES:
            table = data.get(seg)
            if not isinstance(table, Mapping):
                raise InvalidParameterError(f"{source}: missing [{seg}] table")
            right.append(_segment_values(source, f"[{seg}]", table))
        left_data = data.get("left", {})
        if not isinstance(left_data, Mapping):
            raise InvalidParameterError(f"{source}: [left] must be a table of segment overrides")
        _reject_unknown(source, "[left]", left_data, set(SEGMENT_NAMES))
        left = []
        for seg, values in zip(SEGMENT_NAMES, right):
            override = left_data.get(seg, {})
            if not isinstance(override, Mapping):
                raise InvalidParameterError(f"{source}: [left.{seg}] must be a table")
            left.append({**values, **_segment_values(source, f"[left.{seg}]", override, partial=True)})
        pelvis = data.get("pelvis", {})
        if not isinstance(pelvis, Mapping):
            raise InvalidParameterError(f"{source}: [pelvis] must be a table")
        _reject_unknown(
            source, "[pelvis]", pelvis, _suffixed("half_width", _LENGTH_UNITS) | _suffixed("mass", _MASS_UNITS)
        )
        half_width = _quantity(source, "[pelvis]", pelvis, "half_width", _LENGTH_UNITS, default=0.10)
        pelvis_mass = _quantity(source, "[pelvis]", pelvis, "mass", _MASS_UNITS, default=0.0)
        gravity = _number(f"{source}: gravity_m_s2", data.get("gravity_m_s2", 9.81))
        limits_data = data.get("joint_limits", {})
        if not isinstance(limits_data, Mapping):
            raise InvalidParameterError(f"{source}: [joint_limits] must be a table")
        joints = ("hip", "knee", "ankle")
        _reject_unknown(
            source, "[joint_limits]", limits_data, set().union(*(_suffixed(j, _ANGLE_UNITS) for j in joints))
        )
        limit_kwargs = {}
        for joint in joints:
            found = [(s, f) for s, f in _ANGLE_UNITS.items() if joint + s in limits_data]
            if len(found) > 1:
                raise InvalidParameterError(f"{source}: give only one of {joint}_deg, {joint}_rad in [joint_limits]")
            if found:
                suffix, factor = found[0]
                lo, hi = _pair(f"{source}: {joint}{suffix}", limits_data[joint + suffix])
                limit_kwargs[joint] = (
                    _number(f"{joint}{suffix}", lo) * factor,
                    _number(f"{joint}{suffix}", hi) * factor,
                )
        return cls.from_segments(
            *right,
            left=tuple(left),
            hip_half_width=half_width,
            gravity=gravity,
            limits=JointLimits(**limit_kwargs),
            pelvis_mass=pelvis_mass,
            name=str(data.get("name", source)),
            description=str(data.get("description", "")),
        )

    @classmethod
    def from_toml(cls, path: str | Path) -> BipedModel:
        """Load and validate a biped TOML file.

        Parameters
        ----------
        path : str or Path
            A TOML file in the format of :meth:`from_mapping`.

        Returns
        -------
        BipedModel
            Named after the file's ``name`` key, or the path.

        Raises
        ------
        InvalidParameterError
            The file cannot be read, is not TOML, or holds invalid parameters.

        Examples
        --------
        >>> import tempfile
        >>> from pathlib import Path
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     path = Path(folder) / "legs.toml"
        ...     _ = path.write_text(load_biped().to_toml(), encoding="utf-8")
        ...     model = BipedModel.from_toml(path)
        >>> model.right == load_biped().right
        True
        """
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise InvalidParameterError(f"cannot read biped file '{p}': {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise InvalidParameterError(
                f"biped file '{p}' is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset {exc.start})"
            ) from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InvalidParameterError(f"biped file '{p}' is not valid TOML: {exc}") from None
        return cls.from_mapping(data, source=str(p))

    def to_toml(self) -> str:
        """The model as a TOML document (SI keys) that :meth:`from_toml` reads back.

        Returns
        -------
        str
            ``[left.*]`` tables appear only for segments that differ from the right leg's.

        Examples
        --------
        >>> for line in load_biped().to_toml().splitlines()[8:13]:
        ...     print(line)
        [thigh]
        length_m = 0.2568
        mass_kg = 1.59103
        com_m = 0.12840000000000001
        inertia_kg_m2 = 0.019182209999999998
        """
        import tomli_w  # the TOML writer: any name or description stays valid TOML

        doc: dict[str, Any] = {"name": str(self.name), "description": str(self.description),
                               "gravity_m_s2": float(self.gravity),
                               "pelvis": {"half_width_m": float(self.hip_half_width),
                                          "mass_kg": float(self.pelvis_mass)}}  # fmt: skip
        for seg in SEGMENT_NAMES:
            doc[seg] = _segment_table(getattr(self.right, seg))
        left = {}
        for seg in SEGMENT_NAMES:
            r, lft = getattr(self.right, seg), getattr(self.left, seg)
            if (r.length, r.mass, r.com, r.inertia) != (lft.length, lft.mass, lft.com, lft.inertia):
                left[seg] = _segment_table(lft)
        if left:
            doc["left"] = left
        doc["joint_limits"] = {f"{joint}_rad": [float(v) for v in getattr(self.limits, joint)]
                               for joint in ("hip", "knee", "ankle")}  # fmt: skip
        return tomli_w.dumps(doc)


def _segment_table(s: Segment) -> dict[str, float]:
    return {"length_m": float(s.length), "mass_kg": float(s.mass), "com_m": float(s.com),
            "inertia_kg_m2": float(s.inertia)}  # fmt: skip


def _suffixed(key: str, units: Mapping[str, float]) -> set[str]:
    return {key + s for s in units}


def _reject_unknown(source: str, where: str, table: Mapping[str, Any], known: set[str]) -> None:
    unknown = set(table) - known
    if unknown:
        raise InvalidParameterError(f"{source}: unknown keys in {where}: {sorted(unknown)} (known: {sorted(known)})")


_SEGMENT_QUANTITIES = (("length", _LENGTH_UNITS), ("mass", _MASS_UNITS), ("com", _LENGTH_UNITS),
                       ("inertia", _INERTIA_UNITS))  # fmt: skip


def _quantity(source: str, where: str, table: Mapping[str, Any], key: str, units: Mapping[str, float],
              default: float | None = None) -> float | None:  # fmt: skip
    found = [(s, f) for s, f in units.items() if key + s in table]
    if len(found) > 1:
        raise InvalidParameterError(f"{source}: give only one of {sorted(key + s for s in units)} in {where}")
    if not found:
        if default is None:
            return None
        return default
    suffix, factor = found[0]
    return _number(f"{source}: {where} {key}{suffix}", table[key + suffix]) * factor


def _segment_values(source: str, where: str, table: Mapping[str, Any], partial: bool = False) -> dict[str, float]:
    _reject_unknown(source, where, table, set().union(*(_suffixed(k, u) for k, u in _SEGMENT_QUANTITIES)))
    values = {}
    for key, units in _SEGMENT_QUANTITIES:
        v = _quantity(source, where, table, key, units)
        if v is None:
            if not partial:
                raise InvalidParameterError(
                    f"{source}: {where} needs {key} with a unit suffix, one of {sorted(key + s for s in units)}"
                )
            continue
        values[key] = v
    return values


def _builtin(name: str) -> BipedModel:
    text = resources.files("rehabkit.data.biped").joinpath(f"{name}.toml").read_text(encoding="utf-8")
    return BipedModel.from_mapping(tomllib.loads(text), source=name)


#: The built-in parameter sets, by name: ``p-a`` is Table 4.2 of the biped
#: thesis with the link lengths P-A (``rehabkit/data/biped/p-a.toml``, which
#: lists its assumptions; the thesis never prints its link lengths).
BUILTIN_MODELS: dict[str, BipedModel] = {n: _builtin(n) for n in ("p-a",)}


def load_biped(spec: str | Path | BipedModel = "p-a") -> BipedModel:
    """A built-in model by name (``p-a``), a model loaded from a TOML file, or ``spec`` itself if a model.

    Parameters
    ----------
    spec : str, Path or BipedModel, optional
        A key of :data:`BUILTIN_MODELS` (case-insensitive), a TOML file
        (:meth:`BipedModel.from_toml`), or a model, returned as it is.

    Returns
    -------
    BipedModel

    Raises
    ------
    InvalidParameterError
        ``spec`` is neither a built-in name nor an existing TOML file, or the file is invalid.

    Examples
    --------
    >>> load_biped().name, load_biped("P-A") is load_biped()
    ('P-A', True)
    >>> load_biped("nonexistent")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: biped model must be one of ['p-a'] or a TOML file, got 'nonexistent'
    """
    if isinstance(spec, BipedModel):
        return spec
    key = str(spec).strip().lower()
    if key in BUILTIN_MODELS:
        return BUILTIN_MODELS[key]
    if key.endswith(".toml") or Path(spec).exists():
        return BipedModel.from_toml(spec)
    raise InvalidParameterError(
        f"biped model must be one of {sorted(BUILTIN_MODELS)} or a TOML file, got {str(spec)!r}"
    )


def as_joint_array(values: ArrayLike, quantity: str = "q") -> NDArray:
    """``values`` as a float array of shape (..., 6), finite; InvalidParameterError otherwise.

    Parameters
    ----------
    values : array_like, shape (..., 6)
        Joint values ordered as :data:`JOINT_NAMES`.
    quantity : str, optional
        Its name in error messages.

    Returns
    -------
    ndarray, shape (..., 6)
        ``values`` as floats (not copied if already a float array).

    Raises
    ------
    InvalidParameterError
        Not numeric, the last axis not of length 6, or a value not finite (the message names the joint).

    Examples
    --------
    >>> as_joint_array([0, 1, 2, 3, 4, 5]).dtype
    dtype('float64')
    >>> as_joint_array([0, 0, float("nan"), 0, 0, 0], "qd")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: qd (right ankle) must be finite, got nan
    """
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{quantity} must be numeric with shape (..., 6), got {values!r}") from None
    if a.ndim == 0 or a.shape[-1] != 6:
        raise InvalidParameterError(
            f"{quantity} must have shape (..., 6) ordered [right hip, knee, ankle, left hip, knee, ankle], "
            f"got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise InvalidParameterError(f"{quantity} ({JOINT_NAMES[bad[-1]]}) must be finite, got {a[tuple(bad)]}")
    return a


def check_joint_angles(model: BipedModel, q: ArrayLike) -> NDArray:
    """Validate joint angles ``q`` (..., 6) in rad against ``model.limits``; return them as an array.

    Parameters
    ----------
    model : BipedModel
        Its :attr:`~BipedModel.limits` are checked.
    q : array_like, shape (..., 6)
        Joint angles (rad), ordered as :data:`JOINT_NAMES`.

    Returns
    -------
    ndarray, shape (..., 6)
        ``q`` as a float array.

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite.
    LimitExceededError
        An angle is beyond its limit; the message names the joint, its value
        and the limit in degrees (thesis Table 5.2 validation of the inputs).

    Examples
    --------
    >>> import numpy as np
    >>> check_joint_angles(load_biped(), np.radians([90, 0, 20, -15, -90, -25])).shape
    (6,)
    >>> check_joint_angles(load_biped(), np.radians([0, 20, 0, 0, 0, 0]))
    Traceback (most recent call last):
    ...
    rehabkit.errors.LimitExceededError: right knee angle 20 deg is beyond its upper limit 10 deg (range [-140, 10] deg)
    """
    a = as_joint_array(q, "q")
    lo, hi = model.limits.lower, model.limits.upper
    below = a < lo - LIMIT_TOLERANCE
    above = a > hi + LIMIT_TOLERANCE
    if np.any(below | above):
        index = tuple(np.argwhere(below | above)[0])
        joint = index[-1]
        value = a[index]
        side, limit = ("lower", lo[joint]) if below[index] else ("upper", hi[joint])
        raise LimitExceededError(
            f"{JOINT_NAMES[joint]} angle {math.degrees(value):.6g} deg is beyond its {side} limit "
            f"{math.degrees(limit):.6g} deg (range [{math.degrees(lo[joint]):.6g}, {math.degrees(hi[joint]):.6g}] deg)"
        )
    return a
