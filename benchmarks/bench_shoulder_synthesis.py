"""Shoulder kinematic synthesis: time to the first solution and distinct solutions per minute, against scipy.

Task: the displacement-matrix synthesis of the shoulder thesis (§3.3; ``docs/shoulder.md``): seven precision
points, a0 fixed, 18 unknowns, the objective FO (3.3.18) below 1e-10. rehabkit runs its compiled
Levenberg-Marquardt solver (analytic Jacobian) from seeded random starts. Baseline: what a user would first
write, ``scipy.optimize.minimize`` (BFGS, numerical gradients) on the same FO written in numpy, from the same
kind of random starts. Both count a solution only if FO < 1e-10 at its normalised values, and only once per
mechanism (the distinctness rule of :mod:`rehabkit.mechanisms.shoulder.synthesis`).

* *time to first solution*: median over fresh processes (cold starts) of the time to the first solution, after
  the imports and, for rehabkit, after loading its compiled kernel from numba's cache (``warm_up``: numba's
  runtime, once per process; it is part of a process's first synthesis). The import and load times are printed
  too.
* *distinct solutions per minute*: one core, measured over a fixed wall-clock budget.

Run: ``python benchmarks/bench_shoulder_synthesis.py`` (threads limited to 1; medians). Not part of the test gate.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import textwrap  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

# The baseline's objective, as a user would write it from eqs. (3.3.10)-(3.3.18) (model B, Rodrigues rotations).
BASELINE_SOURCE = textwrap.dedent(
    """
    import numpy as np
    from scipy.optimize import minimize

    A0 = np.array([0.965926, 0.0, 0.258819])
    E = np.array([[-0.034899, 0, -0.999391], [0.034899, -0.999391, 0], [0, 0.866025, -0.5],
                  [-0.999391, 0.034899, 0], [0.766044, 0, -0.642788], [-0.642788, 0, -0.766044],
                  [-0.766044, -0.642788, 0]])

    def rot(t, u):
        u = u / np.linalg.norm(u)
        k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * k @ k

    def fo(x):
        b1, d1, phi, eta = x[0:3], x[3:6], x[6:12], x[12:18]
        f = (b1 @ b1 - 1) ** 2 + (d1 @ d1 - 1) ** 2
        ref = (E[0] - d1) @ (E[0] - d1)
        for j in range(6):
            rp = rot(phi[j], A0)
            bj = rp @ b1
            dj = rp @ rot(eta[j], b1) @ d1
            f += ((E[j + 1] - dj) @ (E[j + 1] - dj) - ref) ** 2 + (bj @ bj - 1) ** 2 + (dj @ dj - 1) ** 2
        return f

    def start(rng):
        axes = rng.standard_normal((2, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        return np.concatenate([axes.ravel(), rng.uniform(-np.pi, np.pi, 12)])

    def solve(rng):
        res = minimize(fo, start(rng))  # BFGS, finite-difference gradient
        return res.x, float(res.fun)
    """
)


def _cold(code: str, repeats: int) -> list[dict]:
    out = []
    for seed in range(repeats):
        proc = subprocess.run(
            [sys.executable, "-c", code.replace("SEED", str(seed))],
            capture_output=True,
            text=True,
            check=True,
            env=dict(os.environ),
        )
        out.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return out


OURS_COLD = """
import time, json
t0 = time.perf_counter()
from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic, warm_up
t1 = time.perf_counter()
warm_up()
t2 = time.perf_counter()
res = synthesize_kinematic(seed=SEED, n_solutions=1)
t3 = time.perf_counter()
assert res[0].objective < 1e-10
print(json.dumps({"import": t1 - t0, "load": t2 - t1, "solve": t3 - t2, "fo": res[0].objective}))
"""

BASELINE_COLD = (
    """
import time, json
t0 = time.perf_counter()
"""
    + BASELINE_SOURCE
    + """
t1 = time.perf_counter()
rng = np.random.default_rng(SEED)
tries = 0
while True:
    tries += 1
    x, f = solve(rng)
    if f < 1e-10:
        break
t2 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "solve": t2 - t1, "fo": f, "tries": tries}))
"""
)


def _distinct_keys(xs: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """Normalised (b1, d1) as rehabkit compares them: unit, b1 on a0's side, d1 on b1's side."""
    b1 = xs[:, 0:3] / np.linalg.norm(xs[:, 0:3], axis=1, keepdims=True)
    d1 = xs[:, 3:6] / np.linalg.norm(xs[:, 3:6], axis=1, keepdims=True)
    b1 *= np.where(b1 @ a0 < 0, -1.0, 1.0)[:, None]
    d1 *= np.where(np.sum(b1 * d1, axis=1) < 0, -1.0, 1.0)[:, None]
    return np.hstack([b1, d1])


def _count_distinct(keys: np.ndarray, tol: float) -> int:
    from scipy.spatial import cKDTree

    if keys.shape[0] == 0:
        return 0
    pairs = cKDTree(keys).query_pairs(tol, p=np.inf)
    dup = {max(i, j) for i, j in pairs}
    return keys.shape[0] - len(dup)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cold-repeats", type=int, default=9, help="fresh processes for the first-solution time")
    parser.add_argument("--budget", type=float, default=10.0, help="seconds of solving for rehabkit's rate")
    parser.add_argument("--baseline-budget", type=float, default=30.0, help="seconds of solving for the baseline")
    args = parser.parse_args()

    from rehabkit.mechanisms.shoulder.geometry import A0
    from rehabkit.mechanisms.shoulder.synthesis import DISTINCT_TOLERANCE, synthesize_kinematic

    # time to the first solution, cold (fresh processes) and warm (this process)
    ours_cold = _cold(OURS_COLD, args.cold_repeats)
    base_cold = _cold(BASELINE_COLD, max(3, args.cold_repeats // 3))
    warm = []
    for seed in range(args.cold_repeats):
        t0 = time.perf_counter()
        synthesize_kinematic(seed=100 + seed, n_solutions=1)
        warm.append(time.perf_counter() - t0)

    # distinct solutions per minute: rehabkit in rounds of 20,000 starts until the budget is spent
    starts = 0
    ours_keys = []
    t0 = time.perf_counter()
    seed = 0
    while time.perf_counter() - t0 < args.budget:
        res = synthesize_kinematic(seed=seed, n_starts=20_000)  # distinct within the round
        ours_keys.append(np.array([np.concatenate([s.b1, s.d1]) for s in res]))
        starts += res.n_starts
        seed += 1
    t_ours = time.perf_counter() - t0
    a0 = A0 / np.linalg.norm(A0)
    found = _count_distinct(_distinct_keys(np.vstack(ours_keys), a0), DISTINCT_TOLERANCE)  # across rounds too
    ours_rate = found / t_ours * 60.0

    namespace: dict = {}
    exec(BASELINE_SOURCE, namespace)  # the baseline's own code, shared with its cold-start runs
    rng = np.random.default_rng(12345)
    xs, tries = [], 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < args.baseline_budget:
        x, f = namespace["solve"](rng)
        tries += 1
        if f < 1e-10:
            xs.append(x)
    t_base = time.perf_counter() - t0
    keys = _distinct_keys(np.array(xs).reshape(-1, 18), a0)
    base_found = _count_distinct(keys, DISTINCT_TOLERANCE)
    base_rate = base_found / t_base * 60.0

    def med(rows, key):
        return statistics.median(r[key] for r in rows)

    print("# shoulder kinematic synthesis (7 precision points, FO < 1e-10; one core; medians)")
    print()
    print(
        "| | rehabkit (compiled LM, analytic Jacobian) | baseline (scipy minimize, BFGS, numerical gradient) | target |"
    )
    print("|---|---:|---:|---:|")
    print(
        f"| first solution, cold process, solver time after import and kernel load (s) | {med(ours_cold, 'solve'):.4f} "
        f"| {med(base_cold, 'solve'):.3f} | < 0.1 |"
    )
    print(f"| first solution, warm process (s) | {statistics.median(warm):.4f} | | |")
    print(f"| loading the compiled kernel from numba's cache, cold process (s) | {med(ours_cold, 'load'):.3f} | | |")
    tot_ours = statistics.median(r["import"] + r["load"] + r["solve"] for r in ours_cold)
    tot_base = statistics.median(r["import"] + r["solve"] for r in base_cold)
    print(f"| cold process, import + load + first solution (s) | {tot_ours:.3f} | {tot_base:.3f} | |")
    print(f"| import time of a cold process (s) | {med(ours_cold, 'import'):.3f} | {med(base_cold, 'import'):.3f} | |")
    print(f"| distinct solutions per minute | {ours_rate:,.0f} | {base_rate:,.1f} | >= 1,000 and >= 20x baseline |")
    print(f"| starts run / solutions (budget) | {starts:,} / {found:,} ({t_ours:.1f} s) "
          f"| {tries:,} / {len(xs):,} FO < 1e-10, {base_found:,} distinct ({t_base:.1f} s) | |")  # fmt: skip
    print()
    speedup = ours_rate / base_rate if base_rate > 0 else float("inf")
    print(f"speed-up in distinct solutions per minute: {speedup:,.0f}x")
    print(
        f"baseline starts needed for its first FO < 1e-10 solution (median): {med(base_cold, 'tries'):.0f}; "
        f"share of baseline starts reaching FO < 1e-10: {len(xs) / max(tries, 1):.0%}"
    )


if __name__ == "__main__":
    main()
