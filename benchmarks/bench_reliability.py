"""Reliability of the command line and the console under hostile input: counts, not assertions.

Runs the same generators as the fuzz tests (``tests/cli/test_fuzz_cli.py``, ``tests/app/test_fuzz_api.py``) with a
larger budget and counts what happened instead of stopping at the first failure:

* CLI: command lines tried, one-line errors, tracebacks or internal errors, silent acceptances of an absurd value,
  and refusals that were not one line;
* API: requests tried, 2xx, 4xx and 5xx, and responses holding NaN.

Usage::

    python benchmarks/bench_reliability.py                 # 20 command lines per command, 40 requests per operation
    python benchmarks/bench_reliability.py --cli 40 --api 80
    python benchmarks/bench_reliability.py --skip-api

The examples are derandomised: two runs on the same code try the same inputs.
"""

from __future__ import annotations

import argparse
import collections
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the tests package, for the shared generators


def cli_counts(per_command: int, show: int = 5) -> dict[str, object]:
    from hypothesis import HealthCheck, given, settings
    from tests.cli import test_fuzz_cli as fuzz

    counts: collections.Counter[str] = collections.Counter()
    examples: dict[str, list[str]] = collections.defaultdict(list)
    with tempfile.TemporaryDirectory() as tmp:
        files = fuzz.make_files(Path(tmp) / "inputs")
        for group, sub, cmd in fuzz.COMMAND_LIST:
            out_root = Path(tmp) / f"out-{group}-{sub}"
            out_root.mkdir()

            @settings(max_examples=per_command, deadline=None, derandomize=True, database=None,
                      suppress_health_check=list(HealthCheck))  # fmt: skip
            @given(fuzz.command_lines(group, sub, cmd, files, out_root))
            def run(line):
                args, absurd = line
                o = fuzz.fuzz_outcome(args, absurd)
                counts["tried"] += 1
                kind = ("traceback" if o.traceback else "silent" if o.silent_acceptance
                        else "error" if o.one_line_error else "ok" if o.code == 0 else "not-one-line")  # fmt: skip
                counts[kind] += 1
                if kind in ("traceback", "silent", "not-one-line") and len(examples[kind]) < show:
                    examples[kind].append(" ".join(o.args) + (f"\n      {o.lines[-1][:160]}" if o.lines else ""))

            started = time.perf_counter()
            run()
            print(f"  {group} {sub}: {per_command} lines in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    return {"counts": counts, "examples": examples}


def api_counts(per_operation: int) -> dict[str, object] | None:
    try:
        from tests.app import test_fuzz_api as fuzz
    except ImportError as exc:  # the console's fuzz test is not there
        print(f"  API fuzzing unavailable: {exc}", file=sys.stderr)
        return None
    return fuzz.survey(per_operation)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli", type=int, default=20, help="command lines per command")
    parser.add_argument("--api", type=int, default=40, help="requests per API operation")
    parser.add_argument("--skip-api", action="store_true")
    args = parser.parse_args()

    cli = cli_counts(args.cli)
    c = cli["counts"]
    print("\nCLI (every command, options from valid, absurd and malformed pools)")
    print(f"| {'tried':>6} | {'exit 0':>6} | {'one-line errors':>15} | {'tracebacks':>10} | {'silent exit 0':>13} "
          f"| {'not one line':>12} |")  # fmt: skip
    print(f"| {c['tried']:>6} | {c['ok']:>6} | {c['error']:>15} | {c['traceback']:>10} | {c['silent']:>13} "
          f"| {c['not-one-line']:>12} |")  # fmt: skip
    for kind, lines in cli["examples"].items():
        print(f"  {kind}:")
        for line in lines:
            print(f"    rehabkit {line}")

    if not args.skip_api:
        api = api_counts(args.api)
        if api is not None:
            print("\nAPI (schemathesis over the OpenAPI schema, and random in-bounds geometries)")
            print(f"| {'tried':>6} | {'2xx':>6} | {'4xx':>6} | {'5xx':>6} | {'NaN in JSON':>11} |")
            print(f"| {api['tried']:>6} | {api['2xx']:>6} | {api['4xx']:>6} | {api['5xx']:>6} | {api['nan']:>11} |")
            for line in api.get("examples", [])[:5]:
                print(f"    {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
