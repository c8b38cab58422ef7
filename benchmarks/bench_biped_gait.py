"""Real-time factor of a 12-s gait simulation of the biped at 1 kHz (thesis Experiment 2).

The closed loop of :func:`rehabkit.mechanisms.biped.simulation.gait_experiment`:
PD + gravity compensation (law 4.3, Table 4.4) at 1 kHz, the equations model
integrated by RK4 (2 substeps per period), every signal recorded. "loop" times
the compiled loop alone; "whole run" adds the references (quintic gait
generator), the setup and the metrics with the motor signals (option M1).

Run: ``python benchmarks/bench_biped_gait.py`` (one core; medians).
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from rehabkit.mechanisms.biped import simulation  # noqa: E402
from rehabkit.sim.loop import Loop  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    simulation.gait_experiment(cycles=0.2)  # compile / load the numba cache

    loop_times = []
    original = Loop.run

    def timed(self):
        t0 = time.perf_counter()
        out = original(self)
        loop_times.append(time.perf_counter() - t0)
        return out

    Loop.run = timed
    whole = []
    try:
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            run = simulation.gait_experiment(cycles=1.0)
            whole.append(time.perf_counter() - t0)
    finally:
        Loop.run = original
    t_loop, t_whole = statistics.median(loop_times), statistics.median(whole)
    sim = run.time.size * 1e-3
    print(f"# biped gait, 12 s at 1 kHz (P-A, law 4.3, RK4 x2; medians of {args.repeats})")
    print()
    print("| part | wall time | real-time factor |")
    print("|---|---:|---:|")
    print(f"| compiled loop | {t_loop * 1e3:.1f} ms | {sim / t_loop:,.0f}x |")
    print(f"| whole run (references, loop, metrics, motor signals) | {t_whole * 1e3:.1f} ms | {sim / t_whole:,.0f}x |")
    print()
    print(f"max |error| right leg: {run.metrics['max_abs_error_deg']}")


if __name__ == "__main__":
    main()
