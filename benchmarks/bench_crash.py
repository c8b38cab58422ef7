"""Crash and concurrency trials of ``--out`` folders: ``kill -9`` during writing, and two runs into one folder.

Usage::

    python benchmarks/bench_crash.py [--trials 22] [--pairs 9] [--seed 0]

Each kill trial starts a real ``rehabkit ankle therapy`` or ``rehabkit biped simulate`` run into a folder
(absent, or holding an earlier run), waits for its staging folder, kills it with SIGKILL after a random delay
(seeded), then checks the folder: absent, or a complete run (its marker lists exactly its files, each with
its size and SHA-256). The same command is then run again into the same folder, and the parent is searched for
leftovers (staging, set-aside, lock and temporary files). Each concurrent pair starts two runs into one folder
at the same moment (therapy + therapy, therapy + biped). The baseline column is the issue 12 measurement,
before the output folders were staged (writes straight into ``--out``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
MARKER = ".rehabkit-run.json"
CLI = (sys.executable, "-m", "rehabkit.cli.main")
THERAPY = ("ankle", "therapy", "--repetitions", "1", "--json")
BIPED = ("biped", "simulate", "--experiment", "position", "--duration", "0.5", "--json")


def start(args, out) -> subprocess.Popen:
    return subprocess.Popen([*CLI, *args, "--out", str(out)], env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip


def leftovers(parent: Path) -> list[str]:
    return sorted(p.relative_to(parent).as_posix() for p in parent.rglob("*")
                  if (p.name.startswith(".rehabkit-") and p.name != MARKER) or ".tmp" in p.name)  # fmt: skip


def check(folder: Path) -> str:
    """'absent', 'complete', 'mixed' (files and marker disagree, or no marker) or 'corrupt' (a file is not whole)."""
    if not folder.exists():
        return "absent"
    try:
        marker = json.loads((folder / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "mixed"
    present = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()} - {MARKER}
    if present != set(marker["files"]):
        return "mixed"
    for name, info in marker["files"].items():
        data = (folder / name).read_bytes()
        if len(data) != info["bytes"] or hashlib.sha256(data).hexdigest() != info["sha256"]:
            return "corrupt"
    return "complete"


def wait_for_staging(parent: Path, proc: subprocess.Popen) -> None:
    while proc.poll() is None and not any(e.startswith(".rehabkit-staging-") for e in os.listdir(parent)):
        time.sleep(0.005)


def kill_trials(n: int, rng: random.Random, root: Path) -> dict:
    res = {"trials": n, "leftovers after the crash": 0, "leftovers after the next run": 0, "reported": 0,
           "mixed folders": 0, "corrupt files": 0}  # fmt: skip
    for i in range(n):
        parent = root / f"kill-{i}"
        parent.mkdir()
        out = parent / "out"
        args = THERAPY if i % 2 == 0 else BIPED
        if i % 3 != 2:  # two trials in three overwrite an earlier run, the third writes a new folder
            subprocess.run([*CLI, *args, "--out", str(out)], env=ENV, capture_output=True)
        proc = start(args, out)
        wait_for_staging(parent, proc)
        time.sleep(rng.uniform(0.0, 3.0))
        proc.send_signal(signal.SIGKILL)
        proc.communicate()
        state = check(out)
        res["mixed folders"] += state == "mixed"
        res["corrupt files"] += state == "corrupt"
        found = leftovers(parent)
        res["leftovers after the crash"] += bool(found)
        nxt = subprocess.run([*CLI, *args, "--out", str(out)], env=ENV,
                             capture_output=True, text=True)  # fmt: skip
        res["reported"] += bool(found) and "removed leftovers" in nxt.stderr
        unclean = bool(leftovers(parent)) or nxt.returncode != 0 or check(out) != "complete"
        res["leftovers after the next run"] += unclean
        shutil.rmtree(parent)
    return res


def concurrent_pairs(m: int, root: Path) -> dict:
    res = {"pairs": m, "mixes": 0, "clear refusals": 0, "one after the other": 0, "other failures": 0}
    for i in range(m):
        parent = root / f"pair-{i}"
        parent.mkdir()
        out = parent / "out"
        second = THERAPY if i % 2 == 0 else BIPED
        procs = [start(THERAPY, out), start(second, out)]
        outputs = [p.communicate() for p in procs]
        done = [(p.returncode, o, e) for p, (o, e) in zip(procs, outputs, strict=True)]
        codes = sorted(c for c, _, _ in done)
        if check(out) != "complete" or leftovers(parent):
            res["mixes"] += 1
        elif codes == [0, 2] and any(c == 2 and "another rehabkit run (pid" in e and e.count("\n") == 1
                                     for c, _, e in done):  # fmt: skip
            res["clear refusals"] += 1
        elif codes == [0, 0]:
            res["one after the other"] += 1
        else:
            res["other failures"] += 1
        shutil.rmtree(parent)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=22)
    ap.add_argument("--pairs", type=int, default=9)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    with tempfile.TemporaryDirectory(prefix="bench-crash-") as tmp:
        root = Path(tmp)
        warm = subprocess.run([*CLI, *BIPED, "--out", str(root / "warm")], env=ENV,
                              capture_output=True, text=True)  # fills numba's cache: no compile in the trials
        assert warm.returncode == 0, warm.stderr
        shutil.rmtree(root / "warm")
        t0 = time.perf_counter()
        kills = kill_trials(a.trials, rng, root)
        pairs = concurrent_pairs(a.pairs, root)
        elapsed = time.perf_counter() - t0
    baseline = {"trials": 22, "leftovers after the crash": 10, "leftovers after the next run": "10 (never removed)",
                "mixed folders": "new + old files, no marker", "pairs": "6 measured",
                "mixes": "3 (therapy 1/4, +biped 2/2)",
                "reported": 0}  # fmt: skip
    print(f"kill -9 during writing (seed {a.seed})      this run   issue 12 (before)")
    for k in ("trials", "leftovers after the crash", "reported", "leftovers after the next run", "mixed folders",
              "corrupt files"):  # fmt: skip
        print(f"  {k:<38} {kills[k]:>8}   {baseline.get(k, '-')}")
    print("same-folder concurrent runs                this run   issue 12 (before)")
    for k in ("pairs", "mixes", "clear refusals", "one after the other", "other failures"):
        print(f"  {k:<38} {pairs[k]:>8}   {baseline.get(k, '-')}")
    print(f"({elapsed:.0f} s)")


if __name__ == "__main__":
    main()
