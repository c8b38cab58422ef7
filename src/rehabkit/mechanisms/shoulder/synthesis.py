"""Kinematic synthesis by displacement matrices, shoulder thesis §3.1-3.3 (validation: ``docs/shoulder.md``).

Rigid-body guidance of the arm point through n precision points ``e_1j`` (the seven of §3.3.1 by default) with
the ground axis ``a0`` fixed. The design equations are (3.3.1)-(3.3.13):

* ``(e_1j - d_1j)^T (e_1j - d_1j) = (e_1 - d_1)^T (e_1 - d_1)``, j = 2..n: link 3's arc stays constant;
* ``(b_1j) = [D_1j](b_1)`` with ``[D_1j] = [[R_{phi_1j,a0}, a0 - R a0], [0, 1]]`` (3.3.10);
* ``(d_1j) = [E_1j](d_1)``: by default **model B**, the rigid motion of link 2,
  ``d_1j = R_{phi_1j,a0} R_{eta_1j,b1} d1``, which is what the position and velocity analyses (2.2.3), (2.3.29)
  use; ``model="A"`` is (3.3.11) taken literally, ``d_1j = R_{eta,b_1j} d1 + b_1j - R_{eta,b_1j} b1``, which is not
  a rigid motion of link 2 (``docs/deviations.md`` S1);
* ``b_1j^T b_1j = 1``, ``d_1j^T d_1j = 1`` (3.3.12)-(3.3.13).

The objective is the thesis's ``FO = f1 + f2 + f3`` (3.3.15)-(3.3.18), the sum of the squared residuals of these
equations, in the 2n + 4 unknowns ``b1, d1, phi_1j, eta_1j`` (18 for n = 7). The thesis calls the system
over-determined (20 equations); under model B it is under-determined: every ``|b_1j| = |b1|`` and every
``|d_1j| = |d1|``, leaving 8 independent equations, so the exact solutions form a 10-dimensional family and a local
solver's answer depends on its start (S3). :func:`synthesize_kinematic` therefore runs a
compiled Levenberg-Marquardt solver (residuals and analytic Jacobian in :mod:`._synthesis_kernels`) from many
seeded random starts and keeps the distinct solutions.

**Distinct solutions.** A joint axis is a line through O: ``(b1, eta)`` and ``(-b1, -eta)`` are the same joint
and give exactly the same motion, and ``d1 -> -d1`` leaves every axis line, and hence the motion, unchanged (the
design equation ``d_1j . e_1j = d1 . e1`` changes sign on both sides; with the printed, 6-decimal precision points
only to ~1e-6, so ``d1`` is reported as solved). Under model B each solution is normalised: ``b1`` and ``d1`` are
scaled to unit length, ``b1`` is taken on the side of ``a0`` (``a0 . b1 >= 0``, so ``rho1 <= 90 deg``, flipping
``eta``), and angles are wrapped to (-pi, pi]. Two solutions are the same mechanism when their ``(b1, +-d1)``, with
the sign of ``d1`` chosen so that ``b1 . d1 >= 0``, differ by at most :data:`DISTINCT_TOLERANCE` in every component
(1e-4 rad: 5.5 micrometres at the 55 mm sphere radius, below any manufacturing tolerance); solutions that differ
only in their joint angles (another way through the same points) are not counted twice. Since exact solutions form
a continuum, nearly every converged start is a new mechanism. The objective reported for a solution is recomputed
from the normalised values it reports.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.lazy import lazy_import
from rehabkit.errors import ConvergenceError, InvalidParameterError
from rehabkit.mechanisms.shoulder.geometry import (
    A0,
    PRECISION_POINTS,
    ShoulderGeometry,
    check_precision_points,
    check_unit_axis,
    link_arcs,
)
from rehabkit.mechanisms.shoulder.kinematics import ChainPositions, chain_positions, rotation

# The compiled solver (and numba) load on first use: importing this module compiles and loads nothing.
_kernels = lazy_import("rehabkit.mechanisms.shoulder._synthesis_kernels")

__all__ = [
    "OBJECTIVE_TOLERANCE",
    "DISTINCT_TOLERANCE",
    "ObjectiveTerms",
    "KinematicSolution",
    "KinematicSynthesisResult",
    "SynthesisConvergenceError",
    "kinematic_objective",
    "kinematic_residuals",
    "kinematic_jacobian",
    "synthesize_kinematic",
    "refine_kinematic_solution",
    "warm_up",
]

#: A solution must reach FO below this. The solver goes on to the rounding floor (FO ~ 1e-27) first.
OBJECTIVE_TOLERANCE = 1e-10
#: Largest component-wise difference of the normalised (b1, d1) of two solutions counted as the same mechanism.
DISTINCT_TOLERANCE = 1e-4
#: The solver stops once FO is below this, the double-precision floor of the residuals (~1e-13 each).
_F_STOP = 1e-26
_MODELS = {"B": 0, "A": 1}
_DEFAULT_STARTS = 64


class SynthesisConvergenceError(ConvergenceError):
    """No start of a synthesis reached the objective tolerance.

    Parameters
    ----------
    message : str
        One line: what did not converge, the best objective and the limit.
    best_objective : float
        The smallest objective any start reached.
    n_starts : int
        How many starts were run.

    Attributes
    ----------
    best_objective : float
    n_starts : int

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.synthesis import SynthesisConvergenceError, synthesize_kinematic
    >>> try:
    ...     synthesize_kinematic(seed=0, n_starts=3, max_iterations=1)
    ... except SynthesisConvergenceError as exc:
    ...     print(exc.n_starts, exc.best_objective > 1e-10)
    3 True
    """

    def __init__(self, message: str, best_objective: float, n_starts: int) -> None:
        super().__init__(message)
        self.best_objective = best_objective
        self.n_starts = n_starts


@dataclass(frozen=True)
class ObjectiveTerms:
    """The parts of the kinematic-synthesis objective, eqs. (3.3.15)-(3.3.18), and the residuals they sum.

    Attributes
    ----------
    f1, f2, f3 : float
        The design term (3.3.15) and the unit-sphere terms of b (3.3.16) and d (3.3.17).
    design : ndarray, shape (n - 1,)
        ``|e_1j - d_1j|^2 - |e_1 - d_1|^2`` for j = 2..n, the design equations (3.3.1).
    unit_b, unit_d : ndarray, shape (n,)
        ``|b_1j|^2 - 1`` and ``|d_1j|^2 - 1`` for j = 1..n, the unit-sphere equations (3.3.12)-(3.3.13).

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.synthesis import kinematic_objective
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_kinematic_solutions
    >>> sol = thesis_kinematic_solutions()[0]  # as printed (it does not solve the equations, S2)
    >>> terms = kinematic_objective(sol.b1, sol.d1, sol.phi, sol.eta)
    >>> round(terms.total, 4), terms.residuals.shape
    (0.682, (20,))
    """

    f1: float
    f2: float
    f3: float
    design: NDArray = field(repr=False)
    unit_b: NDArray = field(repr=False, default_factory=lambda: np.empty(0))
    unit_d: NDArray = field(repr=False, default_factory=lambda: np.empty(0))

    @property
    def total(self) -> float:
        """``FO = f1 + f2 + f3``, eq. (3.3.18)."""
        return self.f1 + self.f2 + self.f3

    @property
    def residuals(self) -> NDArray:
        """``(design, unit_b, unit_d)``: the residual vector r with ``FO = r^T r``, in the solver's order.

        It is the readable twin of the compiled :func:`kinematic_residuals`.
        """
        return np.concatenate([self.design, self.unit_b, self.unit_d])


def _model_code(model: str) -> int:
    try:
        return _MODELS[str(model).upper()]
    except KeyError:
        raise InvalidParameterError(f"displacement model must be 'A' or 'B', got {model!r}") from None


def _angles_after_home(name: str, values: ArrayLike, n: int) -> NDArray:
    """Angles for j = 2..n from an array of n - 1 values, or of n values whose first (j = 1) is 0."""
    v = np.asarray(values, dtype=float)
    if v.shape[-1] == n:
        if np.any(v[..., 0] != 0.0):
            raise InvalidParameterError(f"{name}_11 must be 0 (position 1 is the home position), got {v[..., 0]}")
        v = v[..., 1:]
    if v.shape[-1] != n - 1:
        raise InvalidParameterError(f"{name} needs {n - 1} values (j = 2..{n}) or {n}, got shape {v.shape}")
    return v


def _moving_axes(b1, d1, phi, eta, a0, model_code):
    """b_1j and d_1j (..., n-1, 3) for batches of (b1, d1) (..., 3) and angles (..., n-1)."""
    b1 = np.asarray(b1, float)[..., None, :]
    d1 = np.asarray(d1, float)[..., None, :]
    r_phi = rotation(phi, np.broadcast_to(a0, phi.shape + (3,)))
    bj = np.einsum("...ij,...j->...i", r_phi, b1)
    if model_code == 0:
        r_eta = rotation(eta, np.broadcast_to(b1, eta.shape + (3,)))
        dj = np.einsum("...ij,...j->...i", r_phi @ r_eta, d1)
    else:
        r_eta = rotation(eta, bj)
        dj = np.einsum("...ij,...j->...i", r_eta, d1 - b1) + bj
    return bj, dj


def kinematic_objective(
    b1: ArrayLike,
    d1: ArrayLike,
    phi: ArrayLike,
    eta: ArrayLike,
    a0: ArrayLike = A0,
    precision_points: ArrayLike = PRECISION_POINTS,
    model: str = "B",
) -> ObjectiveTerms:
    """The objective FO of the kinematic synthesis at given values, eqs. (3.3.15)-(3.3.18).

    A plain numpy evaluation, independent of the compiled solver; use it to evaluate printed solutions.

    Parameters
    ----------
    b1, d1 : array_like, shape (3,)
        Home directions of the moving axes (not normalised: their norms enter f2 and f3).
    phi, eta : array_like
        ``phi_1j``, ``eta_1j`` (rad) for j = 2..n, or for j = 1..n with ``phi_11 = eta_11 = 0``.
    a0 : array_like
        The ground axis (normalised inside the rotation).
    precision_points : array_like, shape (n, 3)
        ``e_1j``; the first is the home arm direction ``e_1``.
    model : {"B", "A"}
        The displacement of ``d`` (see the module docstring).

    Returns
    -------
    ObjectiveTerms
        f1, f2, f3 and the residuals they sum.

    Raises
    ------
    InvalidParameterError
        Angles of the wrong length, a non-zero angle at j = 1, or an unknown model.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.synthesis import kinematic_objective
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_kinematic_solutions
    >>> sol = thesis_kinematic_solutions()[0]  # as printed (it does not solve the equations, S2)
    >>> round(kinematic_objective(sol.b1, sol.d1, sol.phi, sol.eta).total, 4)  # FO, model B
    0.682
    >>> round(kinematic_objective(sol.b1, sol.d1, sol.phi, sol.eta, model="A").total, 3)  # (3.3.11) literally
    1.578
    """
    pts = np.asarray(precision_points, dtype=float)
    n = pts.shape[0]
    phi = _angles_after_home("phi", phi, n)
    eta = _angles_after_home("eta", eta, n)
    b1 = np.asarray(b1, dtype=float)
    d1 = np.asarray(d1, dtype=float)
    bj, dj = _moving_axes(b1, d1, phi, eta, np.asarray(a0, float), _model_code(model))
    design = np.sum((pts[1:] - dj) ** 2, axis=-1) - np.sum((pts[0] - d1) ** 2)  # (3.3.1), j = 2..n
    unit_b = np.concatenate([[b1 @ b1 - 1.0], np.sum(bj**2, axis=-1) - 1.0])  # (3.3.12), j = 1..n
    unit_d = np.concatenate([[d1 @ d1 - 1.0], np.sum(dj**2, axis=-1) - 1.0])  # (3.3.13), j = 1..n
    f1 = float(np.sum(design**2))
    f2 = float((b1 @ b1 - 1.0) ** 2 + np.sum((np.sum(bj**2, axis=-1) - 1.0) ** 2))
    f3 = float((d1 @ d1 - 1.0) ** 2 + np.sum((np.sum(dj**2, axis=-1) - 1.0) ** 2))
    return ObjectiveTerms(f1, f2, f3, design, unit_b, unit_d)


def _pack(b1, d1, phi, eta, n) -> NDArray:
    return np.concatenate(
        [
            np.asarray(b1, float),
            np.asarray(d1, float),
            _angles_after_home("phi", phi, n),
            _angles_after_home("eta", eta, n),
        ]
    )


def kinematic_residuals(
    x: ArrayLike, a0: ArrayLike = A0, precision_points: ArrayLike = PRECISION_POINTS, model: str = "B"
) -> NDArray:
    """The residual vector r (3n - 1) at ``x = (b1, d1, phi_12..1n, eta_12..1n)``: ``FO = r^T r`` (compiled).

    The compiled twin of ``kinematic_objective(...).residuals``, in the same order: design (j = 2..n), |b|^2 - 1
    and |d|^2 - 1 (j = 1..n).

    Parameters
    ----------
    x : array_like, shape (2n + 4,)
    a0 : array_like, shape (3,)
    precision_points : array_like, shape (n, 3)
    model : {"B", "A"}

    Returns
    -------
    ndarray, shape (3n - 1,)

    Raises
    ------
    InvalidParameterError
        An unknown model.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.synthesis import kinematic_residuals
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_kinematic_solutions
    >>> sol = thesis_kinematic_solutions()[0]  # as printed (it does not solve the equations, S2)
    >>> r = kinematic_residuals(np.concatenate([sol.b1, sol.d1, sol.phi, sol.eta]))
    >>> r.shape, round(float(r @ r), 4)
    ((20,), 0.682)
    """
    pts = np.ascontiguousarray(precision_points, dtype=float)
    n = pts.shape[0]
    x = np.ascontiguousarray(x, dtype=float)
    r = np.empty(3 * n - 1)
    jac = np.empty((3 * n - 1, 2 * n + 4))
    _kernels.residual_jacobian(x, np.ascontiguousarray(a0, dtype=float), pts, _model_code(model), r, jac, False)
    return r


def kinematic_jacobian(
    x: ArrayLike, a0: ArrayLike = A0, precision_points: ArrayLike = PRECISION_POINTS, model: str = "B"
) -> NDArray:
    """The analytic Jacobian ``dr/dx`` (3n - 1, 2n + 4) of :func:`kinematic_residuals` (compiled).

    Parameters
    ----------
    x : array_like, shape (2n + 4,)
    a0 : array_like, shape (3,)
    precision_points : array_like, shape (n, 3)
    model : {"B", "A"}

    Returns
    -------
    ndarray, shape (3n - 1, 2n + 4)

    Raises
    ------
    InvalidParameterError
        An unknown model.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.synthesis import kinematic_jacobian
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_kinematic_solutions
    >>> sol = thesis_kinematic_solutions()[0]  # as printed (it does not solve the equations, S2)
    >>> kinematic_jacobian(np.concatenate([sol.b1, sol.d1, sol.phi, sol.eta])).shape
    (20, 18)
    """
    pts = np.ascontiguousarray(precision_points, dtype=float)
    n = pts.shape[0]
    x = np.ascontiguousarray(x, dtype=float)
    r = np.empty(3 * n - 1)
    jac = np.empty((3 * n - 1, 2 * n + 4))
    _kernels.residual_jacobian(x, np.ascontiguousarray(a0, dtype=float), pts, _model_code(model), r, jac, True)
    return jac


def _wrap(angle: NDArray) -> NDArray:
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


@dataclass(frozen=True, eq=False)
class KinematicSolution:
    """One mechanism that passes through every precision point.

    Attributes
    ----------
    objective : float
        FO (3.3.18) at the reported values.
    b1, d1 : ndarray, shape (3,)
        Home directions of the moving axes (unit).
    phi, eta, mu : ndarray, shape (n,)
        Joint angles (rad) at each precision point j = 1..n (``phi[0] = eta[0] = mu[0] = 0``, the home position):
        ``phi_1j`` about a0 and ``eta_1j`` about b are the synthesis unknowns; ``mu_1j`` about d is the link-3 angle
        that then carries the arm onto ``e_1j``.
    arcs : ndarray, shape (3,)
        Link arcs ``(rho1, rho2, rho3)`` (rad), eqs. (4.4.59)-(4.4.61).
    a0 : ndarray, shape (3,)
    precision_points : ndarray, shape (n, 3)
    model : str
        The displacement model, "B" (rigid, default) or "A" (literal 3.3.11).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic
    >>> sol = synthesize_kinematic(seed=0, n_solutions=1)[0]
    >>> bool(sol.objective < 1e-10), np.round(np.degrees(sol.arcs), 2).tolist()
    (True, [63.01, 62.63, 72.33])
    """

    objective: float
    b1: NDArray
    d1: NDArray
    phi: NDArray
    eta: NDArray
    mu: NDArray
    arcs: NDArray
    a0: NDArray = field(repr=False)
    precision_points: NDArray = field(repr=False)
    model: str = "B"

    @property
    def geometry(self) -> ShoulderGeometry:
        """The mechanism as a :class:`ShoulderGeometry` (home arm direction = first precision point, no gears)."""
        return ShoulderGeometry(b1=self.b1, d1=self.d1, a0=self.a0, e1=self.precision_points[0], name="synthesised")

    def positions(self) -> ChainPositions:
        """``b_1j``, ``d_1j``, ``e_1j`` at every precision point (arrays (n, 3)), model B kinematics.

        Returns
        -------
        ChainPositions
        """
        return chain_positions(self.geometry, self.phi, self.eta, self.mu)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values with units in the keys.

        Returns
        -------
        dict
            ``objective``, ``b1``, ``d1``, ``phi_deg``, ``eta_deg``, ``mu_deg``, ``arcs_deg``.
        """
        return {
            "objective": float(self.objective),
            "b1": self.b1.tolist(),
            "d1": self.d1.tolist(),
            "phi_deg": np.degrees(self.phi).tolist(),
            "eta_deg": np.degrees(self.eta).tolist(),
            "mu_deg": np.degrees(self.mu).tolist(),
            "arcs_deg": np.degrees(self.arcs).tolist(),
        }


@dataclass(frozen=True, eq=False)
class KinematicSynthesisResult:
    """The distinct solutions of a multi-start synthesis and what happened to the other starts.

    Iterating, indexing and ``len`` act on :attr:`solutions`.

    Attributes
    ----------
    solutions : list of KinematicSolution
        The distinct mechanisms, in the order their starts were drawn.
    n_starts : int
        Starts run.
    n_converged : int
        Starts that reached the tolerance.
    n_duplicates : int
        Converged starts that found a mechanism already found.
    n_rejected : int
        Converged starts dropped by the arc limits or for merged joints.
    best_objective : float
    seed : int
    model : str

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic
    >>> result = synthesize_kinematic(seed=0, n_solutions=3)
    >>> len(result), result.n_starts, result.model
    (3, 4, 'B')
    """

    solutions: list[KinematicSolution]
    n_starts: int
    n_converged: int
    n_duplicates: int
    n_rejected: int
    best_objective: float
    seed: int
    model: str

    def __len__(self) -> int:
        return len(self.solutions)

    def __iter__(self) -> Iterator[KinematicSolution]:
        return iter(self.solutions)

    def __getitem__(self, index: int) -> KinematicSolution:
        return self.solutions[index]


def _checked_inputs(a0, precision_points, model):
    # Fresh writeable copies: the compiled kernels are cached for writeable C-contiguous arrays.
    a0 = np.array(check_unit_axis("a0", a0), dtype=float, order="C")
    pts = np.array(check_precision_points(precision_points), dtype=float, order="C")
    return a0, pts, _model_code(model)


_START_BLOCK = 64


def _random_starts(rng: np.random.Generator, count: int, n: int) -> NDArray:
    """Starts with b1, d1 uniform on the sphere and the angles uniform in (-pi, pi).

    Drawn in blocks of 64 so that the first k starts of a seed are the same whatever the number of starts asked.
    """
    blocks = []
    for _ in range(-(-count // _START_BLOCK)):
        axes = rng.standard_normal((_START_BLOCK, 2, 3))
        axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
        angles = rng.uniform(-np.pi, np.pi, (_START_BLOCK, 2 * (n - 1)))
        blocks.append(np.hstack([axes.reshape(_START_BLOCK, 6), angles]))
    return np.ascontiguousarray(np.vstack(blocks)[:count])


def _normalise(xs: NDArray, n: int, model_code: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Unit axes, canonical signs (model B) and wrapped angles for a batch of converged x (rows)."""
    b1 = xs[:, 0:3] / np.linalg.norm(xs[:, 0:3], axis=1, keepdims=True)
    d1 = xs[:, 3:6] / np.linalg.norm(xs[:, 3:6], axis=1, keepdims=True)
    phi = _wrap(xs[:, 6 : 6 + n - 1])
    eta = _wrap(xs[:, 6 + n - 1 :])
    return b1, d1, phi, eta


def _canonical(b1, eta, a0):
    """Model B: b1 on the side of a0, eta flipping with it (R_{-eta,-b1} = R_{eta,b1}: exactly the same motion)."""
    sb = np.where(b1 @ a0 < 0.0, -1.0, 1.0)
    return b1 * sb[:, None], _wrap(eta * sb[:, None])


def _distinct_keys(b1, d1, model_code):
    """(b1, d1) with d1's sign fixed (model B), the coordinates in which two solutions are compared."""
    if model_code == 0:
        d1 = d1 * np.where(np.sum(b1 * d1, axis=1) < 0.0, -1.0, 1.0)[:, None]
    return np.hstack([b1, d1])


def _link3_angles(b1, d1, phi, eta, a0, pts):
    """mu_1j (rad), the angle about d_1j from R_phi R_eta e1 to e_1j, for a batch (rows), model B."""
    r_phi = rotation(phi, np.broadcast_to(a0, phi.shape + (3,)))
    r_eta = rotation(eta, np.broadcast_to(b1[:, None, :], eta.shape + (3,)))
    m = r_phi @ r_eta
    dj = np.einsum("...ij,...j->...i", m, d1[:, None, :])
    ep = np.einsum("...ij,j->...i", m, pts[0])
    et = np.broadcast_to(pts[1:], ep.shape)
    xp = ep - dj * np.sum(dj * ep, axis=-1, keepdims=True)
    zp = et - dj * np.sum(dj * et, axis=-1, keepdims=True)
    return np.arctan2(np.sum(dj * np.cross(xp, zp), axis=-1), np.sum(xp * zp, axis=-1))


def _batch_objective(b1, d1, phi, eta, a0, pts, model_code) -> NDArray:
    bj, dj = _moving_axes(b1, d1, phi, eta, a0, model_code)
    design = np.sum((pts[1:] - dj) ** 2, axis=-1) - np.sum((pts[0] - d1) ** 2, axis=-1)[:, None]
    f2 = (np.sum(b1**2, axis=1) - 1) ** 2 + np.sum((np.sum(bj**2, axis=-1) - 1.0) ** 2, axis=-1)
    f3 = (np.sum(d1**2, axis=1) - 1) ** 2 + np.sum((np.sum(dj**2, axis=-1) - 1.0) ** 2, axis=-1)
    return np.sum(design**2, axis=-1) + f2 + f3


def _solutions_from_batch(xs, fo, a0, pts, model_code, tolerance, arc_limits):
    """Normalise the converged rows; return (solutions, keys, n_converged, n_rejected)."""
    n = pts.shape[0]
    ok = np.flatnonzero(np.isfinite(fo) & (fo < tolerance))
    if ok.size == 0:
        return [], np.empty((0, 6)), 0, 0
    b1, d1, phi, eta = _normalise(xs[ok], n, model_code)
    if model_code == 0:
        b1, eta = _canonical(b1, eta, a0)
    objective = _batch_objective(b1, d1, phi, eta, a0, pts, model_code)
    arcs = link_arcs(a0, b1, d1, pts[0])
    keep = objective < tolerance
    # Parallel successive axes merge two joints: not a 3R mechanism.
    keep &= (np.linalg.norm(np.cross(a0, b1), axis=1) > 1e-9) & (np.linalg.norm(np.cross(b1, d1), axis=1) > 1e-9)
    if arc_limits is not None:
        keep &= np.all((arcs >= arc_limits[0]) & (arcs <= arc_limits[1]), axis=1)
    idx = np.flatnonzero(keep)
    mu = _link3_angles(b1[idx], d1[idx], phi[idx], eta[idx], a0, pts) if idx.size else np.empty((0, n - 1))
    zero = np.zeros((idx.size, 1))
    model = "B" if model_code == 0 else "A"
    sols = [
        KinematicSolution(
            objective=float(objective[i]),
            b1=b1[i],
            d1=d1[i],
            phi=np.concatenate([[0.0], phi[i]]),
            eta=np.concatenate([[0.0], eta[i]]),
            mu=np.concatenate([zero[k], mu[k]]),
            arcs=arcs[i],
            a0=a0,
            precision_points=pts,
            model=model,
        )
        for k, i in enumerate(idx)
    ]
    keys = _distinct_keys(b1[idx], d1[idx], model_code)
    return sols, keys, int(ok.size), int(ok.size - idx.size)


#: Up to this many key pairs a batch is compared with every key directly; beyond, through k-d trees.
_DIRECT_PAIRS = 1 << 16


def _fresh(keys: NDArray, new_keys: NDArray, tolerance: float) -> NDArray:
    """Which of ``new_keys`` are new mechanisms: farther than ``tolerance`` (max norm) from every key found before,
    and from the earlier new keys that are themselves new.

    Small batches (the default synthesis) compare every pair with numpy; large ones use scipy's k-d tree, loaded
    only then (it costs a fresh process ~0.3 s to import). The two decide alike: a known key closer than the
    tolerance, a pair within it.
    """
    n = new_keys.shape[0]
    fresh = np.ones(n, dtype=bool)
    if n * (keys.shape[0] + n) <= _DIRECT_PAIRS:
        if keys.shape[0]:
            fresh &= ~np.any(np.max(np.abs(new_keys[:, None, :] - keys[None, :, :]), axis=-1) < tolerance, axis=1)
        close = np.max(np.abs(new_keys[:, None, :] - new_keys[None, :, :]), axis=-1) <= tolerance
        pairs = zip(*np.nonzero(np.triu(close, k=1)))
    else:
        from scipy.spatial import cKDTree

        if keys.shape[0]:
            dist, _ = cKDTree(keys).query(new_keys, k=1, p=np.inf, distance_upper_bound=tolerance)
            fresh &= ~np.isfinite(dist)
        pairs = cKDTree(new_keys).query_pairs(tolerance, p=np.inf)
    for i, j in pairs:
        if fresh[i] and fresh[j]:
            fresh[max(i, j)] = False
    return fresh


def _check_count(name: str, value: object, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def synthesize_kinematic(
    seed: int = 0,
    n_starts: int | None = None,
    n_solutions: int | None = None,
    *,
    a0: ArrayLike = A0,
    precision_points: ArrayLike = PRECISION_POINTS,
    model: str = "B",
    tolerance: float = OBJECTIVE_TOLERANCE,
    distinct_tolerance: float = DISTINCT_TOLERANCE,
    arc_limits: tuple[float, float] | None = None,
    max_iterations: int = 200,
) -> KinematicSynthesisResult:
    """Kinematic synthesis from seeded random starts, thesis §3.3 (FO of (3.3.18) below ``tolerance``).

    Parameters
    ----------
    seed : int
        Seed of the ``numpy.random.Generator`` that draws the starts; the same seed gives the same solutions.
    n_starts : int, optional
        Starts to run at most (default 64). Each start draws ``b1``, ``d1`` uniformly on the sphere and the
        angles uniformly in (-pi, pi).
    n_solutions : int, optional
        Stop once this many distinct solutions are found (default: run every start).
    a0 : array_like
        The fixed ground axis (unit); default the thesis's.
    precision_points : array_like, shape (n, 3)
        Points on the unit sphere; the first is the home arm direction. Default the thesis's seven (§3.3.1).
    model : {"B", "A"}
        Displacement of the d axis; "A" reproduces (3.3.11) literally (S1).
    tolerance : float
        A start counts as a solution when FO at its normalised values is below this.
    distinct_tolerance : float
        See the module docstring.
    arc_limits : (float, float), optional
        Keep only solutions whose three link arcs (after normalisation) lie in this range (rad), e.g. the
        thesis's preference (45 deg, 90 deg) of its conclusions.
    max_iterations : int
        Levenberg-Marquardt iterations per start.

    Returns
    -------
    KinematicSynthesisResult
        The distinct solutions in the order their starts were drawn, with counts of the others.

    Raises
    ------
    InvalidParameterError
        ``a0`` is not a unit vector, a precision point is off the unit sphere, or a count or the model is invalid.
    SynthesisConvergenceError
        No start reached ``tolerance`` (the message and ``best_objective`` give the best FO reached).

    Examples
    --------
    >>> import math
    >>> from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic
    >>> result = synthesize_kinematic(seed=0, n_starts=64)
    >>> len(result), result.n_converged  # every start converges, every one to another mechanism
    (64, 64)
    >>> preferred = synthesize_kinematic(seed=0, arc_limits=(math.radians(45), math.radians(90)))
    >>> len(preferred)  # the thesis's preference: every arc in 45..90 deg
    7
    """
    a0, pts, code = _checked_inputs(a0, precision_points, model)
    n = pts.shape[0]
    total = _DEFAULT_STARTS if n_starts is None else _check_count("n_starts", n_starts)
    wanted = None if n_solutions is None else _check_count("n_solutions", n_solutions)
    max_iterations = _check_count("max_iterations", max_iterations)
    if not (tolerance > 0.0) or not (distinct_tolerance > 0.0):
        raise InvalidParameterError(f"tolerances must be positive, got {tolerance} and {distinct_tolerance}")
    if arc_limits is not None:
        lo, hi = (float(v) for v in arc_limits)
        if not 0.0 <= lo < hi <= math.pi:
            raise InvalidParameterError(f"arc limits must satisfy 0 <= low < high <= pi rad, got ({lo}, {hi})")
        arc_limits = (lo, hi)
    rng = np.random.default_rng(seed)
    starts = _random_starts(rng, total, n)

    solutions: list[KinematicSolution] = []
    keys = np.empty((0, 6))
    n_conv = n_dup = n_rej = 0
    best = math.inf
    done = 0
    batch = 4 if wanted is not None and wanted <= 4 else 32
    while done < total and (wanted is None or len(solutions) < wanted):
        chunk = starts[done : done + batch]
        done += chunk.shape[0]
        xs, fo, _, _ = _kernels.solve_batch(chunk, a0, pts, code, max_iterations, _F_STOP)
        best = min(best, float(np.nanmin(fo))) if np.any(np.isfinite(fo)) else best
        sols, new_keys, c, rej = _solutions_from_batch(xs, fo, a0, pts, code, tolerance, arc_limits)
        n_conv += c
        n_rej += rej
        if sols:
            fresh = _fresh(keys, new_keys, distinct_tolerance)
            for i in np.flatnonzero(fresh):
                solutions.append(sols[i])
            n_dup += int(len(sols) - fresh.sum())
            keys = np.vstack([keys, new_keys[fresh]])
        batch = min(2 * batch, 1024)
    if wanted is not None:
        solutions = solutions[:wanted]
    if not solutions:
        raise SynthesisConvergenceError(
            f"kinematic synthesis did not converge: best objective FO = {best:.3e} after {done} starts "
            f"(limit FO < {tolerance:g})",
            best_objective=best,
            n_starts=done,
        )
    return KinematicSynthesisResult(
        solutions=solutions,
        n_starts=done,
        n_converged=n_conv,
        n_duplicates=n_dup,
        n_rejected=n_rej,
        best_objective=min(s.objective for s in solutions),
        seed=int(seed),
        model="B" if code == 0 else "A",
    )


def refine_kinematic_solution(
    b1: ArrayLike,
    d1: ArrayLike,
    phi: ArrayLike,
    eta: ArrayLike,
    *,
    a0: ArrayLike = A0,
    precision_points: ArrayLike = PRECISION_POINTS,
    model: str = "B",
    tolerance: float = OBJECTIVE_TOLERANCE,
    max_iterations: int = 200,
) -> KinematicSolution:
    """Solve the design equations from one given start, e.g. a solution the thesis prints.

    The result is normalised like those of :func:`synthesize_kinematic` (``docs/shoulder.md`` lists what each of
    the thesis's printed solutions refines to).

    Parameters
    ----------
    b1, d1 : array_like, shape (3,)
        The start's axes.
    phi, eta : array_like
        The start's angles, as in :func:`kinematic_objective`.
    a0, precision_points, model, tolerance, max_iterations
        As in :func:`synthesize_kinematic`.

    Returns
    -------
    KinematicSolution

    Raises
    ------
    InvalidParameterError
        Bad axis, precision points, angles, model or count.
    SynthesisConvergenceError
        FO did not fall below ``tolerance``; ``best_objective`` is the FO reached.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.synthesis import refine_kinematic_solution
    >>> from rehabkit.mechanisms.shoulder.geometry import thesis_kinematic_solutions
    >>> sol = thesis_kinematic_solutions()[0]  # as printed (it does not solve the equations, S2)
    >>> refined = refine_kinematic_solution(sol.b1, sol.d1, sol.phi, sol.eta)
    >>> bool(refined.objective < 1e-10), np.round(np.degrees(refined.arcs), 2).tolist()
    (True, [69.84, 89.9, 43.82])
    """
    a0, pts, code = _checked_inputs(a0, precision_points, model)
    n = pts.shape[0]
    x0 = _pack(b1, d1, phi, eta, n)[None, :]
    xs, fo, _, _ = _kernels.solve_batch(
        np.ascontiguousarray(x0), a0, pts, code, _check_count("max_iterations", max_iterations), _F_STOP
    )
    sols, _, _, _ = _solutions_from_batch(xs, fo, a0, pts, code, tolerance, None)
    if not sols:
        raise SynthesisConvergenceError(
            f"kinematic synthesis did not converge from the given start: FO = {float(fo[0]):.3e} "
            f"(limit FO < {tolerance:g})",
            best_objective=float(fo[0]),
            n_starts=1,
        )
    return sols[0]


def warm_up() -> None:
    """Load the compiled solver now (numba, its runtime and the cached kernel) instead of at the first synthesis.

    Nothing calls it at import. In a fresh process the first synthesis loads numba (~0.3 s), initialises its
    runtime (~0.15 s) and reads the kernel from numba's on-disk cache (~5 ms); only the very first run after
    installation (or after the kernels change) compiles it, a few seconds, once. Call this to pay that up front,
    e.g. before timing a synthesis or when a server starts.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.synthesis import warm_up
    >>> warm_up()
    """
    pts = np.array(PRECISION_POINTS, dtype=float, order="C")
    start = _random_starts(np.random.default_rng(0), 1, pts.shape[0])
    _kernels.solve_batch(start, np.array(A0, dtype=float), pts, 0, 1, _F_STOP)
