"""The FastAPI application: REST API, WebSocket endpoints, database and session hub wiring."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, RedirectResponse

from server import api, dashboard, web
from server.api import dashboard_data
from server.db.engine import UNREACHABLE, make_engine, migrate, session_factory
from server.protocol.errors import ErrorCode, message_for
from server.realtime import capture, display
from server.realtime.estimation_link import PipelineFactory, realtime_pipeline
from server.realtime.hub import SessionHub
from server.realtime.pairing import DisplayPairings
from server.settings import Settings

log = logging.getLogger(__name__)


def create_app(settings: Settings | None = None,
               pipeline_factory: PipelineFactory = realtime_pipeline) -> FastAPI:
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

    app = FastAPI(title="Taiso community server", version="1", lifespan=lifespan,
                  description="Group exercise games for older adults. WebSocket protocol: "
                              "docs/protocol.md.")

    app.state.pairings = DisplayPairings()  # kiosk displays (server/realtime/pairing.py)

    @app.exception_handler(RequestValidationError)
    async def _invalid(_request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": {
            "code": "invalid_request", "message": "Some fields are missing or not valid.",
            "errors": jsonable_encoder(exc.errors())}})

    async def _unreachable(_request: Request, exc: Exception) -> JSONResponse:
        log.warning("request refused: the database is unavailable (%s)", type(exc).__name__)
        return JSONResponse(status_code=503, headers={"Retry-After": "5"}, content={"detail": {
            "code": ErrorCode.DATABASE_UNAVAILABLE.value, "message": message_for(ErrorCode.DATABASE_UNAVAILABLE)}})

    for unreachable in UNREACHABLE:
        app.add_exception_handler(unreachable, _unreachable)

    @app.get("/", include_in_schema=False)
    def root() -> RedirectResponse:  # staff who type only the address land on the dashboard
        return RedirectResponse("/dashboard/", status_code=307)

    @app.get("/healthz", tags=["health"])
    def healthz() -> dict:
        return {"status": "ok"}

    app.include_router(api.router)
    app.include_router(capture.router)
    app.include_router(display.router)
    app.include_router(web.router)
    app.include_router(dashboard_data.router)  # read models of the dashboard (docs/dashboard.md)
    app.include_router(dashboard.router)  # /dashboard (server/dashboard, docs/dashboard.md)
    return app
