"""Console routes of the shoulder prosthesis: synthesis as a background job, solutions with their 3D scenes."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from rehabkit.app.jobs import Job, JobManager

__all__ = ["ShoulderRequest", "register", "run_shoulder"]


class ShoulderRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kind: Literal["kinematic", "static"] = "kinematic"
    seed: int = Field(0, ge=0, le=2**31 - 1)
    n_starts: int = Field(64, ge=1, le=4000)
    formulation: Literal["corrected", "thesis"] = "corrected"  # static synthesis only


def run_shoulder(req: ShoulderRequest, job: Job) -> dict:
    from rehabkit.mechanisms.shoulder.scene import mechanism_scene

    job.report(0.05, f"{req.kind} synthesis from {req.n_starts} starts")
    if req.kind == "kinematic":
        from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic

        result = synthesize_kinematic(seed=req.seed, n_starts=req.n_starts)
    else:
        from rehabkit.mechanisms.shoulder.static_synthesis import synthesize_static

        result = synthesize_static(seed=req.seed, n_starts=min(req.n_starts, 64), formulation=req.formulation)
    job.report(0.8, "drawing the solutions")
    solutions = list(result.solutions)[:50]
    out = []
    for sol in solutions:
        entry = sol.as_dict()
        entry["scene"] = mechanism_scene(sol).as_dict()
        out.append(entry)
    return {
        "kind": req.kind,
        "n_starts": int(getattr(result, "n_starts", req.n_starts)),
        "best_objective": float(
            getattr(result, "best_objective", min((s["objective"] for s in out), default=float("nan")))
        ),
        "solutions": out,
    }


def register(app, jobs: JobManager) -> None:
    @app.post("/api/shoulder/synthesize", status_code=202)
    def shoulder(req: ShoulderRequest):
        job = jobs.submit("shoulder", req.model_dump(), lambda j: run_shoulder(req, j))
        return job.public()
