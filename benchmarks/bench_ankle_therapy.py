"""A 60-s therapy session at 1 kHz: wall time and real-time factor, against python-control.

Ours: :func:`rehabkit.mechanisms.ankle.closed_loop.run_closed_loop`, the
compiled fixed-rate loop (plant with mechanism loads, encoders, backstepping +
ESO, supervisor), reference generation and metrics included.

The same loop with the MuJoCo multibody plant (:mod:`rehabkit.multibody.ankle`) is timed too
(issue target: at least 20x real time).

Baseline: the same closed loop as a user would write it with python-control:
one discrete-time ``control.nlsys`` (dt = 1 ms) whose update function calls
the very same compiled components (sensor, controller, supervisor, plant
step), simulated with ``control.input_output_response`` over the slider
references, by default over the same 60-s session (``--baseline-seconds``: a
shorter one has a larger share of fixed cost); both produce the same trajectory
(checked below).

Run: ``python benchmarks/bench_ankle_therapy.py`` (one core; medians).
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from rehabkit.mechanisms.ankle.closed_loop import build_closed_loop, run_closed_loop  # noqa: E402
from rehabkit.mechanisms.ankle.geometry import load_ankle  # noqa: E402
from rehabkit.multibody.plants import ankle_plant  # noqa: E402
from rehabkit.trajectories.therapy import Movement, TherapyProgramme  # noqa: E402


def programme(seconds: float) -> TherapyProgramme:
    """Flexion 30 deg / extension 20 deg at 5 rep/min: 12-s repetitions filling ``seconds``."""
    reps = max(1, int((seconds - 1.0) // 12.0))
    return TherapyProgramme(
        mode=1,
        movements=(Movement("flexion-extension", math.radians(30), math.radians(20)),),
        repetitions=reps,
        rate=5.0,
        duration=max(seconds, 1.0 + 12.0 * reps),
    )


def run_ours(g, ref, mode=1, plant="model", patient=None, therapy=None, repetition=None):
    from rehabkit.control.admittance import InteractionSettings
    from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions

    interaction = None if therapy is None else InteractionSettings(therapy)
    options = ClosedLoopOptions(patient=patient, interaction=interaction, repetition=repetition)
    return run_closed_loop(g, mode, ref, options, plant=ankle_plant(plant))


def loop_alone(g, ref, options):
    """Build the loop (untimed), then time its run alone; returns the seconds the run took."""
    from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions

    loop = build_closed_loop(g, 1, ref, ClosedLoopOptions(**options))
    t0 = time.perf_counter()
    loop.run()
    return time.perf_counter() - t0


def spastic_patient():
    """The spastic patient pushing along with the programme (4 N m): passive moment, effort and reflex in the loop,
    and the supervisor estimating the patient's torque every tick."""
    import dataclasses

    from rehabkit.patient import Effort, load_patient

    p = load_patient("spastic").with_effort(Effort("flexion-extension", "follow", 4.0))
    return dataclasses.replace(p, interaction_torque=None, soft_interaction_torque=None)


def programme_mode_2(seconds: float) -> TherapyProgramme:
    """Mode 2 as built (psi_y locked): inversion/eversion 15 deg each way at 5 rep/min."""
    reps = max(1, int((seconds - 1.0) // 12.0))
    return TherapyProgramme(
        mode=2,
        movements=(Movement("inversion-eversion", math.radians(15), math.radians(15)),),
        repetitions=reps,
        rate=5.0,
        duration=max(seconds, 1.0 + 12.0 * reps),
    )


def run_python_control(g, ref):
    import control as ct
    from rehabkit.mechanisms.ankle import _loop_kernels as k

    loop = build_closed_loop(g, 1, ref)
    model, data = loop.model, loop.data
    dt, y, u, aux = model.dt, data.y, data.u, data.aux
    z, started = data.controller.z, data.controller.started

    def update(t, state, r, params):
        x = state[:6].copy()
        z[:] = state[6:14].reshape(2, 4)
        started[0] = state[14]
        status = k.encoder_sensor(t, x, model.sensor, data.sensor, y)
        k.backstepping_eso_controller(t, y, r, model.controller, data.controller, u)
        k.ankle_supervisor(t, y, status, u, r, aux, model.supervisor, data.supervisor)
        k.plant_step(t, dt, x, u, model.plant, data.plant, aux)
        return np.concatenate([x, z.ravel(), started, u])

    def output(t, state, r, params):
        return state[:6]

    system = ct.nlsys(update, output, states=19, inputs=9, outputs=6, dt=dt, name="ankle-closed-loop")
    x_init = np.concatenate([data.x, np.zeros(8), [0.0], np.zeros(4)])
    n = ref.time.size  # the programme (our loop's record goes on with its tail, the drive coming to rest)
    resp = ct.input_output_response(system, ref.time, model.references[:n].T, X0=x_init)
    return resp.outputs.T


def median_time(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--baseline-seconds", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    g = load_ankle("prototype")
    ref = programme(args.seconds).reference()
    run_ours(g, programme(13.0).reference())  # compile / load the numba cache
    t_ours, result = median_time(lambda: run_ours(g, ref), args.repeats)
    ref2 = programme_mode_2(args.seconds).reference()
    run_ours(g, programme_mode_2(13.0).reference(), 2)
    t_ours2, result2 = median_time(lambda: run_ours(g, ref2, 2), args.repeats)
    run_ours(g, programme(13.0).reference(), 1, "mujoco")  # compile the MuJoCo adapter
    t_mj, result_mj = median_time(lambda: run_ours(g, ref, 1, "mujoco"), args.repeats)
    patient = spastic_patient()
    t_pat, result_pat = median_time(lambda: run_ours(g, ref, 1, "model", patient), args.repeats)
    t_pat_mj, _ = median_time(lambda: run_ours(g, ref, 1, "mujoco", patient), args.repeats)
    loop_only = {}  # the compiled loop alone: built beforehand, no metrics after
    for label, opts in (("no patient", {}), ("the spastic patient", {"patient": patient})):
        loop_only[label] = statistics.median(loop_alone(g, ref, opts) for _ in range(args.repeats))
    cycle = programme(args.seconds).cycle()
    active = {}
    for therapy in ("assistive", "resistive", "active"):
        run_ours(g, programme(13.0).reference(), 1, "model", patient, therapy, programme(13.0).cycle())
        active[therapy], _ = median_time(lambda t=therapy: run_ours(g, ref, 1, "model", patient, t, cycle),
                                         args.repeats)  # fmt: skip

    short = programme(args.baseline_seconds).reference()
    t_base, states = median_time(lambda: run_python_control(g, short), max(1, args.repeats // 2))
    ours_short = run_ours(g, short)
    # python-control records the state after each update: compare with our record one tick later
    n = states.shape[0]
    gap = float(np.max(np.abs(states[1:, :2] - ours_short.state[1:n, :2]))) if n > 1 else math.nan

    sim = ref.time.size * 1e-3
    base_rate = args.baseline_seconds / t_base  # simulated seconds per wall second
    print(f"# ankle therapy session at 1 kHz (prototype, mode 1; medians of {args.repeats})")
    print()
    print("| loop | simulated | wall time | real-time factor |")
    print("|---|---:|---:|---:|")
    print(f"| rehabkit compiled loop | {sim:.0f} s | {t_ours * 1e3:.1f} ms | {sim / t_ours:,.0f}x |")
    print(f"| rehabkit compiled loop, MuJoCo multibody plant (4 MuJoCo steps per tick) | {sim:.0f} s | "
          f"{t_mj * 1e3:.1f} ms | {sim / t_mj:,.0f}x |")  # fmt: skip
    print(f"| rehabkit compiled loop, a simulated spastic patient in the model plant | {sim:.0f} s | "
          f"{t_pat * 1e3:.1f} ms | {sim / t_pat:,.0f}x |")  # fmt: skip
    print(f"| rehabkit compiled loop, the same patient on the MuJoCo plant | {sim:.0f} s | "
          f"{t_pat_mj * 1e3:.1f} ms | {sim / t_pat_mj:,.0f}x |")  # fmt: skip
    for label, t in loop_only.items():
        print(f"| the compiled loop alone (built before, no metrics), {label} | {sim:.0f} s | {t * 1e3:.1f} ms | "
              f"{sim / t:,.0f}x |")  # fmt: skip
    for therapy, t in active.items():
        print(f"| rehabkit compiled loop, the same patient in the {therapy} mode (admittance) | {sim:.0f} s | "
              f"{t * 1e3:.1f} ms | {sim / t:,.0f}x |")  # fmt: skip
    sim2 = ref2.time.size * 1e-3
    print(f"| rehabkit compiled loop, mode 2 as built (psi_y locked) | {sim2:.0f} s | {t_ours2 * 1e3:.1f} ms | "
          f"{sim2 / t_ours2:,.0f}x |")  # fmt: skip
    print(f"| python-control input_output_response | {args.baseline_seconds:.0f} s | {t_base:.2f} s | "
          f"{base_rate:,.1f}x |")  # fmt: skip
    print()
    print(f"speed-up over the baseline: {(sim / t_ours) / base_rate:,.0f}x")
    print(f"same trajectory: max |q difference| {gap:.2e} m over the {args.baseline_seconds:.0f}-s session")
    m = result.metrics
    print(f"60-s session: max actuator error {m['max_actuator_error_mm']:.4f} mm, max platform error "
          f"{m['max_platform_error_deg']:.4f} deg, stopped: {m['stopped']}")  # fmt: skip
    m = result_mj.metrics
    print(
        f"60-s session on MuJoCo: max actuator error {m['max_actuator_error_mm']:.4f} mm, max platform error "
        f"{m['max_platform_error_deg']:.4f} deg, worst loop-closure error {m['max_constraint_violation_m']:.2e} m"
    )
    m = result2.metrics
    print(f"60-s session, mode 2: max actuator error {m['max_actuator_error_mm']:.4f} mm, max platform error "
          f"{m['max_platform_error_deg']:.4f} deg, stopped: {m['stopped']}")  # fmt: skip


if __name__ == "__main__":
    main()
