"""``GET /``: a small HTML page (no outside assets, no key) that links the docs and the health
routes and shows the README's first steps: ``make run``, a key, a job submitted with curl."""

from __future__ import annotations

import html
from functools import cache
from importlib.resources import files

from fastapi import FastAPI, Request
from fastapi.responses import HTMLResponse


@cache
def _template() -> str:
    return files("service").joinpath("static/landing.html").read_text(encoding="utf-8")


def page(*, base: str, root: str, version: str) -> str:
    """The landing page for a service at ``base`` (scheme, host, port and root path)."""
    values = {"base": base, "root": root, "version": version}
    text = _template()
    for name, value in values.items():
        text = text.replace("{" + name + "}", html.escape(value))
    return text


def install(app: FastAPI) -> None:
    @app.get("/", include_in_schema=False, response_class=HTMLResponse)
    def landing(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        base = str(request.base_url).rstrip("/")
        return HTMLResponse(page(base=base, root=root, version=app.version))
