"""``install(app)``: the session middleware, the static files and the page routers."""

from __future__ import annotations

from importlib.resources import files

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from . import routes_compare, routes_runs, routes_signin, routes_studies, routes_sweeps
from .session import SchemeSessions, session_secret

UPLOAD_PATH = routes_compare.UPLOAD_PATH
"""The pages' upload route, which needs the measurements' body limit (``app.BODY_LIMITS``)."""


def install(app: FastAPI) -> None:
    """Serve the pages under /ui on ``app``; the session cookie is signed with
    ``BABT_UI_SESSION_SECRET`` or a secret made for this process (``session``)."""
    app.add_middleware(SchemeSessions, secret=session_secret())  # type: ignore[arg-type]
    static = StaticFiles(directory=str(files("service.ui").joinpath("static")))
    app.mount("/ui/static", static, name="ui-static")
    for module in (routes_signin, routes_runs, routes_compare, routes_studies, routes_sweeps):
        app.include_router(module.router)
