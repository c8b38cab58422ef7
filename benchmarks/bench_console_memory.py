"""Memory and disk of the console under load: a real ``rehabkit serve`` (uvicorn) subprocess on a free port.

Measures the server's RSS (psutil, the process and its children) at baseline (after one warm-up request of each
kind, so that the numba kernels are loaded), at the peak (sampled every 20 ms) and settled (after ``--settle`` s
idle) for

1. 16 concurrent ``POST /api/ankle/validate`` (clients retry a 429 after its ``Retry-After``, as the front end does,
   so that every validation is answered: the same work with and without the admission limit);
2. ``--jobs`` small jobs (biped position runs of 0.2 s), two clients each submitting one, polling it, repeating;

and the bytes of job folders in the results folder after each of ``--restarts`` restarts on the same folder, each
followed by ``--jobs-per-restart`` more jobs (the server runs with ``--max-results-mb``; a server without pruning
ignores it).

Run: ``python benchmarks/bench_console_memory.py [--src PATH] [--baseline-src PATH]``. The server's environment
is this process's (e.g. ``MALLOC_ARENA_MAX=2`` to compare glibc's arena limit). ``--src`` is the ``src``
folder of the rehabkit to measure (default: this checkout's); ``--baseline-src`` a second one (e.g. a worktree of
the release before), measured in the same run and printed side by side.

Targets (issue 12): settled RSS within 20 % of baseline after the burst and after the jobs; results-folder bytes
within the configured bound after restarts.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import psutil

HERE = Path(__file__).resolve().parent
MB = 2**20


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def request(url: str, body: dict | None = None, timeout: float = 300.0) -> tuple[int, dict, dict]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read() or b"null"), dict(r.headers)
    except urllib.error.HTTPError as e:
        text = e.read()
        try:
            payload = json.loads(text)
        except ValueError:
            payload = {"detail": text[:200].decode(errors="replace")}
        return e.code, payload, dict(e.headers)


def rss(proc: psutil.Process) -> int:
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total


def folder_bytes(folder: Path) -> int:
    total = 0
    for root, _dirs, files in os.walk(folder):
        for name in files:
            try:
                total += os.lstat(os.path.join(root, name)).st_size
            except OSError:
                pass
    return total


class Server:
    """``rehabkit serve`` from the ``src`` folder given, on a free port."""

    def __init__(self, src: Path, results: Path, extra: list[str]) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = {**os.environ, "PYTHONPATH": str(src)}
        code = "import sys; from rehabkit.cli.main import main; sys.exit(main(sys.argv[1:]))"
        args = [sys.executable, "-c", code, "serve", "--port", str(self.port), "--results", str(results), *extra]
        self.popen = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self.proc = psutil.Process(self.popen.pid)
        t0 = time.time()
        while True:
            try:
                if request(self.url + "/api/health", timeout=2)[0] == 200:
                    break
            except OSError:
                pass
            if self.popen.poll() is not None or time.time() - t0 > 120:
                raise RuntimeError(f"the server did not start: {self.popen.stderr.read().decode()[-2000:]}")
            time.sleep(0.2)

    def stop(self) -> None:
        self.popen.terminate()
        try:
            self.popen.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()


class Sampler:
    """The peak RSS of a process while the ``with`` block runs (sampled every 20 ms)."""

    def __init__(self, proc: psutil.Process) -> None:
        self.proc, self.peak, self._stop = proc, 0, threading.Event()

    def __enter__(self):
        def loop():
            while not self._stop.is_set():
                self.peak = max(self.peak, rss(self.proc))
                time.sleep(0.02)

        self._thread = threading.Thread(target=loop, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, rss(self.proc))


def post_until_answered(url: str, body: dict, counts: dict, lock: threading.Lock) -> int:
    while True:
        status, _, headers = request(url, body)
        with lock:
            counts[status] = counts.get(status, 0) + 1
        if status != 429:
            return status
        time.sleep(float(headers.get("Retry-After", 1)))


VALIDATION = {"positive_deg": 30, "negative_deg": 20, "repetitions": 3}
JOB = {"experiment": "position", "duration_s": 0.2}


def run_sampled(server: Server, threads: list[threading.Thread], counts: dict) -> dict:
    """Run the client ``threads`` to their end while sampling the server's RSS: peak, answers, wall time."""
    t0 = time.time()
    with Sampler(server.proc) as s:
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    return {"peak": s.peak, "statuses": counts, "seconds": time.time() - t0}


def burst(server: Server, n: int = 16) -> dict:
    counts, lock = {}, threading.Lock()
    threads = [threading.Thread(target=post_until_answered, args=(server.url + "/api/ankle/validate", VALIDATION,
                                                                   counts, lock)) for _ in range(n)]  # fmt: skip
    return run_sampled(server, threads, counts)


def run_jobs(server: Server, n: int, clients: int = 2) -> dict:
    counts, lock, left = {}, threading.Lock(), [n]

    def client():
        while True:
            with lock:
                if left[0] <= 0:
                    return
                left[0] -= 1
            status, job, headers = request(server.url + "/api/biped/simulate", JOB)
            with lock:
                counts[status] = counts.get(status, 0) + 1
            if status == 429:
                with lock:
                    left[0] += 1
                time.sleep(float(headers.get("Retry-After", 1)))
                continue
            while status == 202:
                s = request(f"{server.url}/api/jobs/{job['id']}")[1]
                if s["status"] in ("done", "failed"):
                    with lock:
                        counts[s["status"]] = counts.get(s["status"], 0) + 1
                    break
                time.sleep(0.05)

    threads = [threading.Thread(target=client) for _ in range(clients)]
    return run_sampled(server, threads, counts)


def measure(src: Path, args: argparse.Namespace, pruning: bool) -> dict:
    results = Path(tempfile.mkdtemp(prefix="rehabkit-bench-console-"))
    extra = ["--workers", "2"]
    if pruning:
        extra += ["--max-results-mb", str(args.max_results_mb)]
    out: dict = {"src": str(src)}
    try:
        server = Server(src, results, extra)
        try:
            # warm-up: one of each kind, so that the kernels are loaded before the baseline
            request(server.url + "/api/ankle/validate", VALIDATION)
            run_jobs(server, 2, clients=1)
            time.sleep(args.settle / 2)
            out["baseline"] = rss(server.proc)
            b = burst(server)
            time.sleep(args.settle)
            out["burst"] = {**b, "settled": rss(server.proc)}
            j = run_jobs(server, args.jobs)
            time.sleep(args.settle)
            out["jobs"] = {**j, "settled": rss(server.proc)}
        finally:
            server.stop()
        out["disk"] = [folder_bytes(results)]
        for _ in range(args.restarts):
            server = Server(src, results, extra)
            try:
                run_jobs(server, args.jobs_per_restart)
            finally:
                server.stop()
            out["disk"].append(folder_bytes(results))
    finally:
        shutil.rmtree(results, ignore_errors=True)
    return out


def table(rows: dict[str, dict], args: argparse.Namespace) -> str:
    def mb(v):
        return f"{v / MB:8.0f}"

    lines = [f"{'':42s}" + "".join(f"{name:>16s}" for name in rows)]

    def line(label, fn):
        lines.append(f"{label:42s}" + "".join(f"{fn(r):>16s}" for r in rows.values()))

    line("baseline RSS (MB)", lambda r: mb(r["baseline"]))
    line("16 validations: peak RSS (MB)", lambda r: mb(r["burst"]["peak"]))
    line(f"16 validations: settled RSS after {args.settle:g} s (MB)", lambda r: mb(r["burst"]["settled"]))
    line("16 validations: settled / baseline", lambda r: f"{r['burst']['settled'] / r['baseline']:.2f}")
    line("16 validations: wall time (s)", lambda r: f"{r['burst']['seconds']:.1f}")
    line("16 validations: responses", lambda r: " ".join(f"{k}x{v}" for k, v in sorted(r["burst"]["statuses"].items())))
    line(f"{args.jobs} jobs: peak RSS (MB)", lambda r: mb(r["jobs"]["peak"]))
    line(f"{args.jobs} jobs: settled RSS (MB)", lambda r: mb(r["jobs"]["settled"]))
    line(f"{args.jobs} jobs: settled / baseline", lambda r: f"{r['jobs']['settled'] / r['baseline']:.2f}")
    line(f"{args.jobs} jobs: wall time (s)", lambda r: f"{r['jobs']['seconds']:.1f}")
    for i in range(args.restarts + 1):
        label = "results folder after the jobs (MB)" if i == 0 else f"results folder after restart {i} (MB)"
        line(label, lambda r, i=i: f"{r['disk'][i] / MB:8.1f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--src", type=Path, default=HERE.parent / "src")
    p.add_argument("--baseline-src", type=Path, default=None)
    p.add_argument("--jobs", type=int, default=250)
    p.add_argument("--restarts", type=int, default=2)
    p.add_argument("--jobs-per-restart", type=int, default=50)
    p.add_argument("--max-results-mb", type=float, default=5.0)
    p.add_argument("--settle", type=float, default=10.0)
    p.add_argument(
        "--src-without-pruning",
        action="store_true",
        help="--src is a rehabkit whose serve has no --max-results-mb (an older one)",
    )
    args = p.parse_args(argv)
    rows = {}
    if args.baseline_src is not None:
        rows["baseline code"] = measure(args.baseline_src.resolve(), args, pruning=False)
    rows["this code"] = measure(args.src.resolve(), args, pruning=not args.src_without_pruning)
    print(table(rows, args))
    print(f"(this code runs with --max-results-mb {args.max_results_mb:g}; the baseline has no pruning)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
