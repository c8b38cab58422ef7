"""Backstepping (6.23) and the extended state observer (6.27)-(6.29): spec V22 and the error dynamics."""

import numpy as np
import pytest

from rehabkit.control.backstepping import backstepping_voltage, saturate
from rehabkit.control.observers import discretize_eso, eso_gains, eso_matrices, eso_step
from rehabkit.errors import InvalidParameterError


def test_v22_observer_gains_and_poles():
    assert eso_gains(1.0, 40.0) == pytest.approx((2.56e6, 256000.0, 9600.0, 160.0))
    a, _ = eso_matrices(1.0, 40.0, 0.1257)
    np.testing.assert_allclose(np.linalg.eigvals(a), -40.0, atol=0.05)  # a quadruple pole: ~eps^(1/4) spread
    ad, _ = discretize_eso(1.0, 40.0, 0.1257, 1e-3)
    np.testing.assert_allclose(np.abs(np.linalg.eigvals(ad)), np.exp(-40e-3), atol=1e-4)


def test_observer_recovers_velocity_and_the_lumped_disturbance():
    """A carriage-like motion x1 = A sin(w t): y2 -> x2 and eta1 -> Phi = x1'' - g u."""
    g, dt, amp, w = 0.126, 1e-3, 0.05, 2 * np.pi * 0.5
    ad, bd = discretize_eso(1.0, 40.0, g, dt)
    z = np.zeros(4)
    errs_v, errs_phi = [], []
    for k in range(4000):
        t = k * dt
        x1, x2, x1dd = amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)
        u = 3.0 * np.sin(3.0 * t)
        if k > 2000:  # after the observer's transient (poles at -40 rad/s)
            errs_v.append(z[1] - x2)
            errs_phi.append(z[2] - (x1dd - g * u))
        z = eso_step(z, ad, bd, x1, u)
    assert np.max(np.abs(errs_v)) < 0.02 * amp * w
    assert np.max(np.abs(errs_phi)) < 0.05 * amp * w * w + 0.05 * g * 3.0


def test_backstepping_closes_the_error_dynamics_of_the_thesis():
    """With exact x2 and Phi, z1' = -k1 z1 + z2 and z2' = -z1 - k2 z2: eigenvalues -599.950, -580.050."""
    k1, k2 = 600.0, 580.0
    np.testing.assert_allclose(
        np.sort(np.linalg.eigvals([[-k1, 1.0], [-1.0, -k2]]).real), [-599.950, -580.050], atol=1e-3
    )
    g, phi = 0.2, 1.5
    x1, x2, r, rd, rdd = 0.01, 0.02, 0.0, 0.0, 0.0
    u = backstepping_voltage(x1, x2, phi, r, rd, rdd, k1, k2, g)
    z1 = x1 - r
    z2 = x2 + k1 * z1 - rd
    z2_dot = (phi + g * u) + k1 * (x2 - rd) - rdd
    assert z2_dot == pytest.approx(-z1 - k2 * z2)
    assert saturate(20.0, 12.0) == 12.0 and saturate(-20.0, 12.0) == -12.0 and saturate(3.0, 12.0) == 3.0


def test_bad_observer_settings():
    with pytest.raises(InvalidParameterError, match="omega_n"):
        eso_gains(1.0, -1.0)
    with pytest.raises(InvalidParameterError, match="period"):
        discretize_eso(1.0, 40.0, 0.1, 0.0)


def test_compiled_control_laws_equal_their_readable_forms():
    """The hand-expanded kernels the loop runs (rehabkit.control._kernels) against the NumPy forms."""
    from rehabkit.control import _kernels
    from rehabkit.control.pd import PDLaw, pd_gravity_torque

    rng = np.random.default_rng(11)
    ad, bd = discretize_eso(1.0, 40.0, 0.1257, 1e-3)
    for _ in range(20):
        z = rng.normal(size=4)
        x1, u = rng.normal(), rng.normal()
        in_place = z.copy()
        _kernels.eso_step(in_place, ad, bd, x1, u)
        np.testing.assert_allclose(in_place, eso_step(z, ad, bd, x1, u), rtol=1e-13, atol=1e-13)
        args = rng.normal(size=6)
        assert _kernels.backstepping_voltage(*args, 600.0, 580.0, 0.126) == pytest.approx(
            float(backstepping_voltage(*args, 600.0, 580.0, 0.126)), rel=1e-13)  # fmt: skip
        v = rng.normal(scale=20.0)
        assert _kernels.saturate(v, 12.0) == float(saturate(v, 12.0))
        q, qd, qr, qdr, kp, kv, g = (rng.normal(size=6) for _ in range(7))
        for law in PDLaw:
            tau = np.zeros(6)
            _kernels.pd_gravity_torque_into(q, qd, qr, qdr, kp, kv, int(law), g, tau)
            np.testing.assert_allclose(tau, pd_gravity_torque(q, qd, qr, qdr, kp, kv, law, g), rtol=1e-13, atol=1e-13)


def test_the_estimation_observer_follows_a_load_step_without_the_control_observers_overshoot():
    """A load steps onto a carriage the motor holds still (x'' = d + g u = 0, u = -d/g from t = 0): the third-order
    observer's estimate of d rises to it without overshoot, about 3/w late; the control law's GPI observer (6.27)
    overshoots it by half (why the patient's torque has an observer of its own)."""
    from rehabkit.control.observers import discretize_disturbance_observer, discretize_eso

    dt, n, g = 1e-3, 1500, 0.1
    u = -1.0 / g  # the command that holds the carriage against the unit disturbance
    ad3, bd3 = discretize_disturbance_observer(80.0, g, dt)
    ad4, bd4 = discretize_eso(1.0, 40.0, g, dt)
    z3, z4 = np.zeros(3), np.zeros(4)
    d3, d4 = [], []
    for _ in range(n):
        d3.append(z3[2])
        d4.append(z4[2])
        z3 = ad3 @ z3 + bd3 @ np.array([0.0, u])
        z4 = ad4 @ z4 + bd4 @ np.array([0.0, u])
    d3, d4 = np.array(d3), np.array(d4)
    assert d3.max() < 1.0 + 1e-9 and abs(d3[-1] - 1.0) < 1e-6
    half = int(np.argmax(d3 >= 0.5)) * dt
    assert 0.02 < half < 0.05  # the delay of w^3 / (s + w)^3 at 80 rad/s: its median 2.67/w = 33 ms
    assert d4.max() > 1.3  # the GPI observer's zero overshoots
