"""Lagrangian dynamics: spec §3.8 values, properties of M and C, energy, printed typos, sympy, Pinocchio."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit
from scipy.integrate import solve_ivp

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.biped import _dynamics_kernels as _generated
from rehabkit.mechanisms.biped import _lumped_parameters
from rehabkit.mechanisms.biped.dynamics import (
    coriolis_matrix,
    coriolis_vector,
    dynamics_terms,
    forward_dynamics,
    gravity_vector,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    mechanical_energy,
    potential_energy,
    state_derivative,
)
from rehabkit.mechanisms.biped.kinematics import com_positions
from rehabkit.mechanisms.biped.model import BipedModel, Segment, load_biped

PA = load_biped("p-a")


def deg(*values):
    return np.radians(np.array(values, dtype=float))


def right(*angles_deg):
    """A joint vector with the right leg at ``angles_deg`` and the left leg hanging."""
    return np.concatenate([deg(*angles_deg), np.zeros(3)])


def random_model(rng):
    """Different random (valid) parameters for each leg."""
    legs = []
    for _ in range(2):
        segs = []
        for _ in range(3):
            length = rng.uniform(0.05, 0.5)
            segs.append(Segment(length, rng.uniform(0.2, 8.0), rng.uniform(0.1, 0.9) * length, rng.uniform(1e-4, 0.2)))
        legs.append(segs)
    return BipedModel.from_segments(*legs[0], left=tuple(legs[1]), gravity=rng.uniform(1.0, 10.0),
                                    hip_half_width=rng.uniform(0.05, 0.2))  # fmt: skip


def mass_matrix_rate(model, q, qd, h=1e-6):
    """Mdot = sum_k dM/dq_k qd_k by a central difference along qd (error ~ h^2 |qd|^3)."""
    return (mass_matrix(model, q + h * qd) - mass_matrix(model, q - h * qd)) / (2 * h)


# -- spec §3.8 numeric validation values (P-A, g = 9.81) -------------------------------------------------


def test_spec_3_8_inertia_matrices():
    expected_0 = [[0.313005, 0.115586, 0.011108], [0.115586, 0.055382, 0.006430], [0.011108, 0.006430, 0.002277]]
    expected_1 = [[0.278661, 0.098351, 0.010199], [0.098351, 0.055256, 0.006367], [0.010199, 0.006367, 0.002277]]
    np.testing.assert_allclose(mass_matrix(PA, np.zeros(6))[:3, :3], expected_0, atol=5e-7)
    np.testing.assert_allclose(mass_matrix(PA, right(30, -45, 10))[:3, :3], expected_1, atol=5e-7)
    # the left leg has the same parameters, so the same block
    np.testing.assert_allclose(mass_matrix(PA, deg(0, 0, 0, 30, -45, 10))[3:, 3:], expected_1, atol=5e-7)


@pytest.mark.parametrize(
    ("angles", "expected"),
    [
        ((90, 0, 20), (7.80008, 2.28907, 0.16793)),  # right leg target, Exp. 1
        ((-15, -90, -25), (-3.61212, -2.18576, -0.13689)),  # left leg target, Exp. 1
        ((30, -45, 10), (2.19094, -0.56457, -0.01558)),
        ((25, 10, -5), (3.63504, 1.30599, 0.08935)),
    ],
)
def test_spec_3_8_gravity_vectors(angles, expected):
    np.testing.assert_allclose(gravity_vector(PA, right(*angles))[:3], expected, atol=5e-6)
    np.testing.assert_allclose(gravity_vector(PA, np.r_[np.zeros(3), deg(*angles)])[3:], expected, atol=5e-6)


V15_Q = np.concatenate([deg(10, -30, 20), deg(10, -30, 20)])
V15_QD = np.array([0.5, -1.0, 0.8, 0.5, -1.0, 0.8])


def test_spec_3_8_coriolis_vectors_derived_and_printed():
    np.testing.assert_allclose(coriolis_vector(PA, V15_Q, V15_QD)[:3], [9.7e-5, -6.917e-3, 1.520e-4], atol=5e-7)
    printed = coriolis_vector(PA, V15_Q, V15_QD, variant="printed")
    np.testing.assert_allclose(printed[:3], [-0.027666, -0.006917, 0.000152], atol=5e-7)
    np.testing.assert_allclose(printed[3:], printed[:3], rtol=1e-15)


# -- structure ------------------------------------------------------------------------------------------


def test_block_diagonal_coupling_and_independent_legs():
    rng = np.random.default_rng(3)
    model = random_model(rng)
    q, qd = rng.uniform(-2, 2, 6), rng.uniform(-3, 3, 6)
    M, h, g = dynamics_terms(model, q, qd)
    C = coriolis_matrix(model, q, qd)
    for A in (M, C):
        np.testing.assert_array_equal(A[:3, 3:], 0.0)
        np.testing.assert_array_equal(A[3:, :3], 0.0)
    # moving the left leg changes nothing in the right leg's rows (no dynamic cross terms, eq. 3.101)
    q2, qd2 = q.copy(), qd.copy()
    q2[3:], qd2[3:] = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
    M2, h2, g2 = dynamics_terms(model, q2, qd2)
    np.testing.assert_array_equal(M2[:3, :3], M[:3, :3])
    np.testing.assert_array_equal(h2[:3], h[:3])
    np.testing.assert_array_equal(g2[:3], g[:3])


def test_inertia_depends_on_knee_and_ankle_only_and_m33_is_constant():
    rng = np.random.default_rng(4)
    q = rng.uniform(-3, 3, (30, 6))
    shifted = q.copy()
    shifted[:, [0, 3]] = rng.uniform(-3, 3, (30, 2))
    np.testing.assert_allclose(mass_matrix(PA, shifted), mass_matrix(PA, q), atol=1e-15)
    t = PA.right
    np.testing.assert_allclose(mass_matrix(PA, q)[:, 2, 2], t.foot.mass * t.foot.com**2 + t.foot.inertia, rtol=1e-14)
    np.testing.assert_array_equal(gravity_vector(PA, np.zeros(6)), 0.0)
    np.testing.assert_array_equal(forward_dynamics(PA, np.zeros(6), np.zeros(6), np.zeros(6)), 0.0)


def test_inertia_bounds_of_spec_5_2():
    # M depends on (theta2, theta3) only: a 1-degree grid covers the whole configuration space.
    t2, t3 = np.meshgrid(np.radians(np.arange(-180, 180)), np.radians(np.arange(-180, 180)))
    q = np.zeros(t2.shape + (6,))
    q[..., 1], q[..., 2] = t2, t3
    eig = np.linalg.eigvalsh(mass_matrix(PA, q)[..., :3, :3])
    assert eig.min() == pytest.approx(1.40e-3, abs=5e-6)  # alpha of Property 2, P1 (2.41)
    assert eig.max() == pytest.approx(0.3577, abs=5e-5)


states = st.lists(st.floats(-np.pi, np.pi), min_size=6, max_size=6)
rates = st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6)


@settings(max_examples=50, deadline=None)
@given(states)
def test_inertia_matrix_is_symmetric_positive_definite(q):
    M = mass_matrix(PA, np.array(q))
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 1.3e-3


# -- Property 3: skew-symmetry of Mdot - 2C (P7, eq. 2.53) ------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(states, rates)
def test_mdot_minus_2c_is_skew_symmetric(q, qd):
    q, qd = np.array(q), np.array(qd)
    mdot = mass_matrix_rate(PA, q, qd)
    C = coriolis_matrix(PA, q, qd)
    np.testing.assert_allclose(mdot, C + C.T, atol=1e-8)  # Mdot = C + C^T  <=>  Mdot - 2C skew
    N = mdot - 2 * C
    np.testing.assert_allclose(N + N.T, 0.0, atol=2e-8)
    np.testing.assert_allclose(C @ qd, coriolis_vector(PA, q, qd), atol=1e-12)


def test_v15_printed_coriolis_matrices_are_not_skew_consistent_deviation_b3_b4():
    mdot = mass_matrix_rate(PA, V15_Q, V15_QD)

    def asymmetry(variant):
        N = mdot - 2 * coriolis_matrix(PA, V15_Q, V15_QD, variant)
        return np.linalg.norm((N + N.T)[:3, :3], 2)

    assert asymmetry("derived") < 1e-9  # the spec quotes 5e-12 with an exact Mdot
    assert asymmetry("printed") == pytest.approx(0.12, abs=0.01)
    assert asymmetry("printed-fixed") == pytest.approx(0.12, abs=0.01)

    # The power identity qd^T (Mdot/2 - C) qd = 0 (2.54) holds for any C with the right C qd ...
    def power(variant):
        return V15_QD @ (0.5 * mdot - coriolis_matrix(PA, V15_Q, V15_QD, variant)) @ V15_QD

    assert power("derived") == pytest.approx(0, abs=1e-9)
    assert power("printed-fixed") == pytest.approx(0, abs=1e-9)
    # ... and fails for the printed one, whose row 1 lacks a theta2dot^2 term.
    assert abs(power("printed")) > 1e-2


def test_v16_printed_c_qd_lacks_one_centrifugal_term_deviation_b3():
    rng = np.random.default_rng(5)
    model = random_model(rng)
    for _ in range(20):
        q, qd = rng.uniform(-3, 3, 6), rng.uniform(-4, 4, 6)
        diff = coriolis_vector(model, q, qd, "printed") - coriolis_vector(model, q, qd)
        expected = np.zeros(6)
        for leg in range(2):
            t, s, f = model.legs[leg].segments
            a = (s.mass * s.com + f.mass * s.length) * t.length * math.sin(q[3 * leg + 1])
            expected[3 * leg] = a * qd[3 * leg + 1] ** 2  # +(m2 lc2 + m3 l2) l1 sin(theta2) theta2dot^2
        np.testing.assert_allclose(diff, expected, atol=1e-12)
        np.testing.assert_allclose(coriolis_vector(model, q, qd, "printed-fixed"), coriolis_vector(model, q, qd),
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(gravity_vector(model, q, "printed"), gravity_vector(model, q), atol=1e-12)


def test_printed_inertia_typos_deviation_b1_b2():
    rng = np.random.default_rng(6)
    model = random_model(rng)
    q = rng.uniform(-3, 3, (10, 6))
    printed, derived = mass_matrix(model, q, "printed"), mass_matrix(model, q)
    np.testing.assert_allclose(mass_matrix(model, q, "printed-fixed"), derived, atol=1e-13)
    for leg in range(2):
        k = 3 * leg
        t, s, f = model.legs[leg].segments
        c23 = np.cos(q[:, k + 1] + q[:, k + 2])
        # B1: M11 printed with 2 m3 l_c2 l1 cos(theta2 + theta3) instead of l_c3
        np.testing.assert_allclose(printed[:, k, k] - derived[:, k, k],
                                   2 * f.mass * (s.com - f.com) * t.length * c23, atol=1e-13)  # fmt: skip
        # B2: M12 printed with m2 l_c2 instead of m2 l_c2^2; M21 is right, so the printed M is not symmetric
        np.testing.assert_allclose(printed[:, k, k + 1] - derived[:, k, k + 1], s.mass * (s.com - s.com**2), atol=1e-13)
        np.testing.assert_allclose(printed[:, k + 1, k], derived[:, k + 1, k], atol=1e-13)
    # With P-A the printed M even has a negative eigenvalue: the printed model is not a mechanical system.
    eig = np.linalg.eigvals(mass_matrix(PA, right(60, -40, 30), "printed")[:3, :3])
    assert eig.real.min() < -5e-3


# -- energy ------------------------------------------------------------------------------------------------


def test_energies_match_the_kinematics():
    # K = sum 1/2 m |v_c|^2 + 1/2 I w^2 with v_c from the DH centres of mass (3.26-3.36); U = sum m g z_c (3.42).
    rng = np.random.default_rng(11)
    model = random_model(rng)
    for _ in range(10):
        q, qd = rng.uniform(-3, 3, 6), rng.uniform(-3, 3, 6)
        h = 1e-6
        v = (com_positions(model, q + h * qd) - com_positions(model, q - h * qd)) / (2 * h)
        w = np.cumsum(qd.reshape(2, 3), axis=1)
        z = com_positions(model, q)[..., 2]
        k, u = 0.0, 0.0
        for leg in range(2):
            for i, seg in enumerate(model.legs[leg].segments):
                k += 0.5 * seg.mass * v[leg, i] @ v[leg, i] + 0.5 * seg.inertia * w[leg, i] ** 2
                u += seg.mass * model.gravity * z[leg, i]
        assert kinetic_energy(model, q, qd) == pytest.approx(k, rel=1e-8)
        assert potential_energy(model, q) == pytest.approx(u, rel=1e-12, abs=1e-12)
    # g = dU/dq (2.25)
    q = rng.uniform(-3, 3, 6)
    grad = [(potential_energy(model, q + 1e-6 * e) - potential_energy(model, q - 1e-6 * e)) / 2e-6 for e in np.eye(6)]
    np.testing.assert_allclose(gravity_vector(model, q), grad, atol=1e-7)


def _integrate(rhs, x0, t_end):
    return solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-10, atol=1e-12)


def _energy(sol):
    return mechanical_energy(PA, sol.y[:6].T, sol.y[6:].T)


V18_X0 = np.concatenate([deg(60, -40, 30, -30, -60, 10), np.zeros(6)])
ZERO = np.zeros(6)


def test_v18_unforced_derived_model_conserves_energy():
    # Spec V18: E0 = -4.863595 J per leg at q = (60, -40, 30) deg, qd = 0.
    assert mechanical_energy(PA, deg(60, -40, 30, 60, -40, 30), ZERO) == pytest.approx(2 * -4.863595, abs=2e-6)
    for variant in ("derived", "printed-fixed"):  # the minimal fix gives the right C qd, hence the same motion
        sol = _integrate(lambda t, x, v=variant: state_derivative(PA, x, ZERO, v), V18_X0, 5.0)
        assert sol.success
        energy = _energy(sol)
        drift = np.abs(energy - energy[0]).max() / abs(energy[0])
        assert drift < 1e-9, (variant, drift)
        # the legs swing about the stable hanging equilibrium (V17): every joint changes sign
        assert np.all(sol.y[:6].min(axis=1) < 0) and np.all(sol.y[:6].max(axis=1) > 0)


def test_v18_printed_coriolis_matrix_injects_energy_deviation_b3():
    def printed_c(t, x):  # the derived (right) M and g, the C exactly as printed
        q, qd = x[:6], x[6:]
        M, _, g = dynamics_terms(PA, q, qd)
        return np.concatenate([qd, np.linalg.solve(M, -coriolis_matrix(PA, q, qd, "printed") @ qd - g)])

    energy = _energy(_integrate(printed_c, V18_X0, 1.0))
    assert energy[-1] - energy[0] > 2.0  # +2.64 J in 1 s, a quarter of |E0| = 9.1 J
    # dE/dt = qd^T (Mdot/2 - C_printed) qd = -sum_legs a theta1dot theta2dot^2, not zero
    x = V18_X0 + np.r_[np.zeros(6), 0.5, -1.0, 0.8, 0.3, 0.7, -0.2]
    q, qd = x[:6], x[6:]
    power = qd @ (0.5 * mass_matrix_rate(PA, q, qd) - coriolis_matrix(PA, q, qd, "printed")) @ qd
    a = PA.lumped_parameters[0, 1] * np.sin(q[[1, 4]])
    assert power == pytest.approx(-np.sum(a * qd[[0, 3]] * qd[[1, 4]] ** 2), rel=1e-6)


def test_printed_model_with_its_inertia_typos_blows_up_deviation_b2():
    # With its indefinite M the printed model gains 40 % of |E0| in 15 ms (and the integrator stops soon after).
    printed = _energy(_integrate(lambda t, x: state_derivative(PA, x, ZERO, "printed"), V18_X0, 0.015))
    derived = _energy(_integrate(lambda t, x: state_derivative(PA, x, ZERO), V18_X0, 0.015))
    assert printed[-1] - printed[0] > 3.0
    assert abs(derived[-1] - derived[0]) < 1e-10


# -- forward and inverse dynamics, batches, input errors -----------------------------------------------------------


def test_forward_and_inverse_dynamics_are_inverse():
    rng = np.random.default_rng(12)
    model = random_model(rng)
    q, qd, tau = rng.uniform(-3, 3, (3, 5, 6)), rng.uniform(-3, 3, (3, 5, 6)), rng.uniform(-5, 5, (3, 5, 6))
    for variant in ("derived", "printed-fixed"):
        qdd = forward_dynamics(model, q, qd, tau, variant)
        assert qdd.shape == (3, 5, 6)
        np.testing.assert_allclose(inverse_dynamics(model, q, qd, qdd, variant), tau, atol=1e-9)
    M, h, g = dynamics_terms(model, q[1, 2], qd[1, 2])
    np.testing.assert_allclose(forward_dynamics(model, q[1, 2], qd[1, 2], tau[1, 2]),
                               np.linalg.solve(M, tau[1, 2] - h - g), rtol=1e-12, atol=1e-12)  # fmt: skip
    x = np.concatenate([q, qd], axis=-1)
    np.testing.assert_allclose(state_derivative(model, x, tau)[..., 6:], forward_dynamics(model, q, qd, tau))
    np.testing.assert_array_equal(state_derivative(model, x[0, 0], tau[0, 0]),
                                  np.r_[qd[0, 0], forward_dynamics(model, q[0, 0], qd[0, 0], tau[0, 0])])  # fmt: skip


def test_batches_equal_single_states():
    rng = np.random.default_rng(13)
    q, qd = rng.uniform(-3, 3, (4, 6)), rng.uniform(-3, 3, (4, 6))
    M, h, g = dynamics_terms(PA, q, qd)
    C = coriolis_matrix(PA, q, qd)
    for i in range(4):
        single = dynamics_terms(PA, q[i], qd[i])
        np.testing.assert_array_equal(M[i], single[0])
        np.testing.assert_array_equal(h[i], single[1])
        np.testing.assert_array_equal(g[i], gravity_vector(PA, q[i]))
        np.testing.assert_array_equal(C[i], coriolis_matrix(PA, q[i], qd[i]))
        np.testing.assert_array_equal(M[i], mass_matrix(PA, list(q[i])))
    # broadcasting: one velocity for all configurations
    np.testing.assert_array_equal(dynamics_terms(PA, q, qd[0])[1][2], coriolis_vector(PA, q[2], qd[0]))
    assert kinetic_energy(PA, q, qd).shape == (4,) and potential_energy(PA, q[0]).shape == ()


def test_bad_inputs():
    with pytest.raises(InvalidParameterError, match=r"variant must be one of \('derived', 'printed', 'printed-f"):
        mass_matrix(PA, np.zeros(6), variant="thesis")
    with pytest.raises(InvalidParameterError, match=r"qd \(right ankle\) must be finite, got nan"):
        dynamics_terms(PA, np.zeros(6), np.array([0, 0, math.nan, 0, 0, 0]))
    with pytest.raises(InvalidParameterError, match=r"tau \(left knee\) must be finite"):
        forward_dynamics(PA, np.zeros(6), np.zeros(6), np.array([0, 0, 0, 0, math.inf, 0]))
    with pytest.raises(InvalidParameterError, match=r"tau \(left knee\) must be finite"):
        forward_dynamics(PA, np.zeros((2, 6)), np.zeros(6), [[0] * 6, [0, 0, 0, 0, math.inf, 0]])
    with pytest.raises(InvalidParameterError, match=r"q \(right hip\) must be finite"):
        gravity_vector(PA, np.array([math.inf, 0, 0, 0, 0, 0]))
    with pytest.raises(InvalidParameterError, match=r"shapes do not broadcast: q \(2, 6\), qd \(3, 6\)"):
        dynamics_terms(PA, np.zeros((2, 6)), np.zeros((3, 6)))
    with pytest.raises(InvalidParameterError, match=r"shape \(\.\.\., 6\)"):
        coriolis_matrix(PA, np.zeros(6), np.zeros(5))
    with pytest.raises(InvalidParameterError, match=r"\[q; qd\] with shape \(\.\.\., 12\)"):
        state_derivative(PA, np.zeros(6), np.zeros(6))


def test_in_place_kernels_compile_without_the_runtime():
    # The *_into kernels are meant for compiled plant steps (rehabkit.sim.loop components use _nrt=False).
    @njit(_nrt=False)
    def step(x, tau, theta, work_m, work_h, work_g, xdot):
        status = _generated.forward_dynamics_into(x[:6], x[6:], tau, theta, work_m, work_h, work_g, xdot[6:])
        for i in range(6):
            xdot[i] = x[6 + i]
        return status

    rng = np.random.default_rng(14)
    x, tau, xdot = rng.uniform(-2, 2, 12), rng.uniform(-1, 1, 6), np.empty(12)
    assert step(x, tau, PA.lumped_parameters, np.empty((6, 6)), np.empty(6), np.empty(6), xdot) == 0
    np.testing.assert_allclose(xdot, state_derivative(PA, x, tau), rtol=1e-14)
    x[2] = math.nan
    assert step(x, tau, PA.lumped_parameters, np.empty((6, 6)), np.empty(6), np.empty(6), xdot) == 1


# -- the symbolic derivation and the generated code ------------------------------------------------------------------


def test_generated_code_evaluates_the_symbolic_derivation():
    sp = pytest.importorskip("sympy")
    from rehabkit.mechanisms.biped.derive import RAW_PARAMETER_NAMES, derive_leg, lump_parameters

    leg = derive_leg(1)
    params = [leg.params[n] for n in RAW_PARAMETER_NAMES]
    args = (*leg.q, *leg.qd, *params)
    f_m = sp.lambdify(args, leg.mass_matrix, "numpy")
    f_c = sp.lambdify(args, leg.coriolis_matrix, "numpy")
    f_h = sp.lambdify(args, leg.coriolis_vector, "numpy")
    f_g = sp.lambdify(args, leg.gravity, "numpy")
    f_th = sp.lambdify(params, list(lump_parameters().definitions), "numpy")
    rng = np.random.default_rng(15)
    for _ in range(5):
        model = random_model(rng)
        q, qd = rng.uniform(-3, 3, 6), rng.uniform(-3, 3, 6)
        M, h, g = dynamics_terms(model, q, qd)
        C = coriolis_matrix(model, q, qd)
        for k in range(2):
            s = slice(3 * k, 3 * k + 3)
            a = (*q[s], *qd[s], *model.raw_parameters[k])
            np.testing.assert_allclose(M[s, s], f_m(*a), rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(C[s, s], f_c(*a), rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(h[s], np.ravel(f_h(*a)), rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(g[s], np.ravel(f_g(*a)), rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(model.lumped_parameters[k], f_th(*model.raw_parameters[k]), rtol=1e-14)
    # the symbolic Christoffel C satisfies Mdot = C + C^T identically
    mdot = sum((leg.mass_matrix.diff(qi) * vi for qi, vi in zip(leg.q, leg.qd)), sp.zeros(3, 3))
    assert (mdot - leg.coriolis_matrix - leg.coriolis_matrix.T).applyfunc(sp.simplify) == sp.zeros(3, 3)
    assert [str(d) for d in lump_parameters().definitions] == list(_lumped_parameters.LUMPED_PARAMETER_EXPRESSIONS)


def test_derive_regenerates_the_checked_in_files(tmp_path):
    sp = pytest.importorskip("sympy")
    from rehabkit.mechanisms.biped import derive

    assert derive.main(["--output-dir", str(tmp_path)]) == 0
    assert derive.main(["--check", "--output-dir", str(tmp_path)]) == 0
    out = tmp_path / "_dynamics_kernels.py"
    out.write_text(out.read_text() + "# edited\n")
    assert derive.main(["--check", "--output-dir", str(tmp_path)]) == 1
    if sp.__version__ != _generated.SYMPY_VERSION:
        pytest.skip(f"the kernels were written with sympy {_generated.SYMPY_VERSION}, this is {sp.__version__}")
    for name, text in derive.generate_sources().items():
        assert text == (derive.HERE / name).read_text(encoding="utf-8"), name


def test_derive_without_sympy_says_which_extra_to_install(tmp_path):
    """One line on stderr and exit 2, not a traceback, when sympy is missing (simulated by a stub that fails)."""
    import subprocess
    import sys

    (tmp_path / "sympy.py").write_text("raise ImportError('No module named sympy')\n")
    done = subprocess.run([sys.executable, "-m", "rehabkit.mechanisms.biped.derive", "--check"], capture_output=True,
                          text=True, env={**__import__("os").environ, "PYTHONPATH": str(tmp_path)})  # fmt: skip
    assert done.returncode == 2
    expected = "error: the symbolic derivation needs sympy: pip install 'rehabkit[symbolic]'"
    assert done.stderr.strip().splitlines() == [expected]


# -- Pinocchio as the oracle -------------------------------------------------------------------------------------------


def test_against_pinocchio():
    pin = pytest.importorskip("pinocchio")
    from rehabkit.mechanisms.biped.pinocchio_model import build_pinocchio_model

    rng = np.random.default_rng(16)
    for model in (PA, random_model(rng), random_model(rng)):
        pm = build_pinocchio_model(model)
        data = pm.createData()
        assert pm.nq == pm.nv == 6
        for _ in range(10):
            q, qd, tau = rng.uniform(-3, 3, 6), rng.uniform(-4, 4, 6), rng.uniform(-5, 5, 6)
            M, h, g = dynamics_terms(model, q, qd)
            upper = np.triu(pin.crba(pm, data, q))
            np.testing.assert_allclose(M, upper + np.triu(upper, 1).T, atol=1e-12)
            gp = pin.computeGeneralizedGravity(pm, data, q).copy()
            np.testing.assert_allclose(g, gp, atol=1e-11)
            np.testing.assert_allclose(h, pin.nonLinearEffects(pm, data, q, qd) - gp, atol=1e-11)
            # Pinocchio's Coriolis matrix (the one with Mdot - 2C skew) is our Christoffel C
            np.testing.assert_allclose(coriolis_matrix(model, q, qd), pin.computeCoriolisMatrix(pm, data, q, qd),
                                       atol=1e-12)  # fmt: skip
            np.testing.assert_allclose(forward_dynamics(model, q, qd, tau), pin.aba(pm, data, q, qd, tau),
                                       rtol=1e-9, atol=1e-9)  # fmt: skip
            # the kinematics too: the knee/ankle joints sit where the DH chain puts them
            pin.forwardKinematics(pm, data, q)
            from rehabkit.mechanisms.biped.kinematics import joint_positions

            points = joint_positions(model, q)
            for j in range(6):
                np.testing.assert_allclose(data.oMi[j + 1].translation, points[j // 3, j % 3], atol=1e-14)
