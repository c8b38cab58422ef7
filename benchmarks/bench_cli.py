"""Wall time of whole ``rehabkit`` commands, as a user runs them: medians of repeated warm runs, and the first run.

Each command runs as a fresh process (``rehabkit ...`` of the chosen installation), after one untimed
run that fills numba's cache. ``--baseline`` names a second installation (another virtual
environment's ``bin/rehabkit``, e.g. the release before) timed in the same run, side by side.
``--cold`` also times the first-ever run after install: the installation's numba cache files
(``*.nbi``, ``*.nbc`` beside its modules) are deleted first.

Run: ``python benchmarks/bench_cli.py [--rehabkit PATH] [--baseline PATH] [--repeat 5] [--cold]``.

Targets (issue 11, warm cache): ``--help`` <= 0.4 s; ``ankle ik`` <= 0.8 s; ``ankle therapy --json``
<= 1.5 s; ``shoulder synthesize`` <= 1.5 s; ``demo`` <= 20 s.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = {
    "rehabkit --help": (["--help"], 0.4),
    "rehabkit ankle ik --psi-x 10 --json": (["ankle", "ik", "--psi-x", "10", "--json"], 0.8),
    "rehabkit ankle therapy --json": (["ankle", "therapy", "--json"], 1.5),
    "rehabkit shoulder synthesize --kind kinematic --json": (
        ["shoulder", "synthesize", "--kind", "kinematic", "--json"],
        1.5,
    ),
    "rehabkit demo": (["demo", "--out", "{tmp}/demo"], 20.0),
}


def _run(exe: str, args: list[str], tmp: str) -> float:
    argv = [exe] + [a.replace("{tmp}", tmp) for a in args]
    start = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return elapsed


def package_folder(exe: str) -> Path:
    """The folder of the ``rehabkit`` package that the installation of ``exe`` imports."""
    python = Path(exe).with_name("python")
    out = subprocess.run([str(python), "-c", "import rehabkit, os; print(os.path.dirname(rehabkit.__file__))"],
                         capture_output=True, text=True, check=True)  # fmt: skip
    return Path(out.stdout.strip())


def clear_numba_cache(exe: str) -> int:
    """Delete the numba cache files of ``exe``'s installation; returns how many were deleted."""
    count = 0
    for pattern in ("*.nbi", "*.nbc"):
        for f in package_folder(exe).rglob(pattern):
            f.unlink()
            count += 1
    return count


def measure(exe: str, names: list[str], repeat: int, cold: bool) -> dict[str, dict]:
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        if cold:
            clear_numba_cache(exe)
            results["first run after install: rehabkit ankle therapy --json"] = {
                "median": _run(exe, COMMANDS["rehabkit ankle therapy --json"][0], tmp), "runs": 1}
            clear_numba_cache(exe)
            results["first run after install: rehabkit demo"] = {
                "median": _run(exe, COMMANDS["rehabkit demo"][0], tmp), "runs": 1}
        for name in names:
            args, _ = COMMANDS[name]
            _run(exe, args, tmp)  # warm the cache
            times = [_run(exe, args, tmp) for _ in range(repeat)]
            results[name] = {"median": statistics.median(times), "runs": repeat, "min": min(times)}
            print(f"  {name}: median {results[name]['median']:.2f} s over {repeat}", file=sys.stderr)
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rehabkit", default=shutil.which("rehabkit") or "rehabkit", help="the installation timed")
    parser.add_argument("--baseline", default=None, help="a second installation, timed side by side")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--cold", action="store_true", help="also time the first run after install")
    parser.add_argument("--only", nargs="*", default=None, help="substrings of the commands to time")
    opts = parser.parse_args()
    names = [n for n in COMMANDS if opts.only is None or any(s in n for s in opts.only)]
    runs = {}
    for label, exe in (("baseline", opts.baseline), ("rehabkit", opts.rehabkit)):
        if exe is None:
            continue
        print(f"timing {label}: {exe}", file=sys.stderr)
        runs[label] = measure(exe, names, opts.repeat, opts.cold)
    labels = list(runs)
    keys = list(dict.fromkeys(k for r in runs.values() for k in r))
    header = "| command | target | " + " | ".join(f"{lab} (median)" for lab in labels) + " |"
    print(header)
    print("|---|---:|" + "---:|" * len(labels))
    for k in keys:
        target = COMMANDS.get(k, (None, None))[1]
        cells = [f"{runs[lab][k]['median']:.2f} s" if k in runs[lab] else "" for lab in labels]
        print(f"| `{k}` | {'' if target is None else f'<= {target:g} s'} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
