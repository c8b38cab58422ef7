"""The mechanisms' loops can be stepped: N ticks in one call or N/k calls of k ticks give the same bits.

A real-time driver paces the compiled loop tick by tick and exchanges I/O between calls; for that the
loop must keep all its state between calls. Each run here is cut into chunks and compared, column by
column, with the same run in one call.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rehabkit.mechanisms.ankle import load_ankle
from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, build_closed_loop, result_from_record
from rehabkit.sim.safety import parse_fault
from rehabkit.trajectories.therapy import Movement, TherapyProgramme


def _reference(mode: int, seconds_per_rep: float = 6.0):
    movement = Movement("flexion-extension", math.radians(20), math.radians(10)) if mode == 1 else Movement(
        "inversion-eversion", math.radians(10), math.radians(10))  # fmt: skip
    return TherapyProgramme(mode=mode, movements=(movement,), repetitions=1, rate=60.0 / seconds_per_rep).reference()


def _plant(name):
    if name == "mujoco":
        from rehabkit.multibody.ankle import MujocoPlant

        return MujocoPlant()
    return None


def _same(a, b):
    for group in ("state", "measured", "command", "aux", "reference", "status", "time"):
        np.testing.assert_array_equal(getattr(a, group), getattr(b, group))
    assert (a.stop_reason, a.stop_tick) == (b.stop_reason, b.stop_tick)


@pytest.mark.parametrize(
    ("mode", "plant", "chunk", "faults"),
    [(1, "model", 1, ()), (1, "model", 997, ("actuator-stall@3",)), (2, "model", 250, ()),
     (1, "mujoco", 400, ()), (2, "mujoco", 1, ("encoder-dropout@2",))],
)  # fmt: skip
def test_ankle_loop_in_chunks_is_bit_identical(mode, plant, chunk, faults):
    ref = _reference(mode, 4.0 if plant == "mujoco" else 6.0)
    options = ClosedLoopOptions(faults=tuple(parse_fault(f) for f in faults))
    g = load_ankle("prototype")
    whole = build_closed_loop(g, mode, ref, options, _plant(plant))
    whole.run()
    stepped = build_closed_loop(g, mode, ref, options, _plant(plant))
    while not stepped.finished:
        assert stepped.advance(chunk) > 0
    _same(whole.record(), stepped.record())
    assert result_from_record(whole).metrics == result_from_record(stepped).metrics


def test_a_half_run_loop_reports_what_it_has_run():
    g = load_ankle("prototype")
    loop = build_closed_loop(g, 1, _reference(1))
    assert loop.advance(1234) == 1234 and loop.tick == 1234 and not loop.finished
    r = result_from_record(loop)
    assert len(r.record) == 1234 and r.metrics["duration_s"] == pytest.approx(1.234)
