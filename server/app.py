"""The FastAPI application: REST API, WebSocket endpoints, database and session hub wiring."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Literal

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, RedirectResponse
from pydantic import BaseModel
from sqlalchemy import text
from sqlalchemy.exc import InternalError
from starlette.exceptions import HTTPException as StarletteHTTPException

from server import api, dashboard, web
from server.api import dashboard_data
from server.api.schemas import refusals
from server.db.engine import UNREACHABLE, make_engine, migrate, session_factory
from server.protocol.errors import ErrorCode, message_for
from server.realtime import capture, display
from server.realtime.estimation_link import PipelineFactory, realtime_pipeline
from server.realtime.hub import SessionHub
from server.realtime.pairing import DisplayPairings
from server.realtime.visitors import VisitorPresence
from server.security_headers import SecurityHeaders
from server.settings import Settings

log = logging.getLogger(__name__)
READ_ONLY_SQLSTATE = "25006"  # read_only_sql_transaction
HTTP_CODES = {400: "bad_request", 404: "not_found", 405: "method_not_allowed"}


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    database: Literal["ok", "unavailable"]


def create_app(settings: Settings | None = None, pipeline_factory: PipelineFactory = realtime_pipeline) -> FastAPI:
    """Build the app; the database is migrated to the newest revision when it starts."""
    settings = settings or Settings.from_env()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        migrate(settings.database_url)
        engine = make_engine(settings.database_url)
        app.state.settings = settings
        app.state.sessions = session_factory(engine)
        app.state.hub = hub = SessionHub(settings, app.state.sessions, pipeline_factory)
        await hub.start()
        try:
            yield
        finally:
            await app.state.hub.shutdown()
            engine.dispose()

    docs = settings.api_docs  # TAISO_API_DOCS: off by default (docs/server.md)
    app = FastAPI(
        title="Taiso community server",
        version="1",
        lifespan=lifespan,
        description="Group exercise games for older adults. WebSocket protocol: docs/protocol.md.",
        openapi_url="/openapi.json" if docs else None,
        docs_url="/docs" if docs else None,
        redoc_url="/redoc" if docs else None,
        responses=refusals(400, 422, 500, 503),
    )
    app.add_middleware(SecurityHeaders)

    app.state.pairings = DisplayPairings()  # kiosk displays (server/realtime/pairing.py)
    app.state.visitors = VisitorPresence()  # depth watchers' "someone interested now"

    @app.exception_handler(RequestValidationError)
    async def _invalid(_request: Request, exc: RequestValidationError) -> JSONResponse:
        # which field and why, never what was sent (it may be a password)
        errors = [{"loc": list(e["loc"]), "type": e["type"], "msg": e["msg"]} for e in exc.errors()]
        return JSONResponse(
            status_code=422,
            content={
                "detail": {
                    "code": "invalid_request",
                    "message": "Some fields are missing or not valid.",
                    "errors": jsonable_encoder(errors),
                }
            },
        )

    @app.exception_handler(StarletteHTTPException)
    async def _refused(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
        """Starlette's own refusals (unknown path, wrong method, unreadable body) in the documented shape."""
        detail = (
            exc.detail
            if isinstance(exc.detail, dict)
            else {"code": HTTP_CODES.get(exc.status_code, "invalid_request"), "message": str(exc.detail)}
        )
        return JSONResponse(status_code=exc.status_code, content={"detail": detail}, headers=exc.headers)

    @app.exception_handler(Exception)
    async def _unexpected(_request: Request, _exc: Exception) -> JSONResponse:
        # ServerErrorMiddleware logs the traceback and re-raises after sending this
        return JSONResponse(
            status_code=500,
            content={
                "detail": {"code": "internal_error", "message": "Something went wrong on the server; it was logged."}
            },
        )

    async def _unreachable(_request: Request, exc: Exception) -> JSONResponse:
        log.warning("request refused: the database is unavailable (%s)", type(exc).__name__)
        return JSONResponse(
            status_code=503,
            headers={"Retry-After": "5"},
            content={
                "detail": {
                    "code": ErrorCode.DATABASE_UNAVAILABLE.value,
                    "message": message_for(ErrorCode.DATABASE_UNAVAILABLE),
                }
            },
        )

    for unreachable in UNREACHABLE:
        app.add_exception_handler(unreachable, _unreachable)

    @app.get("/", include_in_schema=False)
    def root() -> RedirectResponse:  # staff who type only the address land on the dashboard
        return RedirectResponse("/dashboard/", status_code=307)

    @app.exception_handler(InternalError)
    async def _internal(request: Request, exc: InternalError) -> JSONResponse:
        """A PostgreSQL in read-only mode (a standby, a full disk's emergency setting) refuses writes
        like SQLite's read-only file does: tell people to come back, as when it is unreachable."""
        if getattr(exc.orig, "sqlstate", None) == READ_ONLY_SQLSTATE:
            return await _unreachable(request, exc)
        log.error("database error", exc_info=exc)
        return await _unexpected(request, exc)

    @app.get(
        "/healthz",
        tags=["health"],
        response_model=Health,
        responses={503: {"model": Health, "description": "the database does not answer"}},
    )
    def healthz(request: Request) -> JSONResponse:
        """Whether the server and its database answer (for monitors and container health checks)."""
        try:
            with request.app.state.sessions() as db:
                db.execute(text("SELECT 1"))
        except Exception as exc:  # any failure means "not answering"
            log.warning("health check: the database does not answer (%s)", type(exc).__name__)
            return JSONResponse(
                status_code=503, headers={"Retry-After": "5"}, content={"status": "degraded", "database": "unavailable"}
            )
        return JSONResponse({"status": "ok", "database": "ok"})

    app.include_router(api.router)
    app.include_router(capture.router)
    app.include_router(display.router)
    app.include_router(web.router)
    app.include_router(dashboard_data.router)  # read models of the dashboard (docs/dashboard.md)
    app.include_router(dashboard.router)  # /dashboard (server/dashboard, docs/dashboard.md)
    return app
