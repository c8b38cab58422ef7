"""Background jobs of the console: a small pool, one folder per job, progress, and nothing shared between jobs.

A job is a function ``fn(job) -> dict`` run in a worker thread. It reports
progress through :meth:`Job.report`, writes its files only into ``job.folder``
(a fresh folder under the manager's results folder, named by the job's random
id) with :meth:`Job.file`, and returns a JSON-able result. Failures keep the
message of a :class:`~rehabkit.errors.RehabkitError` (the user's input was
wrong) and hide the details of anything else (a bug: logged, not shown).
"""

from __future__ import annotations

import logging
import re
import secrets
import shutil
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rehabkit.errors import RehabkitError

__all__ = ["Job", "JobManager", "ConsoleBusyError", "PLOT_LOCK"]

log = logging.getLogger("rehabkit.app")

#: matplotlib's pyplot is not thread-safe: figures are made one at a time.
PLOT_LOCK = threading.Lock()

_SAFE_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,80}$")


class ConsoleBusyError(RehabkitError):
    """More jobs are queued or running than the console accepts."""


@dataclass
class Job:
    id: str
    kind: str
    folder: Path
    params: dict
    status: str = "queued"  # queued, running, done, failed
    progress: float = 0.0
    message: str = "queued"
    result: dict | None = None
    error: str | None = None
    files: dict[str, str] = field(default_factory=dict)  # download name -> file name in the folder
    created: float = field(default_factory=time.time)
    finished: float | None = None

    def report(self, progress: float, message: str) -> None:
        self.progress = max(self.progress, min(1.0, float(progress)))
        self.message = message

    def file(self, name: str) -> Path:
        """A path for a result file named ``name`` (letters, digits, ``_.-``) inside this job's folder."""
        if not _SAFE_NAME.match(name) or name in (".", ".."):
            raise ValueError(f"bad result file name {name!r}")
        self.files[name] = name
        return self.folder / name

    def public(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "kind": self.kind,
            "status": self.status,
            "progress": round(self.progress, 4),
            "message": self.message,
            "error": self.error,
            "result": self.result if self.status == "done" else None,
            "files": {name: f"/api/jobs/{self.id}/files/{name}" for name in self.files},
            "params": self.params,
        }


class JobManager:
    """Runs jobs in ``workers`` threads; at most ``max_active`` queued or running at once; keeps ``keep`` done."""

    def __init__(self, results: Path, workers: int = 2, max_active: int = 8, keep: int = 200) -> None:
        self.results = Path(results).resolve()
        self.results.mkdir(parents=True, exist_ok=True)
        self.max_active = max_active
        self.keep = keep
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="rehabkit-job")
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()

    def submit(self, kind: str, params: dict, fn: Callable[[Job], dict]) -> Job:
        with self._lock:
            active = sum(1 for j in self._jobs.values() if j.status in ("queued", "running"))
            if active >= self.max_active:
                raise ConsoleBusyError(
                    f"{active} jobs are queued or running, the console's limit is {self.max_active}; try again shortly"
                )
            job_id = secrets.token_hex(8)
            folder = self.results / job_id
            folder.mkdir()
            job = Job(id=job_id, kind=kind, folder=folder, params=params)
            self._jobs[job_id] = job
            self._prune()
        self._pool.submit(self._run, job, fn)
        return job

    def get(self, job_id: str) -> Job | None:
        with self._lock:
            return self._jobs.get(job_id)

    def file_path(self, job_id: str, name: str) -> Path | None:
        """The file ``name`` of job ``job_id`` if the job made it, inside the results folder; else None."""
        job = self.get(job_id)
        if job is None or name not in job.files:
            return None
        path = (job.folder / job.files[name]).resolve()
        if not path.is_relative_to(self.results) or not path.is_file():
            return None
        return path

    def _run(self, job: Job, fn: Callable[[Job], dict]) -> None:
        job.status, job.message = "running", "starting"
        try:
            job.result = fn(job)
            job.status, job.progress, job.message = "done", 1.0, "done"
        except RehabkitError as exc:
            job.status, job.error, job.message = "failed", str(exc), "failed"
        except ValueError as exc:
            job.status, job.error, job.message = "failed", str(exc), "failed"
        except Exception:  # a bug: keep it in the log, tell the user only that it happened
            log.exception("job %s (%s) failed", job.id, job.kind)
            job.status, job.error, job.message = "failed", "internal error (see the server log)", "failed"
        finally:
            job.finished = time.time()

    def _prune(self) -> None:
        done = sorted((j for j in self._jobs.values() if j.status in ("done", "failed")), key=lambda j: j.created)
        for job in done[: max(0, len(done) - self.keep)]:
            self._jobs.pop(job.id, None)
            shutil.rmtree(job.folder, ignore_errors=True)

    def shutdown(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
