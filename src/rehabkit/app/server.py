"""The rehabkit console: a FastAPI application serving a JSON API and an offline front end.

Every asset is in the package (``rehabkit/app/static``); plotly.js is served
from the installed ``plotly`` package. Long computations run as background
jobs (:mod:`rehabkit.app.jobs`); quick ones (validation, singularity maps,
forward kinematics) answer directly.

Errors: a request that does not fit the schema gets 422 with the field and the
reason; a job longer than the console's limits 413; a full queue 429; a wrong
input that the library refuses (unreachable pose, beyond the motor, ...) 400
with the library's message; an unknown job or file 404.
"""

from __future__ import annotations

import os
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles

from rehabkit import __version__
from rehabkit.app import services
from rehabkit.app.jobs import ConsoleBusyError, JobManager
from rehabkit.errors import RehabkitError

__all__ = ["create_app", "plotly_js_path"]

STATIC = Path(__file__).parent / "static"
PAGES = ("therapy", "design", "biped", "shoulder")


def plotly_js_path() -> Path:
    """plotly.min.js of the installed plotly package (no CDN)."""
    import plotly

    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    if not path.is_file():  # pragma: no cover - depends on the plotly wheel
        raise FileNotFoundError(f"plotly.min.js not found in the plotly package ({path})")
    return path


def _field_messages(exc: RequestValidationError) -> str:
    parts = []
    for err in exc.errors():
        where = ".".join(str(x) for x in err.get("loc", ()) if x != "body")
        value = err.get("input")
        shown = f" (got {value!r})" if value is not None and not isinstance(value, dict) else ""
        parts.append(f"{where or 'request'}: {err.get('msg', 'invalid')}{shown}")
    return "; ".join(parts)


def create_app(results: str | Path | None = None, workers: int = 2, max_active: int = 8) -> FastAPI:
    """The console application; job files go under ``results`` (default: ``rehabkit-console`` in the cwd)."""
    folder = Path(results if results is not None else os.environ.get("REHABKIT_RESULTS", "rehabkit-console"))
    jobs = JobManager(folder, workers=workers, max_active=max_active)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        yield
        jobs.shutdown()

    app = FastAPI(title="rehabkit console", version=__version__, docs_url="/api/docs", redoc_url=None,
                  lifespan=lifespan)  # fmt: skip
    app.state.jobs = jobs

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        return JSONResponse(status_code=422, content={"detail": _field_messages(exc)})

    @app.exception_handler(services.TooLongError)
    async def _too_long(request: Request, exc: services.TooLongError):
        return JSONResponse(status_code=413, content={"detail": str(exc)})

    @app.exception_handler(ConsoleBusyError)
    async def _busy(request: Request, exc: ConsoleBusyError):
        return JSONResponse(status_code=429, content={"detail": str(exc)})

    @app.exception_handler(RehabkitError)
    async def _refused(request: Request, exc: RehabkitError):
        return JSONResponse(status_code=400, content={"detail": str(exc)})

    # --- pages and assets ------------------------------------------------------------------------
    @app.get("/", include_in_schema=False)
    def index():
        return FileResponse(STATIC / "index.html")

    @app.get("/static/plotly.min.js", include_in_schema=False)
    def plotly_js():
        return FileResponse(plotly_js_path(), media_type="text/javascript")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    for page in PAGES:
        app.add_api_route(f"/{page}", (lambda p=page: FileResponse(STATIC / f"{p}.html")), include_in_schema=False)

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon():
        return Response(status_code=204)

    @app.get("/index.html", include_in_schema=False)
    def index_html():
        return RedirectResponse("/")

    # --- API --------------------------------------------------------------------------------------
    @app.get("/api/health")
    def health():
        return {"status": "ok", "version": __version__}

    @app.get("/api/limits")
    def limits():
        return services.LIMITS

    @app.get("/api/ankle/geometry/{name}")
    def geometry(name: str):
        if name not in ("prototype", "table-4.1"):
            raise HTTPException(404, f"unknown geometry {name!r}; use prototype or table-4.1")
        return services.GeometryRequest.of(name).model_dump()

    @app.post("/api/ankle/validate")
    def validate(req: services.TherapyRequest):
        return services.validate_therapy(req)

    @app.post("/api/ankle/therapy", status_code=202)
    def therapy(req: services.TherapyRequest):
        prepared = services.prepare_therapy(req)  # refuse a bad programme now (400/413), not in the job
        job = jobs.submit("ankle-therapy", req.model_dump(), lambda j: services.run_therapy(req, j, prepared))
        return job.public()

    @app.post("/api/ankle/singularity")
    def singularity(req: services.SingularityRequest):
        return services.singularity(req)

    @app.post("/api/ankle/fk")
    def fk(req: services.ForwardKinematicsRequest):
        return services.forward_kinematics(req)

    @app.post("/api/biped/simulate", status_code=202)
    def biped(req: services.BipedRequest):
        model = services.prepare_biped(req)  # too long (413) or a person out of the table's range (400): now
        job = jobs.submit("biped", req.model_dump(), lambda j: services.run_biped(req, j, model))
        return job.public()

    try:
        from rehabkit.app import shoulder_services
    except ImportError:  # pragma: no cover - the shoulder module is optional at import
        shoulder_services = None
    if shoulder_services is not None:
        shoulder_services.register(app, jobs)

    @app.get("/api/jobs/{job_id}")
    def job_status(job_id: str):
        job = jobs.get(job_id)
        if job is None:
            raise HTTPException(404, f"no job {job_id!r}")
        return job.public()

    @app.get("/api/jobs/{job_id}/files/{name}")
    def job_file(job_id: str, name: str):
        path = jobs.file_path(job_id, name)
        if path is None:
            raise HTTPException(404, f"job {job_id!r} has no file {name!r}")
        return FileResponse(path, filename=name)

    return app
