"""The reusable fixed-rate loop, metrics and records, on a plant simple enough to solve by hand.

Plant: a unit mass with viscous damping c, x'' = -c x' + u, integrated exactly over each period with u held
(zero-order hold). Controller: PD towards a reference. Supervisor: stops when |x| passes a limit.
"""

import math

import numpy as np
import pytest
from numba import njit

from rehabkit.mechanisms.ankle.plant import zoh_coefficients
from rehabkit.sim.loop import run_fixed_rate
from rehabkit.sim.metrics import max_abs, rms, time_at_limit
from rehabkit.sim.record import write_csv

DT = 1e-3
C = 2.0


@njit(cache=False, _nrt=False)
def mass_plant(t, dt, x, u, params, work, aux):
    e, f, g = params[0], params[1], params[2]
    x0, v0 = x[0], x[1]
    x[0] = x0 + f * v0 + g * u[0]
    x[1] = e * v0 + f * u[0]
    aux[0] = t + dt  # the time the state now belongs to


@njit(cache=False, _nrt=False)
def exact_sensor(t, x, params, y):
    y[0] = x[0]
    y[1] = x[1]
    return 0


@njit(cache=False, _nrt=False)
def pd(t, y, ref, params, state, u):
    u[0] = params[0] * (ref[0] - y[0]) - params[1] * y[1]
    state[0] += 1.0  # ticks the controller ran


@njit(cache=False, _nrt=False)
def limit_supervisor(t, y, status, u, ref, aux, params, state):
    return 1 if abs(y[0]) > params[0] else 0


def _run(n, target, limit=np.inf, ramp=50):
    ref = np.zeros((n, 1))
    ref[:, 0] = target
    records = (np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 1)), np.zeros((n, 1)), np.zeros(n, dtype=np.int64))
    x, ctrl_state = np.zeros(2), np.zeros(1)
    out = run_fixed_rate(n, DT, ramp, mass_plant, zoh_coefficients(C, DT), (np.zeros(1),), x, np.zeros(1),
                         exact_sensor, (0.0,), np.zeros(2), pd, np.array([400.0, 40.0]), ctrl_state, np.zeros(1),
                         limit_supervisor, np.array([limit]), np.zeros(1), ref, *records)  # fmt: skip
    return out, records, ctrl_state


def test_zero_order_hold_is_exact_and_every_signal_is_recorded():
    (count, reason, stop), (rx, ry, ru, raux, rstatus), ctrl = _run(2000, 1.0)
    assert (count, reason, stop) == (2000, 0, -1) and ctrl[0] == 2000
    # each period: the exact solution of x'' = -c x' + u with u held, from the recorded state and command
    k = 700
    e = math.exp(-C * DT)
    v_next = e * rx[k, 1] + (1 - e) / C * ru[k, 0]
    x_next = rx[k, 0] + (1 - e) / C * rx[k, 1] + (DT - (1 - e) / C) / C * ru[k, 0]
    assert rx[k + 1] == pytest.approx([x_next, v_next], rel=1e-12, abs=1e-15)
    np.testing.assert_array_equal(rx, ry)  # the exact sensor
    np.testing.assert_allclose(raux[1:, 0], np.arange(1, 2000) * DT)  # aux of tick k written by step k - 1
    assert rx[-1, 0] == pytest.approx(1.0, abs=1e-3)  # the PD loop settles on the reference


def test_runs_are_deterministic():
    a, b = _run(1500, 0.3)[1], _run(1500, 0.3)[1]
    for ra, rb in zip(a, b):
        np.testing.assert_array_equal(ra, rb)


def test_a_stop_ramps_the_command_down_and_ends_the_record():
    ramp = 50
    (count, reason, stop), (rx, _, ru, _, _), ctrl = _run(3000, 1.0, limit=0.5, ramp=ramp)
    assert reason == 1 and 0 < stop < 3000 and abs(rx[stop, 0]) > 0.5 >= abs(rx[stop - 1, 0])
    assert count == stop + ramp + 1
    np.testing.assert_allclose(ru[stop:count, 0], ru[stop, 0] * (1 - np.arange(ramp + 1) / ramp), atol=1e-15)
    assert ctrl[0] == stop + 1  # the controller is bypassed after the stop


def test_short_records_are_refused():
    n = 10
    with pytest.raises(ValueError, match="rec_u has 5 rows"):
        run_fixed_rate(n, DT, 1, mass_plant, zoh_coefficients(C, DT), (np.zeros(1),), np.zeros(2), np.zeros(1),
                       exact_sensor, (0.0,), np.zeros(2), pd, np.array([1.0, 1.0]), np.zeros(1), np.zeros(1),
                       limit_supervisor, np.array([1.0]), np.zeros(1), np.zeros((n, 1)), np.zeros((n, 2)),
                       np.zeros((n, 2)), np.zeros((5, 1)), np.zeros((n, 1)), np.zeros(n, dtype=np.int64))  # fmt: skip


def test_metrics_and_csv(tmp_path):
    s = np.array([[0.0, -3.0], [1.0, 2.0], [12.0, -12.0]])
    assert max_abs(s) == 12.0 and max_abs(np.zeros((0, 2))) == 0.0
    assert rms(np.array([3.0, 4.0])) == pytest.approx(math.sqrt(12.5))
    assert time_at_limit(s, 12.0, 0.5) == 0.5  # one sample at the limit
    path = write_csv(tmp_path / "x.csv", {"t_s": np.array([0.0, 0.5]), "u_V": np.array([1.25, -2.0])})
    assert path.read_text() == "t_s,u_V\n0,1.25\n0.5,-2\n"
