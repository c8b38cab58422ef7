"""What a user sees: help without stray type tags, tables at full width when piped, a first-compile notice."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

MAIN = "import sys; from rehabkit.cli.main import main; sys.exit(main(sys.argv[1:]))"


def _run(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", MAIN, *args], capture_output=True, text=True, timeout=900,
                          env={**os.environ, **(env or {})})  # fmt: skip


@pytest.mark.parametrize("args", [["--help"], ["ankle", "fk", "--help"], ["ankle", "therapy", "--help"],
                                  ["biped", "simulate", "--help"], ["shoulder", "synthesize", "--help"]])  # fmt: skip
def test_help_shows_no_type_tag_beside_flags(args):
    done = _run(*args)
    assert done.returncode == 0 and "--help" in done.stdout
    assert "<bool>" not in done.stdout


def test_tables_are_not_cut_when_piped():
    """Piped output (not a terminal) keeps every column: rich would otherwise fold the table at 80 columns."""
    done = _run("ankle", "fk", "-g", "table-4.1", "--q1", "-67.0407", "--q2", "-67.0407")
    assert done.returncode == 0
    rows = [line for line in done.stdout.splitlines() if line.startswith("│ 1 │")]
    assert rows and max(len(r) for r in rows) > 80  # a full row of five complex coordinates
    assert all("…" not in line for line in done.stdout.splitlines())


#: A command that compiles a few small kernels (four, in a second or two) into an empty cache: the notice is the
#: command line's, the same for every command, so the test need not pay for the largest compilation (``ankle fk``,
#: a minute). That every command's second run compiles nothing is test_compile_once.py's, on the shared cache.
FIRST_RUN = ("biped", "dynamics", "--q", "0.17,-0.52,0.3,0,0,0", "--qd", "0.5,-1,0.8,0,0,0", "--json")


def test_the_first_run_after_install_says_it_is_compiling(tmp_path):
    """With an empty numba cache the first run compiles, and says so once on stderr; the next run does not."""
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first = _run(*FIRST_RUN, env=env)
    assert first.returncode == 0, first.stderr
    assert first.stderr.count("compiling kernels, first run only") == 1
    assert len(list((tmp_path / "cache").rglob("*.nbi"))) > 1  # several kernels compiled, one notice
    second = _run(*FIRST_RUN, env=env)
    assert second.returncode == 0 and "compiling" not in second.stderr
    assert first.stdout == second.stdout
