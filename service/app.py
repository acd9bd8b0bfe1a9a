"""The FastAPI application: routers, problem+json errors, body limit, database on app.state.

The API process validates and stores; it never runs a simulation (workers do, see worker.py).
A new resource adds its router to ``ROUTERS`` and, for uploads, its body limit to
``BODY_LIMITS``.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import APIRouter, Depends, FastAPI
from prometheus_client import CollectorRegistry

from . import health, landing, openapi_docs, problems, ui
from .comparisons import routes as comparisons_routes
from .db import Database
from .effects import routes as effects_routes
from .jobs import routes as jobs_routes
from .limits import BodyLimit, RateLimiter, UploadSlots
from .measurements import routes as measurements_routes
from .metrics import DatabaseCollector, ResponseCounter, http_responses
from .settings import Settings, get_settings
from .studies import routes as studies_routes
from .sweeps import routes as sweeps_routes

ROUTERS: list[APIRouter] = [health.router, jobs_routes.router]
ROUTERS += [measurements_routes.router, comparisons_routes.router]
ROUTERS += [studies_routes.router, effects_routes.router]
ROUTERS += [sweeps_routes.router]
BODY_LIMITS: dict[str, int] = {"/v1/measurements": measurements_routes.UPLOAD_BODY_LIMIT}
"""Per path-prefix request body limits in bytes; every other route gets ``max_body_bytes``."""
BODY_LIMITS[ui.UPLOAD_PATH] = measurements_routes.UPLOAD_BODY_LIMIT  # the pages' upload
JSON_EXEMPT: list[APIRouter] = [measurements_routes.router]
"""Routers whose POST reads its own media types (every other body is JSON, or a 415)."""


def create_app(settings: Settings | None = None, db: Database | None = None) -> FastAPI:
    """The app over ``db`` (made from ``settings`` when not given; the schema must be at head)."""
    settings = settings or get_settings()
    database = db or Database(settings)
    owns_db = db is None

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        yield
        if owns_db:
            database.dispose()

    app = FastAPI(
        title="babt",
        version=_version(),
        summary="Behind-armour blunt trauma simulations as a job service",
        lifespan=lifespan,
        docs_url=None,  # openapi_docs serves /docs and /redoc without a CDN
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.db = database
    registry = CollectorRegistry(auto_describe=False)
    registry.register(DatabaseCollector(database))
    app.state.metrics_registry = registry
    app.state.rate_limiter = RateLimiter(settings.rate_limit_per_s, settings.rate_limit_burst)
    app.state.upload_slots = UploadSlots(settings.max_concurrent_uploads)
    problems.install(app)
    app.add_middleware(
        BodyLimit,  # type: ignore[arg-type]
        default_bytes=settings.max_body_bytes,
        limits=BODY_LIMITS,
    )
    app.add_middleware(ResponseCounter, counter=http_responses(registry))  # type: ignore[arg-type]
    json_only = [Depends(problems.require_json)]
    for router in ROUTERS:
        app.include_router(router, dependencies=None if router in JSON_EXEMPT else json_only)
    openapi_docs.install(app)
    landing.install(app)
    ui.install(app)
    return app


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("babt")
    except Exception:
        return "0"
