"""Static synthesis by virtual work, shoulder thesis §4.4-4.5, as printed and corrected (``docs/shoulder.md``).

**The thesis's formulation** (``formulation="thesis"``) adds the virtual-work equations of chapter 4 to the design
equations of the kinematic synthesis and minimises (4.4.52)-(4.4.58)

    FO = f1 + f2 + f3 + f4 + f5 + f6   (+ f7 + f8 + f9 for 90 deg links, (4.5.2)-(4.5.5), its solution 4)

over 30 unknowns ``b1, d1, psi_1j, alpha_1j, theta_A1j, theta_C1j, theta_E1j`` (j = 2..5) and
``R_n1, R_n2, R_n5, R_n6`` (with ``R_n3 = R_n1``, ``R_n4 = R_n2``), with the joint angles from the gears
(4.3.33)-(4.3.35), design equations for j = 2..5, and f4..f6 ``= sum_j (tau_X - k.Q)^2`` for the loaded positions
j = 2, 3, 4, ``tau_X = 0.01 N m``, ``W = (0, 0, +m g)`` and ``r_m = s l e1`` (4.5.1) as its tables use them
(§4.5; ``docs/deviations.md`` S5). Nothing ties ``psi_1j, alpha_1j`` to the precision points: the load term
``Q_G = W_z s l sin(alpha + 2 deg)`` vanishes for ``alpha = -2 deg``, the arm hanging straight down (or 178 deg,
straight up), and that is where every reported solution sits and where a solver goes (S4; the tables of
``docs/shoulder.md``): the 0.01 N m "requirement" is met trivially. ``theta_E1j``, ``psi_15`` and ``alpha_15`` enter
no term of (4.4.52)-(4.4.58).

**The corrected formulation** (``formulation="corrected"``, the default):

* the design equations hold at every precision point (j = 2..7), so the mechanism passes through them all;
* the arm angles are those of the precision points, ``R_z(psi_j) R_y(alpha_j) e1 = e_1j`` (closed form,
  :func:`~rehabkit.mechanisms.shoulder.kinematics.arm_angles_from_direction`), and the load acts at the arm's
  real end: 15 kg at 0.8 m, weight down, in SI (``r_m = l e_1j``), at the horizontal precision points j = 2, 4, 7
  (the thesis loads j = 3, which is 30 deg below horizontal, and leaves the horizontal j = 7 unloaded);
* the bevel ratios are parametrised by the cone angles, which fill each link's arc (4.4.62)-(4.4.63) with every
  cone at least ``min_cone`` (5 deg): every ratio found has a gear set (FOG1 = FOG2 = 0);
* imposing one actuator torque at several positions, as the thesis does, is impossible here: the three holding
  torques always sum to ``W^T L (a0 x e)`` (:func:`~rehabkit.mechanisms.shoulder.statics.torque_sum_bound`),
  which differs between the loaded points. Instead the synthesis minimises the largest holding torque over the
  loaded positions and actuators (epigraph form, SLSQP, constraints = design equations) from seeded kinematic
  solutions; it reaches the bound ``max_j |W^T L (a0 x e_j)| / 3`` (37.88 N m). The spur reduction each motor
  then needs is that torque over its rated 0.01 N m.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares, minimize

from rehabkit.core.lazy import lazy_import
from rehabkit.errors import InvalidParameterError, LimitExceededError
from rehabkit.mechanisms.shoulder.gears import GearCones, GearRatios, actuator_angles, gear_cones
from rehabkit.mechanisms.shoulder.geometry import (
    A0,
    MOTOR_TORQUE,
    PRECISION_POINTS,
    ShoulderGeometry,
    ThesisStaticSolution,
    check_precision_points,
    check_unit_axis,
    link_arcs,
)
from rehabkit.mechanisms.shoulder.kinematics import (
    arm_angles_from_direction,
    arm_direction_from_angles,
    link3_angle_to_reach,
    rotation,
)
from rehabkit.mechanisms.shoulder.statics import (
    LoadCase,
    _coefficients_7_12,
    _torques_from_coefficients,
    holding_torques,
    torque_sum_bound,
)
from rehabkit.mechanisms.shoulder.synthesis import (
    _F_STOP,
    OBJECTIVE_TOLERANCE,
    SynthesisConvergenceError,
    _random_starts,
    _wrap,
    kinematic_objective,
)
from rehabkit.mechanisms.shoulder.velocity import influence_coefficients_from_vectors

# The compiled kernels (and numba) load on first use.
_kernels = lazy_import("rehabkit.mechanisms.shoulder._synthesis_kernels")
_static_kernels = lazy_import("rehabkit.mechanisms.shoulder._static_synthesis_kernels")

__all__ = [
    "THESIS_LOADED",
    "CORRECTED_LOADED",
    "StaticObjectiveTerms",
    "StaticSolution",
    "StaticSynthesisResult",
    "thesis_static_objective",
    "synthesize_static",
]

#: The positions the thesis loads (§4.4): j = 2, 3, 4.
THESIS_LOADED = (2, 3, 4)
#: The horizontal precision points, loaded by the corrected formulation: j = 2, 4, 7.
CORRECTED_LOADED = (2, 4, 7)
_THESIS_POINTS = 5  # design equations for j = 1..5 (§4.4)
_HALF_PI = 0.5 * math.pi


@dataclass(frozen=True, eq=False)
class StaticObjectiveTerms:
    """The parts f1..f9 of the thesis's static objective (4.4.52)-(4.5.5) and what they are made of.

    Attributes
    ----------
    f : dict of str to float
        ``"f1"`` ... ``"f6"`` (and ``"f7"`` ... ``"f9"`` with the right-angle terms).
    design : ndarray, shape (4,)
        The design residuals for j = 2..5.
    torques : ndarray, shape (3, 3)
        The holding torques ``-k.Q`` at the loaded positions (rows j = 2, 3, 4; columns A, C, E) in the thesis's
        units (``s`` N m, §4.4).
    arm : ndarray, shape (3, 3)
        The arm directions ``R_z(psi_j) R_y(alpha_j) e1`` at the loaded positions.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_static_solutions
    >>> from rehabkit.mechanisms.shoulder.static_synthesis import thesis_static_objective
    >>> terms = thesis_static_objective(thesis_static_solutions()[0])
    >>> np.round(np.abs(terms.arm), 4).tolist()  # the arm hangs straight down at every loaded position (S4)
    [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    """

    f: dict[str, float]
    design: NDArray
    torques: NDArray
    arm: NDArray

    @property
    def total(self) -> float:
        """``FO``, the sum of the terms."""
        return float(sum(self.f.values()))


@dataclass(frozen=True)
class _ThesisData:
    a0: NDArray
    pts: NDArray  # j = 1..5
    loaded: tuple[int, ...]
    weight: NDArray
    r_m: NDArray
    tau: float
    model: int
    right_angle_links: bool


def _thesis_data(a0, pts, model, right_angle_links, load: LoadCase | None, tau: float) -> _ThesisData:
    load = LoadCase.thesis() if load is None else load
    return _ThesisData(
        a0=np.asarray(a0, float),
        pts=np.asarray(pts, float)[:_THESIS_POINTS],
        loaded=THESIS_LOADED,
        weight=load.weight,
        r_m=load.lever * np.asarray(pts, float)[0],
        tau=float(tau),
        model={"B": 0, "A": 1}[model],
        right_angle_links=right_angle_links,
    )


def _thesis_parts(x: NDArray, data: _ThesisData):
    """Residual groups of the thesis's static objective at x (30 values, see the module docstring)."""
    b1, d1 = x[0:3], x[3:6]
    psi, alpha = x[6:10], x[10:14]
    ta, tc = x[14:18], x[18:22]
    rn1, rn2, rn5, rn6 = x[26:30]
    n = rn1 * rn2
    r31 = n * rn5 * rn6
    phi = -ta  # (4.3.33)
    eta = n * (ta - tc)  # (4.3.34)
    pts = data.pts
    r_phi = rotation(phi, np.broadcast_to(data.a0, (4, 3)))
    bj = r_phi @ b1
    if data.model == 0:
        dj = np.einsum("kij,kj->ki", r_phi @ rotation(eta, np.broadcast_to(b1, (4, 3))), np.broadcast_to(d1, (4, 3)))
    else:
        dj = np.einsum("kij,j->ki", rotation(eta, bj), d1 - b1) + bj
    design = np.sum((pts[1:] - dj) ** 2, axis=1) - np.sum((pts[0] - d1) ** 2)  # (4.4.46), j = 2..5
    bn = np.concatenate([[b1 @ b1 - 1.0], np.sum(bj**2, axis=1) - 1.0])  # (4.4.47)
    dn = np.concatenate([[d1 @ d1 - 1.0], np.sum(dj**2, axis=1) - 1.0])  # (4.4.48)
    rows = [j - 2 for j in data.loaded]
    k = influence_coefficients_from_vectors(data.a0, bj[rows], dj[rows], pts[1:][rows], psi[rows], b_sign=-1.0).k
    kk = _coefficients_7_12(k, n, r31, n)
    torques = _torques_from_coefficients(kk, data.weight, psi[rows], alpha[rows], data.r_m)  # = -(k.Q)
    tq = data.tau - torques  # f4..f6 terms: k.Q + T = T - tau
    extra = None
    if data.right_angle_links:
        an = data.a0 / np.linalg.norm(data.a0)
        ball = np.vstack([b1, bj])
        dall = np.vstack([d1, dj])
        unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
        f7 = np.arccos(np.clip(unit(ball) @ an, -1, 1)) - _HALF_PI
        f8 = np.arccos(np.clip(np.sum(unit(ball) * unit(dall), axis=1), -1, 1)) - _HALF_PI
        f9 = np.arccos(np.clip(np.sum(unit(dall) * unit(pts), axis=1), -1, 1)) - _HALF_PI
        extra = (f7, f8, f9)
    arm = arm_direction_from_angles(psi[rows], alpha[rows], pts[0])
    return design, bn, dn, tq, extra, torques, arm


def _thesis_vector(x: NDArray, data: _ThesisData) -> NDArray:
    """The residual vector of :func:`thesis_static_objective`, the readable twin of the compiled kernel.

    Its squares sum to FO (4.4.58) (and (4.5.5) with the right-angle terms); the solver evaluates the same vector
    with ``_static_synthesis_kernels.thesis_residuals`` (:func:`_thesis_kernel`), and a test holds the two together.
    """
    design, bn, dn, tq, extra, _, _ = _thesis_parts(x, data)
    parts = [design, bn, dn, tq.T.ravel()]
    if extra is not None:
        parts.extend(extra)
    return np.concatenate(parts)


def _thesis_kernel(data: _ThesisData):
    """A fast residual function for the solver: the compiled twin of :func:`_thesis_vector`."""
    m = 14 + 3 * len(data.loaded) + (15 if data.right_angle_links else 0)
    loaded = np.array([j - 2 for j in data.loaded], dtype=np.int64)
    a0, pts, w, rm = (np.array(v, dtype=float) for v in (data.a0, data.pts, data.weight, data.r_m))

    def fun(x):
        out = np.empty(m)
        problem = (a0, pts, loaded, w, rm, data.tau, data.model, data.right_angle_links)
        _static_kernels.thesis_residuals(np.ascontiguousarray(x, dtype=float), problem, out)
        return out

    return fun


def _thesis_x(sol: ThesisStaticSolution) -> NDArray:
    return np.concatenate([sol.b1, sol.d1, sol.psi, sol.alpha, sol.theta_a, sol.theta_c, sol.theta_e, sol.ratios])


def thesis_static_objective(
    solution: ThesisStaticSolution | ArrayLike,
    *,
    model: str = "B",
    right_angle_links: bool = False,
    a0: ArrayLike = A0,
    precision_points: ArrayLike = PRECISION_POINTS,
    load: LoadCase | None = None,
    motor_torque: float = MOTOR_TORQUE,
) -> StaticObjectiveTerms:
    """The thesis's static objective (4.4.52)-(4.4.58), and (4.5.2)-(4.5.5) with ``right_angle_links``.

    Parameters
    ----------
    solution : ThesisStaticSolution or array_like, shape (30,)
        A solution as printed (§4.5), or the 30 unknowns in the thesis's order.
    model : {"B", "A"}
        Displacement of the d axis (see :mod:`.synthesis`).
    right_angle_links : bool
        Add f7..f9, the 90 deg links of the thesis's solution 4 (4.5.2)-(4.5.5).
    a0, precision_points : array_like
        The ground axis and the precision points (the first five are used, §4.4); default the thesis's.
    load : LoadCase, optional
        Default :meth:`LoadCase.thesis` (``W = +m g k``, ``r_m = s l e1``), which reproduces the thesis
        (``docs/shoulder.md``).
    motor_torque : float
        The imposed actuator torque ``T`` (thesis units).

    Returns
    -------
    StaticObjectiveTerms

    Raises
    ------
    InvalidParameterError
        Not 30 unknowns, or an unknown model.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_static_solutions
    >>> from rehabkit.mechanisms.shoulder.static_synthesis import thesis_static_objective
    >>> terms = thesis_static_objective(thesis_static_solutions()[0])
    >>> round(terms.f["f1"], 3), terms.f["f4"] < 1e-3  # the design equations fail; the torques "hold"
    (1.826, True)
    """
    x = _thesis_x(solution) if isinstance(solution, ThesisStaticSolution) else np.asarray(solution, dtype=float)
    if x.shape != (30,):
        raise InvalidParameterError(f"the thesis's static synthesis has 30 unknowns, got shape {x.shape}")
    if str(model).upper() not in ("A", "B"):
        raise InvalidParameterError(f"displacement model must be 'A' or 'B', got {model!r}")
    data = _thesis_data(a0, precision_points, str(model).upper(), right_angle_links, load, motor_torque)
    design, bn, dn, tq, extra, torques, arm = _thesis_parts(x, data)
    f = {
        "f1": float(design @ design),
        "f2": float(bn @ bn),
        "f3": float(dn @ dn),
        "f4": float(tq[:, 0] @ tq[:, 0]),
        "f5": float(tq[:, 1] @ tq[:, 1]),
        "f6": float(tq[:, 2] @ tq[:, 2]),
    }
    if extra is not None:
        f.update({name: float(v @ v) for name, v in zip(("f7", "f8", "f9"), extra)})
    return StaticObjectiveTerms(f=f, design=design, torques=torques, arm=arm)


@dataclass(frozen=True, eq=False)
class StaticSolution:
    """A static-synthesis solution: the mechanism, its gear ratios and its holding torques.

    Attributes
    ----------
    formulation : str
        ``"thesis"`` or ``"corrected"``.
    objective : float
        FO of the formulation: the thesis's f1 + ... + f6 (+ f7..f9), or the design part f1 + f2 + f3 of the
        corrected one (its torques are minimised, not driven to a target).
    terms : dict
        The named parts of the objective, and for the corrected formulation ``"max_torque_N_m"``.
    b1, d1 : ndarray, shape (3,)
    phi, eta, mu : ndarray, shape (n,)
        Joint angles (rad) at each precision point of the synthesis (j = 1..n, zeros at j = 1).
    psi, alpha : ndarray, shape (n,)
        Arm angles (rad): the thesis's unknowns (zeros at j = 1), or those of the precision points.
    arcs : ndarray, shape (3,)
        Link arcs (rad).
    ratios : GearRatios or None
        ``None`` when the thesis formulation lands on a non-positive ratio (no gear has it); see ``raw_ratios``.
    raw_ratios : ndarray, shape (4,)
        ``(R_n1, R_n2, R_n5, R_n6)`` as solved, whatever their sign.
    cones : GearCones or None
        Cone angles from FOG1/FOG2, ``None`` when the ratios are infeasible on the link arcs.
    actuator_angles : ndarray, shape (n, 3)
        ``(theta_A, theta_C, theta_E)`` (rad) at each precision point, (2.4.67)-(2.4.84).
    loaded : tuple of int
        The loaded precision points (1-based j).
    holding_torques : ndarray, shape (len(loaded), 3)
        Physical holding torques (N m) at gears A, C, E with the arm at the loaded precision points (SI load).
    spur_reductions : ndarray, shape (3,)
        ``max_j |tau_X| / motor torque``: the reduction each motor (0.01 N m) needs.
    arm_directions : ndarray, shape (n, 3)
        ``R_z(psi_j) R_y(alpha_j) e1``; for the thesis formulation (0, 0, -1) at the loaded positions.
    precision_points, a0 : ndarray

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.static_synthesis import synthesize_static
    >>> sol = synthesize_static(seed=0, n_starts=1)[0]
    >>> sol.loaded, round(float(np.max(np.abs(sol.holding_torques))), 2)  # the bound at e_12: 37.88 N m
    ((2, 4, 7), 37.88)
    """

    formulation: str
    objective: float
    terms: dict[str, float]
    b1: NDArray
    d1: NDArray
    phi: NDArray
    eta: NDArray
    mu: NDArray
    psi: NDArray
    alpha: NDArray
    arcs: NDArray
    ratios: GearRatios | None
    raw_ratios: NDArray
    cones: GearCones | None
    actuator_angles: NDArray
    loaded: tuple[int, ...]
    holding_torques: NDArray
    spur_reductions: NDArray
    arm_directions: NDArray
    precision_points: NDArray = field(repr=False)
    a0: NDArray = field(repr=False)

    @property
    def geometry(self) -> ShoulderGeometry:
        """The mechanism as a :class:`ShoulderGeometry`, with its gear ratios (if it has any): ready for
        :meth:`~rehabkit.mechanisms.shoulder.geometry.ShoulderGeometry.to_toml`."""
        return ShoulderGeometry(b1=self.b1, d1=self.d1, a0=self.a0, e1=self.precision_points[0], name="synthesised",
                                ratios=self.ratios)  # fmt: skip

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values with units in the keys.

        Returns
        -------
        dict
            ``formulation``, ``objective``, ``b1``, ``d1``, ``phi_deg``, ``eta_deg``, ``mu_deg``, ``psi_deg``,
            ``alpha_deg``, ``arcs_deg``, ``ratios``, ``cones_deg``, ``loaded``, ``holding_torques_N_m``,
            ``spur_reductions``.
        """
        out = {
            "formulation": self.formulation,
            "objective": float(self.objective),
            "b1": self.b1.tolist(),
            "d1": self.d1.tolist(),
            "phi_deg": np.degrees(self.phi).tolist(),
            "eta_deg": np.degrees(self.eta).tolist(),
            "mu_deg": np.degrees(self.mu).tolist(),
            "psi_deg": np.degrees(self.psi).tolist(),
            "alpha_deg": np.degrees(self.alpha).tolist(),
            "arcs_deg": np.degrees(self.arcs).tolist(),
            "ratios": self.raw_ratios.tolist(),
            "cones_deg": None if self.cones is None else np.degrees(self.cones.as_array()).tolist(),
            "loaded": list(self.loaded),
            "holding_torques_N_m": self.holding_torques.tolist(),
            "spur_reductions": self.spur_reductions.tolist(),
        }
        return out


@dataclass(frozen=True, eq=False)
class StaticSynthesisResult:
    """Solutions of a multi-start static synthesis; iterating, indexing and ``len`` act on :attr:`solutions`.

    Attributes
    ----------
    solutions : list of StaticSolution
    formulation : str
    n_starts : int
    best_objective : float
    seed : int

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.static_synthesis import synthesize_static
    >>> result = synthesize_static(seed=0, n_starts=1)
    >>> len(result), result.formulation
    (1, 'corrected')
    """

    solutions: list[StaticSolution]
    formulation: str
    n_starts: int
    best_objective: float
    seed: int

    def __len__(self) -> int:
        return len(self.solutions)

    def __iter__(self) -> Iterator[StaticSolution]:
        return iter(self.solutions)

    def __getitem__(self, index: int) -> StaticSolution:
        return self.solutions[index]


def _physical_torques(geometry, phi, eta, mu, ratios, loaded, load):
    if ratios is None:
        return np.full((len(loaded), 3), np.nan)
    return np.array([holding_torques(geometry, (phi[j - 1], eta[j - 1], mu[j - 1]), ratios, load) for j in loaded])


def _cones_or_none(arcs, ratios):
    if ratios is None:
        return None
    try:
        return gear_cones(float(arcs[0]), float(arcs[1]), ratios)
    except (LimitExceededError, InvalidParameterError):
        return None


def _finish_thesis(x, data: _ThesisData, pts_all, a0, motor_torque, load_si) -> StaticSolution:
    terms = thesis_static_objective(
        x,
        model="B" if data.model == 0 else "A",
        right_angle_links=data.right_angle_links,
        a0=a0,
        precision_points=pts_all,
        motor_torque=data.tau,
    )
    b1, d1 = x[0:3], x[3:6]
    rn = x[26:30]
    ratios = GearRatios.from_sequence(rn) if np.all(rn > 0) else None
    n21 = rn[0] * rn[1]
    phi = np.concatenate([[0.0], -x[14:18]])
    eta = np.concatenate([[0.0], n21 * (x[14:18] - x[18:22])])
    psi = np.concatenate([[0.0], _wrap(x[6:10])])
    alpha = np.concatenate([[0.0], _wrap(x[10:14])])
    pts = data.pts
    arcs = link_arcs(a0, b1, d1, pts[0])
    # Physical torques at the precision points the mechanism reaches (design equations satisfied): mu to reach e_1j.
    geometry = ShoulderGeometry(b1=b1 / np.linalg.norm(b1), d1=d1 / np.linalg.norm(d1), a0=a0, e1=pts[0])
    mu_reach = np.array([0.0] + [link3_angle_to_reach(geometry, phi[j], eta[j], pts[j]) for j in range(1, len(pts))])
    torques = _physical_torques(geometry, phi, eta, mu_reach, ratios, data.loaded, load_si)
    return StaticSolution(
        formulation="thesis",
        objective=terms.total,
        terms=dict(terms.f),
        b1=b1.copy(),
        d1=d1.copy(),
        phi=_wrap(phi),
        eta=_wrap(eta),
        mu=_wrap(mu_reach),
        psi=psi,
        alpha=alpha,
        arcs=arcs,
        ratios=ratios,
        raw_ratios=np.array(rn, dtype=float),
        cones=_cones_or_none(arcs, ratios),
        # theta_E1j enters no term of the thesis's objective (it stays at its start); the gears' angles are given
        # for the mu that actually carries the arm onto e_1j.
        actuator_angles=np.full((len(pts), 3), np.nan)
        if ratios is None
        else actuator_angles(phi, eta, mu_reach, ratios),
        loaded=data.loaded,
        holding_torques=torques,
        spur_reductions=np.full(3, np.nan) if ratios is None else np.max(np.abs(torques), axis=0) / motor_torque,
        arm_directions=arm_direction_from_angles(psi, alpha, pts[0]),
        precision_points=pts.copy(),
        a0=a0.copy(),
    )


def _synthesize_thesis(rng, n_starts, a0, pts_all, model, right_angle_links, tolerance, motor_torque, load_si):
    data = _thesis_data(a0, pts_all, model, right_angle_links, None, motor_torque)
    fun = _thesis_kernel(data)

    def fun_log(y):  # the same objective with R_n = exp(y[26:30]): ratios stay positive (gears exist)
        return fun(np.concatenate([y[:26], np.exp(y[26:30])]))

    sols, best, done = [], math.inf, 0
    for _ in range(n_starts):
        done += 1
        axes = rng.standard_normal((2, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        y0 = np.concatenate([axes.ravel(), rng.uniform(-np.pi, np.pi, 20), rng.uniform(np.log(0.5), np.log(2.0), 4)])
        res = least_squares(fun_log, y0, method="trf", ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=3000)
        fo = float(res.fun @ res.fun)
        best = min(best, fo)
        if fo < tolerance:
            x = np.concatenate([res.x[:26], np.exp(res.x[26:30])])
            try:
                sols.append(_finish_thesis(x, data, pts_all, a0, motor_torque, load_si))
            except InvalidParameterError:  # parallel successive axes: two joints merged, not a 3R mechanism
                continue
    return sols, best, done


# --- corrected formulation -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _CorrectedData:
    a0: NDArray
    pts: NDArray
    loaded: tuple[int, ...]
    weight: NDArray
    lever: float
    min_cone: float
    arc_limits: tuple[float, float]


def _fractions(u1: float, u2: float) -> NDArray:
    w = np.array([1.0, math.exp(u1), math.exp(u2)])
    return w / w.sum()


def _cones_from_parameters(rho: float, u1: float, u2: float, min_cone: float) -> tuple[float, float, float]:
    """Cone angles with ``first + 2 mid + last = rho`` (4.4.62) and each >= min_cone, from two free parameters.

    The readable twin of ``_static_synthesis_kernels._cone_set``.
    """
    w = _fractions(u1, u2)
    free = rho - 4.0 * min_cone
    return min_cone + free * w[0], min_cone + 0.5 * free * w[1], min_cone + free * w[2]


def _corrected_model(x: NDArray, data: _CorrectedData):
    """Design residuals (model B), holding torques at the loaded points (N m), link arcs and gears at x.

    The readable twin of ``_static_synthesis_kernels.corrected_model``, which the solver calls through
    :class:`_Memo`; returns ``(eq, tau, arcs, (R_n1, R_n2, R_n5, R_n6), cones)`` in the kernel's order.
    """
    n = data.pts.shape[0]
    b1, d1 = x[0:3], x[3:6]
    phi, eta = x[6 : 6 + n - 1], x[6 + n - 1 : 6 + 2 * (n - 1)]
    u = x[6 + 2 * (n - 1) :]
    pts = data.pts
    r_phi = rotation(phi, np.broadcast_to(data.a0, (n - 1, 3)))
    m = r_phi @ rotation(eta, np.broadcast_to(b1, (n - 1, 3)))
    bj = r_phi @ b1
    dj = m @ d1
    design = np.sum((pts[1:] - dj) ** 2, axis=1) - np.sum((pts[0] - d1) ** 2)
    eq = np.concatenate([[b1 @ b1 - 1.0, d1 @ d1 - 1.0], design])
    arcs = link_arcs(data.a0, b1, d1, pts[0])
    rho1, rho2 = float(arcs[0]), float(arcs[1])
    c1 = _cones_from_parameters(rho1, u[0], u[1], data.min_cone)
    c2 = _cones_from_parameters(rho2, u[2], u[3], data.min_cone)
    rn1, rn2 = math.sin(c1[0]) / math.sin(c1[1]), math.sin(c1[1]) / math.sin(c1[2])
    rn5, rn6 = math.sin(c2[0]) / math.sin(c2[1]), math.sin(c2[1]) / math.sin(c2[2])
    n21 = rn1 * rn2
    r31 = n21 * rn5 * rn6
    rows = [j - 2 for j in data.loaded]
    unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
    e = unit(pts[1:][rows])
    bu, du = unit(bj[rows]), unit(dj[rows])
    an = data.a0 / np.linalg.norm(data.a0)
    w = data.weight
    # joint torques tau_q = -W^T L de/dq, then tau_gear = M^-T tau_q (statics.holding_torques)
    t_phi = -data.lever * np.cross(an, e) @ w
    t_eta = -data.lever * np.cross(bu, e) @ w
    t_mu = -data.lever * np.cross(du, e) @ w
    tau = np.column_stack([-t_phi + n21 * t_eta, -n21 * t_eta + r31 * t_mu, -r31 * t_mu])
    return eq, tau, arcs, (rn1, rn2, rn5, rn6), c1 + c2


class _Memo:
    """Evaluate the compiled corrected model once per x for the objective's constraint functions."""

    def __init__(self, data: _CorrectedData) -> None:
        n = data.pts.shape[0]
        self.args = (
            np.array(data.a0, dtype=float),
            np.array(data.pts, dtype=float),
            np.array([j - 2 for j in data.loaded], dtype=np.int64),
            np.array(data.weight, dtype=float),
            float(data.lever),
            float(data.min_cone),
        )
        self.eq = np.empty(n + 1)
        self.tau = np.empty((len(data.loaded), 3))
        self.arcs = np.empty(3)
        self.gears = np.empty(10)
        self.x = None

    def __call__(self, x: NDArray):
        if self.x is None or not np.array_equal(x, self.x):
            self.x = np.array(x, dtype=float)
            _static_kernels.corrected_model(self.x, self.args, (self.eq, self.tau, self.arcs, self.gears))
        # copies: the caller (finite differences) keeps earlier values while this buffer is refilled
        return self.eq.copy(), self.tau.copy(), self.arcs.copy()


def _minimise_worst_torque(x0: NDArray, data: _CorrectedData, max_iterations: int):
    memo = _Memo(data)
    scale = float(np.linalg.norm(data.weight) * data.lever) or 1.0  # torques in units of m g l
    lo, hi = data.arc_limits

    def eq(z):
        return memo(z[:-1])[0]

    def ineq(z):
        _, tau, arcs = memo(z[:-1])
        t = tau.ravel() / scale
        return np.concatenate([z[-1] - t, z[-1] + t, arcs[:2] - lo, hi - arcs[:2]])

    _, tau0, _ = memo(x0)
    z0 = np.concatenate([x0, [np.max(np.abs(tau0)) / scale]])
    grad = np.zeros_like(z0)
    grad[-1] = 1.0
    res = minimize(
        lambda z: z[-1],
        z0,
        jac=lambda z: grad,
        method="SLSQP",
        constraints=[{"type": "eq", "fun": eq}, {"type": "ineq", "fun": ineq}],
        options={"maxiter": max_iterations, "ftol": 1e-12},
    )
    return res


def _polish_design(x: NDArray, data: _CorrectedData) -> NDArray:
    """Re-solve the design equations from x with the compiled solver (keeps the cone parameters)."""
    n = data.pts.shape[0]
    k = 6 + 2 * (n - 1)
    xs, _, _, _ = _kernels.solve_batch(
        np.ascontiguousarray(x[None, :k]), np.array(data.a0), np.array(data.pts), 0, 100, _F_STOP
    )
    return np.concatenate([xs[0], x[k:]])


def _finish_corrected(x, data: _CorrectedData, motor_torque, load_si) -> StaticSolution:
    n = data.pts.shape[0]
    pts, a0 = data.pts, data.a0
    b1 = x[0:3] / np.linalg.norm(x[0:3])
    d1 = x[3:6] / np.linalg.norm(x[3:6])
    phi = np.concatenate([[0.0], _wrap(x[6 : 6 + n - 1])])
    eta = np.concatenate([[0.0], _wrap(x[6 + n - 1 : 6 + 2 * (n - 1)])])
    _, _, arcs, rn, cones = _corrected_model(np.concatenate([b1, d1, x[6:]]), data)
    ratios = GearRatios(*rn)
    geometry = ShoulderGeometry(b1=b1, d1=d1, a0=a0, e1=pts[0])
    mu = np.array([0.0] + [link3_angle_to_reach(geometry, phi[j], eta[j], pts[j]) for j in range(1, n)])
    terms = kinematic_objective(b1, d1, phi, eta, a0, pts, "B")
    torques = _physical_torques(geometry, phi, eta, mu, ratios, data.loaded, load_si)
    arm = np.vstack([np.zeros(2), arm_angles_from_direction(pts[1:], pts[0], branch=1)])
    bound = torque_sum_bound(a0, pts[[j - 1 for j in data.loaded]], load_si)[:, 1]
    return StaticSolution(
        formulation="corrected",
        objective=terms.total,
        terms={
            "f1": terms.f1,
            "f2": terms.f2,
            "f3": terms.f3,
            "max_torque_N_m": float(np.max(np.abs(torques))),
            "torque_bound_N_m": float(np.max(bound)),
        },
        b1=b1,
        d1=d1,
        phi=phi,
        eta=eta,
        mu=_wrap(mu),
        psi=arm[:, 0],
        alpha=arm[:, 1],
        arcs=arcs,
        ratios=ratios,
        raw_ratios=ratios.as_array(),
        cones=GearCones(*cones),
        actuator_angles=actuator_angles(phi, eta, mu, ratios),
        loaded=data.loaded,
        holding_torques=torques,
        spur_reductions=np.max(np.abs(torques), axis=0) / motor_torque,
        arm_directions=arm_direction_from_angles(arm[:, 0], arm[:, 1], pts[0]),
        precision_points=pts.copy(),
        a0=a0.copy(),
    )


def _synthesize_corrected(
    rng, n_starts, a0, pts, loaded, load, *, min_cone, arc_limits, tolerance, motor_torque, max_iterations
):
    data = _CorrectedData(
        a0=a0, pts=pts, loaded=loaded, weight=load.weight, lever=load.lever, min_cone=min_cone, arc_limits=arc_limits
    )
    n = pts.shape[0]
    sols, best, done = [], math.inf, 0
    lo, hi = arc_limits
    starts = _random_starts(rng, n_starts, n)
    cone_starts = rng.normal(0.0, 0.3, (n_starts, 4))
    for i in range(n_starts):
        done += 1
        xs, fo, _, _ = _kernels.solve_batch(starts[i : i + 1], np.array(a0), np.array(pts), 0, 200, _F_STOP)
        x = xs[0]
        if x[0:3] @ a0 < 0:  # b1 on a0's side (the same joint), as in the kinematic synthesis
            x[0:3] *= -1.0
            x[6 + n - 1 : 6 + 2 * (n - 1)] *= -1.0
        arcs = link_arcs(a0, x[0:3], x[3:6], pts[0])
        best = min(best, float(fo[0]))
        if not (fo[0] < tolerance and lo <= arcs[0] <= hi and lo <= arcs[1] <= hi):
            continue
        x = np.concatenate([x, cone_starts[i]])
        res = _minimise_worst_torque(x, data, max_iterations)
        x = _polish_design(res.x[:-1], data)
        sol = _finish_corrected(x, data, motor_torque, load)
        best = min(best, sol.objective)
        ok_arcs = lo - 1e-9 <= sol.arcs[0] <= hi + 1e-9 and lo - 1e-9 <= sol.arcs[1] <= hi + 1e-9
        if res.success and sol.objective < tolerance and ok_arcs:
            sols.append(sol)
    return sols, best, done


def synthesize_static(
    seed: int = 0,
    n_starts: int | None = None,
    *,
    formulation: str = "corrected",
    a0: ArrayLike = A0,
    precision_points: ArrayLike = PRECISION_POINTS,
    loaded: tuple[int, ...] | None = None,
    load: LoadCase | None = None,
    motor_torque: float = MOTOR_TORQUE,
    model: str = "B",
    right_angle_links: bool = False,
    min_cone: float = math.radians(5.0),
    arc_limits: tuple[float, float] = (math.radians(30.0), math.radians(150.0)),
    tolerance: float = OBJECTIVE_TOLERANCE,
    max_iterations: int = 300,
) -> StaticSynthesisResult:
    """Static synthesis from seeded random starts, thesis §4.4-4.5, as printed or corrected (module docstring).

    Parameters
    ----------
    seed : int
        Seed of the ``numpy.random.Generator`` of the starts (reproducible results).
    n_starts : int, optional
        Number of starts (default 4).
    formulation : {"corrected", "thesis"}
        The corrected synthesis (default) or the thesis's objective (4.4.58) as printed.
    a0, precision_points : array_like
        As in :func:`~rehabkit.mechanisms.shoulder.synthesis.synthesize_kinematic`; the thesis formulation uses
        the first five points (§4.4).
    loaded : tuple of int, optional
        Loaded precision points (1-based); default :data:`CORRECTED_LOADED` (2, 4, 7). The thesis formulation
        always loads :data:`THESIS_LOADED` (2, 3, 4).
    load : LoadCase, optional
        The physical load (default 15 kg at 0.8 m, weight down); the thesis formulation uses
        :meth:`LoadCase.thesis` in its objective and this one for the reported holding torques.
    motor_torque : float
        The motors' rated torque (N m), 0.01 (ROB-10551): the thesis formulation imposes it, the spur reductions
        are the holding torques over it.
    model : {"B", "A"}
        Displacement of the d axis in the thesis formulation (the corrected one uses model B).
    right_angle_links : bool
        Thesis formulation: add f7..f9, the 90 deg links of its solution 4 (4.5.2)-(4.5.5).
    min_cone : float
        Corrected formulation: smallest pitch-cone half-angle of any gear (rad).
    arc_limits : (float, float)
        Corrected formulation: bounds on the link arcs rho1, rho2 that carry the gears (rad).
    tolerance : float
        A solution must reach FO (the formulation's) below this.
    max_iterations : int
        SLSQP iterations of the corrected formulation.

    Returns
    -------
    StaticSynthesisResult
        The solutions that converged (and, for the corrected formulation, keep their arcs within the limits).

    Raises
    ------
    InvalidParameterError
        Bad axis, precision points, formulation, loaded positions or limits.
    SynthesisConvergenceError
        No start converged; carries the best objective reached.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.static_synthesis import synthesize_static
    >>> sol = synthesize_static(seed=0, n_starts=1)[0]
    >>> np.round(sol.spur_reductions).tolist()  # 37.88 N m over the motors' 0.01 N m, at each gear
    [3788.0, 3788.0, 3788.0]
    """
    a0 = np.array(check_unit_axis("a0", a0), dtype=float)
    pts = np.array(check_precision_points(precision_points), dtype=float)
    n = pts.shape[0]
    total = 4 if n_starts is None else int(n_starts)
    if total < 1:
        raise InvalidParameterError(f"n_starts must be >= 1, got {n_starts!r}")
    if not (math.isfinite(motor_torque) and motor_torque > 0):
        raise InvalidParameterError(f"motor torque must be positive, got {motor_torque} N m (limit > 0)")
    load = LoadCase() if load is None else load
    rng = np.random.default_rng(seed)
    form = str(formulation).lower()
    if form == "thesis":
        if n < _THESIS_POINTS:
            raise InvalidParameterError(f"the thesis formulation needs 5 precision points, got {n}")
        if str(model).upper() not in ("A", "B"):
            raise InvalidParameterError(f"displacement model must be 'A' or 'B', got {model!r}")
        sols, best, done = _synthesize_thesis(
            rng, total, a0, pts, str(model).upper(), right_angle_links, tolerance, motor_torque, load
        )
    elif form == "corrected":
        loaded = CORRECTED_LOADED if loaded is None else tuple(int(j) for j in loaded)
        if not loaded or any(j < 2 or j > n for j in loaded):
            raise InvalidParameterError(f"loaded positions must be in 2..{n}, got {loaded}")
        lo, hi = (float(v) for v in arc_limits)
        if not (0.0 < min_cone and 4.0 * min_cone < lo < hi < math.pi):
            raise InvalidParameterError(
                f"need 0 < 4 min_cone < low < high < pi for the arc limits, got min_cone = {math.degrees(min_cone):.4g}"
                f" deg, arcs ({math.degrees(lo):.4g}, {math.degrees(hi):.4g}) deg"
            )
        sols, best, done = _synthesize_corrected(
            rng, total, a0, pts, loaded, load, min_cone=float(min_cone), arc_limits=(lo, hi), tolerance=tolerance,
            motor_torque=motor_torque, max_iterations=max_iterations,
        )  # fmt: skip
    else:
        raise InvalidParameterError(f"formulation must be 'corrected' or 'thesis', got {formulation!r}")
    if not sols:
        raise SynthesisConvergenceError(
            f"static synthesis ({form}) did not converge: best objective FO = {best:.3e} after {done} starts "
            f"(limit FO < {tolerance:g})",
            best_objective=best,
            n_starts=done,
        )
    return StaticSynthesisResult(
        solutions=sols, formulation=form, n_starts=done, best_objective=min(s.objective for s in sols), seed=int(seed)
    )
