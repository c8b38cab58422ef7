"""A warm run compiles nothing: every kernel a command needs comes from numba's cache.

Each command runs twice in fresh processes. The first may compile (a new cache) and then says so on
stderr, once; the second must load everything from the cache and print no such line.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

NOTICE = "compiling kernels, first run only"

COMMANDS = [
    ["ankle", "therapy", "--repetitions", "1", "--rate", "5", "--json"],
    ["ankle", "therapy", "--mode", "2", "--movement", "inversion-eversion", "--positive-deg", "10",
     "--negative-deg", "10", "--repetitions", "1", "--rate", "5", "--json"],
    ["ankle", "therapy", "--plant", "mujoco", "--repetitions", "1", "--rate", "5", "--json"],
    ["ankle", "fk", "--q1", "-20", "--q2", "-25", "--json"],
    ["biped", "simulate", "--experiment", "position", "--duration", "0.5", "--json"],
    ["biped", "simulate", "--experiment", "gait", "--cycles", "0.05", "--plant", "mujoco", "--json"],
    ["shoulder", "synthesize", "--kind", "kinematic", "--json"],
]  # fmt: skip


def _run(args: list[str]) -> subprocess.CompletedProcess:
    code = "import sys; from rehabkit.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=900)


@pytest.mark.parametrize("args", COMMANDS, ids=lambda a: " ".join(a[:3]))
def test_a_warm_run_compiles_nothing(args):
    first = _run(args)
    assert first.returncode == 0, first.stderr
    assert first.stderr.count(NOTICE) <= 1  # said once at most, when this machine's cache was empty
    second = _run(args)
    assert second.returncode == 0, second.stderr
    assert NOTICE not in second.stderr, f"a warm run compiled: {second.stderr}"
