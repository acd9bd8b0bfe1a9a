"""Templates, and the route class that answers every error of a page as a page.

A service function's ``Problem`` (a 404, a 409, a 422 naming a field), a form value FastAPI
refuses, a stale CSRF token, an exhausted rate limit and an ended session each become an HTML
answer a person can read, with the status the API would give; an ended session is a redirect
to the sign-in form.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Coroutine
from typing import Any
from urllib.parse import quote

from fastapi import Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, RedirectResponse
from fastapi.routing import APIRoute
from jinja2 import Environment, PackageLoader, select_autoescape
from markupsafe import Markup

from ..problems import Problem, plain, validation_errors
from . import session as ui_session

ENV = Environment(
    loader=PackageLoader("service.ui", "templates"),
    autoescape=select_autoescape(["html"]),
    trim_blocks=True,
    lstrip_blocks=True,
)


def _num(value: Any, digits: int = 3) -> str:
    """A number for people: ``digits`` significant figures, '-' for none."""
    if value is None or isinstance(value, bool):
        return "-" if value is None else ("yes" if value else "no")
    if isinstance(value, int | float):
        if not math.isfinite(float(value)):
            return "-"
        return f"{float(value):.{digits}g}"
    return str(value)


def _json_script(value: Any) -> Markup:
    """JSON for a ``<script type="application/json">`` block (``</`` cannot close it)."""
    text = json.dumps(value, allow_nan=False, separators=(",", ":"))
    return Markup(text.replace("</", "<\\/"))  # noqa: S704 - JSON, its only tag opener escaped


ENV.filters["num"] = _num
ENV.filters["json_script"] = _json_script
ENV.globals["CSRF_FIELD"] = ui_session.CSRF_FIELD


def page(
    request: Request,
    template: str,
    status_code: int = 200,
    headers: dict[str, str] | None = None,
    **context: Any,
) -> HTMLResponse:
    """The template rendered with ``request`` and ``context``."""
    html = ENV.get_template(template).render(request=request, **context)
    return HTMLResponse(html, status_code=status_code, headers=headers)


def error_page(
    request: Request,
    status: int,
    title: str,
    detail: str,
    errors: list[dict[str, str]] | None = None,
    headers: dict[str, str] | None = None,
) -> HTMLResponse:
    signed = "key_id" in request.session
    return page(
        request,
        "error.html",
        status,
        headers,
        title=title,
        detail=detail,
        errors=errors or [],
        signed=signed,
    )


class UiRoute(APIRoute):
    """A page route: errors are pages (see the module's docstring)."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        original = super().get_route_handler()

        async def handler(request: Request) -> Response:
            try:
                return await original(request)
            except ui_session.SignInRequired as exc:
                target = request.url.path
                if request.method == "GET" and request.url.query:
                    target += "?" + request.url.query
                url = f"/ui/signin?next={quote(target)}&why={quote(exc.message)}"
                return RedirectResponse(url, status_code=303)
            except ui_session.RateLimited as exc:
                return error_page(
                    request,
                    429,
                    "Too many requests",
                    f"This API key has made more requests than its limit allows; retry in "
                    f"{exc.retry_s} s.",
                    headers={"Retry-After": str(exc.retry_s)},
                )
            except ui_session.CsrfRefused:
                return error_page(
                    request,
                    403,
                    "Form refused",
                    "The form did not carry this session's token (it may be from an older "
                    "session or another site). Reload the page and send it again.",
                )
            except Problem as exc:
                errors = exc.extra.get("errors") if isinstance(exc.extra, dict) else None
                return error_page(
                    request,
                    exc.status,
                    exc.title,
                    plain(exc.detail),
                    errors=errors,
                    headers=exc.headers,
                )
            except RequestValidationError as exc:
                fields = validation_errors(list(exc.errors()))
                return error_page(
                    request,
                    422,
                    "Some values are not valid",
                    "; ".join(f"{e['field']}: {e['message']}" for e in fields),
                    errors=fields,
                )

        return handler
