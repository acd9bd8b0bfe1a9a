"""RFC 9457 problem details for every error, FastAPI's own validation errors included.

``type`` is always a relative URI ``/problems/<slug>`` naming the kind of problem (the title's
slug when no other is given); validation problems add ``errors: [{"field", "message"}]`` with
fields written like ``shots[2].velocity_m_s``. Texts name values as JSON would, never as Python
reprs (``np.float64(1e-06)`` is written ``1e-06``). ``require_json`` answers a body that is not
``application/json`` with 415.
"""

from __future__ import annotations

import logging
import re
from typing import Any

import sqlalchemy.exc as sa_exc
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from solver.spec import error_field

log = logging.getLogger(__name__)

PROBLEM_JSON = "application/problem+json"
_TITLES = {
    400: "Bad request",
    401: "Unauthorized",
    403: "Forbidden",
    404: "Not found",
    405: "Method not allowed",
    409: "Conflict",
    413: "Content too large",
    415: "Unsupported media type",
    422: "Unprocessable content",
    500: "Internal server error",
    503: "Service unavailable",
}


class Problem(Exception):
    """An error answered as problem+json; raise it from service functions and routes."""

    def __init__(
        self,
        status: int,
        detail: str,
        *,
        slug: str | None = None,
        title: str | None = None,
        headers: dict[str, str] | None = None,
        **extra: Any,
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.slug = slug
        self.title = title or _TITLES.get(status, "Error")
        self.headers = headers or {}
        self.extra = extra


_NUMPY_REPR = re.compile(r"\bnp\.(?:float|int|uint|bool_|str_)\w*\(([^()]*)\)")


def plain(text: str) -> str:
    """``text`` with NumPy scalar reprs written as their values."""
    return _NUMPY_REPR.sub(r"\1", text)


_SURROGATE = re.compile("[\ud800-\udfff]")


def _encodable(node: Any) -> Any:
    """``node`` with each lone surrogate of its texts written as JSON writes it (``\\ud800``):
    a problem that quotes the client's text must still encode as UTF-8."""
    if isinstance(node, str):
        return _SURROGATE.sub(lambda m: f"\\u{ord(m.group()):04x}", node)
    if isinstance(node, dict):
        return {_encodable(k): _encodable(v) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_encodable(v) for v in node]
    return node


def _slug(status: int, title: str | None) -> str:
    return (title or _TITLES.get(status, "error")).lower().replace(" ", "-")


def problem_body(
    status: int,
    detail: str,
    *,
    instance: str,
    slug: str | None = None,
    title: str | None = None,
    **extra: Any,
) -> dict[str, Any]:
    body: dict[str, Any] = {
        "type": f"/problems/{slug or _slug(status, _TITLES.get(status))}",
        "title": title or _TITLES.get(status, "Error"),
        "status": status,
        "detail": plain(detail),
        "instance": instance,
    }
    body.update(extra)
    if isinstance(body.get("errors"), list):
        body["errors"] = [
            {k: plain(v) if isinstance(v, str) else v for k, v in e.items()}
            if isinstance(e, dict)
            else e
            for e in body["errors"]
        ]
    return _encodable(body)


def problem_response(
    status: int,
    detail: str,
    *,
    instance: str,
    slug: str | None = None,
    title: str | None = None,
    headers: dict[str, str] | None = None,
    **extra: Any,
) -> JSONResponse:
    return JSONResponse(
        problem_body(status, detail, instance=instance, slug=slug, title=title, **extra),
        status_code=status,
        media_type=PROBLEM_JSON,
        headers=headers,
    )


def validation_errors(errors: list[dict[str, Any]]) -> list[dict[str, str]]:
    """Pydantic/FastAPI errors as ``[{"field", "message"}]``; the leading ``body`` is dropped."""
    out: list[dict[str, str]] = []
    for err in errors:
        loc = tuple(err.get("loc", ()))
        if loc and loc[0] in ("body", "query", "path", "header"):
            loc = loc[1:]
        # a union's member is named in the location by its Python type: not the client's field
        loc = tuple(p for p in loc if not (isinstance(p, str) and ("[" in p or "(" in p)))
        message = "unknown field" if err.get("type") == "extra_forbidden" else err.get("msg", "")
        message = str(message).removeprefix("Value error, ")
        out.append({"field": error_field(loc), "message": message, "type": str(err.get("type"))})
    # a union's other member (``[[0, 1]]`` is no object) adds nothing when one member got deeper
    fields = [e["field"] for e in out]
    shape = ("dict_type", "list_type", "model_type", "tuple_type")
    return [
        {"field": e["field"], "message": e["message"]}
        for e in out
        if not (
            e["type"] in shape and any(f != e["field"] and f.startswith(e["field"]) for f in fields)
        )
    ]


def install(app: FastAPI) -> None:
    """Register the handlers that turn every error into problem+json."""

    @app.exception_handler(Problem)
    async def _problem(request: Request, exc: Problem) -> JSONResponse:
        return problem_response(
            exc.status,
            exc.detail,
            instance=request.url.path,
            slug=exc.slug,
            title=exc.title,
            headers=exc.headers,
            **exc.extra,
        )

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = list(exc.errors())
        bad_json = [e for e in errors if e.get("type") == "json_invalid"]
        if bad_json:
            where = bad_json[0].get("loc", ("body", "?"))[-1]
            detail = f"the body is not valid JSON (at character {where})"
            return problem_response(
                400,
                detail,
                instance=request.url.path,
                slug="malformed-json",
                errors=[{"field": "(body)", "message": detail}],
            )
        fields = validation_errors(errors)
        return problem_response(
            422,
            "; ".join(f"{e['field']}: {e['message']}" for e in fields),
            instance=request.url.path,
            slug="validation-error",
            errors=fields,
        )

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        return problem_response(
            exc.status_code,
            str(exc.detail),
            instance=request.url.path,
            headers=getattr(exc, "headers", None),
        )

    @app.exception_handler(sa_exc.OperationalError)
    @app.exception_handler(sa_exc.InterfaceError)
    @app.exception_handler(sa_exc.TimeoutError)
    async def _database_down(request: Request, exc: Exception) -> JSONResponse:
        log.warning("database unavailable: %s", str(exc).splitlines()[0] if str(exc) else exc)
        return problem_response(
            503,
            "the database is unavailable; retry later",
            instance=request.url.path,
            slug="database-unavailable",
            headers={"Retry-After": "5"},
        )

    @app.exception_handler(sa_exc.DataError)
    async def _unstorable(request: Request, exc: Exception) -> JSONResponse:
        # A value the database refuses (out of an INTEGER's range, a NUL in text) that no
        # field type caught: still the client's input, never a 500.
        log.warning("database refused a value on %s: %s", request.url.path, type(exc).__name__)
        detail = "a value is out of range or holds a character the database cannot store"
        return problem_response(
            422,
            detail,
            instance=request.url.path,
            slug="validation-error",
            errors=[{"field": "(request)", "message": detail}],
        )

    @app.exception_handler(UnicodeEncodeError)
    async def _not_text(request: Request, exc: UnicodeEncodeError) -> JSONResponse:
        # A lone surrogate ("\ud800" in JSON) that no field type caught, met where text is
        # encoded (a dictionary key under validation, the database's driver): the client's.
        if "surrogates" not in str(exc.reason):
            return await _internal(request, exc)
        detail = "a text holds a lone surrogate (\\ud800 to \\udfff), which is not text"
        return problem_response(
            422,
            detail,
            instance=request.url.path,
            slug="validation-error",
            errors=[{"field": "(request)", "message": detail}],
        )

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        if isinstance(exc, sa_exc.DBAPIError) and exc.connection_invalidated:
            return await _database_down(request, exc)
        log.exception("unhandled error on %s", request.url.path)
        return problem_response(
            500, "internal error", instance=request.url.path, slug="internal-error"
        )


JSON_MEDIA = ("application/json",)
"""Media types of a JSON body (and any ``+json`` type)."""


def require_json(request: Request) -> None:
    """415 problem+json for a POST, PUT or PATCH whose body is not JSON; a dependency of every
    route, so that it runs once the route is known (an unknown route stays a 404 or 405) and
    before the body is validated. Routes that read their own media types (multipart uploads)
    are exempted in ``app.JSON_EXEMPT``."""
    if request.method not in ("POST", "PUT", "PATCH"):
        return
    raw = request.headers.get("content-type", "")
    media = raw.split(";")[0].strip().lower()
    if not (media in JSON_MEDIA or media.endswith("+json")):
        shown = f"Content-Type {raw!r}" if raw else "no Content-Type"
        raise Problem(
            415,
            f"the body must be JSON (Content-Type: application/json); got {shown}",
            slug="unsupported-media-type",
        )
