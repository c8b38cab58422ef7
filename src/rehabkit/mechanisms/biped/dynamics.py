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
* ``"printed"``: the thesis's printed matrices (3.56)–(3.60), typos included
  (docs/deviations.md, B1–B3): M11 with ``l_c2`` for ``l_c3``, M12 with
  ``m2 l_c2`` for ``m2 l_c2^2`` (M not symmetric), C without the
  ``theta2dot^2`` term of row 1.
* ``"printed-fixed"``: the printed factorisation with the smallest fixes
  (docs/deviations.md, B3–B4): M and ``C qd`` are right, but C is not the
  Christoffel matrix.

Batched inputs broadcast against each other; a single state of shape (6,)
takes a fast path (one compiled call).

Per leg, M, C and g depend on the raw parameters of thesis Table 3.3 only
through nine combinations (linearity in the dynamic parameters, Property 1,
eq. 2.38), written here as in the entries of (3.59)::

    p_a = m1 l_c1^2 + (m2 + m3) l1^2 + I1     p_d = (m2 l_c2 + m3 l2) l1    G1 = (m1 l_c1 + (m2 + m3) l1) g
    p_b = m2 l_c2^2 + m3 l2^2 + I2            p_e = m3 l_c3 l1              G2 = (m2 l_c2 + m3 l2) g
    p_c = m3 l_c3^2 + I3                      p_f = m3 l_c3 l2              G3 = m3 l_c3 g

(the model keeps them as :attr:`~rehabkit.mechanisms.biped.model.BipedModel.lumped_parameters`,
in the order :mod:`.derive` finds them).

Examples
--------
>>> import numpy as np
>>> from rehabkit.mechanisms.biped import load_biped
>>> from rehabkit.mechanisms.biped.dynamics import forward_dynamics, inverse_dynamics
>>> model = load_biped()
>>> q, qd, qdd = np.radians([30, -60, 20, -15, -90, -25]), np.full(6, 0.5), np.ones(6)
>>> tau = inverse_dynamics(model, q, qd, qdd)
>>> bool(np.allclose(forward_dynamics(model, q, qd, tau), qdd))
True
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
    """The inertia matrix M(q), shape (..., 6, 6) (kg m^2), block-diagonal (eqs. 3.59–3.60, 3.96–3.97, 3.101).

    Per leg, with the lumped parameters of the module docstring and the
    leg's knee and ankle angles ``th2``, ``th3`` (the derived M, symmetric;
    the printed one differs in M11 and M12, docs/deviations.md B1–B2)::

        M11 = p_a + p_b + p_c + 2 p_d cos th2 + 2 p_e cos(th2 + th3) + 2 p_f cos th3
        M12 = p_b + p_c + p_d cos th2 + p_e cos(th2 + th3) + 2 p_f cos th3
        M13 = p_c + p_e cos(th2 + th3) + p_f cos th3
        M22 = p_b + p_c + 2 p_f cos th3,   M23 = p_c + p_f cos th3,   M33 = p_c

    Parameters
    ----------
    model : BipedModel
        The biped.
    q : array_like, shape (..., 6)
        Joint angles (rad).
    variant : {"derived", "printed", "printed-fixed"}, optional
        See the module docstring.

    Returns
    -------
    ndarray, shape (..., 6, 6)
        Zero outside the two 3x3 leg blocks.

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite (the message names the joint), or an unknown variant.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> mass_matrix(load_biped(), np.zeros(6))[:3, :3].round(4)  # the right leg's block, legs hanging
    array([[0.313 , 0.1156, 0.0111],
           [0.1156, 0.0554, 0.0064],
           [0.0111, 0.0064, 0.0023]])
    >>> M = mass_matrix(load_biped(), np.radians([30, -60, 20, 0, 0, 0]), variant="printed")
    >>> bool(np.allclose(M, M.T))  # the printed M12 is not M21 (docs/deviations.md, B2)
    False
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
    The printed variants return the factorisation printed in (3.59)–(3.60).

    Parameters
    ----------
    model : BipedModel
        The biped.
    q, qd : array_like, shape (..., 6)
        Joint angles (rad) and rates (rad/s), broadcast against each other.
    variant : {"derived", "printed", "printed-fixed"}, optional
        See the module docstring.

    Returns
    -------
    ndarray, shape (..., 6, 6)
        Zero outside the two 3x3 leg blocks.

    Raises
    ------
    InvalidParameterError
        Bad shapes, non-finite values (the message names the joint) or an unknown variant.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> model, q, qd = load_biped(), np.radians([30, -60, 20, 0, 0, 0]), np.array([0.5, -1, 0.8, 0, 0, 0])
    >>> C = coriolis_matrix(model, q, qd)
    >>> bool(np.allclose(C @ qd, coriolis_vector(model, q, qd)))
    True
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

    Parameters
    ----------
    model : BipedModel
        The biped.
    q : array_like, shape (..., 6)
        Joint angles (rad).
    variant : {"derived", "printed", "printed-fixed"}, optional
        See the module docstring (all three give the same g).

    Returns
    -------
    ndarray, shape (..., 6)

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite, or an unknown variant.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> gravity_vector(load_biped(), np.radians([90, 0, 20, -15, -90, -25])).round(4)  # Experiment 1's set-points
    array([ 7.8001,  2.2891,  0.1679, -3.6121, -2.1858, -0.1369])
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

    (3.100) prints ``qdot`` in the inertia term; it is ``qddot`` (docs/deviations.md, B5).

    Parameters
    ----------
    model : BipedModel
        The biped.
    q, qd : array_like, shape (..., 6)
        Joint angles (rad) and rates (rad/s), broadcast against each other.
    variant : {"derived", "printed", "printed-fixed"}, optional
        See the module docstring.

    Returns
    -------
    M : ndarray, shape (..., 6, 6)
        Inertia matrix (kg m^2), block-diagonal.
    C_qd : ndarray, shape (..., 6)
        Coriolis and centrifugal torques ``C(q, qd) qd`` (N m).
    g : ndarray, shape (..., 6)
        Gravity torques (N m).

    Raises
    ------
    InvalidParameterError
        Bad shapes, non-finite values (the message names the joint) or an
        unknown variant.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> q, qd = np.radians([30, -60, 20, 0, 0, 0]), np.array([0.5, -1, 0.8, 0, 0, 0])
    >>> M, C_qd, g = dynamics_terms(load_biped(), q, qd)
    >>> M.shape, C_qd[:3].round(4), g[:3].round(4)
    ((6, 6), array([-0.0003, -0.0125, -0.0004]), array([ 1.6639, -1.0916, -0.031 ]))
    >>> [a.shape for a in dynamics_terms(load_biped(), np.zeros((4, 6)), qd)]  # qd broadcast
    [(4, 6, 6), (4, 6), (4, 6)]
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
    """``C(q, qd) qd`` (N m), shape (..., 6): Coriolis and centrifugal torques, eq. (2.24).

    Parameters
    ----------
    model : BipedModel
        The biped.
    q, qd : array_like, shape (..., 6)
        Joint angles (rad) and rates (rad/s), broadcast against each other.
    variant : {"derived", "printed", "printed-fixed"}, optional
        See the module docstring; ``"printed"`` lacks a ``theta2dot^2`` term
        in rows 1 and 4 (docs/deviations.md, B3).

    Returns
    -------
    ndarray, shape (..., 6)

    Raises
    ------
    InvalidParameterError
        Bad shapes, non-finite values or an unknown variant.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> model, q, qd = load_biped(), np.radians([30, -60, 20, 0, 0, 0]), np.array([0.5, -1, 0.8, 0, 0, 0])
    >>> (coriolis_vector(model, q, qd, "printed") - coriolis_vector(model, q, qd))[:3].round(4) + 0.0
    array([-0.0481,  0.    ,  0.    ])
    """
    return dynamics_terms(model, q, qd, variant)[1]


def inverse_dynamics(
    model: BipedModel, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, variant: str = "derived"
) -> NDArray:
    """Joint torques ``tau = M(q) qdd + C(q, qd) qd + g(q)`` (N m), shape (..., 6), eqs. (2.23), (3.101).

    Parameters
    ----------
    model : BipedModel
        The biped.
    q, qd, qdd : array_like, shape (..., 6)
        Joint angles (rad), rates (rad/s) and accelerations (rad/s^2), broadcast against each other.
    variant : {"derived", "printed", "printed-fixed"}, optional
        See the module docstring.

    Returns
    -------
    ndarray, shape (..., 6)

    Raises
    ------
    InvalidParameterError
        Bad shapes, non-finite values or an unknown variant.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> model, q = load_biped(), np.radians([30, -60, 20, 0, 0, 0])
    >>> bool(np.allclose(inverse_dynamics(model, q, np.zeros(6), np.zeros(6)), gravity_vector(model, q)))  # statics
    True
    """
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
    model : BipedModel
        The biped.
    q, qd, tau : array_like, shape (..., 6)
        Joint angles (rad), rates (rad/s) and torques (N m), broadcast against each other.
    variant : {"derived", "printed", "printed-fixed"}, optional
        As in :func:`dynamics_terms`.

    Returns
    -------
    qdd : ndarray, shape (..., 6)
        Joint accelerations (rad/s^2).

    Raises
    ------
    InvalidParameterError
        Bad shapes, non-finite values or an unknown variant.
    SingularConfigurationError
        M is not positive definite (never for valid parameters and the derived M).

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> model = load_biped()
    >>> forward_dynamics(model, np.zeros(6), np.zeros(6), np.zeros(6))  # hanging at rest: an equilibrium
    array([0., 0., 0., 0., 0., 0.])
    >>> q, qd = np.radians([30, -60, 20, 0, 0, 0]), np.zeros(6)
    >>> forward_dynamics(model, q, qd, np.zeros(6))[:3].round(2)  # released: the leg falls
    array([-28.29,  70.78, -57.16])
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
    """``d/dt [q; qd] = [qd; M^-1 (tau - C qd - g)]`` for a state ``x = [q; qd]`` of shape (..., 12), eq. (2.26).

    Parameters
    ----------
    model : BipedModel
        The biped.
    x : array_like, shape (..., 12)
        The state: joint angles (rad), then rates (rad/s).
    tau : array_like, shape (..., 6)
        Joint torques (N m), broadcast against the state.
    variant : {"derived", "printed", "printed-fixed"}, optional
        As in :func:`dynamics_terms`.

    Returns
    -------
    ndarray, shape (..., 12)
        ``[qd; qdd]``.

    Raises
    ------
    InvalidParameterError
        ``x`` is not (..., 12), bad shapes or non-finite values, or an unknown variant.
    SingularConfigurationError
        As in :func:`forward_dynamics`.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> model = load_biped()
    >>> x = np.concatenate([np.radians([30, -60, 20, 0, 0, 0]), np.full(6, 0.1)])
    >>> xdot = state_derivative(model, x, gravity_vector(model, x[:6]))
    >>> xdot[:6].tolist() == x[6:].tolist(), xdot.shape
    (True, (12,))
    """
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
    """``K = 1/2 qd^T M(q) qd`` (J), shape (...), eqs. (2.17), (3.43), (3.80).

    Parameters
    ----------
    model : BipedModel
        The biped.
    q, qd : array_like, shape (..., 6)
        Joint angles (rad) and rates (rad/s), broadcast against each other.

    Returns
    -------
    ndarray, shape (...)
        A 0-d array for a single state.

    Raises
    ------
    InvalidParameterError
        Bad shapes or non-finite values.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> round(float(kinetic_energy(load_biped(), np.zeros(6), [1, 0, 0, 0, 0, 0])), 4)  # 1/2 M11 at q = 0
    0.1565
    """
    batch, (qf, qdf) = _states((q, "q"), (qd, "qd"))
    M = mass_matrix(model, qf)
    return (0.5 * np.einsum("ni,nij,nj->n", qdf, M, qdf)).reshape(batch)


def potential_energy(model: BipedModel, q: ArrayLike) -> NDArray:
    """``U(q)`` (J), zero on the plane through the hip, shape (...), eqs. (3.42), (3.81).

    The heights are z0 (docs/deviations.md, B9).

    Parameters
    ----------
    model : BipedModel
        The biped.
    q : array_like, shape (..., 6)
        Joint angles (rad).

    Returns
    -------
    ndarray, shape (...)

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> round(float(potential_energy(load_biped(), np.zeros(6))), 4)  # -2 (G1 + G2 + G3), legs hanging
    -15.6217
    """
    batch, (qf,) = _states((q, "q"))
    out = np.empty(qf.shape[0])
    bad = _gen.potential_energy_batch(qf, model.lumped_parameters, out)
    if bad >= 0:  # pragma: no cover
        _raise_nonfinite((qf[bad], "q"))
    return out.reshape(batch)


def mechanical_energy(model: BipedModel, q: ArrayLike, qd: ArrayLike) -> NDArray:
    """``E = K + U`` (J), eq. (2.12); constant along unforced motion of the derived model.

    Parameters
    ----------
    model : BipedModel
        The biped.
    q, qd : array_like, shape (..., 6)
        Joint angles (rad) and rates (rad/s), broadcast against each other.

    Returns
    -------
    ndarray, shape (...)

    Raises
    ------
    InvalidParameterError
        Bad shapes or non-finite values.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> model, q, qd = load_biped(), np.radians([30, -60, 20, 0, 0, 0]), np.array([0.5, -1, 0.8, 0, 0, 0])
    >>> bool(np.isclose(mechanical_energy(model, q, qd), kinetic_energy(model, q, qd) + potential_energy(model, q)))
    True
    """
    return kinetic_energy(model, q, qd) + potential_energy(model, q)
