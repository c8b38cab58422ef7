"""Ankle robot kinematics throughput, against scipy's fsolve from multiple starts.

Forward kinematics, all roots: 10^5 actuator pairs (the inverse kinematics of
poses drawn uniformly over the prototype's range of motion, mode 1) solved by
the batched Sylvester-elimination solver, which returns all 8 complex
solutions and the real assembly modes. Baseline: what a user would otherwise
write, ``scipy.optimize.fsolve`` on the five closure equations from several
random starts, keeping the distinct real solutions it converges to. Inverse
kinematics: the vectorised closed form over the same poses.

Run: ``python benchmarks/bench_ankle_kinematics.py`` (one core; medians of
repeated runs). Not part of the test gate.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import fsolve  # noqa: E402

from rehabkit.mechanisms.ankle.fk_polynomial import (  # noqa: E402
    REAL_TOLERANCE,
    solve_forward_displacement_batch,
)
from rehabkit.mechanisms.ankle.geometry import load_ankle  # noqa: E402
from rehabkit.mechanisms.ankle.kinematics import (  # noqa: E402
    leg_radicands,
    platform_points,
    solve_inverse_kinematics,
)


def sample_poses(geometry, n, seed=0):
    rng = np.random.default_rng(seed)
    rom = geometry.range_of_motion
    out = np.empty((0, 3))
    while out.shape[0] < n:
        psi = np.zeros((2 * n, 3))
        psi[:, 0] = rng.uniform(rom.lower[0], rom.upper[0], 2 * n)
        psi[:, 1] = rng.uniform(rom.lower[1], rom.upper[1], 2 * n)
        ok = np.all(leg_radicands(geometry, platform_points(geometry, psi)) > 0, axis=1)
        out = np.vstack([out, psi[ok]])
    return out[:n]


def closure(u, g, q1, q2):
    """The five closure equations (4.4)-(4.8) of mode 1 in X1, X2, Y1, Z1, Z2."""
    x1, x2, y, z1, z2 = u
    return [
        (x1 + g.b) ** 2 + (y + g.c) ** 2 + (z1 - q1) ** 2 - g.d1**2,
        (x2 - g.b) ** 2 + (y + g.c) ** 2 + (z2 - q2) ** 2 - g.d2**2,
        (x1 - x2) ** 2 + (z1 - z2) ** 2 - g.e12**2,
        x1**2 + y**2 + z1**2 - g.e13**2,
        x2**2 + y**2 + z2**2 - g.e23**2,
    ]


def fsolve_multistart(g, q, starts, rng):
    """Distinct real solutions found by fsolve from ``starts`` random points in the reachable box."""
    found = []
    r = max(g.e13, g.e23)
    for _ in range(starts):
        x0 = rng.uniform(-r, r, 5)
        sol, info, ier, _ = fsolve(closure, x0, args=(g, q[0], q[1]), full_output=True, xtol=1e-12)
        if ier == 1 and np.max(np.abs(closure(sol, g, q[0], q[1]))) < 1e-12:
            if all(np.max(np.abs(sol - f)) > 1e-7 for f in found):
                found.append(sol)
    return found


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000, help="actuator pairs for the batched solver")
    parser.add_argument("--baseline-n", type=int, default=200, help="inputs for the fsolve baseline")
    parser.add_argument("--starts", type=int, default=20, help="fsolve starts per input")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    g = load_ankle("prototype")
    poses = sample_poses(g, args.n)
    q = solve_inverse_kinematics(g, 1, poses)
    ell = g.characteristic_length

    solve_forward_displacement_batch(g, 1, q[:100])  # compile / load the numba cache
    t_fk, _ = median_time(lambda: solve_forward_displacement_batch(g, 1, q), args.repeats)
    t_fk_cold, _ = median_time(lambda: solve_forward_displacement_batch(g, 1, q, continuation=False), args.repeats)
    sols, resid, counts = solve_forward_displacement_batch(g, 1, q)
    real = np.all(np.abs(sols.imag) <= REAL_TOLERANCE * ell, axis=-1)
    real_per_input = real.sum(axis=1)

    t_ik, _ = median_time(lambda: solve_inverse_kinematics(g, 1, poses), args.repeats)

    rng = np.random.default_rng(1)
    sub = q[: args.baseline_n]
    found = []
    t_base, _ = median_time(
        lambda: found.append([len(fsolve_multistart(g, qq, args.starts, rng)) for qq in sub]), max(1, args.repeats // 2)
    )
    base_modes = np.array(found[-1])
    ours_modes = real_per_input[: args.baseline_n]
    recall = float(np.sum(np.minimum(base_modes, ours_modes)) / np.sum(ours_modes))

    fk_rate = args.n / t_fk
    base_rate = args.baseline_n / t_base
    rows = [
        ("FK all roots, batched (continuation)", f"{fk_rate:,.0f}", f"{t_fk / args.n * 1e6:.2f}"),
        ("FK all roots, batched (cold start)", f"{args.n / t_fk_cold:,.0f}", f"{t_fk_cold / args.n * 1e6:.2f}"),
        (
            f"baseline: fsolve x{args.starts} starts, real modes",
            f"{base_rate:,.1f}",
            f"{t_base / args.baseline_n * 1e6:.0f}",
        ),
        ("IK closed form, vectorised", f"{args.n / t_ik:,.0f}", f"{t_ik / args.n * 1e6:.3f}"),
    ]
    print(f"# ankle kinematics throughput (prototype, mode 1, {args.n:,} pairs; medians of {args.repeats})")
    print()
    print("| task | poses/s | us/pose |")
    print("|---|---:|---:|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} |")
    print()
    print(
        f"FK speed-up over the baseline: {fk_rate / base_rate:,.0f}x "
        f"(cold start: {args.n / t_fk_cold / base_rate:,.0f}x)"
    )
    print(
        f"roots per input: {np.bincount(counts).tolist()} (index = count); max closure residual {resid.max():.2e} m^2"
    )
    print(f"real assembly modes per input: {np.bincount(real_per_input).tolist()} (index = count)")
    print(
        f"fsolve found {recall:.1%} of the real assembly modes that the polynomial solver found "
        f"on its {args.baseline_n} inputs"
    )


if __name__ == "__main__":
    main()
