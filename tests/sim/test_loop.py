"""The reusable fixed-rate loop, metrics and records, on a plant simple enough to solve by hand.

Plant: a unit mass with viscous damping c, x'' = -c x' + u, integrated exactly over each period with u held
(zero-order hold). Controller: PD towards a reference. Supervisor: stops when |x| passes a limit.
"""

import math
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit

from rehabkit.errors import InvalidParameterError
from rehabkit.io import write_csv
from rehabkit.mechanisms.ankle.plant import zoh_coefficients
from rehabkit.sim.loop import Component, NoWork, loop_kernel, make_loop, ramp_stopper
from rehabkit.sim.metrics import max_abs, rms, time_at_limit
from rehabkit.sim.record import SignalNames
from rehabkit.sim.safety import StopReason

DT = 1e-3
C = 2.0


class Zoh(NamedTuple):
    coeffs: np.ndarray


class Gains(NamedTuple):
    kp: float
    kv: float


class Limit(NamedTuple):
    limit: float


class Count(NamedTuple):
    ticks: np.ndarray


@njit(cache=False, _nrt=False)
def mass_plant(t, dt, x, u, params, work, aux):
    e, f, g = params.coeffs[0], params.coeffs[1], params.coeffs[2]
    x0, v0 = x[0], x[1]
    x[0] = x0 + f * v0 + g * u[0]
    x[1] = e * v0 + f * u[0]
    aux[0] = t + dt  # the time the state now belongs to


@njit(cache=False, _nrt=False)
def exact_sensor(t, x, params, work, y):
    y[0] = x[0]
    y[1] = x[1]
    return 0


@njit(cache=False, _nrt=False)
def pd(t, y, ref, params, work, u):
    u[0] = params.kp * (ref[0] - y[0]) - params.kv * y[1]
    work.ticks[0] += 1.0  # ticks the controller ran


@njit(cache=False, _nrt=False)
def limit_supervisor(t, y, status, u, ref, aux, params, work):
    if abs(y[0]) > params.limit:
        return StopReason.JOINT_LIMIT
    return StopReason.NONE


KERNEL = loop_kernel(mass_plant, exact_sensor, pd, limit_supervisor)
NAMES = SignalNames(state=("x", "v"), measured=("x_read", "v_read"), command=("u",), aux=("t_next",),
                    reference=("x_ref",))  # fmt: skip


def _loop(n, target, limit=np.inf, ramp=50):
    ref = np.full((n, 1), target)
    ctrl_work = Count(np.zeros(1))
    loop = make_loop(KERNEL, ref, DT, plant=Component(Zoh(zoh_coefficients(C, DT)), NoWork()),
                     sensor=Component(NoWork(), NoWork()), controller=Component(Gains(400.0, 40.0), ctrl_work),
                     supervisor=Component(Limit(limit), NoWork()), x0=np.zeros(2), aux0=np.zeros(1), names=NAMES,
                     stopper=ramp_stopper(ramp, 1))  # fmt: skip
    return loop, ctrl_work


def test_zero_order_hold_is_exact_and_every_signal_is_recorded():
    loop, ctrl = _loop(2000, 1.0)
    rec = loop.run()
    assert (len(rec), rec.stop_reason, rec.stop_tick) == (2000, StopReason.NONE, None) and ctrl.ticks[0] == 2000
    assert loop.finished and loop.tick == 2000
    # each period: the exact solution of x'' = -c x' + u with u held, from the recorded state and command
    k = 700
    e = math.exp(-C * DT)
    v_next = e * rec["v"][k] + (1 - e) / C * rec["u"][k]
    x_next = rec["x"][k] + (1 - e) / C * rec["v"][k] + (DT - (1 - e) / C) / C * rec["u"][k]
    assert rec.state[k + 1] == pytest.approx([x_next, v_next], rel=1e-12, abs=1e-15)
    np.testing.assert_array_equal(rec.state, rec.measured)  # the exact sensor
    np.testing.assert_allclose(rec["t_next"][1:], np.arange(1, 2000) * DT)  # aux of tick k written by step k - 1
    assert rec["x"][-1] == pytest.approx(1.0, abs=1e-3)  # the PD loop settles on the reference
    assert rec.columns("x", "u").shape == (2000, 2)
    with pytest.raises(KeyError, match="no signal named 'y'"):
        rec["y"]


def test_runs_are_deterministic():
    a, b = _loop(1500, 0.3)[0].run(), _loop(1500, 0.3)[0].run()
    for name in NAMES.all():
        np.testing.assert_array_equal(a[name], b[name])


@pytest.mark.parametrize("chunk", [1, 7, 333])
def test_stepping_in_chunks_gives_the_same_bits_as_one_call(chunk):
    whole = _loop(3000, 1.0, limit=0.5)[0].run()
    loop = _loop(3000, 1.0, limit=0.5)[0]
    calls = 0
    while not loop.finished:
        ran = loop.advance(chunk)
        assert 0 < ran <= chunk
        calls += 1
    assert loop.advance(5) == 0  # a finished loop runs nothing
    part = loop.record()
    assert calls == math.ceil(len(whole) / chunk)
    for group in ("state", "measured", "command", "aux", "status"):
        np.testing.assert_array_equal(getattr(whole, group), getattr(part, group))
    assert (part.stop_reason, part.stop_tick) == (whole.stop_reason, whole.stop_tick)


def test_a_stop_ramps_the_command_down_and_ends_the_record():
    ramp = 50
    loop, ctrl = _loop(3000, 1.0, limit=0.5, ramp=ramp)
    rec = loop.run()
    stop = rec.stop_tick
    assert rec.stop_reason is StopReason.JOINT_LIMIT and 0 < stop < 3000
    assert abs(rec["x"][stop]) > 0.5 >= abs(rec["x"][stop - 1])
    assert len(rec) == stop + ramp + 1
    np.testing.assert_allclose(rec["u"][stop:], rec["u"][stop] * (1 - np.arange(ramp + 1) / ramp), atol=1e-15)
    assert ctrl.ticks[0] == stop + 1  # the controller is bypassed after the stop
    assert rec.stop_time == pytest.approx(stop * DT)


def test_bad_sizes_and_tick_counts_are_refused():
    with pytest.raises(InvalidParameterError, match="state has shape"):
        make_loop(KERNEL, np.zeros((10, 1)), DT, plant=Component(NoWork(), NoWork()),
                  sensor=Component(NoWork(), NoWork()), controller=Component(NoWork(), NoWork()),
                  supervisor=Component(NoWork(), NoWork()), x0=np.zeros(3), aux0=np.zeros(1), names=NAMES)  # fmt: skip
    with pytest.raises(InvalidParameterError, match="references have 2 columns"):
        make_loop(KERNEL, np.zeros((10, 2)), DT, plant=Component(NoWork(), NoWork()),
                  sensor=Component(NoWork(), NoWork()), controller=Component(NoWork(), NoWork()),
                  supervisor=Component(NoWork(), NoWork()), x0=np.zeros(2), aux0=np.zeros(1), names=NAMES)  # fmt: skip
    loop = _loop(10, 0.0)[0]
    for bad in (-1, 1.5, True):
        with pytest.raises(InvalidParameterError, match="ticks to advance"):
            loop.advance(bad)


def test_signal_names_are_unique():
    with pytest.raises(InvalidParameterError, match="'x' appears twice"):
        SignalNames(state=("x",), measured=("x",), command=(), aux=(), reference=())


def test_metrics_and_csv(tmp_path):
    s = np.array([[0.0, -3.0], [1.0, 2.0], [12.0, -12.0]])
    assert max_abs(s) == 12.0 and max_abs(np.zeros((0, 2))) == 0.0
    assert rms(np.array([3.0, 4.0])) == pytest.approx(math.sqrt(12.5))
    assert time_at_limit(s, 12.0, 0.5) == 0.5  # one sample at the limit
    path = write_csv(tmp_path / "x.csv", {"t_s": np.array([0.0, 0.5]), "u_V": np.array([1.25, -2.0])})
    assert path.read_text() == "t_s,u_V\n0,1.25\n0.5,-2\n"
