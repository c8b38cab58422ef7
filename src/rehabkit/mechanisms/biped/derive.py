"""Symbolic derivation of the leg dynamics and generation of the biped's compiled dynamics.

This module follows the four stages of the biped thesis's Lagrangian method
(§2.2, E1–E4) for one 3-link leg, from the Denavit–Hartenberg kinematics of
§3.2 to the matrices of §3.3:

1. the DH frames ``^0A_1 .. ^0A_3f`` (eqs. 2.2, 3.1–3.10) and the centres of
   mass ``^0A_{i+1} [-l_i + l_ci, 0, 0, 1]^T`` (eqs. 3.25, 3.29, 3.33);
2. E1: kinetic energy ``K = sum 1/2 m_i |v_ci|^2 + 1/2 I_i w_i^2`` with the
   centre-of-mass velocities ``v_ci = (d r_ci / dq) qd`` and the angular
   velocities read from ``dR/dt R^T`` (eqs. 3.26–3.36, 3.43, footnote 7);
3. E2: potential energy ``U = sum m_i g z_ci`` (eqs. 3.38–3.42);
4. E3/E4: ``M = d^2 K / d qd^2`` (2.17), ``g = dU/dq`` (2.25) and the
   Coriolis matrix from the Christoffel symbols of the first kind,
   ``C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i``, the
   factorisation of (2.24) for which ``Mdot - 2C`` is skew-symmetric
   (Property 3, P7, eq. 2.53).

The right and left legs (SPD, SPI) have the same equations with their own
angles and parameters (eqs. 3.61–3.97); the 6-DOF model is their
block-diagonal coupling (eq. 3.101), assembled by the kernels at the end of
the generated file.

The entries are then rewritten in *lumped parameters* ``theta_k``: every
coefficient of ``M`` and ``U`` is a product of a rational number and one of
nine parameter combinations (linearity in the dynamic parameters, Property 1,
eq. 2.38; :mod:`.dynamics` writes them ``p_a .. p_f, G1 .. G3``). The
generated kernels take these nine numbers per leg, computed once per model.

Run ``python -m rehabkit.mechanisms.biped.derive`` to rewrite the two
generated modules: ``_dynamics_kernels.py`` (the compiled M, C, g kernels) and
``_lumped_parameters.py`` (the nine parameter combinations, plain Python, so
that building a model needs no compiler); ``--check`` only compares (exit
status 1 if they differ), ``--output-dir DIR`` writes elsewhere. The output
depends only on the sympy version, which the generated files record. The
derivation needs sympy (``pip install 'rehabkit[symbolic]'``).

Examples
--------
>>> import sympy as sp
>>> from rehabkit.mechanisms.biped.derive import derive_leg
>>> leg = derive_leg(1)
>>> sp.simplify(leg.mass_matrix[2, 2]), leg.gravity[2]
(I3 + lc3**2*m3, g*lc3*m3*sin(q0 + q1 + q2))
"""

from __future__ import annotations

import argparse
import functools
import sys
from dataclasses import dataclass
from pathlib import Path

_NEEDS_SYMPY = "the symbolic derivation needs sympy: pip install 'rehabkit[symbolic]'"
try:
    import sympy as sp
    from sympy.printing.pycode import PythonCodePrinter
except ImportError as exc:  # pragma: no cover - depends on the environment
    if __name__ == "__main__":
        sys.stderr.write(f"error: {_NEEDS_SYMPY}\n")
        raise SystemExit(2) from None
    raise ImportError(_NEEDS_SYMPY) from exc

__all__ = [
    "RAW_PARAMETER_NAMES",
    "GENERATED_FILES",
    "LegDerivation",
    "LumpedDynamics",
    "dh_matrix",
    "derive_leg",
    "lump_parameters",
    "generate_sources",
    "main",
]

#: The parameters that enter one leg's dynamics (thesis Table 3.3). The foot
#: length l3 and the hip half-width L cancel out of M, C and g.
RAW_PARAMETER_NAMES = ("l1", "l2", "lc1", "lc2", "lc3", "m1", "m2", "m3", "I1", "I2", "I3", "g")

#: The generated modules, beside this file.
GENERATED_FILES = ("_dynamics_kernels.py", "_lumped_parameters.py")
#: The folder of this module, where the generated modules are written by default.
HERE = Path(__file__).parent

#: Rot(y0, +90 deg): the rotation of the base-to-hip transforms (3.7), (3.17).
HIP_ROTATION = sp.Matrix([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])


def dh_matrix(theta: sp.Expr, d: sp.Expr, a: sp.Expr, alpha: sp.Expr) -> sp.Matrix:
    """The standard DH link matrix ``Rot(z, theta) Trans(0, 0, d) Trans(a, 0, 0) Rot(x, alpha)``, eq. (2.2).

    The symbolic twin of :func:`rehabkit.mechanisms.biped.kinematics.dh_transform`.

    Parameters
    ----------
    theta, d, a, alpha : sympy.Expr
        The DH parameters of the row (numbers are accepted).

    Returns
    -------
    sympy.Matrix
        4x4 homogeneous transform.

    Examples
    --------
    >>> import sympy as sp
    >>> theta, l1 = sp.symbols("theta1 l1")
    >>> dh_matrix(theta, 0, l1, 0)  # eq. (3.1)
    Matrix([
    [cos(theta1), -sin(theta1), 0, l1*cos(theta1)],
    [sin(theta1),  cos(theta1), 0, l1*sin(theta1)],
    [          0,            0, 1,              0],
    [          0,            0, 0,              1]])
    """
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix(
        [
            [ct, -ca * st, sa * st, a * ct],
            [st, ca * ct, -sa * ct, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


@dataclass(frozen=True)
class LegDerivation:
    """Symbolic kinematics, energies and dynamics of one leg (raw parameters).

    ``q = (q0, q1, q2)`` are the hip, knee and ankle angles of the leg (the
    thesis's theta1..3 or theta4..6), ``qd = (v0, v1, v2)`` their rates; the
    leg is the right one (hip joint at x0 = +L) or the left (x0 = -L), as
    :func:`derive_leg` was asked.

    Attributes
    ----------
    q, qd : tuple of sympy.Symbol
        Joint angles and rates.
    params : dict of str to sympy.Symbol
        The raw parameters (:data:`RAW_PARAMETER_NAMES`, and ``l3``, ``L``).
    frames : tuple of sympy.Matrix
        ``^0A_1 .. ^0A_3f`` (eqs. 3.7–3.10), 4x4.
    com : tuple of sympy.Matrix
        Centres of mass of thigh, shank and foot in {0} (eqs. 3.25, 3.29, 3.33), 3x1.
    omega : tuple of sympy.Expr
        Angular velocities of the links about x0.
    kinetic, potential : sympy.Expr
        K (3.43) and U (3.42).
    mass_matrix : sympy.Matrix
        M (2.17), 3x3.
    coriolis_matrix : sympy.Matrix
        The Christoffel-symbol C, 3x3.
    coriolis_vector : sympy.Matrix
        ``C qd``, 3x1.
    gravity : sympy.Matrix
        g = dU/dq (2.25), 3x1.

    Examples
    --------
    >>> leg = derive_leg(1)
    >>> leg.com[0].T  # the thigh's centre of mass, eq. (3.25)
    Matrix([[L, lc1*sin(q0), -lc1*cos(q0)]])
    """

    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    params: dict[str, sp.Symbol]
    frames: tuple[sp.Matrix, ...]
    com: tuple[sp.Matrix, ...]
    omega: tuple[sp.Expr, ...]
    kinetic: sp.Expr
    potential: sp.Expr
    mass_matrix: sp.Matrix
    coriolis_matrix: sp.Matrix
    coriolis_vector: sp.Matrix
    gravity: sp.Matrix


def _christoffel(mass: sp.Matrix, q, qd) -> sp.Matrix:
    """``C_kj = sum_i c_ijk qd_i`` with the Christoffel symbols of the first kind of ``mass``."""
    n = len(q)
    c = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            c[k, j] = sp.expand(
                sum(
                    sp.Rational(1, 2)
                    * (sp.diff(mass[k, j], q[i]) + sp.diff(mass[k, i], q[j]) - sp.diff(mass[i, j], q[k]))
                    * qd[i]
                    for i in range(n)
                )
            )
    return c


@functools.cache
def derive_leg(side: int = 1) -> LegDerivation:
    """Derive one leg's frames, energies, ``M``, Christoffel ``C``, ``C qd`` and ``g`` (thesis §3.2–3.3).

    The hip half-width ``L`` and the foot length ``l3`` appear in the frames
    and cancel out of the dynamics. Cached: the derivation takes seconds.

    Parameters
    ----------
    side : {1, -1}, optional
        +1 for the right leg (SPD, eqs. 3.7–3.60), -1 for the left (SPI, eqs. 3.17–3.97).

    Returns
    -------
    LegDerivation

    Raises
    ------
    ValueError
        ``side`` is neither +1 nor -1.

    Examples
    --------
    >>> leg = derive_leg(1)
    >>> leg.omega  # thigh, shank, foot
    (v0, v0 + v1, v0 + v1 + v2)
    >>> L, l3 = leg.params["L"], leg.params["l3"]
    >>> L in leg.frames[0].free_symbols, {L, l3} & (leg.mass_matrix.free_symbols | leg.gravity.free_symbols)
    (True, set())
    """
    if side not in (1, -1):
        raise ValueError(f"side must be +1 (right) or -1 (left), got {side!r}")
    q = sp.symbols("q0:3", real=True)
    qd = sp.symbols("v0:3", real=True)
    names = RAW_PARAMETER_NAMES + ("l3", "L")
    params = {name: sp.Symbol(name, positive=True) for name in names}
    p = params
    lengths = (p["l1"], p["l2"], p["l3"])
    coms = (p["lc1"], p["lc2"], p["lc3"])
    masses = (p["m1"], p["m2"], p["m3"])
    inertias = (p["I1"], p["I2"], p["I3"])

    # Base-to-hip transform (3.7)/(3.17), then one DH matrix per joint (3.1)-(3.3), products (3.8)-(3.10).
    hip = sp.eye(4)
    hip[:3, :3] = HIP_ROTATION
    hip[0, 3] = side * p["L"]
    frames = [hip]
    for theta, a in zip(q, lengths):
        frames.append(frames[-1] * dh_matrix(theta, 0, a, 0))
    frames = [sp.Matrix(4, 4, lambda i, j, f=f: sp.trigsimp(sp.expand(f[i, j]))) for f in frames]

    kinetic = sp.Integer(0)
    potential = sp.Integer(0)
    com_points = []
    omegas = []
    for i in range(3):
        frame = frames[i + 1]  # frame i+1 sits at the distal end of link i (DH convention)
        r = frame * sp.Matrix([-lengths[i] + coms[i], 0, 0, 1])  # (3.25), (3.29), (3.33)
        r = sp.Matrix([sp.trigsimp(sp.expand(r[k])) for k in range(3)])
        com_points.append(r)
        v = r.jacobian(q) * sp.Matrix(qd)  # (3.26), (3.30), (3.34)
        rot = frame[:3, :3]
        rot_dot = sum((rot.diff(qi) * vi for qi, vi in zip(q, qd)), sp.zeros(3, 3))
        w_hat = (rot_dot * rot.T).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
        w = sp.Matrix([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        if w[1] != 0 or w[2] != 0:  # pragma: no cover - the chain is planar by construction
            raise AssertionError(f"link {i + 1} rotates out of the sagittal plane: {w.T}")
        omegas.append(w[0])
        kinetic += sp.Rational(1, 2) * masses[i] * (v.T * v)[0] + sp.Rational(1, 2) * inertias[i] * w[0] ** 2
        potential += masses[i] * p["g"] * r[2]  # U_i = m_i g h_i, h = z0 (footnote 8)
    kinetic = sp.expand(kinetic)
    potential = sp.expand(potential)

    mass = sp.Matrix(3, 3, lambda i, j: sp.trigsimp(sp.expand(sp.diff(kinetic, qd[i], qd[j]))))
    gravity = sp.Matrix([sp.expand(sp.diff(potential, qi)) for qi in q])
    coriolis = _christoffel(mass, q, qd)
    coriolis_vector = (coriolis * sp.Matrix(qd)).applyfunc(sp.expand)
    return LegDerivation(
        q=q,
        qd=qd,
        params=params,
        frames=tuple(frames),
        com=tuple(com_points),
        omega=tuple(omegas),
        kinetic=kinetic,
        potential=potential,
        mass_matrix=mass,
        coriolis_matrix=coriolis,
        coriolis_vector=coriolis_vector,
        gravity=gravity,
    )


@dataclass(frozen=True)
class LumpedDynamics:
    """One leg's dynamics in the lumped parameters ``theta_k`` (symbols ``th0, th1, ...``).

    ``definitions[k]`` is ``theta_k`` as a function of the raw parameters.

    Attributes
    ----------
    theta : tuple of sympy.Symbol
        ``th0 .. th8``.
    definitions : tuple of sympy.Expr
        Each ``theta_k`` in the raw parameters of thesis Table 3.3.
    mass_matrix, coriolis_matrix : sympy.Matrix
        M and the Christoffel-symbol C in the lumped parameters, 3x3.
    coriolis_vector, gravity : sympy.Matrix
        ``C qd`` and g, 3x1.
    potential : sympy.Expr
        U.

    Examples
    --------
    >>> ld = lump_parameters()
    >>> ld.mass_matrix[2, 2], ld.definitions[5]  # M33 = p_c = m3 l_c3^2 + I3
    (th5, I3 + lc3**2*m3)
    """

    theta: tuple[sp.Symbol, ...]
    definitions: tuple[sp.Expr, ...]
    mass_matrix: sp.Matrix
    coriolis_matrix: sp.Matrix
    coriolis_vector: sp.Matrix
    gravity: sp.Matrix
    potential: sp.Expr


class _Registry:
    """Collects the distinct parameter combinations, up to a rational factor and sign."""

    def __init__(self) -> None:
        self.definitions: list[sp.Expr] = []
        self.symbols: list[sp.Symbol] = []

    def term(self, coefficient: sp.Expr) -> sp.Expr:
        content, primitive = sp.expand(coefficient).as_content_primitive()
        if primitive.could_extract_minus_sign():
            content, primitive = -content, -primitive
        for definition, symbol in zip(self.definitions, self.symbols):
            if sp.expand(definition - primitive) == 0:
                return content * symbol
        symbol = sp.Symbol(f"th{len(self.symbols)}", real=True)
        self.definitions.append(sp.expand(primitive))
        self.symbols.append(symbol)
        return content * symbol


def _lumped(expr: sp.Expr, state: tuple[sp.Symbol, ...], registry: _Registry) -> sp.Expr:
    groups: dict[sp.Expr, sp.Expr] = {}
    for term in sp.Add.make_args(sp.expand(expr)):
        coefficient, monomial = term.as_independent(*state, as_Add=False)
        groups[monomial] = groups.get(monomial, sp.Integer(0)) + coefficient
    return sp.Add(*(registry.term(c) * m for m, c in groups.items() if sp.expand(c) != 0))


@functools.cache
def lump_parameters() -> LumpedDynamics:
    """Rewrite ``M`` and ``U`` of :func:`derive_leg` in lumped parameters; derive ``C``, ``C qd``, ``g`` from them.

    Linearity in the dynamic parameters (Property 1, eq. 2.38 of the biped
    thesis): each coefficient of M and U is a rational multiple of one of the
    combinations found. Cached.

    Returns
    -------
    LumpedDynamics

    Raises
    ------
    AssertionError
        The rewrite is not exact (a bug, never for this chain).

    Examples
    --------
    >>> ld = lump_parameters()
    >>> len(ld.theta), ld.definitions[-1], ld.gravity[2]  # G3 = m3 l_c3 g
    (9, g*lc3*m3, th8*sin(q0 + q1 + q2))
    """
    leg = derive_leg(1)
    q, qd = leg.q, leg.qd
    state = q + qd
    registry = _Registry()
    mass = sp.zeros(3, 3)
    for i in range(3):
        for j in range(i, 3):
            mass[i, j] = mass[j, i] = _lumped(leg.mass_matrix[i, j], state, registry)
    potential = _lumped(leg.potential, state, registry)
    theta = tuple(registry.symbols)
    definitions = tuple(sp.factor(d) for d in registry.definitions)
    back = dict(zip(theta, registry.definitions))
    for i in range(3):  # the rewrite must be exact
        for j in range(3):
            if sp.expand(mass[i, j].subs(back) - leg.mass_matrix[i, j]) != 0:  # pragma: no cover
                raise AssertionError(f"lumped M[{i}, {j}] differs from the derivation")
    if sp.expand(potential.subs(back) - leg.potential) != 0:  # pragma: no cover
        raise AssertionError("lumped potential energy differs from the derivation")
    coriolis = _christoffel(mass, q, qd)
    coriolis_vector = (coriolis * sp.Matrix(qd)).applyfunc(sp.expand)
    gravity = sp.Matrix([sp.expand(sp.diff(potential, qi)) for qi in q])
    return LumpedDynamics(
        theta=theta,
        definitions=definitions,
        mass_matrix=mass,
        coriolis_matrix=coriolis,
        coriolis_vector=coriolis_vector,
        gravity=gravity,
        potential=potential,
    )


# -- code generation ---------------------------------------------------------------------------------------------

_PRINTER = PythonCodePrinter({"standard": "python3"})
_MAX_LINE = 116


def _code(expr: sp.Expr) -> str:
    return _PRINTER.doprint(expr)


def _split_top_level(text: str) -> list[str]:
    """Split ``text`` before every `` + `` / `` - `` that is outside parentheses."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif depth == 0 and ch in "+-" and i > 0 and text[i - 1] == " " and text[i + 1 : i + 2] == " ":
            parts.append(text[start : i - 1])
            start = i
    parts.append(text[start:])
    return parts


def _assignment(target: str, expr: sp.Expr, indent: str) -> list[str]:
    line = f"{indent}{target} = {_code(expr)}"
    if len(line) <= _MAX_LINE:
        return [line]
    lines = [f"{indent}{target} = ("]
    current = indent + "    "
    for part in _split_top_level(_code(expr)):
        if len(current) + len(part) + 1 > _MAX_LINE and current.strip():
            lines.append(current.rstrip())
            current = indent + "    "
        current += part + " "
    lines.append(current.rstrip())
    lines.append(f"{indent})")
    return lines


def _leg_function(name: str, signature: str, doc: str, outputs: list[tuple[str, sp.Expr]], ld: LumpedDynamics,
                  returns: str | None = None) -> list[str]:  # fmt: skip
    """Source of one per-leg kernel: reads its leg's angles, rates and theta, writes ``outputs``."""
    leg = derive_leg(1)
    exprs = [e for _, e in outputs]
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"))
    used = set().union(*(e.free_symbols for e in reduced), *(e.free_symbols for _, e in replacements))
    lines = ["", "", "@njit(cache=True, _nrt=False)", f"def {name}({signature}):", f'    """{doc}"""']
    lines.append("    k = 3 * leg")
    for i, s in enumerate(leg.q):
        if s in used:
            lines.append(f"    {s} = q[k + {i}]" if i else f"    {s} = q[k]")
    for i, s in enumerate(leg.qd):
        if s in used:
            lines.append(f"    {s} = qd[k + {i}]" if i else f"    {s} = qd[k]")
    for i, s in enumerate(ld.theta):
        if s in used:
            lines.append(f"    {s} = theta[leg, {i}]")
    for sym, e in replacements:
        lines += _assignment(str(sym), e, "    ")
    for (target, _), e in zip(outputs, reduced):
        lines += _assignment(target, e, "    ")
    if returns is not None:
        lines.append(f"    return {returns}")
    return lines


def _matrix_targets(name: str, matrix: sp.Matrix, symmetric: bool) -> tuple[list[tuple[str, sp.Expr]], list[str]]:
    outputs, copies = [], []
    for i in range(3):
        for j in range(3):
            target = f"{name}[{_idx(i)}, {_idx(j)}]"
            if symmetric and j < i:
                copies.append(f"    {target} = {name}[{_idx(j)}, {_idx(i)}]")
            else:
                outputs.append((target, matrix[i, j]))
    return outputs, copies


def _idx(i: int) -> str:
    return "k" if i == 0 else f"k + {i}"


def _lumped_source(ld, raw) -> str:
    n = len(ld.theta)
    out = [
        '"""The biped leg\'s lumped dynamic parameters, GENERATED by ``rehabkit.mechanisms.biped.derive``.'
        " Do not edit.",
        "",
        "Plain Python: a model computes its lumped parameters here without compiling anything; the compiled",
        "kernels that take them are in ``_dynamics_kernels.py``.",
        '"""',
        "",
        "# fmt: off",
        "import numpy as np",
        "",
        f'SYMPY_VERSION = "{sp.__version__}"',
        f"RAW_PARAMETER_NAMES = {RAW_PARAMETER_NAMES!r}",
        f"N_LUMPED = {n}",
        "#: theta_k as functions of the raw parameters (thesis Table 3.3 symbols).",
        "LUMPED_PARAMETER_EXPRESSIONS = (",
    ]
    out += [f'    "{sp.sstr(d)}",' for d in ld.definitions]
    out += [")", "", "", "def lumped_parameters(" + ", ".join(RAW_PARAMETER_NAMES) + "):"]
    out.append('    """The lumped parameters theta_0 .. theta_{n-1} of one leg from its raw parameters (SI)."""')
    out.append("    return np.array([")
    for d in ld.definitions:
        out.append(f"        {_code(d.subs({raw[k]: sp.Symbol(k) for k in RAW_PARAMETER_NAMES}))},")
    out.append("    ])")
    return "\n".join(out) + "\n"


def generate_sources() -> dict[str, str]:
    """The full texts of the generated modules, by file name (:data:`GENERATED_FILES`).

    Returns
    -------
    dict of str to str
        ``{"_dynamics_kernels.py": ..., "_lumped_parameters.py": ...}``.

    Examples
    --------
    >>> sources = generate_sources()
    >>> sorted(sources) == sorted(GENERATED_FILES), (HERE / "_lumped_parameters.py").read_text() == sources[
    ...     "_lumped_parameters.py"]
    (True, True)
    """
    ld = lump_parameters()
    n = len(ld.theta)
    raw = derive_leg(1).params
    out = [
        '"""Numeric kernels of the biped leg dynamics, GENERATED by ``rehabkit.mechanisms.biped.derive``. Do not edit.',
        "",
        "Regenerate with ``python -m rehabkit.mechanisms.biped.derive``. Conventions (see ``dynamics.py``): q and qd",
        "are (6,) arrays ordered [right hip, knee, ankle, left hip, knee, ankle] (rad, rad/s); ``theta`` is the",
        f"(2, {n}) array of lumped parameters of the right and left leg (``_lumped_parameters.py``); ``leg`` is 0",
        "(right) or 1 (left) and writes rows/columns ``3 leg .. 3 leg + 2``. Kernels named ``*_into`` do not allocate",
        "(``_nrt=False``) and can be called from other compiled code such as a plant step of ``rehabkit.sim.loop``.",
        '"""',
        "",
        "# fmt: off",
        "import math",
        "",
        "import numpy as np",
        "from numba import njit",
        "",
        f'SYMPY_VERSION = "{sp.__version__}"',
    ]

    m_out, m_copy = _matrix_targets("M", ld.mass_matrix, symmetric=True)
    h_out = [(f"h[{_idx(i)}]", ld.coriolis_vector[i]) for i in range(3)]
    g_out = [(f"g[{_idx(i)}]", ld.gravity[i]) for i in range(3)]
    c_out, _ = _matrix_targets("C", ld.coriolis_matrix, symmetric=False)

    out += _leg_function(
        "leg_terms_into", "q, qd, theta, leg, M, h, g",
        "One leg's M(q) block, C(q, qd) qd and g(q) (eqs. 3.59-3.60, 3.96-3.97, derived).", m_out + h_out + g_out, ld,
    ) + m_copy  # fmt: skip
    out += _leg_function(
        "leg_mass_matrix_into", "q, theta, leg, M", "One leg's block of the inertia matrix M(q) (eq. 3.60, derived).",
        m_out, ld,
    ) + m_copy  # fmt: skip
    out += _leg_function(
        "leg_gravity_vector_into", "q, theta, leg, g", "One leg's gravity torques g(q) = dU/dq (eqs. 2.25, 3.60).",
        g_out, ld,
    )  # fmt: skip
    out += _leg_function(
        "leg_coriolis_matrix_into", "q, qd, theta, leg, C",
        "One leg's Christoffel-symbol Coriolis matrix C(q, qd) (eqs. 2.24, 2.49, 2.53).", c_out, ld,
    )  # fmt: skip
    out += _leg_function(
        "leg_potential_energy", "q, theta, leg", "One leg's potential energy U(q), zero on the plane z0 = 0 (3.42).",
        [("u", ld.potential)], ld, returns="u",
    )  # fmt: skip
    out += ["", "", _ASSEMBLY.strip("\n")]
    return {GENERATED_FILES[0]: "\n".join(out) + "\n", GENERATED_FILES[1]: _lumped_source(ld, raw)}


#: Hand-written kernels appended to the generated file: the block-diagonal
#: coupling of the two legs (eq. 3.101), batches, and forward dynamics (2.26).
#: They live in the generated file so that numba's cache of a kernel is never
#: stale with respect to the generated functions it calls.
_ASSEMBLY = '''

@njit(cache=True, _nrt=False)
def _all_finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True, _nrt=False)
def _clear_coupling_blocks(A):
    for i in range(3):
        for j in range(3, 6):
            A[i, j] = 0.0
            A[j, i] = 0.0


@njit(cache=True, _nrt=False)
def dynamics_terms_into(q, qd, theta, M, h, g):
    """M (6, 6), C(q, qd) qd (6,) and g (6,) of the coupled model (3.101); returns 0, or 1 if q, qd not finite."""
    if not (_all_finite(q) and _all_finite(qd)):
        return 1
    _clear_coupling_blocks(M)
    leg_terms_into(q, qd, theta, 0, M, h, g)
    leg_terms_into(q, qd, theta, 1, M, h, g)
    return 0


@njit(cache=True, _nrt=False)
def mass_matrix_into(q, theta, M):
    """The block-diagonal inertia matrix M(q) (3.101); returns 0, or 1 if q is not finite."""
    if not _all_finite(q):
        return 1
    _clear_coupling_blocks(M)
    leg_mass_matrix_into(q, theta, 0, M)
    leg_mass_matrix_into(q, theta, 1, M)
    return 0


@njit(cache=True, _nrt=False)
def gravity_vector_into(q, theta, g):
    """The gravity vector [g_SPD; g_SPI] (3.101); returns 0, or 1 if q is not finite."""
    if not _all_finite(q):
        return 1
    leg_gravity_vector_into(q, theta, 0, g)
    leg_gravity_vector_into(q, theta, 1, g)
    return 0


@njit(cache=True, _nrt=False)
def coriolis_matrix_into(q, qd, theta, C):
    """The block-diagonal Christoffel Coriolis matrix (3.101); returns 0, or 1 if q, qd not finite."""
    if not (_all_finite(q) and _all_finite(qd)):
        return 1
    _clear_coupling_blocks(C)
    leg_coriolis_matrix_into(q, qd, theta, 0, C)
    leg_coriolis_matrix_into(q, qd, theta, 1, C)
    return 0


@njit(cache=True, _nrt=False)
def solve_leg_spd(M, k, b, x):
    """Solve the 3x3 block ``M[k:k+3, k:k+3] x = b`` by Cholesky; False if the block is not positive definite.

    ``b`` and ``x`` may be the same array.
    """
    a11 = M[k, k]
    if not a11 > 0.0:
        return False
    l11 = math.sqrt(a11)
    l21 = M[k + 1, k] / l11
    l31 = M[k + 2, k] / l11
    d = M[k + 1, k + 1] - l21 * l21
    if not d > 0.0:
        return False
    l22 = math.sqrt(d)
    l32 = (M[k + 2, k + 1] - l31 * l21) / l22
    d = M[k + 2, k + 2] - l31 * l31 - l32 * l32
    if not d > 0.0:
        return False
    l33 = math.sqrt(d)
    y1 = b[k] / l11
    y2 = (b[k + 1] - l21 * y1) / l22
    y3 = (b[k + 2] - l31 * y1 - l32 * y2) / l33
    x[k + 2] = y3 / l33
    x[k + 1] = (y2 - l32 * x[k + 2]) / l22
    x[k] = (y1 - l21 * x[k + 1] - l31 * x[k + 2]) / l11
    return True


@njit(cache=True, _nrt=False)
def forward_dynamics_into(q, qd, tau, theta, M, h, g, qdd):
    """qdd = M^-1 (tau - C qd - g) (eqs. 2.26, 4.11), one Cholesky solve per leg.

    Returns 0; 1 if q, qd or tau is not finite; 2 if M is not positive definite.
    ``M``, ``h``, ``g`` are work arrays and hold the terms on return.
    """
    if not _all_finite(tau):
        return 1
    status = dynamics_terms_into(q, qd, theta, M, h, g)
    if status != 0:
        return status
    for i in range(6):
        qdd[i] = tau[i] - h[i] - g[i]
    if not (solve_leg_spd(M, 0, qdd, qdd) and solve_leg_spd(M, 3, qdd, qdd)):
        return 2
    return 0


@njit(cache=True)
def dynamics_terms(q, qd, theta):
    """(M, C qd, g, status) of one state, allocated."""
    M = np.empty((6, 6))
    h = np.empty(6)
    g = np.empty(6)
    status = dynamics_terms_into(q, qd, theta, M, h, g)
    return M, h, g, status


@njit(cache=True)
def dynamics_terms_batch(q, qd, theta, M, h, g):
    """Fill M (n, 6, 6), h (n, 6), g (n, 6); returns the first row with a non-finite input, or -1."""
    for i in range(q.shape[0]):
        if dynamics_terms_into(q[i], qd[i], theta, M[i], h[i], g[i]) != 0:
            return i
    return -1


@njit(cache=True)
def mass_matrix_batch(q, theta, M):
    """Fill M (n, 6, 6); returns the first row with a non-finite input, or -1."""
    for i in range(q.shape[0]):
        if mass_matrix_into(q[i], theta, M[i]) != 0:
            return i
    return -1


@njit(cache=True)
def gravity_vector_batch(q, theta, g):
    """Fill g (n, 6); returns the first row with a non-finite input, or -1."""
    for i in range(q.shape[0]):
        if gravity_vector_into(q[i], theta, g[i]) != 0:
            return i
    return -1


@njit(cache=True)
def coriolis_matrix_batch(q, qd, theta, C):
    """Fill C (n, 6, 6); returns the first row with a non-finite input, or -1."""
    for i in range(q.shape[0]):
        if coriolis_matrix_into(q[i], qd[i], theta, C[i]) != 0:
            return i
    return -1


@njit(cache=True)
def potential_energy_batch(q, theta, u):
    """Fill u (n,) with U(q) of both legs; returns the first row with a non-finite input, or -1."""
    for i in range(q.shape[0]):
        if not _all_finite(q[i]):
            return i
        u[i] = leg_potential_energy(q[i], theta, 0) + leg_potential_energy(q[i], theta, 1)
    return -1


@njit(cache=True)
def forward_dynamics_batch(q, qd, tau, theta, qdd):
    """Fill qdd (n, 6); returns (-1, 0) or (first failing row, status of forward_dynamics_into)."""
    M = np.empty((6, 6))
    h = np.empty(6)
    g = np.empty(6)
    for i in range(q.shape[0]):
        status = forward_dynamics_into(q[i], qd[i], tau[i], theta, M, h, g, qdd[i])
        if status != 0:
            return i, status
    return -1, 0
'''


def main(argv: list[str] | None = None) -> int:
    """Command line: regenerate the generated modules (or ``--check`` that they are up to date).

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``): ``--check``, ``--output-dir DIR``.

    Returns
    -------
    int
        The exit status: 0, or 1 with ``--check`` if a generated file is out of date.

    Examples
    --------
    >>> main(["--check"])  # doctest: +ELLIPSIS
    _dynamics_kernels.py, _lumped_parameters.py in ... are up to date
    0
    """
    parser = argparse.ArgumentParser(
        prog="python -m rehabkit.mechanisms.biped.derive", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--check", action="store_true", help="only compare with the existing files; exit 1 if stale")
    parser.add_argument("--output-dir", type=Path, default=HERE, help="where to write (default: %(default)s)")
    args = parser.parse_args(argv)
    sources = generate_sources()
    if args.check:
        stale = [name for name, text in sources.items() if _read(args.output_dir / name) != text]
        for name in stale:
            print(f"{args.output_dir / name} is out of date; run python -m rehabkit.mechanisms.biped.derive",
                  file=sys.stderr)  # fmt: skip
        if not stale:
            print(f"{', '.join(sources)} in {args.output_dir} are up to date")
        return 1 if stale else 0
    args.output_dir.mkdir(parents=True, exist_ok=True)
    for name, text in sources.items():
        (args.output_dir / name).write_text(text, encoding="utf-8")
        print(f"wrote {args.output_dir / name} ({len(text.splitlines())} lines)")
    return 0


def _read(path: Path) -> str:
    return path.read_text(encoding="utf-8") if path.exists() else ""


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
