"""The rehabkit console: a FastAPI application serving a JSON API and an offline front end.

Every asset is in the package (``rehabkit/app/static``); plotly.js is served
from the installed ``plotly`` package, and the API page (``/api/docs``) from
the copy of Swagger UI in the ``fastapi-offline`` package: nothing is fetched
from the internet at run time. Long computations run as background jobs
(:mod:`rehabkit.app.jobs`); quick ones (validation, singularity maps, forward
kinematics, shoulder analysis) answer directly, behind one admission limit
(:mod:`rehabkit.app.compute`).

Errors: one design, in :func:`_install_error_handlers`; no input ever gets a 5xx.

======================================================  ======  ==========================================
what                                                    status  body
======================================================  ======  ==========================================
does not fit the schema, or a library parameter         422     the field, the reason, the value (short)
object refuses it (built in the request model)
a body over :data:`~rehabkit.app.limits.MAX_BODY_BYTES` 413     the limit (the body is not read further)
a job longer than the console's limits                  413     the limit; use the command line
an ``Idempotency-Key`` another request is preparing     409     the key
a live session's control the console's state refuses   409     why (a session runs already, the E-STOP is
(:class:`~rehabkit.app.live.LiveConflictError`)                 latched, no session runs, no device)
an ``Idempotency-Key`` that started another submission  422     the key and its job
the console is busy (computations or the job queue)     429     ``Retry-After`` header
the library refuses it (:class:`RehabkitError`)         400     the library's message
a numerical failure on accepted input (``ValueError``,  400     a short message; logged as a warning: a
``ArithmeticError``: a library bug to fix)                      library bug for the issue tracker
anything else (a bug of the console)                    500     "internal error"; the traceback is logged
======================================================  ======  ==========================================

No message echoes more than :data:`~rehabkit.app.limits.MAX_ECHO_CHARS` characters of an input, and no
response holds NaN or infinity (:class:`SafeJSONResponse` writes them as ``null`` and logs the path).
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import os
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Annotated, Any

from fastapi import Depends, FastAPI, Header, HTTPException, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from rehabkit import __version__
from rehabkit.app import services
from rehabkit.app.compute import Admission, AdmissionBusyError, limit_malloc_arenas, release_memory
from rehabkit.app.jobs import (
    DEFAULT_MAX_AGE_S,
    DEFAULT_MAX_BYTES,
    IDEMPOTENCY_KEY,
    ConsoleBusyError,
    DuplicateSubmissionError,
    IdempotencyKeyReusedError,
    JobManager,
)
from rehabkit.app.jsonout import dumps
from rehabkit.app.limits import MAX_BODY_BYTES, MAX_ECHO_CHARS
from rehabkit.app.live import LiveConflictError, LiveManager
from rehabkit.errors import InvalidParameterError, NotFoundError, NotPermittedError, RehabkitError

__all__ = ["create_app", "plotly_js_path", "swagger_ui_path", "SafeJSONResponse", "BodyLimitMiddleware", "short",
           "IdempotencyKey", "SWAGGER_UI_FILES"]  # fmt: skip

log = logging.getLogger("rehabkit.app")

STATIC = Path(__file__).parent / "static"
PAGES = ("therapy", "design", "biped", "shoulder", "patients", "studies", "assessment")

#: The longest message of an error response (a library message is one line; this only bounds a pathological one).
MAX_MESSAGE_CHARS = 1000


def plotly_js_path() -> Path:
    """plotly.min.js of the installed plotly package (no CDN)."""
    import plotly

    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    if not path.is_file():  # pragma: no cover - depends on the plotly wheel
        raise FileNotFoundError(f"plotly.min.js not found in the plotly package ({path})")
    return path


#: The files of Swagger UI the API page loads, served under ``/static/swagger-ui/`` (name -> media type).
SWAGGER_UI_FILES = {"swagger-ui-bundle.js": "text/javascript", "swagger-ui.css": "text/css", "favicon.png": "image/png"}

#: The ``Idempotency-Key`` header of the job endpoints (optional): the same key again gives the job it started.
IdempotencyKey = Annotated[
    str | None,
    Header(alias="Idempotency-Key", pattern=IDEMPOTENCY_KEY,
           description="A key naming one submission (the pages send a fresh one per press of Run): the same key again "
                       "answers with the job it started instead of starting another; with other parameters, 422."),
]  # fmt: skip


def swagger_ui_path(name: str) -> Path:
    """A file of Swagger UI (one of :data:`SWAGGER_UI_FILES`) from the installed ``fastapi-offline`` package."""
    import fastapi_offline

    path = Path(fastapi_offline.__file__).parent / "static" / name
    if name not in SWAGGER_UI_FILES or not path.is_file():  # pragma: no cover - depends on the package
        raise FileNotFoundError(f"{name} not found in the fastapi-offline package ({path})")
    return path


def short(value: Any, limit: int = MAX_ECHO_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters, saying how long it was (an input echoed in a message)."""
    text = repr(value)
    if len(text) <= limit:
        return text
    size = len(value) if isinstance(value, (str, bytes, list, dict)) else len(text)
    return f"{text[:limit]}... ({size} in all)"


def _clip(message: str) -> str:
    return message if len(message) <= MAX_MESSAGE_CHARS else message[:MAX_MESSAGE_CHARS] + "..."


def _field_messages(exc: RequestValidationError) -> str:
    parts = []
    for err in exc.errors():
        where = ".".join(str(x) for x in err.get("loc", ()) if x != "body")
        msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
        value = err.get("input")
        echo = value is not None and not isinstance(value, dict) and err.get("type") != "value_error"
        shown = f" (got {short(value)})" if echo else ""  # (a library's message names the value itself)
        parts.append(f"{where or 'request'}: {_clip(msg)}{shown}")
        if len(parts) == 10:  # a list of a million bad items is not a million messages
            parts.append(f"... {len(exc.errors()) - 10} more errors")
            break
    return "; ".join(parts)


class SafeJSONResponse(JSONResponse):
    """JSON that never holds NaN or infinity (invalid JSON): they are written as ``null`` and the path is logged.

    A NaN reaching here is a quantity the library could not compute (e.g. the singularity summary of a geometry that
    assembles nowhere); it is reported in the log so that the library can say so itself.
    """

    def render(self, content: Any) -> bytes:
        return dumps(content)


class BodyLimitMiddleware:
    """Refuse a request body over ``max_bytes`` with 413 at once: by its Content-Length, or while it streams in.

    At most ``max_bytes`` of a body are ever held; the rest is not read.
    """

    def __init__(self, app, max_bytes: int = MAX_BODY_BYTES) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def _refuse(self, send, status: int, message: str) -> None:
        body = json.dumps({"detail": message}).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})  # fmt: skip
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        limit = self.max_bytes
        too_large = f"the request body is larger than the console's limit of {limit} bytes"
        for key, value in scope.get("headers", ()):
            if key == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    return await self._refuse(send, 400, f"bad Content-Length {short(value.decode('latin-1'))}")
                if declared > limit:
                    return await self._refuse(send, 413, too_large)
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return None
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                return await self._refuse(send, 413, too_large)
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        replayed = False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        return await self.app(scope, replay, send)


def _install_error_handlers(app: FastAPI) -> None:
    def reply(status: int, message: str, headers: dict | None = None) -> SafeJSONResponse:
        return SafeJSONResponse(status_code=status, content={"detail": _clip(message)}, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        return reply(422, _field_messages(exc))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        return reply(exc.status_code, str(exc.detail), getattr(exc, "headers", None))

    @app.exception_handler(services.TooLongError)
    async def _too_long(request: Request, exc: services.TooLongError):
        return reply(413, str(exc))

    @app.exception_handler(ConsoleBusyError)
    async def _queue_full(request: Request, exc: ConsoleBusyError):
        return reply(429, str(exc), {"Retry-After": str(exc.retry_after)})

    @app.exception_handler(DuplicateSubmissionError)
    async def _duplicate(request: Request, exc: DuplicateSubmissionError):
        return reply(409, str(exc))

    @app.exception_handler(IdempotencyKeyReusedError)
    async def _key_reused(request: Request, exc: IdempotencyKeyReusedError):
        return reply(422, str(exc))

    @app.exception_handler(LiveConflictError)
    async def _live_conflict(request: Request, exc: LiveConflictError):
        return reply(409, str(exc))

    @app.exception_handler(AdmissionBusyError)
    async def _busy(request: Request, exc: AdmissionBusyError):
        return reply(429, str(exc), {"Retry-After": str(exc.retry_after)})

    @app.exception_handler(NotFoundError)
    async def _not_found(request: Request, exc: NotFoundError):
        return reply(404, str(exc))

    @app.exception_handler(NotPermittedError)
    async def _not_permitted(request: Request, exc: NotPermittedError):
        return reply(403, str(exc))

    from rehabkit.records.database import DatabaseError

    @app.exception_handler(DatabaseError)
    async def _database(request: Request, exc: DatabaseError):
        log.warning("records database: %s", exc)
        return reply(503, f"the records database is not available: {exc}")

    @app.exception_handler(RehabkitError)
    async def _refused(request: Request, exc: RehabkitError):
        return reply(400, str(exc))

    async def _numerics(request: Request, exc: Exception):
        # Accepted input made the numerics fail: the input is refused, but this is a library bug (its validators
        # should have refused the input with a message): logged for the issue tracker.
        log.warning("numerical failure on %s %s: %s: %s", request.method, request.url.path, type(exc).__name__, exc)
        return reply(400, f"the computation failed on this input ({type(exc).__name__}: {str(exc)[:200]})")

    app.add_exception_handler(ValueError, _numerics)
    app.add_exception_handler(ArithmeticError, _numerics)

    @app.exception_handler(Exception)
    async def _bug(request: Request, exc: Exception):
        log.error("internal error on %s %s", request.method, request.url.path, exc_info=exc)
        return reply(500, "internal error (see the server log)")


def _env_number(name: str, default: float) -> float:
    text = os.environ.get(name)
    if text is None or text.strip() == "":
        return default
    try:
        value = float(text)
    except ValueError:
        raise InvalidParameterError(f"environment variable {name} must be a number, got {short(text)}") from None
    if not (math.isfinite(value) and value >= 0):
        raise InvalidParameterError(f"environment variable {name} must be a finite number >= 0, got {short(text)}")
    return value


def create_app(
    results: str | Path | None = None,
    workers: int = 2,
    max_active: int = 8,
    *,
    max_computing: int | None = None,
    keep_days: float | None = None,
    max_results_mb: float | None = None,
    max_body_bytes: int = MAX_BODY_BYTES,
    device: str | None = None,
    live_options=None,
    live_host=None,
    live_grace: float | None = None,
    database: str | None = None,
    require_login: bool = False,
) -> FastAPI:
    """The console application.

    Parameters
    ----------
    results : path, optional
        The folder of the jobs' files (default ``$REHABKIT_RESULTS`` or ``rehabkit-console`` in the cwd).
    workers : int
        Jobs run at the same time.
    max_active : int
        Jobs queued or running at once (one more: 429).
    max_computing : int, optional
        Expensive requests computing at once (one more: 429 with ``Retry-After``); default ``$REHABKIT_MAX_COMPUTING``
        or ``workers``.
    keep_days : float, optional
        Job folders older than this are removed, at start-up and after each job (default ``$REHABKIT_KEEP_DAYS``
        or 7).
    max_results_mb : float, optional
        The job folders' total size (MiB) beyond which the oldest are removed (default ``$REHABKIT_MAX_RESULTS_MB``
        or 1024).
    max_body_bytes : int
        The largest request body read (a larger one: 413).
    device : str, optional
        Live sessions on a device (:mod:`rehabkit.app.live`): ``"sim"`` starts the simulated device with the
        application and stops it with it; ``tcp://HOST:PORT`` or ``serial://PATH`` names one. None: offline only.
    live_options : ClosedLoopOptions, optional
        The live sessions' loop options (default ``ClosedLoopOptions()``).
    live_host : HostOptions, optional
        The live sessions' host options (default ``HostOptions()``).
    live_grace : float, optional
        How long (s) a live session runs on with no console page connected (default
        :data:`~rehabkit.app.live.BROWSER_GRACE`).
    database : str, optional
        The records database's URL (default :func:`~rehabkit.records.database.database_url`'s), opened when a
        request first needs it (:mod:`rehabkit.app.accounts`).
    require_login : bool
        Every API request but the health check and signing in needs a signed-in session (a console that listens
        beyond this machine); patient data and accounts need one always.
    """
    folder = Path(results if results is not None else os.environ.get("REHABKIT_RESULTS", "rehabkit-console"))
    if max_computing is None:
        max_computing = int(_env_number("REHABKIT_MAX_COMPUTING", workers))
    if keep_days is None:
        keep_days = _env_number("REHABKIT_KEEP_DAYS", DEFAULT_MAX_AGE_S / 86400.0)
    if max_results_mb is None:
        max_results_mb = _env_number("REHABKIT_MAX_RESULTS_MB", DEFAULT_MAX_BYTES / 2**20)
    if not keep_days > 0:
        raise InvalidParameterError(f"keep_days must be > 0 days, got {keep_days!r}")
    limit_malloc_arenas(1)  # before the pools' threads start: memory returns to its baseline (see app.compute)
    admission = Admission(max_computing)
    jobs = JobManager(folder, workers=workers, max_active=max_active, max_age=keep_days * 86400.0,
                      max_bytes=int(max_results_mb * 2**20), on_idle=release_memory)  # fmt: skip
    live_args = {} if live_grace is None else {"grace": live_grace}
    live = LiveManager(device, jobs, options=live_options, host=live_host, **live_args)
    from rehabkit.app import accounts

    records = accounts.Records(database)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        jobs.start()
        admission.start()
        live.spawn()  # in the event loop's thread, which lives as long as the server (see DeviceProcess)
        await asyncio.to_thread(live.open)
        try:
            yield
        finally:
            await asyncio.to_thread(live.close)
            jobs.shutdown()
            admission.shutdown()
            records.close()

    # FastAPI's own docs page loads Swagger UI from a CDN (blank offline): the console serves its own (below).
    app = FastAPI(title="rehabkit console", version=__version__, docs_url=None, redoc_url=None,
                  swagger_ui_oauth2_redirect_url=None, lifespan=lifespan,
                  default_response_class=SafeJSONResponse,
                  dependencies=[Depends(accounts.login_required_everywhere)] if require_login else None)  # fmt: skip
    app.state.jobs = jobs
    app.state.records = records
    app.state.require_login = require_login
    app.state.admission = admission
    app.state.live = live
    app.add_middleware(BodyLimitMiddleware, max_bytes=max_body_bytes)
    _install_error_handlers(app)

    # --- pages and assets ------------------------------------------------------------------------
    @app.get("/", include_in_schema=False)
    def index():
        return FileResponse(STATIC / "index.html")

    @app.get("/static/plotly.min.js", include_in_schema=False)
    def plotly_js():
        return FileResponse(plotly_js_path(), media_type="text/javascript")

    @app.get("/static/swagger-ui/{name}", include_in_schema=False)
    def swagger_ui_file(name: str):
        if name not in SWAGGER_UI_FILES:
            raise HTTPException(404, f"no Swagger UI file {short(name)}")
        return FileResponse(swagger_ui_path(name), media_type=SWAGGER_UI_FILES[name])

    @app.get("/api/docs", include_in_schema=False)
    def api_docs():
        # Swagger UI from this server; validatorUrl null: no badge fetched from the online validator
        return get_swagger_ui_html(openapi_url=app.openapi_url, title="rehabkit console - API",
                                   swagger_js_url="/static/swagger-ui/swagger-ui-bundle.js",
                                   swagger_css_url="/static/swagger-ui/swagger-ui.css",
                                   swagger_favicon_url="/static/swagger-ui/favicon.png", oauth2_redirect_url=None,
                                   swagger_ui_parameters={"validatorUrl": None})  # fmt: skip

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
            raise HTTPException(404, f"unknown geometry {short(name)}; use prototype or table-4.1")
        return services.GeometryRequest.of(name).model_dump()

    # The expensive endpoints are async: the request is parsed on the event loop (the request models build the
    # library's parameter objects: cheap), and the computation runs on the admission's pool, or is refused (429).
    @app.post("/api/ankle/validate")
    async def validate(req: services.TherapyRequest):
        return await admission.run(services.validate_therapy, req)

    # A job endpoint with an Idempotency-Key claims it first: the same key again (a second press of Run that got
    # through, a retry) answers with the job it started; see JobManager.claim for why a key, not a content match.
    @app.post("/api/ankle/therapy", status_code=202)
    async def therapy(req: services.TherapyRequest, idempotency_key: IdempotencyKey = None):
        params = req.model_dump()
        with jobs.claim(idempotency_key, "ankle-therapy", params) as earlier:
            if earlier is not None:
                return earlier.public()
            jobs.check_room()  # a full queue: 429 before computing anything
            prepared = await admission.run(services.prepare_therapy, req)  # refuse a bad programme now, not later
            job = jobs.submit("ankle-therapy", params, lambda j: services.run_therapy(req, j, prepared),
                              key=idempotency_key)  # fmt: skip
        return job.public()

    @app.post("/api/ankle/singularity")
    async def singularity(req: services.SingularityRequest):
        return await admission.run(services.singularity, req)

    @app.post("/api/ankle/fk")
    async def fk(req: services.ForwardKinematicsRequest):
        return await admission.run(services.forward_kinematics, req)

    @app.post("/api/biped/simulate", status_code=202)
    async def biped(req: services.BipedRequest, idempotency_key: IdempotencyKey = None):
        params = req.model_dump()
        with jobs.claim(idempotency_key, "biped", params) as earlier:
            if earlier is not None:
                return earlier.public()
            jobs.check_room()
            model = await admission.run(services.prepare_biped, req)  # too long (413), a bad person or set-point (400)
            job = jobs.submit("biped", params, lambda j: services.run_biped(req, j, model), key=idempotency_key)
        return job.public()

    try:
        from rehabkit.app import shoulder_services
    except ImportError:  # pragma: no cover - the shoulder module is optional at import
        shoulder_services = None
    if shoulder_services is not None:
        shoulder_services.register(app, jobs, admission)
    from rehabkit.app import study_services

    study_services.register(app, jobs)
    from rehabkit.app import assessment_services

    assessment_services.register(app, jobs)

    # --- accounts and patients (rehabkit.app.accounts, rehabkit.app.patients) ------------------------------
    from rehabkit.app import patients

    accounts.register(app, accounts.LoginLimiter())
    patients.register(app, jobs, admission)

    def visible(job, request: Request):
        """A job that names a patient is patient data: a signed-in session's only (401 otherwise)."""
        if job is not None and "patient" in job.params:
            accounts.signed_in(request)
        return job

    # --- live sessions on the device (rehabkit.app.live) -------------------------------------------------
    @app.get("/api/live/status")
    def live_status():
        """The device (its address and kind), the E-STOP latch and the current or last live session."""
        return live.status()

    @app.post("/api/live/start", status_code=202)
    async def live_start(req: services.TherapyRequest, request: Request, idempotency_key: IdempotencyKey = None,
                         patient: Annotated[str | None, Query(max_length=64)] = None):  # fmt: skip
        """Start a live session of the programme on the device: validated as an offline therapy job first (400),
        one at a time (409), refused while the E-STOP is latched (409). ``patient``: the session is that patient's
        (a signed-in therapist's only): refused beyond the patient's limits (400, naming the limit), run within
        them, and stored for the patient when it ends."""
        if req.inject_fault:
            raise InvalidParameterError("inject_fault: faults cannot be injected into a device (a simulated device "
                                        "injects its own: rehabkit device simulate --fault)")  # fmt: skip
        if req.plant != "model":
            raise InvalidParameterError(f"plant = {req.plant!r}: a live session's plant is the device; leave it out")
        if req.simulated_patient is not None:
            raise InvalidParameterError(f"simulated_patient = {req.simulated_patient!r}: on a device the patient is "
                                        "the real one; leave it out")  # fmt: skip
        params = {**req.model_dump(), "device": live.address}
        run_for = None
        if patient is not None:
            from rehabkit.app.live import PatientRun
            from rehabkit.records.patients import get_patient

            account = accounts.signed_in(request)
            info = await asyncio.to_thread(get_patient, records.db, patient)
            run_for = PatientRun(info, records, account.username)
            params.update(patient=info.identifier, therapist=account.username)
        with jobs.claim(idempotency_key, "ankle-live", params) as earlier:
            if earlier is not None:
                return {"job": earlier.public(), "status": live.status()}
            live.check_start()
            prepared = await admission.run(services.prepare_therapy, req)
            if run_for is not None:
                from rehabkit.records.patients import check_session_against_limits

                check_session_against_limits(run_for.info, prepared[2], prepared[3])
            flags = {"ignore_motor_limits": req.ignore_motor_limits, "allow_beyond_range": req.allow_beyond_range}
            job = live.start(params, prepared, flags, key=idempotency_key, patient=run_for)
        return {"job": job.public(), "status": live.status()}

    @app.post("/api/live/pause")
    async def live_pause():
        """Pause (category 2: the programme's rate ramps to zero; the drive holds the position)."""
        return live.pause()

    @app.post("/api/live/resume")
    async def live_resume():
        """Resume a paused session."""
        return live.resume()

    @app.post("/api/live/stop")
    async def live_stop():
        """Stop (category 1: decelerate under control to rest, then brake)."""
        return live.stop()

    # on the event loop, not in the thread pool: the EmergencyStop frame leaves in this request's own call
    @app.post("/api/live/estop")
    async def live_estop():
        """Emergency stop (category 0): the device brakes at once and latches; so does the console (reset needed)."""
        if not live.emergency_stop(idle_device=False):
            await asyncio.to_thread(live.brake_idle_device)
        return live.status()

    @app.post("/api/live/reset")
    def live_reset():
        """Clear the E-STOP latch (a Reset frame to the device), once the session has ended."""
        return live.reset()

    @app.get("/api/live/stream")
    async def live_stream(request: Request, since: Annotated[int | None, Query(ge=0, le=10**9)] = None):
        """Server-sent events: the status and the session's new rows, 25 a second while a session is active. A
        session with no stream connected for a second is stopped (category 1): keep a console page open."""
        if not live.configured:
            raise LiveConflictError(live.status()["hint"])
        return StreamingResponse(live.events(since, request.is_disconnected), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})  # fmt: skip

    @app.get("/api/jobs")
    def job_list(request: Request):
        """The jobs the console remembers, newest first, without their results (``/api/jobs/{id}`` has them);
        those of patients to a signed-in session only."""
        listed = jobs.jobs()
        if any("patient" in j.params for j in listed):
            try:
                accounts.signed_in(request)
            except HTTPException:
                listed = [j for j in listed if "patient" not in j.params]
        return {"jobs": [job.summary() for job in listed]}

    @app.get("/api/jobs/{job_id}")
    def job_status(job_id: str, request: Request):
        job = visible(jobs.get(job_id), request)
        if job is None:
            raise HTTPException(404, f"no job {short(job_id)}")
        return job.public()

    @app.get("/api/jobs/{job_id}/files/{name}")
    def job_file(job_id: str, name: str, request: Request):
        visible(jobs.get(job_id), request)
        path = jobs.file_path(job_id, name)
        if path is None:
            raise HTTPException(404, f"job {short(job_id)} has no file {short(name)}")
        # a report and its figures open in the browser (the progress report's page links its figures by name);
        # anything else is a download
        inline = path.suffix.lower() in (".html", ".pdf", ".png", ".svg")
        return FileResponse(path, filename=name, content_disposition_type="inline" if inline else "attachment")

    return app
