"""Thigh, shank and foot of a person from stature and body mass (de Leva 1996).

The biped thesis takes its masses and inertias from CAD solids (Table 4.2,
§4.3.1) and never gives a human-scaled leg. This module builds one from
the adjusted Zatsiorsky-Seluyanov parameters of

    P. de Leva (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia
    parameters", *Journal of Biomechanics* 29(9):1223-1230, Table 4.

What is de Leva's and what is ours
----------------------------------
From de Leva's Table 4 (one set for males, one for females), per segment:

* the mean segment length of his sample (mm) between the endpoints he names
  (thigh: hip joint centre HJC -> knee joint centre KJC; shank: KJC -> lateral
  malleolus LMAL; foot: heel HEEL -> tip of the longest toe TTIP);
* the segment mass as a percentage of body mass;
* the longitudinal position of the centre of mass (CoM) as a percentage of
  the segment length, measured from the first ("origin", proximal) endpoint;
* the radii of gyration about the CoM as percentages of the segment length,
  about the sagittal, transverse and longitudinal axes.

The samples behind the table (Zatsiorsky et al., gamma-ray scanning) are young
adults: 100 men of mean stature 1741 mm and mass 73.0 kg, 15 women of mean
stature 1735 mm and mass 61.9 kg (the sample means heading de Leva's Table 4).

Ours: a person's segment **lengths** are de Leva's mean lengths scaled by
``height / mean stature`` of the sample (geometric similarity; de Leva gives no
regression on stature). Masses are ``fraction * body mass``; CoM distances and
radii of gyration are fractions of the scaled length; principal moments about
the CoM are ``mass * (radius of gyration)^2``. Measured segment lengths of a
subject, when available, are better than this proportional scaling.

Axes (our reading; de Leva only names the columns). We take the names as
anatomical axes: the *sagittal* axis runs antero-posteriorly, the *transverse*
axis medio-laterally, the *longitudinal* axis along the segment (for the foot:
heel to toe). The table's own numbers support this reading (the trunk, wider than deep, has its larger
radius in the sagittal column; the head, deeper than wide, in the transverse
one). Flexion-extension in the sagittal plane, the only motion of the biped, is
a rotation about the medio-lateral axis, so :attr:`Segment.inertia_mediolateral`
(the transverse column) is the moment to use for a planar leg. For the thigh the
two columns are equal; for shank and foot the transverse radius is 0.6 and 1.2
points of length smaller than the sagittal one (moments 4.7 % and 9.1 % smaller).

Validity. Stature 1.40-2.10 m and body mass 35-150 kg (adults): the
proportions are those of young adults, segment proportions change during
growth, and scaling a 1.74-m sample beyond that range is an extrapolation that
the table does not support. Values outside raise
:class:`~rehabkit.errors.LimitExceededError`.

Examples
--------
>>> from rehabkit.mechanisms.biped.anthropometry import model_from_person
>>> model = model_from_person(1.75, 75.0, "male")
>>> round(model.right.thigh.length, 4), round(model.right.thigh.mass, 2)
(0.4244, 10.62)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.biped.model import BipedModel, JointLimits

__all__ = [
    "DE_LEVA_1996",
    "DE_LEVA_TABLE_4",
    "HEIGHT_RANGE_M",
    "MASS_RANGE_KG",
    "REFERENCE_MASS_KG",
    "REFERENCE_STATURE_M",
    "SEGMENTS",
    "SEXES",
    "DeLevaCoefficients",
    "Segment",
    "check_person",
    "segments_from_person",
]

#: The source of every coefficient of this module.
DE_LEVA_1996 = (
    "de Leva P. (1996) Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters. "
    "J. Biomech. 29(9):1223-1230, Table 4"
)

#: The two sets of de Leva's Table 4.
SEXES = ("male", "female")
#: The segments of a leg this module scales, proximal first.
SEGMENTS = ("thigh", "shank", "foot")

#: Stature (m) accepted by :func:`segments_from_person`: adults, see the module docstring.
HEIGHT_RANGE_M = (1.40, 2.10)
#: Body mass (kg) accepted by :func:`segments_from_person`.
MASS_RANGE_KG = (35.0, 150.0)

#: Mean stature of de Leva's samples (m): 1741 mm men, 1735 mm women (de Leva 1996, Table 4 headings).
REFERENCE_STATURE_M = {"male": 1.741, "female": 1.735}
#: Mean body mass of de Leva's samples (kg): 73.0 kg men, 61.9 kg women (de Leva 1996, Table 4 headings).
REFERENCE_MASS_KG = {"male": 73.0, "female": 61.9}


@dataclass(frozen=True)
class DeLevaCoefficients:
    """One row of de Leva (1996) Table 4 for one sex (percentages as printed).

    Parameters
    ----------
    proximal : str
        The "origin" endpoint column (HJC, KJC, HEEL).
    distal : str
        The "other" endpoint column (KJC, LMAL, TTIP).
    length_mm : float
        Mean segment length of the sample (mm).
    mass_pct : float
        Segment mass, % of body mass.
    com_pct : float
        Centre of mass from the origin endpoint, % of segment length.
    r_sagittal_pct, r_transverse_pct, r_longitudinal_pct : float
        Radii of gyration about the centre of mass, about the sagittal,
        transverse and longitudinal axes, % of segment length.

    Examples
    --------
    >>> DE_LEVA_TABLE_4["female"]["foot"].com_pct
    40.14
    """

    proximal: str  # "origin" endpoint column
    distal: str  # "other" endpoint column
    length_mm: float  # mean segment length of the sample, mm
    mass_pct: float  # segment mass, % of body mass
    com_pct: float  # CoM from the origin endpoint, % of segment length
    r_sagittal_pct: float  # radius of gyration about the CoM, sagittal axis, % of length
    r_transverse_pct: float  # radius of gyration about the CoM, transverse axis, % of length
    r_longitudinal_pct: float  # radius of gyration about the CoM, longitudinal axis, % of length


# de Leva (1996), Table 4 "Adjusted ... segment inertia parameters", upper part (segments
# defined by joint centres / landmarks). Columns in each row: Endpoints (origin, other) |
# Length (mm) | Mass (%) | CM (%) | r_sag (%) | r_trans (%) | r_long (%).
#: De Leva (1996) Table 4, thigh, shank and foot rows, by sex and segment.
DE_LEVA_TABLE_4: dict[str, dict[str, DeLevaCoefficients]] = {
    "male": {
        # Thigh, males: HJC-KJC | 422.2 | 14.16 | 40.95 | 32.9 | 32.9 | 14.9
        "thigh": DeLevaCoefficients("HJC", "KJC", 422.2, 14.16, 40.95, 32.9, 32.9, 14.9),
        # Shank, males: KJC-LMAL | 434.0 | 4.33 | 44.59 | 25.5 | 24.9 | 10.3
        "shank": DeLevaCoefficients("KJC", "LMAL", 434.0, 4.33, 44.59, 25.5, 24.9, 10.3),
        # Foot, males: HEEL-TTIP | 258.1 | 1.37 | 44.15 | 25.7 | 24.5 | 12.4
        "foot": DeLevaCoefficients("HEEL", "TTIP", 258.1, 1.37, 44.15, 25.7, 24.5, 12.4),
    },
    "female": {
        # Thigh, females: HJC-KJC | 368.5 | 14.78 | 36.12 | 36.9 | 36.4 | 16.2
        "thigh": DeLevaCoefficients("HJC", "KJC", 368.5, 14.78, 36.12, 36.9, 36.4, 16.2),
        # Shank, females: KJC-LMAL | 432.3 | 4.81 | 44.16 | 27.1 | 26.7 | 9.3
        "shank": DeLevaCoefficients("KJC", "LMAL", 432.3, 4.81, 44.16, 27.1, 26.7, 9.3),
        # Foot, females: HEEL-TTIP | 228.3 | 1.29 | 40.14 | 29.9 | 27.9 | 13.9
        "foot": DeLevaCoefficients("HEEL", "TTIP", 228.3, 1.29, 40.14, 29.9, 27.9, 13.9),
    },
}


@dataclass(frozen=True, eq=False)
class Segment:
    """Inertial parameters of one body segment (SI).

    Parameters
    ----------
    name : str
        ``"thigh"``, ``"shank"`` or ``"foot"``.
    length_m : float
        Distance between the segment's endpoints (m).
    mass_kg : float
        Segment mass (kg).
    com_from_proximal_m : float
        Distance of the centre of mass from the proximal endpoint along the
        segment (m): hip joint centre (thigh), knee joint centre (shank),
        **heel** (foot: de Leva's foot runs heel -> toe tip, not from the ankle).
    inertia : ndarray, shape (3,)
        Principal moments about the CoM (kg m^2) about de Leva's (sagittal,
        transverse, longitudinal) axes. Read-only.
    source : str
        Citation of the coefficients.
    proximal, distal : str, optional
        De Leva's endpoint labels (HJC, KJC, LMAL, HEEL, TTIP).

    Raises
    ------
    InvalidParameterError
        A length, mass or distance that is negative or not finite, or
        ``inertia`` not three finite moments >= 0.

    Examples
    --------
    >>> foot = segments_from_person(1.75, 75.0)["foot"]
    >>> foot.proximal, foot.distal, foot.inertia.round(5)
    ('HEEL', 'TTIP', array([0.00457, 0.00415, 0.00106]))
    """

    name: str
    length_m: float
    mass_kg: float
    com_from_proximal_m: float
    inertia: NDArray
    source: str
    proximal: str = ""
    distal: str = ""

    def __post_init__(self) -> None:
        inertia = np.array(self.inertia, dtype=float)
        if inertia.shape != (3,) or not np.all(np.isfinite(inertia)) or np.any(inertia < 0.0):
            raise InvalidParameterError(
                f"{self.name} inertia must be three finite principal moments >= 0 kg m^2, got {self.inertia!r}"
            )
        for key in ("length_m", "mass_kg", "com_from_proximal_m"):
            v = float(getattr(self, key))
            if not (math.isfinite(v) and v >= 0.0):
                raise InvalidParameterError(f"{self.name} {key} must be finite and >= 0, got {v!r}")
            object.__setattr__(self, key, v)
        inertia.setflags(write=False)
        object.__setattr__(self, "inertia", inertia)

    @property
    def inertia_mediolateral(self) -> float:
        """Moment about the CoM for flexion-extension (medio-lateral axis, de Leva's transverse column), kg m^2.

        Examples
        --------
        >>> round(segments_from_person(1.75, 75.0)["shank"].inertia_mediolateral, 5)
        0.03832
        """
        return float(self.inertia[1])

    @property
    def radii_of_gyration_m(self) -> NDArray:
        """``sqrt(I / m)`` about the three axes (m).

        Examples
        --------
        >>> segments_from_person(1.75, 75.0)["thigh"].radii_of_gyration_m.round(4)
        array([0.1396, 0.1396, 0.0632])
        """
        return np.sqrt(self.inertia / self.mass_kg)


def _finite_number(name: str, value: float, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number in {unit}, got {value!r}") from None
    if not math.isfinite(v):
        raise InvalidParameterError(f"{name} must be finite, got {value!r}")
    return v


def check_person(height_m: float, mass_kg: float, sex: str = "male") -> tuple[float, float, str]:
    """Validate stature, body mass and sex for the de Leva scaling.

    Parameters
    ----------
    height_m : float
        Body height (stature), m.
    mass_kg : float
        Body mass, kg.
    sex : {"male", "female"}, optional
        Case and surrounding spaces are ignored.

    Returns
    -------
    tuple of (float, float, str)
        ``(height_m, mass_kg, sex)`` as floats and the normalised sex.

    Raises
    ------
    InvalidParameterError
        Not a finite number, or ``sex`` not ``"male"``/``"female"``.
    LimitExceededError
        Stature outside :data:`HEIGHT_RANGE_M` or mass outside :data:`MASS_RANGE_KG`.

    Examples
    --------
    >>> check_person(1.62, 58, " Female")
    (1.62, 58.0, 'female')
    >>> check_person(2.3, 80)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rehabkit.errors.LimitExceededError: body height 2.3 m is above the limit 2.1 m (de Leva scaling valid ...)
    """
    h = _finite_number("body height", height_m, "m")
    m = _finite_number("body mass", mass_kg, "kg")
    s = str(sex).strip().lower()
    if s not in SEXES:
        raise InvalidParameterError(f"sex must be one of {SEXES} (de Leva gives two tables), got {sex!r}")
    lo, hi = HEIGHT_RANGE_M
    if not lo <= h <= hi:
        limit = lo if h < lo else hi
        raise LimitExceededError(
            f"body height {h:g} m is {'below' if h < lo else 'above'} the limit {limit:g} m "
            f"(de Leva scaling valid for adults {lo:g}-{hi:g} m)"
        )
    lo, hi = MASS_RANGE_KG
    if not lo <= m <= hi:
        limit = lo if m < lo else hi
        raise LimitExceededError(
            f"body mass {m:g} kg is {'below' if m < lo else 'above'} the limit {limit:g} kg "
            f"(de Leva scaling valid for adults {lo:g}-{hi:g} kg)"
        )
    return h, m, s


def segments_from_person(height_m: float, mass_kg: float, sex: str = "male") -> dict[str, Segment]:
    """Thigh, shank and foot of a person of stature ``height_m`` and mass ``mass_kg`` (de Leva 1996, Table 4).

    For each segment ``s`` of :data:`DE_LEVA_TABLE_4` (sex ``sex``)::

        length = length_mm / 1000 * height_m / REFERENCE_STATURE_M[sex]
        mass   = mass_pct / 100 * mass_kg
        com    = com_pct / 100 * length          (from the proximal endpoint)
        I_k    = mass * (r_k_pct / 100 * length)^2,  k = sagittal, transverse, longitudinal

    Parameters
    ----------
    height_m : float
        Body height (stature), m, within :data:`HEIGHT_RANGE_M`.
    mass_kg : float
        Body mass, kg, within :data:`MASS_RANGE_KG`.
    sex : {"male", "female"}, optional
        Which of de Leva's two sets.

    Returns
    -------
    dict of str to Segment
        Keys ``"thigh"``, ``"shank"``, ``"foot"`` (one leg).

    Raises
    ------
    LimitExceededError
        Height or mass outside the documented range (the message names the
        quantity, its value and the limit).
    InvalidParameterError
        Non-numeric or non-finite input, unknown ``sex``.

    Examples
    --------
    >>> legs = segments_from_person(1.75, 75.0)
    >>> [(name, round(s.length_m, 4), round(s.mass_kg, 4)) for name, s in legs.items()]
    [('thigh', 0.4244, 10.62), ('shank', 0.4362, 3.2475), ('foot', 0.2594, 1.0275)]
    """
    h, m, s = check_person(height_m, mass_kg, sex)
    scale = h / REFERENCE_STATURE_M[s]
    out: dict[str, Segment] = {}
    for name in SEGMENTS:
        c = DE_LEVA_TABLE_4[s][name]
        length = c.length_mm * 1e-3 * scale
        mass = c.mass_pct * 1e-2 * m
        radii = np.array([c.r_sagittal_pct, c.r_transverse_pct, c.r_longitudinal_pct]) * 1e-2 * length
        out[name] = Segment(
            name=name,
            length_m=length,
            mass_kg=mass,
            com_from_proximal_m=c.com_pct * 1e-2 * length,
            inertia=mass * radii**2,
            source=f"{DE_LEVA_1996}, {s}s, {name} ({c.proximal}-{c.distal}); length scaled by stature "
            f"{h:g} m / {REFERENCE_STATURE_M[s]:g} m",
            proximal=c.proximal,
            distal=c.distal,
        )
    return out


def model_from_person(
    height_m: float, mass_kg: float, sex: str = "male", limits: JointLimits | None = None
) -> BipedModel:
    """A :class:`~rehabkit.mechanisms.biped.model.BipedModel` with a person's legs (both the same).

    Thigh and shank are de Leva's segments as they are (hip joint centre -> knee -> lateral
    malleolus), with the medio-lateral (transverse) moment about the CoM, the axis of
    flexion-extension. The foot: the biped's model hinges its foot link at the ankle, collinear
    with the shank (the thesis's DH model, Tables 3.1-3.2), while de Leva's foot runs heel ->
    toe tip. rehabkit hinges that segment at its proximal end, so the foot's CoM sits 44 % (men) /
    40 % (women) of the foot length from the joint. The real ankle is above and ahead of the heel,
    so this overstates the foot's CoM distance (by about a third for an average foot) and with it
    the foot's gravity torque, which is below 1 N m for a 1.75-m, 75-kg person. The pelvis mass
    (reported only; the hip is fixed) is 0.

    Parameters
    ----------
    height_m, mass_kg, sex
        As in :func:`segments_from_person`.
    limits : JointLimits, optional
        Default: the anatomical ranges.

    Returns
    -------
    BipedModel
        Named ``"person <height> m <mass> kg (<sex>)"``.

    Raises
    ------
    LimitExceededError
        Height or mass outside the documented range.
    InvalidParameterError
        Non-numeric or non-finite input, unknown ``sex``.

    Examples
    --------
    >>> model = model_from_person(1.62, 58.0, "female")
    >>> model.name, round(model.right.foot.com, 4), round(model.left.shank.inertia, 5)
    ('person 1.62 m 58 kg (female)', 0.0856, 0.0324)
    """
    segs = segments_from_person(height_m, mass_kg, sex)
    parts = [(s.length_m, s.mass_kg, s.com_from_proximal_m, s.inertia_mediolateral)
             for s in (segs["thigh"], segs["shank"], segs["foot"])]  # fmt: skip
    kwargs = {} if limits is None else {"limits": limits}
    return BipedModel.from_segments(
        *parts,
        name=f"person {height_m:g} m {mass_kg:g} kg ({sex})",
        description=f"Legs from {DE_LEVA_1996}, scaled to stature {height_m:g} m and body mass {mass_kg:g} kg",
        **kwargs,
    )


__all__ += ["model_from_person"]
