"""Lagrangian dynamics of the fixed-hip biped: ``M(q) qdd + C(q, qd) qd + g(q) = tau`` (biped thesis §3.3).

The two legs are coupled in the cooperative-robotics way of §3.3.3: the hip
is a common fixed base, so (eq. 3.101)

    M = diag(M_SPD(q1..3), M_SPI(q4..6)),  C = diag(C_SPD, C_SPI),  g = [g_SPD; g_SPI].

Each leg's M, C and g come from the symbolic derivation of :mod:`.derive`
(kinematics of §3.2, energies (3.43)/(3.42), Lagrange's equations (2.15)),
compiled into :mod:`._dynamics_kernels`. ``C`` is the Christoffel-symbol
factorisation, so ``Mdot - 2C`` is skew-symmetric (Property 3, P7, eq. 2.53).

Conventions: SI; ``q``, ``qd``, ``qdd``, ``tau`` have shape (..., 6), ordered
``[right hip, right knee, right ankle, left hip, left knee, left ankle]``
(``theta1 .. theta6``, rad, rad/s, rad/s^2, N m); positive angles swing the
distal link forward, ``q = 0`` is both legs hanging (see :mod:`.model`);
``tau`` is the torque of joint i on link i from link i-1. Gravity acts along
-z0; ``U = 0`` on the horizontal plane through the hip (footnote 8).

``variant`` selects the equations:

* ``"derived"`` (default): the derivation; what rehabkit uses.
* ``"printed"``: the thesis's printed matrices (3.59)–(3.60), typos included
  (spec §3.4): M11 with ``l_c2`` for ``l_c3``, M12 with ``m2 l_c2`` for
  ``m2 l_c2^2`` (M not symmetric), C without the ``theta2dot^2`` term of row 1.
* ``"printed-fixed"``: the printed factorisation with the smallest fixes
  (spec §3.4): M and ``C qd`` are right, but C is not the Christoffel matrix.

Batched inputs broadcast against each other; a single state of shape (6,)
takes a fast path (one compiled call).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError, SingularConfigurationError
from rehabkit.mechanisms.biped import _dynamics_kernels as _gen
from rehabkit.mechanisms.biped import _printed_kernels as _printed
from rehabkit.mechanisms.biped.model import BipedModel, as_joint_array

__all__ = [
    "VARIANTS",
    "mass_matrix",
    "coriolis_matrix",
    "coriolis_vector",
    "gravity_vector",
    "dynamics_terms",
    "inverse_dynamics",
    "forward_dynamics",
    "state_derivative",
    "kinetic_energy",
    "potential_energy",
    "mechanical_energy",
]

VARIANTS = ("derived", "printed", "printed-fixed")

_F64 = np.dtype(np.float64)


def _check_variant(variant: str) -> str:
    if variant not in VARIANTS:
        raise InvalidParameterError(f"variant must be one of {VARIANTS}, got {variant!r}")
    return variant


def _is_state(x: object) -> bool:
    return type(x) is np.ndarray and x.shape == (6,) and x.dtype == _F64 and x.flags.c_contiguous


def _states(*named: tuple[ArrayLike, str]) -> tuple[tuple[int, ...], list[NDArray]]:
    """Validate, broadcast and flatten (..., 6) inputs to contiguous (n, 6) arrays."""
    arrays = [as_joint_array(v, name) for v, name in named]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        shapes = ", ".join(f"{name} {a.shape}" for a, (_, name) in zip(arrays, named))
        raise InvalidParameterError(f"shapes do not broadcast: {shapes}") from None
    flat = [np.ascontiguousarray(np.broadcast_to(a, shape).reshape(-1, 6)) for a in arrays]
    return shape[:-1], flat


def _raise_nonfinite(*named: tuple[ArrayLike, str]) -> None:
    for value, name in named:
        as_joint_array(value, name)  # raises with the joint's name
    raise InvalidParameterError("inputs must be finite")  # pragma: no cover - as_joint_array raised


def _printed_fixed(variant: str) -> bool:
    return variant == "printed-fixed"


def mass_matrix(model: BipedModel, q: ArrayLike, variant: str = "derived") -> NDArray:
    """The inertia matrix M(q), shape (..., 6, 6) (kg m^2), block-diagonal (eqs. 3.60, 3.97, 3.101).

    Per leg (spec §3.4, with the lumped parameters of §1.6)
    ``M11 = p_a + p_b + p_c + 2 p_d cos th2 + 2 p_e cos(th2 + th3) + 2 p_f cos th3``, ...
    """
    if variant == "derived" and _is_state(q):
        out = np.empty((6, 6))
        if _gen.mass_matrix_into(q, model._theta, out):  # type: ignore[attr-defined]
            _raise_nonfinite((q, "q"))
        return out
    _check_variant(variant)
    batch, (qf,) = _states((q, "q"))
    out = np.empty((qf.shape[0], 6, 6))
    if variant == "derived":
        bad = _gen.mass_matrix_batch(qf, model.lumped_parameters, out)
    else:
        bad = _printed.printed_mass_matrix_batch(qf, model.raw_parameters, _printed_fixed(variant), out)
    if bad >= 0:  # pragma: no cover - _states checked finiteness
        _raise_nonfinite((qf[bad], "q"))
    return out.reshape(batch + (6, 6))


def coriolis_matrix(model: BipedModel, q: ArrayLike, qd: ArrayLike, variant: str = "derived") -> NDArray:
    """The Coriolis/centrifugal matrix C(q, qd), shape (..., 6, 6) (N m s), block-diagonal (eq. 3.101).

    ``"derived"``: ``C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i``
    (Christoffel symbols, eqs. 2.49, 2.53), for which ``Mdot = C + C^T``.
    The printed variants return the factorisation printed in (3.60).
    """
    if variant == "derived" and _is_state(q) and _is_state(qd):
        out = np.empty((6, 6))
        if _gen.coriolis_matrix_into(q, qd, model._theta, out):  # type: ignore[attr-defined]
            _raise_nonfinite((q, "q"), (qd, "qd"))
        return out
    _check_variant(variant)
    batch, (qf, qdf) = _states((q, "q"), (qd, "qd"))
    out = np.empty((qf.shape[0], 6, 6))
    if variant == "derived":
        bad = _gen.coriolis_matrix_batch(qf, qdf, model.lumped_parameters, out)
    else:
        bad = _printed.printed_coriolis_matrix_batch(qf, qdf, model.raw_parameters, _printed_fixed(variant), out)
    if bad >= 0:  # pragma: no cover
        _raise_nonfinite((qf[bad], "q"), (qdf[bad], "qd"))
    return out.reshape(batch + (6, 6))


def gravity_vector(model: BipedModel, q: ArrayLike, variant: str = "derived") -> NDArray:
    """The gravity torques g(q) = dU/dq, shape (..., 6) (N m), eqs. (2.25), (3.60), (3.101).

    Per leg ``g1 = G1 sin th1 + G2 sin(th1 + th2) + G3 sin(th1 + th2 + th3)``,
    ``g2 = G2 sin(th1 + th2) + G3 sin(th1 + th2 + th3)``,
    ``g3 = G3 sin(th1 + th2 + th3)`` (printed correctly in the thesis).
    """
    if variant == "derived" and _is_state(q):
        out = np.empty(6)
        if _gen.gravity_vector_into(q, model._theta, out):  # type: ignore[attr-defined]
            _raise_nonfinite((q, "q"))
        return out
    _check_variant(variant)
    if variant != "derived":
        return dynamics_terms(model, q, np.zeros(6), variant)[2]
    batch, (qf,) = _states((q, "q"))
    out = np.empty((qf.shape[0], 6))
    bad = _gen.gravity_vector_batch(qf, model.lumped_parameters, out)
    if bad >= 0:  # pragma: no cover
        _raise_nonfinite((qf[bad], "q"))
    return out.reshape(batch + (6,))


def dynamics_terms(
    model: BipedModel, q: ArrayLike, qd: ArrayLike, variant: str = "derived"
) -> tuple[NDArray, NDArray, NDArray]:
    """The three terms of ``M(q) qdd + C(q, qd) qd + g(q) = tau``, eq. (3.101), in one compiled call.

    (3.100) prints ``qdot`` in the inertia term; it is ``qddot``.

    Parameters
    ----------
    model : the biped.
    q, qd : joint angles (rad) and rates (rad/s), shape (..., 6), broadcast
        against each other.
    variant : ``"derived"`` (default), ``"printed"`` or ``"printed-fixed"``
        (see the module docstring).

    Returns
    -------
    M : (..., 6, 6) inertia matrix (kg m^2), block-diagonal.
    C_qd : (..., 6) Coriolis and centrifugal torques ``C(q, qd) qd`` (N m).
    g : (..., 6) gravity torques (N m).

    Raises
    ------
    InvalidParameterError
        Bad shapes, non-finite values (the message names the joint) or an
        unknown variant.
    """
    if variant == "derived" and _is_state(q) and _is_state(qd):
        M, h, g = np.empty((6, 6)), np.empty(6), np.empty(6)
        if _gen.dynamics_terms_into(q, qd, model._theta, M, h, g):  # type: ignore[attr-defined]
            _raise_nonfinite((q, "q"), (qd, "qd"))
        return M, h, g
    _check_variant(variant)
    batch, (qf, qdf) = _states((q, "q"), (qd, "qd"))
    n = qf.shape[0]
    M, h, g = np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6))
    if variant == "derived":
        bad = _gen.dynamics_terms_batch(qf, qdf, model.lumped_parameters, M, h, g)
    else:
        bad = _printed.printed_terms_batch(qf, qdf, model.raw_parameters, _printed_fixed(variant), M, h, g)
    if bad >= 0:  # pragma: no cover
        _raise_nonfinite((qf[bad], "q"), (qdf[bad], "qd"))
    return M.reshape(batch + (6, 6)), h.reshape(batch + (6,)), g.reshape(batch + (6,))


def coriolis_vector(model: BipedModel, q: ArrayLike, qd: ArrayLike, variant: str = "derived") -> NDArray:
    """``C(q, qd) qd`` (N m), shape (..., 6): Coriolis and centrifugal torques, eq. (2.24)."""
    return dynamics_terms(model, q, qd, variant)[1]


def inverse_dynamics(
    model: BipedModel, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, variant: str = "derived"
) -> NDArray:
    """Joint torques ``tau = M(q) qdd + C(q, qd) qd + g(q)`` (N m), shape (..., 6), eqs. (2.23), (3.101)."""
    batch, (qf, qdf, qddf) = _states((q, "q"), (qd, "qd"), (qdd, "qdd"))
    M, h, g = dynamics_terms(model, qf, qdf, variant)
    tau = np.einsum("nij,nj->ni", M, qddf) + h + g
    return tau.reshape(batch + (6,))


def forward_dynamics(
    model: BipedModel, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, variant: str = "derived"
) -> NDArray:
    """Joint accelerations ``qdd = M(q)^-1 (tau - C(q, qd) qd - g(q))`` (rad/s^2), eqs. (2.26), (4.11).

    One 3x3 solve per leg (the model is block-diagonal): Cholesky for the
    derived M, Cramer's rule for the printed (non-symmetric) one.

    Parameters
    ----------
    model : the biped.
    q, qd, tau : joint angles (rad), rates (rad/s) and torques (N m), shape
        (..., 6), broadcast against each other.
    variant : as in :func:`dynamics_terms`.

    Returns
    -------
    qdd : (..., 6) joint accelerations.

    Raises
    ------
    InvalidParameterError
        Bad shapes, non-finite values or an unknown variant.
    SingularConfigurationError
        M is not positive definite (never for valid parameters and the derived M).
    """
    if variant == "derived" and _is_state(q) and _is_state(qd) and _is_state(tau):
        out = np.empty(6)
        theta = model._theta  # type: ignore[attr-defined]
        status = _gen.forward_dynamics_into(q, qd, tau, theta, np.empty((6, 6)), np.empty(6), np.empty(6), out)
        if status == 0:
            return out
        bad, flat = 0, [q.reshape(1, 6), qd.reshape(1, 6), tau.reshape(1, 6)]
    else:
        _check_variant(variant)
        batch, flat = _states((q, "q"), (qd, "qd"), (tau, "tau"))
        qf, qdf, tf = flat
        out = np.empty(qf.shape)
        if variant == "derived":
            bad, status = _gen.forward_dynamics_batch(qf, qdf, tf, model.lumped_parameters, out)
        else:
            bad, status = _printed.printed_forward_dynamics_batch(
                qf, qdf, tf, model.raw_parameters, _printed_fixed(variant), out
            )
        if bad < 0:
            return out.reshape(batch + (6,))
    qf, qdf, tf = flat
    if status == 1:
        _raise_nonfinite((qf[bad], "q"), (qdf[bad], "qd"), (tf[bad], "tau"))
    raise SingularConfigurationError(
        f"inertia matrix ({variant}) is not positive definite at q = {np.degrees(qf[bad]).round(6).tolist()} deg"
    )


def state_derivative(model: BipedModel, x: ArrayLike, tau: ArrayLike, variant: str = "derived") -> NDArray:
    """``d/dt [q; qd] = [qd; M^-1 (tau - C qd - g)]`` for a state ``x = [q; qd]`` of shape (..., 12), eq. (2.26)."""
    if variant == "derived" and type(x) is np.ndarray and x.shape == (12,) and x.dtype == _F64 and _is_state(tau):
        out = np.empty(12)
        out[:6] = x[6:]
        theta = model._theta  # type: ignore[attr-defined]
        xc = x if x.flags.c_contiguous else np.ascontiguousarray(x)
        if _gen.forward_dynamics_into(xc[:6], xc[6:], tau, theta, np.empty((6, 6)), np.empty(6), np.empty(6),
                                      out[6:]) == 0:  # fmt: skip
            return out
    xa = np.asarray(x, dtype=float)
    if xa.ndim == 0 or xa.shape[-1] != 12:
        raise InvalidParameterError(f"state x must be [q; qd] with shape (..., 12), got shape {xa.shape}")
    q, qd = xa[..., :6], xa[..., 6:]
    if xa.ndim == 1:
        q, qd = np.ascontiguousarray(q), np.ascontiguousarray(qd)
        tau = tau if _is_state(tau) else np.ascontiguousarray(as_joint_array(tau, "tau"))
    qdd = forward_dynamics(model, q, qd, tau, variant)
    return np.concatenate([np.broadcast_to(qd, qdd.shape), qdd], axis=-1)


def kinetic_energy(model: BipedModel, q: ArrayLike, qd: ArrayLike) -> NDArray:
    """``K = 1/2 qd^T M(q) qd`` (J), shape (...), eqs. (2.17), (3.43), (3.80)."""
    batch, (qf, qdf) = _states((q, "q"), (qd, "qd"))
    M = mass_matrix(model, qf)
    return (0.5 * np.einsum("ni,nij,nj->n", qdf, M, qdf)).reshape(batch)


def potential_energy(model: BipedModel, q: ArrayLike) -> NDArray:
    """``U(q)`` (J), zero on the plane through the hip, shape (...), eqs. (3.42), (3.81)."""
    batch, (qf,) = _states((q, "q"))
    out = np.empty(qf.shape[0])
    bad = _gen.potential_energy_batch(qf, model.lumped_parameters, out)
    if bad >= 0:  # pragma: no cover
        _raise_nonfinite((qf[bad], "q"))
    return out.reshape(batch)


def mechanical_energy(model: BipedModel, q: ArrayLike, qd: ArrayLike) -> NDArray:
    """``E = K + U`` (J), eq. (2.12); constant along unforced motion of the derived model."""
    return kinetic_energy(model, q, qd) + potential_energy(model, q)
